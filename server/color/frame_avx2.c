/* The frame encoder's AVX2 path: eight pixels at a time through the LUT's
 * 16-bit nodes in fixed point, dither and quantisation; the same
 * arithmetic as frame.c's scalar loop up to the nodes' 16-bit rounding and
 * FMA contraction (a code may move by one where a value sits on a rounding
 * boundary). Compiled for AVX2 + FMA by target attributes and chosen at
 * run time. color/ */
#include <cpuid.h>
#include <immintrin.h>
#include <math.h>

#include "frame_int.h"

int rd_frame__have_avx2(void)
{
	static int have = -1;
	int h = __atomic_load_n(&have, __ATOMIC_RELAXED);
	if (h < 0) {
		__builtin_cpu_init();
		unsigned a, b, c, d;
		h = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
		    __get_cpuid(1, &a, &b, &c, &d) && (c & bit_F16C);
		__atomic_store_n(&have, h, __ATOMIC_RELAXED);
	}
	return h;
}

#define TGT __attribute__((target("avx2,fma,f16c")))
#define INL TGT static inline __attribute__((always_inline))

/* Grid coordinates in fixed point: index above bit 14, fraction below, so
 * the tetrahedral weights are exact 14-bit integers that sum to 2^14. */
#define FRAC_BITS 14
#define ONE (1 << FRAC_BITS)
/* A sort key: the fraction in the top 14 bits, the axis's node stride
 * below (n^2 <= 16641 < 2^18), so sorting the keys sorts the strides
 * along. */
#define KEY_SHIFT (32 - FRAC_BITS)

/* What the row loops need of the LUT and the call. The noise and quantiser
 * constants follow frame.c (tri_noise, quantise). */
struct k8 {
	const int16_t *q0, *q1; /* node16, and node16 at the (1, 1, 1) corner */
	const float *f0, *f1;   /* the same of the float nodes */
	__m256 expo, cs, co, ctop;
	__m256i n1, n2, nall; /* node strides: n, n^2, 1 + n + n^2 */
	int levels;            /* codes - 1 */
	float off[6][2];
};

INL void k8_init(struct k8 *k, const struct rd_lut3d *l, float exposure, const float off[6][2],
		 int levels)
{
	int n = l->n;
	/* coordinate * 2^14 = (bits - lo_bits) * scale * 2^14, as one FMA on
	 * the float of the bits (exact to 2^-6 of a 14-bit step here) */
	float s = l->scale * (float)ONE;
	k->q0 = l->node16;
	k->q1 = l->node16 ? l->node16 + 4 * (size_t)(1 + n + n * n) : NULL;
	k->f0 = l->node;
	k->f1 = l->node + 4 * (size_t)(1 + n + n * n);
	k->expo = _mm256_set1_ps(exposure);
	k->cs = _mm256_set1_ps(s);
	k->co = _mm256_set1_ps(-(float)((double)l->lo_bits * s));
	k->ctop = _mm256_set1_ps((float)((n - 1) * ONE - 1));
	k->n1 = _mm256_set1_epi32(n);
	k->n2 = _mm256_set1_epi32(n * n);
	k->nall = _mm256_set1_epi32(1 + n + n * n);
	k->levels = levels;
	memcpy(k->off, off, sizeof(k->off));
}

/* Eight RGB pixels (24 floats) into three vectors of R, G and B: pixels
 * 0-3 in the low lanes, 4-7 in the high, then SSE's 4-pixel shuffles. */
INL void deinterleave3(const float *p, __m256 out[3])
{
	__m256 m03 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p)), _mm_loadu_ps(p + 12), 1);
	__m256 m14 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 4)), _mm_loadu_ps(p + 16), 1);
	__m256 m25 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 8)), _mm_loadu_ps(p + 20), 1);
	/* m03 = r0 g0 b0 r1, m14 = g1 b1 r2 g2, m25 = b2 r3 g3 b3 (a lane) */
	__m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2)); /* r2 g2 r3 g3 */
	__m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1)); /* g0 b0 g1 b1 */
	out[0] = _mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0));
	out[1] = _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0));
	out[2] = _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1));
}

/* The shaper (lut3d.h's rd_lut3d__coord) in 14-bit fixed point, clamped to
 * the last cell; NaN and values <= 0 give 0. */
