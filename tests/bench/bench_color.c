/* Benchmark of the frame colour pipeline: a resolved 1920x1080 float image
 * through exposure, the baked 65^3 display LUT, dither and quantisation, on
 * the threads this process may run on (rows split between pool tasks), for
 * an SDR (sRGB, RGBA8), an HDR10 (1000 nit PQ, RGB10A2) and an scRGB
 * (RGBA16F) frame, with the light levels the service asks for; next to it
 * the analytic transform (rd_aces_image) and the error against it, on the
 * same pixels, of the signal the encoder quantises. Writes the "## Colour
 * pipeline" section of tests/bench/RESULTS.md (the rest of the file is
 * kept). Usage: bench_color [RESULTS.md] (no argument: print only). */
#define _GNU_SOURCE
#include <math.h>
#include <sched.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "color/aces.h"
#include "color/frame.h"
#include "color/frame_int.h"
#include "color/lut3d.h"
#include "core/pool.h"
#include "core/time.h"
#include "lib_bench.h"
#include "lib_render.h"

#define W 1920
#define H 1080
#define REPS 40

static char section[16384];
static size_t section_len;

/* To stdout and to the section (tests/lib_bench.c). */
#define emit(...) rt_bench_emit(section, sizeof(section), &section_len, __VA_ARGS__)

struct job {
	const struct rd_lut3d *lut;
	const struct rd_aces *aces;
	const float *rgb;
	float *signal; /* analytic output */
	void *out;
	enum rd_frame_format fmt;
	int tasks;
	struct rd_frame_levels *lv; /* one a task, as the service keeps; NULL: none */
	double *cpu;                /* CPU seconds of each task */
};

static double thread_cpu_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void encode_task(void *ctx, int task, int worker)
{
	struct job *j = ctx;
	int y0 = H * task / j->tasks, y1 = H * (task + 1) / j->tasks;
	(void)worker;
	double t0 = thread_cpu_now();
	rd_frame_encode_rows(j->lut, 1.0f, j->rgb, W, y0, y1, 7, j->fmt, j->out,
			     W * rd_frame_format_bytes(j->fmt), j->lv ? &j->lv[task] : NULL);
	j->cpu[task] = thread_cpu_now() - t0;
}

static void analytic_task(void *ctx, int task, int worker)
{
	struct job *j = ctx;
	int y0 = H * task / j->tasks, y1 = H * (task + 1) / j->tasks;
	(void)worker;
	struct rd_image_view in = {W, y1 - y0, 3 * sizeof(float) * W, RD_PIXEL_RGB32F,
				   (void *)(j->rgb + 3 * (size_t)y0 * W)};
	struct rd_image_view out = {W, y1 - y0, 3 * sizeof(float) * W, RD_PIXEL_RGB32F,
				    j->signal + 3 * (size_t)y0 * W};
	rd_aces_image(j->aces, &in, &out, NULL);
}

/* The signal the encoder quantises: the AVX2 path's fixed-point lookup
 * where it runs, else the scalar lookup (rd_lut3d_apply), as
 * rd_frame_encode_rows chooses. */
static void signal_task(void *ctx, int task, int worker)
{
	struct job *j = ctx;
	int y0 = H * task / j->tasks, y1 = H * (task + 1) / j->tasks;
	(void)worker;
	int done = rd_frame__signal_avx2(j->lut, 1.0f, j->rgb, W, y0, y1, j->signal);
	for (int y = y0; y < y1; y++)
		for (int x = done; x < W; x++) {
			size_t i = 3 * ((size_t)y * W + (size_t)x);
			float in[3];
			for (int c = 0; c < 3; c++)
				in[c] = j->rgb[i + c] > 0 ? j->rgb[i + c] : 0;
			rd_lut3d_apply(j->lut, in, j->signal + i);
		}
}

