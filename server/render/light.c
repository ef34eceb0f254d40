/* Area-light sampling and pdfs. render/ */
#include "light.h"

#include "render/sample.h"
#include "render/lighttree.h"
#include "scene/envmap.h"
#include "render/sphrect.h"
#include "render/surface.h"
#include "core/cpu.h"

#include <string.h>

/* Solid-angle pdf of area sampling, d^2 / (|cos at the light| * area), for
 * d = q - p with d2 = |d|^2 and dist = sqrtf(d2). */
static float area_pdf_d(const struct rd_light *l, rd_vec3 d, float d2, float dist)
{
	float c = fabsf(rd_v3_dot(l->n, d)) / dist;
	if (!(c > 1e-7f) || !(d2 > 0))
		return 0;
	return d2 / (c * l->area);
}

static float area_pdf(const struct rd_light *l, rd_vec3 p, rd_vec3 q)
{
	rd_vec3 d = rd_v3_sub(q, p);
	float d2 = rd_v3_dot(d, d);
	return area_pdf_d(l, d, d2, sqrtf(d2));
}

/* Rectangles are sampled by solid angle where that pays: when the light
 * subtends more than about 0.1 sr (estimated from its centre). Below that,
 * uniform area sampling has nearly the same variance — on builtin:cornell
 * area sampling everywhere gave 3 % more variance per sample but 25-40 %
 * less time per sample than solid-angle sampling everywhere (rd_light_sample
 * cost 300 ns with the double-precision spherical rectangle). The choice is
 * a function of (light, p) alone, so rd_light_pdf makes the same one. */
#define RD_LIGHT_SOLID_ANGLE_MIN 0.1f

/* noinline: one copy of the test for the sampler and rd_light_pdf, so an
 * fma contracted in one and not the other cannot split them at 0.1 */
static __attribute__((noinline)) int by_solid_angle(const struct rd_light *l, rd_vec3 p)
{
	rd_vec3 d = rd_v3_sub(l->c, p);
	float d2 = rd_v3_dot(d, d);
	return l->area * fabsf(rd_v3_dot(d, l->n)) > RD_LIGHT_SOLID_ANGLE_MIN * d2 * sqrtf(d2);
}

/* A rectangle's frame (scene.h): the one the scene built, or, where an
 * edit has changed e1 or e2 since (an object transform), the same frame
 * made now into *tmp. Either way the same bits, so the sampler and
 * rd_light_pdf see one solid angle. */
static const struct rd_light_frame *rect_frame(const struct rd_light *l,
					       struct rd_light_frame *tmp)
{
	if (memcmp(&l->frame.e1, &l->e1, sizeof(rd_vec3)) == 0 &&
	    memcmp(&l->frame.e2, &l->e2, sizeof(rd_vec3)) == 0)
		return &l->frame;
	rd_scene_light_frame_init(tmp, l->e1, l->e2);
	return tmp;
}

/* Whether p sees the emitting side of l. */
static int faces(const struct rd_light *l, rd_vec3 p)
{
	return l->two_sided || rd_v3_dot(rd_v3_sub(p, l->p), l->n) > 0;
}

/* A direction uniformly in the cone around axis (unit) whose half-angle
 * has 1 - cos = omc (given directly: small cones lose every digit in
 * 1 - cos computed from a float cosine). */
static rd_vec3 sample_cone(rd_vec3 axis, float omc, float u1, float u2)
{
	float m = u1 * omc; /* 1 - cos of the sampled direction */
	float c = 1.0f - m;
	float sn = sqrtf(rd_maxf(m * (2.0f - m), 0.0f)), phi = 6.28318531f * u2;
	rd_vec3 t, b;
	rd_v3_basis(axis, &t, &b);
	return rd_v3_add(rd_v3_add(rd_v3_scale(t, sn * cosf(phi)), rd_v3_scale(b, sn * sinf(phi))),
			 rd_v3_scale(axis, c));
}

/* The solid angle of a cone: 2 pi (1 - cos). */
static float cone_solid_angle(float omc)
{
	return 6.28318531f * omc;
}

