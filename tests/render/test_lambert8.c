/* The eight-wide flat Lambert kernel (integrator.c, shade_lambert8) against
 * the scalar one it replaces where the CPU has AVX2 (settings.scalar_shading
 * forces the scalar one): the raw accumulations (sums, sums of squares, the
 * half-B sums, counts), the AOV sums and the ray counts must be bit for bit
 * the same, on scenes and settings that take every lane's branches —
 * emitters seen and hit through MIS, the bounce limit, roulette, groups of
 * consecutive and of scattered slots, flat hits mixed with general ones,
 * several slots of a chunk on one pixel (adaptive sampling), ray cones.
 * The vector paths that start paths, write camera rays and shade misses
 * (scalar_shading turns them off too) ride along. The smooth Lambert
 * kernel (shade_smooth8, vertex normals) likewise
 * against shade_general: the bunny, and a Cornell box holding a bunny, so
 * flat, smooth and general hits share a step; and the textured Lambert
 * kernel (shade_tex8) against shade_general on the Sponza atrium, whose
 * vaults are plastic (shade_plastic8); and shade_plastic8 on a box of
 * plastics from rough to nearly smooth (that one stays general). */
#include <unistd.h>

#include "../unit/test.h"
#include "core/mem.h"
#include "core/pool.h"
#include "render/render.h"
#include "scene/accel.h"
#include "scene/scene.h"

#define SPHERE_BOX "../shared/scenes/cornell-box/CornellBox-Sphere.obj"
#define BUNNY "../shared/scenes/stanford-bunny/bun_zipper.ply"
#define BUNNY2 "../shared/scenes/stanford-bunny/bun_zipper_res2.ply"
#define SPONZA "tests/bench/scenes/sponza_interior.json"

/* What a render accumulated, copied out. */
struct snap {
	size_t npix;
	double *sum, *sumsq, *sum_b;
	uint32_t *count, *count_b, *aov_hits;
	float *aov;
	struct rd_render_counters c;
	double active;
};

static void snap_release(struct snap *s)
{
	free(s->sum);
	free(s->sumsq);
	free(s->sum_b);
	free(s->count);
	free(s->count_b);
	free(s->aov_hits);
	free(s->aov);
	memset(s, 0, sizeof(*s));
}

static void *dup_(const void *p, size_t n)
{
	void *q = p ? malloc(n) : NULL;
	if (q)
		memcpy(q, p, n);
	return q;
}

/* Renders: sync, spp passes; continuous, `ticks` ticks then a drain. */
static int render(const struct rd_scene *sc, const struct rd_render_settings *s, int spp,
		  int ticks, struct snap *out)
{
	struct rd_error err = {0};
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *pool = NULL;
	struct rd_renderer *r = NULL;
	int rc = -1;

	memset(out, 0, sizeof(*out));
	if (rd_rtdevice_create(&dev, 2, &err) || rd_accel_build(dev, sc, &accel, &err) ||
	    rd_pool_create(&pool, 2, &err) || rd_renderer_create(&r, sc, accel, s, &err)) {
		printf("  render setup failed: %s\n", err.msg);
		goto done;
	}
	if (s->regen == RD_REGEN_SYNC) {
		while (rd_renderer_passes(r) < (uint64_t)spp || rd_renderer_alive(r))
			rd_renderer_tick(r, pool, rd_renderer_passes(r) < (uint64_t)spp);
	} else {
		for (int t = 0; t < ticks; t++)
			rd_renderer_tick(r, pool, 1);
		while (rd_renderer_alive(r))
			rd_renderer_tick(r, pool, 0);
	}
	const struct rd_accum *a = rd_renderer_accum(r);
	size_t n = (size_t)a->width * (size_t)a->height;
	out->npix = n;
	out->sum = dup_(a->sum, 3 * n * sizeof(double));
	out->sumsq = dup_(a->sumsq, 3 * n * sizeof(double));
	out->sum_b = dup_(a->sum_b, 3 * n * sizeof(double));
	out->count = dup_(a->count, n * sizeof(uint32_t));
	out->count_b = dup_(a->count_b, n * sizeof(uint32_t));
	out->aov = dup_(a->aov, RD_AOV_N * n * sizeof(float));
	out->aov_hits = dup_(a->aov_hits, n * sizeof(uint32_t));
	rd_renderer_counters(r, &out->c);
	out->active = rd_renderer_active_fraction(r);
	rc = out->sum && out->sumsq && out->sum_b && out->count && out->count_b ? 0 : -1;
done:
	rd_renderer_destroy(r);
	rd_pool_destroy(pool);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	return rc;
}

