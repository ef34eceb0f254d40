/* The surface BSDFs: Lambert, GGX conductor, smooth and rough dielectric
 * (Walter et al. 2007), coated plastic; evaluation, VNDF sampling and pdfs
 * in the local shading frame. render/ — per bounce, pure, no allocation. */
#include "bsdf.h"

#include <math.h>

#include "sample.h"

#define PI_F RD_SAMPLE_PI
#define INV_PI_F RD_SAMPLE_INV_PI

/* Parameters, sanitised. fminf and friends are calls to libm (their NaN
 * rules keep GCC from inlining them), so the hot paths use these, which
 * take NaN to the lower bound. */

static float clampf(float x, float lo, float hi)
{
	return x > lo ? (x < hi ? x : hi) : lo;
}

static double clampd(double x, double lo, double hi)
{
	return x > lo ? (x < hi ? x : hi) : lo;
}

static float bsdf_alpha(const struct rd_bsdf *b)
{
	float a = b->alpha;

	return clampf(a, RD_BSDF_ALPHA_MIN, 1.0f); /* NaN: the minimum */
}

static float bsdf_ior(const struct rd_bsdf *b)
{
	float e = b->ior;

	if (!(e > 0.0f) || !isfinite(e))
		return 1.0f;
	return clampf(e, 1.0f / 16.0f, 16.0f);
}

static float clamp01(float x)
{
	return clampf(x, 0.0f, 1.0f); /* NaN: 0 */
}

static rd_vec3 v3_clamp01(rd_vec3 a)
{
	return rd_bsdf__clamp01(a);
}

static rd_vec3 v3_flip_z(rd_vec3 a)
{
	return rd_v3(a.x, a.y, -a.z);
}

/* Fresnel */

/* Unpolarized dielectric Fresnel; *cos_t gets |cos| of the refracted ray
 * (0 on total internal reflection). In double: from inside near the
 * critical angle cos_t = sqrt(1 - sin_t^2) cancels, and float would lose
 * half the digits of 1 - F there (reciprocity and the pdf check see it);
 * 1 - c^2 as (1 - c)(1 + c) keeps sin^2 accurate near normal incidence. */
static double fresnel_dielectric_d(double cos_i, double eta, double *cos_t)
{
	double ci = clampd(fabs(cos_i), 0.0, 1.0);
	double e = cos_i < 0.0 ? 1.0 / eta : eta; /* n_t / n_i */
	double s2t = (1.0 - ci) * (1.0 + ci) / (e * e);
	double ct, rs, rp;

	if (s2t >= 1.0) {
		*cos_t = 0.0;
		return 1.0;
	}
	ct = sqrt(1.0 - s2t);
	*cos_t = ct;
	/* r_s = (ci - e ct) / (ci + e ct), r_p = (e ci - ct) / (e ci + ct),
	 * over one division: the sums are > 0 unless ci = ct = 0 (caught) */
	rs = (ci - e * ct) * (e * ci + ct);
	rp = (e * ci - ct) * (ci + e * ct);
	ct = (ci + e * ct) * (e * ci + ct);
	return clampd(0.5 * (rs * rs + rp * rp) / (ct * ct), 0.0, 1.0);
}

static float fresnel_dielectric(float cos_i, float eta, float *cos_t)
{
	double ct;
	float f = (float)fresnel_dielectric_d(cos_i, eta, &ct);

	*cos_t = (float)ct;
	return f;
}

float rd_bsdf_fresnel_dielectric(float cos_i, float eta)
{
	float ct;

	if (!(eta > 0.0f))
		return 0.0f;
	return fresnel_dielectric(cos_i, eta, &ct);
}

/* One channel of the exact conductor Fresnel (the two polarizations of
 * Born and Wolf for a complex index; the form of pbrt-v3's FrConductor),
 * in double: t1 - t2 cancels for low-loss metals near normal incidence. */
