/* Similarity transforms of named objects (geometry edits): rotation about
 * an axis, uniform scale and translation about a pivot,
 * p' = pivot + k R (p - pivot) + t. Uniform scale keeps rectangle lights
 * rectangles and lets normals follow R alone. scene/ */
#ifndef RD_SCENE_XFORM_H
#define RD_SCENE_XFORM_H

#include "scene/scene.h"

struct rd_xform {
	float r[3][3]; /* rotation (row-major, applied as r . v) */
	float k;       /* uniform scale, > 0 */
	rd_vec3 pivot, t;
};

/* The transform rotating by `degrees` about `axis` (need not be unit; zero
 * with 0 degrees: no rotation), scaling by k, both about pivot, then
 * translating by t. Returns 0, or -1 for a zero axis with a rotation, a
 * non-finite value or k outside (1e-6, 1e6). */
int rd_xform_make(struct rd_xform *x, rd_vec3 t, rd_vec3 axis, float degrees, float k,
		  rd_vec3 pivot);

rd_vec3 rd_xform_point(const struct rd_xform *x, rd_vec3 p);
/* A direction: k R v (an edge); rd_xform_normal: R n (unit stays unit). */
rd_vec3 rd_xform_vector(const struct rd_xform *x, rd_vec3 v);
rd_vec3 rd_xform_normal(const struct rd_xform *x, rd_vec3 n);

/* The bounds of object o's vertices in positions pos (the scene's or a
 * copy, nvertices * 3 floats). */
void rd_scene_object_bounds(const struct rd_scene *s, size_t o, const float *pos,
			    rd_vec3 *lo, rd_vec3 *hi);

/* Transforms object o's vertices in pos (each vertex once: an object's
 * vertices are a contiguous block, as the builder appends them). */
void rd_scene_object_transform(const struct rd_scene *s, size_t o, const struct rd_xform *x,
			       float *pos);

/* After object o's positions were transformed by x (and put into the
 * scene): its vertex normals and tangents, triangle normals and shading
 * records, texture footprint scales, and the lights of its emitting
 * triangles (corner, edges, normal, centre, area, selection power) follow;
 * the scene bounds grow to hold it and the light CDF is refreshed. The
 * renderers must be remade (their light tree holds the powers). Not while
 * any thread traces the scene. */
void rd_scene_object_transformed(struct rd_scene *s, size_t o, const struct rd_xform *x);

#endif
