/* Warping of uniform numbers in [0,1)^2 to directions and points, and the
 * multiple-importance weight. render/ — header-only, called per bounce, so
 * everything is inline, branch-light and allocation-free. */
#ifndef RD_RENDER_SAMPLE_H
#define RD_RENDER_SAMPLE_H

#include <math.h>

#include "core/vec.h"

#define RD_SAMPLE_PI 3.14159265358979323846f
#define RD_SAMPLE_INV_PI 0.31830988618379067154f
#define RD_SAMPLE_INV_4PI 0.07957747154594766788f

/* sin and cos of t for |t| <= pi/4 by their Taylor polynomials to t^9 and
 * t^8: the first terms left out are below 3.2e-9 and 2.5e-8 there, under
 * half a float ulp of the results (which lie in [0.7, 1] or below 0.71),
 * so the values are libm's to rounding at a fraction of sincosf's cost. */
static inline void rd_sample__sincos_quarter(float t, float *s, float *c)
{
	float t2 = t * t;
	*s = t * (1.0f + t2 * (-1.0f / 6 + t2 * (1.0f / 120 + t2 * (-1.0f / 5040 + t2 * (1.0f / 362880)))));
	*c = 1.0f + t2 * (-0.5f + t2 * (1.0f / 24 + t2 * (-1.0f / 720 + t2 * (1.0f / 40320))));
}

/* The concentric map of the square onto the unit disk (Shirley and Chiu,
 * "A Low Distortion Map Between Disk and Square", 1997): rings of the square
 * go to rings of the disk, so stratification survives. Returns (x, y, 0). */
static inline rd_vec3 rd_sample_concentric_disk(float u1, float u2)
{
	float a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
	float r, phi;

	if (a == 0.0f && b == 0.0f)
		return rd_v3(0.0f, 0.0f, 0.0f);
	/* phi = t (|a| > |b|) or pi/2 - t, |t| <= pi/4, so (cos phi, sin phi)
	 * is (cos t, sin t) or (sin t, cos t): no range reduction, no libm */
	float s, c;
	if (fabsf(a) > fabsf(b)) {
		r = a;
		phi = (0.25f * RD_SAMPLE_PI) * (b / a);
		rd_sample__sincos_quarter(phi, &s, &c);
		return rd_v3(r * c, r * s, 0.0f);
	}
	r = b;
	phi = (0.25f * RD_SAMPLE_PI) * (a / b);
	rd_sample__sincos_quarter(phi, &s, &c);
	return rd_v3(r * s, r * c, 0.0f);
}

/* A cosine-distributed direction about +z in the local frame (Malley's
 * method on the concentric disk), pdf cos(theta) / pi per steradian. z >= 0;
 * z is 0 (pdf 0) only on the edge of the square (u1 or u2 = 0): callers that
 * divide by the pdf drop such samples. */
static inline rd_vec3 rd_sample_cosine_hemisphere(float u1, float u2)
{
	rd_vec3 d = rd_sample_concentric_disk(u1, u2);
	float r = rd_minf(sqrtf(d.x * d.x + d.y * d.y), 1.0f);

	/* (1 - r)(1 + r) keeps z accurate at grazing angles */
	d.z = sqrtf((1.0f - r) * (1.0f + r));
	return d;
}

/* The pdf of rd_sample_cosine_hemisphere per steradian; 0 below the horizon. */
static inline float rd_sample_cosine_pdf(float cos_theta)
{
	return rd_maxf(cos_theta, 0.0f) * RD_SAMPLE_INV_PI;
}

/* A uniformly distributed unit vector, pdf 1 / (4 pi). */
static inline rd_vec3 rd_sample_uniform_sphere(float u1, float u2)
{
	float z = 1.0f - 2.0f * u1;
	/* sin(theta) = sqrt(1 - z^2) = 2 sqrt(u1 (1 - u1)), no cancellation */
	float r = 2.0f * sqrtf(rd_maxf(u1 * (1.0f - u1), 0.0f));
	float phi = 2.0f * RD_SAMPLE_PI * u2;

	return rd_v3(r * cosf(phi), r * sinf(phi), z);
}

static inline float rd_sample_uniform_sphere_pdf(void)
{
	return RD_SAMPLE_INV_4PI;
}

/* Uniform barycentrics (b0, b1, 1 - b0 - b1) on a triangle: Heitz, "A
 * Low-Distortion Map Between Triangle and Square" (2019), which is
 * area-preserving and keeps neighbouring (u1, u2) close, unlike the
 * square-root map. b0, b1 >= 0 and b0 + b1 <= 1; pdf 1 / area. */
static inline void rd_sample_uniform_triangle(float u1, float u2, float *b0,
					      float *b1)
{
	if (u1 < u2) {
		*b0 = 0.5f * u1;
		*b1 = u2 - *b0;
	} else {
		*b1 = 0.5f * u2;
		*b0 = u1 - *b1;
	}
}

/* Veach's power heuristic (beta = 2): the MIS weight pa^2 / (pa^2 + pb^2)
 * of a sample drawn with pdf pa against a second strategy of pdf pb. Written
 * with the ratio of the smaller to the larger pdf, so it neither overflows
 * nor divides 0 by 0: always in [0, 1], w(a, b) + w(b, a) = 1 (to rounding),
 * w(inf, finite) = 1, w(x, x) = 1/2 (also for 0 and inf); NaN and negative
 * pdfs count as 0. */
static inline float rd_sample_power_heuristic(float pa, float pb)
{
	float r;

	if (!(pa > 0.0f))
		pa = 0.0f;
	if (!(pb > 0.0f))
		pb = 0.0f;
	if (pa == pb)
		return 0.5f;
	if (pa > pb) {
		r = pb / pa; /* pa > 0, r in [0, 1) (inf: 0) */
		return 1.0f / (1.0f + r * r);
	}
	r = pa / pb;
	return r * r / (1.0f + r * r);
}

#endif
