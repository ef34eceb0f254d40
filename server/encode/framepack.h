/* Frame messages for the stream: a fixed 128-byte little-endian header and a
 * payload of the frame's pixels as zstd (raw or delta-filtered) or JPEG.
 * encode/ — the byte layout is protocol/frame.md; it never includes color/,
 * so its enums mirror color/frame.h's numbering instead. */
#ifndef RD_ENCODE_FRAMEPACK_H
#define RD_ENCODE_FRAMEPACK_H

#include <stddef.h>
#include <stdint.h>

#include "core/err.h"

/* Header layout version 1: bytes, magic. New fields are appended (the
 * header grows, header_bytes says by how much, version stays); version
 * changes only when a reader of the old layout would misread the new. */
#define RD_FRAME_HEADER_BYTES 128
#define RD_FRAME_VERSION 1
#define RD_FRAME_MAGIC "RAYD"
/* A session id is up to 32 bytes of printable ASCII (0x21..0x7e),
 * NUL-padded in the header. */
#define RD_FRAME_SESSION_BYTES 32
/* The largest width or height a frame may have (the scene's cap). */
#define RD_FRAMEPACK_MAX_SIDE 16384
/* Delta payloads are cut into bands of floor(2^17 / width) rows (at least
 * 8), so each byte plane of a band is at most one 128 KiB zstd block. */
#define RD_FRAMEPACK_BAND_PIXELS 131072

/* Pixel formats: the numbering of color/frame.h's enum rd_frame_format. */
enum rd_framepack_format {
	RD_FRAMEPACK_RGBA8 = 1, /* 4 bytes R, G, B, 255 */
	RD_FRAMEPACK_RGB10A2,   /* LE u32: R bits 0-9, G 10-19, B 20-29, A 30-31 */
	RD_FRAMEPACK_RGBA16F    /* 4 LE IEEE halves R, G, B, A */
};

/* Transfer functions and primaries: ITU-T H.273 code points (as PNG cICP
 * and encode.h's rd_png_cicp). */
enum rd_framepack_transfer {
	RD_FRAMEPACK_TRANSFER_BT1886 = 1, /* BT.709 signal, BT.1886 display */
	RD_FRAMEPACK_TRANSFER_LINEAR = 8, /* scRGB halves: 1.0 = 80 cd/m^2 */
	RD_FRAMEPACK_TRANSFER_SRGB = 13,
	RD_FRAMEPACK_TRANSFER_PQ = 16 /* SMPTE ST 2084 */
};
enum rd_framepack_primaries {
	RD_FRAMEPACK_PRIMARIES_BT709 = 1,
	RD_FRAMEPACK_PRIMARIES_BT2020 = 9,
	RD_FRAMEPACK_PRIMARIES_P3D65 = 12
};

/* What the payload is. */
enum rd_framepack_encoding {
	RD_FRAMEPACK_ZSTD = 1,       /* one zstd frame of the raw pixels */
	RD_FRAMEPACK_DELTA_ZSTD = 2, /* one zstd frame of filtered pixels */
	RD_FRAMEPACK_JPEG = 3        /* a baseline JFIF stream (RGBA8 only) */
};

/* The delta filters of RD_FRAMEPACK_DELTA_ZSTD: PNG's filter types, applied
 * to every row, per sample (a byte of RGBA8, a 10- or 2-bit field of
 * RGB10A2, a 16-bit word of RGBA16F), modulo the sample's range. a is the
 * same sample of the pixel to the left, b above, c above-left (0 outside
 * the image). The residual pixels then go out band by band as byte planes
 * (rd_framepack_band_rows, protocol/frame.md). */
enum rd_framepack_filter {
	RD_FRAMEPACK_FILTER_NONE = 0,  /* other encodings; delta: planes only */
	RD_FRAMEPACK_FILTER_SUB = 1,   /* x - a */
	RD_FRAMEPACK_FILTER_UP = 2,    /* x - b */
	RD_FRAMEPACK_FILTER_AVG = 3,   /* x - floor((a + b) / 2) */
	RD_FRAMEPACK_FILTER_PAETH = 4  /* x - PaethPredictor(a, b, c) */
};

/* Header flags (bit numbers as in protocol/frame.md); readers ignore bits
 * they do not know. */
#define RD_FRAME_FLAG_MDCV 0x1u    /* the ST 2086 fields are meaningful */
#define RD_FRAME_FLAG_CLL 0x2u     /* MaxCLL / MaxFALL are meaningful */
#define RD_FRAME_FLAG_FINAL 0x4u   /* the stop target was reached */
#define RD_FRAME_FLAG_PREVIEW 0x8u /* reduced resolution during interaction */

