/* Frame encoding: exposure, LUT, dither, quantisation, light levels.
 * color/ */
#include "frame.h"

#include <math.h>
#include <strings.h>

#include "core/rng.h"
#include "frame_int.h"

int rd_frame__scalar_only;

size_t rd_frame_format_bytes(enum rd_frame_format f)
{
	switch (f) {
	case RD_FRAME_RGBA8: return 4;
	case RD_FRAME_RGB10A2: return 4;
	case RD_FRAME_RGBA16F: return 8;
	}
	return 0;
}

static const char *const format_names[] = {NULL, "rgba8", "rgb10a2", "rgba16f"};

const char *rd_frame_format_name(enum rd_frame_format f)
{
	return f >= RD_FRAME_RGBA8 && f <= RD_FRAME_RGBA16F ? format_names[f] : NULL;
}

int rd_frame_format_parse(const char *s, enum rd_frame_format *out)
{
	for (int f = RD_FRAME_RGBA8; s && f <= RD_FRAME_RGBA16F; f++)
		if (strcasecmp(s, format_names[f]) == 0) {
			*out = (enum rd_frame_format)f;
			return 0;
		}
	return -1;
}

uint16_t rd_frame_half(float f)
{
	uint32_t x;
	memcpy(&x, &f, sizeof(x));
	uint32_t sign = (x >> 16) & 0x8000u, e = (x >> 23) & 0xffu, m = x & 0x7fffffu;
	if (e == 0xff) /* inf, NaN (kept quiet) */
		return (uint16_t)(sign | 0x7c00u | (m ? 0x200u : 0));
	int ee = (int)e - 127 + 15;
	if (ee >= 31)
		return (uint16_t)(sign | 0x7c00u);
	if (ee <= 0) { /* subnormal half, or zero */
		if (ee < -10)
			return (uint16_t)sign;
		m |= 0x800000u;
		int shift = 14 - ee;
		uint32_t h = m >> shift, rest = m & ((1u << shift) - 1), half = 1u << (shift - 1);
		if (rest > half || (rest == half && (h & 1)))
			h++;
		return (uint16_t)(sign | h);
	}
	uint32_t h = ((uint32_t)ee << 10) | (m >> 13), rest = m & 0x1fffu;
	if (rest > 0x1000u || (rest == 0x1000u && (h & 1)))
		h++; /* may carry into the exponent, up to infinity: correct */
	return (uint16_t)(sign | h);
}

float rd_frame_half_to_float(uint16_t h)
{
	uint32_t sign = (uint32_t)(h & 0x8000u) << 16, e = (h >> 10) & 0x1fu, m = h & 0x3ffu, x;
	if (e == 0) {
		float v = ldexpf((float)m, -24);
		return sign ? -v : v;
	}
	if (e == 31)
		x = sign | 0x7f800000u | (m << 13);
	else
		x = sign | ((e - 15 + 127) << 23) | (m << 13);
	float f;
	memcpy(&f, &x, sizeof(f));
	return f;
}

/* Dither noise: interleaved gradient noise (J. Jimenez, "Next Generation
 * Post Processing in Call of Duty: Advanced Warfare", SIGGRAPH 2014),
 * fract(52.9829189 fract(0.06711056 x + 0.00583715 y)), a cheap, blue-ish
 * pattern; two of them at offsets drawn from the seed make triangular noise
 * in (-1, 1). Per channel and frame the offsets differ. The pattern
 * repeats every 64 columns (x & 63; rows do not repeat), as tiled blue
 * noise does, so the AVX2 path computes a row's noise once and reads it
 * from a table; frame_avx2.c computes the same. */
static inline float ign(float x, float y)
{
	float t = 0.06711056f * x + 0.00583715f * y;
	t -= floorf(t);
	t *= 52.9829189f;
	return t - floorf(t);
}

void rd_frame__dither_offsets(uint32_t seed, float off[6][2])
{
	for (int k = 0; k < 6; k++) {
		uint32_t h = rd_hash_combine(seed, (uint32_t)k);
		off[k][0] = (float)(h & 0xffffu) * (1.0f / 64);
		off[k][1] = (float)(h >> 16) * (1.0f / 64);
	}
}

/* Two patterns a pixel; channel c shifts them by c times the golden
 * ratio's fractions (mod 1), so each channel's noise is triangular and
 * unbiased at a third of the cost of three independent pairs. */
#define RD_DITHER_PHI1 0.38196601f
#define RD_DITHER_PHI2 0.61803399f

static inline float fract1(float v) { return v - floorf(v); }

static inline float tri_noise(const float off[6][2], int c, float x, float y)
{
	float u1 = ign(x + off[0][0], y + off[0][1]), u2 = ign(x + off[1][0], y + off[1][1]);
	return fract1(u1 + (float)c * RD_DITHER_PHI1) + fract1(u2 + (float)c * RD_DITHER_PHI2) - 1.0f;
}

