/* Sessions: the only stage that chains the others (scene → render → color →
 * encode). For now the offline driver behind `rayd render`. session/ */
#ifndef RD_SESSION_H
#define RD_SESSION_H

#include <stdint.h>

#include "color/aces.h"
#include "core/colorspace.h"
#include "core/err.h"
#include "render/render.h"

#define RD_OFFLINE_MAX_OUTS 8
/* rayd render's bounces a tick in sync mode when none is given: enough for
 * a tick to take every path of a pass to its end (a chunk stops stepping
 * once its paths have ended) */
#define RD_OFFLINE_SYNC_BOUNCES_PER_TICK 64

struct rd_offline_opts {
	const char *scene;  /* "builtin:NAME" or a JSON scene file */
	int spp;            /* target samples per pixel (0: default 64 unless time is set) */
	double time_limit;  /* seconds of rendering (0: none) */
	int width, height;  /* 0: the scene's, else 512 */
	int max_bounces;    /* RD_SCENE_UNSET: the scene's, else 8 */
	int have_max_bounces;
	int bounces_per_tick; /* 0: RD_OFFLINE_SYNC_BOUNCES_PER_TICK in sync mode, else 1 */
	enum rd_regen regen;
	uint32_t seed;
	int threads;        /* 0: all cores */
	int rr_depth;
	enum rd_sampler_kind sampler;
	enum rd_trace_mode trace_mode;
	const char *outs[RD_OFFLINE_MAX_OUTS];
	int nouts;
	int aovs;           /* EXR: add spp and variance.R/G/B */
	double exposure;    /* PNG: scale by 2^exposure */
	int display;        /* PNG: the display transform (enum rd_display; default sdr-srgb) */
	double blue_fix;    /* PNG: blue-light artifact fix strength 0..1 */
	double resolution_scale; /* render at this fraction of the output size (0.1..1) */
	float bloom;        /* PNG: bloom intensity (0: off) */
	float bloom_radius; /* fraction of the height (0: default) */
	int debug_view;     /* PNG: RD_DEBUG_* instead of the image */
	const char *overlay;  /* PNG: an RGBA8 PNG of the output size composited on top */
	double overlay_nits;  /* its white, 80..300 cd/m^2 (default 200) */
	const char *stats_path;
	int progress;       /* 0: quiet, 1: progress on stderr */
	/* issue 7: stop at a relMSE estimate (0: none), adaptively unless
	 * adaptive is 0; the light strategy (enum rd_light_strategy) */
	double target_error;
	int adaptive;       /* with target_error: 1 (default) adaptive sampling */
	int lights;
	int one_stream;     /* 1: one sample sequence per pixel (see render.h) */
	int spectral;       /* 1: the spectral reference (render/spectral.h) */
};

void rd_offline_opts_default(struct rd_offline_opts *o);

/* Renders o->scene until the spp or time target and writes every output.
 * Errors name the file and field; RD_ERR_INPUT/USAGE/IO for bad input. */
enum rd_status rd_session_offline_run(const struct rd_offline_opts *o, struct rd_error *err);

/* The PNG of a linear mean image (3 floats a pixel, rendering space
 * `space`) times display_scale through display dsp (session/export.c):
 * dithered 8-bit with a cICP for SDR, 16-bit PQ with cICP, mDCv and cLLi
 * for HDR; scRGB is refused (RD_ERR_USAGE). */
enum rd_status rd_session_write_png(const char *path, const float *mean, int w, int h,
				    float display_scale, enum rd_color_space space,
				    enum rd_display dsp, double blue_fix, struct rd_error *err);

/* The same with an SDR overlay (RGBA8 sRGB, w x h, alpha unpremultiplied)
 * composited as the published HDR post does (rd_aces_apply_overlay; UI
 * white at overlay_nits, 80..300, BlendPow 5); overlay NULL: none. */
enum rd_status rd_session_write_png_overlay(const char *path, const float *mean, int w, int h,
					    float display_scale, enum rd_color_space space,
					    enum rd_display dsp, double blue_fix,
					    const unsigned char *overlay, double overlay_nits,
					    struct rd_error *err);

/* What a PNG export takes beside the image: the display transform and its
 * settings (dp->exposure is the display scale), an optional overlay as
 * above, and ST 2086 mastering metadata for HDR (NULL: the display's
 * primaries, D65, Y_MAX and Y_MIN). */
struct rd_hdrmeta;
struct rd_png_export {
	const struct rd_display_params *dp;
	const unsigned char *overlay;
	double overlay_nits;
	const struct rd_hdrmeta *mastering;
};
enum rd_status rd_session_write_png_ex(const char *path, const float *mean, int w, int h,
				       enum rd_color_space space, const struct rd_png_export *x,
				       struct rd_error *err);

/* Bloom on a linear mean image in place (session/export.c): threshold from
 * the EV100 display_scale stands for, 1 / (1.2 * 2^EV100); intensity and
 * radius (fraction of the height, 0: default) as color/bloom.h. */
enum rd_status rd_session_bloom(float *mean, int w, int h, float display_scale, float intensity,
				float radius, struct rd_error *err);

/* Debug views written as 8-bit PNG instead of the image: scene luminance in
 * cd/m^2 (false colour, legend), the display's light after tone mapping,
 * the gamut-clip test (outside Rec.709 in cyan), SDR left / HDR right. */
enum { RD_DEBUG_NONE = 0, RD_DEBUG_LUMINANCE, RD_DEBUG_LUMINANCE_DISPLAY, RD_DEBUG_GAMUT,
       RD_DEBUG_SPLIT };
/* The view of "luminance", "luminance-display", "gamut", "split"; -1. */
int rd_session_debug_view_parse(const char *s);
enum rd_status rd_session_write_debug_png(const char *path, const float *mean, int w, int h,
					  float display_scale, enum rd_color_space space,
					  enum rd_display dsp, int view, struct rd_error *err);
/* The same debug view as an RGBA8 image (w x h, 4 bytes a pixel, sRGB) in
 * rgba: for the service's frames. */
enum rd_status rd_session_debug_rgba(const float *mean, int w, int h, float display_scale,
				     enum rd_color_space space, enum rd_display dsp, int view,
				     unsigned char *rgba, struct rd_error *err);

/* Tick timing statistics (session/stats.c). */
struct rd_tick_stats {
	double *wall_ms, *cpu_ms;
	size_t n, cap;
};
int rd_tick_stats_push(struct rd_tick_stats *t, double wall_ms, double cpu_ms);
/* Percentile p in [0, 100] of wall (which = 0) or cpu (which = 1) times. */
double rd_tick_stats_percentile(const struct rd_tick_stats *t, int which, double p);
void rd_tick_stats_release(struct rd_tick_stats *t);

/* The relMSE estimate after display transform dsp (session/stats.c): the
 * two half means of the accumulation (render/accum.h) and the full mean
 * through the ACES display transform at display_scale, then the mean over
 * pixels and channels of w (D(A) - D(B))^2 / (D(mean)^2 + 0.01), w = nA nB
 * / n^2 — the error the viewer sees, in display code values. *out is the
 * estimate. RD_ERR_NOMEM, or an error of the transform. */
enum rd_status rd_session_relmse_display(const struct rd_accum *a, float display_scale,
					 enum rd_color_space space, enum rd_display dsp,
					 double *out, struct rd_error *err);

#endif
