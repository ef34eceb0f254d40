/* First-hit AOVs: albedo, world normal and distance along the camera ray,
 * on a scene whose answers are known; and the EXR channels rayd render
 * --aovs writes. */
#include "../unit/test.h"
#include <cjson/cJSON.h>

#include "encode/encode.h"
#include "scene/exr_read.h"
#include "lib_render.h"

/* The camera at the origin looks down -z (vfov 20 deg, 32x32) at a plane
 * z = -2 (albedo 0.2 0.4 0.6, facing the camera) whose top edge is at
 * y = -0.1; above it the view sees nothing. A nearer quad at z = -1
 * (plastic, base 0.9 0.1 0.1) covers the lower left quarter. */
static const char *scene_json =
	"{\"camera\":{\"origin\":[0,0,0],\"target\":[0,0,-1],\"up\":[0,1,0],\"vfov_deg\":20},"
	"\"materials\":{\"p\":{\"type\":\"lambert\",\"albedo\":[0.2,0.4,0.6]},"
	"\"c\":{\"type\":\"plastic\",\"albedo\":[0.9,0.1,0.1],\"roughness\":0.3}},"
	"\"shapes\":[{\"material\":\"p\",\"quads\":[[[-5,-5,-2],[5,-5,-2],[5,-0.1,-2],[-5,-0.1,-2]]]},"
	"{\"material\":\"c\",\"quads\":[[[-5,-5,-1],[0,-5,-1],[0,0,-1],[-5,0,-1]]]}],"
	"\"lights\":[{\"type\":\"point\",\"position\":[0,3,0],\"intensity_cd\":10}]}";

static void known_first_hits(void)
{
	struct rd_scene *s = NULL;
	struct rd_error err;
	struct rd_render_settings set;
	struct rt_image img;

	CHECK(rd_scene_parse_json(scene_json, strlen(scene_json), "aov.json", &s, &err) == RD_OK);
	if (!s) {
		printf("  %s\n", err.msg);
		return;
	}
	rd_render_settings_default(&set);
	set.width = set.height = 32;
	set.aovs = 1;
	CHECK(rt_render_scene(s, &set, 2, 16, &img) == 0);
	if (!img.depth) {
		rd_scene_destroy(s);
		return;
	}
	/* pixel (row 24, column 24): the far plane; (24, 6): the near quad;
	 * (4, 16): nothing */
	size_t far = 24 * 32 + 24, near = 24 * 32 + 6, sky = 4 * 32 + 16;
	/* the distance along the ray of film point (sx, sy) to the plane z = -d
	 * is d sqrt(1 + sx^2 + sy^2); over pixel (24, 24) sx and -sy run over
	 * [0.5, 0.5625] tan 10 deg, over (24, 6) -sx over [0.5625, 0.625] */
	double t = tan(10 * 3.14159265358979 / 180);
	double r2lo = 2 * (0.5 * t) * (0.5 * t), r2hi = 2 * (0.5625 * t) * (0.5625 * t);
	CHECK(img.depth[far] >= 2 * sqrt(1 + r2lo) - 1e-5 && img.depth[far] <= 2 * sqrt(1 + r2hi) + 1e-5);
	r2lo = (0.5625 * t) * (0.5625 * t) + (0.5 * t) * (0.5 * t);
	r2hi = (0.625 * t) * (0.625 * t) + (0.5625 * t) * (0.5625 * t);
	CHECK(img.depth[near] >= sqrt(1 + r2lo) - 1e-5 && img.depth[near] <= sqrt(1 + r2hi) + 1e-5);
	CHECK(isinf(img.depth[sky]));
	CHECK_NEAR(img.albedo[3 * far + 0], 0.2, 1e-6);
	CHECK_NEAR(img.albedo[3 * far + 1], 0.4, 1e-6);
	CHECK_NEAR(img.albedo[3 * far + 2], 0.6, 1e-6);
	CHECK_NEAR(img.albedo[3 * near + 0], 0.9, 1e-6); /* the general kernel's albedo */
	CHECK(img.albedo[3 * sky] == 0 && img.normal[3 * sky + 2] == 0);
	CHECK_NEAR(img.normal[3 * far + 2], 1.0, 1e-6);
	CHECK_NEAR(img.normal[3 * near + 2], 1.0, 1e-6);
	/* an edge pixel mixes: the plane's top edge (film sy = -0.05) crosses
	 * row 20 at 54 % of its height, so 46 % of the pixel sees the plane:
	 * albedo.R 0.093 (16 stratified samples: within 0.03) */
	size_t edge = 20 * 32 + 24;
	CHECK_NEAR(img.albedo[3 * edge + 0], 0.2 * (1 - 0.5364), 0.03);
	rt_image_release(&img);
	rd_scene_destroy(s);
}

