/* RFC 6455 WebSocket without a transport: the opening-handshake checks, an
 * incremental reader of client frames (bytes in, events out) and builders of
 * server frames (frames out as bytes). net/ — the I/O thread owns the socket
 * and drives this; nothing here blocks, reads a socket or takes a lock. */
#ifndef RD_NET_WS_H
#define RD_NET_WS_H

#include <stddef.h>
#include <stdint.h>

/* Opcodes (RFC 6455 section 5.2) */
enum {
	RD_WS_CONT = 0x0,
	RD_WS_TEXT = 0x1,
	RD_WS_BINARY = 0x2,
	RD_WS_CLOSE = 0x8,
	RD_WS_PING = 0x9,
	RD_WS_PONG = 0xA
};

/* Close codes this layer sends or reports (section 7.4.1) */
enum {
	RD_WS_NORMAL = 1000,
	RD_WS_PROTOCOL_ERROR = 1002,
	RD_WS_NO_STATUS = 1005,    /* reported for a close without a code; never sent */
	RD_WS_INVALID_DATA = 1007, /* text or close reason that is not UTF-8 */
	RD_WS_TOO_BIG = 1009,
	RD_WS_INTERNAL_ERROR = 1011
};

#define RD_WS_CONTROL_MAX 125   /* payload bytes of a ping, pong or close */
#define RD_WS_HEADER_MAX 10     /* a server frame header (unmasked) */
#define RD_WS_CLOSE_FRAME_MAX (2 + RD_WS_CONTROL_MAX) /* a server control frame */

/* ---- Opening handshake (section 4.2) ---- */

/* Sec-WebSocket-Accept for a Sec-WebSocket-Key: base64(SHA-1(key + GUID)),
 * 28 characters and a NUL in out. Returns 0, or -1 (out untouched) when the
 * key is not 24 base64 characters that decode to 16 bytes. */
int rd_ws_accept_key(const char *client_key, char out[29]);

/* The request header values that matter; NULL where a header is absent. */
struct rd_ws_request {
	const char *method;     /* "GET" */
	const char *upgrade;    /* Upgrade */
	const char *connection; /* Connection */
	const char *version;    /* Sec-WebSocket-Version */
	const char *key;        /* Sec-WebSocket-Key */
};

/* Checks an upgrade request. Returns NULL and sets *status to 101 when it
 * may be accepted (answer with rd_ws_accept_key of req->key); otherwise a
 * static lowercase reason and *status 400 (malformed: method, Connection
 * without the token "upgrade", key) or 426 (Upgrade lacks the token
 * "websocket", or Sec-WebSocket-Version is not 13), which must be answered
 * with the headers "Upgrade: websocket" and "Sec-WebSocket-Version: 13".
 * Tokens are matched case-insensitively in comma-separated lists. */
const char *rd_ws_request_check(const struct rd_ws_request *req, int *status);

/* 1 for a code a peer may send in a close frame: 1000-1003, 1007-1014
 * (1012-1014 are IANA-registered after RFC 6455) and 3000-4999. */
int rd_ws_close_code_valid(unsigned code);

/* ---- Reader of client frames (sections 5 and 8) ---- */

enum rd_ws_event_type {
	RD_WS_EV_TEXT,   /* a complete text message, valid UTF-8 */
	RD_WS_EV_BINARY, /* a complete binary message */
	RD_WS_EV_PING,   /* answer with rd_ws_pong_frame(data, len) */
	RD_WS_EV_PONG,
	RD_WS_EV_CLOSE,  /* the peer closes: echo rd_ws_close_frame(code, NULL)
	                    (code 0 for 1005), then close TCP */
	RD_WS_EV_ERROR   /* send rd_ws_close_frame(code, data), then close TCP */
};

/* What the callback gets. data is borrowed: valid only until the callback
 * returns (copy what you keep). It is always NUL-terminated, so a text
 * message or a reason can be used as a C string (text may hold U+0000). */
struct rd_ws_event {
	enum rd_ws_event_type type;
	/* TEXT/BINARY: the message; PING/PONG: the payload; CLOSE: the peer's
	 * reason (UTF-8, may be empty); ERROR: our reason (lowercase ASCII) */
	const unsigned char *data;
	size_t len;    /* bytes at data, not counting the NUL */
	unsigned code; /* CLOSE: the peer's code, 1005 when it sent none;
	                  ERROR: the code to close with; else 0 */
};

