/* Unit tests for encode/framepack.c: the 128-byte header against a golden
 * byte string and field by field, rejected headers, exact zstd and
 * delta-zstd round trips for every format and filter (the residuals checked
 * against a reference filter written from protocol/frame.md), JPEG error on
 * a rendered Cornell box, bounds, bad input and allocation failures. */
#include <stdint.h>

#include "../test.h"
#include "color/aces.h"
#include "color/frame.h"
#include "color/lut3d.h"
#include "core/mem.h"
#include "encode/framepack.h"
#include "lib_render.h"

/* A small deterministic generator (xorshift32). */
static uint32_t rng_state = 2463534242u;
static uint32_t rnd(void)
{
	rng_state ^= rng_state << 13;
	rng_state ^= rng_state >> 17;
	rng_state ^= rng_state << 5;
	return rng_state;
}

static const enum rd_framepack_format formats[] = {RD_FRAMEPACK_RGBA8, RD_FRAMEPACK_RGB10A2,
						   RD_FRAMEPACK_RGBA16F};

/* Header */

static void put_le32(unsigned char *p, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		p[i] = (unsigned char)(v >> (8 * i));
}

static struct rd_frame_header golden_struct(void)
{
	struct rd_frame_header h;
	static const uint16_t xy[8] = {35400, 14600, 8500, 39850, 6550, 2300, 15635, 16450};
	memset(&h, 0, sizeof(h));
	strcpy(h.session, "s-0123456789abcdef");
	h.sequence = 0x0102030405060708ull;
	h.edit_seq = 0x1112131415161718ull;
	h.width = 1280;
	h.height = 720;
	h.format = RD_FRAMEPACK_RGB10A2;
	h.transfer = RD_FRAMEPACK_TRANSFER_PQ;
	h.primaries = RD_FRAMEPACK_PRIMARIES_BT2020;
	h.encoding = RD_FRAMEPACK_DELTA_ZSTD;
	h.filter = RD_FRAMEPACK_FILTER_AVG;
	h.level = 1;
	h.flags = RD_FRAME_FLAG_MDCV | RD_FRAME_FLAG_CLL;
	h.spp_min = 7;
	h.spp_mean = 8.5f;
	h.error = 0.25f;
	h.render_ms = 12.5f;
	h.encode_ms = 3.0f;
	h.payload_bytes = 0x123456;
	h.raw_bytes = 1280 * 720 * 4;
	memcpy(h.mdcv_xy, xy, sizeof(xy));
	h.mdcv_max_lum = 10000000; /* 1000 cd/m^2 */
	h.mdcv_min_lum = 50;       /* 0.005 cd/m^2 */
	h.max_cll = 1000;
	h.max_fall = 400;
	return h;
}

/* The bytes protocol/frame.md's table gives for golden_struct, by hand. */
static const unsigned char golden_bytes[RD_FRAME_HEADER_BYTES] = {
	'R', 'A', 'Y', 'D', 0x01, 0x00, 0x80, 0x00,
	/* 8: session id, NUL-padded to 32 */
	's', '-', '0', '1', '2', '3', '4', '5', '6', '7', '8', '9', 'a', 'b', 'c', 'd', 'e', 'f',
	0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
	/* 40: sequence, 48: edit sequence */
	0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01,
	0x18, 0x17, 0x16, 0x15, 0x14, 0x13, 0x12, 0x11,
	/* 56: width 1280, 60: height 720 */
	0x00, 0x05, 0x00, 0x00, 0xd0, 0x02, 0x00, 0x00,
	/* 64: format, transfer, primaries, encoding, filter, level, flags */
	0x02, 0x10, 0x09, 0x02, 0x03, 0x01, 0x03, 0x00,
	/* 72: spp min 7, 76: spp mean 8.5f */
	0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08, 0x41,
	/* 80: error 0.25f, 84: render 12.5f ms */
	0x00, 0x00, 0x80, 0x3e, 0x00, 0x00, 0x48, 0x41,
	/* 88: encode 3.0f ms, 92: payload 0x123456 */
	0x00, 0x00, 0x40, 0x40, 0x56, 0x34, 0x12, 0x00,
	/* 96: raw bytes 3686400 */
	0x00, 0x40, 0x38, 0x00,
	/* 100: BT.2020 primaries and D65 in 0.00002 */
	0x48, 0x8a, 0x08, 0x39, 0x34, 0x21, 0xaa, 0x9b,
	0x96, 0x19, 0xfc, 0x08, 0x13, 0x3d, 0x42, 0x40,
	/* 116: max lum, 120: min lum (0.0001 cd/m^2) */
	0x80, 0x96, 0x98, 0x00, 0x32, 0x00, 0x00, 0x00,
	/* 124: MaxCLL 1000, MaxFALL 400 */
	0xe8, 0x03, 0x90, 0x01};

static int same_header(const struct rd_frame_header *a, const struct rd_frame_header *b)
{
	return !strcmp(a->session, b->session) && a->sequence == b->sequence &&
	       a->edit_seq == b->edit_seq && a->width == b->width && a->height == b->height &&
	       a->format == b->format && a->transfer == b->transfer &&
	       a->primaries == b->primaries && a->encoding == b->encoding &&
	       a->filter == b->filter && a->level == b->level && a->flags == b->flags &&
	       a->spp_min == b->spp_min && a->spp_mean == b->spp_mean && a->error == b->error &&
	       a->render_ms == b->render_ms && a->encode_ms == b->encode_ms &&
	       a->payload_bytes == b->payload_bytes && a->raw_bytes == b->raw_bytes &&
	       !memcmp(a->mdcv_xy, b->mdcv_xy, sizeof(a->mdcv_xy)) &&
	       a->mdcv_max_lum == b->mdcv_max_lum && a->mdcv_min_lum == b->mdcv_min_lum &&
	       a->max_cll == b->max_cll && a->max_fall == b->max_fall;
}

static void header_golden_and_round_trip(void)
{
	struct rd_frame_header h = golden_struct(), back;
	struct rd_error err = {0};
	unsigned char buf[RD_FRAME_HEADER_BYTES];

	h.version = 77; /* ignored by the writer */
	h.header_bytes = 3;
	memset(buf, 0xcc, sizeof(buf));
	rd_framepack_header_write(&h, buf);
	for (int i = 0; i < RD_FRAME_HEADER_BYTES; i++)
		if (buf[i] != golden_bytes[i]) {
			printf("  byte %d: 0x%02x, golden 0x%02x\n", i, buf[i], golden_bytes[i]);
			CHECK(buf[i] == golden_bytes[i]);
		}
	CHECK(rd_framepack_header_read(golden_bytes, sizeof(golden_bytes), &back, &err) == RD_OK);
	CHECK(back.version == 1 && back.header_bytes == 128);
	CHECK(same_header(&h, &back));
	/* the largest values of every field survive too */
	h.session[0] = 0;
	memset(h.session, '~', 32);
	h.session[32] = 0;
	h.sequence = h.edit_seq = UINT64_MAX;
	h.width = h.height = 16384;
	h.format = RD_FRAMEPACK_RGBA16F;
	h.raw_bytes = 16384u * 16384u * 8u;
	h.payload_bytes = (uint32_t)rd_framepack_bound(RD_FRAMEPACK_RGBA16F, 16384, 16384,
						       RD_FRAMEPACK_DELTA_ZSTD);
	h.level = -7;
	h.flags = 0xffff;
	h.spp_min = UINT32_MAX;
	h.error = -1.0f;
	h.mdcv_max_lum = UINT32_MAX;
	h.max_cll = h.max_fall = 0xffff;
	rd_framepack_header_write(&h, buf);
	CHECK(rd_framepack_header_read(buf, sizeof(buf), &back, &err) == RD_OK);
	CHECK(same_header(&h, &back));
	CHECK(back.level == -7 && buf[69] == 0xf9);
}

