/* The Khronos NormalTangentTest model (glTF without a TANGENT attribute, so
 * the frames are generated on import): every normal-mapped quad must shade
 * like the real hemisphere beside it, lit from the light's side, with no
 * seam along the quad's diagonal. Numeric checks on known regions of
 * head-on renders; frames made wrong on purpose must fail them.
 *
 * The model (x in [-1.11, 1.11], y in [-1.2, 0.95], facing +z) holds 3
 * columns (material zones: smooth dielectric, rough dielectric, smooth
 * metal) of 5 pairs. The left cell of a pair is a real hemisphere of radius
 * 0.092 m centred at (col_x, row_y); the right cell, 0.32 m further +x, is
 * a flat 0.3 m quad of two triangles (the diagonal from its lower-right to
 * its upper-left corner) carrying that hemisphere as a normal map, its UV
 * island turned differently in each row. With right frames the two cells
 * of a pair look alike seen head-on. */
#include "../unit/test.h"
#include "core/mem.h"
#include "lib_render.h"

#define MODEL "../../shared/scenes/gltf-normal-tangent-test/NormalTangentTest.gltf"

/* 150 px/m with the image centre on the origin: every tile centre falls
 * on a pixel corner and a hemisphere is 13.8 px in radius */
#define W 344
#define H 288
#define PXM 150.0
#define RAD 0.092 /* hemisphere radius, m */
#define PAIR 0.32 /* mapped cell centre minus real cell centre, m */
#define NTILE 15
#define SPP 4

enum side { LEFT, RIGHT, TOP, BOTTOM, UPPER_LEFT };
static const char *const side_name[5] = {"left", "right", "top", "bottom", "upper left"};
static const double side_dir[5][2] = {
	{-1, 0}, {1, 0}, {0, 1}, {0, -1}, {-0.70710678, 0.70710678}};
/* a two-sided 1-nit rectangle 6 m off to that side, filling nearly the
 * whole half-space of that side, out of the camera's view */
static const char *const side_quad[4] = {
	"[[-6,-30,-40],[-6,30,-40],[-6,30,40],[-6,-30,40]]",
	"[[6,-30,-40],[6,30,-40],[6,30,40],[6,-30,40]]",
	"[[-30,6,-40],[30,6,-40],[30,6,40],[-30,6,40]]",
	"[[-30,-6,-40],[30,-6,-40],[30,-6,40],[-30,-6,40]]",
};
static const double col_x[3] = {-0.96, -0.16, 0.64};
static const double row_y[5] = {0.8, 0.4, 0.0, -0.4, -0.8};

/* Tile k (0..14, column-major) of the unmirrored model: its real cell. */
static double tile_x(int k) { return col_x[k / 5]; }
static double tile_y(int k) { return row_y[k % 5]; }

struct view {
	int back;   /* camera on -z looking +z (world +x on the image's left) */
	int mirror; /* the model placed with scale (-1, 1, 1) */
};

/* --- Scenes --- */

/* The model with its own materials and the area light of side sd (LEFT ..
 * BOTTOM), seen head-on from 40 m: a 2.2 degree field, in which the
 * hemispheres' 8 cm of relief shifts by at most 0.3 px. NULL on failure
 * (printed). */
static struct rd_scene *load_model(int mirror, enum side sd)
{
	char json[2048], path[64];
	struct rd_error err;
	struct rd_scene *s = NULL;
	FILE *f;

