/* EXR files out through the OpenEXR C API (OpenEXRCore): float32
 * scanlines. encode/ — reading them back is scene/exr_read.c's. */
#include "encode.h"
#include "encode_int.h"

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
#define EXR_NAME_CAP 64 /* a channel name's bytes, with the NUL */
#define EXR_IO_MAX ((uint64_t)1 << 30) /* bytes per pwrite */

/* Our own file stream, so that open errors carry errno and the library's
 * detailed messages can go into the reply. */
struct exr_stream {
	int fd;
	char detail[128];
};

/* The stream of the call in progress on this thread. The error callback
 * cannot ask the context (exr_get_user_data takes the context's lock, which
 * a writing context already holds when it reports: a deadlock), and OpenEXR
 * reports on the thread that hit the error. */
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

static int64_t stream_write(exr_const_context_t ctxt, void *ud,
			    const void *buffer, uint64_t sz, uint64_t offset,
			    exr_stream_error_func_ptr_t error_cb)
{
	struct exr_stream *s = ud;
	uint64_t done = 0;

	if (sz > (uint64_t)INT64_MAX || offset > (uint64_t)INT64_MAX - sz)
		return -1;
	while (done < sz) {
		size_t want = (size_t)(sz - done > EXR_IO_MAX ? EXR_IO_MAX
							      : sz - done);
		ssize_t n = pwrite(s->fd, (const char *)buffer + done, want,
				   (off_t)(offset + done));
		if (n < 0) {
			if (errno == EINTR)
				continue;
			error_cb(ctxt, EXR_ERR_WRITE_IO, "write failed: %s",
				 strerror(errno));
			return -1;
		}
		done += (uint64_t)n;
	}
	return (int64_t)done;
}

static void stream_init(exr_context_initializer_t *init, struct exr_stream *s)
{
	init->error_handler_fn = stream_on_error;
	init->alloc_fn = rd_malloc;
	init->free_fn = rd_free;
	init->user_data = s;
	exr_current = s;
	init->max_image_width = EXR_MAX_SIDE;
	init->max_image_height = EXR_MAX_SIDE;
}

/* "cannot <verb> <path>: <OpenEXR message> (<detail>)" */
static enum rd_status exr_fail(struct rd_error *err, exr_result_t rv,
			       const char *verb, const char *path,
			       const struct exr_stream *s)
{
	enum rd_status code =
		rv == EXR_ERR_OUT_OF_MEMORY ? RD_ERR_NOMEM : RD_ERR_IO;
	const char *what = exr_get_default_error_message(rv);

	if (s->detail[0] && strcmp(s->detail, what) != 0)
		return rd_error_set(err, code, "cannot %s %s: %s (%s)", verb,
				    path, what, s->detail);
	return rd_error_set(err, code, "cannot %s %s: %s", verb, path, what);
}


static enum rd_status check_write_args(const char *path, int width, int height,
				       const struct rd_exr_channel *channels,
				       int nchannels, struct rd_error *err)
{
	if (!path || !path[0])
		return rd_error_set(err, RD_ERR_INPUT, "exr: no output path");
	if (width < 1 || height < 1 || width > EXR_MAX_SIDE ||
	    height > EXR_MAX_SIDE)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: size %dx%d is outside "
				    "1..%d", path, width, height, EXR_MAX_SIDE);
	if (!channels || nchannels < 1 || nchannels > EXR_MAX_CHANNELS)
		return rd_error_set(err, RD_ERR_INPUT,
				    "cannot write %s: %d channels (1..%d)",
				    path, nchannels, EXR_MAX_CHANNELS);
	for (int i = 0; i < nchannels; i++) {
		const struct rd_exr_channel *c = &channels[i];
		if (!c->name || !c->name[0] ||
		    strlen(c->name) >= EXR_NAME_CAP)
			return rd_error_set(err, RD_ERR_INPUT,
					    "cannot write %s: channel %d needs "
					    "a name of 1..%d bytes", path, i,
					    EXR_NAME_CAP - 1);
		if (!c->data || c->pixel_stride < 1 || c->row_stride < 1 ||
		    c->pixel_stride > INT32_MAX / 4 ||
		    c->row_stride > INT32_MAX / 4)
			return rd_error_set(err, RD_ERR_INPUT,
					    "cannot write %s: channel %s has "
					    "no data or a bad stride", path,
					    c->name);
		for (int j = 0; j < i; j++)
			if (strcmp(channels[j].name, c->name) == 0)
				return rd_error_set(err, RD_ERR_INPUT,
						    "cannot write %s: channel "
						    "%s given twice", path,
						    c->name);
	}
	return RD_OK;
}

