/* Helpers of the hard-case tests: scenes as JSON text (so every case goes
 * through the loader and its repairs), the Cornell box moved and scaled,
 * and image statistics. */
#ifndef RD_TEST_LIB_HARD_H
#define RD_TEST_LIB_HARD_H

#include <stddef.h>

#include "lib_render.h"

/* Parses a JSON scene; prints the error and returns NULL on failure. */
struct rd_scene *rt_hard_parse(const char *json);

/* The builtin Cornell box as JSON text with every position p (geometry,
 * light, camera) written as p * scale + shift, in %.17g, so the loader sees
 * the exact double. Returns a malloc'd string (NULL on failure). */
char *rt_hard_cornell_json(double scale, const double shift[3]);
/* The same with the camera's near clip at near_clip (unit-scale metres,
 * scaled with the box; 0: none). */
char *rt_hard_cornell_json_clip(double scale, const double shift[3], double near_clip);

/* Settings for small hard-case renders: w x h, sync, 2 bounces a tick. */
void rt_hard_settings(struct rd_render_settings *s, int w, int h);

/* Mean over the image of the Rec.709 luminance of the pixel means, and its
 * standard error from the per-pixel variances of the mean (an upper bound:
 * the channels of a pixel are taken as fully correlated). */
void rt_hard_luminance_mean(const struct rt_image *img, double *mean, double *se);

#endif