	snprintf(json, sizeof(json),
		 "{\"camera\":{\"origin\":[0,0,40],\"target\":[0,0,0],\"up\":[0,1,0],"
		 "\"vfov_deg\":%.9f},\"models\":[{\"file\":\"" MODEL "\"%s}],"
		 "\"lights\":[{\"type\":\"quad\",\"radiance\":[1,1,1],\"two_sided\":true,"
		 "\"quad\":%s}],\"background\":[0,0,0]}",
		 2 * atan(H / PXM / 2 / 40) * 180 / M_PI,
		 mirror ? ",\"transform\":{\"scale\":[-1,1,1]}" : "", side_quad[sd]);
	/* a file in build/, so the model path is relative to build/ */
	snprintf(path, sizeof(path), "build/test_normal_tangent_%d.json", (int)sd);
	f = fopen(path, "w");
	if (!f) {
		printf("  cannot write %s\n", path);
		return NULL;
	}
	fputs(json, f);
	fclose(f);
	if (rd_scene_load(path, &s, &err) != RD_OK)
		printf("  %s\n", err.msg);
	remove(path);
	return s;
}

/* A sun of pi lux (a white Lambert facing it shows 1 nit) 45 degrees off
 * the view axis towards side sd, on the camera's side, as the scene
 * parser makes it. */
static int sun_light(enum side sd, int back, struct rd_light *out)
{
	char json[512];
	struct rd_error err;
	struct rd_scene *s = NULL;
	int rc = -1;
	snprintf(json, sizeof(json),
		 "{\"camera\":{\"origin\":[0,0,1],\"target\":[0,0,0],\"vfov_deg\":10},"
		 "\"materials\":{\"w\":{\"type\":\"lambert\"}},"
		 "\"shapes\":[{\"material\":\"w\",\"triangles\":[[[0,0,0],[1,0,0],[0,1,0]]]}],"
		 "\"lights\":[{\"type\":\"sun\",\"direction\":[%.8f,%.8f,%d],"
		 "\"illuminance_lux\":3.14159265}]}",
		 side_dir[sd][0], side_dir[sd][1], back ? -1 : 1);
	if (rd_scene_parse_json(json, strlen(json), "sun.json", &s, &err) != RD_OK)
		printf("  %s\n", err.msg);
	for (size_t i = 0; s && i < s->nlights; i++)
		if (s->lights[i].kind == RD_LIGHT_SUN) {
			*out = s->lights[i];
			rc = 0;
		}
	rd_scene_destroy(s);
	return rc;
}

/* Frames made wrong on purpose, for the controls: the bitangent reversed
 * (the handedness; a flipped green channel looks the same), the tangent
 * reversed, the frame turned by 90 degrees about the normal, or the
 * upper-right triangle of every mapped quad given its own three vertices
 * with the handedness reversed (that triangle alone mirrored: a seam along
 * the quad's diagonal). */
enum wrong { RIGHT_FRAMES, FLIP_BITANGENT, FLIP_TANGENT, TURN_90, SEAM };

/* The upper-right triangle of mapped cell k: all three vertices within the
 * quad (on z = 0), the centroid above its diagonal; -1 if none. */
static long seam_triangle(const struct rd_scene *s, int k)
{
	double cx = tile_x(k) + PAIR, cy = tile_y(k);
	for (size_t t = 0; t < s->ntriangles; t++) {
		double sx = 0, sy = 0;
		int in = 1;
		for (int c = 0; c < 3; c++) {
			const float *q = s->positions + 3 * s->indices[3 * t + (size_t)c];
			in &= fabs(q[0] - cx) < 0.151 && fabs(q[1] - cy) < 0.151;
			in &= fabs(q[2]) < 1e-3;
			sx += q[0] - cx;
			sy += q[1] - cy;
		}
		if (in && sx + sy > 0)
			return (long)t;
	}
	return -1;
}

/* Applies w to the tangents (x, y, z, sign) of nv vertices. */
static void wrong_frames(float *tan, const float *nrm, size_t nv, enum wrong w)
{
	for (size_t v = 0; v < nv; v++) {
		float *t = tan + 4 * v;
		const float *n = nrm + 3 * v;
		rd_vec3 nn = rd_v3(n[0], n[1], n[2]), tt = rd_v3(t[0], t[1], t[2]);
		rd_vec3 b = rd_v3_scale(rd_v3_cross(nn, tt), t[3]);
		if (w == FLIP_BITANGENT) {
			t[3] = -t[3];
		} else if (w == FLIP_TANGENT) {
			t[0] = -t[0], t[1] = -t[1], t[2] = -t[2], t[3] = -t[3];
		} else if (w == TURN_90) {
			t[0] = b.x, t[1] = b.y, t[2] = b.z;
		}
	}
}

