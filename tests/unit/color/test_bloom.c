/* Bloom: the EV100 threshold, the HSV-V bright pass, energy, symmetry and
 * spread of the pyramid, hostile inputs, errors; a timing printout. */
#include "../test.h"

#include <float.h>
#include <stdint.h>

#include "color/bloom.h"
#include "core/mem.h"
#include "core/time.h"

struct img {
	int w, h;
	float *px;
	struct rd_image_view view;
};

static void img_init(struct img *m, int w, int h, float r, float g, float b)
{
	m->w = w;
	m->h = h;
	m->px = malloc((size_t)w * h * 3 * sizeof(float));
	for (size_t i = 0; i < (size_t)w * h; i++) {
		m->px[3 * i] = r;
		m->px[3 * i + 1] = g;
		m->px[3 * i + 2] = b;
	}
	m->view = (struct rd_image_view){w, h, (size_t)w * 12, RD_PIXEL_RGB32F, m->px};
}

static float *px(struct img *m, int x, int y) { return m->px + 3 * ((size_t)y * m->w + x); }

static struct rd_bloom_params params_ev(float ev100)
{
	struct rd_bloom_params p;

	rd_bloom_params_default(&p);
	p.ev100 = ev100;
	return p;
}

/* Runs bloom on m with a fresh scratch; returns rd_bloom_apply's value. */
static int bloom(const struct rd_bloom_params *p, struct img *m)
{
	struct rd_bloom_scratch s;
	struct rd_error err;
	int ran;

	if (rd_bloom_scratch_init(&s, m->w, m->h, &err) != RD_OK) {
		printf("  scratch: %s\n", err.msg);
		return -2;
	}
	ran = rd_bloom_apply(p, &m->view, &s, &err);
	if (ran < 0)
		printf("  bloom: %s\n", err.msg);
	rd_bloom_scratch_release(&s);
	return ran;
}

static void threshold_is_the_ev100_maximum(void)
{
	struct rd_bloom_params p = params_ev(0.0f);

	/* 78 / (100 * 0.65) = 1.2 cd/m^2 at EV100 0, doubling per stop */
	CHECK_NEAR(rd_bloom_threshold(&p), 1.2, 1e-6);
	p.ev100 = 3.0f;
	CHECK_NEAR(rd_bloom_threshold(&p), 9.6, 1e-5);
	p.ev100 = -2.0f;
	p.threshold_scale = 4.0f;
	CHECK_NEAR(rd_bloom_threshold(&p), 1.2, 1e-6);
	p.ev100 = 12.0f; /* a sunny day */
	p.threshold_scale = 1.0f;
	CHECK_NEAR(rd_bloom_threshold(&p), 4915.2, 1e-2);
}

static void skipped_when_nothing_exceeds(void)
{
	struct rd_bloom_params p = params_ev(3.0f);
	float t = rd_bloom_threshold(&p), *copy;
	struct img m;

	img_init(&m, 64, 48, 0.5f, 0.25f, 0.125f);
	/* just below the threshold, a NaN, negatives, zeros */
	px(&m, 10, 10)[0] = nextafterf(t, 0.0f);
	px(&m, 11, 10)[1] = nextafterf(t, 0.0f);
	px(&m, 12, 10)[2] = t; /* equal is not above */
	px(&m, 20, 20)[0] = NAN;
	px(&m, 21, 20)[1] = -1e30f;
	px(&m, 22, 20)[2] = 0.0f;
	copy = malloc((size_t)m.w * m.h * 12);
	memcpy(copy, m.px, (size_t)m.w * m.h * 12);
	CHECK(bloom(&p, &m) == 0);
	CHECK(memcmp(copy, m.px, (size_t)m.w * m.h * 12) == 0);

	/* just above: it runs */
	px(&m, 30, 30)[1] = nextafterf(t, INFINITY) * 1.001f;
	CHECK(bloom(&p, &m) == 1);
	CHECK(px(&m, 30, 31)[1] > 0.25f);

	/* disabled, or intensity 0: skipped, untouched */
	memcpy(m.px, copy, (size_t)m.w * m.h * 12);
	px(&m, 30, 30)[1] = 100.0f * t;
	memcpy(copy, m.px, (size_t)m.w * m.h * 12);
	p.enabled = 0;
	CHECK(bloom(&p, &m) == 0);
	p.enabled = 1;
	p.intensity = 0.0f;
	CHECK(bloom(&p, &m) == 0);
	CHECK(memcmp(copy, m.px, (size_t)m.w * m.h * 12) == 0);
	/* the same pixel at a brighter exposure: below again */
	p.intensity = 1.0f;
	p.ev100 = 3.0f + 7.0f;
	CHECK(bloom(&p, &m) == 0);
	CHECK(memcmp(copy, m.px, (size_t)m.w * m.h * 12) == 0);
	free(copy);
	free(m.px);
}

