/* Image files: EXR through the OpenEXR C API, PNG through libpng.
 * encode/ — the last stage before bytes leave the process. */
#ifndef RD_ENCODE_H
#define RD_ENCODE_H

#include <stddef.h>
#include <stdint.h>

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

/* A string attribute of an EXR header (name and value copied). */
struct rd_exr_attr {
	const char *name, *value;
};

/* rd_exr_write plus string attributes in the header. */
enum rd_status rd_exr_write_attrs(const char *path, int width, int height,
				  const struct rd_exr_channel *channels, int nchannels,
				  const struct rd_chromaticities *chroma,
				  const struct rd_exr_attr *attrs, int nattrs,
				  struct rd_error *err);

/* PNG colour signalling beyond sRGB, for HDR stills (PNG 3rd edition):
 * a cICP chunk (ITU-T H.273 code points) and optionally mDCv and cLLi, all
 * written before PLTE and IDAT. The values are already in the chunks'
 * integer units (color/hdrmeta.h's rd_hdrmeta_to_png makes them). */
struct rd_png_cicp {
	uint8_t primaries;  /* 1 BT.709, 9 BT.2020, 12 P3-D65 */
	uint8_t transfer;   /* 1 BT.709, 8 linear, 13 sRGB, 16 PQ, 18 HLG */
	uint8_t matrix;     /* must be 0 (RGB) */
	uint8_t full_range; /* 0 or 1 */
};

/* Rec.2100 PQ full range, and sRGB */
#define RD_PNG_CICP_PQ2020 ((struct rd_png_cicp){9, 16, 0, 1})
#define RD_PNG_CICP_SRGB ((struct rd_png_cicp){1, 13, 0, 1})

struct rd_png_hdr {
	struct rd_png_cicp cicp; /* always written */
	int has_mdcv;
	uint16_t mdcv_xy[8];     /* R x,y, G x,y, B x,y, W x,y; 0.00002 */
	uint32_t mdcv_max_lum;   /* 0.0001 cd/m^2 */
	uint32_t mdcv_min_lum;   /* 0.0001 cd/m^2 */
	int has_clli;
	uint32_t max_cll, max_fall; /* 0.0001 cd/m^2 */
};

/* The largest width or height the writers accept (the scene's resolution
 * cap). */
#define RD_PNG_MAX_WRITE_SIDE 16384

/* Writes an 8-bit RGBA view (format RD_PIXEL_RGBA8) as an 8-bit RGB PNG with
 * an sRGB chunk (plus gAMA and cHRM); alpha is dropped. Written to a
 * temporary name and renamed. rd_png_write_rgba8_cicp(path, img, NULL, err). */
enum rd_status rd_png_write_rgba8(const char *path, const struct rd_image_view *img,
				  struct rd_error *err);

/* The same with colour chunks: hdr NULL writes sRGB/gAMA/cHRM as above;
 * otherwise hdr's cICP (and mDCv, cLLi where asked), plus sRGB/gAMA/cHRM
 * for older decoders only when the cICP is RD_PNG_CICP_SRGB.
 * Returns RD_OK, RD_ERR_INPUT (NULL, wrong format, size outside
 * 1..RD_PNG_MAX_WRITE_SIDE, short stride, cICP matrix not 0 or range not
 * 0/1), RD_ERR_IO or RD_ERR_NOMEM, with a message naming path. */
enum rd_status rd_png_write_rgba8_cicp(const char *path,
				       const struct rd_image_view *img,
				       const struct rd_png_hdr *hdr,
				       struct rd_error *err);

/* Writes a 16-bit RGB PNG from rgb: width * height * 3 samples, row 0 at
 * the top, in host byte order (borrowed for the call). hdr NULL: no colour
 * chunks at all (the samples mean what the caller says they mean);
 * otherwise as rd_png_write_rgba8_cicp. Written to a temporary name and renamed; errors
 * as rd_png_write_rgba8_cicp. */
enum rd_status rd_png_write_rgb16(const char *path, int width, int height,
				  const uint16_t *rgb,
				  const struct rd_png_hdr *hdr,
				  struct rd_error *err);

/* Reads an 8-bit RGB or RGBA PNG into *rgba (4 bytes a pixel, caller frees
 * with rd_free). */
enum rd_status rd_png_read_rgba8(const char *path, unsigned char **rgba,
				 int *width, int *height, struct rd_error *err);

/* Ancillary chunks read back as bytes, for tests and tools: cICP, mDCv and
 * cLLi, in file order. */
#define RD_PNG_MAX_CHUNKS 8
struct rd_png_chunk {
	char type[5];
	unsigned char data[32]; /* the first 32 bytes */
	size_t len;             /* the chunk's full data length */
	int before_plte;        /* found before PLTE and IDAT */
	int before_idat;        /* found before IDAT */
};
struct rd_png_chunks {
	int n;
	struct rd_png_chunk chunk[RD_PNG_MAX_CHUNKS];
};

/* Reads any PNG as 16-bit RGB in host order into *rgb (3 samples a pixel,
 * caller frees with rd_free; 8-bit samples v become v * 257, alpha is
 * dropped) and, when chunks is non-NULL, its cICP, mDCv and cLLi chunks.
 * Errors as rd_png_read_rgba8. */
enum rd_status rd_png_read_rgb16(const char *path, uint16_t **rgb, int *width,
				 int *height, struct rd_png_chunks *chunks,
				 struct rd_error *err);
/* The first chunk of that type in c, or NULL. */
const struct rd_png_chunk *rd_png_chunks_find(const struct rd_png_chunks *c,
					      const char *type);

#endif
