/* Unit tests for render/bsdf.c: every non-delta sampler against its eval pdf
 * by chi-square, sample/eval agreement, reciprocity, energy (furnaces),
 * published Fresnel values and finiteness for any input. */
#include <complex.h>
#include <stdint.h>

#include "core/rng.h"
#include "render/bsdf.h"
#include "render/sample.h"
#include "../../lib_chisq.h"
#include "../test.h"

/* Chi-square tests expected to pass in this binary: Lambert 2, conductor
 * 4 roughnesses x 4 wo + 2 from below, plastic the same + 2 with a smooth
 * coat, dielectric 4 wo x 2 sides for each roughness, its two lobes apart
 * at 0.05 (each zoomed). Each rejects at alpha = 1e-3 / N_CHISQ
 * (Bonferroni: 1e-3 for the whole binary). */
#define N_CHISQ (2 + 18 + 20 + 16 + 24)
#define N_CHI_SAMPLES 100000
#define N_ENERGY 200000
#define PI_D 3.14159265358979323846
#define ONE_MINUS_ULP 0x1.fffffep-1f

static const float roughs[] = {0.05f, 0.3f, 0.7f, 1.0f};
/* 0.8 from inside is within the critical angle (cos 0.745) */
static const float wo_cos[] = {0.05f, 0.3f, 0.8f, 1.0f};
#define N_ROUGH 4
#define N_WO 4

static const enum rd_bsdf_kind all_kinds[] = {
    RD_BSDF_LAMBERT, RD_BSDF_CONDUCTOR, RD_BSDF_DIELECTRIC, RD_BSDF_PLASTIC};

static char report[512];
static int n_chisq_run; /* the tests counted in N_CHISQ that ran */

/* Helpers */

static rd_vec3 dir_cos(float c, float phi)
{
	float s = sqrtf(fmaxf((1.0f - c) * (1.0f + c), 0.0f));

	return rd_v3(s * cosf(phi), s * sinf(phi), c);
}

static struct rd_bsdf bsdf_make(enum rd_bsdf_kind kind, float rough)
{
	struct rd_bsdf b;

	memset(&b, 0, sizeof(b));
	b.kind = kind;
	b.alpha = rough * rough;
	b.albedo = rd_v3(0.8f, 0.5f, 0.2f);
	b.ior = 1.5f;
	b.tint = rd_v3(1.0f, 1.0f, 1.0f);
	return b;
}

/* Gold's complex IOR, RGB (an RGB fit of Johnson and Christy 1972 used by
 * many renderers): the exact conductor Fresnel */
static void bsdf_gold(struct rd_bsdf *b)
{
	b->eta = rd_v3(0.143f, 0.374f, 1.442f);
	b->k = rd_v3(3.983f, 2.386f, 1.603f);
}

static float v3_at(rd_vec3 v, int i)
{
	return i == 0 ? v.x : i == 1 ? v.y : v.z;
}

static const char *kind_name(enum rd_bsdf_kind k)
{
	switch (k) {
	case RD_BSDF_LAMBERT:
		return "lambert";
	case RD_BSDF_CONDUCTOR:
		return "conductor";
	case RD_BSDF_DIELECTRIC:
		return "dielectric";
	case RD_BSDF_PLASTIC:
		return "plastic";
	}
	return "?";
}

static double rel_diff(double a, double b)
{
	double m = fmax(fabs(a), fabs(b));

	return m > 0.0 ? fabs(a - b) / m : 0.0;
}

/* The refracted direction of wo through a smooth interface (z normal), or
 * the mirror one on total internal reflection */
static rd_vec3 smooth_lobe_dir(rd_vec3 wo, float ior, int transmit)
{
	float e = wo.z < 0.0f ? 1.0f / ior : ior;
	float s2 = (1.0f - wo.z * wo.z) / (e * e);

	if (!transmit || s2 >= 1.0f)
		return rd_v3(-wo.x, -wo.y, wo.z);
	return rd_v3(-wo.x / e, -wo.y / e,
		     (wo.z < 0.0f ? 1.0f : -1.0f) * sqrtf(1.0f - s2));
}

/* A zoom of the sphere about an axis for the chi-square grid, so that a
 * lobe of width ~alpha spreads over many cells: on the plain grid a
 * 0.05-roughness lobe lies in one cell, and a cap of cells about it costs
 * the integration minutes. The zoomed direction is a smooth bijection of
 * the sampled one, so the test is the same test. The map keeps the azimuth
 * about the axis and moves the area coordinate u = sin^2(theta / 2) in
 * [0, 1] (dw = 2 du dphi) to
 *   u' = h(u) = W m^2 u / (1 + (m^2 - 1) u) + (1 - W) u,
 * half the stereographic zoom tan(theta'/2) = m tan(theta/2) and half the
 * identity: smooth and increasing, it magnifies areas by h'(0) ~ m^2 / 2
 * at the axis but shrinks them by no more than h'(1) ~ 1 / 2 elsewhere, so
 * a broad lobe beside a narrow one (plastic) keeps its cells. The pdf of
 * the zoomed direction is pdf(w) / h'(u). m = 1 is the identity. */
#define ZOOM_W 0.5

struct zoom {
	double t[3], b[3], a[3];
	double m;
};

static void zoom_init(struct zoom *z, rd_vec3 axis, double m)
{
	rd_vec3 t, b;

	axis = rd_v3_norm(axis);
	rd_v3_basis(axis, &t, &b);
	z->t[0] = t.x, z->t[1] = t.y, z->t[2] = t.z;
	z->b[0] = b.x, z->b[1] = b.y, z->b[2] = b.z;
	z->a[0] = axis.x, z->a[1] = axis.y, z->a[2] = axis.z;
	z->m = m;
}

static double zoom_h(double u, double m2)
{
	return ZOOM_W * m2 * u / (1.0 + (m2 - 1.0) * u) + (1.0 - ZOOM_W) * u;
}

static double zoom_dh(double u, double m2)
{
	double d = 1.0 + (m2 - 1.0) * u;

	return ZOOM_W * m2 / (d * d) + (1.0 - ZOOM_W);
}

/* u from u' = h(u): the root in [0, 1] of
 * (1 - W)(m^2 - 1) u^2 + (W m^2 + 1 - W - u' (m^2 - 1)) u - u' = 0 */
static double zoom_h_inv(double v, double m2)
{
	double qa = (1.0 - ZOOM_W) * (m2 - 1.0);
	double qb = ZOOM_W * m2 + (1.0 - ZOOM_W) - v * (m2 - 1.0);
	double disc = sqrt(qb * qb + 4.0 * qa * v);

	if (qa == 0.0)
		return v / qb;
	return qb > 0.0 ? 2.0 * v / (qb + disc) : (disc - qb) / (2.0 * qa);
}

/* Forward (inv = 0) or back, into o; *dens gets dw_out / dw_in */
static void zoom_map(const struct zoom *z, rd_vec3 w, int inv, double o[3],
		     double *dens)
{
	double v[3] = {w.x, w.y, w.z}, x = 0, y = 0, c = 0, s, u, uo, m2;
	double co, so;
	int i;

	if (z->m == 1.0) { /* exactly the identity */
		for (i = 0; i < 3; i++)
			o[i] = v[i];
		*dens = 1.0;
		return;
	}
	for (i = 0; i < 3; i++) {
		x += v[i] * z->t[i];
		y += v[i] * z->b[i];
		c += v[i] * z->a[i];
	}
	s = sqrt(x * x + y * y);
	c = fmin(fmax(c, -1.0), 1.0);
	if (s > 0.0) {
		x /= s;
		y /= s;
	} else {
		x = 1.0;
		y = 0.0;
	}
	/* u = (1 - c) / 2, near the axis as s^2 / (2 (1 + c)) */
	u = c > 0.0 ? s * s / (2.0 * (1.0 + c)) : 0.5 * (1.0 - c);
	u = fmin(u, 1.0);
	m2 = z->m * z->m;
	if (!inv) {
		uo = zoom_h(u, m2);
		*dens = zoom_dh(u, m2);
	} else {
		uo = zoom_h_inv(u, m2);
		*dens = 1.0 / zoom_dh(uo, m2);
	}
	uo = fmin(fmax(uo, 0.0), 1.0);
	co = 1.0 - 2.0 * uo;
	so = 2.0 * sqrt(uo * (1.0 - uo));
	for (i = 0; i < 3; i++)
		o[i] = co * z->a[i] + so * (x * z->t[i] + y * z->b[i]);
}