/* Sums of out - in per channel, and the first and second moments of the
 * green channel's added light about (cx, cy). */
struct moments {
	double sum[3], mx, my, vx, vy;
};

static void added_moments(struct img *out, float base, double cx, double cy, struct moments *mo)
{
	memset(mo, 0, sizeof(*mo));
	for (int y = 0; y < out->h; y++)
		for (int x = 0; x < out->w; x++) {
			const float *q = px(out, x, y);
			double a;

			for (int c = 0; c < 3; c++)
				mo->sum[c] += (double)q[c] - base;
			a = (double)q[1] - base;
			mo->mx += a * (x - cx);
			mo->my += a * (y - cy);
			mo->vx += a * (x - cx) * (x - cx);
			mo->vy += a * (y - cy) * (y - cy);
		}
	mo->mx /= mo->sum[1];
	mo->my /= mo->sum[1];
	mo->vx /= mo->sum[1];
	mo->vy /= mo->sum[1];
}

static void single_pixel_blob_keeps_energy_and_symmetry(void)
{
	struct rd_bloom_params p = params_ev(0.0f); /* threshold 1.2 */
	const float v = 1000.0f, bright = v - 1.2f;  /* V lowered by t */
	struct moments mo;
	struct img m;
	float peak;
	double max_asym = 0;

	/* Energy: the added light sums to the bright part (to 1e-4: float
	 * rounding), from a centred pixel */
	img_init(&m, 256, 256, 0.0f, 0.0f, 0.0f);
	px(&m, 128, 128)[0] = px(&m, 128, 128)[1] = px(&m, 128, 128)[2] = v;
	CHECK(bloom(&p, &m) == 1);
	for (int c = 0; c < 3; c++)
		px(&m, 128, 128)[c] -= v;
	added_moments(&m, 0.0f, 128, 128, &mo);
	for (int c = 0; c < 3; c++)
		CHECK_NEAR(mo.sum[c] / bright, 1.0, 1e-4);
	/* a blob: spread over tens of pixels, largest at the centre */
	peak = px(&m, 128, 128)[1];
	CHECK(peak > 0 && peak < 0.2f * bright);
	CHECK(px(&m, 128 + 20, 128)[1] > 1e-4f * peak);
	CHECK(px(&m, 128 + 5, 128)[1] < peak);
	/* symmetric: mirrored and transposed offsets match to 1 % of the
	 * peak (a stride-2 pyramid is not shift-invariant; 0.7 % here) */
	for (int dy = -40; dy <= 40; dy++)
		for (int dx = -40; dx <= 40; dx++) {
			float a = px(&m, 128 + dx, 128 + dy)[1];
			float b[3] = {px(&m, 128 - dx, 128 + dy)[1], px(&m, 128 + dx, 128 - dy)[1],
				      px(&m, 128 + dy, 128 + dx)[1]};

			for (int i = 0; i < 3; i++)
				max_asym = fmax(max_asym, fabs(a - b[i]) / peak);
		}
	CHECK_NEAR(max_asym, 0.0, 1e-2);
	CHECK_NEAR(mo.mx, 0.0, 1e-3);
	CHECK_NEAR(mo.my, 0.0, 1e-3);
	free(m.px);

	/* Off the grid (odd coordinates), on a grey background, in an image
	 * of odd size: energy and centroid still hold (the centroid within
	 * 0.02 px) */
	img_init(&m, 255, 201, 0.5f, 0.5f, 0.5f);
	px(&m, 101, 77)[0] = px(&m, 101, 77)[1] = px(&m, 101, 77)[2] = v;
	CHECK(bloom(&p, &m) == 1);
	for (int c = 0; c < 3; c++)
		px(&m, 101, 77)[c] -= v - 0.5f;
	added_moments(&m, 0.5f, 101, 77, &mo);
	for (int c = 0; c < 3; c++)
		CHECK_NEAR(mo.sum[c] / bright, 1.0, 1e-4);
	CHECK_NEAR(mo.mx, 0.0, 0.02);
	CHECK_NEAR(mo.my, 0.0, 0.02);
	free(m.px);
}

