/* The surface BSDFs (Lambert, GGX conductor, smooth and rough dielectric,
 * coated plastic) in the local shading frame: evaluation, importance
 * sampling and pdfs. render/ — called per bounce: pure, no allocation. */
#ifndef RD_RENDER_BSDF_H
#define RD_RENDER_BSDF_H

#include "core/vec.h"
#include "render/sample.h"

/* Conventions. The frame is local: z is the shading normal. wo points
 * towards the viewer (the previous path vertex), wi towards the light (the
 * next vertex); both are unit and point away from the surface. Reflection
 * keeps the sign of z, transmission flips it. Lambert, conductor and
 * plastic are two-sided: they reflect on the side wo is on and are black
 * for wi on the other side. A direction exactly in the plane (z = +-0) has
 * f = 0 and pdf = 0, and no direction is sampled for such a wo.
 *
 * Radiance. The renderer transports radiance, so a transmission weight
 * carries 1/eta^2 with eta = n(wi's side) / n(wo's side) (the "radiance"
 * mode of pbrt-v4; Veach 1997, sec. 5.2): a camera path entering glass is
 * divided by 1.5^2. The BTDF then obeys the generalized reciprocity
 * f(wo, wi) * eta^2 = f(wi, wo), and a path that wants the energy (flux)
 * throughput, e.g. for Russian roulette, multiplies back by s.eta^2. */

enum rd_bsdf_kind {
	RD_BSDF_LAMBERT,
	RD_BSDF_CONDUCTOR,
	RD_BSDF_DIELECTRIC,
	RD_BSDF_PLASTIC
};

/* alpha is clamped to [RD_BSDF_ALPHA_MIN, 1]; below RD_BSDF_ALPHA_DELTA a
 * microfacet lobe is replaced by its perfectly smooth (delta) limit. */
#define RD_BSDF_ALPHA_MIN 1e-4f
#define RD_BSDF_ALPHA_DELTA 1e-3f

/* Plain data, filled by the material code; no init or release. Colours
 * (albedo, tint, F0) are clamped to [0, 1] per channel, NaN to 0, so no
 * BSDF reflects more than it receives. */
struct rd_bsdf {
	enum rd_bsdf_kind kind;
	rd_vec3 albedo; /* Lambert / plastic base reflectance; conductor: F0
			   colour (Schlick) when eta.x is not > 0 */
	float alpha;	/* GGX alpha = roughness^2 */
	rd_vec3 eta, k; /* conductor complex IOR per channel, used when
			   eta.x > 0 (negative parts count as 0) */
	float ior;	/* dielectric / plastic coat IOR, outside medium 1;
			   not finite or <= 0: 1. Clamped to [1/16, 16] (the
			   coat to [1, 16]); a dielectric within 1e-3 of 1 is
			   treated as smooth (a rough index-matched interface
			   only passes light straight through) */
	rd_vec3 tint;	/* dielectric transmission tint (1 = clear) */
};

struct rd_bsdf_sample {
	rd_vec3 wi;
	rd_vec3 weight; /* f * |cos wi| / pdf, finite, >= 0 */
	float pdf;	/* per steradian (the mixture's, for several lobes);
			   for a delta lobe the discrete probability of
			   choosing it */
	int delta;	/* 1: wi came from a delta lobe (no MIS with lights) */
	int transmit;	/* 1: wi is on the other side of the surface */
	float eta;	/* n(wi's side) / n(wo's side): the relative IOR
			   crossed, 1 for reflection */
};

/* rd_bsdf_eval, rd_bsdf_sample and rd_bsdf_is_delta for every kind, out
 * of line; call the inline functions below, which answer Lambert (most
 * hits of a textured scene) without the call and its checks. */
rd_vec3 rd_bsdf__eval(const struct rd_bsdf *b, rd_vec3 wo, rd_vec3 wi, float *pdf);
int rd_bsdf__sample(const struct rd_bsdf *b, rd_vec3 wo, float u0, float u1, float u2,
		    struct rd_bsdf_sample *s);
int rd_bsdf__is_delta(const struct rd_bsdf *b);

/* A colour clamped to [0, 1] per channel, NaN to 0 (the BSDFs' albedo) */
static inline rd_vec3 rd_bsdf__clamp01(rd_vec3 a)
{
	return rd_v3(a.x > 0.0f ? (a.x < 1.0f ? a.x : 1.0f) : 0.0f,
		     a.y > 0.0f ? (a.y < 1.0f ? a.y : 1.0f) : 0.0f,
		     a.z > 0.0f ? (a.z < 1.0f ? a.z : 1.0f) : 0.0f);
}

/* f(wo, wi), without the cosine, and in *pdf (may be NULL) the solid-angle
 * pdf with which rd_bsdf_sample would return wi for this wo. Delta lobes
 * contribute 0 to both. Finite and >= 0 for any input. Pure; any thread. */
