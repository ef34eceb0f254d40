/* Lights in physical units, checked against analytic answers: a virtual
 * light meter (illuminance from the next-event estimator, no occluders)
 * and rendered radiance of a white Lambert plane. */
#include "../unit/test.h"
#include "core/rng.h"
#include "lib_render.h"
#include "render/light.h"

#define PI 3.14159265358979

static struct rd_scene *parse(const char *lights)
{
	char json[2048];
	struct rd_error err;
	struct rd_scene *s = NULL;
	/* a 200 m white plane at y = 0, the camera looking straight down */
	snprintf(json, sizeof(json),
		 "{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":2},"
		 "\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[0.8,0.8,0.8]}},"
		 "\"shapes\":[{\"material\":\"w\",\"quads\":[[[-100,0,-100],[-100,0,100],[100,0,100],[100,0,-100]]]}],"
		 "\"lights\":[%s]}",
		 lights);
	if (rd_scene_parse_json(json, strlen(json), "photometry.json", &s, &err)) {
		printf("  %s\n", err.msg);
		return NULL;
	}
	return s;
}

/* Illuminance at p on a surface of normal n: the mean over light samples
 * of radiance * cos / pdf (exact for delta lights). */
static double meter(const struct rd_scene *s, rd_vec3 p, rd_vec3 n, int samples)
{
	struct rd_pcg32 g;
	double sum = 0;
	rd_pcg32_seed(&g, 3, 9);
	for (int k = 0; k < samples; k++) {
		struct rd_light_sample ls;
		float a = rd_pcg32_unit(&g), b = rd_pcg32_unit(&g), c = rd_pcg32_unit(&g);
		if (!rd_light_sample(s, NULL, p, a, b, c, &ls))
			continue;
		float cs = rd_v3_dot(ls.wi, n);
		if (cs > 0)
			sum += rd_color_luminance(s->space, ls.radiance) * cs / ls.pdf;
	}
	return sum / samples;
}

static void point_light_inverse_square(void)
{
	struct rd_scene *s = parse("{\"type\":\"point\",\"position\":[0,2,0],\"intensity_cd\":100}");
	if (!s)
		{ CHECK(0); return; }
	/* I / d^2 straight below, and I cos / d^2 off to the side */
	CHECK_NEAR(meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 100), 25.0, 1e-4);
	double e = meter(s, rd_v3(2, 0, 0), rd_v3(0, 1, 0), 100);
	CHECK_NEAR(e, 100.0 / 8.0 * (2 / sqrt(8.0)), 1e-4);
	rd_scene_destroy(s);
	/* 4 pi lumens of an isotropic point: 1 cd */
	s = parse("{\"type\":\"point\",\"position\":[0,1,0],\"lumens\":12.566370614,\"color\":[1,0.5,0.2]}");
	if (!s)
		{ CHECK(0); return; }
	CHECK_NEAR(meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 10), 1.0, 1e-5);
	rd_scene_destroy(s);
}

static void spot_light_cone(void)
{
	struct rd_scene *s = parse("{\"type\":\"spot\",\"position\":[0,1,0],\"direction\":[0,-1,0],"
				   "\"cone_angle_deg\":60,\"blend\":0.5,\"intensity_cd\":50}");
	if (!s)
		{ CHECK(0); return; }
	CHECK_NEAR(meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 10), 50.0, 1e-4);
	/* 45 degrees off axis is outside a 60-degree cone */
	CHECK_NEAR(meter(s, rd_v3(1, 0, 0), rd_v3(0, 1, 0), 10), 0.0, 0);
	rd_scene_destroy(s);
	/* in lumens: the flux it sends over the sphere about it is the flux
	 * asked (E = I / 1 m^2 at 40000 Fibonacci points of the unit sphere;
	 * the quadrature of the blended edge is good to about 1e-4) */
	s = parse("{\"type\":\"spot\",\"position\":[0,1,0],\"direction\":[0.6,-0.8,0],"
		  "\"cone_angle_deg\":50,\"blend\":0.4,\"lumens\":800}");
	if (!s)
		{ CHECK(0); return; }
	const int np = 40000;
	double flux = 0;
	for (int k = 0; k < np; k++) {
		double z = 1 - (2 * k + 1) / (double)np, r = sqrt(1 - z * z);
		double a = k * PI * (3 - sqrt(5.0));
		rd_vec3 d = rd_v3((float)(r * cos(a)), (float)z, (float)(r * sin(a)));
		flux += meter(s, rd_v3_add(rd_v3(0, 1, 0), d), rd_v3_neg(d), 1);
	}
	flux *= 4 * PI / np;
	printf("  spot of 800 lm: %.3f lm over the sphere\n", flux);
	CHECK_NEAR(flux, 800.0, 0.5);
	rd_scene_destroy(s);
}

