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

/* Nine small lights instead of the one: the renderer then chooses lights
 * with the light tree (importance at the shading point), the reference
 * uniformly. Written to a file in build/ for the reference loader. */
static void many_lights_match_reference(void)
{
	char json[8192];
	size_t n = 0;
	FILE *f;
	n += (size_t)snprintf(json + n, sizeof(json) - n,
		"{\"camera\":{\"origin\":[0.278,0.273,-0.8],\"target\":[0.278,0.273,0],\"up\":[0,1,0],\"vfov_deg\":39.3},"
		"\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[0.7,0.7,0.7]},"
		"\"r\":{\"type\":\"lambert\",\"albedo\":[0.6,0.1,0.1]}},"
		"\"shapes\":[{\"material\":\"w\",\"quads\":[[[0.556,0,0],[0,0,0],[0,0,0.56],[0.556,0,0.56]],"
		"[[0.556,0.549,0],[0.556,0.549,0.56],[0,0.549,0.56],[0,0.549,0]],"
		"[[0.556,0,0.56],[0,0,0.56],[0,0.549,0.56],[0.556,0.549,0.56]]]},"
		"{\"material\":\"r\",\"quads\":[[[0.556,0,0],[0.556,0,0.56],[0.556,0.549,0.56],[0.556,0.549,0]],"
		"[[0.2,0,0.2],[0.2,0.2,0.2],[0.35,0.2,0.2],[0.35,0,0.2]]]}],\"lights\":[");
	for (int k = 0; k < 9; k++) {
		float x = 0.1f + 0.17f * (float)(k % 3), z = 0.1f + 0.17f * (float)(k / 3);
		float rad = 5.0f + 10.0f * (float)k;
		n += (size_t)snprintf(json + n, sizeof(json) - n,
			"%s{\"type\":\"quad\",\"radiance\":[%g,%g,%g],\"quad\":[[%g,0.548,%g],[%g,0.548,%g],[%g,0.548,%g],[%g,0.548,%g]]}",
			k ? "," : "", rad, rad, rad, x, z, x + 0.05f, z, x + 0.05f, z + 0.05f, x, z + 0.05f);
	}
	n += (size_t)snprintf(json + n, sizeof(json) - n, "]}");
	f = fopen("build/test_manylights.json", "w");
	if (!f) {
		CHECK(0);
		return;
	}
	fputs(json, f);
	fclose(f);

	struct rd_render_settings s;
	struct rt_image w, ref;
	double worst;
	rd_render_settings_default(&s);
	s.width = s.height = 64;
	CHECK(rt_render("build/test_manylights.json", &s, 2, 256, &w) == 0);
	CHECK(rt_refpt_render("build/test_manylights.json", 64, 64, 512, 8, 5, &ref) == 0);
	remove("build/test_manylights.json");
	if (!w.mean || !ref.mean)
		return;
	int bad = rt_compare_blocks(&w, &ref, 8, 8, zlimit(), &worst);
	printf("  9 lights (light tree): worst block |z| %.2f (limit %.2f), %d over\n", worst, zlimit(), bad);
	CHECK(bad == 0);
	rt_image_release(&w);
	rt_image_release(&ref);
}

int main(void)
{
	if (rt_refpt_render("builtin:cornell", 64, 64, 512, 8, 3, &ref8) != 0)
		printf("  reference render failed\n");
	RUN(cornell_matches_reference);
	RUN(cornell_direct_matches_reference);
	RUN(comparison_detects_missing_bounces);
	RUN(many_lights_match_reference);
	rt_image_release(&ref8);
	TEST_MAIN_END();
}
