/* The wavefront integrator: each tick runs, per chunk of the ray buffer,
 * bounces_per_tick steps of generate → trace closest → shade (emission with
 * MIS, next-event estimation, BSDF sampling, Russian roulette) → trace
 * shadow → deposit. Paths never interact, so chunks run in parallel and the
 * image does not depend on the thread count. render/ */
#include <immintrin.h>
#include <stdatomic.h>
#include <stddef.h>
#include <string.h>

#include "core/cpu.h"
#include "core/mem.h"
#include "render.h"
#include "render/light.h"
#include "render/camera.h"
#include "render/lighttree.h"
#include "render/raybuf.h"
#include "render/sample.h"
#include "render/surface.h"
#include "render/trace.h"

#define CHUNK 512
/* Scenes of more triangles than this have their triangle records fetched
 * ahead of shading; a smaller scene stays in cache, where prefetching
 * would only cost. */
#define PREFETCH_MIN_TRIANGLES 8192
#define ADAPT_TILE 8   /* adaptive sampling decides per 8x8 pixels: 192 terms
			* keep the two-stream estimate within about 10 % */
#define ADAPT_EVERY 4  /* continuous: tiles updated every 4 whole ticks */
/* A tile stops at this fraction of its share: a tile whose estimate dips
 * low by chance stops early and keeps that low estimate, so stopping at
 * the full share leaves the image's true error above the target
 * (CornellBox-Sphere at 0.1 %: truth 1.39x the target, uniform 1.20x; at
 * 0.8 one seed of three reached 1.53x; at 0.7 1.25-1.32x, ACCURACY.md) */
#define ADAPT_MARGIN 0.7
#define RD_NO_PIXEL 0xffffffffu
#define RD_RENDER_TREE_MIN_LIGHTS 8 /* slots per task: a multiple of 16 (camera packets) */

struct chunk_state {
	uint64_t alive, started;
	struct rd_render_counters c;
	char pad[64];
};

struct rd_renderer {
	const struct rd_scene *scene;
	struct rd_accel *accel;
	void *rtscene;
	struct rd_render_settings set;

	struct rd_raybuf rb;
	struct rd_accum accum;
	uint32_t *tile_map;   /* slot -> pixel, 4x4 tiles so camera packets are coherent */
	/* a slot's next path: its pixel (RD_NO_PIXEL: idle), sample index
	 * and the stride between its indices. Without adaptive sampling the
	 * tile map, 0 and 1; adaptive sampling gives the slots of finished
	 * tiles to the pixels still active (adapt_remap). */
	uint32_t *slot_pixel, *slot_next, *slot_stride;
	uint32_t *pix_next;   /* per pixel: the next unused sample index, as of the last remap */
	/* per pixel: the sampler's hashes of its two streams (sampler.h;
	 * equal with one stream), fixed by the seed */
	uint32_t *px_hash;
	double inv_width;     /* 1 / width, for a pixel's row without a division */
	uint32_t *act;        /* scratch: the active pixels of a remap */
	size_t nslots, nchunks;
	struct chunk_state *chunks;

	uint64_t alive, passes, started;
	struct rd_render_counters totals;
	int allow_new; /* this tick, continuous mode: regenerate finished slots */
	int new_pass;  /* this tick, sync mode: every slot starts a path */
	size_t chunk0; /* this tick runs chunks [chunk0, chunk0 + its task count) */

	struct rd_camera_frame cam;
	float pixel_spread; /* a camera ray cone's spread angle: one pixel's */
	float offset_scale; /* rd_trace_offset's scale for the scene */
	int cones;          /* the scene has textures: track ray cones */

	struct rd_lighttree *tree; /* many-light selection; NULL: by power */

	/* adaptive sampling: tiles of ADAPT_TILE^2 pixels that take no new
	 * paths (tile_done), updated between ticks */
	uint8_t *tile_done;
	int tiles_x, tiles_y;
	uint64_t rounds;   /* whole ticks (or part-0 ticks), for the update rate */
	double active;     /* fraction of pixels still taking paths */
	int converged;     /* every tile done */
	size_t mapped;     /* active pixels at the last remap */
	int want_remap;    /* continuous: drain the paths in flight, then remap */

	struct rd_ray_record *rec;
	size_t rec_cap;
	atomic_size_t rec_n;
};

void rd_render_settings_default(struct rd_render_settings *s)
{
	memset(s, 0, sizeof(*s));
	s->width = 512;
	s->height = 512;
	s->max_bounces = 8;
	s->bounces_per_tick = 1;
	s->regen = RD_REGEN_SYNC;
	s->seed = 1;
	s->rr_depth = 3;
	s->sampler = RD_SAMPLER_SOBOL;
	s->trace_mode = RD_TRACE_PACKET8;
}

/* Slots in 4x4 pixel tiles, tiles in row order. */
static void build_slot_map(uint32_t *map, int w, int h)
{
	size_t k = 0;
	for (int ty = 0; ty < h; ty += 4)
		for (int tx = 0; tx < w; tx += 4)
			for (int y = ty; y < ty + 4 && y < h; y++)
				for (int x = tx; x < tx + 4 && x < w; x++)
					map[k++] = (uint32_t)(y * w + x);
}

static void scene_constants(struct rd_renderer *r);

enum rd_status rd_renderer_create(struct rd_renderer **out, const struct rd_scene *scene,
				  struct rd_accel *accel, const struct rd_render_settings *s,
				  struct rd_error *err)
{
	struct rd_renderer *r;
	enum rd_status st;

	*out = NULL;
	if (s->width < 1 || s->height < 1 || s->width > RD_SCENE_MAX_RESOLUTION ||
	    s->height > RD_SCENE_MAX_RESOLUTION)
		return rd_error_set(err, RD_ERR_USAGE, "resolution %dx%d is outside 1..%d",
				    s->width, s->height, RD_SCENE_MAX_RESOLUTION);
	if (s->bounces_per_tick < 1 || s->bounces_per_tick > 1024)
		return rd_error_set(err, RD_ERR_USAGE, "bounces per tick %d is outside 1..1024",
				    s->bounces_per_tick);
	if (s->max_bounces < -1)
		return rd_error_set(err, RD_ERR_USAGE, "max bounces %d is below -1", s->max_bounces);
	if (!(s->target_error >= 0) || s->adaptive_min_spp < 0 ||
	    (unsigned)s->lights > RD_LIGHTS_BSDF)
		return rd_error_set(err, RD_ERR_USAGE, "target error %g, adaptive min spp %d or "
				    "light strategy %d is out of range", s->target_error,
				    s->adaptive_min_spp, (int)s->lights);
	r = rd_calloc(1, sizeof(*r));
	if (!r)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory creating a renderer");
	r->scene = scene;
	r->accel = rd_accel_retain(accel);
	r->rtscene = rd_accel_handle(accel);
	r->set = *s;
	r->nslots = (size_t)s->width * (size_t)s->height;
	r->nchunks = (r->nslots + CHUNK - 1) / CHUNK;
	if ((st = rd_raybuf_init(&r->rb, r->nslots, err)) ||
	    (st = rd_accum_init(&r->accum, s->width, s->height, err)))
		goto fail;
	r->tile_map = rd_malloc(r->nslots * sizeof(uint32_t));
	r->slot_pixel = rd_malloc(r->nslots * sizeof(uint32_t));
	r->slot_next = rd_calloc(r->nslots, sizeof(uint32_t));
	r->slot_stride = rd_malloc(r->nslots * sizeof(uint32_t));
	r->pix_next = rd_calloc(r->nslots, sizeof(uint32_t));
	r->px_hash = rd_malloc(2 * r->nslots * sizeof(uint32_t));
	r->act = rd_malloc(r->nslots * sizeof(uint32_t));
	r->chunks = rd_calloc(r->nchunks, sizeof(*r->chunks));
	r->tiles_x = (s->width + ADAPT_TILE - 1) / ADAPT_TILE;
	r->tiles_y = (s->height + ADAPT_TILE - 1) / ADAPT_TILE;
	r->tile_done = rd_calloc((size_t)r->tiles_x * (size_t)r->tiles_y, 1);
	r->active = 1;
	if (!r->tile_map || !r->slot_pixel || !r->slot_next || !r->slot_stride || !r->pix_next ||
	    !r->px_hash ||
	    !r->act || !r->chunks || !r->tile_done) {
		st = rd_error_set(err, RD_ERR_NOMEM, "out of memory creating a renderer");
		goto fail;
	}
	build_slot_map(r->tile_map, s->width, s->height);
	memcpy(r->slot_pixel, r->tile_map, r->nslots * sizeof(uint32_t));
	for (size_t i = 0; i < r->nslots; i++)
		r->slot_stride[i] = 1;
	for (uint32_t px = 0; px < (uint32_t)r->nslots; px++)
		for (uint32_t h = 0; h < 2; h++)
			r->px_hash[2 * px + h] = s->one_stream ? rd_sampler_pixel_hash(s->seed, px)
							       : rd_sampler_stream_hash(s->seed, px, h);
	r->inv_width = 1.0 / (double)s->width;
	r->mapped = r->nslots;
	if (s->aovs && (st = rd_accum_enable_aovs(&r->accum, err)))
		goto fail;
	/* A light tree pays once there are several lights to choose from: with
	 * 100 lights it cut next-event variance 6.7x at equal samples
	 * (tests/bench/RESULTS.md, "Many lights"); and with lights so uneven
	 * that picking by power would starve one (light.h). */
	if ((scene->nlights >= RD_RENDER_TREE_MIN_LIGHTS || rd_light_powers_uneven(scene)) &&
	    (st = rd_lighttree_build(&r->tree, scene, err)))
		goto fail;
	for (size_t i = 0; i < r->nslots; i++) {
		r->rb.pixel[i] = r->slot_pixel[i];
		r->rb.flags[i] = RD_PATH_NEW;
	}
	if (s->regen == RD_REGEN_SYNC)
		memset(r->rb.flags, 0, r->nslots);

	scene_constants(r);
	*out = r;
	return RD_OK;
fail:
	rd_renderer_destroy(r);
	return st;
}

/* What a render reads from the scene once, at creation and at every reset
 * (edits reset): the camera frame (render/camera.h), the ray-cone spread
 * of a pixel, whether cones are tracked, the ray-offset scale. */
static void scene_constants(struct rd_renderer *r)
{
	const struct rd_render_settings *s = &r->set;
	rd_camera_frame_init(&r->cam, &r->scene->camera, s->width, s->height);
	r->pixel_spread = 2.0f * r->cam.tan_half / (float)s->height;
	r->cones = r->scene->ntextures > 0;
	r->offset_scale = rd_trace_offset_scale(r->scene);
}

void rd_renderer_reset(struct rd_renderer *r)
{
	scene_constants(r);
	rd_accum_clear(&r->accum);
	memset(&r->totals, 0, sizeof(r->totals));
	for (size_t k = 0; k < r->nchunks; k++)
		memset(&r->chunks[k], 0, sizeof(r->chunks[k]));
	r->alive = r->passes = r->started = 0;
	memset(r->tile_done, 0, (size_t)r->tiles_x * (size_t)r->tiles_y);
	r->rounds = 0;
	r->active = 1;
	r->converged = 0;
	memcpy(r->slot_pixel, r->tile_map, r->nslots * sizeof(uint32_t));
	memset(r->slot_next, 0, r->nslots * sizeof(uint32_t));
	memset(r->pix_next, 0, r->nslots * sizeof(uint32_t));
	for (size_t i = 0; i < r->nslots; i++)
		r->slot_stride[i] = 1;
	r->mapped = r->nslots;
	r->want_remap = 0;
	/* every path starts over: sync waits for the next pass, continuous
	 * slots take a new camera ray at once */
	memset(r->rb.flags, r->set.regen == RD_REGEN_SYNC ? 0 : RD_PATH_NEW, r->nslots);
	for (size_t i = 0; i < r->nslots; i++)
		r->rb.sample[i] = 0;
	if (r->set.regen != RD_REGEN_SYNC)
		for (size_t k = 0; k < r->nchunks; k++)
			r->chunks[k].alive = 1; /* not a finished chunk */
}

void rd_renderer_destroy(struct rd_renderer *r)
{
	if (!r)
		return;
	rd_raybuf_release(&r->rb);
	rd_accum_release(&r->accum);
	rd_free(r->tile_map);
	rd_free(r->slot_pixel);
	rd_free(r->slot_next);
	rd_free(r->slot_stride);
	rd_free(r->pix_next);
	rd_free(r->px_hash);
	rd_free(r->act);
	rd_free(r->chunks);
	rd_free(r->tile_done);
	rd_lighttree_destroy(r->tree);
	rd_accel_release(r->accel);
	rd_free(r);
}

static void record(struct rd_renderer *r, rd_vec3 o, rd_vec3 d, float tnear, float tfar,
		   uint32_t kind)
{
	size_t k = atomic_fetch_add(&r->rec_n, 1);
	if (k >= r->rec_cap)
		return;
	r->rec[k] = (struct rd_ray_record){o.x, o.y, o.z, tnear, d.x, d.y, d.z, tfar, kind};
}

/* Offset a surface point along the normal on the side a ray leaves from. */
static inline rd_vec3 offset_point(const struct rd_renderer *r, rd_vec3 p, rd_vec3 n)
{
	return rd_trace_offset(p, n, r->offset_scale);
}

/* Ray cones: the width grows by the spread times the distance travelled;
 * a bounce widens the spread by what its lobe scatters. One path sample
 * stands for its lobe, so a diffuse bounce adds a wide angle: the
 * textures it sees next are read from coarse mip levels, which keep their
 * mean (box filter) and cost few cache misses. */
#define RD_CONE_DIFFUSE 0.25f /* rad added by a diffuse bounce */

/* The vertex a ray left from: its origin, or after alpha pass-throughs
 * at this depth the vertex kept by the first of them. */
static inline rd_vec3 last_vertex(const struct rd_raybuf *rb, size_t i)
{
	return (rb->depth[i] >> 16) ? rd_raybuf_vertex(rb, i) : rd_raybuf_org(rb, i);
}

static inline float cone_width_at_hit(const struct rd_raybuf *rb, size_t i)
{
	return rb->cone_w[i] + rb->cone_s[i] * rb->tfar[i];
}

static inline void cone_bounce(struct rd_raybuf *rb, size_t i, float spread)
{
	rb->cone_w[i] = cone_width_at_hit(rb, i);
	rb->cone_s[i] += spread;
}

/* The sampler's hash and index for sample `sample` of pixel px: two
 * interleaved independent streams (sampler.h), or one sequence. */
static inline uint32_t path_hash(const struct rd_renderer *r, uint32_t px, uint32_t sample)
{
	return r->px_hash[2 * (size_t)px + (sample & 1u)];
}
static inline uint32_t path_index(const struct rd_renderer *r, uint32_t sample)
{
	return r->set.one_stream ? sample : sample >> 1;
}

/* The MIS weight of emission a BSDF-sampled ray found, for an emitter the
 * light sampler draws with pdf pl, by the light strategy. */
