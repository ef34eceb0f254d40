/* A deterministic fuzz of the WebSocket reader: random valid client streams,
 * then random byte mutations, fed whole and in random pieces, sometimes with
 * a failing allocation. The reader must not crash or read out of bounds (run
 * under make asan), must give the same events for every split, and must end
 * in a close, an error or waiting for bytes, with every text valid UTF-8. */
#include "../test.h"

#include <stdint.h>

#include "core/mem.h"
#include "net/ws.h"

#define ITERATIONS 20000
#define MAXEV 64

static uint64_t rng = 0x243f6a8885a308d3ull; /* fixed seed */
static uint64_t rnd(void)
{
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	return rng;
}
static size_t rnd_below(size_t n) { return n ? (size_t)(rnd() % n) : 0; }

struct buf {
	unsigned char *b;
	size_t n, cap;
};

static void put(struct buf *s, const void *p, size_t n)
{
	if (s->n + n > s->cap) {
		s->cap = (s->n + n) * 2 + 64;
		s->b = realloc(s->b, s->cap);
	}
	if (n)
		memmove(s->b + s->n, p, n);
	s->n += n;
}

struct ev {
	int type;
	unsigned code;
	size_t len;
	unsigned char *data;
};

struct log {
	int n, stop_at, bad_nul;
	struct ev ev[MAXEV];
};

static int record(void *ctx, const struct rd_ws_event *e)
{
	struct log *lg = ctx;
	if (e->data[e->len] != '\0')
		lg->bad_nul = 1;
	if (lg->n < MAXEV) {
		struct ev *v = &lg->ev[lg->n];
		v->type = e->type;
		v->code = e->code;
		v->len = e->len;
		v->data = malloc(e->len + 1);
		memcpy(v->data, e->data, e->len);
	}
	lg->n++;
	return lg->stop_at > 0 && lg->n >= lg->stop_at;
}

static void log_clear(struct log *lg)
{
	for (int i = 0; i < lg->n && i < MAXEV; i++)
		free(lg->ev[i].data);
	memset(lg, 0, sizeof(*lg));
}

static void log_add(struct log *lg, int type, unsigned code, const void *p, size_t n)
{
	struct rd_ws_event e = {type, NULL, n, code};
	unsigned char *copy = malloc(n + 1);
	memcpy(copy, p, n);
	copy[n] = '\0';
	e.data = copy;
	record(lg, &e);
	free(copy);
}

static int log_equal(const struct log *a, const struct log *b)
{
	if (a->n != b->n)
		return 0;
	for (int i = 0; i < a->n && i < MAXEV; i++) {
		const struct ev *x = &a->ev[i], *y = &b->ev[i];
		if (x->type != y->type || x->code != y->code || x->len != y->len ||
		    memcmp(x->data, y->data, x->len) != 0)
			return 0;
	}
	return 1;
}

/* A reference UTF-8 check written differently from the reader's: decode
 * each code point, then reject overlongs, surrogates and > U+10FFFF. */
static int utf8_ok(const unsigned char *s, size_t n)
{
	static const unsigned min[] = {0, 0x80, 0x800, 0x10000};
	for (size_t i = 0; i < n;) {
		unsigned c = s[i], cp, k;
		if (c < 0x80) {
			i++;
			continue;
		}
		if ((c & 0xe0) == 0xc0)
			k = 1, cp = c & 0x1f;
		else if ((c & 0xf0) == 0xe0)
			k = 2, cp = c & 0x0f;
		else if ((c & 0xf8) == 0xf0)
			k = 3, cp = c & 0x07;
		else
			return 0;
		if (n - i <= k)
			return 0;
		for (unsigned j = 1; j <= k; j++) {
			if ((s[i + j] & 0xc0) != 0x80)
				return 0;
			cp = cp << 6 | (s[i + j] & 0x3f);
		}
		if (cp < min[k] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff))
			return 0;
		i += k + 1;
	}
	return 1;
}

/* ---- Valid streams, and the events they must give ---- */