static int cmp_float(const void *a, const void *b)
{
	float x = *(const float *)a, y = *(const float *)b;
	return x < y ? -1 : x > y;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

/* Best and median wall time of REPS runs of job j, and the least CPU
 * time (all tasks) a run took. */
static void time_job(struct rd_pool *pool, struct job *j, double *best, double *median,
		     double *cpu)
{
	double t[REPS];
	*cpu = 1e30;
	for (int r = 0; r < REPS; r++) {
		double t0 = rd_time_now(), c = 0;
		rd_pool_run(pool, j->tasks, encode_task, j);
		t[r] = rd_time_now() - t0;
		for (int k = 0; k < j->tasks; k++)
			c += j->cpu[k];
		*cpu = c < *cpu ? c : *cpu;
	}
	qsort(t, REPS, sizeof(t[0]), cmp_double);
	*best = t[0];
	*median = t[REPS / 2];
}

/* The CPUs this process may run on (taskset), not all online ones. */
static int allowed_cpus(void)
{
	cpu_set_t set;
	if (sched_getaffinity(0, sizeof(set), &set) == 0 && CPU_COUNT(&set) > 0)
		return CPU_COUNT(&set);
	return rd_pool_cpu_count();
}

struct bake {
	struct rd_lut3d *lut;
	int tasks;
};

static void bake_task(void *ctx, int task, int worker)
{
	struct bake *b = ctx;
	int n = b->lut->n;
	(void)worker;
	rd_lut3d_bake(b->lut, n * task / b->tasks, n * (task + 1) / b->tasks);
}

/* The Cornell box rendered at 960x540 (8 spp), each pixel doubled: the
 * noise and the coherence of a progressive frame. Exposed so the light's
 * surroundings sit near mid grey. */
static float *test_image(void)
{
	struct rd_render_settings set;
	struct rt_image img;
	float *rgb = malloc(3 * sizeof(float) * W * H);
	if (!rgb)
		return NULL;
	rd_render_settings_default(&set);
	set.width = W / 2;
	set.height = H / 2;
	if (rt_render("builtin:cornell", &set, 0, 8, &img) != 0) {
		free(rgb);
		return NULL;
	}
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++)
			for (int c = 0; c < 3; c++)
				rgb[3 * ((size_t)y * W + x) + c] =
					0.5f * img.mean[3 * ((size_t)(y / 2) * (W / 2) + x / 2) + c];
	rt_image_release(&img);
	return rgb;
}

