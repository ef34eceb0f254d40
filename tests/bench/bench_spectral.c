/* How far RGB rendering in rec709, acescg and rec2020 lands from the
 * spectral reference (render/spectral.h), after the display transform, on
 * the Cornell box and on the Cornell box lit by a saturated ACEScg blue;
 * and what the spectral mode costs per sample. Writes
 * its section of tests/bench/ACCURACY.md (replaced on each run).
 * Usage: bench_spectral [OUT.md] [--quick]; RD_SPECTRAL_SPP and
 * RD_SPECTRAL_SIZE override the samples per pixel and the image side. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "lib_bench.h"
#include "lib_render.h"
#include "color/aces.h"
#include "color/color.h"
#include "core/colorspace.h"
#include "core/pool.h"
#include "render/render.h"
#include "render/spectral.h"
#include "scene/accel.h"
#include "scene/scene.h"
#include "scene/cornell_json.inc"

#define THREADS 2
#define EXPOSURE_STOPS 1.5 /* as make run / make render show the Cornell box */

#define HEADING "## Spectral reference: how far RGB rendering lands from it"
static char section[32768];
static size_t section_len;
#define emit(...) rt_bench_emit(section, sizeof(section), &section_len, __VA_ARGS__)

static double cpu_now(void)
{
	struct timespec t;
	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
	return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* --- scenes --- */

static char *replace(const char *text, const char *from, const char *to)
{
	size_t nf = strlen(from), nt = strlen(to), n = 0;
	for (const char *p = strstr(text, from); p; p = strstr(p + nf, from))
		n++;
	char *out = malloc(strlen(text) + n * (nt > nf ? nt - nf : 0) + 1), *o = out;
	const char *p = text, *q;
	while ((q = strstr(p, from))) {
		memcpy(o, p, (size_t)(q - p));
		o += q - p;
		memcpy(o, to, nt);
		o += nt;
		p = q + nf;
	}
	strcpy(o, p);
	return out;
}

struct bench_scene {
	const char *name, *what;
	const char *light; /* replacement of the light's radiance, or NULL */
};

static const struct bench_scene scenes[] = {
	{"cornell", "builtin:cornell (RGB albedos and light picked in rec709)", NULL},
	{"blue-light",
	 "builtin:cornell lit by a saturated ACEScg blue, radiance (1.8, 4.8, 60) picked in acescg "
	 "(outside the Rec.709 gamut, so rec709 clamps it; inside Rec.2020's)",
	 "\"radiance\":[1.8,4.8,60.0],\"color_space\":\"acescg\""},
};

static struct rd_scene *load(const struct bench_scene *b, const char *space)
{
	char head[96];
	snprintf(head, sizeof(head), "{\"rendering_space\":\"%s\",\"name\":", space);
	char *t1 = b->light ? replace(cornell_json, "\"radiance\":[17.0,12.0,4.0]", b->light)
			    : strdup(cornell_json);
	char *t2 = replace(t1, "{\"name\":", head);
	struct rd_scene *s = NULL;
	struct rd_error err = {0};
	if (rd_scene_parse_json(t2, strlen(t2), b->name, &s, &err))
		fprintf(stderr, "bench_spectral: %s: %s\n", b->name, err.msg);
	free(t1);
	free(t2);
	return s;
}

/* --- renders --- */

struct image {
	int w, h;
	enum rd_color_space space;
	float *rgb;     /* linear, in space */
	double cpu;     /* CPU seconds */
	double poor_de; /* spectral: worst uplift residual */
};

/* The RGB integrator, as tests/lib_render.c runs it; cpu counts only the
 * ticks (not the BVH build or the pool start). */
static int render_rgb(const struct rd_scene *s, int side, int spp, uint32_t seed, struct image *out)
{
	struct rd_error err = {0};
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *pool = NULL;
	struct rd_renderer *r = NULL;
	struct rd_render_settings rs;
	int rc = -1;
	rd_render_settings_default(&rs);
	rs.width = rs.height = side;
	rs.seed = seed;
	if (rd_rtdevice_create(&dev, THREADS, &err) || rd_accel_build(dev, s, &accel, &err) ||
	    rd_pool_create(&pool, THREADS, &err) || rd_renderer_create(&r, s, accel, &rs, &err)) {
		fprintf(stderr, "bench_spectral: %s\n", err.msg);
		goto out;
	}
	double t0 = cpu_now();
	for (;;) {
		int allow = rd_renderer_passes(r) < (uint64_t)spp;
		if (!allow && rd_renderer_alive(r) == 0)
			break;
		rd_renderer_tick(r, pool, allow);
	}
	out->cpu = cpu_now() - t0;
	out->w = out->h = side;
	out->space = s->space;
	out->rgb = malloc(3 * (size_t)side * (size_t)side * sizeof(float));
	rd_accum_mean(rd_renderer_accum(r), out->rgb);
	rc = 0;
out:
	rd_renderer_destroy(r);
	rd_pool_destroy(pool);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	return rc;
}

static int render_spectral(const struct rd_scene *s, int side, int spp, uint32_t seed,
			   struct image *out)
{
	struct rd_error err = {0};
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *pool = NULL;
	struct rd_spectral *sp = NULL;
	struct rd_spectral_settings ss;
	int rc = -1;
	rd_spectral_settings_default(&ss);
	ss.width = ss.height = side;
	ss.seed = seed;
	if (rd_rtdevice_create(&dev, THREADS, &err) || rd_accel_build(dev, s, &accel, &err) ||
	    rd_pool_create(&pool, THREADS, &err) || rd_spectral_create(&sp, s, accel, &ss, &err)) {
		fprintf(stderr, "bench_spectral: %s\n", err.msg);
		goto out;
	}
	double t0 = cpu_now();
	rd_spectral_render(sp, pool, spp);
	out->cpu = cpu_now() - t0;
	out->w = out->h = side;
	out->space = s->space;
	out->rgb = malloc(3 * (size_t)side * (size_t)side * sizeof(float));
	rd_accum_mean(rd_spectral_accum(sp), out->rgb);
	rd_spectral_poor_fits(sp, &out->poor_de);
	rc = 0;
out:
	rd_spectral_destroy(sp);
	rd_pool_destroy(pool);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	return rc;
}

/* --- display transform and metrics --- */

/* The display signal of every pixel (3 doubles each). */
static double *display(const struct image *im, enum rd_display d)
{
	struct rd_display_params p;
	struct rd_aces a;
	size_t n = (size_t)im->w * (size_t)im->h;
	double *sig = malloc(3 * n * sizeof(double));
	rd_display_params_default(d, &p);
	p.exposure = pow(2.0, EXPOSURE_STOPS);
	if (rd_aces_init(&a, im->space, &p, NULL) != RD_OK) {
		fprintf(stderr, "bench_spectral: display transform failed\n");
		exit(1);
	}
	for (size_t i = 0; i < n; i++) {
		double in[3] = {im->rgb[3 * i], im->rgb[3 * i + 1], im->rgb[3 * i + 2]};
		rd_aces_apply(&a, in, sig + 3 * i);
	}
	return sig;
}

/* SDR sRGB signal -> CIELAB of the displayed colour (display white Y = 1,
 * D65): the sRGB curve (IEC 61966-2-1) inverted, Rec.709 primaries. */
static void srgb_to_lab(const double s[3], double lab[3])
{
	double m[3][3], lin[3], xyz[3];
	rd_spectral_space_to_xyz(RD_SPACE_REC709, m);
	for (int k = 0; k < 3; k++)
		lin[k] = rd_color_srgb_decode((float)s[k]);
	for (int r = 0; r < 3; r++)
		xyz[r] = m[r][0] * lin[0] + m[r][1] * lin[1] + m[r][2] * lin[2];
	rd_spectral_xyz_to_lab(xyz, lab);
}

/* HDR10 PQ Rec.2020 signal -> ICtCp (ITU-R BT.2100-2, Tables 6 and 7:
 * the LMS matrix over 4096, PQ of each cone signal in cd/m^2, then I, Ct,
 * Cp); ITP scales T by 1/2 (ITU-R BT.2124-0). */
static void pq_to_itp(const double s[3], double itp[3])
{
	double r = rd_pq_decode(s[0]), g = rd_pq_decode(s[1]), b = rd_pq_decode(s[2]);
	double l = (1688 * r + 2146 * g + 262 * b) / 4096;
	double m = (683 * r + 2951 * g + 462 * b) / 4096;
	double sc = (99 * r + 309 * g + 3688 * b) / 4096;
	double lp = rd_pq_encode(l), mp = rd_pq_encode(m), sp = rd_pq_encode(sc);
	itp[0] = 0.5 * lp + 0.5 * mp;
	itp[1] = 0.5 * (6610 * lp - 13613 * mp + 7003 * sp) / 4096;
	itp[2] = (17933 * lp - 17390 * mp - 543 * sp) / 4096;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

struct metrics {
	double de_mean, de_p95, relmse;
};

/* Mean and 95th percentile of the per-pixel colour difference (CIEDE2000
 * for SDR, Sharma et al. 2005; Delta E ITP for HDR10, 720 x the ITP
 * distance, BT.2124), and relMSE of the display signal: the mean over
 * pixels and channels of (x - ref)^2 / (ref^2 + 0.01). */
static struct metrics compare(const double *sig, const double *ref, size_t n, int hdr)
{
	struct metrics m = {0, 0, 0};
	double *de = malloc(n * sizeof(double));
	for (size_t i = 0; i < n; i++) {
		double a[3], b[3];
		if (hdr) {
			pq_to_itp(sig + 3 * i, a);
			pq_to_itp(ref + 3 * i, b);
			de[i] = 720 * sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
					   (a[2] - b[2]) * (a[2] - b[2]));
		} else {
			srgb_to_lab(sig + 3 * i, a);
			srgb_to_lab(ref + 3 * i, b);
			de[i] = rd_spectral_ciede2000(a, b);
		}
		m.de_mean += de[i] / (double)n;
		for (int c = 0; c < 3; c++) {
			double d = sig[3 * i + c] - ref[3 * i + c], r = ref[3 * i + c];
			m.relmse += d * d / (r * r + 0.01) / (3.0 * (double)n);
		}
	}
	qsort(de, n, sizeof(double), cmp_double);
	m.de_p95 = de[(size_t)(0.95 * (double)(n - 1))];
	free(de);
	return m;
}

/* --- the report --- */

static const enum rd_color_space spaces[] = {RD_SPACE_REC709, RD_SPACE_ACESCG, RD_SPACE_REC2020};
#define NSPACES 3
static const enum rd_display displays[] = {RD_DISPLAY_SDR_SRGB, RD_DISPLAY_HDR10_1000};
#define NDISPLAYS 2

struct scene_result {
	struct metrics m[NSPACES][NDISPLAYS], floor[NDISPLAYS], rgb_floor[NDISPLAYS];
	double poor_de;
};

static int run_scene(const struct bench_scene *b, int side, int spp, struct scene_result *res)
{
	struct image ref, ref2, rgb[NSPACES], rgb2;
	size_t n = (size_t)side * (size_t)side;
	/* the spectral renders read the colours in acescg, which holds every
	 * colour of both scenes unclamped (Rec.709 lies inside AP1) */
	struct rd_scene *s = load(b, "acescg");
	if (!s || render_spectral(s, side, spp, 1, &ref) || render_spectral(s, side, spp, 2, &ref2))
		return -1;
	res->poor_de = ref.poor_de;
	printf("  %s: spectral %d spp: %.1f s CPU (two seeds)\n", b->name, spp, ref.cpu + ref2.cpu);
	rd_scene_destroy(s);
	for (int k = 0; k < NSPACES; k++) {
		s = load(b, rd_color_space_name(spaces[k]));
		if (!s || render_rgb(s, side, spp, 1, &rgb[k]))
			return -1;
		printf("  %s: rgb %s: %.1f s CPU\n", b->name, rd_color_space_name(spaces[k]), rgb[k].cpu);
		/* the RGB noise floor: acescg with a second seed */
		if (spaces[k] == RD_SPACE_ACESCG && render_rgb(s, side, spp, 2, &rgb2))
			return -1;
		rd_scene_destroy(s);
	}
	for (int d = 0; d < NDISPLAYS; d++) {
		int hdr = displays[d] != RD_DISPLAY_SDR_SRGB;
		double *sr = display(&ref, displays[d]), *sr2 = display(&ref2, displays[d]);
		res->floor[d] = compare(sr2, sr, n, hdr);
		double *g2 = display(&rgb2, displays[d]), *g1 = display(&rgb[1], displays[d]);
		res->rgb_floor[d] = compare(g2, g1, n, hdr);
		free(g1);
		free(g2);
		for (int k = 0; k < NSPACES; k++) {
			double *sg = display(&rgb[k], displays[d]);
			res->m[k][d] = compare(sg, sr, n, hdr);
			free(sg);
		}
		free(sr);
		free(sr2);
	}
	free(ref.rgb);
	free(ref2.rgb);
	free(rgb2.rgb);
	for (int k = 0; k < NSPACES; k++)
		free(rgb[k].rgb);
	return 0;
}

/* CPU seconds per sample (all threads), the minimum of `reps` renders. */
static double time_per_sample(const struct bench_scene *b, const char *space, int spectral,
			      int side, int spp, int reps)
{
	double best = INFINITY;
	struct rd_scene *s = load(b, space);
	for (int r = 0; r < reps && s; r++) {
		struct image im;
		if ((spectral ? render_spectral : render_rgb)(s, side, spp, 7 + (uint32_t)r, &im))
			break;
		best = fmin(best, im.cpu / ((double)side * side * spp));
		free(im.rgb);
	}
	rd_scene_destroy(s);
	return best;
}

int main(int argc, char **argv)
{
	const char *out = "tests/bench/ACCURACY.md";
	int quick = 0, side = 16, spp = 65536;
	for (int i = 1; i < argc; i++) {
		if (strcmp(argv[i], "--quick") == 0)
			quick = 1;
		else
			out = argv[i];
	}
	if (quick) {
		side = 16;
		spp = 256;
	}
	if (getenv("RD_SPECTRAL_SPP"))
		spp = atoi(getenv("RD_SPECTRAL_SPP"));
	if (getenv("RD_SPECTRAL_SIZE"))
		side = atoi(getenv("RD_SPECTRAL_SIZE"));
	if (spp < 1 || side < 4) {
		fprintf(stderr, "bench_spectral: bad RD_SPECTRAL_SPP / RD_SPECTRAL_SIZE\n");
		return 1;
	}
	int nsc = (int)(sizeof(scenes) / sizeof(scenes[0]));
	struct scene_result res[2];
	double t_rgb[2], t_spec[2];

	setvbuf(stdout, NULL, _IOLBF, 0);
	printf("bench_spectral: %dx%d, %d spp, %d threads\n", side, side, spp, THREADS);
	for (int i = 0; i < nsc; i++)
		if (run_scene(&scenes[i], side, spp, &res[i]))
			return 1;
	for (int i = 0; i < nsc; i++) {
		t_rgb[i] = time_per_sample(&scenes[i], "acescg", 0, 64, quick ? 16 : 256, 3);
		t_spec[i] = time_per_sample(&scenes[i], "acescg", 1, 64, quick ? 16 : 256, 3);
	}

	emit("%s\n\n", HEADING);
	emit("Generated by `tests/bench/bench_spectral` (`make accuracy` or `make bench`; or `make BUILD=build "
	     "build/tests/bench/bench_spectral && build/tests/bench/bench_spectral`). "
	     "Issue 7, \"A spectral reference\".\n\n");
	emit("**Reference.** `server/render/spectral.c`: a path tracer with the RGB integrator's "
	     "estimator (next-event estimation with MIS, power heuristic; Russian roulette from 3 "
	     "bounces; 8 bounces) carrying 4 wavelengths a path by hero-wavelength sampling "
	     "(Wilkie et al. 2014: one uniform in 360-830 nm, three rotated by a quarter of the "
	     "range; equal weights, no spectral MIS, since no BSDF here is dispersive). Albedos are "
	     "uplifted to reflectance spectra with the sigmoid-polynomial model of Jakob & Hanika "
	     "2019, fitted per colour by damped Gauss-Newton in CIELAB against D65; light colours "
	     "are a fitted chromaticity times the CIE D65 spectrum (CIE 15 Table T.1) scaled to the "
	     "light's luminance, so RGB white is exactly D65. The CIE 1931 2-degree observer is the "
	     "Wyman, Sloan & Shirley 2013 multi-lobe fit; its D65 white (x 0.3126, y 0.3292) is "
	     "mapped onto the nominal one by a Bradford step. The result, D65-referred XYZ, is "
	     "converted to the rendering space (Bradford to the ACES white for acescg), so it goes "
	     "through the same ACES display transforms as the RGB renders. The uplift is one "
	     "plausible spectrum per colour, not the only one (metamerism): the table measures the "
	     "error of RGB rendering against this particular spectral truth.\n\n");
	emit("**Setup.** %dx%d pixels, %d samples a pixel for every render (RGB: the wavefront "
	     "integrator, Sobol samples); the spectral renders read the scene in acescg (every "
	     "colour of both scenes is inside AP1, so none is clamped); each RGB render reads the "
	     "same scene file in its rendering space, where colours outside the space are clamped "
	     "to 0 as `rendering_space` does. Display transforms: `sdr-srgb` (ACES 1.0.3 RRT + sRGB "
	     "100-nit ODT) and `hdr10-1000` (ACES 1.1 RRTODT Rec.2020 1000 nit PQ), exposure +%.1f "
	     "stops. ΔE: CIEDE2000 (Sharma, Wu & Dalal 2005) of the displayed sRGB colours "
	     "(white Y = 1, D65) for SDR; ΔE ITP (ITU-R BT.2124, 720 x the ICtCp distance of "
	     "BT.2100, in cd/m²) for HDR10. relMSE: the mean over pixels and channels of "
	     "(x − ref)² / (ref² + 0.01) of the display signal (code values 0..1). Noise floor: the "
	     "same numbers between two spectral renders with different seeds (it holds twice the "
	     "spectral noise, more than an RGB-vs-spectral comparison carries).\n\n",
	     side, side, spp, EXPOSURE_STOPS);

	for (int i = 0; i < nsc; i++) {
		struct scene_result *r = &res[i];
		emit("### %s\n\n%s. Uplift: worst residual of the scene's colours %.2g CIEDE2000.\n\n", scenes[i].name,
		     scenes[i].what, r->poor_de);
		emit("| rendering space | sdr-srgb ΔE00 mean | p95 | relMSE | hdr10-1000 ΔE ITP mean | "
		     "p95 | relMSE |\n|---|---|---|---|---|---|---|\n");
		int best = 0;
		for (int k = 0; k < NSPACES; k++) {
			emit("| %s | %.3f | %.3f | %.2e | %.3f | %.3f | %.2e |\n",
			     rd_color_space_name(spaces[k]), r->m[k][0].de_mean, r->m[k][0].de_p95,
			     r->m[k][0].relmse, r->m[k][1].de_mean, r->m[k][1].de_p95, r->m[k][1].relmse);
			if (r->m[k][0].de_mean < r->m[best][0].de_mean)
				best = k;
		}
		emit("| *noise floor* (spectral vs spectral) | %.3f | %.3f | %.2e | %.3f | %.3f | %.2e "
		     "|\n",
		     r->floor[0].de_mean, r->floor[0].de_p95, r->floor[0].relmse, r->floor[1].de_mean,
		     r->floor[1].de_p95, r->floor[1].relmse);
		emit("| *RGB noise floor* (acescg vs acescg) | %.3f | %.3f | %.2e | %.3f | %.3f | %.2e "
		     "|\n\n",
		     r->rgb_floor[0].de_mean, r->rgb_floor[0].de_p95, r->rgb_floor[0].relmse,
		     r->rgb_floor[1].de_mean, r->rgb_floor[1].de_p95, r->rgb_floor[1].relmse);
		int hbest = 0;
		for (int k = 0; k < NSPACES; k++)
			if (r->m[k][1].de_mean < r->m[hbest][1].de_mean)
				hbest = k;
		emit("Closest to the spectral result: **%s** (SDR mean ΔE00 %.3f), %s on HDR10 (mean "
		     "ΔE ITP %.3f).\n\n",
		     rd_color_space_name(spaces[best]), r->m[best][0].de_mean,
		     rd_color_space_name(spaces[hbest]), r->m[hbest][1].de_mean);
	}
	emit("### Cost\n\nCPU time per sample (all %d threads together; process CPU time, the minimum "
	     "of 3 renders of 64x64 at %d spp each, acescg, ticks only (no BVH build), on a "
	     "shared 2-core machine):\n\n",
	     THREADS, quick ? 16 : 256);
	emit("| scene | RGB integrator | spectral | ratio | time to equal noise (sdr-srgb relMSE) |\n"
	     "|---|---|---|---|---|\n");
	for (int i = 0; i < nsc; i++)
		emit("| %s | %.2f µs | %.2f µs | %.2fx | %.1fx |\n", scenes[i].name, 1e6 * t_rgb[i],
		     1e6 * t_spec[i], t_spec[i] / t_rgb[i],
		     t_spec[i] * res[i].floor[0].relmse / (t_rgb[i] * res[i].rgb_floor[0].relmse));
	emit("\nTime to equal noise: the cost ratio times the ratio of the two noise floors (each "
	     "is twice its renderer's error variance at equal samples; the RGB side uses Sobol "
	     "samples, the spectral one independent PCG32 streams with stratified wavelengths, so "
	     "this includes the sampler's advantage).\n");
	emit("\nThe spectral renderer traces the same rays (8-wide packets, the same Embree "
	     "scene) but shades one path at a time per tile slot with 4 wavelengths, evaluates "
	     "the BSDF twice per wavelength set and the observer per path, and has no Lambert fast "
	     "path; its colour noise per sample is also higher (4 wavelengths instead of a full "
	     "spectrum in 3 channels), so equal noise takes more samples than the ratio alone "
	     "says.\n");

	if (rt_bench_write_section(out, HEADING, section, section_len)) {
		fprintf(stderr, "bench_spectral: cannot write %s\n", out);
		return 1;
	}
	printf("bench_spectral: wrote %s\n", out);
	return 0;
}
