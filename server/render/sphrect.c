/* Solid-angle sampling of rectangular lights (Urena et al. 2013), worked in
 * double so the sampler keeps its digits down to 1e-6 sr; the solid angle
 * in one atan2, without trig in the setup. render/ */
#include "sphrect.h"

#include <immintrin.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "core/cpu.h"
#include "scene/scene.h"

#define PI_D 3.14159265358979323846

struct dv {
	double x, y, z;
};

static struct dv dv_of(rd_vec3 a) { return (struct dv){a.x, a.y, a.z}; }

static struct dv dv_sub(struct dv a, struct dv b)
{
	return (struct dv){a.x - b.x, a.y - b.y, a.z - b.z};
}

static double dv_dot(struct dv a, struct dv b)
{
	return a.x * b.x + a.y * b.y + a.z * b.z;
}

static struct dv dv_cross(struct dv a, struct dv b)
{
	return (struct dv){a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z,
			   a.x * b.y - a.y * b.x};
}

static double dv_len(struct dv a) { return sqrt(dv_dot(a, a)); }

static struct dv dv_scale(struct dv a, double s)
{
	return (struct dv){a.x * s, a.y * s, a.z * s};
}

/* max and min that inline (fmax and fmin are libm calls, kept so by their
 * NaN rules); a NaN a gives b */
static double maxd(double a, double b) { return a > b ? a : b; }
static double mind(double a, double b) { return a < b ? a : b; }

static double clampd(double x, double lo, double hi)
{
	return mind(maxd(x, lo), hi); /* NaN goes to lo */
}

static int finite3(rd_vec3 a)
{
	return isfinite(a.x) && isfinite(a.y) && isfinite(a.z);
}

/* The rectangle in the paper's frame at o: what the solid angle, the
 * sampler's setup and the sampler itself share */
struct rect_local {
	double x0, x1, y0, y1, z0; /* z0 < 0: mirrored when seen from behind */
	double exl, eyl;
	double r00, r01; /* |(x0, y0, z0)| and |(x0, y1, z0)| */
};

/* |u||v| + u.v for the corners u, v of an edge, given |u||v| and |u x v|^2:
 * it cancels when u and v point apart (o near the edge), and is then
 * |u x v|^2 / (|u||v| - u.v), whose terms share a sign */
static double edge_sigma(double uv_len, double dot, double cross2)
{
	return dot >= 0.0 ? uv_len + dot : cross2 / (uv_len - dot);
}

/* The solid angle of the corners cij = (xi, yj, z0), z0 < 0, seen from the
 * origin; r00..r01 are their lengths.
 *
 * Each edge u -> v is the rotation taking u to v, the quaternion
 * (|u||v| + u.v, u x v) (unnormalised); the product of the four, c00 ->
 * c10 -> c11 -> c01 -> c00, turns about c00 by the solid angle (the
 * holonomy of the loop: Gauss-Bonnet). For a triangle a, b, c the product
 * of its first two edges has the scalar part |b| (|a||b||c| + (a.b)|c| +
 * (a.c)|b| + (b.c)|a|) and the part along b -|b|^2 a.(b x c): van
 * Oosterom and Strackee's tan(w/2) ("The Solid Angle of a Plane Triangle",
 * IEEE Trans. Biomed. Eng. 30(2), 1983). Splitting the rectangle into two
 * such triangles leaves a denominator that cancels, by eps r^3 against
 * z0 |ex||ey|, when o is just above the diagonal (6e-8 relative for a
 * light of aspect 1000 at the height guard); around the four edges there
 * is no diagonal. The edges' axes are the edge-plane normals times the
 * edge length (no cancellation), each scalar part is edge_sigma's, and the
 * products keep norms, so every rounding is eps of the result's norm: the
 * half-angle, in (0, pi), comes out within ~1e-14 relative from 1e-6 sr
 * to 2 pi - 1e-6, aspect 1000 included. One atan2. */
static double rect_holonomy(double x0, double x1, double y0, double y1,
			    double z0, double r00, double r10, double r11,
			    double r01)
{
	/* The widths of the corners as they are, and a scale: the products
	 * are of degree 8, which for float-sized inputs could overflow */
	double inv = 1.0 / maxd(maxd(r00, r10), maxd(r11, r01));
	double dx, dy, zz, s0, s1, s2, s3, n, p1, p2, v1[3], v2[3], c[3], qs,
	    qt;

	x0 *= inv, x1 *= inv, y0 *= inv, y1 *= inv, z0 *= inv;
	r00 *= inv, r10 *= inv, r11 *= inv, r01 *= inv;
	dx = x1 - x0;
	dy = y1 - y0;
	zz = z0 * z0;

	/* The edges' scalar parts; their axes are dx (0, z0, -y0),
	 * dy (-z0, 0, x1), dx (0, -z0, y1), dy (z0, 0, -x0) */
	s0 = edge_sigma(r00 * r10, x0 * x1 + y0 * y0 + zz,
			dx * dx * (y0 * y0 + zz));
	s1 = edge_sigma(r10 * r11, x1 * x1 + y0 * y1 + zz,
			dy * dy * (x1 * x1 + zz));
	s2 = edge_sigma(r11 * r01, x0 * x1 + y1 * y1 + zz,
			dx * dx * (y1 * y1 + zz));
	s3 = edge_sigma(r01 * r00, x0 * x0 + y0 * y1 + zz,
			dy * dy * (x0 * x0 + zz));

	/* p1 + v1: edges 1 after 0 (c00 -> c11 by way of c10); p2 + v2:
	 * edges 3 after 2. The cross product of each pair is n = -z0 dx dy
	 * (the triple product) times their shared corner. */
	n = -z0 * dx * dy;
	p1 = s0 * s1 + dx * dy * x1 * y0;
	v1[0] = -s0 * dy * z0 + n * x1;
	v1[1] = s1 * dx * z0 + n * y0;
	v1[2] = -s1 * dx * y0 + s0 * dy * x1 + n * z0;
	p2 = s2 * s3 + dx * dy * x0 * y1;
	v2[0] = s2 * dy * z0 + n * x0;
	v2[1] = -s3 * dx * z0 + n * y1;
	v2[2] = s3 * dx * y1 - s2 * dy * x0 + n * z0;

	/* The loop (p2 + v2)(p1 + v1): its scalar part and minus its part
	 * along c00 / r00, using v1.c00 = -n r00 r10, v2.c00 = -n r00 r01 */
	qs = p2 * p1 - (v2[0] * v1[0] + v2[1] * v1[1] + v2[2] * v1[2]);
	c[0] = v2[1] * v1[2] - v2[2] * v1[1];
	c[1] = v2[2] * v1[0] - v2[0] * v1[2];
	c[2] = v2[0] * v1[1] - v2[1] * v1[0];
	qt = n * (p2 * r10 + p1 * r01) -
	     (x0 * c[0] + y0 * c[1] + z0 * c[2]) / r00;
	/* qt >= 0 but for rounding (w < 2 pi): atan2(+0, qs < 0) is pi */
	return 2.0 * atan2(maxd(qt, 0.0), qs);
}