/* The energy of a light at the border: kept (the pyramid mirrors by half a
 * sample) where the levels' sizes are even; near the edge that a level of
 * odd size mirrors, up to about 1.3 times (bloom.h). */
static float border_energy(int w, int h, int x, int y, float radius)
{
	struct rd_bloom_params p = params_ev(0.0f);
	struct img m;
	double sum = 0;

	p.radius = radius;
	img_init(&m, w, h, 0.0f, 0.0f, 0.0f);
	px(&m, x, y)[1] = 1001.2f; /* bright part 1000 */
	if (bloom(&p, &m) != 1)
		return -1;
	px(&m, x, y)[1] -= 1001.2f;
	for (int i = 0; i < w * h; i++)
		sum += m.px[3 * i + 1];
	free(m.px);
	return (float)(sum / 1000.0);
}

static void border_energy_is_kept(void)
{
	CHECK_NEAR(border_energy(256, 256, 0, 0, 0.04f), 1.0, 1e-4);
	CHECK_NEAR(border_energy(256, 256, 255, 255, 0.04f), 1.0, 1e-4);
	CHECK_NEAR(border_energy(256, 256, 0, 100, 0.2f), 1.0, 1e-4);
	CHECK_NEAR(border_energy(255, 201, 0, 0, 0.04f), 1.0, 1e-4);
	/* 1920 x 1080: the widths stay even, the heights to 135 (level 3) */
	CHECK_NEAR(border_energy(1920, 1080, 0, 0, 0.04f), 1.0, 1e-4);
	CHECK_NEAR(border_energy(1920, 1080, 1919, 600, 0.04f), 1.0, 1e-4);
	CHECK_NEAR(border_energy(1920, 1080, 1919, 0, 0.2f), 1.0, 1e-4);
	/* the bottom rows: 1.107 and 1.297 measured at the last row, 0.97
	 * to 1.06 in the 30 above it */
	CHECK_NEAR(border_energy(1920, 1080, 960, 1079, 0.04f), 1.107, 0.01);
	CHECK_NEAR(border_energy(1920, 1080, 960, 1079, 0.2f), 1.297, 0.01);
	CHECK_NEAR(border_energy(1920, 1080, 960, 1050, 0.04f), 1.0, 0.04);
	CHECK_NEAR(border_energy(1920, 1080, 960, 1050, 0.2f), 1.0, 0.04);
}

/* The spread follows the radius: L levels with Gaussians of standard
 * deviation R 2^(l-L) (R = radius * height) weighted 1/L have a variance
 * of sum_l R^2 4^(l-L) / L per axis. */
