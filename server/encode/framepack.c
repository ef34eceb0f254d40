/* Frame messages: the 128-byte header written and read byte by byte, the
 * payload bounds, the delta filters, and the encoder and decoder objects
 * that drive zstd.c and jpeg.c. encode/ — layout in protocol/frame.md. */
#include "framepack.h"

#include <stdlib.h>
#include <string.h>

#include "core/mem.h"
#include "core/time.h"

/* Pixel words are read and written in host order by color/frame.c and by
 * the filters here; the wire is little-endian, so the host must be too. */
#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "framepack.c assumes a little-endian host"
#endif

/* A band of RGBA16F pixels, the most a band holds. */
#define SCRATCH_BYTES ((size_t)RD_FRAMEPACK_BAND_PIXELS * 8)
#define ROW_BYTES ((size_t)RD_FRAMEPACK_MAX_SIDE * 8)
#define ZSTD_LEVEL_MIN (-7)
#define ZSTD_LEVEL_MAX 19

struct rd_framepack_enc {
	struct rd_framepack__zenc *zstd;
	struct rd_framepack__jenc *jpeg;
	unsigned char *scratch; /* SCRATCH_BYTES, then a row of ROW_BYTES */
};

struct rd_framepack_dec {
	struct rd_framepack__zdec *zstd;
	struct rd_framepack__jdec *jpeg;
	unsigned char *scratch; /* SCRATCH_BYTES */
};

size_t rd_framepack_format_bytes(enum rd_framepack_format f)
{
	switch (f) {
	case RD_FRAMEPACK_RGBA8: return 4;
	case RD_FRAMEPACK_RGB10A2: return 4;
	case RD_FRAMEPACK_RGBA16F: return 8;
	}
	return 0;
}

const char *rd_framepack_encoding_name(enum rd_framepack_encoding e)
{
	switch (e) {
	case RD_FRAMEPACK_ZSTD: return "zstd";
	case RD_FRAMEPACK_DELTA_ZSTD: return "delta-zstd";
	case RD_FRAMEPACK_JPEG: return "jpeg";
	}
	return NULL;
}

const char *rd_framepack_filter_name(enum rd_framepack_filter f)
{
	static const char *const names[] = {"none", "sub", "up", "avg", "paeth"};
	return (unsigned)f < sizeof(names) / sizeof(names[0]) ? names[f] : NULL;
}

/* Little-endian stores and loads */

static void put16(unsigned char *p, uint16_t v)
{
	p[0] = (unsigned char)v;
	p[1] = (unsigned char)(v >> 8);
}

static void put32(unsigned char *p, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		p[i] = (unsigned char)(v >> (8 * i));
}

static void put64(unsigned char *p, uint64_t v)
{
	for (int i = 0; i < 8; i++)
		p[i] = (unsigned char)(v >> (8 * i));
}

static void putf(unsigned char *p, float f)
{
	uint32_t u;
	memcpy(&u, &f, sizeof(u));
	put32(p, u);
}

static uint16_t get16(const unsigned char *p) { return (uint16_t)(p[0] | p[1] << 8); }

