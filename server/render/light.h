/* Sampling the scene's area lights for next-event estimation, and the pdf of
 * a direction that hit a light, for MIS. render/ */
#ifndef RD_RENDER_LIGHT_H
#define RD_RENDER_LIGHT_H

#include "core/vec.h"
#include "scene/scene.h"

struct rd_lighttree;

struct rd_light_sample {
	rd_vec3 point;    /* on the light */
	rd_vec3 wi;       /* unit direction from the shading point to point */
	float dist;       /* distance to point */
	rd_vec3 radiance; /* emitted towards the shading point */
	float pdf;        /* solid angle at the shading point, light choice included;
			     for a point or spot light just the choice */
	int delta;        /* no MIS: a BSDF-sampled ray cannot find this light */
};

/* Picks a light with u_pick — by the light tree when tree is not NULL
 * (importance at p, Conty Estevez & Kulla 2018), else by power — and a point on it with (u1, u2):
 * rectangles by solid angle (Ureña et al. 2013) where they subtend more
 * than about 0.1 sr, otherwise (and triangles) by area. Returns 0 when nothing can be gathered
 * (no lights, the back of a one-sided light, a degenerate configuration). */
int rd_light_sample(const struct rd_scene *s, const struct rd_lighttree *tree, rd_vec3 p,
		    float u_pick, float u1, float u2, struct rd_light_sample *out);

/* rd_light_sample for a caller that uses no direction below the plane
 * through p of unit normal n (the geometric normal of a surface that only
 * reflects, seen from the side wo is on): the same result, except that it
 * returns 0 without sampling a sun whose whole cone lies below that plane
 * (by more than 1e-3 in the cosine). */
int rd_light_sample_above(const struct rd_scene *s, const struct rd_lighttree *tree, rd_vec3 p,
			  rd_vec3 n, float u_pick, float u1, float u2, struct rd_light_sample *out);

/* Eight light samples, lane by lane (rd_light_sample's fields) */
struct rd_light_lanes {
	float point[3][8], wi[3][8], dist[8], radiance[3][8], pdf[8];
	int32_t delta[8];
};

/* rd_light_sample for up to eight shading points at once (the renderer's
 * lanes): for each bit l of `lanes` (bits 0..7), lane l of out holds
 * rd_light_sample(s, tree, (px, py, pz)[l], u_pick[l], u1[l], u2[l]) to
 * the bit where that returns 1, and bit l of the result is set; every
 * other lane of out is 0. The arrays hold eight floats each (all are
 * loaded), but only the lanes in `lanes` affect the result.
 * A lane of `above` is rd_light_sample_above with the unit normal (nx, ny,
 * nz)[l] instead (a sun wholly below that plane declined unsampled); the
 * normals are read for those lanes only (NULL when above is 0). Each lane
 * picks its light (once for a single light by power); where the CPU has
 * AVX2 the lanes that pick a rectangle are sampled eight at a time, by
 * area or by solid angle (rd_sphrect_fast_sample4), other lights lane by
 * lane; without AVX2 every lane runs rd_light_sample. Bit-identical in a
 * build without FMA contraction (the default; see render/sphrect.h).
 * Pure; any thread. */
unsigned rd_light_sample8(const struct rd_scene *s, const struct rd_lighttree *tree,
			  const float *px, const float *py, const float *pz, const float *nx,
			  const float *ny, const float *nz, unsigned above, const float *u_pick,
			  const float *u1, const float *u2, unsigned lanes,
			  struct rd_light_lanes *out);

/* rd_light_sample8's AVX2 path, for callers that have checked the CPU
 * (the renderer's AVX2 kernels): the same result, without the check. */
unsigned rd_light_sample8_avx2(const struct rd_scene *s, const struct rd_lighttree *tree,
			       const float *px, const float *py, const float *pz, const float *nx,
			       const float *ny, const float *nz, unsigned above, const float *u_pick,
			       const float *u1, const float *u2, unsigned lanes,
			       struct rd_light_lanes *out);

/* Radiance of the environment map and the suns seen in direction dir (a
 * ray that left the scene), and in *pdf the next-event pdf of that
 * direction (light choice included), for MIS. */
rd_vec3 rd_light_sun_radiance(const struct rd_scene *s, const struct rd_lighttree *tree,
			      rd_vec3 p, rd_vec3 dir, float *pdf);

/* The pdf rd_light_sample would have had of choosing light `light` and the
 * point q on it, seen from p (solid angle, light choice included). */
float rd_light_pdf(const struct rd_scene *s, const struct rd_lighttree *tree, size_t light,
		   rd_vec3 p, rd_vec3 q);

/* Whether light selection by power alone would starve a light: some light
 * has under RD_LIGHT_TREE_SHARE of the total power. Such a light may be
 * the only one where it shines (a 0.001 cd spot beside a 100000 cd one
 * gets 1e-8 of the picks, 0 in a float CDF), so the renderer then picks by
 * the light tree, which weighs each light's importance at the shading
 * point, however few lights there are. */
#define RD_LIGHT_TREE_SHARE 1e-3
int rd_light_powers_uneven(const struct rd_scene *s);

#endif
