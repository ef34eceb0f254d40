/* The frame encoder's AVX2 path: eight pixels at a time through the LUT
 * (gathers, the tetrahedron chosen with masks), dither and quantisation,
 * the same arithmetic as frame.c's scalar loop (FMA contraction may move a
 * code by one where a value sits on a rounding boundary). Compiled for
 * AVX2 + FMA by target attributes and chosen at run time. color/ */
#include <immintrin.h>
#include <math.h>

#include "frame_int.h"

int rd_frame__have_avx2(void)
{
	static int have = -1;
	int h = __atomic_load_n(&have, __ATOMIC_RELAXED);
	if (h < 0) {
		__builtin_cpu_init();
		h = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
		__atomic_store_n(&have, h, __ATOMIC_RELAXED);
	}
	return h;
}

#define TGT __attribute__((target("avx2,fma")))

TGT static inline __m256 ign8(__m256 x, __m256 y)
{
	__m256 t = _mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(0.06711056f), x),
				 _mm256_mul_ps(_mm256_set1_ps(0.00583715f), y));
	t = _mm256_sub_ps(t, _mm256_floor_ps(t));
	t = _mm256_mul_ps(t, _mm256_set1_ps(52.9829189f));
	return _mm256_sub_ps(t, _mm256_floor_ps(t));
}

/* Eight RGB pixels (24 floats) into three vectors of R, G and B. */
TGT static inline void deinterleave3(const float *p, __m256 out[3])
{
	__m256 a = _mm256_loadu_ps(p), b = _mm256_loadu_ps(p + 8), c = _mm256_loadu_ps(p + 16);
	/* a = r0 g0 b0 r1 g1 b1 r2 g2, b = b2 r3 g3 b3 r4 g4 b4 r5,
	 * c = g5 b5 r6 g6 b6 r7 g7 b7 */
	__m256 ra = _mm256_permutevar8x32_ps(a, _mm256_setr_epi32(0, 3, 6, 0, 0, 0, 0, 0));
	__m256 rb = _mm256_permutevar8x32_ps(b, _mm256_setr_epi32(0, 0, 0, 1, 4, 7, 0, 0));
	__m256 rc = _mm256_permutevar8x32_ps(c, _mm256_setr_epi32(0, 0, 0, 0, 0, 0, 2, 5));
	out[0] = _mm256_blend_ps(_mm256_blend_ps(ra, rb, 0x38), rc, 0xc0);
	__m256 ga = _mm256_permutevar8x32_ps(a, _mm256_setr_epi32(1, 4, 7, 0, 0, 0, 0, 0));
	__m256 gb = _mm256_permutevar8x32_ps(b, _mm256_setr_epi32(0, 0, 0, 2, 5, 0, 0, 0));
	__m256 gc = _mm256_permutevar8x32_ps(c, _mm256_setr_epi32(0, 0, 0, 0, 0, 0, 3, 6));
	gc = _mm256_blend_ps(gc, _mm256_permutevar8x32_ps(c, _mm256_setr_epi32(0, 0, 0, 0, 0, 0, 0, 0)), 0x20);
	out[1] = _mm256_blend_ps(_mm256_blend_ps(ga, gb, 0x18), gc, 0xe0);
	__m256 ba = _mm256_permutevar8x32_ps(a, _mm256_setr_epi32(2, 5, 0, 0, 0, 0, 0, 0));
	__m256 bb = _mm256_permutevar8x32_ps(b, _mm256_setr_epi32(0, 0, 0, 3, 6, 0, 0, 0));
	bb = _mm256_blend_ps(bb, _mm256_permutevar8x32_ps(b, _mm256_setr_epi32(0, 0, 0, 0, 0, 0, 0, 0)), 0x04);
	__m256 bc = _mm256_permutevar8x32_ps(c, _mm256_setr_epi32(0, 0, 0, 0, 0, 1, 4, 7));
	out[2] = _mm256_blend_ps(_mm256_blend_ps(ba, bb, 0x1c), bc, 0xe0);
}