/* The model of src made matte, built anew through the scene builder (no
 * record derived from src can go stale): white Lambert materials keeping
 * only their normal maps, src's non-emitting triangles with frames made
 * wrong by w, src's camera (turned to look from -z when back) and the
 * sun of side sd. Under a sun, direct light on a Lambert surface is
 * nearly noise-free, so the comparisons can be tight. NULL on failure
 * (printed). */
static struct rd_scene *matte(const struct rd_scene *src, enum wrong w, enum side sd, int back)
{
	struct rd_scene_builder b;
	struct rd_error err = {0};
	struct rd_scene *out = NULL;
	struct rd_light sun;
	size_t nv = src->nvertices, nt = src->ntriangles, extra = w == SEAM ? 3 * NTILE : 0;
	float *pos = rd_malloc(3 * (nv + extra) * sizeof(float));
	float *nrm = rd_malloc(3 * (nv + extra) * sizeof(float));
	float *uv = rd_malloc(2 * (nv + extra) * sizeof(float));
	float *tan = rd_malloc(4 * (nv + extra) * sizeof(float));
	uint32_t *idx = rd_malloc(3 * nt * sizeof(uint32_t));
	uint32_t *sub = rd_malloc(3 * nt * sizeof(uint32_t));
	uint32_t *tex_map = rd_calloc(src->ntextures + 1, sizeof(uint32_t));
	enum rd_status st = rd_scene_builder_init(&b, &err);

	if (st || !pos || !nrm || !uv || !tan || !idx || !sub || !tex_map || !src->normals ||
	    !src->uvs || !src->tangents || sun_light(sd, back, &sun)) {
		printf("  matte copy: cannot start (%s)\n", st ? err.msg : "no memory or frames");
		goto out;
	}

	/* Vertices, frames, triangles */
	memcpy(pos, src->positions, 3 * nv * sizeof(float));
	memcpy(nrm, src->normals, 3 * nv * sizeof(float));
	memcpy(uv, src->uvs, 2 * nv * sizeof(float));
	memcpy(tan, src->tangents, 4 * nv * sizeof(float));
	memcpy(idx, src->indices, 3 * nt * sizeof(uint32_t));
	wrong_frames(tan, nrm, nv, w);
	for (int k = 0; w == SEAM && k < NTILE; k++) {
		long t = seam_triangle(src, k);
		if (t < 0) {
			printf("  matte copy: no triangle on mapped cell %d\n", k);
			goto out;
		}
		for (int c = 0; c < 3; c++) {
			size_t from = idx[3 * (size_t)t + (size_t)c], to = nv++;
			memcpy(pos + 3 * to, pos + 3 * from, 3 * sizeof(float));
			memcpy(nrm + 3 * to, nrm + 3 * from, 3 * sizeof(float));
			memcpy(uv + 2 * to, uv + 2 * from, 2 * sizeof(float));
			memcpy(tan + 4 * to, tan + 4 * from, 4 * sizeof(float));
			tan[4 * to + 3] = -tan[4 * to + 3];
			idx[3 * (size_t)t + (size_t)c] = (uint32_t)to;
		}
	}

