/* Accuracy helpers: scenes, progressive renders with error points. */
#include "lib_acc.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "color/upscale.h"
#include "core/image.h"
#include "core/pool.h"
#include "core/time.h"

int ra_open(struct ra_scene *s, const char *spec, int threads)
{
	struct rd_error err = {0};
	memset(s, 0, sizeof(*s));
	if (rd_scene_load(spec, &s->scene, &err) || rd_rtdevice_create(&s->dev, threads, &err) ||
	    rd_accel_build(s->dev, s->scene, &s->accel, &err) ||
	    rd_pool_create(&s->pool, threads, &err)) {
		printf("  %s: %s\n", spec, err.msg);
		ra_close(s);
		return -1;
	}
	return 0;
}

void ra_close(struct ra_scene *s)
{
	rd_pool_destroy(s->pool);
	rd_accel_release(s->accel);
	rd_rtdevice_destroy(s->dev);
	rd_scene_destroy(s->scene);
	memset(s, 0, sizeof(*s));
}

float *ra_mean(const struct rd_renderer *r)
{
	const struct rd_accum *a = rd_renderer_accum(r);
	float *m = malloc(3 * (size_t)a->width * (size_t)a->height * sizeof(float));
	if (m)
		rd_accum_mean(a, m);
	return m;
}

double ra_relmse(const float *x, const float *ref, size_t n)
{
	double s = 0;
	for (size_t i = 0; i < n; i++) {
		double d = (double)x[i] - ref[i];
		s += d * d / ((double)ref[i] * ref[i] + 0.01);
	}
	return n ? s / (double)n : 0;
}

double ra_mean_ratio(const float *x, const float *ref, size_t n)
{
	double a = 0, b = 0;
	for (size_t i = 0; i < n; i++) {
		a += x[i];
		b += ref[i];
	}
	return b > 0 ? a / b - 1 : 0;
}

double ra_truth(const struct rd_renderer *r, const struct ra_opts *o)
{
	const struct rd_accum *a = rd_renderer_accum(r);
	float *m = ra_mean(r), *big = NULL;
	double t = 0;
	if (!m || !o->ref)
		goto out;
	if (a->width != o->ref_w || a->height != o->ref_h) {
		struct rd_error err;
		big = malloc(3 * (size_t)o->ref_w * (size_t)o->ref_h * sizeof(float));
		struct rd_image_view vi = {a->width, a->height, 3 * sizeof(float) * (size_t)a->width,
					   RD_PIXEL_RGB32F, m};
		struct rd_image_view vo = {o->ref_w, o->ref_h, 3 * sizeof(float) * (size_t)o->ref_w,
					   RD_PIXEL_RGB32F, big};
		if (!big || rd_upscale_rows(&vi, &vo, 0, o->ref_h, &err))
			goto out;
		free(m);
		m = big;
		big = NULL;
	}
	t = ra_relmse(m, o->ref, 3 * (size_t)o->ref_w * (size_t)o->ref_h);
out:
	free(m);
	free(big);
	return t;
}

static void add_point(const struct rd_renderer *r, double cpu, struct ra_opts *o)
{
	const struct rd_accum *a = rd_renderer_accum(r);
	uint32_t lo;
	double mean;
	if (!o->pts || o->npts >= o->cap)
		return;
	rd_accum_spp(a, &lo, &mean);
	struct ra_point *p = &o->pts[o->npts++];
	p->cpu_s = cpu;
	p->spp = mean;
	p->estimate = rd_accum_relmse_estimate(a);
	p->truth = o->ref ? ra_truth(r, o) : 0;
}

struct rd_renderer *ra_render(struct ra_scene *s, const struct rd_render_settings *set,
			      struct ra_opts *o)
{
	struct rd_error err = {0};
	struct rd_renderer *r = NULL;
	double next = 1, cpu = 0;
	int reached = 0;

	o->npts = 0;
	if (rd_renderer_create(&r, s->scene, s->accel, set, &err)) {
		printf("  renderer: %s\n", err.msg);
		return NULL;
	}
	uint64_t npix = (uint64_t)set->width * (uint64_t)set->height;
	for (;;) {
		int allow = set->regen == RD_REGEN_SYNC
				    ? rd_renderer_passes(r) < (uint64_t)o->spp
				    : rd_renderer_started(r) < (uint64_t)o->spp * npix;
		if (set->target_error > 0 && rd_renderer_converged(r))
			reached = 1;
		/* the stop rule of rayd render and the service, an estimate at
		 * or below the target, from 16 samples a pixel on (at 4, rare
		 * bright paths that neither half has found yet can leave the
		 * estimate 100x low) */
		if (o->stop_error > 0 && !reached) {
			const struct rd_accum *a = rd_renderer_accum(r);
			uint32_t lo;
			double mean, e = rd_accum_relmse_estimate(a);
			rd_accum_spp(a, &lo, &mean);
			reached = mean >= 16 && e > 0 && e <= o->stop_error;
		}
		if (reached)
			allow = 0;
		if (!allow && rd_renderer_alive(r) == 0)
			break;
		double c0 = rd_time_process_cpu();
		rd_renderer_tick(r, s->pool, allow);
		cpu += rd_time_process_cpu() - c0;
		if (o->pts) {
			struct rd_render_counters c;
			rd_renderer_counters(r, &c);
			if ((double)c.paths >= next * (double)npix) {
				add_point(r, cpu, o);
				while ((double)c.paths >= next * (double)npix)
					next *= 2;
			}
		}
	}
	if (o->pts && (o->npts == 0 || o->pts[o->npts - 1].cpu_s < cpu))
		add_point(r, cpu, o);
	o->cpu_s = cpu;
	return r;
}
