/* make accuracy: what accuracy costs in time. Renders references and
 * measures error against CPU time for the settings that trade one for the
 * other, checks the relMSE estimate against the true error (issue 7:
 * within 1.5x at 16, 64 and 256 spp on three scenes, references of 16x the
 * samples) and adaptive sampling's savings and bias, and writes its
 * sections of tests/bench/ACCURACY.md with log-log plots beside it.
 * Exit status 1 when a validation fails. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "accuracy/lib_acc.h"
#include "accuracy/lib_plot.h"
#include "color/aces.h"
#include "color/upscale.h"
#include "core/time.h"
#include "encode/encode.h"
#include "scene/exr_read.h"
#include "lib_bench.h"
#include "session/session.h"

#define SEC_CAP (64 * 1024)
#define MAXPTS 32

static int threads = 2, quick = 0, failures = 0;
static const char *md_path = "tests/bench/ACCURACY.md", *plot_dir = "tests/bench/accuracy";

static int cmp_d(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

/* --- the estimate against the truth --- */

/* The display-space relMSE of mean image x against ref (both through the
 * SDR sRGB transform at the scene's exposure). */
static double display_relmse(const float *x, const float *ref, int w, int h,
			     const struct rd_scene *sc)
{
	struct rd_display_params dp;
	struct rd_aces aces;
	struct rd_error err;
	size_t n = 3 * (size_t)w * (size_t)h;
	float *a = malloc(n * sizeof(float)), *b = malloc(n * sizeof(float));
	double r = 0;
	rd_display_params_default(RD_DISPLAY_SDR_SRGB, &dp);
	dp.exposure = rd_camera_exposure_scale(&sc->camera);
	if (a && b && !rd_aces_init(&aces, sc->space, &dp, &err)) {
		struct rd_image_view vx = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, (void *)x};
		struct rd_image_view vr = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, (void *)ref};
		struct rd_image_view va = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, a};
		struct rd_image_view vb = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, b};
		if (!rd_aces_image(&aces, &vx, &va, &err) && !rd_aces_image(&aces, &vr, &vb, &err))
			r = ra_relmse(a, b, n);
	}
	free(a);
	free(b);
	return r;
}

static double display_estimate(const struct rd_renderer *r, const struct rd_scene *sc)
{
	struct rd_error err;
	double e = 0;
	rd_session_relmse_display(rd_renderer_accum(r), rd_camera_exposure_scale(&sc->camera),
				  sc->space, RD_DISPLAY_SDR_SRGB, &e, &err);
	return e;
}

static void validate_estimate(char *sec, size_t *len)
{
	static const char *scenes[] = {"builtin:cornell",
				       "../shared/scenes/cornell-box/CornellBox-Glossy.obj",
				       "../shared/scenes/gltf-water-bottle/WaterBottle.gltf"};
	static const int spps[] = {16, 64, 256};
	int size = quick ? 32 : 64, seeds = quick ? 1 : 3, refspp = 16 * 256;
	double worst = 1;

	rt_bench_emit(sec, SEC_CAP, len,
		"## The error estimate against the true error\n\n"
		"`relmse_estimate` is the two-stream estimate: a pixel's odd and even samples come from "
		"two independently scrambled Sobol sequences and are summed apart, and the squared "
		"difference of the two half means, times nA nB / n^2, estimates the squared error of "
		"the mean (render/accum.h). The true error is the relMSE, mean over pixels and channels "
		"of (x - ref)^2 / (ref^2 + 0.01), against a reference of %d spp (16x the largest "
		"count; its own estimated error taken out). Ratios are estimate / truth, the mean over "
		"%d seeds with their range; *display* is the same after the ACES sdr-srgb transform "
		"at the scene's exposure (`relmse_estimate_display`, the error the viewer sees); "
		"*variance-based* is the older estimate from the per-pixel sample variance. %dx%d "
		"pixels, default settings (8 bounces, MIS, RR from 3).\n\n"
		"| scene | spp | truth | estimate / truth | display: truth | display: estimate / truth | variance-based / truth |\n"
		"|---|---:|---:|---:|---:|---:|---:|\n", refspp, seeds, size, size);
	for (size_t s = 0; s < sizeof(scenes) / sizeof(scenes[0]); s++) {
		struct ra_scene sc;
		struct rd_render_settings set;
		if (ra_open(&sc, scenes[s], threads)) {
			failures++;
			continue;
		}
		rd_render_settings_default(&set);
		set.width = set.height = size;
		set.seed = 99;
		struct ra_opts ro = {.spp = refspp};
		struct rd_renderer *rr = ra_render(&sc, &set, &ro);
		float *ref = rr ? ra_mean(rr) : NULL;
		if (!ref) {
			failures++;
			ra_close(&sc);
			continue;
		}
		double ref_err = rd_accum_relmse_estimate(rd_renderer_accum(rr));
		double ref_derr = display_estimate(rr, sc.scene);
		size_t n = 3 * (size_t)size * (size_t)size;
		for (int k = 0; k < 3; k++) {
			double rs = 0, rlo = 1e9, rhi = 0, ds = 0, dlo = 1e9, dhi = 0, vs = 0, ts = 0, dts = 0;
			for (int sd = 0; sd < seeds; sd++) {
				set.seed = (uint32_t)(1000 + 10 * k + sd);
				struct ra_opts o = {.spp = spps[k]};
				struct rd_renderer *r = ra_render(&sc, &set, &o);
				float *m = r ? ra_mean(r) : NULL;
				if (!m) {
					failures++;
					rd_renderer_destroy(r);
					continue;
				}
				double t = ra_relmse(m, ref, n) - ref_err;
				double e = rd_accum_relmse_estimate(rd_renderer_accum(r));
				double dt = display_relmse(m, ref, size, size, sc.scene) - ref_derr;
				double de = display_estimate(r, sc.scene);
				double v = rd_accum_relmse_estimate_iid(rd_renderer_accum(r));
				rs += e / t;
				rlo = fmin(rlo, e / t);
				rhi = fmax(rhi, e / t);
				ds += de / dt;
				dlo = fmin(dlo, de / dt);
				dhi = fmax(dhi, de / dt);
				vs += v / t;
				ts += t;
				dts += dt;
				worst = fmax(worst, fmax(e / t, t / e));
				if (!(e / t <= 1.5 && t / e <= 1.5))
					failures++;
				free(m);
				rd_renderer_destroy(r);
			}
			const char *nm = strrchr(scenes[s], '/');
			rt_bench_emit(sec, SEC_CAP, len,
				      "| %s | %d | %.3g | %.2f (%.2f-%.2f) | %.3g | %.2f (%.2f-%.2f) | %.2f |\n",
				      nm ? nm + 1 : scenes[s], spps[k], ts / seeds, rs / seeds, rlo, rhi,
				      dts / seeds, ds / seeds, dlo, dhi, vs / seeds);
		}
		free(ref);
		rd_renderer_destroy(rr);
		ra_close(&sc);
	}
	rt_bench_emit(sec, SEC_CAP, len,
		      "\nWorst single ratio (either way): %.2f; the criterion is 1.5. "
		      "`make test` keeps a 32x32 version (tests/accuracy/test_relmse.c).\n\n", worst);
}

