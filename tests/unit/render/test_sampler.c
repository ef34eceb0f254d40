/* The sample sequences: values in [0,1), Sobol points stratified (every
 * 2^m-point prefix has one point in each elementary interval of a 2^m
 * grid), independent across pixels and dimension pairs, deterministic. */
#include "../test.h"

#include "render/sampler.h"

/* (0,2)-sequence property: the first 2^m points fall one per cell of every
 * 2^a x 2^(m-a) grid. Owen scrambling keeps this. */
static void sobol_prefixes_are_stratified(void)
{
	for (int m = 2; m <= 10; m += 2) {
		int n = 1 << m, ok = 1;
		for (uint32_t dim = 0; dim < 5; dim++)
			for (int a = 0; a <= m; a++) {
				static unsigned char cell[1 << 10];
				memset(cell, 0, sizeof(cell));
				for (int i = 0; i < n; i++) {
					float u[2];
					rd_sampler_2d(RD_SAMPLER_SOBOL, 1, 12345, (uint32_t)i, dim, u);
					int cx = (int)(u[0] * (float)(1 << a));
					int cy = (int)(u[1] * (float)(1 << (m - a)));
					cell[cy * (1 << a) + cx]++;
				}
				for (int c = 0; c < n; c++)
					ok &= cell[c] == 1;
			}
		CHECK(ok);
	}
}

static void random_is_not_stratified(void)
{
	/* a control: 256 random points leave some of 256 cells empty */
	static unsigned char cell[256];
	int empty = 0;
	memset(cell, 0, sizeof(cell));
	for (int i = 0; i < 256; i++) {
		float u[2];
		rd_sampler_2d(RD_SAMPLER_RANDOM, 1, 7, (uint32_t)i, 0, u);
		cell[(int)(u[1] * 16) * 16 + (int)(u[0] * 16)]++;
	}
	for (int c = 0; c < 256; c++)
		empty += cell[c] == 0;
	CHECK(empty > 50);
}

/* Uniformity over many pixels and dimensions: the mean of u is 1/2 and of
 * u^2 is 1/3 within 5 standard errors. */
static void values_uniform_in_unit_interval(void)
{
	for (int kind = 0; kind < 2; kind++) {
		double s = 0, s2 = 0, sxy = 0;
		int n = 0, inside = 1;
		for (uint32_t px = 0; px < 200; px++)
			for (uint32_t i = 0; i < 50; i++)
				for (uint32_t d = 0; d < 10; d++) {
					float u[2];
					rd_sampler_2d((enum rd_sampler_kind)kind, 3, px, i, d, u);
					inside &= u[0] >= 0 && u[0] < 1 && u[1] >= 0 && u[1] < 1;
					s += u[0];
					s2 += (double)u[0] * u[0];
					sxy += (double)u[0] * u[1];
					n++;
				}
		CHECK(inside);
		CHECK_NEAR(s / n, 0.5, 5 * sqrt(1.0 / 12 / n));
		CHECK_NEAR(s2 / n, 1.0 / 3, 5 * sqrt(4.0 / 45 / n));
		CHECK_NEAR(sxy / n, 0.25, 5 * sqrt(7.0 / 144 / n));
	}
}

static void pixels_and_dims_decorrelated(void)
{
	/* the same index in neighbouring pixels / dims gives different points */
	float a[2], b[2], c[2], d[2];
	rd_sampler_2d(RD_SAMPLER_SOBOL, 1, 10, 0, 3, a);
	rd_sampler_2d(RD_SAMPLER_SOBOL, 1, 11, 0, 3, b);
	rd_sampler_2d(RD_SAMPLER_SOBOL, 1, 10, 0, 4, c);
	rd_sampler_2d(RD_SAMPLER_SOBOL, 2, 10, 0, 3, d);
	CHECK(a[0] != b[0] && a[0] != c[0] && a[0] != d[0]);
	float e[2];
	rd_sampler_2d(RD_SAMPLER_SOBOL, 1, 10, 0, 3, e);
	CHECK(a[0] == e[0] && a[1] == e[1]);
}

/* rd_sampler_pairs_n (eight paths at a time in AVX2 where the CPU has it)
 * gives exactly rd_sampler_2d_hr's values, for both kinds, every pair, odd
 * counts (the vector tail) and indices with high bits set. A single
 * differing bit fails: the renderer's images must not depend on the path. */
static void batch_matches_scalar(void)
{
	enum { N = 203, STRIDE = 208, PAIRS = 4 };
	static uint32_t ph[STRIDE], index[STRIDE], rindex[STRIDE], dim0[STRIDE];
	static float out[2 * PAIRS * STRIDE];
	uint32_t x = 12345;
	for (int kind = 0; kind < 2; kind++) {
		int bad = 0;
		for (int round = 0; round < 20; round++) {
			for (size_t k = 0; k < STRIDE; k++) {
				x = rd_hash32(x + 1);
				ph[k] = x;
				index[k] = round < 10 ? (uint32_t)(k + 64 * round) : rd_hash32(x ^ 7u);
				rindex[k] = rd_sampler_index_reversed(index[k]);
				dim0[k] = 1u + 5u * (uint32_t)(k % 9) + ((uint32_t)(round & 3) << 20);
			}
			size_t n = N - (size_t)round;
			rd_sampler_pairs_n((enum rd_sampler_kind)kind, n, ph, index, rindex, dim0, PAIRS,
					   out, STRIDE);
			for (size_t k = 0; k < n; k++)
				for (int j = 0; j < PAIRS; j++) {
					float u[2];
					rd_sampler_2d_hr((enum rd_sampler_kind)kind, ph[k], index[k],
							 rindex[k], dim0[k] + (uint32_t)j, u);
					bad += memcmp(&u[0], &out[(size_t)(2 * j) * STRIDE + k], 4) != 0 ||
					       memcmp(&u[1], &out[(size_t)(2 * j + 1) * STRIDE + k], 4) != 0;
				}
		}
		if (bad)
			printf("  kind %d: %d values differ\n", kind, bad);
		CHECK(bad == 0);
	}
}

/* The four-lane reversal the renderer starts paths with equals the
 * scalar one on every bit pattern class: single bits, all ones, random. */
static void reversed4_matches_scalar(void)
{
	uint32_t x = 99;
	int bad = 0;
	for (int round = 0; round < 20000; round++) {
		rd_sampler_u4 in;
		for (int l = 0; l < 4; l++) {
			x = rd_hash32(x + 1);
			in[l] = round < 8 ? (1u << (4 * round + l)) : round == 8 ? 0xffffffffu - (uint32_t)l : x;
		}
		rd_sampler_u4 out = rd_sampler_index_reversed4(in);
		for (int l = 0; l < 4; l++)
			bad += out[l] != rd_sampler_index_reversed(in[l]);
	}
	CHECK(bad == 0);
}

int main(void)
{
	RUN(reversed4_matches_scalar);
	RUN(sobol_prefixes_are_stratified);
	RUN(random_is_not_stratified);
	RUN(values_uniform_in_unit_interval);
	RUN(pixels_and_dims_decorrelated);
	RUN(batch_matches_scalar);
	TEST_MAIN_END();
}
