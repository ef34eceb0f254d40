/* The light tree (render/lighttree.c) on random scenes of 1..2000 lights
 * (rects, triangles, points, spots, spheres, suns) made with the scene
 * builder: the pdf sums to 1 and matches what pick returns; pick frequencies
 * match the pdf (chi-square) and a one-sample irradiance estimator is
 * unbiased (z-test), Bonferroni over this file's N_STAT statistical tests for
 * a suite false-failure rate of 1e-3; every light that can reach a shading
 * point (brute force, including grazing configurations) has pdf > 0. */
#include <float.h>
#include <stdint.h>

#include "../test.h"
#include "core/mem.h"
#include "core/rng.h"
#include "core/time.h"
#include "lib_chisq.h"
#include "lib_render.h"
#include "render/lighttree.h"
#include "scene/scene.h"

/* chi-square: 8 pick-frequency tests; z: 2 estimator means */
#define N_CHI 8
#define N_STAT (N_CHI + 2)
#define PI_F 3.14159265f

/* --- random scenes --- */

/* MIX_ORIENTED: area lights and spots face within 0.4 rad of one axis, so
 * the tree's cones stay narrow and a wrong cone union shows */
enum { MIX_AREA = 1, MIX_POINT = 2, MIX_SPOT = 4, MIX_SPHERE = 8, MIX_ALL = 15, MIX_ORIENTED = 16 };

static float uni(struct rd_pcg32 *r, float a, float b)
{
	return a + (b - a) * rd_pcg32_unit(r);
}

static rd_vec3 rand_dir(struct rd_pcg32 *r)
{
	float z = uni(r, -1, 1), phi = uni(r, 0, 2 * PI_F), s = sqrtf(fmaxf(0, 1 - z * z));
	return rd_v3(s * cosf(phi), s * sinf(phi), z);
}

static rd_vec3 rand_in_box(struct rd_pcg32 *r, float h)
{
	return rd_v3(uni(r, -h, h), uni(r, -h, h), uni(r, -h, h));
}

/* A direction within angle a of unit axis (not uniform: enough here). */
static rd_vec3 rand_near(struct rd_pcg32 *r, rd_vec3 axis, float a)
{
	rd_vec3 t, b;
	float th = a * sqrtf(rd_pcg32_unit(r)), phi = uni(r, 0, 2 * PI_F);
	rd_v3_basis(axis, &t, &b);
	return rd_v3_norm(rd_v3_add(rd_v3_scale(axis, cosf(th)),
				    rd_v3_add(rd_v3_scale(t, sinf(th) * cosf(phi)),
					      rd_v3_scale(b, sinf(th) * sinf(phi)))));
}

/* n lights of the kinds in mix, centres in [-5, 5]^3, sizes 0.01 .. 1,
 * radiances over three decades; nsuns suns besides. */
static struct rd_scene *random_scene(uint64_t seed, size_t n, int mix, int nsuns)
{
	struct rd_scene_builder b;
	struct rd_scene *s = NULL;
	struct rd_error e;
	struct rd_pcg32 r;
	uint32_t mats[64];
	int kinds[4], nk = 0;

