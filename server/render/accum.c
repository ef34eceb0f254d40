/* Accumulation buffers and their read-out. render/ */
#include "accum.h"

#include <math.h>
#include <string.h>

#include "core/mem.h"

enum rd_status rd_accum_init(struct rd_accum *a, int width, int height, struct rd_error *err)
{
	size_t n = (size_t)width * (size_t)height;
	memset(a, 0, sizeof(*a));
	a->sum = rd_calloc(3 * n, sizeof(double));
	a->sumsq = rd_calloc(3 * n, sizeof(double));
	a->count = rd_calloc(n, sizeof(uint32_t));
	a->sum_b = rd_calloc(3 * n, sizeof(double));
	a->count_b = rd_calloc(n, sizeof(uint32_t));
	if (!a->sum || !a->sumsq || !a->count || !a->sum_b || !a->count_b) {
		rd_accum_release(a);
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for a %dx%d accumulation",
				    width, height);
	}
	a->width = width;
	a->height = height;
	return RD_OK;
}

enum rd_status rd_accum_enable_aovs(struct rd_accum *a, struct rd_error *err)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	if (a->aov)
		return RD_OK;
	a->aov = rd_calloc(RD_AOV_N * n, sizeof(float));
	a->aov_hits = rd_calloc(n, sizeof(uint32_t));
	if (!a->aov || !a->aov_hits) {
		rd_free(a->aov);
		rd_free(a->aov_hits);
		a->aov = NULL;
		a->aov_hits = NULL;
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for %dx%d AOVs", a->width,
				    a->height);
	}
	return RD_OK;
}

void rd_accum_aovs(const struct rd_accum *a, float *albedo, float *normal, float *depth)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	for (size_t i = 0; i < n; i++) {
		const float *o = a->aov ? a->aov + RD_AOV_N * i : NULL;
		float inv = o && a->count[i] ? 1.0f / (float)a->count[i] : 0.0f;
		for (int c = 0; c < 3; c++) {
			if (albedo)
				albedo[3 * i + (size_t)c] = o ? o[RD_AOV_ALBEDO + c] * inv : 0.0f;
			if (normal)
				normal[3 * i + (size_t)c] = o ? o[RD_AOV_NORMAL + c] * inv : 0.0f;
		}
		if (depth)
			depth[i] = o && a->aov_hits[i] ? o[RD_AOV_DEPTH] / (float)a->aov_hits[i]
						      : INFINITY;
	}
}

void rd_accum_release(struct rd_accum *a)
{
	rd_free(a->aov);
	rd_free(a->aov_hits);
	rd_free(a->sum);
	rd_free(a->sumsq);
	rd_free(a->count);
	rd_free(a->sum_b);
	rd_free(a->count_b);
	memset(a, 0, sizeof(*a));
}

void rd_accum_clear(struct rd_accum *a)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	memset(a->sum, 0, 3 * n * sizeof(double));
	memset(a->sumsq, 0, 3 * n * sizeof(double));
	memset(a->count, 0, n * sizeof(uint32_t));
	memset(a->sum_b, 0, 3 * n * sizeof(double));
	memset(a->count_b, 0, n * sizeof(uint32_t));
	if (a->aov) {
		memset(a->aov, 0, RD_AOV_N * n * sizeof(float));
		memset(a->aov_hits, 0, n * sizeof(uint32_t));
	}
}

void rd_accum_mean(const struct rd_accum *a, float *rgb)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	for (size_t i = 0; i < n; i++) {
		double inv = a->count[i] ? 1.0 / a->count[i] : 0.0;
		for (int c = 0; c < 3; c++)
			rgb[3 * i + (size_t)c] = (float)(a->sum[3 * i + (size_t)c] * inv);
	}
}

void rd_accum_variance_of_mean(const struct rd_accum *a, float *rgb)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	for (size_t i = 0; i < n; i++) {
		double k = a->count[i];
		for (int c = 0; c < 3; c++) {
			double v = 0;
			if (k >= 2) {
				double m = a->sum[3 * i + (size_t)c] / k;
				v = (a->sumsq[3 * i + (size_t)c] - k * m * m) / (k - 1) / k;
				if (v < 0)
					v = 0;
			}
			rgb[3 * i + (size_t)c] = (float)v;
		}
	}
}

void rd_accum_spp(const struct rd_accum *a, uint32_t *min, double *mean)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	uint32_t lo = UINT32_MAX;
	double sum = 0;
	for (size_t i = 0; i < n; i++) {
		if (a->count[i] < lo)
			lo = a->count[i];
		sum += a->count[i];
	}
	*min = n ? lo : 0;
	*mean = n ? sum / (double)n : 0;
}

double rd_accum_relmse_estimate(const struct rd_accum *a)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	double sum = 0;
	for (size_t i = 0; i < n; i++)
		sum += rd_accum_pixel_relerr(a, i);
	return n ? sum / (3.0 * (double)n) : 0.0;
}

void rd_accum_half_means(const struct rd_accum *a, float *mean_a, float *mean_b)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	for (size_t i = 0; i < n; i++) {
		double k = a->count[i], kb = a->count_b[i], ka = k - kb;
		for (int c = 0; c < 3; c++) {
			double s = a->sum[3 * i + (size_t)c], sb = a->sum_b[3 * i + (size_t)c];
			double m = k > 0 ? s / k : 0;
			mean_a[3 * i + (size_t)c] = (float)(ka > 0 ? (s - sb) / ka : m);
			mean_b[3 * i + (size_t)c] = (float)(kb > 0 ? sb / kb : m);
		}
	}
}

double rd_accum_relmse_estimate_iid(const struct rd_accum *a)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	double sum = 0;
	for (size_t i = 0; i < n; i++) {
		double k = a->count[i];
		if (k < 2)
			continue;
		for (int c = 0; c < 3; c++) {
			double m = a->sum[3 * i + (size_t)c] / k;
			double v = (a->sumsq[3 * i + (size_t)c] - k * m * m) / (k - 1) / k;
			sum += (v > 0 ? v : 0) / (m * m + 0.01);
		}
	}
	return n ? sum / (3.0 * (double)n) : 0.0;
}
