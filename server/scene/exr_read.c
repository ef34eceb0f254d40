/* EXR files read through the OpenEXR C API (OpenEXRCore): any scanline
 * pixel type into float planes, from a file or from memory. scene/ — with
 * encode/exr.c (the writer), the only files that include openexr.h. */
#include "exr_read.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <openexr.h>

#include "core/mem.h"

/* Caps on what a file may make us allocate. */
#define EXR_MAX_SIDE 65536
#define EXR_MAX_CHANNELS 256
#define EXR_MAX_FLOATS ((uint64_t)1 << 30) /* 4 GiB of planes */
#define EXR_NAME_CAP 64 /* sizeof(*rd_exr_image.names) */
#define EXR_IO_MAX ((uint64_t)1 << 30) /* bytes per pread */

/* Our own stream: a file descriptor (open errors carry errno) or bytes in
 * memory (mem not NULL), and the library's detailed message for the
 * reply. */
struct exr_stream {
	int fd;
	const unsigned char *mem;
	size_t mem_size;
	char detail[128];
};

/* The stream of the call in progress on this thread: OpenEXR reports on
 * the thread that hit the error, and the error callback is not given the
 * user data (encode/exr.c says why it cannot ask the context). */
static _Thread_local struct exr_stream *exr_current;

static void stream_on_error(exr_const_context_t ctxt, exr_result_t code,
			    const char *msg)
{
	struct exr_stream *s = exr_current;

	(void)ctxt;
	(void)code;
	/* The first message is the cause; later ones are consequences. */
	if (s && !s->detail[0] && msg)
		snprintf(s->detail, sizeof(s->detail), "%s", msg);
}

static int64_t stream_read(exr_const_context_t ctxt, void *ud, void *buffer,
			   uint64_t sz, uint64_t offset,
			   exr_stream_error_func_ptr_t error_cb)
{
	struct exr_stream *s = ud;
	uint64_t done = 0;

	if (sz > (uint64_t)INT64_MAX || offset > (uint64_t)INT64_MAX - sz)
		return -1;
	if (s->mem) {
		/* past the end: a short count, as a file's */
		uint64_t n = offset >= s->mem_size ? 0 : s->mem_size - offset;
		n = n < sz ? n : sz;
		if (n)
			memcpy(buffer, s->mem + offset, (size_t)n);
		return (int64_t)n;
	}
	while (done < sz) {
		size_t want = (size_t)(sz - done > EXR_IO_MAX ? EXR_IO_MAX
							      : sz - done);
		ssize_t n = pread(s->fd, (char *)buffer + done, want,
				  (off_t)(offset + done));
		if (n < 0) {
			if (errno == EINTR)
				continue;
			error_cb(ctxt, EXR_ERR_READ_IO, "read failed: %s",
				 strerror(errno));
			return -1;
		}
		if (n == 0)
			break; /* end of file: the caller sees the short count */
		done += (uint64_t)n;
	}
	return (int64_t)done;
}

static int64_t stream_size(exr_const_context_t ctxt, void *ud)
{
	struct exr_stream *s = ud;
	struct stat st;

	(void)ctxt;
	if (s->mem)
		return (int64_t)s->mem_size;
	if (fstat(s->fd, &st) != 0 || !S_ISREG(st.st_mode))
		return -1;
	return (int64_t)st.st_size;
}

/* "cannot read <name>: <OpenEXR message> (<detail>)" */
static enum rd_status exr_fail(struct rd_error *err, exr_result_t rv,
			       const char *path, const struct exr_stream *s)
{
	enum rd_status code =
		rv == EXR_ERR_OUT_OF_MEMORY ? RD_ERR_NOMEM : RD_ERR_IO;
	const char *what = exr_get_default_error_message(rv);

	if (s->detail[0] && strcmp(s->detail, what) != 0)
		return rd_error_set(err, code, "cannot read %s: %s (%s)", path,
				    what, s->detail);
	return rd_error_set(err, code, "cannot read %s: %s", path, what);
}

