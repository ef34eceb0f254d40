/* Image exports shared by rayd render and the service: the PNG through a
 * display transform. session/ */
#include <math.h>
#include <string.h>

#include "color/aces.h"
#include "color/bloom.h"
#include "color/color.h"
#include "color/debugview.h"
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
	return rd_session_write_png_overlay(path, mean, w, h, display_scale, space, dsp, blue_fix,
					    NULL, 0, err);
}

enum rd_status rd_session_write_png_overlay(const char *path, const float *mean, int w, int h,
					    float display_scale, enum rd_color_space space,
					    enum rd_display dsp, double blue_fix,
					    const unsigned char *overlay, double overlay_nits,
					    struct rd_error *err)
{
	struct rd_display_params dp;
	struct rd_png_export x = {&dp, overlay, overlay_nits, NULL};
	rd_display_params_default(dsp, &dp);
	dp.exposure = display_scale;
	dp.blue_fix = blue_fix;
	return rd_session_write_png_ex(path, mean, w, h, space, &x, err);
}

enum rd_status rd_session_write_png_ex(const char *path, const float *mean, int w, int h,
				       enum rd_color_space space, const struct rd_png_export *x,
				       struct rd_error *err)
{
	const struct rd_display_params dp = *x->dp;
	const unsigned char *overlay = x->overlay;
	enum rd_display dsp = dp.display;
	size_t n = (size_t)w * (size_t)h;
	struct rd_aces aces;
	enum rd_status st;
	float *sig;
	void *px;

	if (dsp == RD_DISPLAY_SCRGB)
		return rd_error_set(err, RD_ERR_USAGE, "%s: scrgb is linear light: no PNG", path);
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
	if (overlay) {
		/* the SDR overlay composited per pixel (rd_aces_apply_overlay) */
		struct rd_aces_overlay ov;
		if ((st = rd_aces_overlay_init(&ov, x->overlay_nits, 5.0, err)))
			goto done;
		for (size_t i = 0; i < n; i++) {
			double pin[3] = {mean[3 * i], mean[3 * i + 1], mean[3 * i + 2]}, o[3];
			double ui[4];
			for (int c = 0; c < 3; c++)
				ui[c] = rd_color_srgb_decode(overlay[4 * i + (size_t)c] / 255.0f);
			ui[3] = overlay[4 * i + 3] / 255.0;
			rd_aces_apply_overlay(&aces, pin, ui, &ov, o);
			for (int c = 0; c < 3; c++)
				sig[3 * i + (size_t)c] = (float)o[c];
		}
	} else {
		st = rd_aces_image(&aces, &in, &out, err);
	}
	if (!st) {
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
			if (x->mastering)
				meta = *x->mastering;
			if ((x->mastering || !(st = rd_hdrmeta_default(prim, dp.y_max, dp.y_min, &meta, err))) &&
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
done:
	rd_free(sig);
	rd_free(px);
	return st;
}


/* --- bloom and debug views for rayd render --- */

enum rd_status rd_session_bloom(float *mean, int w, int h, float display_scale, float intensity,
				float radius, struct rd_error *err)
{
	struct rd_bloom_params p;
	struct rd_bloom_scratch sc;
	enum rd_status st;
	rd_bloom_params_default(&p);
	/* the EV100 the display scale stands for: scale = 1 / (1.2 * 2^EV) */
	p.ev100 = (float)log2(1.0 / (1.2 * (double)display_scale));
	if (!(p.ev100 > -30 && p.ev100 < 40))
		return rd_error_set(err, RD_ERR_USAGE, "bloom: exposure EV100 %.1f outside (-30, 40)",
				    p.ev100);
	p.intensity = intensity;
	if (radius > 0)
		p.radius = radius;
	if ((st = rd_bloom_scratch_init(&sc, w, h, err)))
		return st;
	struct rd_image_view v = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, mean};
	int ran = rd_bloom_apply(&p, &v, &sc, err);
	rd_bloom_scratch_release(&sc);
	return ran < 0 ? (err ? err->code : RD_ERR_INPUT) : RD_OK;
}

int rd_session_debug_view_parse(const char *s)
{
	static const char *names[] = {NULL, "luminance", "luminance-display", "gamut", "split"};
	for (int i = 1; s && i < 5; i++)
		if (strcmp(s, names[i]) == 0)
			return i;
	return -1;
}

enum rd_status rd_session_write_debug_png(const char *path, const float *mean, int w, int h,
					  float display_scale, enum rd_color_space space,
					  enum rd_display dsp, int view, struct rd_error *err)
{
	unsigned char *rgba = rd_malloc(4 * (size_t)w * (size_t)h);
	enum rd_status st;
	if (!rgba)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for the debug view");
	st = rd_session_debug_rgba(mean, w, h, display_scale, space, dsp, view, rgba, err);
	if (!st) {
		struct rd_png_hdr hdr = {0};
		struct rd_image_view out = {w, h, 4 * (size_t)w, RD_PIXEL_RGBA8, rgba};
		hdr.cicp = RD_PNG_CICP_SRGB;
		st = rd_png_write_rgba8_cicp(path, &out, &hdr, err);
	}
	rd_free(rgba);
	return st;
}

enum rd_status rd_session_debug_rgba(const float *mean, int w, int h, float display_scale,
				     enum rd_color_space space, enum rd_display dsp, int view,
				     unsigned char *rgba, struct rd_error *err)
{
	size_t n = (size_t)w * (size_t)h;
	unsigned char *rgba2 = NULL;
	float *sig = NULL;
	enum rd_status st = RD_OK;
	struct rd_image_view in = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, (void *)mean};
	struct rd_image_view out = {w, h, 4 * (size_t)w, RD_PIXEL_RGBA8, rgba};

