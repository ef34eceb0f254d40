/* Embree device and BVH build. scene/ */
#include "accel.h"

#include <embree3/rtcore.h>
#include <stdatomic.h>
#include <stdio.h>

#include "core/mem.h"
#include "core/time.h"

struct rd_rtdevice {
	RTCDevice device;
};

struct rd_accel {
	atomic_int refs;
	RTCScene scene;
	double build_seconds;
};

static void device_error(void *user, enum RTCError code, const char *str)
{
	(void)user;
	fprintf(stderr, "rayd: embree error %d: %s\n", (int)code, str ? str : "");
}

enum rd_status rd_rtdevice_create(struct rd_rtdevice **out, int threads, struct rd_error *err)
{
	char config[64];
	struct rd_rtdevice *d = rd_calloc(1, sizeof(*d));

	*out = NULL;
	if (!d)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory creating the embree device");
	if (threads > 0)
		snprintf(config, sizeof(config), "threads=%d,start_threads=1", threads);
	else
		snprintf(config, sizeof(config), "start_threads=1");
	d->device = rtcNewDevice(config);
	if (!d->device) {
		rd_free(d);
		return rd_error_set(err, RD_ERR_RUNTIME, "embree: cannot create a device (error %d)",
				    (int)rtcGetDeviceError(NULL));
	}
	rtcSetDeviceErrorFunction(d->device, device_error, NULL);
	*out = d;
	return RD_OK;
}

void rd_rtdevice_destroy(struct rd_rtdevice *d)
{
	if (!d)
		return;
	rtcReleaseDevice(d->device);
	rd_free(d);
}

enum rd_status rd_accel_build(struct rd_rtdevice *dev, const struct rd_scene *s,
			      struct rd_accel **out, struct rd_error *err)
{
	struct rd_accel *a;
	RTCGeometry geom;
	float *vb;
	unsigned *ib;
	double t0 = rd_time_now();

	*out = NULL;
	a = rd_calloc(1, sizeof(*a));
	if (!a)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory building the BVH");
	atomic_init(&a->refs, 1);
	a->scene = rtcNewScene(dev->device);
	if (!a->scene)
		goto fail;
	/* ROBUST: rays must not slip through the shared edges of a closed room;
	 * build quality HIGH for small scenes, where spatial splits are cheap. */
	rtcSetSceneFlags(a->scene, RTC_SCENE_FLAG_ROBUST |
					   (s->has_alpha ? RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION : 0));
	rtcSetSceneBuildQuality(a->scene, s->ntriangles < 2000000 ? RTC_BUILD_QUALITY_HIGH
								  : RTC_BUILD_QUALITY_MEDIUM);

	geom = rtcNewGeometry(dev->device, RTC_GEOMETRY_TYPE_TRIANGLE);
	if (!geom)
		goto fail;
	vb = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
				     3 * sizeof(float), s->nvertices);
	ib = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
				     3 * sizeof(unsigned), s->ntriangles);
	if (!vb || !ib) {
		rtcReleaseGeometry(geom);
		goto fail;
	}
	for (size_t i = 0; i < 3 * s->nvertices; i++)
		vb[i] = s->positions[i];
	for (size_t i = 0; i < 3 * s->ntriangles; i++)
		ib[i] = s->indices[i];
	rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_HIGH);
	rtcCommitGeometry(geom);
	rtcAttachGeometryByID(a->scene, geom, 0);
	rtcReleaseGeometry(geom);
	rtcCommitScene(a->scene);
	if (rtcGetDeviceError(dev->device) != RTC_ERROR_NONE)
		goto fail;
	a->build_seconds = rd_time_now() - t0;
	*out = a;
	return RD_OK;
fail:
	if (a->scene)
		rtcReleaseScene(a->scene);
	rd_free(a);
	return rd_error_set(err, RD_ERR_RUNTIME, "embree: BVH build failed (%zu triangles)",
			    s->ntriangles);
}

struct rd_accel *rd_accel_retain(struct rd_accel *a)
{
	if (a)
		atomic_fetch_add(&a->refs, 1);
	return a;
}

void rd_accel_release(struct rd_accel *a)
{
	if (!a || atomic_fetch_sub(&a->refs, 1) != 1)
		return;
	rtcReleaseScene(a->scene);
	rd_free(a);
}

void *rd_accel_handle(const struct rd_accel *a) { return a->scene; }

double rd_accel_build_seconds(const struct rd_accel *a) { return a->build_seconds; }
