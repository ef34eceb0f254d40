/* Debug views: luminance bands with a legend drawn in a 5x7 font, the
 * gamut-clip test, the SDR/HDR split. color/ */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "color.h"
#include "debugview.h"

/* The band table (debugview.h documents it) */

static const float debugview_edges[RD_DEBUGVIEW_BANDS - 1] = {
	0.001f, 0.01f, 0.1f, 1.0f, 10.0f, 100.0f, 200.0f, 400.0f, 1000.0f, 2000.0f, 4000.0f, 10000.0f,
};

static const unsigned char debugview_rgb[RD_DEBUGVIEW_BANDS][3] = {
	{0, 0, 0},     {64, 0, 96},   {0, 0, 200},   {0, 110, 255}, {0, 170, 170},
	{0, 190, 0},   {160, 230, 0}, {255, 255, 0}, {255, 160, 0}, {255, 70, 0},
	{200, 0, 0},   {255, 0, 200}, {255, 255, 255},
};

static const char *const debugview_labels[RD_DEBUGVIEW_BANDS] = {
	"0",   "0.001", "0.01", "0.1",  "1",    "10",    "100",
	"200", "400",   "1000", "2000", "4000", "10000",
};

static const struct rd_debugview_legend debugview_legend = {
	RD_DEBUGVIEW_BANDS, RD_DEBUGVIEW_BANDS - 1, debugview_edges, debugview_rgb, debugview_labels,
};

const struct rd_debugview_legend *rd_debugview_legend(void) { return &debugview_legend; }

/* The count of edges at or below: NaN passes none. */
static inline int debugview_band(float nits)
{
	int band = 0;

	for (int i = 0; i < RD_DEBUGVIEW_BANDS - 1; i++)
		band += nits >= debugview_edges[i];
	return band;
}

int rd_debugview_band(float nits) { return debugview_band(nits); }

/* A 5x7 font for the labels: one byte per row, bit 4 the leftmost pixel
 * (the classic LCD-controller shapes). */

struct debugview_glyph {
	char c;
	unsigned char rows[7];
};

