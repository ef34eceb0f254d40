/* Bilinear upscaling for the resolution scale. color/ */
#include "upscale.h"

#include <math.h>

int rd_upscale_size(int out, double s)
{
	long v = lround((double)out * s);
	return v < 1 ? 1 : v > out ? out : (int)v;
}

enum rd_status rd_upscale_rows(const struct rd_image_view *in, struct rd_image_view *out, int y0,
			       int y1, struct rd_error *err)
{
	if (in->format != RD_PIXEL_RGB32F || out->format != RD_PIXEL_RGB32F || in->width < 1 ||
	    in->height < 1 || out->width < 1 || out->height < 1 || !in->data || !out->data)
		return rd_error_set(err, RD_ERR_INPUT, "upscale: views must be non-empty RGB32F");
	double sx = (double)in->width / out->width, sy = (double)in->height / out->height;
	for (int y = y0 < 0 ? 0 : y0; y < y1 && y < out->height; y++) {
		double fy = (y + 0.5) * sy - 0.5;
		fy = fy < 0 ? 0 : fy > in->height - 1 ? in->height - 1 : fy;
		int iy = (int)fy, iy1 = iy + 1 < in->height ? iy + 1 : iy;
		float ty = (float)(fy - iy);
		const float *r0 = (const float *)(const void *)((const char *)in->data + (size_t)iy * in->stride);
		const float *r1 = (const float *)(const void *)((const char *)in->data + (size_t)iy1 * in->stride);
		float *o = (float *)(void *)((char *)out->data + (size_t)y * out->stride);
		for (int x = 0; x < out->width; x++) {
			double fx = (x + 0.5) * sx - 0.5;
			fx = fx < 0 ? 0 : fx > in->width - 1 ? in->width - 1 : fx;
			int ix = (int)fx, ix1 = ix + 1 < in->width ? ix + 1 : ix;
			float tx = (float)(fx - ix);
			for (int c = 0; c < 3; c++) {
				float a = r0[3 * ix + c] + tx * (r0[3 * ix1 + c] - r0[3 * ix + c]);
				float b = r1[3 * ix + c] + tx * (r1[3 * ix1 + c] - r1[3 * ix + c]);
				o[3 * x + c] = a + ty * (b - a);
			}
		}
	}
	return RD_OK;
}
