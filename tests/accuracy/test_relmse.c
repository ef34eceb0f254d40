/* The relMSE estimate against the true error, adaptive sampling and the
 * light strategies — the small, fast version of `make accuracy`
 * (tests/accuracy/accuracy_report.c runs the full-size one).
 * relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + 0.01).
 * The estimate (rd_accum_relmse_estimate) compares the means of the two
 * sample halves, drawn from independently scrambled streams, so it sees
 * the real convergence of Owen-scrambled Sobol; the older estimate from
 * the per-pixel sample variance overstated it 1.7-2.4x. The same holds
 * after the display transform (relmse_estimate_display). Issue 7's
 * criterion: within a factor 1.5 of the truth, against references of at
 * least 16x the samples. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../unit/test.h"
#include "accuracy/lib_acc.h"
#include "color/aces.h"
#include "core/image.h"
#include "lib_render.h"
#include "session/session.h"

#define SHARED_SCENE "../shared/scenes/cornell-box/CornellBox-Glossy.obj"

/* relMSE after the SDR sRGB display transform at the scene's exposure. */
static double display_relmse(const float *x, const float *ref, int w, int h,
			     const struct rd_scene *sc)
{
	struct rd_display_params dp;
	struct rd_aces aces;
	struct rd_error err;
	size_t n = 3 * (size_t)w * (size_t)h;
	float *a = malloc(n * sizeof(float)), *b = malloc(n * sizeof(float));
	double r = -1;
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
	double e = -1;
	if (rd_session_relmse_display(rd_renderer_accum(r), rd_camera_exposure_scale(&sc->camera),
				      sc->space, RD_DISPLAY_SDR_SRGB, &e, &err))
		return -1;
	return e;
}

static void settings(struct rd_render_settings *set, int size, enum rd_sampler_kind sk)
{
	rd_render_settings_default(set);
	set->width = set->height = size;
	set->sampler = sk;
}

/* Renders the reference (seed 99) and the images (seeds 7, 8, ...) and
 * checks estimate / truth, the reference's own error taken out. */
static void estimate_tracks_truth(const char *spec, enum rd_sampler_kind sk, int size,
				  const int *spps, int nspp)
{
	struct ra_scene sc;
	struct rd_render_settings set;
	if (ra_open(&sc, spec, 2)) {
		CHECK(0);
		return;
	}
	settings(&set, size, sk);
	set.seed = 99;
	int refspp = 16 * spps[nspp - 1];
	struct rd_renderer *rr = ra_render(&sc, &set, &(struct ra_opts){.spp = refspp});
	float *ref = rr ? ra_mean(rr) : NULL;
	if (!ref) {
		CHECK(0);
		rd_renderer_destroy(rr);
		ra_close(&sc);
		return;
	}
	double ref_err = rd_accum_relmse_estimate(rd_renderer_accum(rr));
	double ref_derr = display_estimate(rr, sc.scene);
	size_t n = 3 * (size_t)size * (size_t)size;
	for (int k = 0; k < nspp; k++) {
		set.seed = (uint32_t)(7 + k);
		struct rd_renderer *r = ra_render(&sc, &set, &(struct ra_opts){.spp = spps[k]});
		float *m = r ? ra_mean(r) : NULL;
		if (!m) {
			CHECK(0);
			rd_renderer_destroy(r);
			continue;
		}
		double t = ra_relmse(m, ref, n) - ref_err;
		double e = rd_accum_relmse_estimate(rd_renderer_accum(r));
		double iid = rd_accum_relmse_estimate_iid(rd_renderer_accum(r));
		double dt = display_relmse(m, ref, size, size, sc.scene) - ref_derr;
		double de = display_estimate(r, sc.scene);
		printf("  %s %s %dx%d, %d spp (ref %d): estimate %.4g, true %.4g, ratio %.2f "
		       "(variance-based %.2f); after the display transform %.2f\n", spec,
		       sk == RD_SAMPLER_SOBOL ? "sobol" : "random", size, size, spps[k], refspp, e, t,
		       e / t, iid / t, de / dt);
		CHECK(t > 0 && e / t <= 1.5 && t / e <= 1.5);
		CHECK(dt > 0 && de / dt <= 1.5 && dt / de <= 1.5);
		free(m);
		rd_renderer_destroy(r);
	}
	free(ref);
	rd_renderer_destroy(rr);
	ra_close(&sc);
}

static void cornell_sobol(void)
{
	static const int spps[] = {16, 64, 256};
	estimate_tracks_truth("builtin:cornell", RD_SAMPLER_SOBOL, 32, spps, 3);
}

static void cornell_random(void)
{
	static const int spps[] = {16, 64};
	estimate_tracks_truth("builtin:cornell", RD_SAMPLER_RANDOM, 32, spps, 2);
}

static void shared_scene_sobol(void)
{
	static const int spps[] = {16, 64};
	estimate_tracks_truth(SHARED_SCENE, RD_SAMPLER_SOBOL, 32, spps, 2);
}