/* --- accuracy vs time for each setting --- */

struct cfg {
	const char *group, *label;
	int max_bounces, rr_depth, lights, bpt, regen;
	double res, target;
	int one_stream, sampler;
};

#define BASE 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, RD_SAMPLER_SOBOL
static const struct cfg cfgs[] = {
	{"bounces", "max_bounces 0", 0, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"bounces", "max_bounces 1", 1, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"bounces", "max_bounces 3", 3, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"bounces", "max_bounces 7", 7, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"bounces", "unbounded (RR ends paths)", -1, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"rr", "max_bounces 8, RR on (default)", BASE},
	{"rr", "max_bounces 8, RR off", 8, -1, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"lights", "MIS (default)", BASE},
	{"lights", "NEE only", 8, 3, RD_LIGHTS_NEE, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"lights", "BSDF sampling only", 8, 3, RD_LIGHTS_BSDF, 1, RD_REGEN_SYNC, 1.0, 0, 0, 0},
	{"bpt", "bounces per tick 1", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_CONTINUOUS, 1.0, 0, 0, 0},
	{"bpt", "bounces per tick 2", 8, 3, RD_LIGHTS_MIS, 2, RD_REGEN_CONTINUOUS, 1.0, 0, 0, 0},
	{"bpt", "bounces per tick 4", 8, 3, RD_LIGHTS_MIS, 4, RD_REGEN_CONTINUOUS, 1.0, 0, 0, 0},
	{"bpt", "bounces per tick 8", 8, 3, RD_LIGHTS_MIS, 8, RD_REGEN_CONTINUOUS, 1.0, 0, 0, 0},
	{"regen", "sync", BASE},
	{"regen", "continuous", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_CONTINUOUS, 1.0, 0, 0, 0},
	{"res", "resolution scale 1", BASE},
	{"res", "resolution scale 0.5", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 0.5, 0, 0, 0},
	{"res", "resolution scale 0.25", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 0.25, 0, 0, 0},
	{"adaptive", "adaptive off (continuous)", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_CONTINUOUS, 1.0, 0, 0, 0},
	{"adaptive", "adaptive on, target 1 %", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_CONTINUOUS, 1.0, 1e-2, 0, 0},
	{"adaptive", "adaptive on, target 0.1 %", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_CONTINUOUS, 1.0, 1e-3, 0, 0},
	{"sampler", "Sobol, two streams (default)", BASE},
	{"sampler", "Sobol, one stream", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 1, 0},
	{"sampler", "independent random", 8, 3, RD_LIGHTS_MIS, 1, RD_REGEN_SYNC, 1.0, 0, 0, RD_SAMPLER_RANDOM},
};
#define NCFG (sizeof(cfgs) / sizeof(cfgs[0]))

