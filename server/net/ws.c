/* RFC 6455 framing: handshake checks, the incremental client-frame reader and
 * the server-frame builders. net/ — pure functions of bytes; see ws.h. */
#include "ws.h"

#include <assert.h>
#include <string.h>

#include <nettle/base64.h>
#include <nettle/sha1.h>

#include "core/mem.h"

/* A buffer bigger than this is freed after its message, so an idle
 * connection does not pin the largest message it ever sent. */
#define KEEP_BUFFER (64 * 1024)

/* ---- Opening handshake ---- */

static int is_base64(int c)
{
	return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
	       c == '+' || c == '/';
}

/* 16 bytes in base64 are 22 alphabet characters and "==". */
static int key_valid(const char *key)
{
	if (!key || strlen(key) != 24 || key[22] != '=' || key[23] != '=')
		return 0;
	for (int i = 0; i < 22; i++)
		if (!is_base64((unsigned char)key[i]))
			return 0;
	return 1;
}

int rd_ws_accept_key(const char *client_key, char out[29])
{
	static const char guid[] = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";
	struct sha1_ctx sha;
	uint8_t digest[SHA1_DIGEST_SIZE];

	if (!key_valid(client_key))
		return -1;
	sha1_init(&sha);
	sha1_update(&sha, 24, (const uint8_t *)client_key);
	sha1_update(&sha, sizeof(guid) - 1, (const uint8_t *)guid);
	sha1_digest(&sha, sizeof(digest), digest);
	_Static_assert(BASE64_ENCODE_RAW_LENGTH(SHA1_DIGEST_SIZE) == 28, "accept key length");
	base64_encode_raw(out, sizeof(digest), digest);
	out[28] = '\0';
	return 0;
}

static int lower(int c) { return c >= 'A' && c <= 'Z' ? c + 32 : c; }

/* Whether a comma-separated header value holds token (ASCII case-insensitive,
 * optional whitespace around each element). */
static int has_token(const char *list, const char *token)
{
	size_t n = strlen(token);
	const char *p = list;

	if (!list)
		return 0;
	while (*p) {
		while (*p == ' ' || *p == '\t' || *p == ',')
			p++;
		const char *s = p, *e;
		while (*p && *p != ',')
			p++;
		e = p;
		while (e > s && (e[-1] == ' ' || e[-1] == '\t'))
			e--;
		if ((size_t)(e - s) == n) {
			size_t i = 0;
			while (i < n && lower((unsigned char)s[i]) == lower((unsigned char)token[i]))
				i++;
			if (i == n)
				return 1;
		}
	}
	return 0;
}

static const char *refuse(int *status, int code, const char *why)
{
	*status = code;
	return why;
}

const char *rd_ws_request_check(const struct rd_ws_request *req, int *status)
{
	if (!req->method || strcmp(req->method, "GET") != 0)
		return refuse(status, 400, "websocket handshake must be a GET");
	if (!has_token(req->upgrade, "websocket"))
		return refuse(status, 426, "upgrade header must be websocket");
	if (!has_token(req->connection, "upgrade"))
		return refuse(status, 400, "connection header must contain upgrade");
	if (!req->version || strcmp(req->version, "13") != 0)
		return refuse(status, 426, "sec-websocket-version must be 13");
	if (!key_valid(req->key))
		return refuse(status, 400, "sec-websocket-key must be 16 bytes in base64");
	return refuse(status, 101, NULL);
}

int rd_ws_close_code_valid(unsigned code)
{
	return (code >= 1000 && code <= 1003) || (code >= 1007 && code <= 1014) ||
	       (code >= 3000 && code <= 4999);
}

/* ---- UTF-8 ---- */

/* Checks the next n bytes of a UTF-8 stream whose state is u (RFC 3629:
 * no overlongs, no surrogates, nothing above U+10FFFF). Returns 0 at the
 * first byte that cannot be part of a valid sequence; a sequence left open
 * at the end shows as u->need > 0. */
