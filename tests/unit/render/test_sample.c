/* Unit tests for render/sample.h and render/sphrect.c: every sampler against
 * its pdf by chi-square, solid angles against closed forms and brute force,
 * sphrect against its old four-atan2 code in long double, and the edge cases
 * (u = 0 and 1 - ulp, inf and 0 pdfs, degenerate lights). */
#include <float.h>
#include <stdint.h>

#include "core/rng.h"
#include "render/sample.h"
#include "render/sphrect.h"
#include "../../lib_chisq.h"
#include "../test.h"

/* Statistical tests expected to pass in this binary: 4 cosine frames, the
 * uniform sphere, the triangle, 9 spherical rectangles on the sphere grid
 * and 9 + N_RANDOM_RECTS on the light's (s, t). Each rejects at
 * alpha = 1e-3 / N_CHISQ (Bonferroni, 1e-3 for the whole binary). */
#define N_RANDOM_RECTS 24
#define N_CHISQ (15 + 9 + N_RANDOM_RECTS)
#define N_SAMPLES 1000000
#define PI_D 3.14159265358979323846
#define ONE_MINUS_ULP 0x1.fffffep-1f

static char report[512];

/* Cosine hemisphere in a frame */

struct frame {
	rd_vec3 t, b, n;
	double k; /* the wrong pdfs' exponent */
};

static void frame_init(struct frame *f, rd_vec3 n)
{
	f->n = rd_v3_norm(n);
	rd_v3_basis(f->n, &f->t, &f->b);
	f->k = 1.0;
}

static rd_vec3 frame_to_world(const struct frame *f, rd_vec3 l)
{
	return rd_v3_add(
	    rd_v3_add(rd_v3_scale(f->t, l.x), rd_v3_scale(f->b, l.y)),
	    rd_v3_scale(f->n, l.z));
}

static rd_vec3 cosine_sample(void *ctx, float u1, float u2, float *pdf,
			     int *valid)
{
	rd_vec3 l = rd_sample_cosine_hemisphere(u1, u2);

	(void)valid; /* every sample is valid */
	*pdf = rd_sample_cosine_pdf(l.z);
	return frame_to_world(ctx, l);
}

static double cosine_pdf(void *ctx, rd_vec3 d)
{
	const struct frame *f = ctx;

	return fmax(rd_v3_dot(d, f->n), 0.0) / PI_D;
}

/* Wrong on purpose: uniform over the hemisphere */
static double hemisphere_pdf(void *ctx, rd_vec3 d)
{
	const struct frame *f = ctx;

	return rd_v3_dot(d, f->n) > 0.0f ? 1.0 / (2.0 * PI_D) : 0.0;
}

/* Wrong on purpose, but only slightly: cos^k, normalised */
static double cos_power_pdf(void *ctx, rd_vec3 d)
{
	const struct frame *f = ctx;
	double c = rd_v3_dot(d, f->n);

	return c > 0.0 ? (f->k + 1.0) / (2.0 * PI_D) * pow(c, f->k) : 0.0;
}

static rd_vec3 sphere_sample(void *ctx, float u1, float u2, float *pdf,
			     int *valid)
{
	(void)ctx, (void)valid;
	*pdf = rd_sample_uniform_sphere_pdf();
	return rd_sample_uniform_sphere(u1, u2);
}

static double sphere_pdf(void *ctx, rd_vec3 d)
{
	(void)ctx, (void)d;
	return 1.0 / (4.0 * PI_D);
}

/* Rectangles */

struct rect_case {
	const char *name;
	rd_vec3 o, corner, ex, ey;
	struct rd_sphrect sr;
	double inv_omega;
	int by_area; /* the wrong sampler: uniform by area, claiming 1/omega */
	/* for rect_hit, in double: o - corner, the normal, ex/|ex|^2, ey/|ey|^2
	 */
	double oc[3], n[3], ocn, sx[3], sy[3];
};

/* The ray o + t dir, t > 0, meets the rectangle at (s, t) in [0,1]^2
 * (rect_case_init fills the constants) */
static int rect_hit(const struct rect_case *c, rd_vec3 dir)
{
	double d[3] = {dir.x, dir.y, dir.z};
	double dn = d[0] * c->n[0] + d[1] * c->n[1] + d[2] * c->n[2];
	double tr, p[3], s, t;
	int i;

	tr = -c->ocn / dn; /* dn = 0: +-inf or NaN, rejected below */
	if (!(tr > 0.0) || isinf(tr))
		return 0;
	for (i = 0; i < 3; i++)
		p[i] = c->oc[i] + tr * d[i];
	s = p[0] * c->sx[0] + p[1] * c->sx[1] + p[2] * c->sx[2];
	t = p[0] * c->sy[0] + p[1] * c->sy[1] + p[2] * c->sy[2];
	return s >= 0.0 && s <= 1.0 && t >= 0.0 && t <= 1.0;
}

static rd_vec3 rect_sample(void *ctx, float u1, float u2, float *pdf,
			   int *valid)
{
	struct rect_case *c = ctx;
	rd_vec3 p;

	(void)valid;
	if (c->by_area)
		p = rd_v3_add(c->corner, rd_v3_add(rd_v3_scale(c->ex, u1),
						   rd_v3_scale(c->ey, u2)));
	else
		p = rd_sphrect_sample(&c->sr, u1, u2);
	*pdf = (float)c->inv_omega;
	return rd_v3_norm(rd_v3_sub(p, c->o));
}

static double rect_pdf(void *ctx, rd_vec3 d)
{
	const struct rect_case *c = ctx;

	return rect_hit(c, d) ? c->inv_omega : 0.0;
}

/* A grid about the rectangle's centre when its cone is narrow enough for a
 * convex cap, so that small lights still span many cells. */
static void rect_opts(const struct rect_case *c, struct rd_chisq_opts *o)
{
	rd_vec3 centre =
	    rd_v3_add(c->corner, rd_v3_scale(rd_v3_add(c->ex, c->ey), 0.5f));
	rd_vec3 axis = rd_v3_norm(rd_v3_sub(centre, c->o));
	double maxang = 0.0;
	int i;

	for (i = 0; i < 4; i++) {
		rd_vec3 p = rd_v3_add(
		    c->corner, rd_v3_add(rd_v3_scale(c->ex, (float)(i & 1)),
					 rd_v3_scale(c->ey, (float)(i >> 1))));
		double cs = rd_v3_dot(rd_v3_norm(rd_v3_sub(p, c->o)), axis);
		maxang = fmax(maxang, acos(fmin(fmax(cs, -1.0), 1.0)));
	}
	memset(o, 0, sizeof(*o));
	if (maxang * 1.1 + 1e-3 < 1.45) {
		o->axis = axis;
		o->cap = 1;
		o->cap_cos = cos(maxang * 1.1 + 1e-3);
	}
}

static rd_vec3 v3_basis_rect(rd_vec3 n, int which, float len)
{
	rd_vec3 t, b;

	rd_v3_basis(rd_v3_norm(n), &t, &b);
	return rd_v3_scale(which ? b : t, len);
}

/* clang-format off */
#define V(x, y, z) {x, y, z}
#define UNIT_CORNER V(-0.5f, -0.5f, 0.0f)
#define UNIT_EX V(1.0f, 0.0f, 0.0f)
#define UNIT_EY V(0.0f, 1.0f, 0.0f)
#define RECT(nm, o_, c_, x_, y_) \
	{.name = nm, .o = o_, .corner = c_, .ex = x_, .ey = y_}
/* clang-format on */

