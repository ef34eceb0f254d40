/* The ACES display transforms (color/aces.h): published sanity values, PQ
 * reference values, the blue-light LMT, the SSTS knots against OCIO's,
 * monotonic grey ramps, extreme inputs, scRGB against the HDR10 light, the
 * remap, and two reference tables: a line-by-line CTL restatement
 * (tests/tools/aces_ctl_ref.py) and OpenColorIO 2.1.2's builtins
 * (tests/tools/aces_ocio_ref.cpp). */
#include "../test.h"

#include <stdint.h>

#include "color/aces.h"

#ifndef RD_TEST_DATA
#define RD_TEST_DATA "tests/data/"
#endif

static void params(enum rd_display d, struct rd_display_params *p)
{
	rd_display_params_default(d, p);
}

static void out_of(enum rd_color_space from, enum rd_display d, double r, double g, double b,
		   double out[3])
{
	struct rd_display_params p;
	double in[3] = {r, g, b};

	params(d, &p);
	CHECK(rd_aces_output(in, from, &p, out, NULL) == RD_OK);
}

/* shared/notes/color.md (a), "Sanity values" (OCIO 2.1.2, CTL) */
static void sanity_values_of_the_note(void)
{
	double o[3];

	/* OCIO's float results, rounded: a tolerance of 5e-8 (the CTL value
	 * in double is 0.355954275) */
	out_of(RD_SPACE_AP0, RD_DISPLAY_SDR_SRGB, 0.18, 0.18, 0.18, o);
	CHECK_NEAR(o[0], 0.35595426, 5e-8);
	CHECK_NEAR(o[0], o[1], 1e-14);
	CHECK_NEAR(o[1], o[2], 1e-14);
	out_of(RD_SPACE_AP0, RD_DISPLAY_SDR_REC709, 0.18, 0.18, 0.18, o);
	CHECK_NEAR(o[1], 0.38953012, 5e-8);
	/* ACES 0.18 -> 15 cd/m^2, less Y_MIN by the stretch black */
	for (enum rd_display d = RD_DISPLAY_HDR10_1000; d <= RD_DISPLAY_HDR10_4000; d++) {
		out_of(RD_SPACE_AP0, d, 0.18, 0.18, 0.18, o);
		CHECK_NEAR(o[2], 0.33259010, 5e-8);
	}
	out_of(RD_SPACE_AP0, RD_DISPLAY_SDR_SRGB, 1, 1, 1, o);
	CHECK_NEAR(o[0], 0.8119706, 2e-7);
	out_of(RD_SPACE_AP0, RD_DISPLAY_HDR10_1000, 1, 1, 1, o);
	CHECK_NEAR(o[0], 0.5152951, 1e-7);
	CHECK_NEAR(rd_pq_decode(o[0]), 107.44, 0.005);
	/* A very bright neutral: (976.3, 1000, 1000) cd/m^2, limited before
	 * the CAT */
	out_of(RD_SPACE_AP0, RD_DISPLAY_HDR10_1000, 1e5, 1e5, 1e5, o);
	CHECK_NEAR(rd_pq_decode(o[0]), 976.3, 0.05);
	CHECK_NEAR(rd_pq_decode(o[1]), 1000.0, 0.05);
	CHECK_NEAR(rd_pq_decode(o[2]), 1000.0, 0.05);
	/* black: 0 for SDR, PQ(0) = c1^m2 for HDR (the CTL has no offset) */
	out_of(RD_SPACE_AP0, RD_DISPLAY_SDR_REC709, 0, 0, 0, o);
	CHECK(o[0] == 0 && o[1] == 0 && o[2] == 0);
	out_of(RD_SPACE_AP0, RD_DISPLAY_HDR10_1000, 0, 0, 0, o);
	CHECK_NEAR(o[0], 7.30955903e-7, 1e-15);
}

