/* The spectral reference path tracer (spectral.h): colorimetry tables, the
 * sigmoid-polynomial uplift, and a small wavefront per 16 x 16 tile that
 * reuses trace, surface, light and BSDF code with per-wavelength colours.
 * render/ */
#include "render/spectral.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <string.h>

#include "core/colorspace.h"
#include "core/mem.h"
#include "core/rng.h"
#include "render/bsdf.h"
#include "render/light.h"
#include "render/raybuf.h"
#include "render/render.h"
#include "render/camera.h"
#include "render/sample.h"
#include "render/surface.h"
#include "render/trace.h"
#include "scene/envmap.h"

#define NL RD_SPECTRAL_NLAMBDA
#define LMIN RD_SPECTRAL_LAMBDA_MIN
#define LRANGE (RD_SPECTRAL_LAMBDA_MAX - RD_SPECTRAL_LAMBDA_MIN)
#define N1NM 471 /* 360..830 nm at 1 nm */
#define TILE 16
#define PI_F 3.14159265358979f

/* --- colorimetry --- */

/* CIE standard illuminant D65, relative spectral power at 5 nm from 360 to
 * 830 nm (CIE 15.2-1986 Table 1.1; the same values are ISO 11664-2 /
 * CIE S 014-2, "CIE standard illuminants for colorimetry"). */
static const double d65_5nm[95] = {
	46.6383, 49.3637, 52.0891, 51.0323, 49.9755, 52.3118, 54.6482, 68.7015, 82.7549, 87.1204,
	91.4860, 92.4589, 93.4318, 90.0570, 86.6823, 95.7736, 104.865, 110.936, 117.008,
	117.410, 117.812, 116.336, 114.861, 115.392, 115.923, 112.367, 108.811, 109.082,
	109.354, 108.578, 107.802, 106.296, 104.790, 106.239, 107.689, 106.047, 104.405,
	104.225, 104.046, 102.023, 100.000, 98.1671, 96.3342, 96.0611, 95.7880, 92.2368,
	88.6856, 89.3459, 90.0062, 89.8026, 89.5991, 88.6489, 87.6987, 85.4936, 83.2886,
	83.4939, 83.6992, 81.8630, 80.0268, 80.1207, 80.2146, 81.2462, 82.2778, 80.2810,
	78.2842, 74.0027, 69.7213, 70.6652, 71.6091, 72.9790, 74.3490, 67.9765, 61.6040,
	65.7448, 69.8856, 72.4863, 75.0870, 69.3398, 63.5927, 55.0054, 46.4182, 56.6118,
	66.8054, 65.0941, 63.3828, 63.8434, 64.3040, 61.8779, 59.4519, 55.7054, 51.9590,
	54.6998, 57.4406, 58.8765, 60.3125};

double rd_spectral_d65(double lambda)
{
	if (!(lambda >= LMIN && lambda <= RD_SPECTRAL_LAMBDA_MAX))
		return 0;
	double x = (lambda - LMIN) / 5.0;
	int i = (int)x;
	if (i >= 94)
		return d65_5nm[94];
	double f = x - i;
	return d65_5nm[i] * (1 - f) + d65_5nm[i + 1] * f;
}

/* One lobe of the Wyman-Sloan-Shirley fit: a Gaussian with a different
 * inverse width below and above its centre. */
static inline double wss_lobe(double l, double mu, double inv_lo, double inv_hi)
{
	double t = (l - mu) * (l < mu ? inv_lo : inv_hi);
	return exp(-0.5 * t * t);
}

/* C. Wyman, P.-P. Sloan, P. Shirley, "Simple Analytic Approximations to the
 * CIE XYZ Color Matching Functions", JCGT 2(2), 2013, eq. 2 (the multi-lobe
 * piecewise-Gaussian fit of the CIE 1931 2-degree observer; its constants). */
void rd_spectral_cmf(double l, double xyz[3])
{
	xyz[0] = 0.362 * wss_lobe(l, 442.0, 0.0624, 0.0374) +
		 1.056 * wss_lobe(l, 599.8, 0.0264, 0.0323) -
		 0.065 * wss_lobe(l, 501.1, 0.0490, 0.0382);
	xyz[1] = 0.821 * wss_lobe(l, 568.8, 0.0213, 0.0247) +
		 0.286 * wss_lobe(l, 530.9, 0.0613, 0.0322);
	xyz[2] = 1.217 * wss_lobe(l, 437.0, 0.0845, 0.0278) +
		 0.681 * wss_lobe(l, 459.0, 0.0385, 0.0725);
}

/* Tables built once: the 1 nm samples of D65 times the CMFs with
 * trapezoid weights, normalised by the integral of D65 times y-bar, and
 * the Bradford step that takes the fit's D65 white to the nominal one. */
static struct {
	double w[N1NM][3];  /* D65(l) cmf(l) dl / Ibar, trapezoid weights */
	double e[N1NM][3];  /* cmf(l) dl / Ibar (for emission spectra) */
	double ibar;        /* integral of D65 y-bar over 360-830 nm */
	double fix[3][3];   /* Bradford: computed D65 white -> nominal D65 */
	double white[3];    /* nominal D65 white, Y = 1 */
} tab;
static pthread_once_t tab_once = PTHREAD_ONCE_INIT;

static void mat3_apply(const double m[3][3], const double v[3], double o[3])
{
	double x = m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2];
	double y = m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2];
	double z = m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2];
	o[0] = x; o[1] = y; o[2] = z;
}

static void tab_build(void)
{
	double ib = 0, wsum[3] = {0, 0, 0};
	for (int i = 0; i < N1NM; i++) {
		double c[3], l = LMIN + i, dl = (i == 0 || i == N1NM - 1) ? 0.5 : 1.0;
		rd_spectral_cmf(l, c);
		ib += rd_spectral_d65(l) * c[1] * dl;
		for (int k = 0; k < 3; k++) {
			tab.w[i][k] = rd_spectral_d65(l) * c[k] * dl;
			tab.e[i][k] = c[k] * dl;
		}
	}
	tab.ibar = ib;
	for (int i = 0; i < N1NM; i++)
		for (int k = 0; k < 3; k++) {
			tab.w[i][k] /= ib;
			tab.e[i][k] /= ib;
			wsum[k] += tab.w[i][k];
		}
	/* wsum is the D65 white the observer fit sees (Y = 1) */
	double s = wsum[0] + wsum[1] + wsum[2];
	rd_color_bradford(wsum[0] / s, wsum[1] / s, 0.3127, 0.3290, tab.fix);
	tab.white[0] = 0.3127 / 0.3290;
	tab.white[1] = 1.0;
	tab.white[2] = (1.0 - 0.3127 - 0.3290) / 0.3290;
}

