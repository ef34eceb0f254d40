/* Benchmark of the frame colour pipeline: a resolved 1920x1080 float image
 * through exposure, the baked 65^3 display LUT, dither and quantisation, on
 * the threads this process may run on (rows split between pool tasks), for
 * an SDR (sRGB, RGBA8), an HDR10 (1000 nit PQ, RGB10A2) and an scRGB
 * (RGBA16F) frame, with the light levels the service asks for; next to it
 * the analytic transform (rd_aces_image) and the error against it, on the
 * same pixels, of the signal the encoder quantises. The cases' runs are
 * interleaved (round robin), so a busy spell of the machine falls on all of
 * them alike, and the section says what else used the CPUs meanwhile
 * (/proc/stat). Writes the "## Colour pipeline" section of
 * tests/bench/RESULTS.md (the rest of the file is kept). Usage: bench_color
 * [RESULTS.md] (no argument: print only). */
#define _GNU_SOURCE
#include <math.h>
#include <sched.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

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
#define REPS 60
#define NCASES 3
#define GOAL_MS 8.0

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

/* One run of job j: its wall time, and the CPU time of its tasks together. */
static void run_job(struct rd_pool *pool, struct job *j, double *wall, double *cpu)
{
	double t0 = rd_time_now(), c = 0;
	rd_pool_run(pool, j->tasks, encode_task, j);
	*wall = rd_time_now() - t0;
	for (int k = 0; k < j->tasks; k++)
		c += j->cpu[k];
	*cpu = c;
}

struct stats {
	double best, median, cpu; /* wall best, wall median, least CPU */
};

static struct stats stats_of(double *wall, const double *cpu, int n)
{
	struct stats st = {0, 0, 1e30};
	for (int i = 0; i < n; i++)
		st.cpu = cpu[i] < st.cpu ? cpu[i] : st.cpu;
	qsort(wall, (size_t)n, sizeof(wall[0]), cmp_double);
	st.best = wall[0];
	st.median = wall[n / 2];
	return st;
}

/* --- the machine --- */

static void cpu_model(char *out, size_t cap, int *vm)
{
	FILE *f = fopen("/proc/cpuinfo", "r");
	char line[4096];
	int got = 0;
	snprintf(out, cap, "unknown CPU");
	*vm = 0;
	if (!f)
		return;
	while (fgets(line, sizeof(line), f)) {
		char *colon = strchr(line, ':');
		if (!colon)
			continue;
		if (!got && strncmp(line, "model name", 10) == 0) {
			colon++;
			colon += strspn(colon, " \t");
			colon[strcspn(colon, "\n")] = 0;
			snprintf(out, cap, "%s", colon);
			got = 1;
		} else if (strncmp(line, "flags", 5) == 0 && strstr(colon, " hypervisor")) {
			*vm = 1;
		}
	}
	fclose(f);
}

/* The machine's CPU time so far, in seconds: busy (user, nice, system,
 * irq, softirq: every process's) and stolen by the hypervisor. */
struct cpu_stat {
	double busy, steal;
};

static struct cpu_stat cpu_stat_now(void)
{
	struct cpu_stat st = {0, 0};
	unsigned long long v[8] = {0};
	double tick = (double)sysconf(_SC_CLK_TCK);
	FILE *f = fopen("/proc/stat", "r");
	if (!f)
		return st;
	if (fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3],
		   &v[4], &v[5], &v[6], &v[7]) == 8) {
		st.busy = (double)(v[0] + v[1] + v[2] + v[5] + v[6]) / tick;
		st.steal = (double)v[7] / tick;
	}
	fclose(f);
	return st;
}

