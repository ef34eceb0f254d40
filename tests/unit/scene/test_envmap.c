/* Environment maps (scene/envmap.c): the lat-long convention, chi-square
 * tests of the sampler against eval's pdf (over the sphere; the 1k HDRIs
 * also over texel blocks; Bonferroni over the N_CHISQ tests of this file:
 * each rejects at 1e-3 / N_CHISQ, so a correct sampler fails the file with
 * probability at most 1e-3), irradiance, the variance gain on a real HDRI,
 * bad input and the "environment" key of JSON scenes. */
#include "../test.h"

#include <float.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "core/colorspace.h"
#include "core/mem.h"
#include "encode/encode.h"
#include "core/rng.h"
#include "lib_chisq.h"
#include "scene/envmap.h"
#include "scene/exr_read.h"
#include "scene/scene.h"
#include "scene/scene_int.h"

#define PI_D 3.14159265358979323846
#define N_CHISQ 9
#define N_CHI_SAMPLES 400000

#define VENICE "../shared/scenes/env-venice-sunset/venice_sunset_1k.hdr"
#define POTSDAM "../shared/scenes/env-potsdamer-platz/potsdamer_platz_1k.hdr"

static int n_chisq_run; /* the tests counted in N_CHISQ that ran */

/* --- helpers --- */

/* A synthetic RGBA float texture filled by kind: 0 uniform (value a),
 * 1 one texel (ci, cj) of value a and black elsewhere, 2 a gradient. */
static struct rd_texture make_tex(int w, int h, int kind, float a, int ci, int cj)
{
	struct rd_texture t;
	memset(&t, 0, sizeof(t));
	t.width = w;
	t.height = h;
	t.rgbaf = calloc((size_t)w * (size_t)h * 4, sizeof(float));
	for (int j = 0; j < h; j++)
		for (int i = 0; i < w; i++) {
			float *px = t.rgbaf + 4 * ((size_t)j * (size_t)w + (size_t)i);
			float u = (i + 0.5f) / (float)w, v = (j + 0.5f) / (float)h;
			if (kind == 0)
				px[0] = px[1] = px[2] = a;
			else if (kind == 1)
				px[0] = px[1] = px[2] = (i == ci && j == cj) ? a : 0;
			else {
				px[0] = 0.1f + 5 * u * u;
				px[1] = 0.2f + 3 * v + u;
				px[2] = 0.05f + (1 - v) * (1 - v) * 8;
			}
			px[3] = 1;
		}
	return t;
}

static int build(struct rd_envmap *e, const struct rd_texture *t, float scale, float rot)
{
	struct rd_error err = {RD_OK, ""};
	if (rd_envmap_build(e, t, scale, rot, &err) != RD_OK) {
		printf("  build failed: %s\n", err.msg);
		return 0;
	}
	return 1;
}

/* The documented convention, written out here independently: the unit
 * direction of image coordinates (u, v) for a map rotated by rot. */
static rd_vec3 dir_of_uv(double u, double v, double rot)
{
	double theta = v * PI_D, phi = 2 * PI_D * u - rot;
	return rd_v3((float)(sin(theta) * cos(phi)), (float)cos(theta),
		     (float)(sin(theta) * sin(phi)));
}

static const float *texel(const struct rd_envmap *e, int i, int j)
{
	return e->rgb + 3 * ((size_t)j * (size_t)e->width + (size_t)i);
}

static double lum(rd_vec3 c)
{
	return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
}

/* Loads an HDR file as a scene texture (the scene loader's path) */
static struct rd_scene_builder venice_b, potsdam_b;
static const struct rd_texture *venice_t, *potsdam_t;

static const struct rd_texture *load_hdr(const char *path, struct rd_scene_builder *b)
{
	struct rd_error err;
	uint32_t idx = 0;
	if (rd_scene_builder_init(b, &err) ||
	    rd_scene__load_texture(b, path, 0, 1.0f, &idx, &err) || !idx) {
		printf("  cannot load %s: %s\n", path,
		       b->scene && b->scene->nwarnings ? b->scene->warnings[0] : err.msg);
		return NULL;
	}
	return &b->scene->textures[idx - 1];
}

/* --- chi-square --- */

struct chi_ctx {
	const struct rd_envmap *e;
	int mutant; /* 1: sample uniformly in theta inside the texel (wrong) */
};

static rd_vec3 chi_sample(void *c_, float u1, float u2, float *pdf_out, int *valid)
{
	struct chi_ctx *c = c_;
	rd_vec3 d;
	float pdf;
	rd_envmap_sample(c->e, u1, u2, &d, &pdf);
	if (!(pdf > 0)) {
		*valid = 0;
		return d;
	}
	if (c->mutant) {
		/* same texel, but v linear in theta: the pdf per sr is then no
		 * longer constant over the texel */
		double theta = atan2(hypot(d.x, d.z), d.y);
		int h = c->e->height;
		int row = (int)(theta / PI_D * h);
		double t0 = PI_D * row / h, t1 = PI_D * (row + 1) / h;
		double c0 = cos(t0), c1 = cos(t1);
		double s = (c0 - cos(theta)) / (c0 - c1); /* uniform in [0, 1] */
		double th = t0 + s * (t1 - t0);
		double phi = atan2(d.z, d.x);
		d = rd_v3((float)(sin(th) * cos(phi)), (float)cos(th), (float)(sin(th) * sin(phi)));
		return d;
	}
	*pdf_out = pdf;
	return d;
}

static double chi_pdf(void *c_, rd_vec3 d)
{
	struct chi_ctx *c = c_;
	float pdf;
	rd_envmap_eval(c->e, d, &pdf);
	return pdf;
}

/* A test counted in N_CHISQ: passes at the per-test alpha, the sampler's
 * pdfs equal eval's, and the pdf integrates to 1 over the sphere */
static void chisq(const char *what, const struct rd_envmap *e, rd_vec3 axis, unsigned seed)
{
	struct chi_ctx c = {e, 0};
	struct rd_chisq_opts o = {0};
	struct rd_chisq_result res;
	char report[512];
	double p;

	o.axis = axis;
	p = rd_chisq_sphere(N_CHI_SAMPLES, chi_sample, chi_pdf, &c, seed, &o, &res, report,
			    sizeof(report));
	printf("  chi2 %s: %s\n", what, report);
	CHECK(p >= rd_chisq_alpha(N_CHISQ));
	CHECK(res.n_pdf_mismatch == 0);
	CHECK(res.n_valid == N_CHI_SAMPLES);
	CHECK_NEAR(res.pdf_integral, 1.0, 1e-3);
	n_chisq_run++;
}

/* --- tests --- */

/* The texel eval returns for a direction is the one the convention names,
 * including rotation; the left edge faces +X, a quarter in +Z. */
