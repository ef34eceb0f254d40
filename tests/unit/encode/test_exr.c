/* Unit tests for encode/exr.c: bit-exact float round trips, chromaticities,
 * HALF/UINT files made by hand, and every error path. */
#include <dirent.h>
#include <errno.h>
#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/mem.h"
#include "encode/encode.h"
#include "scene/exr_read.h"
#include "../test.h"

static char tmpdir[64];

static void make_tmpdir(void)
{
	snprintf(tmpdir, sizeof(tmpdir), "/tmp/rd_test_exr.XXXXXX");
	if (!mkdtemp(tmpdir)) {
		perror("mkdtemp");
		exit(1);
	}
}

/* Removes every file in tmpdir (tests leave no directories behind except
 * the ones they remove themselves), then tmpdir itself. */
static void remove_tmpdir(void)
{
	DIR *d = opendir(tmpdir);
	struct dirent *e;
	char p[512];

	if (!d)
		return;
	while ((e = readdir(d))) {
		if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
			continue;
		snprintf(p, sizeof(p), "%s/%s", tmpdir, e->d_name);
		if (unlink(p) != 0)
			rmdir(p);
	}
	closedir(d);
	rmdir(tmpdir);
}

static void tmp_path(char *buf, size_t size, const char *name)
{
	snprintf(buf, size, "%s/%s", tmpdir, name);
}

static int count_dir_entries(const char *dir)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int n = 0;

	if (!d)
		return -1;
	while ((e = readdir(d)))
		if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
			n++;
	closedir(d);
	return n;
}

static uint32_t bits_of(float f)
{
	uint32_t u;
	memcpy(&u, &f, 4);
	return u;
}

static float float_of(uint32_t u)
{
	float f;
	memcpy(&f, &u, 4);
	return f;
}

/* A value that differs per channel, pixel and row, with the special values
 * sprinkled in so every chunk of a large image sees some. */
static float pattern(int c, int x, int y)
{
	static const float special[] = {-1.5f, 1e-30f, 1e30f, -1e30f, 0.0f,
					-0.0f, 65504.0f, 3.14159274f};
	unsigned k = (unsigned)(x * 7 + y * 13 + c * 5);
	if (k % 11 == 0)
		return special[(k / 11) % 8];
	return (float)(c + 1) * 0.125f + (float)x * 0.001f - (float)y * 1.25f;
}

/* Writes nchan channels (names) of a w x h image stored interleaved with
 * a padded row (or planar when interleaved == 0), reads it back and checks
 * every float bit for bit, looked up by name. */
static void roundtrip(int w, int h, const char *const *names, int nchan,
		      int interleaved)
{
	struct rd_exr_channel ch[16];
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];
	size_t pstride = interleaved ? (size_t)nchan : 1;
	size_t rstride = interleaved ? (size_t)w * nchan + 3 : (size_t)w + 1;
	size_t plane = rstride * (size_t)h;
	float *buf = calloc(interleaved ? plane : plane * nchan, sizeof(float));
	int bad = 0;

	tmp_path(path, sizeof(path), "rt.exr");
	for (int c = 0; c < nchan; c++) {
		float *base = interleaved ? buf + c : buf + plane * c;
		for (int y = 0; y < h; y++)
			for (int x = 0; x < w; x++)
				base[y * rstride + x * pstride] = pattern(c, x, y);
		ch[c] = (struct rd_exr_channel){names[c], base, pstride,
						rstride};
	}
	CHECK(rd_exr_write(path, w, h, ch, nchan, NULL, &err) == RD_OK);
	CHECK(err.msg[0] == '\0');
	CHECK(rd_exr_read(path, &img, &err) == RD_OK);
	CHECK(img.width == w && img.height == h);
	CHECK(img.nchannels == nchan);
	CHECK(!img.has_chroma);
	for (int c = 0; c < nchan && img.nchannels == nchan; c++) {
		const float *p = rd_exr_image_plane(&img, names[c]);
		CHECK(p != NULL);
		if (!p)
			continue;
		for (int y = 0; y < h; y++)
			for (int x = 0; x < w; x++)
				if (bits_of(p[y * w + x]) !=
				    bits_of(pattern(c, x, y))) {
					if (bad++ < 5)
						printf("  %s(%d,%d) = %.9g, "
						       "want %.9g\n",
						       names[c], x, y,
						       p[y * w + x],
						       pattern(c, x, y));
				}
	}
	CHECK(bad == 0);
	rd_exr_image_release(&img);
	CHECK(img.planes == NULL && img.nchannels == 0);
	unlink(path);
	free(buf);
}

