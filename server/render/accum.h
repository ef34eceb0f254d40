/* Per-pixel accumulation: sum and sum of squares of radiance per channel in
 * double (1e6 spp still adds up) and the sample count, and the same sum and
 * count for half B of the samples (the odd sample indices: the renderer
 * draws them from a second, independently scrambled stream), so the
 * difference of the two half means measures the error of the mean, QMC
 * convergence included. render/ */
#ifndef RD_RENDER_ACCUM_H
#define RD_RENDER_ACCUM_H

#include <stddef.h>
#include <stdint.h>

#include "core/err.h"
#include "core/vec.h"

struct rd_accum {
	int width, height;
	double *sum;   /* 3 per pixel */
	double *sumsq; /* 3 per pixel */
	uint32_t *count;
	/* half B: the samples of odd index (half A is the rest: sum - sum_b,
	 * count - count_b) */
	double *sum_b;   /* 3 per pixel */
	uint32_t *count_b;
	/* first-hit AOVs, when asked for (rd_accum_enable_aovs): sums of
	 * albedo RGB, world shading normal XYZ and distance along the camera
	 * ray, per pixel; aov_hits counts the samples that hit a surface */
	float *aov;        /* RD_AOV_N per pixel, or NULL */
	uint32_t *aov_hits;
};

enum { RD_AOV_ALBEDO = 0, RD_AOV_NORMAL = 3, RD_AOV_DEPTH = 6, RD_AOV_N = 7 };

enum rd_status rd_accum_init(struct rd_accum *a, int width, int height, struct rd_error *err);
void rd_accum_release(struct rd_accum *a);
void rd_accum_clear(struct rd_accum *a);
/* Allocates the AOV sums (idempotent). */
enum rd_status rd_accum_enable_aovs(struct rd_accum *a, struct rd_error *err);

/* Adds one sample's first hit to the AOV sums (no-op without AOVs). */
static inline void rd_accum_add_aov(struct rd_accum *a, uint32_t px, rd_vec3 albedo,
				    rd_vec3 normal, float depth)
{
	if (!a->aov)
		return;
	float *o = a->aov + RD_AOV_N * (size_t)px;
	o[0] += albedo.x; o[1] += albedo.y; o[2] += albedo.z;
	o[3] += normal.x; o[4] += normal.y; o[5] += normal.z;
	o[6] += depth;
	a->aov_hits[px]++;
}

/* Reads the AOVs out: albedo (3 a pixel) and normal (3) are means over all
 * samples (misses count as 0, so edges are antialiased); depth (1) is the
 * mean over the samples that hit, +inf where none did. Any pointer may be
 * NULL. Without AOVs every value is 0 (depth +inf). */
void rd_accum_aovs(const struct rd_accum *a, float *albedo, float *normal, float *depth);

/* Fetches the first line of each of pixel px's sums that rd_accum_add_half
 * writes (the pixels of a tile row lie side by side, so a row's next
 * pixel fetches most of the rest). always_inline: GCC finds a function
 * that only prefetches free of side effects and deletes its calls unless
 * it was inlined first. */
static inline __attribute__((always_inline)) void rd_accum_prefetch(const struct rd_accum *a,
								    uint32_t px)
{
	__builtin_prefetch(a->sum + 3 * (size_t)px, 1);
	__builtin_prefetch(a->sumsq + 3 * (size_t)px, 1);
	__builtin_prefetch(a->sum_b + 3 * (size_t)px, 1);
	__builtin_prefetch(a->count + px, 1);
	__builtin_prefetch(a->count_b + px, 1);
}

/* Adds one sample to pixel px; half 1 (an odd sample index) also goes to
 * half B. */
static inline void rd_accum_add_half(struct rd_accum *a, uint32_t px, int half, rd_vec3 l)
{
	double *s = a->sum + 3 * (size_t)px, *q = a->sumsq + 3 * (size_t)px;
	s[0] += l.x; s[1] += l.y; s[2] += l.z;
	q[0] += (double)l.x * l.x; q[1] += (double)l.y * l.y; q[2] += (double)l.z * l.z;
	a->count[px]++;
	if (half) {
		double *b = a->sum_b + 3 * (size_t)px;
		b[0] += l.x; b[1] += l.y; b[2] += l.z;
		a->count_b[px]++;
	}
}

