/* Model files (glTF 2.0, OBJ/MTL, PLY, each optionally gzip-compressed) read
 * through assimp's C API into the scene builder: materials mapped to rayd's,
 * textures found case-insensitively, default camera and light rig. scene/ */
#include <assimp/GltfMaterial.h>
#include <assimp/ObjMaterial.h>
#include <assimp/cfileio.h>
#include <assimp/cimport.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stddef.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <zlib.h>

#include "core/mem.h"
#include "scene.h"
#include "scene_int.h"

_Static_assert(sizeof(ai_real) == sizeof(float), "assimp built with double precision");

/* A .gz model may not inflate to more than this. */
#define RD_MODEL_MAX_GUNZIP_BYTES (1u << 30)
/* Exact duplicate faces are looked for up to this many triangles. */
#define RD_MODEL_DEDUPE_MAX (8u << 20)
/* assimp's smoothing limit for generated normals (its default, 175, rounds
 * off every architectural edge of an OBJ without normals) */
#define RD_MODEL_SMOOTH_DEG 60.0f
/* assimp messages forwarded as scene warnings, at most */
#define RD_MODEL_MAX_LOGS 8

/* assimp keeps its last error and its logger in globals: one import at a
 * time, from the first open to the release of the scene. */
static pthread_mutex_t import_lock = PTHREAD_MUTEX_INITIALIZER;

enum rd_model_format rd_scene__model_format(const char *path)
{
	static const struct { const char *ext; enum rd_model_format f; } exts[] = {
		{".obj", RD_MODEL_OBJ}, {".ply", RD_MODEL_PLY},
		{".gltf", RD_MODEL_GLTF}, {".glb", RD_MODEL_GLTF}};
	size_t n = strlen(path);

	if (n > 3 && strcasecmp(path + n - 3, ".gz") == 0)
		n -= 3;
	for (size_t i = 0; i < sizeof(exts) / sizeof(exts[0]); i++) {
		size_t e = strlen(exts[i].ext);
		if (n > e && strncasecmp(path + n - e, exts[i].ext, e) == 0)
			return exts[i].f;
	}
	return RD_MODEL_NONE;
}

/* --- Finding files: exact, X.gz, or matching letter case --- */

