/* Unit tests for the four-lane fast path of render/sphrect.c
 * (rd_sphrect_fast_sample4, rd_sphrect_fast_solid_angle4): every lane,
 * byte for byte, against the scalar rd_sphrect_fast_sample and
 * rd_sphrect_fast_solid_angle on the same inputs, over random lanes of
 * every kind of light and point, the scalar tests' edge cases, mixed
 * frames and inactive lanes; and render/light.c's batch,
 * rd_light_sample8, lane by lane against rd_light_sample on scenes
 * of rectangles (one- and two-sided, stale frames) and other lights,
 * picked by power and by a light tree. */
#include <float.h>
#include <stdint.h>

#include "core/cpu.h"
#include "core/rng.h"
#include "core/time.h"
#include "render/light.h"
#include "render/lighttree.h"
#include "render/sample.h"
#include "render/sphrect.h"
#include "scene/scene.h"
#include "../test.h"

#define ONE_MINUS_ULP 0x1.fffffep-1f

/* What a lane must not have written: a float that no lane computes (a NaN
 * with a payload) */
#define UNTOUCHED 0x7fa5a5a5u

/* One lane's query */
struct q1 {
	const struct rd_light_frame *f;
	rd_vec3 o, corner;
	float u, v;
};

/* Mismatches and what the lanes did, over a test */
struct tally {
	long lanes, ok, bad, bad_untouched;
	int printed;
};

static float uni(struct rd_pcg32 *r, float lo, float hi)
{
	return lo + (hi - lo) * rd_pcg32_unit(r);
}

/* +-1e-38 .. 1e38, log-uniform in magnitude */
static float garbage(struct rd_pcg32 *r)
{
	float m = uni(r, -1, 1);

	return m * powf(10.0f, uni(r, -38, 38));
}

static uint32_t bits_of(float x)
{
	uint32_t b;

	memcpy(&b, &x, sizeof(b));
	return b;
}

static float float_of(uint32_t b)
{
	float x;

	memcpy(&x, &b, sizeof(x));
	return x;
}

static void report(struct tally *t, const char *what, int l, const struct q1 *q,
		   float got, float want)
{
	t->bad++;
	if (t->printed++ >= 5)
		return;
	printf("  lane %d %s: 0x%08x (%.9g), scalar 0x%08x (%.9g); o (%a %a %a) "
	       "corner (%a %a %a) u %a v %a\n",
	       l, what, bits_of(got), got, bits_of(want), want, q->o.x, q->o.y,
	       q->o.z, q->corner.x, q->corner.y, q->corner.z, q->u, q->v);
}

/* Runs the lanes of q in `lanes` through both four-lane functions and
 * each active lane through the scalar ones: the same return bits and
 * output bytes, nothing written in the other lanes. Inactive lanes get a
 * NULL frame and NaN inputs: the four-lane code must not read them. */
static void check4(struct tally *t, const struct q1 q[4], unsigned lanes)
{
	struct rd_sphrect_lanes in;
	float s[4], tt[4], sa[4], sa2[4];
	unsigned got, got2;
	int l;

	for (l = 0; l < 4; l++) {
		int on = (lanes >> l) & 1u;

		in.f[l] = on ? q[l].f : NULL;
		in.ox[l] = on ? q[l].o.x : NAN;
		in.oy[l] = on ? q[l].o.y : -INFINITY;
		in.oz[l] = on ? q[l].o.z : NAN;
		in.cx[l] = on ? q[l].corner.x : 1e-40f;
		in.cy[l] = on ? q[l].corner.y : NAN;
		in.cz[l] = on ? q[l].corner.z : INFINITY;
		in.u[l] = on ? q[l].u : NAN;
		in.v[l] = on ? q[l].v : NAN;
		s[l] = tt[l] = sa[l] = sa2[l] = float_of(UNTOUCHED);
	}
	/* bits past the fourth are not lanes */
	got = rd_sphrect_fast_sample4(&in, lanes | 0xf0u, s, tt, sa);
	got2 = rd_sphrect_fast_solid_angle4(&in, lanes | 0x30u, sa2);
	for (l = 0; l < 4; l++) {
		float s1 = float_of(UNTOUCHED), t1 = s1, sa1 = s1, sa3;
		int ok;

		if (!((lanes >> l) & 1u)) {
			if (bits_of(s[l]) != UNTOUCHED ||
			    bits_of(tt[l]) != UNTOUCHED ||
			    bits_of(sa[l]) != UNTOUCHED ||
			    bits_of(sa2[l]) != UNTOUCHED || ((got >> l) & 1u) ||
			    ((got2 >> l) & 1u))
				t->bad_untouched++;
			continue;
		}
		t->lanes++;
		ok = rd_sphrect_fast_sample(q[l].f, q[l].o, q[l].corner, q[l].u,
					    q[l].v, &s1, &t1, &sa1);
		sa3 = rd_sphrect_fast_solid_angle(q[l].f, q[l].o, q[l].corner);
		t->ok += ok;
		if ((int)((got >> l) & 1u) != ok)
			report(t, "return", l, &q[l], (float)((got >> l) & 1u),
			       (float)ok);
		if (bits_of(s[l]) != bits_of(s1))
			report(t, "s", l, &q[l], s[l], s1);
		if (bits_of(tt[l]) != bits_of(t1))
			report(t, "t", l, &q[l], tt[l], t1);
		if (bits_of(sa[l]) != bits_of(sa1))
			report(t, "solid angle", l, &q[l], sa[l], sa1);
		if (bits_of(sa2[l]) != bits_of(sa3))
			report(t, "solid_angle4", l, &q[l], sa2[l], sa3);
		if ((int)((got2 >> l) & 1u) != (sa3 > 0.0f))
			report(t, "solid_angle4 return", l, &q[l],
			       (float)((got2 >> l) & 1u), sa3);
	}
	if (got >> 4 || got2 >> 4)
		t->bad_untouched++;
}

