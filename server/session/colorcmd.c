/* `rayd color`: linear "r g b" lines on stdin -> display signals on stdout
 * through color/'s ACES transforms, and PQ encode/decode of single values.
 * session/ — the command behind main.c's "color". */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "color/aces.h"
#include "colorcmd.h"

/* Longest input line accepted (bytes, without the newline). */
#define RD_COLORCMD_MAX_LINE 4096
/* Between the numbers of a line */
#define RD_COLORCMD_SEPARATORS " \t,"

static const char rd_colorcmd__usage[] =
	"usage: rayd color --display NAME [--from SPACE] [options] < rgb.txt\n"
	"       rayd color --pq-encode | --pq-decode < values.txt\n"
	"\n"
	"rayd color: the ACES display transforms as a calculator. Each line \"r g b\"\n"
	"on stdin (linear RGB in the --from space) gives one line \"r g b\" of the\n"
	"display signal on stdout (%.9g, unquantised and undithered; scrgb prints\n"
	"linear values, 1.0 = 80 cd/m^2). Numbers are separated by blanks or\n"
	"commas; blank lines and lines starting with # are skipped. Options also\n"
	"take the form --name=value.\n"
	"  --from SPACE         rec709 | acescg | ap0 | rec2020 | p3d65 (default rec709)\n"
	"  --display NAME       sdr-srgb | sdr-rec709 | hdr10-1000 | hdr10-2000 |\n"
	"                       hdr10-4000 | p3d65-pq-1000 | scrgb\n"
	"  --exposure S         multiply the input by 2^S, -64..64 (default 0)\n"
	"  --blue-fix F         blend the input with its blue-light artifact fix LMT\n"
	"                       image in AP0 by F, 0..1 (default 0)\n"
	"  --display-primaries rx,ry,gx,gy,bx,by,wx,wy\n"
	"                       remap the signal to a panel with these CIE xy primaries\n"
	"                       and white: decode, matrix with Bradford adaptation,\n"
	"                       clamp, encode (e.g. AdobeRGB or a P3 laptop panel)\n"
	"  --y-min C  --y-mid C  --y-max C\n"
	"                       the HDR tone scale's black, mid point and peak in cd/m^2\n"
	"                       (hdr10-*, p3d65-pq-1000, scrgb; default 0.0001, 15 and\n"
	"                       the display's peak; Y_MIN <= 0.02, 48 <= Y_MAX <= 10000)\n"
	"  --pq-encode          each line one luminance in cd/m^2 (>= 0) -> its\n"
	"                       SMPTE ST 2084 signal\n"
	"  --pq-decode          each line one ST 2084 signal (0..1) -> cd/m^2\n"
	"exit status: 0 done, 1 stdout not writable, 2 bad usage or input line\n";

enum rd_colorcmd__mode { RD_COLORCMD_RGB, RD_COLORCMD_PQ_ENCODE, RD_COLORCMD_PQ_DECODE };

__attribute__((format(printf, 1, 2))) static int rd_colorcmd__usage_error(const char *fmt, ...)
{
	va_list ap;

	fprintf(stderr, "rayd: color: ");
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fprintf(stderr, " (see rayd color --help)\n");
	return 2;
}

__attribute__((format(printf, 2, 3))) static int rd_colorcmd__line_error(long line, const char *fmt,
									 ...)
{
	va_list ap;

	fprintf(stderr, "rayd: color: stdin line %ld: ", line);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
	return 2;
}

/* A finite number filling all of s. */
static int rd_colorcmd__number(const char *s, double *out)
{
	char *end;
	double v;

	if (!s || !*s)
		return -1;
	errno = 0;
	v = strtod(s, &end);
	if (*end || end == s || !isfinite(v))
		return -1;
	*out = v;
	return 0;
}

/* Options */

struct rd_colorcmd__opts {
	enum rd_colorcmd__mode mode;
	enum rd_color_space from;
	int have_display;
	struct rd_display_params p;
	double exposure_stops, blue_fix, y[3];
	int have_y[3], have_primaries, have_exposure, have_blue_fix, have_from;
	struct rd_primaries primaries;
};