static void tab_init(void)
{
	pthread_once(&tab_once, tab_build);
}

void rd_spectral_emission_xyz(const double spd[N1NM], double xyz[3])
{
	double r[3] = {0, 0, 0};
	tab_init();
	for (int i = 0; i < N1NM; i++)
		for (int k = 0; k < 3; k++)
			r[k] += spd[i] * tab.e[i][k];
	mat3_apply(tab.fix, r, xyz);
}

void rd_spectral_space_to_xyz(enum rd_color_space s, double m[3][3])
{
	const struct rd_primaries *p = rd_color_space_primaries(s);
	double npm[3][3], cat[3][3];
	if (!p || rd_color_npm(p, npm) != 0) {
		memset(m, 0, 9 * sizeof(double));
		m[0][0] = m[1][1] = m[2][2] = 1;
		return;
	}
	rd_color_bradford(p->wx, p->wy, 0.3127, 0.3290, cat);
	rd_color__mat3_mul(cat, npm, m);
}

/* CIELAB, CIE 15:2004 sec. 8.2.1, white D65 with Yn = 1. */
static inline double lab_f(double t)
{
	const double d = 6.0 / 29.0;
	return t > d * d * d ? cbrt(t) : t / (3 * d * d) + 4.0 / 29.0;
}
static inline double lab_df(double t)
{
	const double d = 6.0 / 29.0;
	if (t > d * d * d) {
		double c = cbrt(t);
		return 1.0 / (3 * c * c);
	}
	return 1.0 / (3 * d * d);
}

void rd_spectral_xyz_to_lab(const double xyz[3], double lab[3])
{
	tab_init();
	double fx = lab_f(xyz[0] / tab.white[0]), fy = lab_f(xyz[1]), fz = lab_f(xyz[2] / tab.white[2]);
	lab[0] = 116 * fy - 16;
	lab[1] = 500 * (fx - fy);
	lab[2] = 200 * (fy - fz);
}

/* G. Sharma, W. Wu, E. N. Dalal, "The CIEDE2000 Color-Difference Formula:
 * Implementation Notes, Supplementary Test Data, and Mathematical
 * Observations", Color Res. Appl. 30(1), 2005, eqs. 1-22, kL = kC = kH = 1. */
double rd_spectral_ciede2000(const double lab1[3], const double lab2[3])
{
	const double deg = 3.14159265358979323846 / 180.0, p25_7 = 6103515625.0; /* 25^7 */
	double c1 = hypot(lab1[1], lab1[2]), c2 = hypot(lab2[1], lab2[2]);
	double cb = 0.5 * (c1 + c2), cb7 = pow(cb, 7);
	double g = 0.5 * (1 - sqrt(cb7 / (cb7 + p25_7)));
	double a1 = (1 + g) * lab1[1], a2 = (1 + g) * lab2[1];
	double cp1 = hypot(a1, lab1[2]), cp2 = hypot(a2, lab2[2]);
	double h1 = (a1 == 0 && lab1[2] == 0) ? 0 : atan2(lab1[2], a1) / deg;
	double h2 = (a2 == 0 && lab2[2] == 0) ? 0 : atan2(lab2[2], a2) / deg;
	if (h1 < 0)
		h1 += 360;
	if (h2 < 0)
		h2 += 360;
	double dl = lab2[0] - lab1[0], dc = cp2 - cp1, dh = 0;
	if (cp1 * cp2 != 0) {
		dh = h2 - h1;
		if (dh > 180)
			dh -= 360;
		else if (dh < -180)
			dh += 360;
	}
	double dH = 2 * sqrt(cp1 * cp2) * sin(0.5 * dh * deg);
	double lb = 0.5 * (lab1[0] + lab2[0]), cpb = 0.5 * (cp1 + cp2), hb;
	if (cp1 * cp2 == 0)
		hb = h1 + h2;
	else if (fabs(h1 - h2) <= 180)
		hb = 0.5 * (h1 + h2);
	else if (h1 + h2 < 360)
		hb = 0.5 * (h1 + h2 + 360);
	else
		hb = 0.5 * (h1 + h2 - 360);
	double t = 1 - 0.17 * cos((hb - 30) * deg) + 0.24 * cos(2 * hb * deg) +
		   0.32 * cos((3 * hb + 6) * deg) - 0.20 * cos((4 * hb - 63) * deg);
	double dtheta = 30 * exp(-((hb - 275) / 25) * ((hb - 275) / 25));
	double cpb7 = pow(cpb, 7), rc = 2 * sqrt(cpb7 / (cpb7 + p25_7));
	double l50 = (lb - 50) * (lb - 50);
	double sl = 1 + 0.015 * l50 / sqrt(20 + l50), sc = 1 + 0.045 * cpb, sh = 1 + 0.015 * cpb * t;
	double rt = -sin(2 * dtheta * deg) * rc;
	double x = dl / sl, y = dc / sc, z = dH / sh;
	double e2 = x * x + y * y + z * z + rt * y * z;
	return sqrt(e2 > 0 ? e2 : 0);
}

/* --- the uplift: W. Jakob, J. Hanika, "A Low-Dimensional Function Space
 * for Efficient Spectral Upsampling", Computer Graphics Forum 38(2), 2019:
 * a reflectance is the sigmoid S(x) = 1/2 + x / (2 sqrt(1 + x^2)) of a
 * quadratic in wavelength (their eqs. 3-4), fitted to a colour by
 * Gauss-Newton in CIELAB (their sec. 4), here per colour at load instead of
 * through their precomputed table. t is the wavelength mapped to [0, 1]. */

static inline double sigmoid(double x)
{
	return 0.5 + x / (2 * sqrt(1 + x * x));
}

double rd_spectral_reflectance(const double c[3], double lambda)
{
	double t = (lambda - LMIN) / LRANGE;
	return sigmoid((c[0] * t + c[1]) * t + c[2]);
}

/* XYZ (D65-referred) of reflectance c under D65 and, when J is not NULL,
 * its derivatives J[i][k] = d XYZ_i / d c_k. */
