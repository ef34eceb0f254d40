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

#include <unistd.h>

static double ref_mean, ref_se;

static double offset[3]; /* the last scene's world_offset */
static double clip;      /* the camera's near clip at unit scale (0: none) */

static int render_box(double scale, const double shift[3], double *mean, double *se,
		      struct rd_render_counters *c)
{
	struct rd_render_settings s;
	struct rt_image img;
	char *json = rt_hard_cornell_json_clip(scale, shift, clip);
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

/* The camera's near clip scaled with the scene: at 1.2 m (the box's
 * front edge is 0.8 m away, its back wall 1.36 m) the clip takes the near
 * parts of the walls, floor and ceiling out and the image darkens; the
 * same clip scaled by 1e-4 and 1e4 (and with the box 1e5 m out) gives the
 * same image mean within 1 %; at 2 m nothing is left but the black
 * background. Without a near clip the means would be the unclipped ones;
 * an unscaled clip would cut all (1e-4) or nothing (1e4). */
static void near_clip_scaled(void)
{
	double z[3] = {0, 0, 0}, t[3] = {1e5, -1e5, 1e5}, m1, se1, m, se;
	struct rd_render_counters c;
	if (!(ref_mean > 0)) {
		CHECK(0);
		return;
	}
	clip = 1.2;
	CHECK(render_box(1, z, &m1, &se1, &c) == 0);
	printf("  near clip 1.2 m: mean luminance %.5f +- %.5f (unclipped %.5f)\n", m1, se1,
	       ref_mean);
	CHECK(m1 < 0.9 * ref_mean && m1 > 0.05 * ref_mean);
	const double scales[] = {1e-4, 1e4, 1};
	const double *shifts[] = {z, z, t};
	for (int k = 0; k < 3; k++) {
		CHECK(render_box(scales[k], shifts[k], &m, &se, &c) == 0);
		printf("  near clip scaled by %g%s: mean %.5f, %+.3f %% (limit 1 %%)\n", scales[k],
		       k == 2 ? ", 1e5 m out" : "", m, 100 * (m / m1 - 1));
		CHECK(fabs(m / m1 - 1) < 0.01);
	}
	clip = 2.0;
	CHECK(render_box(1e4, z, &m, &se, &c) == 0);
	printf("  near clip 2 m (scaled by 1e4): mean %.3g\n", m);
	CHECK(m == 0);
	clip = 0;
}

/* Models placed 1e5 m out by a transform (object and matrix forms, and
 * an untransformed one) are rebased like shapes: their stored vertices are the exact differences (to float
 * rounding of numbers near 1, 1e-7), not 8 mm steps; an untransformed
 * model near the world origin lands 1e5 m from the camera. */
static void model_rebased(void)
{
	char dir[] = "/tmp/rayd_hard_XXXXXX", path[256];
	struct rd_scene *s = NULL;
	struct rd_error err = {0};
	FILE *f;
	if (!mkdtemp(dir)) {
		CHECK(0);
		return;
	}
	snprintf(path, sizeof(path), "%s/q.obj", dir);
	CHECK((f = fopen(path, "w")) != NULL);
	if (!f)
		return;
	fputs("v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nf 1 3 2\nf 1 4 3\n", f);
	fclose(f);
	snprintf(path, sizeof(path), "%s/scene.json", dir);
	CHECK((f = fopen(path, "w")) != NULL);
	if (!f)
		return;
	fputs("{\"camera\":{\"origin\":[100000.25,100001,100000.125],\"target\":[100000.25,100000,"
	      "100000.125],\"up\":[0,0,1],\"vfov_deg\":40},\"materials\":{\"w\":{\"type\":\"lambert\"}},"
	      "\"models\":[{\"file\":\"q.obj\",\"material\":\"w\",\"transform\":{\"translate\":[100000.3,"
	      "100000,100000.1]}},{\"file\":\"q.obj\",\"material\":\"w\",\"transform\":[1,0,0,100000.3,"
	      "0,1,0,100000,0,0,1,100000.1,0,0,0,1]},{\"file\":\"q.obj\",\"material\":\"w\"}]}", f);
	fclose(f);
	CHECK(rd_scene_load(path, &s, &err) == RD_OK);
	if (!s) {
		printf("  %s\n", err.msg);
		return;
	}
	/* x of the first two models' vertices: +-1 + 100000.3 - 100000.25;
	 * z: +-1 + 100000.1 - 100000.125; the third's: +-1 - 100000.25 */
	double worst = 0;
	CHECK(s->nvertices >= 12);
	for (size_t v = 0; v < s->nvertices; v++) {
		const float *p = s->positions + 3 * v;
		int third = v >= 2 * s->nvertices / 3;
		double x0 = third ? -100000.25 : 0.05, z0 = third ? -100000.125 : -0.025;
		double dx = fmin(fabs(p[0] - (x0 - 1)), fabs(p[0] - (x0 + 1)));
		double dz = fmin(fabs(p[2] - (z0 - 1)), fabs(p[2] - (z0 + 1)));
		double dy = fabs(p[1] - (third ? -100001.0 : -1.0));
		if (!third)
			worst = fmax(worst, fmax(dx, fmax(dy, dz)));
		else /* stored 1e5 m from the camera: to float's 8 mm */
			CHECK(fmax(dx, fmax(dy, dz)) <= 8e-3);
	}
	printf("  models 1e5 m out: worst stored-vertex error %.2g m (float steps there: 8e-3)\n",
	       worst);
	CHECK(worst < 1e-6);
	rd_scene_destroy(s);
	snprintf(path, sizeof(path), "%s/q.obj", dir);
	remove(path);
	snprintf(path, sizeof(path), "%s/scene.json", dir);
	remove(path);
	rmdir(dir);
}

int main(void)
{
	RUN(at_origin);
	RUN(translated_1e5);
	RUN(translated_1e5_negative);
	RUN(scaled_1e_4);
	RUN(scaled_1e4);
	RUN(scaled_1e_4_far);
	RUN(near_clip_scaled);
	RUN(model_rebased);
	TEST_MAIN_END();
}