static uint32_t get32(const unsigned char *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get64(const unsigned char *p) { return get32(p) | (uint64_t)get32(p + 4) << 32; }

static float getf(const unsigned char *p)
{
	uint32_t u = get32(p);
	float f;
	memcpy(&f, &u, sizeof(f));
	return f;
}

/* Header */

void rd_framepack_header_write(const struct rd_frame_header *h,
			       unsigned char out[RD_FRAME_HEADER_BYTES])
{
	size_t n = strnlen(h->session, RD_FRAME_SESSION_BYTES);

	memset(out, 0, RD_FRAME_HEADER_BYTES);
	memcpy(out, RD_FRAME_MAGIC, 4);
	put16(out + 4, RD_FRAME_VERSION);
	put16(out + 6, RD_FRAME_HEADER_BYTES);
	memcpy(out + 8, h->session, n);
	put64(out + 40, h->sequence);
	put64(out + 48, h->edit_seq);
	put32(out + 56, h->width);
	put32(out + 60, h->height);
	out[64] = (unsigned char)h->format;
	out[65] = h->transfer;
	out[66] = h->primaries;
	out[67] = (unsigned char)h->encoding;
	out[68] = (unsigned char)h->filter;
	out[69] = (unsigned char)h->level;
	put16(out + 70, h->flags);
	put32(out + 72, h->spp_min);
	putf(out + 76, h->spp_mean);
	putf(out + 80, h->error);
	putf(out + 84, h->render_ms);
	putf(out + 88, h->encode_ms);
	put32(out + 92, h->payload_bytes);
	put32(out + 96, h->raw_bytes);
	for (int i = 0; i < 8; i++)
		put16(out + 100 + 2 * i, h->mdcv_xy[i]);
	put32(out + 116, h->mdcv_max_lum);
	put32(out + 120, h->mdcv_min_lum);
	put16(out + 124, h->max_cll);
	put16(out + 126, h->max_fall);
}

static int side_ok(uint64_t s) { return s >= 1 && s <= RD_FRAMEPACK_MAX_SIDE; }

static int session_ok(const char *s, size_t n)
{
	size_t i = 0;
	while (i < n && s[i])
		if ((unsigned char)s[i] < 0x21 || (unsigned char)s[i++] > 0x7e)
			return 0;
	while (i < n)
		if (s[i++])
			return 0;
	return 1;
}

/* What the reader checks of a parsed header, and the encoder of what it
 * is about to write. */
static enum rd_status header_check(const struct rd_frame_header *h, struct rd_error *err)
{
	size_t bpp = rd_framepack_format_bytes(h->format);

	if (!side_ok(h->width) || !side_ok(h->height))
		return rd_error_set(err, RD_ERR_INPUT, "frame header: size %ux%u outside 1..%d",
				    (unsigned)h->width, (unsigned)h->height, RD_FRAMEPACK_MAX_SIDE);
	if (!bpp)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: unknown pixel format %d",
				    (int)h->format);
	if (!rd_framepack_encoding_name(h->encoding))
		return rd_error_set(err, RD_ERR_INPUT, "frame header: unknown encoding %d",
				    (int)h->encoding);
	if (h->encoding == RD_FRAMEPACK_JPEG && h->format != RD_FRAMEPACK_RGBA8)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: jpeg of a format other than rgba8");
	if (h->encoding == RD_FRAMEPACK_DELTA_ZSTD ? (unsigned)h->filter > RD_FRAMEPACK_FILTER_PAETH
						   : h->filter != RD_FRAMEPACK_FILTER_NONE)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: filter %d with encoding %s",
				    (int)h->filter, rd_framepack_encoding_name(h->encoding));
	if ((uint64_t)h->raw_bytes != (uint64_t)h->width * h->height * bpp)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: raw size %u is not %ux%ux%zu",
				    (unsigned)h->raw_bytes, (unsigned)h->width, (unsigned)h->height,
				    bpp);
	if (h->payload_bytes >
	    rd_framepack_bound(h->format, (int)h->width, (int)h->height, h->encoding))
		return rd_error_set(err, RD_ERR_INPUT, "frame header: payload of %u bytes over the bound",
				    (unsigned)h->payload_bytes);
	return RD_OK;
}

enum rd_status rd_framepack_header_read(const unsigned char *buf, size_t len,
					struct rd_frame_header *out, struct rd_error *err)
{
	struct rd_frame_header h;
	enum rd_status st;

	if (!buf || !out)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: no buffer");
	if (len < 8)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: truncated (%zu bytes)", len);
	if (memcmp(buf, RD_FRAME_MAGIC, 4) != 0)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: bad magic");
	memset(&h, 0, sizeof(h));
	h.version = get16(buf + 4);
	h.header_bytes = get16(buf + 6);
	if (h.version != RD_FRAME_VERSION)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: unsupported version %u",
				    (unsigned)h.version);
	if (h.header_bytes < RD_FRAME_HEADER_BYTES)
		return rd_error_set(err, RD_ERR_INPUT, "frame header: header size %u under %d",
				    (unsigned)h.header_bytes, RD_FRAME_HEADER_BYTES);
	if (len < h.header_bytes)
		return rd_error_set(err, RD_ERR_INPUT,
				    "frame header: truncated (%zu of %u bytes)", len,
				    (unsigned)h.header_bytes);
	if (!session_ok((const char *)buf + 8, RD_FRAME_SESSION_BYTES))
		return rd_error_set(err, RD_ERR_INPUT, "frame header: bad session id");
	memcpy(h.session, buf + 8, RD_FRAME_SESSION_BYTES);
	h.sequence = get64(buf + 40);
	h.edit_seq = get64(buf + 48);
	h.width = get32(buf + 56);
	h.height = get32(buf + 60);
	h.format = (enum rd_framepack_format)buf[64];
	h.transfer = buf[65];
	h.primaries = buf[66];
	h.encoding = (enum rd_framepack_encoding)buf[67];
	h.filter = (enum rd_framepack_filter)buf[68];
	h.level = (int8_t)buf[69];
	h.flags = get16(buf + 70);
	h.spp_min = get32(buf + 72);
	h.spp_mean = getf(buf + 76);
	h.error = getf(buf + 80);
	h.render_ms = getf(buf + 84);
	h.encode_ms = getf(buf + 88);
	h.payload_bytes = get32(buf + 92);
	h.raw_bytes = get32(buf + 96);
	for (int i = 0; i < 8; i++)
		h.mdcv_xy[i] = get16(buf + 100 + 2 * i);
	h.mdcv_max_lum = get32(buf + 116);
	h.mdcv_min_lum = get32(buf + 120);
	h.max_cll = get16(buf + 124);
	h.max_fall = get16(buf + 126);
	if ((st = header_check(&h, err)))
		return st;
	*out = h;
	return RD_OK;
}

