/* The model loader (scene/model.c, texture.c): every shared model file loads
 * with the README's triangle count, sane attributes and its textures; broken
 * files give warnings or clean errors; JSON "models" place a model. */
#include <dirent.h>
#include <pthread.h>
#include <stb_image_write.h>
#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "../test.h"
#include "core/mem.h"
#include "scene/scene.h"

#define SCENES "../shared/scenes/"
#define RIG_NAME "default key light"

static char tmpdir[64];

/* LeakSanitizer: when assimp 5.2's glTF importer throws while reading a
 * buffer (the truncated WaterBottle.bin below) it never closes the stream,
 * leaking its own 24-byte stream wrapper (model.c frees our side of it).
 * assimp's frames have no symbols, so the whole library is named. */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void)
{
	return "leak:libassimp.so\n";
}

/* --- helpers --- */

static struct rd_scene *load(const char *path, struct rd_error *err)
{
	struct rd_scene *s = NULL;
	rd_error_clear(err);
	if (rd_scene_load(path, &s, err) != RD_OK) {
		printf("  %s: %s\n", path, err->msg);
		return NULL;
	}
	return s;
}

static int is_rig(const struct rd_scene *s, size_t t)
{
	return strcmp(s->materials[s->tri_material[t]].name, RIG_NAME) == 0;
}

/* Triangles of the model itself (not the default rig's light). */
static size_t model_tris(const struct rd_scene *s)
{
	size_t n = 0;
	for (size_t t = 0; t < s->ntriangles; t++)
		n += !is_rig(s, t);
	return n;
}

static void model_bounds(const struct rd_scene *s, rd_vec3 *lo, rd_vec3 *hi)
{
	*lo = rd_v3(INFINITY, INFINITY, INFINITY);
	*hi = rd_v3(-INFINITY, -INFINITY, -INFINITY);
	for (size_t t = 0; t < s->ntriangles; t++) {
		if (is_rig(s, t))
			continue;
		for (int k = 0; k < 3; k++) {
			const float *p = s->positions + 3 * s->indices[3 * t + (size_t)k];
			*lo = rd_v3(fminf(lo->x, p[0]), fminf(lo->y, p[1]), fminf(lo->z, p[2]));
			*hi = rd_v3(fmaxf(hi->x, p[0]), fmaxf(hi->y, p[1]), fmaxf(hi->z, p[2]));
		}
	}
}

static const char *find_warning(const struct rd_scene *s, const char *what)
{
	for (size_t i = 0; i < s->nwarnings && i < RD_SCENE_MAX_WARNINGS; i++)
		if (strstr(s->warnings[i], what))
			return s->warnings[i];
	return NULL;
}

/* The N of a "N <what>" warning, 0 when there is none. */
static long warned_count(const struct rd_scene *s, const char *what)
{
	const char *w = find_warning(s, what);
	if (!w)
		return 0;
	const char *p = strstr(w, what);
	while (p > w && p[-1] == ' ')
		p--;
	while (p > w && p[-1] >= '0' && p[-1] <= '9')
		p--;
	return strtol(p, NULL, 10);
}

static long find_material(const struct rd_scene *s, const char *name)
{
	for (size_t i = 0; i < s->nmaterials; i++)
		if (strcmp(s->materials[i].name, name) == 0)
			return (long)i;
	return -1;
}

/* Finite positions, unit finite normals, finite UVs, unit tangents at
 * right angles to the normals, for every vertex a triangle uses. */
static void check_attributes(const struct rd_scene *s)
{
	size_t bad_p = 0, bad_n = 0, bad_uv = 0, bad_t = 0, no_normals = 0;
	for (size_t t = 0; t < s->ntriangles; t++) {
		uint8_t f = s->tri_flags[t];
		/* only emitters, added as plain triangles and quads, lack them */
		no_normals += !(f & RD_TRI_NORMALS) &&
			      !(rd_v3_maxc(s->materials[s->tri_material[t]].radiance) > 0);
		for (int k = 0; k < 3; k++) {
			size_t v = s->indices[3 * t + (size_t)k];
			const float *p = s->positions + 3 * v;
			bad_p += !(isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]));
			if (f & RD_TRI_NORMALS) {
				rd_vec3 n = rd_v3(s->normals[3 * v], s->normals[3 * v + 1], s->normals[3 * v + 2]);
				bad_n += !rd_v3_finite(n) || !(fabsf(rd_v3_len(n) - 1) < 1e-3f);
				if (f & RD_TRI_TANGENTS) {
					const float *q = s->tangents + 4 * v;
					rd_vec3 tt = rd_v3(q[0], q[1], q[2]);
					bad_t += !rd_v3_finite(tt) || !(fabsf(rd_v3_len(tt) - 1) < 1e-3f) ||
						 !(fabsf(rd_v3_dot(tt, n)) < 1e-3f) ||
						 !(q[3] == 1.0f || q[3] == -1.0f);
				}
			}
			if (f & RD_TRI_UVS)
				bad_uv += !(isfinite(s->uvs[2 * v]) && isfinite(s->uvs[2 * v + 1]));
		}
	}
	CHECK(bad_p == 0);
	CHECK(bad_n == 0);
	CHECK(bad_uv == 0);
	CHECK(bad_t == 0);
	CHECK(no_normals == 0);
}

static void check_bounds(const struct rd_scene *s, rd_vec3 lo_want, rd_vec3 hi_want, float tol)
{
	rd_vec3 lo, hi;
	model_bounds(s, &lo, &hi);
	CHECK_NEAR(lo.x, lo_want.x, tol);
	CHECK_NEAR(lo.y, lo_want.y, tol);
	CHECK_NEAR(lo.z, lo_want.z, tol);
	CHECK_NEAR(hi.x, hi_want.x, tol);
	CHECK_NEAR(hi.y, hi_want.y, tol);
	CHECK_NEAR(hi.z, hi_want.z, tol);
}

/* The default camera: at the bounds centre's +Z side looking along -Z,
 * 40 degrees, every corner of the bounds inside the cone of half-angle 20. */
static void check_default_camera_from(const struct rd_scene *s, float side);

static void check_default_camera(const struct rd_scene *s)
{
	check_default_camera_from(s, 1);
}

/* The default camera on side +Z (side 1) or -Z (side -1) of the bounds,
 * looking at their centre, the bounding sphere filling 40 degrees */