/* The pdfs of rd_bsdf_eval again, in double (for the chi-square's
 * rounding correction, see chi_pdf; and a second check of eval's) */

static double ref_alpha(float alpha)
{
	return alpha >= 1e-4f ? fmin(alpha, 1.0) : 1e-4;
}

static double ref_ior(float ior)
{
	return ior > 0.0f && isfinite(ior) ? fmin(fmax(ior, 1.0 / 16), 16.0)
					   : 1.0;
}

static double ref_fresnel(double ci, double eta)
{
	double e = ci < 0.0 ? 1.0 / eta : eta, c = fmin(fabs(ci), 1.0);
	double s2t = (1.0 - c) * (1.0 + c) / (e * e), ct, rs, rp;

	if (s2t >= 1.0)
		return 1.0;
	ct = sqrt(1.0 - s2t);
	rs = (c - e * ct) / (c + e * ct);
	rp = (e * c - ct) / (e * c + ct);
	return 0.5 * (rs * rs + rp * rp);
}

static double ref_dot(const double a[3], const double b[3])
{
	return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double ref_ggx_d(const double h[3], double a2)
{
	double t = (h[0] * h[0] + h[1] * h[1]) / a2 + h[2] * h[2];

	return h[2] > 0.0 ? 1.0 / (PI_D * a2 * t * t) : 0.0;
}

/* G1(w) D(h) / |w.z| = 2 D / (|w.z| + sqrt(w.z^2 + a^2 (w.x^2 + w.y^2))) */
static double ref_vndf_over_cos(const double h[3], const double w[3], double a2)
{
	double aw = sqrt(w[2] * w[2] + a2 * (w[0] * w[0] + w[1] * w[1]));

	return 2.0 * ref_ggx_d(h, a2) / (fabs(w[2]) + aw);
}

/* The half vector normalize(e wi + wo) turned to +z; returns |.|^2 */
static double ref_half(const double wo[3], const double wi[3], double e,
		       double h[3])
{
	double l2, k;
	int i;

	for (i = 0; i < 3; i++)
		h[i] = e * wi[i] + wo[i];
	l2 = ref_dot(h, h);
	k = l2 > 0.0 ? (h[2] < 0.0 ? -1.0 : 1.0) / sqrt(l2) : 0.0;
	for (i = 0; i < 3; i++)
		h[i] *= k;
	return l2;
}

static double ref_pdf(const struct rd_bsdf *b, rd_vec3 wof,
		      const double wi_in[3])
{
	double wo[3] = {wof.x, wof.y, wof.z}, wi[3], h[3];
	double a = ref_alpha(b->alpha), a2 = a * a, ior = ref_ior(b->ior);
	double fo, amax, ps, l2, e, c, ci, f, lo, li;
	int i;

	/* unit in double keeping z, as eval's half vectors */
	for (i = 0; i < 3; i++)
		wi[i] = wi_in[i];
	lo = sqrt((1.0 - wo[2]) * (1.0 + wo[2]) /
		  (wo[0] * wo[0] + wo[1] * wo[1]));
	li = sqrt(fmax((1.0 - wi[2]) * (1.0 + wi[2]), 0.0) /
		  (wi[0] * wi[0] + wi[1] * wi[1]));
	for (i = 0; i < 2; i++) {
		wo[i] = isfinite(lo) ? wo[i] * lo : 0.0;
		wi[i] = isfinite(li) ? wi[i] * li : 0.0;
	}
	if (!(fabs(wo[2] * wi[2]) > 0.0))
		return 0.0;
	if (b->kind == RD_BSDF_DIELECTRIC) {
		int refl = wo[2] * wi[2] > 0.0;

		if (a < 1e-3 || fabs(ior - 1.0) < 1e-3)
			return 0.0;
		e = refl ? 1.0 : (wo[2] > 0.0 ? ior : 1.0 / ior);
		l2 = ref_half(wo, wi, e, h);
		if (!(l2 > 0.0))
			return 0.0;
		c = ref_dot(wo, h);
		ci = ref_dot(wi, h);
		if (!(c * wo[2] > 0.0) || !(ci * wi[2] > 0.0))
			return 0.0;
		f = ref_fresnel(c, ior);
		if (refl)
			return f * 0.25 * ref_vndf_over_cos(h, wo, a2);
		return (1.0 - f) * ref_vndf_over_cos(h, wo, a2) * fabs(c) *
		       fabs(ci) * e * e / l2;
	}
	/* the reflection-only kinds, two-sided */
	if (!(wo[2] * wi[2] > 0.0))
		return 0.0;
	if (wo[2] < 0.0) {
		wo[2] = -wo[2];
		wi[2] = -wi[2];
	}
	if (b->kind == RD_BSDF_LAMBERT)
		return wi[2] / PI_D;
	if (b->kind == RD_BSDF_CONDUCTOR) {
		if (a < 1e-3)
			return 0.0;
		ref_half(wo, wi, 1.0, h);
		return 0.25 * ref_vndf_over_cos(h, wo, a2);
	}
	/* plastic: the lobe choice by F(zo) and (1 - F(zo)) max(albedo) */
	ior = fmax(ior, 1.0);
	fo = ref_fresnel(wo[2], ior);
	amax = fmax(b->albedo.x, fmax(b->albedo.y, b->albedo.z));
	amax = fmin(fmax(amax, 0.0), 1.0);
	ps = fo + (1.0 - fo) * amax > 0.0 ? fo / (fo + (1.0 - fo) * amax) : 1.0;
	f = (1.0 - ps) * wi[2] / PI_D;
	if (a >= 1e-3) {
		ref_half(wo, wi, 1.0, h);
		f += ps * 0.25 * ref_vndf_over_cos(h, wo, a2);
	}
	return f;
}

/* Chi-square of rd_bsdf_sample against rd_bsdf_eval's pdf */

struct chi {
	struct rd_bsdf b; /* sampled */
	struct rd_bsdf
	    b_pdf; /* whose eval pdf is claimed (b, or a wrong one) */
	rd_vec3 wo;
	int lobe; /* 0: all; 1: reflection only; 2: transmission only */
	struct zoom z;
	struct rd_pcg32 rng; /* u0 */
	/* optional claimed pdf (the wrong-pdf tests) */
	double (*pdf_fn)(const struct chi *c, const double wi[3]);
	/* eval's pdf against ref_pdf at the grid's points */
	double ref_err;
	long ref_n, ref_zero;
};

static int lobe_ok(const struct chi *c, rd_vec3 wi)
{
	if (c->lobe == 1)
		return wi.z * c->wo.z > 0.0f;
	if (c->lobe == 2)
		return wi.z * c->wo.z < 0.0f;
	return 1;
}

/* Tallies eval's pdf p against ref_pdf's r; returns whether both are > 0 */
static int ref_compare(struct chi *c, double p, double r)
{
	if (!(r > 0.0) || !(p > 0.0)) {
		c->ref_zero += (r > 0.0) != (p > 0.0);
		return 0;
	}
	c->ref_n++;
	c->ref_err = fmax(c->ref_err, fabs(p / r - 1.0));
	return 1;
}

static rd_vec3 chi_sample(void *ctx, float u1, float u2, float *pdf, int *valid)
{
	struct chi *c = ctx;
	struct rd_bsdf_sample s;
	float u0 = rd_pcg32_unit(&c->rng);
	double dens, w[3];

	if (!rd_bsdf_sample(&c->b, c->wo, u0, u1, u2, &s) || s.delta ||
	    !lobe_ok(c, s.wi)) {
		*valid = 0;
		return rd_v3(0.0f, 0.0f, 1.0f);
	}
	/* On the plain grid the library checks the sample's pdf against
	 * eval's at the same direction (and ref_pdf is checked here). Zoomed,
	 * *pdf stays unset: the round trip through the zoom and float moves wi
	 * by ~1e-7, which a 0.05-roughness lobe at grazing angles turns into
	 * ~1e-3 of its pdf, the library's tolerance; chi_pdf checks eval
	 * against ref_pdf there, and test_sample_eval_consistency the sample
	 * against eval. */
	zoom_map(&c->z, s.wi, 0, w, &dens);
	if (c->z.m == 1.0) {
		double wd[3] = {s.wi.x, s.wi.y, s.wi.z};

		ref_compare(c, s.pdf, ref_pdf(&c->b, c->wo, wd));
		*pdf = (float)(s.pdf / dens);
	}
	return rd_v3((float)w[0], (float)w[1], (float)w[2]);
}

/* The integrand: eval's pdf at the float direction nearest the grid's
 * point, and on a zoomed grid times ref_pdf(point) / ref_pdf(that float
 * direction). The factor (1 within ~1e-3) takes out the rounding of the
 * direction to float: a 0.05-roughness lobe's pdf changes by ~5e-4 of
 * itself between neighbouring float directions at grazing angles, and the
 * library integrates cells to 1e-10 absolute, so without it it chases
 * rounding for minutes. Any error of eval's pdf stays in. */
static double chi_pdf(void *ctx, rd_vec3 w)
{
	struct chi *c = ctx;
	double dens, wd[3], wf[3], rd, rf;
	volatile float q[3];
	rd_vec3 wi;
	float p = 0.0f;
	int i;

	zoom_map(&c->z, w, 1, wd, &dens);
	/* volatile: GCC 12.2 at -O2 (SLP vectorizer) folded the round trip
	 * (double)(float)wd[i] below to wd[i] for two of the three */
	for (i = 0; i < 3; i++)
		q[i] = (float)wd[i];
	wi = rd_v3(q[0], q[1], q[2]);
	for (i = 0; i < 3; i++)
		wf[i] = q[i];
	if (!lobe_ok(c, wi))
		return 0.0;
	if (c->pdf_fn)
		return c->pdf_fn(c, wd) * dens;
	rd_bsdf_eval(&c->b_pdf, c->wo, wi, &p);
	if (c->z.m == 1.0)
		return p * dens; /* not noisy enough to matter */
	rf = ref_pdf(&c->b_pdf, c->wo, wf);
	if (!ref_compare(c, p, rf))
		return p * dens;
	rd = ref_pdf(&c->b_pdf, c->wo, wd);
	return p * (rd / rf) * dens;
}

/* The zoom factor for alpha: a narrow lobe's core, tan(theta) < 2 alpha,
 * to u' ~ 0.2 (a fifth of the sphere). Lobes from roughness 0.3 (alpha
 * 0.09) up span several cells of the plain grid, which is much cheaper to
 * integrate: about +-z the horizon, where reflection lobes drop to 0, is a
 * ring boundary, while it cuts through the cells of a zoomed grid (the
 * factor is the cheapest of 0.1 .. 3.2 / alpha, 0.35 s a test at grazing
 * angles against 40 s at 0.1 / alpha). */
static double zoom_for(float alpha)
{
	if (!(alpha >= RD_BSDF_ALPHA_DELTA) || alpha > 0.02f)
		return 1.0; /* delta lobes' samples are dropped anyway */
	return 0.8 / alpha;
}

static void chi_setup(struct chi *c, const struct rd_bsdf *b, rd_vec3 wo,
		      int lobe, unsigned seed)
{
	float e = wo.z < 0.0f ? 1.0f / b->ior : b->ior;
	int tir = (1.0f - wo.z * wo.z) / (e * e) >= 1.0f;
	double m = zoom_for(b->alpha);
	rd_vec3 axis;

	memset(c, 0, sizeof(*c));
	c->b = *b;
	c->b_pdf = *b;
	c->wo = wo;
	c->lobe = lobe;
	if (b->kind == RD_BSDF_LAMBERT || (lobe == 2 && tir))
		m = 1.0; /* beyond the critical angle only tilted microfacets
			    let light out, in a band above the horizon */
	if (m == 1.0)	 /* the plain grid, its pole on the lobe's side */
		axis = rd_v3(0.0f, 0.0f,
			     (wo.z < 0.0f) != (lobe == 2) ? -1.0f : 1.0f);
	else
		axis = smooth_lobe_dir(wo, b->ior, lobe == 2);
	zoom_init(&c->z, axis, m);
	rd_pcg32_seed(&c->rng, seed, 77);
}

/* Runs one test; returns its p-value and prints the report */
static double chi_run(struct chi *c, const char *what, unsigned seed,
		      struct rd_chisq_result *res)
{
	struct rd_chisq_opts o;
	double p;

	memset(&o, 0, sizeof(o));
	o.axis = rd_v3((float)c->z.a[0], (float)c->z.a[1], (float)c->z.a[2]);
	/* 512 cells: a lobe of roughness >= 0.3 spans several on the plain
	 * grid, a zoomed one many; the cost of the integration is in the
	 * cells that the horizon or a lobe's edge cuts, so it goes with
	 * n_phi, as does the power */
	o.n_theta = 16;
	o.n_phi = 32;
	p = rd_chisq_sphere(N_CHI_SAMPLES, chi_sample, chi_pdf, c, seed, &o,
			    res, report, sizeof(report));
	printf("  %s: %s; eval vs double pdf: max rel %.2g, %ld/%ld zero on "
	       "one side\n",
	       what, report, c->ref_err, c->ref_zero, c->ref_n);
	return p;
}

/* A test counted in N_CHISQ: passes at the per-test alpha, with the pdf
 * integral equal to the fraction of samples kept */
static double chi_expect_pass(struct chi *c, const char *what, unsigned seed)
{
	struct rd_chisq_result res;
	double p = chi_run(c, what, seed, &res);
	double frac = (double)res.n_valid / N_CHI_SAMPLES;

	n_chisq_run++;
	CHECK(p >= rd_chisq_alpha(N_CHISQ));
	/* eval's pdf is the formula (zero on one side only at the edges of
	 * the support, where the integration crowds its points) */
	CHECK(c->ref_err <= 1e-4);
	CHECK(c->ref_zero <= c->ref_n / 1000);
	if (c->z.m == 1.0)
		CHECK(res.n_pdf_mismatch == 0);
	/* binomial: 5 sd of the kept fraction, and the integration's slack */
	CHECK_NEAR(res.pdf_integral, frac,
		   5.0 * sqrt(frac * (1.0 - frac) / N_CHI_SAMPLES) + 1e-4);
	return p;
}

static void test_chisq_lambert(void)
{
	struct rd_bsdf b = bsdf_make(RD_BSDF_LAMBERT, 0.0f);
	struct chi c;
	double p1, p2;

	chi_setup(&c, &b, dir_cos(0.5f, 0.3f), 0, 1);
	p1 = chi_expect_pass(&c, "lambert wo.z 0.5", 1000);
	chi_setup(&c, &b, dir_cos(-0.3f, 2.0f), 0, 2);
	p2 = chi_expect_pass(&c, "lambert wo.z -0.3", 1001);
	printf("  smallest p %.4g\n", fmin(p1, p2));
}

/* The reflection-only BSDFs over roughness x wo, and two wo from below */
static void chisq_reflection(enum rd_bsdf_kind kind, unsigned seed)
{
	double pmin = 1.0;
	char what[96];
	int i, j;

	for (i = 0; i < N_ROUGH; i++)
		for (j = 0; j < N_WO + (i < 2 ? 1 : 0); j++) {
			struct rd_bsdf b = bsdf_make(kind, roughs[i]);
			float cz = j < N_WO ? wo_cos[j] : -0.5f;
			struct chi c;
			double p;

			if (kind == RD_BSDF_CONDUCTOR && i % 2)
				bsdf_gold(&b); /* else Schlick */
			chi_setup(&c, &b, dir_cos(cz, 0.3f + (float)j), 0,
				  seed + (unsigned)(i * 10 + j));
			snprintf(what, sizeof(what), "%s r %.2f wo.z %.2f",
				 kind_name(kind), roughs[i], cz);
			p = chi_expect_pass(
			    &c, what, seed + 500 + (unsigned)(i * 10 + j));
			pmin = fmin(pmin, p);
		}
	printf("  smallest p %.4g\n", pmin);
}

static void test_chisq_conductor(void)
{
	chisq_reflection(RD_BSDF_CONDUCTOR, 2000);
}

static void test_chisq_plastic(void)
{
	struct rd_bsdf b = bsdf_make(RD_BSDF_PLASTIC, 0.0f);
	struct chi c;

	chisq_reflection(RD_BSDF_PLASTIC, 3000);
	/* a smooth coat: the diffuse lobe alone (delta samples dropped) */
	chi_setup(&c, &b, dir_cos(0.3f, 1.0f), 0, 3);
	chi_expect_pass(&c, "plastic smooth coat wo.z 0.3", 3900);
	chi_setup(&c, &b, dir_cos(-0.9f, 1.0f), 0, 4);
	chi_expect_pass(&c, "plastic smooth coat wo.z -0.9", 3901);
}

/* Both sides; at roughness 0.05 each lobe on its own grid, zoomed about
 * its smooth direction (about the mirror one where all of it is
 * internally reflected) */
static void test_chisq_dielectric(void)
{
	double pmin = 1.0;
	char what[128];
	int i, j, side, lobe;

	for (i = 0; i < N_ROUGH; i++)
		for (j = 0; j < N_WO; j++)
			for (side = 0; side < 2; side++)
				for (lobe = i ? 0 : 1; lobe <= (i ? 0 : 2);
				     lobe++) {
					struct rd_bsdf b = bsdf_make(
					    RD_BSDF_DIELECTRIC, roughs[i]);
					float cz =
					    side ? -wo_cos[j] : wo_cos[j];
					unsigned k =
					    (unsigned)(i * 100 + j * 10 +
						       side * 3 + lobe);
					const char *ln[] = {"", " reflection",
							    " transmission"};
					struct chi c;
					double p;

					chi_setup(&c, &b,
						  dir_cos(cz, 0.5f + (float)j),
						  lobe, 4000 + k);
					snprintf(
					    what, sizeof(what),
					    "dielectric r %.2f wo.z %.2f%s",
					    roughs[i], cz, ln[lobe]);
					p = chi_expect_pass(&c, what, 5000 + k);
					pmin = fmin(pmin, p);
				}
	printf("  smallest p %.4g\n", pmin);
}

/* The classic (not visible) normal-distribution pdf D(h) h.z / (4 wo.h)
 * of GGX reflection, normalised over the whole sphere of h */
static double ndf_reflect_pdf(const struct chi *c, const double wi[3])
{
	double a2 = (double)c->b.alpha * c->b.alpha;
	double h[3] = {c->wo.x + wi[0], c->wo.y + wi[1], c->wo.z + wi[2]};
	double l = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]), t, d, oh;

	if (!(wi[2] > 0.0) || !(l > 0.0))
		return 0.0;
	h[0] /= l, h[1] /= l, h[2] /= l;
	oh = c->wo.x * h[0] + c->wo.y * h[1] + c->wo.z * h[2];
	t = (h[0] * h[0] + h[1] * h[1]) / a2 + h[2] * h[2];
	d = 1.0 / (PI_D * a2 * t * t);
	return oh > 0.0 ? d * h[2] / (4.0 * oh) : 0.0;
}

