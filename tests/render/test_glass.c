/* Closed glass, rendered: rays enter it and leave it. A ray leaving glass
 * meets the interface of relative index 1 / ior, and past the critical
 * angle it is reflected whole (total internal reflection). Each case has
 * an exact answer:
 * - a closed cube of lossless smooth glass in a uniform white background
 *   (the glass furnace): every path ends in the background with weight 1,
 *   so every pixel is 1 (the bug this guards against gave 0.23: exits
 *   treated as entries lose a factor 1 / ior^2 and never reflect whole);
 * - a camera inside a glass slab looking up at a 1-nit light: below the
 *   critical angle ior^2 T / (1 - F^2) (T = 1 - F through the top face,
 *   F^2 for each round trip between the faces), past it exactly 0. */
#include <math.h>
#include <stdlib.h>

#include "../unit/test.h"
#include "core/pool.h"
#include "lib_render.h"
#include "render/spectral.h"
#include "scene/accel.h"
#include "scene/scene.h"

#define IOR 1.5

/* The six outward-facing quads of the cube [-1, 1]^3 as JSON: face
 * (axis a, side s) spans u = e(a+1), v = e(a+2), so (c1 - c0) x (c2 - c0)
 * = 4 u x v = 4 e(a), reversed for the negative side. */
static void cube_quads(char *out, size_t size)
{
	size_t n = 0;
	n += (size_t)snprintf(out + n, size - n, "[");
	for (int a = 0; a < 3; a++)
		for (int s = -1; s <= 1; s += 2) {
			int u = (a + 1) % 3, v = (a + 2) % 3;
			const int su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
			n += (size_t)snprintf(out + n, size - n, "%s[", a || s > 0 ? "," : "");
			for (int k = 0; k < 4; k++) {
				int c = s > 0 ? k : (4 - k) % 4, p[3];
				p[a] = s;
				p[u] = su[c];
				p[v] = sv[c];
				n += (size_t)snprintf(out + n, size - n, "%s[%d,%d,%d]", k ? "," : "", p[0],
						      p[1], p[2]);
			}
			n += (size_t)snprintf(out + n, size - n, "]");
		}
	snprintf(out + n, size - n, "]");
}

static struct rd_scene *parse(const char *json)
{
	struct rd_scene *s = NULL;
	struct rd_error err = {0};
	if (rd_scene_parse_json(json, strlen(json), "glass", &s, &err))
		printf("  scene: %s\n", err.msg);
	return s;
}

/* The glass cube seen obliquely (three faces and its silhouette) in a
 * white background, material `mat` (JSON). */
static struct rd_scene *glass_cube(const char *mat)
{
	char quads[1024], json[2048];
	cube_quads(quads, sizeof(quads));
	snprintf(json, sizeof(json),
		 "{\"camera\": {\"origin\": [3, 2.5, 4], \"target\": [0, 0, 0], \"vfov_deg\": 40},"
		 " \"materials\": {\"g\": %s},"
		 " \"shapes\": [{\"material\": \"g\", \"quads\": %s}],"
		 " \"background\": [1, 1, 1]}",
		 mat, quads);
	return parse(json);
}

static void settings(struct rd_render_settings *s, int rr)
{
	rd_render_settings_default(s);
	s->width = s->height = 24;
	s->max_bounces = 512;
	s->rr_depth = rr ? 3 : -1;
}

/* Smooth glass: no roulette, so a pixel's samples are each exactly 1
 * (to float rounding) unless a path outlasts 512 bounces (a grazing
 * entry can reflect whole many times before it leaves: such a path
 * gives 0, so a pixel may lose 1/spp; none is allowed above 1). */