enum rd_status rd_framepack_message_parse(const unsigned char *buf, size_t len,
					  struct rd_frame_header *out,
					  const unsigned char **payload, struct rd_error *err)
{
	enum rd_status st = rd_framepack_header_read(buf, len, out, err);

	if (st)
		return st;
	if ((uint64_t)out->header_bytes + out->payload_bytes != len)
		return rd_error_set(err, RD_ERR_INPUT,
				    "frame message: %zu bytes, the header says %u + %u", len,
				    (unsigned)out->header_bytes, (unsigned)out->payload_bytes);
	if (payload)
		*payload = buf + out->header_bytes;
	return RD_OK;
}

int rd_framepack_band_rows(int width)
{
	return width >= 1 && width <= RD_FRAMEPACK_MAX_SIDE ? RD_FRAMEPACK_BAND_PIXELS / width : 0;
}

size_t rd_framepack_bound(enum rd_framepack_format fmt, int width, int height,
			  enum rd_framepack_encoding enc)
{
	size_t bpp = rd_framepack_format_bytes(fmt);

	if (!bpp || width < 1 || height < 1 || width > RD_FRAMEPACK_MAX_SIDE ||
	    height > RD_FRAMEPACK_MAX_SIDE)
		return 0;
	switch (enc) {
	case RD_FRAMEPACK_ZSTD:
	case RD_FRAMEPACK_DELTA_ZSTD:
		return rd_framepack__zstd_bound((size_t)width * (size_t)height * bpp);
	case RD_FRAMEPACK_JPEG:
		return fmt == RD_FRAMEPACK_RGBA8 ? rd_framepack__jpeg_bound(width, height) : 0;
	}
	return 0;
}

size_t rd_framepack_message_bound(enum rd_framepack_format fmt, int width, int height,
				  enum rd_framepack_encoding enc)
{
	size_t n = rd_framepack_bound(fmt, width, height, enc);
	return n ? RD_FRAME_HEADER_BYTES + n : 0;
}

void rd_framepack_params_default(struct rd_framepack_params *p)
{
	memset(p, 0, sizeof(*p));
	p->encoding = RD_FRAMEPACK_ZSTD;
	p->level = 1;
	p->literals = 0;
	p->filter = RD_FRAMEPACK_FILTER_AVG;
	p->quality = 90;
	p->subsamp = RD_FRAMEPACK_SUBSAMP_420;
}

/* Encoder and decoder objects */

enum rd_status rd_framepack_enc_create(struct rd_framepack_enc **out, struct rd_error *err)
{
	struct rd_framepack_enc *e;
	enum rd_status st;

	if (!out)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: no output pointer");
	*out = NULL;
	e = rd_calloc(1, sizeof(*e));
	if (!e)
		return rd_error_set(err, RD_ERR_NOMEM, "framepack: out of memory");
	if ((st = rd_framepack__zenc_create(&e->zstd, err)) ||
	    (st = rd_framepack__jenc_create(&e->jpeg, err)))
		goto fail;
	e->scratch = rd_malloc(SCRATCH_BYTES + ROW_BYTES);
	if (!e->scratch) {
		st = rd_error_set(err, RD_ERR_NOMEM, "framepack: out of memory");
		goto fail;
	}
	*out = e;
	return RD_OK;
fail:
	rd_framepack_enc_destroy(e);
	return st;
}

void rd_framepack_enc_destroy(struct rd_framepack_enc *e)
{
	if (!e)
		return;
	rd_framepack__zenc_destroy(e->zstd);
	rd_framepack__jenc_destroy(e->jpeg);
	rd_free(e->scratch);
	rd_free(e);
}

enum rd_status rd_framepack_dec_create(struct rd_framepack_dec **out, struct rd_error *err)
{
	struct rd_framepack_dec *d;
	enum rd_status st;

	if (!out)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: no output pointer");
	*out = NULL;
	d = rd_calloc(1, sizeof(*d));
	if (!d)
		return rd_error_set(err, RD_ERR_NOMEM, "framepack: out of memory");
	if ((st = rd_framepack__zdec_create(&d->zstd, err)) ||
	    (st = rd_framepack__jdec_create(&d->jpeg, err)))
		goto fail;
	d->scratch = rd_malloc(SCRATCH_BYTES);
	if (!d->scratch) {
		st = rd_error_set(err, RD_ERR_NOMEM, "framepack: out of memory");
		goto fail;
	}
	*out = d;
	return RD_OK;
fail:
	rd_framepack_dec_destroy(d);
	return st;
}