static void refl_xyz(const double c[3], double xyz[3], double J[3][3])
{
	double r[3] = {0, 0, 0}, j[3][3] = {{0}};
	for (int i = 0; i < N1NM; i++) {
		double t = i / (double)(N1NM - 1), x = (c[0] * t + c[1]) * t + c[2];
		double q = 1 + x * x, s = 0.5 + x / (2 * sqrt(q));
		for (int k = 0; k < 3; k++)
			r[k] += s * tab.w[i][k];
		if (J) {
			double ds = 0.5 / (q * sqrt(q)), tt[3] = {t * t, t, 1};
			for (int a = 0; a < 3; a++)
				for (int k = 0; k < 3; k++)
					j[a][k] += ds * tt[k] * tab.w[i][a];
		}
	}
	mat3_apply(tab.fix, r, xyz);
	if (J)
		rd_color__mat3_mul(tab.fix, j, J);
}

/* CIELAB of reflectance c and its Jacobian d Lab / d c. */
static void refl_lab(const double c[3], double lab[3], double J[3][3])
{
	double xyz[3], jx[3][3];
	refl_xyz(c, xyz, J ? jx : NULL);
	rd_spectral_xyz_to_lab(xyz, lab);
	if (!J)
		return;
	double n[3] = {tab.white[0], 1.0, tab.white[2]}, d[3];
	for (int a = 0; a < 3; a++)
		d[a] = lab_df(xyz[a] / n[a]) / n[a];
	for (int k = 0; k < 3; k++) {
		double gx = d[0] * jx[0][k], gy = d[1] * jx[1][k], gz = d[2] * jx[2][k];
		J[0][k] = 116 * gy;
		J[1][k] = 500 * (gx - gy);
		J[2][k] = 200 * (gy - gz);
	}
}

static double sq3(const double r[3])
{
	return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
}

/* Solves a x = b (3 x 3) by Cramer's rule; returns 0 when singular. */
static int solve3(const double a[3][3], const double b[3], double x[3])
{
	double inv[3][3];
	if (rd_color__mat3_invert(a, inv) != 0)
		return 0;
	mat3_apply(inv, b, x);
	return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]);
}

/* Levenberg-Marquardt damped Gauss-Newton towards target Lab; returns the
 * squared residual left. */
static double lm_solve(double c[3], const double target[3], int iters)
{
	double lab[3], J[3][3], r[3], mu = 1e-3;
	refl_lab(c, lab, J);
	for (int k = 0; k < 3; k++)
		r[k] = lab[k] - target[k];
	double e = sq3(r);
	for (int it = 0; it < iters && e > 1e-14; it++) {
		double jtj[3][3], jtr[3], step[3], cn[3], ln[3], Jn[3][3], rn[3];
		for (int a = 0; a < 3; a++) {
			jtr[a] = 0;
			for (int b = 0; b < 3; b++) {
				jtj[a][b] = 0;
				for (int k = 0; k < 3; k++)
					jtj[a][b] += J[k][a] * J[k][b];
			}
			for (int k = 0; k < 3; k++)
				jtr[a] -= J[k][a] * r[k];
		}
		for (int tries = 0; tries < 12; tries++) {
			double m[3][3];
			memcpy(m, jtj, sizeof(m));
			for (int a = 0; a < 3; a++)
				m[a][a] += mu * (jtj[a][a] + 1e-12);
			if (!solve3(m, jtr, step)) {
				mu *= 10;
				continue;
			}
			for (int a = 0; a < 3; a++)
				cn[a] = c[a] + step[a];
			refl_lab(cn, ln, Jn);
			for (int k = 0; k < 3; k++)
				rn[k] = ln[k] - target[k];
			double en = sq3(rn);
			if (en < e) {
				memcpy(c, cn, sizeof(cn));
				memcpy(J, Jn, sizeof(Jn));
				memcpy(r, rn, sizeof(rn));
				e = en;
				mu = fmax(mu / 3, 1e-9);
				break;
			}
			mu *= 4;
		}
	}
	return e;
}

/* The sigmoid argument of a flat reflectance g: S(x) = g. */
static double grey_arg(double g)
{
	if (g <= 0)
		return -1e8;
	if (g >= 1)
		return 1e8;
	double y = 2 * g - 1;
	return y / sqrt(1 - y * y);
}

double rd_spectral_fit(const double xyz[3], double coef[3])
{
	double lab_t[3], lab[3];
	tab_init();
	rd_spectral_xyz_to_lab(xyz, lab_t);
	coef[0] = coef[1] = 0;
	/* a grey (a multiple of the white) is exactly a flat reflectance */
	double y = xyz[1];
	if (fabs(xyz[0] - y * tab.white[0]) <= 1e-9 * fabs(y) + 1e-15 &&
	    fabs(xyz[2] - y * tab.white[2]) <= 1e-9 * fabs(y) + 1e-15) {
		coef[2] = grey_arg(y);
		refl_lab(coef, lab, NULL);
		return rd_spectral_ciede2000(lab, lab_t);
	}
	/* walk from a grey of the same Y to the target (Jakob & Hanika also
	 * start each fit from a neighbour's solution) */
	coef[2] = grey_arg(fmin(fmax(y, 0.02), 0.98));
	double lab0[3];
	refl_lab(coef, lab0, NULL);
	const int steps = 16;
	for (int s = 1; s <= steps; s++) {
		double t[3];
		for (int k = 0; k < 3; k++)
			t[k] = lab0[k] + (lab_t[k] - lab0[k]) * s / steps;
		lm_solve(coef, t, s == steps ? 300 : 40);
	}
	refl_lab(coef, lab, NULL);
	return rd_spectral_ciede2000(lab, lab_t);
}

/* --- uplifted colours of the scene --- */

/* An emitter chromaticity: L(lambda) = Y(rgb) * inv_y * S(poly(lambda)) *
 * D65(lambda), with the reflectance fitted to the emitter's chromaticity
 * (scaled to a lightness the model reaches), so white is exactly D65. */
struct emitter {
	double key[3]; /* rgb / (r + g + b), in the rendering space */
	double coef[3];
	double inv_y;  /* 1 / Y of S(poly) D65 */
	double de;     /* fit residual */
};

struct worker {
	struct rd_raybuf rb;
	struct slot *slots;
	uint64_t dropped;
	char pad[64];
};