/* How many of n elements of size sz differ. */
static size_t ndiff(const void *a, const void *b, size_t n, size_t sz)
{
	size_t d = 0;
	for (size_t i = 0; i < n; i++)
		d += memcmp((const char *)a + i * sz, (const char *)b + i * sz, sz) != 0;
	return d;
}

/* The scene rendered with the eight-wide kernel and the scalar one must
 * accumulate the same bits. Returns the eight-wide render's snap in *keep
 * when asked. */
static void same_bits(const struct rd_scene *sc, const struct rd_render_settings *s, int spp,
		      int ticks, const char *what, struct snap *keep)
{
	struct rd_render_settings sv = *s, ss = *s;
	struct snap a, b;
	sv.scalar_shading = 0;
	ss.scalar_shading = 1;
	if (render(sc, &sv, spp, ticks, &a) || render(sc, &ss, spp, ticks, &b)) {
		CHECK(0);
		snap_release(&a);
		snap_release(&b);
		return;
	}
	size_t n = a.npix;
	size_t d = ndiff(a.sum, b.sum, 3 * n, sizeof(double)) +
		   ndiff(a.sumsq, b.sumsq, 3 * n, sizeof(double)) +
		   ndiff(a.sum_b, b.sum_b, 3 * n, sizeof(double)) +
		   ndiff(a.count, b.count, n, sizeof(uint32_t)) +
		   ndiff(a.count_b, b.count_b, n, sizeof(uint32_t));
	size_t da = 0;
	CHECK(!a.aov == !b.aov);
	if (a.aov && b.aov)
		da = ndiff(a.aov, b.aov, RD_AOV_N * n, sizeof(float)) +
		     ndiff(a.aov_hits, b.aov_hits, n, sizeof(uint32_t));
	printf("  %s: %llu paths, %llu extension and %llu shadow rays; %zu accumulation and "
	       "%zu AOV values differ\n",
	       what, (unsigned long long)a.c.paths, (unsigned long long)a.c.extension_rays,
	       (unsigned long long)a.c.shadow_rays, d, da);
	CHECK(d == 0);
	CHECK(da == 0);
	CHECK(a.c.camera_rays == b.c.camera_rays);
	CHECK(a.c.extension_rays == b.c.extension_rays);
	CHECK(a.c.shadow_rays == b.c.shadow_rays);
	CHECK(a.c.paths == b.c.paths);
	CHECK(a.c.nan_inf_dropped == b.c.nan_inf_dropped);
	CHECK(a.c.paths > 0);
	if (keep)
		*keep = a;
	else
		snap_release(&a);
	snap_release(&b);
}

static void settings(struct rd_render_settings *s)
{
	rd_render_settings_default(s);
	s->width = 64;
	s->height = 64;
	s->bounces_per_tick = 3;
	s->aovs = 1;
}

static struct rd_scene *load(const char *spec)
{
	struct rd_scene *s = NULL;
	struct rd_error err;
	if (rd_scene_load(spec, &s, &err) != RD_OK) {
		printf("  cannot load %s: %s\n", spec, err.msg);
		CHECK(0);
		return NULL;
	}
	return s;
}

/* A scene from JSON text, through a file at path (removed again) */
static struct rd_scene *load_text(const char *path, const char *json)
{
	FILE *f = fopen(path, "w");
	CHECK(f != NULL);
	if (!f)
		return NULL;
	fputs(json, f);
	fclose(f);
	struct rd_scene *sc = load(path);
	remove(path);
	return sc;
}

/* The skipping kernel would pass every comparison: say where it ran. */
static void cpu(void)
{
	__builtin_cpu_init();
	printf("  AVX2: %s\n", __builtin_cpu_supports("avx2")
				       ? "yes, the eight-wide kernel runs"
				       : "no: both renders are scalar, the test shows nothing");
}

static void cornell_sync(void)
{
	struct rd_scene *sc = load("builtin:cornell");
	struct rd_render_settings s;
	if (!sc)
		return;
	settings(&s);
	same_bits(sc, &s, 8, 0, "cornell, sync", NULL);
	rd_scene_destroy(sc);
}