/* Each wrong pdf is rejected at the per-test alpha */
static void test_chisq_rejects_wrong_pdf(void)
{
	struct rd_bsdf b = bsdf_make(RD_BSDF_CONDUCTOR, 0.3f);
	struct rd_chisq_result res;
	struct chi c;
	double p;

	/* alpha 10% too large */
	chi_setup(&c, &b, dir_cos(0.5f, 0.3f), 0, 5);
	c.b_pdf.alpha *= 1.1f;
	p = chi_run(&c, "conductor r 0.3, pdf of alpha * 1.1", 6000, &res);
	CHECK(p < rd_chisq_alpha(N_CHISQ));

	/* VNDF samples against the NDF-sampling pdf */
	b = bsdf_make(RD_BSDF_CONDUCTOR, 0.7f);
	chi_setup(&c, &b, dir_cos(0.3f, 0.3f), 0, 6);
	c.pdf_fn = ndf_reflect_pdf;
	p = chi_run(&c, "conductor r 0.7 wo.z 0.3, NDF pdf", 6001, &res);
	CHECK(p < rd_chisq_alpha(N_CHISQ));

	/* refraction through ior 1.5 against the pdf for 1.45 */
	b = bsdf_make(RD_BSDF_DIELECTRIC, 0.3f);
	chi_setup(&c, &b, dir_cos(0.6f, 0.3f), 2, 7);
	c.b_pdf.ior = 1.45f;
	p = chi_run(&c, "dielectric r 0.3 transmission, pdf of ior 1.45", 6002,
		    &res);
	CHECK(p < rd_chisq_alpha(N_CHISQ));

	/* rough 0.05: the pdf of roughness 0.052 (alpha 8% larger) */
	b = bsdf_make(RD_BSDF_CONDUCTOR, 0.05f);
	chi_setup(&c, &b, dir_cos(0.7f, 0.3f), 0, 8);
	c.b_pdf.alpha = 0.052f * 0.052f;
	p = chi_run(&c, "conductor r 0.05, pdf of r 0.052", 6003, &res);
	CHECK(p < rd_chisq_alpha(N_CHISQ));
}

