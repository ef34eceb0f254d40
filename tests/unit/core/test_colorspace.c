/* Colour-space matrices against published values (IEC 61966-2-1, BT.2020/
 * BT.2087, ST 2065-1 / S-2014-004, OCIO, CSS Color 4), round trips, neutrals,
 * luminance, names and degenerate primaries. */
#include "../test.h"

#include <pthread.h>

#include "core/colorspace.h"

typedef const double mat3[3][3];

/* Checks every element of m against want within tol, and prints the largest
 * deviation so that the margin is visible in the log. */
static void check_mat(const char *what, const double m[3][3], mat3 want, double tol)
{
	double worst = 0;

	for (int i = 0; i < 3; i++) {
		for (int j = 0; j < 3; j++) {
			CHECK_NEAR(m[i][j], want[i][j], tol);
			if (fabs(m[i][j] - want[i][j]) > worst)
				worst = fabs(m[i][j] - want[i][j]);
		}
	}
	printf("  %s: max |diff| %.2e (tol %.0e)\n", what, worst, tol);
}

static void npm_of(enum rd_color_space s, double m[3][3])
{
	CHECK(rd_color_npm(rd_color_space_primaries(s), m) == 0);
}

static void matrix_of(enum rd_color_space a, enum rd_color_space b, double m[3][3])
{
	CHECK(rd_color_matrix(rd_color_space_primaries(a), rd_color_space_primaries(b), m) == 0);
}

/* IEC 61966-2-1:1999 eq. (F.7)/(5.x): linear sRGB -> XYZ, printed to 4
 * decimals, so the tolerance is half a unit of the 4th decimal. */
static void npm_rec709_matches_iec61966(void)
{
	static mat3 iec = {
		{0.4124, 0.3576, 0.1805},
		{0.2126, 0.7152, 0.0722},
		{0.0193, 0.1192, 0.9505},
	};
	/* shared/notes/color.md (c), double precision, cross-checked with OCIO. */
	static mat3 notes = {
		{0.4123907993, 0.3575843394, 0.1804807884},
		{0.2126390059, 0.7151686788, 0.0721923154},
		{0.0193308187, 0.1191947798, 0.9505321522},
	};
	double m[3][3];

	npm_of(RD_SPACE_REC709, m);
	check_mat("rec709 npm vs IEC 61966-2-1", m, iec, 5e-5);
	check_mat("rec709 npm vs color.md", m, notes, 1e-9);
}

/* Rec.2020 NPM from the BT.2020 primaries and D65 (RP 177), as printed to 4
 * decimals in BT.2087 practice; its middle row is BT.2020 Table 4's
 * luminance coefficients 0.2627, 0.6780, 0.0593. */
static void npm_rec2020_matches_bt2020(void)
{
	static mat3 bt = {
		{0.6370, 0.1446, 0.1689},
		{0.2627, 0.6780, 0.0593},
		{0.0000, 0.0281, 1.0610},
	};
	static mat3 notes = {
		{0.6369580483, 0.1446169036, 0.1688809752},
		{0.2627002120, 0.6779980715, 0.0593017165},
		{0.0, 0.0280726930, 1.0609850577},
	};
	double m[3][3];

	npm_of(RD_SPACE_REC2020, m);
	check_mat("rec2020 npm vs BT.2020 (4 dp)", m, bt, 5e-5);
	check_mat("rec2020 npm vs color.md", m, notes, 1e-9);
}

/* SMPTE ST 2065-1 (AP0) and Academy S-2014-004 (AP1) publish their NPMs to
 * 10 decimals: tolerance 1e-9 (half a unit is 5e-11, plus slack). */
static void npm_ap0_ap1_match_aces(void)
{
	static mat3 ap0 = {
		{0.9525523959, 0.0, 0.0000936786},
		{0.3439664498, 0.7281660966, -0.0721325464},
		{0.0, 0.0, 1.0088251844},
	};
	static mat3 ap1 = {
		{0.6624541811, 0.1340042065, 0.1561876870},
		{0.2722287168, 0.6740817658, 0.0536895174},
		{-0.0055746495, 0.0040607335, 1.0103391003},
	};
	double m[3][3];

	npm_of(RD_SPACE_AP0, m);
	check_mat("ap0 npm vs ST 2065-1", m, ap0, 1e-9);
	npm_of(RD_SPACE_ACESCG, m);
	check_mat("ap1 npm vs S-2014-004", m, ap1, 1e-9);
}