static void pq_reference_values(void)
{
	/* colour-science test_st_2084.py, printed to 15 decimals (its 100-nit
	 * value is 4e-15 above the exact one) */
	CHECK_NEAR(rd_pq_encode(0), 7.30955903e-7, 1e-15);
	CHECK_NEAR(rd_pq_encode(100), 0.508078421517399, 1e-14);
	CHECK_NEAR(rd_pq_encode(400), 0.652578597563067, 1e-14);
	CHECK_NEAR(rd_pq_encode(10000), 1.0, 2e-15);
	/* exact values (Python decimal at 40 digits, the ST 2084 formula) */
	CHECK_NEAR(rd_pq_encode(100), 0.50807842151739485507, 5e-15);
	CHECK_NEAR(rd_pq_encode(400), 0.65257859756306465830, 5e-15);
	CHECK_NEAR(rd_pq_encode(48), 0.43640801471362164939, 5e-15);
	CHECK_NEAR(rd_pq_encode(0.0001), 0.0016671882178597944789, 5e-15);
	CHECK_NEAR(rd_pq_encode(1000), 0.75182709624704177314, 5e-15);
	/* the note's harness table (8 decimals) and BT.2408's 58 % = 203 nit */
	CHECK_NEAR(rd_pq_encode(0.01), 0.02148621, 5e-9);
	CHECK_NEAR(rd_pq_encode(1), 0.14994573, 5e-9);
	CHECK_NEAR(rd_pq_encode(203), 0.58068888, 5e-9);
	CHECK_NEAR(rd_pq_encode(4000), 0.90257239, 5e-9);
	CHECK_NEAR(rd_pq_encode(92.7), 0.500490, 5e-7);
	/* NaN and negatives count as 0; decode clamps to 0..1 */
	CHECK(rd_pq_encode(-5) == rd_pq_encode(0) && rd_pq_encode(NAN) == rd_pq_encode(0));
	CHECK(rd_pq_decode(0) == 0 && rd_pq_decode(-1) == 0 && rd_pq_decode(NAN) == 0);
	CHECK_NEAR(rd_pq_decode(1), 10000, 1e-9);
	CHECK(rd_pq_decode(2) == rd_pq_decode(1));
	for (double l = 1e-4; l <= 1e4; l *= 1.37)
		CHECK_NEAR(rd_pq_decode(rd_pq_encode(l)) / l, 1.0, 1e-11);
}

/* OCIO's BuiltinTransform_tests.cpp: the LMT maps (0.5, 0.4, 0.3) to
 * (0.48625676579, 0.38454173877, 0.30002108779). The LMT is folded into
 * the prepared input matrix, so this looks at it (in_m, from AP0). */
static void blue_fix_lmt(void)
{
	struct rd_display_params p;
	struct rd_aces a;
	const double v[3] = {0.5, 0.4, 0.3}, want[3] = {0.48625676579, 0.38454173877, 0.30002108779};
	double o[3], g[3], h[3];

	params(RD_DISPLAY_SDR_SRGB, &p);
	p.blue_fix = 1;
	CHECK(rd_aces_init(&a, RD_SPACE_AP0, &p, NULL) == RD_OK);
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(a.in_m[i][0] * v[0] + a.in_m[i][1] * v[1] + a.in_m[i][2] * v[2], want[i],
			   1e-11);
	/* half strength: halfway between the input and its LMT image */
	p.blue_fix = 0.5;
	CHECK(rd_aces_init(&a, RD_SPACE_AP0, &p, NULL) == RD_OK);
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(a.in_m[i][0] * v[0] + a.in_m[i][1] * v[1] + a.in_m[i][2] * v[2],
			   0.5 * (v[i] + want[i]), 1e-11);
	/* the LMT keeps neutrals (its rows sum to 1) and changes bright blue */
	p.blue_fix = 1;
	CHECK(rd_aces_output((double[3]){0.18, 0.18, 0.18}, RD_SPACE_AP0, &p, g, NULL) == RD_OK);
	out_of(RD_SPACE_AP0, RD_DISPLAY_SDR_SRGB, 0.18, 0.18, 0.18, o);
	CHECK_NEAR(g[0], o[0], 1e-9);
	CHECK(rd_aces_output((double[3]){0.05, 0.05, 3}, RD_SPACE_REC709, &p, h, NULL) == RD_OK);
	out_of(RD_SPACE_REC709, RD_DISPLAY_SDR_SRGB, 0.05, 0.05, 3, o);
	CHECK(fabs(h[1] - o[1]) > 0.01);
}

/* OCIO 2.1.2 ACES.cpp Generate_hdr_tonecurve_ops: the SSTS as 7 control
 * points (log10 x, log10 y) with slopes; and the note's expShift table. */
