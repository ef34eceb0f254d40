/* Image files: EXR through the OpenEXR C API, PNG through libpng.
 * encode/ — the last stage before bytes leave the process. */
#ifndef RD_ENCODE_H
#define RD_ENCODE_H

#include <stddef.h>

#include "core/err.h"
#include "core/image.h"

/* One float32 channel to write: data[y * row_stride + x * pixel_stride] (in
 * floats), row 0 at the top. name is copied. */
struct rd_exr_channel {
	const char *name;
	const float *data;
	size_t pixel_stride; /* in floats */
	size_t row_stride;   /* in floats */
};

/* Writes a scanline float32 EXR (ZIP compression) with the given channels
 * and a chromaticities attribute (NULL: none). The file is written to a
 * temporary name and renamed, so readers never see half a file.
 * Returns RD_OK, or RD_ERR_IO / RD_ERR_INPUT with a message naming path. */
enum rd_status rd_exr_write(const char *path, int width, int height,
			    const struct rd_exr_channel *channels, int nchannels,
			    const struct rd_chromaticities *chroma,
			    struct rd_error *err);

/* An EXR read back into float planes (every channel converted to float). */
struct rd_exr_image {
	int width, height;
	int nchannels;
	char (*names)[64];  /* nchannels names */
	float **planes;     /* nchannels planes of width * height floats */
	int has_chroma;
	struct rd_chromaticities chroma;
};

/* Reads path into out (owned by the caller: rd_exr_image_release). */
enum rd_status rd_exr_read(const char *path, struct rd_exr_image *out,
			   struct rd_error *err);
/* The plane of the channel called name, or NULL. */
const float *rd_exr_image_plane(const struct rd_exr_image *img, const char *name);
void rd_exr_image_release(struct rd_exr_image *img);

/* Writes an 8-bit RGBA view (format RD_PIXEL_RGBA8) as an 8-bit RGB PNG with
 * an sRGB chunk; alpha is dropped. Written to a temporary name and renamed. */
enum rd_status rd_png_write_rgba8(const char *path, const struct rd_image_view *img,
				  struct rd_error *err);

/* Reads an 8-bit RGB or RGBA PNG into *rgba (4 bytes a pixel, caller frees
 * with rd_free). */
enum rd_status rd_png_read_rgba8(const char *path, unsigned char **rgba,
				 int *width, int *height, struct rd_error *err);

#endif
