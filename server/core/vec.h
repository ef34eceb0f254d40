/* Small 3-vector maths for the renderer (float, by value). core/ */
#ifndef RD_CORE_VEC_H
#define RD_CORE_VEC_H

#include <math.h>

typedef struct { float x, y, z; } rd_vec3;

static inline rd_vec3 rd_v3(float x, float y, float z) { return (rd_vec3){x, y, z}; }
static inline rd_vec3 rd_v3_add(rd_vec3 a, rd_vec3 b) { return rd_v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline rd_vec3 rd_v3_sub(rd_vec3 a, rd_vec3 b) { return rd_v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline rd_vec3 rd_v3_mul(rd_vec3 a, rd_vec3 b) { return rd_v3(a.x * b.x, a.y * b.y, a.z * b.z); }
static inline rd_vec3 rd_v3_scale(rd_vec3 a, float s) { return rd_v3(a.x * s, a.y * s, a.z * s); }
static inline rd_vec3 rd_v3_neg(rd_vec3 a) { return rd_v3(-a.x, -a.y, -a.z); }
static inline float rd_v3_dot(rd_vec3 a, rd_vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline rd_vec3 rd_v3_cross(rd_vec3 a, rd_vec3 b)
{
	return rd_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float rd_v3_len(rd_vec3 a) { return sqrtf(rd_v3_dot(a, a)); }
static inline rd_vec3 rd_v3_norm(rd_vec3 a)
{
	float l = rd_v3_len(a);
	return l > 0.0f ? rd_v3_scale(a, 1.0f / l) : a;
}
/* min and max that inline: fminf and fmaxf are libm calls (their NaN
 * rules keep GCC from inlining them). A NaN a gives b. */
static inline float rd_minf(float a, float b) { return a < b ? a : b; }
static inline float rd_maxf(float a, float b) { return a > b ? a : b; }
static inline float rd_v3_maxc(rd_vec3 a)
{
	return rd_maxf(a.x, rd_maxf(a.y, a.z));
}
static inline int rd_v3_finite(rd_vec3 a)
{
	/* x - x is +0 for every finite x and NaN for inf and NaN: one compare
	 * for all three, no branches (valid without -ffinite-math-only) */
	return (a.x - a.x) + (a.y - a.y) + (a.z - a.z) == 0.0f;
}
/* Luminance of linear Rec.709 RGB (ITU-R BT.709-6 Y coefficients). */
static inline float rd_v3_luminance(rd_vec3 a)
{
	return 0.2126f * a.x + 0.7152f * a.y + 0.0722f * a.z;
}

/* An orthonormal basis (t, b, n) around unit n (Duff et al. 2017,
 * "Building an Orthonormal Basis, Revisited"). */
static inline void rd_v3_basis(rd_vec3 n, rd_vec3 *t, rd_vec3 *b)
{
	float sign = copysignf(1.0f, n.z);
	float a = -1.0f / (sign + n.z);
	float bb = n.x * n.y * a;
	*t = rd_v3(1.0f + sign * n.x * n.x * a, sign * bb, -sign * n.x);
	*b = rd_v3(bb, sign + n.y * n.y * a, -n.y);
}

#endif