static void convention_matches_the_header(void)
{
	struct rd_texture t = make_tex(64, 32, 2, 0, 0, 0);
	struct rd_envmap e;
	struct rd_pcg32 rng;
	const double rots[3] = {0, 0.7, -2.5};
	rd_pcg32_seed(&rng, 11, 1);
	for (int r = 0; r < 3; r++) {
		if (!build(&e, &t, 1, (float)rots[r]))
			break;
		int bad = 0;
		for (int k = 0; k < 2000; k++) {
			int i = (int)(rd_pcg32_unit(&rng) * 64), j = (int)(rd_pcg32_unit(&rng) * 32);
			double u = (i + 0.05 + 0.9 * rd_pcg32_unit(&rng)) / 64;
			double v = (j + 0.05 + 0.9 * rd_pcg32_unit(&rng)) / 32;
			rd_vec3 c = rd_envmap_eval(&e, dir_of_uv(u, v, rots[r]), NULL);
			const float *px = texel(&e, i, j);
			bad += c.x != px[0] || c.y != px[1] || c.z != px[2];
		}
		CHECK(bad == 0);
		rd_envmap_release(&e);
	}
	/* rotation 0: +X is column 0, +Z column w/4, -X w/2, -Z 3w/4; just
	 * above the horizon is row h/2 - 1 */
	if (build(&e, &t, 1, 0)) {
		const rd_vec3 d[4] = {{1, 0.01f, 0.001f}, {-0.001f, 0.01f, 1}, {-1, 0.01f, -0.001f},
				      {0.001f, 0.01f, -1}};
		for (int k = 0; k < 4; k++) {
			rd_vec3 c = rd_envmap_eval(&e, d[k], NULL);
			CHECK(c.x == texel(&e, 16 * k, 15)[0] && c.y == texel(&e, 16 * k, 15)[1]);
		}
		/* the zenith is row 0, the nadir the last row */
		CHECK(rd_envmap_eval(&e, rd_v3(0.001f, 1, 0), NULL).y == texel(&e, 0, 0)[1]);
		CHECK(rd_envmap_eval(&e, rd_v3(0.001f, -1, 0), NULL).y == texel(&e, 0, 31)[1]);
		rd_envmap_release(&e);
	}
	free(t.rgbaf);
}

/* Chi-square on synthetic maps: uniform, one bright texel, a gradient, a
 * single column (1 x N) and a single row (N x 1) */
static void chisq_synthetic(void)
{
	struct rd_envmap e;
	struct {
		const char *name;
		int w, h, kind, ci, cj;
		rd_vec3 axis;
	} cases[] = {
	    {"uniform 8x4", 8, 4, 0, 0, 0, {0, 1, 0}},
	    {"one texel 16x8 at (5, 2)", 16, 8, 1, 5, 2, {0, 0, 1}},
	    {"gradient 16x8", 16, 8, 2, 0, 0, {0, 0, 1}},
	    {"gradient 1x12", 1, 12, 2, 0, 0, {0, 0, 1}},
	    {"gradient 12x1", 12, 1, 2, 0, 0, {1, 0, 0}},
	};
	for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
		struct rd_texture t = make_tex(cases[k].w, cases[k].h, cases[k].kind, 3.0f,
					       cases[k].ci, cases[k].cj);
		if (build(&e, &t, 1, k == 2 ? 1.0f : 0.0f))
			chisq(cases[k].name, &e, cases[k].axis, 100 + (unsigned)k);
		rd_envmap_release(&e);
		free(t.rgbaf);
	}
}

/* A box-filtered copy of a texture, w x h (its sides must divide) */
static struct rd_texture downsample(const struct rd_texture *src, int w, int h)
{
	struct rd_texture t = make_tex(w, h, 0, 0, 0, 0);
	int fx = src->width / w, fy = src->height / h;
	for (int y = 0; y < src->height; y++)
		for (int x = 0; x < src->width; x++)
			for (int c = 0; c < 3; c++)
				t.rgbaf[4 * ((size_t)(y / fy) * (size_t)w + (size_t)(x / fx)) + (size_t)c] +=
				    src->rgbaf[4 * ((size_t)y * (size_t)src->width + (size_t)x) + (size_t)c] /
				    (float)(fx * fy);
	return t;
}

/* Chi-square at full resolution in the texel domain, counted in N_CHISQ:
 * samples binned by the texel the convention (inverted here) puts them in,
 * 64 x 32 blocks of texels, against eval's pdf at each texel's centre times
 * the texel's solid angle (rd_chisq_sphere's cell integration is too slow
 * for 512k texels: every texel edge is a jump it refines) */
static void chisq_texels(const char *what, const struct rd_envmap *e, double rot, unsigned seed)
{
	enum { BW = 64, BH = 32, N = 2000000 };
	static double expected[BW * BH];
	static long observed[BW * BH];
	int w = e->width, h = e->height;
	double total = 0, chi2;
	int dof;

	memset(expected, 0, sizeof(expected));
	memset(observed, 0, sizeof(observed));
	for (int j = 0; j < h; j++) {
		double domega = 2 * PI_D / w * (cos(PI_D * j / h) - cos(PI_D * (j + 1) / h));
		for (int i = 0; i < w; i++) {
			float pdf;
			rd_envmap_eval(e, dir_of_uv((i + 0.5) / w, (j + 0.5) / h, rot), &pdf);
			expected[(j * BH / h) * BW + i * BW / w] += pdf * domega;
			total += pdf * domega;
		}
	}
	struct rd_pcg32 rng;
	long bad = 0;
	rd_pcg32_seed(&rng, seed, 13);
	for (int k = 0; k < N; k++) {
		rd_vec3 d;
		float pdf;
		rd_envmap_sample(e, rd_pcg32_unit(&rng), rd_pcg32_unit(&rng), &d, &pdf);
		if (!(pdf > 0) || !rd_v3_finite(d)) {
			bad++;
			continue;
		}
		double theta = atan2(hypot(d.x, d.z), d.y), phi = atan2(d.z, d.x) + rot;
		phi -= 2 * PI_D * floor(phi / (2 * PI_D));
		int i = (int)(phi / (2 * PI_D) * w), j = (int)(theta / PI_D * h);
		i = i < 0 ? 0 : i >= w ? w - 1 : i;
		j = j < 0 ? 0 : j >= h ? h - 1 : j;
		observed[(j * BH / h) * BW + i * BW / w]++;
	}
	for (int c = 0; c < BW * BH; c++)
		expected[c] *= N;
	double p = rd_chisq_pooled(expected, observed, BW * BH, RD_CHISQ_MIN_EXPECTED, &chi2, &dof);
	printf("  chi2 %s (texel blocks): p %.4g, chi2 %.1f, dof %d; pdf integral %.7f, "
	       "%ld invalid\n",
	       what, p, chi2, dof, total, bad);
	CHECK(p >= rd_chisq_alpha(N_CHISQ));
	CHECK(bad == 0);
	CHECK_NEAR(total, 1.0, 1e-5);
	n_chisq_run++;
}

/* Chi-square on the two shared HDRIs: over the sphere (rd_chisq_sphere)
 * on 16 x 8 box-filtered copies, and at full resolution over texel
 * blocks; venice rotated */