/* CSS Color Module 4 (W3C, "lin_P3_to_XYZ"), the same primaries and D65. */
static void npm_p3d65_matches_css_color4(void)
{
	static mat3 css = {
		{0.4865709486482162, 0.26566769316909306, 0.1982172852343625},
		{0.2289745640697488, 0.6917385218365064, 0.079286914093745},
		{0.0, 0.04511338185890264, 1.043944368900976},
	};
	double m[3][3];

	npm_of(RD_SPACE_P3D65, m);
	check_mat("p3d65 npm vs CSS Color 4", m, css, 1e-12);
}

/* The D65 <-> ACES-white Bradford matrices of shared/notes/color.md (c),
 * derived with aces-dev calculate_cat_matrix and cross-checked against OCIO
 * to 1e-7; and the defining property: the source white goes to the
 * destination white, and the two directions are inverses. */
static void bradford_d65_d60_matches_aces(void)
{
	static mat3 d65_d60 = {
		{1.0130349146, 0.0061052578, -0.0149709436},
		{0.0076982301, 0.9981633521, -0.0050320385},
		{-0.0028413174, 0.0046851567, 0.9245061375},
	};
	static mat3 d60_d65 = {
		{0.9872240087, -0.0061132286, 0.0159532883},
		{-0.0075983718, 1.0018614847, 0.0053300358},
		{0.0030725771, -0.0050959615, 1.0816806031},
	};
	const double w65[3] = {0.3127 / 0.3290, 1.0, (1 - 0.3127 - 0.3290) / 0.3290};
	const double w60[3] = {0.32168 / 0.33767, 1.0, (1 - 0.32168 - 0.33767) / 0.33767};
	double m[3][3], back[3][3], prod[3][3];

	rd_color_bradford(0.3127, 0.3290, 0.32168, 0.33767, m);
	check_mat("bradford d65->d60 vs color.md", m, d65_d60, 1e-9);
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(m[i][0] * w65[0] + m[i][1] * w65[1] + m[i][2] * w65[2], w60[i], 1e-12);
	rd_color_bradford(0.32168, 0.33767, 0.3127, 0.3290, back);
	check_mat("bradford d60->d65 vs color.md", back, d60_d65, 1e-9);
	rd_color__mat3_mul(back, m, prod);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			CHECK_NEAR(prod[i][j], i == j, 1e-12);

	/* Equal whites: exactly the identity. */
	rd_color_bradford(0.3127, 0.3290, 0.3127, 0.3290, m);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			CHECK(m[i][j] == (i == j ? 1.0 : 0.0));
}

/* ITU-R BT.2087-0 (eq. for linear RGB709 -> RGB2020), 4 decimals. */
static void rec709_to_rec2020_matches_bt2087(void)
{
	static mat3 bt2087 = {
		{0.6274, 0.3293, 0.0433},
		{0.0691, 0.9195, 0.0114},
		{0.0164, 0.0880, 0.8956},
	};
	static mat3 notes = {
		{0.6274038959, 0.3292830384, 0.0433130657},
		{0.0690972894, 0.9195403951, 0.0113623156},
		{0.0163914389, 0.0880133079, 0.8955952532},
	};
	double m[3][3];
	float f[3][3];

	matrix_of(RD_SPACE_REC709, RD_SPACE_REC2020, m);
	check_mat("rec709->rec2020 vs BT.2087", m, bt2087, 5e-5);
	check_mat("rec709->rec2020 vs color.md", m, notes, 1e-9);
	rd_color_matrix_space(RD_SPACE_REC709, RD_SPACE_REC2020, f);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			CHECK_NEAR(f[i][j], notes[i][j], 1e-7);
}

/* OCIO / ACES sRGB -> ACEScg with Bradford (OCIO "UTILITY - LINEAR-REC709_
 * to_AP1_BFD", the ACES config's utility matrix). The 4-decimal figures are
 * checked to 1e-4: 0.0134 is 0.01345240 truncated, not rounded. */
