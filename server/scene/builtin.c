/* Built-in scenes: builtin:cornell (the shared Cornell PCG description) and
 * builtin:furnace (a closed emitting sphere whose every pixel converges to
 * 1 / (1 - albedo)); rd_scene_load's choice of loader by name. scene/ */
#include <stdio.h>
#include <string.h>
#include <strings.h>

#include "core/mem.h"
#include "scene.h"
#include "scene_int.h"

#include "cornell_json.inc"

const char *const rd_scene_builtin_names[] = {"cornell", "furnace", NULL};

/* The furnace: an icosahedron subdivided `levels` times and pushed onto the
 * unit sphere, wound so that normals point inwards; Lambert albedo 0.5 and a
 * one-sided emitted radiance 1 on the inside. Any closed surface with uniform
 * albedo a and emission E gives L = E / (1 - a) everywhere inside, so the
 * triangulation does not change the expected value. */
static enum rd_status build_furnace(struct rd_scene **out, struct rd_error *err)
{
	static const float t = 1.6180339887f;
	static const float ico_v[12][3] = {
		{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
		{0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
	static const int ico_f[20][3] = {
		{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
		{11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
		{3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
	const int levels = 3; /* 20 * 4^3 = 1280 triangles */
	struct rd_scene_builder b;
	struct rd_material m;
	uint32_t mat;
	enum rd_status st;
	rd_vec3 *tri = NULL, *next = NULL;
	size_t n = 20;

	if ((st = rd_scene_builder_init(&b, err)))
		return st;
	rd_material_init(&m, "furnace", RD_MAT_LAMBERT);
	m.albedo = rd_v3(0.5f, 0.5f, 0.5f);
	m.radiance = rd_v3(1, 1, 1);
	if ((st = rd_scene_builder_add_material(&b, &m, &mat, err)))
		goto fail;

	tri = rd_malloc(sizeof(rd_vec3) * 3 * 20);
	if (!tri)
		goto nomem;
	for (int f = 0; f < 20; f++)
		for (int k = 0; k < 3; k++) {
			const float *v = ico_v[ico_f[f][k]];
			tri[3 * f + k] = rd_v3_norm(rd_v3(v[0], v[1], v[2]));
		}
	for (int l = 0; l < levels; l++) {
		next = rd_malloc(sizeof(rd_vec3) * 3 * 4 * n);
		if (!next)
			goto nomem;
		for (size_t f = 0; f < n; f++) {
			rd_vec3 a = tri[3 * f], bb = tri[3 * f + 1], c = tri[3 * f + 2];
			rd_vec3 ab = rd_v3_norm(rd_v3_add(a, bb)), bc = rd_v3_norm(rd_v3_add(bb, c));
			rd_vec3 ca = rd_v3_norm(rd_v3_add(c, a));
			rd_vec3 *o = next + 12 * f;
			o[0] = a; o[1] = ab; o[2] = ca;
			o[3] = ab; o[4] = bb; o[5] = bc;
			o[6] = ca; o[7] = bc; o[8] = c;
			o[9] = ab; o[10] = bc; o[11] = ca;
		}
		rd_free(tri);
		tri = next;
		next = NULL;
		n *= 4;
	}
	/* The icosahedron's faces wind outwards; swap two vertices to face in. */
	for (size_t f = 0; f < n; f++)
		if ((st = rd_scene_builder_add_triangle(&b, tri[3 * f], tri[3 * f + 2], tri[3 * f + 1],
							mat, err)))
			goto fail;
	rd_free(tri);
	tri = NULL;

	snprintf(b.scene->name, sizeof(b.scene->name), "furnace");
	b.scene->camera = (struct rd_camera){.origin = {0, 0, 0}, .target = {0, 0, 1}, .up = {0, 1, 0}, .vfov_deg = 90.0f};
	b.scene->max_bounces = -1;
	b.scene->width = 64;
	b.scene->height = 64;
	st = rd_scene_builder_finish(&b, out, err);
	rd_scene_builder_release(&b);
	return st;
nomem:
	st = rd_error_set(err, RD_ERR_NOMEM, "out of memory building builtin:furnace");
fail:
	rd_free(tri);
	rd_free(next);
	rd_scene_builder_release(&b);
	return st;
}

enum rd_status rd_scene__builtin(const char *name, struct rd_scene **out, struct rd_error *err)
{
	*out = NULL;
	if (strcmp(name, "cornell") == 0)
		return rd_scene_parse_json(cornell_json, sizeof(cornell_json) - 1, "builtin:cornell",
					   out, err);
	if (strcmp(name, "furnace") == 0)
		return build_furnace(out, err);
	return rd_error_set(err, RD_ERR_INPUT, "builtin:%s: unknown built-in scene (cornell, furnace)",
			    name);
}

/* By name: builtin:NAME, .json, or a model file (rd_scene__model_format). */
enum rd_status rd_scene_load(const char *spec, struct rd_scene **out, struct rd_error *err)
{
	return rd_scene_load_confined(spec, NULL, out, err);
}

enum rd_status rd_scene_load_confined(const char *spec, const char *root, struct rd_scene **out,
				      struct rd_error *err)
{
	size_t n = strlen(spec);

	*out = NULL;
	if (strncmp(spec, "builtin:", 8) == 0)
		return rd_scene__builtin(spec + 8, out, err);
	if (root && rd_scene__inside(root, spec) < 0)
		return rd_error_set(err, RD_ERR_INPUT, "%s: leaves the scene root", spec);
	if (n > 5 && strcasecmp(spec + n - 5, ".json") == 0)
		return rd_scene_load_json_file(spec, root, out, err);
	if (rd_scene__model_format(spec))
		return rd_scene_load_model(spec, root, out, err);
	return rd_error_set(err, RD_ERR_INPUT,
			    "%s: unknown scene format (.json, .obj, .ply, .gltf, .glb, a model as .gz, "
			    "or builtin:NAME)", spec);
}
