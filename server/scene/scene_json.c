/* The JSON scene format (protocol/scene-format.md) parsed with cJSON into a
 * scene, "models" loaded through model.c. Every error names the file and the
 * field (or line, for syntax). scene/ */
#include <cjson/cJSON.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "core/mem.h"
#include "envmap.h"
#include "scene.h"
#include "scene_int.h"

struct parse {
	enum rd_color_space space; /* the rendering space */
	const char *name; /* file name for messages */
	const char *dir;  /* where "models" paths start; NULL: models not allowed */
	struct rd_scene_builder b;
	struct rd_error *err;
	/* subtracted from every position as it is read, in double: the
	 * camera's origin when it is far from the world origin (rebase) */
	double shift[3];
	/* fields the format does not know (unknown_fields): how many, and
	 * the first ones' paths, for one warning */
	size_t nunknown;
	char unknown[180];
};

/* Sets "FILE: PATH[SUFFIX]: what", naming the field at fault. */
static enum rd_status fail(struct parse *p, const char *path, const char *suffix,
			   const char *what)
{
	return rd_error_set(p->err, RD_ERR_INPUT, "%s: %s%s: %s", p->name, path, suffix, what);
}

static enum rd_status get_number(struct parse *p, const cJSON *it, const char *path,
				 float *out)
{
	if (!cJSON_IsNumber(it))
		return fail(p, path, "", it ? "not a number" : "missing");
	if (!isfinite(it->valuedouble) || fabs(it->valuedouble) > 3.0e38)
		return fail(p, path, "", "not a finite number");
	*out = (float)it->valuedouble;
	return RD_OK;
}

static enum rd_status get_vec3(struct parse *p, const cJSON *it, const char *path,
			       rd_vec3 *out)
{
	char sub[160];
	float v[3];

	if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != 3)
		return fail(p, path, "", it ? "not an array of 3 numbers" : "missing");
	for (int i = 0; i < 3; i++) {
		snprintf(sub, sizeof(sub), "%s[%d]", path, i);
		if (get_number(p, cJSON_GetArrayItem(it, i), sub, &v[i]))
			return RD_ERR_INPUT;
	}
	*out = rd_v3(v[0], v[1], v[2]);
	return RD_OK;
}

/* A position: 3 numbers, minus the rebasing shift taken in double before
 * the result is rounded to float, so a scene 1e5 m from the origin keeps
 * its sub-millimetre detail (float steps there are 8 mm). */
static enum rd_status get_point(struct parse *p, const cJSON *it, const char *path,
				rd_vec3 *out)
{
	char sub[160];
	float v[3];

	if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != 3)
		return fail(p, path, "", it ? "not an array of 3 numbers" : "missing");
	for (int i = 0; i < 3; i++) {
		const cJSON *c = cJSON_GetArrayItem(it, i);
		snprintf(sub, sizeof(sub), "%s[%d]", path, i);
		if (get_number(p, c, sub, &v[i]))
			return RD_ERR_INPUT;
		v[i] = (float)(c->valuedouble - p->shift[i]);
	}
	*out = rd_v3(v[0], v[1], v[2]);
	return RD_OK;
}

static enum rd_status get_int(struct parse *p, const cJSON *it, const char *path,
			      int lo, int hi, int *out)
{
	char what[96];
	if (!cJSON_IsNumber(it) || !isfinite(it->valuedouble) ||
	    it->valuedouble != floor(it->valuedouble))
		return fail(p, path, "", "not an integer");
	if (it->valuedouble < lo || it->valuedouble > hi) {
		snprintf(what, sizeof(what), "%.0f is outside [%d, %d]", it->valuedouble, lo, hi);
		return fail(p, path, "", what);
	}
	*out = (int)it->valuedouble;
	return RD_OK;
}

/* The picker space of a colour-bearing object: its "color_space"
 * (default rec709, the sRGB primaries) — the published path tracer's
 * "Color Picker Space": (0, 0, 1) picked in acescg is a far more
 * saturated blue than in rec709. */
static enum rd_status picker_space(struct parse *p, const cJSON *owner, const char *path,
				   enum rd_color_space *out)
{
	const cJSON *it = cJSON_GetObjectItemCaseSensitive(owner, "color_space");
	*out = RD_SPACE_REC709;
	if (!it)
		return RD_OK;
	if (!cJSON_IsString(it) || rd_color_space_parse(it->valuestring, out) != 0)
		return fail(p, path, ".color_space", "unknown colour space (rec709, acescg, ap0, rec2020, p3d65)");
	return RD_OK;
}

/* c from space src into the rendering space, negatives (outside its gamut)
 * clamped to 0 */
static rd_vec3 to_space(const struct parse *p, enum rd_color_space src, rd_vec3 c)
{
	float m[3][3];
	if (src == p->space)
		return c;
	rd_color_matrix_space(src, p->space, m);
	c = rd_color_apply(m, c);
	return rd_v3(fmaxf(c.x, 0), fmaxf(c.y, 0), fmaxf(c.z, 0));
}

/* --- materials --- */

/* A number field of a material in [lo, hi]; absent leaves *out. */
static enum rd_status ranged(struct parse *p, const cJSON *m, const char *path,
			     const char *key, float lo, float hi, float *out)
{
	const cJSON *it = cJSON_GetObjectItemCaseSensitive(m, key);
	char sub[200], what[80];
	float v;

	if (!it)
		return RD_OK;
	snprintf(sub, sizeof(sub), "%s.%s", path, key);
	if (get_number(p, it, sub, &v))
		return RD_ERR_INPUT;
	if (v < lo || v > hi) {
		snprintf(what, sizeof(what), "must be in [%g, %g]", lo, hi);
		return fail(p, sub, "", what);
	}
	*out = v;
	return RD_OK;
}

/* Fields of each object the format knows (every type's together: a
 * field one light type uses and another does not is the parser's to
 * refuse, as parse_lobe_params does). A field not listed is a typo, a
 * note or a format this version does not read: ignored, and named in one
 * warning for the file (the first few paths), so "albdo" or "base_color"
 * cannot go unseen while a renderer-neutral description's notes (the
 * shared cornell-pcg has 26) cost one line. */
static const char *const keys_root[] = {"name", "rendering_space", "camera", "materials",
					"shapes", "models", "lights", "environment", "background",
					"integrator_defaults", "render", NULL};
static const char *const keys_material[] = {"type", "albedo", "radiance", "two_sided",
					    "color_space", "roughness", "ior", "metallic",
					    "transmission", "eta", "k", NULL};
static const char *const keys_shape[] = {"name", "material", "quads", "triangles", "positions",
					 "indices", NULL};
static const char *const keys_light[] = {"type", "name", "position", "direction", "normal",
					 "radius", "quad", "triangle", "material", "radiance",
					 "radiance_nits", "lumens", "intensity_cd", "illuminance_lux",
					 "cone_angle_deg", "blend", "angular_diameter_deg", "color",
					 "color_space", "two_sided", NULL};
static const char *const keys_model[] = {"file", "transform", "material", "materials", NULL};
static const char *const keys_transform[] = {"translate", "scale", "rotate_deg", NULL};
static const char *const keys_camera[] = {"type", "origin", "target", "up", "vfov_deg",
					  "near_clip", "lens_radius", "fstop", "focal_length_mm",
					  "focus_distance", "exposure", NULL};
static const char *const keys_exposure[] = {"ev100", "aperture", "shutter_s", "iso", NULL};
static const char *const keys_environment[] = {"file", "radiance", "scale", "rotation_deg", NULL};
static const char *const keys_background[] = {"radiance", NULL};
static const char *const keys_settings[] = {"max_bounces", "resolution", "width", "height", "spp",
					    NULL};

static void unknown_fields(struct parse *p, const cJSON *obj, const char *path,
			   const char *const *known)
{
	if (!cJSON_IsObject(obj))
		return;
	for (const cJSON *c = obj->child; c; c = c->next) {
		int found = 0;
		for (size_t i = 0; known[i] && !found; i++)
			found = c->string && strcmp(c->string, known[i]) == 0;
		if (found)
			continue;
		char f[160];
		size_t n = strlen(p->unknown);
		snprintf(f, sizeof(f), "%s%s%s%.64s", n ? ", " : "", path, path[0] ? "." : "",
			 c->string ? c->string : "?");
		if (p->nunknown++ == 0 || (n && n + strlen(f) < sizeof(p->unknown)))
			snprintf(p->unknown + n, sizeof(p->unknown) - n, "%s", f);
		else if (n + 5 < sizeof(p->unknown) && strcmp(p->unknown + n - 3, "...") != 0)
			snprintf(p->unknown + n, sizeof(p->unknown) - n, ", ...");
	}
}

/* The lobe parameters: roughness, metallic, transmission, ior, and a
 * conductor's complex IOR (eta and k, per channel, both or neither). A
 * field the type does not use is an error, so a typo'd scene says so. */
