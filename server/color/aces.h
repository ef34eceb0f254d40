/* ACES 1.x display transforms: rendering space -> AP0 -> blue-light LMT ->
 * RRT -> ODT (SDR sRGB / Rec.709, HDR10 and P3-D65 PQ through the
 * single-stage tone scale, scRGB) -> optional remap to custom display
 * primaries, plus ST 2084 (PQ). color/ — pure functions in double precision
 * following the aces-dev CTL; protocol/color.md describes each step. */
#ifndef RD_COLOR_ACES_H
#define RD_COLOR_ACES_H

#include "core/colorspace.h"
#include "core/err.h"
#include "core/image.h"

/* Displays (output transforms). */
enum rd_display {
	/* "sdr-srgb": ODT.Academy.RGBmonitor_100nits_dim (a1.0.3), Rec.709
	 * primaries, the IEC 61966-2-1 curve as moncurve_r(2.4, 0.055) */
	RD_DISPLAY_SDR_SRGB,
	/* "sdr-rec709": ODT.Academy.Rec709_100nits_dim (a1.0.3), BT.1886
	 * (gamma 2.4, Lw 1, Lb 0), full range */
	RD_DISPLAY_SDR_REC709,
	/* "hdr10-1000" / "-2000" / "-4000": RRTODT.Academy.Rec2020_<N>nits_
	 * 15nits_ST2084 (a1.1.0): Rec.2020 limited and encoded, PQ, stretch
	 * black, dark surround */
	RD_DISPLAY_HDR10_1000,
	RD_DISPLAY_HDR10_2000,
	RD_DISPLAY_HDR10_4000,
	/* "p3d65-pq-1000": RRTODT.Academy.P3D65_1000nits_15nits_ST2084 */
	RD_DISPLAY_P3D65_PQ_1000,
	/* "scrgb": the hdr10-1000 transform's display light in cd/m^2 after
	 * its Rec.2020 limiting and D60->D65 CAT, as linear Rec.709 with
	 * 1.0 = 80 cd/m^2; no clamp, so negatives and values > 1 are kept */
	RD_DISPLAY_SCRGB,
	RD_DISPLAY_COUNT
};

/* The canonical name ("sdr-srgb", ..., "scrgb"), or NULL outside the enum.
 * Static storage. */
const char *rd_display_name(enum rd_display d);

/* Parses a display name (case-insensitive). Returns 0 and sets *out, or -1
 * (leaving *out alone) for NULL or an unknown name. */
int rd_display_parse(const char *name, enum rd_display *out);

/* 1 for the displays rendered through the single-stage tone scale (the
 * HDR10 ones, P3-D65 PQ and scRGB), where Y_MIN/Y_MID/Y_MAX apply; else 0. */
int rd_display_is_ssts(enum rd_display d);

/* The display's encoding primaries and white (static storage), or NULL
 * outside the enum: Rec.709 for sdr-* and scrgb, Rec.2020 for hdr10-*,
 * P3-D65 for p3d65-pq-1000. */
const struct rd_primaries *rd_display_primaries(enum rd_display d);

/* What a caller chooses for one output transform. */
struct rd_display_params {
	enum rd_display display;
	double exposure;  /* linear scale on the input (2^stops), >= 0 */
	double blue_fix;  /* 0..1: blend of the input with its blue-light
			   * artifact fix LMT image, in AP0 */
	int remap;        /* nonzero: remap the display signal to remap_to */
	struct rd_primaries remap_to; /* the panel's primaries and white */
	/* cd/m^2, for rd_display_is_ssts() displays only (ignored by the SDR
	 * ones): 0 < y_min <= 0.02, 48 <= y_max <= 10000, y_min < y_mid <
	 * y_max (the range of the CTL's lookup tables, where the curve is
	 * monotonic) */
	double y_min, y_mid, y_max;
};

/* Fills *p with the display's defaults: exposure 1, no blue fix, no remap,
 * and Y_MIN 0.0001, Y_MID 15, Y_MAX 1000/2000/4000 (scRGB: those of
 * hdr10-1000; SDR: the same values, unused). */
