/* The Embree BVH of a scene. A built accel is immutable and shared by every
 * tracing thread; an edit builds a new one and swaps it (reference counted).
 * scene/ — with render/trace.c, the only files that include Embree. */
#ifndef RD_SCENE_ACCEL_H
#define RD_SCENE_ACCEL_H

#include "core/err.h"
#include "scene.h"

struct rd_rtdevice;
struct rd_accel;

/* One Embree device per process; threads is the TBB build-thread count
 * (0: all cores). */
enum rd_status rd_rtdevice_create(struct rd_rtdevice **out, int threads, struct rd_error *err);
void rd_rtdevice_destroy(struct rd_rtdevice *dev);

/* Builds the BVH of scene (borrowed for the call: the accel copies what it
 * needs). Geometry ids: 0 = all scene triangles, primID = triangle index. */
enum rd_status rd_accel_build(struct rd_rtdevice *dev, const struct rd_scene *scene,
			      struct rd_accel **out, struct rd_error *err);

/* Reference counting: build returns one reference. release(NULL) is a no-op. */
struct rd_accel *rd_accel_retain(struct rd_accel *a);
void rd_accel_release(struct rd_accel *a);

/* The RTCScene handle, for render/trace.c only. */
void *rd_accel_handle(const struct rd_accel *a);

double rd_accel_build_seconds(const struct rd_accel *a);

#endif
