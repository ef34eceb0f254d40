/* Hard cases of roughness: 0, 1e-4 (GGX alpha 1e-8, below the delta cut),
 * 0.0317 (alpha 1.005e-3, just above it) and 1 on a conductor and a
 * dielectric. A plane of the material under a uniform background of 1,
 * seen 60 degrees from its normal through a 0.5-degree view: a path
 * scatters once and leaves, so the image is the directional albedo
 * integral of f |cos| over the sphere (transmission in radiance units, so
 * divided by ior^2). Smooth: Schlick F for the conductor, R + (1 - R) /
 * 1.5^2 with the exact Fresnel R for the dielectric; GGX alpha 1: the same
 * integral of rd_bsdf_eval by quadrature (so sampling, its weights and eval
 * must agree); alpha 1.005e-3: the smooth value, to 0.5 % (shadowing at
 * alpha 1e-3 and 60 degrees takes ~1e-6). */
#include "../unit/test.h"
#include "lib_hard.h"
#include "render/bsdf.h"

#define PI 3.14159265358979
static double THETA = 60.0 * PI / 180.0; /* the view's angle from the normal */
static double VFOV = 0.5;

static struct rd_scene *plane_of(const char *material)
{
	char json[2048];
	snprintf(json, sizeof(json),
		 "{\"camera\":{\"origin\":[0,1,%.17g],\"target\":[0,0,0],\"vfov_deg\":%.17g},"
		 "\"materials\":{\"m\":%s},"
		 "\"shapes\":[{\"material\":\"m\",\"quads\":[[[-1000,0,-1000],[-1000,0,1000],"
		 "[1000,0,1000],[1000,0,-1000]]]}],\"background\":[1,1,1]}",
		 -tan(THETA), VFOV, material);
	return rt_hard_parse(json);
}

/* The exact unpolarised Fresnel reflectance from outside (index 1) into
 * index n at incidence cos ci. */
static double fresnel(double ci, double n)
{
	double st = sqrt(1 - ci * ci) / n, ct = sqrt(1 - st * st);
	double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
	return 0.5 * (rs * rs + rp * rp);
}

/* Integral over the sphere of f(wo, wi) |cos wi| for wo at THETA: midpoint
 * rule on 4000 x 1000 cells of (cos theta, phi). */
static void quadrature(const struct rd_bsdf *b, double out[3])
{
	const int nm = 4000, np = 1000;
	rd_vec3 wo = rd_v3((float)sin(THETA), 0, (float)cos(THETA));
	double s[3] = {0, 0, 0};
	for (int i = 0; i < nm; i++) {
		double mu = -1 + 2 * (i + 0.5) / nm, st = sqrt(1 - mu * mu);
		for (int j = 0; j < np; j++) {
			double ph = 2 * PI * (j + 0.5) / np;
			rd_vec3 wi = rd_v3((float)(st * cos(ph)), (float)(st * sin(ph)), (float)mu);
			rd_vec3 f = rd_bsdf_eval(b, wo, wi, NULL);
			s[0] += f.x * fabs(mu);
			s[1] += f.y * fabs(mu);
			s[2] += f.z * fabs(mu);
		}
	}
	for (int c = 0; c < 3; c++)
		out[c] = s[c] * (2.0 / nm) * (2 * PI / np);
}

/* Renders the plane and checks each channel's image mean against want:
 * within tol relative or 4.4 standard errors (two-sided 1e-5), whichever
 * is larger; no NaN. */
static void check(const char *material, const double want[3], double tol, const char *what)
{
	struct rd_render_settings s;
	struct rt_image img;
	struct rd_scene *sc = plane_of(material);
	if (!sc) {
		CHECK(0);
		return;
	}
	rt_hard_settings(&s, 16, 16);
	CHECK(rt_render_scene(sc, &s, 2, 1024, &img) == 0);
	rd_scene_destroy(sc);
	if (!img.mean)
		return;
	printf("  %s:", what);
	for (int c = 0; c < 3; c++) {
		double m, se;
		rt_image_channel_mean(&img, c, &m, &se);
		printf(" %.5f +- %.1e (want %.5f, %+.3f %%)", m, se, want[c], 100 * (m / want[c] - 1));
		CHECK(fabs(m - want[c]) <= fmax(tol * want[c], 4.4 * se));
	}
	printf(", %llu NaN/Inf\n", (unsigned long long)img.counters.nan_inf_dropped);
	CHECK(img.counters.nan_inf_dropped == 0);
	rt_image_release(&img);
}

