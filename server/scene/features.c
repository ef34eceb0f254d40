/* Scene analysis: the features record. scene/ */
#include "features.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "core/mem.h"

static unsigned material_lobes(const struct rd_material *m)
{
	int smooth = m->roughness * m->roughness < 1e-3f;
	switch (m->type) {
	case RD_MAT_LAMBERT:
		return RD_FEAT_DIFFUSE;
	case RD_MAT_EMITTER:
		return rd_v3_maxc(m->albedo) > 0 ? RD_FEAT_DIFFUSE : 0;
	case RD_MAT_CONDUCTOR:
		return smooth ? RD_FEAT_SPECULAR : RD_FEAT_GLOSSY;
	case RD_MAT_DIELECTRIC:
		return RD_FEAT_TRANSMISSION | (smooth ? RD_FEAT_SPECULAR : RD_FEAT_GLOSSY);
	case RD_MAT_PLASTIC:
		return RD_FEAT_DIFFUSE | (smooth ? RD_FEAT_SPECULAR : RD_FEAT_GLOSSY);
	case RD_MAT_PBR: {
		unsigned l = smooth ? RD_FEAT_SPECULAR : RD_FEAT_GLOSSY;
		if (m->metallic < 1 || m->tex_mr)
			l |= RD_FEAT_DIFFUSE;
		if (m->transmission > 0)
			l |= RD_FEAT_TRANSMISSION;
		return l;
	}
	}
	return 0;
}

void rd_scene_features(const struct rd_scene *s, struct rd_scene_features *f)
{
	unsigned char *used = rd_calloc(s->nmaterials ? s->nmaterials : 1, 1);

	memset(f, 0, sizeof(*f));
	f->triangles = s->ntriangles;
	f->lights_count = s->nlights;
	f->flat_lambert = f->lambert_only = 1;
	f->albedo_clamped = s->albedo_clamped;
	f->texels_repaired = s->texels_repaired;
	for (size_t t = 0; t < s->ntriangles; t++) {
		if (used)
			used[s->tri_material[t]] = 1;
		if (s->tri_flags && (s->tri_flags[t] & RD_TRI_NORMALS)) {
			f->vertex_normals = 1;
			f->flat_lambert = 0;
		}
	}
	for (size_t i = 0; i < s->nmaterials; i++) {
		const struct rd_material *m = &s->materials[i];
		if (used && !used[i])
			continue;
		f->materials_used++;
		f->lobes |= material_lobes(m);
		f->textures |= m->tex_base || m->tex_mr || m->tex_normal || m->tex_emissive ||
			       m->tex_alpha;
		f->normal_maps |= m->tex_normal != 0;
		f->alpha |= m->alpha_mode != RD_ALPHA_OPAQUE;
		if (rd_v3_maxc(m->radiance) > 0) {
			f->emission = 1;
			float lum = rd_color_luminance(s->space, m->radiance);
			if (lum > f->max_radiance)
				f->max_radiance = lum;
		}
		if (!((m->type == RD_MAT_LAMBERT || m->type == RD_MAT_EMITTER) && !m->tex_base &&
		      !m->tex_normal && !m->tex_emissive && m->alpha_mode == RD_ALPHA_OPAQUE))
			f->flat_lambert = f->lambert_only = 0;
	}
	rd_free(used);
	for (size_t i = 0; i < s->nlights; i++) {
		const struct rd_light *l = &s->lights[i];
		float lum = rd_color_luminance(s->space, l->radiance);
		switch (l->kind) {
		case RD_LIGHT_RECT:
		case RD_LIGHT_TRIANGLE: f->lights |= RD_FEAT_AREA; break;
		case RD_LIGHT_POINT: f->lights |= RD_FEAT_POINT; break;
		case RD_LIGHT_SPOT: f->lights |= RD_FEAT_SPOT; break;
		case RD_LIGHT_SPHERE: f->lights |= RD_FEAT_SPHERE; break;
		case RD_LIGHT_SUN: f->lights |= RD_FEAT_SUN; break;
		case RD_LIGHT_ENV: f->lights |= RD_FEAT_ENVIRONMENT; break;
		}
		if ((l->kind == RD_LIGHT_POINT || l->kind == RD_LIGHT_SPOT) && lum > f->max_intensity)
			f->max_intensity = lum;
		else if (l->kind == RD_LIGHT_SPHERE || l->kind == RD_LIGHT_SUN)
			f->max_radiance = lum > f->max_radiance ? lum : f->max_radiance;
	}
	if (s->env) {
		f->lights |= RD_FEAT_ENVIRONMENT;
		if (s->env_max_luminance > f->max_radiance)
			f->max_radiance = s->env_max_luminance;
	} else if (rd_v3_maxc(s->background) > 0) {
		f->lights |= RD_FEAT_BACKGROUND;
		float lum = rd_color_luminance(s->space, s->background);
		if (lum > f->max_radiance)
			f->max_radiance = lum;
	}
}