static int rd_colorcmd__parse_primaries(const char *s, struct rd_primaries *out)
{
	double v[8];
	char tok[64];
	int n = 0;

	while (n < 8) {
		size_t len = strcspn(s, ",");

		if (len == 0 || len >= sizeof(tok))
			return -1;
		memcpy(tok, s, len);
		tok[len] = 0;
		if (rd_colorcmd__number(tok, &v[n++]))
			return -1;
		s += len;
		if (*s == 0)
			break;
		s++; /* the comma */
	}
	if (n != 8 || *s)
		return -1;
	*out = (struct rd_primaries){v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]};
	return 0;
}

static int rd_colorcmd__parse(int argc, char **argv, struct rd_colorcmd__opts *o, int *help)
{
	static const char *const y_names[3] = {"--y-min", "--y-mid", "--y-max"};
	enum rd_display display = RD_DISPLAY_SDR_SRGB;
	int pq_flags = 0;

	memset(o, 0, sizeof(*o));
	o->mode = RD_COLORCMD_RGB;
	o->from = RD_SPACE_REC709;
	*help = 0;
	for (int i = 1; i < argc; i++) {
		const char *a = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
		const char *eq = a[0] == '-' && a[1] == '-' ? strchr(a, '=') : NULL;
		char name[32];
		int yi = -1, inline_val = 0;

		/* --name=value */
		if (eq) {
			if ((size_t)(eq - a) >= sizeof(name))
				return rd_colorcmd__usage_error("unknown option %.40s", a);
			memcpy(name, a, (size_t)(eq - a));
			name[eq - a] = 0;
			a = name;
			val = eq + 1;
			inline_val = 1;
		}

#define NEED_VALUE()                                                                               \
	do {                                                                                       \
		if (!val)                                                                          \
			return rd_colorcmd__usage_error("%s needs a value", a);                    \
		if (!inline_val)                                                                   \
			i++;                                                                       \
	} while (0)
#define BAD_VALUE(what) return rd_colorcmd__usage_error("bad value \"%s\" for %s (%s)", val, a, what)
		for (int k = 0; k < 3; k++)
			if (!strcmp(a, y_names[k]))
				yi = k;
		if (inline_val && (!strcmp(a, "--help") || !strcmp(a, "--pq-encode") ||
				   !strcmp(a, "--pq-decode")))
			return rd_colorcmd__usage_error("%s takes no value", a);
		if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
			*help = 1;
			return 0;
		} else if (!strcmp(a, "--from")) {
			NEED_VALUE();
			if (rd_color_space_parse(val, &o->from))
				BAD_VALUE("rec709, acescg, ap0, rec2020 or p3d65");
			o->have_from = 1;
		} else if (!strcmp(a, "--display")) {
			NEED_VALUE();
			if (rd_display_parse(val, &display))
				BAD_VALUE("sdr-srgb, sdr-rec709, hdr10-1000, hdr10-2000, hdr10-4000, "
					  "p3d65-pq-1000 or scrgb");
			o->have_display = 1;
		} else if (!strcmp(a, "--exposure")) {
			NEED_VALUE();
			if (rd_colorcmd__number(val, &o->exposure_stops) || fabs(o->exposure_stops) > 64)
				BAD_VALUE("stops, -64..64");
			o->have_exposure = 1;
		} else if (!strcmp(a, "--blue-fix")) {
			NEED_VALUE();
			if (rd_colorcmd__number(val, &o->blue_fix) || o->blue_fix < 0 || o->blue_fix > 1)
				BAD_VALUE("a strength 0..1");
			o->have_blue_fix = 1;
		} else if (!strcmp(a, "--display-primaries")) {
			NEED_VALUE();
			if (rd_colorcmd__parse_primaries(val, &o->primaries))
				BAD_VALUE("8 numbers rx,ry,gx,gy,bx,by,wx,wy");
			o->have_primaries = 1;
		} else if (yi >= 0) {
			NEED_VALUE();
			if (rd_colorcmd__number(val, &o->y[yi]) || !(o->y[yi] > 0))
				BAD_VALUE("cd/m^2 > 0");
			o->have_y[yi] = 1;
		} else if (!strcmp(a, "--pq-encode")) {
			o->mode = RD_COLORCMD_PQ_ENCODE;
			pq_flags++;
		} else if (!strcmp(a, "--pq-decode")) {
			o->mode = RD_COLORCMD_PQ_DECODE;
			pq_flags++;
		} else if (a[0] == '-') {
			return rd_colorcmd__usage_error("unknown option %s", a);
		} else {
			return rd_colorcmd__usage_error("unexpected argument \"%s\"", a);
		}
#undef NEED_VALUE
#undef BAD_VALUE
	}

	/* Combinations */
	if (pq_flags > 1)
		return rd_colorcmd__usage_error("--pq-encode and --pq-decode exclude each other");
	if (o->mode != RD_COLORCMD_RGB) {
		if (o->have_display || o->have_from || o->have_exposure || o->have_blue_fix ||
		    o->have_primaries || o->have_y[0] || o->have_y[1] || o->have_y[2])
			return rd_colorcmd__usage_error("%s takes no other option",
							o->mode == RD_COLORCMD_PQ_ENCODE ? "--pq-encode"
											 : "--pq-decode");
		return 0;
	}
	if (!o->have_display)
		return rd_colorcmd__usage_error("needs --display NAME (or --pq-encode / --pq-decode)");
	rd_display_params_default(display, &o->p);
	for (int k = 0; k < 3; k++) {
		if (!o->have_y[k])
			continue;
		if (!rd_display_is_ssts(display))
			return rd_colorcmd__usage_error(
				"%s applies only to hdr10-*, p3d65-pq-1000 and scrgb, not %s", y_names[k],
				rd_display_name(display));
		if (k == 0)
			o->p.y_min = o->y[k];
		else if (k == 1)
			o->p.y_mid = o->y[k];
		else
			o->p.y_max = o->y[k];
	}
	o->p.exposure = exp2(o->exposure_stops);
	o->p.blue_fix = o->blue_fix;
	if (o->have_primaries) {
		o->p.remap = 1;
		o->p.remap_to = o->primaries;
	}
	return 0;
}

