/* What shading needs at a hit: position, geometric and shading normals
 * (vertex normals and normal maps), texture coordinates, and the material
 * evaluated there as a BSDF, emission and opacity. render/ */
#ifndef RD_RENDER_SURFACE_H
#define RD_RENDER_SURFACE_H

#include <stdint.h>

#include "core/vec.h"
#include "render/bsdf.h"
#include "scene/scene.h"

struct rd_surface {
	rd_vec3 p;
	rd_vec3 ng;    /* unit geometric normal, on the side of the incoming ray */
	rd_vec3 ns;    /* unit shading normal, in ng's hemisphere */
	rd_vec3 t, b;  /* tangent frame around ns */
	float u, v;    /* texture coordinates (0 when the mesh has none) */
	float uv_fw;   /* texture filter width in uv units (0: the finest level) */
	int front;     /* the ray hit the side the triangle normal points to */
	/* the ray came from inside the surface: from the side opposite the
	 * interpolated vertex normal where the mesh has them (they say which
	 * way is out), else opposite the triangle's normal. Refraction
	 * reads it: leaving glass is the interface with 1 / ior. */
	int inside;
};

/* Fills s for triangle prim hit at p with Embree barycentrics (bu, bv)
 * by a ray of direction dir whose ray cone is cone_width wide there (m;
 * 0: textures at full resolution). Normal maps of m are applied. */
void rd_surface_init(struct rd_surface *s, const struct rd_scene *scene, uint32_t prim,
		     rd_vec3 p, float bu, float bv, rd_vec3 dir, float cone_width,
		     const struct rd_material *m);

/* The material at s: its BSDF (a metal/rough PBR material picks metal,
 * glass or plastic with probability metallic / transmission using u_lobe,
 * an unbiased one-sample choice), its emitted radiance and its opacity
 * (alpha; 1 for opaque materials). */
void rd_surface_material(const struct rd_surface *s, const struct rd_scene *scene,
			 const struct rd_material *m, float u_lobe, struct rd_bsdf *bsdf,
			 rd_vec3 *emission, float *alpha);

/* rd_surface_init then rd_surface_material, the same bits, where the
 * material's textures of the normal map's size are read at the texels
 * and weights the normal map's lookup found (the general kernel's call). */
void rd_surface_init_material(struct rd_surface *s, const struct rd_scene *scene, uint32_t prim,
			      rd_vec3 p, float bu, float bv, rd_vec3 dir, float cone_width,
			      const struct rd_material *m, float u_lobe, struct rd_bsdf *bsdf,
			      rd_vec3 *emission, float *alpha);

/* rd_surface_init_material's shading normal ns and BSDF albedo for eight
 * hits (prim, material, Embree barycentrics, ray direction dir[axis][lane]
 * and cone width), the same bits, in AVX2 (the caller checks the CPU):
 * for opaque Lambert materials whose textures are 8-bit, on triangles
 * with texture coordinates (and tangents where there is a normal map),
 * in a scene without a texture colour conversion. Returns the lanes it
 * did; the others are left to the scalar call. */
unsigned rd_surface_lambert_tex8(const struct rd_scene *s, const uint32_t prim[8],
				 const struct rd_material *const m[8], const float bu[8],
				 const float bv[8], const float dir[3][8], const float cone_w[8],
				 float ns[3][8], float albedo[3][8]);

/* The radiance triangle prim emits at barycentrics (bu, bv): its
 * material's radiance times its emission texture (full resolution). */
rd_vec3 rd_surface_emission(const struct rd_scene *scene, uint32_t prim, float bu, float bv);

/* Whether a ray passes through triangle prim at barycentrics (bu, bv):
 * for a cut-out (mask) material when its alpha is below the cutoff, for a
 * blended one with probability 1 - alpha, decided by u in [0, 1). Paths and
 * shadow rays both ask this, so next-event estimation sees through exactly
 * the surfaces paths pass. Opaque materials: 0. */
int rd_surface_transparent(const struct rd_scene *scene, uint32_t prim, float bu, float bv,
			   float u);

/* Whether material m needs the general path (textures, vertex normals or a
 * BSDF other than Lambert) rather than the flat Lambert one. */
static inline int rd_material_is_plain_lambert(const struct rd_material *m)
{
	return (m->type == RD_MAT_LAMBERT || m->type == RD_MAT_EMITTER) && !m->tex_base &&
	       !m->tex_normal && !m->tex_emissive && m->alpha_mode == RD_ALPHA_OPAQUE;
}

/* Bilinear lookup with wrapping of texture index+1 `tex` at (u, v), in
 * linear values (sRGB textures decoded); (1,1,1,1) when tex is 0. fw is
 * the filter width in uv units: the lookup reads the mip level whose
 * texels are at most fw wide (0: level 0). */
void rd_texture_sample(const struct rd_scene *scene, uint32_t tex, float u, float v, float fw,
		       float out[4]);

/* World direction to and from the local frame (t, b, ns). */
static inline rd_vec3 rd_surface_to_local(const struct rd_surface *s, rd_vec3 w)
{
	return rd_v3(rd_v3_dot(w, s->t), rd_v3_dot(w, s->b), rd_v3_dot(w, s->ns));
}
static inline rd_vec3 rd_surface_to_world(const struct rd_surface *s, rd_vec3 l)
{
	return rd_v3_add(rd_v3_add(rd_v3_scale(s->t, l.x), rd_v3_scale(s->b, l.y)),
			 rd_v3_scale(s->ns, l.z));
}

#endif
