/* Camera: thin lens focus and defocus, and physical exposure (EV100 from
 * aperture, shutter and ISO; a grey card lands on the same display value
 * under a 100000-lux sun and a 0.1-lux night when each is metered). */
#include "../unit/test.h"
#include "lib_render.h"

/* A 1 m square emitter of radiance 1 at z = 2 seen against black; the
 * camera at the origin with a 40 degree field; the square fills the middle
 * of the image with a sharp edge at a known column. */
static struct rd_scene *square(const char *camera_extra)
{
	char json[1024];
	struct rd_error err;
	struct rd_scene *s = NULL;
	snprintf(json, sizeof(json),
		 "{\"camera\":{\"origin\":[0,0,0],\"target\":[0,0,2],\"up\":[0,1,0],\"vfov_deg\":40%s},"
		 "\"materials\":{\"e\":{\"type\":\"emitter\",\"radiance\":[1,1,1],\"two_sided\":true}},"
		 "\"shapes\":[{\"material\":\"e\",\"quads\":[[[-0.5,-0.5,2],[0.5,-0.5,2],[0.5,0.5,2],[-0.5,0.5,2]]]}]}",
		 camera_extra);
	if (rd_scene_parse_json(json, strlen(json), "square.json", &s, &err))
		printf("  %s\n", err.msg);
	return s;
}

/* mean radiance of pixel column x over the middle rows */
static double column(const struct rt_image *img, int x)
{
	double m = 0;
	for (int y = 28; y < 36; y++)
		m += img->mean[3 * (y * img->width + x) + 1];
	return m / 8;
}

static void thin_lens_focus_and_blur(void)
{
	const char *cams[3] = {"", /* pinhole */
			       ",\"type\":\"thin_lens\",\"lens_radius\":0.05,\"focus_distance\":2",
			       ",\"type\":\"thin_lens\",\"fstop\":0.5,\"focal_length_mm\":50,\"focus_distance\":0.5"};
	double outside[3], inside[3];
	for (int k = 0; k < 3; k++) {
		struct rd_scene *s = square(cams[k]);
		struct rd_render_settings set;
		struct rt_image img;
		if (!s) {
			CHECK(0);
			return;
		}
		rd_render_settings_default(&set);
		set.width = set.height = 64;
		CHECK(rt_render_scene(s, &set, 2, 64, &img) == 0);
		/* the square spans tan(atan(0.25)) / tan(20 deg) of the half
		 * width: columns 32 +- 21.98; column 9 is outside, 12 inside */
		outside[k] = column(&img, 9);
		inside[k] = column(&img, 12);
		rt_image_release(&img);
		rd_scene_destroy(s);
	}
	printf("  outside/inside the edge: pinhole %.3f/%.3f, focused %.3f/%.3f, defocused %.3f/%.3f\n",
	       outside[0], inside[0], outside[1], inside[1], outside[2], inside[2]);
	CHECK(outside[0] == 0 && inside[0] == 1);
	/* in focus: as sharp as the pinhole */
	CHECK(outside[1] == 0);
	CHECK_NEAR(inside[1], 1.0, 1e-6);
	/* focused at 0.5 m with a 25 mm lens radius: the edge spreads over
	 * many pixels both ways */
	CHECK(outside[2] > 0.1);
	CHECK(inside[2] < 0.95);
}

static void ev100_from_camera_settings(void)
{
	struct rd_scene *s = square(",\"exposure\":{\"aperture\":16,\"shutter_s\":0.01,\"iso\":100}");
	if (!s) {
		CHECK(0);
		return;
	}
	/* sunny 16: f/16, 1/100 s, ISO 100 is EV100 = log2(256 / 0.01) = 14.64 */
	CHECK(s->camera.has_ev100);
	CHECK_NEAR(s->camera.ev100, log2(25600.0), 1e-5);
	CHECK_NEAR(rd_camera_exposure_scale(&s->camera), 1 / (1.2 * 25600.0), 1e-6 / (1.2 * 25600.0));
	rd_scene_destroy(s);
	s = square(",\"exposure\":{\"aperture\":2,\"shutter_s\":0.01,\"iso\":400}");
	CHECK(s && fabs(s->camera.ev100 - (log2(400.0) - 2)) < 1e-5);
	rd_scene_destroy(s);
	s = square(",\"exposure\":{\"aperture\":-2,\"shutter_s\":0.01,\"iso\":400}");
	CHECK(s == NULL);
}

/* A grey card (albedo 0.18) lit by a sun of E lux, exposed at the EV100 an
 * incident meter gives for E, shows E 0.18 / pi / (1.2 * E * 100 / 250)
 * = 0.1194 on the display whatever E is. */
static void grey_card_lands_alike(void)
{
	const double lux[2] = {100000, 0.1};
	double shown[2];
	for (int k = 0; k < 2; k++) {
		char json[1024];
		struct rd_error err;
		struct rd_scene *s = NULL;
		struct rd_render_settings set;
		struct rt_image img;
		snprintf(json, sizeof(json),
			 "{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":2,"
			 "\"exposure\":{\"ev100\":%.9g}},"
			 "\"materials\":{\"g\":{\"type\":\"lambert\",\"albedo\":[0.18,0.18,0.18]}},"
			 "\"shapes\":[{\"material\":\"g\",\"quads\":[[[-9,0,-9],[-9,0,9],[9,0,9],[9,0,-9]]]}],"
			 "\"lights\":[{\"type\":\"sun\",\"direction\":[0,1,0],\"illuminance_lux\":%.9g}]}",
			 rd_ev100_from_illuminance((float)lux[k]), lux[k]);
		CHECK(rd_scene_parse_json(json, strlen(json), "card.json", &s, &err) == RD_OK);
		if (!s)
			return;
		rd_render_settings_default(&set);
		set.width = set.height = 4;
		CHECK(rt_render_scene(s, &set, 1, 8, &img) == 0);
		double m, se;
		rt_image_channel_mean(&img, 1, &m, &se);
		shown[k] = m * rd_camera_exposure_scale(&s->camera);
		printf("  %g lux: EV100 %.2f, display %.5f\n", lux[k], s->camera.ev100, shown[k]);
		rt_image_release(&img);
		rd_scene_destroy(s);
	}
	double expect = 0.18 / 3.14159265358979 / (1.2 * 100.0 / 250.0);
	CHECK_NEAR(shown[0], expect, 1e-3 * expect);
	CHECK_NEAR(shown[1], expect, 1e-3 * expect);
}

int main(void)
{
	RUN(thin_lens_focus_and_blur);
	RUN(ev100_from_camera_settings);
	RUN(grey_card_lands_alike);
	TEST_MAIN_END();
}