	rd_pcg32_seed(&r, seed, 3);
	rd_vec3 axis = rand_dir(&r);
	if (rd_scene_builder_init(&b, &e))
		return NULL;
	for (int m = 0; m < 64; m++) {
		struct rd_material mt;
		rd_material_init(&mt, "light", RD_MAT_EMITTER);
		float v = powf(10, uni(&r, -1, 2));
		mt.radiance = rd_v3(v * uni(&r, 0.2f, 1), v * uni(&r, 0.2f, 1), v * uni(&r, 0.2f, 1));
		mt.two_sided = rd_pcg32_unit(&r) < 0.3f;
		snprintf(mt.name, sizeof(mt.name), "light%d", m);
		if (rd_scene_builder_add_material(&b, &mt, &mats[m], &e))
			goto fail;
	}
	if (mix & MIX_AREA)
		kinds[nk++] = 0;
	if (mix & MIX_POINT)
		kinds[nk++] = 1;
	if (mix & MIX_SPOT)
		kinds[nk++] = 2;
	if (mix & MIX_SPHERE)
		kinds[nk++] = 3;
	for (size_t i = 0; i < n; i++) {
		rd_vec3 c = rand_in_box(&r, 5);
		float size = powf(10, uni(&r, -2, 0));
		int kind = kinds[rd_pcg32_next(&r) % (uint32_t)nk];
		uint32_t mat = mats[rd_pcg32_next(&r) % 64];
		struct rd_light l;
		memset(&l, 0, sizeof(l));
		float v = powf(10, uni(&r, -1, 2));
		l.radiance = rd_v3(v, v * uni(&r, 0.3f, 1), v * uni(&r, 0.3f, 1));
		l.p = c;
		if (kind == 0 && rd_pcg32_unit(&r) < 0.5f) {
			/* a rectangle light */
			rd_vec3 nn = mix & MIX_ORIENTED ? rand_near(&r, axis, 0.4f) : rand_dir(&r), t, bb;
			rd_v3_basis(nn, &t, &bb);
			rd_vec3 e1 = rd_v3_scale(t, size * uni(&r, 0.2f, 1));
			rd_vec3 e2 = rd_v3_scale(bb, size * uni(&r, 0.2f, 1));
			rd_vec3 v0 = rd_v3_sub(c, rd_v3_scale(rd_v3_add(e1, e2), 0.5f));
			rd_vec3 q[4] = {v0, rd_v3_add(v0, e1), rd_v3_add(v0, rd_v3_add(e1, e2)),
					rd_v3_add(v0, e2)};
			if (rd_scene_builder_add_quad(&b, q, mat, &e))
				goto fail;
		} else if (kind == 0 && (mix & MIX_ORIENTED)) {
			/* a triangle whose normal (v1 - v0) x (v2 - v0) is near axis */
			rd_vec3 nn = rand_near(&r, axis, 0.4f), t, bb;
			rd_v3_basis(nn, &t, &bb);
			rd_vec3 v0 = rd_v3_sub(c, rd_v3_scale(t, size * 0.5f));
			rd_vec3 v1 = rd_v3_add(c, rd_v3_scale(t, size * uni(&r, 0.2f, 1)));
			rd_vec3 v2 = rd_v3_add(c, rd_v3_scale(bb, size * uni(&r, 0.2f, 1)));
			if (rd_scene_builder_add_triangle(&b, v0, v1, v2, mat, &e))
				goto fail;
		} else if (kind == 0) {
			rd_vec3 v0 = rd_v3_add(c, rd_v3_scale(rand_dir(&r), size));
			rd_vec3 v1 = rd_v3_add(c, rd_v3_scale(rand_dir(&r), size));
			rd_vec3 v2 = rd_v3_add(c, rd_v3_scale(rand_dir(&r), size));
			if (rd_scene_builder_add_triangle(&b, v0, v1, v2, mat, &e))
				goto fail;
		} else {
			if (kind == 1) {
				l.kind = RD_LIGHT_POINT;
			} else if (kind == 2) {
				float half = uni(&r, 2, 90) * PI_F / 180;
				l.kind = RD_LIGHT_SPOT;
				l.n = mix & MIX_ORIENTED ? rand_near(&r, axis, 0.4f) : rand_dir(&r);
				rd_light_set_cone(&l, 2 * half * 180 / PI_F, 0.2f);
			} else {
				l.kind = RD_LIGHT_SPHERE;
				l.radius = 0.5f * size;
			}
			if (rd_scene_builder_add_light(&b, &l, &e))
				goto fail;
		}
	}
	for (int k = 0; k < nsuns; k++) {
		struct rd_light l;
		memset(&l, 0, sizeof(l));
		l.kind = RD_LIGHT_SUN;
		l.n = rand_dir(&r);
		l.sun_omc = 1e-4f * (float)(k + 1);
		l.radiance = rd_v3(1e3f, 1e3f, 1e3f);
		if (rd_scene_builder_add_light(&b, &l, &e))
			goto fail;
	}
	if (rd_scene_builder_finish(&b, &s, &e))
		goto fail;
	return s;
fail:
	printf("  random_scene: %s\n", e.msg);
	rd_scene_builder_release(&b);
	return NULL;
}

static struct rd_lighttree *tree_of(const struct rd_scene *s)
{
	struct rd_lighttree *t = NULL;
	struct rd_error e;
	if (rd_lighttree_build(&t, s, &e)) {
		printf("  build: %s\n", e.msg);
		return NULL;
	}
	return t;
}

/* --- whether a light can reach p (brute force, as render/light.c decides) --- */

static int above(rd_vec3 q, rd_vec3 p, rd_vec3 n)
{
	return rd_v3_dot(n, n) == 0 || rd_v3_dot(rd_v3_sub(q, p), n) > 0;
}

static int can_contribute(const struct rd_light *l, rd_vec3 p, rd_vec3 n)
{
	rd_vec3 d = rd_v3_sub(p, l->p);
	switch (l->kind) {
	case RD_LIGHT_RECT:
	case RD_LIGHT_TRIANGLE: {
		rd_vec3 v[4] = {l->p, rd_v3_add(l->p, l->e1), rd_v3_add(l->p, l->e2),
				rd_v3_add(l->p, rd_v3_add(l->e1, l->e2))};
		int nv = l->kind == RD_LIGHT_RECT ? 4 : 3, any = 0;
		if (!l->two_sided && !(rd_v3_dot(d, l->n) > 0))
			return 0; /* faces() */
		/* a convex polygon reaches the open half-space iff a vertex does */
		for (int k = 0; k < nv; k++)
			any |= above(v[k], p, n);
		return any;
	}
	case RD_LIGHT_POINT:
		return rd_v3_dot(d, d) > 0 && above(l->p, p, n);
	case RD_LIGHT_SPOT:
		return rd_v3_dot(d, d) > 0 && above(l->p, p, n) &&
		       rd_v3_dot(rd_v3_norm(d), l->n) > (1 - l->omc_outer);
	case RD_LIGHT_SPHERE: {
		float r = l->radius;
		if (!(rd_v3_dot(d, d) > r * r * 1.0001f))
			return 0;
		return rd_v3_dot(n, n) == 0 || rd_v3_dot(rd_v3_neg(d), n) > -r;
	}
	default:
		return 1; /* a sun */
	}
}