/* Defines the part and writes every chunk; the caller finishes ctx. */
static exr_result_t write_image(exr_context_t ctx, int width, int height,
				const struct rd_exr_channel *channels,
				int nchannels,
				const struct rd_chromaticities *chroma,
				const struct rd_exr_attr *attrs, int nattrs)
{
	exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
	int map[EXR_MAX_CHANNELS];
	int part = 0, lines = 0, started = 0;
	exr_result_t rv;

	/* Header */
	rv = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part);
	if (rv != EXR_ERR_SUCCESS)
		return rv;
	rv = exr_initialize_required_attr_simple(ctx, part, width, height,
						 EXR_COMPRESSION_ZIP);
	if (rv != EXR_ERR_SUCCESS)
		return rv;
	for (int i = 0; i < nchannels; i++) {
		if (strlen(channels[i].name) > 31) {
			rv = exr_set_longname_support(ctx, 1);
			if (rv != EXR_ERR_SUCCESS)
				return rv;
		}
		rv = exr_add_channel(ctx, part, channels[i].name,
				     EXR_PIXEL_FLOAT,
				     EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
		if (rv != EXR_ERR_SUCCESS)
			return rv;
	}
	if (chroma) {
		exr_attr_chromaticities_t c = {
			chroma->red_x, chroma->red_y, chroma->green_x,
			chroma->green_y, chroma->blue_x, chroma->blue_y,
			chroma->white_x, chroma->white_y};
		rv = exr_attr_set_chromaticities(ctx, part, "chromaticities",
						 &c);
		if (rv != EXR_ERR_SUCCESS)
			return rv;
	}
	for (int i = 0; i < nattrs; i++) {
		rv = exr_attr_set_string(ctx, part, attrs[i].name, attrs[i].value);
		if (rv != EXR_ERR_SUCCESS)
			return rv;
	}
	rv = exr_write_header(ctx);
	if (rv == EXR_ERR_SUCCESS)
		rv = exr_get_scanlines_per_chunk(ctx, part, &lines);
	if (rv != EXR_ERR_SUCCESS)
		return rv;
	if (lines < 1)
		return EXR_ERR_UNKNOWN;

	/* Chunks: the library keeps channels sorted by name, so map back */
	for (int y = 0; y < height && rv == EXR_ERR_SUCCESS; y += lines) {
		exr_chunk_info_t cinfo;

		rv = exr_write_scanline_chunk_info(ctx, part, y, &cinfo);
		if (rv != EXR_ERR_SUCCESS)
			break;
		if (!started) {
			rv = exr_encoding_initialize(ctx, part, &cinfo, &enc);
			if (rv != EXR_ERR_SUCCESS)
				break;
			started = 1;
			if (enc.channel_count != nchannels) {
				rv = EXR_ERR_UNKNOWN;
				break;
			}
			for (int c = 0; c < enc.channel_count; c++) {
				map[c] = -1;
				for (int i = 0; i < nchannels; i++)
					if (strcmp(enc.channels[c].channel_name,
						   channels[i].name) == 0)
						map[c] = i;
				if (map[c] < 0)
					rv = EXR_ERR_UNKNOWN;
			}
			if (rv != EXR_ERR_SUCCESS)
				break;
		} else {
			rv = exr_encoding_update(ctx, part, &cinfo, &enc);
			if (rv != EXR_ERR_SUCCESS)
				break;
		}
		for (int c = 0; c < enc.channel_count; c++) {
			const struct rd_exr_channel *src = &channels[map[c]];
			exr_coding_channel_info_t *ch = &enc.channels[c];

			ch->user_bytes_per_element = 4;
			ch->user_data_type = EXR_PIXEL_FLOAT;
			ch->user_pixel_stride = (int32_t)(src->pixel_stride * 4);
			ch->user_line_stride = (int32_t)(src->row_stride * 4);
			ch->encode_from_ptr = (const uint8_t *)(
				src->data + (size_t)cinfo.start_y * src->row_stride);
		}
		if (y == 0)
			rv = exr_encoding_choose_default_routines(ctx, part,
								  &enc);
		if (rv == EXR_ERR_SUCCESS)
			rv = exr_encoding_run(ctx, part, &enc);
	}
	if (started) {
		exr_result_t drv = exr_encoding_destroy(ctx, &enc);
		if (rv == EXR_ERR_SUCCESS)
			rv = drv;
	}
	return rv;
}

enum rd_status rd_exr_write(const char *path, int width, int height,
			    const struct rd_exr_channel *channels, int nchannels,
			    const struct rd_chromaticities *chroma,
			    struct rd_error *err)
{
	return rd_exr_write_attrs(path, width, height, channels, nchannels, chroma, NULL, 0, err);
}

enum rd_status rd_exr_write_attrs(const char *path, int width, int height,
				  const struct rd_exr_channel *channels, int nchannels,
				  const struct rd_chromaticities *chroma,
				  const struct rd_exr_attr *attrs, int nattrs,
				  struct rd_error *err)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	struct exr_stream s = {.fd = -1};
	exr_context_t ctx = NULL;
	enum rd_status st;
	char *tmp = NULL;
	exr_result_t rv;

	st = check_write_args(path, width, height, channels, nchannels, err);
	if (st != RD_OK)
		return st;

	s.fd = rd_encode__open_temp(path, &tmp);
	if (s.fd < 0)
		return rd_error_set(err, errno == ENOMEM ? RD_ERR_NOMEM : RD_ERR_IO,
				    "cannot create %s: %s", path,
				    strerror(errno));

	stream_init(&init, &s);
	init.write_fn = stream_write;
	rv = exr_start_write(&ctx, tmp, EXR_WRITE_FILE_DIRECTLY, &init);
	if (rv == EXR_ERR_SUCCESS)
		rv = write_image(ctx, width, height, channels, nchannels,
				 chroma, attrs, nattrs);
	if (ctx) {
		/* finish writes the chunk offset table, so its result counts */
		exr_result_t frv = exr_finish(&ctx);
		if (rv == EXR_ERR_SUCCESS)
			rv = frv;
	}
	exr_current = NULL;
	if (rv != EXR_ERR_SUCCESS) {
		st = exr_fail(err, rv, "write", path, &s);
		goto fail;
	}
	if (close(s.fd) != 0) {
		s.fd = -1;
		st = rd_error_set(err, RD_ERR_IO, "cannot write %s: %s", path,
				  strerror(errno));
		goto fail;
	}
	s.fd = -1;
	if (rename(tmp, path) != 0) {
		st = rd_error_set(err, RD_ERR_IO, "cannot write %s: %s", path,
				  strerror(errno));
		goto fail;
	}
	rd_free(tmp);
	return RD_OK;

fail:
	if (s.fd >= 0)
		close(s.fd);
	unlink(tmp);
	rd_free(tmp);
	return st;
}