static void spread_follows_radius(void)
{
	const float radii[] = {0.02f, 0.04f, 0.08f};

	for (int i = 0; i < 3; i++) {
		struct rd_bloom_params p = params_ev(0.0f);
		struct moments mo;
		struct img m;
		double big_r, var = 0;
		int levels;

		p.radius = radii[i];
		img_init(&m, 512, 512, 0.0f, 0.0f, 0.0f);
		px(&m, 256, 256)[1] = 1000.0f;
		CHECK(bloom(&p, &m) == 1);
		px(&m, 256, 256)[1] -= 1000.0f;
		added_moments(&m, 0.0f, 256, 256, &mo);
		big_r = p.radius * 512.0;
		levels = (int)lrint(log2(big_r / 1.5)); /* 1.5 level pixels at the top */
		for (int l = 1; l <= levels; l++)
			var += big_r * big_r * pow(4.0, l - levels) / levels;
		/* the 3-sigma truncation trims a few % */
		CHECK_NEAR(sqrt(mo.vx / var), 1.0, 0.05);
		CHECK_NEAR(sqrt(mo.vy / var), 1.0, 0.05);
		free(m.px);
	}
}

static void hue_is_preserved(void)
{
	struct rd_bloom_params p = params_ev(0.0f);
	const float t = 1.2f;
	struct img m;
	double worst = 0;
	int seen = 0;

	/* A saturated red blooms red: green and blue stay exactly 0 */
	img_init(&m, 96, 64, 0.0f, 0.0f, 0.0f);
	px(&m, 40, 30)[0] = 500.0f;
	CHECK(bloom(&p, &m) == 1);
	for (int i = 0; i < m.w * m.h; i++)
		if (m.px[3 * i + 1] != 0.0f || m.px[3 * i + 2] != 0.0f)
			seen++;
	CHECK(seen == 0);
	CHECK(px(&m, 45, 30)[0] > 0.0f);
	free(m.px);

	/* An orange (8 : 2 : 1) keeps its ratios in the bloom: V is lowered,
	 * not each channel (that would give 8t-t : 2t-t : 0) */
	img_init(&m, 96, 64, 0.0f, 0.0f, 0.0f);
	px(&m, 40, 30)[0] = 8 * 100 * t;
	px(&m, 40, 30)[1] = 2 * 100 * t;
	px(&m, 40, 30)[2] = 1 * 100 * t;
	CHECK(bloom(&p, &m) == 1);
	for (int y = 0; y < m.h; y++)
		for (int x = 0; x < m.w; x++) {
			float *q = px(&m, x, y);

			if (x == 40 && y == 30)
				continue;
			if (q[0] > 1e-3f) {
				worst = fmax(worst, fabs(q[1] / q[0] - 0.25));
				worst = fmax(worst, fabs(q[2] / q[0] - 0.125));
			}
		}
	CHECK_NEAR(worst, 0.0, 1e-5);
	free(m.px);
}

/* A bright image everywhere: every pixel gets its own bright part back, the
 * borders included (the filters' gather weights sum to 1 there too). */
static void uniform_bright_stays_uniform(void)
{
	struct rd_bloom_params p = params_ev(0.0f);
	struct img m;
	double worst = 0;

	img_init(&m, 123, 77, 12.0f, 6.0f, 3.0f);
	CHECK(bloom(&p, &m) == 1);
	for (int i = 0; i < m.w * m.h; i++) {
		/* bright = rgb (12 - 1.2) / 12 */
		worst = fmax(worst, fabs(m.px[3 * i] - (12.0 + 10.8)));
		worst = fmax(worst, fabs(m.px[3 * i + 1] - (6.0 + 5.4)));
		worst = fmax(worst, fabs(m.px[3 * i + 2] - (3.0 + 2.7)));
	}
	CHECK_NEAR(worst, 0.0, 1e-4);
	free(m.px);
}

