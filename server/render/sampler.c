/* Many paths' sample pairs at once: the same integer arithmetic as
 * rd_sampler_2d_hr, eight lanes at a time in AVX2 where the CPU has it
 * (chosen at run time), so every value is bit-identical to the scalar
 * sampler's. render/ */
#include "sampler.h"

#include <immintrin.h>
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

/* The bits of each lane reversed: its bytes in reverse order (one byte
 * shuffle), then each byte's bits by two nibble lookups (shuffles of a
 * 16-entry table) */
INL v8u v_reverse(v8u x)
{
	const __m256i bswap = _mm256_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12,
					       3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
	/* rev4[i]: i's four bits reversed; rev4hi: the same, shifted up */
	const __m256i rev4 = _mm256_setr_epi8(0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15,
					      0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15);
	const __m256i rev4hi = _mm256_slli_epi16(rev4, 4); /* no carries: values < 16 */
	const __m256i lo4 = _mm256_set1_epi8(0x0f);
	__m256i b = _mm256_shuffle_epi8((__m256i)x, bswap);
	__m256i lo = _mm256_and_si256(b, lo4);
	__m256i hi = _mm256_and_si256(_mm256_srli_epi16(b, 4), lo4);
	return (v8u)_mm256_or_si256(_mm256_shuffle_epi8(rev4hi, lo), _mm256_shuffle_epi8(rev4, hi));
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
