/* Resolution scale: an image rendered at a fraction of the output size,
 * brought up to it by bilinear interpolation. color/ */
#ifndef RD_COLOR_UPSCALE_H
#define RD_COLOR_UPSCALE_H

#include "core/err.h"
#include "core/image.h"

/* The render size for an output of `out` pixels at scale s (0 < s <= 1):
 * round(out * s), at least 1. */
int rd_upscale_size(int out, double s);

/* Bilinear resampling of RGB32F `in` to RGB32F `out` (any sizes; pixel
 * centres aligned: output pixel x samples input (x + 0.5) w_in / w_out -
 * 0.5, clamped at the edges). Rows [y0, y1) of out only, so threads can
 * split a frame. Views must not overlap. RD_ERR_INPUT for wrong formats. */
enum rd_status rd_upscale_rows(const struct rd_image_view *in, struct rd_image_view *out, int y0,
			       int y1, struct rd_error *err);

#endif
