/* The general shading kernel (vertex normals, BSDF dispatch, alpha
 * cut-outs) against the flat Lambert kernel on scenes where both must give
 * the same image: block z-tests on 64x64, Bonferroni over 192 tests for a
 * family-wise false-failure rate of 1e-3 per comparison. */
#include <stdlib.h>
#include <unistd.h>

#include "../unit/test.h"
#include "core/mem.h"
#include "encode/encode.h"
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
		s->tri_shade[t].flags |= RD_TRI_NORMALS; /* what the kernels read */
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

/* The Cornell box plus a quad q of a material with the given alpha mode
 * and opacity (alpha 0 mask: fully cut out). */
static struct rd_scene *cornell_with_sheet(const rd_vec3 q[4], enum rd_alpha_mode mode,
					   float alpha)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_scene *base = cornell(), *s = NULL;
	if (!base)
		return NULL;
	/* rebuild the Cornell triangles plus the sheet in a builder */
	CHECK(rd_scene_builder_init(&b, &err) == RD_OK);
	for (size_t i = 0; i < base->nmaterials; i++) {
		uint32_t k;
		CHECK(rd_scene_builder_add_material(&b, &base->materials[i], &k, &err) == RD_OK);
	}
	struct rd_material w;
	uint32_t wi;
	rd_material_init(&w, "sheet", RD_MAT_LAMBERT);
	w.albedo = rd_v3(0, 0, 0); /* what it does not let through, it absorbs */
	w.alpha_mode = mode;
	w.alpha = alpha;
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
	}
	rd_scene_destroy(base);
	return s;
}

/* A fully cut-out quad between the camera and the box must not show, and
 * camera rays that pass through it still see emitters directly. */
static void cutout_at(const rd_vec3 q[4], const char *what)
{
	struct rd_scene *s = cornell_with_sheet(q, RD_ALPHA_MASK, 0.0f);
	if (s) {
		compare(s, 256, what);
		rd_scene_destroy(s);
	}
}

static void cutout_window_is_invisible(void)
{
	rd_vec3 q[4] = {rd_v3(-1, -1, -0.3f), rd_v3(2, -1, -0.3f), rd_v3(2, 2, -0.3f),
			rd_v3(-1, 2, -0.3f)};
	cutout_at(q, "cut-out window before the camera");
}

/* A cut-out sheet just under the light: shadow rays pass it as paths do
 * (the occlusion filter), so the image is the plain box's. */
static void cutout_under_the_light(void)
{
	rd_vec3 q[4] = {rd_v3(0.1f, 0.54f, 0.1f), rd_v3(0.1f, 0.54f, 0.45f),
			rd_v3(0.45f, 0.54f, 0.45f), rd_v3(0.45f, 0.54f, 0.1f)};
	cutout_at(q, "cut-out sheet under the light");
}

/* The floor's mean green over a 32x12 block, relative to ref, with its
 * standard error (ref's own error included). */
static double floor_ratio(const struct rt_image *a, const struct rt_image *ref, double *se)
{
	double sa = 0, sb = 0, va = 0, vb = 0;
	for (int y = 52; y < 64; y++)
		for (int x = 16; x < 48; x++) {
			size_t i = (size_t)y * 64 + (size_t)x;
			sa += a->mean[3 * i + 1];
			sb += ref->mean[3 * i + 1];
			va += a->var[3 * i + 1];
			vb += ref->var[3 * i + 1];
		}
	*se = sqrt(va + 0.25 * vb) / sb;
	return sa / sb;
}

/* A blended sheet of opacity 0.5 (black where it is opaque) just under the
 * whole light, direct light only: the floor gets half the light. Paths and
 * shadow rays must agree on the sheet: with the occlusion filter off
 * (has_alpha cleared, so shadow rays stop at the sheet) the floor gets only
 * what BSDF rays find through it, MIS-weighted as if next-event estimation
 * had covered the rest: measured 0.0001 +- 0.0015 (against 0.4996 +- 0.0046
 * with the filter; 128 spp, seed 5). */
