/* Debug views: luminance bands and their legend, the gamut-clip test, the
 * SDR/HDR split, bad input; a timing printout. */
#include "../test.h"

#include <float.h>

#include "color/color.h"
#include "color/debugview.h"
#include "core/time.h"

struct fimg {
	float *px;
	struct rd_image_view view;
};

struct bimg {
	unsigned char *px;
	struct rd_image_view view;
};

static void fimg_init(struct fimg *m, int w, int h, float r, float g, float b)
{
	m->px = malloc((size_t)w * h * 12);
	for (size_t i = 0; i < (size_t)w * h; i++) {
		m->px[3 * i] = r;
		m->px[3 * i + 1] = g;
		m->px[3 * i + 2] = b;
	}
	m->view = (struct rd_image_view){w, h, (size_t)w * 12, RD_PIXEL_RGB32F, m->px};
}

static void fset(struct fimg *m, int x, int y, float r, float g, float b)
{
	float *q = m->px + 3 * ((size_t)y * m->view.width + x);

	q[0] = r;
	q[1] = g;
	q[2] = b;
}

static void bimg_init(struct bimg *m, int w, int h, unsigned char r, unsigned char g,
		      unsigned char b)
{
	m->px = malloc((size_t)w * h * 4);
	for (size_t i = 0; i < (size_t)w * h; i++) {
		m->px[4 * i] = r;
		m->px[4 * i + 1] = g;
		m->px[4 * i + 2] = b;
		m->px[4 * i + 3] = 255;
	}
	m->view = (struct rd_image_view){w, h, (size_t)w * 4, RD_PIXEL_RGBA8, m->px};
}

static const unsigned char *bpx(const struct bimg *m, int x, int y)
{
	return m->px + 4 * ((size_t)y * m->view.width + x);
}

static int is_rgb(const unsigned char *q, int r, int g, int b)
{
	return q[0] == r && q[1] == g && q[2] == b && q[3] == 255;
}

static int is_band(const unsigned char *q, int band)
{
	const unsigned char *c = rd_debugview_legend()->band_rgb[band];

	return is_rgb(q, c[0], c[1], c[2]);
}

static void legend_table(void)
{
	const struct rd_debugview_legend *l = rd_debugview_legend();
	const float want[] = {0.001f, 0.01f, 0.1f, 1, 10, 100, 200, 400, 1000, 2000, 4000, 10000};

	CHECK(l->bands == 13 && l->edges == 12);
	for (int i = 0; i < 12; i++)
		CHECK(l->edge_nits[i] == want[i]);
	for (int i = 1; i < 12; i++)
		CHECK(l->edge_nits[i] > l->edge_nits[i - 1]);
	/* the colours are distinct, black at the bottom and white at the top */
	for (int i = 0; i < 13; i++)
		for (int j = i + 1; j < 13; j++)
			CHECK(memcmp(l->band_rgb[i], l->band_rgb[j], 3) != 0);
	CHECK(l->band_rgb[0][0] == 0 && l->band_rgb[0][1] == 0 && l->band_rgb[0][2] == 0);
	CHECK(l->band_rgb[12][0] == 255 && l->band_rgb[12][1] == 255 && l->band_rgb[12][2] == 255);
	CHECK(l->band_rgb[7][0] == 255 && l->band_rgb[7][1] == 255 && l->band_rgb[7][2] == 0);
	CHECK(strcmp(l->band_label[0], "0") == 0 && strcmp(l->band_label[1], "0.001") == 0 &&
	      strcmp(l->band_label[12], "10000") == 0);
}

static void bands_of_known_luminances(void)
{
	CHECK(rd_debugview_band(0.0f) == 0);
	CHECK(rd_debugview_band(-5.0f) == 0);
	CHECK(rd_debugview_band(NAN) == 0);
	CHECK(rd_debugview_band(0.0009f) == 0);
	CHECK(rd_debugview_band(0.001f) == 1); /* an edge opens the band above */
	CHECK(rd_debugview_band(0.005f) == 1);
	CHECK(rd_debugview_band(0.5f) == 3);
	CHECK(rd_debugview_band(nextafterf(1.0f, 0.0f)) == 3);
	CHECK(rd_debugview_band(1.0f) == 4);
	CHECK(rd_debugview_band(18.0f) == 5);
	CHECK(rd_debugview_band(100.0f) == 6);
	CHECK(rd_debugview_band(250.0f) == 7);
	CHECK(rd_debugview_band(999.0f) == 8);
	CHECK(rd_debugview_band(1000.0f) == 9);
	CHECK(rd_debugview_band(3999.0f) == 10);
	CHECK(rd_debugview_band(4000.0f) == 11);
	CHECK(rd_debugview_band(10000.0f) == 12);
	CHECK(rd_debugview_band(INFINITY) == 12);
}

