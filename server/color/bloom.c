/* Bloom in the rendering space, before exposure: an HSV-V bright pass above
 * the EV100 maximum luminance, a Gaussian pyramid, blurred and summed back.
 * color/ */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "bloom.h"
#include "core/mem.h"

/* 4-wide float SIMD through GCC/Clang vector extensions: SSE on x86-64,
 * NEON on arm64. Loads and stores go through memcpy (unaligned). Why not
 * plain loops: at -O2 GCC vectorizes only loops whose trip count is a
 * known multiple of the vector width. */
typedef float bloom_v4 __attribute__((vector_size(16)));
typedef int32_t bloom_i4 __attribute__((vector_size(16)));
#ifdef __clang__
#define BLOOM_SHUF(a, b, i, j, k, l) __builtin_shufflevector(a, b, i, j, k, l)
#else
#define BLOOM_SHUF(a, b, i, j, k, l) __builtin_shuffle(a, b, (bloom_i4){i, j, k, l})
#endif

static inline bloom_v4 v4_load(const float *p)
{
	bloom_v4 v;

	memcpy(&v, p, sizeof(v));
	return v;
}

static inline void v4_store(float *p, bloom_v4 v) { memcpy(p, &v, sizeof(v)); }

static inline bloom_v4 v4_set1(float x) { return (bloom_v4){x, x, x, x}; }

/* m ? a : b, lane by lane, for a comparison's mask m */
static inline bloom_v4 v4_select(bloom_i4 m, bloom_v4 a, bloom_v4 b)
{
	return (bloom_v4)(((bloom_i4)a & m) | ((bloom_i4)b & ~m));
}

/* Why this pyramid: the downsample is the 6-tap binomial [1 5 10 10 5 1]/32
 * at stride 2 (coarse sample j sits between fine 2j and 2j + 1) and the
 * upsample its transpose times 2, (1 10 5)/16 and (5 10 1)/16 on the two
 * phases. Each fine pixel gives half of itself to a coarse row and each
 * coarse one twice itself back, so the chain keeps the bright part's
 * energy and centroid; the 6 taps keep a single pixel's blob symmetric to
 * about 1 % of its peak wherever it sits (4 taps: 3 %; 5-tap filters on
 * even samples are exactly symmetric but lose up to half the energy of a
 * light at a border).
 * Every level, and the blur, extends rows and columns by half-sample
 * mirroring (-1 -> 0, n -> n - 1): that makes each filter's matrix keep
 * both constants and energy up to the border, exactly for even sizes. No
 * linear stride-2 filter pair can do both for an odd size; a level of odd
 * size mirrors its last row or column into the pair it lacks, which keeps
 * constants and counts the light near that edge up to 1.3 times.
 * Level l (1/2^l of the size) is blurred with a Gaussian of about SIGMA0
 * of its pixels, so the levels' Gaussians double in width, the widest
 * being the user's radius; each is summed with weight 1/L. (SIGMA0 2
 * makes the blob 30 times more symmetric and the dense case 30 % slower.)
 * Rows that are exactly 0 are flagged and skipped at every level, so a
 * frame with a few lights pays for the rows their bloom reaches. */
#define BLOOM_CAP 1e32f   /* bright values are limited to this: no inf */
#define BLOOM_SIGMA0 1.5f /* per-level blur, in level pixels */
#define BLOOM_TAPS_MAX 12 /* blur half-width cap */
#define BLOOM_PAD (BLOOM_TAPS_MAX + 4)

void rd_bloom_params_default(struct rd_bloom_params *p)
{
	p->enabled = 1;
	p->ev100 = 0.0f;
	p->threshold_scale = 1.0f;
	p->radius = 0.04f;
	p->intensity = 1.0f;
}

float rd_bloom_threshold(const struct rd_bloom_params *p)
{
	return (float)((double)p->threshold_scale * (78.0 / (100.0 * 0.65)) *
		       exp2((double)p->ev100));
}

