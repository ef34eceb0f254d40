/* The HTTP edge: libmicrohttpd on loopback or a given address. net/ — its
 * callbacks only copy the request and enqueue it; a small pool of net
 * workers runs the registered handler (which may load scenes or encode
 * images) and the connection resumes with the answer. WebSocket upgrades
 * hand the socket to net/ws_io.c. Knows nothing of sessions: main.c
 * registers the handlers. */
#ifndef RD_NET_HTTP_H
#define RD_NET_HTTP_H

#include <stddef.h>
#include <stdint.h>

#include "core/err.h"

#define RD_HTTP_MAX_BODY (8u << 20) /* request bodies (scenes, edits) */
#define RD_HTTP_MAX_ARGS 16

/* A request as the handler sees it (owned by net/, valid for the call). */
struct rd_http_request {
	char method[8];
	char path[512];
	char token[256]; /* "Authorization: Bearer T" or ?token=T; "" when absent */
	int nargs;
	struct {
		char key[32], value[256];
	} args[RD_HTTP_MAX_ARGS];
	const char *body; /* NUL-terminated copy */
	size_t body_len;
	int ws_upgrade; /* a valid WebSocket upgrade request */
};

/* The value of query argument key, or NULL. */
const char *rd_http_arg(const struct rd_http_request *r, const char *key);

/* What the handler answers. body is rd_malloc'd and taken by net/. */
struct rd_http_response {
	int status;
	char content_type[64];
	char extra_header[2][2][64]; /* up to two extra headers (name, value) */
	void *body;
	size_t len;
};

/* Sets res to a JSON body (copied) with the status. */
void rd_http_respond_json(struct rd_http_response *res, int status, const char *json);
/* {"type":"error","code":CODE,"message":MSG} with the status. */
void rd_http_respond_error(struct rd_http_response *res, int status, const char *code,
			   const char *fmt, ...) __attribute__((format(printf, 4, 5)));

struct rd_ws_conn; /* net/ws_io.h */

/* The handlers main.c registers. handle runs on a net worker for every
 * request that is not a WebSocket upgrade; ws_open runs on a net worker
 * for an upgrade request and returns 0 to accept it (then ws_ready is
 * called with the connection once the socket is switched over) or fills
 * res with the refusal. */
struct rd_http_handlers {
	void *ctx;
	void (*handle)(void *ctx, const struct rd_http_request *req, struct rd_http_response *res);
	int (*ws_open)(void *ctx, const struct rd_http_request *req, struct rd_http_response *res,
		       void **conn_user);
	void (*ws_ready)(void *ctx, void *conn_user, struct rd_ws_conn *conn);
};

struct rd_http;

/* Starts the daemon on bind_addr:port (port 0: a free one) with `workers`
 * handler threads. The handlers struct is copied. */
enum rd_status rd_http_start(struct rd_http **out, const char *bind_addr, int port, int workers,
			     const struct rd_http_handlers *h, struct rd_error *err);
/* The port it listens on. */
int rd_http_port(const struct rd_http *h);
/* Stops accepting, finishes the queued requests, closes WebSockets, frees. */
void rd_http_stop(struct rd_http *h);

#endif
