/* Hard cases of sampling: 1e6 samples per pixel accumulated on a tiny
 * image without drift, and NaN/Inf samples caught and counted, never
 * accumulated. */
#include "../unit/test.h"
#include "lib_hard.h"

/* a one-pixel image is one chunk: a second thread would only wait */
#define THREADS 1

/* A plane of albedo 0.3 under a background of 1, seen from above: every
 * sample is exactly 0.3f (cosine sampling's weight is the albedo, and the
 * bounce sees the background), so after 1e6 of them on a 1x1 image
 * the mean must still be 0.3f to float rounding of the final
 * division (1e-7). A float accumulator would be off by 1.5e-3 (measured:
 * its steps are 0.03 at 3e5); the sum of squares must give a variance of
 * exactly 0 to the same precision (no cancellation below 0). */
static void million_spp_constant(void)
{
	const char *json =
		"{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":10},"
		"\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[0.3,0.3,0.3]}},"
		"\"shapes\":[{\"material\":\"w\",\"quads\":[[[-10,0,-10],[-10,0,10],[10,0,10],[10,0,-10]]]}],"
		"\"background\":[1,1,1]}";
	struct rd_scene *sc = rt_hard_parse(json);
	struct rd_render_settings s;
	struct rt_image img;
	if (!sc) {
		CHECK(0);
		return;
	}
	rt_hard_settings(&s, 1, 1);
	s.regen = RD_REGEN_CONTINUOUS;
	s.bounces_per_tick = 64;
	CHECK(rt_render_scene(sc, &s, THREADS, 1000000, &img) == 0);
	rd_scene_destroy(sc);
	if (!img.mean)
		return;
	double worst = 0, vmax = 0;
	uint32_t nmin = UINT32_MAX;
	for (int i = 0; i < 1; i++) {
		nmin = img.count[i] < nmin ? img.count[i] : nmin;
		for (int c = 0; c < 3; c++) {
			worst = fmax(worst, fabs(img.mean[3 * i + c] / 0.3f - 1));
			vmax = fmax(vmax, fabs(img.var[3 * i + c]));
		}
	}
	printf("  1x1 at %u spp: worst relative error %.2g, largest |variance of the mean| %.2g, "
	       "%.2f s\n", nmin, worst, vmax, img.seconds);
	CHECK(nmin >= 1000000);
	CHECK(worst < 1e-7);
	CHECK(vmax < 1e-12);
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

/* The Cornell box on one pixel (the whole view) at 1e6 spp (Sobol, the
 * default) against an independent reference at 250000 spp (hashed random
 * numbers, another seed): each channel within the Bonferroni z for 3
 * tests at a family-wise false-failure rate of 1e-3. A sampler whose high sample
 * indices repeated or correlated, or an accumulator that lost precision,
 * would drift away from the reference as samples pile up. */
static void million_spp_cornell(void)
{
	struct rd_render_settings s;
	struct rt_image a, b;
	rt_hard_settings(&s, 1, 1);
	s.regen = RD_REGEN_CONTINUOUS;
	s.bounces_per_tick = 64;
	CHECK(rt_render("builtin:cornell", &s, THREADS, 1000000, &a) == 0);
	s.sampler = RD_SAMPLER_RANDOM;
	s.seed = 77;
	CHECK(rt_render("builtin:cornell", &s, THREADS, 250000, &b) == 0);
	if (!a.mean || !b.mean)
		return;
	double zmax = rt_bonferroni_z(1e-3, 3), worst = 0;
	for (int i = 0; i < 3; i++) {
		double z = fabs(a.mean[i] - b.mean[i]) / sqrt(a.var[i] + b.var[i]);
		worst = fmax(worst, z);
		CHECK(a.var[i] > 0 && isfinite(a.var[i]));
	}
	printf("  Cornell 1x1: %u spp vs %u spp: worst |z| %.2f (limit %.2f); pixel 0 %.5f %.5f %.5f "
	       "vs %.5f %.5f %.5f; %.2f s + %.2f s\n", a.count[0], b.count[0], worst, zmax,
	       a.mean[0], a.mean[1], a.mean[2], b.mean[0], b.mean[1], b.mean[2], a.seconds, b.seconds);
	CHECK(worst < zmax);
	CHECK(a.count[0] >= 1000000);
	CHECK(a.counters.nan_inf_dropped == 0 && b.counters.nan_inf_dropped == 0);
	rt_image_release(&a);
	rt_image_release(&b);
}

