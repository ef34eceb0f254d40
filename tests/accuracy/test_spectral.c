/* The spectral reference (render/spectral.h): the observer and illuminant
 * against published values, CIEDE2000 against its published test data, the
 * uplift reproducing its input colours, and renders that must equal the
 * RGB integrator's where the spectral and RGB answers coincide (grey
 * surfaces under a D65-white light, in a D65 and in the ACES-white space)
 * and an emitter seen directly giving its own RGB colour. */
#include "../unit/test.h"
#include "lib_render.h"

#include "core/pool.h"
#include "render/spectral.h"
#include "scene/accel.h"
#include "scene/scene.h"
#include "scene/cornell_json.inc"

/* --- helpers --- */

/* text with every occurrence of `from` replaced by `to` (malloc'd) */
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

/* The Cornell box with every albedo grey g, the light white (1,1,1) x L,
 * in rendering space `space`. */
static struct rd_scene *grey_cornell(const char *space, const char *g, const char *light)
{
	char a[64], b[96], c[128];
	snprintf(a, sizeof(a), "[%s,%s,%s]", g, g, g);
	snprintf(b, sizeof(b), "\"radiance\":[%s,%s,%s]", light, light, light);
	snprintf(c, sizeof(c), "{\"rendering_space\":\"%s\",\"name\":", space);
	char *t1 = replace(cornell_json, "[0.73,0.73,0.73]", a);
	char *t2 = replace(t1, "[0.63,0.065,0.05]", a);
	char *t3 = replace(t2, "[0.14,0.45,0.091]", a);
	char *t4 = replace(t3, "\"radiance\":[17.0,12.0,4.0]", b);
	char *t5 = replace(t4, "{\"name\":", c);
	struct rd_scene *s = NULL;
	struct rd_error err = {0};
	if (rd_scene_parse_json(t5, strlen(t5), "grey-cornell", &s, &err))
		printf("  scene: %s\n", err.msg);
	free(t1); free(t2); free(t3); free(t4); free(t5);
	return s;
}

/* Renders scene spectrally into img (mean and variance of the mean). */
static int spectral_image(const struct rd_scene *scene, const struct rd_spectral_settings *set,
			  int threads, int spp, struct rt_image *img)
{
	struct rd_error err = {0};
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *pool = NULL;
	struct rd_spectral *sp = NULL;
	int rc = -1;
	memset(img, 0, sizeof(*img));
	if (rd_rtdevice_create(&dev, threads, &err) || rd_accel_build(dev, scene, &accel, &err) ||
	    rd_pool_create(&pool, threads, &err) ||
	    rd_spectral_create(&sp, scene, accel, set, &err)) {
		printf("  spectral setup failed: %s\n", err.msg);
		goto out;
	}
	rd_spectral_render(sp, pool, spp);
	size_t n = (size_t)set->width * (size_t)set->height;
	img->width = set->width;
	img->height = set->height;
	img->mean = malloc(3 * n * sizeof(float));
	img->var = malloc(3 * n * sizeof(float));
	img->count = calloc(n, sizeof(uint32_t));
	rd_accum_mean(rd_spectral_accum(sp), img->mean);
	rd_accum_variance_of_mean(rd_spectral_accum(sp), img->var);
	img->counters.nan_inf_dropped = rd_spectral_dropped(sp);
	CHECK(rd_spectral_spp(sp) == (uint64_t)spp);
	rc = 0;
out:
	rd_spectral_destroy(sp);
	rd_pool_destroy(pool);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	return rc;
}

/* The mean of channel c over the pixels where `mask` is below 0.3 in every
 * channel (the walls: pixels that see the light, whose variance would
 * swamp the comparison, are left out), and its standard error. */
static void masked_mean(const struct rt_image *img, const struct rt_image *mask, int c,
			double *mean, double *se)
{
	double m = 0, v = 0;
	int n = 0;
	for (int i = 0; i < img->width * img->height; i++) {
		const float *k = mask->mean + 3 * i;
		if (k[0] >= 0.3f || k[1] >= 0.3f || k[2] >= 0.3f)
			continue;
		m += img->mean[3 * i + c];
		v += img->var[3 * i + c];
		n++;
	}
	*mean = n ? m / n : 0;
	*se = n ? sqrt(v) / n : 0;
}

/* --- colorimetry --- */

