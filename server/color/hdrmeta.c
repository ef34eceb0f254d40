/* HDR10 static metadata: ST 2086 defaults, CTA-861.3 light levels of frames
 * and sequences, integer units for PNG and HDMI/DXGI, the PQ EOTF for frames
 * held as signal. color/ — pure functions. */
#include "hdrmeta.h"

#include <math.h>
#include <stddef.h>

/* SMPTE ST 2084 constants, kept here so this file stands on its own (the
 * display transforms have their own PQ) */
#define PQ_M1 (2610.0 / 16384.0)       /* 0.1593017578125 */
#define PQ_M2 (2523.0 / 4096.0 * 128.0) /* 78.84375 */
#define PQ_C1 (3424.0 / 4096.0)         /* 0.8359375 = c3 - c2 + 1 */
#define PQ_C2 (2413.0 / 4096.0 * 32.0)  /* 18.8515625 */
#define PQ_C3 (2392.0 / 4096.0 * 32.0)  /* 18.6875 */
#define PQ_PEAK 10000.0                 /* cd/m^2 at signal 1 */

double rd_hdrmeta_pq_eotf(double signal)
{
	double np, num;

	if (!(signal > 0))
		return 0;
	if (signal > 1)
		signal = 1;
	np = pow(signal, 1.0 / PQ_M2);
	num = np - PQ_C1;
	if (num <= 0)
		return 0;
	/* np <= 1, so the denominator is at least c2 - c3 = 0.164 */
	return PQ_PEAK * pow(num / (PQ_C2 - PQ_C3 * np), 1.0 / PQ_M1);
}

enum rd_status rd_hdrmeta_default(enum rd_color_space space, double max_lum,
				  double min_lum, struct rd_hdrmeta *out,
				  struct rd_error *err)
{
	const struct rd_primaries *p;

	if (!out)
		return rd_error_set(err, RD_ERR_INPUT, "hdr metadata: no output");
	if (space != RD_SPACE_REC2020 && space != RD_SPACE_P3D65 &&
	    space != RD_SPACE_REC709)
		return rd_error_set(err, RD_ERR_INPUT,
				    "hdr metadata: mastering primaries must be "
				    "rec2020, p3d65 or rec709 (a D65 display)");
	if (!isfinite(max_lum) || !isfinite(min_lum) || min_lum < 0 ||
	    !(max_lum > min_lum))
		return rd_error_set(err, RD_ERR_INPUT,
				    "hdr metadata: mastering luminance %g..%g "
				    "cd/m^2 is not 0 <= min < max",
				    min_lum, max_lum);
	p = rd_color_space_primaries(space);
	out->mastering = *p;
	out->max_lum = max_lum;
	out->min_lum = min_lum;
	out->max_cll = 0;
	out->max_fall = 0;
	return RD_OK;
}

static enum rd_status check_view(const struct rd_image_view *v,
				 const char *what, struct rd_error *err)
{
	if (!v || !v->data || v->format != RD_PIXEL_RGB32F)
		return rd_error_set(err, RD_ERR_INPUT,
				    "hdr metadata: %s is not an RGB32F image",
				    what);
	if (v->width < 1 || v->height < 1)
		return rd_error_set(err, RD_ERR_INPUT,
				    "hdr metadata: %s size %dx%d is empty",
				    what, v->width, v->height);
	if (v->stride < (size_t)v->width * 12 || v->stride % 4 != 0)
		return rd_error_set(err, RD_ERR_INPUT,
				    "hdr metadata: %s row stride %zu is not a "
				    "multiple of 4 of at least width * 12",
				    what, v->stride);
	return RD_OK;
}

static inline const float *view_row(const struct rd_image_view *v, int y)
{
	return (const float *)((const char *)v->data + (size_t)y * v->stride);
}

/* max(r, g, b, 0) with NaN lost: each comparison is false for NaN */
static inline double max_rgb(const float *p)
{
	double m = 0;

	if (p[0] > m)
		m = p[0];
	if (p[1] > m)
		m = p[1];
	if (p[2] > m)
		m = p[2];
	return m;
}

/* Both measures in one pass; pq selects signal input. */
static enum rd_status frame_light(const struct rd_image_view *v, int pq,
				  struct rd_hdrmeta_light *out,
				  struct rd_error *err)
{
	double cll = 0, sum = 0;
	enum rd_status st;

