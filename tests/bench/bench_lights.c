/* Benchmark of many-light selection: next-event estimation of direct light
 * at random floor points under a grid of small rect lights of varied power,
 * with occluding blocks, choosing the light by power (rd_scene_pick_light)
 * or by the light tree (render/lighttree.c). Prints the variance, time and
 * efficiency ratios and the tree's build times, and writes them as the
 * "## Many lights" section of tests/bench/RESULTS.md (replacing that section
 * if present, appending it otherwise; the rest of the file is kept).
 * Usage: bench_lights [RESULTS.md] (no argument: print only). */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "lib_bench.h"
#include "core/mem.h"
#include "core/rng.h"
#include "core/time.h"
#include "render/lighttree.h"
#include "scene/scene.h"

#define POINTS 4000    /* floor points */
#define SAMPLES 64     /* one-sample estimates per point and strategy */
#define NBLOCKS 12
#define ALBEDO 0.5f
#define PI_F 3.14159265f

static char section[16384];
static size_t section_len;

/* To stdout and to the section (tests/lib_bench.c). */
#define emit(...) rt_bench_emit(section, sizeof(section), &section_len, __VA_ARGS__)

/* --- the scene --- */

struct box {
	float lo[3], hi[3];
};

struct bench_scene {
	struct rd_scene *scene;
	struct box blocks[NBLOCKS];
	int grid; /* grid x grid lights */
	float half; /* the floor is [-half, half]^2 at y = 0 */
};

static int append(char **buf, size_t *len, size_t *cap, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));
static int append(char **buf, size_t *len, size_t *cap, const char *fmt, ...)
{
	va_list ap;
	for (;;) {
		va_start(ap, fmt);
		int n = vsnprintf(*buf + *len, *cap - *len, fmt, ap);
		va_end(ap);
		if (n < 0)
			return -1;
		if ((size_t)n < *cap - *len) {
			*len += (size_t)n;
			return 0;
		}
		char *nb = realloc(*buf, *cap * 2 + (size_t)n);
		if (!nb)
			return -1;
		*buf = nb;
		*cap = *cap * 2 + (size_t)n;
	}
}

static void quad_json(char **buf, size_t *len, size_t *cap, const float v[4][3], int last)
{
	append(buf, len, cap, "[[%.9g,%.9g,%.9g],[%.9g,%.9g,%.9g],[%.9g,%.9g,%.9g],[%.9g,%.9g,%.9g]]%s", v[0][0], v[0][1],
	       v[0][2], v[1][0], v[1][1], v[1][2], v[2][0], v[2][1], v[2][2], v[3][0], v[3][1],
	       v[3][2], last ? "" : ",");
}

/* grid x grid lights of side `side` at height 3 over a floor of 20 x 20 m,
 * facing down, radiance log-uniform over two decades; NBLOCKS boxes on the
 * floor. Written as JSON and parsed like a client's scene. */
