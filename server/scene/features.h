/* The features record: which effects a scene really has (BSDF lobes, light
 * kinds, textures, emission, environment, transmission, alpha) and the
 * largest emitted value, so the renderer runs only the code they need and
 * a session can say what it simulates and why. scene/ */
#ifndef RD_SCENE_FEATURES_H
#define RD_SCENE_FEATURES_H

#include <stddef.h>

#include "scene.h"

enum {
	RD_FEAT_DIFFUSE = 1u << 0,  /* Lambert or a plastic's base */
	RD_FEAT_GLOSSY = 1u << 1,   /* rough GGX reflection */
	RD_FEAT_SPECULAR = 1u << 2, /* delta reflection or refraction */
	RD_FEAT_TRANSMISSION = 1u << 3
};

enum {
	RD_FEAT_AREA = 1u << 0, /* quad and triangle lights, emissive meshes */
	RD_FEAT_POINT = 1u << 1,
	RD_FEAT_SPOT = 1u << 2,
	RD_FEAT_SPHERE = 1u << 3,
	RD_FEAT_SUN = 1u << 4,
	RD_FEAT_ENVIRONMENT = 1u << 5,
	RD_FEAT_BACKGROUND = 1u << 6 /* a constant background (not sampled) */
};

struct rd_scene_features {
	unsigned lobes;  /* RD_FEAT_DIFFUSE ... */
	unsigned lights; /* RD_FEAT_AREA ... */
	int textures, normal_maps, alpha, vertex_normals, emission;
	size_t materials_used, triangles, lights_count;
	/* the largest radiance luminance a path can pick up, nits: emitters,
	 * spheres and suns, the environment map's brightest texel or the
	 * background */
	float max_radiance;
	float max_intensity; /* largest point/spot intensity, cd */
	int flat_lambert;    /* every hit can take the flat Lambert kernel */
	/* every material is untextured opaque Lambert (with or without vertex
	 * normals): every hit takes a Lambert kernel, flat or smooth */
	int lambert_only;
	size_t albedo_clamped, texels_repaired; /* the loaders' repairs (scene.h) */
};

/* Analyses s: only materials some triangle uses count. Pure. */
void rd_scene_features(const struct rd_scene *s, struct rd_scene_features *f);

/* Writes f as a JSON object (with the reason for each kernel choice, and
 * "skipped": each piece of work the renderer leaves out for this scene,
 * with why) into buf; returns the length it needed (like snprintf). */
size_t rd_scene_features_json(const struct rd_scene_features *f, char *buf, size_t n);

#endif
