/* PNG files through libpng 1.6: 8-bit RGB (sRGB, or any cICP) and 16-bit
 * RGB with cICP/mDCv/cLLi for HDR out; any PNG back in as 8-bit RGBA or
 * 16-bit RGB with those chunks. encode/ — the only file that includes png.h. */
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

/* Caps on what a file we read may make us allocate (a 1 GiB RGBA8
 * buffer); writes stop at RD_PNG_MAX_WRITE_SIDE. */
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


/* What one write call puts in a file: the pixels in one of two layouts. */
struct png_src {
	int width, height;
	int depth;                       /* 8: rgba8 view, 16: rgb16 */
	const struct rd_image_view *img; /* depth 8 */
	const uint16_t *rgb;             /* depth 16, packed */
	const struct rd_png_hdr *hdr;    /* NULL: see the two writers */
	unsigned char *row;              /* depth 16: width * 6 bytes */
};

static void put_be16(unsigned char *p, unsigned v)
{
	p[0] = (unsigned char)(v >> 8);
	p[1] = (unsigned char)v;
}

static void put_be32(unsigned char *p, uint32_t v)
{
	p[0] = (unsigned char)(v >> 24);
	p[1] = (unsigned char)(v >> 16);
	p[2] = (unsigned char)(v >> 8);
	p[3] = (unsigned char)v;
}

static int cicp_is_srgb(const struct rd_png_cicp *c)
{
	return c->primaries == 1 && c->transfer == 13 && c->matrix == 0 &&
	       c->full_range == 1;
}

/* cICP, mDCv and cLLi as unknown chunks (libpng 1.6.39 knows none of
 * them), placed right after IHDR and the colour chunks libpng writes, so
 * before PLTE and IDAT. The chunk data is copied by libpng. */
static void set_hdr_chunks(png_structp png, png_infop info,
			   const struct rd_png_hdr *hdr)
{
	unsigned char cicp[4], mdcv[24], clli[8];
	png_unknown_chunk ch[3];
	int n = 0;

	memset(ch, 0, sizeof(ch));
	cicp[0] = hdr->cicp.primaries;
	cicp[1] = hdr->cicp.transfer;
	cicp[2] = hdr->cicp.matrix;
	cicp[3] = hdr->cicp.full_range;
	memcpy(ch[n].name, "cICP", 5);
	ch[n].data = cicp;
	ch[n].size = sizeof(cicp);
	ch[n++].location = PNG_HAVE_IHDR;
	if (hdr->has_mdcv) {
		for (int i = 0; i < 8; i++)
			put_be16(mdcv + 2 * i, hdr->mdcv_xy[i]);
		put_be32(mdcv + 16, hdr->mdcv_max_lum);
		put_be32(mdcv + 20, hdr->mdcv_min_lum);
		memcpy(ch[n].name, "mDCv", 5);
		ch[n].data = mdcv;
		ch[n].size = sizeof(mdcv);
		ch[n++].location = PNG_HAVE_IHDR;
	}
	if (hdr->has_clli) {
		put_be32(clli, hdr->max_cll);
		put_be32(clli + 4, hdr->max_fall);
		memcpy(ch[n].name, "cLLi", 5);
		ch[n].data = clli;
		ch[n].size = sizeof(clli);
		ch[n++].location = PNG_HAVE_IHDR;
	}
	/* cICP is not safe-to-copy (its fourth letter is upper case), and
	 * libpng drops such unknown chunks on write unless told otherwise */
	png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_ALWAYS,
				    (png_const_bytep) "cICP\0mDCv\0cLLi\0", 3);
	png_set_unknown_chunks(png, info, ch, n);
}

/* Everything libpng may longjmp out of, in a frame of its own so nothing
 * the caller keeps is modified after setjmp. Returns 0 or -1 (io->msg). */
