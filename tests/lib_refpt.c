/* The reference path tracer (see lib_refpt.h). */
#include "lib_refpt.h"

#include <embree3/rtcore.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <xmmintrin.h>
#include <pmmintrin.h>

#include "core/rng.h"
#include "core/vec.h"
#include "scene/accel.h"
#include "scene/scene.h"

#define PI 3.14159265358979323846

static int intersect(RTCScene sc, rd_vec3 o, rd_vec3 d, float *t, unsigned *prim)
{
	struct RTCIntersectContext ctx;
	struct RTCRayHit rh;
	rtcInitIntersectContext(&ctx);
	memset(&rh, 0, sizeof(rh));
	rh.ray.org_x = o.x; rh.ray.org_y = o.y; rh.ray.org_z = o.z;
	rh.ray.dir_x = d.x; rh.ray.dir_y = d.y; rh.ray.dir_z = d.z;
	rh.ray.tnear = 0;
	rh.ray.tfar = INFINITY;
	rh.ray.mask = 0xffffffffu;
	rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
	rtcIntersect1(sc, &ctx, &rh);
	if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
		return 0;
	*t = rh.ray.tfar;
	*prim = rh.hit.primID;
	return 1;
}

static int occluded(RTCScene sc, rd_vec3 o, rd_vec3 d, float tfar)
{
	struct RTCIntersectContext ctx;
	struct RTCRay r;
	rtcInitIntersectContext(&ctx);
	memset(&r, 0, sizeof(r));
	r.org_x = o.x; r.org_y = o.y; r.org_z = o.z;
	r.dir_x = d.x; r.dir_y = d.y; r.dir_z = d.z;
	r.tnear = 0;
	r.tfar = tfar;
	r.mask = 0xffffffffu;
	rtcOccluded1(sc, &ctx, &r);
	return r.tfar == -INFINITY;
}

static float rnd(struct rd_pcg32 *g) { return rd_pcg32_unit(g); }

/* Radiance along a camera ray. */
static rd_vec3 radiance(const struct rd_scene *s, RTCScene sc, rd_vec3 o, rd_vec3 d,
			int max_bounces, struct rd_pcg32 *g)
{
	rd_vec3 L = rd_v3(0, 0, 0), beta = rd_v3(1, 1, 1);
	for (int depth = 0;; depth++) {
		float t;
		unsigned prim;
		if (!intersect(sc, o, d, &t, &prim)) {
			L = rd_v3_add(L, rd_v3_mul(beta, s->background));
			break;
		}
		const struct rd_material *m = &s->materials[s->tri_material[prim]];
		rd_vec3 p = rd_v3_add(o, rd_v3_scale(d, t)), n = s->tri_normal[prim];
		int front = rd_v3_dot(d, n) < 0;
		/* emission only when seen from the camera: later vertices
		 * gather emitters by next-event estimation alone */
		if (depth == 0 && (front || m->two_sided))
			L = rd_v3_add(L, rd_v3_mul(beta, m->radiance));
		/* vertex depth+1 reflects only if depth <= max_bounces */
		if (max_bounces >= 0 && depth > max_bounces)
			break;
		if (!(rd_v3_maxc(m->albedo) > 0))
			break;
		rd_vec3 ns = front ? n : rd_v3_neg(n);
		rd_vec3 po = rd_v3_add(p, rd_v3_scale(ns, 1e-4f));

		/* NEE: a uniformly chosen light, a uniform point on it */
		if (s->nlights) {
			size_t li = (size_t)(rnd(g) * (float)s->nlights);
			if (li >= s->nlights)
				li = s->nlights - 1;
			const struct rd_light *l = &s->lights[li];
			float a = rnd(g), b = rnd(g);
			rd_vec3 q;
			if (l->kind == RD_LIGHT_RECT) {
				q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, a), rd_v3_scale(l->e2, b)));
			} else {
				if (a + b > 1) { a = 1 - a; b = 1 - b; }
				q = rd_v3_add(l->p, rd_v3_add(rd_v3_scale(l->e1, a), rd_v3_scale(l->e2, b)));
			}
			rd_vec3 w = rd_v3_sub(q, po);
			float dist = rd_v3_len(w);
			w = rd_v3_scale(w, 1.0f / dist);
			float cos_s = rd_v3_dot(w, ns), cos_l = -rd_v3_dot(w, l->n);
			if (l->two_sided)
				cos_l = fabsf(cos_l);
			if (cos_s > 0 && cos_l > 0 && !occluded(sc, po, w, dist * (1 - 1e-4f))) {
				/* area pdf: 1 / (nlights * area); G = cos_s cos_l / d^2 */
				float g_ = cos_s * cos_l / (dist * dist);
				float inv_pdf = (float)s->nlights * l->area;
				rd_vec3 f = rd_v3_scale(m->albedo, (float)(1 / PI));
				L = rd_v3_add(L, rd_v3_scale(rd_v3_mul(rd_v3_mul(beta, f), l->radiance),
							     g_ * inv_pdf));
			}
		}
		/* a path that sees an emitter by BSDF sampling adds nothing (NEE
		 * covered it), so the last reflection needs no extra ray */
		if (max_bounces >= 0 && depth >= max_bounces)
			break;

		/* cosine-weighted bounce (rejection-free: Malley's method) */
		float r1 = rnd(g), r2 = rnd(g), rr = sqrtf(r1), phi = (float)(2 * PI) * r2;
		rd_vec3 tt, bb;
		rd_v3_basis(ns, &tt, &bb);
		d = rd_v3_norm(rd_v3_add(rd_v3_add(rd_v3_scale(tt, rr * cosf(phi)),
						    rd_v3_scale(bb, rr * sinf(phi))),
					 rd_v3_scale(ns, sqrtf(fmaxf(0, 1 - r1)))));
		o = po;
		beta = rd_v3_mul(beta, m->albedo);
		/* roulette after 4 reflections, survival 0.75 */
		if (depth >= 4) {
			if (rnd(g) >= 0.75f)
				break;
			beta = rd_v3_scale(beta, 1 / 0.75f);
		}
	}
	return L;
}

