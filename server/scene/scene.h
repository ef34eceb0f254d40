/* The scene description every stage reads: triangles with per-triangle
 * material and light ids, materials, area lights, camera and render defaults,
 * all in the rendering space (linear Rec.709 for now) and in nits.
 * scene/ — built by the loaders, read-only once built. */
#ifndef RD_SCENE_H
#define RD_SCENE_H

#include <stddef.h>
#include <stdint.h>

#include "core/colorspace.h"
#include "core/err.h"
#include "core/vec.h"

/* Caps on input-driven sizes. */
#define RD_SCENE_MAX_FILE_BYTES (512u << 20)
#define RD_SCENE_MAX_TRIANGLES (64u << 20)
#define RD_SCENE_MAX_MATERIALS 65536
#define RD_SCENE_MAX_RESOLUTION 16384
#define RD_SCENE_MAX_WARNINGS 64

enum rd_material_type {
	RD_MAT_LAMBERT = 1,
	RD_MAT_EMITTER,    /* black (albedo 0 by default) and emitting */
	RD_MAT_CONDUCTOR,  /* GGX metal: albedo is F0, or eta/k when eta.x > 0 */
	RD_MAT_DIELECTRIC, /* glass: smooth or rough, ior, tint */
	RD_MAT_PLASTIC,    /* Lambert base under a GGX dielectric coat */
	RD_MAT_PBR         /* glTF metal/rough: metallic blends conductor and plastic */
};

enum rd_alpha_mode { RD_ALPHA_OPAQUE = 0, RD_ALPHA_MASK, RD_ALPHA_BLEND };

/* Texture references are index + 1 into scene->textures; 0 means none, so
 * a zeroed material has no textures. */
struct rd_material {
	char name[64];
	enum rd_material_type type;
	rd_vec3 albedo;   /* reflectance (base colour), each channel in [0, 1] */
	rd_vec3 radiance; /* emitted radiance in nits; zero: not an emitter */
	int two_sided;    /* emits on both sides (reflection is always two-sided) */

	float roughness;    /* perceptual roughness in [0, 1] (GGX alpha = r^2) */
	float metallic;     /* RD_MAT_PBR: 0 dielectric .. 1 metal */
	float ior;          /* dielectric / coat index of refraction (default 1.5) */
	float transmission; /* RD_MAT_PBR: 0 opaque .. 1 transmissive (glass) */
	rd_vec3 eta, k;     /* conductor complex IOR per channel (eta.x = 0: unused) */
	enum rd_alpha_mode alpha_mode;
	float alpha;        /* base alpha (opacity) */
	float alpha_cutoff; /* RD_ALPHA_MASK: cut out below this */
	float normal_scale;

	uint32_t tex_base;     /* sRGB RGBA: base colour and alpha */
	uint32_t tex_mr;       /* linear: G roughness, B metallic (glTF) */
	uint32_t tex_normal;   /* linear: tangent-space normal map */
	uint32_t tex_emissive; /* sRGB: emission colour, times radiance */
	uint32_t tex_occlusion;/* linear R: ambient occlusion (not used to shade) */
	uint32_t tex_alpha;    /* linear R: opacity times alpha (an OBJ map_d) */

	/* the space albedo and radiance are in: the picker space while a
	 * loader builds, the scene's rendering space once it is finished */
	enum rd_color_space space;
};

/* An image a material samples. 8-bit textures keep their bytes (RGBA8) with
 * a flag for the sRGB curve; HDR images (environment maps) are RGBA float. */
#define RD_TEX_MAX_LEVELS 16 /* a 16384 side has 15 halvings */
struct rd_texture {
	char name[256];
	int width, height;
	int srgb;
	unsigned char *rgba8; /* 4 per pixel, or NULL; level 0 then its mips */
	float *rgbaf;         /* 4 per pixel, or NULL (one level) */
	/* mip levels of rgba8 (2x2 box filter, in linear light for sRGB
	 * textures): level k is level_w[k] x level_h[k] at rgba8 +
	 * level_off[k]; nlevels 1 for float images */
	int nlevels;
	int level_w[RD_TEX_MAX_LEVELS], level_h[RD_TEX_MAX_LEVELS];
	size_t level_off[RD_TEX_MAX_LEVELS];
};