static void check_default_camera_from(const struct rd_scene *s, float side)
{
	rd_vec3 lo, hi;
	model_bounds(s, &lo, &hi);
	if (find_material(s, RIG_NAME) >= 0) {
		/* the rig's light is outside the model's bounds: include it */
		for (size_t t = 0; t < s->ntriangles; t++)
			for (int k = 0; k < 3 && is_rig(s, t); k++) {
				const float *p = s->positions + 3 * s->indices[3 * t + (size_t)k];
				CHECK(p[1] > hi.y || p[2] > hi.z);
			}
	}
	rd_vec3 c = rd_v3_scale(rd_v3_add(lo, hi), 0.5f);
	const struct rd_camera *cam = &s->camera;
	float r = 0.5f * rd_v3_len(rd_v3_sub(hi, lo));
	CHECK_NEAR(cam->target.x, c.x, 1e-4 * r);
	CHECK_NEAR(cam->target.y, c.y, 1e-4 * r);
	CHECK_NEAR(cam->target.z, c.z, 1e-4 * r);
	CHECK_NEAR(cam->origin.x, c.x, 1e-4 * r);
	CHECK_NEAR(cam->origin.y, c.y, 1e-4 * r);
	CHECK(side > 0 ? cam->origin.z > hi.z : cam->origin.z < lo.z);
	CHECK_NEAR(cam->vfov_deg, 40, 0);
	CHECK_NEAR(cam->up.y, 1, 0);
	rd_vec3 fwd = rd_v3_norm(rd_v3_sub(cam->target, cam->origin));
	CHECK_NEAR(fwd.z, -side, 1e-6);
	for (int i = 0; i < 8; i++) {
		rd_vec3 corner = rd_v3(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
		rd_vec3 d = rd_v3_norm(rd_v3_sub(corner, cam->origin));
		CHECK(rd_v3_dot(d, fwd) >= cosf(20.001f * 3.14159265f / 180.0f));
	}
}

/* The default rig: 1-nit background and one rectangle facing the model. */
static void check_default_rig(const struct rd_scene *s, const char *path)
{
	char want[512];
	snprintf(want, sizeof(want), "no lights in %s: added the default rig", path);
	CHECK(find_warning(s, want) != NULL);
	CHECK_NEAR(s->background.x, 1, 0);
	long m = find_material(s, RIG_NAME);
	CHECK(m >= 0);
	int rig_lights = 0;
	rd_vec3 lo, hi;
	model_bounds(s, &lo, &hi);
	rd_vec3 c = rd_v3_scale(rd_v3_add(lo, hi), 0.5f);
	for (size_t i = 0; i < s->nlights; i++) {
		const struct rd_light *l = &s->lights[i];
		if (l->kind != RD_LIGHT_RECT || !(fabsf(l->radiance.x - 29.29f) < 0.05f))
			continue;
		rig_lights++;
		CHECK(!l->two_sided);
		CHECK(rd_v3_dot(l->n, rd_v3_norm(rd_v3_sub(c, l->c))) > 0.999f);
		CHECK(l->c.y > c.y && l->c.z > c.z); /* above and in front */
	}
	CHECK(rig_lights == 1);
}

/* --- the shared models --- */

/* Stanford's decimations carry exact duplicate faces (a finding, not in
 * the README); the loader drops them and says how many. */
static void stanford_bunnies(void)
{
	static const struct { const char *file; size_t tris, dups; float tol; } b[] = {
		{SCENES "stanford-bunny/bun_zipper.ply", 69451, 0, 0.001f},
		{SCENES "stanford-bunny/bun_zipper_res2.ply", 16301, 6, 0.002f},
		{SCENES "stanford-bunny/bun_zipper_res3.ply", 3851, 14, 0.003f},
		{SCENES "stanford-bunny/bun_zipper_res4.ply", 948, 9, 0.006f}};
	for (size_t i = 0; i < sizeof(b) / sizeof(b[0]); i++) {
		struct rd_error err;
		struct rd_scene *s = load(b[i].file, &err);
		CHECK(s != NULL);
		if (!s)
			continue;
		CHECK(model_tris(s) + (size_t)warned_count(s, "duplicate triangles removed") == b[i].tris);
		CHECK((size_t)warned_count(s, "duplicate triangles removed") == b[i].dups);
		check_attributes(s);
		/* the README's box, which the decimations shrink a little */
		check_bounds(s, rd_v3(-0.095f, 0.033f, -0.062f), rd_v3(0.061f, 0.187f, 0.059f), b[i].tol);
		check_default_camera(s);
		check_default_rig(s, b[i].file);
		CHECK(s->nlights == 1);
		CHECK(s->ntextures == 0);
		CHECK(s->materials[s->tri_material[0]].type == RD_MAT_LAMBERT);
		rd_scene_destroy(s);
	}
}

/* Smooth normals of an indexed mesh: each vertex normal is the normalised
 * sum of its faces' area vectors. (assimp's GenSmoothNormals gives each
 * vertex of an indexed mesh one face's normal instead: 27 degrees off on
 * average on this bunny.) */
static void bunny_normals_are_smooth(void)
{
	struct rd_error err;
	struct rd_scene *s = load(SCENES "stanford-bunny/bun_zipper_res4.ply", &err);
	if (!s) {
		CHECK(0);
		return;
	}
	float *acc = calloc(3 * s->nvertices, sizeof(float));
	for (size_t t = 0; t < s->ntriangles; t++) {
		if (is_rig(s, t))
			continue;
		rd_vec3 n = s->tri_normal[t];
		const float *p0 = s->positions + 3 * s->indices[3 * t];
		const float *p1 = s->positions + 3 * s->indices[3 * t + 1];
		const float *p2 = s->positions + 3 * s->indices[3 * t + 2];
		float area = 0.5f * rd_v3_len(rd_v3_cross(rd_v3(p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]),
							  rd_v3(p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2])));
		for (int k = 0; k < 3; k++) {
			float *a = acc + 3 * s->indices[3 * t + (size_t)k];
			a[0] += area * n.x;
			a[1] += area * n.y;
			a[2] += area * n.z;
		}
	}
	double sum = 0;
	size_t n = 0, outward = 0;
	for (size_t t = 0; t < s->ntriangles; t++) {
		if (is_rig(s, t))
			continue;
		for (int k = 0; k < 3; k++) {
			size_t v = s->indices[3 * t + (size_t)k];
			rd_vec3 a = rd_v3_norm(rd_v3(acc[3 * v], acc[3 * v + 1], acc[3 * v + 2]));
			rd_vec3 nv = rd_v3(s->normals[3 * v], s->normals[3 * v + 1], s->normals[3 * v + 2]);
			if (!(rd_v3_len(a) > 0))
				continue;
			sum += acos(fmin(1.0, rd_v3_dot(a, nv)));
			n++;
		}
		const float *nv = s->normals + 3 * s->indices[3 * t];
		outward += rd_v3_dot(rd_v3(nv[0], nv[1], nv[2]), s->tri_normal[t]) > 0;
	}
	CHECK(n > 0 && sum / (double)n * 180 / M_PI < 1.0);
	CHECK(outward > 0.93 * (double)model_tris(s)); /* res4 is crude: 888 of 939 */
	free(acc);
	rd_scene_destroy(s);
}

/* McGuire's Cornell boxes: README triangle counts, Original and Mirror
 * with their 4 duplicate block-bottom triangles removed; lights from Ke
 * facing down (rectangles); Glossy's undefined "light" gets a warning,
 * a grey Lambert and the default rig; CRLF line ends and Mirror's
 * "newmtl tallBox " are warned of and read as meant. */
static void mcguire_cornell_boxes(void)
{
	static const struct {
		const char *name;
		size_t tris, dups;
		float ke[3]; /* 0: no light (the Glossy quirk) */
		float ymax;
	} b[] = {
		{"CornellBox-Original", 36, 4, {17, 12, 4}, 1.99f},
		{"CornellBox-Sphere", 2188, 0, {10, 10, 10}, 1.59f}, /* the lower shell */
		{"CornellBox-Glossy", 1112, 0, {0, 0, 0}, 1.59f},
		{"CornellBox-Glossy-Floor", 1112, 0, {0, 0, 0}, 1.59f},
		{"CornellBox-Mirror", 36, 4, {17, 12, 4}, 1.99f},
		{"CornellBox-Empty-RG", 12, 0, {17, 12, 4}, 1.99f},
		{"CornellBox-Empty-CO", 12, 0, {10, 10, 10}, 1.99f},
		{"CornellBox-Empty-White", 12, 0, {10, 10, 10}, 1.99f},
		{"CornellBox-Empty-Squashed", 12, 0, {10, 10, 10}, 1.59f}};
	for (size_t i = 0; i < sizeof(b) / sizeof(b[0]); i++) {
		char path[256];
		struct rd_error err;
		snprintf(path, sizeof(path), SCENES "cornell-box/%s.obj", b[i].name);
		struct rd_scene *s = load(path, &err);
		CHECK(s != NULL);
		if (!s)
			continue;
		size_t dups = (size_t)warned_count(s, "duplicate triangles removed");
		CHECK(dups == b[i].dups);
		CHECK(model_tris(s) + dups == b[i].tris);
		check_attributes(s);
		check_bounds(s, rd_v3(-1.02f, 0, -1.04f), rd_v3(1.0f, b[i].ymax, 0.99f), 0.011f);
		check_default_camera(s);
		if (b[i].ke[0] > 0) {
			CHECK(s->nlights == 1);
			CHECK(find_warning(s, "no lights") == NULL);
			CHECK_NEAR(s->background.x, 0, 0);
			if (s->nlights == 1) {
				CHECK(s->lights[0].kind == RD_LIGHT_RECT);
				CHECK_NEAR(s->lights[0].radiance.x, b[i].ke[0], 0);
				CHECK_NEAR(s->lights[0].radiance.y, b[i].ke[1], 0);
				CHECK_NEAR(s->lights[0].radiance.z, b[i].ke[2], 0);
				CHECK(s->lights[0].n.y < -0.999f);
			}
			long l = find_material(s, "light");
			CHECK(l >= 0 && fabsf(s->materials[l].albedo.x - 0.78f) < 1e-6f); /* keeps Kd */
		} else {
			/* said in rayd's words, assimp's own message not passed on */
			CHECK(find_warning(s, "material \"light\" is used but its .mtl does not "
					      "define it") != NULL);
			CHECK(find_warning(s, "failed to locate material") == NULL);
			long l = find_material(s, "light");
			CHECK(l >= 0 && s->materials[l].type == RD_MAT_LAMBERT &&
			      fabsf(s->materials[l].albedo.x - 0.6f) < 1e-6f); /* as the warning says */
			check_default_rig(s, path);
		}
		/* every McGuire file has CRLF line ends, its .mtl too */
		char w[128];
		snprintf(w, sizeof(w), "%s.obj: CRLF line ends", b[i].name);
		CHECK(find_warning(s, w) != NULL);
		/* (Glossy-Floor's mtllib is Glossy's) */
		snprintf(w, sizeof(w), "(%s.mtl): CRLF line ends",
			 strcmp(b[i].name, "CornellBox-Glossy-Floor") ? b[i].name : "CornellBox-Glossy");
		CHECK(find_warning(s, w) != NULL);
		/* Mirror's "newmtl tallBox " still names its tall block's mirror */
		if (strcmp(b[i].name, "CornellBox-Mirror") == 0) {
			CHECK(find_warning(s, "1 names end in blanks (\"newmtl tallBox \"), read without "
					      "them") != NULL);
			long t = find_material(s, "tallBox");
			CHECK(t >= 0 && s->materials[t].type == RD_MAT_CONDUCTOR);
		} else {
			CHECK(find_warning(s, "names end in blanks") == NULL);
		}
		rd_scene_destroy(s);
	}
}