/* --- shading points: random, and grazing configurations around a light --- */

struct point {
	rd_vec3 p, n;
};

/* A query point for scene s by mode: 0, 1 random in [-7, 7]^3 with a zero
 * or random normal; placed against a random light so that a vertex of it
 * is barely above p's horizon (2), p barely in front of or behind its
 * plane (3), at a spot's cone edge (4), near or inside its bounding sphere
 * (5), far out but barely in front of its plane or inside its cone (6).
 * Modes that do not apply to the light's kind leave the random point. */
static struct point make_point_mode(const struct rd_scene *s, struct rd_pcg32 *r,
				    uint32_t mode)
{
	struct point q;
	q.p = rand_in_box(r, 7);
	q.n = rand_dir(r);
	if (mode == 0)
		q.n = rd_v3(0, 0, 0);
	if (mode <= 1 || s->nlights == 0)
		return q;

	const struct rd_light *l = &s->lights[rd_pcg32_next(r) % s->nlights];
	float size = fmaxf(rd_v3_len(l->e1) + rd_v3_len(l->e2), 2 * l->radius);
	if (!(size > 0))
		size = 0.1f;
	rd_vec3 v = l->p; /* a vertex (or the position) */
	uint32_t corner = rd_pcg32_next(r) % 4;
	if (corner & 1)
		v = rd_v3_add(v, l->e1);
	if (corner & 2)
		v = rd_v3_add(v, l->e2);
	float delta = size * powf(10, uni(r, -3, -1));
	rd_vec3 t, b;
	rd_v3_basis(q.n, &t, &b);
	switch (mode) {
	case 2: /* v just above p's horizon, p up to 2 sizes aside */
		q.p = rd_v3_add(rd_v3_sub(v, rd_v3_scale(q.n, delta)),
				rd_v3_add(rd_v3_scale(t, uni(r, -2, 2) * size),
					  rd_v3_scale(b, uni(r, -2, 2) * size)));
		break;
	case 3: /* just in front of (or behind) the light's plane */
		if (l->kind == RD_LIGHT_RECT || l->kind == RD_LIGHT_TRIANGLE) {
			rd_vec3 lt, lb;
			rd_v3_basis(l->n, &lt, &lb);
			q.p = rd_v3_add(rd_v3_add(l->c, rd_v3_scale(l->n, uni(r, -1, 1) * delta)),
					rd_v3_add(rd_v3_scale(lt, uni(r, -2, 2) * size),
						  rd_v3_scale(lb, uni(r, -2, 2) * size)));
		}
		break;
	case 4: /* a spot's cone edge, from either side, to 1 % or to float
		 * resolution (where the renderer's float test decides) */
		if (l->kind == RD_LIGHT_SPOT) {
			rd_vec3 lt, lb;
			float eps = rd_pcg32_unit(r) < 0.5f ? 1e-2f : 3e-7f;
			float a = acosf(1 - l->omc_outer) * (1 + uni(r, -eps, eps));
			rd_v3_basis(l->n, &lt, &lb);
			rd_vec3 dir = rd_v3_add(rd_v3_scale(l->n, cosf(a)), rd_v3_scale(lt, sinf(a)));
			q.p = rd_v3_add(l->p, rd_v3_scale(dir, uni(r, 0.01f, 5)));
		}
		break;
	case 6: /* far out, barely in front of an area light's plane or
		 * barely inside a spot's cone */
		if (l->kind == RD_LIGHT_RECT || l->kind == RD_LIGHT_TRIANGLE || l->kind == RD_LIGHT_SPOT) {
			rd_vec3 lt, lb;
			float a = l->kind == RD_LIGHT_SPOT ? acosf(1 - l->omc_outer) : 0.5f * PI_F;
			a *= 1 - powf(10, uni(r, -3, -1));
			rd_v3_basis(l->n, &lt, &lb);
			float phi = uni(r, 0, 2 * PI_F);
			rd_vec3 side = rd_v3_add(rd_v3_scale(lt, cosf(phi)), rd_v3_scale(lb, sinf(phi)));
			rd_vec3 dir = rd_v3_add(rd_v3_scale(l->n, cosf(a)), rd_v3_scale(side, sinf(a)));
			q.p = rd_v3_add(l->kind == RD_LIGHT_SPOT ? l->p : l->c,
					rd_v3_scale(dir, uni(r, 0.5f, 12)));
		}
		break;
	default: /* near or inside the light's bounding sphere */
		q.p = rd_v3_add(l->p, rd_v3_scale(rand_dir(r), size * uni(r, 0, 1.5f)));
		break;
	}
	return q;
}