/* Each field lands at its documented offset and width and nowhere else. */
static void header_field_offsets(void)
{
	static const struct {
		const char *name;
		int off, size;
	} f[] = {{"session", 8, 32},   {"sequence", 40, 8}, {"edit_seq", 48, 8},
		 {"width", 56, 4},     {"height", 60, 4},   {"format", 64, 1},
		 {"transfer", 65, 1},  {"primaries", 66, 1}, {"encoding", 67, 1},
		 {"filter", 68, 1},    {"level", 69, 1},    {"flags", 70, 2},
		 {"spp_min", 72, 4},   {"spp_mean", 76, 4}, {"error", 80, 4},
		 {"render_ms", 84, 4}, {"encode_ms", 88, 4}, {"payload", 92, 4},
		 {"raw", 96, 4},       {"mdcv_xy", 100, 16}, {"max_lum", 116, 4},
		 {"min_lum", 120, 4},  {"max_cll", 124, 2}, {"max_fall", 126, 2}};
	int covered[RD_FRAME_HEADER_BYTES] = {0};

	for (int i = 0; i < 8; i++)
		covered[i] = 1;
	for (size_t k = 0; k < sizeof(f) / sizeof(f[0]); k++) {
		struct rd_frame_header z, h;
		unsigned char a[RD_FRAME_HEADER_BYTES], b[RD_FRAME_HEADER_BYTES];
		memset(&z, 0, sizeof(z));
		h = z;
		switch (k) {
		case 0: memset(h.session, 'x', 32); break;
		case 1: h.sequence = UINT64_MAX; break;
		case 2: h.edit_seq = UINT64_MAX; break;
		case 3: h.width = UINT32_MAX; break;
		case 4: h.height = UINT32_MAX; break;
		case 5: h.format = (enum rd_framepack_format)255; break;
		case 6: h.transfer = 255; break;
		case 7: h.primaries = 255; break;
		case 8: h.encoding = (enum rd_framepack_encoding)255; break;
		case 9: h.filter = (enum rd_framepack_filter)255; break;
		case 10: h.level = -1; break;
		case 11: h.flags = 0xffff; break;
		case 12: h.spp_min = UINT32_MAX; break;
		case 13: memset(&h.spp_mean, 0xff, 4); break;
		case 14: memset(&h.error, 0xff, 4); break;
		case 15: memset(&h.render_ms, 0xff, 4); break;
		case 16: memset(&h.encode_ms, 0xff, 4); break;
		case 17: h.payload_bytes = UINT32_MAX; break;
		case 18: h.raw_bytes = UINT32_MAX; break;
		case 19: memset(h.mdcv_xy, 0xff, sizeof(h.mdcv_xy)); break;
		case 20: h.mdcv_max_lum = UINT32_MAX; break;
		case 21: h.mdcv_min_lum = UINT32_MAX; break;
		case 22: h.max_cll = 0xffff; break;
		case 23: h.max_fall = 0xffff; break;
		}
		rd_framepack_header_write(&z, a);
		rd_framepack_header_write(&h, b);
		int ok = 1;
		for (int i = 0; i < RD_FRAME_HEADER_BYTES; i++) {
			int inside = i >= f[k].off && i < f[k].off + f[k].size;
			if (inside != (a[i] != b[i]))
				ok = 0;
			if (inside)
				covered[i]++;
		}
		if (!ok)
			printf("  field %s is not at bytes %d..%d\n", f[k].name, f[k].off,
			       f[k].off + f[k].size - 1);
		CHECK(ok);
	}
	/* the fields tile the header: no gap, no overlap */
	for (int i = 0; i < RD_FRAME_HEADER_BYTES; i++)
		CHECK(covered[i] == 1);
}

static int read_fails(const unsigned char *buf, size_t len, const char *why)
{
	struct rd_frame_header h;
	struct rd_error err = {0};
	enum rd_status st = rd_framepack_header_read(buf, len, &h, &err);
	if (st != RD_ERR_INPUT || !strstr(err.msg, why)) {
		printf("  want an input error with \"%s\", got %d \"%s\"\n", why, (int)st, err.msg);
		return 0;
	}
	return 1;
}

static void header_rejected(void)
{
	struct rd_frame_header h = golden_struct(), back;
	struct rd_error err = {0};
	unsigned char buf[256], m[256];

	rd_framepack_header_write(&h, buf);
	CHECK(read_fails(buf, 0, "truncated"));
	CHECK(read_fails(buf, 7, "truncated"));
	CHECK(read_fails(buf, 127, "truncated"));
	CHECK(rd_framepack_header_read(NULL, 128, &back, &err) == RD_ERR_INPUT);
	CHECK(rd_framepack_header_read(buf, 128, NULL, &err) == RD_ERR_INPUT);
#define MUTATE(stmt, why)                                                                          \
	do {                                                                                       \
		memcpy(m, buf, RD_FRAME_HEADER_BYTES);                                             \
		stmt;                                                                              \
		CHECK(read_fails(m, RD_FRAME_HEADER_BYTES, why));                                  \
	} while (0)
	MUTATE(m[0] = 'r', "magic");
	MUTATE(m[3] = 0, "magic");
	MUTATE(m[4] = 2, "version");
	MUTATE(m[4] = 0, "version");
	MUTATE(m[5] = 1, "version");
	MUTATE(m[6] = 127, "header size");
	MUTATE(m[6] = 0, "header size");
	MUTATE(m[6] = 129, "truncated"); /* says 129, holds 128 */
	MUTATE(m[7] = 1, "truncated");
	MUTATE(m[8] = ' ', "session");
	MUTATE(m[9] = 0x7f, "session");
	MUTATE(m[39] = 'x', "session"); /* after the NUL padding began */
	MUTATE(m[56] = m[57] = 0, "size");
	MUTATE(put_le32(m + 56, 16385), "size");
	MUTATE(m[62] = 1, "size"); /* height 720 + 65536 */
	MUTATE(m[64] = 0, "pixel format");
	MUTATE(m[64] = 4, "pixel format");
	MUTATE(m[67] = 0, "encoding");
	MUTATE(m[67] = 4, "encoding");
	MUTATE(m[67] = 3, "jpeg"); /* RGB10A2 */
	MUTATE(m[68] = 5, "filter");
	MUTATE(m[68] = 0xff, "filter");
	MUTATE((m[67] = 1, m[68] = 1), "filter"); /* a filter without delta */
	MUTATE(m[96] = 1, "raw size");
	MUTATE(m[64] = 3, "raw size"); /* RGBA16F needs 8 bytes a pixel */
	MUTATE(m[95] = 0x7f, "bound");
	/* what a reader does not judge: transfer, primaries, unknown flags */
	memcpy(m, buf, RD_FRAME_HEADER_BYTES);
	m[65] = 200;
	m[66] = 201;
	m[71] = 0x80;
	CHECK(rd_framepack_header_read(m, RD_FRAME_HEADER_BYTES, &back, &err) == RD_OK);
	CHECK(back.transfer == 200 && back.primaries == 201 && back.flags == 0x8003);
	/* a longer header from a later sender: its extra fields are skipped */
	memcpy(m, buf, RD_FRAME_HEADER_BYTES);
	m[6] = 136;
	memset(m + 128, 0xee, 8);
	CHECK(read_fails(m, 135, "truncated"));
	CHECK(rd_framepack_header_read(m, 136, &back, &err) == RD_OK);
	CHECK(back.header_bytes == 136 && same_header(&h, &back));
}