INL __m256i coord8(const struct k8 *k, __m256 v)
{
	v = _mm256_max_ps(_mm256_mul_ps(v, k->expo), _mm256_setzero_ps()); /* NaN -> 0 */
	__m256 c = _mm256_fmadd_ps(_mm256_cvtepi32_ps(_mm256_castps_si256(v)), k->cs, k->co);
	c = _mm256_min_ps(_mm256_max_ps(c, _mm256_setzero_ps()), k->ctop);
	return _mm256_cvtps_epi32(c);
}

/* Two nodes (indices i, j) as [node i, - | node j, -] (64 bits each). */
INL __m256i node2(const int16_t *q, uint32_t i, uint32_t j)
{
	__m128i a = _mm_loadl_epi64((const __m128i *)(const void *)(q + 4 * (size_t)i));
	__m128i b = _mm_loadu_si128((const __m128i *)(const void *)(q + 4 * (size_t)j));
	return _mm256_inserti128_si256(_mm256_castsi128_si256(a), b, 1);
}

/* Y[k] (k < 4) holds, for pixels k and k + 4, the 16-bit pairs (corner u,
 * corner v) of R, G, B, pad as 32-bit words; out: the R, G and B pairs of
 * pixels 0..7 (a 4x4 transpose in each 128-bit lane). */
INL void pairs_soa(const __m256i Y[4], __m256i out[3])
{
	__m256i t0 = _mm256_unpacklo_epi32(Y[0], Y[1]), t1 = _mm256_unpacklo_epi32(Y[2], Y[3]);
	__m256i t2 = _mm256_unpackhi_epi32(Y[0], Y[1]), t3 = _mm256_unpackhi_epi32(Y[2], Y[3]);
	out[0] = _mm256_unpacklo_epi64(t0, t1);
	out[1] = _mm256_unpackhi_epi64(t0, t1);
	out[2] = _mm256_unpacklo_epi64(t2, t3);
}

/* The tetrahedra of pixels src[0..7]: the node indices of their corners
 * c000 (t->i0), c000 + e_max (t->ia), c111 - e_min (t->ib) and c111 (i0 +
 * 1 + n + n^2), and the weights 1 - dmax, dmax - dmid, dmid - dmin, dmin
 * in 14 bits (they sum to 2^14). */
struct tet8 {
	uint32_t i0[8], ia[8], ib[8];
	__m256i w0, wa, wb, w1;
};

INL void tet8(const struct k8 *k, const float *src, struct tet8 *t)
{
	__m256 in[3];
	__m256i ci[3], key[3];
	deinterleave3(src, in);
#pragma GCC unroll 8
	for (int c = 0; c < 3; c++)
		ci[c] = coord8(k, in[c]);
	/* sort the fractions (shifted to the top, the index bits out),
	 * carrying each axis's stride in the low bits */
	key[0] = _mm256_or_si256(_mm256_slli_epi32(ci[0], KEY_SHIFT), _mm256_set1_epi32(1));
	key[1] = _mm256_or_si256(_mm256_slli_epi32(ci[1], KEY_SHIFT), k->n1);
	key[2] = _mm256_or_si256(_mm256_slli_epi32(ci[2], KEY_SHIFT), k->n2);
	__m256i hi = _mm256_max_epu32(key[0], key[1]), lo = _mm256_min_epu32(key[0], key[1]);
	__m256i kmax = _mm256_max_epu32(hi, key[2]), m = _mm256_min_epu32(hi, key[2]);
	__m256i kmid = _mm256_max_epu32(lo, m), kmin = _mm256_min_epu32(lo, m);
	__m256i dmax = _mm256_srli_epi32(kmax, KEY_SHIFT), dmid = _mm256_srli_epi32(kmid, KEY_SHIFT);
	__m256i dmin = _mm256_srli_epi32(kmin, KEY_SHIFT);
	const __m256i smask = _mm256_set1_epi32((1 << KEY_SHIFT) - 1);
	t->w0 = _mm256_sub_epi32(_mm256_set1_epi32(ONE), dmax);
	t->wa = _mm256_sub_epi32(dmax, dmid);
	t->wb = _mm256_sub_epi32(dmid, dmin);
	t->w1 = dmin;
	__m256i base = _mm256_add_epi32(
		_mm256_add_epi32(_mm256_srli_epi32(ci[0], FRAC_BITS),
				 _mm256_mullo_epi32(_mm256_srli_epi32(ci[1], FRAC_BITS), k->n1)),
		_mm256_mullo_epi32(_mm256_srli_epi32(ci[2], FRAC_BITS), k->n2));
	_mm256_store_si256((__m256i *)(void *)t->i0, base);
	_mm256_store_si256((__m256i *)(void *)t->ia, _mm256_add_epi32(base, _mm256_and_si256(kmax, smask)));
	_mm256_store_si256((__m256i *)(void *)t->ib, _mm256_sub_epi32(_mm256_add_epi32(base, k->nall),
								     _mm256_and_si256(kmin, smask)));
	/* read back as scalars (cheaper than the 24 vpextrd the compiler
	 * would otherwise make of it) */
	__asm__("" : "+m"(t->i0), "+m"(t->ia), "+m"(t->ib));
}