/* The spot cone's smooth falloff (smoothstep between the two cosines). */
static float spot_falloff(const struct rd_light *l, float cos_a)
{
	if (cos_a >= l->cos_inner)
		return 1.0f;
	if (cos_a <= l->cos_outer)
		return 0.0f;
	float t = (cos_a - l->cos_outer) / (l->cos_inner - l->cos_outer);
	return t * t * (3.0f - 2.0f * t);
}

/* Point, spot, sphere and sun lights. */
static int sample_analytic(const struct rd_light *l, rd_vec3 p, float u1, float u2,
			   struct rd_light_sample *out)
{
	rd_vec3 d = rd_v3_sub(l->p, p);
	float d2 = rd_v3_dot(d, d), dist = sqrtf(d2);

	switch (l->kind) {
	case RD_LIGHT_POINT:
	case RD_LIGHT_SPOT: {
		if (!(d2 > 0))
			return 0;
		float fall = 1.0f;
		out->wi = rd_v3_scale(d, 1.0f / dist);
		if (l->kind == RD_LIGHT_SPOT)
			fall = spot_falloff(l, -rd_v3_dot(out->wi, l->n));
		if (!(fall > 0))
			return 0;
		/* intensity / d^2 is the illuminance it gives: with pdf 1 the
		 * estimator f cos E is exact for a delta light */
		out->radiance = rd_v3_scale(l->radiance, fall / d2);
		out->point = l->p;
		out->dist = dist;
		out->pdf = 1.0f;
		out->delta = 1;
		return 1;
	}
	case RD_LIGHT_SPHERE: {
		float r2 = l->radius * l->radius;
		if (!(d2 > r2 * 1.0001f))
			return 0; /* inside the sphere */
		/* sin^2 of the cone is r^2 / d^2, so 1 - cos = s2 / (1 + cos) */
		float s2 = r2 / d2, omc = s2 / (1.0f + sqrtf(1.0f - s2));
		rd_vec3 axis = rd_v3_scale(d, 1.0f / dist);
		out->wi = sample_cone(axis, omc, u1, u2);
		/* distance to the sphere along wi */
		float b = rd_v3_dot(out->wi, d), disc = b * b - (d2 - r2);
		out->dist = b - sqrtf(rd_maxf(disc, 0.0f));
		out->point = rd_v3_add(p, rd_v3_scale(out->wi, out->dist));
		out->radiance = l->radiance;
		out->pdf = 1.0f / cone_solid_angle(omc);
		out->delta = 1; /* rays cannot hit it: no MIS partner */
		return out->dist > 0 && isfinite(out->pdf);
	}
	case RD_LIGHT_ENV:
		return 0; /* handled by the caller, which has the scene */
	case RD_LIGHT_SUN:
		out->wi = sample_cone(l->n, l->sun_omc, u1, u2);
		out->dist = INFINITY;
		out->point = rd_v3_add(p, rd_v3_scale(out->wi, 1e30f));
		out->radiance = l->radiance;
		out->pdf = 1.0f / cone_solid_angle(l->sun_omc);
		out->delta = 0; /* rays that leave the scene inside the cone see it */
		return 1;
	default:
		return 0;
	}
}

/* The probability of choosing light i from p: by the tree when there is
 * one, else by power. */
static float pick_pdf_of(const struct rd_scene *s, const struct rd_lighttree *tree, rd_vec3 p,
			 size_t i)
{
	return tree ? rd_lighttree_pdf(tree, p, rd_v3(0, 0, 0), i) : rd_scene_light_pick_pdf(s, i);
}

rd_vec3 rd_light_sun_radiance(const struct rd_scene *s, const struct rd_lighttree *tree,
			      rd_vec3 p, rd_vec3 dir, float *pdf)
{
	rd_vec3 sum = rd_v3(0, 0, 0);
	*pdf = 0;
	if (s->env) {
		float pe;
		sum = rd_envmap_eval(s->env, dir, &pe);
		if (s->env_light >= 0)
			*pdf += pe * pick_pdf_of(s, tree, p, (size_t)s->env_light);
	}
	for (size_t k = 0; k < s->nsuns; k++) {
		const struct rd_light *l = &s->lights[s->sun_index[k]];
		/* 1 - cos of the angle to the sun as |dir - n|^2 / 2, which keeps
		 * its digits near the sun where 1 - dot would not */
		rd_vec3 dd = rd_v3_sub(dir, l->n);
		if (0.5f * rd_v3_dot(dd, dd) <= l->sun_omc) {
			sum = rd_v3_add(sum, l->radiance);
			*pdf += pick_pdf_of(s, tree, p, s->sun_index[k]) / cone_solid_angle(l->sun_omc);
		}
	}
	return sum;
}

