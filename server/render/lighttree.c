/* The light tree: binned SAOH build, the importance bound, pick and pdf.
 * render/ — the bound and its zero test are described in lighttree.h. */
#include "lighttree.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "core/mem.h"

/* min/max without libm calls (fmin and fmax are not inlined without
 * -ffast-math); NaN goes to the second argument */
static inline double lt_min(double a, double b) { return a < b ? a : b; }
static inline double lt_max(double a, double b) { return a > b ? a : b; }
static inline float lt_minf(float a, float b) { return a < b ? a : b; }
static inline float lt_maxf(float a, float b) { return a > b ? a : b; }

#define PI_D 3.14159265358979323846
#define LT_BINS 12
#define LT_SAOH_MAX_DEPTH 48 /* deeper: object-median splits, so depth is O(log n) */
#define LT_MAX_LIGHTS (1u << 30)
#define LT_LEAF 0x80000000u
#define LT_NO_PARENT 0x7fffffffu
#define LT_SUN 0xffffffffu
#define LT_MAX_SUNS 9 /* 8 suns and the environment */
/* Subtrees of at most this many lights are clusters: their importance is
 * the sum of their leaves' (so a cluster none of whose lights can reach p
 * weighs 0, though its bound may not) and a light in one is chosen among
 * them directly. */
#define LT_CLUSTER 4 /* 8: 10 % slower picks for 1 % less waste (test_lighttree) */
#define LT_ONE_MINUS 0x1.fffffffffffffp-1

/* Conservativeness margins. The importance is computed in double from
 * float boxes and cones; the renderer decides in float whether a light
 * reaches p (faces(), spot_falloff, cosines at p), which can differ from
 * exact arithmetic by a few ulps. So the zero tests pass anything within
 * LT_COS_SLACK (in cosine units) of the boundary, boxes grow by a share of
 * their half diagonal plus about 8 ulps of the scene's largest coordinate,
 * and merged cones by LT_ANGLE_MARGIN radians. */
#define LT_COS_SLACK 2e-5
#define LT_REL_MARGIN 1e-5
#define LT_ABS_MARGIN 1e-6
#define LT_ANGLE_MARGIN 1e-6
/* Powers are clamped into this range: a light of power 0 would get
 * importance 0 everywhere (never picked, though it can be seen). */
#define LT_POWER_MIN 1e-30
#define LT_POWER_MAX 1e30

struct lt_node {
	float lo[3], hi[3]; /* bounding box, grown by the margins */
	float axis[3];	    /* unit cone axis */
	float cos_o, sin_o, cos_oe; /* of theta_o, and cos min(theta_o + theta_e, pi) */
	float power;
	uint32_t kid; /* internal: right child (the left is this + 1); leaf: light */
	uint32_t up;  /* parent (LT_NO_PARENT at the root), | LT_LEAF for a leaf */
	uint32_t count; /* lights under it: its subtree is [this, this + 2 count - 1) */
};

struct rd_lighttree {
	struct lt_node *nodes;
	size_t nnodes, nlights, nfinite;
	uint32_t *leaf_of; /* the leaf of each light, LT_SUN for suns */
	unsigned depth;
	double tree_share; /* finite power / total power */
	size_t nsuns;
	uint32_t sun_light[LT_MAX_SUNS];
	double sun_power[LT_MAX_SUNS];
	double sun_cdf[LT_MAX_SUNS + 1]; /* among the suns, by power */
};

/* --- orientation cones (build time, double) --- */

struct lt_cone {
	double ax[3];
	double to, te;	 /* theta_o, theta_e */
	double cto, sto; /* cos and sin of theta_o */
	double c2e, s2e; /* cos and sin of 2 theta_e (for the measure) */
};

static void cone_set_to(struct lt_cone *c, double to)
{
	c->to = lt_min(to, PI_D);
	c->cto = cos(c->to);
	c->sto = sin(c->to);
}

static struct lt_cone cone_make(rd_vec3 ax, double to, double te)
{
	struct lt_cone c;
	double l = sqrt((double)ax.x * ax.x + (double)ax.y * ax.y + (double)ax.z * ax.z);
	if (!(l > 0)) {
		ax = rd_v3(0, 0, 1);
		l = 1;
		to = PI_D;
	}
	c.ax[0] = ax.x / l;
	c.ax[1] = ax.y / l;
	c.ax[2] = ax.z / l;
	c.te = te;
	c.c2e = cos(2 * te);
	c.s2e = sin(2 * te);
	cone_set_to(&c, to);
	return c;
}

/* The smallest cone (axis, theta_o) holding both, theta_e the larger
 * (the paper's Algorithm 1). */
static struct lt_cone cone_union(const struct lt_cone *a, const struct lt_cone *b)
{
	struct lt_cone r;
	double cd, td, to, perp[3], len = 0;