/* Fresnel */

static void test_fresnel_dielectric(void)
{
	float crit = sqrtf(1.0f - 1.0f / (1.5f * 1.5f)); /* cos asin(1/1.5) */
	int i;

	/* ((n - 1) / (n + 1))^2 = 0.04 at normal incidence, both sides */
	CHECK_NEAR(rd_bsdf_fresnel_dielectric(1.0f, 1.5f), 0.04, 1e-7);
	CHECK_NEAR(rd_bsdf_fresnel_dielectric(-1.0f, 1.5f), 0.04, 1e-7);
	CHECK_NEAR(rd_bsdf_fresnel_dielectric(1.0f, 1.0f), 0.0, 0);
	CHECK_NEAR(rd_bsdf_fresnel_dielectric(0.0f, 1.5f), 1.0, 0);
	/* Brewster's angle tan(theta) = n: Rp = 0, so F = Rs / 2, and
	 * Rs = ((cos i - n cos t) / (cos i + n cos t))^2 there = 0.0739645 */
	CHECK_NEAR(rd_bsdf_fresnel_dielectric(1.0f / sqrtf(1.0f + 2.25f), 1.5f),
		   0.5 * 0.147928994, 1e-6);
	/* total internal reflection from inside beyond asin(1/1.5) */
	CHECK_NEAR(rd_bsdf_fresnel_dielectric(-crit * 0.999f, 1.5f), 1.0, 0);
	CHECK_NEAR(rd_bsdf_fresnel_dielectric(-0.05f, 1.5f), 1.0, 0);
	CHECK(rd_bsdf_fresnel_dielectric(-crit * 1.001f, 1.5f) < 1.0f);
	/* the same interface from both sides of a refracted pair */
	for (i = 1; i <= 9; i++) {
		float ci = 0.1f * (float)i;
		float ct = sqrtf(1.0f - (1.0f - ci * ci) / 2.25f);

		CHECK_NEAR(rd_bsdf_fresnel_dielectric(ci, 1.5f),
			   rd_bsdf_fresnel_dielectric(-ct, 1.5f), 2e-6);
	}
}

/* |r_s|^2 and |r_p|^2 with complex arithmetic (Born & Wolf) */
static double fresnel_complex_ref(double c, double n, double k)
{
	double complex eta = n + I * k, e2 = eta * eta;
	double s2 = 1.0 - c * c;
	double complex ct = csqrt(e2 - s2); /* eta cos(theta_t) */
	double complex rs = (c - ct) / (c + ct);
	double complex rp = (e2 * c - ct) / (e2 * c + ct);

	return 0.5 * (creal(rs * conj(rs)) + creal(rp * conj(rp)));
}

