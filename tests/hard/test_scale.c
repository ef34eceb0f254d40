/* Hard cases: the Cornell box far from the origin and at tiny and huge
 * scales renders as at the origin at unit scale. Radiance does not depend
 * on where the box is or how big it is (area lights in nits), so the image
 * mean must agree within 1 % (the tolerance). Every render uses the
 * same seed and pixels, so the same random numbers: a correct renderer's
 * difference is far below each image's own noise (0.5 % at 32x32, 256 spp;
 * measured differences 0.002 %), and a wrong one's is not (before rebasing
 * and the scale-relative ray offset: -57 %, -46 %, +23 %, -48 %). */
#include "../unit/test.h"
#include "lib_hard.h"

static double ref_mean, ref_se;

static double offset[3]; /* the last scene's world_offset */

static int render_box(double scale, const double shift[3], double *mean, double *se,
		      struct rd_render_counters *c)
{
	struct rd_render_settings s;
	struct rt_image img;
	char *json = rt_hard_cornell_json(scale, shift);
	struct rd_scene *sc = json ? rt_hard_parse(json) : NULL;
	free(json);
	if (!sc)
		return -1;
	memcpy(offset, sc->world_offset, sizeof(offset));
	rt_hard_settings(&s, 32, 32);
	s.seed = 5;
	int rc = rt_render_scene(sc, &s, 2, 256, &img);
	rd_scene_destroy(sc);
	if (rc)
		return -1;
	rt_hard_luminance_mean(&img, mean, se);
	*c = img.counters;
	rt_image_release(&img);
	return 0;
}

static void at_origin(void)
{
	double z[3] = {0, 0, 0};
	struct rd_render_counters c;
	CHECK(render_box(1, z, &ref_mean, &ref_se, &c) == 0);
	printf("  origin, unit scale: mean luminance %.5f +- %.5f (%.2f %%)\n", ref_mean, ref_se,
	       100 * ref_se / ref_mean);
	CHECK(ref_se < 0.01 * ref_mean);
	CHECK(c.nan_inf_dropped == 0);
}

static void check_like_origin(double scale, const double shift[3], const char *what)
{
	double m, se;
	struct rd_render_counters c;
	if (!(ref_mean > 0)) {
		CHECK(0);
		return;
	}
	CHECK(render_box(scale, shift, &m, &se, &c) == 0);
	double rel = m / ref_mean - 1;
	printf("  %s: mean luminance %.5f +- %.5f, %+.3f %% from the origin's (limit 1 %%), "
	       "%llu NaN/Inf\n", what, m, se, 100 * rel, (unsigned long long)c.nan_inf_dropped);
	CHECK(fabs(rel) < 0.01);
	CHECK(c.nan_inf_dropped == 0);
}

static void translated_1e5(void)
{
	double t[3] = {1e5, 1e5, 1e5};
	check_like_origin(1, t, "translated by (1e5, 1e5, 1e5)");
	/* rebased: the camera is the stored origin (its JSON origin is
	 * 0.278 * 1 + 1e5, ... in double) */
	CHECK_NEAR(offset[0], 1e5 + 0.278, 1e-6);
	CHECK_NEAR(offset[2], 1e5 - 0.8, 1e-6);
}

static void translated_1e5_negative(void)
{
	double t[3] = {-1e5, 3e4, -1e5};
	check_like_origin(1, t, "translated by (-1e5, 3e4, -1e5)");
}

static void scaled_1e_4(void)
{
	double z[3] = {0, 0, 0};
	check_like_origin(1e-4, z, "scaled by 1e-4");
	CHECK(offset[0] == 0 && offset[1] == 0 && offset[2] == 0); /* not rebased */
}

static void scaled_1e4(void)
{
	double z[3] = {0, 0, 0};
	check_like_origin(1e4, z, "scaled by 1e4");
	CHECK(offset[2] != 0); /* the camera is 8000 m out: rebased */
}

static void scaled_1e_4_far(void)
{
	double t[3] = {10, -10, 10};
	check_like_origin(1e-4, t, "scaled by 1e-4, 10 m from the origin");
}

int main(void)
{
	RUN(at_origin);
	RUN(translated_1e5);
	RUN(translated_1e5_negative);
	RUN(scaled_1e_4);
	RUN(scaled_1e4);
	RUN(scaled_1e_4_far);
	TEST_MAIN_END();
}
