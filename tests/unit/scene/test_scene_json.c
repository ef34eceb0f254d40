/* The JSON scene loader: the built-in Cornell box is the shared
 * description; bad input gets an error naming the file and field. */
#include "../test.h"

#include "core/mem.h"
#include "scene/scene.h"

static struct rd_scene *parse(const char *json, struct rd_error *err)
{
	struct rd_scene *s = NULL;
	rd_error_clear(err);
	rd_scene_parse_json(json, strlen(json), "t.json", &s, err);
	return s;
}

static void builtin_cornell_is_the_shared_scene(void)
{
	struct rd_error err;
	struct rd_scene *s = NULL;
	CHECK(rd_scene_load("builtin:cornell", &s, &err) == RD_OK);
	if (!s)
		return;
	/* 15 quads of walls and blocks plus the light quad, as triangle pairs */
	CHECK(s->ntriangles == 32);
	CHECK(s->nlights == 1);
	CHECK(s->lights[0].kind == RD_LIGHT_RECT);
	CHECK_NEAR(s->lights[0].area, 0.13 * 0.105, 1e-7);
	CHECK_NEAR(s->lights[0].radiance.x, 17, 0);
	CHECK_NEAR(s->lights[0].radiance.y, 12, 0);
	CHECK_NEAR(s->lights[0].radiance.z, 4, 0);
	CHECK_NEAR(s->lights[0].n.y, -1, 1e-6); /* emits downwards */
	CHECK(!s->lights[0].two_sided);
	CHECK(s->max_bounces == 8);
	CHECK(s->width == 512 && s->height == 512);
	CHECK_NEAR(s->camera.vfov_deg, 39.307648, 1e-5);
	CHECK_NEAR(s->camera.origin.z, -0.8, 1e-7);
	/* both triangles of the light quad point at the one light */
	int light_tris = 0;
	for (size_t t = 0; t < s->ntriangles; t++)
		light_tris += s->tri_light[t] == 0;
	CHECK(light_tris == 2);

	/* the shared file itself loads to the same triangles */
	struct rd_scene *f = NULL;
	if (rd_scene_load("../shared/scenes/cornell-pcg/scene.json", &f, &err) == RD_OK) {
		CHECK(f->ntriangles == s->ntriangles);
		CHECK(memcmp(f->positions, s->positions, 9 * s->ntriangles * sizeof(float)) == 0);
		rd_scene_destroy(f);
	} else {
		printf("  shared scene not loaded: %s\n", err.msg);
		CHECK(0);
	}
	rd_scene_destroy(s);
}

static void builtin_furnace_is_closed(void)
{
	struct rd_error err;
	struct rd_scene *s = NULL;
	CHECK(rd_scene_load("builtin:furnace", &s, &err) == RD_OK);
	if (!s)
		return;
	CHECK(s->ntriangles == 1280);
	CHECK(s->nlights == 1280);
	CHECK(s->max_bounces == -1);
	/* every normal points inwards (towards the camera at the centre) */
	int inward = 1;
	for (size_t t = 0; t < s->ntriangles; t++) {
		const float *p = s->positions + 9 * t;
		inward &= rd_v3_dot(s->tri_normal[t], rd_v3(p[0], p[1], p[2])) < 0;
	}
	CHECK(inward);
	/* light selection probabilities sum to 1 */
	double sum = 0;
	for (size_t i = 0; i < s->nlights; i++)
		sum += rd_scene_light_pick_pdf(s, i);
	CHECK_NEAR(sum, 1.0, 1e-5);
	rd_scene_destroy(s);
}

#define MINI_HEAD                                                              \
	"{\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}},"    \
	"\"camera\":{\"origin\":[0,0,-1],\"target\":[0,0,0],\"up\":[0,1,0],\"vfov_deg\":40},"

