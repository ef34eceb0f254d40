/* Image exports shared by rayd render and the service: the PNG through a
 * display transform. session/ */
#include <string.h>

#include "color/aces.h"
#include "color/frame.h"
#include "color/hdrmeta.h"
#include "core/mem.h"
#include "encode/encode.h"
#include "session.h"

/* The PNG through the ACES display transform (analytic, double precision):
 * SDR displays as dithered 8-bit with an sRGB or BT.709 cICP, HDR ones as
 * 16-bit PQ with cICP, ST 2086 mastering (the display's primaries, D65,
 * Y_MAX / Y_MIN) and CTA-861.3 light levels of the image written. */
enum rd_status rd_session_write_png(const char *path, const float *mean, int w, int h,
				    float display_scale, enum rd_color_space space,
				    enum rd_display dsp, double blue_fix, struct rd_error *err)
{
	size_t n = (size_t)w * (size_t)h;
	struct rd_display_params dp;
	struct rd_aces aces;
	enum rd_status st;
	float *sig;
	void *px;

	if (dsp == RD_DISPLAY_SCRGB)
		return rd_error_set(err, RD_ERR_USAGE, "%s: scrgb is linear light: no PNG", path);
	rd_display_params_default(dsp, &dp);
	dp.exposure = display_scale;
	dp.blue_fix = blue_fix;
	if ((st = rd_aces_init(&aces, space, &dp, err)))
		return st;
	sig = rd_malloc(3 * n * sizeof(float));
	px = rd_malloc(6 * n);
	if (!sig || !px) {
		rd_free(sig);
		rd_free(px);
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for the PNG");
	}
	struct rd_image_view in = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, (void *)mean};
	struct rd_image_view out = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, sig};
	if (!(st = rd_aces_image(&aces, &in, &out, err))) {
		if (!rd_display_is_ssts(dsp)) {
			struct rd_png_hdr hdr = {0};
			hdr.cicp = dsp == RD_DISPLAY_SDR_SRGB ? RD_PNG_CICP_SRGB
							      : (struct rd_png_cicp){1, 1, 0, 1};
			rd_frame_quantise_rows(sig, w, 0, h, 1, 8, px, 4 * (size_t)w);
			struct rd_image_view v = {w, h, 4 * (size_t)w, RD_PIXEL_RGBA8, px};
			st = rd_png_write_rgba8_cicp(path, &v, &hdr, err);
		} else {
			struct rd_hdrmeta meta;
			struct rd_hdrmeta_light light;
			struct rd_hdrmeta_png units;
			struct rd_png_hdr hdr = {0};
			enum rd_color_space prim = dsp == RD_DISPLAY_P3D65_PQ_1000 ? RD_SPACE_P3D65
										  : RD_SPACE_REC2020;
			if (!(st = rd_hdrmeta_default(prim, dp.y_max, dp.y_min, &meta, err)) &&
			    !(st = rd_hdrmeta_frame_light_pq(&out, &light, err))) {
				meta.max_cll = light.max_cll;
				meta.max_fall = light.fall;
				rd_hdrmeta_to_png(&meta, &units);
				/* H.273: primaries 9 BT.2020, 12 P3-D65; transfer 16 PQ */
				hdr.cicp = (struct rd_png_cicp){prim == RD_SPACE_P3D65 ? 12 : 9, 16, 0, 1};
				hdr.has_mdcv = 1;
				memcpy(hdr.mdcv_xy, units.xy, sizeof(hdr.mdcv_xy));
				hdr.mdcv_max_lum = units.max_lum;
				hdr.mdcv_min_lum = units.min_lum;
				hdr.has_clli = 1;
				hdr.max_cll = units.max_cll;
				hdr.max_fall = units.max_fall;
				rd_frame_quantise_rows(sig, w, 0, h, 1, 16, px, 6 * (size_t)w);
				st = rd_png_write_rgb16(path, w, h, px, &hdr, err);
			}
		}
	}
	rd_free(sig);
	rd_free(px);
	return st;
}