/* The solid angle of the rectangle at o, in double, filling *rl; 0 when
 * init would decline. init and rd_sphrect_solid_angle both take it from
 * here, and noinline makes them run the very same instructions: inlined
 * into each, the compiler would be free to contract a*b + c into an fma in
 * one and not the other, and the light sampler's and MIS's pdfs of one
 * direction must agree bit for bit. */
static __attribute__((noinline)) double
rect_local_solid_angle(struct rect_local *rl, rd_vec3 o, rd_vec3 corner,
		       rd_vec3 ex, rd_vec3 ey)
{
	struct dv dex, dey, x, y, z, d;
	double exl, eyl, zl, x0, y0, z0, x1, y1, zz, r00, r10, r11, r01, s;

	/* Local frame: x along ex, y along ey, z the normal */
	if (!finite3(o) || !finite3(corner) || !finite3(ex) || !finite3(ey))
		return 0.0;
	dex = dv_of(ex);
	dey = dv_of(ey);
	exl = dv_len(dex);
	eyl = dv_len(dey);
	if (!(exl > 0.0) || !(eyl > 0.0) || !isfinite(exl * eyl))
		return 0.0;
	x = dv_scale(dex, 1.0 / exl);
	if (fabs(dv_dot(x, dey)) > 1e-3 * eyl)
		return 0.0; /* a parallelogram: area sampling handles it */
	z = dv_cross(dex, dey);
	zl = dv_len(z);
	if (!(zl > 0.0))
		return 0.0;
	z = dv_scale(z, 1.0 / zl);
	y = dv_cross(z, x);

	d = dv_sub(dv_of(corner), dv_of(o));
	x0 = dv_dot(d, x);
	y0 = dv_dot(d, y);
	z0 = dv_dot(d, z);
	if (!(fabs(z0) > RD_SPHRECT_MIN_HEIGHT * maxd(exl, eyl)))
		return 0.0;
	/* Seen from behind: mirror z (an isometry, so the solid angle and the
	 * uniformity of the map are unchanged); the paper wants z0 < 0. */
	if (z0 > 0.0)
		z0 = -z0;
	x1 = x0 + exl;
	y1 = y0 + eyl;

	zz = z0 * z0;
	r00 = sqrt(x0 * x0 + y0 * y0 + zz);
	r10 = sqrt(x1 * x1 + y0 * y0 + zz);
	r11 = sqrt(x1 * x1 + y1 * y1 + zz);
	r01 = sqrt(x0 * x0 + y1 * y1 + zz);
	s = rect_holonomy(x0, x1, y0, y1, z0, r00, r10, r11, r01);
	if (!(s >= RD_SPHRECT_MIN_SOLID_ANGLE))
		return 0.0;
	s = mind(s, 2.0 * PI_D);

	rl->x0 = x0;
	rl->x1 = x1;
	rl->y0 = y0;
	rl->y1 = y1;
	rl->z0 = z0;
	rl->exl = exl;
	rl->eyl = eyl;
	rl->r00 = r00;
	rl->r01 = r01;
	return s;
}

int rd_sphrect_init(struct rd_sphrect *sr, rd_vec3 o, rd_vec3 corner,
		    rd_vec3 ex, rd_vec3 ey)
{
	struct rect_local rl;
	double x0, y0, y1, z0, zz, l0, l2, l3s, s;

	sr->solid_angle = 0.0f;
	sr->ok = 0;
	sr->corner = corner;
	sr->ex = ex;
	sr->ey = ey;
	s = rect_local_solid_angle(&rl, o, corner, ex, ey);
	if (!(s > 0.0))
		return 0;
	x0 = rl.x0;
	y0 = rl.y0;
	y1 = rl.y1;
	z0 = rl.z0;
	zz = z0 * z0;

	/* The planes through o and the edges y = y0, y = y1 have the normals
	 * n0 = (0, z0, -y0) / l0 and n2 = (0, -z0, y1) / l2; the sampler
	 * needs their z and n0's y. */
	l0 = sqrt(y0 * y0 + zz);
	l2 = sqrt(y1 * y1 + zz);
	sr->b0 = -y0 / l0;
	sr->b1 = y1 / l2;
	sr->n0y = -z0 / l0; /* sqrt(1 - b0^2), without the cancellation */
	sr->e0 = zz / (l0 * (l0 + fabs(y0))); /* 1 - |b0|, likewise */
	sr->e1 = zz / (l2 * (l2 + fabs(y1)));

	/* The paper's k = 2 pi - g2 - g3 enters the sampler only through
	 * sin and cos of u S + k, so keep cos k and sin k. With the edge
	 * normal n3 = (z0, 0, -x0) / l3 the interior angles have cos g2 =
	 * -n2.n3 = x0 y1 / (l2 l3), sin g2 = |n2 x n3| = |z0| r01 / (l2 l3),
	 * cos g3 = -n3.n0 = -x0 y0 / (l3 l0), sin g3 = |z0| r00 / (l3 l0),
	 * and the angle sum gives these without trig. cos k cancels only
	 * when y0 < 0 < y1, and then by eps absolute, as k itself did. */
	l3s = x0 * x0 + zz;
	sr->ck = -(x0 * x0 * y0 * y1 + zz * rl.r00 * rl.r01) / (l0 * l2 * l3s);
	if (y0 * y1 > 0.0)
		/* y1 r00 - y0 r01 cancels here; times y1 r00 + y0 r01 it is
		 * (y1^2 - y0^2) l3^2 */
		sr->sk = z0 * x0 * (y1 - y0) * (y0 + y1) /
			 (l0 * l2 * (y1 * rl.r00 + y0 * rl.r01));
	else
		sr->sk = z0 * x0 * (y1 * rl.r00 - y0 * rl.r01) /
			 (l0 * l2 * l3s);

	sr->x0 = x0;
	sr->x1 = rl.x1;
	sr->y0 = y0;
	sr->y1 = y1;
	sr->z0 = z0;
	sr->exl = rl.exl;
	sr->eyl = rl.eyl;
	sr->s = s;
	sr->solid_angle = (float)s;
	sr->ok = 1;
	return 1;
}

