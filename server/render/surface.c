/* Surface interaction: interpolated attributes, normal mapping, texture
 * lookups and the material → BSDF mapping. render/ */
#include "surface.h"
#include "lanes8.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

/* Four channels in one SSE register: a bilinear lookup does each step
 * once for RGBA, every lane the same IEEE operations as one float would */
typedef float tex_v4 __attribute__((vector_size(16)));
typedef int32_t tex_i4 __attribute__((vector_size(16)));

/* i / 255.0f of each 8-bit code (folded by the compiler, correctly
 * rounded like the division): linear channels and alpha */
#define U1(i) ((float)(i) / 255.0f)
#define U4(i) U1(i), U1((i) + 1), U1((i) + 2), U1((i) + 3)
#define U16(i) U4(i), U4((i) + 4), U4((i) + 8), U4((i) + 12)
#define U64(i) U16(i), U16((i) + 16), U16((i) + 32), U16((i) + 48)
static const float unorm8[256] = {U64(0), U64(64), U64(128), U64(192)};
#undef U64
#undef U16
#undef U4
#undef U1

/* An 8-bit texel through the per-channel tables (rgb: the sRGB curve or
 * i / 255; alpha always i / 255) */
static inline tex_v4 texel8(const unsigned char *p, const float *rgb)
{
	return (tex_v4){rgb[p[0]], rgb[p[1]], rgb[p[2]], unorm8[p[3]]};
}

/* A linear 8-bit texel: the four bytes widened and divided by 255 in one
 * register (each lane the quotient the table holds) */
static inline tex_v4 texel8_linear(const unsigned char *p)
{
#ifdef __SSE2__
	int32_t w;
	memcpy(&w, p, sizeof(w));
	__m128i z = _mm_setzero_si128();
	__m128i q = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(w), z), z);
	return (tex_v4)_mm_cvtepi32_ps(q) / 255.0f;
#else
	return texel8(p, unorm8);
#endif
}

static inline tex_v4 texelf(const float *p)
{
	tex_v4 r;
	memcpy(&r, p, sizeof(r));
	return r;
}

/* Where a bilinear lookup reads: the mip level, the two rows' first texel
 * and the two columns, the weights. It depends on the texture only
 * through its size and level count, so a second texture of the same size
 * looked up at the same (u, v, fw) reads the same places (tex_fetch). */
struct tex_at {
	const struct rd_texture *t; /* the texture it was made for; NULL: none */
	float fw;
	int level, x0, x1;
	size_t r0, r1;
	float fx, fy;
};

/* GCC (12) warns that a footprint's fields may be read unset in
 * rd_surface_init_material, where one is read only once its t is set: its
 * flow analysis does not follow at->t through the inlined lookups. Zeroing
 * the footprint instead costs 20 instructions a hit (callgrind). */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

/* Whether texture t read at filter width fw reads where at does */
static inline int tex_at_fits(const struct tex_at *at, const struct rd_texture *t, float fw)
{
	const struct rd_texture *a = at->t;
	return a && a->width == t->width && a->height == t->height &&
	       a->nlevels == t->nlevels && at->fw == fw;
}

/* The first half of the bilinear lookup of rd_texture_sample on a texture
 * with texels: where it reads */