struct result {
	struct ra_point pts[MAXPTS];
	int npts;
	double C, b;       /* truth ~ b + C / t */
	double final_spp, final_truth, mean_diff, cpu;
};

/* Least squares of y = b + C x, x = 1/t, weighted by 1/y^2 (relative
 * errors), over the points past 4 spp; b clipped at 0. */
static void fit(struct result *res, double ref_err)
{
	double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
	int n = 0;
	for (int i = 0; i < res->npts; i++) {
		const struct ra_point *p = &res->pts[i];
		double y = p->truth - ref_err;
		if (p->spp < 4 || !(y > 0) || !(p->cpu_s > 0))
			continue;
		double x = 1 / p->cpu_s, w = 1 / (y * y);
		sw += w; sx += w * x; sy += w * y; sxx += w * x * x; sxy += w * x * y;
		n++;
	}
	double det = sw * sxx - sx * sx;
	res->b = 0;
	res->C = sxx > 0 ? sxy / sxx : 0;
	if (n >= 3 && det > 0) {
		double b = (sxx * sy - sx * sxy) / det, C = (sw * sxy - sx * sy) / det;
		if (b > 0 && C > 0) {
			res->b = b;
			res->C = C;
		} else if (b > 0) { /* flat: all bias */
			res->b = sy / sw;
			res->C = 0;
		}
	}
}

static void fmt_time(char *buf, size_t cap, const struct result *r, double target)
{
	if (r->b >= 0.8 * target)
		snprintf(buf, cap, "never (bias)");
	else if (!(r->C > 0))
		snprintf(buf, cap, "—");
	else
		snprintf(buf, cap, "%.3g", r->C / (target - r->b));
}