/* The OBJ material rules on the McGuire files. */
static void obj_material_rules(void)
{
	struct rd_error err;
	struct rd_scene *s = load(SCENES "cornell-box/CornellBox-Sphere.obj", &err);
	if (s) {
		long m = find_material(s, "leftSphere"); /* illum 5, Ks 0.95, Ns 1000 */
		CHECK(m >= 0 && s->materials[m].type == RD_MAT_CONDUCTOR);
		if (m >= 0) {
			CHECK_NEAR(s->materials[m].albedo.x, 0.95, 1e-6);
			CHECK_NEAR(s->materials[m].roughness, pow(2.0 / 1002.0, 0.25), 1e-5);
		}
		m = find_material(s, "rightSphere"); /* illum 7, Ni 2.5 */
		CHECK(m >= 0 && s->materials[m].type == RD_MAT_DIELECTRIC);
		if (m >= 0)
			CHECK_NEAR(s->materials[m].ior, 2.5, 1e-6);
		m = find_material(s, "floor");
		CHECK(m >= 0 && s->materials[m].type == RD_MAT_LAMBERT);
		if (m >= 0)
			CHECK_NEAR(s->materials[m].albedo.y, 0.71, 1e-6);
		rd_scene_destroy(s);
	} else {
		CHECK(0);
	}
	s = load(SCENES "cornell-box/CornellBox-Glossy.obj", &err);
	if (s) {
		long m = find_material(s, "sphere"); /* Ks 0.9, Ns 40, illum 2 */
		CHECK(m >= 0 && s->materials[m].type == RD_MAT_PLASTIC);
		if (m >= 0) {
			CHECK_NEAR(s->materials[m].roughness, pow(2.0 / 42.0, 0.25), 1e-5);
			CHECK_NEAR(s->materials[m].albedo.x, 0.486, 1e-6);
		}
		rd_scene_destroy(s);
	} else {
		CHECK(0);
	}
}

/* tinyobjloader's measured box: 36 triangles in millimetres, the light
 * encoded as Ka 20 20 20 (read as emission, with a warning), no front
 * wall. */
static void measured_cornell_box(void)
{
	struct rd_error err;
	const char *path = SCENES "cornell-box-measured/cornell_box.obj";
	struct rd_scene *s = load(path, &err);
	if (!s) {
		CHECK(0);
		return;
	}
	CHECK(model_tris(s) == 36);
	check_attributes(s);
	check_bounds(s, rd_v3(0, 0, 0), rd_v3(556.0f, 548.8f, 559.2f), 0.05f);
	/* open towards -Z (its front wall has no faces, the others face in):
	 * seen from there, as the Cornell data's camera at z = -800 is */
	check_default_camera_from(s, -1);
	CHECK(find_warning(s, "Ka (20, 20, 20) is over 1") != NULL);
	CHECK(s->nlights == 1);
	if (s->nlights == 1) {
		CHECK_NEAR(s->lights[0].radiance.x, 20, 0);
		CHECK(s->lights[0].n.y < -0.999f);
		CHECK_NEAR(s->lights[0].area, 130 * 105, 1);
	}
	rd_scene_destroy(s);
}

/* Sponza from sponza.obj.gz: 66,450 triangles less 6 exact duplicate
 * faces, every map_Kd found despite the case mismatches, each image once. */
static void sponza(void)
{
	struct rd_error err;
	const char *path = SCENES "sponza-dabrovic/sponza.obj.gz";
	struct rd_scene *s = load(path, &err);
	if (!s) {
		CHECK(0);
		return;
	}
	size_t dups = (size_t)warned_count(s, "duplicate triangles removed");
	CHECK(dups == 6);
	CHECK(model_tris(s) + dups == 66450);
	check_attributes(s);
	check_bounds(s, rd_v3(-17.4f, -0.9f, -7.8f), rd_v3(17.4f, 15.7f, 7.8f), 0.2f);
	check_default_camera(s);
	check_default_rig(s, path);
	CHECK(find_warning(s, "not found") == NULL);
	CHECK(find_warning(s, "cannot") == NULL);

	/* 20 materials; all but sp_01_stub_baza_ have a map_Kd */
	size_t with_base = 0, model_mats = 0;
	for (size_t i = 0; i < s->nmaterials; i++) {
		const struct rd_material *m = &s->materials[i];
		if (strcmp(m->name, RIG_NAME) == 0)
			continue;
		model_mats++;
		if (m->tex_base) {
			with_base++;
			CHECK(m->tex_base <= s->ntextures && s->textures[m->tex_base - 1].srgb);
			CHECK(s->textures[m->tex_base - 1].rgba8 != NULL);
		} else {
			CHECK(strcmp(m->name, "sp_01_stub_baza_") == 0);
		}
		if (m->tex_normal)
			CHECK(!s->textures[m->tex_normal - 1].srgb);
	}
	CHECK(model_mats == 20);
	CHECK(with_base == 19);
	/* names that differ from the files only in case resolve to the files */
	const char *mixed[] = {"/00_skap.JPG", "/reljef.JPG", "/KAMEN-stup.JPG", "/sp_luk.JPG"};
	for (size_t k = 0; k < sizeof(mixed) / sizeof(mixed[0]); k++) {
		int found = 0;
		for (size_t i = 0; i < s->ntextures; i++) {
			const char *n = s->textures[i].name;
			size_t ln = strlen(n), lm = strlen(mixed[k]);
			found += ln >= lm && strcmp(n + ln - lm, mixed[k]) == 0 && s->textures[i].srgb;
		}
		CHECK(found == 1);
	}
	/* each (image, use) pair loaded once */
	for (size_t i = 0; i < s->ntextures; i++)
		for (size_t j = i + 1; j < s->ntextures; j++)
			CHECK(strcmp(s->textures[i].name, s->textures[j].name) != 0 ||
			      s->textures[i].srgb != s->textures[j].srgb);
	rd_scene_destroy(s);
}

struct gltf_case {
	const char *file;
	size_t tris, textures;
	rd_vec3 lo, hi;
};

/* The Khronos samples: counts, PBR materials, embedded and external
 * textures with the right colour flags, assimp's appended default material
 * left out. */