static inline __attribute__((always_inline)) void
texture_at(const struct rd_texture *t, float u, float v, float fw, struct tex_at *at)
{
	int level = 0, top = t->nlevels - 1;

	/* the mip level whose texels are no larger than the footprint (the
	 * sharper of the two around it: a converging image stays sharp):
	 * floor(log2(texels)) is the float's unbiased exponent, which also
	 * sends an overflowed count (+inf, exponent 128) to the last level;
	 * fw > 0 keeps NaN and negatives on level 0 */
	if (top > 0 && fw > 0) {
		float texels = fw * (float)(t->width > t->height ? t->width : t->height);
		uint32_t bits;
		memcpy(&bits, &texels, sizeof(bits));
		level = (int)(bits >> 23) - 127;
		level = level < 0 ? 0 : (level < top ? level : top);
	}
	int w = top >= 0 ? t->level_w[level] : t->width;
	int h = top >= 0 ? t->level_h[level] : t->height;

	/* repeat wrapping; texel centres at half-integers; v = 0 is the
	 * bottom row (OpenGL's and assimp's convention; images are stored top
	 * row first). A coordinate of 2^23 or more is an integer (fraction 0,
	 * as for 0); a NaN or infinite one reads (0, 0) */
	if (!(fabsf(u) < 0x1p23f && fabsf(v) < 0x1p23f)) {
		int finite = isfinite(u) && isfinite(v);
		u = finite && fabsf(u) < 0x1p23f ? u : 0.0f;
		v = finite && fabsf(v) < 0x1p23f ? v : 0.0f;
	}
	/* u - floorf(u) and v's in lanes 0 and 1: below 2^23 the integer part
	 * truncates (exactly), and a negative fraction steps up by one (-f + 1
	 * is exact where |u| >= 1, and rounds as u + 1 did below); -0 stays -0,
	 * which the steps below treat as +0 */
	tex_v4 uv = {u, v, 0, 0};
	tex_v4 f = uv - __builtin_convertvector(__builtin_convertvector(uv, tex_i4), tex_v4);
	f += (tex_v4)((f < 0) & (tex_i4)(tex_v4){1, 1, 1, 1});
	/* (frac u, 1 - frac v) (1 + -f rounds as 1 - f) times the level's size */
	tex_v4 side = {(float)w, (float)h, 0, 0};
	tex_v4 xs = ((tex_v4){0, 1, 0, 0} + f * (tex_v4){1, -1, 0, 0}) * side;
	/* xs is in [0, side], sides are at most 2^14 (this is exact to
	 * 2^22): xs -/+ 0.5 are exact and the texel left of x = xs - 0.5 is
	 * floor(xs + 0.5) - 1, the truncation of a positive number minus one */
	tex_i4 i1 = __builtin_convertvector(xs + 0.5f, tex_i4), i0 = i1 - 1;
	tex_v4 fxy = (xs - 0.5f) - __builtin_convertvector(i0, tex_v4);
	float fx = fxy[0], fy = fxy[1];
	int x0 = i0[0], y0 = i0[1], x1 = i1[0], y1 = i1[1];
	/* x0, y0 are in [-1, side - 1]: one step of wrapping suffices */
	x0 = x0 < 0 ? w - 1 : x0;
	x1 = x1 >= w ? 0 : x1;
	y0 = y0 < 0 ? h - 1 : y0;
	y1 = y1 >= h ? 0 : y1;

	at->t = t;
	at->fw = fw;
	at->level = level;
	at->x0 = x0;
	at->x1 = x1;
	at->r0 = (size_t)y0 * (size_t)w;
	at->r1 = (size_t)y1 * (size_t)w;
	at->fx = fx;
	at->fy = fy;
}

/* The second half: the four texels of t where at says, blended; the order
 * of operations per channel is the reference's (the unit test compares
 * bits) */
static inline __attribute__((always_inline)) tex_v4
texture_fetch(const struct rd_texture *t, const struct tex_at *at)
{
	int level = at->level, top = t->nlevels - 1, x0 = at->x0, x1 = at->x1;
	size_t r0 = at->r0, r1 = at->r1;
	float fx = at->fx, fy = at->fy;
	tex_v4 a, b, c, d;
	if (t->rgbaf) {
		const float *px = t->rgbaf;
		a = texelf(px + 4 * (r0 + (size_t)x0));
		b = texelf(px + 4 * (r0 + (size_t)x1));
		c = texelf(px + 4 * (r1 + (size_t)x0));
		d = texelf(px + 4 * (r1 + (size_t)x1));
	} else {
		const unsigned char *px = t->rgba8 + (top >= 0 ? t->level_off[level] : 0);
		const unsigned char *p0 = px + 4 * r0, *p1 = px + 4 * r1;
		if (t->srgb) {
			const float *lut = rd_texture_srgb_decode;
			a = texel8(p0 + 4 * x0, lut);
			b = texel8(p0 + 4 * x1, lut);
			c = texel8(p1 + 4 * x0, lut);
			d = texel8(p1 + 4 * x1, lut);
		} else {
			a = texel8_linear(p0 + 4 * x0);
			b = texel8_linear(p0 + 4 * x1);
			c = texel8_linear(p1 + 4 * x0);
			d = texel8_linear(p1 + 4 * x1);
		}
	}
	return (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d);
}
#pragma GCC diagnostic pop

/* rd_texture_sample's value: (1,1,1,1) for no texture or one without
 * texels. at (may be NULL): a footprint to read through where it fits
 * (tex_at_fits), else one to fill in (t NULL where nothing was read). */
static inline __attribute__((always_inline)) tex_v4
texture_sample_at(const struct rd_scene *scene, uint32_t tex, float u, float v, float fw,
		  struct tex_at *at)
{
	const struct rd_texture *t;
	struct tex_at here;
	if (tex - 1u >= scene->ntextures)
		return (tex_v4){1, 1, 1, 1};
	t = &scene->textures[tex - 1];
	if (t->width < 1 || t->height < 1 || (!t->rgba8 && !t->rgbaf))
		return (tex_v4){1, 1, 1, 1};
	if (!at)
		at = &here;
	else if (tex_at_fits(at, t, fw))
		return texture_fetch(t, at);
	texture_at(t, u, v, fw, at);
	return texture_fetch(t, at);
}

static inline __attribute__((always_inline)) tex_v4
texture_sample(const struct rd_scene *scene, uint32_t tex, float u, float v, float fw)
{
	return texture_sample_at(scene, tex, u, v, fw, NULL);
}

