/* Debug views of the colour pipeline: luminance in false colour with a
 * legend in nits, the gamut-clip test, the SDR/HDR split. color/ — pure
 * functions from linear images (or the caller's display previews) to RGBA8
 * images that a viewer shows as they are. */
#ifndef RD_COLOR_DEBUGVIEW_H
#define RD_COLOR_DEBUGVIEW_H

#include "core/colorspace.h"
#include "core/err.h"
#include "core/image.h"

/* The largest image accepted (per side; RD_SCENE_MAX_RESOLUTION). */
#define RD_DEBUGVIEW_MAX_SIZE 16384

/* Luminance bands */

/* The false-colour scale: 13 bands whose edges are the decades from 0.001
 * to 100 cd/m^2 (one band per decade, the SDR range), then 200 and 400,
 * the HDR10 peaks 1000, 2000 and 4000, and the PQ peak 10000:
 *
 *   band  cd/m^2          colour        RGB
 *    0    below 0.001     black         0 0 0
 *    1    0.001 - 0.01    deep violet   64 0 96
 *    2    0.01 - 0.1      blue          0 0 200
 *    3    0.1 - 1         azure         0 110 255
 *    4    1 - 10          teal          0 170 170
 *    5    10 - 100        green         0 190 0
 *    6    100 - 200       yellow-green  160 230 0
 *    7    200 - 400       yellow        255 255 0
 *    8    400 - 1000      orange        255 160 0
 *    9    1000 - 2000     red-orange    255 70 0
 *   10    2000 - 4000     red           200 0 0
 *   11    4000 - 10000    magenta       255 0 200
 *   12    10000 and up    white         255 255 255
 *
 * Band k (1 .. 11) holds edge[k-1] <= Y < edge[k]; a luminance on an edge
 * belongs to the band above it. */
#define RD_DEBUGVIEW_BANDS 13

struct rd_debugview_legend {
	int bands;                          /* RD_DEBUGVIEW_BANDS */
	int edges;                          /* bands - 1 */
	const float *edge_nits;             /* [edges], ascending */
	const unsigned char (*band_rgb)[3]; /* [bands] */
	const char *const *band_label;      /* [bands]: the lower edge as drawn,
					     * "0", "0.001", … "10000" */
};

/* The table above (static storage, thread-safe). */
const struct rd_debugview_legend *rd_debugview_legend(void);

/* The band of a luminance in cd/m^2: 0 for NaN and values below 0.001,
 * 12 for 10000 and up (and +inf). */
int rd_debugview_band(float nits);

/* Height in pixels of the legend strip drawn along the bottom of a width x
 * height image (9 rows of a font scale s = height / 540, 1 … 4), or 0 when
 * the image is too small for one (below 104 x 36). Its 13 cells split the
 * width evenly, cell k from k * width / 13, each filled with its band's
 * colour and labelled with its lower edge (band 0 with "0 nits") when the
 * label fits, in black or white, whichever is farther from the colour. */
int rd_debugview_legend_height(int width, int height);

/* Luminance view */

struct rd_debugview_luminance_params {
	enum rd_color_space space; /* the primaries of the input's RGB */
	float scale;               /* > 0: multiplies Y before banding */
	int legend;                /* nonzero: draw the legend strip */
};

/* Writes each pixel's band colour (alpha 255), for Y = scale *
 * rd_color_luminance(space, rgb) (NaN and negative Y fall in band 0), and
 * then the legend strip if asked for and rd_debugview_legend_height()
 * allows. Two uses:
 *   before tone mapping: the rendering-space radiance, space = the
 *   rendering space. rayd's radiance is in cd/m^2, so scale 1 shows the
 *   luminance entering the camera; scale = the exposure scale
 *   (2^stops / (1.2 * 2^EV100)) shows the exposed value the tone scale
 *   receives, on which 1 is the camera's saturation (the legend's numbers
 *   then count in that unit);
 *   after tone mapping: the display light in cd/m^2, which the caller
 *   decodes from the display transform's output (hdr10-*: PQ decoded,
 *   space rec2020; p3d65-pq-1000: p3d65; sdr-*: the linear output times
 *   100, rec709; scrgb: the values times 80, rec709), scale 1.
 * in is RGB32F, out RGBA8 of the same size (not aliasing). Returns RD_OK,
 * or RD_ERR_INPUT (bad view, size or params; out untouched). */
enum rd_status rd_debugview_luminance(const struct rd_debugview_luminance_params *p,
				      const struct rd_image_view *in,
				      struct rd_image_view *out, struct rd_error *err);

/* Gamut-clip test */

struct rd_debugview_gamut_params {
	enum rd_color_space space; /* the primaries of the input's RGB */
	float scale;               /* > 0: multiplies the input */
	/* >= 0: with max > 0 a channel above max (after the conversion) is
	 * out of range too; 0 tests only for negatives */
	float max;
};

/* Converts scale * rgb to linear Rec.709 (rd_color_matrix_space) and writes
 * cyan (0, 255, 255) where a channel is below 0 or, with max > 0, above
 * max (each with a tolerance of 1e-5 of the largest |channel|, so that
 * rounding on the gamut's boundary does not count); elsewhere a grey of
 * the sRGB-encoded luminance Y / (max > 0 ? max : 1), clamped. NaN shows
 * black. Alpha 255. in is RGB32F, out RGBA8 of the same size (not
 * aliasing). Returns RD_OK or RD_ERR_INPUT (out untouched). */
enum rd_status rd_debugview_gamut(const struct rd_debugview_gamut_params *p,
				  const struct rd_image_view *in, struct rd_image_view *out,
				  struct rd_error *err);

/* SDR/HDR split */

/* out = sdr in the columns x < split_x, a white (255, 255, 255, 255)
 * divider in column split_x, hdr in the columns x > split_x (all hdr for
 * split_x < 0, all sdr for split_x >= width). All three are RGBA8 of one
 * size; out may be sdr or hdr itself. The previews are the caller's: the
 * SDR one usually brightened to the level SDR is viewed at on the HDR
 * display. Returns RD_OK or RD_ERR_INPUT (out untouched). */
enum rd_status rd_debugview_split(const struct rd_image_view *sdr,
				  const struct rd_image_view *hdr, int split_x,
				  struct rd_image_view *out, struct rd_error *err);

#endif
