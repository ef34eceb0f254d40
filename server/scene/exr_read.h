/* EXR files read into float planes through the OpenEXR C API: environment
 * maps and float textures (scene/texture.c), and the tests that read back
 * what encode/ wrote. scene/ — a loader. */
#ifndef RD_SCENE_EXR_READ_H
#define RD_SCENE_EXR_READ_H

#include <stddef.h>

#include "core/err.h"
#include "core/image.h"

#define RD_EXR_MAX_ATTRS 8
struct rd_exr_read_attr {
	char name[64];
	char value[2048]; /* truncated */
};

/* An EXR read into float planes (every channel converted to float): part 0,
 * its data window, row 0 at the top. */
struct rd_exr_image {
	int nattrs; /* string attributes of the header, the first RD_EXR_MAX_ATTRS */
	struct rd_exr_read_attr attrs[RD_EXR_MAX_ATTRS];
	int width, height;
	int nchannels;
	char (*names)[64];  /* nchannels names */
	float **planes;     /* nchannels planes of width * height floats */
	int has_chroma;
	struct rd_chromaticities chroma;
};

/* Reads path into out (owned by the caller: rd_exr_image_release). Scanline
 * files only; tiled and deep ones are RD_ERR_IO with a message saying so,
 * as is a damaged file. */
enum rd_status rd_exr_read(const char *path, struct rd_exr_image *out,
			   struct rd_error *err);
/* The same for a file already in memory (size bytes at data); name is for
 * the messages. An image whose planes would take more than max_floats
 * floats (0: the reader's own cap, 2^30) is RD_ERR_IO before anything is
 * allocated: a small compressed file can describe a huge image. */
enum rd_status rd_exr_read_memory(const void *data, size_t size, const char *name,
				  size_t max_floats, struct rd_exr_image *out,
				  struct rd_error *err);
/* The plane of the channel called name, or NULL. */
const float *rd_exr_image_plane(const struct rd_exr_image *img, const char *name);
void rd_exr_image_release(struct rd_exr_image *img);

/* Whether size bytes at data start as an OpenEXR file does (its magic
 * number, 20000630 little-endian: OpenEXR file layout, "Magic Number"). */
int rd_exr_is_exr(const void *data, size_t size);

#endif
