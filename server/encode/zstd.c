/* zstd for frame payloads: compression and decompression contexts whose
 * allocations go through core/mem.h, one-shot and streamed frames.
 * encode/ — the only file that includes zstd.h. */
#include "framepack.h"

#include <string.h>

/* ZSTD_createCCtx_advanced (custom allocator) and
 * ZSTD_c_literalCompressionMode: experimental API, which Debian's shared
 * libzstd exports; header and library come from the same package. */
#define ZSTD_STATIC_LINKING_ONLY
#include <zstd.h>
#include <zstd_errors.h>

#include "core/mem.h"

struct rd_framepack__zenc {
	ZSTD_CCtx *cctx;
	int workers;
};

struct rd_framepack__zdec {
	ZSTD_DCtx *dctx;
};

static void *zmem_alloc(void *opaque, size_t size)
{
	(void)opaque;
	return rd_malloc(size);
}

static void zmem_free(void *opaque, void *p)
{
	(void)opaque;
	rd_free(p);
}

static const ZSTD_customMem zmem = {zmem_alloc, zmem_free, NULL};

static enum rd_status zfail(struct rd_error *err, const char *what, size_t code)
{
	ZSTD_ErrorCode e = ZSTD_getErrorCode(code);
	enum rd_status st = e == ZSTD_error_memory_allocation ? RD_ERR_NOMEM
			    : e == ZSTD_error_dstSize_tooSmall ? RD_ERR_INPUT
							       : RD_ERR_RUNTIME;
	return rd_error_set(err, st, "zstd %s: %s", what, ZSTD_getErrorName(code));
}

size_t rd_framepack__zstd_bound(size_t n) { return ZSTD_compressBound(n); }

void rd_framepack__zenc_workers(struct rd_framepack__zenc *z, int workers)
{
	z->workers = workers > 0 ? (workers < 16 ? workers : 16) : 0;
}

enum rd_status rd_framepack__zenc_create(struct rd_framepack__zenc **out, struct rd_error *err)
{
	struct rd_framepack__zenc *z = rd_calloc(1, sizeof(*z));

	*out = NULL;
	if (!z)
		return rd_error_set(err, RD_ERR_NOMEM, "zstd: out of memory");
	z->cctx = ZSTD_createCCtx_advanced(zmem);
	if (!z->cctx) {
		rd_free(z);
		return rd_error_set(err, RD_ERR_NOMEM, "zstd: cannot create a compression context");
	}
	*out = z;
	return RD_OK;
}

void rd_framepack__zenc_destroy(struct rd_framepack__zenc *z)
{
	if (!z)
		return;
	ZSTD_freeCCtx(z->cctx);
	rd_free(z);
}

/* Resets the context to level (and literal coding) with no dictionary;
 * parameters persist across frames, so set them every time. */
static enum rd_status zenc_setup(struct rd_framepack__zenc *z, int level, int literals,
				 struct rd_error *err)
{
	size_t r = ZSTD_CCtx_reset(z->cctx, ZSTD_reset_session_and_parameters);

	if (!ZSTD_isError(r))
		r = ZSTD_CCtx_setParameter(z->cctx, ZSTD_c_compressionLevel, level);
	if (!ZSTD_isError(r))
		r = ZSTD_CCtx_setParameter(z->cctx, ZSTD_c_literalCompressionMode,
					   literals ? ZSTD_ps_enable : ZSTD_ps_auto);
	/* the frame records its content size (the decoder checks it against
	 * the header); no checksum, as by default: TCP already has one */
	if (!ZSTD_isError(r))
		r = ZSTD_CCtx_setParameter(z->cctx, ZSTD_c_contentSizeFlag, 1);
	/* Debian's libzstd is built with ZSTD_MULTITHREAD: a frame over a
	 * job's size (a few window sizes) is compressed by the workers */
	if (!ZSTD_isError(r) && z->workers > 0)
		r = ZSTD_CCtx_setParameter(z->cctx, ZSTD_c_nbWorkers, z->workers);
	return ZSTD_isError(r) ? zfail(err, "parameters", r) : RD_OK;
}

enum rd_status rd_framepack__zenc_once(struct rd_framepack__zenc *z, int level, int literals,
				       const void *src, size_t n, void *dst, size_t cap,
				       size_t *len, struct rd_error *err)
{
	enum rd_status st = zenc_setup(z, level, literals, err);
	size_t r;

	if (st)
		return st;
	r = ZSTD_compress2(z->cctx, dst, cap, src, n);
	if (ZSTD_isError(r))
		return zfail(err, "compress", r);
	*len = r;
	return RD_OK;
}

