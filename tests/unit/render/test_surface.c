/* Surface lookups: texture mip levels (built at load, chosen from a ray
 * cone's footprint) and the per-triangle shading record. */
#include "../test.h"

#include "core/mem.h"
#include "render/surface.h"
#include "scene/scene.h"

static float srgb_decode(int c)
{
	float x = (float)c / 255.0f;
	return x <= 0.04045f ? x / 12.92f : powf((x + 0.055f) / 1.055f, 2.4f);
}

/* A 64x32 checkerboard of black and white texels (sRGB), one quad with uvs
 * spanning the texture once. */
static struct rd_scene *checker_scene(int srgb)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_material m;
	struct rd_scene *s = NULL;
	struct rd_texture t;
	uint32_t mat, ti;
	const int w = 64, h = 32;
	const float pos[] = {0, 0, 0, 2, 0, 0, 2, 1, 0, 0, 1, 0};
	const float uv[] = {0, 0, 1, 0, 1, 1, 0, 1};
	const uint32_t idx[] = {0, 1, 2, 0, 2, 3};

	if (rd_scene_builder_init(&b, &err))
		return NULL;
	memset(&t, 0, sizeof(t));
	snprintf(t.name, sizeof(t.name), "checker");
	t.width = w;
	t.height = h;
	t.srgb = srgb;
	t.rgba8 = rd_malloc((size_t)w * h * 4);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			unsigned char v = ((x + y) & 1) ? 255 : 0;
			unsigned char *p = t.rgba8 + 4 * (y * w + x);
			p[0] = p[1] = p[2] = v;
			p[3] = 255;
		}
	rd_material_init(&m, "m", RD_MAT_LAMBERT);
	if (rd_scene_builder_add_texture(&b, &t, &ti, &err))
		goto out;
	m.tex_base = ti + 1;
	if (rd_scene_builder_add_material(&b, &m, &mat, &err) ||
	    rd_scene_builder_add_mesh(&b, pos, NULL, uv, NULL, 4, idx, 2, mat, &err) ||
	    rd_scene_builder_finish(&b, &s, &err))
		s = NULL;
out:
	rd_scene_builder_release(&b);
	return s;
}

static void mip_chain_sizes_and_means(void)
{
	for (int srgb = 0; srgb < 2; srgb++) {
		struct rd_scene *s = checker_scene(srgb);
		CHECK(s != NULL);
		if (!s)
			return;
		const struct rd_texture *t = &s->textures[0];
		/* 64x32 -> 32x16 -> ... -> 2x1 -> 1x1: 7 levels */
		CHECK(t->nlevels == 7);
		CHECK(t->level_w[1] == 32 && t->level_h[1] == 16);
		CHECK(t->level_w[5] == 2 && t->level_h[5] == 1);
		CHECK(t->level_w[6] == 1 && t->level_h[6] == 1);
		/* every level above 0 is uniform: the mean of black and white,
		 * in linear light for sRGB (code 188 decodes to 0.5029, the
		 * nearest to 0.5), in code values for linear data (128) */
		for (int k = 1; k < t->nlevels; k++) {
			const unsigned char *p = t->rgba8 + t->level_off[k];
			int want = srgb ? 188 : 128;
			CHECK(p[0] == want && p[3] == 255);
		}
		if (srgb)
			CHECK_NEAR(srgb_decode(188), 0.5, 0.004);
		rd_scene_destroy(s);
	}
}

