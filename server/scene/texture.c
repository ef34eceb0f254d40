/* Texture images for the model loader: files or memory decoded with stb_image
 * (8-bit RGBA, .hdr as float RGBA), bump maps turned into normal maps, each
 * image loaded once per scene however many materials use it. scene/ */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stb_image.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "core/mem.h"
#include "scene.h"
#include "scene_int.h"

void rd_scene__warn_once(struct rd_scene_builder *b, const char *fmt, ...)
{
	char msg[256];
	va_list ap;
	const struct rd_scene *s = b->scene;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	if (!s)
		return;
	for (size_t i = 0; s->warnings && i < s->nwarnings && i < RD_SCENE_MAX_WARNINGS; i++)
		if (strcmp(s->warnings[i], msg) == 0)
			return;
	rd_scene_builder_warn(b, "%s", msg);
}

/* Height-map slope to normal tilt: a height step of 1 (black to white)
 * across two texels gives a central difference of 0.5 and, times this, a
 * tilt of atan(0.5 * 2) = 45 degrees. Multiplied by OBJ's -bm. */
#define RD_BUMP_STRENGTH 2.0f

/* The cache key of an image: its name plus what was done to it, so the same
 * file read as sRGB colour and as a linear map are two textures. */
static void cache_key(char *key, size_t cap, const char *name, unsigned flags)
{
	snprintf(key, cap, "%s%s", name, (flags & RD_TEX_BUMP_TO_NORMAL) ? " (bump as normal map)" : "");
}

static long cache_find(const struct rd_scene_builder *b, const char *key, unsigned flags)
{
	const struct rd_scene *s = b->scene;
	int srgb = (flags & RD_TEX_SRGB) != 0;
	for (size_t i = 0; i < s->ntextures; i++)
		if ((s->textures[i].rgbaf || s->textures[i].srgb == srgb) &&
		    strcmp(s->textures[i].name, key) == 0) /* float images have no curve */
			return (long)i;
	return -1;
}

/* Central differences of the luminance (wrapping, as textures repeat) into
 * a tangent-space normal map: +X along +u, +Y along +v (up the image, rows
 * being stored top first), encoded as n * 0.5 + 0.5 like glTF normal maps. */
static void bump_to_normal(unsigned char *rgba, int w, int h, float strength, float *height)
{
	for (size_t i = 0; i < (size_t)w * (size_t)h; i++) {
		const unsigned char *p = rgba + 4 * i;
		height[i] = (0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2]) / 255.0f;
	}
	for (int y = 0; y < h; y++) {
		int yu = (y + h - 1) % h, yd = (y + 1) % h;
		for (int x = 0; x < w; x++) {
			int xl = (x + w - 1) % w, xr = (x + 1) % w;
			float du = 0.5f * (height[(size_t)y * w + xr] - height[(size_t)y * w + xl]);
			float dv = 0.5f * (height[(size_t)yu * w + x] - height[(size_t)yd * w + x]);
			rd_vec3 n = rd_v3_norm(rd_v3(-strength * du, -strength * dv, 1.0f));
			unsigned char *o = rgba + 4 * ((size_t)y * w + x);
			o[0] = (unsigned char)lrintf((n.x * 0.5f + 0.5f) * 255.0f);
			o[1] = (unsigned char)lrintf((n.y * 0.5f + 0.5f) * 255.0f);
			o[2] = (unsigned char)lrintf((n.z * 0.5f + 0.5f) * 255.0f);
			o[3] = 255;
		}
	}
}

/* --- mip levels --- */

static float srgb_decode_lut[256];

static void srgb_decode_lut_init(void)
{
	for (int i = 0; i < 256; i++) {
		float c = (float)i / 255.0f;
		srgb_decode_lut[i] = c <= 0.04045f ? c / 12.92f : powf((c + 0.055f) / 1.055f, 2.4f);
	}
}