static int write_png(png_structp png, png_infop info, FILE *fp,
		     const struct png_src *src)
{
	const struct rd_png_hdr *hdr = src->hdr;

	if (setjmp(png_jmpbuf(png)))
		return -1;
	png_init_io(png, fp);
	png_set_IHDR(png, info, (png_uint_32)src->width,
		     (png_uint_32)src->height, src->depth, PNG_COLOR_TYPE_RGB,
		     PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
		     PNG_FILTER_TYPE_DEFAULT);
	/* sRGB-encoded bytes: gAMA and cHRM go along for decoders that
	 * ignore sRGB. Under another cICP they would be a wrong fallback, so
	 * only cICP (which outranks them all) is written. */
	if ((src->depth == 8 && !hdr) || (hdr && cicp_is_srgb(&hdr->cicp)))
		png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
	if (hdr)
		set_hdr_chunks(png, info, hdr);
	png_write_info(png, info);

	if (src->depth == 8) {
		/* Drop the fourth byte of each pixel: RGBA rows in, RGB out. */
		png_set_filler(png, 0, PNG_FILLER_AFTER);
		for (int y = 0; y < src->height; y++)
			png_write_row(png, (png_const_bytep)src->img->data +
						   (size_t)y * src->img->stride);
	} else {
		/* PNG samples are big-endian whatever the host is */
		size_t n = (size_t)src->width * 3;
		for (int y = 0; y < src->height; y++) {
			const uint16_t *in = src->rgb + (size_t)y * n;
			for (size_t i = 0; i < n; i++)
				put_be16(src->row + 2 * i, in[i]);
			png_write_row(png, src->row);
		}
	}
	png_write_end(png, NULL);
	return 0;
}

static enum rd_status check_hdr(const char *path, const struct rd_png_hdr *hdr,
				struct rd_error *err)
{
	if (!hdr)
		return RD_OK;
	/* PNG 3rd edition: RGB only, and the flag is a flag */
	if (hdr->cicp.matrix != 0)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: cICP matrix coefficients "
				    "%u are not 0 (PNG holds RGB only)",
				    path, (unsigned)hdr->cicp.matrix);
	if (hdr->cicp.full_range > 1)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: cICP full-range flag %u "
				    "is not 0 or 1", path,
				    (unsigned)hdr->cicp.full_range);
	return RD_OK;
}

static enum rd_status check_size(const char *path, int w, int h,
				 struct rd_error *err)
{
	if (w < 1 || h < 1 || w > RD_PNG_MAX_WRITE_SIDE ||
	    h > RD_PNG_MAX_WRITE_SIDE)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: size %dx%d is outside "
				    "1..%d", path, w, h, RD_PNG_MAX_WRITE_SIDE);
	return RD_OK;
}

/* The temporary file, libpng, fclose and the rename, for both writers. */
static enum rd_status write_file(const char *path, struct png_src *src,
				 struct rd_error *err)
{
	struct pngio io = {.msg = "", .nomem = 0};
	png_structp png = NULL;
	png_infop info = NULL;
	enum rd_status st;
	FILE *fp = NULL;
	char *tmp = NULL;
	int fd;

	if (src->depth == 16) {
		src->row = rd_malloc((size_t)src->width * 6);
		if (!src->row)
			return rd_error_set(err, RD_ERR_NOMEM,
					    "cannot write %s: out of memory",
					    path);
	}
	fd = rd_encode__open_temp(path, &tmp);
	if (fd < 0) {
		st = rd_error_set(err, errno == ENOMEM ? RD_ERR_NOMEM : RD_ERR_IO,
				  "cannot create %s: %s", path,
				  strerror(errno));
		rd_free(src->row);
		return st;
	}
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
	/* io.nomem after a success: something libpng let go with a warning */
	if (write_png(png, info, fp, src) != 0 || io.nomem) {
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
	rd_free(src->row);
	return RD_OK;

fail:
	if (png)
		png_destroy_write_struct(&png, info ? &info : NULL);
	if (fp)
		fclose(fp);
	unlink(tmp);
	rd_free(tmp);
	rd_free(src->row);
	return st;
}

enum rd_status rd_png_write_rgba8_cicp(const char *path,
				       const struct rd_image_view *img,
				       const struct rd_png_hdr *hdr,
				       struct rd_error *err)
{
	struct png_src src = {0};
	enum rd_status st;

	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "png: no output path");
	if (!img || img->format != RD_PIXEL_RGBA8 || !img->data)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: not an RGBA8 image", path);
	st = check_size(path, img->width, img->height, err);
	if (st != RD_OK)
		return st;
	if (img->stride < (size_t)img->width * 4)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: row stride %zu is less "
				    "than width * 4", path, img->stride);
	st = check_hdr(path, hdr, err);
	if (st != RD_OK)
		return st;
	src.width = img->width;
	src.height = img->height;
	src.depth = 8;
	src.img = img;
	src.hdr = hdr;
	return write_file(path, &src, err);
}