	if (b->to > a->to) {
		const struct lt_cone *s = a;
		a = b;
		b = s;
	}
	r = *a;
	if (b->te > a->te) {
		r.te = b->te;
		r.c2e = b->c2e;
		r.s2e = b->s2e;
	}
	if (a->to >= PI_D)
		return r;
	cd = a->ax[0] * b->ax[0] + a->ax[1] * b->ax[1] + a->ax[2] * b->ax[2];
	cd = lt_max(-1.0, lt_min(1.0, cd));
	/* b inside a: theta_d <= theta_o(a) - theta_o(b), by cosines */
	if (cd >= a->cto * b->cto + a->sto * b->sto)
		return r;
	td = acos(cd);
	to = 0.5 * (a->to + td + b->to);
	if (to >= PI_D) {
		cone_set_to(&r, PI_D);
		return r;
	}
	for (int k = 0; k < 3; k++) {
		perp[k] = b->ax[k] - cd * a->ax[k];
		len += perp[k] * perp[k];
	}
	len = sqrt(len);
	if (!(len > 1e-9)) {
		/* (anti)parallel axes: keep a's axis, wide enough for b */
		cone_set_to(&r, td + b->to);
		return r;
	}
	/* rotate a's axis towards b's by to - theta_o(a) */
	double tr = to - a->to, c = cos(tr), s = sin(tr) / len, n = 0;
	for (int k = 0; k < 3; k++) {
		r.ax[k] = c * a->ax[k] + s * perp[k];
		n += r.ax[k] * r.ax[k];
	}
	n = sqrt(n);
	for (int k = 0; k < 3; k++)
		r.ax[k] /= n;
	cone_set_to(&r, to);
	return r;
}

/* The paper's orientation measure M_Omega, with theta_w = min(theta_o +
 * theta_e, pi); cos(theta_o - 2 theta_w) from the cached sines. */
static double cone_measure(const struct lt_cone *c)
{
	double tw, cw;
	if (c->to + c->te >= PI_D) {
		tw = PI_D;
		cw = c->cto; /* cos(theta_o - 2 pi) */
	} else {
		tw = c->to + c->te;
		cw = c->cto * c->c2e - c->sto * c->s2e; /* cos(theta_o + 2 theta_e) */
	}
	return 2 * PI_D * (1 - c->cto) +
	       0.5 * PI_D * (2 * tw * c->sto - cw - 2 * c->to * c->sto + c->cto);
}

/* --- aggregates: a box, power and cone over a set of lights --- */

struct lt_agg {
	size_t count;
	float lo[3], hi[3];
	double power;
	struct lt_cone cone;
};

struct lt_prim {
	float lo[3], hi[3], cen[3];
	double power;
	uint32_t light;
	struct lt_cone cone;
};

static void agg_clear(struct lt_agg *a)
{
	a->count = 0;
	a->power = 0;
	a->cone = (struct lt_cone){{0, 0, 1}, 0, 0, 1, 0, 1, 0};
	for (int k = 0; k < 3; k++) {
		a->lo[k] = INFINITY;
		a->hi[k] = -INFINITY;
	}
}

static void agg_add(struct lt_agg *a, const float lo[3], const float hi[3], double power,
		    const struct lt_cone *c, size_t count)
{
	for (int k = 0; k < 3; k++) {
		a->lo[k] = lt_minf(a->lo[k], lo[k]);
		a->hi[k] = lt_maxf(a->hi[k], hi[k]);
	}
	a->power += power;
	a->cone = a->count ? cone_union(&a->cone, c) : *c;
	a->count += count;
}

static void agg_merge(struct lt_agg *a, const struct lt_agg *b)
{
	if (b->count)
		agg_add(a, b->lo, b->hi, b->power, &b->cone, b->count);
}

/* The box term of the cost: surface area / 2, plus a little of the
 * squared perimeter so that flat and linear clusters (point lights in a
 * row) still compare. */
static double box_measure(const float lo[3], const float hi[3])
{
	double x = (double)hi[0] - lo[0], y = (double)hi[1] - lo[1], z = (double)hi[2] - lo[2];
	if (!(x >= 0 && y >= 0 && z >= 0))
		return 0;
	return x * y + y * z + z * x + 1e-3 * (x + y + z) * (x + y + z);
}

static double agg_cost(const struct lt_agg *a)
{
	return a->power * box_measure(a->lo, a->hi) * cone_measure(&a->cone);
}

/* --- the build --- */

struct lt_build {
	struct rd_lighttree *t;
	struct lt_prim *prims;
	uint64_t rng;
	struct lt_agg bins[LT_BINS], right[LT_BINS];
};

/* Prims are partitioned in place (sequential scans: an index array into
 * them cost a cache miss a prim and a level at 1e6 lights). */