/* Tetrahedral interpolation of pixels src[0..7] in the 16-bit nodes:
 * sum[c] = the sum over the four corners of weight * node16 value, so
 * that the signal is (sum + 2^15 * 2^14) / (65535 * 2^14). */
INL void interp16(const struct k8 *k, const struct tet8 *tp, __m256i sum[3])
{
	const struct tet8 t = *tp;
	/* weights paired for pmaddwd as (c000, c111), (c000 + e_max, c111 - e_min) */
	__m256i w01 = _mm256_or_si256(t.w0, _mm256_slli_epi32(t.w1, 16));
	__m256i wab = _mm256_or_si256(t.wa, _mm256_slli_epi32(t.wb, 16));
	/* the corners' nodes, paired per channel, then per channel a sum */
	__m256i Y01[4], Yab[4], p01[3], pab[3];
#pragma GCC unroll 8
	for (int j = 0; j < 4; j++) {
		Y01[j] = _mm256_unpacklo_epi16(node2(k->q0, t.i0[j], t.i0[j + 4]),
					       node2(k->q1, t.i0[j], t.i0[j + 4]));
		Yab[j] = _mm256_unpacklo_epi16(node2(k->q0, t.ia[j], t.ia[j + 4]),
					       node2(k->q0, t.ib[j], t.ib[j + 4]));
	}
	pairs_soa(Y01, p01);
	pairs_soa(Yab, pab);
#pragma GCC unroll 8
	for (int c = 0; c < 3; c++)
		sum[c] = _mm256_add_epi32(_mm256_madd_epi16(p01[c], w01), _mm256_madd_epi16(pab[c], wab));
}

INL void lut8(const struct k8 *k, const float *src, __m256i sum[3])
{
	struct tet8 t;
	tet8(k, src, &t);
	interp16(k, &t, sum);
}

/* The dither of pixels x .. x + 7 of a row (xv: their x), frame.c's
 * tri_noise plus bias; by[i] = 0.00583715 (y + off[i][1]). */
INL __m256 ign8(__m256 xo, float by)
{
	__m256 t = _mm256_fmadd_ps(_mm256_set1_ps(0.06711056f), xo, _mm256_set1_ps(by));
	t = _mm256_sub_ps(t, _mm256_floor_ps(t));
	t = _mm256_mul_ps(t, _mm256_set1_ps(52.9829189f));
	return _mm256_sub_ps(t, _mm256_floor_ps(t));
}

INL void noise8(const struct k8 *k, __m256 xv, const float by[2], float bias, __m256 noise[3])
{
	__m256 u1 = ign8(_mm256_add_ps(xv, _mm256_set1_ps(k->off[0][0])), by[0]);
	__m256 u2 = ign8(_mm256_add_ps(xv, _mm256_set1_ps(k->off[1][0])), by[1]);
	/* fract(u1 + c phi1) + fract(u2 + c phi2) - 1 + bias; phi1 + phi2 = 1 */
	__m256 s = _mm256_add_ps(u1, u2);
	noise[0] = _mm256_add_ps(s, _mm256_set1_ps(bias - 1.0f));
#pragma GCC unroll 8
	for (int c = 1; c < 3; c++) {
		__m256 a1 = _mm256_add_ps(u1, _mm256_set1_ps((float)c * 0.38196601f));
		__m256 a2 = _mm256_add_ps(u2, _mm256_set1_ps((float)c * 0.61803399f));
		__m256 f = _mm256_add_ps(_mm256_floor_ps(a1), _mm256_floor_ps(a2));
		noise[c] = _mm256_sub_ps(_mm256_add_ps(s, _mm256_set1_ps((float)c - 1.0f + bias)), f);
	}
}

