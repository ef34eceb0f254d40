/* Unit tests for encode/png.c: exact RGBA8 and RGB16 round trips, PNGs of
 * every colour type built by hand with zlib, the cICP/mDCv/cLLi chunks
 * byte for byte and in order, error paths. `test_png --write DIR` writes
 * the files that test_png_chunks.sh checks with its own reader. */
#include <dirent.h>
#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "color/hdrmeta.h"
#include "core/mem.h"
#include "encode/encode.h"
#include "../test.h"

static char tmpdir[64];

static void make_tmpdir(void)
{
	snprintf(tmpdir, sizeof(tmpdir), "/tmp/rd_test_png.XXXXXX");
	if (!mkdtemp(tmpdir)) {
		perror("mkdtemp");
		exit(1);
	}
}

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

static unsigned char *read_file(const char *path, size_t *len)
{
	FILE *f = fopen(path, "rb");
	unsigned char *d;
	long n;

	*len = 0;
	if (!f)
		return NULL;
	fseek(f, 0, SEEK_END);
	n = ftell(f);
	fseek(f, 0, SEEK_SET);
	d = malloc(n > 0 ? (size_t)n : 1);
	if (d && fread(d, 1, (size_t)n, f) != (size_t)n) {
		free(d);
		d = NULL;
	}
	fclose(f);
	if (d)
		*len = (size_t)n;
	return d;
}

static void write_file(const char *path, const void *d, size_t n)
{
	FILE *f = fopen(path, "wb");
	CHECK(f != NULL);
	if (f) {
		CHECK(fwrite(d, 1, n, f) == n);
		fclose(f);
	}
}

static uint32_t be32(const unsigned char *p)
{
	return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 |
	       (uint32_t)p[2] << 8 | p[3];
}

static unsigned char pattern(int x, int y, int c)
{
	return (unsigned char)(x * 37 + y * 11 + c * 101 + (x ^ y) * 3);
}

/* Writes a w x h RGBA8 view whose rows are pad bytes longer than w * 4
 * (the padding and alpha hold junk), reads it back, checks every byte. */
static void roundtrip(int w, int h, size_t pad)
{
	size_t stride = (size_t)w * 4 + pad;
	unsigned char *px = malloc(stride * (size_t)h);
	struct rd_image_view v = {w, h, stride, RD_PIXEL_RGBA8, px};
	struct rd_error err = {0};
	unsigned char *back = NULL;
	int bw = -1, bh = -1, bad = 0;
	char path[256];

	memset(px, 0xee, stride * (size_t)h);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++)
			for (int c = 0; c < 4; c++)
				px[y * stride + x * 4 + c] = pattern(x, y, c);
	tmp_path(path, sizeof(path), "rt.png");
	CHECK(rd_png_write_rgba8(path, &v, &err) == RD_OK);
	CHECK(err.msg[0] == '\0');
	CHECK(rd_png_read_rgba8(path, &back, &bw, &bh, &err) == RD_OK);
	CHECK(bw == w && bh == h && back != NULL);
	for (int y = 0; back && bw == w && bh == h && y < h; y++)
		for (int x = 0; x < w; x++)
			for (int c = 0; c < 4; c++) {
				unsigned want = c == 3 ? 255 : pattern(x, y, c);
				unsigned got = back[(y * w + x) * 4 + c];
				if (got != want && bad++ < 5)
					printf("  (%d,%d)[%d] = %u, want %u\n",
					       x, y, c, got, want);
			}
	CHECK(bad == 0);
	rd_free(back);
	unlink(path);
	free(px);
}

static void test_png_roundtrip_strided(void)
{
	roundtrip(7, 5, 12);
	roundtrip(3, 5, 1); /* a stride that is not a multiple of 4 */
}

static void test_png_roundtrip_sizes(void)
{
	roundtrip(1, 1, 0);
	roundtrip(1, 1, 4);
	roundtrip(3, 5, 0);
	roundtrip(257, 129, 0);
	roundtrip(257, 129, 36);
}

/* Walks the chunks of a PNG file checking each CRC; returns the number of
 * chunks, or -1 if the file is malformed. */
static int walk_chunks(const unsigned char *d, size_t n,
		       int (*fn)(const char *type, const unsigned char *data,
				 uint32_t len, void *ctx),
		       void *ctx)
{
	static const unsigned char sig[8] = {137, 80, 78, 71, 13, 10, 26, 10};
	size_t off = 8;
	int count = 0;

	if (n < 8 || memcmp(d, sig, 8) != 0)
		return -1;
	while (off + 12 <= n) {
		uint32_t len = be32(d + off);
		char type[5];
		if (off + 12 + len > n)
			return -1;
		memcpy(type, d + off + 4, 4);
		type[4] = '\0';
		uLong crc = crc32(0, d + off + 4, 4 + len);
		if (crc != be32(d + off + 8 + len))
			return -1;
		if (fn(type, d + off + 8, len, ctx) != 0)
			return -1;
		count++;
		off += 12 + len;
		if (!strcmp(type, "IEND"))
			return off == n ? count : -1;
	}
	return -1;
}

struct layout {
	int ihdr_ok, srgb, gama, chrm, idat, trns, order_ok;
};

static int check_chunk(const char *type, const unsigned char *d, uint32_t len,
		       void *ctx)
{
	struct layout *l = ctx;

	if (!strcmp(type, "IHDR"))
		l->ihdr_ok = len == 13 && be32(d) == 6 && be32(d + 4) == 4 &&
			     d[8] == 8 && d[9] == 2 && d[12] == 0;
	if (!strcmp(type, "sRGB")) {
		l->srgb = len == 1 && d[0] == 0;
		l->order_ok = !l->idat;
	}
	if (!strcmp(type, "gAMA"))
		l->gama = len == 4 && be32(d) == 45455;
	if (!strcmp(type, "cHRM"))
		l->chrm = len == 32 && be32(d) == 31270 && be32(d + 4) == 32900;
	if (!strcmp(type, "IDAT"))
		l->idat++;
	if (!strcmp(type, "tRNS"))
		l->trns = 1;
	return 0;
}

static void test_png_file_layout(void)
{
	unsigned char px[6 * 4 * 4] = {0};
	struct rd_image_view v = {6, 4, 24, RD_PIXEL_RGBA8, px};
	struct rd_error err = {0};
	struct layout l = {0};
	char path[256];
	size_t n;

	tmp_path(path, sizeof(path), "layout.png");
	CHECK(rd_png_write_rgba8(path, &v, &err) == RD_OK);
	unsigned char *d = read_file(path, &n);
	CHECK(d != NULL);
	/* 8-bit RGB, not interlaced; sRGB (perceptual) plus gAMA 1/2.2 and
	 * D65 cHRM before the image data; no alpha of any kind. */
	CHECK(walk_chunks(d, n, check_chunk, &l) > 0);
	CHECK(l.ihdr_ok);
	CHECK(l.srgb && l.order_ok);
	CHECK(l.gama && l.chrm);
	CHECK(l.idat >= 1);
	CHECK(!l.trns);
	free(d);
	unlink(path);
}

