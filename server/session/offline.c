/* The offline driver behind `rayd render`: load the scene, build the BVH,
 * tick the renderer to the spp or time target with a progress line, then
 * hand the accumulation to color/ and encode/. session/ */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "color/aces.h"
#include "color/frame.h"
#include "color/hdrmeta.h"
#include "color/upscale.h"
#include "core/mem.h"
#include "core/pool.h"
#include "core/time.h"
#include "encode/encode.h"
#include "render/spectral.h"
#include "scene/accel.h"
#include "scene/features.h"
#include "scene/scene.h"
#include "session.h"

void rd_offline_opts_default(struct rd_offline_opts *o)
{
	memset(o, 0, sizeof(*o));
	o->max_bounces = RD_SCENE_UNSET;
	o->bounces_per_tick = 0; /* auto: a whole pass a tick in sync mode */
	o->regen = RD_REGEN_SYNC;
	o->seed = 1;
	o->resolution_scale = 1.0;
	o->overlay_nits = 200.0;
	o->rr_depth = 3;
	o->sampler = RD_SAMPLER_SOBOL;
	o->trace_mode = RD_TRACE_PACKET8;
	o->adaptive = 1;
	o->lights = RD_LIGHTS_MIS;
}

static const char *extension(const char *path)
{
	const char *dot = strrchr(path, '.');
	return dot ? dot + 1 : "";
}

/* --- progress on stderr --- */

struct progress {
	int on, tty;
	double t0, last;
};

static void progress_show(struct progress *pg, double frac, double spp_mean, double rays_per_s,
			  double elapsed, int final)
{
	double now = rd_time_now(), eta;
	char bar[41];

	if (!pg->on || (!final && now - pg->last < (pg->tty ? 0.1 : 1.0)))
		return;
	pg->last = now;
	if (frac > 1)
		frac = 1;
	eta = frac > 1e-6 ? elapsed * (1 - frac) / frac : 0;
	if (pg->tty) {
		int fill = (int)(frac * 40 + 0.5);
		for (int k = 0; k < 40; k++)
			bar[k] = k < fill ? '#' : '.';
		bar[40] = '\0';
		fprintf(stderr, "\r[%s] %3.0f%%  %.1f spp  %.2f Mrays/s  ETA %.1fs ", bar,
			100 * frac, spp_mean, rays_per_s * 1e-6, eta);
		if (final)
			fputc('\n', stderr);
	} else {
		fprintf(stderr, "rayd: %3.0f%%  %.1f spp  %.2f Mrays/s  %.1fs elapsed  ETA %.1fs\n",
			100 * frac, spp_mean, rays_per_s * 1e-6, elapsed, eta);
	}
	fflush(stderr);
}

/* --- outputs --- */

/* The render receipt an EXR header carries (JSON in "rayd.receipt"):
 * enough to say what produced the pixels and how accurate they are. */
static enum rd_status write_outputs(const struct rd_offline_opts *o, const struct rd_accum *acc,
				    float display_scale, enum rd_color_space space,
				    const char *receipt, int out_w, int out_h, struct rd_error *err);

/* --spectral: the reference tracer to spp samples a pixel (or the time
 * limit), a pass at a time, then the same outputs; --stats gets what the
 * spectral renderer counts. */
