/* The colour pipeline: pure functions from linear radiance to display
 * signals. color/ — for now only the sRGB transfer curve (IEC 61966-2-1). */
#ifndef RD_COLOR_H
#define RD_COLOR_H

#include "core/image.h"

/* sRGB encoding of a linear value in [0, 1] (values outside are clamped):
 * 12.92 x below 0.0031308, else 1.055 x^(1/2.4) - 0.055. */
float rd_color_srgb_encode(float linear);
/* Its inverse, for a signal in [0, 1]. */
float rd_color_srgb_decode(float signal);

/* Converts a linear RGB32F view to RGBA8 with exposure scale `scale`, a
 * plain clamp and the sRGB curve (rounded to nearest; alpha 255). Both views
 * must have the same size. NaN becomes 0. */
void rd_color_linear_to_srgb8(const struct rd_image_view *linear, float scale,
			      struct rd_image_view *out);

#endif
