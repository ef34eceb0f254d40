/* Accuracy helpers shared by test_relmse and accuracy_report: a loaded
 * scene with its BVH and pool, progressive renders that stop at sample
 * counts, and the true relMSE against a reference. */
#ifndef RD_TEST_LIB_ACC_H
#define RD_TEST_LIB_ACC_H

#include <stddef.h>
#include <stdint.h>

#include "render/render.h"
#include "scene/accel.h"
#include "scene/scene.h"

struct ra_scene {
	struct rd_scene *scene;
	struct rd_rtdevice *dev;
	struct rd_accel *accel;
	struct rd_pool *pool;
};

/* Loads spec (builtin:NAME or a scene file) and builds its BVH and a pool
 * of `threads`. Returns 0, or -1 with the error printed. */
int ra_open(struct ra_scene *s, const char *spec, int threads);
void ra_close(struct ra_scene *s);

/* A point of an error-vs-time curve. */
struct ra_point {
	double cpu_s;     /* process CPU seconds of the ticks so far */
	double spp;       /* mean samples a pixel */
	double estimate;  /* rd_accum_relmse_estimate */
	double truth;     /* relMSE against the reference (0 without one) */
};

/* What ra_render stops at and records. */
struct ra_opts {
	int spp;            /* samples a pixel (sync: passes; continuous: paths started) */
	double stop_error;  /* also stop once the estimate is at most this (0: no) */
	/* the reference mean image, ref_w x ref_h (3 floats a pixel; NULL: no
	 * truth); a render of another size is upscaled bilinearly to it */
	const float *ref;
	int ref_w, ref_h;
	struct ra_point *pts; /* a point each time the mean spp reaches 1, 2, 4, ... and at the end */
	int cap;              /* of pts */
	int npts;             /* out: points recorded */
	double cpu_s;         /* out: CPU seconds of the ticks */
};

/* Renders with settings set until o->spp samples a pixel, or o->stop_error,
 * or with adaptive sampling until every tile is done. Returns the renderer
 * (the caller destroys it) or NULL. o may be NULL-free: spp only. */
struct rd_renderer *ra_render(struct ra_scene *s, const struct rd_render_settings *set,
			      struct ra_opts *o);

/* The true relMSE of r's mean against o->ref (upscaled to its size). */
double ra_truth(const struct rd_renderer *r, const struct ra_opts *o);

/* The mean image of r (3 floats a pixel), malloc'd. */
float *ra_mean(const struct rd_renderer *r);

/* Mean over n floats of (x - ref)^2 / (ref^2 + 0.01). */
double ra_relmse(const float *x, const float *ref, size_t n);

/* The mean of the n floats, for bias: sum x / sum ref - 1. */
double ra_mean_ratio(const float *x, const float *ref, size_t n);

#endif
