/* The general shading kernel (vertex normals, BSDF dispatch, alpha
 * cut-outs) against the flat Lambert kernel on scenes where both must give
 * the same image: block z-tests on 64x64, Bonferroni over 192 tests for a
 * family-wise false-failure rate of 1e-3 per comparison. */
#include "../unit/test.h"
#include "core/mem.h"
#include "lib_render.h"

static struct rt_image flat;

static void settings(struct rd_render_settings *s)
{
	rd_render_settings_default(s);
	s->width = 64;
	s->height = 64;
	s->bounces_per_tick = 2;
}

/* Gives every triangle vertex normals equal to its face normal, which
 * sends every hit through the general kernel. */
static int add_face_normals(struct rd_scene *s)
{
	s->normals = rd_calloc(3 * s->nvertices, sizeof(float));
	if (!s->normals)
		return -1;
	for (size_t t = 0; t < s->ntriangles; t++) {
		for (int k = 0; k < 3; k++) {
			float *n = s->normals + 3 * s->indices[3 * t + (size_t)k];
			n[0] = s->tri_normal[t].x;
			n[1] = s->tri_normal[t].y;
			n[2] = s->tri_normal[t].z;
		}
		s->tri_flags[t] |= RD_TRI_NORMALS;
	}
	return 0;
}

static void compare(struct rd_scene *s, int spp, const char *what)
{
	struct rd_render_settings set;
	struct rt_image img;
	double worst, zmax = rt_bonferroni_z(1e-3, 192);
	settings(&set);
	set.seed = 17;
	CHECK(rt_render_scene(s, &set, 2, spp, &img) == 0);
	if (!img.mean || !flat.mean)
		return;
	int bad = rt_compare_blocks(&img, &flat, 8, 8, zmax, &worst);
	printf("  %s: worst block |z| %.2f (limit %.2f)\n", what, worst, zmax);
	CHECK(bad == 0);
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

static struct rd_scene *cornell(void)
{
	struct rd_scene *s = NULL;
	struct rd_error err;
	CHECK(rd_scene_load("builtin:cornell", &s, &err) == RD_OK);
	return s;
}

static void lambert_with_vertex_normals(void)
{
	struct rd_scene *s = cornell();
	if (!s || add_face_normals(s))
		return;
	compare(s, 256, "vertex normals");
	rd_scene_destroy(s);
}

/* A coat of index 1 reflects nothing: plastic is then its Lambert base. */
static void plastic_of_index_one_is_lambert(void)
{
	struct rd_scene *s = cornell();
	if (!s)
		return;
	for (size_t i = 0; i < s->nmaterials; i++)
		if (s->materials[i].type == RD_MAT_LAMBERT) {
			s->materials[i].type = RD_MAT_PLASTIC;
			s->materials[i].ior = 1.0f;
			s->materials[i].roughness = 0.5f;
		}
	compare(s, 256, "plastic, ior 1");
	rd_scene_destroy(s);
}

/* A fully cut-out quad between the camera and the box must not show, and
 * camera rays that pass through it still see emitters directly. */
static void cutout_at(const rd_vec3 q[4], const char *what)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_scene *base = cornell(), *s = NULL;
	if (!base)
		return;
	/* rebuild the Cornell triangles plus the window in a builder */
	CHECK(rd_scene_builder_init(&b, &err) == RD_OK);
	for (size_t i = 0; i < base->nmaterials; i++) {
		uint32_t k;
		CHECK(rd_scene_builder_add_material(&b, &base->materials[i], &k, &err) == RD_OK);
	}
	struct rd_material w;
	uint32_t wi;
	rd_material_init(&w, "window", RD_MAT_LAMBERT);
	w.alpha_mode = RD_ALPHA_MASK;
	w.alpha = 0.0f;
	CHECK(rd_scene_builder_add_material(&b, &w, &wi, &err) == RD_OK);
	for (size_t t = 0; t < base->ntriangles; t++) {
		const float *p = base->positions + 9 * t;
		CHECK(rd_scene_builder_add_triangle(&b, rd_v3(p[0], p[1], p[2]), rd_v3(p[3], p[4], p[5]),
						    rd_v3(p[6], p[7], p[8]), base->tri_material[t],
						    &err) == RD_OK);
	}
	CHECK(rd_scene_builder_add_quad(&b, q, wi, &err) == RD_OK);
	CHECK(rd_scene_builder_finish(&b, &s, &err) == RD_OK);
	rd_scene_builder_release(&b);
	if (s) {
		s->camera = base->camera;
		s->background = base->background;
		compare(s, 256, what);
		rd_scene_destroy(s);
	}
	rd_scene_destroy(base);
}

static void cutout_window_is_invisible(void)
{
	rd_vec3 q[4] = {rd_v3(-1, -1, -0.3f), rd_v3(2, -1, -0.3f), rd_v3(2, 2, -0.3f),
			rd_v3(-1, 2, -0.3f)};
	cutout_at(q, "cut-out window before the camera");
}

/* A cut-out sheet just under the light: shadow rays stop at it, so next-
 * event estimation finds nothing through it, and the BSDF rays that pass
 * through it and reach the light take the whole weight — still the same
 * image (unbiased), only noisier. */
static void cutout_under_the_light(void)
{
	rd_vec3 q[4] = {rd_v3(0.1f, 0.54f, 0.1f), rd_v3(0.1f, 0.54f, 0.45f),
			rd_v3(0.45f, 0.54f, 0.45f), rd_v3(0.45f, 0.54f, 0.1f)};
	cutout_at(q, "cut-out sheet under the light");
}

/* The furnace through the general kernel still converges to 2. */
static void furnace_general_kernel(void)
{
	struct rd_scene *s = NULL;
	struct rd_error err;
	struct rd_render_settings set;
	struct rt_image img;
	CHECK(rd_scene_load("builtin:furnace", &s, &err) == RD_OK);
	if (!s || add_face_normals(s))
		return;
	rd_render_settings_default(&set);
	set.width = set.height = 32;
	set.max_bounces = -1;
	CHECK(rt_render_scene(s, &set, 2, 256, &img) == 0);
	if (img.mean) {
		double m, se;
		rt_image_channel_mean(&img, 1, &m, &se);
		printf("  furnace, general kernel: %.5f +- %.5f\n", m, se);
		CHECK(fabs(m - 2.0) <= 4.4 * se);
		CHECK_NEAR(m, 2.0, 0.004);
		rt_image_release(&img);
	}
	rd_scene_destroy(s);
}

int main(void)
{
	struct rd_render_settings set;
	settings(&set);
	if (rt_render("builtin:cornell", &set, 2, 256, &flat) != 0)
		printf("  flat render failed\n");
	RUN(lambert_with_vertex_normals);
	RUN(plastic_of_index_one_is_lambert);
	RUN(cutout_window_is_invisible);
	RUN(cutout_under_the_light);
	RUN(furnace_general_kernel);
	rt_image_release(&flat);
	TEST_MAIN_END();
}