static void test_fresnel_conductor(void)
{
	/* gold and aluminium, RGB (fits of Johnson and Christy's gold and
	 * Rakic's aluminium used by many renderers) */
	const rd_vec3 n_au = {0.143f, 0.374f, 1.442f},
		      k_au = {3.983f, 2.386f, 1.603f};
	const rd_vec3 n_al = {1.657f, 0.880f, 0.521f},
		      k_al = {9.224f, 6.270f, 4.837f};
	const rd_vec3 *ns[2] = {&n_au, &n_al}, *ks[2] = {&k_au, &k_al};
	int m, ch, i;

	for (m = 0; m < 2; m++) {
		rd_vec3 f = rd_bsdf_fresnel_conductor(1.0f, *ns[m], *ks[m]);

		/* ((n - 1)^2 + k^2) / ((n + 1)^2 + k^2) at normal incidence */
		for (ch = 0; ch < 3; ch++) {
			double n = v3_at(*ns[m], ch), k = v3_at(*ks[m], ch);
			double ref = ((n - 1) * (n - 1) + k * k) /
				     ((n + 1) * (n + 1) + k * k);

			CHECK_NEAR(v3_at(f, ch), ref, 1e-6);
		}
		printf("  %s at normal incidence: %.5f %.5f %.5f\n",
		       m ? "aluminium" : "gold", f.x, f.y, f.z);
		/* every angle against complex arithmetic; 1 at grazing */
		for (i = 0; i <= 20; i++) {
			float c = 0.05f * (float)i;
			rd_vec3 g =
			    rd_bsdf_fresnel_conductor(c, *ns[m], *ks[m]);

			for (ch = 0; ch < 3; ch++)
				CHECK_NEAR(
				    v3_at(g, ch),
				    fresnel_complex_ref(c, v3_at(*ns[m], ch),
							v3_at(*ks[m], ch)),
				    2e-6);
		}
	}
	/* gold's measured reflectance at normal incidence, red: ~0.95 */
	CHECK(rd_bsdf_fresnel_conductor(1.0f, n_au, k_au).x > 0.9f);
	/* a dielectric index with k = 0 gives the dielectric value */
	CHECK_NEAR(rd_bsdf_fresnel_conductor(0.6f, rd_v3(1.5f, 1.5f, 1.5f),
					     rd_v3(0, 0, 0))
		       .x,
		   rd_bsdf_fresnel_dielectric(0.6f, 1.5f), 1e-6);
}

/* The smooth lobes */

static void test_smooth_dielectric(void)
{
	struct rd_bsdf b = bsdf_make(RD_BSDF_DIELECTRIC, 0.0f);
	float crit = asinf(1.0f / 1.5f);
	struct rd_bsdf_sample r, t;
	int i, side;

	CHECK(rd_bsdf_is_delta(&b));
	/* normal incidence: 4% reflected */
	CHECK(rd_bsdf_sample(&b, rd_v3(0, 0, 1), 0.039f, 0.5f, 0.5f, &r));
	CHECK(!r.transmit && r.delta && r.eta == 1.0f);
	CHECK_NEAR(r.pdf, 0.04, 1e-7);
	CHECK(rd_bsdf_sample(&b, rd_v3(0, 0, 1), 0.041f, 0.5f, 0.5f, &t));
	CHECK(t.transmit && t.delta && t.wi.z == -1.0f);
	CHECK_NEAR(t.pdf, 0.96, 1e-7);
	CHECK_NEAR(t.eta, 1.5, 0);
	CHECK_NEAR(t.weight.x, 1.0 / 2.25, 1e-7); /* radiance into glass */

	/* the furnace: P(R) + P(T) = 1 and R + T = 1 once eta^2 is undone,
	 * from both sides over all angles; Snell's law; TIR from inside */
	for (side = 0; side < 2; side++)
		for (i = 0; i <= 200; i++) {
			float th = (float)(0.5 * PI_D) * (float)i / 200.0f;
			float c = fmaxf(cosf(th), 0.0f);
			rd_vec3 wo = dir_cos(side ? -c : c, 0.7f);
			int ok_r, ok_t;

			if (wo.z == 0.0f)
				continue;
			ok_r = rd_bsdf_sample(&b, wo, 0.0f, 0.5f, 0.5f, &r);
			ok_t = rd_bsdf_sample(&b, wo, ONE_MINUS_ULP, 0.5f, 0.5f,
					      &t);
			CHECK(ok_r && !r.transmit);
			CHECK_NEAR(r.weight.x, 1.0, 0);
			CHECK_NEAR(r.wi.z, wo.z, 0);
			if (side && th > crit * 1.0001f) {
				CHECK(!t.transmit && t.pdf == 1.0f);
				continue;
			}
			if (!ok_t || !t.transmit) {
				/* grazing: F rounds to 1 */
				CHECK(r.pdf >= 1.0f - 1e-6f);
				continue;
			}
			CHECK_NEAR(r.pdf + t.pdf, 1.0, 1e-6);
			CHECK_NEAR(r.pdf * r.weight.x +
				       t.pdf * t.weight.x * t.eta * t.eta,
				   1.0, 1e-6);
			CHECK_NEAR(rd_v3_len(t.wi), 1.0, 1e-6);
			/* n_o sin(theta_o) = n_i sin(theta_i), opposite side */
			CHECK_NEAR(sqrtf(wo.x * wo.x + wo.y * wo.y),
				   t.eta *
				       sqrtf(t.wi.x * t.wi.x + t.wi.y * t.wi.y),
				   2e-6);
			CHECK(t.wi.x * wo.x <= 0.0f && t.wi.z * wo.z < 0.0f);
			CHECK_NEAR(t.eta, side ? 1.0 / 1.5 : 1.5, 1e-7);
		}
	/* just inside the critical angle some light still leaves */
	CHECK(rd_bsdf_sample(&b, dir_cos(-cosf(crit * 0.999f), 0.0f),
			     ONE_MINUS_ULP, 0.5f, 0.5f, &t) &&
	      t.transmit);
	CHECK(rd_bsdf_sample(&b, dir_cos(-cosf(crit * 1.001f), 0.0f),
			     ONE_MINUS_ULP, 0.5f, 0.5f, &t) &&
	      !t.transmit && t.pdf == 1.0f);
	/* eval of a delta lobe is 0 */
	{
		float p = 1.0f;
		rd_vec3 f =
		    rd_bsdf_eval(&b, rd_v3(0, 0, 1), rd_v3(0, 0, 1), &p);

		CHECK(f.x == 0.0f && p == 0.0f);
	}
}

static void test_smooth_conductor(void)
{
	struct rd_bsdf b = bsdf_make(RD_BSDF_CONDUCTOR, 0.0f);
	struct rd_bsdf_sample s;
	int i;

	b.albedo = rd_v3(1.0f, 1.0f, 1.0f);
	CHECK(rd_bsdf_is_delta(&b));
	/* F0 = 1 reflects exactly 1 at every angle, on both sides */
	for (i = -100; i <= 100; i++) {
		rd_vec3 wo = dir_cos(0.01f * (float)i, 1.1f);

		if (i == 0)
			continue;
		CHECK(rd_bsdf_sample(&b, wo, 0.5f, 0.3f, 0.7f, &s));
		CHECK(s.weight.x == 1.0f && s.weight.y == 1.0f &&
		      s.weight.z == 1.0f);
		CHECK(s.delta && !s.transmit && s.pdf == 1.0f);
		CHECK(s.wi.x == -wo.x && s.wi.y == -wo.y && s.wi.z == wo.z);
	}
	/* gold's mirror reflects its Fresnel */
	bsdf_gold(&b);
	CHECK(rd_bsdf_sample(&b, dir_cos(0.6f, 0.0f), 0.5f, 0.5f, 0.5f, &s));
	CHECK_NEAR(s.weight.y, rd_bsdf_fresnel_conductor(0.6f, b.eta, b.k).y,
		   0);
	/* the smallest rough alpha is not delta */
	b.alpha = RD_BSDF_ALPHA_DELTA;
	CHECK(!rd_bsdf_is_delta(&b));
	b.alpha = RD_BSDF_ALPHA_DELTA * 0.99f;
	CHECK(rd_bsdf_is_delta(&b));
}

