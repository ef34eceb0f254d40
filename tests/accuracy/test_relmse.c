/* The relMSE estimate against the true error: builtin:cornell at 32x32,
 * renders of 16 and 64 spp against a reference of 16x the larger count
 * (the rule), both samplers. relMSE = mean over pixels and
 * channels of (x - ref)^2 / (ref^2 + 0.01); the estimate puts the
 * per-pixel variance of the mean in place of the squared error.
 * Independent random samples: within a factor 1.5 of the truth (issue 7's
 * criterion; measured 0.71 at 16 spp, 1.07 at 64). Owen-scrambled Sobol
 * (the default) converges faster than 1/N, so the sample variance
 * overstates its error (measured 1.73x and 2.35x): there the estimate is
 * checked as an upper bound only, until a two-stream estimator (halves
 * with independent scrambles) replaces it. */
#include "../unit/test.h"
#include "lib_render.h"

static double true_relmse(const struct rt_image *a, const struct rt_image *ref)
{
	double s = 0;
	size_t n = 3 * (size_t)a->width * (size_t)a->height;
	for (size_t i = 0; i < n; i++) {
		double d = a->mean[i] - ref->mean[i];
		s += d * d / (ref->mean[i] * ref->mean[i] + 0.01);
	}
	return s / (double)n;
}

static double estimate(const struct rt_image *a)
{
	double s = 0;
	size_t n = 3 * (size_t)a->width * (size_t)a->height;
	for (size_t i = 0; i < n; i++)
		s += a->var[i] / (a->mean[i] * a->mean[i] + 0.01);
	return s / (double)n;
}

static void estimate_tracks_truth(enum rd_sampler_kind sk, const char *name, int bound_only)
{
	struct rd_render_settings set;
	struct rt_image ref;
	rd_render_settings_default(&set);
	set.width = set.height = 32;
	set.sampler = sk;
	set.seed = 99;
	if (rt_render("builtin:cornell", &set, 2, 16 * 64, &ref) != 0) {
		CHECK(0);
		return;
	}
	static const int spps[] = {16, 64};
	for (size_t k = 0; k < 2; k++) {
		struct rt_image img;
		set.seed = (uint32_t)(7 + k);
		if (rt_render("builtin:cornell", &set, 2, spps[k], &img) != 0) {
			CHECK(0);
			continue;
		}
		/* the reference's own variance (1/16 of the image's at 64 spp)
		 * is in the measured error: take it out */
		double t = true_relmse(&img, &ref) - estimate(&ref), e = estimate(&img);
		printf("  %s, %d spp: estimate %.4g, true %.4g, ratio %.2f\n", name, spps[k], e, t, e / t);
		if (bound_only)
			CHECK(e >= t && e / t <= 4);
		else
			CHECK(e / t <= 1.5 && t / e <= 1.5);
		rt_image_release(&img);
	}
	rt_image_release(&ref);
}

static void random_sampler(void) { estimate_tracks_truth(RD_SAMPLER_RANDOM, "random", 0); }
static void sobol_sampler_bound(void) { estimate_tracks_truth(RD_SAMPLER_SOBOL, "sobol", 1); }

int main(void)
{
	RUN(random_sampler);
	RUN(sobol_sampler_bound);
	TEST_MAIN_END();
}
