/* Surface interaction: interpolated attributes, normal mapping, texture
 * lookups and the material → BSDF mapping. render/ */
#include "surface.h"

#include <math.h>
#include <pthread.h>

static float srgb_lut[256];
static pthread_once_t srgb_once = PTHREAD_ONCE_INIT;

/* The sRGB decoding curve (IEC 61966-2-1) for 8-bit texels. */
static void srgb_lut_init(void)
{
	for (int i = 0; i < 256; i++) {
		float c = (float)i / 255.0f;
		srgb_lut[i] = c <= 0.04045f ? c / 12.92f : powf((c + 0.055f) / 1.055f, 2.4f);
	}
}

static void texel(const struct rd_texture *t, const unsigned char *px8, int w, int x, int y,
		  float out[4])
{
	size_t i = 4 * ((size_t)y * (size_t)w + (size_t)x);
	if (t->rgbaf) {
		for (int c = 0; c < 4; c++)
			out[c] = t->rgbaf[i + (size_t)c];
		return;
	}
	for (int c = 0; c < 3; c++)
		out[c] = t->srgb ? srgb_lut[px8[i + (size_t)c]] : px8[i + (size_t)c] / 255.0f;
	out[3] = px8[i + 3] / 255.0f;
}

void rd_texture_sample(const struct rd_scene *scene, uint32_t tex, float u, float v, float fw,
		       float out[4])
{
	const struct rd_texture *t;
	float a[4], b[4], c[4], d[4];
	int level = 0, w, h;

	out[0] = out[1] = out[2] = out[3] = 1.0f;
	if (tex == 0 || tex > scene->ntextures)
		return;
	t = &scene->textures[tex - 1];
	if (t->width < 1 || t->height < 1 || (!t->rgba8 && !t->rgbaf))
		return;
	pthread_once(&srgb_once, srgb_lut_init);
	if (!isfinite(u) || !isfinite(v))
		u = v = 0;
	/* the mip level whose texels are no larger than the footprint (the
	 * sharper of the two around it: a converging image stays sharp) */
	if (t->nlevels > 1 && fw > 0) {
		float texels = fw * (float)(t->width > t->height ? t->width : t->height);
		if (!(texels < 3e38f)) {
			level = t->nlevels - 1; /* overflowed (or fw was +inf): frexpf has no exponent for it */
		} else if (texels >= 2.0f) {
			int e;
			frexpf(texels, &e); /* texels in [2^(e-1), 2^e) */
			level = e - 1 < t->nlevels - 1 ? e - 1 : t->nlevels - 1;
		}
	}
	w = t->nlevels > 0 ? t->level_w[level] : t->width;
	h = t->nlevels > 0 ? t->level_h[level] : t->height;
	const unsigned char *px8 = t->rgba8 ? t->rgba8 + (t->nlevels > 0 ? t->level_off[level] : 0) : NULL;
	/* repeat wrapping; texel centres at half-integers; v = 0 is the
	 * bottom row (OpenGL's and assimp's convention; images are stored top
	 * row first) */
	float x = (u - floorf(u)) * (float)w - 0.5f;
	float y = (1.0f - (v - floorf(v))) * (float)h - 0.5f;
	int x0 = (int)floorf(x), y0 = (int)floorf(y);
	float fx = x - (float)x0, fy = y - (float)y0;
	int x1 = x0 + 1, y1 = y0 + 1;
	/* x, y are in [-0.5, side - 0.5]: one step of wrapping suffices */
	x0 = x0 < 0 ? x0 + w : (x0 >= w ? x0 - w : x0);
	x1 = x1 >= w ? x1 - w : x1;
	y0 = y0 < 0 ? y0 + h : (y0 >= h ? y0 - h : y0);
	y1 = y1 >= h ? y1 - h : y1;
	texel(t, px8, w, x0, y0, a);
	texel(t, px8, w, x1, y0, b);
	texel(t, px8, w, x0, y1, c);
	texel(t, px8, w, x1, y1, d);
	for (int k = 0; k < 4; k++)
		out[k] = (1 - fy) * ((1 - fx) * a[k] + fx * b[k]) + fy * ((1 - fx) * c[k] + fx * d[k]);
}

