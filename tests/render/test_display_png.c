/* rayd render --display: the PNG carries the ACES transform of the EXR's
 * linear pixels, with the chunks its display needs (cICP; for HDR also
 * mDCv and cLLi with the light levels of the image written). */
#include <png.h>

#include "../unit/test.h"

#include "color/aces.h"
#include "color/hdrmeta.h"
#include "core/mem.h"
#include "encode/encode.h"
#include "scene/exr_read.h"

static uint32_t be32(const unsigned char *p)
{
	return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* Renders the Cornell box to an EXR and a PNG of display d in one run. */
static int render(const char *display, const char *exr, const char *png)
{
	char cmd[1024];
	snprintf(cmd, sizeof(cmd),
		 "%s render builtin:cornell --width 48 --height 48 --spp 8 --quiet "
		 "--exposure 1.5 --display %s --out %s --out %s", rd_test_rayd(), display, exr, png);
	return system(cmd);
}

/* Each PNG pixel is the analytic transform of the EXR's pixel, times the
 * exposure: 8-bit to within the dither, 16-bit to rounding. */
static void pixels_follow_the_exr(const char *display, enum rd_display d, int bits)
{
	const char *exr = "build/test_display.exr", *png = "build/test_display.png";
	struct rd_exr_image img;
	struct rd_png_chunks ch;
	struct rd_error err;
	uint16_t *px = NULL;
	int w, h;
	double worst = 0;

	CHECK(render(display, exr, png) == 0);
	if (rd_exr_read(exr, &img, &err) || rd_png_read_rgb16(png, &px, &w, &h, &ch, &err)) {
		printf("  %s\n", err.msg);
		CHECK(0);
		return;
	}
	struct rd_display_params p;
	struct rd_aces a;
	rd_display_params_default(d, &p);
	p.exposure = exp2(1.5);
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_OK);
	const float *pl[3] = {rd_exr_image_plane(&img, "R"), rd_exr_image_plane(&img, "G"),
			      rd_exr_image_plane(&img, "B")};
	double peak = 0, sum = 0;
	for (int i = 0; i < w * h; i++) {
		double in[3] = {pl[0][i], pl[1][i], pl[2][i]}, out[3];
		rd_aces_apply(&a, in, out);
		double mx = 0;
		for (int c = 0; c < 3; c++) {
			double want = out[c] * (bits == 8 ? 255.0 : 65535.0);
			double got = bits == 8 ? px[3 * i + c] / 257.0 : px[3 * i + c];
			double e = fabs(got - want);
			worst = e > worst ? e : worst;
			mx = out[c] > mx ? out[c] : mx;
		}
		double nits = rd_pq_decode((double)(int)lrint(mx * 65535) / 65535);
		peak = nits > peak ? nits : peak;
		sum += nits;
	}
	/* triangular dither of one step, then rounding: within 1.5 steps;
	 * 16-bit is rounded only: 0.5 (plus float32 rounding of the signal) */
	printf("  %s: worst pixel off by %.3f code(s) of %d bits\n", display, worst, bits);
	CHECK(worst < (bits == 8 ? 1.5 : 0.5 + 1e-7 * 65535));
	const struct rd_png_chunk *cicp = rd_png_chunks_find(&ch, "cICP");
	CHECK(cicp && cicp->len == 4 && cicp->before_idat);
	if (bits == 8) {
		/* sRGB: primaries 1 (BT.709), transfer 13 (sRGB), RGB, full range */
		CHECK(cicp && cicp->data[0] == 1 && cicp->data[1] == 13 && cicp->data[2] == 0 &&
		      cicp->data[3] == 1);
	} else {
		const struct rd_png_chunk *clli = rd_png_chunks_find(&ch, "cLLi");
		const struct rd_png_chunk *mdcv = rd_png_chunks_find(&ch, "mDCv");
		CHECK(cicp && cicp->data[0] == 9 && cicp->data[1] == 16);
		CHECK(clli && mdcv && clli->before_idat && mdcv->before_idat);
		if (clli && mdcv) {
			double max_cll = be32(clli->data) * 1e-4, max_fall = be32(clli->data + 4) * 1e-4;
			printf("  %s: MaxCLL %.2f (pixels %.2f), MaxFALL %.3f (pixels %.3f), mastering "
			       "max %u\n", display, max_cll, peak, max_fall, sum / (w * h),
			       be32(mdcv->data + 16));
			CHECK_NEAR(max_cll, peak, 1e-3 * peak + 1e-3);
			CHECK_NEAR(max_fall, sum / (w * h), 1e-3 * max_fall + 1e-3);
			CHECK(max_cll > 10 && max_cll <= 1000.5);
			CHECK(be32(mdcv->data + 16) == 10000000); /* 1000 cd/m^2 */
		}
	}
	rd_free(px);
	rd_exr_image_release(&img);
	remove(exr);
	remove(png);
}

