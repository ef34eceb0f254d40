/* Surface lookups: texture mip levels (built at load, chosen from a ray
 * cone's footprint) and the per-triangle shading record. */
#include "../test.h"

#include "core/cpu.h"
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

/* --- the bilinear lookup against a plain reference --- */

/* rd_texture_sample as it was first written: floorf, frexpf and a
 * per-channel decode, each step the obvious way. The sampler must give
 * these bits exactly. */
static void ref_texel(const struct rd_texture *t, int level, int x, int y, float out[4])
{
	int w = t->level_w[level];
	size_t i = 4 * ((size_t)y * (size_t)w + (size_t)x);
	if (t->rgbaf) {
		for (int c = 0; c < 4; c++)
			out[c] = t->rgbaf[i + (size_t)c];
		return;
	}
	const unsigned char *px = t->rgba8 + t->level_off[level];
	for (int c = 0; c < 3; c++)
		out[c] = t->srgb ? srgb_decode(px[i + (size_t)c]) : px[i + (size_t)c] / 255.0f;
	out[3] = px[i + 3] / 255.0f;
}

static void ref_sample(const struct rd_texture *t, float u, float v, float fw, float out[4])
{
	float a[4], b[4], c[4], d[4];
	int level = 0;

	if (!isfinite(u) || !isfinite(v))
		u = v = 0;
	if (t->nlevels > 1 && fw > 0) {
		float texels = fw * (float)(t->width > t->height ? t->width : t->height);
		if (!(texels < 3e38f)) {
			level = t->nlevels - 1;
		} else if (texels >= 2.0f) {
			int e;
			frexpf(texels, &e);
			level = e - 1 < t->nlevels - 1 ? e - 1 : t->nlevels - 1;
		}
	}
	int w = t->level_w[level], h = t->level_h[level];
	float x = (u - floorf(u)) * (float)w - 0.5f;
	float y = (1.0f - (v - floorf(v))) * (float)h - 0.5f;
	int x0 = (int)floorf(x), y0 = (int)floorf(y);
	float fx = x - (float)x0, fy = y - (float)y0;
	int x1 = x0 + 1, y1 = y0 + 1;
	x0 = x0 < 0 ? x0 + w : (x0 >= w ? x0 - w : x0);
	x1 = x1 >= w ? x1 - w : x1;
	y0 = y0 < 0 ? y0 + h : (y0 >= h ? y0 - h : y0);
	y1 = y1 >= h ? y1 - h : y1;
	ref_texel(t, level, x0, y0, a);
	ref_texel(t, level, x1, y0, b);
	ref_texel(t, level, x0, y1, c);
	ref_texel(t, level, x1, y1, d);
	for (int k = 0; k < 4; k++)
		out[k] = (1 - fy) * ((1 - fx) * a[k] + fx * b[k]) + fy * ((1 - fx) * c[k] + fx * d[k]);
}

static uint32_t rng_next(uint32_t *s)
{
	*s ^= *s << 13;
	*s ^= *s >> 17;
	*s ^= *s << 5;
	return *s;
}

static float rng_unit(uint32_t *s)
{
	return (float)(rng_next(s) >> 8) / 16777216.0f;
}

/* Textures of odd sizes (1 to 17 texels a side, mip chains with clamped
 * pairs), sRGB, linear and float, random texels; one quad to finish on. */
static const int lookup_sizes[][2] = {{1, 1},  {3, 5}, {7, 2},   {5, 9},
				      {13, 1}, {1, 6}, {17, 11}, {6, 3}};
#define LOOKUP_NSIZES (sizeof(lookup_sizes) / sizeof(lookup_sizes[0]))

