/* The sRGB curve against IEC 61966-2-1 values, and 8-bit conversion. */
#include "../test.h"

#include "color/color.h"

static void srgb_curve_known_values(void)
{
	CHECK_NEAR(rd_color_srgb_encode(0.0f), 0.0, 0);
	CHECK_NEAR(rd_color_srgb_encode(1.0f), 1.0, 0);
	/* linear segment: 12.92 x */
	CHECK_NEAR(rd_color_srgb_encode(0.002f), 0.02584, 1e-7);
	/* 18 % grey encodes to 0.46136 (1.055 * 0.18^(1/2.4) - 0.055) */
	CHECK_NEAR(rd_color_srgb_encode(0.18f), 0.461356, 2e-6);
	CHECK_NEAR(rd_color_srgb_encode(0.5f), 0.735357, 2e-6);
	/* continuity at the break point */
	CHECK_NEAR(rd_color_srgb_encode(0.0031308f), 0.04045, 2e-6);
	CHECK_NEAR(rd_color_srgb_encode(-1.0f), 0.0, 0);
	CHECK_NEAR(rd_color_srgb_encode(NAN), 0.0, 0);
	CHECK_NEAR(rd_color_srgb_encode(7.0f), 1.0, 0);
	for (int i = 0; i <= 100; i++) {
		float x = (float)i / 100.0f;
		CHECK_NEAR(rd_color_srgb_decode(rd_color_srgb_encode(x)), x, 2e-6);
	}
}

static void linear_to_srgb8_rounds_and_clamps(void)
{
	float lin[2][3 * 3] = {{0.0f, 0.18f, 1.0f, 2.0f, -1.0f, 0.5f, NAN, 0.002f, 1e-9f}};
	unsigned char out[2][16];
	struct rd_image_view in = {3, 1, sizeof(lin[0]), RD_PIXEL_RGB32F, lin};
	struct rd_image_view o = {3, 1, sizeof(out[0]), RD_PIXEL_RGBA8, out};
	rd_color_linear_to_srgb8(&in, 1.0f, &o);
	CHECK(out[0][0] == 0 && out[0][1] == 118 && out[0][2] == 255 && out[0][3] == 255);
	CHECK(out[0][4] == 255 && out[0][5] == 0 && out[0][6] == 188);
	CHECK(out[0][8] == 0 && out[0][9] == 7 && out[0][10] == 0);
	/* exposure scale */
	rd_color_linear_to_srgb8(&in, 0.5f, &o);
	CHECK(out[0][2] == 188);
}

int main(void)
{
	RUN(srgb_curve_known_values);
	RUN(linear_to_srgb8_rounds_and_clamps);
	TEST_MAIN_END();
}