static void ssts_knots_match_ocio(void)
{
	static const struct {
		double y_max, shift;
		double x[7], y[7], slope[7];
	} ref[] = {
		{1000, 1.1305323,
		 {-5.60050155, -4.09535157, -2.59020159, -1.08505161, 0.22347059, 1.53199279, 2.84051500},
		 {-4, -3.57868829, -1.82131329, 0.68124124, 2.22673503, 2.87906206, 3.0},
		 {0, 0.55982688, 1.77532247, 1.55, 0.81219728, 0.1848466, 0}},
		{2000, 1.1201789,
		 {-5.59738488, -4.09223490, -2.58708492, -1.08193494, 0.37639718, 1.83472930, 3.29306142},
		 {-4, -3.57868829, -1.82131329, 0.68124124, 2.42130131, 3.16609199, 3.30103},
		 {0, 0.55982688, 1.77532247, 1.55, 0.83637009, 0.18505799, 0}},
		{4000, 1.1123668,
		 {-5.59503319, -4.08988322, -2.58473324, -1.07958326, 0.52855878, 2.13670081, 3.74484285},
		 {-4, -3.57868829, -1.82131329, 0.68124124, 2.61625839, 3.45351273, 3.60205999},
		 {0, 0.55982688, 1.77532247, 1.55, 0.85652519, 0.18474395, 0}},
	};
	double worst = 0;

	for (size_t r = 0; r < sizeof(ref) / sizeof(ref[0]); r++) {
		struct rd_aces_spline s;
		double inc_lo, inc_hi;

		CHECK(rd_aces_spline_ssts(0.0001, 15, ref[r].y_max, &s) == 0);
		CHECK_NEAR(s.exp_shift, ref[r].shift, 1e-7);
		inc_lo = (s.log_mid_x - s.log_min_x) / 3;
		inc_hi = (s.log_max_x - s.log_mid_x) / 3;
		for (int k = 0; k < 7; k++) {
			int low = k < 3;
			const double *c = low ? &s.coefs_low[k] : &s.coefs_high[k - 3];
			double x = low ? s.log_min_x + k * inc_lo : s.log_mid_x + (k - 3) * inc_hi;
			double y = (c[0] + c[1]) / 2, slope = (c[1] - c[0]) / (low ? inc_lo : inc_hi);

			CHECK_NEAR(x, ref[r].x[k], 1e-8);
			CHECK_NEAR(y, ref[r].y[k], 1e-8);
			CHECK_NEAR(slope, ref[r].slope[k], 1e-6); /* OCIO keeps floats */
			/* and the curve passes through its knots */
			CHECK_NEAR(log10(rd_aces_spline_eval(&s, pow(10, x))), y, 1e-12);
			worst = fmax(worst, fabs(y - ref[r].y[k]));
		}
		/* ACES 0.18 lands on Y_MID */
		CHECK_NEAR(rd_aces_spline_eval(&s, 0.18), 15.0, 1e-9);
	}
	printf("  SSTS knots: max |log10 y - OCIO| %.2e\n", worst);
	/* The RRT's C5 curve in OCIO's form: x from -5.26017743 to 4.67381243 */
	{
		struct rd_aces_spline s;

		rd_aces_spline_rrt(&s);
		CHECK_NEAR(s.log_min_x, -5.26017743, 1e-8);
		CHECK_NEAR(s.log_max_x, 4.67381243, 1e-8);
		/* (its coefficients have 10 decimals) */
		CHECK_NEAR(rd_aces_spline_eval(&s, 0.18), 4.8, 1e-9);
	}
	/* Bad Y values are refused */
	{
		struct rd_aces_spline s;

		CHECK(rd_aces_spline_ssts(0, 15, 1000, &s) == -1);
		CHECK(rd_aces_spline_ssts(0.0001, 15, 20000, &s) == -1);
		CHECK(rd_aces_spline_ssts(0.0001, 2000, 1000, &s) == -1);
		CHECK(rd_aces_spline_ssts(0.0001, NAN, 1000, &s) == -1);
		CHECK(rd_aces_spline_ssts(0.5, 15, 1000, &s) == -1);
		CHECK(rd_aces_spline_ssts(0.0001, 15, 40, &s) == -1);
	}
}

/* notes (c): lin sRGB -> AP0 (Bradford) and Rec.2020 -> AP1 -> AP0 */
static void input_matrices(void)
{
	static const double srgb_ap0[3][3] = {{0.4396329819, 0.3829886982, 0.1773783199},
					      {0.0897764430, 0.8134394287, 0.0967841283},
					      {0.0175411704, 0.1115465533, 0.8709122763}};
	static const double r2020_ap1[3][3] = {{0.9748949779, 0.0195991086, 0.0055059134},
					       {0.0021795628, 0.9955354689, 0.0022849683},
					       {0.0047972397, 0.0245320166, 0.9706707437}};
	static const double ap1_ap0[3][3] = {{0.6954522414, 0.1406786965, 0.1638690622},
					     {0.0447945634, 0.8596711185, 0.0955343182},
					     {-0.0055258826, 0.0040252103, 1.0015006723}};
	struct rd_display_params p;
	struct rd_aces a;

	params(RD_DISPLAY_SDR_SRGB, &p);
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, NULL) == RD_OK);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			CHECK_NEAR(a.in_m[i][j], srgb_ap0[i][j], 1e-9);
	CHECK(rd_aces_init(&a, RD_SPACE_REC2020, &p, NULL) == RD_OK);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			double want = 0;

			for (int k = 0; k < 3; k++)
				want += ap1_ap0[i][k] * r2020_ap1[k][j];
			CHECK_NEAR(a.in_m[i][j], want, 2e-9);
		}
	/* the exposure scale is folded in */
	p.exposure = 4;
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, NULL) == RD_OK);
	CHECK_NEAR(a.in_m[1][1], 4 * srgb_ap0[1][1], 4e-9);
}