static float fresnel_complex(double c, double eta, double k)
{
	double c2 = c * c, s2 = (1.0 - c) * (1.0 + c);
	double eta2 = eta * eta, k2 = k * k;
	double t0 = eta2 - k2 - s2;
	double a2b2 = sqrt(t0 * t0 + 4.0 * eta2 * k2);
	double t1 = a2b2 + c2;
	double a = sqrt(clampd(0.5 * (a2b2 + t0), 0.0, INFINITY));
	double t2 = 2.0 * c * a;
	double rs = (t1 - t2) / (t1 + t2); /* t1 + t2 >= c^2 + s^2 = 1 */
	double t3 = c2 * a2b2 + s2 * s2;
	double t4 = t2 * s2;
	double rp = t3 + t4 > 0.0 ? rs * (t3 - t4) / (t3 + t4) : rs;

	return clamp01((float)(0.5 * (rp + rs)));
}

rd_vec3 rd_bsdf_fresnel_conductor(float cos_i, rd_vec3 eta, rd_vec3 k)
{
	double c = clamp01(fabsf(cos_i));

	/* negative and NaN parts are 0: eta = k = 0 is a perfect mirror */
	return rd_v3(fresnel_complex(c, clampd(eta.x, 0.0, INFINITY),
				     clampd(k.x, 0.0, INFINITY)),
		     fresnel_complex(c, clampd(eta.y, 0.0, INFINITY),
				     clampd(k.y, 0.0, INFINITY)),
		     fresnel_complex(c, clampd(eta.z, 0.0, INFINITY),
				     clampd(k.z, 0.0, INFINITY)));
}

/* Schlick's approximation with F0 per channel, F0 = 1 giving exactly 1 */
static rd_vec3 fresnel_schlick(float cos_i, rd_vec3 f0)
{
	float m = 1.0f - clamp01(fabsf(cos_i));
	float m5 = (m * m) * (m * m) * m;

	f0 = v3_clamp01(f0);
	return rd_v3(f0.x + (1.0f - f0.x) * m5, f0.y + (1.0f - f0.y) * m5,
		     f0.z + (1.0f - f0.z) * m5);
}

static rd_vec3 conductor_fresnel(const struct rd_bsdf *b, float cos_i)
{
	if (b->eta.x > 0.0f)
		return rd_bsdf_fresnel_conductor(cos_i, b->eta, b->k);
	return fresnel_schlick(cos_i, b->albedo);
}

/* The hemispherical average 2 \int_0^1 F(mu) mu dmu of the dielectric
 * Fresnel seen from outside (n = eta >= 1), in closed form (Stern 1964,
 * "Transmission of isotropic radiation across an interface between two
 * dielectrics", Appl. Opt. 3(1)), checked against quadrature to 1e-10.
 * Double: its terms cancel as n -> 1, where Fbar ~ 0.333 (n - 1). */
static double fresnel_avg_ext(double n)
{
	double n2 = n * n, n4 = n2 * n2, p = n2 + 1.0, m = n4 - 1.0;
	double t1, t2, t3, t4;

	if (n < 1.0001)
		return n > 1.0 ? 0.3329 * (n - 1.0) : 0.0;
	t1 = (n - 1.0) * (3.0 * n + 1.0) / (6.0 * (n + 1.0) * (n + 1.0));
	t2 = n2 * (n2 - 1.0) * (n2 - 1.0) / (p * p * p) *
	     log((n - 1.0) / (n + 1.0));
	t3 = 2.0 * n * n2 * (n2 + 2.0 * n - 1.0) / (p * m);
	t4 = 8.0 * n4 * (n4 + 1.0) / (p * m * m) * log(n);
	return 0.5 + t1 + t2 - t3 + t4;
}

/* GGX (Trowbridge-Reitz), isotropic, with the Smith height-correlated
 * masking-shadowing G2 = 1 / (1 + L(wo) + L(wi)) (Heitz 2014, "Understanding
 * the Masking-Shadowing Function in Microfacet-Based BRDFs", eq. 99), which
 * pbrt-v4 also uses for transmission. Everything is written without
 * dividing by cos theta, so grazing directions give finite values:
 *   A(w) = sqrt(z^2 + a^2 (x^2 + y^2)) = |z| (1 + 2 L(w)),
 *   G1(w) = 2 |z| / (|z| + A(w)),
 *   G2 / (4 |zo| |zi|) = 1 / (2 (A(wo) |zi| + A(wi) |zo|)). */