/* (1 - h, 1 + h) for h = y / r, r = sqrt(dd + y^2): the one of the two that
 * nears 0 is written as dd / (r (r + |y|)), which does not cancel. */
static void one_pm_h(double y, double r, double dd, double *m, double *p)
{
	double small = dd / (r * (r + fabs(y)));

	if (y >= 0.0) {
		*m = small;
		*p = 1.0 + y / r;
	} else {
		*m = 1.0 - y / r;
		*p = small;
	}
}

rd_vec3 rd_sphrect_sample_st(const struct rd_sphrect *sr, float u, float v,
			     float *s_out, float *t_out)
{
	double su = u, tv = v;

	if (sr->ok) {
		double us, cs, sn, sa, ca, cb, fu, q, xu, dd, r0, r1, h0, h1,
		    hv, m0, p0, m1, p1, mv, pv, mp, yv;

		/* u: the plane through o and the line x = xu cuts off the
		 * fraction u of the solid angle. No step divides by zero or
		 * makes inf or NaN for an sr that init accepted. The paper's
		 * au = u S + k, by the angle sum: one sincos. */
		us = u * sr->s;
		sn = sin(us);
		cs = cos(us);
		sa = sn * sr->ck + cs * sr->sk;
		ca = cs * sr->ck - sn * sr->sk;
		if (sa == 0.0) {
			xu = 0.0; /* fu = +-inf, so cu = 0 */
		} else {
			/* xu = -cu z0 / sqrt(1 - cu^2) with cu = sign(fu) /
			 * sqrt(fu^2 + b0^2), rewritten on fu^2 - (1 - b0^2)
			 * to spare the cancellation in 1 - cu^2 */
			cb = ca * sr->b0;
			if (cb * sr->b1 > 0.0 && fabs(cb) > 0.5 &&
			    fabs(sr->b1) > 0.5) {
				/* ca b0 - b1 of like signs near +-1, each
				 * +-(1 - e): near the plane all three are
				 * within 1e-11 of +-1, and the difference of
				 * the e's (each < 0.5) keeps the digits that
				 * the direct one loses */
				double ec = sa * sa / (1.0 + fabs(ca));
				double d = sr->e1 - ec - sr->e0 + ec * sr->e0;

				fu = (sr->b1 > 0.0 ? d : -d) / sa;
			} else {
				fu = (cb - sr->b1) / sa;
			}
			q = (fabs(fu) - sr->n0y) * (fabs(fu) + sr->n0y);
			if (q > 0.0)
				xu = copysign(1.0, fu) * -sr->z0 / sqrt(q);
			else
				xu = fu > 0.0 ? sr->x1 : sr->x0; /* +-inf */
		}
		xu = clampd(xu, sr->x0, sr->x1);

		/* v: uniform in h = cos of the angle to the y axis */
		dd = xu * xu + sr->z0 * sr->z0;
		r0 = sqrt(dd + sr->y0 * sr->y0);
		r1 = sqrt(dd + sr->y1 * sr->y1);
		h0 = sr->y0 / r0;
		h1 = sr->y1 / r1;
		one_pm_h(sr->y0, r0, dd, &m0, &p0);
		one_pm_h(sr->y1, r1, dd, &m1, &p1);
		hv = h0 + v * (h1 - h0);
		mv = (1.0 - v) * m0 + v * m1; /* 1 - hv */
		pv = (1.0 - v) * p0 + v * p1; /* 1 + hv */
		mp = mv * pv;
		if (mp > 0.0)
			yv = hv * sqrt(dd) / sqrt(mp);
		else
			yv = hv > 0.0 ? sr->y1 : sr->y0; /* +-inf */
		yv = clampd(yv, sr->y0, sr->y1);

		su = clampd((xu - sr->x0) / sr->exl, 0.0, 1.0);
		tv = clampd((yv - sr->y0) / sr->eyl, 0.0, 1.0);
	}
	if (s_out)
		*s_out = (float)su;
	if (t_out)
		*t_out = (float)tv;
	return rd_v3_add(sr->corner, rd_v3_add(rd_v3_scale(sr->ex, (float)su),
					       rd_v3_scale(sr->ey, (float)tv)));
}

rd_vec3 rd_sphrect_sample(const struct rd_sphrect *sr, float u, float v)
{
	return rd_sphrect_sample_st(sr, u, v, NULL, NULL);
}

float rd_sphrect_solid_angle(rd_vec3 o, rd_vec3 corner, rd_vec3 ex, rd_vec3 ey)
{
	struct rect_local rl;

	/* init's own code for it, less init's setup of the sampler */
	return (float)rect_local_solid_angle(&rl, o, corner, ex, ey);
}

/* The fast path. The same sampler, minus what is per light (the frame,
 * made once by rd_scene_light_frame_init) and libm's trig; in double, so
 * no step loses more than the reference's. */

#define PIO2_D 1.57079632679489661923
#define PIO4_D 0.78539816339744830962
#define TAN_PI8_D 0.41421356237309504880

/* atan(t) for |t| <= tan(pi/8): t P(t^2), P the Chebyshev fit of degree 8
 * to atan(t) / t in t^2 on [0, tan^2(pi/8)] (mpmath's chebyfit; in exact
 * arithmetic these double coefficients are within 2.7e-14 of it, i.e. of
 * atan relative) */
static inline __attribute__((always_inline)) double atan_small(double t)
{
	double q = t * t, p = 0.030660553362531068;

	p = p * q - 0.058743839156979755;
	p = p * q + 0.07563671793605889;
	p = p * q - 0.09078387777920731;
	p = p * q + 0.11110384726094209;
	p = p * q - 0.14285690410969262;
	p = p * q + 0.19999999604639704;
	p = p * q - 0.3333333333080158;
	p = p * q + 0.9999999999999732;
	return t * p;
}