/* Returns 0 to go on, nonzero to stop the reader (RD_WS_STOPPED). */
typedef int (*rd_ws_event_fn)(void *ctx, const struct rd_ws_event *ev);

enum rd_ws_state {
	RD_WS_OPEN,    /* every byte consumed; waiting for more */
	RD_WS_CLOSED,  /* a close frame was delivered; later bytes are ignored */
	RD_WS_FAILED,  /* an error event was delivered (code, error below) */
	RD_WS_STOPPED  /* the callback asked to stop */
};

/* One per connection; not thread-safe. Fields are private to ws.c except
 * state, code and error, which may be read. */
struct rd_ws_reader {
	size_t max_message, max_frame;
	enum rd_ws_state state;
	unsigned code;     /* FAILED: the close code to send */
	const char *error; /* FAILED: the reason, static */

	/* the frame being read */
	unsigned char hdr[14];
	unsigned hdr_len, hdr_need;
	int opcode, fin;
	uint64_t left;     /* payload bytes still to come */
	unsigned char mask[4];
	unsigned mask_pos;

	/* the data message being assembled (msg_opcode 0: none) */
	int msg_opcode;
	unsigned char *buf;
	size_t len, cap;
	struct rd_ws__utf8 {
		uint8_t need, lo, hi; /* continuation bytes due, next byte's range */
	} utf8;

	/* the control frame being read; +1 for the NUL */
	unsigned char ctl[RD_WS_CONTROL_MAX + 1];
	size_t ctl_len;
};

/* max_message caps a data message after reassembly (bytes); max_frame caps
 * one frame's payload, 0 for no cap beyond max_message. Both give 1009,
 * decided from the frame header before its payload is buffered. */
void rd_ws_reader_init(struct rd_ws_reader *r, size_t max_message, size_t max_frame);

/* Frees the message buffer. The reader may be initialised again. */
void rd_ws_reader_release(struct rd_ws_reader *r);

/* Consumes len bytes of the client's stream, split anywhere, and calls cb
 * for each complete message, control frame and for the first error, in
 * stream order. Returns the state: OPEN when all bytes were consumed;
 * after CLOSED, FAILED or STOPPED nothing more is read or delivered, now
 * or by later calls (which return the same state). The buffer is reserved
 * through core/mem.h as bytes arrive, up to max_message + 1; a failed
 * allocation is an error event with 1011. cb must not feed or release r. */
enum rd_ws_state rd_ws_reader_feed(struct rd_ws_reader *r, const void *buf, size_t len,
				   rd_ws_event_fn cb, void *ctx);

/* ---- Frame builders ---- */

/* Writes the header of an unmasked server frame and returns its length
 * (2, 4 or 10). The payload follows it unchanged (a second iovec). */
size_t rd_ws_frame_header(unsigned char out[RD_WS_HEADER_MAX], int opcode, int fin,
			  uint64_t payload_len);

/* A complete unmasked frame: header + payload into out (out_size bytes).
 * Returns its length, or 0 if it does not fit. E.g. a text frame:
 * rd_ws_frame(out, size, RD_WS_TEXT, 1, s, strlen(s)). */
size_t rd_ws_frame(unsigned char *out, size_t out_size, int opcode, int fin,
		   const void *payload, size_t len);

/* A close frame with code and a UTF-8 reason (NULL for none), cut on a
 * code-point boundary to fit 125 payload bytes. code 0 gives an empty
 * payload (the answer to a close without a code). Returns its length. */
size_t rd_ws_close_frame(unsigned char out[RD_WS_CLOSE_FRAME_MAX], unsigned code,
			 const char *reason);

/* A pong echoing a ping's payload. Returns its length, 0 if len > 125. */
size_t rd_ws_pong_frame(unsigned char out[RD_WS_CLOSE_FRAME_MAX], const void *payload,
			size_t len);

/* A masked client frame (for tests and clients): header with the mask key,
 * then the payload XORed with it. Returns its length (payload + 6, 8 or 14),
 * or 0 if it does not fit out_size. */
size_t rd_ws_client_frame(unsigned char *out, size_t out_size, int opcode, int fin,
			  const unsigned char mask[4], const void *payload, size_t len);

#endif