enum rd_status rd_png_write_rgba8(const char *path, const struct rd_image_view *img,
				  struct rd_error *err)
{
	return rd_png_write_rgba8_cicp(path, img, NULL, err);
}

enum rd_status rd_png_write_rgb16(const char *path, int width, int height,
				  const uint16_t *rgb,
				  const struct rd_png_hdr *hdr,
				  struct rd_error *err)
{
	struct png_src src = {0};
	enum rd_status st;

	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "png: no output path");
	if (!rgb)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: no pixels", path);
	st = check_size(path, width, height, err);
	if (st != RD_OK)
		return st;
	st = check_hdr(path, hdr, err);
	if (st != RD_OK)
		return st;
	src.width = width;
	src.height = height;
	src.depth = 16;
	src.rgb = rgb;
	src.hdr = hdr;
	return write_file(path, &src, err);
}

/* The layouts a read can produce. */
enum png_out { OUT_RGBA8, OUT_RGB16 };

static const png_byte hdr_chunk_names[] = "cICP\0mDCv\0cLLi\0";

static size_t out_pixel_bytes(enum png_out out)
{
	return out == OUT_RGBA8 ? 4 : 6;
}

/* Reads the header and sets up every conversion to the out layout. */
static int read_png_header(png_structp png, png_infop info, enum png_out out,
			   int keep_chunks, png_uint_32 *w, png_uint_32 *h,
			   int *passes)
{
	if (setjmp(png_jmpbuf(png)))
		return -1;
	if (keep_chunks)
		png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_ALWAYS,
					    hdr_chunk_names, 3);
	png_read_info(png, info);

	int ct = png_get_color_type(png, info);
	int depth = png_get_bit_depth(png, info);
	int trns = png_get_valid(png, info, PNG_INFO_tRNS) != 0;
	size_t bpp = out_pixel_bytes(out);

	if (ct == PNG_COLOR_TYPE_PALETTE)
		png_set_palette_to_rgb(png);
	if (ct == PNG_COLOR_TYPE_GRAY && depth < 8)
		png_set_expand_gray_1_2_4_to_8(png);
	if (!(ct & PNG_COLOR_MASK_COLOR))
		png_set_gray_to_rgb(png);
	if (out == OUT_RGBA8) {
		if (trns)
			png_set_tRNS_to_alpha(png);
		if (depth == 16)
			png_set_scale_16(png); /* rounds, where strip_16 truncates */
		if (!(ct & PNG_COLOR_MASK_ALPHA) && !trns)
			png_set_add_alpha(png, 0xff, PNG_FILLER_AFTER);
	} else {
		if (depth < 16)
			png_set_expand_16(png); /* v * 257 */
		if (ct & PNG_COLOR_MASK_ALPHA)
			png_set_strip_alpha(png);
	}
	*passes = png_set_interlace_handling(png);
	png_read_update_info(png, info);

	*w = png_get_image_width(png, info);
	*h = png_get_image_height(png, info);
	if (png_get_bit_depth(png, info) != (out == OUT_RGBA8 ? 8 : 16) ||
	    png_get_channels(png, info) != (out == OUT_RGBA8 ? 4 : 3) ||
	    png_get_rowbytes(png, info) != (size_t)*w * bpp)
		png_error(png, "unsupported pixel layout");
	return 0;
}

static int read_png_pixels(png_structp png, png_infop info,
			   unsigned char *buf, size_t rowbytes, png_uint_32 h,
			   int passes)
{
	if (setjmp(png_jmpbuf(png)))
		return -1;
	/* Interlaced images: each pass fills in more of the same rows. */
	for (int pass = 0; pass < passes; pass++)
		for (png_uint_32 y = 0; y < h; y++)
			png_read_row(png, buf + (size_t)y * rowbytes, NULL);
	/* into info, so chunks after IDAT join the unknown-chunk list */
	png_read_end(png, info);
	return 0;
}

static void copy_chunks(png_structp png, png_infop info,
			struct rd_png_chunks *out)
{
	png_unknown_chunkp uc = NULL;
	int n = png_get_unknown_chunks(png, info, &uc);