static void test_exr_roundtrip_1x1_rgb(void)
{
	static const char *const n[] = {"R", "G", "B"};
	roundtrip(1, 1, n, 3, 1);
	roundtrip(1, 1, n, 3, 0);
}

static void test_exr_roundtrip_3x5_rgba(void)
{
	static const char *const n[] = {"R", "G", "B", "A"};
	roundtrip(3, 5, n, 4, 1);
	roundtrip(3, 5, n, 4, 0);
}

static void test_exr_roundtrip_257x129_aovs(void)
{
	/* Given out of sorted order: the file stores them sorted. */
	static const char *const n[] = {"variance.R", "spp", "R", "G", "B",
					"albedo.B", "A", "z"};
	roundtrip(257, 129, n, 8, 1);
	roundtrip(257, 129, n, 8, 0);
}

static void test_exr_roundtrip_single_channel(void)
{
	static const char *const n[] = {"spp"};
	roundtrip(17, 33, n, 1, 0);
}

static void test_exr_roundtrip_long_name(void)
{
	/* Names past 31 bytes need OpenEXR's long-name flag. */
	static const char *const n[] = {
		"aov.diffuse.indirect.variance.R.channel.xx", "Y"};
	roundtrip(5, 3, n, 2, 1);
}

static void test_exr_bit_patterns(void)
{
	static const uint32_t pat[] = {
		0x00000000u, 0x80000000u, /* +0, -0 */
		0x00000001u, 0x807fffffu, /* denormals */
		0x00800000u, 0x7f7fffffu, 0xff7fffffu, /* FLT_MIN, +-FLT_MAX */
		0x7f800000u, 0xff800000u, /* +-inf */
		0x7fc00000u, 0x7fc12345u, 0xffc00001u, /* quiet NaNs */
		0x3f800000u, 0xbfc00000u, 0x3eaaaaabu, /* 1, -1.5, 1/3 */
		0x0da24260u, 0x7149f2cau, /* 1e-30, 1e30 */
	};
	enum { NPAT = sizeof(pat) / sizeof(pat[0]), W = NPAT, H = 19 };
	static float px[H][W];
	struct rd_exr_channel ch = {"Y", &px[0][0], 1, W};
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];
	int bad = 0;

	CHECK(bits_of(1e-30f) == 0x0da24260u && bits_of(1e30f) == 0x7149f2cau);
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++)
			px[y][x] = float_of(pat[(x + y) % NPAT]);
	tmp_path(path, sizeof(path), "bits.exr");
	CHECK(rd_exr_write(path, W, H, &ch, 1, NULL, &err) == RD_OK);
	CHECK(rd_exr_read(path, &img, &err) == RD_OK);
	const float *p = rd_exr_image_plane(&img, "Y");
	CHECK(p != NULL && img.width == W && img.height == H);
	for (int i = 0; p && i < W * H; i++) {
		uint32_t want = pat[(i % W + i / W) % NPAT];
		if (bits_of(p[i]) != want && bad++ < 5)
			printf("  pixel %d: 0x%08x, want 0x%08x\n", i,
			       bits_of(p[i]), want);
	}
	CHECK(bad == 0);
	rd_exr_image_release(&img);
	unlink(path);
}

static void check_chroma_equal(const struct rd_chromaticities *a,
			       const struct rd_chromaticities *b)
{
	CHECK(bits_of(a->red_x) == bits_of(b->red_x));
	CHECK(bits_of(a->red_y) == bits_of(b->red_y));
	CHECK(bits_of(a->green_x) == bits_of(b->green_x));
	CHECK(bits_of(a->green_y) == bits_of(b->green_y));
	CHECK(bits_of(a->blue_x) == bits_of(b->blue_x));
	CHECK(bits_of(a->blue_y) == bits_of(b->blue_y));
	CHECK(bits_of(a->white_x) == bits_of(b->white_x));
	CHECK(bits_of(a->white_y) == bits_of(b->white_y));
}