static void swap_prims(struct lt_prim *a, size_t i, size_t j)
{
	struct lt_prim s = a[i];
	a[i] = a[j];
	a[j] = s;
}

/* Puts the k-th smallest centroid (on axis) at prims[k], smaller ones before it
 * (three-way quickselect with pseudo-random pivots: O(n) expected, equal
 * keys included). */
static void select_kth(struct lt_build *b, size_t lo, size_t hi, size_t k, int axis)
{
	struct lt_prim *a = b->prims;
	while (hi - lo > 1) {
		b->rng = b->rng * 6364136223846793005ULL + 1442695040888963407ULL;
		float pivot = a[lo + (size_t)((b->rng >> 33) % (hi - lo))].cen[axis];
		size_t lt = lo, i = lo, gt = hi;
		while (i < gt) {
			float v = a[i].cen[axis];
			if (v < pivot)
				swap_prims(a, lt++, i++);
			else if (v > pivot)
				swap_prims(a, i, --gt);
			else
				i++;
		}
		if (k < lt)
			hi = lt;
		else if (k >= gt)
			lo = gt;
		else
			return;
	}
}

static int bin_of(float cen, double lo, double scale)
{
	double f = ((double)cen - lo) * scale;
	int bi = f > 0 ? (int)f : 0;
	return bi < LT_BINS ? bi : LT_BINS - 1;
}

/* Splits prims[begin, end) (at least 2) and returns the first index
 * of the right part; both parts are non-empty. */
static size_t split(struct lt_build *b, size_t begin, size_t end, unsigned depth)
{
	float clo[3] = {INFINITY, INFINITY, INFINITY}, chi[3] = {-INFINITY, -INFINITY, -INFINITY};
	float blo[3] = {INFINITY, INFINITY, INFINITY}, bhi[3] = {-INFINITY, -INFINITY, -INFINITY};
	double best = INFINITY, maxext = 0;
	int best_axis = -1, best_k = 0, axis = 0;

	for (size_t i = begin; i < end; i++) {
		const struct lt_prim *pr = &b->prims[i];
		for (int k = 0; k < 3; k++) {
			clo[k] = lt_minf(clo[k], pr->cen[k]);
			chi[k] = lt_maxf(chi[k], pr->cen[k]);
			blo[k] = lt_minf(blo[k], pr->lo[k]);
			bhi[k] = lt_maxf(bhi[k], pr->hi[k]);
		}
	}
	for (int k = 0; k < 3; k++)
		maxext = lt_max(maxext, (double)bhi[k] - blo[k]);

	/* Binned SAOH: cost k_r * sum over the two sides of power * M_A * M_Omega */
	if (depth < LT_SAOH_MAX_DEPTH && end - begin > 2) {
		for (int a = 0; a < 3; a++) {
			double ext = (double)chi[a] - clo[a];
			if (!(ext > 0))
				continue;
			double scale = LT_BINS / ext, kr = maxext / ((double)bhi[a] - blo[a]);
			struct lt_agg left;
			for (int k = 0; k < LT_BINS; k++)
				agg_clear(&b->bins[k]);
			for (size_t i = begin; i < end; i++) {
				const struct lt_prim *pr = &b->prims[i];
				agg_add(&b->bins[bin_of(pr->cen[a], clo[a], scale)], pr->lo, pr->hi,
					pr->power, &pr->cone, 1);
			}
			agg_clear(&b->right[LT_BINS - 1]);
			agg_merge(&b->right[LT_BINS - 1], &b->bins[LT_BINS - 1]);
			for (int k = LT_BINS - 2; k >= 1; k--) {
				b->right[k] = b->right[k + 1];
				agg_merge(&b->right[k], &b->bins[k]);
			}
			agg_clear(&left);
			for (int k = 1; k < LT_BINS; k++) {
				/* an empty bin k - 1 splits as k - 1 did */
				if (!b->bins[k - 1].count)
					continue;
				agg_merge(&left, &b->bins[k - 1]);
				if (!b->right[k].count)
					continue;
				double cost = kr * (agg_cost(&left) + agg_cost(&b->right[k]));
				if (cost < best) {
					best = cost;
					best_axis = a;
					best_k = k;
				}
			}
		}
	}
	if (best_axis >= 0) {
		double ext = (double)chi[best_axis] - clo[best_axis], scale = LT_BINS / ext;
		size_t i = begin, j = end;
		while (i < j) {
			if (bin_of(b->prims[i].cen[best_axis], clo[best_axis], scale) < best_k)
				i++;
			else
				swap_prims(b->prims, i, --j);
		}
		if (i > begin && i < end)
			return i;
	}

	/* Object median on the longest centroid axis (or the middle of the
	 * range when every centroid is the same) */
	for (int k = 1; k < 3; k++)
		if ((double)chi[k] - clo[k] > (double)chi[axis] - clo[axis])
			axis = k;
	size_t mid = begin + (end - begin) / 2;
	if ((double)chi[axis] - clo[axis] > 0)
		select_kth(b, begin, end, mid, axis);
	return mid;
}

