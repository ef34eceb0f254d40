/* The features record names exactly the effects each scene has. */
#include "../test.h"

#include "scene/features.h"

static struct rd_scene *load(const char *spec)
{
	struct rd_error err;
	struct rd_scene *s = NULL;
	if (rd_scene_load(spec, &s, &err))
		printf("  %s\n", err.msg);
	return s;
}

static void cornell_is_diffuse_area_flat(void)
{
	struct rd_scene *s = load("builtin:cornell");
	struct rd_scene_features f;
	char json[2048];
	if (!s)
		{ CHECK(0); return; }
	rd_scene_features(s, &f);
	CHECK(f.lobes == RD_FEAT_DIFFUSE);
	CHECK(f.lights == RD_FEAT_AREA);
	CHECK(!f.textures && !f.alpha && !f.vertex_normals && f.emission);
	CHECK(f.flat_lambert && f.lambert_only);
	CHECK(f.materials_used == 4);
	/* Y of Rec.709 from its primaries (IEC 61966-2-1's 0.2126/0.7152/0.0722
	 * rounded): 0.2126390059, 0.7151686788, 0.0721923154 */
	CHECK_NEAR(f.max_radiance, 0.2126390059 * 17 + 0.7151686788 * 12 + 0.0721923154 * 4, 2e-5);
	size_t n = rd_scene_features_json(&f, json, sizeof(json));
	CHECK(n < sizeof(json));
	CHECK(strstr(json, "\"lobes\": [\"diffuse\"]") != NULL);
	CHECK(strstr(json, "\"kernel\": \"flat_lambert\"") != NULL);
	/* truncation is safe and reports the full length */
	char small[16];
	CHECK(rd_scene_features_json(&f, small, sizeof(small)) == n);
	CHECK(strlen(small) == 15);
	rd_scene_destroy(s);
}

static void water_bottle_is_textured_pbr(void)
{
	struct rd_scene *s = load("../shared/scenes/gltf-water-bottle/WaterBottle.gltf");
	struct rd_scene_features f;
	if (!s)
		{ CHECK(0); return; }
	rd_scene_features(s, &f);
	CHECK(f.textures && f.normal_maps && f.vertex_normals);
	CHECK(f.lobes & RD_FEAT_GLOSSY);
	CHECK(f.lobes & RD_FEAT_DIFFUSE);
	CHECK(!(f.lobes & RD_FEAT_TRANSMISSION));
	CHECK(!f.flat_lambert && !f.lambert_only);
	/* the default rig: a key light and a constant background */
	CHECK(f.lights & RD_FEAT_AREA);
	CHECK(f.lights & RD_FEAT_BACKGROUND);
	rd_scene_destroy(s);
}

/* Lambert with vertex normals: not the flat kernel, but every hit takes a
 * Lambert one (the smooth kernel), and the listing says so */
static void bunny_is_smooth_lambert(void)
{
	struct rd_scene *s = load("../shared/scenes/stanford-bunny/bun_zipper.ply");
	struct rd_scene_features f;
	char json[2048];
	if (!s)
		{ CHECK(0); return; }
	rd_scene_features(s, &f);
	CHECK(f.vertex_normals && !f.textures && !f.alpha);
	CHECK(!f.flat_lambert && f.lambert_only);
	CHECK(rd_scene_features_json(&f, json, sizeof(json)) < sizeof(json));
	CHECK(strstr(json, "\"kernel\": \"lambert\"") != NULL);
	rd_scene_destroy(s);
}

static void analytic_lights_are_named(void)
{
	const char *json = "{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":20},"
			   "\"materials\":{\"w\":{\"type\":\"lambert\"}},"
			   "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1,0,0],[0,0,1]]]}],"
			   "\"lights\":[{\"type\":\"sun\",\"direction\":[0,1,0],\"illuminance_lux\":1000},"
			   "{\"type\":\"spot\",\"position\":[0,1,0],\"direction\":[0,-1,0],\"intensity_cd\":77}]}";
	struct rd_error err;
	struct rd_scene *s = NULL;
	struct rd_scene_features f;
	CHECK(rd_scene_parse_json(json, strlen(json), "l.json", &s, &err) == RD_OK);
	if (!s)
		return;
	rd_scene_features(s, &f);
	CHECK(f.lights == (RD_FEAT_SUN | RD_FEAT_SPOT));
	CHECK(!f.emission);
	CHECK_NEAR(f.max_intensity, 77, 1e-3);
	rd_scene_destroy(s);
}

int main(void)
{
	RUN(cornell_is_diffuse_area_flat);
	RUN(water_bottle_is_textured_pbr);
	RUN(bunny_is_smooth_lambert);
	RUN(analytic_lights_are_named);
	TEST_MAIN_END();
}
