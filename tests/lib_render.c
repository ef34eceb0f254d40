/* Test helpers: render to an image, block z-tests. */
#include "lib_render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/mem.h"
#include "core/pool.h"
#include "core/time.h"
#include "scene/accel.h"
#include "scene/scene.h"

int rt_render(const char *spec, const struct rd_render_settings *s, int threads, int spp,
	      struct rt_image *out)
{
	struct rd_error err = {0};
	struct rd_scene *scene = NULL;
	int rc;

	memset(out, 0, sizeof(*out));
	if (rd_scene_load(spec, &scene, &err)) {
		printf("  scene load failed: %s\n", err.msg);
		return -1;
	}
	rc = rt_render_scene(scene, s, threads, spp, out);
	rd_scene_destroy(scene);
	return rc;
}

int rt_render_scene(const struct rd_scene *scene, const struct rd_render_settings *s, int threads,
		    int spp, struct rt_image *out)
{
	struct rd_error err = {0};
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *pool = NULL;
	struct rd_renderer *r = NULL;
	int rc = -1;

	memset(out, 0, sizeof(*out));
	if (rd_rtdevice_create(&dev, threads, &err) ||
	    rd_accel_build(dev, scene, &accel, &err) || rd_pool_create(&pool, threads, &err) ||
	    rd_renderer_create(&r, scene, accel, s, &err)) {
		printf("  render setup failed: %s\n", err.msg);
		goto out;
	}
	uint64_t npix = (uint64_t)s->width * (uint64_t)s->height;
	double t0 = rd_time_now();
	for (;;) {
		int allow = s->regen == RD_REGEN_SYNC ? rd_renderer_passes(r) < (uint64_t)spp
						      : rd_renderer_started(r) < (uint64_t)spp * npix;
		if (!allow && rd_renderer_alive(r) == 0)
			break;
		rd_renderer_tick(r, pool, allow);
	}
	out->seconds = rd_time_now() - t0;
	const struct rd_accum *a = rd_renderer_accum(r);
	out->width = s->width;
	out->height = s->height;
	out->mean = malloc(3 * npix * sizeof(float));
	out->var = malloc(3 * npix * sizeof(float));
	out->count = malloc(npix * sizeof(uint32_t));
	if (!out->mean || !out->var || !out->count)
		goto out;
	rd_accum_mean(a, out->mean);
	rd_accum_variance_of_mean(a, out->var);
	memcpy(out->count, a->count, npix * sizeof(uint32_t));
	if (s->aovs) {
		out->albedo = malloc(3 * npix * sizeof(float));
		out->normal = malloc(3 * npix * sizeof(float));
		out->depth = malloc(npix * sizeof(float));
		if (!out->albedo || !out->normal || !out->depth)
			goto out;
		rd_accum_aovs(a, out->albedo, out->normal, out->depth);
	}
	rd_renderer_counters(r, &out->counters);
	rc = 0;
out:
	rd_renderer_destroy(r);
	rd_pool_destroy(pool);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	return rc;
}

void rt_image_release(struct rt_image *img)
{
	free(img->mean);
	free(img->var);
	free(img->albedo);
	free(img->normal);
	free(img->depth);
	free(img->count);
	memset(img, 0, sizeof(*img));
}

int rt_compare_blocks(const struct rt_image *a, const struct rt_image *b, int bw, int bh,
		      double zmax, double *worst)
{
	int bad = 0;
	*worst = 0;
	for (int by = 0; by + bh <= a->height; by += bh)
		for (int bx = 0; bx + bw <= a->width; bx += bw)
			for (int c = 0; c < 3; c++) {
				double ma = 0, mb = 0, va = 0, vb = 0, n = (double)bw * bh;
				for (int y = by; y < by + bh; y++)
					for (int x = bx; x < bx + bw; x++) {
						size_t i = 3 * ((size_t)y * (size_t)a->width + (size_t)x) + (size_t)c;
						ma += a->mean[i];
						mb += b->mean[i];
						va += a->var[i];
						vb += b->var[i];
					}
				ma /= n; mb /= n; va /= n * n; vb /= n * n;
				double sd = sqrt(va + vb);
				double z = sd > 0 ? fabs(ma - mb) / sd : (ma == mb ? 0 : INFINITY);
				if (z > *worst)
					*worst = z;
				if (z > zmax) {
					if (bad < 5)
						printf("  block (%d,%d) channel %d: %.6g vs %.6g, z = %.2f\n",
						       bx, by, c, ma, mb, z);
					bad++;
				}
			}
	return bad;
}

/* Inverse of the standard normal upper tail by bisection on erfc. */
double rt_bonferroni_z(double alpha, int tests)
{
	double p = alpha / tests / 2, lo = 0, hi = 40;
	for (int k = 0; k < 200; k++) {
		double mid = 0.5 * (lo + hi);
		if (0.5 * erfc(mid / sqrt(2.0)) > p)
			lo = mid;
		else
			hi = mid;
	}
	return 0.5 * (lo + hi);
}

void rt_image_channel_mean(const struct rt_image *img, int c, double *mean, double *se)
{
	size_t n = (size_t)img->width * (size_t)img->height;
	double m = 0, v = 0;
	for (size_t i = 0; i < n; i++) {
		m += img->mean[3 * i + (size_t)c];
		v += img->var[3 * i + (size_t)c];
	}
	*mean = m / (double)n;
	*se = sqrt(v) / (double)n;
}