/* One frame message's header. Written by rd_framepack_header_write in the
 * field order of protocol/frame.md; every integer little-endian, floats
 * IEEE binary32. */
struct rd_frame_header {
	uint16_t version;      /* read: the sender's; write: RD_FRAME_VERSION */
	uint16_t header_bytes; /* read: where the payload starts; write: 128 */
	char session[RD_FRAME_SESSION_BYTES + 1]; /* NUL-terminated id */
	uint64_t sequence;     /* frame number within the subscription */
	uint64_t edit_seq;     /* sequence number of the last edit reflected */
	uint32_t width, height;
	enum rd_framepack_format format;
	uint8_t transfer;  /* H.273 code point, enum rd_framepack_transfer */
	uint8_t primaries; /* H.273 code point, enum rd_framepack_primaries */
	enum rd_framepack_encoding encoding;
	enum rd_framepack_filter filter;
	int8_t level;     /* informational: the zstd level or JPEG quality */
	uint16_t flags;   /* RD_FRAME_FLAG_* */
	uint32_t spp_min; /* fewest samples of any pixel */
	float spp_mean;
	float error;      /* relative MSE estimate; negative: not estimated */
	float render_ms;  /* render time behind this frame (PROTOCOL.md) */
	float encode_ms;  /* payload encoding time */
	uint32_t payload_bytes; /* bytes after the header */
	uint32_t raw_bytes;     /* width * height * bytes a pixel, decoded */
	/* SMPTE ST 2086 mastering display (PNG mDCv units): R, G, B, white
	 * CIE 1931 x, y in 0.00002; luminance in 0.0001 cd/m^2 */
	uint16_t mdcv_xy[8];
	uint32_t mdcv_max_lum, mdcv_min_lum;
	/* CTA-861.3 content light levels, cd/m^2 (HDMI units) */
	uint16_t max_cll, max_fall;
};

/* Bytes a pixel of a format (0 outside the enum). */
size_t rd_framepack_format_bytes(enum rd_framepack_format f);
/* "zstd", "delta-zstd", "jpeg" / "none", "sub", "up", "avg", "paeth"
 * (static), or NULL outside the enum. */
const char *rd_framepack_encoding_name(enum rd_framepack_encoding e);
const char *rd_framepack_filter_name(enum rd_framepack_filter f);

/* Serialises h into out with explicit little-endian stores: magic, version
 * RD_FRAME_VERSION, header_bytes RD_FRAME_HEADER_BYTES (h's own version
 * and header_bytes are ignored), then every field. The session id is
 * copied up to its NUL or 32 bytes and padded with NUL. Writes exactly
 * RD_FRAME_HEADER_BYTES bytes; checks nothing (rd_framepack_pack does). */
void rd_framepack_header_write(const struct rd_frame_header *h,
			       unsigned char out[RD_FRAME_HEADER_BYTES]);

/* Parses the header at the start of buf (len bytes: at least the sender's
 * header_bytes; trailing bytes beyond it are the payload and are not
 * looked at). Returns RD_OK with *out filled, or RD_ERR_INPUT (out
 * unspecified) for: fewer than 8 or than header_bytes bytes, a magic other
 * than "RAYD", a version other than 1, header_bytes under 128, a session
 * id with a byte outside 0x21..0x7e before its NUL padding or a non-NUL
 * after it, width or height outside 1..16384, an unknown format or
 * encoding, JPEG for a format other than RGBA8, a filter over 4 with
 * delta-zstd or other than 0 without, raw_bytes not width * height *
 * bytes a pixel, or payload_bytes over rd_framepack_bound. Transfer and
 * primaries are passed through unchecked. Thread-safe (no state). */
enum rd_status rd_framepack_header_read(const unsigned char *buf, size_t len,
					struct rd_frame_header *out,
					struct rd_error *err);

/* A whole message: rd_framepack_header_read, then header_bytes +
 * payload_bytes must equal len exactly. *payload points into buf. */
enum rd_status rd_framepack_message_parse(const unsigned char *buf, size_t len,
					  struct rd_frame_header *out,
					  const unsigned char **payload,
					  struct rd_error *err);

/* Rows in a band of a delta payload (the last band of a frame may have
 * fewer): RD_FRAMEPACK_BAND_PIXELS / width, or 0 outside 1..16384. */