/* The light of n pixels' largest codes, summed (four chains). */
#define QBUF 256
INL double fall_sum(const float *nits, const uint16_t *q, int n)
{
	float f[4] = {0, 0, 0, 0};
	for (int i = 0; i < n; i += 4) { /* n is a multiple of 8 */
		f[0] += nits[q[i]];
		f[1] += nits[q[i + 1]];
		f[2] += nits[q[i + 2]];
		f[3] += nits[q[i + 3]];
	}
	return (double)f[0] + f[1] + f[2] + f[3];
}

/* Rows [y0, y1) into RGBA8 (levels 255) or RGB10A2 (levels 1023), with or
 * without light levels; fmt and with_levels are constants where this is
 * inlined. */
INL int rows(const struct k8 *k, const float *rgb, int width, int y0, int y1,
	     enum rd_frame_format fmt, unsigned char *out, size_t stride, const float *nits,
	     double *max_cll, double *fall, const int with_levels)
{
	const int L = k->levels;
	/* code = sig * L + 0.5 + noise, sig = (sum + 2^29) / (65535 * 2^14) */
	const __m256 ks = _mm256_set1_ps((float)((double)L / (65535.0 * ONE)));
	const float bias = (float)(0.5 + (double)L * 32768.0 / 65535.0);
	const __m256i lv = _mm256_set1_epi32(L);
	int done = width & ~7;
	__m256i cmax = _mm256_setzero_si256();
	double fsum = 0;
	uint16_t qb[QBUF] __attribute__((aligned(32)));

	for (int y = y0; y < y1; y++) {
		const float *src = rgb + 3 * (size_t)y * (size_t)width;
		unsigned char *row = out + (size_t)y * stride;
		float by[2] = {0.00583715f * ((float)y + k->off[0][1]),
			       0.00583715f * ((float)y + k->off[1][1])};
		/* the row's dither, plus the bias, once for the 64 columns it
		 * repeats over */
		float nzt[3][64] __attribute__((aligned(32)));
		__m256 xv = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
		for (int x = 0; x < 64; x += 8, xv = _mm256_add_ps(xv, _mm256_set1_ps(8.0f))) {
			__m256 nz[3];
			noise8(k, xv, by, bias, nz);
#pragma GCC unroll 8
			for (int c = 0; c < 3; c++)
				_mm256_store_ps(nzt[c] + x, nz[c]);
		}
		/* the tetrahedra one group ahead of the lookups, so that the
		 * next group's indices are ready when its loads issue */
		struct tet8 t[2];
		if (done)
			tet8(k, src, &t[0]);
		for (int x = 0, i = 0; x < done; x += 8, i ^= 1) {
			__m256i sum[3], q[3];
			if (x + 8 < done)
				tet8(k, src + 3 * (size_t)(x + 8), &t[i ^ 1]);
			interp16(k, &t[i], sum);
#pragma GCC unroll 8
			for (int c = 0; c < 3; c++) /* truncation: the sum is >= 0 */
				q[c] = _mm256_cvttps_epi32(_mm256_fmadd_ps(
					_mm256_cvtepi32_ps(sum[c]), ks, _mm256_load_ps(nzt[c] + (x & 63))));
			__m256i w, qm = _mm256_setzero_si256();
			if (fmt == RD_FRAME_RGBA8) {
				/* saturating packs clamp to 0..255; per lane R0-3
				 * G0-3 B0-3 A0-3, then pixel by pixel */
				__m256i rg = _mm256_packus_epi32(q[0], q[1]);
				__m256i ba = _mm256_packus_epi32(q[2], _mm256_set1_epi32(255));
				w = _mm256_shuffle_epi8(_mm256_packus_epi16(rg, ba),
							_mm256_setr_epi8(0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14,
									 3, 7, 11, 15, 0, 4, 8, 12, 1, 5, 9,
									 13, 2, 6, 10, 14, 3, 7, 11, 15));
				if (with_levels)
					qm = _mm256_min_epi32(
						_mm256_max_epi32(_mm256_max_epi32(q[0], q[1]), q[2]), lv);
			} else {
#pragma GCC unroll 8
				for (int c = 0; c < 3; c++) /* q >= 0: the sum is */
					q[c] = _mm256_min_epi32(q[c], lv);
				w = _mm256_or_si256(
					_mm256_or_si256(q[0], _mm256_slli_epi32(q[1], 10)),
					_mm256_or_si256(_mm256_slli_epi32(q[2], 20),
							_mm256_set1_epi32((int)0xc0000000u)));
				if (with_levels)
					qm = _mm256_max_epi32(_mm256_max_epi32(q[0], q[1]), q[2]);
			}
			_mm256_storeu_si256((__m256i *)(void *)(row + 4 * (size_t)x), w);
			if (with_levels) {
				/* MaxCLL from the largest code (nits rise with the
				 * code); FALL: the pixels' largest codes kept as 16
				 * bits, their light summed once QBUF of them are in
				 * (a loop of its own: lookups here slow this one) */
				cmax = _mm256_max_epi32(cmax, qm);
				__m256i q16 = _mm256_packus_epi32(qm, qm);
				_mm_store_si128((__m128i *)(void *)(qb + (x & (QBUF - 1))),
						_mm256_castsi256_si128(_mm256_permute4x64_epi64(q16, 0x08)));
				if (((x + 8) & (QBUF - 1)) == 0 || x + 8 >= done)
					fsum += fall_sum(nits, qb, ((x + 8 - 1) & (QBUF - 1)) + 1);
			}
		}
	}
	if (with_levels && done) {
		int32_t c8[8];
		_mm256_storeu_si256((__m256i *)(void *)c8, cmax);
#pragma GCC unroll 8
		for (int j = 0; j < 8; j++)
			*max_cll = nits[c8[j]] > *max_cll ? nits[c8[j]] : *max_cll;
		*fall += fsum;
	}
	return done;
}