/* Whether every direction sample_cone draws in sun l's cone lies below
 * the plane of unit normal n by more than 1e-3 (its dot with n < -1e-3):
 * a direction is c axis + sn (cos phi t + sin phi b) with c >= 1 - omc
 * and sn <= sqrt(2 omc), so its dot with n is at most
 * (1 - omc) (axis . n) + sqrt(2 omc) when axis . n < 0 (omc < 1, the
 * scene's bound). The margin is thousands of times the rounding of the
 * sampler's float frame and of a caller's dot product. */
static inline int sun_below(const struct rd_light *l, rd_vec3 n)
{
	float omc = l->sun_omc;
	return rd_v3_dot(l->n, n) * (1.0f - omc) + sqrtf(2.0f * omc) < -1e-3f;
}

/* rd_light_sample's end for an area light: the distance to q, the pdf
 * (by area where area, else the given one) and the sample. */
static inline int sample_tail(const struct rd_light *l, rd_vec3 p, rd_vec3 q, rd_vec3 radiance,
			      float pdf, int area, float pick_pdf, struct rd_light_sample *out)
{
	rd_vec3 d = rd_v3_sub(q, p);
	float d2 = rd_v3_dot(d, d);
	out->dist = sqrtf(d2);
	if (area)
		pdf = area_pdf_d(l, d, d2, out->dist);
	if (!(pdf > 0) || !isfinite(pdf) || !(out->dist > 0))
		return 0;
	out->point = q;
	out->wi = rd_v3_scale(d, 1.0f / out->dist);
	out->radiance = radiance;
	out->pdf = pdf * pick_pdf;
	return 1;
}

/* What sample_head returns for a rectangle that it leaves to the solid-angle
 * sampler (rd_sphrect_fast_sample, or four lanes of it) and rect_tail. */
#define SAMPLE_SPHRECT 2

/* rd_light_sample but for the solid-angle rectangle sampler: returns its
 * value (0 or 1) and out as it leaves it; or, for a rectangle that
 * by_solid_angle sends there, SAMPLE_SPHRECT with *lp the light and
 * *pick_out its choice's probability (out->delta written). Inlined into
 * rd_light_sample (which so runs what it ran as one function: 682
 * instructions a sample in callgrind, 684 before) and into the lanes:
 * the two copies agree to the bit where nothing contracts to an fma, the
 * default build, as render/sphrect.h's lanes do. */
static inline __attribute__((always_inline)) int
sample_head(const struct rd_scene *s, const struct rd_lighttree *tree, rd_vec3 p,
	    const rd_vec3 *above, float u_pick, float u1, float u2, struct rd_light_sample *out,
	    const struct rd_light **lp, float *pick_out)
{
	float pick_pdf;
	size_t i;
	const struct rd_light *l;
	rd_vec3 q, radiance;

	if (s->nlights == 0)
		return 0;
	if (tree) {
		i = rd_lighttree_pick(tree, p, rd_v3(0, 0, 0), u_pick, &pick_pdf);
		if (i >= s->nlights)
			return 0;
	} else {
		i = rd_scene_pick_light(s, u_pick, &pick_pdf);
	}
	l = &s->lights[i];
	if (!(pick_pdf > 0))
		return 0;
	out->delta = 0;
	if (l->kind == RD_LIGHT_ENV) {
		float pe;
		out->radiance = rd_envmap_sample(s->env, u1, u2, &out->wi, &pe);
		if (!(pe > 0) || !(rd_v3_maxc(out->radiance) > 0))
			return 0;
		out->pdf = pe * pick_pdf;
		out->dist = INFINITY;
		out->point = rd_v3_add(p, rd_v3_scale(out->wi, 1e30f));
		return 1;
	}
	if (l->kind >= RD_LIGHT_POINT) {
		if (above && l->kind == RD_LIGHT_SUN && sun_below(l, *above))
			return 0;
		if (!sample_analytic(l, p, u1, u2, out))
			return 0;
		out->pdf *= pick_pdf;
		return 1;
	}
	if (!faces(l, p))
		return 0;
	radiance = l->radiance;
	if (l->kind == RD_LIGHT_RECT) {
		if (by_solid_angle(l, p)) {
			*lp = l;
			*pick_out = pick_pdf;
			return SAMPLE_SPHRECT;
		}
		q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, u1), rd_v3_scale(l->e2, u2)));
	} else {
		float b0, b1;
		rd_sample_uniform_triangle(u1, u2, &b0, &b1);
		q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, b0), rd_v3_scale(l->e2, b1)));
		/* p = v0, e1 = v1 - v0, e2 = v2 - v0: b0, b1 are Embree's u, v */
		if (l->textured)
			radiance = rd_surface_emission(s, l->tri, b0, b1);
	}
	return sample_tail(l, p, q, radiance, 0.0f, 1, pick_pdf, out);
}