/* The sRGB decoding curve (IEC 61966-2-1) of each 8-bit code: the one
 * table the texture sampler and the mip builder read (scene/texture.c) */
extern const float rd_texture_srgb_decode[256];

/* A named range of triangles. */
struct rd_object {
	char name[64];
	uint32_t first, count;
};

/* Per-triangle flags: which vertex attributes the triangle's vertices carry. */
enum { RD_TRI_NORMALS = 1u << 0, RD_TRI_UVS = 1u << 1, RD_TRI_TANGENTS = 1u << 2,
       RD_TRI_ALPHA = 1u << 3 /* tri_shade only: its material is cut out or blended */ };

/* A triangle as the shading kernels read it: a hit costs one cache miss
 * here instead of one in each per-triangle array. */
struct rd_tri_shade {
	rd_vec3 n;          /* unit geometric normal */
	uint32_t material;
	uint32_t idx[3];    /* vertex indices */
	float uv[6];        /* texture coordinates of the three vertices (0 without) */
	float uv_scale;     /* tri_uv_scale */
	int32_t light;      /* tri_light */
	uint8_t flags;      /* RD_TRI_* */
	uint8_t pad[3];
};
_Static_assert(sizeof(struct rd_tri_shade) == 64, "one cache line a triangle");

enum rd_light_kind {
	RD_LIGHT_RECT = 1, /* area lights made of scene triangles */
	RD_LIGHT_TRIANGLE,
	RD_LIGHT_POINT,    /* analytic lights, not geometry */
	RD_LIGHT_SPOT,
	RD_LIGHT_SPHERE,
	RD_LIGHT_SUN,
	RD_LIGHT_ENV       /* the scene's environment map (scene->env) */
};

/* A rectangle light's frame, which does not depend on the shading point,
 * for the solid-angle sampler (render/sphrect.c): in double, the unit axes
 * along e1, along e2 (made exactly perpendicular to e1) and along e1 x e2,
 * and the sides' lengths, all times 2^-k with k chosen so the longer side
 * is in [0.5, 1) (exact, and it keeps the sampler's degree-8 products in
 * range for any float light). ok = 0 where e1 or e2 is zero or not finite,
 * or they are more than 1e-3 off perpendicular: area sampling. e1 and e2
 * are the edges it was made from, so a reader can tell a stale frame. */
struct rd_light_frame {
	double x[3], y[3], z[3];
	double ax, ay; /* |e1|, |e2| times 2^-k */
	double side;   /* max(ax, ay) */
	rd_vec3 e1, e2;
	int ok;
};

/* Fills *f from the edges of a rectangle light; the same e1, e2 always give
 * the same bits. Pure; any thread. */
void rd_scene_light_frame_init(struct rd_light_frame *f, rd_vec3 e1, rd_vec3 e2);

/* A light, in nits (luminance) and candela.
 * RECT: p + s*e1 + t*e2 (s, t in [0,1], e1 ⟂ e2), made of two scene
 * triangles. TRIANGLE: p, p + e1, p + e2. For both, n is the unit normal of
 * the emitting side (for a two-sided light, of the side the vertex order
 * gives) and radiance is in nits.
 * POINT: at p, radiance holds the intensity in candela (RGB whose luminance
 * is the cd value). SPOT: also n, the unit axis, and the cone: full
 * intensity inside the half angle whose 1 - cos is omc_inner, none
 * outside omc_outer's, smooth in between (1 - cos kept exactly, not the
 * cosine: a 0.1 degree cone is a few float ulps below 1 in cosine;
 * rd_light_set_cone sets both).
 * SPHERE: centre p, radius; radiance in nits (sampled by next-event
 * estimation only: it is not geometry, so rays do not hit it).
 * SUN: n is the unit direction towards the sun, sun_omc 1 - the cosine of
 * its angular radius (kept exactly), radiance in
 * nits (illuminance / (pi sin^2)); rays that
 * leave the scene inside its cone see it. */
