/* Unit tests for encode/png.c: exact RGBA8 round trips through strided
 * views, PNGs of every colour type built by hand with zlib, error paths. */
#include <dirent.h>
#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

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

int main(void)
{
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
	remove_tmpdir();
	TEST_MAIN_END();
}