/* The 8-bit sRGB code whose decoded value is nearest to linear x. */
static unsigned char srgb_nearest(float x)
{
	int lo = 0, hi = 255;
	while (lo < hi) { /* first code with lut >= x */
		int mid = (lo + hi) / 2;
		if (srgb_decode_lut[mid] < x)
			lo = mid + 1;
		else
			hi = mid;
	}
	if (lo > 0 && x - srgb_decode_lut[lo - 1] < srgb_decode_lut[lo] - x)
		lo--;
	return (unsigned char)lo;
}

enum rd_status rd_scene__texture_mips(struct rd_texture *t, struct rd_error *err)
{
	static pthread_once_t once = PTHREAD_ONCE_INIT;
	int w = t->width, h = t->height, n = 1;
	size_t total = (size_t)w * (size_t)h * 4;

	t->nlevels = 1;
	t->level_w[0] = w;
	t->level_h[0] = h;
	t->level_off[0] = 0;
	if (!t->rgba8 || w < 1 || h < 1)
		return RD_OK;
	while ((w > 1 || h > 1) && n < RD_TEX_MAX_LEVELS) {
		w = w > 1 ? w / 2 : 1;
		h = h > 1 ? h / 2 : 1;
		t->level_w[n] = w;
		t->level_h[n] = h;
		t->level_off[n] = total;
		total += (size_t)w * (size_t)h * 4;
		n++;
	}
	unsigned char *px = rd_realloc(t->rgba8, total);
	if (!px)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for the mip levels of %s", t->name);
	t->rgba8 = px;
	t->nlevels = n;
	pthread_once(&once, srgb_decode_lut_init);
	for (int k = 1; k < n; k++) {
		const unsigned char *src = px + t->level_off[k - 1];
		unsigned char *dst = px + t->level_off[k];
		int sw = t->level_w[k - 1], sh = t->level_h[k - 1];
		for (int y = 0; y < t->level_h[k]; y++)
			for (int x = 0; x < t->level_w[k]; x++) {
				/* the 2x2 block, clamped where an odd side has no pair */
				int x0 = 2 * x < sw ? 2 * x : sw - 1, y0 = 2 * y < sh ? 2 * y : sh - 1;
				int x1 = x0 + 1 < sw ? x0 + 1 : x0, y1 = y0 + 1 < sh ? y0 + 1 : y0;
				const unsigned char *q[4] = {
					src + 4 * ((size_t)y0 * sw + x0), src + 4 * ((size_t)y0 * sw + x1),
					src + 4 * ((size_t)y1 * sw + x0), src + 4 * ((size_t)y1 * sw + x1)};
				unsigned char *o = dst + 4 * ((size_t)y * t->level_w[k] + x);
				for (int c = 0; c < 4; c++) {
					if (t->srgb && c < 3) {
						float a = 0.25f * (srgb_decode_lut[q[0][c]] + srgb_decode_lut[q[1][c]] +
								   srgb_decode_lut[q[2][c]] + srgb_decode_lut[q[3][c]]);
						o[c] = srgb_nearest(a);
					} else {
						o[c] = (unsigned char)((q[0][c] + q[1][c] + q[2][c] + q[3][c] + 2) / 4);
					}
				}
			}
	}
	return RD_OK;
}

/* Checks an image's size against the caps; 0 when it fits. */
static int too_big(int w, int h, size_t bytes_per_pixel)
{
	if (w <= 0 || h <= 0 || w > RD_TEXTURE_MAX_SIDE || h > RD_TEXTURE_MAX_SIDE)
		return 1;
	return (size_t)w * (size_t)h * bytes_per_pixel > RD_TEXTURE_MAX_BYTES;
}

/* Adds a decoded image under key; takes ownership of rgba8 / rgbaf. */
static enum rd_status add(struct rd_scene_builder *b, const char *key, int w, int h,
			  unsigned flags, unsigned char *rgba8, float *rgbaf,
			  uint32_t *index_plus_1, struct rd_error *err)
{
	struct rd_texture t;
	uint32_t index;
	enum rd_status st;

	memset(&t, 0, sizeof(t));
	snprintf(t.name, sizeof(t.name), "%s", key);
	t.width = w;
	t.height = h;
	t.srgb = rgba8 && (flags & RD_TEX_SRGB) != 0;
	t.rgba8 = rgba8;
	t.rgbaf = rgbaf;
	if ((st = rd_scene_builder_add_texture(b, &t, &index, err)))
		return rd_error_set(err, st, "out of memory adding texture %s", key);
	*index_plus_1 = index + 1;
	return RD_OK;
}