/* Adaptive sampling toward a target: on a scene whose noise is uneven (a
 * glossy box lit by a small light) fewer samples reach the target than
 * uniform sampling needs, the result is within 1.5x of the target in true
 * error, and its mean agrees with the reference's (no bias beyond
 * noise). Same seed: bit-identical on 1 and 2 threads. */
static void adaptive(void)
{
	struct ra_scene sc;
	struct rd_render_settings set;
	const double target = 2e-3;
	if (ra_open(&sc, SHARED_SCENE, 2)) {
		CHECK(0);
		return;
	}
	settings(&set, 32, RD_SAMPLER_SOBOL);
	set.regen = RD_REGEN_CONTINUOUS;
	set.seed = 99;
	struct rd_renderer *rr = ra_render(&sc, &set, &(struct ra_opts){.spp = 4096});
	float *ref = rr ? ra_mean(rr) : NULL;
	size_t n = 3 * 32 * 32;
	double ref_err = rr ? rd_accum_relmse_estimate(rd_renderer_accum(rr)) : 0;

	/* both stop once the estimate reaches the target (the rule of rayd
	 * render and the service) */
	set.seed = 5;
	struct rd_renderer *ru = ra_render(&sc, &set, &(struct ra_opts){.spp = 100000, .stop_error = target});
	double uniform_spp = 0;
	if (ru) {
		struct rd_render_counters c;
		rd_renderer_counters(ru, &c);
		uniform_spp = (double)c.paths / (32.0 * 32.0);
	}

	set.target_error = target;
	struct rd_renderer *ra = ra_render(&sc, &set, &(struct ra_opts){.spp = 100000, .stop_error = target});
	float *ma = ra ? ra_mean(ra) : NULL;
	if (!ref || !ma || !ru) {
		CHECK(0);
	} else {
		struct rd_render_counters c;
		rd_renderer_counters(ra, &c);
		double adaptive_spp = (double)c.paths / (32.0 * 32.0);
		double est = rd_accum_relmse_estimate(rd_renderer_accum(ra));
		double t = ra_relmse(ma, ref, n) - ref_err;
		double bias = ra_mean_ratio(ma, ref, n);
		printf("  adaptive to %.g: %.0f spp (uniform %.0f, %.2fx fewer), estimate %.3g, "
		       "true %.3g, mean %+.3f %%\n", target, adaptive_spp, uniform_spp,
		       uniform_spp / adaptive_spp, est, t, 100 * bias);
		CHECK(adaptive_spp < uniform_spp / 1.5);
		CHECK(t < 1.5 * target);
		CHECK(fabs(bias) < 0.01);
	}

	/* the same seed on one thread */
	struct ra_scene sc1;
	if (ra && !ra_open(&sc1, SHARED_SCENE, 1)) {
		struct rd_renderer *r1 = ra_render(&sc1, &set, &(struct ra_opts){.spp = 100000, .stop_error = target});
		const struct rd_accum *a = rd_renderer_accum(ra), *b = r1 ? rd_renderer_accum(r1) : NULL;
		CHECK(b && !memcmp(a->sum, b->sum, n * sizeof(double)) &&
		      !memcmp(a->count, b->count, 32 * 32 * sizeof(uint32_t)));
		rd_renderer_destroy(r1);
		ra_close(&sc1);
	} else {
		CHECK(0);
	}
	free(ref);
	free(ma);
	rd_renderer_destroy(rr);
	rd_renderer_destroy(ru);
	rd_renderer_destroy(ra);
	ra_close(&sc);
}

/* NEE only and BSDF sampling only converge to the MIS image (block
 * z-test; the Cornell box's one area light is found by both). */
static void light_strategies_agree(void)
{
	struct rd_render_settings set;
	struct rt_image mis, other;
	settings(&set, 32, RD_SAMPLER_SOBOL);
	if (rt_render("builtin:cornell", &set, 2, 256, &mis)) {
		CHECK(0);
		return;
	}
	for (int l = RD_LIGHTS_NEE; l <= RD_LIGHTS_BSDF; l++) {
		set.lights = (enum rd_light_strategy)l;
		set.seed = (uint32_t)(3 + l);
		if (rt_render("builtin:cornell", &set, 2, 256, &other)) {
			CHECK(0);
			continue;
		}
		double worst;
		int bad = rt_compare_blocks(&mis, &other, 8, 8, rt_bonferroni_z(0.001, 48), &worst);
		printf("  %s vs mis: worst block |z| %.2f\n", l == RD_LIGHTS_NEE ? "nee" : "bsdf", worst);
		CHECK(bad == 0);
		rt_image_release(&other);
	}
	rt_image_release(&mis);
}

int main(void)
{
	RUN(cornell_sobol);
	RUN(cornell_random);
	RUN(shared_scene_sobol);
	RUN(adaptive);
	RUN(light_strategies_agree);
	TEST_MAIN_END();
}