/* Narrow spots (a hard edge, blend 0), in lumens: on the axis E = I / d^2
 * with I = flux / (2 pi (1 - cos h)), to 1e-4, down to a 0.01 degree cone;
 * just inside the edge the full intensity (to 1e-3: the point is off the
 * axis by 0.99 of the cone's angle, where the float position rounds),
 * just outside none. A 0.1
 * degree cone's 1 - cos is a few float ulps of 1, which a test on float
 * cosines cannot resolve (it gave 2.1x the intensity at 0.1 degrees and
 * refused 0.01 degrees). */
static void narrow_spots(void)
{
	const double deg[4] = {10, 1, 0.1, 0.01};
	for (int i = 0; i < 4; i++) {
		char light[256];
		snprintf(light, sizeof(light),
			 "{\"type\":\"spot\",\"position\":[0,2,0],\"direction\":[0,-1,0],"
			 "\"cone_angle_deg\":%g,\"blend\":0,\"lumens\":1}", deg[i]);
		struct rd_scene *s = parse(light);
		CHECK(s != NULL);
		if (!s)
			continue;
		double h = deg[i] / 2 * PI / 180, omc = 2 * sin(h / 2) * sin(h / 2);
		double want = 1 / (2 * PI * omc) / 4;
		double e = meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 4);
		/* the edge's radius on the plane, 2 tan h: 1 % inside, 1 % out */
		float r = (float)(2 * tan(h));
		double in = meter(s, rd_v3(0.99f * r, 0, 0), rd_v3(0, 1, 0), 4);
		double out = meter(s, rd_v3(1.01f * r, 0, 0), rd_v3(0, 1, 0), 4);
		printf("  %5.2f deg: %.6g lux on the axis (expect %.6g), %.6g at 0.99 r, %g at "
		       "1.01 r\n", deg[i], e, want, in, out);
		CHECK(fabs(e / want - 1) < 1e-4);
		/* off the axis by angle a: I cos^3 a / d^2 */
		double ca = cos(atan(0.99 * r / 2));
		CHECK(fabs(in / (want * ca * ca * ca) - 1) < 1e-3);
		CHECK(out == 0);
		rd_scene_destroy(s);
	}
}

/* A sphere of flux F seen from far away is a point of F / (4 pi) cd. */
static void sphere_light_lumens(void)
{
	struct rd_scene *s = parse("{\"type\":\"sphere\",\"position\":[0,10,0],\"radius\":0.05,"
				   "\"lumens\":1000}");
	if (!s)
		{ CHECK(0); return; }
	double e = meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 200000);
	CHECK_NEAR(e, 1000.0 / (4 * PI) / 100.0, 1e-3 * 1000.0 / (4 * PI) / 100.0);
	rd_scene_destroy(s);
}

static void sun_illuminance(void)
{
	struct rd_scene *s = parse("{\"type\":\"sun\",\"direction\":[0,1,0],\"illuminance_lux\":100000}");
	if (!s)
		{ CHECK(0); return; }
	double e = meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 100000);
	CHECK_NEAR(e, 100000.0, 1.0); /* cos varies by 1e-5 over the disc */
	/* tilted 60 degrees: E cos 60 */
	rd_scene_destroy(s);
	s = parse("{\"type\":\"sun\",\"direction\":[0.8660254,0.5,0],\"illuminance_lux\":100000}");
	if (!s)
		{ CHECK(0); return; }
	CHECK_NEAR(meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 100000), 50000.0, 2.0);
	rd_scene_destroy(s);
}

