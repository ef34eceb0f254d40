/* Sample values by (pixel, sample index, dimension pair), so any path can be
 * regenerated and the image does not depend on the thread count.
 * render/ — two kinds: independent hashed random numbers, and a 2-D Sobol
 * sequence per dimension pair with hash-based Owen scrambling and index
 * shuffling ("padding"), after B. Burley, "Practical Hash-based Owen
 * Scrambling", JCGT 9(4), 2020. */
#ifndef RD_RENDER_SAMPLER_H
#define RD_RENDER_SAMPLER_H

#include <stdint.h>

#include "core/rng.h"

enum rd_sampler_kind { RD_SAMPLER_SOBOL = 0, RD_SAMPLER_RANDOM = 1 };

static inline uint32_t rd_sampler__reverse(uint32_t x)
{
	x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
	x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
	x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
	x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
	return (x >> 16) | (x << 16);
}

/* Laine-Karras style nested uniform scramble with the constants of Burley
 * (2020), listing 2 and 3. */
static inline uint32_t rd_sampler__owen(uint32_t x, uint32_t seed)
{
	x = rd_sampler__reverse(x);
	x += seed;
	x ^= x * 0x6c50b47cu;
	x ^= x * 0xb82f1e52u;
	x ^= x * 0xc7afe638u;
	x ^= x * 0x8d22f6e6u;
	return rd_sampler__reverse(x);
}

/* Second Sobol dimension (primitive polynomial x + 1): direction numbers
 * v0 = 2^31, v_k = v_{k-1} ^ (v_{k-1} >> 1). */
static inline uint32_t rd_sampler__sobol1(uint32_t i)
{
	uint32_t v = 0x80000000u, x = 0;
	for (; i; i >>= 1, v ^= v >> 1)
		if (i & 1)
			x ^= v;
	return x;
}

static inline void rd_sampler_2d(enum rd_sampler_kind kind, uint32_t seed, uint32_t pixel,
				 uint32_t index, uint32_t dim, float out[2])
{
	uint32_t h = rd_hash_combine(rd_hash_combine(seed, pixel), dim);
	if (kind == RD_SAMPLER_RANDOM) {
		uint32_t a = rd_hash_combine(h, index);
		out[0] = rd_u32_to_unit(a);
		out[1] = rd_u32_to_unit(rd_hash32(a ^ 0x68e31da4u));
		return;
	}
	uint32_t i = rd_sampler__owen(index, rd_hash32(h ^ 0x5bd1e995u));
	uint32_t x = rd_sampler__owen(rd_sampler__reverse(i), rd_hash32(h ^ 0x1b873593u));
	uint32_t y = rd_sampler__owen(rd_sampler__sobol1(i), rd_hash32(h ^ 0xcc9e2d51u));
	out[0] = rd_u32_to_unit(x);
	out[1] = rd_u32_to_unit(y);
}

/* Dimension pairs: 0 is the film position; vertex k (0 = first hit) uses
 * 1 + 3k (light point), 2 + 3k (BSDF direction), 3 + 3k (light choice, RR). */
#define RD_DIM_FILM 0u
#define RD_DIM_LIGHT(k) (1u + 3u * (k))
#define RD_DIM_BSDF(k) (2u + 3u * (k))
#define RD_DIM_PICK(k) (3u + 3u * (k))

#endif