/* Input */

struct rd_colorcmd__input {
	char buf[65536];
	size_t len, pos;
	int eof;
	long line;
};

/* The next line into out (NUL-terminated, without its "\n" or "\r\n").
 * Returns 1 for a line, 0 at the end of the input, -1 for a line longer
 * than cap - 1 bytes or holding a NUL byte, -2 for a read error. Flushes
 * stdout before every read that may block. */
static int rd_colorcmd__getline(struct rd_colorcmd__input *in, char *out, size_t cap)
{
	size_t n = 0;
	int bad = 0, any = 0;

	for (;;) {
		char ch;

		if (in->pos == in->len) {
			ssize_t r;

			if (in->eof)
				break;
			fflush(stdout);
			r = read(0, in->buf, sizeof(in->buf));
			if (r < 0 && errno == EINTR)
				continue;
			if (r < 0)
				return -2;
			if (r == 0) {
				in->eof = 1;
				continue;
			}
			in->len = (size_t)r;
			in->pos = 0;
		}
		ch = in->buf[in->pos++];
		any = 1;
		if (ch == '\n')
			break;
		if (ch == 0 || n + 1 >= cap)
			bad = 1;
		else
			out[n++] = ch;
	}
	if (!any)
		return 0;
	in->line++;
	if (n > 0 && out[n - 1] == '\r')
		n--;
	out[n] = 0;
	return bad ? -1 : 1;
}

/* Splits line at blanks and commas into at most max numbers. Returns the count, 0
 * for a blank or # line, or -1 after reporting a bad token or count. */