/* rd_accum_add_half of a sample known ahead: s3 its value and q3 its
 * squares, in double (the same sums, without the conversions). */
static inline void rd_accum_add_const(struct rd_accum *a, uint32_t px, int half,
				      const double s3[3], const double q3[3])
{
	double *s = a->sum + 3 * (size_t)px, *q = a->sumsq + 3 * (size_t)px;
	s[0] += s3[0]; s[1] += s3[1]; s[2] += s3[2];
	q[0] += q3[0]; q[1] += q3[1]; q[2] += q3[2];
	a->count[px]++;
	if (half) {
		double *b = a->sum_b + 3 * (size_t)px;
		b[0] += s3[0]; b[1] += s3[1]; b[2] += s3[2];
		a->count_b[px]++;
	}
}

/* Adds one sample, alternating halves by the pixel's count (the sample
 * index, where every sample of a pixel is deposited in order). */
static inline void rd_accum_add(struct rd_accum *a, uint32_t px, rd_vec3 l)
{
	rd_accum_add_half(a, px, (int)(a->count[px] & 1u), l);
}

/* The two-stream estimate of pixel px's squared error of the mean, per
 * channel, relative: (mA - mB)^2 nA nB / n^2 / (m^2 + 0.01), summed over
 * the three channels. With independent halves E[(mA - mB)^2] = Var(mA) +
 * Var(mB), so this is an unbiased estimate of the variance of the mean
 * whatever the sequence's convergence rate. Returns 0 where a half is
 * empty (no estimate). */
static inline double rd_accum_pixel_relerr(const struct rd_accum *a, size_t px)
{
	double n = a->count[px], nb = a->count_b[px], na = n - nb;
	if (na < 1 || nb < 1)
		return 0;
	const double *s = a->sum + 3 * px, *b = a->sum_b + 3 * px;
	double w = na * nb / (n * n), e = 0;
	for (int c = 0; c < 3; c++) {
		double mb = b[c] / nb, ma = (s[c] - b[c]) / na, m = s[c] / n, d = ma - mb;
		e += w * d * d / (m * m + 0.01);
	}
	return e;
}

/* Writes the per-pixel mean (3 floats a pixel, row 0 at the top) into rgb;
 * pixels with no sample are 0. */
void rd_accum_mean(const struct rd_accum *a, float *rgb);
/* Writes the per-pixel variance of the mean (3 floats a pixel): the sample
 * variance (n - 1 denominator) divided by n; 0 where n < 2. */
void rd_accum_variance_of_mean(const struct rd_accum *a, float *rgb);
/* The estimated relative MSE of the mean image: over pixels and channels,
 * the mean of the two-stream error (rd_accum_pixel_relerr) — the usual
 * relMSE, (x - ref)^2 / (ref^2 + 0.01), with the squared difference of
 * the half means standing in for the squared error. Pixels with an empty
 * half count as 0 (no estimate). Within 1.5x of the true error for Sobol
 * and random samples (tests/accuracy/test_relmse.c). */
double rd_accum_relmse_estimate(const struct rd_accum *a);
/* The older estimate from the per-pixel sample variance, var_of_mean /
 * (mean^2 + 0.01): right for independent samples, 1.7-2.4x too high for
 * Owen-scrambled Sobol (it ignores their negative correlation). */
double rd_accum_relmse_estimate_iid(const struct rd_accum *a);
/* Writes the means of half A and half B (3 floats a pixel each; a pixel
 * with an empty half gets the full mean there), for an error estimate
 * after a display transform: relMSE of D(A) against D(B), times the
 * weight nA nB / n^2 (rd_accum_half_weight). */
void rd_accum_half_means(const struct rd_accum *a, float *mean_a, float *mean_b);
/* nA nB / n^2 of pixel px (0 where a half is empty). */
static inline double rd_accum_half_weight(const struct rd_accum *a, size_t px)
{
	double n = a->count[px], nb = a->count_b[px], na = n - nb;
	return na >= 1 && nb >= 1 ? na * nb / (n * n) : 0.0;
}
/* min and mean of the per-pixel sample counts. */
void rd_accum_spp(const struct rd_accum *a, uint32_t *min, double *mean);

#endif
