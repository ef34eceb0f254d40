/* Deterministic random numbers: a counter-based hash (so any sample of any
 * pixel can be regenerated from its indices) and PCG32 streams. core/ */
#ifndef RD_CORE_RNG_H
#define RD_CORE_RNG_H

#include <stdint.h>

/* A strong 32-bit integer hash (the "lowbias32" constants of C. Wellons'
 * hash-prospector, a bijection on uint32). */
/* The steps on an lvalue x of uint32_t or of a GCC vector of them (the
 * sampler's eight-lane copy, render/sampler.c, uses the same steps). */
#define RD_HASH32_STEPS(x)                                                    \
	do {                                                                  \
		(x) ^= (x) >> 16;                                             \
		(x) *= 0x7feb352dU;                                           \
		(x) ^= (x) >> 15;                                             \
		(x) *= 0x846ca68bU;                                           \
		(x) ^= (x) >> 16;                                             \
	} while (0)

static inline uint32_t rd_hash32(uint32_t x)
{
	RD_HASH32_STEPS(x);
	return x;
}

static inline uint32_t rd_hash_combine(uint32_t seed, uint32_t v)
{
	return rd_hash32(seed ^ (v + 0x9e3779b9U + (seed << 6) + (seed >> 2)));
}

/* PCG32 (O'Neill 2014, pcg32 "XSH RR" with a 64-bit LCG state). */
struct rd_pcg32 {
	uint64_t state, inc;
};

static inline uint32_t rd_pcg32_next(struct rd_pcg32 *r)
{
	uint64_t old = r->state;
	r->state = old * 6364136223846793005ULL + r->inc;
	uint32_t xorshifted = (uint32_t)(((old >> 18u) ^ old) >> 27u);
	uint32_t rot = (uint32_t)(old >> 59u);
	return (xorshifted >> rot) | (xorshifted << ((-rot) & 31));
}

static inline void rd_pcg32_seed(struct rd_pcg32 *r, uint64_t seed, uint64_t stream)
{
	r->state = 0U;
	r->inc = (stream << 1u) | 1u;
	rd_pcg32_next(r);
	r->state += seed;
	rd_pcg32_next(r);
}

/* A float in [0, 1) with 24 random bits. */
static inline float rd_u32_to_unit(uint32_t x)
{
	return (float)(x >> 8) * 0x1p-24f;
}

static inline float rd_pcg32_unit(struct rd_pcg32 *r)
{
	return rd_u32_to_unit(rd_pcg32_next(r));
}

#endif
