/* The SDR overlay over HDR output: the published post's two claims (no
 * bleed-through of a bright background once the UI is more than half
 * opaque; no brightening when Y_MAX is below the UI level), the limits
 * (alpha 0 is the plain transform, alpha 1 is the UI at its brightness),
 * black (the UI's own light over a black background, nothing of Y_MIN at
 * any HDR preset) and the SDR blend. */
#include "../test.h"

#include "color/aces.h"
#include "core/colorspace.h"

static struct rd_aces hdr(double y_max)
{
	struct rd_display_params p;
	struct rd_aces a;
	rd_display_params_default(RD_DISPLAY_HDR10_1000, &p);
	p.y_max = y_max;
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, NULL) == RD_OK);
	return a;
}

static double max_nits(const double sig[3])
{
	double m = 0;
	for (int c = 0; c < 3; c++)
		m = fmax(m, rd_pq_decode(sig[c]));
	return m;
}

/* A 1000-nit white background (scene value 1e4: past the curve's top)
 * under black UI: at alpha > 0.5 what shows of it stays below the UI's own
 * brightness (80 cd/m^2) — without moving Y_MAX it would be (1 - alpha)
 * 1000, 400 cd/m^2 at alpha 0.6. */
static void no_bleed_through(void)
{
	struct rd_aces a = hdr(1000);
	struct rd_aces_overlay o;
	double bg[3] = {1e4, 1e4, 1e4}, plain[3];
	CHECK(rd_aces_overlay_init(&o, 80, 5, NULL) == RD_OK);
	rd_aces_apply(&a, bg, plain);
	printf("  background alone: %.1f cd/m^2\n", max_nits(plain));
	CHECK(max_nits(plain) > 900);
	for (double alpha = 0.51; alpha <= 1.0001; alpha += 0.07) {
		double ui[4] = {0, 0, 0, alpha}, out[3];
		rd_aces_apply_overlay(&a, bg, ui, &o, out);
		double n = max_nits(out);
		printf("  alpha %.2f: %.1f cd/m^2 (Y_MAX' %.1f)\n", alpha, n,
		       rd_aces_overlay_y_max(1000, 80, alpha, 5));
		CHECK(n < 80);
	}
	/* white UI at alpha 1 is the UI brightness; alpha 0 the plain image */
	double white[4] = {1, 1, 1, 1}, out[3], none[4] = {1, 1, 1, 0};
	rd_aces_apply_overlay(&a, bg, white, &o, out);
	CHECK_NEAR(max_nits(out), 80, 1.0); /* Rec.709 white in AP1, limited: within 1 % */
	rd_aces_apply_overlay(&a, bg, none, &o, out);
	CHECK(out[0] == plain[0] && out[1] == plain[1] && out[2] == plain[2]);
}

/* Y_MAX 48 (a dim debug view) under a 300-nit UI: black UI at any alpha
 * brightens no pixel by more than 1 % over the background alone (the
 * inverted power still lifts Y_MAX' a little above Y_MAX for small alpha:
 * at most (1 - a)(300 - 252 (1 - a)^0.2) / 48, 1.0057 at a = 0.05). The
 * post's artifact, Y_MAX pulled up toward the UI level, comes with the
 * power not inverted: several times brighter, which the test shows too. */
static void no_brightening_below_ui_level(void)
{
	struct rd_aces a = hdr(48);
	struct rd_aces_overlay o;
	CHECK(rd_aces_overlay_init(&o, 300, 5, NULL) == RD_OK);
	double worst = 0, worst_bad = 0;
	for (double bgv = 0.01; bgv < 1e5; bgv *= 3) {
		double bg[3] = {bgv, bgv * 0.7, bgv * 0.4}, plain[3];
		rd_aces_apply(&a, bg, plain);
		if (!(max_nits(plain) > 1e-3))
			continue;
		for (double alpha = 0.05; alpha < 1.0; alpha += 0.1) {
			double ui[4] = {0, 0, 0, alpha}, out[3];
			rd_aces_apply_overlay(&a, bg, ui, &o, out);
			worst = fmax(worst, max_nits(out) / max_nits(plain));
			/* the uninverted form: Y_MAX' = 300 - 252 (1 - alpha)^5 */
			double y_bad = 300 + (48 - 300) * pow(1 - alpha, 5);
			worst_bad = fmax(worst_bad, (1 - alpha) * y_bad / 48);
		}
	}
	printf("  brightest ratio to the background alone: %.4f (uninverted power: %.2f)\n", worst,
	       worst_bad);
	CHECK(worst <= 1.01);
	CHECK(worst_bad > 2);
}

/* Over a black background, at every HDR preset and scRGB, with Y_MIN at
 * its default (0.0001) and at its largest (0.02): a pixel is exactly the
 * UI's own light, alpha Y_MAX'(alpha) times its linear Rec.709 colour
 * expressed in the display's primaries, and a black UI is 0 cd/m^2.
 * Stretch black (every HDR preset) maps the tone scale's black to 0 cd/m^2
 * whatever Y_MIN is, so no Y_MIN is added; the post's "Y_MIN as a value in
 * XYZ" (linCV (Y_MAX' - Y_MIN) + Y_MIN) would make the black UI 0.02
 * cd/m^2 and lift every colour by it. */
