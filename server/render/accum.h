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
};

enum rd_status rd_accum_init(struct rd_accum *a, int width, int height, struct rd_error *err);
void rd_accum_release(struct rd_accum *a);
void rd_accum_clear(struct rd_accum *a);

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
/* min and mean of the per-pixel sample counts. */
void rd_accum_spp(const struct rd_accum *a, uint32_t *min, double *mean);

#endif