struct slot {
	float lam[NL], beta[NL], L[NL], sh[NL];
	rd_vec3 vtx;    /* the last scattering vertex (MIS) */
	float pdf;      /* solid-angle pdf of the last BSDF sample */
	uint32_t depth, pass;
	int camera, specular;
	struct rd_pcg32 g;
};

struct rd_spectral {
	const struct rd_scene *scene;
	struct rd_accel *accel;
	void *rtscene;
	struct rd_spectral_settings set;
	struct rd_accum accum;
	uint64_t spp;

	double (*mat_coef)[3]; /* albedo uplift per material */
	struct emitter *emit;
	size_t nemit, cap_emit;
	int poor;
	double worst_de;

	float out_m[3][3]; /* raw XYZ sums -> rendering-space RGB, per sample */
	float y_row[3];    /* rendering-space RGB -> D65-referred Y */
	double to_xyz[3][3];

	struct worker *workers;
	int nworkers;
	int ntx, nty;
	int spp_job; /* this job's samples per pixel */
	atomic_uint_fast64_t dropped;

	struct rd_camera_frame cam;
};

void rd_spectral_settings_default(struct rd_spectral_settings *s)
{
	memset(s, 0, sizeof(*s));
	s->width = 512;
	s->height = 512;
	s->max_bounces = 8;
	s->rr_depth = 3;
	s->seed = 1;
}

/* Fits an emitter's chromaticity: the target's largest tristimulus
 * relative to the white is 0.9, then halved while the chromaticity misses
 * (a saturated colour is only reached by dark reflectances). */
static void fit_emitter(const double xyz_in[3], struct emitter *e)
{
	double best = INFINITY;
	double s = xyz_in[0] + xyz_in[1] + xyz_in[2];
	e->coef[0] = e->coef[1] = 0;
	e->coef[2] = 1e8;
	e->inv_y = 1;
	e->de = 0;
	if (!(s > 0) || !(xyz_in[1] > 0))
		return;
	double mx = fmax(fmax(xyz_in[0] / tab.white[0], xyz_in[1]), xyz_in[2] / tab.white[2]);
	double k = 0.9 / mx;
	for (int tries = 0; tries < 12; tries++, k *= 0.5) {
		double t[3] = {xyz_in[0] * k, xyz_in[1] * k, xyz_in[2] * k}, c[3], got[3];
		double de = rd_spectral_fit(t, c);
		refl_xyz(c, got, NULL);
		double gs = got[0] + got[1] + got[2];
		if (!(gs > 0) || !(got[1] > 0))
			continue;
		/* chromaticity distance, in CIEDE2000 at the target's lightness */
		double sc = 0.5 / got[1], g2[3], t2[3], l1[3], l2[3];
		for (int a = 0; a < 3; a++) {
			g2[a] = got[a] * sc;
			t2[a] = xyz_in[a] * 0.5 / xyz_in[1];
		}
		rd_spectral_xyz_to_lab(g2, l1);
		rd_spectral_xyz_to_lab(t2, l2);
		double dc = rd_spectral_ciede2000(l1, l2);
		(void)de;
		if (dc < best) {
			best = dc;
			memcpy(e->coef, c, sizeof(c));
			e->inv_y = 1.0 / got[1];
			e->de = dc;
		}
		if (dc < 0.01)
			break;
	}
}

static void rgb_key(rd_vec3 c, double key[3])
{
	double s = (double)c.x + c.y + c.z;
	key[0] = c.x / s;
	key[1] = c.y / s;
	key[2] = c.z / s;
}

static const struct emitter *find_emitter(const struct rd_spectral *sp, rd_vec3 c)
{
	double k[3];
	rgb_key(c, k);
	for (size_t i = 0; i < sp->nemit; i++) {
		const struct emitter *e = &sp->emit[i];
		if (fabs(e->key[0] - k[0]) < 1e-5 && fabs(e->key[1] - k[1]) < 1e-5 &&
		    fabs(e->key[2] - k[2]) < 1e-5)
			return e;
	}
	return NULL;
}

static enum rd_status add_emitter(struct rd_spectral *sp, rd_vec3 c, struct rd_error *err)
{
	if (!(c.x >= 0 && c.y >= 0 && c.z >= 0) || !(c.x + c.y + c.z > 0) || find_emitter(sp, c))
		return RD_OK;
	if (sp->nemit == sp->cap_emit) {
		size_t cap = sp->cap_emit ? 2 * sp->cap_emit : 8;
		struct emitter *n = rd_realloc(sp->emit, cap * sizeof(*n));
		if (!n)
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory uplifting light colours");
		sp->emit = n;
		sp->cap_emit = cap;
	}
	struct emitter *e = &sp->emit[sp->nemit++];
	double rgb[3] = {c.x, c.y, c.z}, xyz[3];
	mat3_apply(sp->to_xyz, rgb, xyz);
	rgb_key(c, e->key);
	fit_emitter(xyz, e);
	sp->worst_de = fmax(sp->worst_de, e->de);
	sp->poor += e->de > 1.0;
	return RD_OK;
}

/* Spectral radiance of RGB emission c at the path's wavelengths. */
static void emission(const struct rd_spectral *sp, rd_vec3 c, const float lam[NL], float out[NL])
{
	const struct emitter *e = find_emitter(sp, c);
	struct emitter tmp;
	if (!(c.x + c.y + c.z > 0)) {
		for (int j = 0; j < NL; j++)
			out[j] = 0;
		return;
	}
	if (!e) {
		/* a colour the scene did not list (cannot happen for untextured
		 * emitters): fit it here, uncached */
		double rgb[3] = {c.x, c.y, c.z}, xyz[3];
		mat3_apply(sp->to_xyz, rgb, xyz);
		fit_emitter(xyz, &tmp);
		e = &tmp;
	}
	float y = sp->y_row[0] * c.x + sp->y_row[1] * c.y + sp->y_row[2] * c.z;
	for (int j = 0; j < NL; j++)
		out[j] = (float)(y * e->inv_y * rd_spectral_reflectance(e->coef, lam[j]) *
				 rd_spectral_d65(lam[j]));
}

/* A conductor's complex IOR per channel at a wavelength: linear between
 * the channels placed at the Rec.2020 primaries' wavelengths (630, 532,
 * 467 nm; ITU-R BT.2020), constant outside — an approximation: scene
 * files give eta and k per RGB channel, not as spectra. */
