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

/* Renders with settings set until `spp` samples a pixel (sync: passes;
 * continuous: paths started; with adaptive sampling also until the
 * renderer says every tile is done). When pts is given, records a point
 * (against ref, a mean image of the same size, when given) each time the
 * mean spp reaches 1, 2, 4, ... and at the end; *npts (capacity on entry)
 * returns how many. Returns the renderer (the caller destroys it) or NULL. */
struct rd_renderer *ra_render(struct ra_scene *s, const struct rd_render_settings *set, int spp,
			      const float *ref, struct ra_point *pts, int *npts);

/* The mean image of r (3 floats a pixel), malloc'd. */
float *ra_mean(const struct rd_renderer *r);

/* Mean over n floats of (x - ref)^2 / (ref^2 + 0.01). */
double ra_relmse(const float *x, const float *ref, size_t n);

/* The mean of the n floats, for bias: sum x / sum ref - 1. */
double ra_mean_ratio(const float *x, const float *ref, size_t n);

#endif
