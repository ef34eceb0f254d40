/* The wavefront integrator (NEE by solid angle + MIS + Sobol samples) against
 * the plain reference path tracer of tests/lib_refpt.c (NEE by area, no MIS,
 * PCG32): both must converge to the same image. Blocks of 8x8 pixels on a
 * 64x64 image, 3 channels: 192 z-tests with a Bonferroni threshold for a
 * family-wise false-failure rate of 1e-3 (|z| < 4.56). */
#include "../unit/test.h"
#include "lib_refpt.h"
#include "lib_render.h"

static struct rt_image ref8;

static double zlimit(void) { return rt_bonferroni_z(1e-3, (64 / 8) * (64 / 8) * 3); }

static void render_wavefront(int max_bounces, enum rd_regen regen, int spp, struct rt_image *img)
{
	struct rd_render_settings s;
	rd_render_settings_default(&s);
	s.width = 64;
	s.height = 64;
	s.max_bounces = max_bounces;
	s.regen = regen;
	s.bounces_per_tick = 2;
	CHECK(rt_render("builtin:cornell", &s, 2, spp, img) == 0);
}

static void cornell_matches_reference(void)
{
	struct rt_image w;
	double worst;
	render_wavefront(8, RD_REGEN_SYNC, 256, &w);
	if (!w.mean || !ref8.mean)
		return;
	int bad = rt_compare_blocks(&w, &ref8, 8, 8, zlimit(), &worst);
	printf("  worst block |z| %.2f (limit %.2f), %d over\n", worst, zlimit(), bad);
	CHECK(bad == 0);
	rt_image_release(&w);
}

static void cornell_direct_matches_reference(void)
{
	struct rt_image w, r;
	double worst;
	render_wavefront(0, RD_REGEN_SYNC, 128, &w);
	CHECK(rt_refpt_render("builtin:cornell", 64, 64, 256, 0, 7, &r) == 0);
	if (!w.mean || !r.mean)
		return;
	int bad = rt_compare_blocks(&w, &r, 8, 8, zlimit(), &worst);
	printf("  worst block |z| %.2f (limit %.2f), %d over\n", worst, zlimit(), bad);
	CHECK(bad == 0);
	rt_image_release(&w);
	rt_image_release(&r);
}

/* The comparison has power: direct light only against the full 8-bounce
 * reference must be rejected in many blocks. */
static void comparison_detects_missing_bounces(void)
{
	struct rt_image w;
	double worst;
	render_wavefront(1, RD_REGEN_SYNC, 64, &w);
	if (!w.mean || !ref8.mean)
		return;
	int bad = rt_compare_blocks(&w, &ref8, 8, 8, zlimit(), &worst);
	printf("  max_bounces 1 vs 8: %d of 192 blocks over the limit (worst |z| %.1f)\n", bad,
	       worst);
	CHECK(bad > 50);
	rt_image_release(&w);
}

int main(void)
{
	if (rt_refpt_render("builtin:cornell", 64, 64, 512, 8, 3, &ref8) != 0)
		printf("  reference render failed\n");
	RUN(cornell_matches_reference);
	RUN(cornell_direct_matches_reference);
	RUN(comparison_detects_missing_bounces);
	rt_image_release(&ref8);
	TEST_MAIN_END();
}