static inline float emission_weight(const struct rd_renderer *r, float pdf_bsdf, float pl)
{
	switch (r->set.lights) {
	case RD_LIGHTS_NEE:
		return pl > 0 ? 0.0f : 1.0f;
	case RD_LIGHTS_BSDF:
		return 1.0f;
	default:
		return rd_sample_power_heuristic(pdf_bsdf, pl);
	}
}

/* The weight of a next-event sample of pdf pl whose BSDF pdf is pb. */
static inline float nee_weight(const struct rd_renderer *r, int delta, float pl, float pb)
{
	return delta || r->set.lights == RD_LIGHTS_NEE ? 1.0f : rd_sample_power_heuristic(pl, pb);
}

/* --- stage: new camera rays --- */

/* A new path's pixel, sample index and sampler hashes (its film and lens
 * values are drawn for all the chunk's new paths together). */
static void generate_begin(struct rd_renderer *r, size_t i)
{
	struct rd_raybuf *rb = &r->rb;
	uint32_t px = r->slot_pixel[i], sample = r->slot_next[i];
	r->slot_next[i] += r->slot_stride[i];
	rb->pixel[i] = px;
	rb->sample[i] = sample + 1;
	rb->phash[i] = path_hash(r, px, sample);
	rb->rindex[i] = rd_sampler_index_reversed(path_index(r, sample));
}

/* --- stage: the sample values of a chunk's vertices --- */

/* Pairs 0-3 of every vertex a step shades (light point, BSDF direction,
 * (light choice, RR), (material lobe, BSDF lobe)): u[(2 j + c) * CHUNK + k]
 * is value c of pair j for the chunk's k-th hit, in slot order. Drawn
 * together, eight vertices at a time (rd_sampler_pairs_n): one vertex's
 * draws are chains of dependent multiplies that overlap poorly. */
#define VERTEX_PAIRS 4
#define VS(vs, j, c) ((vs)[(size_t)(2 * (j) + (c)) * CHUNK])

struct vertex_samples {
	uint32_t ph[CHUNK], index[CHUNK], rindex[CHUNK], dim0[CHUNK];
	float u[2 * VERTEX_PAIRS * CHUNK];
	/* the batch's slots, in slot order: new paths (new_paths), then the
	 * step's hits (split_hits) */
	uint32_t slot[CHUNK];
	size_t nslot;
};

/* Entry n of v: slot i's path, its pairs from dim0 on. */
static inline void vs_push(const struct rd_renderer *r, struct vertex_samples *v, size_t n,
			   size_t i, uint32_t dim0)
{
	const struct rd_raybuf *rb = &r->rb;
	v->ph[n] = rb->phash[i];
	v->index[n] = path_index(r, rb->sample[i] - 1);
	v->rindex[n] = rb->rindex[i];
	v->dim0[n] = dim0;
}

/* Draws npairs pairs for v's n entries into out (rows of CHUNK). */
static void vs_draw(const struct rd_renderer *r, struct vertex_samples *v, size_t n, int npairs,
		    float *out)
{
	for (size_t k = n; k & 7u; k++) /* the vector tail reads them */
		v->ph[k] = v->index[k] = v->rindex[k] = v->dim0[k] = 0;
	rd_sampler_pairs_n(r->set.sampler, n, v->ph, v->index, v->rindex, v->dim0, npairs, out,
			   CHUNK);
}

/* --- stage: shade one hit --- */

/* The flat Lambert kernel: no textures, no vertex normals, no BSDF
 * dispatch (the Cornell box and every matte scene). */

/* A camera ray's first-hit AOVs at a flat Lambert hit p. */
static inline void lambert_aov(struct rd_renderer *r, size_t i, const struct rd_material *m,
			       rd_vec3 p)
{
	const struct rd_raybuf *rb = &r->rb;
	rd_vec3 n = r->scene->tri_shade[rb->hit_prim[i]].n;
	int front = rd_v3_dot(rd_raybuf_dir(rb, i), n) < 0;
	rd_accum_add_aov(&r->accum, rb->pixel[i], m->albedo, front ? n : rd_v3_neg(n),
			 rd_v3_len(rd_v3_sub(p, rd_raybuf_org(rb, i))));
}

static void shade_lambert(struct rd_renderer *r, size_t i, struct chunk_state *cs,
			  const struct rd_material *m, rd_vec3 p, const float *vs)
{
	struct rd_raybuf *rb = &r->rb;
	const struct rd_scene *s = r->scene;
	uint32_t prim = rb->hit_prim[i], depth = rb->depth[i];
	rd_vec3 beta = rd_raybuf_beta(rb, i), dir = rd_raybuf_dir(rb, i);
	rd_vec3 org = rd_raybuf_org(rb, i);
	int camera = rb->flags[i] & RD_PATH_CAMERA;

	rd_vec3 n = s->tri_shade[prim].n;
	int front = rd_v3_dot(dir, n) < 0;

	if (camera)
		lambert_aov(r, i, m, p);

	/* Emission, MIS-weighted against the light sampler that could have
	 * found it from the previous vertex */
	if ((m->radiance.x > 0 || m->radiance.y > 0 || m->radiance.z > 0) &&
	    (front || m->two_sided)) {
		float w = 1.0f;
		int32_t light = s->tri_shade[prim].light;
		if (!camera && !(rb->flags[i] & RD_PATH_SPECULAR) && light >= 0) {
			float pl = rd_light_pdf(s, r->tree, (size_t)light, org, p);
			w = emission_weight(r, rb->pdf_bsdf[i], pl);
		}
		rd_raybuf_add_rad(rb, i, rd_v3_scale(rd_v3_mul(beta, m->radiance), w));
	}

	/* Bounce limit: at most max_bounces + 1 reflections, so the vertex
	 * after that only adds its emission */
	if ((r->set.max_bounces >= 0 && depth > (uint32_t)r->set.max_bounces) ||
	    !(rd_v3_maxc(m->albedo) > 0)) {
		rb->flags[i] = RD_PATH_DONE;
		return;
	}

	rd_vec3 ns = front ? n : rd_v3_neg(n);
	rd_vec3 po = offset_point(r, p, ns);
	rd_vec3 f = rd_v3_scale(m->albedo, 1.0f / 3.14159265358979f);
	uint8_t flags = RD_PATH_ALIVE;
	/* the vertex's sample values, drawn for the whole chunk (step_chunk) */
	float pick[2] = {VS(vs, 2, 0), VS(vs, 2, 1)}, u[2] = {VS(vs, 0, 0), VS(vs, 0, 1)};
	float ub[2] = {VS(vs, 1, 0), VS(vs, 1, 1)};

	/* Next-event estimation */
	if (s->nlights && r->set.lights != RD_LIGHTS_BSDF) {
		struct rd_light_sample ls;
		if (rd_light_sample(s, r->tree, po, pick[0], u[0], u[1], &ls)) {
			float cs_ = rd_v3_dot(ls.wi, ns);
			if (cs_ > 0) {
				float w = nee_weight(r, ls.delta, ls.pdf, cs_ / 3.14159265358979f);
				rd_vec3 c = rd_v3_scale(rd_v3_mul(rd_v3_mul(beta, f), ls.radiance),
							cs_ * w / ls.pdf);
				if (rd_v3_maxc(c) > 0) {
					rd_raybuf_set_shadow(rb, i, po, ls.wi, ls.dist * (1.0f - 1e-4f), c);
					flags |= RD_PATH_SHADOW;
					cs->c.shadow_rays++;
					if (r->rec)
						record(r, po, ls.wi, 0, ls.dist * (1.0f - 1e-4f), 2);
				}
			}
		}
	}

	/* BSDF sampling: Lambert, cosine-weighted, so f cos / pdf = albedo */
	rd_vec3 loc = rd_sample_cosine_hemisphere(ub[0], ub[1]), t, b;
	rd_v3_basis(ns, &t, &b);
	rd_vec3 wo = rd_v3_add(rd_v3_add(rd_v3_scale(t, loc.x), rd_v3_scale(b, loc.y)),
			       rd_v3_scale(ns, loc.z));
	float pdf = rd_sample_cosine_pdf(loc.z);
	beta = rd_v3_mul(beta, m->albedo);

	/* Russian roulette (unbiased: survivors are divided by the survival
	 * probability), as Cycles does it: sqrt of the largest throughput */
	if (r->set.rr_depth >= 0 && depth + 1 >= (uint32_t)r->set.rr_depth) {
		float q = rd_minf(sqrtf(rd_v3_maxc(beta)), 1.0f);
		if (!(pick[1] < q)) {
			rb->flags[i] = (uint8_t)(RD_PATH_DONE | (flags & RD_PATH_SHADOW));
			return;
		}
		beta = rd_v3_scale(beta, 1.0f / q);
	}
	if (!(pdf > 0)) {
		rb->flags[i] = (uint8_t)(RD_PATH_DONE | (flags & RD_PATH_SHADOW));
		return;
	}
	rd_raybuf_set_beta(rb, i, beta);
	/* the cone's width at this hit, before set_ray resets tfar to inf */
	if (r->cones)
		cone_bounce(rb, i, RD_CONE_DIFFUSE);
	rd_raybuf_set_ray(rb, i, po, wo, 0.0f, INFINITY);
	rb->pdf_bsdf[i] = pdf;
	rb->depth[i] = depth + 1;
	rb->flags[i] = flags;
}

/* --- stage: flat Lambert hits eight at a time --- */

/* shade_lambert for a group of up to eight hits, its arithmetic in AVX
 * lanes written as the scalar expressions (GCC vector extensions), so each
 * lane performs the scalar kernel's float operations, in its order, on the
 * same operands: the same roundings. No FMA: target("avx2") does not
 * enable it, so nothing contracts (the default build has none either).
 * maxps/minps return the second operand for NaN and equal values, as
 * rd_maxf/rd_minf do; negation, fabsf and copysignf are bit operations in
 * both; both sides of the concentric map's and the power heuristic's
 * branches are computed and selected. What is rare, or calls out, stays
 * per lane: emission and its MIS weight, rd_light_sample, cones. The AOVs
 * of camera hits were added in list order before (shade_hits8). AVX2 and
 * not AVX alone: GCC turns blendvps into a select on the mask's sign,
 * which without 256-bit integer compares it did lane by lane in scalar
 * code. Every gather is scalar loads (no vgatherdps): the instruction
 * counts say what the loads cost. */
#define L8_TGT __attribute__((target("avx2")))
#define L8_INL L8_TGT static inline __attribute__((always_inline))

typedef float v8f __attribute__((vector_size(32)));
typedef int32_t v8i __attribute__((vector_size(32)));

L8_INL v8f l8_splat(float x) { return _mm256_set1_ps(x); }
L8_INL v8f l8_max(v8f a, v8f b) { return _mm256_max_ps(a, b); } /* rd_maxf */
L8_INL v8f l8_min(v8f a, v8f b) { return _mm256_min_ps(a, b); } /* rd_minf */
L8_INL v8f l8_sqrt(v8f a) { return _mm256_sqrt_ps(a); }
L8_INL v8f l8_abs(v8f a) { return (v8f)((v8i)a & INT32_MAX); }
/* m ? a : b, lane by lane */
L8_INL v8f l8_sel(v8i m, v8f a, v8f b) { return _mm256_blendv_ps(b, a, (v8f)m); }
L8_INL unsigned l8_bits(v8i m) { return (unsigned)_mm256_movemask_ps((v8f)m); }
/* the lanes of bit mask b as a vector mask */
L8_INL v8i l8_mask(unsigned b)
{
	const v8i bit = {1, 2, 4, 8, 16, 32, 64, 128};
	return (((v8i){0} + (int32_t)b) & bit) == bit;
}

/* Lane l: a[idx[l]]; or the float at byte offset off of *p[l] */
L8_INL v8f l8_gather(const float *a, const uint32_t *idx)
{
	return _mm256_setr_ps(a[idx[0]], a[idx[1]], a[idx[2]], a[idx[3]], a[idx[4]], a[idx[5]],
			      a[idx[6]], a[idx[7]]);
}
#define L8_AT(p, l, off) (*(const float *)((const char *)(p)[l] + (off)))
#define L8_GATHER_AT(p, off)                                                                  \
	_mm256_setr_ps(L8_AT(p, 0, off), L8_AT(p, 1, off), L8_AT(p, 2, off), L8_AT(p, 3, off), \
		       L8_AT(p, 4, off), L8_AT(p, 5, off), L8_AT(p, 6, off), L8_AT(p, 7, off))

/* A row of the group from array a: eight consecutive floats at idx[0]
 * when the lanes are consecutive (run), else gathered. */
L8_INL v8f l8_row(const float *a, const uint32_t *idx, int run)
{
	if (run)
		return _mm256_loadu_ps(a + idx[0]);
	return l8_gather(a, idx);
}

/* Stores the lanes of v in mask m (bits mb) to a[i0 + l]. */
L8_INL void l8_put(float *a, uint32_t i0, v8i m, unsigned mb, v8f v)
{
	if (mb == 0xffu)
		_mm256_storeu_ps(a + i0, v);
	else
		_mm256_maskstore_ps(a + i0, (__m256i)m, v);
}

/* rd_sample_power_heuristic, both branches selected */
L8_INL v8f l8_power_heuristic(v8f pa, v8f pb)
{
	pa = (v8f)((v8i)pa & (pa > 0.0f));
	pb = (v8f)((v8i)pb & (pb > 0.0f));
	v8i gt = pa > pb;
	v8f r = l8_sel(gt, pb, pa) / l8_sel(gt, pa, pb);
	v8f w = l8_sel(gt, 1.0f / (1.0f + r * r), r * r / (1.0f + r * r));
	return l8_sel(pa == pb, l8_splat(0.5f), w);
}

/* rd_sample_cosine_hemisphere of (u1, u2): the concentric disk with phi
 * = t or pi/2 - t (|t| <= pi/4), (0, 0) at the centre */
L8_INL void l8_cosine_hemisphere(v8f u1, v8f u2, v8f *x, v8f *y, v8f *z)
{
	v8f a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
	v8i big = l8_abs(a) > l8_abs(b);
	v8f rad = l8_sel(big, a, b);
	v8f phi = (0.25f * RD_SAMPLE_PI) * (l8_sel(big, b, a) / rad);
	v8f t2 = phi * phi;
	v8f sn = phi * (1.0f + t2 * (-1.0f / 6 + t2 * (1.0f / 120 + t2 * (-1.0f / 5040 +
									t2 * (1.0f / 362880)))));
	v8f cn = 1.0f + t2 * (-0.5f + t2 * (1.0f / 24 + t2 * (-1.0f / 720 + t2 * (1.0f / 40320))));
	v8i centre = (a == 0.0f) & (b == 0.0f);
	v8f lx = (v8f)(~centre & (v8i)(rad * l8_sel(big, cn, sn)));
	v8f ly = (v8f)(~centre & (v8i)(rad * l8_sel(big, sn, cn)));
	v8f lr = l8_min(l8_sqrt(lx * lx + ly * ly), l8_splat(1.0f));
	*x = lx;
	*y = ly;
	*z = l8_sqrt((1.0f - lr) * (1.0f + lr));
}

