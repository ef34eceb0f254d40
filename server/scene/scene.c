/* Scene storage, the builder the loaders fill, light-list construction and
 * power-proportional light selection. scene/ */
#include "scene.h"

#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/mem.h"
#include "envmap.h"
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

/* --- Confining file reads to a root --- */

static int under(const char *root, const char *path)
{
	size_t rl = strlen(root);
	if (rl == 1 && root[0] == '/')
		return path[0] == '/';
	return strncmp(path, root, rl) == 0 && (path[rl] == '/' || path[rl] == '\0');
}

int rd_scene__inside(const char *root, const char *path)
{
	char norm[PATH_MAX], real[PATH_MAX];
	size_t n = 0;

	if (!root)
		return 1;
	if (path[0] != '/' || strlen(path) >= sizeof(norm))
		return -1;
	/* Lexically: collapse //, . and .. (a .. above / stays at /) */
	for (const char *p = path; *p;) {
		while (*p == '/')
			p++;
		const char *e = strchr(p, '/');
		size_t len = e ? (size_t)(e - p) : strlen(p);
		if (len == 0)
			break;
		if (len == 1 && p[0] == '.') {
		} else if (len == 2 && p[0] == '.' && p[1] == '.') {
			while (n > 0 && norm[n - 1] != '/')
				n--;
			if (n > 0)
				n--;
		} else {
			norm[n++] = '/';
			memcpy(norm + n, p, len);
			n += len;
		}
		p += len;
	}
	if (n == 0)
		norm[n++] = '/';
	norm[n] = '\0';
	if (!under(root, norm))
		return -1;
	/* Then where the file system takes it (symlinks, a .. after one) */
	if (!realpath(path, real))
		return 0;
	return under(root, real) ? 1 : -1;
}

FILE *rd_scene__fopen_inside(const char *root, const char *path)
{
	FILE *f = fopen(path, "rb");
	if (!f || !root)
		return f;
	/* Where the open file really is: checked after the open, so a symlink
	 * swapped in after rd_scene__inside's look cannot lead outside */
	char link[64], real[PATH_MAX];
	snprintf(link, sizeof(link), "/proc/self/fd/%d", fileno(f));
	ssize_t n = readlink(link, real, sizeof(real) - 1);
	if (n > 0 && (size_t)n < sizeof(real) - 1) {
		real[n] = '\0';
		if (under(root, real))
			return f;
	} else {
		/* no /proc: the file opened must be the one its path resolves
		 * to now, inside root */
		struct stat a, b;
		if (realpath(path, real) && under(root, real) && fstat(fileno(f), &a) == 0 &&
		    stat(real, &b) == 0 && a.st_dev == b.st_dev && a.st_ino == b.st_ino)
			return f;
	}
	fclose(f);
	errno = EACCES;
	return NULL;
}

enum rd_status rd_scene_builder_init(struct rd_scene_builder *b, struct rd_error *err)
{
	memset(b, 0, sizeof(*b));
	b->scene = rd_calloc(1, sizeof(*b->scene));
	if (!b->scene)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory creating a scene");
	b->scene->max_bounces = RD_SCENE_UNSET;
	b->scene->env_light = -1;
	b->scene->camera = (struct rd_camera){.origin = {0, 0, 1}, .target = {0, 0, 0}, .up = {0, 1, 0}, .vfov_deg = 40.0f};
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

/* Room for nv more vertices and nt more triangles; attribute arrays that
 * exist grow with the positions. */
static enum rd_status reserve(struct rd_scene_builder *b, size_t nv, size_t nt,
			      struct rd_error *err)
{
	struct rd_scene *s = b->scene;