int rd_framepack_band_rows(int width);

/* The largest payload an encoding can produce for a frame of that format
 * and size (zstd: ZSTD_compressBound of the raw bytes; JPEG: tjBufSize at
 * 4:4:4, about 6 bytes a pixel). 0 for a size outside 1..16384, an unknown
 * format or encoding, or JPEG of a format other than RGBA8. */
size_t rd_framepack_bound(enum rd_framepack_format fmt, int width, int height,
			  enum rd_framepack_encoding enc);
/* RD_FRAME_HEADER_BYTES + rd_framepack_bound (0 where that is 0). */
size_t rd_framepack_message_bound(enum rd_framepack_format fmt, int width,
				  int height, enum rd_framepack_encoding enc);

/* How a subscriber wants its frames encoded. */
enum rd_framepack_subsamp {
	RD_FRAMEPACK_SUBSAMP_420 = 0, /* chroma halved both ways */
	RD_FRAMEPACK_SUBSAMP_444 = 1  /* full chroma */
};
struct rd_framepack_params {
	enum rd_framepack_encoding encoding;
	int level;    /* zstd level, -7..19; negative: zstd's fast levels */
	int literals; /* with a negative level: entropy-code literals anyway
		       * (ZSTD_c_literalCompressionMode; negative levels store
		       * noisy pixels raw without it) */
	enum rd_framepack_filter filter; /* delta-zstd */
	int quality;                     /* JPEG, 1..100 */
	enum rd_framepack_subsamp subsamp;
	int workers; /* zstd: 0 compresses on the caller's thread; N > 0 splits
		      * big frames into jobs for N zstd worker threads
		      * (ZSTD_c_nbWorkers; the output is still one zstd frame) */
};
/* zstd level 1, the delta filter that measured best (AVG; tests/bench),
 * JPEG quality 90 at 4:2:0 — encoding RD_FRAMEPACK_ZSTD. */
void rd_framepack_params_default(struct rd_framepack_params *p);

/* A subscriber's encoder: a zstd compression context (its allocations go
 * through core/mem.h), a TurboJPEG compressor and a 1 MiB band buffer for
 * the delta filter, made once. A frame then allocates nothing of ours;
 * zstd sizes its workspace on the first frame of a size or level and keeps
 * it, and libjpeg allocates inside each JPEG compression (outside
 * core/mem.h). One thread at a time per encoder; encoders are
 * independent. */
struct rd_framepack_enc;

/* Returns RD_OK with *out owned by the caller, or RD_ERR_NOMEM /
 * RD_ERR_RUNTIME (a library refused to make its context). */
enum rd_status rd_framepack_enc_create(struct rd_framepack_enc **out,
				       struct rd_error *err);
/* NULL is a no-op. */
void rd_framepack_enc_destroy(struct rd_framepack_enc *enc);

/* Encodes width x height pixels of fmt (row y at pixels + y * stride,
 * stride >= width * bytes a pixel; borrowed for the call) as p says into
 * out (cap bytes; rd_framepack_bound is always enough: JPEG needs its
 * bound at the chosen subsampling, so pass the bound). *len gets the
 * payload's size. Returns RD_OK, RD_ERR_INPUT (NULL, size outside
 * 1..16384, short stride, unknown format or encoding, JPEG of a format
 * other than RGBA8, filter over 4 for delta-zstd, level outside
 * -7..19, quality outside 1..100, cap under the bound), RD_ERR_NOMEM or
 * RD_ERR_RUNTIME, with a message. */
enum rd_status rd_framepack_encode(struct rd_framepack_enc *enc,
				   const struct rd_framepack_params *p,
				   enum rd_framepack_format fmt, int width,
				   int height, const void *pixels,
				   size_t stride, void *out, size_t cap,
				   size_t *len, struct rd_error *err);

/* A whole message: the payload as rd_framepack_encode encodes it, after
 * h's header. Takes width, height, format and the descriptive fields from
 * *h and fills in its version, header_bytes, encoding, filter, level,
 * payload_bytes, raw_bytes and encode_ms (this call's encoding time)
 * before writing it. Needs cap >= rd_framepack_message_bound. *len gets the
 * message size. Errors as rd_framepack_encode, plus RD_ERR_INPUT for a
 * session id that the reader would reject. */
enum rd_status rd_framepack_pack(struct rd_framepack_enc *enc,
				 const struct rd_framepack_params *p,
				 struct rd_frame_header *h, const void *pixels,
				 size_t stride, unsigned char *out, size_t cap,
				 size_t *len, struct rd_error *err);