/* A PNG built by hand: rows of raw samples (filter 0 added here), zlib'd
 * into one IDAT, with optional PLTE and tRNS. */
struct png_spec {
	int w, h, depth, color_type, interlace;
	const unsigned char *rows; /* h rows of rowbytes */
	const unsigned char *plte;
	int plte_len;
	const unsigned char *trns;
	int trns_len;
};

struct obuf {
	unsigned char *d;
	size_t n;
};

static void oput(struct obuf *b, const void *p, size_t n)
{
	b->d = realloc(b->d, b->n + n);
	memcpy(b->d + b->n, p, n);
	b->n += n;
}

static void oput_be32(struct obuf *b, uint32_t v)
{
	unsigned char c[4] = {(unsigned char)(v >> 24), (unsigned char)(v >> 16),
			      (unsigned char)(v >> 8), (unsigned char)v};
	oput(b, c, 4);
}

static void oput_chunk(struct obuf *b, const char *type, const void *d,
		       size_t n)
{
	uLong crc = crc32(0, (const Bytef *)type, 4);
	if (n)
		crc = crc32(crc, d, (uInt)n);
	oput_be32(b, (uint32_t)n);
	oput(b, type, 4);
	if (n)
		oput(b, d, n);
	oput_be32(b, (uint32_t)crc);
}

static int samples_per_pixel(int ct)
{
	switch (ct) {
	case 0: return 1;
	case 2: return 3;
	case 3: return 1;
	case 4: return 2;
	case 6: return 4;
	}
	return 0;
}

static size_t row_bytes(const struct png_spec *s, int w)
{
	return ((size_t)w * samples_per_pixel(s->color_type) * s->depth + 7) / 8;
}

/* Copies pixel x of a row of s's layout into a packed row at position i
 * (byte-sized samples only, i.e. depth >= 8, for the interlaced case). */
static void copy_pixel(const struct png_spec *s, unsigned char *dst, int i,
		       const unsigned char *src, int x)
{
	size_t bpp = (size_t)samples_per_pixel(s->color_type) * s->depth / 8;
	memcpy(dst + (size_t)i * bpp, src + (size_t)x * bpp, bpp);
}

static struct obuf build_png(const struct png_spec *s)
{
	static const unsigned char sig[8] = {137, 80, 78, 71, 13, 10, 26, 10};
	static const int adam7[7][4] = {{0, 0, 8, 8}, {4, 0, 8, 8},
					{0, 4, 4, 8}, {2, 0, 4, 4},
					{0, 2, 2, 4}, {1, 0, 2, 2},
					{0, 1, 1, 2}};
	struct obuf b = {NULL, 0}, raw = {NULL, 0};
	size_t rb = row_bytes(s, s->w);
	unsigned char ihdr[13], zero = 0;

	oput(&b, sig, 8);
	ihdr[0] = (unsigned char)(s->w >> 24);
	ihdr[1] = (unsigned char)(s->w >> 16);
	ihdr[2] = (unsigned char)(s->w >> 8);
	ihdr[3] = (unsigned char)s->w;
	ihdr[4] = (unsigned char)(s->h >> 24);
	ihdr[5] = (unsigned char)(s->h >> 16);
	ihdr[6] = (unsigned char)(s->h >> 8);
	ihdr[7] = (unsigned char)s->h;
	ihdr[8] = (unsigned char)s->depth;
	ihdr[9] = (unsigned char)s->color_type;
	ihdr[10] = 0;
	ihdr[11] = 0;
	ihdr[12] = (unsigned char)s->interlace;
	oput_chunk(&b, "IHDR", ihdr, 13);
	if (s->plte)
		oput_chunk(&b, "PLTE", s->plte, (size_t)s->plte_len);
	if (s->trns)
		oput_chunk(&b, "tRNS", s->trns, (size_t)s->trns_len);

	if (!s->interlace) {
		for (int y = 0; y < s->h; y++) {
			oput(&raw, &zero, 1);
			oput(&raw, s->rows + (size_t)y * rb, rb);
		}
	} else {
		unsigned char *sub = malloc(rb);
		for (int p = 0; p < 7; p++) {
			const int *a = adam7[p];
			int pw = (s->w - a[0] + a[2] - 1) / a[2];
			int ph = (s->h - a[1] + a[3] - 1) / a[3];
			if (pw <= 0 || ph <= 0)
				continue;
			for (int j = 0; j < ph; j++) {
				const unsigned char *src =
					s->rows + (size_t)(a[1] + j * a[3]) * rb;
				for (int i = 0; i < pw; i++)
					copy_pixel(s, sub, i, src, a[0] + i * a[2]);
				oput(&raw, &zero, 1);
				oput(&raw, sub, row_bytes(s, pw));
			}
		}
		free(sub);
	}
	uLongf zn = compressBound((uLong)raw.n);
	unsigned char *z = malloc(zn);
	CHECK(compress2(z, &zn, raw.d, (uLong)raw.n, 9) == Z_OK);
	oput_chunk(&b, "IDAT", z, zn);
	oput_chunk(&b, "IEND", NULL, 0);
	free(z);
	free(raw.d);
	return b;
}

/* Builds s, reads it back and compares with want (w * h RGBA). */
static void read_and_compare(const struct png_spec *s,
			     const unsigned char *want)
{
	struct obuf b = build_png(s);
	struct rd_error err = {0};
	unsigned char *px = NULL;
	int w = -1, h = -1, bad = 0;
	char path[256];

	tmp_path(path, sizeof(path), "hand.png");
	write_file(path, b.d, b.n);
	CHECK(rd_png_read_rgba8(path, &px, &w, &h, &err) == RD_OK);
	if (err.msg[0])
		printf("  %s\n", err.msg);
	CHECK(w == s->w && h == s->h && px != NULL);
	for (int i = 0; px && w == s->w && h == s->h && i < w * h * 4; i++)
		if (px[i] != want[i] && bad++ < 5)
			printf("  pixel %d channel %d = %u, want %u\n", i / 4,
			       i % 4, px[i], want[i]);
	CHECK(bad == 0);
	rd_free(px);
	free(b.d);
	unlink(path);
}

static void test_png_read_gray8(void)
{
	static const unsigned char rows[] = {0, 1, 127, 128, 254, 255};
	static const unsigned char want[] = {
		0, 0, 0, 255, 1, 1, 1, 255, 127, 127, 127, 255,
		128, 128, 128, 255, 254, 254, 254, 255, 255, 255, 255, 255};
	const struct png_spec s = {3, 2, 8, 0, 0, rows, NULL, 0, NULL, 0};
	read_and_compare(&s, want);
}

static void test_png_read_gray1(void)
{
	/* 10 pixels a row: 1011001110 then 0100000001 (MSB first, padded) */
	static const unsigned char rows[] = {0xb3, 0x80, 0x40, 0x40};
	static const int bits[20] = {1, 0, 1, 1, 0, 0, 1, 1, 1, 0,
				     0, 1, 0, 0, 0, 0, 0, 0, 0, 1};
	unsigned char want[20 * 4];
	const struct png_spec s = {10, 2, 1, 0, 0, rows, NULL, 0, NULL, 0};

	for (int i = 0; i < 20; i++) {
		memset(want + i * 4, bits[i] ? 255 : 0, 3);
		want[i * 4 + 3] = 255;
	}
	read_and_compare(&s, want);
}