static void test_is_delta(void)
{
	struct rd_bsdf b = bsdf_make(RD_BSDF_LAMBERT, 0.0f);

	CHECK(!rd_bsdf_is_delta(&b));
	b = bsdf_make(RD_BSDF_PLASTIC, 0.0f);
	CHECK(!rd_bsdf_is_delta(&b)); /* the diffuse base */
	b = bsdf_make(RD_BSDF_DIELECTRIC, 0.5f);
	CHECK(!rd_bsdf_is_delta(&b));
	b.ior = 1.0f; /* index-matched: passes straight through */
	CHECK(rd_bsdf_is_delta(&b));
	b = bsdf_make(RD_BSDF_CONDUCTOR, 0.5f);
	CHECK(!rd_bsdf_is_delta(&b));
}

/* Sample / eval agreement */

struct agree {
	long n, bad_w, bad_p, bad_geom;
	double worst_w, worst_p;
};

/* n samples of b at wo against eval */
static void agree_run(const struct rd_bsdf *b, rd_vec3 wo, int n,
		      struct rd_pcg32 *rng, struct agree *a)
{
	int m;

	for (m = 0; m < n; m++) {
		struct rd_bsdf_sample s;
		float u0 = rd_pcg32_unit(rng), u1 = rd_pcg32_unit(rng);
		float u2 = rd_pcg32_unit(rng), pe;
		rd_vec3 f, w;
		double e;

		if (!rd_bsdf_sample(b, wo, u0, u1, u2, &s))
			continue;
		if (fabsf(rd_v3_len(s.wi) - 1.0f) > 1e-5f ||
		    s.transmit != (s.wi.z * wo.z < 0.0f) ||
		    (!s.transmit && s.eta != 1.0f))
			a->bad_geom++;
		if (s.delta)
			continue;
		a->n++;
		f = rd_bsdf_eval(b, wo, s.wi, &pe);
		w = rd_v3_scale(f, fabsf(s.wi.z) / pe);
		e = rel_diff(pe, s.pdf);
		a->worst_p = fmax(a->worst_p, e);
		a->bad_p += e > 1e-3;
		e = fmax(
		    rel_diff(w.x, s.weight.x),
		    fmax(rel_diff(w.y, s.weight.y), rel_diff(w.z, s.weight.z)));
		if (!(pe > 0.0f))
			e = 1.0;
		a->worst_w = fmax(a->worst_w, e);
		a->bad_w += e > 1e-3;
	}
}

/* eval(wo, wi) |cos| / pdf is the sample's weight and eval's pdf its pdf
 * (relative 1e-3), for every kind, roughness 0.032 (alpha 1e-3, the
 * smallest rough one) to 1 and wo of both sides */
static void test_sample_eval_consistency(void)
{
	const float rs[] = {0.032f, 0.05f, 0.3f, 0.7f, 1.0f};
	struct agree a = {0, 0, 0, 0, 0.0, 0.0};
	struct rd_pcg32 rng;
	int k, i, j;

	rd_pcg32_seed(&rng, 99, 5);
	for (k = 0; k < 4; k++)
		for (i = 0; i < 5; i++)
			for (j = 0; j < 2 * N_WO; j++) {
				struct rd_bsdf b =
				    bsdf_make(all_kinds[k], rs[i]);
				float cz =
				    wo_cos[j / 2] * (j % 2 ? -1.0f : 1.0f);

				if (all_kinds[k] == RD_BSDF_CONDUCTOR && i % 2)
					bsdf_gold(&b);
				agree_run(&b, dir_cos(cz, (float)j), 2000, &rng,
					  &a);
			}
	printf("  %ld non-delta samples: worst relative error of the pdf "
	       "%.3g, of the weight %.3g (tolerance 1e-3)\n",
	       a.n, a.worst_p, a.worst_w);
	CHECK(a.n > 200000);
	CHECK(a.bad_p == 0);
	CHECK(a.bad_w == 0);
	CHECK(a.bad_geom == 0);
}

/* |f(wo, wi) t - f(wi, wo)| relative, t = eta^2 through the surface */
static double recip_err(const struct rd_bsdf *b, rd_vec3 wo, rd_vec3 wi,
			long *nonzero)
{
	float e = wo.z > 0.0f ? b->ior : 1.0f / b->ior; /* n_wi / n_wo */
	rd_vec3 f1 = rd_bsdf_eval(b, wo, wi, NULL);
	rd_vec3 f2 = rd_bsdf_eval(b, wi, wo, NULL);

	if (wo.z * wi.z < 0.0f)
		f1 = rd_v3_scale(f1, e * e);
	*nonzero += f1.x > 0.0f;
	return fmax(rel_diff(f1.x, f2.x), rel_diff(f1.z, f2.z));
}

/* Reciprocity: f(wo, wi) = f(wi, wo) for reflection, and
 * f(wo, wi) eta^2 = f(wi, wo) for transmission (eta = n_wi / n_wo), over
 * 5 x 5 elevations x 4 azimuths x both sides of each x roughness */
static void test_reciprocity(void)
{
	const float cs[] = {0.05f, 0.3f, 0.6f, 0.9f, 1.0f};
	const float dphi[] = {0.0f, 1.0f, 2.5f, 3.14159265f};
	const float rs[] = {0.05f, 0.3f, 0.7f, 1.0f};
	double worst[2] = {0.0, 0.0};
	long n = 0, nz = 0;
	int k, r, a;

	for (k = 0; k < 4; k++)
		for (r = 0; r < 4; r++)
			for (a = 0; a < 5 * 5 * 4 * 4; a++) {
				struct rd_bsdf b =
				    bsdf_make(all_kinds[k], rs[r]);
				int t = a & 1; /* wi on the other side */
				float so = a & 2 ? -1.0f : 1.0f;
				float si = t ? -so : so;
				rd_vec3 wo = dir_cos(so * cs[a / 4 % 5], 0.4f);
				rd_vec3 wi = dir_cos(si * cs[a / 20 % 5],
						     0.4f + dphi[a / 100]);
				float e = wo.z > 0.0f ? 1.5f : 1.0f / 1.5f;

				/* the half vector in the plane: which way it
				 * turns to +z is rounding */
				if (t && fabsf(e * wi.z + wo.z) < 1e-3f)
					continue;
				worst[t] =
				    fmax(worst[t], recip_err(&b, wo, wi, &nz));
				n++;
			}
	printf("  %ld pairs (%ld nonzero), worst relative difference %.3g "
	       "for reflection, %.3g for transmission (tolerance 1e-5)\n",
	       n, nz, worst[0], worst[1]);
	CHECK(worst[0] <= 1e-5);
	CHECK(worst[1] <= 1e-5);
	CHECK(nz > n / 3);
}

/* Energy */

struct albedo {
	double mean, se;
};

/* The directional albedo \int f |cos| dwi (flux: transmission times
 * eta^2, undoing the radiance scaling), per channel, from the sampler */
static void albedo_sampled(const struct rd_bsdf *b, rd_vec3 wo, int n,
			   unsigned seed, int no_delta, struct albedo out[3])
{
	struct rd_pcg32 rng;
	double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
	int i, ch;

	rd_pcg32_seed(&rng, seed, 11);
	for (i = 0; i < n; i++) {
		struct rd_bsdf_sample sm;
		float u0 = rd_pcg32_unit(&rng), u1 = rd_pcg32_unit(&rng);
		float u2 = rd_pcg32_unit(&rng);

		if (!rd_bsdf_sample(b, wo, u0, u1, u2, &sm) ||
		    (no_delta && sm.delta))
			continue;
		for (ch = 0; ch < 3; ch++) {
			double v =
			    v3_at(sm.weight, ch) * (double)sm.eta * sm.eta;

			s[ch] += v;
			s2[ch] += v * v;
		}
	}
	for (ch = 0; ch < 3; ch++) {
		double m = s[ch] / n;

		out[ch].mean = m;
		out[ch].se = sqrt(fmax(s2[ch] / n - m * m, 0.0) / n);
	}
}