/* A decoder (tests, remote render nodes, error measurement): a zstd
 * decompression context, a TurboJPEG decompressor and a 1 MiB band buffer.
 * One thread at a time. */
struct rd_framepack_dec;
enum rd_status rd_framepack_dec_create(struct rd_framepack_dec **out,
				       struct rd_error *err);
void rd_framepack_dec_destroy(struct rd_framepack_dec *dec);

/* Decodes the payload (h->payload_bytes bytes) of a frame whose header h
 * was read by rd_framepack_header_read into out: h->raw_bytes bytes of
 * packed pixels (stride width * bytes a pixel), row 0 at the top; JPEG
 * gives RGBA8 with alpha 255. Returns RD_OK, RD_ERR_INPUT (NULL, a header
 * the reader would reject, cap < raw_bytes, a corrupt payload or one that
 * decodes to another size) or RD_ERR_NOMEM / RD_ERR_RUNTIME. out may be
 * partly written on error. */
enum rd_status rd_framepack_decode(struct rd_framepack_dec *dec,
				   const struct rd_frame_header *h,
				   const void *payload, void *out, size_t cap,
				   struct rd_error *err);

/* Internal to encode/: the codec layer that framepack.c drives. zstd.c is
 * the only file that includes <zstd.h>, jpeg.c the only one that includes
 * <turbojpeg.h>. Errors carry the library's message. */
struct rd_framepack__zenc;
struct rd_framepack__zdec;
struct rd_framepack__jenc;
struct rd_framepack__jdec;

size_t rd_framepack__zstd_bound(size_t n);
enum rd_status rd_framepack__zenc_create(struct rd_framepack__zenc **out,
					 struct rd_error *err);
void rd_framepack__zenc_destroy(struct rd_framepack__zenc *z);
/* One-shot: n bytes of src as one zstd frame into dst (cap bytes). */
/* The worker threads of the next frames (0: none). */
void rd_framepack__zenc_workers(struct rd_framepack__zenc *z, int workers);
enum rd_status rd_framepack__zenc_once(struct rd_framepack__zenc *z, int level,
				       int literals, const void *src, size_t n,
				       void *dst, size_t cap, size_t *len,
				       struct rd_error *err);
/* Streaming: begin with the total size to come, feed pieces (each appended
 * at dst + *pos, *pos advanced), end to finish the frame. */
enum rd_status rd_framepack__zenc_begin(struct rd_framepack__zenc *z, int level,
					int literals, size_t total,
					struct rd_error *err);
enum rd_status rd_framepack__zenc_feed(struct rd_framepack__zenc *z,
				       const void *src, size_t n, void *dst,
				       size_t cap, size_t *pos,
				       struct rd_error *err);
enum rd_status rd_framepack__zenc_end(struct rd_framepack__zenc *z, void *dst,
				      size_t cap, size_t *pos,
				      struct rd_error *err);
enum rd_status rd_framepack__zdec_create(struct rd_framepack__zdec **out,
					 struct rd_error *err);
void rd_framepack__zdec_destroy(struct rd_framepack__zdec *z);
/* Decompresses exactly one frame of exactly `want` bytes into dst. */
enum rd_status rd_framepack__zdec_once(struct rd_framepack__zdec *z,
				       const void *src, size_t n, void *dst,
				       size_t want, struct rd_error *err);

size_t rd_framepack__jpeg_bound(int width, int height);
enum rd_status rd_framepack__jenc_create(struct rd_framepack__jenc **out,
					 struct rd_error *err);
void rd_framepack__jenc_destroy(struct rd_framepack__jenc *j);
/* RGBA8 (alpha ignored) into dst, which must hold the 4:4:4 bound. */
enum rd_status rd_framepack__jenc_compress(struct rd_framepack__jenc *j,
					   const void *rgba, int width,
					   int height, size_t stride,
					   int quality, int subsamp444,
					   void *dst, size_t cap, size_t *len,
					   struct rd_error *err);
enum rd_status rd_framepack__jdec_create(struct rd_framepack__jdec **out,
					 struct rd_error *err);
void rd_framepack__jdec_destroy(struct rd_framepack__jdec *j);
/* A JPEG of exactly width x height into packed RGBA8 (alpha 255). */
enum rd_status rd_framepack__jdec_decompress(struct rd_framepack__jdec *j,
					     const void *src, size_t n,
					     int width, int height, void *dst,
					     struct rd_error *err);

#endif