static void smooth_furnace(const char *mat)
{
	struct rd_scene *scene = glass_cube(mat);
	struct rd_render_settings s;
	struct rt_image img;
	CHECK(scene != NULL);
	if (!scene)
		return;
	settings(&s, 0);
	CHECK(rt_render_scene(scene, &s, 2, 64, &img) == 0);
	if (img.mean) {
		int n = img.width * img.height;
		double lo = INFINITY, hi = -INFINITY, sum = 0;
		for (int i = 0; i < 3 * n; i++) {
			lo = fmin(lo, img.mean[i]);
			hi = fmax(hi, img.mean[i]);
			sum += img.mean[i];
		}
		printf("  pixels %.6f .. %.6f, mean %.6f (expect 1)\n", lo, hi, sum / (3 * n));
		CHECK(hi <= 1.0 + 1e-4);
		CHECK(lo >= 1.0 - 2.0 / 64 - 1e-4);
		CHECK(fabs(sum / (3 * n) - 1.0) < 1e-3);
		CHECK(img.counters.nan_inf_dropped == 0);
	}
	rt_image_release(&img);
	rd_scene_destroy(scene);
}

static void furnace_smooth_dielectric(void)
{
	smooth_furnace("{\"type\": \"dielectric\", \"ior\": 1.5, \"roughness\": 0}");
}

/* glTF transmission 1 with no metal: the PBR material's glass lobe alone */
static void furnace_pbr_transmission(void)
{
	smooth_furnace("{\"type\": \"pbr\", \"albedo\": [1, 1, 1], \"metallic\": 0, "
		       "\"roughness\": 0, \"transmission\": 1, \"ior\": 1.5}");
}

/* The spectral renderer refracts through the same interfaces: its glass
 * furnace is 1 too (the white background uplifts to a flat spectrum of
 * 1, so every path carries 1 at its wavelengths). */
static void furnace_spectral(void)
{
	struct rd_scene *scene = glass_cube("{\"type\": \"dielectric\", \"ior\": 1.5, "
					    "\"roughness\": 0}");
	struct rd_error err = {0};
	struct rd_rtdevice *dev = NULL;
	struct rd_accel *accel = NULL;
	struct rd_pool *pool = NULL;
	struct rd_spectral *sp = NULL;
	struct rd_spectral_settings ss;
	CHECK(scene != NULL);
	if (!scene)
		return;
	rd_spectral_settings_default(&ss);
	ss.width = ss.height = 24;
	ss.max_bounces = 512;
	ss.rr_depth = -1;
	if (rd_rtdevice_create(&dev, 2, &err) || rd_accel_build(dev, scene, &accel, &err) ||
	    rd_pool_create(&pool, 2, &err) || rd_spectral_create(&sp, scene, accel, &ss, &err)) {
		printf("  spectral setup failed: %s\n", err.msg);
		CHECK(0);
	} else {
		rd_spectral_render(sp, pool, 16);
		size_t n = (size_t)ss.width * (size_t)ss.height;
		float *mean = malloc(3 * n * sizeof(float));
		CHECK(mean != NULL);
		if (mean) {
			rd_accum_mean(rd_spectral_accum(sp), mean);
			double lo = INFINITY, hi = -INFINITY, sum = 0;
			for (size_t i = 0; i < 3 * n; i++) {
				lo = fmin(lo, mean[i]);
				hi = fmax(hi, mean[i]);
				sum += mean[i];
			}
			printf("  pixels %.5f .. %.5f, mean %.6f (expect 1)\n", lo, hi, sum / (double)(3 * n));
			/* a pixel's few wavelengths scatter its colour (about
			 * 5 % here); the image mean of 24 x 24 x 16 paths is
			 * white to about 1e-3 (the bug: 0.23) */
			CHECK(fabs(sum / (double)(3 * n) - 1.0) < 5e-3);
		}
		free(mean);
		CHECK(rd_spectral_dropped(sp) == 0);
	}
	rd_spectral_destroy(sp);
	rd_pool_destroy(pool);
	rd_accel_release(accel);
	rd_rtdevice_destroy(dev);
	rd_scene_destroy(scene);
}

/* Rough glass loses what single-scattering microfacets lose (a few per
 * cent at roughness 0.3) and never gains: the image mean is at most 1 (z
 * < 4.4, two-sided 1e-5) and above 0.9. */