static void chisq_hdri(void)
{
	const struct rd_texture *maps[2] = {venice_t, potsdam_t};
	const char *names[2] = {"venice_sunset", "potsdamer_platz"};
	struct rd_envmap e;
	char what[96];
	for (int m = 0; m < 2; m++) {
		float rot = m == 0 ? 2.0f : 0.0f;
		if (!maps[m]) {
			CHECK(0);
			continue;
		}
		struct rd_texture t = downsample(maps[m], 16, 8);
		snprintf(what, sizeof(what), "%s 16x8 box-filtered, rotation %g rad", names[m], rot);
		if (build(&e, &t, 1, rot))
			chisq(what, &e, m == 0 ? rd_v3(0, 1, 0) : rd_v3(0.3f, 0.2f, 1), 200 + (unsigned)m);
		rd_envmap_release(&e);
		free(t.rgbaf);
		snprintf(what, sizeof(what), "%s 1k, rotation %g rad", names[m], rot);
		if (build(&e, maps[m], 1, rot))
			chisq_texels(what, &e, rot, 210 + (unsigned)m);
		rd_envmap_release(&e);
	}
}

/* A sampler whose pdf is wrong inside each texel (uniform in theta instead
 * of cos theta) is rejected: the chi-square test can fail. */
static void chisq_rejects_a_wrong_sampler(void)
{
	struct rd_texture t = make_tex(4, 2, 0, 1.0f, 0, 0);
	struct rd_envmap e;
	if (build(&e, &t, 1, 0)) {
		struct chi_ctx c = {&e, 1};
		char report[512];
		double p = rd_chisq_sphere(N_CHI_SAMPLES, chi_sample, chi_pdf, &c, 7, NULL, NULL,
					   report, sizeof(report));
		printf("  chi2 mutant: %s\n", report);
		CHECK(p < rd_chisq_alpha(N_CHISQ));
	}
	rd_envmap_release(&e);
	free(t.rgbaf);
}

/* The pdf over the sphere is 1: a midpoint rule on a (cos theta, phi)
 * grid that does not line up with the texels, and uniform Monte Carlo */
static void pdf_integrates_to_one(void)
{
	struct rd_texture t = make_tex(37, 23, 2, 0, 0, 0);
	struct rd_envmap e;
	if (!build(&e, &t, 1, 0.3f)) {
		free(t.rgbaf);
		return;
	}
	const int nc = 1500, np = 3000;
	double sum = 0;
	for (int a = 0; a < nc; a++) {
		double c = 1 - 2 * (a + 0.5) / nc, s = sqrt(1 - c * c);
		for (int b = 0; b < np; b++) {
			double phi = 2 * PI_D * (b + 0.5) / np;
			float pdf;
			rd_envmap_eval(&e, rd_v3((float)(s * cos(phi)), (float)c, (float)(s * sin(phi))),
				       &pdf);
			sum += pdf;
		}
	}
	sum *= 4 * PI_D / ((double)nc * np);
	printf("  gradient 37x23: integral of pdf %.6f (grid)\n", sum);
	CHECK_NEAR(sum, 1.0, 2e-3);
	rd_envmap_release(&e);
	free(t.rgbaf);

	/* the HDRIs, uniform Monte Carlo within 4 standard errors */
	const struct rd_texture *maps[2] = {venice_t, potsdam_t};
	for (int m = 0; m < 2; m++) {
		struct rd_pcg32 rng;
		double s1 = 0, s2 = 0;
		const int n = 400000;
		if (!maps[m] || !build(&e, maps[m], 1, 0)) {
			CHECK(0);
			continue;
		}
		rd_pcg32_seed(&rng, 300 + (unsigned)m, 3);
		for (int k = 0; k < n; k++) {
			double c = 1 - 2 * (double)rd_pcg32_unit(&rng), s = sqrt(fmax(0, 1 - c * c));
			double phi = 2 * PI_D * rd_pcg32_unit(&rng);
			float pdf;
			rd_envmap_eval(&e, rd_v3((float)(s * cos(phi)), (float)c, (float)(s * sin(phi))),
				       &pdf);
			double f = 4 * PI_D * pdf;
			s1 += f;
			s2 += f * f;
		}
		double mean = s1 / n, se = sqrt((s2 / n - mean * mean) / (n - 1));
		printf("  %s: integral of pdf %.5f +- %.5f (uniform MC)\n", m ? "potsdamer" : "venice",
		       mean, se);
		CHECK(fabs(mean - 1) <= 4 * se);
		rd_envmap_release(&e);
	}
}

/* eval(sample(u)) gives the sampled radiance and pdf exactly, on the
 * synthetic maps and the HDRIs; directions are unit and finite */
static void eval_of_sample_agrees(void)
{
	const struct rd_texture *maps[2] = {venice_t, potsdam_t};
	struct rd_texture syn[3] = {make_tex(1, 1, 0, 2, 0, 0), make_tex(1, 300, 2, 0, 0, 0),
				    make_tex(300, 1, 2, 0, 0, 0)};
	for (int m = 0; m < 5; m++) {
		struct rd_envmap e;
		struct rd_pcg32 rng;
		long bad_rad = 0, bad_pdf = 0, bad_dir = 0;
		const struct rd_texture *t = m < 2 ? maps[m] : &syn[m - 2];
		if (!t || !build(&e, t, 1, m == 0 ? 4.0f : 0.0f)) {
			CHECK(0);
			continue;
		}
		rd_pcg32_seed(&rng, 400 + (unsigned)m, 5);
		for (int k = 0; k < 1000000; k++) {
			rd_vec3 d;
			float ps, pe;
			rd_vec3 ls = rd_envmap_sample(&e, rd_pcg32_unit(&rng), rd_pcg32_unit(&rng), &d, &ps);
			rd_vec3 le = rd_envmap_eval(&e, d, &pe);
			bad_rad += ls.x != le.x || ls.y != le.y || ls.z != le.z;
			bad_pdf += !(ps > 0) || ps != pe || !isfinite(ps);
			bad_dir += !rd_v3_finite(d) || fabsf(rd_v3_len(d) - 1) > 1e-6f;
		}
		if (bad_rad || bad_pdf || bad_dir)
			printf("  map %d: %ld radiance, %ld pdf, %ld direction mismatches\n", m, bad_rad,
			       bad_pdf, bad_dir);
		CHECK(bad_rad == 0 && bad_pdf == 0 && bad_dir == 0);
		rd_envmap_release(&e);
	}
	for (int k = 0; k < 3; k++)
		free(syn[k].rgbaf);
}

/* A uniform map of radiance L gives the irradiance pi L on any plane
 * (importance sampling, within 4 standard errors); its power is pi L and
 * its pdf 1 / (4 pi) everywhere, poles included */
