/* The scene builder: indexed meshes with optional attributes next to plain
 * triangles, texture ownership, bad indices. */
#include "../test.h"

#include "core/mem.h"
#include "scene/scene.h"

static void mesh_attributes_and_plain_triangles(void)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_material m;
	struct rd_scene *s = NULL;
	uint32_t mat;
	const float pos[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
	const float nrm[] = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
	const float uv[] = {0, 0, 1, 0, 1, 1, 0, 1};
	const uint32_t idx[] = {0, 1, 2, 0, 2, 3};

	CHECK(rd_scene_builder_init(&b, &err) == RD_OK);
	rd_material_init(&m, "m", RD_MAT_LAMBERT);
	CHECK_NEAR(m.ior, 1.5, 0);
	CHECK(m.tex_base == 0);
	CHECK(rd_scene_builder_add_material(&b, &m, &mat, &err) == RD_OK);
	/* a plain triangle first: attributes appear later, zero-filled */
	CHECK(rd_scene_builder_add_triangle(&b, rd_v3(0, 0, 5), rd_v3(1, 0, 5), rd_v3(0, 1, 5), mat,
					    &err) == RD_OK);
	CHECK(rd_scene_builder_add_mesh(&b, pos, nrm, uv, NULL, 4, idx, 2, mat, &err) == RD_OK);
	/* an index past the vertices is bad input, nothing added */
	const uint32_t bad[] = {0, 1, 4};
	CHECK(rd_scene_builder_add_mesh(&b, pos, NULL, NULL, NULL, 4, bad, 1, mat, &err) ==
	      RD_ERR_INPUT);
	CHECK(strstr(err.msg, "index 4") != NULL);
	CHECK(rd_scene_builder_add_mesh(&b, pos, NULL, NULL, NULL, 4, idx, 1, 7, &err) ==
	      RD_ERR_INPUT);

	struct rd_texture t;
	memset(&t, 0, sizeof(t));
	t.width = t.height = 2;
	t.rgba8 = rd_malloc(16);
	uint32_t ti;
	CHECK(rd_scene_builder_add_texture(&b, &t, &ti, &err) == RD_OK);
	CHECK(ti == 0 && t.rgba8 == NULL);

	CHECK(rd_scene_builder_finish(&b, &s, &err) == RD_OK);
	rd_scene_builder_release(&b);
	if (!s)
		return;
	CHECK(s->ntriangles == 3 && s->nvertices == 7);
	CHECK(s->normals && s->uvs && !s->tangents);
	CHECK(s->tri_flags[0] == 0);
	CHECK(s->tri_flags[1] == (RD_TRI_NORMALS | RD_TRI_UVS));
	CHECK(s->indices[3 * 2 + 2] == 3 + 3);
	CHECK(s->normals[0] == 0 && s->normals[3 * 3 + 2] == 1);
	CHECK(s->uvs[2 * 5 + 0] == 1 && s->uvs[2 * 5 + 1] == 1);
	CHECK(s->ntextures == 1 && s->textures[0].rgba8 != NULL);
	rd_scene_destroy(s);
}

static void many_meshes_grow(void)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_material m;
	struct rd_scene *s = NULL;
	uint32_t mat;
	const float pos[] = {0, 0, 0, 1, 0, 0, 1, 1, 0};
	const float uv[] = {0, 0, 1, 0, 1, 1};
	const uint32_t idx[] = {0, 1, 2};
	CHECK(rd_scene_builder_init(&b, &err) == RD_OK);
	rd_material_init(&m, "m", RD_MAT_LAMBERT);
	CHECK(rd_scene_builder_add_material(&b, &m, &mat, &err) == RD_OK);
	for (int k = 0; k < 5000; k++) {
		if (k % 2)
			CHECK(rd_scene_builder_add_mesh(&b, pos, NULL, uv, NULL, 3, idx, 1, mat, &err) == RD_OK);
		else
			CHECK(rd_scene_builder_add_triangle(&b, rd_v3(0, 0, (float)k), rd_v3(1, 0, 0),
							    rd_v3(0, 1, 0), mat, &err) == RD_OK);
	}
	CHECK(rd_scene_builder_finish(&b, &s, &err) == RD_OK);
	rd_scene_builder_release(&b);
	if (!s)
		return;
	CHECK(s->ntriangles == 5000 && s->nvertices == 15000);
	int ok = 1;
	for (size_t t = 0; t < 5000; t++)
		ok &= s->uvs[2 * s->indices[3 * t + 1]] == (t % 2 ? 1.0f : 0.0f);
	CHECK(ok);
	CHECK(s->positions[3 * s->indices[3 * 4998] + 2] == 4998.0f);
	rd_scene_destroy(s);
}

/* A small rectangle far from the origin is still one rectangle light (the
 * test allows for corner rounding that grows with the distance); a skewed
 * quad is two triangle lights. */
static void small_far_rectangle_light(void)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_material m;
	struct rd_scene *s = NULL;
	uint32_t mat;
	CHECK(rd_scene_builder_init(&b, &err) == RD_OK);
	rd_material_init(&m, "e", RD_MAT_EMITTER);
	m.radiance = rd_v3(1, 1, 1);
	CHECK(rd_scene_builder_add_material(&b, &m, &mat, &err) == RD_OK);
	rd_vec3 q[4] = {rd_v3(5.1f, 5.3f, 4.7f), rd_v3(5.11f, 5.3f, 4.7f), rd_v3(5.11f, 5.3f, 4.71f),
			rd_v3(5.1f, 5.3f, 4.71f)};
	CHECK(rd_scene_builder_add_quad(&b, q, mat, &err) == RD_OK);
	rd_vec3 k[4] = {rd_v3(0, 0, 0), rd_v3(1, 0, 0), rd_v3(1.1f, 0, 1), rd_v3(0.1f, 0, 1)};
	CHECK(rd_scene_builder_add_quad(&b, k, mat, &err) == RD_OK);
	CHECK(rd_scene_builder_finish(&b, &s, &err) == RD_OK);
	rd_scene_builder_release(&b);
	if (!s)
		return;
	CHECK(s->nlights == 3);
	CHECK(s->lights[0].kind == RD_LIGHT_RECT);
	CHECK(s->lights[1].kind == RD_LIGHT_TRIANGLE && s->lights[2].kind == RD_LIGHT_TRIANGLE);
	rd_scene_destroy(s);
}

int main(void)
{
	RUN(mesh_attributes_and_plain_triangles);
	RUN(many_meshes_grow);
	RUN(small_far_rectangle_light);
	TEST_MAIN_END();
}