static int is_regular(const char *path)
{
	struct stat sb;
	return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

/* Finds path, matching each component case-insensitively against the
 * directory listing where the exact name is missing (models authored on
 * Windows name their textures in any case). 1 and the real path in out when
 * found. */
static int resolve_ci(const char *path, char *out, size_t cap)
{
	size_t o = 0;
	const char *p = path;

	if (strlen(path) >= cap)
		return 0;
	if (is_regular(path)) {
		snprintf(out, cap, "%s", path);
		return 1;
	}
	if (*p == '/')
		out[o++] = *p++;
	out[o] = '\0';
	while (*p) {
		const char *e = strchr(p, '/');
		size_t len = e ? (size_t)(e - p) : strlen(p);
		struct stat sb;

		if (len == 0) {
			p++;
			continue;
		}
		memcpy(out + o, p, len);
		out[o + len] = '\0';
		if (stat(out, &sb) != 0) {
			char comp[NAME_MAX + 1];
			struct dirent *de;
			DIR *d;
			int found = 0;

			if (len > NAME_MAX)
				return 0;
			memcpy(comp, p, len);
			comp[len] = '\0';
			out[o] = '\0';
			if (!(d = opendir(o ? out : ".")))
				return 0;
			while ((de = readdir(d)))
				if (strlen(de->d_name) == len && strcasecmp(de->d_name, comp) == 0) {
					memcpy(out + o, de->d_name, len);
					found = 1;
					break;
				}
			closedir(d);
			if (!found)
				return 0;
			out[o + len] = '\0';
		}
		o += len;
		p += len;
		if (*p == '/')
			out[o++] = *p++;
		out[o] = '\0';
	}
	return is_regular(out);
}

static void *z_alloc(void *opaque, unsigned n, unsigned size)
{
	return rd_calloc(n, size);
}

static void z_free(void *opaque, void *p)
{
	rd_free(p);
}

/* Reads a whole file into memory (at most RD_SCENE_MAX_FILE_BYTES). errno
 * is left set on failure; EFBIG for an oversized file. */
static unsigned char *read_all(const char *root, const char *path, size_t *size)
{
	struct stat sb;
	unsigned char *buf;
	FILE *f = rd_scene__fopen_inside(root, path);

	if (!f)
		return NULL;
	if (fstat(fileno(f), &sb) != 0 || !S_ISREG(sb.st_mode) ||
	    (unsigned long long)sb.st_size > RD_SCENE_MAX_FILE_BYTES) {
		fclose(f);
		errno = EFBIG;
		return NULL;
	}
	buf = rd_malloc((size_t)sb.st_size + 1);
	if (!buf) {
		fclose(f);
		errno = ENOMEM;
		return NULL;
	}
	if (fread(buf, 1, (size_t)sb.st_size, f) != (size_t)sb.st_size) {
		fclose(f);
		rd_free(buf);
		errno = EIO;
		return NULL;
	}
	fclose(f);
	*size = (size_t)sb.st_size;
	return buf;
}

/* Inflates a gzip file (every member) into memory, capped. Returns NULL,
 * the error code in *code and a reason in why. */
static unsigned char *gunzip(const char *root, const char *path, size_t *size,
			     enum rd_status *code, char *why, size_t whycap)
{
	size_t in_size = 0, cap = 0, n = 0;
	unsigned char *in = read_all(root, path, &in_size), *out = NULL;
	z_stream zs;
	int zr = Z_OK;

	*code = RD_ERR_INPUT;
	if (!in) {
		*code = errno == ENOMEM ? RD_ERR_NOMEM : errno == EFBIG ? RD_ERR_INPUT : RD_ERR_IO;
		if (errno == EFBIG)
			snprintf(why, whycap, "larger than %u MiB", RD_SCENE_MAX_FILE_BYTES >> 20);
		else
			snprintf(why, whycap, "cannot read: %s", strerror(errno));
		return NULL;
	}
	memset(&zs, 0, sizeof(zs));
	zs.zalloc = z_alloc;
	zs.zfree = z_free;
	if (inflateInit2(&zs, 15 + 32) != Z_OK) {
		rd_free(in);
		*code = RD_ERR_NOMEM;
		snprintf(why, whycap, "out of memory");
		return NULL;
	}
	zs.next_in = in;
	zs.avail_in = (uInt)in_size;
	for (;;) {
		if (n == cap) {
			size_t ncap = cap ? 2 * cap : (in_size < (64u << 20) ? 4 * in_size + 4096 : in_size);
			unsigned char *p;
			if (cap >= RD_MODEL_MAX_GUNZIP_BYTES) {
				snprintf(why, whycap, "inflates to more than %u MiB",
					 RD_MODEL_MAX_GUNZIP_BYTES >> 20);
				goto fail;
			}
			if (ncap > RD_MODEL_MAX_GUNZIP_BYTES)
				ncap = RD_MODEL_MAX_GUNZIP_BYTES;
			if (!(p = rd_realloc(out, ncap + 1))) {
				*code = RD_ERR_NOMEM;
				snprintf(why, whycap, "out of memory");
				goto fail;
			}
			out = p;
			cap = ncap;
		}
		zs.next_out = out + n;
		zs.avail_out = (uInt)(cap - n);
		zr = inflate(&zs, Z_NO_FLUSH);
		n = cap - zs.avail_out;
		if (zr == Z_STREAM_END) {
			if (zs.avail_in == 0)
				break;
			inflateReset(&zs); /* another gzip member follows */
			continue;
		}
		if (zr == Z_BUF_ERROR && zs.avail_in == 0) {
			snprintf(why, whycap, "truncated gzip data");
			goto fail;
		}
		if (zr == Z_MEM_ERROR) {
			*code = RD_ERR_NOMEM;
			snprintf(why, whycap, "out of memory");
			goto fail;
		}
		if (zr != Z_OK && zr != Z_BUF_ERROR) {
			snprintf(why, whycap, "not valid gzip data (%s)", zs.msg ? zs.msg : "zlib error");
			goto fail;
		}
	}
	inflateEnd(&zs);
	rd_free(in);
	*size = n;
	return out;
fail:
	inflateEnd(&zs);
	rd_free(in);
	rd_free(out);
	return NULL;
}

/* --- The file system assimp sees --- */

/* assimp opens the model, its .mtl and .bin side files through this: the
 * model itself is served from memory when it was gzip-compressed (assimp
 * is given the name without .gz, which picks the format), every other file
 * from disk, found case-insensitively or as NAME.gz. */
struct io {
	struct aiFileIO fio;
	const char *virt;      /* the name assimp is given */
	unsigned char *main;   /* the inflated model, or NULL */
	size_t main_size;
	char logs[RD_MODEL_MAX_LOGS][200];
	int nlogs, more_logs;
	int nomem; /* an open failed for want of memory */
	struct io_file *open; /* files assimp has not closed yet */
	int leaked;           /* ... and never closed (assimp bug) */
	const char *root;     /* b->root: side files must be inside it */
	char escaped[PATH_MAX + 8]; /* the first side file refused for leaving it */
	/* a glTF's buffers: one shorter than it declares is read padded with
	 * zeros (warned of in b, naming who) */
	const struct rd_gltf_info *gltf;
	struct rd_scene_builder *b;
	const char *who;
	/* an OBJ's usemtl that its .mtl lacks (assimp makes a default
	 * material for it): the first one's name */
	char missing_mat[64];
	int nmissing;
};

/* A side file outside io->root: refused (not opened) and remembered, so
 * the import fails naming it even where assimp carries on without the
 * file (an OBJ without its .mtl). */
static int io_refuse(struct io *io, const char *path)
{
	if (rd_scene__inside(io->root, path) >= 0)
		return 0;
	if (!io->escaped[0])
		snprintf(io->escaped, sizeof(io->escaped), "%s", path);
	return 1;
}

struct io_file {
	struct aiFile ai;
	FILE *f;
	unsigned char *data;
	size_t size, pos;
	int owned;
	struct io_file *prev, *next;
};

static size_t io_read(struct aiFile *af, char *buf, size_t size, size_t count)
{
	struct io_file *h = (struct io_file *)(void *)af->UserData;
	size_t n;
	if (h->f)
		return fread(buf, size, count, h->f);
	if (size == 0 || h->pos >= h->size)
		return 0;
	n = (h->size - h->pos) / size;
	if (n > count)
		n = count;
	memcpy(buf, h->data + h->pos, n * size);
	h->pos += n * size;
	return n;
}

static size_t io_write(struct aiFile *af, const char *buf, size_t size, size_t count)
{
	return 0;
}

static size_t io_tell(struct aiFile *af)
{
	struct io_file *h = (struct io_file *)(void *)af->UserData;
	if (h->f) {
		long t = ftell(h->f);
		return t < 0 ? 0 : (size_t)t;
	}
	return h->pos;
}

static size_t io_size(struct aiFile *af)
{
	struct io_file *h = (struct io_file *)(void *)af->UserData;
	return h->size;
}

static void io_flush(struct aiFile *af)
{
}

/* assimp passes negative offsets as size_t, as for fseek's long. */
static enum aiReturn io_seek(struct aiFile *af, size_t off, enum aiOrigin origin)
{
	struct io_file *h = (struct io_file *)(void *)af->UserData;
	long long base = origin == aiOrigin_SET ? 0 : origin == aiOrigin_CUR ? (long long)h->pos
									       : (long long)h->size;
	long long to;

	if (h->f) {
		int w = origin == aiOrigin_SET ? SEEK_SET : origin == aiOrigin_CUR ? SEEK_CUR : SEEK_END;
		return fseek(h->f, (long)off, w) == 0 ? aiReturn_SUCCESS : aiReturn_FAILURE;
	}
	to = base + (long long)(ptrdiff_t)off;
	if (to < 0 || to > (long long)h->size)
		return aiReturn_FAILURE;
	h->pos = (size_t)to;
	return aiReturn_SUCCESS;
}

/* A glTF buffer file (h, open as path) shorter than its declared
 * byteLength, as a truncated download leaves it: read into memory and
 * padded with zeros to that length, with a warning, so assimp loads what
 * is there (accessors reaching into the zeros give degenerate triangles,
 * dropped later) instead of refusing the model. Returns -1 when memory ran
 * out (h left as it was), else 0. */
static int pad_buffer(struct io *io, struct io_file *h, const char *path)
{
	const struct rd_gltf_info *g = io->gltf;
	size_t n = strlen(path);
	for (int k = 0; k < g->nbuffers; k++) {
		size_t u = strlen(g->buffer_uri[k]);
		unsigned long long want = g->buffer_length[k];
		if (u == 0 || u > n || strcmp(path + n - u, g->buffer_uri[k]) != 0 ||
		    (u < n && path[n - u - 1] != '/') || want <= h->size ||
		    want > RD_SCENE_MAX_FILE_BYTES)
			continue;
		unsigned char *d = rd_calloc(1, (size_t)want);
		if (!d) {
			io->nomem = 1;
			return -1;
		}
		size_t got = fread(d, 1, h->size, h->f);
		fclose(h->f);
		h->f = NULL;
		rd_scene__warn_once(io->b, "%s: buffer %s holds %zu of the %llu bytes it declares "
				    "(truncated?): the rest read as zeros", io->who, g->buffer_uri[k], got,
				    want);
		h->data = d;
		h->size = (size_t)want;
		h->pos = 0;
		h->owned = 1;
		return 0;
	}
	return 0;
}

/* OBJ and MTL text as upstream files have it: CRLF line ends, and
 * material names (newmtl, usemtl, mtllib) ending in blanks, which assimp
 * reads without them (CornellBox-Mirror's "newmtl tallBox " matches its
 * "usemtl tallBox"). Both render as meant; each is warned of once per
 * file, the first such name quoted. */
static void text_quirks(struct io *io, const char *path, const unsigned char *d, size_t n)
{
	static const char *const kw[] = {"newmtl", "usemtl", "mtllib"};
	size_t crlf = 0, blanks = 0;
	char example[64] = "";
	const char *base = strrchr(path, '/');

	for (size_t i = 0; i < n;) {
		const unsigned char *nl = memchr(d + i, '\n', n - i);
		size_t e = nl ? (size_t)(nl - d) : n, end = e, k = i;
		if (end > i && d[end - 1] == '\r') {
			crlf++;
			end--;
		}
		while (k < end && (d[k] == ' ' || d[k] == '\t'))
			k++;
		for (size_t w = 0; w < sizeof(kw) / sizeof(kw[0]); w++) {
			size_t l = strlen(kw[w]);
			if (end - k > l + 1 && memcmp(d + k, kw[w], l) == 0 &&
			    (d[k + l] == ' ' || d[k + l] == '\t') &&
			    (d[end - 1] == ' ' || d[end - 1] == '\t')) {
				size_t a = k + l;
				while (a < end && (d[a] == ' ' || d[a] == '\t'))
					a++;
				if (a == end)
					break; /* no name at all */
				if (!blanks++)
					snprintf(example, sizeof(example), "%s %.*s", kw[w],
						 (int)(end - a > 40 ? 40 : end - a), (const char *)d + a);
			}
		}
		i = e + 1;
	}
	/* the model itself is io->who; a side file is named after it */
	char side[96] = "";
	if (strcmp(path, io->virt) != 0)
		snprintf(side, sizeof(side), " (%s)", base ? base + 1 : path);
	if (crlf)
		rd_scene__warn_once(io->b, "%s%s: CRLF line ends (%zu lines), read as LF", io->who, side,
				    crlf);
	if (blanks)
		rd_scene__warn_once(io->b, "%s%s: %zu names end in blanks (\"%s\"), read without them",
				    io->who, side, blanks, example);
}

/* path names an OBJ or MTL file (case-insensitively, .gz or not) */
static int is_obj_text(const char *path)
{
	size_t n = strlen(path);
	return rd_scene__model_format(path) == RD_MODEL_OBJ ||
	       (n > 4 && strcasecmp(path + n - 4, ".mtl") == 0);
}

/* An OBJ or MTL file open on disk (h->f): read into memory, served from
 * there, and scanned by text_quirks (a file opened twice is warned of
 * once: rd_scene__warn_once). Returns -1 when memory ran out or the read failed. */
static int read_whole(struct io *io, struct io_file *h, const char *path)
{
	unsigned char *d = rd_malloc(h->size ? h->size : 1);
	if (!d) {
		io->nomem = 1;
		return -1;
	}
	if (fread(d, 1, h->size, h->f) != h->size) {
		rd_free(d);
		return -1;
	}
	fclose(h->f);
	h->f = NULL;
	h->data = d;
	h->pos = 0;
	h->owned = 1;
	text_quirks(io, path, d, h->size);
	return 0;
}

static void io_close(struct aiFileIO *fio, struct aiFile *af);

static struct aiFile *io_open(struct aiFileIO *fio, const char *path, const char *mode)
{
	struct io *io = (struct io *)(void *)fio->UserData;
	struct io_file *h;
	char real[PATH_MAX + 4], why[160];
	enum rd_status code;
	struct stat sb;

	if (strpbrk(mode, "wa+"))
		return NULL;
	if (!(h = rd_calloc(1, sizeof(*h)))) {
		io->nomem = 1;
		return NULL;
	}
	h->ai.ReadProc = io_read;
	h->ai.WriteProc = io_write;
	h->ai.TellProc = io_tell;
	h->ai.FileSizeProc = io_size;
	h->ai.SeekProc = io_seek;
	h->ai.FlushProc = io_flush;
	h->ai.UserData = (char *)(void *)h;
	if ((h->next = io->open))
		io->open->prev = h;
	io->open = h;

	if (io->main && strcmp(path, io->virt) == 0) {
		h->data = io->main;
		h->size = io->main_size;
		if (io->b && is_obj_text(path))
			text_quirks(io, path, h->data, h->size);
		return &h->ai;
	}
	/* Confined: the name assimp asks for (refused before any lookup when
	 * it is absolute elsewhere or climbs out with ..), then each file
	 * found for it */
	if (io->root && (path[0] != '/' || io_refuse(io, path)))
		goto fail;
	if (resolve_ci(path, real, PATH_MAX)) {
		if (io_refuse(io, real))
			goto fail;
		if (!(h->f = rd_scene__fopen_inside(io->root, real)) || fstat(fileno(h->f), &sb) != 0 ||
		    (unsigned long long)sb.st_size > RD_SCENE_MAX_FILE_BYTES)
			goto fail;
		h->size = (size_t)sb.st_size;
		if (io->gltf && pad_buffer(io, h, path))
			goto fail;
		if (io->b && is_obj_text(path) && read_whole(io, h, path))
			goto fail;
		return &h->ai;
	}
	snprintf(real, sizeof(real), "%s.gz", path);
	if (strlen(path) < PATH_MAX && is_regular(real) && !io_refuse(io, real)) {
		if ((h->data = gunzip(io->root, real, &h->size, &code, why, sizeof(why)))) {
			h->owned = 1;
			if (io->b && is_obj_text(path))
				text_quirks(io, path, h->data, h->size);
			return &h->ai;
		}
		io->nomem |= code == RD_ERR_NOMEM;
	}
fail:
	io_close(fio, &h->ai);
	return NULL;
}

static void io_close(struct aiFileIO *fio, struct aiFile *af)
{
	struct io *io = (struct io *)(void *)fio->UserData;
	struct io_file *h;
	if (!af)
		return;
	h = (struct io_file *)(void *)af->UserData;
	if (h->prev)
		h->prev->next = h->next;
	else
		io->open = h->next;
	if (h->next)
		h->next->prev = h->prev;
	if (h->f)
		fclose(h->f);
	if (h->owned)
		rd_free(h->data);
	rd_free(h);
}

/* Files still open once assimp's importer is gone: when an importer throws
 * (a truncated glTF buffer), assimp 5.2 drops the stream without closing
 * it. Nothing can read them any more. */
static void io_close_all(struct io *io)
{
	while (io->open) {
		io->leaked++;
		io_close(&io->fio, &io->open->ai);
	}
}

/* assimp's own warnings and errors become scene warnings, less the ones
 * that only describe what this loader already handles. */
static void io_log(const char *msg, char *user)
{
	static const char *const ignored[] = {
		"unexpected illumination model", /* we read $mat.illum ourselves */
		"Failed to compute tangents",    /* meshes without UVs: none wanted */
		"UVs are declared to be 3D",
		"Validation failed",             /* reported with the repair */
	};
	struct io *io = (struct io *)(void *)user;
	const char *m;
	char text[200];
	size_t n;

	if (strncmp(msg, "Warn", 4) != 0 && strncmp(msg, "Error", 5) != 0)
		return;
	m = strstr(msg, ": ");
	m = m ? m + 2 : msg;
	/* "OBJ: failed to locate material NAME, creating new material": said
	 * in rayd's words after the import (rd_scene__model_add) */
	const char *fl = strstr(m, "ailed to locate material ");
	if (fl) {
		fl += strlen("ailed to locate material ");
		size_t l = strcspn(fl, ",\r\n");
		if (!io->nmissing++)
			snprintf(io->missing_mat, sizeof(io->missing_mat), "%.*s", (int)(l < 60 ? l : 60),
				 fl);
		return;
	}
	for (size_t i = 0; i < sizeof(ignored) / sizeof(ignored[0]); i++)
		if (strstr(m, ignored[i]))
			return;
	snprintf(text, sizeof(text), "%s", m);
	n = strlen(text);
	while (n && (text[n - 1] == '\n' || text[n - 1] == '\r' || text[n - 1] == ' '))
		text[--n] = '\0';
	for (int i = 0; i < io->nlogs; i++)
		if (strcmp(io->logs[i], text) == 0)
			return;
	if (io->nlogs == RD_MODEL_MAX_LOGS) {
		io->more_logs++;
		return;
	}
	memcpy(io->logs[io->nlogs++], text, n + 1);
}

/* --- Import --- */

/* Drops faces assimp left broken (no indices, or an index past the
 * vertices: a truncated PLY has them and assimp's Triangulate asserts on
 * them) and recomputes each mesh's primitive types (the OBJ importer
 * mislabels a truncated last face, which ValidateDataStructure rejects).
 * Only counts shrink and faces are swapped whole, so assimp still frees
 * every face it allocated. Returns the number of faces dropped. */
static size_t sanitize(const struct aiScene *sc)
{
	size_t dropped = 0;
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		struct aiMesh *m = sc->mMeshes[i];
		unsigned keep = 0, types = 0;
		if (!m)
			continue;
		for (unsigned f = 0; f < m->mNumFaces; f++) {
			struct aiFace *fc = &m->mFaces[f];
			int ok = fc->mNumIndices > 0 && fc->mIndices && m->mVertices;
			for (unsigned k = 0; ok && k < fc->mNumIndices; k++)
				ok = fc->mIndices[k] < m->mNumVertices;
			if (!ok)
				continue;
			if (keep != f) {
				struct aiFace t = m->mFaces[keep];
				m->mFaces[keep] = *fc;
				*fc = t;
			}
			fc = &m->mFaces[keep++];
			types |= fc->mNumIndices == 1   ? aiPrimitiveType_POINT
				 : fc->mNumIndices == 2 ? aiPrimitiveType_LINE
				 : fc->mNumIndices == 3 ? aiPrimitiveType_TRIANGLE
							: aiPrimitiveType_POLYGON;
		}
		dropped += m->mNumFaces - keep;
		m->mNumFaces = keep;
		m->mPrimitiveTypes = types ? types : aiPrimitiveType_TRIANGLE;
	}
	return dropped;
}

/* A mesh without normals whose faces share vertices (PLY, indexed glTF):
 * assimp's GenSmoothNormals gives each such vertex the normal of one of its
 * faces (26 degrees off on average on the res4 bunny), so we compute those
 * normals ourselves. OBJ meshes come unshared and smooth well in assimp. */
static int has_shared_unnormalled(const struct aiScene *sc, int *nomem)
{
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		const struct aiMesh *m = sc->mMeshes[i];
		uint8_t *seen;
		int shared = 0;
		if (!m || m->mNormals || !m->mNumVertices)
			continue;
		if (!(seen = rd_calloc(m->mNumVertices, 1))) {
			*nomem = 1;
			return 0;
		}
		for (unsigned f = 0; f < m->mNumFaces && !shared; f++)
			for (unsigned k = 0; k < m->mFaces[f].mNumIndices; k++) {
				unsigned v = m->mFaces[f].mIndices[k];
				if (seen[v]) {
					shared = 1;
					break;
				}
				seen[v] = 1;
			}
		rd_free(seen);
		if (shared)
			return 1;
	}
	return 0;
}

/* What ValidateDataStructure would refuse and the post-processing steps
 * would trip over, for a scene imported without it: node mesh references,
 * material indices, vertex arrays. 0 when the scene is unusable. */