/* NaN/Inf samples: an 8x8 view straight down on two coplanar quads that
 * meet under the middle of the image: the left one white (0.5) under a
 * background of 1, the right one emitting +Inf (set after loading, which
 * refuses it). No path can cross from one to the other (bounces leave
 * upwards), so exactly the right half's samples are Inf: all dropped and
 * counted, none accumulated (those pixels keep 0 samples), and the left
 * half is exactly 0.5 (one ulp). Both sync and continuous. */
static void nan_inf_caught(enum rd_regen regen)
{
	const char *json =
		"{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":10},"
		"\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]},"
		"\"bad\":{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}},"
		"\"shapes\":[{\"material\":\"w\",\"quads\":[[[0,0,-1],[0,0,1],[1,0,1],[1,0,-1]]]},"
		"{\"material\":\"bad\",\"quads\":[[[-1,0,-1],[-1,0,1],[0,0,1],[0,0,-1]]]}],"
		"\"background\":[1,1,1]}";
	struct rd_scene *sc = rt_hard_parse(json);
	struct rd_render_settings s;
	struct rt_image img;
	const int spp = 64;
	if (!sc) {
		CHECK(0);
		return;
	}
	long bad = rd_scene_builder_find_material(&(struct rd_scene_builder){.scene = sc}, "bad");
	CHECK(bad >= 0);
	if (bad < 0)
		return;
	sc->materials[bad].radiance = rd_v3(INFINITY, INFINITY, INFINITY);
	rt_hard_settings(&s, 8, 8);
	s.regen = regen;
	CHECK(rt_render_scene(sc, &s, 2, spp, &img) == 0);
	if (!img.mean) {
		rd_scene_destroy(sc);
		return;
	}
	/* which half is which on screen: the camera's right is forward x up
	 * = (0,-1,0) x (0,0,1) = (-1,0,0), so +x (white) is on the left */
	int left_ok = 1, right_empty = 1;
	uint64_t left_samples = 0;
	for (int y = 0; y < 8; y++)
		for (int x = 0; x < 8; x++) {
			int i = y * 8 + x;
			if (x < 4) {
				left_samples += img.count[i];
				for (int c = 0; c < 3; c++)
					left_ok &= fabs(img.mean[3 * i + c] - 0.5) <= 1e-7;
			} else {
				right_empty &= img.count[i] == 0 && img.mean[3 * i] == 0;
			}
		}
	printf("  %s: %llu deposited, %llu NaN/Inf dropped (want %d each), left half exactly 0.5: "
	       "%s, right half empty: %s\n", regen == RD_REGEN_SYNC ? "sync" : "continuous",
	       (unsigned long long)img.counters.paths,
	       (unsigned long long)img.counters.nan_inf_dropped, 32 * spp, left_ok ? "yes" : "no",
	       right_empty ? "yes" : "no");
	CHECK(left_ok && right_empty);
	CHECK(left_samples == img.counters.paths);
	if (regen == RD_REGEN_SYNC) {
		CHECK(img.counters.paths == 32u * spp);
		CHECK(img.counters.nan_inf_dropped == 32u * spp);
	} else {
		CHECK(img.counters.nan_inf_dropped >= 32u * spp);
		CHECK(img.counters.paths >= 32u * spp);
	}
	rt_image_release(&img);
	rd_scene_destroy(sc);
}

static void nan_inf_sync(void) { nan_inf_caught(RD_REGEN_SYNC); }
static void nan_inf_continuous(void) { nan_inf_caught(RD_REGEN_CONTINUOUS); }

int main(void)
{
	RUN(million_spp_constant);
	RUN(million_spp_cornell);
	RUN(nan_inf_sync);
	RUN(nan_inf_continuous);
	TEST_MAIN_END();
}