void rd_texture_sample(const struct rd_scene *scene, uint32_t tex, float u, float v, float fw,
		       float out[4])
{
	tex_v4 r = texture_sample(scene, tex, u, v, fw);
	memcpy(out, &r, sizeof(r));
}

/* --- shading frames: 3-vectors in lanes 0-2 of a tex_v4, lane 3 zero;
 * each lane runs the operations of the rd_vec3 function named, in its
 * order, so the frame has rd_vec3's bits --- */

static inline tex_v4 v3_load(const float *p)
{
	return (tex_v4){p[0], p[1], p[2], 0};
}

/* p[0..2] where p[3] may be read too (its lane is cleared) */
static inline tex_v4 v3_load_padded(const float *p)
{
	tex_v4 r;
	memcpy(&r, p, sizeof(r));
	return (tex_v4)((tex_i4)r & (tex_i4){-1, -1, -1, 0});
}

static inline rd_vec3 v3_store(tex_v4 a)
{
	return rd_v3(a[0], a[1], a[2]);
}

/* rd_v3_dot */
static inline float v3_dot(tex_v4 a, tex_v4 b)
{
	tex_v4 p = a * b;
	return p[0] + p[1] + p[2];
}

/* rd_v3_cross */
static inline tex_v4 v3_cross(tex_v4 a, tex_v4 b)
{
	const tex_i4 yzx = {1, 2, 0, 3}, zxy = {2, 0, 1, 3};
	return __builtin_shuffle(a, yzx) * __builtin_shuffle(b, zxy) -
	       __builtin_shuffle(a, zxy) * __builtin_shuffle(b, yzx);
}

/* rd_v3_norm */
static inline tex_v4 v3_norm(tex_v4 a)
{
	float l = sqrtf(v3_dot(a, a));
	return l > 0.0f ? a * (1.0f / l) : a;
}

/* rd_surface_init; at (may be NULL, else its t NULL): where the normal
 * map was read */
static inline __attribute__((always_inline)) void
surface_init(struct rd_surface *s, const struct rd_scene *scene, uint32_t prim, rd_vec3 p,
	     float bu, float bv, rd_vec3 dir, float cone_width, const struct rd_material *m,
	     struct tex_at *at)
{
	const struct rd_tri_shade *ts = &scene->tri_shade[prim];
	const uint32_t *idx = ts->idx;
	uint8_t flags = ts->flags;
	float w0 = 1.0f - bu - bv;
	_Static_assert(offsetof(struct rd_tri_shade, material) == sizeof(rd_vec3),
		       "the geometric normal's fourth float is the material");
	tex_v4 n = v3_load_padded(&ts->n.x);
	float dn = v3_dot((tex_v4){dir.x, dir.y, dir.z, 0}, n);

	s->p = p;
	s->front = dn < 0;
	tex_v4 ng = s->front ? n : -n;
	s->ng = v3_store(ng);
	s->u = s->v = 0;
	s->uv_fw = 0;
	if (flags & RD_TRI_UVS) {
		/* the cone's footprint, stretched on a slanted surface (at most 4x:
		 * an isotropic filter blurs grazing views along the short axis) */
		float c = rd_maxf(fabsf(dn), 0.25f);
		s->uv_fw = cone_width / c * ts->uv_scale;
		const float *a = ts->uv;
		s->u = w0 * a[0] + bu * a[2] + bv * a[4];
		s->v = w0 * a[1] + bu * a[3] + bv * a[5];
	}
	tex_v4 ns = ng;
	/* the tangents were built around the normal the triangle's vertices
	 * carry (or its own): flipped when ns is its reverse */
	int flipped = !s->front;
	if (flags & RD_TRI_NORMALS) {
		const float *nv = scene->normals; /* 3 a vertex: the last has no 4th */
		tex_v4 vn = w0 * v3_load(nv + 3 * (size_t)idx[0]) + bu * v3_load(nv + 3 * (size_t)idx[1]) +
			    bv * v3_load(nv + 3 * (size_t)idx[2]);
		float l = sqrtf(v3_dot(vn, vn));
		if (l > 1e-12f && isfinite(l)) {
			vn = vn * (1.0f / l);
			/* the shading normal follows the side that was hit */
			flipped = v3_dot(vn, ng) < 0;
			ns = flipped ? -vn : vn;
		}
	}
	s->inside = flipped;
	if (m->tex_normal && (flags & RD_TRI_UVS)) {
		tex_v4 t, bt;
		tex_v4 tn = texture_sample_at(scene, m->tex_normal, s->u, s->v, s->uv_fw, at);
		/* z times 1: 2 tz - 1 exactly */
		float ks = m->normal_scale;
		tex_v4 d = (2 * tn - 1) * (tex_v4){ks, ks, 1, 0};
		if (flags & RD_TRI_TANGENTS) {
			const float *ta = scene->tangents;
			tex_v4 tt = w0 * v3_load_padded(ta + 4 * (size_t)idx[0]) +
				    bu * v3_load_padded(ta + 4 * (size_t)idx[1]) +
				    bv * v3_load_padded(ta + 4 * (size_t)idx[2]);
			float sign = ta[4 * idx[0] + 3] < 0 ? -1.0f : 1.0f;
			t = v3_norm(tt - ns * v3_dot(tt, ns));
			bt = v3_cross(ns, t) * sign;
			/* a back face reverses the whole frame (glTF: the mapped
			 * normal is negated); ns and bt are reversed already */
			if (flipped)
				t = -t;
		} else {
			rd_vec3 t3, b3;
			rd_v3_basis(v3_store(ns), &t3, &b3);
			t = (tex_v4){t3.x, t3.y, t3.z, 0};
			bt = (tex_v4){b3.x, b3.y, b3.z, 0};
		}
		tex_v4 nm = t * d[0] + bt * d[1] + ns * d[2];
		float l = sqrtf(v3_dot(nm, nm));
		/* a perturbed normal is kept only in the hit side's hemisphere */
		if (l > 1e-12f && isfinite(l) && v3_dot(nm, ng) > 1e-3f * l)
			ns = nm * (1.0f / l);
	}
	s->ns = v3_store(ns);
	rd_v3_basis(s->ns, &s->t, &s->b);
}