static int check_nodes(const struct aiScene *sc, const struct aiNode *n, int depth)
{
	if (!n || depth > 256)
		return 0;
	for (unsigned k = 0; k < n->mNumMeshes; k++)
		if (!n->mMeshes || n->mMeshes[k] >= sc->mNumMeshes)
			return 0;
	for (unsigned k = 0; k < n->mNumChildren; k++)
		if (!n->mChildren || !check_nodes(sc, n->mChildren[k], depth + 1))
			return 0;
	return 1;
}

static int check_scene(const struct aiScene *sc)
{
	if (!sc->mRootNode || !check_nodes(sc, sc->mRootNode, 0) || !sc->mNumMaterials ||
	    !sc->mMaterials)
		return 0;
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		struct aiMesh *m = sc->mMeshes[i];
		if (!m || (m->mNumVertices && !m->mVertices) || (m->mNumFaces && !m->mFaces))
			return 0;
		if (m->mMaterialIndex >= sc->mNumMaterials)
			m->mMaterialIndex = 0;
	}
	return 1;
}

/* Imports under the lock (the caller holds it). Returns the scene or NULL
 * with err set; *own_normals says whether meshes left without normals are
 * ours to compute, *dropped counts broken faces removed, and repaired gets
 * assimp's validation message when the scene had to be repaired.
 *
 * Two passes: the import (with ValidateDataStructure) and then, once the
 * data is checked, aiApplyPostProcessing for the rest. In assimp 5.2 a
 * post-processing step that fails inside aiApplyPostProcessing frees the
 * scene and then releases it again (a use after free), so nothing that can
 * fail (validation) runs in the second pass. */
static const struct aiScene *import(struct io *io, const char *who, int *own_normals,
				    size_t *dropped, char *repaired, size_t rcap,
				    struct rd_error *err)
{
	struct aiPropertyStore *props = aiCreatePropertyStore();
	const struct aiScene *sc;
	unsigned post;
	int nomem = 0, uvs = 0, faces = 0;

	*repaired = '\0';
	if (!props) {
		rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", who);
		return NULL;
	}
	aiSetImportPropertyFloat(props, AI_CONFIG_PP_GSN_MAX_SMOOTHING_ANGLE, RD_MODEL_SMOOTH_DEG);
	sc = aiImportFileExWithProperties(io->virt, aiProcess_ValidateDataStructure, &io->fio, props);
	if (!sc && strstr(aiGetErrorString(), "Validation failed")) {
		/* e.g. a truncated OBJ whose last face assimp mislabels: import
		 * without validation and repair what sanitize() can */
		snprintf(repaired, rcap, "%s", aiGetErrorString());
		sc = aiImportFileExWithProperties(io->virt, 0, &io->fio, props);
	}
	aiReleasePropertyStore(props);
	if (!sc) {
		rd_error_set(err, RD_ERR_INPUT, "%s: cannot load: %s", who,
			     *repaired ? repaired : aiGetErrorString());
		return NULL;
	}
	if (!check_scene(sc)) {
		aiReleaseImport(sc);
		rd_error_set(err, RD_ERR_INPUT, "%s: cannot load: %s", who,
			     *repaired ? repaired : "inconsistent scene structure");
		return NULL;
	}
	*dropped = sanitize(sc);
	*own_normals = has_shared_unnormalled(sc, &nomem);
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		uvs |= sc->mMeshes[i]->mTextureCoords[0] != NULL;
		faces |= sc->mMeshes[i]->mNumFaces > 0;
	}
	if (nomem || !faces) {
		aiReleaseImport(sc);
		if (nomem)
			rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", who);
		else
			rd_error_set(err, RD_ERR_INPUT, "%s: no triangles%s", who,
				     *dropped ? " (every face is broken: truncated file?)" : "");
		return NULL;
	}
	post = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType |
	       aiProcess_PreTransformVertices;
	if (!*own_normals)
		post |= aiProcess_GenSmoothNormals; /* only fills meshes without normals */
	if (uvs)
		post |= aiProcess_CalcTangentSpace;
	if (!(sc = aiApplyPostProcessing(sc, post))) {
		rd_error_set(err, RD_ERR_INPUT, "%s: cannot load: %s", who, aiGetErrorString());
		return NULL;
	}
	return sc;
}

/* --- Conversion --- */

/* What a converted material is, for the mesh code and the rig decision. */
enum {
	MAT_LIGHT = 1,     /* emits, not through an emissive texture: a light */
	MAT_PLAIN_EMIT = 2 /* emits and has no texture at all: add as quads */
};

struct conv {
	struct rd_scene_builder *b;
	const struct aiScene *sc;
	enum rd_model_format fmt;
	const char *who;   /* the file (and the field naming it) in messages */
	const char *path;  /* the file, for texture cache keys */
	char dir[PATH_MAX];
	long *mat_map;     /* aiMaterial -> builder material, -1: not yet */
	uint8_t *mat_lit;  /* MAT_* per aiMaterial */
	long override;
	struct rd_model_remap *remap; /* by name, nremap of them */
	size_t nremap;
	int has_xform, mirror;
	float m[12];       /* rows of the affine transform */
	float nm[9];       /* inverse transpose of its 3x3 */
	int has_emitter;
	struct rd_gltf_info gltf; /* a glTF's JSON extras (empty otherwise) */
};

static int strip_prefix(char *s, const char *prefix)
{
	size_t n = strlen(prefix);
	if (strncmp(s, prefix, n) != 0)
		return 0;
	memmove(s, s + n, strlen(s + n) + 1);
	return 1;
}