static void test_png_read_gray16_rounds(void)
{
	/* 16 -> 8 bits rounds v / 257 to nearest: truncating to the high
	 * byte would give 0 for 0x00ff and 254 for 0xfe00. */
	static const unsigned char rows[] = {0x00, 0x00, 0x00, 0xff, 0x12, 0x34,
					     0x80, 0x80, 0xff, 0xff, 0xfe, 0x00};
	static const unsigned char want[] = {
		0, 0, 0, 255, 1, 1, 1, 255, 18, 18, 18, 255,
		128, 128, 128, 255, 255, 255, 255, 255, 253, 253, 253, 255};
	const struct png_spec s = {3, 2, 16, 0, 0, rows, NULL, 0, NULL, 0};
	read_and_compare(&s, want);
}

static void test_png_read_gray_alpha(void)
{
	static const unsigned char rows[] = {10, 0, 20, 128, 30, 255, 40, 1};
	static const unsigned char want[] = {10, 10, 10, 0,   20, 20, 20, 128,
					     30, 30, 30, 255, 40, 40, 40, 1};
	const struct png_spec s = {2, 2, 8, 4, 0, rows, NULL, 0, NULL, 0};
	read_and_compare(&s, want);
}

static void test_png_read_gray_trns(void)
{
	/* tRNS for gray: the one transparent value is 7 (16-bit field). */
	static const unsigned char rows[] = {7, 8, 6, 7};
	static const unsigned char trns[] = {0, 7};
	static const unsigned char want[] = {7, 7, 7, 0,   8, 8, 8, 255,
					     6, 6, 6, 255, 7, 7, 7, 0};
	const struct png_spec s = {4, 1, 8, 0, 0, rows, NULL, 0, trns, 2};
	read_and_compare(&s, want);
}

static void test_png_read_palette_trns(void)
{
	/* 4-bit indices, five colours, alpha for the first two only. */
	static const unsigned char plte[] = {255, 0,  0,  0,  255, 0,  0, 0,
					     255, 10, 20, 30, 200, 201, 202};
	static const unsigned char trns[] = {0, 128};
	/* row 0: 0 1 2 3 4, row 1: 4 3 2 1 0 (low nibble of byte 3 is pad) */
	static const unsigned char rows[] = {0x01, 0x23, 0x40, 0x43, 0x21,
					     0x00};
	static const unsigned char want[] = {
		255, 0,   0,   0,   0,   255, 0,   128, 0,   0,   255, 255,
		10,  20,  30,  255, 200, 201, 202, 255, 200, 201, 202, 255,
		10,  20,  30,  255, 0,   0,   255, 255, 0,   255, 0,   128,
		255, 0,   0,   0};
	const struct png_spec s = {5, 2, 4, 3, 0, rows, plte, 15, trns, 2};
	read_and_compare(&s, want);
}

static void test_png_read_palette_opaque(void)
{
	static const unsigned char plte[] = {1, 2, 3, 4, 5, 6};
	static const unsigned char rows[] = {1, 0, 1};
	static const unsigned char want[] = {4, 5, 6, 255, 1, 2, 3, 255,
					     4, 5, 6, 255};
	const struct png_spec s = {3, 1, 8, 3, 0, rows, plte, 6, NULL, 0};
	read_and_compare(&s, want);
}

static void test_png_read_rgb16_and_rgba8(void)
{
	static const unsigned char rgb16[] = {0xff, 0xff, 0x00, 0x00, 0x12,
					      0x34, 0x01, 0x01, 0x80, 0x80,
					      0x00, 0xff};
	static const unsigned char want16[] = {255, 0, 18, 255, 1, 128, 1, 255};
	static const unsigned char rgba8[] = {1, 2, 3, 4, 250, 251, 252, 0};
	static const unsigned char rgba16[] = {0x01, 0x01, 0x02, 0x02, 0x03,
					       0x03, 0x80, 0x80};
	static const unsigned char want16a[] = {1, 2, 3, 128};
	const struct png_spec a = {2, 1, 16, 2, 0, rgb16, NULL, 0, NULL, 0};
	const struct png_spec b = {2, 1, 8, 6, 0, rgba8, NULL, 0, NULL, 0};
	const struct png_spec c = {1, 1, 16, 6, 0, rgba16, NULL, 0, NULL, 0};

	read_and_compare(&a, want16);
	read_and_compare(&b, rgba8);
	read_and_compare(&c, want16a);
}

static void test_png_read_interlaced(void)
{
	enum { W = 11, H = 9 };
	static unsigned char rows[W * H * 3], want[W * H * 4];
	const struct png_spec s = {W, H, 8, 2, 1, rows, NULL, 0, NULL, 0};

	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++)
			for (int c = 0; c < 4; c++) {
				unsigned char v = c == 3 ? 255 : pattern(x, y, c);
				want[(y * W + x) * 4 + c] = v;
				if (c < 3)
					rows[(y * W + x) * 3 + c] = v;
			}
	read_and_compare(&s, want);
}

static void check_error(enum rd_status st, enum rd_status code,
			const struct rd_error *err, const char *path)
{
	CHECK(st == code);
	CHECK(err->code == code);
	CHECK(strstr(err->msg, path) != NULL);
	if (st != code || !strstr(err->msg, path))
		printf("  got %d: %s\n", (int)st, err->msg);
}

static void test_png_write_bad_input(void)
{
	unsigned char px[16] = {0};
	struct rd_image_view ok = {2, 2, 8, RD_PIXEL_RGBA8, px};
	struct rd_image_view v;
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "bad.png");
	v = ok;
	v.format = RD_PIXEL_RGB32F;
	check_error(rd_png_write_rgba8(path, &v, &err), RD_ERR_INPUT, &err,
		    path);
	v = ok;
	v.stride = 7;
	check_error(rd_png_write_rgba8(path, &v, &err), RD_ERR_INPUT, &err,
		    path);
	v = ok;
	v.data = NULL;
	check_error(rd_png_write_rgba8(path, &v, &err), RD_ERR_INPUT, &err,
		    path);
	v = ok;
	v.width = 0;
	check_error(rd_png_write_rgba8(path, &v, &err), RD_ERR_INPUT, &err,
		    path);
	v = ok;
	v.height = -3;
	check_error(rd_png_write_rgba8(path, &v, &err), RD_ERR_INPUT, &err,
		    path);
	check_error(rd_png_write_rgba8(path, NULL, &err), RD_ERR_INPUT, &err,
		    path);
	CHECK(rd_png_write_rgba8(NULL, &ok, &err) == RD_ERR_INPUT);
	CHECK(count_dir_entries(tmpdir) == 0);
	CHECK(rd_png_write_rgba8(path, &ok, NULL) == RD_OK);
	CHECK(count_dir_entries(tmpdir) == 1);
	unlink(path);
}

