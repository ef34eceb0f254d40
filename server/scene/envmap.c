/* Lat-long environment maps: radiance lookup and luminance-proportional
 * sampling through a marginal row CDF and per-row column CDFs (conventions
 * in envmap.h). scene/ */
#include "envmap.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "core/mem.h"
#include "scene.h"

#define PI_D 3.14159265358979323846

static double srgb_decode(double c)
{
	return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

void rd_envmap_release(struct rd_envmap *e)
{
	if (!e)
		return;
	rd_free(e->rgb);
	rd_free(e->marginal);
	rd_free(e->conditional);
	rd_free(e->row_pdf);
	rd_free(e->row_cos);
	memset(e, 0, sizeof(*e));
}

/* Luminance in double, so that any positive channel gives a positive weight
 * (no texel that is seen can be unreachable by sampling). */
static double lum_d(const float *rgb)
{
	return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
}

enum rd_status rd_envmap_build(struct rd_envmap *e, const struct rd_texture *t, float scale,
			       float rotation, struct rd_error *err)
{
	double *roww = NULL, total = 0;
	float lut[256];
	size_t w, h, n;

	memset(e, 0, sizeof(*e));
	if (!t || t->width <= 0 || t->height <= 0 || (!t->rgbaf && !t->rgba8))
		return rd_error_set(err, RD_ERR_INPUT, "environment map: empty image");
	if (t->width > RD_ENVMAP_MAX_SIDE || t->height > RD_ENVMAP_MAX_SIDE ||
	    (size_t)t->width * (size_t)t->height > RD_ENVMAP_MAX_TEXELS)
		return rd_error_set(err, RD_ERR_INPUT,
				    "environment map: %dx%d is over the cap (sides up to %d, "
				    "%u texels)",
				    t->width, t->height, RD_ENVMAP_MAX_SIDE, RD_ENVMAP_MAX_TEXELS);
	if (!isfinite(scale) || !(scale >= 0) || (double)scale > 3.0e38)
		return rd_error_set(err, RD_ERR_INPUT, "environment map: scale must be >= 0");
	if (!isfinite(rotation))
		return rd_error_set(err, RD_ERR_INPUT, "environment map: rotation not finite");
	w = (size_t)t->width;
	h = (size_t)t->height;
	n = w * h;
	e->width = t->width;
	e->height = t->height;
	double rot = fmod((double)rotation, 2 * PI_D);
	if (rot < 0)
		rot += 2 * PI_D;
	e->rotation = (float)rot;
	if (e->rotation >= (float)(2 * PI_D))
		e->rotation = 0;

	e->rgb = rd_malloc(n * 3 * sizeof(float));
	e->marginal = rd_malloc((h + 1) * sizeof(float));
	e->conditional = rd_malloc(h * (w + 1) * sizeof(float));
	e->row_pdf = rd_malloc(h * sizeof(float));
	e->row_cos = rd_malloc(h * 4 * sizeof(double));
	roww = rd_malloc(h * sizeof(double));
	if (!e->rgb || !e->marginal || !e->conditional || !e->row_pdf || !e->row_cos || !roww) {
		rd_free(roww);
		rd_envmap_release(e);
		return rd_error_set(err, RD_ERR_NOMEM, "environment map: out of memory (%dx%d)",
				    t->width, t->height);
	}

	/* Radiance in nits: checked, clamped at 0, scaled */
	if (t->rgba8)
		for (int k = 0; k < 256; k++)
			lut[k] = t->srgb ? (float)srgb_decode(k / 255.0) : (float)(k / 255.0);
	for (size_t i = 0; i < n; i++) {
		for (int c = 0; c < 3; c++) {
			double v = t->rgbaf ? (double)t->rgbaf[4 * i + (size_t)c]
					    : (double)lut[t->rgba8[4 * i + (size_t)c]];
			if (!isfinite(v)) {
				rd_envmap_release(e);
				rd_free(roww);
				return rd_error_set(err, RD_ERR_INPUT,
						    "environment map: texel (%zu, %zu) is not finite",
						    i % w, i / w);
			}
			v = v > 0 ? v * scale : 0;
			if (v > FLT_MAX) {
				rd_envmap_release(e);
				rd_free(roww);
				return rd_error_set(err, RD_ERR_INPUT,
						    "environment map: texel (%zu, %zu) times the "
						    "scale is too large",
						    i % w, i / w);
			}
			e->rgb[3 * i + (size_t)c] = (float)v;
		}
	}

	/* Row geometry: cos theta at the edges, and kept RD_ENVMAP_EDGE inside
	 * them (at the poles too, so that phi survives the float round trip) */
	for (size_t j = 0; j < h; j++) {
		double t0 = PI_D * (double)j / (double)h, t1 = PI_D * (double)(j + 1) / (double)h;
		double m = fmin(RD_ENVMAP_EDGE, 0.25 * (t1 - t0));
		e->row_cos[4 * j + 0] = j == 0 ? 1.0 : cos(t0);
		e->row_cos[4 * j + 1] = j + 1 == h ? -1.0 : cos(t1);
		e->row_cos[4 * j + 2] = cos(t0 + m);
		e->row_cos[4 * j + 3] = cos(t1 - m);
	}

	/* Conditional CDFs over columns (luminance; a texel's solid angle is
	 * the same across its row) and the weight of each row */
	for (size_t j = 0; j < h; j++) {
		float *cdf = e->conditional + j * (w + 1);
		const float *row = e->rgb + j * w * 3;
		double sum = 0, run = 0;
		for (size_t i = 0; i < w; i++)
			sum += lum_d(row + 3 * i);
		cdf[0] = 0;
		for (size_t i = 0; i < w; i++) {
			run += lum_d(row + 3 * i);
			cdf[i + 1] = sum > 0 ? (float)(run / sum) : (float)((double)(i + 1) / (double)w);
		}
		cdf[w] = 1;
		/* cos t0 - cos t1 = 2 sin((t0 + t1) / 2) sin((t1 - t0) / 2), no cancellation */
		double t0 = PI_D * (double)j / (double)h, t1 = PI_D * (double)(j + 1) / (double)h;
		double domega = 2 * PI_D / (double)w * 2 * sin(0.5 * (t0 + t1)) * sin(0.5 * (t1 - t0));
		roww[j] = sum * domega; /* row luminance times a texel's solid angle */
		total += roww[j];
	}
	if (!(total <= FLT_MAX)) {
		rd_envmap_release(e);
		rd_free(roww);
		return rd_error_set(err, RD_ERR_INPUT, "environment map: radiance too large");
	}
	e->integral = (float)total;

	/* Marginal CDF over rows, and each row's pdf per steradian factor from
	 * the float CDF as searched, so sample and eval agree with the draw */
	double run = 0;
	e->marginal[0] = 0;
	for (size_t j = 0; j < h; j++) {
		run += roww[j];
		e->marginal[j + 1] = total > 0 ? (float)(run / total) : (float)((double)(j + 1) / (double)h);
	}
	e->marginal[h] = 1;
	for (size_t j = 0; j < h; j++) {
		double t0 = PI_D * (double)j / (double)h, t1 = PI_D * (double)(j + 1) / (double)h;
		double domega = 2 * PI_D / (double)w * 2 * sin(0.5 * (t0 + t1)) * sin(0.5 * (t1 - t0));
		double pm = (double)e->marginal[j + 1] - (double)e->marginal[j];
		e->row_pdf[j] = total > 0 ? (float)(pm / domega) : 0.0f;
	}
	rd_free(roww);
	return RD_OK;
}

/* The largest k in [0, n - 1] with cdf[k] <= u, for cdf[0] = 0 <= u <
 * cdf[n] = 1: then cdf[k + 1] > u, so the interval found has width > 0. */
static size_t find_interval(const float *cdf, size_t n, float u)
{
	size_t lo = 0, hi = n - 1;
	while (lo < hi) {
		size_t mid = lo + (hi - lo + 1) / 2;
		if (cdf[mid] <= u)
			lo = mid;
		else
			hi = mid - 1;
	}
	return lo;
}

static float clamp_unit(float u)
{
	if (!(u >= 0.0f))
		return 0.0f;
	return u < 1.0f ? u : 0x1.fffffep-1f;
}

rd_vec3 rd_envmap_eval(const struct rd_envmap *e, rd_vec3 dir, float *pdf)
{
	double x = dir.x, y = dir.y, z = dir.z;
	size_t w = (size_t)e->width, h = (size_t)e->height;

	if (pdf)
		*pdf = 0;
	if (!rd_v3_finite(dir) || !(x * x + y * y + z * z > 0) || !e->rgb)
		return rd_v3(0, 0, 0);

	/* theta from atan2 of the horizontal length, not acos(y): exact near
	 * the poles, where y has too few bits left */
	double theta = atan2(hypot(x, z), y);
	double phi = atan2(z, x) + (double)e->rotation;
	phi = fmod(phi, 2 * PI_D);
	if (phi < 0)
		phi += 2 * PI_D;
	double fc = phi / (2 * PI_D) * (double)w, fr = theta / PI_D * (double)h;
	size_t col = fc <= 0 ? 0 : fc >= (double)w ? w - 1 : (size_t)fc;
	size_t row = fr <= 0 ? 0 : fr >= (double)h ? h - 1 : (size_t)fr;

	const float *cdf = e->conditional + row * (w + 1);
	const float *px = e->rgb + 3 * (row * w + col);
	if (pdf)
		*pdf = e->row_pdf[row] * (cdf[col + 1] - cdf[col]);
	return rd_v3(px[0], px[1], px[2]);
}

rd_vec3 rd_envmap_sample(const struct rd_envmap *e, float u1, float u2, rd_vec3 *dir,
			 float *pdf)
{
	size_t w = (size_t)e->width, h = (size_t)e->height;

	*dir = rd_v3(0, 1, 0);
	*pdf = 0;
	if (!e->rgb || !(e->integral > 0))
		return rd_v3(0, 0, 0);

	/* The texel: a row by the marginal, a column by the row's conditional */
	u1 = clamp_unit(u1);
	u2 = clamp_unit(u2);
	size_t row = find_interval(e->marginal, h, u1);
	const float *cdf = e->conditional + row * (w + 1);
	size_t col = find_interval(cdf, w, u2);
	double su = ((double)u1 - e->marginal[row]) /
		    ((double)e->marginal[row + 1] - (double)e->marginal[row]);
	double sv = ((double)u2 - cdf[col]) / ((double)cdf[col + 1] - (double)cdf[col]);

	/* Uniform by solid angle inside it: linear in cos theta and in phi,
	 * kept RD_ENVMAP_EDGE inside the edges */
	const double *rc = e->row_cos + 4 * row;
	double c = rc[0] + su * (rc[1] - rc[0]);
	c = fmin(fmax(c, rc[3]), rc[2]);
	double s = sqrt(fmax(0.0, (1.0 - c) * (1.0 + c)));
	double p0 = 2 * PI_D * (double)col / (double)w, p1 = 2 * PI_D * (double)(col + 1) / (double)w;
	double m = fmin(RD_ENVMAP_EDGE, 0.25 * (p1 - p0));
	double phi = p0 + sv * (p1 - p0);
	phi = fmin(fmax(phi, p0 + m), p1 - m) - (double)e->rotation;

	*dir = rd_v3((float)(s * cos(phi)), (float)c, (float)(s * sin(phi)));
	*pdf = e->row_pdf[row] * (cdf[col + 1] - cdf[col]);
	const float *px = e->rgb + 3 * (row * w + col);
	return rd_v3(px[0], px[1], px[2]);
}

float rd_envmap_power(const struct rd_envmap *e)
{
	return e ? 0.25f * e->integral : 0.0f;
}
