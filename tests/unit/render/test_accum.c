/* Accumulation: mean and variance of the mean, counts, and precision at
 * a million samples. */
#include "../test.h"

#include "render/accum.h"

static void mean_and_variance(void)
{
	struct rd_accum a;
	struct rd_error err;
	float m[6], v[6];
	CHECK(rd_accum_init(&a, 2, 1, &err) == RD_OK);
	rd_accum_add(&a, 0, rd_v3(1, 2, 3));
	rd_accum_add(&a, 0, rd_v3(3, 2, 1));
	rd_accum_add(&a, 0, rd_v3(2, 2, 5));
	rd_accum_mean(&a, m);
	rd_accum_variance_of_mean(&a, v);
	CHECK_NEAR(m[0], 2.0, 1e-7);
	CHECK_NEAR(m[2], 3.0, 1e-7);
	/* sample variance of (1,3,2) = 1, of the mean = 1/3 */
	CHECK_NEAR(v[0], 1.0 / 3.0, 1e-7);
	CHECK_NEAR(v[1], 0.0, 1e-7);
	CHECK_NEAR(v[2], 4.0 / 3.0, 1e-6);
	/* the untouched pixel */
	CHECK(m[3] == 0 && v[3] == 0 && a.count[1] == 0);
	uint32_t lo;
	double mean;
	rd_accum_spp(&a, &lo, &mean);
	CHECK(lo == 0);
	CHECK_NEAR(mean, 1.5, 1e-12);
	rd_accum_release(&a);
}

/* A float accumulator would stall at 2^24 / 1e6; double keeps the mean of a
 * million samples of 0.1 + 1e-7 k exact to 1e-9 relative. */
static void million_samples_add_up(void)
{
	struct rd_accum a;
	struct rd_error err;
	float m[3];
	double expect = 0;
	CHECK(rd_accum_init(&a, 1, 1, &err) == RD_OK);
	for (int k = 0; k < 1000000; k++) {
		float x = 0.1f + 1e-7f * (float)(k % 1000);
		rd_accum_add(&a, 0, rd_v3(x, 1000.0f, 1e-4f));
		expect += x;
	}
	rd_accum_mean(&a, m);
	CHECK_NEAR(m[0], expect / 1e6, 1e-7);
	CHECK_NEAR(m[1], 1000.0, 1e-4);
	CHECK_NEAR(m[2], 1e-4, 1e-11);
	CHECK(a.count[0] == 1000000);
	rd_accum_clear(&a);
	CHECK(a.count[0] == 0 && a.sum[0] == 0);
	rd_accum_release(&a);
}

/* relMSE estimate: one pixel of samples 1 and 3 (mean 2, sample variance
 * 2, variance of the mean 1) gives 1 / (4 + 0.01) per channel; a pixel of
 * one sample adds 0; the mean is over all pixels and channels. */
static void relmse_estimate(void)
{
	struct rd_accum a;
	struct rd_error err;
	CHECK(rd_accum_init(&a, 2, 1, &err) == RD_OK);
	rd_accum_add(&a, 0, rd_v3(1, 1, 1));
	rd_accum_add(&a, 0, rd_v3(3, 3, 3));
	rd_accum_add(&a, 1, rd_v3(5, 5, 5));
	CHECK_NEAR(rd_accum_relmse_estimate(&a), (3 * (1.0 / 4.01)) / 6.0, 1e-12);
	rd_accum_clear(&a);
	CHECK(rd_accum_relmse_estimate(&a) == 0);
	rd_accum_release(&a);
}

/* AOVs exist only when asked for, and average over every sample. */
static void aovs(void)
{
	struct rd_accum a;
	struct rd_error err;
	float alb[3], nrm[3], dep[1];
	CHECK(rd_accum_init(&a, 1, 1, &err) == RD_OK);
	rd_accum_add_aov(&a, 0, rd_v3(1, 1, 1), rd_v3(0, 1, 0), 2); /* no AOVs: ignored */
	CHECK(rd_accum_enable_aovs(&a, &err) == RD_OK);
	rd_accum_add(&a, 0, rd_v3(0, 0, 0));
	rd_accum_add(&a, 0, rd_v3(0, 0, 0));
	rd_accum_add_aov(&a, 0, rd_v3(0.5f, 0.2f, 0.1f), rd_v3(0, 1, 0), 3);
	rd_accum_aovs(&a, alb, nrm, dep);
	CHECK_NEAR(alb[0], 0.25, 1e-7);   /* one hit of two samples */
	CHECK_NEAR(nrm[1], 0.5, 1e-7);
	CHECK_NEAR(dep[0], 3, 1e-7);      /* depth: over the hits */
	rd_accum_release(&a);
}

int main(void)
{
	RUN(mean_and_variance);
	RUN(million_samples_add_up);
	RUN(relmse_estimate);
	RUN(aovs);
	TEST_MAIN_END();
}