static void footprint_picks_the_level(void)
{
	struct rd_scene *s = checker_scene(1);
	float out[4];
	CHECK(s != NULL);
	if (!s)
		return;
	/* the centre of texel (10, 5) of level 0 is black or white */
	float u = (10 + 0.5f) / 64, v = 1 - (5 + 0.5f) / 32;
	rd_texture_sample(s, 1, u, v, 0.0f, out);
	CHECK(out[0] == 0.0f || out[0] == 1.0f);
	/* a footprint under two texels stays on level 0 */
	rd_texture_sample(s, 1, u, v, 1.9f / 64, out);
	CHECK(out[0] == 0.0f || out[0] == 1.0f);
	/* two to four texels: level 1, grey everywhere */
	rd_texture_sample(s, 1, u, v, 3.0f / 64, out);
	CHECK_NEAR(out[0], srgb_decode(188), 1e-6);
	/* far larger than the texture: the 1x1 level */
	rd_texture_sample(s, 1, 0.3f, 0.7f, 1e6f, out);
	CHECK_NEAR(out[0], srgb_decode(188), 1e-6);
	/* a footprint whose texel count overflows a float (frexpf of +inf
	 * gave level -1: the row and column counts read before the arrays,
	 * and a read before the texels, found by ASan in the service) */
	const float huge[] = {1e38f, INFINITY};
	for (int k = 0; k < 2; k++) {
		rd_texture_sample(s, 1, 0.3f, 0.7f, huge[k], out);
		CHECK_NEAR(out[0], srgb_decode(188), 1e-6);
	}
	rd_scene_destroy(s);
}

static void shading_record_matches_arrays(void)
{
	struct rd_scene *s = checker_scene(0);
	CHECK(s != NULL);
	if (!s)
		return;
	for (size_t t = 0; t < s->ntriangles; t++) {
		const struct rd_tri_shade *ts = &s->tri_shade[t];
		CHECK(ts->material == s->tri_material[t]);
		CHECK(ts->flags == s->tri_flags[t]);
		CHECK(ts->light == s->tri_light[t]);
		for (int k = 0; k < 3; k++) {
			CHECK(ts->idx[k] == s->indices[3 * t + k]);
			CHECK(ts->uv[2 * k] == s->uvs[2 * ts->idx[k]]);
			CHECK(ts->uv[2 * k + 1] == s->uvs[2 * ts->idx[k] + 1]);
		}
		/* the quad is 2 m x 1 m for uv area 1: sqrt(0.5 / 1) uv per m */
		CHECK_NEAR(ts->uv_scale, sqrt(0.5), 1e-6);
	}
	CHECK(((uintptr_t)s->tri_shade & 63) == 0);
	rd_scene_destroy(s);
}

/* A ray cone as wide as 8 texels, on a surface seen head-on, reads level
 * 3; at 60 degrees the footprint doubles (level 4); past 75.5 degrees the
 * stretch stops at 4x. */
static void surface_footprint_from_cone(void)
{
	struct rd_scene *s = checker_scene(1);
	struct rd_surface sf;
	CHECK(s != NULL);
	if (!s)
		return;
	const struct rd_material *m = &s->materials[0];
	float texel_m = 1.0f / 64 / (float)sqrt(0.5); /* a texel's width in metres */
	rd_surface_init(&sf, s, 0, rd_v3(1.5f, 0.2f, 0), 0.5f, 0.1f, rd_v3(0, 0, -1),
			8 * texel_m, m);
	CHECK_NEAR(sf.uv_fw * 64, 8, 1e-4);
	rd_surface_init(&sf, s, 0, rd_v3(1.5f, 0.2f, 0), 0.5f, 0.1f,
			rd_v3(0, 0.8660254f, -0.5f), 8 * texel_m, m);
	CHECK_NEAR(sf.uv_fw * 64, 16, 1e-3);
	rd_surface_init(&sf, s, 0, rd_v3(1.5f, 0.2f, 0), 0.5f, 0.1f,
			rd_v3(0, 0.999f, -0.0447f), 8 * texel_m, m);
	CHECK_NEAR(sf.uv_fw * 64, 32, 1e-3);
	rd_scene_destroy(s);
}

int main(void)
{
	RUN(mip_chain_sizes_and_means);
	RUN(footprint_picks_the_level);
	RUN(shading_record_matches_arrays);
	RUN(surface_footprint_from_cone);
	TEST_MAIN_END();
}