/* Images */

/* A gradient with noise of +-noise codes on each colour sample, in fmt's
 * layout (row stride `stride`). */
static void synth(enum rd_framepack_format fmt, int w, int h, int noise, unsigned char *px,
		  size_t stride)
{
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			unsigned char *p = px + (size_t)y * stride + rd_framepack_format_bytes(fmt) * x;
			double g[3] = {(x + 0.5) / w, (y + 0.5) / h, 0.5 * ((x + y) % 64) / 64.0};
			int nz[3];
			for (int c = 0; c < 3; c++)
				nz[c] = noise ? (int)(rnd() % (2u * noise + 1)) - noise : 0;
			switch (fmt) {
			case RD_FRAMEPACK_RGBA8:
				for (int c = 0; c < 3; c++) {
					int v = (int)(g[c] * 255) + nz[c];
					p[c] = (unsigned char)(v < 0 ? 0 : v > 255 ? 255 : v);
				}
				p[3] = 255;
				break;
			case RD_FRAMEPACK_RGB10A2: {
				uint32_t word = 3u << 30;
				for (int c = 0; c < 3; c++) {
					int v = (int)(g[c] * 1023) + 4 * nz[c];
					word |= (uint32_t)(v < 0 ? 0 : v > 1023 ? 1023 : v) << (10 * c);
				}
				put_le32(p, word);
				break;
			}
			case RD_FRAMEPACK_RGBA16F:
				for (int c = 0; c < 4; c++) {
					float v = c == 3 ? 1.0f
							 : (float)(4.0 * g[c] * g[c]) *
								   (1.0f + 0.01f * (float)nz[c]);
					uint16_t hv = rd_frame_half(v);
					p[2 * c] = (unsigned char)hv;
					p[2 * c + 1] = (unsigned char)(hv >> 8);
				}
				break;
			}
		}
}

/* The filters as protocol/frame.md states them, one sample at a time. */
static unsigned sample_bits(enum rd_framepack_format fmt, int c)
{
	return fmt == RD_FRAMEPACK_RGBA8 ? 8 : fmt == RD_FRAMEPACK_RGBA16F ? 16 : c < 3 ? 10 : 2;
}

static unsigned get_sample(enum rd_framepack_format fmt, const unsigned char *px, int c)
{
	switch (fmt) {
	case RD_FRAMEPACK_RGBA8: return px[c];
	case RD_FRAMEPACK_RGBA16F: return px[2 * c] | px[2 * c + 1] << 8;
	default: {
		uint32_t w = px[0] | px[1] << 8 | px[2] << 16 | (uint32_t)px[3] << 24;
		return (w >> (10 * c)) & ((1u << sample_bits(fmt, c)) - 1);
	}
	}
}

static void put_sample(enum rd_framepack_format fmt, unsigned char *px, int c, unsigned v)
{
	switch (fmt) {
	case RD_FRAMEPACK_RGBA8: px[c] = (unsigned char)v; break;
	case RD_FRAMEPACK_RGBA16F:
		px[2 * c] = (unsigned char)v;
		px[2 * c + 1] = (unsigned char)(v >> 8);
		break;
	default: {
		uint32_t w = px[0] | px[1] << 8 | px[2] << 16 | (uint32_t)px[3] << 24;
		uint32_t m = ((1u << sample_bits(fmt, c)) - 1) << (10 * c);
		w = (w & ~m) | ((v << (10 * c)) & m);
		put_le32(px, w);
	}
	}
}

/* Residual pixels of the whole frame, packed rows, in the format's layout */
static void ref_residuals(enum rd_framepack_format fmt, enum rd_framepack_filter f, int w, int h,
			  const unsigned char *in, size_t stride, unsigned char *out)
{
	size_t bpp = rd_framepack_format_bytes(fmt);
	memset(out, 0, (size_t)w * h * bpp);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++)
			for (int c = 0; c < 4; c++) {
				const unsigned char *p = in + (size_t)y * stride + bpp * x;
				int a = x ? (int)get_sample(fmt, p - bpp, c) : 0;
				int b = y ? (int)get_sample(fmt, p - stride, c) : 0;
				int cc = x && y ? (int)get_sample(fmt, p - stride - bpp, c) : 0;
				int pr = 0;
				if (f == RD_FRAMEPACK_FILTER_NONE)
					pr = 0;
				else if (f == RD_FRAMEPACK_FILTER_SUB)
					pr = a;
				else if (f == RD_FRAMEPACK_FILTER_UP)
					pr = b;
				else if (f == RD_FRAMEPACK_FILTER_AVG)
					pr = (a + b) / 2;
				else {
					int pp = a + b - cc, pa = abs(pp - a), pb = abs(pp - b),
					    pc = abs(pp - cc);
					pr = pa <= pb && pa <= pc ? a : pb <= pc ? b : cc;
				}
				unsigned m = (1u << sample_bits(fmt, c)) - 1;
				put_sample(fmt, out + ((size_t)y * w + x) * bpp, c,
					   ((unsigned)((int)get_sample(fmt, p, c) - pr)) & m);
			}
}

/* The payload before zstd: bands of floor(131072 / w) rows, each as byte
 * planes of its residual pixels. */
static void ref_filter(enum rd_framepack_format fmt, enum rd_framepack_filter f, int w, int h,
		       const unsigned char *in, size_t stride, unsigned char *out)
{
	size_t bpp = rd_framepack_format_bytes(fmt), row = (size_t)w * bpp;
	unsigned char *res = malloc(row * h);
	int band = 131072 / w;
	ref_residuals(fmt, f, w, h, in, stride, res);
	for (int y0 = 0; y0 < h; y0 += band) {
		int y1 = y0 + band < h ? y0 + band : h;
		size_t n = (size_t)(y1 - y0) * w;
		unsigned char *o = out + (size_t)y0 * row;
		for (size_t k = 0; k < bpp; k++)
			for (size_t i = 0; i < n; i++)
				o[k * n + i] = res[(size_t)y0 * row + i * bpp + k];
	}
	free(res);
}

/* Packs, parses, decodes, compares; returns the payload size (0 on a
 * failure, which it reports). */