/* The chi-square configurations */
static struct rect_case rect_cases[] = {
    RECT("near 1e-3", V(0.1f, -0.2f, 1e-3f), UNIT_CORNER, UNIT_EX, UNIT_EY),
    RECT("front 0.5", V(0.0f, 0.0f, 0.5f), UNIT_CORNER, UNIT_EX, UNIT_EY),
    RECT("front 5", V(0.2f, 0.1f, 5.0f), UNIT_CORNER, UNIT_EX, UNIT_EY),
    RECT("far 100", V(0.0f, 0.0f, 100.0f), UNIT_CORNER, UNIT_EX, UNIT_EY),
    RECT("off axis", V(2.0f, 1.5f, 0.7f), UNIT_CORNER, UNIT_EX, UNIT_EY),
    RECT("behind", V(0.3f, -0.2f, -0.8f), UNIT_CORNER, UNIT_EX, UNIT_EY),
    RECT("long thin", V(1.0f, 0.3f, 0.5f), V(-5.0f, -0.05f, 0.0f),
	 V(10.0f, 0.0f, 0.0f), V(0.0f, 0.1f, 0.0f)),
    RECT("grazing", V(3.0f, 0.2f, 0.05f), UNIT_CORNER, UNIT_EX, UNIT_EY),
    /* ex, ey, o filled in by rect_cases_setup */
    RECT("rotated", V(0, 0, 0), V(1.0f, 2.0f, 3.0f), V(0, 0, 0), V(0, 0, 0)),
};
#define N_RECT_CASES ((int)(sizeof(rect_cases) / sizeof(rect_cases[0])))

static void rect_cases_setup(void)
{
	struct rect_case *c = &rect_cases[N_RECT_CASES - 1];
	rd_vec3 n = rd_v3_norm(rd_v3(1.0f, -2.0f, 0.5f));

	/* an arbitrary orientation, 2 x 0.5, seen from behind off-centre */
	c->ex = v3_basis_rect(n, 0, 2.0f);
	c->ey = v3_basis_rect(n, 1, 0.5f);
	c->o =
	    rd_v3_add(c->corner, rd_v3_add(rd_v3_add(rd_v3_scale(c->ex, 0.3f),
						     rd_v3_scale(c->ey, 1.4f)),
					   rd_v3_scale(n, -0.4f)));
}

static int rect_case_init(struct rect_case *c)
{
	int ok = rd_sphrect_init(&c->sr, c->o, c->corner, c->ex, c->ey);
	double ex[3] = {c->ex.x, c->ex.y, c->ex.z};
	double ey[3] = {c->ey.x, c->ey.y, c->ey.z};
	double exx = ex[0] * ex[0] + ex[1] * ex[1] + ex[2] * ex[2];
	double eyy = ey[0] * ey[0] + ey[1] * ey[1] + ey[2] * ey[2];
	int i;

	c->inv_omega = ok ? 1.0 / c->sr.solid_angle : 0.0;
	c->oc[0] = (double)c->o.x - c->corner.x;
	c->oc[1] = (double)c->o.y - c->corner.y;
	c->oc[2] = (double)c->o.z - c->corner.z;
	c->n[0] = ex[1] * ey[2] - ex[2] * ey[1];
	c->n[1] = ex[2] * ey[0] - ex[0] * ey[2];
	c->n[2] = ex[0] * ey[1] - ex[1] * ey[0];
	c->ocn = c->oc[0] * c->n[0] + c->oc[1] * c->n[1] + c->oc[2] * c->n[2];
	for (i = 0; i < 3; i++) {
		c->sx[i] = ex[i] / exx;
		c->sy[i] = ey[i] / eyy;
	}
	return ok;
}

/* The solid angle of [x0,x1] x [y0,y1] at height h above the point (0,0):
 * the integral of h / r^3 dA has the antiderivative atan(xy / (h r)). */
static double rect_closed_form(double x0, double x1, double y0, double y1,
			       double h)
{
	h = fabs(h);
#define F(x, y) atan((x) * (y) / (h * sqrt((x) * (x) + (y) * (y) + h * h)))
	return F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0);
#undef F
}

/* The same for a rect_case, in its own frame (ex, ey orthogonal) */
static double rect_case_closed_form(const struct rect_case *c)
{
	double exl = rd_v3_len(c->ex), eyl = rd_v3_len(c->ey);
	double d[3] = {(double)c->corner.x - c->o.x,
		       (double)c->corner.y - c->o.y,
		       (double)c->corner.z - c->o.z};
	double ex[3] = {c->ex.x / exl, c->ex.y / exl, c->ex.z / exl};
	double ey[3] = {c->ey.x / eyl, c->ey.y / eyl, c->ey.z / eyl};
	double n[3] = {ex[1] * ey[2] - ex[2] * ey[1],
		       ex[2] * ey[0] - ex[0] * ey[2],
		       ex[0] * ey[1] - ex[1] * ey[0]};
	double x0 = d[0] * ex[0] + d[1] * ex[1] + d[2] * ex[2];
	double y0 = d[0] * ey[0] + d[1] * ey[1] + d[2] * ey[2];
	double h = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];

	return rect_closed_form(x0, x0 + exl, y0, y0 + eyl, h);
}

static double rect_st_chisq(const struct rect_case *c, int n, unsigned seed,
			    double *chi2, int *dof);

/* Tests */

static void test_power_heuristic(void)
{
	const float v[] = {0.0f,  1e-45f,  1e-30f,   0.5f, 1.0f,  2.0f,
			   1e30f, FLT_MAX, INFINITY, NAN,  -1.0f, 3e-39f};
	int n = (int)(sizeof(v) / sizeof(v[0])), i, j;

	for (i = 0; i < n; i++)
		for (j = 0; j < n; j++) {
			float a = rd_sample_power_heuristic(v[i], v[j]);
			float b = rd_sample_power_heuristic(v[j], v[i]);

			CHECK(a >= 0.0f && a <= 1.0f);
			CHECK(b >= 0.0f && b <= 1.0f);
			CHECK_NEAR(a + b, 1.0, 1e-6);
		}
	CHECK_NEAR(rd_sample_power_heuristic(1.0f, 1.0f), 0.5, 0);
	CHECK_NEAR(rd_sample_power_heuristic(2.0f, 1.0f), 0.8, 1e-7);
	CHECK_NEAR(rd_sample_power_heuristic(1.0f, 2.0f), 0.2, 1e-7);
	CHECK_NEAR(rd_sample_power_heuristic(3.0f, 4.0f), 9.0 / 25.0, 1e-7);
	CHECK_NEAR(rd_sample_power_heuristic(0.0f, 0.0f), 0.5, 0);
	CHECK_NEAR(rd_sample_power_heuristic(INFINITY, 1.0f), 1.0, 0);
	CHECK_NEAR(rd_sample_power_heuristic(1.0f, INFINITY), 0.0, 0);
	CHECK_NEAR(rd_sample_power_heuristic(1.0f, 0.0f), 1.0, 0);
	CHECK_NEAR(rd_sample_power_heuristic(0.0f, 1.0f), 0.0, 0);
	/* where pa^2 would overflow or underflow in float */
	CHECK_NEAR(rd_sample_power_heuristic(FLT_MAX, FLT_MAX / 2), 0.8, 1e-6);
	CHECK_NEAR(rd_sample_power_heuristic(1e-30f, 2e-30f), 0.2, 1e-6);
}

static void test_cosine_hemisphere_basic(void)
{
	const float edge[] = {0.0f, 1e-7f, 0.25f, 0.5f, 0.75f, ONE_MINUS_ULP};
	struct rd_pcg32 rng;
	rd_vec3 d;
	int i, j;

	d = rd_sample_cosine_hemisphere(0.5f, 0.5f);
	CHECK_NEAR(d.x, 0.0, 0);
	CHECK_NEAR(d.y, 0.0, 0);
	CHECK_NEAR(d.z, 1.0, 0);
	CHECK_NEAR(rd_sample_cosine_pdf(1.0f), 1.0 / PI_D, 1e-7);
	CHECK_NEAR(rd_sample_cosine_pdf(-0.5f), 0.0, 0);
	for (i = 0; i < 6; i++)
		for (j = 0; j < 6; j++) {
			d = rd_sample_cosine_hemisphere(edge[i], edge[j]);
			CHECK(rd_v3_finite(d) && d.z >= 0.0f);
			CHECK_NEAR(rd_v3_len(d), 1.0, 1e-6);
		}
	rd_pcg32_seed(&rng, 7, 1);
	for (i = 0; i < 100000; i++) {
		d = rd_sample_cosine_hemisphere(rd_pcg32_unit(&rng),
						rd_pcg32_unit(&rng));
		if (!rd_v3_finite(d) || d.z < 0.0f ||
		    fabsf(rd_v3_len(d) - 1.0f) > 1e-6f) {
			CHECK(!"cosine sample off the unit hemisphere");
			break;
		}
	}
}

