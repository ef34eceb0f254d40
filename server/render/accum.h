/* Per-pixel accumulation: sum and sum of squares of radiance per channel in
 * double (1e6 spp still adds up) and the sample count. render/ */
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

static inline void rd_accum_add(struct rd_accum *a, uint32_t px, rd_vec3 l)
{
	double *s = a->sum + 3 * (size_t)px, *q = a->sumsq + 3 * (size_t)px;
	s[0] += l.x; s[1] += l.y; s[2] += l.z;
	q[0] += (double)l.x * l.x; q[1] += (double)l.y * l.y; q[2] += (double)l.z * l.z;
	a->count[px]++;
}

/* Writes the per-pixel mean (3 floats a pixel, row 0 at the top) into rgb;
 * pixels with no sample are 0. */
void rd_accum_mean(const struct rd_accum *a, float *rgb);
/* Writes the per-pixel variance of the mean (3 floats a pixel): the sample
 * variance (n - 1 denominator) divided by n; 0 where n < 2. */
void rd_accum_variance_of_mean(const struct rd_accum *a, float *rgb);
/* The estimated relative MSE of the mean image: over pixels and channels,
 * the mean of var_of_mean / (mean^2 + 0.01) — the usual relMSE with the
 * per-pixel variance of the mean standing in for the squared error.
 * Pixels with fewer than 2 samples count as 0 (no estimate). */
double rd_accum_relmse_estimate(const struct rd_accum *a);
/* min and mean of the per-pixel sample counts. */
void rd_accum_spp(const struct rd_accum *a, uint32_t *min, double *mean);

#endif