static int utf8_check(struct rd_ws__utf8 *u, const unsigned char *s, size_t n)
{
	unsigned need = u->need, lo = u->lo, hi = u->hi;
	size_t i = 0;

	while (i < n) {
		unsigned c = s[i];
		if (need) {
			if (c < lo || c > hi)
				return 0;
			need--;
			lo = 0x80, hi = 0xBF;
			i++;
			continue;
		}
		if (c < 0x80) {
			/* ASCII runs, 8 bytes at a time */
			uint64_t w;
			while (i + 8 <= n && (memcpy(&w, s + i, 8), !(w & 0x8080808080808080ull)))
				i += 8;
			while (i < n && s[i] < 0x80)
				i++;
			continue;
		}
		lo = 0x80, hi = 0xBF;
		if (c < 0xC2) /* a continuation byte, or C0/C1 (overlong) */
			return 0;
		else if (c < 0xE0)
			need = 1;
		else if (c < 0xF0) {
			need = 2;
			if (c == 0xE0) lo = 0xA0; /* overlong */
			if (c == 0xED) hi = 0x9F; /* surrogates */
		} else if (c < 0xF5) {
			need = 3;
			if (c == 0xF0) lo = 0x90; /* overlong */
			if (c == 0xF4) hi = 0x8F; /* above U+10FFFF */
		} else
			return 0;
		i++;
	}
	u->need = (uint8_t)need, u->lo = (uint8_t)lo, u->hi = (uint8_t)hi;
	return 1;
}

/* ---- Reader ---- */

void rd_ws_reader_init(struct rd_ws_reader *r, size_t max_message, size_t max_frame)
{
	memset(r, 0, sizeof(*r));
	/* + 1 for the NUL must not overflow */
	r->max_message = max_message < SIZE_MAX ? max_message : SIZE_MAX - 1;
	r->max_frame = max_frame;
	r->hdr_need = 2;
	r->state = RD_WS_OPEN;
}

void rd_ws_reader_release(struct rd_ws_reader *r)
{
	rd_free(r->buf);
	r->buf = NULL;
	r->cap = r->len = 0;
}

static void emit(struct rd_ws_reader *r, rd_ws_event_fn cb, void *ctx, enum rd_ws_event_type type,
		 const unsigned char *data, size_t len, unsigned code)
{
	struct rd_ws_event ev = {type, data, len, code};
	if (cb(ctx, &ev) && r->state == RD_WS_OPEN)
		r->state = RD_WS_STOPPED;
}

/* Every failure ends here: one error event, then the reader is done. */
static void fail(struct rd_ws_reader *r, rd_ws_event_fn cb, void *ctx, unsigned code,
		 const char *why)
{
	r->state = RD_WS_FAILED;
	r->code = code;
	r->error = why;
	emit(r, cb, ctx, RD_WS_EV_ERROR, (const unsigned char *)why, strlen(why), code);
}

/* Room for n more message bytes and the NUL; the caller has checked that
 * len + n <= max_message. Grows geometrically as bytes arrive, never to
 * a length only announced by a header. */
static int reserve(struct rd_ws_reader *r, size_t n)
{
	size_t need = r->len + n + 1, limit = r->max_message + 1, cap;
	unsigned char *p;

	if (need <= r->cap)
		return 0;
	cap = r->cap < 256 ? 256 : r->cap;
	while (cap < need)
		cap = cap > limit / 2 ? limit : cap * 2;
	if (cap > limit)
		cap = limit;
	p = rd_realloc(r->buf, cap);
	if (!p)
		return -1;
	r->buf = p;
	r->cap = cap;
	return 0;
}

static void unmask(unsigned char *dst, const unsigned char *src, size_t n, const unsigned char m[4],
		   unsigned *pos)
{
	unsigned k = *pos;
	for (size_t i = 0; i < n; i++)
		dst[i] = src[i] ^ m[(k + i) & 3];
	*pos = (unsigned)((k + n) & 3);
}

static int is_control(int opcode) { return opcode & 0x8; }

/* Checks one header byte as soon as it arrives (hdr_len bytes so far), so
 * errors show before the rest of the frame. */