int rd_exr_is_exr(const void *data, size_t size)
{
	static const unsigned char magic[4] = {0x76, 0x2f, 0x31, 0x01};
	return data && size >= 4 && memcmp(data, magic, 4) == 0;
}

/* Allocates out's names and planes for the part's channel list. */
static enum rd_status alloc_image(struct rd_exr_image *out,
				  const exr_attr_chlist_t *chl, uint64_t max_floats,
				  const char *path, struct rd_error *err)
{
	size_t npix = (size_t)out->width * (size_t)out->height;
	int n = chl->num_channels;

	if (n < 1 || n > EXR_MAX_CHANNELS)
		return rd_error_set(err, RD_ERR_IO,
				    "cannot read %s: %d channels (1..%d)", path,
				    n, EXR_MAX_CHANNELS);
	if ((uint64_t)npix * (uint64_t)n > max_floats)
		return rd_error_set(err, RD_ERR_IO,
				    "cannot read %s: %dx%d with %d channels "
				    "is too large", path, out->width,
				    out->height, n);
	for (int i = 0; i < n; i++) {
		const exr_attr_chlist_entry_t *e = &chl->entries[i];
		if (e->name.length < 1 || e->name.length >= EXR_NAME_CAP)
			return rd_error_set(err, RD_ERR_IO,
					    "cannot read %s: channel %d has a "
					    "name longer than %d bytes", path,
					    i, EXR_NAME_CAP - 1);
		if (e->x_sampling != 1 || e->y_sampling != 1)
			return rd_error_set(err, RD_ERR_IO,
					    "cannot read %s: channel %s is "
					    "subsampled", path, e->name.str);
	}

	out->names = rd_calloc((size_t)n, sizeof(*out->names));
	out->planes = rd_calloc((size_t)n, sizeof(*out->planes));
	if (!out->names || !out->planes)
		goto nomem;
	out->nchannels = n;
	for (int i = 0; i < n; i++) {
		const exr_attr_chlist_entry_t *e = &chl->entries[i];
		memcpy(out->names[i], e->name.str, (size_t)e->name.length);
		out->names[i][e->name.length] = '\0';
		out->planes[i] = rd_malloc(npix * sizeof(float));
		if (!out->planes[i])
			goto nomem;
	}
	return RD_OK;

nomem:
	return rd_error_set(err, RD_ERR_NOMEM, "cannot read %s: out of memory",
			    path);
}

/* Decodes every chunk of part 0 into out's planes. */
static exr_result_t read_pixels(exr_const_context_t ctx,
				const exr_attr_box2i_t *dw,
				struct rd_exr_image *out)
{
	exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
	int lines = 0, started = 0;
	exr_result_t rv;

	rv = exr_get_scanlines_per_chunk(ctx, 0, &lines);
	if (rv != EXR_ERR_SUCCESS)
		return rv;
	if (lines < 1)
		return EXR_ERR_CORRUPT_CHUNK;