static void node_write(struct lt_node *nd, const struct lt_agg *a, uint32_t kid, uint32_t up)
{
	nd->count = (uint32_t)a->count;
	for (int k = 0; k < 3; k++) {
		nd->lo[k] = a->lo[k];
		nd->hi[k] = a->hi[k];
		nd->axis[k] = (float)a->cone.ax[k];
	}
	nd->cos_o = (float)cos(lt_min(PI_D, a->cone.to + LT_ANGLE_MARGIN));
	nd->sin_o = (float)sin(lt_min(PI_D, a->cone.to + LT_ANGLE_MARGIN));
	nd->cos_oe = (float)cos(lt_min(PI_D, a->cone.to + a->cone.te + LT_ANGLE_MARGIN));
	nd->power = (float)lt_min(a->power, FLT_MAX);
	nd->kid = kid;
	nd->up = up;
}

/* Builds the subtree of prims[begin, end) depth-first (left child next) and
 * returns its root; *out gets its aggregate. */
static uint32_t build_rec(struct lt_build *b, size_t begin, size_t end, uint32_t parent,
			  unsigned depth, struct lt_agg *out)
{
	struct rd_lighttree *t = b->t;
	uint32_t id = (uint32_t)t->nnodes++;

	if (depth > t->depth)
		t->depth = depth;
	agg_clear(out);
	if (end - begin == 1) {
		const struct lt_prim *pr = &b->prims[begin];
		agg_add(out, pr->lo, pr->hi, pr->power, &pr->cone, 1);
		node_write(&t->nodes[id], out, pr->light, parent | LT_LEAF);
		t->leaf_of[pr->light] = id;
		return id;
	}
	size_t mid = split(b, begin, end, depth);
	struct lt_agg l, r;
	build_rec(b, begin, mid, id, depth + 1, &l);
	uint32_t right = build_rec(b, mid, end, id, depth + 1, &r);
	agg_merge(out, &l);
	agg_merge(out, &r);
	node_write(&t->nodes[id], out, right, parent);
	return id;
}

static double clamp_power(float p)
{
	if (!(p >= LT_POWER_MIN))
		return LT_POWER_MIN;
	return p <= LT_POWER_MAX ? p : LT_POWER_MAX;
}

static void box_add(float lo[3], float hi[3], rd_vec3 v)
{
	lo[0] = lt_minf(lo[0], v.x);
	lo[1] = lt_minf(lo[1], v.y);
	lo[2] = lt_minf(lo[2], v.z);
	hi[0] = lt_maxf(hi[0], v.x);
	hi[1] = lt_maxf(hi[1], v.y);
	hi[2] = lt_maxf(hi[2], v.z);
}

/* The exact box and the cone of one finite light; 0 if not finite. */
static int prim_init(struct lt_prim *pr, const struct rd_light *l)
{
	const double half_pi = 0.5 * PI_D;
	for (int k = 0; k < 3; k++) {
		pr->lo[k] = INFINITY;
		pr->hi[k] = -INFINITY;
	}
	switch (l->kind) {
	case RD_LIGHT_RECT:
		box_add(pr->lo, pr->hi, l->p);
		box_add(pr->lo, pr->hi, rd_v3_add(l->p, l->e1));
		box_add(pr->lo, pr->hi, rd_v3_add(l->p, l->e2));
		box_add(pr->lo, pr->hi, rd_v3_add(l->p, rd_v3_add(l->e1, l->e2)));
		pr->cone = cone_make(l->n, l->two_sided ? PI_D : 0, half_pi);
		break;
	case RD_LIGHT_TRIANGLE:
		box_add(pr->lo, pr->hi, l->p);
		box_add(pr->lo, pr->hi, rd_v3_add(l->p, l->e1));
		box_add(pr->lo, pr->hi, rd_v3_add(l->p, l->e2));
		pr->cone = cone_make(l->n, l->two_sided ? PI_D : 0, half_pi);
		break;
	case RD_LIGHT_SPOT:
		box_add(pr->lo, pr->hi, l->p);
		/* the half angle, 2 asin(sqrt(omc / 2)), exact for narrow cones */
		pr->cone = cone_make(l->n, 0, 2 * asin(lt_min(1.0, sqrt(lt_max(0.0, (double)l->omc_outer) / 2))));
		break;
	case RD_LIGHT_SPHERE: {
		float r = fabsf(l->radius);
		box_add(pr->lo, pr->hi, rd_v3_sub(l->p, rd_v3(r, r, r)));
		box_add(pr->lo, pr->hi, rd_v3_add(l->p, rd_v3(r, r, r)));
		pr->cone = cone_make(rd_v3(0, 0, 1), PI_D, half_pi);
		break;
	}
	default: /* point, and any kind this file does not know: isotropic */
		box_add(pr->lo, pr->hi, l->p);
		pr->cone = cone_make(rd_v3(0, 0, 1), PI_D, half_pi);
		break;
	}
	for (int k = 0; k < 3; k++)
		if (!isfinite(pr->lo[k]) || !isfinite(pr->hi[k]))
			return 0;
	return 1;
}