static enum rd_status run_spectral(const struct rd_offline_opts *o, const struct rd_scene *scene,
				   struct rd_accel *accel, struct rd_pool *pool,
				   const struct rd_render_settings *set, int spp, int out_w,
				   int out_h, struct rd_error *err)
{
	struct rd_spectral_settings ss;
	struct rd_spectral *sp = NULL;
	enum rd_status st;
	char receipt[1024];
	if (o->target_error > 0 || o->aovs)
		return rd_error_set(err, RD_ERR_USAGE, "--spectral takes --spp or --time, without "
				    "--target-error or --aovs");
	rd_spectral_settings_default(&ss);
	ss.width = set->width;
	ss.height = set->height;
	ss.max_bounces = set->max_bounces;
	ss.rr_depth = set->rr_depth;
	ss.seed = set->seed;
	if ((st = rd_spectral_create(&sp, scene, accel, &ss, err)))
		return st;
	double t0 = rd_time_now(), seconds;
	for (int k = 0; spp > 0 ? k < spp : rd_time_now() - t0 < o->time_limit; k++) {
		if (o->time_limit > 0 && rd_time_now() - t0 >= o->time_limit)
			break;
		rd_spectral_render(sp, pool, 1);
	}
	seconds = rd_time_now() - t0;
	double worst = 0;
	int poor = rd_spectral_poor_fits(sp, &worst);
	snprintf(receipt, sizeof(receipt),
		 "{\"software\": \"rayd " RD_VERSION "\", \"mode\": \"spectral\", "
		 "\"scene_hash\": \"%016llx\", \"spp\": %llu, \"seed\": %u, \"seconds\": %.3f, "
		 "\"rendering_space\": \"%s\", \"poor_fits\": %d, \"worst_fit_de2000\": %.4g}",
		 (unsigned long long)rd_scene_hash(scene), (unsigned long long)rd_spectral_spp(sp),
		 ss.seed, seconds, rd_color_space_name(scene->space), poor, worst);
	float display_scale = rd_camera_exposure_scale(&scene->camera) * (float)exp2(o->exposure);
	st = write_outputs(o, rd_spectral_accum(sp), display_scale, scene->space, receipt, out_w,
			   out_h, err);
	if (!st && o->stats_path) {
		FILE *f = fopen(o->stats_path, "w");
		if (!f || fprintf(f, "{\"mode\": \"spectral\", \"spp\": %llu, \"seconds\": %.4f, "
				  "\"samples_per_second\": %.1f, \"nan_inf_dropped\": %llu, "
				  "\"poor_fits\": %d, \"worst_fit_de2000\": %.4g, "
				  "\"relmse_estimate\": %.6g}\n",
				  (unsigned long long)rd_spectral_spp(sp), seconds,
				  seconds > 0 ? (double)rd_spectral_spp(sp) * ss.width * ss.height / seconds : 0.0,
				  (unsigned long long)rd_spectral_dropped(sp), poor, worst,
				  rd_accum_relmse_estimate(rd_spectral_accum(sp))) < 0)
			st = rd_error_set(err, RD_ERR_IO, "%s: cannot write", o->stats_path);
		if (f && fclose(f) != 0 && !st)
			st = rd_error_set(err, RD_ERR_IO, "%s: cannot write", o->stats_path);
	}
	if (st == RD_ERR_IO)
		st = err ? (err->code = RD_ERR_RUNTIME) : RD_ERR_RUNTIME;
	rd_spectral_destroy(sp);
	return st;
}

static void receipt_json(char *buf, size_t cap, const struct rd_scene *scene,
			 const struct rd_renderer *r, double seconds)
{
	const struct rd_render_settings *s = rd_renderer_settings(r);
	const struct rd_accum *a = rd_renderer_accum(r);
	uint32_t spp_min;
	double spp_mean;
	rd_accum_spp(a, &spp_min, &spp_mean);
	snprintf(buf, cap,
		 "{\"software\": \"rayd " RD_VERSION "\", \"scene_hash\": \"%016llx\", "
		 "\"spp\": {\"min\": %u, \"mean\": %.6f}, \"seed\": %u, \"seconds\": %.3f, "
		 "\"relmse_estimate\": %.6g, \"rendering_space\": \"%s\", "
		 "\"settings\": {\"width\": %d, \"height\": %d, \"max_bounces\": %d, "
		 "\"rr_depth\": %d, \"bounces_per_tick\": %d, \"regen\": \"%s\", "
		 "\"sampler\": \"%s\", \"trace\": \"%s\"}}",
		 (unsigned long long)rd_scene_hash(scene), spp_min, spp_mean, s->seed, seconds,
		 rd_accum_relmse_estimate(a), rd_color_space_name(scene->space), s->width, s->height,
		 s->max_bounces, s->rr_depth, s->bounces_per_tick,
		 s->regen == RD_REGEN_SYNC ? "sync" : "continuous",
		 s->sampler == RD_SAMPLER_SOBOL ? "sobol" : "random",
		 s->trace_mode == RD_TRACE_PACKET8 ? "packet8" : "single");
}