static size_t round_trip(struct rd_framepack_enc *enc, struct rd_framepack_dec *dec,
			 const struct rd_framepack_params *p, enum rd_framepack_format fmt, int w,
			 int h, const unsigned char *px, size_t stride, unsigned char *back)
{
	struct rd_frame_header hd, rd;
	struct rd_error err = {0};
	size_t cap = rd_framepack_message_bound(fmt, w, h, p->encoding), len = 0;
	size_t bpp = rd_framepack_format_bytes(fmt), row = (size_t)w * bpp;
	const unsigned char *payload = NULL;
	unsigned char *msg = malloc(cap + 16);
	size_t out = 0;

	memset(&hd, 0, sizeof(hd));
	strcpy(hd.session, "abc");
	hd.width = (uint32_t)w;
	hd.height = (uint32_t)h;
	hd.format = fmt;
	hd.sequence = 9;
	memset(msg + cap, 0x5a, 16);
	if (rd_framepack_pack(enc, p, &hd, px, stride, msg, cap, &len, &err) ||
	    rd_framepack_message_parse(msg, len, &rd, &payload, &err) ||
	    rd_framepack_decode(dec, &rd, payload, back, row * h, &err)) {
		printf("  %s %s %dx%d: %s\n", rd_framepack_encoding_name(p->encoding),
		       rd_framepack_filter_name(p->filter), w, h, err.msg);
		goto done;
	}
	/* the header says what was done, the payload is inside its bound and
	 * nothing past the buffer was touched */
	CHECK(rd.encoding == p->encoding && rd.sequence == 9 && !strcmp(rd.session, "abc"));
	CHECK(rd.filter == (p->encoding == RD_FRAMEPACK_DELTA_ZSTD ? p->filter : 0));
	CHECK(rd.payload_bytes == len - RD_FRAME_HEADER_BYTES && rd.raw_bytes == row * h);
	CHECK(rd.payload_bytes <= rd_framepack_bound(fmt, w, h, p->encoding));
	CHECK(rd.encode_ms >= 0 && hd.encode_ms == rd.encode_ms);
	for (int i = 0; i < 16; i++)
		CHECK(msg[cap + i] == 0x5a);
	out = rd.payload_bytes;
	if (p->encoding != RD_FRAMEPACK_JPEG) {
		int bad = 0;
		for (int y = 0; y < h; y++)
			bad += memcmp(back + y * row, px + y * stride, row) != 0;
		if (bad)
			printf("  %s %s %s %dx%d: %d rows differ\n",
			       rd_framepack_encoding_name(p->encoding),
			       rd_framepack_filter_name(p->filter),
			       fmt == RD_FRAMEPACK_RGBA8 ? "rgba8" : fmt == RD_FRAMEPACK_RGB10A2 ? "rgb10a2" : "rgba16f", w, h, bad);
		CHECK(bad == 0);
		if (bad)
			out = 0;
	}
	/* delta: the residuals are what the reference filter makes */
	if (p->encoding == RD_FRAMEPACK_DELTA_ZSTD) {
		struct rd_framepack__zdec *z = NULL;
		unsigned char *res = malloc(row * h), *want = malloc(row * h);
		CHECK(rd_framepack__zdec_create(&z, &err) == RD_OK);
		CHECK(rd_framepack__zdec_once(z, payload, rd.payload_bytes, res, row * h, &err) ==
		      RD_OK);
		ref_filter(fmt, p->filter, w, h, px, stride, want);
		CHECK(memcmp(res, want, row * h) == 0);
		rd_framepack__zdec_destroy(z);
		free(res);
		free(want);
	}
done:
	free(msg);
	return out;
}

static void zstd_and_delta_round_trips(void)
{
	static const int sizes[][2] = {{1, 1},   {1, 9},    {9, 1},    {37, 23},
				       {256, 64}, {640, 48}, {2000, 70}, {16384, 9}};
	struct rd_framepack_enc *enc = NULL;
	struct rd_framepack_dec *dec = NULL;
	struct rd_error err = {0};
	struct rd_framepack_params p;

	CHECK(rd_framepack_enc_create(&enc, &err) == RD_OK);
	CHECK(rd_framepack_dec_create(&dec, &err) == RD_OK);
	for (size_t fi = 0; fi < 3; fi++)
		for (size_t si = 0; si < sizeof(sizes) / sizeof(sizes[0]); si++)
			for (int padded = 0; padded < 2; padded++) {
				enum rd_framepack_format fmt = formats[fi];
				int w = sizes[si][0], h = sizes[si][1];
				size_t bpp = rd_framepack_format_bytes(fmt);
				size_t stride = (size_t)w * bpp + (padded ? 12 : 0);
				unsigned char *px = malloc(stride * h), *back = malloc(w * bpp * h);
				memset(px, 0xab, stride * h); /* padding must not leak in */
				synth(fmt, w, h, 3, px, stride);
				rd_framepack_params_default(&p);
				CHECK(round_trip(enc, dec, &p, fmt, w, h, px, stride, back) > 0);
				for (int lv = 0; lv < 4; lv++) {
					static const int levels[] = {3, -1, -3, -1};
					p.level = levels[lv];
					p.literals = lv == 3;
					CHECK(round_trip(enc, dec, &p, fmt, w, h, px, stride, back) > 0);
				}
				p.encoding = RD_FRAMEPACK_DELTA_ZSTD;
				for (int f = 0; f <= 4; f++) {
					p.level = f == 4 ? -1 : 1;
					p.filter = (enum rd_framepack_filter)f;
					CHECK(round_trip(enc, dec, &p, fmt, w, h, px, stride, back) > 0);
				}
				free(px);
				free(back);
			}
	rd_framepack_enc_destroy(enc);
	rd_framepack_dec_destroy(dec);
}

/* zstd with worker threads: a frame bigger than a few jobs (8 MB) is
 * still one zstd frame that decodes exactly, for zstd and delta-zstd (a
 * libzstd without threads refuses the parameter, and the pack fails), and
 * the encoder goes back to one thread after. */
static void zstd_workers_round_trip(void)
{
	enum { W = 1920, H = 1080 };
	struct rd_framepack_enc *enc = NULL;
	struct rd_framepack_dec *dec = NULL;
	struct rd_error err = {0};
	struct rd_framepack_params p;
	unsigned char *px = malloc((size_t)W * H * 4), *back = malloc((size_t)W * H * 4);
	size_t one, two;

	CHECK(rd_framepack_enc_create(&enc, &err) == RD_OK);
	CHECK(rd_framepack_dec_create(&dec, &err) == RD_OK);
	synth(RD_FRAMEPACK_RGBA8, W, H, 5, px, 4 * W);
	rd_framepack_params_default(&p);
	CHECK((one = round_trip(enc, dec, &p, RD_FRAMEPACK_RGBA8, W, H, px, 4 * W, back)) > 0);
	p.workers = 2;
	CHECK((two = round_trip(enc, dec, &p, RD_FRAMEPACK_RGBA8, W, H, px, 4 * W, back)) > 0);
	printf("  1080p rgba8 zstd 1: %zu bytes on one thread, %zu with 2 workers\n", one, two);
	p.encoding = RD_FRAMEPACK_DELTA_ZSTD;
	CHECK(round_trip(enc, dec, &p, RD_FRAMEPACK_RGBA8, W, H, px, 4 * W, back) > 0);
	/* back to one thread on the same encoder */
	p.workers = 0;
	p.encoding = RD_FRAMEPACK_ZSTD;
	CHECK(round_trip(enc, dec, &p, RD_FRAMEPACK_RGBA8, W, H, px, 4 * W, back) == one);
	rd_framepack_enc_destroy(enc);
	rd_framepack_dec_destroy(dec);
	free(px);
	free(back);
}