/* Published values the fitted observer and the D65 table must meet:
 * the sum of y-bar at 1 nm over 360-830 nm is 106.857 for the tabulated
 * CIE 1931 observer (CIE 15:2004 Table T.4; the equal-energy white has
 * equal X, Y, Z); the D65 table is 100 at 560 nm and 117.812 at 460 nm
 * (CIE 15:2004 Table T.1), and through the observer it is the D65 white
 * x 0.3127, y 0.3290 (CIE 15:2004 Table T.3: 0.31272, 0.32903). The fit
 * (Wyman et al. 2013) is good to about 1 % in these integrals, and to
 * 0.001 in the white's chromaticity; rayd removes the rest with a Bradford
 * step, so the D65 spectrum is exactly XYZ (0.95047, 1, 1.08883). */
static void cmf_and_white(void)
{
	double sx = 0, sy = 0, sz = 0, c[3], wx = 0, wy = 0, wz = 0;
	for (int l = 360; l <= 830; l++) {
		rd_spectral_cmf(l, c);
		sx += c[0]; sy += c[1]; sz += c[2];
		double e = rd_spectral_d65(l);
		wx += e * c[0]; wy += e * c[1]; wz += e * c[2];
	}
	printf("  sum x %.3f y %.3f z %.3f (tabulated 106.857 each)\n", sx, sy, sz);
	CHECK_NEAR(sy, 106.857, 0.01 * 106.857);
	CHECK_NEAR(sx / sy, 1.0, 0.01);
	CHECK_NEAR(sz / sy, 1.0, 0.01);
	CHECK_NEAR(rd_spectral_d65(560), 100.0, 1e-9);
	CHECK_NEAR(rd_spectral_d65(460), 117.812, 1e-9);
	CHECK_NEAR(rd_spectral_d65(462.5), 0.5 * (117.812 + 116.336), 1e-9);
	CHECK(rd_spectral_d65(359) == 0 && rd_spectral_d65(831) == 0);
	double s = wx + wy + wz;
	printf("  D65 through the fit: x %.5f y %.5f (0.31272, 0.32903)\n", wx / s, wy / s);
	CHECK_NEAR(wx / s, 0.31272, 0.001);
	CHECK_NEAR(wy / s, 0.32903, 0.001);

	double spd[471], xyz[3];
	for (int i = 0; i < 471; i++)
		spd[i] = rd_spectral_d65(360 + i);
	rd_spectral_emission_xyz(spd, xyz);
	CHECK_NEAR(xyz[0], 0.3127 / 0.3290, 1e-9);
	CHECK_NEAR(xyz[1], 1.0, 1e-9);
	CHECK_NEAR(xyz[2], (1 - 0.3127 - 0.3290) / 0.3290, 1e-9);
	/* D65-referred XYZ of RGB white is that white in every space */
	for (int sp = 0; sp < 4; sp++) {
		double m[3][3];
		rd_spectral_space_to_xyz((enum rd_color_space)sp, m);
		for (int r = 0; r < 3; r++)
			CHECK_NEAR(m[r][0] + m[r][1] + m[r][2],
				   r == 0 ? 0.3127 / 0.3290 : r == 1 ? 1.0 : (1 - 0.3127 - 0.3290) / 0.3290,
				   1e-6);
	}
}

/* Sharma, Wu & Dalal 2005, Table 1 (pairs 1, 2, 17, 18) and the
 * lightness-dominated pair 26. */
static void ciede2000_published(void)
{
	static const double t[][7] = {
		{50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425},
		{50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615},
		{50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492},
		{50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977},
		{84.2500, 5.7400, 96.0000, 84.4600, 8.8800, 96.4900, 1.6743},
	};
	for (size_t i = 0; i < sizeof(t) / sizeof(t[0]); i++) {
		double e = rd_spectral_ciede2000(t[i], t[i] + 3);
		double e2 = rd_spectral_ciede2000(t[i] + 3, t[i]);
		CHECK_NEAR(e, t[i][6], 5e-5);
		CHECK_NEAR(e2, e, 1e-12);
	}
}

/* Every colour the comparison scenes use, and a ring of saturated ones,
 * comes back from its uplifted reflectance within 0.01 CIEDE2000; the
 * reflectance stays in [0, 1]; greys are exact. A colour no reflectance
 * has (Y > 1) reports a large residual. */