/* Display light of a signal, for the luminance check below. */
static double display_light(enum rd_display d, double v)
{
	switch (d) {
	case RD_DISPLAY_SDR_SRGB: return v <= 0.04045 ? v / 12.923210180787857 : pow((v + 0.055) / 1.055, 2.4);
	case RD_DISPLAY_SDR_REC709: return pow(v, 2.4);
	case RD_DISPLAY_SCRGB: return v;
	default: return rd_pq_decode(v);
	}
}

/* A grey ramp 1e-6 .. 1e5 in every input space: the display luminance
 * never falls. Each channel may fall only where the CTL itself makes it:
 * the HDR transforms limit to the display gamut before the D60 -> D65
 * CAT, so near peak white red dips by up to 9e-5 of signal as green and
 * blue still climb (the 1000-nit peak's (976.3, 1000, 1000) cd/m^2);
 * in scRGB's Rec.709 that is 0.2 of 12.5. */
static void grey_ramps_are_monotonic(void)
{
	double worst_dip = 0;

	for (int s = 0; s < RD_SPACE_COUNT; s++) {
		for (int d = 0; d < RD_DISPLAY_COUNT; d++) {
			const struct rd_primaries *pri = rd_display_primaries(d);
			struct rd_display_params p;
			struct rd_aces a;
			double npm[3][3], top[3] = {-INFINITY, -INFINITY, -INFINITY}, prev_y = -INFINITY;
			double dip = 0;
			int bad = 0;

			CHECK(rd_color_npm(pri, npm) == 0);
			params(d, &p);
			CHECK(rd_aces_init(&a, s, &p, NULL) == RD_OK);
			for (int i = 0; i <= 3000; i++) {
				double v = 1e-6 * pow(10, 11.0 * i / 3000), o[3], y = 0;

				rd_aces_apply(&a, (double[3]){v, v, v}, o);
				for (int c = 0; c < 3; c++) {
					top[c] = fmax(top[c], o[c]);
					dip = fmax(dip, top[c] - o[c]);
					y += npm[1][c] * display_light(d, o[c]);
				}
				if (y < prev_y - 1e-12 * fabs(prev_y))
					bad++;
				prev_y = y;
			}
			if (bad)
				printf("  %s from %s: luminance falls %d times\n", rd_display_name(d),
				       rd_color_space_name(s), bad);
			CHECK(bad == 0);
			/* scRGB: the same dip in linear Rec.709 mixes green into red */
			if (dip > (d == RD_DISPLAY_SCRGB ? 0.02 * 12.5 : 1e-4))
				printf("  %s from %s: a channel dips by %.3g\n", rd_display_name(d),
				       rd_color_space_name(s), dip);
			CHECK(dip <= (d == RD_DISPLAY_SCRGB ? 0.02 * 12.5 : 1e-4));
			if (d != RD_DISPLAY_SCRGB)
				worst_dip = fmax(worst_dip, dip);
		}
	}
	printf("  largest dip of a signal channel on a grey ramp: %.2e\n", worst_dip);
}

static void extreme_inputs_stay_finite(void)
{
	static const double in[][3] = {
		{-1, -1, -1},	  {-0.5, 0.2, 0.1}, {1e5, 1e5, 1e5},  {1e5, 0, 0},
		{0, 0, 1e5},	  {-1e5, 1e5, 0},   {1e30, -1e30, 3}, {1e300, 1e300, 1e300},
		{NAN, 0.5, 0.5}, {INFINITY, 0, 0}, {-INFINITY, 1, 1}, {1e-300, 0, 5e-324},
		{0.3, -2, 40},	  {0.18, 0.18, 0.18},
	};
	for (int s = 0; s < RD_SPACE_COUNT; s++) {
		for (int d = 0; d < RD_DISPLAY_COUNT; d++) {
			for (int f = 0; f <= 1; f++) {
				struct rd_display_params p;
				struct rd_aces a;

				params(d, &p);
				p.blue_fix = f;
				CHECK(rd_aces_init(&a, s, &p, NULL) == RD_OK);
				for (size_t i = 0; i < sizeof(in) / sizeof(in[0]); i++) {
					double o[3];

					rd_aces_apply(&a, in[i], o);
					for (int c = 0; c < 3; c++) {
						CHECK(isfinite(o[c]));
						if (d != RD_DISPLAY_SCRGB)
							CHECK(o[c] >= 0 && o[c] <= 1.0001);
						else
							CHECK(fabs(o[c]) < 200);
					}
				}
			}
		}
	}
}

