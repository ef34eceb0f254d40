/* Embree queries over the ray buffer: coherent 16-packets for camera rays,
 * incoherent 8-packets (default) or single rays for bounce and shadow
 * rays, as measured fastest on this CPU (tests/bench/RESULTS.md, section 3;
 * shared/notes/libraries.md, section 1).
 * render/ */
#include "trace.h"

#include <embree3/rtcore.h>
#include <emmintrin.h>
#include <math.h>
#include <string.h>

#include "core/rng.h"
#include "render/surface.h"

#define ALIGN64 __attribute__((aligned(64)))
/* Slots whose flags are scanned at once into the list of rays to trace */
#define TRACE_BLOCK 512

/* Copies the 16 lanes of a packet member from or to a run of slots. */
static inline void copy16(float *restrict dst, const float *restrict src)
{
	memcpy(dst, src, 16 * sizeof(float));
}

void rd_trace_closest_camera(void *scene, struct rd_raybuf *rb, size_t begin, size_t end)
{
	struct RTCIntersectContext ctx;

	rtcInitIntersectContext(&ctx);
	ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
	/* the fields Embree only reads, set once for every packet; u and v
	 * too, which a full packet copies out for misses as well */
	ALIGN64 struct RTCRayHit16 rh;
	for (size_t k = 0; k < 16; k++) {
		rh.ray.time[k] = 0;
		rh.ray.mask[k] = 0xffffffffu;
		rh.ray.id[k] = (unsigned)k;
		rh.ray.flags[k] = 0;
		rh.hit.u[k] = rh.hit.v[k] = 0;
	}
	ALIGN64 static const int all16[16] = {-1, -1, -1, -1, -1, -1, -1, -1,
					      -1, -1, -1, -1, -1, -1, -1, -1};
	const __m128i cam = _mm_set1_epi8(RD_PATH_ALIVE | RD_PATH_CAMERA);
	const __m128i none = _mm_set1_epi32((int)RTC_INVALID_GEOMETRY_ID);
	const __m128i nohit = _mm_set1_epi32((int)RD_RAYBUF_NO_HIT);
	for (size_t g = begin; g < end; g += 16) {
		ALIGN64 int valid[16];
		size_t n = end - g < 16 ? end - g : 16;

		/* most steps have no camera ray at all: look before packing
		 * (sixteen flags a compare; the flags are padded, see
		 * rd_raybuf_init) */
		__m128i fl = _mm_loadu_si128((const __m128i *)(const void *)(rb->flags + g));
		unsigned bits = (unsigned)_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_and_si128(fl, cam), cam));
		if (n < 16)
			bits &= (1u << n) - 1u;
		if (!bits)
			continue;
		/* A full packet (every slot of a new pass): its rays are 16
		 * consecutive slots, so each member is one copy each way */
		if (bits == 0xffffu) {
			copy16(rh.ray.org_x, rb->org_x + g);
			copy16(rh.ray.org_y, rb->org_y + g);
			copy16(rh.ray.org_z, rb->org_z + g);
			copy16(rh.ray.dir_x, rb->dir_x + g);
			copy16(rh.ray.dir_y, rb->dir_y + g);
			copy16(rh.ray.dir_z, rb->dir_z + g);
			copy16(rh.ray.tnear, rb->tnear + g);
			copy16(rh.ray.tfar, rb->tfar + g);
			for (size_t k = 0; k < 16; k += 4) {
				_mm_store_si128((__m128i *)(void *)(rh.hit.geomID + k), none);
				_mm_store_si128((__m128i *)(void *)(rh.hit.instID[0] + k), none);
			}
			rtcIntersect16(all16, (RTCScene)scene, &ctx, &rh);
			/* a miss leaves tfar as it was (+inf) and its u, v unused */
			for (size_t k = 0; k < 16; k += 4) {
				__m128i gid = _mm_load_si128((const __m128i *)(const void *)(rh.hit.geomID + k));
				__m128i pid = _mm_load_si128((const __m128i *)(const void *)(rh.hit.primID + k));
				__m128i miss = _mm_cmpeq_epi32(gid, none);
				_mm_storeu_si128((__m128i *)(void *)(rb->hit_prim + g + k),
						 _mm_or_si128(_mm_and_si128(miss, nohit),
							      _mm_andnot_si128(miss, pid)));
			}
			copy16(rb->tfar + g, rh.ray.tfar);
			copy16(rb->hit_u + g, rh.hit.u);
			copy16(rb->hit_v + g, rh.hit.v);
			continue;
		}
		for (size_t k = 0; k < 16; k++) {
			size_t i = g + k;
			valid[k] = (bits >> k) & 1u ? -1 : 0;
			if (!valid[k]) {
				rh.ray.org_x[k] = rh.ray.org_y[k] = rh.ray.org_z[k] = 0;
				rh.ray.dir_x[k] = rh.ray.dir_y[k] = 0;
				rh.ray.dir_z[k] = 1;
				rh.ray.tnear[k] = 0;
				rh.ray.tfar[k] = -1;
			} else {
				rh.ray.org_x[k] = rb->org_x[i];
				rh.ray.org_y[k] = rb->org_y[i];
				rh.ray.org_z[k] = rb->org_z[i];
				rh.ray.dir_x[k] = rb->dir_x[i];
				rh.ray.dir_y[k] = rb->dir_y[i];
				rh.ray.dir_z[k] = rb->dir_z[i];
				rh.ray.tnear[k] = rb->tnear[i];
				rh.ray.tfar[k] = rb->tfar[i];
			}
			rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
			rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
		}
		rtcIntersect16(valid, (RTCScene)scene, &ctx, &rh);
		for (size_t k = 0; k < n; k++) {
			size_t i = g + k;
			if (!valid[k])
				continue;
			if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
				rb->hit_prim[i] = RD_RAYBUF_NO_HIT;
			} else {
				rb->hit_prim[i] = rh.hit.primID[k];
				rb->tfar[i] = rh.ray.tfar[k];
				rb->hit_u[i] = rh.hit.u[k];
				rb->hit_v[i] = rh.hit.v[k];
			}
		}
	}
}