static void uplift_roundtrip(void)
{
	static const double rgb709[][3] = {
		{0.73, 0.73, 0.73}, {0.63, 0.065, 0.05}, {0.14, 0.45, 0.091}, {0.8, 0.1, 0.1},
		{0.1, 0.8, 0.1},    {0.1, 0.1, 0.8},     {0.9, 0.9, 0.1},     {0.05, 0.05, 0.05},
		{0.5, 0.2, 0.7},    {1, 1, 1},           {0, 0, 0},           {0.02, 0.4, 0.6}};
	double m[3][3], worst = 0;
	rd_spectral_space_to_xyz(RD_SPACE_REC709, m);
	for (size_t i = 0; i < sizeof(rgb709) / sizeof(rgb709[0]); i++) {
		double xyz[3], c[3];
		for (int r = 0; r < 3; r++)
			xyz[r] = m[r][0] * rgb709[i][0] + m[r][1] * rgb709[i][1] + m[r][2] * rgb709[i][2];
		double de = rd_spectral_fit(xyz, c);
		if (de > worst)
			worst = de;
		CHECK(de < 0.01);
		for (int l = 360; l <= 830; l += 10) {
			double r = rd_spectral_reflectance(c, l);
			CHECK(r >= 0 && r <= 1);
		}
	}
	printf("  worst round trip of %zu colours: %.2g CIEDE2000\n",
	       sizeof(rgb709) / sizeof(rgb709[0]), worst);
	/* grey 0.5 is the flat reflectance 0.5 */
	double g[3] = {0.5 * 0.3127 / 0.3290, 0.5, 0.5 * (1 - 0.3127 - 0.3290) / 0.3290}, c[3];
	CHECK(rd_spectral_fit(g, c) < 1e-9);
	CHECK_NEAR(rd_spectral_reflectance(c, 400), 0.5, 1e-12);
	CHECK_NEAR(rd_spectral_reflectance(c, 700), 0.5, 1e-12);
	/* brighter than white: no reflectance has it */
	double hot[3] = {0.3, 1.5, 0.2};
	CHECK(rd_spectral_fit(hot, c) > 5);
}

/* --- renders --- */

/* The grey Cornell box under a white light: the uplift makes white D65 and
 * grey flat, so the spectral image equals the RGB integrator's in
 * expectation. Compared by 4x4-pixel block means per channel, |z| below
 * the Bonferroni bound for a family-wise false-failure rate of 1e-3, and
 * the image means by a z-test sharp enough to see 2 %. Independent (random) samples on the RGB
 * side, so both variance estimates are right. */
static void grey_equals_rgb(const char *space)
{
	struct rd_scene *scene = grey_cornell(space, "0.5", "10.0");
	struct rd_render_settings rs;
	struct rd_spectral_settings ss;
	struct rt_image a, b;
	CHECK(scene != NULL);
	if (!scene)
		return;
	rd_render_settings_default(&rs);
	rs.width = rs.height = 16;
	rs.sampler = RD_SAMPLER_RANDOM;
	rd_spectral_settings_default(&ss);
	ss.width = ss.height = 16;
	CHECK(rt_render_scene(scene, &rs, 2, 2048, &a) == 0);
	CHECK(spectral_image(scene, &ss, 2, 2048, &b) == 0);
	if (a.mean && b.mean) {
		double worst, zmax = rt_bonferroni_z(1e-3, 3 * 16);
		int bad = rt_compare_blocks(&a, &b, 4, 4, zmax, &worst);
		printf("  %s: worst block |z| %.2f (limit %.2f)\n", space, worst, zmax);
		CHECK(bad == 0);
		for (int c = 0; c < 3; c++) {
			double ma, sa, mb, sb;
			masked_mean(&a, &a, c, &ma, &sa);
			masked_mean(&b, &a, c, &mb, &sb);
			printf("  channel %d: rgb %.5f +- %.5f, spectral %.5f +- %.5f\n", c, ma, sa, mb, sb);
			/* |z| < 4.4 (two-sided 1e-5), and the standard error
			 * small enough for this to catch a 2 % difference */
			CHECK(fabs(mb - ma) <= 4.4 * sqrt(sa * sa + sb * sb));
			CHECK(4.4 * sqrt(sa * sa + sb * sb) < 0.02 * ma);
		}
		CHECK(b.counters.nan_inf_dropped == 0);
	}
	rt_image_release(&a);
	rt_image_release(&b);
	rd_scene_destroy(scene);
}