enum rd_status rd_lighttree_build(struct rd_lighttree **out, const struct rd_scene *s,
				  struct rd_error *err)
{
	struct lt_build b;
	struct rd_lighttree *t;
	enum rd_status st = RD_OK;
	double big = 0, finite_power = 0, sun_power = 0;
	size_t nf = 0;

	*out = NULL;
	memset(&b, 0, sizeof(b));
	if (s->nlights > LT_MAX_LIGHTS)
		return rd_error_set(err, RD_ERR_INPUT, "light tree: %zu lights (at most %u)",
				    s->nlights, LT_MAX_LIGHTS);
	t = rd_calloc(1, sizeof(*t));
	if (!t)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory building the light tree");
	t->nlights = s->nlights;
	t->leaf_of = rd_malloc((s->nlights ? s->nlights : 1) * sizeof(*t->leaf_of));
	for (size_t i = 0; i < s->nlights; i++)
		nf += s->lights[i].kind != RD_LIGHT_SUN && s->lights[i].kind != RD_LIGHT_ENV;
	b.prims = rd_malloc((nf ? nf : 1) * sizeof(*b.prims));
	t->nodes = rd_malloc((nf ? 2 * nf - 1 : 1) * sizeof(*t->nodes));
	if (!t->leaf_of || !b.prims || !t->nodes) {
		st = rd_error_set(err, RD_ERR_NOMEM, "out of memory building the light tree");
		goto fail;
	}

	/* Exact boxes and cones; suns aside */
	for (int k = 0; k < 3; k++) {
		float lo = s->bounds_min.x, hi = s->bounds_max.x;
		if (k == 1) {
			lo = s->bounds_min.y;
			hi = s->bounds_max.y;
		} else if (k == 2) {
			lo = s->bounds_min.z;
			hi = s->bounds_max.z;
		}
		if (isfinite(lo) && isfinite(hi))
			big = lt_max(big, lt_max(fabs((double)lo), fabs((double)hi)));
	}
	for (size_t i = 0; i < s->nlights; i++) {
		const struct rd_light *l = &s->lights[i];
		/* the environment, infinitely far, goes with the suns */
		if (l->kind == RD_LIGHT_SUN || l->kind == RD_LIGHT_ENV) {
			if (t->nsuns == LT_MAX_SUNS) {
				st = rd_error_set(err, RD_ERR_INPUT, "light tree: more than %d suns",
						  LT_MAX_SUNS);
				goto fail;
			}
			t->sun_light[t->nsuns] = (uint32_t)i;
			t->sun_power[t->nsuns] = clamp_power(l->power);
			sun_power += t->sun_power[t->nsuns++];
			t->leaf_of[i] = LT_SUN;
			continue;
		}
		struct lt_prim *pr = &b.prims[t->nfinite];
		if (!prim_init(pr, l)) {
			st = rd_error_set(err, RD_ERR_INPUT,
					  "light tree: light %zu has a non-finite position", i);
			goto fail;
		}
		pr->light = (uint32_t)i;
		pr->power = clamp_power(l->power);
		finite_power += pr->power;
		for (int k = 0; k < 3; k++)
			big = lt_max(big, lt_max(fabs((double)pr->lo[k]), fabs((double)pr->hi[k])));
		t->nfinite++;
	}

	/* Grow each box by the margins (float boxes must hold the light and
	 * what float rounding makes of it) */
	for (size_t i = 0; i < t->nfinite; i++) {
		struct lt_prim *pr = &b.prims[i];
		double h2 = 0;
		for (int k = 0; k < 3; k++)
			h2 += 0.25 * ((double)pr->hi[k] - pr->lo[k]) * ((double)pr->hi[k] - pr->lo[k]);
		double m = LT_REL_MARGIN * sqrt(h2) + LT_ABS_MARGIN * big + 1e-30;
		for (int k = 0; k < 3; k++) {
			pr->lo[k] = nextafterf((float)(pr->lo[k] - m), -INFINITY);
			pr->hi[k] = nextafterf((float)(pr->hi[k] + m), INFINITY);
			pr->cen[k] = 0.5f * (pr->lo[k] + pr->hi[k]);
		}
	}