static float channel_at(rd_vec3 v, float l)
{
	if (l <= 467.0f)
		return v.z;
	if (l <= 532.0f)
		return v.z + (v.y - v.z) * (l - 467.0f) / 65.0f;
	if (l <= 630.0f)
		return v.y + (v.x - v.y) * (l - 532.0f) / 98.0f;
	return v.x;
}

/* --- the renderer --- */

static void camera_frame(struct rd_spectral *sp)
{
	rd_camera_frame_init(&sp->cam, &sp->scene->camera, sp->set.width, sp->set.height);
}

enum rd_status rd_spectral_create(struct rd_spectral **out, const struct rd_scene *scene,
				  struct rd_accel *accel, const struct rd_spectral_settings *s,
				  struct rd_error *err)
{
	struct rd_spectral *sp;
	enum rd_status st;

	*out = NULL;
	tab_init();
	if (s->width < 1 || s->height < 1 || s->width > RD_SCENE_MAX_RESOLUTION ||
	    s->height > RD_SCENE_MAX_RESOLUTION)
		return rd_error_set(err, RD_ERR_USAGE, "resolution %dx%d is outside 1..%d", s->width,
				    s->height, RD_SCENE_MAX_RESOLUTION);
	if (s->max_bounces < -1)
		return rd_error_set(err, RD_ERR_USAGE, "max bounces %d is below -1", s->max_bounces);
	if (scene->env)
		return rd_error_set(err, RD_ERR_INPUT,
				    scene->env->width == 1 && scene->env->height == 1
					    ? "spectral mode: a constant environment is not supported: give "
					      "the same radiance as \"background\" (escaping rays see it)"
					    : "spectral mode: environment maps are not supported");
	for (size_t m = 0; m < scene->nmaterials; m++) {
		const struct rd_material *mt = &scene->materials[m];
		if (mt->tex_base || mt->tex_emissive)
			return rd_error_set(err, RD_ERR_INPUT,
					    "spectral mode: material '%s' has a colour texture (not supported)",
					    mt->name);
	}
	sp = rd_calloc(1, sizeof(*sp));
	if (!sp)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory creating a spectral renderer");
	sp->scene = scene;
	sp->accel = rd_accel_retain(accel);
	sp->rtscene = rd_accel_handle(accel);
	sp->set = *s;
	sp->ntx = (s->width + TILE - 1) / TILE;
	sp->nty = (s->height + TILE - 1) / TILE;
	if ((st = rd_accum_init(&sp->accum, s->width, s->height, err)))
		goto fail;

	/* Output: per-wavelength sums of L cmf -> XYZ (uniform wavelength pdf
	 * 1 / 470 nm, NL of them, normalised by Ibar), the Bradford fix, then
	 * D65-referred XYZ -> rendering-space RGB */
	{
		double inv[3][3], m[3][3];
		rd_spectral_space_to_xyz(scene->space, sp->to_xyz);
		if (rd_color__mat3_invert(sp->to_xyz, inv) != 0) {
			st = rd_error_set(err, RD_ERR_INPUT, "spectral mode: degenerate rendering space");
			goto fail;
		}
		rd_color__mat3_mul(inv, tab.fix, m);
		double k = LRANGE / NL / tab.ibar;
		for (int a = 0; a < 3; a++)
			for (int b = 0; b < 3; b++)
				sp->out_m[a][b] = (float)(m[a][b] * k);
		for (int b = 0; b < 3; b++)
			sp->y_row[b] = (float)sp->to_xyz[1][b];
	}

	/* Uplift every material colour and every emitter chromaticity */
	sp->mat_coef = rd_calloc(scene->nmaterials ? scene->nmaterials : 1, sizeof(*sp->mat_coef));
	if (!sp->mat_coef) {
		st = rd_error_set(err, RD_ERR_NOMEM, "out of memory uplifting materials");
		goto fail;
	}
	for (size_t m = 0; m < scene->nmaterials; m++) {
		const struct rd_material *mt = &scene->materials[m];
		rd_vec3 a = mt->albedo;
		double rgb[3] = {fmin(fmax(a.x, 0), 1), fmin(fmax(a.y, 0), 1), fmin(fmax(a.z, 0), 1)};
		double xyz[3];
		mat3_apply(sp->to_xyz, rgb, xyz);
		double de = rd_spectral_fit(xyz, sp->mat_coef[m]);
		sp->worst_de = fmax(sp->worst_de, de);
		sp->poor += de > 1.0;
		if ((st = add_emitter(sp, mt->radiance, err)))
			goto fail;
	}
	for (size_t i = 0; i < scene->nlights; i++)
		if ((st = add_emitter(sp, scene->lights[i].radiance, err)))
			goto fail;
	if ((st = add_emitter(sp, scene->background, err)))
		goto fail;
	camera_frame(sp);
	*out = sp;
	return RD_OK;
fail:
	rd_spectral_destroy(sp);
	return st;
}

static enum rd_status ensure_workers(struct rd_spectral *sp, int n)
{
	struct rd_error err;
	if (sp->nworkers >= n)
		return RD_OK;
	struct worker *w = rd_realloc(sp->workers, (size_t)n * sizeof(*w));
	if (!w)
		return RD_ERR_NOMEM;
	sp->workers = w;
	for (int i = sp->nworkers; i < n; i++) {
		memset(&w[i], 0, sizeof(w[i]));
		w[i].slots = rd_calloc(TILE * TILE, sizeof(struct slot));
		if (!w[i].slots || rd_raybuf_init(&w[i].rb, TILE * TILE, &err)) {
			rd_free(w[i].slots);
			return RD_ERR_NOMEM;
		}
		sp->nworkers = i + 1;
	}
	return RD_OK;
}

static inline float rnd(struct slot *s)
{
	return rd_pcg32_unit(&s->g);
}

static inline rd_vec3 offset_point(rd_vec3 p, rd_vec3 n)
{
	float m = fmaxf(fabsf(p.x), fmaxf(fabsf(p.y), fabsf(p.z)));
	return rd_v3_add(p, rd_v3_scale(n, 1e-5f * (1.0f + m)));
}

/* A new camera path: wavelengths (the hero uniform in 360-830 nm, the
 * others rotated by a quarter of the range: Wilkie et al. 2014, sec. 4;
 * stratified over a pixel's samples),
 * then the ray through a jittered point of pixel px. */