/* u and v where the sampler's clamps and guards act: the ends of [0, 1]
 * and just inside, outside it, NaN, denormal */
static const float edge_uv[] = {0.0f,	   -0.0f,    1.0f,	   ONE_MINUS_ULP,
				0x1p-24f,  1e-30f,   1e-45f,	   0.5f,
				NAN,	   -NAN,     1.5f,	   -0.25f,
				INFINITY,  -INFINITY};
#define N_EDGE_UV ((int)(sizeof(edge_uv) / sizeof(edge_uv[0])))

static float random_uv(struct rd_pcg32 *r)
{
	if (rd_pcg32_unit(r) < 0.2f)
		return edge_uv[rd_pcg32_next(r) % N_EDGE_UV];
	return rd_pcg32_unit(r);
}

/* A random light and a point, each lane its own: random or axis-aligned
 * orientation; sides 1e-3 to 1e3, now and then 1e-35 to 1e35; aspect up
 * to 1000; seen from either side from over [-2, 3]^2 of its (s, t) (or
 * exactly an edge's line) at a height of 1e-7 to 1e-2 of its size (near),
 * around the 1e-6 guard (grazing), 1e-2 to 10 (mid), up to 1e8 (far, past
 * the distance cap), or 0 (in the plane); a few skewed (frame not ok). */
struct light4 {
	struct rd_light_frame f;
	rd_vec3 corner, ex, ey, n;
};

static void random_light(struct rd_pcg32 *r, struct light4 *L)
{
	float size = powf(10.0f, uni(r, -3, 3)), k;
	float kind = rd_pcg32_unit(r);
	rd_vec3 n, tt, bb;

	if (rd_pcg32_unit(r) < 0.04f)
		size = powf(10.0f, uni(r, -35, 35));
	k = powf(1000.0f, rd_pcg32_unit(r) * rd_pcg32_unit(r));
	if (kind < 0.15f) {
		/* axis-aligned: exact frames, exact edges */
		int a = (int)(rd_pcg32_next(r) % 3u);
		n = rd_v3(a == 0, a == 1, a == 2);
		tt = rd_v3(a == 1, a == 2, a == 0);
		bb = rd_v3_cross(n, tt);
	} else {
		float phi = uni(r, 0, 6.2831853f);
		rd_vec3 t0, b0;

		n = rd_sample_uniform_sphere(rd_pcg32_unit(r),
					     rd_pcg32_unit(r));
		rd_v3_basis(n, &t0, &b0);
		tt = rd_v3_add(rd_v3_scale(t0, cosf(phi)),
			       rd_v3_scale(b0, sinf(phi)));
		bb = rd_v3_cross(n, tt);
	}
	if (rd_pcg32_unit(r) < 0.5f) {
		L->ex = rd_v3_scale(tt, size);
		L->ey = rd_v3_scale(bb, size / k);
	} else {
		L->ex = rd_v3_scale(tt, size / k);
		L->ey = rd_v3_scale(bb, size);
	}
	if (rd_pcg32_unit(r) < 0.02f) /* skewed: not a rectangle */
		L->ey = rd_v3_add(L->ey, rd_v3_scale(L->ex, 0.3f));
	L->n = n;
	L->corner = rd_v3_scale(rd_v3(uni(r, -10, 10), uni(r, -10, 10),
				      uni(r, -10, 10)),
				size);
	if (kind < 0.15f && rd_pcg32_unit(r) < 0.5f)
		L->corner = rd_v3((float)(int)uni(r, -4, 4),
				  (float)(int)uni(r, -4, 4),
				  (float)(int)uni(r, -4, 4));
	rd_scene_light_frame_init(&L->f, L->ex, L->ey);
}

static rd_vec3 random_point(struct rd_pcg32 *r, const struct light4 *L)
{
	float size = fmaxf(rd_v3_len(L->ex), rd_v3_len(L->ey));
	float s = uni(r, -2, 3), t = uni(r, -2, 3), h, w = rd_pcg32_unit(r);

	if (w < 0.3f)
		h = powf(10.0f, uni(r, -7, -2));
	else if (w < 0.4f)
		h = powf(10.0f, uni(r, -6.3f, -5.7f));
	else if (w < 0.85f)
		h = powf(10.0f, uni(r, -2, 1));
	else if (w < 0.97f)
		h = powf(10.0f, uni(r, 1, 8));
	else
		h = 0.0f;
	if (rd_pcg32_unit(r) < 0.5f)
		h = -h;
	/* on the lines of the edges, where y0 or x0 is 0 (or nearly) */
	if (rd_pcg32_unit(r) < 0.1f)
		s = (float)(rd_pcg32_next(r) & 1u);
	if (rd_pcg32_unit(r) < 0.1f)
		t = (float)(rd_pcg32_next(r) & 1u);
	return rd_v3_add(L->corner,
			 rd_v3_add(rd_v3_add(rd_v3_scale(L->ex, s),
					     rd_v3_scale(L->ey, t)),
				   rd_v3_scale(L->n, h * size)));
}