/* scRGB is hdr10-1000's light: decode its PQ, Rec.2020 -> Rec.709, / 80.
 * (Only where no Rec.2020 value was clamped at 0 after the CAT.) */
static void scrgb_is_hdr10_light(void)
{
	static const double in[][3] = {
		{0.18, 0.18, 0.18}, {1, 1, 1},		{0.5, 0.3, 0.2}, {0.05, 0.3, 0.4},
		{4, 2, 1},	    {30, 30, 30},	{0.01, 0.012, 0.009}, {200, 150, 180},
	};
	double m[3][3];
	double worst = 0;

	CHECK(rd_color_matrix(rd_color_space_primaries(RD_SPACE_REC2020),
			      rd_color_space_primaries(RD_SPACE_REC709), m) == 0);
	for (size_t i = 0; i < sizeof(in) / sizeof(in[0]); i++) {
		double h[3], s[3], n[3];

		out_of(RD_SPACE_REC709, RD_DISPLAY_HDR10_1000, in[i][0], in[i][1], in[i][2], h);
		out_of(RD_SPACE_REC709, RD_DISPLAY_SCRGB, in[i][0], in[i][1], in[i][2], s);
		for (int c = 0; c < 3; c++) {
			CHECK(h[c] > 1e-3);
			n[c] = rd_pq_decode(h[c]);
		}
		for (int c = 0; c < 3; c++) {
			double want = (m[c][0] * n[0] + m[c][1] * n[1] + m[c][2] * n[2]) / 80;

			CHECK_NEAR(s[c], want, 1e-9 * fmax(1, fabs(want)));
			worst = fmax(worst, fabs(s[c] - want));
		}
	}
	printf("  scrgb vs decoded hdr10-1000: max |diff| %.2e\n", worst);
	/* 1.0 = 80 nit: ACES 1.0 grey is 107.44 nit on hdr10-1000 */
	{
		double s[3];

		out_of(RD_SPACE_AP0, RD_DISPLAY_SCRGB, 1, 1, 1, s);
		CHECK_NEAR(s[1] * 80, 107.44, 0.005);
		/* out of Rec.709 but inside Rec.2020: negatives kept */
		out_of(RD_SPACE_REC2020, RD_DISPLAY_SCRGB, 0.02, 0.6, 0.02, s);
		CHECK(s[0] < -0.1 && s[2] < 0);
	}
}

static void remap_to_panels(void)
{
	const struct rd_primaries adobe = {0.64, 0.33, 0.21, 0.71, 0.15, 0.06, 0.3127, 0.3290};
	const struct rd_primaries dci = {0.680, 0.320, 0.265, 0.690, 0.150, 0.060, 0.314, 0.351};
	static const double in[][3] = {{0.18, 0.18, 0.18}, {0.5, 0.1, 0.05}, {2, 3, 9}, {1e4, 0, 1}};

	for (int d = 0; d < RD_DISPLAY_COUNT; d++) {
		struct rd_display_params p, q;
		struct rd_aces a, b;

		params(d, &p);
		q = p;
		q.remap = 1;
		q.remap_to = *rd_display_primaries(d);
		CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, NULL) == RD_OK);
		CHECK(rd_aces_init(&b, RD_SPACE_REC709, &q, NULL) == RD_OK);
		for (size_t i = 0; i < sizeof(in) / sizeof(in[0]); i++) {
			double o1[3], o2[3];

			rd_aces_apply(&a, in[i], o1);
			rd_aces_apply(&b, in[i], o2);
			CHECK(o1[0] == o2[0] && o1[1] == o2[1] && o1[2] == o2[2]);
		}
		/* AdobeRGB: the same D65 white, so grey keeps its signal; it
		 * differs from Rec.709 in green only, so red moves */
		q.remap_to = adobe;
		CHECK(rd_aces_init(&b, RD_SPACE_REC709, &q, NULL) == RD_OK);
		{
			double o1[3], o2[3];

			rd_aces_apply(&a, in[0], o1);
			rd_aces_apply(&b, in[0], o2);
			for (int c = 0; c < 3; c++)
				CHECK_NEAR(o2[c], o1[c], 1e-9);
			rd_aces_apply(&a, in[1], o1);
			rd_aces_apply(&b, in[1], o2);
			CHECK(fabs(o2[0] - o1[0]) > 1e-3);
		}
		/* A DCI-white panel: Bradford takes display white to panel white,
		 * so grey stays neutral (R = G = B) while colours move */
		q.remap_to = dci;
		CHECK(rd_aces_init(&b, RD_SPACE_REC709, &q, NULL) == RD_OK);
		{
			double o[3], o1[3];

			rd_aces_apply(&b, in[0], o);
			CHECK_NEAR(o[0], o[1], 1e-9);
			CHECK_NEAR(o[2], o[1], 1e-9);
			rd_aces_apply(&b, in[1], o);
			rd_aces_apply(&a, in[1], o1);
			CHECK(fabs(o[0] - o1[0]) > 1e-3);
		}
	}
}