static void srgb_to_acescg_matches_ocio(void)
{
	static mat3 ocio4 = {
		{0.6131, 0.3395, 0.0474},
		{0.0702, 0.9164, 0.0134},
		{0.0206, 0.1096, 0.8698},
	};
	static mat3 notes = {
		{0.6130974024, 0.3395231462, 0.0473794514},
		{0.0701937225, 0.9163538791, 0.0134523985},
		{0.0206155929, 0.1095697729, 0.8698146342},
	};
	static mat3 notes_back = {
		{1.7050509927, -0.6217921207, -0.0832588720},
		{-0.1302564175, 1.1408047366, -0.0105483191},
		{-0.0240033568, -0.1289689761, 1.1529723329},
	};
	static mat3 notes_ap0 = {
		{0.4396329819, 0.3829886982, 0.1773783199},
		{0.0897764430, 0.8134394287, 0.0967841283},
		{0.0175411704, 0.1115465533, 0.8709122763},
	};
	static mat3 notes_ap0_ap1 = {
		{1.4514393161, -0.2365107469, -0.2149285693},
		{-0.0765537734, 1.1762296998, -0.0996759264},
		{0.0083161484, -0.0060324498, 0.9977163014},
	};
	static mat3 notes_2020_ap1 = {
		{0.9748949779, 0.0195991086, 0.0055059134},
		{0.0021795628, 0.9955354689, 0.0022849683},
		{0.0047972397, 0.0245320166, 0.9706707437},
	};
	double m[3][3];

	matrix_of(RD_SPACE_REC709, RD_SPACE_ACESCG, m);
	check_mat("srgb->acescg vs OCIO (4 dp)", m, ocio4, 1e-4);
	check_mat("srgb->acescg vs color.md", m, notes, 1e-9);
	matrix_of(RD_SPACE_ACESCG, RD_SPACE_REC709, m);
	check_mat("acescg->srgb vs color.md", m, notes_back, 1e-9);
	matrix_of(RD_SPACE_REC709, RD_SPACE_AP0, m);
	check_mat("srgb->ap0 vs color.md", m, notes_ap0, 1e-9);
	matrix_of(RD_SPACE_AP0, RD_SPACE_ACESCG, m);
	check_mat("ap0->ap1 vs color.md", m, notes_ap0_ap1, 1e-9);
	matrix_of(RD_SPACE_REC2020, RD_SPACE_ACESCG, m);
	check_mat("rec2020->ap1 vs color.md", m, notes_2020_ap1, 1e-9);
}

/* A -> B -> A is the identity for every pair, with the float matrices the
 * renderer uses (product taken in double) and on colours. */
static void round_trips_are_identity(void)
{
	const rd_vec3 cs[] = {{0.18f, 0.18f, 0.18f}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1},
			      {0.9f, 0.3f, 0.05f}, {-0.1f, 0.5f, 1.2f}};
	double worst = 0;

	for (int a = 0; a < RD_SPACE_COUNT; a++) {
		for (int b = 0; b < RD_SPACE_COUNT; b++) {
			float ab[3][3], ba[3][3];

			rd_color_matrix_space((enum rd_color_space)a, (enum rd_color_space)b, ab);
			rd_color_matrix_space((enum rd_color_space)b, (enum rd_color_space)a, ba);
			for (int i = 0; i < 3; i++) {
				for (int j = 0; j < 3; j++) {
					double p = (double)ba[i][0] * ab[0][j] +
						   (double)ba[i][1] * ab[1][j] +
						   (double)ba[i][2] * ab[2][j];
					CHECK_NEAR(p, i == j, 1e-6);
					if (fabs(p - (i == j)) > worst)
						worst = fabs(p - (i == j));
				}
			}
			for (size_t k = 0; k < sizeof(cs) / sizeof(cs[0]); k++) {
				rd_vec3 r = rd_color_apply(ba, rd_color_apply(ab, cs[k]));
				CHECK_NEAR(r.x, cs[k].x, 1e-6);
				CHECK_NEAR(r.y, cs[k].y, 1e-6);
				CHECK_NEAR(r.z, cs[k].z, 1e-6);
			}
		}
	}
	printf("  float round trips: max |BA.AB - I| %.2e (tol 1e-06)\n", worst);
}

/* Same primaries give exactly the identity, in double and in float. */
static void same_space_is_exact_identity(void)
{
	struct rd_primaries copy = *rd_color_space_primaries(RD_SPACE_AP0);
	double m[3][3];

	for (int s = 0; s < RD_SPACE_COUNT; s++) {
		float f[3][3];

		matrix_of((enum rd_color_space)s, (enum rd_color_space)s, m);
		rd_color_matrix_space((enum rd_color_space)s, (enum rd_color_space)s, f);
		for (int i = 0; i < 3; i++) {
			for (int j = 0; j < 3; j++) {
				CHECK(m[i][j] == (i == j ? 1.0 : 0.0));
				CHECK(f[i][j] == (i == j ? 1.0f : 0.0f));
			}
		}
	}
	CHECK(rd_color_matrix(&copy, rd_color_space_primaries(RD_SPACE_AP0), m) == 0);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			CHECK(m[i][j] == (i == j ? 1.0 : 0.0));
}