static void tiny_images(void)
{
	const int sizes[][2] = {{1, 1}, {1, 7}, {7, 1}, {2, 2}, {3, 2}, {5, 9}};

	for (int i = 0; i < 6; i++) {
		struct rd_bloom_params p = params_ev(0.0f);
		struct img m;
		double sum = 0;

		p.radius = 1.0f;
		img_init(&m, sizes[i][0], sizes[i][1], 0.0f, 0.0f, 0.0f);
		px(&m, 0, 0)[0] = 101.2f;
		CHECK(bloom(&p, &m) == 1);
		for (int j = 0; j < m.w * m.h; j++) {
			CHECK(isfinite(m.px[3 * j]) && m.px[3 * j] >= 0.0f);
			sum += m.px[3 * j];
		}
		/* a corner pixel of a tiny image: only roughly conserved */
		CHECK(sum > 101.2 + 50.0 && sum < 101.2 + 200.0);
		free(m.px);
	}
}

static void hostile_values_make_no_nan(void)
{
	struct rd_bloom_params p = params_ev(0.0f);
	struct img m;
	int nan = 0, inf = 0;

	p.radius = 0.5f;
	img_init(&m, 64, 64, 0.5f, 0.5f, 0.5f);
	px(&m, 10, 10)[0] = NAN;
	px(&m, 11, 10)[0] = px(&m, 11, 10)[1] = px(&m, 11, 10)[2] = NAN;
	px(&m, 30, 30)[0] = px(&m, 30, 30)[1] = px(&m, 30, 30)[2] = 1e30f;
	px(&m, 40, 40)[1] = -1e30f;
	px(&m, 41, 40)[2] = -5.0f;
	px(&m, 50, 50)[2] = INFINITY;
	px(&m, 51, 50)[0] = FLT_MAX;
	CHECK(bloom(&p, &m) == 1);
	for (int i = 0; i < 3 * m.w * m.h; i++) {
		nan += isnan(m.px[i]);
		inf += isinf(m.px[i]);
	}
	CHECK(nan == 0);
	CHECK(inf == 1 && isinf(px(&m, 50, 50)[2])); /* inf + bloom */
	/* NaN counts as 0, and picks up the 1e30 pixel's bloom */
	CHECK(px(&m, 10, 10)[0] >= 0.0f && px(&m, 10, 10)[1] > 0.5f);
	CHECK(px(&m, 31, 30)[0] > 1e27f && px(&m, 31, 30)[0] < 1e30f);
	/* negatives stay, plus bloom */
	CHECK(px(&m, 40, 40)[1] < -9e29f);
	free(m.px);
}

static void bad_input_is_an_error(void)
{
	struct rd_bloom_params p = params_ev(0.0f);
	struct rd_bloom_scratch s, small;
	struct rd_error err;
	struct img m;
	float keep;

	img_init(&m, 32, 16, 5.0f, 5.0f, 5.0f);
	keep = m.px[0];
	CHECK(rd_bloom_scratch_init(&s, 32, 16, &err) == RD_OK);
	CHECK(rd_bloom_scratch_init(&small, 16, 16, &err) == RD_OK);
	p.radius = 0.0f;
	CHECK(rd_bloom_apply(&p, &m.view, &s, &err) == -1 && err.code == RD_ERR_INPUT);
	p = params_ev(NAN);
	CHECK(rd_bloom_apply(&p, &m.view, &s, &err) == -1 && err.code == RD_ERR_INPUT);
	p = params_ev(0.0f);
	p.intensity = -1.0f;
	CHECK(rd_bloom_apply(&p, &m.view, &s, &err) == -1);
	p.intensity = 1.0f;
	p.threshold_scale = 0.0f;
	CHECK(rd_bloom_apply(&p, &m.view, &s, &err) == -1);
	p.threshold_scale = 1.0f;
	CHECK(rd_bloom_apply(&p, &m.view, &small, &err) == -1 && strstr(err.msg, "scratch"));
	m.view.format = RD_PIXEL_RGBA8;
	CHECK(rd_bloom_apply(&p, &m.view, &s, &err) == -1);
	m.view.format = RD_PIXEL_RGB32F;
	CHECK(m.px[0] == keep);
	CHECK(rd_bloom_apply(&p, &m.view, &s, &err) == 1);
	rd_bloom_scratch_release(&s);
	rd_bloom_scratch_release(&s); /* twice: a no-op */
	rd_bloom_scratch_release(&small);
	/* a released scratch is refused, not used */
	CHECK(rd_bloom_apply(&p, &m.view, &s, &err) == -1);

	CHECK(rd_bloom_scratch_init(&s, 0, 16, &err) == RD_ERR_INPUT);
	CHECK(rd_bloom_scratch_init(&s, RD_BLOOM_MAX_SIZE + 1, 16, &err) == RD_ERR_INPUT);
	rd_mem_fail_after(0);
	CHECK(rd_bloom_scratch_init(&s, 32, 16, &err) == RD_ERR_NOMEM);
	rd_mem_fail_after(-1);
	CHECK(s.block == NULL);
	rd_bloom_scratch_release(&s);
	free(m.px);
}