static void grey_equals_rgb_rec709(void) { grey_equals_rgb("rec709"); }
static void grey_equals_rgb_acescg(void) { grey_equals_rgb("acescg"); }

/* Direct light only (max_bounces 0): a D65-white light on white (albedo 1)
 * Lambertian walls is the RGB result, per 4x4 block as above. */
static void white_wall_direct(void)
{
	struct rd_scene *scene = grey_cornell("rec709", "1.0", "5.0");
	struct rd_render_settings rs;
	struct rd_spectral_settings ss;
	struct rt_image a, b;
	CHECK(scene != NULL);
	if (!scene)
		return;
	rd_render_settings_default(&rs);
	rs.width = rs.height = 16;
	rs.max_bounces = 0;
	rs.sampler = RD_SAMPLER_RANDOM;
	rd_spectral_settings_default(&ss);
	ss.width = ss.height = 16;
	ss.max_bounces = 0;
	CHECK(rt_render_scene(scene, &rs, 2, 256, &a) == 0);
	CHECK(spectral_image(scene, &ss, 2, 256, &b) == 0);
	if (a.mean && b.mean) {
		double worst, zmax = rt_bonferroni_z(1e-3, 3 * 16);
		int bad = rt_compare_blocks(&a, &b, 4, 4, zmax, &worst);
		printf("  worst block |z| %.2f (limit %.2f)\n", worst, zmax);
		CHECK(bad == 0);
	}
	rt_image_release(&a);
	rt_image_release(&b);
	rd_scene_destroy(scene);
}

/* A coloured emitter filling the view: its spectral radiance, seen through
 * the observer, is its RGB colour (only wavelength noise, stratified over
 * 64 spp x 256 pixels x 4 wavelengths: within 1 % a channel plus 0.2 % of
 * the mean channel), in rec709 and for a saturated ACEScg blue in acescg. */
static void emitter_colour(const char *space, const char *rgb, const char *picker,
			   const double expect[3])
{
	char text[1024];
	snprintf(text, sizeof(text),
		 "{\"rendering_space\":\"%s\",\"camera\":{\"origin\":[0,0,-1],\"target\":[0,0,0],"
		 "\"up\":[0,1,0],\"vfov_deg\":20},\"materials\":{\"e\":{\"type\":\"emitter\","
		 "\"radiance\":%s,\"color_space\":\"%s\"}},\"shapes\":[{\"material\":\"e\","
		 "\"quads\":[[[-1,-1,0],[-1,1,0],[1,1,0],[1,-1,0]]]}]}",
		 space, rgb, picker);
	struct rd_scene *scene = NULL;
	struct rd_error err = {0};
	struct rd_spectral_settings ss;
	struct rt_image b;
	if (rd_scene_parse_json(text, strlen(text), "emitter", &scene, &err)) {
		printf("  scene: %s\n", err.msg);
		CHECK(0);
		return;
	}
	rd_spectral_settings_default(&ss);
	ss.width = ss.height = 16;
	CHECK(spectral_image(scene, &ss, 2, 64, &b) == 0);
	if (b.mean) {
		for (int c = 0; c < 3; c++) {
			double m, se;
			rt_image_channel_mean(&b, c, &m, &se);
			printf("  %s channel %d: %.4f +- %.4f (expect %.4f)\n", space, c, m, se, expect[c]);
			CHECK_NEAR(m, expect[c], 0.01 * expect[c] + 0.002 * (expect[0] + expect[1] + expect[2]) / 3);
		}
	}
	rt_image_release(&b);
	rd_scene_destroy(scene);
}

static void emitter_colour_rec709(void)
{
	static const double e[3] = {8, 3, 1};
	emitter_colour("rec709", "[8,3,1]", "rec709", e);
}

static void emitter_colour_acescg_blue(void)
{
	static const double e[3] = {0.5, 1, 10};
	emitter_colour("acescg", "[0.5,1,10]", "acescg", e);
}

/* Bad input: a textured material or an environment map is an error, not a
 * wrong picture. */
