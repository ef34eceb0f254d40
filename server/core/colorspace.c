/* Colour spaces: chromaticities, NPM (SMPTE RP 177), Bradford CAT and the
 * once-computed float matrices between rendering spaces. core/ */
#include "colorspace.h"

#include <assert.h>
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <strings.h>

/* Chromaticities as written in aces-dev lib/ACESlib.Utilities_Color.ctl
 * (the values of ITU-R BT.709, BT.2020, SMPTE ST 2065-1, S-2014-004 and
 * SMPTE EG 432-1); see shared/notes/color.md (c). */
static const struct rd_primaries rd_color__spaces[RD_SPACE_COUNT] = {
	[RD_SPACE_REC709] = {0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290},
	[RD_SPACE_ACESCG] = {0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767},
	[RD_SPACE_AP0] = {0.7347, 0.2653, 0.0, 1.0, 0.0001, -0.0770, 0.32168, 0.33767},
	[RD_SPACE_REC2020] = {0.708, 0.292, 0.170, 0.797, 0.131, 0.046, 0.3127, 0.3290},
	[RD_SPACE_P3D65] = {0.680, 0.320, 0.265, 0.690, 0.150, 0.060, 0.3127, 0.3290},
};

static const char *const rd_color__names[RD_SPACE_COUNT] = {
	[RD_SPACE_REC709] = "rec709",
	[RD_SPACE_ACESCG] = "acescg",
	[RD_SPACE_AP0] = "ap0",
	[RD_SPACE_REC2020] = "rec2020",
	[RD_SPACE_P3D65] = "p3d65",
};

static const struct {
	const char *name;
	enum rd_color_space space;
} rd_color__aliases[] = {
	{"srgb", RD_SPACE_REC709},
	{"ap1", RD_SPACE_ACESCG},
	{"aces2065-1", RD_SPACE_AP0},
};

/* Bradford cone response matrix, column-vector form (Lam 1985 as given by
 * aces-dev ACESlib.Utilities_Color.ctl CONE_RESP_MAT_BRADFORD, transposed
 * there for row vectors; also Lindbloom, "Chromatic Adaptation"). */
static const double rd_color__bradford_cone[3][3] = {
	{0.8951, 0.2664, -0.1614},
	{-0.7502, 1.7135, 0.0367},
	{0.0389, -0.0685, 1.0296},
};

const char *rd_color_space_name(enum rd_color_space s)
{
	if ((unsigned)s >= RD_SPACE_COUNT)
		return NULL;
	return rd_color__names[s];
}

int rd_color_space_parse(const char *name, enum rd_color_space *out)
{
	if (!name || !out)
		return -1;
	for (int i = 0; i < RD_SPACE_COUNT; i++) {
		if (!strcasecmp(name, rd_color__names[i])) {
			*out = (enum rd_color_space)i;
			return 0;
		}
	}
	for (size_t i = 0; i < sizeof(rd_color__aliases) / sizeof(rd_color__aliases[0]); i++) {
		if (!strcasecmp(name, rd_color__aliases[i].name)) {
			*out = rd_color__aliases[i].space;
			return 0;
		}
	}
	return -1;
}

const struct rd_primaries *rd_color_space_primaries(enum rd_color_space s)
{
	if ((unsigned)s >= RD_SPACE_COUNT)
		return NULL;
	return &rd_color__spaces[s];
}

/* 3x3 helpers */

static void rd_color__mat3_identity(double m[3][3])
{
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			m[i][j] = i == j ? 1.0 : 0.0;
}

static void rd_color__mat3_copy(const double a[3][3], double out[3][3])
{
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			out[i][j] = a[i][j];
}