static void test_exr_chromaticities_roundtrip(void)
{
	/* Rec.709 and ACES AP1 (SMPTE ST 2065-1 / S-2014-004). */
	const struct rd_chromaticities cs[2] = {
		RD_CHROMA_REC709,
		{0.713f, 0.293f, 0.165f, 0.830f, 0.128f, 0.044f, 0.32168f,
		 0.33767f},
	};
	float px[6] = {1, 2, 3, 4, 5, 6};
	struct rd_exr_channel ch = {"R", px, 1, 3};
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "chroma.exr");
	for (int i = 0; i < 2; i++) {
		CHECK(rd_exr_write(path, 3, 2, &ch, 1, &cs[i], &err) == RD_OK);
		CHECK(rd_exr_read(path, &img, &err) == RD_OK);
		CHECK(img.has_chroma == 1);
		check_chroma_equal(&img.chroma, &cs[i]);
		CHECK_NEAR(img.chroma.white_x, 0.3127 + i * (0.32168 - 0.3127),
			   1e-6);
		rd_exr_image_release(&img);
	}
	CHECK(rd_exr_write(path, 3, 2, &ch, 1, NULL, &err) == RD_OK);
	CHECK(rd_exr_read(path, &img, &err) == RD_OK);
	CHECK(img.has_chroma == 0);
	rd_exr_image_release(&img);
	unlink(path);
}

static void test_exr_plane_lookup(void)
{
	float r[4] = {1, 2, 3, 4}, g[4] = {5, 6, 7, 8}, v[4] = {9, 10, 11, 12};
	struct rd_exr_channel ch[3] = {
		{"variance.R", v, 1, 2}, {"R", r, 1, 2}, {"G", g, 1, 2}};
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "lookup.exr");
	CHECK(rd_exr_write(path, 2, 2, ch, 3, NULL, &err) == RD_OK);
	CHECK(rd_exr_read(path, &img, &err) == RD_OK);
	CHECK(img.nchannels == 3);
	/* The file's order is sorted: G, R, variance.R. */
	if (img.nchannels == 3) {
		CHECK(strcmp(img.names[0], "G") == 0);
		CHECK(strcmp(img.names[1], "R") == 0);
		CHECK(strcmp(img.names[2], "variance.R") == 0);
	}
	const float *pr = rd_exr_image_plane(&img, "R");
	const float *pg = rd_exr_image_plane(&img, "G");
	const float *pv = rd_exr_image_plane(&img, "variance.R");
	CHECK(pr && pr[0] == 1 && pr[3] == 4);
	CHECK(pg && pg[0] == 5 && pg[3] == 8);
	CHECK(pv && pv[0] == 9 && pv[3] == 12);
	CHECK(rd_exr_image_plane(&img, "r") == NULL);
	CHECK(rd_exr_image_plane(&img, "variance") == NULL);
	CHECK(rd_exr_image_plane(&img, "B") == NULL);
	CHECK(rd_exr_image_plane(&img, "") == NULL);
	CHECK(rd_exr_image_plane(&img, NULL) == NULL);
	CHECK(rd_exr_image_plane(NULL, "R") == NULL);
	rd_exr_image_release(&img);
	rd_exr_image_release(&img); /* a released image releases again */
	rd_exr_image_release(NULL);
	unlink(path);
}

/* A hand-built uncompressed scanline EXR (OpenEXR file layout, version 2):
 * header attributes, a line offset table, then one chunk per scanline. */
struct buf {
	unsigned char d[8192];
	size_t n;
};

static void put(struct buf *b, const void *p, size_t n)
{
	if (b->n + n > sizeof(b->d)) {
		printf("  test buffer overflow\n");
		exit(1);
	}
	memcpy(b->d + b->n, p, n);
	b->n += n;
}

static void put_u8(struct buf *b, unsigned v)
{
	unsigned char c = (unsigned char)v;
	put(b, &c, 1);
}

static void put_u16(struct buf *b, unsigned v)
{
	put_u8(b, v & 0xff);
	put_u8(b, (v >> 8) & 0xff);
}

static void put_u32(struct buf *b, uint32_t v)
{
	put_u16(b, v & 0xffff);
	put_u16(b, v >> 16);
}