	/* Materials with their normal maps, each with its triangles */
	for (size_t i = 0; i < src->nmaterials && !st; i++) {
		const struct rd_material *sm = &src->materials[i];
		struct rd_material m;
		uint32_t k;
		size_t n = 0;
		if (rd_v3_maxc(sm->radiance) > 0)
			continue;
		rd_material_init(&m, sm->name, RD_MAT_LAMBERT);
		m.albedo = rd_v3(1, 1, 1);
		m.normal_scale = sm->normal_scale;
		uint32_t tn = sm->tex_normal <= src->ntextures ? sm->tex_normal : 0;
		if (tn && !tex_map[tn]) {
			/* a copy of level 0: the builder owns what it is given */
			const struct rd_texture *from = &src->textures[tn - 1];
			struct rd_texture t;
			size_t bytes = 4 * (size_t)from->width * (size_t)from->height;
			memset(&t, 0, sizeof(t));
			snprintf(t.name, sizeof(t.name), "%s", from->name);
			t.width = from->width;
			t.height = from->height;
			if (from->rgba8 && (t.rgba8 = rd_malloc(bytes)))
				memcpy(t.rgba8, from->rgba8, bytes);
			if (from->rgbaf && (t.rgbaf = rd_malloc(bytes * sizeof(float))))
				memcpy(t.rgbaf, from->rgbaf, bytes * sizeof(float));
			if (!(st = rd_scene_builder_add_texture(&b, &t, &k, &err)))
				tex_map[tn] = k + 1;
		}
		m.tex_normal = tex_map[tn];
		if (st || (st = rd_scene_builder_add_material(&b, &m, &k, &err)))
			break;
		for (size_t t = 0; t < nt; t++)
			if (src->tri_material[t] == i)
				memcpy(sub + 3 * n++, idx + 3 * t, 3 * sizeof(uint32_t));
		if (n)
			st = rd_scene_builder_add_mesh(&b, pos, nrm, uv, tan, nv, sub, n, k, &err);
	}

	/* The sun, the camera */
	if (!st)
		st = rd_scene_builder_add_light(&b, &sun, &err);
	if (!st)
		st = rd_scene_builder_finish(&b, &out, &err);
	if (st)
		printf("  matte copy: %s\n", err.msg);
	if (out) {
		out->camera = src->camera;
		if (back)
			out->camera.origin.z = -out->camera.origin.z;
		out->background = rd_v3(0, 0, 0);
	}
out:
	rd_scene_builder_release(&b);
	rd_free(pos);
	rd_free(nrm);
	rd_free(uv);
	rd_free(tan);
	rd_free(idx);
	rd_free(sub);
	rd_free(tex_map);
	return out;
}

/* Direct light only (max_bounces 0), black background, 2 threads, SPP
 * samples a pixel; checks that no sample was dropped as NaN or Inf and
 * that every pixel is finite. */
static int render(const struct rd_scene *s, struct rt_image *img)
{
	struct rd_render_settings set;
	rd_render_settings_default(&set);
	set.width = W;
	set.height = H;
	set.max_bounces = 0;
	set.seed = 3;
	if (!s || rt_render_scene(s, &set, 2, SPP, img) != 0)
		return -1;
	int bad = 0;
	for (size_t i = 0; i < 3 * (size_t)W * H; i++)
		bad += !isfinite(img->mean[i]);
	CHECK(img->counters.nan_inf_dropped == 0);
	CHECK(bad == 0);
	return 0;
}

/* --- Measurements on an image --- */

static double lum(const struct rt_image *im, int i, int j)
{
	if (i < 0 || j < 0 || i >= H || j >= W)
		return NAN;
	const float *p = im->mean + 3 * ((size_t)i * W + (size_t)j);
	return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
}

/* The pixel whose top-left corner is nearest world (x, y), front view. */
static void world_px(double x, double y, int *i, int *j)
{
	*j = (int)lround(x * PXM + W / 2.0);
	*i = (int)lround(H / 2.0 - y * PXM);
}

/* The squared distance (m^2) of the centre of pixel (I0 + a, J0 + b) from
 * the corner at (I0, J0). */
static double r2(int a, int b)
{
	return ((a + 0.5) * (a + 0.5) + (b + 0.5) * (b + 0.5)) / (PXM * PXM);
}

/* The mean luminance of the half of a cell's disc (r < 0.8 R: the rim
 * left out) towards side sd, beyond 0.25 R from the centre line, over the
 * mean of the opposite half. A lit matte hemisphere gives about 3, a
 * mirror one infinity (it sees the light on one side only), a frame
 * turned by 90 degrees 1 and a mirrored one about 1/3. */