static enum rd_status parse_lobe_params(struct parse *p, const cJSON *m, const char *path,
					struct rd_material *mat)
{
	static const struct {
		const char *key;
		unsigned types; /* bit per rd_material_type that uses it */
	} use[] = {
		{"roughness", 1u << RD_MAT_CONDUCTOR | 1u << RD_MAT_DIELECTRIC | 1u << RD_MAT_PLASTIC |
				      1u << RD_MAT_PBR},
		{"ior", 1u << RD_MAT_DIELECTRIC | 1u << RD_MAT_PLASTIC | 1u << RD_MAT_PBR},
		{"metallic", 1u << RD_MAT_PBR},
		{"transmission", 1u << RD_MAT_PBR},
		{"eta", 1u << RD_MAT_CONDUCTOR},
		{"k", 1u << RD_MAT_CONDUCTOR},
	};
	const cJSON *eta = cJSON_GetObjectItemCaseSensitive(m, "eta");
	const cJSON *k = cJSON_GetObjectItemCaseSensitive(m, "k");
	char sub[200];

	for (size_t i = 0; i < sizeof(use) / sizeof(use[0]); i++)
		if (cJSON_GetObjectItemCaseSensitive(m, use[i].key) &&
		    !(use[i].types & (1u << mat->type))) {
			char what[96];
			snprintf(what, sizeof(what), "not used by a %s material",
				 cJSON_GetObjectItemCaseSensitive(m, "type")->valuestring);
			snprintf(sub, sizeof(sub), "%s.%s", path, use[i].key);
			return fail(p, sub, "", what);
		}
	if (ranged(p, m, path, "roughness", 0, 1, &mat->roughness) ||
	    ranged(p, m, path, "ior", 1.0f, 4.0f, &mat->ior) ||
	    ranged(p, m, path, "metallic", 0, 1, &mat->metallic) ||
	    ranged(p, m, path, "transmission", 0, 1, &mat->transmission))
		return RD_ERR_INPUT;
	if ((eta != NULL) != (k != NULL))
		return fail(p, path, eta ? ".k" : ".eta", "eta and k go together");
	if (eta) {
		snprintf(sub, sizeof(sub), "%s.eta", path);
		if (get_vec3(p, eta, sub, &mat->eta))
			return RD_ERR_INPUT;
		if (!(mat->eta.x > 0 && mat->eta.y > 0 && mat->eta.z > 0))
			return fail(p, sub, "", "each channel must be > 0");
		snprintf(sub, sizeof(sub), "%s.k", path);
		if (get_vec3(p, k, sub, &mat->k))
			return RD_ERR_INPUT;
		if (mat->k.x < 0 || mat->k.y < 0 || mat->k.z < 0)
			return fail(p, sub, "", "each channel must be >= 0");
	}
	return RD_OK;
}

static enum rd_status parse_material(struct parse *p, const cJSON *m)
{
	struct rd_material mat;
	char path[160];
	const cJSON *type = cJSON_GetObjectItemCaseSensitive(m, "type");
	const cJSON *it;
	uint32_t index;

	snprintf(path, sizeof(path), "materials.%.64s", m->string);
	if (strlen(m->string) >= sizeof(mat.name))
		return fail(p, path, "", "name longer than 63 bytes");
	if (rd_scene_builder_find_material(&p->b, m->string) >= 0)
		return fail(p, path, "", "defined twice");
	rd_material_init(&mat, m->string, RD_MAT_LAMBERT);
	if (!cJSON_IsObject(m))
		return fail(p, path, "", "not an object");
	unknown_fields(p, m, path, keys_material);
	if (!cJSON_IsString(type))
		return fail(p, path, ".type", "missing or not a string");
	if (strcmp(type->valuestring, "lambert") == 0) {
		mat.type = RD_MAT_LAMBERT;
	} else if (strcmp(type->valuestring, "emitter") == 0) {
		mat.type = RD_MAT_EMITTER;
		mat.albedo = rd_v3(0, 0, 0);
	} else if (strcmp(type->valuestring, "conductor") == 0) {
		mat.type = RD_MAT_CONDUCTOR;
	} else if (strcmp(type->valuestring, "dielectric") == 0) {
		mat.type = RD_MAT_DIELECTRIC;
		mat.albedo = rd_v3(1, 1, 1);
		mat.roughness = 0;
	} else if (strcmp(type->valuestring, "plastic") == 0) {
		mat.type = RD_MAT_PLASTIC;
	} else if (strcmp(type->valuestring, "pbr") == 0) {
		mat.type = RD_MAT_PBR;
	} else {
		char what[160];
		snprintf(what, sizeof(what), "unknown material type \"%.60s\" (lambert, emitter, "
			 "conductor, dielectric, plastic, pbr)", type->valuestring);
		return fail(p, path, ".type", what);
	}
	if (parse_lobe_params(p, m, path, &mat))
		return RD_ERR_INPUT;

	char sub[200];
	if ((it = cJSON_GetObjectItemCaseSensitive(m, "albedo"))) {
		snprintf(sub, sizeof(sub), "%s.albedo", path);
		if (get_vec3(p, it, sub, &mat.albedo))
			return RD_ERR_INPUT;
		/* above 1 is clamped when the scene is finished (and counted) */
		if (mat.albedo.x < 0 || mat.albedo.y < 0 || mat.albedo.z < 0)
			return fail(p, sub, "", "a channel is negative");
	}
	if ((it = cJSON_GetObjectItemCaseSensitive(m, "radiance"))) {
		snprintf(sub, sizeof(sub), "%s.radiance", path);
		if (get_vec3(p, it, sub, &mat.radiance))
			return RD_ERR_INPUT;
		if (mat.radiance.x < 0 || mat.radiance.y < 0 || mat.radiance.z < 0)
			return fail(p, sub, "", "negative radiance");
	}
	if (mat.type == RD_MAT_EMITTER && !(rd_v3_maxc(mat.radiance) > 0))
		return fail(p, path, ".radiance", "an emitter needs a radiance > 0");
	if ((it = cJSON_GetObjectItemCaseSensitive(m, "two_sided"))) {
		if (!cJSON_IsBool(it))
			return fail(p, path, ".two_sided", "not true or false");
		mat.two_sided = cJSON_IsTrue(it);
	}
	if (picker_space(p, m, path, &mat.space))
		return RD_ERR_INPUT;
	return rd_scene_builder_add_material(&p->b, &mat, &index, p->err);
}

static enum rd_status lookup_material(struct parse *p, const cJSON *owner, const char *path,
				      uint32_t *index)
{
	const cJSON *it = cJSON_GetObjectItemCaseSensitive(owner, "material");
	char what[120];
	long i;

	if (!cJSON_IsString(it))
		return fail(p, path, ".material", "missing or not a string");
	i = rd_scene_builder_find_material(&p->b, it->valuestring);
	if (i < 0) {
		snprintf(what, sizeof(what), "unknown material \"%.64s\"", it->valuestring);
		return fail(p, path, ".material", what);
	}
	*index = (uint32_t)i;
	return RD_OK;
}

/* --- geometry --- */

static enum rd_status parse_polygon(struct parse *p, const cJSON *poly, int nv,
				    const char *path, rd_vec3 *v)
{
	char sub[200];
	if (!cJSON_IsArray(poly) || cJSON_GetArraySize(poly) != nv) {
		snprintf(sub, sizeof(sub), "not an array of %d points", nv);
		return fail(p, path, "", sub);
	}
	for (int k = 0; k < nv; k++) {
		snprintf(sub, sizeof(sub), "%s[%d]", path, k);
		if (get_point(p, cJSON_GetArrayItem(poly, k), sub, &v[k]))
			return RD_ERR_INPUT;
	}
	return RD_OK;
}

static enum rd_status parse_indexed(struct parse *p, const cJSON *shape, const char *path,
				    uint32_t material)
{
	const cJSON *pos = cJSON_GetObjectItemCaseSensitive(shape, "positions");
	const cJSON *idx = cJSON_GetObjectItemCaseSensitive(shape, "indices");
	char sub[200];
	int npos, nidx;
	float *xyz;
	enum rd_status st = RD_OK;

	if (!cJSON_IsArray(pos) || (npos = cJSON_GetArraySize(pos)) % 3 != 0 || npos == 0)
		return fail(p, path, ".positions", "not a flat array of x, y, z numbers");
	if (!cJSON_IsArray(idx) || (nidx = cJSON_GetArraySize(idx)) % 3 != 0 || nidx == 0)
		return fail(p, path, ".indices", "not a flat array of 3 indices per triangle");
	xyz = rd_malloc((size_t)npos * sizeof(float));
	if (!xyz)
		return rd_error_set(p->err, RD_ERR_NOMEM, "out of memory reading %s", path);
	int i = 0;
	for (const cJSON *it = pos->child; it; it = it->next, i++) {
		snprintf(sub, sizeof(sub), "%s.positions[%d]", path, i);
		if ((st = get_number(p, it, sub, &xyz[i])))
			goto out;
		xyz[i] = (float)(it->valuedouble - p->shift[i % 3]);
	}
	i = 0;
	int tri[3];
	for (const cJSON *it = idx->child; it; it = it->next, i++) {
		snprintf(sub, sizeof(sub), "%s.indices[%d]", path, i);
		if ((st = get_int(p, it, sub, 0, npos / 3 - 1, &tri[i % 3])))
			goto out;
		if (i % 3 == 2) {
			rd_vec3 v[3];
			for (int k = 0; k < 3; k++)
				v[k] = rd_v3(xyz[3 * tri[k]], xyz[3 * tri[k] + 1], xyz[3 * tri[k] + 2]);
			if ((st = rd_scene_builder_add_triangle(&p->b, v[0], v[1], v[2], material,
								p->err)))
				goto out;
		}
	}
out:
	rd_free(xyz);
	return st;
}