static void cornell_strategies(void)
{
	struct rd_scene *sc = load("builtin:cornell");
	struct rd_render_settings s;
	if (!sc)
		return;
	settings(&s);
	s.lights = RD_LIGHTS_NEE;
	same_bits(sc, &s, 4, 0, "cornell, NEE only", NULL);
	s.lights = RD_LIGHTS_BSDF;
	same_bits(sc, &s, 4, 0, "cornell, BSDF only", NULL);
	settings(&s);
	s.max_bounces = -1;
	s.rr_depth = 0;
	s.sampler = RD_SAMPLER_RANDOM;
	s.one_stream = 1;
	same_bits(sc, &s, 4, 0, "cornell, unbounded, roulette from 0, random, one stream", NULL);
	settings(&s);
	s.max_bounces = 2;
	s.rr_depth = -1;
	s.trace_mode = RD_TRACE_SINGLE;
	same_bits(sc, &s, 4, 0, "cornell, 2 bounces, no roulette", NULL);
	rd_scene_destroy(sc);
}

/* Adaptive sampling: once tiles finish, a chunk's slots share the active
 * pixels (whose AOV sums then take several slots' terms a step, in
 * order); sync and continuous. */
static void cornell_adaptive(void)
{
	struct rd_scene *sc = load("builtin:cornell");
	struct rd_render_settings s;
	struct snap a;
	if (!sc)
		return;
	settings(&s);
	s.width = s.height = 48;
	s.target_error = 0.004;
	s.adaptive_min_spp = 4;
	memset(&a, 0, sizeof(a));
	same_bits(sc, &s, 48, 0, "cornell, sync, adaptive", &a);
	/* a slot takes one path a pass: a pixel with more samples than
	 * passes had several slots */
	uint32_t most = 0;
	for (size_t i = 0; i < a.npix; i++)
		most = a.count && a.count[i] > most ? a.count[i] : most;
	printf("  most samples in a pixel %u in 48 passes\n", most);
	CHECK(most > 48);
	snap_release(&a);
	s.regen = RD_REGEN_CONTINUOUS;
	s.bounces_per_tick = 2;
	same_bits(sc, &s, 0, 300, "cornell, continuous, adaptive", NULL);
	rd_scene_destroy(sc);
}

/* All of a chunk's slots on one pixel: a 9x1 image whose first 8x8 tile
 * sees only the black background and finishes at once, so adaptive
 * sampling gives every slot to the last pixel, whose camera hits fill
 * whole groups: its AOV sums must take them in list order. */
static void one_pixel_many_slots(void)
{
	struct rd_scene *sc = load("builtin:cornell");
	struct rd_render_settings s;
	struct snap a;
	if (!sc)
		return;
	/* far away with a narrow view, aimed so the box covers pixel 8 alone */
	sc->camera.origin.z = -8.0f;
	sc->camera.vfov_deg = 4.0f;
	sc->camera.target = rd_v3(sc->camera.origin.x + 2.35f, sc->camera.origin.y, 0.0f);
	settings(&s);
	s.width = 9;
	s.height = 1;
	s.target_error = 1e-4;
	s.adaptive_min_spp = 4;
	memset(&a, 0, sizeof(a));
	same_bits(sc, &s, 64, 0, "one pixel, nine slots", &a);
	if (a.count) {
		printf("  samples: pixel 0 %u, pixel 8 %u (%u hits) in 64 passes\n", a.count[0],
		       a.count[8], a.aov_hits ? a.aov_hits[8] : 0);
		CHECK(a.count[8] > 64 * 8);
		CHECK(a.aov_hits && a.aov_hits[8] > 64 * 4 && a.aov_hits[0] == 0);
	}
	snap_release(&a);
	rd_scene_destroy(sc);
}

/* Flat hits among general ones (the spheres' glossy and glass BSDFs), so
 * groups gather scattered slots. */
static void sphere_box(void)
{
	struct rd_scene *sc = load(SPHERE_BOX);
	struct rd_render_settings s;
	if (!sc)
		return;
	settings(&s);
	same_bits(sc, &s, 8, 0, "CornellBox-Sphere, sync", NULL);
	s.regen = RD_REGEN_CONTINUOUS;
	same_bits(sc, &s, 0, 40, "CornellBox-Sphere, continuous", NULL);
	rd_scene_destroy(sc);
}