/* Incompressible input: random bytes in every sample, alpha included, and
 * a frame wider than the filter's row block. The payload stays under the
 * bound. */
static void noise_stays_within_bounds(void)
{
	enum { W = 1500, H = 91 };
	struct rd_framepack_enc *enc = NULL;
	struct rd_framepack_dec *dec = NULL;
	struct rd_error err = {0};
	struct rd_framepack_params p;
	unsigned char *px = malloc((size_t)W * H * 8), *back = malloc((size_t)W * H * 8);

	CHECK(rd_framepack_enc_create(&enc, &err) == RD_OK);
	CHECK(rd_framepack_dec_create(&dec, &err) == RD_OK);
	for (size_t i = 0; i < (size_t)W * H * 8; i++)
		px[i] = (unsigned char)(rnd() >> 24);
	for (size_t fi = 0; fi < 3; fi++) {
		enum rd_framepack_format fmt = formats[fi];
		size_t stride = W * rd_framepack_format_bytes(fmt), n;
		rd_framepack_params_default(&p);
		n = round_trip(enc, dec, &p, fmt, W, H, px, stride, back);
		CHECK(n > stride * H * 99 / 100); /* stored, as it should be */
		p.level = -5;
		CHECK(round_trip(enc, dec, &p, fmt, W, H, px, stride, back) > 0);
		p.encoding = RD_FRAMEPACK_DELTA_ZSTD;
		p.filter = RD_FRAMEPACK_FILTER_PAETH;
		CHECK(round_trip(enc, dec, &p, fmt, W, H, px, stride, back) > 0);
	}
	/* JPEG of noise, at both subsamplings and the top quality */
	rd_framepack_params_default(&p);
	p.encoding = RD_FRAMEPACK_JPEG;
	p.quality = 100;
	for (int s = 0; s < 2; s++) {
		p.subsamp = (enum rd_framepack_subsamp)s;
		CHECK(round_trip(enc, dec, &p, RD_FRAMEPACK_RGBA8, W, H, px, 4 * W, back) > 0);
	}
	rd_framepack_enc_destroy(enc);
	rd_framepack_dec_destroy(dec);
	free(px);
	free(back);
}

/* Filters shrink what they should: on a smooth gradient every filter's
 * payload is smaller than raw zstd's, and with noise the averaging filter
 * beats raw (measured ratios in tests/bench/RESULTS.md). */
static void filters_pay_off(void)
{
	enum { W = 320, H = 180 };
	struct rd_framepack_enc *enc = NULL;
	struct rd_error err = {0};
	struct rd_framepack_params p;
	unsigned char *px = malloc(W * H * 8), *out = NULL;
	size_t cap = rd_framepack_bound(RD_FRAMEPACK_RGBA16F, W, H, RD_FRAMEPACK_ZSTD), raw, n;

	out = malloc(cap);
	CHECK(rd_framepack_enc_create(&enc, &err) == RD_OK);
	for (int noise = 0; noise < 2; noise++)
		for (size_t fi = 0; fi < 3; fi++) {
			enum rd_framepack_format fmt = formats[fi];
			size_t stride = W * rd_framepack_format_bytes(fmt);
			synth(fmt, W, H, noise ? 4 : 0, px, stride);
			rd_framepack_params_default(&p);
			CHECK(rd_framepack_encode(enc, &p, fmt, W, H, px, stride, out, cap, &raw,
						  &err) == RD_OK);
			p.encoding = RD_FRAMEPACK_DELTA_ZSTD;
			printf("  %s noise %d: zstd %zu", fmt == RD_FRAMEPACK_RGBA8 ? "rgba8" : fmt == RD_FRAMEPACK_RGB10A2 ? "rgb10a2" : "rgba16f", noise, raw);
			for (int f = 1; f <= 4; f++) {
				p.filter = (enum rd_framepack_filter)f;
				CHECK(rd_framepack_encode(enc, &p, fmt, W, H, px, stride, out, cap,
							  &n, &err) == RD_OK);
				printf(", %s %zu", rd_framepack_filter_name(p.filter), n);
				if (!noise)
					CHECK(n < raw);
				else if (f == RD_FRAMEPACK_FILTER_AVG)
					CHECK(n < raw);
			}
			printf("\n");
		}
	rd_framepack_enc_destroy(enc);
	free(px);
	free(out);
}

/* The rendered image: the Cornell box at 8 spp through three displays */

struct rendered {
	int w, h;
	unsigned char *px[4]; /* indexed by format */
};

static struct rd_lut3d lut_for(enum rd_display d)
{
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_lut3d l;
	rd_display_params_default(d, &p);
	rd_aces_init(&a, RD_SPACE_REC709, &p, NULL);
	rd_lut3d_build(&l, &a, 33, NULL);
	return l;
}

static int render_cornell(struct rendered *r)
{
	static const enum rd_display disp[4] = {0, RD_DISPLAY_SDR_SRGB, RD_DISPLAY_HDR10_1000,
						RD_DISPLAY_SCRGB};
	struct rd_render_settings s;
	struct rt_image img;

	memset(r, 0, sizeof(*r));
	rd_render_settings_default(&s);
	s.width = r->w = 240;
	s.height = r->h = 160;
	if (rt_render("builtin:cornell", &s, 0, 8, &img) != 0)
		return -1;
	for (int f = 1; f <= 3; f++) {
		struct rd_lut3d l = lut_for(disp[f]);
		size_t row = r->w * rd_framepack_format_bytes((enum rd_framepack_format)f);
		r->px[f] = malloc(row * r->h);
		rd_frame_encode_rows(&l, 1.0f, img.mean, r->w, 0, r->h, 3, (enum rd_frame_format)f,
				     r->px[f], row, NULL);
		rd_lut3d_release(&l);
	}
	rt_image_release(&img);
	return 0;
}

static double psnr_rgba8(const unsigned char *a, const unsigned char *b, size_t pixels,
			 int *max_err)
{
	double se = 0;
	*max_err = 0;
	for (size_t i = 0; i < pixels; i++)
		for (int c = 0; c < 3; c++) {
			int d = abs((int)a[4 * i + c] - (int)b[4 * i + c]);
			se += (double)d * d;
			*max_err = d > *max_err ? d : *max_err;
		}
	return se ? 10 * log10(255.0 * 255.0 / (se / (3.0 * pixels))) : INFINITY;
}