/* The throughput b times the albedo a (the Lambert sample's weight),
 * then Russian roulette where rrl plays: survival q = min(sqrt(max c),
 * 1) (eta 1), c divided by q, and the lanes that die (u, pair 2's second
 * value, not below q). Into *c; returns the dying lanes. */
L8_INL v8i l8_roulette(v8f bx, v8f by, v8f bz, v8f ax, v8f ay, v8f az, v8i rrl, v8f u, v8f *cx,
		       v8f *cy, v8f *cz)
{
	v8f x = bx * ax, y = by * ay, z = bz * az;
	v8f q = l8_min(l8_sqrt(l8_max(x, l8_max(y, z))), l8_splat(1.0f));
	v8f iq = 1.0f / q;
	*cx = l8_sel(rrl, x * iq, x);
	*cy = l8_sel(rrl, y * iq, y);
	*cz = l8_sel(rrl, z * iq, z);
	return rrl & ~(u < q);
}

/* Stores the shadow rays of the lanes in shb (mask sh): a masked vector
 * store where the group's slots are a run, else lane by lane. */
L8_INL void l8_put_shadow(struct rd_raybuf *rb, const uint32_t *sl, int run, v8i sh,
			  unsigned shb, v8f ox, v8f oy, v8f oz, v8f dx, v8f dy, v8f dz, v8f tf,
			  v8f lr, v8f lg, v8f lb)
{
	if (run) {
		uint32_t i0 = sl[0];
		l8_put(rb->sh_org_x, i0, sh, shb, ox);
		l8_put(rb->sh_org_y, i0, sh, shb, oy);
		l8_put(rb->sh_org_z, i0, sh, shb, oz);
		l8_put(rb->sh_dir_x, i0, sh, shb, dx);
		l8_put(rb->sh_dir_y, i0, sh, shb, dy);
		l8_put(rb->sh_dir_z, i0, sh, shb, dz);
		l8_put(rb->sh_tfar, i0, sh, shb, tf);
		l8_put(rb->sh_r, i0, sh, shb, lr);
		l8_put(rb->sh_g, i0, sh, shb, lg);
		l8_put(rb->sh_b, i0, sh, shb, lb);
		return;
	}
	for (unsigned e = shb; e; e &= e - 1) {
		int l = __builtin_ctz(e);
		size_t i = sl[l];
		rb->sh_org_x[i] = ox[l];
		rb->sh_org_y[i] = oy[l];
		rb->sh_org_z[i] = oz[l];
		rb->sh_dir_x[i] = dx[l];
		rb->sh_dir_y[i] = dy[l];
		rb->sh_dir_z[i] = dz[l];
		rb->sh_tfar[i] = tf[l];
		rb->sh_r[i] = lr[l];
		rb->sh_g[i] = lg[l];
		rb->sh_b[i] = lb[l];
	}
}

/* The end of a group's step: the cones of the paths that go on (first:
 * cone_bounce reads the hit's tfar), their new throughput, ray (origin
 * q, direction w, tnear 0, tfar +inf), pdf and depth, and every lane's
 * flags (alive or done, with its pending shadow ray). */
L8_INL void l8_finish(struct rd_renderer *r, const uint32_t *sl, const uint32_t *dep, int n,
		      int run, v8i alive, unsigned aliveb, unsigned shb, v8f cx, v8f cy, v8f cz,
		      v8f qx, v8f qy, v8f qz, v8f wx, v8f wy, v8f wz, v8f pdf)
{
	struct rd_raybuf *rb = &r->rb;
	if (r->cones)
		for (unsigned e = aliveb; e; e &= e - 1)
			cone_bounce(rb, sl[__builtin_ctz(e)], RD_CONE_DIFFUSE);
	if (run) {
		uint32_t i0 = sl[0];
		if (aliveb) {
			l8_put(rb->beta_r, i0, alive, aliveb, cx);
			l8_put(rb->beta_g, i0, alive, aliveb, cy);
			l8_put(rb->beta_b, i0, alive, aliveb, cz);
			l8_put(rb->org_x, i0, alive, aliveb, qx);
			l8_put(rb->org_y, i0, alive, aliveb, qy);
			l8_put(rb->org_z, i0, alive, aliveb, qz);
			l8_put(rb->dir_x, i0, alive, aliveb, wx);
			l8_put(rb->dir_y, i0, alive, aliveb, wy);
			l8_put(rb->dir_z, i0, alive, aliveb, wz);
			l8_put(rb->tnear, i0, alive, aliveb, l8_splat(0.0f));
			l8_put(rb->tfar, i0, alive, aliveb, l8_splat(INFINITY));
			l8_put(rb->pdf_bsdf, i0, alive, aliveb, pdf);
		}
		for (int l = 0; l < 8; l++) {
			uint8_t shadow = (uint8_t)(((shb >> l) & 1u) ? RD_PATH_SHADOW : 0);
			if ((aliveb >> l) & 1u) {
				rb->depth[i0 + (uint32_t)l] = dep[l] + 1;
				rb->flags[i0 + (uint32_t)l] = (uint8_t)(RD_PATH_ALIVE | shadow);
			} else {
				rb->flags[i0 + (uint32_t)l] = (uint8_t)(RD_PATH_DONE | shadow);
			}
		}
		return;
	}
	for (int l = 0; l < n; l++) {
		uint8_t shadow = (uint8_t)(((shb >> l) & 1u) ? RD_PATH_SHADOW : 0);
		size_t i = sl[l];
		if (!((aliveb >> l) & 1u)) {
			rb->flags[i] = (uint8_t)(RD_PATH_DONE | shadow);
			continue;
		}
		rb->beta_r[i] = cx[l];
		rb->beta_g[i] = cy[l];
		rb->beta_b[i] = cz[l];
		rb->org_x[i] = qx[l];
		rb->org_y[i] = qy[l];
		rb->org_z[i] = qz[l];
		rb->dir_x[i] = wx[l];
		rb->dir_y[i] = wy[l];
		rb->dir_z[i] = wz[l];
		rb->tnear[i] = 0.0f;
		rb->tfar[i] = INFINITY;
		rb->pdf_bsdf[i] = pdf[l];
		rb->depth[i] = dep[l] + 1;
		rb->flags[i] = (uint8_t)(RD_PATH_ALIVE | shadow);
	}
}

/* A group of flat Lambert hits: per lane its slot, its entry k in the
 * step's list (its sample values are at vs.u + k), its depth, triangle
 * and material. */
struct lambert8_group {
	uint32_t slot[8], k[8], depth[8];
	const struct rd_tri_shade *ts[8];
	const struct rd_material *m[8];
};

/* What both group kernels start from: lanes past n padded with lane 0's
 * (computed, never written), whether the slots are a run of eight, the
 * ray direction, the hit point (shade_hit's org + dir t), whether the
 * front side was hit, and the triangle's normal on the side hit. */
struct l8_hit {
	int run;
	v8f dx, dy, dz, px, py, pz, nx, ny, nz;
	v8i front;
};

L8_INL struct l8_hit l8_group_hit(const struct rd_raybuf *rb, struct lambert8_group *g, int n)
{
	const uint32_t *sl = g->slot;
	const struct rd_tri_shade *const *ts = g->ts;
	struct l8_hit h;
	for (int l = n; l < 8; l++) {
		g->slot[l] = g->slot[0];
		g->k[l] = g->k[0];
		g->depth[l] = g->depth[0];
		g->ts[l] = g->ts[0];
		g->m[l] = g->m[0];
	}
	/* consecutive slots are consecutive entries of the list too, which
	 * is in slot order */
	int run = h.run = n == 8 && sl[7] - sl[0] == 7;
	v8f t = l8_row(rb->tfar, sl, run);
	v8f dx = l8_row(rb->dir_x, sl, run), dy = l8_row(rb->dir_y, sl, run);
	v8f dz = l8_row(rb->dir_z, sl, run);
	v8f px = l8_row(rb->org_x, sl, run) + dx * t, py = l8_row(rb->org_y, sl, run) + dy * t;
	v8f pz = l8_row(rb->org_z, sl, run) + dz * t;
	v8f nx = L8_GATHER_AT(ts, offsetof(struct rd_tri_shade, n.x));
	v8f ny = L8_GATHER_AT(ts, offsetof(struct rd_tri_shade, n.y));
	v8f nz = L8_GATHER_AT(ts, offsetof(struct rd_tri_shade, n.z));
	v8i front = dx * nx + dy * ny + dz * nz < 0.0f;
	h.dx = dx, h.dy = dy, h.dz = dz, h.px = px, h.py = py, h.pz = pz;
	h.front = front;
	h.nx = l8_sel(front, nx, -nx), h.ny = l8_sel(front, ny, -ny), h.nz = l8_sel(front, nz, -nz);
	return h;
}

/* A light sample from point o for each lane in cb (the others zeroed),
 * with the lane's pairs 0 and 2 (vsu + its list entry); returns the
 * lanes that got one. The lanes of `above` add nothing from below the
 * plane of their unit normal n (rd_light_sample8). */
L8_INL unsigned l8_light_samples(const struct rd_renderer *r, const struct lambert8_group *g,
				 unsigned cb, const float *vsu, v8f ox, v8f oy, v8f oz,
				 v8f nx, v8f ny, v8f nz, unsigned above,
				 struct rd_light_lanes *ls)
{
	/* (rd_light_sample8 loads all eight lanes of each: the others are 0) */
	_Alignas(32) float o[3][8], nv[3][8], up[8] = {0}, u1[8] = {0}, u2[8] = {0};
	memcpy(o[0], &ox, sizeof(ox));
	memcpy(o[1], &oy, sizeof(oy));
	memcpy(o[2], &oz, sizeof(oz));
	/* a sun wholly below the lanes' planes adds nothing: not sampled */
	if (r->scene->nsuns) {
		memcpy(nv[0], &nx, sizeof(nx));
		memcpy(nv[1], &ny, sizeof(ny));
		memcpy(nv[2], &nz, sizeof(nz));
	} else {
		above = 0;
	}
	for (unsigned e = cb; e; e &= e - 1) {
		int l = __builtin_ctz(e);
		const float *u = vsu + g->k[l];
		up[l] = VS(u, 2, 0);
		u1[l] = VS(u, 0, 0);
		u2[l] = VS(u, 0, 1);
	}
	/* rd_light_sample lane by lane, to the bit; rectangles eight at a
	 * time */
	return rd_light_sample8_avx2(r->scene, r->tree, o[0], o[1], o[2], nv[0], nv[1], nv[2],
				     above & cb, up, u1, u2, cb, ls);
}

/* The emission of the lanes in eb that hit an emitter, each per lane and
 * MIS-weighted against the light sampler that could have found it from
 * the ray's origin (the last vertex: the group kernels take no hit past a
 * cut-out), unless seen by a camera or specular ray; fronts: the lanes
 * that hit the front side. */
L8_INL void l8_emission(struct rd_renderer *r, const struct lambert8_group *g, unsigned eb,
			unsigned fronts, v8f px, v8f py, v8f pz, v8f bx, v8f by, v8f bz)
{
	struct rd_raybuf *rb = &r->rb;
	for (unsigned e = eb; e; e &= e - 1) {
		int l = __builtin_ctz(e);
		size_t i = g->slot[l];
		const struct rd_material *m = g->m[l];
		if (!((fronts >> l) & 1u) && !m->two_sided)
			continue;
		float w = 1.0f;
		int32_t light = g->ts[l]->light;
		if (!(rb->flags[i] & (RD_PATH_CAMERA | RD_PATH_SPECULAR)) && light >= 0) {
			float pl = rd_light_pdf(r->scene, r->tree, (size_t)light,
						rd_raybuf_org(rb, i), rd_v3(px[l], py[l], pz[l]));
			w = emission_weight(r, rb->pdf_bsdf[i], pl);
		}
		rd_raybuf_add_rad(rb, i, rd_v3_scale(rd_v3_mul(rd_v3(bx[l], by[l], bz[l]),
							       m->radiance), w));
	}
}

/* Shades the group's first n lanes (1..8); lanes past n are padded with
 * lane 0's, computed and never written. */