/* Pixels of known luminance land in their documented colours. */
static void luminance_view_colours(void)
{
	struct rd_debugview_luminance_params p = {RD_SPACE_REC709, 1.0f, 0};
	struct rd_error err;
	struct fimg in;
	struct bimg out;

	fimg_init(&in, 8, 4, 0, 0, 0);
	bimg_init(&out, 8, 4, 1, 2, 3);
	fset(&in, 0, 0, 0.0005f, 0.0005f, 0.0005f);  /* band 0: black */
	fset(&in, 1, 0, 0.05f, 0.05f, 0.05f);        /* band 2: blue */
	fset(&in, 2, 0, 5, 5, 5);                    /* band 4: teal */
	fset(&in, 3, 0, 150, 150, 150);              /* band 6 */
	fset(&in, 4, 0, 300, 300, 300);              /* band 7: yellow */
	fset(&in, 5, 0, 1500, 1500, 1500);           /* band 9 */
	fset(&in, 6, 0, 5000, 5000, 5000);           /* band 11: magenta */
	fset(&in, 7, 0, 2e4f, 2e4f, 2e4f);           /* band 12: white */
	/* colours by their Y: pure Rec.709 green of Y 50, blue of Y 0.5 */
	fset(&in, 0, 1, 0, 50.0f / 0.7152f, 0);
	fset(&in, 1, 1, 0, 0, 0.5f / 0.0722f);
	fset(&in, 2, 1, NAN, 1, 1);                  /* NaN: band 0 */
	fset(&in, 3, 1, -100, -100, -100);           /* negative: band 0 */
	CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 0, 0), 0, 0, 0));
	CHECK(is_rgb(bpx(&out, 1, 0), 0, 0, 200));
	CHECK(is_rgb(bpx(&out, 2, 0), 0, 170, 170));
	CHECK(is_rgb(bpx(&out, 3, 0), 160, 230, 0));
	CHECK(is_rgb(bpx(&out, 4, 0), 255, 255, 0));
	CHECK(is_rgb(bpx(&out, 5, 0), 255, 70, 0));
	CHECK(is_rgb(bpx(&out, 6, 0), 255, 0, 200));
	CHECK(is_rgb(bpx(&out, 7, 0), 255, 255, 255));
	CHECK(is_band(bpx(&out, 0, 1), 5));
	CHECK(is_band(bpx(&out, 1, 1), 3));
	CHECK(is_band(bpx(&out, 2, 1), 0));
	CHECK(is_band(bpx(&out, 3, 1), 0));
	CHECK(is_band(bpx(&out, 4, 1), 0)); /* zero */

	/* before tone mapping with an exposure scale: 150 * 2 = 300 */
	p.scale = 2.0f;
	CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_band(bpx(&out, 3, 0), 7));
	/* the space's own Y: ACEScg and Rec.2020 white of 300 is 300 */
	p.scale = 1.0f;
	p.space = RD_SPACE_ACESCG;
	CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_band(bpx(&out, 4, 0), 7));
	/* after tone mapping: display nits in Rec.2020, where pure green's Y
	 * is 0.6780 (BT.2020) against Rec.709's 0.7152: a green of 990 nit
	 * is band 8 read as Rec.2020, 1044 (band 9) if misread as Rec.709 */
	fset(&in, 5, 1, 0, 990.0f / 0.6780f, 0);
	p.space = RD_SPACE_REC2020;
	CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_band(bpx(&out, 5, 1), 8)); /* 990 */
	p.space = RD_SPACE_REC709;
	CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_band(bpx(&out, 5, 1), 9)); /* 1044 in Rec.709's weights */
	free(in.px);
	free(out.px);
}

/* Counts the pixels of colour rgb in [x0, x1) x [y0, y1). */
static int count_rgb(const struct bimg *m, int x0, int y0, int x1, int y1, const unsigned char *rgb)
{
	int n = 0;

	for (int y = y0; y < y1; y++)
		for (int x = x0; x < x1; x++)
			n += is_rgb(bpx(m, x, y), rgb[0], rgb[1], rgb[2]);
	return n;
}

