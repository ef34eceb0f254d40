/* Hard cases of geometry and input: degenerate and sliver triangles,
 * coplanar and overlapping faces, a camera inside a closed mesh, a texture
 * with NaN and infinite texels, an albedo above 1. */
#include "../unit/test.h"
#include "core/mem.h"
#include "lib_hard.h"
#include "scene/features.h"

#define PI 3.14159265358979

static struct rt_image box; /* the plain Cornell box, the reference */

static void settings(struct rd_render_settings *s)
{
	rt_hard_settings(s, 32, 32);
	s->seed = 11;
}

/* The Cornell box rebuilt in a builder, with every triangle `copies`
 * times, each copy after the first moved by shift (0: exactly on top),
 * plus the extra triangles (3 vertices each). */
static struct rd_scene *cornell_plus(int copies, rd_vec3 shift, const rd_vec3 *extra, int nextra)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_scene *base = NULL, *s = NULL;
	if (rd_scene_load("builtin:cornell", &base, &err) || rd_scene_builder_init(&b, &err)) {
		rd_scene_destroy(base);
		return NULL;
	}
	for (size_t i = 0; i < base->nmaterials; i++) {
		uint32_t k;
		CHECK(rd_scene_builder_add_material(&b, &base->materials[i], &k, &err) == RD_OK);
	}
	for (int c = 0; c < copies; c++)
		for (size_t t = 0; t < base->ntriangles; t++) {
			rd_vec3 v[3];
			for (int k = 0; k < 3; k++) {
				const float *p = base->positions + 3 * (size_t)base->indices[3 * t + (size_t)k];
				v[k] = rd_v3(p[0], p[1], p[2]);
				if (c > 0 && base->tri_light[t] < 0)
					v[k] = rd_v3_add(v[k], shift);
			}
			/* lights once: a copied light would double the light */
			if (c > 0 && base->tri_light[t] >= 0)
				continue;
			CHECK(rd_scene_builder_add_triangle(&b, v[0], v[1], v[2], base->tri_material[t],
							    &err) == RD_OK);
		}
	for (int e = 0; e < nextra; e++)
		CHECK(rd_scene_builder_add_triangle(&b, extra[3 * e], extra[3 * e + 1], extra[3 * e + 2], 0,
						    &err) == RD_OK);
	if (rd_scene_builder_finish(&b, &s, &err) != RD_OK)
		printf("  finish: %s\n", err.msg);
	rd_scene_builder_release(&b);
	if (s) {
		s->camera = base->camera;
		s->background = base->background;
	}
	rd_scene_destroy(base);
	return s;
}

static void reference(void)
{
	struct rd_render_settings s;
	struct rd_scene *sc = cornell_plus(1, rd_v3(0, 0, 0), NULL, 0);
	settings(&s);
	CHECK(sc && rt_render_scene(sc, &s, 2, 256, &box) == 0);
	rd_scene_destroy(sc);
}

/* Against the plain box by 8x8 block means: |z| under the Bonferroni
 * threshold for 48 tests at a family-wise false-failure rate of 1e-3;
 * and no NaN. */