static inline int quantise(float s, float levels, float noise, int max)
{
	float q = s * levels + 0.5f + noise;
	if (!(q >= 0)) /* NaN too */
		return 0;
	int v = (int)q;
	return v > max ? max : v;
}

void rd_frame_quantise_rows(const float *signal, int width, int y0, int y1, uint32_t dither_seed,
			    int bits, void *out, size_t out_stride)
{
	float off[6][2];
	rd_frame__dither_offsets(dither_seed, off);
	for (int y = y0; y < y1; y++) {
		const float *src = signal + 3 * (size_t)y * (size_t)width;
		unsigned char *row = (unsigned char *)out + (size_t)y * out_stride;
		for (int x = 0; x < width; x++) {
			if (bits == 16) {
				uint16_t *o = (uint16_t *)(void *)(row + 6 * (size_t)x);
				for (int c = 0; c < 3; c++)
					o[c] = (uint16_t)quantise(src[3 * x + c], 65535.0f, 0.0f, 65535);
				continue;
			}
			unsigned char *o = row + 4 * (size_t)x;
			for (int c = 0; c < 3; c++)
				o[c] = (unsigned char)quantise(src[3 * x + c], 255.0f,
							       tri_noise(off, c, (float)(x & 63), (float)y), 255);
			o[3] = 255;
		}
	}
}

void rd_frame_encode_rows(const struct rd_lut3d *lut, float exposure, const float *rgb, int width,
			  int y0, int y1, uint32_t dither_seed, enum rd_frame_format fmt, void *out,
			  size_t out_stride, struct rd_frame_levels *levels)
{
	float local[1024];
	const float *nits = NULL;
	int ncodes = fmt == RD_FRAME_RGBA8 ? 256 : fmt == RD_FRAME_RGB10A2 ? 1024 : 0;
	double max_cll = 0, fall = 0;
	float off[6][2];
	int done = 0; /* pixels a row done by the AVX2 path */

	if (levels && ncodes) {
		if (lut->nits) /* baked with the LUT */
			nits = lut->nits + (ncodes == 256 ? 0 : 256);
		else {
			for (int i = 0; i < ncodes; i++)
				local[i] = (float)rd_lut3d_signal_nits(lut, (double)i / (ncodes - 1));
			nits = local;
		}
	}
	rd_frame__dither_offsets(dither_seed, off);
	if (!rd_frame__scalar_only && rd_frame__have_avx2())
		done = rd_frame__encode_avx2(lut, exposure, rgb, width, y0, y1, off, fmt, out, out_stride,
					     levels != NULL, nits, &max_cll, &fall);
	for (int y = y0; y < y1; y++) {
		const float *src = rgb + 3 * (size_t)y * (size_t)width;
		unsigned char *row = (unsigned char *)out + (size_t)y * out_stride;
		for (int x = done; x < width; x++) {
			float in[3], s[3];
			for (int c = 0; c < 3; c++) {
				float v = src[3 * x + c] * exposure;
				in[c] = v > 0 ? v : 0; /* NaN too */
			}
			rd_lut3d_apply(lut, in, s);
			if (fmt == RD_FRAME_RGBA16F) {
				uint16_t *o = (uint16_t *)(void *)(row + 8 * (size_t)x);
				float m = 0;
				for (int c = 0; c < 3; c++) {
					o[c] = rd_frame_half(s[c]);
					m = fmaxf(m, s[c]);
				}
				o[3] = 0x3c00u; /* 1.0 */
				if (levels) {
					double n = rd_lut3d_signal_nits(lut, m);
					max_cll = fmax(max_cll, n);
					fall += n;
				}
				continue;
			}
			int q[3], qmax = 0;
			for (int c = 0; c < 3; c++) {
				/* one noise per channel: independent, as colour
				 * banding needs */
				float nz = tri_noise(off, c, (float)(x & 63), (float)y);
				q[c] = quantise(s[c], (float)(ncodes - 1), nz, ncodes - 1);
				qmax = q[c] > qmax ? q[c] : qmax;
			}
			if (fmt == RD_FRAME_RGBA8) {
				unsigned char *o = row + 4 * (size_t)x;
				o[0] = (unsigned char)q[0];
				o[1] = (unsigned char)q[1];
				o[2] = (unsigned char)q[2];
				o[3] = 255;
			} else {
				uint32_t w = (uint32_t)q[0] | (uint32_t)q[1] << 10 | (uint32_t)q[2] << 20 |
					     3u << 30;
				unsigned char *o = row + 4 * (size_t)x;
				o[0] = (unsigned char)w;
				o[1] = (unsigned char)(w >> 8);
				o[2] = (unsigned char)(w >> 16);
				o[3] = (unsigned char)(w >> 24);
			}
			if (levels) {
				max_cll = fmax(max_cll, nits[qmax]);
				fall += nits[qmax];
			}
		}
	}
	if (levels) {
		levels->max_cll = fmax(levels->max_cll, max_cll);
		levels->fall_sum += fall;
		levels->pixels += (uint64_t)(y1 - y0) * (uint64_t)width;
	}
}
