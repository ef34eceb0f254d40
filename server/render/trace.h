/* Ray queries against the Embree BVH — the only user of Embree queries.
 * render/ */
#ifndef RD_RENDER_TRACE_H
#define RD_RENDER_TRACE_H

#include <stddef.h>

#include "render/raybuf.h"
#include "scene/scene.h"

/* Closest hits for the slots in [begin, end) whose flags contain all of
 * `want` and none of `skip`. Camera rays go as 16-wide packets with the
 * coherent context (begin must be a multiple of 16); others as single rays
 * (mode 0) or incoherent 8-wide packets (mode 1). On return tfar holds the
 * hit distance and hit_prim the triangle (RD_RAYBUF_NO_HIT on a miss). */
void rd_trace_closest_camera(void *scene, struct rd_raybuf *rb, size_t begin, size_t end);
void rd_trace_closest_bounce(void *scene, struct rd_raybuf *rb, size_t begin, size_t end,
			     int mode);

/* Occlusion of the pending shadow rays (RD_PATH_SHADOW) in [begin, end):
 * clears RD_PATH_SHADOW on slots whose shadow ray is blocked. When scene
 * has alpha materials (the BVH was built with context filters), hits on
 * them go through rd_surface_transparent, with a hash of the ray and the
 * triangle for blended ones. */
void rd_trace_shadow(void *rtscene, const struct rd_scene *scene, struct rd_raybuf *rb,
		     size_t begin, size_t end, int mode);

#endif