void rd_framepack_dec_destroy(struct rd_framepack_dec *d)
{
	if (!d)
		return;
	rd_framepack__zdec_destroy(d->zstd);
	rd_framepack__jdec_destroy(d->jpeg);
	rd_free(d->scratch);
	rd_free(d);
}

/* Delta filters
 *
 * Samples are unsigned: RGBA8 bytes, RGBA16F 16-bit words (the halves' bit
 * patterns), RGB10A2's fields. A residual is the sample minus its
 * prediction modulo the sample's range, so the filter is exactly
 * reversible; predictions use the original values on both sides (the
 * decoder has them: it reconstructs left to right, top to bottom). The row
 * above row 0 and the pixel left of x = 0 are zero, as in PNG. The residual
 * pixels (in the format's own layout) of each band of rows then go out as
 * byte planes: byte 0 of every pixel of the band, then byte 1, ... A plane
 * of a band is one zstd block (RD_FRAMEPACK_BAND_PIXELS bytes), so each
 * block holds bytes of one kind and gets a Huffman table of its own: 15-40%
 * fewer bytes than interleaved residuals on rendered frames (measured in
 * tests/bench/RESULTS.md). Every (format, filter) pair is its own loop:
 * both are constants once the kernels are inlined. */

#define AI inline __attribute__((always_inline))

/* The row above the first: zeros. Never written. */
static unsigned char zero_row[RD_FRAMEPACK_MAX_SIDE * 8];

static AI unsigned paeth(unsigned a, unsigned b, unsigned c)
{
	int p = (int)a + (int)b - (int)c;
	int pa = abs(p - (int)a), pb = abs(p - (int)b), pc = abs(p - (int)c);
	if (pa <= pb && pa <= pc)
		return a;
	return pb <= pc ? b : c;
}

static AI unsigned predict(int f, unsigned a, unsigned b, unsigned c)
{
	switch (f) {
	case RD_FRAMEPACK_FILTER_NONE: return 0;
	case RD_FRAMEPACK_FILTER_SUB: return a;
	case RD_FRAMEPACK_FILTER_UP: return b;
	case RD_FRAMEPACK_FILTER_AVG: return (a + b) >> 1;
	default: return paeth(a, b, c);
	}
}

static AI unsigned ld16(const unsigned char *p)
{
	uint16_t v;
	memcpy(&v, p, sizeof(v));
	return v;
}

static AI void st16(unsigned char *p, unsigned v)
{
	uint16_t u = (uint16_t)v;
	memcpy(p, &u, sizeof(u));
}

static AI uint32_t ld32(const unsigned char *p)
{
	uint32_t v;
	memcpy(&v, p, sizeof(v));
	return v;
}

static AI void st32(unsigned char *p, uint32_t v) { memcpy(p, &v, sizeof(v)); }

static AI uint64_t ld64(const unsigned char *p)
{
	uint64_t v;
	memcpy(&v, p, sizeof(v));
	return v;
}

static AI void st64(unsigned char *p, uint64_t v) { memcpy(p, &v, sizeof(v)); }

/* RGB10A2 words field by field (SWAR): H is the top bit of each field, L
 * the bottom one. x - y and x + y wrap inside each field; the average is
 * floor((a + b) / 2) per field. */
#define F10_H 0xa0080200u
#define F10_L 0x40100401u

static AI uint32_t f10_sub(uint32_t x, uint32_t y)
{
	return ((x | F10_H) - (y & ~F10_H)) ^ ((x ^ ~y) & F10_H);
}

static AI uint32_t f10_add(uint32_t x, uint32_t y)
{
	return ((x & ~F10_H) + (y & ~F10_H)) ^ ((x ^ y) & F10_H);
}

static AI uint32_t f10_avg(uint32_t a, uint32_t b) { return (a & b) + (((a ^ b) & ~F10_L) >> 1); }

static AI uint32_t f10_predict(int f, uint32_t a, uint32_t b, uint32_t c)
{
	uint32_t p = 0;
	switch (f) {
	case RD_FRAMEPACK_FILTER_NONE: return 0;
	case RD_FRAMEPACK_FILTER_SUB: return a;
	case RD_FRAMEPACK_FILTER_UP: return b;
	case RD_FRAMEPACK_FILTER_AVG: return f10_avg(a, b);
	default:
		for (int k = 0; k < 4; k++) {
			unsigned sh = 10u * (unsigned)k, m = k < 3 ? 1023u : 3u;
			p |= paeth((a >> sh) & m, (b >> sh) & m, (c >> sh) & m) << sh;
		}
		return p;
	}
}

/* 16 bytes of samples at a time for the filters that are plain lane
 * arithmetic (none, sub, up, avg; paeth stays scalar): the same
 * expressions as the scalar predictors, on GCC vector types. The floor
 * average (a & b) + ((a ^ b) >> 1) cannot overflow a lane; on RGB10A2
 * words it is f10_avg. */