static enum rd_status write_outputs(const struct rd_offline_opts *o, const struct rd_accum *acc,
				    float display_scale, enum rd_color_space space,
				    const char *receipt, int out_w, int out_h, struct rd_error *err)
{
	int w = acc->width, h = acc->height;
	size_t n = (size_t)w * (size_t)h;
	float *mean = rd_malloc(3 * n * sizeof(float));
	float *var = NULL, *spp = NULL, *aov = NULL;
	enum rd_status st = RD_OK;

	if (!mean)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for the output image");
	rd_accum_mean(acc, mean);
	/* a resolution scale below 1: the image comes up to the output size */
	if (out_w != w || out_h != h) {
		float *big = rd_malloc(3 * (size_t)out_w * (size_t)out_h * sizeof(float));
		struct rd_image_view vi = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, mean};
		struct rd_image_view vo = {out_w, out_h, 3 * sizeof(float) * (size_t)out_w,
					   RD_PIXEL_RGB32F, big};
		if (!big || (st = rd_upscale_rows(&vi, &vo, 0, out_h, err))) {
			rd_free(big);
			rd_free(mean);
			return st ? st : rd_error_set(err, RD_ERR_NOMEM, "out of memory for the output image");
		}
		rd_free(mean);
		mean = big;
		w = out_w;
		h = out_h;
		n = (size_t)w * (size_t)h;
	}
	for (int k = 0; k < o->nouts && !st; k++) {
		const char *path = o->outs[k], *ext = extension(path);
		if (strcasecmp(ext, "exr") == 0) {
			struct rd_exr_channel ch[14] = {
				{"R", mean + 0, 3, 3 * (size_t)w}, {"G", mean + 1, 3, 3 * (size_t)w},
				{"B", mean + 2, 3, 3 * (size_t)w}};
			int nch = 3;
			/* the EXR says which space its RGB is in */
			const struct rd_primaries *pr = rd_color_space_primaries(space);
			struct rd_chromaticities chroma = {
				(float)pr->rx, (float)pr->ry, (float)pr->gx, (float)pr->gy,
				(float)pr->bx, (float)pr->by, (float)pr->wx, (float)pr->wy};
			if (o->aovs) {
				if (!var)
					var = rd_malloc(3 * n * sizeof(float));
				if (!spp)
					spp = rd_malloc(n * sizeof(float));
				if (!var || !spp) {
					st = rd_error_set(err, RD_ERR_NOMEM, "out of memory for AOVs");
					break;
				}
				rd_accum_variance_of_mean(acc, var);
				for (size_t i = 0; i < n; i++)
					spp[i] = (float)acc->count[i];
				ch[3] = (struct rd_exr_channel){"spp", spp, 1, (size_t)w};
				ch[4] = (struct rd_exr_channel){"variance.R", var + 0, 3, 3 * (size_t)w};
				ch[5] = (struct rd_exr_channel){"variance.G", var + 1, 3, 3 * (size_t)w};
				ch[6] = (struct rd_exr_channel){"variance.B", var + 2, 3, 3 * (size_t)w};
				nch = 7;
				/* first-hit AOVs: albedo, world normal, distance along
				 * the camera ray (+inf where no sample hit) */
				if (!aov && !(aov = rd_malloc(7 * n * sizeof(float)))) {
					st = rd_error_set(err, RD_ERR_NOMEM, "out of memory for AOVs");
					break;
				}
				rd_accum_aovs(acc, aov, aov + 3 * n, aov + 6 * n);
				static const char *names[7] = {"albedo.R", "albedo.G", "albedo.B", "normal.X",
							       "normal.Y", "normal.Z", "depth.Z"};
				for (int c = 0; c < 7; c++) {
					const float *base = c < 3 ? aov + c : c < 6 ? aov + 3 * n + (c - 3) : aov + 6 * n;
					size_t ps = c < 6 ? 3 : 1;
					ch[nch++] = (struct rd_exr_channel){names[c], base, ps, ps * (size_t)w};
				}
			}
			struct rd_exr_attr attrs[2] = {{"software", "rayd " RD_VERSION},
						       {"rayd.receipt", receipt}};
			st = rd_exr_write_attrs(path, w, h, ch, nch, &chroma, attrs, 2, err);
		} else if (strcasecmp(ext, "png") == 0) {
			if (o->debug_view) {
				st = rd_session_write_debug_png(path, mean, w, h, display_scale, space,
								(enum rd_display)o->display, o->debug_view,
								err);
			} else if (o->bloom > 0) {
				/* bloom is a display effect: the EXR keeps the radiance */
				float *bl = rd_malloc(3 * n * sizeof(float));
				if (!bl) {
					st = rd_error_set(err, RD_ERR_NOMEM, "out of memory for bloom");
					break;
				}
				memcpy(bl, mean, 3 * n * sizeof(float));
				if (!(st = rd_session_bloom(bl, w, h, display_scale, o->bloom,
							    o->bloom_radius, err)))
					st = rd_session_write_png(path, bl, w, h, display_scale, space,
								  (enum rd_display)o->display, o->blue_fix,
								  err);
				rd_free(bl);
			} else if (o->overlay) {
				unsigned char *ov = NULL;
				int ow, oh;
				if (!(st = rd_png_read_rgba8(o->overlay, &ov, &ow, &oh, err))) {
					if (ow != w || oh != h)
						st = rd_error_set(err, RD_ERR_USAGE, "--overlay %s: %dx%d, the "
								  "image is %dx%d", o->overlay, ow, oh, w, h);
					else
						st = rd_session_write_png_overlay(
							path, mean, w, h, display_scale, space,
							(enum rd_display)o->display, o->blue_fix, ov,
							o->overlay_nits, err);
				}
				rd_free(ov);
			} else {
				st = rd_session_write_png(path, mean, w, h, display_scale, space,
							  (enum rd_display)o->display, o->blue_fix, err);
			}
		} else {
			st = rd_error_set(err, RD_ERR_USAGE, "%s: unknown output type (.exr, .png)", path);
		}
	}
	rd_free(mean);
	rd_free(var);
	rd_free(spp);
	rd_free(aov);
	return st;
}

