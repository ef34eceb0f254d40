/* JPEG for the low-bandwidth SDR stream: TurboJPEG compression of RGBA8
 * frames into the caller's buffer, and decompression back to RGBA8.
 * encode/ — the only file that includes turbojpeg.h. */
#include "framepack.h"

#include <turbojpeg.h>

#include "core/mem.h"

struct rd_framepack__jenc {
	tjhandle tj;
};

struct rd_framepack__jdec {
	tjhandle tj;
};

size_t rd_framepack__jpeg_bound(int width, int height)
{
	/* 4:4:4 needs the most: 6 bytes a pixel of padded MCUs, + 2048 */
	unsigned long n = tjBufSize(width, height, TJSAMP_444);
	return n == (unsigned long)-1 ? 0 : (size_t)n;
}

enum rd_status rd_framepack__jenc_create(struct rd_framepack__jenc **out, struct rd_error *err)
{
	struct rd_framepack__jenc *j = rd_calloc(1, sizeof(*j));

	*out = NULL;
	if (!j)
		return rd_error_set(err, RD_ERR_NOMEM, "jpeg: out of memory");
	j->tj = tjInitCompress();
	if (!j->tj) {
		rd_free(j);
		return rd_error_set(err, RD_ERR_RUNTIME, "jpeg: cannot create a compressor: %s",
				    tjGetErrorStr2(NULL));
	}
	*out = j;
	return RD_OK;
}

void rd_framepack__jenc_destroy(struct rd_framepack__jenc *j)
{
	if (!j)
		return;
	tjDestroy(j->tj);
	rd_free(j);
}

enum rd_status rd_framepack__jenc_compress(struct rd_framepack__jenc *j, const void *rgba,
					   int width, int height, size_t stride, int quality,
					   int subsamp444, void *dst, size_t cap, size_t *len,
					   struct rd_error *err)
{
	int ss = subsamp444 ? TJSAMP_444 : TJSAMP_420;
	unsigned char *buf = dst;
	unsigned long size = tjBufSize(width, height, ss);

	/* with NOREALLOC TurboJPEG takes the buffer to be tjBufSize long and
	 * never grows it, so that is what the caller must have given */
	if (size == (unsigned long)-1 || cap < size)
		return rd_error_set(err, RD_ERR_INPUT, "jpeg: output buffer of %zu bytes, need %lu",
				    cap, size);
	if (stride > (size_t)0x7fffffff)
		return rd_error_set(err, RD_ERR_INPUT, "jpeg: row stride too large");
	if (tjCompress2(j->tj, rgba, width, (int)stride, height, TJPF_RGBX, &buf, &size, ss,
			quality, TJFLAG_NOREALLOC) != 0)
		return rd_error_set(err, RD_ERR_RUNTIME, "jpeg compress: %s",
				    tjGetErrorStr2(j->tj));
	*len = size;
	return RD_OK;
}

enum rd_status rd_framepack__jdec_create(struct rd_framepack__jdec **out, struct rd_error *err)
{
	struct rd_framepack__jdec *j = rd_calloc(1, sizeof(*j));

	*out = NULL;
	if (!j)
		return rd_error_set(err, RD_ERR_NOMEM, "jpeg: out of memory");
	j->tj = tjInitDecompress();
	if (!j->tj) {
		rd_free(j);
		return rd_error_set(err, RD_ERR_RUNTIME, "jpeg: cannot create a decompressor: %s",
				    tjGetErrorStr2(NULL));
	}
	*out = j;
	return RD_OK;
}

void rd_framepack__jdec_destroy(struct rd_framepack__jdec *j)
{
	if (!j)
		return;
	tjDestroy(j->tj);
	rd_free(j);
}

enum rd_status rd_framepack__jdec_decompress(struct rd_framepack__jdec *j, const void *src,
					     size_t n, int width, int height, void *dst,
					     struct rd_error *err)
{
	int w = 0, h = 0, ss = 0, cs = 0;

	if (n > 0xffffffffu)
		return rd_error_set(err, RD_ERR_INPUT, "jpeg payload: too large");
	if (tjDecompressHeader3(j->tj, src, (unsigned long)n, &w, &h, &ss, &cs) != 0)
		return rd_error_set(err, RD_ERR_INPUT, "jpeg payload: %s", tjGetErrorStr2(j->tj));
	if (w != width || h != height)
		return rd_error_set(err, RD_ERR_INPUT, "jpeg payload: %dx%d, the header says %dx%d",
				    w, h, width, height);
	/* a truncated or damaged stream is a warning to libjpeg (it pads
	 * with grey); for a frame it is an error */
	if (tjDecompress2(j->tj, src, (unsigned long)n, dst, width, 4 * width, height, TJPF_RGBA,
			  TJFLAG_STOPONWARNING) != 0)
		return rd_error_set(err, RD_ERR_INPUT, "jpeg payload: %s", tjGetErrorStr2(j->tj));
	return RD_OK;
}