static struct point make_point(const struct rd_scene *s, struct rd_pcg32 *r)
{
	return make_point_mode(s, r, rd_pcg32_next(r) % 7);
}

/* --- pdf sums and pick/pdf agreement --- */

static const size_t scene_sizes[] = {1, 2, 3, 7, 50, 300, 2000};
#define N_SIZES (sizeof(scene_sizes) / sizeof(scene_sizes[0]))

/* For each scene: points, sum of pdf over the lights, and every light that
 * can contribute has pdf > 0 and importance > 0. */
static void sums_and_coverage(int mix, int nsuns, int points, uint64_t seed, double max_dead)
{
	long checked = 0, contrib = 0, missed = 0, bad_sum = 0;
	long unreached = 0;
	double worst = 0, dead_mass = 0;
	struct rd_pcg32 r;

	rd_pcg32_seed(&r, seed, 9);
	for (size_t z = 0; z < N_SIZES + 3; z++) {
		size_t n = z < N_SIZES ? scene_sizes[z] : 1 + rd_pcg32_next(&r) % 2000;
		struct rd_scene *s = random_scene(seed + z, n, mix, nsuns);
		struct rd_lighttree *t = s ? tree_of(s) : NULL;
		CHECK(t != NULL);
		if (!t) {
			rd_scene_destroy(s);
			return;
		}
		int np = n >= 2000 ? points / 4 : points;
		for (int k = 0; k < np; k++) {
			struct point q = make_point(s, &r);
			double sum = 0, zero_mass = 0;
			int any_finite = 0;
			for (size_t i = 0; i < s->nlights; i++) {
				float pdf = rd_lighttree_pdf(t, q.p, q.n, i);
				double imp = rd_lighttree_light_importance(t, q.p, q.n, i);
				sum += pdf;
				if (imp == 0)
					zero_mass += pdf;
				else if (s->lights[i].kind != RD_LIGHT_SUN)
					any_finite = 1;
				if (can_contribute(&s->lights[i], q.p, q.n)) {
					contrib++;
					if (!(pdf > 0) || !(imp > 0)) {
						if (missed++ < 5)
							printf("  light %zu of %zu (kind %d) can reach "
							       "(%g %g %g) n (%g %g %g) but pdf %g, "
							       "importance %g\n",
							       i, s->nlights, s->lights[i].kind, q.p.x,
							       q.p.y, q.p.z, q.n.x, q.n.y, q.n.z, pdf, imp);
					}
				}
			}
			checked++;
			if (any_finite)
				dead_mass += zero_mass;
			else
				unreached++;
			worst = fmax(worst, fabs(sum - 1));
			if (!(fabs(sum - 1) <= 1e-4) && bad_sum++ < 5)
				printf("  %zu lights: pdf sum %.9g\n", s->nlights, sum);
		}
		rd_lighttree_destroy(t);
		rd_scene_destroy(s);
	}
	/* Where some light's bound is > 0, the probability that still goes to
	 * lights of bound 0 (dead ends: subtrees whose bound is > 0 but whose
	 * children's are all 0; nothing there can reach p, the sample is
	 * wasted but the estimate stays unbiased) */
	double dead = dead_mass / (double)(checked - unreached);
	printf("  %ld points (%ld where no finite light's bound is > 0), %ld reachable lights, "
	       "worst |sum - 1| %.3g, mean probability on lights of bound 0 (dead ends) %.4f\n",
	       checked, unreached, contrib, worst, dead);
	CHECK(bad_sum == 0);
	CHECK(missed == 0);
	CHECK(contrib > 1000); /* the test saw enough reachable lights to mean something */
	CHECK(dead < max_dead); /* loose: a regression guard on the bounds' tightness */
}

static void pdf_sums_to_one_and_covers_reachable_lights(void)
{
	sums_and_coverage(MIX_ALL, 0, 200, 100, 0.2); /* 10 % at writing */
}

/* Lights facing about the same way: narrow cones all the way up the tree */
static void oriented_lights_and_grazing_points(void)
{
	sums_and_coverage(MIX_AREA | MIX_SPOT | MIX_ORIENTED, 0, 200, 150, 0.3); /* 20 % */
}

static void with_suns(void)
{
	sums_and_coverage(MIX_ALL, 3, 100, 200, 0.2); /* 9.5 % */
	/* a sun's share is its power share at any point where the tree has
	 * something to give */
	struct rd_scene *s = random_scene(7, 100, MIX_POINT, 2);
	struct rd_lighttree *t = s ? tree_of(s) : NULL;
	struct rd_lighttree_info info;
	CHECK(t != NULL);
	if (!t) {
		rd_scene_destroy(s);
		return;
	}
	rd_lighttree_info(t, &info);
	CHECK(info.nsuns == 2 && info.nfinite == 100 && info.nodes == 199);
	for (int k = 0; k < 2; k++) {
		size_t sun = s->sun_index[k];
		float want = rd_scene_light_pick_pdf(s, sun);
		CHECK_NEAR(rd_lighttree_pdf(t, rd_v3(0, 0, 0), rd_v3(0, 1, 0), sun), want,
			   1e-5 * want + 1e-7);
		CHECK_NEAR(rd_lighttree_pdf(t, rd_v3(1, 2, 3), rd_v3(0, 0, 0), sun), want,
			   1e-5 * want + 1e-7);
	}
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);
}