static void expect_error(const char *json, const char *needle)
{
	struct rd_error err;
	struct rd_scene *s = parse(json, &err);
	CHECK(s == NULL);
	CHECK(err.code == RD_ERR_INPUT);
	if (!strstr(err.msg, needle)) {
		printf("  message \"%s\" lacks \"%s\"\n", err.msg, needle);
		CHECK(0);
	}
	if (strncmp(err.msg, "t.json: ", 8) != 0) {
		printf("  message \"%s\" does not name the file\n", err.msg);
		CHECK(0);
	}
	rd_scene_destroy(s);
}

static void malformed_json_names_line(void)
{
	expect_error("{\n\"camera\": {\n  \"origin\": [0, 0,, 1]\n}\n}", "line 3");
	expect_error("", "malformed JSON");
	expect_error("[1, 2]", "not a JSON object");
}

static void unknown_material(void)
{
	expect_error(MINI_HEAD "\"shapes\":[{\"material\":\"nope\",\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}]}",
		     "shapes[0].material: unknown material \"nope\"");
	expect_error("{\"materials\":{\"m\":{\"type\":\"velvet\"}}}", "materials.m.type");
}

static void non_finite_vertex(void)
{
	expect_error(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1e999,0,0],[0,1,0]]]}]}",
		     "shapes[0].triangles[0][1][0]: not a finite number");
	expect_error(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[\"NaN\",0,0],[0,1,0]]]}]}",
		     "shapes[0].triangles[0][1][0]: not a number");
}

static void zero_area_light(void)
{
	expect_error(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}],"
			       "\"lights\":[{\"type\":\"quad\",\"radiance\":[1,1,1],\"quad\":[[0,0,0],[1,0,0],[2,0,0],[3,0,0]]}]}",
		     "lights[0].quad: zero-area light");
}

static void wrong_types_and_ranges(void)
{
	expect_error(MINI_HEAD "\"shapes\":{}}", "shapes: not an array");
	expect_error(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"quads\":[[[0,0,0],[1,0,0]]]}]}",
		     "shapes[0].quads[0]: not an array of 4 points");
	expect_error(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"positions\":[0,0,0,1,0,0,0,1,0],\"indices\":[0,1,3]}]}",
		     "shapes[0].indices[2]: 3 is outside [0, 2]");
	expect_error("{\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[-0.5,0,0]}}}",
		     "materials.w.albedo: a channel is negative");
	expect_error(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}],"
			       "\"render\":{\"width\":100000}}",
		     "render.width: 100000 is outside [1, 16384]");
	expect_error("{\"materials\":{\"w\":{\"type\":\"lambert\"}},\"shapes\":[{\"material\":\"w\","
		     "\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}]}",
		     "camera: missing");
	expect_error("{\"camera\":{\"origin\":[0,0,0],\"target\":[0,0,0],\"vfov_deg\":40},"
		     "\"materials\":{\"w\":{\"type\":\"lambert\"}},\"shapes\":[{\"material\":\"w\","
		     "\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}]}",
		     "camera.target: equals camera.origin");
}

static void minimal_scene_parses(void)
{
	struct rd_error err;
	struct rd_scene *s = parse(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"positions\":[0,0,0,1,0,0,0,1,0,1,1,0],"
					     "\"indices\":[0,1,2,1,3,2]}],"
					     "\"lights\":[{\"type\":\"triangle\",\"radiance\":[2,2,2],\"two_sided\":true,"
					     "\"triangle\":[[0,0,1],[1,0,1],[0,1,1]]}]}",
				   &err);
	CHECK(s != NULL);
	if (!s) {
		printf("  %s\n", err.msg);
		return;
	}
	CHECK(s->ntriangles == 3);
	CHECK(s->nlights == 1);
	CHECK(s->lights[0].kind == RD_LIGHT_TRIANGLE);
	CHECK(s->lights[0].two_sided);
	CHECK_NEAR(s->lights[0].area, 0.5, 1e-6);
	rd_scene_destroy(s);
}