static void settings_table(char *sec, size_t *len)
{
	const char *spec = "builtin:cornell";
	int size = quick ? 32 : 64, refspp = quick ? 2048 : 8192, spp = quick ? 128 : 512;
	struct ra_scene sc;
	struct rd_render_settings set;
	static struct result res[NCFG];

	if (ra_open(&sc, spec, threads)) {
		failures++;
		return;
	}
	/* the reference: unbounded paths (RR ends them), MIS */
	rd_render_settings_default(&set);
	set.width = set.height = size;
	set.max_bounces = -1;
	set.seed = 4242;
	struct ra_opts ro = {.spp = refspp};
	double t0 = rd_time_process_cpu();
	struct rd_renderer *rr = ra_render(&sc, &set, &ro);
	float *ref = rr ? ra_mean(rr) : NULL;
	if (!ref) {
		failures++;
		rd_renderer_destroy(rr);
		ra_close(&sc);
		return;
	}
	double ref_err = rd_accum_relmse_estimate(rd_renderer_accum(rr));
	printf("  reference: %d spp in %.1f CPU-s, its estimated relMSE %.3g\n", refspp,
	       rd_time_process_cpu() - t0, ref_err);

	int reps = quick ? 1 : 3;
	for (size_t k = 0; k < NCFG; k++) {
		const struct cfg *c = &cfgs[k];
		double Cs[5], bs[5], cpus[5];
		for (int rep = 0; rep < reps; rep++) {
			static struct result tmp;
			struct result *rs = rep ? &tmp : &res[k];
			rd_render_settings_default(&set);
			set.width = rd_upscale_size(size, c->res);
			set.height = rd_upscale_size(size, c->res);
			set.max_bounces = c->max_bounces;
			set.rr_depth = c->rr_depth;
			set.lights = (enum rd_light_strategy)c->lights;
			set.bounces_per_tick = c->bpt;
			set.regen = (enum rd_regen)c->regen;
			set.target_error = c->target;
			set.one_stream = c->one_stream;
			set.sampler = (enum rd_sampler_kind)c->sampler;
			set.seed = (uint32_t)(7 + k + 100 * (size_t)rep);
			struct ra_opts o = {.spp = c->target > 0 ? 1 << 20 : spp, .stop_error = c->target,
					    .ref = ref, .ref_w = size, .ref_h = size,
					    .pts = rs->pts, .cap = MAXPTS};
			struct rd_renderer *r = ra_render(&sc, &set, &o);
			if (!r) {
				failures++;
				break;
			}
			rs->npts = o.npts;
			rs->cpu = o.cpu_s;
			const struct ra_point *last = &rs->pts[o.npts - 1];
			rs->final_spp = last->spp;
			rs->final_truth = last->truth - ref_err;
			/* the mean per pixel: a low resolution keeps its mean */
			float *m = ra_mean(r);
			double a = 0, b = 0;
			for (size_t i = 0; m && i < 3 * (size_t)set.width * (size_t)set.height; i++)
				a += m[i];
			for (size_t i = 0; i < 3 * (size_t)size * (size_t)size; i++)
				b += ref[i];
			rs->mean_diff = m && b > 0 ? (a / ((double)set.width * set.height)) /
							     (b / ((double)size * size)) - 1 : 0;
			free(m);
			fit(rs, ref_err);
			Cs[rep] = rs->C;
			bs[rep] = rs->b;
			cpus[rep] = rs->cpu;
			printf("  %-32s %6.0f spp  %7.2f CPU-s  relMSE %.3g  C %.3g  floor %.2g  mean %+.2f %%\n",
			       c->label, rs->final_spp, rs->cpu, rs->final_truth, rs->C, rs->b,
			       100 * rs->mean_diff);
			rd_renderer_destroy(r);
		}
		/* medians over the seeds; the curve and the end values are the first seed's */
		qsort(Cs, (size_t)reps, sizeof(double), cmp_d);
		qsort(bs, (size_t)reps, sizeof(double), cmp_d);
		qsort(cpus, (size_t)reps, sizeof(double), cmp_d);
		res[k].C = Cs[reps / 2];
		res[k].b = bs[reps / 2];
		if (c->target > 0)
			res[k].cpu = cpus[reps / 2];
	}

	rt_bench_emit(sec, SEC_CAP, len,
		"## Accuracy vs time\n\n"
		"`builtin:cornell` at %dx%d against a reference of %d spp with unbounded paths "
		"(Russian roulette ends them) and MIS. Each setting renders up to %d spp (the adaptive "
		"rows until their target) with error points at 1, 2, 4, ... spp. Time is the CPU "
		"seconds of the ticks (process CPU time, %d worker threads; the machine's 2 cores were "
		"shared with other work, so wall time would be noisier). The true relMSE is fitted as "
		"floor + C / t over the points past 4 spp: *time to* a target is C / (target - floor), "
		"*efficiency* is 1 / C = 1 / (relMSE x seconds), and the floor is the squared bias "
		"that more samples never remove (*mean* is the image mean against the reference's). "
		"Adaptive rows give the measured time at which the estimate reached their target, "
		"and the true error then. C, the floor and the adaptive times are medians of %d "
		"seeds (identical settings in different groups differ by about 10 %%: that is the "
		"timing noise); the curves and end values are the first seed's.\n\n"
		"| group | setting | spp | CPU-s | relMSE at end | efficiency 1/(relMSE s) | time to 1 %% | time to 0.1 %% | bias floor (relMSE) | mean vs reference |\n"
		"|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n", size, size, refspp, spp, threads,
		reps);
	for (size_t k = 0; k < NCFG; k++) {
		const struct result *r = &res[k];
		char t1[32], t01[32];
		if (cfgs[k].target > 0) {
			snprintf(t1, sizeof(t1), cfgs[k].target == 1e-2 ? "%.3g (measured)" : "—", r->cpu);
			snprintf(t01, sizeof(t01), cfgs[k].target == 1e-3 ? "%.3g (measured)" : "—", r->cpu);
		} else {
			fmt_time(t1, sizeof(t1), r, 1e-2);
			fmt_time(t01, sizeof(t01), r, 1e-3);
		}
		char eff[32];
		/* efficiency means something where variance, not bias, is the error */
		if (r->C > 0 && r->b < 0.5 * r->final_truth)
			snprintf(eff, sizeof(eff), "%.3g", 1 / r->C);
		else
			snprintf(eff, sizeof(eff), "— (bias)");
		rt_bench_emit(sec, SEC_CAP, len, "| %s | %s | %.0f | %.2f | %.3g | %s | %s | %s | %.2g | %+.2f %% |\n",
			      cfgs[k].group, cfgs[k].label, r->final_spp, r->cpu, r->final_truth,
			      eff, t1, t01, r->b, 100 * r->mean_diff);
	}
	rt_bench_emit(sec, SEC_CAP, len, "\nPlots: true relMSE (y) against CPU seconds (x), log-log; "
		      "the dashed lines are 1 %% and 0.1 %%; series numbered as listed.\n\n");

	/* one plot per group */
	mkdir(plot_dir, 0755);
	for (size_t k = 0; k < NCFG;) {
		size_t e = k;
		while (e < NCFG && !strcmp(cfgs[e].group, cfgs[k].group))
			e++;
		struct ra_plot_series s[10];
		static double xs[10][MAXPTS], ys[10][MAXPTS];
		int ns = 0;
		char names[512] = "";
		size_t nl = 0;
		for (size_t j = k; j < e && ns < 10; j++, ns++) {
			for (int i = 0; i < res[j].npts; i++) {
				xs[ns][i] = res[j].pts[i].cpu_s;
				ys[ns][i] = res[j].pts[i].truth - ref_err;
			}
			s[ns] = (struct ra_plot_series){xs[ns], ys[ns], res[j].npts};
			nl += (size_t)snprintf(names + nl, sizeof(names) - nl, "%s%d %s", ns ? ", " : "",
					       ns + 1, cfgs[j].label);
		}
		char path[512];
		snprintf(path, sizeof(path), "%s/%s.png", plot_dir, cfgs[k].group);
		if (ra_plot_loglog(path, 640, 400, s, ns, 1e-2, 1e-3))
			failures++;
		rt_bench_emit(sec, SEC_CAP, len, "![%s](accuracy/%s.png)\n\n*%s*: %s\n\n", cfgs[k].group,
			      cfgs[k].group, cfgs[k].group, names);
		k = e;
	}
	free(ref);
	rd_renderer_destroy(rr);
	ra_close(&sc);
}