static void run_cosine_chisq(rd_vec3 n, unsigned seed)
{
	struct frame f;
	struct rd_chisq_result res;
	double p;

	frame_init(&f, n);
	p = rd_chisq_sphere(N_SAMPLES, cosine_sample, cosine_pdf, &f, seed,
			    NULL, &res, report, sizeof(report));
	printf("  cosine n=(%.3f,%.3f,%.3f): %s\n", f.n.x, f.n.y, f.n.z,
	       report);
	CHECK(p >= rd_chisq_alpha(N_CHISQ));
	CHECK(res.dof > 500);
	CHECK_NEAR(res.pdf_integral, 1.0, 1e-5);
	CHECK(res.n_pdf_mismatch == 0);
	CHECK(res.n_valid == N_SAMPLES);
}

/* alpha = 1e-3 / N_CHISQ per frame */
static void test_cosine_hemisphere_chisq(void)
{
	run_cosine_chisq(rd_v3(0.0f, 0.0f, 1.0f), 1);
	run_cosine_chisq(rd_v3(0.0f, 0.0f, -1.0f), 2);
	run_cosine_chisq(rd_v3(1.0f, 2.0f, 3.0f), 3);
	run_cosine_chisq(rd_v3(0.3f, -0.9f, 0.1f), 4);
}

/* alpha = 1e-3 / N_CHISQ */
static void test_uniform_sphere_chisq(void)
{
	struct rd_chisq_result res;
	double p = rd_chisq_sphere(N_SAMPLES, sphere_sample, sphere_pdf, NULL,
				   5, NULL, &res, report, sizeof(report));

	printf("  uniform sphere: %s\n", report);
	CHECK(p >= rd_chisq_alpha(N_CHISQ));
	CHECK_NEAR(res.pdf_integral, 1.0, 1e-9);
	CHECK(res.n_pdf_mismatch == 0);
	CHECK(rd_v3_finite(rd_sample_uniform_sphere(0.0f, 0.0f)));
	CHECK_NEAR(rd_sample_uniform_sphere(0.0f, 0.3f).z, 1.0, 0);
	CHECK_NEAR(rd_sample_uniform_sphere(ONE_MINUS_ULP, 0.3f).z, -1.0, 1e-6);
}

/* The triangle (0,0) (1,0) (0,1) in barycentric (b0, b1) on a 16 x 16 grid:
 * cells below the diagonal hold area h^2, the diagonal ones h^2 / 2, the
 * rest 0, exactly. alpha = 1e-3 / N_CHISQ. */
static void test_uniform_triangle(void)
{
	enum { G = 16 };
	static double expected[G * G];
	static long observed[G * G];
	const float edge[] = {0.0f, 1e-7f, 0.5f, ONE_MINUS_ULP};
	struct rd_pcg32 rng;
	double chi2, p, h2 = 1.0 / (G * G);
	int i, j, dof, bad = 0;

	for (i = 0; i < G; i++)
		for (j = 0; j < G; j++) {
			expected[i * G + j] = 2.0 * N_SAMPLES *
					      (i + j < G - 1	? h2
					       : i + j == G - 1 ? h2 / 2
								: 0.0);
			observed[i * G + j] = 0;
		}
	for (i = 0; i < 4; i++)
		for (j = 0; j < 4; j++) {
			float b0, b1;

			rd_sample_uniform_triangle(edge[i], edge[j], &b0, &b1);
			CHECK(b0 >= 0.0f && b1 >= 0.0f && b0 + b1 <= 1.0f);
		}
	rd_pcg32_seed(&rng, 6, 1);
	for (i = 0; i < N_SAMPLES; i++) {
		float b0, b1;
		int ci, cj;

		rd_sample_uniform_triangle(rd_pcg32_unit(&rng),
					   rd_pcg32_unit(&rng), &b0, &b1);
		if (!(b0 >= 0.0f && b1 >= 0.0f && b0 + b1 <= 1.0f))
			bad++;
		ci = (int)(b0 * G);
		cj = (int)(b1 * G);
		ci = ci < 0 ? 0 : ci > G - 1 ? G - 1 : ci;
		cj = cj < 0 ? 0 : cj > G - 1 ? G - 1 : cj;
		observed[ci * G + cj]++;
	}
	CHECK(bad == 0);
	p = rd_chisq_pooled(expected, observed, G * G, RD_CHISQ_MIN_EXPECTED,
			    &chi2, &dof);
	printf("  triangle: p %.4g, chi2 %.1f, dof %d\n", p, chi2, dof);
	CHECK(dof == G * (G + 1) / 2 - 1);
	CHECK(p >= rd_chisq_alpha(N_CHISQ));
}

/* Q(a, x) against mpmath's gammainc(a, x, inf, regularized=True) */
static void test_chisq_gamma_q(void)
{
	double x;

	for (x = 0.1; x < 40.0; x *= 2.3) {
		CHECK_NEAR(rd_chisq_gamma_q(1.0, x) / exp(-x), 1.0, 1e-12);
		CHECK_NEAR(rd_chisq_gamma_q(0.5, x) / erfc(sqrt(x)), 1.0,
			   1e-10);
	}
	CHECK_NEAR(rd_chisq_gamma_q(0.5, 0.01), 0.887537083981715107, 1e-13);
	CHECK_NEAR(rd_chisq_gamma_q(3.5, 0.5), 0.994828536516515482, 1e-13);
	/* the 0.99 quantiles of chi-square with 10 and 100 dof */
	CHECK_NEAR(rd_chisq_gamma_q(5.0, 23.2092511589543597 / 2), 0.01, 1e-12);
	CHECK_NEAR(rd_chisq_gamma_q(50.0, 135.806723171026781 / 2), 0.01,
		   1e-12);
	CHECK_NEAR(rd_chisq_gamma_q(1000.0, 1000.0), 0.495794755819784491,
		   1e-11);
	CHECK_NEAR(rd_chisq_gamma_q(1023.5, 1100.0), 0.00952735593309110450,
		   1e-12);
	CHECK_NEAR(rd_chisq_gamma_q(3.0, 0.0), 1.0, 0);
	CHECK_NEAR(rd_chisq_gamma_q(3.0, INFINITY), 0.0, 0);
}

static void test_chisq_pooled(void)
{
	const double e[] = {10.0, 2.0, 10.0, 2.0, 2.0, 0.0};
	const long o[] = {12, 1, 8, 3, 2, 0};
	const long o_empty[] = {12, 1, 8, 3, 1, 1};
	double chi2;
	int dof;
	double p = rd_chisq_pooled(e, o, 6, 5.0, &chi2, &dof);

	/* the three 2s pool into one cell of 6 (observed 6) */
	CHECK(dof == 2);
	CHECK_NEAR(chi2, 0.8, 1e-12);
	CHECK_NEAR(p, exp(-0.4), 1e-12);
	CHECK(rd_chisq_pooled(e, o_empty, 6, 5.0, NULL, NULL) == 0.0);
}

/* The chi-square routine must be able to fail: each wrong pdf is rejected
 * at the per-test alpha (p-values are printed; all are far below it). */
static void test_chisq_rejects_wrong_pdf(void)
{
	struct frame f;
	struct rect_case c = rect_cases[1];
	struct rd_chisq_opts opts;
	struct rd_chisq_result res;
	double p;

	frame_init(&f, rd_v3(0.2f, 0.5f, 0.8f));
	p = rd_chisq_sphere(N_SAMPLES / 4, cosine_sample, hemisphere_pdf, &f,
			    11, NULL, &res, report, sizeof(report));
	printf("  cosine vs uniform hemisphere: %s\n", report);
	CHECK(p < rd_chisq_alpha(N_CHISQ));
	CHECK_NEAR(res.pdf_integral, 1.0, 1e-5); /* rejected for its shape */

	f.k = 1.05;
	p = rd_chisq_sphere(N_SAMPLES, cosine_sample, cos_power_pdf, &f, 12,
			    NULL, &res, report, sizeof(report));
	printf("  cosine vs cos^1.05: %s\n", report);
	CHECK(p < rd_chisq_alpha(N_CHISQ));

	CHECK(rect_case_init(&c));
	c.by_area = 1;
	rect_opts(&c, &opts);
	p = rd_chisq_sphere(N_SAMPLES / 4, rect_sample, rect_pdf, &c, 13, &opts,
			    &res, report, sizeof(report));
	printf("  area sampling vs 1/omega (front 0.5): %s\n", report);
	CHECK(p < rd_chisq_alpha(N_CHISQ));

	/* the (s, t) test: area sampling (what a declined sr does), and the
	 * map run with a solid angle 1% too large (au overshoots, piling
	 * samples on the far edge) */
	{
		struct rect_case w = c;
		double chi2;
		int dof;

		w.sr.ok = 0;
		p = rect_st_chisq(&w, 200000, 14, &chi2, &dof);
		printf(
		    "  (s, t): area sampling (front 0.5): p %.4g, chi2 %.1f\n",
		    p, chi2);
		CHECK(p < rd_chisq_alpha(N_CHISQ));
		w = rect_cases[4];
		CHECK(rect_case_init(&w));
		w.sr.s *= 1.01;
		p = rect_st_chisq(&w, 200000, 15, &chi2, &dof);
		printf("  (s, t): omega 1%% too large (off axis): p %.4g, chi2 "
		       "%.1f\n",
		       p, chi2);
		CHECK(p < rd_chisq_alpha(N_CHISQ));
	}
}