/* A scene with a texture (no material uses it) tracks ray cones, which
 * flat bounces widen; and a two-sided emitter seen from behind. */
static void cones_and_two_sided(void)
{
	struct rd_scene *sc = load("builtin:cornell");
	struct rd_render_settings s;
	if (!sc)
		return;
	sc->textures = rd_calloc(1, sizeof(*sc->textures));
	if (!sc->textures) {
		CHECK(0);
		rd_scene_destroy(sc);
		return;
	}
	sc->ntextures = 1;
	for (size_t i = 0; i < sc->nmaterials; i++)
		if (sc->materials[i].radiance.x > 0)
			sc->materials[i].two_sided = 1;
	settings(&s);
	same_bits(sc, &s, 4, 0, "cornell, cones, two-sided light", NULL);
	rd_scene_destroy(sc);
}

/* Every hit smooth (the default rig's light is a flat emitter): with and
 * without AOVs (camera hits with AOVs stay general), the light
 * strategies, sync and continuous, adaptive sampling. */
/* A scene at side x side in sync mode: with and without AOVs, next-event
 * estimation alone to nee_bounces, BSDF sampling alone unbounded with
 * roulette from the start; leaves s at the last of these */
static void strategies(struct rd_scene *sc, struct rd_render_settings *s, const char *name,
		       int side, int nee_bounces)
{
	char what[96];
	settings(s);
	s->width = s->height = side;
	snprintf(what, sizeof(what), "%s, sync, AOVs", name);
	same_bits(sc, s, 4, 0, what, NULL);
	s->aovs = 0;
	snprintf(what, sizeof(what), "%s, sync", name);
	same_bits(sc, s, 4, 0, what, NULL);
	s->lights = RD_LIGHTS_NEE;
	s->max_bounces = nee_bounces;
	snprintf(what, sizeof(what), "%s, NEE only, %d bounce%s", name, nee_bounces,
		 nee_bounces == 1 ? "" : "s");
	same_bits(sc, s, 2, 0, what, NULL);
	s->lights = RD_LIGHTS_BSDF;
	s->max_bounces = -1;
	s->rr_depth = 0;
	snprintf(what, sizeof(what), "%s, BSDF only, unbounded, roulette from 0", name);
	same_bits(sc, s, 2, 0, what, NULL);
}

static void bunny(void)
{
	struct rd_scene *sc = load(BUNNY);
	struct rd_render_settings s;
	if (!sc)
		return;
	strategies(sc, &s, "bunny", 48, 2);
	settings(&s);
	s.width = s.height = 48;
	s.regen = RD_REGEN_CONTINUOUS;
	same_bits(sc, &s, 0, 30, "bunny, continuous", NULL);
	s.target_error = 0.01;
	s.adaptive_min_spp = 2;
	same_bits(sc, &s, 0, 120, "bunny, continuous, adaptive", NULL);
	s.regen = RD_REGEN_SYNC;
	same_bits(sc, &s, 24, 0, "bunny, sync, adaptive", NULL);
	rd_scene_destroy(sc);
}

/* CornellBox-Sphere (its walls have vertex normals, from the OBJ import:
 * smooth; glossy and glass spheres: general) with a smaller bunny
 * (smooth) on a flat rug (a quad: flat), a point light (delta samples)
 * and a sun through the open side (no finite distance) beside the area
 * light; once more with textures in the scene (ray cones) and a
 * two-sided light. */