/* Rendered: a white plane (albedo 0.8) under a 100000-lux sun shows
 * radiance E rho / pi = 25464.8 nits, and under a point light of 100 cd at
 * 2 m (straight below it) 25 * 0.8 / pi. */
static void rendered_plane_radiance(void)
{
	const char *lights[2] = {"{\"type\":\"sun\",\"direction\":[0,1,0],\"illuminance_lux\":100000}",
				 "{\"type\":\"point\",\"position\":[0,2,0],\"intensity_cd\":100}"};
	double expect[2] = {100000 * 0.8 / PI, 25 * 0.8 / PI};
	for (int k = 0; k < 2; k++) {
		struct rd_scene *s = parse(lights[k]);
		struct rd_render_settings set;
		struct rt_image img;
		if (!s)
			{ CHECK(0); return; }
		rd_render_settings_default(&set);
		set.width = set.height = 8;
		CHECK(rt_render_scene(s, &set, 1, 16, &img) == 0);
		if (img.mean) {
			double m, se;
			rt_image_channel_mean(&img, 1, &m, &se);
			printf("  plane radiance %.4f nits (expect %.4f)\n", m, expect[k]);
			CHECK_NEAR(m, expect[k], 2e-3 * expect[k]);
			rt_image_release(&img);
		}
		rd_scene_destroy(s);
	}
}

/* A white plane under a uniform environment of radiance L sees the upper
 * hemisphere: E = pi L, so it shows rho L; and a plane under venice_sunset
 * renders without NaN. Both next-event estimation of the map and BSDF rays
 * that escape (MIS) contribute. */
static void plane_under_environment(void)
{
	const char *envs[2] = {"{\"radiance\":[2,2,2]}",
			       "{\"file\":\"../../shared/scenes/env-venice-sunset/venice_sunset_1k.hdr\"}"};
	for (int k = 0; k < 2; k++) {
		char json[1024], path[64];
		struct rd_error err;
		struct rd_scene *s = NULL;
		struct rd_render_settings set;
		struct rt_image img;
		FILE *f;
		snprintf(json, sizeof(json),
			 "{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":2},"
			 "\"materials\":{\"w\":{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}},"
			 "\"shapes\":[{\"material\":\"w\",\"quads\":[[[-1e3,0,-1e3],[-1e3,0,1e3],[1e3,0,1e3],[1e3,0,-1e3]]]}],"
			 "\"environment\":%s}", envs[k]);
		/* a file in build/, so the map path is relative to build/ */
		snprintf(path, sizeof(path), "build/test_env_%d.json", k);
		f = fopen(path, "w");
		if (!f) {
			CHECK(0);
			return;
		}
		fputs(json, f);
		fclose(f);
		CHECK(rd_scene_load(path, &s, &err) == RD_OK);
		remove(path);
		if (!s) {
			printf("  %s\n", err.msg);
			return;
		}
		rd_render_settings_default(&set);
		set.width = set.height = 8;
		set.max_bounces = 1;
		CHECK(rt_render_scene(s, &set, 1, 256, &img) == 0);
		double m, se;
		rt_image_channel_mean(&img, 1, &m, &se);
		printf("  plane under environment %d: %.5f +- %.5f nits\n", k, m, se);
		CHECK(img.counters.nan_inf_dropped == 0);
		if (k == 0) {
			CHECK(fabs(m - 1.0) <= 4.4 * se + 1e-6);
			CHECK_NEAR(m, 1.0, 0.01);
		} else {
			CHECK(m > 0 && isfinite(m));
		}
		rt_image_release(&img);
		rd_scene_destroy(s);
	}
}

