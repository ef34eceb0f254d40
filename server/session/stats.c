/* Tick timing statistics: min / median / p95 / max; the error estimate
 * after the display transform. session/ */
#include <stdlib.h>
#include <string.h>

#include "color/aces.h"
#include "core/image.h"
#include "core/mem.h"
#include "render/accum.h"
#include "session.h"

int rd_tick_stats_push(struct rd_tick_stats *t, double wall_ms, double cpu_ms)
{
	if (t->n == t->cap) {
		size_t nc = t->cap ? 2 * t->cap : 1024;
		double *a = rd_realloc(t->wall_ms, nc * sizeof(double));
		if (!a)
			return -1;
		t->wall_ms = a;
		double *b = rd_realloc(t->cpu_ms, nc * sizeof(double));
		if (!b)
			return -1;
		t->cpu_ms = b;
		t->cap = nc;
	}
	t->wall_ms[t->n] = wall_ms;
	t->cpu_ms[t->n] = cpu_ms;
	t->n++;
	return 0;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

double rd_tick_stats_percentile(const struct rd_tick_stats *t, int which, double p)
{
	double *v, r;
	size_t k;

	if (t->n == 0)
		return 0;
	v = rd_malloc(t->n * sizeof(double));
	if (!v)
		return 0;
	memcpy(v, which ? t->cpu_ms : t->wall_ms, t->n * sizeof(double));
	qsort(v, t->n, sizeof(double), cmp_double);
	/* nearest rank */
	k = (size_t)(p / 100.0 * (double)t->n + 0.5);
	if (k > 0)
		k--;
	if (k >= t->n)
		k = t->n - 1;
	r = v[k];
	rd_free(v);
	return r;
}

void rd_tick_stats_release(struct rd_tick_stats *t)
{
	rd_free(t->wall_ms);
	rd_free(t->cpu_ms);
	memset(t, 0, sizeof(*t));
}

enum rd_status rd_session_relmse_display(const struct rd_accum *a, float display_scale,
					 enum rd_color_space space, enum rd_display dsp,
					 double *out, struct rd_error *err)
{
	size_t n = (size_t)a->width * (size_t)a->height;
	struct rd_display_params dp;
	struct rd_aces aces;
	enum rd_status st;
	float *buf;

	*out = 0;
	rd_display_params_default(dsp, &dp);
	dp.exposure = display_scale;
	if ((st = rd_aces_init(&aces, space, &dp, err)))
		return st;
	buf = rd_malloc(9 * n * sizeof(float));
	if (!buf)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for the display error");
	float *ma = buf, *mb = buf + 3 * n, *m = buf + 6 * n;
	rd_accum_half_means(a, ma, mb);
	rd_accum_mean(a, m);
	/* the transform in place, one image at a time */
	for (int k = 0; k < 3 && !st; k++) {
		struct rd_image_view v = {a->width, a->height, 3 * sizeof(float) * (size_t)a->width,
					  RD_PIXEL_RGB32F, buf + 3 * n * (size_t)k};
		st = rd_aces_image(&aces, &v, &v, err);
	}
	if (!st) {
		double sum = 0;
		for (size_t i = 0; i < n; i++) {
			double w = rd_accum_half_weight(a, i);
			if (w <= 0)
				continue;
			for (int c = 0; c < 3; c++) {
				size_t j = 3 * i + (size_t)c;
				double d = (double)ma[j] - mb[j];
				sum += w * d * d / ((double)m[j] * m[j] + 0.01);
			}
		}
		*out = n ? sum / (3.0 * (double)n) : 0;
	}
	rd_free(buf);
	return st;
}
