/* Eight float lanes in AVX2 through GCC vector extensions, for the lane
 * kernels outside integrator.c (surface.c, light.c): each helper is one
 * IEEE operation per lane, so lanes keep the scalar code's bits. No FMA:
 * target("avx2") does not enable it. Callers check the CPU. render/ */
#ifndef RD_RENDER_LANES8_H
#define RD_RENDER_LANES8_H

#include <immintrin.h>
#include <stdint.h>
#include <string.h>

#define S8_TGT __attribute__((target("avx2")))
#define S8_INL S8_TGT static inline __attribute__((always_inline))
typedef float s8f __attribute__((vector_size(32)));
typedef int32_t s8i __attribute__((vector_size(32)));
typedef uint32_t s8u __attribute__((vector_size(32)));

S8_INL s8f s8_load(const float *p)
{
	s8f r;
	memcpy(&r, p, sizeof(r));
	return r;
}
S8_INL s8i s8_loadi(const int32_t *p)
{
	s8i r;
	memcpy(&r, p, sizeof(r));
	return r;
}
S8_INL void s8_store(float *p, s8f v) { memcpy(p, &v, sizeof(v)); }
S8_INL s8f s8_sel(s8i m, s8f a, s8f b) { return _mm256_blendv_ps(b, a, (s8f)m); }
S8_INL s8i s8_seli(s8i m, s8i a, s8i b) { return (a & m) | (b & ~m); }
S8_INL s8f s8_sqrt(s8f a) { return _mm256_sqrt_ps(a); }
S8_INL s8f s8_abs(s8f a) { return (s8f)((s8i)a & INT32_MAX); }
S8_INL s8f s8_gather(const float *base, s8i idx)
{
	return _mm256_i32gather_ps(base, (__m256i)idx, 4);
}
S8_INL s8i s8_gatheri(const int32_t *base, s8i idx)
{
	return (s8i)_mm256_i32gather_epi32(base, (__m256i)idx, 4);
}
S8_INL s8i s8_finite(s8f a) { return a - a == 0.0f; }

/* dst's lanes of m set to v */
S8_INL void s8_put(float *dst, s8i m, s8f v) { s8_store(dst, s8_sel(m, v, s8_load(dst))); }

#endif