	for (int64_t y = dw->min.y; y <= dw->max.y; y += lines) {
		exr_chunk_info_t cinfo;

		rv = exr_read_scanline_chunk_info(ctx, 0, (int)y, &cinfo);
		if (rv != EXR_ERR_SUCCESS)
			break;
		/* The planes hold exactly the data window */
		if (cinfo.start_y < dw->min.y || cinfo.height < 1 ||
		    (int64_t)cinfo.start_y + cinfo.height - 1 > dw->max.y ||
		    cinfo.width != out->width) {
			rv = EXR_ERR_CORRUPT_CHUNK;
			break;
		}
		if (!started) {
			rv = exr_decoding_initialize(ctx, 0, &cinfo, &dec);
			if (rv != EXR_ERR_SUCCESS)
				break;
			started = 1;
		} else {
			rv = exr_decoding_update(ctx, 0, &cinfo, &dec);
			if (rv != EXR_ERR_SUCCESS)
				break;
		}
		/* One plane per channel: interleaved float output from HALF
		 * input comes back in reverse channel order in 3.1.5. */
		size_t row0 = (size_t)(cinfo.start_y - dw->min.y);
		for (int c = 0; c < dec.channel_count; c++) {
			exr_coding_channel_info_t *ch = &dec.channels[c];
			float *plane = NULL;

			for (int i = 0; i < out->nchannels; i++)
				if (strcmp(ch->channel_name, out->names[i]) == 0)
					plane = out->planes[i];
			if (!plane) {
				rv = EXR_ERR_UNKNOWN;
				break;
			}
			ch->user_bytes_per_element = 4;
			ch->user_data_type = EXR_PIXEL_FLOAT;
			ch->user_pixel_stride = 4;
			ch->user_line_stride = out->width * 4;
			ch->decode_to_ptr =
				(uint8_t *)(plane + row0 * (size_t)out->width);
		}
		if (rv != EXR_ERR_SUCCESS)
			break;
		/* The unpacker is chosen from the pointers' layout, so choose
		 * again for every chunk rather than trust a stale choice. */
		rv = exr_decoding_choose_default_routines(ctx, 0, &dec);
		if (rv == EXR_ERR_SUCCESS)
			rv = exr_decoding_run(ctx, 0, &dec);
		if (rv != EXR_ERR_SUCCESS)
			break;
	}
	if (started) {
		exr_result_t drv = exr_decoding_destroy(ctx, &dec);
		if (rv == EXR_ERR_SUCCESS)
			rv = drv;
	}
	return rv;
}

/* Reads the stream *s (named path in messages) into out */
static enum rd_status read_stream(struct exr_stream *s, const char *path, uint64_t max_floats,
				  struct rd_exr_image *out, struct rd_error *err)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	const exr_attr_chlist_t *chl = NULL;
	exr_attr_chromaticities_t c;
	exr_context_t ctx = NULL;
	exr_attr_box2i_t dw;
	exr_storage_t storage;
	enum rd_status st = RD_OK;
	exr_result_t rv;
	int count = 0;

	/* Header */
	init.error_handler_fn = stream_on_error;
	init.alloc_fn = rd_malloc;
	init.free_fn = rd_free;
	init.user_data = s;
	exr_current = s;
	init.max_image_width = EXR_MAX_SIDE;
	init.max_image_height = EXR_MAX_SIDE;
	init.read_fn = stream_read;
	init.size_fn = stream_size;
	rv = exr_start_read(&ctx, path, &init);
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_get_count(ctx, &count);
	if (rv == EXR_ERR_SUCCESS && count < 1)
		rv = EXR_ERR_FILE_BAD_HEADER;
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_get_storage(ctx, 0, &storage);
	if (rv == EXR_ERR_SUCCESS && storage != EXR_STORAGE_SCANLINE) {
		st = rd_error_set(err, RD_ERR_IO,
				  "cannot read %s: only scanline EXR files are "
				  "supported (not tiled or deep)", path);
		goto fail;
	}
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_get_data_window(ctx, 0, &dw);
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_get_channels(ctx, 0, &chl);
	if (rv != EXR_ERR_SUCCESS)
		goto exr_failed;

	int64_t w = (int64_t)dw.max.x - dw.min.x + 1;
	int64_t h = (int64_t)dw.max.y - dw.min.y + 1;
	if (w < 1 || h < 1 || w > EXR_MAX_SIDE || h > EXR_MAX_SIDE) {
		st = rd_error_set(err, RD_ERR_IO,
				  "cannot read %s: data window %lldx%lld is "
				  "outside 1..%d", path, (long long)w,
				  (long long)h, EXR_MAX_SIDE);
		goto fail;
	}
	out->width = (int)w;
	out->height = (int)h;

	rv = exr_attr_get_chromaticities(ctx, 0, "chromaticities", &c);
	if (rv == EXR_ERR_SUCCESS) {
		out->has_chroma = 1;
		out->chroma = (struct rd_chromaticities){
			c.red_x, c.red_y, c.green_x, c.green_y,
			c.blue_x, c.blue_y, c.white_x, c.white_y};
	} else if (rv != EXR_ERR_NO_ATTR_BY_NAME) {
		goto exr_failed;
	}

	/* String attributes (a receipt, the software), the first few */
	int nattr = 0;
	if (exr_get_attribute_count(ctx, 0, &nattr) == EXR_ERR_SUCCESS)
		for (int i = 0; i < nattr && out->nattrs < RD_EXR_MAX_ATTRS; i++) {
			const exr_attribute_t *at = NULL;
			if (exr_get_attribute_by_index(ctx, 0, EXR_ATTR_LIST_FILE_ORDER, i, &at) !=
				    EXR_ERR_SUCCESS || !at || at->type != EXR_ATTR_STRING || !at->string)
				continue;
			struct rd_exr_read_attr *ra = &out->attrs[out->nattrs++];
			snprintf(ra->name, sizeof(ra->name), "%s", at->name);
			snprintf(ra->value, sizeof(ra->value), "%.*s", (int)at->string->length,
				 at->string->str ? at->string->str : "");
		}

	/* Pixels */
	st = alloc_image(out, chl, max_floats, path, err);
	if (st != RD_OK)
		goto fail;
	rv = read_pixels(ctx, &dw, out);
	if (rv != EXR_ERR_SUCCESS)
		goto exr_failed;
	rv = exr_finish(&ctx);
	if (rv != EXR_ERR_SUCCESS)
		goto exr_failed;
	exr_current = NULL;
	return RD_OK;