struct out {
	char *buf;
	size_t n, len;
};

__attribute__((format(printf, 2, 3)))
static void put(struct out *o, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	int k = vsnprintf(o->len < o->n ? o->buf + o->len : NULL, o->len < o->n ? o->n - o->len : 0,
			  fmt, ap);
	va_end(ap);
	if (k > 0)
		o->len += (size_t)k;
}

static void list(struct out *o, const char *key, unsigned bits, const char *const names[], int n)
{
	int first = 1;
	put(o, "\"%s\": [", key);
	for (int k = 0; k < n; k++)
		if (bits & (1u << k)) {
			put(o, "%s\"%s\"", first ? "" : ", ", names[k]);
			first = 0;
		}
	put(o, "]");
}

size_t rd_scene_features_json(const struct rd_scene_features *f, char *buf, size_t n)
{
	static const char *const lobes[] = {"diffuse", "glossy", "specular", "transmission"};
	static const char *const lights[] = {"area", "point", "spot", "sphere", "sun",
					     "environment", "background"};
	struct out o = {buf, n, 0};
	int nee = (f->lights & ~RD_FEAT_BACKGROUND) != 0;

	if (n)
		buf[0] = '\0';
	put(&o, "{");
	list(&o, "lobes", f->lobes, lobes, 4);
	put(&o, ", ");
	list(&o, "lights", f->lights, lights, 7);
	put(&o, ", \"textures\": %s, \"normal_maps\": %s, \"alpha\": %s, \"vertex_normals\": %s, "
		"\"emission\": %s, \"materials_used\": %zu, \"triangles\": %zu, \"light_count\": %zu, "
		"\"max_radiance_nits\": %.6g, \"max_intensity_cd\": %.6g, ",
	    f->textures ? "true" : "false", f->normal_maps ? "true" : "false",
	    f->alpha ? "true" : "false", f->vertex_normals ? "true" : "false",
	    f->emission ? "true" : "false", f->materials_used, f->triangles, f->lights_count,
	    (double)f->max_radiance, (double)f->max_intensity);
	put(&o, "\"albedo_clamped\": %zu, \"texels_repaired\": %zu, ", f->albedo_clamped,
	    f->texels_repaired);
	put(&o, "\"kernel\": \"%s\", \"kernel_why\": \"%s\", ",
	    f->flat_lambert ? "flat_lambert" : f->lambert_only ? "lambert" : "general",
	    f->flat_lambert ? "every material is untextured, opaque Lambert on flat triangles"
	    : f->lambert_only ? "every material is untextured, opaque Lambert; triangles with vertex "
				"normals take the smooth Lambert kernel, flat ones the flat kernel"
			      : "the scene has textures, alpha or non-Lambert BSDFs: the general "
				"kernel, plain Lambert hits the Lambert kernels, opaque textured "
				"Lambert hits the textured Lambert kernel and opaque rough plastic "
				"hits the plastic kernel");
	put(&o, "\"next_event_estimation\": %s, \"nee_why\": \"%s\", ", nee ? "true" : "false",
	    nee ? "the scene has lights that can be sampled"
		: "no samplable light: paths find emission by BSDF sampling alone");
	/* what the renderer leaves out for this scene, and why */
	struct {
		int skip;
		const char *what, *why;
	} sk[] = {
	    {!nee, "next-event estimation", "no light can be sampled"},
	    {!(f->lobes & (RD_FEAT_GLOSSY | RD_FEAT_SPECULAR)), "microfacet and delta lobes",
	     "every material is diffuse"},
	    {!(f->lobes & RD_FEAT_TRANSMISSION), "refraction", "no material transmits"},
	    {!(f->lights & RD_FEAT_ENVIRONMENT), "environment lookups and sampling",
	     "no environment: a ray that leaves sees the background constant"},
	    {!(f->lights & RD_FEAT_SUN), "sun discs on missed rays", "no sun"},
	    {!f->alpha, "alpha tests and the shadow-ray filter", "no material is cut out or blended"},
	    {!f->textures, "texture lookups and ray cones", "no textures"},
	    {!f->normal_maps, "normal mapping", "no normal maps"},
	};
	int first = 1;
	put(&o, "\"skipped\": [");
	for (size_t k = 0; k < sizeof(sk) / sizeof(sk[0]); k++)
		if (sk[k].skip) {
			put(&o, "%s{\"what\": \"%s\", \"why\": \"%s\"}", first ? "" : ", ", sk[k].what,
			    sk[k].why);
			first = 0;
		}
	put(&o, "]}");
	return o.len;
}