/* Scratch */

static size_t bloom_round4(size_t n) { return (n + 3) & ~(size_t)3; }
static size_t bloom_round16(size_t n) { return (n + 15) & ~(size_t)15; }

void rd_bloom_scratch_release(struct rd_bloom_scratch *s)
{
	if (!s)
		return;
	rd_aligned_free(s->block);
	memset(s, 0, sizeof(*s));
}

/* Carves the block (or, with base NULL, counts its floats). Rows of every
 * buffer have a multiple of 4 floats plus slack, so that the SIMD loops
 * may run to the next multiple of 4 (8 for expanded rows). */
static size_t bloom_carve(struct rd_bloom_scratch *s, float *base)
{
	size_t n = 0, wr = bloom_round16((size_t)s->width + 16);
	size_t plane1 = bloom_round16((size_t)s->level[1].stride * (size_t)s->level[1].h);

#define BLOOM_TAKE(ptr, count)                                                \
	do {                                                                  \
		if (base)                                                     \
			(ptr) = base + n;                                     \
		n += bloom_round16(count);                                    \
	} while (0)
	for (int l = 1; l <= s->levels; l++)
		for (int c = 0; c < 3; c++)
			BLOOM_TAKE(s->level[l].plane[c],
				   (size_t)s->level[l].stride * (size_t)s->level[l].h);
	for (int c = 0; c < 3; c++)
		BLOOM_TAKE(s->tmp[c], plane1);
	BLOOM_TAKE(s->ring, 8 * 3 * wr);
	for (int c = 0; c < 3; c++)
		BLOOM_TAKE(s->up[c], wr);
	/* the single rows are used from an offset of 16 floats */
	BLOOM_TAKE(s->row, wr + 32);
	BLOOM_TAKE(s->even, wr / 2 + 32);
	BLOOM_TAKE(s->odd, wr / 2 + 32);
	BLOOM_TAKE(s->pad, wr + 2 * BLOOM_PAD + 32);
	/* row flags, 4 to a float */
	for (int l = 1; l <= s->levels; l++) {
		float *f = NULL;

		BLOOM_TAKE(f, (size_t)s->level[l].h / 4 + 1);
		s->level[l].nz = (unsigned char *)f;
	}
	{
		float *f = NULL;

		BLOOM_TAKE(f, (size_t)s->level[1].h / 4 + 1);
		s->tmp_nz = (unsigned char *)f;
	}
#undef BLOOM_TAKE
	return n;
}

enum rd_status rd_bloom_scratch_init(struct rd_bloom_scratch *s, int width,
				     int height, struct rd_error *err)
{
	size_t total;
	int w, h, l;

	memset(s, 0, sizeof(*s));
	if (width < 1 || height < 1 || width > RD_BLOOM_MAX_SIZE || height > RD_BLOOM_MAX_SIZE)
		return rd_error_set(err, RD_ERR_INPUT, "bloom: image size %dx%d outside 1..%d",
				    width, height, RD_BLOOM_MAX_SIZE);
	/* Level sizes: ceil(n/2), down to 1x1 (always one level) */
	w = width;
	h = height;
	for (l = 1; l <= RD_BLOOM_MAX_LEVELS && (l == 1 || w > 1 || h > 1); l++) {
		w = (w + 1) / 2;
		h = (h + 1) / 2;
		s->level[l].w = w;
		s->level[l].h = h;
		s->level[l].stride = (int)bloom_round4((size_t)w);
	}
	s->levels = l - 1;
	s->width = width;
	s->height = height;
	total = bloom_carve(s, NULL);
	s->block = rd_aligned_alloc(total * sizeof(float));
	if (!s->block) {
		memset(s, 0, sizeof(*s));
		return rd_error_set(err, RD_ERR_NOMEM, "bloom: out of memory for %dx%d scratch",
				    width, height);
	}
	/* zeroed: the SIMD loops read slack past the rows' ends */
	memset(s->block, 0, total * sizeof(float));
	bloom_carve(s, s->block);
	return RD_OK;
}

