/* Baking the 3D LUT of an ACES output transform. color/ */
#include "lut3d.h"

#include <math.h>

#include "core/mem.h"

static uint32_t bits_of(float x)
{
	uint32_t b;
	memcpy(&b, &x, sizeof(b));
	return b;
}

enum rd_status rd_lut3d_init(struct rd_lut3d *l, const struct rd_aces *a, int n,
			     struct rd_error *err)
{
	memset(l, 0, sizeof(*l));
	if (n < 2 || n > 129)
		return rd_error_set(err, RD_ERR_INPUT, "3D LUT of %d points an axis (2..129)", n);
	l->node = rd_aligned_alloc((size_t)n * n * n * 4 * sizeof(float));
	if (!l->node)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for a %d^3 LUT", n);
	l->aces = *a;
	if (!a->linear) {
		l->node16 = rd_aligned_alloc((size_t)n * n * n * 4 * sizeof(int16_t) + 16);
		l->nits = rd_aligned_alloc((256 + 1024) * sizeof(float));
		if (!l->node16 || !l->nits) {
			rd_lut3d_release(l);
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory for a %d^3 LUT", n);
		}
		memset(l->node16 + (size_t)n * n * n * 4, 0, 16);
		for (int i = 0; i < 256; i++)
			l->nits[i] = (float)rd_lut3d_signal_nits(l, i / 255.0);
		for (int i = 0; i < 1024; i++)
			l->nits[256 + i] = (float)rd_lut3d_signal_nits(l, i / 1023.0);
	}
	l->n = n;
	l->lo_bits = bits_of(ldexpf(1.0f, RD_LUT3D_LOG2_LO));
	l->scale = (float)(n - 1) /
		   (float)(bits_of(ldexpf(1.0f, RD_LUT3D_LOG2_HI)) - l->lo_bits);
	return RD_OK;
}

double rd_lut3d_signal_nits(const struct rd_lut3d *l, double s)
{
	switch (l->aces.display) {
	case RD_DISPLAY_SDR_SRGB: /* 100 cd/m^2 white, IEC 61966-2-1 */
		s = s < 0 ? 0 : s > 1 ? 1 : s;
		return 100.0 * (s <= 0.04045 ? s / 12.92 : pow((s + 0.055) / 1.055, 2.4));
	case RD_DISPLAY_SDR_REC709: /* BT.1886, Lw 100, Lb 0 */
		s = s < 0 ? 0 : s > 1 ? 1 : s;
		return 100.0 * pow(s, 2.4);
	case RD_DISPLAY_SCRGB:
		return 80.0 * s;
	default:
		return rd_pq_decode(s);
	}
}

float rd_lut3d_node_value(const struct rd_lut3d *l, int i)
{
	/* the inverse of the shaper: evenly spaced float bit patterns */
	double span = (double)(bits_of(ldexpf(1.0f, RD_LUT3D_LOG2_HI)) - l->lo_bits);
	uint32_t b = l->lo_bits + (uint32_t)llround(span * i / (l->n - 1));
	float x;
	memcpy(&x, &b, sizeof(x));
	return x;
}

void rd_lut3d_bake(struct rd_lut3d *l, int b0, int b1)
{
	int n = l->n;
	float v[129];
	for (int i = 0; i < n; i++)
		v[i] = rd_lut3d_node_value(l, i);
	for (int b = b0; b < b1 && b < n; b++)
		for (int g = 0; g < n; g++)
			for (int r = 0; r < n; r++) {
				double in[3] = {v[r], v[g], v[b]}, out[3];
				float *o = l->node + 4 * (((size_t)b * n + (size_t)g) * n + (size_t)r);
				rd_aces_apply(&l->aces, in, out);
				o[0] = (float)out[0];
				o[1] = (float)out[1];
				o[2] = (float)out[2];
				o[3] = 0.0f;
				if (l->node16) {
					int16_t *q = l->node16 + 4 * (((size_t)b * n + (size_t)g) * n + (size_t)r);
					for (int c = 0; c < 3; c++) {
						double sv = out[c] < 0 ? 0 : out[c] > 1 ? 1 : out[c];
						q[c] = (int16_t)(lrint(sv * 65535.0) - 32768);
					}
					q[3] = 0;
				}
			}
}

enum rd_status rd_lut3d_build(struct rd_lut3d *l, const struct rd_aces *a, int n,
			      struct rd_error *err)
{
	enum rd_status st = rd_lut3d_init(l, a, n, err);
	if (st)
		return st;
	rd_lut3d_bake(l, 0, n);
	return RD_OK;
}

void rd_lut3d_release(struct rd_lut3d *l)
{
	rd_aligned_free(l->node);
	rd_aligned_free(l->node16);
	rd_aligned_free(l->nits);
	memset(l, 0, sizeof(*l));
}