	st = check_view(v, pq ? "pq frame" : "frame", err);
	if (st != RD_OK)
		return st;
	if (!out)
		return rd_error_set(err, RD_ERR_INPUT, "hdr metadata: no output");
	for (int y = 0; y < v->height; y++) {
		const float *row = view_row(v, y);
		/* a row sum first, so a 16384-wide frame's small pixels are
		 * not lost against a large running total */
		double rsum = 0;
		for (int x = 0; x < v->width; x++) {
			double m = max_rgb(row + 3 * x);
			if (pq)
				m = rd_hdrmeta_pq_eotf(m);
			if (m > cll)
				cll = m;
			rsum += m;
		}
		sum += rsum;
	}
	out->max_cll = cll;
	out->fall = sum / ((double)v->width * v->height);
	return RD_OK;
}

enum rd_status rd_hdrmeta_frame_light(const struct rd_image_view *nits,
				      struct rd_hdrmeta_light *out,
				      struct rd_error *err)
{
	return frame_light(nits, 0, out, err);
}

enum rd_status rd_hdrmeta_frame_light_pq(const struct rd_image_view *pq,
					 struct rd_hdrmeta_light *out,
					 struct rd_error *err)
{
	return frame_light(pq, 1, out, err);
}

void rd_hdrmeta_acc_init(struct rd_hdrmeta_acc *acc)
{
	acc->max_cll = 0;
	acc->max_fall = 0;
	acc->frames = 0;
}

void rd_hdrmeta_acc_add(struct rd_hdrmeta_acc *acc,
			const struct rd_hdrmeta_light *frame)
{
	if (frame->max_cll > acc->max_cll)
		acc->max_cll = frame->max_cll;
	if (frame->fall > acc->max_fall)
		acc->max_fall = frame->fall;
	acc->frames++;
}

void rd_hdrmeta_acc_apply(const struct rd_hdrmeta_acc *acc,
			  struct rd_hdrmeta *m)
{
	m->max_cll = acc->max_cll;
	m->max_fall = acc->max_fall;
}

/* value / unit rounded to nearest and saturated to 0..max */
static uint32_t to_units(double value, double per_unit, uint32_t max)
{
	double u;

	if (!(value > 0))
		return 0;
	u = value * per_unit;
	if (!(u < (double)max))
		return max;
	return (uint32_t)(u + 0.5); /* u + 0.5 <= max + 0.5: truncates to max at most */
}

static void chroma_units(const struct rd_primaries *p, uint16_t xy[8])
{
	const double v[8] = {p->rx, p->ry, p->gx, p->gy,
			     p->bx, p->by, p->wx, p->wy};

	for (int i = 0; i < 8; i++)
		xy[i] = (uint16_t)to_units(v[i], 50000.0, UINT16_MAX);
}

void rd_hdrmeta_to_png(const struct rd_hdrmeta *m, struct rd_hdrmeta_png *out)
{
	chroma_units(&m->mastering, out->xy);
	out->max_lum = to_units(m->max_lum, 10000.0, UINT32_MAX);
	out->min_lum = to_units(m->min_lum, 10000.0, UINT32_MAX);
	out->max_cll = to_units(m->max_cll, 10000.0, UINT32_MAX);
	out->max_fall = to_units(m->max_fall, 10000.0, UINT32_MAX);
}

void rd_hdrmeta_to_hdmi(const struct rd_hdrmeta *m,
			struct rd_hdrmeta_hdmi *out)
{
	chroma_units(&m->mastering, out->xy);
	out->max_lum = (uint16_t)to_units(m->max_lum, 1.0, UINT16_MAX);
	out->min_lum = (uint16_t)to_units(m->min_lum, 10000.0, UINT16_MAX);
	out->max_cll = (uint16_t)to_units(m->max_cll, 1.0, UINT16_MAX);
	out->max_fall = (uint16_t)to_units(m->max_fall, 1.0, UINT16_MAX);
}

enum rd_status rd_hdrmeta_pq_decode(const struct rd_image_view *in,
				    struct rd_image_view *out,
				    struct rd_error *err)
{
	enum rd_status st;

	st = check_view(in, "pq image", err);
	if (st != RD_OK)
		return st;
	st = check_view(out, "output image", err);
	if (st != RD_OK)
		return st;
	if (in->width != out->width || in->height != out->height)
		return rd_error_set(err, RD_ERR_INPUT,
				    "hdr metadata: pq image %dx%d and output "
				    "%dx%d differ in size",
				    in->width, in->height, out->width,
				    out->height);
	for (int y = 0; y < in->height; y++) {
		const float *src = view_row(in, y);
		float *dst = (float *)((char *)out->data + (size_t)y * out->stride);
		for (int i = 0; i < 3 * in->width; i++)
			dst[i] = (float)rd_hdrmeta_pq_eotf(src[i]);
	}
	return RD_OK;
}
