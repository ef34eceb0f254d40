/* Benchmark of the render stage on builtin:cornell (and, at the end, on the
 * Stanford bunny and Sponza): renderer throughput, the
 * same rays traced by raw Embree without shading, trace modes, tick times and
 * thread scaling. `make bench` runs it and writes tests/bench/RESULTS.md. */
#include <embree3/rtcore.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/pool.h"
#include "core/rng.h"
#include "core/time.h"
#include "render/light.h"
#include "render/raybuf.h"
#include "render/render.h"
#include "render/sampler.h"
#include "render/trace.h"
#include "scene/accel.h"
#include "scene/features.h"
#include "scene/scene.h"
#include "session/session.h"

#define ALIGN64 __attribute__((aligned(64)))

#define SCENE "builtin:cornell"
#define SPP_512 16
#define SPP_256 64
#define RECORD_PASSES 2    /* passes of 512x512 rays replayed by raw Embree */
#define RAW_REPS 5         /* raw Embree: best of at least this many repetitions */
#define RAW_MIN_SECONDS 0.4 /* ... and of at least this long in all */
#define RAW_MAX_REPS 100
#define TRACE_ALT 3        /* renderer runs of each trace mode, alternating */
#define SCALE_ALT 2        /* renderer runs on 1 and on all threads, alternating */
#define RAW_BLOCK 4096     /* rays per pool task (a multiple of 16) */
#define CONT_WARMUP 32     /* continuous mode: ticks skipped before timing */
#define CONT_TICKS 600     /* continuous mode: ticks timed */

struct bench {
	struct rd_scene *scene;
	struct rd_rtdevice *dev;
	struct rd_accel *accel;
	RTCScene rtscene;
	struct rd_pool *pool_all, *pool_one;
	int nthreads;
	enum rd_trace_mode mode; /* the renderer's default */
	int mt_runs, short_runs; /* multi-thread renderer runs; those short of cores */
	FILE *md;
};

