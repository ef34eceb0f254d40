/* Benchmark of the frame colour pipeline: a resolved 1920x1080 float image
 * through exposure, the baked 65^3 display LUT, dither and quantisation, on
 * all threads (rows split between pool tasks), for an SDR (sRGB, RGBA8), an
 * HDR10 (1000 nit PQ, RGB10A2) and an scRGB (RGBA16F) frame; next to it the
 * analytic transform (rd_aces_image) and the LUT's error against it on the
 * same pixels. Writes the "## Colour pipeline" section of
 * tests/bench/RESULTS.md (the rest of the file is kept).
 * Usage: bench_color [RESULTS.md] (no argument: print only). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "color/aces.h"
#include "color/frame.h"
#include "color/lut3d.h"
#include "core/pool.h"
#include "core/time.h"
#include "lib_bench.h"
#include "lib_render.h"

#define W 1920
#define H 1080
#define REPS 15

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
};

static void encode_task(void *ctx, int task, int worker)
{
	struct job *j = ctx;
	int y0 = H * task / j->tasks, y1 = H * (task + 1) / j->tasks;
	(void)worker;
	rd_frame_encode_rows(j->lut, 1.0f, j->rgb, W, y0, y1, 7, j->fmt, j->out,
			     W * rd_frame_format_bytes(j->fmt), NULL);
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
	int threads = rd_pool_cpu_count();
	if (rd_pool_create(&pool, threads, &err)) {
		fprintf(stderr, "bench_color: %s\n", err.msg);
		return 1;
	}
	float *rgb = test_image(), *signal = malloc(3 * sizeof(float) * W * H);
	void *out = malloc(8 * (size_t)W * H);
	if (!rgb || !signal || !out) {
		fprintf(stderr, "bench_color: setup failed\n");
		return 1;
	}

	emit("## Colour pipeline (1920x1080, %d threads)\n\n", threads);
	emit("Reproduce with `make bench` (or `build/tests/bench/bench_color tests/bench/RESULTS.md`, "
	     "which rewrites only this section). %s. The frame is the Cornell box rendered at "
	     "960x540, 8 spp, each pixel doubled (a progressive frame's noise and coherence), times "
	     "0.5. \"LUT pipeline\": exposure, the %d^3 LUT (tetrahedral), dither, quantisation "
	     "(`rd_frame_encode_rows`), rows split into %d tasks on the pool; best of %d. "
	     "\"analytic\": `rd_aces_image` in double precision on the same rows (signal only, no "
	     "quantisation), one run. LUT error: |LUT signal - analytic signal| over all pixels "
	     "and channels, in display signal units (1/255 is one 8-bit step). Goal: <= 8 ms for "
	     "SDR and for PQ.\n\n",
	     date, RD_LUT3D_SIZE, 4 * threads, REPS);
	emit("| display | format | LUT bake ms | LUT pipeline ms | Mpixels/s | analytic ms | "
	     "LUT error max | LUT error mean |\n|---|---|--:|--:|--:|--:|--:|--:|\n");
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

		struct job j = {&lut, &a, rgb, signal, out, cases[k].f, 4 * threads};
		double best = 1e30;
		for (int r = 0; r < REPS; r++) {
			t0 = rd_time_now();
			rd_pool_run(pool, j.tasks, encode_task, &j);
			double t = rd_time_now() - t0;
			best = t < best ? t : best;
		}
		t0 = rd_time_now();
		rd_pool_run(pool, j.tasks, analytic_task, &j);
		double analytic_ms = (rd_time_now() - t0) * 1e3;

		double emax = 0, esum = 0;
		for (size_t i = 0; i < (size_t)W * H; i++) {
			float s[3];
			rd_lut3d_apply(&lut, rgb + 3 * i, s);
			for (int c = 0; c < 3; c++) {
				double e = fabs((double)s[c] - signal[3 * i + c]);
				emax = e > emax ? e : emax;
				esum += e;
			}
		}
		emit("| %s | %s | %.1f | **%.2f** | %.0f | %.0f | %.2e | %.2e |\n",
		     rd_display_name(cases[k].d), rd_frame_format_name(cases[k].f), bake_ms,
		     best * 1e3, W * H / best * 1e-6, analytic_ms, emax, esum / (3.0 * W * H));
		rd_lut3d_release(&lut);
	}
	emit("\nThe LUT is baked once per display setting (display, blue fix, remap, Y range); "
	     "exposure is applied before it, so exposure edits need no new bake. Its error on "
	     "random colours, saturated ones at the gamut's edge included, is measured by "
	     "`tests/unit/color/test_lut3d.c`: means 3.5e-4 .. 5.4e-4, 99th percentile under "
	     "1/255, the worst 0.004 (PQ) to 0.046 (BT.1886) where the display clips a "
	     "saturated colour's darkest channel.\n\n");
	free(rgb);
	free(signal);
	free(out);
	rd_pool_destroy(pool);
	if (path && rt_bench_write_section(path, "## Colour pipeline", section, section_len)) {
		fprintf(stderr, "bench_color: cannot write %s\n", path);
		return 1;
	}
	return 0;
}
