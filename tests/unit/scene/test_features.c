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
	/* what is left out: every lobe but diffuse, the environment, alpha,
	 * textures; not next-event estimation (it has a light) */
	CHECK(strstr(json, "{\"what\": \"microfacet and delta lobes\", \"why\": \"every material is diffuse\"}"));
	CHECK(strstr(json, "\"what\": \"environment lookups and sampling\""));
	CHECK(strstr(json, "\"what\": \"alpha tests and the shadow-ray filter\""));
	CHECK(strstr(json, "\"what\": \"texture lookups and ray cones\""));
	CHECK(!strstr(json, "\"what\": \"next-event estimation\""));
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
	char json[2048];
	CHECK(rd_scene_features_json(&f, json, sizeof(json)) < sizeof(json));
	CHECK(strstr(json, "\"what\": \"refraction\""));
	CHECK(!strstr(json, "\"what\": \"texture lookups and ray cones\""));
	CHECK(!strstr(json, "\"what\": \"microfacet and delta lobes\""));
	CHECK(!strstr(json, "\"what\": \"normal mapping\""));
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

/* The largest radiance a path can meet counts what the sky gives: the
 * background, or the environment's brightest texel; without a light
 * next-event estimation is listed as skipped */
static void sky_counts_in_the_largest_radiance(void)
{
	const char *head = "{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":20},"
			   "\"materials\":{\"w\":{\"type\":\"lambert\"}},"
			   "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1,0,0],[0,0,1]]]}]";
	const char *tails[] = {",\"background\":[1,2,3]}", ",\"environment\":{\"radiance\":[40,50,60]}}"};
	const double want[] = {0.2126390059 * 1 + 0.7151686788 * 2 + 0.0721923154 * 3,
			       0.2126390059 * 40 + 0.7151686788 * 50 + 0.0721923154 * 60};
	for (int k = 0; k < 2; k++) {
		char json[1024], out[2048];
		struct rd_error err;
		struct rd_scene *s = NULL;
		struct rd_scene_features f;
		snprintf(json, sizeof(json), "%s%s", head, tails[k]);
		CHECK(rd_scene_parse_json(json, strlen(json), "sky.json", &s, &err) == RD_OK);
		if (!s) {
			printf("  %s\n", err.msg);
			continue;
		}
		rd_scene_features(s, &f);
		CHECK_NEAR(f.max_radiance, want[k], 1e-4 * want[k]);
		CHECK(rd_scene_features_json(&f, out, sizeof(out)) < sizeof(out));
		/* a constant environment is still looked up and sampled */
		CHECK(!strstr(out, "\"what\": \"environment lookups and sampling\"") == (k == 1));
		if (k == 0)
			CHECK(strstr(out, "{\"what\": \"next-event estimation\", \"why\": \"no light can be sampled\"}"));
		rd_scene_destroy(s);
	}
}

int main(void)
{
	RUN(cornell_is_diffuse_area_flat);
	RUN(water_bottle_is_textured_pbr);
	RUN(bunny_is_smooth_lambert);
	RUN(analytic_lights_are_named);
	RUN(sky_counts_in_the_largest_radiance);
	TEST_MAIN_END();
}