static void test_png_write_missing_dir(void)
{
	unsigned char px[4] = {1, 2, 3, 4};
	struct rd_image_view v = {1, 1, 4, RD_PIXEL_RGBA8, px};
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "no/such/dir/out.png");
	check_error(rd_png_write_rgba8(path, &v, &err), RD_ERR_IO, &err, path);
	CHECK(strstr(err.msg, "No such file or directory") != NULL);
}

static void test_png_write_onto_directory_leaves_no_temp(void)
{
	unsigned char px[16] = {9, 8, 7, 6};
	struct rd_image_view v = {2, 2, 8, RD_PIXEL_RGBA8, px};
	struct rd_error err = {0};
	unsigned char *back = NULL;
	char dir[256], path[256];
	int w, h;

	tmp_path(dir, sizeof(dir), "target.png");
	CHECK(mkdir(dir, 0755) == 0);
	check_error(rd_png_write_rgba8(dir, &v, &err), RD_ERR_IO, &err, dir);
	CHECK(count_dir_entries(tmpdir) == 1);
	CHECK(rmdir(dir) == 0);

	/* Overwriting an existing file replaces it whole. */
	tmp_path(path, sizeof(path), "over.png");
	CHECK(rd_png_write_rgba8(path, &v, &err) == RD_OK);
	px[0] = 200;
	CHECK(rd_png_write_rgba8(path, &v, &err) == RD_OK);
	CHECK(count_dir_entries(tmpdir) == 1);
	CHECK(rd_png_read_rgba8(path, &back, &w, &h, &err) == RD_OK);
	CHECK(back && back[0] == 200 && back[1] == 8 && back[3] == 255);
	rd_free(back);
	unlink(path);
}

static void check_read_fails(const char *path, const char *what)
{
	struct rd_error err = {0};
	unsigned char *px = (unsigned char *)"junk";
	int w = -1, h = -1;

	check_error(rd_png_read_rgba8(path, &px, &w, &h, &err), RD_ERR_IO,
		    &err, path);
	CHECK(px == NULL && w == 0 && h == 0);
	if (what && !strstr(err.msg, what))
		printf("  message \"%s\" lacks \"%s\"\n", err.msg, what);
	if (what)
		CHECK(strstr(err.msg, what) != NULL);
}

static void test_png_read_missing_and_not_png(void)
{
	char path[256];

	tmp_path(path, sizeof(path), "missing.png");
	check_read_fails(path, "No such file or directory");

	tmp_path(path, sizeof(path), "text.png");
	write_file(path, "this is not a PNG file at all\n", 30);
	check_read_fails(path, "not a PNG file");
	write_file(path, "", 0);
	check_read_fails(path, "not a PNG file");
	write_file(path, "\x89PNG", 4);
	check_read_fails(path, "not a PNG file");
	unlink(path);

	tmp_path(path, sizeof(path), "dir.png");
	CHECK(mkdir(path, 0755) == 0);
	check_read_fails(path, NULL);
	rmdir(path);
}

static void test_png_read_truncated(void)
{
	enum { W = 64, H = 64 };
	static unsigned char px[W * H * 4];
	struct rd_image_view v = {W, H, W * 4, RD_PIXEL_RGBA8, px};
	struct rd_error err = {0};
	char path[256];
	struct stat st;

	/* Noise, so the IDAT is large enough to cut in the middle. */
	uint32_t r = 12345;
	for (size_t i = 0; i < sizeof(px); i++) {
		r = r * 1103515245u + 12345u;
		px[i] = (unsigned char)(r >> 24);
	}
	tmp_path(path, sizeof(path), "trunc.png");
	CHECK(rd_png_write_rgba8(path, &v, &err) == RD_OK);
	CHECK(stat(path, &st) == 0);
	CHECK(st.st_size > 4096);
	CHECK(truncate(path, st.st_size / 2) == 0);
	check_read_fails(path, "unexpected end of file");
	CHECK(truncate(path, 20) == 0); /* inside IHDR */
	check_read_fails(path, "unexpected end of file");
	unlink(path);
}

static void test_png_read_bad_crc(void)
{
	static const unsigned char rows[] = {1, 2, 3, 4, 5, 6};
	const struct png_spec s = {2, 1, 8, 2, 0, rows, NULL, 0, NULL, 0};
	struct obuf b = build_png(&s);
	char path[256];

	tmp_path(path, sizeof(path), "crc.png");
	/* A byte of IHDR's data (the width) */
	b.d[8 + 8 + 3] ^= 0x01;
	write_file(path, b.d, b.n);
	check_read_fails(path, "CRC");
	b.d[8 + 8 + 3] ^= 0x01;
	/* A byte of IDAT's data: IHDR chunk is 25 bytes after the signature */
	size_t idat = 8 + 25;
	CHECK(memcmp(b.d + idat + 4, "IDAT", 4) == 0);
	b.d[idat + 8 + 2] ^= 0x40;
	write_file(path, b.d, b.n);
	check_read_fails(path, NULL);
	free(b.d);
	unlink(path);
}

static void test_png_read_bad_header_values(void)
{
	static const unsigned char rows[] = {1, 2, 3};
	const struct png_spec s = {1, 1, 8, 2, 0, rows, NULL, 0, NULL, 0};
	/* Palette image without a PLTE chunk */
	const struct png_spec nopal = {3, 1, 8, 3, 0, rows, NULL, 0, NULL, 0};
	struct obuf b = build_png(&s);
	char path[256];

	tmp_path(path, sizeof(path), "hdr.png");
	/* Width 0 with a valid CRC */
	b.d[16] = b.d[17] = b.d[18] = b.d[19] = 0;
	uLong crc = crc32(0, b.d + 12, 17);
	b.d[29] = (unsigned char)(crc >> 24);
	b.d[30] = (unsigned char)(crc >> 16);
	b.d[31] = (unsigned char)(crc >> 8);
	b.d[32] = (unsigned char)crc;
	write_file(path, b.d, b.n);
	check_read_fails(path, NULL);
	free(b.d);

	/* Wider than the cap (70000 columns) */
	b = build_png(&s);
	b.d[17] = 0x01;
	b.d[18] = 0x11;
	b.d[19] = 0x70;
	crc = crc32(0, b.d + 12, 17);
	b.d[29] = (unsigned char)(crc >> 24);
	b.d[30] = (unsigned char)(crc >> 16);
	b.d[31] = (unsigned char)(crc >> 8);
	b.d[32] = (unsigned char)crc;
	write_file(path, b.d, b.n);
	check_read_fails(path, NULL);
	free(b.d);

	b = build_png(&nopal);
	write_file(path, b.d, b.n);
	check_read_fails(path, NULL);
	free(b.d);
	unlink(path);
}