static enum rd_status parse_shape(struct parse *p, const cJSON *shape, int index)
{
	char path[64], sub[200];
	uint32_t material;
	const cJSON *quads, *tris;
	int any = 0;

	snprintf(path, sizeof(path), "shapes[%d]", index);
	if (!cJSON_IsObject(shape))
		return fail(p, path, "", "not an object");
	unknown_fields(p, shape, path, keys_shape);
	if (lookup_material(p, shape, path, &material))
		return RD_ERR_INPUT;
	if ((quads = cJSON_GetObjectItemCaseSensitive(shape, "quads"))) {
		int i = 0;
		if (!cJSON_IsArray(quads))
			return fail(p, path, ".quads", "not an array");
		for (const cJSON *q = quads->child; q; q = q->next, i++) {
			rd_vec3 v[4];
			snprintf(sub, sizeof(sub), "%s.quads[%d]", path, i);
			if (parse_polygon(p, q, 4, sub, v) ||
			    rd_scene_builder_add_quad(&p->b, v, material, p->err))
				return p->err ? p->err->code : RD_ERR_INPUT;
		}
		any = 1;
	}
	if ((tris = cJSON_GetObjectItemCaseSensitive(shape, "triangles"))) {
		int i = 0;
		if (!cJSON_IsArray(tris))
			return fail(p, path, ".triangles", "not an array");
		for (const cJSON *t = tris->child; t; t = t->next, i++) {
			rd_vec3 v[3];
			snprintf(sub, sizeof(sub), "%s.triangles[%d]", path, i);
			if (parse_polygon(p, t, 3, sub, v) ||
			    rd_scene_builder_add_triangle(&p->b, v[0], v[1], v[2], material, p->err))
				return p->err ? p->err->code : RD_ERR_INPUT;
		}
		any = 1;
	}
	if (cJSON_GetObjectItemCaseSensitive(shape, "positions")) {
		if (parse_indexed(p, shape, path, material))
			return p->err ? p->err->code : RD_ERR_INPUT;
		any = 1;
	}
	if (!any)
		return fail(p, path, "", "has no quads, triangles or positions/indices");
	return RD_OK;
}

/* Colour of an analytic light, scaled to unit luminance so that the given
 * photometric value (cd, lm, lux, nits) is the light's luminance. */
static enum rd_status light_color(struct parse *p, const cJSON *light, const char *path,
				  rd_vec3 *out)
{
	char sub[200];
	const cJSON *c = cJSON_GetObjectItemCaseSensitive(light, "color");
	*out = rd_v3(1, 1, 1);
	if (c) {
		snprintf(sub, sizeof(sub), "%s.color", path);
		if (get_vec3(p, c, sub, out))
			return RD_ERR_INPUT;
		if (out->x < 0 || out->y < 0 || out->z < 0)
			return fail(p, sub, "", "must be >= 0");
	}
	enum rd_color_space ps;
	if (picker_space(p, light, path, &ps))
		return RD_ERR_INPUT;
	*out = to_space(p, ps, *out);
	float y = rd_color_luminance(p->space, *out);
	if (!(y > 0))
		return fail(p, path, ".color", "has no luminance in the rendering space");
	*out = rd_v3_scale(*out, 1.0f / y);
	return RD_OK;
}

/* One of the photometric amounts named in keys[] (exactly one must be
 * given, > 0); returns its index in *which. */
static enum rd_status light_amount(struct parse *p, const cJSON *light, const char *path,
				   const char *const keys[], int nkeys, int *which, float *v)
{
	char sub[200], what[160];
	int found = -1;
	for (int k = 0; k < nkeys; k++) {
		const cJSON *it = cJSON_GetObjectItemCaseSensitive(light, keys[k]);
		if (!it)
			continue;
		snprintf(sub, sizeof(sub), "%s.%s", path, keys[k]);
		if (found >= 0)
			return fail(p, sub, "", "give only one light amount");
		if (get_number(p, it, sub, v))
			return RD_ERR_INPUT;
		if (!(*v > 0))
			return fail(p, sub, "", "must be > 0");
		found = k;
	}
	if (found < 0) {
		snprintf(what, sizeof(what), "needs %s%s%s%s%s", keys[0], nkeys > 1 ? " or " : "",
			 nkeys > 1 ? keys[1] : "", nkeys > 2 ? " or " : "", nkeys > 2 ? keys[2] : "");
		return fail(p, path, "", what);
	}
	*which = found;
	return RD_OK;
}

static enum rd_status get_angle(struct parse *p, const cJSON *light, const char *path,
				const char *key, float lo, float hi, float dflt, float *out)
{
	char sub[200], what[96];
	const cJSON *it = cJSON_GetObjectItemCaseSensitive(light, key);
	*out = dflt;
	if (!it)
		return RD_OK;
	snprintf(sub, sizeof(sub), "%s.%s", path, key);
	if (get_number(p, it, sub, out))
		return RD_ERR_INPUT;
	if (!(*out > lo && *out < hi)) {
		snprintf(what, sizeof(what), "must be in (%g, %g)", lo, hi);
		return fail(p, sub, "", what);
	}
	return RD_OK;
}

/* point, spot, sphere and sun lights in photometric units */
static enum rd_status parse_analytic_light(struct parse *p, const cJSON *light, const char *path,
					   const char *type)
{
	const float pi = 3.14159265358979f;
	struct rd_light l;
	char sub[200];
	rd_vec3 col;
	float v;
	int which;

	memset(&l, 0, sizeof(l));
	if (light_color(p, light, path, &col))
		return RD_ERR_INPUT;
	if (strcmp(type, "sun") != 0) {
		snprintf(sub, sizeof(sub), "%s.position", path);
		if (get_point(p, cJSON_GetObjectItemCaseSensitive(light, "position"), sub, &l.p))
			return RD_ERR_INPUT;
	}
	if (strcmp(type, "spot") == 0 || strcmp(type, "sun") == 0) {
		snprintf(sub, sizeof(sub), "%s.direction", path);
		if (get_vec3(p, cJSON_GetObjectItemCaseSensitive(light, "direction"), sub, &l.n))
			return RD_ERR_INPUT;
		if (!(rd_v3_len(l.n) > 0))
			return fail(p, sub, "", "zero direction");
		l.n = rd_v3_norm(l.n);
	}
	if (strcmp(type, "point") == 0 || strcmp(type, "spot") == 0) {
		static const char *const keys[] = {"intensity_cd", "lumens"};
		float outer = 0;
		l.kind = strcmp(type, "point") == 0 ? RD_LIGHT_POINT : RD_LIGHT_SPOT;
		if (l.kind == RD_LIGHT_SPOT) {
			float blend;
			if (get_angle(p, light, path, "cone_angle_deg", 0, 180, 45, &outer) ||
			    get_angle(p, light, path, "blend", -1e-9f, 1 + 1e-9f, 0.15f, &blend))
				return RD_ERR_INPUT;
			rd_light_set_cone(&l, outer, blend);
		}
		if (light_amount(p, light, path, keys, 2, &which, &v))
			return RD_ERR_INPUT;
		/* lumens: an isotropic point spreads them over 4 pi sr, a spot
		 * over its cone (taken at the mean of the two edges: 2 pi times
		 * the mean 1 - cos) */
		if (which == 1)
			v /= l.kind == RD_LIGHT_POINT ? 4 * pi : pi * (l.omc_inner + l.omc_outer);
		l.radiance = rd_v3_scale(col, v);
	} else if (strcmp(type, "sphere") == 0) {
		static const char *const keys[] = {"radiance_nits", "lumens"};
		l.kind = RD_LIGHT_SPHERE;
		snprintf(sub, sizeof(sub), "%s.radius", path);
		if (get_number(p, cJSON_GetObjectItemCaseSensitive(light, "radius"), sub, &l.radius))
			return RD_ERR_INPUT;
		if (!(l.radius > 0))
			return fail(p, sub, "", "must be > 0");
		if (light_amount(p, light, path, keys, 2, &which, &v))
			return RD_ERR_INPUT;
		/* a Lambertian sphere of radiance L emits pi L per unit area */
		if (which == 1)
			v /= 4 * pi * pi * l.radius * l.radius;
		l.radiance = rd_v3_scale(col, v);
	} else {
		static const char *const keys[] = {"illuminance_lux"};
		float diam;
		l.kind = RD_LIGHT_SUN;
		if (get_angle(p, light, path, "angular_diameter_deg", 0, 180, 0.53f, &diam) ||
		    light_amount(p, light, path, keys, 1, &which, &v))
			return RD_ERR_INPUT;
		/* E = integral over the disc of L cos = L pi sin^2(a), facing it;
		 * sin^2 = omc (2 - omc) from the cone that is sampled */
		(void)rd_light_set_sun_size(&l, diam);
		l.radiance = rd_v3_scale(col, (float)(v / (pi * (double)l.sun_omc *
						       (2 - (double)l.sun_omc))));
	}
	struct rd_error e = {RD_OK, ""};
	if (rd_scene_builder_add_light(&p->b, &l, &e))
		return rd_error_set(p->err, e.code, "%s: %s: %s", p->name, path, e.msg);
	return RD_OK;
}

/* --- models --- */

/* A model transform: 16 numbers (row-major 4x4, last row 0 0 0 1) or
 * {"translate", "scale", "rotate_deg"} composed as T * Rz * Ry * Rx * S. */
