/* HDR10 static metadata: SMPTE ST 2086 mastering display colour volume and
 * the CTA-861.3 content light levels (MaxCLL, MaxFALL), measured from frames
 * and converted to the integer units of PNG and of HDMI/DXGI.
 * color/ — pure functions, no I/O; see shared/notes/color.md (e). */
#ifndef RD_COLOR_HDRMETA_H
#define RD_COLOR_HDRMETA_H

#include <stdint.h>

#include "core/colorspace.h"
#include "core/err.h"
#include "core/image.h"

/* What an HDR10 frame or file carries, in physical units. */
struct rd_hdrmeta {
	/* ST 2086: the mastering display's primaries and white (CIE 1931
	 * xy) and its max and min luminance in cd/m^2 */
	struct rd_primaries mastering;
	double max_lum, min_lum;
	/* CTA-861.3 in cd/m^2; 0 means unknown */
	double max_cll, max_fall;
};

/* Fills *out with mastering metadata for a display with the primaries of
 * `space` and a D65 white (RD_SPACE_REC2020, RD_SPACE_P3D65 or
 * RD_SPACE_REC709), max_lum and min_lum in cd/m^2, and MaxCLL = MaxFALL = 0
 * (unknown until measured). Returns RD_OK, or RD_ERR_INPUT (out untouched)
 * for another space, a non-finite luminance, min_lum < 0 or
 * max_lum <= min_lum. */
enum rd_status rd_hdrmeta_default(enum rd_color_space space, double max_lum,
				  double min_lum, struct rd_hdrmeta *out,
				  struct rd_error *err);

/* The light levels of one frame (CTA-861.3-A annex), in cd/m^2. */
struct rd_hdrmeta_light {
	double max_cll; /* max over pixels of maxRGB */
	double fall;    /* mean over pixels of maxRGB */
};

/* Measures a frame of linear display light in cd/m^2: an RD_PIXEL_RGB32F
 * view, any row stride (a multiple of 4 bytes). maxRGB = max(R, G, B) per
 * pixel with negatives and NaN counted as 0 (+inf stays +inf). To leave
 * letterbox bars out, pass a view of the active area only. Returns RD_OK,
 * or RD_ERR_INPUT (out untouched) for a NULL or malformed view. */
enum rd_status rd_hdrmeta_frame_light(const struct rd_image_view *nits,
				      struct rd_hdrmeta_light *out,
				      struct rd_error *err);

/* The same measure for a frame that exists only as PQ signal (full range,
 * 1.0 = 10000 cd/m^2; RD_PIXEL_RGB32F view). PQ is monotonic, so one EOTF
 * per pixel, of the largest channel, gives its maxRGB. */
enum rd_status rd_hdrmeta_frame_light_pq(const struct rd_image_view *pq,
					 struct rd_hdrmeta_light *out,
					 struct rd_error *err);

/* MaxCLL and MaxFALL over a sequence of frames: MaxCLL is the largest frame
 * CLL, MaxFALL the largest frame FALL. Plain data; init before the first
 * frame, init again to start a new sequence. */
struct rd_hdrmeta_acc {
	double max_cll, max_fall;
	long frames;
};

void rd_hdrmeta_acc_init(struct rd_hdrmeta_acc *acc);
void rd_hdrmeta_acc_add(struct rd_hdrmeta_acc *acc,
			const struct rd_hdrmeta_light *frame);
/* Copies the sequence's MaxCLL and MaxFALL into m (the mastering fields
 * stay as they are). */
void rd_hdrmeta_acc_apply(const struct rd_hdrmeta_acc *acc,
			  struct rd_hdrmeta *m);

/* The fields of PNG mDCv and cLLi (PNG 3rd edition). */
struct rd_hdrmeta_png {
	uint16_t xy[8];             /* R x,y, G x,y, B x,y, W x,y; 0.00002 */
	uint32_t max_lum, min_lum;  /* 0.0001 cd/m^2 */
	uint32_t max_cll, max_fall; /* 0.0001 cd/m^2 */
};

/* HDMI DRM InfoFrame (CTA-861.3) / DXGI_HDR_METADATA_HDR10 style. The
 * chromaticities are in DXGI's order R, G, B, W (H.265 SEI wants G, B, R). */
struct rd_hdrmeta_hdmi {
	uint16_t xy[8];             /* R x,y, G x,y, B x,y, W x,y; 0.00002 */
	uint16_t max_lum;           /* 1 cd/m^2 */
	uint16_t min_lum;           /* 0.0001 cd/m^2 */
	uint16_t max_cll, max_fall; /* 1 cd/m^2 */
};

/* The integer units: each value divided by its unit, rounded to nearest
 * (halves away from zero), negatives and NaN to 0, and saturated at the
 * field type's largest value. */
void rd_hdrmeta_to_png(const struct rd_hdrmeta *m, struct rd_hdrmeta_png *out);
void rd_hdrmeta_to_hdmi(const struct rd_hdrmeta *m,
			struct rd_hdrmeta_hdmi *out);

/* The ST 2084 EOTF: a full-range PQ signal (clamped to [0, 1]; NaN as 0)
 * to cd/m^2, 1.0 = 10000. */
double rd_hdrmeta_pq_eotf(double signal);

/* Decodes a PQ image to cd/m^2 with rd_hdrmeta_pq_eotf per channel. Both
 * are RD_PIXEL_RGB32F views of the same size; out may be in itself
 * (the same pixels) but must not otherwise overlap it. Returns RD_OK or
 * RD_ERR_INPUT. */
enum rd_status rd_hdrmeta_pq_decode(const struct rd_image_view *in,
				    struct rd_image_view *out,
				    struct rd_error *err);

#endif
