/* libmicrohttpd daemon, request copying, the net worker pool, suspend and
 * resume, WebSocket upgrades. net/ */
#include "http.h"

#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

#include "core/mem.h"
#include "net/ws.h"
#include "net/ws_io.h"

enum job_state { JOB_READING, JOB_QUEUED, JOB_DONE };

struct job {
	struct job *next;
	struct MHD_Connection *conn;
	enum job_state state;
	int too_big;
	char *body;
	size_t len, cap;
	struct rd_http_request req;
	struct rd_http_response res;
	int upgrade_ok;      /* ws_open accepted */
	void *conn_user;
	char accept_key[29];
};

struct rd_http {
	struct MHD_Daemon *d;
	struct rd_http_handlers h;
	struct rd_ws_io *io;
	int port;
	pthread_mutex_t mu;
	pthread_cond_t cv;
	struct job *head, *tail;
	int stopping;
	int nworkers;
	pthread_t workers[8];
};

/* What the upgrade callback needs after the request is gone. */
struct upgrade_ctx {
	struct rd_http *h;
	void *conn_user;
};

const char *rd_http_arg(const struct rd_http_request *r, const char *key)
{
	for (int i = 0; i < r->nargs; i++)
		if (strcmp(r->args[i].key, key) == 0)
			return r->args[i].value;
	return NULL;
}

void rd_http_respond_json(struct rd_http_response *res, int status, const char *json)
{
	size_t n = strlen(json);
	rd_free(res->body);
	res->body = rd_malloc(n + 1);
	res->len = res->body ? n : 0;
	if (res->body)
		memcpy(res->body, json, n + 1);
	res->status = res->body ? status : 500;
	snprintf(res->content_type, sizeof(res->content_type), "application/json");
}

void rd_http_respond_error(struct rd_http_response *res, int status, const char *code,
			   const char *fmt, ...)
{
	char msg[512], esc[1100], json[1400];
	size_t k = 0;
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	/* JSON-escape the message */
	for (const char *p = msg; *p && k + 8 < sizeof(esc); p++) {
		unsigned char c = (unsigned char)*p;
		if (c == '"' || c == '\\') {
			esc[k++] = '\\';
			esc[k++] = (char)c;
		} else if (c < 0x20) {
			k += (size_t)snprintf(esc + k, sizeof(esc) - k, "\\u%04x", c);
		} else {
			esc[k++] = (char)c;
		}
	}
	esc[k] = '\0';
	snprintf(json, sizeof(json), "{\"type\":\"error\",\"code\":\"%s\",\"message\":\"%s\"}", code,
		 esc);
	rd_http_respond_json(res, status, json);
}

/* --- copying a request --- */

static enum MHD_Result copy_arg(void *cls, enum MHD_ValueKind kind, const char *key,
				const char *value)
{
	struct rd_http_request *r = cls;
	(void)kind;
	if (r->nargs < RD_HTTP_MAX_ARGS && key) {
		snprintf(r->args[r->nargs].key, sizeof(r->args[0].key), "%s", key);
		snprintf(r->args[r->nargs].value, sizeof(r->args[0].value), "%s", value ? value : "");
		r->nargs++;
	}
	return MHD_YES;
}

static void fill_request(struct job *j, struct MHD_Connection *c, const char *url,
			 const char *method)
{
	struct rd_http_request *r = &j->req;
	snprintf(r->method, sizeof(r->method), "%s", method);
	snprintf(r->path, sizeof(r->path), "%s", url);
	MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, copy_arg, r);
	const char *auth = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Authorization");
	const char *qt = rd_http_arg(r, "token");
	if (auth && strncasecmp(auth, "Bearer ", 7) == 0)
		snprintf(r->token, sizeof(r->token), "%s", auth + 7);
	else if (qt)
		snprintf(r->token, sizeof(r->token), "%s", qt);
	r->body = j->body ? j->body : "";
	r->body_len = j->len;

	struct rd_ws_request wr = {
		method, MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Upgrade"),
		MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Connection"),
		MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Sec-WebSocket-Version"),
		MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Sec-WebSocket-Key")};
	if (wr.upgrade) {
		int status = 0;
		const char *why = rd_ws_request_check(&wr, &status);
		if (why) {
			rd_http_respond_error(&j->res, status, "bad_upgrade", "websocket upgrade: %s", why);
			j->state = JOB_DONE;
			return;
		}
		rd_ws_accept_key(wr.key, j->accept_key);
		r->ws_upgrade = 1;
	}
}

/* --- the worker pool --- */

