/* Sample values by (pixel, sample index, dimension pair), so any path can be
 * regenerated and the image does not depend on the thread count.
 * render/ — two kinds: independent hashed random numbers, and a 2-D Sobol
 * sequence per dimension pair with hash-based Owen scrambling and index
 * shuffling ("padding"), after B. Burley, "Practical Hash-based Owen
 * Scrambling", JCGT 9(4), 2020. */
#ifndef RD_RENDER_SAMPLER_H
#define RD_RENDER_SAMPLER_H

#include <stddef.h>
#include <stdint.h>

#include "core/rng.h"

enum rd_sampler_kind { RD_SAMPLER_SOBOL = 0, RD_SAMPLER_RANDOM = 1 };

static inline uint32_t rd_sampler__reverse(uint32_t x)
{
	x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
	x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
	x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
	return __builtin_bswap32(x);
}

static inline uint64_t rd_sampler__reverse64(uint64_t x)
{
	x = ((x >> 1) & 0x5555555555555555u) | ((x & 0x5555555555555555u) << 1);
	x = ((x >> 2) & 0x3333333333333333u) | ((x & 0x3333333333333333u) << 2);
	x = ((x >> 4) & 0x0f0f0f0f0f0f0f0fu) | ((x & 0x0f0f0f0f0f0f0f0fu) << 4);
	return __builtin_bswap64(x);
}

/* The Laine-Karras style permutation of Burley (2020), listing 3: applied
 * to bit-reversed values it is a nested uniform (Owen) scramble. The
 * steps macros work on uint32_t and on GCC vectors of it alike (the
 * eight-lane sampler in sampler.c). */
#define RD_SAMPLER__LK_STEPS(x, seed)                                         \
	do {                                                                  \
		(x) += (seed);                                                \
		(x) ^= (x) * 0x6c50b47cu;                                     \
		(x) ^= (x) * 0xb82f1e52u;                                     \
		(x) ^= (x) * 0xc7afe638u;                                     \
		(x) ^= (x) * 0x8d22f6e6u;                                     \
	} while (0)

static inline uint32_t rd_sampler__lk(uint32_t x, uint32_t seed)
{
	RD_SAMPLER__LK_STEPS(x, seed);
	return x;
}

/* The second Sobol dimension (primitive polynomial x + 1), bit-reversed.
 * Its generator is the Pascal matrix mod 2: by Lucas' theorem reversed
 * direction number k has bit j set iff j is a bit-subset of k, so the
 * product is a superset-parity transform over the 5 bits of a bit position,
 * done in five shift-and-mask steps instead of a loop over 32 bits. */
#define RD_SAMPLER__SOBOL1_STEPS(x)                                           \
	do {                                                                  \
		(x) ^= ((x) >> 1) & 0x55555555u;                              \
		(x) ^= ((x) >> 2) & 0x33333333u;                              \
		(x) ^= ((x) >> 4) & 0x0f0f0f0fu;                              \
		(x) ^= ((x) >> 8) & 0x00ff00ffu;                              \
		(x) ^= ((x) >> 16) & 0x0000ffffu;                             \
	} while (0)

static inline uint32_t rd_sampler__sobol1_reversed(uint32_t x)
{
	RD_SAMPLER__SOBOL1_STEPS(x);
	return x;
}

/* The per-path part of the sampler's hashing, computed once a path. */
static inline uint32_t rd_sampler_pixel_hash(uint32_t seed, uint32_t pixel)
{
	return rd_hash_combine(seed, pixel);
}

/* As rd_sampler_2d_h with rindex = the bit reversal of index
 * (rd_sampler_index_reversed), which a path computes once for all its
 * dimensions. Always inlined: one call is a chain of dependent multiplies
 * and shifts (about 80 cycles of latency, little work), so a vertex's
 * several calls only overlap once they are inlined next to each other. */
__attribute__((always_inline))
static inline void rd_sampler_2d_hr(enum rd_sampler_kind kind, uint32_t ph, uint32_t index,
				    uint32_t rindex, uint32_t dim, float out[2])
{
	uint32_t h = rd_hash_combine(ph, dim);
	if (kind == RD_SAMPLER_RANDOM) {
		uint32_t a = rd_hash_combine(h, index);
		out[0] = rd_u32_to_unit(a);
		out[1] = rd_u32_to_unit(rd_hash32(a ^ 0x68e31da4u));
		return;
	}
	uint32_t i = rd_sampler__reverse(rd_sampler__lk(rindex, rd_hash32(h ^ 0x5bd1e995u)));
	uint32_t xs = rd_sampler__lk(i, rd_hash32(h ^ 0x1b873593u));
	uint32_t ys = rd_sampler__lk(rd_sampler__sobol1_reversed(i), rd_hash32(h ^ 0xcc9e2d51u));
	/* both coordinates reversed in one 64-bit reversal: it swaps the
	 * halves, so (ys:xs) comes out as (rev xs : rev ys) */
	uint64_t v = rd_sampler__reverse64(((uint64_t)ys << 32) | xs);
	out[0] = rd_u32_to_unit((uint32_t)(v >> 32));
	out[1] = rd_u32_to_unit((uint32_t)v);
}