	/* The tree, depth-first */
	if (t->nfinite) {
		struct lt_agg root;
		b.t = t;
		b.rng = 0x853c49e6748fea9bULL;
		build_rec(&b, 0, t->nfinite, LT_NO_PARENT, 0, &root);
	}

	/* Shares: suns by power, the tree the rest */
	t->sun_cdf[0] = 0;
	for (size_t k = 0; k < t->nsuns; k++)
		t->sun_cdf[k + 1] = t->sun_cdf[k] + t->sun_power[k] / sun_power;
	if (t->nsuns)
		t->sun_cdf[t->nsuns] = 1;
	t->tree_share = t->nfinite ? finite_power / (finite_power + sun_power) : 0;

	rd_free(b.prims);
	*out = t;
	return RD_OK;
fail:
	rd_free(b.prims);
	rd_lighttree_destroy(t);
	return st;
}

void rd_lighttree_destroy(struct rd_lighttree *t)
{
	if (!t)
		return;
	rd_free(t->nodes);
	rd_free(t->leaf_of);
	rd_free(t);
}

/* --- the importance bound (double) --- */

struct lt_query {
	double p[3], n[3];
	int has_n;
};

static void query_init(struct lt_query *q, rd_vec3 p, rd_vec3 n)
{
	double l2 = (double)n.x * n.x + (double)n.y * n.y + (double)n.z * n.z;
	q->p[0] = p.x;
	q->p[1] = p.y;
	q->p[2] = p.z;
	q->has_n = l2 > 0 && isfinite(l2);
	q->n[0] = q->n[1] = q->n[2] = 0;
	if (q->has_n) {
		double il = 1 / sqrt(l2);
		q->n[0] = n.x * il;
		q->n[1] = n.y * il;
		q->n[2] = n.z * il;
	}
}

/* The zero tests again on the box itself, where the bounding sphere is
 * loose (flat clusters: a row of ceiling lights). v = centre - p.
 * Below the horizon: the largest dot(q - p, n) over the box is <= 0.
 * Behind the emitters, when theta_o + theta_e = alpha >= pi/2: then the
 * directions q -> p that no emitter faces form a convex cone (half-angle
 * pi - alpha about -axis), which holds the box p - box iff it holds its
 * corners. Both with the slack, in the direction of keeping the node. */
static int behind_box(const struct lt_node *nd, const struct lt_query *q, const double v[3])
{
	double h[3], l1 = 0;
	for (int k = 0; k < 3; k++) {
		h[k] = 0.5 * ((double)nd->hi[k] - nd->lo[k]);
		l1 += fabs(v[k]) + h[k];
	}
	if (q->has_n) {
		double m = 0;
		for (int k = 0; k < 3; k++)
			m += v[k] * q->n[k] + h[k] * fabs(q->n[k]);
		if (m < -LT_COS_SLACK * l1)
			return 1;
	}
	double cb = -(double)nd->cos_oe + LT_COS_SLACK; /* cos(pi - alpha), loosened */
	if (!(nd->cos_oe <= 0) || cb > 1)
		return 0;
	for (int c = 0; c < 8; c++) {
		double x[3], w = 0, x2 = 0;
		for (int k = 0; k < 3; k++) {
			x[k] = q->p[k] - (double)(c >> k & 1 ? nd->hi[k] : nd->lo[k]);
			w -= x[k] * nd->axis[k];
			x2 += x[k] * x[k];
		}
		if (!(w > 0) || w * w < cb * cb * x2)
			return 0;
	}
	return 1;
}

static double node_importance(const struct lt_node *nd, const struct lt_query *q)
{
	double v[3], d2 = 0, r2 = 0;

	for (int k = 0; k < 3; k++) {
		double lo = nd->lo[k], hi = nd->hi[k], h = 0.5 * (hi - lo);
		v[k] = 0.5 * (lo + hi) - q->p[k];
		d2 += v[k] * v[k];
		r2 += h * h;
	}
	/* Inside the bounding sphere theta_u = pi: every angle test passes */
	if (!(d2 > r2))
		return behind_box(nd, q, v) ? 0 : (double)nd->power / lt_max(r2, 1e-60);

	/* Cosines and sines times d (cu = d cos theta_u, su = d sin theta_u,
	 * likewise for theta_i and theta), so that the square roots do not
	 * wait for each other; selects rather than branches, so that the two
	 * children a level compares overlap */
	double inv = 1 / d2, cu = sqrt(d2 - r2), su = sqrt(r2);
	double a = v[0] * q->n[0] + v[1] * q->n[1] + v[2] * q->n[2];
	double t = -(v[0] * nd->axis[0] + v[1] * nd->axis[1] + v[2] * nd->axis[2]);
	double sa = sqrt(lt_max(d2 - a * a, 0.0)), st = sqrt(lt_max(d2 - t * t, 0.0));
	double cos_o = nd->cos_o;

	/* cos(theta_i'): the sphere's nearest direction to n, theta_i - theta_u */
	double ci = a < cu ? (a * cu + sa * su) * inv : 1.0;
	/* cos(theta'): theta the angle from the axis to p - centre; cp, sp of
	 * theta - theta_u, ce of theta - theta_u - theta_o */
	double cp = t < cu ? (t * cu + st * su) * inv : 1.0;
	double sp = t < cu ? (st * cu - t * su) * inv : 0.0;
	double ce = cp < cos_o ? cp * cos_o + sp * nd->sin_o : 1.0;

	/* 0: the whole sphere below the horizon, or theta' >= theta_e */
	int zero = (q->has_n & (ci < -LT_COS_SLACK)) | (cp < nd->cos_oe - LT_COS_SLACK);
	ci = q->has_n ? lt_max(ci, LT_COS_SLACK) : 1.0;
	ce = lt_max(ce, LT_COS_SLACK);
	double imp = (double)nd->power * ci * ce * inv;
	return zero ? 0 : imp;
}