/* (a) 1.1e6 random lanes, each its own light (four to a call), all lane
 * masks */
static void test_random_lanes(void)
{
	enum { NL = 64 };
	static struct light4 lights[NL];
	struct rd_pcg32 rng;
	struct tally t = {0};
	long i;
	int l;

	rd_pcg32_seed(&rng, 41, 7);
	for (i = 0; i < 420000; i++) {
		struct q1 q[4];
		unsigned lanes = i % 4 == 0 ? 15u : 1u + rd_pcg32_next(&rng) % 15u;

		/* fresh lights now and then, each lane any of them */
		if (i % 16 == 0)
			for (l = 0; l < NL; l++)
				if (i == 0 || rd_pcg32_next(&rng) % 8u == 0)
					random_light(&rng, &lights[l]);
		for (l = 0; l < 4; l++) {
			const struct light4 *L =
			    &lights[rd_pcg32_next(&rng) % NL];

			q[l].f = &L->f;
			q[l].corner = L->corner;
			q[l].o = random_point(&rng, L);
			q[l].u = random_uv(&rng);
			q[l].v = random_uv(&rng);
		}
		check4(&t, q, lanes);
	}
	printf("  %ld lanes, %ld sampled by solid angle, %ld declined: %ld "
	       "differ from the scalar bits, %ld inactive lanes written\n",
	       t.lanes, t.ok, t.lanes - t.ok, t.bad, t.bad_untouched);
	CHECK(t.lanes >= 1000000);
	CHECK(t.ok > t.lanes / 3 && t.lanes - t.ok > t.lanes / 10);
	CHECK(t.bad == 0);
	CHECK(t.bad_untouched == 0);
}

/* (b) test_sphrect_fast.c's guards: scaled scenes, points in the plane
 * and at the distance cap, non-finite points and corners, frames that
 * are not ok, FLT_MAX lights, random garbage; each with edge u, v, four
 * cases to a call in every arrangement */
static void test_edge_cases(void)
{
	const rd_vec3 corner = {-0.5f, -0.5f, 0}, ex = {1, 0, 0}, ey = {0, 1, 0};
	const float scale[] = {1e-38f, 1e-30f, 1e-3f, 1.0f, 1e4f, 1e30f, 1e38f};
	const rd_vec3 pts[] = {
	    {0.1f, 0.2f, 0.5f},	 {2.0f, 1.5f, 0.7f},	{0.2f, 0.3f, 1e-5f},
	    {0, 0, 999.0f},	 {0, 0, 1e4f},		{3.0f, 0, 0},
	    {0.2f, 0.3f, 0},	 {-900.0f, 20.0f, 40.0f}, {0.2f, 0.3f, 1e-9f},
	    {-0.5f, 0.1f, 0.3f}, {0.5f, -0.5f, -0.3f},	{-0.5f, -0.5f, 1e-6f},
	    {0.1f, 0.2f, -0.5f}, {0, NAN, 1},		{0, 0, INFINITY},
	    {1048576.0f, 0, 1},	 {0, 0, 1048577.0f},	{-0.5f, 5.0f, 0.01f}};
	enum { NS = sizeof(scale) / sizeof(scale[0]), NP = sizeof(pts) / sizeof(pts[0]) };
	static struct rd_light_frame fs[NS + 6];
	static struct q1 cases[20000];
	struct rd_pcg32 rng;
	struct tally t = {0};
	int n = 0, i, j, k, nf;

	for (i = 0; i < NS; i++)
		rd_scene_light_frame_init(&fs[i], rd_v3_scale(ex, scale[i]),
					  rd_v3_scale(ey, scale[i]));
	/* not ok: a zero side, equal sides, skewed, NaN; then FLT_MAX */
	rd_scene_light_frame_init(&fs[NS], rd_v3(0, 0, 0), ey);
	rd_scene_light_frame_init(&fs[NS + 1], ex, ex);
	rd_scene_light_frame_init(&fs[NS + 2], ex, rd_v3(0.5f, 1.0f, 0));
	rd_scene_light_frame_init(&fs[NS + 3], ex, rd_v3(NAN, 1, 0));
	rd_scene_light_frame_init(&fs[NS + 4], rd_v3(FLT_MAX, 0, 0),
				  rd_v3(0, FLT_MAX, 0));
	rd_scene_light_frame_init(&fs[NS + 5], ex, ey);
	CHECK(!fs[NS].ok && !fs[NS + 1].ok && !fs[NS + 2].ok &&
	      !fs[NS + 3].ok && fs[NS + 4].ok);
	nf = NS + 6;
	for (i = 0; i < nf; i++) {
		float m = i < NS ? scale[i] : 1.0f;

		for (j = 0; j < NP; j++)
			for (k = 0; k < N_EDGE_UV + 2; k++) {
				struct q1 *c = &cases[n++];

				c->f = &fs[i];
				c->o = rd_v3_scale(pts[j], m);
				c->corner = rd_v3_scale(corner, m);
				c->u = k < N_EDGE_UV ? edge_uv[k] : 0.3f;
				c->v = k < N_EDGE_UV ? edge_uv[(k * 5 + 3) % N_EDGE_UV]
						     : edge_uv[k - N_EDGE_UV];
			}
	}
	/* the FLT_MAX light from far above; an infinite corner */
	for (k = 0; k < N_EDGE_UV; k++) {
		cases[n++] = (struct q1){&fs[NS + 4], rd_v3(0, 0, 1e38f),
					 rd_v3(-FLT_MAX / 2, -FLT_MAX / 2, 0),
					 edge_uv[k], 0.5f};
		cases[n++] = (struct q1){&fs[NS + 5], rd_v3(0, 0, 1),
					 rd_v3(-INFINITY, 0, 0), 0.5f,
					 edge_uv[k]};
	}
	/* every case in every lane, beside the others */
	for (i = 0; i + 3 < n * 4; i += 3) {
		struct q1 q[4] = {cases[i % n], cases[(i + 1) % n],
				  cases[(i + 2) % n], cases[(i + 3) % n]};

		check4(&t, q, 15u);
		check4(&t, q, 1u + (unsigned)i % 15u);
	}
	/* random garbage, as test_sphrect_fast.c's */
	{
		static struct rd_light_frame gf[4];

		rd_pcg32_seed(&rng, 99, 1);
		for (k = 0; k < 25000; k++) {
			struct q1 q[4];
			int l;

			for (l = 0; l < 4; l++) {
				rd_vec3 v[3], nn, tt, bb;
				int a;

				for (a = 0; a < 3; a++) {
					float x = garbage(&rng), y = garbage(&rng);

					v[a] = rd_v3(x, y, garbage(&rng));
				}
				nn = rd_v3_norm(v[2]);
				rd_v3_basis(nn, &tt, &bb);
				rd_scene_light_frame_init(
				    &gf[l],
				    rd_v3_scale(tt, powf(10.0f, uni(&rng, -38, 38))),
				    rd_v3_scale(bb, powf(10.0f, uni(&rng, -38, 38))));
				q[l] = (struct q1){&gf[l], v[0], v[1],
						   rd_pcg32_unit(&rng),
						   rd_pcg32_unit(&rng)};
			}
			check4(&t, q, 15u);
		}
	}
	printf("  %d cases, %ld lanes (%ld sampled): %ld differ from the "
	       "scalar bits, %ld inactive lanes written\n",
	       n, t.lanes, t.ok, t.bad, t.bad_untouched);
	CHECK(t.ok > 1000 && t.lanes - t.ok > 1000);
	CHECK(t.bad == 0);
	CHECK(t.bad_untouched == 0);
}