static void khronos_gltf(void)
{
	static const struct gltf_case g[] = {
		{SCENES "gltf-box/Box.gltf", 12, 0, {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}},
		{SCENES "gltf-box-textured/BoxTextured.gltf", 12, 1, {-0.5f, -0.5f, -0.5f}, {0.5f, 0.5f, 0.5f}},
		{SCENES "gltf-duck/Duck.gltf", 4212, 1, {-0.693f, 0.099f, -0.613f}, {0.962f, 1.64f, 0.539f}},
		{SCENES "gltf-normal-tangent-test/NormalTangentTest.gltf", 7774, 3, {-1.11f, -1.2f, -0.01f}, {1.11f, 0.95f, 0.08f}},
		{SCENES "gltf-water-bottle/WaterBottle.gltf", 4510, 4, {-0.0545f, -0.1302f, -0.0545f}, {0.0545f, 0.1302f, 0.0545f}}};
	for (size_t i = 0; i < sizeof(g) / sizeof(g[0]); i++) {
		struct rd_error err;
		struct rd_scene *s = load(g[i].file, &err);
		CHECK(s != NULL);
		if (!s)
			continue;
		CHECK(model_tris(s) == g[i].tris);
		CHECK(warned_count(s, "duplicate triangles removed") == 0);
		CHECK(s->ntextures == g[i].textures);
		CHECK(s->nmaterials == 2); /* the model's one + the rig's */
		check_attributes(s);
		check_bounds(s, g[i].lo, g[i].hi, 0.01f);
		check_default_camera(s);
		check_default_rig(s, g[i].file);
		const struct rd_material *m = &s->materials[s->tri_material[0]];
		CHECK(m->type == RD_MAT_PBR);
		CHECK(m->alpha_mode == RD_ALPHA_OPAQUE);
		CHECK_NEAR(m->alpha, 1, 0);
		CHECK_NEAR(m->ior, 1.5, 0);
		if (g[i].textures) {
			CHECK(m->tex_base && s->textures[m->tex_base - 1].srgb);
			CHECK(s->tri_flags[0] & RD_TRI_UVS);
			CHECK(s->tri_flags[0] & RD_TRI_TANGENTS);
		}
		if (i == 0) {
			CHECK_NEAR(m->albedo.x, 0.8, 1e-6);
			CHECK_NEAR(m->albedo.y, 0, 0);
			CHECK_NEAR(m->metallic, 0, 0);
			CHECK_NEAR(m->roughness, 1, 0);
			CHECK(!(s->tri_flags[0] & RD_TRI_UVS));
		}
		if (g[i].textures >= 3) {
			CHECK(m->tex_mr && !s->textures[m->tex_mr - 1].srgb);
			CHECK(m->tex_occlusion == m->tex_mr); /* the packed ORM image, loaded once */
			CHECK(m->tex_normal && !s->textures[m->tex_normal - 1].srgb);
			CHECK(s->textures[m->tex_base - 1].width == 2048);
			CHECK_NEAR(m->normal_scale, 1, 0);
		}
		if (g[i].textures == 4) {
			/* WaterBottle: emissive texture (sRGB), factor 1 as nits */
			CHECK(m->tex_emissive && s->textures[m->tex_emissive - 1].srgb);
			CHECK(strstr(s->textures[m->tex_emissive - 1].name, "WaterBottle_emissive.png") != NULL);
			CHECK(strstr(s->textures[m->tex_mr - 1].name, "occlusionRoughnessMetallic") != NULL);
			CHECK(strstr(s->textures[m->tex_normal - 1].name, "WaterBottle_normal.png") != NULL);
			CHECK_NEAR(m->radiance.x, 1, 0);
			CHECK_NEAR(m->metallic, 1, 0);
		}
		rd_scene_destroy(s);
	}
}

/* --- broken input --- */

static void make_tmpdir(void)
{
	snprintf(tmpdir, sizeof(tmpdir), "/tmp/rd_test_model.XXXXXX");
	if (!mkdtemp(tmpdir)) {
		perror("mkdtemp");
		exit(1);
	}
}

static void remove_tree(const char *dir)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	char p[512];
	struct stat sb;

	if (!d)
		return;
	while ((e = readdir(d))) {
		if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
			continue;
		snprintf(p, sizeof(p), "%s/%s", dir, e->d_name);
		if (lstat(p, &sb) == 0 && S_ISDIR(sb.st_mode))
			remove_tree(p);
		else
			unlink(p);
	}
	closedir(d);
	rmdir(dir);
}


/* Copies the first `bytes` bytes of src (all of it: SIZE_MAX) to tmpdir/name. */
static void copy_file(const char *src, const char *name, size_t bytes)
{
	char dst[256], buf[65536];
	FILE *in = fopen(src, "rb"), *out;
	size_t n, total = 0;

	snprintf(dst, sizeof(dst), "%s/%s", tmpdir, name);
	out = fopen(dst, "wb");
	if (!in || !out) {
		printf("  cannot copy %s to %s\n", src, dst);
		exit(1);
	}
	while (total < bytes && (n = fread(buf, 1, sizeof(buf), in)) > 0) {
		if (n > bytes - total)
			n = bytes - total;
		fwrite(buf, 1, n, out);
		total += n;
	}
	fclose(in);
	fclose(out);
}

static long file_size(const char *path)
{
	struct stat sb;
	return stat(path, &sb) == 0 ? (long)sb.st_size : -1;
}

static void write_text(const char *name, const char *text)
{
	char dst[256];
	snprintf(dst, sizeof(dst), "%s/%s", tmpdir, name);
	FILE *f = fopen(dst, "wb");
	if (!f) {
		printf("  cannot write %s\n", dst);
		exit(1);
	}
	fputs(text, f);
	fclose(f);
}

static void tmp_path(char *out, size_t cap, const char *name)
{
	snprintf(out, cap, "%s/%s", tmpdir, name);
}

static void write_glb(const char *name, int gz);

static void truncated_and_broken_files(void)
{
	struct rd_error err;
	struct rd_scene *s = NULL;
	char path[256];

	/* Box.gltf cut in half: not JSON any more, a clean error naming it */
	copy_file(SCENES "gltf-box/Box.gltf", "half.gltf", (size_t)file_size(SCENES "gltf-box/Box.gltf") / 2);
	tmp_path(path, sizeof(path), "half.gltf");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && s == NULL);
	CHECK(strstr(err.msg, path) != NULL);

	/* WaterBottle.gltf without its .bin: assimp cannot load it at all */
	copy_file(SCENES "gltf-water-bottle/WaterBottle.gltf", "WaterBottle.gltf", SIZE_MAX);
	tmp_path(path, sizeof(path), "WaterBottle.gltf");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && s == NULL);
	CHECK(strstr(err.msg, "WaterBottle.bin") != NULL && strstr(err.msg, path) != NULL);

	/* ... with a truncated .bin: loads what is there, the rest zeros, with a
	 * warning saying so (here the indices are past the cut: every
	 * triangle collapses onto vertex 0, and the copies are removed) */
	copy_file(SCENES "gltf-water-bottle/WaterBottle.bin", "WaterBottle.bin", 100000);
	s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(find_warning(s, "buffer WaterBottle.bin holds 100000 of the 149412 bytes it "
				      "declares (truncated?): the rest read as zeros") != NULL);
		CHECK(model_tris(s) >= 1);
		rd_scene_destroy(s);
	} else {
		printf("  %s\n", err.msg);
	}

	/* a .glb cut in its last index: its header's length is met with
	 * zeros, the triangle keeps two of its corners */
	{
		char whole[256], cut[256];
		write_glb("whole.glb", 0);
		tmp_path(whole, sizeof(whole), "whole.glb");
		long n = file_size(whole);
		copy_file(whole, "cut.glb", (size_t)n - 4);
		tmp_path(cut, sizeof(cut), "cut.glb");
		s = load(cut, &err);
		CHECK(s != NULL);
		if (s) {
			char want[160];
			snprintf(want, sizeof(want), "holds %ld of the %ld bytes its header declares", n - 4, n);
			CHECK(find_warning(s, want) != NULL);
			rd_scene_destroy(s);
		} else {
			printf("  %s\n", err.msg);
		}
	}

	/* ... with the whole .bin but no PNGs: loads, each missing texture a
	 * warning naming it, the material keeping its factors */
	copy_file(SCENES "gltf-water-bottle/WaterBottle.bin", "WaterBottle.bin", SIZE_MAX);
	s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(model_tris(s) == 4510);
		CHECK(s->ntextures == 0);
		CHECK(find_warning(s, "texture WaterBottle_baseColor.png not found") != NULL);
		CHECK(find_warning(s, "texture WaterBottle_normal.png not found") != NULL);
		CHECK(find_warning(s, "texture WaterBottle_emissive.png not found") != NULL);
		CHECK(find_warning(s, "texture WaterBottle_occlusionRoughnessMetallic.png not found") != NULL);
		CHECK(s->materials[s->tri_material[0]].tex_base == 0);
		rd_scene_destroy(s);
	}

	/* An unreadable texture: a warning naming the file */
	write_text("WaterBottle_baseColor.png", "not a png");
	s = load(path, &err);
	if (s) {
		CHECK(find_warning(s, "WaterBottle_baseColor.png: cannot decode") != NULL);
		rd_scene_destroy(s);
	} else {
		CHECK(0);
	}

	/* A truncated OBJ (cut inside a face line): partly loaded, repaired */
	copy_file(SCENES "cornell-box/CornellBox-Sphere.obj", "sphere.obj", 60000);
	copy_file(SCENES "cornell-box/CornellBox-Sphere.mtl", "CornellBox-Sphere.mtl", SIZE_MAX);
	tmp_path(path, sizeof(path), "sphere.obj");
	s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(model_tris(s) > 100 && model_tris(s) < 2188);
		CHECK(s->nwarnings > 0);
		check_attributes(s);
		rd_scene_destroy(s);
	}

	/* A PLY cut inside its vertices (assimp's Triangulate asserts on the
	 * empty faces it makes): a clean error */
	copy_file(SCENES "stanford-bunny/bun_zipper_res2.ply", "cut.ply", 100000);
	tmp_path(path, sizeof(path), "cut.ply");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && s == NULL);
	CHECK(strstr(err.msg, path) != NULL);

	/* Not gzip data behind a .gz name */
	write_text("bad.obj.gz", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
	tmp_path(path, sizeof(path), "bad.obj.gz");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && s == NULL);
	CHECK(strstr(err.msg, "gzip") != NULL);

	/* Missing files and unknown formats */
	CHECK(rd_scene_load("/nonexistent/dir/model.gltf", &s, &err) == RD_ERR_IO && s == NULL);
	CHECK(strstr(err.msg, "/nonexistent/dir/model.gltf") != NULL);
	CHECK(rd_scene_load("/nonexistent/dir/model.obj.gz", &s, &err) == RD_ERR_IO);
	CHECK(rd_scene_load(tmpdir, &s, &err) == RD_ERR_INPUT); /* no extension */
	CHECK(strstr(err.msg, "unknown scene format") != NULL);
	tmp_path(path, sizeof(path), "x.fbx");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT);

	/* Points and lines are skipped with a warning; with nothing else,
	 * the file has no triangles */
	write_text("mixed.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nl 1 2\n");
	tmp_path(path, sizeof(path), "mixed.obj");
	s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(model_tris(s) == 1);
		CHECK(warned_count(s, "point and line primitives skipped") == 1);
		rd_scene_destroy(s);
	}

	/* PLY vertex colours: ignored, said so */
	write_text("colours.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
				  "property float y\nproperty float z\nproperty uchar red\n"
				  "property uchar green\nproperty uchar blue\nelement face 1\n"
				  "property list uchar int vertex_indices\nend_header\n"
				  "0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n");
	tmp_path(path, sizeof(path), "colours.ply");
	s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(model_tris(s) == 1);
		CHECK(find_warning(s, "vertex colours ignored") != NULL);
		rd_scene_destroy(s);
	}

	/* An OBJ of points and lines only */
	write_text("lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\np 3\n");
	tmp_path(path, sizeof(path), "lines.obj");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && s == NULL);
	CHECK(strstr(err.msg, "no triangles") != NULL);
}