void rd_surface_init(struct rd_surface *s, const struct rd_scene *scene, uint32_t prim,
		     rd_vec3 p, float bu, float bv, rd_vec3 dir, float cone_width,
		     const struct rd_material *m)
{
	surface_init(s, scene, prim, p, bu, bv, dir, cone_width, m, NULL);
}

int rd_surface_transparent(const struct rd_scene *scene, uint32_t prim, float bu, float bv,
			   float u)
{
	const struct rd_tri_shade *ts = &scene->tri_shade[prim];
	const struct rd_material *m = &scene->materials[ts->material];
	float alpha = m->alpha;

	if (m->alpha_mode == RD_ALPHA_OPAQUE)
		return 0;
	if ((m->tex_base || m->tex_alpha) && (ts->flags & RD_TRI_UVS)) {
		/* the full-resolution alpha, whatever the ray's cone: shadow rays
		 * have none, and both must see the same surface */
		float w0 = 1.0f - bu - bv;
		const float *a = ts->uv;
		float tu = w0 * a[0] + bu * a[2] + bv * a[4], tv = w0 * a[1] + bu * a[3] + bv * a[5];
		if (m->tex_base)
			alpha *= texture_sample(scene, m->tex_base, tu, tv, 0.0f)[3];
		if (m->tex_alpha)
			alpha *= texture_sample(scene, m->tex_alpha, tu, tv, 0.0f)[0];
	}
	return m->alpha_mode == RD_ALPHA_MASK ? alpha < m->alpha_cutoff : u >= alpha;
}

/* An RGB texel of tex taken into the rendering space (textures hold sRGB
 * primaries), negatives clamped; lane 3 the alpha. at: texture_sample_at's */
static inline __attribute__((always_inline)) tex_v4
texture_rgb(const struct rd_scene *scene, uint32_t tex, float u, float v, float fw,
			  struct tex_at *at)
{
	tex_v4 t = texture_sample_at(scene, tex, u, v, fw, at);
	if (scene->tex_convert) {
		rd_vec3 c = rd_color_apply(scene->tex_to_space, v3_store(t));
		t = (tex_v4){rd_maxf(c.x, 0), rd_maxf(c.y, 0), rd_maxf(c.z, 0), t[3]};
	}
	return t;
}

rd_vec3 rd_surface_emission(const struct rd_scene *scene, uint32_t prim, float bu, float bv)
{
	const struct rd_tri_shade *ts = &scene->tri_shade[prim];
	const struct rd_material *m = &scene->materials[ts->material];
	if (!m->tex_emissive || !(ts->flags & RD_TRI_UVS))
		return m->radiance;
	float w0 = 1.0f - bu - bv;
	const float *a = ts->uv;
	tex_v4 t = texture_rgb(scene, m->tex_emissive, w0 * a[0] + bu * a[2] + bv * a[4],
			       w0 * a[1] + bu * a[3] + bv * a[5], 0.0f, NULL);
	return rd_v3_mul(m->radiance, v3_store(t));
}

/* rd_surface_material; at (may be NULL): a footprint its lookups may
 * share (surface_init's), updated to the last one made */