static int make_scene(struct bench_scene *bs, int grid, float side, uint64_t seed)
{
	size_t len = 0, cap = 1 << 16;
	char *j = malloc(cap);
	struct rd_pcg32 r;
	struct rd_error err;
	float half = 10, pitch = 2 * (half - 1) / (float)(grid > 1 ? grid - 1 : 1);

	if (!j)
		return -1;
	rd_pcg32_seed(&r, seed, 1);
	bs->grid = grid;
	bs->half = half;
	append(&j, &len, &cap,
	       "{\"name\":\"many lights %dx%d\",\"camera\":{\"origin\":[0,12,-16],"
	       "\"target\":[0,0,0],\"vfov_deg\":60},\"materials\":{\"floor\":{\"type\":"
	       "\"lambert\",\"albedo\":[%g,%g,%g]},\"block\":{\"type\":\"lambert\"}},"
	       "\"shapes\":[{\"material\":\"floor\",\"quads\":[",
	       grid, grid, ALBEDO, ALBEDO, ALBEDO);
	float fl[4][3] = {{-half, 0, -half}, {-half, 0, half}, {half, 0, half}, {half, 0, -half}};
	quad_json(&j, &len, &cap, fl, 1);
	append(&j, &len, &cap, "]},{\"material\":\"block\",\"quads\":[");
	for (int b = 0; b < NBLOCKS; b++) {
		struct box *x = &bs->blocks[b];
		float cx = -8 + 16 * rd_pcg32_unit(&r), cz = -8 + 16 * rd_pcg32_unit(&r);
		float w = 0.5f + 1.5f * rd_pcg32_unit(&r), d = 0.5f + 1.5f * rd_pcg32_unit(&r);
		float h = 0.5f + 2.0f * rd_pcg32_unit(&r);
		float lo[3] = {cx - w / 2, 0, cz - d / 2}, hi[3] = {cx + w / 2, h, cz + d / 2};
		memcpy(x->lo, lo, sizeof(lo));
		memcpy(x->hi, hi, sizeof(hi));
		float f[6][4][3] = {
		    {{lo[0], hi[1], lo[2]}, {lo[0], hi[1], hi[2]}, {hi[0], hi[1], hi[2]}, {hi[0], hi[1], lo[2]}},
		    {{lo[0], lo[1], lo[2]}, {hi[0], lo[1], lo[2]}, {hi[0], lo[1], hi[2]}, {lo[0], lo[1], hi[2]}},
		    {{lo[0], lo[1], lo[2]}, {lo[0], hi[1], lo[2]}, {hi[0], hi[1], lo[2]}, {hi[0], lo[1], lo[2]}},
		    {{lo[0], lo[1], hi[2]}, {hi[0], lo[1], hi[2]}, {hi[0], hi[1], hi[2]}, {lo[0], hi[1], hi[2]}},
		    {{lo[0], lo[1], lo[2]}, {lo[0], lo[1], hi[2]}, {lo[0], hi[1], hi[2]}, {lo[0], hi[1], lo[2]}},
		    {{hi[0], lo[1], lo[2]}, {hi[0], hi[1], lo[2]}, {hi[0], hi[1], hi[2]}, {hi[0], lo[1], hi[2]}}};
		for (int k = 0; k < 6; k++)
			quad_json(&j, &len, &cap, f[k], b == NBLOCKS - 1 && k == 5);
	}
	append(&j, &len, &cap, "]}],\"lights\":[");
	for (int a = 0; a < grid; a++)
		for (int c = 0; c < grid; c++) {
			float x = -(half - 1) + pitch * (float)a, z = -(half - 1) + pitch * (float)c;
			float v = 2 * powf(10, 2 * rd_pcg32_unit(&r)), s = side / 2;
			/* (v1 - v0) x (v2 - v0) points down */
			float q[4][3] = {{x - s, 3, z - s}, {x + s, 3, z - s}, {x + s, 3, z + s}, {x - s, 3, z + s}};
			append(&j, &len, &cap, "{\"type\":\"quad\",\"radiance\":[%g,%g,%g],\"quad\":", v,
			       v, v);
			quad_json(&j, &len, &cap, q, 1);
			append(&j, &len, &cap, "}%s", a == grid - 1 && c == grid - 1 ? "" : ",");
		}
	if (append(&j, &len, &cap, "]}")) {
		free(j);
		return -1;
	}
	if (rd_scene_parse_json(j, len, "bench_lights", &bs->scene, &err)) {
		fprintf(stderr, "bench_lights: %s\n", err.msg);
		free(j);
		return -1;
	}
	free(j);
	return 0;
}

/* Whether the segment p -> q is blocked (slab test against the boxes). */
static int blocked(const struct bench_scene *bs, rd_vec3 p, rd_vec3 q)
{
	float o[3] = {p.x, p.y, p.z}, d[3] = {q.x - p.x, q.y - p.y, q.z - p.z};
	for (int b = 0; b < NBLOCKS; b++) {
		float t0 = 1e-4f, t1 = 1 - 1e-4f;
		for (int k = 0; k < 3 && t0 <= t1; k++) {
			float inv = 1.0f / d[k];
			float ta = (bs->blocks[b].lo[k] - o[k]) * inv, tb = (bs->blocks[b].hi[k] - o[k]) * inv;
			if (ta > tb) {
				float s = ta;
				ta = tb;
				tb = s;
			}
			t0 = fmaxf(t0, ta);
			t1 = fminf(t1, tb);
		}
		if (t0 <= t1)
			return 1;
	}
	return 0;
}

static int inside_block(const struct bench_scene *bs, float x, float z)
{
	for (int b = 0; b < NBLOCKS; b++)
		if (x >= bs->blocks[b].lo[0] && x <= bs->blocks[b].hi[0] && z >= bs->blocks[b].lo[2] &&
		    z <= bs->blocks[b].hi[2])
			return 1;
	return 0;
}

