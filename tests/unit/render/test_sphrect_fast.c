/* Unit tests for the fast path of render/sphrect.c (the light's frame made
 * once, one complex product for the solid angle, polynomial atan2 and
 * sincos): the polynomials against long-double libm, the solid angle and
 * the sampled (s, t) against the double reference in the same file and a
 * long-double closed form, uniformity by chi-square, the guards; and
 * render/light.c's use of it: the sampler's and MIS's pdfs of one (light,
 * point) bit for bit, with the scene's frame and with a stale one. */
#include <float.h>
#include <stdint.h>

#include "core/rng.h"
#include "render/light.h"
#include "render/sample.h"
#include "render/sphrect.h"
#include "scene/scene.h"
#include "../../lib_chisq.h"
#include "../test.h"

/* chi-square tests expected to pass in this binary (the fast sampler on
 * six lights), each at alpha = 1e-3 / N_CHISQ (Bonferroni) */
#define N_CHISQ 6
#define PI_L 3.141592653589793238462643383279502884L
#define ONE_MINUS_ULP 0x1.fffffep-1f

typedef long double ldbl;

struct cfg {
	rd_vec3 o, corner, ex, ey;
};

static float uni(struct rd_pcg32 *r, float lo, float hi)
{
	return lo + (hi - lo) * rd_pcg32_unit(r);
}

/* A light of random orientation, size (0.1 to 10) and aspect ratio (1 to
 * max_aspect, either side the longer), its corner up to 10 from the
 * origin, seen from either side from a point over [-1, 2]^2 of its (s, t)
 * at 1e-5 to 3 times its longer side, or, with near, over [-0.2, 1.2]^2
 * at 1e-5 to 1e-2 of it */
static void random_cfg(struct rd_pcg32 *r, struct cfg *c, float max_aspect,
		       int near)
{
	rd_vec3 n = rd_sample_uniform_sphere(rd_pcg32_unit(r),
					     rd_pcg32_unit(r));
	rd_vec3 t, b, tt, bb;
	float phi = uni(r, 0, 6.2831853f);
	float a = powf(10.0f, uni(r, -1, 1));
	float k = powf(max_aspect, rd_pcg32_unit(r));
	float la = a, lb = a / k, s, tv, h;

	rd_v3_basis(n, &t, &b);
	tt = rd_v3_add(rd_v3_scale(t, cosf(phi)), rd_v3_scale(b, sinf(phi)));
	bb = rd_v3_cross(n, tt);
	if (rd_pcg32_unit(r) < 0.5f) {
		float w = la;
		la = lb, lb = w;
	}
	c->ex = rd_v3_scale(tt, la);
	c->ey = rd_v3_scale(bb, lb);
	c->corner = rd_v3(uni(r, -10, 10), uni(r, -10, 10), uni(r, -10, 10));
	if (near) {
		s = uni(r, -0.2f, 1.2f), tv = uni(r, -0.2f, 1.2f);
		h = powf(10.0f, uni(r, -5, -2)) * a;
	} else {
		s = uni(r, -1, 2), tv = uni(r, -1, 2);
		h = powf(10.0f, uni(r, -5, 0.5f)) * a;
	}
	if (rd_pcg32_unit(r) < 0.5f)
		h = -h;
	c->o = rd_v3_add(c->corner,
			 rd_v3_add(rd_v3_add(rd_v3_scale(c->ex, s),
					     rd_v3_scale(c->ey, tv)),
				   rd_v3_scale(n, h)));
}

/* The light's corner in the reference frame at c->o (x along ex, z = ex x
 * ey, y = z x x), in long double: x0, y0, the height h and the sides */
struct frame_l {
	ldbl x0, y0, h, exl, eyl;
};

static struct frame_l local_l(const struct cfg *c)
{
	ldbl ex[3] = {c->ex.x, c->ex.y, c->ex.z};
	ldbl ey[3] = {c->ey.x, c->ey.y, c->ey.z};
	ldbl d[3] = {(ldbl)c->corner.x - c->o.x, (ldbl)c->corner.y - c->o.y,
		     (ldbl)c->corner.z - c->o.z};
	ldbl x[3], z[3], y[3], zl;
	struct frame_l f;
	int i;

