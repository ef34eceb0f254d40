/* Test helpers: render a scene to its accumulation and compare images by
 * block means with a z-test. */
#ifndef RD_TEST_LIB_RENDER_H
#define RD_TEST_LIB_RENDER_H

#include <stdint.h>

#include "render/render.h"
#include "scene/scene.h"

/* A finished render: per-pixel mean, variance of the mean (3 floats a pixel)
 * and sample counts. */
struct rt_image {
	int width, height;
	float *mean, *var;
	uint32_t *count;
	float *albedo, *normal, *depth; /* first-hit AOVs when settings.aovs, else NULL */
	double seconds;
	struct rd_render_counters counters;
};

/* Renders scene_spec with settings s on `threads` threads until `spp`
 * samples per pixel (sync: exactly; continuous: a mean of at least spp).
 * Returns 0 on success (prints the error otherwise). */
int rt_render(const char *scene_spec, const struct rd_render_settings *s, int threads, int spp,
	      struct rt_image *out);
/* The same for a scene already loaded (borrowed). */
int rt_render_scene(const struct rd_scene *scene, const struct rd_render_settings *s, int threads,
		    int spp, struct rt_image *out);
void rt_image_release(struct rt_image *img);

/* Compares a and b by the means of bw x bh pixel blocks, per channel:
 * z = (ma - mb) / sqrt(va + vb) with the variance of each block mean taken
 * from the per-pixel variances of the mean. Returns the number of blocks
 * whose |z| exceeds zmax and stores the largest |z| in *worst. */
int rt_compare_blocks(const struct rt_image *a, const struct rt_image *b, int bw, int bh,
		      double zmax, double *worst);

/* The z threshold for `tests` two-sided tests with a family-wise false
 * failure rate alpha (Bonferroni), from the normal quantile. */
double rt_bonferroni_z(double alpha, int tests);

/* The mean of channel c over the image, and its standard error. */
void rt_image_channel_mean(const struct rt_image *img, int c, double *mean, double *stderr_);

#endif