/* One next-event estimate of the radiance reflected by the floor at p
 * (Lambert, normal +y) from light i chosen with probability pick: a point
 * uniform on the rect (area sampling, as render/light.c for lights this
 * small), its shadow ray, the estimator f L cos cos / (d^2 p_area pick). */
static double nee(const struct bench_scene *bs, rd_vec3 p, size_t i, float pick, float u1, float u2)
{
	const struct rd_light *l = &bs->scene->lights[i];
	rd_vec3 q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, u1), rd_v3_scale(l->e2, u2)));
	rd_vec3 d = rd_v3_sub(q, p);
	float d2 = rd_v3_dot(d, d), dist = sqrtf(d2);
	float cos_p = d.y / dist, cos_l = -rd_v3_dot(d, l->n) / dist;
	if (!(cos_p > 0) || !(cos_l > 0) || !(pick > 0))
		return 0;
	if (blocked(bs, p, q))
		return 0;
	return ALBEDO / PI_F * rd_v3_luminance(l->radiance) * cos_p * cos_l * l->area / (d2 * pick);
}

struct strat_result {
	double var_sum, rel_var_sum, mean_sum, cpu_s;
	long zero; /* estimates of 0 */
};

/* strategy 0: by power, 1: light tree, 2: uniform (the baseline: every
 * light with probability 1 / n) */
static void run_strategy(const struct bench_scene *bs, const struct rd_lighttree *t, int strategy,
			 const rd_vec3 *pts, int npts, struct strat_result *res)
{
	struct rd_pcg32 r;
	rd_vec3 up = rd_v3(0, 1, 0);
	double c0 = rd_time_process_cpu();

	rd_pcg32_seed(&r, 99, (uint64_t)strategy + 1);
	memset(res, 0, sizeof(*res));
	for (int k = 0; k < npts; k++) {
		double m = 0, m2 = 0;
		for (int j = 0; j < SAMPLES; j++) {
			float pdf, u = rd_pcg32_unit(&r), u1 = rd_pcg32_unit(&r), u2 = rd_pcg32_unit(&r);
			size_t n = bs->scene->nlights, i;
			if (strategy == 2) {
				i = (size_t)(u * (float)n);
				i = i < n ? i : n - 1;
				pdf = 1.0f / (float)n;
			} else {
				i = strategy ? rd_lighttree_pick(t, pts[k], up, u, &pdf)
					     : rd_scene_pick_light(bs->scene, u, &pdf);
			}
			double f = nee(bs, pts[k], i, pdf, u1, u2);
			m += f;
			m2 += f * f;
			res->zero += f == 0;
		}
		m /= SAMPLES;
		double var = (m2 / SAMPLES - m * m) * SAMPLES / (SAMPLES - 1);
		res->var_sum += var;
		if (m > 0)
			res->rel_var_sum += var / (m * m);
		res->mean_sum += m;
	}
	res->cpu_s = rd_time_process_cpu() - c0;
}

/* Selection alone: ns per call. */
static double time_select(const struct bench_scene *bs, const struct rd_lighttree *t, int what,
			  const rd_vec3 *pts, int npts)
{
	struct rd_pcg32 r;
	rd_vec3 up = rd_v3(0, 1, 0);
	volatile size_t sink = 0;
	long calls = 0;
	double c0 = rd_time_process_cpu();

	rd_pcg32_seed(&r, 5, 5);
	for (int rep = 0; rep < 4; rep++)
		for (int k = 0; k < npts; k++) {
			float pdf, u = rd_pcg32_unit(&r);
			if (what == 0)
				sink += rd_scene_pick_light(bs->scene, u, &pdf);
			else if (what == 1)
				sink += rd_lighttree_pick(t, pts[k], up, u, &pdf);
			else
				sink += (size_t)(rd_lighttree_pdf(t, pts[k], up, (size_t)k % bs->scene->nlights) > 0);
			calls++;
		}
	(void)sink;
	return (rd_time_process_cpu() - c0) / (double)calls * 1e9;
}