/* The end of rd_light_sample for a rectangle that sample_head left to the
 * solid-angle sampler, given what rd_sphrect_fast_sample returned (ok)
 * and wrote (st, tt, sa): that point, or by area where it declined. */
static inline __attribute__((always_inline)) int
rect_tail(const struct rd_light *l, rd_vec3 p, float u1, float u2, int ok, float st, float tt,
	  float sa, float pick_pdf, struct rd_light_sample *out)
{
	rd_vec3 q;

	if (ok) {
		q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, st), rd_v3_scale(l->e2, tt)));
		return sample_tail(l, p, q, l->radiance, 1.0f / sa, 0, pick_pdf, out);
	}
	q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, u1), rd_v3_scale(l->e2, u2)));
	return sample_tail(l, p, q, l->radiance, 0.0f, 1, pick_pdf, out);
}

int rd_light_sample(const struct rd_scene *s, const struct rd_lighttree *tree, rd_vec3 p,
		    float u_pick, float u1, float u2, struct rd_light_sample *out)
{
	const struct rd_light *l;
	struct rd_light_frame tmp;
	float pick_pdf, st, tt, sa;
	int r = sample_head(s, tree, p, NULL, u_pick, u1, u2, out, &l, &pick_pdf), ok;

	if (r != SAMPLE_SPHRECT)
		return r;
	ok = rd_sphrect_fast_sample(rect_frame(l, &tmp), p, l->p, u1, u2, &st, &tt, &sa);
	return rect_tail(l, p, u1, u2, ok, st, tt, sa, pick_pdf, out);
}

/* rd_light_sample with the sun test: the general kernel's */
int rd_light_sample_above(const struct rd_scene *s, const struct rd_lighttree *tree, rd_vec3 p,
			  rd_vec3 n, float u_pick, float u1, float u2, struct rd_light_sample *out)
{
	const struct rd_light *l;
	struct rd_light_frame tmp;
	float pick_pdf, st, tt, sa;
	int r = sample_head(s, tree, p, &n, u_pick, u1, u2, out, &l, &pick_pdf), ok;

	if (r != SAMPLE_SPHRECT)
		return r;
	ok = rd_sphrect_fast_sample(rect_frame(l, &tmp), p, l->p, u1, u2, &st, &tt, &sa);
	return rect_tail(l, p, u1, u2, ok, st, tt, sa, pick_pdf, out);
}

int rd_light_sample_lanes(const struct rd_scene *s, const struct rd_lighttree *tree,
			  const float *px, const float *py, const float *pz, const float *u_pick,
			  const float *u1, const float *u2, unsigned lanes,
			  struct rd_light_sample out[8])
{
	return rd_light_sample_lanes_above(s, tree, px, py, pz, NULL, NULL, NULL, 0, u_pick, u1,
					   u2, lanes, out);
}