static double lit_ratio(const struct rt_image *im, struct view v, double cx, double cy,
			enum side sd)
{
	double lit = 0, dark = 0;
	int nl = 0, nd = 0, n = (int)(RAD * PXM) + 2, ci, cj;
	world_px(v.back ? -cx : cx, cy, &ci, &cj);
	for (int a = -n; a < n; a++)
		for (int b = -n; b < n; b++) {
			/* world offsets of pixel (ci + a, cj + b) from the centre */
			double x = (b + 0.5) / PXM * (v.back ? -1 : 1), y = -(a + 0.5) / PXM;
			if (x * x + y * y > 0.64 * RAD * RAD)
				continue;
			double pr = x * side_dir[sd][0] + y * side_dir[sd][1];
			if (pr > 0.25 * RAD) {
				lit += lum(im, ci + a, cj + b);
				nl++;
			} else if (pr < -0.25 * RAD) {
				dark += lum(im, ci + a, cj + b);
				nd++;
			}
		}
	return (lit / nl) / (dark / nd);
}

/* Sum |mapped - real| / sum real over the discs (r < 0.7 R) of a pair,
 * pixel for pixel, front view. */
static double pattern_diff(const struct rt_image *im, double mx, double rx, double cy)
{
	int mi, mj, ri, rj, n = (int)(RAD * PXM) + 1;
	double d = 0, r = 0;
	world_px(mx, cy, &mi, &mj);
	world_px(rx, cy, &ri, &rj);
	for (int a = -n; a < n; a++)
		for (int b = -n; b < n; b++) {
			if (r2(a, b) > 0.49 * RAD * RAD)
				continue;
			double lr = lum(im, ri + a, rj + b);
			d += fabs(lum(im, mi + a, mj + b) - lr);
			r += lr;
		}
	return d / r;
}

/* The seam statistic of a straight line through a cell centre (a pixel
 * corner), front view. At each position along the line within 0.7 R, the
 * step across it J = 1.5 (I[+1] - I[-1]) - 0.5 (I[+3] - I[-3]) from the
 * pixels at perpendicular offsets -3, -1, +1, +3 (each wholly on one side
 * of the line): 0 for any linear or quadratic profile, the step's height
 * for a step. Returns the mean of |J| along the line over the disc's mean
 * (r < 0.8 R); the mean of |J| rather than of J because a mirrored frame's
 * step changes sign along the line. down_right: the line runs down-right
 * on the image (world (1, -1): the quad's triangle edge), else up-right. */
static double seam_stat(const struct rt_image *im, double cx, double cy, int down_right)
{
	int I0, J0, n = (int)(RAD * PXM) + 2, smax = (int)(0.7 * RAD * PXM * sqrt(2.0));
	double tot = 0, sj = 0;
	int ntot = 0, nj = 0;
	world_px(cx, cy, &I0, &J0);
	for (int a = -n; a < n; a++)
		for (int b = -n; b < n; b++)
			if (r2(a, b) <= 0.64 * RAD * RAD) {
				tot += lum(im, I0 + a, J0 + b);
				ntot++;
			}
	/* pixel (I0 + a, J0 + b): across a down-right line m = b - a, along
	 * it s = a + b + 1; across an up-right line m = a + b + 1, along s = b - a */
	for (int s = -smax; s <= smax; s += 2) {
		double I[4];
		for (int q = 0; q < 4; q++) {
			int m = 2 * q - 3, a, b;
			if (down_right) {
				a = (s - 1 - m) / 2;
				b = (s - 1 + m) / 2;
			} else {
				a = (m - 1 - s) / 2;
				b = (m - 1 + s) / 2;
			}
			I[q] = lum(im, I0 + a, J0 + b);
		}
		sj += fabs(1.5 * (I[2] - I[1]) - 0.5 * (I[3] - I[0]));
		nj++;
	}
	return sj / nj / (tot / ntot);
}