exr_failed:
	st = exr_fail(err, rv, path, s);
fail:
	if (ctx)
		exr_finish(&ctx);
	exr_current = NULL;
	rd_exr_image_release(out);
	return st;
}

enum rd_status rd_exr_read(const char *path, struct rd_exr_image *out,
			   struct rd_error *err)
{
	struct exr_stream s = {.fd = -1};

	if (!out)
		return rd_error_set(err, RD_ERR_INPUT, "exr: no output image");
	memset(out, 0, sizeof(*out));
	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "exr: no input path");
	s.fd = open(path, O_RDONLY | O_CLOEXEC);
	if (s.fd < 0)
		return rd_error_set(err, RD_ERR_IO, "cannot open %s: %s", path,
				    strerror(errno));
	enum rd_status st = read_stream(&s, path, EXR_MAX_FLOATS, out, err);
	close(s.fd);
	return st;
}

enum rd_status rd_exr_read_memory(const void *data, size_t size, const char *name,
				  size_t max_floats, struct rd_exr_image *out,
				  struct rd_error *err)
{
	struct exr_stream s = {.fd = -1, .mem = data, .mem_size = size};

	if (!out)
		return rd_error_set(err, RD_ERR_INPUT, "exr: no output image");
	memset(out, 0, sizeof(*out));
	if (!name)
		name = "(memory)";
	if (!data || !rd_exr_is_exr(data, size))
		return rd_error_set(err, RD_ERR_IO, "cannot read %s: not an OpenEXR file", name);
	return read_stream(&s, name,
			   max_floats && max_floats < EXR_MAX_FLOATS ? max_floats : EXR_MAX_FLOATS,
			   out, err);
}

const float *rd_exr_image_plane(const struct rd_exr_image *img, const char *name)
{
	if (!img || !name)
		return NULL;
	for (int i = 0; i < img->nchannels; i++)
		if (strcmp(img->names[i], name) == 0)
			return img->planes[i];
	return NULL;
}

void rd_exr_image_release(struct rd_exr_image *img)
{
	if (!img)
		return;
	if (img->planes)
		for (int i = 0; i < img->nchannels; i++)
			rd_free(img->planes[i]);
	rd_free(img->planes);
	rd_free(img->names);
	memset(img, 0, sizeof(*img));
}
