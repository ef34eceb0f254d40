/* Area-light sampling and pdfs. render/ */
#include "light.h"

#include "render/sample.h"
#include "render/sphrect.h"

/* Solid-angle pdf of area sampling: d^2 / (|cos at the light| * area). */
static float area_pdf(const struct rd_light *l, rd_vec3 p, rd_vec3 q)
{
	rd_vec3 d = rd_v3_sub(q, p);
	float d2 = rd_v3_dot(d, d);
	float c = fabsf(rd_v3_dot(l->n, d)) / sqrtf(d2);
	if (!(c > 1e-7f) || !(d2 > 0))
		return 0;
	return d2 / (c * l->area);
}

/* Rectangles are sampled by solid angle where that pays: when the light
 * subtends more than about 0.1 sr (estimated from its centre). Below that,
 * uniform area sampling has nearly the same variance — on builtin:cornell
 * area sampling everywhere gave 3 % more variance per sample but 25-40 %
 * less time per sample than solid-angle sampling everywhere (rd_light_sample
 * cost 300 ns with the double-precision spherical rectangle). The choice is
 * a function of (light, p) alone, so rd_light_pdf makes the same one. */
#define RD_LIGHT_SOLID_ANGLE_MIN 0.1f

static int by_solid_angle(const struct rd_light *l, rd_vec3 p)
{
	rd_vec3 d = rd_v3_sub(l->c, p);
	float d2 = rd_v3_dot(d, d);
	return l->area * fabsf(rd_v3_dot(d, l->n)) > RD_LIGHT_SOLID_ANGLE_MIN * d2 * sqrtf(d2);
}

/* Whether p sees the emitting side of l. */
static int faces(const struct rd_light *l, rd_vec3 p)
{
	return l->two_sided || rd_v3_dot(rd_v3_sub(p, l->p), l->n) > 0;
}

int rd_light_sample(const struct rd_scene *s, rd_vec3 p, float u_pick, float u1, float u2,
		    struct rd_light_sample *out)
{
	float pick_pdf, pdf;
	size_t i;
	const struct rd_light *l;
	rd_vec3 q, d;

	if (s->nlights == 0)
		return 0;
	i = rd_scene_pick_light(s, u_pick, &pick_pdf);
	l = &s->lights[i];
	if (!(pick_pdf > 0) || !faces(l, p))
		return 0;
	if (l->kind == RD_LIGHT_RECT) {
		struct rd_sphrect sr;
		if (by_solid_angle(l, p) && rd_sphrect_init(&sr, p, l->p, l->e1, l->e2)) {
			q = rd_sphrect_sample(&sr, u1, u2);
			pdf = 1.0f / sr.solid_angle;
		} else {
			q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, u1), rd_v3_scale(l->e2, u2)));
			pdf = area_pdf(l, p, q);
		}
	} else {
		float b0, b1;
		rd_sample_uniform_triangle(u1, u2, &b0, &b1);
		q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, b0), rd_v3_scale(l->e2, b1)));
		pdf = area_pdf(l, p, q);
	}
	d = rd_v3_sub(q, p);
	out->dist = rd_v3_len(d);
	if (!(pdf > 0) || !isfinite(pdf) || !(out->dist > 0))
		return 0;
	out->point = q;
	out->wi = rd_v3_scale(d, 1.0f / out->dist);
	out->radiance = l->radiance;
	out->pdf = pdf * pick_pdf;
	return 1;
}

float rd_light_pdf(const struct rd_scene *s, size_t light, rd_vec3 p, rd_vec3 q)
{
	const struct rd_light *l = &s->lights[light];
	float pick = rd_scene_light_pick_pdf(s, light);

	if (!faces(l, p))
		return 0;
	if (l->kind == RD_LIGHT_RECT) {
		struct rd_sphrect sr;
		if (by_solid_angle(l, p) && rd_sphrect_init(&sr, p, l->p, l->e1, l->e2))
			return pick / sr.solid_angle;
	}
	return pick * area_pdf(l, p, q);
}