/* The same from eval alone, with uniformly distributed directions */
static void albedo_uniform(const struct rd_bsdf *b, rd_vec3 wo, int n,
			   unsigned seed, struct albedo out[3])
{
	struct rd_pcg32 rng;
	double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
	int i, ch;

	rd_pcg32_seed(&rng, seed, 13);
	for (i = 0; i < n; i++) {
		rd_vec3 wi = rd_sample_uniform_sphere(rd_pcg32_unit(&rng),
						      rd_pcg32_unit(&rng));
		rd_vec3 f = rd_bsdf_eval(b, wo, wi, NULL);
		double e2 = 1.0;

		if (wi.z * wo.z < 0.0f) {
			double e = wo.z > 0.0f ? b->ior : 1.0 / b->ior;

			e2 = e * e;
		}
		for (ch = 0; ch < 3; ch++) {
			double v = v3_at(f, ch) * fabs(wi.z) * 4.0 * PI_D * e2;

			s[ch] += v;
			s2[ch] += v * v;
		}
	}
	for (ch = 0; ch < 3; ch++) {
		double m = s[ch] / n;

		out[ch].mean = m;
		out[ch].se = sqrt(fmax(s2[ch] / n - m * m, 0.0) / n);
	}
}

/* One white BSDF's albedo at wo, checked: <= 1 + 3 se; exactly 1 for the
 * smooth white mirror and glass (every weight is 1, eta^2 undone); 1
 * within 4 se for the white Lambert and smooth-coated plastic. *z gets the
 * largest (albedo - 1) / se so far. */
static double energy_one(enum rd_bsdf_kind kind, float ior, float rough,
			 float cz, unsigned seed, double *z)
{
	struct rd_bsdf b = bsdf_make(kind, rough);
	struct albedo al[3];

	b.albedo = rd_v3(1.0f, 1.0f, 1.0f);
	b.ior = ior;
	albedo_sampled(&b, dir_cos(cz, 0.2f), N_ENERGY, seed, 0, al);
	if (al[0].se > 1e-9)
		*z = fmax(*z, (al[0].mean - 1.0) / al[0].se);
	if (!(al[0].mean <= 1.0 + 3.0 * al[0].se + 1e-6)) {
		printf("  %s r %.2f wo.z %.2f: albedo %.6f +- %.2g\n",
		       kind_name(kind), rough, cz, al[0].mean, al[0].se);
		CHECK(!"albedo above 1 + 3 se");
	}
	if (rough == 0.0f &&
	    (kind == RD_BSDF_CONDUCTOR || kind == RD_BSDF_DIELECTRIC))
		CHECK_NEAR(al[0].mean, 1.0, 1e-6);
	if (rough == 0.0f &&
	    (kind == RD_BSDF_LAMBERT || kind == RD_BSDF_PLASTIC))
		CHECK_NEAR(al[0].mean, 1.0, 4.0 * al[0].se + 1e-6);
	return al[0].mean;
}

/* White BSDFs (albedo, F0 and tint 1) over wo x roughness 0..1: the
 * directional albedo from N_ENERGY samples. Plastic at ior 1.3 too, where
 * the rough coat reflects most beyond F(zo) (see bsdf.c). */
static void test_energy(void)
{
	const float rs[] = {0.0f, 0.05f, 0.3f, 0.7f, 1.0f};
	const float cs[] = {0.05f, 0.3f, 0.7f, 1.0f, -0.3f, -0.8f};
	const struct {
		enum rd_bsdf_kind kind;
		float ior;
	} cases[] = {
	    {RD_BSDF_LAMBERT, 1.5f},	{RD_BSDF_CONDUCTOR, 1.5f},
	    {RD_BSDF_DIELECTRIC, 1.5f}, {RD_BSDF_PLASTIC, 1.5f},
	    {RD_BSDF_PLASTIC, 1.3f},
	};
	int c, r, w;

	for (c = 0; c < 5; c++) {
		enum rd_bsdf_kind kind = cases[c].kind;
		double z = -INFINITY;

		printf("  %s %.1f, largest albedo over wo by roughness:",
		       kind_name(kind), cases[c].ior);
		for (r = 0; r < (kind == RD_BSDF_LAMBERT ? 1 : 5); r++) {
			/* both sides; the two-sided kinds once below */
			int nw = kind == RD_BSDF_DIELECTRIC ? 6 : 5;
			double amax = 0.0;

			for (w = 0; w < nw; w++) {
				unsigned seed =
				    (unsigned)(c * 100 + r * 10 + w);

				amax = fmax(amax,
					    energy_one(kind, cases[c].ior,
						       rs[r], cs[w], seed, &z));
			}
			printf(" %.5f", amax);
		}
		printf("; largest (albedo - 1) / se %.2f\n", z);
	}
}

/* Lambert integrates to its albedo, from eval alone; the sampler's
 * albedo agrees with eval's integral for rough lobes */
static void test_albedo_eval(void)
{
	const struct {
		enum rd_bsdf_kind kind;
		float rough, cz;
	} cases[] = {
	    {RD_BSDF_LAMBERT, 0.0f, 0.6f},
	    {RD_BSDF_LAMBERT, 0.0f, -0.2f},
	    {RD_BSDF_CONDUCTOR, 0.3f, 0.5f},
	    {RD_BSDF_CONDUCTOR, 0.7f, 0.1f},
	    {RD_BSDF_CONDUCTOR, 1.0f, 0.9f},
	    {RD_BSDF_PLASTIC, 0.3f, 0.5f},
	    {RD_BSDF_PLASTIC, 1.0f, 0.2f},
	    {RD_BSDF_PLASTIC, 0.0f, 0.7f},
	    {RD_BSDF_DIELECTRIC, 0.7f, 0.5f},
	    {RD_BSDF_DIELECTRIC, 1.0f, -0.8f},
	    {RD_BSDF_DIELECTRIC, 0.7f, -0.3f},
	};
	int c, ch;

	for (c = 0; c < (int)(sizeof(cases) / sizeof(cases[0])); c++) {
		struct rd_bsdf b = bsdf_make(cases[c].kind, cases[c].rough);
		rd_vec3 wo = dir_cos(cases[c].cz, 0.9f);
		struct albedo as[3], au[3];

		albedo_uniform(&b, wo, N_ENERGY, 700 + (unsigned)c, au);
		/* eval leaves out delta lobes (the smooth coat) */
		albedo_sampled(&b, wo, N_ENERGY, 800 + (unsigned)c, 1, as);
		printf("  %s r %.1f wo.z %.1f: sampled %.5f %.5f %.5f, "
		       "eval %.5f %.5f %.5f (+- %.1g)\n",
		       kind_name(cases[c].kind), cases[c].rough, cases[c].cz,
		       as[0].mean, as[1].mean, as[2].mean, au[0].mean,
		       au[1].mean, au[2].mean, au[0].se);
		for (ch = 0; ch < 3; ch++) {
			double tol = 4.0 * sqrt(as[ch].se * as[ch].se +
						au[ch].se * au[ch].se);

			CHECK_NEAR(as[ch].mean, au[ch].mean, tol);
			if (cases[c].kind == RD_BSDF_LAMBERT) {
				CHECK_NEAR(au[ch].mean, v3_at(b.albedo, ch),
					   4.0 * au[ch].se);
				CHECK_NEAR(as[ch].mean, v3_at(b.albedo, ch),
					   1e-6);
			}
		}
	}
}

/* Finiteness */

static float pick(struct rd_pcg32 *rng, const float *v, int n)
{
	return v[rd_pcg32_next(rng) % (uint32_t)n];
}

