/* Confining a scene's files to a root (scene.c rd_scene__inside,
 * rd_scene__fopen_inside, rd_scene_load_confined): the lexical and the
 * resolved checks, the check of the file opened, and that
 * the same scene file loads without a root (rayd render) and is refused
 * with one when a model or environment map it names is outside. */
#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../test.h"
#include "scene/scene.h"
#include "scene/scene_int.h"

static char tmp[64], root[PATH_MAX];

static void put(const char *rel, const char *text)
{
	char p[PATH_MAX + 64];
	snprintf(p, sizeof(p), "%s/%s", tmp, rel);
	FILE *f = fopen(p, "w");
	if (!f)
		abort();
	fputs(text, f);
	fclose(f);
}

static void inside_lexical_and_resolved(void)
{
	char p[PATH_MAX * 2];
	CHECK(rd_scene__inside(NULL, "../anything") == 1); /* no root: anything */
	snprintf(p, sizeof(p), "%s/a.obj", root);
	CHECK(rd_scene__inside(root, p) == 1);
	snprintf(p, sizeof(p), "%s//sub/./../a.obj", root);
	CHECK(rd_scene__inside(root, p) == 1);
	snprintf(p, sizeof(p), "%s/missing.obj", root);
	CHECK(rd_scene__inside(root, p) == 0); /* inside, not there */
	snprintf(p, sizeof(p), "%s/../out.obj", root);
	CHECK(rd_scene__inside(root, p) == -1); /* exists, outside */
	snprintf(p, sizeof(p), "%s/../nosuch.obj", root);
	CHECK(rd_scene__inside(root, p) == -1); /* outside: refused without a lookup */
	snprintf(p, sizeof(p), "%s2/a.obj", root);
	CHECK(rd_scene__inside(root, p) == -1); /* a sibling sharing the prefix */
	CHECK(rd_scene__inside(root, "a.obj") == -1); /* relative: not allowed */
	CHECK(rd_scene__inside(root, "/") == -1);
	CHECK(rd_scene__inside(root, root) == 1);
	snprintf(p, sizeof(p), "%s/link.obj", root);
	CHECK(rd_scene__inside(root, p) == -1); /* a symlink out */
	snprintf(p, sizeof(p), "%s/../../../../../../../../..", root);
	snprintf(p + strlen(p), sizeof(p) - strlen(p), "%.3000s/a.obj", root);
	CHECK(rd_scene__inside(root, p) == 1); /* .. above / stays at / */
	CHECK(rd_scene__inside("/", "/etc/passwd") == 1);
}

/* rd_scene__fopen_inside checks the file it opened, not the name: a
 * symlink swapped after rd_scene__inside looked (the race a confined load
 * had between its check and its open) is refused */
static void fopen_checks_the_open_file(void)
{
	char p[PATH_MAX * 2], q[PATH_MAX * 2];
	snprintf(p, sizeof(p), "%s/a.obj", root);
	FILE *f = rd_scene__fopen_inside(root, p);
	CHECK(f != NULL);
	if (f)
		fclose(f);
	snprintf(p, sizeof(p), "%s/link.obj", root); /* a symlink out */
	errno = 0;
	CHECK(rd_scene__fopen_inside(root, p) == NULL && errno == EACCES);
	f = rd_scene__fopen_inside(NULL, p); /* no root: any file */
	CHECK(f != NULL);
	if (f)
		fclose(f);
	/* the swap: inside when looked at, outside when opened */
	snprintf(p, sizeof(p), "%s/swap.obj", root);
	snprintf(q, sizeof(q), "%s/a.obj", root);
	unlink(p);
	CHECK(symlink(q, p) == 0);
	CHECK(rd_scene__inside(root, p) == 1);
	snprintf(q, sizeof(q), "%s/out.obj", tmp);
	CHECK(unlink(p) == 0 && symlink(q, p) == 0);
	errno = 0;
	CHECK(rd_scene__fopen_inside(root, p) == NULL && errno == EACCES);
	f = fopen(p, "rb"); /* what a plain open after the check got */
	CHECK(f != NULL);
	if (f)
		fclose(f);
	unlink(p);
}