typedef uint8_t fp_u8x16 __attribute__((vector_size(16)));
typedef uint16_t fp_u16x8 __attribute__((vector_size(16)));
typedef uint32_t fp_u32x4 __attribute__((vector_size(16)));

#define VEC_RESID(V, PRED_AVG, SUB)                                                                \
	for (; i + 16 <= nbytes; i += 16) {                                                        \
		V x, a, b, p;                                                                      \
		memcpy(&x, cur + i, 16);                                                           \
		memcpy(&a, cur + i - lag, 16);                                                     \
		memcpy(&b, up + i, 16);                                                            \
		p = f == RD_FRAMEPACK_FILTER_NONE  ? x ^ x                                         \
		    : f == RD_FRAMEPACK_FILTER_SUB ? a                                             \
		    : f == RD_FRAMEPACK_FILTER_UP  ? b                                             \
						   : PRED_AVG;                                     \
		x = SUB;                                                                           \
		memcpy(t + i, &x, 16);                                                             \
	}

/* The residuals of one row of w pixels (cur, with the row above at up)
 * into t, in the format's own layout. */
static AI void resid_row(int fmt, int f, const unsigned char *restrict cur,
			 const unsigned char *restrict up, size_t w, unsigned char *restrict t)
{
	size_t lag = fmt == RD_FRAMEPACK_RGBA16F ? 8 : 4, nbytes = lag * w, i = lag;
	int vec = f != RD_FRAMEPACK_FILTER_PAETH;

	switch (fmt) {
	case RD_FRAMEPACK_RGBA8:
		for (size_t k = 0; k < 4; k++)
			t[k] = (unsigned char)(cur[k] - predict(f, 0, up[k], 0));
		if (vec)
			VEC_RESID(fp_u8x16, (a & b) + ((a ^ b) >> 1), x - p)
		for (; i < nbytes; i++)
			t[i] = (unsigned char)(cur[i] - predict(f, cur[i - 4], up[i], up[i - 4]));
		break;
	case RD_FRAMEPACK_RGBA16F:
		for (size_t k = 0; k < 4; k++)
			st16(t + 2 * k, ld16(cur + 2 * k) - predict(f, 0, ld16(up + 2 * k), 0));
		if (vec)
			VEC_RESID(fp_u16x8, (a & b) + ((a ^ b) >> 1), x - p)
		for (; i < nbytes; i += 2)
			st16(t + i, ld16(cur + i) - predict(f, ld16(cur + i - 8), ld16(up + i),
							    ld16(up + i - 8)));
		break;
	default:
		st32(t, f10_sub(ld32(cur), f10_predict(f, 0, ld32(up), 0)));
		if (vec)
			VEC_RESID(fp_u32x4, (a & b) + (((a ^ b) & ~F10_L) >> 1),
				  ((x | F10_H) - (p & ~F10_H)) ^ ((x ^ ~p) & F10_H))
		for (; i < nbytes; i += 4)
			st32(t + i, f10_sub(ld32(cur + i), f10_predict(f, ld32(cur + i - 4),
								       ld32(up + i),
								       ld32(up + i - 4))));
		break;
	}
}

/* The inverse, in place: cur holds a row of residuals and becomes pixels;
 * up is the row above, already reconstructed. */
static AI void recon_row(int fmt, int f, unsigned char *restrict cur,
			 const unsigned char *restrict up, size_t w)
{
	switch (fmt) {
	case RD_FRAMEPACK_RGBA8:
		for (size_t i = 0; i < 4; i++)
			cur[i] = (unsigned char)(cur[i] + predict(f, 0, up[i], 0));
		for (size_t i = 4; i < 4 * w; i++)
			cur[i] = (unsigned char)(cur[i] + predict(f, cur[i - 4], up[i], up[i - 4]));
		break;
	case RD_FRAMEPACK_RGBA16F:
		for (size_t i = 0; i < 4; i++)
			st16(cur + 2 * i, ld16(cur + 2 * i) + predict(f, 0, ld16(up + 2 * i), 0));
		for (size_t i = 4; i < 4 * w; i++)
			st16(cur + 2 * i, ld16(cur + 2 * i) + predict(f, ld16(cur + 2 * i - 8),
								     ld16(up + 2 * i),
								     ld16(up + 2 * i - 8)));
		break;
	default:
		st32(cur, f10_add(ld32(cur), f10_predict(f, 0, ld32(up), 0)));
		for (size_t i = 1; i < w; i++)
			st32(cur + 4 * i,
			     f10_add(ld32(cur + 4 * i), f10_predict(f, ld32(cur + 4 * i - 4),
								    ld32(up + 4 * i),
								    ld32(up + 4 * i - 4))));
		break;
	}
}