static void material_types(void)
{
	struct rd_error err;
	struct rd_scene *s = parse(
		"{\"camera\":{\"origin\":[0,0,-1],\"target\":[0,0,0],\"up\":[0,1,0],\"vfov_deg\":40},"
		"\"materials\":{\"w\":{\"type\":\"lambert\"},"
		"\"gold\":{\"type\":\"conductor\",\"roughness\":0.2,\"eta\":[0.18,0.42,1.37],\"k\":[3.42,2.35,1.77]},"
		"\"glass\":{\"type\":\"dielectric\",\"ior\":1.45},"
		"\"coat\":{\"type\":\"plastic\",\"albedo\":[0.2,0.3,0.4],\"roughness\":0.1,\"ior\":1.6},"
		"\"gltf\":{\"type\":\"pbr\",\"metallic\":0.5,\"transmission\":0.25}},"
		"\"shapes\":[{\"material\":\"gold\",\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}]}",
		&err);
	CHECK(s != NULL);
	if (!s) {
		printf("  %s\n", err.msg);
		return;
	}
	CHECK(s->nmaterials == 5);
	for (size_t i = 0; i < s->nmaterials; i++) {
		const struct rd_material *m = &s->materials[i];
		if (!strcmp(m->name, "gold")) {
			CHECK(m->type == RD_MAT_CONDUCTOR);
			CHECK_NEAR(m->roughness, 0.2, 1e-7);
			CHECK_NEAR(m->eta.z, 1.37, 1e-6);
			CHECK_NEAR(m->k.x, 3.42, 1e-6);
		} else if (!strcmp(m->name, "glass")) {
			CHECK(m->type == RD_MAT_DIELECTRIC);
			CHECK_NEAR(m->ior, 1.45, 1e-6);
			CHECK(m->roughness == 0); /* glass is smooth unless told */
		} else if (!strcmp(m->name, "coat")) {
			CHECK(m->type == RD_MAT_PLASTIC);
			CHECK_NEAR(m->ior, 1.6, 1e-6);
		} else if (!strcmp(m->name, "gltf")) {
			CHECK(m->type == RD_MAT_PBR);
			CHECK_NEAR(m->metallic, 0.5, 1e-7);
			CHECK_NEAR(m->transmission, 0.25, 1e-7);
		}
	}
	rd_scene_destroy(s);
	expect_error("{\"materials\":{\"m\":{\"type\":\"lambert\",\"roughness\":0.5}}}",
		     "materials.m.roughness: not used by a lambert material");
	expect_error("{\"materials\":{\"m\":{\"type\":\"plastic\",\"roughness\":1.5}}}",
		     "materials.m.roughness: must be in [0, 1]");
	expect_error("{\"materials\":{\"m\":{\"type\":\"conductor\",\"eta\":[1,1,1]}}}",
		     "materials.m.k: eta and k go together");
	expect_error("{\"materials\":{\"m\":{\"type\":\"dielectric\",\"ior\":0.5}}}",
		     "materials.m.ior: must be in [1, 4]");
}

static void missing_file_is_io_error(void)
{
	struct rd_error err;
	struct rd_scene *s = NULL;
	CHECK(rd_scene_load("/nonexistent/dir/scene.json", &s, &err) == RD_ERR_IO);
	CHECK(strstr(err.msg, "/nonexistent/dir/scene.json") != NULL);
	CHECK(rd_scene_load("builtin:nope", &s, &err) == RD_ERR_INPUT);
	CHECK(s == NULL);
}

/* Every allocation failure during a load is an error, never a crash (and,
 * under ASan, never a leak). */
static void allocation_failures_are_errors(void)
{
	int failures = 0, successes = 0;
	for (long n = 0; n < 400; n++) {
		struct rd_error err;
		struct rd_scene *s = NULL;
		rd_mem_fail_after(n);
		enum rd_status st = rd_scene_load("builtin:cornell", &s, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK) {
			successes++;
			rd_scene_destroy(s);
			break;
		}
		CHECK(st == RD_ERR_NOMEM);
		CHECK(s == NULL);
		failures++;
	}
	CHECK(failures > 5);
	CHECK(successes == 1);
}