static void legend_is_drawn(void)
{
	const int sizes[][2] = {{640, 360}, {1920, 1080}};
	const struct rd_debugview_legend *l = rd_debugview_legend();
	static const unsigned char white[3] = {255, 255, 255}, black[3] = {0, 0, 0};

	CHECK(rd_debugview_legend_height(640, 360) == 9);
	CHECK(rd_debugview_legend_height(1920, 1080) == 18);
	CHECK(rd_debugview_legend_height(3840, 2160) == 36);
	CHECK(rd_debugview_legend_height(100, 360) == 0);
	CHECK(rd_debugview_legend_height(640, 30) == 0);
	for (int i = 0; i < 2; i++) {
		int w = sizes[i][0], h = sizes[i][1], strip = rd_debugview_legend_height(w, h);
		int s = strip / 9, y0 = h - strip;
		struct rd_debugview_luminance_params p = {RD_SPACE_REC709, 1.0f, 1};
		struct rd_error err;
		struct fimg in;
		struct bimg out;

		fimg_init(&in, w, h, 300, 300, 300); /* yellow */
		bimg_init(&out, w, h, 1, 2, 3);
		CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
		/* above the strip: the image's band */
		CHECK(count_rgb(&out, 0, 0, w, y0, l->band_rgb[7]) == w * y0);
		for (int k = 0; k < 13; k++) {
			int x0 = k * w / 13, x1 = (k + 1) * w / 13;
			/* swatches of Rec.709 luma above 128 carry black text */
			const unsigned char *c = l->band_rgb[k];
			const unsigned char *ink =
				0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2] > 128 ? black : white;
			int label_w = (6 * (int)strlen(k ? l->band_label[k] : "0 nits") - 1) * s;
			int ink_px = count_rgb(&out, x0 + s, y0 + s, x0 + s + label_w, y0 + 8 * s, ink);

			/* the swatch: its margins and the cell's right part */
			CHECK(is_band(bpx(&out, x0, h - 1), k));
			CHECK(is_band(bpx(&out, x1 - 1, y0), k));
			CHECK(is_band(bpx(&out, x1 - 1, h - 1), k));
			/* the label: some ink (a "1" alone is 10 pixels at s = 1),
			 * all else the swatch */
			CHECK(ink_px >= 10 * s * s);
			CHECK(ink_px + count_rgb(&out, x0, y0, x1, h, l->band_rgb[k]) ==
			      (x1 - x0) * strip);
		}
		/* no legend when not asked for */
		p.legend = 0;
		CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
		CHECK(count_rgb(&out, 0, 0, w, h, l->band_rgb[7]) == w * h);
		free(in.px);
		free(out.px);
	}
}

/* The font draws what it says: "10" in cell 5 of a 640 x 360 legend. */
static void legend_glyphs(void)
{
	struct rd_debugview_luminance_params p = {RD_SPACE_REC709, 1.0f, 1};
	/* '1' and '0' rows, bit 4 leftmost */
	static const unsigned char one[7] = {0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e};
	static const unsigned char zero[7] = {0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e};
	struct rd_error err;
	struct fimg in;
	struct bimg out;
	int x0 = 5 * 640 / 13 + 1, y0 = 360 - 9 + 1, bad = 0;

	fimg_init(&in, 640, 360, 0, 0, 0);
	bimg_init(&out, 640, 360, 1, 2, 3);
	CHECK(rd_debugview_luminance(&p, &in.view, &out.view, &err) == RD_OK);
	for (int r = 0; r < 7; r++)
		for (int c = 0; c < 11; c++) {
			int on = c < 5 ? one[r] >> (4 - c) & 1 : c == 5 ? 0 : zero[r] >> (10 - c) & 1;
			/* band 5 (green) is light: black ink */
			const unsigned char *q = bpx(&out, x0 + c, y0 + r);

			bad += on ? !is_rgb(q, 0, 0, 0) : !is_band(q, 5);
		}
	CHECK(bad == 0);
	free(in.px);
	free(out.px);
}