/* (c) Lanes of different lights in one call, and lanes not asked: a lane
 * gives the same bits whatever its neighbours are and whether they are
 * asked (their frames NULL, their inputs NaN), for all 16 masks; lanes
 * that fail keep s = u, t = v bit for bit (NaN payloads included). */
static void test_mixed_lanes(void)
{
	struct rd_pcg32 rng;
	struct light4 L[4];
	struct tally t = {0};
	long same = 0, n = 0, kept = 0, failed = 0;
	int i, l;
	unsigned m;

	rd_pcg32_seed(&rng, 5, 11);
	for (i = 0; i < 4000; i++) {
		struct q1 q[4];
		struct rd_sphrect_lanes in;
		float s[4], tt[4], sa[4];

		for (l = 0; l < 4; l++) {
			random_light(&rng, &L[l]);
			q[l] = (struct q1){&L[l].f, random_point(&rng, &L[l]),
					   L[l].corner, random_uv(&rng),
					   random_uv(&rng)};
			if (i % 7 == 0)
				q[l].u = float_of(0x7fc12345u + (unsigned)l);
		}
		for (m = 1; m < 16; m++)
			check4(&t, q, m);
		/* one lane alone and with all four: the same bytes */
		for (l = 0; l < 4; l++) {
			in.f[l] = q[l].f;
			in.ox[l] = q[l].o.x, in.oy[l] = q[l].o.y, in.oz[l] = q[l].o.z;
			in.cx[l] = q[l].corner.x, in.cy[l] = q[l].corner.y;
			in.cz[l] = q[l].corner.z;
			in.u[l] = q[l].u, in.v[l] = q[l].v;
		}
		unsigned all = rd_sphrect_fast_sample4(&in, 15u, s, tt, sa);
		for (l = 0; l < 4; l++) {
			float s1[4], t1[4], sa1[4];
			unsigned one = rd_sphrect_fast_sample4(&in, 1u << l, s1, t1, sa1);

			n++;
			if (((one ^ all) & (1u << l)) == 0 && one >> l <= 1 &&
			    bits_of(s1[l]) == bits_of(s[l]) &&
			    bits_of(t1[l]) == bits_of(tt[l]) &&
			    bits_of(sa1[l]) == bits_of(sa[l]))
				same++;
			if (!((all >> l) & 1u)) {
				failed++;
				kept += bits_of(s[l]) == bits_of(q[l].u) &&
					bits_of(tt[l]) == bits_of(q[l].v) &&
					bits_of(sa[l]) == 0u;
			}
		}
	}
	printf("  %ld lanes under all 15 masks: %ld differ, %ld inactive "
	       "written; alone vs beside others %ld of %ld the same; %ld of "
	       "%ld declined lanes keep u, v's bits\n",
	       t.lanes, t.bad, t.bad_untouched, same, n, kept, failed);
	CHECK(t.bad == 0 && t.bad_untouched == 0);
	CHECK(same == n);
	CHECK(failed > 100 && kept == failed);
}