static rd_vec3 vattr3(const float *a, const uint32_t *idx, float w0, float w1, float w2, int stride)
{
	const float *p0 = a + (size_t)stride * idx[0], *p1 = a + (size_t)stride * idx[1];
	const float *p2 = a + (size_t)stride * idx[2];
	return rd_v3(w0 * p0[0] + w1 * p1[0] + w2 * p2[0], w0 * p0[1] + w1 * p1[1] + w2 * p2[1],
		     w0 * p0[2] + w1 * p1[2] + w2 * p2[2]);
}

void rd_surface_init(struct rd_surface *s, const struct rd_scene *scene, uint32_t prim,
		     rd_vec3 p, float bu, float bv, rd_vec3 dir, float cone_width,
		     const struct rd_material *m)
{
	const struct rd_tri_shade *ts = &scene->tri_shade[prim];
	const uint32_t *idx = ts->idx;
	uint8_t flags = ts->flags;
	float w0 = 1.0f - bu - bv;
	rd_vec3 n = ts->n;

	s->p = p;
	s->front = rd_v3_dot(dir, n) < 0;
	s->ng = s->front ? n : rd_v3_neg(n);
	s->u = s->v = 0;
	s->uv_fw = 0;
	if (flags & RD_TRI_UVS) {
		/* the cone's footprint, stretched on a slanted surface (at most 4x:
		 * an isotropic filter blurs grazing views along the short axis) */
		float c = rd_maxf(fabsf(rd_v3_dot(dir, n)), 0.25f);
		s->uv_fw = cone_width / c * ts->uv_scale;
		const float *a = ts->uv;
		s->u = w0 * a[0] + bu * a[2] + bv * a[4];
		s->v = w0 * a[1] + bu * a[3] + bv * a[5];
	}
	rd_vec3 ns = s->ng;
	/* the tangents were built around the normal the triangle's vertices
	 * carry (or its own): flipped when ns is its reverse */
	int flipped = !s->front;
	if (flags & RD_TRI_NORMALS) {
		rd_vec3 vn = vattr3(scene->normals, idx, w0, bu, bv, 3);
		float l = rd_v3_len(vn);
		if (l > 1e-12f && isfinite(l)) {
			vn = rd_v3_scale(vn, 1.0f / l);
			/* the shading normal follows the side that was hit */
			flipped = rd_v3_dot(vn, s->ng) < 0;
			ns = flipped ? rd_v3_neg(vn) : vn;
		}
	}
	if (m->tex_normal && (flags & RD_TRI_UVS)) {
		float tn[4];
		rd_vec3 t, bt;
		rd_texture_sample(scene, m->tex_normal, s->u, s->v, s->uv_fw, tn);
		rd_vec3 d = rd_v3((2 * tn[0] - 1) * m->normal_scale, (2 * tn[1] - 1) * m->normal_scale,
				  2 * tn[2] - 1);
		if (flags & RD_TRI_TANGENTS) {
			const float *ta = scene->tangents;
			rd_vec3 tt = vattr3(ta, idx, w0, bu, bv, 4);
			float sign = ta[4 * idx[0] + 3] < 0 ? -1.0f : 1.0f;
			t = rd_v3_norm(rd_v3_sub(tt, rd_v3_scale(ns, rd_v3_dot(tt, ns))));
			bt = rd_v3_scale(rd_v3_cross(ns, t), sign);
			/* a back face reverses the whole frame (glTF: the mapped
			 * normal is negated); ns and bt are reversed already */
			if (flipped)
				t = rd_v3_neg(t);
		} else {
			rd_v3_basis(ns, &t, &bt);
		}
		rd_vec3 nm = rd_v3_add(rd_v3_add(rd_v3_scale(t, d.x), rd_v3_scale(bt, d.y)),
				       rd_v3_scale(ns, d.z));
		float l = rd_v3_len(nm);
		/* a perturbed normal is kept only in the hit side's hemisphere */
		if (l > 1e-12f && isfinite(l) && rd_v3_dot(nm, s->ng) > 1e-3f * l)
			ns = rd_v3_scale(nm, 1.0f / l);
	}
	s->ns = ns;
	rd_v3_basis(ns, &s->t, &s->b);
}