static void scene_file_confined_not_render(void)
{
	char p[PATH_MAX * 2];
	const char *spec[] = {"up.json", "link.json", "env.json"};
	struct rd_scene *s = NULL;
	struct rd_error err;
	for (size_t i = 0; i < sizeof(spec) / sizeof(spec[0]); i++) {
		snprintf(p, sizeof(p), "%s/%s", root, spec[i]);
		rd_error_clear(&err);
		CHECK(rd_scene_load(p, &s, &err) == RD_OK && s); /* rayd render reads it */
		if (!s)
			printf("  %s: %s\n", spec[i], err.msg);
		rd_scene_destroy(s);
		s = NULL;
		CHECK(rd_scene_load_confined(p, root, &s, &err) == RD_ERR_INPUT && !s &&
		      strstr(err.msg, "leaves the scene root"));
		CHECK(strstr(err.msg, i < 2 ? "models[0].file" : "environment.file") != NULL);
	}
	snprintf(p, sizeof(p), "%s/in.json", root);
	CHECK(rd_scene_load_confined(p, root, &s, &err) == RD_OK && s && s->ntriangles == 1);
	if (!s)
		printf("  in.json: %s\n", err.msg);
	rd_scene_destroy(s);
	/* the scene file itself */
	snprintf(p, sizeof(p), "%s/../up.json", root);
	CHECK(rd_scene_load_confined(p, root, &s, &err) == RD_ERR_INPUT && !s);
}

int main(void)
{
	static const char obj[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
	char p[PATH_MAX * 2], q[PATH_MAX * 2];
	snprintf(tmp, sizeof(tmp), "/tmp/rayd_confine_XXXXXX");
	if (!mkdtemp(tmp))
		return 1;
	snprintf(p, sizeof(p), "%s/root", tmp);
	mkdir(p, 0700);
	if (!realpath(p, root))
		return 1;
	put("out.obj", obj);
	put("root/a.obj", obj);
#define CAM "\"camera\": {\"origin\": [0, 0, 3], \"target\": [0, 0, 0], \"vfov_deg\": 40}, "
	put("root/up.json", "{" CAM "\"models\": [{\"file\": \"../out.obj\"}]}");
	put("root/link.json", "{" CAM "\"models\": [{\"file\": \"link.obj\"}]}");
	put("root/in.json", "{" CAM "\"models\": [{\"file\": \"sub/../a.obj\"}]}");
	put("root/env.json", "{" CAM "\"models\": [{\"file\": \"a.obj\"}], "
			     "\"environment\": {\"file\": \"../sky.png\"}}");
	snprintf(p, sizeof(p), "%s/sub", root);
	mkdir(p, 0700);
	snprintf(p, sizeof(p), "%s/out.obj", tmp);
	snprintf(q, sizeof(q), "%s/link.obj", root);
	if (symlink(p, q))
		return 1;
	/* the env map outside must load without a root: a 1x1 PNG */
	static const unsigned char png[] = {
		0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
		0x44, 0x52, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x02, 0x00, 0x00,
		0x00, 0x90, 0x77, 0x53, 0xde, 0x00, 0x00, 0x00, 0x0c, 0x49, 0x44, 0x41, 0x54, 0x08,
		0xd7, 0x63, 0xf8, 0xcf, 0xc0, 0x00, 0x00, 0x03, 0x01, 0x01, 0x00, 0x18, 0xdd, 0x8d,
		0xb0, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
	snprintf(p, sizeof(p), "%s/sky.png", tmp);
	FILE *f = fopen(p, "wb");
	if (!f)
		return 1;
	fwrite(png, 1, sizeof(png), f);
	fclose(f);

	RUN(inside_lexical_and_resolved);
	RUN(fopen_checks_the_open_file);
	RUN(scene_file_confined_not_render);

	snprintf(p, sizeof(p), "rm -rf '%s'", tmp);
	if (system(p) != 0)
		printf("  could not remove %s\n", tmp);
	TEST_MAIN_END();
}