static int rd_colorcmd__numbers(char *line, long lineno, double *v, int want, const char *what)
{
	int n = 0;
	char *s = line + strspn(line, RD_COLORCMD_SEPARATORS);

	if (*s == 0 || *s == '#')
		return 0;
	while (*s) {
		char *tok = s;
		size_t len = strcspn(s, RD_COLORCMD_SEPARATORS);
		char *end;
		double x;

		s += len;
		if (*s)
			*s++ = 0;
		s += strspn(s, RD_COLORCMD_SEPARATORS);
		if (n == want) {
			n++;
			continue; /* counted for the message */
		}
		errno = 0;
		x = strtod(tok, &end);
		if (*end || end == tok) {
			for (char *c = tok; *c; c++)
				if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f)
					*c = '?';
			return rd_colorcmd__line_error(lineno, "\"%.40s\" is not a number", tok), -1;
		}
		if (!isfinite(x))
			return rd_colorcmd__line_error(lineno, "\"%.40s\" is not a finite number", tok),
			       -1;
		v[n++] = x;
	}
	if (n != want) {
		rd_colorcmd__line_error(lineno, "expected %s, got %d number%s", what, n,
					n == 1 ? "" : "s");
		return -1;
	}
	return n;
}

/* -0 prints as "-0"; a signal never needs the sign */
static double rd_colorcmd__unsigned_zero(double v)
{
	return v == 0 ? 0.0 : v;
}

static int rd_colorcmd__run(const struct rd_colorcmd__opts *o, const struct rd_aces *a)
{
	static struct rd_colorcmd__input in; /* 64 KiB: not on the stack */
	char line[RD_COLORCMD_MAX_LINE + 1];
	int rc;

	memset(&in, 0, sizeof(in));
	while ((rc = rd_colorcmd__getline(&in, line, sizeof(line))) != 0) {
		double v[3];
		int n;

		if (rc == -2) {
			fprintf(stderr, "rayd: color: cannot read stdin: %s\n", strerror(errno));
			return 2;
		}
		if (rc == -1)
			return rd_colorcmd__line_error(in.line, "longer than %d bytes or holds a NUL byte",
						       RD_COLORCMD_MAX_LINE);
		if (o->mode == RD_COLORCMD_RGB) {
			n = rd_colorcmd__numbers(line, in.line, v, 3, "3 numbers \"r g b\"");
			if (n < 0)
				return 2;
			if (n == 0)
				continue;
			rd_aces_apply(a, v, v);
			printf("%.9g %.9g %.9g\n", rd_colorcmd__unsigned_zero(v[0]),
			       rd_colorcmd__unsigned_zero(v[1]), rd_colorcmd__unsigned_zero(v[2]));
			continue;
		}
		n = rd_colorcmd__numbers(line, in.line, v, 1, "1 number");
		if (n < 0)
			return 2;
		if (n == 0)
			continue;
		if (o->mode == RD_COLORCMD_PQ_ENCODE) {
			if (v[0] < 0)
				return rd_colorcmd__line_error(in.line, "%.9g cd/m^2 is negative", v[0]);
			printf("%.9g\n", rd_pq_encode(v[0]));
		} else {
			if (v[0] < 0 || v[0] > 1)
				return rd_colorcmd__line_error(in.line, "PQ signal %.9g is outside 0..1",
							       v[0]);
			printf("%.9g\n", rd_colorcmd__unsigned_zero(rd_pq_decode(v[0])));
		}
	}
	return 0;
}

int rd_colorcmd_main(int argc, char **argv)
{
	struct rd_colorcmd__opts o;
	struct rd_aces a;
	struct rd_error err;
	int help, rc;

	if (rd_colorcmd__parse(argc, argv, &o, &help))
		return 2;
	if (help) {
		fputs(rd_colorcmd__usage, stdout);
		return fflush(stdout) ? 1 : 0;
	}
	if (o.mode == RD_COLORCMD_RGB) {
		rd_error_clear(&err);
		if (rd_aces_init(&a, o.from, &o.p, &err))
			return rd_colorcmd__usage_error("%s", err.msg);
	}
	rc = rd_colorcmd__run(&o, &a);
	if (fflush(stdout) || ferror(stdout)) {
		fprintf(stderr, "rayd: color: cannot write stdout\n");
		return rc ? rc : 1;
	}
	return rc;
}