static void *worker_main(void *arg)
{
	struct rd_http *h = arg;
	for (;;) {
		pthread_mutex_lock(&h->mu);
		while (!h->head && !h->stopping)
			pthread_cond_wait(&h->cv, &h->mu);
		struct job *j = h->head;
		if (!j) { /* stopping, queue drained */
			pthread_mutex_unlock(&h->mu);
			return NULL;
		}
		h->head = j->next;
		if (!h->head)
			h->tail = NULL;
		pthread_mutex_unlock(&h->mu);

		if (j->req.ws_upgrade) {
			if (h->h.ws_open && h->h.ws_open(h->h.ctx, &j->req, &j->res, &j->conn_user) == 0)
				j->upgrade_ok = 1;
			else if (!j->res.body)
				rd_http_respond_error(&j->res, 404, "not_found", "no stream at %s",
						      j->req.path);
		} else {
			h->h.handle(h->h.ctx, &j->req, &j->res);
		}
		if (!j->res.status)
			j->res.status = 500;
		/* the connection thread picks the answer up once resumed */
		pthread_mutex_lock(&h->mu);
		j->state = JOB_DONE;
		pthread_mutex_unlock(&h->mu);
		MHD_resume_connection(j->conn);
	}
}

static void enqueue(struct rd_http *h, struct job *j)
{
	pthread_mutex_lock(&h->mu);
	j->next = NULL;
	if (h->tail)
		h->tail->next = j;
	else
		h->head = j;
	h->tail = j;
	pthread_cond_signal(&h->cv);
	pthread_mutex_unlock(&h->mu);
}

/* --- libmicrohttpd callbacks (never block) --- */

static void upgrade_cb(void *cls, struct MHD_Connection *connection, void *req_cls,
		       const char *extra_in, size_t extra_in_size, MHD_socket sock,
		       struct MHD_UpgradeResponseHandle *urh)
{
	struct upgrade_ctx *u = cls;
	(void)connection;
	(void)req_cls;
	struct rd_ws_conn *c = rd_ws_io_adopt(u->h->io, sock, urh, extra_in, extra_in_size);
	if (c && u->h->h.ws_ready)
		u->h->h.ws_ready(u->h->h.ctx, u->conn_user, c);
	else if (!c)
		MHD_upgrade_action(urh, MHD_UPGRADE_ACTION_CLOSE);
	if (c)
		rd_ws_conn_release(c);
	rd_free(u);
}

static enum MHD_Result queue_answer(struct rd_http *h, struct job *j)
{
	struct MHD_Response *r;
	enum MHD_Result ret;

	if (j->upgrade_ok) {
		struct upgrade_ctx *u = rd_malloc(sizeof(*u));
		if (!u)
			return MHD_NO;
		u->h = h;
		u->conn_user = j->conn_user;
		r = MHD_create_response_for_upgrade(upgrade_cb, u);
		if (!r) {
			rd_free(u);
			return MHD_NO;
		}
		MHD_add_response_header(r, MHD_HTTP_HEADER_UPGRADE, "websocket");
		MHD_add_response_header(r, "Sec-WebSocket-Accept", j->accept_key);
		ret = MHD_queue_response(j->conn, MHD_HTTP_SWITCHING_PROTOCOLS, r);
		MHD_destroy_response(r);
		return ret;
	}
	r = MHD_create_response_from_buffer(j->res.len, j->res.body ? j->res.body : (void *)"",
					    j->res.body ? MHD_RESPMEM_MUST_FREE : MHD_RESPMEM_PERSISTENT);
	if (!r)
		return MHD_NO;
	j->res.body = NULL; /* the response owns it (rd_malloc is malloc) */
	if (j->res.content_type[0])
		MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, j->res.content_type);
	for (int k = 0; k < 2; k++)
		if (j->res.extra_header[k][0][0])
			MHD_add_response_header(r, j->res.extra_header[k][0], j->res.extra_header[k][1]);
	MHD_add_response_header(r, "Cache-Control", "no-store");
	ret = MHD_queue_response(j->conn, (unsigned)j->res.status, r);
	MHD_destroy_response(r);
	return ret;
}