/* Texture names as files spell them: spaces and CR around, backslashes. */
static void clean_name(char *s)
{
	size_t n = strlen(s), a = 0;
	while (a < n && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r' || s[a] == '\n'))
		a++;
	while (n > a && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n'))
		n--;
	memmove(s, s + a, n - a);
	s[n - a] = '\0';
	for (char *p = s; *p; p++)
		if (*p == '\\')
			*p = '/';
	while (strip_prefix(s, "./"))
		;
}

static int hexval(int c)
{
	return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
		: c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

/* glTF URIs may be percent-encoded ("my%20texture.png"). */
static int percent_decode(char *s)
{
	char *o = s;
	int changed = 0;
	for (const char *p = s; *p; p++) {
		if (p[0] == '%' && hexval(p[1]) >= 0 && hexval(p[2]) >= 0) {
			*o++ = (char)(hexval(p[1]) * 16 + hexval(p[2]));
			p += 2;
			changed = 1;
		} else {
			*o++ = *p;
		}
	}
	*o = '\0';
	return changed;
}

/* Decodes base64 text (stops at the first character outside the alphabet);
 * returns the byte count written to out (sized len * 3 / 4 + 3). */
static size_t base64_decode(const char *in, size_t len, unsigned char *out)
{
	uint32_t acc = 0;
	int bits = 0;
	size_t n = 0;
	for (size_t i = 0; i < len; i++) {
		int c = (unsigned char)in[i], v;
		if (c >= 'A' && c <= 'Z')
			v = c - 'A';
		else if (c >= 'a' && c <= 'z')
			v = c - 'a' + 26;
		else if (c >= '0' && c <= '9')
			v = c - '0' + 52;
		else if (c == '+' || c == '-')
			v = 62;
		else if (c == '/' || c == '_')
			v = 63;
		else
			break;
		acc = (acc << 6) | (uint32_t)v;
		bits += 6;
		if (bits >= 8) {
			bits -= 8;
			out[n++] = (unsigned char)(acc >> bits);
		}
	}
	return n;
}

static enum rd_status embedded_texture(struct conv *c, unsigned index, unsigned flags,
				       float bump, uint32_t *out, struct rd_error *err)
{
	const struct aiTexture *t = c->sc->mTextures[index];
	char key[300];
	enum rd_status st;

	snprintf(key, sizeof(key), "%s*%u", c->path, index);
	if (t->mHeight == 0) /* compressed: mWidth bytes of PNG/JPEG/... */
		return rd_scene__load_texture_memory(c->b, key, t->pcData, t->mWidth, flags, bump,
						     out, err);
	/* raw texels, BGRA */
	if (t->mWidth > RD_TEXTURE_MAX_SIDE || t->mHeight > RD_TEXTURE_MAX_SIDE) {
		rd_scene__warn_once(c->b, "%s: embedded texture %u is over the texture cap, ignored",
				    c->who, index);
		return RD_OK;
	}
	size_t n = (size_t)t->mWidth * t->mHeight;
	unsigned char *rgba = rd_malloc(4 * n);
	if (!rgba)
		return rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", c->who);
	for (size_t i = 0; i < n; i++) {
		rgba[4 * i + 0] = t->pcData[i].r;
		rgba[4 * i + 1] = t->pcData[i].g;
		rgba[4 * i + 2] = t->pcData[i].b;
		rgba[4 * i + 3] = t->pcData[i].a;
	}
	st = rd_scene__add_texture_rgba8(c->b, key, (int)t->mWidth, (int)t->mHeight, rgba, flags,
					 out, err);
	rd_free(rgba);
	return st;
}

/* The texture of the given type (first of its stack) as index + 1 in *out,
 * 0 when the material has none or it cannot be found (a warning). */
static enum rd_status material_texture(struct conv *c, const struct aiMaterial *mat,
				       const char *mname, enum aiTextureType type,
				       unsigned flags, uint32_t *out, struct rd_error *err)
{
	struct aiString ap;
	unsigned uvindex = 0;
	float bump = 1.0f;
	unsigned max = 1;
	char name[1100], path[PATH_MAX + 1100], real[PATH_MAX];

	*out = 0;
	if (aiGetMaterialTextureCount(mat, type) == 0 ||
	    aiGetMaterialTexture(mat, type, 0, &ap, NULL, &uvindex, NULL, NULL, NULL, NULL) !=
		    aiReturn_SUCCESS)
		return RD_OK;
	if (uvindex != 0)
		rd_scene__warn_once(c->b, "%s: material %s: a texture uses UV set %u; rayd reads set 0",
				    c->who, mname, uvindex);
	if (type == aiTextureType_HEIGHT &&
	    aiGetMaterialFloatArray(mat, AI_MATKEY_OBJ_BUMPMULT_HEIGHT(0), &bump, &max) !=
		    aiReturn_SUCCESS)
		bump = 1.0f;
	if (!(bump > 0.0f) || !(bump < 1e4f))
		bump = 1.0f;
	snprintf(name, sizeof(name), "%s", ap.data);
	clean_name(name);
	if (name[0] == '\0')
		return RD_OK;

	/* Embedded: "*N", or a file name assimp recorded with the image */
	if (name[0] == '*') {
		char *end;
		unsigned long i = strtoul(name + 1, &end, 10);
		if (*end || i >= c->sc->mNumTextures || !c->sc->mTextures[i]) {
			rd_scene__warn_once(c->b, "%s: material %s: embedded texture %s does not exist",
					    c->who, mname, name);
			return RD_OK;
		}
		return embedded_texture(c, (unsigned)i, flags, bump, out, err);
	}
	for (unsigned i = 0; i < c->sc->mNumTextures; i++)
		if (c->sc->mTextures[i] && c->sc->mTextures[i]->mFilename.length &&
		    strcmp(c->sc->mTextures[i]->mFilename.data, ap.data) == 0)
			return embedded_texture(c, i, flags, bump, out, err);

	/* A data URI assimp passed through */
	if (strncmp(name, "data:", 5) == 0) {
		const char *comma = strchr(name, ',');
		enum rd_status st;
		unsigned char *bytes;
		size_t n;
		if (!comma || !strstr(name, ";base64")) {
			rd_scene__warn_once(c->b, "%s: material %s: a data URI texture that is not base64",
					    c->who, mname);
			return RD_OK;
		}
		n = strlen(comma + 1);
		if (!(bytes = rd_malloc(n * 3 / 4 + 3)))
			return rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", c->who);
		n = base64_decode(comma + 1, n, bytes);
		snprintf(path, sizeof(path), "%s (data URI of material %s)", c->path, mname);
		st = rd_scene__load_texture_memory(c->b, path, bytes, n, flags, bump, out, err);
		rd_free(bytes);
		return st;
	}

	/* A file beside the model, found whatever its letter case; confined
	 * to the root (the name as written, then the file found) */
	if (name[0] == '/')
		snprintf(path, sizeof(path), "%s", name);
	else
		snprintf(path, sizeof(path), "%s/%s", c->dir, name);
	if (rd_scene__inside(c->b->root, path) < 0)
		goto escapes;
	int found = resolve_ci(path, real, sizeof(real));
	if (!found && percent_decode(path)) {
		if (rd_scene__inside(c->b->root, path) < 0)
			goto escapes;
		found = resolve_ci(path, real, sizeof(real));
	}
	if (!found) {
		rd_scene__warn_once(c->b, "%s: material %s: texture %s not found (the material keeps its factor)",
				    c->who, mname, name);
		return RD_OK;
	}
	if (rd_scene__inside(c->b->root, real) < 0)
		goto escapes;
	return rd_scene__load_texture(c->b, real, flags, bump, out, err);
escapes:
	return rd_error_set(err, RD_ERR_INPUT, "%s: material %s: texture %s: leaves the scene root",
			    c->who, mname, name);
}

static float get_float(const struct aiMaterial *mat, const char *key, unsigned type,
		       unsigned index, float def, int *found)
{
	float v = def;
	unsigned max = 1; /* in/out: reset before every call */
	int ok = aiGetMaterialFloatArray(mat, key, type, index, &v, &max) == aiReturn_SUCCESS &&
		 max == 1 && isfinite(v);
	if (found)
		*found = ok;
	return ok ? v : def;
}

static rd_vec3 get_color(const struct aiMaterial *mat, const char *key, unsigned type,
			 unsigned index, rd_vec3 def, float *alpha, int *found)
{
	struct aiColor4D c;
	int ok = aiGetMaterialColor(mat, key, type, index, &c) == aiReturn_SUCCESS &&
		 isfinite(c.r) && isfinite(c.g) && isfinite(c.b);
	if (found)
		*found = ok;
	if (!ok)
		return def;
	if (alpha && isfinite(c.a))
		*alpha = c.a;
	return rd_v3(c.r, c.g, c.b);
}

static rd_vec3 clamp01(struct conv *c, const char *mname, rd_vec3 v)
{
	rd_vec3 o = rd_v3(fminf(fmaxf(v.x, 0), 1), fminf(fmaxf(v.y, 0), 1), fminf(fmaxf(v.z, 0), 1));
	if (o.x != v.x || o.y != v.y || o.z != v.z)
		rd_scene__warn_once(c->b, "%s: material %s: colour (%g, %g, %g) clamped to [0, 1]",
				    c->who, mname, v.x, v.y, v.z);
	if (v.x > 1 || v.y > 1 || v.z > 1)
		c->b->scene->albedo_clamped++;
	return o;
}

/* Where a material's textures come from: assimp's texture type, another
 * tried when it has none, and what the image holds. */
struct tex_slot {
	enum aiTextureType type, fallback; /* aiTextureType_NONE: no fallback */
	unsigned flags, fallback_flags;    /* RD_TEX_* */
	size_t field;                      /* offset of the uint32_t in rd_material */
};

#define SLOT(t, f, fl, ffl, member) {t, f, fl, ffl, offsetof(struct rd_material, member)}
static const struct tex_slot gltf_slots[] = {
	SLOT(aiTextureType_BASE_COLOR, aiTextureType_DIFFUSE, RD_TEX_SRGB, RD_TEX_SRGB, tex_base),
	/* metallicRoughnessTexture: assimp files it under UNKNOWN (and copies
	 * it to METALNESS and DIFFUSE_ROUGHNESS) */
	SLOT(aiTextureType_UNKNOWN, aiTextureType_METALNESS, 0, 0, tex_mr),
	SLOT(aiTextureType_NORMALS, aiTextureType_NONE, 0, 0, tex_normal),
	SLOT(aiTextureType_EMISSIVE, aiTextureType_NONE, RD_TEX_SRGB, 0, tex_emissive),
	/* occlusionTexture: under LIGHTMAP */
	SLOT(aiTextureType_LIGHTMAP, aiTextureType_AMBIENT_OCCLUSION, 0, 0, tex_occlusion),
};
static const struct tex_slot obj_slots[] = {
	SLOT(aiTextureType_DIFFUSE, aiTextureType_NONE, RD_TEX_SRGB, 0, tex_base),  /* map_Kd */
	/* norm, else map_Bump / bump: a height map turned into a normal map */
	SLOT(aiTextureType_NORMALS, aiTextureType_HEIGHT, 0, RD_TEX_BUMP_TO_NORMAL, tex_normal),
	SLOT(aiTextureType_EMISSIVE, aiTextureType_NONE, RD_TEX_SRGB, 0, tex_emissive), /* map_Ke */
	SLOT(aiTextureType_OPACITY, aiTextureType_NONE, 0, 0, tex_alpha), /* map_d */
};
#undef SLOT

static enum rd_status load_textures(struct conv *c, const struct aiMaterial *mat,
				    struct rd_material *m, const struct tex_slot *slots, size_t n,
				    struct rd_error *err)
{
	for (size_t i = 0; i < n; i++) {
		uint32_t *out = (uint32_t *)(void *)((char *)m + slots[i].field);
		enum rd_status st = material_texture(c, mat, m->name, slots[i].type, slots[i].flags,
						     out, err);
		if (!st && !*out && slots[i].fallback != aiTextureType_NONE)
			st = material_texture(c, mat, m->name, slots[i].fallback,
					      slots[i].fallback_flags, out, err);
		if (st)
			return st;
	}
	return RD_OK;
}

/* KHR_materials_emissive_strength of assimp material i, which assimp 5.2
 * does not read: from the file's JSON, where assimp's material i is the
 * file's material i (its glTF importer keeps the order and appends its
 * default material), checked by name; 1 where the file gives none. */
static float gltf_emissive_strength(struct conv *c, unsigned i, const char *name)
{
	const struct rd_gltf_info *g = &c->gltf;
	if (i < g->nmaterials && (!g->name[i][0] || strcmp(g->name[i], name) == 0))
		return g->emissive_strength[i];
	for (size_t k = 0; k < g->nmaterials; k++)
		if (g->name[k][0] && strcmp(g->name[k], name) == 0)
			return g->emissive_strength[k];
	return 1.0f;
}

/* glTF metal/rough as assimp exposes it. */
static enum rd_status convert_gltf(struct conv *c, const struct aiMaterial *mat, unsigned index,
				   struct rd_material *m, struct rd_error *err)
{
	struct aiString mode;
	float strength;
	int found, twosided = 0;
	unsigned max = 1;
	enum rd_status st;

	m->type = RD_MAT_PBR;
	m->albedo = get_color(mat, AI_MATKEY_BASE_COLOR, rd_v3(1, 1, 1), &m->alpha, &found);
	if (!found)
		m->albedo = get_color(mat, AI_MATKEY_COLOR_DIFFUSE, rd_v3(1, 1, 1), &m->alpha, NULL);
	m->albedo = clamp01(c, m->name, m->albedo);
	m->alpha = fminf(fmaxf(get_float(mat, AI_MATKEY_OPACITY, m->alpha, NULL), 0), 1);
	m->metallic = fminf(fmaxf(get_float(mat, AI_MATKEY_METALLIC_FACTOR, 1.0f, NULL), 0), 1);
	m->roughness = fminf(fmaxf(get_float(mat, AI_MATKEY_ROUGHNESS_FACTOR, 1.0f, NULL), 0), 1);
	m->transmission = fminf(fmaxf(get_float(mat, AI_MATKEY_TRANSMISSION_FACTOR, 0, NULL), 0), 1);
	/* KHR_materials_ior; assimp sets nothing without it: glTF's 1.5 */
	m->ior = get_float(mat, AI_MATKEY_REFRACTI, 1.5f, NULL);
	if (!(m->ior >= 1.0f && m->ior <= 10.0f))
		m->ior = 1.5f;
	if (aiGetMaterialString(mat, AI_MATKEY_GLTF_ALPHAMODE, &mode) == aiReturn_SUCCESS) {
		if (strcmp(mode.data, "MASK") == 0)
			m->alpha_mode = RD_ALPHA_MASK;
		else if (strcmp(mode.data, "BLEND") == 0)
			m->alpha_mode = RD_ALPHA_BLEND;
	}
	m->alpha_cutoff = fminf(fmaxf(get_float(mat, AI_MATKEY_GLTF_ALPHACUTOFF, 0.5f, NULL), 0), 1);
	if (aiGetMaterialIntegerArray(mat, AI_MATKEY_TWOSIDED, &twosided, &max) == aiReturn_SUCCESS)
		m->two_sided = twosided != 0;
	/* KHR_materials_emissive_strength: from assimp where it exposes it,
	 * else from the file (assimp 5.2) */
	strength = get_float(mat, AI_MATKEY_EMISSIVE_INTENSITY, 1.0f, &found);
	if (!found)
		strength = gltf_emissive_strength(c, index, m->name);
	if (!(strength >= 0))
		strength = 1.0f;
	m->radiance = get_color(mat, AI_MATKEY_COLOR_EMISSIVE, rd_v3(0, 0, 0), NULL, NULL);
	m->radiance = rd_v3_scale(rd_v3(fmaxf(m->radiance.x, 0), fmaxf(m->radiance.y, 0),
					fmaxf(m->radiance.z, 0)),
				  strength);
	m->normal_scale = get_float(mat, AI_MATKEY_GLTF_TEXTURE_SCALE(aiTextureType_NORMALS, 0),
				    1.0f, NULL);
	if ((st = load_textures(c, mat, m, gltf_slots, sizeof(gltf_slots) / sizeof(gltf_slots[0]),
				err)))
		return st;
	for (int k = 0; k < 2; k++) {
		struct aiUVTransform uvt;
		enum aiTextureType t = k ? aiTextureType_DIFFUSE : aiTextureType_BASE_COLOR;
		if (aiGetMaterialUVTransform(mat, _AI_MATKEY_UVTRANSFORM_BASE, t, 0, &uvt) ==
		    aiReturn_SUCCESS) {
			rd_scene__warn_once(c->b, "%s: material %s: KHR_texture_transform ignored",
					    c->who, m->name);
			break;
		}
	}
	return RD_OK;
}

/* OBJ/MTL (and other non-PBR formats): see protocol/scene-format.md for the
 * rules. Ns is a Phong exponent: Walter et al. 2007 give the matching
 * Beckmann/GGX alpha = sqrt(2 / (Ns + 2)), and perceptual roughness is
 * sqrt(alpha). */
static enum rd_status convert_obj(struct conv *c, const struct aiMaterial *mat,
				  struct rd_material *m, struct rd_error *err)
{
	int illum = 2, found_ke, found_ni;
	unsigned max = 1;
	rd_vec3 kd, ks, ke, ka;
	float ns, d, ni;
	enum rd_status st;

	kd = get_color(mat, AI_MATKEY_COLOR_DIFFUSE, rd_v3(0.8f, 0.8f, 0.8f), NULL, NULL);
	ks = get_color(mat, AI_MATKEY_COLOR_SPECULAR, rd_v3(0, 0, 0), NULL, NULL);
	ke = get_color(mat, AI_MATKEY_COLOR_EMISSIVE, rd_v3(0, 0, 0), NULL, &found_ke);
	ka = get_color(mat, AI_MATKEY_COLOR_AMBIENT, rd_v3(0, 0, 0), NULL, NULL);
	ns = fminf(fmaxf(get_float(mat, AI_MATKEY_SHININESS, 0, NULL), 0), 1e6f);
	d = fminf(fmaxf(get_float(mat, AI_MATKEY_OPACITY, 1, NULL), 0), 1);
	ni = get_float(mat, AI_MATKEY_REFRACTI, 1, &found_ni);
	if (aiGetMaterialIntegerArray(mat, AI_MATKEY_OBJ_ILLUM, &illum, &max) != aiReturn_SUCCESS)
		illum = 2;

	m->albedo = clamp01(c, m->name, kd);
	m->roughness = powf(2.0f / (ns + 2.0f), 0.25f);
	m->ior = ni > 1.0f && ni <= 10.0f ? ni : 1.5f;
	if (illum == 4 || illum == 6 || illum == 7 || (d < 1.0f && ni > 1.0f)) {
		/* glass; Tf is not used as a tint (the McGuire files set it to
		 * 0.1 on their clear glass sphere) */
		m->type = RD_MAT_DIELECTRIC;
		m->albedo = rd_v3(1, 1, 1);
	} else if ((illum == 3 || illum == 5) && rd_v3_maxc(ks) > 0) {
		m->type = RD_MAT_CONDUCTOR; /* "reflection on": a mirror of F0 = Ks */
		m->albedo = clamp01(c, m->name, ks);
	} else if (rd_v3_maxc(ks) > 0) {
		m->type = RD_MAT_PLASTIC;
	} else {
		m->type = RD_MAT_LAMBERT;
	}
	if (d < 1.0f && m->type != RD_MAT_DIELECTRIC) {
		m->alpha = d;
		m->alpha_mode = RD_ALPHA_BLEND;
	}
	m->radiance = rd_v3(fmaxf(ke.x, 0), fmaxf(ke.y, 0), fmaxf(ke.z, 0));
	if (!(rd_v3_maxc(m->radiance) > 0) && rd_v3_maxc(ka) > 1.0f) {
		/* No reflectance exceeds 1: Ka 20 20 20 (the tinyobjloader /
		 * Embree Cornell box) is an emission */
		m->radiance = ka;
		rd_scene__warn_once(c->b, "%s: material %s: Ka (%g, %g, %g) is over 1 and there "
				    "is no Ke: read as emission in nits",
				    c->who, m->name, ka.x, ka.y, ka.z);
	}
	if ((st = load_textures(c, mat, m, obj_slots, sizeof(obj_slots) / sizeof(obj_slots[0]),
				err)))
		return st;
	/* map_d: a cut-out, opaque where the map is at least half (the
	 * foliage of OBJ scenes) */
	if (m->tex_alpha) {
		m->alpha_mode = RD_ALPHA_MASK;
		m->alpha_cutoff = 0.5f;
	}
	return RD_OK;
}

/* The builder material for assimp material i, converted on first use. */
static enum rd_status model_material(struct conv *c, unsigned i, uint32_t *out,
				     struct rd_error *err)
{
	const struct aiMaterial *mat;
	struct rd_material m;
	struct aiString name;
	enum rd_status st;
	uint32_t index;

	if (c->override >= 0) {
		*out = (uint32_t)c->override;
		return RD_OK;
	}
	if (i >= c->sc->mNumMaterials)
		i = 0; /* ValidateDataStructure rejects this; be safe anyway */
	if (c->mat_map[i] >= 0) {
		*out = (uint32_t)c->mat_map[i];
		return RD_OK;
	}
	mat = c->sc->mMaterials[i];
	if (c->fmt == RD_MODEL_PLY || !mat ||
	    aiGetMaterialString(mat, AI_MATKEY_NAME, &name) != aiReturn_SUCCESS || !name.length)
		snprintf(name.data, sizeof(name.data), "material %u", i);
	for (size_t k = 0; k < c->nremap; k++)
		if (strcmp(c->remap[k].from, name.data) == 0) {
			c->remap[k].used = 1;
			c->mat_map[i] = (long)c->remap[k].to;
			*out = c->remap[k].to;
			return RD_OK;
		}
	rd_material_init(&m, name.data, RD_MAT_LAMBERT);
	/* PLY carries no materials: rayd's default Lambert 0.8 */
	if (mat && c->fmt == RD_MODEL_GLTF)
		st = convert_gltf(c, mat, i, &m, err);
	else if (mat && c->fmt == RD_MODEL_OBJ)
		st = convert_obj(c, mat, &m, err);
	else
		st = RD_OK;
	if (st || (st = rd_scene_builder_add_material(c->b, &m, &index, err)))
		return st;
	c->mat_map[i] = index;
	if (rd_v3_maxc(m.radiance) > 0) {
		int textured = m.tex_base || m.tex_mr || m.tex_normal || m.tex_emissive ||
			       m.tex_occlusion || m.tex_alpha;
		c->mat_lit[i] = (uint8_t)((m.tex_emissive ? 0 : MAT_LIGHT) |
					  (textured ? 0 : MAT_PLAIN_EMIT));
	}
	*out = index;
	return RD_OK;
}

/* Duplicate triangles (the same three positions): CornellBox-Original's
 * block bottoms repeat side faces, which renders as dark stripes where
 * the two z-fight. Marks every later copy of the same winding in drop[]
 * (*ndup counts them). Copies wound the other way are counted in *nrev
 * and kept: a decimated mesh's folds (Stanford's bunny decimations carry
 * dozens) and a sheet made two-sided by a reversed copy look alike, and
 * dropping one side of a fold would leave glass an unmatched interface;
 * their shading normals, from the same vertices, are the same. */
static enum rd_status find_duplicates(const struct aiScene *sc, size_t ntris, uint8_t *drop,
				      size_t *ndup, size_t *nrev, struct rd_error *err)
{
	size_t cap = 16, mask;
	uint32_t *table;
	float (*key)[9];
	size_t id = 0;
	uint8_t *odd = rd_malloc(ntris ? ntris : 1); /* the key's winding was reversed */

	*ndup = *nrev = 0;
	while (cap < 2 * ntris)
		cap *= 2;
	mask = cap - 1;
	table = rd_malloc(cap * sizeof(*table));
	key = rd_malloc((ntris ? ntris : 1) * sizeof(*key));
	if (!table || !key || !odd) {
		rd_free(table);
		rd_free(key);
		rd_free(odd);
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory looking for duplicate faces");
	}
	memset(table, 0xff, cap * sizeof(*table));
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		const struct aiMesh *m = sc->mMeshes[i];
		if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE))
			continue;
		for (unsigned f = 0; f < m->mNumFaces; f++) {
			const struct aiFace *fc = &m->mFaces[f];
			float v[3][3];
			int r = 0;
			uint64_t h = 1469598103934665603ull;
			if (fc->mNumIndices != 3) {
				drop[id++] = 0; /* ids follow faces, as convert_mesh reads them */
				continue;
			}
			for (int k = 0; k < 3; k++) {
				const struct aiVector3D *p = &m->mVertices[fc->mIndices[k]];
				v[k][0] = p->x + 0.0f; /* -0 == +0 */
				v[k][1] = p->y + 0.0f;
				v[k][2] = p->z + 0.0f;
			}
			/* the smallest vertex first, then the smaller of the other
			 * two: one key for both windings, odd[] says which it was */
			for (int k = 1; k < 3; k++)
				if (memcmp(v[k], v[r], sizeof(v[0])) < 0)
					r = k;
			int a = (r + 1) % 3, c = (r + 2) % 3;
			odd[id] = memcmp(v[c], v[a], sizeof(v[0])) < 0;
			memcpy(key[id], v[r], sizeof(v[0]));
			memcpy(key[id] + 3, v[odd[id] ? c : a], sizeof(v[0]));
			memcpy(key[id] + 6, v[odd[id] ? a : c], sizeof(v[0]));
			const unsigned char *bytes = (const unsigned char *)key[id];
			for (size_t k = 0; k < sizeof(key[0]); k++)
				h = (h ^ bytes[k]) * 1099511628211ull;
			size_t slot = (size_t)h & mask;
			int reversed = 0;
			drop[id] = 0;
			/* both windings share the chain: an exact copy is dropped,
			 * the first of each winding is kept (and inserted) */
			for (;;) {
				if (table[slot] == UINT32_MAX) {
					table[slot] = (uint32_t)id;
					*nrev += (size_t)reversed;
					break;
				}
				if (memcmp(key[table[slot]], key[id], sizeof(key[0])) == 0) {
					if (odd[table[slot]] == odd[id]) {
						drop[id] = 1;
						++*ndup;
						break;
					}
					reversed = 1;
				}
				slot = (slot + 1) & mask;
			}
			id++;
		}
	}
	rd_free(table);
	rd_free(key);
	rd_free(odd);
	return RD_OK;
}