static rd_vec3 random_dir(struct rd_pcg32 *rng)
{
	const float zs[] = {0.0f,   -0.0f,  1.0f,  -1.0f, 1e-7f,
			    -1e-7f, 1e-30f, 0.05f, -0.05f};
	float phi = 2.0f * (float)PI_D * rd_pcg32_unit(rng);
	uint32_t k = rd_pcg32_next(rng) % 4;

	if (k == 0)
		return dir_cos(pick(rng, zs, 9), phi);
	return rd_sample_uniform_sphere(rd_pcg32_unit(rng), rd_pcg32_unit(rng));
}

static void test_finite_random(void)
{
	const float alphas[] = {0.0f, 1e-9f, 1e-4f, 9.99e-4f, 1e-3f, 0.0025f,
				0.3f, 1.0f,  5.0f,  -1.0f,    NAN};
	const float iors[] = {1.0f,  1.0005f, 1.0011f, 1.5f,  0.7f, 2.4f,
			      16.0f, 100.0f,  0.0f,    -2.0f, NAN,  INFINITY};
	const float ch[] = {0.0f, 1.0f, 0.5f, 1e-6f, 2.0f};
	struct rd_pcg32 rng;
	long bad = 0, sampled = 0, i;

	rd_pcg32_seed(&rng, 4242, 1);
	for (i = 0; i < 100000; i++) {
		struct rd_bsdf b;
		struct rd_bsdf_sample s;
		rd_vec3 wo = random_dir(&rng), wi = random_dir(&rng), f;
		float pdf = -1.0f;
		float u[3];
		int j, ok;

		memset(&b, 0, sizeof(b));
		b.kind = (enum rd_bsdf_kind)(rd_pcg32_next(&rng) % 4);
		b.alpha = pick(&rng, alphas, 11);
		if (rd_pcg32_next(&rng) % 2)
			b.alpha = rd_pcg32_unit(&rng);
		b.ior = pick(&rng, iors, 12);
		b.albedo = rd_v3(pick(&rng, ch, 5), pick(&rng, ch, 5),
				 pick(&rng, ch, 5));
		b.tint = rd_v3(pick(&rng, ch, 5), 1.0f, 0.5f);
		if (rd_pcg32_next(&rng) % 2) {
			b.eta = rd_v3(pick(&rng, ch, 5), 0.3f, 1.5f);
			b.k = rd_v3(pick(&rng, ch, 5), 3.0f, 0.0f);
		}
		for (j = 0; j < 3; j++) {
			const float us[] = {0.0f, ONE_MINUS_ULP, 0.5f};

			u[j] = rd_pcg32_next(&rng) % 8 ? rd_pcg32_unit(&rng)
						       : pick(&rng, us, 3);
		}
		f = rd_bsdf_eval(&b, wo, wi, &pdf);
		if (!rd_v3_finite(f) || !(pdf >= 0.0f) || !isfinite(pdf) ||
		    f.x < 0.0f || f.y < 0.0f || f.z < 0.0f) {
			if (bad < 5)
				printf("  bad eval: kind %d alpha %g ior %g "
				       "wo (%g %g %g) wi (%g %g %g) f %g pdf "
				       "%g\n",
				       b.kind, b.alpha, b.ior, wo.x, wo.y, wo.z,
				       wi.x, wi.y, wi.z, f.x, pdf);
			bad++;
		}
		ok = rd_bsdf_sample(&b, wo, u[0], u[1], u[2], &s);
		if (!ok)
			continue;
		sampled++;
		if (!rd_v3_finite(s.weight) || !(s.pdf > 0.0f) ||
		    !isfinite(s.pdf) || !rd_v3_finite(s.wi) ||
		    !(rd_v3_maxc(s.weight) > 0.0f) || s.weight.x < 0.0f ||
		    s.weight.y < 0.0f || s.weight.z < 0.0f ||
		    fabsf(rd_v3_len(s.wi) - 1.0f) > 1e-4f || !(s.eta > 0.0f) ||
		    !isfinite(s.eta)) {
			if (bad < 5)
				printf("  bad sample: kind %d alpha %g ior %g "
				       "wo (%g %g %g) -> wi (%g %g %g) w %g "
				       "pdf %g\n",
				       b.kind, b.alpha, b.ior, wo.x, wo.y, wo.z,
				       s.wi.x, s.wi.y, s.wi.z, s.weight.x,
				       s.pdf);
			bad++;
			continue;
		}
		/* a non-delta sample's own direction has a positive pdf */
		if (!s.delta) {
			rd_bsdf_eval(&b, wo, s.wi, &pdf);
			if (!(pdf > 0.0f)) {
				if (bad < 5)
					printf(
					    "  pdf 0 at a sample: kind %d "
					    "alpha %g ior %g wo (%g %g %g) wi "
					    "(%g %g %g) pdf %g\n",
					    b.kind, b.alpha, b.ior, wo.x, wo.y,
					    wo.z, s.wi.x, s.wi.y, s.wi.z,
					    s.pdf);
				bad++;
			}
		}
	}
	printf("  100000 inputs, %ld sampled, %ld bad\n", sampled, bad);
	CHECK(bad == 0);
	CHECK(sampled > 50000);
}

/* The grazing and in-plane cases by hand */
static void test_edge_cases(void)
{
	struct rd_bsdf_sample s;
	int k;

	for (k = 0; k < 4; k++) {
		enum rd_bsdf_kind kind = all_kinds[k];
		struct rd_bsdf b = bsdf_make(kind, 0.5f);
		float pdf = 1.0f;
		rd_vec3 f;

		/* wo in the plane: no direction, f and pdf 0 */
		CHECK(
		    !rd_bsdf_sample(&b, rd_v3(1, 0, 0), 0.5f, 0.5f, 0.5f, &s));
		CHECK(!rd_bsdf_sample(&b, rd_v3(1, 0, -0.0f), 0.5f, 0.5f, 0.5f,
				      &s));
		CHECK(s.pdf == 0.0f && s.weight.x == 0.0f);
		f = rd_bsdf_eval(&b, rd_v3(1, 0, 0), rd_v3(0, 0, 1), &pdf);
		CHECK(f.x == 0.0f && pdf == 0.0f);
		pdf = 1.0f;
		f = rd_bsdf_eval(&b, rd_v3(0, 0, 1), rd_v3(0, 1, 0), &pdf);
		CHECK(f.x == 0.0f && pdf == 0.0f);
		/* reflection-only BSDFs are black through the surface */
		if (kind != RD_BSDF_DIELECTRIC) {
			pdf = 1.0f;
			f = rd_bsdf_eval(&b, dir_cos(0.5f, 0),
					 dir_cos(-0.5f, 1), &pdf);
			CHECK(f.x == 0.0f && pdf == 0.0f);
		}
		/* two-sided: the same from below, mirrored */
		if (kind != RD_BSDF_DIELECTRIC) {
			float p1, p2;
			rd_vec3 a = rd_bsdf_eval(&b, dir_cos(0.4f, 0),
						 dir_cos(0.7f, 2), &p1);
			rd_vec3 c = rd_bsdf_eval(&b, dir_cos(-0.4f, 0),
						 dir_cos(-0.7f, 2), &p2);

			CHECK(a.x > 0.0f && a.x == c.x && p1 == p2);
		}
	}
}

/* Last: every chi-square test counted in N_CHISQ ran */
static void test_chisq_count(void)
{
	printf("  %d chi-square tests ran, N_CHISQ %d, per-test alpha %.3g\n",
	       n_chisq_run, N_CHISQ, rd_chisq_alpha(N_CHISQ));
	CHECK(n_chisq_run == N_CHISQ);
}

int main(void)
{
	RUN(test_fresnel_dielectric);
	RUN(test_fresnel_conductor);
	RUN(test_smooth_dielectric);
	RUN(test_smooth_conductor);
	RUN(test_is_delta);
	RUN(test_edge_cases);
	RUN(test_chisq_lambert);
	RUN(test_chisq_conductor);
	RUN(test_chisq_plastic);
	RUN(test_chisq_dielectric);
	RUN(test_chisq_rejects_wrong_pdf);
	RUN(test_sample_eval_consistency);
	RUN(test_reciprocity);
	RUN(test_energy);
	RUN(test_albedo_eval);
	RUN(test_finite_random);
	RUN(test_chisq_count);
	TEST_MAIN_END();
}