/* --- What every case measures, and the tolerances --- */

struct tile_stats {
	double real_ratio[NTILE], mapped_ratio[NTILE]; /* lit_ratio */
	double diff[NTILE];   /* pattern_diff, front view */
	double seam[NTILE];   /* seam_stat on the quad's diagonal */
	double across[NTILE]; /* seam_stat on the other diagonal: no edge there */
};

static void measure(const struct rt_image *im, struct view v, enum side sd, struct tile_stats *t)
{
	double sx = v.mirror ? -1 : 1;
	for (int k = 0; k < NTILE; k++) {
		double rx = sx * tile_x(k), mx = sx * (tile_x(k) + PAIR), y = tile_y(k);
		t->real_ratio[k] = lit_ratio(im, v, rx, y, sd);
		t->mapped_ratio[k] = lit_ratio(im, v, mx, y, sd);
		t->diff[k] = t->seam[k] = t->across[k] = 0;
		if (v.back)
			continue;
		t->diff[k] = pattern_diff(im, mx, rx, y);
		/* mirrored, the triangle edge runs up-right */
		t->seam[k] = seam_stat(im, mx, y, !v.mirror);
		t->across[k] = seam_stat(im, mx, y, v.mirror);
	}
}

static double lowest(const double *a)
{
	double w = INFINITY;
	for (int k = 0; k < NTILE; k++)
		w = fmin(w, a[k]);
	return w;
}

static double highest(const double *a)
{
	double w = -INFINITY;
	for (int k = 0; k < NTILE; k++)
		w = fmax(w, a[k]);
	return w;
}

/* How many of the tiles' values fail "at least lim" (NaN fails). */
static int below(const double *a, double lim)
{
	int n = 0;
	for (int k = 0; k < NTILE; k++)
		n += !(a[k] >= lim);
	return n;
}

/* How many fail "at most lim" (NaN fails). */
static int above(const double *a, double lim)
{
	int n = 0;
	for (int k = 0; k < NTILE; k++)
		n += !(a[k] <= lim);
	return n;
}

static void print_ratios(const char *what, const struct tile_stats *t)
{
	printf("  %s: lit-side / far-side ratio by column, real | mapped\n", what);
	for (int c = 0; c < 3; c++) {
		printf("   ");
		for (int r = 0; r < 5; r++)
			printf(" %5.2f", t->real_ratio[5 * c + r]);
		printf("  |");
		for (int r = 0; r < 5; r++)
			printf(" %5.2f", t->mapped_ratio[5 * c + r]);
		printf("\n");
	}
}

/* Tolerances, from the values printed by passing runs (seeds 3, 11, 12,
 * 13) and by the controls (wrong_frames_fail):
 * - lit ratio: matte tiles measure 2.7 to 4.1 (model materials, area
 *   light, 4 spp: the noise moves a ratio by about 0.1) and 3.0 to 3.4
 *   (matte, sun); metal ones are infinite. 2 is far below those and far
 *   above the 1 of a frame turned by 90 degrees and the 0.3 of a reversed
 *   one (a reversed axis at 45 degrees to the light still gives at most
 *   1.8).
 * - pattern difference: 0.004 to 0.032 (the real hemisphere is tessellated
 *   and a little flattened, the 8-bit map an approximation of it); wrong
 *   frames give 0.3 or more (0.16 or more for one triangle mirrored).
 * - seam: at most 0.021 on every line, the triangle edge and the other
 *   diagonal alike (pixel noise at 4 spp and the profile's cubic term);
 *   one triangle mirrored gives 0.085 to 0.66 on the edge, and 0.029 on
 *   the other diagonal, which crosses the seam at the centre. */
#define MIN_RATIO 2.0
#define MAX_DIFF 0.08
#define MAX_SEAM 0.045

/* A front view's checks: every tile lit from the light's side, and for a
 * matte render each mapped cell like its real one with no seam. */