/* One division: the angle of (|x|, |y|) is atan(|y|/|x|) below pi/8,
 * pi/4 + atan((|y| - |x|) / (|y| + |x|)) from pi/8 to 3 pi/8 (the
 * difference is exact or nearly: the two are within a factor 2.5), and
 * pi/2 + atan(-|x|/|y|) above; then the quadrant. Inlined into the solid
 * angle (rd_sphrect__atan2 is the same for the tests). */
static inline __attribute__((always_inline)) double atan2_poly(double y,
								double x)
{
	double ax = fabs(x), ay = fabs(y), base, t, r;

	if (ay <= TAN_PI8_D * ax)
		base = 0.0, t = ay / ax;
	else if (ay * TAN_PI8_D < ax)
		base = PIO4_D, t = (ay - ax) / (ay + ax);
	else
		base = PIO2_D, t = -ax / ay;
	r = base + atan_small(t);
	if (x < 0.0)
		r = PI_D - r;
	return y < 0.0 ? -r : r;
}

double rd_sphrect__atan2(double y, double x) { return atan2_poly(y, x); }

/* sin and cos for |r| <= pi/4 (and a little beyond): r S(r^2) and C(r^2),
 * Chebyshev fits of degrees 5 and 6 in r^2 (within 4.3e-15 relative and
 * 1e-16 absolute with these double coefficients, in exact arithmetic) */
static inline __attribute__((always_inline)) void
sincos_small(double r, double *s, double *c)
{
	double q = r * r, ps = -2.475652937959251e-08;
	double pc = 2.063042988376311e-09;

	ps = ps * q + 2.7555271485395277e-06;
	ps = ps * q - 0.00019841263296432765;
	ps = ps * q + 0.008333333323874375;
	ps = ps * q - 0.1666666666661666;
	ps = ps * q + 0.9999999999999957;
	pc = pc * q - 2.7555233469269026e-07;
	pc = pc * q + 2.4801578535940913e-05;
	pc = pc * q - 0.001388888886997111;
	pc = pc * q + 0.04166666666647221;
	pc = pc * q - 0.4999999999999925;
	pc = pc * q + 1.0;
	*s = r * ps;
	*c = pc;
}

/* a = q pi/2 + r, q the nearest integer (a >= -pi/4, so truncating a 2/pi
 * + 1/2 rounds it), r within pi/4 but for rounding; q pi/2 costs about
 * 2e-16 of r for q <= 4 */
static inline __attribute__((always_inline)) void
sincos_poly(double a, double *s, double *c)
{
	int q = (int)(a * (2.0 / PI_D) + 0.5);
	double r = a - q * PIO2_D, sr, cr;

	sincos_small(r, &sr, &cr);
	switch (q & 3) {
	case 0:
		*s = sr, *c = cr;
		break;
	case 1:
		*s = cr, *c = -sr;
		break;
	case 2:
		*s = -sr, *c = -cr;
		break;
	default:
		*s = -cr, *c = sr;
		break;
	}
}

void rd_sphrect__sincos(double a, double *s, double *c)
{
	sincos_poly(a, s, c);
}

/* What the fast solid angle leaves for the sampler: the paper's frame at o
 * in the light's units (times 2^-k, as the frame), h = -z0 > 0 */
struct rect_fast {
	double x0, x1, y0, y1, h;
	double r00, r01;
	double bdr, bdi; /* the corners (x0, y0) and (x0, y1)'s product */
};

/* Beyond this many of the light's (scaled) sides from o in x, y or z the
 * solid angle is below 1 / (2^20 - 1)^2 < 1e-12, under the threshold
 * anyway; the cap keeps the products finite. */
#define FAST_FAR 1048576.0
/* Where atan2 puts the loop's turn below -WRAP, it is the solid angle less
 * 2 pi. A point above the rectangle at height h sees less than the disc of
 * radius its diagonal d <= sqrt(2) side around it, 2 pi (1 - h / sqrt(h^2 +
 * d^2)): so with h > RD_SPHRECT_MIN_HEIGHT side, 2 pi - S > 4.4e-6, while
 * a solid angle that rounds below 0 is within 1e-13 of it. */
#define FAST_WRAP 2e-6

/* The solid angle of [x0, x1] x [y0, y1] at height h above o: the integral
 * of h / r^3 dA is F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0) with F(x,
 * y) = atan(x y / (h r)) = arg(h r + i x y), so it is the argument of the
 * product of the four corners' h r_ij +- i x_i y_j, conjugated where F is
 * subtracted: one atan2. Each factor and product keeps its components to
 * a few eps of its modulus, so the argument comes out within ~1e-14 rad,
 * never cancelling to worse (but relative to a tiny angle that is 1e-8 at
 * 1e-6 sr). The same angles, as arg(i factor), are the paper's interior
 * angles g_j of the edge planes; the sampler's e^{ik} = e^{-i(g2 + g3)}
 * is the conjugate of -(the (x0, y1) and (x0, y0) corners' product). As
 * rect_local_solid_angle, noinline so the sampler's and the pdf's copies
 * run the same instructions. */
