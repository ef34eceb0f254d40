/* Solid-angle sampling of a rectangular area light seen from a shading point:
 * Urena, Fajardo, King, "An Area-Preserving Parametrization for Spherical
 * Rectangles" (EGSR 2013); the solid angle as the turn of the product of
 * its edges' rotations (van Oosterom and Strackee's triangle formula taken
 * round the four edges). render/ — light sampling; no allocation. */
#ifndef RD_RENDER_SPHRECT_H
#define RD_RENDER_SPHRECT_H

#include "core/vec.h"

/* Below this solid angle (steradians) init declines: the rectangle is then
 * small enough that area sampling is as good, and the sampler, whose angles
 * carry a rounding of about 1e-16 rad, resolves u only to about 1e-16 / S. */
#define RD_SPHRECT_MIN_SOLID_ANGLE 1e-6
/* A point closer to the rectangle's plane than this times its longer side
 * counts as in the plane (edge-on: nothing to sample by solid angle). */
#define RD_SPHRECT_MIN_HEIGHT 1e-6

/* The rectangle as seen from one point. Fill with rd_sphrect_init; the
 * fields after solid_angle are private. Plain data: copy freely, no release. */
struct rd_sphrect {
	float solid_angle; /* steradians; 0 when init returned 0 */

	rd_vec3 corner, ex, ey;
	int ok;
	/* the paper's local frame: x along ex, y along ey, o at the origin */
	double x0, x1, y0, y1, z0; /* z0 < 0: mirrored when seen from behind */
	double exl, eyl;
	double b0, b1, n0y; /* n0y = sqrt(1 - b0^2) */
	double e0, e1;      /* 1 - |b0|, 1 - |b1| */
	double ck, sk; /* cos and sin of the paper's k = 2 pi - g2 - g3 */
	double s;      /* the solid angle in double */
};

/* Sets up sampling of the rectangle corner + s*ex + t*ey (s, t in [0,1],
 * ex perpendicular to ey, |cos| <= 1e-3) seen from o, from either side:
 * one atan2 and no other trig.
 * Returns 1 when solid-angle sampling is usable; returns 0, with
 * solid_angle = 0, when the rectangle is degenerate or not a rectangle, an
 * input is not finite, o is (almost) in its plane, or the solid angle is
 * below RD_SPHRECT_MIN_SOLID_ANGLE: the caller then samples by area (which
 * rd_sphrect_sample does for such an sr). Pure; any thread. */
int rd_sphrect_init(struct rd_sphrect *sr, rd_vec3 o, rd_vec3 corner,
		    rd_vec3 ex, rd_vec3 ey);

/* A point on the rectangle for (u, v) in [0,1]^2, uniformly distributed in
 * solid angle at o (one sincos): the pdf of the direction normalize(p - o)
 * is 1 / sr->solid_angle per steradian. The point is built as
 * corner + s*ex + t*ey with s, t clamped to [0, 1], so it lies on the
 * rectangle to float rounding and is never NaN for finite inputs. When init
 * returned 0 it is corner + u*ex + v*ey (uniform by area). */
rd_vec3 rd_sphrect_sample(const struct rd_sphrect *sr, float u, float v);

/* As rd_sphrect_sample, also giving the point's (s, t) (for textured
 * lights); s_out and t_out may be NULL. */
rd_vec3 rd_sphrect_sample_st(const struct rd_sphrect *sr, float u, float v,
			     float *s_out, float *t_out);

/* The solid angle that rd_sphrect_init would store (bit-identical: the same
 * code computes both), for the pdf of a direction that reached the light by
 * BSDF sampling: 1/solid_angle when it is > 0, else the area pdf (init
 * declined; the light sampler used area sampling too). Cheaper than init:
 * it skips the sampler's setup. Pure; any thread. */
float rd_sphrect_solid_angle(rd_vec3 o, rd_vec3 corner, rd_vec3 ex, rd_vec3 ey);

#endif