static void check_front(const struct tile_stats *t, int matte_render)
{
	CHECK(below(t->real_ratio, MIN_RATIO) == 0);
	CHECK(below(t->mapped_ratio, MIN_RATIO) == 0);
	if (!matte_render)
		return;
	CHECK(above(t->diff, MAX_DIFF) == 0);
	CHECK(above(t->seam, MAX_SEAM) == 0);
	CHECK(above(t->across, MAX_SEAM) == 0);
}

/* --- Cases --- */

static struct rd_scene *model; /* own materials, light on the left */

/* The model's own materials (both dielectric zones and the metal one) lit
 * by an area light on the left, on the right, then above: every real and
 * every mapped tile is brighter on the light's side. Lighting opposite
 * sides in turn is what shows that the light, not the texture, makes the
 * bright side: a tile bright on one side whatever the light fails for the
 * opposite light. */
static void lit_from_the_light_side(void)
{
	static const enum side sides[3] = {LEFT, RIGHT, TOP};
	struct view v = {0, 0};
	for (int k = 0; k < 3; k++) {
		struct rd_scene *s = k == 0 ? model : load_model(0, sides[k]);
		struct rt_image img;
		struct tile_stats t;
		if (render(s, &img) != 0) {
			CHECK(0);
		} else {
			char what[64];
			measure(&img, v, sides[k], &t);
			snprintf(what, sizeof(what), "area light %s", side_name[sides[k]]);
			print_ratios(what, &t);
			check_front(&t, 0);
			rt_image_release(&img);
		}
		if (s != model)
			rd_scene_destroy(s);
	}
}

/* The matte model under a sun from each side in turn: the same lit-side
 * check, then each mapped cell against its real neighbour pixel for
 * pixel, and no seam on the quad's diagonal. */
static void mapped_cells_match_geometry(void)
{
	struct view v = {0, 0};
	for (int sd = LEFT; sd <= BOTTOM; sd++) {
		struct rd_scene *s = model ? matte(model, RIGHT_FRAMES, (enum side)sd, 0) : NULL;
		struct rt_image img;
		struct tile_stats t;
		if (render(s, &img) != 0) {
			CHECK(0);
		} else {
			measure(&img, v, (enum side)sd, &t);
			printf("  sun %s: ratio >= %.2f real, %.2f mapped; difference <= %.3f; "
			       "seam <= %.3f (other diagonal <= %.3f)\n",
			       side_name[sd], lowest(t.real_ratio), lowest(t.mapped_ratio),
			       highest(t.diff), highest(t.seam), highest(t.across));
			check_front(&t, 1);
			rt_image_release(&img);
		}
		rd_scene_destroy(s);
	}
}

/* The model placed mirrored (scale -1 in x), under a sun from the upper
 * left (which shows an error of either axis): the frames must follow the
 * transform, handedness included. */
static void mirrored_instance(void)
{
	struct view v = {0, 1};
	struct rd_scene *raw = load_model(1, LEFT);
	struct rd_scene *s = raw ? matte(raw, RIGHT_FRAMES, UPPER_LEFT, 0) : NULL;
	struct rt_image img;
	struct tile_stats t;
	rd_scene_destroy(raw);
	if (render(s, &img) != 0) {
		CHECK(0);
	} else {
		measure(&img, v, UPPER_LEFT, &t);
		printf("  mirrored, sun upper left: ratio >= %.2f real, %.2f mapped; "
		       "difference <= %.3f; seam <= %.3f\n",
		       lowest(t.real_ratio), lowest(t.mapped_ratio), highest(t.diff),
		       highest(t.seam));
		check_front(&t, 1);
		rt_image_release(&img);
	}
	rd_scene_destroy(s);
}