/* --- render/light.c: rd_light_sample8 --- */

/* Rectangles one-sided (facing -y), two-sided (x = 1) and tiny, a
 * triangle, a point, a sphere and a spot, picked by power */
static const char mixed_json[] =
    "{\"camera\":{\"origin\":[0,0,-3],\"target\":[0,0,0],\"vfov_deg\":40},"
    "\"materials\":{\"w\":{\"type\":\"lambert\"}},"
    "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,-5,0],[1,-5,0],[0,-5,"
    "1]]]}],"
    "\"lights\":[{\"type\":\"quad\",\"radiance\":[4,4,4],"
    "\"quad\":[[-0.6,1,-0.25],[-0.1,1,-0.25],[-0.1,1,0.25],[-0.6,1,0.25]]},"
    "{\"type\":\"quad\",\"radiance\":[1,2,3],\"two_sided\":true,"
    "\"quad\":[[1,-1,-1],[1,1,-1],[1,1,1],[1,-1,1]]},"
    "{\"type\":\"quad\",\"radiance\":[3000,3000,3000],"
    "\"quad\":[[-0.01,0,0.5],[0.01,0,0.5],[0.01,0.01,0.5],[-0.01,0.01,0.5]]},"
    "{\"type\":\"triangle\",\"radiance\":[2,2,2],\"two_sided\":true,"
    "\"triangle\":[[0.1,1,-0.25],[0.6,1,-0.25],[0.1,1,0.25]]},"
    "{\"type\":\"point\",\"position\":[0,0.5,0],\"intensity_cd\":1},"
    "{\"type\":\"sphere\",\"position\":[-1,0,0],\"radius\":0.1,"
    "\"radiance_nits\":3},"
    "{\"type\":\"spot\",\"position\":[0,-1,0],\"direction\":[0,1,0],"
    "\"intensity_cd\":2}]}";

/* 60 rectangles of random orientation, size (0.2 to 1) and sidedness
 * over [-6, 6]^3, 10 triangles, 4 dim points: a light tree's scene. The
 * tree picks a point's nearest light far less often than power over
 * distance would (its upper nodes' bounds hold the point), so fewer
 * lanes reach the solid-angle sampler than by power. */
static struct rd_scene *many_lights_scene(void)
{
	static char buf[64 * 1024];
	struct rd_scene *sc = NULL;
	struct rd_error err;
	struct rd_pcg32 r;
	size_t n = 0;
	int i;

	rd_pcg32_seed(&r, 8, 8);
	n += (size_t)snprintf(buf + n, sizeof(buf) - n,
			      "{\"camera\":{\"origin\":[0,0,-9],\"target\":[0,0,"
			      "0],\"vfov_deg\":40},\"materials\":{\"w\":{\"type\":"
			      "\"lambert\"}},\"shapes\":[{\"material\":\"w\","
			      "\"triangles\":[[[0,-5,0],[1,-5,0],[0,-5,1]]]}],"
			      "\"lights\":[");
	for (i = 0; i < 74; i++) {
		rd_vec3 c = rd_v3(uni(&r, -6, 6), uni(&r, -6, 6), uni(&r, -6, 6));
		rd_vec3 nn, t, b, e1, e2, v[4];
		float a = powf(10.0f, uni(&r, -0.7f, 0)), k = uni(&r, 1, 3);
		int j, ts = rd_pcg32_next(&r) % 3u == 0;

		if (i % 4 == 0) {
			int ax = (int)(rd_pcg32_next(&r) % 3u);
			nn = rd_v3(ax == 0, ax == 1, ax == 2);
		} else {
			nn = rd_sample_uniform_sphere(rd_pcg32_unit(&r),
						      rd_pcg32_unit(&r));
		}
		rd_v3_basis(nn, &t, &b);
		e1 = rd_v3_scale(t, a);
		e2 = rd_v3_scale(b, a / k);
		v[0] = c, v[1] = rd_v3_add(c, e1);
		v[2] = rd_v3_add(v[1], e2), v[3] = rd_v3_add(c, e2);
		if (i < 60) {
			n += (size_t)snprintf(buf + n, sizeof(buf) - n,
					      "%s{\"type\":\"quad\",\"radiance\":[%g,9,9],"
					      "\"two_sided\":%s,\"quad\":[",
					      i ? "," : "", 10.0 + 10 * (i % 7), ts ? "true" : "false");
			for (j = 0; j < 4; j++)
				n += (size_t)snprintf(buf + n, sizeof(buf) - n,
						      "%s[%.9g,%.9g,%.9g]", j ? "," : "",
						      v[j].x, v[j].y, v[j].z);
			n += (size_t)snprintf(buf + n, sizeof(buf) - n, "]}");
		} else if (i < 70) {
			n += (size_t)snprintf(buf + n, sizeof(buf) - n,
					      ",{\"type\":\"triangle\",\"radiance\":[2,2,2],"
					      "\"triangle\":[[%.9g,%.9g,%.9g],[%.9g,%.9g,%.9g],"
					      "[%.9g,%.9g,%.9g]]}",
					      v[0].x, v[0].y, v[0].z, v[1].x, v[1].y, v[1].z,
					      v[3].x, v[3].y, v[3].z);
		} else {
			n += (size_t)snprintf(buf + n, sizeof(buf) - n,
					      ",{\"type\":\"point\",\"position\":[%.9g,%.9g,"
					      "%.9g],\"intensity_cd\":0.01}",
					      c.x, c.y, c.z);
		}
	}
	n += (size_t)snprintf(buf + n, sizeof(buf) - n, "]}");
	if (n >= sizeof(buf) ||
	    rd_scene_parse_json(buf, n, "many.json", &sc, &err)) {
		printf("  many lights: %s\n", n >= sizeof(buf) ? "too long" : err.msg);
		return NULL;
	}
	return sc;
}