/* alpha = 1e-3 / N_CHISQ per configuration */
static void test_sphrect_chisq(void)
{
	int i;

	for (i = 0; i < N_RECT_CASES; i++) {
		struct rect_case *c = &rect_cases[i];
		struct rd_chisq_opts opts;
		struct rd_chisq_result res;
		double p;

		if (!rect_case_init(c)) {
			printf("  %s: init declined\n", c->name);
			CHECK(!"init declined");
			continue;
		}
		rect_opts(c, &opts);
		p = rd_chisq_sphere(N_SAMPLES / 2, rect_sample, rect_pdf, c,
				    100 + (unsigned)i, &opts, &res, report,
				    sizeof(report));
		printf("  %s (omega %.6g%s): %s\n", c->name, c->sr.solid_angle,
		       opts.cap ? ", cap" : "", report);
		CHECK(p >= rd_chisq_alpha(N_CHISQ));
		CHECK(res.dof > 100);
		/* the cone's measure from the pdf's own integration */
		CHECK_NEAR(res.pdf_integral, 1.0, 1e-4);
		CHECK(res.n_pdf_mismatch <= N_SAMPLES / 2 / 100000);
	}
}

/* The light's own (s, t) on a G x G grid: a cell's probability is its
 * solid angle over the whole, both from the closed form, so the expected
 * counts are exact, even for slivers too thin for the sphere grid. */
static double rect_st_chisq(const struct rect_case *c, int n, unsigned seed,
			    double *chi2, int *dof)
{
	enum { G = 16 };
	static double expected[G * G];
	static long observed[G * G];
	double exl = rd_v3_len(c->ex), eyl = rd_v3_len(c->ey), total = 0.0;
	double d[3] = {(double)c->corner.x - c->o.x,
		       (double)c->corner.y - c->o.y,
		       (double)c->corner.z - c->o.z};
	double ex[3] = {c->ex.x / exl, c->ex.y / exl, c->ex.z / exl};
	double ey[3] = {c->ey.x / eyl, c->ey.y / eyl, c->ey.z / eyl};
	double n3[3] = {ex[1] * ey[2] - ex[2] * ey[1],
			ex[2] * ey[0] - ex[0] * ey[2],
			ex[0] * ey[1] - ex[1] * ey[0]};
	double x0 = d[0] * ex[0] + d[1] * ex[1] + d[2] * ex[2];
	double y0 = d[0] * ey[0] + d[1] * ey[1] + d[2] * ey[2];
	double h = d[0] * n3[0] + d[1] * n3[1] + d[2] * n3[2];
	struct rd_pcg32 rng;
	int i, j;

	for (i = 0; i < G; i++)
		for (j = 0; j < G; j++) {
			double w = rect_closed_form(
			    x0 + exl * i / G, x0 + exl * (i + 1) / G,
			    y0 + eyl * j / G, y0 + eyl * (j + 1) / G, h);

			expected[i * G + j] = w;
			observed[i * G + j] = 0;
			total += w;
		}
	for (i = 0; i < G * G; i++)
		expected[i] *= n / total;
	rd_pcg32_seed(&rng, seed, 9);
	for (i = 0; i < n; i++) {
		float s, t;
		int a, b;

		rd_sphrect_sample_st(&c->sr, rd_pcg32_unit(&rng),
				     rd_pcg32_unit(&rng), &s, &t);
		a = (int)(s * G);
		b = (int)(t * G);
		a = a < 0 ? 0 : a > G - 1 ? G - 1 : a;
		b = b < 0 ? 0 : b > G - 1 ? G - 1 : b;
		observed[a * G + b]++;
	}
	return rd_chisq_pooled(expected, observed, G * G, RD_CHISQ_MIN_EXPECTED,
			       chi2, dof);
}

/* A light of random size and orientation seen from a random point at
 * 1e-3 to 1e3 times its size, from either side */
static void random_rect(struct rd_pcg32 *rng, struct rect_case *c)
{
	rd_vec3 n =
	    rd_sample_uniform_sphere(rd_pcg32_unit(rng), rd_pcg32_unit(rng));
	float a = 0.05f + 3.0f * rd_pcg32_unit(rng);
	float b = 0.05f + 3.0f * rd_pcg32_unit(rng);
	float h = powf(10.0f, -3.0f + 6.0f * rd_pcg32_unit(rng)) * fmaxf(a, b);
	float s = -1.0f + 3.0f * rd_pcg32_unit(rng);
	float t = -1.0f + 3.0f * rd_pcg32_unit(rng);

	memset(c, 0, sizeof(*c));
	c->name = "random";
	c->corner =
	    rd_v3(rd_pcg32_unit(rng), rd_pcg32_unit(rng), rd_pcg32_unit(rng));
	c->ex = v3_basis_rect(n, 0, a);
	c->ey = v3_basis_rect(n, 1, b);
	if (rd_pcg32_unit(rng) < 0.5f)
		h = -h;
	c->o = rd_v3_add(c->corner, rd_v3_add(rd_v3_add(rd_v3_scale(c->ex, s),
							rd_v3_scale(c->ey, t)),
					      rd_v3_scale(n, h)));
}

/* alpha = 1e-3 / N_CHISQ per configuration */
static void test_sphrect_chisq_st(void)
{
	struct rd_pcg32 rng;
	double pmin = 1.0;
	int i, ran = 0;

	for (i = 0; i < N_RECT_CASES; i++) {
		double chi2, p;
		int dof;

		CHECK(rect_case_init(&rect_cases[i]));
		p = rect_st_chisq(&rect_cases[i], 200000, 300 + (unsigned)i,
				  &chi2, &dof);
		printf("  %s: p %.4g, chi2 %.1f, dof %d\n", rect_cases[i].name,
		       p, chi2, dof);
		CHECK(p >= rd_chisq_alpha(N_CHISQ));
		CHECK(dof > 50);
	}
	rd_pcg32_seed(&rng, 31, 7);
	for (i = 0; i < N_RANDOM_RECTS; i++) {
		struct rect_case c;
		double chi2, p, rel;
		int dof;

		random_rect(&rng, &c);
		if (!rect_case_init(&c))
			continue; /* below 1e-6 sr */
		ran++;
		rel = c.sr.solid_angle / rect_case_closed_form(&c) - 1.0;
		CHECK_NEAR(rel, 0.0, 2e-6);
		p = rect_st_chisq(&c, 200000, 400 + (unsigned)i, &chi2, &dof);
		if (p < pmin)
			pmin = p;
		if (p < rd_chisq_alpha(N_CHISQ))
			printf("  random %d (omega %.4g): p %.4g, chi2 %.1f, "
			       "dof %d\n",
			       i, c.sr.solid_angle, p, chi2, dof);
		CHECK(p >= rd_chisq_alpha(N_CHISQ));
	}
	printf("  %d random lights (of %d; the rest below 1e-6 sr), smallest "
	       "p %.4g\n",
	       ran, N_RANDOM_RECTS, pmin);
	CHECK(ran >= N_RANDOM_RECTS / 2);
}