static void put_u64(struct buf *b, uint64_t v)
{
	put_u32(b, (uint32_t)v);
	put_u32(b, (uint32_t)(v >> 32));
}

static void put_str(struct buf *b, const char *s) { put(b, s, strlen(s) + 1); }

static void put_attr(struct buf *b, const char *name, const char *type,
		     uint32_t size)
{
	put_str(b, name);
	put_str(b, type);
	put_u32(b, size);
}

enum { PT_UINT = 0, PT_HALF = 1, PT_FLOAT = 2 };

struct hand_chan {
	const char *name; /* sorted order */
	int type;
	const uint32_t *v; /* w * h raw samples (half in the low 16 bits) */
};

static void write_hand_exr(const char *path, int x0, int y0, int w, int h,
			   const struct hand_chan *ch, int nch)
{
	struct buf b = {.n = 0};
	uint32_t chsize = 1;
	size_t line = 0;

	put_u32(&b, 20000630); /* magic 76 2f 31 01 */
	put_u32(&b, 2);
	for (int c = 0; c < nch; c++) {
		chsize += (uint32_t)strlen(ch[c].name) + 1 + 16;
		line += (size_t)w * (ch[c].type == PT_HALF ? 2 : 4);
	}
	put_attr(&b, "channels", "chlist", chsize);
	for (int c = 0; c < nch; c++) {
		put_str(&b, ch[c].name);
		put_u32(&b, (uint32_t)ch[c].type);
		put_u32(&b, 0); /* pLinear + reserved */
		put_u32(&b, 1);
		put_u32(&b, 1);
	}
	put_u8(&b, 0);
	put_attr(&b, "compression", "compression", 1);
	put_u8(&b, 0); /* NO_COMPRESSION: one scanline a chunk */
	put_attr(&b, "dataWindow", "box2i", 16);
	put_u32(&b, (uint32_t)x0);
	put_u32(&b, (uint32_t)y0);
	put_u32(&b, (uint32_t)(x0 + w - 1));
	put_u32(&b, (uint32_t)(y0 + h - 1));
	put_attr(&b, "displayWindow", "box2i", 16);
	put_u32(&b, (uint32_t)x0);
	put_u32(&b, (uint32_t)y0);
	put_u32(&b, (uint32_t)(x0 + w - 1));
	put_u32(&b, (uint32_t)(y0 + h - 1));
	put_attr(&b, "lineOrder", "lineOrder", 1);
	put_u8(&b, 0);
	put_attr(&b, "pixelAspectRatio", "float", 4);
	put_u32(&b, 0x3f800000u);
	put_attr(&b, "screenWindowCenter", "v2f", 8);
	put_u64(&b, 0);
	put_attr(&b, "screenWindowWidth", "float", 4);
	put_u32(&b, 0x3f800000u);
	put_u8(&b, 0); /* end of header */

	size_t table = b.n;
	size_t first = table + 8 * (size_t)h;
	for (int y = 0; y < h; y++)
		put_u64(&b, first + (size_t)y * (8 + line));
	for (int y = 0; y < h; y++) {
		put_u32(&b, (uint32_t)(y0 + y));
		put_u32(&b, (uint32_t)line);
		for (int c = 0; c < nch; c++)
			for (int x = 0; x < w; x++) {
				uint32_t v = ch[c].v[y * w + x];
				if (ch[c].type == PT_HALF)
					put_u16(&b, v);
				else
					put_u32(&b, v);
			}
	}
	FILE *f = fopen(path, "wb");
	CHECK(f != NULL);
	if (f) {
		CHECK(fwrite(b.d, 1, b.n, f) == b.n);
		fclose(f);
	}
}