static void bad_parameters_are_refused(void)
{
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_error err;

	params(RD_DISPLAY_HDR10_1000, &p);
	p.blue_fix = 1.5;
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "blue_fix") != NULL);
	params(RD_DISPLAY_HDR10_1000, &p);
	p.exposure = NAN;
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "exposure") != NULL);
	p.exposure = -1;
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_ERR_INPUT);
	params(RD_DISPLAY_HDR10_1000, &p);
	p.y_mid = 5000;
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "Y_MID") != NULL);
	/* the SDR displays ignore the Y values */
	params(RD_DISPLAY_SDR_SRGB, &p);
	p.y_mid = 5000;
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_OK);
	params(RD_DISPLAY_SDR_SRGB, &p);
	p.remap = 1;
	p.remap_to = (struct rd_primaries){0.1, 0.1, 0.2, 0.2, 0.3, 0.3, 0.3127, 0.329};
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "primaries") != NULL);
	p.remap_to = (struct rd_primaries){0.64, 0.33, 0.3, 0.6, 0.15, 0.06, 0.9, 0.05};
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_ERR_INPUT);
	params((enum rd_display)99, &p);
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_ERR_INPUT);
	params(RD_DISPLAY_SDR_SRGB, &p);
	CHECK(rd_aces_init(&a, (enum rd_color_space)77, &p, &err) == RD_ERR_INPUT);
}

static void names(void)
{
	for (int d = 0; d < RD_DISPLAY_COUNT; d++) {
		enum rd_display e = RD_DISPLAY_COUNT;

		CHECK(rd_display_name(d) != NULL);
		CHECK(rd_display_parse(rd_display_name(d), &e) == 0 && e == (enum rd_display)d);
		CHECK(rd_display_primaries(d) != NULL);
	}
	{
		enum rd_display e = RD_DISPLAY_SCRGB;

		CHECK(rd_display_parse("HDR10-2000", &e) == 0 && e == RD_DISPLAY_HDR10_2000);
		CHECK(rd_display_parse("hdr10", &e) == -1 && e == RD_DISPLAY_HDR10_2000);
		CHECK(rd_display_parse(NULL, &e) == -1);
	}
	CHECK(rd_display_name(RD_DISPLAY_COUNT) == NULL);
	CHECK(rd_display_is_ssts(RD_DISPLAY_SCRGB) && !rd_display_is_ssts(RD_DISPLAY_SDR_REC709));
}

/* Custom Y_MIN/Y_MID/Y_MAX: the peak follows Y_MAX, grey follows Y_MID */
static void custom_luminance_range(void)
{
	struct rd_display_params p;
	double o[3];

	params(RD_DISPLAY_HDR10_1000, &p);
	p.y_max = 600;
	p.y_mid = 10;
	CHECK(rd_aces_output((double[3]){1e5, 1e5, 1e5}, RD_SPACE_AP0, &p, o, NULL) == RD_OK);
	CHECK_NEAR(rd_pq_decode(o[1]), 600, 0.05);
	CHECK(rd_aces_output((double[3]){0.18, 0.18, 0.18}, RD_SPACE_AP0, &p, o, NULL) == RD_OK);
	CHECK_NEAR(rd_pq_decode(o[1]), 10 * 600 / (600 - 0.0001) - 0.0001 * 600 / (600 - 0.0001),
		   1e-6);
}