static struct rd_scene *lookup_scene(uint32_t *seed)
{
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_material m;
	struct rd_scene *s = NULL;
	uint32_t mat, ti;
	const float pos[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
	const uint32_t idx[] = {0, 1, 2, 0, 2, 3};

	if (rd_scene_builder_init(&b, &err))
		return NULL;
	for (size_t k = 0; k < LOOKUP_NSIZES; k++)
		for (int kind = 0; kind < 3; kind++) { /* sRGB, linear, float */
			struct rd_texture t;
			int w = lookup_sizes[k][0], h = lookup_sizes[k][1];
			size_t n = 4 * (size_t)w * (size_t)h;
			memset(&t, 0, sizeof(t));
			snprintf(t.name, sizeof(t.name), "t%zu-%d", k, kind);
			t.width = w;
			t.height = h;
			t.srgb = kind == 0;
			if (kind < 2) {
				t.rgba8 = rd_malloc(n);
				for (size_t i = 0; t.rgba8 && i < n; i++)
					t.rgba8[i] = (unsigned char)(rng_next(seed) >> 24);
				/* a few texels at the ends of the range */
				if (t.rgba8 && n >= 8)
					memcpy(t.rgba8, (const unsigned char[8]){0, 255, 0, 255, 255, 0, 255, 0}, 8);
			} else {
				t.rgbaf = rd_malloc(n * sizeof(float));
				for (size_t i = 0; t.rgbaf && i < n; i++)
					t.rgbaf[i] = 7.0f * rng_unit(seed) - 2.0f + 0x1p-20f;
			}
			if (rd_scene_builder_add_texture(&b, &t, &ti, &err))
				goto out;
		}
	rd_material_init(&m, "m", RD_MAT_LAMBERT);
	if (rd_scene_builder_add_material(&b, &m, &mat, &err) ||
	    rd_scene_builder_add_mesh(&b, pos, NULL, NULL, NULL, 4, idx, 2, mat, &err) ||
	    rd_scene_builder_finish(&b, &s, &err))
		s = NULL;
out:
	rd_scene_builder_release(&b);
	return s;
}

/* Coordinates that stress the wrapping and the integer-part step: exact
 * integers, -0, tiny negatives (u + 1 rounds to 1), just below integers,
 * texel centres and edges, past 2^23 (integers only), past 2^31, NaN and
 * infinities; then random ones near the unit square and far out. */
static float lookup_coord(uint32_t *seed, int i, int side)
{
	static const float special[] = {0.0f, -0.0f, 1.0f, -1.0f, 2.0f, -2.0f, 0.5f, -0.5f, 1e-10f,
					-1e-10f, -1e-30f, -0x1p-149f, 0x1.fffffep-1f, -0x1.fffffep-1f,
					1.0000001f, -1.0000001f, 3.9999998f, -3.9999998f, 12345.678f,
					-12345.678f, 8388607.5f, -8388607.5f, 8388608.0f, -8388608.0f,
					8388609.0f, 16777216.0f, 2147483520.0f, 2147483648.0f,
					-2147483648.0f, 3e9f, -3e9f, 1e30f, -1e30f, 3.4028235e38f,
					-3.4028235e38f, INFINITY, -INFINITY, NAN, -NAN};
	int ns = (int)(sizeof(special) / sizeof(special[0]));
	if (i < ns)
		return special[i];
	i -= ns;
	if (i < 4 * side + 2) /* texel edges and centres, one period out */
		return (float)(i - side - 1) * 0.5f / (float)side;
	switch (rng_next(seed) % 4) {
	case 0:
		return 8.0f * rng_unit(seed) - 4.0f;
	case 1:
		return rng_unit(seed) - 0.5f;
	case 2: /* a random texel centre or edge, some periods out */
		return (float)((int)(rng_next(seed) % (unsigned)(16 * side + 1)) - 8 * side) * 0.5f / (float)side;
	default: /* wide: up to 2^24 either way */
		return ldexpf(rng_unit(seed) - 0.5f, (int)(rng_next(seed) % 26));
	}
}

static float lookup_fw(uint32_t *seed, int i)
{
	static const float special[] = {0.0f, -0.0f, -1.0f, NAN, INFINITY, -INFINITY, 1e38f,
					3.4028235e38f, 0x1p-149f, 1e-30f, 0.5f, 1.0f, 2.0f, 0.25f,
					0.125f, 1.0f / 3, 2.0f / 17, 4.0f / 17, 1.0f / 13, 2.0f / 13};
	int ns = (int)(sizeof(special) / sizeof(special[0]));
	if (i < ns)
		return special[i];
	/* log-uniform from 2^-8 to 2^3 of the unit square */
	return ldexpf(1.0f + rng_unit(seed), -8 + (int)(rng_next(seed) % 12));
}

static void lookup_matches_reference(void)
{
	uint32_t seed = 0x9e3779b9u;
	struct rd_scene *s = lookup_scene(&seed);
	long n = 0, bad = 0;
	CHECK(s != NULL);
	if (!s)
		return;
	CHECK(s->ntextures == 3 * LOOKUP_NSIZES);
	for (uint32_t tex = 1; tex <= s->ntextures; tex++) {
		const struct rd_texture *t = &s->textures[tex - 1];
		int side = t->width > t->height ? t->width : t->height;
		for (int i = 0; i < 1500; i++) {
			float u = lookup_coord(&seed, i % 750, side);
			float v = lookup_coord(&seed, (i * 7 + 3) % 750, side);
			float fw = lookup_fw(&seed, i % 60);
			float got[4], want[4];
			rd_texture_sample(s, tex, u, v, fw, got);
			ref_sample(t, u, v, fw, want);
			n++;
			if (memcmp(got, want, sizeof(got)) != 0 && bad++ < 8)
				printf("  texture %u (%dx%d, %s): (u, v) = (%a, %a), fw %a: got "
				       "(%a %a %a %a), want (%a %a %a %a)\n",
				       tex, t->width, t->height,
				       t->rgbaf ? "float" : t->srgb ? "srgb" : "linear", u, v, fw,
				       got[0], got[1], got[2], got[3], want[0], want[1], want[2],
				       want[3]);
		}
	}
	if (bad)
		printf("  %ld of %ld lookups differ from the reference\n", bad, n);
	CHECK(bad == 0);
	/* the levels chosen cover the chains: a footprint of the whole
	 * texture reads the 1x1 mean, of under two texels level 0 */
	const struct rd_texture *t = &s->textures[3 * 6]; /* 17x11 sRGB */
	float got[4], want[4];
	CHECK(t->nlevels == 5);
	rd_texture_sample(s, 3 * 6 + 1, 0.3f, 0.6f, 1.0f, got);
	ref_texel(t, 4, 0, 0, want);
	CHECK(memcmp(got, want, sizeof(got)) == 0);
	/* no texture, or an index past the end: white */
	for (uint32_t tex = 0; tex < 2; tex++) {
		rd_texture_sample(s, tex ? (uint32_t)s->ntextures + 1 : 0, 0.3f, 0.6f, 0, got);
		CHECK(got[0] == 1 && got[1] == 1 && got[2] == 1 && got[3] == 1);
	}
	rd_scene_destroy(s);
}

/* The sRGB table is the IEC 61966-2-1 curve of each code as powf gives it. */
static void srgb_table_is_the_curve(void)
{
	int bad = 0;
	for (int i = 0; i < 256; i++)
		if (rd_texture_srgb_decode[i] != srgb_decode(i) && bad++ < 4)
			printf("  code %d: table %a, curve %a\n", i, rd_texture_srgb_decode[i],
			       srgb_decode(i));
	CHECK(bad == 0);
	CHECK(rd_texture_srgb_decode[0] == 0.0f && rd_texture_srgb_decode[255] == 1.0f);
}

/* --- rd_surface_init against a plain reference --- */

static rd_vec3 ref_vattr3(const float *a, const uint32_t *idx, float w0, float w1, float w2,
			  int stride)
{
	const float *p0 = a + (size_t)stride * idx[0], *p1 = a + (size_t)stride * idx[1];
	const float *p2 = a + (size_t)stride * idx[2];
	return rd_v3(w0 * p0[0] + w1 * p1[0] + w2 * p2[0], w0 * p0[1] + w1 * p1[1] + w2 * p2[1],
		     w0 * p0[2] + w1 * p1[2] + w2 * p2[2]);
}

/* rd_surface_init as it was first written, in rd_vec3 steps */
static void ref_surface_init(struct rd_surface *s, const struct rd_scene *scene, uint32_t prim,
			     rd_vec3 p, float bu, float bv, rd_vec3 dir, float cone_width,
			     const struct rd_material *m)
{
	const struct rd_tri_shade *ts = &scene->tri_shade[prim];
	const uint32_t *idx = ts->idx;
	uint8_t flags = ts->flags;
	float w0 = 1.0f - bu - bv;
	rd_vec3 n = ts->n;

	s->p = p;
	s->front = rd_v3_dot(dir, n) < 0;
	s->ng = s->front ? n : rd_v3_neg(n);
	s->u = s->v = 0;
	s->uv_fw = 0;
	if (flags & RD_TRI_UVS) {
		float c = rd_maxf(fabsf(rd_v3_dot(dir, n)), 0.25f);
		s->uv_fw = cone_width / c * ts->uv_scale;
		const float *a = ts->uv;
		s->u = w0 * a[0] + bu * a[2] + bv * a[4];
		s->v = w0 * a[1] + bu * a[3] + bv * a[5];
	}
	rd_vec3 ns = s->ng;
	int flipped = !s->front;
	if (flags & RD_TRI_NORMALS) {
		rd_vec3 vn = ref_vattr3(scene->normals, idx, w0, bu, bv, 3);
		float l = rd_v3_len(vn);
		if (l > 1e-12f && isfinite(l)) {
			vn = rd_v3_scale(vn, 1.0f / l);
			flipped = rd_v3_dot(vn, s->ng) < 0;
			ns = flipped ? rd_v3_neg(vn) : vn;
		}
	}
	/* inside: the ray came from the side the vertex normals (else the
	 * triangle's) point away from */
	s->inside = flipped;
	if (m->tex_normal && (flags & RD_TRI_UVS)) {
		float tn[4];
		rd_vec3 t, bt;
		rd_texture_sample(scene, m->tex_normal, s->u, s->v, s->uv_fw, tn);
		rd_vec3 d = rd_v3((2 * tn[0] - 1) * m->normal_scale, (2 * tn[1] - 1) * m->normal_scale,
				  2 * tn[2] - 1);
		if (flags & RD_TRI_TANGENTS) {
			const float *ta = scene->tangents;
			rd_vec3 tt = ref_vattr3(ta, idx, w0, bu, bv, 4);
			float sign = ta[4 * idx[0] + 3] < 0 ? -1.0f : 1.0f;
			t = rd_v3_norm(rd_v3_sub(tt, rd_v3_scale(ns, rd_v3_dot(tt, ns))));
			bt = rd_v3_scale(rd_v3_cross(ns, t), sign);
			if (flipped)
				t = rd_v3_neg(t);
		} else {
			rd_v3_basis(ns, &t, &bt);
		}
		rd_vec3 nm = rd_v3_add(rd_v3_add(rd_v3_scale(t, d.x), rd_v3_scale(bt, d.y)),
				       rd_v3_scale(ns, d.z));
		float l = rd_v3_len(nm);
		if (l > 1e-12f && isfinite(l) && rd_v3_dot(nm, s->ng) > 1e-3f * l)
			ns = rd_v3_scale(nm, 1.0f / l);
	}
	s->ns = ns;
	rd_v3_basis(ns, &s->t, &s->b);
}

static float rng_sym(uint32_t *s)
{
	return 2.0f * rng_unit(s) - 1.0f;
}

/* A bumpy 6x6 grid of quads five times over: with normals, uvs and
 * tangents (signs mixed, one vertex normal zero); without tangents;
 * without normals; without uvs; and with all but no normal map. The
 * first four share a 7x5 normal map (mip chain and all). */
static struct rd_scene *shading_scene(uint32_t *seed)
{
	enum { G = 7, NV = G * G, NT = 2 * (G - 1) * (G - 1) };
	struct rd_scene_builder b;
	struct rd_error err;
	struct rd_material m;
	struct rd_scene *s = NULL;
	struct rd_texture t;
	float pos[3 * NV], nrm[3 * NV], uv[2 * NV], tan[4 * NV];
	uint32_t idx[3 * NT], ti, mat[2];

