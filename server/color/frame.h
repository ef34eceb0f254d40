/* Frames: a resolved linear image through exposure, the baked display LUT,
 * dither and quantisation into the pixel formats the stream carries, with
 * the CTA-861.3 light levels of what was sent. color/ — pure functions over
 * row ranges, so callers split a frame between threads. */
#ifndef RD_COLOR_FRAME_H
#define RD_COLOR_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "color/lut3d.h"

enum rd_frame_format {
	RD_FRAME_RGBA8 = 1, /* 4 bytes: display signal R, G, B, 255 */
	RD_FRAME_RGB10A2,   /* 32-bit little-endian word: R bits 0-9, G 10-19,
			     * B 20-29, A 30-31 (3): the 10-bit PQ of HDR10 */
	RD_FRAME_RGBA16F    /* 4 IEEE half floats: linear signal (scRGB), A 1 */
};

/* Bytes per pixel of a format (0 outside the enum). */
size_t rd_frame_format_bytes(enum rd_frame_format f);
/* "rgba8", "rgb10a2", "rgba16f" (static), or NULL. */
const char *rd_frame_format_name(enum rd_frame_format f);
int rd_frame_format_parse(const char *s, enum rd_frame_format *out);

/* Light levels of the pixels encoded, in cd/m^2 of the signal as sent
 * (PQ decoded; scRGB times 80; SDR: 100 cd/m^2 white through the display
 * curve): max over pixels of max(R, G, B) and the sum of it, for MaxCLL and
 * FALL (= fall_sum / pixels). */
struct rd_frame_levels {
	double max_cll;
	double fall_sum;
	uint64_t pixels;
};

/* Encodes rows [y0, y1) of `rgb` (3 floats a pixel, row 0 at the top,
 * `width` pixels a row, linear in the LUT's rendering space) times
 * `exposure` into `out` (row y at out + y * out_stride). Dither: triangular
 * noise of one quantisation step (RGBA8, RGB10A2) from (x mod 64, y,
 * dither_seed), so a still image does not shimmer between frames that share
 * a seed. levels (may be NULL) is added to. NaN and negative inputs count as
 * 0. */
void rd_frame_encode_rows(const struct rd_lut3d *lut, float exposure, const float *rgb, int width,
			  int y0, int y1, uint32_t dither_seed, enum rd_frame_format fmt, void *out,
			  size_t out_stride, struct rd_frame_levels *levels);

/* Quantises rows [y0, y1) of display signals (3 floats a pixel, 0..1) to
 * RGBA8 (alpha 255) with the frames' dither, or to 16-bit RGB (bits 16;
 * rounded, no dither: a step is 1.5e-5), for images written once (the
 * analytic transform's output). */
void rd_frame_quantise_rows(const float *signal, int width, int y0, int y1, uint32_t dither_seed,
			    int bits, void *out, size_t out_stride);

/* IEEE 754 binary16 from a float, rounded to nearest even; overflow gives
 * infinity, NaN stays NaN. */
uint16_t rd_frame_half(float f);
float rd_frame_half_to_float(uint16_t h);

#endif