	f.exl = sqrtl(ex[0] * ex[0] + ex[1] * ex[1] + ex[2] * ex[2]);
	f.eyl = sqrtl(ey[0] * ey[0] + ey[1] * ey[1] + ey[2] * ey[2]);
	for (i = 0; i < 3; i++)
		x[i] = ex[i] / f.exl;
	z[0] = ex[1] * ey[2] - ex[2] * ey[1];
	z[1] = ex[2] * ey[0] - ex[0] * ey[2];
	z[2] = ex[0] * ey[1] - ex[1] * ey[0];
	zl = sqrtl(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
	for (i = 0; i < 3; i++)
		z[i] /= zl;
	y[0] = z[1] * x[2] - z[2] * x[1];
	y[1] = z[2] * x[0] - z[0] * x[2];
	y[2] = z[0] * x[1] - z[1] * x[0];
	f.x0 = d[0] * x[0] + d[1] * x[1] + d[2] * x[2];
	f.y0 = d[0] * y[0] + d[1] * y[1] + d[2] * y[2];
	f.h = fabsl(d[0] * z[0] + d[1] * z[1] + d[2] * z[2]);
	return f;
}

/* The solid angle in long double, in that frame: the antiderivative
 * atan(x y / (h r)) at the four corners */
static ldbl closed_form_l(const struct cfg *c)
{
	struct frame_l f = local_l(c);
	ldbl x0 = f.x0, y0 = f.y0, h = f.h, x1 = x0 + f.exl, y1 = y0 + f.eyl;
#define F(X, Y) atanl((X) * (Y) / (h * sqrtl((X) * (X) + (Y) * (Y) + h * h)))
	return F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0);
#undef F
}

/* The polynomial atan2 over the whole circle, at every magnitude and near
 * the octant boundaries, against atan2l: within 3e-14 relative plus 5e-16
 * absolute (the fit is within 2.7e-14 relative; the rest is rounding in
 * the division and the Horner steps, and of the pi/4, pi/2, pi offsets). */
static void test_atan2_poly(void)
{
	struct rd_pcg32 rng;
	double worst = 0.0, worst_rel_small = 0.0;
	long bad = 0;
	int i;

	rd_pcg32_seed(&rng, 5, 1);
	for (i = 0; i < 1000000; i++) {
		double th = -PI_L + 2 * PI_L * (i + 0.5) / 1000000;
		double m = pow(10.0, uni(&rng, -30, 30));
		double y = m * sin(th), x = m * cos(th);
		ldbl ref = atan2l(y, x);
		double got = rd_sphrect__atan2(y, x);
		double err = fabs((double)(got - ref));

		if (!(err <= 3e-14 * fabs((double)ref) + 5e-16))
			bad++;
		worst = fmax(worst, err);
	}
	/* small angles keep relative accuracy: the solid angle near 1e-6 sr */
	for (i = 0; i < 200000; i++) {
		double y = pow(10.0, uni(&rng, -12, 0)), x = uni(&rng, 0.5f, 2);
		ldbl ref = atan2l(y, x);
		double rel = fabs((double)((rd_sphrect__atan2(y, x) - ref) / ref));

		if (!(rel <= 3e-14))
			bad++;
		worst_rel_small = fmax(worst_rel_small, rel);
	}
	/* the axes and the octant boundaries, exactly and an ulp either side */
	for (i = 0; i < 16; i++) {
		ldbl ang = PI_L * i / 8 - PI_L;
		double y = (double)sinl(ang), x = (double)cosl(ang);
		int k;

		for (k = -1; k <= 1; k++) {
			double yy = nextafter(y, k > 0 ? 2.0 : k < 0 ? -2.0 : y);
			ldbl ref = atan2l(yy, x);
			double err = fabs((double)(rd_sphrect__atan2(yy, x) - ref));

			if (!(err <= 3e-14 * fabsl(ref) + 5e-16))
				bad++;
		}
	}
	CHECK(rd_sphrect__atan2(0.0, 1.0) == 0.0);
	CHECK(fabsl(rd_sphrect__atan2(1.0, 0.0) - PI_L / 2) <= 5e-16);
	CHECK(fabsl(rd_sphrect__atan2(0.0, -1.0) - PI_L) <= 5e-16);
	printf("  worst absolute error %.3g, relative below 1 rad %.3g "
	       "(tolerance 3e-14 relative + 5e-16)\n",
	       worst, worst_rel_small);
	CHECK(bad == 0);
}