/* Seen from behind (the material is double-sided) the hemispheres are
 * bowls: lit from the upper left, a bowl is bright on its far, lower-right
 * side, so both cells of a pair measure a lit ratio well below 1 (the
 * real bowl also shades itself: near 0; a mapped one about 1/3). glTF
 * reverses the whole frame on a back face (the mapped normal is negated),
 * and shading in render/surface.c reverses only the normal and the
 * bitangent: the tangent's component keeps its front-side sign, so the
 * mapped cells come out lit from the wrong side. Until that is fixed this
 * case checks that the fault is still there (and fails, saying so, once
 * it is gone: then set BACK_FACES_FIXED to 1). */
#define BACK_FACES_FIXED 1
#define MAX_BACK_RATIO 0.5

static void back_faces_look_concave(void)
{
	struct view v = {1, 0};
	struct rd_scene *s = model ? matte(model, RIGHT_FRAMES, UPPER_LEFT, 1) : NULL;
	struct rt_image img;
	struct tile_stats t;
	if (render(s, &img) != 0) {
		CHECK(0);
	} else {
		measure(&img, v, UPPER_LEFT, &t);
		print_ratios("back, sun upper left", &t);
		CHECK(above(t.real_ratio, MAX_BACK_RATIO) == 0);
		int wrong = above(t.mapped_ratio, MAX_BACK_RATIO);
		if (BACK_FACES_FIXED) {
			CHECK(wrong == 0);
		} else {
			printf("  known fault: %d of %d mapped cells lit from the wrong side on "
			       "back faces\n",
			       wrong, NTILE);
			if (wrong == 0)
				printf("  back faces are right now: set BACK_FACES_FIXED to 1\n");
			CHECK(wrong > 0);
		}
		rt_image_release(&img);
	}
	rd_scene_destroy(s);
}

/* --- Controls --- */

/* Every wrong frame must fail the checks above on every mapped cell
 * while the real cells, whose normal map is flat, keep passing: so the
 * checks can fail, and the values printed show by how much. */
static void wrong_frames_fail(void)
{
	static const struct {
		enum wrong w;
		enum side sd;
		const char *name;
	} ctl[] = {
		{FLIP_BITANGENT, TOP, "bitangent reversed"},
		{FLIP_TANGENT, LEFT, "tangent reversed"},
		{TURN_90, LEFT, "frame turned 90 degrees"},
		{SEAM, TOP, "one triangle mirrored"},
	};
	struct view v = {0, 0};
	for (size_t c = 0; c < sizeof(ctl) / sizeof(ctl[0]); c++) {
		struct rd_scene *s = model ? matte(model, ctl[c].w, ctl[c].sd, 0) : NULL;
		struct rt_image img;
		struct tile_stats t;
		if (render(s, &img) != 0) {
			CHECK(0);
			rd_scene_destroy(s);
			continue;
		}
		measure(&img, v, ctl[c].sd, &t);
		printf("  %s, sun %s: mapped ratio %.2f .. %.2f, difference >= %.3f, "
		       "seam %.3f .. %.3f (other diagonal <= %.3f)\n",
		       ctl[c].name, side_name[ctl[c].sd], lowest(t.mapped_ratio),
		       highest(t.mapped_ratio), lowest(t.diff), lowest(t.seam), highest(t.seam),
		       highest(t.across));
		CHECK(below(t.real_ratio, MIN_RATIO) == 0);
		if (ctl[c].w == SEAM) {
			CHECK(above(t.seam, MAX_SEAM) == NTILE);
			CHECK(above(t.across, MAX_SEAM) == 0);
		} else {
			CHECK(below(t.mapped_ratio, MIN_RATIO) == NTILE);
			CHECK(above(t.diff, MAX_DIFF) == NTILE);
		}
		rt_image_release(&img);
		rd_scene_destroy(s);
	}
}

int main(void)
{
	model = load_model(0, LEFT);
	if (!model)
		printf("  cannot load %s\n", MODEL);
	RUN(lit_from_the_light_side);
	RUN(mapped_cells_match_geometry);
	RUN(mirrored_instance);
	RUN(back_faces_look_concave);
	RUN(wrong_frames_fail);
	rd_scene_destroy(model);
	TEST_MAIN_END();
}