static void rendered_frames(void)
{
	struct rendered r;
	struct rd_framepack_enc *enc = NULL;
	struct rd_framepack_dec *dec = NULL;
	struct rd_error err = {0};
	struct rd_framepack_params p;
	unsigned char *back;

	if (render_cornell(&r) != 0) {
		CHECK(!"cornell render");
		return;
	}
	/* the frame encoders really made a frame: the format enums agree */
	CHECK(RD_FRAMEPACK_RGBA8 == (int)RD_FRAME_RGBA8 && RD_FRAMEPACK_RGB10A2 == (int)RD_FRAME_RGB10A2 &&
	      RD_FRAMEPACK_RGBA16F == (int)RD_FRAME_RGBA16F);
	for (int f = 1; f <= 3; f++)
		CHECK(rd_framepack_format_bytes((enum rd_framepack_format)f) ==
		      rd_frame_format_bytes((enum rd_frame_format)f));
	back = malloc((size_t)r.w * r.h * 8);
	CHECK(rd_framepack_enc_create(&enc, &err) == RD_OK);
	CHECK(rd_framepack_dec_create(&dec, &err) == RD_OK);
	for (int f = 1; f <= 3; f++) {
		enum rd_framepack_format fmt = (enum rd_framepack_format)f;
		size_t stride = r.w * rd_framepack_format_bytes(fmt), n;
		rd_framepack_params_default(&p);
		CHECK((n = round_trip(enc, dec, &p, fmt, r.w, r.h, r.px[f], stride, back)) > 0);
		printf("  %s: zstd-1 %zu of %zu", f == 1 ? "rgba8" : f == 2 ? "rgb10a2" : "rgba16f",
		       n, stride * r.h);
		p.encoding = RD_FRAMEPACK_DELTA_ZSTD;
		for (int fl = 1; fl <= 4; fl++) {
			p.filter = (enum rd_framepack_filter)fl;
			CHECK((n = round_trip(enc, dec, &p, fmt, r.w, r.h, r.px[f], stride, back)) >
			      0);
			printf(", %s %zu", rd_framepack_filter_name(p.filter), n);
		}
		printf("\n");
	}
	/* JPEG: PSNR over the RGB codes against the RGBA8 frame. The 8-spp
	 * noise is the hardest thing JPEG meets here; q90 measured 35.6 dB
	 * (4:2:0) and 36.3 dB (4:4:4) on this 240x160 frame */
	rd_framepack_params_default(&p);
	p.encoding = RD_FRAMEPACK_JPEG;
	double last = 0;
	for (int q = 0; q < 3; q++) {
		static const int qs[] = {50, 75, 90};
		for (int s = 0; s < 2; s++) {
			int maxe;
			size_t n;
			p.quality = qs[q];
			p.subsamp = (enum rd_framepack_subsamp)s;
			CHECK((n = round_trip(enc, dec, &p, RD_FRAMEPACK_RGBA8, r.w, r.h, r.px[1],
					      4 * r.w, back)) > 0);
			double db = psnr_rgba8(r.px[1], back, (size_t)r.w * r.h, &maxe);
			int alpha = 1;
			for (int i = 0; i < r.w * r.h; i++)
				alpha &= back[4 * i + 3] == 255;
			printf("  jpeg q%d %s: %zu bytes, PSNR %.2f dB, max error %d\n", qs[q],
			       s ? "4:4:4" : "4:2:0", n, db, maxe);
			CHECK(alpha);
			if (qs[q] == 90)
				CHECK(db > (s ? 35.0 : 34.0));
			if (s == 0) {
				CHECK(db > last); /* quality buys fidelity */
				last = db;
			}
		}
	}
	rd_framepack_enc_destroy(enc);
	rd_framepack_dec_destroy(dec);
	free(back);
	for (int f = 1; f <= 3; f++)
		free(r.px[f]);
}

/* Bad input */

static void bounds_and_bad_input(void)
{
	struct rd_framepack_enc *enc = NULL;
	struct rd_framepack_dec *dec = NULL;
	struct rd_error err = {0};
	struct rd_framepack_params p;
	unsigned char px[4 * 16 * 16], out[8192], back[4 * 16 * 16];
	size_t n = 0;
	size_t b = rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16, 16, RD_FRAMEPACK_ZSTD);

	/* bounds: 0 where there is no frame */
	CHECK(b >= 1024 && b < sizeof(out));
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA8, 0, 16, RD_FRAMEPACK_ZSTD) == 0);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16, -1, RD_FRAMEPACK_ZSTD) == 0);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16385, 16, RD_FRAMEPACK_ZSTD) == 0);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16384, 16384, RD_FRAMEPACK_ZSTD) >
	      16384ull * 16384 * 4);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA16F, 16384, 16384, RD_FRAMEPACK_ZSTD) <
	      UINT32_MAX);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16384, 16384, RD_FRAMEPACK_JPEG) < UINT32_MAX);
	CHECK(rd_framepack_bound((enum rd_framepack_format)0, 16, 16, RD_FRAMEPACK_ZSTD) == 0);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16, 16, (enum rd_framepack_encoding)9) == 0);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGB10A2, 16, 16, RD_FRAMEPACK_JPEG) == 0);
	CHECK(rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16, 16, RD_FRAMEPACK_JPEG) >= 6 * 256);
	CHECK(rd_framepack_message_bound(RD_FRAMEPACK_RGBA8, 16, 16, RD_FRAMEPACK_ZSTD) == 128 + b);
	CHECK(rd_framepack_message_bound(RD_FRAMEPACK_RGBA8, 0, 16, RD_FRAMEPACK_ZSTD) == 0);
	CHECK(rd_framepack_enc_create(NULL, &err) == RD_ERR_INPUT);

	CHECK(rd_framepack_enc_create(&enc, &err) == RD_OK);
	CHECK(rd_framepack_dec_create(&dec, &err) == RD_OK);
	synth(RD_FRAMEPACK_RGBA8, 16, 16, 2, px, 64);
	rd_framepack_params_default(&p);