static __attribute__((noinline)) double
rect_fast_solid_angle(struct rect_fast *rf, const struct rd_light_frame *f,
		      rd_vec3 o, rd_vec3 corner)
{
	double dx, dy, dz, x0, y0, x1, y1, h, hh, xx0, xx1, yy0, yy1, r00, r10,
	    r11, r01, ar, ai, br, bi, cr, ci, dr, di, acr, aci, bdr, bdi, pr,
	    pi, s;

	if (!f->ok)
		return 0.0;
	/* Local frame: x along ex, y along ey, z the normal, from either
	 * side (h = |z0|: the mirror image has the same solid angle) */
	dx = (double)corner.x - o.x;
	dy = (double)corner.y - o.y;
	dz = (double)corner.z - o.z;
	x0 = dx * f->x[0] + dy * f->x[1] + dz * f->x[2];
	y0 = dx * f->y[0] + dy * f->y[1] + dz * f->y[2];
	h = fabs(dx * f->z[0] + dy * f->z[1] + dz * f->z[2]);
	/* init's guards (NaN fails them too) and the distance cap */
	if (!(h > RD_SPHRECT_MIN_HEIGHT * f->side) || !(h <= FAST_FAR) ||
	    !(fabs(x0) <= FAST_FAR) || !(fabs(y0) <= FAST_FAR))
		return 0.0;
	x1 = x0 + f->ax;
	y1 = y0 + f->ay;

	hh = h * h;
	xx0 = x0 * x0;
	xx1 = x1 * x1;
	yy0 = y0 * y0;
	yy1 = y1 * y1;
	r00 = sqrt(xx0 + yy0 + hh);
	r10 = sqrt(xx1 + yy0 + hh);
	r11 = sqrt(xx1 + yy1 + hh);
	r01 = sqrt(xx0 + yy1 + hh);
	/* the corners: a (x1, y1) and b (x0, y0) added, c (x1, y0) and
	 * d (x0, y1) subtracted */
	ar = h * r11, ai = x1 * y1;
	br = h * r00, bi = x0 * y0;
	cr = h * r10, ci = -(x1 * y0);
	dr = h * r01, di = -(x0 * y1);
	acr = ar * cr - ai * ci;
	aci = ar * ci + ai * cr;
	bdr = br * dr - bi * di;
	bdi = br * di + bi * dr;
	pr = acr * bdr - aci * bdi;
	pi = acr * bdi + aci * bdr;
	s = atan2_poly(pi, pr);
	if (s < -FAST_WRAP)
		s += 2.0 * PI_D;
	if (!(s >= RD_SPHRECT_MIN_SOLID_ANGLE))
		return 0.0;
	s = mind(s, 2.0 * PI_D);

	rf->x0 = x0;
	rf->x1 = x1;
	rf->y0 = y0;
	rf->y1 = y1;
	rf->h = h;
	rf->r00 = r00;
	rf->r01 = r01;
	rf->bdr = bdr;
	rf->bdi = bdi;
	return s;
}

float rd_sphrect_fast_solid_angle(const struct rd_light_frame *f, rd_vec3 o,
				  rd_vec3 corner)
{
	struct rect_fast rf;

	return (float)rect_fast_solid_angle(&rf, f, o, corner);
}

double rd_sphrect__fast_solid_angle(const struct rd_light_frame *f, rd_vec3 o,
				    rd_vec3 corner)
{
	struct rect_fast rf;

	return rect_fast_solid_angle(&rf, f, o, corner);
}

int rd_sphrect_fast_sample(const struct rd_light_frame *f, rd_vec3 o,
			   rd_vec3 corner, float u, float v, float *s_out,
			   float *t_out, float *solid_angle)
{
	struct rect_fast rf;
	double s, x0, x1, y0, y1, z0, zz, l0, l2, l3s, b0, b1, n0y, ck, sk, sn,
	    cs, sa, ca, cb, fu, q, xu, dd, r0, r1, h0, h1, m0, p0, m1, p1, hv,
	    mp, yv;

	s = rect_fast_solid_angle(&rf, f, o, corner);
	*solid_angle = (float)s;
	if (!(s > 0.0)) {
		*s_out = u, *t_out = v; /* by area, if the caller wants it */
		return 0;
	}
	x0 = rf.x0, x1 = rf.x1, y0 = rf.y0, y1 = rf.y1, z0 = -rf.h;
	zz = z0 * z0;

	/* init's setup: b0, b1 and n0y from the edge planes y = y0, y1;
	 * cos k and sin k from the corners' product (the conjugate of minus
	 * it, over its modulus l0 l2 l3^2), sin k rewritten as init does
	 * where y1 r00 - y0 r01 cancels */
	l0 = sqrt(y0 * y0 + zz);
	l2 = sqrt(y1 * y1 + zz);
	b0 = -y0 / l0;
	b1 = y1 / l2;
	n0y = -z0 / l0;
	l3s = x0 * x0 + zz;
	q = 1.0 / (l0 * l2 * l3s);
	ck = -rf.bdr * q;
	if (y0 * y1 > 0.0)
		sk = z0 * x0 * (y1 - y0) * (y0 + y1) /
		     (l0 * l2 * (y1 * rf.r00 + y0 * rf.r01));
	else
		sk = rf.bdi * q;

	/* u: as rd_sphrect_sample_st, au = u S + k by the angle sum (u
	 * clamped, NaN to 0: sincos_poly's domain and its int conversion) */
	sincos_poly(clampd(u, 0.0, 1.0) * s, &sn, &cs);
	sa = sn * ck + cs * sk;
	ca = cs * ck - sn * sk;
	if (sa == 0.0) {
		xu = 0.0;
	} else {
		cb = ca * b0;
		if (cb * b1 > 0.0 && fabs(cb) > 0.5 && fabs(b1) > 0.5) {
			/* ca b0 - b1 from the e's, as the reference: here
			 * 1 - |b0| and 1 - |b1| */
			double e0 = zz / (l0 * (l0 + fabs(y0)));
			double e1 = zz / (l2 * (l2 + fabs(y1)));
			double ec = sa * sa / (1.0 + fabs(ca));
			double d = e1 - ec - e0 + ec * e0;

			fu = (b1 > 0.0 ? d : -d) / sa;
		} else {
			fu = (cb - b1) / sa;
		}
		q = (fabs(fu) - n0y) * (fabs(fu) + n0y);
		if (q > 0.0)
			xu = copysign(1.0, fu) * -z0 / sqrt(q);
		else
			xu = fu > 0.0 ? x1 : x0;
	}
	xu = clampd(xu, x0, x1);

	/* v: uniform in h = cos of the angle to the y axis */
	dd = xu * xu + zz;
	r0 = sqrt(dd + y0 * y0);
	r1 = sqrt(dd + y1 * y1);
	h0 = y0 / r0;
	h1 = y1 / r1;
	one_pm_h(y0, r0, dd, &m0, &p0);
	one_pm_h(y1, r1, dd, &m1, &p1);
	hv = h0 + v * (h1 - h0);
	mp = ((1.0 - v) * m0 + v * m1) * ((1.0 - v) * p0 + v * p1);
	/* mp = (1 - hv)(1 + hv) >= min(m0, m1) min(p0, p1) > 0, so for an o
	 * that the solid angle accepted (h and r bounded) dd / mp is finite;
	 * the branch only keeps the reference's guard */
	yv = mp > 0.0 ? hv * sqrt(dd / mp) : hv > 0.0 ? y1 : y0;
	yv = clampd(yv, y0, y1);

	*s_out = (float)clampd((xu - x0) / f->ax, 0.0, 1.0);
	*t_out = (float)clampd((yv - y0) / f->ay, 0.0, 1.0);
	return 1;
}