/* Row helpers */

/* Half-sample reflection into [0, n): -1 -> 0, -2 -> 1, n -> n - 1. */
static int bloom_mirror(int i, int n)
{
	int period = 2 * n;

	i %= period;
	if (i < 0)
		i += period;
	return i < n ? i : period - 1 - i;
}

/* Fills u[-pad .. -1] and u[n .. n + pad - 1] by mirroring u[0 .. n). */
static void bloom_mirror_pads(float *u, int n, int pad)
{
	for (int i = 1; i <= pad; i++) {
		u[-i] = u[bloom_mirror(-i, n)];
		u[n - 1 + i] = u[bloom_mirror(n - 1 + i, n)];
	}
}

/* u[x] = [1 5 10 10 5 1]/32 over rows r[0 .. 5], for x < n (in 4s). */
static void bloom_vdown(const float *const r[6], int n, float *u)
{
	const bloom_v4 k5 = v4_set1(5.0f), k10 = v4_set1(10.0f), k32 = v4_set1(1.0f / 32);

	for (int x = 0; x < n; x += 4) {
		bloom_v4 a = v4_load(r[0] + x) + v4_load(r[5] + x);
		bloom_v4 b = v4_load(r[1] + x) + v4_load(r[4] + x);
		bloom_v4 c = v4_load(r[2] + x) + v4_load(r[3] + x);

		v4_store(u + x, (a + k5 * b + k10 * c) * k32);
	}
}

/* dst[j] = [1 5 10 10 5 1]/32 over u[2j - 2 .. 2j + 3], j < (n + 1) / 2,
 * for a row u mirrored 3 past both ends: split into its even and odd
 * samples first, so that the taps are contiguous. */
static void bloom_hdown(struct rd_bloom_scratch *s, float *u, int n, float *dst)
{
	const bloom_v4 k5 = v4_set1(5.0f), k10 = v4_set1(10.0f), k32 = v4_set1(1.0f / 32);
	int m = (n + 1) / 2;
	float *e = s->even + 16, *o = s->odd + 16;

	bloom_mirror_pads(u, n, 3);
	/* e[k] = u[2k - 2], o[k] = u[2k - 1], k < m + 2 */
	for (int k = 0; k < m + 2; k += 4) {
		bloom_v4 x0 = v4_load(u - 2 + 2 * k), x1 = v4_load(u + 2 + 2 * k);

		v4_store(e + k, BLOOM_SHUF(x0, x1, 0, 2, 4, 6));
		v4_store(o + k, BLOOM_SHUF(x0, x1, 1, 3, 5, 7));
	}
	for (int j = 0; j < m; j += 4) {
		bloom_v4 a = v4_load(e + j) + v4_load(o + j + 2);
		bloom_v4 b = v4_load(o + j) + v4_load(e + j + 2);
		bloom_v4 c = v4_load(e + j + 1) + v4_load(o + j + 1);

		v4_store(dst + j, (a + k5 * b + k10 * c) * k32);
	}
}

/* Row y of a fine image n wide, expanded from coarse level cl: the
 * downsample's transpose times 2 (even fine samples take (1 10 5)/16 of
 * coarse j + 1, j, j - 1; odd ones (5 10 1)/16), mirrored at the edges.
 * Writes out[c][0 .. n) and slack up to the next multiple of 8. */