/* Adaptation maps white to white, so a grey stays grey (and keeps its
 * value) between any two spaces, and for user primaries with DCI white. */
static void neutrals_stay_neutral(void)
{
	const struct rd_primaries dci = {0.680, 0.320, 0.265, 0.690, 0.150, 0.060, 0.314, 0.351};
	const float greys[] = {1.0f, 0.18f, 100.0f};
	double worst = 0;

	for (int a = 0; a < RD_SPACE_COUNT; a++) {
		for (int b = 0; b < RD_SPACE_COUNT; b++) {
			float f[3][3];
			double m[3][3];

			rd_color_matrix_space((enum rd_color_space)a, (enum rd_color_space)b, f);
			for (size_t k = 0; k < sizeof(greys) / sizeof(greys[0]); k++) {
				float g = greys[k];
				rd_vec3 r = rd_color_apply(f, rd_v3(g, g, g));
				CHECK_NEAR(r.x, r.y, 1e-6 * g);
				CHECK_NEAR(r.y, r.z, 1e-6 * g);
				CHECK_NEAR(r.x, g, 1e-6 * g);
				if (fabs(r.x - r.y) / g > worst)
					worst = fabs(r.x - r.y) / g;
				if (fabs(r.z - r.y) / g > worst)
					worst = fabs(r.z - r.y) / g;
			}
			/* Double: rows sum to 1. */
			matrix_of((enum rd_color_space)a, (enum rd_color_space)b, m);
			for (int i = 0; i < 3; i++)
				CHECK_NEAR(m[i][0] + m[i][1] + m[i][2], 1.0, 1e-12);
		}
	}
	printf("  float neutrals: max channel spread %.2e (tol 1e-06)\n", worst);

	/* User primaries with another white, both ways. */
	for (int s = 0; s < RD_SPACE_COUNT; s++) {
		double m[3][3];

		CHECK(rd_color_matrix(&dci, rd_color_space_primaries((enum rd_color_space)s), m) == 0);
		for (int i = 0; i < 3; i++)
			CHECK_NEAR(m[i][0] + m[i][1] + m[i][2], 1.0, 1e-12);
		CHECK(rd_color_matrix(rd_color_space_primaries((enum rd_color_space)s), &dci, m) == 0);
		for (int i = 0; i < 3; i++)
			CHECK_NEAR(m[i][0] + m[i][1] + m[i][2], 1.0, 1e-12);
	}
}

/* Y of white is 1 everywhere; Y rows are the published coefficients;
 * between same-white spaces Y is preserved, so nits mean the same. */
static void luminance_in_every_space(void)
{
	const rd_vec3 c = {0.7f, 0.2f, 0.1f};
	float f[3][3];

	for (int s = 0; s < RD_SPACE_COUNT; s++) {
		CHECK_NEAR(rd_color_luminance((enum rd_color_space)s, rd_v3(1, 1, 1)), 1.0, 1e-6);
		CHECK_NEAR(rd_color_luminance((enum rd_color_space)s, rd_v3(203, 203, 203)), 203.0,
			   203e-6);
	}
	/* BT.709-6 item 3.2 and BT.2020 Table 4 (4 decimals). */
	CHECK_NEAR(rd_color_luminance(RD_SPACE_REC709, rd_v3(1, 0, 0)), 0.2126, 5e-5);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_REC709, rd_v3(0, 1, 0)), 0.7152, 5e-5);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_REC709, rd_v3(0, 0, 1)), 0.0722, 5e-5);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_REC2020, rd_v3(1, 0, 0)), 0.2627, 5e-5);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_REC2020, rd_v3(0, 1, 0)), 0.6780, 5e-5);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_REC2020, rd_v3(0, 0, 1)), 0.0593, 5e-5);
	/* S-2014-004 AP1 Y row (ACESlib AP1_RGB2Y); 4e-8 covers rounding to
	 * float (half an ulp below 1 is 3e-8). */
	CHECK_NEAR(rd_color_luminance(RD_SPACE_ACESCG, rd_v3(1, 0, 0)), 0.2722287168, 4e-8);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_ACESCG, rd_v3(0, 1, 0)), 0.6740817658, 4e-8);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_ACESCG, rd_v3(0, 0, 1)), 0.0536895174, 4e-8);

	rd_color_matrix_space(RD_SPACE_REC709, RD_SPACE_REC2020, f);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_REC2020, rd_color_apply(f, c)),
		   rd_color_luminance(RD_SPACE_REC709, c), 1e-6);
	rd_color_matrix_space(RD_SPACE_REC709, RD_SPACE_P3D65, f);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_P3D65, rd_color_apply(f, c)),
		   rd_color_luminance(RD_SPACE_REC709, c), 1e-6);
	rd_color_matrix_space(RD_SPACE_ACESCG, RD_SPACE_AP0, f);
	CHECK_NEAR(rd_color_luminance(RD_SPACE_AP0, rd_color_apply(f, c)),
		   rd_color_luminance(RD_SPACE_ACESCG, c), 1e-6);
}