static enum rd_status parse_transform(struct parse *p, const cJSON *t, const char *path,
				      float m[16])
{
	char sub[200];

	unknown_fields(p, t, path, keys_transform); /* (an object; an array is a matrix) */
	if (cJSON_IsArray(t)) {
		if (cJSON_GetArraySize(t) != 16)
			return fail(p, path, "", "not an array of 16 numbers (row-major 4x4)");
		for (int i = 0; i < 16; i++) {
			snprintf(sub, sizeof(sub), "%s[%d]", path, i);
			if (get_number(p, cJSON_GetArrayItem(t, i), sub, &m[i]))
				return RD_ERR_INPUT;
		}
		if (m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1)
			return fail(p, path, "", "the last row must be 0 0 0 1 (affine)");
		/* the translation column, rebased in double */
		for (int i = 0; i < 3; i++)
			m[4 * i + 3] = (float)(cJSON_GetArrayItem(t, 4 * i + 3)->valuedouble - p->shift[i]);
	} else if (cJSON_IsObject(t)) {
		rd_vec3 tr = rd_v3(0, 0, 0), sc = rd_v3(1, 1, 1), rot = rd_v3(0, 0, 0);
		const cJSON *it;
		if ((it = cJSON_GetObjectItemCaseSensitive(t, "translate"))) {
			snprintf(sub, sizeof(sub), "%s.translate", path);
			if (get_vec3(p, it, sub, &tr))
				return RD_ERR_INPUT;
		}
		if ((it = cJSON_GetObjectItemCaseSensitive(t, "scale"))) {
			snprintf(sub, sizeof(sub), "%s.scale", path);
			if (cJSON_IsNumber(it)) {
				if (get_number(p, it, sub, &sc.x))
					return RD_ERR_INPUT;
				sc.y = sc.z = sc.x;
			} else if (get_vec3(p, it, sub, &sc)) {
				return RD_ERR_INPUT;
			}
		}
		if ((it = cJSON_GetObjectItemCaseSensitive(t, "rotate_deg"))) {
			snprintf(sub, sizeof(sub), "%s.rotate_deg", path);
			if (get_vec3(p, it, sub, &rot))
				return RD_ERR_INPUT;
		}
		double d2r = M_PI / 180.0;
		double cx = cos(rot.x * d2r), sx = sin(rot.x * d2r);
		double cy = cos(rot.y * d2r), sy = sin(rot.y * d2r);
		double cz = cos(rot.z * d2r), sz = sin(rot.z * d2r);
		double r[9] = {cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
			       sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
			       -sy, cy * sx, cy * cx};
		double s3[3] = {sc.x, sc.y, sc.z}, t3[3] = {tr.x, tr.y, tr.z};
		/* the translation, rebased in double */
		const cJSON *tj = cJSON_GetObjectItemCaseSensitive(t, "translate");
		for (int i = 0; i < 3; i++)
			t3[i] = (tj ? cJSON_GetArrayItem(tj, i)->valuedouble : 0.0) - p->shift[i];
		for (int i = 0; i < 3; i++) {
			for (int j = 0; j < 3; j++)
				m[4 * i + j] = (float)(r[3 * i + j] * s3[j]);
			m[4 * i + 3] = (float)t3[i];
		}
		m[12] = m[13] = m[14] = 0;
		m[15] = 1;
	} else {
		return fail(p, path, "", "not 16 numbers or {translate, scale, rotate_deg}");
	}
	double det = (double)m[0] * ((double)m[5] * m[10] - (double)m[6] * m[9]) -
		     (double)m[1] * ((double)m[4] * m[10] - (double)m[6] * m[8]) +
		     (double)m[2] * ((double)m[4] * m[9] - (double)m[5] * m[8]);
	if (!(fabs(det) > 1e-30))
		return fail(p, path, "", "singular (a zero scale?)");
	return RD_OK;
}

/* A model entry: {"file", "transform", "material" or "materials"}; the
 * file's path is relative to the scene file's directory. */
#define RD_MODEL_MAX_REMAP 256
static enum rd_status parse_model(struct parse *p, const cJSON *model, int index)
{
	char path[64], field[256], full[4096];
	const cJSON *file = cJSON_GetObjectItemCaseSensitive(model, "file");
	const cJSON *it;
	float m[16];
	int has_xform = 0;
	long material = -1;

	snprintf(path, sizeof(path), "models[%d]", index);
	if (!cJSON_IsObject(model))
		return fail(p, path, "", "not an object");
	unknown_fields(p, model, path, keys_model);
	if (!cJSON_IsString(file) || !file->valuestring[0])
		return fail(p, path, ".file", "missing or not a string");
	if (!p->dir)
		return fail(p, path, ".file",
			    "models may only be named by a scene file (not by scene text sent in)");
	if ((it = cJSON_GetObjectItemCaseSensitive(model, "transform"))) {
		char sub[96];
		snprintf(sub, sizeof(sub), "%s.transform", path);
		if (parse_transform(p, it, sub, m))
			return RD_ERR_INPUT;
		has_xform = 1;
	} else if (p->shift[0] != 0 || p->shift[1] != 0 || p->shift[2] != 0) {
		/* a rebased scene moves an untransformed model by the shift */
		memset(m, 0, sizeof(m));
		m[0] = m[5] = m[10] = m[15] = 1;
		for (int i = 0; i < 3; i++)
			m[4 * i + 3] = (float)-p->shift[i];
		has_xform = 1;
	}
	if ((it = cJSON_GetObjectItemCaseSensitive(model, "material"))) {
		uint32_t index_m;
		if (cJSON_GetObjectItemCaseSensitive(model, "materials"))
			return fail(p, path, ".material", "give material (all) or materials (by name), not both");
		if (lookup_material(p, model, path, &index_m))
			return RD_ERR_INPUT;
		material = (long)index_m;
	}
	/* "materials": {"name in the file": "name in materials", ...} */
	struct rd_model_remap remap[RD_MODEL_MAX_REMAP];
	size_t nremap = 0;
	if ((it = cJSON_GetObjectItemCaseSensitive(model, "materials"))) {
		const cJSON *e;
		if (!cJSON_IsObject(it))
			return fail(p, path, ".materials", "not an object of model material: material");
		cJSON_ArrayForEach(e, it) {
			char sub[300];
			snprintf(sub, sizeof(sub), "%s.materials.%.200s", path, e->string);
			if (nremap >= RD_MODEL_MAX_REMAP)
				return fail(p, sub, "", "too many (at most 256)");
			if (!cJSON_IsString(e))
				return fail(p, sub, "", "not the name of a material");
			long found = rd_scene_builder_find_material(&p->b, e->valuestring);
			if (found < 0) {
				char what[120];
				snprintf(what, sizeof(what), "unknown material \"%.64s\"", e->valuestring);
				return fail(p, sub, "", what);
			}
			remap[nremap].from = e->string;
			remap[nremap].to = (uint32_t)found;
			remap[nremap].used = 0;
			nremap++;
		}
	}
	if (file->valuestring[0] == '/')
		snprintf(full, sizeof(full), "%s", file->valuestring);
	else if ((size_t)snprintf(full, sizeof(full), "%s/%s", p->dir, file->valuestring) >= sizeof(full))
		return fail(p, path, ".file", "path too long");
	if (strlen(full) >= sizeof(full) - 1)
		return fail(p, path, ".file", "path too long");
	snprintf(field, sizeof(field), "%s: %s.file", p->name, path);
	return rd_scene__model_add_remap(&p->b, full, has_xform ? m : NULL, material,
					 nremap ? remap : NULL, nremap, field, NULL, p->err);
}

/* A disk light is a regular polygon of RD_DISK_SIDES triangles about its
 * centre, its circumradius set so that its area is the disk's (pi r^2):
 * what is sampled and what a ray hits are then one surface, each triangle
 * a triangle light. With 32 sides its corners are 0.32 % of r outside the
 * circle and its edges' midpoints 0.16 % inside. */
#define RD_DISK_SIDES 32

/* The polygon of a disk light: centre c, emitting towards unit n, radius
 * r; v gets RD_DISK_SIDES + 1 points, the rim with v[RD_DISK_SIDES] =
 * v[0], wound so each triangle (c, v[k], v[k + 1]) faces n. */
static void disk_rim(rd_vec3 c, rd_vec3 n, float r, rd_vec3 *v)
{
	const double pi = 3.14159265358979323846, step = 2 * pi / RD_DISK_SIDES;
	rd_vec3 t, b;
	rd_v3_basis(n, &t, &b);
	b = rd_v3_cross(n, t); /* t x b = n */
	double R = r * sqrt(2 * pi / (RD_DISK_SIDES * sin(step)));
	for (int k = 0; k < RD_DISK_SIDES; k++) {
		double a = k * step;
		v[k] = rd_v3_add(c, rd_v3_add(rd_v3_scale(t, (float)(R * cos(a))),
					      rd_v3_scale(b, (float)(R * sin(a)))));
	}
	v[RD_DISK_SIDES] = v[0];
}

/* A light entry: a quad, triangle or disk emitter with its material, an
 * inline radiance (an RGB in nits), or a photometric amount with a colour
 * (radiance_nits, or lumens: a Lambertian emitter of radiance L and area A
 * sends pi L A lumens from each side it emits from). Zero-area lights are
 * an error. */
static enum rd_status parse_light(struct parse *p, const cJSON *light, int index)
{
	char path[64], sub[200];
	const cJSON *type = cJSON_GetObjectItemCaseSensitive(light, "type");
	uint32_t material;
	rd_vec3 v[RD_DISK_SIDES + 1], centre = rd_v3(0, 0, 0);
	int nv;