static void test_sphrect_closed_form(void)
{
	const double dist[] = {1e-3, 0.01, 0.5, 1.0, 10.0, 100.0, 500.0};
	double a = 1.0, worst = 0.0;
	rd_vec3 corner = UNIT_CORNER, ex = UNIT_EX, ey = UNIT_EY;
	int i;

	/* A cube face from the centre: 4 pi / 6 */
	CHECK_NEAR(rd_sphrect_solid_angle(rd_v3(0, 0, 0.5f), corner, ex, ey),
		   2.0 * PI_D / 3.0, 1e-6);
	CHECK_NEAR(rd_sphrect_solid_angle(rd_v3(0, 0, -0.5f), corner, ex, ey),
		   2.0 * PI_D / 3.0, 1e-6);

	/* A square of side a on its axis at distance d:
	 * 4 asin(a^2 / (a^2 + 4 d^2)) */
	for (i = 0; i < (int)(sizeof(dist) / sizeof(dist[0])); i++) {
		double d = dist[i];
		double ref = 4.0 * asin(a * a / (a * a + 4.0 * d * d));
		double got = rd_sphrect_solid_angle(rd_v3(0, 0, (float)d),
						    corner, ex, ey);
		double rel = fabs(got - ref) / ref;

		worst = fmax(worst, rel);
		CHECK_NEAR(got / ref, 1.0, 2e-6);
	}
	/* The general antiderivative, every chi-square configuration */
	for (i = 0; i < N_RECT_CASES; i++) {
		const struct rect_case *c = &rect_cases[i];
		double ref = rect_case_closed_form(c);
		double got =
		    rd_sphrect_solid_angle(c->o, c->corner, c->ex, c->ey);

		worst = fmax(worst, fabs(got - ref) / ref);
		CHECK_NEAR(got / ref, 1.0, 2e-6);
	}
	/* Scale invariance: 1e-3 and 1e4 times the "off axis" scene, and
	 * 1e38 and 1e-38 (the solid angle's products are of degree 8 in the
	 * lengths: without its scaling, 1e38 overflows) */
	for (i = 0; i < 4; i++) {
		const struct rect_case *c = &rect_cases[4];
		const float scale[] = {1e-3f, 1e4f, 1e38f, 1e-38f};
		float k = scale[i];
		double ref = rect_case_closed_form(c);
		double got = rd_sphrect_solid_angle(
		    rd_v3_scale(c->o, k), rd_v3_scale(c->corner, k),
		    rd_v3_scale(c->ex, k), rd_v3_scale(c->ey, k));

		worst = fmax(worst, fabs(got - ref) / ref);
		CHECK_NEAR(got / ref, 1.0, 2e-6);
	}
	printf("  worst relative error %.3g (tolerance 2e-6)\n", worst);
}

/* Midpoint rule on a 1000 x 1000 grid of |cos| / r^2 dA, in double */
static double rect_brute_force(const struct rect_case *c)
{
	enum { G = 1000 };
	double ex[3] = {c->ex.x, c->ex.y, c->ex.z};
	double ey[3] = {c->ey.x, c->ey.y, c->ey.z};
	double oc[3] = {(double)c->corner.x - c->o.x,
			(double)c->corner.y - c->o.y,
			(double)c->corner.z - c->o.z};
	double n[3] = {ex[1] * ey[2] - ex[2] * ey[1],
		       ex[2] * ey[0] - ex[0] * ey[2],
		       ex[0] * ey[1] - ex[1] * ey[0]};
	double area = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), sum = 0.0;
	int i, j, k;

	for (k = 0; k < 3; k++)
		n[k] /= area;
	for (i = 0; i < G; i++) {
		double s = (i + 0.5) / G;

		for (j = 0; j < G; j++) {
			double t = (j + 0.5) / G, p[3], r2, h;

			for (k = 0; k < 3; k++)
				p[k] = oc[k] + s * ex[k] + t * ey[k];
			r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
			h = fabs(p[0] * n[0] + p[1] * n[1] + p[2] * n[2]);
			sum += h / (r2 * sqrt(r2));
		}
	}
	return sum * area / ((double)G * G);
}

/* Tolerance 1e-4 relative: the midpoint rule's error here is below 1e-5
 * for the nearest point (0.05 from the plane, cells of 1e-3). */
static void test_sphrect_brute_force(void)
{
	double worst = 0.0;
	int i;

	for (i = 1; i < N_RECT_CASES; i++) {
		const struct rect_case *c = &rect_cases[i];
		double ref = rect_brute_force(c);
		double got =
		    rd_sphrect_solid_angle(c->o, c->corner, c->ex, c->ey);

		worst = fmax(worst, fabs(got - ref) / ref);
		CHECK_NEAR(got / ref, 1.0, 1e-4);
	}
	printf("  worst relative error %.3g (tolerance 1e-4)\n", worst);
}

/* 1e6 samples, the edges of the unit square included, over configurations
 * from 1e-3 to 1e4 times the light's size: always on the rectangle. */
static void test_sphrect_points_on_rect(void)
{
	const float edge[] = {0.0f, 0x1p-24f, 1e-7f,
			      0.5f, 0.999f,   ONE_MINUS_ULP};
	struct rect_case extra[] = {
	    RECT("tiny light", V(0.0f, 0.1f, 0.5f), V(-5e-4f, -5e-4f, 0.0f),
		 V(1e-3f, 0, 0), V(0, 1e-3f, 0)),
	    RECT("huge light", V(3.0f, -7.0f, 1.0f), V(-500.0f, -500.0f, 0.0f),
		 V(1000.0f, 0, 0), V(0, 1000.0f, 0)),
	    RECT("far 1e4", V(0.0f, 0.0f, 1e4f), UNIT_CORNER, UNIT_EX, UNIT_EY),
	    RECT("in plane", V(3.0f, 0.0f, 0.0f), UNIT_CORNER, UNIT_EX,
		 UNIT_EY),
	    RECT("far side", V(-900.0f, 20.0f, 40.0f), UNIT_CORNER, UNIT_EX,
		 UNIT_EY),
	};
	enum { N_EXTRA = sizeof(extra) / sizeof(extra[0]) };
	struct rect_case *all[N_RECT_CASES + N_EXTRA];
	struct rd_pcg32 rng;
	long bad_nan = 0, bad_st = 0, bad_plane = 0, bad_out = 0, total = 0;
	double worst = 0.0;
	int i, n = 0, per;

	for (i = 0; i < N_RECT_CASES; i++)
		all[n++] = &rect_cases[i];
	for (i = 0; i < N_EXTRA; i++)
		all[n++] = &extra[i];
	per = 1000000 / n + 1;
	rd_pcg32_seed(&rng, 21, 3);
	for (i = 0; i < n; i++) {
		struct rect_case *c = all[i];
		double size = fmax(rd_v3_len(c->ex), rd_v3_len(c->ey));
		double nx =
		    (double)c->ex.y * c->ey.z - (double)c->ex.z * c->ey.y;
		double ny =
		    (double)c->ex.z * c->ey.x - (double)c->ex.x * c->ey.z;
		double nz =
		    (double)c->ex.x * c->ey.y - (double)c->ex.y * c->ey.x;
		double nl = sqrt(nx * nx + ny * ny + nz * nz);
		int j;

		rect_case_init(c);
		for (j = 0; j < per; j++) {
			float u, v, so, to;
			rd_vec3 p;
			double q[3], s, t, h;

			if (j < 36) {
				u = edge[j % 6];
				v = edge[j / 6];
			} else {
				u = rd_pcg32_unit(&rng);
				v = rd_pcg32_unit(&rng);
			}
			p = rd_sphrect_sample_st(&c->sr, u, v, &so, &to);
			total++;
			if (!rd_v3_finite(p) || isnan(so) || isnan(to)) {
				bad_nan++;
				continue;
			}
			q[0] = (double)p.x - c->corner.x;
			q[1] = (double)p.y - c->corner.y;
			q[2] = (double)p.z - c->corner.z;
			s = (q[0] * c->ex.x + q[1] * c->ex.y + q[2] * c->ex.z) /
			    ((double)rd_v3_dot(c->ex, c->ex));
			t = (q[0] * c->ey.x + q[1] * c->ey.y + q[2] * c->ey.z) /
			    ((double)rd_v3_dot(c->ey, c->ey));
			h = fabs(q[0] * nx + q[1] * ny + q[2] * nz) / nl;
			if (s < -1e-5 || s > 1.0 + 1e-5 || t < -1e-5 ||
			    t > 1.0 + 1e-5)
				bad_out++;
			if (!(so >= 0.0f && so <= 1.0f && to >= 0.0f &&
			      to <= 1.0f) ||
			    fabs(s - so) > 1e-5 || fabs(t - to) > 1e-5)
				bad_st++;
			if (h > 1e-5 * size)
				bad_plane++;
			worst = fmax(
			    worst, fmax(fmax(-s, s - 1.0), fmax(-t, t - 1.0)));
		}
	}
	printf("  %ld samples, worst overshoot of s, t %.3g\n", total, worst);
	CHECK(total >= 1000000);
	CHECK(bad_nan == 0);
	CHECK(bad_out == 0);
	CHECK(bad_st == 0);
	CHECK(bad_plane == 0);
}

