/* The sRGB transfer curve (IEC 61966-2-1:1999, section 5.2). color/ */
#include <math.h>
#include <stdint.h>

#include "color.h"

float rd_color_srgb_encode(float x)
{
	if (!(x > 0))
		return 0;
	if (x >= 1)
		return 1;
	return x <= 0.0031308f ? 12.92f * x : 1.055f * powf(x, 1.0f / 2.4f) - 0.055f;
}

float rd_color_srgb_decode(float v)
{
	if (!(v > 0))
		return 0;
	if (v >= 1)
		return 1;
	return v <= 0.04045f ? v / 12.92f : powf((v + 0.055f) / 1.055f, 2.4f);
}

void rd_color_linear_to_srgb8(const struct rd_image_view *in, float scale,
			      struct rd_image_view *out)
{
	for (int y = 0; y < in->height; y++) {
		const float *src = (const float *)(const void *)((const char *)in->data + (size_t)y * in->stride);
		uint8_t *dst = (uint8_t *)out->data + (size_t)y * out->stride;
		for (int x = 0; x < in->width; x++) {
			for (int c = 0; c < 3; c++)
				dst[4 * x + c] = (uint8_t)lrintf(
					255.0f * rd_color_srgb_encode(src[3 * x + c] * scale));
			dst[4 * x + 3] = 255;
		}
	}
}