static float ggx_d(rd_vec3 m, float a2)
{
	float t;

	if (!(m.z > 0.0f))
		return 0.0f;
	t = (m.x * m.x + m.y * m.y) / a2 + m.z * m.z; /* >= 1 for unit m */
	return 1.0f / (PI_F * a2 * t * t);
}

static float ggx_a(rd_vec3 w, float a2)
{
	return sqrtf(w.z * w.z + a2 * (w.x * w.x + w.y * w.y));
}

/* G2 / (4 |zo| |zi|): 0 when both are in the plane (never evaluated) */
static float ggx_vis(float ao, float zo, float ai, float zi)
{
	float d = ao * fabsf(zi) + ai * fabsf(zo);

	return d > 0.0f ? 0.5f / d : 0.0f;
}

/* The visible-normal pdf D_w(m) = G1(w) max(0, w.m) D(m) / |w.z| for w on
 * m's side, without the |w.m| factor (every caller divides it out or
 * multiplies it back): G1(w) D(m) / |w.z| = 2 D(m) / (|w.z| + A(w)). */
static float ggx_vndf_over_cos(float d, float zo, float ao)
{
	return 2.0f * d / (fabsf(zo) + ao);
}

/* A visible normal for w (w.z > 0): Heitz, "Sampling the GGX Distribution
 * of Visible Normals", JCGT 7(4), 2018, listing 1, isotropic. */
static rd_vec3 ggx_sample_vndf(rd_vec3 w, float a, float u1, float u2)
{
	rd_vec3 vh = rd_v3_norm(rd_v3(a * w.x, a * w.y, w.z));
	float lensq = vh.x * vh.x + vh.y * vh.y;
	rd_vec3 t1, t2, nh;
	float r, phi, p1, p2, s;

	/* Orthonormal basis about vh (any t1 at the pole) */
	if (lensq > 0.0f)
		t1 = rd_v3_scale(rd_v3(-vh.y, vh.x, 0.0f), 1.0f / sqrtf(lensq));
	else
		t1 = rd_v3(1.0f, 0.0f, 0.0f);
	t2 = rd_v3_cross(vh, t1);

	/* A point on the disk, warped to the projected half-disk area */
	r = sqrtf(u1);
	phi = 2.0f * PI_F * u2;
	p1 = r * cosf(phi);
	p2 = r * sinf(phi);
	s = 0.5f * (1.0f + vh.z);
	p2 = (1.0f - s) * sqrtf(clampf(1.0f - p1 * p1, 0.0f, 1.0f)) + s * p2;

	/* Onto the hemisphere, then back to the ellipsoid */
	nh = rd_v3_add(rd_v3_add(rd_v3_scale(t1, p1), rd_v3_scale(t2, p2)),
		       rd_v3_scale(vh, sqrtf(clampf(1.0f - p1 * p1 - p2 * p2,
						    0.0f, 1.0f))));
	return rd_v3_norm(rd_v3(a * nh.x, a * nh.y, clampf(nh.z, 0.0f, 1.0f)));
}

static rd_vec3 reflect(rd_vec3 w, rd_vec3 m)
{
	return rd_v3_sub(rd_v3_scale(m, 2.0f * rd_v3_dot(w, m)), w);
}

/* The (generalized) half vector h = normalize(e wi + wo), turned to +z,
 * with l2 = |e wi + wo|^2 (0: none) and the cosines wo.h and wi.h, all in
 * double from wo and wi made unit (unit_keep_z). At grazing angles wo and
 * wi are nearly opposite, and float rounding of their sum, or of |w|
 * (~6e-8), would move h enough to change a 0.05-roughness lobe's pdf by
 * 5e-4. Exactly unit vectors also make Snell's law hold about h, and
 * h(wo, wi) equal h(wi, wo) (e = 1 / ior in double): from inside near the
 * critical angle 1 - F is ill-conditioned, and reciprocity would be off by
 * 1e-3. */
