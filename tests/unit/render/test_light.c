/* The area-light sampler of next-event estimation (light choice by power,
 * then solid angle or area sampling) against rd_light_pdf, the pdf MIS uses
 * for directions that hit a light: chi-square tests over the sphere of
 * directions, Bonferroni over the tests of this file for a suite
 * false-failure rate of 1e-3. */
#include "../test.h"

#include <math.h>
#include <string.h>

#include "core/rng.h"
#include "lib_chisq.h"
#include "render/light.h"
#include "scene/scene.h"

#define NTESTS 5

/* A one-sided rectangle facing -y (0.5 x 0.5, y = 1) and a two-sided
 * triangle beside it, of different radiance so the choice by power is
 * uneven (the rectangle gets 4/5 of the picks). */
static const char scene_json[] =
	"{\"camera\":{\"origin\":[0,0,-3],\"target\":[0,0,0],\"vfov_deg\":40},"
	"\"materials\":{\"w\":{\"type\":\"lambert\"}},"
	"\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,-5,0],[1,-5,0],[0,-5,1]]]}],"
	"\"lights\":[{\"type\":\"quad\",\"radiance\":[4,4,4],"
	"\"quad\":[[-0.6,1,-0.25],[-0.1,1,-0.25],[-0.1,1,0.25],[-0.6,1,0.25]]},"
	"{\"type\":\"triangle\",\"radiance\":[2,2,2],\"two_sided\":true,"
	"\"triangle\":[[0.1,1,-0.25],[0.6,1,-0.25],[0.1,1,0.25]]}]}";

struct ctx {
	const struct rd_scene *s;
	rd_vec3 p;
	struct rd_pcg32 pick;
};

static rd_vec3 sample(void *c_, float u1, float u2, float *pdf_out, int *valid)
{
	struct ctx *c = c_;
	struct rd_light_sample ls;
	if (!rd_light_sample(c->s, NULL, c->p, rd_pcg32_unit(&c->pick), u1, u2, &ls)) {
		*valid = 0;
		return rd_v3(0, 0, 1);
	}
	*pdf_out = ls.pdf;
	return ls.wi;
}

/* Ray-polygon hit of a light (rect: 2 triangles), returning the point. */
static int hit_triangle(rd_vec3 o, rd_vec3 d, rd_vec3 a, rd_vec3 e1, rd_vec3 e2, rd_vec3 *q)
{
	rd_vec3 pv = rd_v3_cross(d, e2);
	float det = rd_v3_dot(e1, pv);
	if (fabsf(det) < 1e-12f)
		return 0;
	rd_vec3 tv = rd_v3_sub(o, a);
	float u = rd_v3_dot(tv, pv) / det;
	rd_vec3 qv = rd_v3_cross(tv, e1);
	float v = rd_v3_dot(d, qv) / det, t = rd_v3_dot(e2, qv) / det;
	if (u < 0 || v < 0 || u + v > 1 || t <= 0)
		return 0;
	*q = rd_v3_add(o, rd_v3_scale(d, t));
	return 1;
}

static double pdf(void *c_, rd_vec3 d)
{
	struct ctx *c = c_;
	double sum = 0;
	for (size_t i = 0; i < c->s->nlights; i++) {
		const struct rd_light *l = &c->s->lights[i];
		rd_vec3 q;
		int hit = hit_triangle(c->p, d, l->p, l->e1, l->e2, &q);
		if (!hit && l->kind == RD_LIGHT_RECT)
			hit = hit_triangle(c->p, d, rd_v3_add(l->p, rd_v3_add(l->e1, l->e2)),
					   rd_v3_neg(l->e1), rd_v3_neg(l->e2), &q);
		if (hit)
			sum += rd_light_pdf(c->s, NULL, i, c->p, q);
	}
	return sum;
}

static struct rd_scene *scene;

static void run(rd_vec3 p, int cap, double expect_integral)
{
	struct ctx c = {scene, p, {0, 0}};
	struct rd_chisq_opts o = {0};
	struct rd_chisq_result r;
	char rep[256];
	rd_pcg32_seed(&c.pick, 42, 7);
	if (cap) {
		o.cap = 1;
		o.axis = rd_v3_norm(rd_v3_sub(rd_v3(0, 1, 0), p));
		o.cap_cos = 0.995;
	}
	double pv = rd_chisq_sphere(400000, sample, pdf, &c, 11, &o, &r, rep, sizeof(rep));
	printf("  p = (%g, %g, %g): p-value %.3g, pdf integral %.5f, %s\n", p.x, p.y, p.z, pv,
	       r.pdf_integral, rep);
	CHECK(pv > rd_chisq_alpha(NTESTS));
	CHECK(r.n_pdf_mismatch == 0);
	CHECK_NEAR(r.pdf_integral, expect_integral, 2e-3);
}

/* Near the rectangle (about 1 sr: sampled by solid angle) */
static void near_lights(void) { run(rd_v3(-0.3f, 0.6f, 0.05f), 0, 1.0); }
/* Far below (well under 0.1 sr: both by area) */
static void far_lights(void) { run(rd_v3(0.1f, -6.0f, 0.3f), 1, 1.0); }
/* Off to the side, near the triangle */
static void off_axis(void) { run(rd_v3(0.9f, 0.7f, -0.4f), 0, 1.0); }
/* Above the one-sided rectangle: only the triangle can be gathered, so the
 * valid samples are the triangle's share of the picks */