static const double f0[3] = {0.9, 0.6, 0.3};

static void conductor(double rough, double tol)
{
	char m[256], what[64];
	double want[3];
	snprintf(m, sizeof(m), "{\"type\":\"conductor\",\"albedo\":[%g,%g,%g],\"roughness\":%.9g}",
		 f0[0], f0[1], f0[2], rough);
	snprintf(what, sizeof(what), "conductor, roughness %g, %.1f deg", rough, THETA * 180 / PI);
	if (rough * rough < RD_BSDF_ALPHA_DELTA * 1.1) {
		for (int c = 0; c < 3; c++)
			want[c] = f0[c] + (1 - f0[c]) * pow(1 - cos(THETA), 5);
	} else {
		struct rd_bsdf b = {.kind = RD_BSDF_CONDUCTOR,
				    .albedo = rd_v3((float)f0[0], (float)f0[1], (float)f0[2]),
				    .alpha = (float)(rough * rough), .ior = 1.5f,
				    .tint = rd_v3(1, 1, 1)};
		quadrature(&b, want);
	}
	check(m, want, tol, what);
}

static void dielectric(double rough, double tol)
{
	char m[256], what[64];
	double want[3];
	snprintf(m, sizeof(m), "{\"type\":\"dielectric\",\"ior\":1.5,\"roughness\":%.9g}", rough);
	snprintf(what, sizeof(what), "dielectric, roughness %g, %.1f deg", rough, THETA * 180 / PI);
	if (rough * rough < RD_BSDF_ALPHA_DELTA * 1.1) {
		double r = fresnel(cos(THETA), 1.5);
		want[0] = want[1] = want[2] = r + (1 - r) / (1.5 * 1.5);
	} else {
		struct rd_bsdf b = {.kind = RD_BSDF_DIELECTRIC, .albedo = rd_v3(1, 1, 1),
				    .alpha = (float)(rough * rough), .ior = 1.5f,
				    .tint = rd_v3(1, 1, 1)};
		quadrature(&b, want);
	}
	check(m, want, tol, what);
}

static void conductor_0(void) { conductor(0, 1e-4); }
static void conductor_1e_4(void) { conductor(1e-4, 1e-4); }
static void conductor_near_delta(void) { conductor(0.0317, 5e-3); }
static void conductor_1(void) { conductor(1, 2e-3); }
static void dielectric_0(void) { dielectric(0, 1e-3); }
static void dielectric_1e_4(void) { dielectric(1e-4, 1e-3); }
static void dielectric_near_delta(void) { dielectric(0.0317, 5e-3); }
static void dielectric_1(void) { dielectric(1, 2e-3); }

/* Grazing views: 89.5 degrees from the normal through a 0.02-degree view
 * (the plane is met 115 m out), where wo.z is 0.0087 and Fresnel and
 * GGX shadowing change fastest; the same answers, no NaN. The view spans
 * +-0.01 degrees, over which the smooth answers change by 2e-4 of
 * themselves at most (Schlick's slope 5 (1 - cos)^4 sin is 4.8 per rad
 * there, times 1.7e-4 rad, against F ~ 0.96), evenly to first order. */
static void grazing(void (*fn)(double, double), double rough, double tol)
{
	THETA = 89.5 * PI / 180;
	VFOV = 0.02;
	fn(rough, tol);
	THETA = 60.0 * PI / 180;
	VFOV = 0.5;
}

static void grazing_conductor_0(void) { grazing(conductor, 0, 2e-4); }
static void grazing_conductor_1(void) { grazing(conductor, 1, 2e-3); }
static void grazing_dielectric_0(void) { grazing(dielectric, 0, 1e-3); }
static void grazing_dielectric_1(void) { grazing(dielectric, 1, 2e-3); }

int main(void)
{
	RUN(conductor_0);
	RUN(conductor_1e_4);
	RUN(conductor_near_delta);
	RUN(conductor_1);
	RUN(dielectric_0);
	RUN(dielectric_1e_4);
	RUN(dielectric_near_delta);
	RUN(dielectric_1);
	RUN(grazing_conductor_0);
	RUN(grazing_conductor_1);
	RUN(grazing_dielectric_0);
	RUN(grazing_dielectric_1);
	TEST_MAIN_END();
}