static void test_png_alloc_failures(void)
{
	unsigned char px[5 * 3 * 4];
	struct rd_image_view v = {5, 3, 20, RD_PIXEL_RGBA8, px};
	struct rd_error err = {0};
	unsigned char *back = NULL;
	char path[256];
	enum rd_status st;
	int w, h;
	long n;

	for (size_t i = 0; i < sizeof(px); i++)
		px[i] = (unsigned char)(i * 7);
	tmp_path(path, sizeof(path), "oom.png");
	for (n = 0; n < 1000; n++) {
		rd_mem_fail_after(n);
		st = rd_png_write_rgba8(path, &v, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK)
			break;
		CHECK(st == RD_ERR_NOMEM);
		CHECK(count_dir_entries(tmpdir) == 0);
	}
	CHECK(n > 0 && n < 1000);
	for (n = 0; n < 1000; n++) {
		rd_mem_fail_after(n);
		st = rd_png_read_rgba8(path, &back, &w, &h, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK)
			break;
		CHECK(st == RD_ERR_NOMEM);
		CHECK(back == NULL);
	}
	CHECK(n > 0 && n < 1000);
	CHECK(back && w == 5 && h == 3 && back[4] == 28 && back[7] == 255);
	rd_free(back);
	unlink(path);
}

/* 16-bit RGB and the HDR chunks */

static uint16_t pattern16(int x, int y, int c, int w, int h)
{
	static const uint16_t corner[3] = {65535, 0, 65535};

	/* the last pixel holds both extremes; the same formula is in
	 * test_png_chunks.sh, which checks the file with its own reader */
	if (x == w - 1 && y == h - 1)
		return corner[c];
	return (uint16_t)(x * 1031 + y * 2053 + c * 17389 + (x ^ y) * 97 * (c + 1));
}

static uint16_t *make_rgb16(int w, int h)
{
	uint16_t *px = malloc((size_t)w * h * 3 * sizeof(uint16_t));

	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++)
			for (int c = 0; c < 3; c++)
				px[((size_t)y * w + x) * 3 + c] =
					pattern16(x, y, c, w, h);
	return px;
}

/* Rec.2100 PQ, BT.2020 mastering 1000 / 0.0001 cd/m^2, MaxCLL 1000 and
 * MaxFALL 250.5, from color/hdrmeta as a session would make them. */
static struct rd_png_hdr pq_hdr(void)
{
	struct rd_png_hdr hdr = {.cicp = RD_PNG_CICP_PQ2020};
	struct rd_hdrmeta m;
	struct rd_hdrmeta_png u;

	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, 1000, 0.0001, &m, NULL) ==
	      RD_OK);
	m.max_cll = 1000;
	m.max_fall = 250.5;
	rd_hdrmeta_to_png(&m, &u);
	hdr.has_mdcv = 1;
	memcpy(hdr.mdcv_xy, u.xy, sizeof(u.xy));
	hdr.mdcv_max_lum = u.max_lum;
	hdr.mdcv_min_lum = u.min_lum;
	hdr.has_clli = 1;
	hdr.max_cll = u.max_cll;
	hdr.max_fall = u.max_fall;
	return hdr;
}

/* The bytes the PNG 3rd edition gives for pq_hdr(): cICP 09 10 00 01;
 * mDCv R, G, B, W then max, min; cLLi 1000 -> 00 98 96 80 */
static const unsigned char want_cicp[4] = {0x09, 0x10, 0x00, 0x01};
static const unsigned char want_mdcv[24] = {
	0x8a, 0x48, 0x39, 0x08, /* R 35400 14600 */
	0x21, 0x34, 0x9b, 0xaa, /* G 8500 39850 */
	0x19, 0x96, 0x08, 0xfc, /* B 6550 2300 */
	0x3d, 0x13, 0x40, 0x42, /* W 15635 16450 */
	0x00, 0x98, 0x96, 0x80, /* 10000000: 1000 cd/m^2 */
	0x00, 0x00, 0x00, 0x01  /* 1: 0.0001 cd/m^2 */
};
static const unsigned char want_clli[8] = {0x00, 0x98, 0x96, 0x80,
					   0x00, 0x26, 0x39, 0x28}; /* 2505000 */

/* Every chunk of a file in order, with the first bytes of each. */
struct chunk_list {
	int n;
	char type[64][5];
	uint32_t len[64];
	unsigned char data[64][32];
};

static int list_chunk(const char *type, const unsigned char *d, uint32_t len,
		      void *ctx)
{
	struct chunk_list *l = ctx;

	if (l->n == 64)
		return -1;
	memcpy(l->type[l->n], type, 5);
	l->len[l->n] = len;
	memset(l->data[l->n], 0, 32);
	memcpy(l->data[l->n], d, len < 32 ? len : 32);
	l->n++;
	return 0;
}

static int list_file(const char *path, struct chunk_list *l)
{
	size_t n;
	unsigned char *d = read_file(path, &n);
	int r;

	l->n = 0;
	r = d ? walk_chunks(d, n, list_chunk, l) : -1;
	free(d);
	return r;
}

/* Index of the first chunk of that type, or -1. */
static int chunk_index(const struct chunk_list *l, const char *type)
{
	for (int i = 0; i < l->n; i++)
		if (!strcmp(l->type[i], type))
			return i;
	return -1;
}

static int chunk_count(const struct chunk_list *l, const char *type)
{
	int k = 0;

	for (int i = 0; i < l->n; i++)
		k += !strcmp(l->type[i], type);
	return k;
}

static void rgb16_roundtrip(int w, int h, const struct rd_png_hdr *hdr)
{
	uint16_t *px = make_rgb16(w, h), *back = NULL;
	struct rd_error err = {0};
	struct rd_png_chunks ch;
	int bw = -1, bh = -1;
	size_t bad = 0;
	char path[256];

	tmp_path(path, sizeof(path), "rt16.png");
	CHECK(rd_png_write_rgb16(path, w, h, px, hdr, &err) == RD_OK);
	if (err.msg[0])
		printf("  %s\n", err.msg);
	CHECK(rd_png_read_rgb16(path, &back, &bw, &bh, &ch, &err) == RD_OK);
	CHECK(bw == w && bh == h && back != NULL);
	for (size_t i = 0; back && bw == w && bh == h && i < (size_t)w * h * 3;
	     i++)
		if (back[i] != px[i] && bad++ < 5)
			printf("  sample %zu = %u, want %u\n", i, back[i], px[i]);
	CHECK(bad == 0);
	CHECK(ch.n == (hdr ? 1 + hdr->has_mdcv + hdr->has_clli : 0));
	CHECK(count_dir_entries(tmpdir) == 1);
	rd_free(back);
	free(px);
	unlink(path);
}

static void test_png16_roundtrip_exact(void)
{
	struct rd_png_hdr hdr = pq_hdr();

	rgb16_roundtrip(1, 1, NULL);
	rgb16_roundtrip(1, 1, &hdr);
	rgb16_roundtrip(7, 5, &hdr);
	rgb16_roundtrip(67, 33, NULL);
	rgb16_roundtrip(257, 129, &hdr);
	hdr.has_mdcv = 0;
	rgb16_roundtrip(3, 200, &hdr);
	hdr.has_clli = 0;
	rgb16_roundtrip(200, 3, &hdr);
}