/* Two float nodes (indices i, j) as [node i | node j]. */
INL __m256 fnode2(const float *f, uint32_t i, uint32_t j)
{
	return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(f + 4 * (size_t)i)),
				    _mm_load_ps(f + 4 * (size_t)j), 1);
}

/* Rows [y0, y1) into RGBA16F from the float nodes (scRGB), two pixels a
 * vector: [R G B 1] as half floats is a pixel's 8 bytes. Light levels:
 * 80 cd/m^2 times the pixel's largest channel (at least 0), as frame.c. */
INL int rows16f(const struct k8 *k, const float *rgb, int width, int y0, int y1, unsigned char *out,
		size_t stride, double *max_cll, double *fall, const int with_levels)
{
	int done = width & ~7;
	const __m256 inv = _mm256_set1_ps(1.0f / ONE);
	__m256 cmax = _mm256_setzero_ps();
	double fsum = 0;
	for (int y = y0; y < y1; y++) {
		const float *src = rgb + 3 * (size_t)y * (size_t)width;
		unsigned char *row = out + (size_t)y * stride;
		__m256 rsum = _mm256_setzero_ps();
		struct tet8 tt[2]; /* one group ahead, as rows() */
		if (done)
			tet8(k, src, &tt[0]);
		for (int x = 0, i = 0; x < done; x += 8, i ^= 1) {
			if (x + 8 < done)
				tet8(k, src + 3 * (size_t)(x + 8), &tt[i ^ 1]);
			const struct tet8 t = tt[i];
			__m256 w0 = _mm256_mul_ps(_mm256_cvtepi32_ps(t.w0), inv);
			__m256 wa = _mm256_mul_ps(_mm256_cvtepi32_ps(t.wa), inv);
			__m256 wb = _mm256_mul_ps(_mm256_cvtepi32_ps(t.wb), inv);
			__m256 w1 = _mm256_mul_ps(_mm256_cvtepi32_ps(t.w1), inv);
#pragma GCC unroll 8
			for (int j = 0; j < 8; j += 2) {
				/* pixels j, j + 1: each one's weights across its lane */
				__m256i pj = _mm256_setr_epi32(j, j, j, j, j + 1, j + 1, j + 1, j + 1);
				__m256 v = _mm256_mul_ps(_mm256_permutevar8x32_ps(w0, pj),
							 fnode2(k->f0, t.i0[j], t.i0[j + 1]));
				v = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(wa, pj),
						    fnode2(k->f0, t.ia[j], t.ia[j + 1]), v);
				v = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(wb, pj),
						    fnode2(k->f0, t.ib[j], t.ib[j + 1]), v);
				v = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(w1, pj),
						    fnode2(k->f1, t.i0[j], t.i0[j + 1]), v);
				__m256 px = _mm256_blend_ps(v, _mm256_set1_ps(1.0f), 0x88);
				_mm_storeu_si128((__m128i *)(void *)(row + 8 * (size_t)(x + j)),
						 _mm256_cvtps_ph(px, _MM_FROUND_TO_NEAREST_INT));
				if (with_levels) {
					/* the largest of R, G, B (and 0) in every lane */
					__m256 m = _mm256_blend_ps(v, _mm256_setzero_ps(), 0x88);
					m = _mm256_max_ps(m, _mm256_permute_ps(m, _MM_SHUFFLE(2, 3, 0, 1)));
					m = _mm256_max_ps(m, _mm256_permute_ps(m, _MM_SHUFFLE(1, 0, 3, 2)));
					cmax = _mm256_max_ps(cmax, m);
					rsum = _mm256_add_ps(rsum, m);
				}
			}
		}
		if (with_levels) {
			float s8[8];
			_mm256_storeu_ps(s8, rsum);
			fsum += ((double)s8[0] + s8[4]) * 80.0; /* the lanes of a pixel are equal */
		}
	}
	if (with_levels && done) {
		float c8[8];
		_mm256_storeu_ps(c8, cmax);
		for (int j = 0; j < 8; j++)
			*max_cll = 80.0 * c8[j] > *max_cll ? 80.0 * c8[j] : *max_cll;
		*fall += fsum;
	}
	return done;
}

