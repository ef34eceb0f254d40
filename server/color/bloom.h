/* Bloom: the part of the radiance above the camera's saturation, spread by a
 * blur pyramid and added back. color/ — in the rendering space, before
 * exposure and tone mapping; a pure function of its inputs. */
#ifndef RD_COLOR_BLOOM_H
#define RD_COLOR_BLOOM_H

#include "core/err.h"
#include "core/image.h"

/* The largest image a scratch accepts (per side; RD_SCENE_MAX_RESOLUTION). */
#define RD_BLOOM_MAX_SIZE 16384
/* Pyramid levels a scratch holds at most (1/2 … 1/4096 of the size). */
#define RD_BLOOM_MAX_LEVELS 12

struct rd_bloom_params {
	int enabled;           /* 0: rd_bloom_apply does nothing */
	float ev100;           /* the camera's exposure, in (-30, 40) */
	/* > 0: the threshold as a multiple of the EV100 maximum luminance
	 * 1.2 * 2^ev100 cd/m^2 (the value the exposure maps to 1) */
	float threshold_scale;
	/* (0, 1]: the standard deviation of the widest Gaussian of the
	 * pyramid, as a fraction of the image height; the finer levels have
	 * half, a quarter, … of it (their count follows from the radius;
	 * an image too small for the levels a radius needs gets a narrower
	 * bloom, at most 4 pixels of its 1x1 level) */
	float radius;
	float intensity;       /* [0, 1000]: 1 adds the bright part's energy once */
};

/* enabled 1, ev100 0, threshold_scale 1, radius 0.04, intensity 1. */
void rd_bloom_params_default(struct rd_bloom_params *p);

/* The threshold in cd/m^2 of the rendering space's radiance:
 * threshold_scale * 78 / (100 * 0.65) * 2^ev100 = threshold_scale * 1.2 *
 * 2^ev100 (ISO 12232 saturation-based sensitivity, the same constant as
 * rayd's exposure scale 1 / (1.2 * 2^ev100)). A pixel blooms when
 * V = max(r, g, b) > threshold, strictly. */
float rd_bloom_threshold(const struct rd_bloom_params *p);

/* The buffers of one image size: a half-resolution pyramid plus row
 * buffers, planar float, in one 64-byte aligned block (about 7 bytes a
 * pixel, 0.6 times the RGB32F image). Fields are private to bloom.c. */
struct rd_bloom_scratch {
	int width, height, levels;
	struct rd_bloom__level {
		int w, h, stride; /* stride in floats, a multiple of 4 */
		float *plane[3];
		unsigned char *nz; /* per row: 0 when all three are exactly 0 */
	} level[RD_BLOOM_MAX_LEVELS + 1]; /* [1 .. levels] */
	float *tmp[3]; /* level 1 sized: horizontal blur results */
	unsigned char *tmp_nz;
	float *ring;   /* 8 bright rows x 3 planes, full width */
	float *up[3];  /* one expanded row per plane, full width */
	float *row, *even, *odd, *pad; /* single padded rows */
	void *block;
};

/* Sizes a scratch for width x height images (1 … RD_BLOOM_MAX_SIZE each).
 * Returns RD_OK, RD_ERR_INPUT for a bad size or RD_ERR_NOMEM; on failure
 * *s is left released. A scratch is used by one thread at a time. */
enum rd_status rd_bloom_scratch_init(struct rd_bloom_scratch *s, int width,
				     int height, struct rd_error *err);
/* Frees the buffers and zeroes *s; safe on a zeroed or released scratch. */
void rd_bloom_scratch_release(struct rd_bloom_scratch *s);

/* Adds bloom to an RGB32F image in place (4-wide SIMD through the
 * compiler's vector extensions, one thread):
 *   bright = rgb * (V - t) / V where V = max(r, g, b) > t, else 0 (the V
 *            of HSV lowered by t: hue and saturation kept);
 *   out    = in + intensity * pyramid_blur(bright).
 * Channels that are NaN or negative count as 0 in the bright part (and NaN
 * ones as 0 in the output); +inf and values above 1e32 count as 1e32.
 * The blur keeps a constant image constant, and the bright part's total
 * energy and centroid, up to the borders: exactly (to float rounding) where
 * the pyramid's levels have even sizes. A level of odd size mirrors its
 * last row or column into the pair it lacks, so light near that edge
 * counts up to about 1.3 times, and a few % less a little further in
 * (1920x1080: the bottom 30 rows; the widths stay even).
 * When p->enabled is 0, p->intensity is 0, or no channel exceeds t, the
 * image is left untouched (bit for bit) after one read-only scan that stops
 * at the first pixel above t.
 * The scratch must have been sized for exactly the image's size. Never
 * allocates. Returns 1 when bloom was added, 0 when skipped, or -1 with
 * *err filled (RD_ERR_INPUT: bad params, view or size; the image is then
 * untouched). */
int rd_bloom_apply(const struct rd_bloom_params *p, struct rd_image_view *rgb32f,
		   struct rd_bloom_scratch *scratch, struct rd_error *err);

#endif