/* Rendering spaces: colours are taken from their picker space into the
 * rendering space with the Bradford-adapted matrices of core/colorspace. */
static void rendering_space_conversions(void)
{
	struct rd_error err;
#define TMPL "{\"rendering_space\":\"%s\"," \
		"\"camera\":{\"origin\":[0,0,-1],\"target\":[0,0,0],\"vfov_deg\":40}," \
		"\"materials\":{\"g\":{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}," \
		"\"r\":{\"type\":\"lambert\",\"albedo\":[0.8,0.1,0.1]}}," \
		"\"shapes\":[{\"material\":\"g\",\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}," \
		"{\"material\":\"r\",\"triangles\":[[[0,0,1],[1,0,1],[0,1,1]]]}]," \
		"\"lights\":[{\"type\":\"point\",\"position\":[0,0,-1],\"intensity_cd\":1," \
		"\"color\":[0,0,1],\"color_space\":\"acescg\"}," \
		"{\"type\":\"point\",\"position\":[0,0,-1],\"intensity_cd\":1,\"color\":[0,0,1]}]}"
	const char *spaces[3] = {"rec709", "acescg", "rec2020"};
	for (int k = 0; k < 3; k++) {
		char json[2048];
		struct rd_scene *s = NULL;
		snprintf(json, sizeof(json), TMPL, spaces[k]);
		CHECK(rd_scene_parse_json(json, strlen(json), "cs.json", &s, &err) == RD_OK);
		if (!s) {
			printf("  %s\n", err.msg);
			continue;
		}
		/* a grey stays grey */
		rd_vec3 g = s->materials[0].albedo;
		CHECK_NEAR(g.x, 0.5, 1e-5);
		CHECK_NEAR(g.y, 0.5, 1e-5);
		CHECK_NEAR(g.z, 0.5, 1e-5);
		/* a rec709 red matches the published sRGB -> AP1 matrix
		 * (0.6131 0.3395 0.0474 / 0.0702 0.9164 0.0134 / 0.0206 0.1096 0.8698) */
		if (k == 1) {
			rd_vec3 r = s->materials[1].albedo;
			CHECK_NEAR(r.x, 0.6131 * 0.8 + 0.3395 * 0.1 + 0.0474 * 0.1, 2e-4);
			CHECK_NEAR(r.y, 0.0702 * 0.8 + 0.9164 * 0.1 + 0.0134 * 0.1, 2e-4);
			CHECK_NEAR(r.z, 0.0206 * 0.8 + 0.1096 * 0.1 + 0.8698 * 0.1, 2e-4);
		}
		/* both lights have 1 cd of luminance in the rendering space */
		for (int l = 0; l < 2; l++)
			CHECK_NEAR(rd_color_luminance(s->space, s->lights[l].radiance), 1.0, 1e-4);
		/* in rec2020 the acescg-picked blue is the more saturated one:
		 * less red and green for the same luminance */
		if (k == 2) {
			rd_vec3 a = s->lights[0].radiance, b = s->lights[1].radiance;
			CHECK(a.x < b.x && a.y < b.y && a.z > b.z);
		}
		CHECK(s->space == (k == 0 ? RD_SPACE_REC709 : k == 1 ? RD_SPACE_ACESCG : RD_SPACE_REC2020));
		rd_scene_destroy(s);
	}
#undef TMPL
	struct rd_scene *s = NULL;
	const char *bad = "{\"rendering_space\":\"cmyk\",\"camera\":{\"origin\":[0,0,-1],\"target\":[0,0,0],\"vfov_deg\":40}}";
	CHECK(rd_scene_parse_json(bad, strlen(bad), "cs.json", &s, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "rendering_space") != NULL);
}

/* Fields the format does not know are named in one warning (a typo like
 * "albdo" or another renderer's "base_color" would otherwise change the
 * image unseen); the scene still loads, and a scene of known fields alone
 * has no such warning. The shared cornell-pcg's 26 notes: one line, its
 * first paths and "...". */