static void furnace_rough_dielectric(void)
{
	struct rd_scene *scene = glass_cube("{\"type\": \"dielectric\", \"ior\": 1.5, "
					    "\"roughness\": 0.3}");
	struct rd_render_settings s;
	struct rt_image img;
	CHECK(scene != NULL);
	if (!scene)
		return;
	settings(&s, 1);
	CHECK(rt_render_scene(scene, &s, 2, 64, &img) == 0);
	if (img.mean) {
		double m, se;
		rt_image_channel_mean(&img, 0, &m, &se);
		printf("  mean %.5f +- %.5f (at most 1)\n", m, se);
		CHECK(m < 1.0 + 4.4 * se);
		CHECK(m > 0.9);
	}
	rt_image_release(&img);
	rd_scene_destroy(scene);
}

/* Fresnel reflectance of unpolarised light from inside glass (relative
 * index 1 / n) at internal angle cos ci; 1 past the critical angle. */
static double fresnel_inside(double ci, double n)
{
	double st = n * sqrt(1 - ci * ci);
	if (st >= 1)
		return 1;
	double ct = sqrt(1 - st * st), e = 1 / n;
	double rs = (ci - e * ct) / (ci + e * ct), rp = (e * ci - ct) / (e * ci + ct);
	return 0.5 * (rs * rs + rp * rp);
}

/* scene with its glass triangles' winding reversed (triangle normals
 * pointing in) and outward vertex normals given instead: the same
 * materials, camera and lights (emitters as they were). Consumes scene. */
static struct rd_scene *glass_reversed(struct rd_scene *scene)
{
	struct rd_scene_builder b;
	struct rd_error err = {0};
	struct rd_scene *out = NULL;
	int ok = rd_scene_builder_init(&b, &err) == RD_OK;
	if (ok) {
		b.scene->camera = scene->camera;
		b.scene->background = scene->background;
	}
	for (size_t i = 0; ok && i < scene->nmaterials; i++) {
		uint32_t index;
		ok = rd_scene_builder_add_material(&b, &scene->materials[i], &index, &err) == RD_OK &&
		     index == i;
	}
	for (size_t t = 0; ok && t < scene->ntriangles; t++) {
		uint32_t m = scene->tri_material[t];
		float pos[9], nrm[9];
		const uint32_t idx[3] = {0, 1, 2};
		rd_vec3 n = scene->tri_normal[t];
		int glass = scene->materials[m].type == RD_MAT_DIELECTRIC;
		for (int k = 0; k < 3; k++) {
			uint32_t v = scene->indices[3 * t + (size_t)(glass && k ? 3 - k : k)];
			memcpy(pos + 3 * k, scene->positions + 3 * (size_t)v, 3 * sizeof(float));
			nrm[3 * k] = n.x, nrm[3 * k + 1] = n.y, nrm[3 * k + 2] = n.z;
		}
		ok = rd_scene_builder_add_mesh(&b, pos, glass ? nrm : NULL, NULL, NULL, 3, idx, 1, m,
					       &err) == RD_OK;
	}
	ok = ok && rd_scene_builder_finish(&b, &out, &err) == RD_OK;
	if (!ok)
		printf("  builder: %s\n", err.msg);
	rd_scene_builder_release(&b);
	rd_scene_destroy(scene);
	return out;
}

/* The camera 0.5 m deep in a 1 m glass slab (200 m wide), looking up at
 * deg from the normal through a 0.5 degree field of view, a 1-nit light
 * of 120 x 120 m 5 m above the slab, nothing else. reversed: the slab's
 * winding reversed, its outside given by vertex normals (glass_reversed). */