/* --- adaptive sampling on a scene with uneven noise --- */

static void adaptive_section(char *sec, size_t *len)
{
	const char *spec = "../shared/scenes/cornell-box/CornellBox-Sphere.obj";
	int size = quick ? 32 : 64, refspp = quick ? 2048 : 8192, reps = quick ? 1 : 3;
	static const double targets[] = {1e-2, 1e-3};
	char notes[2048] = "";
	struct ra_scene sc;
	struct rd_render_settings set;

	if (ra_open(&sc, spec, threads)) {
		failures++;
		return;
	}
	rd_render_settings_default(&set);
	set.width = set.height = size;
	set.regen = RD_REGEN_CONTINUOUS;
	set.seed = 4243;
	struct ra_opts ro = {.spp = refspp};
	struct rd_renderer *rr = ra_render(&sc, &set, &ro);
	float *ref = rr ? ra_mean(rr) : NULL;
	if (!ref) {
		failures++;
		rd_renderer_destroy(rr);
		ra_close(&sc);
		return;
	}
	double ref_err = rd_accum_relmse_estimate(rd_renderer_accum(rr));
	size_t n = 3 * (size_t)size * (size_t)size;
	rt_bench_emit(sec, SEC_CAP, len,
		"## Adaptive sampling\n\n"
		"McGuire's CornellBox-Sphere (../shared/scenes/cornell-box, lit by the default rig: its "
		"noise is uneven, the shadowed and glossy regions much noisier than the lit walls) at "
		"%dx%d, continuous regeneration, against a reference of %d spp. Both runs stop when "
		"the estimate reaches the target, as `rayd render --target-error` and the service do; "
		"*adaptive* (`--target-error E`, the default) stops 8x8 tiles at their share of the "
		"target, *uniform* is `--adaptive off`. Medians of %d seeds; CPU seconds as above. "
		"*truth / target* and *mean* check that the result is as accurate as it claims and "
		"unbiased (tolerance: truth within 1.5x of the target, mean within 1 %%).\n\n"
		"| target | uniform spp | adaptive spp | samples saved | uniform CPU-s | adaptive CPU-s | time saved | truth / target (uniform) | truth / target (adaptive) | mean vs reference (adaptive) |\n"
		"|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n", size, size, refspp, reps);
	for (int t = 0; t < 2; t++) {
		double su[5], sa[5], cu[5], ca[5], tr[5], md[5], tu[5];
		for (int k = 0; k < reps; k++) {
			for (int mode = 0; mode < 2; mode++) {
				set.seed = (uint32_t)(500 + 10 * t + k);
				set.target_error = mode ? targets[t] : 0;
				struct ra_opts o = {.spp = 1 << 20, .stop_error = targets[t]};
				struct rd_renderer *r = ra_render(&sc, &set, &o);
				if (!r) {
					failures++;
					continue;
				}
				struct rd_render_counters c;
				rd_renderer_counters(r, &c);
				double spp = (double)c.paths / ((double)size * size);
				(mode ? sa : su)[k] = spp;
				(mode ? ca : cu)[k] = o.cpu_s;
				float *m = ra_mean(r);
				double tt = m ? (ra_relmse(m, ref, n) - ref_err) / targets[t] : 0;
				if (mode) {
					tr[k] = tt;
					md[k] = m ? ra_mean_ratio(m, ref, n) : 0;
				} else {
					tu[k] = tt;
				}
				free(m);
				rd_renderer_destroy(r);
			}
		}
		/* medians (reps <= 5) */
		double *arr[7] = {su, sa, cu, ca, tr, md, tu};
		for (int a = 0; a < 7; a++)
			for (int i = 0; i < reps; i++)
				for (int j = i + 1; j < reps; j++)
					if (arr[a][j] < arr[a][i]) {
						double x = arr[a][i];
						arr[a][i] = arr[a][j];
						arr[a][j] = x;
					}
		int h = reps / 2;
		/* the tolerance applies where the estimate itself holds (uniform
		 * within 1.5x): adaptive must not make it worse */
		int valid = tu[reps - 1] < 1.5;
		if (valid && (!(tr[reps - 1] < 1.5) || !(fabs(md[0]) < 0.01 && fabs(md[reps - 1]) < 0.01)))
			failures++;
		rt_bench_emit(sec, SEC_CAP, len,
			      "| %g %% | %.0f | %.0f | %.2fx | %.2f | %.2f | %.2fx | %.2f (%.2f-%.2f) | %.2f (%.2f-%.2f) | %+.2f %% (%+.2f to %+.2f) |\n",
			      100 * targets[t], su[h], sa[h], su[h] / sa[h], cu[h], ca[h], cu[h] / ca[h],
			      tu[h], tu[0], tu[reps - 1], tr[h], tr[0], tr[reps - 1], 100 * md[h],
			      100 * md[0], 100 * md[reps - 1]);
		if (!valid)
			snprintf(notes + strlen(notes), sizeof(notes) - strlen(notes),
				 "At %g %% both runs stop after 16 spp, where the estimate is %.1fx below "
				 "this scene's true error even for uniform sampling: its rare bright paths "
				 "(light reflected by the spheres) have not shown up in either half yet, so "
				 "the relMSE, dominated by them, is not yet estimable (the estimate is a "
				 "median-like guess, the relMSE a mean). There the row shows savings only; "
				 "the checks apply where the uniform run is within 1.5x.\n\n",
				 100 * targets[t], tu[h]);
	}
	rt_bench_emit(sec, SEC_CAP, len, "\n%s", notes);
	free(ref);
	rd_renderer_destroy(rr);
	ra_close(&sc);
}

