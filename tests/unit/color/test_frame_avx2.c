/* The frame encoder's AVX2 path against the scalar loop and the LUT's
 * float lookup: its fixed-point signal, the scRGB halves, light levels,
 * NaN / infinite / negative inputs, row ranges and strides, light levels of
 * wide rows. */
#include "../test.h"

#include "color/frame.h"
#include "color/frame_int.h"

enum { WW = 203, HH = 17 }; /* not a multiple of 8: each row's tail is scalar */

static struct rd_lut3d lut_for(enum rd_display d, int n)
{
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_lut3d l;
	rd_display_params_default(d, &p);
	rd_aces_init(&a, RD_SPACE_REC709, &p, NULL);
	rd_lut3d_build(&l, &a, n, NULL);
	return l;
}

static float unit(uint32_t h)
{
	h ^= h >> 16;
	h *= 0x7feb352du;
	h ^= h >> 15;
	h *= 0x846ca68bu;
	h ^= h >> 16;
	return (float)(h >> 8) * (1.0f / 16777216);
}

/* Pixels of intensity log-uniform over 2^-16 .. 2^14 (mid grey 0.18 in
 * the middle, the LUT's ends beyond), channels within 3 stops of each
 * other (saturated colours too); a few special values. */
static void fill(float *rgb, size_t count)
{
	for (size_t i = 0; i < count; i += 3) {
		float base = exp2f(-16.0f + 30.0f * unit((uint32_t)i));
		for (size_t c = 0; c < 3 && i + c < count; c++)
			rgb[i + c] = base * exp2f(-3.0f * unit((uint32_t)(i + c) * 7919u + 1));
	}
	/* pixels 1..4: NaN and negatives count as 0, infinities as the top */
	static const float special[12] = {NAN, -3, -0.0f, INFINITY, -INFINITY, -NAN,
					  0x1p-140f /* subnormal */, 0, NAN, INFINITY, INFINITY, 1e30f};
	for (int i = 0; i < 12 && 3 + (size_t)i < count; i++)
		rgb[3 + i] = special[i];
}

static int avx2_here(void)
{
	if (!rd_frame__have_avx2())
		printf("  no AVX2 here: nothing to compare\n");
	return rd_frame__have_avx2();
}

/* The signal the vector path quantises is the float LUT's within the 16-bit
 * nodes' rounding (half a step, 7.6e-6) and the 14-bit weights. */
static void signal_matches_float_lut(void)
{
	static float rgb[3 * WW * HH], sig[3 * WW * HH];
	static const enum rd_display ds[] = {RD_DISPLAY_SDR_SRGB, RD_DISPLAY_HDR10_1000};
	if (!avx2_here())
		return;
	fill(rgb, 3 * WW * HH);
	for (size_t k = 0; k < 2; k++) {
		struct rd_lut3d l = lut_for(ds[k], 65);
		int done = rd_frame__signal_avx2(&l, 1.5f, rgb, WW, 0, HH, sig);
		CHECK(done == WW - WW % 8);
		double worst = 0;
		for (int y = 0; y < HH; y++)
			for (int x = 0; x < done; x++) {
				size_t i = 3 * ((size_t)y * WW + (size_t)x);
				float in[3], ref[3];
				for (int c = 0; c < 3; c++) {
					float v = rgb[i + c] * 1.5f;
					in[c] = v > 0 ? v : 0;
				}
				rd_lut3d_apply(&l, in, ref);
				for (int c = 0; c < 3; c++) {
					double e = fabs((double)sig[i + c] - ref[c]);
					worst = e > worst ? e : worst;
				}
			}
		printf("  %s: AVX2 signal vs float LUT: worst %.2e\n", rd_display_name(ds[k]), worst);
		/* measured 9.7e-6 (SDR), 8.3e-6 (PQ); a wrong corner or weight
		 * gives 1e-2 and more */
		CHECK(worst < 4e-5);
		rd_lut3d_release(&l);
	}
}

/* Same codes (but for FMA rounding at a boundary) and the same light
 * levels from both paths, NaN, infinities and negatives included. */