static void slab(double deg, int reversed, double *mean, double *se)
{
	double t = deg * M_PI / 180;
	char json[2048];
	snprintf(json, sizeof(json),
		 "{\"camera\": {\"origin\": [0, -0.5, 0], \"target\": [%.17g, %.17g, 0],"
		 " \"up\": [0, 0, 1], \"vfov_deg\": 0.5},"
		 " \"materials\": {\"g\": {\"type\": \"dielectric\", \"ior\": 1.5, \"roughness\": 0}},"
		 " \"shapes\": [{\"material\": \"g\", \"quads\": ["
		 "[[-100,0,-100],[-100,0,100],[100,0,100],[100,0,-100]],"
		 "[[-100,-1,-100],[100,-1,-100],[100,-1,100],[-100,-1,100]],"
		 "[[-100,-1,-100],[-100,-1,100],[-100,0,100],[-100,0,-100]],"
		 "[[100,-1,-100],[100,0,-100],[100,0,100],[100,-1,100]],"
		 "[[-100,-1,-100],[-100,0,-100],[100,0,-100],[100,-1,-100]],"
		 "[[-100,-1,100],[100,-1,100],[100,0,100],[-100,0,100]]]}],"
		 " \"lights\": [{\"type\": \"quad\", \"radiance_nits\": 1,"
		 " \"quad\": [[-60,5,-60],[60,5,-60],[60,5,60],[-60,5,60]]}]}",
		 sin(t), cos(t) - 0.5);
	struct rd_scene *scene = parse(json);
	struct rd_render_settings s;
	struct rt_image img;
	if (scene && reversed) {
		scene = glass_reversed(scene);
		/* the winding really is reversed: the top face's normal points down */
		for (size_t k = 0; scene && k < scene->ntriangles; k++)
			if (scene->materials[scene->tri_material[k]].type == RD_MAT_DIELECTRIC &&
			    scene->positions[3 * scene->indices[3 * k] + 1] == 0 &&
			    scene->positions[3 * scene->indices[3 * k + 1] + 1] == 0 &&
			    scene->positions[3 * scene->indices[3 * k + 2] + 1] == 0)
				CHECK(scene->tri_normal[k].y < -0.99f);
	}
	*mean = NAN;
	*se = 0;
	CHECK(scene != NULL);
	if (!scene)
		return;
	settings(&s, 0);
	s.width = s.height = 16;
	s.max_bounces = 64;
	CHECK(rt_render_scene(scene, &s, 2, 64, &img) == 0);
	if (img.mean)
		rt_image_channel_mean(&img, 1, mean, se);
	rt_image_release(&img);
	rd_scene_destroy(scene);
}

/* Below the critical angle (41.8 degrees): n^2 T / (1 - F^2) within 4.4
 * standard errors (two-sided 1e-5) and 1 %; the rays' spread of 0.25
 * degrees moves F by under 1e-3 at 30 degrees. */
static void exit_below_critical(int reversed)
{
	const double deg[2] = {0, 30};
	for (int i = 0; i < 2; i++) {
		double m, se, f = fresnel_inside(cos(deg[i] * M_PI / 180), IOR);
		double want = IOR * IOR * (1 - f) / (1 - f * f);
		slab(deg[i], reversed, &m, &se);
		printf("  %2.0f deg: %.5f +- %.5f, expect %.5f (F %.4f)\n", deg[i], m, se, want, f);
		CHECK(fabs(m - want) < 4.4 * se + 1e-9);
		CHECK(fabs(m - want) < 0.01 * want);
	}
}
static void slab_exit_below_critical(void) { exit_below_critical(0); }

/* Past it every path stays in the slab, or leaves by its far side, which
 * sees no light: exactly 0 */
static void total_internal_reflection(int reversed)
{
	const double deg[2] = {45, 60};
	for (int i = 0; i < 2; i++) {
		double m, se;
		slab(deg[i], reversed, &m, &se);
		printf("  %2.0f deg: %.6f (expect exactly 0)\n", deg[i], m);
		CHECK(m == 0);
	}
}
static void slab_total_internal_reflection(void) { total_internal_reflection(0); }

/* Which side is out comes from the vertex normals where the mesh has
 * them: the slab wound inside out but with outward vertex normals gives
 * the same answers (with the triangle normals' side it would be a slab
 * of index 1 / 1.5, which has no critical angle from inside). */
static void slab_outside_from_vertex_normals(void)
{
	exit_below_critical(1);
	total_internal_reflection(1);
}

int main(void)
{
	RUN(furnace_smooth_dielectric);
	RUN(furnace_pbr_transmission);
	RUN(furnace_rough_dielectric);
	RUN(furnace_spectral);
	RUN(slab_exit_below_critical);
	RUN(slab_total_internal_reflection);
	RUN(slab_outside_from_vertex_normals);
	TEST_MAIN_END();
}