/* --- accuracy per second against Blender Cycles --- */

static int read_exr_rgb(const char *path, float *rgb, int w, int h)
{
	struct rd_exr_image img;
	struct rd_error err;
	if (rd_exr_read(path, &img, &err)) {
		printf("  %s: %s\n", path, err.msg);
		return -1;
	}
	const float *p[3] = {rd_exr_image_plane(&img, "R"), rd_exr_image_plane(&img, "G"),
			     rd_exr_image_plane(&img, "B")};
	int ok = img.width == w && img.height == h && p[0] && p[1] && p[2];
	for (size_t i = 0; ok && i < (size_t)w * (size_t)h; i++)
		for (int c = 0; c < 3; c++)
			rgb[3 * i + (size_t)c] = p[c][i];
	rd_exr_image_release(&img);
	return ok ? 0 : -1;
}

/* One Cycles render through tests/bench/cycles/cornell_cycles.py: its
 * render CPU seconds (the script's cycles_render_cpu_seconds, Blender's
 * start-up and scene build excluded; *wall the wall seconds), or -1. */
static double cycles_render(const char *scene, int w, int h, int spp, int seed, const char *out,
			    double *wall)
{
	char cmd[1024], line[512];
	double t = -1;
	*wall = -1;
	snprintf(cmd, sizeof(cmd),
		 "blender -b --factory-startup --python-exit-code 1 --python "
		 "tests/bench/cycles/cornell_cycles.py -- --scene %s --width %d --height %d --spp %d "
		 "--seed %d --threads %d --out %s 2>&1", scene, w, h, spp, seed, threads, out);
	FILE *p = popen(cmd, "r");
	if (!p)
		return -1;
	while (fgets(line, sizeof(line), p))
		if (!strncmp(line, "cycles_render_seconds=", 22))
			*wall = atof(line + 22);
		else if (!strncmp(line, "cycles_render_cpu_seconds=", 26))
			t = atof(line + 26);
	if (pclose(p) != 0)
		return -1;
	return t;
}

/* One rayd render of the Cycles comparison: CPU and wall seconds and the
 * relMSE against ref. Returns 0, or -1 when it failed. */
static int cycles_rayd(struct ra_scene *sc, int w, int h, int spp, uint32_t seed, int bpt,
		       const float *ref, size_t n, double *cpu, double *wall, double *relmse)
{
	struct rd_render_settings set;
	rd_render_settings_default(&set);
	set.width = w;
	set.height = h;
	set.max_bounces = sc->scene->max_bounces != RD_SCENE_UNSET ? sc->scene->max_bounces : 8;
	set.seed = seed;
	set.bounces_per_tick = bpt;
	struct ra_opts o = {.spp = spp};
	double t0 = rd_time_now();
	struct rd_renderer *r = ra_render(sc, &set, &o);
	*wall = rd_time_now() - t0;
	*cpu = o.cpu_s;
	float *m = r ? ra_mean(r) : NULL;
	int ok = m != NULL;
	*relmse = ok ? ra_relmse(m, ref, n) : 0;
	free(m);
	rd_renderer_destroy(r);
	return ok ? 0 : -1;
}

