/* scene/ internals shared by the loaders. */
#ifndef RD_SCENE_INT_H
#define RD_SCENE_INT_H

#include <stdint.h>
#include <stdio.h>

#include "scene.h"

/* Reads and parses a JSON scene file (scene_json.c); root as
 * rd_scene_load_confined's. */
enum rd_status rd_scene_load_json_file(const char *path, const char *root,
				       struct rd_scene **out, struct rd_error *err);

/* Whether path stays inside root (a realpath; scene.c): 1 when it does
 * and the file exists (its realpath is inside), 0 when it does lexically
 * (. and .. collapsed) but does not exist, -1 when it leaves root: not
 * absolute, out lexically, or resolving (symlinks followed) outside.
 * root NULL: always 1. */
int rd_scene__inside(const char *root, const char *path);

/* fopen(path, "rb") for a confined load: the file opened is checked to be
 * inside root (its /proc/self/fd link; without /proc, its inode against
 * path's resolution), so swapping a symlink after rd_scene__inside looked
 * cannot open a file outside. NULL with errno EACCES when it is outside.
 * root NULL: plain fopen. */
FILE *rd_scene__fopen_inside(const char *root, const char *path);

/* Builds builtin:NAME (builtin.c); RD_ERR_INPUT for an unknown name. */
enum rd_status rd_scene__builtin(const char *name, struct rd_scene **out,
				 struct rd_error *err);

/* --- model files (model.c) --- */

/* Model formats by file name: .obj, .ply, .gltf, .glb, each optionally
 * followed by .gz (compared case-insensitively); 0 for anything else. */
enum rd_model_format { RD_MODEL_NONE = 0, RD_MODEL_OBJ, RD_MODEL_PLY, RD_MODEL_GLTF };
enum rd_model_format rd_scene__model_format(const char *path);

/* Loads a model file given directly as SCENE: its meshes and materials, a
 * default camera framing its bounds, and the default light rig when it has
 * no emitter (protocol/scene-format.md). RD_ERR_IO when the file cannot be
 * read, RD_ERR_INPUT when assimp cannot load it (with assimp's message and
 * the file name). The caller owns *out. Thread-safe (imports serialise). */
enum rd_status rd_scene_load_model(const char *path, const char *root,
				   struct rd_scene **out, struct rd_error *err);

/* Adds a model file's triangles to b. xform: 4x4 row-major affine matrix
 * applied to positions (normals by its inverse transpose), or NULL for
 * identity. material: index of a builder material every triangle uses
 * instead of the model's own, or -1. field prefixes messages with what
 * named the file ("scene.json: models[2].file"; NULL: nothing). *has_emitter (may be
 * NULL) is set when a material the model's triangles use emits without an
 * emissive texture. With b->root, the file, every side file assimp opens
 * and every texture must be inside it (RD_ERR_INPUT naming the file and
 * what named it). Errors as rd_scene_load_model. */
enum rd_status rd_scene__model_add(struct rd_scene_builder *b, const char *path,
				   const float *xform, long material, const char *field,
				   int *has_emitter, struct rd_error *err);

/* A model's own material renamed to a builder material (a JSON scene's
 * models[].materials entry) */
struct rd_model_remap {
	const char *from; /* the material's name in the model file */
	uint32_t to;	  /* the builder material used instead */
	int used;	  /* set when some material of the model had that name */
};

/* rd_scene__model_add, with nremap of the model's materials replaced by
 * name (remap may be NULL; material, when >= 0, still replaces all). */
enum rd_status rd_scene__model_add_remap(struct rd_scene_builder *b, const char *path,
					 const float *xform, long material,
					 struct rd_model_remap *remap, size_t nremap,
					 const char *field, int *has_emitter,
					 struct rd_error *err);

/* Parses a JSON scene; dir is the directory "models" paths are relative
 * to, or NULL when the text did not come from a file (then "models" is an
 * error: text sent by a client must not name files on this machine);
 * root (or NULL) confines the files it names, as rd_scene_load_confined. */