static void test_png16_hdr_chunks_read_back(void)
{
	struct rd_png_hdr hdr = pq_hdr();
	uint16_t *px = make_rgb16(9, 4), *back = NULL;
	const struct rd_png_chunk *c;
	struct rd_error err = {0};
	struct rd_png_chunks ch;
	char path[256];
	int w, h;

	/* hdrmeta's units are the note's example values */
	static const uint16_t xy[8] = {35400, 14600, 8500, 39850,
				       6550,  2300,  15635, 16450};
	CHECK(memcmp(hdr.mdcv_xy, xy, sizeof(xy)) == 0);
	CHECK(hdr.mdcv_max_lum == 10000000u && hdr.mdcv_min_lum == 1u);
	CHECK(hdr.max_cll == 10000000u && hdr.max_fall == 2505000u);

	tmp_path(path, sizeof(path), "hdr16.png");
	CHECK(rd_png_write_rgb16(path, 9, 4, px, &hdr, &err) == RD_OK);
	CHECK(rd_png_read_rgb16(path, &back, &w, &h, &ch, &err) == RD_OK);
	/* through libpng's unknown-chunk list: in order, all before PLTE
	 * and IDAT, byte for byte */
	CHECK(ch.n == 3);
	CHECK(!strcmp(ch.chunk[0].type, "cICP"));
	CHECK(!strcmp(ch.chunk[1].type, "mDCv"));
	CHECK(!strcmp(ch.chunk[2].type, "cLLi"));
	c = rd_png_chunks_find(&ch, "cICP");
	CHECK(c && c->len == 4 && !memcmp(c->data, want_cicp, 4));
	CHECK(c && c->before_plte && c->before_idat);
	c = rd_png_chunks_find(&ch, "mDCv");
	CHECK(c && c->len == 24 && !memcmp(c->data, want_mdcv, 24));
	CHECK(c && c->before_plte && c->before_idat);
	c = rd_png_chunks_find(&ch, "cLLi");
	CHECK(c && c->len == 8 && !memcmp(c->data, want_clli, 8));
	CHECK(c && c->before_idat);
	CHECK(rd_png_chunks_find(&ch, "sRGB") == NULL);
	CHECK(rd_png_chunks_find(NULL, "cICP") == NULL);
	rd_free(back);

	/* the same read without asking for chunks still works */
	CHECK(rd_png_read_rgb16(path, &back, &w, &h, NULL, &err) == RD_OK);
	CHECK(back && back[0] == px[0] && back[26 * 3 + 2] == px[26 * 3 + 2]);
	rd_free(back);
	free(px);
	unlink(path);
}

static void test_png16_file_layout(void)
{
	struct rd_png_hdr hdr = pq_hdr();
	uint16_t *px = make_rgb16(5, 3);
	struct rd_error err = {0};
	struct chunk_list l;
	char path[256];

	/* by this file's own walk of the bytes: IHDR 5 x 3, 16-bit RGB,
	 * not interlaced; cICP, mDCv, cLLi once each, in that order, before
	 * the first IDAT; no sRGB, gAMA, cHRM or iCCP to contradict cICP */
	tmp_path(path, sizeof(path), "layout16.png");
	CHECK(rd_png_write_rgb16(path, 5, 3, px, &hdr, &err) == RD_OK);
	CHECK(list_file(path, &l) > 0);
	CHECK(l.n > 0 && !strcmp(l.type[0], "IHDR") && l.len[0] == 13);
	CHECK(be32(l.data[0]) == 5 && be32(l.data[0] + 4) == 3);
	CHECK(l.data[0][8] == 16 && l.data[0][9] == 2 && l.data[0][12] == 0);
	int ci = chunk_index(&l, "cICP"), mi = chunk_index(&l, "mDCv"),
	    li = chunk_index(&l, "cLLi"), di = chunk_index(&l, "IDAT");
	CHECK(ci > 0 && mi > ci && li > mi && di > li);
	CHECK(chunk_count(&l, "cICP") == 1 && chunk_count(&l, "mDCv") == 1 &&
	      chunk_count(&l, "cLLi") == 1);
	CHECK(chunk_index(&l, "PLTE") < 0);
	CHECK(ci >= 0 && l.len[ci] == 4 && !memcmp(l.data[ci], want_cicp, 4));
	CHECK(mi >= 0 && l.len[mi] == 24 && !memcmp(l.data[mi], want_mdcv, 24));
	CHECK(li >= 0 && l.len[li] == 8 && !memcmp(l.data[li], want_clli, 8));
	CHECK(chunk_index(&l, "sRGB") < 0 && chunk_index(&l, "gAMA") < 0 &&
	      chunk_index(&l, "cHRM") < 0 && chunk_index(&l, "iCCP") < 0);
	CHECK(!strcmp(l.type[l.n - 1], "IEND"));

	/* no hdr: a plain 16-bit file, no colour chunks at all */
	CHECK(rd_png_write_rgb16(path, 5, 3, px, NULL, &err) == RD_OK);
	CHECK(list_file(path, &l) > 0);
	CHECK(l.data[0][8] == 16 && l.data[0][9] == 2);
	CHECK(chunk_index(&l, "cICP") < 0 && chunk_index(&l, "mDCv") < 0 &&
	      chunk_index(&l, "cLLi") < 0 && chunk_index(&l, "sRGB") < 0 &&
	      chunk_index(&l, "gAMA") < 0 && chunk_index(&l, "cHRM") < 0 &&
	      chunk_index(&l, "iCCP") < 0);

	/* cICP alone */
	hdr.has_mdcv = hdr.has_clli = 0;
	CHECK(rd_png_write_rgb16(path, 5, 3, px, &hdr, &err) == RD_OK);
	CHECK(list_file(path, &l) > 0);
	CHECK(chunk_index(&l, "cICP") > 0 &&
	      chunk_index(&l, "cICP") < chunk_index(&l, "IDAT"));
	CHECK(chunk_index(&l, "mDCv") < 0 && chunk_index(&l, "cLLi") < 0);

	/* cLLi without mDCv */
	hdr.has_clli = 1;
	CHECK(rd_png_write_rgb16(path, 5, 3, px, &hdr, &err) == RD_OK);
	CHECK(list_file(path, &l) > 0);
	CHECK(chunk_index(&l, "cLLi") > chunk_index(&l, "cICP") &&
	      chunk_index(&l, "cLLi") < chunk_index(&l, "IDAT"));
	CHECK(chunk_index(&l, "mDCv") < 0);
	free(px);
	unlink(path);
}