static void uniform_map_irradiance(void)
{
	const rd_vec3 normals[5] = {{0, 1, 0}, {0, -1, 0}, {1, 0, 0}, {0.3f, -0.5f, 0.8f},
				    {-0.6f, 0.2f, -0.1f}};
	const int sizes[3][2] = {{1, 1}, {8, 4}, {5, 40}};
	const float L = 2.5f;
	for (int z = 0; z < 3; z++) {
		struct rd_texture t = make_tex(sizes[z][0], sizes[z][1], 0, L, 0, 0);
		struct rd_envmap e;
		if (!build(&e, &t, 1, 0.4f)) {
			free(t.rgbaf);
			continue;
		}
		CHECK_NEAR(rd_envmap_power(&e), PI_D * L, 1e-5 * PI_D * L);
		float pdf;
		rd_envmap_eval(&e, rd_v3(0, 1, 0), &pdf);
		CHECK_NEAR(pdf, 1 / (4 * PI_D), 1e-6);
		rd_envmap_eval(&e, rd_v3(0, -1, 0), &pdf);
		CHECK_NEAR(pdf, 1 / (4 * PI_D), 1e-6);
		for (int k = 0; k < 5; k++) {
			rd_vec3 n = rd_v3_norm(normals[k]);
			struct rd_pcg32 rng;
			double s1 = 0, s2 = 0;
			const int N = 200000;
			rd_pcg32_seed(&rng, 500 + (unsigned)(10 * z + k), 7);
			for (int i = 0; i < N; i++) {
				rd_vec3 d;
				rd_vec3 c = rd_envmap_sample(&e, rd_pcg32_unit(&rng), rd_pcg32_unit(&rng), &d,
							     &pdf);
				double f = pdf > 0 ? c.y * fmax(0, rd_v3_dot(n, d)) / pdf : 0;
				s1 += f;
				s2 += f * f;
			}
			double mean = s1 / N, se = sqrt((s2 / N - mean * mean) / (N - 1));
			if (!(fabs(mean - PI_D * L) <= 4 * se))
				printf("  %dx%d normal %d: E %.5f +- %.5f, want %.5f\n", sizes[z][0],
				       sizes[z][1], k, mean, se, PI_D * L);
			CHECK(fabs(mean - PI_D * L) <= 4 * se);
		}
		rd_envmap_release(&e);
		free(t.rgbaf);
	}
}

/* Irradiance on venice_sunset: importance sampling agrees with uniform
 * sphere sampling and with a quadrature over the texels, and has a much
 * smaller variance per sample where the sun shines on the plane. The
 * variances per sample are measured and also computed exactly (the same
 * quadrature: integral of f^2 / pdf, and 4 pi times that of f^2, less E^2);
 * the gain asserted is the exact one, for a plane facing the sun. */
static void importance_sampling_reduces_variance(void)
{
	struct rd_envmap e;
	if (!venice_t || !build(&e, venice_t, 1, 0)) {
		CHECK(0);
		return;
	}
	int w = e.width, h = e.height;

	/* the sun: the brightest texel */
	int bi = 0, bj = 0;
	double best = -1;
	for (int j = 0; j < h; j++)
		for (int i = 0; i < w; i++) {
			const float *px = texel(&e, i, j);
			double y = 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2];
			if (y > best) {
				best = y, bi = i, bj = j;
			}
		}
	rd_vec3 sun = dir_of_uv((bi + 0.5) / w, (bj + 0.5) / h, 0);
	rd_vec3 toward_sun = rd_v3_norm(rd_v3(sun.x, 0, sun.z));
	struct {
		const char *name;
		rd_vec3 n;
		int assert_gain;
	} planes[3] = {{"up (+Y)", {0, 1, 0}, 0},
		       {"vertical, facing the sun", toward_sun, 1},
		       {"vertical, back to the sun", rd_v3_neg(toward_sun), 0}};

	for (int k = 0; k < 3; k++) {
		rd_vec3 n = planes[k].n;
		/* reference: each texel's luminance times the integral of the
		 * clamped cosine over it (8 x 8 midpoint rule in cos theta, phi) */
		double ref = 0, f2p = 0, f2 = 0;
		for (int j = 0; j < h; j++) {
			double c0 = cos(PI_D * j / h), c1 = cos(PI_D * (j + 1) / h);
			for (int i = 0; i < w; i++) {
				const float *px = texel(&e, i, j);
				double y = 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2], acc = 0, acc2 = 0;
				if (!(y > 0))
					continue;
				for (int a = 0; a < 8; a++) {
					double c = c0 + (c1 - c0) * (a + 0.5) / 8, s = sqrt(fmax(0, 1 - c * c));
					for (int b = 0; b < 8; b++) {
						double phi = 2 * PI_D * (i + (b + 0.5) / 8) / w;
						double cs = fmax(0, n.x * s * cos(phi) + n.y * c + n.z * s * sin(phi));
						acc += cs;
						acc2 += cs * cs;
					}
				}
				double domega = (c0 - c1) * 2 * PI_D / w;
				float pdf;
				rd_envmap_eval(&e, dir_of_uv((i + 0.5) / w, (j + 0.5) / h, 0), &pdf);
				ref += y * acc / 64 * domega;
				f2 += y * y * acc2 / 64 * domega;
				if (pdf > 0)
					f2p += y * y / pdf * acc2 / 64 * domega;
			}
		}

		struct rd_pcg32 rng;
		const int N = 400000;
		double is1 = 0, is2 = 0, un1 = 0, un2 = 0;
		rd_pcg32_seed(&rng, 600 + (unsigned)k, 9);
		for (int i = 0; i < N; i++) {
			rd_vec3 d;
			float pdf;
			rd_vec3 c = rd_envmap_sample(&e, rd_pcg32_unit(&rng), rd_pcg32_unit(&rng), &d, &pdf);
			double f = pdf > 0 ? lum(c) * fmax(0, rd_v3_dot(n, d)) / pdf : 0;
			is1 += f;
			is2 += f * f;
			double z = 1 - 2 * (double)rd_pcg32_unit(&rng), s = sqrt(fmax(0, 1 - z * z));
			double phi = 2 * PI_D * rd_pcg32_unit(&rng);
			rd_vec3 du = rd_v3((float)(s * cos(phi)), (float)z, (float)(s * sin(phi)));
			f = lum(rd_envmap_eval(&e, du, NULL)) * fmax(0, rd_v3_dot(n, du)) * 4 * PI_D;
			un1 += f;
			un2 += f * f;
		}
		double mi = is1 / N, vi = (is2 / N - mi * mi) * N / (N - 1);
		double mu = un1 / N, vu = (un2 / N - mu * mu) * N / (N - 1);
		double sei = sqrt(vi / N), seu = sqrt(vu / N);
		double xi = f2p - ref * ref, xu = 4 * PI_D * f2 - ref * ref;
		printf("  venice %s: E %.4f lux (texel quadrature), importance %.4f +- %.4f, "
		       "uniform %.4f +- %.4f; variance per sample %.4g vs %.4g measured: %.1fx "
		       "less; exact %.4g vs %.4g: %.1fx less\n",
		       planes[k].name, ref, mi, sei, mu, seu, vi, vu, vu / vi, xi, xu, xu / xi);
		CHECK(fabs(mi - ref) <= 4 * sei + 1e-4 * ref);
		CHECK(fabs(mu - ref) <= 4 * seu + 1e-4 * ref);
		CHECK(xi > 0 && xu > 0);
		if (planes[k].assert_gain) {
			CHECK(xu / xi > 10);
			CHECK(vu / vi > 10);
		}
	}
	rd_envmap_release(&e);
}

/* The sun of venice_sunset sits a little above the horizon, and the sky
 * (top rows) is brighter than the ground (bottom rows): not upside down */