struct rd_light {
	enum rd_light_kind kind;
	rd_vec3 p, e1, e2, n;
	rd_vec3 c; /* centre (rect) or centroid (triangle) */
	float area;
	rd_vec3 radiance;
	int two_sided;
	float radius;
	float sun_omc; /* SUN: 1 - cos of the angular radius, without cancellation */
	float omc_outer, omc_inner; /* SPOT: 1 - cos of the cone's edges, likewise */
	float power; /* luminous power proxy for light selection */
	uint32_t tri; /* TRIANGLE / RECT: the (first) triangle it was made from */
	int textured; /* TRIANGLE: its material has an emission texture */
	/* RECT: rd_scene_light_frame_init(e1, e2), filled by the scene's
	 * build; an edit of e1 or e2 that does not refill it leaves it stale,
	 * which render/light.c detects (frame.e1, e2) and then recomputes */
	struct rd_light_frame frame;
};

/* A pinhole (lens_radius 0) or thin-lens camera, and its exposure:
 * ev100 (when has_ev100) gives the display scale 1 / (1.2 * 2^ev100), the
 * usual physical-camera convention (saturation-based, ISO 100, q = 0.65). */
struct rd_camera {
	rd_vec3 origin, target, up;
	float vfov_deg;
	float lens_radius;    /* metres; 0: pinhole */
	float focus_distance; /* metres along the view direction */
	float near_clip;      /* metres along the view direction: nothing nearer is seen; 0: none */
	int has_ev100;
	float ev100;
};

/* The exposure scale of a camera: 1 / (1.2 * 2^ev100), or 1 without an
 * EV. */
float rd_camera_exposure_scale(const struct rd_camera *c);

/* The EV100 an incident-light meter reads for an illuminance in lux:
 * log2(E * 100 / C) with the flat-receptor calibration constant C = 250
 * (ISO 2720:1974); with it a grey card of any illuminance exposes alike. */
float rd_ev100_from_illuminance(float lux);

struct rd_scene {
	char name[128];

	/* Geometry: vertex positions (x, y, z), triangles (3 indices each);
	 * normals (3), uvs (2) and tangents (x, y, z, sign) per vertex are NULL
	 * until a mesh brings them, then sized like positions */
	size_t nvertices, ntriangles;
	float *positions;
	float *normals, *uvs, *tangents;
	uint32_t *indices;
	uint8_t *tri_flags; /* RD_TRI_* */
	uint32_t *tri_material; /* material index per triangle */
	int32_t *tri_light;     /* light index per triangle, -1 if not emitting */
	rd_vec3 *tri_normal;    /* unit (v1 - v0) x (v2 - v0) per triangle */
	/* sqrt(uv area / world area) per triangle: texture-space units per
	 * metre, for mip selection from a ray cone's width; 0 without uvs */
	float *tri_uv_scale;
	/* what shading reads of a triangle, one cache line each (built by
	 * rd_scene_builder_finish from the arrays above; 64-byte aligned) */
	struct rd_tri_shade *tri_shade;
	int has_alpha; /* some triangle has RD_TRI_ALPHA: shadow rays filter hits */

	size_t nmaterials;
	struct rd_material *materials;

	size_t ntextures;
	struct rd_texture *textures;

	/* named triangle ranges (JSON shapes, models, geometry lights) that
	 * geometry edits address; each owns its vertices */
	size_t nobjects;
	struct rd_object *objects;

	size_t nlights;
	struct rd_light *lights;
	size_t nsuns;
	uint32_t sun_index[8]; /* the RD_LIGHT_SUN lights (at most 8) */
	int32_t env_light;     /* the RD_LIGHT_ENV entry, -1 if none */
	rd_vec3 bounds_min, bounds_max; /* of the geometry */
	float *light_cdf; /* nlights + 1 entries, power-proportional, [0] = 0, [n] = 1 */

	/* Warnings the loaders gave (what was ignored or repaired): the first
	 * min(nwarnings, RD_SCENE_MAX_WARNINGS) entries; the last kept entry
	 * counts the rest when there were more */
	size_t nwarnings;
	char (*warnings)[256];

	struct rd_camera camera;
	rd_vec3 background; /* radiance of rays that leave the scene */

	/* The rendering space every colour is in (default rec709); textures
	 * hold sRGB-primaries values and are taken into it by tex_to_space */
	enum rd_color_space space;
	int tex_convert;
	float tex_to_space[3][3];

	/* Render defaults the scene file asks for (0 / -2: not given) */
	int width, height;
	int max_bounces; /* -1 unbounded; RD_SCENE_UNSET when not given */
	int spp;

