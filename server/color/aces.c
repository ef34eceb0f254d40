/* The ACES 1.x RRT and output transforms in double precision: the RRT
 * sweeteners, the C5/C9 tone scales with the SDR ODTs, the single-stage tone
 * scale RRTODT and the blue-light LMT. color/ — formulas and constants of
 * aces-dev transforms/ctl (lib/ACESlib.*.ctl, rrt/RRT.ctl, odt/,
 * outputTransform/, lmt/), cited per block; the code is our own. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "aces.h"
#include "color_int.h"

/* CTL built-ins (OpenEXR half.h): HALF_MIN is the smallest positive half */
#define RD_ACES_HALF_MIN 5.96046448e-08
#define RD_ACES_HALF_MAX 65504.0
/* ACESlib.Transform_Common TINY, rgb_2_saturation's noise floor */
#define RD_ACES_TINY 1e-10
/* ACESlib.RRT_Common a1.1.0 */
#define RD_ACES_GLOW_GAIN 0.05
#define RD_ACES_GLOW_MID 0.08
#define RD_ACES_RED_SCALE 0.82
#define RD_ACES_RED_PIVOT 0.03
#define RD_ACES_RED_HUE 0.0
#define RD_ACES_RED_WIDTH 135.0
#define RD_ACES_RRT_SAT_FACTOR 0.96
/* ACESlib.ODT_Common a1.1.0 */
#define RD_ACES_CINEMA_WHITE 48.0
#define RD_ACES_DIM_SURROUND_GAMMA 0.9811
#define RD_ACES_ODT_SAT_FACTOR 0.93
/* ACESlib.SSTS a1.1.0 */
#define RD_ACES_MIN_STOP_SDR -6.5
#define RD_ACES_MAX_STOP_SDR 6.5
#define RD_ACES_MIN_STOP_RRT -15.0
#define RD_ACES_MAX_STOP_RRT 18.0
#define RD_ACES_MIN_LUM_SDR 0.02
#define RD_ACES_MAX_LUM_SDR 48.0
#define RD_ACES_MIN_LUM_RRT 0.0001
#define RD_ACES_MAX_LUM_RRT 10000.0
/* Non-finite and huge inputs are pinned here: far past every clamp of the
 * RRT, small enough that the squares in rgb_2_yc stay finite. */
#define RD_ACES_INPUT_LIMIT 1e100

/* LMT.Academy.BlueLightArtifactFix a1.1.0, transposed from the CTL's
 * row-vector layout to out = M . aces (as OCIO's ACES.cpp stores it). */
static const double rd_aces__blue_fix[3][3] = {
	{0.9404372683, -0.0183068787, 0.0778696104},
	{0.0083786969, 0.8286599939, 0.1629613092},
	{0.0005471261, -0.0008833746, 1.0003362486},
};

/* Small helpers */

static inline void rd_aces__apply3(const double m[3][3], const double v[3], double out[3])
{
	double x = v[0], y = v[1], z = v[2];

	out[0] = m[0][0] * x + m[0][1] * y + m[0][2] * z;
	out[1] = m[1][0] * x + m[1][1] * y + m[1][2] * z;
	out[2] = m[2][0] * x + m[2][1] * y + m[2][2] * z;
}

/* The CTL's max() and min() (Utilities): the second argument unless the
 * first is greater (smaller); inline, unlike libm's fmax. */
static inline double rd_aces__max(double a, double b)
{
	return a > b ? a : b;
}

static inline double rd_aces__min(double a, double b)
{
	return a < b ? a : b;
}

static inline double rd_aces__clamp(double v, double lo, double hi)
{
	/* The CTL's clamp(): max(lo, min(v, hi)) */
	return rd_aces__max(lo, rd_aces__min(v, hi));
}

/* Per pixel, log10, pow10 and pow go through color_int.h's exp and log;
 * each is within a few 1e-16 (relative) of the exact function, and
 * rd_aces__pow(x, e) for |e log x| < 700 within 1e-13. Set-up uses libm's
 * log10 and pow, as a reference computation would, so that the constant
 * outputs (a tone scale's flat ends, CINEMA_BLACK) have the reference's
 * bits: black must give exactly 0 where PQ's slope is infinite. */
static inline double rd_aces__log10(double x)
{
	return rd_color__log(x) * (1.0 / M_LN10);
}

static inline double rd_aces__pow10(double x)
{
	return rd_color__exp(x * M_LN10);
}

/* x^e for x > 0 */
static inline double rd_aces__pow(double x, double e)
{
	return rd_color__exp(e * rd_color__log(x));
}

/* calc_sat_adjust_matrix (Utilities_Color) in column form:
 * M = (1 - sat) [Y; Y; Y] + sat I with the AP1 luminance row Y. */
static void rd_aces__sat_matrix(double sat, const double y[3], double m[3][3])
{
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			m[i][j] = (1.0 - sat) * y[j] + (i == j ? sat : 0.0);
}

/* CTL interpolate1D on a two-row table: linear, held at both ends. */
static double rd_aces__interp2(double x0, double y0, double x1, double y1, double x)
{
	double s;

	if (x <= x0)
		return y0;
	if (x >= x1)
		return y1;
	s = (x - x0) / (x1 - x0);
	return y0 * (1.0 - s) + y1 * s;
}

/* Tone scales (ACESlib.Tonescales a1.0.3, ACESlib.SSTS a1.1.0) */