/* Best of 7 runs of bloom on a copy of orig, in ms. */
static double time_bloom(const struct rd_bloom_params *p, struct img *m, const float *orig,
			 struct rd_bloom_scratch *s, int want)
{
	size_t bytes = (size_t)m->w * m->h * 12;
	struct rd_error err;
	double best = 1e9;

	for (int rep = 0; rep < 7; rep++) {
		double t0;

		memcpy(m->px, orig, bytes);
		t0 = rd_time_now();
		CHECK(rd_bloom_apply(p, &m->view, s, &err) == want);
		best = fmin(best, rd_time_now() - t0);
	}
	return 1e3 * best;
}

/* Not a test: the speed of 1920x1080 on one core, printed. */
static void timing_1080p(void)
{
	struct rd_bloom_params p = params_ev(0.0f);
	struct rd_bloom_scratch s;
	struct rd_error err;
	struct img m;
	double lamps, dense, wide, skip;
	uint32_t seed = 1;
	float *orig;
	size_t n;

	img_init(&m, 1920, 1080, 0.0f, 0.0f, 0.0f);
	n = (size_t)m.w * m.h * 3;
	orig = malloc(n * sizeof(float));
	for (size_t i = 0; i < n; i++) {
		seed = seed * 1664525u + 1013904223u;
		orig[i] = (float)(seed >> 8) * (1.0f / 16777216.0f); /* [0, 1) */
	}
	/* a lamp: 1 % of the pixels above the threshold */
	for (int y = 500; y < 600; y++)
		for (int x = 900; x < 1100; x++)
			orig[3 * ((size_t)y * m.w + x)] = orig[3 * ((size_t)y * m.w + x) + 1] = 40.0f;
	CHECK(rd_bloom_scratch_init(&s, m.w, m.h, &err) == RD_OK);
	lamps = time_bloom(&p, &m, orig, &s, 1);
	p.radius = 0.2f;
	wide = time_bloom(&p, &m, orig, &s, 1);
	p.radius = 0.04f;
	p.ev100 = 8.0f; /* nothing above 307 nit: a full read-only scan */
	skip = time_bloom(&p, &m, orig, &s, 0);
	/* every pixel above the threshold */
	p.ev100 = -8.0f;
	dense = time_bloom(&p, &m, orig, &s, 1);
	printf("  timing: bloom 1920x1080, one core, best of 7: a lamp (1 %% of the pixels) "
	       "%.2f ms, at radius 0.2 %.2f ms; every pixel bright %.2f ms; "
	       "skipped (a full scan) %.2f ms\n",
	       lamps, wide, dense, skip);
	rd_bloom_scratch_release(&s);
	free(orig);
	free(m.px);
}

int main(void)
{
	RUN(threshold_is_the_ev100_maximum);
	RUN(skipped_when_nothing_exceeds);
	RUN(single_pixel_blob_keeps_energy_and_symmetry);
	RUN(border_energy_is_kept);
	RUN(spread_follows_radius);
	RUN(hue_is_preserved);
	RUN(uniform_bright_stays_uniform);
	RUN(tiny_images);
	RUN(hostile_values_make_no_nan);
	RUN(bad_input_is_an_error);
	RUN(timing_1080p);
	TEST_MAIN_END();
}
