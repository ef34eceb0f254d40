/* Frame encoding: half floats, the RGB10A2 layout, dither that keeps the
 * mean, light levels of what is sent. */
#include "../test.h"

#include "color/frame.h"
#include "color/frame_int.h"

static void half_floats(void)
{
	CHECK(rd_frame_half(1.0f) == 0x3c00);
	CHECK(rd_frame_half(-2.0f) == 0xc000);
	CHECK(rd_frame_half(65504.0f) == 0x7bff);
	CHECK(rd_frame_half(65520.0f) == 0x7c00);  /* rounds up to infinity */
	CHECK(rd_frame_half(65519.0f) == 0x7bff);
	CHECK(rd_frame_half(ldexpf(1, -24)) == 0x0001); /* smallest subnormal */
	CHECK(rd_frame_half(ldexpf(1, -26)) == 0x0000);
	CHECK(rd_frame_half(ldexpf(1, -14)) == 0x0400); /* smallest normal */
	CHECK((rd_frame_half(NAN) & 0x7fff) > 0x7c00);
	CHECK(rd_frame_half(1.0f + ldexpf(1, -11)) == 0x3c00); /* a tie: to even */
	CHECK(rd_frame_half(1.0f + 3 * ldexpf(1, -11)) == 0x3c02);
	/* every half converts back exactly */
	int bad = 0;
	for (uint32_t h = 0; h < 0x10000; h++) {
		if ((h & 0x7c00) == 0x7c00 && (h & 0x3ff))
			continue; /* NaN */
		if (rd_frame_half(rd_frame_half_to_float((uint16_t)h)) != h)
			bad++;
	}
	CHECK(bad == 0);
}

static struct rd_lut3d lut_for(enum rd_display d)
{
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_lut3d l;
	rd_display_params_default(d, &p);
	rd_aces_init(&a, RD_SPACE_REC709, &p, NULL);
	rd_lut3d_build(&l, &a, 33, NULL);
	return l;
}

/* A flat grey field: the mean of the dithered codes is the unquantised
 * signal times the code range (the dither is unbiased), and the codes
 * spread over the two neighbours only. */
static void dither_keeps_the_mean(void)
{
	static float rgb[3 * 64 * 64];
	static unsigned char out[4 * 64 * 64];
	struct rd_lut3d l = lut_for(RD_DISPLAY_SDR_SRGB);
	float in[3] = {0.07f, 0.07f, 0.07f}, sig[3];
	for (int i = 0; i < 3 * 64 * 64; i++)
		rgb[i] = 0.07f;
	rd_lut3d_apply(&l, in, sig);
	rd_frame_encode_rows(&l, 1.0f, rgb, 64, 0, 64, 5, RD_FRAME_RGBA8, out, 4 * 64, NULL);
	double sum = 0, want = sig[1] * 255.0;
	int lo = 255, hi = 0;
	for (int i = 0; i < 64 * 64; i++) {
		sum += out[4 * i + 1];
		lo = out[4 * i + 1] < lo ? out[4 * i + 1] : lo;
		hi = out[4 * i + 1] > hi ? out[4 * i + 1] : hi;
		CHECK(out[4 * i + 3] == 255);
	}
	/* triangular noise of one step: sd <= 0.5 a pixel, so the mean of
	 * 4096 is within 4.4 * 0.5 / 64 = 0.034 (1e-5 two-sided) */
	printf("  dithered mean %.4f, signal %.4f, codes %d..%d\n", sum / 4096, want, lo, hi);
	CHECK_NEAR(sum / 4096, want, 0.035);
	CHECK(hi - lo <= 2 && lo >= (int)floor(want) - 1 && hi <= (int)ceil(want) + 1);
	/* the same seed, the same frame; another seed, another noise */
	static unsigned char again[4 * 64 * 64];
	rd_frame_encode_rows(&l, 1.0f, rgb, 64, 0, 64, 5, RD_FRAME_RGBA8, again, 4 * 64, NULL);
	CHECK(memcmp(out, again, sizeof(out)) == 0);
	rd_frame_encode_rows(&l, 1.0f, rgb, 64, 0, 64, 6, RD_FRAME_RGBA8, again, 4 * 64, NULL);
	CHECK(memcmp(out, again, sizeof(out)) != 0);
	rd_lut3d_release(&l);
}

/* RGB10A2 words hold R in bits 0-9, G 10-19, B 20-29, alpha 3; a PQ frame
 * of one bright pixel among black ones has MaxCLL that pixel's max channel
 * and FALL a 16th of it. */
static void rgb10a2_and_levels(void)
{
	struct rd_lut3d l = lut_for(RD_DISPLAY_HDR10_1000);
	float rgb[3 * 4 * 4] = {0};
	uint32_t out[16];
	struct rd_frame_levels lv = {0};
	rgb[0] = 4.0f; /* a red-ish bright pixel */
	rgb[1] = 2.0f;
	rgb[2] = 1.0f;
	rd_frame_encode_rows(&l, 1.0f, rgb, 4, 0, 4, 1, RD_FRAME_RGB10A2, out, 16, &lv);
	uint32_t w = out[0];
	int r = (int)(w & 1023), g = (int)((w >> 10) & 1023), b = (int)((w >> 20) & 1023);
	float in[3] = {4, 2, 1}, sig[3];
	rd_lut3d_apply(&l, in, sig);
	printf("  10-bit codes %d %d %d for signal %.4f %.4f %.4f; MaxCLL %.1f FALL %.2f\n", r, g, b,
	       sig[0], sig[1], sig[2], lv.max_cll, lv.fall_sum / lv.pixels);
	CHECK((w >> 30) == 3);
	CHECK(abs(r - (int)lrintf(sig[0] * 1023)) <= 1);
	CHECK(abs(g - (int)lrintf(sig[1] * 1023)) <= 1);
	CHECK(abs(b - (int)lrintf(sig[2] * 1023)) <= 1);
	CHECK(r > g && g > b);
	double want = rd_pq_decode(r / 1023.0);
	CHECK(lv.pixels == 16);
	/* the black pixels may dither to code 1: 3e-5 cd/m^2 at most */
	CHECK_NEAR(lv.max_cll, want, 1e-3 * want);
	CHECK_NEAR(lv.fall_sum / 16, want / 16, 1e-3 * want / 16 + 1e-4);
	rd_lut3d_release(&l);
}