/* light.c's by_solid_angle, for counting the lanes that take the
 * four-lane sampler */
static int takes_sphrect(const struct rd_light *l, rd_vec3 p)
{
	rd_vec3 d = rd_v3_sub(l->c, p);
	float d2 = rd_v3_dot(d, d);

	return l->kind == RD_LIGHT_RECT &&
	       (l->two_sided || rd_v3_dot(rd_v3_sub(p, l->p), l->n) > 0) &&
	       l->area * fabsf(rd_v3_dot(d, l->n)) > 0.1f * d2 * sqrtf(d2);
}

struct lanes_tally {
	long lanes, ok, sphrect;
	long bad, bad_ret, bad_inactive; /* samples, returns, lanes not asked */
	int printed;
};

/* Whether lane l of rd_light_sample8's out holds sample a (ok) or zeros */
static int lane8_is(const struct rd_light_lanes *o, int l, int ok, const struct rd_light_sample *a)
{
	struct rd_light_sample z;
	memset(&z, 0, sizeof(z));
	if (!ok)
		a = &z;
	float got[13] = {o->point[0][l], o->point[1][l], o->point[2][l], o->wi[0][l], o->wi[1][l],
			 o->wi[2][l], o->dist[l], o->radiance[0][l], o->radiance[1][l],
			 o->radiance[2][l], o->pdf[l]};
	float want[13] = {a->point.x, a->point.y, a->point.z, a->wi.x, a->wi.y, a->wi.z, a->dist,
			  a->radiance.x, a->radiance.y, a->radiance.z, a->pdf};
	memcpy(&got[11], &o->delta[l], sizeof(float));
	memcpy(&want[11], &a->delta, sizeof(float));
	got[12] = want[12] = 0;
	return memcmp(got, want, sizeof(got)) == 0;
}

/* Batches of up to eight points around the scene's lights (1e-2 to 5 of
 * a side away, either side; a tenth anywhere in [-5, 5]^3), u1 and u2 at
 * times 0, 1 - ulp, 1 or NaN, random masks: each lane's return and
 * sample bytes those of rd_light_sample (its fields where it returns 1,
 * else zeros), and the lanes not asked zero and not returned, with out
 * filled with a pattern first. */
static void lanes_vs_scalar(struct lanes_tally *t, const struct rd_scene *sc,
			    const struct rd_lighttree *tree, int batches,
			    unsigned seed)
{
	static const float eu[] = {0.0f, ONE_MINUS_ULP, 1.0f, NAN, 0.5f};
	struct rd_pcg32 r;
	int b, l;

	rd_pcg32_seed(&r, seed, 3);
	for (b = 0; b < batches; b++) {
		float px[8], py[8], pz[8], up[8], u1[8], u2[8];
		struct rd_light_sample ref[8];
		unsigned lanes = b % 3 ? 0xffu : 1u + rd_pcg32_next(&r) % 255u;
		int fill = b % 2 ? 0x5a : 0;

		for (l = 0; l < 8; l++) {
			const struct rd_light *L =
			    &sc->lights[rd_pcg32_next(&r) % sc->nlights];
			float side = L->kind == RD_LIGHT_RECT || L->kind == RD_LIGHT_TRIANGLE
					 ? sqrtf(L->area) : 0.5f;
			rd_vec3 c = L->kind == RD_LIGHT_RECT || L->kind == RD_LIGHT_TRIANGLE
					? L->c : L->p;
			rd_vec3 dir = rd_sample_uniform_sphere(rd_pcg32_unit(&r),
							       rd_pcg32_unit(&r));
			rd_vec3 p = rd_v3_add(
			    c, rd_v3_scale(dir, side * powf(10.0f, uni(&r, -2, 0.7f))));

			if (rd_pcg32_unit(&r) < 0.1f)
				p = rd_v3(uni(&r, -5, 5), uni(&r, -5, 5), uni(&r, -5, 5));
			px[l] = p.x, py[l] = p.y, pz[l] = p.z;
			up[l] = rd_pcg32_unit(&r);
			u1[l] = rd_pcg32_unit(&r) < 0.1f ? eu[rd_pcg32_next(&r) % 5u]
							 : rd_pcg32_unit(&r);
			u2[l] = rd_pcg32_unit(&r) < 0.1f ? eu[rd_pcg32_next(&r) % 5u]
							 : rd_pcg32_unit(&r);
		}
		memset(ref, fill, sizeof(ref));
		struct rd_light_lanes o8;
		memset(&o8, fill, sizeof(o8));
		unsigned got8 = rd_light_sample8(sc, tree, px, py, pz, NULL, NULL, NULL, 0, up, u1,
						 u2, lanes, &o8);
		for (l = 0; l < 8; l++) {
			rd_vec3 p = rd_v3(px[l], py[l], pz[l]);
			int ok;

			if (!((lanes >> l) & 1u)) {
				if (((got8 >> l) & 1u) || !lane8_is(&o8, l, 0, NULL))
					t->bad_inactive++;
				continue;
			}
			t->lanes++;
			ok = rd_light_sample(sc, tree, p, up[l], u1[l], u2[l], &ref[l]);
			t->ok += ok;
			/* the light it picked, for the count */
			{
				float pp;
				size_t i = tree ? rd_lighttree_pick(tree, p, rd_v3(0, 0, 0),
								    up[l], &pp)
						: rd_scene_pick_light(sc, up[l], &pp);

				if (i < sc->nlights && pp > 0 &&
				    takes_sphrect(&sc->lights[i], p))
					t->sphrect++;
			}
			if ((int)((got8 >> l) & 1u) != ok)
				t->bad_ret++;
			if (!lane8_is(&o8, l, ok, &ref[l])) {
				t->bad++;
				if (t->printed++ < 5)
					printf("  lane %d at (%a %a %a) u %a %a %a: pdf "
					       "%a vs %a, point (%a %a %a) vs (%a %a "
					       "%a)\n",
					       l, px[l], py[l], pz[l], up[l], u1[l], u2[l],
					       o8.pdf[l], ref[l].pdf, o8.point[0][l],
					       o8.point[1][l], o8.point[2][l], ref[l].point.x,
					       ref[l].point.y, ref[l].point.z);
			}
		}
		if (got8 >> 8)
			t->bad_inactive++;
	}
}