static void codes_and_levels_match_scalar(void)
{
	static float rgb[3 * WW * HH];
	static uint32_t a[WW * HH], b[WW * HH];
	static const struct {
		enum rd_display d;
		enum rd_frame_format f;
	} cases[] = {{RD_DISPLAY_SDR_SRGB, RD_FRAME_RGBA8},
		     {RD_DISPLAY_SDR_REC709, RD_FRAME_RGBA8},
		     {RD_DISPLAY_HDR10_1000, RD_FRAME_RGB10A2},
		     {RD_DISPLAY_HDR10_1000, RD_FRAME_RGBA8}};
	if (!avx2_here())
		return;
	fill(rgb, 3 * WW * HH);
	for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
		struct rd_lut3d l = lut_for(cases[k].d, 65);
		struct rd_frame_levels la = {0}, lb = {0};
		int bits = cases[k].f == RD_FRAME_RGBA8 ? 8 : 10;
		rd_frame__scalar_only = 1;
		rd_frame_encode_rows(&l, 1.0f, rgb, WW, 0, HH, 3, cases[k].f, a, 4 * WW, &la);
		rd_frame__scalar_only = 0;
		rd_frame_encode_rows(&l, 1.0f, rgb, WW, 0, HH, 3, cases[k].f, b, 4 * WW, &lb);
		int differ = 0, worst = 0;
		for (int i = 0; i < WW * HH; i++) {
			for (int c = 0; c < 3; c++) {
				int qa = (int)((a[i] >> (bits * c)) & ((1u << bits) - 1));
				int qb = (int)((b[i] >> (bits * c)) & ((1u << bits) - 1));
				differ += qa != qb;
				worst = abs(qa - qb) > worst ? abs(qa - qb) : worst;
			}
			CHECK((a[i] >> (3 * bits)) == (b[i] >> (3 * bits))); /* alpha */
		}
		/* the special values: the same codes exactly */
		for (int i = 1; i <= 4; i++)
			CHECK(a[i] == b[i]);
		printf("  %s %s: %d of %d codes differ (by %d); MaxCLL %.4g / %.4g, FALL %.6g / %.6g\n",
		       rd_display_name(cases[k].d), rd_frame_format_name(cases[k].f), differ,
		       3 * WW * HH, worst, la.max_cll, lb.max_cll, la.fall_sum / la.pixels,
		       lb.fall_sum / lb.pixels);
		CHECK(worst <= 1);
		CHECK(differ <= 3 * WW * HH / 100);
		CHECK(la.pixels == lb.pixels && la.pixels == WW * HH);
		CHECK_NEAR(la.max_cll, lb.max_cll, 1e-6 * la.max_cll);
		/* a code one off moves its pixel's level by a step's light */
		CHECK_NEAR(la.fall_sum, lb.fall_sum, 2e-3 * la.fall_sum);
		rd_lut3d_release(&l);
	}
}

/* scRGB halves: the vector path's within a half's rounding (and the 14-bit
 * weights) of the scalar loop's; alpha 1; the same levels. */
static void scrgb_matches_scalar(void)
{
	static float rgb[3 * WW * HH];
	static uint16_t a[4 * WW * HH], b[4 * WW * HH];
	struct rd_lut3d l = lut_for(RD_DISPLAY_SCRGB, 65);
	struct rd_frame_levels la = {0}, lb = {0};
	if (!avx2_here()) {
		rd_lut3d_release(&l);
		return;
	}
	fill(rgb, 3 * WW * HH);
	rd_frame__scalar_only = 1;
	rd_frame_encode_rows(&l, 1.0f, rgb, WW, 0, HH, 3, RD_FRAME_RGBA16F, a, 8 * WW, &la);
	rd_frame__scalar_only = 0;
	rd_frame_encode_rows(&l, 1.0f, rgb, WW, 0, HH, 3, RD_FRAME_RGBA16F, b, 8 * WW, &lb);
	double worst = 0;
	int exact = 0;
	for (int i = 0; i < WW * HH; i++) {
		for (int c = 0; c < 3; c++) {
			float fa = rd_frame_half_to_float(a[4 * i + c]), fb = rd_frame_half_to_float(b[4 * i + c]);
			double e = fabs((double)fa - fb) / (fabs((double)fa) + 1e-4);
			worst = e > worst ? e : worst;
			exact += a[4 * i + c] == b[4 * i + c];
		}
		CHECK(b[4 * i + 3] == 0x3c00);
	}
	printf("  scRGB: %d of %d halves equal, worst relative difference %.2e; MaxCLL %.5g / %.5g\n",
	       exact, 3 * WW * HH, worst, la.max_cll, lb.max_cll);
	CHECK(worst < 2e-3); /* a half's step is 9.8e-4 of its value */
	CHECK(exact > 3 * WW * HH * 9 / 10);
	CHECK_NEAR(la.max_cll, lb.max_cll, 1e-3 * la.max_cll);
	CHECK_NEAR(la.fall_sum, lb.fall_sum, 1e-3 * la.fall_sum);
	CHECK(la.pixels == lb.pixels);
	rd_lut3d_release(&l);
}