static inline __attribute__((always_inline)) void
surface_material(const struct rd_surface *s, const struct rd_scene *scene,
		 const struct rd_material *m, float u_lobe, struct rd_bsdf *bsdf,
		 rd_vec3 *emission, float *alpha, struct tex_at *at)
{
	float base_alpha = 1;
	rd_vec3 albedo = m->albedo;
	float rough = m->roughness, metal = m->metallic;

	if (m->tex_base) {
		/* a cut-out decides on the full-resolution alpha: averaged
		 * alpha thins foliage at a distance */
		float fw = m->alpha_mode == RD_ALPHA_MASK ? 0.0f : s->uv_fw;
		tex_v4 t = texture_rgb(scene, m->tex_base, s->u, s->v, fw, at);
		albedo = rd_v3_mul(albedo, rd_v3(rd_minf(t[0], 1), rd_minf(t[1], 1), rd_minf(t[2], 1)));
		base_alpha = t[3];
	}
	if (m->tex_mr) {
		tex_v4 mr = texture_sample_at(scene, m->tex_mr, s->u, s->v, s->uv_fw, at);
		rough *= mr[1];
		metal *= mr[2];
	}
	if (m->tex_alpha)
		base_alpha *= texture_sample_at(scene, m->tex_alpha, s->u, s->v, 0.0f, NULL)[0];
	*alpha = m->alpha_mode == RD_ALPHA_OPAQUE ? 1.0f : m->alpha * base_alpha;
	*emission = m->radiance;
	/* emission at full resolution: next-event estimation reads it so
	 * (rd_surface_emission), and MIS needs both to see one emitter */
	if (m->tex_emissive)
		*emission = rd_v3_mul(*emission,
				      v3_store(texture_rgb(scene, m->tex_emissive, s->u, s->v, 0.0f, at)));

	bsdf->albedo = albedo;
	bsdf->alpha = rough * rough;
	bsdf->eta = m->eta;
	bsdf->k = m->k;
	bsdf->ior = m->ior;
	bsdf->tint = rd_v3(1, 1, 1);
	switch (m->type) {
	case RD_MAT_CONDUCTOR:
		bsdf->kind = RD_BSDF_CONDUCTOR;
		break;
	case RD_MAT_DIELECTRIC:
		bsdf->kind = RD_BSDF_DIELECTRIC;
		bsdf->tint = albedo;
		break;
	case RD_MAT_PLASTIC:
		bsdf->kind = RD_BSDF_PLASTIC;
		break;
	case RD_MAT_PBR:
		/* one-sample choice among the glTF lobes: metal with probability
		 * metallic, else glass with probability transmission, else a
		 * dielectric coat over the base colour */
		if (u_lobe < metal) {
			bsdf->kind = RD_BSDF_CONDUCTOR;
			bsdf->eta = rd_v3(0, 0, 0);
		} else if (u_lobe < metal + (1 - metal) * m->transmission) {
			bsdf->kind = RD_BSDF_DIELECTRIC;
			bsdf->tint = albedo;
		} else {
			bsdf->kind = RD_BSDF_PLASTIC;
		}
		break;
	default:
		bsdf->kind = RD_BSDF_LAMBERT;
		break;
	}
	/* The BSDF's frame faces the incoming ray (wo.z > 0): a ray leaving
	 * glass meets the interface of relative index 1 / ior, where total
	 * internal reflection happens past the critical angle. Opaque coats
	 * (plastic) are seen from outside whichever side is hit. */
	if (bsdf->kind == RD_BSDF_DIELECTRIC && s->inside && m->ior > 0)
		bsdf->ior = 1.0f / m->ior;
}

void rd_surface_material(const struct rd_surface *s, const struct rd_scene *scene,
			 const struct rd_material *m, float u_lobe, struct rd_bsdf *bsdf,
			 rd_vec3 *emission, float *alpha)
{
	surface_material(s, scene, m, u_lobe, bsdf, emission, alpha, NULL);
}

void rd_surface_init_material(struct rd_surface *s, const struct rd_scene *scene, uint32_t prim,
			      rd_vec3 p, float bu, float bv, rd_vec3 dir, float cone_width,
			      const struct rd_material *m, float u_lobe, struct rd_bsdf *bsdf,
			      rd_vec3 *emission, float *alpha)
{
	struct tex_at at;
	at.t = NULL; /* nothing read yet */
	surface_init(s, scene, prim, p, bu, bv, dir, cone_width, m, &at);
	surface_material(s, scene, m, u_lobe, bsdf, emission, alpha, &at);
}

/* --- eight textured Lambert hits at a time (AVX2) --- */

/* rd_surface_lambert_tex8's lanes run surface_init's and surface_material's
 * float operations in their order (no FMA: target("avx2") does not enable
 * it), so each lane has the scalar call's bits (render/lanes8.h). */

/* A vertex attribute's first three floats (stride floats a vertex)
 * interpolated over the triangles of vertices i0, i1, i2 with weights
 * w0, bu, bv: w0 a0 + bu a1 + bv a2, in that order */
S8_INL void s8_interp3(const float *base, int stride, s8i i0, s8i i1, s8i i2, s8f w0, s8f bu,
		       s8f bv, s8f *x, s8f *y, s8f *z)
{
	s8i a0 = i0 * stride, a1 = i1 * stride, a2 = i2 * stride;
	*x = w0 * s8_gather(base, a0) + bu * s8_gather(base, a1) + bv * s8_gather(base, a2);
	*y = w0 * s8_gather(base, a0 + 1) + bu * s8_gather(base, a1 + 1) +
	     bv * s8_gather(base, a2 + 1);
	*z = w0 * s8_gather(base, a0 + 2) + bu * s8_gather(base, a1 + 2) +
	     bv * s8_gather(base, a2 + 2);
}