/* The polynomial sincos on its domain [-pi/4, 2 pi + pi/4] (the light
 * sampler's u S is in [0, 2 pi]) against sinl, cosl: within 1e-14
 * absolute (fits within 4.3e-15 and 1e-16, reduction within 3e-16). */
static void test_sincos_poly(void)
{
	double ws = 0.0, wc = 0.0;
	int i, n = 1000000;

	for (i = 0; i <= n; i++) {
		double a = -PI_L / 4 + (2.5 * PI_L) * i / n, s, c;

		rd_sphrect__sincos(a, &s, &c);
		ws = fmax(ws, fabs((double)(s - sinl(a))));
		wc = fmax(wc, fabs((double)(c - cosl(a))));
	}
	printf("  worst |sin error| %.3g, |cos error| %.3g (tolerance 1e-14)\n",
	       ws, wc);
	CHECK(ws <= 1e-14 && wc <= 1e-14);
}

/* The fast solid angle against the double reference (rd_sphrect_init's
 * sr.s) and the long-double closed form, over random lights of aspect up
 * to 1000 seen from 1e-5 to 3 sizes away. The two share the frame to the
 * bit and differ in the formula (four-corner product vs holonomy) and the
 * atan2, each good to ~1e-14 absolute: so they agree within 3e-14 absolute
 * plus 1e-13 relative (3e-8 relative at the 1e-6 sr threshold); a wrong
 * formula, a lost wrap of 2 pi or a wrong frame would be off by orders
 * more. Against the closed form both are off by up to ~4e-12 relative:
 * the double frame's rounding (1e-16 of |corner - o|) is that much of the
 * height of a point 1e-5 of the light's size above it; tolerance 1e-11.
 * They decline the same configurations, and the float the pdf uses is the
 * reference's or an ulp from it. */
static void test_fast_solid_angle(void)
{
	struct rd_pcg32 rng;
	double worst_abs = 0.0, worst_rel_big = 0.0, worst_truth = 0.0,
	       worst_ref_truth = 0.0;
	long n = 0, n_big = 0, bad = 0, mismatch = 0, bad_float = 0;
	int i;

	rd_pcg32_seed(&rng, 17, 3);
	for (i = 0; i < 40000; i++) {
		struct cfg c;
		struct rd_sphrect sr;
		struct rd_light_frame f;
		double fast, ref, err, truth;
		float ff;
		int ok;

		random_cfg(&rng, &c, i % 4 == 3 ? 1000.0f : 100.0f, i % 3 == 0);
		ok = rd_sphrect_init(&sr, c.o, c.corner, c.ex, c.ey);
		rd_scene_light_frame_init(&f, c.ex, c.ey);
		fast = rd_sphrect__fast_solid_angle(&f, c.o, c.corner);
		ff = rd_sphrect_fast_solid_angle(&f, c.o, c.corner);
		if ((fast > 0.0) != (ok != 0)) {
			mismatch++;
			continue;
		}
		if (!ok)
			continue;
		n++;
		ref = sr.s;
		err = fabs(fast - ref);
		if (!(err <= 1e-13 * ref + 3e-14))
			bad++;
		if (ff != (float)fast ||
		    fabs((double)ff - sr.solid_angle) > 6e-8 * ref)
			bad_float++;
		worst_abs = fmax(worst_abs, err);
		if (ref >= 0.05) {
			n_big++;
			worst_rel_big = fmax(worst_rel_big, err / ref);
			truth = (double)closed_form_l(&c);
			worst_truth = fmax(worst_truth, fabs(fast - truth) / truth);
			worst_ref_truth =
			    fmax(worst_ref_truth, fabs(ref - truth) / truth);
		}
	}
	printf("  %ld lights (%ld of them >= 0.05 sr): worst |fast - ref| "
	       "%.3g sr, relative %.3g at >= 0.05 sr; vs the closed form in "
	       "long double %.3g (the reference %.3g); %ld declines disagree\n",
	       n, n_big, worst_abs, worst_rel_big, worst_truth, worst_ref_truth,
	       mismatch);
	CHECK(n > 20000 && n_big > 5000);
	CHECK(bad == 0);
	CHECK(bad_float == 0);
	CHECK(mismatch == 0);
	CHECK(worst_truth <= 1e-11);
}

