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

/* The double-precision sampler below (init, sample, solid angle) is the
 * reference: the renderer samples through rd_sphrect_fast_* on a light's
 * stored frame, and tests/unit/render/test_sphrect_fast.c holds the fast
 * path to it. */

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

/* The fast path, for the light sampler: the rectangle's frame taken from
 * the light (struct rd_light_frame, scene/scene.h: made once per light,
 * not per point, the same bits as init's frame), the solid angle as the
 * argument of one product of four complex numbers, and atan2 and sincos by
 * the polynomials below instead of libm; about 2.3 times fewer
 * instructions than init + sample. It declines (returns 0) where init
 * would, but for rounding at the thresholds; its solid angle is within
 * 3e-14 sr plus 1e-13 relative of init's (3e-8 relative at 1e-6 sr), and
 * its (s, t) for the same (u, v) are the same floats as the reference
 * sampler's or an ulp off, up to 1e-6 off where the map is steep (points
 * near the plane, u or v at 0 or 1). tests/unit/render/test_sphrect_fast.c
 * measures all three. */
struct rd_light_frame;

/* The solid angle of the light with frame f and corner `corner`, seen from
 * o, as rd_sphrect_fast_sample stores it (bit-identical: one noinline
 * function computes both), or 0 where that declines. Pure; any thread. */
float rd_sphrect_fast_solid_angle(const struct rd_light_frame *f, rd_vec3 o,
				  rd_vec3 corner);

/* Samples the light by solid angle at o with (u, v) in [0,1]^2: returns 1
 * and the point's (s, t) in [0,1]^2 (the point is corner + s e1 + t e2)
 * and *solid_angle > 0, whose inverse is the point's direction's pdf; or
 * returns 0 with *solid_angle = 0 where solid-angle sampling declines
 * (not a rectangle, o (almost) in its plane, non-finite input, below
 * RD_SPHRECT_MIN_SOLID_ANGLE): the caller samples by area. No NaN or inf
 * comes out for any input. Pure; any thread. */
int rd_sphrect_fast_sample(const struct rd_light_frame *f, rd_vec3 o,
			   rd_vec3 corner, float u, float v, float *s,
			   float *t, float *solid_angle);

/* The fast path four lanes at a time, for the light sampler's batches
 * (render/light.c, rd_light_sample8): lane l asks about the light
 * with frame f[l] and corner (cx, cy, cz)[l], seen from (ox, oy, oz)[l],
 * sampled with (u, v)[l]; the lanes may hold different lights. Structure
 * of arrays, so rows of the renderer's float arrays fill it by copies.
 * Of a lane not in `lanes` f is not read and the floats are read but
 * ignored (copy an active lane's there: garbage is harmless but may be
 * slow, as denormals are). */
struct rd_sphrect_lanes {
	const struct rd_light_frame *f[4];
	float ox[4], oy[4], oz[4];
	float cx[4], cy[4], cz[4];
	float u[4], v[4];
};

/* rd_sphrect_fast_sample for the lanes in `lanes` (bits 0..3): lane l's
 * s[l], t[l] and solid_angle[l] are the bits rd_sphrect_fast_sample
 * writes for that lane's inputs (the failure path's s = u, t = v, sa = 0
 * included), and bit l of the result is set where it returns 1. Lanes not
 * in `lanes` are neither written nor set. In AVX2 where the CPU has it
 * (the scalar code's double operations, in its order, lane by lane: the
 * same roundings), else the scalar function lane by lane. Bit-identical to
 * the scalar code in a build without FMA contraction (the default: no
 * -march); with -mfma or -march=native the scalar code may contract and
 * these lanes do not. Pure; any thread. */
unsigned rd_sphrect_fast_sample4(const struct rd_sphrect_lanes *in,
				 unsigned lanes, float s[4], float t[4],
				 float solid_angle[4]);

/* rd_sphrect_fast_solid_angle for the lanes in `lanes` (u and v unused):
 * solid_angle[l] its bits, bit l of the result set where it is > 0;
 * otherwise as rd_sphrect_fast_sample4. */
unsigned rd_sphrect_fast_solid_angle4(const struct rd_sphrect_lanes *in,
				      unsigned lanes, float solid_angle[4]);

/* The fast path's trigonometry (internal; declared for the tests).
 * atan2 of (y, x) != (0, 0), finite: within 3e-14 relative plus 5e-16
 * absolute of the true angle (a degree-17 polynomial on a sixteenth of the
 * circle). sincos of a in [-pi/4, 2 pi + pi/4]: within 1e-14 absolute. */
double rd_sphrect__atan2(double y, double x);
void rd_sphrect__sincos(double a, double *s, double *c);
/* rd_sphrect_fast_solid_angle before its rounding to float (tests) */
double rd_sphrect__fast_solid_angle(const struct rd_light_frame *f, rd_vec3 o,
				    rd_vec3 corner);

#endif