static void gamut_view(void)
{
	struct rd_debugview_gamut_params p = {RD_SPACE_ACESCG, 1.0f, 0.0f};
	struct rd_error err;
	struct fimg in;
	struct bimg out;

	fimg_init(&in, 6, 2, 0, 0, 0);
	bimg_init(&out, 6, 2, 1, 2, 3);
	fset(&in, 0, 0, 0, 1, 0);          /* ACEScg green: R < 0 in Rec.709 */
	fset(&in, 1, 0, 0.5f, 0.5f, 0.5f); /* grey */
	fset(&in, 2, 0, 0.18f, 0.18f, 0.18f);
	fset(&in, 3, 0, 2, 2, 2);          /* over 1: only with a max */
	fset(&in, 4, 0, NAN, 0, 0);        /* black */
	fset(&in, 5, 0, 0, 0, 0);
	fset(&in, 0, 1, 0.3f, 0.2f, 0.1f); /* a warm colour, inside */
	fset(&in, 1, 1, -0.01f, 0.5f, 0.5f);
	CHECK(rd_debugview_gamut(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 0, 0), 0, 255, 255));
	/* greys of the sRGB-encoded Y: 0.5 -> 188, 0.18 -> 118 */
	CHECK(is_rgb(bpx(&out, 1, 0), 188, 188, 188));
	CHECK(is_rgb(bpx(&out, 2, 0), 118, 118, 118));
	CHECK(is_rgb(bpx(&out, 3, 0), 255, 255, 255));
	CHECK(is_rgb(bpx(&out, 4, 0), 0, 0, 0));
	CHECK(is_rgb(bpx(&out, 5, 0), 0, 0, 0));
	CHECK(bpx(&out, 0, 1)[0] == bpx(&out, 0, 1)[1] && bpx(&out, 0, 1)[0] > 0 &&
	      bpx(&out, 0, 1)[1] != 255);
	CHECK(is_rgb(bpx(&out, 1, 1), 0, 255, 255)); /* a negative channel */
	/* with the display max 1: the bright grey clips, the grey scale is
	 * Y / max */
	p.max = 1.0f;
	CHECK(rd_debugview_gamut(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 3, 0), 0, 255, 255));
	CHECK(is_rgb(bpx(&out, 1, 0), 188, 188, 188));
	p.max = 4.0f;
	CHECK(rd_debugview_gamut(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 3, 0), 188, 188, 188)); /* 2 / 4 */
	/* the same colours given in Rec.709: the green is a plain colour */
	p.space = RD_SPACE_REC709;
	p.max = 0.0f;
	CHECK(rd_debugview_gamut(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(!is_rgb(bpx(&out, 0, 0), 0, 255, 255));
	CHECK(is_rgb(bpx(&out, 1, 0), 188, 188, 188));
	/* scale: 0.25 * 2 = 0.5 */
	p.scale = 0.25f;
	CHECK(rd_debugview_gamut(&p, &in.view, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 3, 0), 188, 188, 188));
	free(in.px);
	free(out.px);
}

/* The grey is the 8-bit sRGB code of Y, as rd_color_linear_to_srgb8 makes
 * it, over a ramp of 4000 values (and above 1: white). */
static void gamut_grey_ramp(void)
{
	struct rd_debugview_gamut_params p = {RD_SPACE_REC709, 1.0f, 0.0f};
	struct rd_error err;
	struct fimg in;
	struct bimg out;
	int bad = 0;

	fimg_init(&in, 4000, 1, 0, 0, 0);
	bimg_init(&out, 4000, 1, 1, 2, 3);
	for (int i = 0; i < 4000; i++) {
		float v = powf((float)i / 3600.0f, 2.2f);

		fset(&in, i, 0, v, v, v);
	}
	CHECK(rd_debugview_gamut(&p, &in.view, &out.view, &err) == RD_OK);
	for (int i = 0; i < 4000; i++) {
		float v = in.px[3 * i];
		int want = (int)lrintf(255.0f * rd_color_srgb_encode(v));

		bad += bpx(&out, i, 0)[0] != want;
	}
	CHECK(bad == 0);
	free(in.px);
	free(out.px);
}

/* Colours on the Rec.709 gamut's boundary, given in ACEScg and Rec.2020,
 * are inside: rounding in the matrices does not mark them. */