static void behind_one_sided(void)
{
	float tri = rd_scene_light_pick_pdf(scene, 1);
	run(rd_v3(-0.35f, 1.4f, 0.0f), 0, tri);
}

static void pick_by_power(void)
{
	/* power = area * luminance * pi * sides: rect 0.25*4*1, triangle 0.125*2*2 */
	CHECK_NEAR(rd_scene_light_pick_pdf(scene, 0), 1.0 / 1.5, 1e-6);
	CHECK_NEAR(rd_scene_light_pick_pdf(scene, 1), 0.5 / 1.5, 1e-6);
	float pp;
	CHECK(rd_scene_pick_light(scene, 0.0f, &pp) == 0);
	CHECK(rd_scene_pick_light(scene, 0.66f, &pp) == 0);
	CHECK(rd_scene_pick_light(scene, 0.67f, &pp) == 1);
	CHECK(rd_scene_pick_light(scene, 0.9999999f, &pp) == 1);
}

/* A deliberately wrong pdf (area sampling claimed where solid angle is
 * used, or vice versa) must be rejected: halve the pdf of the triangle. */
static double wrong_pdf(void *c_, rd_vec3 d)
{
	struct ctx *c = c_;
	rd_vec3 q;
	const struct rd_light *l = &c->s->lights[1];
	double p = pdf(c_, d);
	if (hit_triangle(c->p, d, l->p, l->e1, l->e2, &q))
		p *= 0.7;
	return p;
}

static void wrong_pdf_rejected(void)
{
	struct ctx c = {scene, rd_v3(0.9f, 0.7f, -0.4f), {0, 0}};
	rd_pcg32_seed(&c.pick, 42, 7);
	double pv = rd_chisq_sphere(400000, sample, wrong_pdf, &c, 11, NULL, NULL, NULL, 0);
	printf("  wrong pdf: p-value %.3g\n", pv);
	CHECK(pv < 1e-9);
}

/* rd_light_sample_above against rd_light_sample with a wide sun (40
 * degrees, where a bound that forgot the cone's width would skip
 * directions above the plane): over planes of every tilt, a sample it
 * gives is rd_light_sample's to the bit, and a sun it declines is one
 * whose sample lies below the plane. */
static const char sun_json[] =
	"{\"camera\":{\"origin\":[0,0,-3],\"target\":[0,0,0],\"vfov_deg\":40},"
	"\"materials\":{\"w\":{\"type\":\"lambert\"}},"
	"\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,-5,0],[1,-5,0],[0,-5,1]]]}],"
	"\"lights\":[{\"type\":\"sun\",\"direction\":[0.3,1,0.15],\"illuminance_lux\":1000,"
	"\"angular_diameter_deg\":40}]}";

static void sun_above(void)
{
	struct rd_scene *sc;
	struct rd_error err;
	if (rd_scene_parse_json(sun_json, sizeof(sun_json) - 1, "sun.json", &sc, &err)) {
		printf("  %s\n", err.msg);
		CHECK(0);
		return;
	}
	struct rd_pcg32 g;
	rd_pcg32_seed(&g, 5, 9);
	int declined = 0, near_edge = 0;
	rd_vec3 p = rd_v3(0.2f, 0.1f, -0.3f);
	for (int k = 0; k < 200000; k++) {
		float z = 2 * rd_pcg32_unit(&g) - 1, a = 6.2831853f * rd_pcg32_unit(&g);
		float r = sqrtf(1 - z * z);
		rd_vec3 n = rd_v3(r * cosf(a), r * sinf(a), z);
		float up = rd_pcg32_unit(&g), u1 = rd_pcg32_unit(&g), u2 = rd_pcg32_unit(&g);
		struct rd_light_sample a1, a2;
		memset(&a1, 0, sizeof(a1));
		memset(&a2, 0, sizeof(a2));
		int r1 = rd_light_sample(sc, NULL, p, up, u1, u2, &a1);
		int r2 = rd_light_sample_above(sc, NULL, p, n, up, u1, u2, &a2);
		if (r2) {
			CHECK(r1 == 1 && memcmp(&a1, &a2, sizeof(a1)) == 0);
		} else if (r1) {
			declined++;
			float d = rd_v3_dot(a1.wi, n);
			CHECK(d < -1e-3f);
			near_edge += d > -0.05f;
		}
	}
	printf("  declined %d of 200000, %d within 0.05 of the plane\n", declined, near_edge);
	CHECK(declined > 20000);
	CHECK(near_edge > 0);
	rd_scene_destroy(sc);
}

int main(void)
{
	struct rd_error err;
	if (rd_scene_parse_json(scene_json, sizeof(scene_json) - 1, "lights.json", &scene, &err)) {
		printf("  %s\n", err.msg);
		return 1;
	}
	RUN(pick_by_power);
	RUN(near_lights);
	RUN(far_lights);
	RUN(off_axis);
	RUN(behind_one_sided);
	RUN(wrong_pdf_rejected);
	RUN(sun_above);
	rd_scene_destroy(scene);
	TEST_MAIN_END();
}