static void pick_returns_its_pdf(void)
{
	struct rd_pcg32 r;
	long picks = 0, bad = 0;
	double worst = 0;

	rd_pcg32_seed(&r, 5, 5);
	for (size_t z = 0; z < N_SIZES; z++) {
		struct rd_scene *s = random_scene(300 + z, scene_sizes[z], MIX_ALL, z % 3 == 2);
		struct rd_lighttree *t = s ? tree_of(s) : NULL;
		CHECK(t != NULL);
		if (!t) {
			rd_scene_destroy(s);
			return;
		}
		for (int k = 0; k < 400; k++) {
			struct point q = make_point(s, &r);
			for (int j = 0; j < 8; j++) {
				/* the ends of [0, 1) too */
				float u = j == 0 ? 0.0f : j == 1 ? 0x1.fffffep-1f : rd_pcg32_unit(&r);
				float pdf;
				size_t i = rd_lighttree_pick(t, q.p, q.n, u, &pdf);
				picks++;
				if (i >= s->nlights || !(pdf > 0)) {
					bad++;
					continue;
				}
				float again = rd_lighttree_pdf(t, q.p, q.n, i);
				double rel = fabs((double)again - pdf) / pdf;
				worst = fmax(worst, rel);
				if (!(rel <= 1e-6) && bad++ < 5)
					printf("  pick %zu: pdf %.9g, rd_lighttree_pdf %.9g\n", i, pdf,
					       again);
			}
		}
		rd_lighttree_destroy(t);
		rd_scene_destroy(s);
	}
	printf("  %ld picks, worst relative pdf difference %.3g\n", picks, worst);
	CHECK(bad == 0);
}

/* --- chi-square: pick frequencies against the pdf --- */

static void chisq_case(uint64_t seed, size_t n, int mix, int nsuns, int point_kind)
{
	struct rd_scene *s = random_scene(seed, n, mix, nsuns);
	struct rd_lighttree *t = s ? tree_of(s) : NULL;
	struct rd_pcg32 r;
	const int samples = 600000;
	double *expected = NULL, chi2 = 0, sum = 0;
	long *observed = NULL;
	int dof = 0;
	struct point q;

	CHECK(t != NULL);
	if (!t)
		goto done;
	expected = calloc(s->nlights, sizeof(*expected));
	observed = calloc(s->nlights, sizeof(*observed));
	CHECK(expected && observed && s->nlights <= RD_CHISQ_MAX_CELLS);
	if (!expected || !observed)
		goto done;
	rd_pcg32_seed(&r, seed, 77);
	/* 0: a random point with a normal, 1: no normal, 2: grazing, 3: far
	 * above the scene, facing up (little or nothing reaches it) */
	q = make_point_mode(s, &r, point_kind == 2 ? 2 : 1);
	if (point_kind == 1)
		q.n = rd_v3(0, 0, 0);
	if (point_kind == 3) {
		q.p = rd_v3(0.3f, 60, -0.2f);
		q.n = rd_v3(0, 1, 0);
	}
	for (size_t i = 0; i < s->nlights; i++) {
		expected[i] = (double)samples * rd_lighttree_pdf(t, q.p, q.n, i);
		sum += expected[i] / samples;
	}
	for (int k = 0; k < samples; k++) {
		float pdf;
		size_t i = rd_lighttree_pick(t, q.p, q.n, rd_pcg32_unit(&r), &pdf);
		if (i < s->nlights)
			observed[i]++;
	}
	double pv = rd_chisq_pooled(expected, observed, (int)s->nlights, RD_CHISQ_MIN_EXPECTED,
				    &chi2, &dof);
	printf("  %zu lights, p (%.3g %.3g %.3g) n (%.2g %.2g %.2g): chi2 %.1f, dof %d, "
	       "p-value %.3g (pdf sum %.6f)\n",
	       s->nlights, q.p.x, q.p.y, q.p.z, q.n.x, q.n.y, q.n.z, chi2, dof, pv, sum);
	CHECK(pv > rd_chisq_alpha(N_STAT));
	CHECK(dof >= (n > 20 ? 5 : 1) || n == 1);
done:
	free(expected);
	free(observed);
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);
}

static void chisq_7_lights(void) { chisq_case(1000, 7, MIX_ALL, 0, 0); }
static void chisq_50_lights(void) { chisq_case(1001, 50, MIX_ALL, 0, 0); }
static void chisq_50_grazing(void) { chisq_case(1002, 50, MIX_AREA, 0, 2); }
static void chisq_300_no_normal(void) { chisq_case(1003, 300, MIX_ALL, 0, 1); }
static void chisq_300_with_suns(void) { chisq_case(1004, 300, MIX_ALL, 4, 0); }
static void chisq_2000_lights(void) { chisq_case(1005, 2000, MIX_ALL, 0, 0); }
static void chisq_2000_spots(void) { chisq_case(1006, 2000, MIX_SPOT | MIX_AREA, 0, 0); }
static void chisq_far_above(void) { chisq_case(1007, 500, MIX_AREA | MIX_SPOT, 0, 3); }