static void bloom_up_row(struct rd_bloom_scratch *s, int cl, int y, int n, float *const out[3])
{
	const struct rd_bloom__level *lv = &s->level[cl];
	int cw = lv->w, j = y >> 1;
	int jm = bloom_mirror(j - 1, lv->h), jp = bloom_mirror(j + 1, lv->h);
	bloom_v4 wm = v4_set1(y & 1 ? 1.0f / 16 : 5.0f / 16), wp = v4_set1(y & 1 ? 5.0f / 16 : 1.0f / 16);
	const bloom_v4 k5 = v4_set1(5.0f), k10 = v4_set1(10.0f), k16 = v4_set1(1.0f / 16);
	const bloom_v4 k10_16 = v4_set1(10.0f / 16);
	float *v = s->row + 16;

	for (int c = 0; c < 3; c++) {
		const float *a = lv->plane[c] + (size_t)jm * lv->stride;
		const float *b = lv->plane[c] + (size_t)j * lv->stride;
		const float *d = lv->plane[c] + (size_t)jp * lv->stride;
		float *o = out[c];

		/* Vertical, into v[0 .. cw) mirrored one past each end */
		for (int x = 0; x < cw; x += 4)
			v4_store(v + x, wm * v4_load(a + x) + k10_16 * v4_load(b + x) +
						wp * v4_load(d + x));
		v[-1] = v[0];
		v[cw] = v[cw - 1];
		/* Horizontal: 4 even and 4 odd outputs, interleaved */
		for (int i = 0; 2 * i < n; i += 4) {
			bloom_v4 l = v4_load(v + i - 1), m = v4_load(v + i), r = v4_load(v + i + 1);
			bloom_v4 ev = (r + k10 * m + k5 * l) * k16, od = (k5 * r + k10 * m + l) * k16;

			v4_store(o + 2 * i, BLOOM_SHUF(ev, od, 0, 4, 1, 5));
			v4_store(o + 2 * i + 4, BLOOM_SHUF(ev, od, 2, 6, 3, 7));
		}
	}
}

/* Whether any of n floats exceeds t (NaN does not); stops at the first
 * block of 16 with one. */
static int bloom_any_above_n(const float *p, int n, float t)
{
	const bloom_v4 tv = v4_set1(t);
	int i = 0;

	for (; i + 16 <= n; i += 16) {
		bloom_i4 hit = (v4_load(p + i) > tv) | (v4_load(p + i + 4) > tv) |
			       (v4_load(p + i + 8) > tv) | (v4_load(p + i + 12) > tv);

		if (hit[0] | hit[1] | hit[2] | hit[3])
			return 1;
	}
	for (; i < n; i++)
		if (p[i] > t)
			return 1;
	return 0;
}

/* The bright part of an RGB32F row, as 3 planar rows; returns 0 when it
 * is all 0 (nothing above t), without computing it. */
static int bloom_bright_row(const float *in, int w, float t, float *br, float *bg, float *bb)
{
	const bloom_v4 zero = v4_set1(0.0f), cap = v4_set1(BLOOM_CAP), tv = v4_set1(t);
	int x = 0;

	if (!bloom_any_above_n(in, 3 * w, t)) {
		memset(br, 0, (size_t)w * sizeof(float));
		memset(bg, 0, (size_t)w * sizeof(float));
		memset(bb, 0, (size_t)w * sizeof(float));
		return 0;
	}

	/* V - t over V, on channels taken as 0 when NaN or negative */
	for (; x + 4 <= w; x += 4) {
		bloom_v4 a = v4_load(in + 3 * x), b = v4_load(in + 3 * x + 4),
			 c = v4_load(in + 3 * x + 8);
		/* (r0 g0 b0 r1) (g1 b1 r2 g2) (b2 r3 g3 b3) -> r, g, b */
		bloom_v4 r = BLOOM_SHUF(BLOOM_SHUF(a, b, 0, 3, 6, 7), c, 0, 1, 2, 5);
		bloom_v4 g = BLOOM_SHUF(BLOOM_SHUF(a, b, 1, 4, 7, 7), c, 0, 1, 2, 6);
		bloom_v4 bl = BLOOM_SHUF(BLOOM_SHUF(a, b, 2, 5, 5, 5), c, 0, 1, 4, 7);
		bloom_v4 v, f;

		r = v4_select(r > zero, r, zero);
		g = v4_select(g > zero, g, zero);
		bl = v4_select(bl > zero, bl, zero);
		r = v4_select(r < cap, r, cap);
		g = v4_select(g < cap, g, cap);
		bl = v4_select(bl < cap, bl, cap);
		v = v4_select(r > g, r, g);
		v = v4_select(v > bl, v, bl);
		/* v > t > 0 where the mask is set; elsewhere v may be 0 */
		f = v4_select(v > tv, (v - tv) / v4_select(v > tv, v, tv), zero);
		v4_store(br + x, r * f);
		v4_store(bg + x, g * f);
		v4_store(bb + x, bl * f);
	}
	for (; x < w; x++) {
		float r = in[3 * x], g = in[3 * x + 1], b = in[3 * x + 2], v, f;

		r = r > 0.0f ? (r < BLOOM_CAP ? r : BLOOM_CAP) : 0.0f;
		g = g > 0.0f ? (g < BLOOM_CAP ? g : BLOOM_CAP) : 0.0f;
		b = b > 0.0f ? (b < BLOOM_CAP ? b : BLOOM_CAP) : 0.0f;
		v = r > g ? r : g;
		v = v > b ? v : b;
		f = v > t ? (v - t) / v : 0.0f;
		br[x] = r * f;
		bg[x] = g * f;
		bb[x] = b * f;
	}
	return 1;
}

