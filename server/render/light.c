/* Area-light sampling and pdfs. render/ */
#include "light.h"
#include "lanes8.h"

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

/* The spot cone's smooth falloff towards unit direction wi (from the
 * point to the light): smoothstep between the two edges, in 1 - cos of
 * the angle from the axis, |wi + n|^2 / 2 (exact to float rounding near
 * the axis, where 1 - a float cosine keeps no digits). */
static float spot_falloff(const struct rd_light *l, rd_vec3 wi)
{
	rd_vec3 h = rd_v3_add(wi, l->n);
	float omc = 0.5f * rd_v3_dot(h, h);
	if (omc <= l->omc_inner)
		return omc < l->omc_outer ? 1.0f : 0.0f; /* a hard edge: inner = outer */
	if (omc >= l->omc_outer)
		return 0.0f;
	float t = (l->omc_outer - omc) / (l->omc_outer - l->omc_inner);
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
			fall = spot_falloff(l, out->wi);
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
sample_picked(const struct rd_scene *s, const struct rd_light *l, float pick_pdf, rd_vec3 p,
	      const rd_vec3 *above, float u1, float u2, struct rd_light_sample *out,
	      const struct rd_light **lp, float *pick_out);

static inline __attribute__((always_inline)) int
sample_head(const struct rd_scene *s, const struct rd_lighttree *tree, rd_vec3 p,
	    const rd_vec3 *above, float u_pick, float u1, float u2, struct rd_light_sample *out,
	    const struct rd_light **lp, float *pick_out)
{
	float pick_pdf;
	size_t i;
	const struct rd_light *l;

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
	return sample_picked(s, l, pick_pdf, p, above, u1, u2, out, lp, pick_out);
}

/* sample_head once light l is picked (with probability pick_pdf > 0) */
static inline __attribute__((always_inline)) int
sample_picked(const struct rd_scene *s, const struct rd_light *l, float pick_pdf, rd_vec3 p,
	      const rd_vec3 *above, float u1, float u2, struct rd_light_sample *out,
	      const struct rd_light **lp, float *pick_out)
{
	rd_vec3 q, radiance;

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

/* --- rd_light_sample8: rectangles eight lanes at a time (AVX2) --- */

/* The lanes run sample_head's and sample_tail's float operations in
 * their order (render/lanes8.h). */

/* One lane's sample, written into out's lane k */
static void lanes_put(struct rd_light_lanes *out, int k, const struct rd_light_sample *ls)
{
	out->point[0][k] = ls->point.x, out->point[1][k] = ls->point.y;
	out->point[2][k] = ls->point.z;
	out->wi[0][k] = ls->wi.x, out->wi[1][k] = ls->wi.y, out->wi[2][k] = ls->wi.z;
	out->dist[k] = ls->dist;
	out->radiance[0][k] = ls->radiance.x, out->radiance[1][k] = ls->radiance.y;
	out->radiance[2][k] = ls->radiance.z;
	out->pdf[k] = ls->pdf;
	out->delta[k] = ls->delta;
}

S8_TGT unsigned rd_light_sample8_avx2(const struct rd_scene *s, const struct rd_lighttree *tree,
				     const float *px, const float *py, const float *pz,
				     const float *nx, const float *ny, const float *nz,
				     unsigned above, const float *u_pick, const float *u1,
				     const float *u2, unsigned lanes, struct rd_light_lanes *out)
{
	const struct rd_light *rl[8];
	_Alignas(32) float pick[8];
	unsigned ok = 0, rect = 0;

	memset(out, 0, sizeof(*out));
	lanes &= 0xffu;
	if (s->nlights == 0)
		return 0;
	/* Each lane's pick (one light by power: the same for every u);
	 * lights other than rectangles lane by lane */
	float pdf1 = 0;
	int single = !tree && s->nlights == 1;
	if (single)
		(void)rd_scene_pick_light(s, 0.0f, &pdf1);
	for (unsigned e = lanes; e; e &= e - 1) {
		int k = __builtin_ctz(e);
		rd_vec3 p = rd_v3(px[k], py[k], pz[k]);
		float pick_pdf;
		size_t i;
		if (single) {
			i = 0;
			pick_pdf = pdf1;
		} else if (tree) {
			i = rd_lighttree_pick(tree, p, rd_v3(0, 0, 0), u_pick[k], &pick_pdf);
			if (i >= s->nlights)
				continue;
		} else {
			i = rd_scene_pick_light(s, u_pick[k], &pick_pdf);
		}
		const struct rd_light *l = &s->lights[i];
		if (!(pick_pdf > 0))
			continue;
		if (l->kind == RD_LIGHT_RECT) {
			rl[k] = l;
			pick[k] = pick_pdf;
			rect |= 1u << k;
			continue;
		}
		struct rd_light_sample ls;
		const struct rd_light *lp;
		float pk;
		rd_vec3 ng = (above >> k) & 1u ? rd_v3(nx[k], ny[k], nz[k]) : rd_v3(0, 0, 0);
		memset(&ls, 0, sizeof(ls));
		if (sample_picked(s, l, pick_pdf, p, (above >> k) & 1u ? &ng : NULL, u1[k], u2[k],
				  &ls, &lp, &pk) == 1) {
			lanes_put(out, k, &ls);
			ok |= 1u << k;
		}
	}
	if (!rect)
		return ok;

	/* The rectangles' fields in lanes: one light for all (splat) or each
	 * its own; lanes not in rect read the first rectangle's */
	int first = __builtin_ctz(rect), same = 1;
	for (unsigned e = rect; e; e &= e - 1)
		same &= rl[__builtin_ctz(e)] == rl[first];
	for (int k = 0; k < 8; k++)
		if (!((rect >> k) & 1u)) {
			rl[k] = rl[first];
			pick[k] = 1.0f;
		}
	s8f lpx, lpy, lpz, lnx, lny, lnz, lcx, lcy, lcz, e1x, e1y, e1z, e2x, e2y, e2z, area;
	s8i two;
	if (same) {
		const struct rd_light *l = rl[first];
		lpx = _mm256_set1_ps(l->p.x), lpy = _mm256_set1_ps(l->p.y);
		lpz = _mm256_set1_ps(l->p.z);
		lnx = _mm256_set1_ps(l->n.x), lny = _mm256_set1_ps(l->n.y);
		lnz = _mm256_set1_ps(l->n.z);
		lcx = _mm256_set1_ps(l->c.x), lcy = _mm256_set1_ps(l->c.y);
		lcz = _mm256_set1_ps(l->c.z);
		e1x = _mm256_set1_ps(l->e1.x), e1y = _mm256_set1_ps(l->e1.y);
		e1z = _mm256_set1_ps(l->e1.z);
		e2x = _mm256_set1_ps(l->e2.x), e2y = _mm256_set1_ps(l->e2.y);
		e2z = _mm256_set1_ps(l->e2.z);
		area = _mm256_set1_ps(l->area);
		two = (s8i){0} - (l->two_sided != 0);
	} else {
		_Alignas(32) float f[17][8];
		for (int k = 0; k < 8; k++) {
			const struct rd_light *l = rl[k];
			f[0][k] = l->p.x, f[1][k] = l->p.y, f[2][k] = l->p.z;
			f[3][k] = l->n.x, f[4][k] = l->n.y, f[5][k] = l->n.z;
			f[6][k] = l->c.x, f[7][k] = l->c.y, f[8][k] = l->c.z;
			f[9][k] = l->e1.x, f[10][k] = l->e1.y, f[11][k] = l->e1.z;
			f[12][k] = l->e2.x, f[13][k] = l->e2.y, f[14][k] = l->e2.z;
			f[15][k] = l->area;
			f[16][k] = l->two_sided ? -1.0f : 0.0f;
		}
		lpx = s8_load(f[0]), lpy = s8_load(f[1]), lpz = s8_load(f[2]);
		lnx = s8_load(f[3]), lny = s8_load(f[4]), lnz = s8_load(f[5]);
		lcx = s8_load(f[6]), lcy = s8_load(f[7]), lcz = s8_load(f[8]);
		e1x = s8_load(f[9]), e1y = s8_load(f[10]), e1z = s8_load(f[11]);
		e2x = s8_load(f[12]), e2y = s8_load(f[13]), e2z = s8_load(f[14]);
		area = s8_load(f[15]);
		two = (s8i)s8_load(f[16]) != 0;
	}
	s8f ox = s8_load(px), oy = s8_load(py), oz = s8_load(pz);
	s8f a = s8_load(u1), b = s8_load(u2);
	const s8i bit = {1, 2, 4, 8, 16, 32, 64, 128};
	s8i inrect = (((s8i){0} + (int32_t)rect) & bit) != 0;

	/* faces: two-sided, or p on the side the normal points to */
	s8f fx = ox - lpx, fy = oy - lpy, fz = oz - lpz;
	s8i facing = inrect & (two | (fx * lnx + fy * lny + fz * lnz > 0.0f));
	/* by_solid_angle, from the centre */
	s8f cx = lcx - ox, cy = lcy - oy, cz = lcz - oz;
	s8f c2 = cx * cx + cy * cy + cz * cz;
	s8f cdn = (s8f)((s8i)(cx * lnx + cy * lny + cz * lnz) & INT32_MAX);
	s8i bysa = facing & (area * cdn > RD_LIGHT_SOLID_ANGLE_MIN * c2 * _mm256_sqrt_ps(c2));
	unsigned sab = (unsigned)_mm256_movemask_ps((s8f)bysa);

	/* The solid-angle lanes four at a time: where the sampler takes a
	 * lane, its point and 1 / solid angle; the rest by area */
	_Alignas(32) float st[8], tt[8], isa[8];
	_Alignas(32) int32_t use[8] = {0};
	int todo[8], n = 0;
	for (unsigned e = sab; e; e &= e - 1)
		todo[n++] = __builtin_ctz(e);
	struct rd_light_frame tmp0;
	const struct rd_light_frame *f0 = same && n ? rect_frame(rl[first], &tmp0) : NULL;
	for (int g = 0; g < n; g += 4) {
		struct rd_sphrect_lanes in;
		struct rd_light_frame tmp[4];
		float s4[4], t4[4], a4[4];
		int m = n - g < 4 ? n - g : 4;
		for (int j = 0; j < 4; j++) {
			int k = todo[g + (j < m ? j : 0)];
			const struct rd_light *l = rl[k];
			in.f[j] = f0 ? f0 : j < m ? rect_frame(l, &tmp[j]) : in.f[0];
			in.ox[j] = px[k], in.oy[j] = py[k], in.oz[j] = pz[k];
			in.cx[j] = l->p.x, in.cy[j] = l->p.y, in.cz[j] = l->p.z;
			in.u[j] = u1[k], in.v[j] = u2[k];
		}
		unsigned got = rd_sphrect_fast_sample4(&in, (1u << m) - 1, s4, t4, a4);
		for (int j = 0; j < m; j++) {
			int k = todo[g + j];
			use[k] = (got >> j) & 1u ? -1 : 0;
			st[k] = s4[j], tt[k] = t4[j], isa[k] = 1.0f / a4[j];
		}
	}
	s8i usv;
	memcpy(&usv, use, sizeof(usv));
	s8f ss = s8_sel(usv, s8_load(st), a), sv = s8_sel(usv, s8_load(tt), b);
	/* rect_tail's point: the sampler's (st, tt) or (u1, u2) by area */
	s8f qx = lpx + (e1x * ss + e2x * sv), qy = lpy + (e1y * ss + e2y * sv);
	s8f qz = lpz + (e1z * ss + e2z * sv);
	/* sample_tail */
	s8f dx = qx - ox, dy = qy - oy, dz = qz - oz;
	s8f d2 = dx * dx + dy * dy + dz * dz;
	s8f dist = _mm256_sqrt_ps(d2);
	s8f cl = (s8f)((s8i)(lnx * dx + lny * dy + lnz * dz) & INT32_MAX) / dist;
	s8f apdf = (s8f)((cl > 1e-7f) & (d2 > 0.0f) & (s8i)(d2 / (cl * area)));
	s8f pdf = s8_sel(usv, s8_load(isa), apdf);
	s8i good = facing & (pdf > 0.0f) & (pdf - pdf == 0.0f) & (dist > 0.0f);
	unsigned gb = (unsigned)_mm256_movemask_ps((s8f)good);
	if (!gb)
		return ok;
	s8f idist = 1.0f / dist;
	s8_put(out->point[0], good, qx);
	s8_put(out->point[1], good, qy);
	s8_put(out->point[2], good, qz);
	s8_put(out->wi[0], good, dx * idist);
	s8_put(out->wi[1], good, dy * idist);
	s8_put(out->wi[2], good, dz * idist);
	s8_put(out->dist, good, dist);
	_Alignas(32) float rad[3][8];
	for (int k = 0; k < 8; k++) {
		const struct rd_light *l = rl[same ? first : k];
		rad[0][k] = l->radiance.x;
		rad[1][k] = l->radiance.y;
		rad[2][k] = l->radiance.z;
	}
	s8_put(out->radiance[0], good, s8_load(rad[0]));
	s8_put(out->radiance[1], good, s8_load(rad[1]));
	s8_put(out->radiance[2], good, s8_load(rad[2]));
	s8_put(out->pdf, good, pdf * s8_load(pick));
	return ok | gb;
}

unsigned rd_light_sample8(const struct rd_scene *s, const struct rd_lighttree *tree,
			  const float *px, const float *py, const float *pz, const float *nx,
			  const float *ny, const float *nz, unsigned above, const float *u_pick,
			  const float *u1, const float *u2, unsigned lanes,
			  struct rd_light_lanes *out)
{
	if (rd_cpu_has_avx2())
		return rd_light_sample8_avx2(s, tree, px, py, pz, nx, ny, nz, above, u_pick, u1,
					     u2, lanes, out);
	unsigned ok = 0;
	memset(out, 0, sizeof(*out));
	for (unsigned e = lanes & 0xffu; e; e &= e - 1) {
		int k = __builtin_ctz(e);
		rd_vec3 p = rd_v3(px[k], py[k], pz[k]);
		struct rd_light_sample ls;
		memset(&ls, 0, sizeof(ls));
		if ((above >> k) & 1u
			? rd_light_sample_above(s, tree, p, rd_v3(nx[k], ny[k], nz[k]), u_pick[k],
						u1[k], u2[k], &ls)
			: rd_light_sample(s, tree, p, u_pick[k], u1[k], u2[k], &ls)) {
			lanes_put(out, k, &ls);
			ok |= 1u << k;
		}
	}
	return ok;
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