	if (s->ntriangles + nt > RD_SCENE_MAX_TRIANGLES || nv > RD_SCENE_MAX_TRIANGLES * 3)
		return rd_error_set(err, RD_ERR_INPUT, "more than %u triangles",
				    RD_SCENE_MAX_TRIANGLES);
	if (s->nvertices + nv > b->cap_vertices) {
		size_t ncap = b->cap_vertices ? 2 * b->cap_vertices : 192;
		while (ncap < s->nvertices + nv)
			ncap *= 2;
		float **arr[4] = {&s->positions, &s->normals, &s->uvs, &s->tangents};
		size_t width[4] = {3, 3, 2, 4};
		for (int k = 0; k < 4; k++) {
			if (k > 0 && !*arr[k])
				continue;
			void *p = rd_realloc(*arr[k], width[k] * ncap * sizeof(float));
			if (!p)
				return rd_error_set(err, RD_ERR_NOMEM, "out of memory growing the scene");
			*arr[k] = p;
		}
		b->cap_vertices = ncap;
	}
	if (s->ntriangles + nt > b->cap_triangles) {
		size_t ncap = b->cap_triangles ? 2 * b->cap_triangles : 64;
		while (ncap < s->ntriangles + nt)
			ncap *= 2;
		void *a = rd_realloc(s->indices, 3 * ncap * sizeof(uint32_t));
		if (a)
			s->indices = a;
		void *c = a ? rd_realloc(s->tri_material, ncap * sizeof(uint32_t)) : NULL;
		if (c)
			s->tri_material = c;
		void *d = c ? rd_realloc(b->tri_quad, ncap) : NULL;
		if (d)
			b->tri_quad = d;
		void *e = d ? rd_realloc(s->tri_flags, ncap) : NULL;
		if (!e)
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory growing the scene");
		s->tri_flags = e;
		b->cap_triangles = ncap;
	}
	return RD_OK;
}

/* Makes the attribute array *arr exist (zeroed for the vertices so far). */
static enum rd_status ensure_attr(struct rd_scene_builder *b, float **arr, size_t width,
				  struct rd_error *err)
{
	if (*arr)
		return RD_OK;
	*arr = rd_calloc(b->cap_vertices ? b->cap_vertices : 1, width * sizeof(float));
	if (!*arr)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory growing the scene");
	return RD_OK;
}

static enum rd_status add_triangle(struct rd_scene_builder *b, rd_vec3 v0, rd_vec3 v1,
				   rd_vec3 v2, uint32_t material, uint8_t quad_flag,
				   struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	enum rd_status st = reserve(b, 3, 1, err);
	if (st)
		return st;
	size_t nv = s->nvertices, nt = s->ntriangles;
	float *p = s->positions + 3 * nv;
	p[0] = v0.x; p[1] = v0.y; p[2] = v0.z;
	p[3] = v1.x; p[4] = v1.y; p[5] = v1.z;
	p[6] = v2.x; p[7] = v2.y; p[8] = v2.z;
	if (s->normals)
		memset(s->normals + 3 * nv, 0, 9 * sizeof(float));
	if (s->uvs)
		memset(s->uvs + 2 * nv, 0, 6 * sizeof(float));
	if (s->tangents)
		memset(s->tangents + 4 * nv, 0, 12 * sizeof(float));
	s->indices[3 * nt + 0] = (uint32_t)nv;
	s->indices[3 * nt + 1] = (uint32_t)nv + 1;
	s->indices[3 * nt + 2] = (uint32_t)nv + 2;
	s->tri_material[nt] = material;
	s->tri_flags[nt] = 0;
	b->tri_quad[nt] = quad_flag;
	s->nvertices = nv + 3;
	s->ntriangles = nt + 1;
	return RD_OK;
}

enum rd_status rd_scene_builder_add_mesh(struct rd_scene_builder *b, const float *positions,
					 const float *normals, const float *uvs,
					 const float *tangents, size_t nv, const uint32_t *indices,
					 size_t nt, uint32_t material, struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	enum rd_status st;
	uint8_t flags = (uint8_t)((normals ? RD_TRI_NORMALS : 0) | (uvs ? RD_TRI_UVS : 0) |
				  (tangents ? RD_TRI_TANGENTS : 0));

	if (material >= s->nmaterials)
		return rd_error_set(err, RD_ERR_INPUT, "mesh material %u of %zu", material,
				    s->nmaterials);
	for (size_t i = 0; i < 3 * nt; i++)
		if (indices[i] >= nv)
			return rd_error_set(err, RD_ERR_INPUT, "mesh index %u of %zu vertices",
					    indices[i], nv);
	if ((st = reserve(b, nv, nt, err)) ||
	    (normals && (st = ensure_attr(b, &s->normals, 3, err))) ||
	    (uvs && (st = ensure_attr(b, &s->uvs, 2, err))) ||
	    (tangents && (st = ensure_attr(b, &s->tangents, 4, err))))
		return st;
	size_t base = s->nvertices;
	memcpy(s->positions + 3 * base, positions, 3 * nv * sizeof(float));
	float *dst[3] = {s->normals, s->uvs, s->tangents};
	const float *src[3] = {normals, uvs, tangents};
	size_t width[3] = {3, 2, 4};
	for (int k = 0; k < 3; k++) {
		if (!dst[k])
			continue;
		if (src[k])
			memcpy(dst[k] + width[k] * base, src[k], width[k] * nv * sizeof(float));
		else
			memset(dst[k] + width[k] * base, 0, width[k] * nv * sizeof(float));
	}
	for (size_t t = 0; t < nt; t++) {
		size_t o = s->ntriangles + t;
		for (int k = 0; k < 3; k++)
			s->indices[3 * o + (size_t)k] = (uint32_t)base + indices[3 * t + (size_t)k];
		s->tri_material[o] = material;
		s->tri_flags[o] = flags;
		b->tri_quad[o] = 0;
	}
	s->nvertices += nv;
	s->ntriangles += nt;
	return RD_OK;
}

enum rd_status rd_scene_builder_add_texture(struct rd_scene_builder *b, struct rd_texture *t,
					    uint32_t *index, struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	/* Float texels that are not finite would make NaN radiance wherever
	 * a bilinear lookup touches them (weight 0 times NaN is NaN): colour
	 * set to 0, alpha to 1 (opaque), counted and reported */
	if (t->rgbaf) {
		size_t n = (size_t)t->width * (size_t)t->height, bad = 0;
		for (size_t i = 0; i < n; i++) {
			float *q = t->rgbaf + 4 * i;
			int fixed = 0;
			for (int c = 0; c < 4; c++)
				if (!isfinite(q[c])) {
					q[c] = c == 3 ? 1.0f : 0.0f;
					fixed = 1;
				}
			bad += (size_t)fixed;
		}
		if (bad) {
			s->texels_repaired += bad;
			rd_scene_builder_warn(b, "texture %.200s: %zu texels not finite (NaN or "
					      "infinite), set to 0", t->name, bad);
		}
	}
	if (rd_scene__texture_mips(t, err) ||
	    grow((void **)&s->textures, &b->cap_textures, s->ntextures + 1, sizeof(*t), err)) {
		rd_free(t->rgba8);
		rd_free(t->rgbaf);
		t->rgba8 = NULL;
		t->rgbaf = NULL;
		return RD_ERR_NOMEM;
	}
	s->textures[s->ntextures] = *t;
	t->rgba8 = NULL;
	t->rgbaf = NULL;
	*index = (uint32_t)s->ntextures++;
	return RD_OK;
}

void rd_scene_builder_warn(struct rd_scene_builder *b, const char *fmt, ...)
{
	struct rd_scene *s = b->scene;
	va_list ap;

	if (!s)
		return;
	if (!s->warnings && !(s->warnings = rd_calloc(RD_SCENE_MAX_WARNINGS, sizeof(*s->warnings))))
		return;
	if (s->nwarnings >= RD_SCENE_MAX_WARNINGS) {
		snprintf(s->warnings[RD_SCENE_MAX_WARNINGS - 1], sizeof(s->warnings[0]),
			 "... and %zu more warnings", s->nwarnings - RD_SCENE_MAX_WARNINGS + 2);
		s->nwarnings++;
		return;
	}
	va_start(ap, fmt);
	vsnprintf(s->warnings[s->nwarnings], sizeof(s->warnings[0]), fmt, ap);
	va_end(ap);
	s->nwarnings++;
}

void rd_material_init(struct rd_material *m, const char *name, enum rd_material_type type)
{
	memset(m, 0, sizeof(*m));
	snprintf(m->name, sizeof(m->name), "%s", name);
	m->type = type;
	m->albedo = type == RD_MAT_EMITTER ? rd_v3(0, 0, 0) : rd_v3(0.8f, 0.8f, 0.8f);
	m->roughness = 0.5f;
	m->ior = 1.5f;
	m->alpha = 1.0f;
	m->alpha_cutoff = 0.5f;
	m->normal_scale = 1.0f;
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
	/* float rounding of the corners scales with their distance from the
	 * origin, not with the edges: a 1 cm light 5 m away is still a
	 * rectangle */
	float m = fmaxf(fmaxf(rd_v3_maxc(rd_v3(fabsf(v0.x), fabsf(v0.y), fabsf(v0.z))),
			      rd_v3_maxc(rd_v3(fabsf(v2.x), fabsf(v2.y), fabsf(v2.z)))),
			1e-30f);
	float slack = 8 * 1.2e-7f * m;
	if (l1 <= 0 || l2 <= 0)
		return 0;
	if (rd_v3_len(d) > 1e-5f * (l1 + l2) + 2 * slack)
		return 0;
	return fabsf(rd_v3_dot(e1, e2)) <= 1e-5f * l1 * l2 + slack * (l1 + l2);
}

void rd_scene_light_frame_init(struct rd_light_frame *f, rd_vec3 e1, rd_vec3 e2)
{
	double ex[3] = {e1.x, e1.y, e1.z}, ey[3] = {e2.x, e2.y, e2.z};
	double exl, eyl, zl, k, ix, iz, x[3], z[3];
	int e, i;

	memset(f, 0, sizeof(*f));
	f->e1 = e1;
	f->e2 = e2;
	if (!rd_v3_finite(e1) || !rd_v3_finite(e2))
		return;
	exl = sqrt(ex[0] * ex[0] + ex[1] * ex[1] + ex[2] * ex[2]);
	eyl = sqrt(ey[0] * ey[0] + ey[1] * ey[1] + ey[2] * ey[2]);
	if (!(exl > 0.0) || !(eyl > 0.0))
		return;
	/* as render/sphrect.c's reference does it, to the bit: its frame
	 * and this one differ only by the exact 2^-k */
	ix = 1.0 / exl;
	for (i = 0; i < 3; i++)
		x[i] = ex[i] * ix;
	if (fabs(x[0] * ey[0] + x[1] * ey[1] + x[2] * ey[2]) > 1e-3 * eyl)
		return; /* a parallelogram: area sampling handles it */
	z[0] = ex[1] * ey[2] - ex[2] * ey[1];
	z[1] = ex[2] * ey[0] - ex[0] * ey[2];
	z[2] = ex[0] * ey[1] - ex[1] * ey[0];
	zl = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
	if (!(zl > 0.0))
		return;
	iz = 1.0 / zl;
	for (i = 0; i < 3; i++)
		z[i] *= iz;
	/* 2^-k with max(|e1|, |e2|) 2^-k in [0.5, 1): a float light's sides
	 * are within 2^-149 .. 2^128, so k is in range and the scaling exact */
	frexp(exl > eyl ? exl : eyl, &e);
	k = ldexp(1.0, -e);
	f->x[0] = x[0] * k;
	f->x[1] = x[1] * k;
	f->x[2] = x[2] * k;
	f->y[0] = (z[1] * x[2] - z[2] * x[1]) * k; /* z x x */
	f->y[1] = (z[2] * x[0] - z[0] * x[2]) * k;
	f->y[2] = (z[0] * x[1] - z[1] * x[0]) * k;
	f->z[0] = z[0] * k;
	f->z[1] = z[1] * k;
	f->z[2] = z[2] * k;
	f->ax = exl * k;
	f->ay = eyl * k;
	f->side = exl > eyl ? f->ax : f->ay;
	f->ok = 1;
}

/* Selection power from the luminance in the rendering space (its own Y
 * weights: Rec.709's would misjudge saturated ACEScg colours). */
static float light_power(const struct rd_scene *s, const struct rd_light *l)
{
	float lum = rd_color_luminance(s->space, l->radiance);
	if (!(lum > 0))
		lum = rd_v3_maxc(l->radiance);
	return l->area * lum * 3.14159265f * (l->two_sided ? 2.0f : 1.0f);
}

enum rd_status rd_scene_builder_add_light(struct rd_scene_builder *b, const struct rd_light *l,
					  struct rd_error *err)
{
	struct rd_light c = *l;
	if (c.kind < RD_LIGHT_POINT || c.kind > RD_LIGHT_SUN)
		return rd_error_set(err, RD_ERR_INPUT, "not an analytic light kind");
	if (!rd_v3_finite(c.p) || !rd_v3_finite(c.radiance) || c.radiance.x < 0 ||
	    c.radiance.y < 0 || c.radiance.z < 0 || !(rd_v3_maxc(c.radiance) > 0))
		return rd_error_set(err, RD_ERR_INPUT, "light with a bad position or intensity");
	if (c.kind == RD_LIGHT_SPOT || c.kind == RD_LIGHT_SUN) {
		if (!rd_v3_finite(c.n) || !(rd_v3_len(c.n) > 0))
			return rd_error_set(err, RD_ERR_INPUT, "light with a zero direction");
		c.n = rd_v3_norm(c.n);
	}
	if (c.kind == RD_LIGHT_SPHERE && !(c.radius > 0 && isfinite(c.radius)))
		return rd_error_set(err, RD_ERR_INPUT, "sphere light radius must be > 0");
	if (c.kind == RD_LIGHT_SUN && !(c.sun_omc > 0 && c.sun_omc < 1))
		return rd_error_set(err, RD_ERR_INPUT, "sun angular diameter must be in (0, 180) degrees");
	if (grow((void **)&b->extra_lights, &b->cap_extra, b->nextra + 1, sizeof(c), err))
		return RD_ERR_NOMEM;
	b->extra_lights[b->nextra++] = c;
	return RD_OK;
}

/* An analytic light's power for light selection, from its fields:
 * luminous intensity over 4 pi (point) or its cone taken at the mean of
 * the two edges (spot), a Lambertian sphere's pi L over its area, a sun's
 * illuminance over the scene's cross-section of radius scene_r */
static float analytic_power(enum rd_color_space space, const struct rd_light *l, float scene_r)
{
	float lum = rd_color_luminance(space, l->radiance);
	const float pi = 3.14159265f;
	if (!(lum > 0))
		lum = rd_v3_maxc(l->radiance);
	switch (l->kind) {
	case RD_LIGHT_POINT:
		return 4 * pi * lum;
	case RD_LIGHT_SPOT:
		return pi * (l->omc_inner + l->omc_outer) * lum;
	case RD_LIGHT_SPHERE:
		return 4 * pi * pi * l->radius * l->radius * lum;
	default: /* sun */
		return lum * pi * l->sun_omc * (2 - l->sun_omc) * pi * fmaxf(scene_r * scene_r, 1e-6f);
	}
}

static enum rd_status build_lights(struct rd_scene_builder *b, struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	size_t cap = 0;

	s->tri_light = rd_calloc(s->ntriangles ? s->ntriangles : 1, sizeof(int32_t));
	s->tri_normal = rd_calloc(s->ntriangles ? s->ntriangles : 1, sizeof(rd_vec3));
	s->tri_uv_scale = rd_calloc(s->ntriangles ? s->ntriangles : 1, sizeof(float));
	if (!s->tri_light || !s->tri_normal || !s->tri_uv_scale)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory building lights");
	for (size_t t = 0; t < s->ntriangles; t++) {
		rd_vec3 v0 = vertex(s, t, 0), v1 = vertex(s, t, 1), v2 = vertex(s, t, 2);
		rd_vec3 c = rd_v3_cross(rd_v3_sub(v1, v0), rd_v3_sub(v2, v0));
		s->tri_normal[t] = rd_v3_norm(c);
		s->tri_light[t] = -1;
		if ((s->tri_flags[t] & RD_TRI_UVS) && s->uvs) {
			const uint32_t *ix = s->indices + 3 * t;
			const float *a = s->uvs + 2 * (size_t)ix[0], *bb = s->uvs + 2 * (size_t)ix[1];
			const float *cc = s->uvs + 2 * (size_t)ix[2];
			double uva = fabs((double)(bb[0] - a[0]) * (cc[1] - a[1]) -
					  (double)(cc[0] - a[0]) * (bb[1] - a[1]));
			double wa = rd_v3_len(c);
			float k = wa > 0 ? (float)sqrt(uva / wa) : 0.0f;
			s->tri_uv_scale[t] = isfinite(k) ? k : 0.0f;
		}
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
		l.tri = (uint32_t)t;
		l.textured = m->tex_emissive != 0;
		/* textured emitters stay triangles: the texture is looked up
		 * from a sample's barycentrics */
		if (!l.textured && b->tri_quad[t] == 1 && t + 1 < s->ntriangles && b->tri_quad[t + 1] == 2 &&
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
		l.power = light_power(s, &l);
		if (l.kind == RD_LIGHT_RECT)
			rd_scene_light_frame_init(&l.frame, l.e1, l.e2);
		if (grow((void **)&s->lights, &cap, s->nlights + 1, sizeof(*s->lights), err))
			return RD_ERR_NOMEM;
		s->lights[s->nlights] = l;
		s->tri_light[t] = (int32_t)s->nlights;
		if (pair)
			s->tri_light[++t] = (int32_t)s->nlights;
		s->nlights++;
	}

	/* Bounds of the geometry: the sun's power depends on them */
	rd_vec3 lo = rd_v3(INFINITY, INFINITY, INFINITY), hi = rd_v3(-INFINITY, -INFINITY, -INFINITY);
	for (size_t v = 0; v < s->nvertices; v++) {
		const float *q = s->positions + 3 * v;
		lo = rd_v3(fminf(lo.x, q[0]), fminf(lo.y, q[1]), fminf(lo.z, q[2]));
		hi = rd_v3(fmaxf(hi.x, q[0]), fmaxf(hi.y, q[1]), fmaxf(hi.z, q[2]));
	}
	if (!s->nvertices)
		lo = hi = rd_v3(0, 0, 0);
	s->bounds_min = lo;
	s->bounds_max = hi;
	float scene_r = 0.5f * rd_v3_len(rd_v3_sub(hi, lo));

	/* Analytic lights after the triangle ones */
	for (size_t k = 0; k < b->nextra; k++) {
		struct rd_light l = b->extra_lights[k];
		l.power = analytic_power(s->space, &l, scene_r);
		if (l.kind == RD_LIGHT_SUN) {
			if (s->nsuns == sizeof(s->sun_index) / sizeof(s->sun_index[0]))
				return rd_error_set(err, RD_ERR_INPUT, "more than 8 suns");
			s->sun_index[s->nsuns++] = (uint32_t)s->nlights;
		}
		if (grow((void **)&s->lights, &cap, s->nlights + 1, sizeof(*s->lights), err))
			return RD_ERR_NOMEM;
		s->lights[s->nlights++] = l;
	}

	/* The environment is one more light: its power is its mean
	 * illuminance over the scene's cross-section, like a sun's */
	if (s->env && rd_envmap_power(s->env) > 0) {
		struct rd_light l;
		memset(&l, 0, sizeof(l));
		l.kind = RD_LIGHT_ENV;
		l.power = rd_envmap_power(s->env) * 3.14159265f * fmaxf(scene_r * scene_r, 1e-6f);
		if (grow((void **)&s->lights, &cap, s->nlights + 1, sizeof(*s->lights), err))
			return RD_ERR_NOMEM;
		s->env_light = (int32_t)s->nlights;
		s->lights[s->nlights++] = l;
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

static enum rd_status build_tri_shade(struct rd_scene *s, struct rd_error *err)
{
	s->tri_shade = rd_aligned_alloc((s->ntriangles ? s->ntriangles : 1) * sizeof(*s->tri_shade));
	if (!s->tri_shade)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for triangle records");
	for (size_t t = 0; t < s->ntriangles; t++) {
		struct rd_tri_shade *ts = &s->tri_shade[t];
		memset(ts, 0, sizeof(*ts));
		ts->n = s->tri_normal[t];
		ts->material = s->tri_material[t];
		ts->light = s->tri_light[t];
		ts->flags = s->tri_flags[t];
		if (s->materials[ts->material].alpha_mode != RD_ALPHA_OPAQUE) {
			ts->flags |= RD_TRI_ALPHA;
			s->has_alpha = 1;
		}
		ts->uv_scale = s->tri_uv_scale[t];
		for (int k = 0; k < 3; k++) {
			ts->idx[k] = s->indices[3 * t + (size_t)k];
			if ((ts->flags & RD_TRI_UVS) && s->uvs) {
				ts->uv[2 * k] = s->uvs[2 * (size_t)ts->idx[k]];
				ts->uv[2 * k + 1] = s->uvs[2 * (size_t)ts->idx[k] + 1];
			}
		}
	}
	return RD_OK;
}

enum rd_status rd_scene_builder_finish(struct rd_scene_builder *b, struct rd_scene **out,
				       struct rd_error *err)
{
	enum rd_status st;

	*out = NULL;
	st = build_lights(b, err);
	if (!st)
		st = build_tri_shade(b->scene, err);
	if (st)
		return st;
	struct rd_scene *s = b->scene;
	s->env_max_luminance = 0;
	for (size_t i = 0; s->env && s->env->rgb &&
			   i < (size_t)s->env->width * (size_t)s->env->height; i++) {
		const float *c = s->env->rgb + 3 * i;
		float lum = rd_color_luminance(s->space, rd_v3(c[0], c[1], c[2]));
		if (lum > s->env_max_luminance)
			s->env_max_luminance = lum;
	}
	*out = b->scene;
	b->scene = NULL;
	rd_free(b->tri_quad);
	b->tri_quad = NULL;
	rd_free(b->extra_lights);
	b->extra_lights = NULL;
	b->nextra = b->cap_extra = 0;
	return RD_OK;
}

void rd_scene_builder_release(struct rd_scene_builder *b)
{
	rd_scene_destroy(b->scene);
	rd_free(b->tri_quad);
	rd_free(b->extra_lights);
	memset(b, 0, sizeof(*b));
}

void rd_scene_destroy(struct rd_scene *s)
{
	if (!s)
		return;
	rd_free(s->positions);
	rd_free(s->normals);
	rd_free(s->uvs);
	rd_free(s->tangents);
	rd_free(s->indices);
	rd_free(s->tri_flags);
	for (size_t i = 0; i < s->ntextures; i++) {
		rd_free(s->textures[i].rgba8);
		rd_free(s->textures[i].rgbaf);
	}
	rd_free(s->textures);
	rd_free(s->warnings);
	rd_free(s->tri_material);
	rd_free(s->tri_light);
	rd_free(s->tri_normal);
	rd_free(s->tri_uv_scale);
	rd_aligned_free(s->tri_shade);
	rd_free(s->objects);
	rd_free(s->materials);
	rd_free(s->lights);
	rd_free(s->light_cdf);
	rd_envmap_release(s->env);
	rd_free(s->env);
	rd_free(s);
}

float rd_camera_exposure_scale(const struct rd_camera *c)
{
	return c->has_ev100 ? 1.0f / (1.2f * exp2f(c->ev100)) : 1.0f;
}

float rd_ev100_from_illuminance(float lux)
{
	return log2f(lux * 100.0f / 250.0f);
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

static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
	const unsigned char *b = p;
	for (size_t i = 0; i < n; i++) {
		h ^= b[i];
		h *= 0x100000001b3ull;
	}
	return h;
}

uint64_t rd_scene_hash(const struct rd_scene *s)
{
	uint64_t h = 0xcbf29ce484222325ull;
	h = fnv(h, &s->nvertices, sizeof(s->nvertices));
	h = fnv(h, &s->ntriangles, sizeof(s->ntriangles));
	if (s->positions)
		h = fnv(h, s->positions, 3 * s->nvertices * sizeof(float));
	if (s->indices)
		h = fnv(h, s->indices, 3 * s->ntriangles * sizeof(uint32_t));
	if (s->normals)
		h = fnv(h, s->normals, 3 * s->nvertices * sizeof(float));
	if (s->uvs)
		h = fnv(h, s->uvs, 2 * s->nvertices * sizeof(float));
	if (s->tri_material)
		h = fnv(h, s->tri_material, s->ntriangles * sizeof(uint32_t));
	for (size_t i = 0; i < s->nmaterials; i++) {
		const struct rd_material *m = &s->materials[i];
		h = fnv(h, &m->type, sizeof(m->type));
		h = fnv(h, &m->albedo, sizeof(m->albedo));
		h = fnv(h, &m->radiance, sizeof(m->radiance));
		h = fnv(h, &m->two_sided, sizeof(m->two_sided));
		h = fnv(h, &m->roughness, sizeof(float) * 4); /* roughness .. transmission */
		h = fnv(h, &m->eta, 2 * sizeof(rd_vec3));
		h = fnv(h, &m->alpha_mode, sizeof(m->alpha_mode));
		h = fnv(h, &m->alpha, 3 * sizeof(float));
		h = fnv(h, &m->tex_base, 5 * sizeof(uint32_t));
	}
	for (size_t i = 0; i < s->ntextures; i++) {
		const struct rd_texture *t = &s->textures[i];
		h = fnv(h, &t->width, 2 * sizeof(int));
		if (t->rgba8)
			h = fnv(h, t->rgba8, (size_t)t->width * (size_t)t->height * 4);
		else if (t->rgbaf)
			h = fnv(h, t->rgbaf, (size_t)t->width * (size_t)t->height * 4 * sizeof(float));
	}
	for (size_t i = 0; i < s->nlights; i++) {
		const struct rd_light *l = &s->lights[i];
		h = fnv(h, &l->kind, sizeof(l->kind));
		h = fnv(h, &l->p, 4 * sizeof(rd_vec3));
		h = fnv(h, &l->radiance, sizeof(l->radiance));
		h = fnv(h, &l->radius, 4 * sizeof(float));
	}
	h = fnv(h, &s->camera.origin, 3 * sizeof(rd_vec3));
	h = fnv(h, &s->camera.vfov_deg, 3 * sizeof(float));
	h = fnv(h, &s->background, sizeof(s->background));
	h = fnv(h, &s->space, sizeof(s->space));
	return h;
}

void rd_scene_light_cdf_refresh(struct rd_scene *s)
{
	double total = 0, run = 0;
	for (size_t i = 0; i < s->nlights; i++)
		total += s->lights[i].power;
	for (size_t i = 0; i < s->nlights && s->light_cdf; i++) {
		run += s->lights[i].power;
		s->light_cdf[i + 1] = total > 0 ? (float)(run / total) : (float)(i + 1) / (float)s->nlights;
	}
	if (s->nlights && s->light_cdf)
		s->light_cdf[s->nlights] = 1.0f;
}

void rd_light_set_cone(struct rd_light *l, float outer_deg, float blend)
{
	/* in double, 1 - cos h as 2 sin^2(h / 2): no cancellation for the
	 * narrowest cones */
	double ho = 0.25 * (double)outer_deg * 3.14159265358979 / 180, b = blend;
	double hi = ho * (1 - (b > 0 ? (b < 1 ? b : 1) : 0));
	l->omc_outer = (float)(2 * sin(ho) * sin(ho));
	l->omc_inner = (float)(2 * sin(hi) * sin(hi));
}

/* the full angle (degrees) of the cone whose 1 - cos of the half angle is
 * omc: 2 h = 4 asin(sqrt(omc / 2)) */
static double cone_deg(float omc)
{
	double s = sqrt(fmax(0, fmin(2, (double)omc)) / 2);
	return 4 * asin(fmin(1, s)) * 180 / 3.14159265358979;
}

void rd_light_cone(const struct rd_light *l, double *outer_deg, double *blend)
{
	double o = cone_deg(l->omc_outer), in = cone_deg(l->omc_inner);
	*outer_deg = o;
	*blend = o > 0 ? fmax(0, fmin(1, 1 - in / o)) : 0;
}

double rd_light_set_sun_size(struct rd_light *l, float diameter_deg)
{
	double a = 0.5 * diameter_deg * 3.14159265358979 / 180, s2 = sin(a) * sin(a);
	l->sun_omc = (float)(s2 / (1 + cos(a))); /* 1 - cos a, no cancellation */
	return (double)l->sun_omc * (2 - (double)l->sun_omc);
}

double rd_light_sun_diameter(const struct rd_light *l)
{
	double omc = l->sun_omc, s2 = omc * (2 - omc);
	return 2 * asin(sqrt(fmin(1, fmax(0, s2)))) * 180 / 3.14159265358979;
}

void rd_scene_light_refresh_power(struct rd_scene *s, size_t i)
{
	struct rd_light *l = &s->lights[i];
	if (l->kind < RD_LIGHT_POINT || l->kind == RD_LIGHT_ENV)
		return;
	l->power = analytic_power(s->space, l,
				  0.5f * rd_v3_len(rd_v3_sub(s->bounds_max, s->bounds_min)));
	rd_scene_light_cdf_refresh(s);
}

void rd_scene_light_scale(struct rd_scene *s, size_t i, float k)
{
	struct rd_light *l = &s->lights[i];
	l->radiance = rd_v3_scale(l->radiance, k);
	l->power *= k;
	rd_scene_light_cdf_refresh(s);
}

int rd_scene_material_emission_scale(struct rd_scene *s, size_t m, float k)
{
	int n = 0;
	s->materials[m].radiance = rd_v3_scale(s->materials[m].radiance, k);
	for (size_t i = 0; i < s->nlights; i++) {
		const struct rd_light *l = &s->lights[i];
		if ((l->kind == RD_LIGHT_RECT || l->kind == RD_LIGHT_TRIANGLE) &&
		    s->tri_material[l->tri] == (uint32_t)m) {
			s->lights[i].radiance = rd_v3_scale(l->radiance, k);
			s->lights[i].power *= k;
			n++;
		}
	}
	rd_scene_light_cdf_refresh(s);
	return n;
}

enum rd_status rd_scene_builder_add_object(struct rd_scene_builder *b, const char *name,
					   size_t first, size_t count, struct rd_error *err)
{
	struct rd_scene *s = b->scene;
	struct rd_object *o;
	if (!count)
		return RD_OK;
	o = rd_realloc(s->objects, (s->nobjects + 1) * sizeof(*o));
	if (!o)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory naming objects");
	s->objects = o;
	o = &s->objects[s->nobjects++];
	snprintf(o->name, sizeof(o->name), "%s", name);
	o->first = (uint32_t)first;
	o->count = (uint32_t)count;
	return RD_OK;
}

void rd_scene_object_translate(const struct rd_scene *s, size_t oi, rd_vec3 t, float *pos)
{
	const struct rd_object *o = &s->objects[oi];
	/* a vertex shared by two of the object's triangles moves once: the
	 * object's vertices are a contiguous block (the builder appends them)
	 * from its lowest index to its highest */
	uint32_t lo = UINT32_MAX, hi = 0;
	for (uint32_t k = o->first; k < o->first + o->count; k++)
		for (int c = 0; c < 3; c++) {
			uint32_t v = s->indices[3 * (size_t)k + (size_t)c];
			lo = v < lo ? v : lo;
			hi = v > hi ? v : hi;
		}
	for (uint32_t v = lo; v <= hi && lo != UINT32_MAX; v++) {
		pos[3 * (size_t)v] += t.x;
		pos[3 * (size_t)v + 1] += t.y;
		pos[3 * (size_t)v + 2] += t.z;
	}
}

void rd_scene_object_moved(struct rd_scene *s, size_t oi, rd_vec3 t)
{
	const struct rd_object *o = &s->objects[oi];
	for (size_t i = 0; i < s->nlights; i++) {
		struct rd_light *l = &s->lights[i];
		if ((l->kind == RD_LIGHT_RECT || l->kind == RD_LIGHT_TRIANGLE) && l->tri >= o->first &&
		    l->tri < o->first + o->count) {
			l->p = rd_v3_add(l->p, t);
			l->c = rd_v3_add(l->c, t);
		}
	}
	s->bounds_min = rd_v3_add(s->bounds_min, rd_v3(fminf(t.x, 0), fminf(t.y, 0), fminf(t.z, 0)));
	s->bounds_max = rd_v3_add(s->bounds_max, rd_v3(fmaxf(t.x, 0), fmaxf(t.y, 0), fmaxf(t.z, 0)));
}