/* Level 1 from the image's bright part: each bright row is made once,
 * into a ring of 8 that holds the 6 rows a coarse row needs (they lie
 * within 6 consecutive rows, so distinct rows never share a slot). Rows
 * above `first` are known to have nothing above t. */
static void bloom_down_first(struct rd_bloom_scratch *s, const struct rd_image_view *img, float t,
			     int first)
{
	struct rd_bloom__level *lv = &s->level[1];
	size_t rs = bloom_round16((size_t)s->width + 16);
	int have[8], nz[8], w = img->width;
	float *u = s->row + 16;

	for (int k = 0; k < 8; k++)
		have[k] = -1;
	for (int j = 0; j < lv->h; j++) {
		const float *r[3][6];
		int any = 0;

		for (int i = 0; i < 6; i++) {
			int y = bloom_mirror(2 * j - 2 + i, img->height), k = y & 7;
			float *slot = s->ring + (size_t)k * 3 * rs;

			if (have[k] != y) {
				const float *in = (const float *)(const void *)((const char *)img->data +
										 (size_t)y * img->stride);

				if (y < first) {
					memset(slot, 0, 3 * rs * sizeof(float));
					nz[k] = 0;
				} else {
					nz[k] = bloom_bright_row(in, w, t, slot, slot + rs, slot + 2 * rs);
				}
				have[k] = y;
			}
			any |= nz[k];
			for (int c = 0; c < 3; c++)
				r[c][i] = slot + (size_t)c * rs;
		}
		lv->nz[j] = (unsigned char)any;
		if (!any) {
			for (int c = 0; c < 3; c++)
				memset(lv->plane[c] + (size_t)j * lv->stride, 0, (size_t)lv->w * sizeof(float));
			continue;
		}
		for (int c = 0; c < 3; c++) {
			bloom_vdown(r[c], w, u);
			bloom_hdown(s, u, w, lv->plane[c] + (size_t)j * lv->stride);
		}
	}
}