/* Random lights of at least 0.05 sr (the light sampler's regime: it asks
 * for solid-angle sampling from about 0.1 sr by the centre estimate, which
 * for a long light is as low as ~0.05 sr exact) */
static void big_cfg(struct rd_pcg32 *r, struct cfg *c, struct rd_sphrect *sr,
		    float max_aspect, int near)
{
	do
		random_cfg(r, c, max_aspect, near);
	while (!rd_sphrect_init(sr, c->o, c->corner, c->ex, c->ey) ||
	       !(sr->s >= 0.05));
}

/* The fast sampler's (s, t) against the reference's for the same (u, v),
 * on lights of >= 0.05 sr, aspect up to 100, a third seen from 1e-5 to
 * 1e-2 of their size above the plane. The two differ by ~1e-14 in the
 * angles, so by that times |d(s,t)/d(au)| in (s, t) before the rounding to
 * float: the same float or an ulp off (1.2e-7) but where the map is steep
 * (points near the plane, u or v at 0 or 1), which get 1e-6. A shift of
 * 1e-4 in u (a wrong sampler) exceeds the 1.2e-7 at over 90 % of the
 * samples away from the plane (all but where the map is flat, under the
 * point): the comparison sees it. */
static void test_fast_sample_matches(void)
{
	const float edge[] = {0.0f, 1e-7f, 0.5f, 0.999f, ONE_MINUS_ULP};
	struct rd_pcg32 rng;
	double worst = 0.0, worst_near = 0.0;
	long n = 0, bad = 0, bad_near = 0, bad_nan = 0, caught = 0, tried = 0;
	int i, j;

	rd_pcg32_seed(&rng, 23, 5);
	for (i = 0; i < 3000; i++) {
		struct cfg c;
		struct rd_sphrect sr;
		struct rd_light_frame f;
		int near = i % 3 == 0;

		big_cfg(&rng, &c, &sr, 100.0f, near);
		rd_scene_light_frame_init(&f, c.ex, c.ey);
		for (j = 0; j < 125; j++) {
			float u, v, s0, t0, s1, t1, sa, s2, t2;
			double e;

			if (j < 25) {
				u = edge[j % 5];
				v = edge[j / 5];
			} else {
				u = rd_pcg32_unit(&rng);
				v = rd_pcg32_unit(&rng);
			}
			rd_sphrect_sample_st(&sr, u, v, &s0, &t0);
			if (!rd_sphrect_fast_sample(&f, c.o, c.corner, u, v,
						    &s1, &t1, &sa)) {
				bad++;
				continue;
			}
			n++;
			if (!(s1 >= 0.0f && s1 <= 1.0f && t1 >= 0.0f &&
			      t1 <= 1.0f))
				bad_nan++;
			e = fmax(fabs((double)s1 - s0), fabs((double)t1 - t0));
			if (near || j < 25) {
				worst_near = fmax(worst_near, e);
				if (!(e <= 1e-6))
					bad_near++;
			} else {
				worst = fmax(worst, e);
				if (!(e <= 1.2e-7))
					bad++;
			}
			/* the same comparison sees a sampler off by 1e-4 in u */
			if (!near && j >= 25 && u < 0.99f) {
				rd_sphrect_fast_sample(&f, c.o, c.corner,
						       u + 1e-4f, v, &s2, &t2,
						       &sa);
				tried++;
				if (fmax(fabs((double)s2 - s0),
					 fabs((double)t2 - t0)) > 1.2e-7)
					caught++;
			}
		}
	}
	printf("  %ld samples: worst |d(s, t)| %.3g (tolerance 1.2e-7), "
	       "near the plane or at the edges of [0,1]^2 %.3g (tolerance "
	       "1e-6); u off by 1e-4 caught %.1f%%\n",
	       n, worst, worst_near, 100.0 * caught / tried);
	CHECK(n >= 3000 * 125 - 10);
	CHECK(bad == 0);
	CHECK(bad_near == 0);
	CHECK(bad_nan == 0);
	CHECK(caught > tried * 9 / 10);
}

