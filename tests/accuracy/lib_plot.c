/* Log-log plots as PNG through the project's encoder (encode/png.c). */
#include "lib_plot.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/image.h"
#include "encode/encode.h"

/* 3x5 glyphs, rows top to bottom, 3 bits a row (4 = left column) */
static const unsigned char glyph_digits[10][5] = {
	{7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
	{7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7}};
static const unsigned char glyph_e[5] = {0, 7, 7, 4, 7};
static const unsigned char glyph_minus[5] = {0, 0, 7, 0, 0};

struct canvas {
	int w, h;
	unsigned char *px;
};

static void put(struct canvas *c, int x, int y, const unsigned char rgb[3])
{
	if (x < 0 || y < 0 || x >= c->w || y >= c->h)
		return;
	unsigned char *p = c->px + 4 * ((size_t)y * (size_t)c->w + (size_t)x);
	p[0] = rgb[0];
	p[1] = rgb[1];
	p[2] = rgb[2];
	p[3] = 255;
}

static void line(struct canvas *c, double x0, double y0, double x1, double y1,
		 const unsigned char rgb[3], int thick, int dash)
{
	double len = fmax(fabs(x1 - x0), fabs(y1 - y0));
	int n = (int)len + 1;
	for (int k = 0; k <= n; k++) {
		if (dash && (k / 4) % 2)
			continue;
		double t = (double)k / n;
		int x = (int)lround(x0 + t * (x1 - x0)), y = (int)lround(y0 + t * (y1 - y0));
		for (int dy = 0; dy < thick; dy++)
			for (int dx = 0; dx < thick; dx++)
				put(c, x + dx - thick / 2, y + dy - thick / 2, rgb);
	}
}

static void glyph(struct canvas *c, int x, int y, const unsigned char g[5], int scale,
		  const unsigned char rgb[3])
{
	for (int r = 0; r < 5; r++)
		for (int b = 0; b < 3; b++)
			if (g[r] & (4 >> b))
				for (int sy = 0; sy < scale; sy++)
					for (int sx = 0; sx < scale; sx++)
						put(c, x + b * scale + sx, y + r * scale + sy, rgb);
}

/* "1e-3" style labels: digits, e and minus; returns the width drawn */
static int text(struct canvas *c, int x, int y, const char *s, const unsigned char rgb[3])
{
	int x0 = x;
	for (; *s; s++) {
		const unsigned char *g = *s == 'e' ? glyph_e : *s == '-' ? glyph_minus
				       : (*s >= '0' && *s <= '9') ? glyph_digits[*s - '0'] : NULL;
		if (g)
			glyph(c, x, y, g, 2, rgb);
		x += 8;
	}
	return x - x0;
}

static const unsigned char palette[10][3] = {
	{228, 26, 28}, {55, 126, 184}, {77, 175, 74}, {152, 78, 163}, {255, 127, 0},
	{166, 86, 40}, {247, 129, 191}, {90, 90, 90}, {23, 190, 207}, {188, 189, 34}};

int ra_plot_loglog(const char *path, int w, int h, const struct ra_plot_series *s, int ns,
		   double hline, double hline2)
{
	struct canvas c = {w, h, calloc((size_t)w * (size_t)h, 4)};
	static const unsigned char white[3] = {255, 255, 255}, grid[3] = {225, 225, 225},
				   black[3] = {0, 0, 0}, grey[3] = {120, 120, 120};
	double lx0 = INFINITY, lx1 = -INFINITY, ly0 = INFINITY, ly1 = -INFINITY;
	if (!c.px)
		return -1;
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++)
			put(&c, x, y, white);
	for (int k = 0; k < ns; k++)
		for (int i = 0; i < s[k].n; i++)
			if (s[k].x[i] > 0 && s[k].y[i] > 0) {
				lx0 = fmin(lx0, log10(s[k].x[i]));
				lx1 = fmax(lx1, log10(s[k].x[i]));
				ly0 = fmin(ly0, log10(s[k].y[i]));
				ly1 = fmax(ly1, log10(s[k].y[i]));
			}
	if (hline > 0) {
		ly0 = fmin(ly0, log10(hline2 > 0 ? hline2 : hline));
		ly1 = fmax(ly1, log10(hline));
	}
	if (!isfinite(lx0)) {
		lx0 = -3;
		lx1 = 0;
		ly0 = -4;
		ly1 = 0;
	}
	lx0 = floor(lx0);
	lx1 = fmax(ceil(lx1), lx0 + 1);
	ly0 = floor(ly0);
	ly1 = fmax(ceil(ly1), ly0 + 1);
	int L = 60, R = w - 70, T = 15, B = h - 35; /* plot area */
#define PX(v) (L + ((v) - lx0) / (lx1 - lx0) * (R - L))
#define PY(v) (B - ((v) - ly0) / (ly1 - ly0) * (B - T))
	/* Grid: decades and their 2..9 minor lines; labels at decades */
	for (double d = lx0; d <= lx1 + 1e-9; d++) {
		for (int m = 1; m < 10 && d + log10(m) <= lx1 + 1e-9; m++)
			line(&c, PX(d + log10(m)), T, PX(d + log10(m)), B, m == 1 ? grey : grid, 1, 0);
		char lab[16];
		snprintf(lab, sizeof(lab), "1e%d", (int)d);
		text(&c, (int)PX(d) - 14, B + 8, lab, black);
	}
	for (double d = ly0; d <= ly1 + 1e-9; d++) {
		for (int m = 1; m < 10 && d + log10(m) <= ly1 + 1e-9; m++)
			line(&c, L, PY(d + log10(m)), R, PY(d + log10(m)), m == 1 ? grey : grid, 1, 0);
		char lab[16];
		snprintf(lab, sizeof(lab), "1e%d", (int)d);
		text(&c, 4, (int)PY(d) - 5, lab, black);
	}
	line(&c, L, B, R, B, black, 1, 0);
	line(&c, L, T, L, B, black, 1, 0);
	if (hline > 0)
		line(&c, L, PY(log10(hline)), R, PY(log10(hline)), black, 1, 1);
	if (hline2 > 0)
		line(&c, L, PY(log10(hline2)), R, PY(log10(hline2)), black, 1, 1);
	/* Series and the numbered legend */
	for (int k = 0; k < ns; k++) {
		const unsigned char *col = palette[k % 10];
		double px = NAN, py = NAN;
		for (int i = 0; i < s[k].n; i++) {
			if (!(s[k].x[i] > 0 && s[k].y[i] > 0))
				continue;
			double x = PX(log10(s[k].x[i])), y = PY(log10(s[k].y[i]));
			if (isfinite(px))
				line(&c, px, py, x, y, col, 2, 0);
			for (int dy = -2; dy <= 2; dy++)
				for (int dx = -2; dx <= 2; dx++)
					put(&c, (int)x + dx, (int)y + dy, col);
			px = x;
			py = y;
		}
		int ly = T + 4 + 16 * k;
		for (int dy = 0; dy < 10; dy++)
			for (int dx = 0; dx < 14; dx++)
				put(&c, R + 10 + dx, ly + dy, col);
		char lab[16];
		snprintf(lab, sizeof(lab), "%d", k + 1);
		text(&c, R + 30, ly, lab, black);
	}
#undef PX
#undef PY
	struct rd_error err;
	struct rd_image_view v = {w, h, 4 * (size_t)w, RD_PIXEL_RGBA8, c.px};
	int rc = 0;
	if (rd_png_write_rgba8(path, &v, &err)) {
		printf("  %s: %s\n", path, err.msg);
		rc = -1;
	}
	free(c.px);
	return rc;
}