/* Level l + 1 from level l. */
static void bloom_down_level(struct rd_bloom_scratch *s, int l)
{
	const struct rd_bloom__level *f = &s->level[l];
	struct rd_bloom__level *lv = &s->level[l + 1];
	float *u = s->row + 16;

	for (int j = 0; j < lv->h; j++) {
		int rows[6], any = 0;

		for (int i = 0; i < 6; i++) {
			rows[i] = bloom_mirror(2 * j - 2 + i, f->h);
			any |= f->nz[rows[i]];
		}
		lv->nz[j] = (unsigned char)any;
		for (int c = 0; c < 3; c++) {
			const float *r[6];

			if (!any) {
				memset(lv->plane[c] + (size_t)j * lv->stride, 0, (size_t)lv->w * sizeof(float));
				continue;
			}
			for (int i = 0; i < 6; i++)
				r[i] = f->plane[c] + (size_t)rows[i] * f->stride;
			bloom_vdown(r, f->w, u);
			bloom_hdown(s, u, f->w, lv->plane[c] + (size_t)j * lv->stride);
		}
	}
}

/* Blurs level l with the symmetric kernel k[0 .. r] (sum 1 over -r .. r)
 * and stores weight * blur + (l < top ? expand(level l + 1) : 0). */
static void bloom_blur_level(struct rd_bloom_scratch *s, int l, int top, const float *k, int r,
			     float weight)
{
	struct rd_bloom__level *lv = &s->level[l];
	int w = lv->w, h = lv->h, ws = lv->stride;

	const struct rd_bloom__level *cl = &s->level[l + 1];
	bloom_v4 kh[BLOOM_TAPS_MAX + 1];

	/* Horizontal: plane -> tmp (rows of zeros stay zeros) */
	for (int i = 0; i <= r; i++)
		kh[i] = v4_set1(k[i]);
	memcpy(s->tmp_nz, lv->nz, (size_t)h);
	for (int c = 0; c < 3; c++)
		for (int y = 0; y < h; y++) {
			float *p = s->pad + BLOOM_PAD, *o = s->tmp[c] + (size_t)y * ws;

			if (!lv->nz[y]) {
				memset(o, 0, (size_t)w * sizeof(float));
				continue;
			}
			memcpy(p, lv->plane[c] + (size_t)y * ws, (size_t)w * sizeof(float));
			bloom_mirror_pads(p, w, r);
			for (int x = 0; x < w; x += 4) {
				bloom_v4 acc = kh[0] * v4_load(p + x);

				for (int i = 1; i <= r; i++)
					acc += kh[i] * (v4_load(p + x - i) + v4_load(p + x + i));
				v4_store(o + x, acc);
			}
		}
	/* Vertical: tmp -> plane, weighted, plus the coarser levels; the row
	 * flags become those of the sum */
	for (int y = 0; y < h; y++) {
		int any = 0, up = 0;

		for (int i = -r; i <= r; i++)
			any |= s->tmp_nz[bloom_mirror(y + i, h)];
		if (l < top) {
			int j = y >> 1;

			up = cl->nz[j] | cl->nz[bloom_mirror(j - 1, cl->h)] |
			     cl->nz[bloom_mirror(j + 1, cl->h)];
		}
		lv->nz[y] = (unsigned char)(any | up);
		if (!(any | up)) {
			for (int c = 0; c < 3; c++)
				memset(lv->plane[c] + (size_t)y * ws, 0, (size_t)w * sizeof(float));
			continue;
		}
		if (up)
			bloom_up_row(s, l + 1, y, w, s->up);
		for (int c = 0; c < 3; c++) {
			const float *t0 = s->tmp[c] + (size_t)y * ws;
			const float *u = s->up[c];
			float *o = lv->plane[c] + (size_t)y * ws;
			const float *ta[BLOOM_TAPS_MAX + 1], *tb[BLOOM_TAPS_MAX + 1];
			bloom_v4 kw[BLOOM_TAPS_MAX + 1], has_up = v4_set1(up ? 1.0f : 0.0f);

			for (int i = 0; i <= r; i++) {
				ta[i] = s->tmp[c] + (size_t)bloom_mirror(y - i, h) * ws;
				tb[i] = s->tmp[c] + (size_t)bloom_mirror(y + i, h) * ws;
				kw[i] = v4_set1(k[i] * weight);
			}
			for (int x = 0; x < w; x += 4) {
				bloom_v4 acc = kw[0] * v4_load(t0 + x);

				for (int i = 1; i <= r; i++)
					acc += kw[i] * (v4_load(ta[i] + x) + v4_load(tb[i] + x));
				v4_store(o + x, acc + has_up * v4_load(u + x));
			}
		}
	}
}