/* The light's (s, t) on a G x G grid, the expected count of a cell its
 * solid angle (closed form) over the whole, as test_sample.c does: the
 * fast sampler is uniform in solid angle. The same test rejects area
 * sampling and the reference with a 1 % wrong solid angle. */
enum { G = 16 };

static double st_closed_form(ldbl x0, ldbl x1, ldbl y0, ldbl y1, ldbl h)
{
#define F(X, Y) atanl((X) * (Y) / (h * sqrtl((X) * (X) + (Y) * (Y) + h * h)))
	return (double)(F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0));
#undef F
}

/* which: 0 the fast sampler, 1 area sampling, 2 the reference with the
 * solid angle 1 % too large */
static double st_chisq(const struct cfg *c, int which, int n, unsigned seed)
{
	static double expected[G * G];
	static long observed[G * G];
	struct rd_light_frame f;
	struct rd_sphrect sr;
	struct rd_pcg32 rng;
	struct frame_l fl = local_l(c);
	ldbl x0 = fl.x0, y0 = fl.y0, h = fl.h, exl = fl.exl, eyl = fl.eyl, total = 0;
	int i, j;

	for (i = 0; i < G; i++)
		for (j = 0; j < G; j++) {
			double w = st_closed_form(
			    x0 + exl * i / G, x0 + exl * (i + 1) / G,
			    y0 + eyl * j / G, y0 + eyl * (j + 1) / G, h);

			expected[i * G + j] = w;
			observed[i * G + j] = 0;
			total += w;
		}
	for (i = 0; i < G * G; i++)
		expected[i] *= n / (double)total;
	rd_scene_light_frame_init(&f, c->ex, c->ey);
	rd_sphrect_init(&sr, c->o, c->corner, c->ex, c->ey);
	sr.s *= 1.01;
	rd_pcg32_seed(&rng, seed, 9);
	for (i = 0; i < n; i++) {
		float u = rd_pcg32_unit(&rng), v = rd_pcg32_unit(&rng), s, t,
		      sa;
		int a, b;

		if (which == 0)
			rd_sphrect_fast_sample(&f, c->o, c->corner, u, v, &s,
					       &t, &sa);
		else if (which == 1)
			s = u, t = v;
		else
			rd_sphrect_sample_st(&sr, u, v, &s, &t);
		a = (int)(s * G);
		b = (int)(t * G);
		a = a < 0 ? 0 : a > G - 1 ? G - 1 : a;
		b = b < 0 ? 0 : b > G - 1 ? G - 1 : b;
		observed[a * G + b]++;
	}
	return rd_chisq_pooled(expected, observed, G * G,
			       RD_CHISQ_MIN_EXPECTED, NULL, NULL);
}

static void test_fast_sample_chisq(void)
{
	/* front, off axis, long thin (aspect 100), near the plane, behind,
	 * grazing from outside */
	static const struct cfg cases[N_CHISQ] = {
	    {{0.1f, 0.2f, 0.5f}, {-0.5f, -0.5f, 0}, {1, 0, 0}, {0, 1, 0}},
	    {{1.2f, 1.0f, 0.6f}, {-0.5f, -0.5f, 0}, {1, 0, 0}, {0, 1, 0}},
	    {{0.3f, 0.02f, 0.3f}, {-5.0f, -0.05f, 0}, {10, 0, 0}, {0, 0.1f, 0}},
	    {{0.1f, -0.2f, 1e-4f}, {-0.5f, -0.5f, 0}, {1, 0, 0}, {0, 1, 0}},
	    {{0.3f, -0.2f, -0.8f}, {-0.5f, -0.5f, 0}, {1, 0, 0}, {0, 1, 0}},
	    {{0.8f, 0.1f, 0.05f}, {-0.5f, -0.5f, 0}, {1, 0, 0}, {0, 1, 0}},
	};
	double pmin = 1.0, p;
	int i;

	for (i = 0; i < N_CHISQ; i++) {
		CHECK(rd_sphrect_solid_angle(cases[i].o, cases[i].corner,
					     cases[i].ex, cases[i].ey) >= 0.05f);
		p = st_chisq(&cases[i], 0, 200000, 700 + (unsigned)i);
		pmin = fmin(pmin, p);
		CHECK(p >= rd_chisq_alpha(N_CHISQ));
	}
	printf("  %d lights, smallest p %.4g (alpha %.3g)\n", N_CHISQ,
	       pmin, rd_chisq_alpha(N_CHISQ));
	/* the same test's power: area sampling, and a 1 % error in S */
	p = st_chisq(&cases[1], 1, 200000, 800);
	printf("  area sampling: p %.3g; the reference with S 1%% large: ", p);
	CHECK(p < rd_chisq_alpha(N_CHISQ));
	p = st_chisq(&cases[1], 2, 200000, 801);
	printf("p %.3g\n", p);
	CHECK(p < rd_chisq_alpha(N_CHISQ));
}

