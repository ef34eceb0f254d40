/* Benchmark of frame payload encodings: the Cornell box rendered at 640x360
 * and 1280x720 with 8 and 64 spp, through the sdr-srgb (RGBA8),
 * hdr10-1000 (RGB10A2) and scrgb (RGBA16F) displays, then raw + zstd at
 * several levels, delta + zstd with each filter, and JPEG: bytes a frame,
 * ratio, encode and decode time on one thread, and the error of what
 * decodes. Writes the "## Frame encoding" section of tests/bench/RESULTS.md.
 * Usage: bench_framepack [RESULTS.md] (no argument: print only). */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "color/aces.h"
#include "color/frame.h"
#include "color/lut3d.h"
#include "core/time.h"
#include "encode/framepack.h"
#include "lib_bench.h"
#include "lib_render.h"

static char section[65536];
static size_t section_len;

/* To stdout and to the section (tests/lib_bench.c). */
#define emit(...) rt_bench_emit(section, sizeof(section), &section_len, __VA_ARGS__)

struct frame {
	int w, h, spp;
	double render_s;
	unsigned char *px[4]; /* by format */
};

static const enum rd_display displays[4] = {0, RD_DISPLAY_SDR_SRGB, RD_DISPLAY_HDR10_1000,
					    RD_DISPLAY_SCRGB};
static const char *const fmt_names[4] = {NULL, "RGBA8", "RGB10A2", "RGBA16F"};

static int make_frame(struct frame *f, int w, int h, int spp, struct rd_lut3d *luts)
{
	struct rd_render_settings s;
	struct rt_image img;

	memset(f, 0, sizeof(*f));
	f->w = w;
	f->h = h;
	f->spp = spp;
	rd_render_settings_default(&s);
	s.width = w;
	s.height = h;
	if (rt_render("builtin:cornell", &s, 0, spp, &img) != 0)
		return -1;
	f->render_s = img.seconds;
	for (int k = 1; k <= 3; k++) {
		size_t row = (size_t)w * rd_frame_format_bytes((enum rd_frame_format)k);
		f->px[k] = malloc(row * h);
		if (!f->px[k])
			return -1;
		rd_frame_encode_rows(&luts[k], 1.0f, img.mean, w, 0, h, 7, (enum rd_frame_format)k,
				     f->px[k], row, NULL);
	}
	rt_image_release(&img);
	return 0;
}

static double psnr_rgba8(const unsigned char *a, const unsigned char *b, size_t pixels,
			 int *max_err)
{
	double se = 0;
	*max_err = 0;
	for (size_t i = 0; i < pixels; i++)
		for (int c = 0; c < 3; c++) {
			int d = abs((int)a[4 * i + c] - (int)b[4 * i + c]);
			se += (double)d * d;
			*max_err = d > *max_err ? d : *max_err;
		}
	return se ? 10 * log10(255.0 * 255.0 / (se / (3.0 * pixels))) : INFINITY;
}

struct bcase {
	int fmt;
	const char *label;
	enum rd_framepack_encoding enc;
	int level, literals;
	enum rd_framepack_filter filter;
	int quality;
	enum rd_framepack_subsamp subsamp;
	int workers;
};

#define ZW(f, lv, w, label) {f, label, RD_FRAMEPACK_ZSTD, lv, 0, 0, 0, 0, w}
#define DW(f, flt, lv, w, label) {f, label, RD_FRAMEPACK_DELTA_ZSTD, lv, 0, flt, 0, 0, w}
#define Z(f, lv, lit, label) {f, label, RD_FRAMEPACK_ZSTD, lv, lit, 0, 0, 0, 0}
#define D(f, flt, lv, lit, label) {f, label, RD_FRAMEPACK_DELTA_ZSTD, lv, lit, flt, 0, 0, 0}
#define J(q, ss, label) {1, label, RD_FRAMEPACK_JPEG, 0, 0, 0, q, ss, 0}