/* Texture names as Windows tools write them: other letter case, trailing
 * spaces and CR, backslashes; a texture shared by materials loads once. */
static void obj_texture_names(void)
{
	struct rd_error err;
	char path[256], hdr[4096], mtl[8192];
	unsigned char px[4 * 4] = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};

	tmp_path(path, sizeof(path), "Tex");
	mkdir(path, 0700);
	tmp_path(path, sizeof(path), "Tex/Brick.png");
	CHECK(stbi_write_png(path, 2, 2, 4, px, 8) != 0);
	/* d: an absolute path to a Radiance .hdr */
	if (!realpath(SCENES "env-venice-sunset/venice_sunset_1k.hdr", hdr)) {
		CHECK(0);
		return;
	}
	snprintf(mtl, sizeof(mtl), "newmtl a\r\nKd 1 1 1\r\nmap_Kd tex\\BRICK.PNG  \r\n"
		 "newmtl b\r\nKd 0.5 0.5 0.5\r\nKs 0.1 0.1 0.1\r\nNs 30\r\nmap_Kd TEX/brick.png\r\n"
		 "newmtl c\r\nKd 1 1 1\r\nmap_Kd missing.png\r\n"
		 "newmtl d\r\nKd 1 1 1\r\nmap_Kd %s\r\n", hdr);
	write_text("quad.mtl", mtl);
	write_text("quad.obj", "mtllib quad.mtl\r\n"
			       "v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\nv 0 0 1\r\nv 1 0 1\r\n"
			       "vt 0 0\r\nvt 1 0\r\nvt 1 1\r\nvt 0 1\r\n"
			       "usemtl a\r\nf 1/1 2/2 3/3 4/4\r\nusemtl b\r\nf 1/1 2/2 6/3 5/4\r\n"
			       "usemtl c\r\nf 4/1 3/2 6/3\r\nusemtl d\r\nf 2/1 3/2 6/3\r\n");
	tmp_path(path, sizeof(path), "quad.obj");
	struct rd_scene *s = load(path, &err);
	if (!s) {
		CHECK(0);
		return;
	}
	CHECK(model_tris(s) == 6);
	CHECK(s->ntextures == 2);
	long a = find_material(s, "a"), b = find_material(s, "b"), c = find_material(s, "c");
	long d = find_material(s, "d");
	CHECK(d >= 0);
	if (d >= 0 && s->materials[d].tex_base == 2) {
		/* .hdr: float RGBA, no sRGB curve */
		const struct rd_texture *t = &s->textures[1];
		CHECK(t->rgbaf != NULL && t->rgba8 == NULL && !t->srgb);
		CHECK(t->width == 1024 && t->height == 512);
		CHECK(isfinite(t->rgbaf[0]) && t->rgbaf[3] == 1.0f);
	} else {
		CHECK(0);
	}
	CHECK(a >= 0 && b >= 0 && c >= 0);
	if (a >= 0 && b >= 0 && c >= 0) {
		CHECK(s->materials[a].tex_base == 1 && s->materials[b].tex_base == 1);
		CHECK(s->materials[c].tex_base == 0);
		CHECK(s->materials[b].type == RD_MAT_PLASTIC);
		CHECK_NEAR(s->materials[b].roughness, 0.5, 1e-6); /* Ns 30: (2 / 32)^(1/4) */
	}
	if (s->ntextures >= 1) {
		CHECK(s->textures[0].width == 2 && s->textures[0].height == 2 && s->textures[0].srgb);
		CHECK(s->textures[0].rgba8 && memcmp(s->textures[0].rgba8, px, sizeof(px)) == 0);
		CHECK(strstr(s->textures[0].name, "Tex/Brick.png") != NULL);
	}
	CHECK(find_warning(s, "texture missing.png not found") != NULL);
	CHECK(s->tri_flags[0] & RD_TRI_TANGENTS);
	check_attributes(s);
	rd_scene_destroy(s);
}

/* An OBJ cube without normals: assimp smooths generated normals only up to
 * 60 degrees, so its 90-degree edges stay hard (face normals, axis-aligned)
 * while two triangles meeting at 30 degrees share averaged normals. */
static void obj_generated_normals_keep_hard_edges(void)
{
	struct rd_error err;
	char path[256];
	write_text("cube.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
			       "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n"
			       "v 3 0 0\nv 4 0 0\nv 3.5 0.134 0.5\n"
			       "f 9 10 11\nv 3 0 0\nv 4 0 0\nv 3.5 0.134 -0.5\nf 14 13 12\n");
	tmp_path(path, sizeof(path), "cube.obj");
	struct rd_scene *s = load(path, &err);
	if (!s) {
		CHECK(0);
		return;
	}
	CHECK(model_tris(s) == 14);
	size_t hard = 0, smooth = 0;
	for (size_t t = 0; t < s->ntriangles; t++) {
		if (is_rig(s, t))
			continue;
		for (int k = 0; k < 3; k++) {
			size_t v = s->indices[3 * t + (size_t)k];
			const float *n = s->normals + 3 * v, *p = s->positions + 3 * v;
			float m = fmaxf(fabsf(n[0]), fmaxf(fabsf(n[1]), fabsf(n[2])));
			if (p[0] < 2)
				hard += m > 0.9999f && rd_v3_dot(rd_v3(n[0], n[1], n[2]), s->tri_normal[t]) > 0.9999f;
			else if (p[2] == 0)
				smooth += fabsf(n[2]) < 1e-4f; /* the shared edge: averaged */
		}
	}
	CHECK(hard == 36);
	CHECK(smooth == 4);
	rd_scene_destroy(s);
}

/* A binary glTF built here (one triangle under a translated node, a
 * material using the extensions assimp 5.2 reads), as .glb and .glb.gz. */
