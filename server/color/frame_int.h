/* Internals shared by frame.c and its AVX2 path. color/ */
#ifndef RD_COLOR_FRAME_INT_H
#define RD_COLOR_FRAME_INT_H

#include "frame.h"

/* The six (x, y) offsets of the dither's noise patterns for a seed. */
void rd_frame__dither_offsets(uint32_t seed, float off[6][2]);

/* Tests set this to compare the scalar loop with the AVX2 path. */
extern int rd_frame__scalar_only;

/* Whether this CPU runs the AVX2 + FMA + F16C path (checked once). */
int rd_frame__have_avx2(void);

/* Encodes rows [y0, y1) as rd_frame_encode_rows does, the largest multiple
 * of 8 pixels of each row: RGBA8 and RGB10A2 with a LUT that has node16,
 * RGBA16F with an scRGB LUT. Returns the pixels done a row (0: none, the
 * format or LUT has no AVX2 path); the caller encodes the rest. levels
 * (nonzero: wanted) feeds *max_cll and *fall; nits is the format's code ->
 * cd/m^2 table (RGBA8, RGB10A2). */
int rd_frame__encode_avx2(const struct rd_lut3d *lut, float exposure, const float *rgb, int width,
			  int y0, int y1, const float off[6][2], enum rd_frame_format fmt, void *out,
			  size_t out_stride, int levels, const float *nits, double *max_cll,
			  double *fall);

/* The display signal (3 floats a pixel, like rgb) that the AVX2 path
 * quantises, for rows [y0, y1): what its error against the analytic
 * transform is measured on (tests, bench). Returns the pixels done a row
 * (0: no AVX2 or no node16). */
int rd_frame__signal_avx2(const struct rd_lut3d *lut, float exposure, const float *rgb, int width,
			  int y0, int y1, float *out);

#endif
