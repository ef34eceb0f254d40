/* Hard cases of light: grazing camera rays on a plane, a plane lit at
 * grazing angles (self-intersection acne), a 100000-lux and a 0.001-lux
 * light in one scene, and a light 1e-9 m wide. Each against the radiance
 * of a Lambert plane, albedo / pi times the illuminance. */
#include "../unit/test.h"
#include "lib_hard.h"

#define PI 3.14159265358979

/* The plane's material: Lambert (the flat kernel), or a plastic whose
 * coat has index 1 (reflects nothing: the same Lambert base, through the
 * general kernel, whose shadow rays leave from their own offset point). */
static const char *lambert = "{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}";
static const char *material = "{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}";

/* A 2000 m white plane (albedo 0.5) at y = 0, camera and lights given. */
static struct rd_scene *plane(const char *camera, const char *lights)
{
	char json[4096];
	snprintf(json, sizeof(json),
		 "{\"camera\":%s,"
		 "\"materials\":{\"w\":%s},"
		 "\"shapes\":[{\"material\":\"w\",\"quads\":[[[-1000,0,-1000],[-1000,0,1000],"
		 "[1000,0,1000],[1000,0,-1000]]]}],\"lights\":[%s]}",
		 camera, material, lights);
	return rt_hard_parse(json);
}

/* Renders and checks the image against `expect` (the plane is grey, so
 * channel G is its luminance): the mean within tol relative or 4.4
 * standard errors (two-sided 1e-5), whichever is larger; every pixel
 * within tol or its Bonferroni z for a family-wise 1e-4 over the pixels;
 * no acne (no pixel below 0.9 of expect: a self-shadowed sample in ten);
 * no NaN. Takes s. */
