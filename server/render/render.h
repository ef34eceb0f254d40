/* The render stage: a wavefront path tracer over a persistent ray buffer.
 * A tick advances every live path by bounces_per_tick bounces, in chunks of
 * the buffer spread over the pool; finished paths deposit into the
 * accumulation. render/ — driven by session/, never calls other stages. */
#ifndef RD_RENDER_H
#define RD_RENDER_H

#include <stdint.h>

#include "core/err.h"
#include "core/pool.h"
#include "render/accum.h"
#include "render/sampler.h"
#include "scene/accel.h"
#include "scene/scene.h"

enum rd_regen {
	RD_REGEN_SYNC = 0,      /* new camera rays only when every path has ended */
	RD_REGEN_CONTINUOUS = 1 /* a finished slot takes a new camera ray at once */
};

/* How incoherent (bounce and shadow) rays are traced. */
enum rd_trace_mode {
	RD_TRACE_SINGLE = 0, /* rtcIntersect1 / rtcOccluded1 */
	RD_TRACE_PACKET8 = 1 /* 8-wide packets, incoherent context */
};

/* Which estimators light a surface. */
enum rd_light_strategy {
	RD_LIGHTS_MIS = 0,  /* next-event estimation and BSDF sampling, power heuristic */
	RD_LIGHTS_NEE = 1,  /* next-event estimation only: emitters a light sampler
			     * covers count only through shadow rays */
	RD_LIGHTS_BSDF = 2  /* BSDF sampling only: no shadow rays (delta lights are
			     * never found, so they go dark) */
};

struct rd_render_settings {
	int width, height;
	int max_bounces;      /* at most N indirect bounces; -1: unbounded (RR ends paths) */
	int bounces_per_tick; /* >= 1 */
	enum rd_regen regen;
	uint32_t seed;
	int rr_depth; /* Russian roulette from this many reflections on; < 0: off */
	enum rd_sampler_kind sampler;
	enum rd_trace_mode trace_mode;
	int aovs; /* also accumulate first-hit albedo, normal and depth */
	/* additions for issue 7 (zero keeps the older behaviour but for
	 * one_stream, whose zero is the new two-stream sampling) */
	enum rd_light_strategy lights;
	/* Adaptive sampling toward an image relMSE estimate of target_error
	 * (0: off): every 8x8 tile stops taking new paths once its two-stream
	 * error is below its share of the target, a share proportional to its
	 * per-sample deviation (the allocation n ∝ σ that reaches the image
	 * target with the fewest samples); a tile stops no earlier than
	 * adaptive_min_spp samples a pixel (0: 16). */
	double target_error;
	int adaptive_min_spp;
	/* 1: one scrambled sequence per pixel (the sampling before issue 7)
	 * instead of two interleaved independent streams; the error estimate
	 * then overstates QMC error */
	int one_stream;
	/* 1: every hit through the general kernel, even where the features
	 * record allows the flat Lambert one (to measure what it buys) */
	int force_general;
	/* 1: the scalar reference path everywhere the integrator has a
	 * vector one: hits shaded one at a time by the scalar kernels even
	 * where the CPU has AVX2, paths started, camera rays written and
	 * misses shaded slot by slot (each vector path must match its scalar
	 * one bit for bit: tests/render/test_lambert8.c) */
	int scalar_shading;
};

/* Fills s with the defaults: 8 bounces, 1 bounce per tick, sync, seed 1,
 * RR from 3 reflections, Sobol sampler, 8-packet tracing. */
void rd_render_settings_default(struct rd_render_settings *s);

struct rd_render_counters {
	uint64_t camera_rays, extension_rays, shadow_rays;
	uint64_t paths;           /* deposited samples */
	uint64_t nan_inf_dropped; /* samples dropped because they were NaN or Inf */
};

struct rd_renderer;

/* Creates a renderer for scene + accel (both retained by reference: the
 * scene must outlive the renderer; the accel is retained). */
enum rd_status rd_renderer_create(struct rd_renderer **out, const struct rd_scene *scene,
				  struct rd_accel *accel, const struct rd_render_settings *s,
				  struct rd_error *err);
void rd_renderer_destroy(struct rd_renderer *r);
/* rd_renderer_tick over part `part` of `nparts` equal slices of the ray
 * buffer (continuous mode; sync ticks are whole), so a tick can be short
 * enough for an edit to wait little for it. */
uint64_t rd_renderer_tick_part(struct rd_renderer *r, struct rd_pool *pool, int allow_new,
			       int part, int nparts);
/* Starts over after an edit: re-reads the scene's camera, clears the
 * accumulation and counters, ends every path in flight. Not while a tick
 * runs. */
void rd_renderer_reset(struct rd_renderer *r);

/* Advances every live path by bounces_per_tick bounces on pool.
 * allow_new: sync mode — when no path is alive, start a new pass;
 * continuous mode — finished slots take new camera rays (0: drain).
 * Returns the number of paths still alive after the tick. */
uint64_t rd_renderer_tick(struct rd_renderer *r, struct rd_pool *pool, int allow_new);

/* Adaptive sampling (settings.target_error): changes the target between
 * ticks (0: off) and re-opens every tile. Not while a tick runs. */
void rd_renderer_set_target_error(struct rd_renderer *r, double target_error);
/* The fraction of pixels still taking new paths (1 without adaptive
 * sampling); whether every tile has met its share of the target (0
 * without adaptive sampling). Both as of the last tile update, which runs
 * every fourth whole tick (continuous) or at each pass (sync). */
double rd_renderer_active_fraction(const struct rd_renderer *r);
int rd_renderer_converged(const struct rd_renderer *r);

/* Paths alive now; passes started (sync); paths started (both modes). */
uint64_t rd_renderer_alive(const struct rd_renderer *r);
uint64_t rd_renderer_passes(const struct rd_renderer *r);
uint64_t rd_renderer_started(const struct rd_renderer *r);

const struct rd_accum *rd_renderer_accum(const struct rd_renderer *r);
void rd_renderer_counters(const struct rd_renderer *r, struct rd_render_counters *out);
const struct rd_render_settings *rd_renderer_settings(const struct rd_renderer *r);

/* Records of every ray traced, for benchmarking raw Embree on the same rays:
 * when set, the next ticks append rays (origin, direction, tnear, tfar and
 * kind 0 camera / 1 extension / 2 shadow) until cap is reached. */
struct rd_ray_record {
	float ox, oy, oz, tnear, dx, dy, dz, tfar;
	uint32_t kind;
};
void rd_renderer_record_rays(struct rd_renderer *r, struct rd_ray_record *buf, size_t cap);
size_t rd_renderer_recorded(const struct rd_renderer *r);

#endif