/* The R, G, B of eight 16-bit nodes (indices idx) as floats in 0..1: two
 * 4-wide 64-bit gathers, then the 16-bit fields regrouped by channel. */
TGT static inline void corner16(const uint16_t *nodes, __m256i idx, __m256 out[3])
{
	const long long *base = (const long long *)(const void *)nodes;
	__m256i lo = _mm256_i32gather_epi64(base, _mm256_castsi256_si128(idx), 8);
	__m256i hi = _mm256_i32gather_epi64(base, _mm256_extracti128_si256(idx, 1), 8);
	/* per 128-bit lane (two nodes): R0 R1 G0 G1 B0 B1 x x as 16-bit pairs */
	const __m256i sh = _mm256_setr_epi8(0, 1, 8, 9, 2, 3, 10, 11, 4, 5, 12, 13, 6, 7, 14, 15,
					    0, 1, 8, 9, 2, 3, 10, 11, 4, 5, 12, 13, 6, 7, 14, 15);
	const __m256i pm = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
	lo = _mm256_permutevar8x32_epi32(_mm256_shuffle_epi8(lo, sh), pm); /* R0-3 G0-3 B0-3 x */
	hi = _mm256_permutevar8x32_epi32(_mm256_shuffle_epi8(hi, sh), pm); /* R4-7 G4-7 B4-7 x */
	__m256i rb = _mm256_unpacklo_epi64(lo, hi); /* lane 0: R0-7, lane 1: B0-7 */
	__m256i gx = _mm256_unpackhi_epi64(lo, hi); /* lane 0: G0-7 */
	/* in code units: the caller's weights carry the 1 / 65535 */
	out[0] = _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm256_castsi256_si128(rb)));
	out[1] = _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm256_castsi256_si128(gx)));
	out[2] = _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm256_extracti128_si256(rb, 1)));
}

TGT static inline __m256 coord8(const struct rd_lut3d *l, __m256 v)
{
	__m256i bits = _mm256_castps_si256(v);
	__m256i lo = _mm256_set1_epi32((int)l->lo_bits);
	__m256 above = _mm256_castsi256_ps(_mm256_cmpgt_epi32(bits, lo));
	__m256 c = _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_sub_epi32(bits, lo)),
				 _mm256_set1_ps(l->scale));
	c = _mm256_min_ps(c, _mm256_set1_ps((float)(l->n - 1)));
	return _mm256_and_ps(c, above);
}

TGT static inline __m256 sel(__m256 m, __m256 a, __m256 b) /* m ? a : b */
{
	return _mm256_blendv_ps(b, a, m);
}