	snprintf(path, sizeof(path), "lights[%d]", index);
	if (!cJSON_IsObject(light))
		return fail(p, path, "", "not an object");
	unknown_fields(p, light, path, keys_light);
	if (!cJSON_IsString(type))
		return fail(p, path, ".type", "missing or not a string");
	if (strcmp(type->valuestring, "quad") == 0)
		nv = 4;
	else if (strcmp(type->valuestring, "triangle") == 0)
		nv = 3;
	else if (strcmp(type->valuestring, "disk") == 0)
		nv = 0;
	else if (!strcmp(type->valuestring, "point") || !strcmp(type->valuestring, "spot") ||
		 !strcmp(type->valuestring, "sphere") || !strcmp(type->valuestring, "sun"))
		return parse_analytic_light(p, light, path, type->valuestring);
	else
		return fail(p, path, ".type",
			    "unknown light type (quad, triangle, disk, point, spot, sphere, sun)");

	/* The shape and its area */
	float area;
	if (nv) {
		snprintf(sub, sizeof(sub), "%s.%s", path, nv == 4 ? "quad" : "triangle");
		if (parse_polygon(p, cJSON_GetObjectItemCaseSensitive(light, nv == 4 ? "quad" : "triangle"),
				  nv, sub, v))
			return RD_ERR_INPUT;
		rd_vec3 c = rd_v3_cross(rd_v3_sub(v[1], v[0]), rd_v3_sub(v[2], v[0]));
		area = 0.5f * rd_v3_len(c);
		if (nv == 4)
			area += 0.5f * rd_v3_len(rd_v3_cross(rd_v3_sub(v[2], v[0]), rd_v3_sub(v[3], v[0])));
	} else {
		rd_vec3 n;
		float r;
		snprintf(sub, sizeof(sub), "%s.position", path);
		if (get_point(p, cJSON_GetObjectItemCaseSensitive(light, "position"), sub, &centre))
			return RD_ERR_INPUT;
		snprintf(sub, sizeof(sub), "%s.normal", path);
		if (get_vec3(p, cJSON_GetObjectItemCaseSensitive(light, "normal"), sub, &n))
			return RD_ERR_INPUT;
		if (!(rd_v3_len(n) > 0) || !isfinite(rd_v3_len(n)))
			return fail(p, sub, "", "zero direction");
		snprintf(sub, sizeof(sub), "%s.radius", path);
		if (get_number(p, cJSON_GetObjectItemCaseSensitive(light, "radius"), sub, &r))
			return RD_ERR_INPUT;
		if (!(r > 0) || !(r < 1e6f))
			return fail(p, sub, "", "must be in (0, 1e6)");
		disk_rim(centre, rd_v3_norm(n), r, v);
		area = (float)(3.14159265358979323846 * r * r);
	}
	/* any positive area: a light 1e-9 m across (1e-18 m^2) is a light */
	if (!(area > 0) || !isfinite(area))
		return fail(p, sub, "", "zero-area light");

	/* What it emits */
	static const char *const amounts[] = {"radiance_nits", "lumens"};
	const cJSON *rad = cJSON_GetObjectItemCaseSensitive(light, "radiance");
	int photometric = cJSON_GetObjectItemCaseSensitive(light, amounts[0]) ||
			  cJSON_GetObjectItemCaseSensitive(light, amounts[1]);
	if (cJSON_GetObjectItemCaseSensitive(light, "material")) {
		if (rad || photometric)
			return fail(p, path, ".material", "give a material or what the light emits, not both");
		if (lookup_material(p, light, path, &material))
			return RD_ERR_INPUT;
		if (!(rd_v3_maxc(p->b.scene->materials[material].radiance) > 0))
			return fail(p, path, ".material", "does not emit (radiance 0)");
	} else {
		struct rd_material m;
		const cJSON *ts = cJSON_GetObjectItemCaseSensitive(light, "two_sided");
		char name[32];
		snprintf(name, sizeof(name), "lights[%d]", index);
		rd_material_init(&m, name, RD_MAT_EMITTER);
		m.two_sided = cJSON_IsTrue(ts);
		if (rad && photometric)
			return fail(p, path, ".radiance", "give radiance or radiance_nits or lumens, not two");
		if (photometric) {
			rd_vec3 col;
			int which;
			float a;
			if (light_color(p, light, path, &col) ||
			    light_amount(p, light, path, amounts, 2, &which, &a))
				return RD_ERR_INPUT;
			if (which == 1)
				a = (float)(a / (3.14159265358979323846 * area * (m.two_sided ? 2 : 1)));
			m.radiance = rd_v3_scale(col, a);
			m.space = p->space; /* light_color took col there */
			if (!(rd_v3_maxc(m.radiance) > 0) || !rd_v3_finite(m.radiance))
				return fail(p, path, which ? ".lumens" : ".radiance_nits",
					    "gives no finite radiance over this area");
		} else {
			snprintf(sub, sizeof(sub), "%s.radiance", path);
			if (!rad)
				return fail(p, path, "", "needs material, radiance, radiance_nits or lumens");
			if (get_vec3(p, rad, sub, &m.radiance))
				return RD_ERR_INPUT;
			if (!(rd_v3_maxc(m.radiance) > 0) || m.radiance.x < 0 || m.radiance.y < 0 ||
			    m.radiance.z < 0)
				return fail(p, sub, "", "must be >= 0 and not all 0");
			if (picker_space(p, light, path, &m.space))
				return RD_ERR_INPUT;
		}
		if (rd_scene_builder_add_material(&p->b, &m, &material, p->err))
			return p->err ? p->err->code : RD_ERR_NOMEM;
	}
	if (nv == 4)
		return rd_scene_builder_add_quad(&p->b, v, material, p->err);
	if (nv == 3)
		return rd_scene_builder_add_triangle(&p->b, v[0], v[1], v[2], material, p->err);
	for (int k = 0; k < RD_DISK_SIDES; k++) {
		enum rd_status st = rd_scene_builder_add_triangle(&p->b, centre, v[k], v[k + 1],
								  material, p->err);
		if (st)
			return st;
	}
	return RD_OK;
}

/* --- environment --- */

/* "environment": {"file", "scale", "rotation_deg"}, a lat-long map whose
 * path is relative to the scene file's directory, or {"radiance"}, a
 * constant (a 1x1 map, sampled uniformly). Either replaces "background". */
static enum rd_status parse_environment(struct parse *p, const cJSON *env)
{
	struct rd_scene *s = p->b.scene;
	const cJSON *file = cJSON_GetObjectItemCaseSensitive(env, "file");
	const cJSON *rad = cJSON_GetObjectItemCaseSensitive(env, "radiance");
	const cJSON *it;
	struct rd_error e = {RD_OK, ""};
	float scale = 1, rot_deg = 0;
	char full[4096];

	if (!cJSON_IsObject(env))
		return fail(p, "environment", "", "not an object");
	unknown_fields(p, env, "environment", keys_environment);
	if (file && rad)
		return fail(p, "environment", "", "give file or radiance, not both");
	if (!file && !rad)
		return fail(p, "environment", "", "needs file or radiance");
	if (!(s->env = rd_calloc(1, sizeof(*s->env))))
		return rd_error_set(p->err, RD_ERR_NOMEM, "%s: environment: out of memory", p->name);

	if (rad) {
		rd_vec3 l;
		if (get_vec3(p, rad, "environment.radiance", &l))
			return RD_ERR_INPUT;
		if (l.x < 0 || l.y < 0 || l.z < 0)
			return fail(p, "environment.radiance", "", "negative radiance");
		float px[4] = {l.x, l.y, l.z, 1};
		struct rd_texture t = {.width = 1, .height = 1, .rgbaf = px};
		if (rd_envmap_build(s->env, &t, 1, 0, &e))
			return rd_error_set(p->err, e.code, "%s: environment.radiance: %s", p->name, e.msg);
		s->background = l;
		return RD_OK;
	}

	if ((it = cJSON_GetObjectItemCaseSensitive(env, "scale"))) {
		if (get_number(p, it, "environment.scale", &scale))
			return RD_ERR_INPUT;
		if (!(scale >= 0))
			return fail(p, "environment.scale", "", "must be >= 0");
	}
	if ((it = cJSON_GetObjectItemCaseSensitive(env, "rotation_deg")) &&
	    get_number(p, it, "environment.rotation_deg", &rot_deg))
		return RD_ERR_INPUT;
	if (!cJSON_IsString(file) || !file->valuestring[0])
		return fail(p, "environment.file", "", "not a string");
	if (!p->dir)
		return fail(p, "environment.file", "",
			    "maps may only be named by a scene file (not by scene text sent in)");
	if (file->valuestring[0] == '/')
		snprintf(full, sizeof(full), "%s", file->valuestring);
	else if ((size_t)snprintf(full, sizeof(full), "%s/%s", p->dir, file->valuestring) >= sizeof(full))
		return fail(p, "environment.file", "", "path too long");
	if (strlen(full) >= sizeof(full) - 1)
		return fail(p, "environment.file", "", "path too long");
	if (rd_scene__inside(p->b.root, full) < 0)
		return rd_error_set(p->err, RD_ERR_INPUT, "%s: environment.file: %s: leaves the scene root",
				    p->name, file->valuestring);