struct half {
	rd_vec3 h;
	double l2, co, ci;
};

/* w made unit in double keeping its z (the cosine) exactly: a float
 * direction is unit only to ~6e-8, and rescaling all of it would move z by
 * that much depending on the azimuth, which blurs an edge of the support
 * at constant z (a transmission lobe's) */
static void unit_keep_z(rd_vec3 w, double o[3])
{
	double z = clampd(w.z, -1.0, 1.0);
	double s2 = (double)w.x * w.x + (double)w.y * w.y;
	double k = s2 > 0.0 ? sqrt((1.0 - z) * (1.0 + z) / s2) : 0.0;

	o[0] = w.x * k;
	o[1] = w.y * k;
	o[2] = z;
}

static void half_vector(rd_vec3 wo, rd_vec3 wi, double e, struct half *hv)
{
	double o[3], i[3], x, y, z, q, k;

	unit_keep_z(wo, o);
	unit_keep_z(wi, i);
	x = e * i[0] + o[0];
	y = e * i[1] + o[1];
	z = e * i[2] + o[2];
	q = x * x + y * y + z * z;
	hv->l2 = 0.0;
	hv->co = hv->ci = 0.0;
	hv->h = rd_v3(0.0f, 0.0f, 1.0f);
	if (!(q > 0.0) || !isfinite(q))
		return;
	k = (z < 0.0 ? -1.0 : 1.0) / sqrt(q);
	x *= k, y *= k, z *= k;
	hv->l2 = q;
	hv->h = rd_v3((float)x, (float)y, (float)z);
	hv->co = x * o[0] + y * o[1] + z * o[2];
	hv->ci = x * i[0] + y * i[1] + z * i[2];
}

/* Lambert (two-sided: reflects on wo's side): bsdf.h, inline */

/* Conductor: GGX reflection, exact or Schlick Fresnel; two-sided */

static rd_vec3 conductor_eval(const struct rd_bsdf *b, rd_vec3 wo, rd_vec3 wi,
			      float *pdf)
{
	float a = bsdf_alpha(b), a2 = a * a, ao, ai, d;
	struct half hv;

	*pdf = 0.0f;
	if (a < RD_BSDF_ALPHA_DELTA || !(wo.z * wi.z > 0.0f))
		return rd_v3(0.0f, 0.0f, 0.0f);
	if (wo.z < 0.0f) {
		wo = v3_flip_z(wo);
		wi = v3_flip_z(wi);
	}
	half_vector(wo, wi, 1.0, &hv); /* both above: l2 > 0 */
	d = ggx_d(hv.h, a2);
	ao = ggx_a(wo, a2);
	ai = ggx_a(wi, a2);
	/* D_wo(h) / (4 wo.h) */
	*pdf = 0.25f * ggx_vndf_over_cos(d, wo.z, ao);
	return rd_v3_scale(conductor_fresnel(b, (float)hv.co),
			   d * ggx_vis(ao, wo.z, ai, wi.z));
}

static int conductor_sample(const struct rd_bsdf *b, rd_vec3 wo, float u1,
			    float u2, struct rd_bsdf_sample *s)
{
	float a = bsdf_alpha(b), pdf;
	rd_vec3 up, wi, f;

	if (a < RD_BSDF_ALPHA_DELTA) {
		s->wi = rd_v3(-wo.x, -wo.y, wo.z);
		s->weight = conductor_fresnel(b, wo.z);
		s->pdf = 1.0f;
		s->delta = 1;
		return 1;
	}
	/* The weight is f |cos| / pdf from eval at wi (F G2 / G1, as D and F
	 * cancel), so that eval and sample agree exactly, even where float
	 * cannot tell the microfacet apart from its neighbours */
	up = wo.z < 0.0f ? v3_flip_z(wo) : wo;
	wi = reflect(up, ggx_sample_vndf(up, a, u1, u2));
	if (!(wi.z > 0.0f))
		return 0;
	if (wo.z < 0.0f)
		wi = v3_flip_z(wi);
	f = conductor_eval(b, wo, wi, &pdf);
	if (!(pdf > 0.0f))
		return 0;
	s->wi = wi;
	s->pdf = pdf;
	s->weight = rd_v3_scale(f, fabsf(wi.z) / pdf);
	return 1;
}