static void blended_sheet_halves_direct_light(void)
{
	rd_vec3 q[4] = {rd_v3(0.0f, 0.545f, 0.0f), rd_v3(0.0f, 0.545f, 0.56f),
			rd_v3(0.56f, 0.545f, 0.56f), rd_v3(0.56f, 0.545f, 0.0f)};
	struct rd_scene *s = cornell_with_sheet(q, RD_ALPHA_BLEND, 0.5f);
	struct rd_scene *plain = cornell();
	struct rd_render_settings set;
	struct rt_image a, b, c;
	if (!s || !plain) {
		rd_scene_destroy(s);
		rd_scene_destroy(plain);
		return;
	}
	settings(&set);
	set.max_bounces = 0;
	set.seed = 5;
	CHECK(rt_render_scene(s, &set, 2, 128, &a) == 0);
	CHECK(rt_render_scene(plain, &set, 2, 128, &b) == 0);
	s->has_alpha = 0;
	CHECK(rt_render_scene(s, &set, 2, 128, &c) == 0);
	if (a.mean && b.mean && c.mean) {
		double se, sec, ratio = floor_ratio(&a, &b, &se);
		double off = floor_ratio(&c, &b, &sec);
		printf("  floor through a 50%% sheet: %.4f +- %.4f of the plain box (filter off: "
		       "%.4f +- %.4f)\n", ratio, se, off, sec);
		CHECK(fabs(ratio - 0.5) <= 4.4 * se); /* 1e-5 two-sided */
		CHECK(fabs(off - 0.5) > 4.4 * sec);   /* the check can fail */
		CHECK(a.counters.nan_inf_dropped == 0);
	}
	rt_image_release(&a);
	rt_image_release(&b);
	rt_image_release(&c);
	rd_scene_destroy(s);
	rd_scene_destroy(plain);
}

/* A floor under an emitting square (two triangles) 1 m up, seen from
 * above. textured: the square's emission texture is white on triangle A
 * and black on triangle B; else only A emits. */
static struct rd_scene *emitter_scene(int textured)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_material fl, ea, eb;
	struct rd_scene *s = NULL;
	uint32_t mf, ma, mb;
	const float floor_p[] = {-2, 0, -2, 2, 0, -2, 2, 0, 2, -2, 0, 2};
	const uint32_t floor_i[] = {0, 2, 1, 0, 3, 2};
	/* the square faces down; A = (0, 1, 2) maps to u = 0.25, B to 0.75 */
	const float lp[] = {-0.5f, 1, -0.5f, 0.5f, 1, -0.5f, 0.5f, 1, 0.5f,
			    -0.5f, 1, -0.5f, 0.5f, 1, 0.5f, -0.5f, 1, 0.5f};
	const float luv[] = {0.25f, 0.5f, 0.25f, 0.5f, 0.25f, 0.5f, 0.75f, 0.5f, 0.75f, 0.5f, 0.75f, 0.5f};
	const uint32_t li[] = {0, 1, 2, 3, 4, 5};

	CHECK(rd_scene_builder_init(&b, &err) == RD_OK);
	rd_material_init(&fl, "floor", RD_MAT_LAMBERT);
	rd_material_init(&ea, "a", RD_MAT_EMITTER);
	ea.radiance = rd_v3(10, 10, 10);
	eb = ea;
	snprintf(eb.name, sizeof(eb.name), "b");
	if (textured) {
		struct rd_texture t;
		uint32_t ti;
		memset(&t, 0, sizeof(t));
		snprintf(t.name, sizeof(t.name), "half");
		t.width = 2;
		t.height = 1;
		t.rgba8 = rd_malloc(8);
		memcpy(t.rgba8, (const unsigned char[8]){255, 255, 255, 255, 0, 0, 0, 255}, 8);
		CHECK(rd_scene_builder_add_texture(&b, &t, &ti, &err) == RD_OK);
		ea.tex_emissive = eb.tex_emissive = ti + 1;
	} else {
		eb.radiance = rd_v3(0, 0, 0);
		eb.type = RD_MAT_LAMBERT;
		eb.albedo = rd_v3(0, 0, 0);
	}
	CHECK(rd_scene_builder_add_material(&b, &fl, &mf, &err) == RD_OK);
	CHECK(rd_scene_builder_add_material(&b, &ea, &ma, &err) == RD_OK);
	CHECK(rd_scene_builder_add_material(&b, &eb, &mb, &err) == RD_OK);
	CHECK(rd_scene_builder_add_mesh(&b, floor_p, NULL, NULL, NULL, 4, floor_i, 2, mf, &err) == RD_OK);
	CHECK(rd_scene_builder_add_mesh(&b, lp, NULL, luv, NULL, 3, li, 1, ma, &err) == RD_OK);
	CHECK(rd_scene_builder_add_mesh(&b, lp + 9, NULL, luv + 6, NULL, 3, li, 1, mb, &err) == RD_OK);
	CHECK(rd_scene_builder_finish(&b, &s, &err) == RD_OK);
	rd_scene_builder_release(&b);
	if (s) {
		s->camera.origin = rd_v3(0, 3, 0.01f);
		s->camera.target = rd_v3(0, 0, 0);
		s->camera.up = rd_v3(0, 0, 1);
		s->camera.vfov_deg = 60;
	}
	return s;
}