static int has_warning(const struct rd_scene *s, const char *text)
{
	for (size_t i = 0; i < s->nwarnings && i < RD_SCENE_MAX_WARNINGS; i++)
		if (strstr(s->warnings[i], text))
			return 1;
	return 0;
}

static void unknown_fields_are_warned(void)
{
	struct rd_error err;
	struct rd_scene *s = parse(
		"{\"bogus\":1,\"camera\":{\"origin\":[0,0,3],\"target\":[0,0,0],\"vfov_deg\":30,"
		"\"fov\":20,\"exposure\":{\"ev100\":3,\"evv\":1}},"
		"\"materials\":{\"w\":{\"type\":\"lambert\",\"albdo\":[1,1,1],\"base_color\":[1,0,0]}},"
		"\"shapes\":[{\"material\":\"w\",\"quads\":[[[-1,-1,0],[1,-1,0],[1,1,0],[-1,1,0]]],"
		"\"colour\":1}],"
		"\"lights\":[{\"type\":\"point\",\"position\":[0,0,2],\"intensity_cd\":1,\"power\":3}],"
		"\"background\":{\"radiance\":[0,0,0],\"tint\":1},\"render\":{\"spp\":4,\"sample\":1}}",
		&err);
	CHECK(s != NULL);
	if (!s) {
		printf("  %s\n", err.msg);
		return;
	}
	/* one warning, every path in it */
	static const char *const want[] = {
		"t.json: 9 unknown fields ignored: bogus", "camera.fov", "camera.exposure.evv",
		"materials.w.albdo", "materials.w.base_color", "shapes[0].colour", "lights[0].power",
		"background.tint", "render.sample"};
	for (size_t i = 0; i < sizeof(want) / sizeof(want[0]); i++) {
		if (!has_warning(s, want[i]))
			printf("  missing from the warning: %s\n", want[i]);
		CHECK(has_warning(s, want[i]));
	}
	CHECK(s->nwarnings == 1);
	if (s->nwarnings)
		printf("  %s\n", s->warnings[0]);
	rd_scene_destroy(s);
	/* the built-in Cornell box and every light and material field in use */
	s = parse(MINI_HEAD "\"shapes\":[{\"material\":\"w\",\"positions\":[0,0,0,1,0,0,0,1,0],"
			    "\"indices\":[0,1,2]}],"
			    "\"lights\":[{\"type\":\"spot\",\"position\":[0,0,2],\"direction\":[0,0,-1],"
			    "\"cone_angle_deg\":30,\"blend\":0.1,\"lumens\":10,\"color\":[1,1,1],"
			    "\"color_space\":\"acescg\"},{\"type\":\"disk\",\"position\":[0,0,3],"
			    "\"normal\":[0,0,-1],\"radius\":0.5,\"radiance_nits\":2,\"two_sided\":true}]}",
		  &err);
	CHECK(s != NULL);
	if (s) {
		CHECK(!has_warning(s, "unknown field"));
		CHECK(s->nwarnings == 0);
		rd_scene_destroy(s);
	}
	s = NULL;
	if (rd_scene_load("../shared/scenes/cornell-pcg/scene.json", &s, &err) == RD_OK) {
		CHECK(has_warning(s, "26 unknown fields ignored: format_version, units,"));
		CHECK(has_warning(s, ", ..."));
		CHECK(s->nwarnings == 1);
		rd_scene_destroy(s);
	} else {
		CHECK(0);
	}
}

int main(void)
{
	RUN(builtin_cornell_is_the_shared_scene);
	RUN(builtin_furnace_is_closed);
	RUN(malformed_json_names_line);
	RUN(unknown_material);
	RUN(non_finite_vertex);
	RUN(zero_area_light);
	RUN(wrong_types_and_ranges);
	RUN(minimal_scene_parses);
	RUN(unknown_fields_are_warned);
	RUN(material_types);
	RUN(missing_file_is_io_error);
	RUN(allocation_failures_are_errors);
	RUN(rendering_space_conversions);
	TEST_MAIN_END();
}
