/* Environment lighting from a lat-long (equirectangular) image: the radiance
 * of rays that leave the scene, and importance sampling of its directions by
 * luminance for next-event estimation. scene/ — built by the loaders,
 * read-only (and thread-safe to read) once built. */
#ifndef RD_SCENE_ENVMAP_H
#define RD_SCENE_ENVMAP_H

#include "core/err.h"
#include "core/vec.h"

struct rd_texture;

/* Cap on a map: each side at most 16384 texels, at most 16384 x 8192 in
 * all (2 GiB built: 12 bytes of radiance and 4 of CDF per texel). */
#define RD_ENVMAP_MAX_SIDE 16384
#define RD_ENVMAP_MAX_TEXELS (16384u * 8192u)

/* Conventions (+Y up, right-handed, as the camera's right = forward x up):
 *
 *   theta in [0, pi] from +Y, phi' the world azimuth from +X towards +Z:
 *       d = (sin theta cos phi', cos theta, sin theta sin phi')
 *   the image azimuth phi = phi' + rotation (wrapped to [0, 2 pi)):
 *       column u = phi / (2 pi) in [0, 1) from the left edge,
 *       row    v = theta / pi   in [0, 1] from the top row (row 0 = +Y).
 *
 * So row 0 is the zenith and the middle row the horizon, as in the
 * equirectangular HDRIs of Poly Haven and others; the image is seen from
 * inside unmirrored (looking at a column, columns further right in the
 * image are to the right). With rotation 0, the left edge (u = 0) faces +X,
 * u = 0.25 faces +Z, the centre (u = 0.5) -X and u = 0.75 -Z. Other
 * renderers put the image centre elsewhere: Blender and three.js face +X
 * with it (rotation pi here matches them), Mitsuba 3 +Z (rotation pi / 2).
 * A positive rotation turns the environment about +Y by the right-hand rule
 * (a feature seen at +Z with rotation 0 is seen at +X with rotation pi/2).
 *
 * Radiance is the nearest texel's (no filtering), so what is sampled and
 * what is seen agree exactly. Sampling picks a texel with probability
 * proportional to its luminance times its solid angle (a row by the
 * marginal CDF, then a column by that row's conditional CDF, both by binary
 * search) and a direction uniformly by solid angle inside it (uniform in
 * phi and in cos theta). The pdf per steradian is therefore constant over
 * each texel and proportional to its luminance: pdf = Y(texel) / integral,
 * up to the float rounding of the CDFs (the pdfs returned are computed from
 * the CDFs actually searched, so sample and eval agree with each other and
 * with the distribution drawn from). It is finite at the poles: no sin theta
 * in a denominator. */
struct rd_envmap {
	int width, height;
	float *rgb;	    /* width * height * 3: radiance in nits (rendering space,
			       times the scale), top row first */
	float *marginal;    /* height + 1: CDF over rows, [0] = 0, [height] = 1 */
	float *conditional; /* height rows of width + 1: CDF over columns per row
			       (a row of zero luminance: uniform) */
	float *row_pdf;	    /* height: P(row) / the solid angle of one of its
			       texels; times a column's conditional probability
			       it is the pdf per steradian */
	double *row_cos;    /* height * 4: cos theta at the row's top and bottom
			       edges, and the top and bottom kept a hair
			       (RD_ENVMAP_EDGE rad) inside them for sampling */
	float rotation;	    /* radians about +Y, in [0, 2 pi) */
	float integral;	    /* the integral of luminance over the sphere, nits sr
			       (0: black; then sampling returns pdf 0) */
};

/* Samples stay this many radians inside their texel's edges, so that the
 * float direction returned maps back (rd_envmap_eval) to the same texel:
 * four times the worst angular error of a float unit vector. */
#define RD_ENVMAP_EDGE 4e-7

/* Builds e from a texture: rgbaf (alpha ignored) or rgba8 (decoded by the
 * sRGB curve when t->srgb, else / 255) as linear radiance in the rendering
 * space, times scale (>= 0, finite). rotation in radians (finite). Negative
 * channels are clamped to 0. Errors (e left released): RD_ERR_INPUT for a
 * zero-size texture, one without pixels, over the cap, a non-finite texel
 * (naming it), a bad scale or rotation, or radiance too large for float;
 * RD_ERR_NOMEM. t is borrowed for the call. */
enum rd_status rd_envmap_build(struct rd_envmap *e, const struct rd_texture *t, float scale,
			       float rotation, struct rd_error *err);

/* Frees e's arrays and zeroes it; a no-op on NULL or a zeroed struct. */
void rd_envmap_release(struct rd_envmap *e);

/* The radiance arriving from direction dir (towards the environment; need
 * not be unit length) and, in *pdf (may be NULL), the pdf per steradian with
 * which rd_envmap_sample gives dir. A zero or non-finite dir: 0, pdf 0. */
rd_vec3 rd_envmap_eval(const struct rd_envmap *e, rd_vec3 dir, float *pdf);

/* Importance-samples a direction with (u1, u2) in [0, 1)^2 (u1 picks the
 * row, u2 the column): sets *dir (unit) and *pdf (per steradian) and returns
 * the radiance from *dir; rd_envmap_eval(*dir) gives the same radiance and
 * pdf. A black map: returns 0, *pdf = 0, *dir = +Y (skip the sample). */
rd_vec3 rd_envmap_sample(const struct rd_envmap *e, float u1, float u2, rd_vec3 *dir,
			 float *pdf);

/* For light selection, in lux: pi times the solid-angle mean of the
 * luminance, = integral / 4. That is the illuminance on one side of a small
 * plane averaged over all its orientations (the mean of max(0, cos) over
 * the sphere is 1/4); for a uniform environment of luminance L, pi L on
 * every plane. The flux it sends into a sphere of radius r is 4 pi r^2
 * times this (compare the sun's illuminance times pi r^2). */
float rd_envmap_power(const struct rd_envmap *e);

#endif