static void write_glb_json(const char *name, int gz, const char *json_text, size_t json_len);

static void write_glb(const char *name, int gz)
{
	static const char json_text[] =
		"{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
		"\"nodes\":[{\"mesh\":0,\"translation\":[0,0,-2]}],"
		"\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"material\":0}]}],"
		"\"materials\":[{\"name\":\"glass\",\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.2,0.4,0.6,0.9],"
		"\"metallicFactor\":0.25,\"roughnessFactor\":0.75},\"emissiveFactor\":[4,2,0],"
		"\"alphaMode\":\"MASK\",\"alphaCutoff\":0.3,\"doubleSided\":true,"
		"\"extensions\":{\"KHR_materials_ior\":{\"ior\":1.7},"
		"\"KHR_materials_transmission\":{\"transmissionFactor\":0.5}}}],"
		"\"extensionsUsed\":[\"KHR_materials_ior\",\"KHR_materials_transmission\"],"
		"\"buffers\":[{\"byteLength\":44}],"
		"\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
		"{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}],"
		"\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
		"\"min\":[0,0,0],\"max\":[1,1,0]},"
		"{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]}";
	write_glb_json(name, gz, json_text, sizeof(json_text) - 1);
}

/* A .glb (or .glb.gz) of json_text and one triangle's buffer: 3 float
 * positions (0,0,0), (1,0,0), (0,1,0) then 3 uint16 indices, 44 bytes */
static void write_glb_json(const char *name, int gz, const char *json_text, size_t json_len)
{
	const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
	const uint16_t idx[4] = {0, 1, 2, 0};
	uint32_t jlen = (uint32_t)(json_len + 3) & ~3u, blen = 44;
	uint32_t total = 12 + 8 + jlen + 8 + blen;
	unsigned char buf[4096];
	size_t o = 0;
	uint32_t head[5] = {0x46546C67, 2, total, jlen, 0x4E4F534A};
	memcpy(buf, head, sizeof(head));
	o = sizeof(head);
	memset(buf + o, ' ', jlen);
	memcpy(buf + o, json_text, json_len);
	o += jlen;
	uint32_t bhead[2] = {blen, 0x004E4942};
	memcpy(buf + o, bhead, 8);
	o += 8;
	memcpy(buf + o, pos, sizeof(pos));
	memcpy(buf + o + sizeof(pos), idx, sizeof(idx));
	o += blen;
	char path[256];
	tmp_path(path, sizeof(path), name);
	if (gz) {
		gzFile f = gzopen(path, "wb");
		gzwrite(f, buf, (unsigned)o);
		gzclose(f);
	} else {
		FILE *f = fopen(path, "wb");
		fwrite(buf, 1, o, f);
		fclose(f);
	}
}

static void gltf_binary_and_material_extensions(void)
{
	const char *names[2] = {"tri.glb", "tri.glb.gz"};
	for (int gz = 0; gz < 2; gz++) {
		struct rd_error err;
		char path[256];
		write_glb(names[gz], gz);
		tmp_path(path, sizeof(path), names[gz]);
		struct rd_scene *s = load(path, &err);
		CHECK(s != NULL);
		if (!s)
			continue;
		CHECK(s->ntriangles == 1);
		CHECK(s->nmaterials == 1); /* emits: no rig */
		CHECK(find_warning(s, "no lights") == NULL);
		CHECK_NEAR(s->background.x, 0, 0);
		check_bounds(s, rd_v3(0, 0, -2), rd_v3(1, 1, -2), 0);
		const struct rd_material *m = &s->materials[0];
		CHECK(strcmp(m->name, "glass") == 0);
		CHECK(m->type == RD_MAT_PBR);
		CHECK_NEAR(m->albedo.x, 0.2, 1e-6);
		CHECK_NEAR(m->albedo.z, 0.6, 1e-6);
		CHECK_NEAR(m->alpha, 0.9, 1e-6);
		CHECK_NEAR(m->metallic, 0.25, 1e-6);
		CHECK_NEAR(m->roughness, 0.75, 1e-6);
		CHECK_NEAR(m->ior, 1.7, 1e-6);
		CHECK_NEAR(m->transmission, 0.5, 1e-6);
		CHECK(m->alpha_mode == RD_ALPHA_MASK);
		CHECK_NEAR(m->alpha_cutoff, 0.3, 1e-6);
		CHECK(m->two_sided);
		/* emissive factor x strength 1, as nits; the triangle is a light */
		CHECK_NEAR(m->radiance.x, 4, 0);
		CHECK_NEAR(m->radiance.y, 2, 0);
		CHECK(s->nlights == 1 && s->lights[0].two_sided);
		check_default_camera(s);
		rd_scene_destroy(s);
	}
}

/* What assimp 5.2 leaves out of a glTF, read from its JSON: the emissive
 * strength of each material (by the file's order: the second material has
 * no name), and a warning for each extension nothing here uses */
static void gltf_emissive_strength_and_extensions(void)
{
	static const char json_text[] =
		"{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0,1]}],"
		"\"nodes\":[{\"mesh\":0,\"translation\":[0,0,-2]},{\"mesh\":1,\"translation\":[2,0,-2]}],"
		"\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"material\":0}]},"
		"{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"material\":1}]}],"
		"\"materials\":[{\"name\":\"sign\",\"emissiveFactor\":[4,2,0],"
		"\"extensions\":{\"KHR_materials_emissive_strength\":{\"emissiveStrength\":2.5},"
		"\"KHR_materials_clearcoat\":{\"clearcoatFactor\":1}}},"
		"{\"emissiveFactor\":[1,1,1],"
		"\"extensions\":{\"KHR_materials_emissive_strength\":{\"emissiveStrength\":7}}}],"
		"\"extensionsUsed\":[\"KHR_materials_emissive_strength\",\"KHR_materials_clearcoat\","
		"\"KHR_lights_punctual\"],"
		"\"extensionsRequired\":[\"KHR_mesh_quantization\"],"
		"\"buffers\":[{\"byteLength\":44}],"
		"\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
		"{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}],"
		"\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
		"\"min\":[0,0,0],\"max\":[1,1,0]},"
		"{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]}";
	const char *names[2] = {"ext.glb", "ext.glb.gz"};
	for (int gz = 0; gz < 2; gz++) {
		struct rd_error err;
		char path[256];
		write_glb_json(names[gz], gz, json_text, sizeof(json_text) - 1);
		tmp_path(path, sizeof(path), names[gz]);
		struct rd_scene *s = load(path, &err);
		CHECK(s != NULL);
		if (!s) {
			printf("  %s\n", err.msg);
			continue;
		}
		CHECK(s->ntriangles == 2 && s->nmaterials == 2);
		/* each triangle's material: emissive factor x strength */
		int seen = 0;
		for (size_t t = 0; t < s->ntriangles; t++) {
			const struct rd_material *m = &s->materials[s->tri_shade[t].material];
			float x = s->positions[3 * s->indices[3 * t]];
			if (x < 1) { /* the first node's */
				CHECK(strcmp(m->name, "sign") == 0);
				CHECK_NEAR(m->radiance.x, 10, 0);
				CHECK_NEAR(m->radiance.y, 5, 0);
				seen |= 1;
			} else {
				CHECK_NEAR(m->radiance.x, 7, 0);
				CHECK_NEAR(m->radiance.z, 7, 0);
				seen |= 2;
			}
		}
		CHECK(seen == 3);
		CHECK(find_warning(s, "glTF extension KHR_materials_clearcoat is not supported") != NULL);
		CHECK(find_warning(s, "glTF extension KHR_lights_punctual is not supported") != NULL);
		CHECK(find_warning(s, "KHR_mesh_quantization is required by the file") != NULL);
		CHECK(find_warning(s, "emissive_strength") == NULL);
		rd_scene_destroy(s);
	}
}

/* A model open on one side, its walls facing in, is seen through that
 * side, with the rig beside the camera: a box open towards -X, and a
 * ground plane facing +Y (seen from above, the image's top towards -Z) */