/* A plane under an opaque roof: the sun straight above and a uniform sky
 * (radiance 2) light it only where the roof does not hide them. Direct
 * light only, so the estimate under the roof is the sky seen below the
 * roof's edge: a 100 m roof 1 m up hides all but sin^2(1.15 deg) = 4e-4 of
 * the cosine-weighted sky, rho L 4e-4 = 4e-4 nits here, and the sun not at
 * all. The floor is Lambert (the flat kernel) and plastic (the general
 * kernel), whose shadow rays toward suns and the environment once had a
 * zero direction and were never occluded. */
static void roof_blocks_sun_and_sky(void)
{
	const char *floors[2] = {"{\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}",
				 "{\"type\":\"plastic\",\"albedo\":[0.5,0.5,0.5],\"roughness\":0.6}"};
	for (int k = 0; k < 2; k++) {
		char json[2048];
		struct rd_error err;
		struct rd_scene *s = NULL;
		struct rd_render_settings set;
		struct rt_image img;
		snprintf(json, sizeof(json),
			 "{\"camera\":{\"origin\":[0,0.5,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":2},"
			 "\"materials\":{\"f\":%s,\"roof\":{\"type\":\"lambert\",\"albedo\":[0,0,0]}},"
			 "\"shapes\":[{\"material\":\"f\",\"quads\":[[[-1e3,0,-1e3],[-1e3,0,1e3],[1e3,0,1e3],[1e3,0,-1e3]]]},"
			 "{\"material\":\"roof\",\"quads\":[[[-50,1,-50],[50,1,-50],[50,1,50],[-50,1,50]]]}],"
			 "\"lights\":[{\"type\":\"sun\",\"direction\":[0.1,1,0.05],\"illuminance_lux\":100000}],"
			 "\"environment\":{\"radiance\":[2,2,2]}}", floors[k]);
		if (rd_scene_parse_json(json, strlen(json), "roof.json", &s, &err)) {
			printf("  %s\n", err.msg);
			CHECK(0);
			continue;
		}
		rd_render_settings_default(&set);
		set.width = set.height = 8;
		set.max_bounces = 0;
		CHECK(rt_render_scene(s, &set, 1, 64, &img) == 0);
		double m, se;
		rt_image_channel_mean(&img, 1, &m, &se);
		printf("  %s floor under the roof: %.3g nits (unblocked: about 8000)\n",
		       k ? "plastic" : "lambert", m);
		/* 100x the sky leak, 1e-6 of what an unblocked sun gives */
		CHECK(m < 0.04);
		rt_image_release(&img);
		rd_scene_destroy(s);
	}
}

/* Area lights in photometric units. A disk of Phi lumens emitting down
 * from 1 m, radius 0.1: L = Phi / (pi * pi r^2), and straight below it
 * E = pi L r^2 / (r^2 + d^2) = Phi / (pi (r^2 + d^2)) (a Lambertian disk,
 * on axis). The disk is a 32-gon of the disk's area: on axis at d = 10 r
 * the two differ by about 1e-5 (the rim's shape is a second-order change),
 * within the 1e-3 asked; the meter's noise at 400k samples is below 1e-4
 * (the cosines vary by 1 % over the disk). Two-sided: half the radiance,
 * the same flux. A quad of lumens, of radiance_nits with a colour: the
 * emitter's luminance is Phi / (pi A), resp. the nits. */