/* The pairs dim0[k] + j (j < npairs) of n paths at once, path k's sample
 * index[k] (bit-reversed: rindex[k]) of the pixel hash ph[k]: value c of
 * pair j goes to out[(2 j + c) stride + k]. Bit-identical to
 * rd_sampler_2d_hr; eight paths at a time in AVX2 where the CPU has it, so
 * the arrays are read and written up to n rounded up to a multiple of 8
 * (stride too must be a multiple of 8). Pure; any thread. */
void rd_sampler_pairs_n(enum rd_sampler_kind kind, size_t n, const uint32_t *ph,
			const uint32_t *index, const uint32_t *rindex, const uint32_t *dim0,
			int npairs, float *out, size_t stride);

static inline uint32_t rd_sampler_index_reversed(uint32_t index)
{
	return rd_sampler__reverse(index);
}

/* rd_sampler_index_reversed of four indices at once (SSE2 through GCC's
 * vector extensions: a byte-swap is not there, so five swap steps) */
typedef uint32_t rd_sampler_u4 __attribute__((vector_size(16)));
static inline rd_sampler_u4 rd_sampler_index_reversed4(rd_sampler_u4 x)
{
	x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
	x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
	x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
	x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
	return (x >> 16) | (x << 16);
}

/* Two values in [0,1) for sample `index` of the pixel whose hash is ph, in
 * dimension pair `dim`. Sobol: the index is shuffled by a nested uniform
 * scramble seeded per (pixel, pair), then each coordinate of the 2-D Sobol
 * point is Owen-scrambled with its own seed. Working on bit-reversed values
 * saves most reversals: Sobol dimension 0 is reverse(i), so its scramble is
 * reverse(lk(i)). */
__attribute__((always_inline))
static inline void rd_sampler_2d_h(enum rd_sampler_kind kind, uint32_t ph, uint32_t index,
				   uint32_t dim, float out[2])
{
	rd_sampler_2d_hr(kind, ph, index, rd_sampler__reverse(index), dim, out);
}

static inline void rd_sampler_2d(enum rd_sampler_kind kind, uint32_t seed, uint32_t pixel,
				 uint32_t index, uint32_t dim, float out[2])
{
	rd_sampler_2d_h(kind, rd_sampler_pixel_hash(seed, pixel), index, dim, out);
}

/* Two interleaved streams: sample s of a pixel is sample s >> 1 of stream
 * s & 1, each its own independently scrambled sequence (a hash per pixel
 * and stream). Each half of a pixel's samples is then a well-stratified
 * sequence by itself and independent of the other, so the difference of
 * the half means is an unbiased measure of the error (render/accum.h). */
static inline uint32_t rd_sampler_stream_hash(uint32_t seed, uint32_t pixel, uint32_t sample)
{
	return rd_hash_combine(rd_sampler_pixel_hash(seed, pixel), 0x2545f491u + (sample & 1u));
}

/* Dimension pairs: 0 is the film position; vertex k (0 = first hit) uses
 * five pairs: light point, BSDF direction, (light choice, RR), (material
 * lobe, BSDF lobe) and (alpha, spare). A path that passes through t
 * alpha-cut surfaces at the same depth shifts its pairs by t << 20, so
 * those hits draw fresh values. */
#define RD_DIM_VERTEX(k, t, j) (1u + 5u * (k) + (j) + ((uint32_t)(t) << 20))
#define RD_DIM_FILM 0u
#define RD_DIM_LENS 0x80000001u /* the thin lens, apart from the vertex pairs */
#define RD_DIM_LIGHT(k) RD_DIM_VERTEX(k, 0, 0)
#define RD_DIM_BSDF(k) RD_DIM_VERTEX(k, 0, 1)
#define RD_DIM_PICK(k) RD_DIM_VERTEX(k, 0, 2)
#define RD_DIM_LOBE(k) RD_DIM_VERTEX(k, 0, 3)
#define RD_DIM_ALPHA(k) RD_DIM_VERTEX(k, 0, 4)

#endif