static void client_frame(struct buf *s, int opcode, int fin, const void *p, size_t n)
{
	unsigned char mask[4] = {(unsigned char)rnd(), (unsigned char)rnd(), (unsigned char)rnd(),
				 (unsigned char)rnd()};
	unsigned char *f = malloc(n + 14);
	put(s, f, rd_ws_client_frame(f, n + 14, opcode, fin, mask, p, n));
	free(f);
}

/* Random valid UTF-8 of about n bytes: ASCII mostly, every length of
 * sequence, the edges of each range. */
static size_t random_utf8(unsigned char *out, size_t n)
{
	static const unsigned edges[] = {0x7f, 0x80, 0x7ff, 0x800, 0xd7ff, 0xe000,
					 0xfffd, 0xffff, 0x10000, 0x10ffff};
	size_t len = 0;
	while (len + 4 <= n) {
		unsigned cp;
		switch (rnd_below(6)) {
		case 0: cp = edges[rnd_below(10)]; break;
		case 1: cp = 0x80 + (unsigned)rnd_below(0x800 - 0x80); break;
		case 2: cp = 0x800 + (unsigned)rnd_below(0x10000 - 0x800); break;
		case 3: cp = 0x10000 + (unsigned)rnd_below(0x100000); break;
		default: cp = (unsigned)rnd_below(0x80); break;
		}
		if (cp >= 0xd800 && cp <= 0xdfff)
			cp = 'x';
		if (cp < 0x80) {
			out[len++] = (unsigned char)cp;
		} else if (cp < 0x800) {
			out[len++] = (unsigned char)(0xc0 | cp >> 6);
			out[len++] = (unsigned char)(0x80 | (cp & 0x3f));
		} else if (cp < 0x10000) {
			out[len++] = (unsigned char)(0xe0 | cp >> 12);
			out[len++] = (unsigned char)(0x80 | (cp >> 6 & 0x3f));
			out[len++] = (unsigned char)(0x80 | (cp & 0x3f));
		} else {
			out[len++] = (unsigned char)(0xf0 | cp >> 18);
			out[len++] = (unsigned char)(0x80 | (cp >> 12 & 0x3f));
			out[len++] = (unsigned char)(0x80 | (cp >> 6 & 0x3f));
			out[len++] = (unsigned char)(0x80 | (cp & 0x3f));
		}
	}
	while (len < n)
		out[len++] = (unsigned char)('a' + rnd_below(26));
	return len;
}

static size_t random_length(void)
{
	switch (rnd_below(20)) {
	case 0: return 126 + rnd_below(400); /* 16-bit lengths */
	case 1: return rnd_below(500) == 0 ? 65536 + rnd_below(5000) : rnd_below(4); /* 64-bit */
	default: return rnd_below(40);
	}
}

static void random_control(struct buf *s, struct log *want)
{
	unsigned char p[RD_WS_CONTROL_MAX];
	size_t n = rnd_below(4) ? rnd_below(20) : RD_WS_CONTROL_MAX;
	int opcode = rnd_below(2) ? RD_WS_PING : RD_WS_PONG;
	for (size_t i = 0; i < n; i++)
		p[i] = (unsigned char)rnd();
	client_frame(s, opcode, 1, p, n);
	log_add(want, opcode == RD_WS_PING ? RD_WS_EV_PING : RD_WS_EV_PONG, 0, p, n);
}

/* A message in 1-4 fragments cut anywhere (inside code points too), with
 * control frames between them. */
static void random_message(struct buf *s, struct log *want)
{
	size_t n = random_length();
	unsigned char *p = malloc(n + 4);
	int is_text = rnd_below(2);
	if (is_text)
		n = random_utf8(p, n);
	else
		for (size_t i = 0; i < n; i++)
			p[i] = (unsigned char)rnd();
	int parts = 1 + (int)rnd_below(4);
	size_t at = 0;
	for (int k = 0; k < parts; k++) {
		size_t m = k == parts - 1 ? n - at : rnd_below(n - at + 1);
		client_frame(s, k ? RD_WS_CONT : is_text ? RD_WS_TEXT : RD_WS_BINARY,
			     k == parts - 1, p + at, m);
		at += m;
		if (k < parts - 1 && rnd_below(3) == 0)
			random_control(s, want);
	}
	log_add(want, is_text ? RD_WS_EV_TEXT : RD_WS_EV_BINARY, 0, p, n);
	free(p);
}