	out->n = 0;
	for (int i = 0; i < n && out->n < RD_PNG_MAX_CHUNKS; i++) {
		struct rd_png_chunk *c = &out->chunk[out->n++];
		size_t keep = uc[i].size < sizeof(c->data) ? uc[i].size
							   : sizeof(c->data);
		memcpy(c->type, uc[i].name, 4);
		c->type[4] = '\0';
		memset(c->data, 0, sizeof(c->data));
		if (keep)
			memcpy(c->data, uc[i].data, keep);
		c->len = uc[i].size;
		/* libpng keeps the highest of IHDR / PLTE / AFTER_IDAT seen */
		c->before_plte = uc[i].location == PNG_HAVE_IHDR;
		c->before_idat = !(uc[i].location & PNG_AFTER_IDAT);
	}
}

/* Both readers: the file, libpng, the cap and the buffer. */
static enum rd_status read_file(const char *path, enum png_out out,
				unsigned char **pixels, png_uint_32 *wp,
				png_uint_32 *hp, struct rd_png_chunks *chunks,
				struct rd_error *err)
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

	if (read_png_header(png, info, out, chunks != NULL, &w, &h,
			    &passes) != 0) {
		st = png_fail(err, &io, "read", path);
		goto fail;
	}
	if ((uint64_t)w * h > RD_PNG_MAX_PIXELS) {
		st = rd_error_set(err, RD_ERR_IO,
				  "cannot read %s: %ux%u is too large", path,
				  (unsigned)w, (unsigned)h);
		goto fail;
	}
	buf = rd_malloc((size_t)w * h * out_pixel_bytes(out));
	if (!buf) {
		st = rd_error_set(err, RD_ERR_NOMEM,
				  "cannot read %s: out of memory", path);
		goto fail;
	}
	if (read_png_pixels(png, info, buf, (size_t)w * out_pixel_bytes(out),
			    h, passes) != 0) {
		st = png_fail(err, &io, "read", path);
		goto fail;
	}
	/* libpng drops an ancillary chunk it cannot allocate with only a
	 * warning; a caller asking for chunks would never know */
	if (io.nomem) {
		st = png_fail(err, &io, "read", path);
		goto fail;
	}
	if (chunks)
		copy_chunks(png, info, chunks);

	png_destroy_read_struct(&png, &info, NULL);
	fclose(fp);
	*pixels = buf;
	*wp = w;
	*hp = h;
	return RD_OK;

fail:
	if (png)
		png_destroy_read_struct(&png, info ? &info : NULL, NULL);
	fclose(fp);
	rd_free(buf);
	return st;
}

enum rd_status rd_png_read_rgba8(const char *path, unsigned char **rgba,
				 int *width, int *height, struct rd_error *err)
{
	png_uint_32 w = 0, h = 0;
	enum rd_status st;

	if (!rgba || !width || !height)
		return rd_error_set(err, RD_ERR_INPUT, "png: no output");
	*rgba = NULL;
	*width = *height = 0;
	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "png: no input path");
	st = read_file(path, OUT_RGBA8, rgba, &w, &h, NULL, err);
	if (st != RD_OK)
		return st;
	*width = (int)w;
	*height = (int)h;
	return RD_OK;
}

enum rd_status rd_png_read_rgb16(const char *path, uint16_t **rgb, int *width,
				 int *height, struct rd_png_chunks *chunks,
				 struct rd_error *err)
{
	unsigned char *buf = NULL;
	png_uint_32 w = 0, h = 0;
	enum rd_status st;

	if (!rgb || !width || !height)
		return rd_error_set(err, RD_ERR_INPUT, "png: no output");
	*rgb = NULL;
	*width = *height = 0;
	if (chunks)
		chunks->n = 0;
	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "png: no input path");
	st = read_file(path, OUT_RGB16, &buf, &w, &h, chunks, err);
	if (st != RD_OK)
		return st;
	/* big-endian samples to host order, in place (rd_malloc's memory is
	 * aligned for any type) */
	uint16_t *px = (uint16_t *)(void *)buf;
	for (size_t i = 0, n = (size_t)w * h * 3; i < n; i++)
		px[i] = (uint16_t)(buf[2 * i] << 8 | buf[2 * i + 1]);
	*rgb = px;
	*width = (int)w;
	*height = (int)h;
	return RD_OK;
}

const struct rd_png_chunk *rd_png_chunks_find(const struct rd_png_chunks *c,
					      const char *type)
{
	for (int i = 0; c && type && i < c->n; i++)
		if (!strcmp(c->chunk[i].type, type))
			return &c->chunk[i];
	return NULL;
}