L8_TGT __attribute__((noinline)) static void shade_lambert8(struct rd_renderer *r,
							     struct chunk_state *cs,
							     struct lambert8_group *g, int n,
							     const float *vsu)
{
	struct rd_raybuf *rb = &r->rb;
	const struct rd_scene *s = r->scene;
	const struct rd_render_settings *set = &r->set;
	const uint32_t *sl = g->slot, *ks = g->k, *dep = g->depth;
	const struct rd_material *const *mt = g->m;
	const unsigned lanes = (1u << n) - 1;
	const v8f zero = l8_splat(0.0f), one = l8_splat(1.0f);

	/* The hit point (shade_hit), its side, the offset point
	 * (rd_trace_offset) */
	struct l8_hit h = l8_group_hit(rb, g, n);
	int run = h.run;
	v8f px = h.px, py = h.py, pz = h.pz;
	v8i front = h.front;
	v8f sx = h.nx, sy = h.ny, sz = h.nz;
	v8f off = 1e-5f * (rd_minf(r->offset_scale, 1.0f) +
			   l8_max(l8_abs(px), l8_max(l8_abs(py), l8_abs(pz))));
	v8f qx = px + sx * off, qy = py + sy * off, qz = pz + sz * off;

	/* The material: emitters, reflecting albedos, f = albedo / pi */
	v8f ax = L8_GATHER_AT(mt, offsetof(struct rd_material, albedo.x));
	v8f ay = L8_GATHER_AT(mt, offsetof(struct rd_material, albedo.y));
	v8f az = L8_GATHER_AT(mt, offsetof(struct rd_material, albedo.z));
	v8i emits = ((v8f)L8_GATHER_AT(mt, offsetof(struct rd_material, radiance.x)) > 0.0f) |
		    ((v8f)L8_GATHER_AT(mt, offsetof(struct rd_material, radiance.y)) > 0.0f) |
		    ((v8f)L8_GATHER_AT(mt, offsetof(struct rd_material, radiance.z)) > 0.0f);
	v8i reflects = l8_max(ax, l8_max(ay, az)) > 0.0f;
	v8f fx = ax * (1.0f / 3.14159265358979f), fy = ay * (1.0f / 3.14159265358979f);
	v8f fz = az * (1.0f / 3.14159265358979f);

	/* The bounce limit and Russian roulette's depth test, on the depths
	 * as floats: they are below 2^16 here, the thresholds clamped to
	 * 2^20, so both compare exactly */
	v8i di;
	memcpy(&di, dep, sizeof(di));
	v8f df = __builtin_convertvector(di, v8f);
	int mb = set->max_bounces < (1 << 20) ? set->max_bounces : (1 << 20);
	int rd = set->rr_depth < (1 << 20) ? set->rr_depth : (1 << 20);
	v8i cont = reflects & ~(df > (mb < 0 ? INFINITY : (float)mb));
	v8i rrl = df >= (rd < 0 ? INFINITY : (float)(rd - 1)); /* depth + 1 >= rr_depth */

	v8f lx, ly, lz;
	l8_cosine_hemisphere(l8_row(vsu + 2 * CHUNK, ks, run), l8_row(vsu + 3 * CHUNK, ks, run),
			     &lx, &ly, &lz);

	/* wo in the frame rd_v3_basis builds around ns */
	v8f sign = (v8f)(((v8i)sz & INT32_MIN) | (v8i)one); /* copysignf(1, ns.z) */
	v8f ia = -1.0f / (sign + sz);
	v8f bb = sx * sy * ia;
	v8f tx = 1.0f + sign * sx * sx * ia, ty = sign * bb, tz = -sign * sx;
	v8f by_ = sign + sy * sy * ia, bz_ = -sy;
	v8f wx = tx * lx + bb * ly + sx * lz;
	v8f wy = ty * lx + by_ * ly + sy * lz;
	v8f wz = tz * lx + bz_ * ly + sz * lz;
	v8f pdf = l8_max(lz, zero) * RD_SAMPLE_INV_PI;

	/* The throughput times the albedo, divided by the survival
	 * probability q where Russian roulette plays. A path goes on past
	 * the bounce limit and the roulette with a positive pdf. */
	v8f bx = l8_row(rb->beta_r, sl, run), by = l8_row(rb->beta_g, sl, run);
	v8f bz = l8_row(rb->beta_b, sl, run);
	v8f cx, cy, cz;
	v8i dies = l8_roulette(bx, by, bz, ax, ay, az, rrl, l8_row(vsu + 5 * CHUNK, ks, run), &cx,
			       &cy, &cz);
	v8i alive = cont & (pdf > 0.0f) & ~dies;
	unsigned fronts = l8_bits(front), contb = l8_bits(cont) & lanes;
	unsigned aliveb = l8_bits(alive) & lanes;

	/* Emission, MIS-weighted as in shade_lambert: few lanes */
	l8_emission(r, g, l8_bits(emits) & lanes, fronts, px, py, pz, bx, by, bz);

	/* Next-event estimation: a light sample per lane, what it adds in
	 * lanes (the weight, the contribution, the shadow ray) */
	unsigned shb = 0;
	if (s->nlights && set->lights != RD_LIGHTS_BSDF && contb) {
		struct rd_light_lanes ls;
		/* a light counts only with cos_ > 0: above the normal */
		unsigned ok = l8_light_samples(r, g, contb, vsu, qx, qy, qz, sx, sy, sz, 0xffu, &ls);
#define L8_LS(f) ((v8f)_mm256_loadu_ps(ls.f))
		v8f wix = L8_LS(wi[0]), wiy = L8_LS(wi[1]), wiz = L8_LS(wi[2]), lpdf = L8_LS(pdf);
		v8f cos_ = wix * sx + wiy * sy + wiz * sz;
		v8f w = one;
		if (ok && set->lights != RD_LIGHTS_NEE) {
			v8i delta;
			memcpy(&delta, ls.delta, sizeof(delta));
			w = l8_sel(delta != 0, one,
				   l8_power_heuristic(lpdf, cos_ / 3.14159265358979f));
		}
		v8f k = cos_ * w / lpdf;
		v8f lx_ = bx * fx * L8_LS(radiance[0]) * k, ly_ = by * fy * L8_LS(radiance[1]) * k;
		v8f lz_ = bz * fz * L8_LS(radiance[2]) * k;
		v8i sh = l8_mask(ok) & (cos_ > 0.0f) & (l8_max(lx_, l8_max(ly_, lz_)) > 0.0f);
		v8f tf = L8_LS(dist) * (1.0f - 1e-4f);
#undef L8_LS
		shb = l8_bits(sh);
		cs->c.shadow_rays += (uint64_t)__builtin_popcount(shb);
		l8_put_shadow(rb, sl, run, sh, shb, qx, qy, qz, wix, wiy, wiz, tf, lx_, ly_, lz_);
	}

	l8_finish(r, sl, dep, n, run, alive, aliveb, shb, cx, cy, cz, qx, qy, qz, wx, wy, wz, pdf);
}

/* --- stage: smooth Lambert hits eight at a time --- */

/* The BSDF rd_surface_material makes of plastic m with base colour
 * (ax, ay, az) (its albedo times the texture's), roughness untextured */
static inline struct rd_bsdf l8_plastic_bsdf(const struct rd_material *m, float ax, float ay,
					     float az)
{
	struct rd_bsdf b;
	b.kind = RD_BSDF_PLASTIC;
	b.albedo = rd_v3(ax, ay, az);
	b.alpha = m->roughness * m->roughness;
	b.eta = m->eta;
	b.k = m->k;
	b.ior = m->ior;
	b.tint = rd_v3(1, 1, 1);
	return b;
}

/* shade_general for a group of up to eight hits on plain Lambert
 * materials (no textures, opaque) whose triangles carry vertex normals
 * (no cut-out, no pass-through before): what rd_surface_init computes
 * there (the interpolated shading normal on the hit side, its frame),
 * rd_bsdf_eval and rd_bsdf_sample's Lambert lobe with the dispatch's
 * checks, the geometric-normal side tests, the shadow ray re-aimed from
 * the offset point, roulette, all written as shade_general's scalar
 * expressions in lanes (see shade_lambert8 for why the bits agree).
 * rd_bsdf_sample's eta is 1 for Lambert: roulette's maxc * eta * eta is
 * maxc exactly. Per lane: emission and its MIS weight, rd_light_sample,
 * cones. Camera hits with AOVs stay general (shade_hits8): their normal
 * is the shading normal, added in list order. */
L8_INL void smooth8(struct rd_renderer *r, struct chunk_state *cs, struct lambert8_group *g, int n,
		    const float *vsu, int tex, int plastic)
{
	struct rd_raybuf *rb = &r->rb;
	const struct rd_scene *s = r->scene;
	const struct rd_render_settings *set = &r->set;
	const uint32_t *sl = g->slot, *ks = g->k, *dep = g->depth;
	const struct rd_tri_shade *const *ts = g->ts;
	const struct rd_material *const *mt = g->m;
	const unsigned lanes = (1u << n) - 1;
	const v8f zero = l8_splat(0.0f), one = l8_splat(1.0f), inv_pi = l8_splat(RD_SAMPLE_INV_PI);

	/* The hit point, the side hit, the geometric normal on that side */
	struct l8_hit h = l8_group_hit(rb, g, n);
	int run = h.run;
	v8f dx = h.dx, dy = h.dy, dz = h.dz, px = h.px, py = h.py, pz = h.pz;
	v8i front = h.front;
	v8f gx = h.nx, gy = h.ny, gz = h.nz;
	v8f sx, sy, sz, ax, ay, az;
	v8i emits;

	if (tex || plastic) {
		/* Textured Lambert and plastic: each lane's surface (uv, vertex and mapped
		 * normals) and base colour as shade_general takes them
		 * (rd_surface_init_material), the rest in lanes */
		_Alignas(32) float sn[3][8], sa[3][8], dir[3][8], bu[8], bv[8], cw[8];
		uint32_t prim[8];
		for (int l = 0; l < 8; l++)
			prim[l] = rb->hit_prim[sl[l]]; /* padding: lane 0's */
		memcpy(dir[0], &dx, 32), memcpy(dir[1], &dy, 32), memcpy(dir[2], &dz, 32);
		v8f bu8 = l8_row(rb->hit_u, sl, run), bv8 = l8_row(rb->hit_v, sl, run);
		v8f cw8 = r->cones ? l8_row(rb->cone_w, sl, run) +
					     l8_row(rb->cone_s, sl, run) * l8_row(rb->tfar, sl, run)
				   : zero;
		memcpy(bu, &bu8, 32), memcpy(bv, &bv8, 32), memcpy(cw, &cw8, 32);
		unsigned lanes8 = rd_surface_lambert_tex8(s, prim, mt, bu, bv,
							  (const float(*)[8])dir, cw, sn, sa);
		for (int l = 0; l < 8; l++) {
			int k = l < n ? l : 0; /* padding: lane 0's */
			size_t i = sl[k];
			if ((lanes8 >> l) & 1u)
				continue;
			struct rd_surface sf;
			struct rd_bsdf bsdf;
			rd_vec3 le;
			float alpha;
			rd_surface_init_material(&sf, s, rb->hit_prim[i], rd_v3(px[k], py[k], pz[k]),
						 rb->hit_u[i], rb->hit_v[i], rd_v3(dx[k], dy[k], dz[k]),
						 r->cones ? cone_width_at_hit(rb, i) : 0.0f, mt[k],
						 VS(vsu + ks[k], 3, 0), &bsdf, &le, &alpha);
			sn[0][l] = sf.ns.x, sn[1][l] = sf.ns.y, sn[2][l] = sf.ns.z;
			sa[0][l] = bsdf.albedo.x, sa[1][l] = bsdf.albedo.y, sa[2][l] = bsdf.albedo.z;
		}
		/* ng: the hit side's triangle normal, as surface_init's */
		memcpy(&sx, sn[0], 32), memcpy(&sy, sn[1], 32), memcpy(&sz, sn[2], 32);
		memcpy(&ax, sa[0], 32), memcpy(&ay, sa[1], 32), memcpy(&az, sa[2], 32);
		emits = (v8i){0}; /* takes_tex, takes_plastic: no emitters */
	} else {
	/* rd_surface_init's shading normal: the vertex normals interpolated,
	 * normalised and turned to ng's side; ng where that fails */
	v8f bu = l8_row(rb->hit_u, sl, run), bv = l8_row(rb->hit_v, sl, run);
	v8f w0 = 1.0f - bu - bv;
	_Alignas(32) float vn[3][3][8];
	for (int l = 0; l < 8; l++)
		for (int c = 0; c < 3; c++) {
			const float *a = s->normals + 3 * (size_t)ts[l]->idx[c];
			vn[c][0][l] = a[0];
			vn[c][1][l] = a[1];
			vn[c][2][l] = a[2];
		}
	v8f vx, vy, vz, n0, n1, n2;
	memcpy(&n0, vn[0][0], 32), memcpy(&n1, vn[1][0], 32), memcpy(&n2, vn[2][0], 32);
	vx = w0 * n0 + bu * n1 + bv * n2;
	memcpy(&n0, vn[0][1], 32), memcpy(&n1, vn[1][1], 32), memcpy(&n2, vn[2][1], 32);
	vy = w0 * n0 + bu * n1 + bv * n2;
	memcpy(&n0, vn[0][2], 32), memcpy(&n1, vn[1][2], 32), memcpy(&n2, vn[2][2], 32);
	vz = w0 * n0 + bu * n1 + bv * n2;
	v8f vl = l8_sqrt(vx * vx + vy * vy + vz * vz);
	v8i good = (vl > 1e-12f) & (vl - vl == 0.0f); /* isfinite */
	v8f il = 1.0f / vl;
	vx = vx * il, vy = vy * il, vz = vz * il;
	v8i flip = vx * gx + vy * gy + vz * gz < 0.0f;
	sx = l8_sel(good, l8_sel(flip, -vx, vx), gx);
	sy = l8_sel(good, l8_sel(flip, -vy, vy), gy);
	sz = l8_sel(good, l8_sel(flip, -vz, vz), gz);
	ax = L8_GATHER_AT(mt, offsetof(struct rd_material, albedo.x));
	ay = L8_GATHER_AT(mt, offsetof(struct rd_material, albedo.y));
	az = L8_GATHER_AT(mt, offsetof(struct rd_material, albedo.z));
	emits = ((v8f)L8_GATHER_AT(mt, offsetof(struct rd_material, radiance.x)) > 0.0f) |
		((v8f)L8_GATHER_AT(mt, offsetof(struct rd_material, radiance.y)) > 0.0f) |
		((v8f)L8_GATHER_AT(mt, offsetof(struct rd_material, radiance.z)) > 0.0f);
	}

	/* its frame (rd_v3_basis), wo in it (rd_surface_to_local) */
	v8f sign = (v8f)(((v8i)sz & INT32_MIN) | (v8i)one); /* copysignf(1, ns.z) */
	v8f ia = -1.0f / (sign + sz);
	v8f bb = sx * sy * ia;
	v8f tx = 1.0f + sign * sx * sx * ia, ty = sign * bb, tz = -sign * sx;
	v8f bx_ = bb, by_ = sign + sy * sy * ia, bz_ = -sy;
	v8f mx = -dx, my = -dy, mz = -dz;
	v8f wox = mx * tx + my * ty + mz * tz, woy = mx * bx_ + my * by_ + mz * bz_;
	v8f woz = mx * sx + my * sy + mz * sz;

	/* The offset of rd_trace_offset at p, along +-ng */
	v8f off = 1e-5f * (rd_minf(r->offset_scale, 1.0f) +
			   l8_max(l8_abs(px), l8_max(l8_abs(py), l8_abs(pz))));

	/* The material: emitters, the Lambert albedo clamped to [0, 1]
	 * (v3_clamp01: NaN to 0), f = albedo / pi */
	/* plastic: the base colour as rd_surface_material gives it (the BSDF
	 * clamps it), and the coat reflects whatever the base */
	v8f rax = ax, ray = ay, raz = az;
	ax = l8_sel(ax > 0.0f, l8_sel(ax < 1.0f, ax, one), zero);
	ay = l8_sel(ay > 0.0f, l8_sel(ay < 1.0f, ay, one), zero);
	az = l8_sel(az > 0.0f, l8_sel(az < 1.0f, az, one), zero);
	/* a black albedo: no light sample adds anything (f = 0) and no BSDF
	 * sample is taken (its weight is 0) */
	v8i reflects = plastic ? l8_splat(0.0f) == 0.0f : l8_max(ax, l8_max(ay, az)) > 0.0f;

	/* The bounce limit and roulette's depth test, as in shade_lambert8 */
	v8i di;
	memcpy(&di, dep, sizeof(di));
	v8f df = __builtin_convertvector(di, v8f);
	int mb = set->max_bounces < (1 << 20) ? set->max_bounces : (1 << 20);
	int rd = set->rr_depth < (1 << 20) ? set->rr_depth : (1 << 20);
	v8i cont = reflects & ~(df > (mb < 0 ? INFINITY : (float)mb));
	v8i rrl = df >= (rd < 0 ? INFINITY : (float)(rd - 1));

	/* rd_bsdf_sample: Lambert about ns on wo's side, the dispatch's
	 * checks (wo off the plane and finite; pdf > 0 and finite; wi
	 * finite), wi in the world, on the side ng says */
	v8f lx, ly, lz, pdf, wtx = ax, wty = ay, wtz = az; /* Lambert: the weight is the albedo */
	v8i sampled;
	if (plastic) {
		/* the coat or the base, lane by lane (rd_bsdf_sample) */
		_Alignas(32) float o[7][8] = {{0}};
		_Alignas(32) int32_t got[8] = {0};
		for (unsigned e = l8_bits(cont) & lanes; e; e &= e - 1) {
			int l = __builtin_ctz(e);
			const float *u = vsu + ks[l];
			struct rd_bsdf b = l8_plastic_bsdf(mt[l], rax[l], ray[l], raz[l]);
			struct rd_bsdf_sample bs;
			if (!rd_bsdf_sample(&b, rd_v3(wox[l], woy[l], woz[l]), VS(u, 3, 1), VS(u, 1, 0),
					    VS(u, 1, 1), &bs))
				continue;
			got[l] = -1;
			o[0][l] = bs.wi.x, o[1][l] = bs.wi.y, o[2][l] = bs.wi.z;
			o[3][l] = bs.weight.x, o[4][l] = bs.weight.y, o[5][l] = bs.weight.z;
			o[6][l] = bs.pdf;
		}
		memcpy(&lx, o[0], 32), memcpy(&ly, o[1], 32), memcpy(&lz, o[2], 32);
		memcpy(&wtx, o[3], 32), memcpy(&wty, o[4], 32), memcpy(&wtz, o[5], 32);
		memcpy(&pdf, o[6], 32), memcpy(&sampled, got, 32);
	} else {
		l8_cosine_hemisphere(l8_row(vsu + 2 * CHUNK, ks, run),
				     l8_row(vsu + 3 * CHUNK, ks, run), &lx, &ly, &lz);
		v8i up = lz > 0.0f; /* not on the edge of the square */
		lz = l8_sel(woz < 0.0f, -lz, lz);
		pdf = l8_abs(lz) * inv_pi;
		sampled = (woz != 0.0f) & ((wox - wox) + (woy - woy) + (woz - woz) == 0.0f) & up &
			  (pdf > 0.0f) & (pdf - pdf == 0.0f) &
			  ((lx - lx) + (ly - ly) + (lz - lz) == 0.0f);
	}
	v8f wx = tx * lx + bx_ * ly + sx * lz;
	v8f wy = ty * lx + by_ * ly + sy * lz;
	v8f wz = tz * lx + bz_ * ly + sz * lz;
	v8f gs = wx * gx + wy * gy + wz * gz;
	v8i gpos = gs > 0.0f;
	v8i bside = (gpos == (lz > 0.0f)) & (gs != 0.0f);
	v8f qx = px + l8_sel(gpos, gx, -gx) * off, qy = py + l8_sel(gpos, gy, -gy) * off;
	v8f qz = pz + l8_sel(gpos, gz, -gz) * off;

	/* The throughput times the weight (Lambert: the albedo), roulette
	 * (plastic reflects: eta 1) */
	v8f bx = l8_row(rb->beta_r, sl, run), by = l8_row(rb->beta_g, sl, run);
	v8f bz = l8_row(rb->beta_b, sl, run);
	v8f cx, cy, cz;
	v8i dies = l8_roulette(bx, by, bz, wtx, wty, wtz, rrl, l8_row(vsu + 5 * CHUNK, ks, run),
			       &cx, &cy, &cz);
	v8i alive = cont & sampled & bside & ~dies;
	unsigned fronts = l8_bits(front), contb = l8_bits(cont) & lanes;
	unsigned aliveb = l8_bits(alive) & lanes;

	/* Emission, MIS-weighted as in shade_general: few lanes */
	l8_emission(r, g, l8_bits(emits) & lanes, fronts, px, py, pz, bx, by, bz);

	/* Next-event estimation: a light sample per lane from p, the rest
	 * in lanes (the sides, rd_bsdf_eval, the weight, the contribution,
	 * the shadow ray from the offset point, re-aimed at a finite
	 * light's point) */
	unsigned shb = 0;
	if (s->nlights && set->lights != RD_LIGHTS_BSDF && contb) {
		struct rd_light_lanes ls;
		/* with wo not below ns, a light counts only above ng (the
		 * side test and fok): as shade_general's rd_light_sample_above */
		unsigned ok = l8_light_samples(r, g, contb, vsu, px, py, pz, gx, gy, gz,
					       l8_bits(~(woz < 0.0f)), &ls);
#define L8_LS(f) ((v8f)_mm256_loadu_ps(ls.f))
		v8f wix = L8_LS(wi[0]), wiy = L8_LS(wi[1]), wiz = L8_LS(wi[2]), lpdf = L8_LS(pdf);
		v8f liz = wix * sx + wiy * sy + wiz * sz; /* wi.z in the frame */
		v8f ls_g = wix * gx + wiy * gy + wiz * gz;
		v8i lgpos = ls_g > 0.0f;
		v8i lside = (lgpos == (liz > 0.0f)) & (ls_g != 0.0f);
		/* lambert_eval through rd_bsdf_eval: f and pb where wo.z wi.z > 0
		 * and pb is finite, else 0 */
		v8f pb = l8_abs(liz) * inv_pi;
		v8i fok = (woz * liz > 0.0f) & (pb - pb == 0.0f);
		pb = (v8f)(fok & (v8i)pb);
		v8f fx = (v8f)(fok & (v8i)(ax * inv_pi)), fy = (v8f)(fok & (v8i)(ay * inv_pi));
		v8f fz = (v8f)(fok & (v8i)(az * inv_pi));
		if (plastic) {
			/* rd_bsdf_eval lane by lane where the sides let light in
			 * (elsewhere shade_general adds nothing) */
			v8f lix = wix * tx + wiy * ty + wiz * tz, liy = wix * bx_ + wiy * by_ + wiz * bz_;
			_Alignas(32) float o[4][8] = {{0}};
			for (unsigned e = ok & l8_bits(lside); e; e &= e - 1) {
				int l = __builtin_ctz(e);
				struct rd_bsdf b = l8_plastic_bsdf(mt[l], rax[l], ray[l], raz[l]);
				rd_vec3 f = rd_bsdf_eval(&b, rd_v3(wox[l], woy[l], woz[l]),
							 rd_v3(lix[l], liy[l], liz[l]), &o[3][l]);
				o[0][l] = f.x, o[1][l] = f.y, o[2][l] = f.z;
			}
			memcpy(&fx, o[0], 32), memcpy(&fy, o[1], 32), memcpy(&fz, o[2], 32);
			memcpy(&pb, o[3], 32);
		}
		v8f w = one;
		if (ok && set->lights != RD_LIGHTS_NEE) {
			v8i delta;
			memcpy(&delta, ls.delta, sizeof(delta));
			w = l8_sel(delta != 0, one, l8_power_heuristic(lpdf, pb));
		}
		v8f k = l8_abs(liz) * w / lpdf;
		v8f lx_ = bx * fx * L8_LS(radiance[0]) * k, ly_ = by * fy * L8_LS(radiance[1]) * k;
		v8f lz_ = bz * fz * L8_LS(radiance[2]) * k;
		v8i sh = l8_mask(ok) & lside & (l8_max(lx_, l8_max(ly_, lz_)) > 0.0f);
		shb = l8_bits(sh);
		if (shb) {
			v8f ox = px + l8_sel(lgpos, gx, -gx) * off;
			v8f oy = py + l8_sel(lgpos, gy, -gy) * off;
			v8f oz = pz + l8_sel(lgpos, gz, -gz) * off;
			v8f ldist = L8_LS(dist);
			v8i fin = ldist - ldist == 0.0f;
			v8f ex = L8_LS(point[0]) - ox, ey = L8_LS(point[1]) - oy;
			v8f ez = L8_LS(point[2]) - oz;
			v8f dist = l8_sqrt(ex * ex + ey * ey + ez * ez);
			v8f idist = 1.0f / dist;
			v8f sdx = l8_sel(fin, ex * idist, wix), sdy = l8_sel(fin, ey * idist, wiy);
			v8f sdz = l8_sel(fin, ez * idist, wiz);
			v8f tf = l8_sel(fin, dist * (1.0f - 1e-4f), l8_splat(INFINITY));
			cs->c.shadow_rays += (uint64_t)__builtin_popcount(shb);
			l8_put_shadow(rb, sl, run, sh, shb, ox, oy, oz, sdx, sdy, sdz, tf, lx_, ly_,
				      lz_);
		}
#undef L8_LS
	}

	l8_finish(r, sl, dep, n, run, alive, aliveb, shb, cx, cy, cz, qx, qy, qz, wx, wy, wz, pdf);
}