static void random_stream(struct buf *s, struct log *want, int *closes)
{
	int frames = 1 + (int)rnd_below(10);
	for (int i = 0; i < frames; i++) {
		if (rnd_below(4) == 0)
			random_control(s, want);
		else
			random_message(s, want);
	}
	*closes = rnd_below(2);
	if (*closes) {
		unsigned char p[RD_WS_CONTROL_MAX] = {0x03, 0xe8};
		size_t n = 2 + random_utf8(p + 2, rnd_below(30));
		client_frame(s, RD_WS_CLOSE, 1, p, n);
		log_add(want, RD_WS_EV_CLOSE, 1000, p + 2, n - 2);
	}
}

/* ---- Mutations ---- */

static void mutate(struct buf *s)
{
	int count = 1 + (int)rnd_below(6);
	for (int i = 0; i < count && s->n; i++) {
		size_t at = rnd_below(s->n);
		unsigned char b = (unsigned char)rnd();
		switch (rnd_below(8)) {
		case 0: s->b[at] ^= (unsigned char)(1u << rnd_below(8)); break;
		case 1: s->b[at] = b; break;
		case 2: /* insert a byte */
			put(s, &b, 1);
			memmove(s->b + at + 1, s->b + at, s->n - at - 1);
			s->b[at] = b;
			break;
		case 3: /* delete a byte */
			memmove(s->b + at, s->b + at + 1, s->n - at - 1);
			s->n--;
			break;
		case 4: s->n = at; break; /* truncate */
		case 5: { /* repeat a run */
			size_t len = 1 + rnd_below(16);
			if (len > s->n - at)
				len = s->n - at;
			unsigned char tmp[16];
			memcpy(tmp, s->b + at, len);
			put(s, tmp, len);
			break;
		}
		case 6: { /* byte 1 of a header: lengths that need extensions */
			static const unsigned char l[] = {0xfe, 0xff, 0x7e, 0x7f, 0xfd, 0x80};
			s->b[at] = l[rnd_below(6)];
			break;
		}
		default: /* an invalid UTF-8 byte (masked, so it lands anywhere) */
			s->b[at] ^= (unsigned char)(0x80 | rnd_below(0x80));
			break;
		}
	}
}

/* ---- Checks ---- */

/* What holds for any input: events end at the first close or error; codes
 * are the ones the reader may send; text and reasons are UTF-8; the state
 * says how the events ended. */
static int sane(const struct log *lg, enum rd_ws_state st, size_t max_message, int faults)
{
	for (int i = 0; i < lg->n && i < MAXEV; i++) {
		const struct ev *e = &lg->ev[i];
		int last = i == lg->n - 1;
		switch (e->type) {
		case RD_WS_EV_TEXT:
			if (!utf8_ok(e->data, e->len))
				return 0;
			/* fall through */
		case RD_WS_EV_BINARY:
			if (e->len > max_message)
				return 0;
			break;
		case RD_WS_EV_PING:
		case RD_WS_EV_PONG:
			if (e->len > RD_WS_CONTROL_MAX)
				return 0;
			break;
		case RD_WS_EV_CLOSE:
			if (!last || st != RD_WS_CLOSED || !utf8_ok(e->data, e->len) ||
			    (e->code != 1005 && !rd_ws_close_code_valid(e->code)))
				return 0;
			break;
		case RD_WS_EV_ERROR:
			if (!last || st != RD_WS_FAILED)
				return 0;
			if (e->code != 1002 && e->code != 1007 && e->code != 1009 &&
			    !(e->code == 1011 && faults))
				return 0;
			break;
		default:
			return 0;
		}
	}
	if (lg->n > MAXEV || lg->bad_nul)
		return 0;
	int type = lg->n ? lg->ev[lg->n - 1].type : -1;
	switch (st) {
	case RD_WS_OPEN: return type != RD_WS_EV_CLOSE && type != RD_WS_EV_ERROR;
	case RD_WS_CLOSED: return type == RD_WS_EV_CLOSE;
	case RD_WS_FAILED: return type == RD_WS_EV_ERROR;
	case RD_WS_STOPPED: return lg->stop_at > 0 && lg->n == lg->stop_at;
	}
	return 0;
}