/* Lights and points at the ends of float: the fast path declines or
 * samples, never giving NaN or inf, and declines what the reference
 * declines (in the plane, degenerate or skewed edges, non-finite). */
static void test_fast_guards(void)
{
	const rd_vec3 corner = {-0.5f, -0.5f, 0}, ex = {1, 0, 0}, ey = {0, 1, 0};
	const float scale[] = {1e-38f, 1e-30f, 1e-3f, 1.0f, 1e4f, 1e30f, 1e38f};
	const rd_vec3 pts[] = {{0.1f, 0.2f, 0.5f}, {2.0f, 1.5f, 0.7f},
			       {0.2f, 0.3f, 1e-5f}, {0, 0, 999.0f},
			       {0, 0, 1e4f},	 {3.0f, 0, 0},
			       {0.2f, 0.3f, 0},	 {-900.0f, 20.0f, 40.0f}};
	struct rd_light_frame f;
	float s, t, sa;
	long bad = 0, agree = 0, n = 0;
	int i, j, k;

	/* scaled scenes: the solid angle is scale-free */
	for (i = 0; i < (int)(sizeof(scale) / sizeof(scale[0])); i++) {
		float m = scale[i];

		rd_scene_light_frame_init(&f, rd_v3_scale(ex, m),
					  rd_v3_scale(ey, m));
		CHECK(f.ok);
		for (j = 0; j < (int)(sizeof(pts) / sizeof(pts[0])); j++) {
			rd_vec3 o = rd_v3_scale(pts[j], m);
			rd_vec3 cn = rd_v3_scale(corner, m);
			float ref = rd_sphrect_solid_angle(
			    o, cn, rd_v3_scale(ex, m), rd_v3_scale(ey, m));
			int ok = rd_sphrect_fast_sample(&f, o, cn, 0.3f, 0.6f,
							&s, &t, &sa);

			n++;
			if (!isfinite(sa) || !(sa >= 0) || !(s >= 0 && s <= 1) ||
			    !(t >= 0 && t <= 1) || (ok != 0) != (sa > 0))
				bad++;
			if ((ok != 0) == (ref > 0) &&
			    fabs((double)sa - ref) <= 1e-6 * ref)
				agree++;
		}
	}
	printf("  %ld scaled configurations, %ld agree with the reference\n",
	       n, agree);
	CHECK(bad == 0);
	CHECK(agree == n);
	/* declined: in the plane, degenerate, skewed, non-finite */
	rd_scene_light_frame_init(&f, ex, ey);
	CHECK(!rd_sphrect_fast_sample(&f, rd_v3(0.2f, 0.3f, 1e-9f), corner,
				      0.5f, 0.5f, &s, &t, &sa) &&
	      sa == 0.0f);
	CHECK(!rd_sphrect_fast_sample(&f, rd_v3(0, 0, 1e4f), corner, 0.5f,
				      0.5f, &s, &t, &sa));
	CHECK(rd_sphrect_fast_sample(&f, rd_v3(0, 0, 999.0f), corner, 0.5f,
				     0.5f, &s, &t, &sa));
	CHECK(!rd_sphrect_fast_sample(&f, rd_v3(0, NAN, 1), corner, 0.5f,
				      0.5f, &s, &t, &sa));
	CHECK(!rd_sphrect_fast_sample(&f, rd_v3(0, 0, INFINITY), corner, 0.5f,
				      0.5f, &s, &t, &sa));
	CHECK(!rd_sphrect_fast_sample(&f, rd_v3(0, 0, 1),
				      rd_v3(-INFINITY, 0, 0), 0.5f, 0.5f, &s,
				      &t, &sa));
	CHECK(!rd_sphrect_fast_sample(&f, rd_v3(0, 0, 1), corner, NAN, 0.5f,
				      &s, &t, &sa) ||
	      (s >= 0 && s <= 1 && t >= 0 && t <= 1));
	rd_scene_light_frame_init(&f, rd_v3(0, 0, 0), ey);
	CHECK(!f.ok);
	rd_scene_light_frame_init(&f, ex, ex);
	CHECK(!f.ok);
	rd_scene_light_frame_init(&f, ex, rd_v3(0.5f, 1.0f, 0));
	CHECK(!f.ok);
	rd_scene_light_frame_init(&f, ex, rd_v3(NAN, 1, 0));
	CHECK(!f.ok);
	rd_scene_light_frame_init(&f, rd_v3(FLT_MAX, 0, 0),
				  rd_v3(0, FLT_MAX, 0));
	CHECK(f.ok);
	CHECK(!rd_sphrect_fast_sample(&f, rd_v3(0, 0, 1), corner, 0.5f, 0.5f,
				      &s, &t, &sa));
	CHECK(rd_sphrect_fast_sample(&f, rd_v3(0, 0, 1e38f),
				     rd_v3(-FLT_MAX / 2, -FLT_MAX / 2, 0),
				     0.5f, 0.5f, &s, &t, &sa) &&
	      isfinite(sa) && sa > 0);
	/* random garbage: finite in, finite out */
	{
		struct rd_pcg32 rng;

		rd_pcg32_seed(&rng, 99, 1);
		for (k = 0; k < 100000; k++) {
			rd_vec3 v[4];
			int q;

			for (q = 0; q < 4; q++) {
				v[q].x = uni(&rng, -1, 1) *
					 powf(10.0f, uni(&rng, -38, 38));
				v[q].y = uni(&rng, -1, 1) *
					 powf(10.0f, uni(&rng, -38, 38));
				v[q].z = uni(&rng, -1, 1) *
					 powf(10.0f, uni(&rng, -38, 38));
			}
			/* a rectangle from v[2]'s direction */
			{
				rd_vec3 nn = rd_v3_norm(v[2]), tt, bb;

				rd_v3_basis(nn, &tt, &bb);
				v[2] = rd_v3_scale(
				    tt, powf(10.0f, uni(&rng, -38, 38)));
				v[3] = rd_v3_scale(
				    bb, powf(10.0f, uni(&rng, -38, 38)));
			}
			rd_scene_light_frame_init(&f, v[2], v[3]);
			rd_sphrect_fast_sample(&f, v[0], v[1],
					       rd_pcg32_unit(&rng),
					       rd_pcg32_unit(&rng), &s, &t, &sa);
			if (!isfinite(sa) || !(sa >= 0) || !(s >= 0 && s <= 1) ||
			    !(t >= 0 && t <= 1))
				bad++;
		}
		CHECK(bad == 0);
	}
}