L8_TGT __attribute__((noinline)) static void shade_smooth8(struct rd_renderer *r,
							    struct chunk_state *cs,
							    struct lambert8_group *g, int n,
							    const float *vsu)
{
	smooth8(r, cs, g, n, vsu, 0, 0);
}

/* Textured Lambert hits (takes_tex) eight at a time: shade_smooth8 on
 * each lane's surface and base colour */
L8_TGT __attribute__((noinline)) static void shade_tex8(struct rd_renderer *r,
							 struct chunk_state *cs,
							 struct lambert8_group *g, int n,
							 const float *vsu)
{
	smooth8(r, cs, g, n, vsu, 1, 0);
}

/* Plastic hits (takes_plastic) eight at a time: shade_tex8's surface and
 * its lanes, rd_bsdf_eval and rd_bsdf_sample lane by lane */
L8_TGT __attribute__((noinline)) static void shade_plastic8(struct rd_renderer *r,
							     struct chunk_state *cs,
							     struct lambert8_group *g, int n,
							     const float *vsu)
{
	smooth8(r, cs, g, n, vsu, 0, 1);
}

/* Continues a path through an alpha-cut surface without a bounce: the
 * same direction from just past the hit, with fresh sample values. */
static void pass_through(struct rd_renderer *r, size_t i, rd_vec3 p, rd_vec3 dir)
{
	struct rd_raybuf *rb = &r->rb;
	uint32_t t = (rb->depth[i] >> 16) + 1;
	if (t > 255) { /* a stack of 255 cut-outs: give up */
		rb->flags[i] = RD_PATH_DONE;
		return;
	}
	if (r->cones)
		cone_bounce(rb, i, 0.0f);
	/* the first pass-through at this depth keeps the vertex the ray
	 * left from: MIS weights are taken there */
	if (t == 1)
		rd_raybuf_set_vertex(rb, i, rd_raybuf_org(rb, i));
	rd_raybuf_set_ray(rb, i, offset_point(r, p, dir), dir, 0.0f, INFINITY);
	rb->depth[i] = (rb->depth[i] & 0xffffu) | (t << 16);
	/* Shadow rays see through the same cut-outs (trace.c's filter), so
	 * an emitter found past one is MIS-weighted as usual, from the last
	 * vertex (vtx, which a pass-through keeps). */
	rb->flags[i] &= (uint8_t)~RD_PATH_CAMERA;
	rb->flags[i] |= RD_PATH_ALIVE;
}

/* The general kernel: interpolated and mapped normals, textures, every
 * BSDF, alpha cut-outs. */
static void shade_general(struct rd_renderer *r, size_t i, struct chunk_state *cs,
			  const struct rd_material *m, rd_vec3 p, const float *vs)
{
	struct rd_raybuf *rb = &r->rb;
	const struct rd_scene *s = r->scene;
	uint32_t prim = rb->hit_prim[i], depth = rb->depth[i] & 0xffffu, tc = rb->depth[i] >> 16;
	uint32_t px = rb->pixel[i], sample = path_index(r, rb->sample[i] - 1);
	rd_vec3 beta = rd_raybuf_beta(rb, i), dir = rd_raybuf_dir(rb, i);
	rd_vec3 org = last_vertex(rb, i); /* the last vertex, not the last cut-out */
	enum rd_sampler_kind sk = r->set.sampler;
	uint32_t ph = rb->phash[i], rs = rb->rindex[i];
	int camera = rb->flags[i] & (RD_PATH_CAMERA | RD_PATH_WAS_CAMERA);
	int specular = rb->flags[i] & RD_PATH_SPECULAR;
	struct rd_surface sf;
	struct rd_bsdf bsdf;
	rd_vec3 le;
	float alpha, ua[2];
	float lobe[2] = {VS(vs, 3, 0), VS(vs, 3, 1)};

	rd_surface_init_material(&sf, s, prim, p, rb->hit_u[i], rb->hit_v[i], dir,
				 r->cones ? cone_width_at_hit(rb, i) : 0.0f, m, lobe[0], &bsdf, &le,
				 &alpha);

	/* Alpha: cut out (mask) or stochastically transparent (blend), the
	 * same test shadow rays make (trace.c) */
	if (s->tri_shade[prim].flags & RD_TRI_ALPHA) {
		rd_sampler_2d_hr(sk, ph, sample, rs, RD_DIM_VERTEX(depth, tc, 4), ua);
		if (rd_surface_transparent(s, prim, rb->hit_u[i], rb->hit_v[i], ua[0])) {
			if (camera)
				rb->flags[i] |= RD_PATH_WAS_CAMERA;
			pass_through(r, i, p, dir);
			return;
		}
	}

	/* the first surface a camera ray stops at (cut-outs passed) */
	if (camera)
		rd_accum_add_aov(&r->accum, px, bsdf.albedo, sf.ns, rd_v3_len(rd_v3_sub(p, org)));

	/* Emission, MIS-weighted unless seen directly or through a delta lobe */
	if ((le.x > 0 || le.y > 0 || le.z > 0) && (sf.front || m->two_sided)) {
		float w = 1.0f;
		int32_t light = s->tri_shade[prim].light;
		if (!camera && !specular && light >= 0)
			w = emission_weight(r, rb->pdf_bsdf[i], rd_light_pdf(s, r->tree, (size_t)light, org, p));
		rd_raybuf_add_rad(rb, i, rd_v3_scale(rd_v3_mul(beta, le), w));
	}

	if ((r->set.max_bounces >= 0 && depth > (uint32_t)r->set.max_bounces)) {
		rb->flags[i] = RD_PATH_DONE;
		return;
	}

	rd_vec3 wo = rd_surface_to_local(&sf, rd_v3_neg(dir));
	uint8_t flags = RD_PATH_ALIVE;
	float pick[2] = {VS(vs, 2, 0), VS(vs, 2, 1)}, u[2] = {VS(vs, 0, 0), VS(vs, 0, 1)};
	float ub[2] = {VS(vs, 1, 0), VS(vs, 1, 1)};

	/* Next-event estimation, for BSDFs with a non-delta lobe */
	if (s->nlights && r->set.lights != RD_LIGHTS_BSDF && !rd_bsdf_is_delta(&bsdf)) {
		struct rd_light_sample ls;
		/* a BSDF that only reflects, with wo not below ns, takes
		 * nothing from below ng (see the side test): a sun there need
		 * not be sampled */
		int got = s->nsuns && rd_bsdf_reflects_only(&bsdf) && !(wo.z < 0)
			? rd_light_sample_above(s, r->tree, p, sf.ng, pick[0], u[0], u[1], &ls)
			: rd_light_sample(s, r->tree, p, pick[0], u[0], u[1], &ls);
		if (got) {
			rd_vec3 wi = rd_surface_to_local(&sf, ls.wi);
			float gside = rd_v3_dot(ls.wi, sf.ng), pb;
			/* the geometric normal decides the side: a shading normal
			 * never lets light through a surface; a BSDF that only
			 * reflects is black on the side wo is not on (half the
			 * sky, a sun behind the surface) */
			if ((gside > 0) == (wi.z > 0) && gside != 0 &&
			    (!rd_bsdf_reflects_only(&bsdf) || wo.z * wi.z > 0)) {
				rd_vec3 f = rd_bsdf_eval(&bsdf, wo, wi, &pb);
				float w = nee_weight(r, ls.delta, ls.pdf, pb);
				rd_vec3 c = rd_v3_scale(rd_v3_mul(rd_v3_mul(beta, f), ls.radiance),
							fabsf(wi.z) * w / ls.pdf);
				if (rd_v3_maxc(c) > 0) {
					rd_vec3 po = offset_point(r, p, gside > 0 ? sf.ng : rd_v3_neg(sf.ng));
					rd_vec3 sd = ls.wi;
					float tfar = INFINITY;
					/* a finite light: aim from the offset origin at its
					 * point; suns and the environment keep wi (their
					 * far point's distance would overflow a float) */
					if (isfinite(ls.dist)) {
						rd_vec3 d = rd_v3_sub(ls.point, po);
						float dist = rd_v3_len(d);
						sd = rd_v3_scale(d, 1.0f / dist);
						tfar = dist * (1.0f - 1e-4f);
					}
					rd_raybuf_set_shadow(rb, i, po, sd, tfar, c);
					flags |= RD_PATH_SHADOW;
					cs->c.shadow_rays++;
					if (r->rec)
						record(r, po, sd, 0, tfar, 2);
				}
			}
		}
	}

	/* BSDF sampling */
	struct rd_bsdf_sample bs;
	if (!rd_bsdf_sample(&bsdf, wo, lobe[1], ub[0], ub[1], &bs)) {
		rb->flags[i] = (uint8_t)(RD_PATH_DONE | (flags & RD_PATH_SHADOW));
		return;
	}
	rd_vec3 wi = rd_surface_to_world(&sf, bs.wi);
	float gside = rd_v3_dot(wi, sf.ng);
	if (!((gside > 0) == (bs.wi.z > 0)) || gside == 0) {
		rb->flags[i] = (uint8_t)(RD_PATH_DONE | (flags & RD_PATH_SHADOW));
		return;
	}
	beta = rd_v3_mul(beta, bs.weight);

	/* Russian roulette on the flux throughput (radiance times eta^2) */
	if (r->set.rr_depth >= 0 && depth + 1 >= (uint32_t)r->set.rr_depth) {
		float q = rd_minf(sqrtf(rd_v3_maxc(beta) * bs.eta * bs.eta), 1.0f);
		if (!(pick[1] < q)) {
			rb->flags[i] = (uint8_t)(RD_PATH_DONE | (flags & RD_PATH_SHADOW));
			return;
		}
		beta = rd_v3_scale(beta, 1.0f / q);
	}
	if (bs.delta)
		flags |= RD_PATH_SPECULAR;
	rd_raybuf_set_beta(rb, i, beta);
	/* the spread a lobe adds: none for a delta lobe, the diffuse angle
	 * for diffuse and coated lobes, scaled by GGX alpha for rough ones */
	if (r->cones)
		cone_bounce(rb, i, bs.delta ? 0.0f
			: (bsdf.kind == RD_BSDF_LAMBERT || bsdf.kind == RD_BSDF_PLASTIC)
				? RD_CONE_DIFFUSE
				: RD_CONE_DIFFUSE * rd_minf(bsdf.alpha, 1.0f));
	rd_raybuf_set_ray(rb, i, offset_point(r, p, gside > 0 ? sf.ng : rd_v3_neg(sf.ng)), wi, 0.0f,
			  INFINITY);
	rb->pdf_bsdf[i] = bs.pdf;
	rb->depth[i] = depth + 1;
	rb->flags[i] = flags;
}