static void header_byte(struct rd_ws_reader *r, rd_ws_event_fn cb, void *ctx)
{
	const unsigned char *h = r->hdr;
	unsigned len7 = h[1] & 0x7f;

	switch (r->hdr_len) {
	case 1:
		r->fin = h[0] >> 7;
		r->opcode = h[0] & 0x0f;
		if (h[0] & 0x70)
			return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "reserved bits set");
		switch (r->opcode) {
		case RD_WS_CONT:
			if (!r->msg_opcode)
				return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR,
					    "continuation without a message");
			break;
		case RD_WS_TEXT:
		case RD_WS_BINARY:
			if (r->msg_opcode)
				return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR,
					    "data frame inside a fragmented message");
			break;
		case RD_WS_CLOSE:
		case RD_WS_PING:
		case RD_WS_PONG:
			if (!r->fin)
				return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR,
					    "fragmented control frame");
			break;
		default:
			return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "unknown opcode");
		}
		return;
	case 2:
		if (!(h[1] & 0x80))
			return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "unmasked client frame");
		if (is_control(r->opcode) && len7 > RD_WS_CONTROL_MAX)
			return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "control frame too long");
		r->hdr_need = 2 + (len7 == 126 ? 2 : len7 == 127 ? 8 : 0) + 4;
		if (len7 >= 126)
			return;
		r->left = len7;
		break;
	case 4:
		if (len7 != 126)
			return;
		r->left = (uint64_t)h[2] << 8 | h[3];
		if (r->left < 126)
			return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "length not minimally encoded");
		break;
	case 10:
		if (len7 != 127)
			return;
		r->left = 0;
		for (int i = 2; i < 10; i++)
			r->left = r->left << 8 | h[i];
		if (r->left >> 63)
			return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "length has the top bit set");
		if (r->left <= 0xffff)
			return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "length not minimally encoded");
		break;
	default:
		if (r->hdr_len == r->hdr_need)
			goto start;
		return;
	}

	/* The length is known: decide the size caps before any payload */
	if (!is_control(r->opcode)) {
		if (r->max_frame && r->left > r->max_frame)
			return fail(r, cb, ctx, RD_WS_TOO_BIG, "frame too big");
		if (r->left > r->max_message - r->len)
			return fail(r, cb, ctx, RD_WS_TOO_BIG, "message too big");
	}
	return;

start:
	memcpy(r->mask, h + r->hdr_need - 4, 4);
	r->mask_pos = 0;
	if (is_control(r->opcode)) {
		r->ctl_len = 0;
	} else if (r->opcode != RD_WS_CONT) {
		/* a text message only ends with no sequence open */
		assert(r->utf8.need == 0);
		r->msg_opcode = r->opcode;
		r->len = 0;
	}
}

/* Unmasks n payload bytes into the message or the control buffer. */
static void payload(struct rd_ws_reader *r, const unsigned char *src, size_t n, rd_ws_event_fn cb,
		    void *ctx)
{
	unsigned char *dst;

	if (is_control(r->opcode)) {
		unmask(r->ctl + r->ctl_len, src, n, r->mask, &r->mask_pos);
		r->ctl_len += n;
		return;
	}
	if (reserve(r, n) != 0)
		return fail(r, cb, ctx, RD_WS_INTERNAL_ERROR, "out of memory");
	dst = r->buf + r->len;
	unmask(dst, src, n, r->mask, &r->mask_pos);
	r->len += n;
	/* fail fast: at the first bad byte, not at the end of the message */
	if (r->msg_opcode == RD_WS_TEXT && !utf8_check(&r->utf8, dst, n))
		return fail(r, cb, ctx, RD_WS_INVALID_DATA, "invalid utf-8 in text message");
}

static void control_end(struct rd_ws_reader *r, rd_ws_event_fn cb, void *ctx)
{
	struct rd_ws__utf8 u = {0, 0, 0};
	unsigned code;

	r->ctl[r->ctl_len] = '\0';
	if (r->opcode == RD_WS_PING)
		return emit(r, cb, ctx, RD_WS_EV_PING, r->ctl, r->ctl_len, 0);
	if (r->opcode == RD_WS_PONG)
		return emit(r, cb, ctx, RD_WS_EV_PONG, r->ctl, r->ctl_len, 0);

	/* Close: nothing, or a code and a UTF-8 reason (section 5.5.1) */
	if (r->ctl_len == 0) {
		r->state = RD_WS_CLOSED;
		return emit(r, cb, ctx, RD_WS_EV_CLOSE, r->ctl, 0, RD_WS_NO_STATUS);
	}
	if (r->ctl_len == 1)
		return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "1-byte close payload");
	code = (unsigned)r->ctl[0] << 8 | r->ctl[1];
	if (!rd_ws_close_code_valid(code))
		return fail(r, cb, ctx, RD_WS_PROTOCOL_ERROR, "invalid close code");
	if (!utf8_check(&u, r->ctl + 2, r->ctl_len - 2) || u.need)
		return fail(r, cb, ctx, RD_WS_INVALID_DATA, "invalid utf-8 in close reason");
	r->state = RD_WS_CLOSED;
	emit(r, cb, ctx, RD_WS_EV_CLOSE, r->ctl + 2, r->ctl_len - 2, code);
}