/* A row of w pixels (t) into the byte planes pl[k * n + x], and back. */
static AI void to_planes(int fmt, const unsigned char *restrict t, size_t w,
			 unsigned char *restrict pl, size_t n)
{
	if (fmt == RD_FRAMEPACK_RGBA16F)
		for (size_t x = 0; x < w; x++) {
			uint64_t v = ld64(t + 8 * x);
			for (size_t k = 0; k < 8; k++)
				pl[k * n + x] = (unsigned char)(v >> (8 * k));
		}
	else
		for (size_t x = 0; x < w; x++) {
			uint32_t v = ld32(t + 4 * x);
			pl[x] = (unsigned char)v;
			pl[n + x] = (unsigned char)(v >> 8);
			pl[2 * n + x] = (unsigned char)(v >> 16);
			pl[3 * n + x] = (unsigned char)(v >> 24);
		}
}

static AI void from_planes(int fmt, const unsigned char *restrict pl, size_t n, size_t w,
			   unsigned char *restrict t)
{
	if (fmt == RD_FRAMEPACK_RGBA16F)
		for (size_t x = 0; x < w; x++) {
			uint64_t v = 0;
			for (size_t k = 0; k < 8; k++)
				v |= (uint64_t)pl[k * n + x] << (8 * k);
			st64(t + 8 * x, v);
		}
	else
		for (size_t x = 0; x < w; x++)
			st32(t + 4 * x, (uint32_t)pl[x] | (uint32_t)pl[n + x] << 8 |
						(uint32_t)pl[2 * n + x] << 16 |
						(uint32_t)pl[3 * n + x] << 24);
}

/* Rows [y0, y1) of src (row y at src + y * stride) as the byte planes of
 * their residuals into pl; t is a row of scratch. */
static AI void band_filter(int fmt, int f, const unsigned char *src, size_t stride, size_t w,
			   int y0, int y1, unsigned char *pl, unsigned char *t)
{
	size_t n = (size_t)(y1 - y0) * w;

	for (int y = y0; y < y1; y++) {
		const unsigned char *cur = src + (size_t)y * stride;
		resid_row(fmt, f, cur, y ? cur - stride : zero_row, w, t);
		to_planes(fmt, t, w, pl + (size_t)(y - y0) * w, n);
	}
}

/* The inverse: the byte planes pl of rows [y0, y1) back into pixels of out
 * (packed rows of w pixels; the rows above y0 already reconstructed). */
static AI void band_unfilter(int fmt, int f, const unsigned char *pl, size_t w, int y0, int y1,
			     unsigned char *out)
{
	size_t n = (size_t)(y1 - y0) * w, row = w * (fmt == RD_FRAMEPACK_RGBA16F ? 8 : 4);

	for (int y = y0; y < y1; y++) {
		unsigned char *cur = out + (size_t)y * row;
		from_planes(fmt, pl + (size_t)(y - y0) * w, n, w, cur);
		recon_row(fmt, f, cur, y ? cur - row : zero_row, w);
	}
}

#define BY_FILTER(f, CALL, F)                                                                      \
	switch (f) {                                                                               \
	case RD_FRAMEPACK_FILTER_NONE: CALL(F, RD_FRAMEPACK_FILTER_NONE); break;                   \
	case RD_FRAMEPACK_FILTER_SUB: CALL(F, RD_FRAMEPACK_FILTER_SUB); break;                     \
	case RD_FRAMEPACK_FILTER_UP: CALL(F, RD_FRAMEPACK_FILTER_UP); break;                       \
	case RD_FRAMEPACK_FILTER_AVG: CALL(F, RD_FRAMEPACK_FILTER_AVG); break;                     \
	default: CALL(F, RD_FRAMEPACK_FILTER_PAETH); break;                                        \
	}
#define BY_FORMAT(fmt, f, CALL)                                                                    \
	switch (fmt) {                                                                             \
	case RD_FRAMEPACK_RGBA8: BY_FILTER(f, CALL, RD_FRAMEPACK_RGBA8) break;                     \
	case RD_FRAMEPACK_RGB10A2: BY_FILTER(f, CALL, RD_FRAMEPACK_RGB10A2) break;                 \
	case RD_FRAMEPACK_RGBA16F: BY_FILTER(f, CALL, RD_FRAMEPACK_RGBA16F) break;                 \
	}

static void filter_band(enum rd_framepack_format fmt, enum rd_framepack_filter f,
			const unsigned char *src, size_t stride, size_t w, int y0, int y1,
			unsigned char *pl, unsigned char *t)
{
#define FILTER(F, K) band_filter(F, K, src, stride, w, y0, y1, pl, t)
	BY_FORMAT(fmt, f, FILTER)
#undef FILTER
}