/* The bounce rays of the n slots in list, one at a time. */
static void closest_single(RTCScene scene, struct rd_raybuf *rb, const uint32_t *list, size_t n)
{
	struct RTCIntersectContext ctx;

	rtcInitIntersectContext(&ctx);
	for (size_t j = 0; j < n; j++) {
		size_t i = list[j];
		struct RTCRayHit rh;
		rh.ray.org_x = rb->org_x[i];
		rh.ray.org_y = rb->org_y[i];
		rh.ray.org_z = rb->org_z[i];
		rh.ray.dir_x = rb->dir_x[i];
		rh.ray.dir_y = rb->dir_y[i];
		rh.ray.dir_z = rb->dir_z[i];
		rh.ray.tnear = rb->tnear[i];
		rh.ray.tfar = rb->tfar[i];
		rh.ray.time = 0;
		rh.ray.mask = 0xffffffffu;
		rh.ray.id = 0;
		rh.ray.flags = 0;
		rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
		rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
		rtcIntersect1(scene, &ctx, &rh);
		if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
			rb->hit_prim[i] = RD_RAYBUF_NO_HIT;
		} else {
			rb->hit_prim[i] = rh.hit.primID;
			rb->tfar[i] = rh.ray.tfar;
			rb->hit_u[i] = rh.hit.u;
			rb->hit_v[i] = rh.hit.v;
		}
	}
}

/* The bounce rays of the n slots in list, eight at a time. */
static void closest_packet8(RTCScene scene, struct rd_raybuf *rb, const uint32_t *list, size_t nl)
{
	struct RTCIntersectContext ctx;
	size_t j = 0;

	rtcInitIntersectContext(&ctx);
	ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
	/* the fields Embree only reads, set once for every packet */
	ALIGN64 struct RTCRayHit8 rh;
	for (int k = 0; k < 8; k++) {
		rh.ray.time[k] = 0;
		rh.ray.mask[k] = 0xffffffffu;
		rh.ray.id[k] = (unsigned)k;
		rh.ray.flags[k] = 0;
	}
	while (j < nl) {
		ALIGN64 int valid[8];
		size_t slot[8];
		int n = 0;

		/* the next 8 */
		for (; j < nl && n < 8; j++) {
			size_t i = list[j];
			slot[n] = i;
			rh.ray.org_x[n] = rb->org_x[i];
			rh.ray.org_y[n] = rb->org_y[i];
			rh.ray.org_z[n] = rb->org_z[i];
			rh.ray.dir_x[n] = rb->dir_x[i];
			rh.ray.dir_y[n] = rb->dir_y[i];
			rh.ray.dir_z[n] = rb->dir_z[i];
			rh.ray.tnear[n] = rb->tnear[i];
			rh.ray.tfar[n] = rb->tfar[i];
			n++;
		}
		for (int k = 0; k < 8; k++) {
			valid[k] = k < n ? -1 : 0;
			if (k >= n) {
				rh.ray.org_x[k] = rh.ray.org_y[k] = rh.ray.org_z[k] = 0;
				rh.ray.dir_x[k] = rh.ray.dir_y[k] = 0;
				rh.ray.dir_z[k] = 1;
				rh.ray.tnear[k] = 0;
				rh.ray.tfar[k] = -1;
			}
			rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
			rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
		}
		rtcIntersect8(valid, scene, &ctx, &rh);
		for (int k = 0; k < n; k++) {
			size_t s = slot[k];
			if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
				rb->hit_prim[s] = RD_RAYBUF_NO_HIT;
			} else {
				rb->hit_prim[s] = rh.hit.primID[k];
				rb->tfar[s] = rh.ray.tfar[k];
				rb->hit_u[s] = rh.hit.u[k];
				rb->hit_v[s] = rh.hit.v[k];
			}
		}
	}
}