	/* The texture loader only warns about a file it cannot use; here that
	 * is an error, with its reason */
	struct stat sb;
	errno = 0;
	if (stat(full, &sb) != 0 || !S_ISREG(sb.st_mode))
		return rd_error_set(p->err, RD_ERR_IO, "%s: environment.file: %s: cannot open: %s",
				    p->name, full, errno ? strerror(errno) : "not a regular file");
	size_t ntex = s->ntextures, nwarn = s->nwarnings;
	uint32_t index_plus_1;
	enum rd_status st;
	if ((st = rd_scene__load_texture(&p->b, full, RD_TEX_SRGB, 1.0f, &index_plus_1, p->err)))
		return st;
	if (!index_plus_1) {
		char why[256] = "cannot be read as an image";
		if (s->nwarnings > nwarn && s->nwarnings <= RD_SCENE_MAX_WARNINGS) {
			snprintf(why, sizeof(why), "%s", s->warnings[s->nwarnings - 1]);
			char *tail = strstr(why, ", ignored");
			if (tail && tail[strlen(", ignored")] == '\0')
				*tail = '\0';
		}
		return rd_error_set(p->err,
				    strstr(why, "cannot open") || strstr(why, "read error")
					    ? RD_ERR_IO
					    : RD_ERR_INPUT,
				    "%s: environment.file: %s", p->name, why);
	}
	struct rd_texture *t = &s->textures[index_plus_1 - 1];
	st = rd_envmap_build(s->env, t, scale, (float)(rot_deg * M_PI / 180.0), &e);
	/* The map keeps its own copy: drop the texture unless a material
	 * shares it (the loader had it already) */
	if (s->ntextures == ntex + 1 && index_plus_1 == s->ntextures) {
		rd_free(t->rgba8);
		rd_free(t->rgbaf);
		s->ntextures--;
	}
	if (st)
		return rd_error_set(p->err, e.code, "%s: environment.file: %s: %s", p->name, full,
				    e.msg);
	s->background = rd_v3(0, 0, 0);
	return RD_OK;
}

/* --- camera and settings --- */

/* Sets p->shift to the camera's origin when it is RD_SCENE_REBASE_DISTANCE
 * or more from the world origin along an axis, or RD_SCENE_REBASE_RATIO
 * times the camera-to-target distance or more, and records the shift in the
 * scene (world = stored + world_offset) with a warning. Nearer scenes are
 * stored as given. A malformed camera is left to parse_camera to report. */
static enum rd_status rebase(struct parse *p, const cJSON *cam)
{
	const cJSON *o = cJSON_IsObject(cam) ? cJSON_GetObjectItemCaseSensitive(cam, "origin") : NULL;
	const cJSON *t = cJSON_IsObject(cam) ? cJSON_GetObjectItemCaseSensitive(cam, "target") : NULL;
	double v[3], w[3], far = 0, view = 0;
	if (!cJSON_IsArray(o) || cJSON_GetArraySize(o) != 3 || !cJSON_IsArray(t) ||
	    cJSON_GetArraySize(t) != 3)
		return RD_OK;
	for (int i = 0; i < 3; i++) {
		const cJSON *c = cJSON_GetArrayItem(o, i), *d = cJSON_GetArrayItem(t, i);
		if (!cJSON_IsNumber(c) || !isfinite(c->valuedouble) || fabs(c->valuedouble) > 3.0e38 ||
		    !cJSON_IsNumber(d) || !isfinite(d->valuedouble) || fabs(d->valuedouble) > 3.0e38)
			return RD_OK;
		v[i] = c->valuedouble;
		w[i] = d->valuedouble - v[i];
		far = fmax(far, fabs(v[i]));
		view = fmax(view, fabs(w[i]));
	}
	/* far from the origin, or far compared with the distance the camera
	 * looks at (a 1e-4 m scene 10 m out) */
	if (far < fmin(RD_SCENE_REBASE_DISTANCE, RD_SCENE_REBASE_RATIO * view))
		return RD_OK;
	for (int i = 0; i < 3; i++)
		p->shift[i] = p->b.scene->world_offset[i] = v[i];
	rd_scene_builder_warn(&p->b, "the camera is %.3g m from the origin: the scene is stored "
			      "relative to it (world = stored + (%.17g, %.17g, %.17g))", far, v[0],
			      v[1], v[2]);
	return RD_OK;
}

static enum rd_status parse_camera(struct parse *p, const cJSON *cam)
{
	struct rd_camera *c = &p->b.scene->camera;
	const cJSON *type = cJSON_GetObjectItemCaseSensitive(cam, "type");
	float fov;

	if (!cJSON_IsObject(cam))
		return fail(p, "camera", "", "not an object");
	unknown_fields(p, cam, "camera", keys_camera);
	unknown_fields(p, cJSON_GetObjectItemCaseSensitive(cam, "exposure"), "camera.exposure",
		       keys_exposure);
	int thin = 0;
	if (type && (!cJSON_IsString(type) || (strcmp(type->valuestring, "pinhole") != 0 &&
						 !(thin = strcmp(type->valuestring, "thin_lens") == 0))))
		return fail(p, "camera.type", "", "unsupported (pinhole, thin_lens)");
	if (get_point(p, cJSON_GetObjectItemCaseSensitive(cam, "origin"), "camera.origin", &c->origin) ||
	    get_point(p, cJSON_GetObjectItemCaseSensitive(cam, "target"), "camera.target", &c->target))
		return RD_ERR_INPUT;
	if (cJSON_GetObjectItemCaseSensitive(cam, "up") &&
	    get_vec3(p, cJSON_GetObjectItemCaseSensitive(cam, "up"), "camera.up", &c->up))
		return RD_ERR_INPUT;
	if (get_number(p, cJSON_GetObjectItemCaseSensitive(cam, "vfov_deg"), "camera.vfov_deg", &fov))
		return RD_ERR_INPUT;
	if (!(fov > 0.001f && fov < 179.0f))
		return fail(p, "camera.vfov_deg", "", "must be in (0, 179)");
	c->vfov_deg = fov;
	rd_vec3 f = rd_v3_sub(c->target, c->origin);
	if (!(rd_v3_len(f) > 0))
		return fail(p, "camera.target", "", "equals camera.origin");
	if (!(rd_v3_len(rd_v3_cross(rd_v3_norm(f), rd_v3_norm(c->up))) > 1e-6f))
		return fail(p, "camera.up", "", "is parallel to the view direction");

	/* Near clip: a plane at this distance along the view direction */
	c->near_clip = 0;
	if (cJSON_GetObjectItemCaseSensitive(cam, "near_clip")) {
		if (get_number(p, cJSON_GetObjectItemCaseSensitive(cam, "near_clip"), "camera.near_clip",
			       &c->near_clip))
			return RD_ERR_INPUT;
		if (!(c->near_clip >= 0 && c->near_clip < 1e30f))
			return fail(p, "camera.near_clip", "", "must be in [0, 1e30)");
	}

	/* Thin lens: lens_radius in metres, or fstop with focal_length_mm */
	c->lens_radius = 0;
	c->focus_distance = rd_v3_len(f);
	if (thin) {
		const cJSON *it;
		float fstop, focal;
		if ((it = cJSON_GetObjectItemCaseSensitive(cam, "lens_radius"))) {
			if (get_number(p, it, "camera.lens_radius", &c->lens_radius))
				return RD_ERR_INPUT;
		} else {
			if (get_number(p, cJSON_GetObjectItemCaseSensitive(cam, "fstop"), "camera.fstop", &fstop) ||
			    get_number(p, cJSON_GetObjectItemCaseSensitive(cam, "focal_length_mm"),
				       "camera.focal_length_mm", &focal))
				return RD_ERR_INPUT;
			if (!(fstop > 0) || !(focal > 0))
				return fail(p, "camera.fstop", "", "fstop and focal_length_mm must be > 0");
			c->lens_radius = 0.5f * focal * 1e-3f / fstop;
		}
		if (!(c->lens_radius >= 0 && c->lens_radius < 1e3f))
			return fail(p, "camera.lens_radius", "", "must be in [0, 1000)");
		if ((it = cJSON_GetObjectItemCaseSensitive(cam, "focus_distance"))) {
			if (get_number(p, it, "camera.focus_distance", &c->focus_distance))
				return RD_ERR_INPUT;
			if (!(c->focus_distance > 0))
				return fail(p, "camera.focus_distance", "", "must be > 0");
		}
	}

	/* Exposure: ev100, or aperture (f-number), shutter_s and iso:
	 * EV100 = log2(N^2 / t) - log2(S / 100) */
	const cJSON *ex = cJSON_GetObjectItemCaseSensitive(cam, "exposure");
	c->has_ev100 = 0;
	if (ex) {
		const cJSON *ev = cJSON_GetObjectItemCaseSensitive(ex, "ev100");
		if (!cJSON_IsObject(ex))
			return fail(p, "camera.exposure", "", "not an object");
		if (ev) {
			if (get_number(p, ev, "camera.exposure.ev100", &c->ev100))
				return RD_ERR_INPUT;
			if (!(c->ev100 > -30 && c->ev100 < 40))
				return fail(p, "camera.exposure.ev100", "", "must be in (-30, 40)");
		} else {
			float n, t, iso;
			if (get_number(p, cJSON_GetObjectItemCaseSensitive(ex, "aperture"), "camera.exposure.aperture", &n) ||
			    get_number(p, cJSON_GetObjectItemCaseSensitive(ex, "shutter_s"), "camera.exposure.shutter_s", &t) ||
			    get_number(p, cJSON_GetObjectItemCaseSensitive(ex, "iso"), "camera.exposure.iso", &iso))
				return RD_ERR_INPUT;
			if (!(n > 0) || !(t > 0) || !(iso > 0))
				return fail(p, "camera.exposure", "", "aperture, shutter_s and iso must be > 0");
			c->ev100 = log2f(n * n / t) - log2f(iso / 100.0f);
		}
		c->has_ev100 = 1;
	}
	return RD_OK;
}