int main(int argc, char **argv)
{
	const char *path = argc > 1 ? argv[1] : NULL;
	struct rd_pool *pool = NULL;
	struct rd_error err = {0};
	char date[64];
	time_t now = time(NULL);
	static const struct {
		enum rd_display d;
		enum rd_frame_format f;
	} cases[] = {{RD_DISPLAY_SDR_SRGB, RD_FRAME_RGBA8},
		     {RD_DISPLAY_HDR10_1000, RD_FRAME_RGB10A2},
		     {RD_DISPLAY_SCRGB, RD_FRAME_RGBA16F}};

	strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S %Z", localtime(&now));
	int threads = allowed_cpus();
	if (rd_pool_create(&pool, threads, &err)) {
		fprintf(stderr, "bench_color: %s\n", err.msg);
		return 1;
	}
	float *rgb = test_image(), *signal = malloc(3 * sizeof(float) * W * H);
	float *lut_sig = malloc(3 * sizeof(float) * W * H), *errs = malloc(3 * sizeof(float) * W * H);
	void *out = malloc(8 * (size_t)W * H);
	struct rd_frame_levels *lv = calloc((size_t)(4 * threads), sizeof(*lv));
	double *cpu = calloc((size_t)(4 * threads), sizeof(*cpu));
	if (!rgb || !signal || !lut_sig || !errs || !out || !lv || !cpu) {
		fprintf(stderr, "bench_color: setup failed\n");
		return 1;
	}

	emit("## Colour pipeline (1920x1080, %d threads)\n\n", threads);
	emit("Reproduce with `make bench` (or `build/tests/bench/bench_color tests/bench/RESULTS.md`, "
	     "which rewrites only this section; under `taskset` it uses the CPUs it is given). %s, "
	     "%s. The frame is the Cornell box rendered at 960x540, 8 spp, each pixel doubled (a "
	     "progressive frame's noise and coherence), times 0.5. \"LUT pipeline\": exposure, the "
	     "%d^3 LUT (tetrahedral), dither, quantisation and the frame's light levels (MaxCLL, "
	     "FALL), as the service encodes a frame (`rd_frame_encode_rows`, rows split into %d "
	     "tasks on the pool); best and median of %d runs (the best is the figure: other work on "
	     "the machine only adds time); \"CPU ms\": the least CPU time of a run's tasks "
	     "together (what a busy machine cannot inflate much; on an idle one the wall time is "
	     "about CPU / threads); \"no levels\": the same without light levels, best. "
	     "\"analytic\": `rd_aces_image` in double precision on the same rows (signal only, no "
	     "quantisation), one run. LUT error: |signal the encoder quantises - analytic signal| "
	     "over all pixels and channels, in display signal units (1/255 is one 8-bit step, 1/1023 "
	     "one 10-bit step): for RGBA8 and RGB10A2 the AVX2 path's 16-bit nodes and 14-bit "
	     "weights (`rd_frame__signal_avx2`) where the CPU has AVX2, for scRGB the float nodes. "
	     "Code error: the largest |code - analytic signal * (2^bits - 1)| of the encoded frame "
	     "(dither of one step included). Goal: <= 8 ms for SDR and for PQ.\n\n",
	     date, rd_frame__have_avx2() ? "AVX2 path" : "no AVX2: scalar path", RD_LUT3D_SIZE,
	     4 * threads, REPS);
	emit("| display | format | LUT bake ms | LUT pipeline ms best (median) | Mpixels/s | CPU ms | "
	     "no levels ms (CPU) | analytic ms | LUT error mean | p99 | max | code error max |\n"
	     "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
	for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
		struct rd_display_params p;
		struct rd_aces a;
		struct rd_lut3d lut;
		rd_display_params_default(cases[k].d, &p);
		if (rd_aces_init(&a, RD_SPACE_REC709, &p, &err) ||
		    rd_lut3d_init(&lut, &a, RD_LUT3D_SIZE, &err)) {
			fprintf(stderr, "bench_color: %s\n", err.msg);
			return 1;
		}
		struct bake bk = {&lut, 4 * threads};
		double t0 = rd_time_now();
		rd_pool_run(pool, bk.tasks, bake_task, &bk);
		double bake_ms = (rd_time_now() - t0) * 1e3;

		/* the encoder, with levels (as the service) and without */
		struct job j = {&lut, &a, rgb, signal, out, cases[k].f, 4 * threads, NULL, cpu};
		double best, median, cpu_ms, best_nolv, median_nolv, cpu_nolv;
		time_job(pool, &j, &best_nolv, &median_nolv, &cpu_nolv);
		j.lv = lv;
		time_job(pool, &j, &best, &median, &cpu_ms);

		t0 = rd_time_now();
		rd_pool_run(pool, j.tasks, analytic_task, &j);
		double analytic_ms = (rd_time_now() - t0) * 1e3;

		/* the LUT's error, on the signal the encoder quantises */
		struct job js = j;
		js.signal = lut_sig;
		rd_pool_run(pool, js.tasks, signal_task, &js);
		double esum = 0;
		for (size_t i = 0; i < 3 * (size_t)W * H; i++) {
			errs[i] = fabsf(lut_sig[i] - signal[i]);
			esum += errs[i];
		}
		qsort(errs, 3 * (size_t)W * H, sizeof(float), cmp_float);
		double p99 = errs[(size_t)(0.99 * 3 * W * H)], emax = errs[3 * (size_t)W * H - 1];

		/* the encoded codes against the analytic signal */
		char code_err[32] = "-";
		if (cases[k].f != RD_FRAME_RGBA16F) {
			int bits = cases[k].f == RD_FRAME_RGBA8 ? 8 : 10, L = (1 << bits) - 1;
			double cmax = 0;
			for (size_t i = 0; i < (size_t)W * H; i++) {
				uint32_t w;
				memcpy(&w, (unsigned char *)out + 4 * i, 4);
				for (int c = 0; c < 3; c++) {
					double s = signal[3 * i + c] < 0 ? 0 : signal[3 * i + c] > 1 ? 1 : signal[3 * i + c];
					double e = fabs((double)((w >> (bits * c)) & (uint32_t)L) - s * L);
					cmax = e > cmax ? e : cmax;
				}
			}
			snprintf(code_err, sizeof(code_err), "%.2f", cmax);
		}
		emit("| %s | %s | %.1f | **%.2f** (%.2f) | %.0f | %.2f | %.2f (%.2f) | %.0f | %.2e | %.2e | "
		     "%.2e | %s |\n",
		     rd_display_name(cases[k].d), rd_frame_format_name(cases[k].f), bake_ms,
		     best * 1e3, median * 1e3, W * H / best * 1e-6, cpu_ms * 1e3, best_nolv * 1e3,
		     cpu_nolv * 1e3, analytic_ms, esum / (3.0 * W * H), p99, emax, code_err);
		rd_lut3d_release(&lut);
	}
	emit("\nThe LUT is baked once per display setting (display, blue fix, remap, Y range); "
	     "exposure is applied before it, so exposure edits need no new bake. Its error on "
	     "random colours, saturated ones at the gamut's edge included, is measured by "
	     "`tests/unit/color/test_lut3d.c`: means 3.5e-4 .. 5.4e-4, 99th percentile under "
	     "1/255, the worst 0.004 (PQ) to 0.046 (BT.1886) where the display clips a "
	     "saturated colour's darkest channel. The AVX2 path (`color/frame_avx2.c`: 16-bit "
	     "nodes, 14-bit tetrahedral weights, integer multiply-adds, node loads instead of "
	     "gathers, the next 8 pixels' tetrahedra set up while this group's nodes load) adds "
	     "at most 1e-5 to that (`tests/unit/color/test_frame_avx2.c`), so its error above is "
	     "the float LUT's. The dither is computed once a row and repeats every 64 "
	     "columns.\n\n");
	free(rgb);
	free(signal);
	free(lut_sig);
	free(errs);
	free(out);
	free(lv);
	free(cpu);
	rd_pool_destroy(pool);
	if (path && rt_bench_write_section(path, "## Colour pipeline", section, section_len)) {
		fprintf(stderr, "bench_color: cannot write %s\n", path);
		return 1;
	}
	return 0;
}