static void bunny_in_box(void)
{
	char box[4096], bun[4096], path[64], json[10240];
	if (!realpath(SPHERE_BOX, box) || !realpath(BUNNY2, bun)) {
		CHECK(0);
		return;
	}
	snprintf(path, sizeof(path), "/tmp/rayd_smooth8_%d.json", (int)getpid());
	snprintf(json, sizeof(json),
		 "{\"camera\": {\"origin\": [0, 1, 3.9], \"target\": [0, 1, 0], "
		 "\"vfov_deg\": 40},\n"
		 " \"materials\": {\"clay\": {\"type\": \"lambert\", "
		 "\"albedo\": [0.7, 0.6, 0.5]},\n"
		 "  \"rug\": {\"type\": \"lambert\", \"albedo\": [0.2, 0.5, 0.3]}},\n"
		 " \"shapes\": [{\"material\": \"rug\", \"quads\": [[[-0.9, 0.005, 0.9], "
		 "[0.9, 0.005, 0.9], [0.9, 0.005, -0.2], [-0.9, 0.005, -0.2]]]}],\n"
		 " \"lights\": [{\"type\": \"point\", \"position\": [0.5, 1.5, 0.6], "
		 "\"intensity_cd\": 0.5},\n"
		 "  {\"type\": \"sun\", \"direction\": [0.2, 0.4, 1], \"illuminance_lux\": 2}],\n"
		 " \"models\": [{\"file\": \"%s\"},\n"
		 "  {\"file\": \"%s\", \"material\": \"clay\", "
		 "\"transform\": {\"translate\": [0.1, -0.17, 0.45], \"scale\": 5}}]}\n",
		 box, bun);
	struct rd_scene *sc = load_text(path, json);
	struct rd_render_settings s;
	if (!sc)
		return;
	size_t smooth = 0;
	for (size_t t = 0; t < sc->ntriangles; t++)
		smooth += (sc->tri_shade[t].flags & RD_TRI_NORMALS) != 0;
	printf("  %zu triangles, %zu with vertex normals, %zu lights\n", sc->ntriangles, smooth,
	       sc->nlights);
	CHECK(smooth > 0 && smooth < sc->ntriangles);
	settings(&s);
	same_bits(sc, &s, 6, 0, "bunny in CornellBox-Sphere, sync, AOVs", NULL);
	s.aovs = 0;
	same_bits(sc, &s, 6, 0, "bunny in CornellBox-Sphere, sync", NULL);
	s.regen = RD_REGEN_CONTINUOUS;
	same_bits(sc, &s, 0, 40, "bunny in CornellBox-Sphere, continuous", NULL);
	settings(&s);
	s.width = s.height = 48;
	s.target_error = 0.004;
	s.adaptive_min_spp = 4;
	same_bits(sc, &s, 32, 0, "bunny in CornellBox-Sphere, sync, adaptive", NULL);
	sc->textures = rd_calloc(1, sizeof(*sc->textures));
	if (!sc->textures) {
		CHECK(0);
		rd_scene_destroy(sc);
		return;
	}
	sc->ntextures = 1;
	for (size_t i = 0; i < sc->nmaterials; i++)
		if (sc->materials[i].radiance.x > 0)
			sc->materials[i].two_sided = 1;
	settings(&s);
	s.aovs = 0;
	same_bits(sc, &s, 4, 0, "bunny in CornellBox-Sphere, cones, two-sided light", NULL);
	rd_scene_destroy(sc);
}

/* The Sponza atrium (OBJ: Lambert materials with base-colour textures and
 * bump maps turned normal maps, one glossy) under a sun and a sky: its
 * textured Lambert hits take shade_tex8 — camera hits too without AOVs —
 * against shade_general. */
static void sponza_textured(void)
{
	struct rd_scene *sc = load(SPONZA);
	struct rd_render_settings s;
	if (!sc)
		return;
	size_t tex = 0, nmap = 0;
	for (size_t t = 0; t < sc->ntriangles; t++) {
		const struct rd_material *m = &sc->materials[sc->tri_shade[t].material];
		tex += m->type == RD_MAT_LAMBERT && m->tex_base;
		nmap += m->type == RD_MAT_LAMBERT && m->tex_normal;
	}
	printf("  %zu triangles, %zu textured Lambert, %zu with normal maps\n", sc->ntriangles,
	       tex, nmap);
	CHECK(tex > sc->ntriangles / 2 && nmap > 0);
	strategies(sc, &s, "Sponza", 40, 1);
	settings(&s);
	s.width = s.height = 40;
	s.aovs = 0;
	s.regen = RD_REGEN_CONTINUOUS;
	same_bits(sc, &s, 0, 24, "Sponza, continuous", NULL);
	s.regen = RD_REGEN_SYNC;
	s.target_error = 0.02;
	s.adaptive_min_spp = 2;
	same_bits(sc, &s, 12, 0, "Sponza, sync, adaptive", NULL);
	rd_scene_destroy(sc);
}

/* A box of plastic walls, rough (0.9, 0.3), glossy (0.05, a black base)
 * and nearly smooth (0.01: its coat is a delta lobe, shade_general's),
 * a plastic bunny (vertex normals), an area light, a point light and a
 * sun: shade_plastic8 against shade_general */