/* The bilinear RGB of eight 8-bit textures tx[l] at (u, v), filter width
 * fw: texture_at then texture_fetch per lane (alpha not read) */
S8_INL void tex8_rgb(const struct rd_texture *const tx[8], s8f u, s8f v, s8f fw, s8f *r,
		     s8f *g, s8f *b)
{
	_Alignas(32) float side[8];
	_Alignas(32) int32_t top[8], lw[8], lh[8];
	unsigned srgb = 0;
	for (int l = 0; l < 8; l++) {
		const struct rd_texture *t = tx[l];
		side[l] = (float)(t->width > t->height ? t->width : t->height);
		top[l] = t->nlevels - 1;
		srgb |= t->srgb ? 1u << l : 0u;
	}
	/* the level: the footprint's texel count's unbiased exponent */
	s8i topv = s8_loadi(top);
	s8f texels = fw * s8_load(side);
	s8i lev = (s8i)((s8u)texels >> 23) - 127;
	lev = s8_seli(lev < 0, (s8i){0}, s8_seli(lev < topv, lev, topv));
	lev = (topv > 0) & (fw > 0.0f) & lev;
	const unsigned char *base[8];
	for (int l = 0; l < 8; l++) {
		const struct rd_texture *t = tx[l];
		int k = lev[l];
		lw[l] = t->level_w[k];
		lh[l] = t->level_h[k];
		base[l] = t->rgba8 + t->level_off[k];
	}
	s8i w = s8_loadi(lw), h = s8_loadi(lh);
	/* NaN, infinite and huge coordinates read (0, 0) */
	s8i fin = s8_finite(u) & s8_finite(v);
	u = (s8f)(fin & (s8_abs(u) < 0x1p23f) & (s8i)u);
	v = (s8f)(fin & (s8_abs(v) < 0x1p23f) & (s8i)v);
	s8f fu = u - __builtin_convertvector(__builtin_convertvector(u, s8i), s8f);
	s8f fv = v - __builtin_convertvector(__builtin_convertvector(v, s8i), s8f);
	const s8f one = _mm256_set1_ps(1.0f);
	fu = fu + (s8f)((fu < 0.0f) & (s8i)one);
	fv = fv + (s8f)((fv < 0.0f) & (s8i)one);
	s8f xs = (0.0f + fu * 1.0f) * __builtin_convertvector(w, s8f);
	s8f ys = (1.0f + fv * -1.0f) * __builtin_convertvector(h, s8f);
	s8i x1 = __builtin_convertvector(xs + 0.5f, s8i), x0 = x1 - 1;
	s8i y1 = __builtin_convertvector(ys + 0.5f, s8i), y0 = y1 - 1;
	s8f fx = (xs - 0.5f) - __builtin_convertvector(x0, s8f);
	s8f fy = (ys - 0.5f) - __builtin_convertvector(y0, s8f);
	x0 = s8_seli(x0 < 0, w - 1, x0);
	x1 = s8_seli(x1 >= w, (s8i){0}, x1);
	y0 = s8_seli(y0 < 0, h - 1, y0);
	y1 = s8_seli(y1 >= h, (s8i){0}, y1);
	s8i r0 = y0 * w, r1 = y1 * w;
	s8i oa = 4 * (r0 + x0), ob = 4 * (r0 + x1), oc = 4 * (r1 + x0), od = 4 * (r1 + x1);
	_Alignas(32) int32_t ta[8], tb[8], tc[8], td[8];
	for (int l = 0; l < 8; l++) {
		memcpy(&ta[l], base[l] + oa[l], 4);
		memcpy(&tb[l], base[l] + ob[l], 4);
		memcpy(&tc[l], base[l] + oc[l], 4);
		memcpy(&td[l], base[l] + od[l], 4);
	}
	s8i q[4] = {s8_loadi(ta), s8_loadi(tb), s8_loadi(tc), s8_loadi(td)};
	s8i sm = (s8i){0} + (int32_t)srgb;
	sm = (sm & (s8i){1, 2, 4, 8, 16, 32, 64, 128}) != 0;
	s8f c[4][3];
	for (int k = 0; k < 4; k++)
		for (int ch = 0; ch < 3; ch++) {
			s8i code = (q[k] >> (8 * ch)) & 0xff;
			/* texel8_linear's quotient; texel8's table for sRGB */
			s8f lin = __builtin_convertvector(code, s8f) / 255.0f;
			if (srgb == 0xffu)
				c[k][ch] = s8_gather(rd_texture_srgb_decode, code);
			else if (srgb == 0)
				c[k][ch] = lin;
			else
				c[k][ch] = s8_sel(sm, s8_gather(rd_texture_srgb_decode, code), lin);
		}
	s8f *out[3] = {r, g, b};
	for (int ch = 0; ch < 3; ch++)
		*out[ch] = (1 - fy) * ((1 - fx) * c[0][ch] + fx * c[1][ch]) +
			   fy * ((1 - fx) * c[2][ch] + fx * c[3][ch]);
}