/* Coplanar triangles that overlap without being copies (a quad cut along
 * the other diagonal, a face laid twice with different corners; not
 * copies of each other's corners, which find_duplicates counts): counted
 * for a warning, kept (which one to keep is not known). Triangles are
 * grouped by their plane, quantised (unit normal with its sign fixed, and
 * offset, to about 1e-4 of the model's size: a pair straddling a
 * quantisation step goes unseen, this is a warning's heuristic), and the
 * pairs of a group tested by separating axes in the plane's dominant
 * projection; shared edges and corners touch, they do not overlap. Groups
 * of more than RD_MODEL_OVERLAP_GROUP (a big tiled floor) are skipped. */
#define RD_MODEL_OVERLAP_GROUP 256
/* ... and models of more triangles than this are not searched (the search
 * holds 112 bytes a triangle) */
#define RD_MODEL_OVERLAP_MAX (1u << 20)

struct plane_key {
	int64_t q[4];
	uint32_t id;
};

static int plane_key_cmp(const void *a, const void *b)
{
	const struct plane_key *x = a, *y = b;
	for (int k = 0; k < 4; k++)
		if (x->q[k] != y->q[k])
			return x->q[k] < y->q[k] ? -1 : 1;
	return x->id < y->id ? -1 : x->id > y->id;
}

/* 2-D triangles a and b overlap in more than an edge or a corner: no edge
 * normal of either separates them by more than -eps */
static int tri2_overlap(const double a[3][2], const double b[3][2], double eps)
{
	for (int t = 0; t < 2; t++) {
		const double(*p)[2] = t ? b : a;
		for (int e = 0; e < 3; e++) {
			double nx = p[(e + 1) % 3][1] - p[e][1], ny = p[e][0] - p[(e + 1) % 3][0];
			double l = sqrt(nx * nx + ny * ny);
			if (!(l > 0))
				return 0;
			nx /= l, ny /= l;
			double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
			for (int k = 0; k < 3; k++) {
				double u = a[k][0] * nx + a[k][1] * ny, w = b[k][0] * nx + b[k][1] * ny;
				amin = fmin(amin, u), amax = fmax(amax, u);
				bmin = fmin(bmin, w), bmax = fmax(bmax, w);
			}
			if (amax <= bmin + eps || bmax <= amin + eps)
				return 0;
		}
	}
	return 1;
}

/* a and b have the same three corners, in any order */
static int same_corners(const double a[3][3], const double b[3][3])
{
	for (int i = 0; i < 3; i++) {
		int found = 0;
		for (int j = 0; j < 3 && !found; j++)
			found = a[i][0] == b[j][0] && a[i][1] == b[j][1] && a[i][2] == b[j][2];
		if (!found)
			return 0;
	}
	return 1;
}

static enum rd_status find_overlaps(const struct aiScene *sc, size_t ntris, const uint8_t *drop,
				    size_t *noverlap, struct rd_error *err)
{
	struct plane_key *keys = rd_malloc((ntris ? ntris : 1) * sizeof(*keys));
	double (*tri)[3][3] = rd_malloc((ntris ? ntris : 1) * sizeof(*tri));
	double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
	size_t id = 0, n = 0;

	*noverlap = 0;
	if (!keys || !tri) {
		rd_free(keys);
		rd_free(tri);
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory looking for overlapping faces");
	}
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		const struct aiMesh *m = sc->mMeshes[i];
		if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE))
			continue;
		for (unsigned f = 0; f < m->mNumFaces; f++, id++) {
			const struct aiFace *fc = &m->mFaces[f];
			if (fc->mNumIndices != 3)
				continue;
			for (int k = 0; k < 3; k++) {
				const struct aiVector3D *p = &m->mVertices[fc->mIndices[k]];
				tri[id][k][0] = p->x, tri[id][k][1] = p->y, tri[id][k][2] = p->z;
				for (int c = 0; c < 3; c++) {
					lo[c] = fmin(lo[c], tri[id][k][c]);
					hi[c] = fmax(hi[c], tri[id][k][c]);
				}
			}
		}
	}
	double size = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
	if (!(size > 0) || !isfinite(size))
		goto done;
	id = 0;
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		const struct aiMesh *m = sc->mMeshes[i];
		if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE))
			continue;
		for (unsigned f = 0; f < m->mNumFaces; f++, id++) {
			const double(*v)[3] = tri[id];
			if (m->mFaces[f].mNumIndices != 3 || drop[id])
				continue;
			double e1[3], e2[3], nn[3];
			for (int c = 0; c < 3; c++)
				e1[c] = v[1][c] - v[0][c], e2[c] = v[2][c] - v[0][c];
			nn[0] = e1[1] * e2[2] - e1[2] * e2[1];
			nn[1] = e1[2] * e2[0] - e1[0] * e2[2];
			nn[2] = e1[0] * e2[1] - e1[1] * e2[0];
			double l = sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
			if (!(l > 1e-12 * size * size))
				continue; /* degenerate: dropped elsewhere */
			int c0 = fabs(nn[0]) > 0 ? 0 : fabs(nn[1]) > 0 ? 1 : 2;
			double sg = nn[c0] > 0 ? 1 / l : -1 / l, d = 0;
			for (int c = 0; c < 3; c++) {
				nn[c] *= sg;
				d += nn[c] * v[0][c];
				keys[n].q[c] = (int64_t)llround(nn[c] * 1e4);
			}
			keys[n].q[3] = (int64_t)llround(d / size * 1e4);
			keys[n].id = (uint32_t)id;
			n++;
		}
	}
	qsort(keys, n, sizeof(*keys), plane_key_cmp);
	for (size_t g = 0; g < n;) {
		size_t e = g + 1;
		while (e < n && memcmp(keys[e].q, keys[g].q, sizeof(keys[g].q)) == 0)
			e++;
		if (e - g > 1 && e - g <= RD_MODEL_OVERLAP_GROUP) {
			/* the plane's dominant axis is dropped */
			int ax = 0;
			for (int c = 1; c < 3; c++)
				if (llabs(keys[g].q[c]) > llabs(keys[g].q[ax]))
					ax = c;
			int u = (ax + 1) % 3, w = (ax + 2) % 3;
			for (size_t i = g; i < e; i++)
				for (size_t j = i + 1; j < e; j++) {
					double a[3][2], b2[3][2];
					for (int k = 0; k < 3; k++) {
						a[k][0] = tri[keys[i].id][k][u], a[k][1] = tri[keys[i].id][k][w];
						b2[k][0] = tri[keys[j].id][k][u], b2[k][1] = tri[keys[j].id][k][w];
					}
					/* copies are find_duplicates' */
					*noverlap += !same_corners(tri[keys[i].id], tri[keys[j].id]) &&
						     tri2_overlap(a, b2, 1e-6 * size);
				}
		}
		g = e;
	}