static void unfilter_band(enum rd_framepack_format fmt, enum rd_framepack_filter f,
			  const unsigned char *pl, size_t w, int y0, int y1, unsigned char *out)
{
#define UNFILTER(F, K) band_unfilter(F, K, pl, w, y0, y1, out)
	BY_FORMAT(fmt, f, UNFILTER)
#undef UNFILTER
}

/* Encoding */

static enum rd_status check_params(const struct rd_framepack_params *p,
				   enum rd_framepack_format fmt, struct rd_error *err)
{
	switch (p->encoding) {
	case RD_FRAMEPACK_DELTA_ZSTD:
		if ((unsigned)p->filter > RD_FRAMEPACK_FILTER_PAETH)
			return rd_error_set(err, RD_ERR_INPUT, "framepack: unknown delta filter %d",
					    (int)p->filter);
		/* fall through */
	case RD_FRAMEPACK_ZSTD:
		if (p->level < ZSTD_LEVEL_MIN || p->level > ZSTD_LEVEL_MAX)
			return rd_error_set(err, RD_ERR_INPUT, "framepack: zstd level %d outside %d..%d",
					    p->level, ZSTD_LEVEL_MIN, ZSTD_LEVEL_MAX);
		return RD_OK;
	case RD_FRAMEPACK_JPEG:
		if (fmt != RD_FRAMEPACK_RGBA8)
			return rd_error_set(err, RD_ERR_INPUT,
					    "framepack: jpeg is for rgba8 frames only");
		if (p->quality < 1 || p->quality > 100)
			return rd_error_set(err, RD_ERR_INPUT,
					    "framepack: jpeg quality %d outside 1..100", p->quality);
		if (p->subsamp != RD_FRAMEPACK_SUBSAMP_420 && p->subsamp != RD_FRAMEPACK_SUBSAMP_444)
			return rd_error_set(err, RD_ERR_INPUT, "framepack: unknown subsampling %d",
					    (int)p->subsamp);
		return RD_OK;
	}
	return rd_error_set(err, RD_ERR_INPUT, "framepack: unknown encoding %d", (int)p->encoding);
}

enum rd_status rd_framepack_encode(struct rd_framepack_enc *enc,
				   const struct rd_framepack_params *p,
				   enum rd_framepack_format fmt, int width, int height,
				   const void *pixels, size_t stride, void *out, size_t cap,
				   size_t *len, struct rd_error *err)
{
	size_t bpp = rd_framepack_format_bytes(fmt), row, raw, bound, pos = 0;
	const unsigned char *src = pixels;
	enum rd_status st;

	if (!enc || !p || !pixels || !out || !len)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: NULL argument");
	if (!bpp)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: unknown pixel format %d", (int)fmt);
	if (!side_ok((uint64_t)(width > 0 ? width : 0)) ||
	    !side_ok((uint64_t)(height > 0 ? height : 0)))
		return rd_error_set(err, RD_ERR_INPUT, "framepack: size %dx%d outside 1..%d", width,
				    height, RD_FRAMEPACK_MAX_SIDE);
	if ((st = check_params(p, fmt, err)))
		return st;
	row = (size_t)width * bpp;
	raw = row * (size_t)height;
	if (stride < row)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: stride %zu under a row of %zu",
				    stride, row);
	bound = rd_framepack_bound(fmt, width, height, p->encoding);
	if (cap < bound)
		return rd_error_set(err, RD_ERR_INPUT,
				    "framepack: output buffer of %zu bytes under the bound %zu", cap,
				    bound);

	rd_framepack__zenc_workers(enc->zstd, p->workers);
	switch (p->encoding) {
	case RD_FRAMEPACK_ZSTD:
		if (stride == row)
			return rd_framepack__zenc_once(enc->zstd, p->level, p->literals, src, raw,
						       out, cap, len, err);
		/* padded rows go in one by one; zstd buffers them itself */
		if ((st = rd_framepack__zenc_begin(enc->zstd, p->level, p->literals, raw, err)))
			return st;
		for (int y = 0; y < height; y++)
			if ((st = rd_framepack__zenc_feed(enc->zstd, src + (size_t)y * stride, row,
							  out, cap, &pos, err)))
				return st;
		break;
	case RD_FRAMEPACK_DELTA_ZSTD: {
		/* Filter a band at a time into the scratch buffer and stream
		 * it on while it is still in cache */
		int rows = rd_framepack_band_rows(width);
		if ((st = rd_framepack__zenc_begin(enc->zstd, p->level, p->literals, raw, err)))
			return st;
		for (int y0 = 0; y0 < height; y0 += rows) {
			int y1 = y0 + rows < height ? y0 + rows : height;
			filter_band(fmt, p->filter, src, stride, (size_t)width, y0, y1, enc->scratch,
				    enc->scratch + SCRATCH_BYTES);
			if ((st = rd_framepack__zenc_feed(enc->zstd, enc->scratch,
							  (size_t)(y1 - y0) * row, out, cap, &pos,
							  err)))
				return st;
		}
		break;
	}
	case RD_FRAMEPACK_JPEG:
		return rd_framepack__jenc_compress(enc->jpeg, src, width, height, stride, p->quality,
						   p->subsamp == RD_FRAMEPACK_SUBSAMP_444, out, cap,
						   len, err);
	}
	if ((st = rd_framepack__zenc_end(enc->zstd, out, cap, &pos, err)))
		return st;
	*len = pos;
	return RD_OK;
}