int rd_surface_transparent(const struct rd_scene *scene, uint32_t prim, float bu, float bv,
			   float u)
{
	const struct rd_tri_shade *ts = &scene->tri_shade[prim];
	const struct rd_material *m = &scene->materials[ts->material];
	float alpha = m->alpha;

	if (m->alpha_mode == RD_ALPHA_OPAQUE)
		return 0;
	if (m->tex_base && (ts->flags & RD_TRI_UVS)) {
		/* the full-resolution alpha, whatever the ray's cone: shadow rays
		 * have none, and both must see the same surface */
		float w0 = 1.0f - bu - bv, t4[4];
		const float *a = ts->uv;
		rd_texture_sample(scene, m->tex_base, w0 * a[0] + bu * a[2] + bv * a[4],
				  w0 * a[1] + bu * a[3] + bv * a[5], 0.0f, t4);
		alpha *= t4[3];
	}
	return m->alpha_mode == RD_ALPHA_MASK ? alpha < m->alpha_cutoff : u >= alpha;
}

/* An RGB texel of tex taken into the rendering space (textures hold sRGB
 * primaries), negatives clamped; a[3] gets the alpha when a is not NULL. */
static rd_vec3 texture_rgb(const struct rd_scene *scene, uint32_t tex, float u, float v,
			   float fw, float *a)
{
	float t4[4];
	rd_texture_sample(scene, tex, u, v, fw, t4);
	rd_vec3 t = rd_v3(t4[0], t4[1], t4[2]);
	if (scene->tex_convert) {
		t = rd_color_apply(scene->tex_to_space, t);
		t = rd_v3(rd_maxf(t.x, 0), rd_maxf(t.y, 0), rd_maxf(t.z, 0));
	}
	if (a)
		*a = t4[3];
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
	return rd_v3_mul(m->radiance, texture_rgb(scene, m->tex_emissive, w0 * a[0] + bu * a[2] + bv * a[4],
						  w0 * a[1] + bu * a[3] + bv * a[5], 0.0f, NULL));
}

void rd_surface_material(const struct rd_surface *s, const struct rd_scene *scene,
			 const struct rd_material *m, float u_lobe, struct rd_bsdf *bsdf,
			 rd_vec3 *emission, float *alpha)
{
	float base_alpha = 1;
	rd_vec3 albedo = m->albedo;
	float rough = m->roughness, metal = m->metallic;

	if (m->tex_base) {
		/* a cut-out decides on the full-resolution alpha: averaged
		 * alpha thins foliage at a distance */
		float fw = m->alpha_mode == RD_ALPHA_MASK ? 0.0f : s->uv_fw;
		rd_vec3 t = texture_rgb(scene, m->tex_base, s->u, s->v, fw, &base_alpha);
		albedo = rd_v3_mul(albedo, rd_v3(rd_minf(t.x, 1), rd_minf(t.y, 1), rd_minf(t.z, 1)));
	}
	if (m->tex_mr) {
		float mr[4];
		rd_texture_sample(scene, m->tex_mr, s->u, s->v, s->uv_fw, mr);
		rough *= mr[1];
		metal *= mr[2];
	}
	*alpha = m->alpha_mode == RD_ALPHA_OPAQUE ? 1.0f : m->alpha * base_alpha;
	*emission = m->radiance;
	/* emission at full resolution: next-event estimation reads it so
	 * (rd_surface_emission), and MIS needs both to see one emitter */
	if (m->tex_emissive)
		*emission = rd_v3_mul(*emission, texture_rgb(scene, m->tex_emissive, s->u, s->v, 0.0f, NULL));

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
}