/* Dielectric. eta = n_wi / n_wo on transmission; a microfacet m (m.z > 0)
 * meets wo at c = wo.m, from its inside when c < 0. Smooth: Fresnel picks
 * reflection or refraction. Rough (Walter, Marschner, Li, Torrance,
 * "Microfacet Models for Refraction through Rough Surfaces", EGSR 2007,
 * in the form of pbrt-v4's DielectricBxDF): a visible normal for wo (or -wo
 * from inside), then Fresnel at wo.m picks the lobe; the generalized half
 * vector h = normalize(eta wi + wo) inverts it, with the Jacobian
 * dh/dwi = |wi.h| / (wi.h + wo.h / eta)^2 (Walter eq. 17). */

/* The refraction of w about n (unit, on w's side or not), given Fresnel's
 * cos_t; e = n_t / n_i */
static rd_vec3 refract(rd_vec3 w, rd_vec3 n, float c, float e, float ct)
{
	/* wt = -w / e + (|c| / e - ct) n', n' = n on w's side */
	float sg = c < 0.0f ? -1.0f : 1.0f;

	return rd_v3_add(rd_v3_scale(w, -1.0f / e),
			 rd_v3_scale(n, sg * (fabsf(c) / e - ct)));
}

static int dielectric_smooth(float ior, rd_vec3 tint, rd_vec3 wo, float u0,
			     struct rd_bsdf_sample *s)
{
	float ct, f = fresnel_dielectric(wo.z, ior, &ct);
	float e = wo.z < 0.0f ? 1.0f / ior : ior;

	s->delta = 1;
	if (u0 < f) {
		s->wi = rd_v3(-wo.x, -wo.y, wo.z);
		s->weight = rd_v3(1.0f, 1.0f, 1.0f); /* F / P(reflect) */
		s->pdf = f;
		return 1;
	}
	/* tangential part -wo.xy / e, normal part the refracted cosine */
	s->wi = rd_v3(-wo.x / e, -wo.y / e, wo.z < 0.0f ? ct : -ct);
	s->weight = rd_v3_scale(v3_clamp01(tint), 1.0f / (e * e));
	s->pdf = 1.0f - f;
	s->transmit = 1;
	s->eta = e;
	return s->pdf > 0.0f && rd_v3_maxc(s->weight) > 0.0f;
}

static int dielectric_is_smooth(const struct rd_bsdf *b)
{
	return bsdf_alpha(b) < RD_BSDF_ALPHA_DELTA ||
	       fabsf(bsdf_ior(b) - 1.0f) < 1e-3f;
}

static rd_vec3 dielectric_eval(const struct rd_bsdf *b, rd_vec3 wo, rd_vec3 wi,
			       float *pdf)
{
	float a = bsdf_alpha(b), a2 = a * a, ior = bsdf_ior(b);
	float d, ao, ai, vis;
	double e, f, ct, de2;
	int refl = wo.z * wi.z > 0.0f;
	struct half hv;

	*pdf = 0.0f;
	if (dielectric_is_smooth(b))
		return rd_v3(0.0f, 0.0f, 0.0f);

	/* The generalized half vector, on the side of +z */
	e = refl ? 1.0 : (wo.z > 0.0f ? ior : 1.0 / ior);
	half_vector(wo, wi, e, &hv);
	if (!(hv.l2 > 0.0))
		return rd_v3(0.0f, 0.0f, 0.0f);

	/* Microfacets facing away from wo or wi contribute nothing */
	if (!(hv.co * wo.z > 0.0) || !(hv.ci * wi.z > 0.0))
		return rd_v3(0.0f, 0.0f, 0.0f);

	d = ggx_d(hv.h, a2);
	ao = ggx_a(wo, a2);
	ai = ggx_a(wi, a2);
	vis = ggx_vis(ao, wo.z, ai, wi.z);
	f = fresnel_dielectric_d(hv.co, ior, &ct);
	if (refl) {
		*pdf = (float)f * 0.25f * ggx_vndf_over_cos(d, wo.z, ao);
		f *= d * vis;
		return rd_v3((float)f, (float)f, (float)f);
	}
	/* (wi.h + wo.h / e)^2 = |e wi + wo|^2 / e^2, never 0 here; the
	 * Jacobian dh / dwi = |wi.h| / that */
	de2 = fabs(hv.co * hv.ci) * e * e / hv.l2;
	*pdf = (float)((1.0 - f) * ggx_vndf_over_cos(d, wo.z, ao) * de2);
	/* (1 - F) D G2 |wi.h| |wo.h| / ((wi.h + wo.h / e)^2 |zi| |zo|) / e^2 */
	f = (1.0 - f) * d * 4.0 * vis * de2 / (e * e);
	return rd_v3_scale(v3_clamp01(b->tint), (float)f);
}