done:
	rd_free(keys);
	rd_free(tri);
	return RD_OK;
}

static rd_vec3 xform_point(const struct conv *c, rd_vec3 p)
{
	const float *m = c->m;
	return rd_v3(m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3],
		     m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
		     m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]);
}

static rd_vec3 xform_dir(const float *m, size_t stride, rd_vec3 d)
{
	return rd_v3(m[0] * d.x + m[1] * d.y + m[2] * d.z,
		     m[stride] * d.x + m[stride + 1] * d.y + m[stride + 2] * d.z,
		     m[2 * stride] * d.x + m[2 * stride + 1] * d.y + m[2 * stride + 2] * d.z);
}

static rd_vec3 tri_normal(const float *pos, const uint32_t *t)
{
	rd_vec3 a = rd_v3(pos[3 * t[0]], pos[3 * t[0] + 1], pos[3 * t[0] + 2]);
	rd_vec3 b = rd_v3(pos[3 * t[1]], pos[3 * t[1] + 1], pos[3 * t[1] + 2]);
	rd_vec3 d = rd_v3(pos[3 * t[2]], pos[3 * t[2] + 1], pos[3 * t[2] + 2]);
	return rd_v3_cross(rd_v3_sub(b, a), rd_v3_sub(d, a));
}

/* Area-weighted vertex normals over the faces sharing each vertex. */
static void smooth_normals(const float *pos, size_t nv, const uint32_t *idx, size_t nt,
			   float *nrm)
{
	memset(nrm, 0, 3 * nv * sizeof(float));
	for (size_t t = 0; t < nt; t++) {
		rd_vec3 n = tri_normal(pos, idx + 3 * t); /* length: twice the area */
		if (!rd_v3_finite(n))
			continue;
		for (int k = 0; k < 3; k++) {
			float *o = nrm + 3 * idx[3 * t + (size_t)k];
			o[0] += n.x;
			o[1] += n.y;
			o[2] += n.z;
		}
	}
}

/* Tangents from UV derivatives, accumulated per vertex (the sign comes out
 * of the bitangent); used where assimp gives none. */
static void uv_tangents(const float *pos, const float *uv, size_t nv, const uint32_t *idx,
			size_t nt, float *tan, float *bit)
{
	memset(tan, 0, 4 * nv * sizeof(float));
	memset(bit, 0, 3 * nv * sizeof(float));
	for (size_t t = 0; t < nt; t++) {
		const uint32_t *i = idx + 3 * t;
		rd_vec3 p0 = rd_v3(pos[3 * i[0]], pos[3 * i[0] + 1], pos[3 * i[0] + 2]);
		rd_vec3 e1 = rd_v3_sub(rd_v3(pos[3 * i[1]], pos[3 * i[1] + 1], pos[3 * i[1] + 2]), p0);
		rd_vec3 e2 = rd_v3_sub(rd_v3(pos[3 * i[2]], pos[3 * i[2] + 1], pos[3 * i[2] + 2]), p0);
		float du1 = uv[2 * i[1]] - uv[2 * i[0]], dv1 = uv[2 * i[1] + 1] - uv[2 * i[0] + 1];
		float du2 = uv[2 * i[2]] - uv[2 * i[0]], dv2 = uv[2 * i[2] + 1] - uv[2 * i[0] + 1];
		float det = du1 * dv2 - du2 * dv1;
		if (!(fabsf(det) > 1e-20f))
			continue;
		rd_vec3 tt = rd_v3_scale(rd_v3_sub(rd_v3_scale(e1, dv2), rd_v3_scale(e2, dv1)), 1.0f / det);
		rd_vec3 bb = rd_v3_scale(rd_v3_sub(rd_v3_scale(e2, du1), rd_v3_scale(e1, du2)), 1.0f / det);
		if (!rd_v3_finite(tt) || !rd_v3_finite(bb))
			continue;
		for (int k = 0; k < 3; k++) {
			float *o = tan + 4 * i[k], *q = bit + 3 * i[k];
			o[0] += tt.x; o[1] += tt.y; o[2] += tt.z;
			q[0] += bb.x; q[1] += bb.y; q[2] += bb.z;
		}
	}
}

struct mesh_stats {
	size_t bad_normals, bad_uvs, bad_tangents, bad_positions, skipped_prims, colours;
};

/* Adds the triangles of an emitting, untextured mesh one by one, pairing
 * the two halves of each triangulated quad so that rectangles become
 * rectangle lights (sampled by solid angle). */
static enum rd_status add_emitter(struct conv *c, const float *pos, const uint32_t *idx,
				  size_t nt, uint32_t material, struct rd_error *err)
{
	enum rd_status st;
	for (size_t t = 0; t < nt; t++) {
		const uint32_t *a = idx + 3 * t, *b = idx + 3 * (t + 1);
		uint32_t q[4];
		int quad = 0;
		rd_vec3 v[4];

		/* A = (p, q, r) and B = (p, r, s) in some rotation of each: the
		 * quad (p, q, r, s), which add_quad splits back into A and B */
		for (int k = 0; t + 1 < nt && k < 3 && !quad; k++)
			for (int j = 0; j < 3 && !quad; j++)
				if (b[j] == a[k] && b[(j + 1) % 3] == a[(k + 2) % 3]) {
					q[0] = a[k];
					q[1] = a[(k + 1) % 3];
					q[2] = a[(k + 2) % 3];
					q[3] = b[(j + 2) % 3];
					quad = 1;
				}
		for (int k = 0; k < (quad ? 4 : 3); k++) {
			uint32_t i = quad ? q[k] : a[k];
			v[k] = rd_v3(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
		}
		if (quad) {
			if ((st = rd_scene_builder_add_quad(c->b, v, material, err)))
				return st;
			t++;
		} else if ((st = rd_scene_builder_add_triangle(c->b, v[0], v[1], v[2], material, err))) {
			return st;
		}
	}
	return RD_OK;
}

static enum rd_status convert_mesh(struct conv *c, const struct aiMesh *am,
				   const uint8_t *drop, struct mesh_stats *ms, struct rd_error *err)
{
	size_t nv = am->mNumVertices, nt = 0;
	float *pos = NULL, *nrm = NULL, *uv = NULL, *tan = NULL, *bit = NULL;
	uint32_t *idx = NULL, material;
	enum rd_status st;
	int has_uv = am->mTextureCoords[0] != NULL;

	if ((st = model_material(c, am->mMaterialIndex, &material, err)))
		return st;
	pos = rd_malloc(3 * nv * sizeof(float));
	nrm = rd_malloc(3 * nv * sizeof(float));
	idx = rd_malloc(3 * (am->mNumFaces ? am->mNumFaces : 1) * sizeof(uint32_t));
	if (has_uv) {
		uv = rd_malloc(2 * nv * sizeof(float));
		tan = rd_malloc(4 * nv * sizeof(float));
		bit = rd_malloc(3 * nv * sizeof(float));
	}
	if (!pos || !nrm || !idx || (has_uv && (!uv || !tan || !bit))) {
		st = rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", c->who);
		goto out;
	}

	/* Positions, then the triangles that survive */
	for (size_t v = 0; v < nv; v++) {
		rd_vec3 p = rd_v3(am->mVertices[v].x, am->mVertices[v].y, am->mVertices[v].z);
		if (c->has_xform)
			p = xform_point(c, p);
		pos[3 * v] = p.x;
		pos[3 * v + 1] = p.y;
		pos[3 * v + 2] = p.z;
	}
	for (unsigned f = 0; f < am->mNumFaces; f++) {
		const struct aiFace *fc = &am->mFaces[f];
		int finite = 1;
		if (fc->mNumIndices != 3) {
			ms->skipped_prims++;
			continue;
		}
		if (drop[f])
			continue;
		for (int k = 0; k < 3; k++) {
			const float *p = pos + 3 * fc->mIndices[k];
			finite &= isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
		}
		if (!finite) {
			ms->bad_positions++;
			continue;
		}
		idx[3 * nt] = fc->mIndices[0];
		/* a mirroring transform turns the winding: swap to keep the
		 * geometric normal on the side the file meant */
		idx[3 * nt + 1] = fc->mIndices[c->mirror ? 2 : 1];
		idx[3 * nt + 2] = fc->mIndices[c->mirror ? 1 : 2];
		nt++;
	}
	if (nt == 0)
		goto out;
	unsigned mi = am->mMaterialIndex < c->sc->mNumMaterials ? am->mMaterialIndex : 0;
	if (c->override < 0 && (c->mat_lit[mi] & MAT_PLAIN_EMIT)) {
		st = add_emitter(c, pos, idx, nt, material, err);
		goto out;
	}

	/* Normals: the file's or assimp's, else ours; unit length, finite */
	if (am->mNormals) {
		for (size_t v = 0; v < nv; v++) {
			rd_vec3 n = rd_v3(am->mNormals[v].x, am->mNormals[v].y, am->mNormals[v].z);
			if (c->has_xform)
				n = xform_dir(c->nm, 3, n);
			nrm[3 * v] = n.x;
			nrm[3 * v + 1] = n.y;
			nrm[3 * v + 2] = n.z;
		}
	} else {
		/* own_normals mode, or assimp gave none: from the (transformed,
		 * rewound) triangles, so they face the way the file meant */
		smooth_normals(pos, nv, idx, nt, nrm);
	}
	for (size_t v = 0; v < nv; v++) {
		rd_vec3 n = rd_v3(nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]);
		float l = rd_v3_len(n);
		if (!(l > 0) || !isfinite(l)) {
			n = rd_v3(0, 0, 0); /* fixed below from a face */
		} else {
			n = rd_v3_scale(n, 1.0f / l);
		}
		nrm[3 * v] = n.x;
		nrm[3 * v + 1] = n.y;
		nrm[3 * v + 2] = n.z;
	}
	for (size_t t = 0; t < nt; t++) {
		rd_vec3 fn = rd_v3_norm(tri_normal(pos, idx + 3 * t));
		if (!rd_v3_finite(fn) || !(rd_v3_len(fn) > 0))
			fn = rd_v3(0, 1, 0);
		for (int k = 0; k < 3; k++) {
			float *n = nrm + 3 * idx[3 * t + (size_t)k];
			if (n[0] == 0 && n[1] == 0 && n[2] == 0) {
				n[0] = fn.x;
				n[1] = fn.y;
				n[2] = fn.z;
				ms->bad_normals++;
			}
		}
	}

	/* UVs and tangents (x, y, z, sign: bitangent = sign * n x t) */
	if (has_uv) {
		const struct aiVector3D *tc = am->mTextureCoords[0];
		for (size_t v = 0; v < nv; v++) {
			uv[2 * v] = tc[v].x;
			uv[2 * v + 1] = tc[v].y;
			if (!isfinite(uv[2 * v]) || !isfinite(uv[2 * v + 1])) {
				uv[2 * v] = uv[2 * v + 1] = 0;
				ms->bad_uvs++;
			}
		}
		int from_assimp = am->mTangents && am->mBitangents;
		if (from_assimp) {
			for (size_t v = 0; v < nv; v++) {
				memcpy(tan + 4 * v, &am->mTangents[v], 3 * sizeof(float));
				memcpy(bit + 3 * v, &am->mBitangents[v], 3 * sizeof(float));
			}
		} else {
			uv_tangents(pos, uv, nv, idx, nt, tan, bit);
		}
		for (size_t v = 0; v < nv; v++) {
			rd_vec3 n = rd_v3(nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]);
			rd_vec3 t = rd_v3(tan[4 * v], tan[4 * v + 1], tan[4 * v + 2]);
			rd_vec3 bt = rd_v3(bit[3 * v], bit[3 * v + 1], bit[3 * v + 2]);
			if (c->has_xform && from_assimp) {
				t = xform_dir(c->m, 4, t);
				bt = xform_dir(c->m, 4, bt);
			}
			/* Gram-Schmidt against the shading normal */
			t = rd_v3_sub(t, rd_v3_scale(n, rd_v3_dot(n, t)));
			float l = rd_v3_len(t);
			if (!(l > 1e-12f) || !isfinite(l)) {
				rd_vec3 b2;
				rd_v3_basis(n, &t, &b2);
				if (rd_v3_len(bt) > 0 && rd_v3_finite(bt))
					ms->bad_tangents++;
			} else {
				t = rd_v3_scale(t, 1.0f / l);
			}
			tan[4 * v] = t.x;
			tan[4 * v + 1] = t.y;
			tan[4 * v + 2] = t.z;
			tan[4 * v + 3] = rd_v3_dot(rd_v3_cross(n, t), bt) < 0 ? -1.0f : 1.0f;
		}
	}
	st = rd_scene_builder_add_mesh(c->b, pos, nrm, uv, has_uv ? tan : NULL, nv, idx, nt,
				       material, err);