/* A ray that left the scene: the background, which no light sampler
 * covers, and the suns, MIS-weighted against next-event estimation of
 * them. */
static void shade_miss(struct rd_renderer *r, size_t i)
{
	struct rd_raybuf *rb = &r->rb;
	const struct rd_scene *s = r->scene;
	/* an environment map replaces the background */
	rd_vec3 l = s->env ? rd_v3(0, 0, 0) : s->background;
	if (s->nsuns || s->env) {
		float pl;
		rd_vec3 sun = rd_light_sun_radiance(s, r->tree, last_vertex(rb, i),
						    rd_raybuf_dir(rb, i), &pl);
		int direct = rb->flags[i] & (RD_PATH_CAMERA | RD_PATH_WAS_CAMERA | RD_PATH_SPECULAR);
		float w = direct ? 1.0f : emission_weight(r, rb->pdf_bsdf[i], pl);
		l = rd_v3_add(l, rd_v3_scale(sun, w));
	}
	rd_raybuf_add_rad(rb, i, rd_v3_mul(rd_raybuf_beta(rb, i), l));
	rb->flags[i] = RD_PATH_DONE;
}

/* The point slot i's ray hit. */
static inline rd_vec3 hit_point(const struct rd_raybuf *rb, size_t i)
{
	return rd_v3_add(rd_raybuf_org(rb, i), rd_v3_scale(rd_raybuf_dir(rb, i), rb->tfar[i]));
}

/* Whether slot i's hit takes the flat Lambert kernel; *tso, *mo: its
 * triangle and material. */
static inline int takes_flat(const struct rd_renderer *r, size_t i,
			     const struct rd_tri_shade **tso, const struct rd_material **mo)
{
	const struct rd_raybuf *rb = &r->rb;
	const struct rd_tri_shade *ts = &r->scene->tri_shade[rb->hit_prim[i]];
	const struct rd_material *m = &r->scene->materials[ts->material];
	*tso = ts;
	*mo = m;
	return !r->set.force_general && rd_material_is_plain_lambert(m) &&
	       !(ts->flags & RD_TRI_NORMALS) && !(rb->flags[i] & RD_PATH_WAS_CAMERA) &&
	       (rb->depth[i] >> 16) == 0;
}

/* Whether slot i's hit, on triangle ts of material m, takes the smooth
 * Lambert kernel (shade_smooth8): a plain Lambert material on a triangle
 * with vertex normals, neither cut out nor reached through a cut-out. */
static inline int takes_smooth(const struct rd_renderer *r, size_t i,
			       const struct rd_tri_shade *ts, const struct rd_material *m)
{
	const struct rd_raybuf *rb = &r->rb;
	return !r->set.force_general && rd_material_is_plain_lambert(m) &&
	       (ts->flags & (RD_TRI_NORMALS | RD_TRI_ALPHA)) == RD_TRI_NORMALS &&
	       !(rb->flags[i] & RD_PATH_WAS_CAMERA) && (rb->depth[i] >> 16) == 0;
}

/* Whether slot i's hit, on triangle ts of material m, takes the textured
 * Lambert kernel (shade_tex8): a Lambert material with a base colour or
 * normal map, not emitting, opaque, neither cut out nor reached through a
 * cut-out. */
static inline int takes_tex(const struct rd_renderer *r, size_t i, const struct rd_tri_shade *ts,
			    const struct rd_material *m)
{
	const struct rd_raybuf *rb = &r->rb;
	return !r->set.force_general && m->type == RD_MAT_LAMBERT && (m->tex_base || m->tex_normal) &&
	       !m->tex_emissive && !(m->radiance.x > 0 || m->radiance.y > 0 || m->radiance.z > 0) &&
	       m->alpha_mode == RD_ALPHA_OPAQUE && !(ts->flags & RD_TRI_ALPHA) &&
	       !(rb->flags[i] & RD_PATH_WAS_CAMERA) && (rb->depth[i] >> 16) == 0;
}

/* Whether slot i's hit, on triangle ts of material m, takes the plastic
 * kernel (shade_plastic8): a plastic material whose coat is rough (no delta
 * lobe: rd_bsdf_is_delta's alpha test on roughness^2, NaN smooth) and not
 * textured, not emitting, opaque, neither cut out nor reached through a
 * cut-out. */
static inline int takes_plastic(const struct rd_renderer *r, size_t i,
				const struct rd_tri_shade *ts, const struct rd_material *m)
{
	const struct rd_raybuf *rb = &r->rb;
	return !r->set.force_general && m->type == RD_MAT_PLASTIC &&
	       m->roughness * m->roughness >= RD_BSDF_ALPHA_DELTA && !m->tex_mr &&
	       !m->tex_emissive && !(m->radiance.x > 0 || m->radiance.y > 0 || m->radiance.z > 0) &&
	       m->alpha_mode == RD_ALPHA_OPAQUE && !(ts->flags & RD_TRI_ALPHA) &&
	       !(rb->flags[i] & RD_PATH_WAS_CAMERA) && (rb->depth[i] >> 16) == 0;
}

/* A ray that hit a surface: the kernel the scene and the hit call for. */
static void shade_hit(struct rd_renderer *r, size_t i, struct chunk_state *cs, const float *vs)
{
	const struct rd_tri_shade *ts;
	const struct rd_material *m;
	if (takes_flat(r, i, &ts, &m))
		shade_lambert(r, i, cs, m, hit_point(&r->rb, i), vs);
	else
		shade_general(r, i, cs, m, hit_point(&r->rb, i), vs);
}

/* Hits land on random triangles: fetches the record of the hit 16 entries
 * after entry k of the list (split_hits fetched them all once) and, that
 * one being in by now, the vertex normals and tangents of the hit 8
 * after, so the misses overlap instead of stalling one by one.
 * always_inline: GCC finds a function that only loads and prefetches free
 * of side effects and deletes its calls unless it was inlined first (it
 * did, until this attribute: the binary had no prefetch of these). */
static inline __attribute__((always_inline)) void
prefetch_hit(const struct rd_scene *sc, const struct rd_raybuf *rb, const uint32_t *hit, size_t k,
	     size_t nh)
{
	if (k + 16 < nh)
		__builtin_prefetch(&sc->tri_shade[rb->hit_prim[hit[k + 16]]]);
	if (k + 8 < nh && sc->normals) {
		const struct rd_tri_shade *ts = &sc->tri_shade[rb->hit_prim[hit[k + 8]]];
		/* a normal's 12 bytes may straddle two lines; a tangent's 16
		 * never do */
		if (ts->flags & RD_TRI_NORMALS)
			for (int c = 0; c < 3; c++) {
				__builtin_prefetch(sc->normals + 3 * (size_t)ts->idx[c]);
				__builtin_prefetch(sc->normals + 3 * (size_t)ts->idx[c] + 2);
			}
		if (ts->flags & RD_TRI_TANGENTS)
			for (int c = 0; c < 3; c++)
				__builtin_prefetch(sc->tangents + 4 * (size_t)ts->idx[c]);
	}
}

/* Adds slot i's hit (list entry k) to group g of *n lanes; whether the
 * group is full. */
static inline int group_add(struct lambert8_group *g, int *n, const struct rd_raybuf *rb,
			    size_t i, size_t k, const struct rd_tri_shade *ts,
			    const struct rd_material *m)
{
	int l = (*n)++;
	g->slot[l] = (uint32_t)i;
	g->k[l] = (uint32_t)k;
	g->depth[l] = rb->depth[i];
	g->ts[l] = ts;
	g->m[l] = m;
	return *n == 8;
}

/* Shades the step's hits (v's list) in list order, the general ones at
 * once, the flat Lambert ones in groups of eight (shade_lambert8) and
 * the smooth Lambert ones in groups of their own (shade_smooth8). A flat
 * hit's camera AOVs are added when the list reaches it, so every pixel's
 * AOV sums take their terms in the scalar order (with adaptive sampling
 * slots of a chunk share pixels); a smooth camera hit with AOVs is
 * shaded general there and then. The rest of a grouped hit writes its
 * own slot alone. prefetch: fetch the triangle records ahead (see
 * step_chunk). */
static void shade_hits8(struct rd_renderer *r, struct chunk_state *cs,
			const struct vertex_samples *v, int prefetch)
{
	const struct rd_raybuf *rb = &r->rb;
	const struct rd_scene *sc = r->scene;
	const uint32_t *hit = v->slot;
	size_t nh = v->nslot;
	struct lambert8_group grp, sgrp, tgrp, pgrp;
	int g = 0, sg = 0, tg = 0, pg = 0, aovs = r->accum.aov != NULL;
	for (size_t k = 0; k < nh; k++) {
		if (prefetch)
			prefetch_hit(sc, rb, hit, k, nh);
		size_t i = hit[k];
		const struct rd_tri_shade *ts;
		const struct rd_material *m;
		if (!takes_flat(r, i, &ts, &m)) {
			/* a camera hit's AOV normal is the shading normal:
			 * shade_general adds it in list order */
			int camera_aov = aovs && (rb->flags[i] & RD_PATH_CAMERA);
			if (takes_smooth(r, i, ts, m) && !camera_aov) {
				if (group_add(&sgrp, &sg, rb, i, k, ts, m)) {
					shade_smooth8(r, cs, &sgrp, 8, v->u);
					sg = 0;
				}
				continue;
			}
			if (takes_tex(r, i, ts, m) && !camera_aov) {
				if (group_add(&tgrp, &tg, rb, i, k, ts, m)) {
					shade_tex8(r, cs, &tgrp, 8, v->u);
					tg = 0;
				}
				continue;
			}
			if (takes_plastic(r, i, ts, m) && !camera_aov) {
				if (group_add(&pgrp, &pg, rb, i, k, ts, m)) {
					shade_plastic8(r, cs, &pgrp, 8, v->u);
					pg = 0;
				}
				continue;
			}
			shade_general(r, i, cs, m, hit_point(rb, i), v->u + k);
			continue;
		}
		if (aovs && (rb->flags[i] & RD_PATH_CAMERA))
			lambert_aov(r, i, m, hit_point(rb, i));
		if (group_add(&grp, &g, rb, i, k, ts, m)) {
			shade_lambert8(r, cs, &grp, 8, v->u);
			g = 0;
		}
	}
	if (g)
		shade_lambert8(r, cs, &grp, g, v->u);
	if (sg)
		shade_smooth8(r, cs, &sgrp, sg, v->u);
	if (tg)
		shade_tex8(r, cs, &tgrp, tg, v->u);
	if (pg)
		shade_plastic8(r, cs, &pgrp, pg, v->u);
}

/* Shades the step's misses (their paths end there) and lists its hits in
 * v->slot with their pairs 0-3, which shading reads. */