/* out = (in, NaN as 0) + gain * up, for one RGB32F row. */
static void bloom_add_row(float *o, int w, float *const up[3], float gain)
{
	const bloom_v4 g = v4_set1(gain);
	int x = 0;

	for (; x + 4 <= w; x += 4) {
		bloom_v4 r = g * v4_load(up[0] + x), gr = g * v4_load(up[1] + x),
			 b = g * v4_load(up[2] + x);
		bloom_v4 a0 = v4_load(o + 3 * x), a1 = v4_load(o + 3 * x + 4),
			 a2 = v4_load(o + 3 * x + 8);
		/* r, g, b -> (r0 g0 b0 r1) (g1 b1 r2 g2) (b2 r3 g3 b3) */
		bloom_v4 i0 = BLOOM_SHUF(BLOOM_SHUF(r, gr, 0, 4, 0, 1), b, 0, 1, 4, 3);
		bloom_v4 i1 = BLOOM_SHUF(BLOOM_SHUF(gr, b, 1, 5, 1, 2), r, 0, 1, 6, 3);
		bloom_v4 i2 = BLOOM_SHUF(BLOOM_SHUF(b, r, 2, 7, 2, 3), gr, 0, 1, 7, 3);

		a0 = v4_select(a0 == a0, a0, v4_set1(0.0f));
		a1 = v4_select(a1 == a1, a1, v4_set1(0.0f));
		a2 = v4_select(a2 == a2, a2, v4_set1(0.0f));
		v4_store(o + 3 * x, a0 + i0);
		v4_store(o + 3 * x + 4, a1 + i1);
		v4_store(o + 3 * x + 8, a2 + i2);
	}
	for (; x < w; x++)
		for (int c = 0; c < 3; c++) {
			float v = o[3 * x + c];

			o[3 * x + c] = (v == v ? v : 0.0f) + gain * up[c][x];
		}
}

/* NaN -> 0 in n floats, writing only where there is one. */
static void bloom_drop_nan_row(float *p, int n)
{
	bloom_i4 nan = {0, 0, 0, 0};
	int i = 0;

	for (; i + 4 <= n; i += 4) {
		bloom_v4 v = v4_load(p + i);

		nan |= v != v;
	}
	for (; i < n; i++)
		nan[0] |= p[i] != p[i];
	if (nan[0] | nan[1] | nan[2] | nan[3])
		for (i = 0; i < n; i++)
			p[i] = p[i] == p[i] ? p[i] : 0.0f;
}

/* Apply */

/* The first row with a channel above t, or -1. */
static int bloom_first_above(const struct rd_image_view *img, float t)
{
	for (int y = 0; y < img->height; y++)
		if (bloom_any_above_n((const float *)(const void *)((const char *)img->data +
								     (size_t)y * img->stride),
				      3 * img->width, t))
			return y;
	return -1;
}

int rd_bloom_apply(const struct rd_bloom_params *p, struct rd_image_view *img,
		   struct rd_bloom_scratch *s, struct rd_error *err)
{
	float t, k[BLOOM_TAPS_MAX + 1], sigma_t, big_r, weight;
	int top, first;