/* The B-spline part of a curve in log10-log10 space: logy for
 * log_min_x < logx < log_max_x. */
static inline double rd_aces__spline_inner(const struct rd_aces_spline *s, double logx)
{
	const double *c;
	double kc, t;
	int j;

	if (logx < s->log_mid_x) {
		kc = (logx - s->log_min_x) * s->scale_low;
		c = s->coefs_low;
	} else {
		kc = (logx - s->log_mid_x) * s->scale_high;
		c = s->coefs_high;
	}
	j = (int)kc;
	if (j > s->knots - 1)
		j = s->knots - 1;
	t = kc - j;
	c += j;
	/* [t^2 t 1] . (cf . M) with the monomial-to-basis matrix
	 * M = {{0.5, -1, 0.5}, {-1, 1, 0.5}, {0.5, 0, 0}} */
	return t * t * (0.5 * c[0] - c[1] + 0.5 * c[2]) + t * (c[1] - c[0]) + 0.5 * (c[0] + c[1]);
}

/* The whole curve in log space, logx = log10(max(x, HALF_MIN)); the
 * extensions are lines of slope_low / slope_high through the end points. */
static inline double rd_aces__spline_log(const struct rd_aces_spline *s, double logx)
{
	if (!(logx > s->log_min_x))
		return logx * s->slope_low + (s->log_min_y - s->slope_low * s->log_min_x);
	if (logx >= s->log_max_x)
		return logx * s->slope_high + (s->log_max_y - s->slope_high * s->log_max_x);
	return rd_aces__spline_inner(s, logx);
}

/* The curve's output, with the flat ends as computed at set-up. */
static inline double rd_aces__spline_y(const struct rd_aces_spline *s, double logx)
{
	if (!(logx > s->log_min_x) && s->slope_low == 0)
		return s->y_low;
	if (logx >= s->log_max_x && s->slope_high == 0)
		return s->y_high;
	return rd_aces__pow10(rd_aces__spline_log(s, logx));
}

double rd_aces_spline_eval(const struct rd_aces_spline *s, double x)
{
	return pow(10.0, rd_aces__spline_log(s, log10(rd_aces__max(x, RD_ACES_HALF_MIN))));
}

static void rd_aces__spline_points(struct rd_aces_spline *s, double min_x, double min_y,
				   double mid_x, double mid_y, double max_x, double max_y)
{
	s->log_min_x = log10(min_x);
	s->log_mid_x = log10(mid_x);
	s->log_max_x = log10(max_x);
	s->log_min_y = log10(min_y);
	s->log_mid_y = log10(mid_y);
	s->log_max_y = log10(max_y);
	/* knot_coord = (N - 1) (logx - lo) / (hi - lo), as one multiply */
	s->scale_low = (s->knots - 1) / (s->log_mid_x - s->log_min_x);
	s->scale_high = (s->knots - 1) / (s->log_max_x - s->log_mid_x);
	/* pow10(log10(y)) of the CTL's extensions at slope 0 */
	s->y_low = pow(10.0, s->log_min_y);
	s->y_high = pow(10.0, s->log_max_y);
}

void rd_aces_spline_rrt(struct rd_aces_spline *s)
{
	/* RRT_PARAMS */
	static const double lo[6] = {-4.0000000000, -4.0000000000, -3.1573765773,
				     -0.4852499958, 1.8477324706,  1.8477324706};
	static const double hi[6] = {-0.7185482425, 2.0810307172, 3.6681241237,
				     4.0000000000,  4.0000000000, 4.0000000000};

	memset(s, 0, sizeof(*s));
	s->knots = 4;
	memcpy(s->coefs_low, lo, sizeof(lo));
	memcpy(s->coefs_high, hi, sizeof(hi));
	rd_aces__spline_points(s, 0.18 * pow(2.0, -15.0), 0.0001, 0.18, 4.8,
			       0.18 * pow(2.0, 18.0), 10000.0);
	s->slope_low = 0.0;
	s->slope_high = 0.0;
}

void rd_aces_spline_odt48(struct rd_aces_spline *s)
{
	/* ODT_48nits */
	static const double lo[10] = {-1.6989700043, -1.6989700043, -1.4779000000, -1.2291000000,
				      -0.8648000000, -0.4480000000, 0.0051800000,  0.4511080334,
				      0.9113744414,  0.9113744414};
	static const double hi[10] = {0.5154386965, 0.8470437783, 1.1358000000, 1.3802000000,
				      1.5197000000, 1.5985000000, 1.6467000000, 1.6746091357,
				      1.6878733390, 1.6878733390};
	struct rd_aces_spline c5;

	rd_aces_spline_rrt(&c5);
	memset(s, 0, sizeof(*s));
	s->knots = 8;
	memcpy(s->coefs_low, lo, sizeof(lo));
	memcpy(s->coefs_high, hi, sizeof(hi));
	rd_aces__spline_points(s, rd_aces_spline_eval(&c5, 0.18 * pow(2.0, -6.5)), 0.02,
			       rd_aces_spline_eval(&c5, 0.18), 4.8,
			       rd_aces_spline_eval(&c5, 0.18 * pow(2.0, 6.5)), 48.0);
	s->slope_low = 0.0;
	s->slope_high = 0.04;
}

/* A TsPoint of ACESlib.SSTS: ACES x, luminance y, log-log slope. */
struct rd_aces__tspoint {
	double x, y, slope;
};