TGT int rd_frame__encode_avx2(const struct rd_lut3d *l, float exposure, const float *rgb, int width,
			      int y0, int y1, const float off[6][2], enum rd_frame_format fmt,
			      void *out, size_t stride, int levels, const float *nits,
			      double *max_cll, double *fall)
{
	struct k8 k;
	unsigned char *o = out;
	if (fmt == RD_FRAME_RGBA16F) {
		/* scRGB only: the levels of other displays need their curve */
		if (l->aces.display != RD_DISPLAY_SCRGB)
			return 0;
		k8_init(&k, l, exposure, off, 1);
		return levels ? rows16f(&k, rgb, width, y0, y1, o, stride, max_cll, fall, 1)
			      : rows16f(&k, rgb, width, y0, y1, o, stride, NULL, NULL, 0);
	}
	if (!l->node16 || (fmt != RD_FRAME_RGBA8 && fmt != RD_FRAME_RGB10A2))
		return 0;
	k8_init(&k, l, exposure, off, fmt == RD_FRAME_RGBA8 ? 255 : 1023);
	if (fmt == RD_FRAME_RGBA8)
		return levels ? rows(&k, rgb, width, y0, y1, RD_FRAME_RGBA8, o, stride, nits, max_cll,
				     fall, 1)
			      : rows(&k, rgb, width, y0, y1, RD_FRAME_RGBA8, o, stride, NULL, NULL, NULL, 0);
	return levels ? rows(&k, rgb, width, y0, y1, RD_FRAME_RGB10A2, o, stride, nits, max_cll, fall, 1)
		      : rows(&k, rgb, width, y0, y1, RD_FRAME_RGB10A2, o, stride, NULL, NULL, NULL, 0);
}

TGT int rd_frame__signal_avx2(const struct rd_lut3d *l, float exposure, const float *rgb, int width,
			      int y0, int y1, float *out)
{
	struct k8 k;
	float off[6][2] = {{0}};
	int done = width & ~7;
	if (!l->node16 || !rd_frame__have_avx2())
		return 0;
	k8_init(&k, l, exposure, off, 1);
	for (int y = y0; y < y1; y++)
		for (int x = 0; x < done; x += 8) {
			size_t i = 3 * ((size_t)y * (size_t)width + (size_t)x);
			__m256i sum[3];
			float s[3][8];
			lut8(&k, rgb + i, sum);
#pragma GCC unroll 8
			for (int c = 0; c < 3; c++)
				_mm256_storeu_ps(s[c], _mm256_fmadd_ps(_mm256_cvtepi32_ps(sum[c]),
								       _mm256_set1_ps((float)(1.0 / (65535.0 * ONE))),
								       _mm256_set1_ps((float)(32768.0 / 65535.0))));
#pragma GCC unroll 8
			for (int j = 0; j < 8; j++)
#pragma GCC unroll 8
				for (int c = 0; c < 3; c++)
					out[i + 3 * (size_t)j + (size_t)c] = s[c][j];
		}
	return done;
}
