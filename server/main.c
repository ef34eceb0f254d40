/* rayd: the composition root — parses the command line and hands the work
 * to session/. */
#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "color/aces.h"
#include "core/err.h"
#include "scene/scene.h"
#include "session/colorcmd.h"
#include "session/serve.h"
#include "session/session.h"


static const char usage_text[] =
	"usage: rayd serve [--port N] [--bind ADDR] [--scene-root DIR] ...  (see rayd serve --help)\n"
	"       rayd render SCENE [options]\n"
	"       rayd color --display NAME [options] < rgb.txt   (see rayd color --help)\n"
	"       rayd --help | --version\n"
	"\n"
	"rayd render: render SCENE (a JSON scene file, a model file: .gltf, .glb, .obj,\n"
	".ply, each maybe .gz, or builtin:NAME) progressively and write the result.\n"
	"  --spp N              samples per pixel: exactly N per pixel with --regen sync,\n"
	"                       a mean of at least N with continuous (default: the\n"
	"                       scene's, else 64)\n"
	"  --time S             stop after S seconds of rendering instead (or as well)\n"
	"  --width W --height H image size, 1..16384 (default: the scene's, else 512)\n"
	"  --max-bounces N      at most N indirect bounces, 0 = direct light only,\n"
	"                       -1 = unbounded (default: the scene's, else 8)\n"
	"  --bounces-per-tick B bounces each path advances per tick (default: with sync\n"
	"                       regen 64, so a tick takes every path to its end; with\n"
	"                       continuous 1)\n"
	"  --regen sync|continuous\n"
	"                       sync: a new camera ray per pixel only when every path\n"
	"                       of the pass has ended; continuous: a finished path's slot\n"
	"                       takes a new camera ray at once (default sync)\n"
	"  --seed N             sample seed (default 1)\n"
	"  --threads N          worker threads (default: one per CPU it may run on)\n"
	"  --sampler sobol|random\n"
	"                       sample sequence (default sobol: Owen-scrambled Sobol)\n"
	"  --rr-depth N         Russian roulette from N reflections on, -1 off (default 3)\n"
	"  --lights mis|nee|bsdf\n"
	"                       light estimators: both with MIS (default), next-event\n"
	"                       estimation only, BSDF sampling only\n"
	"  --target-error E     stop once the relMSE estimate is at most E, with adaptive\n"
	"                       sampling: 8x8 tiles below their share of E take no new\n"
	"                       paths (--adaptive off: uniform until E)\n"
	"  --streams 2|1        2 (default): odd and even samples from two independent\n"
	"                       sequences, so the error estimate sees QMC convergence\n"
	"  --spectral           the spectral reference path tracer (hero wavelengths,\n"
	"                       uplifted colours, CIE 1931 observer; untextured scenes,\n"
	"                       --spp or --time only)\n"
	"  --trace single|packet8\n"
	"                       how bounce and shadow rays are traced (default packet8)\n"
	"  --out FILE.exr|FILE.png\n"
	"                       write the image (repeatable); EXR is linear float RGB\n"
	"                       in the scene's rendering space (its chromaticities in\n"
	"                       the header), PNG goes through --display (default: 8-bit\n"
	"                       sdr-srgb) (default: render.exr)\n"
	"  --aovs               add spp, variance.R/G/B and first-hit albedo, normal and\n"
	"                       depth channels to EXR outputs\n"
	"  --display NAME       the PNG's display transform (ACES 1.x RRT + ODT):\n"
	"                       sdr-srgb (default; 8-bit), sdr-rec709 (8-bit BT.1886),\n"
	"                       hdr10-1000|2000|4000, p3d65-pq-1000 (16-bit PQ with cICP,\n"
	"                       mDCv and cLLi chunks); scrgb is linear: use EXR\n"
	"  --blue-fix F         blend in ACES's blue-light artifact fix LMT, 0..1\n"
	"  --bloom I            bloom the PNG with intensity I (threshold from the EV100;\n"
	"                       --bloom-radius R, a fraction of the height)\n"
	"  --overlay UI.png     composite an RGBA8 sRGB overlay of the output size into the\n"
	"                       PNG (over HDR: blended in AP1, Y_MAX moved toward the UI's\n"
	"                       white, --overlay-nits N, 80..300, default 200)\n"
	"  --debug-view V       write the PNG as a debug view: luminance (scene nits),\n"
	"                       luminance-display (display nits), gamut (outside Rec.709\n"
	"                       in cyan) or split (SDR left, HDR right)\n"
	"  --resolution-scale S render at S (0.1..1) of the output size and upscale\n"
	"                       bilinearly (not with --aovs)\n"
	"  --exposure S         scale the PNG by 2^S before the display transform (default 0;\n"
	"                       EXR is always unscaled radiance in nits)\n"
	"  --stats FILE.json    write render statistics\n"
	"  --quiet              no progress on stderr\n"
	"built-in scenes: builtin:cornell, builtin:furnace\n"
	"exit status: 0 done, 1 runtime failure, 2 bad input or usage\n";

