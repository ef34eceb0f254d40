/* Scene storage, the builder the loaders fill, light-list construction and
 * power-proportional light selection. scene/ */
#include "scene.h"

#include <string.h>

#include "core/mem.h"
#include "scene_int.h"

static enum rd_status grow(void **p, size_t *cap, size_t need, size_t elem,
			   struct rd_error *err)
{
	size_t ncap;
	void *np;

	if (need <= *cap)
		return RD_OK;
	ncap = *cap ? *cap * 2 : 64;
	while (ncap < need)
		ncap *= 2;
	np = rd_realloc(*p, ncap * elem);
	if (!np)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory growing the scene");
	*p = np;
	*cap = ncap;
	return RD_OK;
}

enum rd_status rd_scene_builder_init(struct rd_scene_builder *b, struct rd_error *err)
{
	memset(b, 0, sizeof(*b));
	b->scene = rd_calloc(1, sizeof(*b->scene));
	if (!b->scene)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory creating a scene");
	b->scene->max_bounces = RD_SCENE_UNSET;
	b->scene->camera = (struct rd_camera){{0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 40.0f};
	return RD_OK;
}

enum rd_status rd_scene_builder_add_material(struct rd_scene_builder *b,
					     const struct rd_material *m,
					     uint32_t *index, struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	if (s->nmaterials >= RD_SCENE_MAX_MATERIALS)
		return rd_error_set(err, RD_ERR_INPUT, "more than %d materials",
				    RD_SCENE_MAX_MATERIALS);
	if (grow((void **)&s->materials, &b->cap_materials, s->nmaterials + 1,
		 sizeof(*s->materials), err))
		return err ? err->code : RD_ERR_NOMEM;
	s->materials[s->nmaterials] = *m;
	*index = (uint32_t)s->nmaterials++;
	return RD_OK;
}

long rd_scene_builder_find_material(const struct rd_scene_builder *b, const char *name)
{
	for (size_t i = 0; i < b->scene->nmaterials; i++)
		if (strcmp(b->scene->materials[i].name, name) == 0)
			return (long)i;
	return -1;
}

static enum rd_status add_triangle(struct rd_scene_builder *b, rd_vec3 v0, rd_vec3 v1,
				   rd_vec3 v2, uint32_t material, uint8_t quad_flag,
				   struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	size_t nv = s->nvertices, nt = s->ntriangles;

	if (nt >= RD_SCENE_MAX_TRIANGLES)
		return rd_error_set(err, RD_ERR_INPUT, "more than %u triangles",
				    RD_SCENE_MAX_TRIANGLES);
	if (nt + 1 > b->cap_triangles) {
		size_t ncap = b->cap_triangles ? 2 * b->cap_triangles : 64;
		void *a = rd_realloc(s->positions, 9 * ncap * sizeof(float));
		if (a)
			s->positions = a;
		void *c = a ? rd_realloc(s->indices, 3 * ncap * sizeof(uint32_t)) : NULL;
		if (c)
			s->indices = c;
		void *d = c ? rd_realloc(s->tri_material, ncap * sizeof(uint32_t)) : NULL;
		if (d)
			s->tri_material = d;
		void *e = d ? rd_realloc(b->tri_quad, ncap) : NULL;
		if (!e)
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory growing the scene");
		b->tri_quad = e;
		b->cap_triangles = ncap;
	}

	float *p = s->positions + 3 * nv;
	p[0] = v0.x; p[1] = v0.y; p[2] = v0.z;
	p[3] = v1.x; p[4] = v1.y; p[5] = v1.z;
	p[6] = v2.x; p[7] = v2.y; p[8] = v2.z;
	s->indices[3 * nt + 0] = (uint32_t)nv;
	s->indices[3 * nt + 1] = (uint32_t)nv + 1;
	s->indices[3 * nt + 2] = (uint32_t)nv + 2;
	s->tri_material[nt] = material;
	b->tri_quad[nt] = quad_flag;
	s->nvertices = nv + 3;
	s->ntriangles = nt + 1;
	return RD_OK;
}

enum rd_status rd_scene_builder_add_triangle(struct rd_scene_builder *b, rd_vec3 v0,
					     rd_vec3 v1, rd_vec3 v2, uint32_t material,
					     struct rd_error *err)
{
	return add_triangle(b, v0, v1, v2, material, 0, err);
}

enum rd_status rd_scene_builder_add_quad(struct rd_scene_builder *b, const rd_vec3 v[4],
					 uint32_t material, struct rd_error *err)
{
	enum rd_status st = add_triangle(b, v[0], v[1], v[2], material, 1, err);
	if (st)
		return st;
	return add_triangle(b, v[0], v[2], v[3], material, 2, err);
}

static rd_vec3 vertex(const struct rd_scene *s, size_t tri, int k)
{
	const float *p = s->positions + 3 * s->indices[3 * tri + (size_t)k];
	return rd_v3(p[0], p[1], p[2]);
}

/* A quad (v0, v1, v2, v3) is a rectangle light when it is a parallelogram
 * with perpendicular edges, to a relative tolerance: then it is sampled by
 * solid angle as one light rather than as two triangles. */
static int quad_is_rectangle(rd_vec3 v0, rd_vec3 v1, rd_vec3 v2, rd_vec3 v3)
{
	rd_vec3 e1 = rd_v3_sub(v1, v0), e2 = rd_v3_sub(v3, v0);
	rd_vec3 d = rd_v3_sub(rd_v3_add(v0, v2), rd_v3_add(v1, v3));
	float l1 = rd_v3_len(e1), l2 = rd_v3_len(e2);
	if (l1 <= 0 || l2 <= 0)
		return 0;
	if (rd_v3_len(d) > 1e-5f * (l1 + l2))
		return 0;
	return fabsf(rd_v3_dot(e1, e2)) <= 1e-5f * l1 * l2;
}

static float light_power(const struct rd_light *l)
{
	float lum = rd_v3_luminance(l->radiance);
	if (!(lum > 0))
		lum = rd_v3_maxc(l->radiance);
	return l->area * lum * 3.14159265f * (l->two_sided ? 2.0f : 1.0f);
}

static enum rd_status build_lights(struct rd_scene_builder *b, struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	size_t cap = 0;

	s->tri_light = rd_calloc(s->ntriangles ? s->ntriangles : 1, sizeof(int32_t));
	s->tri_normal = rd_calloc(s->ntriangles ? s->ntriangles : 1, sizeof(rd_vec3));
	if (!s->tri_light || !s->tri_normal)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory building lights");
	for (size_t t = 0; t < s->ntriangles; t++) {
		rd_vec3 v0 = vertex(s, t, 0), v1 = vertex(s, t, 1), v2 = vertex(s, t, 2);
		rd_vec3 c = rd_v3_cross(rd_v3_sub(v1, v0), rd_v3_sub(v2, v0));
		s->tri_normal[t] = rd_v3_norm(c);
		s->tri_light[t] = -1;
	}
	for (size_t t = 0; t < s->ntriangles; t++) {
		const struct rd_material *m = &s->materials[s->tri_material[t]];
		struct rd_light l;
		rd_vec3 v0 = vertex(s, t, 0), v1 = vertex(s, t, 1), v2 = vertex(s, t, 2);
		int pair = 0;

		if (!(rd_v3_maxc(m->radiance) > 0))
			continue;
		memset(&l, 0, sizeof(l));
		l.radiance = m->radiance;
		l.two_sided = m->two_sided;
		if (b->tri_quad[t] == 1 && t + 1 < s->ntriangles && b->tri_quad[t + 1] == 2 &&
		    quad_is_rectangle(v0, v1, v2, vertex(s, t + 1, 2))) {
			l.kind = RD_LIGHT_RECT;
			l.p = v0;
			l.e1 = rd_v3_sub(v1, v0);
			l.e2 = rd_v3_sub(vertex(s, t + 1, 2), v0);
			l.area = rd_v3_len(rd_v3_cross(l.e1, l.e2));
			pair = 1;
		} else {
			l.kind = RD_LIGHT_TRIANGLE;
			l.p = v0;
			l.e1 = rd_v3_sub(v1, v0);
			l.e2 = rd_v3_sub(v2, v0);
			l.area = 0.5f * rd_v3_len(rd_v3_cross(l.e1, l.e2));
		}
		/* A degenerate emitting triangle can never be hit or sampled:
		 * it is left out of the light list. */
		if (!(l.area > 0) || !isfinite(l.area))
			continue;
		l.n = s->tri_normal[t];
		l.c = rd_v3_add(l.p, rd_v3_scale(rd_v3_add(l.e1, l.e2),
						 l.kind == RD_LIGHT_RECT ? 0.5f : 1.0f / 3.0f));
		l.power = light_power(&l);
		if (grow((void **)&s->lights, &cap, s->nlights + 1, sizeof(*s->lights), err))
			return RD_ERR_NOMEM;
		s->lights[s->nlights] = l;
		s->tri_light[t] = (int32_t)s->nlights;
		if (pair)
			s->tri_light[++t] = (int32_t)s->nlights;
		s->nlights++;
	}

	s->light_cdf = rd_calloc(s->nlights + 1, sizeof(float));
	if (!s->light_cdf)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory building lights");
	double total = 0;
	for (size_t i = 0; i < s->nlights; i++)
		total += s->lights[i].power;
	double run = 0;
	for (size_t i = 0; i < s->nlights; i++) {
		run += s->lights[i].power;
		s->light_cdf[i + 1] = (float)(run / total);
	}
	if (s->nlights)
		s->light_cdf[s->nlights] = 1.0f;
	return RD_OK;
}

enum rd_status rd_scene_builder_finish(struct rd_scene_builder *b, struct rd_scene **out,
				       struct rd_error *err)
{
	enum rd_status st;