static void print_lanes(const char *what, const struct lanes_tally *t)
{
	printf("  %s: %ld lanes, %ld sampled, %ld by the solid-angle "
	       "rectangle sampler: %ld differ from rd_light_sample's bytes, "
	       "%ld returns, %ld lanes not asked not zero\n",
	       what, t->lanes, t->ok, t->sphrect, t->bad, t->bad_ret, t->bad_inactive);
}

/* The lanes against rd_light_sample by power on the mixed scene, then
 * with its rectangles' frames stale: one zeroed, one whose e1 and e2
 * an edit scaled (a smaller light) without refilling the frame */
static void test_light_lanes(void)
{
	struct rd_scene *sc;
	struct rd_error err;
	struct lanes_tally t = {0}, ts = {0};

	if (rd_scene_parse_json(mixed_json, sizeof(mixed_json) - 1, "mixed.json",
				&sc, &err)) {
		printf("  %s\n", err.msg);
		CHECK(0);
		return;
	}
	CHECK(sc->nlights == 7 && sc->lights[0].kind == RD_LIGHT_RECT &&
	      sc->lights[1].kind == RD_LIGHT_RECT && sc->lights[1].two_sided &&
	      sc->lights[2].kind == RD_LIGHT_RECT);
	lanes_vs_scalar(&t, sc, NULL, 40000, 1);
	print_lanes("by power", &t);
	CHECK(t.lanes > 200000 && t.sphrect > t.lanes / 5 && t.ok > t.lanes / 2 &&
	      t.lanes - t.ok > 1000);
	CHECK(t.bad == 0 && t.bad_ret == 0 && t.bad_inactive == 0);

	memset(&sc->lights[0].frame, 0, sizeof(sc->lights[0].frame));
	{
		struct rd_light *l = &sc->lights[1];

		l->e1 = rd_v3_scale(l->e1, 0.75f);
		l->e2 = rd_v3_scale(l->e2, 0.5f);
		l->area *= 0.375f;
		l->c = rd_v3_add(l->p, rd_v3_scale(rd_v3_add(l->e1, l->e2), 0.5f));
	}
	lanes_vs_scalar(&ts, sc, NULL, 40000, 2);
	print_lanes("stale frames", &ts);
	CHECK(ts.sphrect > ts.lanes / 5);
	CHECK(ts.bad == 0 && ts.bad_ret == 0 && ts.bad_inactive == 0);
	rd_scene_destroy(sc);
}

/* One rectangle (the renderer's one-light case: every lane picks it, by
 * power, whatever u_pick), near enough for the solid-angle sampler and
 * far enough for area sampling, then with its frame stale */
static void test_light_lanes_one(void)
{
	static const char one_json[] =
	    "{\"camera\":{\"origin\":[0,0,-3],\"target\":[0,0,0],\"vfov_deg\":40},"
	    "\"materials\":{\"w\":{\"type\":\"lambert\"}},"
	    "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,-5,0],[1,-5,0],[0,-5,1]]]}],"
	    "\"lights\":[{\"type\":\"quad\",\"radiance\":[4,5,6],"
	    "\"quad\":[[-0.6,1,-0.25],[-0.1,1,-0.25],[-0.1,1,0.25],[-0.6,1,0.25]]}]}";
	struct rd_scene *sc;
	struct rd_error err;
	struct lanes_tally t = {0}, ts = {0};

	if (rd_scene_parse_json(one_json, sizeof(one_json) - 1, "one.json", &sc, &err)) {
		printf("  %s\n", err.msg);
		CHECK(0);
		return;
	}
	CHECK(sc->nlights == 1 && sc->lights[0].kind == RD_LIGHT_RECT);
	lanes_vs_scalar(&t, sc, NULL, 20000, 5);
	print_lanes("one rectangle", &t);
	CHECK(t.sphrect > t.lanes / 5 && t.ok - t.sphrect > t.lanes / 10);
	CHECK(t.bad == 0 && t.bad_ret == 0 && t.bad_inactive == 0);
	memset(&sc->lights[0].frame, 0, sizeof(sc->lights[0].frame));
	lanes_vs_scalar(&ts, sc, NULL, 20000, 6);
	print_lanes("one rectangle, stale frame", &ts);
	CHECK(ts.bad == 0 && ts.bad_ret == 0 && ts.bad_inactive == 0);
	rd_scene_destroy(sc);
}