static enum rd_status parse_settings(struct parse *p, const cJSON *root)
{
	struct rd_scene *s = p->b.scene;
	const cJSON *sec;
	const char *names[2] = {"integrator_defaults", "render"};

	for (int k = 0; k < 2; k++) {
		char path[96];
		const cJSON *it;
		if (!(sec = cJSON_GetObjectItemCaseSensitive(root, names[k])))
			continue;
		if (!cJSON_IsObject(sec))
			return fail(p, names[k], "", "not an object");
		unknown_fields(p, sec, names[k], keys_settings);
		if ((it = cJSON_GetObjectItemCaseSensitive(sec, "max_bounces"))) {
			snprintf(path, sizeof(path), "%s.max_bounces", names[k]);
			if (get_int(p, it, path, -1, 100000, &s->max_bounces))
				return RD_ERR_INPUT;
		}
		if ((it = cJSON_GetObjectItemCaseSensitive(sec, "resolution"))) {
			snprintf(path, sizeof(path), "%s.resolution", names[k]);
			if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != 2)
				return fail(p, path, "", "not [width, height]");
			if (get_int(p, cJSON_GetArrayItem(it, 0), path, 1, RD_SCENE_MAX_RESOLUTION, &s->width) ||
			    get_int(p, cJSON_GetArrayItem(it, 1), path, 1, RD_SCENE_MAX_RESOLUTION, &s->height))
				return RD_ERR_INPUT;
		}
		if ((it = cJSON_GetObjectItemCaseSensitive(sec, "width"))) {
			snprintf(path, sizeof(path), "%s.width", names[k]);
			if (get_int(p, it, path, 1, RD_SCENE_MAX_RESOLUTION, &s->width))
				return RD_ERR_INPUT;
		}
		if ((it = cJSON_GetObjectItemCaseSensitive(sec, "height"))) {
			snprintf(path, sizeof(path), "%s.height", names[k]);
			if (get_int(p, it, path, 1, RD_SCENE_MAX_RESOLUTION, &s->height))
				return RD_ERR_INPUT;
		}
		if ((it = cJSON_GetObjectItemCaseSensitive(sec, "spp"))) {
			snprintf(path, sizeof(path), "%s.spp", names[k]);
			if (get_int(p, it, path, 1, 1 << 30, &s->spp))
				return RD_ERR_INPUT;
		}
	}
	return RD_OK;
}

/* The 1-based line of byte offset pos in text. */
static int line_of(const char *text, size_t len, size_t pos)
{
	int line = 1;
	for (size_t i = 0; i < pos && i < len; i++)
		line += text[i] == '\n';
	return line;
}

enum rd_status rd_scene_parse_json(const char *text, size_t len, const char *name,
				   struct rd_scene **out, struct rd_error *err)
{
	return rd_scene__parse_json_at(text, len, name, NULL, NULL, out, err);
}

enum rd_status rd_scene__parse_json_at(const char *text, size_t len, const char *name,
				       const char *dir, const char *file_root,
				       struct rd_scene **out, struct rd_error *err)
{
	struct parse p = {.name = name, .dir = dir, .err = err};
	const char *end = NULL;
	cJSON *root;
	const cJSON *it;
	enum rd_status st;

	*out = NULL;
	root = cJSON_ParseWithLengthOpts(text, len, &end, 0);
	if (!root) {
		size_t pos = end && end >= text ? (size_t)(end - text) : 0;
		return rd_error_set(err, RD_ERR_INPUT, "%s: line %d: malformed JSON", name,
				    line_of(text, len, pos));
	}
	if ((st = rd_scene_builder_init(&p.b, err)))
		goto out;
	p.b.root = file_root;
	st = RD_ERR_INPUT;
	if (!cJSON_IsObject(root)) {
		fail(&p, "(top level)", "", "not a JSON object");
		goto out;
	}
	if ((it = cJSON_GetObjectItemCaseSensitive(root, "name")) && cJSON_IsString(it))
		snprintf(p.b.scene->name, sizeof(p.b.scene->name), "%s", it->valuestring);
	else
		snprintf(p.b.scene->name, sizeof(p.b.scene->name), "%s", name);

	/* The rendering space first: every colour is taken into it */
	p.space = RD_SPACE_REC709;
	if ((it = cJSON_GetObjectItemCaseSensitive(root, "rendering_space")) &&
	    (!cJSON_IsString(it) || rd_color_space_parse(it->valuestring, &p.space) != 0 ||
	     p.space == RD_SPACE_AP0 || p.space == RD_SPACE_P3D65)) {
		st = fail(&p, "rendering_space", "", "unknown (rec709, acescg, rec2020)");
		goto out;
	}

	unknown_fields(&p, root, "", keys_root);
	/* Rebasing: a camera far from the world origin becomes the origin, so
	 * positions keep float precision where the image is made */
	if ((st = rebase(&p, cJSON_GetObjectItemCaseSensitive(root, "camera"))))
		goto out;

	/* Materials first: shapes and lights refer to them by name */
	it = cJSON_GetObjectItemCaseSensitive(root, "materials");
	if (it && !cJSON_IsObject(it)) {
		fail(&p, "materials", "", "not an object of named materials");
		goto out;
	}
	for (const cJSON *m = it ? it->child : NULL; m; m = m->next)
		if ((st = parse_material(&p, m)))
			goto out;

	it = cJSON_GetObjectItemCaseSensitive(root, "shapes");
	if (it && !cJSON_IsArray(it)) {
		st = fail(&p, "shapes", "", "not an array");
		goto out;
	}
	int i = 0;
	for (const cJSON *sh = it ? it->child : NULL; sh; sh = sh->next, i++) {
		size_t t0 = p.b.scene->ntriangles;
		char oname[64];
		const cJSON *nm = cJSON_IsObject(sh) ? cJSON_GetObjectItemCaseSensitive(sh, "name") : NULL;
		if ((st = parse_shape(&p, sh, i)))
			goto out;
		/* geometry edits address a shape by its name, else shapes[i] */
		if (cJSON_IsString(nm))
			snprintf(oname, sizeof(oname), "%.63s", nm->valuestring);
		else
			snprintf(oname, sizeof(oname), "shapes[%d]", i);
		if ((st = rd_scene_builder_add_object(&p.b, oname, t0, p.b.scene->ntriangles - t0, p.err)))
			goto out;
	}

	/* Models after the materials they may be given */
	it = cJSON_GetObjectItemCaseSensitive(root, "models");
	if (it && !cJSON_IsArray(it)) {
		st = fail(&p, "models", "", "not an array");
		goto out;
	}
	i = 0;
	for (const cJSON *m = it ? it->child : NULL; m; m = m->next, i++) {
		size_t t0 = p.b.scene->ntriangles;
		char oname[64];
		if ((st = parse_model(&p, m, i)))
			goto out;
		snprintf(oname, sizeof(oname), "models[%d]", i);
		if ((st = rd_scene_builder_add_object(&p.b, oname, t0, p.b.scene->ntriangles - t0, p.err)))
			goto out;
	}

	it = cJSON_GetObjectItemCaseSensitive(root, "lights");
	if (it && !cJSON_IsArray(it)) {
		st = fail(&p, "lights", "", "not an array");
		goto out;
	}
	i = 0;
	for (const cJSON *l = it ? it->child : NULL; l; l = l->next, i++) {
		size_t t0 = p.b.scene->ntriangles;
		char oname[64];
		if ((st = parse_light(&p, l, i)))
			goto out;
		/* a light that is geometry (quad, triangle) is an object too */
		const cJSON *nm = cJSON_IsObject(l) ? cJSON_GetObjectItemCaseSensitive(l, "name") : NULL;
		if (cJSON_IsString(nm))
			snprintf(oname, sizeof(oname), "%.63s", nm->valuestring);
		else
			snprintf(oname, sizeof(oname), "lights[%d]", i);
		if ((st = rd_scene_builder_add_object(&p.b, oname, t0, p.b.scene->ntriangles - t0, p.err)))
			goto out;
	}

	if (p.b.scene->ntriangles == 0) {
		st = fail(&p, "shapes", "", "the scene has no geometry");
		goto out;
	}
	if (!(it = cJSON_GetObjectItemCaseSensitive(root, "camera"))) {
		st = fail(&p, "camera", "", "missing");
		goto out;
	}
	if ((st = parse_camera(&p, it)))
		goto out;
	if ((it = cJSON_GetObjectItemCaseSensitive(root, "environment"))) {
		if (cJSON_GetObjectItemCaseSensitive(root, "background")) {
			st = fail(&p, "environment", "", "replaces background: give only one");
			goto out;
		}
		if ((st = parse_environment(&p, it)))
			goto out;
	} else if ((it = cJSON_GetObjectItemCaseSensitive(root, "background"))) {
		unknown_fields(&p, it, "background", keys_background);
		const cJSON *rad = cJSON_IsObject(it) ? cJSON_GetObjectItemCaseSensitive(it, "radiance") : it;
		if ((st = get_vec3(&p, rad, "background.radiance", &p.b.scene->background)))
			goto out;
		rd_vec3 bg = p.b.scene->background;
		if (bg.x < 0 || bg.y < 0 || bg.z < 0) {
			st = fail(&p, "background.radiance", "", "negative radiance");
			goto out;
		}
	}
	if ((st = parse_settings(&p, root)))
		goto out;
	if (p.nunknown)
		rd_scene_builder_warn(&p.b, "%s: %zu unknown field%s ignored: %s", p.name, p.nunknown,
				      p.nunknown > 1 ? "s" : "", p.unknown);

