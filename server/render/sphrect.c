/* Solid-angle sampling of rectangular lights (Urena et al. 2013), worked in
 * double so the angle sum keeps its digits down to 1e-6 sr. render/ */
#include "sphrect.h"

#include <math.h>
#include <stddef.h>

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

static struct dv dv_nrm(double x, double y, double z)
{
	struct dv a = {x, y, z};
	return dv_scale(a, 1.0 / dv_len(a));
}

/* The angle between two unit vectors; atan2 stays accurate near 0 and pi,
 * where acos of the dot product would lose half the digits. */
static double dv_angle(struct dv a, struct dv b)
{
	return atan2(dv_len(dv_cross(a, b)), dv_dot(a, b));
}

static double clampd(double x, double lo, double hi)
{
	return fmin(fmax(x, lo), hi); /* NaN goes to lo */
}

static int finite3(rd_vec3 a)
{
	return isfinite(a.x) && isfinite(a.y) && isfinite(a.z);
}

int rd_sphrect_init(struct rd_sphrect *sr, rd_vec3 o, rd_vec3 corner,
		    rd_vec3 ex, rd_vec3 ey)
{
	struct dv dex, dey, x, y, z, d, n0, n1, n2, n3;
	double exl, eyl, zl, x0, y0, z0, x1, y1, g0, g1, g2, g3, s;

	sr->solid_angle = 0.0f;
	sr->ok = 0;
	sr->corner = corner;
	sr->ex = ex;
	sr->ey = ey;

	/* Local frame: x along ex, y along ey, z the normal */
	if (!finite3(o) || !finite3(corner) || !finite3(ex) || !finite3(ey))
		return 0;
	dex = dv_of(ex);
	dey = dv_of(ey);
	exl = dv_len(dex);
	eyl = dv_len(dey);
	if (!(exl > 0.0) || !(eyl > 0.0) || !isfinite(exl * eyl))
		return 0;
	x = dv_scale(dex, 1.0 / exl);
	if (fabs(dv_dot(x, dey)) > 1e-3 * eyl)
		return 0; /* a parallelogram: area sampling handles it */
	z = dv_cross(dex, dey);
	zl = dv_len(z);
	if (!(zl > 0.0))
		return 0;
	z = dv_scale(z, 1.0 / zl);
	y = dv_cross(z, x);

	d = dv_sub(dv_of(corner), dv_of(o));
	x0 = dv_dot(d, x);
	y0 = dv_dot(d, y);
	z0 = dv_dot(d, z);
	if (!(fabs(z0) > RD_SPHRECT_MIN_HEIGHT * fmax(exl, eyl)))
		return 0;
	/* Seen from behind: mirror z (an isometry, so the solid angle and the
	 * uniformity of the map are unchanged); the paper wants z0 < 0. */
	if (z0 > 0.0)
		z0 = -z0;
	x1 = x0 + exl;
	y1 = y0 + eyl;

	/* Normals of the planes through o and each edge, interior angles */
	n0 = dv_nrm(0.0, z0, -y0);
	n1 = dv_nrm(-z0, 0.0, x1);
	n2 = dv_nrm(0.0, -z0, y1);
	n3 = dv_nrm(z0, 0.0, -x0);
	g0 = dv_angle(dv_scale(n0, -1.0), n1);
	g1 = dv_angle(dv_scale(n1, -1.0), n2);
	g2 = dv_angle(dv_scale(n2, -1.0), n3);
	g3 = dv_angle(dv_scale(n3, -1.0), n0);
	s = g0 + g1 + g2 + g3 - 2.0 * PI_D;
	if (!(s >= RD_SPHRECT_MIN_SOLID_ANGLE))
		return 0;
	s = fmin(s, 2.0 * PI_D);

	sr->x0 = x0;
	sr->x1 = x1;
	sr->y0 = y0;
	sr->y1 = y1;
	sr->z0 = z0;
	sr->exl = exl;
	sr->eyl = eyl;
	sr->b0 = n0.z;
	sr->b1 = n2.z;
	sr->n0y = fabs(n0.y); /* sqrt(1 - b0^2), without the cancellation */
	sr->k = 2.0 * PI_D - g2 - g3;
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
		double au, sa, fu, q, xu, dd, r0, r1, h0, h1, hv, m0, p0, m1,
		    p1, mv, pv, mp, yv;

		/* u: the plane through o and the line x = xu cuts off the
		 * fraction u of the solid angle. No step divides by zero or
		 * makes inf or NaN for an sr that init accepted. */
		au = u * sr->s + sr->k;
		sa = sin(au);
		if (sa == 0.0) {
			xu = 0.0; /* fu = +-inf, so cu = 0 */
		} else {
			/* xu = -cu z0 / sqrt(1 - cu^2) with cu = sign(fu) /
			 * sqrt(fu^2 + b0^2), rewritten on fu^2 - (1 - b0^2)
			 * to spare the cancellation in 1 - cu^2 */
			fu = (cos(au) * sr->b0 - sr->b1) / sa;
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
	struct rd_sphrect sr;

	rd_sphrect_init(&sr, o, corner, ex, ey);
	return sr.solid_angle;
}