static double rd_aces__log2(double x)
{
	return log(x) / log(2.0); /* the CTL's own log2 */
}

static double rd_aces__lookup_min(double min_lum)
{
	return 0.18 * pow(2.0, rd_aces__interp2(log10(RD_ACES_MIN_LUM_RRT), RD_ACES_MIN_STOP_RRT,
						log10(RD_ACES_MIN_LUM_SDR), RD_ACES_MIN_STOP_SDR,
						log10(min_lum)));
}

static double rd_aces__lookup_max(double max_lum)
{
	return 0.18 * pow(2.0, rd_aces__interp2(log10(RD_ACES_MAX_LUM_SDR), RD_ACES_MAX_STOP_SDR,
						log10(RD_ACES_MAX_LUM_RRT), RD_ACES_MAX_STOP_RRT,
						log10(max_lum)));
}

/* The two straddling coefficients of a point: the line through it with
 * its slope, half a knot either side (init_coefsLow/High). */
static void rd_aces__straddle(const struct rd_aces__tspoint *p, double knot_inc, double *before,
			      double *after)
{
	double lx = log10(p->x), ly = log10(p->y);

	*before = p->slope * (lx - 0.5 * knot_inc) + (ly - p->slope * lx);
	*after = p->slope * (lx + 0.5 * knot_inc) + (ly - p->slope * lx);
}

/* init_TsParams(min_lum, max_lum, exp_shift) */
static void rd_aces__ts_params(double min_lum, double max_lum, double exp_shift,
			       struct rd_aces_spline *s)
{
	struct rd_aces__tspoint lo = {rd_aces__lookup_min(min_lum), min_lum, 0.0};
	struct rd_aces__tspoint mid = {0.18, 4.8, 1.55};
	struct rd_aces__tspoint hi = {rd_aces__lookup_max(max_lum), max_lum, 0.0};
	double inc_low, inc_high, pct_low, pct_high;

	memset(s, 0, sizeof(*s));
	s->knots = 4;

	/* Coefficients from the unshifted points */
	inc_low = (log10(mid.x) - log10(lo.x)) / 3.0;
	rd_aces__straddle(&lo, inc_low, &s->coefs_low[0], &s->coefs_low[1]);
	rd_aces__straddle(&mid, inc_low, &s->coefs_low[3], &s->coefs_low[4]);
	pct_low = rd_aces__interp2(RD_ACES_MIN_STOP_RRT, 0.18, RD_ACES_MIN_STOP_SDR, 0.35,
				   rd_aces__log2(lo.x / 0.18));
	s->coefs_low[2] = log10(lo.y) +
			  pct_low * (log10(mid.y) - log10(lo.y));
	s->coefs_low[5] = s->coefs_low[4];

	inc_high = (log10(hi.x) - log10(mid.x)) / 3.0;
	rd_aces__straddle(&mid, inc_high, &s->coefs_high[0], &s->coefs_high[1]);
	rd_aces__straddle(&hi, inc_high, &s->coefs_high[3], &s->coefs_high[4]);
	pct_high = rd_aces__interp2(RD_ACES_MAX_STOP_SDR, 0.89, RD_ACES_MAX_STOP_RRT, 0.90,
				    rd_aces__log2(hi.x / 0.18));
	s->coefs_high[2] = log10(mid.y) +
			   pct_high * (log10(hi.y) - log10(mid.y));
	s->coefs_high[5] = s->coefs_high[4];

	/* Then the points' x shifted by exp_shift stops (SSTS shift()) */
	rd_aces__spline_points(s, pow(2.0, rd_aces__log2(lo.x) - exp_shift), lo.y,
			       pow(2.0, rd_aces__log2(mid.x) - exp_shift), mid.y,
			       pow(2.0, rd_aces__log2(hi.x) - exp_shift), hi.y);
	s->slope_low = lo.slope;
	s->slope_high = hi.slope;
	s->exp_shift = exp_shift;
}

/* inv_ssts: the ACES value that the curve maps to luminance y. */
static double rd_aces__ts_inverse(const struct rd_aces_spline *s, double y)
{
	const double *cf;
	double logy = log10(rd_aces__max(y, 1e-10)), inc, knot[4], a, b, c, d, t, base;
	int j, low;

	if (logy <= s->log_min_y)
		return pow(10.0, s->log_min_x);
	if (logy >= s->log_max_y)
		return pow(10.0, s->log_max_x);
	low = logy <= s->log_mid_y;
	cf = low ? s->coefs_low : s->coefs_high;
	base = low ? s->log_min_x : s->log_mid_x;
	inc = low ? (s->log_mid_x - s->log_min_x) / 3.0 : (s->log_max_x - s->log_mid_x) / 3.0;
	for (int i = 0; i < 4; i++)
		knot[i] = (cf[i] + cf[i + 1]) / 2.0;
	/* The knot interval holding logy (the CTL's if-chain; its high half
	 * takes the first interval closed at both ends). */
	for (j = 0; j < 2; j++)
		if (logy <= knot[j + 1])
			break;
	cf += j;
	a = 0.5 * cf[0] - cf[1] + 0.5 * cf[2];
	b = cf[1] - cf[0];
	c = 0.5 * (cf[0] + cf[1]) - logy;
	d = sqrt(b * b - 4.0 * a * c);
	t = (2.0 * c) / (-d - b);
	return pow(10.0, base + (t + j) * inc);
}

