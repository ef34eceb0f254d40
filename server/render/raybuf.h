/* The ray buffer: one slot per path in flight, structure of arrays. Only
 * these accessors know the layout, so it can change here alone.
 * render/ — the block Embree reads and writes (ray, hit), the path state only
 * shading reads (throughput, radiance, pixel, depth, sample, pdf, flags), and
 * the pending shadow ray. */
#ifndef RD_RENDER_RAYBUF_H
#define RD_RENDER_RAYBUF_H

#include <emmintrin.h>
#include <stddef.h>
#include <stdint.h>

#include "core/err.h"
#include "core/vec.h"

/* Slot flags */
enum {
	RD_PATH_ALIVE = 1u << 0,  /* a ray is to be traced or has just been */
	RD_PATH_CAMERA = 1u << 1, /* the current ray is a camera ray */
	RD_PATH_NEW = 1u << 2,    /* the slot takes a new camera ray next step */
	RD_PATH_SHADOW = 1u << 3, /* a shadow ray is pending (cleared if occluded) */
	RD_PATH_DONE = 1u << 4,    /* the path ended this step: deposit it */
	RD_PATH_SPECULAR = 1u << 5,/* the last bounce was a delta lobe: no MIS */
	RD_PATH_WAS_CAMERA = 1u << 6 /* still the camera ray, past alpha cut-outs */
};

#define RD_RAYBUF_NO_HIT 0xffffffffu

struct rd_raybuf {
	size_t n; /* slots */
	void *block;

	/* ray: origin, direction, [tnear, tfar]; after tracing tfar is the hit t */
	float *org_x, *org_y, *org_z, *dir_x, *dir_y, *dir_z, *tnear, *tfar;
	/* hit: primitive (RD_RAYBUF_NO_HIT on a miss) and barycentrics */
	uint32_t *hit_prim;
	float *hit_u, *hit_v;

	/* path state */
	float *beta_r, *beta_g, *beta_b; /* throughput */
	float *rad_r, *rad_g, *rad_b;    /* radiance gathered so far */
	float *pdf_bsdf;                 /* solid-angle pdf of the last BSDF sample */
	/* ray cone (Akenine-Möller et al. 2019, "Texture Level of Detail
	 * Strategies for Real-Time Ray Tracing"): width at the ray's origin
	 * (m) and spread angle (rad), for texture filtering */
	float *cone_w, *cone_s;
	/* the path's last scattering vertex (the camera for camera rays):
	 * where MIS weights are taken, even past alpha cut-outs, whose
	 * pass-throughs move the ray origin but are not vertices */
	float *vtx_x, *vtx_y, *vtx_z;
	uint32_t *pixel, *sample;
	/* the sampler's per-path values, set with the camera ray: the
	 * pixel and stream hash and the bit-reversed sample index */
	uint32_t *phash, *rindex;
	uint32_t *depth; /* bounces (low 16 bits), alpha pass-throughs at this depth (high 16) */
	uint8_t *flags;

	/* pending shadow ray and what it adds if unoccluded */
	float *sh_org_x, *sh_org_y, *sh_org_z, *sh_dir_x, *sh_dir_y, *sh_dir_z, *sh_tfar;
	float *sh_r, *sh_g, *sh_b;
};

/* Sizes the buffer for n slots (all flags 0). No allocation afterwards. */
enum rd_status rd_raybuf_init(struct rd_raybuf *rb, size_t n, struct rd_error *err);
void rd_raybuf_release(struct rd_raybuf *rb);