void rd_display_params_default(enum rd_display d, struct rd_display_params *p);

/* A segmented quadratic B-spline tone scale in log10-log10 space
 * (ACESlib.Tonescales segmented_spline_c5/c9, ACESlib.SSTS ssts). */
struct rd_aces_spline {
	int knots;                       /* per half: 4 (C5, SSTS) or 8 (C9) */
	double coefs_low[10], coefs_high[10];
	double log_min_x, log_mid_x, log_max_x; /* log10 of the points' x */
	double log_min_y, log_mid_y, log_max_y; /* log10 of their y */
	double slope_low, slope_high;    /* log-log slopes outside */
	double scale_low, scale_high;    /* knots - 1 over each half's width */
	double y_low, y_high;            /* the outputs below and above, when
					  * the slopes are 0 */
	double exp_shift;                /* SSTS: the Y_MID shift in stops */
};

/* RRT_PARAMS (C5, ACESlib.Tonescales a1.0.3). */
void rd_aces_spline_rrt(struct rd_aces_spline *s);
/* ODT_48nits (C9), with its points computed through the C5 curve. */
void rd_aces_spline_odt48(struct rd_aces_spline *s);
/* The single-stage tone scale: init_TsParams(y_min, y_max) and the
 * expShift that maps ACES 0.18 to y_mid (ACESlib.OutputTransforms
 * a1.1.0). Returns 0, or -1 with *s untouched when the values break the
 * rule of struct rd_display_params. */
int rd_aces_spline_ssts(double y_min, double y_mid, double y_max,
			struct rd_aces_spline *s);
/* The tone scale at x (negatives and 0 count as HALF_MIN), in cd/m^2 for
 * the ODT curves and OCES for the RRT one. */
double rd_aces_spline_eval(const struct rd_aces_spline *s, double x);

/* A prepared output transform: every matrix and curve parameter that the
 * per-pixel work needs. A plain value (no allocation, nothing to release);
 * read-only after rd_aces_init, so any number of threads may share one.
 * The fields are private to aces.c. */
struct rd_aces {
	enum rd_display display;
	int ssts;                  /* the RRTODT path; else RRT + SDR ODT */
	int linear;                /* scRGB: no clamp, no curve */
	int remap;
	double in_m[3][3];         /* rendering space -> AP0, with the exposure
				    * and the LMT blend folded in */
	double ap0_ap1[3][3], rrt_sat[3][3], ap1_xyz[3][3];
	struct rd_aces_spline rrt, odt, ts;
	double y_min, y_max;
	double lim_m[3][3];        /* SSTS: AP1 -> limiting RGB */
	double out_m[3][3];        /* SDR: XYZ -> display RGB, SSTS: limiting
				    * RGB -> display RGB (scRGB: in 80 nit) */
	double remap_m[3][3];      /* linear display RGB -> panel RGB */
	double cinema_black;       /* ODT_Common CINEMA_BLACK */
	double mon_yb, mon_rs;     /* moncurve_r(2.4, 0.055) break and slope */
};

/* Prepares the transform from linear RGB in rendering space `from` to the
 * display of *p. Returns RD_OK, or RD_ERR_INPUT with a message in err (may
 * be NULL) naming the bad field: unknown space or display, exposure not
 * finite or < 0, blue_fix outside 0..1, degenerate remap primaries, bad
 * Y_MIN/Y_MID/Y_MAX. Thread-safe. */
enum rd_status rd_aces_init(struct rd_aces *a, enum rd_color_space from,
			    const struct rd_display_params *p,
			    struct rd_error *err);

/* One colour: linear RGB in the `from` space of rd_aces_init -> the display
 * signal (PQ / sRGB / BT.1886 code values in 0..1, unquantised; scRGB:
 * linear). in and out may alias. NaN inputs count as 0 and infinities as
 * +-1e100, so the output is always finite. */
void rd_aces_apply(const struct rd_aces *a, const double in[3], double out[3]);