/* scRGB halves carry the linear signal: 1.0 is 80 cd/m^2. */
static void scrgb_halves(void)
{
	struct rd_lut3d l = lut_for(RD_DISPLAY_SCRGB);
	float rgb[3] = {0.18f, 0.18f, 0.18f}, sig[3];
	uint16_t out[4];
	struct rd_frame_levels lv = {0};
	rd_frame_encode_rows(&l, 1.0f, rgb, 1, 0, 1, 1, RD_FRAME_RGBA16F, out, 8, &lv);
	rd_lut3d_apply(&l, rgb, sig);
	CHECK(out[3] == 0x3c00);
	CHECK_NEAR(rd_frame_half_to_float(out[1]), sig[1], 1e-3 * sig[1]);
	/* mid grey at 15 cd/m^2 on the 1000-nit curve: 0.1875 in scRGB
	 * (analytic; the coarse 33-point LUT here is within 5 %) */
	double din[3] = {0.18, 0.18, 0.18}, ref[3];
	rd_aces_apply(&l.aces, din, ref);
	CHECK_NEAR(ref[1] * 80, 15.0, 1e-3);
	CHECK_NEAR(sig[1], ref[1], 0.05 * ref[1]);
	CHECK_NEAR(lv.max_cll, 80 * sig[0] > 80 * sig[1] ? 80 * sig[0] : 80 * fmaxf(sig[1], sig[2]),
		   1e-3);
	rd_lut3d_release(&l);
}

/* The AVX2 path (where the CPU has it) and the scalar loop agree: codes
 * differ by at most one, and only where FMA contraction moves a value
 * across a rounding boundary (measured: none or a handful in 10^4). */
static void vector_path_matches_scalar(void)
{
	enum { WW = 203, HH = 17 }; /* not a multiple of 8: the tail is scalar */
	static float rgb[3 * WW * HH];
	static unsigned char a[4 * WW * HH], b[4 * WW * HH];
	struct rd_frame_levels la = {0}, lb = {0};
	struct rd_lut3d l = lut_for(RD_DISPLAY_HDR10_1000);
	if (!rd_frame__have_avx2()) {
		printf("  no AVX2 here: nothing to compare\n");
		rd_lut3d_release(&l);
		return;
	}
	for (int i = 0; i < 3 * WW * HH; i++)
		rgb[i] = ldexpf(1.0f, (int)((i * 2654435761u) >> 27) - 16) * (1 + (i % 7) * 0.1f);
	rgb[5] = NAN;
	rgb[7] = -3;
	for (int fmt = RD_FRAME_RGBA8; fmt <= RD_FRAME_RGB10A2; fmt++) {
		rd_frame__scalar_only = 1;
		rd_frame_encode_rows(&l, 2.0f, rgb, WW, 0, HH, 9, (enum rd_frame_format)fmt, a, 4 * WW, &la);
		rd_frame__scalar_only = 0;
		rd_frame_encode_rows(&l, 2.0f, rgb, WW, 0, HH, 9, (enum rd_frame_format)fmt, b, 4 * WW, &lb);
		int worst = 0, differ = 0;
		for (int i = 0; i < WW * HH; i++) {
			uint32_t wa, wb;
			memcpy(&wa, a + 4 * i, 4);
			memcpy(&wb, b + 4 * i, 4);
			int bits = fmt == RD_FRAME_RGBA8 ? 8 : 10;
			for (int c = 0; c < 3; c++) {
				int qa = (int)((wa >> (bits * c)) & ((1u << bits) - 1));
				int qb = (int)((wb >> (bits * c)) & ((1u << bits) - 1));
				worst = abs(qa - qb) > worst ? abs(qa - qb) : worst;
				differ += qa != qb;
			}
			CHECK((wa >> 24) == (wb >> 24) || fmt == RD_FRAME_RGB10A2);
			CHECK((wa >> 30) == (wb >> 30));
		}
		printf("  %s: AVX2 vs scalar: %d of %d codes differ, by at most %d\n",
		       rd_frame_format_name((enum rd_frame_format)fmt), differ, 3 * WW * HH, worst);
		CHECK(worst <= 1);
		CHECK(differ <= 3 * WW * HH / 100);
	}
	CHECK_NEAR(la.max_cll, lb.max_cll, 1e-3 * la.max_cll + 1e-6);
	CHECK(la.pixels == lb.pixels);
	rd_lut3d_release(&l);
}

static void format_names(void)
{
	enum rd_frame_format f;
	CHECK(rd_frame_format_parse("RGB10A2", &f) == 0 && f == RD_FRAME_RGB10A2);
	CHECK(rd_frame_format_parse("rgb9", &f) == -1);
	CHECK(strcmp(rd_frame_format_name(RD_FRAME_RGBA16F), "rgba16f") == 0);
	CHECK(rd_frame_format_bytes(RD_FRAME_RGBA16F) == 8);
}

int main(void)
{
	RUN(half_floats);
	RUN(dither_keeps_the_mean);
	RUN(rgb10a2_and_levels);
	RUN(scrgb_halves);
	RUN(vector_path_matches_scalar);
	RUN(format_names);
	TEST_MAIN_END();
}