size_t rd_trace_closest_bounce(void *scene, struct rd_raybuf *rb, size_t begin, size_t end,
			       int mode)
{
	uint32_t list[TRACE_BLOCK];
	size_t traced = 0;
	for (size_t b = begin; b < end; b += TRACE_BLOCK) {
		size_t e = end - b < TRACE_BLOCK ? end : b + TRACE_BLOCK;
		size_t n = rd_raybuf_select_eq(rb, b, e, RD_PATH_ALIVE | RD_PATH_CAMERA,
					       RD_PATH_ALIVE, list);
		if (mode == 1)
			closest_packet8((RTCScene)scene, rb, list, n);
		else
			closest_single((RTCScene)scene, rb, list, n);
		traced += n;
	}
	return traced;
}

/* --- shadow rays through alpha materials --- */

/* The intersect context with the scene the filter reads (Embree passes
 * the context pointer to the filter unchanged). */
struct shadow_ctx {
	struct RTCIntersectContext ctx; /* first: the filter casts back */
	const struct rd_scene *scene;
};

static inline uint32_t float_bits(float f)
{
	uint32_t u;
	memcpy(&u, &f, sizeof(u));
	return u;
}

/* RTCRayN / RTCHitN members of lane k of an N-wide packet: Embree's
 * accessors are C++ only; the layout (rtcore_ray.h) is one array of N per
 * member, in declaration order (ray: org_x, org_y, org_z, tnear, dir_x, ...;
 * hit: Ng_x, Ng_y, Ng_z, u, v, primID, ...). */
#define RAYN_F(ray, n, member, k) (((const float *)(const void *)(ray))[(member) * (n) + (k)])
#define HITN_F(hit, n, member, k) (((const float *)(const void *)(hit))[(member) * (n) + (k)])
#define HITN_U32(hit, n, member, k) (((const uint32_t *)(const void *)(hit))[(member) * (n) + (k)])
enum { RAYN_ORG_X = 0, RAYN_ORG_Y = 1, RAYN_ORG_Z = 2, RAYN_DIR_X = 4 };
enum { HITN_U = 3, HITN_V = 4, HITN_PRIM = 5 };

/* Rejects hits on the surfaces a path would pass through. Blended surfaces
 * draw their coin from the ray and the triangle, so the decision does not
 * depend on threads or packet lanes. */
static void shadow_filter(const struct RTCFilterFunctionNArguments *args)
{
	const struct shadow_ctx *sc = (const struct shadow_ctx *)(const void *)args->context;
	const struct rd_scene *s = sc->scene;
	unsigned n = args->N;

	for (unsigned k = 0; k < n; k++) {
		if (args->valid[k] != -1)
			continue;
		uint32_t prim = HITN_U32(args->hit, n, HITN_PRIM, k);
		if (!(s->tri_shade[prim].flags & RD_TRI_ALPHA))
			continue;
		uint32_t h = rd_hash_combine(float_bits(RAYN_F(args->ray, n, RAYN_ORG_X, k)), prim);
		h = rd_hash_combine(h, float_bits(RAYN_F(args->ray, n, RAYN_ORG_Y, k)));
		h = rd_hash_combine(h, float_bits(RAYN_F(args->ray, n, RAYN_ORG_Z, k)));
		h = rd_hash_combine(h, float_bits(RAYN_F(args->ray, n, RAYN_DIR_X, k)));
		if (rd_surface_transparent(s, prim, HITN_F(args->hit, n, HITN_U, k),
					   HITN_F(args->hit, n, HITN_V, k), rd_u32_to_unit(h)))
			args->valid[k] = 0;
	}
}