static void generate(struct rd_spectral *sp, struct worker *w, size_t i, uint32_t px,
		     uint32_t sample)
{
	struct slot *s = &w->slots[i];
	int W = sp->set.width;
	/* a hashed starting state per (pixel, sample): PCG streams that share
	 * a state and differ only in nearby increments are correlated, which
	 * showed as excess variance of image means */
	uint32_t h1 = rd_hash_combine(rd_hash_combine(sp->set.seed, px), sample);
	uint32_t h2 = rd_hash32(h1 ^ 0x68bc21ebu);
	rd_pcg32_seed(&s->g, ((uint64_t)h1 << 32) | h2, px);
	/* the hero's unit value: the golden-ratio (Kronecker) sequence over
	 * the pixel's samples, rotated by a random offset per pixel
	 * (Cranley-Patterson), so each pixel's wavelengths are stratified and
	 * each sample is still uniform; this cuts the colour noise */
	double uh = rd_u32_to_unit(rd_hash_combine(sp->set.seed ^ 0x2545f491u, px)) +
		    0.6180339887498949 * (double)sample;
	uh -= floor(uh);
	float hero = (float)uh * (float)LRANGE;
	if (hero >= (float)LRANGE)
		hero = 0;
	(void)rnd(s); /* keep the stream's use as before */
	for (int j = 0; j < NL; j++) {
		float l = hero + (float)j * (float)(LRANGE / NL);
		if (l >= (float)LRANGE)
			l -= (float)LRANGE;
		s->lam[j] = (float)LMIN + l;
		s->beta[j] = 1;
		s->L[j] = 0;
	}
	float row = (float)(px / (uint32_t)W), col = (float)(px % (uint32_t)W);
	float u0 = rnd(s), u1 = rnd(s);
	rd_vec3 d = rd_camera_dir(&sp->cam, col, row, u0, u1), o = sp->cam.o;
	if (sp->cam.lens_radius > 0) {
		/* the second draw is the disc's first coordinate, as GCC
		 * evaluated the arguments of the call this replaced */
		float l1 = rnd(s), l0 = rnd(s);
		rd_camera_lens(&sp->cam, l0, l1, &o, &d);
	}
	rd_raybuf_set_ray(&w->rb, i, o, d, rd_camera_tnear(&sp->cam, d), INFINITY);
	s->vtx = o;
	s->pdf = 0;
	s->depth = 0;
	s->pass = 0;
	s->camera = 1;
	s->specular = 0;
	w->rb.flags[i] = RD_PATH_ALIVE; /* traced as a bounce ray (8-packets) */
}

/* The path's colours at its wavelengths: a BSDF whose three channels hold
 * wavelengths 0-2, one whose channels all hold wavelength 3, and the
 * sampling BSDF with the mean over the four (a symmetric function of the
 * set, so direction and lobe choices treat every wavelength alike). */
static void spectral_bsdfs(const struct rd_spectral *sp, const struct rd_material *m,
			   const struct rd_bsdf *rgb, const float lam[NL], struct rd_bsdf *b012,
			   struct rd_bsdf *b3, struct rd_bsdf *bs, float rho[NL])
{
	const double *c = sp->mat_coef[m - sp->scene->materials];
	float mean = 0;
	for (int j = 0; j < NL; j++) {
		rho[j] = (float)rd_spectral_reflectance(c, lam[j]);
		mean += rho[j] / NL;
	}
	*b012 = *b3 = *bs = *rgb;
	b012->albedo = rd_v3(rho[0], rho[1], rho[2]);
	b3->albedo = rd_v3(rho[3], rho[3], rho[3]);
	bs->albedo = rd_v3(mean, mean, mean);
	/* the tint is the albedo where it is used (dielectric lobes) */
	if (rgb->kind == RD_BSDF_DIELECTRIC) {
		b012->tint = b012->albedo;
		b3->tint = b3->albedo;
		bs->tint = bs->albedo;
	}
	if (rgb->kind == RD_BSDF_CONDUCTOR && rgb->eta.x > 0) {
		b012->eta = rd_v3(channel_at(rgb->eta, lam[0]), channel_at(rgb->eta, lam[1]),
				  channel_at(rgb->eta, lam[2]));
		b012->k = rd_v3(channel_at(rgb->k, lam[0]), channel_at(rgb->k, lam[1]),
				channel_at(rgb->k, lam[2]));
		float e3 = channel_at(rgb->eta, lam[3]), k3 = channel_at(rgb->k, lam[3]);
		b3->eta = rd_v3(e3, e3, e3);
		b3->k = rd_v3(k3, k3, k3);
		float em = 0, km = 0;
		for (int j = 0; j < NL; j++) {
			em += channel_at(rgb->eta, lam[j]) / NL;
			km += channel_at(rgb->k, lam[j]) / NL;
		}
		bs->eta = rd_v3(em, em, em);
		bs->k = rd_v3(km, km, km);
	}
}

/* Ends the path; a shadow ray sent from this vertex still counts. */
static void end_path(struct worker *w, size_t i)
{
	w->rb.flags[i] = (uint8_t)(RD_PATH_DONE | (w->rb.flags[i] & RD_PATH_SHADOW));
}

static void shade_miss(struct rd_spectral *sp, struct worker *w, size_t i)
{
	struct slot *s = &w->slots[i];
	const struct rd_scene *sc = sp->scene;
	float le[NL];
	emission(sp, sc->background, s->lam, le);
	for (int j = 0; j < NL; j++)
		s->L[j] += s->beta[j] * le[j];
	if (sc->nsuns) {
		float pl;
		rd_vec3 sun = rd_light_sun_radiance(sc, NULL, s->vtx, rd_raybuf_dir(&w->rb, i), &pl);
		float wgt = (s->camera || s->specular) ? 1.0f : rd_sample_power_heuristic(s->pdf, pl);
		emission(sp, sun, s->lam, le);
		for (int j = 0; j < NL; j++)
			s->L[j] += s->beta[j] * le[j] * wgt;
	}
	end_path(w, i);
}