static void black_background_is_the_ui_light(void)
{
	static const enum rd_display hdr_displays[] = {RD_DISPLAY_HDR10_1000, RD_DISPLAY_HDR10_2000,
						       RD_DISPLAY_HDR10_4000, RD_DISPLAY_P3D65_PQ_1000,
						       RD_DISPLAY_SCRGB};
	/* linear Rec.709 UI colours and alphas, inside every display's gamut
	 * and below its white (linCV < 1: no limiting clamp) */
	static const double uis[][4] = {{0, 0, 0, 1},     {0, 0, 0, 0.5},   {1, 1, 1, 0.5},
					{0.5, 0.2, 0.1, 1}, {0.5, 0.2, 0.1, 0.3}, {0.05, 0.6, 0.9, 0.8}};
	const double ui_nits = 200, y_mins[2] = {0.0001, 0.02};
	struct rd_aces_overlay o;
	double worst = 0;
	CHECK(rd_aces_overlay_init(&o, ui_nits, 5, NULL) == RD_OK);
	for (size_t d = 0; d < sizeof(hdr_displays) / sizeof(hdr_displays[0]); d++) {
		enum rd_display disp = hdr_displays[d];
		enum rd_color_space prim = disp == RD_DISPLAY_P3D65_PQ_1000 ? RD_SPACE_P3D65
					   : disp == RD_DISPLAY_SCRGB      ? RD_SPACE_REC709
									   : RD_SPACE_REC2020;
		double m[3][3];
		CHECK(rd_color_matrix(rd_color_space_primaries(RD_SPACE_REC709),
				      rd_color_space_primaries(prim), m) == 0);
		for (int k = 0; k < 2; k++) {
			struct rd_display_params p;
			struct rd_aces a;
			rd_display_params_default(disp, &p);
			p.y_min = y_mins[k];
			CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, NULL) == RD_OK);
			CHECK(rd_display_is_ssts(disp));
			for (size_t u = 0; u < sizeof(uis) / sizeof(uis[0]); u++) {
				double bg[3] = {0, 0, 0}, out[3];
				const double *ui = uis[u];
				double y = rd_aces_overlay_y_max(p.y_max, ui_nits, ui[3], 5);
				rd_aces_apply_overlay(&a, bg, ui, &o, out);
				for (int c = 0; c < 3; c++) {
					double want = ui[3] * y *
						      (m[c][0] * ui[0] + m[c][1] * ui[1] + m[c][2] * ui[2]);
					double got = disp == RD_DISPLAY_SCRGB ? 80 * out[c]
									      : rd_pq_decode(out[c]);
					if (ui[0] == 0 && ui[1] == 0 && ui[2] == 0) {
						/* black: 0 cd/m^2 (an offset of Y_MIN would be
						 * 1e-4 or 0.02); where the background shows
						 * (alpha < 1) its black is 10^log10(Y_MIN) - Y_MIN
						 * of the normalised step, rounding: < 1e-15 */
						CHECK(fabs(got) <= 1e-15);
						if (ui[3] == 1)
							CHECK(out[c] == (disp == RD_DISPLAY_SCRGB ? 0 : rd_pq_encode(0)));
						continue;
					}
					/* the UI's matrices are rounded to float: 1e-6 */
					worst = fmax(worst, fabs(got - want) / want);
					CHECK_NEAR(got, want, 1e-6 * want + 1e-9);
				}
			}
		}
	}
	printf("  largest relative difference from alpha Y_MAX' M ui: %.2e\n", worst);
}

static void sdr_blend_and_limits(void)
{
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_aces_overlay o;
	rd_display_params_default(RD_DISPLAY_SDR_SRGB, &p);
	CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, NULL) == RD_OK);
	CHECK(rd_aces_overlay_init(&o, 80, 5, NULL) == RD_OK);
	double bg[3] = {0.18, 0.18, 0.18}, plain[3], out[3];
	double ui[4] = {1, 0, 0, 0.5}; /* half-opaque red */
	rd_aces_apply(&a, bg, plain);
	rd_aces_apply_overlay(&a, bg, ui, &o, out);
	CHECK_NEAR(out[0], 0.5 * plain[0] + 0.5, 1e-9);
	CHECK_NEAR(out[1], 0.5 * plain[1], 1e-9);
	CHECK(rd_aces_overlay_init(&o, 50, 5, NULL) == RD_ERR_INPUT);
	CHECK(rd_aces_overlay_init(&o, 100, 0.5, NULL) == RD_ERR_INPUT);
	CHECK_NEAR(rd_aces_overlay_y_max(1000, 80, 0, 5), 1000, 1e-9);
	CHECK_NEAR(rd_aces_overlay_y_max(1000, 80, 1, 5), 80, 1e-9);
	CHECK_NEAR(rd_aces_overlay_y_max(1000, 80, 0.5, 5), 80 + 920 / 32.0, 1e-9);
	/* below the UI level the power is 1/5: Y_MAX' = 300 - 252 0.5^0.2 */
	CHECK_NEAR(rd_aces_overlay_y_max(48, 300, 0.5, 5), 300 - 252 * pow(0.5, 0.2), 1e-9);
	CHECK_NEAR(rd_aces_overlay_y_max(48, 300, 1, 5), 300, 1e-9);
}

int main(void)
{
	RUN(no_bleed_through);
	RUN(no_brightening_below_ui_level);
	RUN(black_background_is_the_ui_light);
	RUN(sdr_blend_and_limits);
	TEST_MAIN_END();
}