static void test_sphrect_guards(void)
{
	rd_vec3 corner = UNIT_CORNER, ex = UNIT_EX, ey = UNIT_EY;
	struct rd_sphrect sr;
	rd_vec3 p;

	/* 1e4 away: 1e-8 sr, below the guard, falls back to area sampling */
	CHECK(rd_sphrect_init(&sr, rd_v3(0, 0, 1e4f), corner, ex, ey) == 0);
	CHECK(sr.solid_angle == 0.0f);
	p = rd_sphrect_sample(&sr, 0.25f, 0.75f);
	CHECK_NEAR(p.x, -0.25, 1e-7);
	CHECK_NEAR(p.y, 0.25, 1e-7);
	CHECK(rd_sphrect_solid_angle(rd_v3(0, 0, 1e4f), corner, ex, ey) ==
	      0.0f);
	/* 1e3 away: 1e-6 sr, just above it */
	CHECK(rd_sphrect_init(&sr, rd_v3(0, 0, 999.0f), corner, ex, ey) == 1);
	/* in the plane, outside and inside the rectangle, and nearly so */
	CHECK(rd_sphrect_init(&sr, rd_v3(2.0f, 0, 0), corner, ex, ey) == 0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0.2f, 0.3f, 0), corner, ex, ey) == 0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0.2f, 0.3f, 1e-9f), corner, ex, ey) ==
	      0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0.2f, 0.3f, -1e-9f), corner, ex, ey) ==
	      0);
	/* just above the rectangle: the whole hemisphere, nearly */
	CHECK(rd_sphrect_init(&sr, rd_v3(0.2f, 0.3f, 1e-5f), corner, ex, ey) ==
	      1);
	CHECK(sr.solid_angle > 6.28f && sr.solid_angle <= 2.0f * RD_SAMPLE_PI);
	/* degenerate, skewed and non-finite lights and points */
	CHECK(rd_sphrect_init(&sr, rd_v3(0, 0, 1), corner, rd_v3(0, 0, 0),
			      ey) == 0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0, 0, 1), corner, ex, ex) == 0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0, 0, 1), corner, ex,
			      rd_v3(0.5f, 1.0f, 0)) == 0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0, NAN, 1), corner, ex, ey) == 0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0, 0, INFINITY), corner, ex, ey) == 0);
	CHECK(rd_sphrect_init(&sr, rd_v3(0, 0, 1), corner, rd_v3(FLT_MAX, 0, 0),
			      rd_v3(0, FLT_MAX, 0)) == 0);
	/* the pdf helper agrees with init bit for bit */
	CHECK(rd_sphrect_init(&sr, rd_v3(0.3f, 0.1f, 0.2f), corner, ex, ey) ==
	      1);
	CHECK(sr.solid_angle ==
	      rd_sphrect_solid_angle(rd_v3(0.3f, 0.1f, 0.2f), corner, ex, ey));
}

/* The same light seen from a point and from its mirror image through the
 * light's plane, and with corner and edges permuted, has one solid angle. */
static void test_sphrect_symmetry(void)
{
	rd_vec3 corner = UNIT_CORNER, ex = UNIT_EX, ey = UNIT_EY;
	const rd_vec3 pts[] = {{0.3f, -0.2f, 0.8f},
			       {2.0f, 1.5f, 0.7f},
			       {0.01f, 0.02f, 0.003f},
			       {7.0f, -3.0f, 0.2f}};
	int i;

	for (i = 0; i < 4; i++) {
		rd_vec3 o = pts[i], m = rd_v3(o.x, o.y, -o.z);
		float a = rd_sphrect_solid_angle(o, corner, ex, ey);
		float b = rd_sphrect_solid_angle(m, corner, ex, ey);
		/* the same rectangle from the opposite corner, edges swapped */
		float c = rd_sphrect_solid_angle(o, rd_v3(0.5f, 0.5f, 0),
						 rd_v3_neg(ey), rd_v3_neg(ex));

		CHECK(a > 0.0f);
		CHECK_NEAR(b / a, 1.0, 1e-6);
		CHECK_NEAR(c / a, 1.0, 1e-6);
	}
}

/* The code as it was before the one-atan2 rewrite, kept as the reference:
 * the frame, the four interior angles of the edge planes by atan2, their
 * sum less 2 pi for the solid angle (Urena et al.), k = 2 pi - g2 - g3 and
 * the sampler on sin and cos of u S + k. OLD_SPHRECT(T, F) writes it for
 * the type T with the maths functions F(sqrt) etc.; the references are
 * the long double ones. In double the sum loses digits as 1 / w (1e-9 at
 * 1e-6 sr), and the sampler's cos(au) b0 - b1 keeps only ~5 digits for a
 * point 1e-6 of the light's size from its plane (errors up to 4e-4 in s);
 * long double keeps 11 bits more of both. */
typedef long double ldbl;
#define PI_L 3.141592653589793238462643383279502884L /* PI_D is a double */
#define FN_L(f) f##l
#define FN_D(f) f

