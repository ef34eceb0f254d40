/* Resolution scale: sizes, constants stay constant, linear ramps stay
 * linear away from the clamped edges, identity at scale 1. */
#include "../test.h"

#include "color/upscale.h"

static void sizes(void)
{
	CHECK(rd_upscale_size(1920, 0.5) == 960);
	CHECK(rd_upscale_size(1080, 1.0 / 3) == 360);
	CHECK(rd_upscale_size(7, 0.01) == 1);
	CHECK(rd_upscale_size(100, 1.5) == 100);
}

static void ramps_and_constants(void)
{
	enum { WI = 8, HI = 6, WO = 32, HO = 24 };
	static float in[3 * WI * HI], out[3 * WO * HO];
	for (int y = 0; y < HI; y++)
		for (int x = 0; x < WI; x++) {
			in[3 * (y * WI + x) + 0] = (float)x;       /* ramp in x */
			in[3 * (y * WI + x) + 1] = 2.0f * (float)y; /* ramp in y */
			in[3 * (y * WI + x) + 2] = 0.25f;           /* constant */
		}
	struct rd_image_view vi = {WI, HI, 3 * sizeof(float) * WI, RD_PIXEL_RGB32F, in};
	struct rd_image_view vo = {WO, HO, 3 * sizeof(float) * WO, RD_PIXEL_RGB32F, out};
	CHECK(rd_upscale_rows(&vi, &vo, 0, HO, NULL) == RD_OK);
	for (int y = 0; y < HO; y++)
		for (int x = 0; x < WO; x++) {
			const float *o = out + 3 * (y * WO + x);
			double fx = (x + 0.5) * WI / WO - 0.5, fy = (y + 0.5) * HI / HO - 0.5;
			fx = fx < 0 ? 0 : fx > WI - 1 ? WI - 1 : fx;
			fy = fy < 0 ? 0 : fy > HI - 1 ? HI - 1 : fy;
			CHECK_NEAR(o[0], fx, 1e-5);
			CHECK_NEAR(o[1], 2 * fy, 1e-5);
			CHECK(o[2] == 0.25f);
		}
	/* scale 1: the identity */
	static float same[3 * WI * HI];
	struct rd_image_view vs = {WI, HI, 3 * sizeof(float) * WI, RD_PIXEL_RGB32F, same};
	CHECK(rd_upscale_rows(&vi, &vs, 0, HI, NULL) == RD_OK);
	CHECK(memcmp(in, same, sizeof(in)) == 0);
	struct rd_image_view bad = {WI, HI, 4 * WI, RD_PIXEL_RGBA8, same};
	CHECK(rd_upscale_rows(&vi, &bad, 0, HI, NULL) == RD_ERR_INPUT);
}

int main(void)
{
	RUN(sizes);
	RUN(ramps_and_constants);
	TEST_MAIN_END();
}