static void open_models_are_seen_from_their_open_side(void)
{
	/* a unit box without its x = 0 wall; faces wound to face inwards */
	static const char box[] =
		"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
		"f 2 6 7 3\n"  /* x = 1, facing -x */
		"f 1 5 6 2\n"  /* y = 0, facing +y */
		"f 4 3 7 8\n"  /* y = 1, facing -y */
		"f 1 2 3 4\n"  /* z = 0, facing +z */
		"f 5 8 7 6\n"; /* z = 1, facing -z */
	static const char ground[] = "v -5 0 -5\nv 5 0 -5\nv 5 0 5\nv -5 0 5\nf 1 4 3 2\n";
	const char *text[2] = {box, ground}, *name[2] = {"openx.obj", "ground.obj"};
	for (int k = 0; k < 2; k++) {
		struct rd_error err;
		char path[256];
		write_text(name[k], text[k]);
		tmp_path(path, sizeof(path), name[k]);
		struct rd_scene *s = load(path, &err);
		if (!s) {
			printf("  %s\n", err.msg);
			CHECK(0);
			continue;
		}
		rd_vec3 lo, hi;
		model_bounds(s, &lo, &hi);
		const struct rd_camera *cam = &s->camera;
		rd_vec3 fwd = rd_v3_norm(rd_v3_sub(cam->target, cam->origin));
		if (k == 0) {
			CHECK(cam->origin.x < lo.x);
			CHECK_NEAR(fwd.x, 1, 1e-6);
			CHECK_NEAR(cam->up.y, 1, 0);
		} else {
			CHECK(cam->origin.y > hi.y);
			CHECK_NEAR(fwd.y, -1, 1e-6);
			CHECK_NEAR(cam->up.z, -1, 0);
		}
		/* the rig's light on the camera's side, facing the model */
		size_t rig = 0;
		for (size_t t = 0; t < s->ntriangles; t++)
			if (is_rig(s, t)) {
				rig++;
				const float *p = s->positions + 3 * s->indices[3 * t];
				CHECK(k == 0 ? p[0] < lo.x : p[1] > hi.y);
				rd_vec3 n = s->tri_normal[t];
				CHECK(k == 0 ? n.x > 0.5f : n.y < -0.5f);
			}
		CHECK(rig == 2);
		rd_scene_destroy(s);
	}
}

/* --- JSON "models" --- */

/* Bounds of triangles [t0, t1) and how many of them have the shading
 * normal of their first vertex on the side of the geometric normal. */
static size_t range_bounds(const struct rd_scene *s, size_t t0, size_t t1, rd_vec3 *lo, rd_vec3 *hi)
{
	size_t agree = 0;
	*lo = rd_v3(INFINITY, INFINITY, INFINITY);
	*hi = rd_v3(-INFINITY, -INFINITY, -INFINITY);
	for (size_t t = t0; t < t1 && t < s->ntriangles; t++) {
		for (int k = 0; k < 3; k++) {
			const float *p = s->positions + 3 * s->indices[3 * t + (size_t)k];
			*lo = rd_v3(fminf(lo->x, p[0]), fminf(lo->y, p[1]), fminf(lo->z, p[2]));
			*hi = rd_v3(fmaxf(hi->x, p[0]), fmaxf(hi->y, p[1]), fmaxf(hi->z, p[2]));
		}
		if (s->tri_flags[t] & RD_TRI_NORMALS) {
			const float *nv = s->normals + 3 * s->indices[3 * t];
			agree += rd_v3_dot(rd_v3(nv[0], nv[1], nv[2]), s->tri_normal[t]) > 0;
		}
	}
	return agree;
}

/* models[].materials replaces a model's materials by name: the Cornell
 * box's left wall made blue and its light a black Lambert (so the scene
 * has no light left), a name the file lacks a warning; bad entries are
 * errors naming the field */
static void json_models_remap_materials(void)
{
	struct rd_error err;
	char path[256], json[8192], abs[4096];
	if (!realpath(SCENES "cornell-box/CornellBox-Original.obj", abs)) {
		CHECK(0);
		return;
	}
	static const char *const head =
		"{\"camera\": {\"origin\": [0, 1, 3], \"target\": [0, 1, 0], \"vfov_deg\": 40},\n"
		" \"materials\": {\"blue\": {\"type\": \"lambert\", \"albedo\": [0.1, 0.1, 0.8]},\n"
		"               \"dark\": {\"type\": \"lambert\", \"albedo\": [0, 0, 0]}},\n";
	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"%s\", \"materials\": "
		 "{\"leftWall\": \"blue\", \"light\": \"dark\", \"noSuchWall\": \"blue\"}}]}", head, abs);
	write_text("remap.json", json);
	tmp_path(path, sizeof(path), "remap.json");
	struct rd_scene *s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		long blue = find_material(s, "blue"), dark = find_material(s, "dark");
		long left = find_material(s, "leftWall"), right = find_material(s, "rightWall");
		size_t nblue = 0, ndark = 0;
		for (size_t t = 0; t < s->ntriangles; t++) {
			nblue += s->tri_material[t] == (uint32_t)blue;
			ndark += s->tri_material[t] == (uint32_t)dark;
		}
		printf("  remapped: %zu blue, %zu dark triangles, %zu lights\n", nblue, ndark,
		       s->nlights);
		CHECK(blue >= 0 && dark >= 0 && nblue == 2 && ndark == 2);
		CHECK(left < 0);   /* never converted: nothing uses it */
		CHECK(right >= 0); /* the others are the file's */
		CHECK(s->nlights == 0);
		CHECK(find_warning(s, "materials: the file has no material \"noSuchWall\", ignored"));
		rd_scene_destroy(s);
	}
	struct {
		const char *materials, *want;
	} bad[] = {
	    {"\"materials\": [1]", "models[0].materials: not an object"},
	    {"\"materials\": {\"leftWall\": 3}", "models[0].materials.leftWall: not the name of a material"},
	    {"\"materials\": {\"leftWall\": \"nope\"}", "models[0].materials.leftWall: unknown material \"nope\""},
	    {"\"material\": \"blue\", \"materials\": {\"leftWall\": \"blue\"}", "models[0].material: give material"},
	};
	for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
		snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"%s\", %s}]}", head, abs,
			 bad[k].materials);
		write_text("remap.json", json);
		struct rd_scene *b = NULL;
		CHECK(rd_scene_load(path, &b, &err) == RD_ERR_INPUT && b == NULL);
		if (!strstr(err.msg, bad[k].want)) {
			printf("  \"%s\" lacks \"%s\"\n", err.msg, bad[k].want);
			CHECK(0);
		}
	}
}