static int bench_grid(int grid, float side, int npts_max)
{
	struct bench_scene bs;
	struct rd_lighttree *t = NULL;
	struct rd_lighttree_info info;
	struct rd_error err;
	struct strat_result pw, tr, un;
	struct rd_pcg32 r;
	rd_vec3 *pts = malloc((size_t)npts_max * sizeof(*pts));
	int npts = 0;

	if (!pts || make_scene(&bs, grid, side, 2024 + (uint64_t)grid))
		return -1;
	double c0 = rd_time_process_cpu();
	if (rd_lighttree_build(&t, bs.scene, &err)) {
		fprintf(stderr, "bench_lights: %s\n", err.msg);
		return -1;
	}
	double build_ms = (rd_time_process_cpu() - c0) * 1e3;
	rd_lighttree_info(t, &info);

	rd_pcg32_seed(&r, 7, 7);
	while (npts < npts_max) {
		float x = (2 * rd_pcg32_unit(&r) - 1) * bs.half, z = (2 * rd_pcg32_unit(&r) - 1) * bs.half;
		if (!inside_block(&bs, x, z))
			pts[npts++] = rd_v3(x, 0, z);
	}
	run_strategy(&bs, t, 0, pts, npts, &pw);
	run_strategy(&bs, t, 1, pts, npts, &tr);
	run_strategy(&bs, t, 2, pts, npts, &un);
	double ns_power = time_select(&bs, t, 0, pts, npts), ns_tree = time_select(&bs, t, 1, pts, npts);
	double ns_pdf = time_select(&bs, t, 2, pts, npts);

	/* both estimate the same image: their grand means agree */
	double nest = (double)npts * SAMPLES;
	double se = sqrt(pw.var_sum / nest / npts + tr.var_sum / nest / npts);
	double z = (pw.mean_sum / npts - tr.mean_sum / npts) / se;
	double vr = pw.var_sum / tr.var_sum, tr_time = tr.cpu_s / pw.cpu_s;

	emit("| %dx%d rects %.2g m | %zu | %u | %.2f | %d x %d | %.4g | %.4g | %.4g | **%.2f** / **%.2f** | "
	     "**%.2f** | %.2f | %.0f / "
	     "%.0f | %.2f | **%.2f** | %.0f / %.0f / %.0f | %.0f%% / %.0f%% | %.2f |\n",
	     grid, grid, side, bs.scene->nlights, info.depth, build_ms, npts, SAMPLES,
	     un.var_sum / npts, pw.var_sum / npts, tr.var_sum / npts, un.var_sum / pw.var_sum,
	     un.var_sum / tr.var_sum, vr, pw.rel_var_sum / tr.rel_var_sum,
	     pw.cpu_s / nest * 1e9, tr.cpu_s / nest * 1e9, tr_time, vr / tr_time, ns_power, ns_tree,
	     ns_pdf,
	     100.0 * pw.zero / nest, 100.0 * tr.zero / nest, z);
	fflush(stdout);
	free(pts);
	rd_lighttree_destroy(t);
	rd_scene_destroy(bs.scene);
	return 0;
}

/* Build time of n point lights at random in a 100 m cube. */
static int bench_build(size_t n)
{
	struct rd_scene_builder b;
	struct rd_scene *s = NULL;
	struct rd_lighttree *t = NULL;
	struct rd_lighttree_info info;
	struct rd_error err;
	struct rd_pcg32 r;

	rd_pcg32_seed(&r, n, 3);
	if (rd_scene_builder_init(&b, &err))
		return -1;
	for (size_t i = 0; i < n; i++) {
		struct rd_light l;
		memset(&l, 0, sizeof(l));
		l.kind = i % 2 ? RD_LIGHT_POINT : RD_LIGHT_SPOT;
		l.p = rd_v3(100 * rd_pcg32_unit(&r), 100 * rd_pcg32_unit(&r), 100 * rd_pcg32_unit(&r));
		l.n = rd_v3(rd_pcg32_unit(&r) - 0.5f, -1, rd_pcg32_unit(&r) - 0.5f);
		rd_light_set_cone(&l, 120, 0.24f); /* cos 0.5 outside, 0.7 inside */
		l.radiance = rd_v3(1 + rd_pcg32_unit(&r), 1, 1);
		if (rd_scene_builder_add_light(&b, &l, &err)) {
			rd_scene_builder_release(&b);
			return -1;
		}
	}
	if (rd_scene_builder_finish(&b, &s, &err)) {
		rd_scene_builder_release(&b);
		return -1;
	}
	double c0 = rd_time_process_cpu(), w0 = rd_time_now();
	if (rd_lighttree_build(&t, s, &err)) {
		fprintf(stderr, "bench_lights: %s\n", err.msg);
		rd_scene_destroy(s);
		return -1;
	}
	double cpu = rd_time_process_cpu() - c0, wall = rd_time_now() - w0;
	rd_lighttree_info(t, &info);
	emit("| %zu | %.3f | %.3f | %zu | %u |\n", n, cpu, wall, info.nodes, info.depth);
	fflush(stdout);
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);
	return 0;
}