void rd_color__mat3_mul(const double a[3][3], const double b[3][3], double out[3][3])
{
	double t[3][3];

	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			t[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
	rd_color__mat3_copy(t, out);
}

int rd_color__mat3_invert(const double a[3][3], double out[3][3])
{
	double c[3][3], det, bound = 1.0;

	/* Cofactors; c[i][j] is the cofactor of a[j][i] (the adjugate). */
	c[0][0] = a[1][1] * a[2][2] - a[1][2] * a[2][1];
	c[0][1] = a[0][2] * a[2][1] - a[0][1] * a[2][2];
	c[0][2] = a[0][1] * a[1][2] - a[0][2] * a[1][1];
	c[1][0] = a[1][2] * a[2][0] - a[1][0] * a[2][2];
	c[1][1] = a[0][0] * a[2][2] - a[0][2] * a[2][0];
	c[1][2] = a[0][2] * a[1][0] - a[0][0] * a[1][2];
	c[2][0] = a[1][0] * a[2][1] - a[1][1] * a[2][0];
	c[2][1] = a[0][1] * a[2][0] - a[0][0] * a[2][1];
	c[2][2] = a[0][0] * a[1][1] - a[0][1] * a[1][0];
	det = a[0][0] * c[0][0] + a[0][1] * c[1][0] + a[0][2] * c[2][0];

	/* Singular relative to Hadamard's bound |det| <= prod of row norms, so
	 * the test does not depend on the matrix's scale. */
	for (int i = 0; i < 3; i++)
		bound *= sqrt(a[i][0] * a[i][0] + a[i][1] * a[i][1] + a[i][2] * a[i][2]);
	if (!isfinite(det) || !isfinite(bound) || !(fabs(det) > 1e-12 * bound))
		return -1;
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			out[i][j] = c[i][j] / det;
	return 0;
}

void rd_color__mat3_to_float(const double a[3][3], float out[3][3])
{
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			out[i][j] = (float)a[i][j];
}

/* XYZ of a white with Y = 1; the caller has checked y > 0. */
static void rd_color__white_xyz(double x, double y, double w[3])
{
	w[0] = x / y;
	w[1] = 1.0;
	w[2] = (1.0 - x - y) / y;
}

static int rd_color__white_ok(double x, double y)
{
	return isfinite(x) && isfinite(y) && y > 0;
}

/* NPM and CAT */

int rd_color_npm(const struct rd_primaries *p, double m[3][3])
{
	const double xy[3][2] = {{p->rx, p->ry}, {p->gx, p->gy}, {p->bx, p->by}};
	double prim[3][3], inv[3][3], w[3], s[3], smax = 0;

	if (!rd_color__white_ok(p->wx, p->wy))
		return -1;
	/* Columns are the primaries' xyz; any scale of a column is the same
	 * chromaticity, so no division by a primary's y is needed. */
	for (int j = 0; j < 3; j++) {
		if (!isfinite(xy[j][0]) || !isfinite(xy[j][1]))
			return -1;
		prim[0][j] = xy[j][0];
		prim[1][j] = xy[j][1];
		prim[2][j] = 1.0 - xy[j][0] - xy[j][1];
	}
	if (rd_color__mat3_invert(prim, inv))
		return -1;

	/* Scale the columns so that RGB (1,1,1) is the white, Y = 1. */
	rd_color__white_xyz(p->wx, p->wy, w);
	for (int i = 0; i < 3; i++) {
		s[i] = inv[i][0] * w[0] + inv[i][1] * w[1] + inv[i][2] * w[2];
		if (!isfinite(s[i]))
			return -1;
		smax = fmax(smax, fabs(s[i]));
	}
	/* A white on an edge or outside the gamut needs a zero or negative
	 * amount of a primary; relative, so rounding cannot let it through. */
	for (int i = 0; i < 3; i++)
		if (!(s[i] > 1e-9 * smax))
			return -1;
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			m[i][j] = prim[i][j] * s[j];
	return 0;
}

void rd_color_bradford(double src_wx, double src_wy, double dst_wx, double dst_wy,
		       double m[3][3])
{
	const double (*b)[3] = rd_color__bradford_cone;
	double binv[3][3], ws[3], wd[3], scaled[3][3];
	int rc;

	if ((src_wx == dst_wx && src_wy == dst_wy) || !rd_color__white_ok(src_wx, src_wy) ||
	    !rd_color__white_ok(dst_wx, dst_wy)) {
		rd_color__mat3_identity(m);
		return;
	}
	rd_color__white_xyz(src_wx, src_wy, ws);
	rd_color__white_xyz(dst_wx, dst_wy, wd);
	/* B is a fixed, well-conditioned matrix (det 1.94). */
	rc = rd_color__mat3_invert(b, binv);
	assert(rc == 0);
	(void)rc;

	/* diag(cone_dst / cone_src) . B */
	for (int i = 0; i < 3; i++) {
		double cs = b[i][0] * ws[0] + b[i][1] * ws[1] + b[i][2] * ws[2];
		double cd = b[i][0] * wd[0] + b[i][1] * wd[1] + b[i][2] * wd[2];
		for (int j = 0; j < 3; j++)
			scaled[i][j] = cd / cs * b[i][j];
	}
	rd_color__mat3_mul(binv, scaled, m);
}

static int rd_color__primaries_equal(const struct rd_primaries *a, const struct rd_primaries *b)
{
	return a->rx == b->rx && a->ry == b->ry && a->gx == b->gx && a->gy == b->gy &&
	       a->bx == b->bx && a->by == b->by && a->wx == b->wx && a->wy == b->wy;
}

int rd_color_matrix(const struct rd_primaries *src, const struct rd_primaries *dst,
		    double m[3][3])
{
	double npm_src[3][3], npm_dst[3][3], dst_inv[3][3], cat[3][3], t[3][3];

	if (rd_color_npm(src, npm_src) || rd_color_npm(dst, npm_dst) ||
	    rd_color__mat3_invert(npm_dst, dst_inv))
		return -1;
	if (rd_color__primaries_equal(src, dst)) {
		rd_color__mat3_identity(m);
		return 0;
	}
	/* Whites equal: bradford() gives the exact identity, skip it. */
	if (src->wx == dst->wx && src->wy == dst->wy) {
		rd_color__mat3_mul(dst_inv, npm_src, m);
		return 0;
	}
	rd_color_bradford(src->wx, src->wy, dst->wx, dst->wy, cat);
	rd_color__mat3_mul(cat, npm_src, t);
	rd_color__mat3_mul(dst_inv, t, m);
	return 0;
}

/* The table for the rendering spaces */

static pthread_once_t rd_color__table_once = PTHREAD_ONCE_INIT;
static float rd_color__table[RD_SPACE_COUNT][RD_SPACE_COUNT][3][3];
static float rd_color__luma[RD_SPACE_COUNT][3];

static void rd_color__table_init(void)
{
	for (int s = 0; s < RD_SPACE_COUNT; s++) {
		double npm[3][3];
		int rc = rd_color_npm(&rd_color__spaces[s], npm);

		assert(rc == 0);
		(void)rc;
		for (int j = 0; j < 3; j++)
			rd_color__luma[s][j] = (float)npm[1][j];
		for (int d = 0; d < RD_SPACE_COUNT; d++) {
			double m[3][3];

			rc = rd_color_matrix(&rd_color__spaces[s], &rd_color__spaces[d], m);
			assert(rc == 0);
			rd_color__mat3_to_float(m, rd_color__table[s][d]);
		}
	}
}

void rd_color_matrix_space(enum rd_color_space src, enum rd_color_space dst, float m[3][3])
{
	assert((unsigned)src < RD_SPACE_COUNT && (unsigned)dst < RD_SPACE_COUNT);
	if ((unsigned)src >= RD_SPACE_COUNT || (unsigned)dst >= RD_SPACE_COUNT) {
		for (int i = 0; i < 3; i++)
			for (int j = 0; j < 3; j++)
				m[i][j] = i == j ? 1.0f : 0.0f;
		return;
	}
	pthread_once(&rd_color__table_once, rd_color__table_init);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			m[i][j] = rd_color__table[src][dst][i][j];
}

float rd_color_luminance(enum rd_color_space s, rd_vec3 c)
{
	const float *y;

	assert((unsigned)s < RD_SPACE_COUNT);
	if ((unsigned)s >= RD_SPACE_COUNT)
		return 0.0f;
	pthread_once(&rd_color__table_once, rd_color__table_init);
	y = rd_color__luma[s];
	return y[0] * c.x + y[1] * c.y + y[2] * c.z;
}
