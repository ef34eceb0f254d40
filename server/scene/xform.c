/* Similarity transforms of named objects (scene/xform.h). scene/ */
#include "scene/xform.h"

#include <math.h>

int rd_xform_make(struct rd_xform *x, rd_vec3 t, rd_vec3 axis, float degrees, float k,
		  rd_vec3 pivot)
{
	float len = rd_v3_len(axis);
	if (!isfinite(degrees) || !(k > 1e-6f && k < 1e6f) || !isfinite(t.x + t.y + t.z) ||
	    !isfinite(pivot.x + pivot.y + pivot.z) || !isfinite(len) || (degrees != 0 && !(len > 0)))
		return -1;
	/* Rodrigues' rotation formula: R = cos I + sin [a]x + (1 - cos) a a^T */
	rd_vec3 a = len > 0 ? rd_v3_scale(axis, 1 / len) : rd_v3(1, 0, 0);
	double th = (double)degrees * 3.14159265358979323846 / 180;
	float c = (float)cos(th), s = (float)sin(th), v = 1 - c;
	float r[3][3] = {{c + a.x * a.x * v, a.x * a.y * v - a.z * s, a.x * a.z * v + a.y * s},
			 {a.y * a.x * v + a.z * s, c + a.y * a.y * v, a.y * a.z * v - a.x * s},
			 {a.z * a.x * v - a.y * s, a.z * a.y * v + a.x * s, c + a.z * a.z * v}};
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			x->r[i][j] = r[i][j];
	x->k = k;
	x->pivot = pivot;
	x->t = t;
	return 0;
}

static rd_vec3 rot(const struct rd_xform *x, rd_vec3 v)
{
	return rd_v3(x->r[0][0] * v.x + x->r[0][1] * v.y + x->r[0][2] * v.z,
		     x->r[1][0] * v.x + x->r[1][1] * v.y + x->r[1][2] * v.z,
		     x->r[2][0] * v.x + x->r[2][1] * v.y + x->r[2][2] * v.z);
}

rd_vec3 rd_xform_point(const struct rd_xform *x, rd_vec3 p)
{
	return rd_v3_add(rd_v3_add(x->pivot, rd_v3_scale(rot(x, rd_v3_sub(p, x->pivot)), x->k)), x->t);
}

rd_vec3 rd_xform_vector(const struct rd_xform *x, rd_vec3 v)
{
	return rd_v3_scale(rot(x, v), x->k);
}

rd_vec3 rd_xform_normal(const struct rd_xform *x, rd_vec3 n)
{
	return rot(x, n);
}

/* The object's vertex block [lo, hi]; lo > hi for none. */
static void vertex_range(const struct rd_scene *s, size_t oi, uint32_t *lo, uint32_t *hi)
{
	const struct rd_object *o = &s->objects[oi];
	*lo = UINT32_MAX;
	*hi = 0;
	for (uint32_t k = o->first; k < o->first + o->count; k++)
		for (int c = 0; c < 3; c++) {
			uint32_t v = s->indices[3 * (size_t)k + (size_t)c];
			*lo = v < *lo ? v : *lo;
			*hi = v > *hi ? v : *hi;
		}
}

void rd_scene_object_bounds(const struct rd_scene *s, size_t o, const float *pos,
			    rd_vec3 *lo, rd_vec3 *hi)
{
	uint32_t a, b;
	vertex_range(s, o, &a, &b);
	*lo = rd_v3(INFINITY, INFINITY, INFINITY);
	*hi = rd_v3(-INFINITY, -INFINITY, -INFINITY);
	for (uint32_t v = a; v <= b && a != UINT32_MAX; v++) {
		rd_vec3 p = rd_v3(pos[3 * (size_t)v], pos[3 * (size_t)v + 1], pos[3 * (size_t)v + 2]);
		*lo = rd_v3(fminf(lo->x, p.x), fminf(lo->y, p.y), fminf(lo->z, p.z));
		*hi = rd_v3(fmaxf(hi->x, p.x), fmaxf(hi->y, p.y), fmaxf(hi->z, p.z));
	}
}

void rd_scene_object_transform(const struct rd_scene *s, size_t o, const struct rd_xform *x,
			       float *pos)
{
	uint32_t a, b;
	vertex_range(s, o, &a, &b);
	for (uint32_t v = a; v <= b && a != UINT32_MAX; v++) {
		float *p = pos + 3 * (size_t)v;
		rd_vec3 q = rd_xform_point(x, rd_v3(p[0], p[1], p[2]));
		p[0] = q.x;
		p[1] = q.y;
		p[2] = q.z;
	}
}

void rd_scene_object_transformed(struct rd_scene *s, size_t oi, const struct rd_xform *x)
{
	const struct rd_object *o = &s->objects[oi];
	uint32_t a, b;
	vertex_range(s, oi, &a, &b);
	for (uint32_t v = a; v <= b && a != UINT32_MAX; v++) {
		if (s->normals) {
			float *n = s->normals + 3 * (size_t)v;
			rd_vec3 m = rd_xform_normal(x, rd_v3(n[0], n[1], n[2]));
			n[0] = m.x;
			n[1] = m.y;
			n[2] = m.z;
		}
		if (s->tangents) { /* xyz turn; the handedness sign stays */
			float *g = s->tangents + 4 * (size_t)v;
			rd_vec3 m = rd_xform_normal(x, rd_v3(g[0], g[1], g[2]));
			g[0] = m.x;
			g[1] = m.y;
			g[2] = m.z;
		}
	}
	for (uint32_t t = o->first; t < o->first + o->count; t++) {
		s->tri_normal[t] = rd_xform_normal(x, s->tri_normal[t]);
		/* texture units per metre: the metres grew by k */
		s->tri_uv_scale[t] /= x->k;
		if (s->tri_shade) {
			s->tri_shade[t].n = s->tri_normal[t];
			s->tri_shade[t].uv_scale = s->tri_uv_scale[t];
		}
	}
	for (size_t i = 0; i < s->nlights; i++) {
		struct rd_light *l = &s->lights[i];
		if ((l->kind != RD_LIGHT_RECT && l->kind != RD_LIGHT_TRIANGLE) || l->tri < o->first ||
		    l->tri >= o->first + o->count)
			continue;
		l->p = rd_xform_point(x, l->p);
		l->c = rd_xform_point(x, l->c);
		l->e1 = rd_xform_vector(x, l->e1);
		l->e2 = rd_xform_vector(x, l->e2);
		if (l->kind == RD_LIGHT_RECT)
			rd_scene_light_frame_init(&l->frame, l->e1, l->e2);
		l->n = rd_xform_normal(x, l->n);
		l->area *= x->k * x->k;
		l->power *= x->k * x->k;
	}
	rd_vec3 lo, hi;
	rd_scene_object_bounds(s, oi, s->positions, &lo, &hi);
	s->bounds_min = rd_v3(fminf(s->bounds_min.x, lo.x), fminf(s->bounds_min.y, lo.y),
			      fminf(s->bounds_min.z, lo.z));
	s->bounds_max = rd_v3(fmaxf(s->bounds_max.x, hi.x), fmaxf(s->bounds_max.y, hi.y),
			      fmaxf(s->bounds_max.z, hi.z));
	rd_scene_light_cdf_refresh(s);
}