/* --- the estimator: irradiance from point and spot lights --- */

/* Irradiance at (p, n) from light l (point or spot, unoccluded), by
 * luminance, as render/light.c's next-event estimator sees it. */
static double irradiance(const struct rd_light *l, rd_vec3 p, rd_vec3 n)
{
	rd_vec3 d = rd_v3_sub(l->p, p);
	double d2 = rd_v3_dot(d, d), c = rd_v3_dot(d, n) / sqrt(d2), fall = 1;
	if (!(c > 0) || !(d2 > 0))
		return 0;
	if (l->kind == RD_LIGHT_SPOT) {
		double ca = -rd_v3_dot(rd_v3_norm(d), l->n);
		if (ca <= (1 - l->omc_outer))
			return 0;
		if (ca < (1 - l->omc_inner)) {
			double x = (ca - (1 - l->omc_outer)) / ((1 - l->omc_inner) - (1 - l->omc_outer));
			fall = x * x * (3 - 2 * x);
		}
	}
	return rd_v3_luminance(l->radiance) * fall * c / d2;
}

/* E[f(I) / P(I)] over picks equals the sum of f: unbiased only if every
 * light with f > 0 has P > 0 and picks follow P. */
static void estimator_case(uint64_t seed, size_t n, rd_vec3 p, rd_vec3 nrm)
{
	struct rd_scene *s = random_scene(seed, n, MIX_POINT | MIX_SPOT, 0);
	struct rd_lighttree *t = s ? tree_of(s) : NULL;
	struct rd_pcg32 r;
	double exact = 0, m = 0, m2 = 0, mp = 0, mp2 = 0;
	const int samples = 400000;

	CHECK(t != NULL);
	if (!t) {
		rd_scene_destroy(s);
		return;
	}
	for (size_t i = 0; i < s->nlights; i++)
		exact += irradiance(&s->lights[i], p, nrm);
	rd_pcg32_seed(&r, seed, 1);
	for (int k = 0; k < samples; k++) {
		float pdf, ppdf;
		float u = rd_pcg32_unit(&r);
		size_t i = rd_lighttree_pick(t, p, nrm, u, &pdf);
		double f = irradiance(&s->lights[i], p, nrm) / pdf;
		m += f;
		m2 += f * f;
		/* the same with the power-proportional choice, for scale */
		i = rd_scene_pick_light(s, u, &ppdf);
		f = irradiance(&s->lights[i], p, nrm) / ppdf;
		mp += f;
		mp2 += f * f;
	}
	m /= samples;
	mp /= samples;
	double var = m2 / samples - m * m, varp = mp2 / samples - mp * mp;
	double zt = (m - exact) / sqrt(var / samples);
	printf("  %zu lights: exact %.6g, tree %.6g (z %.2f), variance %.4g; by power variance "
	       "%.4g (%.1fx)\n",
	       s->nlights, exact, m, zt, var, varp, varp / var);
	CHECK(exact > 0);
	CHECK(fabs(zt) < rt_bonferroni_z(RD_CHISQ_SUITE_ALPHA, N_STAT));
	CHECK(var < varp); /* the point of the tree */
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);
}

static void unbiased_irradiance_estimate(void)
{
	estimator_case(2000, 800, rd_v3(0.5f, -0.3f, 1.1f), rd_v3_norm(rd_v3(0.2f, 1, 0.1f)));
	estimator_case(2001, 60, rd_v3(4.5f, 4.8f, -4.9f), rd_v3_norm(rd_v3(-1, -1, 1)));
}

/* --- edge cases --- */

