/* Regeneration modes, bounces per tick and threads: sync and continuous
 * converge to the same image; the image is bit-identical for 1 and 2
 * threads (same seed); sync mode gives exactly N samples a pixel. */
#include "../unit/test.h"
#include "lib_render.h"

static void settings(struct rd_render_settings *s, enum rd_regen regen, int bpt)
{
	rd_render_settings_default(s);
	s->width = 64;
	s->height = 64;
	s->regen = regen;
	s->bounces_per_tick = bpt;
}

/* 192 block z-tests, family-wise false-failure rate 1e-3 (Bonferroni). */
static void sync_and_continuous_agree(void)
{
	struct rd_render_settings s;
	struct rt_image a, b;
	double worst, zmax = rt_bonferroni_z(1e-3, 192);
	settings(&s, RD_REGEN_SYNC, 1);
	CHECK(rt_render("builtin:cornell", &s, 2, 256, &a) == 0);
	settings(&s, RD_REGEN_CONTINUOUS, 3);
	s.seed = 99;
	CHECK(rt_render("builtin:cornell", &s, 2, 256, &b) == 0);
	if (!a.mean || !b.mean)
		return;
	int bad = rt_compare_blocks(&a, &b, 8, 8, zmax, &worst);
	printf("  worst block |z| %.2f (limit %.2f)\n", worst, zmax);
	CHECK(bad == 0);
	rt_image_release(&a);
	rt_image_release(&b);
}

static void same_image(enum rd_regen regen, int bpt)
{
	struct rd_render_settings s;
	struct rt_image a, b;
	settings(&s, regen, bpt);
	CHECK(rt_render("builtin:cornell", &s, 1, 8, &a) == 0);
	CHECK(rt_render("builtin:cornell", &s, 2, 8, &b) == 0);
	if (!a.mean || !b.mean)
		return;
	size_t n = (size_t)a.width * (size_t)a.height;
	CHECK(memcmp(a.mean, b.mean, 3 * n * sizeof(float)) == 0);
	CHECK(memcmp(a.var, b.var, 3 * n * sizeof(float)) == 0);
	CHECK(memcmp(a.count, b.count, n * sizeof(uint32_t)) == 0);
	CHECK(a.counters.extension_rays == b.counters.extension_rays);
	CHECK(a.counters.shadow_rays == b.counters.shadow_rays);
	rt_image_release(&a);
	rt_image_release(&b);
}

static void threads_bit_identical_sync(void) { same_image(RD_REGEN_SYNC, 1); }
static void threads_bit_identical_continuous(void) { same_image(RD_REGEN_CONTINUOUS, 2); }

/* In sync mode a path's samples depend only on (pixel, sample index), so
 * the number of bounces a tick advances cannot change the image. */
static void sync_bounces_per_tick_bit_identical(void)
{
	struct rd_render_settings s;
	struct rt_image a, b;
	settings(&s, RD_REGEN_SYNC, 1);
	CHECK(rt_render("builtin:cornell", &s, 2, 4, &a) == 0);
	settings(&s, RD_REGEN_SYNC, 5);
	CHECK(rt_render("builtin:cornell", &s, 2, 4, &b) == 0);
	if (!a.mean || !b.mean)
		return;
	CHECK(memcmp(a.mean, b.mean, 3 * 64 * 64 * sizeof(float)) == 0);
	rt_image_release(&a);
	rt_image_release(&b);
}

static void sync_gives_exact_spp(void)
{
	struct rd_render_settings s;
	struct rt_image a;
	settings(&s, RD_REGEN_SYNC, 2);
	CHECK(rt_render("builtin:cornell", &s, 2, 7, &a) == 0);
	if (!a.count)
		return;
	int exact = 1;
	for (int i = 0; i < 64 * 64; i++)
		exact &= a.count[i] == 7;
	CHECK(exact);
	CHECK(a.counters.paths == 7 * 64 * 64);
	CHECK(a.counters.camera_rays == 7 * 64 * 64);
	rt_image_release(&a);
}

/* Continuous: per-pixel counts vary, the mean reaches the target, and
 * every started path is finished (drained) before the render stops. */
static void continuous_reaches_mean_spp(void)
{
	struct rd_render_settings s;
	struct rt_image a;
	settings(&s, RD_REGEN_CONTINUOUS, 2);
	CHECK(rt_render("builtin:cornell", &s, 2, 16, &a) == 0);
	if (!a.count)
		return;
	uint64_t total = 0;
	uint32_t lo = UINT32_MAX, hi = 0;
	for (int i = 0; i < 64 * 64; i++) {
		total += a.count[i];
		lo = a.count[i] < lo ? a.count[i] : lo;
		hi = a.count[i] > hi ? a.count[i] : hi;
	}
	printf("  continuous: mean %.2f spp, min %u, max %u\n", (double)total / 4096, lo, hi);
	CHECK(total >= 16 * 4096);
	CHECK(total < 18 * 4096);
	CHECK(hi > lo);
	CHECK(a.counters.camera_rays == total);
	rt_image_release(&a);
}

int main(void)
{
	RUN(sync_and_continuous_agree);
	RUN(threads_bit_identical_sync);
	RUN(threads_bit_identical_continuous);
	RUN(sync_bounces_per_tick_bit_identical);
	RUN(sync_gives_exact_spp);
	RUN(continuous_reaches_mean_spp);
	TEST_MAIN_END();
}