static void venice_sun_near_the_horizon(void)
{
	struct rd_envmap e;
	if (!venice_t || !build(&e, venice_t, 1, 0)) {
		CHECK(0);
		return;
	}
	int bi = 0, bj = 0;
	double best = -1, top = 0, bottom = 0;
	for (int j = 0; j < e.height; j++)
		for (int i = 0; i < e.width; i++) {
			const float *px = texel(&e, i, j);
			double y = 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2];
			if (y > best)
				best = y, bi = i, bj = j;
			if (j < e.height / 4)
				top += y;
			if (j >= e.height * 3 / 4)
				bottom += y;
		}
	double elev = 90 - 180.0 * (bj + 0.5) / e.height;
	printf("  venice sun: texel (%d, %d), luminance %.0f nits, elevation %.1f deg, "
	       "u = %.3f; sky/ground mean %.2f / %.2f\n",
	       bi, bj, best, elev, (bi + 0.5) / e.width, top / (e.width * e.height / 4),
	       bottom / (e.width * e.height / 4));
	CHECK(elev > 0 && elev < 15);
	CHECK(best > 1000);
	CHECK(top > bottom);
	/* the sampler finds it: most of the light is the sun's disc */
	float pdf;
	rd_vec3 c = rd_envmap_eval(&e, dir_of_uv((bi + 0.5) / e.width, (bj + 0.5) / e.height, 0), &pdf);
	CHECK_NEAR(lum(c), best, 1e-3 * best);
	CHECK_NEAR(pdf, best / e.integral, 1e-3 * pdf);
	rd_envmap_release(&e);
}

/* A rotation of 90 degrees turns the brightest direction by 90 degrees
 * about +Y, by the right-hand rule */
static void rotation_turns_the_brightest_direction(void)
{
	struct rd_texture t = make_tex(32, 16, 1, 50.0f, 3, 6);
	struct rd_envmap e0, e1;
	if (!build(&e0, &t, 1, 0) || !build(&e1, &t, 1, (float)(PI_D / 2))) {
		free(t.rgbaf);
		return;
	}
	/* the mean sampled direction: all samples fall in the bright texel */
	rd_vec3 m[2] = {{0, 0, 0}, {0, 0, 0}};
	struct rd_pcg32 rng;
	rd_pcg32_seed(&rng, 700, 11);
	for (int k = 0; k < 20000; k++) {
		float u1 = rd_pcg32_unit(&rng), u2 = rd_pcg32_unit(&rng), pdf;
		rd_vec3 d;
		rd_envmap_sample(&e0, u1, u2, &d, &pdf);
		m[0] = rd_v3_add(m[0], d);
		rd_envmap_sample(&e1, u1, u2, &d, &pdf);
		m[1] = rd_v3_add(m[1], d);
	}
	rd_vec3 a = rd_v3_norm(m[0]), b = rd_v3_norm(m[1]);
	/* R_y(+90 deg): (x, y, z) -> (z, y, -x) */
	rd_vec3 ra = rd_v3(a.z, a.y, -a.x);
	double ang0 = acos(fmin(1, rd_v3_dot(rd_v3_norm(rd_v3(a.x, 0, a.z)),
					      rd_v3_norm(rd_v3(b.x, 0, b.z))))) * 180 / PI_D;
	printf("  brightest direction (%.3f %.3f %.3f) -> (%.3f %.3f %.3f): %.3f deg about +Y\n",
	       a.x, a.y, a.z, b.x, b.y, b.z, ang0);
	CHECK(rd_v3_len(rd_v3_sub(b, ra)) < 1e-3f);
	CHECK_NEAR(ang0, 90, 0.05);
	/* and eval agrees: the rotated map is bright where R_y(90) sends it */
	CHECK(rd_envmap_eval(&e1, ra, NULL).x == 50.0f);
	CHECK(rd_envmap_eval(&e1, a, NULL).x == 0.0f);
	rd_envmap_release(&e0);
	rd_envmap_release(&e1);
	free(t.rgbaf);
}

/* Samples and lookups at and next to the poles are finite, with pdf > 0
 * where the map is bright (a map that is bright only in its first and last
 * rows, of 2048, so the poles carry the mass) */
static void poles_are_finite(void)
{
	struct rd_texture t = make_tex(64, 2048, 0, 0, 0, 0);
	for (int i = 0; i < 64; i++) {
		t.rgbaf[4 * i] = t.rgbaf[4 * i + 1] = 1e4f;
		t.rgbaf[4 * (2047 * 64 + i) + 2] = 1e4f;
	}
	struct rd_envmap e;
	if (!build(&e, &t, 1, 1.0f)) {
		free(t.rgbaf);
		return;
	}
	const float us[6] = {0, 1e-7f, 0.25f, 0.5f, 0.9999999f, 0x1.fffffep-1f};
	int bad = 0;
	for (int a = 0; a < 6; a++)
		for (int b = 0; b < 6; b++) {
			rd_vec3 d, c;
			float pdf, pe;
			c = rd_envmap_sample(&e, us[a], us[b], &d, &pdf);
			rd_vec3 c2 = rd_envmap_eval(&e, d, &pe);
			bad += !rd_v3_finite(d) || !isfinite(pdf) || !(pdf > 0) || !rd_v3_finite(c) ||
			       pe != pdf || c2.x != c.x || c2.z != c.z;
		}
	/* 1 and out-of-range values are clamped, not NaN */
	{
		rd_vec3 d;
		float pdf;
		rd_envmap_sample(&e, 1.0f, 1.0f, &d, &pdf);
		bad += !rd_v3_finite(d) || !(pdf > 0);
		rd_envmap_sample(&e, -0.5f, NAN, &d, &pdf);
		bad += !rd_v3_finite(d) || !(pdf > 0);
	}
	const rd_vec3 dirs[6] = {{0, 1, 0}, {0, -1, 0}, {0, 1e-30f, 0}, {1e-30f, 1, 0},
				 {-0.0f, -1, -0.0f}, {1e-20f, -1, 1e-20f}};
	for (int k = 0; k < 6; k++) {
		float pdf;
		rd_vec3 c = rd_envmap_eval(&e, dirs[k], &pdf);
		bad += !rd_v3_finite(c) || !isfinite(pdf) || !(pdf > 0);
	}
	/* zero and non-finite directions: nothing */
	float pdf = 1;
	rd_vec3 c = rd_envmap_eval(&e, rd_v3(0, 0, 0), &pdf);
	bad += c.x != 0 || pdf != 0;
	c = rd_envmap_eval(&e, rd_v3(NAN, 1, 0), &pdf);
	bad += c.x != 0 || pdf != 0;
	CHECK(bad == 0);
	rd_envmap_release(&e);
	free(t.rgbaf);
}

/* Bad textures are errors; a black map builds, samples with pdf 0 and
 * evaluates to 0; running out of memory is RD_ERR_NOMEM and leaks nothing */
