/* The image view that crosses stages (render -> color -> encode). core/ */
#ifndef RD_CORE_IMAGE_H
#define RD_CORE_IMAGE_H

#include <stddef.h>
#include <stdint.h>

enum rd_pixel_format {
	RD_PIXEL_RGB32F = 1, /* 3 floats per pixel, linear */
	RD_PIXEL_RGBA8,      /* 4 bytes per pixel, display-encoded */
	RD_PIXEL_R32F        /* 1 float per pixel */
};

/* A borrowed view of pixels: row 0 is the top of the image; stride is in
 * bytes between the starts of consecutive rows. */
struct rd_image_view {
	int width, height;
	size_t stride;
	enum rd_pixel_format format;
	void *data;
};

static inline size_t rd_pixel_format_bytes(enum rd_pixel_format f)
{
	switch (f) {
	case RD_PIXEL_RGB32F: return 12;
	case RD_PIXEL_RGBA8: return 4;
	case RD_PIXEL_R32F: return 4;
	}
	return 0;
}

/* Chromaticities of a colour space (CIE xy), as an EXR file records them. */
struct rd_chromaticities {
	float red_x, red_y, green_x, green_y, blue_x, blue_y, white_x, white_y;
};

/* Rec.709 / sRGB primaries with a D65 white (ITU-R BT.709-6, table 1). */
#define RD_CHROMA_REC709                                                      \
	((struct rd_chromaticities){0.640f, 0.330f, 0.300f, 0.600f, 0.150f,   \
				    0.060f, 0.3127f, 0.3290f})

#endif