#define ENC_FAILS(e, pp, fmt, w, h, pix, stride, o, cap, why)                                      \
	do {                                                                                       \
		err.msg[0] = 0;                                                                    \
		enum rd_status st_ = rd_framepack_encode(e, pp, fmt, w, h, pix, stride, o, cap, &n, \
							 &err);                                    \
		if (st_ != RD_ERR_INPUT || !strstr(err.msg, why))                                  \
			printf("  line %d: got %d \"%s\", want \"%s\"\n", __LINE__, (int)st_,     \
			       err.msg, why);                                                      \
		CHECK(st_ == RD_ERR_INPUT && strstr(err.msg, why));                                \
	} while (0)
	ENC_FAILS(NULL, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "NULL");
	ENC_FAILS(enc, NULL, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "NULL");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, NULL, 64, out, sizeof(out), "NULL");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, NULL, sizeof(out), "NULL");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 0, 16, px, 64, out, sizeof(out), "size");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 0, px, 64, out, sizeof(out), "size");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, -3, 16, px, 64, out, sizeof(out), "size");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16385, 1, px, 65540, out, sizeof(out), "size");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 1, 16385, px, 4, out, sizeof(out), "size");
	ENC_FAILS(enc, &p, (enum rd_framepack_format)0, 16, 16, px, 64, out, sizeof(out), "format");
	ENC_FAILS(enc, &p, (enum rd_framepack_format)4, 16, 16, px, 64, out, sizeof(out), "format");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 63, out, sizeof(out), "stride");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, b - 1, "bound");
	p.level = 20;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "level");
	p.level = -8;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "level");
	rd_framepack_params_default(&p);
	p.encoding = (enum rd_framepack_encoding)0;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "encoding");
	p.encoding = RD_FRAMEPACK_DELTA_ZSTD;
	p.filter = (enum rd_framepack_filter)5;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "filter");
	rd_framepack_params_default(&p);
	p.encoding = RD_FRAMEPACK_JPEG;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA16F, 16, 16, px, 128, out, sizeof(out), "rgba8");
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGB10A2, 16, 16, px, 64, out, sizeof(out), "rgba8");
	p.quality = 0;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "quality");
	p.quality = 101;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "quality");
	p.quality = 90;
	p.subsamp = (enum rd_framepack_subsamp)7;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out, sizeof(out), "subsampling");
	/* 4:2:0 needs less than the bound, but the bound is the contract */
	p.subsamp = RD_FRAMEPACK_SUBSAMP_420;
	ENC_FAILS(enc, &p, RD_FRAMEPACK_RGBA8, 16, 16, px, 64, out,
		  rd_framepack_bound(RD_FRAMEPACK_RGBA8, 16, 16, RD_FRAMEPACK_JPEG) - 1, "bound");

	/* pack: the session id must be what a reader accepts */
	struct rd_frame_header h;
	unsigned char msg[8192];
	rd_framepack_params_default(&p);
	memset(&h, 0, sizeof(h));
	h.width = h.height = 16;
	h.format = RD_FRAMEPACK_RGBA8;
	memset(h.session, 'a', sizeof(h.session)); /* 33 chars, no NUL */
	CHECK(rd_framepack_pack(enc, &p, &h, px, 64, msg, sizeof(msg), &n, &err) == RD_ERR_INPUT);
	h.session[32] = 0;
	h.session[3] = '\n';
	CHECK(rd_framepack_pack(enc, &p, &h, px, 64, msg, sizeof(msg), &n, &err) == RD_ERR_INPUT);
	h.session[3] = 'a';
	CHECK(rd_framepack_pack(enc, &p, &h, px, 64, msg, 100, &n, &err) == RD_ERR_INPUT);
	h.width = 0;
	CHECK(rd_framepack_pack(enc, &p, &h, px, 64, msg, sizeof(msg), &n, &err) == RD_ERR_INPUT);
	h.width = 16;
	CHECK(rd_framepack_pack(enc, &p, &h, px, 64, msg, sizeof(msg), &n, &err) == RD_OK);
	CHECK(h.payload_bytes + 128 == n);

	/* decode: short buffers, corrupt and mismatched payloads */
	struct rd_frame_header g;
	const unsigned char *pl;
	CHECK(rd_framepack_message_parse(msg, n, &g, &pl, &err) == RD_OK);
	CHECK(rd_framepack_message_parse(msg, n - 1, &g, &pl, &err) == RD_ERR_INPUT);
	CHECK(rd_framepack_message_parse(msg, n + 1, &g, &pl, &err) == RD_ERR_INPUT);
	CHECK(rd_framepack_decode(dec, &g, pl, back, sizeof(back), &err) == RD_OK);
	CHECK(memcmp(back, px, sizeof(px)) == 0);
	CHECK(rd_framepack_decode(dec, &g, pl, back, sizeof(back) - 1, &err) == RD_ERR_INPUT);
	CHECK(rd_framepack_decode(NULL, &g, pl, back, sizeof(back), &err) == RD_ERR_INPUT);
	CHECK(rd_framepack_decode(dec, &g, NULL, back, sizeof(back), &err) == RD_ERR_INPUT);
	struct rd_frame_header bad = g;
	bad.payload_bytes = g.payload_bytes - 1; /* truncated frame */
	CHECK(rd_framepack_decode(dec, &bad, pl, back, sizeof(back), &err) == RD_ERR_INPUT);
	bad = g;
	bad.height = 15; /* the frame holds 16 rows */
	bad.raw_bytes = 15 * 64;
	CHECK(rd_framepack_decode(dec, &bad, pl, back, sizeof(back), &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "header says") != NULL);
	bad = g;
	bad.encoding = RD_FRAMEPACK_JPEG; /* zstd bytes read as JPEG */
	CHECK(rd_framepack_decode(dec, &bad, pl, back, sizeof(back), &err) == RD_ERR_INPUT);
	bad = g;
	bad.format = RD_FRAMEPACK_RGBA16F; /* raw size no longer matches */
	CHECK(rd_framepack_decode(dec, &bad, pl, back, sizeof(back), &err) == RD_ERR_INPUT);
	/* flipped bytes inside the zstd frame: an error, or (where zstd
	 * cannot tell) other pixels, never a crash */
	for (uint32_t i = 0; i < g.payload_bytes; i++) {
		unsigned char c[8192];
		memcpy(c, pl, g.payload_bytes);
		c[i] ^= 0x5a;
		enum rd_status st = rd_framepack_decode(dec, &g, c, back, sizeof(back), &err);
		CHECK(st == RD_OK || st == RD_ERR_INPUT);
	}
	/* a JPEG payload: garbage, truncation, another size */
	p.encoding = RD_FRAMEPACK_JPEG;
	CHECK(rd_framepack_pack(enc, &p, &h, px, 64, msg, sizeof(msg), &n, &err) == RD_OK);
	CHECK(rd_framepack_message_parse(msg, n, &g, &pl, &err) == RD_OK);
	CHECK(rd_framepack_decode(dec, &g, pl, back, sizeof(back), &err) == RD_OK);
	bad = g;
	bad.payload_bytes = g.payload_bytes / 2;
	CHECK(rd_framepack_decode(dec, &bad, pl, back, sizeof(back), &err) == RD_ERR_INPUT);
	bad = g;
	bad.width = 8;
	bad.raw_bytes = 8 * 16 * 4;
	CHECK(rd_framepack_decode(dec, &bad, pl, back, sizeof(back), &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "header says") != NULL);
	unsigned char junk[600];
	for (size_t i = 0; i < sizeof(junk); i++)
		junk[i] = (unsigned char)rnd();
	bad = g;
	bad.payload_bytes = sizeof(junk);
	CHECK(rd_framepack_decode(dec, &bad, junk, back, sizeof(back), &err) == RD_ERR_INPUT);
	rd_framepack_enc_destroy(enc);
	rd_framepack_dec_destroy(dec);
	rd_framepack_enc_destroy(NULL);
	rd_framepack_dec_destroy(NULL);
}

/* Allocation failures: fail the nth allocation for every n until a whole
 * create-encode-decode cycle gets through; each failure is a clean
 * RD_ERR_NOMEM, and the objects still work afterwards. */