static void area_light_lumens_and_disks(void)
{
	struct rd_scene *s = parse("{\"type\":\"disk\",\"position\":[0,1,0],\"normal\":[0,-1,0],"
				   "\"radius\":0.1,\"lumens\":1000}");
	if (!s)
		{ CHECK(0); return; }
	/* the polygon: 32 triangles facing the normal, the disk's area,
	 * its corners 0.32 % outside the circle (so its edges' midpoints are
	 * 0.16 % inside) */
	size_t lights = 0;
	double area = 0, rmin = 1e9, rmax = 0;
	for (size_t i = 0; i < s->nlights; i++) {
		const struct rd_light *l = &s->lights[i];
		if (l->kind != RD_LIGHT_TRIANGLE)
			continue;
		lights++;
		area += l->area;
		CHECK(l->n.y < -0.99999f);
		for (int k = 0; k < 3; k++) {
			const float *v = s->positions + 3 * s->indices[3 * (size_t)l->tri + (size_t)k];
			double r = sqrt((double)v[0] * v[0] + (double)v[2] * v[2]);
			if (r > 1e-6) {
				rmin = fmin(rmin, r);
				rmax = fmax(rmax, r);
			}
		}
	}
	printf("  disk: %zu triangles, area %.7f (pi r^2 %.7f), rim %.5f..%.5f\n", lights, area,
	       PI * 0.01, rmin, rmax);
	CHECK(lights == 32);
	CHECK_NEAR(area, PI * 0.01, 1e-6);
	CHECK(rmin > 0.1 * 1.003 && rmax < 0.1 * 1.0035);
	double e = meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 400000), want = 1000 / (PI * 1.01);
	printf("  disk of 1000 lm at 1 m: %.4f lux (a circle: %.4f)\n", e, want);
	CHECK_NEAR(e, want, 1e-3 * want);
	/* nothing above it */
	CHECK_NEAR(meter(s, rd_v3(0, 2, 0), rd_v3(0, -1, 0), 1000), 0.0, 0);
	rd_scene_destroy(s);

	s = parse("{\"type\":\"disk\",\"position\":[0,1,0],\"normal\":[0,-2,0],\"radius\":0.1,"
		  "\"lumens\":1000,\"two_sided\":true}");
	if (!s)
		{ CHECK(0); return; }
	e = meter(s, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 400000);
	CHECK_NEAR(e, want / 2, 1e-3 * want / 2);
	CHECK_NEAR(meter(s, rd_v3(0, 2, 0), rd_v3(0, -1, 0), 400000), want / 2, 1e-3 * want / 2);
	rd_scene_destroy(s);

	/* a quad: 0.5 x 0.2 m^2, 100 lm, coloured: Y = 100 / (pi 0.1) */
	s = parse("{\"type\":\"quad\",\"quad\":[[0,3,0],[0.5,3,0],[0.5,3,0.2],[0,3,0.2]],"
		  "\"lumens\":100,\"color\":[1,0.6,0.2]}");
	if (!s)
		{ CHECK(0); return; }
	const struct rd_material *m = &s->materials[s->tri_shade[s->lights[0].tri].material];
	CHECK_NEAR(rd_color_luminance(s->space, m->radiance), 100 / (PI * 0.1), 1e-4 * 100 / (PI * 0.1));
	CHECK(m->radiance.x > m->radiance.y && m->radiance.y > m->radiance.z);
	/* and its flux back from the meter: far below (30 m), E = I / d^2
	 * with I = L A = Phi / pi, to the square's near-field 1e-4 */
	rd_scene_destroy(s);
	s = parse("{\"type\":\"quad\",\"quad\":[[0,30,0],[0.5,30,0],[0.5,30,0.2],[0,30,0.2]],"
		  "\"lumens\":100}");
	if (!s)
		{ CHECK(0); return; }
	e = meter(s, rd_v3(0.25, 0, 0.1), rd_v3(0, 1, 0), 20000);
	CHECK_NEAR(e, 100 / PI / 900, 1e-3 * 100 / PI / 900);
	rd_scene_destroy(s);

	/* radiance_nits with a colour: that luminance */
	s = parse("{\"type\":\"triangle\",\"triangle\":[[0,3,0],[0,3,1],[1,3,0]],"
		  "\"radiance_nits\":500,\"color\":[0.2,0.3,1],\"color_space\":\"acescg\"}");
	if (!s)
		{ CHECK(0); return; }
	m = &s->materials[s->tri_shade[s->lights[0].tri].material];
	CHECK_NEAR(rd_color_luminance(s->space, m->radiance), 500, 5e-3);
	rd_scene_destroy(s);
}

