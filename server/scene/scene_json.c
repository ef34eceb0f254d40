/* The JSON scene format (protocol/scene-format.md) parsed with cJSON into a
 * scene. Every error names the file and the field (or line, for syntax).
 * scene/ */
#include <cjson/cJSON.h>
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "core/mem.h"
#include "scene.h"
#include "scene_int.h"

struct parse {
	const char *name; /* file name for messages */
	struct rd_scene_builder b;
	struct rd_error *err;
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

/* --- materials --- */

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
	if (!cJSON_IsString(type))
		return fail(p, path, ".type", "missing or not a string");
	if (strcmp(type->valuestring, "lambert") == 0) {
		mat.type = RD_MAT_LAMBERT;
	} else if (strcmp(type->valuestring, "emitter") == 0) {
		mat.type = RD_MAT_EMITTER;
		mat.albedo = rd_v3(0, 0, 0);
	} else {
		char what[120];
		snprintf(what, sizeof(what), "unknown material type \"%.60s\" (lambert, emitter)",
			 type->valuestring);
		return fail(p, path, ".type", what);
	}

	char sub[200];
	if ((it = cJSON_GetObjectItemCaseSensitive(m, "albedo"))) {
		snprintf(sub, sizeof(sub), "%s.albedo", path);
		if (get_vec3(p, it, sub, &mat.albedo))
			return RD_ERR_INPUT;
		if (mat.albedo.x < 0 || mat.albedo.y < 0 || mat.albedo.z < 0 ||
		    mat.albedo.x > 1 || mat.albedo.y > 1 || mat.albedo.z > 1)
			return fail(p, sub, "", "each channel must be in [0, 1]");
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
		if (get_vec3(p, cJSON_GetArrayItem(poly, k), sub, &v[k]))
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

/* A light entry: a quad or triangle emitter with its material (or an inline
 * radiance). Zero-area lights are an error. */
static enum rd_status parse_light(struct parse *p, const cJSON *light, int index)
{
	char path[64], sub[200];
	const cJSON *type = cJSON_GetObjectItemCaseSensitive(light, "type");
	uint32_t material;
	rd_vec3 v[4];
	int nv;

	snprintf(path, sizeof(path), "lights[%d]", index);
	if (!cJSON_IsObject(light))
		return fail(p, path, "", "not an object");
	if (!cJSON_IsString(type))
		return fail(p, path, ".type", "missing or not a string");
	if (strcmp(type->valuestring, "quad") == 0)
		nv = 4;
	else if (strcmp(type->valuestring, "triangle") == 0)
		nv = 3;
	else
		return fail(p, path, ".type", "unknown light type (quad, triangle)");
	if (cJSON_GetObjectItemCaseSensitive(light, "material")) {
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
		snprintf(sub, sizeof(sub), "%s.radiance", path);
		if (get_vec3(p, cJSON_GetObjectItemCaseSensitive(light, "radiance"), sub,
			     &m.radiance))
			return RD_ERR_INPUT;
		if (!(rd_v3_maxc(m.radiance) > 0) || m.radiance.x < 0 || m.radiance.y < 0 ||
		    m.radiance.z < 0)
			return fail(p, sub, "", "must be >= 0 and not all 0");
		m.two_sided = cJSON_IsTrue(ts);
		if (rd_scene_builder_add_material(&p->b, &m, &material, p->err))
			return p->err ? p->err->code : RD_ERR_NOMEM;
	}
	snprintf(sub, sizeof(sub), "%s.%s", path, nv == 4 ? "quad" : "triangle");
	if (parse_polygon(p, cJSON_GetObjectItemCaseSensitive(light, nv == 4 ? "quad" : "triangle"),
			  nv, sub, v))
		return RD_ERR_INPUT;
	rd_vec3 c = rd_v3_cross(rd_v3_sub(v[1], v[0]), rd_v3_sub(v[2], v[0]));
	float area = 0.5f * rd_v3_len(c);
	if (nv == 4)
		area += 0.5f * rd_v3_len(rd_v3_cross(rd_v3_sub(v[2], v[0]), rd_v3_sub(v[3], v[0])));
	if (!(area > 1e-12f))
		return fail(p, sub, "", "zero-area light");
	if (nv == 4)
		return rd_scene_builder_add_quad(&p->b, v, material, p->err);
	return rd_scene_builder_add_triangle(&p->b, v[0], v[1], v[2], material, p->err);
}

/* --- camera and settings --- */

static enum rd_status parse_camera(struct parse *p, const cJSON *cam)
{
	struct rd_camera *c = &p->b.scene->camera;
	const cJSON *type = cJSON_GetObjectItemCaseSensitive(cam, "type");
	float fov;

	if (!cJSON_IsObject(cam))
		return fail(p, "camera", "", "not an object");
	if (type && (!cJSON_IsString(type) || strcmp(type->valuestring, "pinhole") != 0))
		return fail(p, "camera.type", "", "unsupported (pinhole)");
	if (get_vec3(p, cJSON_GetObjectItemCaseSensitive(cam, "origin"), "camera.origin", &c->origin) ||
	    get_vec3(p, cJSON_GetObjectItemCaseSensitive(cam, "target"), "camera.target", &c->target))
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
	struct parse p = {.name = name, .err = err};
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
	st = RD_ERR_INPUT;
	if (!cJSON_IsObject(root)) {
		fail(&p, "(top level)", "", "not a JSON object");
		goto out;
	}
	if ((it = cJSON_GetObjectItemCaseSensitive(root, "name")) && cJSON_IsString(it))
		snprintf(p.b.scene->name, sizeof(p.b.scene->name), "%s", it->valuestring);
	else
		snprintf(p.b.scene->name, sizeof(p.b.scene->name), "%s", name);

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
	for (const cJSON *sh = it ? it->child : NULL; sh; sh = sh->next, i++)
		if ((st = parse_shape(&p, sh, i)))
			goto out;

	it = cJSON_GetObjectItemCaseSensitive(root, "lights");
	if (it && !cJSON_IsArray(it)) {
		st = fail(&p, "lights", "", "not an array");
		goto out;
	}
	i = 0;
	for (const cJSON *l = it ? it->child : NULL; l; l = l->next, i++)
		if ((st = parse_light(&p, l, i)))
			goto out;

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
	if ((it = cJSON_GetObjectItemCaseSensitive(root, "background"))) {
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
	st = rd_scene_builder_finish(&p.b, out, err);
out:
	rd_scene_builder_release(&p.b);
	cJSON_Delete(root);
	return st;
}

static enum rd_status read_file(const char *path, char **text, size_t *len, struct rd_error *err)
{
	FILE *f = fopen(path, "rb");
	long size;
	char *buf;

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

enum rd_status rd_scene_load_json_file(const char *path, struct rd_scene **out,
				       struct rd_error *err)
{
	char *text = NULL;
	size_t len = 0;
	enum rd_status st;

	*out = NULL;
	if ((st = read_file(path, &text, &len, err)))
		return st;
	st = rd_scene_parse_json(text, len, path, out, err);
	rd_free(text);
	return st;
}