static inline rd_vec3 rd_bsdf_eval(const struct rd_bsdf *b, rd_vec3 wo, rd_vec3 wi,
				   float *pdf)
{
	if (b->kind != RD_BSDF_LAMBERT)
		return rd_bsdf__eval(b, wo, wi, pdf);
	/* Lambert reflects on wo's side (NaN and in-plane: nothing); f is
	 * finite, a pdf that is not (an infinite wi.z) zeroes both */
	float p = 0.0f;
	rd_vec3 f = rd_v3(0.0f, 0.0f, 0.0f);
	if (wo.z * wi.z > 0.0f) {
		p = fabsf(wi.z) * RD_SAMPLE_INV_PI;
		if (isfinite(p))
			f = rd_v3_scale(rd_bsdf__clamp01(b->albedo), RD_SAMPLE_INV_PI);
		else
			p = 0.0f;
	}
	if (pdf)
		*pdf = p;
	return f;
}

/* Samples wi for wo; u0 in [0,1) picks the lobe, (u1, u2) in [0,1)^2 the
 * direction. Returns 1 and fills *s, or 0 when there is no direction (a
 * microfacet sample below the surface, wo in the plane, a black BSDF): the
 * path is then absorbed. On 1, s->pdf > 0 and s->weight is finite and not
 * all zero; for a non-delta sample, rd_bsdf_eval(b, wo, s->wi) * |wi.z| /
 * s->pdf is s->weight and its pdf is s->pdf (the sampler computes both
 * with eval, so they agree to rounding wherever float can resolve the
 * microfacet). Pure; any thread. */
/* What every sampler writes first, and whether wo can be sampled at all
 * (not in the plane, not NaN). */
static inline int rd_bsdf__sample_start(rd_vec3 wo, struct rd_bsdf_sample *s)
{
	s->weight = rd_v3(0.0f, 0.0f, 0.0f);
	s->wi = rd_v3(0.0f, 0.0f, 1.0f);
	s->pdf = 0.0f;
	s->delta = 0;
	s->transmit = 0;
	s->eta = 1.0f;
	return wo.z != 0.0f && rd_v3_finite(wo);
}

static inline int rd_bsdf_sample(const struct rd_bsdf *b, rd_vec3 wo, float u0, float u1,
				 float u2, struct rd_bsdf_sample *s)
{
	if (b->kind != RD_BSDF_LAMBERT)
		return rd_bsdf__sample(b, wo, u0, u1, u2, s);
	if (!rd_bsdf__sample_start(wo, s))
		return 0;
	/* cosine-weighted on wo's side, weight (a / pi) cos / (cos / pi);
	 * wi.z > 0 makes wi finite and the pdf at most 1 / pi, and the
	 * clamped albedo is finite: what stays of the dispatch's checks is a
	 * pdf that underflows and a black albedo. A failure leaves s as the
	 * dispatch does (wi the sampled direction, the rest reset). */
	rd_vec3 wi = rd_sample_cosine_hemisphere(u1, u2);
	if (!(wi.z > 0.0f))
		return 0; /* the edge of the square */
	if (wo.z < 0.0f)
		wi.z = -wi.z;
	s->wi = wi;
	float p = fabsf(wi.z) * RD_SAMPLE_INV_PI;
	rd_vec3 w = rd_bsdf__clamp01(b->albedo);
	if (!(p > 0.0f) || !(rd_v3_maxc(w) > 0.0f))
		return 0;
	s->pdf = p;
	s->weight = w;
	return 1;
}

/* 1 when every lobe of b is a delta lobe, so rd_bsdf_eval is always 0 and
 * next-event estimation is useless; 0 when it has a non-delta lobe. */
static inline int rd_bsdf_is_delta(const struct rd_bsdf *b)
{
	return b->kind != RD_BSDF_LAMBERT && b->kind != RD_BSDF_PLASTIC && rd_bsdf__is_delta(b);
}

/* 1 when b only reflects (Lambert, conductor, plastic): rd_bsdf_eval is 0
 * for every wi with !(wo.z * wi.z > 0), so a light sample there needs no
 * evaluation. */
static inline int rd_bsdf_reflects_only(const struct rd_bsdf *b)
{
	return b->kind != RD_BSDF_DIELECTRIC;
}

/* The Fresnel reflectance of a smooth dielectric interface, unpolarized,
 * for light meeting it at cos_i (< 0: from inside, the side the normal
 * does not point to); eta = n(inside) / n(outside). 1 on total internal
 * reflection. */
float rd_bsdf_fresnel_dielectric(float cos_i, float eta);

/* The Fresnel reflectance of a conductor of complex IOR eta + i k (relative
 * to the outside) at |cos_i|, unpolarized, per channel. */
rd_vec3 rd_bsdf_fresnel_conductor(float cos_i, rd_vec3 eta, rd_vec3 k);

#endif
