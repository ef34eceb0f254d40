/* Texture images for the model loader: files or memory decoded with stb_image
 * (8-bit RGBA, .hdr as float RGBA), bump maps turned into normal maps, each
 * image loaded once per scene however many materials use it. scene/ */
#include <errno.h>
#include <math.h>
#include <stb_image.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "core/colorspace.h"
#include "core/mem.h"
#include "exr_read.h"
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

/* c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055)^2.4 of c = i / 255 in
 * float, as powf gave it (tests/unit/render/test_surface.c checks each) */
const float rd_texture_srgb_decode[256] = {
	0x0p+0, 0x1.3e4568p-12, 0x1.3e4568p-11, 0x1.dd681cp-11, 0x1.3e4568p-10, 0x1.8dd6c2p-10,
	0x1.dd681cp-10, 0x1.167cbap-9, 0x1.3e4568p-9, 0x1.660e16p-9, 0x1.8dd6c2p-9, 0x1.b6a31ap-9,
	0x1.e1e31ap-9, 0x1.07c38cp-8, 0x1.1fcc2cp-8, 0x1.390ffap-8, 0x1.53936ep-8, 0x1.6f5adep-8,
	0x1.8c6a92p-8, 0x1.aac6c2p-8, 0x1.ca7382p-8, 0x1.eb74ep-8, 0x1.06e76ap-7, 0x1.18c2a4p-7,
	0x1.2b4e06p-7, 0x1.3e8b7cp-7, 0x1.527cd6p-7, 0x1.6723eep-7, 0x1.7c8292p-7, 0x1.929a86p-7,
	0x1.a96d8ep-7, 0x1.c0fd62p-7, 0x1.d94bbep-7, 0x1.f25a44p-7, 0x1.06155p-6, 0x1.135f3ep-6,
	0x1.210bb6p-6, 0x1.2f1b8ap-6, 0x1.3d8f84p-6, 0x1.4c6866p-6, 0x1.5ba6fap-6, 0x1.6b4c02p-6,
	0x1.7b584p-6, 0x1.8bcc72p-6, 0x1.9ca956p-6, 0x1.adefaap-6, 0x1.bfa02p-6, 0x1.d1bb72p-6,
	0x1.e44258p-6, 0x1.f73582p-6, 0x1.054ad2p-5, 0x1.0f31b8p-5, 0x1.194fccp-5, 0x1.23a55ep-5,
	0x1.2e32c6p-5, 0x1.38f85cp-5, 0x1.43f678p-5, 0x1.4f2d64p-5, 0x1.5a9d76p-5, 0x1.6647p-5,
	0x1.722a56p-5, 0x1.7e47c6p-5, 0x1.8a9fa2p-5, 0x1.973238p-5, 0x1.a3ffdep-5, 0x1.b108d4p-5,
	0x1.be4d6ep-5, 0x1.cbcdfcp-5, 0x1.d98ac8p-5, 0x1.e7841ep-5, 0x1.f5ba52p-5, 0x1.0216cep-4,
	0x1.096f2ap-4, 0x1.10e66p-4, 0x1.187c94p-4, 0x1.2031ecp-4, 0x1.28068ap-4, 0x1.2ffa94p-4,
	0x1.380e2cp-4, 0x1.404176p-4, 0x1.489496p-4, 0x1.5107aep-4, 0x1.599aep-4, 0x1.624e5p-4,
	0x1.6b2224p-4, 0x1.741676p-4, 0x1.7d2b6ap-4, 0x1.866124p-4, 0x1.8fb7c4p-4, 0x1.992f6cp-4,
	0x1.a2c83ep-4, 0x1.ac8258p-4, 0x1.b65ddep-4, 0x1.c05aeep-4, 0x1.ca79aap-4, 0x1.d4ba32p-4,
	0x1.df1ca4p-4, 0x1.e9a122p-4, 0x1.f447dp-4, 0x1.ff10c2p-4, 0x1.04fe0ep-3, 0x1.0a85p-3,
	0x1.101d46p-3, 0x1.15c6fp-3, 0x1.1b820ap-3, 0x1.214ea8p-3, 0x1.272cd6p-3, 0x1.2d1ca4p-3,
	0x1.331e2p-3, 0x1.39315ap-3, 0x1.3f566p-3, 0x1.458d46p-3, 0x1.4bd612p-3, 0x1.5230d8p-3,
	0x1.589dap-3, 0x1.5f1c82p-3, 0x1.65ad88p-3, 0x1.6c50c2p-3, 0x1.73063cp-3, 0x1.79ce06p-3,
	0x1.80a82cp-3, 0x1.8794bep-3, 0x1.8e93c8p-3, 0x1.95a55cp-3, 0x1.9cc984p-3, 0x1.a4004ep-3,
	0x1.ab49ccp-3, 0x1.b2a606p-3, 0x1.ba1516p-3, 0x1.c196f8p-3, 0x1.c92bcp-3, 0x1.d0d37ep-3,
	0x1.d88e4p-3, 0x1.e05c18p-3, 0x1.e83d08p-3, 0x1.f0312p-3, 0x1.f8387p-3, 0x1.002984p-2,
	0x1.044078p-2, 0x1.08611ap-2, 0x1.0c8b74p-2, 0x1.10bf8ap-2, 0x1.14fd64p-2, 0x1.194506p-2,
	0x1.1d967ap-2, 0x1.21f1c2p-2, 0x1.2656e8p-2, 0x1.2ac5fp-2, 0x1.2f3ee2p-2, 0x1.33c1c4p-2,
	0x1.384e9cp-2, 0x1.3ce56ep-2, 0x1.418644p-2, 0x1.463124p-2, 0x1.4ae61p-2, 0x1.4fa512p-2,
	0x1.546e3p-2, 0x1.59416ep-2, 0x1.5e1ed2p-2, 0x1.630666p-2, 0x1.67f83p-2, 0x1.6cf43p-2,
	0x1.71fa6ep-2, 0x1.770af2p-2, 0x1.7c25c2p-2, 0x1.814ae2p-2, 0x1.867a5ap-2, 0x1.8bb42ep-2,
	0x1.90f866p-2, 0x1.964706p-2, 0x1.9ba016p-2, 0x1.a1039ap-2, 0x1.a67198p-2, 0x1.abea16p-2,
	0x1.b16d1ap-2, 0x1.b6faa8p-2, 0x1.bc92cap-2, 0x1.c23582p-2, 0x1.c7e2d6p-2, 0x1.cd9acep-2,
	0x1.d35d6cp-2, 0x1.d92abap-2, 0x1.df02bap-2, 0x1.e4e574p-2, 0x1.ead2ecp-2, 0x1.f0cb28p-2,
	0x1.f6ce2ep-2, 0x1.fcdc04p-2, 0x1.017a5ap-1, 0x1.048c1cp-1, 0x1.07a34ep-1, 0x1.0abff2p-1,
	0x1.0de20cp-1, 0x1.11099ep-1, 0x1.1436acp-1, 0x1.176936p-1, 0x1.1aa14p-1, 0x1.1ddecep-1,
	0x1.2121e2p-1, 0x1.246a7cp-1, 0x1.27b8a2p-1, 0x1.2b0c56p-1, 0x1.2e659ap-1, 0x1.31c472p-1,
	0x1.3528dep-1, 0x1.3892e2p-1, 0x1.3c0282p-1, 0x1.3f77bep-1, 0x1.42f29cp-1, 0x1.46731cp-1,
	0x1.49f94p-1, 0x1.4d850cp-1, 0x1.511682p-1, 0x1.54ada6p-1, 0x1.584a7ap-1, 0x1.5bedp-1,
	0x1.5f953cp-1, 0x1.63432ep-1, 0x1.66f6d8p-1, 0x1.6ab04p-1, 0x1.6e6f66p-1, 0x1.72344cp-1,
	0x1.75fef8p-1, 0x1.79cf6ap-1, 0x1.7da5a4p-1, 0x1.8181a8p-1, 0x1.85637cp-1, 0x1.894b2p-1,
	0x1.8d3896p-1, 0x1.912be2p-1, 0x1.952504p-1, 0x1.992402p-1, 0x1.9d28dcp-1, 0x1.a13396p-1,
	0x1.a5443p-1, 0x1.a95aaep-1, 0x1.ad7714p-1, 0x1.b1996p-1, 0x1.b5c19ap-1, 0x1.b9efcp-1,
	0x1.be23d8p-1, 0x1.c25ddcp-1, 0x1.c69ddep-1, 0x1.cae3d2p-1, 0x1.cf2fc6p-1, 0x1.d381acp-1,
	0x1.d7d99ap-1, 0x1.dc377ep-1, 0x1.e09b7p-1, 0x1.e5055ep-1, 0x1.e9755cp-1, 0x1.edeb5cp-1,
	0x1.f26772p-1, 0x1.f6e98cp-1, 0x1.fb71cp-1, 0x1p+0,
};