static void like_box(struct rd_scene *sc, const char *what)
{
	struct rd_render_settings s;
	struct rt_image img;
	double worst, zmax = rt_bonferroni_z(1e-3, 48);
	if (!sc || !box.mean) {
		CHECK(0);
		rd_scene_destroy(sc);
		return;
	}
	settings(&s);
	CHECK(rt_render_scene(sc, &s, 2, 256, &img) == 0);
	rd_scene_destroy(sc);
	if (!img.mean)
		return;
	int bad = rt_compare_blocks(&img, &box, 8, 8, zmax, &worst);
	double m, se, m0, se0;
	rt_hard_luminance_mean(&img, &m, &se);
	rt_hard_luminance_mean(&box, &m0, &se0);
	printf("  %s: worst block |z| %.2f (limit %.2f), mean %+.3f %% from the box's, %llu NaN/Inf\n",
	       what, worst, zmax, 100 * (m / m0 - 1), (unsigned long long)img.counters.nan_inf_dropped);
	CHECK(bad == 0);
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

/* Zero-area triangles (a point, collinear points, a 1e-30 m^2 one) and
 * slivers 1e-7 m wide across the box: nothing to see (a sliver covers
 * 1e-7 of a pixel row), nothing to break. */
static void degenerate_and_sliver(void)
{
	rd_vec3 e[] = {
		rd_v3(0.2f, 0.2f, 0.2f), rd_v3(0.2f, 0.2f, 0.2f), rd_v3(0.2f, 0.2f, 0.2f),
		rd_v3(0.1f, 0.1f, 0.3f), rd_v3(0.2f, 0.2f, 0.3f), rd_v3(0.4f, 0.4f, 0.3f),
		rd_v3(0.3f, 0.3f, 0.3f), rd_v3(0.3f + 1e-15f, 0.3f, 0.3f), rd_v3(0.3f, 0.3f + 1e-15f, 0.3f),
		rd_v3(0.05f, 0.27f, 0.1f), rd_v3(0.5f, 0.27f, 0.1f), rd_v3(0.3f, 0.2700001f, 0.1f),
		rd_v3(0.27f, 0.05f, 0.2f), rd_v3(0.27f, 0.5f, 0.2f), rd_v3(0.2700001f, 0.3f, 0.2f),
		rd_v3(0.1f, 0.1f, 0.05f), rd_v3(0.45f, 0.45f, 0.55f), rd_v3(0.1f, 0.1000001f, 0.05f),
	};
	like_box(cornell_plus(1, rd_v3(0, 0, 0), e, 6), "degenerate and sliver triangles");
}

/* Every face twice, exactly on top of itself: a ray leaving one copy must
 * not find the other at t ~ 0. */
static void coplanar_duplicates(void)
{
	like_box(cornell_plus(2, rd_v3(0, 0, 0), NULL, 0), "every face doubled in place");
}

/* Every face twice, the copy slid 1 mm within... along x: the floor,
 * ceiling and back wall overlap their copies in their own planes. */
static void overlapping_faces(void)
{
	like_box(cornell_plus(2, rd_v3(0.001f, 0, 0), NULL, 0), "faces doubled 1 mm along x");
}

/* A closed cube of white Lambert around the camera, a 1000-lux sun and a
 * background of 1 outside: no light may leak in, every pixel is exactly 0
 * (the camera sits 0.1 m from the faces it looks at, near an edge). */
static void camera_inside_closed_mesh(void)
{
	const char *json =
		"{\"camera\":{\"origin\":[0.4,0.4,0.4],\"target\":[0.5,0.5,0.5],\"vfov_deg\":120},"
		"\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[0.9,0.9,0.9]}},"
		"\"shapes\":[{\"material\":\"w\",\"positions\":[0,0,0, 0.5,0,0, 0.5,0.5,0, 0,0.5,0,"
		"0,0,0.5, 0.5,0,0.5, 0.5,0.5,0.5, 0,0.5,0.5],\"indices\":[0,2,1, 0,3,2, 4,5,6, 4,6,7,"
		"0,1,5, 0,5,4, 3,6,2, 3,7,6, 0,4,7, 0,7,3, 1,2,6, 1,6,5]}],"
		"\"lights\":[{\"type\":\"sun\",\"direction\":[0.3,1,0.2],\"illuminance_lux\":1000}],"
		"\"background\":[1,1,1]}";
	struct rd_scene *sc = rt_hard_parse(json);
	struct rd_render_settings s;
	struct rt_image img;
	if (!sc) {
		CHECK(0);
		return;
	}
	rt_hard_settings(&s, 16, 16);
	s.max_bounces = -1;
	CHECK(rt_render_scene(sc, &s, 2, 64, &img) == 0);
	rd_scene_destroy(sc);
	if (!img.mean)
		return;
	double hi = 0;
	for (int i = 0; i < 3 * 16 * 16; i++)
		hi = fmax(hi, img.mean[i]);
	printf("  camera inside a closed cube: brightest pixel %g (want 0), %llu paths, %llu NaN/Inf\n",
	       hi, (unsigned long long)img.counters.paths,
	       (unsigned long long)img.counters.nan_inf_dropped);
	CHECK(hi == 0);
	CHECK(img.counters.paths == 16 * 16 * 64);
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

/* A 2 x 2 m plane with uvs 0..2 under a background of 1, seen from 1000 m
 * through a view 1 m across (uv 0.5 .. 1.5: one whole period of the
 * texture, so the bilinear mean is the texel mean). Its 2x2 float texture
 * holds 0.5, NaN, +Inf, -Inf in every channel, as the base colour of a
 * Lambert plane (emissive 0) or as the emission of a black one (1 nit):
 * either way the image mean is the texel mean, (0.5 + 0 + 0 + 0) / 4 with
 * the texels repaired to 0. The base colour is an albedo, so under the
 * background of 1 the plane is its albedo. */
static struct rd_scene *textured_plane(int emissive)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_scene *s = NULL;
	struct rd_texture t = {.width = 2, .height = 2, .nlevels = 1};
	struct rd_material m;
	uint32_t ti, mi;
	const float texels[4] = {0.5f, NAN, INFINITY, -INFINITY};
	snprintf(t.name, sizeof(t.name), "nan-inf");
	t.rgbaf = rd_malloc(16 * sizeof(float));
	if (!t.rgbaf || rd_scene_builder_init(&b, &err))
		return NULL;
	t.level_w[0] = 2;
	t.level_h[0] = 2;
	for (int i = 0; i < 4; i++) {
		t.rgbaf[4 * i] = t.rgbaf[4 * i + 1] = t.rgbaf[4 * i + 2] = texels[i];
		t.rgbaf[4 * i + 3] = 1;
	}
	CHECK(rd_scene_builder_add_texture(&b, &t, &ti, &err) == RD_OK);
	rd_material_init(&m, "plane", RD_MAT_LAMBERT);
	if (emissive) {
		m.albedo = rd_v3(0, 0, 0);
		m.radiance = rd_v3(1, 1, 1);
		m.two_sided = 1;
		m.tex_emissive = ti + 1;
	} else {
		m.albedo = rd_v3(1, 1, 1);
		m.tex_base = ti + 1;
	}
	CHECK(rd_scene_builder_add_material(&b, &m, &mi, &err) == RD_OK);
	const float pos[12] = {-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1};
	const float uv[8] = {0, 0, 2, 0, 2, 2, 0, 2};
	const uint32_t idx[6] = {0, 2, 1, 0, 3, 2};
	CHECK(rd_scene_builder_add_mesh(&b, pos, NULL, uv, NULL, 4, idx, 2, mi, &err) == RD_OK);
	if (rd_scene_builder_finish(&b, &s, &err) != RD_OK)
		printf("  finish: %s\n", err.msg);
	rd_scene_builder_release(&b);
	if (s) {
		s->camera = (struct rd_camera){.origin = {0, 1000, 0}, .target = {0, 0, 0},
					       .up = {0, 0, 1},
					       .vfov_deg = (float)(2 * atan(0.5 / 1000) * 180 / PI)};
		s->background = emissive ? rd_v3(0, 0, 0) : rd_v3(1, 1, 1);
	}
	return s;
}

static void nan_inf_texels(int emissive)
{
	struct rd_scene *sc = textured_plane(emissive);
	struct rd_render_settings s;
	struct rt_image img;
	if (!sc) {
		CHECK(0);
		return;
	}
	int warned = 0;
	for (size_t i = 0; i < sc->nwarnings && i < RD_SCENE_MAX_WARNINGS; i++)
		warned |= strstr(sc->warnings[i], "not finite") != NULL;
	printf("  %s texture: %zu texels repaired, warning: %s\n", emissive ? "emission" : "base colour",
	       sc->texels_repaired, warned ? "yes" : "no");
	CHECK(sc->texels_repaired == 3);
	CHECK(warned);
	rt_hard_settings(&s, 16, 16);
	s.sampler = RD_SAMPLER_RANDOM;
	CHECK(rt_render_scene(sc, &s, 2, 64, &img) == 0);
	rd_scene_destroy(sc);
	if (!img.mean)
		return;
	double m, se;
	rt_image_channel_mean(&img, 1, &m, &se);
	printf("  image mean %.5f +- %.1e (want 0.125), %llu NaN/Inf\n", m, se,
	       (unsigned long long)img.counters.nan_inf_dropped);
	/* 4.4 se (two-sided 1e-5) plus 1e-3 for the perspective's 1e-6 and
	 * the pixel grid's sampling of the bilinear pattern */
	CHECK(fabs(m - 0.125) <= 4.4 * se + 1e-3);
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

static void nan_inf_base_colour(void) { nan_inf_texels(0); }
static void nan_inf_emission(void) { nan_inf_texels(1); }

/* An albedo of (1.5, 0.5, 2) loads, clamped to (1, 0.5, 1), with a
 * warning and albedo_clamped 1 in the features (what --stats and the
 * session status report); under a background of 1 the plane then shows
 * its albedo, so energy is conserved. */
static void albedo_above_one(void)
{
	const char *json =
		"{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":10},"
		"\"materials\":{\"hot\":{\"type\":\"lambert\",\"albedo\":[1.5,0.5,2]}},"
		"\"shapes\":[{\"material\":\"hot\",\"quads\":[[[-10,0,-10],[-10,0,10],[10,0,10],[10,0,-10]]]}],"
		"\"background\":[1,1,1]}";
	struct rd_scene *sc = rt_hard_parse(json);
	struct rd_scene_features f;
	struct rd_render_settings s;
	struct rt_image img;
	char fj[2048];
	if (!sc) {
		CHECK(0);
		return;
	}
	rd_scene_features(sc, &f);
	rd_scene_features_json(&f, fj, sizeof(fj));
	printf("  albedo (%g, %g, %g), %zu warnings, features: ...%.40s...\n",
	       (double)sc->materials[0].albedo.x, (double)sc->materials[0].albedo.y,
	       (double)sc->materials[0].albedo.z, sc->nwarnings, strstr(fj, "\"albedo_clamped\"") ? strstr(fj, "\"albedo_clamped\"") : "(none)");
	CHECK(sc->materials[0].albedo.x == 1 && sc->materials[0].albedo.z == 1);
	CHECK_NEAR(sc->materials[0].albedo.y, 0.5, 1e-6);
	CHECK(sc->albedo_clamped == 1 && sc->nwarnings == 1);
	CHECK(strstr(fj, "\"albedo_clamped\": 1,") != NULL);
	rt_hard_settings(&s, 8, 8);
	CHECK(rt_render_scene(sc, &s, 2, 64, &img) == 0);
	rd_scene_destroy(sc);
	if (!img.mean)
		return;
	const double want[3] = {1, 0.5, 1};
	for (int c = 0; c < 3; c++) {
		double m, se;
		rt_image_channel_mean(&img, c, &m, &se);
		printf("  channel %d: %.6f (want %.1f)\n", c, m, want[c]);
		/* the plane's radiance is exactly its albedo sample by sample
		 * (cosine sampling, a background of 1): only float rounding */
		CHECK_NEAR(m, want[c], 1e-5);
	}
	rt_image_release(&img);
}

int main(void)
{
	RUN(reference);
	RUN(degenerate_and_sliver);
	RUN(coplanar_duplicates);
	RUN(overlapping_faces);
	RUN(camera_inside_closed_mesh);
	RUN(nan_inf_base_colour);
	RUN(nan_inf_emission);
	RUN(albedo_above_one);
	rt_image_release(&box);
	TEST_MAIN_END();
}