static void test_png8_cicp(void)
{
	unsigned char px[4 * 3 * 4];
	struct rd_image_view v = {4, 3, 16, RD_PIXEL_RGBA8, px};
	struct rd_png_hdr srgb = {.cicp = RD_PNG_CICP_SRGB};
	struct rd_png_hdr p3 = {.cicp = {12, 13, 0, 1}};
	static const unsigned char want_srgb[4] = {0x01, 0x0d, 0x00, 0x01};
	static const unsigned char want_p3[4] = {0x0c, 0x0d, 0x00, 0x01};
	struct rd_error err = {0};
	struct rd_png_chunks ch;
	struct chunk_list l;
	unsigned char *back = NULL;
	uint16_t *back16 = NULL;
	char path[256];
	int w, h;

	for (size_t i = 0; i < sizeof(px); i++)
		px[i] = (unsigned char)(i * 19 + 3);
	tmp_path(path, sizeof(path), "cicp8.png");

	/* sRGB cICP: the sRGB, gAMA and cHRM fallbacks stay */
	CHECK(rd_png_write_rgba8_cicp(path, &v, &srgb, &err) == RD_OK);
	CHECK(list_file(path, &l) > 0);
	CHECK(l.data[0][8] == 8 && l.data[0][9] == 2);
	int ci = chunk_index(&l, "cICP");
	CHECK(ci > 0 && ci < chunk_index(&l, "IDAT"));
	CHECK(ci > 0 && l.len[ci] == 4 && !memcmp(l.data[ci], want_srgb, 4));
	CHECK(chunk_index(&l, "sRGB") > 0 && chunk_index(&l, "gAMA") > 0 &&
	      chunk_index(&l, "cHRM") > 0);
	CHECK(chunk_index(&l, "mDCv") < 0 && chunk_index(&l, "cLLi") < 0);
	CHECK(rd_png_read_rgba8(path, &back, &w, &h, &err) == RD_OK);
	CHECK(back && w == 4 && h == 3 && back[0] == px[0] && back[3] == 255 &&
	      back[46] == px[46]);
	rd_free(back);
	/* the 16-bit reader: 8-bit samples v come back as v * 257 */
	CHECK(rd_png_read_rgb16(path, &back16, &w, &h, &ch, &err) == RD_OK);
	CHECK(back16 && back16[0] == px[0] * 257 && back16[1] == px[1] * 257 &&
	      back16[3] == px[4] * 257 && back16[35] == px[46] * 257);
	CHECK(ch.n == 1 && !memcmp(ch.chunk[0].data, want_srgb, 4));
	rd_free(back16);

	/* Display P3: cICP only, no sRGB chunk that would say otherwise */
	CHECK(rd_png_write_rgba8_cicp(path, &v, &p3, &err) == RD_OK);
	CHECK(list_file(path, &l) > 0);
	ci = chunk_index(&l, "cICP");
	CHECK(ci > 0 && !memcmp(l.data[ci], want_p3, 4));
	CHECK(chunk_index(&l, "sRGB") < 0 && chunk_index(&l, "gAMA") < 0 &&
	      chunk_index(&l, "cHRM") < 0);

	/* the old entry point is the NULL case: no cICP */
	CHECK(rd_png_write_rgba8(path, &v, &err) == RD_OK);
	CHECK(list_file(path, &l) > 0);
	CHECK(chunk_index(&l, "cICP") < 0 && chunk_index(&l, "sRGB") > 0);
	CHECK(rd_png_read_rgb16(path, &back16, &w, &h, &ch, &err) == RD_OK);
	CHECK(ch.n == 0);
	rd_free(back16);
	unlink(path);
}

static void test_png_read_chunk_after_idat(void)
{
	/* a hand-made file with cICP between IDAT and IEND: read back, but
	 * marked as not before IDAT (so a test of our writer would catch a
	 * misplaced chunk) */
	static const unsigned char rows[] = {1, 2, 3, 4, 5, 6};
	const struct png_spec s = {2, 1, 8, 2, 0, rows, NULL, 0, NULL, 0};
	struct obuf b = build_png(&s), out = {NULL, 0};
	struct rd_error err = {0};
	struct rd_png_chunks ch;
	uint16_t *px = NULL;
	char path[256];
	int w, h;

	oput(&out, b.d, b.n - 12); /* all but IEND */
	oput_chunk(&out, "cICP", want_cicp, 4);
	oput_chunk(&out, "IEND", NULL, 0);
	tmp_path(path, sizeof(path), "late.png");
	write_file(path, out.d, out.n);
	CHECK(rd_png_read_rgb16(path, &px, &w, &h, &ch, &err) == RD_OK);
	CHECK(ch.n == 1 && !strcmp(ch.chunk[0].type, "cICP"));
	CHECK(ch.n == 1 && !ch.chunk[0].before_idat && !ch.chunk[0].before_plte);
	CHECK(ch.n == 1 && !memcmp(ch.chunk[0].data, want_cicp, 4));
	CHECK(px && px[0] == 257 && px[5] == 6 * 257);
	rd_free(px);
	free(b.d);
	free(out.d);
	unlink(path);
}