static void names_parse_and_round_trip(void)
{
	static const struct {
		const char *name;
		enum rd_color_space want;
	} ok[] = {
		{"rec709", RD_SPACE_REC709}, {"srgb", RD_SPACE_REC709},
		{"sRGB", RD_SPACE_REC709},   {"REC709", RD_SPACE_REC709},
		{"acescg", RD_SPACE_ACESCG}, {"ACEScg", RD_SPACE_ACESCG},
		{"ap1", RD_SPACE_ACESCG},    {"AP1", RD_SPACE_ACESCG},
		{"ap0", RD_SPACE_AP0},       {"aces2065-1", RD_SPACE_AP0},
		{"ACES2065-1", RD_SPACE_AP0}, {"rec2020", RD_SPACE_REC2020},
		{"Rec2020", RD_SPACE_REC2020}, {"p3d65", RD_SPACE_P3D65},
		{"P3D65", RD_SPACE_P3D65},
	};
	static const char *const bad[] = {"", "rec 709", "rec709 ", " srgb", "rec-709",
					  "rec70", "rec7090", "ap", "ap2", "aces", "p3",
					  "dcip3", "xyz", "aces2065", "rec2020\n"};
	enum rd_color_space s;

	for (int i = 0; i < RD_SPACE_COUNT; i++) {
		const char *n = rd_color_space_name((enum rd_color_space)i);

		CHECK(n != NULL);
		CHECK(rd_color_space_primaries((enum rd_color_space)i) != NULL);
		if (!n)
			continue;
		s = RD_SPACE_COUNT;
		CHECK(rd_color_space_parse(n, &s) == 0);
		CHECK(s == (enum rd_color_space)i);
	}
	for (size_t i = 0; i < sizeof(ok) / sizeof(ok[0]); i++) {
		s = RD_SPACE_COUNT;
		CHECK(rd_color_space_parse(ok[i].name, &s) == 0);
		CHECK(s == ok[i].want);
	}
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		s = RD_SPACE_P3D65;
		CHECK(rd_color_space_parse(bad[i], &s) == -1);
		CHECK(s == RD_SPACE_P3D65);
	}
	CHECK(rd_color_space_parse(NULL, &s) == -1);
	CHECK(rd_color_space_parse("rec709", NULL) == -1);
	CHECK(rd_color_space_name(RD_SPACE_COUNT) == NULL);
	CHECK(rd_color_space_name((enum rd_color_space)-1) == NULL);
	CHECK(rd_color_space_primaries(RD_SPACE_COUNT) == NULL);
}

static int untouched(const double m[3][3])
{
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			if (m[i][j] != 42.0)
				return 0;
	return 1;
}

