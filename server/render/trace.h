/* Ray queries against the Embree BVH — the only user of Embree queries.
 * render/ */
#ifndef RD_RENDER_TRACE_H
#define RD_RENDER_TRACE_H

#include <math.h>
#include <stddef.h>

#include "render/raybuf.h"
#include "scene/scene.h"

/* Closest hits for the slots in [begin, end) whose flags contain all of
 * `want` and none of `skip`. Camera rays go as 16-wide packets with the
 * coherent context (begin must be a multiple of 16); others as single rays
 * (mode 0) or incoherent 8-wide packets (mode 1). On return tfar holds the
 * hit distance and hit_prim the triangle (RD_RAYBUF_NO_HIT on a miss).
 * rd_trace_closest_bounce returns how many rays it traced. */
void rd_trace_closest_camera(void *scene, struct rd_raybuf *rb, size_t begin, size_t end);
size_t rd_trace_closest_bounce(void *scene, struct rd_raybuf *rb, size_t begin, size_t end,
			       int mode);

/* Occlusion of the pending shadow rays (RD_PATH_SHADOW) in [begin, end):
 * clears RD_PATH_SHADOW on slots whose shadow ray is blocked. When scene
 * has alpha materials (the BVH was built with context filters), hits on
 * them go through rd_surface_transparent, with a hash of the ray and the
 * triangle for blended ones. */
void rd_trace_shadow(void *rtscene, const struct rd_scene *scene, struct rd_raybuf *rb,
		     size_t begin, size_t end, int mode);

/* A ray origin just off a surface: the hit point p moved along the unit
 * normal n (towards the side the new ray leaves from) by 1e-5 of |p| (its
 * largest coordinate) plus 1e-5 of the scene's scale, at most 1 m (the
 * largest coordinate magnitude of its bounds, with the camera at the origin
 * after rebasing). The error of a hit point is about 1e-7 of |p| (the
 * rounding of o + t d) and of the hit triangle's coordinates, so 1e-5 keeps
 * a 100x margin. The floor is 1e-5 m in a scene of a metre or more, as it
 * always was (a larger one would lift shadow rays over small objects on a
 * large ground plane, and bias lights sampled from the offset point), and
 * shrinks with a smaller scene: a fixed one, like Waechter and Binder's
 * 1/65536 near the origin (Ray Tracing Gems, ch. 6), is the whole of a
 * Cornell box scaled by 1e-4. */
static inline rd_vec3 rd_trace_offset(rd_vec3 p, rd_vec3 n, float scale)
{
	float m = rd_maxf(fabsf(p.x), rd_maxf(fabsf(p.y), fabsf(p.z)));
	return rd_v3_add(p, rd_v3_scale(n, 1e-5f * (rd_minf(scale, 1.0f) + m)));
}

/* The scale rd_trace_offset takes for a scene: its bounds' largest
 * coordinate magnitude (1 for a scene without geometry). */
static inline float rd_trace_offset_scale(const struct rd_scene *s)
{
	rd_vec3 a = s->bounds_min, b = s->bounds_max;
	float m = rd_maxf(rd_maxf(fabsf(a.x), fabsf(b.x)), rd_maxf(rd_maxf(fabsf(a.y), fabsf(b.y)),
							     rd_maxf(fabsf(a.z), fabsf(b.z))));
	return m > 0 && isfinite(m) ? m : 1.0f;
}

#endif