static int dielectric_sample(const struct rd_bsdf *b, rd_vec3 wo, float u0,
			     float u1, float u2, struct rd_bsdf_sample *s)
{
	float a = bsdf_alpha(b), ior = bsdf_ior(b), c, f, ct, e, pdf;
	rd_vec3 m, wi, fw;

	if (dielectric_is_smooth(b))
		return dielectric_smooth(ior, b->tint, wo, u0, s);

	/* A normal visible from wo's side; Fresnel picks the lobe */
	m = ggx_sample_vndf(wo.z < 0.0f ? rd_v3_neg(wo) : wo, a, u1, u2);
	c = rd_v3_dot(wo, m);
	if (!(c * wo.z > 0.0f))
		return 0;
	f = fresnel_dielectric(c, ior, &ct);
	if (u0 < f) {
		wi = reflect(wo, m);
		if (!(wi.z * wo.z > 0.0f))
			return 0;
	} else {
		e = c > 0.0f ? ior : 1.0f / ior;
		wi = rd_v3_norm(refract(wo, m, c, e, ct));
		if (!(wi.z * wo.z < 0.0f))
			return 0;
		s->transmit = 1;
		s->eta = e;
	}
	/* f |cos| / pdf from eval (G2 / G1, and tint / eta^2 through the
	 * surface: D, F and the Jacobian cancel) */
	fw = dielectric_eval(b, wo, wi, &pdf);
	if (!(pdf > 0.0f) || !isfinite(pdf))
		return 0;
	s->wi = wi;
	s->pdf = pdf;
	s->weight = rd_v3_scale(fw, fabsf(wi.z) / pdf);
	return rd_v3_maxc(s->weight) > 0.0f;
}

/* Plastic: a Lambert base under a dielectric coat, not layered:
 *   f = F(wo.h) D G2 / (4 |zo| |zi|)                         (the coat)
 *     + k a / pi (1 - F(zo)) (1 - F(zi)) / (1 - Fbar)          (the base)
 * with Fbar the cosine-weighted average of F over the hemisphere, from
 * outside. It is the linear form of Mitsuba 0.6's (rough)plastic, since
 * 1 - Fbar = eta^2 (1 - Fbar_internal), and symmetric in wo and wi, so
 * reciprocal. Energy: the base reflects (1 - F(zo)) k a (the integral of
 * 1 - F(zi) against cos / pi is 1 - Fbar), so with a smooth coat (k = 1)
 * the albedo is F(zo) + (1 - F(zo)) a <= 1, exactly 1 for a = 1. A rough
 * coat reflects slightly more than F(zo) at moderate angles (Fresnel is
 * convex in the microfacet cosine): at most 7.5e-4 (1 - F(zo)), measured
 * by quadrature over ior 1.05..2.5, cos 0.3..1, roughness 0.1..0.6 (and
 * less elsewhere), so a rough coat takes k = 1 - 2e-3 < 1 - that. */
#define PLASTIC_ROUGH_K 0.998

