/* The scene description every stage reads: triangles with per-triangle
 * material and light ids, materials, area lights, camera and render defaults,
 * all in the rendering space (linear Rec.709 for now) and in nits.
 * scene/ — built by the loaders, read-only once built. */
#ifndef RD_SCENE_H
#define RD_SCENE_H

#include <stddef.h>
#include <stdint.h>

#include "core/err.h"
#include "core/vec.h"

/* Caps on input-driven sizes. */
#define RD_SCENE_MAX_FILE_BYTES (512u << 20)
#define RD_SCENE_MAX_TRIANGLES (64u << 20)
#define RD_SCENE_MAX_MATERIALS 65536
#define RD_SCENE_MAX_RESOLUTION 16384

enum rd_material_type { RD_MAT_LAMBERT = 1, RD_MAT_EMITTER };

struct rd_material {
	char name[64];
	enum rd_material_type type;
	rd_vec3 albedo;   /* Lambert reflectance, each channel in [0, 1] */
	rd_vec3 radiance; /* emitted radiance in nits; zero: not an emitter */
	int two_sided;    /* emits on both sides (reflection is always two-sided) */
};

enum rd_light_kind { RD_LIGHT_RECT = 1, RD_LIGHT_TRIANGLE };

/* An area emitter. RECT: p + s*e1 + t*e2 (s, t in [0,1], e1 ⟂ e2), made of two
 * scene triangles. TRIANGLE: p, p + e1, p + e2. n is the unit normal of the
 * emitting side (for a two-sided light, of the side the vertex order gives). */
struct rd_light {
	enum rd_light_kind kind;
	rd_vec3 p, e1, e2, n;
	rd_vec3 c; /* centre (rect) or centroid (triangle) */
	float area;
	rd_vec3 radiance;
	int two_sided;
	float power; /* luminous power proxy: area * luminance * pi * sides */
};

struct rd_camera {
	rd_vec3 origin, target, up;
	float vfov_deg;
};

struct rd_scene {
	char name[128];

	/* Geometry: vertex positions (x, y, z), triangles (3 indices each) */
	size_t nvertices, ntriangles;
	float *positions;
	uint32_t *indices;
	uint32_t *tri_material; /* material index per triangle */
	int32_t *tri_light;     /* light index per triangle, -1 if not emitting */
	rd_vec3 *tri_normal;    /* unit (v1 - v0) x (v2 - v0) per triangle */

	size_t nmaterials;
	struct rd_material *materials;

	size_t nlights;
	struct rd_light *lights;
	float *light_cdf; /* nlights + 1 entries, power-proportional, [0] = 0, [n] = 1 */

	struct rd_camera camera;
	rd_vec3 background; /* radiance of rays that leave the scene */

	/* Render defaults the scene file asks for (0 / -2: not given) */
	int width, height;
	int max_bounces; /* -1 unbounded; RD_SCENE_UNSET when not given */
	int spp;
};

#define RD_SCENE_UNSET (-1000)

/* Loads a scene: "builtin:NAME" or a path to a JSON scene file. On failure
 * *out is NULL and err names the file and the field or line (RD_ERR_INPUT /
 * RD_ERR_IO). The caller owns *out (rd_scene_destroy). */
enum rd_status rd_scene_load(const char *spec, struct rd_scene **out, struct rd_error *err);

/* Parses a JSON scene held in memory; name is used in messages. */
enum rd_status rd_scene_parse_json(const char *text, size_t len, const char *name,
				   struct rd_scene **out, struct rd_error *err);

/* The names rd_scene_load accepts after "builtin:", NULL-terminated. */
extern const char *const rd_scene_builtin_names[];

void rd_scene_destroy(struct rd_scene *scene);

/* Picks a light proportionally to power with u in [0,1); returns its index
 * and sets *pdf to its selection probability. Requires nlights > 0. */
size_t rd_scene_pick_light(const struct rd_scene *scene, float u, float *pdf);
/* Selection probability of light index i. */
float rd_scene_light_pick_pdf(const struct rd_scene *scene, size_t i);

/* --- building (used by the loaders) --- */

/* A scene being built: growable arrays. */
struct rd_scene_builder {
	struct rd_scene *scene;
	size_t cap_triangles, cap_materials; /* vertices: 3 per triangle */
	uint8_t *tri_quad; /* 1, 2: first, second triangle of a quad; 0: lone */
};

enum rd_status rd_scene_builder_init(struct rd_scene_builder *b, struct rd_error *err);
/* Adds a material and returns its index in *index. */
enum rd_status rd_scene_builder_add_material(struct rd_scene_builder *b,
					     const struct rd_material *m,
					     uint32_t *index, struct rd_error *err);
/* Finds a material by name; returns -1 if absent. */
long rd_scene_builder_find_material(const struct rd_scene_builder *b, const char *name);
/* Adds a triangle (copies its three vertices). light = -1 when not a light. */
enum rd_status rd_scene_builder_add_triangle(struct rd_scene_builder *b, rd_vec3 v0,
					     rd_vec3 v1, rd_vec3 v2, uint32_t material,
					     struct rd_error *err);
/* Adds a quad as two triangles (v0,v1,v2), (v0,v2,v3). */
enum rd_status rd_scene_builder_add_quad(struct rd_scene_builder *b, const rd_vec3 v[4],
					 uint32_t material, struct rd_error *err);
/* Validates, builds the light list from emitting triangles and hands the
 * scene over in *out (the builder is left empty). */
enum rd_status rd_scene_builder_finish(struct rd_scene_builder *b, struct rd_scene **out,
				       struct rd_error *err);
/* Frees whatever the builder holds. */
void rd_scene_builder_release(struct rd_scene_builder *b);

#endif