	*out = NULL;
	st = build_lights(b, err);
	if (st)
		return st;
	*out = b->scene;
	b->scene = NULL;
	rd_free(b->tri_quad);
	b->tri_quad = NULL;
	return RD_OK;
}

void rd_scene_builder_release(struct rd_scene_builder *b)
{
	rd_scene_destroy(b->scene);
	rd_free(b->tri_quad);
	memset(b, 0, sizeof(*b));
}

void rd_scene_destroy(struct rd_scene *s)
{
	if (!s)
		return;
	rd_free(s->positions);
	rd_free(s->indices);
	rd_free(s->tri_material);
	rd_free(s->tri_light);
	rd_free(s->tri_normal);
	rd_free(s->materials);
	rd_free(s->lights);
	rd_free(s->light_cdf);
	rd_free(s);
}

size_t rd_scene_pick_light(const struct rd_scene *s, float u, float *pdf)
{
	/* first i with cdf[i + 1] > u */
	size_t lo = 0, hi = s->nlights - 1;
	while (lo < hi) {
		size_t mid = (lo + hi) / 2;
		if (s->light_cdf[mid + 1] > u)
			hi = mid;
		else
			lo = mid + 1;
	}
	*pdf = s->light_cdf[lo + 1] - s->light_cdf[lo];
	return lo;
}

float rd_scene_light_pick_pdf(const struct rd_scene *s, size_t i)
{
	return s->light_cdf[i + 1] - s->light_cdf[i];
}