static void gamut_boundary_is_inside(void)
{
	const enum rd_color_space spaces[] = {RD_SPACE_ACESCG, RD_SPACE_REC2020, RD_SPACE_P3D65};
	const rd_vec3 edge[] = {rd_v3(1, 0, 0), rd_v3(0, 1, 0), rd_v3(0, 0, 1), rd_v3(1, 1, 0),
				rd_v3(0, 0.3f, 0.9f), rd_v3(5, 0, 2)};

	for (int s = 0; s < 3; s++) {
		struct rd_debugview_gamut_params p = {spaces[s], 1.0f, 0.0f};
		struct rd_error err;
		struct fimg in;
		struct bimg out;
		float m[3][3];
		int cyan = 0;

		rd_color_matrix_space(RD_SPACE_REC709, spaces[s], m);
		fimg_init(&in, 6, 1, 0, 0, 0);
		bimg_init(&out, 6, 1, 1, 2, 3);
		for (int i = 0; i < 6; i++) {
			rd_vec3 c = rd_color_apply(m, edge[i]);

			fset(&in, i, 0, c.x, c.y, c.z);
		}
		CHECK(rd_debugview_gamut(&p, &in.view, &out.view, &err) == RD_OK);
		for (int i = 0; i < 6; i++)
			cyan += is_rgb(bpx(&out, i, 0), 0, 255, 255);
		CHECK(cyan == 0);
		free(in.px);
		free(out.px);
	}
}

static void split_view(void)
{
	struct rd_error err;
	struct bimg sdr, hdr, out;
	int bad = 0;

	bimg_init(&sdr, 8, 3, 10, 20, 30);
	bimg_init(&hdr, 8, 3, 200, 100, 50);
	bimg_init(&out, 8, 3, 1, 2, 3);
	CHECK(rd_debugview_split(&sdr.view, &hdr.view, 3, &out.view, &err) == RD_OK);
	for (int y = 0; y < 3; y++)
		for (int x = 0; x < 8; x++) {
			const unsigned char *q = bpx(&out, x, y);

			bad += x < 3 ? !is_rgb(q, 10, 20, 30)
			       : x == 3 ? !is_rgb(q, 255, 255, 255)
					: !is_rgb(q, 200, 100, 50);
		}
	CHECK(bad == 0);
	/* at the edges: the divider in column 0 or 7; outside: one image */
	CHECK(rd_debugview_split(&sdr.view, &hdr.view, 0, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 0, 1), 255, 255, 255) && is_rgb(bpx(&out, 1, 1), 200, 100, 50));
	CHECK(rd_debugview_split(&sdr.view, &hdr.view, 7, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 6, 1), 10, 20, 30) && is_rgb(bpx(&out, 7, 1), 255, 255, 255));
	CHECK(rd_debugview_split(&sdr.view, &hdr.view, -1, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 0, 2), 200, 100, 50) && is_rgb(bpx(&out, 7, 2), 200, 100, 50));
	CHECK(rd_debugview_split(&sdr.view, &hdr.view, 8, &out.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&out, 0, 2), 10, 20, 30) && is_rgb(bpx(&out, 7, 2), 10, 20, 30));
	/* in place, into either input */
	CHECK(rd_debugview_split(&sdr.view, &hdr.view, 5, &sdr.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&sdr, 4, 0), 10, 20, 30) && is_rgb(bpx(&sdr, 5, 0), 255, 255, 255) &&
	      is_rgb(bpx(&sdr, 6, 0), 200, 100, 50));
	free(out.px);
	bimg_init(&out, 8, 3, 10, 20, 30); /* a fresh SDR image */
	free(sdr.px);
	sdr = out;
	CHECK(rd_debugview_split(&sdr.view, &hdr.view, 2, &hdr.view, &err) == RD_OK);
	CHECK(is_rgb(bpx(&hdr, 1, 0), 10, 20, 30) && is_rgb(bpx(&hdr, 2, 0), 255, 255, 255) &&
	      is_rgb(bpx(&hdr, 3, 0), 200, 100, 50));
	free(sdr.px);
	free(hdr.px);
}