/* A cluster's lights (in node order) and their importances. */
struct lt_cluster {
	unsigned n; /* 0: not evaluated */
	uint32_t leaf[LT_CLUSTER];
	double w[LT_CLUSTER], sum;
};

static void cluster_eval(const struct rd_lighttree *t, uint32_t c, const struct lt_query *q,
			 struct lt_cluster *cl)
{
	cl->n = 0;
	cl->sum = 0;
	for (uint32_t j = c; j < c + 2 * t->nodes[c].count - 1; j++)
		if (t->nodes[j].up & LT_LEAF) {
			cl->leaf[cl->n] = j;
			cl->w[cl->n] = node_importance(&t->nodes[j], q);
			cl->sum += cl->w[cl->n++];
		}
}

/* Node i's weight as its parent sees it: the sum over its lights for a
 * cluster (whose lights land in *cl), else its own bound. */
static double child_importance(const struct rd_lighttree *t, uint32_t i, const struct lt_query *q,
			       struct lt_cluster *cl)
{
	cl->n = 0;
	if (t->nodes[i].count > LT_CLUSTER)
		return node_importance(&t->nodes[i], q);
	cluster_eval(t, i, q, cl);
	return cl->sum;
}

/* Probability of the left child of internal node i (not in a cluster);
 * clusters among the children are evaluated into cl[0] (left), cl[1]. */
static double left_prob(const struct rd_lighttree *t, uint32_t i, const struct lt_query *q,
			int by_power, struct lt_cluster cl[2])
{
	const struct lt_node *l = &t->nodes[i + 1], *r = &t->nodes[t->nodes[i].kid];
	cl[0].n = cl[1].n = 0;
	if (!by_power) {
		double il = child_importance(t, i + 1, q, &cl[0]);
		double ir = child_importance(t, t->nodes[i].kid, q, &cl[1]);
		double s = il + ir;
		if (s > 0 && isfinite(s))
			return il / s;
	}
	/* a dead end (both 0 where the bound above was not), or no light can
	 * reach p */
	double pl = l->power, s = pl + r->power;
	return s > 0 ? pl / s : 0.5;
}

/* The weights a light of cluster c is chosen by: the importances (from
 * *cl when already evaluated), or by power when asked or when they are all
 * 0, or uniform when the powers are too. */
static void cluster_weights(const struct rd_lighttree *t, uint32_t c, const struct lt_query *q,
			    int by_power, struct lt_cluster *cl)
{
	if (!by_power && !cl->n)
		cluster_eval(t, c, q, cl);
	if (!by_power && cl->sum > 0 && isfinite(cl->sum))
		return;
	cl->n = 0;
	cl->sum = 0;
	for (uint32_t j = c; j < c + 2 * t->nodes[c].count - 1; j++)
		if (t->nodes[j].up & LT_LEAF) {
			cl->leaf[cl->n] = j;
			cl->w[cl->n] = t->nodes[j].power;
			cl->sum += cl->w[cl->n++];
		}
	if (cl->sum > 0 && isfinite(cl->sum))
		return;
	for (unsigned k = 0; k < cl->n; k++)
		cl->w[k] = 1;
	cl->sum = cl->n;
}

/* The tree's share of the choice at q; *by_power when its importance is 0
 * everywhere and there is no sun to take its place. */
static double tree_share(const struct rd_lighttree *t, const struct lt_query *q, int *by_power)
{
	struct lt_cluster cl;
	*by_power = 0;
	if (!t->nnodes)
		return 0;
	if (child_importance(t, 0, q, &cl) > 0)
		return t->tree_share;
	if (t->nsuns)
		return 0;
	*by_power = 1;
	return 1;
}

/* Selection probabilities as floats that stay > 0 when the double is. */
static float prob_float(double x)
{
	float f = (float)x;
	return x > 0 && !(f >= FLT_MIN) ? FLT_MIN : f;
}