int rd_aces_spline_ssts(double y_min, double y_mid, double y_max, struct rd_aces_spline *s)
{
	struct rd_aces_spline def;
	double shift;

	if (!(y_min > 0 && y_min <= RD_ACES_MIN_LUM_SDR && y_max >= RD_ACES_MAX_LUM_SDR &&
	      y_max <= RD_ACES_MAX_LUM_RRT && y_mid > y_min && y_mid < y_max))
		return -1;
	/* outputTransform: expShift = log2(inv_ssts(Y_MID, default)) - log2(0.18) */
	rd_aces__ts_params(y_min, y_max, 0.0, &def);
	shift = rd_aces__log2(rd_aces__ts_inverse(&def, y_mid)) - rd_aces__log2(0.18);
	rd_aces__ts_params(y_min, y_max, shift, s);
	return 0;
}

/* RRT (rrt/RRT.ctl a1.0.3, rrt_sweeteners of ACESlib.RRT_Common) */

/* sigmoid_shaper: 0..1 over -2..2 */
static double rd_aces__sigmoid(double x)
{
	double t = rd_aces__max(1.0 - fabs(x / 2.0), 0.0);
	double sign = x < 0 ? -1.0 : x > 0 ? 1.0 : 0.0;

	return (1.0 + sign * (1.0 - t * t)) / 2.0;
}

/* glow_fwd */
static double rd_aces__glow(double yc, double gain, double mid)
{
	if (yc <= 2.0 / 3.0 * mid)
		return gain;
	if (yc >= 2.0 * mid)
		return 0.0;
	return gain * (mid / yc - 1.0 / 2.0);
}