static void image_matches_single_colours(void)
{
	enum { W = 7, H = 5, STRIDE = W * 3 + 2 };
	float in[H][STRIDE], out[H][STRIDE];
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_error err;
	uint32_t seed = 12345;

	for (int y = 0; y < H; y++)
		for (int x = 0; x < STRIDE; x++) {
			seed = seed * 1664525u + 1013904223u;
			in[y][x] = (float)((seed >> 8) * (1.0 / 16777216.0) * 8.0 - 1.0);
		}
	params(RD_DISPLAY_HDR10_2000, &p);
	CHECK(rd_aces_init(&a, RD_SPACE_ACESCG, &p, NULL) == RD_OK);
	{
		struct rd_image_view vi = {W, H, sizeof(in[0]), RD_PIXEL_RGB32F, in};
		struct rd_image_view top = {W, 2, sizeof(out[0]), RD_PIXEL_RGB32F, out};
		struct rd_image_view rest = {W, H - 2, sizeof(out[0]), RD_PIXEL_RGB32F, out[2]};
		struct rd_image_view vi_rest = {W, H - 2, sizeof(in[0]), RD_PIXEL_RGB32F, in[2]};

		/* two row ranges, as two threads would do them */
		CHECK(rd_aces_image(&a, &(struct rd_image_view){W, 2, sizeof(in[0]), RD_PIXEL_RGB32F, in},
				    &top, NULL) == RD_OK);
		CHECK(rd_aces_image(&a, &vi_rest, &rest, NULL) == RD_OK);
		for (int y = 0; y < H; y++)
			for (int x = 0; x < W; x++) {
				double v[3] = {in[y][3 * x], in[y][3 * x + 1], in[y][3 * x + 2]}, o[3];

				rd_aces_apply(&a, v, o);
				for (int c = 0; c < 3; c++)
					CHECK(out[y][3 * x + c] == (float)o[c]);
			}
		/* in place gives the same */
		{
			float copy[H][STRIDE];
			struct rd_image_view vc = {W, H, sizeof(copy[0]), RD_PIXEL_RGB32F, copy};

			memcpy(copy, in, sizeof(copy));
			CHECK(rd_aces_image(&a, &vc, &vc, NULL) == RD_OK);
			for (int y = 0; y < H; y++)
				CHECK(memcmp(copy[y], out[y], sizeof(float) * 3 * W) == 0);
		}
		/* wrong format or size */
		{
			struct rd_image_view bad = top;

			bad.format = RD_PIXEL_RGBA8;
			CHECK(rd_aces_image(&a, &vi, &bad, &err) == RD_ERR_INPUT);
			bad = top;
			CHECK(rd_aces_image(&a, &vi, &bad, &err) == RD_ERR_INPUT);
			CHECK(strstr(err.msg, "sizes") != NULL);
		}
	}
}

/* Reference tables */

struct rd_test_ref_stats {
	double worst[RD_DISPLAY_COUNT];
	int rows[RD_DISPLAY_COUNT], skipped;
};

static void print_stats(const char *what, const struct rd_test_ref_stats *st)
{
	for (int d = 0; d < RD_DISPLAY_COUNT; d++)
		if (st->rows[d])
			printf("  %s %-13s %4d rows, max |diff| %.2e\n", what, rd_display_name(d),
			       st->rows[d], st->worst[d]);
	if (st->skipped)
		printf("  %s: %d rows skipped (flagged halfmax)\n", what, st->skipped);
}

/* tests/tools/aces_ctl_ref.py: the CTL restated line by line in double.
 * rayd folds matrices and takes shortcuts; it must stay within 1e-10. */
static void matches_ctl_restatement(void)
{
	FILE *f = fopen(RD_TEST_DATA "aces_ctl_ref.txt", "r");
	struct rd_test_ref_stats st = {{0}, {0}, 0};
	char line[1024];
	int n = 0;

	CHECK(f != NULL);
	if (!f)
		return;
	while (fgets(line, sizeof(line), f)) {
		char sp[32], dn[32], rm[512];
		double fix, ys[3], in[3], ref[3], o[3];
		enum rd_color_space s;
		enum rd_display d;
		struct rd_display_params p;

		if (line[0] == '#')
			continue;
		if (sscanf(line, "%31s %31s %lf %lf %lf %lf %511s %lf %lf %lf %lf %lf %lf", sp, dn, &fix,
			   &ys[0], &ys[1], &ys[2], rm, &in[0], &in[1], &in[2], &ref[0], &ref[1],
			   &ref[2]) != 13 ||
		    rd_color_space_parse(sp, &s) || rd_display_parse(dn, &d)) {
			printf("  bad reference line: %s", line);
			CHECK(0);
			continue;
		}
		params(d, &p);
		p.blue_fix = fix;
		p.y_min = ys[0];
		p.y_mid = ys[1];
		p.y_max = ys[2];
		if (strcmp(rm, "-")) {
			double *v[8] = {&p.remap_to.rx, &p.remap_to.ry, &p.remap_to.gx, &p.remap_to.gy,
					&p.remap_to.bx, &p.remap_to.by, &p.remap_to.wx, &p.remap_to.wy};
			char *q = rm;

			for (int i = 0; i < 8; i++) {
				*v[i] = strtod(q, &q);
				if (*q == ',')
					q++;
			}
			p.remap = 1;
		}
		CHECK(rd_aces_output(in, s, &p, o, NULL) == RD_OK);
		n++;
		st.rows[d]++;
		for (int c = 0; c < 3; c++) {
			/* scRGB is linear, up to 12.5: relative above 1 */
			double e = fabs(o[c] - ref[c]) / (d == RD_DISPLAY_SCRGB ? fmax(1, fabs(ref[c])) : 1);

			if (e > 1e-10)
				printf("  %s -> %.12g %.12g %.12g\n", line, o[0], o[1], o[2]);
			CHECK(e <= 1e-10);
			st.worst[d] = fmax(st.worst[d], e);
		}
	}
	fclose(f);
	CHECK(n > 2000);
	print_stats("ctl", &st);
}

