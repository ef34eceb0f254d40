/* PNG files through libpng 1.6: 8-bit RGB with an sRGB chunk out, any PNG
 * back in as 8-bit RGBA. encode/ — the only file that includes png.h. */
#include "encode.h"
#include "encode_int.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <png.h>

#include "core/mem.h"

/* Caps on what a file may make us allocate (a 1 GiB RGBA8 buffer). */
#define RD_PNG_MAX_SIDE 65536
#define RD_PNG_MAX_PIXELS ((uint64_t)1 << 28)

/* Per-call state that libpng's callbacks fill in. */
struct pngio {
	char msg[160];
	int nomem;
};

static void pngio_error(png_structp png, png_const_charp msg)
{
	struct pngio *io = png_get_error_ptr(png);

	if (io)
		snprintf(io->msg, sizeof(io->msg), "%s", msg ? msg : "error");
	png_longjmp(png, 1);
}

/* Warnings (a bad ancillary chunk, say) are not failures; keep stderr quiet. */
static void pngio_warning(png_structp png, png_const_charp msg)
{
	(void)png;
	(void)msg;
}

static png_voidp pngio_malloc(png_structp png, png_alloc_size_t size)
{
	void *p = rd_malloc(size);

	if (!p) {
		struct pngio *io = png_get_mem_ptr(png);
		if (io)
			io->nomem = 1;
	}
	return p;
}

static void pngio_free(png_structp png, png_voidp p)
{
	(void)png;
	rd_free(p);
}

/* libpng's own reader says only "Read Error"; say which. */
static void pngio_read(png_structp png, png_bytep data, size_t len)
{
	FILE *fp = png_get_io_ptr(png);

	if (fread(data, 1, len, fp) != len)
		png_error(png, ferror(fp) ? strerror(errno)
					  : "unexpected end of file");
}

static enum rd_status png_fail(struct rd_error *err, const struct pngio *io,
			       const char *verb, const char *path)
{
	return rd_error_set(err, io->nomem ? RD_ERR_NOMEM : RD_ERR_IO,
			    "cannot %s %s: %s", verb, path,
			    io->nomem ? "out of memory" : io->msg);
}


/* Everything libpng may longjmp out of, in a frame of its own so nothing
 * the caller keeps is modified after setjmp. Returns 0 or -1 (io->msg). */
static int write_png(png_structp png, png_infop info, FILE *fp,
		     const struct rd_image_view *img)
{
	if (setjmp(png_jmpbuf(png)))
		return -1;
	png_init_io(png, fp);
	png_set_IHDR(png, info, (png_uint_32)img->width,
		     (png_uint_32)img->height, 8, PNG_COLOR_TYPE_RGB,
		     PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
		     PNG_FILTER_TYPE_DEFAULT);
	/* The bytes are already sRGB-encoded; gAMA and cHRM go along for
	 * decoders that ignore sRGB. */
	png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
	png_write_info(png, info);
	/* Drop the fourth byte of each pixel: RGBA rows in, RGB out. */
	png_set_filler(png, 0, PNG_FILLER_AFTER);
	for (int y = 0; y < img->height; y++)
		png_write_row(png, (png_const_bytep)img->data +
					   (size_t)y * img->stride);
	png_write_end(png, NULL);
	return 0;
}

enum rd_status rd_png_write_rgba8(const char *path, const struct rd_image_view *img,
				  struct rd_error *err)
{
	struct pngio io = {.msg = "", .nomem = 0};
	png_structp png = NULL;
	png_infop info = NULL;
	enum rd_status st;
	FILE *fp = NULL;
	char *tmp = NULL;
	int fd;

	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "png: no output path");
	if (!img || img->format != RD_PIXEL_RGBA8 || !img->data)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: not an RGBA8 image", path);
	if (img->width < 1 || img->height < 1 ||
	    img->width > RD_PNG_MAX_SIDE || img->height > RD_PNG_MAX_SIDE)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: size %dx%d is outside "
				    "1..%d", path, img->width, img->height,
				    RD_PNG_MAX_SIDE);
	if (img->stride < (size_t)img->width * 4)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: row stride %zu is less "
				    "than width * 4", path, img->stride);

	fd = rd_encode__open_temp(path, &tmp);
	if (fd < 0)
		return rd_error_set(err, errno == ENOMEM ? RD_ERR_NOMEM : RD_ERR_IO,
				    "cannot create %s: %s", path,
				    strerror(errno));
	fp = fdopen(fd, "wb");
	if (!fp) {
		st = rd_error_set(err, RD_ERR_IO, "cannot create %s: %s", path,
				  strerror(errno));
		close(fd);
		goto fail;
	}

	png = png_create_write_struct_2(PNG_LIBPNG_VER_STRING, &io,
					pngio_error, pngio_warning, &io,
					pngio_malloc, pngio_free);
	if (png)
		info = png_create_info_struct(png);
	if (!png || !info) {
		st = rd_error_set(err, RD_ERR_NOMEM,
				  "cannot write %s: out of memory", path);
		goto fail;
	}
	if (write_png(png, info, fp, img) != 0) {
		st = png_fail(err, &io, "write", path);
		goto fail;
	}
	png_destroy_write_struct(&png, &info);

	/* fclose flushes: a full disk shows up here, not in png_write_row */
	int werr = ferror(fp);
	int cerr = fclose(fp);
	fp = NULL;
	if (werr || cerr) {
		st = rd_error_set(err, RD_ERR_IO, "cannot write %s: %s", path,
				  cerr ? strerror(errno) : "write error");
		goto fail;
	}
	if (rename(tmp, path) != 0) {
		st = rd_error_set(err, RD_ERR_IO, "cannot write %s: %s", path,
				  strerror(errno));
		goto fail;
	}
	rd_free(tmp);
	return RD_OK;