static void split_hits(struct rd_renderer *r, struct vertex_samples *v, size_t b, size_t e,
		       struct chunk_state *cs)
{
	struct rd_raybuf *rb = &r->rb;
	int big = r->scene->ntriangles > PREFETCH_MIN_TRIANGLES;
	uint32_t live[CHUNK], miss[CHUNK];
	size_t nl = rd_raybuf_select_any(rb, b, e, RD_PATH_ALIVE, live), n = 0, nm = 0;
	/* hits and misses apart without a branch on each (which half a ray
	 * falls in is a coin) */
	for (size_t j = 0; j < nl; j++) {
		uint32_t i = live[j], h = rb->hit_prim[i] != RD_RAYBUF_NO_HIT;
		v->slot[n] = i;
		miss[nm] = i;
		n += h;
		nm += 1u - h;
	}
	if (r->scene->env || r->scene->nsuns || r->set.scalar_shading) {
		for (size_t j = 0; j < nm; j++)
			shade_miss(r, miss[j]);
	} else {
		/* shade_miss with the background alone */
		const rd_vec3 bg = r->scene->background;
		/* A camera ray's miss (throughput 1, nothing gathered: its
		 * sample is exactly bg) is deposited here, not at the step's
		 * end, where every pixel has one slot (no adaptive remap, so
		 * the order of a pixel's deposits cannot change): the same
		 * sums, without the path state's round trip. */
		int direct = r->mapped == r->nslots && !(r->set.target_error > 0) &&
			     rd_v3_finite(bg) && !r->set.scalar_shading;
		const double s3[3] = {bg.x, bg.y, bg.z};
		const double q3[3] = {(double)bg.x * bg.x, (double)bg.y * bg.y, (double)bg.z * bg.z};
		const uint8_t next = (r->set.regen != RD_REGEN_SYNC && r->allow_new) ? RD_PATH_NEW : 0;
		uint64_t nd = 0;
		for (size_t j = 0; j < nm; j++) {
			uint32_t i = miss[j];
			if (direct && (rb->flags[i] & RD_PATH_CAMERA)) {
				rd_accum_add_const(&r->accum, rb->pixel[i], (int)((rb->sample[i] - 1) & 1u),
						   s3, q3);
				rb->flags[i] = next;
				nd++;
				continue;
			}
			rd_raybuf_add_rad(rb, i, rd_v3_mul(rd_raybuf_beta(rb, i), bg));
			rb->flags[i] = RD_PATH_DONE;
		}
		cs->c.paths += nd;
	}
	for (size_t k = 0; k < n; k++) {
		size_t i = v->slot[k];
		uint32_t d = rb->depth[i];
		/* hits land on random triangles: their records start coming
		 * in now, a whole list ahead of shading */
		if (big)
			__builtin_prefetch(&r->scene->tri_shade[rb->hit_prim[i]]);
		vs_push(r, v, k, i, RD_DIM_VERTEX(d & 0xffffu, d >> 16, 0));
	}
	v->nslot = n;
	vs_draw(r, v, n, VERTEX_PAIRS, v->u);
}

/* --- adaptive sampling --- */

/* Whether pixel px's tile takes no new paths. */
static inline int pixel_done(const struct rd_renderer *r, uint32_t px)
{
	if (!(r->set.target_error > 0))
		return 0;
	uint32_t w = (uint32_t)r->set.width, x = px % w, y = px / w;
	return r->tile_done[(size_t)(y / ADAPT_TILE) * (size_t)r->tiles_x + x / ADAPT_TILE];
}

/* Marks the tiles that have met their share of the target. A tile's
 * error e (mean over its pixels and channels of the two-stream relative
 * error) falls as v / n with v its per-sample relative variance, v = e n.
 * Giving tile i n_i ∝ sqrt(v_i) samples reaches the image target E with
 * the fewest samples (Lagrange; equal errors everywhere would cost as
 * many as uniform sampling), which is the threshold e_i <= E sqrt(v_i) /
 * S with S the pixel-weighted mean of sqrt(v). A done tile stays done
 * (its error does not change any more) until a reset or a new target. */
static void adapt_update(struct rd_renderer *r)
{
	const struct rd_accum *a = &r->accum;
	int w = r->set.width, h = r->set.height, tx = r->tiles_x, ty = r->tiles_y;
	uint32_t min_spp = r->set.adaptive_min_spp > 0 ? (uint32_t)r->set.adaptive_min_spp : 16;
	double ssum = 0, npix = (double)w * h, active = 0;
	int all = 1;

	/* first pass: the mean of sqrt(v) over all pixels */
	for (int t = 0; t < tx * ty; t++) {
		int x0 = (t % tx) * ADAPT_TILE, y0 = (t / tx) * ADAPT_TILE;
		int x1 = x0 + ADAPT_TILE < w ? x0 + ADAPT_TILE : w;
		int y1 = y0 + ADAPT_TILE < h ? y0 + ADAPT_TILE : h;
		double e = 0, n = 0, k = (double)(x1 - x0) * (y1 - y0);
		for (int y = y0; y < y1; y++)
			for (int x = x0; x < x1; x++) {
				size_t px = (size_t)y * (size_t)w + (size_t)x;
				e += rd_accum_pixel_relerr(a, px);
				n += a->count[px];
			}
		ssum += sqrt(e / (3 * k) * (n / k)) * k;
	}
	double S = ssum / npix;

	for (int t = 0; t < tx * ty; t++) {
		int x0 = (t % tx) * ADAPT_TILE, y0 = (t / tx) * ADAPT_TILE;
		int x1 = x0 + ADAPT_TILE < w ? x0 + ADAPT_TILE : w;
		int y1 = y0 + ADAPT_TILE < h ? y0 + ADAPT_TILE : h;
		double k = (double)(x1 - x0) * (y1 - y0);
		if (!r->tile_done[t]) {
			double e = 0, n = 0;
			uint32_t lo = UINT32_MAX;
			for (int y = y0; y < y1; y++)
				for (int x = x0; x < x1; x++) {
					size_t px = (size_t)y * (size_t)w + (size_t)x;
					e += rd_accum_pixel_relerr(a, px);
					n += a->count[px];
					if (a->count[px] < lo)
						lo = a->count[px];
				}
			e /= 3 * k;
			double v = e * (n / k);
			if (lo >= min_spp &&
			    e <= ADAPT_MARGIN * r->set.target_error * sqrt(v) / (S > 0 ? S : 1))
				r->tile_done[t] = 1;
		}
		if (!r->tile_done[t]) {
			active += k;
			all = 0;
		}
	}
	r->active = active / npix;
	r->converged = all;
	/* idle slots are wasted work: once half of the mapped pixels are
	 * done, hand their slots to the others */
	if (!all && active <= 0.5 * (double)r->mapped)
		r->want_remap = 1;
}

/* Gives every slot to an active pixel, the slots of each chunk to a run of
 * active pixels of its own (a pixel is deposited into by one chunk only,
 * so chunks still run in parallel without races), in tile-map order so
 * camera packets stay coherent. Pixel p's m slots take the sample indices
 * next + j + k m (slot j of m), so no index is used twice. Only with no
 * path in flight (a deposit goes to the pixel its path started for). */
static void adapt_remap(struct rd_renderer *r)
{
	size_t na = 0, n = r->nslots;
	for (size_t i = 0; i < n; i++) {
		uint32_t p = r->slot_pixel[i];
		if (p != RD_NO_PIXEL && r->slot_next[i] > r->pix_next[p])
			r->pix_next[p] = r->slot_next[i];
	}
	for (size_t k = 0; k < n; k++)
		if (!pixel_done(r, r->tile_map[k]))
			r->act[na++] = r->tile_map[k];
	for (size_t c = 0; c < r->nchunks; c++) {
		size_t b = c * CHUNK, e = b + CHUNK < n ? b + CHUNK : n, len = e - b;
		/* pixels in proportion to the chunk's slots: at most one each */
		size_t p0 = na * b / n, p1 = na * e / n, np = p1 - p0;
		for (size_t i = b; i < e; i++) {
			if (np == 0) {
				r->slot_pixel[i] = RD_NO_PIXEL;
				continue;
			}
			size_t q = (i - b) % np, j = (i - b) / np;
			uint32_t p = r->act[p0 + q];
			r->slot_pixel[i] = p;
			r->slot_next[i] = r->pix_next[p] + (uint32_t)j;
			r->slot_stride[i] = (uint32_t)(len / np + (q < len % np));
		}
	}
	for (size_t i = 0; i < n; i++)
		r->rb.flags[i] = r->set.regen == RD_REGEN_SYNC ? 0 : RD_PATH_NEW;
	for (size_t k = 0; k < r->nchunks; k++)
		r->chunks[k].alive = 1;
	r->mapped = na;
	r->want_remap = 0;
}

void rd_renderer_set_target_error(struct rd_renderer *r, double target_error)
{
	r->set.target_error = target_error > 0 ? target_error : 0;
	memset(r->tile_done, 0, (size_t)r->tiles_x * (size_t)r->tiles_y);
	r->active = 1;
	r->converged = 0;
	/* re-opened tiles get their slots back at the next remap (after
	 * the paths in flight end) */
	if (r->mapped < r->nslots)
		r->want_remap = 1;
}

double rd_renderer_active_fraction(const struct rd_renderer *r) { return r->active; }
int rd_renderer_converged(const struct rd_renderer *r) { return r->converged; }

/* --- stage: new camera rays for a chunk --- */

/* Pixel px's column and row: the quotient by a reciprocal, corrected
 * (px / w rounds to within one of the truth). */
static inline void pixel_col_row(const struct rd_renderer *r, uint32_t px, float *col, float *row)
{
	uint32_t w = (uint32_t)r->set.width, y = (uint32_t)((double)px * r->inv_width);
	if (y * w > px)
		y--;
	else if ((y + 1) * w <= px)
		y++;
	*col = (float)(px - y * w);
	*row = (float)y;
}

static inline void fill_f(float *a, size_t n, float x)
{
	const __m128 v = _mm_set1_ps(x);
	size_t k = 0;
	for (; k + 4 <= n; k += 4)
		_mm_storeu_ps(a + k, v);
	for (; k < n; k++)
		a[k] = x;
}

/* pixel_col_row for the pixels of the n slots in slot, two at a time in
 * SSE2 doubles: the quotient by the reciprocal and its correction are
 * exact there (px, w < 2^28), so the same integers come out. */
static void pixel_cols_rows(const struct rd_renderer *r, const struct rd_raybuf *rb,
			    const uint32_t *slot, size_t n, float *col, float *row)
{
	const __m128d inv = _mm_set1_pd(r->inv_width), w = _mm_set1_pd((double)r->set.width);
	const __m128d one = _mm_set1_pd(1.0);
	size_t k = 0;
	for (; k + 2 <= n && !r->set.scalar_shading; k += 2) {
		__m128d p = _mm_setr_pd((double)rb->pixel[slot[k]], (double)rb->pixel[slot[k + 1]]);
		__m128d y = _mm_cvtepi32_pd(_mm_cvttpd_epi32(_mm_mul_pd(p, inv)));
		/* y w > p: one less; (y + 1) w <= p: one more */
		y = _mm_sub_pd(y, _mm_and_pd(_mm_cmpgt_pd(_mm_mul_pd(y, w), p), one));
		y = _mm_add_pd(y, _mm_and_pd(_mm_cmple_pd(_mm_mul_pd(_mm_add_pd(y, one), w), p), one));
		__m128 c = _mm_cvtpd_ps(_mm_sub_pd(p, _mm_mul_pd(y, w))), q = _mm_cvtpd_ps(y);
		_mm_storel_pi((__m64 *)(void *)(col + k), c);
		_mm_storel_pi((__m64 *)(void *)(row + k), q);
	}
	for (; k < n; k++)
		pixel_col_row(r, rb->pixel[slot[k]], &col[k], &row[k]);
}

/* The camera rays of a chunk's n new paths, in slots v->slot: the pinhole
 * directions through their film values (rows 0-1 of v->u; rows 2-3 the
 * lens values), four at a time in SSE in rd_camera_dir's order of
 * operations (so the same floats), then the thin lens and the path
 * state per slot. v->u rows 4-6 take the pixels' columns and rows, then
 * the directions. */
static void camera_rays(struct rd_renderer *r, struct vertex_samples *v, size_t n,
			struct chunk_state *cs)
{
	struct rd_raybuf *rb = &r->rb;
	const struct rd_camera_frame *cf = &r->cam;
	float *fu = v->u, *fv = v->u + CHUNK, *ul0 = v->u + 2 * CHUNK, *ul1 = v->u + 3 * CHUNK;
	float *dx = v->u + 4 * CHUNK, *dy = v->u + 5 * CHUNK, *dz = v->u + 6 * CHUNK;
	/* each block of four reads its columns and rows before it stores
	 * its directions over them */
	float *col = dx, *row = dy;
	int lens = cf->lens_radius > 0;

	pixel_cols_rows(r, rb, v->slot, n, col, row);
	for (size_t k = n; k & 3u; k++)
		col[k] = row[k] = fu[k] = fv[k] = 0;
	const __m128 two = _mm_set1_ps(2.0f), one = _mm_set1_ps(1.0f), zero = _mm_setzero_ps();
	const __m128 wf = _mm_set1_ps((float)cf->width), hf = _mm_set1_ps((float)cf->height);
	const __m128 th = _mm_set1_ps(cf->tan_half), asp = _mm_set1_ps(cf->aspect);
	const __m128 fx = _mm_set1_ps(cf->f.x), fy = _mm_set1_ps(cf->f.y), fz = _mm_set1_ps(cf->f.z);
	const __m128 rx = _mm_set1_ps(cf->r.x), ry = _mm_set1_ps(cf->r.y), rz = _mm_set1_ps(cf->r.z);
	const __m128 ux = _mm_set1_ps(cf->u.x), uy = _mm_set1_ps(cf->u.y), uz = _mm_set1_ps(cf->u.z);
	for (size_t k = 0; k < n; k += 4) {
		__m128 c = _mm_add_ps(_mm_loadu_ps(col + k), _mm_loadu_ps(fu + k));
		__m128 w = _mm_add_ps(_mm_loadu_ps(row + k), _mm_loadu_ps(fv + k));
		__m128 sx = _mm_mul_ps(_mm_mul_ps(_mm_sub_ps(_mm_div_ps(_mm_mul_ps(two, c), wf), one),
						  th), asp);
		__m128 sy = _mm_mul_ps(_mm_sub_ps(one, _mm_div_ps(_mm_mul_ps(two, w), hf)), th);
		__m128 x = _mm_add_ps(fx, _mm_add_ps(_mm_mul_ps(rx, sx), _mm_mul_ps(ux, sy)));
		__m128 y = _mm_add_ps(fy, _mm_add_ps(_mm_mul_ps(ry, sx), _mm_mul_ps(uy, sy)));
		__m128 z = _mm_add_ps(fz, _mm_add_ps(_mm_mul_ps(rz, sx), _mm_mul_ps(uz, sy)));
		/* rd_v3_norm: scaled by 1 / |d| where |d| > 0 */
		__m128 l = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(x, x), _mm_mul_ps(y, y)),
						  _mm_mul_ps(z, z)));
		__m128 pos = _mm_cmpgt_ps(l, zero);
		__m128 inv = _mm_or_ps(_mm_and_ps(pos, _mm_div_ps(one, l)), _mm_andnot_ps(pos, one));
		_mm_storeu_ps(dx + k, _mm_mul_ps(x, inv));
		_mm_storeu_ps(dy + k, _mm_mul_ps(y, inv));
		_mm_storeu_ps(dz + k, _mm_mul_ps(z, inv));
	}
	/* the pixels' sums were last touched a pass ago: their lines come in
	 * while the chunk traces, before the deposit */
	for (size_t k = 0; k < n; k++)
		rd_accum_prefetch(&r->accum, rb->pixel[v->slot[k]]);
	if (!lens && n > 0 && v->slot[n - 1] - v->slot[0] == n - 1 && !r->set.scalar_shading) {
		/* a run of consecutive slots (a sync pass): the path state
		 * array by array, as the loop below writes it slot by slot */
		size_t i0 = v->slot[0];
		memcpy(rb->dir_x + i0, dx, n * sizeof(float));
		memcpy(rb->dir_y + i0, dy, n * sizeof(float));
		memcpy(rb->dir_z + i0, dz, n * sizeof(float));
		fill_f(rb->org_x + i0, n, cf->o.x);
		fill_f(rb->org_y + i0, n, cf->o.y);
		fill_f(rb->org_z + i0, n, cf->o.z);
		if (cf->near_clip > 0) {
			/* rd_camera_tnear */
			const float nc = cf->near_clip, gx = cf->f.x, gy = cf->f.y, gz = cf->f.z;
			float *tn = rb->tnear + i0;
			for (size_t k = 0; k < n; k++)
				tn[k] = nc / (dx[k] * gx + dy[k] * gy + dz[k] * gz);
		} else {
			fill_f(rb->tnear + i0, n, 0.0f);
		}
		fill_f(rb->tfar + i0, n, INFINITY);
		fill_f(rb->beta_r + i0, n, 1.0f);
		fill_f(rb->beta_g + i0, n, 1.0f);
		fill_f(rb->beta_b + i0, n, 1.0f);
		fill_f(rb->rad_r + i0, n, 0.0f);
		fill_f(rb->rad_g + i0, n, 0.0f);
		fill_f(rb->rad_b + i0, n, 0.0f);
		memset(rb->depth + i0, 0, n * sizeof(uint32_t));
		fill_f(rb->pdf_bsdf + i0, n, 0.0f);
		fill_f(rb->cone_w + i0, n, 0.0f);
		fill_f(rb->cone_s + i0, n, r->pixel_spread);
		memset(rb->flags + i0, RD_PATH_ALIVE | RD_PATH_CAMERA, n);
		cs->started += n;
		cs->c.camera_rays += n;
		return;
	}
	for (size_t k = 0; k < n; k++) {
		size_t i = v->slot[k];
		rd_vec3 d = rd_v3(dx[k], dy[k], dz[k]), o = cf->o;
		if (lens)
			rd_camera_lens(cf, ul0[k], ul1[k], &o, &d);
		rd_raybuf_set_ray(rb, i, o, d, rd_camera_tnear(cf, d), INFINITY);
		rd_raybuf_set_beta(rb, i, rd_v3(1, 1, 1));
		rb->rad_r[i] = rb->rad_g[i] = rb->rad_b[i] = 0;
		rb->depth[i] = 0;
		rb->pdf_bsdf[i] = 0;
		rb->cone_w[i] = 0;
		rb->cone_s[i] = r->pixel_spread;
		rb->flags[i] = RD_PATH_ALIVE | RD_PATH_CAMERA;
	}
	cs->started += n;
	cs->c.camera_rays += n;
}