/* render/light.c: a one-sided rectangle (0.5 x 0.5 at y = 1, facing -y)
 * and a triangle, by power */
static const char scene_json[] =
    "{\"camera\":{\"origin\":[0,0,-3],\"target\":[0,0,0],\"vfov_deg\":40},"
    "\"materials\":{\"w\":{\"type\":\"lambert\"}},"
    "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,-5,0],[1,-5,0],[0,-5,"
    "1]]]}],"
    "\"lights\":[{\"type\":\"quad\",\"radiance\":[4,4,4],"
    "\"quad\":[[-0.6,1,-0.25],[-0.1,1,-0.25],[-0.1,1,0.25],[-0.6,1,0.25]]},"
    "{\"type\":\"triangle\",\"radiance\":[2,2,2],\"two_sided\":true,"
    "\"triangle\":[[0.1,1,-0.25],[0.6,1,-0.25],[0.1,1,0.25]]}]}";

/* For points all round the rectangle, near and far: the pdf of each
 * sample rd_light_sample returns equals rd_light_pdf of its point bit for
 * bit (by solid angle and by area both); the solid angle is the
 * reference's to float rounding; and a stale frame (the scene's zeroed, as
 * an edit of e1, e2 that does not refill it leaves it) gives the very same
 * samples and pdfs. */