/* --- The fast path four lanes at a time (AVX2) ---
 *
 * rect_fast_solid_angle and rd_sphrect_fast_sample for four lanes, written
 * as their scalar expressions in AVX doubles (GCC vector extensions and
 * intrinsics): each lane performs the scalar code's double operations, in
 * its order, on the same operands, and add, mul, div and sqrt round
 * correctly in both, so each lane gets the scalar bits. No FMA:
 * target("avx2") does not enable it, so nothing contracts (the default
 * build has none either). Each branch computes both sides and selects
 * lane by lane with the scalar comparison: vcmppd's ordered predicates
 * are C's <, <=, ==, > for NaN as well; maxpd and minpd return the second
 * operand for NaN and equal values, as maxd and mind do; negation, fabs
 * and copysign are bit operations in both; vcvttpd2dq gives INT_MIN where
 * cvttsd2si does (NaN, out of range), and the quadrant is its low bits. */

#define S4_TGT __attribute__((target("avx2")))
#define S4_INL S4_TGT static inline __attribute__((always_inline))

typedef double s4d __attribute__((vector_size(32)));
typedef int64_t s4l __attribute__((vector_size(32)));

S4_INL s4d s4_splat(double x) { return _mm256_set1_pd(x); }
S4_INL s4d s4_max(s4d a, s4d b) { return _mm256_max_pd(a, b); } /* maxd */
S4_INL s4d s4_min(s4d a, s4d b) { return _mm256_min_pd(a, b); } /* mind */
S4_INL s4d s4_clamp(s4d x, s4d lo, s4d hi)
{
	return s4_min(s4_max(x, lo), hi); /* clampd */
}
S4_INL s4d s4_sqrt(s4d a) { return _mm256_sqrt_pd(a); }
S4_INL s4d s4_abs(s4d a) { return (s4d)((s4l)a & INT64_MAX); }
/* m ? a : b, lane by lane (m all ones or zero in each lane) */
S4_INL s4d s4_sel(s4l m, s4d a, s4d b)
{
	return _mm256_blendv_pd(b, a, (__m256d)m);
}
/* four floats, exactly, as doubles */
S4_INL s4d s4_of(const float *a) { return _mm256_cvtps_pd(_mm_loadu_ps(a)); }

/* atan2_poly */
S4_INL s4d atan2_poly4(s4d y, s4d x)
{
	s4d ax = s4_abs(x), ay = s4_abs(y), q, p, t, base, r;
	s4l lo = ay <= TAN_PI8_D * ax, mid = ay * TAN_PI8_D < ax;

	base = s4_sel(lo, s4_splat(0.0),
		      s4_sel(mid, s4_splat(PIO4_D), s4_splat(PIO2_D)));
	t = s4_sel(lo, ay / ax, s4_sel(mid, (ay - ax) / (ay + ax), -ax / ay));
	/* atan_small */
	q = t * t;
	p = s4_splat(0.030660553362531068);
	p = p * q - 0.058743839156979755;
	p = p * q + 0.07563671793605889;
	p = p * q - 0.09078387777920731;
	p = p * q + 0.11110384726094209;
	p = p * q - 0.14285690410969262;
	p = p * q + 0.19999999604639704;
	p = p * q - 0.3333333333080158;
	p = p * q + 0.9999999999999732;
	r = base + t * p;
	r = s4_sel(x < 0.0, PI_D - r, r);
	return s4_sel(y < 0.0, -r, r);
}

/* sincos_poly: both quadrant bits select, as the switch does */
S4_INL void sincos_poly4(s4d a, s4d *s, s4d *c)
{
	__m128i qi = _mm256_cvttpd_epi32(a * (2.0 / PI_D) + 0.5);
	s4l q = (s4l)_mm256_cvtepi32_epi64(qi);
	s4d r = a - _mm256_cvtepi32_pd(qi) * PIO2_D, rr = r * r, ps, pc, sr, s1,
	    c1;
	s4l odd = (q & 1) != 0, neg = (q & 2) != 0;

	ps = s4_splat(-2.475652937959251e-08);
	pc = s4_splat(2.063042988376311e-09);
	ps = ps * rr + 2.7555271485395277e-06;
	ps = ps * rr - 0.00019841263296432765;
	ps = ps * rr + 0.008333333323874375;
	ps = ps * rr - 0.1666666666661666;
	ps = ps * rr + 0.9999999999999957;
	pc = pc * rr - 2.7555233469269026e-07;
	pc = pc * rr + 2.4801578535940913e-05;
	pc = pc * rr - 0.001388888886997111;
	pc = pc * rr + 0.04166666666647221;
	pc = pc * rr - 0.4999999999999925;
	pc = pc * rr + 1.0;
	sr = r * ps;
	/* q & 3: 0 (s, c), 1 (c, -s), 2 (-s, -c), 3 (-c, s) */
	s1 = s4_sel(odd, pc, sr);
	c1 = s4_sel(odd, -sr, pc);
	*s = s4_sel(neg, -s1, s1);
	*c = s4_sel(neg, -c1, c1);
}

/* The frames' rows that the fast path reads, 12 doubles from x[0] on */
_Static_assert(offsetof(struct rd_light_frame, y) == 3 * sizeof(double) &&
		   offsetof(struct rd_light_frame, z) ==
		       6 * sizeof(double) &&
		   offsetof(struct rd_light_frame, ax) ==
		       9 * sizeof(double) &&
		   offsetof(struct rd_light_frame, ay) ==
		       10 * sizeof(double) &&
		   offsetof(struct rd_light_frame, side) ==
		       11 * sizeof(double),
	       "rd_light_frame's doubles are 12 in a row");

/* The k-th four of those doubles */
S4_INL const double *frame_row(const struct rd_light_frame *f, int k)
{
	return (const double *)(const void *)((const char *)f +
					      4 * k * sizeof(double));
}

/* rect_fast's fields, four lanes, and the frames' sides */
struct rect_fast4 {
	s4d x0, x1, y0, y1, h, r00, r01, bdr, bdi, ax, ay;
};