out:
	rd_free(pos);
	rd_free(nrm);
	rd_free(uv);
	rd_free(tan);
	rd_free(bit);
	rd_free(idx);
	return st;
}

/* Fills the transform fields of c from a row-major 4x4 (NULL: identity). */
static enum rd_status set_xform(struct conv *c, const float *x, struct rd_error *err)
{
	if (!x)
		return RD_OK;
	for (int i = 0; i < 16; i++)
		if (!isfinite(x[i]))
			return rd_error_set(err, RD_ERR_INPUT, "%s: transform is not finite", c->who);
	if (x[12] != 0 || x[13] != 0 || x[14] != 0 || x[15] != 1)
		return rd_error_set(err, RD_ERR_INPUT, "%s: transform's last row is not 0 0 0 1", c->who);
	memcpy(c->m, x, 12 * sizeof(float));
	const float *m = c->m;
	/* cofactors of the 3x3 (rows of 4): inverse transpose = cof / det */
	float cof[9] = {
		m[5] * m[10] - m[6] * m[9], m[6] * m[8] - m[4] * m[10], m[4] * m[9] - m[5] * m[8],
		m[2] * m[9] - m[1] * m[10], m[0] * m[10] - m[2] * m[8], m[1] * m[8] - m[0] * m[9],
		m[1] * m[6] - m[2] * m[5], m[2] * m[4] - m[0] * m[6], m[0] * m[5] - m[1] * m[4]};
	float det = m[0] * cof[0] + m[1] * cof[1] + m[2] * cof[2];
	if (!(fabsf(det) > 1e-30f))
		return rd_error_set(err, RD_ERR_INPUT, "%s: transform is singular", c->who);
	for (int i = 0; i < 9; i++)
		c->nm[i] = cof[i] / det;
	c->mirror = det < 0;
	c->has_xform = 1;
	return RD_OK;
}

/* A glTF's JSON into c->gltf: from the inflated bytes of a .gz, else from
 * the file (a .glb's header and JSON chunk only). Nothing on any failure:
 * the import that follows reports the file's faults. */
static void gltf_extras(struct conv *c, const struct io *io, const char *path)
{
	if (io->main) {
		(void)rd_scene__gltf_info(io->main, io->main_size, &c->gltf);
		return;
	}
	FILE *f = rd_scene__fopen_inside(c->b->root, path);
	unsigned char head[20], *buf = NULL;
	size_t n = f ? fread(head, 1, sizeof(head), f) : 0, size = 0;
	uint32_t h[5];
	memcpy(h, head, sizeof(h));
	if (n == sizeof(head) && memcmp(head, "glTF", 4) == 0) {
		/* the header and the JSON chunk */
		if (h[3] <= RD_SCENE_MAX_FILE_BYTES && (buf = rd_malloc(20 + (size_t)h[3]))) {
			memcpy(buf, head, 20);
			size = 20 + fread(buf + 20, 1, h[3], f);
		}
	} else if (f) {
		fclose(f);
		f = NULL;
		buf = read_all(c->b->root, path, &size);
	}
	if (f)
		fclose(f);
	if (buf)
		(void)rd_scene__gltf_info(buf, size, &c->gltf);
	rd_free(buf);
}

/* A .glb whose bytes (io->main, or the file) fall short of the total
 * length its header declares: held in io->main padded with zeros to that
 * length, with a warning. */
static enum rd_status pad_glb(struct conv *c, struct io *io, const char *path,
			      struct rd_error *err)
{
	unsigned long long want = c->gltf.glb_length;
	size_t have = io->main_size;
	unsigned char *d;
	if (!want || want > RD_SCENE_MAX_FILE_BYTES)
		return RD_OK;
	if (!io->main) {
		struct stat sb;
		if (stat(path, &sb) != 0 || (unsigned long long)sb.st_size >= want)
			return RD_OK;
		if (!(d = rd_calloc(1, (size_t)want)))
			return rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", c->who);
		FILE *f = rd_scene__fopen_inside(c->b->root, path);
		have = f ? fread(d, 1, (size_t)want, f) : 0;
		if (f)
			fclose(f);
	} else {
		if (have >= want)
			return RD_OK;
		if (!(d = rd_calloc(1, (size_t)want)))
			return rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", c->who);
		memcpy(d, io->main, have);
		rd_free(io->main);
	}
	io->main = d;
	io->main_size = (size_t)want;
	rd_scene__warn_once(c->b, "%s: holds %zu of the %llu bytes its header declares "
			    "(truncated?): the rest read as zeros", c->who, have, want);
	return RD_OK;
}

/* Warns of each extension a glTF uses that rayd ignores (assimp may read
 * more of them, but nothing here uses what it reads) */
static void gltf_warn_extensions(struct conv *c)
{
	/* read (ior, transmission, emissive strength), or warned of per
	 * material (texture transforms) */
	static const char *const handled[] = {"KHR_materials_ior", "KHR_materials_transmission",
					      "KHR_materials_emissive_strength",
					      "KHR_texture_transform"};
	const struct rd_gltf_info *g = &c->gltf;
	for (int k = 0; k < g->nused; k++) {
		int known = 0, required = 0;
		for (size_t j = 0; j < sizeof(handled) / sizeof(handled[0]); j++)
			known |= strcmp(g->used[k], handled[j]) == 0;
		if (known)
			continue;
		for (int j = 0; j < g->nrequired; j++)
			required |= strcmp(g->used[k], g->required[j]) == 0;
		rd_scene__warn_once(c->b, "%s: glTF extension %s is not supported, ignored%s", c->who,
				    g->used[k],
				    required ? " (the file requires it: the render may be wrong)" : "");
	}
	/* a required extension the file forgot to list as used */
	for (int j = 0; j < g->nrequired; j++) {
		int listed = 0;
		for (int k = 0; k < g->nused; k++)
			listed |= strcmp(g->used[k], g->required[j]) == 0;
		if (!listed)
			rd_scene__warn_once(c->b, "%s: glTF extension %s is required by the file but "
					    "not supported, ignored (the render may be wrong)", c->who,
					    g->required[j]);
	}
}

enum rd_status rd_scene__model_add(struct rd_scene_builder *b, const char *path,
				   const float *xform, long material_index, const char *field,
				   int *has_emitter, struct rd_error *err)
{
	return rd_scene__model_add_remap(b, path, xform, material_index, NULL, 0, field, has_emitter,
					 err);
}

enum rd_status rd_scene__model_add_remap(struct rd_scene_builder *b, const char *path,
					 const float *xform, long material_index,
					 struct rd_model_remap *remap, size_t nremap,
					 const char *field, int *has_emitter,
					 struct rd_error *err)
{
	struct io io;
	struct conv c;
	struct mesh_stats ms;
	const struct aiScene *sc = NULL;
	uint8_t *drop = NULL;
	char who[PATH_MAX + 200], why[160], repaired[200];
	size_t ntris = 0, ndup = 0, nrev = 0, noverlap = 0, dropped = 0, nvirt;
	char *virt = NULL;
	enum rd_status st;
	int own_normals = 0;
	enum rd_model_format fmt = rd_scene__model_format(path);

	if (has_emitter)
		*has_emitter = 0;
	snprintf(who, sizeof(who), "%s%s%s", field ? field : "", field ? ": " : "", path);
	if (!fmt)
		return rd_error_set(err, RD_ERR_INPUT,
				    "%s: unknown model format (.obj, .ply, .gltf, .glb, optionally .gz)",
				    who);
	memset(&io, 0, sizeof(io));
	memset(&c, 0, sizeof(c));
	memset(&ms, 0, sizeof(ms));
	c.b = b;
	c.fmt = fmt;
	c.who = who;
	c.path = path;
	c.override = material_index;
	c.remap = remap;
	c.nremap = nremap;
	if ((st = set_xform(&c, xform, err)))
		return st;

	/* The file itself: inside the root, a readable regular file
	 * (RD_ERR_IO; never opened otherwise, as a FIFO would block),
	 * inflated when .gz */
	struct stat sb;
	if (rd_scene__inside(b->root, path) < 0)
		return rd_error_set(err, RD_ERR_INPUT, "%s: leaves the scene root", who);
	io.root = b->root;
	if (stat(path, &sb) != 0)
		return rd_error_set(err, RD_ERR_IO, "%s: cannot open: %s", who, strerror(errno));
	if (!S_ISREG(sb.st_mode))
		return rd_error_set(err, RD_ERR_IO, "%s: cannot open: not a regular file", who);
	nvirt = strlen(path);
	if (!(virt = rd_malloc(nvirt + 1)))
		return rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", who);
	memcpy(virt, path, nvirt + 1);
	if (nvirt > 3 && strcasecmp(virt + nvirt - 3, ".gz") == 0) {
		virt[nvirt - 3] = '\0';
		enum rd_status code;
		if (!(io.main = gunzip(b->root, path, &io.main_size, &code, why, sizeof(why)))) {
			rd_free(virt);
			return rd_error_set(err, code, "%s: %s", who, why);
		}
	} else {
		FILE *f = rd_scene__fopen_inside(b->root, path);
		if (!f) {
			rd_free(virt);
			return rd_error_set(err, errno == EACCES && b->root ? RD_ERR_INPUT : RD_ERR_IO,
					    "%s: cannot open: %s", who,
					    errno == EACCES && b->root ? "it leaves the scene root"
								       : strerror(errno));
		}
		fclose(f);
	}
	/* a glTF's JSON, for what assimp leaves out; a .glb shorter than its
	 * header says, padded as pad_buffer pads a buffer file */
	io.b = b;
	io.who = who;
	if (fmt == RD_MODEL_GLTF) {
		gltf_extras(&c, &io, path);
		io.gltf = &c.gltf;
		if ((st = pad_glb(&c, &io, path, err))) {
			rd_free(virt);
			rd_free(io.main);
			rd_scene__gltf_info_release(&c.gltf);
			return st;
		}
	}
	io.virt = virt;
	io.fio.OpenProc = io_open;
	io.fio.CloseProc = io_close;
	io.fio.UserData = (char *)(void *)&io;
	{
		const char *slash = strrchr(path, '/');
		if (!slash)
			snprintf(c.dir, sizeof(c.dir), ".");
		else if (slash == path)
			snprintf(c.dir, sizeof(c.dir), "/");
		else
			snprintf(c.dir, sizeof(c.dir), "%.*s", (int)(slash - path), path);
	}