/* An SDR overlay (a UI in 8-bit Rec.709 sRGB) composited into the output,
 * as the published HDR post does it. On HDR displays (and scRGB) the UI,
 * converted to AP1, is blended by alpha with the image at the tone scale's
 * normalised step (Y_2_linCV: 1 = the display's white), then the normalised
 * values become display light with Y_MAX replaced by
 *
 *   Y_MAX' = UI + (Y_MAX - UI) (1 - alpha)^P,
 *   P = BlendPow where Y_MAX >= UI, 1 / BlendPow where Y_MAX < UI,
 *
 * i.e. Y_MAX moves toward the UI brightness by 1 - (1 - alpha)^P, not by
 * alpha^P. The post's formula was an image and is lost; its text says that
 * BlendPow 5 "avoids bleeding through from a bright background with UI
 * alpha > 0.5", which this form does (the background keeps (1 - alpha)^5
 * of its headroom above the UI level: at alpha 0.6, 1000 -> 89 cd/m^2)
 * and an interpolation by alpha^5 does not (1000 -> 928), and that the
 * power is inverted where Y_MAX is below the UI brightness: with 1/5,
 * Y_MAX' stays near the dim Y_MAX until the UI is nearly opaque, so the
 * background is not brightened (tests/unit/color/test_overlay.c).
 * Y_MIN: the post adds Y_MIN back "as a value in XYZ"; with stretch black
 * (every HDR preset here) display black is 0 cd/m^2 whatever Y_MIN, so
 * Y_MIN enters only through Y_2_linCV and over a black background a pixel
 * is the UI's own light, alpha Y_MAX' times its colour, with no Y_MIN
 * added. On SDR displays the UI is blended with the display signal. */
struct rd_aces_overlay {
	double ui_nits;   /* the UI's white, 80..300 cd/m^2 */
	double blend_pow; /* BlendPow, 1..16 (the post's default: 5) */
	double rec709_to_ap1[3][3];
};

enum rd_status rd_aces_overlay_init(struct rd_aces_overlay *o, double ui_nits, double blend_pow,
				    struct rd_error *err);
/* Y_MAX' for a UI alpha (see above). */
double rd_aces_overlay_y_max(double y_max, double ui_nits, double alpha, double blend_pow);
/* rd_aces_apply with the UI pixel ui (linear Rec.709 RGB in 0..1, decoded
 * from sRGB, and alpha in ui[3]) composited; alpha 0 is rd_aces_apply. The
 * remap of custom primaries is not applied to overlaid pixels. */
void rd_aces_apply_overlay(const struct rd_aces *a, const double in[3], const double ui[4],
			   const struct rd_aces_overlay *o, double out[3]);

/* rd_aces_init + rd_aces_apply for a single colour. */
enum rd_status rd_aces_output(const double in[3], enum rd_color_space from,
			      const struct rd_display_params *p, double out[3],
			      struct rd_error *err);

/* Converts a linear RGB32F view to a RGB32F view of display signals with
 * rd_aces_apply per pixel (computed in double, stored as float). The views
 * must have the same size; they may be the same view (in place: a block of
 * pixels is read before it is written) but must not overlap otherwise. To
 * split the work between threads, pass views of disjoint row ranges. Returns RD_OK, or
 * RD_ERR_INPUT (err may be NULL) for a wrong format or size. Does not
 * allocate. */
enum rd_status rd_aces_image(const struct rd_aces *a,
			     const struct rd_image_view *in,
			     struct rd_image_view *out, struct rd_error *err);

/* SMPTE ST 2084 (PQ), full range, 1.0 = 10000 cd/m^2 (constants of
 * ACESlib.Utilities_Color). Encode: cd/m^2 -> signal; NaN and negatives
 * count as 0 (so 0 gives c1^m2 = 7.31e-7, as the CTL does), no upper clamp.
 * Decode: signal -> cd/m^2; the signal is clamped to 0..1 (NaN: 0). */
double rd_pq_encode(double nits);
double rd_pq_decode(double signal);

#endif
