/* The white furnace: a closed sphere of albedo 0.5 emitting 1 inside, seen
 * from its centre. Every pixel converges to 1 / (1 - 0.5) = 2 with unbounded
 * bounces, and to 1 + 0.5 + 0.25 + 0.125 + 0.0625 = 1.9375 with
 * max_bounces 3 (direct emission plus four reflections). */
#include "../unit/test.h"
#include "lib_render.h"

/* Checks every pixel and the image mean against `expect`. Per pixel: |z| <
 * the Bonferroni threshold for 3 * W * H tests at a family-wise false
 * failure rate of 1e-4; image mean: |z| < 4.4 (two-sided 1e-5) and also
 * within 0.2 % (the test must be sharp, not only consistent). */
static void check_furnace(int max_bounces, double expect, enum rd_regen regen)
{
	struct rd_render_settings s;
	struct rt_image img;
	rd_render_settings_default(&s);
	s.width = 32;
	s.height = 32;
	s.max_bounces = max_bounces;
	s.regen = regen;
	s.bounces_per_tick = 3;
	CHECK(rt_render("builtin:furnace", &s, 2, 256, &img) == 0);
	if (!img.mean)
		return;
	int n = img.width * img.height, bad = 0;
	double zmax = rt_bonferroni_z(1e-4, 3 * n), worst = 0;
	for (int i = 0; i < 3 * n; i++) {
		double sd = sqrt(img.var[i]);
		double z = sd > 0 ? fabs(img.mean[i] - expect) / sd : fabs(img.mean[i] - expect) * 1e9;
		if (z > worst)
			worst = z;
		if (z > zmax)
			bad++;
	}
	printf("  max_bounces %d: worst pixel |z| %.2f (limit %.2f)\n", max_bounces, worst, zmax);
	CHECK(bad == 0);
	for (int c = 0; c < 3; c++) {
		double m, se;
		rt_image_channel_mean(&img, c, &m, &se);
		printf("  channel %d mean %.6f +- %.6f (expect %.4f)\n", c, m, se, expect);
		CHECK(fabs(m - expect) <= 4.4 * se + 1e-6);
		CHECK_NEAR(m, expect, 0.002 * expect);
	}
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

static void furnace_unbounded_sync(void) { check_furnace(-1, 2.0, RD_REGEN_SYNC); }
static void furnace_unbounded_continuous(void) { check_furnace(-1, 2.0, RD_REGEN_CONTINUOUS); }
static void furnace_three_bounces(void) { check_furnace(3, 1.9375, RD_REGEN_SYNC); }
static void furnace_direct_only(void) { check_furnace(0, 1.5, RD_REGEN_SYNC); }

int main(void)
{
	RUN(furnace_unbounded_sync);
	RUN(furnace_unbounded_continuous);
	RUN(furnace_three_bounces);
	RUN(furnace_direct_only);
	TEST_MAIN_END();
}