	/* Import, with assimp's messages collected */
	pthread_mutex_lock(&import_lock);
	struct aiLogStream stream = {io_log, (char *)(void *)&io};
	aiAttachLogStream(&stream);
	sc = import(&io, who, &own_normals, &dropped, repaired, sizeof(repaired), err);
	aiDetachLogStream(&stream);
	pthread_mutex_unlock(&import_lock);
	rd_free(io.main);
	io.main = NULL;
	for (int i = 0; i < io.nlogs; i++)
		rd_scene_builder_warn(b, "%s: assimp: %s", who, io.logs[i]);
	if (io.more_logs)
		rd_scene_builder_warn(b, "%s: assimp: %d more messages", who, io.more_logs);
	if (io.nmissing)
		rd_scene_builder_warn(b, "%s: material \"%s\"%s is used but its .mtl does not define it: "
				      "those faces get a default material (grey Lambert, albedo 0.6)",
				      who, io.missing_mat, io.nmissing > 1 ? " (and others)" : "");
	if (io.escaped[0]) {
		st = rd_error_set(err, RD_ERR_INPUT, "%s: side file %s: leaves the scene root", who,
				  io.escaped);
		goto out;
	}
	if (!sc) {
		st = err ? err->code : RD_ERR_INPUT;
		if (io.nomem && st == RD_ERR_INPUT)
			st = rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", who);
		goto out;
	}
	c.sc = sc;
	gltf_warn_extensions(&c);
	if (*repaired)
		rd_scene_builder_warn(b, "%s: repaired what assimp's validation refused: %s", who,
				      repaired);
	if (dropped)
		rd_scene_builder_warn(b, "%s: %zu broken faces dropped (truncated file?)", who, dropped);

	/* Triangles: count, cap, duplicates */
	for (unsigned i = 0; i < sc->mNumMeshes; i++)
		if (sc->mMeshes[i]->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)
			ntris += sc->mMeshes[i]->mNumFaces;
		else
			ms.skipped_prims += sc->mMeshes[i]->mNumFaces;
	if (ntris > RD_SCENE_MAX_TRIANGLES) {
		st = rd_error_set(err, RD_ERR_INPUT, "%s: more than %u triangles", who,
				  RD_SCENE_MAX_TRIANGLES);
		goto out;
	}
	if (!(drop = rd_calloc(ntris ? ntris : 1, 1)) ||
	    !(c.mat_map = rd_malloc((sc->mNumMaterials + 1) * sizeof(long))) ||
	    !(c.mat_lit = rd_calloc(sc->mNumMaterials + 1, 1))) {
		st = rd_error_set(err, RD_ERR_NOMEM, "%s: out of memory", who);
		goto out;
	}
	for (unsigned i = 0; i <= sc->mNumMaterials; i++)
		c.mat_map[i] = -1;
	if (ntris <= RD_MODEL_DEDUPE_MAX &&
	    ((st = find_duplicates(sc, ntris, drop, &ndup, &nrev, err)) ||
	     (ntris <= RD_MODEL_OVERLAP_MAX && (st = find_overlaps(sc, ntris, drop, &noverlap, err)))))
		goto out;
	if (ndup)
		rd_scene_builder_warn(b, "%s: %zu duplicate triangles removed (exact copies of another face)",
				      who, ndup);
	if (nrev)
		rd_scene_builder_warn(b, "%s: %zu triangles repeat another's corners wound the other way "
				      "(folds, or two-sided sheets); kept", who, nrev);
	if (noverlap)
		rd_scene_builder_warn(b, "%s: %zu pairs of coplanar triangles overlap (they z-fight: "
				      "either may show where both lie); kept", who, noverlap);

	/* Meshes, materials and textures */
	size_t base = 0, added = b->scene->ntriangles;
	for (unsigned i = 0; i < sc->mNumMeshes; i++) {
		const struct aiMesh *am = sc->mMeshes[i];
		if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE))
			continue;
		if (am->mColors[0])
			ms.colours++;
		if ((st = convert_mesh(&c, am, drop + base, &ms, err)))
			goto out;
		base += am->mNumFaces;
	}
	added = b->scene->ntriangles - added;
	if (ms.skipped_prims)
		rd_scene_builder_warn(b, "%s: %zu point and line primitives skipped", who, ms.skipped_prims);
	if (ms.colours)
		rd_scene_builder_warn(b, "%s: vertex colours ignored (%zu meshes)", who, ms.colours);
	if (ms.bad_positions)
		rd_scene_builder_warn(b, "%s: %zu triangles with non-finite positions dropped", who,
				      ms.bad_positions);
	if (ms.bad_normals)
		rd_scene_builder_warn(b, "%s: %zu vertex normals missing or degenerate: face normals used",
				      who, ms.bad_normals);
	if (ms.bad_uvs)
		rd_scene_builder_warn(b, "%s: %zu non-finite UVs set to 0", who, ms.bad_uvs);
	if (ms.bad_tangents)
		rd_scene_builder_warn(b, "%s: %zu degenerate tangents replaced", who, ms.bad_tangents);
	if (added == 0) {
		st = rd_error_set(err, RD_ERR_INPUT, "%s: no triangles", who);
		goto out;
	}
	for (unsigned i = 0; i < sc->mNumMaterials; i++)
		if (c.mat_lit[i] & MAT_LIGHT)
			c.has_emitter = 1;
	if (c.override >= 0 && rd_v3_maxc(b->scene->materials[c.override].radiance) > 0)
		c.has_emitter = 1;
	if (has_emitter)
		*has_emitter = c.has_emitter;
	for (size_t k = 0; k < nremap && c.override < 0; k++)
		if (!remap[k].used)
			rd_scene_builder_warn(b, "%s: materials: the file has no material \"%s\", "
					      "ignored", who, remap[k].from);
	st = RD_OK;
out:
	if (sc) {
		pthread_mutex_lock(&import_lock);
		aiReleaseImport(sc);
		pthread_mutex_unlock(&import_lock);
	}
	io_close_all(&io);
	rd_free(io.main);
	rd_free(virt);
	rd_free(drop);
	rd_free(c.mat_map);
	rd_free(c.mat_lit);
	rd_scene__gltf_info_release(&c.gltf);
	return st;
}

/* --- A model given directly as SCENE --- */

/* Projected solid angle of a w x h rectangle seen from a point on its axis
 * at distance d (the sum of four corner form factors, times pi). */
static double rect_projected_solid_angle(double w, double h, double d)
{
	double a = 0.5 * w / d, b = 0.5 * h / d;
	double sa = sqrt(1 + a * a), sb = sqrt(1 + b * b);
	return 2.0 * (a / sa * atan(b / sa) + b / sb * atan(a / sb));
}

static void bounds(const struct rd_scene *s, rd_vec3 *lo, rd_vec3 *hi)
{
	*lo = rd_v3(INFINITY, INFINITY, INFINITY);
	*hi = rd_v3(-INFINITY, -INFINITY, -INFINITY);
	for (size_t i = 0; i < 3 * s->ntriangles; i++) {
		const float *p = s->positions + 3 * s->indices[i];
		*lo = rd_v3(fminf(lo->x, p[0]), fminf(lo->y, p[1]), fminf(lo->z, p[2]));
		*hi = rd_v3(fmaxf(hi->x, p[0]), fmaxf(hi->y, p[1]), fmaxf(hi->z, p[2]));
	}
}

/* The side a model is seen from: the axis direction its triangles' summed
 * area vector (sum of n A over the unit normals n of its triangles)
 * points along most, where that is more than a tenth of their total area,
 * else +Z. A closed surface sums to 0 (seen from +Z, as before); a room or
 * box left open on one side, its walls facing in, sums to the missing
 * wall's area along the way out: the camera looks in through it (the
 * measured Cornell box, open towards -Z). *up: the camera's. */
static rd_vec3 view_side(const struct rd_scene *s, rd_vec3 *up)
{
	double n[3] = {0, 0, 0}, total = 0;
	for (size_t t = 0; t < s->ntriangles; t++) {
		const float *p0 = s->positions + 3 * s->indices[3 * t];
		const float *p1 = s->positions + 3 * s->indices[3 * t + 1];
		const float *p2 = s->positions + 3 * s->indices[3 * t + 2];
		double u[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
		double v[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
		double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
			       u[0] * v[1] - u[1] * v[0]};
		for (int k = 0; k < 3; k++)
			n[k] += 0.5 * c[k];
		total += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
	}
	int axis = 2, sign = 1;
	double best = 0;
	for (int k = 0; k < 3; k++)
		if (fabs(n[k]) > best) {
			best = fabs(n[k]);
			axis = k;
			sign = n[k] < 0 ? -1 : 1;
		}
	if (!(best > 0.1 * total) || !isfinite(best)) {
		axis = 2;
		sign = 1;
	}
	rd_vec3 d = rd_v3(0, 0, 0);
	if (axis == 0)
		d.x = (float)sign;
	else if (axis == 1)
		d.y = (float)sign;
	else
		d.z = (float)sign;
	/* up +Y, or for a view along Y the image's top towards -Z from
	 * above, +Z from below */
	*up = axis == 1 ? rd_v3(0, 0, (float)-sign) : rd_v3(0, 1, 0);
	return d;
}

/* The default rig (protocol/scene-format.md): a 1-nit background and a
 * square key light of side 2R at c + 2R (up + d) for a camera on side d
 * with up vector up (c + R (0, 2, 2) from +Z), facing c, whose radiance
 * gives an illuminance of 4 pi lux at c on a surface facing it. */
static enum rd_status add_default_rig(struct rd_scene_builder *b, rd_vec3 c, float r, rd_vec3 d,
				      rd_vec3 up, struct rd_error *err)
{
	struct rd_material m;
	uint32_t index;
	enum rd_status st;
	rd_vec3 centre = rd_v3_add(c, rd_v3_scale(rd_v3_add(up, d), 2 * r));
	rd_vec3 e1 = rd_v3_scale(rd_v3_cross(up, d), 2 * r); /* the camera's right */
	rd_vec3 e2 = rd_v3_scale(rd_v3_sub(d, up), 2 * r / sqrtf(2.0f)); /* e1 x e2 faces c */
	rd_vec3 v0 = rd_v3_sub(centre, rd_v3_scale(rd_v3_add(e1, e2), 0.5f));
	rd_vec3 v[4] = {v0, rd_v3_add(v0, e1), rd_v3_add(v0, rd_v3_add(e1, e2)), rd_v3_add(v0, e2)};
	float radiance = (float)(4.0 * M_PI / rect_projected_solid_angle(2, 2, 2 * sqrt(2.0)));

	rd_material_init(&m, "default key light", RD_MAT_EMITTER);
	m.radiance = rd_v3(radiance, radiance, radiance);
	if ((st = rd_scene_builder_add_material(b, &m, &index, err)))
		return st;
	b->scene->background = rd_v3(1, 1, 1);
	return rd_scene_builder_add_quad(b, v, index, err);
}

enum rd_status rd_scene_load_model(const char *path, const char *root, struct rd_scene **out,
				   struct rd_error *err)
{
	struct rd_scene_builder b;
	enum rd_status st;
	int lit = 0;
	rd_vec3 lo, hi, c;
	float r;
	const char *base = strrchr(path, '/');

	*out = NULL;
	if ((st = rd_scene_builder_init(&b, err)))
		return st;
	snprintf(b.scene->name, sizeof(b.scene->name), "%s", base ? base + 1 : path);
	b.root = root;
	if ((st = rd_scene__model_add(&b, path, NULL, -1, NULL, &lit, err)))
		goto out;

	/* The camera: from the model's open side (view_side; +Z for a closed
	 * one) towards the bounds centre, the bounding sphere filling a 40
	 * degree vertical field of view */
	bounds(b.scene, &lo, &hi);
	c = rd_v3_scale(rd_v3_add(lo, hi), 0.5f);
	r = 0.5f * rd_v3_len(rd_v3_sub(hi, lo));
	if (!(r > 0) || !isfinite(r))
		r = 1.0f;
	rd_vec3 up, side = view_side(b.scene, &up);
	b.scene->camera.origin = rd_v3_add(c, rd_v3_scale(side, r / sinf(20.0f * (float)M_PI / 180.0f)));
	b.scene->camera.target = c;
	b.scene->camera.up = up;
	b.scene->camera.vfov_deg = 40.0f;
	if (!lit) {
		rd_scene_builder_warn(&b, "no lights in %s: added the default rig", path);
		if ((st = add_default_rig(&b, c, r, side, up, err)))
			goto out;
	}
	st = rd_scene_builder_finish(&b, out, err);
out:
	rd_scene_builder_release(&b);
	return st;
}