/* An RGBA8 PNG: the left half opaque black, the right half transparent. */
static int write_overlay(const char *path, int w, int h)
{
	FILE *f = fopen(path, "wb");
	png_structp p = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
	png_infop info = p ? png_create_info_struct(p) : NULL;
	unsigned char *row = malloc(4 * (size_t)w);
	if (!f || !p || !info || !row || setjmp(png_jmpbuf(p))) {
		if (f)
			fclose(f);
		free(row);
		return -1;
	}
	png_init_io(p, f);
	png_set_IHDR(p, info, (png_uint_32)w, (png_uint_32)h, 8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
		     PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
	png_write_info(p, info);
	for (int x = 0; x < w; x++) {
		row[4 * x] = row[4 * x + 1] = row[4 * x + 2] = 0;
		row[4 * x + 3] = x < w / 2 ? 255 : 0;
	}
	for (int y = 0; y < h; y++)
		png_write_row(p, row);
	png_write_end(p, info);
	png_destroy_write_struct(&p, &info);
	fclose(f);
	free(row);
	return 0;
}

/* --overlay over HDR10: under the opaque black half the image is black
 * (PQ of 0), under the transparent half it is the plain image's. */
static void overlay_over_hdr(void)
{
	const char *ov = "build/test_overlay_ui.png", *a = "build/test_overlay_a.png",
		   *b = "build/test_overlay_b.png";
	uint16_t *pa = NULL, *pb = NULL;
	int w, h, w2, h2;
	struct rd_error err;
	char cmd[1024];
	CHECK(write_overlay(ov, 48, 48) == 0);
	snprintf(cmd, sizeof(cmd), "%s render builtin:cornell --width 48 --height 48 --spp 4 "
		 "--quiet --exposure 6 --display hdr10-1000 --out %s --overlay %s", rd_test_rayd(), a, ov);
	CHECK(system(cmd) == 0);
	snprintf(cmd, sizeof(cmd), "%s render builtin:cornell --width 48 --height 48 --spp 4 "
		 "--quiet --exposure 6 --display hdr10-1000 --out %s", rd_test_rayd(), b);
	CHECK(system(cmd) == 0);
	if (rd_png_read_rgb16(a, &pa, &w, &h, NULL, &err) || rd_png_read_rgb16(b, &pb, &w2, &h2, NULL, &err)) {
		printf("  %s\n", err.msg);
		CHECK(0);
		rd_free(pa);
		return;
	}
	double left = 0, right_diff = 0;
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++)
			for (int c = 0; c < 3; c++) {
				size_t i = 3 * ((size_t)y * w + x) + c;
				if (x < w / 2)
					left = fmax(left, pa[i]);
				else
					right_diff = fmax(right_diff, fabs((double)pa[i] - pb[i]));
			}
	printf("  overlay: largest code under the black half %.0f (PQ of 0 is 0); right half "
	       "differs by %.0f codes\n", left, right_diff);
	CHECK(left <= 1);
	CHECK(right_diff <= 1);
	snprintf(cmd, sizeof(cmd), "%s render builtin:cornell --width 32 --height 32 --spp 1 --quiet "
		 "--out build/test_overlay_c.png --overlay %s 2>/dev/null", rd_test_rayd(), ov);
	CHECK(system(cmd) != 0);
	rd_free(pa);
	rd_free(pb);
	remove(a);
	remove(b);
	remove(ov);
}

static void sdr_srgb(void) { pixels_follow_the_exr("sdr-srgb", RD_DISPLAY_SDR_SRGB, 8); }
static void hdr10(void) { pixels_follow_the_exr("hdr10-1000", RD_DISPLAY_HDR10_1000, 16); }

int main(void)
{
	RUN(sdr_srgb);
	RUN(hdr10);
	RUN(overlay_over_hdr);
	TEST_MAIN_END();
}