static void test_exr_read_half_rgba(void)
{
	/* Half bit patterns that are exact in float; a data window off the
	 * origin. Channels A, B, G, R in the file's sorted order. */
	enum { W = 3, H = 2 };
	static const uint32_t a[W * H] = {0x3c00, 0x3800, 0x0000,
					  0x3c00, 0x3c00, 0x3c00};
	static const uint32_t bb[W * H] = {0x4000, 0x4200, 0x4400,
					   0x4500, 0x4600, 0x4700};
	static const uint32_t g[W * H] = {0xc000, 0x7bff, 0x0001,
					  0x8000, 0x3555, 0x3e00};
	static const uint32_t r[W * H] = {0x3c00, 0x3800, 0x3400,
					  0x5640, 0xfbff, 0x1400};
	static const float fa[W * H] = {1, 0.5f, 0, 1, 1, 1};
	static const float fb[W * H] = {2, 3, 4, 5, 6, 7};
	static const float fg[W * H] = {-2, 65504, 5.9604644775390625e-8f,
					-0.0f, 0.333251953125f, 1.5f};
	static const float fr[W * H] = {1, 0.5f, 0.25f, 100, -65504,
					0.0009765625f};
	const struct hand_chan ch[4] = {{"A", PT_HALF, a},
					{"B", PT_HALF, bb},
					{"G", PT_HALF, g},
					{"R", PT_HALF, r}};
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "half.exr");
	write_hand_exr(path, -2, 3, W, H, ch, 4);
	CHECK(rd_exr_read(path, &img, &err) == RD_OK);
	if (err.msg[0])
		printf("  %s\n", err.msg);
	CHECK(img.width == W && img.height == H && img.nchannels == 4);
	const float *pa = rd_exr_image_plane(&img, "A");
	const float *pb = rd_exr_image_plane(&img, "B");
	const float *pg = rd_exr_image_plane(&img, "G");
	const float *pr = rd_exr_image_plane(&img, "R");
	CHECK(pa && pb && pg && pr);
	for (int i = 0; pa && pb && pg && pr && i < W * H; i++) {
		CHECK(bits_of(pa[i]) == bits_of(fa[i]));
		CHECK(bits_of(pb[i]) == bits_of(fb[i]));
		CHECK(bits_of(pg[i]) == bits_of(fg[i]));
		CHECK(bits_of(pr[i]) == bits_of(fr[i]));
	}
	rd_exr_image_release(&img);
	unlink(path);
}

static void test_exr_read_uint_and_mixed(void)
{
	enum { W = 4, H = 3 };
	static const uint32_t id[W * H] = {0, 1, 2, 3, 255, 65535, 65536,
					   16777216, 16777217, 123456789,
					   0x7fffffffu, 0xffffffffu};
	static const uint32_t y[W * H] = {0x3c00, 0xbc00, 0x7c00, 0xfc00,
					  0x0400, 0x03ff, 0x3555, 0x4900,
					  0x0000, 0x8000, 0x5bf8, 0x2e66};
	uint32_t z[W * H];
	const struct hand_chan ch[3] = {{"Y", PT_HALF, y},
					{"id", PT_UINT, id},
					{"z", PT_FLOAT, z}};
	static const float fy[W * H] = {1, -1, INFINITY, -INFINITY,
					6.103515625e-05f, 6.097555160522461e-05f,
					0.333251953125f, 10, 0, -0.0f, 255,
					0.0999755859375f};
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];

	for (int i = 0; i < W * H; i++)
		z[i] = bits_of((float)i * -0.75f + 1e-30f);
	tmp_path(path, sizeof(path), "mixed.exr");
	write_hand_exr(path, 10, -7, W, H, ch, 3);
	CHECK(rd_exr_read(path, &img, &err) == RD_OK);
	if (err.msg[0])
		printf("  %s\n", err.msg);
	CHECK(img.width == W && img.height == H && img.nchannels == 3);
	const float *pid = rd_exr_image_plane(&img, "id");
	const float *py = rd_exr_image_plane(&img, "Y");
	const float *pz = rd_exr_image_plane(&img, "z");
	CHECK(pid && py && pz);
	for (int i = 0; pid && py && pz && i < W * H; i++) {
		CHECK(pid[i] == (float)id[i]);
		CHECK(bits_of(py[i]) == bits_of(fy[i]));
		CHECK(bits_of(pz[i]) == z[i]);
	}
	if (pid)
		CHECK(pid[8] == 16777216.0f && pid[11] == 4294967296.0f);
	rd_exr_image_release(&img);
	unlink(path);
}

static void check_io_error(enum rd_status st, const struct rd_error *err,
			   const char *path)
{
	CHECK(st == RD_ERR_IO);
	CHECK(err->code == RD_ERR_IO);
	CHECK(strstr(err->msg, path) != NULL);
	if (st != RD_ERR_IO || !strstr(err->msg, path))
		printf("  got %d: %s\n", (int)st, err->msg);
}