	/* Colours into the rendering space: every material from its picker
	 * space (model materials are rec709), the background and the map */
	struct rd_scene *sc = p.b.scene;
	sc->space = p.space;
	for (size_t k = 0; k < sc->nmaterials; k++) {
		struct rd_material *mt = &sc->materials[k];
		rd_vec3 a = to_space(&p, mt->space, mt->albedo);
		/* an albedo above 1 (given, or out of the rendering space's
		 * gamut) is clamped; beyond rounding it is a repair to report */
		if (a.x > 1.0001f || a.y > 1.0001f || a.z > 1.0001f) {
			sc->albedo_clamped++;
			rd_scene_builder_warn(&p.b, "materials.%.64s: albedo (%g, %g, %g) in the rendering "
					      "space has a channel above 1: clamped to 1", mt->name,
					      (double)a.x, (double)a.y, (double)a.z);
		}
		mt->albedo = rd_v3(fminf(a.x, 1), fminf(a.y, 1), fminf(a.z, 1));
		mt->radiance = to_space(&p, mt->space, mt->radiance);
		mt->space = p.space;
	}
	sc->background = to_space(&p, RD_SPACE_REC709, sc->background);
	if (p.space != RD_SPACE_REC709) {
		rd_color_matrix_space(RD_SPACE_REC709, p.space, sc->tex_to_space);
		sc->tex_convert = 1;
		if (sc->env && sc->env->rgb)
			for (size_t k = 0; k < (size_t)sc->env->width * (size_t)sc->env->height; k++) {
				float *c = sc->env->rgb + 3 * k;
				rd_vec3 v = to_space(&p, RD_SPACE_REC709, rd_v3(c[0], c[1], c[2]));
				c[0] = v.x; c[1] = v.y; c[2] = v.z;
			}
	}
	st = rd_scene_builder_finish(&p.b, out, err);
out:
	rd_scene_builder_release(&p.b);
	cJSON_Delete(root);
	return st;
}

static enum rd_status read_file(const char *root, const char *path, char **text, size_t *len,
				struct rd_error *err)
{
	FILE *f = rd_scene__fopen_inside(root, path);
	long size;
	char *buf;

	if (!f && errno == EACCES && root)
		return rd_error_set(err, RD_ERR_INPUT, "%s: leaves the scene root", path);
	if (!f)
		return rd_error_set(err, RD_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
	if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
		fclose(f);
		return rd_error_set(err, RD_ERR_IO, "%s: cannot read (not a regular file?)", path);
	}
	if ((unsigned long)size > RD_SCENE_MAX_FILE_BYTES) {
		fclose(f);
		return rd_error_set(err, RD_ERR_INPUT, "%s: larger than %u MiB", path,
				    RD_SCENE_MAX_FILE_BYTES >> 20);
	}
	buf = rd_malloc((size_t)size + 1);
	if (!buf) {
		fclose(f);
		return rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", path);
	}
	if (fread(buf, 1, (size_t)size, f) != (size_t)size) {
		fclose(f);
		rd_free(buf);
		return rd_error_set(err, RD_ERR_IO, "%s: read error", path);
	}
	fclose(f);
	buf[size] = '\0';
	*text = buf;
	*len = (size_t)size;
	return RD_OK;
}

enum rd_status rd_scene_load_json_file(const char *path, const char *root,
				       struct rd_scene **out, struct rd_error *err)
{
	char *text = NULL;
	size_t len = 0;
	enum rd_status st;

	char dir[4096];
	const char *slash = strrchr(path, '/');

	*out = NULL;
	if (!slash)
		snprintf(dir, sizeof(dir), ".");
	else if (slash == path)
		snprintf(dir, sizeof(dir), "/");
	else if ((size_t)(slash - path) < sizeof(dir))
		snprintf(dir, sizeof(dir), "%.*s", (int)(slash - path), path);
	else
		return rd_error_set(err, RD_ERR_INPUT, "%s: path too long", path);
	if ((st = read_file(root, path, &text, &len, err)))
		return st;
	st = rd_scene__parse_json_at(text, len, path, dir, root, out, err);
	rd_free(text);
	return st;
}

/* --- glTF JSON (model.c's extras) --- */

/* The JSON of a .glb (its first chunk) or the text of a .gltf */
static const char *gltf_json(const unsigned char *b, size_t n, size_t *len)
{
	uint32_t h[5];
	if (n >= 20 && memcmp(b, "glTF", 4) == 0) {
		memcpy(h, b, sizeof(h));
		/* the first chunk, JSON ("JSON" little-endian), inside the file */
		if (h[4] != 0x4E4F534Au || h[3] > n - 20)
			return NULL;
		*len = h[3];
		return (const char *)b + 20;
	}
	*len = n;
	return (const char *)b;
}

static void gltf_names(const cJSON *arr, char (*out)[64], int *count)
{
	const cJSON *it;
	*count = 0;
	cJSON_ArrayForEach(it, arr) {
		if (*count >= RD_GLTF_MAX_EXT)
			break;
		if (cJSON_IsString(it))
			snprintf(out[(*count)++], 64, "%s", it->valuestring);
	}
}

int rd_scene__gltf_info(const unsigned char *bytes, size_t n, struct rd_gltf_info *out)
{
	size_t len = 0;
	memset(out, 0, sizeof(*out));
	if (bytes && n >= 12 && memcmp(bytes, "glTF", 4) == 0) {
		uint32_t total;
		memcpy(&total, bytes + 8, 4);
		out->glb_length = total;
	}
	const char *text = bytes ? gltf_json(bytes, n, &len) : NULL;
	cJSON *root = text ? cJSON_ParseWithLength(text, len) : NULL;
	if (!root)
		return -1;
	gltf_names(cJSON_GetObjectItemCaseSensitive(root, "extensionsUsed"), out->used, &out->nused);
	gltf_names(cJSON_GetObjectItemCaseSensitive(root, "extensionsRequired"), out->required,
		   &out->nrequired);
	const cJSON *buf;
	cJSON_ArrayForEach(buf, cJSON_GetObjectItemCaseSensitive(root, "buffers")) {
		const cJSON *uri = cJSON_GetObjectItemCaseSensitive(buf, "uri");
		const cJSON *bl = cJSON_GetObjectItemCaseSensitive(buf, "byteLength");
		if (out->nbuffers >= RD_GLTF_MAX_EXT)
			break;
		if (!cJSON_IsString(uri) || strncmp(uri->valuestring, "data:", 5) == 0 ||
		    !cJSON_IsNumber(bl) || !(bl->valuedouble >= 0 && bl->valuedouble < 1e18) ||
		    strlen(uri->valuestring) >= sizeof(out->buffer_uri[0]))
			continue;
		snprintf(out->buffer_uri[out->nbuffers], sizeof(out->buffer_uri[0]), "%s",
			 uri->valuestring);
		out->buffer_length[out->nbuffers++] = (unsigned long long)bl->valuedouble;
	}
	const cJSON *mats = cJSON_GetObjectItemCaseSensitive(root, "materials");
	int nm = cJSON_IsArray(mats) ? cJSON_GetArraySize(mats) : 0;
	int rc = 0;
	if (nm > 0) {
		out->emissive_strength = rd_malloc((size_t)nm * sizeof(float));
		out->name = rd_calloc((size_t)nm, sizeof(*out->name));
		if (!out->emissive_strength || !out->name) {
			rd_scene__gltf_info_release(out);
			rc = -1;
		} else {
			out->nmaterials = (size_t)nm;
			for (int i = 0; i < nm; i++) {
				const cJSON *m = cJSON_GetArrayItem(mats, i);
				const cJSON *nmj = cJSON_GetObjectItemCaseSensitive(m, "name");
				const cJSON *ext = cJSON_GetObjectItemCaseSensitive(m, "extensions");
				const cJSON *es = cJSON_GetObjectItemCaseSensitive(
				    cJSON_GetObjectItemCaseSensitive(ext, "KHR_materials_emissive_strength"),
				    "emissiveStrength");
				out->emissive_strength[i] = 1.0f;
				/* the extension's default is 1; it must be >= 0 */
				if (cJSON_IsNumber(es) && es->valuedouble >= 0 && es->valuedouble < 3e38)
					out->emissive_strength[i] = (float)es->valuedouble;
				if (cJSON_IsString(nmj))
					snprintf(out->name[i], sizeof(out->name[i]), "%s", nmj->valuestring);
			}
		}
	}
	cJSON_Delete(root);
	return rc;
}

void rd_scene__gltf_info_release(struct rd_gltf_info *info)
{
	rd_free(info->emissive_strength);
	rd_free(info->name);
	memset(info, 0, sizeof(*info));
}

