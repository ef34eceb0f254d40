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
		if (rd_sphrect_init(&sr, p, l->p, l->e1, l->e2)) {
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
		if (rd_sphrect_init(&sr, p, l->p, l->e1, l->e2))
			return pick / sr.solid_angle;
	}
	return pick * area_pdf(l, p, q);
}
