/* Colour spaces of the colour pipeline: primaries, RGB->XYZ (SMPTE RP 177),
 * Bradford adaptation and RGB->RGB matrices. core/ — pure functions shared by
 * scene/ (colours into the rendering space) and color/ (display transforms). */
#ifndef RD_CORE_COLORSPACE_H
#define RD_CORE_COLORSPACE_H

#include "core/vec.h"

/* The rendering spaces. All are linear; whites are D65 except ACEScg and
 * AP0, which use the ACES white (x 0.32168, y 0.33767, about D60). */
enum rd_color_space {
	RD_SPACE_REC709,  /* sRGB / Rec.709 primaries, D65 */
	RD_SPACE_ACESCG,  /* ACES AP1, ACES white */
	RD_SPACE_AP0,     /* ACES2065-1, ACES white */
	RD_SPACE_REC2020, /* Rec.2020 / Rec.2100, D65 */
	RD_SPACE_P3D65,   /* Display P3 primaries, D65 */
	RD_SPACE_COUNT
};

/* CIE 1931 xy of the red, green and blue primaries and of the white. */
struct rd_primaries {
	double rx, ry, gx, gy, bx, by, wx, wy;
};

/* The canonical lower-case name ("rec709", "acescg", "ap0", "rec2020",
 * "p3d65"), or NULL for a value outside the enum. Static storage. */
const char *rd_color_space_name(enum rd_color_space s);

/* Parses a space name, case-insensitively: the canonical names plus the
 * aliases "srgb", "ap1" and "aces2065-1". Returns 0 and sets *out, or -1
 * (and leaves *out alone) for NULL or an unknown name. */
int rd_color_space_parse(const char *name, enum rd_color_space *out);

/* The chromaticities of a space (static storage), or NULL outside the enum. */
const struct rd_primaries *rd_color_space_primaries(enum rd_color_space s);

/* The normalised primary matrix (RGB->XYZ, column vectors: XYZ = m . RGB),
 * scaled so that RGB (1,1,1) is the white with Y = 1 (SMPTE RP 177).
 * Returns 0, or -1 with m untouched when the primaries are degenerate:
 * a non-finite value, a white with y <= 0, collinear primaries, or a white
 * that is not a positive mix of the primaries. */
int rd_color_npm(const struct rd_primaries *p, double m[3][3]);

/* The Bradford chromatic adaptation (XYZ->XYZ) from white (src_wx, src_wy)
 * to white (dst_wx, dst_wy): m = B^-1 . diag(B.W_dst / B.W_src) . B, with
 * Bradford's cone matrix B. Exactly the identity when the whites are equal,
 * and also (as a safe fallback) when a white has y <= 0 or is not finite. */
void rd_color_bradford(double src_wx, double src_wy, double dst_wx,
		       double dst_wy, double m[3][3]);

/* RGB_src -> RGB_dst: NPM_dst^-1 . [Bradford src white -> dst white] . NPM_src,
 * the Bradford step only when the whites differ. Exactly the identity when
 * *src and *dst are equal field by field. Returns 0, or -1 with m untouched
 * when either set of primaries is degenerate (see rd_color_npm). */
int rd_color_matrix(const struct rd_primaries *src,
		    const struct rd_primaries *dst, double m[3][3]);

/* The same for two rendering spaces, rounded to float for the renderer.
 * Computed once (pthread_once) for every pair; thread-safe and does not
 * allocate. A value outside the enum is a caller bug (assert); without
 * asserts it gives the identity. */
void rd_color_matrix_space(enum rd_color_space src, enum rd_color_space dst,
			   float m[3][3]);

/* Y of a linear RGB colour in space s (the middle row of its NPM): with RGB
 * in cd/m^2 relative to white, the result is in cd/m^2 too, and (1,1,1)
 * gives 1 in every space. Uses the same once-computed table. */
float rd_color_luminance(enum rd_color_space s, rd_vec3 c);

/* out = m . c (column vector). */
static inline rd_vec3 rd_color_apply(const float m[3][3], rd_vec3 c)
{
	return rd_v3(m[0][0] * c.x + m[0][1] * c.y + m[0][2] * c.z,
		     m[1][0] * c.x + m[1][1] * c.y + m[1][2] * c.z,
		     m[2][0] * c.x + m[2][1] * c.y + m[2][2] * c.z);
}

/* Helpers shared inside color/ (double 3x3). out may alias a or b. */
void rd_color__mat3_mul(const double a[3][3], const double b[3][3],
			double out[3][3]);
/* Returns 0, or -1 with out untouched when a is singular or not finite. */
int rd_color__mat3_invert(const double a[3][3], double out[3][3]);
/* Rounds each element to float. */
void rd_color__mat3_to_float(const double a[3][3], float out[3][3]);

#endif