static void bad_input_is_handled(void)
{
	struct rd_envmap e;
	struct rd_error err;
	struct rd_texture t = make_tex(4, 2, 0, 1, 0, 0);
	struct rd_texture z = t;

	z.width = 0;
	CHECK(rd_envmap_build(&e, &z, 1, 0, &err) == RD_ERR_INPUT);
	CHECK(e.rgb == NULL);
	z = t;
	z.height = -3;
	CHECK(rd_envmap_build(&e, &z, 1, 0, &err) == RD_ERR_INPUT);
	z = t;
	z.rgbaf = NULL;
	CHECK(rd_envmap_build(&e, &z, 1, 0, &err) == RD_ERR_INPUT);
	CHECK(rd_envmap_build(&e, NULL, 1, 0, &err) == RD_ERR_INPUT);
	z = t; /* over the cap: refused before the pixels are read */
	z.width = 16384;
	z.height = 8193;
	CHECK(rd_envmap_build(&e, &z, 1, 0, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "cap") != NULL);
	z.width = 16385;
	z.height = 1;
	CHECK(rd_envmap_build(&e, &z, 1, 0, &err) == RD_ERR_INPUT);
	CHECK(rd_envmap_build(&e, &t, -1, 0, &err) == RD_ERR_INPUT);
	CHECK(rd_envmap_build(&e, &t, NAN, 0, &err) == RD_ERR_INPUT);
	CHECK(rd_envmap_build(&e, &t, 1, INFINITY, &err) == RD_ERR_INPUT);
	CHECK(rd_envmap_build(&e, &t, 1e37f, 0, &err) == RD_OK); /* 1e37 nits: fits */
	rd_envmap_release(&e);
	t.rgbaf[4 * 5 + 1] = 1e30f; /* but not times a large scale */
	CHECK(rd_envmap_build(&e, &t, 1e10f, 0, &err) == RD_ERR_INPUT);
	t.rgbaf[4 * 5 + 1] = NAN;
	CHECK(rd_envmap_build(&e, &t, 1, 0, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "(1, 1)") != NULL);
	t.rgbaf[4 * 5 + 1] = -2; /* negative: clamped to 0 */
	CHECK(rd_envmap_build(&e, &t, 1, 0, &err) == RD_OK);
	CHECK(e.rgb && e.rgb[3 * 5 + 1] == 0);
	rd_envmap_release(&e);
	rd_envmap_release(&e); /* twice: a no-op */
	rd_envmap_release(NULL);

	/* all black (or scale 0): pdf 0 from both, eval still works */
	for (int k = 0; k < 2; k++) {
		struct rd_texture b = make_tex(16, 8, 0, k ? 1.0f : 0.0f, 0, 0);
		if (build(&e, &b, k ? 0.0f : 1.0f, 0)) {
			rd_vec3 d;
			float pdf = 1;
			rd_vec3 c = rd_envmap_sample(&e, 0.3f, 0.6f, &d, &pdf);
			CHECK(pdf == 0 && c.x == 0 && c.y == 0 && c.z == 0 && rd_v3_finite(d));
			pdf = 1;
			c = rd_envmap_eval(&e, rd_v3(0.2f, 0.5f, -0.7f), &pdf);
			CHECK(pdf == 0 && c.x == 0 && c.y == 0);
			CHECK(rd_envmap_power(&e) == 0);
			CHECK(e.integral == 0);
		}
		rd_envmap_release(&e);
		free(b.rgbaf);
	}

	/* 8-bit maps: the sRGB curve when the texture says so */
	{
		unsigned char px[8] = {255, 128, 0, 255, 188, 188, 188, 255};
		struct rd_texture b = {.width = 2, .height = 1, .srgb = 1, .rgba8 = px};
		if (build(&e, &b, 2, 0)) {
			CHECK_NEAR(e.rgb[0], 2.0, 1e-6);
			CHECK_NEAR(e.rgb[1], 2 * 0.2158605, 1e-5);
			CHECK_NEAR(e.rgb[3], 2 * 0.5028865, 1e-5);
		}
		rd_envmap_release(&e);
		b.srgb = 0;
		if (build(&e, &b, 1, 0))
			CHECK_NEAR(e.rgb[1], 128 / 255.0, 1e-6);
		rd_envmap_release(&e);
	}

	/* every allocation failing in turn */
	int failures = 0;
	for (long n = 0; n < 16; n++) {
		rd_mem_fail_after(n);
		enum rd_status st = rd_envmap_build(&e, &t, 1, 0, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK) {
			rd_envmap_release(&e);
			break;
		}
		CHECK(st == RD_ERR_NOMEM || st == RD_ERR_INPUT);
		CHECK(e.rgb == NULL && e.conditional == NULL);
		failures++;
	}
	CHECK(failures >= 6);
	free(t.rgbaf);
}

/* --- the "environment" key of JSON scenes --- */

static const char json_head[] =
	"{\"camera\":{\"origin\":[0,0,-3],\"target\":[0,0,0],\"vfov_deg\":40},"
	"\"materials\":{\"w\":{\"type\":\"lambert\"}},"
	"\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}]";

static enum rd_status parse_env(const char *env, const char *dir, struct rd_scene **s,
				struct rd_error *err)
{
	char text[1024];
	snprintf(text, sizeof(text), "%s%s}", json_head, env);
	rd_error_clear(err);
	return rd_scene__parse_json_at(text, strlen(text), "s.json", dir, NULL, s, err);
}

/* Parses env with the n-th allocation failing, n = 0, 1, ... until it
 * succeeds (at most 400): how many failed for want of memory (each freed) */
static int nomem_sweep(const char *env, const char *dir)
{
	struct rd_scene *s = NULL;
	struct rd_error err;
	int nomem = 0;
	for (long n = 0; n < 400; n++) {
		rd_mem_fail_after(n);
		enum rd_status st = parse_env(env, dir, &s, &err);
		rd_mem_fail_after(-1);
		rd_scene_destroy(s);
		s = NULL;
		if (st == RD_OK)
			break;
		nomem += st == RD_ERR_NOMEM;
	}
	return nomem;
}