fail:
	if (png)
		png_destroy_write_struct(&png, info ? &info : NULL);
	if (fp)
		fclose(fp);
	unlink(tmp);
	rd_free(tmp);
	return st;
}

/* Reads the header and sets up every conversion to 8-bit RGBA. */
static int read_png_header(png_structp png, png_infop info, png_uint_32 *w,
			   png_uint_32 *h, int *passes)
{
	if (setjmp(png_jmpbuf(png)))
		return -1;
	png_read_info(png, info);

	int ct = png_get_color_type(png, info);
	int depth = png_get_bit_depth(png, info);
	int trns = png_get_valid(png, info, PNG_INFO_tRNS) != 0;

	if (ct == PNG_COLOR_TYPE_PALETTE)
		png_set_palette_to_rgb(png);
	if (ct == PNG_COLOR_TYPE_GRAY && depth < 8)
		png_set_expand_gray_1_2_4_to_8(png);
	if (trns)
		png_set_tRNS_to_alpha(png);
	if (depth == 16)
		png_set_scale_16(png); /* rounds, where strip_16 truncates */
	if (!(ct & PNG_COLOR_MASK_COLOR))
		png_set_gray_to_rgb(png);
	if (!(ct & PNG_COLOR_MASK_ALPHA) && !trns)
		png_set_add_alpha(png, 0xff, PNG_FILLER_AFTER);
	*passes = png_set_interlace_handling(png);
	png_read_update_info(png, info);

	*w = png_get_image_width(png, info);
	*h = png_get_image_height(png, info);
	if (png_get_bit_depth(png, info) != 8 ||
	    png_get_channels(png, info) != 4 ||
	    png_get_rowbytes(png, info) != (size_t)*w * 4)
		png_error(png, "unsupported pixel layout");
	return 0;
}

static int read_png_pixels(png_structp png, unsigned char *buf, png_uint_32 w,
			   png_uint_32 h, int passes)
{
	if (setjmp(png_jmpbuf(png)))
		return -1;
	/* Interlaced images: each pass fills in more of the same rows. */
	for (int pass = 0; pass < passes; pass++)
		for (png_uint_32 y = 0; y < h; y++)
			png_read_row(png, buf + (size_t)y * w * 4, NULL);
	png_read_end(png, NULL);
	return 0;
}

enum rd_status rd_png_read_rgba8(const char *path, unsigned char **rgba,
				 int *width, int *height, struct rd_error *err)
{
	struct pngio io = {.msg = "", .nomem = 0};
	png_structp png = NULL;
	png_infop info = NULL;
	unsigned char sig[8];
	unsigned char *buf = NULL;
	png_uint_32 w = 0, h = 0;
	enum rd_status st;
	int passes = 1;
	FILE *fp;
	size_t n;

	if (!rgba || !width || !height)
		return rd_error_set(err, RD_ERR_INPUT, "png: no output");
	*rgba = NULL;
	*width = *height = 0;
	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "png: no input path");

	fp = fopen(path, "rbe");
	if (!fp)
		return rd_error_set(err, RD_ERR_IO, "cannot open %s: %s", path,
				    strerror(errno));
	n = fread(sig, 1, sizeof(sig), fp);
	if (ferror(fp)) {
		st = rd_error_set(err, RD_ERR_IO, "cannot read %s: %s", path,
				  strerror(errno));
		goto fail;
	}
	if (n != sizeof(sig) || png_sig_cmp(sig, 0, sizeof(sig)) != 0) {
		st = rd_error_set(err, RD_ERR_IO,
				  "cannot read %s: not a PNG file", path);
		goto fail;
	}

	png = png_create_read_struct_2(PNG_LIBPNG_VER_STRING, &io,
				       pngio_error, pngio_warning, &io,
				       pngio_malloc, pngio_free);
	if (png)
		info = png_create_info_struct(png);
	if (!png || !info) {
		st = rd_error_set(err, RD_ERR_NOMEM,
				  "cannot read %s: out of memory", path);
		goto fail;
	}
	png_set_read_fn(png, fp, pngio_read);
	png_set_sig_bytes(png, sizeof(sig));
	png_set_user_limits(png, RD_PNG_MAX_SIDE, RD_PNG_MAX_SIDE);

	if (read_png_header(png, info, &w, &h, &passes) != 0) {
		st = png_fail(err, &io, "read", path);
		goto fail;
	}
	if ((uint64_t)w * h > RD_PNG_MAX_PIXELS) {
		st = rd_error_set(err, RD_ERR_IO,
				  "cannot read %s: %ux%u is too large", path,
				  (unsigned)w, (unsigned)h);
		goto fail;
	}
	buf = rd_malloc((size_t)w * h * 4);
	if (!buf) {
		st = rd_error_set(err, RD_ERR_NOMEM,
				  "cannot read %s: out of memory", path);
		goto fail;
	}
	if (read_png_pixels(png, buf, w, h, passes) != 0) {
		st = png_fail(err, &io, "read", path);
		goto fail;
	}

	png_destroy_read_struct(&png, &info, NULL);
	fclose(fp);
	*rgba = buf;
	*width = (int)w;
	*height = (int)h;
	return RD_OK;

fail:
	if (png)
		png_destroy_read_struct(&png, info ? &info : NULL, NULL);
	fclose(fp);
	rd_free(buf);
	return st;
}