/* The 8-bit sRGB code whose decoded value is nearest to linear x. */
static unsigned char srgb_nearest(float x)
{
	const float *lut = rd_texture_srgb_decode;
	int lo = 0, hi = 255;
	while (lo < hi) { /* first code with lut >= x */
		int mid = (lo + hi) / 2;
		if (lut[mid] < x)
			lo = mid + 1;
		else
			hi = mid;
	}
	if (lo > 0 && x - lut[lo - 1] < lut[lo] - x)
		lo--;
	return (unsigned char)lo;
}

enum rd_status rd_scene__texture_mips(struct rd_texture *t, struct rd_error *err)
{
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
						const float *lut = rd_texture_srgb_decode;
						float a = 0.25f * (lut[q[0][c]] + lut[q[1][c]] + lut[q[2][c]] +
								   lut[q[3][c]]);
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

/* An OpenEXR image (scanline, part 0, its data window) as a float texture:
 * R, G, B, or Y as grey; A, or 1. Its pixels are linear and, where the file
 * records primaries other than Rec.709's, are taken to Rec.709 (the
 * textures' space) by rd_color_matrix, Bradford from its white to D65. A
 * file OpenEXR cannot read, or one without colour channels, is a warning
 * (*index_plus_1 stays 0). Non-finite texels are add_texture's to repair. */
static enum rd_status decode_exr(struct rd_scene_builder *b, const char *key, const char *what,
				 const unsigned char *data, size_t size, unsigned flags,
				 uint32_t *index_plus_1, struct rd_error *err)
{
	struct rd_exr_image img;
	struct rd_error e;
	enum rd_status st;

	if (flags & RD_TEX_BUMP_TO_NORMAL) {
		rd_scene__warn_once(b, "%s: an OpenEXR bump map is not supported, ignored", what);
		return RD_OK;
	}
	/* the planes within the texture cap (RGBA floats take as much) */
	if ((st = rd_exr_read_memory(data, size, what, RD_TEXTURE_MAX_BYTES / sizeof(float), &img,
				     &e))) {
		if (st == RD_ERR_NOMEM)
			return rd_error_set(err, st, "out of memory decoding %s", what);
		/* e.msg is "cannot read <what>: <why>" */
		const char *why = strncmp(e.msg, "cannot read ", 12) == 0 && strstr(e.msg, ": ")
					  ? strstr(e.msg, ": ") + 2
					  : e.msg;
		rd_scene__warn_once(b, "%s: cannot decode (OpenEXR: %s), ignored", what, why);
		return RD_OK;
	}
	const float *y = rd_exr_image_plane(&img, "Y"), *a = rd_exr_image_plane(&img, "A");
	const float *rgb[3] = {rd_exr_image_plane(&img, "R"), rd_exr_image_plane(&img, "G"),
			       rd_exr_image_plane(&img, "B")};
	int w = img.width, h = img.height;
	if (!(rgb[0] && rgb[1] && rgb[2]) && !y) {
		rd_scene__warn_once(b, "%s: cannot decode (OpenEXR: no R, G, B or Y channel), ignored",
				    what);
		rd_exr_image_release(&img);
		return RD_OK;
	}
	if (too_big(w, h, 4 * sizeof(float))) {
		rd_scene__warn_once(b, "%s: %dx%d is over the %dx%d / %d MiB texture cap, ignored",
				    what, w, h, RD_TEXTURE_MAX_SIDE, RD_TEXTURE_MAX_SIDE,
				    RD_TEXTURE_MAX_BYTES >> 20);
		rd_exr_image_release(&img);
		return RD_OK;
	}
	/* the file's primaries to Rec.709's; none recorded: Rec.709 (the
	 * OpenEXR default) */
	double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
	int convert = 0;
	if (img.has_chroma && rgb[0] && rgb[1] && rgb[2]) {
		const struct rd_chromaticities *c = &img.chroma;
		struct rd_primaries src = {c->red_x, c->red_y, c->green_x, c->green_y,
					   c->blue_x, c->blue_y, c->white_x, c->white_y};
		convert = memcmp(c, &RD_CHROMA_REC709, sizeof(*c)) != 0;
		if (convert && rd_color_matrix(&src, rd_color_space_primaries(RD_SPACE_REC709), m)) {
			rd_scene__warn_once(b, "%s: its chromaticities are degenerate: read as Rec.709",
					    what);
			convert = 0;
		}
	}
	size_t n = (size_t)w * (size_t)h;
	float *px = rd_malloc(n * 4 * sizeof(float));
	if (!px) {
		rd_exr_image_release(&img);
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory decoding %s", what);
	}
	for (size_t i = 0; i < n; i++) {
		float *q = px + 4 * i;
		if (rgb[0] && rgb[1] && rgb[2]) {
			double r = rgb[0][i], g = rgb[1][i], bl = rgb[2][i];
			for (int k = 0; k < 3; k++)
				q[k] = convert ? (float)(m[k][0] * r + m[k][1] * g + m[k][2] * bl)
					       : rgb[k][i];
		} else {
			q[0] = q[1] = q[2] = y[i];
		}
		q[3] = a ? a[i] : 1.0f;
	}
	rd_exr_image_release(&img);
	return add(b, key, w, h, flags, NULL, px, index_plus_1, err);
}

/* Decodes an encoded image held in memory (PNG, JPEG, TGA, BMP, HDR, EXR ...).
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
	if (rd_exr_is_exr(data, size))
		return decode_exr(b, key, what, data, size, flags, index_plus_1, err);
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
	if (stat(path, &sb) != 0 || !S_ISREG(sb.st_mode) || !(f = rd_scene__fopen_inside(b->root, path))) {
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
