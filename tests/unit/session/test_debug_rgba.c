/* The service's debug views (rd_session_debug_rgba). */
#include "../test.h"

#include "session/session.h"

/* luminance-display shows the display's light. scRGB is the hdr10-1000
 * output's light in linear Rec.709 (1.0 = 80 cd/m^2), so a grey's band
 * must be the one hdr10-1000 gives (luminance does not depend on the
 * primaries); reading scRGB's linear values as PQ code values, as the
 * view once did, put 4 cd/m^2 of scene light at a fraction of a cd/m^2. */
static void scrgb_luminance_display_is_hdr10_light(void)
{
	enum { W = 64, H = 48, NL = 5 };
	static float img[3 * W * H];
	static unsigned char a[4 * W * H], b[4 * W * H];
	const float levels[NL] = {0.05f, 0.7f, 4.0f, 40.0f, 400.0f};
	unsigned char seen[NL][3];
	for (int l = 0; l < NL; l++) {
		for (size_t i = 0; i < 3 * W * H; i++)
			img[i] = levels[l];
		struct rd_error err = {0};
		CHECK(rd_session_debug_rgba(img, W, H, 1.0f, RD_SPACE_REC709, RD_DISPLAY_HDR10_1000,
					    RD_DEBUG_LUMINANCE_DISPLAY, a, &err) == RD_OK);
		CHECK(rd_session_debug_rgba(img, W, H, 1.0f, RD_SPACE_REC709, RD_DISPLAY_SCRGB,
					    RD_DEBUG_LUMINANCE_DISPLAY, b, &err) == RD_OK);
		/* the image's centre, away from the legend */
		size_t c = 4 * ((size_t)(H / 2) * W + W / 2);
		if (memcmp(a + c, b + c, 3) != 0) {
			printf("  %g cd/m^2: hdr10-1000 %d %d %d, scrgb %d %d %d\n", levels[l], a[c],
			       a[c + 1], a[c + 2], b[c], b[c + 1], b[c + 2]);
			CHECK(0);
		}
		memcpy(seen[l], a + c, 3);
	}
	/* the view is not flat: the five levels, a decade or so apart, show at
	 * least three bands */
	int distinct = 0;
	for (int l = 0; l < NL; l++) {
		int dup = 0;
		for (int k = 0; k < l; k++)
			dup |= memcmp(seen[k], seen[l], 3) == 0;
		distinct += !dup;
	}
	CHECK(distinct >= 3);
}

int main(void)
{
	RUN(scrgb_luminance_display_is_hdr10_light);
	TEST_MAIN_END();
}