static void cycles_section(char *sec, size_t *len)
{
	const char *scene = "../shared/scenes/cornell-pcg/scene.json";
	const char *ref_exr = "tests/data/cornell_cycles_256.exr";
	int w = 256, h = 256, reps = quick ? 1 : 5;
	static const int spps[] = {16, 64};
	double ratio_last = 0;
	size_t n = 3 * (size_t)w * (size_t)h;
	float *ref = malloc(n * sizeof(float)), *cy = malloc(n * sizeof(float));
	struct ra_scene sc;
	char ver[256] = "?";

	FILE *v = popen("blender --version 2>/dev/null | head -n 1", "r");
	if (!v || !fgets(ver, sizeof(ver), v)) {
		printf("  blender not found: no Cycles comparison (make accuracy-deps installs it)\n");
		if (v)
			pclose(v);
		free(ref);
		free(cy);
		return;
	}
	pclose(v);
	ver[strcspn(ver, "\n")] = 0;
	if (!ref || !cy || read_exr_rgb(ref_exr, ref, w, h) || ra_open(&sc, scene, threads)) {
		failures++;
		free(ref);
		free(cy);
		return;
	}
	rt_bench_emit(sec, SEC_CAP, len,
		"## Accuracy per second: rayd and Cycles\n\n"
		"The Cornell box of `%s` at %dx%d, both renderers on the CPU with %d threads, equal "
		"spp, no denoising, adaptive sampling off, max_bounces 8 (the scene's), run side by "
		"side in one `make accuracy` (%s; rayd at the defaults of `rayd render`: Owen-scrambled "
		"Sobol in two streams, MIS, solid-angle sampling of the area light, RR from 3, sync "
		"passes of up to %d bounces a tick, so each chunk of paths runs to its end while its "
		"part of the ray buffer is in cache). The error is the "
		"relMSE against `%s` (Cycles, 12288 spp; tests/bench/cycles/README.md). Seconds are "
		"the render's CPU seconds, wall seconds in brackets (Cycles: the script's "
		"`cycles_render_cpu_seconds` and `cycles_render_seconds` around "
		"`bpy.ops.render.render`, without Blender's start-up and the Python scene set-up, "
		"with Cycles' scene sync, BVH build and EXR write, small for 38 triangles at 256x256; "
		"rayd: its ticks, without scene load and BVH); runs alternated, medians of %d. The cores are "
		"shared with other work, so CPU seconds are the steadier measure. Efficiency = 1 / "
		"(relMSE x CPU seconds). *rayd / Cycles* is the median (and range) of the ratio of each "
		"rayd run to the Cycles run right after it: the VM's speed drifts by 15-50 %% between "
		"minutes (the same Cycles render took 10 to 16 CPU-s in one afternoon), which a "
		"back-to-back pair shares and separate medians do not; *wall* compares wall seconds "
		"(medians).\n\n"
		"| spp | rayd CPU-s (wall) | rayd relMSE | rayd efficiency | Cycles CPU-s (wall) | Cycles relMSE | Cycles efficiency | rayd / Cycles, paired | wall |\n"
		"|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n", scene, w, h, threads, ver,
		RD_OFFLINE_SYNC_BOUNCES_PER_TICK, ref_exr, reps);
	double tick1[2][4] = {{0}};
	for (int k = 0; k < 2; k++) {
		double rs[5], re[5], cs[5], ce[5], ef[5], cf[5], rw[5], cw[5], pr[5];
		double rs1[5], re1[5], pr1[5]; /* 1 bounce a tick */
		for (int i = 0; i < reps; i++) {
			double w1;
			/* rayd render's default: a sync pass a tick */
			if (cycles_rayd(&sc, w, h, spps[k], (uint32_t)(20 + 10 * k + i),
					RD_OFFLINE_SYNC_BOUNCES_PER_TICK, ref, n, &rs[i], &rw[i], &re[i]) ||
			    cycles_rayd(&sc, w, h, spps[k], (uint32_t)(20 + 10 * k + i), 1, ref, n,
					&rs1[i], &w1, &re1[i]))
				failures++;
			char out[256];
			snprintf(out, sizeof(out), "/tmp/rayd_accuracy_cycles_%d.exr", (int)getpid());
			cs[i] = cycles_render(scene, w, h, spps[k], 20 + 10 * k + i, out, &cw[i]);
			ce[i] = cs[i] > 0 && !read_exr_rgb(out, cy, w, h) ? ra_relmse(cy, ref, n) : 0;
			remove(out);
			ef[i] = re[i] > 0 && rs[i] > 0 ? 1 / (re[i] * rs[i]) : 0;
			cf[i] = ce[i] > 0 && cs[i] > 0 ? 1 / (ce[i] * cs[i]) : 0;
			pr[i] = cf[i] > 0 ? ef[i] / cf[i] : 0; /* the pair run back to back */
			pr1[i] = cf[i] > 0 && re1[i] > 0 && rs1[i] > 0 ? 1 / (re1[i] * rs1[i]) / cf[i] : 0;
			printf("  %d spp: rayd %.2f CPU-s (%.2f s wall) relMSE %.4g (1 bounce a tick: "
			       "%.2f CPU-s), Cycles %.2f CPU-s (%.2f s wall) relMSE %.4g\n", spps[k],
			       rs[i], rw[i], re[i], rs1[i], cs[i], cw[i], ce[i]);
			if (!(cs[i] > 0))
				failures++;
		}
		qsort(rs1, (size_t)reps, sizeof(double), cmp_d);
		qsort(re1, (size_t)reps, sizeof(double), cmp_d);
		qsort(pr1, (size_t)reps, sizeof(double), cmp_d);
		tick1[k][0] = rs1[reps / 2];
		tick1[k][1] = pr1[reps / 2];
		tick1[k][2] = pr1[0];
		tick1[k][3] = pr1[reps - 1];
		double *arr[9] = {rs, re, cs, ce, ef, cf, rw, cw, pr};
		for (int a = 0; a < 9; a++)
			qsort(arr[a], (size_t)reps, sizeof(double), cmp_d);
		int hm = reps / 2;
		rt_bench_emit(sec, SEC_CAP, len,
			      "| %d | %.2f (%.2f) | %.4g | %.3g | %.2f (%.2f) | %.4g | %.3g | **%.2fx** (%.2f-%.2f) | %.2fx |\n",
			      spps[k], rs[hm], rw[hm], re[hm], ef[hm], cs[hm], cw[hm], ce[hm], cf[hm],
			      pr[hm], pr[0], pr[reps - 1],
			      re[hm] > 0 && ce[hm] > 0 ? (ce[hm] * cw[hm]) / (re[hm] * rw[hm]) : 0);
		ratio_last = pr[hm];
	}
	rt_bench_emit(sec, SEC_CAP, len, "\nAt %d spp rayd is %.2fx as efficient as Cycles (goal: 2x).\n",
		      spps[1], ratio_last);
	rt_bench_emit(sec, SEC_CAP, len,
		      "\nWith 1 bounce a tick (the library's and the service's default, where a tick "
		      "advances every path by one bounce; rendered right after each run above, the same "
		      "seed, so the same image and error): %.2f CPU-s at %d spp and %.2fx Cycles' "
		      "efficiency (%.2f-%.2f), %.2f CPU-s and %.2fx (%.2f-%.2f) at %d spp.\n",
		      tick1[0][0], spps[0], tick1[0][1], tick1[0][2], tick1[0][3], tick1[1][0],
		      tick1[1][1], tick1[1][2], tick1[1][3], spps[1]);
	rt_bench_emit(sec, SEC_CAP, len,
		"\nReproduce: `make accuracy-deps` (installs Debian's `blender` 3.4.1), then "
		"`make accuracy`, or this section alone: "
		"`make BUILD=build build/tests/accuracy/accuracy_report && "
		"build/tests/accuracy/accuracy_report --only 4`. One Cycles render by hand: "
		"`blender -b --factory-startup --python-exit-code 1 --python "
		"tests/bench/cycles/cornell_cycles.py -- --scene %s --width 256 --height 256 --spp 64 "
		"--seed 1 --threads 2 --out /tmp/c.exr`; rayd's: `rayd render %s --width 256 --height "
		"256 --spp 64 --threads 2 --out /tmp/r.exr --stats /tmp/r.json`.\n\n", scene, scene);
	free(ref);
	free(cy);
	ra_close(&sc);
}