	/* Environment lighting (scene/envmap.h), owned by the scene; NULL:
	 * none (rays that leave see background). When set it replaces
	 * background: a map leaves background black, a constant environment
	 * (a 1x1 map) also copies its radiance there */
	struct rd_envmap *env;
	/* the luminance of env's brightest texel in the rendering space,
	 * nits (0 without env): rd_scene_builder_finish's, for the features
	 * record, which would otherwise scan the map on every status */
	float env_max_luminance;

	/* Where the stored coordinates' origin is in the world the scene file
	 * describes: world = stored + world_offset. The JSON loader rebases a
	 * scene whose camera is RD_SCENE_REBASE_DISTANCE or more from the
	 * origin (or that many times the distance to its target) so the camera is
	 * at 0 (computed in double), which keeps float
	 * precision where the image is made; otherwise 0. Camera edits and
	 * reported positions are in stored coordinates. */
	double world_offset[3];

	/* Repairs the loaders made, reported with the features (and each
	 * with a warning): materials whose albedo had a channel above 1
	 * (clamped to 1: a surface reflecting more than it receives makes
	 * light), and float texels that were NaN or infinite (set to 0) */
	size_t albedo_clamped;
	size_t texels_repaired;
};

#define RD_SCENE_REBASE_DISTANCE 1024.0 /* m: float steps reach 0.12 mm there */
#define RD_SCENE_REBASE_RATIO 1024.0    /* times |target - origin|: steps of 1e-4 of it */

#define RD_SCENE_UNSET (-1000)

/* Loads a scene: "builtin:NAME", a JSON scene file (.json) or a model file
 * (.obj, .obj.gz, .ply, .gltf, .glb; uvs with v = 0 at the image bottom).
 * On failure
 * *out is NULL and err names the file and the field or line (RD_ERR_INPUT /
 * RD_ERR_IO). The caller owns *out (rd_scene_destroy). */
enum rd_status rd_scene_load(const char *spec, struct rd_scene **out, struct rd_error *err);

/* rd_scene_load confined to a directory: root (a realpath, e.g. the
 * service's --scene-root) or NULL for none. With a root, spec and every
 * file it names (models, their .mtl/.bin side files and textures, the
 * environment map) must resolve (symlinks followed) inside root, else
 * RD_ERR_INPUT naming the reference and saying it leaves the scene root
 * (an absolute path or .. out is refused before anything is looked up,
 * so whether a file outside exists is not told). */
enum rd_status rd_scene_load_confined(const char *spec, const char *root, struct rd_scene **out,
				      struct rd_error *err);

/* Parses a JSON scene held in memory; name is used in messages. */
enum rd_status rd_scene_parse_json(const char *text, size_t len, const char *name,
				   struct rd_scene **out, struct rd_error *err);

/* The names rd_scene_load accepts after "builtin:", NULL-terminated. */
extern const char *const rd_scene_builtin_names[];

/* A 64-bit FNV-1a hash of what the scene renders: geometry, vertex
 * attributes, materials, lights, camera, background and rendering space
 * (not names or warnings), for render receipts. */
uint64_t rd_scene_hash(const struct rd_scene *s);

/* Edits of a finished scene (between renders; renderers made before must
 * be remade: their light trees hold the old powers). Light i's radiance
 * and selection power times k > 0; material m's emission times k (its
 * emitting triangles' lights too; returns how many). The selection CDF is
 * rebuilt. */
void rd_scene_light_cdf_refresh(struct rd_scene *s);
void rd_scene_light_scale(struct rd_scene *s, size_t i, float k);
int rd_scene_material_emission_scale(struct rd_scene *s, size_t m, float k);
/* Analytic light i's selection power again from its fields (after an edit
 * of its kind, cone, radius or angular size), as the build computes it;
 * the CDF is rebuilt. Other lights: nothing. */
void rd_scene_light_refresh_power(struct rd_scene *s, size_t i);

/* A spot's cone from its full angle (degrees) and the blend (0..1 of it
 * that fades), as the scene format gives them; rd_light_cone reads them
 * back (to the cosines' precision). */