	if (view == RD_DEBUG_LUMINANCE || view == RD_DEBUG_GAMUT) {
		if (view == RD_DEBUG_LUMINANCE) {
			/* scene luminance in cd/m^2, before exposure and tone mapping */
			struct rd_debugview_luminance_params p = {space, 1.0f, 1};
			st = rd_debugview_luminance(&p, &in, &out, err);
		} else {
			struct rd_debugview_gamut_params p = {space, display_scale, 0.0f};
			st = rd_debugview_gamut(&p, &in, &out, err);
		}
	} else {
		/* the display's light in cd/m^2 after tone mapping (luminance-
		 * display), or SDR left and this display right (split) */
		struct rd_display_params dp;
		struct rd_aces aces;
		enum rd_display shown = view == RD_DEBUG_SPLIT && !rd_display_is_ssts(dsp)
						? RD_DISPLAY_HDR10_1000 : dsp;
		sig = rd_malloc(3 * n * sizeof(float));
		rgba2 = rd_malloc(4 * n);
		if (!sig || !rgba2) {
			st = rd_error_set(err, RD_ERR_NOMEM, "out of memory for the debug view");
			goto out;
		}
		rd_display_params_default(shown, &dp);
		dp.exposure = display_scale;
		struct rd_image_view sv = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, sig};
		if ((st = rd_aces_init(&aces, space, &dp, err)) || (st = rd_aces_image(&aces, &in, &sv, err)))
			goto out;
		if (view == RD_DEBUG_LUMINANCE_DISPLAY) {
			/* signal -> display light, in the display's primaries;
			 * scRGB's signal is that light already, in linear Rec.709
			 * with 1.0 = 80 cd/m^2 (negatives: outside Rec.709) */
			int scrgb = shown == RD_DISPLAY_SCRGB;
			for (size_t i = 0; i < 3 * n; i++) {
				double s = sig[i] < 0 ? 0 : sig[i] > 1 ? 1 : sig[i];
				if (scrgb) {
					sig[i] = sig[i] > 0 ? 80.0f * sig[i] : 0.0f;
					continue;
				}
				sig[i] = (float)(rd_display_is_ssts(shown)
							 ? rd_pq_decode(s)
							 : 100.0 * (shown == RD_DISPLAY_SDR_SRGB
									    ? (s <= 0.04045 ? s / 12.92
										: pow((s + 0.055) / 1.055, 2.4))
									    : pow(s, 2.4)));
			}
			enum rd_color_space ps = shown == RD_DISPLAY_P3D65_PQ_1000 ? RD_SPACE_P3D65
						 : rd_display_is_ssts(shown) && !scrgb ? RD_SPACE_REC2020
										       : RD_SPACE_REC709;
			struct rd_debugview_luminance_params p = {ps, 1.0f, 1};
			st = rd_debugview_luminance(&p, &sv, &out, err);
		} else {
			/* the HDR half shows its PQ code values as 8-bit (flat on an
			 * SDR screen: the point is the side-by-side on one display) */
			rd_frame_quantise_rows(sig, w, 0, h, 1, 8, rgba2, 4 * (size_t)w);
			struct rd_display_params sp;
			struct rd_aces sa;
			rd_display_params_default(RD_DISPLAY_SDR_SRGB, &sp);
			sp.exposure = display_scale;
			if ((st = rd_aces_init(&sa, space, &sp, err)) || (st = rd_aces_image(&sa, &in, &sv, err)))
				goto out;
			rd_frame_quantise_rows(sig, w, 0, h, 1, 8, rgba, 4 * (size_t)w);
			struct rd_image_view hv = {w, h, 4 * (size_t)w, RD_PIXEL_RGBA8, rgba2};
			st = rd_debugview_split(&out, &hv, w / 2, &out, err);
		}
	}
out:
	rd_free(rgba2);
	rd_free(sig);
	return st;
}