static void test_light_pdf_bits(void)
{
	struct rd_scene *scene;
	struct rd_error err;
	struct rd_pcg32 rng;
	long n = 0, n_sa = 0, bad = 0, bad_sa = 0, bad_stale = 0;
	int i;

	if (rd_scene_parse_json(scene_json, sizeof(scene_json) - 1,
				"lights.json", &scene, &err)) {
		printf("  %s\n", err.msg);
		CHECK(0);
		return;
	}
	CHECK(scene->nlights == 2 && scene->lights[0].kind == RD_LIGHT_RECT);
	CHECK(scene->lights[0].frame.ok);
	rd_pcg32_seed(&rng, 3, 3);
	for (i = 0; i < 20000; i++) {
		const struct rd_light *l = &scene->lights[0];
		float r = powf(10.0f, uni(&rng, -2.5f, 0.7f));
		rd_vec3 dir = rd_sample_uniform_sphere(rd_pcg32_unit(&rng),
						       rd_pcg32_unit(&rng));
		rd_vec3 p = rd_v3_add(l->c, rd_v3_scale(dir, r));
		float u1 = rd_pcg32_unit(&rng), u2 = rd_pcg32_unit(&rng);
		struct rd_light_sample ls, ls2;
		struct rd_light_frame keep;
		float pdf, ref;

		/* u_pick 0.1 picks the rectangle (2/3 of the power) */
		if (!rd_light_sample(scene, NULL, p, 0.1f, u1, u2, &ls))
			continue;
		n++;
		pdf = rd_light_pdf(scene, NULL, 0, p, ls.point);
		if (memcmp(&pdf, &ls.pdf, sizeof(pdf)) != 0)
			bad++;
		/* by solid angle where light.c's centre estimate is clearly
		 * above 0.1 sr (then 1 / S to float rounding), by area where
		 * it is clearly below */
		ref = rd_sphrect_solid_angle(p, l->p, l->e1, l->e2);
		{
			rd_vec3 d = rd_v3_sub(l->c, p);
			double d2 = rd_v3_dot(d, d);
			double est = l->area * fabs(rd_v3_dot(d, l->n)) /
				     (d2 * sqrt(d2));
			int by_sa = ref > 0 &&
				    fabs(ls.pdf * ref / rd_scene_light_pick_pdf(
							    scene, 0) -
					 1.0) < 1e-6;

			n_sa += by_sa;
			if ((est > 0.11 && ref > 0 && !by_sa) ||
			    (est < 0.09 && by_sa))
				bad_sa++;
		}
		keep = scene->lights[0].frame;
		memset(&scene->lights[0].frame, 0, sizeof(keep));
		if (!rd_light_sample(scene, NULL, p, 0.1f, u1, u2, &ls2) ||
		    memcmp(&ls2.point, &ls.point, sizeof(ls.point)) != 0 ||
		    memcmp(&ls2.pdf, &ls.pdf, sizeof(ls.pdf)) != 0 ||
		    rd_light_pdf(scene, NULL, 0, p, ls.point) != pdf)
			bad_stale++;
		scene->lights[0].frame = keep;
	}
	printf("  %ld samples, %ld of them by solid angle: %ld pdfs differ "
	       "from rd_light_pdf's bits, %ld with a stale frame\n",
	       n, n_sa, bad, bad_stale);
	CHECK(n > 5000 && n_sa > 2000);
	CHECK(bad == 0);
	CHECK(bad_sa == 0);
	CHECK(bad_stale == 0);
	rd_scene_destroy(scene);
}

int main(void)
{
	RUN(test_atan2_poly);
	RUN(test_sincos_poly);
	RUN(test_fast_solid_angle);
	RUN(test_fast_sample_matches);
	RUN(test_fast_sample_chisq);
	RUN(test_fast_guards);
	RUN(test_light_pdf_bits);
	TEST_MAIN_END();
}
