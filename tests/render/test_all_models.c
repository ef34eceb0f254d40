/* Every model file in ../shared/scenes (OBJ, PLY, glTF, .glb, each maybe
 * .gz) loads as SCENE, with its default camera and light rig where it has
 * none, and renders without a NaN or infinite sample: the renderer drops
 * such samples and counts them (nan_inf_dropped must stay 0), and every
 * pixel's mean must be finite and >= 0. The image must not be black (the
 * camera frames the model and something lights it). Bounded: 32x32 at 4
 * spp each. */
#include <dirent.h>
#include <math.h>
#include <stdlib.h>
#include <sys/stat.h>

#include "../unit/test.h"
#include "lib_render.h"
#include "scene/scene_int.h"

#define SCENES "../shared/scenes"
#define MAX_FILES 256

static int nfiles;
static char *files[MAX_FILES];

static int by_name(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The model files under dir, recursively */
static void walk(const char *dir, int depth)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	if (!d || depth > 4) {
		if (d)
			closedir(d);
		return;
	}
	while ((e = readdir(d)) && nfiles < MAX_FILES) {
		char path[4096];
		struct stat sb;
		if (e->d_name[0] == '.')
			continue;
		snprintf(path, sizeof(path), "%s/%s", dir, e->d_name);
		if (stat(path, &sb) != 0)
			continue;
		if (S_ISDIR(sb.st_mode))
			walk(path, depth + 1);
		else if (S_ISREG(sb.st_mode) && rd_scene__model_format(path) != RD_MODEL_NONE)
			files[nfiles++] = strdup(path);
	}
	closedir(d);
}

static void every_model_renders_finite(void)
{
	walk(SCENES, 0);
	qsort(files, (size_t)nfiles, sizeof(files[0]), by_name);
	printf("  %d model files under %s\n", nfiles, SCENES);
	/* the 20 of the shared set: Cornell boxes, glTF samples, Sponza, the
	 * bunny's four resolutions */
	CHECK(nfiles >= 20);
	for (int k = 0; k < nfiles; k++) {
		struct rd_scene *s = NULL;
		struct rd_error err;
		if (rd_scene_load(files[k], &s, &err) != RD_OK) {
			printf("  %s: %s\n", files[k], err.msg);
			CHECK(0);
			continue;
		}
		struct rd_render_settings set;
		struct rt_image img;
		rd_render_settings_default(&set);
		set.width = set.height = 32;
		if (rt_render_scene(s, &set, 2, 4, &img)) {
			CHECK(0);
			rd_scene_destroy(s);
			continue;
		}
		size_t bad = 0;
		double sum = 0;
		for (int i = 0; i < 3 * img.width * img.height; i++) {
			float v = img.mean[i];
			bad += !(isfinite(v) && v >= 0);
			sum += isfinite(v) ? v : 0;
		}
		const char *name = strrchr(files[k], '/') + 1;
		printf("  %-32s %7zu triangles, %5zu lights, %zu warnings: mean %.4g, %llu dropped, "
		       "%zu bad pixels\n",
		       name, s->ntriangles, s->nlights, s->nwarnings, sum / (3.0 * img.width * img.height),
		       (unsigned long long)img.counters.nan_inf_dropped, bad);
		CHECK(img.counters.nan_inf_dropped == 0);
		CHECK(bad == 0);
		CHECK(sum > 0);
		rt_image_release(&img);
		rd_scene_destroy(s);
	}
	for (int k = 0; k < nfiles; k++)
		free(files[k]);
}

int main(void)
{
	RUN(every_model_renders_finite);
	TEST_MAIN_END();
}