/* Rows [y0, y1) of a padded buffer: nothing before, after or between the
 * rows is written, and the rows equal those of a whole-frame encode. */
static void rows_and_strides(void)
{
	enum { STRIDE = 4 * WW + 12 };
	static float rgb[3 * WW * HH];
	static unsigned char whole[STRIDE * HH], part[STRIDE * HH];
	struct rd_lut3d l = lut_for(RD_DISPLAY_SDR_SRGB, 33);
	fill(rgb, 3 * WW * HH);
	memset(whole, 0xab, sizeof(whole));
	memset(part, 0xab, sizeof(part));
	rd_frame_encode_rows(&l, 1.0f, rgb, WW, 0, HH, 4, RD_FRAME_RGBA8, whole, STRIDE, NULL);
	rd_frame_encode_rows(&l, 1.0f, rgb, WW, 5, 9, 4, RD_FRAME_RGBA8, part, STRIDE, NULL);
	for (int y = 0; y < HH; y++)
		for (int i = 0; i < STRIDE; i++) {
			size_t o = (size_t)y * STRIDE + (size_t)i;
			if (y >= 5 && y < 9 && i < 4 * WW)
				CHECK(part[o] == whole[o]);
			else
				CHECK(part[o] == 0xab);
			if (i >= 4 * WW)
				CHECK(whole[o] == 0xab);
		}
	rd_lut3d_release(&l);
}

/* Light levels of rows wider than the vector path's buffer of largest
 * codes (256 pixels, summed when full and at a row's end): FALL is the sum
 * over the encoded frame of the light of each pixel's largest code (the
 * LUT's table), whatever the width, so a group left out or counted twice
 * shows; MaxCLL is the light of the largest code. */
static void levels_of_wide_rows(void)
{
	enum { ROWS = 3, MAXW = 2056 };
	static const int widths[] = {8, 256, 264, 520, 1920, 2053};
	static float rgb[3 * MAXW * ROWS];
	static uint32_t out[MAXW * ROWS];
	static const struct {
		enum rd_display d;
		enum rd_frame_format f;
	} cases[] = {{RD_DISPLAY_SDR_SRGB, RD_FRAME_RGBA8}, {RD_DISPLAY_HDR10_1000, RD_FRAME_RGB10A2}};
	if (!avx2_here())
		return;
	fill(rgb, 3 * MAXW * ROWS);
	for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
		struct rd_lut3d l = lut_for(cases[k].d, 65); /* node16: the vector path */
		int bits = cases[k].f == RD_FRAME_RGBA8 ? 8 : 10;
		const float *nits = l.nits + (bits == 8 ? 0 : 256);
		for (size_t wi = 0; wi < sizeof(widths) / sizeof(widths[0]); wi++) {
			int w = widths[wi];
			struct rd_frame_levels lv = {0};
			rd_frame_encode_rows(&l, 1.0f, rgb, w, 0, ROWS, 3, cases[k].f, out, 4 * (size_t)w, &lv);
			double want = 0, cll = 0;
			for (int i = 0; i < w * ROWS; i++) {
				uint32_t m = 0;
				for (int c = 0; c < 3; c++) {
					uint32_t q = (out[i] >> (bits * c)) & ((1u << bits) - 1);
					m = q > m ? q : m;
				}
				want += nits[m];
				cll = nits[m] > cll ? nits[m] : cll;
			}
			CHECK(lv.pixels == (uint64_t)w * ROWS);
			CHECK_NEAR(lv.fall_sum, want, 1e-5 * want);
			CHECK(lv.max_cll == cll);
		}
		rd_lut3d_release(&l);
	}
}

int main(void)
{
	RUN(signal_matches_float_lut);
	RUN(codes_and_levels_match_scalar);
	RUN(scrgb_matches_scalar);
	RUN(rows_and_strides);
	RUN(levels_of_wide_rows);
	TEST_MAIN_END();
}
