/* Hard-case test helpers: JSON scenes and image statistics. */
#include "lib_hard.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/err.h"
#include "scene/scene.h"

struct rd_scene *rt_hard_parse(const char *json)
{
	struct rd_error err = {0};
	struct rd_scene *s = NULL;
	if (rd_scene_parse_json(json, strlen(json), "hard.json", &s, &err)) {
		printf("  scene parse failed: %s\n", err.msg);
		return NULL;
	}
	return s;
}

struct buf {
	char *p;
	size_t n, cap;
	int bad;
};

__attribute__((format(printf, 2, 3)))
static void put(struct buf *b, const char *fmt, ...)
{
	va_list ap;
	for (;;) {
		va_start(ap, fmt);
		int k = vsnprintf(b->p + b->n, b->cap - b->n, fmt, ap);
		va_end(ap);
		if (k < 0) {
			b->bad = 1;
			return;
		}
		if ((size_t)k < b->cap - b->n) {
			b->n += (size_t)k;
			return;
		}
		char *q = realloc(b->p, 2 * b->cap + (size_t)k);
		if (!q) {
			b->bad = 1;
			return;
		}
		b->p = q;
		b->cap = 2 * b->cap + (size_t)k;
	}
}

static void point(struct buf *b, const float *p, double scale, const double shift[3])
{
	put(b, "[%.17g,%.17g,%.17g]", (double)p[0] * scale + shift[0],
	    (double)p[1] * scale + shift[1], (double)p[2] * scale + shift[2]);
}

char *rt_hard_cornell_json(double scale, const double shift[3])
{
	return rt_hard_cornell_json_clip(scale, shift, 0);
}

char *rt_hard_cornell_json_clip(double scale, const double shift[3], double near_clip)
{
	struct rd_scene *s = NULL;
	struct rd_error err = {0};
	struct buf b = {malloc(4096), 0, 4096, 0};

	if (!b.p || rd_scene_load("builtin:cornell", &s, &err)) {
		free(b.p);
		return NULL;
	}
	const struct rd_camera *c = &s->camera;
	float o[3] = {c->origin.x, c->origin.y, c->origin.z};
	float t[3] = {c->target.x, c->target.y, c->target.z};
	put(&b, "{\"camera\":{\"origin\":");
	point(&b, o, scale, shift);
	put(&b, ",\"target\":");
	point(&b, t, scale, shift);
	put(&b, ",\"up\":[%.9g,%.9g,%.9g],\"vfov_deg\":%.9g", (double)c->up.x,
	    (double)c->up.y, (double)c->up.z, (double)c->vfov_deg);
	if (near_clip > 0)
		put(&b, ",\"near_clip\":%.9g", near_clip * scale);
	put(&b, "},\"materials\":{");
	for (size_t m = 0; m < s->nmaterials; m++) {
		const struct rd_material *mt = &s->materials[m];
		if (mt->type == RD_MAT_EMITTER)
			put(&b, "%s\"m%zu\":{\"type\":\"emitter\",\"radiance\":[%.9g,%.9g,%.9g]}",
			    m ? "," : "", m, (double)mt->radiance.x, (double)mt->radiance.y,
			    (double)mt->radiance.z);
		else
			put(&b, "%s\"m%zu\":{\"type\":\"lambert\",\"albedo\":[%.9g,%.9g,%.9g]}",
			    m ? "," : "", m, (double)mt->albedo.x, (double)mt->albedo.y,
			    (double)mt->albedo.z);
	}
	put(&b, "},\"shapes\":[");
	int first = 1;
	for (size_t tr = 0; tr < s->ntriangles; tr++) {
		if (s->tri_light[tr] >= 0)
			continue;
		put(&b, "%s{\"material\":\"m%u\",\"triangles\":[[", first ? "" : ",",
		    s->tri_material[tr]);
		for (int k = 0; k < 3; k++) {
			if (k)
				put(&b, ",");
			point(&b, s->positions + 3 * (size_t)s->indices[3 * tr + (size_t)k], scale, shift);
		}
		put(&b, "]]}");
		first = 0;
	}
	put(&b, "],\"lights\":[");
	first = 1;
	for (size_t tr = 0; tr < s->ntriangles; tr++) {
		if (s->tri_light[tr] < 0)
			continue;
		put(&b, "%s{\"type\":\"triangle\",\"material\":\"m%u\",\"triangle\":[", first ? "" : ",",
		    s->tri_material[tr]);
		for (int k = 0; k < 3; k++) {
			if (k)
				put(&b, ",");
			point(&b, s->positions + 3 * (size_t)s->indices[3 * tr + (size_t)k], scale, shift);
		}
		put(&b, "]}");
		first = 0;
	}
	put(&b, "]}");
	rd_scene_destroy(s);
	if (b.bad) {
		free(b.p);
		return NULL;
	}
	return b.p;
}

void rt_hard_settings(struct rd_render_settings *s, int w, int h)
{
	rd_render_settings_default(s);
	s->width = w;
	s->height = h;
	s->bounces_per_tick = 2;
}

void rt_hard_luminance_mean(const struct rt_image *img, double *mean, double *se)
{
	static const double k[3] = {0.2126, 0.7152, 0.0722};
	size_t n = (size_t)img->width * (size_t)img->height;
	double m = 0, v = 0;
	for (size_t i = 0; i < n; i++)
		for (int c = 0; c < 3; c++)
			m += k[c] * img->mean[3 * i + (size_t)c];
	/* the channels of a pixel are correlated: the variance of their
	 * weighted sum is bounded by (sum of k sd)^2 */
	for (size_t i = 0; i < n; i++) {
		double sd = 0;
		for (int c = 0; c < 3; c++)
			sd += k[c] * sqrt(img->var[3 * i + (size_t)c]);
		v += sd * sd;
	}
	*mean = m / (double)n;
	*se = sqrt(v) / (double)n;
}