static void shadow_ctx_init(struct shadow_ctx *sc, const struct rd_scene *scene, int coherent)
{
	rtcInitIntersectContext(&sc->ctx);
	sc->ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
				 : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
	sc->scene = scene;
	if (scene && scene->has_alpha)
		sc->ctx.filter = shadow_filter;
}

/* The shadow rays of the n slots in list, one at a time. */
static void shadow_single(RTCScene scene, const struct rd_scene *s, struct rd_raybuf *rb,
			  const uint32_t *list, size_t n)
{
	struct shadow_ctx sc;

	shadow_ctx_init(&sc, s, 0);
	for (size_t j = 0; j < n; j++) {
		size_t i = list[j];
		struct RTCRay r;
		r.org_x = rb->sh_org_x[i];
		r.org_y = rb->sh_org_y[i];
		r.org_z = rb->sh_org_z[i];
		r.dir_x = rb->sh_dir_x[i];
		r.dir_y = rb->sh_dir_y[i];
		r.dir_z = rb->sh_dir_z[i];
		r.tnear = 0;
		r.tfar = rb->sh_tfar[i];
		r.time = 0;
		r.mask = 0xffffffffu;
		r.id = 0;
		r.flags = 0;
		rtcOccluded1(scene, &sc.ctx, &r);
		if (r.tfar == -INFINITY)
			rb->flags[i] &= (uint8_t)~RD_PATH_SHADOW;
	}
}

/* The shadow rays of the n slots in list, eight at a time. */
static void shadow_packet8(RTCScene scene, const struct rd_scene *s, struct rd_raybuf *rb,
			   const uint32_t *list, size_t nl)
{
	struct shadow_ctx sc;
	size_t j = 0;

	shadow_ctx_init(&sc, s, 0);
	/* the fields Embree only reads, set once for every packet */
	ALIGN64 struct RTCRay8 r;
	for (int k = 0; k < 8; k++) {
		r.tnear[k] = 0;
		r.time[k] = 0;
		r.mask[k] = 0xffffffffu;
		r.id[k] = (unsigned)k;
		r.flags[k] = 0;
	}
	while (j < nl) {
		ALIGN64 int valid[8];
		size_t slot[8];
		int n = 0;

		for (; j < nl && n < 8; j++) {
			size_t i = list[j];
			slot[n] = i;
			r.org_x[n] = rb->sh_org_x[i];
			r.org_y[n] = rb->sh_org_y[i];
			r.org_z[n] = rb->sh_org_z[i];
			r.dir_x[n] = rb->sh_dir_x[i];
			r.dir_y[n] = rb->sh_dir_y[i];
			r.dir_z[n] = rb->sh_dir_z[i];
			r.tfar[n] = rb->sh_tfar[i];
			n++;
		}
		for (int k = 0; k < 8; k++) {
			valid[k] = k < n ? -1 : 0;
			if (k >= n) {
				r.org_x[k] = r.org_y[k] = r.org_z[k] = 0;
				r.dir_x[k] = r.dir_y[k] = 0;
				r.dir_z[k] = 1;
				r.tfar[k] = -1;
			}
		}
		rtcOccluded8(valid, scene, &sc.ctx, &r);
		for (int k = 0; k < n; k++)
			if (r.tfar[k] == -INFINITY)
				rb->flags[slot[k]] &= (uint8_t)~RD_PATH_SHADOW;
	}
}

void rd_trace_shadow(void *rtscene, const struct rd_scene *scene, struct rd_raybuf *rb,
		     size_t begin, size_t end, int mode)
{
	uint32_t list[TRACE_BLOCK];
	for (size_t b = begin; b < end; b += TRACE_BLOCK) {
		size_t e = end - b < TRACE_BLOCK ? end : b + TRACE_BLOCK;
		size_t n = rd_raybuf_select_any(rb, b, e, RD_PATH_SHADOW, list);
		if (mode == 1)
			shadow_packet8((RTCScene)rtscene, scene, rb, list, n);
		else
			shadow_single((RTCScene)rtscene, scene, rb, list, n);
	}
}