/* rayd render --aovs writes the AOVs as EXR channels next to spp and the
 * variances; the floor of the Cornell box faces up. */
static void exr_channels_from_the_cli(void)
{
	const char *out = "build/test_aovs_cli.exr";
	struct rd_exr_image img;
	struct rd_error err;
	remove(out);
	char cmd[768];
	snprintf(cmd, sizeof(cmd), "%s render builtin:cornell --width 32 --height 32 --spp 4 --aovs "
		 "--quiet --out %s", rd_test_rayd(), out);
	CHECK(system(cmd) == 0);
	if (rd_exr_read(out, &img, &err) != RD_OK) {
		printf("  %s\n", err.msg);
		CHECK(0);
		return;
	}
	static const char *want[] = {"R", "G", "B", "spp", "variance.R", "variance.G",
				     "variance.B", "albedo.R", "albedo.G", "albedo.B", "normal.X",
				     "normal.Y", "normal.Z", "depth.Z"};
	for (size_t k = 0; k < sizeof(want) / sizeof(want[0]); k++)
		if (!rd_exr_image_plane(&img, want[k])) {
			printf("  no channel %s\n", want[k]);
			CHECK(0);
		}
	const float *ny = rd_exr_image_plane(&img, "normal.Y"), *d = rd_exr_image_plane(&img, "depth.Z");
	if (ny && d) {
		size_t i = 30 * 32 + 16; /* the floor near the camera */
		CHECK(ny[i] > 0.99f);
		CHECK(d[i] > 0.5f && d[i] < 1.5f && isfinite(d[i]));
	}
	/* the receipt: spp, seed, the scene's hash, settings, the error */
	const char *receipt = NULL;
	for (int k = 0; k < img.nattrs; k++)
		if (!strcmp(img.attrs[k].name, "rayd.receipt"))
			receipt = img.attrs[k].value;
	CHECK(receipt != NULL);
	cJSON *j = receipt ? cJSON_Parse(receipt) : NULL;
	CHECK(j != NULL);
	if (j) {
		struct rd_scene *sc = NULL;
		char hash[32];
		CHECK(rd_scene_load("builtin:cornell", &sc, &err) == RD_OK);
		snprintf(hash, sizeof(hash), "%016llx", sc ? (unsigned long long)rd_scene_hash(sc) : 0ull);
		const cJSON *spp = cJSON_GetObjectItem(j, "spp"), *set = cJSON_GetObjectItem(j, "settings");
		CHECK(cJSON_GetObjectItem(spp, "min")->valueint == 4);
		CHECK(cJSON_GetObjectItem(j, "seed")->valueint == 1);
		CHECK(!strcmp(cJSON_GetObjectItem(j, "scene_hash")->valuestring, hash));
		CHECK(cJSON_GetObjectItem(set, "width")->valueint == 32);
		CHECK(cJSON_GetObjectItem(j, "relmse_estimate")->valuedouble > 0);
		cJSON_Delete(j);
		rd_scene_destroy(sc);
	}
	rd_exr_image_release(&img);
	remove(out);
}

int main(void)
{
	RUN(known_first_hits);
	RUN(exr_channels_from_the_cli);
	TEST_MAIN_END();
}