size_t rd_lighttree_pick(const struct rd_lighttree *t, rd_vec3 p, rd_vec3 n, float u,
			 float *pdf)
{
	struct lt_query q;
	int by_power;
	double share, uu = u >= 0 ? lt_min((double)u, LT_ONE_MINUS) : 0;
	size_t k = 0;

	if (!t->nlights) {
		*pdf = 0;
		return RD_LIGHTTREE_NONE;
	}
	query_init(&q, p, n);
	share = tree_share(t, &q, &by_power);

	/* Down the tree to a cluster, rescaling u at each level */
	if (uu < share) {
		struct lt_cluster cl[2], *chosen = &cl[0];
		double prob = share, acc = 0;
		uint32_t i = 0;
		uu = lt_min(uu / share, LT_ONE_MINUS);
		cl[0].n = 0;
		while (t->nodes[i].count > LT_CLUSTER) {
			double pl = left_prob(t, i, &q, by_power, cl);
			if (uu < pl) {
				prob *= pl;
				uu /= pl;
				i = i + 1;
				chosen = &cl[0];
			} else {
				prob *= 1 - pl;
				uu = (uu - pl) / (1 - pl);
				i = t->nodes[i].kid;
				chosen = &cl[1];
			}
			uu = lt_min(uu, LT_ONE_MINUS);
		}
		/* and a light of the cluster by weight (the last one of weight
		 * > 0 if rounding runs past the end) */
		cluster_weights(t, i, &q, by_power, chosen);
		unsigned pick = 0;
		for (unsigned j = 0; j < chosen->n; j++) {
			if (!(chosen->w[j] > 0))
				continue;
			pick = j;
			acc += chosen->w[j];
			if (uu * chosen->sum < acc)
				break;
		}
		*pdf = prob_float(prob * (chosen->w[pick] / chosen->sum));
		return t->nodes[chosen->leaf[pick]].kid;
	}

	/* A sun, by power */
	uu = (uu - share) / (1 - share);
	while (k + 1 < t->nsuns && !(t->sun_cdf[k + 1] > uu))
		k++;
	*pdf = prob_float((1 - share) * (t->sun_cdf[k + 1] - t->sun_cdf[k]));
	return t->sun_light[k];
}

float rd_lighttree_pdf(const struct rd_lighttree *t, rd_vec3 p, rd_vec3 n, size_t light)
{
	struct lt_query q;
	struct lt_cluster cl[2];
	int by_power;
	double share, prob;
	uint32_t i, c;

	if (light >= t->nlights)
		return 0;
	query_init(&q, p, n);
	share = tree_share(t, &q, &by_power);
	i = t->leaf_of[light];
	if (i == LT_SUN) {
		for (size_t k = 0; k < t->nsuns; k++)
			if (t->sun_light[k] == light)
				return prob_float((1 - share) * (t->sun_cdf[k + 1] - t->sun_cdf[k]));
		return 0;
	}
	if (!(share > 0))
		return 0;

	/* Its cluster: the highest ancestor of at most LT_CLUSTER lights */
	c = i;
	while (c != 0) {
		uint32_t up = t->nodes[c].up & ~LT_LEAF;
		if (t->nodes[up].count > LT_CLUSTER)
			break;
		c = up;
	}
	cl[0].n = 0;
	cluster_weights(t, c, &q, by_power, &cl[0]);
	prob = 0;
	for (unsigned j = 0; j < cl[0].n; j++)
		if (cl[0].leaf[j] == i)
			prob = share * (cl[0].w[j] / cl[0].sum);

	/* Up from the cluster: the same child probabilities pick computes */
	while (c != 0) {
		uint32_t up = t->nodes[c].up & ~LT_LEAF;
		double pl = left_prob(t, up, &q, by_power, cl);
		prob *= c == up + 1 ? pl : 1 - pl;
		c = up;
	}
	return prob_float(prob);
}

double rd_lighttree_light_importance(const struct rd_lighttree *t, rd_vec3 p, rd_vec3 n,
				     size_t light)
{
	struct lt_query q;

	if (light >= t->nlights)
		return 0;
	if (t->leaf_of[light] == LT_SUN) {
		for (size_t k = 0; k < t->nsuns; k++)
			if (t->sun_light[k] == light)
				return t->sun_power[k];
		return 0;
	}
	query_init(&q, p, n);
	return node_importance(&t->nodes[t->leaf_of[light]], &q);
}

void rd_lighttree_info(const struct rd_lighttree *t, struct rd_lighttree_info *out)
{
	out->nodes = t->nnodes;
	out->nfinite = t->nfinite;
	out->nsuns = t->nsuns;
	out->depth = t->depth;
	out->sun_share = t->nlights ? 1 - t->tree_share : 0;
}