/* Replaces the "## Many lights" section of path or appends it. */
static int write_section(const char *path)
{
	return rt_bench_write_section(path, "## Many lights", section, section_len);
}

int main(int argc, char **argv)
{
	const char *path = argc > 1 ? argv[1] : NULL;
	char date[64];
	time_t now = time(NULL);
	double load[3] = {0, 0, 0};
	FILE *lf = fopen("/proc/loadavg", "r");

	if (lf) {
		if (fscanf(lf, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3)
			load[0] = load[1] = load[2] = 0;
		fclose(lf);
	}
	strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S %Z", localtime(&now));
	emit("## Many lights\n\n");
	emit("Reproduce with `make build/tests/bench/bench_lights && build/tests/bench/bench_lights "
	     "tests/bench/RESULTS.md` (rewrites only this section). %s, one thread, load average "
	     "%.2f at start; times are process CPU time.\n\n",
	     date, load[0]);
	emit("Scene: a 20 x 20 m Lambert floor (albedo %.1f) under a grid of one-sided square "
	     "lights 3 m up, facing down, radiance log-uniform in [2, 200] nits, %d boxes (0.5-2 m "
	     "wide, 0.5-2.5 m tall) on the floor, written as JSON and loaded with "
	     "`rd_scene_parse_json`. At random floor points outside the boxes, one next-event "
	     "estimate of the reflected radiance a sample: choose a light (uniformly, the "
	     "baseline: 1 / n each; by power: `rd_scene_pick_light`; tree: `rd_lighttree_pick` with "
	     "the floor normal), a point "
	     "uniform on it, a shadow ray against the boxes; %d samples a point. \"variance\" is "
	     "the mean over points of the variance of one estimate; \"rel.\" compares mean "
	     "variance / mean^2; \"time\" is the whole estimate (selection, point, shadow ray "
	     "against %d boxes, no Embree) tree / power; efficiency = variance ratio / time ratio "
	     "(>1: the tree wins). This estimate is far cheaper than a renderer's sample (about 1 "
	     "us a path sample in section 6), so the time ratio here overstates what the tree's "
	     "selection cost does to a render. \"selection ns\": the selection alone (power pick "
	     "/ tree pick / tree pdf, which MIS needs for each light a BSDF ray hits). \"zero\": "
	     "estimates that were 0 (point behind the light, blocked). z: difference of the two "
	     "grand means in standard errors (both are unbiased).\n\n",
	     ALBEDO, NBLOCKS, SAMPLES, NBLOCKS);
	emit("| lights | n | tree depth | build ms | points x samples | variance, uniform | "
	     "variance, power | variance, tree | uniform / power, uniform / tree | variance ratio "
	     "power / tree | rel. ratio | ns an estimate, power / tree | time "
	     "ratio | efficiency ratio | selection ns: power / tree / pdf | zero power / tree | z "
	     "|\n");
	emit("|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
	if (bench_grid(10, 0.3f, POINTS) || bench_grid(32, 0.15f, POINTS) ||
	    bench_grid(100, 0.08f, POINTS / 4))
		return 1;
	emit("\nBuild of the tree alone over n point and spot lights at random in a 100 m cube "
	     "(binned SAOH, one light a leaf):\n\n");
	emit("| n | CPU s | wall s | nodes | depth |\n|--:|--:|--:|--:|--:|\n");
	if (bench_build(1000) || bench_build(100000) || bench_build(1000000))
		return 1;
	emit("\n");
	if (path && write_section(path)) {
		fprintf(stderr, "bench_lights: cannot write %s\n", path);
		return 1;
	}
	if (path)
		printf("bench_lights: section written to %s\n", path);
	return 0;
}
