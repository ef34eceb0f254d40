/* Many paths' sample pairs at once: the same integer arithmetic as
 * rd_sampler_2d_hr, eight lanes at a time in AVX2 where the CPU has it
 * (chosen at run time), so every value is bit-identical to the scalar
 * sampler's. render/ */
#include "sampler.h"

#include <stddef.h>

#include "core/cpu.h"

typedef uint32_t v8u __attribute__((vector_size(32)));
typedef int32_t v8i __attribute__((vector_size(32)));
typedef float v8f __attribute__((vector_size(32)));

#define TGT __attribute__((target("avx2")))
#define INL TGT static inline __attribute__((always_inline))

INL v8u v_hash32(v8u x)
{
	RD_HASH32_STEPS(x);
	return x;
}

INL v8u v_hash_combine(v8u seed, v8u v)
{
	return v_hash32(seed ^ (v + 0x9e3779b9U + (seed << 6) + (seed >> 2)));
}

INL v8u v_reverse(v8u x)
{
	x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
	x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
	x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
	x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
	return (x >> 16) | (x << 16);
}

INL v8u v_lk(v8u x, v8u seed)
{
	RD_SAMPLER__LK_STEPS(x, seed);
	return x;
}

INL v8u v_sobol1_reversed(v8u x)
{
	RD_SAMPLER__SOBOL1_STEPS(x);
	return x;
}

INL v8f v_unit(v8u x)
{
	/* x >> 8 < 2^24: exact as a signed int and as a float */
	return __builtin_convertvector((v8i)(x >> 8), v8f) * 0x1p-24f;
}

INL v8u v_load(const uint32_t *p)
{
	v8u v;
	__builtin_memcpy(&v, p, sizeof(v));
	return v;
}

INL void v_store(float *p, v8f v) { __builtin_memcpy(p, &v, sizeof(v)); }

TGT static void sobol_pairs_avx2(size_t n, const uint32_t *ph, const uint32_t *rindex,
				 const uint32_t *dim0, int npairs, float *out, size_t stride)
{
	for (size_t k = 0; k < n; k += 8) {
		v8u p = v_load(ph + k), rs = v_load(rindex + k), d0 = v_load(dim0 + k);
		for (int j = 0; j < npairs; j++) {
			v8u h = v_hash_combine(p, d0 + (uint32_t)j);
			v8u i = v_reverse(v_lk(rs, v_hash32(h ^ 0x5bd1e995u)));
			v8u xs = v_lk(i, v_hash32(h ^ 0x1b873593u));
			v8u ys = v_lk(v_sobol1_reversed(i), v_hash32(h ^ 0xcc9e2d51u));
			v_store(out + (size_t)(2 * j) * stride + k, v_unit(v_reverse(xs)));
			v_store(out + (size_t)(2 * j + 1) * stride + k, v_unit(v_reverse(ys)));
		}
	}
}

void rd_sampler_pairs_n(enum rd_sampler_kind kind, size_t n, const uint32_t *ph,
			const uint32_t *index, const uint32_t *rindex, const uint32_t *dim0,
			int npairs, float *out, size_t stride)
{
	if (kind == RD_SAMPLER_SOBOL && rd_cpu_has_avx2()) {
		sobol_pairs_avx2(n, ph, rindex, dim0, npairs, out, stride);
		return;
	}
	for (size_t k = 0; k < n; k++)
		for (int j = 0; j < npairs; j++) {
			float u[2];
			rd_sampler_2d_hr(kind, ph[k], index[k], rindex[k], dim0[k] + (uint32_t)j, u);
			out[(size_t)(2 * j) * stride + k] = u[0];
			out[(size_t)(2 * j + 1) * stride + k] = u[1];
		}
}