static void json_models_place_the_bunny(void)
{
	struct rd_error err;
	char path[256], json[8192], abs[4096];
	struct rd_scene *ref = load(SCENES "stanford-bunny/bun_zipper_res4.ply", &err);
	rd_vec3 lo, hi, l, h;

	if (!ref || !realpath(SCENES "stanford-bunny/bun_zipper_res4.ply", abs)) {
		CHECK(0);
		rd_scene_destroy(ref);
		return;
	}
	size_t n = model_tris(ref);
	size_t ref_agree = range_bounds(ref, 0, n, &lo, &hi);
	rd_scene_destroy(ref);
	tmp_path(path, sizeof(path), "models");
	mkdir(path, 0700);
	copy_file(SCENES "stanford-bunny/bun_zipper_res4.ply", "models/bunny.ply", SIZE_MAX);

	/* shapes, then models, then lights: the models' triangles come first */
	static const char *const head =
		"{\"camera\": {\"origin\": [0, 0, 5], \"target\": [0, 0, 0], \"vfov_deg\": 40},\n"
		" \"materials\": {\"red\": {\"type\": \"lambert\", \"albedo\": [0.8, 0.1, 0.1]},\n"
		"               \"lamp\": {\"type\": \"emitter\", \"radiance\": [5, 5, 5]}},\n"
		" \"lights\": [{\"type\": \"quad\", \"material\": \"lamp\", \"quad\": "
		"[[-1, 3, -1], [1, 3, -1], [1, 3, 1], [-1, 3, 1]]}],\n";

	/* translate + uniform scale, by a path relative to the JSON file */
	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"models/bunny.ply\", "
		 "\"transform\": {\"translate\": [1, 2, 3], \"scale\": 2}, \"material\": \"red\"}]}", head);
	write_text("a.json", json);
	tmp_path(path, sizeof(path), "a.json");
	struct rd_scene *s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(s->ntriangles == n + 2);
		CHECK(find_material(s, RIG_NAME) < 0 && find_warning(s, "no lights") == NULL);
		CHECK(s->nlights == 1);
		/* (near-zero dot products may round either way: +-2) */
		size_t a0 = range_bounds(s, 0, n, &l, &h);
		CHECK(a0 + 2 >= ref_agree && a0 <= ref_agree + 2);
		CHECK_NEAR(l.x, 2 * lo.x + 1, 1e-5);
		CHECK_NEAR(l.y, 2 * lo.y + 2, 1e-5);
		CHECK_NEAR(l.z, 2 * lo.z + 3, 1e-5);
		CHECK_NEAR(h.x, 2 * hi.x + 1, 1e-5);
		CHECK_NEAR(h.y, 2 * hi.y + 2, 1e-5);
		CHECK_NEAR(h.z, 2 * hi.z + 3, 1e-5);
		long red = find_material(s, "red");
		size_t red_tris = 0;
		for (size_t t = 0; t < s->ntriangles; t++)
			red_tris += s->tri_material[t] == (uint32_t)red;
		CHECK(red_tris == n);
		CHECK_NEAR(s->camera.origin.z, 5, 0); /* the file's camera, not the default */
		check_attributes(s);
		rd_scene_destroy(s);
	}

	/* a row-major matrix (x + 5), and by absolute path a mirror in x then
	 * 90 degrees about Y (x' = z, z' = -(-x) = x) */
	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"models/bunny.ply\", "
		 "\"transform\": [1, 0, 0, 5,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]},\n"
		 "  {\"file\": \"%s\", \"transform\": {\"rotate_deg\": [0, 90, 0], \"scale\": [-1, 1, 1]}}]}",
		 head, abs);
	write_text("b.json", json);
	tmp_path(path, sizeof(path), "b.json");
	s = load(path, &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(s->ntriangles == 2 * n + 2);
		size_t a1 = range_bounds(s, 0, n, &l, &h);
		CHECK_NEAR(l.x, lo.x + 5, 1e-5);
		CHECK_NEAR(h.x, hi.x + 5, 1e-5);
		CHECK_NEAR(l.y, lo.y, 1e-6);
		CHECK_NEAR(h.z, hi.z, 1e-6);
		CHECK(a1 + 2 >= ref_agree && a1 <= ref_agree + 2);
		/* mirrored: shading normals still on the geometric normal's side */
		size_t a2 = range_bounds(s, n, 2 * n, &l, &h);
		CHECK_NEAR(l.x, lo.z, 1e-5);
		CHECK_NEAR(h.x, hi.z, 1e-5);
		CHECK_NEAR(l.z, lo.x, 1e-5);
		CHECK_NEAR(h.z, hi.x, 1e-5);
		CHECK_NEAR(l.y, lo.y, 1e-5);
		CHECK(a2 + 2 >= ref_agree && a2 <= ref_agree + 2);
		check_attributes(s);
		rd_scene_destroy(s);
	}

	/* a bad file names the field */
	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"models/nobunny.ply\"}]}", head);
	write_text("c.json", json);
	tmp_path(path, sizeof(path), "c.json");
	s = NULL;
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_IO && s == NULL);
	CHECK(strstr(err.msg, "models[0].file") != NULL && strstr(err.msg, "nobunny.ply") != NULL);

	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": 7}]}", head);
	write_text("d.json", json);
	tmp_path(path, sizeof(path), "d.json");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && strstr(err.msg, "models[0].file") != NULL);

	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"models/bunny.ply\", \"transform\": {\"scale\": 0}}]}", head);
	write_text("e.json", json);
	tmp_path(path, sizeof(path), "e.json");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && strstr(err.msg, "models[0].transform") != NULL);

	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"models/bunny.ply\", \"material\": \"gold\"}]}", head);
	write_text("f.json", json);
	tmp_path(path, sizeof(path), "f.json");
	CHECK(rd_scene_load(path, &s, &err) == RD_ERR_INPUT && strstr(err.msg, "models[0].material") != NULL);

	/* scene text that did not come from a file may not name files */
	snprintf(json, sizeof(json), "%s \"models\": [{\"file\": \"%s\"}]}", head, abs);
	CHECK(rd_scene_parse_json(json, strlen(json), "sent.json", &s, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "models[0].file") != NULL);
}

/* --- threads and memory --- */

static void *load_thread(void *arg)
{
	const char *const files[] = {SCENES "gltf-box/Box.gltf", SCENES "stanford-bunny/bun_zipper_res4.ply",
				     SCENES "cornell-box/CornellBox-Original.obj"};
	intptr_t ok = 1;
	for (int i = 0; i < 6; i++) {
		struct rd_error err;
		struct rd_scene *s = NULL;
		const char *f = files[((intptr_t)arg + i) % 3];
		ok &= rd_scene_load(f, &s, &err) == RD_OK && s && s->ntriangles > 0;
		rd_scene_destroy(s);
	}
	return (void *)ok;
}

static void concurrent_loads(void)
{
	pthread_t th[3];
	void *r;
	for (intptr_t i = 0; i < 3; i++)
		CHECK(pthread_create(&th[i], NULL, load_thread, (void *)i) == 0);
	for (int i = 0; i < 3; i++) {
		CHECK(pthread_join(th[i], &r) == 0);
		CHECK(r == (void *)1);
	}
}

/* Failing each allocation in turn never crashes or leaks (run under ASan):
 * the load fails with RD_ERR_NOMEM or, where only a warning's storage was
 * lost, succeeds. */
static void out_of_memory(void)
{
	int nomem = 0, bad = 0;
	for (long n = 0; n < 120; n++) {
		struct rd_error err;
		struct rd_scene *s = NULL;
		rd_mem_fail_after(n);
		enum rd_status st = rd_scene_load(SCENES "gltf-box-textured/BoxTextured.gltf", &s, &err);
		rd_mem_fail_after(-1);
		nomem += st == RD_ERR_NOMEM;
		bad += !(st == RD_OK || st == RD_ERR_NOMEM) || (st == RD_OK) != (s != NULL);
		if (st != RD_OK && st != RD_ERR_NOMEM)
			printf("  allocation %ld: %s\n", n, err.msg);
		rd_scene_destroy(s);
	}
	CHECK(bad == 0);
	CHECK(nomem > 20);
}

/* Faces laid twice: an exact copy is dropped, a copy wound the other way
 * kept and warned of, the same square cut along its other diagonal kept
 * and warned of as overlapping pairs (each of its two triangles overlaps
 * both of the first cut's; the reversed copy overlaps the second cut's
 * two as well: 6 pairs). A square beside it that only shares an edge is
 * no overlap, nor are the two halves of one cut. */
static void coplanar_overlaps_are_warned(void)
{
	write_text("twice.obj", "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv 3 0 -1\nv 3 0 1\n"
				"f 1 2 3\nf 1 3 4\n"   /* the square */
				"f 2 3 4\nf 2 4 1\n"   /* again, the other diagonal */
				"f 1 2 3\n"             /* an exact copy */
				"f 4 3 1\n"             /* a reversed copy */
				"f 2 5 6\nf 2 6 3\n"); /* a neighbour */
	char path[256];
	struct rd_error err;
	tmp_path(path, sizeof(path), "twice.obj");
	struct rd_scene *s = load(path, &err);
	CHECK(s != NULL);
	if (!s)
		return;
	CHECK(warned_count(s, "duplicate triangles removed") == 1);
	CHECK(warned_count(s, "triangles repeat another's corners wound the other way") == 1);
	CHECK(warned_count(s, "pairs of coplanar triangles overlap") == 6);
	CHECK(model_tris(s) == 7);
	rd_scene_destroy(s);
	/* a clean mesh says nothing: the bunny */
	s = load(SCENES "stanford-bunny/bun_zipper.ply", &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(find_warning(s, "overlap") == NULL);
		CHECK(find_warning(s, "wound the other way") == NULL);
		rd_scene_destroy(s);
	}
}

int main(void)
{
	make_tmpdir();
	RUN(stanford_bunnies);
	RUN(bunny_normals_are_smooth);
	RUN(mcguire_cornell_boxes);
	RUN(obj_material_rules);
	RUN(measured_cornell_box);
	RUN(sponza);
	RUN(khronos_gltf);
	RUN(truncated_and_broken_files);
	RUN(coplanar_overlaps_are_warned);
	RUN(obj_texture_names);
	RUN(obj_generated_normals_keep_hard_edges);
	RUN(gltf_binary_and_material_extensions);
	RUN(gltf_emissive_strength_and_extensions);
	RUN(open_models_are_seen_from_their_open_side);
	RUN(json_models_place_the_bunny);
	RUN(json_models_remap_materials);
	RUN(concurrent_loads);
	RUN(out_of_memory);
	remove_tree(tmpdir);
	TEST_MAIN_END();
}