static void bad_lights_are_errors(void)
{
	const char *bad[][2] = {
		{"{\"type\":\"point\",\"position\":[0,1,0]}", "needs intensity_cd or lumens"},
		{"{\"type\":\"point\",\"position\":[0,1,0],\"intensity_cd\":-1}", "intensity_cd: must be > 0"},
		{"{\"type\":\"spot\",\"position\":[0,1,0],\"direction\":[0,0,0],\"lumens\":1}", "direction: zero direction"},
		{"{\"type\":\"sphere\",\"position\":[0,1,0],\"radius\":0,\"lumens\":1}", "radius: must be > 0"},
		{"{\"type\":\"sun\",\"direction\":[0,1,0],\"illuminance_lux\":1,\"angular_diameter_deg\":200}", "angular_diameter_deg: must be in (0, 180)"},
		{"{\"type\":\"point\",\"position\":[0,1,0],\"lumens\":1,\"intensity_cd\":1}", "give only one"},
		{"{\"type\":\"laser\"}", "unknown light type"},
		{"{\"type\":\"disk\",\"position\":[0,1,0],\"normal\":[0,-1,0],\"lumens\":1}", "radius: missing"},
		{"{\"type\":\"disk\",\"position\":[0,1,0],\"normal\":[0,-1,0],\"radius\":-1,\"lumens\":1}", "radius: must be in (0, 1e6)"},
		{"{\"type\":\"disk\",\"position\":[0,1,0],\"normal\":[0,0,0],\"radius\":1,\"lumens\":1}", "normal: zero direction"},
		{"{\"type\":\"disk\",\"normal\":[0,1,0],\"radius\":1,\"lumens\":1}", "position: missing"},
		{"{\"type\":\"disk\",\"position\":[0,1,0],\"normal\":[0,-1,0],\"radius\":1e-30,\"lumens\":1}", "zero-area light"},
		{"{\"type\":\"disk\",\"position\":[0,1,0],\"normal\":[0,-1,0],\"radius\":1}", "needs material, radiance, radiance_nits or lumens"},
		{"{\"type\":\"quad\",\"quad\":[[0,1,0],[1,1,0],[1,1,1],[0,1,1]],\"lumens\":1,\"radiance\":[1,1,1]}", "not two"},
		{"{\"type\":\"quad\",\"quad\":[[0,1,0],[1,1,0],[1,1,1],[0,1,1]],\"lumens\":1,\"radiance_nits\":1}", "give only one"},
		{"{\"type\":\"quad\",\"quad\":[[0,1,0],[1,1,0],[1,1,1],[0,1,1]],\"lumens\":-1}", "lumens: must be > 0"},
		{"{\"type\":\"triangle\",\"triangle\":[[0,1,0],[1,1,0],[1,1,1]],\"lumens\":1,\"color\":[0,0,0]}", "has no luminance"},
		{"{\"type\":\"triangle\",\"triangle\":[[0,1,0],[1e-9,1,0],[0,1,1e-9]],\"lumens\":1e30}", "gives no finite radiance"},
	};
	for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
		char json[1024];
		struct rd_error err;
		struct rd_scene *s = NULL;
		snprintf(json, sizeof(json),
			 "{\"camera\":{\"origin\":[0,1,0],\"target\":[0,0,0],\"up\":[0,0,1],\"vfov_deg\":2},"
			 "\"materials\":{\"w\":{\"type\":\"lambert\"}},"
			 "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1,0,0],[0,0,1]]]}],"
			 "\"lights\":[%s]}", bad[k][0]);
		CHECK(rd_scene_parse_json(json, strlen(json), "l.json", &s, &err) == RD_ERR_INPUT);
		if (!strstr(err.msg, bad[k][1]) || !strstr(err.msg, "lights[0]")) {
			printf("  \"%s\" lacks \"%s\"\n", err.msg, bad[k][1]);
			CHECK(0);
		}
		rd_scene_destroy(s);
	}
}

int main(void)
{
	RUN(point_light_inverse_square);
	RUN(spot_light_cone);
	RUN(narrow_spots);
	RUN(sphere_light_lumens);
	RUN(sun_illuminance);
	RUN(rendered_plane_radiance);
	RUN(plane_under_environment);
	RUN(roof_blocks_sun_and_sky);
	RUN(area_light_lumens_and_disks);
	RUN(bad_lights_are_errors);
	TEST_MAIN_END();
}