#define OLD_SPHRECT(T, F)                                                      \
	struct old_rect_##T {                                                  \
		T x0, x1, y0, y1, z0, exl, eyl, b0, b1, n0y, k, s;             \
	};                                                                     \
                                                                               \
	static void old_nrm_##T(T n[3], T x, T y, T z)                         \
	{                                                                      \
		T l = F(sqrt)(x * x + y * y + z * z);                          \
                                                                               \
		n[0] = x / l, n[1] = y / l, n[2] = z / l;                      \
	}                                                                      \
                                                                               \
	/* the angle between -a and b */                                       \
	static T old_angle_##T(const T a[3], const T b[3])                     \
	{                                                                      \
		T c[3] = {a[1] * b[2] - a[2] * b[1],                           \
			  a[2] * b[0] - a[0] * b[2],                           \
			  a[0] * b[1] - a[1] * b[0]};                          \
                                                                               \
		return F(atan2)(F(sqrt)(c[0] * c[0] + c[1] * c[1] +            \
					c[2] * c[2]),                          \
				-(a[0] * b[0] + a[1] * b[1] + a[2] * b[2]));   \
	}                                                                      \
                                                                               \
	/* No guards: the caller runs it on lights rd_sphrect_init took */     \
	static T old_init_##T(struct old_rect_##T *r,                          \
			      const struct rect_case *c)                       \
	{                                                                      \
		T ex[3] = {c->ex.x, c->ex.y, c->ex.z};                         \
		T ey[3] = {c->ey.x, c->ey.y, c->ey.z};                         \
		T d[3] = {(T)c->corner.x - c->o.x, (T)c->corner.y - c->o.y,    \
			  (T)c->corner.z - c->o.z};                            \
		T x[3], y[3], z[3], zl, n[4][3], g[4];                         \
		int i;                                                         \
                                                                               \
		r->exl =                                                       \
		    F(sqrt)(ex[0] * ex[0] + ex[1] * ex[1] + ex[2] * ex[2]);    \
		r->eyl =                                                       \
		    F(sqrt)(ey[0] * ey[0] + ey[1] * ey[1] + ey[2] * ey[2]);    \
		for (i = 0; i < 3; i++)                                        \
			x[i] = ex[i] / r->exl;                                 \
		z[0] = ex[1] * ey[2] - ex[2] * ey[1];                          \
		z[1] = ex[2] * ey[0] - ex[0] * ey[2];                          \
		z[2] = ex[0] * ey[1] - ex[1] * ey[0];                          \
		zl = F(sqrt)(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);         \
		for (i = 0; i < 3; i++)                                        \
			z[i] /= zl;                                            \
		y[0] = z[1] * x[2] - z[2] * x[1];                              \
		y[1] = z[2] * x[0] - z[0] * x[2];                              \
		y[2] = z[0] * x[1] - z[1] * x[0];                              \
		r->x0 = d[0] * x[0] + d[1] * x[1] + d[2] * x[2];               \
		r->y0 = d[0] * y[0] + d[1] * y[1] + d[2] * y[2];               \
		r->z0 = -F(fabs)(d[0] * z[0] + d[1] * z[1] + d[2] * z[2]);     \
		r->x1 = r->x0 + r->exl;                                        \
		r->y1 = r->y0 + r->eyl;                                        \
		old_nrm_##T(n[0], 0, r->z0, -r->y0);                           \
		old_nrm_##T(n[1], -r->z0, 0, r->x1);                           \
		old_nrm_##T(n[2], 0, -r->z0, r->y1);                           \
		old_nrm_##T(n[3], r->z0, 0, -r->x0);                           \
		for (i = 0; i < 4; i++)                                        \
			g[i] = old_angle_##T(n[i], n[(i + 1) & 3]);            \
		r->s = g[0] + g[1] + g[2] + g[3] - 2 * (T)PI_L;                \
		r->k = 2 * (T)PI_L - g[2] - g[3];                              \
		r->b0 = n[0][2];                                               \
		r->b1 = n[2][2];                                               \
		r->n0y = F(fabs)(n[0][1]);                                     \
		return r->s;                                                   \
	}                                                                      \
                                                                               \
	static T old_clamp_##T(T x, T lo, T hi)                                \
	{                                                                      \
		return F(fmin)(F(fmax)(x, lo), hi);                            \
	}                                                                      \
                                                                               \
	static void old_one_pm_h_##T(T y, T r, T dd, T *m, T *p)               \
	{                                                                      \
		T small = dd / (r * (r + F(fabs)(y)));                         \
                                                                               \
		if (y >= 0) {                                                  \
			*m = small;                                            \
			*p = 1 + y / r;                                        \
		} else {                                                       \
			*m = 1 - y / r;                                        \
			*p = small;                                            \
		}                                                              \
	}                                                                      \
                                                                               \
	/* The old rd_sphrect_sample_st for an accepted light, as it was */    \
	static void old_sample_##T(const struct old_rect_##T *sr, float u,     \
				   float v, T *s_out, T *t_out)                \
	{                                                                      \
		T au, sa, fu, q, xu, dd, r0, r1, h0, h1, hv, m0, p0, m1, p1,   \
		    mv, pv, mp, yv, one = 1;                                   \
                                                                               \
		au = u * sr->s + sr->k;                                        \
		sa = F(sin)(au);                                               \
		if (sa == 0) {                                                 \
			xu = 0;                                                \
		} else {                                                       \
			fu = (F(cos)(au) * sr->b0 - sr->b1) / sa;              \
			q = (F(fabs)(fu) - sr->n0y) * (F(fabs)(fu) + sr->n0y); \
			if (q > 0)                                             \
				xu = F(copysign)(one, fu) * -sr->z0 /          \
				     F(sqrt)(q);                               \
			else                                                   \
				xu = fu > 0 ? sr->x1 : sr->x0;                 \
		}                                                              \
		xu = old_clamp_##T(xu, sr->x0, sr->x1);                        \
		dd = xu * xu + sr->z0 * sr->z0;                                \
		r0 = F(sqrt)(dd + sr->y0 * sr->y0);                            \
		r1 = F(sqrt)(dd + sr->y1 * sr->y1);                            \
		h0 = sr->y0 / r0;                                              \
		h1 = sr->y1 / r1;                                              \
		old_one_pm_h_##T(sr->y0, r0, dd, &m0, &p0);                    \
		old_one_pm_h_##T(sr->y1, r1, dd, &m1, &p1);                    \
		hv = h0 + v * (h1 - h0);                                       \
		mv = (one - v) * m0 + v * m1;                                  \
		pv = (one - v) * p0 + v * p1;                                  \
		mp = mv * pv;                                                  \
		if (mp > 0)                                                    \
			yv = hv * F(sqrt)(dd) / F(sqrt)(mp);                   \
		else                                                           \
			yv = hv > 0 ? sr->y1 : sr->y0;                         \
		yv = old_clamp_##T(yv, sr->y0, sr->y1);                        \
		*s_out = old_clamp_##T((xu - sr->x0) / sr->exl, 0, one);       \
		*t_out = old_clamp_##T((yv - sr->y0) / sr->eyl, 0, one);       \
	}

OLD_SPHRECT(ldbl, FN_L)
OLD_SPHRECT(double, FN_D)

/* Lights of random size and orientation, seen from either side (the sign
 * of h), from four kinds of point: kind 0 random_rect's (1e-3 to 1e3 times
 * the size); 1 far, 30 to 3000 times the size in any direction, grazing
 * included (1e-4 sr down to below 1e-6: the guard); 2 just above the
 * inside, 1e-6 to 1e-2 times the size (near 2 pi); 3 just above the
 * diagonal or an edge's line, where a half's denominator cancels. */
static void random_rect_kind(struct rd_pcg32 *rng, struct rect_case *c,
			     int kind)
{
	rd_vec3 n, dir, centre;
	float a, b, size, h, s, t;

	random_rect(rng, c);
	if (kind == 0)
		return;
	n = rd_v3_norm(rd_v3_cross(c->ex, c->ey));
	a = rd_v3_len(c->ex);
	b = rd_v3_len(c->ey);
	size = fmaxf(a, b);
	if (kind == 1) {
		dir = rd_sample_uniform_sphere(rd_pcg32_unit(rng),
					       rd_pcg32_unit(rng));
		centre = rd_v3_add(c->corner,
				   rd_v3_scale(rd_v3_add(c->ex, c->ey), 0.5f));
		h = powf(10.0f, 1.5f + 2.0f * rd_pcg32_unit(rng)) * size;
		c->o = rd_v3_add(centre, rd_v3_scale(dir, h));
		return;
	}
	h = powf(10.0f, -5.9f + 3.9f * rd_pcg32_unit(rng)) * size;
	if (rd_pcg32_unit(rng) < 0.5f)
		h = -h;
	s = rd_pcg32_unit(rng);
	t = rd_pcg32_unit(rng);
	if (kind == 3) {
		float w = rd_pcg32_unit(rng);

		/* the diagonal s = t, or an edge's line extended */
		if (w < 0.4f)
			t = s;
		else if (w < 0.7f)
			t = w < 0.55f ? 0.0f : 1.0f, s = 3.0f * s - 1.0f;
		else
			s = w < 0.85f ? 0.0f : 1.0f, t = 3.0f * t - 1.0f;
	}
	/* the corner at the origin, so that the float o keeps h's digits */
	c->corner = rd_v3(0, 0, 0);
	c->o = rd_v3_add(
	    rd_v3_add(rd_v3_scale(c->ex, s), rd_v3_scale(c->ey, t)),
	    rd_v3_scale(n, h));
}

/* The solid angle against the old formula in long double, 4 x 25000
 * lights: within 1e-9 relative, from 1e-4 sr up as below it. The new
 * formula has no term that cancels as w shrinks (it measures ~1e-12 at
 * 1e-6 sr, which is the long double reference's own ~1e-18 / w), so the
 * small ones need no looser bound; the old sum in double, printed beside,
 * would fail it there. The largest differences, ~2e-10, are the problem's
 * own: a point 1e-6 of the size above an edge sees w change by 2 / z0 per
 * unit of sideways offset, and the double frame's offset carries eps |o -
 * corner|. Also init and rd_sphrect_solid_angle agree bit for bit on
 * every light, those init declines included. */