static const struct debugview_glyph debugview_font[] = {
	{'0', {0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e}},
	{'1', {0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e}},
	{'2', {0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f}},
	{'3', {0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e}},
	{'4', {0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02}},
	{'5', {0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e}},
	{'6', {0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e}},
	{'7', {0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
	{'8', {0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e}},
	{'9', {0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c}},
	{'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c}},
	{'n', {0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11}},
	{'i', {0x04, 0x00, 0x0c, 0x04, 0x04, 0x04, 0x0e}},
	{'t', {0x08, 0x08, 0x1c, 0x08, 0x08, 0x09, 0x06}},
	{'s', {0x00, 0x00, 0x0e, 0x10, 0x0e, 0x01, 0x1e}},
	{' ', {0, 0, 0, 0, 0, 0, 0}},
};

static const unsigned char *debugview_glyph_rows(char c)
{
	for (size_t i = 0; i < sizeof(debugview_font) / sizeof(debugview_font[0]); i++)
		if (debugview_font[i].c == c)
			return debugview_font[i].rows;
	return debugview_font[sizeof(debugview_font) / sizeof(debugview_font[0]) - 1].rows;
}

static unsigned char *debugview_px(const struct rd_image_view *v, int x, int y)
{
	return (unsigned char *)v->data + (size_t)y * v->stride + 4 * (size_t)x;
}

/* Fills [x0, x1) x [y0, y1), clipped to the image. */
static void debugview_fill(struct rd_image_view *out, int x0, int y0, int x1, int y1,
			   const unsigned char rgb[3])
{
	x0 = x0 < 0 ? 0 : x0;
	y0 = y0 < 0 ? 0 : y0;
	x1 = x1 > out->width ? out->width : x1;
	y1 = y1 > out->height ? out->height : y1;
	for (int y = y0; y < y1; y++)
		for (int x = x0; x < x1; x++) {
			unsigned char *q = debugview_px(out, x, y);

			q[0] = rgb[0];
			q[1] = rgb[1];
			q[2] = rgb[2];
			q[3] = 255;
		}
}

/* Text at (x, y) (top left), glyphs s times their size, 6 s apart. */
static void debugview_text(struct rd_image_view *out, int x, int y, int s, const char *text,
			   const unsigned char rgb[3])
{
	for (; *text; text++, x += 6 * s) {
		const unsigned char *rows = debugview_glyph_rows(*text);

		for (int r = 0; r < 7; r++)
			for (int c = 0; c < 5; c++)
				if (rows[r] & (0x10 >> c))
					debugview_fill(out, x + c * s, y + r * s, x + (c + 1) * s,
						       y + (r + 1) * s, rgb);
	}
}

static int debugview_text_width(const char *text, int s)
{
	int n = (int)strlen(text);

	return n ? (6 * n - 1) * s : 0;
}

static int debugview_font_scale(int height)
{
	int s = height / 540;

	return s < 1 ? 1 : s > 4 ? 4 : s;
}

int rd_debugview_legend_height(int width, int height)
{
	int strip = 9 * debugview_font_scale(height);

	if (width < 8 * RD_DEBUGVIEW_BANDS || height < 4 * strip)
		return 0;
	return strip;
}

static void debugview_draw_legend(struct rd_image_view *out)
{
	static const unsigned char black[3] = {0, 0, 0}, white[3] = {255, 255, 255};
	int strip = rd_debugview_legend_height(out->width, out->height);
	int s = debugview_font_scale(out->height), y0 = out->height - strip;

	if (!strip)
		return;
	for (int k = 0; k < RD_DEBUGVIEW_BANDS; k++) {
		const unsigned char *rgb = debugview_rgb[k];
		int x0 = (int)((long)k * out->width / RD_DEBUGVIEW_BANDS);
		int x1 = (int)((long)(k + 1) * out->width / RD_DEBUGVIEW_BANDS);
		/* Rec.709 luma of the swatch picks the text colour */
		int light = 2126 * rgb[0] + 7152 * rgb[1] + 722 * rgb[2] > 10000 * 128;
		const char *label = debugview_labels[k];

		debugview_fill(out, x0, y0, x1, out->height, rgb);
		if (k == 0 && debugview_text_width("0 nits", s) <= x1 - x0 - 2 * s)
			label = "0 nits";
		if (debugview_text_width(label, s) <= x1 - x0 - 2 * s)
			debugview_text(out, x0 + s, y0 + s, s, label, light ? black : white);
	}
}

/* Checks */

static int debugview_check(const struct rd_image_view *v, enum rd_pixel_format f,
			   const char *what, struct rd_error *err)
{
	if (!v || !v->data || v->format != f || v->width < 1 || v->height < 1 ||
	    v->width > RD_DEBUGVIEW_MAX_SIZE || v->height > RD_DEBUGVIEW_MAX_SIZE ||
	    v->stride < (size_t)v->width * rd_pixel_format_bytes(f) ||
	    (f == RD_PIXEL_RGB32F && v->stride % sizeof(float))) {
		rd_error_set(err, RD_ERR_INPUT, "debug view: %s is not a %s view of 1..%d pixels a side",
			     what, f == RD_PIXEL_RGB32F ? "RGB32F" : "RGBA8", RD_DEBUGVIEW_MAX_SIZE);
		return -1;
	}
	return 0;
}

static int debugview_same_size(const struct rd_image_view *a, const struct rd_image_view *b,
			       const char *what, struct rd_error *err)
{
	if (a->width != b->width || a->height != b->height) {
		rd_error_set(err, RD_ERR_INPUT, "debug view: %s is %dx%d, the image %dx%d", what,
			     b->width, b->height, a->width, a->height);
		return -1;
	}
	return 0;
}

static const float *debugview_row_f(const struct rd_image_view *v, int y)
{
	return (const float *)(const void *)((const char *)v->data + (size_t)y * v->stride);
}

/* Luminance */

enum rd_status rd_debugview_luminance(const struct rd_debugview_luminance_params *p,
				      const struct rd_image_view *in,
				      struct rd_image_view *out, struct rd_error *err)
{
	float wy[3];

	if (!p || (unsigned)p->space >= RD_SPACE_COUNT || !(p->scale > 0.0f) || !isfinite(p->scale))
		return rd_error_set(err, RD_ERR_INPUT,
				    "debug view: luminance needs a colour space and a scale > 0");
	if (debugview_check(in, RD_PIXEL_RGB32F, "the input", err) ||
	    debugview_check(out, RD_PIXEL_RGBA8, "the output", err) ||
	    debugview_same_size(in, out, "the output", err))
		return RD_ERR_INPUT;
	/* Y is linear: its weights are the luminance of the primaries */
	wy[0] = p->scale * rd_color_luminance(p->space, rd_v3(1, 0, 0));
	wy[1] = p->scale * rd_color_luminance(p->space, rd_v3(0, 1, 0));
	wy[2] = p->scale * rd_color_luminance(p->space, rd_v3(0, 0, 1));
	for (int y = 0; y < in->height; y++) {
		const float *src = debugview_row_f(in, y);
		unsigned char *dst = debugview_px(out, 0, y);

		for (int x = 0; x < in->width; x++) {
			float lum = wy[0] * src[3 * x] + wy[1] * src[3 * x + 1] + wy[2] * src[3 * x + 2];
			const unsigned char *rgb = debugview_rgb[debugview_band(lum)];

			dst[4 * x] = rgb[0];
			dst[4 * x + 1] = rgb[1];
			dst[4 * x + 2] = rgb[2];
			dst[4 * x + 3] = 255;
		}
	}
	if (p->legend)
		debugview_draw_legend(out);
	return RD_OK;
}

/* Gamut clip */

/* The 8-bit sRGB code of a linear value, round(255 encode(v)) clamped, by
 * bisection over the 255 values where the code steps (the decoded
 * midpoints; computed once per call): exact without a pow per pixel. */
static void debugview_srgb8_steps(float steps[255])
{
	for (int k = 0; k < 255; k++)
		steps[k] = rd_color_srgb_decode(((float)k + 0.5f) / 255.0f);
}

static inline unsigned char debugview_srgb8(const float steps[255], float v)
{
	int lo = 0, hi = 255; /* the code is in [lo, hi] */

	if (!(v > 0.0f))
		return 0;
	while (lo < hi) {
		int mid = (lo + hi) >> 1;

		if (v >= steps[mid])
			lo = mid + 1;
		else
			hi = mid;
	}
	return (unsigned char)lo;
}

enum rd_status rd_debugview_gamut(const struct rd_debugview_gamut_params *p,
				  const struct rd_image_view *in, struct rd_image_view *out,
				  struct rd_error *err)
{
	float m[3][3], wy[3], norm, steps[255];

	if (!p || (unsigned)p->space >= RD_SPACE_COUNT || !(p->scale > 0.0f) ||
	    !isfinite(p->scale) || !(p->max >= 0.0f) || !isfinite(p->max))
		return rd_error_set(err, RD_ERR_INPUT,
				    "debug view: gamut needs a colour space, a scale > 0 and a max >= 0");
	if (debugview_check(in, RD_PIXEL_RGB32F, "the input", err) ||
	    debugview_check(out, RD_PIXEL_RGBA8, "the output", err) ||
	    debugview_same_size(in, out, "the output", err))
		return RD_ERR_INPUT;
	debugview_srgb8_steps(steps);
	rd_color_matrix_space(p->space, RD_SPACE_REC709, m);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			m[i][j] *= p->scale;
	norm = p->max > 0.0f ? 1.0f / p->max : 1.0f;
	for (int i = 0; i < 3; i++) {
		rd_vec3 e = rd_v3(i == 0, i == 1, i == 2);

		wy[i] = rd_color_luminance(RD_SPACE_REC709, e) * norm;
	}
	for (int y = 0; y < in->height; y++) {
		const float *src = debugview_row_f(in, y);
		unsigned char *dst = debugview_px(out, 0, y);

		for (int x = 0; x < in->width; x++) {
			rd_vec3 c = rd_color_apply(m, rd_v3(src[3 * x], src[3 * x + 1], src[3 * x + 2]));
			float ax = fabsf(c.x), ay = fabsf(c.y), az = fabsf(c.z), big, lo, hi;

			/* the tolerance; NaN makes no comparison true, inf a finite one */
			big = ax > ay ? ax : ay;
			big = big > az ? big : az;
			big = big < FLT_MAX ? big : FLT_MAX;
			lo = -1e-5f * big;
			hi = p->max + 1e-5f * big;
			int clip = c.x < lo || c.y < lo || c.z < lo;

			if (p->max > 0.0f)
				clip |= c.x > hi || c.y > hi || c.z > hi;
			if (clip) {
				dst[4 * x] = 0;
				dst[4 * x + 1] = 255;
				dst[4 * x + 2] = 255;
			} else {
				float lum = wy[0] * c.x + wy[1] * c.y + wy[2] * c.z;
				unsigned char g = debugview_srgb8(steps, lum);

				dst[4 * x] = dst[4 * x + 1] = dst[4 * x + 2] = g;
			}
			dst[4 * x + 3] = 255;
		}
	}
	return RD_OK;
}

/* Split */

enum rd_status rd_debugview_split(const struct rd_image_view *sdr,
				  const struct rd_image_view *hdr, int split_x,
				  struct rd_image_view *out, struct rd_error *err)
{
	int w, left, right;

	if (debugview_check(sdr, RD_PIXEL_RGBA8, "the SDR image", err) ||
	    debugview_check(hdr, RD_PIXEL_RGBA8, "the HDR image", err) ||
	    debugview_check(out, RD_PIXEL_RGBA8, "the output", err) ||
	    debugview_same_size(sdr, hdr, "the HDR image", err) ||
	    debugview_same_size(sdr, out, "the output", err))
		return RD_ERR_INPUT;
	w = sdr->width;
	/* columns [0, left) from sdr, [right, w) from hdr, between: divider */
	left = split_x < 0 ? 0 : split_x > w ? w : split_x;
	right = split_x < 0 ? 0 : split_x >= w ? w : split_x + 1;
	for (int y = 0; y < sdr->height; y++) {
		const unsigned char *a = debugview_px(sdr, 0, y), *b = debugview_px(hdr, 0, y);
		unsigned char *o = debugview_px(out, 0, y);

		/* memmove: out may be either input */
		if (o != a)
			memmove(o, a, 4 * (size_t)left);
		if (right > left)
			memset(o + 4 * (size_t)left, 255, 4);
		if (o != b)
			memmove(o + 4 * (size_t)right, b + 4 * (size_t)right, 4 * (size_t)(w - right));
	}
	return RD_OK;
}