static const struct bcase cases[] = {
	Z(1, -3, 0, "zstd -3"),
	Z(1, -1, 0, "zstd -1"),
	Z(1, -1, 1, "zstd -1, literals coded"),
	Z(1, 1, 0, "zstd 1 (default)"),
	Z(1, 3, 0, "zstd 3"),
	ZW(1, 1, 2, "zstd 1, 2 workers"),
	D(1, RD_FRAMEPACK_FILTER_NONE, 1, 0, "planes + zstd 1"),
	D(1, RD_FRAMEPACK_FILTER_SUB, 1, 0, "sub + planes + zstd 1"),
	D(1, RD_FRAMEPACK_FILTER_UP, 1, 0, "up + planes + zstd 1"),
	D(1, RD_FRAMEPACK_FILTER_AVG, 1, 0, "avg + planes + zstd 1"),
	D(1, RD_FRAMEPACK_FILTER_PAETH, 1, 0, "paeth + planes + zstd 1"),
	D(1, RD_FRAMEPACK_FILTER_AVG, -1, 1, "avg + planes + zstd -1, literals coded"),
	D(1, RD_FRAMEPACK_FILTER_AVG, 3, 0, "avg + planes + zstd 3"),
	DW(1, RD_FRAMEPACK_FILTER_AVG, 1, 2, "avg + planes + zstd 1, 2 workers"),
	J(75, RD_FRAMEPACK_SUBSAMP_420, "JPEG q75 4:2:0"),
	J(75, RD_FRAMEPACK_SUBSAMP_444, "JPEG q75 4:4:4"),
	J(90, RD_FRAMEPACK_SUBSAMP_420, "JPEG q90 4:2:0"),
	J(90, RD_FRAMEPACK_SUBSAMP_444, "JPEG q90 4:4:4"),
	Z(2, -1, 1, "zstd -1, literals coded"),
	Z(2, 1, 0, "zstd 1"),
	D(2, RD_FRAMEPACK_FILTER_NONE, 1, 0, "planes + zstd 1"),
	D(2, RD_FRAMEPACK_FILTER_SUB, 1, 0, "sub + planes + zstd 1"),
	D(2, RD_FRAMEPACK_FILTER_UP, 1, 0, "up + planes + zstd 1"),
	D(2, RD_FRAMEPACK_FILTER_AVG, 1, 0, "avg + planes + zstd 1"),
	D(2, RD_FRAMEPACK_FILTER_PAETH, 1, 0, "paeth + planes + zstd 1"),
	Z(3, -1, 1, "zstd -1, literals coded"),
	Z(3, 1, 0, "zstd 1"),
	D(3, RD_FRAMEPACK_FILTER_NONE, 1, 0, "planes + zstd 1"),
	D(3, RD_FRAMEPACK_FILTER_SUB, 1, 0, "sub + planes + zstd 1"),
	D(3, RD_FRAMEPACK_FILTER_UP, 1, 0, "up + planes + zstd 1"),
	D(3, RD_FRAMEPACK_FILTER_AVG, 1, 0, "avg + planes + zstd 1"),
	D(3, RD_FRAMEPACK_FILTER_PAETH, 1, 0, "paeth + planes + zstd 1"),
};

#define NCASES (sizeof(cases) / sizeof(cases[0]))

struct result {
	uint32_t bytes;
	double enc_ms, dec_ms, psnr;
};
static struct result results[2][2][NCASES];

/* The case of format fmt, encoding enc and filter (or quality) k. */
static size_t find_case(int fmt, enum rd_framepack_encoding enc, int level, int k)
{
	for (size_t c = 0; c < NCASES; c++)
		if (cases[c].fmt == fmt && cases[c].enc == enc &&
		    (enc == RD_FRAMEPACK_JPEG ? cases[c].quality == k && cases[c].subsamp == 0
					      : cases[c].level == level && !cases[c].literals && !cases[c].workers &&
							(enc == RD_FRAMEPACK_ZSTD || (int)cases[c].filter == k)))
			return c;
	return 0;
}

/* Best of at least 3 runs and 0.25 s. */
#define MIN_REPS 3
#define MIN_SECONDS 0.25