static void json_environment(void)
{
	struct rd_scene *s = NULL;
	struct rd_error err;
	const char *dir = "../shared/scenes/env-venice-sunset";

	/* a map, relative to the scene file, scaled and rotated */
	CHECK(parse_env(",\"environment\":{\"file\":\"venice_sunset_1k.hdr\",\"scale\":2,"
			"\"rotation_deg\":90}",
			dir, &s, &err) == RD_OK);
	if (s && venice_t) {
		struct rd_envmap ref;
		CHECK(s->env && s->env->width == 1024 && s->env->height == 512);
		CHECK_NEAR(s->env->rotation, PI_D / 2, 1e-6);
		CHECK(s->background.x == 0 && s->background.y == 0);
		CHECK(s->ntextures == 0); /* the map keeps its own copy */
		if (s->env && build(&ref, venice_t, 1, 0)) {
			CHECK(s->env->rgb[3 * 1000 + 1] == 2 * ref.rgb[3 * 1000 + 1]);
			CHECK_NEAR(rd_envmap_power(s->env), 2 * rd_envmap_power(&ref),
				   1e-5 * rd_envmap_power(&ref));
			rd_envmap_release(&ref);
		}
	} else {
		printf("  %s\n", err.msg);
	}
	rd_scene_destroy(s);
	s = NULL;

	/* a constant: a 1x1 map, copied into background */
	CHECK(parse_env(",\"environment\":{\"radiance\":[1,2,3]}", NULL, &s, &err) == RD_OK);
	if (s) {
		float pdf;
		CHECK(s->env && s->env->width == 1 && s->env->height == 1);
		CHECK(s->background.x == 1 && s->background.y == 2 && s->background.z == 3);
		rd_vec3 c = s->env ? rd_envmap_eval(s->env, rd_v3(0.3f, -0.2f, 0.1f), &pdf) : rd_v3(0, 0, 0);
		CHECK(c.x == 1 && c.y == 2 && c.z == 3);
		CHECK_NEAR(pdf, 1 / (4 * PI_D), 1e-7);
	}
	rd_scene_destroy(s);
	s = NULL;

	/* errors name the field */
	struct {
		const char *env, *dir, *field;
		enum rd_status code;
	} bad[] = {
	    {",\"environment\":{\"file\":\"missing.hdr\"}", dir, "environment.file", RD_ERR_IO},
	    {",\"environment\":{\"file\":\"README.md\"}", dir, "environment.file", RD_ERR_INPUT},
	    {",\"environment\":{\"file\":\".\"}", dir, "environment.file", RD_ERR_IO},
	    {",\"environment\":{\"file\":\"venice_sunset_1k.hdr\"}", NULL, "environment.file",
	     RD_ERR_INPUT},
	    {",\"environment\":{\"file\":3}", dir, "environment.file", RD_ERR_INPUT},
	    {",\"environment\":{\"file\":\"venice_sunset_1k.hdr\",\"scale\":-1}", dir,
	     "environment.scale", RD_ERR_INPUT},
	    {",\"environment\":{\"file\":\"venice_sunset_1k.hdr\",\"rotation_deg\":\"x\"}", dir,
	     "environment.rotation_deg", RD_ERR_INPUT},
	    {",\"environment\":{\"radiance\":[1,-1,1]}", NULL, "environment.radiance", RD_ERR_INPUT},
	    {",\"environment\":{\"radiance\":[1,1]}", NULL, "environment.radiance", RD_ERR_INPUT},
	    {",\"environment\":{\"radiance\":[1,1,1],\"file\":\"a.hdr\"}", dir, "environment",
	     RD_ERR_INPUT},
	    {",\"environment\":{}", NULL, "environment", RD_ERR_INPUT},
	    {",\"environment\":[1,2,3]", NULL, "environment", RD_ERR_INPUT},
	    {",\"environment\":{\"radiance\":[1,1,1]},\"background\":[1,1,1]", NULL, "environment",
	     RD_ERR_INPUT},
	};
	for (size_t k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
		enum rd_status st = parse_env(bad[k].env, bad[k].dir, &s, &err);
		char want[96];
		snprintf(want, sizeof(want), "s.json: %s", bad[k].field);
		if (st != bad[k].code || !strstr(err.msg, want) || s)
			printf("  case %zu: status %d, \"%s\"\n", k, (int)st, err.msg);
		CHECK(st == bad[k].code && strstr(err.msg, want) && !s);
		rd_scene_destroy(s);
		s = NULL;
	}

	/* out of memory anywhere in a scene with a map: an error, no leak */
	CHECK(nomem_sweep(",\"environment\":{\"file\":\"venice_sunset_1k.hdr\"}", dir) > 5);
}

/* --- OpenEXR environment maps --- */

/* Writes the RGB of the float texture t (times the matrix m, NULL: as it
 * is) to path with chromaticities c */
static int write_exr_rgb(const char *path, const struct rd_texture *t, const double m[3][3],
			 const struct rd_chromaticities *c)
{
	size_t n = (size_t)t->width * (size_t)t->height;
	float *px = malloc(n * 3 * sizeof(float));
	for (size_t i = 0; i < n; i++) {
		const float *q = t->rgbaf + 4 * i;
		for (int k = 0; k < 3; k++)
			px[3 * i + (size_t)k] = m ? (float)(m[k][0] * q[0] + m[k][1] * q[1] + m[k][2] * q[2])
						  : q[k];
	}
	struct rd_exr_channel ch[3] = {
	    {"R", px, 3, 3 * (size_t)t->width},
	    {"G", px + 1, 3, 3 * (size_t)t->width},
	    {"B", px + 2, 3, 3 * (size_t)t->width}};
	struct rd_error err;
	int ok = rd_exr_write(path, t->width, t->height, ch, 3, c, &err) == RD_OK;
	if (!ok)
		printf("  %s\n", err.msg);
	free(px);
	return ok;
}

static void *slurp(const char *path, size_t *size)
{
	FILE *f = fopen(path, "rb");
	if (!f)
		return NULL;
	fseek(f, 0, SEEK_END);
	long n = ftell(f);
	fseek(f, 0, SEEK_SET);
	void *d = malloc(n > 0 ? (size_t)n : 1);
	*size = fread(d, 1, (size_t)n, f);
	fclose(f);
	return d;
}