static enum MHD_Result access_cb(void *cls, struct MHD_Connection *connection, const char *url,
				 const char *method, const char *version, const char *upload_data,
				 size_t *upload_data_size, void **con_cls)
{
	struct rd_http *h = cls;
	struct job *j = *con_cls;
	(void)version;

	if (!j) {
		j = rd_calloc(1, sizeof(*j));
		if (!j)
			return MHD_NO;
		j->conn = connection;
		*con_cls = j;
		return MHD_YES;
	}
	if (j->state == JOB_READING && *upload_data_size) {
		size_t n = *upload_data_size;
		if (j->len + n > RD_HTTP_MAX_BODY) {
			j->too_big = 1;
		} else if (!j->too_big) {
			if (j->len + n + 1 > j->cap) {
				size_t cap = (j->len + n + 1) * 2;
				char *b = rd_realloc(j->body, cap);
				if (!b)
					return MHD_NO;
				j->body = b;
				j->cap = cap;
			}
			memcpy(j->body + j->len, upload_data, n);
			j->len += n;
			j->body[j->len] = '\0';
		}
		*upload_data_size = 0;
		return MHD_YES;
	}
	if (j->state == JOB_READING) {
		if (j->too_big) {
			rd_http_respond_error(&j->res, 413, "too_large",
					      "request body over %u bytes", RD_HTTP_MAX_BODY);
			j->state = JOB_DONE;
		} else {
			fill_request(j, connection, url, method);
		}
		if (j->state == JOB_DONE)
			return queue_answer(h, j);
		j->state = JOB_QUEUED;
		MHD_suspend_connection(connection);
		enqueue(h, j);
		return MHD_YES;
	}
	pthread_mutex_lock(&h->mu);
	int done = j->state == JOB_DONE;
	pthread_mutex_unlock(&h->mu);
	if (!done) /* a spurious call before the worker finished */
		return MHD_YES;
	return queue_answer(h, j);
}

static void completed_cb(void *cls, struct MHD_Connection *connection, void **con_cls,
			 enum MHD_RequestTerminationCode toe)
{
	struct job *j = *con_cls;
	(void)cls;
	(void)connection;
	(void)toe;
	if (!j)
		return;
	rd_free(j->body);
	rd_free(j->res.body);
	rd_free(j);
	*con_cls = NULL;
}

enum rd_status rd_http_start(struct rd_http **out, const char *bind_addr, int port, int workers,
			     const struct rd_http_handlers *hd, struct rd_error *err)
{
	struct sockaddr_in sa;
	struct rd_http *h;
	enum rd_status st;

	*out = NULL;
	memset(&sa, 0, sizeof(sa));
	sa.sin_family = AF_INET;
	sa.sin_port = htons((uint16_t)port);
	if (inet_pton(AF_INET, bind_addr, &sa.sin_addr) != 1)
		return rd_error_set(err, RD_ERR_USAGE, "--bind %s: not an IPv4 address", bind_addr);
	h = rd_calloc(1, sizeof(*h));
	if (!h)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory starting the server");
	h->h = *hd;
	pthread_mutex_init(&h->mu, NULL);
	pthread_cond_init(&h->cv, NULL);
	if ((st = rd_ws_io_create(&h->io, err))) {
		rd_free(h);
		return st;
	}
	if (workers < 1)
		workers = 1;
	if (workers > 8)
		workers = 8;
	for (int i = 0; i < workers; i++) {
		if (pthread_create(&h->workers[i], NULL, worker_main, h) != 0)
			break;
		h->nworkers++;
	}
	h->d = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL |
					MHD_ALLOW_SUSPEND_RESUME | MHD_ALLOW_UPGRADE,
				(uint16_t)port, NULL, NULL, access_cb, h, MHD_OPTION_SOCK_ADDR, &sa,
				MHD_OPTION_NOTIFY_COMPLETED, completed_cb, h,
				MHD_OPTION_CONNECTION_LIMIT, (unsigned)256,
				MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)120, MHD_OPTION_END);
	if (!h->d) {
		rd_http_stop(h);
		return rd_error_set(err, RD_ERR_RUNTIME, "cannot listen on %s:%d", bind_addr, port);
	}
	const union MHD_DaemonInfo *info = MHD_get_daemon_info(h->d, MHD_DAEMON_INFO_BIND_PORT);
	h->port = info ? info->port : port;
	*out = h;
	return RD_OK;
}

int rd_http_port(const struct rd_http *h) { return h->port; }

void rd_http_stop(struct rd_http *h)
{
	if (!h)
		return;
	/* upgraded sockets must be closed through MHD before it stops */
	rd_ws_io_close_all(h->io);
	pthread_mutex_lock(&h->mu);
	h->stopping = 1;
	pthread_cond_broadcast(&h->cv);
	pthread_mutex_unlock(&h->mu);
	for (int i = 0; i < h->nworkers; i++)
		pthread_join(h->workers[i], NULL);
	if (h->d)
		MHD_stop_daemon(h->d);
	rd_ws_io_destroy(h->io);
	pthread_mutex_destroy(&h->mu);
	pthread_cond_destroy(&h->cv);
	rd_free(h);
}