static void test_png_read_rgb16_layouts(void)
{
	/* RGBA16 loses its alpha; gray16 spreads to three channels */
	static const unsigned char rgba16[] = {0x01, 0x02, 0x03, 0x04, 0x05,
					       0x06, 0x80, 0x80};
	static const unsigned char gray16[] = {0xab, 0xcd, 0x00, 0x01};
	const struct png_spec a = {1, 1, 16, 6, 0, rgba16, NULL, 0, NULL, 0};
	const struct png_spec g = {2, 1, 16, 0, 0, gray16, NULL, 0, NULL, 0};
	struct rd_error err = {0};
	uint16_t *px = NULL;
	char path[256];
	int w, h;

	tmp_path(path, sizeof(path), "l16.png");
	struct obuf b = build_png(&a);
	write_file(path, b.d, b.n);
	free(b.d);
	CHECK(rd_png_read_rgb16(path, &px, &w, &h, NULL, &err) == RD_OK);
	CHECK(px && w == 1 && h == 1 && px[0] == 0x0102 && px[1] == 0x0304 &&
	      px[2] == 0x0506);
	rd_free(px);
	b = build_png(&g);
	write_file(path, b.d, b.n);
	free(b.d);
	CHECK(rd_png_read_rgb16(path, &px, &w, &h, NULL, &err) == RD_OK);
	CHECK(px && w == 2 && px[0] == 0xabcd && px[2] == 0xabcd &&
	      px[3] == 1 && px[5] == 1);
	rd_free(px);
	unlink(path);

	/* failures leave the outputs cleared */
	struct rd_png_chunks ch = {.n = 5};
	px = (uint16_t *)(void *)"junk";
	w = h = 9;
	tmp_path(path, sizeof(path), "nothing.png");
	check_error(rd_png_read_rgb16(path, &px, &w, &h, &ch, &err), RD_ERR_IO,
		    &err, path);
	CHECK(px == NULL && w == 0 && h == 0 && ch.n == 0);
	CHECK(rd_png_read_rgb16(path, NULL, &w, &h, NULL, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_png_read_rgb16(NULL, &px, &w, &h, NULL, &err) ==
	      RD_ERR_INPUT);
}

static void test_png16_write_bad_input(void)
{
	uint16_t px[3 * 4] = {0};
	struct rd_png_hdr hdr = pq_hdr(), bad;
	struct rd_image_view v;
	unsigned char px8[16] = {0};
	struct rd_error err = {0};
	char path[256];

	tmp_path(path, sizeof(path), "bad16.png");
	check_error(rd_png_write_rgb16(path, 2, 2, NULL, &hdr, &err),
		    RD_ERR_INPUT, &err, path);
	check_error(rd_png_write_rgb16(path, 0, 2, px, &hdr, &err),
		    RD_ERR_INPUT, &err, path);
	check_error(rd_png_write_rgb16(path, 2, -1, px, NULL, &err),
		    RD_ERR_INPUT, &err, path);
	/* over the cap (px is never read: the size is checked first) */
	check_error(rd_png_write_rgb16(path, 16385, 1, px, NULL, &err),
		    RD_ERR_INPUT, &err, path);
	CHECK(strstr(err.msg, "16385x1") && strstr(err.msg, "16384"));
	check_error(rd_png_write_rgb16(path, 1, 16385, px, NULL, &err),
		    RD_ERR_INPUT, &err, path);
	/* PNG's cICP holds RGB only (matrix 0) and a 0/1 range flag */
	bad = hdr;
	bad.cicp.matrix = 9;
	check_error(rd_png_write_rgb16(path, 2, 2, px, &bad, &err),
		    RD_ERR_INPUT, &err, path);
	CHECK(strstr(err.msg, "matrix") != NULL);
	bad = hdr;
	bad.cicp.full_range = 2;
	check_error(rd_png_write_rgb16(path, 2, 2, px, &bad, &err),
		    RD_ERR_INPUT, &err, path);
	CHECK(strstr(err.msg, "full-range") != NULL);
	CHECK(rd_png_write_rgb16(NULL, 2, 2, px, &hdr, &err) == RD_ERR_INPUT);
	CHECK(rd_png_write_rgb16("", 2, 2, px, &hdr, &err) == RD_ERR_INPUT);

	/* the 8-bit writer has the same cap and cICP rules */
	v = (struct rd_image_view){16385, 1, 16385 * 4, RD_PIXEL_RGBA8, px8};
	check_error(rd_png_write_rgba8_cicp(path, &v, NULL, &err),
		    RD_ERR_INPUT, &err, path);
	v = (struct rd_image_view){2, 2, 8, RD_PIXEL_RGBA8, px8};
	bad = (struct rd_png_hdr){.cicp = {1, 13, 1, 1}};
	check_error(rd_png_write_rgba8_cicp(path, &v, &bad, &err),
		    RD_ERR_INPUT, &err, path);
	check_error(rd_png_write_rgba8_cicp(path, NULL, &bad, &err),
		    RD_ERR_INPUT, &err, path);
	CHECK(count_dir_entries(tmpdir) == 0);

	/* the largest size is accepted: 16384 x 1 */
	uint16_t *wide = calloc(16384 * 3, sizeof(uint16_t));
	CHECK(rd_png_write_rgb16(path, 16384, 1, wide, &hdr, NULL) == RD_OK);
	CHECK(count_dir_entries(tmpdir) == 1);
	free(wide);
	unlink(path);

	tmp_path(path, sizeof(path), "no/such/dir/out16.png");
	check_error(rd_png_write_rgb16(path, 2, 2, px, &hdr, &err), RD_ERR_IO,
		    &err, path);
}

static void test_png16_alloc_failures(void)
{
	struct rd_png_hdr hdr = pq_hdr();
	uint16_t *px = make_rgb16(6, 5), *back = NULL;
	struct rd_error err = {0};
	struct rd_png_chunks ch;
	char path[256];
	enum rd_status st;
	int w, h;
	long n;

	tmp_path(path, sizeof(path), "oom16.png");
	for (n = 0; n < 1000; n++) {
		rd_mem_fail_after(n);
		st = rd_png_write_rgb16(path, 6, 5, px, &hdr, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK)
			break;
		CHECK(st == RD_ERR_NOMEM);
		CHECK(count_dir_entries(tmpdir) == 0);
	}
	CHECK(n > 0 && n < 1000);
	for (n = 0; n < 1000; n++) {
		rd_mem_fail_after(n);
		st = rd_png_read_rgb16(path, &back, &w, &h, &ch, &err);
		rd_mem_fail_after(-1);
		if (st == RD_OK)
			break;
		CHECK(st == RD_ERR_NOMEM);
		CHECK(back == NULL);
	}
	CHECK(n > 0 && n < 1000);
	CHECK(back && w == 6 && h == 5 && back[7] == px[7] && back[89] == px[89]);
	CHECK(ch.n == 3);
	rd_free(back);
	free(px);
	unlink(path);
}

/* test_png_chunks.sh: files for an independent reader, written into dir
 * (the same pattern16 and pq_hdr as above). Returns the exit status. */
static int write_files(const char *dir)
{
	enum { W = 67, H = 33 };
	struct rd_png_hdr hdr = pq_hdr(), srgb = {.cicp = RD_PNG_CICP_SRGB};
	uint16_t *px = make_rgb16(W, H);
	unsigned char px8[W * H * 4];
	struct rd_image_view v = {W, H, W * 4, RD_PIXEL_RGBA8, px8};
	struct rd_error err = {0};
	char path[512];
	int rc = 0;

	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++)
			for (int c = 0; c < 4; c++)
				px8[(y * W + x) * 4 + c] = pattern(x, y, c);
	snprintf(path, sizeof(path), "%s/hdr16.png", dir);
	if (rd_png_write_rgb16(path, W, H, px, &hdr, &err) != RD_OK)
		rc = 1;
	snprintf(path, sizeof(path), "%s/plain16.png", dir);
	if (!rc && rd_png_write_rgb16(path, W, H, px, NULL, &err) != RD_OK)
		rc = 1;
	snprintf(path, sizeof(path), "%s/srgb8.png", dir);
	if (!rc && rd_png_write_rgba8_cicp(path, &v, &srgb, &err) != RD_OK)
		rc = 1;
	if (rc)
		fprintf(stderr, "test_png --write: %s\n", err.msg);
	free(px);
	return rc;
}

int main(int argc, char **argv)
{
	if (argc == 3 && !strcmp(argv[1], "--write"))
		return write_files(argv[2]);
	make_tmpdir();
	RUN(test_png_roundtrip_strided);
	RUN(test_png_roundtrip_sizes);
	RUN(test_png_file_layout);
	RUN(test_png_read_gray8);
	RUN(test_png_read_gray1);
	RUN(test_png_read_gray16_rounds);
	RUN(test_png_read_gray_alpha);
	RUN(test_png_read_gray_trns);
	RUN(test_png_read_palette_trns);
	RUN(test_png_read_palette_opaque);
	RUN(test_png_read_rgb16_and_rgba8);
	RUN(test_png_read_interlaced);
	RUN(test_png_write_bad_input);
	RUN(test_png_write_missing_dir);
	RUN(test_png_write_onto_directory_leaves_no_temp);
	RUN(test_png_read_missing_and_not_png);
	RUN(test_png_read_truncated);
	RUN(test_png_read_bad_crc);
	RUN(test_png_read_bad_header_values);
	RUN(test_png_alloc_failures);
	RUN(test_png16_roundtrip_exact);
	RUN(test_png16_hdr_chunks_read_back);
	RUN(test_png16_file_layout);
	RUN(test_png8_cicp);
	RUN(test_png_read_chunk_after_idat);
	RUN(test_png_read_rgb16_layouts);
	RUN(test_png16_write_bad_input);
	RUN(test_png16_alloc_failures);
	remove_tmpdir();
	TEST_MAIN_END();
}