static const char *lights_name(enum rd_light_strategy l)
{
	return l == RD_LIGHTS_NEE ? "nee" : l == RD_LIGHTS_BSDF ? "bsdf" : "mis";
}

static enum rd_status write_stats(const struct rd_offline_opts *o, const struct rd_scene *scene,
				  const struct rd_renderer *r,
				  const struct rd_tick_stats *ts, double seconds,
				  double load_seconds, double bvh_seconds, int threads,
				  float display_scale, struct rd_error *err)
{
	struct rd_render_counters c;
	uint32_t spp_min;
	double spp_mean;
	FILE *f;

	rd_renderer_counters(r, &c);
	rd_accum_spp(rd_renderer_accum(r), &spp_min, &spp_mean);
	/* the error the viewer sees: through the PNG's display transform
	 * (sdr-srgb for scrgb, which has no code values to compare) */
	double err_display = 0;
	enum rd_status st = rd_session_relmse_display(
		rd_renderer_accum(r), display_scale, scene->space,
		o->display == RD_DISPLAY_SCRGB ? RD_DISPLAY_SDR_SRGB : (enum rd_display)o->display,
		&err_display, err);
	if (st)
		return st;
	double est = rd_accum_relmse_estimate(rd_renderer_accum(r));
	f = fopen(o->stats_path, "w");
	if (!f)
		return rd_error_set(err, RD_ERR_IO, "%s: cannot write", o->stats_path);
	uint64_t rays = c.camera_rays + c.extension_rays + c.shadow_rays;
	const struct rd_render_settings *s = rd_renderer_settings(r);
	fprintf(f, "{\n");
	fprintf(f, "  \"scene\": \"%s\",\n", o->scene);
	fprintf(f, "  \"width\": %d,\n  \"height\": %d,\n", s->width, s->height);
	fprintf(f, "  \"spp\": {\"min\": %u, \"mean\": %.6f},\n", spp_min, spp_mean);
	fprintf(f, "  \"seconds\": %.6f,\n", seconds);
	fprintf(f, "  \"scene_load_seconds\": %.6f,\n", load_seconds);
	fprintf(f, "  \"bvh_build_seconds\": %.6f,\n", bvh_seconds);
	fprintf(f, "  \"rays\": {\"camera\": %llu, \"extension\": %llu, \"shadow\": %llu},\n",
		(unsigned long long)c.camera_rays, (unsigned long long)c.extension_rays,
		(unsigned long long)c.shadow_rays);
	fprintf(f, "  \"rays_per_second\": %.1f,\n", seconds > 0 ? (double)rays / seconds : 0.0);
	fprintf(f, "  \"samples_per_second\": %.1f,\n", seconds > 0 ? (double)c.paths / seconds : 0.0);
	fprintf(f, "  \"nan_inf_dropped\": %llu,\n", (unsigned long long)c.nan_inf_dropped);
	fprintf(f, "  \"relmse_estimate\": %.6g,\n", est);
	fprintf(f, "  \"relmse_estimate_display\": %.6g,\n", err_display);
	fprintf(f, "  \"relmse_estimate_iid\": %.6g,\n",
		rd_accum_relmse_estimate_iid(rd_renderer_accum(r)));
	/* relMSE falls as 1 / samples, so as 1 / time: the seconds to a
	 * target error from here are seconds * (est / target - 1), as the
	 * service's status predicts them */
	fprintf(f, "  \"target_error\": %g,\n", o->target_error);
	fprintf(f, "  \"predicted_seconds_to_target\": %g,\n",
		o->target_error > 0 && est > 0 ? (est <= o->target_error ? 0
						  : seconds * (est / o->target_error - 1)) : -1.0);
	fprintf(f, "  \"adaptive\": %s,\n", s->target_error > 0 ? "true" : "false");
	fprintf(f, "  \"adaptive_active_fraction\": %.6f,\n", rd_renderer_active_fraction(r));
	fprintf(f, "  \"samples\": %llu,\n", (unsigned long long)c.paths);
	fprintf(f, "  \"lights\": \"%s\",\n", lights_name(s->lights));
	fprintf(f, "  \"rr_depth\": %d,\n", s->rr_depth);
	fprintf(f, "  \"streams\": %d,\n", s->one_stream ? 1 : 2);
	fprintf(f, "  \"ticks\": %zu,\n", ts->n);
	fprintf(f, "  \"tick_ms\": {\"min\": %.4f, \"median\": %.4f, \"p95\": %.4f, \"max\": %.4f},\n",
		rd_tick_stats_percentile(ts, 0, 0), rd_tick_stats_percentile(ts, 0, 50),
		rd_tick_stats_percentile(ts, 0, 95), rd_tick_stats_percentile(ts, 0, 100));
	fprintf(f, "  \"tick_cpu_ms\": {\"min\": %.4f, \"median\": %.4f, \"p95\": %.4f, \"max\": %.4f},\n",
		rd_tick_stats_percentile(ts, 1, 0), rd_tick_stats_percentile(ts, 1, 50),
		rd_tick_stats_percentile(ts, 1, 95), rd_tick_stats_percentile(ts, 1, 100));
	fprintf(f, "  \"max_bounces\": %d,\n", s->max_bounces);
	fprintf(f, "  \"bounces_per_tick\": %d,\n", s->bounces_per_tick);
	fprintf(f, "  \"regen\": \"%s\",\n", s->regen == RD_REGEN_SYNC ? "sync" : "continuous");
	fprintf(f, "  \"sampler\": \"%s\",\n", s->sampler == RD_SAMPLER_SOBOL ? "sobol" : "random");
	fprintf(f, "  \"threads\": %d,\n", threads);
	fprintf(f, "  \"rendering_space\": \"%s\",\n", rd_color_space_name(scene->space));
	{
		struct rd_scene_features feat;
		char fj[4096];
		rd_scene_features(scene, &feat);
		rd_scene_features_json(&feat, fj, sizeof(fj));
		fprintf(f, "  \"features\": %s,\n", fj);
	}
	fprintf(f, "  \"seed\": %u\n", s->seed);
	fprintf(f, "}\n");
	if (fclose(f) != 0)
		return rd_error_set(err, RD_ERR_IO, "%s: write error", o->stats_path);
	return RD_OK;
}

