/* WebSocket connections after the upgrade: one I/O thread polls every
 * socket, reads client frames (net/ws.c) and writes what is queued. net/ —
 * latest frame wins: a connection holds at most one binary frame waiting,
 * a newer one replaces it (counted as dropped), so a slow client never
 * slows the renderer or the other clients. Text messages (events, errors)
 * queue up to a bound; past it the connection is closed with 1008. */
#ifndef RD_NET_WS_IO_H
#define RD_NET_WS_IO_H

#include <stddef.h>
#include <stdint.h>

#include "core/err.h"

struct rd_ws_io;
struct rd_ws_conn;
struct MHD_UpgradeResponseHandle;

#define RD_WS_MAX_MESSAGE (1u << 20) /* client messages (edits) */
#define RD_WS_MAX_TEXT_QUEUE 64

/* A framed, immutable, reference-counted binary message shared by all the
 * connections it is sent to: allocate it for the largest payload, write
 * the payload at data + RD_WS_BUF_PAYLOAD, then rd_ws_buf_finish with the
 * real length (the frame header goes just before the payload). */
#define RD_WS_BUF_PAYLOAD 10
struct rd_ws_buf {
	int refs;      /* atomic */
	size_t start;  /* the frame starts at data + start */
	size_t len;    /* header + payload */
	size_t cap;    /* payload capacity */
	unsigned char data[];
};

/* refs = 1 (the caller's). NULL when out of memory. */
struct rd_ws_buf *rd_ws_buf_new(size_t payload_cap);
/* Writes the binary frame header for payload_len (<= cap) bytes. */
void rd_ws_buf_finish(struct rd_ws_buf *b, size_t payload_len);
void rd_ws_buf_retain(struct rd_ws_buf *b);
void rd_ws_buf_release(struct rd_ws_buf *b);

enum rd_status rd_ws_io_create(struct rd_ws_io **out, struct rd_error *err);
/* Closes every connection (code 1001, going away) and waits for the
 * sockets to be handed back to libmicrohttpd. */
void rd_ws_io_close_all(struct rd_ws_io *io);
void rd_ws_io_destroy(struct rd_ws_io *io);

/* Takes an upgraded socket (from the MHD upgrade callback) with the bytes
 * the client sent early. Returns the connection with one reference for the
 * caller, or NULL (then the caller closes urh). */
struct rd_ws_conn *rd_ws_io_adopt(struct rd_ws_io *io, int sock,
				  struct MHD_UpgradeResponseHandle *urh, const char *extra,
				  size_t extra_len);

/* What the session layer hears, on the I/O thread (must not block): a text
 * message (NUL-terminated, borrowed), and the end of the connection (after
 * which nothing more is called for it). */
struct rd_ws_conn_handlers {
	void *user;
	void (*on_text)(void *user, struct rd_ws_conn *c, const char *text, size_t len);
	void (*on_closed)(void *user, struct rd_ws_conn *c);
};
/* Sets the handlers; messages that arrived before are delivered then. */
void rd_ws_conn_set_handlers(struct rd_ws_conn *c, const struct rd_ws_conn_handlers *h);

void rd_ws_conn_retain(struct rd_ws_conn *c);
void rd_ws_conn_release(struct rd_ws_conn *c);

/* Queues a binary message; a queued one not yet started is replaced
 * (returns 1 then: a drop). The connection takes its own reference. */
int rd_ws_conn_send_latest(struct rd_ws_conn *c, struct rd_ws_buf *b);
/* Queues a text message (copied). -1 when closed or the queue is full
 * (the connection is then closed with 1008). */
int rd_ws_conn_send_text(struct rd_ws_conn *c, const char *text);
/* How many more text messages the queue takes now (0 when closed). */
int rd_ws_conn_text_room(struct rd_ws_conn *c);
/* Starts a close with code and reason. */
void rd_ws_conn_close(struct rd_ws_conn *c, unsigned code, const char *reason);
/* Whether a binary message is still waiting or being written. */
int rd_ws_conn_busy(struct rd_ws_conn *c);
int rd_ws_conn_open(struct rd_ws_conn *c);

struct rd_ws_conn_stats {
	uint64_t frames_sent, frames_dropped, bytes_sent, messages_in;
};
void rd_ws_conn_stats(struct rd_ws_conn *c, struct rd_ws_conn_stats *out);

#endif