static void empty_one_and_two_lights(void)
{
	struct rd_scene_builder b;
	struct rd_scene *s = NULL;
	struct rd_lighttree *t = NULL;
	struct rd_lighttree_info info;
	struct rd_error e;
	float pdf = -1;

	/* no lights */
	CHECK(rd_scene_builder_init(&b, &e) == RD_OK);
	CHECK(rd_scene_builder_finish(&b, &s, &e) == RD_OK);
	CHECK(s && rd_lighttree_build(&t, s, &e) == RD_OK && t);
	if (t) {
		CHECK(rd_lighttree_pick(t, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 0.5f, &pdf) ==
		      RD_LIGHTTREE_NONE);
		CHECK(pdf == 0);
		CHECK(rd_lighttree_pdf(t, rd_v3(0, 0, 0), rd_v3(0, 1, 0), 0) == 0);
		rd_lighttree_info(t, &info);
		CHECK(info.nodes == 0 && info.nfinite == 0);
	}
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);
	rd_lighttree_destroy(NULL);

	/* one point light: pdf 1 whether or not it can reach p */
	s = random_scene(1, 1, MIX_POINT, 0);
	t = s ? tree_of(s) : NULL;
	CHECK(t != NULL);
	if (t) {
		size_t i = rd_lighttree_pick(t, rd_v3(9, 9, 9), rd_v3(0, 1, 0), 0.3f, &pdf);
		CHECK(i == 0 && pdf == 1);
		CHECK(rd_lighttree_pdf(t, rd_v3(9, 9, 9), rd_v3(0, -1, 0), 0) == 1);
		rd_lighttree_info(t, &info);
		CHECK(info.nodes == 1 && info.depth == 0);
	}
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);

	/* two one-sided rects facing each other; p between them with its
	 * normal towards one: the other one (behind p) is never picked */
	CHECK(rd_scene_builder_init(&b, &e) == RD_OK);
	struct rd_material m;
	uint32_t mi;
	rd_material_init(&m, "l", RD_MAT_EMITTER);
	m.radiance = rd_v3(1, 1, 1);
	CHECK(rd_scene_builder_add_material(&b, &m, &mi, &e) == RD_OK);
	rd_vec3 top[4] = {{0, 1, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1}};	   /* faces -y */
	rd_vec3 bottom[4] = {{0, -1, 0}, {0, -1, 1}, {1, -1, 1}, {1, -1, 0}}; /* faces +y */
	CHECK(rd_scene_builder_add_quad(&b, top, mi, &e) == RD_OK);
	CHECK(rd_scene_builder_add_quad(&b, bottom, mi, &e) == RD_OK);
	CHECK(rd_scene_builder_finish(&b, &s, &e) == RD_OK);
	t = s ? tree_of(s) : NULL;
	CHECK(s && s->nlights == 2 && s->lights[0].kind == RD_LIGHT_RECT && t);
	if (t) {
		rd_vec3 p = rd_v3(0.5f, 0, 0.5f);
		for (int k = 0; k < 100; k++) {
			size_t i = rd_lighttree_pick(t, p, rd_v3(0, 1, 0), k / 100.0f, &pdf);
			CHECK(i == 0 && pdf == 1);
		}
		CHECK(rd_lighttree_pdf(t, p, rd_v3(0, 1, 0), 1) == 0);
		CHECK(rd_lighttree_pdf(t, p, rd_v3(0, -1, 0), 1) == 1);
		CHECK(rd_lighttree_pdf(t, p, rd_v3(0, 0, 0), 0) == 0.5f); /* equal and symmetric */
		/* above both: only the top one's back is seen, and p faces up:
		 * nothing can reach p, so the choice is by power */
		rd_vec3 hi = rd_v3(0.5f, 50, 0.5f);
		CHECK(rd_lighttree_light_importance(t, hi, rd_v3(0, 1, 0), 0) == 0);
		CHECK(rd_lighttree_pdf(t, hi, rd_v3(0, 1, 0), 0) == 0.5f);
		CHECK(rd_lighttree_pdf(t, hi, rd_v3(0, 1, 0), 1) == 0.5f);
		CHECK(rd_lighttree_pdf(t, hi, rd_v3(0, 1, 0), 2) == 0); /* out of range */
	}
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);
}

/* Nothing in the tree reaches p: by power, as rd_scene_pick_light; with a
 * sun, the sun gets everything. */
static void nothing_reaches(void)
{
	for (int suns = 0; suns <= 1; suns++) {
		struct rd_scene_builder b;
		struct rd_scene *s = NULL;
		struct rd_lighttree *t = NULL;
		struct rd_error e;
		struct rd_pcg32 r;
		double sum = 0, worst = 0;

		rd_pcg32_seed(&r, 4, 4);
		CHECK(rd_scene_builder_init(&b, &e) == RD_OK);
		for (int k = 0; k < 200; k++) {
			struct rd_material m;
			uint32_t mi;
			float x = uni(&r, -5, 5), z = uni(&r, -5, 5), w = uni(&r, 0.05f, 0.5f);
			rd_material_init(&m, "l", RD_MAT_EMITTER);
			m.radiance = rd_v3(uni(&r, 1, 9), 1, 1);
			rd_vec3 q[4] = {{x, 1, z}, {x + w, 1, z}, {x + w, 1, z + w}, {x, 1, z + w}};
			CHECK(rd_scene_builder_add_material(&b, &m, &mi, &e) == RD_OK);
			CHECK(rd_scene_builder_add_quad(&b, q, mi, &e) == RD_OK); /* faces -y */
		}
		if (suns) {
			struct rd_light l;
			memset(&l, 0, sizeof(l));
			l.kind = RD_LIGHT_SUN;
			l.n = rd_v3(0, 1, 0);
			l.sun_omc = 1e-4f;
			l.radiance = rd_v3(5, 5, 5);
			CHECK(rd_scene_builder_add_light(&b, &l, &e) == RD_OK);
		}
		CHECK(rd_scene_builder_finish(&b, &s, &e) == RD_OK);
		t = s ? tree_of(s) : NULL;
		CHECK(t != NULL);
		if (!t) {
			rd_scene_destroy(s);
			return;
		}
		rd_vec3 p = rd_v3(0, 100, 0), n = rd_v3(0, 1, 0);
		for (size_t i = 0; i < s->nlights; i++) {
			double want = suns ? (s->lights[i].kind == RD_LIGHT_SUN)
					   : rd_scene_light_pick_pdf(s, i);
			float got = rd_lighttree_pdf(t, p, n, i);
			sum += got;
			if (want > 0)
				worst = fmax(worst, fabs(got - want) / want);
			/* the scene's cdf is float: differences of values near 1 */
			CHECK_NEAR(got, want, 1e-5 * want + 2.5e-7);
		}
		CHECK_NEAR(sum, 1, 1e-4);
		float pdf;
		size_t i = rd_lighttree_pick(t, p, n, 0.37f, &pdf);
		CHECK(i < s->nlights && pdf > 0 && pdf == rd_lighttree_pdf(t, p, n, i));
		printf("  %s: worst relative difference from the power pdf %.3g\n",
		       suns ? "with a sun" : "no sun", worst);
		rd_lighttree_destroy(t);
		rd_scene_destroy(s);
	}
}