static void shade_hit(struct rd_spectral *sp, struct worker *w, size_t i)
{
	struct rd_raybuf *rb = &w->rb;
	struct slot *s = &w->slots[i];
	const struct rd_scene *sc = sp->scene;
	uint32_t prim = rb->hit_prim[i];
	const struct rd_material *m = &sc->materials[sc->tri_shade[prim].material];
	rd_vec3 dir = rd_raybuf_dir(rb, i);
	rd_vec3 p = rd_v3_add(rd_raybuf_org(rb, i), rd_v3_scale(dir, rb->tfar[i]));
	struct rd_surface sf;
	struct rd_bsdf rgb, b012, b3, bs;
	rd_vec3 le_rgb;
	float alpha, rho[NL], le[NL];

	rd_surface_init(&sf, sc, prim, p, rb->hit_u[i], rb->hit_v[i], dir, 0.0f, m);
	rd_surface_material(&sf, sc, m, rnd(s), &rgb, &le_rgb, &alpha);

	/* Alpha cut-outs and blends: pass through, the vertex kept for MIS */
	if ((sc->tri_shade[prim].flags & RD_TRI_ALPHA) &&
	    rd_surface_transparent(sc, prim, rb->hit_u[i], rb->hit_v[i], rnd(s))) {
		if (++s->pass > 255) {
			end_path(w, i);
			return;
		}
		rd_raybuf_set_ray(rb, i, offset_point(p, dir), dir, 0.0f, INFINITY);
		return;
	}
	s->pass = 0;

	/* Emission, MIS-weighted unless seen directly or through a delta lobe */
	if ((le_rgb.x > 0 || le_rgb.y > 0 || le_rgb.z > 0) && (sf.front || m->two_sided)) {
		float wgt = 1.0f;
		int32_t light = sc->tri_shade[prim].light;
		if (!s->camera && !s->specular && light >= 0)
			wgt = rd_sample_power_heuristic(s->pdf, rd_light_pdf(sc, NULL, (size_t)light, s->vtx, p));
		emission(sp, le_rgb, s->lam, le);
		for (int j = 0; j < NL; j++)
			s->L[j] += s->beta[j] * le[j] * wgt;
	}
	if (sp->set.max_bounces >= 0 && s->depth > (uint32_t)sp->set.max_bounces) {
		end_path(w, i);
		return;
	}

	spectral_bsdfs(sp, m, &rgb, s->lam, &b012, &b3, &bs, rho);
	rd_vec3 wo = rd_surface_to_local(&sf, rd_v3_neg(dir));
	float upick = rnd(s), u1 = rnd(s), u2 = rnd(s);

	/* Next-event estimation: one light sample for all wavelengths */
	if (sc->nlights && !rd_bsdf_is_delta(&bs)) {
		struct rd_light_sample ls;
		if (rd_light_sample(sc, NULL, p, upick, u1, u2, &ls)) {
			rd_vec3 wi = rd_surface_to_local(&sf, ls.wi);
			float gside = rd_v3_dot(ls.wi, sf.ng), pb;
			if ((gside > 0) == (wi.z > 0) && gside != 0) {
				rd_bsdf_eval(&bs, wo, wi, &pb);
				rd_vec3 f012 = rd_bsdf_eval(&b012, wo, wi, NULL);
				rd_vec3 f3 = rd_bsdf_eval(&b3, wo, wi, NULL);
				float f[NL] = {f012.x, f012.y, f012.z, f3.x}, any = 0;
				float wgt = ls.delta ? 1.0f : rd_sample_power_heuristic(ls.pdf, pb);
				emission(sp, ls.radiance, s->lam, le);
				for (int j = 0; j < NL; j++) {
					s->sh[j] = s->beta[j] * f[j] * le[j] * fabsf(wi.z) * wgt / ls.pdf;
					any = fmaxf(any, s->sh[j]);
				}
				if (any > 0) {
					rd_vec3 po = offset_point(p, gside > 0 ? sf.ng : rd_v3_neg(sf.ng));
					rd_vec3 sd = ls.wi;
					float tfar = INFINITY;
					if (isfinite(ls.dist)) {
						rd_vec3 d = rd_v3_sub(ls.point, po);
						float dist = rd_v3_len(d);
						sd = rd_v3_scale(d, 1.0f / dist);
						tfar = dist * (1.0f - 1e-4f);
					}
					rd_raybuf_set_shadow(rb, i, po, sd, tfar, rd_v3(1, 1, 1));
					rb->flags[i] |= RD_PATH_SHADOW;
				}
			}
		}
	}

	/* BSDF sampling with the sampling BSDF; each wavelength's weight is
	 * its own f over the shared pdf (no spectral MIS: the direction pdf
	 * does not depend on the wavelength, there is no dispersion) */
	struct rd_bsdf_sample bsm;
	float ul = rnd(s), ua = rnd(s), ub = rnd(s), wt[NL];
	if (!rd_bsdf_sample(&bs, wo, ul, ua, ub, &bsm)) {
		end_path(w, i);
		return;
	}
	rd_vec3 wi = rd_surface_to_world(&sf, bsm.wi);
	float gside = rd_v3_dot(wi, sf.ng);
	if (!((gside > 0) == (bsm.wi.z > 0)) || gside == 0) {
		end_path(w, i);
		return;
	}
	if (!bsm.delta) {
		rd_vec3 f012 = rd_bsdf_eval(&b012, wo, bsm.wi, NULL);
		rd_vec3 f3 = rd_bsdf_eval(&b3, wo, bsm.wi, NULL);
		float k = fabsf(bsm.wi.z) / bsm.pdf;
		wt[0] = f012.x * k; wt[1] = f012.y * k; wt[2] = f012.z * k; wt[3] = f3.x * k;
	} else if (rgb.kind == RD_BSDF_CONDUCTOR) {
		/* one lobe: the same random numbers give the same mirror
		 * direction, with each wavelength's Fresnel */
		struct rd_bsdf_sample a, b;
		if (!rd_bsdf_sample(&b012, wo, ul, ua, ub, &a))
			a.weight = rd_v3(0, 0, 0);
		if (!rd_bsdf_sample(&b3, wo, ul, ua, ub, &b))
			b.weight = rd_v3(0, 0, 0);
		wt[0] = a.weight.x; wt[1] = a.weight.y; wt[2] = a.weight.z; wt[3] = b.weight.x;
	} else if (rgb.kind == RD_BSDF_DIELECTRIC && bsm.transmit) {
		/* smooth glass: the transmitted weight is the tint over e^2 */
		float ts = bs.tint.x;
		for (int j = 0; j < NL; j++)
			wt[j] = ts > 0 ? bsm.weight.x * fminf(fmaxf(rho[j], 0), 1) / ts : 0;
	} else {
		/* a colourless delta lobe: glass reflection, a plastic's coat */
		for (int j = 0; j < NL; j++)
			wt[j] = bsm.weight.x;
	}
	float bmax = 0;
	for (int j = 0; j < NL; j++) {
		s->beta[j] *= wt[j];
		bmax = fmaxf(bmax, s->beta[j]);
	}

	/* Russian roulette on the flux throughput, largest wavelength */
	if (sp->set.rr_depth >= 0 && s->depth + 1 >= (uint32_t)sp->set.rr_depth) {
		float q = fminf(1.0f, sqrtf(bmax * bsm.eta * bsm.eta));
		if (!(rnd(s) < q)) {
			end_path(w, i);
			return;
		}
		for (int j = 0; j < NL; j++)
			s->beta[j] /= q;
	}
	if (!(bmax > 0)) {
		end_path(w, i);
		return;
	}
	s->specular = bsm.delta;
	s->camera = 0;
	s->pdf = bsm.pdf;
	s->vtx = p;
	s->depth++;
	rd_raybuf_set_ray(rb, i, offset_point(p, gside > 0 ? sf.ng : rd_v3_neg(sf.ng)), wi, 0.0f,
			  INFINITY);
}