/* rect_fast_solid_angle for the lanes in `lanes` (not 0): the solid
 * angle, 0 where the scalar code returns 0 (and in lanes not asked), and
 * in *okm the lanes where it is not. */
S4_INL s4d rect_fast_solid_angle4(struct rect_fast4 *rf,
				  const struct rd_sphrect_lanes *in,
				  unsigned lanes, s4l *okm)
{
	const struct rd_light_frame *f[4];
	s4d row[12], dx, dy, dz, x0, y0, x1, y1, h, hh, xx0, xx1, yy0, yy1,
	    r00, r10, r11, r01, ar, ai, br, bi, cr, ci, dr, di, acr, aci, bdr,
	    bdi, pr, pi, s;
	s4l ok;
	int l, first = __builtin_ctz(lanes);

	/* The frames: a lane not asked takes the first asked lane's (its
	 * own pointer may be anything); each lane's 12 doubles transposed
	 * into 12 rows of four */
	for (l = 0; l < 4; l++)
		f[l] = in->f[(lanes >> l) & 1u ? l : first];
	for (l = 0; l < 3; l++) {
		s4d a = _mm256_loadu_pd(frame_row(f[0], l));
		s4d b = _mm256_loadu_pd(frame_row(f[1], l));
		s4d c = _mm256_loadu_pd(frame_row(f[2], l));
		s4d d = _mm256_loadu_pd(frame_row(f[3], l));
		s4d ab0 = _mm256_unpacklo_pd(a, b);
		s4d ab1 = _mm256_unpackhi_pd(a, b);
		s4d cd0 = _mm256_unpacklo_pd(c, d);
		s4d cd1 = _mm256_unpackhi_pd(c, d);

		row[4 * l + 0] = _mm256_permute2f128_pd(ab0, cd0, 0x20);
		row[4 * l + 1] = _mm256_permute2f128_pd(ab1, cd1, 0x20);
		row[4 * l + 2] = _mm256_permute2f128_pd(ab0, cd0, 0x31);
		row[4 * l + 3] = _mm256_permute2f128_pd(ab1, cd1, 0x31);
	}
	ok = (s4l){f[0]->ok ? -1 : 0, f[1]->ok ? -1 : 0, f[2]->ok ? -1 : 0,
		   f[3]->ok ? -1 : 0};
	ok &= (s4l){lanes & 1u ? -1 : 0, lanes & 2u ? -1 : 0,
		    lanes & 4u ? -1 : 0, lanes & 8u ? -1 : 0};

	/* Local frame (row: x 0-2, y 3-5, z 6-8, ax 9, ay 10, side 11) */
	dx = s4_of(in->cx) - s4_of(in->ox);
	dy = s4_of(in->cy) - s4_of(in->oy);
	dz = s4_of(in->cz) - s4_of(in->oz);
	x0 = dx * row[0] + dy * row[1] + dz * row[2];
	y0 = dx * row[3] + dy * row[4] + dz * row[5];
	h = s4_abs(dx * row[6] + dy * row[7] + dz * row[8]);
	ok &= (h > RD_SPHRECT_MIN_HEIGHT * row[11]) & (h <= FAST_FAR) &
	      (s4_abs(x0) <= FAST_FAR) & (s4_abs(y0) <= FAST_FAR);
	x1 = x0 + row[9];
	y1 = y0 + row[10];

	hh = h * h;
	xx0 = x0 * x0;
	xx1 = x1 * x1;
	yy0 = y0 * y0;
	yy1 = y1 * y1;
	r00 = s4_sqrt(xx0 + yy0 + hh);
	r10 = s4_sqrt(xx1 + yy0 + hh);
	r11 = s4_sqrt(xx1 + yy1 + hh);
	r01 = s4_sqrt(xx0 + yy1 + hh);
	ar = h * r11, ai = x1 * y1;
	br = h * r00, bi = x0 * y0;
	cr = h * r10, ci = -(x1 * y0);
	dr = h * r01, di = -(x0 * y1);
	acr = ar * cr - ai * ci;
	aci = ar * ci + ai * cr;
	bdr = br * dr - bi * di;
	bdi = br * di + bi * dr;
	pr = acr * bdr - aci * bdi;
	pi = acr * bdi + aci * bdr;
	s = atan2_poly4(pi, pr);
	s = s4_sel(s < -FAST_WRAP, s + 2.0 * PI_D, s);
	ok &= s >= RD_SPHRECT_MIN_SOLID_ANGLE;
	s = s4_min(s, s4_splat(2.0 * PI_D));

	rf->x0 = x0;
	rf->x1 = x1;
	rf->y0 = y0;
	rf->y1 = y1;
	rf->h = h;
	rf->r00 = r00;
	rf->r01 = r01;
	rf->bdr = bdr;
	rf->bdi = bdi;
	rf->ax = row[9];
	rf->ay = row[10];
	*okm = ok;
	return s4_sel(ok, s, s4_splat(0.0));
}

/* one_pm_h */
S4_INL void one_pm_h4(s4d y, s4d r, s4d dd, s4d *m, s4d *p)
{
	s4d small = dd / (r * (r + s4_abs(y))), h = y / r;
	s4l ge = y >= 0.0;

	*m = s4_sel(ge, small, 1.0 - h);
	*p = s4_sel(ge, 1.0 + h, small);
}

/* The lanes of m (all ones or zero in each double) as bits */
S4_INL unsigned s4_bits(s4l m)
{
	return (unsigned)_mm256_movemask_pd((__m256d)m);
}

/* Stores the lanes of the doubles a, rounded to float, in `lanes` to
 * out[0..3]; where not m, the float bits alt[l] instead */
S4_INL void s4_put(float *out, unsigned lanes, s4l m, s4d a,
		   const float *alt)
{
	const __m128i bit = _mm_setr_epi32(1, 2, 4, 8);
	__m128i want = _mm_set1_epi32((int)lanes), sel;
	__m128 v = _mm256_cvtpd_ps(a);

	/* the 64-bit lanes of m as 32-bit ones */
	sel = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
	    (__m256i)m, _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6)));
	if (alt)
		v = _mm_blendv_ps(_mm_loadu_ps(alt), v, _mm_castsi128_ps(sel));
	_mm_maskstore_ps(out, _mm_cmpeq_epi32(_mm_and_si128(want, bit), bit),
			 v);
}