/* The same by a light tree over 74 lights, fresh, then with a third of
 * the rectangles stale (scaled) and a third zeroed */
static void test_light_lanes_tree(void)
{
	struct rd_scene *sc = many_lights_scene();
	struct rd_lighttree *tree = NULL;
	struct rd_error err;
	struct lanes_tally t = {0}, ts = {0};
	size_t i, nrect = 0;

	CHECK(sc != NULL);
	if (!sc)
		return;
	CHECK(rd_lighttree_build(&tree, sc, &err) == RD_OK && tree);
	for (i = 0; i < sc->nlights; i++)
		nrect += sc->lights[i].kind == RD_LIGHT_RECT && sc->lights[i].frame.ok;
	CHECK(sc->nlights == 74 && nrect == 60);
	lanes_vs_scalar(&t, sc, tree, 30000, 3);
	print_lanes("light tree", &t);
	CHECK(t.sphrect > 5000 && t.ok > t.lanes / 3);
	CHECK(t.bad == 0 && t.bad_ret == 0 && t.bad_inactive == 0);
	for (i = 0; i < sc->nlights; i++) {
		struct rd_light *l = &sc->lights[i];

		if (l->kind != RD_LIGHT_RECT)
			continue;
		if (i % 3 == 0) {
			l->e1 = rd_v3_scale(l->e1, 0.875f);
			l->area *= 0.875f;
			l->c = rd_v3_add(l->p, rd_v3_scale(rd_v3_add(l->e1, l->e2), 0.5f));
		} else if (i % 3 == 1) {
			memset(&l->frame, 0, sizeof(l->frame));
		}
	}
	lanes_vs_scalar(&ts, sc, tree, 30000, 4);
	print_lanes("light tree, stale frames", &ts);
	CHECK(ts.sphrect > 5000);
	CHECK(ts.bad == 0 && ts.bad_ret == 0 && ts.bad_inactive == 0);
	rd_lighttree_destroy(tree);
	rd_scene_destroy(sc);
}

/* Scalar vs four lanes: ns per lane (printed, never asserted) */
static void bench(void)
{
	enum { NQ = 4096, REP = 60 };
	static struct q1 q[NQ];
	static struct light4 L[16];
	struct rd_pcg32 rng;
	float s, t, sa, s4[4], t4[4], sa4[4], sink = 0;
	double t0, t1, t2;
	int i, r;

	rd_pcg32_seed(&rng, 77, 1);
	for (i = 0; i < 16; i++) {
		do
			random_light(&rng, &L[i]);
		while (!L[i].f.ok);
	}
	/* the light sampler's regime: lights of more than ~0.1 sr */
	for (i = 0; i < NQ;) {
		const struct light4 *l = &L[i % 16];
		rd_vec3 o = random_point(&rng, l);

		if (!(rd_sphrect_fast_solid_angle(&l->f, o, l->corner) > 0.1f))
			continue;
		q[i++] = (struct q1){&l->f, o, l->corner, rd_pcg32_unit(&rng),
				     rd_pcg32_unit(&rng)};
	}
	t0 = rd_time_now();
	for (r = 0; r < REP; r++)
		for (i = 0; i < NQ; i++) {
			rd_sphrect_fast_sample(q[i].f, q[i].o, q[i].corner, q[i].u,
					       q[i].v, &s, &t, &sa);
			sink += s;
		}
	t1 = rd_time_now();
	for (r = 0; r < REP; r++)
		for (i = 0; i < NQ; i += 4) {
			struct rd_sphrect_lanes in;
			int l;

			for (l = 0; l < 4; l++) {
				const struct q1 *c = &q[i + l];

				in.f[l] = c->f;
				in.ox[l] = c->o.x, in.oy[l] = c->o.y, in.oz[l] = c->o.z;
				in.cx[l] = c->corner.x, in.cy[l] = c->corner.y;
				in.cz[l] = c->corner.z;
				in.u[l] = c->u, in.v[l] = c->v;
			}
			rd_sphrect_fast_sample4(&in, 15u, s4, t4, sa4);
			sink += s4[0];
		}
	t2 = rd_time_now();
	printf("  %d samples of >= 0.1 sr: scalar %.1f ns, four lanes %.1f ns "
	       "a sample (AVX2 %s; timing only, not checked) %s\n",
	       NQ * REP, 1e9 * (t1 - t0) / (NQ * REP),
	       1e9 * (t2 - t1) / (NQ * REP), rd_cpu_has_avx2() ? "yes" : "no",
	       sink == 12345.0f ? "!" : "");
}

int main(void)
{
	if (!rd_cpu_has_avx2())
		printf("  no AVX2 here: the four-lane functions run the scalar "
		       "code\n");
	RUN(test_random_lanes);
	RUN(test_edge_cases);
	RUN(test_mixed_lanes);
	RUN(test_light_lanes);
	RUN(test_light_lanes_one);
	RUN(test_light_lanes_tree);
	bench();
	TEST_MAIN_END();
}