enum rd_status rd_framepack_pack(struct rd_framepack_enc *enc,
				 const struct rd_framepack_params *p, struct rd_frame_header *h,
				 const void *pixels, size_t stride, unsigned char *out, size_t cap,
				 size_t *len, struct rd_error *err)
{
	size_t n = 0;
	enum rd_status st;
	double t0;

	if (!enc || !p || !h || !pixels || !out || !len)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: NULL argument");
	if (memchr(h->session, 0, sizeof(h->session)) == NULL ||
	    !session_ok(h->session, strlen(h->session)))
		return rd_error_set(err, RD_ERR_INPUT,
				    "framepack: session id must be up to %d printable characters",
				    RD_FRAME_SESSION_BYTES);
	if (cap < RD_FRAME_HEADER_BYTES)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: output buffer of %zu bytes", cap);
	if (!side_ok(h->width) || !side_ok(h->height))
		return rd_error_set(err, RD_ERR_INPUT, "framepack: size %ux%u outside 1..%d",
				    (unsigned)h->width, (unsigned)h->height, RD_FRAMEPACK_MAX_SIDE);
	t0 = rd_time_now();
	st = rd_framepack_encode(enc, p, h->format, (int)h->width, (int)h->height, pixels, stride,
				 out + RD_FRAME_HEADER_BYTES, cap - RD_FRAME_HEADER_BYTES, &n, err);
	if (st)
		return st;
	h->encode_ms = (float)((rd_time_now() - t0) * 1e3);
	h->version = RD_FRAME_VERSION;
	h->header_bytes = RD_FRAME_HEADER_BYTES;
	h->encoding = p->encoding;
	h->filter = p->encoding == RD_FRAMEPACK_DELTA_ZSTD ? p->filter : RD_FRAMEPACK_FILTER_NONE;
	h->level = (int8_t)(p->encoding == RD_FRAMEPACK_JPEG ? p->quality : p->level);
	h->payload_bytes = (uint32_t)n;
	h->raw_bytes = (uint32_t)((size_t)h->width * h->height * rd_framepack_format_bytes(h->format));
	if ((st = header_check(h, err)))
		return st; /* a payload over its bound: our bug, reported not trusted */
	rd_framepack_header_write(h, out);
	*len = RD_FRAME_HEADER_BYTES + n;
	return RD_OK;
}

/* Decoding */

enum rd_status rd_framepack_decode(struct rd_framepack_dec *dec, const struct rd_frame_header *h,
				   const void *payload, void *out, size_t cap, struct rd_error *err)
{
	enum rd_status st;
	unsigned char *px = out;
	size_t row;
	int rows;

	if (!dec || !h || !payload || !out)
		return rd_error_set(err, RD_ERR_INPUT, "framepack: NULL argument");
	if ((st = header_check(h, err)))
		return st;
	if (cap < h->raw_bytes)
		return rd_error_set(err, RD_ERR_INPUT,
				    "framepack: output buffer of %zu bytes, the frame has %u", cap,
				    (unsigned)h->raw_bytes);
	switch (h->encoding) {
	case RD_FRAMEPACK_ZSTD:
		return rd_framepack__zdec_once(dec->zstd, payload, h->payload_bytes, out,
					       h->raw_bytes, err);
	case RD_FRAMEPACK_DELTA_ZSTD:
		if ((st = rd_framepack__zdec_once(dec->zstd, payload, h->payload_bytes, out,
						  h->raw_bytes, err)))
			return st;
		/* each band's planes move to the scratch buffer and come back
		 * as pixels */
		row = (size_t)h->width * rd_framepack_format_bytes(h->format);
		rows = rd_framepack_band_rows((int)h->width);
		for (int y0 = 0; y0 < (int)h->height; y0 += rows) {
			int y1 = y0 + rows < (int)h->height ? y0 + rows : (int)h->height;
			memcpy(dec->scratch, px + (size_t)y0 * row, (size_t)(y1 - y0) * row);
			unfilter_band(h->format, h->filter, dec->scratch, h->width, y0, y1, px);
		}
		return RD_OK;
	case RD_FRAMEPACK_JPEG:
		return rd_framepack__jdec_decompress(dec->jpeg, payload, h->payload_bytes,
						     (int)h->width, (int)h->height, out, err);
	}
	return rd_error_set(err, RD_ERR_INPUT, "framepack: unknown encoding");
}