/* A texture index+1 this path reads: 8-bit texels, one level or more
 * (byte offsets within a level fit an int32) */
static inline const struct rd_texture *tex8_of(const struct rd_scene *s, uint32_t tex)
{
	if (tex - 1u >= s->ntextures)
		return NULL;
	const struct rd_texture *t = &s->textures[tex - 1];
	return t->width >= 1 && t->height >= 1 && t->rgba8 && !t->rgbaf && t->nlevels >= 1 &&
			       (size_t)t->width * (size_t)t->height < (1u << 28)
		       ? t
		       : NULL;
}

S8_TGT unsigned rd_surface_lambert_tex8(const struct rd_scene *s, const uint32_t prim[8],
					const struct rd_material *const m[8], const float bu_[8],
					const float bv_[8], const float dir[3][8],
					const float cone_w[8], float ns_out[3][8],
					float albedo_out[3][8])
{
	if (s->tex_convert || s->ntriangles >= (1u << 26) || s->nvertices >= (1u << 28))
		return 0;
	const struct rd_texture *tn[8] = {0}, *tb[8] = {0};
	unsigned ok = 0, has_n = 0, has_b = 0, has_vn = 0;
	int any_n = -1, any_b = -1;
	for (int l = 0; l < 8; l++) {
		const struct rd_tri_shade *ts = &s->tri_shade[prim[l]];
		const struct rd_material *mt = m[l];
		if (!(ts->flags & RD_TRI_UVS))
			continue;
		if (mt->tex_base && !(tb[l] = tex8_of(s, mt->tex_base)))
			continue;
		if (mt->tex_normal &&
		    (!(ts->flags & RD_TRI_TANGENTS) || !(tn[l] = tex8_of(s, mt->tex_normal))))
			continue;
		ok |= 1u << l;
		has_n |= tn[l] ? 1u << l : 0u;
		has_b |= tb[l] ? 1u << l : 0u;
		has_vn |= ts->flags & RD_TRI_NORMALS ? 1u << l : 0u;
		if (tn[l])
			any_n = l;
		if (tb[l])
			any_b = l;
	}
	if (!ok)
		return 0;
	/* lanes without a texture read another lane's (and drop it) */
	for (int l = 0; l < 8; l++) {
		if (!tn[l] && any_n >= 0)
			tn[l] = tn[any_n];
		if (!tb[l] && any_b >= 0)
			tb[l] = tb[any_b];
	}
	const s8i bit = {1, 2, 4, 8, 16, 32, 64, 128};
#define S8_MASK(b) ((((s8i){0} + (int32_t)(b)) & bit) != 0)

	/* the triangle record's fields, 16 floats a record */
	const float *tsf = (const float *)(const void *)s->tri_shade;
	s8i rec = s8_loadi((const int32_t *)(const void *)prim) * 16;
	s8f nx = s8_gather(tsf, rec), ny = s8_gather(tsf, rec + 1), nz = s8_gather(tsf, rec + 2);
	const int io = (int)(offsetof(struct rd_tri_shade, idx) / 4);
	const int uo = (int)(offsetof(struct rd_tri_shade, uv) / 4);
	const int so = (int)(offsetof(struct rd_tri_shade, uv_scale) / 4);
	s8i i0 = s8_gatheri((const int32_t *)(const void *)tsf, rec + io);
	s8i i1 = s8_gatheri((const int32_t *)(const void *)tsf, rec + io + 1);
	s8i i2 = s8_gatheri((const int32_t *)(const void *)tsf, rec + io + 2);
	s8f dx = s8_load(dir[0]), dy = s8_load(dir[1]), dz = s8_load(dir[2]);
	s8f bu = s8_load(bu_), bv = s8_load(bv_);
	s8f w0 = 1.0f - bu - bv;

	/* surface_init: the side hit, the geometric normal there */
	s8f dn = dx * nx + dy * ny + dz * nz;
	s8i front = dn < 0.0f;
	s8f gx = s8_sel(front, nx, -nx), gy = s8_sel(front, ny, -ny), gz = s8_sel(front, nz, -nz);
	/* the cone's footprint and the texture coordinates */
	s8f cdn = _mm256_max_ps(s8_abs(dn), _mm256_set1_ps(0.25f));
	s8f fw = s8_load(cone_w) / cdn * s8_gather(tsf, rec + so);
	s8f u = w0 * s8_gather(tsf, rec + uo) + bu * s8_gather(tsf, rec + uo + 2) +
		bv * s8_gather(tsf, rec + uo + 4);
	s8f v = w0 * s8_gather(tsf, rec + uo + 1) + bu * s8_gather(tsf, rec + uo + 3) +
		bv * s8_gather(tsf, rec + uo + 5);

	/* the vertex normals, interpolated and turned to ng's side */
	s8f sx = gx, sy = gy, sz = gz;
	s8i flipped = ~front;
	if (has_vn & ok) {
		s8i on = S8_MASK(has_vn);
		s8f vx, vy, vz;
		s8_interp3(s->normals, 3, i0 & on, i1 & on, i2 & on, w0, bu, bv, &vx, &vy, &vz);
		s8f vl = s8_sqrt(vx * vx + vy * vy + vz * vz);
		s8i good = on & (vl > 1e-12f) & s8_finite(vl);
		s8f il = 1.0f / vl;
		vx = vx * il, vy = vy * il, vz = vz * il;
		s8i fl = vx * gx + vy * gy + vz * gz < 0.0f;
		flipped = s8_seli(good, fl, flipped);
		sx = s8_sel(good, s8_sel(fl, -vx, vx), gx);
		sy = s8_sel(good, s8_sel(fl, -vy, vy), gy);
		sz = s8_sel(good, s8_sel(fl, -vz, vz), gz);
	}

	/* the normal map, in the frame of the interpolated tangents */
	if (has_n & ok) {
		_Alignas(32) float ks[8];
		for (int l = 0; l < 8; l++)
			ks[l] = m[l]->normal_scale;
		s8f mr, mg, mb;
		tex8_rgb(tn, u, v, fw, &mr, &mg, &mb);
		s8f ksv = s8_load(ks);
		s8f d0 = (2 * mr - 1) * ksv, d1 = (2 * mg - 1) * ksv, d2 = (2 * mb - 1) * 1.0f;
		s8i on = S8_MASK(has_n & ok);
		s8f tx, ty, tz;
		s8_interp3(s->tangents, 4, i0 & on, i1 & on, i2 & on, w0, bu, bv, &tx, &ty, &tz);
		s8f sign = s8_sel(s8_gather(s->tangents, (i0 & on) * 4 + 3) < 0.0f,
				  _mm256_set1_ps(-1.0f), _mm256_set1_ps(1.0f));
		/* t = v3_norm(tt - ns dot(tt, ns)) */
		s8f dt = tx * sx + ty * sy + tz * sz;
		tx = tx - sx * dt, ty = ty - sy * dt, tz = tz - sz * dt;
		s8f tl = s8_sqrt(tx * tx + ty * ty + tz * tz);
		s8i tpos = tl > 0.0f;
		s8f itl = 1.0f / tl;
		tx = s8_sel(tpos, tx * itl, tx), ty = s8_sel(tpos, ty * itl, ty);
		tz = s8_sel(tpos, tz * itl, tz);
		/* bt = ns x t times the sign; a back face reverses t */
		s8f bx = (sy * tz - sz * ty) * sign, by = (sz * tx - sx * tz) * sign;
		s8f bz = (sx * ty - sy * tx) * sign;
		tx = s8_sel(flipped, -tx, tx), ty = s8_sel(flipped, -ty, ty);
		tz = s8_sel(flipped, -tz, tz);
		s8f mx = tx * d0 + bx * d1 + sx * d2, my = ty * d0 + by * d1 + sy * d2;
		s8f mz = tz * d0 + bz * d1 + sz * d2;
		s8f ml = s8_sqrt(mx * mx + my * my + mz * mz);
		s8i keep = on & (ml > 1e-12f) & s8_finite(ml) & (mx * gx + my * gy + mz * gz > 1e-3f * ml);
		s8f iml = 1.0f / ml;
		sx = s8_sel(keep, mx * iml, sx), sy = s8_sel(keep, my * iml, sy);
		sz = s8_sel(keep, mz * iml, sz);
	}

	/* surface_material: the albedo times the base colour (at most 1) */
	_Alignas(32) float al[3][8];
	for (int l = 0; l < 8; l++) {
		al[0][l] = m[l]->albedo.x;
		al[1][l] = m[l]->albedo.y;
		al[2][l] = m[l]->albedo.z;
	}
	s8f ax = s8_load(al[0]), ay = s8_load(al[1]), az = s8_load(al[2]);
	if (has_b & ok) {
		s8f br, bg, bb;
		tex8_rgb(tb, u, v, fw, &br, &bg, &bb);
		s8i on = S8_MASK(has_b & ok);
		const s8f one = _mm256_set1_ps(1.0f);
		ax = s8_sel(on, ax * _mm256_min_ps(br, one), ax);
		ay = s8_sel(on, ay * _mm256_min_ps(bg, one), ay);
		az = s8_sel(on, az * _mm256_min_ps(bb, one), az);
	}
#undef S8_MASK
	s8_store(ns_out[0], sx), s8_store(ns_out[1], sy), s8_store(ns_out[2], sz);
	s8_store(albedo_out[0], ax), s8_store(albedo_out[1], ay), s8_store(albedo_out[2], az);
	return ok;
}