struct plastic {
	float a, a2, ior, fo, ps;
	int smooth;
	rd_vec3 kd; /* k a (1 - F(zo)) / (pi (1 - Fbar)) */
};

/* fresnel_avg_ext of a coat index, remembered per thread for the last
 * index asked: a scene's plastics share one or two, and the closed form
 * takes two logs (a third of a plastic sample's time). The same double
 * either way. */
static double plastic_fbar(float ior)
{
	static _Thread_local float last_ior; /* 0: none (a coat's is >= 1) */
	static _Thread_local double last_fbar;

	if (ior != last_ior) {
		last_fbar = fresnel_avg_ext(ior);
		last_ior = ior;
	}
	return last_fbar;
}

/* wo.z > 0 */
static void plastic_init(const struct rd_bsdf *b, rd_vec3 wo, struct plastic *p)
{
	float ct, amax, e;

	p->a = bsdf_alpha(b);
	p->a2 = p->a * p->a;
	p->smooth = p->a < RD_BSDF_ALPHA_DELTA;
	p->ior = clampf(bsdf_ior(b), 1.0f, 16.0f);
	p->fo = fresnel_dielectric(wo.z, p->ior, &ct);
	p->kd = rd_v3_scale(
	    v3_clamp01(b->albedo),
	    (float)((p->smooth ? 1.0 : PLASTIC_ROUGH_K) * (1.0 - p->fo) /
		    (RD_SAMPLE_PI * (1.0 - plastic_fbar(p->ior)))));
	/* Lobe choice by the lobes' albedos, F(zo) and (1 - F(zo)) a */
	amax = rd_v3_maxc(v3_clamp01(b->albedo));
	e = p->fo + (1.0f - p->fo) * amax;
	p->ps = e > 0.0f ? p->fo / e : 1.0f;
}

/* f and the mixture pdf; wo.z > 0, wi.z > 0 */
static rd_vec3 plastic_f(const struct plastic *p, rd_vec3 wo, rd_vec3 wi,
			 float *pdf)
{
	float ct, fi = fresnel_dielectric(wi.z, p->ior, &ct);
	rd_vec3 f = rd_v3_scale(p->kd, 1.0f - fi);
	float pd = (1.0f - p->ps) * wi.z * INV_PI_F, ps = 0.0f;

	if (!p->smooth) {
		struct half hv;
		float d, ao, fs;

		half_vector(wo, wi, 1.0, &hv);
		d = ggx_d(hv.h, p->a2);
		ao = ggx_a(wo, p->a2);
		fs = fresnel_dielectric((float)hv.co, p->ior, &ct) * d *
		     ggx_vis(ao, wo.z, ggx_a(wi, p->a2), wi.z);

		f = rd_v3_add(f, rd_v3(fs, fs, fs));
		ps = p->ps * 0.25f * ggx_vndf_over_cos(d, wo.z, ao);
	}
	*pdf = pd + ps;
	return f;
}

static rd_vec3 plastic_eval(const struct rd_bsdf *b, rd_vec3 wo, rd_vec3 wi,
			    float *pdf)
{
	struct plastic p;

	*pdf = 0.0f;
	if (!(wo.z * wi.z > 0.0f))
		return rd_v3(0.0f, 0.0f, 0.0f);
	if (wo.z < 0.0f) {
		wo = v3_flip_z(wo);
		wi = v3_flip_z(wi);
	}
	plastic_init(b, wo, &p);
	return plastic_f(&p, wo, wi, pdf);
}