static void check_plane(struct rd_scene *s, int spp, double expect, double tol,
			const char *what)
{
	struct rd_render_settings set;
	struct rt_image img;
	double m = 0, se = 0, lo = INFINITY, hi = 0, worst = 0;
	int acne = 0, bad = 0;
	if (!s) {
		CHECK(0);
		return;
	}
	rt_hard_settings(&set, 16, 16);
	CHECK(rt_render_scene(s, &set, 2, spp, &img) == 0);
	rd_scene_destroy(s);
	if (!img.mean)
		return;
	int n = img.width * img.height;
	double zmax = rt_bonferroni_z(1e-4, n);
	for (int i = 0; i < n; i++) {
		double v = img.mean[3 * i + 1], sd = sqrt(img.var[3 * i + 1]);
		double z = sd > 0 ? fabs(v - expect) / sd : 0;
		lo = fmin(lo, v);
		hi = fmax(hi, v);
		acne += v < 0.9 * expect;
		if (fabs(v / expect - 1) > tol && z > zmax)
			bad++;
		worst = fmax(worst, fabs(v / expect - 1) > tol ? z : 0);
	}
	rt_hard_luminance_mean(&img, &m, &se);
	printf("  %s: mean %.6g +- %.2g (expect %.6g, %+.4f %%), pixels %.6g .. %.6g "
	       "(worst |z| %.2f beyond tol, limit %.2f), %d below 0.9x, %llu NaN/Inf\n", what, m,
	       se, expect, 100 * (m / expect - 1), lo, hi, worst, zmax, acne,
	       (unsigned long long)img.counters.nan_inf_dropped);
	CHECK(fabs(m - expect) <= fmax(tol * expect, 4.4 * se));
	CHECK(bad == 0);
	CHECK(acne == 0);
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

/* Camera rays meeting the plane 0.19 to 0.39 degrees from grazing, 150
 * to 300 m out, under a zenith sun of 1000 lux: every pixel is
 * 0.5 * 1000 / pi. The sun's disc is sampled (its cosine varies by 1e-5
 * over it) and BSDF samples see a black sky: 0.1 % per pixel is far above
 * that noise and far below a shadowed pixel. */
static void grazing_camera_rays(void)
{
	struct rd_scene *s = plane(
		"{\"origin\":[0,1,0],\"target\":[0,-0.005,200],\"vfov_deg\":0.2}",
		"{\"type\":\"sun\",\"direction\":[0,1,0],\"illuminance_lux\":1000}");
	check_plane(s, 16, 0.5 * 1000 / PI, 1e-3, "grazing camera rays");
}

/* The plane seen from 10 m above (60 degree view) under a sun at 1 and 5
 * degrees elevation: L = 0.5 E sin(elevation) / pi (the disc, 0.265
 * degrees in radius, is whole above the horizon and the mean cosine over
 * a cap is its centre's). A shadow ray that found its own plane would
 * leave the pixel black: acne is the count of pixels below 0.9x. */
static void grazing_light(double elev_deg)
{
	char sun[256], what[64];
	double e = elev_deg * PI / 180;
	snprintf(sun, sizeof(sun),
		 "{\"type\":\"sun\",\"direction\":[%.17g,%.17g,0],\"illuminance_lux\":1000}", cos(e),
		 sin(e));
	snprintf(what, sizeof(what), "sun at %.0f degrees%s", elev_deg,
		 material == lambert ? "" : ", general kernel");
	struct rd_scene *s = plane("{\"origin\":[0,10,0],\"target\":[0,0,0],\"up\":[0,0,1],"
				   "\"vfov_deg\":60}", sun);
	check_plane(s, 16, 0.5 * 1000 * sin(e) / PI, 1e-3, what);
}

static void grazing_light_1deg(void) { grazing_light(1); }
static void grazing_light_5deg(void) { grazing_light(5); }

static void grazing_light_general_kernel(void)
{
	material = "{\"type\":\"plastic\",\"albedo\":[0.5,0.5,0.5],\"ior\":1,\"roughness\":0.5}";
	grazing_light(1);
	material = lambert;
}

/* A 100000 cd and a 0.001 cd spot 10 m apart, 1 m above the plane, each
 * aimed straight down (a 30-degree cone: neither reaches the other's
 * spot): 100000 and 0.001 lux under them. Seen by a camera 0.5 m above
 * each, looking down with a 2-degree view (0.009 m across, so cos^3 is 1
 * to 1e-4), the plane is 0.5 E / pi. Picked by power, the dim light gets
 * 1e-8 of the picks, which rounds to 0 in a float CDF. */
static const char *two_spots =
	"{\"type\":\"spot\",\"position\":[0,1,0],\"direction\":[0,-1,0],\"cone_angle_deg\":30,"
	"\"blend\":0.1,\"intensity_cd\":100000},"
	"{\"type\":\"spot\",\"position\":[10,1,0],\"direction\":[0,-1,0],\"cone_angle_deg\":30,"
	"\"blend\":0.1,\"intensity_cd\":0.001}";

static void lux_100000(void)
{
	check_plane(plane("{\"origin\":[0,0.5,0],\"target\":[0,0,0],\"up\":[0,0,1],"
			  "\"vfov_deg\":2}", two_spots),
		    64, 0.5 * 1e5 / PI, 1e-3, "100000 lux spot (with a 0.001 lux one)");
}

static void lux_0_001(void)
{
	check_plane(plane("{\"origin\":[10,0.5,0],\"target\":[10,0,0],\"up\":[0,0,1],"
			  "\"vfov_deg\":2}", two_spots),
		    64, 0.5 * 1e-3 / PI, 1e-3, "0.001 lux spot (with a 100000 lux one)");
}

/* A square light 1e-9 m on a side, 1 m above the plane, facing down, of
 * 1e18 pi nits: E = L A / d^2 = pi lux below it (to 1e-4 over the
 * 0.009 m view), so the plane is 0.5. Near the origin, where float
 * resolves 1e-9 m. Sampled by area: its pdf is 1e18 per m^2. */
static void light_1e_9_wide(void)
{
	char light[512];
	snprintf(light, sizeof(light),
		 "{\"type\":\"quad\",\"radiance\":[%.17g,%.17g,%.17g],"
		 "\"quad\":[[0,1,0],[1e-9,1,0],[1e-9,1,1e-9],[0,1,1e-9]]}",
		 1e18 * PI, 1e18 * PI, 1e18 * PI);
	check_plane(plane("{\"origin\":[0,0.5,0],\"target\":[0,0,0],\"up\":[0,0,1],"
			  "\"vfov_deg\":2}", light),
		    16, 0.5, 1e-3, "light 1e-9 m wide");
}

/* A strip light 1 m long and 1e-9 m wide, 1 m above the plane, facing
 * down, of L = 1e9 nits: below its middle E = L w * integral over
 * x in [-0.5, 0.5] of 1 / (1 + x^2)^2 = L w (0.4 + atan(0.5)) = 0.86365 L w
 * lux (both cosines h / d), so the plane is 0.5 E / pi. Sampled by area
 * along its length: noisy per sample, so the mean is checked to 4.4
 * standard errors (at least 0.1 %). */
static void strip_light_1e_9_wide(void)
{
	char light[512];
	double e = 1e9 * 1e-9 * (0.4 + atan(0.5));
	snprintf(light, sizeof(light),
		 "{\"type\":\"quad\",\"radiance\":[1e9,1e9,1e9],"
		 "\"quad\":[[-0.5,1,0],[0.5,1,0],[0.5,1,1e-9],[-0.5,1,1e-9]]}");
	check_plane(plane("{\"origin\":[0,0.5,0],\"target\":[0,0,0],\"up\":[0,0,1],"
			  "\"vfov_deg\":2}", light),
		    64, 0.5 * e / PI, 1e-3, "strip light 1 m x 1e-9 m");
}

int main(void)
{
	RUN(grazing_camera_rays);
	RUN(grazing_light_1deg);
	RUN(grazing_light_5deg);
	RUN(grazing_light_general_kernel);
	RUN(lux_100000);
	RUN(lux_0_001);
	RUN(light_1e_9_wide);
	RUN(strip_light_1e_9_wide);
	TEST_MAIN_END();
}