/* Decodes an encoded image held in memory (PNG, JPEG, TGA, BMP, HDR, ...).
 * A bad or oversized image is a warning (*index_plus_1 stays 0). */
static enum rd_status decode(struct rd_scene_builder *b, const char *key, const char *what,
			     const unsigned char *data, size_t size, unsigned flags,
			     float bump_scale, uint32_t *index_plus_1, struct rd_error *err)
{
	int w = 0, h = 0, comp = 0;
	int hdr;

	if (size > (size_t)RD_TEXTURE_MAX_BYTES || size > (size_t)INT32_MAX) {
		rd_scene__warn_once(b, "%s: larger than %d MiB, ignored", what,
				      RD_TEXTURE_MAX_BYTES >> 20);
		return RD_OK;
	}
	if (!stbi_info_from_memory(data, (int)size, &w, &h, &comp)) {
		rd_scene__warn_once(b, "%s: cannot decode (%s), ignored", what,
				      stbi_failure_reason());
		return RD_OK;
	}
	hdr = stbi_is_hdr_from_memory(data, (int)size) && !(flags & RD_TEX_BUMP_TO_NORMAL);
	if (too_big(w, h, hdr ? 4 * sizeof(float) : 4)) {
		rd_scene__warn_once(b, "%s: %dx%d is over the %dx%d / %d MiB texture cap, ignored",
				      what, w, h, RD_TEXTURE_MAX_SIDE, RD_TEXTURE_MAX_SIDE,
				      RD_TEXTURE_MAX_BYTES >> 20);
		return RD_OK;
	}

	/* stb allocates with malloc: copy into our allocator so fault
	 * injection and the scene's rd_free see every byte */
	size_t n = (size_t)w * (size_t)h * 4;
	if (hdr) {
		float *px = stbi_loadf_from_memory(data, (int)size, &w, &h, &comp, 4);
		float *copy;
		if (!px) {
			rd_scene__warn_once(b, "%s: cannot decode (%s), ignored", what,
					      stbi_failure_reason());
			return RD_OK;
		}
		copy = rd_malloc(n * sizeof(float));
		if (copy)
			memcpy(copy, px, n * sizeof(float));
		stbi_image_free(px);
		if (!copy)
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory decoding %s", what);
		return add(b, key, w, h, flags, NULL, copy, index_plus_1, err);
	}
	unsigned char *px = stbi_load_from_memory(data, (int)size, &w, &h, &comp, 4);
	unsigned char *copy;
	if (!px) {
		rd_scene__warn_once(b, "%s: cannot decode (%s), ignored", what, stbi_failure_reason());
		return RD_OK;
	}
	copy = rd_malloc(n);
	if (copy)
		memcpy(copy, px, n);
	stbi_image_free(px);
	if (!copy)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory decoding %s", what);
	if (flags & RD_TEX_BUMP_TO_NORMAL) {
		float *height = rd_malloc((size_t)w * (size_t)h * sizeof(float));
		if (!height) {
			rd_free(copy);
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory decoding %s", what);
		}
		bump_to_normal(copy, w, h, RD_BUMP_STRENGTH * bump_scale, height);
		rd_free(height);
	}
	return add(b, key, w, h, flags, copy, NULL, index_plus_1, err);
}

