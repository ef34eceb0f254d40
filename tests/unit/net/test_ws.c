/* RFC 6455 framing: the handshake key, the reader against the RFC's examples,
 * every split of a stream, each protocol error with its close code, the UTF-8
 * and size rules, allocation failure, and the frame builders. Case numbers in
 * brackets are the Autobahn TestSuite cases a test mirrors
 * (/work/shared/notes/browser.md section 3.3). */
#include "../test.h"

#include <stdarg.h>
#include <stdint.h>

#include "core/mem.h"
#include "net/ws.h"

/* ---- Helpers: a byte stream of client frames, and an event log ---- */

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
	memcpy(s->b + s->n, p, n);
	s->n += n;
}

#define BYTES(s, ...)                                                         \
	do {                                                                  \
		static const unsigned char b_[] = {__VA_ARGS__};              \
		put(s, b_, sizeof(b_));                                       \
	} while (0)

/* A masked client frame; the mask changes from frame to frame. */
static void frame(struct buf *s, int opcode, int fin, const void *p, size_t n)
{
	static unsigned seq;
	unsigned char mask[4] = {0x37, 0xfa, 0x21, (unsigned char)(0x3d + seq++)};
	unsigned char *f = malloc(n + 14);
	size_t len = rd_ws_client_frame(f, n + 14, opcode, fin, mask, p, n);
	CHECK(len == n + (n < 126 ? 6 : n < 65536 ? 8 : 14));
	put(s, f, len);
	free(f);
}

static void text(struct buf *s, int opcode, int fin, const char *str)
{
	frame(s, opcode, fin, str, strlen(str));
}

/* A frame whose first byte also carries reserved bits rsv (0..7). */
static void frame_rsv(struct buf *s, int opcode, int rsv, const char *str)
{
	size_t at = s->n;
	text(s, opcode, 1, str);
	s->b[at] |= (unsigned char)(rsv << 4);
}

/* A close frame with a code and a reason, masked. */
static void close_frame(struct buf *s, unsigned code, const char *reason)
{
	unsigned char p[256];
	size_t n = strlen(reason);
	p[0] = (unsigned char)(code >> 8);
	p[1] = (unsigned char)code;
	memcpy(p + 2, reason, n);
	frame(s, RD_WS_CLOSE, 1, p, n + 2);
}

#define MAXEV 256

struct log {
	int n;
	int stop_at; /* > 0: the callback stops the reader at this event */
	int bad_nul; /* an event whose data was not NUL-terminated */
	struct ev {
		int type;
		unsigned code;
		size_t len;
		unsigned char *data;
	} ev[MAXEV];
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

static int ev_is(const struct log *lg, int i, int type, const void *data, size_t len)
{
	if (i >= lg->n || i >= MAXEV)
		return 0;
	const struct ev *v = &lg->ev[i];
	return v->type == type && v->len == len && (!len || memcmp(v->data, data, len) == 0);
}

static int ev_text(const struct log *lg, int i, const char *s)
{
	return ev_is(lg, i, RD_WS_EV_TEXT, s, strlen(s));
}

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static uint64_t rnd(void)
{
	rng_state ^= rng_state << 13;
	rng_state ^= rng_state >> 7;
	rng_state ^= rng_state << 17;
	return rng_state;
}

/* Feeds s in pieces of chunk bytes (0: all at once; SIZE_MAX: random
 * 1..64). Returns the last state. */
static enum rd_ws_state feed(struct rd_ws_reader *r, const struct buf *s, size_t chunk,
			     struct log *lg)
{
	enum rd_ws_state st = r->state;
	size_t at = 0;
	if (s->n == 0)
		return rd_ws_reader_feed(r, "", 0, record, lg);
	while (at < s->n) {
		size_t n = chunk == 0 ? s->n : chunk == SIZE_MAX ? 1 + rnd() % 64 : chunk;
		if (n > s->n - at)
			n = s->n - at;
		st = rd_ws_reader_feed(r, s->b + at, n, record, lg);
		at += n;
	}
	return st;
}

/* Runs s through a fresh reader (caps in bytes) at chunk. */
static enum rd_ws_state run(const struct buf *s, size_t max_message, size_t max_frame,
			    size_t chunk, struct log *lg)
{
	struct rd_ws_reader r;
	rd_ws_reader_init(&r, max_message, max_frame);
	enum rd_ws_state st = feed(&r, s, chunk, lg);
	rd_ws_reader_release(&r);
	return st;
}

/* s must fail with code after `before` good events, whole and byte by
 * byte, and the reader must take nothing afterwards. */
static int fails_with(const struct buf *s, unsigned code, int before)
{
	static const unsigned char more[] = {0x81, 0x80, 1, 2, 3, 4};
	int ok = 1;
	for (size_t chunk = 0; chunk <= 1; chunk++) {
		struct rd_ws_reader r;
		struct log lg = {0};
		rd_ws_reader_init(&r, 1 << 20, 0);
		enum rd_ws_state st = feed(&r, s, chunk, &lg);
		int n = lg.n;
		ok &= st == RD_WS_FAILED && n == before + 1 && lg.ev[n - 1].type == RD_WS_EV_ERROR &&
		      lg.ev[n - 1].code == code && r.code == code && r.error &&
		      lg.ev[n - 1].len == strlen(r.error);
		ok &= rd_ws_reader_feed(&r, more, sizeof(more), record, &lg) == RD_WS_FAILED;
		ok &= lg.n == n && !lg.bad_nul;
		if (!ok)
			printf("  chunk %zu: state %d, %d events, last code %u (%s), want %u\n", chunk,
			       st, lg.n, lg.n ? lg.ev[lg.n - 1].code : 0, r.error ? r.error : "-",
			       code);
		rd_ws_reader_release(&r);
		log_clear(&lg);
	}
	return ok;
}

/* ---- Handshake ---- */

static void accept_key_rfc_example(void)
{
	char out[29];
	/* RFC 6455 section 1.3 */
	CHECK(rd_ws_accept_key("dGhlIHNhbXBsZSBub25jZQ==", out) == 0);
	CHECK(strcmp(out, "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=") == 0);
	CHECK(rd_ws_accept_key("x3JJHMbDL1EzLkh9GBhXDw==", out) == 0);
	CHECK(strcmp(out, "HSmrc0sMlYUkAGmm5OPpG2HaGWk=") == 0);
}

static void accept_key_rejects_bad_keys(void)
{
	static const char *bad[] = {
		"",
		"dGhlIHNhbXBsZSBub25jZQ=",   /* 23 characters */
		"dGhlIHNhbXBsZSBub25jZQ",    /* no padding */
		"dGhlIHNhbXBsZSBub25jZQ==x", /* 25 */
		"dGhlIHNhbXBsZSBub25jZQAA",  /* 24 characters, 18 bytes */
		"dGhlIHNhbXBsZSBub25jZ===",  /* 15 bytes */
		"dGhlIHNhbXBsZSBu b25jZQ==", /* a space */
		"dGhlIHNhbXBsZSBu*25jZQ==",  /* not base64 */
		"dGhlIHNhbXBsZSBub25j\xc3\xa9Q==",
		"dGhlIHNhbXBsZQ==",          /* 10 bytes */
	};
	char out[29] = "untouched";
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		int rc = rd_ws_accept_key(bad[i], out);
		if (rc != -1)
			printf("  accepted \"%s\"\n", bad[i]);
		CHECK(rc == -1);
	}
	CHECK(rd_ws_accept_key(NULL, out) == -1);
	CHECK(strcmp(out, "untouched") == 0);
}