/* rgb_2_hue, center_hue and cubic_basis_shaper for the red modifier. */
static double rd_aces__red_weight(double r, double g, double b)
{
	const double w = RD_ACES_RED_WIDTH;
	double hue, kc, t, y;

	/* Equal channels: the CTL's hue is NaN and the shaper gives 0. A hue
	 * of 90 degrees or more (2r - g - b <= 0), or past atan(2.5) = 68.2
	 * (outside the 67.5-degree half width), gives 0 as well, without
	 * the atan2. */
	if (r == g && g == b)
		return 0.0;
	if (!(2.0 * r - g - b > 0) || fabs(sqrt(3.0) * (g - b)) >= 2.5 * (2.0 * r - g - b))
		return 0.0;
	hue = (180.0 / M_PI) * atan2(sqrt(3.0) * (g - b), 2.0 * r - g - b);
	if (hue < 0.0)
		hue += 360.0;
	hue -= RD_ACES_RED_HUE;
	if (hue < -180.0)
		hue += 360.0;
	else if (hue > 180.0)
		hue -= 360.0;
	if (!(hue > -w / 2.0 && hue < w / 2.0))
		return 0.0;
	/* The uniform cubic B-spline over knots -w/2, -w/4, 0, w/4, w/2 */
	kc = (hue + w / 2.0) * 4.0 / w;
	t = kc - (int)kc;
	switch ((int)kc) {
	case 0: y = t * t * t / 6.0; break;
	case 1: y = (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0; break;
	case 2: y = (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0; break;
	case 3: y = (-t * t * t + 3.0 * t * t - 3.0 * t + 1.0) / 6.0; break;
	default: y = 0.0; break;
	}
	return y * 3.0 / 2.0;
}

/* ACES (AP0) -> the RRT's AP1 values before its tone scale. */
static void rd_aces__sweeteners(const struct rd_aces *a, const double in[3], double out[3])
{
	double r = in[0], g = in[1], b = in[2], mx, mn, sat, chroma2, yc, glow;

	/* Glow module (rgb_2_saturation, rgb_2_yc with radius weight 1.75).
	 * The chroma term is a sum of squares; it is taken at 0 when rounding
	 * makes it negative, where the CTL's sqrt would give NaN. */
	mx = rd_aces__max(r, rd_aces__max(g, b));
	mn = rd_aces__min(r, rd_aces__min(g, b));
	sat = (rd_aces__max(mx, RD_ACES_TINY) - rd_aces__max(mn, RD_ACES_TINY)) / rd_aces__max(mx, 1e-2);
	chroma2 = b * (b - g) + g * (g - r) + r * (r - b);
	yc = (b + g + r + 1.75 * sqrt(chroma2 > 0 ? chroma2 : 0.0)) / 3.0;
	glow = 1.0 + rd_aces__glow(yc, RD_ACES_GLOW_GAIN * rd_aces__sigmoid((sat - 0.4) / 0.2),
				   RD_ACES_GLOW_MID);
	r *= glow;
	g *= glow;
	b *= glow;

	/* Red modifier, with the pre-glow saturation as in the CTL */
	r += rd_aces__red_weight(r, g, b) * sat * (RD_ACES_RED_PIVOT - r) * (1.0 - RD_ACES_RED_SCALE);

	/* ACES -> AP1: clamp first so saturated negatives stay negative */
	{
		double v[3] = {rd_aces__max(r, 0.0), rd_aces__max(g, 0.0), rd_aces__max(b, 0.0)}, p[3];

		rd_aces__apply3(a->ap0_ap1, v, p);
		for (int c = 0; c < 3; c++)
			p[c] = rd_aces__clamp(p[c], 0.0, RD_ACES_HALF_MAX);
		/* Global desaturation */
		rd_aces__apply3(a->rrt_sat, p, out);
	}
}

/* Output transforms
 *
 * One pixel is a long chain of dependent steps (up to eight exp/log in a
 * row), too long for the CPU to overlap with the next pixel's. So pixels
 * go through the stages in blocks: each stage is a loop of independent
 * iterations over a block's pixels or its 3n values, which the CPU runs
 * side by side. rd_aces_apply is a block of one, with the same arithmetic
 * bit for bit. */
#define RD_ACES_BLOCK 16

/* moncurve_r(y, 2.4, 0.055) and bt1886_r(L, 2.4, 1, 0) of Utilities_Color */
static inline double rd_aces__moncurve_r(const struct rd_aces *a, double y)
{
	return y >= a->mon_yb ? 1.055 * rd_aces__pow(y, 1.0 / 2.4) - 0.055 : y * a->mon_rs;
}

static inline double rd_aces__bt1886_r(double l)
{
	/* Lw = 1, Lb = 0: a = 1, b = 0 */
	return l > 0 ? rd_aces__pow(l, 1.0 / 2.4) : 0.0;
}

/* ODT.Academy.{RGBmonitor,Rec709}_100nits_dim a1.0.3 between the tone
 * scale and the curve: linear code values -> display RGB in 0..1. */
static inline void rd_aces__sdr_display(const struct rd_aces *a, double v[3])
{
	double xyz[3], s, x, y, lum;

	/* darkSurround_to_dimSurround: Y^0.9811 in xyY */
	rd_aces__apply3(a->ap1_xyz, v, xyz);
	s = xyz[0] + xyz[1] + xyz[2];
	if (s == 0.0)
		s = 1e-10;
	x = xyz[0] / s;
	y = xyz[1] / s;
	lum = xyz[1] > 0 ? rd_aces__pow(xyz[1], RD_ACES_DIM_SURROUND_GAMMA) : 0.0;
	xyz[0] = x * lum / rd_aces__max(y, 1e-10);
	xyz[1] = lum;
	xyz[2] = (1.0 - x - y) * lum / rd_aces__max(y, 1e-10);

	/* XYZ -> AP1, ODT_SAT_MAT, AP1 -> XYZ, D60 -> D65 CAT, XYZ -> display
	 * (one matrix), then the clip to the display cube */
	rd_aces__apply3(a->out_m, xyz, v);
	for (int c = 0; c < 3; c++)
		v[c] = rd_aces__clamp(v[c], 0.0, 1.0);
	if (a->remap) {
		rd_aces__apply3(a->remap_m, v, v);
		for (int c = 0; c < 3; c++)
			v[c] = rd_aces__clamp(v[c], 0.0, 1.0);
	}
}

/* The RRT's AP1 values of n pixels -> SDR display signals, in place. */
static void rd_aces__sdr(const struct rd_aces *a, double (*v)[3], int n)
{
	double *p = &v[0][0];

	/* RRT tone scale, then the 48-nit ODT tone scale and Y_2_linCV. The
	 * OCES round trip between them (AP1 -> AP0 -> AP1) is the identity,
	 * and the C5 output is at least 1e-4 > HALF_MIN, so the C9 takes its
	 * log as is. */
	for (int k = 0; k < 3 * n; k++) {
		double ly = rd_aces__spline_log(&a->rrt,
						rd_aces__log10(rd_aces__max(p[k], RD_ACES_HALF_MIN)));
		double yv = rd_aces__spline_y(&a->odt, ly);

		p[k] = (yv - a->cinema_black) / (RD_ACES_CINEMA_WHITE - a->cinema_black);
	}
	for (int i = 0; i < n; i++)
		rd_aces__sdr_display(a, v[i]);
	if (a->display == RD_DISPLAY_SDR_SRGB)
		for (int k = 0; k < 3 * n; k++)
			p[k] = rd_aces__moncurve_r(a, p[k]);
	else
		for (int k = 0; k < 3 * n; k++)
			p[k] = rd_aces__bt1886_r(p[k]);
}

/* outputTransform between the tone scale and the curve: linear code
 * values -> display RGB (SSTS displays). */
static inline void rd_aces__ssts_display(const struct rd_aces *a, double v[3])
{
	/* limit_to_primaries: AP1 -> XYZ -> limiting RGB (no CAT), clamp 0..1 */
	rd_aces__apply3(a->lim_m, v, v);
	for (int c = 0; c < 3; c++)
		v[c] = rd_aces__clamp(v[c], 0.0, 1.0);
	/* -> XYZ, D60_2_D65_CAT, XYZ -> display RGB */
	rd_aces__apply3(a->out_m, v, v);
	if (a->linear) {
		/* scRGB: out_m already took cd/m^2 / 80; nothing is clamped */
		if (a->remap)
			rd_aces__apply3(a->remap_m, v, v);
		return;
	}
	for (int c = 0; c < 3; c++)
		v[c] = rd_aces__max(v[c], 0.0);
	if (a->remap) {
		rd_aces__apply3(a->remap_m, v, v);
		for (int c = 0; c < 3; c++)
			v[c] = rd_aces__max(v[c], 0.0);
	}
}

/* outputTransform of ACESlib.OutputTransforms a1.1.0 with EOTF 0 (PQ),
 * SURROUND 0 (dark), STRETCH_BLACK, no D60 sim, full range: the RRT's AP1
 * values of n pixels -> signals, in place. */
static void rd_aces__ssts(const struct rd_aces *a, double (*v)[3], int n)
{
	double *p = &v[0][0];

	for (int k = 0; k < 3 * n; k++) {
		double yv = rd_aces__spline_y(&a->ts,
					      rd_aces__log10(rd_aces__max(p[k], RD_ACES_HALF_MIN)));

		p[k] = (yv - a->y_min) / (a->y_max - a->y_min); /* Y_2_linCV */
	}
	for (int i = 0; i < n; i++)
		rd_aces__ssts_display(a, v[i]);
	if (a->linear)
		return;
	/* Stretch black: PQ(clamp(linCV * Y_MAX, 0, inf)) */
	for (int k = 0; k < 3 * n; k++)
		p[k] = rd_color__pq_encode(rd_aces__max(p[k] * a->y_max, 0.0));
}

static double rd_aces__finite(double v)
{
	if (v != v)
		return 0.0;
	return rd_aces__clamp(v, -RD_ACES_INPUT_LIMIT, RD_ACES_INPUT_LIMIT);
}

/* Linear RGB in the set-up space -> the RRT's AP1 values before its tone
 * scale. */
static inline void rd_aces__input(const struct rd_aces *a, double r, double g, double b,
				  double pre[3])
{
	double v[3] = {rd_aces__finite(r), rd_aces__finite(g), rd_aces__finite(b)}, aces[3];

	/* Rendering space -> AP0, exposure and the blue-light LMT blend */
	rd_aces__apply3(a->in_m, v, aces);
	for (int c = 0; c < 3; c++)
		aces[c] = rd_aces__finite(aces[c]);
	rd_aces__sweeteners(a, aces, pre);
}

static void rd_aces__output(const struct rd_aces *a, double (*v)[3], int n)
{
	if (a->ssts)
		rd_aces__ssts(a, v, n);
	else
		rd_aces__sdr(a, v, n);
}

void rd_aces_apply(const struct rd_aces *a, const double in[3], double out[3])
{
	double v[1][3];

	rd_aces__input(a, in[0], in[1], in[2], v[0]);
	rd_aces__output(a, v, 1);
	out[0] = v[0][0];
	out[1] = v[0][1];
	out[2] = v[0][2];
}

/* --- SDR overlay over the HDR image (the published HDR post's method) --- */

double rd_aces_overlay_y_max(double y_max, double ui_nits, double alpha, double blend_pow)
{
	/* Y_MAX moves to the UI's brightness as the UI grows opaque, by
	 * 1 - (1 - alpha)^P: above the UI level (P = BlendPow) the background
	 * keeps (1 - alpha)^BlendPow of its headroom, so past alpha 0.5 a
	 * bright one cannot bleed through; below it the power is inverted
	 * (P = 1 / BlendPow), so Y_MAX' stays near the dim Y_MAX until alpha
	 * nears 1 and the background is not brightened (aces.h). */
	double p = y_max >= ui_nits ? blend_pow : 1.0 / blend_pow;
	double w = pow(rd_aces__clamp(1.0 - alpha, 0.0, 1.0), p);
	return ui_nits + (y_max - ui_nits) * w;
}

void rd_aces_apply_overlay(const struct rd_aces *a, const double in[3], const double ui[4],
			   const struct rd_aces_overlay *o, double out[3])
{
	double alpha = rd_aces__clamp(ui[3], 0.0, 1.0);

	if (!(alpha > 0)) {
		rd_aces_apply(a, in, out);
		return;
	}
	if (!a->ssts) {
		/* SDR: the UI is SDR already; blend the display signals */
		double ui_sig[3];
		rd_aces_apply(a, in, out);
		for (int c = 0; c < 3; c++) {
			double v = rd_aces__clamp(ui[c], 0.0, 1.0);
			ui_sig[c] = a->display == RD_DISPLAY_SDR_SRGB ? rd_aces__moncurve_r(a, v)
								      : rd_aces__bt1886_r(v);
			out[c] = (1.0 - alpha) * out[c] + alpha * ui_sig[c];
		}
		return;
	}

	/* HDR: blend in AP1 at the tone scale's normalised step (Y_2_linCV),
	 * where 1 is the display's white, then map to display light with the
	 * interpolated Y_MAX. Y_MIN enters only through Y_2_linCV (the tone
	 * scale's black, Y_MIN, is step 0): with stretch black (every HDR
	 * preset here) light = step * Y_MAX', so black is 0 cd/m^2 whatever
	 * Y_MIN, and over a black background a pixel is the UI's own light,
	 * alpha Y_MAX' times its colour. The post's "Y_MIN as a value in XYZ"
	 * is the term stretch black sets to 0; none is added here. */
	double v[3], ap1[3];
	rd_aces__input(a, in[0], in[1], in[2], v);
	for (int c = 0; c < 3; c++) {
		double yv = rd_aces__spline_y(&a->ts, rd_aces__log10(rd_aces__max(v[c], RD_ACES_HALF_MIN)));
		v[c] = (yv - a->y_min) / (a->y_max - a->y_min);
	}
	double lin[3] = {rd_aces__clamp(ui[0], 0.0, 1.0), rd_aces__clamp(ui[1], 0.0, 1.0),
			 rd_aces__clamp(ui[2], 0.0, 1.0)};
	rd_aces__apply3(o->rec709_to_ap1, lin, ap1);
	for (int c = 0; c < 3; c++)
		v[c] = (1.0 - alpha) * v[c] + alpha * ap1[c];
	double y_max = rd_aces_overlay_y_max(a->y_max, o->ui_nits, alpha, o->blend_pow);
	rd_aces__apply3(a->lim_m, v, v);
	for (int c = 0; c < 3; c++)
		v[c] = rd_aces__clamp(v[c], 0.0, 1.0);
	rd_aces__apply3(a->out_m, v, v);
	for (int c = 0; c < 3; c++) {
		if (a->linear) /* scRGB: out_m gave 80-nit units at the preset's Y_MAX */
			out[c] = v[c] * y_max / a->y_max;
		else /* stretch black: linCV * Y_MAX, clamped at 0 */
			out[c] = rd_color__pq_encode(rd_aces__max(v[c], 0.0) * y_max);
	}
}

enum rd_status rd_aces_overlay_init(struct rd_aces_overlay *o, double ui_nits, double blend_pow,
				    struct rd_error *err)
{
	float m[3][3];
	if (!(ui_nits >= 80 && ui_nits <= 300))
		return rd_error_set(err, RD_ERR_INPUT, "overlay brightness %g cd/m^2 is outside 80..300",
				    ui_nits);
	if (!(blend_pow >= 1 && blend_pow <= 16))
		return rd_error_set(err, RD_ERR_INPUT, "overlay blend power %g is outside 1..16",
				    blend_pow);
	o->ui_nits = ui_nits;
	o->blend_pow = blend_pow;
	rd_color_matrix_space(RD_SPACE_REC709, RD_SPACE_ACESCG, m);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			o->rec709_to_ap1[i][j] = m[i][j];
	return RD_OK;
}

/* Set-up */

static int rd_aces__same_primaries(const struct rd_primaries *a, const struct rd_primaries *b)
{
	return a->rx == b->rx && a->ry == b->ry && a->gx == b->gx && a->gy == b->gy &&
	       a->bx == b->bx && a->by == b->by && a->wx == b->wx && a->wy == b->wy;
}

static void rd_aces__mul3(const double a[3][3], const double b[3][3], double out[3][3])
{
	rd_color__mat3_mul(a, b, out);
}

enum rd_status rd_aces_init(struct rd_aces *a, enum rd_color_space from,
			    const struct rd_display_params *p, struct rd_error *err)
{
	const struct rd_primaries *src = rd_color_space_primaries(from);
	const struct rd_primaries *ap0 = rd_color_space_primaries(RD_SPACE_AP0);
	const struct rd_primaries *ap1 = rd_color_space_primaries(RD_SPACE_ACESCG);
	const struct rd_primaries *disp, *lim;
	double m[3][3], blend[3][3], cat[3][3], xyz_disp[3][3], npm[3][3], t[3][3], sat[3][3];

	if (!src)
		return rd_error_set(err, RD_ERR_INPUT, "unknown rendering space %d", (int)from);
	disp = rd_display_primaries(p->display);
	if (!disp)
		return rd_error_set(err, RD_ERR_INPUT, "unknown display %d", (int)p->display);
	if (!(isfinite(p->exposure) && p->exposure >= 0))
		return rd_error_set(err, RD_ERR_INPUT, "exposure: %g is not a finite scale >= 0",
				    p->exposure);
	if (!(p->blue_fix >= 0 && p->blue_fix <= 1))
		return rd_error_set(err, RD_ERR_INPUT, "blue_fix: %g is outside 0..1", p->blue_fix);
	memset(a, 0, sizeof(*a));
	a->display = p->display;
	a->ssts = rd_display_is_ssts(p->display);
	a->linear = p->display == RD_DISPLAY_SCRGB;

	/* Input: rendering space -> AP0 (Bradford where the whites differ),
	 * times the exposure, then (1 - F) I + F LMT */
	if (rd_color_matrix(src, ap0, m))
		return rd_error_set(err, RD_ERR_RUNTIME, "rendering space matrix failed");
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			blend[i][j] = (1.0 - p->blue_fix) * (i == j) + p->blue_fix * rd_aces__blue_fix[i][j];
	rd_aces__mul3(blend, m, a->in_m);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			a->in_m[i][j] *= p->exposure;

	/* RRT: AP0_2_AP1_MAT (same white, no CAT) and RRT_SAT_MAT */
	if (rd_color_matrix(ap0, ap1, a->ap0_ap1) || rd_color_npm(ap1, a->ap1_xyz))
		return rd_error_set(err, RD_ERR_RUNTIME, "AP0/AP1 matrices failed");
	rd_aces__sat_matrix(RD_ACES_RRT_SAT_FACTOR, a->ap1_xyz[1], a->rrt_sat);

	/* D60_2_D65_CAT = calculate_cat_matrix(AP0.white, REC709_PRI.white):
	 * every display here has a D65 white, so the CTL applies it */
	rd_color_bradford(ap0->wx, ap0->wy, 0.3127, 0.3290, cat);

	if (!a->ssts) {
		/* SDR ODT: XYZ (after the dim surround) -> AP1 -> ODT_SAT_MAT
		 * -> XYZ -> CAT -> display RGB */
		double xyz_ap1[3][3];

		rd_aces_spline_rrt(&a->rrt);
		rd_aces_spline_odt48(&a->odt);
		/* pow10(log10(0.02)): the C9 curve's y_low, bit for bit */
		a->cinema_black = pow(10.0, log10(0.02));
		if (rd_color_npm(disp, npm) || rd_color__mat3_invert(npm, xyz_disp) ||
		    rd_color__mat3_invert(a->ap1_xyz, xyz_ap1))
			return rd_error_set(err, RD_ERR_RUNTIME, "display matrix failed");
		rd_aces__sat_matrix(RD_ACES_ODT_SAT_FACTOR, a->ap1_xyz[1], sat);
		rd_aces__mul3(sat, xyz_ap1, t);
		rd_aces__mul3(a->ap1_xyz, t, t);
		rd_aces__mul3(cat, t, t);
		rd_aces__mul3(xyz_disp, t, a->out_m);
		/* moncurve_r's break and linear slope for gamma 2.4, offset 0.055 */
		a->mon_yb = pow(0.055 * 2.4 / ((2.4 - 1.0) * (1.0 + 0.055)), 2.4);
		a->mon_rs = pow((2.4 - 1.0) / 0.055, 2.4 - 1.0) * pow((1.0 + 0.055) / 2.4, 2.4);
	} else {
		/* RRTODT: LIMITING_PRI = DISPLAY_PRI in every preset; scRGB is
		 * the Rec.2020 transform shown on Rec.709 primaries */
		double lim_npm[3][3], xyz_lim[3][3];

		if (rd_aces_spline_ssts(p->y_min, p->y_mid, p->y_max, &a->ts))
			return rd_error_set(err, RD_ERR_INPUT,
					    "Y_MIN/Y_MID/Y_MAX %g/%g/%g: need 0 < Y_MIN <= 0.02, "
					    "48 <= Y_MAX <= 10000 and Y_MIN < Y_MID < Y_MAX",
					    p->y_min, p->y_mid, p->y_max);
		a->y_min = p->y_min;
		a->y_max = p->y_max;
		lim = a->linear ? rd_color_space_primaries(RD_SPACE_REC2020) : disp;
		if (rd_color_npm(lim, lim_npm) || rd_color__mat3_invert(lim_npm, xyz_lim) ||
		    rd_color_npm(disp, npm) || rd_color__mat3_invert(npm, xyz_disp))
			return rd_error_set(err, RD_ERR_RUNTIME, "display matrix failed");
		rd_aces__mul3(xyz_lim, a->ap1_xyz, a->lim_m);
		rd_aces__mul3(cat, lim_npm, t);
		rd_aces__mul3(xyz_disp, t, a->out_m);
		if (a->linear)
			for (int i = 0; i < 3; i++)
				for (int j = 0; j < 3; j++)
					a->out_m[i][j] *= p->y_max / 80.0;
	}

	/* Remap to the panel: linear display RGB -> panel RGB with Bradford
	 * from the display's white to the panel's; skipped when equal */
	if (p->remap && !rd_aces__same_primaries(disp, &p->remap_to)) {
		if (rd_color_matrix(disp, &p->remap_to, a->remap_m))
			return rd_error_set(err, RD_ERR_INPUT,
					    "display primaries: degenerate (collinear primaries, or a "
					    "white that is not inside them)");
		a->remap = 1;
	}
	return RD_OK;
}

enum rd_status rd_aces_output(const double in[3], enum rd_color_space from,
			      const struct rd_display_params *p, double out[3], struct rd_error *err)
{
	struct rd_aces a;
	enum rd_status st = rd_aces_init(&a, from, p, err);

	if (st)
		return st;
	rd_aces_apply(&a, in, out);
	return RD_OK;
}

enum rd_status rd_aces_image(const struct rd_aces *a, const struct rd_image_view *in,
			     struct rd_image_view *out, struct rd_error *err)
{
	if (in->format != RD_PIXEL_RGB32F || out->format != RD_PIXEL_RGB32F)
		return rd_error_set(err, RD_ERR_INPUT, "aces image: views must be RGB32F");
	if (in->width != out->width || in->height != out->height || in->width < 0 ||
	    in->height < 0)
		return rd_error_set(err, RD_ERR_INPUT, "aces image: sizes differ (%dx%d, %dx%d)",
				    in->width, in->height, out->width, out->height);
	if (in->height > 0 && in->width > 0 &&
	    (!in->data || !out->data || in->stride < (size_t)in->width * 12 ||
	     out->stride < (size_t)out->width * 12))
		return rd_error_set(err, RD_ERR_INPUT, "aces image: bad data or stride");

	for (int y = 0; y < in->height; y++) {
		const float *src = (const float *)(const void *)((const char *)in->data +
								 (size_t)y * in->stride);
		float *dst = (float *)(void *)((char *)out->data + (size_t)y * out->stride);

		for (int x0 = 0; x0 < in->width; x0 += RD_ACES_BLOCK) {
			double v[RD_ACES_BLOCK][3];
			int n = in->width - x0 < RD_ACES_BLOCK ? in->width - x0 : RD_ACES_BLOCK;
			const float *s = src + 3 * x0;

			for (int i = 0; i < n; i++)
				rd_aces__input(a, s[3 * i], s[3 * i + 1], s[3 * i + 2], v[i]);
			rd_aces__output(a, v, n);
			for (int i = 0; i < n; i++)
				for (int c = 0; c < 3; c++)
					dst[3 * (x0 + i) + c] = (float)v[i][c];
		}
	}
	return RD_OK;
}