enum rd_status rd_scene__load_texture(struct rd_scene_builder *b, const char *path,
				      unsigned flags, float bump_scale,
				      uint32_t *index_plus_1, struct rd_error *err)
{
	char key[256];
	struct stat sb;
	unsigned char *data;
	FILE *f;
	long hit;
	enum rd_status st;

	*index_plus_1 = 0;
	cache_key(key, sizeof(key), path, flags);
	if (strlen(path) < sizeof(key) - 32 && (hit = cache_find(b, key, flags)) >= 0) {
		*index_plus_1 = (uint32_t)hit + 1;
		return RD_OK;
	}
	/* Confined loads open nothing outside the root (the callers check
	 * the names they were given; this is the last line) */
	if (rd_scene__inside(b->root, path) < 0)
		return rd_error_set(err, RD_ERR_INPUT, "texture %s: leaves the scene root", path);
	/* stat first: opening a FIFO would block */
	errno = 0;
	if (stat(path, &sb) != 0 || !S_ISREG(sb.st_mode) || !(f = fopen(path, "rb"))) {
		rd_scene__warn_once(b, "texture %s: cannot open: %s (the material keeps its factor)",
				    path, errno ? strerror(errno) : "not a regular file");
		return RD_OK;
	}
	if ((unsigned long long)sb.st_size > RD_TEXTURE_MAX_BYTES) {
		fclose(f);
		rd_scene__warn_once(b, "texture %s: larger than %d MiB, ignored", path,
				      RD_TEXTURE_MAX_BYTES >> 20);
		return RD_OK;
	}
	data = rd_malloc(sb.st_size ? (size_t)sb.st_size : 1);
	if (!data) {
		fclose(f);
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory reading texture %s", path);
	}
	if (fread(data, 1, (size_t)sb.st_size, f) != (size_t)sb.st_size) {
		fclose(f);
		rd_free(data);
		rd_scene__warn_once(b, "texture %s: read error, ignored", path);
		return RD_OK;
	}
	fclose(f);
	char what[300];
	snprintf(what, sizeof(what), "texture %s", path);
	st = decode(b, key, what, data, (size_t)sb.st_size, flags, bump_scale, index_plus_1, err);
	rd_free(data);
	return st;
}

enum rd_status rd_scene__load_texture_memory(struct rd_scene_builder *b, const char *name,
					     const void *data, size_t size, unsigned flags,
					     float bump_scale, uint32_t *index_plus_1,
					     struct rd_error *err)
{
	char key[256], what[300];
	long hit;

	*index_plus_1 = 0;
	cache_key(key, sizeof(key), name, flags);
	if (strlen(name) < sizeof(key) - 32 && (hit = cache_find(b, key, flags)) >= 0) {
		*index_plus_1 = (uint32_t)hit + 1;
		return RD_OK;
	}
	snprintf(what, sizeof(what), "texture %s", name);
	return decode(b, key, what, data, size, flags, bump_scale, index_plus_1, err);
}

enum rd_status rd_scene__add_texture_rgba8(struct rd_scene_builder *b, const char *name,
					   int w, int h, const unsigned char *rgba,
					   unsigned flags, uint32_t *index_plus_1,
					   struct rd_error *err)
{
	char key[256];
	long hit;
	unsigned char *copy;

	*index_plus_1 = 0;
	cache_key(key, sizeof(key), name, flags);
	if (strlen(name) < sizeof(key) - 32 && (hit = cache_find(b, key, flags)) >= 0) {
		*index_plus_1 = (uint32_t)hit + 1;
		return RD_OK;
	}
	if (too_big(w, h, 4)) {
		rd_scene__warn_once(b, "texture %s: %dx%d is over the texture cap, ignored", name, w, h);
		return RD_OK;
	}
	copy = rd_malloc((size_t)w * (size_t)h * 4);
	if (!copy)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory adding texture %s", name);
	memcpy(copy, rgba, (size_t)w * (size_t)h * 4);
	if (flags & RD_TEX_BUMP_TO_NORMAL) {
		float *height = rd_malloc((size_t)w * (size_t)h * sizeof(float));
		if (!height) {
			rd_free(copy);
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory adding texture %s", name);
		}
		bump_to_normal(copy, w, h, RD_BUMP_STRENGTH, height);
		rd_free(height);
	}
	return add(b, key, w, h, flags, copy, NULL, index_plus_1, err);
}