int rd_light_sample_lanes_above(const struct rd_scene *s, const struct rd_lighttree *tree,
				const float *px, const float *py, const float *pz, const float *nx,
				const float *ny, const float *nz, unsigned above,
				const float *u_pick, const float *u1, const float *u2,
				unsigned lanes, struct rd_light_sample out[8])
{
	const struct rd_light *rl[8];
	float pick[8];
	int todo[8], n = 0;
	unsigned ok = 0;

	lanes &= 0xffu;
	if (!rd_cpu_has_avx2()) {
		for (unsigned e = lanes; e; e &= e - 1) {
			int k = __builtin_ctz(e);
			rd_vec3 p = rd_v3(px[k], py[k], pz[k]);
			if ((above >> k) & 1u
				? rd_light_sample_above(s, tree, p, rd_v3(nx[k], ny[k], nz[k]),
							u_pick[k], u1[k], u2[k], &out[k])
				: rd_light_sample(s, tree, p, u_pick[k], u1[k], u2[k], &out[k]))
				ok |= 1u << k;
		}
		return (int)ok;
	}

	/* Each lane's pick and whatever it needs but the solid-angle sampler */
	for (unsigned e = lanes; e; e &= e - 1) {
		int k = __builtin_ctz(e);
		rd_vec3 ng = (above >> k) & 1u ? rd_v3(nx[k], ny[k], nz[k]) : rd_v3(0, 0, 0);
		int r = sample_head(s, tree, rd_v3(px[k], py[k], pz[k]), (above >> k) & 1u ? &ng : NULL,
				    u_pick[k], u1[k], u2[k], &out[k], &rl[k], &pick[k]);
		if (r == SAMPLE_SPHRECT)
			todo[n++] = k;
		else if (r)
			ok |= 1u << k;
	}

	/* The rectangles' samplers four lanes at a time; each lane's frame
	 * as rect_frame gives it (a stale one rebuilt into its own tmp) */
	for (int g = 0; g < n; g += 4) {
		struct rd_sphrect_lanes in;
		struct rd_light_frame tmp[4];
		float st[4], tt[4], sa[4];
		int m = n - g < 4 ? n - g : 4;
		unsigned got;

		for (int j = 0; j < 4; j++) {
			/* lanes past m: a copy of the first (not asked, but read) */
			int k = todo[g + (j < m ? j : 0)];
			const struct rd_light *l = rl[k];
			in.f[j] = j < m ? rect_frame(l, &tmp[j]) : in.f[0];
			in.ox[j] = px[k], in.oy[j] = py[k], in.oz[j] = pz[k];
			in.cx[j] = l->p.x, in.cy[j] = l->p.y, in.cz[j] = l->p.z;
			in.u[j] = u1[k], in.v[j] = u2[k];
		}
		got = rd_sphrect_fast_sample4(&in, (1u << m) - 1, st, tt, sa);
		for (int j = 0; j < m; j++) {
			int k = todo[g + j], hit = (int)((got >> j) & 1u);
			if (rect_tail(rl[k], rd_v3(px[k], py[k], pz[k]), u1[k], u2[k], hit, st[j],
				      tt[j], sa[j], pick[k], &out[k]))
				ok |= 1u << k;
		}
	}
	return (int)ok;
}

float rd_light_pdf(const struct rd_scene *s, const struct rd_lighttree *tree, size_t light,
		   rd_vec3 p, rd_vec3 q)
{
	const struct rd_light *l = &s->lights[light];

	if (l->kind >= RD_LIGHT_POINT)
		return 0; /* never hit as geometry (suns: rd_light_sun_radiance) */
	if (!faces(l, p))
		return 0;
	float pick = pick_pdf_of(s, tree, p, light);
	if (l->kind == RD_LIGHT_RECT && by_solid_angle(l, p)) {
		/* bit-identical to the solid angle rd_light_sample's sampler
		 * used, and rounded as its pdf is: (1 / sa) * pick */
		struct rd_light_frame tmp;
		float sa = rd_sphrect_fast_solid_angle(rect_frame(l, &tmp), p, l->p);
		if (sa > 0)
			return 1.0f / sa * pick;
	}
	return pick * area_pdf(l, p, q);
}

int rd_light_powers_uneven(const struct rd_scene *s)
{
	double total = 0;
	for (size_t i = 0; i < s->nlights; i++)
		total += s->lights[i].power;
	for (size_t i = 0; i < s->nlights; i++)
		if (!(s->lights[i].power >= RD_LIGHT_TREE_SHARE * total))
			return 1;
	return 0;
}