static void bad_input_and_allocation_failures(void)
{
	struct rd_scene *s = random_scene(11, 40, MIX_ALL, 1);
	struct rd_lighttree *t = (struct rd_lighttree *)1;
	struct rd_error e;
	int k;

	CHECK(s != NULL);
	if (!s)
		return;
	/* every allocation of the build, failed in turn */
	for (k = 0; k < 16; k++) {
		rd_mem_fail_after(k);
		enum rd_status st = rd_lighttree_build(&t, s, &e);
		rd_mem_fail_after(-1);
		if (st == RD_OK)
			break;
		CHECK(st == RD_ERR_NOMEM && t == NULL);
	}
	CHECK(k > 0 && k < 16 && t != NULL);
	rd_lighttree_destroy(t);

	s->lights[3].p.y = NAN;
	CHECK(rd_lighttree_build(&t, s, &e) == RD_ERR_INPUT && t == NULL);
	printf("  non-finite light: %s\n", e.msg);
	CHECK(strstr(e.msg, "light 3") != NULL);
	rd_scene_destroy(s);
}

/* 1e5 lights: the build is O(n log n) (a loose bound on its CPU time
 * catches an O(n^2) build; make bench times it) and the tree stays valid. */
static void build_1e5_lights(void)
{
	struct rd_scene *s = random_scene(12, 100000, MIX_ALL, 0);
	struct rd_lighttree *t = NULL;
	struct rd_lighttree_info info;
	struct rd_pcg32 r;
	struct rd_error e;

	CHECK(s != NULL);
	if (!s)
		return;
	double c0 = rd_time_process_cpu();
	CHECK(rd_lighttree_build(&t, s, &e) == RD_OK);
	double cpu = rd_time_process_cpu() - c0;
	if (!t) {
		rd_scene_destroy(s);
		return;
	}
	rd_lighttree_info(t, &info);
	printf("  1e5 lights: build %.3f CPU s, %zu nodes, depth %u\n", cpu, info.nodes,
	       info.depth);
	CHECK(info.nodes == 2 * s->nlights - 1);
	CHECK(info.depth <= 48 + 2 * 17);
	/* no time bound in make test (shared machines): the build time is printed */
	rd_pcg32_seed(&r, 12, 12);
	for (int k = 0; k < 3; k++) {
		struct point q = make_point(s, &r);
		double sum = 0;
		for (size_t i = 0; i < s->nlights; i++)
			sum += rd_lighttree_pdf(t, q.p, q.n, i);
		CHECK_NEAR(sum, 1, 1e-4);
		for (int j = 0; j < 1000; j++) {
			float pdf;
			size_t i = rd_lighttree_pick(t, q.p, q.n, rd_pcg32_unit(&r), &pdf);
			CHECK(i < s->nlights && pdf > 0);
			if (i < s->nlights)
				CHECK_NEAR(rd_lighttree_pdf(t, q.p, q.n, i), pdf, 1e-6 * pdf);
		}
	}
	rd_lighttree_destroy(t);
	rd_scene_destroy(s);
}

int main(void)
{
	RUN(pdf_sums_to_one_and_covers_reachable_lights);
	RUN(oriented_lights_and_grazing_points);
	RUN(with_suns);
	RUN(pick_returns_its_pdf);
	RUN(chisq_7_lights);
	RUN(chisq_50_lights);
	RUN(chisq_50_grazing);
	RUN(chisq_300_no_normal);
	RUN(chisq_300_with_suns);
	RUN(chisq_2000_lights);
	RUN(chisq_2000_spots);
	RUN(chisq_far_above);
	RUN(unbiased_irradiance_estimate);
	RUN(empty_one_and_two_lights);
	RUN(nothing_reaches);
	RUN(bad_input_and_allocation_failures);
	RUN(build_1e5_lights);
	TEST_MAIN_END();
}