/* Everything goes to stdout and to the Markdown file. */
static void emit(struct bench *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void emit(struct bench *b, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	vprintf(fmt, ap);
	va_end(ap);
	if (b->md) {
		va_start(ap, fmt);
		vfprintf(b->md, fmt, ap);
		va_end(ap);
	}
}

/* --- machine facts --- */

static void read_loadavg(char *out, size_t cap)
{
	FILE *f = fopen("/proc/loadavg", "r");
	double a = 0, b = 0, c = 0;
	snprintf(out, cap, "unknown");
	if (!f)
		return;
	if (fscanf(f, "%lf %lf %lf", &a, &b, &c) == 3)
		snprintf(out, cap, "%.2f %.2f %.2f", a, b, c);
	fclose(f);
}

static void read_cpu_model(char *out, size_t cap)
{
	FILE *f = fopen("/proc/cpuinfo", "r");
	char line[512];
	snprintf(out, cap, "unknown");
	if (!f)
		return;
	while (fgets(line, sizeof(line), f)) {
		char *colon = strchr(line, ':');
		if (strncmp(line, "model name", 10) != 0 || !colon)
			continue;
		colon++;
		while (*colon == ' ' || *colon == '\t')
			colon++;
		colon[strcspn(colon, "\n")] = 0;
		snprintf(out, cap, "%s", colon);
		break;
	}
	fclose(f);
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

struct dist {
	double min, med, p95, max, mean;
};

/* Nearest-rank percentiles; sorts v. */
static struct dist dist_of(double *v, size_t n)
{
	struct dist d = {0};
	if (!n)
		return d;
	qsort(v, n, sizeof(double), cmp_double);
	size_t i95 = (size_t)ceil(0.95 * (double)n);
	d.min = v[0];
	d.med = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
	d.p95 = v[(i95 ? i95 : 1) - 1];
	d.max = v[n - 1];
	for (size_t i = 0; i < n; i++)
		d.mean += v[i];
	d.mean /= (double)n;
	return d;
}

/* --- renderer runs --- */

struct run {
	int width, height, threads, spp;
	enum rd_trace_mode mode;
	double wall, cpu;
	uint64_t ticks;
	struct rd_render_counters c;
};

static uint64_t run_rays(const struct run *r)
{
	return r->c.camera_rays + r->c.extension_rays + r->c.shadow_rays;
}

static int force_general; /* the kernel section: 1 sends every hit to the general kernel */

static void settings(struct rd_render_settings *s, int w, int h, enum rd_regen regen,
		     enum rd_trace_mode mode)
{
	rd_render_settings_default(s);
	s->width = w;
	s->height = h;
	s->regen = regen;
	s->trace_mode = mode;
	s->force_general = force_general;
}

/* Renders spp sync passes and times the whole tick loop. */
static int render_sync(struct bench *b, int w, int h, enum rd_trace_mode mode, int spp,
		       struct rd_pool *pool, struct run *out)
{
	struct rd_render_settings s;
	struct rd_renderer *r = NULL;
	struct rd_error err = {0};

	settings(&s, w, h, RD_REGEN_SYNC, mode);
	s.bounces_per_tick = RD_OFFLINE_SYNC_BOUNCES_PER_TICK; /* as rayd render */
	memset(out, 0, sizeof(*out));
	if (rd_renderer_create(&r, b->scene, b->accel, &s, &err)) {
		fprintf(stderr, "bench_render: %s\n", err.msg);
		return -1;
	}
	out->width = w;
	out->height = h;
	out->threads = rd_pool_threads(pool);
	out->spp = spp;
	out->mode = mode;
	double t0 = rd_time_now(), c0 = rd_time_process_cpu();
	for (;;) {
		int allow = rd_renderer_passes(r) < (uint64_t)spp;
		if (!allow && rd_renderer_alive(r) == 0)
			break;
		rd_renderer_tick(r, pool, allow);
		out->ticks++;
	}
	out->wall = rd_time_now() - t0;
	out->cpu = rd_time_process_cpu() - c0;
	rd_renderer_counters(r, &out->c);
	rd_renderer_destroy(r);
	if (out->threads > 1) {
		b->mt_runs++;
		b->short_runs += out->cpu < 0.9 * out->threads * out->wall;
	}
	return 0;
}

static void emit_run_header(struct bench *b)
{
	emit(b, "| resolution | trace | threads | spp | wall s | CPU s | Msamples/s | camera Mrays/s | "
		"extension Mrays/s | shadow Mrays/s | total Mrays/s | Mrays per CPU-s | rays/sample | "
		"cores used |\n");
	emit(b, "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
}

static const char *mode_name(enum rd_trace_mode m)
{
	return m == RD_TRACE_PACKET8 ? "packet8" : "single";
}

static void emit_run(struct bench *b, const struct run *r)
{
	double w = r->wall;
	emit(b, "| %4dx%-4d | %-7s | %d | %3d | %6.2f | %6.2f | %6.3f | %6.2f | %6.2f | %6.2f | %6.2f | "
		"%6.2f | %5.2f | %4.2f |\n",
	     r->width, r->height, mode_name(r->mode), r->threads, r->spp, w, r->cpu,
	     (double)r->c.paths / w * 1e-6, (double)r->c.camera_rays / w * 1e-6,
	     (double)r->c.extension_rays / w * 1e-6, (double)r->c.shadow_rays / w * 1e-6,
	     (double)run_rays(r) / w * 1e-6, (double)run_rays(r) / r->cpu * 1e-6,
	     (double)run_rays(r) / (double)r->c.paths, r->cpu / w);
}

/* --- raw Embree on recorded rays --- */

enum raw_method {
	RAW_INT1,          /* rtcIntersect1 */
	RAW_INT8_INCOH,    /* rtcIntersect8, incoherent context */
	RAW_INT8_COH,      /* rtcIntersect8, coherent context */
	RAW_INT16_COH,     /* rtcIntersect16, coherent context */
	RAW_INT16_COH_Q,   /* as above with a quarter of the lanes valid */
	RAW_OCC1,          /* rtcOccluded1 */
	RAW_OCC8_INCOH,    /* rtcOccluded8, incoherent context */
	RAW_OCC8_COH       /* rtcOccluded8, coherent context */
};

struct raw_job {
	RTCScene scene;
	const struct rd_ray_record *rays;
	size_t n;
	enum raw_method method;
	atomic_ullong traced, hits;
};

/* A fixed pseudo-random quarter of the lanes: the occupancy of camera
 * packets in continuous mode, where about one slot in four regenerates. */
static int quarter_lane(size_t i)
{
	uint32_t h = (uint32_t)i * 2654435761u;
	return (h >> 28) < 4;
}

static void raw_int1(struct raw_job *j, size_t b, size_t e, uint64_t *traced, uint64_t *hits)
{
	struct RTCIntersectContext ctx;
	rtcInitIntersectContext(&ctx);
	for (size_t i = b; i < e; i++) {
		const struct rd_ray_record *q = &j->rays[i];
		struct RTCRayHit rh;
		rh.ray.org_x = q->ox;
		rh.ray.org_y = q->oy;
		rh.ray.org_z = q->oz;
		rh.ray.dir_x = q->dx;
		rh.ray.dir_y = q->dy;
		rh.ray.dir_z = q->dz;
		rh.ray.tnear = q->tnear;
		rh.ray.tfar = q->tfar;
		rh.ray.time = 0;
		rh.ray.mask = 0xffffffffu;
		rh.ray.id = 0;
		rh.ray.flags = 0;
		rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
		rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
		rtcIntersect1(j->scene, &ctx, &rh);
		*hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
	}
	*traced += e - b;
}

static void raw_occ1(struct raw_job *j, size_t b, size_t e, uint64_t *traced, uint64_t *hits)
{
	struct RTCIntersectContext ctx;
	rtcInitIntersectContext(&ctx);
	for (size_t i = b; i < e; i++) {
		const struct rd_ray_record *q = &j->rays[i];
		struct RTCRay r;
		r.org_x = q->ox;
		r.org_y = q->oy;
		r.org_z = q->oz;
		r.dir_x = q->dx;
		r.dir_y = q->dy;
		r.dir_z = q->dz;
		r.tnear = q->tnear;
		r.tfar = q->tfar;
		r.time = 0;
		r.mask = 0xffffffffu;
		r.id = 0;
		r.flags = 0;
		rtcOccluded1(j->scene, &ctx, &r);
		*hits += r.tfar == -INFINITY;
	}
	*traced += e - b;
}

static void raw_int8(struct raw_job *j, size_t b, size_t e, int coherent, uint64_t *traced,
		     uint64_t *hits)
{
	struct RTCIntersectContext ctx;
	rtcInitIntersectContext(&ctx);
	ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
			     : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
	for (size_t g = b; g < e; g += 8) {
		ALIGN64 struct RTCRayHit8 rh;
		ALIGN64 int valid[8];
		size_t n = e - g < 8 ? e - g : 8;
		for (size_t k = 0; k < 8; k++) {
			const struct rd_ray_record *q = &j->rays[g + (k < n ? k : 0)];
			valid[k] = k < n ? -1 : 0;
			rh.ray.org_x[k] = q->ox;
			rh.ray.org_y[k] = q->oy;
			rh.ray.org_z[k] = q->oz;
			rh.ray.dir_x[k] = q->dx;
			rh.ray.dir_y[k] = q->dy;
			rh.ray.dir_z[k] = q->dz;
			rh.ray.tnear[k] = q->tnear;
			rh.ray.tfar[k] = q->tfar;
			rh.ray.time[k] = 0;
			rh.ray.mask[k] = 0xffffffffu;
			rh.ray.id[k] = (unsigned)k;
			rh.ray.flags[k] = 0;
			rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
			rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
		}
		rtcIntersect8(valid, j->scene, &ctx, &rh);
		for (size_t k = 0; k < n; k++)
			*hits += rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
		*traced += n;
	}
}

static void raw_occ8(struct raw_job *j, size_t b, size_t e, int coherent, uint64_t *traced,
		     uint64_t *hits)
{
	struct RTCIntersectContext ctx;
	rtcInitIntersectContext(&ctx);
	ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
			     : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
	for (size_t g = b; g < e; g += 8) {
		ALIGN64 struct RTCRay8 r;
		ALIGN64 int valid[8];
		size_t n = e - g < 8 ? e - g : 8;
		for (size_t k = 0; k < 8; k++) {
			const struct rd_ray_record *q = &j->rays[g + (k < n ? k : 0)];
			valid[k] = k < n ? -1 : 0;
			r.org_x[k] = q->ox;
			r.org_y[k] = q->oy;
			r.org_z[k] = q->oz;
			r.dir_x[k] = q->dx;
			r.dir_y[k] = q->dy;
			r.dir_z[k] = q->dz;
			r.tnear[k] = q->tnear;
			r.tfar[k] = q->tfar;
			r.time[k] = 0;
			r.mask[k] = 0xffffffffu;
			r.id[k] = (unsigned)k;
			r.flags[k] = 0;
		}
		rtcOccluded8(valid, j->scene, &ctx, &r);
		for (size_t k = 0; k < n; k++)
			*hits += r.tfar[k] == -INFINITY;
		*traced += n;
	}
}

/* Consecutive recorded camera rays are one 4x4 pixel tile, as the renderer
 * packs them. quarter: only quarter_lane() lanes are valid. */
static void raw_int16(struct raw_job *j, size_t b, size_t e, int quarter, uint64_t *traced,
		      uint64_t *hits)
{
	struct RTCIntersectContext ctx;
	rtcInitIntersectContext(&ctx);
	ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
	for (size_t g = b; g < e; g += 16) {
		ALIGN64 struct RTCRayHit16 rh;
		ALIGN64 int valid[16];
		size_t n = e - g < 16 ? e - g : 16;
		int any = 0;
		for (size_t k = 0; k < 16; k++) {
			const struct rd_ray_record *q = &j->rays[g + (k < n ? k : 0)];
			int on = k < n && (!quarter || quarter_lane(g + k));
			valid[k] = on ? -1 : 0;
			any |= on;
			rh.ray.org_x[k] = q->ox;
			rh.ray.org_y[k] = q->oy;
			rh.ray.org_z[k] = q->oz;
			rh.ray.dir_x[k] = q->dx;
			rh.ray.dir_y[k] = q->dy;
			rh.ray.dir_z[k] = q->dz;
			rh.ray.tnear[k] = q->tnear;
			rh.ray.tfar[k] = q->tfar;
			rh.ray.time[k] = 0;
			rh.ray.mask[k] = 0xffffffffu;
			rh.ray.id[k] = (unsigned)k;
			rh.ray.flags[k] = 0;
			rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
			rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
		}
		if (!any)
			continue;
		rtcIntersect16(valid, j->scene, &ctx, &rh);
		for (size_t k = 0; k < n; k++) {
			*hits += valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
			*traced += valid[k] != 0;
		}
	}
}

static void raw_task(void *ctx, int task, int worker)
{
	struct raw_job *j = ctx;
	size_t b = (size_t)task * RAW_BLOCK, e = b + RAW_BLOCK < j->n ? b + RAW_BLOCK : j->n;
	uint64_t traced = 0, hits = 0;
	(void)worker;

	rd_pool_set_ftz(); /* the pool sets it already; cheap, and this is what we measure */
	switch (j->method) {
	case RAW_INT1: raw_int1(j, b, e, &traced, &hits); break;
	case RAW_INT8_INCOH: raw_int8(j, b, e, 0, &traced, &hits); break;
	case RAW_INT8_COH: raw_int8(j, b, e, 1, &traced, &hits); break;
	case RAW_INT16_COH: raw_int16(j, b, e, 0, &traced, &hits); break;
	case RAW_INT16_COH_Q: raw_int16(j, b, e, 1, &traced, &hits); break;
	case RAW_OCC1: raw_occ1(j, b, e, &traced, &hits); break;
	case RAW_OCC8_INCOH: raw_occ8(j, b, e, 0, &traced, &hits); break;
	case RAW_OCC8_COH: raw_occ8(j, b, e, 1, &traced, &hits); break;
	}
	atomic_fetch_add(&j->traced, traced);
	atomic_fetch_add(&j->hits, hits);
}

struct raw_result {
	double seconds; /* the best repetition */
	uint64_t traced, hits;
};

static double raw_rate(const struct raw_result *r)
{
	return r->seconds > 0 ? (double)r->traced / r->seconds : 0;
}

/* Traces rays[0..n) with method on pool: the best of at least RAW_REPS
 * repetitions that take RAW_MIN_SECONDS in all, so a burst of other load on
 * the machine cannot spoil every repetition. */
static struct raw_result raw_trace(struct bench *b, struct rd_pool *pool,
				   const struct rd_ray_record *rays, size_t n, enum raw_method m)
{
	struct raw_result best = {0};
	struct raw_job j;
	int ntasks = (int)((n + RAW_BLOCK - 1) / RAW_BLOCK);

	j.scene = b->rtscene;
	j.rays = rays;
	j.n = n;
	j.method = m;
	double total = 0;
	for (int rep = 0; rep < RAW_MAX_REPS && (rep < RAW_REPS || total < RAW_MIN_SECONDS); rep++) {
		atomic_store(&j.traced, 0);
		atomic_store(&j.hits, 0);
		double t0 = rd_time_now();
		rd_pool_run(pool, ntasks, raw_task, &j);
		double t = rd_time_now() - t0;
		total += t;
		if (rep == 0 || t < best.seconds)
			best.seconds = t;
		best.traced = atomic_load(&j.traced);
		best.hits = atomic_load(&j.hits);
	}
	return best;
}

/* The recorded rays of RECORD_PASSES sync passes, split by kind. */
struct rays {
	struct rd_ray_record *all, *kind[3];
	size_t n[3];
	int truncated;
};

/* Records on one thread so each kind comes out in slot order, as the
 * renderer traces it (with several threads the chunks interleave). */
static int record_rays(struct bench *b, const struct run *ref, struct rays *out)
{
	struct rd_render_settings s;
	struct rd_renderer *r = NULL;
	struct rd_error err = {0};
	struct rd_render_counters c;
	size_t per_pass = (size_t)(run_rays(ref) / (uint64_t)ref->spp);
	size_t cap = per_pass * RECORD_PASSES + per_pass / 4 + 65536;

	memset(out, 0, sizeof(*out));
	out->all = malloc(cap * sizeof(*out->all));
	for (int k = 0; k < 3; k++)
		out->kind[k] = malloc(cap * sizeof(*out->all));
	if (!out->all || !out->kind[0] || !out->kind[1] || !out->kind[2]) {
		fprintf(stderr, "bench_render: out of memory for %zu recorded rays\n", cap);
		return -1;
	}
	settings(&s, ref->width, ref->height, RD_REGEN_SYNC, b->mode);
	if (rd_renderer_create(&r, b->scene, b->accel, &s, &err)) {
		fprintf(stderr, "bench_render: %s\n", err.msg);
		return -1;
	}
	rd_renderer_record_rays(r, out->all, cap);
	for (;;) {
		int allow = rd_renderer_passes(r) < RECORD_PASSES;
		if (!allow && rd_renderer_alive(r) == 0)
			break;
		rd_renderer_tick(r, b->pool_one, allow);
	}
	size_t n = rd_renderer_recorded(r);
	rd_renderer_counters(r, &c);
	rd_renderer_record_rays(r, NULL, 0);
	rd_renderer_destroy(r);
	out->truncated = n != c.camera_rays + c.extension_rays + c.shadow_rays;
	for (size_t i = 0; i < n; i++) {
		uint32_t k = out->all[i].kind;
		if (k < 3)
			out->kind[k][out->n[k]++] = out->all[i];
	}
	return 0;
}

static void rays_release(struct rays *r)
{
	free(r->all);
	for (int k = 0; k < 3; k++)
		free(r->kind[k]);
}

/* --- tick times --- */

struct ticks {
	size_t n;
	double *cpu, *wall;
	uint64_t *rays;
	uint64_t paths;
	double wall_total;
	uint64_t camera_rays;
};

/* Times each tick at w x h, 1 bounce a tick. Sync: every tick of spp
 * passes. Continuous: CONT_TICKS ticks after CONT_WARMUP untimed ones. */
static int time_ticks(struct bench *b, int w, int h, enum rd_regen regen, int spp,
		      struct ticks *out)
{
	struct rd_render_settings s;
	struct rd_renderer *r = NULL;
	struct rd_error err = {0};
	struct rd_render_counters c0, c1;
	size_t cap = regen == RD_REGEN_SYNC ? (size_t)spp * 64 : CONT_TICKS;

	memset(out, 0, sizeof(*out));
	out->cpu = malloc(cap * sizeof(double));
	out->wall = malloc(cap * sizeof(double));
	out->rays = malloc(cap * sizeof(uint64_t));
	if (!out->cpu || !out->wall || !out->rays)
		return -1;
	settings(&s, w, h, regen, b->mode);
	if (rd_renderer_create(&r, b->scene, b->accel, &s, &err)) {
		fprintf(stderr, "bench_render: %s\n", err.msg);
		return -1;
	}
	if (regen == RD_REGEN_CONTINUOUS)
		for (int k = 0; k < CONT_WARMUP; k++)
			rd_renderer_tick(r, b->pool_all, 1);
	rd_renderer_counters(r, &c0);
	double start = rd_time_now();
	while (out->n < cap) {
		int allow = regen == RD_REGEN_CONTINUOUS || rd_renderer_passes(r) < (uint64_t)spp;
		if (regen == RD_REGEN_SYNC && !allow && rd_renderer_alive(r) == 0)
			break;
		rd_renderer_counters(r, &c1);
		uint64_t before = c1.camera_rays + c1.extension_rays + c1.shadow_rays;
		double t0 = rd_time_now(), p0 = rd_time_process_cpu();
		rd_renderer_tick(r, b->pool_all, allow);
		double p1 = rd_time_process_cpu(), t1 = rd_time_now();
		rd_renderer_counters(r, &c1);
		out->cpu[out->n] = p1 - p0;
		out->wall[out->n] = t1 - t0;
		out->rays[out->n] = c1.camera_rays + c1.extension_rays + c1.shadow_rays - before;
		out->n++;
	}
	out->wall_total = rd_time_now() - start;
	rd_renderer_counters(r, &c1);
	out->paths = c1.paths - c0.paths;
	out->camera_rays = c1.camera_rays - c0.camera_rays;
	rd_renderer_destroy(r);
	return 0;
}

static void ticks_release(struct ticks *t)
{
	free(t->cpu);
	free(t->wall);
	free(t->rays);
}

/* --- shading pieces, one thread --- */

static volatile double bench_sink; /* keeps timed results alive */

struct pieces {
	double light_ns, sobol_ns, random_ns;             /* per call */
	double light8_ns, pairs_ns;                       /* per lane; per pair */
	double scan_camera_ns, scan_bounce_ns, scan_shadow_ns; /* per slot, no ray to trace */
};

/* rd_light_sample at the recorded shadow-ray origins (offset shading points). */
static double time_light_sample(struct bench *b, const struct rays *rays)
{
	size_t n = rays->n[2] < 1000000 ? rays->n[2] : 1000000;
	struct rd_light_sample ls;
	double best = 0, sink = 0;
	if (!n)
		return 0;
	for (int rep = 0; rep < RAW_REPS; rep++) {
		double t0 = rd_time_now();
		for (size_t i = 0; i < n; i++) {
			const struct rd_ray_record *q = &rays->kind[2][i];
			uint32_t h = rd_hash32((uint32_t)i);
			if (rd_light_sample(b->scene, NULL, rd_v3(q->ox, q->oy, q->oz), rd_u32_to_unit(h),
					    rd_u32_to_unit(rd_hash32(h ^ 1u)),
					    rd_u32_to_unit(rd_hash32(h ^ 2u)), &ls))
				sink += ls.pdf;
		}
		double t = (rd_time_now() - t0) / (double)n;
		if (rep == 0 || t < best)
			best = t;
	}
	bench_sink = sink;
	return best * 1e9;
}

/* rd_light_sample8 as the group kernels call it: eight recorded shadow-ray
 * origins a call, every lane asked; ns per lane */
static double time_light_sample8(struct bench *b, const struct rays *rays)
{
	size_t n = rays->n[2] < 1000000 ? rays->n[2] : 1000000;
	n &= ~(size_t)7;
	struct rd_light_lanes ll;
	double best = 0, sink = 0;
	if (!n)
		return 0;
	for (int rep = 0; rep < RAW_REPS; rep++) {
		double t0 = rd_time_now();
		for (size_t i = 0; i < n; i += 8) {
			float px[8], py[8], pz[8], up[8], u1[8], u2[8];
			for (int l = 0; l < 8; l++) {
				const struct rd_ray_record *q = &rays->kind[2][i + (size_t)l];
				uint32_t h = rd_hash32((uint32_t)(i + (size_t)l));
				px[l] = q->ox, py[l] = q->oy, pz[l] = q->oz;
				up[l] = rd_u32_to_unit(h);
				u1[l] = rd_u32_to_unit(rd_hash32(h ^ 1u));
				u2[l] = rd_u32_to_unit(rd_hash32(h ^ 2u));
			}
			if (rd_light_sample8(b->scene, NULL, px, py, pz, NULL, NULL, NULL, 0, up, u1, u2,
					     0xffu, &ll))
				sink += ll.pdf[0];
		}
		double t = (rd_time_now() - t0) / (double)n;
		if (rep == 0 || t < best)
			best = t;
	}
	bench_sink = sink;
	return best * 1e9;
}

/* rd_sampler_pairs_n, Sobol, as the renderer draws a step's values: 512
 * paths (a chunk) and 4 pairs each; ns per pair */
static double time_sampler_pairs(void)
{
	enum { N = 512, PAIRS = 4, CALLS = 4096 };
	static uint32_t ph[N], index[N], rindex[N], dim0[N];
	static float out[2 * PAIRS * N];
	double best = 0;
	for (int k = 0; k < N; k++) {
		ph[k] = rd_hash32((uint32_t)k);
		index[k] = (uint32_t)k & 63u;
		rindex[k] = rd_sampler_index_reversed(index[k]);
		dim0[k] = (uint32_t)k % 25u;
	}
	for (int rep = 0; rep < RAW_REPS; rep++) {
		double t0 = rd_time_now();
		for (int c = 0; c < CALLS; c++) {
			ph[c & (N - 1)] ^= (uint32_t)c; /* a new batch each call */
			rd_sampler_pairs_n(RD_SAMPLER_SOBOL, N, ph, index, rindex, dim0, PAIRS, out, N);
		}
		double t = (rd_time_now() - t0) / ((double)CALLS * N * PAIRS);
		if (rep == 0 || t < best)
			best = t;
	}
	bench_sink = out[7];
	return best * 1e9;
}

static double time_sampler(enum rd_sampler_kind kind)
{
	const uint32_t n = 1u << 22;
	double best = 0;
	float acc = 0;
	for (int rep = 0; rep < RAW_REPS; rep++) {
		double t0 = rd_time_now();
		for (uint32_t i = 0; i < n; i++) {
			float u[2];
			rd_sampler_2d(kind, 1u, i >> 6, i & 63u, (i >> 3) % 25u, u);
			acc += u[0] + u[1];
		}
		double t = (rd_time_now() - t0) / (double)n;
		if (rep == 0 || t < best)
			best = t;
	}
	bench_sink = acc;
	return best * 1e9;
}

/* The trace functions on a buffer with no ray to trace: what every step pays
 * per slot before any query. */
static int time_scans(struct bench *b, struct pieces *p)
{
	struct rd_raybuf rb;
	struct rd_error err = {0};
	const size_t n = 65536;
	const int reps = 200;
	double best[3] = {0, 0, 0};
	if (rd_raybuf_init(&rb, n, &err)) {
		fprintf(stderr, "bench_render: %s\n", err.msg);
		return -1;
	}
	for (int k = 0; k < 3; k++)
		for (int rep = 0; rep < RAW_REPS; rep++) {
			double t0 = rd_time_now();
			for (int i = 0; i < reps; i++) {
				if (k == 0)
					rd_trace_closest_camera(b->rtscene, &rb, 0, n);
				else if (k == 1)
					rd_trace_closest_bounce(b->rtscene, &rb, 0, n, (int)b->mode);
				else
					rd_trace_shadow(b->rtscene, b->scene, &rb, 0, n, (int)b->mode);
			}
			double t = (rd_time_now() - t0) / ((double)reps * (double)n);
			if (rep == 0 || t < best[k])
				best[k] = t;
		}
	rd_raybuf_release(&rb);
	p->scan_camera_ns = best[0] * 1e9;
	p->scan_bounce_ns = best[1] * 1e9;
	p->scan_shadow_ns = best[2] * 1e9;
	return 0;
}

/* --- the report --- */

static void emit_raw_row(struct bench *b, const char *kind, const char *query,
			 const struct raw_result *r, double base)
{
	emit(b, "| %-9s | %-35s | %9" PRIu64 " | %7.2f | %5.2fx | %5.1f%% |\n", kind, query,
	     r->traced, raw_rate(r) * 1e-6, base > 0 ? raw_rate(r) / base : 0,
	     r->traced ? 100.0 * (double)r->hits / (double)r->traced : 0);
}

static void emit_ticks(struct bench *b, const char *name, struct ticks *t, const char *note)
{
	double *cpu = malloc(t->n * sizeof(double)), *wall = malloc(t->n * sizeof(double));
	if (!cpu || !wall) {
		free(cpu);
		free(wall);
		return;
	}
	memcpy(cpu, t->cpu, t->n * sizeof(double));
	memcpy(wall, t->wall, t->n * sizeof(double));
	struct dist dc = dist_of(cpu, t->n), dw = dist_of(wall, t->n);
	emit(b, "| %-10s | %4zu | CPU  | %7.2f | %7.2f | %7.2f | %7.2f | %5.2f | %s |\n", name, t->n,
	     dc.min * 1e3, dc.med * 1e3, dc.p95 * 1e3, dc.max * 1e3, dc.med > 0 ? dc.p95 / dc.med : 0,
	     note);
	emit(b, "| %-10s | %4zu | wall | %7.2f | %7.2f | %7.2f | %7.2f | %5.2f | %s |\n", name, t->n,
	     dw.min * 1e3, dw.med * 1e3, dw.p95 * 1e3, dw.max * 1e3, dw.med > 0 ? dw.p95 / dw.med : 0,
	     note);
	free(cpu);
	free(wall);
}

static double p95_over_median(const double *v, size_t n)
{
	double *c = malloc(n * sizeof(double));
	if (!c)
		return 0;
	memcpy(c, v, n * sizeof(double));
	struct dist d = dist_of(c, n);
	free(c);
	return d.med > 0 ? d.p95 / d.med : 0;
}

static double ticks_p95_over_median(const struct ticks *t) { return p95_over_median(t->cpu, t->n); }
static double ticks_p95_over_median_wall(const struct ticks *t)
{
	return p95_over_median(t->wall, t->n);
}

/* --- real geometry --- */

#define REAL_SPP 64 /* spp of the 256x256 real-geometry runs: at 16 a 2-thread bunny
                     * run lasted 0.2 s and its ratio swung 0.35-0.43 */
#define REAL_PAIRS 5 /* alternated renderer run / raw trace pairs on all threads */
#define SEC2_PAIRS 5 /* the same for section 2's 512x512 run */
#define REAL_PAIRS1 3 /* ... and on 1 thread */

static const struct {
	const char *name, *path;
} real_scenes[] = {
	{"Stanford bunny", "../shared/scenes/stanford-bunny/bun_zipper.ply"},
	{"Sponza (Dabrovic)", "../shared/scenes/sponza-dabrovic/sponza.obj.gz"},
	/* the usual benchmark view: inside the atrium, sun and sky */
	{"Sponza, interior", "tests/bench/scenes/sponza_interior.json"},
};
#define NREAL ((int)(sizeof(real_scenes) / sizeof(real_scenes[0])))

struct real {
	int ok;
	size_t ntriangles;
	double build_ms;
	struct run all, one;     /* the fastest all-thread and 1-thread runs */
	double raw_rate[3];      /* raw Embree, all threads, the renderer's query per kind:
				  * the fastest of the pairs */
	double raw_one_s;        /* raw 1-thread time for the fastest 1-thread run's rays */
	double cpu_one_s;        /* CPU time of the fastest 1-thread run */
	/* renderer / raw of each alternated pair: raw time for the run's rays
	 * (its kinds at the pair's raw rates) over the run's wall time */
	double pair[REAL_PAIRS], pair1[REAL_PAIRS1];
	double hit[3];           /* raw hit (occluded) fraction per kind */
	size_t recorded;
};

/* Loads path, renders it at 256x256 and traces its recorded rays with raw
 * Embree; the bench's scene, accel and handle are swapped in and back. */
static int bench_real(struct bench *b, const char *path, struct real *out)
{
	struct rd_scene *scene0 = b->scene;
	struct rd_accel *accel0 = b->accel;
	RTCScene rt0 = b->rtscene;
	struct rd_scene *scene = NULL;
	struct rd_accel *accel = NULL;
	struct rd_error err = {0};
	int rc = -1;

	memset(out, 0, sizeof(*out));
	if (rd_scene_load(path, &scene, &err)) {
		fprintf(stderr, "bench_render: skipping %s: %s\n", path, err.msg);
		return -1;
	}
	if (rd_accel_build(b->dev, scene, &accel, &err)) {
		fprintf(stderr, "bench_render: skipping %s: BVH build failed: %s\n", path, err.msg);
		rd_scene_destroy(scene);
		return -1;
	}
	b->scene = scene;
	b->accel = accel;
	b->rtscene = (RTCScene)rd_accel_handle(accel);
	out->ntriangles = scene->ntriangles;
	out->build_ms = rd_accel_build_seconds(accel) * 1e3;

	/* the rays of a first run's passes, then pairs of a render and raw
	 * Embree on those rays, one after the other, so a change in the
	 * machine's speed (this VM's moves by 1.3x) hits both sides of a pair */
	struct run r0;
	if (render_sync(b, 256, 256, b->mode, REAL_SPP, b->pool_all, &r0))
		goto done;
	struct rays rays;
	if (record_rays(b, &r0, &rays)) {
		rays_release(&rays);
		goto done;
	}
	out->recorded = rays.n[0] + rays.n[1] + rays.n[2];
	enum raw_method m[3] = {RAW_INT16_COH,
				b->mode == RD_TRACE_PACKET8 ? RAW_INT8_INCOH : RAW_INT1,
				b->mode == RD_TRACE_PACKET8 ? RAW_OCC8_INCOH : RAW_OCC1};
	for (int i = 0; i < REAL_PAIRS + REAL_PAIRS1; i++) {
		int one = i >= REAL_PAIRS;
		struct rd_pool *pool = one ? b->pool_one : b->pool_all;
		struct run r;
		if (render_sync(b, 256, 256, b->mode, REAL_SPP, pool, &r)) {
			rays_release(&rays);
			goto done;
		}
		double cnt[3] = {(double)r.c.camera_rays, (double)r.c.extension_rays,
				 (double)r.c.shadow_rays};
		double raw_s = 0, rate[3];
		for (int k = 0; k < 3; k++) {
			struct raw_result ra = raw_trace(b, pool, rays.kind[k], rays.n[k], m[k]);
			rate[k] = raw_rate(&ra);
			raw_s += rate[k] > 0 ? cnt[k] / rate[k] : 0;
			if (!one) {
				if (rate[k] > out->raw_rate[k])
					out->raw_rate[k] = rate[k];
				out->hit[k] = ra.traced ? (double)ra.hits / (double)ra.traced : 0;
			}
		}
		if (one) {
			out->pair1[i - REAL_PAIRS] = raw_s / r.wall;
			if (i == REAL_PAIRS || r.wall < out->one.wall) {
				out->one = r;
				out->raw_one_s = raw_s;
			}
		} else {
			out->pair[i] = raw_s / r.wall;
			if (i == 0 || r.wall < out->all.wall)
				out->all = r;
		}
	}
	out->cpu_one_s = out->one.cpu;
	rays_release(&rays);
	out->ok = 1;
	rc = 0;
done:
	b->scene = scene0;
	b->accel = accel0;
	b->rtscene = rt0;
	rd_accel_release(accel);
	rd_scene_destroy(scene);
	return rc;
}

static void emit_real(struct bench *b)
{
	struct real res[NREAL];
	int any = 0;
	for (int i = 0; i < NREAL; i++) {
		printf("bench_render: real geometry: %s\n", real_scenes[i].path);
		fflush(stdout);
		any |= bench_real(b, real_scenes[i].path, &res[i]) == 0;
	}
	emit(b, "## Real geometry (256x256, %d spp, sync, default settings)\n\n", REAL_SPP);
	emit(b, "Scenes loaded with `rd_scene_load` (default camera and light rig where the file "
		 "has none), paths relative to the repository root. Raw Embree: %d sync passes "
		 "recorded with `rd_renderer_record_rays` and traced with the renderer's default "
		 "queries (%s), best of at least %d repetitions and %.1f s, as in section 2. "
		 "Renderer and raw Embree alternate: %d pairs of a render on %d threads and raw "
		 "Embree on as many, then %d pairs on 1 thread, so that a change in the machine's "
		 "speed between runs falls on both sides of a pair. The first table shows the "
		 "fastest run of each thread count.\n\n",
	     RECORD_PASSES, mode_name(b->mode), RAW_REPS, RAW_MIN_SECONDS, REAL_PAIRS, b->nthreads,
	     REAL_PAIRS1);
	for (int i = 0; i < NREAL; i++)
		if (!res[i].ok)
			emit(b, "- %s (`%s`): **skipped**, it failed to load or render (see the "
				 "bench's stderr).\n", real_scenes[i].name, real_scenes[i].path);
	if (!any) {
		emit(b, "\n");
		return;
	}
	emit(b, "| scene | triangles | BVH ms | threads | wall s | CPU s | Msamples/s | camera "
		 "Mrays/s | extension Mrays/s | shadow Mrays/s | total Mrays/s | rays/sample |\n");
	emit(b, "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
	for (int i = 0; i < NREAL; i++) {
		if (!res[i].ok)
			continue;
		const struct run *rs[2] = {&res[i].all, &res[i].one};
		for (int j = 0; j < 2; j++) {
			const struct run *r = rs[j];
			double w = r->wall;
			emit(b, "| %s | %zu | %.1f | %d | %6.3f | %6.3f | %6.3f | %6.2f | %6.2f | %6.2f "
				"| %6.2f | %5.2f |\n",
			     real_scenes[i].name, res[i].ntriangles, res[i].build_ms, r->threads, w,
			     r->cpu, (double)r->c.paths / w * 1e-6, (double)r->c.camera_rays / w * 1e-6,
			     (double)r->c.extension_rays / w * 1e-6, (double)r->c.shadow_rays / w * 1e-6,
			     (double)run_rays(r) / w * 1e-6, (double)run_rays(r) / (double)r->c.paths);
		}
	}
	emit(b, "\nRenderer ÷ raw Embree on the same rays: per kind, the fastest run's rays/s of "
		 "that kind (%d threads) over raw Embree's fastest; overall, for each pair, raw time "
		 "for the run's ray mix over the run's wall time: the median of the pairs and, in "
		 "brackets, their range (goal: >= 0.8). \"CPU outside Embree\" is 1 - raw 1-thread "
		 "Embree time for the 1-thread run's rays / that run's CPU time: shading, sampling, "
		 "ray generation, buffer scans and the pool. \"hit\" is raw Embree's hit rate "
		 "(occluded for shadow rays).\n\n", b->nthreads);
	emit(b, "| scene | raw camera Mrays/s | raw extension Mrays/s | raw shadow Mrays/s | camera "
		 "ratio | extension ratio | shadow ratio | **renderer ÷ raw, %d threads** | "
		 "renderer ÷ raw, 1 thread | CPU outside Embree | hit %% camera / ext. / shadow |\n", b->nthreads);
	emit(b, "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
	for (int i = 0; i < NREAL; i++) {
		const struct real *r = &res[i];
		if (!r->ok)
			continue;
		double cnt[3] = {(double)r->all.c.camera_rays, (double)r->all.c.extension_rays,
				 (double)r->all.c.shadow_rays};
		double ratio[3];
		for (int k = 0; k < 3; k++)
			ratio[k] = r->raw_rate[k] > 0 ? cnt[k] / r->all.wall / r->raw_rate[k] : 0;
		double pa[REAL_PAIRS], p1[REAL_PAIRS1];
		memcpy(pa, r->pair, sizeof(pa));
		memcpy(p1, r->pair1, sizeof(p1));
		qsort(pa, REAL_PAIRS, sizeof(double), cmp_double);
		qsort(p1, REAL_PAIRS1, sizeof(double), cmp_double);
		emit(b, "| %s | %7.2f | %7.2f | %7.2f | %5.3f | %5.3f | %5.3f | **%5.3f** (%.3f-%.3f) "
			"| %5.3f (%.3f-%.3f) | %4.1f%% | %.0f / %.0f / %.0f |\n",
		     real_scenes[i].name, r->raw_rate[0] * 1e-6, r->raw_rate[1] * 1e-6,
		     r->raw_rate[2] * 1e-6, ratio[0], ratio[1], ratio[2], pa[REAL_PAIRS / 2], pa[0],
		     pa[REAL_PAIRS - 1], p1[REAL_PAIRS1 / 2], p1[0], p1[REAL_PAIRS1 - 1],
		     r->cpu_one_s > 0 ? 100.0 * (1.0 - r->raw_one_s / r->cpu_one_s) : 0,
		     100 * r->hit[0], 100 * r->hit[1], 100 * r->hit[2]);
	}
	emit(b, "\n");
	fflush(stdout);
}

/* What the flat Lambert kernel buys: each scene rendered with the kernel
 * the features record picks and with every hit forced through the general
 * kernel, alternating, on all threads; best of KERNEL_ALT each. */
#define KERNEL_ALT 7
static const struct {
	const char *name, *path;
	int spp; /* 0: REAL_SPP */
} kernel_scenes[] = {
	{"builtin:cornell", "builtin:cornell", 0},
	{"CornellBox-Original (OBJ/MTL)", "../shared/scenes/cornell-box/CornellBox-Original.obj", 0},
	{"glTF Duck (textured PBR)", "../shared/scenes/gltf-duck/Duck.gltf", 0},
	/* textured Lambert (OBJ/MTL): 8 spp, a render there costs 12x the Duck's */
	{"Sponza, interior (textured OBJ)", "tests/bench/scenes/sponza_interior.json", 8},
};

static void emit_kernels(struct bench *b)
{
	size_t n = sizeof(kernel_scenes) / sizeof(kernel_scenes[0]);
	struct rd_scene *scene0 = b->scene;
	struct rd_accel *accel0 = b->accel;
	RTCScene rt0 = b->rtscene;
	emit(b, "## Specialised kernels (256x256, sync, %d threads)\n\n", b->nthreads);
	emit(b, "Each scene rendered with the kernels picked per hit (`auto`: the flat "
		 "Lambert kernel for untextured opaque Lambert triangles without vertex normals, "
		 "the smooth Lambert kernel for those with vertex normals, the textured Lambert "
		 "kernel for opaque Lambert materials with a base-colour texture or normal map, the "
		 "plastic kernel for opaque rough plastics, all four eight hits at a time in AVX2, "
		 "else the general one; `--stats` names them and why) and with every hit forced "
		 "through the general kernel (`force_general`), runs alternated, best of %d each; CPU s is the least CPU time of those runs. "
		 "Both estimate the same image (the general kernel's BSDF is Lambert there too). "
		 "Besides the kernel, every scene skips what its record says it lacks: next-event "
		 "estimation without lights, environment lookups without an environment, alpha "
		 "tests and the shadow-ray filter without cut-outs, ray cones without textures.\n\n",
	     KERNEL_ALT);
	emit(b, "| scene | spp | kernel picked | auto Msamples/s | general Msamples/s | auto CPU s | "
		 "general CPU s | speed-up (wall) | speed-up (CPU) |\n"
		 "|---|--:|---|--:|--:|--:|--:|--:|--:|\n");
	for (size_t i = 0; i < n; i++) {
		struct rd_scene *scene = NULL;
		struct rd_accel *accel = NULL;
		struct rd_error err = {0};
		printf("bench_render: kernels: %s\n", kernel_scenes[i].path);
		fflush(stdout);
		if (rd_scene_load(kernel_scenes[i].path, &scene, &err) ||
		    rd_accel_build(b->dev, scene, &accel, &err)) {
			emit(b, "| %s | | skipped: %s | | | | | |\n", kernel_scenes[i].name, err.msg);
			rd_scene_destroy(scene);
			continue;
		}
		b->scene = scene;
		b->accel = accel;
		b->rtscene = (RTCScene)rd_accel_handle(accel);
		struct run best[2];
		double cpu_min[2] = {0, 0};
		int ok = 1, spp = kernel_scenes[i].spp ? kernel_scenes[i].spp : REAL_SPP;
		memset(best, 0, sizeof(best));
		for (int k = 0; k < KERNEL_ALT && ok; k++)
			for (int g = 0; g < 2 && ok; g++) {
				struct run r;
				force_general = g;
				ok = render_sync(b, 256, 256, b->mode, spp, b->pool_all, &r) == 0;
				if (ok && (k == 0 || r.wall < best[g].wall))
					best[g] = r;
				if (ok && (k == 0 || r.cpu < cpu_min[g]))
					cpu_min[g] = r.cpu;
			}
		force_general = 0;
		struct rd_scene_features f;
		rd_scene_features(scene, &f);
		if (ok)
			emit(b, "| %s | %d | %s | %.3f | %.3f | %.3f | %.3f | **%.2fx** | %.2fx |\n",
			     kernel_scenes[i].name, spp,
			     f.flat_lambert   ? "flat Lambert, every hit"
			     : f.lambert_only ? "Lambert (flat and smooth)"
					      : "general (Lambert kernels for plain and textured Lambert hits)",
			     (double)best[0].c.paths / best[0].wall * 1e-6,
			     (double)best[1].c.paths / best[1].wall * 1e-6, cpu_min[0], cpu_min[1],
			     best[1].wall / best[0].wall, cpu_min[1] / cpu_min[0]);
		b->scene = scene0;
		b->accel = accel0;
		b->rtscene = rt0;
		rd_accel_release(accel);
		rd_scene_destroy(scene);
	}
	emit(b, "\nSpeed-up: the general kernel's time over auto's, best wall and least CPU "
		 "time of the runs. Runs of the same kernel here differ by up to 15 %% between "
		 "bench runs on this shared VM: a speed-up below about 1.15x is within that "
		 "noise.\n\n");
	fflush(stdout);
}

int main(int argc, char **argv)
{
	/* --real, --kernels: only the real-geometry or the kernels section,
	 * printed (for quick runs) */
	int real_only = argc > 1 && strcmp(argv[1], "--real") == 0;
	int kernels_only = argc > 1 && strcmp(argv[1], "--kernels") == 0;
	const char *path = argc > 1 && !real_only && !kernels_only ? argv[1] : "tests/bench/RESULTS.md";
	struct bench b = {0};
	struct rd_error err = {0};
	char load0[64], load1[64], cpu_model[256], date[64];
	time_t now = time(NULL);
	int rc = 1;

	read_loadavg(load0, sizeof(load0));
	read_cpu_model(cpu_model, sizeof(cpu_model));
	strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S %Z", localtime(&now));
	b.nthreads = rd_pool_cpu_count();
	struct rd_render_settings defaults;
	rd_render_settings_default(&defaults);
	b.mode = defaults.trace_mode;
	if (rd_scene_load(SCENE, &b.scene, &err) || rd_rtdevice_create(&b.dev, 0, &err) ||
	    rd_accel_build(b.dev, b.scene, &b.accel, &err) ||
	    rd_pool_create(&b.pool_all, b.nthreads, &err) || rd_pool_create(&b.pool_one, 1, &err)) {
		fprintf(stderr, "bench_render: setup failed: %s\n", err.msg);
		goto out;
	}
	b.rtscene = (RTCScene)rd_accel_handle(b.accel);
	if (real_only || kernels_only) {
		if (real_only)
			emit_real(&b);
		else
			emit_kernels(&b);
		rc = 0;
		goto out;
	}
	b.md = fopen(path, "w");
	if (!b.md) {
		fprintf(stderr, "bench_render: cannot write %s\n", path);
		goto out;
	}

	emit(&b, "# rayd render benchmark\n\n");
	emit(&b, "Reproduce with `make bench` (it runs `tests/bench/run.sh`, which runs "
		 "`build/tests/bench/bench_render tests/bench/RESULTS.md`).\n\n");
	emit(&b, "- date: %s\n", date);
	emit(&b, "- CPU: %s, %d threads used (one per online CPU)\n", cpu_model, b.nthreads);
	emit(&b, "- Embree %s; scene %s, %zu triangles, BVH build %.1f ms\n", RTC_VERSION_STRING,
	     SCENE, b.scene->ntriangles, rd_accel_build_seconds(b.accel) * 1e3);
	emit(&b, "- renderer defaults (`rd_render_settings_default`): max %d bounces, RR from %d, "
		 "%s sampler, %d bounce a tick, %s tracing; sync unless stated, and sync runs "
		 "take `rayd render`'s %d bounces a tick (each tick a whole pass: a chunk runs its "
		 "paths to their end) except the tick times of section 4\n",
	     defaults.max_bounces, defaults.rr_depth,
	     defaults.sampler == RD_SAMPLER_SOBOL ? "Sobol" : "random", defaults.bounces_per_tick,
	     mode_name(defaults.trace_mode), RD_OFFLINE_SYNC_BOUNCES_PER_TICK);
	emit(&b, "- load average at start: %s\n\n", load0);
	emit(&b, "The machine is shared: every number is wall-clock on this VM at this time. "
		 "\"Mrays per CPU-s\" divides by the process CPU time and is less sensitive to "
		 "other load.\n\n");
	fflush(stdout);

	/* 1. Renderer throughput */
	struct run r512, r256, alt[TRACE_ALT][2];
	if (render_sync(&b, 512, 512, b.mode, SPP_512, b.pool_all, &r512) ||
	    render_sync(&b, 256, 256, b.mode, SPP_256, b.pool_all, &r256))
		goto out;
	emit(&b, "## 1. Renderer throughput (sync, default settings, all threads)\n\n");
	emit_run_header(&b);
	emit_run(&b, &r512);
	emit_run(&b, &r256);
	emit(&b, "\nPer-kind Mrays/s are that kind's ray count over the whole wall time. \"cores "
		 "used\" is CPU s / wall s: below the thread count, the threads were waiting for "
		 "each other or for a core the machine gave to someone else.\n\n");
	fflush(stdout);

	/* Raw Embree on the recorded rays, every query type */
	struct rays rays;
	if (record_rays(&b, &r512, &rays))
		goto out;
	enum { CAM1, CAM16, CAM16Q, EXT1, EXT8I, EXT8C, SHA1, SHA8I, SHA8C, NRAW };
	static const struct {
		int kind;
		enum raw_method m;
		const char *query;
	} rq[NRAW] = {
		{0, RAW_INT1, "rtcIntersect1"},
		{0, RAW_INT16_COH, "rtcIntersect16, coherent"},
		{0, RAW_INT16_COH_Q, "rtcIntersect16, coherent, 1/4 lanes"},
		{1, RAW_INT1, "rtcIntersect1"},
		{1, RAW_INT8_INCOH, "rtcIntersect8, incoherent"},
		{1, RAW_INT8_COH, "rtcIntersect8, coherent"},
		{2, RAW_OCC1, "rtcOccluded1"},
		{2, RAW_OCC8_INCOH, "rtcOccluded8, incoherent"},
		{2, RAW_OCC8_COH, "rtcOccluded8, coherent"},
	};
	struct raw_result raw[NRAW];
	for (int q = 0; q < NRAW; q++)
		raw[q] = raw_trace(&b, b.pool_all, rays.kind[rq[q].kind], rays.n[rq[q].kind], rq[q].m);
	/* the renderer's queries in its default mode */
	int use[3] = {CAM16, b.mode == RD_TRACE_PACKET8 ? EXT8I : EXT1,
		      b.mode == RD_TRACE_PACKET8 ? SHA8I : SHA1};

	/* 2. The same rays, raw Embree */
	double raw_s[3], ren_rate[3], counts[3] = {(double)r512.c.camera_rays,
						   (double)r512.c.extension_rays,
						   (double)r512.c.shadow_rays};
	double nrays = counts[0] + counts[1] + counts[2];
	const char *kinds[3] = {"camera", "extension", "shadow"};
	double raw_total = 0;
	for (int k = 0; k < 3; k++) {
		double rate = raw_rate(&raw[use[k]]);
		raw_s[k] = rate > 0 ? counts[k] / rate : 0;
		ren_rate[k] = counts[k] / r512.wall;
		raw_total += raw_s[k];
	}
	emit(&b, "## 2. Renderer vs raw Embree on the same rays (512x512, %d threads)\n\n",
	     b.nthreads);
	emit(&b, "%d sync passes were recorded with `rd_renderer_record_rays` (on one thread, so "
		 "each kind is in the renderer's slot order: camera rays in 4x4 tiles) — %zu camera, "
		 "%zu extension, %zu shadow rays%s. Raw Embree traces exactly those rays with the "
		 "renderer's query types in its default mode (%s) on %d pool threads (FTZ/DAZ set "
		 "in each), no shading, best of at least %d repetitions and %.1f s. The ratio is the "
		 "renderer's rays/s of a kind (its count in the 512x512 run of section 1 over the "
		 "whole wall time) divided by raw Embree's rays/s for that kind: the share of the "
		 "renderer's wall time that tracing that kind alone would take. The shares add up "
		 "to the overall ratio, total raw time for the renderer's ray mix over the "
		 "renderer's wall time.\n\n",
	     RECORD_PASSES, rays.n[0], rays.n[1], rays.n[2],
	     rays.truncated ? " (the buffer filled up: truncated)" : "", mode_name(b.mode),
	     b.nthreads, RAW_REPS, RAW_MIN_SECONDS);
	emit(&b, "| kind | query | raw Mrays/s | renderer Mrays/s | renderer / raw | raw time for the "
		 "renderer's %.0f rays |\n", nrays);
	emit(&b, "|---|---|--:|--:|--:|--:|\n");
	for (int k = 0; k < 3; k++)
		emit(&b, "| %-9s | %-25s | %7.2f | %6.2f | %5.3f | %6.3f s |\n", kinds[k],
		     rq[use[k]].query, raw_rate(&raw[use[k]]) * 1e-6, ren_rate[k] * 1e-6,
		     raw_rate(&raw[use[k]]) > 0 ? ren_rate[k] / raw_rate(&raw[use[k]]) : 0, raw_s[k]);
	emit(&b, "| **all**   | the mix above             | %7.2f | %6.2f | **%5.3f** | %6.3f s of "
		 "%.3f s |\n\n",
	     raw_total > 0 ? nrays / raw_total * 1e-6 : 0, nrays / r512.wall * 1e-6,
	     raw_total / r512.wall, raw_total, r512.wall);
	/* the same ratio from alternated pairs (as the real-geometry section) */
	double pr[SEC2_PAIRS];
	for (int i = 0; i < SEC2_PAIRS; i++) {
		struct run r;
		if (render_sync(&b, 512, 512, b.mode, SPP_512, b.pool_all, &r))
			goto out;
		double c3[3] = {(double)r.c.camera_rays, (double)r.c.extension_rays,
				(double)r.c.shadow_rays}, rs = 0;
		for (int k = 0; k < 3; k++) {
			struct raw_result ra = raw_trace(&b, b.pool_all, rays.kind[k], rays.n[k],
							 rq[use[k]].m);
			rs += raw_rate(&ra) > 0 ? c3[k] / raw_rate(&ra) : 0;
		}
		pr[i] = rs / r.wall;
	}
	qsort(pr, SEC2_PAIRS, sizeof(double), cmp_double);
	emit(&b, "So %.0f%% of that run's wall time is Embree traversal; the rest is ray "
		 "generation, shading and sampling, buffer scans and the pool (section 6). The "
		 "machine's speed moves between runs, so the ratio is also taken from %d "
		 "alternated pairs of a 512x512 render and raw Embree on the rays above: median "
		 "**%.3f**, range %.3f-%.3f.\n\n",
	     100.0 * raw_total / r512.wall, SEC2_PAIRS, pr[SEC2_PAIRS / 2], pr[0],
	     pr[SEC2_PAIRS - 1]);
	fflush(stdout);

	/* 3. Trace modes */
	for (int i = 0; i < TRACE_ALT; i++)
		if (render_sync(&b, 512, 512, RD_TRACE_SINGLE, SPP_512, b.pool_all, &alt[i][0]) ||
		    render_sync(&b, 512, 512, RD_TRACE_PACKET8, SPP_512, b.pool_all, &alt[i][1]))
			goto out;
	emit(&b, "## 3. Trace modes\n\n");
	emit(&b, "Renderer, 512x512 sync, %d spp, single and packet8 alternating, %d runs each:\n\n",
	     SPP_512, TRACE_ALT);
	emit_run_header(&b);
	double best_w[2] = {0, 0}, best_c[2] = {0, 0};
	for (int i = 0; i < TRACE_ALT; i++)
		for (int m = 0; m < 2; m++) {
			const struct run *r = &alt[i][m];
			emit_run(&b, r);
			best_w[m] = fmax(best_w[m], (double)run_rays(r) / r->wall);
			best_c[m] = fmax(best_c[m], (double)run_rays(r) / r->cpu);
		}
	emit(&b, "\nBest of %d: single %.2f, packet8 %.2f Mrays/s, packet8 / single = **%.3f** "
		 "(per CPU-s: %.2f vs %.2f, **%.3f**).\n\n",
	     TRACE_ALT, best_w[0] * 1e-6, best_w[1] * 1e-6, best_w[1] / best_w[0],
	     best_c[0] * 1e-6, best_c[1] * 1e-6, best_c[1] / best_c[0]);
	double raw_mode[2] = {0, 0};
	for (int k = 0; k < 3; k++) {
		int q1 = k == 0 ? CAM16 : k == 1 ? EXT1 : SHA1, q8 = k == 0 ? CAM16 : k == 1 ? EXT8I : SHA8I;
		raw_mode[0] += raw_rate(&raw[q1]) > 0 ? counts[k] / raw_rate(&raw[q1]) : 0;
		raw_mode[1] += raw_rate(&raw[q8]) > 0 ? counts[k] / raw_rate(&raw[q8]) : 0;
	}
	emit(&b, "Renderer / raw Embree (as in section 2, best runs, each mode against its own "
		 "queries): single %.3f, packet8 %.3f.\n\n",
	     raw_mode[0] / (nrays / best_w[0]), raw_mode[1] / (nrays / best_w[1]));
	emit(&b, "Raw Embree on the recorded rays, %d threads, best of at least %d repetitions and "
		 "%.1f s (the 8-packets take consecutive recorded rays, the slot order the "
		 "renderer's packet8 mode packs; \"hit\" is a hit for closest queries and occluded "
		 "for shadow rays):\n\n", b.nthreads, RAW_REPS, RAW_MIN_SECONDS);
	emit(&b, "| kind | query | rays | Mrays/s | vs single | hit |\n");
	emit(&b, "|---|---|--:|--:|--:|--:|\n");
	for (int q = 0; q < NRAW; q++) {
		int base = q < EXT1 ? CAM1 : q < SHA1 ? EXT1 : SHA1;
		emit_raw_row(&b, kinds[rq[q].kind], rq[q].query, &raw[q], raw_rate(&raw[base]));
	}
	emit(&b, "\nThe 1/4-lanes row traces a fixed pseudo-random quarter of each 4x4 tile, about "
		 "the occupancy of camera packets in continuous mode (section 4; rays counted: valid "
		 "lanes only).\n\n");
	fflush(stdout);

	/* 4. Tick times */
	struct ticks ts, tc;
	if (time_ticks(&b, 256, 256, RD_REGEN_SYNC, SPP_256, &ts) ||
	    time_ticks(&b, 256, 256, RD_REGEN_CONTINUOUS, 0, &tc))
		goto out;
	emit(&b, "## 4. Tick times (256x256, 1 bounce a tick, %d threads)\n\n", b.nthreads);
	emit(&b, "CPU is `CLOCK_PROCESS_CPUTIME_ID` around `rd_renderer_tick` (all threads), wall "
		 "is `CLOCK_MONOTONIC`; times in ms.\n\n");
	emit(&b, "| mode | ticks | clock | min | median | p95 | max | p95/median | note |\n");
	emit(&b, "|---|--:|---|--:|--:|--:|--:|--:|---|\n");
	char note_s[96], note_c[96];
	snprintf(note_s, sizeof(note_s), "every tick of %d passes", SPP_256);
	snprintf(note_c, sizeof(note_c), "first %d warm-up ticks skipped", CONT_WARMUP);
	emit_ticks(&b, "sync", &ts, note_s);
	emit_ticks(&b, "continuous", &tc, note_c);
	double ratio_c = ticks_p95_over_median(&tc), ratio_s = ticks_p95_over_median(&ts);
	uint64_t rays_s = 0, rays_c = 0;
	for (size_t i = 0; i < ts.n; i++)
		rays_s += ts.rays[i];
	for (size_t i = 0; i < tc.n; i++)
		rays_c += tc.rays[i];
	emit(&b, "\nOver these ticks: sync %.3f Msamples/s, %.2f Mrays/s; continuous %.3f "
		 "Msamples/s, %.2f Mrays/s, %.3f camera rays per slot a tick (the occupancy of "
		 "camera packets).\n\n",
	     (double)ts.paths / ts.wall_total * 1e-6, (double)rays_s / ts.wall_total * 1e-6,
	     (double)tc.paths / tc.wall_total * 1e-6, (double)rays_c / tc.wall_total * 1e-6,
	     (double)tc.camera_rays / (double)tc.n / (256.0 * 256.0));
	emit(&b, "Compare the modes by rays/s: samples/s differ because continuous completions "
		 "favour pixels whose paths are short (a slot finishes paths at the rate 1 / its "
		 "pixel's mean path length), %.2f rays a sample against %.2f in sync. The sync p95 "
		 "ticks are the first ticks of each pass, when every path is alive.\n\n",
	     tc.paths ? (double)rays_c / (double)tc.paths : 0,
	     ts.paths ? (double)rays_s / (double)ts.paths : 0);
	double wratio_c = ticks_p95_over_median_wall(&tc);
	emit(&b, "Goal: continuous CPU p95/median <= 1.2 — %.2f: **%s** (wall: %.2f, which other "
		 "load on the machine inflates; sync CPU: %.2f, by design: a pass's ticks shrink as "
		 "its paths end).\n\n",
	     ratio_c, ratio_c <= 1.2 ? "holds" : "does not hold", wratio_c, ratio_s);
	fflush(stdout);

	/* 5. Thread scaling */
	struct run scal[SCALE_ALT][2];
	for (int i = 0; i < SCALE_ALT; i++)
		if (render_sync(&b, 256, 256, b.mode, SPP_256, b.pool_one, &scal[i][0]) ||
		    render_sync(&b, 256, 256, b.mode, SPP_256, b.pool_all, &scal[i][1]))
			goto out;
	struct raw_result one[3];
	for (int k = 0; k < 3; k++)
		one[k] = raw_trace(&b, b.pool_one, rays.kind[k], rays.n[k], rq[use[k]].m);
	double raw_one = 0;
	for (int k = 0; k < 3; k++)
		raw_one += raw_rate(&one[k]) > 0 ? counts[k] / raw_rate(&one[k]) : 0;
	emit(&b, "## 5. Thread scaling\n\n");
	emit(&b, "256x256 sync, 1 thread and %d threads alternating, %d runs each:\n\n", b.nthreads,
	     SCALE_ALT);
	emit_run_header(&b);
	double best_s[2] = {0, 0};
	for (int i = 0; i < SCALE_ALT; i++)
		for (int m = 0; m < 2; m++) {
			emit_run(&b, &scal[i][m]);
			best_s[m] = fmax(best_s[m], (double)scal[i][m].c.paths / scal[i][m].wall);
		}
	emit(&b, "\nRenderer, best runs: %d threads / 1 thread = **%.2fx** samples/s (%.3f vs %.3f "
		 "Msamples/s). Raw Embree on the recorded 512x512 mix: %.2f vs %.2f Mrays/s, "
		 "%.2fx.\n\n",
	     b.nthreads, best_s[1] / best_s[0], best_s[1] * 1e-6, best_s[0] * 1e-6,
	     nrays / raw_total * 1e-6, nrays / raw_one * 1e-6, raw_one / raw_total);

	/* 6. Where the CPU time of a sample goes */
	struct pieces pc = {0};
	if (time_scans(&b, &pc))
		goto out;
	pc.light_ns = time_light_sample(&b, &rays);
	pc.light8_ns = time_light_sample8(&b, &rays);
	pc.pairs_ns = time_sampler_pairs();
	pc.sobol_ns = time_sampler(RD_SAMPLER_SOBOL);
	pc.random_ns = time_sampler(RD_SAMPLER_RANDOM);
	double spp_paths = (double)r512.c.paths;
	double cpu_ns = r512.cpu / spp_paths * 1e9;
	const struct raw_result *cam = &raw[CAM16], *ext = &raw[EXT1];
	double hitfrac_cam = cam->traced ? (double)cam->hits / (double)cam->traced : 0;
	double hitfrac_ext = ext->traced ? (double)ext->hits / (double)ext->traced : 0;
	double shaded = (counts[0] * hitfrac_cam + counts[1] * hitfrac_ext) / spp_paths;
	double steps = (double)r512.ticks / (double)r512.spp;
	double scan_ns = pc.scan_camera_ns + pc.scan_bounce_ns + pc.scan_shadow_ns;
	double embree_ns = 0;
	for (int k = 0; k < 3; k++)
		embree_ns += raw_rate(&one[k]) > 0 ? counts[k] / spp_paths / raw_rate(&one[k]) * 1e9 : 0;
	emit(&b, "## 6. Where the CPU time of a sample goes (512x512 run of section 1)\n\n");
	emit(&b, "Each piece timed alone on one thread (best of %d), as the renderer calls it: "
		 "light samples eight lanes a call (`rd_light_sample8`, the group kernels'), sample "
		 "values a chunk of 512 paths times 4 pairs a call (`rd_sampler_pairs_n`); the "
		 "scalar calls, which only the general kernel makes, for scale. Calls per sample "
		 "from the run's counters (shaded vertices = camera + extension hits, from the hit "
		 "rates of section 3; every shaded vertex is counted as sampling a light, an upper "
		 "bound; a sample draws a film pair and 4 pairs a shaded vertex). Timed alone, a "
		 "piece cannot overlap with its neighbours as it does inside the renderer, so these "
		 "shares are upper estimates; `perf record` on `rayd render` gives the in-place "
		 "split.\n\n",
	     RAW_REPS);
	emit(&b, "| piece | ns per call | calls per sample | ns per sample | share of CPU per sample "
		 "(%.0f ns) |\n", cpu_ns);
	emit(&b, "|---|--:|--:|--:|--:|\n");
	emit(&b, "| raw Embree, the ray mix (1 thread) | %.1f per ray | %.2f rays | %.0f | %.0f%% |\n",
	     embree_ns / (nrays / spp_paths), nrays / spp_paths, embree_ns,
	     100 * embree_ns / cpu_ns);
	double pairs = 1 + 4 * shaded;
	emit(&b, "| rd_light_sample8, per lane | %.1f | <= %.2f | <= %.0f | <= %.0f%% |\n",
	     pc.light8_ns, shaded, pc.light8_ns * shaded, 100 * pc.light8_ns * shaded / cpu_ns);
	emit(&b, "| rd_sampler_pairs_n, Sobol, per pair | %.1f | %.2f | %.0f | %.0f%% |\n",
	     pc.pairs_ns, pairs, pc.pairs_ns * pairs, 100 * pc.pairs_ns * pairs / cpu_ns);
	emit(&b, "| (rd_light_sample, one call, for scale) | %.1f | | | |\n", pc.light_ns);
	emit(&b, "| (rd_sampler_2d, Sobol, one pair a call, for scale) | %.1f | | | |\n",
	     pc.sobol_ns);
	emit(&b, "| (rd_sampler_2d, random, for scale) | %.1f | | | |\n", pc.random_ns);
	emit(&b, "| buffer scans of the 3 trace calls, per slot and step, no ray | %.2f + %.2f + "
		 "%.2f | %.2f steps | %.0f | %.0f%% |\n\n",
	     pc.scan_camera_ns, pc.scan_bounce_ns, pc.scan_shadow_ns, steps, scan_ns * steps,
	     100 * scan_ns * steps / cpu_ns);
	emit(&b, "The scans are what each step pays per slot of a chunk for a kind of ray that "
		 "is not there (in sync mode most steps have no camera ray).\n\n");

	read_loadavg(load1, sizeof(load1));
	emit(&b, "Load average at start: %s; at end: %s. %d of %d renderer runs on %d threads got "
		 "less than 90%% of %d cores%s.\n",
	     load0, load1, b.short_runs, b.mt_runs, b.nthreads, b.nthreads,
	     b.short_runs ? ": the machine was busy, compare those rows with care" : "");
	emit(&b, "\n");
	emit_real(&b);
	emit_kernels(&b);
	rays_release(&rays);
	ticks_release(&ts);
	ticks_release(&tc);
	rc = 0;
out:
	if (b.md && fclose(b.md) != 0) {
		fprintf(stderr, "bench_render: error writing %s\n", path);
		rc = 1;
	}
	rd_pool_destroy(b.pool_one);
	rd_pool_destroy(b.pool_all);
	rd_accel_release(b.accel);
	rd_rtdevice_destroy(b.dev);
	rd_scene_destroy(b.scene);
	return rc;
}