enum rd_status rd_scene__parse_json_at(const char *text, size_t len, const char *name,
				       const char *dir, const char *root,
				       struct rd_scene **out, struct rd_error *err);

/* What a glTF file's JSON holds that assimp 5.2 does not pass on
 * (scene_json.c, the owner of cJSON): per glTF material, in the file's
 * order, its KHR_materials_emissive_strength and its name; the file's
 * extensionsUsed and extensionsRequired (the first RD_GLTF_MAX_EXT). */
#define RD_GLTF_MAX_EXT 24
struct rd_gltf_info {
	size_t nmaterials;
	float *emissive_strength; /* 1 where the material gives none */
	char (*name)[64];	  /* "" where it has none */
	int nused, nrequired;
	char used[RD_GLTF_MAX_EXT][64], required[RD_GLTF_MAX_EXT][64];
	/* buffers with a uri to a file (not data: URIs), their declared
	 * byteLength; a .glb's declared total length (0: not a .glb) */
	int nbuffers;
	char buffer_uri[RD_GLTF_MAX_EXT][256];
	unsigned long long buffer_length[RD_GLTF_MAX_EXT];
	unsigned long long glb_length;
};

/* Fills *out from a .gltf's text or a .glb's bytes (its JSON chunk).
 * Returns 0, or -1 when the JSON cannot be found or parsed (*out then
 * empty: assimp's import reports the file's faults) or memory ran out. */
int rd_scene__gltf_info(const unsigned char *bytes, size_t n, struct rd_gltf_info *out);
void rd_scene__gltf_info_release(struct rd_gltf_info *info);

/* --- textures (texture.c) --- */

/* Caps on one texture: side length and decoded bytes. */
#define RD_TEXTURE_MAX_SIDE 16384
#define RD_TEXTURE_MAX_BYTES (256 << 20)

enum {
	RD_TEX_SRGB = 1u << 0,           /* colour data: the sRGB curve applies */
	RD_TEX_BUMP_TO_NORMAL = 1u << 1  /* a height map: store it as a normal map */
};

/* Loads an image file (PNG, JPEG, TGA, BMP: RGBA8; .hdr: RGBA float) as a
 * scene texture and sets *index_plus_1 (what materials store). The same
 * path and flags load once per scene. A missing, unreadable or oversized
 * image is a warning naming the file, *index_plus_1 = 0 and RD_OK; only
 * running out of memory is an error. bump_scale multiplies the bump
 * strength (RD_TEX_BUMP_TO_NORMAL; 1 by default). */
enum rd_status rd_scene__load_texture(struct rd_scene_builder *b, const char *path,
				      unsigned flags, float bump_scale,
				      uint32_t *index_plus_1, struct rd_error *err);
/* The same for an encoded image held in memory; name is the cache key and
 * what warnings call it. data is borrowed for the call. */
enum rd_status rd_scene__load_texture_memory(struct rd_scene_builder *b, const char *name,
					     const void *data, size_t size, unsigned flags,
					     float bump_scale, uint32_t *index_plus_1,
					     struct rd_error *err);
/* The same for raw RGBA8 pixels (w * h * 4 bytes, top row first; copied). */
enum rd_status rd_scene__add_texture_rgba8(struct rd_scene_builder *b, const char *name,
					   int w, int h, const unsigned char *rgba,
					   unsigned flags, uint32_t *index_plus_1,
					   struct rd_error *err);

/* Fills t's mip chain: an RGBA8 image gets its levels appended to rgba8
 * (reallocated; 2x2 box filter down to 1x1, averaged in linear light when
 * t->srgb), a float image one level. RD_ERR_NOMEM leaves t as it was. */
enum rd_status rd_scene__texture_mips(struct rd_texture *t, struct rd_error *err);

/* rd_scene_builder_warn, unless the same message is already kept. */
void rd_scene__warn_once(struct rd_scene_builder *b, const char *fmt, ...)
	__attribute__((format(printf, 2, 3)));

#endif