static void test_exr_write_missing_dir(void)
{
	float px[1] = {1};
	struct rd_exr_channel ch = {"R", px, 1, 1};
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "no/such/dir/out.exr");
	check_io_error(rd_exr_write(path, 1, 1, &ch, 1, NULL, &err), &err,
		       path);
	CHECK(strstr(err.msg, "No such file or directory") != NULL);
}

static void test_exr_write_onto_directory_leaves_no_temp(void)
{
	float px[4] = {1, 2, 3, 4};
	struct rd_exr_channel ch = {"R", px, 1, 2};
	struct rd_error err = {0};
	char dir[256], path[300];

	/* The target is a directory: the rename fails, the temporary goes. */
	tmp_path(dir, sizeof(dir), "target");
	CHECK(mkdir(dir, 0755) == 0);
	CHECK(count_dir_entries(tmpdir) == 1);
	check_io_error(rd_exr_write(dir, 2, 2, &ch, 1, NULL, &err), &err, dir);
	CHECK(count_dir_entries(tmpdir) == 1);
	CHECK(rmdir(dir) == 0);

	/* A good write leaves exactly one file, and a second one replaces it. */
	snprintf(path, sizeof(path), "%s/over.exr", tmpdir);
	CHECK(rd_exr_write(path, 2, 2, &ch, 1, NULL, &err) == RD_OK);
	px[0] = 42;
	CHECK(rd_exr_write(path, 2, 2, &ch, 1, NULL, &err) == RD_OK);
	CHECK(count_dir_entries(tmpdir) == 1);
	struct rd_exr_image img;
	CHECK(rd_exr_read(path, &img, &err) == RD_OK);
	const float *p = rd_exr_image_plane(&img, "R");
	CHECK(p && p[0] == 42 && p[3] == 4);
	rd_exr_image_release(&img);
	unlink(path);
}

static void test_exr_write_bad_input(void)
{
	float px[4] = {0};
	struct rd_exr_channel ok = {"R", px, 1, 2};
	struct rd_exr_channel dup[2] = {{"R", px, 1, 2}, {"R", px, 1, 2}};
	struct rd_exr_channel noname = {"", px, 1, 2};
	struct rd_exr_channel nullname = {NULL, px, 1, 2};
	struct rd_exr_channel nodata = {"R", NULL, 1, 2};
	struct rd_exr_channel nostride = {"R", px, 0, 2};
	struct rd_exr_channel longname = {
		"0123456789012345678901234567890123456789012345678901234567890123",
		px, 1, 2};
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "bad.exr");
	CHECK(rd_exr_write(path, 0, 2, &ok, 1, NULL, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, path) != NULL);
	CHECK(rd_exr_write(path, 2, -1, &ok, 1, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 70000, 1, &ok, 1, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, &ok, 0, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, NULL, 1, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, dup, 2, NULL, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "twice") != NULL);
	CHECK(rd_exr_write(path, 2, 2, &noname, 1, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, &nullname, 1, NULL, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, &nodata, 1, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, &nostride, 1, NULL, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, &longname, 1, NULL, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_exr_write(NULL, 2, 2, &ok, 1, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_exr_write(path, 2, 2, &ok, 1, NULL, NULL) == RD_OK);
	CHECK(count_dir_entries(tmpdir) == 1);
	unlink(path);
}

static void test_exr_read_missing_file(void)
{
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "missing.exr");
	check_io_error(rd_exr_read(path, &img, &err), &err, path);
	CHECK(img.planes == NULL && img.nchannels == 0);
	rd_exr_image_release(&img);
}

static void test_exr_read_unreadable(void)
{
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];

	/* A directory opens but cannot be read. */
	tmp_path(path, sizeof(path), "adir.exr");
	CHECK(mkdir(path, 0755) == 0);
	check_io_error(rd_exr_read(path, &img, &err), &err, path);
	CHECK(img.planes == NULL);
	rmdir(path);

	/* A file without read permission (root reads it anyway). */
	float px[1] = {1};
	struct rd_exr_channel ch = {"R", px, 1, 1};
	tmp_path(path, sizeof(path), "noperm.exr");
	CHECK(rd_exr_write(path, 1, 1, &ch, 1, NULL, &err) == RD_OK);
	CHECK(chmod(path, 0) == 0);
	if (geteuid() != 0) {
		check_io_error(rd_exr_read(path, &img, &err), &err, path);
		CHECK(strstr(err.msg, "Permission denied") != NULL);
	}
	unlink(path);
}