static void degenerate_primaries_rejected(void)
{
	const struct rd_primaries good = *rd_color_space_primaries(RD_SPACE_REC709);
	const struct rd_primaries bad[] = {
		/* red == green */
		{0.64, 0.33, 0.64, 0.33, 0.15, 0.06, 0.3127, 0.3290},
		/* three collinear primaries (on x + y = 0.9) */
		{0.60, 0.30, 0.30, 0.60, 0.45, 0.45, 0.3127, 0.3290},
		/* white with y = 0, and y < 0 */
		{0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.0},
		{0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, -0.3},
		/* white outside the triangle: not a positive mix */
		{0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.10, 0.80},
		/* white on the red-green edge (midpoint) */
		{0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.47, 0.465},
		/* white on a primary */
		{0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.64, 0.33},
		/* not finite */
		{NAN, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290},
		{0.64, 0.33, 0.30, INFINITY, 0.15, 0.06, 0.3127, 0.3290},
		{0.64, 0.33, 0.30, 0.60, 0.15, 0.06, NAN, 0.3290},
		/* all zero */
		{0, 0, 0, 0, 0, 0, 0, 0},
	};
	double m[3][3];

	for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
		for (int i = 0; i < 9; i++)
			m[i / 3][i % 3] = 42.0;
		CHECK(rd_color_npm(&bad[k], m) == -1);
		CHECK(untouched(m));
		CHECK(rd_color_matrix(&bad[k], &good, m) == -1);
		CHECK(rd_color_matrix(&good, &bad[k], m) == -1);
		/* Even to itself: the identity is not a licence for garbage. */
		CHECK(rd_color_matrix(&bad[k], &bad[k], m) == -1);
		CHECK(untouched(m));
	}
	/* Bradford with a white at y = 0 falls back to the identity. */
	rd_color_bradford(0.3127, 0.0, 0.32168, 0.33767, m);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			CHECK(m[i][j] == (i == j ? 1.0 : 0.0));
	/* A primary with y = 0 is a valid (if odd) chromaticity, not degenerate. */
	{
		const struct rd_primaries y0 = {0.70, 0.30, 0.20, 0.70, 0.17, 0.0, 0.3127, 0.3290};

		CHECK(rd_color_npm(&y0, m) == 0);
		CHECK_NEAR(m[1][0] + m[1][1] + m[1][2], 1.0, 1e-12);
		CHECK_NEAR(m[1][2], 0.0, 1e-15);
	}
}

static void mat3_invert_and_mul(void)
{
	static mat3 a = {{2, 1, 0}, {1, 3, 1}, {0, 1, 4}};
	static mat3 sing = {{1, 2, 3}, {2, 4, 6}, {1, 0, 1}};
	double inv[3][3], p[3][3];

	CHECK(rd_color__mat3_invert(a, inv) == 0);
	rd_color__mat3_mul(a, inv, p);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			CHECK_NEAR(p[i][j], i == j, 1e-15);
	/* det = 2*11 - 1*4 = 18; inv[0][0] = 11/18 */
	CHECK_NEAR(inv[0][0], 11.0 / 18.0, 1e-15);
	for (int i = 0; i < 9; i++)
		inv[i / 3][i % 3] = 42.0;
	CHECK(rd_color__mat3_invert(sing, inv) == -1);
	CHECK(untouched(inv));
}

static void *thread_first_use(void *arg)
{
	float (*out)[3] = arg;

	rd_color_matrix_space(RD_SPACE_ACESCG, RD_SPACE_REC2020, out);
	return NULL;
}

/* Runs first: several threads race on the pthread_once table and agree. */
static void first_use_from_threads_agrees(void)
{
	enum { N = 6 };
	pthread_t t[N];
	float got[N][3][3];
	double want[3][3];

	for (int i = 0; i < N; i++)
		CHECK(pthread_create(&t[i], NULL, thread_first_use, got[i]) == 0);
	for (int i = 0; i < N; i++)
		pthread_join(t[i], NULL);
	matrix_of(RD_SPACE_ACESCG, RD_SPACE_REC2020, want);
	for (int k = 0; k < N; k++)
		for (int i = 0; i < 3; i++)
			for (int j = 0; j < 3; j++)
				CHECK(got[k][i][j] == (float)want[i][j]);
}

int main(void)
{
	RUN(first_use_from_threads_agrees);
	RUN(npm_rec709_matches_iec61966);
	RUN(npm_rec2020_matches_bt2020);
	RUN(npm_ap0_ap1_match_aces);
	RUN(npm_p3d65_matches_css_color4);
	RUN(bradford_d65_d60_matches_aces);
	RUN(rec709_to_rec2020_matches_bt2087);
	RUN(srgb_to_acescg_matches_ocio);
	RUN(round_trips_are_identity);
	RUN(same_space_is_exact_identity);
	RUN(neutrals_stay_neutral);
	RUN(luminance_in_every_space);
	RUN(names_parse_and_round_trip);
	RUN(degenerate_primaries_rejected);
	RUN(mat3_invert_and_mul);
	TEST_MAIN_END();
}