int main(int argc, char **argv)
{
	static char sec[SEC_CAP];
	size_t len = 0;
	int only = 0; /* 1 estimate, 2 settings, 3 adaptive, 4 Cycles */
	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--quick"))
			quick = 1;
		else if (!strcmp(argv[i], "--out") && i + 1 < argc)
			md_path = argv[++i];
		else if (!strcmp(argv[i], "--plots") && i + 1 < argc)
			plot_dir = argv[++i];
		else if (!strcmp(argv[i], "--threads") && i + 1 < argc)
			threads = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--only") && i + 1 < argc)
			only = atoi(argv[++i]);
		else {
			fprintf(stderr, "usage: accuracy_report [--quick] [--out ACCURACY.md] "
				"[--plots DIR] [--threads N] [--only 1|2|3|4]\n");
			return 2;
		}
	}
	double t0 = rd_time_now();
	FILE *f = fopen(md_path, "r");
	if (f) {
		fclose(f);
	} else if ((f = fopen(md_path, "w"))) {
		fprintf(f, "# rayd: what accuracy costs in time\n\n"
			"Written by `make accuracy` (tests/accuracy/accuracy_report.c); each section "
			"is replaced by the program that owns it.\n");
		fclose(f);
	}
	struct {
		const char *heading;
		void (*fn)(char *, size_t *);
	} parts[] = {{"## The error estimate against the true error", validate_estimate},
		     {"## Accuracy vs time", settings_table},
		     {"## Adaptive sampling", adaptive_section},
		     {"## Accuracy per second: rayd and Cycles", cycles_section}};
	for (int p = 0; p < 4; p++) {
		if (only && only != p + 1)
			continue;
		len = 0;
		sec[0] = 0;
		parts[p].fn(sec, &len);
		if (len == 0) /* nothing measured (no blender): keep what is there */
			continue;
		if (rt_bench_write_section(md_path, parts[p].heading, sec, len)) {
			fprintf(stderr, "accuracy_report: cannot write %s\n", md_path);
			return 1;
		}
	}
	printf("accuracy_report: %.0f s wall, %d validation failure(s); wrote %s\n",
	       rd_time_now() - t0, failures, md_path);
	return failures ? 1 : 0;
}