static void test_sphrect_solid_angle_reference(void)
{
	const char *kinds[] = {"random", "far", "above the inside",
			       "above a diagonal or edge"};
	struct rd_pcg32 rng;
	long bad_bits = 0, bad_rel = 0;
	int kind, i;

	rd_pcg32_seed(&rng, 41, 5);
	for (kind = 0; kind < 4; kind++) {
		double worst_big = 0.0, worst_small = 0.0, old_small = 0.0;
		double wmin = 1e9, wmax = 0.0;
		int ran = 0;

		for (i = 0; i < 25000; i++) {
			struct rect_case c;
			struct rd_sphrect sr;
			struct old_rect_ldbl ol;
			struct old_rect_double od;
			double w, ref, rel;

			random_rect_kind(&rng, &c, kind);
			rd_sphrect_init(&sr, c.o, c.corner, c.ex, c.ey);
			if (sr.solid_angle != rd_sphrect_solid_angle(
						  c.o, c.corner, c.ex, c.ey))
				bad_bits++;
			if (!sr.ok)
				continue; /* below 1e-6 sr or in the plane */
			ran++;
			w = sr.s;
			ref = (double)old_init_ldbl(&ol, &c);
			rel = fabs(w - ref) / ref;
			if (!(rel <= 1e-9)) {
				if (bad_rel++ < 5)
					printf("  %s %d: w %.17g, reference "
					       "%.17g, rel %.3g\n",
					       kinds[kind], i, w, ref, rel);
			}
			wmin = fmin(wmin, w);
			wmax = fmax(wmax, w);
			if (ref >= 1e-4) {
				worst_big = fmax(worst_big, rel);
			} else {
				double old = old_init_double(&od, &c);

				worst_small = fmax(worst_small, rel);
				old_small = fmax(old_small,
						 fabs(old - ref) / ref);
			}
		}
		printf("  %s: %d lights, %.3g to %.10g sr; worst relative "
		       "error %.3g from 1e-4 sr, %.3g below (the old sum in "
		       "double: %.3g)\n",
		       kinds[kind], ran, wmin, wmax, worst_big, worst_small,
		       old_small);
		CHECK(ran >= 10000);
	}
	CHECK(bad_bits == 0);
	CHECK(bad_rel == 0);
}

/* The sampler against the old one in long double: for 4 x 2500 lights
 * and 100 (u, v) each, (s, t) agree within 1e-6. The new sampler is
 * within half a float ulp (3e-8) of the exact map (checked against
 * __float128 outside this test) but in one case below; the reference,
 * keeping 11 bits more than the old double code, is off by up to ~3e-7 at
 * the height guard and by ~1e-16 far from it. So 1e-6 is the reference's
 * error with a margin of 3, while a change of the map itself (k's sign or
 * quadrant, S, the edge planes) moves (s, t) by 1e-3 and more.
 *
 * The case: a point within 1e-4 of the size from an edge's line outside
 * the light. There q = fu^2 - n0y^2 is a difference of two numbers within
 * 1e-8 of 1, and the old code and the new lose the same digits to it, up
 * to ~1e-3 in s at the height guard: for those lights the bound is 3e-3,
 * and the old code in double is printed beside. The old code in double
 * also strays up to 4e-4 for a point near the plane above the light, where
 * cos(au) b0 - b1 cancels; the new code takes that difference from
 * 1 - |cos au|, 1 - |b0|, 1 - |b1| and keeps to 1e-6 there. */
static void test_sphrect_sample_reference(void)
{
	struct rd_pcg32 rng;
	long bad = 0, total = 0, near_total = 0;
	double worst = 0.0, worst_old = 0.0, near_worst = 0.0,
	       near_old = 0.0;
	int kind, i, j;

	rd_pcg32_seed(&rng, 43, 11);
	for (kind = 0; kind < 4; kind++) {
		for (i = 0; i < 2500; i++) {
			struct rect_case c;
			struct rd_sphrect sr;
			struct old_rect_ldbl ol;
			struct old_rect_double od;
			double line, tol, *w, *wo;

			random_rect_kind(&rng, &c, kind);
			if (!rd_sphrect_init(&sr, c.o, c.corner, c.ex, c.ey))
				continue;
			old_init_ldbl(&ol, &c);
			old_init_double(&od, &c);
			od.s = fmin(od.s, 2.0 * PI_D);
			/* the distance from o to the nearest edge's line */
			line = fmin(
			    fmin(hypot(sr.x0, sr.z0), hypot(sr.x1, sr.z0)),
			    fmin(hypot(sr.y0, sr.z0), hypot(sr.y1, sr.z0)));
			if (line < 1e-4 * fmax(sr.exl, sr.eyl)) {
				tol = 3e-3;
				w = &near_worst;
				wo = &near_old;
				near_total += 100;
			} else {
				tol = 1e-6;
				w = &worst;
				wo = &worst_old;
			}
			for (j = 0; j < 100; j++) {
				float u = rd_pcg32_unit(&rng);
				float v = rd_pcg32_unit(&rng);
				float s1, t1;
				ldbl s0, t0;
				double sd, td, e;

				if (j < 4) {
					u = j & 1 ? ONE_MINUS_ULP : 0.0f;
					v = j & 2 ? ONE_MINUS_ULP : 0.0f;
				}
				rd_sphrect_sample_st(&sr, u, v, &s1, &t1);
				old_sample_ldbl(&ol, u, v, &s0, &t0);
				old_sample_double(&od, u, v, &sd, &td);
				e = fmax(fabs(s1 - (double)s0),
					 fabs(t1 - (double)t0));
				total++;
				*w = fmax(*w, e);
				*wo = fmax(*wo, fmax(fabs(sd - (double)s0),
						     fabs(td - (double)t0)));
				if (!(e <= tol) && bad++ < 5)
					printf("  kind %d light %d (w %.4g) u "
					       "%.9g v %.9g: (%.9g, %.9g), "
					       "reference (%.9Lg, %.9Lg)\n",
					       kind, i, sr.s, u, v, s1, t1, s0,
					       t0);
			}
		}
	}
	printf("  %ld samples: (s, t) within %.3g of the old code's in long "
	       "double (tolerance 1e-6; the old code in double: %.3g)\n",
	       total - near_total, worst, worst_old);
	printf("  %ld of them from points within 1e-4 of an edge's line: "
	       "within %.3g (tolerance 3e-3; the old code in double: %.3g)\n",
	       near_total, near_worst, near_old);
	CHECK(total >= 500000);
	CHECK(near_total < total / 4); /* kind 3 makes them, a quarter of all */
	CHECK(bad == 0);
}

/* The concentric disk's quarter-angle sin/cos polynomials against double
 * sin/cos over all of [-pi/4, pi/4]: within 2 float ulps of 1 (1.2e-7; the
 * polynomial's own truncation is below 3e-8 there, the rest is float
 * rounding of the Horner steps), so the disk is libm's to rounding. A
 * polynomial one term shorter is off by 3e-7 at the ends and fails. */
static void test_sincos_quarter(void)
{
	double ws = 0, wc = 0;
	for (int i = -200000; i <= 200000; i++) {
		float t = (float)(i * (0.25 * 3.14159265358979323846) / 200000), sv, cv;
		if (fabsf(t) > 0.25f * RD_SAMPLE_PI)
			continue;
		rd_sample__sincos_quarter(t, &sv, &cv);
		double es = fabs(sv - sin((double)t)), ec = fabs(cv - cos((double)t));
		ws = es > ws ? es : ws;
		wc = ec > wc ? ec : wc;
	}
	printf("  worst |sin error| %.3g, |cos error| %.3g (tolerance 1.2e-7)\n", ws, wc);
	CHECK(ws <= 1.2e-7 && wc <= 1.2e-7);
}

int main(void)
{
	rect_cases_setup();
	RUN(test_power_heuristic);
	RUN(test_cosine_hemisphere_basic);
	RUN(test_sincos_quarter);
	RUN(test_chisq_gamma_q);
	RUN(test_chisq_pooled);
	RUN(test_cosine_hemisphere_chisq);
	RUN(test_uniform_sphere_chisq);
	RUN(test_uniform_triangle);
	RUN(test_chisq_rejects_wrong_pdf);
	RUN(test_sphrect_closed_form);
	RUN(test_sphrect_brute_force);
	RUN(test_sphrect_chisq);
	RUN(test_sphrect_chisq_st);
	RUN(test_sphrect_points_on_rect);
	RUN(test_sphrect_guards);
	RUN(test_sphrect_symmetry);
	RUN(test_sphrect_solid_angle_reference);
	RUN(test_sphrect_sample_reference);
	TEST_MAIN_END();
}