/* tests/tools/aces_ocio_ref.cpp: OpenColorIO 2.1.2's builtins (float32).
 * Known gaps to the CTL, each under 1e-4 of signal: OCIO's 1000-nit curve
 * (knot insertion), CINEMA_BLACK = 0.02 (Rec.709 black 4.9e-5), and the
 * red modifier's saturation taken after the glow (dark saturated reds).
 * Rows where the CTL's HALF_MAX clamp acts are skipped (OCIO lacks it).
 * scRGB is compared as PQ of its Rec.2020 light, the same scale. */
static double signed_pq(double nits)
{
	return nits >= 0 ? rd_pq_encode(nits) - rd_pq_encode(0) : rd_pq_encode(0) - rd_pq_encode(-nits);
}

static void matches_ocio(void)
{
	FILE *f = fopen(RD_TEST_DATA "aces_ocio_ref.txt", "r");
	struct rd_test_ref_stats st = {{0}, {0}, 0};
	char line[512];
	double to2020[3][3];
	int n = 0;

	CHECK(rd_color_matrix(rd_color_space_primaries(RD_SPACE_REC709),
			      rd_color_space_primaries(RD_SPACE_REC2020), to2020) == 0);
	CHECK(f != NULL);
	if (!f)
		return;
	while (fgets(line, sizeof(line), f)) {
		char sp[32], dn[32], flag[32];
		double fix, in[3], ref[3], o[3];
		enum rd_color_space s;
		enum rd_display d;
		struct rd_display_params p;

		if (line[0] == '#')
			continue;
		if (sscanf(line, "%31s %31s %lf %lf %lf %lf %lf %lf %lf %31s", sp, dn, &fix, &in[0],
			   &in[1], &in[2], &ref[0], &ref[1], &ref[2], flag) != 10 ||
		    rd_color_space_parse(sp, &s) || rd_display_parse(dn, &d)) {
			printf("  bad reference line: %s", line);
			CHECK(0);
			continue;
		}
		if (strcmp(flag, "ok")) {
			st.skipped++;
			continue;
		}
		params(d, &p);
		p.blue_fix = fix;
		CHECK(rd_aces_output(in, s, &p, o, NULL) == RD_OK);
		n++;
		st.rows[d]++;
		if (d == RD_DISPLAY_SCRGB) {
			double a[3], b[3];

			for (int c = 0; c < 3; c++) {
				a[c] = signed_pq(80 * (to2020[c][0] * o[0] + to2020[c][1] * o[1] +
						       to2020[c][2] * o[2]));
				b[c] = signed_pq(80 * (to2020[c][0] * ref[0] + to2020[c][1] * ref[1] +
						       to2020[c][2] * ref[2]));
			}
			memcpy(o, a, sizeof(o));
			memcpy(ref, b, sizeof(ref));
		}
		for (int c = 0; c < 3; c++) {
			double e = fabs(o[c] - ref[c]);

			if (e > 1e-4)
				printf("  %s -> %.10g %.10g %.10g\n", line, o[0], o[1], o[2]);
			CHECK(e <= 1e-4);
			st.worst[d] = fmax(st.worst[d], e);
		}
	}
	fclose(f);
	CHECK(n > 1500);
	print_stats("ocio", &st);
}

int main(void)
{
	RUN(sanity_values_of_the_note);
	RUN(pq_reference_values);
	RUN(blue_fix_lmt);
	RUN(ssts_knots_match_ocio);
	RUN(input_matrices);
	RUN(grey_ramps_are_monotonic);
	RUN(extreme_inputs_stay_finite);
	RUN(scrgb_is_hdr10_light);
	RUN(remap_to_panels);
	RUN(bad_parameters_are_refused);
	RUN(names);
	RUN(custom_luminance_range);
	RUN(image_matches_single_colours);
	RUN(matches_ctl_restatement);
	RUN(matches_ocio);
	TEST_MAIN_END();
}