/* The radiance at the four wavelengths -> one RGB sample. */
static void deposit(struct rd_spectral *sp, struct worker *w, size_t i, uint32_t px)
{
	struct slot *s = &w->slots[i];
	double xyz[3] = {0, 0, 0};
	for (int j = 0; j < NL; j++) {
		double c[3];
		rd_spectral_cmf(s->lam[j], c);
		for (int k = 0; k < 3; k++)
			xyz[k] += (double)s->L[j] * c[k];
	}
	rd_vec3 x = rd_v3((float)xyz[0], (float)xyz[1], (float)xyz[2]);
	rd_vec3 rgb = rd_color_apply(sp->out_m, x);
	if (rd_v3_finite(rgb))
		rd_accum_add(&sp->accum, px, rgb);
	else
		w->dropped++;
}

static void tile_task(void *ctx, int task, int worker)
{
	struct rd_spectral *sp = ctx;
	struct worker *w = &sp->workers[worker];
	struct rd_raybuf *rb = &w->rb;
	int tx = task % sp->ntx, ty = task / sp->ntx;
	int x0 = tx * TILE, y0 = ty * TILE;
	int x1 = x0 + TILE < sp->set.width ? x0 + TILE : sp->set.width;
	int y1 = y0 + TILE < sp->set.height ? y0 + TILE : sp->set.height;
	size_t n = 0;
	uint32_t pix[TILE * TILE];

	for (int y = y0; y < y1; y++)
		for (int x = x0; x < x1; x++)
			pix[n++] = (uint32_t)(y * sp->set.width + x);

	for (int k = 0; k < sp->spp_job; k++) {
		uint32_t sample = (uint32_t)(sp->spp + (uint64_t)k);
		size_t alive = n;
		for (size_t i = 0; i < n; i++)
			generate(sp, w, i, pix[i], sample);
		while (alive) {
			/* Trace, shade, shadow rays, deposit finished paths */
			rd_trace_closest_bounce(sp->rtscene, rb, 0, n, (int)RD_TRACE_PACKET8);
			for (size_t i = 0; i < n; i++) {
				if (!(rb->flags[i] & RD_PATH_ALIVE))
					continue;
				if (rb->hit_prim[i] == RD_RAYBUF_NO_HIT)
					shade_miss(sp, w, i);
				else
					shade_hit(sp, w, i);
			}
			rd_trace_shadow(sp->rtscene, sp->scene, rb, 0, n, (int)RD_TRACE_PACKET8);
			alive = 0;
			for (size_t i = 0; i < n; i++) {
				uint8_t fl = rb->flags[i];
				if (fl & RD_PATH_SHADOW) {
					for (int j = 0; j < NL; j++)
						w->slots[i].L[j] += w->slots[i].sh[j];
					fl &= (uint8_t)~RD_PATH_SHADOW;
				}
				if (fl & RD_PATH_DONE) {
					deposit(sp, w, i, pix[i]);
					fl = 0;
				}
				rb->flags[i] = fl;
				alive += (fl & RD_PATH_ALIVE) != 0;
			}
		}
	}
}

void rd_spectral_render(struct rd_spectral *sp, struct rd_pool *pool, int spp)
{
	if (spp <= 0)
		return;
	if (ensure_workers(sp, rd_pool_threads(pool)) != RD_OK)
		return; /* out of memory: no samples added (spp unchanged) */
	sp->spp_job = spp;
	rd_pool_run(pool, sp->ntx * sp->nty, tile_task, sp);
	sp->spp += (uint64_t)spp;
	uint64_t d = 0;
	for (int i = 0; i < sp->nworkers; i++) {
		d += sp->workers[i].dropped;
		sp->workers[i].dropped = 0;
	}
	atomic_fetch_add(&sp->dropped, d);
}

const struct rd_accum *rd_spectral_accum(const struct rd_spectral *sp)
{
	return &sp->accum;
}

uint64_t rd_spectral_spp(const struct rd_spectral *sp)
{
	return sp->spp;
}

uint64_t rd_spectral_dropped(const struct rd_spectral *sp)
{
	return atomic_load(&((struct rd_spectral *)sp)->dropped);
}

int rd_spectral_poor_fits(const struct rd_spectral *sp, double *worst_de)
{
	if (worst_de)
		*worst_de = sp->worst_de;
	return sp->poor;
}

void rd_spectral_reset(struct rd_spectral *sp)
{
	rd_accum_clear(&sp->accum);
	sp->spp = 0;
	atomic_store(&sp->dropped, 0);
	camera_frame(sp);
}

void rd_spectral_destroy(struct rd_spectral *sp)
{
	if (!sp)
		return;
	for (int i = 0; i < sp->nworkers; i++) {
		rd_raybuf_release(&sp->workers[i].rb);
		rd_free(sp->workers[i].slots);
	}
	rd_free(sp->workers);
	rd_free(sp->mat_coef);
	rd_free(sp->emit);
	rd_accum_release(&sp->accum);
	rd_accel_release(sp->accel);
	rd_free(sp);
}