static void test_exr_read_not_exr(void)
{
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];
	FILE *f;

	tmp_path(path, sizeof(path), "text.exr");
	f = fopen(path, "w");
	CHECK(f != NULL);
	if (f) {
		fputs("this is not an EXR file, just some text\n", f);
		fclose(f);
	}
	check_io_error(rd_exr_read(path, &img, &err), &err, path);
	CHECK(img.planes == NULL);

	/* An empty file. */
	f = fopen(path, "w");
	if (f)
		fclose(f);
	check_io_error(rd_exr_read(path, &img, &err), &err, path);
	unlink(path);
}

static void test_exr_read_truncated(void)
{
	static float px[64 * 64];
	struct rd_exr_channel ch = {"R", px, 1, 64};
	struct rd_exr_image img;
	struct rd_error err = {0};
	char path[256];
	struct stat st;

	for (int i = 0; i < 64 * 64; i++)
		px[i] = (float)i * 0.37f;
	tmp_path(path, sizeof(path), "trunc.exr");
	CHECK(rd_exr_write(path, 64, 64, &ch, 1, NULL, &err) == RD_OK);
	CHECK(stat(path, &st) == 0);
	/* Cut in the pixel data, then in the header. */
	CHECK(truncate(path, st.st_size * 2 / 3) == 0);
	check_io_error(rd_exr_read(path, &img, &err), &err, path);
	CHECK(img.planes == NULL);
	CHECK(truncate(path, 40) == 0);
	check_io_error(rd_exr_read(path, &img, &err), &err, path);
	unlink(path);
}

static void test_exr_alloc_failures(void)
{
	static float px[3 * 40];
	struct rd_exr_channel ch[2] = {{"R", px, 1, 3}, {"G", px + 1, 1, 3}};
	struct rd_exr_image img;
	struct rd_error err = {0};
	const struct rd_chromaticities c = RD_CHROMA_REC709;
	char path[256];
	enum rd_status st;
	long n;

	tmp_path(path, sizeof(path), "oom.exr");
	/* Fail each allocation in turn until the whole write succeeds. */
	for (n = 0; n < 1000; n++) {
		rd_mem_fail_after(n);
		st = rd_exr_write(path, 3, 40, ch, 2, &c, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK)
			break;
		CHECK(st == RD_ERR_NOMEM || st == RD_ERR_IO);
		CHECK(count_dir_entries(tmpdir) == 0);
	}
	CHECK(n > 0 && n < 1000);
	for (n = 0; n < 1000; n++) {
		rd_mem_fail_after(n);
		st = rd_exr_read(path, &img, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK)
			break;
		CHECK(st == RD_ERR_NOMEM || st == RD_ERR_IO);
		CHECK(img.planes == NULL);
	}
	CHECK(n > 0 && n < 1000);
	CHECK(img.has_chroma && img.nchannels == 2);
	rd_exr_image_release(&img);
	unlink(path);
}

int main(void)
{
	make_tmpdir();
	RUN(test_exr_roundtrip_1x1_rgb);
	RUN(test_exr_roundtrip_3x5_rgba);
	RUN(test_exr_roundtrip_257x129_aovs);
	RUN(test_exr_roundtrip_single_channel);
	RUN(test_exr_roundtrip_long_name);
	RUN(test_exr_bit_patterns);
	RUN(test_exr_chromaticities_roundtrip);
	RUN(test_exr_plane_lookup);
	RUN(test_exr_read_half_rgba);
	RUN(test_exr_read_uint_and_mixed);
	RUN(test_exr_write_missing_dir);
	RUN(test_exr_write_onto_directory_leaves_no_temp);
	RUN(test_exr_write_bad_input);
	RUN(test_exr_read_missing_file);
	RUN(test_exr_read_unreadable);
	RUN(test_exr_read_not_exr);
	RUN(test_exr_read_truncated);
	RUN(test_exr_alloc_failures);
	remove_tmpdir();
	TEST_MAIN_END();
}