enum rd_status rd_framepack__zenc_begin(struct rd_framepack__zenc *z, int level, int literals,
					size_t total, struct rd_error *err)
{
	enum rd_status st = zenc_setup(z, level, literals, err);
	size_t r;

	if (st)
		return st;
	/* the frame header records the size, and zstd sizes its window and
	 * tables for it as the one-shot call would */
	r = ZSTD_CCtx_setPledgedSrcSize(z->cctx, total);
	return ZSTD_isError(r) ? zfail(err, "pledged size", r) : RD_OK;
}

enum rd_status rd_framepack__zenc_feed(struct rd_framepack__zenc *z, const void *src, size_t n,
				       void *dst, size_t cap, size_t *pos, struct rd_error *err)
{
	ZSTD_inBuffer in = {src, n, 0};
	ZSTD_outBuffer o = {dst, cap, *pos};

	while (in.pos < in.size) {
		size_t r = ZSTD_compressStream2(z->cctx, &o, &in, ZSTD_e_continue);
		if (ZSTD_isError(r))
			return zfail(err, "compress", r);
		if (o.pos == o.size && in.pos < in.size)
			return rd_error_set(err, RD_ERR_INPUT, "zstd compress: output buffer full");
	}
	*pos = o.pos;
	return RD_OK;
}

enum rd_status rd_framepack__zenc_end(struct rd_framepack__zenc *z, void *dst, size_t cap,
				      size_t *pos, struct rd_error *err)
{
	ZSTD_inBuffer in = {NULL, 0, 0};
	ZSTD_outBuffer o = {dst, cap, *pos};
	size_t r;

	do {
		r = ZSTD_compressStream2(z->cctx, &o, &in, ZSTD_e_end);
		if (ZSTD_isError(r))
			return zfail(err, "compress", r);
		if (r && o.pos == o.size)
			return rd_error_set(err, RD_ERR_INPUT, "zstd compress: output buffer full");
	} while (r);
	*pos = o.pos;
	return RD_OK;
}

enum rd_status rd_framepack__zdec_create(struct rd_framepack__zdec **out, struct rd_error *err)
{
	struct rd_framepack__zdec *z = rd_calloc(1, sizeof(*z));

	*out = NULL;
	if (!z)
		return rd_error_set(err, RD_ERR_NOMEM, "zstd: out of memory");
	z->dctx = ZSTD_createDCtx_advanced(zmem);
	if (!z->dctx) {
		rd_free(z);
		return rd_error_set(err, RD_ERR_NOMEM,
				    "zstd: cannot create a decompression context");
	}
	*out = z;
	return RD_OK;
}

void rd_framepack__zdec_destroy(struct rd_framepack__zdec *z)
{
	if (!z)
		return;
	ZSTD_freeDCtx(z->dctx);
	rd_free(z);
}

enum rd_status rd_framepack__zdec_once(struct rd_framepack__zdec *z, const void *src, size_t n,
				       void *dst, size_t want, struct rd_error *err)
{
	unsigned long long size = ZSTD_getFrameContentSize(src, n);
	size_t frame, r;

	/* one frame that says it holds exactly the pixels, and nothing after
	 * it: a payload that decodes to anything else is corrupt */
	if (size == ZSTD_CONTENTSIZE_ERROR)
		return rd_error_set(err, RD_ERR_INPUT, "zstd payload: not a zstd frame");
	if (size != (unsigned long long)want)
		return rd_error_set(err, RD_ERR_INPUT,
				    "zstd payload: frame holds %llu bytes, the header says %zu",
				    size == ZSTD_CONTENTSIZE_UNKNOWN ? 0ull : size, want);
	frame = ZSTD_findFrameCompressedSize(src, n);
	if (ZSTD_isError(frame) || frame != n)
		return rd_error_set(err, RD_ERR_INPUT, "zstd payload: %s",
				    ZSTD_isError(frame) ? ZSTD_getErrorName(frame)
							: "bytes after the frame");
	r = ZSTD_decompressDCtx(z->dctx, dst, want, src, n);
	if (ZSTD_isError(r)) {
		if (ZSTD_getErrorCode(r) == ZSTD_error_memory_allocation)
			return zfail(err, "decompress", r);
		return rd_error_set(err, RD_ERR_INPUT, "zstd payload: %s", ZSTD_getErrorName(r));
	}
	if (r != want)
		return rd_error_set(err, RD_ERR_INPUT, "zstd payload: %zu bytes, want %zu", r, want);
	return RD_OK;
}