static double process_cpu_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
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
	char date[64], model[256];
	double load[3] = {0, 0, 0};
	int vm;
	time_t now = time(NULL);
	static const struct {
		enum rd_display d;
		enum rd_frame_format f;
	} cases[NCASES] = {{RD_DISPLAY_SDR_SRGB, RD_FRAME_RGBA8},
			   {RD_DISPLAY_HDR10_1000, RD_FRAME_RGB10A2},
			   {RD_DISPLAY_SCRGB, RD_FRAME_RGBA16F}};
	static struct rd_lut3d lut[NCASES];
	static struct rd_aces aces[NCASES];
	static double wall[NCASES][2][REPS], cpus[NCASES][2][REPS];
	double bake_ms[NCASES];

	strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S %Z", localtime(&now));
	cpu_model(model, sizeof(model), &vm);
	if (getloadavg(load, 3) < 0)
		load[0] = load[1] = load[2] = -1;
	int threads = allowed_cpus(), online = (int)sysconf(_SC_NPROCESSORS_ONLN);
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

	/* Bake each display's LUT (timed) */
	for (int k = 0; k < NCASES; k++) {
		struct rd_display_params p;
		rd_display_params_default(cases[k].d, &p);
		if (rd_aces_init(&aces[k], RD_SPACE_REC709, &p, &err) ||
		    rd_lut3d_init(&lut[k], &aces[k], RD_LUT3D_SIZE, &err)) {
			fprintf(stderr, "bench_color: %s\n", err.msg);
			return 1;
		}
		struct bake bk = {&lut[k], 4 * threads};
		double t0 = rd_time_now();
		rd_pool_run(pool, bk.tasks, bake_task, &bk);
		bake_ms[k] = (rd_time_now() - t0) * 1e3;
	}

	/* Time the encoder, with light levels (as the service) and without,
	 * the cases' runs interleaved; meanwhile watch what else runs */
	struct cpu_stat m0 = cpu_stat_now();
	double p0 = process_cpu_now(), w0 = rd_time_now();
	for (int r = 0; r < REPS; r++)
		for (int k = 0; k < NCASES; k++)
			for (int l = 0; l < 2; l++) {
				struct job j = {&lut[k], &aces[k], rgb,     signal, out, cases[k].f,
						4 * threads, l ? lv : NULL, cpu};
				run_job(pool, &j, &wall[k][l][r], &cpus[k][l][r]);
			}
	struct cpu_stat m1 = cpu_stat_now();
	double span = rd_time_now() - w0, own = process_cpu_now() - p0;
	double others = (m1.busy - m0.busy - own) / span, steal = (m1.steal - m0.steal) / span;
	others = others > 0 ? others : 0;

	emit("## Colour pipeline (1920x1080, %d threads)\n\n", threads);
	emit("Reproduce with `make bench` (or `build/tests/bench/bench_color tests/bench/RESULTS.md`, "
	     "which rewrites only this section; under `taskset` it uses the CPUs it is given). %s. "
	     "Machine: %s, %d CPUs online%s, %d used here (%s); load average %.2f %.2f %.2f at the "
	     "start. While the runs were timed (%.1f s), other processes used %.2f CPUs and the "
	     "hypervisor took %.2f (steal), out of %d.\n\n",
	     date, model, online, vm ? " (a virtual machine)" : "", threads,
	     rd_frame__have_avx2() ? "AVX2 path" : "no AVX2: scalar path", load[0], load[1], load[2],
	     span, others, steal, online);
	emit("The frame is the Cornell box rendered at 960x540, 8 spp, each pixel doubled (a "
	     "progressive frame's noise and coherence), times 0.5. \"LUT pipeline\": exposure, the "
	     "%d^3 LUT (tetrahedral), dither, quantisation and the frame's light levels (MaxCLL, "
	     "FALL), as the service encodes a frame (`rd_frame_encode_rows`, rows split into %d "
	     "tasks on the pool); best and median of %d runs, the runs of all rows and both "
	     "variants taken in turn (the best is the figure: other work on the machine only adds "
	     "time); \"CPU ms\": the least CPU time of a run's tasks together (a busy machine "
	     "inflates it less than the wall time, but a stolen or shared core still does); with "
	     "%d free cores the wall time is about CPU / %d. \"no levels\": the same without light "
	     "levels, best. \"analytic\": `rd_aces_image` in double precision on the same rows "
	     "(signal only, no quantisation), one run. LUT error: |signal the encoder quantises - "
	     "analytic signal| over all pixels and channels, in display signal units (1/255 is one "
	     "8-bit step, 1/1023 one 10-bit step): for RGBA8 and RGB10A2 the AVX2 path's 16-bit "
	     "nodes and 14-bit weights (`rd_frame__signal_avx2`) where the CPU has AVX2, for scRGB "
	     "the float nodes. Code error: the largest |code - analytic signal * (2^bits - 1)| of "
	     "the encoded frame (dither of one step included). Goal: <= %.0f ms for SDR and for "
	     "PQ.\n\n",
	     RD_LUT3D_SIZE, 4 * threads, REPS, threads, threads, GOAL_MS);
	emit("| display | format | LUT bake ms | LUT pipeline ms best (median) | Mpixels/s | CPU ms | "
	     "no levels ms (CPU) | analytic ms | LUT error mean | p99 | max | code error max |\n"
	     "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
	struct stats goal[2];
	for (int k = 0; k < NCASES; k++) {
		struct stats st = stats_of(wall[k][1], cpus[k][1], REPS);
		struct stats nl = stats_of(wall[k][0], cpus[k][0], REPS);
		if (k < 2)
			goal[k] = st;

		/* the analytic signal, then the encoded frame again (the
		 * timed runs' last one was this case's) */
		struct job j = {&lut[k], &aces[k], rgb, signal, out, cases[k].f, 4 * threads, lv, cpu};
		double t0 = rd_time_now();
		rd_pool_run(pool, j.tasks, analytic_task, &j);
		double analytic_ms = (rd_time_now() - t0) * 1e3;
		rd_pool_run(pool, j.tasks, encode_task, &j);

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
					double v = signal[3 * i + c] < 0 ? 0 : signal[3 * i + c] > 1 ? 1 : signal[3 * i + c];
					double e = fabs((double)((w >> (bits * c)) & (uint32_t)L) - v * L);
					cmax = e > cmax ? e : cmax;
				}
			}
			snprintf(code_err, sizeof(code_err), "%.2f", cmax);
		}
		emit("| %s | %s | %.1f | **%.2f** (%.2f) | %.0f | %.2f | %.2f (%.2f) | %.0f | %.2e | %.2e | "
		     "%.2e | %s |\n",
		     rd_display_name(cases[k].d), rd_frame_format_name(cases[k].f), bake_ms[k],
		     st.best * 1e3, st.median * 1e3, W * H / st.best * 1e-6, st.cpu * 1e3,
		     nl.best * 1e3, nl.cpu * 1e3, analytic_ms, esum / (3.0 * W * H), p99, emax, code_err);
	}

	/* Whether the goal holds on this run */
	int wall_ok = goal[0].best * 1e3 <= GOAL_MS && goal[1].best * 1e3 <= GOAL_MS;
	int cpu_ok = goal[0].cpu * 1e3 / threads <= GOAL_MS && goal[1].cpu * 1e3 / threads <= GOAL_MS;
	emit("\n**Goal (<= %.0f ms, SDR and PQ): %s on this run** (best wall time %.2f ms SDR, "
	     "%.2f ms PQ). ",
	     GOAL_MS, wall_ok ? "met" : "not met", goal[0].best * 1e3, goal[1].best * 1e3);
	if (threads > 1)
		emit("Their CPU time, %.2f / %.2f ms over %d threads, puts a run whose threads each "
		     "have a core at about %.2f / %.2f ms (an estimate: CPU / threads)%s.",
		     goal[0].cpu * 1e3, goal[1].cpu * 1e3, threads, goal[0].cpu * 1e3 / threads,
		     goal[1].cpu * 1e3 / threads,
		     cpu_ok ? ", within the goal" : ", over the goal even so");
	else
		emit("One thread: the CPU time is %.2f / %.2f ms.", goal[0].cpu * 1e3, goal[1].cpu * 1e3);
	emit("%s\n\n",
	     !wall_ok && cpu_ok
		     ? " The wall time misses because the pool's threads did not have the cores: "
		       "other processes and the hypervisor held the CPUs counted above, and a run "
		       "whose second thread waits for a core takes about its whole CPU time."
		     : "");
	emit("The LUT is baked once per display setting (display, blue fix, remap, Y range); "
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
	for (int k = 0; k < NCASES; k++)
		rd_lut3d_release(&lut[k]);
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
