/* Ray cones through the flat Lambert kernel: a texture seen after a
 * diffuse bounce off a plain Lambert floor (the flat kernel's hits) must
 * be looked up at the mip level of the cone's real width, as after a bounce
 * off the general kernel. Until session 4 the flat kernel widened the cone
 * after resetting the ray's tfar to +inf, so every later lookup took the
 * 1x1 level: the floor below a half-red, half-green ceiling got the
 * texture's yellow average instead of red and green light.
 *
 * Scene: a floor (plain Lambert, untextured: the flat kernel) under a
 * ceiling quad textured left red, right green, lit by a point light
 * between them; the camera sees only the floor. Rendered with the kernels
 * the features record picks and with every hit forced through the general
 * kernel, which must agree: block z-tests on 64x64 in 8x8 blocks, 3
 * channels, Bonferroni over 192 tests for a family-wise false-failure rate
 * of 1e-3. The red/green contrast of the floor's two halves is checked
 * too (with the bug both halves were the same yellow). */
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "../unit/test.h"
#include "core/image.h"
#include "encode/encode.h"
#include "lib_render.h"

static char dir[64];

static int write_text(const char *name, const char *text)
{
	char path[160];
	snprintf(path, sizeof(path), "%s/%s", dir, name);
	FILE *f = fopen(path, "w");
	if (!f)
		return -1;
	fputs(text, f);
	return fclose(f);
}

static int write_scene(void)
{
	/* 16x16: left half red, right half green */
	static uint8_t px[16 * 16 * 4];
	for (int y = 0; y < 16; y++)
		for (int x = 0; x < 16; x++) {
			uint8_t *p = px + 4 * (16 * y + x);
			p[0] = x < 8 ? 255 : 0;
			p[1] = x < 8 ? 0 : 255;
			p[2] = 0;
			p[3] = 255;
		}
	struct rd_image_view v = {16, 16, 16 * 4, RD_PIXEL_RGBA8, px};
	struct rd_error err;
	char path[160];
	snprintf(path, sizeof(path), "%s/tex.png", dir);
	if (rd_png_write_rgba8(path, &v, &err) != RD_OK)
		return -1;
	/* the ceiling at y = 1 facing down, u = (x + 1) / 2 */
	return write_text("ceiling.mtl", "newmtl tex\nKd 1 1 1\nmap_Kd tex.png\n") ||
	       write_text("ceiling.obj",
			  "mtllib ceiling.mtl\n"
			  "v -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\n"
			  "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
			  "usemtl tex\nf 1/1 4/4 3/3\nf 1/1 3/3 2/2\n") ||
	       write_text("scene.json",
			  "{\"camera\": {\"origin\": [0, 0.45, 1.6], \"target\": [0, 0, 0], "
			  "\"vfov_deg\": 40},\n"
			  " \"materials\": {\"w\": {\"type\": \"lambert\", \"albedo\": [0.8, 0.8, 0.8]}},\n"
			  " \"shapes\": [{\"material\": \"w\", \"quads\": [[[-1, 0, -1], [-1, 0, 1], "
			  "[1, 0, 1], [1, 0, -1]]]}],\n"
			  " \"lights\": [{\"type\": \"point\", \"position\": [0, 0.5, 0], "
			  "\"intensity_cd\": 2}],\n"
			  " \"models\": [{\"file\": \"ceiling.obj\"}]}\n");
}

static void render(int force_general, struct rt_image *img)
{
	struct rd_render_settings s;
	char path[160];
	rd_render_settings_default(&s);
	s.width = 64;
	s.height = 64;
	s.seed = 5;
	s.max_bounces = 2;
	s.bounces_per_tick = 4;
	s.force_general = force_general;
	snprintf(path, sizeof(path), "%s/scene.json", dir);
	CHECK(rt_render(path, &s, 2, 256, img) == 0);
}

/* The mean of channel c over the columns [x0, x1) of the lower half (the
 * floor near the camera). */
static double region_mean(const struct rt_image *img, int c, int x0, int x1)
{
	double sum = 0;
	int n = 0;
	for (int y = img->height / 2; y < img->height; y++)
		for (int x = x0; x < x1; x++, n++)
			sum += img->mean[3 * ((size_t)y * (size_t)img->width + (size_t)x) + (size_t)c];
	return n ? sum / n : 0;
}

static void flat_kernel_cones_match_general(void)
{
	struct rt_image a = {0}, g = {0};
	render(0, &a);
	render(1, &g);
	if (!a.mean || !g.mean) {
		CHECK(0);
		return;
	}
	double worst, zmax = rt_bonferroni_z(1e-3, 192);
	int bad = rt_compare_blocks(&a, &g, 8, 8, zmax, &worst);
	printf("  flat-kernel floor vs general kernel: worst block |z| %.2f (limit %.2f), %d bad\n",
	       worst, zmax, bad);
	CHECK(bad == 0);
	/* the floor's left half is lit red by the ceiling's red half, its
	 * right half green: the indirect light keeps the texture's halves */
	int w = a.width;
	double rl = region_mean(&a, 0, 0, w / 4), gl = region_mean(&a, 1, 0, w / 4);
	double rr = region_mean(&a, 0, 3 * w / 4, w), gr = region_mean(&a, 1, 3 * w / 4, w);
	printf("  floor, left quarter R/G %.3f, right quarter R/G %.3f\n", rl / gl, rr / gr);
	CHECK(rl / gl > 1.1 * (rr / gr));
	rt_image_release(&a);
	rt_image_release(&g);
}

int main(void)
{
	snprintf(dir, sizeof(dir), "/tmp/rayd_test_cones_XXXXXX");
	if (!mkdtemp(dir)) {
		printf("FAIL setup: mkdtemp\n");
		return 1;
	}
	if (write_scene()) {
		printf("FAIL setup: writing the scene into %s\n", dir);
		return 1;
	}
	RUN(flat_kernel_cones_match_general);
	char cmd[200];
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", dir);
	if (system(cmd) != 0)
		printf("  (could not remove %s)\n", dir);
	TEST_MAIN_END();
}
