/* A 3D LUT baked from a prepared ACES output transform, for frames: the
 * analytic path costs a few hundred ns a pixel in double precision, the LUT
 * a tetrahedral interpolation. color/ — the shaper is the float's own bit
 * pattern (piecewise linear in log2 between powers of two), used for baking
 * and lookup alike, so the grid needs no transcendental function per pixel.
 * tests/unit/color/test_lut3d.c and tests/bench measure its error against
 * rd_aces_apply. */
#ifndef RD_COLOR_LUT3D_H
#define RD_COLOR_LUT3D_H

#include <stdint.h>
#include <string.h>

#include "color/aces.h"
#include "core/err.h"

/* Grid points per axis by default: 65 (4.4 MB of float RGBA, 2.2 MB of
 * 16-bit nodes). */
#define RD_LUT3D_SIZE 65
/* The input domain, in linear rendering-space units after exposure (0.18 is
 * mid grey): 2^-17 .. 2^13, 30 stops; the RRT's own curve spans 0.18 *
 * 2^-15 .. 0.18 * 2^18. Values below (and negatives) read the first plane,
 * values above the last. */
#define RD_LUT3D_LOG2_LO (-17)
#define RD_LUT3D_LOG2_HI 13

struct rd_lut3d {
	int n;           /* grid points per axis */
	uint32_t lo_bits; /* float bits of 2^LOG2_LO */
	float scale;     /* (n - 1) / (bits(hi) - bits(lo)) */
	float *node;     /* n^3 nodes of 4 floats (display signal RGB, pad),
			  * index (b * n + g) * n + r */
	/* the same nodes as 16-bit fixed point for the AVX2 frame encoder:
	 * round(signal * 65535) - 32768, so that signed 16-bit multiplies
	 * (pmaddwd) take them (the bias cancels: the weights sum to a
	 * constant); R G B 0, one 64-bit load a node, half the cache of the
	 * floats. 16 bytes spare at the end: a node may be read by a 128-bit
	 * load. NULL for scRGB, whose signal leaves 0..1 */
	int16_t *node16;
	/* cd/m^2 of every 8-bit code (nits[0..255]) and 10-bit code
	 * (nits[256..1279]) of the display signal, for the frames' light
	 * levels; NULL for scRGB */
	float *nits;
	/* what it was baked from */
	struct rd_aces aces;
};

/* Allocates an n-point LUT for transform a (copied) without baking it.
 * 2 <= n <= 129. */
enum rd_status rd_lut3d_init(struct rd_lut3d *l, const struct rd_aces *a, int n,
			     struct rd_error *err);
/* Bakes the blue planes [b0, b1) (rd_aces_apply at every node); split the
 * planes between threads to bake in parallel. */
void rd_lut3d_bake(struct rd_lut3d *l, int b0, int b1);
/* init + bake on the calling thread. */
enum rd_status rd_lut3d_build(struct rd_lut3d *l, const struct rd_aces *a, int n,
			      struct rd_error *err);
void rd_lut3d_release(struct rd_lut3d *l);

/* The display light (cd/m^2) of display signal s of the LUT's display:
 * PQ decoded; scRGB times 80; SDR: 100 cd/m^2 white through the display
 * curve (s clamped to 0..1). */
double rd_lut3d_signal_nits(const struct rd_lut3d *l, double s);

/* The input value of grid index i along an axis. */
float rd_lut3d_node_value(const struct rd_lut3d *l, int i);

/* The fractional grid coordinate of x (clamped to [0, n - 1]). */
static inline float rd_lut3d__coord(const struct rd_lut3d *l, float x)
{
	uint32_t b;
	float c;
	if (!(x > 0.0f))
		return 0.0f; /* also NaN */
	memcpy(&b, &x, sizeof(b));
	if (b <= l->lo_bits)
		return 0.0f;
	c = (float)(b - l->lo_bits) * l->scale;
	return c < (float)(l->n - 1) ? c : (float)(l->n - 1);
}

/* Tetrahedral interpolation of the display signal for linear RGB in
 * (exposure already applied). */
static inline void rd_lut3d_apply(const struct rd_lut3d *l, const float in[3], float out[3])
{
	float fr = rd_lut3d__coord(l, in[0]), fg = rd_lut3d__coord(l, in[1]);
	float fb = rd_lut3d__coord(l, in[2]);
	int n = l->n;
	int ir = (int)fr, ig = (int)fg, ib = (int)fb;
	if (ir > n - 2)
		ir = n - 2;
	if (ig > n - 2)
		ig = n - 2;
	if (ib > n - 2)
		ib = n - 2;
	float dr = fr - (float)ir, dg = fg - (float)ig, db = fb - (float)ib;
	size_t sr = 4, sg = 4 * (size_t)n, sb = 4 * (size_t)n * (size_t)n;
	const float *c000 = l->node + (size_t)ib * sb + (size_t)ig * sg + (size_t)ir * sr;
	const float *c111 = c000 + sr + sg + sb;
	const float *a, *b;
	float w0, w1, w2, w3;
	/* the tetrahedron of the unit cube that holds (dr, dg, db) */
	if (dr >= dg) {
		if (dg >= db) {        /* r > g > b */
			a = c000 + sr; b = c000 + sr + sg;
			w0 = 1 - dr; w1 = dr - dg; w2 = dg - db; w3 = db;
		} else if (dr >= db) { /* r > b > g */
			a = c000 + sr; b = c000 + sr + sb;
			w0 = 1 - dr; w1 = dr - db; w2 = db - dg; w3 = dg;
		} else {               /* b > r > g */
			a = c000 + sb; b = c000 + sr + sb;
			w0 = 1 - db; w1 = db - dr; w2 = dr - dg; w3 = dg;
		}
	} else {
		if (db >= dg) {        /* b > g > r */
			a = c000 + sb; b = c000 + sg + sb;
			w0 = 1 - db; w1 = db - dg; w2 = dg - dr; w3 = dr;
		} else if (db >= dr) { /* g > b > r */
			a = c000 + sg; b = c000 + sg + sb;
			w0 = 1 - dg; w1 = dg - db; w2 = db - dr; w3 = dr;
		} else {               /* g > r > b */
			a = c000 + sg; b = c000 + sr + sg;
			w0 = 1 - dg; w1 = dg - dr; w2 = dr - db; w3 = db;
		}
	}
	for (int k = 0; k < 3; k++)
		out[k] = w0 * c000[k] + w1 * a[k] + w2 * b[k] + w3 * c111[k];
}

#endif
