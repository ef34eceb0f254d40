/* The displays of the ACES output stage: names, encoding primaries and
 * default parameters. color/ */
#include <stddef.h>
#include <string.h>
#include <strings.h>

#include "aces.h"

static const char *const rd_display__names[RD_DISPLAY_COUNT] = {
	[RD_DISPLAY_SDR_SRGB] = "sdr-srgb",
	[RD_DISPLAY_SDR_REC709] = "sdr-rec709",
	[RD_DISPLAY_HDR10_1000] = "hdr10-1000",
	[RD_DISPLAY_HDR10_2000] = "hdr10-2000",
	[RD_DISPLAY_HDR10_4000] = "hdr10-4000",
	[RD_DISPLAY_P3D65_PQ_1000] = "p3d65-pq-1000",
	[RD_DISPLAY_SCRGB] = "scrgb",
};

/* Peak luminance of each SSTS preset (the RRTODT file names); 0 for SDR. */
static const double rd_display__y_max[RD_DISPLAY_COUNT] = {
	[RD_DISPLAY_HDR10_1000] = 1000.0, [RD_DISPLAY_HDR10_2000] = 2000.0,
	[RD_DISPLAY_HDR10_4000] = 4000.0, [RD_DISPLAY_P3D65_PQ_1000] = 1000.0,
	[RD_DISPLAY_SCRGB] = 1000.0,
};

const char *rd_display_name(enum rd_display d)
{
	if ((unsigned)d >= RD_DISPLAY_COUNT)
		return NULL;
	return rd_display__names[d];
}

int rd_display_parse(const char *name, enum rd_display *out)
{
	if (!name || !out)
		return -1;
	for (int i = 0; i < RD_DISPLAY_COUNT; i++) {
		if (!strcasecmp(name, rd_display__names[i])) {
			*out = (enum rd_display)i;
			return 0;
		}
	}
	return -1;
}

int rd_display_is_ssts(enum rd_display d)
{
	return (unsigned)d < RD_DISPLAY_COUNT && rd_display__y_max[d] > 0;
}

const struct rd_primaries *rd_display_primaries(enum rd_display d)
{
	switch (d) {
	case RD_DISPLAY_SDR_SRGB:
	case RD_DISPLAY_SDR_REC709:
	case RD_DISPLAY_SCRGB: return rd_color_space_primaries(RD_SPACE_REC709);
	case RD_DISPLAY_HDR10_1000:
	case RD_DISPLAY_HDR10_2000:
	case RD_DISPLAY_HDR10_4000: return rd_color_space_primaries(RD_SPACE_REC2020);
	case RD_DISPLAY_P3D65_PQ_1000: return rd_color_space_primaries(RD_SPACE_P3D65);
	case RD_DISPLAY_COUNT: break;
	}
	return NULL;
}

void rd_display_params_default(enum rd_display d, struct rd_display_params *p)
{
	memset(p, 0, sizeof(*p));
	p->display = d;
	p->exposure = 1.0;
	p->blue_fix = 0.0;
	p->remap = 0;
	/* The RRTODT presets: Y_MIN 0.0001, Y_MID 15 cd/m^2 */
	p->y_min = 0.0001;
	p->y_mid = 15.0;
	p->y_max = (unsigned)d < RD_DISPLAY_COUNT && rd_display__y_max[d] > 0 ? rd_display__y_max[d]
									  : 1000.0;
}