/* Starts a path in every slot marked new that may take one (its film and
 * lens values drawn together), and clears the others; returns how many
 * started. */
#define PX_HASH_AHEAD 32 /* slots */

typedef rd_sampler_u4 v4u;

static inline v4u v4u_load(const uint32_t *p)
{
	v4u x;
	memcpy(&x, p, sizeof(x));
	return x;
}
static inline void v4u_store(uint32_t *p, v4u x) { memcpy(p, &x, sizeof(x)); }

/* generate_begin and vs_push(., RD_DIM_FILM) for the n slots from b on,
 * four at a time (SSE2); returns how many it did (n less its tail of
 * fewer than four, which the caller starts slot by slot). */
static size_t generate_run(struct rd_renderer *r, struct vertex_samples *v, size_t b, size_t n)
{
	struct rd_raybuf *rb = &r->rb;
	const uint32_t *hash = r->px_hash;
	const v4u step = {0, 1, 2, 3};
	const int one = r->set.one_stream;
	size_t k = 0;
	for (; k + 4 <= n; k += 4) {
		size_t i = b + k;
		if (k + PX_HASH_AHEAD < n) /* a tile row's four pixels: one line */
			__builtin_prefetch(&hash[2 * (size_t)r->slot_pixel[i + PX_HASH_AHEAD]]);
		v4u px = v4u_load(r->slot_pixel + i), sample = v4u_load(r->slot_next + i);
		v4u_store(r->slot_next + i, sample + v4u_load(r->slot_stride + i));
		v4u_store(rb->pixel + i, px);
		v4u_store(rb->sample + i, sample + 1);
		v4u h = px * 2 + (sample & 1);
		v4u ph = {hash[h[0]], hash[h[1]], hash[h[2]], hash[h[3]]};
		v4u index = one ? sample : sample >> 1;
		v4u rindex = rd_sampler_index_reversed4(index);
		v4u_store(rb->phash + i, ph);
		v4u_store(rb->rindex + i, rindex);
		v4u_store(v->ph + k, ph);
		v4u_store(v->index + k, index);
		v4u_store(v->rindex + k, rindex);
		v4u_store(v->dim0 + k, (v4u){RD_DIM_FILM, RD_DIM_FILM, RD_DIM_FILM, RD_DIM_FILM});
		v4u_store(v->slot + k, (uint32_t)i + step);
	}
	return k;
}
static size_t new_paths(struct rd_renderer *r, struct vertex_samples *v, size_t b, size_t e,
			struct chunk_state *cs)
{
	struct rd_raybuf *rb = &r->rb;
	int sync = r->set.regen == RD_REGEN_SYNC, lens = r->cam.lens_radius > 0;
	uint32_t list[CHUNK];
	size_t nl = rd_raybuf_select_any(rb, b, e, RD_PATH_NEW, list), n = 0;
	/* a sync pass starting every slot of the chunk, every slot mapped
	 * (no adaptive sampling): four at a time */
	if (sync && !(r->set.target_error > 0) && nl == e - b && r->mapped == r->nslots &&
	    !r->set.scalar_shading) {
		n = generate_run(r, v, b, nl); /* the loop takes the tail */
	}
	for (size_t j = n; j < nl; j++) {
		size_t i = list[j];
		/* the pixels' stream hashes, a pass cold: fetched ahead */
		if (j + PX_HASH_AHEAD < nl && r->slot_pixel[list[j + PX_HASH_AHEAD]] != RD_NO_PIXEL)
			__builtin_prefetch(&r->px_hash[2 * (size_t)r->slot_pixel[list[j + PX_HASH_AHEAD]]]);
		if ((sync || r->allow_new) && r->slot_pixel[i] != RD_NO_PIXEL &&
		    !pixel_done(r, r->slot_pixel[i])) {
			generate_begin(r, i);
			v->slot[n] = (uint32_t)i;
			vs_push(r, v, n++, i, RD_DIM_FILM);
		} else {
			rb->flags[i] = 0;
		}
	}
	if (!n)
		return 0;
	vs_draw(r, v, n, 1, v->u);
	if (lens) {
		for (size_t k = 0; k < n; k++)
			v->dim0[k] = RD_DIM_LENS;
		vs_draw(r, v, n, 1, v->u + 2 * CHUNK);
	}
	camera_rays(r, v, n, cs);
	return n;
}

/* --- one step of a chunk --- */

/* One bounce of the chunk's paths; returns how many slots still hold a
 * path (alive, or to start one next step). may_start: slots may be
 * marked new (continuous mode, or a sync pass's first step); sync mode
 * marks none after that. */
static size_t step_chunk(struct rd_renderer *r, size_t b, size_t e, struct chunk_state *cs,
			 int may_start)
{
	struct rd_raybuf *rb = &r->rb;
	int sync = r->set.regen == RD_REGEN_SYNC;
	/* on the stack: 24 KB, this step's sample values */
	struct vertex_samples vs;

	/* New paths: the only camera rays of the step (shading clears the
	 * flag) */
	size_t ncam = may_start ? new_paths(r, &vs, b, e, cs) : 0;

	/* Trace closest hits */
	if (r->rec)
		for (size_t i = b; i < e; i++) {
			uint8_t fl = rb->flags[i];
			if (fl & RD_PATH_ALIVE)
				record(r, rd_raybuf_org(rb, i), rd_raybuf_dir(rb, i), rb->tnear[i],
				       rb->tfar[i], (fl & RD_PATH_CAMERA) ? 0 : 1);
		}
	if (ncam)
		rd_trace_closest_camera(r->rtscene, rb, b, e);
	cs->c.extension_rays += rd_trace_closest_bounce(r->rtscene, rb, b, e, (int)r->set.trace_mode);

	/* Shade: misses, then the hits split_hits listed (prefetch_hit on
	 * large scenes) */
	split_hits(r, &vs, b, e, cs);
	const struct rd_scene *sc = r->scene;
	const uint32_t *hit = vs.slot;
	size_t nh = vs.nslot;
	/* Flat and smooth Lambert hits eight at a time where the CPU has
	 * AVX2; the scalar kernels otherwise, when asked (scalar_shading) and
	 * while rays are recorded (records keep the scalar order) */
	if (!r->set.scalar_shading && !r->set.force_general && !r->rec && rd_cpu_has_avx2()) {
		shade_hits8(r, cs, &vs, sc->ntriangles > PREFETCH_MIN_TRIANGLES);
	} else if (sc->ntriangles <= PREFETCH_MIN_TRIANGLES) {
		/* a small scene stays in cache: prefetching would only cost */
		for (size_t k = 0; k < nh; k++)
			shade_hit(r, hit[k], cs, vs.u + k);
	} else {
		for (size_t k = 0; k < nh; k++) {
			prefetch_hit(sc, rb, hit, k, nh);
			shade_hit(r, hit[k], cs, vs.u + k);
		}
	}

	/* Shadow rays */
	rd_trace_shadow(r->rtscene, r->scene, rb, b, e, (int)r->set.trace_mode);

	/* Unoccluded shadow rays add their light; finished paths are
	 * deposited, and NaN and Inf never reach the accumulation */
	/* (every slot's shadow ray before any deposit: a slot's own
	 * shadow still comes before its deposit, and the deposits keep
	 * slot order) */
	uint32_t list[CHUNK];
	size_t nl = rd_raybuf_select_any(rb, b, e, RD_PATH_SHADOW, list);
	for (size_t j = 0; j < nl; j++) {
		size_t i = list[j];
		rd_raybuf_add_rad(rb, i, rd_raybuf_shadow_contrib(rb, i));
		rb->flags[i] &= (uint8_t)~RD_PATH_SHADOW;
	}
	nl = rd_raybuf_select_any(rb, b, e, RD_PATH_DONE, list);
	const uint8_t next = (!sync && r->allow_new) ? RD_PATH_NEW : 0;
	uint64_t paths = 0;
	for (size_t j = 0; j < nl; j++) {
		size_t i = list[j];
		rd_vec3 l = rd_raybuf_rad(rb, i);
		if (rd_v3_finite(l)) {
			rd_accum_add_half(&r->accum, rb->pixel[i], (int)((rb->sample[i] - 1) & 1u), l);
			paths++;
		}
		rb->flags[i] = next;
	}
	cs->c.paths += paths;
	cs->c.nan_inf_dropped += nl - paths;
	return rd_raybuf_count_any(rb, b, e, RD_PATH_ALIVE | RD_PATH_NEW);
}

static void chunk_task(void *ctx, int task, int worker)
{
	struct rd_renderer *r = ctx;
	task += (int)r->chunk0;
	size_t b = (size_t)task * CHUNK, e = b + CHUNK < r->nslots ? b + CHUNK : r->nslots;
	struct chunk_state *cs = &r->chunks[task];
	(void)worker;

	memset(&cs->c, 0, sizeof(cs->c));
	cs->started = 0;
	/* the tail of a sync pass: a chunk whose paths have all ended has
	 * nothing to scan until the next pass */
	if (r->set.regen == RD_REGEN_SYNC && !r->new_pass && cs->alive == 0)
		return;
	size_t alive = 0;
	int sync = r->set.regen == RD_REGEN_SYNC;
	for (int k = 0; k < r->set.bounces_per_tick; k++) {
		alive = step_chunk(r, b, e, cs, !sync || (r->new_pass && k == 0));
		/* sync: the chunk's pass has ended, its other steps would only scan */
		if (alive == 0 && sync)
			break;
	}
	cs->alive = alive;
}

uint64_t rd_renderer_tick_part(struct rd_renderer *r, struct rd_pool *pool, int allow_new,
			       int part, int nparts)
{
	size_t c0 = 0, c1 = r->nchunks;
	int adaptive = r->set.target_error > 0;
	if (r->set.regen == RD_REGEN_SYNC) {
		if (r->alive == 0) {
			if (!allow_new)
				return 0;
			/* adaptive: the tiles are decided before each pass */
			if (adaptive && r->passes > 0)
				adapt_update(r);
			if (r->want_remap)
				adapt_remap(r);
			memset(r->rb.flags, RD_PATH_NEW, r->nslots);
			r->passes++;
			r->new_pass = 1;
		}
		r->allow_new = 0;
	} else {
		if (adaptive && (nparts <= 1 || part == 0) && ++r->rounds % ADAPT_EVERY == 0 &&
		    !r->want_remap)
			adapt_update(r);
		/* a remap waits for the paths in flight to end */
		if (r->want_remap && r->alive == 0 && allow_new)
			adapt_remap(r);
		r->allow_new = allow_new && !r->want_remap;
		/* continuous slots are independent: a tick may run a part */
		if (nparts > 1 && part >= 0 && part < nparts) {
			c0 = r->nchunks * (size_t)part / (size_t)nparts;
			c1 = r->nchunks * (size_t)(part + 1) / (size_t)nparts;
		}
	}
	r->chunk0 = c0;
	if (c1 > c0)
		rd_pool_run(pool, (int)(c1 - c0), chunk_task, r);
	r->chunk0 = 0;
	r->new_pass = 0;

	/* Reduce in chunk order, so counts do not depend on the threads: the
	 * counters of the chunks that ran, the live paths of all */
	r->alive = 0;
	for (size_t k = 0; k < r->nchunks; k++) {
		const struct chunk_state *cs = &r->chunks[k];
		r->alive += cs->alive;
		if (k < c0 || k >= c1)
			continue;
		r->started += cs->started;
		r->totals.camera_rays += cs->c.camera_rays;
		r->totals.extension_rays += cs->c.extension_rays;
		r->totals.shadow_rays += cs->c.shadow_rays;
		r->totals.paths += cs->c.paths;
		r->totals.nan_inf_dropped += cs->c.nan_inf_dropped;
	}
	return r->alive;
}

uint64_t rd_renderer_tick(struct rd_renderer *r, struct rd_pool *pool, int allow_new)
{
	return rd_renderer_tick_part(r, pool, allow_new, 0, 1);
}

uint64_t rd_renderer_alive(const struct rd_renderer *r) { return r->alive; }
uint64_t rd_renderer_passes(const struct rd_renderer *r) { return r->passes; }
uint64_t rd_renderer_started(const struct rd_renderer *r) { return r->started; }
const struct rd_accum *rd_renderer_accum(const struct rd_renderer *r) { return &r->accum; }
void rd_renderer_counters(const struct rd_renderer *r, struct rd_render_counters *out)
{
	*out = r->totals;
}
const struct rd_render_settings *rd_renderer_settings(const struct rd_renderer *r)
{
	return &r->set;
}

void rd_renderer_record_rays(struct rd_renderer *r, struct rd_ray_record *buf, size_t cap)
{
	r->rec = buf;
	r->rec_cap = buf ? cap : 0;
	atomic_store(&r->rec_n, 0);
}

size_t rd_renderer_recorded(const struct rd_renderer *r)
{
	size_t n = atomic_load(&r->rec_n);
	return n < r->rec_cap ? n : r->rec_cap;
}