/* Output paths are checked before rendering, so a typo costs no render. */
static enum rd_status check_outputs(const struct rd_offline_opts *o, struct rd_error *err)
{
	const char *paths[RD_OFFLINE_MAX_OUTS + 1];
	int n = 0;

	for (int k = 0; k < o->nouts; k++) {
		paths[n++] = o->outs[k];
		if (o->display == RD_DISPLAY_SCRGB && strcasecmp(extension(o->outs[k]), "png") == 0)
			return rd_error_set(err, RD_ERR_USAGE, "%s: --display scrgb is linear light "
					    "with negatives: write it as .exr", o->outs[k]);
	}
	if (o->stats_path)
		paths[n++] = o->stats_path;
	for (int k = 0; k < n; k++) {
		char dir[4096];
		const char *slash = strrchr(paths[k], '/');
		size_t len = slash ? (size_t)(slash - paths[k]) : 0;
		if (len >= sizeof(dir))
			return rd_error_set(err, RD_ERR_USAGE, "%s: path too long", paths[k]);
		if (slash && len == 0)
			len = 1; /* "/x.exr" */
		memcpy(dir, slash ? paths[k] : ".", slash ? len : 1);
		dir[slash ? len : 1] = '\0';
		if (access(dir, W_OK) != 0)
			return rd_error_set(err, RD_ERR_USAGE, "%s: cannot write there (%s: %s)",
					    paths[k], dir, strerror(errno));
	}
	return RD_OK;
}