static void plastic_box(void)
{
	char bun[4096], path[64], json[8192];
	if (!realpath(BUNNY2, bun)) {
		CHECK(0);
		return;
	}
	snprintf(path, sizeof(path), "/tmp/rayd_plastic8_%d.json", (int)getpid());
	snprintf(json, sizeof(json),
		 "{\"camera\": {\"origin\": [0, 0.5, 2.2], \"target\": [0, 0.3, 0], \"vfov_deg\": 50},\n"
		 " \"materials\": {\n"
		 "  \"floor\": {\"type\": \"plastic\", \"albedo\": [0.6, 0.5, 0.4], \"roughness\": 0.3},\n"
		 "  \"wall\": {\"type\": \"plastic\", \"albedo\": [0.2, 0.7, 0.3], \"roughness\": 0.9, "
		 "\"ior\": 1.4},\n"
		 "  \"back\": {\"type\": \"plastic\", \"albedo\": [0, 0, 0], \"roughness\": 0.05, "
		 "\"ior\": 1.6},\n"
		 "  \"smooth\": {\"type\": \"plastic\", \"albedo\": [0.8, 0.1, 0.1], \"roughness\": 0.01},\n"
		 "  \"bun\": {\"type\": \"plastic\", \"albedo\": [0.9, 0.9, 0.9], \"roughness\": 0.5},\n"
		 "  \"lamp\": {\"type\": \"emitter\", \"radiance\": [20, 20, 20]}},\n"
		 " \"shapes\": [\n"
		 "  {\"material\": \"floor\", \"quads\": [[[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]]]},\n"
		 "  {\"material\": \"back\", \"quads\": [[[-1, 0, -1], [1, 0, -1], [1, 1.5, -1], "
		 "[-1, 1.5, -1]]]},\n"
		 "  {\"material\": \"wall\", \"quads\": [[[-1, 0, -1], [-1, 1.5, -1], [-1, 1.5, 1], "
		 "[-1, 0, 1]]]},\n"
		 "  {\"material\": \"smooth\", \"quads\": [[[1, 0, -1], [1, 0, 1], [1, 1.5, 1], "
		 "[1, 1.5, -1]]]},\n"
		 "  {\"material\": \"lamp\", \"quads\": [[[-0.3, 1.49, -0.3], [0.3, 1.49, -0.3], "
		 "[0.3, 1.49, 0.3], [-0.3, 1.49, 0.3]]]}],\n"
		 " \"models\": [{\"file\": \"%s\", \"material\": \"bun\", "
		 "\"transform\": {\"scale\": 3, \"translate\": [0, -0.1, 0]}}],\n"
		 " \"lights\": [{\"type\": \"point\", \"position\": [0.5, 1.0, 0.5], "
		 "\"intensity_cd\": 2},\n"
		 "  {\"type\": \"sun\", \"direction\": [0.3, 1, 0.6], \"illuminance_lux\": 3, "
		 "\"angular_diameter_deg\": 2}],\n"
		 " \"background\": [0.05, 0.05, 0.08]}\n",
		 bun);
	struct rd_scene *sc = load_text(path, json);
	struct rd_render_settings s;
	if (!sc)
		return;
	size_t plastic = 0;
	for (size_t t = 0; t < sc->ntriangles; t++)
		plastic += sc->materials[sc->tri_shade[t].material].type == RD_MAT_PLASTIC;
	printf("  %zu triangles, %zu plastic\n", sc->ntriangles, plastic);
	CHECK(plastic + 2 == sc->ntriangles);
	strategies(sc, &s, "plastic box", 48, 2);
	settings(&s);
	s.width = s.height = 48;
	s.aovs = 0;
	s.regen = RD_REGEN_CONTINUOUS;
	same_bits(sc, &s, 0, 30, "plastic box, continuous", NULL);
	rd_scene_destroy(sc);
}

int main(void)
{
	RUN(cpu);
	RUN(cornell_sync);
	RUN(cornell_strategies);
	RUN(cornell_adaptive);
	RUN(one_pixel_many_slots);
	RUN(sphere_box);
	RUN(cones_and_two_sided);
	RUN(bunny);
	RUN(bunny_in_box);
	RUN(sponza_textured);
	RUN(plastic_box);
	TEST_MAIN_END();
}