static void json_environment_exr(void)
{
	char dir[] = "/tmp/rd_envexr_XXXXXX", path[256], file[320];
	struct rd_scene *s = NULL;
	struct rd_error err;
	struct rd_envmap ref;
	if (!venice_t || !mkdtemp(dir) || !build(&ref, venice_t, 1, 0)) {
		CHECK(0);
		return;
	}
	size_t n3 = 3 * (size_t)venice_t->width * (size_t)venice_t->height;

	/* The HDRI as a float32 EXR (Rec.709 chromaticities): the same map,
	 * bit for bit */
	snprintf(path, sizeof(path), "%s/venice.exr", dir);
	CHECK(write_exr_rgb(path, venice_t, NULL, &RD_CHROMA_REC709));
	CHECK(parse_env(",\"environment\":{\"file\":\"venice.exr\"}", dir, &s, &err) == RD_OK);
	if (s && s->env && s->env->width == venice_t->width && s->env->height == venice_t->height) {
		size_t same = 0;
		for (size_t i = 0; i < n3; i++)
			same += s->env->rgb[i] == ref.rgb[i];
		CHECK(same == n3);
		CHECK(s->ntextures == 0);
	} else {
		printf("  venice.exr: %s\n", err.msg);
		CHECK(0);
	}
	rd_scene_destroy(s);
	s = NULL;

	/* The same radiance stored in ACEScg (AP1 primaries, ACES white) with
	 * its chromaticities: taken back to Rec.709. Tolerance: the AP1 floats
	 * round at 6e-8 relative, the two matrices mix channels, so 1e-5 of
	 * the texel's largest channel (a skipped conversion is off by tens of
	 * percent in the saturated sky, checked below) */
	double to_ap1[3][3];
	const struct rd_primaries *ap1 = rd_color_space_primaries(RD_SPACE_ACESCG);
	CHECK(rd_color_matrix(rd_color_space_primaries(RD_SPACE_REC709), ap1, to_ap1) == 0);
	struct rd_chromaticities c1 = {(float)ap1->rx, (float)ap1->ry, (float)ap1->gx, (float)ap1->gy,
				       (float)ap1->bx, (float)ap1->by, (float)ap1->wx, (float)ap1->wy};
	snprintf(path, sizeof(path), "%s/venice_ap1.exr", dir);
	CHECK(write_exr_rgb(path, venice_t, (const double(*)[3])to_ap1, &c1));
	CHECK(parse_env(",\"environment\":{\"file\":\"venice_ap1.exr\"}", dir, &s, &err) == RD_OK);
	if (s && s->env && s->env->width == venice_t->width) {
		size_t bad = 0;
		double worst_raw = 0; /* how far the AP1 values are from Rec.709's */
		for (size_t i = 0; i < n3; i += 3) {
			double mx = fmax(ref.rgb[i], fmax(ref.rgb[i + 1], ref.rgb[i + 2]));
			for (int k = 0; k < 3; k++) {
				if (fabs((double)s->env->rgb[i + (size_t)k] - ref.rgb[i + (size_t)k]) > 1e-5 * mx + 1e-30)
					bad++;
				const float *q = venice_t->rgbaf + 4 * (i / 3);
				double raw = to_ap1[k][0] * q[0] + to_ap1[k][1] * q[1] + to_ap1[k][2] * q[2];
				if (mx > 0)
					worst_raw = fmax(worst_raw, fabs(raw - q[k]) / mx);
			}
		}
		printf("  AP1 EXR: %zu of %zu channels off; unconverted AP1 would be off by %.3f\n", bad,
		       n3, worst_raw);
		CHECK(bad == 0);
		CHECK(worst_raw > 0.05);
	} else {
		printf("  venice_ap1.exr: %s\n", err.msg);
		CHECK(0);
	}
	rd_scene_destroy(s);
	s = NULL;

	/* A luminance-only file (Y) reads as grey */
	{
		struct rd_texture g = make_tex(16, 8, 2, 0, 0, 0);
		float y[128];
		for (int i = 0; i < 128; i++) {
			y[i] = g.rgbaf[4 * i + 1];
			g.rgbaf[4 * i] = g.rgbaf[4 * i + 2] = y[i];
		}
		struct rd_exr_channel ch = {"Y", y, 1, 16};
		struct rd_envmap gref;
		snprintf(path, sizeof(path), "%s/grey.exr", dir);
		CHECK(rd_exr_write(path, 16, 8, &ch, 1, NULL, &err) == RD_OK);
		CHECK(parse_env(",\"environment\":{\"file\":\"grey.exr\"}", dir, &s, &err) == RD_OK);
		if (s && s->env && build(&gref, &g, 1, 0)) {
			int same = 1;
			for (int i = 0; i < 3 * 128; i++)
				same &= s->env->rgb[i] == gref.rgb[i];
			CHECK(same);
			rd_envmap_release(&gref);
		} else {
			CHECK(0);
		}
		rd_scene_destroy(s);
		s = NULL;

		/* no colour channel at all: an error that says so */
		struct rd_exr_channel z = {"Z", y, 1, 16};
		snprintf(path, sizeof(path), "%s/depth.exr", dir);
		CHECK(rd_exr_write(path, 16, 8, &z, 1, NULL, &err) == RD_OK);
		CHECK(parse_env(",\"environment\":{\"file\":\"depth.exr\"}", dir, &s, &err) ==
		      RD_ERR_INPUT);
		CHECK(!s && strstr(err.msg, "environment.file") && strstr(err.msg, "no R, G, B or Y"));
		rd_scene_destroy(s);
		s = NULL;
		free(g.rgbaf);
	}

	/* A truncated file: an error naming OpenEXR's reason; the reader's
	 * cap on what a small file may make it allocate */
	size_t size = 0;
	snprintf(path, sizeof(path), "%s/venice.exr", dir);
	unsigned char *data = slurp(path, &size);
	CHECK(data && size > 1000 && rd_exr_is_exr(data, size));
	if (data) {
		snprintf(file, sizeof(file), "%s/cut.exr", dir);
		FILE *f = fopen(file, "wb");
		fwrite(data, 1, size / 2, f);
		fclose(f);
		CHECK(parse_env(",\"environment\":{\"file\":\"cut.exr\"}", dir, &s, &err) ==
		      RD_ERR_INPUT);
		printf("  cut.exr: %s\n", err.msg);
		CHECK(!s && strstr(err.msg, "environment.file") && strstr(err.msg, "OpenEXR"));
		rd_scene_destroy(s);
		s = NULL;

		struct rd_exr_image img;
		CHECK(rd_exr_read_memory(data, size, "venice.exr", n3 - 1, &img, &err) == RD_ERR_IO);
		CHECK(strstr(err.msg, "too large") != NULL && img.planes == NULL);
		CHECK(rd_exr_read_memory(data, size, "venice.exr", n3, &img, &err) == RD_OK);
		CHECK(img.nchannels == 3 && img.width == venice_t->width &&
		      rd_exr_image_plane(&img, "G") &&
		      rd_exr_image_plane(&img, "G")[5] == venice_t->rgbaf[4 * 5 + 1]);
		rd_exr_image_release(&img);
		CHECK(rd_exr_read_memory(data, 3, "x", 0, &img, &err) == RD_ERR_IO);
		free(data);
	}

	/* out of memory anywhere while loading one: an error, no leak */
	CHECK(nomem_sweep(",\"environment\":{\"file\":\"venice.exr\"}", dir) > 5);

	rd_envmap_release(&ref);
	const char *names[] = {"venice.exr", "venice_ap1.exr", "grey.exr", "depth.exr", "cut.exr"};
	for (size_t k = 0; k < sizeof(names) / sizeof(names[0]); k++) {
		snprintf(file, sizeof(file), "%s/%s", dir, names[k]);
		unlink(file);
	}
	rmdir(dir);
}

int main(void)
{
	venice_t = load_hdr(VENICE, &venice_b);
	potsdam_t = load_hdr(POTSDAM, &potsdam_b);
	if (venice_t)
		printf("  venice_sunset: %dx%d, potsdamer_platz: %dx%d\n", venice_t->width,
		       venice_t->height, potsdam_t ? potsdam_t->width : 0,
		       potsdam_t ? potsdam_t->height : 0);

	RUN(convention_matches_the_header);
	RUN(chisq_synthetic);
	RUN(chisq_hdri);
	RUN(chisq_rejects_a_wrong_sampler);
	RUN(pdf_integrates_to_one);
	RUN(eval_of_sample_agrees);
	RUN(uniform_map_irradiance);
	RUN(importance_sampling_reduces_variance);
	RUN(venice_sun_near_the_horizon);
	RUN(rotation_turns_the_brightest_direction);
	RUN(poles_are_finite);
	RUN(bad_input_is_handled);
	RUN(json_environment);
	RUN(json_environment_exr);
	printf("  %d chi-square tests at alpha %.3g each (suite 1e-3 over %d)\n", n_chisq_run,
	       rd_chisq_alpha(N_CHISQ), N_CHISQ);
	if (n_chisq_run != N_CHISQ) {
		printf("FAIL chi-square count: %d ran, N_CHISQ is %d\n", n_chisq_run, N_CHISQ);
		rd_test__failed++;
	}

	rd_scene_builder_release(&venice_b);
	rd_scene_builder_release(&potsdam_b);
	TEST_MAIN_END();
}