int main(int argc, char **argv)
{
	const char *path = argc > 1 ? argv[1] : NULL;
	static const int sizes[2][2] = {{640, 360}, {1280, 720}};
	static const int spps[2] = {8, 64};
	struct rd_lut3d luts[4];
	struct rd_error err = {0};
	struct rd_framepack_enc *enc = NULL;
	struct rd_framepack_dec *dec = NULL;
	struct frame frames[2][2];
	char date[64];
	time_t now = time(NULL);

	strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S %Z", localtime(&now));
	for (int k = 1; k <= 3; k++) {
		struct rd_display_params p;
		struct rd_aces a;
		rd_display_params_default(displays[k], &p);
		if (rd_aces_init(&a, RD_SPACE_REC709, &p, &err) ||
		    rd_lut3d_build(&luts[k], &a, RD_LUT3D_SIZE, &err)) {
			fprintf(stderr, "bench_framepack: %s\n", err.msg);
			return 1;
		}
	}
	if (rd_framepack_enc_create(&enc, &err) || rd_framepack_dec_create(&dec, &err)) {
		fprintf(stderr, "bench_framepack: %s\n", err.msg);
		return 1;
	}
	for (int si = 0; si < 2; si++)
		for (int pi = 0; pi < 2; pi++) {
			fprintf(stderr, "bench_framepack: rendering %dx%d at %d spp\n", sizes[si][0],
				sizes[si][1], spps[pi]);
			if (make_frame(&frames[si][pi], sizes[si][0], sizes[si][1], spps[pi], luts)) {
				fprintf(stderr, "bench_framepack: render failed\n");
				return 1;
			}
		}

	emit("## Frame encoding\n\n");
	emit("Reproduce with `make bench` (or `build/tests/bench/bench_framepack "
	     "tests/bench/RESULTS.md`, which rewrites only this section). %s. The Cornell box "
	     "(`builtin:cornell`, renderer defaults) rendered at each size and sample count, "
	     "through the 65^3 display LUT with exposure 1 (`rd_frame_encode_rows`): sdr-srgb "
	     "to RGBA8, hdr10-1000 to RGB10A2 (PQ), scrgb to RGBA16F. Each payload is encoded by "
	     "`rd_framepack_encode` and decoded by `rd_framepack_decode` on one thread, with one "
	     "encoder reused (as for one subscriber); times are the best of at least %d runs and "
	     "%.2f s. \"bytes\" is the payload (a message adds the 128-byte header); \"ratio\" is "
	     "raw pixel bytes over payload bytes; Mbit/s is at 10 frames a second. Error is over "
	     "the R, G, B codes against the frame that was encoded: PSNR with peak 255 and the "
	     "largest absolute code difference; the zstd rows are lossless, checked byte for "
	     "byte. \"planes\": the delta encoding (protocol/frame.md) — the filter named, then "
	     "the residuals of each band of rows as byte planes, then zstd; \"planes\" alone is "
	     "filter 0. Negative zstd levels store noisy pixels raw unless literals are coded "
	     "(`ZSTD_c_literalCompressionMode`).\n\n",
	     date, MIN_REPS, MIN_SECONDS);
	for (int si = 0; si < 2; si++)
		for (int pi = 0; pi < 2; pi++) {
			struct frame *f = &frames[si][pi];
			int maxe;
			emit("### %dx%d, %d spp\n\n", f->w, f->h, f->spp);
			if (pi == 1) {
				double db = psnr_rgba8(frames[si][0].px[1], f->px[1],
						       (size_t)f->w * f->h, &maxe);
				emit("Noise for scale: the 8-spp RGBA8 frame against this one is "
				     "%.1f dB PSNR.\n\n",
				     db);
			}
			emit("| format | encoding | bytes | ratio | Mbit/s | encode ms | decode ms | "
			     "PSNR dB | max error |\n|---|---|--:|--:|--:|--:|--:|--:|--:|\n");
			for (size_t c = 0; c < sizeof(cases) / sizeof(cases[0]); c++) {
				const struct bcase *bc = &cases[c];
				enum rd_framepack_format fmt = (enum rd_framepack_format)bc->fmt;
				struct rd_framepack_params p;
				struct rd_frame_header h;
				size_t bpp = rd_framepack_format_bytes(fmt), raw = bpp * f->w * f->h;
				size_t cap = rd_framepack_message_bound(fmt, f->w, f->h, bc->enc), len = 0;
				unsigned char *msg = malloc(cap), *back = malloc(raw);
				const unsigned char *pl;
				double enc_best = 1e30, dec_best = 1e30, t0, total;
				int reps;

				rd_framepack_params_default(&p);
				p.encoding = bc->enc;
				p.level = bc->level;
				p.literals = bc->literals;
				p.filter = bc->filter;
				p.quality = bc->quality;
				p.subsamp = bc->subsamp;
				p.workers = bc->workers;
				memset(&h, 0, sizeof(h));
				h.width = (uint32_t)f->w;
				h.height = (uint32_t)f->h;
				h.format = fmt;
				for (reps = 0, total = 0; reps < MIN_REPS || total < MIN_SECONDS; reps++) {
					t0 = rd_time_now();
					if (rd_framepack_pack(enc, &p, &h, f->px[fmt], bpp * f->w, msg,
							      cap, &len, &err)) {
						fprintf(stderr, "bench_framepack: %s\n", err.msg);
						return 1;
					}
					t0 = rd_time_now() - t0;
					total += t0;
					enc_best = t0 < enc_best ? t0 : enc_best;
				}
				if (rd_framepack_message_parse(msg, len, &h, &pl, &err)) {
					fprintf(stderr, "bench_framepack: %s\n", err.msg);
					return 1;
				}
				for (reps = 0, total = 0; reps < MIN_REPS || total < MIN_SECONDS; reps++) {
					t0 = rd_time_now();
					if (rd_framepack_decode(dec, &h, pl, back, raw, &err)) {
						fprintf(stderr, "bench_framepack: %s\n", err.msg);
						return 1;
					}
					t0 = rd_time_now() - t0;
					total += t0;
					dec_best = t0 < dec_best ? t0 : dec_best;
				}
				char errs[64];
				if (bc->enc == RD_FRAMEPACK_JPEG) {
					double db = psnr_rgba8(f->px[1], back, (size_t)f->w * f->h, &maxe);
					snprintf(errs, sizeof(errs), "%.2f | %d", db, maxe);
				} else if (memcmp(back, f->px[fmt], raw) == 0) {
					snprintf(errs, sizeof(errs), "lossless | 0");
				} else {
					fprintf(stderr, "bench_framepack: %s did not round-trip\n",
						bc->label);
					return 1;
				}
				int is_default = !bc->workers &&
					((bc->enc == RD_FRAMEPACK_ZSTD && bc->level == 1) ||
					(bc->enc == RD_FRAMEPACK_DELTA_ZSTD && bc->level == 1 &&
					 bc->filter == RD_FRAMEPACK_FILTER_AVG) ||
					(bc->enc == RD_FRAMEPACK_JPEG && bc->quality == 90 &&
					 bc->subsamp == RD_FRAMEPACK_SUBSAMP_420));
				struct result *res = &results[si][pi][c];
				res->bytes = h.payload_bytes;
				res->enc_ms = enc_best * 1e3;
				res->dec_ms = dec_best * 1e3;
				res->psnr = bc->enc == RD_FRAMEPACK_JPEG
						    ? psnr_rgba8(f->px[1], back, (size_t)f->w * f->h, &maxe)
						    : INFINITY;
				emit("| %s | %s | %s%u%s | %.2f | %.1f | %.2f | %.2f | %s |\n",
				     fmt_names[fmt], bc->label, is_default ? "**" : "", h.payload_bytes,
				     is_default ? "**" : "", (double)raw / h.payload_bytes,
				     h.payload_bytes * 8.0 * 10 / 1e6, enc_best * 1e3, dec_best * 1e3,
				     errs);
				free(msg);
				free(back);
			}
			emit("\n");
		}
	/* Summary: the defaults of each path against raw zstd 1 */
	emit("### Summary\n\n");
	emit("Bytes a frame for the defaults (`rd_framepack_params_default`: zstd 1; delta: avg "
	     "filter + byte planes + zstd 1; JPEG q90 4:2:0) and the saving against raw zstd 1. "
	     "\"best filter\" is the smallest of the five delta rows.\n\n");
	emit("| frame | format | zstd 1 | avg + planes | saving | best filter | JPEG q90 4:2:0 | "
	     "JPEG vs zstd 1 | JPEG PSNR dB |\n|---|---|--:|--:|--:|---|--:|--:|--:|\n");
	for (int si = 0; si < 2; si++)
		for (int pi = 0; pi < 2; pi++)
			for (int fmt = 1; fmt <= 3; fmt++) {
				struct result *r = results[si][pi];
				size_t z = find_case(fmt, RD_FRAMEPACK_ZSTD, 1, 0);
				size_t d = find_case(fmt, RD_FRAMEPACK_DELTA_ZSTD, 1, RD_FRAMEPACK_FILTER_AVG);
				uint32_t best = UINT32_MAX;
				const char *best_name = "";
				for (int k = 0; k <= 4; k++) {
					size_t c = find_case(fmt, RD_FRAMEPACK_DELTA_ZSTD, 1, k);
					if (r[c].bytes < best) {
						best = r[c].bytes;
						best_name = rd_framepack_filter_name((enum rd_framepack_filter)k);
					}
				}
				char jp[96] = "– | – | –";
				if (fmt == 1) {
					size_t j = find_case(1, RD_FRAMEPACK_JPEG, 0, 90);
					snprintf(jp, sizeof(jp), "%u | %.1fx smaller | %.2f", r[j].bytes,
						 (double)r[z].bytes / r[j].bytes, r[j].psnr);
				}
				emit("| %dx%d %d spp | %s | %u | %u | %.0f%% | %s | %s |\n",
				     frames[si][pi].w, frames[si][pi].h, frames[si][pi].spp,
				     fmt_names[fmt], r[z].bytes, r[d].bytes,
				     100.0 * (1.0 - (double)r[d].bytes / r[z].bytes), best_name, jp);
			}
	emit("\n");
	rd_framepack_enc_destroy(enc);
	rd_framepack_dec_destroy(dec);
	for (int k = 1; k <= 3; k++)
		rd_lut3d_release(&luts[k]);
	for (int si = 0; si < 2; si++)
		for (int pi = 0; pi < 2; pi++)
			for (int k = 1; k <= 3; k++)
				free(frames[si][pi].px[k]);
	if (path && rt_bench_write_section(path, "## Frame encoding", section, section_len)) {
		fprintf(stderr, "bench_framepack: cannot write %s\n", path);
		return 1;
	}
	return 0;
}