__attribute__((format(printf, 1, 2)))
static int usage_error(const char *fmt, ...)
{
	va_list ap;
	fprintf(stderr, "rayd: ");
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fprintf(stderr, " (see rayd --help)\n");
	return 2;
}

/* Parses an integer in [lo, hi]; returns 0 on success. */
static int parse_int(const char *s, long lo, long hi, long *out)
{
	char *end;
	long v;

	if (!s || !*s)
		return -1;
	errno = 0;
	v = strtol(s, &end, 10);
	if (errno || *end || v < lo || v > hi)
		return -1;
	*out = v;
	return 0;
}

static int parse_double(const char *s, double lo, double hi, double *out)
{
	char *end;
	double v;

	if (!s || !*s)
		return -1;
	errno = 0;
	v = strtod(s, &end);
	if (errno || *end || !(v >= lo && v <= hi))
		return -1;
	*out = v;
	return 0;
}

static int cmd_render(int argc, char **argv)
{
	struct rd_offline_opts o;
	struct rd_error err;
	long v;
	double d;

	rd_offline_opts_default(&o);
	o.progress = 1;
	for (int i = 0; i < argc; i++) {
		const char *a = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
#define NEED_VALUE()                                                           \
	do {                                                                   \
		if (!val)                                                      \
			return usage_error("%s needs a value", a);       \
		i++;                                                           \
	} while (0)
#define BAD_VALUE(range) return usage_error("bad value \"%s\" for %s (" range ")", val, a)
		if (strcmp(a, "--spp") == 0) {
			NEED_VALUE();
			if (parse_int(val, 1, 1L << 30, &v))
				BAD_VALUE("an integer 1..2^30");
			o.spp = (int)v;
		} else if (strcmp(a, "--time") == 0) {
			NEED_VALUE();
			if (parse_double(val, 1e-6, 1e9, &d))
				BAD_VALUE("seconds > 0");
			o.time_limit = d;
		} else if (strcmp(a, "--width") == 0 || strcmp(a, "--height") == 0) {
			NEED_VALUE();
			if (parse_int(val, 1, RD_SCENE_MAX_RESOLUTION, &v))
				BAD_VALUE("an integer 1..16384");
			if (a[2] == 'w')
				o.width = (int)v;
			else
				o.height = (int)v;
		} else if (strcmp(a, "--max-bounces") == 0) {
			NEED_VALUE();
			if (parse_int(val, -1, 100000, &v))
				BAD_VALUE("an integer -1..100000");
			o.max_bounces = (int)v;
			o.have_max_bounces = 1;
		} else if (strcmp(a, "--bounces-per-tick") == 0) {
			NEED_VALUE();
			if (parse_int(val, 1, 1024, &v))
				BAD_VALUE("an integer 1..1024");
			o.bounces_per_tick = (int)v;
		} else if (strcmp(a, "--regen") == 0) {
			NEED_VALUE();
			if (strcmp(val, "sync") == 0)
				o.regen = RD_REGEN_SYNC;
			else if (strcmp(val, "continuous") == 0)
				o.regen = RD_REGEN_CONTINUOUS;
			else
				BAD_VALUE("sync or continuous");
		} else if (strcmp(a, "--seed") == 0) {
			NEED_VALUE();
			if (parse_int(val, 0, 4294967295L, &v))
				BAD_VALUE("an integer 0..4294967295");
			o.seed = (uint32_t)v;
		} else if (strcmp(a, "--threads") == 0) {
			NEED_VALUE();
			if (parse_int(val, 1, 1024, &v))
				BAD_VALUE("an integer 1..1024");
			o.threads = (int)v;
		} else if (strcmp(a, "--sampler") == 0) {
			NEED_VALUE();
			if (strcmp(val, "sobol") == 0)
				o.sampler = RD_SAMPLER_SOBOL;
			else if (strcmp(val, "random") == 0)
				o.sampler = RD_SAMPLER_RANDOM;
			else
				BAD_VALUE("sobol or random");
		} else if (strcmp(a, "--lights") == 0) {
			NEED_VALUE();
			if (strcmp(val, "mis") == 0)
				o.lights = RD_LIGHTS_MIS;
			else if (strcmp(val, "nee") == 0)
				o.lights = RD_LIGHTS_NEE;
			else if (strcmp(val, "bsdf") == 0)
				o.lights = RD_LIGHTS_BSDF;
			else
				BAD_VALUE("mis, nee or bsdf");
		} else if (strcmp(a, "--target-error") == 0) {
			NEED_VALUE();
			if (parse_double(val, 1e-12, 1e6, &d))
				BAD_VALUE("a number 1e-12..1e6");
			o.target_error = d;
		} else if (strcmp(a, "--adaptive") == 0) {
			NEED_VALUE();
			if (strcmp(val, "on") == 0)
				o.adaptive = 1;
			else if (strcmp(val, "off") == 0)
				o.adaptive = 0;
			else
				BAD_VALUE("on or off");
		} else if (strcmp(a, "--streams") == 0) {
			NEED_VALUE();
			if (strcmp(val, "2") == 0)
				o.one_stream = 0;
			else if (strcmp(val, "1") == 0)
				o.one_stream = 1;
			else
				BAD_VALUE("2 or 1");
		} else if (strcmp(a, "--rr-depth") == 0) {
			NEED_VALUE();
			if (parse_int(val, -1, 100000, &v))
				BAD_VALUE("an integer -1..100000");
			o.rr_depth = (int)v;
		} else if (strcmp(a, "--trace") == 0) {
			NEED_VALUE();
			if (strcmp(val, "single") == 0)
				o.trace_mode = RD_TRACE_SINGLE;
			else if (strcmp(val, "packet8") == 0)
				o.trace_mode = RD_TRACE_PACKET8;
			else
				BAD_VALUE("single or packet8");
		} else if (strcmp(a, "--out") == 0) {
			NEED_VALUE();
			const char *dot = strrchr(val, '.');
			if (!dot || (strcasecmp(dot, ".exr") != 0 && strcasecmp(dot, ".png") != 0))
				BAD_VALUE("a file name ending in .exr or .png");
			if (o.nouts == RD_OFFLINE_MAX_OUTS)
				return usage_error("more than 8 %s options", a);
			o.outs[o.nouts++] = val;
		} else if (strcmp(a, "--stats") == 0) {
			NEED_VALUE();
			o.stats_path = val;
		} else if (strcmp(a, "--exposure") == 0) {
			NEED_VALUE();
			if (parse_double(val, -64, 64, &d))
				BAD_VALUE("stops, -64..64");
			o.exposure = d;
		} else if (strcmp(a, "--display") == 0) {
			enum rd_display dsp;
			NEED_VALUE();
			if (rd_display_parse(val, &dsp) != 0)
				BAD_VALUE("sdr-srgb, sdr-rec709, hdr10-1000, hdr10-2000, hdr10-4000, "
					  "p3d65-pq-1000 or scrgb");
			o.display = (int)dsp;
		} else if (strcmp(a, "--blue-fix") == 0) {
			NEED_VALUE();
			if (parse_double(val, 0, 1, &d))
				BAD_VALUE("a strength 0..1");
			o.blue_fix = d;
		} else if (strcmp(a, "--bloom") == 0) {
			NEED_VALUE();
			if (parse_double(val, 0, 1000, &d))
				BAD_VALUE("an intensity 0..1000 (1: the bright part's energy once)");
			o.bloom = (float)d;
		} else if (strcmp(a, "--bloom-radius") == 0) {
			NEED_VALUE();
			if (parse_double(val, 0.001, 1, &d))
				BAD_VALUE("a fraction of the height, 0.001..1");
			o.bloom_radius = (float)d;
		} else if (strcmp(a, "--overlay") == 0) {
			NEED_VALUE();
			o.overlay = val;
		} else if (strcmp(a, "--overlay-nits") == 0) {
			NEED_VALUE();
			if (parse_double(val, 80, 300, &d))
				BAD_VALUE("the UI's white in cd/m^2, 80..300");
			o.overlay_nits = d;
		} else if (strcmp(a, "--debug-view") == 0) {
			NEED_VALUE();
			if ((o.debug_view = rd_session_debug_view_parse(val)) < 0)
				BAD_VALUE("luminance, luminance-display, gamut or split");
		} else if (strcmp(a, "--resolution-scale") == 0) {
			NEED_VALUE();
			if (parse_double(val, 0.1, 1, &d))
				BAD_VALUE("a fraction 0.1..1");
			o.resolution_scale = d;
		} else if (strcmp(a, "--aovs") == 0) {
			o.aovs = 1;
		} else if (strcmp(a, "--spectral") == 0) {
			o.spectral = 1;
		} else if (strcmp(a, "--quiet") == 0) {
			o.progress = 0;
		} else if (a[0] == '-' && a[1] == '-') {
			return usage_error("unknown option %s", a);
		} else if (!o.scene) {
			o.scene = a;
		} else {
			return usage_error("unexpected argument \"%s\"", a);
		}
#undef NEED_VALUE
#undef BAD_VALUE
	}
	if (!o.scene)
		return usage_error("render needs a SCENE (a file or builtin:NAME)");
	if (o.nouts == 0)
		o.outs[o.nouts++] = "render.exr";
	if (o.aovs && o.resolution_scale < 1)
		return usage_error("--aovs needs the full resolution (no --resolution-scale)");

	rd_error_clear(&err);
	enum rd_status st = rd_session_offline_run(&o, &err);
	if (st) {
		fprintf(stderr, "rayd: %s\n", err.msg);
		return rd_status_exit_code(st);
	}
	return 0;
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		fputs(usage_text, stderr);
		return 2;
	}
	if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
	    strcmp(argv[1], "help") == 0) {
		fputs(usage_text, stdout);
		return 0;
	}
	if (strcmp(argv[1], "--version") == 0) {
		printf("rayd %s\n", RD_VERSION);
		return 0;
	}
	if (strcmp(argv[1], "render") == 0)
		return cmd_render(argc - 2, argv + 2);
	if (!strcmp(argv[1], "color"))
		return rd_colorcmd_main(argc - 1, argv + 1);
	if (!strcmp(argv[1], "serve"))
		return rd_serve_main(argc - 1, argv + 1);
	return usage_error("unknown command \"%s\"", argv[1]);
}