enum rd_status rd_session_offline_run(const struct rd_offline_opts *o, struct rd_error *err)
{
	struct rd_scene *scene = NULL;
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *pool = NULL;
	struct rd_renderer *r = NULL;
	struct rd_render_settings set;
	struct rd_tick_stats ts = {0};
	struct progress pg = {0};
	enum rd_status st;
	double t0, seconds, load_seconds;
	int spp = o->spp;

	if ((st = check_outputs(o, err)))
		return st;

	/* Scene and BVH */
	t0 = rd_time_now();
	if ((st = rd_scene_load(o->scene, &scene, err)))
		goto out;
	load_seconds = rd_time_now() - t0;
	for (size_t i = 0; i < scene->nwarnings && i < RD_SCENE_MAX_WARNINGS; i++)
		fprintf(stderr, "rayd: warning: %s\n", scene->warnings[i]);
	if ((st = rd_rtdevice_create(&dev, o->threads, err)) ||
	    (st = rd_accel_build(dev, scene, &accel, err)) ||
	    (st = rd_pool_create(&pool, o->threads, err)))
		goto out;

	/* Settings: command line over scene file over defaults */
	rd_render_settings_default(&set);
	int out_w = o->width ? o->width : scene->width ? scene->width : 512;
	int out_h = o->height ? o->height : scene->height ? scene->height : 512;
	set.width = rd_upscale_size(out_w, o->resolution_scale);
	set.height = rd_upscale_size(out_h, o->resolution_scale);
	set.max_bounces = o->have_max_bounces ? o->max_bounces
			  : scene->max_bounces != RD_SCENE_UNSET ? scene->max_bounces : 8;
	/* auto: in sync mode a chunk takes its paths to their end in one tick
	 * (it stops once they have all ended), so its part of the ray buffer
	 * stays in cache from bounce to bounce instead of the whole buffer
	 * streaming through at every bounce (tests/bench/RESULTS.md); ticks are
	 * then whole passes, which an offline render does not mind */
	set.bounces_per_tick = o->bounces_per_tick > 0 ? o->bounces_per_tick
			       : o->regen == RD_REGEN_SYNC ? RD_OFFLINE_SYNC_BOUNCES_PER_TICK : 1;
	set.regen = o->regen;
	set.seed = o->seed;
	set.rr_depth = o->rr_depth;
	set.sampler = o->sampler;
	set.trace_mode = o->trace_mode;
	set.aovs = o->aovs;
	set.lights = (enum rd_light_strategy)o->lights;
	set.one_stream = o->one_stream;
	if (o->target_error > 0 && o->adaptive)
		set.target_error = o->target_error;
	if (spp <= 0 && o->time_limit <= 0 && !(o->target_error > 0))
		spp = scene->spp > 0 ? scene->spp : 64;
	if (o->spectral) {
		st = run_spectral(o, scene, accel, pool, &set, spp, out_w, out_h, err);
		goto out;
	}
	if ((st = rd_renderer_create(&r, scene, accel, &set, err)))
		goto out;