S4_TGT static unsigned fast_solid_angle4_avx2(const struct rd_sphrect_lanes *in,
					     unsigned lanes,
					     float solid_angle[4])
{
	struct rect_fast4 rf;
	s4l ok;
	s4d s = rect_fast_solid_angle4(&rf, in, lanes, &ok);

	s4_put(solid_angle, lanes, ok, s, NULL);
	return s4_bits(ok);
}

S4_TGT static unsigned fast_sample4_avx2(const struct rd_sphrect_lanes *in,
					unsigned lanes, float s_out[4],
					float t_out[4], float solid_angle[4])
{
	struct rect_fast4 rf;
	s4l ok, cond;
	s4d s = rect_fast_solid_angle4(&rf, in, lanes, &ok);
	s4d x0 = rf.x0, x1 = rf.x1, y0 = rf.y0, y1 = rf.y1, z0 = -rf.h, zz,
	    l0, l2, l3s, b0, b1, n0y, q, ck, sk, sn, cs, sa, ca, cb, e0, e1, ec,
	    d, fu, xu, dd, r0, r1, h0, h1, m0, p0, m1, p1, hv, u, v, w, mp, yv;

	s4_put(solid_angle, lanes, ok, s, NULL);
	zz = z0 * z0;

	/* init's setup (rd_sphrect_fast_sample's words) */
	l0 = s4_sqrt(y0 * y0 + zz);
	l2 = s4_sqrt(y1 * y1 + zz);
	b0 = -y0 / l0;
	b1 = y1 / l2;
	n0y = -z0 / l0;
	l3s = x0 * x0 + zz;
	q = 1.0 / (l0 * l2 * l3s);
	ck = -rf.bdr * q;
	sk = s4_sel(y0 * y1 > 0.0,
		    z0 * x0 * (y1 - y0) * (y0 + y1) /
			(l0 * l2 * (y1 * rf.r00 + y0 * rf.r01)),
		    rf.bdi * q);

	/* u */
	u = s4_clamp(s4_of(in->u), s4_splat(0.0), s4_splat(1.0));
	sincos_poly4(u * s, &sn, &cs);
	sa = sn * ck + cs * sk;
	ca = cs * ck - sn * sk;
	cb = ca * b0;
	cond = (cb * b1 > 0.0) & (s4_abs(cb) > 0.5) & (s4_abs(b1) > 0.5);
	e0 = zz / (l0 * (l0 + s4_abs(y0)));
	e1 = zz / (l2 * (l2 + s4_abs(y1)));
	ec = sa * sa / (1.0 + s4_abs(ca));
	d = e1 - ec - e0 + ec * e0;
	fu = s4_sel(cond, s4_sel(b1 > 0.0, d, -d) / sa, (cb - b1) / sa);
	q = (s4_abs(fu) - n0y) * (s4_abs(fu) + n0y);
	/* copysign(1.0, fu) * -z0 */
	w = (s4d)(((s4l)fu & INT64_MIN) | (s4l)s4_splat(1.0)) * -z0;
	xu = s4_sel(q > 0.0, w / s4_sqrt(q), s4_sel(fu > 0.0, x1, x0));
	xu = s4_sel(sa == 0.0, s4_splat(0.0), xu);
	xu = s4_clamp(xu, x0, x1);

	/* v */
	v = s4_of(in->v);
	dd = xu * xu + zz;
	r0 = s4_sqrt(dd + y0 * y0);
	r1 = s4_sqrt(dd + y1 * y1);
	h0 = y0 / r0;
	h1 = y1 / r1;
	one_pm_h4(y0, r0, dd, &m0, &p0);
	one_pm_h4(y1, r1, dd, &m1, &p1);
	hv = h0 + v * (h1 - h0);
	mp = ((1.0 - v) * m0 + v * m1) * ((1.0 - v) * p0 + v * p1);
	yv = s4_sel(mp > 0.0, hv * s4_sqrt(dd / mp), s4_sel(hv > 0.0, y1, y0));
	yv = s4_clamp(yv, y0, y1);

	s4_put(s_out, lanes, ok,
	       s4_clamp((xu - x0) / rf.ax, s4_splat(0.0), s4_splat(1.0)),
	       in->u);
	s4_put(t_out, lanes, ok,
	       s4_clamp((yv - y0) / rf.ay, s4_splat(0.0), s4_splat(1.0)),
	       in->v);
	return s4_bits(ok);
}

/* Without AVX2: the scalar code, lane by lane */
static unsigned fast4_scalar(const struct rd_sphrect_lanes *in,
			     unsigned lanes, float *s, float *t,
			     float *solid_angle)
{
	unsigned got = 0;
	int l;

	for (l = 0; l < 4; l++) {
		rd_vec3 o = rd_v3(in->ox[l], in->oy[l], in->oz[l]);
		rd_vec3 c = rd_v3(in->cx[l], in->cy[l], in->cz[l]);

		if (!((lanes >> l) & 1u))
			continue;
		if (s) {
			if (rd_sphrect_fast_sample(in->f[l], o, c, in->u[l],
						   in->v[l], &s[l], &t[l],
						   &solid_angle[l]))
				got |= 1u << l;
		} else {
			solid_angle[l] =
			    rd_sphrect_fast_solid_angle(in->f[l], o, c);
			if (solid_angle[l] > 0.0f)
				got |= 1u << l;
		}
	}
	return got;
}

unsigned rd_sphrect_fast_sample4(const struct rd_sphrect_lanes *in,
				 unsigned lanes, float s[4], float t[4],
				 float solid_angle[4])
{
	lanes &= 15u;
	if (!lanes)
		return 0;
	if (!rd_cpu_has_avx2())
		return fast4_scalar(in, lanes, s, t, solid_angle);
	return fast_sample4_avx2(in, lanes, s, t, solid_angle);
}

unsigned rd_sphrect_fast_solid_angle4(const struct rd_sphrect_lanes *in,
				      unsigned lanes, float solid_angle[4])
{
	lanes &= 15u;
	if (!lanes)
		return 0;
	if (!rd_cpu_has_avx2())
		return fast4_scalar(in, lanes, NULL, NULL, solid_angle);
	return fast_solid_angle4_avx2(in, lanes, solid_angle);
}
