/* Tick timing statistics: min / median / p95 / max. session/ */
#include <stdlib.h>
#include <string.h>

#include "core/mem.h"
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