static void bad_input_is_an_error(void)
{
	struct rd_debugview_luminance_params lp = {RD_SPACE_REC709, 1.0f, 1};
	struct rd_debugview_gamut_params gp = {RD_SPACE_REC709, 1.0f, 0.0f};
	struct rd_error err;
	struct fimg in;
	struct bimg out, small;

	fimg_init(&in, 8, 4, 1, 1, 1);
	bimg_init(&out, 8, 4, 7, 7, 7);
	bimg_init(&small, 4, 4, 7, 7, 7);
	CHECK(rd_debugview_luminance(&lp, &in.view, &small.view, &err) == RD_ERR_INPUT &&
	      err.code == RD_ERR_INPUT);
	CHECK(rd_debugview_luminance(&lp, &out.view, &out.view, &err) == RD_ERR_INPUT);
	lp.scale = 0.0f;
	CHECK(rd_debugview_luminance(&lp, &in.view, &out.view, &err) == RD_ERR_INPUT);
	lp.scale = NAN;
	CHECK(rd_debugview_luminance(&lp, &in.view, &out.view, &err) == RD_ERR_INPUT);
	lp.scale = 1.0f;
	lp.space = RD_SPACE_COUNT;
	CHECK(rd_debugview_luminance(&lp, &in.view, &out.view, &err) == RD_ERR_INPUT);
	gp.max = -1.0f;
	CHECK(rd_debugview_gamut(&gp, &in.view, &out.view, &err) == RD_ERR_INPUT);
	gp.max = 0.0f;
	CHECK(rd_debugview_gamut(&gp, &in.view, &small.view, &err) == RD_ERR_INPUT);
	CHECK(rd_debugview_split(&out.view, &small.view, 2, &out.view, &err) == RD_ERR_INPUT);
	CHECK(rd_debugview_split(&out.view, &out.view, 2, &small.view, &err) == RD_ERR_INPUT);
	out.view.stride = 8;
	CHECK(rd_debugview_split(&out.view, &out.view, 2, &out.view, &err) == RD_ERR_INPUT);
	out.view.stride = 32;
	/* nothing was written */
	CHECK(count_rgb(&out, 0, 0, 8, 4, (const unsigned char[]){7, 7, 7}) == 32);
	CHECK(count_rgb(&small, 0, 0, 4, 4, (const unsigned char[]){7, 7, 7}) == 16);
	free(in.px);
	free(out.px);
	free(small.px);
}

/* Not a test: the speed of the views at 1920x1080, printed. */
static void timing_1080p(void)
{
	struct rd_debugview_luminance_params lp = {RD_SPACE_ACESCG, 1.0f, 1};
	struct rd_debugview_gamut_params gp = {RD_SPACE_ACESCG, 1.0f, 1.0f};
	struct rd_error err;
	struct fimg in;
	struct bimg out, hdr;
	double best[3] = {1e9, 1e9, 1e9};

	fimg_init(&in, 1920, 1080, 0, 0, 0);
	for (size_t i = 0; i < (size_t)1920 * 1080 * 3; i++)
		in.px[i] = (float)(i % 9973) * 0.1f;
	bimg_init(&out, 1920, 1080, 0, 0, 0);
	bimg_init(&hdr, 1920, 1080, 9, 9, 9);
	for (int rep = 0; rep < 5; rep++) {
		double t0 = rd_time_now(), t1, t2, t3;

		CHECK(rd_debugview_luminance(&lp, &in.view, &out.view, &err) == RD_OK);
		t1 = rd_time_now();
		CHECK(rd_debugview_gamut(&gp, &in.view, &out.view, &err) == RD_OK);
		t2 = rd_time_now();
		CHECK(rd_debugview_split(&out.view, &hdr.view, 960, &out.view, &err) == RD_OK);
		t3 = rd_time_now();
		best[0] = fmin(best[0], t1 - t0);
		best[1] = fmin(best[1], t2 - t1);
		best[2] = fmin(best[2], t3 - t2);
	}
	printf("  timing: 1920x1080, one core, best of 5: luminance + legend %.2f ms, "
	       "gamut %.2f ms, split %.2f ms\n",
	       1e3 * best[0], 1e3 * best[1], 1e3 * best[2]);
	free(in.px);
	free(out.px);
	free(hdr.px);
}

int main(void)
{
	RUN(legend_table);
	RUN(bands_of_known_luminances);
	RUN(luminance_view_colours);
	RUN(legend_is_drawn);
	RUN(legend_glyphs);
	RUN(gamut_view);
	RUN(gamut_grey_ramp);
	RUN(gamut_boundary_is_inside);
	RUN(split_view);
	RUN(bad_input_is_an_error);
	RUN(timing_1080p);
	TEST_MAIN_END();
}