	/* Check the parameters and the image */
	if (!p || !img || !s) {
		rd_error_set(err, RD_ERR_INPUT, "bloom: missing params, image or scratch");
		return -1;
	}
	if (!p->enabled)
		return 0;
	if (!(p->ev100 > -30.0f && p->ev100 < 40.0f)) {
		rd_error_set(err, RD_ERR_INPUT, "bloom: ev100 %g outside (-30, 40)", (double)p->ev100);
		return -1;
	}
	if (!(p->threshold_scale > 0.0f && p->threshold_scale <= 1e6f)) {
		rd_error_set(err, RD_ERR_INPUT, "bloom: threshold_scale %g outside (0, 1e6]",
			     (double)p->threshold_scale);
		return -1;
	}
	if (!(p->radius > 0.0f && p->radius <= 1.0f)) {
		rd_error_set(err, RD_ERR_INPUT, "bloom: radius %g outside (0, 1]", (double)p->radius);
		return -1;
	}
	if (!(p->intensity >= 0.0f && p->intensity <= 1000.0f)) {
		rd_error_set(err, RD_ERR_INPUT, "bloom: intensity %g outside [0, 1000]",
			     (double)p->intensity);
		return -1;
	}
	if (img->format != RD_PIXEL_RGB32F || !img->data ||
	    img->stride < (size_t)img->width * 12 || img->stride % sizeof(float)) {
		rd_error_set(err, RD_ERR_INPUT, "bloom: image is not an RGB32F view");
		return -1;
	}
	if (!s->block || img->width != s->width || img->height != s->height) {
		rd_error_set(err, RD_ERR_INPUT, "bloom: image %dx%d does not match the scratch %dx%d",
			     img->width, img->height, s->width, s->height);
		return -1;
	}
	if (p->intensity == 0.0f)
		return 0;
	t = rd_bloom_threshold(p);
	first = bloom_first_above(img, t);
	if (first < 0)
		return 0;

	/* Levels: the widest Gaussian is radius * height, SIGMA0 level pixels
	 * at the coarsest level used */
	big_r = p->radius * (float)img->height;
	top = (int)lrintf(log2f(big_r / BLOOM_SIGMA0));
	top = top < 1 ? 1 : top > s->levels ? s->levels : top;
	sigma_t = fminf(big_r / exp2f((float)top), 4.0f);
	weight = 1.0f / (float)top;

	/* Bright pass and the downsample chain */
	bloom_down_first(s, img, t, first);
	for (int l = 1; l < top; l++)
		bloom_down_level(s, l);

	/* Blur each level, coarse to fine, summing the coarser ones in */
	for (int l = top; l >= 1; l--) {
		/* the pyramid's own down and up filters (variance 1.25 fine
		 * pixels^2 each) add 5/6 (1 - 4^-l) level pixels^2: take it
		 * off the blur */
		float var = sigma_t * sigma_t - (5.0f / 6) * (1.0f - exp2f(-2.0f * (float)l));
		float sigma = var > 0.0625f ? sqrtf(var) : 0.0f, sum;
		int r = sigma > 0.0f ? (int)ceilf(3.0f * sigma) : 0;

		r = r > BLOOM_TAPS_MAX ? BLOOM_TAPS_MAX : r;
		k[0] = 1.0f;
		sum = 1.0f;
		for (int i = 1; i <= r; i++) {
			k[i] = expf(-(float)(i * i) / (2.0f * sigma * sigma));
			sum += 2.0f * k[i];
		}
		for (int i = 0; i <= r; i++)
			k[i] /= sum;
		bloom_blur_level(s, l, top, k, r, weight);
	}

	/* Expand level 1 to full size and add it (rows it does not reach
	 * only lose their NaNs) */
	for (int y = 0; y < img->height; y++) {
		const struct rd_bloom__level *l1 = &s->level[1];
		float *row = (float *)(void *)((char *)img->data + (size_t)y * img->stride);
		int j = y >> 1;

		if (l1->nz[j] | l1->nz[bloom_mirror(j - 1, l1->h)] | l1->nz[bloom_mirror(j + 1, l1->h)]) {
			bloom_up_row(s, 1, y, img->width, s->up);
			bloom_add_row(row, img->width, s->up, p->intensity);
		} else {
			bloom_drop_nan_row(row, 3 * img->width);
		}
	}
	return 1;
}