int rt_refpt_render(const char *spec, int w, int h, int spp, int max_bounces, uint64_t seed,
		    struct rt_image *out)
{
	struct rd_error err = {0};
	struct rd_scene *s = NULL;
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	size_t n = (size_t)w * (size_t)h;

	memset(out, 0, sizeof(*out));
	_MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
	_MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
	if (rd_scene_load(spec, &s, &err) || rd_rtdevice_create(&dev, 1, &err) ||
	    rd_accel_build(dev, s, &accel, &err)) {
		printf("  reference setup failed: %s\n", err.msg);
		rd_accel_release(accel);
		rd_rtdevice_destroy(dev);
		rd_scene_destroy(s);
		return -1;
	}
	RTCScene sc = rd_accel_handle(accel);
	const struct rd_camera *c = &s->camera;
	rd_vec3 f = rd_v3_norm(rd_v3_sub(c->target, c->origin));
	rd_vec3 right = rd_v3_norm(rd_v3_cross(f, c->up)), up = rd_v3_cross(right, f);
	float th = tanf((float)(c->vfov_deg * PI / 360.0)), aspect = (float)w / (float)h;

	out->width = w;
	out->height = h;
	out->mean = calloc(3 * n, sizeof(float));
	out->var = calloc(3 * n, sizeof(float));
	out->count = calloc(n, sizeof(uint32_t));
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			struct rd_pcg32 g;
			double sum[3] = {0}, sq[3] = {0};
			size_t px = (size_t)y * (size_t)w + (size_t)x;
			rd_pcg32_seed(&g, seed, px);
			for (int k = 0; k < spp; k++) {
				float u = rnd(&g), v = rnd(&g);
				float sx = (2 * (x + u) / (float)w - 1) * th * aspect;
				float sy = (1 - 2 * (y + v) / (float)h) * th;
				rd_vec3 d = rd_v3_norm(rd_v3_add(f, rd_v3_add(rd_v3_scale(right, sx),
									       rd_v3_scale(up, sy))));
				rd_vec3 L = radiance(s, sc, c->origin, d, max_bounces, &g);
				double l[3] = {L.x, L.y, L.z};
				for (int ch = 0; ch < 3; ch++) {
					sum[ch] += l[ch];
					sq[ch] += l[ch] * l[ch];
				}
			}
			for (int ch = 0; ch < 3; ch++) {
				double m = sum[ch] / spp;
				double var = spp > 1 ? (sq[ch] - spp * m * m) / (spp - 1) / spp : 0;
				out->mean[3 * px + (size_t)ch] = (float)m;
				out->var[3 * px + (size_t)ch] = (float)(var > 0 ? var : 0);
			}
			out->count[px] = (uint32_t)spp;
		}
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	rd_scene_destroy(s);
	return 0;
}