void rd_light_set_cone(struct rd_light *l, float outer_deg, float blend);
void rd_light_cone(const struct rd_light *l, double *outer_deg, double *blend);
/* A sun's angular diameter (degrees); returns sin^2 of its angular
 * radius, which the illuminance divides by (E = L pi sin^2). */
double rd_light_set_sun_size(struct rd_light *l, float diameter_deg);
double rd_light_sun_diameter(const struct rd_light *l);

void rd_scene_destroy(struct rd_scene *scene);

/* Picks a light proportionally to power with u in [0,1); returns its index
 * and sets *pdf to its selection probability. Requires nlights > 0. */
size_t rd_scene_pick_light(const struct rd_scene *scene, float u, float *pdf);
/* Selection probability of light index i. */
float rd_scene_light_pick_pdf(const struct rd_scene *scene, size_t i);

/* --- building (used by the loaders) --- */

/* A material of the given type with the defaults: albedo 0.8 (0 for an
 * emitter), roughness 0.5, ior 1.5, opaque, no textures. */
void rd_material_init(struct rd_material *m, const char *name, enum rd_material_type type);

/* A scene being built: growable arrays. */
struct rd_scene_builder {
	struct rd_scene *scene;
	size_t cap_vertices, cap_triangles, cap_materials, cap_textures;
	struct rd_light *extra_lights; /* analytic lights, appended at finish */
	size_t nextra, cap_extra;
	uint8_t *tri_quad; /* 1, 2: first, second triangle of a quad; 0: lone */
	/* NULL: files load from any path. Else a directory (a realpath,
	 * borrowed) every file the loaders open must resolve inside: a model,
	 * its side files (assimp opens them through the loader's IO system),
	 * its textures, an environment map (rd_scene__confine) */
	const char *root;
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
/* Adds an indexed mesh: nv vertices (positions 3 floats each; normals 3,
 * uvs 2 and tangents 4 each, any of them NULL) and nt triangles of indices
 * into those vertices (checked: an index >= nv is RD_ERR_INPUT). */
enum rd_status rd_scene_builder_add_mesh(struct rd_scene_builder *b, const float *positions,
					 const float *normals, const float *uvs,
					 const float *tangents, size_t nv, const uint32_t *indices,
					 size_t nt, uint32_t material, struct rd_error *err);
/* Adds a texture, taking ownership of its pixel arrays (freed with the
 * scene, or at once on failure); *index is its index (materials store +1). */
enum rd_status rd_scene_builder_add_texture(struct rd_scene_builder *b, struct rd_texture *t,
					    uint32_t *index, struct rd_error *err);
/* Adds a quad as two triangles (v0,v1,v2), (v0,v2,v3). */
enum rd_status rd_scene_builder_add_quad(struct rd_scene_builder *b, const rd_vec3 v[4],
					 uint32_t material, struct rd_error *err);
/* Adds an analytic light (POINT, SPOT, SPHERE, SUN), checked: RD_ERR_INPUT
 * for a non-finite or negative value, a zero direction, more than 8 suns. */
/* Names triangles [first, first + count) as an object. */
enum rd_status rd_scene_builder_add_object(struct rd_scene_builder *b, const char *name,
					   size_t first, size_t count, struct rd_error *err);

/* Moves object o's vertices by t in the positions array pos (the scene's
 * or a copy of it, nvertices * 3 floats); each vertex once. */
void rd_scene_object_translate(const struct rd_scene *s, size_t o, rd_vec3 t, float *pos);
/* After object o moved by t: its emitting triangles' lights move too. */
void rd_scene_object_moved(struct rd_scene *s, size_t o, rd_vec3 t);

enum rd_status rd_scene_builder_add_light(struct rd_scene_builder *b, const struct rd_light *l,
					  struct rd_error *err);
/* Validates, builds the light list from emitting triangles and hands the
 * scene over in *out (the builder is left empty). */
enum rd_status rd_scene_builder_finish(struct rd_scene_builder *b, struct rd_scene **out,
				       struct rd_error *err);
/* Records a warning (kept in scene->warnings, at most 64; later ones are
 * counted in the last). Never fails. */
void rd_scene_builder_warn(struct rd_scene_builder *b, const char *fmt, ...)
	__attribute__((format(printf, 2, 3)));
/* Frees whatever the builder holds. */
void rd_scene_builder_release(struct rd_scene_builder *b);

#endif