static inline rd_vec3 rd_raybuf_org(const struct rd_raybuf *rb, size_t i)
{
	return rd_v3(rb->org_x[i], rb->org_y[i], rb->org_z[i]);
}
static inline rd_vec3 rd_raybuf_dir(const struct rd_raybuf *rb, size_t i)
{
	return rd_v3(rb->dir_x[i], rb->dir_y[i], rb->dir_z[i]);
}
static inline void rd_raybuf_set_ray(struct rd_raybuf *rb, size_t i, rd_vec3 o, rd_vec3 d,
				     float tnear, float tfar)
{
	rb->org_x[i] = o.x; rb->org_y[i] = o.y; rb->org_z[i] = o.z;
	rb->dir_x[i] = d.x; rb->dir_y[i] = d.y; rb->dir_z[i] = d.z;
	rb->tnear[i] = tnear;
	rb->tfar[i] = tfar;
}
static inline rd_vec3 rd_raybuf_vertex(const struct rd_raybuf *rb, size_t i)
{
	return rd_v3(rb->vtx_x[i], rb->vtx_y[i], rb->vtx_z[i]);
}
static inline void rd_raybuf_set_vertex(struct rd_raybuf *rb, size_t i, rd_vec3 p)
{
	rb->vtx_x[i] = p.x; rb->vtx_y[i] = p.y; rb->vtx_z[i] = p.z;
}
static inline rd_vec3 rd_raybuf_beta(const struct rd_raybuf *rb, size_t i)
{
	return rd_v3(rb->beta_r[i], rb->beta_g[i], rb->beta_b[i]);
}
static inline void rd_raybuf_set_beta(struct rd_raybuf *rb, size_t i, rd_vec3 b)
{
	rb->beta_r[i] = b.x; rb->beta_g[i] = b.y; rb->beta_b[i] = b.z;
}
static inline rd_vec3 rd_raybuf_rad(const struct rd_raybuf *rb, size_t i)
{
	return rd_v3(rb->rad_r[i], rb->rad_g[i], rb->rad_b[i]);
}
static inline void rd_raybuf_add_rad(struct rd_raybuf *rb, size_t i, rd_vec3 l)
{
	rb->rad_r[i] += l.x; rb->rad_g[i] += l.y; rb->rad_b[i] += l.z;
}
static inline void rd_raybuf_set_shadow(struct rd_raybuf *rb, size_t i, rd_vec3 o, rd_vec3 d,
					float tfar, rd_vec3 contrib)
{
	rb->sh_org_x[i] = o.x; rb->sh_org_y[i] = o.y; rb->sh_org_z[i] = o.z;
	rb->sh_dir_x[i] = d.x; rb->sh_dir_y[i] = d.y; rb->sh_dir_z[i] = d.z;
	rb->sh_tfar[i] = tfar;
	rb->sh_r[i] = contrib.x; rb->sh_g[i] = contrib.y; rb->sh_b[i] = contrib.z;
}
static inline rd_vec3 rd_raybuf_shadow_contrib(const struct rd_raybuf *rb, size_t i)
{
	return rd_v3(rb->sh_r[i], rb->sh_g[i], rb->sh_b[i]);
}

/* The slots i in [b, e) whose flags have (flags & mask) == want (select_eq)
 * or (flags & mask) != 0 (select_any), in slot order into out; returns
 * their count. Sixteen flags a compare: a scan of slots with a branch on
 * each lost more to mispredicted branches than it spent on the rest. The
 * flags array has 16 bytes of padding at least (rd_raybuf_init), so the
 * last block reads within it; lanes at e or past are dropped. */
static inline size_t rd_raybuf__select(const struct rd_raybuf *rb, size_t b, size_t e,
				       uint8_t mask, uint8_t want, int any, uint32_t *out)
{
	const __m128i m = _mm_set1_epi8((char)mask), w = _mm_set1_epi8((char)want);
	size_t n = 0;
	for (size_t i = b; i < e; i += 16) {
		__m128i f = _mm_and_si128(_mm_loadu_si128((const __m128i *)(const void *)(rb->flags + i)), m);
		unsigned bits = (unsigned)_mm_movemask_epi8(_mm_cmpeq_epi8(f, w));
		if (any)
			bits = ~bits & 0xffffu;
		if (e - i < 16)
			bits &= (1u << (e - i)) - 1u;
		if (bits == 0xffffu) {
			/* a full block (a new pass, its camera rays, their
			 * misses): sixteen indices in four stores */
			__m128i x = _mm_add_epi32(_mm_set1_epi32((int)i), _mm_setr_epi32(0, 1, 2, 3));
			for (int q = 0; q < 4; q++, x = _mm_add_epi32(x, _mm_set1_epi32(4)))
				_mm_storeu_si128((__m128i *)(void *)(out + n + 4 * q), x);
			n += 16;
			continue;
		}
		for (; bits; bits &= bits - 1u)
			out[n++] = (uint32_t)(i + (unsigned)__builtin_ctz(bits));
	}
	return n;
}
static inline size_t rd_raybuf_select_eq(const struct rd_raybuf *rb, size_t b, size_t e,
					 uint8_t mask, uint8_t want, uint32_t *out)
{
	return rd_raybuf__select(rb, b, e, mask, want, 0, out);
}
static inline size_t rd_raybuf_select_any(const struct rd_raybuf *rb, size_t b, size_t e,
					  uint8_t mask, uint32_t *out)
{
	return rd_raybuf__select(rb, b, e, mask, 0, 1, out);
}

/* How many slots in [b, e) have any flag of mask. */
static inline size_t rd_raybuf_count_any(const struct rd_raybuf *rb, size_t b, size_t e,
					 uint8_t mask)
{
	const __m128i m = _mm_set1_epi8((char)mask), z = _mm_setzero_si128();
	size_t n = 0;
	for (size_t i = b; i < e; i += 16) {
		__m128i f = _mm_and_si128(_mm_loadu_si128((const __m128i *)(const void *)(rb->flags + i)), m);
		unsigned bits = ~(unsigned)_mm_movemask_epi8(_mm_cmpeq_epi8(f, z)) & 0xffffu;
		if (e - i < 16)
			bits &= (1u << (e - i)) - 1u;
		n += (size_t)__builtin_popcount(bits);
	}
	return n;
}

#endif