static int plastic_sample(const struct rd_bsdf *b, rd_vec3 wo, float u0,
			  float u1, float u2, struct rd_bsdf_sample *s)
{
	struct plastic p;
	int below = wo.z < 0.0f;
	rd_vec3 wi, f;
	float pdf;

	if (below)
		wo = v3_flip_z(wo);
	plastic_init(b, wo, &p);
	if (u0 < p.ps) {
		if (p.smooth) {
			/* F(zo) / ps = F(zo) + (1 - F(zo)) max(a) <= 1 */
			float w = p.fo / p.ps;

			s->wi = rd_v3(-wo.x, -wo.y, below ? -wo.z : wo.z);
			s->weight = rd_v3(w, w, w);
			s->pdf = p.ps;
			s->delta = 1;
			return w > 0.0f;
		}
		wi = reflect(wo, ggx_sample_vndf(wo, p.a, u1, u2));
	} else {
		wi = rd_sample_cosine_hemisphere(u1, u2);
	}
	if (!(wi.z > 0.0f))
		return 0;
	f = plastic_f(&p, wo, wi, &pdf);
	if (!(pdf > 0.0f))
		return 0;
	s->weight = rd_v3_scale(f, wi.z / pdf);
	s->pdf = pdf;
	s->wi = below ? v3_flip_z(wi) : wi;
	return rd_v3_finite(s->weight) && rd_v3_maxc(s->weight) > 0.0f;
}

/* Dispatch */

rd_vec3 rd_bsdf__eval(const struct rd_bsdf *b, rd_vec3 wo, rd_vec3 wi, float *pdf)
{
	float p = 0.0f;
	rd_vec3 f = rd_v3(0.0f, 0.0f, 0.0f);

	if (b->kind == RD_BSDF_LAMBERT)
		return rd_bsdf_eval(b, wo, wi, pdf);
	/* In-plane and NaN directions: nothing (wo.z * wi.z is NaN or 0) */
	if (fabsf(wo.z * wi.z) > 0.0f) {
		switch (b->kind) {
		case RD_BSDF_LAMBERT:
			break;
		case RD_BSDF_CONDUCTOR:
			f = conductor_eval(b, wo, wi, &p);
			break;
		case RD_BSDF_DIELECTRIC:
			f = dielectric_eval(b, wo, wi, &p);
			break;
		case RD_BSDF_PLASTIC:
			f = plastic_eval(b, wo, wi, &p);
			break;
		}
	}
	/* The formulas keep f and p finite; this guards unit-length slips */
	if (!rd_v3_finite(f) || !(p >= 0.0f) || !isfinite(p)) {
		f = rd_v3(0.0f, 0.0f, 0.0f);
		p = 0.0f;
	}
	if (pdf)
		*pdf = p;
	return f;
}

int rd_bsdf__sample(const struct rd_bsdf *b, rd_vec3 wo, float u0, float u1, float u2,
		    struct rd_bsdf_sample *s)
{
	int ok = 0;

	if (b->kind == RD_BSDF_LAMBERT)
		return rd_bsdf_sample(b, wo, u0, u1, u2, s);
	if (!rd_bsdf__sample_start(wo, s))
		return 0;
	switch (b->kind) {
	case RD_BSDF_LAMBERT:
		break;
	case RD_BSDF_CONDUCTOR:
		ok = conductor_sample(b, wo, u1, u2, s);
		break;
	case RD_BSDF_DIELECTRIC:
		ok = dielectric_sample(b, wo, u0, u1, u2, s);
		break;
	case RD_BSDF_PLASTIC:
		ok = plastic_sample(b, wo, u0, u1, u2, s);
		break;
	}
	if (ok && (!(s->pdf > 0.0f) || !isfinite(s->pdf) ||
		   !rd_v3_finite(s->weight) ||
		   !(rd_v3_maxc(s->weight) > 0.0f) || !rd_v3_finite(s->wi)))
		ok = 0;
	if (!ok) {
		s->weight = rd_v3(0.0f, 0.0f, 0.0f);
		s->pdf = 0.0f;
		s->delta = 0;
		s->transmit = 0;
		s->eta = 1.0f;
	}
	return ok;
}

int rd_bsdf__is_delta(const struct rd_bsdf *b)
{
	switch (b->kind) {
	case RD_BSDF_CONDUCTOR:
		return bsdf_alpha(b) < RD_BSDF_ALPHA_DELTA;
	case RD_BSDF_DIELECTRIC:
		return dielectric_is_smooth(b);
	case RD_BSDF_LAMBERT:
	case RD_BSDF_PLASTIC:
		break;
	}
	return 0;
}