static void refuses_what_it_cannot(void)
{
	struct rd_scene *scene = NULL;
	struct rd_error err = {0};
	const char *text = "{\"camera\":{\"origin\":[0,0,-1],\"target\":[0,0,0],\"up\":[0,1,0],"
			   "\"vfov_deg\":30},"
			   "\"materials\":{\"m\":{\"type\":\"lambert\"}},\"shapes\":[{\"material\":\"m\","
			   "\"quads\":[[[-1,-1,0],[1,-1,0],[1,1,0],[-1,1,0]]]}]}";
	if (rd_scene_parse_json(text, strlen(text), "t", &scene, &err) != RD_OK) {
		printf("  scene: %s\n", err.msg);
		CHECK(0);
		return;
	}
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_spectral *sp = NULL;
	struct rd_spectral_settings ss;
	rd_spectral_settings_default(&ss);
	CHECK(rd_rtdevice_create(&dev, 1, &err) == RD_OK);
	CHECK(rd_accel_build(dev, scene, &accel, &err) == RD_OK);
	ss.width = 0;
	CHECK(rd_spectral_create(&sp, scene, accel, &ss, &err) == RD_ERR_USAGE && !sp);
	ss.width = 8;
	scene->materials[0].tex_base = 1; /* pretend: a colour texture */
	CHECK(rd_spectral_create(&sp, scene, accel, &ss, &err) == RD_ERR_INPUT && !sp);
	printf("  %s\n", err.msg);
	scene->materials[0].tex_base = 0;
	CHECK(rd_spectral_create(&sp, scene, accel, &ss, &err) == RD_OK && sp);
	rd_spectral_destroy(sp);
	rd_spectral_destroy(NULL);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	rd_scene_destroy(scene);
}

/* The image depends on neither the thread count nor how the samples are
 * split between calls: 1 thread x 16 spp, 2 threads x (8 + 8) spp and,
 * after a reset, 2 threads x 16 spp give the same bits. */
static void deterministic(void)
{
	struct rd_scene *scene = grey_cornell("rec709", "0.6", "8.0");
	struct rd_error err = {0};
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *p1 = NULL, *p2 = NULL;
	struct rd_spectral *a = NULL, *b = NULL;
	struct rd_spectral_settings ss;
	float ma[3 * 100], mb[3 * 100];
	CHECK(scene != NULL);
	if (!scene)
		return;
	rd_spectral_settings_default(&ss);
	ss.width = ss.height = 10; /* not a multiple of the 16-pixel tile */
	if (rd_rtdevice_create(&dev, 1, &err) || rd_accel_build(dev, scene, &accel, &err) ||
	    rd_pool_create(&p1, 1, &err) || rd_pool_create(&p2, 2, &err) ||
	    rd_spectral_create(&a, scene, accel, &ss, &err) ||
	    rd_spectral_create(&b, scene, accel, &ss, &err)) {
		printf("  setup: %s\n", err.msg);
		CHECK(0);
	} else {
		rd_spectral_render(a, p1, 16);
		rd_spectral_render(b, p2, 8);
		rd_spectral_render(b, p2, 8);
		rd_accum_mean(rd_spectral_accum(a), ma);
		rd_accum_mean(rd_spectral_accum(b), mb);
		CHECK(memcmp(ma, mb, sizeof(ma)) == 0);
		CHECK(rd_spectral_spp(b) == 16);
		rd_spectral_reset(b);
		CHECK(rd_spectral_spp(b) == 0);
		rd_spectral_render(b, p2, 16);
		rd_accum_mean(rd_spectral_accum(b), mb);
		CHECK(memcmp(ma, mb, sizeof(ma)) == 0);
		double s = 0;
		for (int i = 0; i < 300; i++)
			s += ma[i];
		CHECK(s > 0);
	}
	rd_spectral_destroy(a);
	rd_spectral_destroy(b);
	rd_pool_destroy(p1);
	rd_pool_destroy(p2);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	rd_scene_destroy(scene);
}

int main(void)
{
	RUN(cmf_and_white);
	RUN(ciede2000_published);
	RUN(uplift_roundtrip);
	RUN(grey_equals_rgb_rec709);
	RUN(grey_equals_rgb_acescg);
	RUN(white_wall_direct);
	RUN(emitter_colour_rec709);
	RUN(emitter_colour_acescg_blue);
	RUN(refuses_what_it_cannot);
	RUN(deterministic);
	TEST_MAIN_END();
}