static enum rd_ws_state feed(const struct buf *s, size_t max_message, size_t max_frame,
			     int pieces, struct log *lg)
{
	struct rd_ws_reader r;
	enum rd_ws_state st = RD_WS_OPEN;
	rd_ws_reader_init(&r, max_message, max_frame);
	for (size_t at = 0; at < s->n || at == 0;) {
		size_t n = pieces ? 1 + rnd_below(rnd_below(4) ? 8 : 2000) : s->n;
		if (n > s->n - at)
			n = s->n - at;
		st = rd_ws_reader_feed(&r, s->b + at, n, record, lg);
		at += n;
		if (s->n == 0)
			break;
	}
	/* a terminal state stays, and delivers nothing more */
	if (st != RD_WS_OPEN) {
		int n = lg->n;
		if (rd_ws_reader_feed(&r, s->b, s->n, record, lg) != st || lg->n != n)
			st = (enum rd_ws_state)-1;
	}
	if (r.state != st && st != (enum rd_ws_state)-1)
		st = (enum rd_ws_state)-1;
	rd_ws_reader_release(&r);
	return st;
}

static void fuzz_mutated_streams(void)
{
	static const size_t caps[] = {0, 16, 300, 1 << 20};
	int bad_sane = 0, bad_split = 0, bad_valid = 0;
	long outcomes[4] = {0};
	struct buf s = {0};

	for (int it = 0; it < ITERATIONS; it++) {
		struct log want = {0}, whole = {0}, pieces = {0};
		int closes, mutated = rnd_below(10) != 0;
		size_t max_message = mutated ? caps[rnd_below(4)] : 1 << 20;
		size_t max_frame = mutated && rnd_below(4) == 0 ? 50 : 0;

		s.n = 0;
		random_stream(&s, &want, &closes);
		if (mutated)
			mutate(&s);

		/* whole, then in random pieces: the same events */
		enum rd_ws_state a = feed(&s, max_message, max_frame, 0, &whole);
		enum rd_ws_state b = feed(&s, max_message, max_frame, 1, &pieces);
		if (!sane(&whole, a, max_message, 0))
			bad_sane++;
		if (a != b || !log_equal(&whole, &pieces))
			bad_split++;
		if (!mutated && (a != (closes ? RD_WS_CLOSED : RD_WS_OPEN) || !log_equal(&want, &whole)))
			bad_valid++;
		if ((unsigned)a < 4)
			outcomes[a]++;
		log_clear(&pieces);

		/* a failing allocation, or a callback that stops */
		int faults = rnd_below(8) == 0;
		pieces.stop_at = !faults && rnd_below(8) == 0 ? 1 + (int)rnd_below(4) : 0;
		if (faults)
			rd_mem_fail_after((long)rnd_below(3));
		b = feed(&s, max_message, max_frame, 1, &pieces);
		rd_mem_fail_after(-1);
		if (!sane(&pieces, b, max_message, faults))
			bad_sane++;
		log_clear(&pieces);
		log_clear(&whole);
		log_clear(&want);
	}
	free(s.b);
	printf("  %d iterations: %ld waiting, %ld closed, %ld failed\n", ITERATIONS, outcomes[0],
	       outcomes[1], outcomes[2]);
	CHECK(bad_sane == 0);
	CHECK(bad_split == 0);
	CHECK(bad_valid == 0);
	/* the mutations reach every ending */
	CHECK(outcomes[0] > 100 && outcomes[1] > 100 && outcomes[2] > 1000);
}

int main(void)
{
	RUN(fuzz_mutated_streams);
	TEST_MAIN_END();
}
