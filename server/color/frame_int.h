/* Internals shared by frame.c and its AVX2 path. color/ */
#ifndef RD_COLOR_FRAME_INT_H
#define RD_COLOR_FRAME_INT_H

#include "frame.h"

/* The six (x, y) offsets of the dither's noise patterns for a seed. */
void rd_frame__dither_offsets(uint32_t seed, float off[6][2]);

/* Tests set this to compare the scalar loop with the AVX2 path. */
extern int rd_frame__scalar_only;

/* Whether this CPU runs the AVX2 + FMA path (checked once). */
int rd_frame__have_avx2(void);

/* Encodes the largest multiple of 8 pixels of row y (RGBA8 or RGB10A2) as
 * rd_frame_encode_rows does, from src (the row's first pixel) into row;
 * returns the pixels done. nits (code -> cd/m^2, NULL: no levels) feeds
 * *max_cll and *fall. */
int rd_frame__encode_avx2(const struct rd_lut3d *lut, float exposure, const float *src, int width,
			  int y, const float off[6][2], enum rd_frame_format fmt, unsigned char *row,
			  const float *nits, double *max_cll, double *fall);

#endif