static void frame_end(struct rd_ws_reader *r, rd_ws_event_fn cb, void *ctx)
{
	r->hdr_len = 0;
	r->hdr_need = 2;
	if (is_control(r->opcode))
		return control_end(r, cb, ctx);
	if (!r->fin)
		return;
	if (r->msg_opcode == RD_WS_TEXT && r->utf8.need)
		return fail(r, cb, ctx, RD_WS_INVALID_DATA, "truncated utf-8 in text message");

	/* A complete message */
	enum rd_ws_event_type type = r->msg_opcode == RD_WS_TEXT ? RD_WS_EV_TEXT : RD_WS_EV_BINARY;
	const unsigned char *data = (const unsigned char *)"";
	if (r->buf) {
		r->buf[r->len] = '\0';
		data = r->buf;
	}
	r->msg_opcode = 0;
	emit(r, cb, ctx, type, data, r->len, 0);
	r->len = 0;
	if (r->cap > KEEP_BUFFER)
		rd_ws_reader_release(r);
}

enum rd_ws_state rd_ws_reader_feed(struct rd_ws_reader *r, const void *buf, size_t len,
				   rd_ws_event_fn cb, void *ctx)
{
	const unsigned char *p = buf, *end;

	if (len == 0)
		return r->state;
	end = p + len;
	while (r->state == RD_WS_OPEN && p < end) {
		if (r->hdr_len < r->hdr_need) {
			/* Header: one byte at a time, at most 14 */
			r->hdr[r->hdr_len++] = *p++;
			header_byte(r, cb, ctx);
			if (r->state == RD_WS_OPEN && r->hdr_len == r->hdr_need && r->left == 0)
				frame_end(r, cb, ctx);
			continue;
		}
		/* Payload */
		size_t n = (uint64_t)(end - p) < r->left ? (size_t)(end - p) : (size_t)r->left;
		payload(r, p, n, cb, ctx);
		p += n;
		r->left -= n;
		if (r->state == RD_WS_OPEN && r->left == 0)
			frame_end(r, cb, ctx);
	}
	return r->state;
}

/* ---- Frame builders ---- */

static size_t header(unsigned char *out, int opcode, int fin, int masked, uint64_t n)
{
	unsigned char m = masked ? 0x80 : 0;

	out[0] = (unsigned char)((fin ? 0x80 : 0) | (opcode & 0x0f));
	if (n < 126) {
		out[1] = m | (unsigned char)n;
		return 2;
	}
	if (n <= 0xffff) {
		out[1] = m | 126;
		out[2] = (unsigned char)(n >> 8);
		out[3] = (unsigned char)n;
		return 4;
	}
	out[1] = m | 127;
	for (int i = 0; i < 8; i++)
		out[2 + i] = (unsigned char)(n >> (56 - 8 * i));
	return 10;
}

size_t rd_ws_frame_header(unsigned char out[RD_WS_HEADER_MAX], int opcode, int fin,
			  uint64_t payload_len)
{
	return header(out, opcode, fin, 0, payload_len);
}

size_t rd_ws_frame(unsigned char *out, size_t out_size, int opcode, int fin, const void *payload,
		   size_t len)
{
	size_t h = len < 126 ? 2 : len <= 0xffff ? 4 : 10;

	if (len > out_size || out_size - len < h)
		return 0;
	header(out, opcode, fin, 0, len);
	if (len)
		memcpy(out + h, payload, len);
	return h + len;
}

size_t rd_ws_close_frame(unsigned char out[RD_WS_CLOSE_FRAME_MAX], unsigned code,
			 const char *reason)
{
	size_t n = 0;

	if (code) {
		n = reason ? strlen(reason) : 0;
		if (n > RD_WS_CONTROL_MAX - 2) {
			/* cut before a continuation byte, i.e. on a code point */
			n = RD_WS_CONTROL_MAX - 2;
			while (n > 0 && ((unsigned char)reason[n] & 0xC0) == 0x80)
				n--;
		}
		out[2] = (unsigned char)(code >> 8);
		out[3] = (unsigned char)code;
		if (n)
			memcpy(out + 4, reason, n);
		n += 2;
	}
	header(out, RD_WS_CLOSE, 1, 0, n);
	return 2 + n;
}

size_t rd_ws_pong_frame(unsigned char out[RD_WS_CLOSE_FRAME_MAX], const void *payload,
			size_t len)
{
	if (len > RD_WS_CONTROL_MAX)
		return 0;
	return rd_ws_frame(out, RD_WS_CLOSE_FRAME_MAX, RD_WS_PONG, 1, payload, len);
}

size_t rd_ws_client_frame(unsigned char *out, size_t out_size, int opcode, int fin,
			  const unsigned char mask[4], const void *payload, size_t len)
{
	size_t h = (len < 126 ? 2 : len <= 0xffff ? 4 : 10) + 4;
	unsigned pos = 0;

	if (len > out_size || out_size - len < h)
		return 0;
	header(out, opcode, fin, 1, len);
	memcpy(out + h - 4, mask, 4);
	unmask(out + h, payload, len, mask, &pos);
	return h + len;
}