	if (rd_scene_builder_init(&b, &err))
		return NULL;
	for (int i = 0; i < NV; i++) {
		int x = i % G, y = i / G;
		pos[3 * i] = (float)x + 0.2f * rng_sym(seed);
		pos[3 * i + 1] = (float)y + 0.2f * rng_sym(seed);
		pos[3 * i + 2] = 0.3f * rng_sym(seed);
		rd_vec3 nv = rd_v3_norm(rd_v3(0.5f * rng_sym(seed), 0.5f * rng_sym(seed), 1.0f));
		nrm[3 * i] = nv.x;
		nrm[3 * i + 1] = nv.y;
		nrm[3 * i + 2] = nv.z;
		uv[2 * i] = 3.0f * (float)x / (G - 1) - 1.0f + 0.01f * rng_sym(seed);
		uv[2 * i + 1] = 2.0f * (float)y / (G - 1) + 0.01f * rng_sym(seed);
		tan[4 * i] = 1.0f;
		tan[4 * i + 1] = 0.3f * rng_sym(seed);
		tan[4 * i + 2] = 0.3f * rng_sym(seed);
		tan[4 * i + 3] = rng_next(seed) & 1 ? 1.0f : -1.0f;
	}
	nrm[3 * 10] = nrm[3 * 10 + 1] = nrm[3 * 10 + 2] = 0;
	for (int q = 0, k = 0; q < (G - 1) * (G - 1); q++) {
		uint32_t v0 = (uint32_t)(q % (G - 1) + G * (q / (G - 1)));
		const uint32_t quad[6] = {v0, v0 + 1, v0 + G + 1, v0, v0 + G + 1, v0 + G};
		for (int j = 0; j < 6; j++)
			idx[k++] = quad[j];
	}
	memset(&t, 0, sizeof(t));
	snprintf(t.name, sizeof(t.name), "normals");
	t.width = 7;
	t.height = 5;
	t.rgba8 = rd_malloc(4 * 7 * 5);
	for (int i = 0; t.rgba8 && i < 4 * 7 * 5; i++)
		t.rgba8[i] = (unsigned char)(i % 4 == 2 ? 160 + (int)(rng_next(seed) >> 26)
						      : 64 + (int)(rng_next(seed) >> 25));
	if (rd_scene_builder_add_texture(&b, &t, &ti, &err))
		goto out;
	rd_material_init(&m, "bumpy", RD_MAT_LAMBERT);
	m.tex_normal = ti + 1;
	m.normal_scale = 0.8f;
	if (rd_scene_builder_add_material(&b, &m, &mat[0], &err))
		goto out;
	rd_material_init(&m, "plain", RD_MAT_PLASTIC);
	if (rd_scene_builder_add_material(&b, &m, &mat[1], &err))
		goto out;
	/* for init_material_matches_two_calls (no mesh uses them): a base
	 * colour and a metal/rough map of the normal map's size, a base of
	 * another, materials that read them at the normal map's footprint,
	 * at another size, and a cut-out's at full resolution */
	uint32_t tex_extra[3], mat_extra[4];
	const int ew[3] = {7, 6, 7}, srgb[3] = {1, 1, 0};
	for (int k = 0; k < 3; k++) {
		memset(&t, 0, sizeof(t));
		snprintf(t.name, sizeof(t.name), "extra%d", k);
		t.width = ew[k];
		t.height = 5;
		t.srgb = srgb[k];
		t.rgba8 = rd_malloc((size_t)4 * ew[k] * 5);
		for (int i = 0; t.rgba8 && i < 4 * ew[k] * 5; i++)
			t.rgba8[i] = (unsigned char)(rng_next(seed) >> 24);
		if (rd_scene_builder_add_texture(&b, &t, &tex_extra[k], &err))
			goto out;
	}
	for (int k = 0; k < 4; k++) {
		rd_material_init(&m, "textured", k == 0 ? RD_MAT_LAMBERT : RD_MAT_PBR);
		m.tex_normal = ti + 1;
		m.normal_scale = 0.8f;
		m.tex_base = tex_extra[k == 1 ? 1 : 0] + 1;
		m.metallic = 0.5f;
		m.roughness = 0.6f;
		if (k >= 2)
			m.tex_mr = tex_extra[2] + 1;
		if (k == 2) {
			m.alpha_mode = RD_ALPHA_MASK;
			m.alpha_cutoff = 0.5f;
		}
		if (k == 3) {
			m.tex_emissive = tex_extra[0] + 1;
			m.radiance = rd_v3(2, 3, 4);
		}
		if (rd_scene_builder_add_material(&b, &m, &mat_extra[k], &err))
			goto out;
	}
	if (rd_scene_builder_add_mesh(&b, pos, nrm, uv, tan, NV, idx, NT, mat[0], &err) ||
	    rd_scene_builder_add_mesh(&b, pos, nrm, uv, NULL, NV, idx, NT, mat[0], &err) ||
	    rd_scene_builder_add_mesh(&b, pos, NULL, uv, NULL, NV, idx, NT, mat[0], &err) ||
	    rd_scene_builder_add_mesh(&b, pos, nrm, NULL, NULL, NV, idx, NT, mat[0], &err) ||
	    rd_scene_builder_add_mesh(&b, pos, nrm, uv, tan, NV, idx, NT, mat[1], &err) ||
	    rd_scene_builder_finish(&b, &s, &err))
		s = NULL;
out:
	rd_scene_builder_release(&b);
	return s;
}

static void surface_init_matches_reference(void)
{
	uint32_t seed = 0x2545f491u;
	struct rd_scene *s = shading_scene(&seed);
	long n = 0, bad = 0, back = 0, mapped = 0, inside = 0;
	CHECK(s != NULL);
	if (!s)
		return;
	CHECK(s->ntriangles == 5 * 72);
	for (int i = 0; i < 40000; i++) {
		uint32_t prim = rng_next(&seed) % (uint32_t)s->ntriangles;
		float bu = rng_unit(&seed), bv = rng_unit(&seed);
		if (bu + bv > 1) {
			bu = 1 - bu;
			bv = 1 - bv;
		}
		if (i % 50 == 0) /* vertices and edges */
			bu = (float)(i / 50 % 3) * 0.5f, bv = (float)(i / 150 % 2) * 0.5f;
		rd_vec3 dir = rd_v3_norm(rd_v3(rng_sym(&seed), rng_sym(&seed), rng_sym(&seed)));
		if (i % 7 == 0) /* grazing */
			dir = rd_v3_norm(rd_v3(rng_sym(&seed), rng_sym(&seed), 0.01f * rng_sym(&seed)));
		float cone = i % 3 == 0 ? 0.0f : 0.3f * rng_unit(&seed) * rng_unit(&seed);
		rd_vec3 p = rd_v3(rng_sym(&seed), rng_sym(&seed), rng_sym(&seed));
		const struct rd_material *m = &s->materials[s->tri_material[prim]];
		struct rd_surface got, want;
		memset(&got, 0x5a, sizeof(got));
		memset(&want, 0x5a, sizeof(want));
		rd_surface_init(&got, s, prim, p, bu, bv, dir, cone, m);
		ref_surface_init(&want, s, prim, p, bu, bv, dir, cone, m);
		n++;
		back += !want.front;
		inside += want.inside;
		mapped += m->tex_normal && rd_v3_dot(want.ns, want.ng) < 0.999f;
		if (memcmp(&got, &want, sizeof(got)) != 0 && bad++ < 4)
			printf("  prim %u (%s, flags %u) at (%a, %a), dir (%a %a %a): ns (%a %a %a) "
			       "vs (%a %a %a), t (%a %a %a) vs (%a %a %a)\n",
			       prim, m->name, s->tri_flags[prim], bu, bv, dir.x, dir.y, dir.z,
			       got.ns.x, got.ns.y, got.ns.z, want.ns.x, want.ns.y, want.ns.z,
			       got.t.x, got.t.y, got.t.z, want.t.x, want.t.y, want.t.z);
	}
	if (bad)
		printf("  %ld of %ld surfaces differ from the reference\n", bad, n);
	CHECK(bad == 0);
	/* both sides were hit (inside and outside too), and the normal map
	 * tilted most mapped hits */
	CHECK(back > n / 4 && back < 3 * n / 4);
	CHECK(inside > n / 4 && inside < 3 * n / 4);
	CHECK(mapped > n / 4);
	rd_scene_destroy(s);
}

/* rd_surface_init_material is rd_surface_init then rd_surface_material,
 * bit for bit, for every material of the shading scene: textures read at
 * the normal map's footprint (the same size), at their own (another size),
 * at full resolution (a cut-out's base), metal/rough and emission maps. */
static void init_material_matches_two_calls(void)
{
	uint32_t seed = 0x9e3779b9u;
	struct rd_scene *s = shading_scene(&seed);
	long bad = 0, n = 0, lifted = 0;
	CHECK(s != NULL);
	if (!s)
		return;
	for (int i = 0; i < 20000; i++) {
		uint32_t prim = rng_next(&seed) % (uint32_t)s->ntriangles;
		float bu = rng_unit(&seed), bv = rng_unit(&seed);
		if (bu + bv > 1) {
			bu = 1 - bu;
			bv = 1 - bv;
		}
		rd_vec3 dir = rd_v3_norm(rd_v3(rng_sym(&seed), rng_sym(&seed), rng_sym(&seed)));
		float cone = i % 3 == 0 ? 0.0f : 0.3f * rng_unit(&seed) * rng_unit(&seed);
		rd_vec3 p = rd_v3(rng_sym(&seed), rng_sym(&seed), rng_sym(&seed));
		float ul = rng_unit(&seed);
		for (size_t k = 0; k < s->nmaterials; k++) {
			const struct rd_material *m = &s->materials[k];
			struct rd_surface s1, s2;
			struct rd_bsdf b1, b2;
			rd_vec3 e1, e2;
			float a1, a2;
			memset(&s1, 0x5a, sizeof(s1));
			memset(&s2, 0x5a, sizeof(s2));
			memset(&b1, 0x5a, sizeof(b1));
			memset(&b2, 0x5a, sizeof(b2));
			rd_surface_init(&s1, s, prim, p, bu, bv, dir, cone, m);
			rd_surface_material(&s1, s, m, ul, &b1, &e1, &a1);
			rd_surface_init_material(&s2, s, prim, p, bu, bv, dir, cone, m, ul, &b2, &e2, &a2);
			n++;
			lifted += m->tex_base && s1.uv_fw > 0 && m->alpha_mode != RD_ALPHA_MASK;
			if (memcmp(&s1, &s2, sizeof(s1)) || memcmp(&b1, &b2, sizeof(b1)) ||
			    memcmp(&e1, &e2, sizeof(e1)) || memcmp(&a1, &a2, sizeof(a1)))
				if (bad++ < 4)
					printf("  prim %u, material %s: albedo (%a %a %a) vs (%a %a %a)\n",
					       prim, m->name, b1.albedo.x, b1.albedo.y, b1.albedo.z,
					       b2.albedo.x, b2.albedo.y, b2.albedo.z);
		}
	}
	printf("  %ld of %ld differ; %ld textured with a footprint\n", bad, n, lifted);
	CHECK(bad == 0);
	CHECK(lifted > n / 10);
	rd_scene_destroy(s);
}

/* rd_surface_lambert_tex8 against rd_surface_init_material, bit for bit:
 * groups of eight random hits on every mesh of the shading scene (with and
 * without tangents, normals, uvs), each lane its own Lambert material (a
 * normal map, a normal map and an sRGB base colour of its size, bases of
 * another size in sRGB and linear, a base colour index past the scene's
 * textures), cones from 0 to one that reads the last mip level (and NaN
 * or negative ones, which read level 0), NaN and
 * huge barycentrics (coordinates the lookup sends to (0, 0)) and rays
 * parallel to the surface. A lane is left to the scalar call exactly when
 * its triangle lacks uvs, its normal map lacks tangents, or a texture is
 * not an 8-bit one this path reads. */
static void lambert_tex8_matches_scalar(void)
{
	if (!rd_cpu_has_avx2()) {
		printf("  skipped: no AVX2\n");
		return;
	}
	uint32_t seed = 0x51ed270bu;
	struct rd_scene *s = shading_scene(&seed);
	CHECK(s != NULL);
	if (!s)
		return;
	/* the scene's textures: 0 the 7x5 normal map, then extra0 (7x5 sRGB),
	 * extra1 (6x5 sRGB), extra2 (7x5 linear) */
	struct rd_material lm[6];
	for (int k = 0; k < 6; k++) {
		rd_material_init(&lm[k], "lanes", RD_MAT_LAMBERT);
		lm[k].albedo = rd_v3(0.9f - 0.1f * (float)k, 0.5f, 0.25f + 0.1f * (float)k);
		lm[k].normal_scale = 0.5f + 0.2f * (float)k;
	}
	lm[0].tex_normal = 1;
	lm[1].tex_normal = 1, lm[1].tex_base = 2;
	lm[2].tex_base = 3;
	lm[3].tex_base = 4;
	lm[4].tex_normal = 1, lm[4].tex_base = 4;
	lm[5].tex_base = (uint32_t)s->ntextures + 5; /* not a texture: the scalar call's */
	long lanes = 0, bad = 0, wrong_mask = 0, per_mat[6] = {0}, mips = 0;
	for (int it = 0; it < 6000; it++) {
		uint32_t prim[8];
		const struct rd_material *m[8];
		float bu[8], bv[8], dir[3][8], cw[8], ns[3][8], al[3][8];
		int mk[8];
		for (int l = 0; l < 8; l++) {
			prim[l] = rng_next(&seed) % (uint32_t)s->ntriangles;
			mk[l] = (int)(rng_next(&seed) % 6);
			m[l] = &lm[mk[l]];
			bu[l] = rng_unit(&seed), bv[l] = rng_unit(&seed);
			if (bu[l] + bv[l] > 1)
				bu[l] = 1 - bu[l], bv[l] = 1 - bv[l];
			int odd = (int)(rng_next(&seed) % 40);
			if (odd == 0)
				bu[l] = NAN;
			else if (odd == 1)
				bu[l] = 3e7f; /* u past 2^23 */
			else if (odd == 2)
				bv[l] = -1e30f;
			rd_vec3 d = rd_v3_norm(rd_v3(rng_sym(&seed), rng_sym(&seed), rng_sym(&seed)));
			if (odd == 3) /* along the surface's plane, roughly */
				d = rd_v3_norm(rd_v3(rng_sym(&seed), rng_sym(&seed), 1e-4f * rng_sym(&seed)));
			dir[0][l] = d.x, dir[1][l] = d.y, dir[2][l] = d.z;
			int c = (int)(rng_next(&seed) % 8);
			cw[l] = c == 0 ? 0.0f
			      : c == 1 ? 1e30f
			      : c == 2 ? 3.0f * rng_unit(&seed)
			      : c == 3 ? (it & 1 ? NAN : -0.5f) /* level 0 */
				       : 0.3f * rng_unit(&seed) * rng_unit(&seed);
		}
		memset(ns, 0x5a, sizeof(ns));
		memset(al, 0x5a, sizeof(al));
		unsigned got = rd_surface_lambert_tex8(s, prim, m, bu, bv, (const float(*)[8])dir, cw,
						       ns, al);
		for (int l = 0; l < 8; l++) {
			const struct rd_tri_shade *ts = &s->tri_shade[prim[l]];
			int want = (ts->flags & RD_TRI_UVS) && mk[l] != 5 &&
				   (!m[l]->tex_normal || (ts->flags & RD_TRI_TANGENTS));
			if (want != (int)((got >> l) & 1u)) {
				wrong_mask++;
				continue;
			}
			if (!want)
				continue;
			struct rd_surface sf;
			struct rd_bsdf bsdf;
			rd_vec3 le;
			float alpha;
			rd_surface_init_material(&sf, s, prim[l], rd_v3(0, 0, 0), bu[l], bv[l],
						 rd_v3(dir[0][l], dir[1][l], dir[2][l]), cw[l], m[l], 0.5f,
						 &bsdf, &le, &alpha);
			float w[6] = {sf.ns.x, sf.ns.y, sf.ns.z, bsdf.albedo.x, bsdf.albedo.y,
				      bsdf.albedo.z};
			float g[6] = {ns[0][l], ns[1][l], ns[2][l], al[0][l], al[1][l], al[2][l]};
			lanes++;
			per_mat[mk[l]]++;
			mips += sf.uv_fw * 7.0f >= 2.0f;
			if (memcmp(w, g, sizeof(w)) && bad++ < 4)
				printf("  prim %u material %d: ns (%a %a %a) albedo (%a %a %a), "
				       "scalar ns (%a %a %a) albedo (%a %a %a)\n", prim[l], mk[l], g[0],
				       g[1], g[2], g[3], g[4], g[5], w[0], w[1], w[2], w[3], w[4], w[5]);
		}
	}
	printf("  %ld lanes compared (materials %ld %ld %ld %ld %ld), %ld past level 0; "
	       "%ld differ, %ld left to the wrong path\n", lanes, per_mat[0], per_mat[1],
	       per_mat[2], per_mat[3], per_mat[4], mips, bad, wrong_mask);
	CHECK(bad == 0);
	CHECK(wrong_mask == 0);
	CHECK(lanes > 20000);
	CHECK(mips > lanes / 10);
	for (int k = 0; k < 5; k++)
		CHECK(per_mat[k] > 2000);
	rd_scene_destroy(s);
}

int main(void)
{
	RUN(mip_chain_sizes_and_means);
	RUN(footprint_picks_the_level);
	RUN(shading_record_matches_arrays);
	RUN(surface_footprint_from_cone);
	RUN(lookup_matches_reference);
	RUN(srgb_table_is_the_curve);
	RUN(surface_init_matches_reference);
	RUN(init_material_matches_two_calls);
	RUN(lambert_tex8_matches_scalar);
	TEST_MAIN_END();
}