static void allocation_failures(void)
{
	enum { W = 200, H = 120 };
	static unsigned char px[W * H * 8], back[W * H * 8], msg[W * H * 8 + 4096];
	int failures = 0, n;

	synth(RD_FRAMEPACK_RGBA16F, W, H, 2, px, W * 8);
	for (n = 0; n < 2000; n++) {
		struct rd_framepack_enc *enc = NULL;
		struct rd_framepack_dec *dec = NULL;
		struct rd_error err = {0};
		struct rd_framepack_params p;
		struct rd_frame_header h, g;
		const unsigned char *pl;
		size_t len;
		enum rd_status st;

		memset(&h, 0, sizeof(h));
		h.width = W;
		h.height = H;
		h.format = RD_FRAMEPACK_RGBA16F;
		rd_framepack_params_default(&p);
		p.encoding = RD_FRAMEPACK_DELTA_ZSTD;
		rd_mem_fail_after(n);
		st = rd_framepack_enc_create(&enc, &err);
		if (!st)
			st = rd_framepack_dec_create(&dec, &err);
		if (!st)
			st = rd_framepack_pack(enc, &p, &h, px, W * 8, msg, sizeof(msg), &len, &err);
		if (!st)
			st = rd_framepack_message_parse(msg, len, &g, &pl, &err);
		if (!st)
			st = rd_framepack_decode(dec, &g, pl, back, sizeof(back), &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK) {
			CHECK(memcmp(back, px, W * H * 8) == 0);
			rd_framepack_enc_destroy(enc);
			rd_framepack_dec_destroy(dec);
			break;
		}
		failures++;
		if (st != RD_ERR_NOMEM)
			printf("  allocation %d: %d \"%s\"\n", n, (int)st, err.msg);
		CHECK(st == RD_ERR_NOMEM);
		CHECK(strstr(err.msg, "memory") || strstr(err.msg, "allocat") ||
		      strstr(err.msg, "context"));
		/* a half-used encoder or decoder is still good */
		if (enc && dec) {
			CHECK(rd_framepack_pack(enc, &p, &h, px, W * 8, msg, sizeof(msg), &len,
						&err) == RD_OK);
			CHECK(rd_framepack_message_parse(msg, len, &g, &pl, &err) == RD_OK);
			CHECK(rd_framepack_decode(dec, &g, pl, back, sizeof(back), &err) == RD_OK);
			CHECK(memcmp(back, px, W * H * 8) == 0);
		} else
			CHECK(enc == NULL || dec == NULL);
		rd_framepack_enc_destroy(enc);
		rd_framepack_dec_destroy(dec);
	}
	printf("  %d allocation failures handled before a clean run\n", failures);
	CHECK(n < 2000 && failures >= 5);
}

/* test_framepack --write DIR: messages for test_framepack_client.sh, which
 * reads them with its own code written from protocol/frame.md. Each line
 * of DIR/index.txt: name format width height encoding filter; NAME.msg is
 * the message, NAME.raw the pixels it must decode to (JPEG: the input). */
static int write_corpus(const char *dir)
{
	static const int sizes[][2] = {{41, 29}, {2000, 70}};
	struct rd_framepack_enc *enc = NULL;
	struct rd_error err = {0};
	char path[512];
	FILE *index;
	int k = 0;

	snprintf(path, sizeof(path), "%s/index.txt", dir);
	if (!(index = fopen(path, "w")) || rd_framepack_enc_create(&enc, &err)) {
		fprintf(stderr, "test_framepack --write: cannot start in %s\n", dir);
		return 1;
	}
	for (size_t si = 0; si < 2; si++)
		for (size_t fi = 0; fi < 3; fi++)
			for (int e = 0; e < 8; e++) {
				enum rd_framepack_format fmt = formats[fi];
				int w = sizes[si][0], h = sizes[si][1];
				size_t bpp = rd_framepack_format_bytes(fmt), len;
				struct rd_framepack_params p;
				struct rd_frame_header hd;
				rd_framepack_params_default(&p);
				/* e: 0 zstd, 1..5 delta with filter e - 1, 6/7 JPEG */
				if (e >= 6 && fmt != RD_FRAMEPACK_RGBA8)
					continue;
				if (si == 1 && e == 5)
					continue; /* paeth: the small frame only (Python loops) */
				p.encoding = e == 0 ? RD_FRAMEPACK_ZSTD
					     : e < 6 ? RD_FRAMEPACK_DELTA_ZSTD
						     : RD_FRAMEPACK_JPEG;
				p.filter = e >= 1 && e <= 5 ? (enum rd_framepack_filter)(e - 1)
							    : RD_FRAMEPACK_FILTER_NONE;
				p.subsamp = e == 7 ? RD_FRAMEPACK_SUBSAMP_444 : RD_FRAMEPACK_SUBSAMP_420;
				unsigned char *px = malloc(bpp * w * h);
				size_t cap = rd_framepack_message_bound(fmt, w, h, p.encoding);
				unsigned char *msg = malloc(cap);
				synth(fmt, w, h, 3, px, bpp * w);
				memset(&hd, 0, sizeof(hd));
				/* one id of the full 32 characters, without a NUL */
				snprintf(hd.session, sizeof(hd.session), "%s",
					 k % 2 ? "s-py" : "client-test-0123456789abcdefghij");
				hd.sequence = (uint64_t)k + 1;
				hd.edit_seq = 1000 + (uint64_t)k;
				hd.width = (uint32_t)w;
				hd.height = (uint32_t)h;
				hd.format = fmt;
				hd.transfer = RD_FRAMEPACK_TRANSFER_PQ;
				hd.primaries = RD_FRAMEPACK_PRIMARIES_BT2020;
				hd.flags = RD_FRAME_FLAG_CLL;
				hd.spp_min = 3;
				hd.spp_mean = 3.5f;
				hd.error = 0.125f;
				hd.max_cll = 1000;
				hd.max_fall = 250;
				if (rd_framepack_pack(enc, &p, &hd, px, bpp * w, msg, cap, &len, &err)) {
					fprintf(stderr, "test_framepack --write: %s\n", err.msg);
					return 1;
				}
				for (int pass = 0; pass < 2; pass++) {
					FILE *f;
					snprintf(path, sizeof(path), "%s/f%02d.%s", dir, k, pass ? "raw" : "msg");
					if (!(f = fopen(path, "wb")) ||
					    fwrite(pass ? px : msg, 1, pass ? bpp * w * h : len, f) !=
						    (pass ? bpp * w * h : len) ||
					    fclose(f)) {
						fprintf(stderr, "test_framepack --write: cannot write %s\n",
							path);
						return 1;
					}
				}
				fprintf(index, "f%02d %d %d %d %d %d\n", k, (int)fmt, w, h,
					(int)p.encoding, (int)hd.filter);
				free(px);
				free(msg);
				k++;
			}
	rd_framepack_enc_destroy(enc);
	return fclose(index) != 0;
}

int main(int argc, char **argv)
{
	if (argc == 3 && !strcmp(argv[1], "--write"))
		return write_corpus(argv[2]);
	RUN(header_golden_and_round_trip);
	RUN(header_field_offsets);
	RUN(header_rejected);
	RUN(zstd_and_delta_round_trips);
	RUN(zstd_workers_round_trip);
	RUN(noise_stays_within_bounds);
	RUN(filters_pay_off);
	RUN(rendered_frames);
	RUN(bounds_and_bad_input);
	RUN(allocation_failures);
	TEST_MAIN_END();
}