TGT int rd_frame__encode_avx2(const struct rd_lut3d *l, float exposure, const float *src, int width,
			      int y, const float off[6][2], enum rd_frame_format fmt,
			      unsigned char *row, const float *nits, double *max_cll, double *fall)
{
	const int n = l->n;
	const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
	const __m256 expo = _mm256_set1_ps(exposure);
	const __m256i sr = _mm256_set1_epi32(1), sg = _mm256_set1_epi32(n),
		      sb = _mm256_set1_epi32(n * n), sall = _mm256_set1_epi32(1 + n + n * n);
	const int levels = fmt == RD_FRAME_RGBA8 ? 255 : 1023;
	const __m256 lv = _mm256_set1_ps((float)levels), half = _mm256_set1_ps(0.5f);
	const __m256i qmaxv = _mm256_set1_epi32(levels);
	const __m256 yv = _mm256_set1_ps((float)y);
	__m256 cll = zero, sum = zero;
	int x = 0;

	for (; x + 8 <= width; x += 8) {
		const float *p = src + 3 * (size_t)x;
		__m256 d[3];
		__m256i ii[3];
		__m256 in3[3];
		deinterleave3(p, in3);
		for (int c = 0; c < 3; c++) {
			__m256 v = _mm256_mul_ps(in3[c], expo);
			v = _mm256_max_ps(v, zero); /* NaN and negatives -> 0 */
			__m256 f = coord8(l, v);
			__m256i i = _mm256_min_epi32(_mm256_cvttps_epi32(f), _mm256_set1_epi32(n - 2));
			ii[c] = i;
			d[c] = _mm256_sub_ps(f, _mm256_cvtepi32_ps(i));
		}
		__m256i base = _mm256_add_epi32(
			_mm256_mullo_epi32(_mm256_add_epi32(_mm256_mullo_epi32(ii[2], sg), ii[1]), sg),
			ii[0]);
		/* the tetrahedron, with frame.c's (lut3d.h's) tie-breaking */
		__m256 dr = d[0], dg = d[1], db = d[2];
		__m256 A = _mm256_cmp_ps(dr, dg, _CMP_GE_OQ), B = _mm256_cmp_ps(dg, db, _CMP_GE_OQ);
		__m256 C = _mm256_cmp_ps(dr, db, _CMP_GE_OQ), D = _mm256_cmp_ps(db, dg, _CMP_GE_OQ);
		__m256 E = _mm256_cmp_ps(db, dr, _CMP_GE_OQ);
		/* inside the dr >= dg branch: r>g>b (B), r>b>g (C), b>r>g; else
		 * b>g>r (D), g>b>r (E), g>r>b */
		__m256 dmax_a = sel(B, dr, sel(C, dr, db)), dmid_a = sel(B, dg, sel(C, db, dr));
		__m256 dmin_a = sel(B, db, dg);
		__m256 dmax_b = sel(D, db, dg), dmid_b = sel(D, dg, sel(E, db, dr));
		__m256 dmin_b = sel(D, dr, sel(E, dr, db));
		__m256 dmax = sel(A, dmax_a, dmax_b), dmid = sel(A, dmid_a, dmid_b);
		__m256 dmin = sel(A, dmin_a, dmin_b);
		__m256i omax_a = _mm256_castps_si256(sel(B, _mm256_castsi256_ps(sr),
						 sel(C, _mm256_castsi256_ps(sr), _mm256_castsi256_ps(sb))));
		__m256i omin_a = _mm256_castps_si256(sel(B, _mm256_castsi256_ps(sb), _mm256_castsi256_ps(sg)));
		__m256i omax_b = _mm256_castps_si256(sel(D, _mm256_castsi256_ps(sb), _mm256_castsi256_ps(sg)));
		__m256i omin_b = _mm256_castps_si256(sel(D, _mm256_castsi256_ps(sr),
						 sel(E, _mm256_castsi256_ps(sr), _mm256_castsi256_ps(sb))));
		__m256i omax = _mm256_castps_si256(sel(A, _mm256_castsi256_ps(omax_a), _mm256_castsi256_ps(omax_b)));
		__m256i omin = _mm256_castps_si256(sel(A, _mm256_castsi256_ps(omin_a), _mm256_castsi256_ps(omin_b)));
		__m256 w0 = _mm256_sub_ps(one, dmax), w1 = _mm256_sub_ps(dmax, dmid);
		__m256 w2 = _mm256_sub_ps(dmid, dmin), w3 = dmin;
		__m256i i0 = _mm256_slli_epi32(base, 2);
		__m256i ia = _mm256_slli_epi32(_mm256_add_epi32(base, omax), 2);
		__m256i ib = _mm256_slli_epi32(_mm256_sub_epi32(_mm256_add_epi32(base, sall), omin), 2);
		__m256i i1 = _mm256_slli_epi32(_mm256_add_epi32(base, sall), 2);

		__m256i q[3], qm;
		__m256 sig[3];
		if (l->node16) {
			/* node indices (not float offsets): base + corner offsets */
			__m256i c0 = base, ca = _mm256_add_epi32(base, omax);
			__m256i cb = _mm256_sub_epi32(_mm256_add_epi32(base, sall), omin);
			__m256i c1 = _mm256_add_epi32(base, sall);
			__m256 k0[3], ka[3], kb[3], k1[3];
			corner16(l->node16, c0, k0);
			corner16(l->node16, ca, ka);
			corner16(l->node16, cb, kb);
			corner16(l->node16, c1, k1);
			const __m256 inv = _mm256_set1_ps(1.0f / 65535.0f);
			__m256 v0 = _mm256_mul_ps(w0, inv), v1 = _mm256_mul_ps(w1, inv);
			__m256 v2 = _mm256_mul_ps(w2, inv), v3 = _mm256_mul_ps(w3, inv);
			for (int c = 0; c < 3; c++) {
				__m256 v = _mm256_mul_ps(v0, k0[c]);
				v = _mm256_add_ps(v, _mm256_mul_ps(v1, ka[c]));
				v = _mm256_add_ps(v, _mm256_mul_ps(v2, kb[c]));
				sig[c] = _mm256_add_ps(v, _mm256_mul_ps(v3, k1[c]));
			}
		} else {
			for (int c = 0; c < 3; c++) {
				const float *nd = l->node + c;
				__m256 v = _mm256_mul_ps(w0, _mm256_i32gather_ps(nd, i0, 4));
				v = _mm256_add_ps(v, _mm256_mul_ps(w1, _mm256_i32gather_ps(nd, ia, 4)));
				v = _mm256_add_ps(v, _mm256_mul_ps(w2, _mm256_i32gather_ps(nd, ib, 4)));
				sig[c] = _mm256_add_ps(v, _mm256_mul_ps(w3, _mm256_i32gather_ps(nd, i1, 4)));
			}
		}
		__m256 xv = _mm256_add_ps(_mm256_set1_ps((float)x), _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7));
		__m256 u1 = ign8(_mm256_add_ps(xv, _mm256_set1_ps(off[0][0])),
				 _mm256_add_ps(yv, _mm256_set1_ps(off[0][1])));
		__m256 u2 = ign8(_mm256_add_ps(xv, _mm256_set1_ps(off[1][0])),
				 _mm256_add_ps(yv, _mm256_set1_ps(off[1][1])));
		for (int c = 0; c < 3; c++) {
			__m256 s = sig[c];
			__m256 f1 = _mm256_add_ps(u1, _mm256_set1_ps((float)c * 0.38196601f));
			__m256 f2 = _mm256_add_ps(u2, _mm256_set1_ps((float)c * 0.61803399f));
			f1 = _mm256_sub_ps(f1, _mm256_floor_ps(f1));
			f2 = _mm256_sub_ps(f2, _mm256_floor_ps(f2));
			__m256 nz = _mm256_sub_ps(_mm256_add_ps(f1, f2), one);
			__m256 qf = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(s, lv), half), nz);
			qf = _mm256_max_ps(qf, zero); /* NaN and below 0 -> code 0 */
			q[c] = _mm256_min_epi32(_mm256_cvttps_epi32(qf), qmaxv);
		}
		__m256i w;
		if (fmt == RD_FRAME_RGBA8)
			w = _mm256_or_si256(
				_mm256_or_si256(q[0], _mm256_slli_epi32(q[1], 8)),
				_mm256_or_si256(_mm256_slli_epi32(q[2], 16), _mm256_set1_epi32((int)0xff000000u)));
		else
			w = _mm256_or_si256(
				_mm256_or_si256(q[0], _mm256_slli_epi32(q[1], 10)),
				_mm256_or_si256(_mm256_slli_epi32(q[2], 20), _mm256_set1_epi32((int)0xc0000000u)));
		_mm256_storeu_si256((__m256i *)(void *)(row + 4 * (size_t)x), w);
		if (nits) {
			qm = _mm256_max_epi32(q[0], _mm256_max_epi32(q[1], q[2]));
			__m256 lum = _mm256_i32gather_ps(nits, qm, 4);
			cll = _mm256_max_ps(cll, lum);
			sum = _mm256_add_ps(sum, lum);
		}
	}
	if (nits && x) {
		float c8[8], s8[8];
		_mm256_storeu_ps(c8, cll);
		_mm256_storeu_ps(s8, sum);
		for (int k = 0; k < 8; k++) {
			*max_cll = c8[k] > *max_cll ? c8[k] : *max_cll;
			*fall += s8[k];
		}
	}
	return x;
}