	/* Tick to the target */
	pg.on = o->progress;
	pg.tty = isatty(2);
	uint64_t npix = (uint64_t)set.width * (uint64_t)set.height;
	t0 = rd_time_now();
	double est = 0;
	int reached = 0;
	uint64_t nticks = 0;
	for (;;) {
		double elapsed = rd_time_now() - t0, frac;
		int allow;
		/* a target error: the estimate every 4th tick (a pass over the
		 * accumulation), as the service checks it */
		if (o->target_error > 0 && !reached && nticks % 4 == 0) {
			uint32_t lo;
			double mean;
			rd_accum_spp(rd_renderer_accum(r), &lo, &mean);
			est = rd_accum_relmse_estimate(rd_renderer_accum(r));
			reached = (mean >= 16 && est > 0 && est <= o->target_error) ||
				  (set.target_error > 0 && rd_renderer_converged(r));
		}
		nticks++;
		if (set.regen == RD_REGEN_SYNC)
			allow = spp > 0 ? rd_renderer_passes(r) < (uint64_t)spp : 1;
		else
			allow = spp > 0 ? rd_renderer_started(r) < (uint64_t)spp * npix : 1;
		if (o->time_limit > 0 && elapsed >= o->time_limit)
			allow = 0;
		if (reached)
			allow = 0;
		if (!allow && rd_renderer_alive(r) == 0)
			break;

		double tw = rd_time_now(), tc = rd_time_process_cpu();
		rd_renderer_tick(r, pool, allow);
		if (rd_tick_stats_push(&ts, 1e3 * (rd_time_now() - tw),
				       1e3 * (rd_time_process_cpu() - tc))) {
			st = rd_error_set(err, RD_ERR_NOMEM, "out of memory for tick statistics");
			goto out;
		}

		struct rd_render_counters c;
		rd_renderer_counters(r, &c);
		elapsed = rd_time_now() - t0;
		if (spp > 0)
			frac = (double)c.paths / ((double)spp * (double)npix);
		else if (o->time_limit > 0)
			frac = elapsed / o->time_limit;
		else
			frac = est > 0 ? o->target_error / est : 0; /* error ∝ 1 / time */
		if (o->target_error > 0 && est > 0 && o->target_error / est > frac)
			frac = o->target_error / est;
		if (o->time_limit > 0 && elapsed / o->time_limit > frac)
			frac = elapsed / o->time_limit;
		progress_show(&pg, frac, (double)c.paths / (double)npix,
			      (double)(c.camera_rays + c.extension_rays + c.shadow_rays) /
				      (elapsed > 0 ? elapsed : 1),
			      elapsed, 0);
	}
	seconds = rd_time_now() - t0;
	{
		struct rd_render_counters c;
		rd_renderer_counters(r, &c);
		progress_show(&pg, 1.0, (double)c.paths / (double)npix,
			      (double)(c.camera_rays + c.extension_rays + c.shadow_rays) /
				      (seconds > 0 ? seconds : 1),
			      seconds, 1);
	}

	/* Outputs: a failure here, after the checks, is a runtime failure */
	/* the display scale: the camera's EV100 exposure and --exposure stops */
	float display_scale = rd_camera_exposure_scale(&scene->camera) * (float)exp2(o->exposure);
	char receipt[1024];
	receipt_json(receipt, sizeof(receipt), scene, r, seconds);
	if (!(st = write_outputs(o, rd_renderer_accum(r), display_scale, scene->space, receipt,
				 out_w, out_h, err)) && o->stats_path)
		st = write_stats(o, scene, r, &ts, seconds, load_seconds, rd_accel_build_seconds(accel),
				 rd_pool_threads(pool), display_scale, err);
	if (st == RD_ERR_IO)
		st = err ? (err->code = RD_ERR_RUNTIME) : RD_ERR_RUNTIME;
out:
	rd_tick_stats_release(&ts);
	rd_renderer_destroy(r);
	rd_pool_destroy(pool);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	rd_scene_destroy(scene);
	return st;
}