/* Next-event estimation reads an emission texture where it samples: the
 * textured square (half black) lights the floor as its white half alone
 * does. Before, shadow rays carried the untextured radiance and the floor
 * came out about twice as bright under the black half. */
static void textured_emitter_sampled_with_its_texture(void)
{
	struct rd_scene *tex = emitter_scene(1), *half = emitter_scene(0);
	struct rd_render_settings set;
	struct rt_image a, b;
	double worst, zmax = rt_bonferroni_z(1e-3, 48); /* 4x4 blocks, 3 channels */
	if (!tex || !half) {
		rd_scene_destroy(tex);
		rd_scene_destroy(half);
		return;
	}
	CHECK(tex->nlights == 2 && tex->lights[0].textured && tex->lights[0].kind == RD_LIGHT_TRIANGLE);
	rd_render_settings_default(&set);
	set.width = set.height = 32;
	set.max_bounces = 0;
	set.seed = 3;
	CHECK(rt_render_scene(tex, &set, 2, 256, &a) == 0);
	set.seed = 4;
	CHECK(rt_render_scene(half, &set, 2, 256, &b) == 0);
	if (a.mean && b.mean) {
		int bad = rt_compare_blocks(&a, &b, 4, 4, zmax, &worst);
		printf("  textured emitter vs its white half: worst block |z| %.2f (limit %.2f)\n",
		       worst, zmax);
		CHECK(bad == 0);
	}
	rt_image_release(&a);
	rt_image_release(&b);
	rd_scene_destroy(tex);
	rd_scene_destroy(half);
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

/* Shading normals never let light through a surface: a plane (facing +Y)
 * whose vertex normals lean 72 degrees towards +X, a plastic one too, and
 * below it, off to +X (where every point's shading normal faces them), a
 * point light and a sun shining up. Seen from above, nothing
 * reaches the camera: no light sample from below the plane is taken,
 * however the shading normal leans (a side test on it would light the
 * plane where the light is on its side), and no bounce leaves below it.
 * Exactly 0 with both kernels, while the same lights above light it. */
static void shading_normals_do_not_leak(void)
{
	char obj[64], json[64], text[2048];
	snprintf(obj, sizeof(obj), "/tmp/rayd_tilt_%d.obj", (int)getpid());
	snprintf(json, sizeof(json), "/tmp/rayd_tilt_%d.json", (int)getpid());
	FILE *f = fopen(obj, "w");
	CHECK(f != NULL);
	if (!f)
		return;
	fputs("v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvn 0.95 0.31 0\nf 1//1 4//1 3//1 2//1\n", f);
	fclose(f);
	const char *mats[2] = {"{\"type\": \"lambert\", \"albedo\": [0.8, 0.8, 0.8]}",
			       "{\"type\": \"plastic\", \"albedo\": [0.8, 0.8, 0.8], \"roughness\": 0.4}"};
	for (int m = 0; m < 2; m++)
		for (int above = 0; above < 2; above++) {
			snprintf(text, sizeof(text),
				 "{\"camera\": {\"origin\": [0, 3, 0.01], \"target\": [0, 0, 0], \"vfov_deg\": 30},\n"
				 " \"materials\": {\"m\": %s},\n"
				 " \"models\": [{\"file\": \"%s\", \"material\": \"m\"}],\n"
				 " \"lights\": [{\"type\": \"point\", \"position\": [3, %s, 0.2], \"intensity_cd\": 50},\n"
				 "  {\"type\": \"sun\", \"direction\": [0.9, %s, 0.1], \"illuminance_lux\": 3}],\n"
				 " \"background\": [0, 0, 0]}\n",
				 mats[m], obj, above ? "0.3" : "-0.3", above ? "0.3" : "-0.3");
			f = fopen(json, "w");
			CHECK(f != NULL);
			if (!f)
				continue;
			fputs(text, f);
			fclose(f);
			for (int general = 0; general < 2; general++) {
				struct rd_render_settings set;
				struct rt_image img;
				settings(&set);
				set.width = set.height = 24;
				set.force_general = general;
				if (rt_render(json, &set, 2, 16, &img)) {
					CHECK(0);
					continue;
				}
				double sum = 0;
				for (int i = 0; i < 3 * img.width * img.height; i++)
					sum += img.mean[i];
				printf("  %s, lights %s, %s kernel: mean %.6g\n", m ? "plastic" : "Lambert",
				       above ? "above" : "below", general ? "general" : "auto",
				       sum / (3.0 * img.width * img.height));
				if (above)
					CHECK(sum > 0);
				else
					CHECK(sum == 0);
				rt_image_release(&img);
			}
		}
	remove(obj);
	remove(json);
}

/* An OBJ's map_d is a cut-out: a black quad whose opacity map is 0 on its
 * left half and 1 on its right, in front of a 1-nit background. Its left
 * half shows the background (exactly 1: nothing else is lit), its right
 * half the black quad (exactly 0). Columns next to the seam, where the
 * pixel's footprint straddles it, are left out. */
static void obj_map_d_is_a_cutout(void)
{
	char dir[] = "/tmp/rayd_mapd_XXXXXX", path[256];
	if (!mkdtemp(dir)) {
		CHECK(0);
		return;
	}
	/* the opacity map: 2 x 1 texels, black then white (nearest texels,
	 * the bilinear blend only within half a texel of the seam) */
	unsigned char px[2 * 4] = {0, 0, 0, 255, 255, 255, 255, 255};
	struct rd_image_view v = {2, 1, 8, RD_PIXEL_RGBA8, px};
	struct rd_error err;
	snprintf(path, sizeof(path), "%s/mask.png", dir);
	CHECK(rd_png_write_rgba8(path, &v, &err) == RD_OK);
	snprintf(path, sizeof(path), "%s/quad.mtl", dir);
	FILE *f = fopen(path, "w");
	fputs("newmtl leaf\nKd 0 0 0\nmap_d mask.png\n", f);
	fclose(f);
	snprintf(path, sizeof(path), "%s/quad.obj", dir);
	f = fopen(path, "w");
	fputs("mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
	      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl leaf\nf 1/1 2/2 3/3 4/4\n", f);
	fclose(f);
	snprintf(path, sizeof(path), "%s/s.json", dir);
	f = fopen(path, "w");
	fputs("{\"camera\": {\"origin\": [0, 0, 2], \"target\": [0, 0, 0], \"vfov_deg\": 40},\n"
	      " \"models\": [{\"file\": \"quad.obj\"}], \"background\": [1, 1, 1]}\n", f);
	fclose(f);
	for (int general = 0; general < 2; general++) {
		struct rd_render_settings set;
		struct rt_image img;
		settings(&set);
		set.width = set.height = 32;
		set.force_general = general;
		if (rt_render(path, &set, 2, 8, &img)) {
			CHECK(0);
			break;
		}
		/* the quad spans about columns 4..27 (tan 20 deg at 2 m: 0.73 m
		 * a half-side); rows 8..23 are inside it */
		double left = 0, right = 0;
		int nl = 0, nr = 0;
		for (int y = 8; y < 24; y++)
			for (int x = 8; x < 24; x++) {
				if (x >= 14 && x <= 17)
					continue;
				double m = img.mean[3 * (y * 32 + x) + 1];
				if (x < 14)
					left += m, nl++;
				else
					right += m, nr++;
			}
		printf("  %s kernel: left half %.6f, right half %.6f\n", general ? "general" : "auto",
		       left / nl, right / nr);
		CHECK_NEAR(left / nl, 1.0, 1e-6);
		CHECK(right == 0);
		rt_image_release(&img);
	}
	const char *names[] = {"mask.png", "quad.mtl", "quad.obj", "s.json"};
	for (int k = 0; k < 4; k++) {
		snprintf(path, sizeof(path), "%s/%s", dir, names[k]);
		remove(path);
	}
	rmdir(dir);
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
	RUN(blended_sheet_halves_direct_light);
	RUN(textured_emitter_sampled_with_its_texture);
	RUN(furnace_general_kernel);
	RUN(shading_normals_do_not_leak);
	RUN(obj_map_d_is_a_cutout);
	rt_image_release(&flat);
	TEST_MAIN_END();
}