static void request_check_answers(void)
{
	static const struct {
		struct rd_ws_request req;
		int status;
	} cases[] = {
		{{"GET", "websocket", "Upgrade", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 101},
		{{"GET", "WebSocket", "keep-alive, Upgrade", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 101},
		{{"GET", "h2c, websocket", "UPGRADE ,keep-alive", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 101},
		{{"POST", "websocket", "Upgrade", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 400},
		{{NULL, "websocket", "Upgrade", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 400},
		{{"GET", NULL, "Upgrade", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 426},
		{{"GET", "websockets", "Upgrade", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 426},
		{{"GET", "websocket", NULL, "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 400},
		{{"GET", "websocket", "keep-alive", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 400},
		{{"GET", "websocket", "upgrades", "13", "dGhlIHNhbXBsZSBub25jZQ=="}, 400},
		{{"GET", "websocket", "Upgrade", NULL, "dGhlIHNhbXBsZSBub25jZQ=="}, 426},
		{{"GET", "websocket", "Upgrade", "8", "dGhlIHNhbXBsZSBub25jZQ=="}, 426},
		{{"GET", "websocket", "Upgrade", "13", NULL}, 400},
		{{"GET", "websocket", "Upgrade", "13", "short=="}, 400},
	};
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		int status = 0;
		const char *why = rd_ws_request_check(&cases[i].req, &status);
		if (status != cases[i].status)
			printf("  case %zu: %d (%s), want %d\n", i, status, why ? why : "ok",
			       cases[i].status);
		CHECK(status == cases[i].status);
		CHECK((why == NULL) == (status == 101));
	}
}

/* ---- RFC 6455 section 5.7 examples ---- */

static void rfc_single_masked_hello(void)
{
	struct buf s = {0};
	struct log lg = {0};
	BYTES(&s, 0x81, 0x85, 0x37, 0xfa, 0x21, 0x3d, 0x7f, 0x9f, 0x4d, 0x51, 0x58);
	CHECK(run(&s, 1024, 0, 0, &lg) == RD_WS_OPEN);
	CHECK(lg.n == 1 && ev_text(&lg, 0, "Hello"));
	CHECK(!lg.bad_nul);
	log_clear(&lg);
	free(s.b);
}

/* The RFC's fragmented example is unmasked, which a server must refuse;
 * its masked variant is one message [5.3]. */
static void rfc_fragmented_hello(void)
{
	struct buf s = {0};
	struct log lg = {0};
	BYTES(&s, 0x01, 0x03, 0x48, 0x65, 0x6c, 0x80, 0x02, 0x6c, 0x6f);
	CHECK(fails_with(&s, RD_WS_PROTOCOL_ERROR, 0));
	s.n = 0;
	text(&s, RD_WS_TEXT, 0, "Hel");
	text(&s, RD_WS_CONT, 1, "lo");
	CHECK(s.b[0] == 0x01 && s.b[1] == 0x83);
	CHECK(run(&s, 1024, 0, 0, &lg) == RD_WS_OPEN);
	CHECK(lg.n == 1 && ev_text(&lg, 0, "Hello"));
	log_clear(&lg);
	free(s.b);
}

/* Unmasked ping "Hello" (0x89 0x05 ...) masked for the reader, and the
 * RFC's masked pong [2.2, 2.8]. */
static void rfc_ping_pong(void)
{
	struct buf s = {0};
	struct log lg = {0};
	unsigned char out[RD_WS_CLOSE_FRAME_MAX];
	text(&s, RD_WS_PING, 1, "Hello");
	BYTES(&s, 0x8a, 0x85, 0x37, 0xfa, 0x21, 0x3d, 0x7f, 0x9f, 0x4d, 0x51, 0x58);
	CHECK(run(&s, 1024, 0, 0, &lg) == RD_WS_OPEN);
	CHECK(lg.n == 2 && ev_is(&lg, 0, RD_WS_EV_PING, "Hello", 5) &&
	      ev_is(&lg, 1, RD_WS_EV_PONG, "Hello", 5));

	/* the server's answers: the RFC's unmasked ping bytes, and its pong */
	static const unsigned char ping[] = {0x89, 0x05, 0x48, 0x65, 0x6c, 0x6c, 0x6f};
	CHECK(rd_ws_frame(out, sizeof(out), RD_WS_PING, 1, "Hello", 5) == 7);
	CHECK(memcmp(out, ping, 7) == 0);
	CHECK(rd_ws_pong_frame(out, lg.ev[0].data, lg.ev[0].len) == 7);
	CHECK(out[0] == 0x8a && out[1] == 0x05 && memcmp(out + 2, "Hello", 5) == 0);
	log_clear(&lg);
	free(s.b);
}

/* 256 bytes with a 16-bit length, 64 KiB with a 64-bit one [1.2.2-1.2.7] */
static void rfc_binary_lengths(void)
{
	static const unsigned char h256[] = {0x82, 0x7e, 0x01, 0x00};
	static const unsigned char h64k[] = {0x82, 0x7f, 0, 0, 0, 0, 0, 0x01, 0x00, 0x00};
	unsigned char h[10];
	struct buf s = {0};
	struct log lg = {0};
	unsigned char *p = malloc(65536);
	for (int i = 0; i < 65536; i++)
		p[i] = (unsigned char)(i * 7 + (i >> 8));

	CHECK(rd_ws_frame_header(h, RD_WS_BINARY, 1, 256) == 4 && memcmp(h, h256, 4) == 0);
	CHECK(rd_ws_frame_header(h, RD_WS_BINARY, 1, 65536) == 10 && memcmp(h, h64k, 10) == 0);
	CHECK(rd_ws_frame_header(h, RD_WS_TEXT, 1, 125) == 2 && h[1] == 125);
	CHECK(rd_ws_frame_header(h, RD_WS_TEXT, 1, 126) == 4 && h[1] == 126);
	CHECK(rd_ws_frame_header(h, RD_WS_TEXT, 0, 65535) == 4 && h[0] == 0x01);
	CHECK(rd_ws_frame_header(h, RD_WS_TEXT, 1, 1ull << 40) == 10 && h[4] == 1);

	frame(&s, RD_WS_BINARY, 1, p, 256);
	CHECK(s.b[0] == 0x82 && s.b[1] == (0x80 | 126) && s.b[2] == 1 && s.b[3] == 0);
	frame(&s, RD_WS_BINARY, 1, p, 65536);
	CHECK(s.b[264] == 0x82 && s.b[265] == (0x80 | 127) && s.b[271] == 1);
	CHECK(run(&s, 65536, 0, 0, &lg) == RD_WS_OPEN);
	CHECK(lg.n == 2 && ev_is(&lg, 0, RD_WS_EV_BINARY, p, 256) &&
	      ev_is(&lg, 1, RD_WS_EV_BINARY, p, 65536));
	log_clear(&lg);
	free(s.b);
	free(p);
}

/* Payload lengths at each boundary of the length forms [1.1.1-1.1.7] */
static void length_boundaries(void)
{
	static const size_t lens[] = {0, 1, 125, 126, 127, 128, 65535, 65536, 65537};
	char *p = malloc(65538);
	memset(p, 'a', 65537);
	for (size_t i = 0; i < sizeof(lens) / sizeof(lens[0]); i++) {
		struct buf s = {0};
		struct log lg = {0};
		frame(&s, RD_WS_TEXT, 1, p, lens[i]);
		CHECK(run(&s, 65537, 0, 0, &lg) == RD_WS_OPEN);
		CHECK(lg.n == 1 && ev_is(&lg, 0, RD_WS_EV_TEXT, p, lens[i]));
		CHECK(!lg.bad_nul);
		log_clear(&lg);
		free(s.b);
	}
	free(p);
}

/* ---- Every split of a stream gives the same events ---- */

static void mixed_stream(struct buf *s, int big)
{
	unsigned char bin[300];
	for (int i = 0; i < 300; i++)
		bin[i] = (unsigned char)(255 - i);
	text(s, RD_WS_TEXT, 1, "Hello");
	text(s, RD_WS_TEXT, 0, "Hel");                  /* fragments with a */
	text(s, RD_WS_PING, 1, "ping in between");      /* ping between [5.6] */
	text(s, RD_WS_CONT, 1, "lo");
	frame(s, RD_WS_BINARY, 1, bin, 200);            /* 16-bit length */
	text(s, RD_WS_TEXT, 1, "");                     /* empty [6.1.1] */
	text(s, RD_WS_TEXT, 0, "");                     /* empty fragments [6.1.3] */
	text(s, RD_WS_CONT, 0, "middle");
	text(s, RD_WS_CONT, 1, "");
	text(s, RD_WS_PONG, 1, "");                     /* unsolicited pong [2.7] */
	text(s, RD_WS_TEXT, 0, "\xce\xba\xe1");         /* κόσμε split inside */
	text(s, RD_WS_CONT, 0, "\xbd\xb9\xcf\x83\xce"); /* code points [6.2.3] */
	text(s, RD_WS_PING, 1, "");
	text(s, RD_WS_CONT, 1, "\xbc\xce\xb5");
	frame(s, RD_WS_BINARY, 0, bin, 10);
	frame(s, RD_WS_CONT, 1, bin + 10, 290);
	if (big) {
		unsigned char *p = malloc(70000);
		for (int i = 0; i < 70000; i++)
			p[i] = (unsigned char)(i % 251);
		frame(s, RD_WS_BINARY, 1, p, 70000); /* 64-bit length */
		memset(p, 'x', 70000);
		frame(s, RD_WS_TEXT, 0, p, 40000);
		text(s, RD_WS_PING, 1, "during a big message");
		frame(s, RD_WS_CONT, 1, p, 30000);
		free(p);
	}
	close_frame(s, 1000, "bye \xc3\xa9");
}

static void stream_events_are_right(void)
{
	struct buf s = {0};
	struct log lg = {0};
	unsigned char bin[300];
	for (int i = 0; i < 300; i++)
		bin[i] = (unsigned char)(255 - i);
	mixed_stream(&s, 0);
	text(&s, RD_WS_TEXT, 1, "after close"); /* ignored [7.1.4] */
	CHECK(run(&s, 1 << 20, 0, 0, &lg) == RD_WS_CLOSED);
	CHECK(lg.n == 11);
	CHECK(ev_text(&lg, 0, "Hello"));
	CHECK(ev_is(&lg, 1, RD_WS_EV_PING, "ping in between", 15));
	CHECK(ev_text(&lg, 2, "Hello"));
	CHECK(ev_is(&lg, 3, RD_WS_EV_BINARY, bin, 200));
	CHECK(ev_text(&lg, 4, ""));
	CHECK(ev_text(&lg, 5, "middle"));
	CHECK(ev_is(&lg, 6, RD_WS_EV_PONG, "", 0));
	CHECK(ev_is(&lg, 7, RD_WS_EV_PING, "", 0));
	CHECK(ev_text(&lg, 8, "\xce\xba\xe1\xbd\xb9\xcf\x83\xce\xbc\xce\xb5"));
	CHECK(ev_is(&lg, 9, RD_WS_EV_BINARY, bin, 300));
	CHECK(ev_is(&lg, 10, RD_WS_EV_CLOSE, "bye \xc3\xa9", 6) && lg.ev[10].code == 1000);
	CHECK(!lg.bad_nul);
	log_clear(&lg);
	free(s.b);
}

/* [5.4, 5.5, 5.7, 5.8, 6.2.3, 6.2.4: the same in chops and 1-octet pieces] */
static void every_split_point(void)
{
	struct buf s = {0};
	struct log ref = {0}, lg = {0};
	int same = 1;
	mixed_stream(&s, 0);
	run(&s, 1 << 20, 0, 0, &ref);
	for (size_t k = 0; k <= s.n && same; k++) {
		struct rd_ws_reader r;
		rd_ws_reader_init(&r, 1 << 20, 0);
		rd_ws_reader_feed(&r, s.b, k, record, &lg);
		enum rd_ws_state st = rd_ws_reader_feed(&r, s.b + k, s.n - k, record, &lg);
		same = st == RD_WS_CLOSED && log_equal(&ref, &lg);
		if (!same)
			printf("  split at %zu differs\n", k);
		rd_ws_reader_release(&r);
		log_clear(&lg);
	}
	CHECK(same);
	/* byte by byte, and random pieces */
	CHECK(run(&s, 1 << 20, 0, 1, &lg) == RD_WS_CLOSED && log_equal(&ref, &lg));
	log_clear(&lg);
	for (int t = 0; t < 200; t++) {
		CHECK(run(&s, 1 << 20, 0, SIZE_MAX, &lg) == RD_WS_CLOSED);
		CHECK(log_equal(&ref, &lg));
		log_clear(&lg);
	}
	log_clear(&ref);
	free(s.b);
}

/* With 64 KiB frames, a big fragmented message and a ping inside it
 * [1.1.8, 1.2.8: 65536 in chops of 997; 2.6: ping chopped] */
static void big_stream_in_pieces(void)
{
	static const size_t chunks[] = {0, 1, 2, 3, 997, 4096, SIZE_MAX};
	struct buf s = {0};
	struct log ref = {0}, lg = {0};
	mixed_stream(&s, 1);
	CHECK(run(&s, 1 << 20, 0, 0, &ref) == RD_WS_CLOSED);
	CHECK(ref.n == 14 && ref.ev[11].type == RD_WS_EV_PING && ref.ev[12].len == 70000);
	for (size_t i = 0; i < sizeof(chunks) / sizeof(chunks[0]); i++) {
		CHECK(run(&s, 1 << 20, 0, chunks[i], &lg) == RD_WS_CLOSED);
		CHECK(log_equal(&ref, &lg));
		log_clear(&lg);
	}
	log_clear(&ref);
	free(s.b);
}

/* ---- Protocol errors and their close codes ---- */

static void unmasked_client_frame(void)
{
	struct buf s = {0};
	BYTES(&s, 0x81, 0x05, 'H', 'e', 'l', 'l', 'o');
	CHECK(fails_with(&s, 1002, 0));
	free(s.b);
}

/* [3.1-3.7] */
static void reserved_bits(void)
{
	struct buf s = {0};
	for (int rsv = 1; rsv <= 7; rsv++) {
		static const int ops[] = {RD_WS_TEXT, RD_WS_TEXT, RD_WS_TEXT, RD_WS_TEXT,
					  RD_WS_BINARY, RD_WS_PING, RD_WS_CLOSE};
		s.n = 0;
		text(&s, RD_WS_TEXT, 1, "good"); /* [3.2]: after a valid frame */
		frame_rsv(&s, ops[rsv - 1], rsv, "");
		text(&s, RD_WS_PING, 1, "never seen");
		CHECK(fails_with(&s, 1002, 1));
	}
	free(s.b);
}

/* [4.1.1-4.1.5: 3-7; 4.2.1-4.2.5: 0xB-0xF], after a text and before a ping */
static void reserved_opcodes(void)
{
	struct buf s = {0};
	static const int ops[] = {3, 4, 5, 6, 7, 0xB, 0xC, 0xD, 0xE, 0xF};
	for (size_t i = 0; i < sizeof(ops) / sizeof(ops[0]); i++) {
		s.n = 0;
		text(&s, RD_WS_TEXT, 1, "good");
		text(&s, ops[i], 1, i & 1 ? "payload" : "");
		text(&s, RD_WS_PING, 1, "");
		CHECK(fails_with(&s, 1002, 1));
	}
	free(s.b);
}

/* [5.1, 5.2; close fragmented too] */
static void fragmented_control(void)
{
	static const int ops[] = {RD_WS_PING, RD_WS_PONG, RD_WS_CLOSE};
	struct buf s = {0};
	for (int i = 0; i < 3; i++) {
		s.n = 0;
		text(&s, ops[i], 0, "frag");
		text(&s, RD_WS_CONT, 1, "ment");
		CHECK(fails_with(&s, 1002, 0));
	}
	free(s.b);
}

/* [2.4 (125 is fine), 2.5; 7.3.5 (123-byte reason is fine), 7.3.6] */
static void control_too_long(void)
{
	char p[127], stars[125];
	struct buf s = {0};
	struct log lg = {0};
	memset(p, '*', sizeof(p));
	memset(stars, '*', sizeof(stars));
	frame(&s, RD_WS_PING, 1, p, 125);
	memcpy(p, "\x03\xe8", 2);
	frame(&s, RD_WS_CLOSE, 1, p, 125);
	CHECK(run(&s, 1024, 0, 1, &lg) == RD_WS_CLOSED);
	CHECK(lg.n == 2 && ev_is(&lg, 0, RD_WS_EV_PING, stars, 125));
	CHECK(ev_is(&lg, 1, RD_WS_EV_CLOSE, stars, 123) && lg.ev[1].code == 1000);
	log_clear(&lg);

	static const int ops[] = {RD_WS_PING, RD_WS_PONG, RD_WS_CLOSE};
	for (int i = 0; i < 3; i++) {
		s.n = 0;
		frame(&s, ops[i], 1, p, 126);
		CHECK(fails_with(&s, 1002, 0));
		/* a 16-bit length is too long for control frames whatever it says */
		s.n = 0;
		BYTES(&s, 0x89, 0xfe, 0x00, 0x05, 1, 2, 3, 4);
		s.b[0] = (unsigned char)(0x80 | ops[i]);
		CHECK(fails_with(&s, 1002, 0));
	}
	free(s.b);
}

/* [5.9-5.14: nothing to continue, FIN set or not; 5.15-5.17] */
static void continuation_without_start(void)
{
	struct buf s = {0};
	text(&s, RD_WS_CONT, 1, "fragment4");
	text(&s, RD_WS_TEXT, 1, "never seen");
	CHECK(fails_with(&s, 1002, 0));
	s.n = 0;
	text(&s, RD_WS_CONT, 0, "fragment1");
	CHECK(fails_with(&s, 1002, 0));
	s.n = 0; /* [5.15]: after a complete fragmented message */
	text(&s, RD_WS_TEXT, 0, "fragment1");
	text(&s, RD_WS_CONT, 1, "fragment2");
	text(&s, RD_WS_CONT, 0, "fragment3");
	CHECK(fails_with(&s, 1002, 1));
	free(s.b);
}

/* [5.18: text then text] */
static void data_frame_inside_fragmented_message(void)
{
	struct buf s = {0};
	text(&s, RD_WS_TEXT, 0, "fragment1");
	text(&s, RD_WS_TEXT, 1, "fragment2");
	CHECK(fails_with(&s, 1002, 0));
	s.n = 0;
	text(&s, RD_WS_BINARY, 0, "fragment1");
	text(&s, RD_WS_PING, 1, "");
	text(&s, RD_WS_TEXT, 0, "fragment2");
	CHECK(fails_with(&s, 1002, 1));
	free(s.b);
}

static void non_minimal_lengths(void)
{
	struct buf s = {0};
	BYTES(&s, 0x81, 0xfe, 0x00, 0x7d, 1, 2, 3, 4); /* 125 in 16 bits */
	CHECK(fails_with(&s, 1002, 0));
	s.n = 0;
	BYTES(&s, 0x82, 0xff, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 1, 2, 3, 4); /* 65535 in 64 */
	CHECK(fails_with(&s, 1002, 0));
	s.n = 0;
	BYTES(&s, 0x82, 0xff, 0, 0, 0, 0, 0, 0, 0, 5, 1, 2, 3, 4); /* 5 in 64 */
	CHECK(fails_with(&s, 1002, 0));
	s.n = 0;
	BYTES(&s, 0x82, 0xff, 0x80, 0, 0, 0, 0, 0, 0, 0, 1, 2, 3, 4); /* top bit */
	CHECK(fails_with(&s, 1002, 0));
	/* the smallest of each form is fine */
	struct log lg = {0};
	unsigned char p[65536] = {0};
	s.n = 0;
	frame(&s, RD_WS_BINARY, 1, p, 126);
	frame(&s, RD_WS_BINARY, 1, p, 65536);
	CHECK(run(&s, 65536, 0, 0, &lg) == RD_WS_OPEN && lg.n == 2);
	log_clear(&lg);
	free(s.b);
}

/* ---- UTF-8 ---- */

/* Markus Kuhn's UTF-8 decoder test, as Autobahn's 6.5-6.23 send it. */
static const struct {
	const char *cases; /* Autobahn cases */
	int valid;
	const char *s;
} utf8_table[] = {
	{"6.5.1", 1, "\xce\xba\xe1\xbd\xb9\xcf\x83\xce\xbc\xce\xb5"},
	{"6.7.1", 1, "\x00"}, /* length 1 through the table below */
	{"6.7.2", 1, "\xc2\x80"},
	{"6.7.3", 1, "\xe0\xa0\x80"},
	{"6.7.4", 1, "\xf0\x90\x80\x80"},
	{"6.8.1", 0, "\xf8\x88\x80\x80\x80"},
	{"6.8.2", 0, "\xfc\x84\x80\x80\x80\x80"},
	{"6.9.1", 1, "\x7f"},
	{"6.9.2", 1, "\xdf\xbf"},
	{"6.9.3", 1, "\xef\xbf\xbf"},
	{"6.9.4", 1, "\xf4\x8f\xbf\xbf"},
	{"6.10.1", 0, "\xf7\xbf\xbf\xbf"},
	{"6.10.2", 0, "\xfb\xbf\xbf\xbf\xbf"},
	{"6.10.3", 0, "\xfd\xbf\xbf\xbf\xbf\xbf"},
	{"6.11.1", 1, "\xed\x9f\xbf"},
	{"6.11.2", 1, "\xee\x80\x80"},
	{"6.11.3", 1, "\xef\xbf\xbd"},
	{"6.11.4", 1, "\xf4\x8f\xbf\xbf"},
	{"6.11.5", 0, "\xf4\x90\x80\x80"}, /* above U+10FFFF */
	{"6.12.1", 0, "\x80"},
	{"6.12.2", 0, "\xbf"},
	{"6.12.3", 0, "\x80\xbf"},
	{"6.13.1", 0, "\xc0 \xc1 \xc2 "},
	{"6.13.2", 0, "\xe0 \xe1 "},
	{"6.13.3", 0, "\xf0 \xf1 "},
	{"6.14.1", 0, "\xc0"},
	{"6.14.2", 0, "\xe0\x80"},
	{"6.14.3", 0, "\xf0\x80\x80"},
	{"6.14.6", 0, "\xdf"},
	{"6.14.7", 0, "\xef\xbf"},
	{"6.14.8", 0, "\xf7\xbf\xbf"},
	{"6.16.1", 0, "\xfe"},
	{"6.16.2", 0, "\xff"},
	{"6.16.3", 0, "\xfe\xfe\xff\xff"},
	{"6.17.1", 0, "\xc0\xaf"},
	{"6.17.2", 0, "\xe0\x80\xaf"},
	{"6.17.3", 0, "\xf0\x80\x80\xaf"},
	{"6.18.1", 0, "\xc1\xbf"},
	{"6.18.2", 0, "\xe0\x9f\xbf"},
	{"6.18.3", 0, "\xf0\x8f\xbf\xbf"},
	{"6.19.1", 0, "\xc0\x80"}, /* overlong NUL */
	{"6.19.2", 0, "\xe0\x80\x80"},
	{"6.19.3", 0, "\xf0\x80\x80\x80"},
	{"6.20.1", 0, "\xed\xa0\x80"}, /* U+D800 */
	{"6.20.4", 0, "\xed\xaf\xbf"},
	{"6.20.5", 0, "\xed\xb0\x80"},
	{"6.20.7", 0, "\xed\xbf\xbf"}, /* U+DFFF */
	{"6.21.1", 0, "\xed\xa0\x80\xed\xb0\x80"},
	{"6.21.8", 0, "\xed\xaf\xbf\xed\xbf\xbf"},
	{"6.22.1", 1, "\xef\xbf\xbe"}, /* non-characters are valid UTF-8 */
	{"6.22.34", 1, "\xf4\x8f\xbf\xbf"},
	{"6.23.1", 1, "\xef\xbf\xbd"},
	{"", 1, "\xf3\xbf\xbf\xbf"},
	{"", 0, "\xf5\x80\x80\x80"},
};

/* [6.5-6.23, each one frame (6.3.1), in 1-octet frames (6.3.2), and as a
 * close reason (7.5.1)] */
static void utf8_table_cases(void)
{
	for (size_t i = 0; i < sizeof(utf8_table) / sizeof(utf8_table[0]); i++) {
		const char *u = utf8_table[i].s;
		size_t n = u[0] ? strlen(u) : 1;
		int ok = 1;
		struct buf s = {0};
		struct log lg = {0};

		/* one frame, then fragments of one byte each */
		for (int frag = 0; frag < 2; frag++) {
			s.n = 0;
			if (!frag)
				frame(&s, RD_WS_TEXT, 1, u, n);
			for (size_t k = 0; frag && k < n; k++)
				frame(&s, k ? RD_WS_CONT : RD_WS_TEXT, k == n - 1, u + k, 1);
			if (utf8_table[i].valid) {
				ok &= run(&s, 1024, 0, 0, &lg) == RD_WS_OPEN;
				ok &= lg.n == 1 && ev_is(&lg, 0, RD_WS_EV_TEXT, u, n);
				log_clear(&lg);
			} else {
				ok &= fails_with(&s, 1007, 0);
			}
		}
		/* binary carries anything */
		s.n = 0;
		frame(&s, RD_WS_BINARY, 1, u, n);
		ok &= run(&s, 1024, 0, 0, &lg) == RD_WS_OPEN && lg.n == 1;
		log_clear(&lg);
		/* the close reason */
		unsigned char p[16] = {0x03, 0xe8};
		memcpy(p + 2, u, n);
		s.n = 0;
		frame(&s, RD_WS_CLOSE, 1, p, n + 2);
		if (utf8_table[i].valid) {
			ok &= run(&s, 1024, 0, 0, &lg) == RD_WS_CLOSED;
			ok &= lg.n == 1 && ev_is(&lg, 0, RD_WS_EV_CLOSE, u, n);
			log_clear(&lg);
		} else {
			ok &= fails_with(&s, 1007, 0);
		}
		if (!ok)
			printf("  utf-8 case %zu (%s) wrong\n", i, utf8_table[i].cases);
		CHECK(ok);
		free(s.b);
	}
}

/* The brief's named cases: a code point split across fragments that is
 * valid, one invalid only at the end, C0 80, ED A0 80, F4 90 80 80. */
static void utf8_across_fragments(void)
{
	struct buf s = {0};
	struct log lg = {0};

	/* U+1F600 split 1 + 3 and 3 + 1, with a ping between [6.2.2-6.2.4] */
	text(&s, RD_WS_TEXT, 0, "a\xf0");
	text(&s, RD_WS_PING, 1, "");
	text(&s, RD_WS_CONT, 1, "\x9f\x98\x80");
	text(&s, RD_WS_TEXT, 0, "\xf0\x9f\x98");
	text(&s, RD_WS_CONT, 1, "\x80z");
	CHECK(run(&s, 1024, 0, 0, &lg) == RD_WS_OPEN);
	CHECK(lg.n == 3 && ev_text(&lg, 1, "a\xf0\x9f\x98\x80") &&
	      ev_text(&lg, 2, "\xf0\x9f\x98\x80z"));
	log_clear(&lg);

	/* truncated at the end of the message, the bytes valid so far [6.14] */
	s.n = 0;
	text(&s, RD_WS_TEXT, 0, "\xce\xba\xe1\xbd\xb9\xcf\x83\xce\xbc");
	text(&s, RD_WS_CONT, 1, "\xce");
	CHECK(fails_with(&s, 1007, 0));
	s.n = 0;
	text(&s, RD_WS_TEXT, 1, "ok\xe2\x82");
	CHECK(fails_with(&s, 1007, 0));
	/* an open sequence that the next fragment does not continue */
	s.n = 0;
	text(&s, RD_WS_TEXT, 0, "\xe2\x82");
	text(&s, RD_WS_CONT, 1, "x");
	CHECK(fails_with(&s, 1007, 0));

	static const char *bad[] = {"\xc0\x80", "\xed\xa0\x80", "\xf4\x90\x80\x80"};
	for (int i = 0; i < 3; i++) {
		s.n = 0;
		text(&s, RD_WS_TEXT, 0, "x");
		frame(&s, RD_WS_CONT, 0, bad[i], 1);
		frame(&s, RD_WS_CONT, 1, bad[i] + 1, strlen(bad[i]) - 1);
		CHECK(fails_with(&s, 1007, 0));
	}
	free(s.b);
}

/* Invalid text fails at the bad byte, not at the end of the message
 * [6.4.1, 6.4.2: in the first fragments; 6.4.3, 6.4.4: inside a frame]. */
static void utf8_fails_fast(void)
{
	struct buf s = {0};
	struct log lg = {0};
	struct rd_ws_reader r;

	/* the second of three fragments breaks the text: the error comes
	 * with that fragment, the third is never needed */
	text(&s, RD_WS_TEXT, 0, "\xce\xba\xe1\xbd\xb9\xcf\x83\xce\xbc\xce\xb5");
	text(&s, RD_WS_CONT, 0, "\xf4\x90\x80\x80");
	rd_ws_reader_init(&r, 1024, 0);
	CHECK(rd_ws_reader_feed(&r, s.b, s.n, record, &lg) == RD_WS_FAILED);
	CHECK(lg.n == 1 && lg.ev[0].code == 1007);
	rd_ws_reader_release(&r);
	log_clear(&lg);

	/* one frame announcing 1000 bytes, cut off right after a bad byte */
	char p[1000];
	memset(p, 'a', sizeof(p));
	memcpy(p + 10, "\xed\xa0\x80", 3);
	s.n = 0;
	frame(&s, RD_WS_TEXT, 1, p, sizeof(p));
	rd_ws_reader_init(&r, 1024, 0);
	CHECK(rd_ws_reader_feed(&r, s.b, 8 + 11, record, &lg) == RD_WS_OPEN); /* ED */
	CHECK(lg.n == 0);
	CHECK(rd_ws_reader_feed(&r, s.b + 19, 1, record, &lg) == RD_WS_FAILED); /* A0 */
	CHECK(lg.n == 1 && lg.ev[0].code == 1007);
	rd_ws_reader_release(&r);
	log_clear(&lg);
	free(s.b);
}

/* ---- Size caps ---- */

static void size_cap_one_frame(void)
{
	char p[101];
	struct buf s = {0};
	struct log lg = {0};
	struct rd_ws_reader r;
	memset(p, 'a', sizeof(p));

	frame(&s, RD_WS_TEXT, 1, p, 100); /* exactly the cap */
	CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_OPEN && lg.n == 1 && lg.ev[0].len == 100);
	log_clear(&lg);

	s.n = 0;
	frame(&s, RD_WS_TEXT, 1, p, 101);
	rd_ws_reader_init(&r, 100, 0);
	/* decided from the header alone, nothing buffered */
	CHECK(rd_ws_reader_feed(&r, s.b, 2, record, &lg) == RD_WS_FAILED);
	CHECK(lg.n == 1 && lg.ev[0].code == 1009 && r.code == 1009 && r.cap == 0);
	rd_ws_reader_release(&r);
	log_clear(&lg);

	/* a 64-bit length far over the cap: no payload is ever sent */
	s.n = 0;
	BYTES(&s, 0x82, 0xff, 0x00, 0x00, 0x01, 0, 0, 0, 0, 0, 1, 2, 3, 4);
	rd_ws_reader_init(&r, 1 << 20, 0);
	CHECK(rd_ws_reader_feed(&r, s.b, s.n, record, &lg) == RD_WS_FAILED);
	CHECK(lg.n == 1 && lg.ev[0].code == 1009 && r.cap == 0);
	rd_ws_reader_release(&r);
	log_clear(&lg);
	free(s.b);
}

static void size_cap_fragments(void)
{
	char p[60];
	struct buf s = {0};
	struct log lg = {0};
	struct rd_ws_reader r;
	memset(p, 'b', sizeof(p));

	/* 50 + 50 fit a cap of 100, with a ping between; 50 + 50 + 1 do not */
	frame(&s, RD_WS_BINARY, 0, p, 50);
	text(&s, RD_WS_PING, 1, "");
	frame(&s, RD_WS_CONT, 1, p, 50);
	CHECK(run(&s, 100, 0, 1, &lg) == RD_WS_OPEN && lg.n == 2 && lg.ev[1].len == 100);
	log_clear(&lg);

	s.n = 0;
	frame(&s, RD_WS_BINARY, 0, p, 50);
	frame(&s, RD_WS_CONT, 0, p, 50);
	size_t at = s.n;
	frame(&s, RD_WS_CONT, 1, p, 1);
	rd_ws_reader_init(&r, 100, 0);
	CHECK(rd_ws_reader_feed(&r, s.b, at + 2, record, &lg) == RD_WS_FAILED);
	CHECK(lg.n == 1 && lg.ev[0].code == 1009);
	rd_ws_reader_release(&r);
	log_clear(&lg);

	/* the count starts again with each message */
	s.n = 0;
	for (int i = 0; i < 5; i++)
		frame(&s, RD_WS_TEXT, 1, p, 60);
	CHECK(run(&s, 60, 0, 7, &lg) == RD_WS_OPEN && lg.n == 5);
	log_clear(&lg);
	free(s.b);
}

static void frame_cap(void)
{
	char p[40];
	struct buf s = {0};
	struct log lg = {0};
	memset(p, 'c', sizeof(p));
	/* 4 frames of 10 make a message of 40 under a frame cap of 10 */
	for (int i = 0; i < 4; i++)
		frame(&s, i ? RD_WS_CONT : RD_WS_TEXT, i == 3, p, 10);
	CHECK(run(&s, 1000, 10, 0, &lg) == RD_WS_OPEN && lg.n == 1 && lg.ev[0].len == 40);
	log_clear(&lg);
	s.n = 0;
	frame(&s, RD_WS_TEXT, 1, p, 11);
	CHECK(run(&s, 1000, 10, 0, &lg) == RD_WS_FAILED && lg.n == 1 && lg.ev[0].code == 1009);
	log_clear(&lg);
	free(s.b);
}

/* ---- Close ---- */

/* [7.3.1: empty; 7.3.3: code only; 7.3.4: code and reason; 7.1.2, 7.1.3:
 * nothing is read after a close] */
static void close_frames(void)
{
	struct buf s = {0};
	struct log lg = {0};
	text(&s, RD_WS_CLOSE, 1, "");
	text(&s, RD_WS_PING, 1, "after close");
	CHECK(run(&s, 100, 0, 1, &lg) == RD_WS_CLOSED);
	CHECK(lg.n == 1 && ev_is(&lg, 0, RD_WS_EV_CLOSE, "", 0) && lg.ev[0].code == 1005);
	log_clear(&lg);

	s.n = 0;
	close_frame(&s, 1000, "");
	close_frame(&s, 1000, "");
	CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_CLOSED);
	CHECK(lg.n == 1 && lg.ev[0].code == 1000 && lg.ev[0].len == 0);
	log_clear(&lg);

	s.n = 0;
	close_frame(&s, 4321, "Gr\xc3\xbc\xc3\x9f" "e \xe2\x82\xac");
	CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_CLOSED && lg.n == 1);
	CHECK(ev_is(&lg, 0, RD_WS_EV_CLOSE, "Gr\xc3\xbc\xc3\x9f" "e \xe2\x82\xac", 11));
	CHECK(lg.ev[0].code == 4321 && !lg.bad_nul);
	log_clear(&lg);

	/* [7.1.5]: a close in the middle of a fragmented message ends it */
	s.n = 0;
	text(&s, RD_WS_TEXT, 0, "fragment1");
	close_frame(&s, 1001, "");
	text(&s, RD_WS_CONT, 1, "fragment2");
	CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_CLOSED && lg.n == 1 && lg.ev[0].code == 1001);
	log_clear(&lg);
	free(s.b);
}

/* [7.3.2] */
static void close_one_byte(void)
{
	struct buf s = {0};
	text(&s, RD_WS_CLOSE, 1, "\x03");
	CHECK(fails_with(&s, 1002, 0));
	s.n = 0; /* would read as 3840, a valid code, with a zero after it */
	text(&s, RD_WS_CLOSE, 1, "\x0f");
	CHECK(fails_with(&s, 1002, 0));
	free(s.b);
}

/* [7.7.1-7.7.13 valid, 7.9.1-7.9.9 invalid, 7.13.1-7.13.2 above 4999] */
static void close_codes(void)
{
	static const unsigned valid[] = {1000, 1001, 1002, 1003, 1007, 1008, 1009, 1010,
					 1011, 1012, 1013, 1014, 3000, 3999, 4000, 4999};
	static const unsigned invalid[] = {0,    1,    999,  1004, 1005, 1006, 1015, 1016,
					   1100, 2000, 2999, 5000, 65535};
	struct buf s = {0};
	struct log lg = {0};
	for (size_t i = 0; i < sizeof(valid) / sizeof(valid[0]); i++) {
		s.n = 0;
		close_frame(&s, valid[i], "r");
		CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_CLOSED);
		CHECK(lg.n == 1 && lg.ev[0].code == valid[i] && ev_is(&lg, 0, RD_WS_EV_CLOSE, "r", 1));
		CHECK(rd_ws_close_code_valid(valid[i]));
		log_clear(&lg);
	}
	for (size_t i = 0; i < sizeof(invalid) / sizeof(invalid[0]); i++) {
		s.n = 0;
		close_frame(&s, invalid[i], "");
		if (!fails_with(&s, 1002, 0))
			printf("  close code %u accepted\n", invalid[i]);
		CHECK(!rd_ws_close_code_valid(invalid[i]));
	}
	free(s.b);
}

/* ---- Allocation failure, stopping, the builders ---- */

static void allocation_failure(void)
{
	char p[1000];
	struct buf s = {0};
	struct log lg = {0};
	struct rd_ws_reader r;
	memset(p, 'd', sizeof(p));

	text(&s, RD_WS_TEXT, 1, "Hello");
	rd_mem_fail_after(0);
	CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_FAILED);
	rd_mem_fail_after(-1);
	CHECK(lg.n == 1 && lg.ev[0].code == 1011);
	log_clear(&lg);

	/* the second growth of the buffer fails, in the middle of a frame */
	s.n = 0;
	frame(&s, RD_WS_BINARY, 1, p, sizeof(p));
	rd_ws_reader_init(&r, 4096, 0);
	rd_mem_fail_after(1);
	CHECK(rd_ws_reader_feed(&r, s.b, 100, record, &lg) == RD_WS_OPEN);
	CHECK(rd_ws_reader_feed(&r, s.b + 100, s.n - 100, record, &lg) == RD_WS_FAILED);
	rd_mem_fail_after(-1);
	CHECK(lg.n == 1 && lg.ev[0].code == 1011 && r.code == 1011);
	rd_ws_reader_release(&r); /* frees what was allocated: asan checks */
	log_clear(&lg);

	/* a control frame needs no allocation */
	s.n = 0;
	text(&s, RD_WS_PING, 1, "still");
	rd_mem_fail_after(0);
	CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_OPEN && lg.n == 1);
	rd_mem_fail_after(-1);
	log_clear(&lg);
	free(s.b);
}

/* The buffer grows geometrically: 1 MiB in 1 KiB pieces takes about
 * log2(1 MiB / 256) allocations, so 20 are plenty. */
static void buffer_growth_is_amortised(void)
{
	size_t n = 1 << 20;
	unsigned char *p = calloc(n, 1);
	struct buf s = {0};
	struct log lg = {0};
	frame(&s, RD_WS_BINARY, 1, p, n);
	rd_mem_fail_after(20);
	CHECK(run(&s, n, 0, 1024, &lg) == RD_WS_OPEN);
	rd_mem_fail_after(-1);
	CHECK(lg.n == 1 && lg.ev[0].type == RD_WS_EV_BINARY && lg.ev[0].len == n);
	log_clear(&lg);
	free(s.b);
	free(p);
}

static void callback_stops(void)
{
	struct buf s = {0};
	struct log lg = {0};
	struct rd_ws_reader r;
	text(&s, RD_WS_TEXT, 1, "one");
	text(&s, RD_WS_TEXT, 1, "two");
	text(&s, RD_WS_TEXT, 1, "three");
	lg.stop_at = 2;
	rd_ws_reader_init(&r, 100, 0);
	CHECK(rd_ws_reader_feed(&r, s.b, s.n, record, &lg) == RD_WS_STOPPED);
	CHECK(rd_ws_reader_feed(&r, s.b, s.n, record, &lg) == RD_WS_STOPPED);
	CHECK(lg.n == 2 && ev_text(&lg, 1, "two"));
	rd_ws_reader_release(&r);
	log_clear(&lg);
	free(s.b);
}

static void close_frame_builder(void)
{
	unsigned char out[RD_WS_CLOSE_FRAME_MAX];
	char reason[200];

	CHECK(rd_ws_close_frame(out, 0, "ignored") == 2 && out[0] == 0x88 && out[1] == 0);
	CHECK(rd_ws_close_frame(out, 1000, NULL) == 4);
	CHECK(out[0] == 0x88 && out[1] == 2 && out[2] == 0x03 && out[3] == 0xe8);
	CHECK(rd_ws_close_frame(out, 1002, "bad frame") == 13 && out[1] == 11);
	CHECK(memcmp(out + 4, "bad frame", 9) == 0);

	/* 123 reason bytes fit; a 2-byte character across the limit is cut
	 * whole; so is a 4-byte one */
	memset(reason, 'a', sizeof(reason));
	reason[123] = '\0';
	CHECK(rd_ws_close_frame(out, 1000, reason) == 127 && out[1] == 125);
	memcpy(reason + 122, "\xc3\xa9", 3);
	CHECK(rd_ws_close_frame(out, 1000, reason) == 126 && out[1] == 124);
	memcpy(reason + 120, "\xf0\x9f\x98\x80", 5);
	CHECK(rd_ws_close_frame(out, 1000, reason) == 124 && out[123] == 'a');
	reason[150] = '\0';
	memset(reason, 'a', 150);
	CHECK(rd_ws_close_frame(out, 1011, reason) == 127);

	/* what the builder makes, the reader accepts (masked for it) */
	unsigned char mask[4] = {1, 2, 3, 4}, f[200];
	struct buf s = {0};
	struct log lg = {0};
	memcpy(reason + 120, "\xf0\x9f\x98\x80", 5);
	size_t n = rd_ws_close_frame(out, 3001, reason);
	size_t m = rd_ws_client_frame(f, sizeof(f), RD_WS_CLOSE, 1, mask, out + 2, n - 2);
	put(&s, f, m);
	CHECK(run(&s, 100, 0, 0, &lg) == RD_WS_CLOSED && lg.n == 1 && lg.ev[0].code == 3001);
	CHECK(lg.ev[0].len == 120);
	log_clear(&lg);
	free(s.b);
}

static void frame_builders(void)
{
	unsigned char out[300], zeros[126] = {0}, mask[4] = {0x37, 0xfa, 0x21, 0x3d};
	static const unsigned char hello[] = {0x81, 0x05, 0x48, 0x65, 0x6c, 0x6c, 0x6f};
	static const unsigned char masked[] = {0x81, 0x85, 0x37, 0xfa, 0x21, 0x3d,
					       0x7f, 0x9f, 0x4d, 0x51, 0x58};
	CHECK(rd_ws_frame(out, sizeof(out), RD_WS_TEXT, 1, "Hello", 5) == 7);
	CHECK(memcmp(out, hello, 7) == 0);
	CHECK(rd_ws_frame(out, 6, RD_WS_TEXT, 1, "Hello", 5) == 0);
	CHECK(rd_ws_frame(out, 130, RD_WS_BINARY, 1, zeros, 126) == 130 && out[1] == 126);
	CHECK(rd_ws_frame(out, 129, RD_WS_BINARY, 1, zeros, 126) == 0);
	CHECK(rd_ws_frame(out, 2, RD_WS_TEXT, 0, NULL, 0) == 2 && out[0] == 0x01);
	CHECK(rd_ws_client_frame(out, sizeof(out), RD_WS_TEXT, 1, mask, "Hello", 5) == 11);
	CHECK(memcmp(out, masked, 11) == 0);
	CHECK(rd_ws_client_frame(out, 10, RD_WS_TEXT, 1, mask, "Hello", 5) == 0);
	CHECK(rd_ws_pong_frame(out, "", 0) == 2 && out[0] == 0x8a && out[1] == 0);
	CHECK(rd_ws_pong_frame(out, zeros, 126) == 0);
}

int main(void)
{
	RUN(accept_key_rfc_example);
	RUN(accept_key_rejects_bad_keys);
	RUN(request_check_answers);
	RUN(rfc_single_masked_hello);
	RUN(rfc_fragmented_hello);
	RUN(rfc_ping_pong);
	RUN(rfc_binary_lengths);
	RUN(length_boundaries);
	RUN(stream_events_are_right);
	RUN(every_split_point);
	RUN(big_stream_in_pieces);
	RUN(unmasked_client_frame);
	RUN(reserved_bits);
	RUN(reserved_opcodes);
	RUN(fragmented_control);
	RUN(control_too_long);
	RUN(continuation_without_start);
	RUN(data_frame_inside_fragmented_message);
	RUN(non_minimal_lengths);
	RUN(utf8_table_cases);
	RUN(utf8_across_fragments);
	RUN(utf8_fails_fast);
	RUN(size_cap_one_frame);
	RUN(size_cap_fragments);
	RUN(frame_cap);
	RUN(close_frames);
	RUN(close_one_byte);
	RUN(close_codes);
	RUN(allocation_failure);
	RUN(buffer_growth_is_amortised);
	RUN(callback_stops);
	RUN(close_frame_builder);
	RUN(frame_builders);
	TEST_MAIN_END();
}
