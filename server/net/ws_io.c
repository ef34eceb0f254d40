/* The WebSocket I/O thread: poll, read and parse, write queued frames,
 * close through libmicrohttpd. net/ */
#include "ws_io.h"

#include <errno.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "core/mem.h"
#include "net/ws.h"

#define MAX_CONNS 256
#define EARLY_TEXTS 16

enum { C_OPEN, C_CLOSING, C_DONE };

struct rd_ws_conn {
	atomic_int refs;
	struct rd_ws_io *io;
	int fd;
	struct MHD_UpgradeResponseHandle *urh;
	pthread_mutex_t mu;
	int state;
	struct rd_ws_reader reader;
	struct rd_ws_conn_handlers h;
	int have_handlers;
	char *early[EARLY_TEXTS];
	int nearly;
	/* output: control/text frames first (whole), then the binary */
	unsigned char *text[RD_WS_MAX_TEXT_QUEUE];
	size_t text_len[RD_WS_MAX_TEXT_QUEUE];
	int ntext;
	size_t text_off;  /* of text[0] */
	struct rd_ws_buf *cur, *next;
	size_t cur_off;
	struct rd_ws_conn_stats st;
};

struct rd_ws_io {
	pthread_mutex_t mu;
	struct rd_ws_conn *conns[MAX_CONNS];
	int n;
	int wake;
	int stop;
	pthread_t thread;
};

/* --- buffers --- */

struct rd_ws_buf *rd_ws_buf_new(size_t payload_cap)
{
	struct rd_ws_buf *b = rd_malloc(sizeof(*b) + RD_WS_BUF_PAYLOAD + payload_cap);
	if (!b)
		return NULL;
	b->refs = 1;
	b->cap = payload_cap;
	b->start = RD_WS_BUF_PAYLOAD;
	b->len = 0;
	return b;
}

void rd_ws_buf_finish(struct rd_ws_buf *b, size_t payload_len)
{
	unsigned char hdr[10];
	size_t hl = rd_ws_frame_header(hdr, 0x2, 1, payload_len);
	b->start = RD_WS_BUF_PAYLOAD - hl;
	memcpy(b->data + b->start, hdr, hl);
	b->len = hl + payload_len;
}

void rd_ws_buf_retain(struct rd_ws_buf *b) { __atomic_add_fetch(&b->refs, 1, __ATOMIC_RELAXED); }

void rd_ws_buf_release(struct rd_ws_buf *b)
{
	if (b && __atomic_sub_fetch(&b->refs, 1, __ATOMIC_ACQ_REL) == 0)
		rd_free(b);
}

/* --- connections --- */

static void feed(struct rd_ws_conn *c, const void *buf, size_t n);

static void wake(struct rd_ws_io *io)
{
	uint64_t one = 1;
	ssize_t r = write(io->wake, &one, sizeof(one));
	(void)r;
}

void rd_ws_conn_retain(struct rd_ws_conn *c) { atomic_fetch_add(&c->refs, 1); }

void rd_ws_conn_release(struct rd_ws_conn *c)
{
	if (!c || atomic_fetch_sub(&c->refs, 1) != 1)
		return;
	rd_ws_reader_release(&c->reader);
	for (int i = 0; i < c->ntext; i++)
		rd_free(c->text[i]);
	for (int i = 0; i < c->nearly; i++)
		rd_free(c->early[i]);
	rd_ws_buf_release(c->cur);
	rd_ws_buf_release(c->next);
	pthread_mutex_destroy(&c->mu);
	rd_free(c);
}

int rd_ws_conn_text_room(struct rd_ws_conn *c)
{
	pthread_mutex_lock(&c->mu);
	int room = c->state == C_OPEN ? RD_WS_MAX_TEXT_QUEUE - c->ntext : 0;
	pthread_mutex_unlock(&c->mu);
	return room;
}

/* Appends a whole frame to the text queue (locked). */
static int push_frame(struct rd_ws_conn *c, const unsigned char *f, size_t n)
{
	if (c->ntext == RD_WS_MAX_TEXT_QUEUE)
		return -1;
	unsigned char *copy = rd_malloc(n);
	if (!copy)
		return -1;
	memcpy(copy, f, n);
	c->text[c->ntext] = copy;
	c->text_len[c->ntext] = n;
	c->ntext++;
	return 0;
}

static void close_locked(struct rd_ws_conn *c, unsigned code, const char *reason)
{
	unsigned char f[RD_WS_CLOSE_FRAME_MAX];
	if (c->state != C_OPEN)
		return;
	size_t n = rd_ws_close_frame(f, code, reason);
	if (push_frame(c, f, n) != 0) { /* no room: drop the texts, keep the close */
		for (int i = 0; i < c->ntext; i++)
			rd_free(c->text[i]);
		c->ntext = 0;
		c->text_off = 0;
		push_frame(c, f, n);
	}
	/* nothing more after the close frame */
	rd_ws_buf_release(c->next);
	c->next = NULL;
	c->state = C_CLOSING;
}

void rd_ws_conn_close(struct rd_ws_conn *c, unsigned code, const char *reason)
{
	pthread_mutex_lock(&c->mu);
	close_locked(c, code, reason);
	pthread_mutex_unlock(&c->mu);
	wake(c->io);
}

int rd_ws_conn_send_latest(struct rd_ws_conn *c, struct rd_ws_buf *b)
{
	int dropped = 0;
	pthread_mutex_lock(&c->mu);
	if (c->state == C_OPEN) {
		rd_ws_buf_retain(b);
		if (c->next) {
			rd_ws_buf_release(c->next);
			c->st.frames_dropped++;
			dropped = 1;
		}
		c->next = b;
	}
	pthread_mutex_unlock(&c->mu);
	wake(c->io);
	return dropped;
}

int rd_ws_conn_send_text(struct rd_ws_conn *c, const char *text)
{
	size_t len = strlen(text);
	unsigned char *f = rd_malloc(len + 10);
	int rc = -1;
	if (!f)
		return -1;
	size_t n = rd_ws_frame(f, len + 10, 0x1, 1, text, len);
	pthread_mutex_lock(&c->mu);
	if (c->state == C_OPEN) {
		rc = push_frame(c, f, n);
		if (rc != 0)
			close_locked(c, 1008, "too many queued messages");
	}
	pthread_mutex_unlock(&c->mu);
	rd_free(f);
	wake(c->io);
	return rc;
}

int rd_ws_conn_busy(struct rd_ws_conn *c)
{
	pthread_mutex_lock(&c->mu);
	int b = c->cur != NULL || c->next != NULL;
	pthread_mutex_unlock(&c->mu);
	return b;
}

int rd_ws_conn_open(struct rd_ws_conn *c)
{
	pthread_mutex_lock(&c->mu);
	int o = c->state == C_OPEN;
	pthread_mutex_unlock(&c->mu);
	return o;
}

void rd_ws_conn_stats(struct rd_ws_conn *c, struct rd_ws_conn_stats *out)
{
	pthread_mutex_lock(&c->mu);
	*out = c->st;
	pthread_mutex_unlock(&c->mu);
}

void rd_ws_conn_set_handlers(struct rd_ws_conn *c, const struct rd_ws_conn_handlers *h)
{
	char *early[EARLY_TEXTS];
	int n;
	pthread_mutex_lock(&c->mu);
	c->h = *h;
	c->have_handlers = 1;
	n = c->nearly;
	memcpy(early, c->early, sizeof(early));
	c->nearly = 0;
	pthread_mutex_unlock(&c->mu);
	for (int i = 0; i < n; i++) {
		if (c->h.on_text)
			c->h.on_text(c->h.user, c, early[i], strlen(early[i]));
		rd_free(early[i]);
	}
}

struct rd_ws_conn *rd_ws_io_adopt(struct rd_ws_io *io, int sock,
				  struct MHD_UpgradeResponseHandle *urh, const char *extra,
				  size_t extra_len)
{
	struct rd_ws_conn *c = rd_calloc(1, sizeof(*c));
	if (!c)
		return NULL;
	/* a small kernel send buffer: frames wait here (where a newer one
	 * replaces them), not in the socket, so an edit's frame is not queued
	 * behind seconds of older ones */
	int sndbuf = 128 * 1024, one = 1;
	setsockopt(sock, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof(sndbuf));
	/* no Nagle: a frame's last segment must not wait for the client's
	 * delayed ACK (40 ms of latency otherwise) */
	setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
	atomic_init(&c->refs, 2); /* the caller's and the I/O thread's */
	c->io = io;
	c->fd = sock;
	c->urh = urh;
	pthread_mutex_init(&c->mu, NULL);
	rd_ws_reader_init(&c->reader, RD_WS_MAX_MESSAGE, RD_WS_MAX_MESSAGE);
	pthread_mutex_lock(&io->mu);
	if (io->n == MAX_CONNS || io->stop) {
		pthread_mutex_unlock(&io->mu);
		c->refs = 1;
		rd_ws_conn_release(c);
		return NULL;
	}
	io->conns[io->n++] = c;
	pthread_mutex_unlock(&io->mu);
	if (extra_len) /* bytes that came with the upgrade request */
		feed(c, extra, extra_len);
	wake(io);
	return c;
}

/* --- the I/O thread --- */

#define FEED_TEXTS 64

struct feed_ctx {
	struct rd_ws_conn *c;
	char *texts[FEED_TEXTS];
	int ntexts;
};

/* Reader events (the conn lock is held; texts are delivered after). */
static int on_event(void *ctx, const struct rd_ws_event *ev)
{
	struct feed_ctx *fc = ctx;
	struct rd_ws_conn *c = fc->c;
	unsigned char f[RD_WS_CLOSE_FRAME_MAX];
	switch (ev->type) {
	case RD_WS_EV_TEXT: {
		c->st.messages_in++;
		if (fc->ntexts == FEED_TEXTS) {
			close_locked(c, 1008, "too many messages at once");
			return 1;
		}
		char *t = rd_malloc(ev->len + 1);
		if (!t) {
			close_locked(c, 1011, "out of memory");
			return 1;
		}
		memcpy(t, ev->data, ev->len + 1);
		fc->texts[fc->ntexts++] = t;
		return 0;
	}
	case RD_WS_EV_BINARY:
		close_locked(c, 1003, "binary messages are not accepted");
		return 1;
	case RD_WS_EV_PING:
		push_frame(c, f, rd_ws_pong_frame(f, ev->data, ev->len));
		return 0;
	case RD_WS_EV_PONG:
		return 0;
	case RD_WS_EV_CLOSE:
		close_locked(c, ev->code == 1005 ? 0 : ev->code, NULL);
		return 1;
	case RD_WS_EV_ERROR:
		close_locked(c, ev->code, (const char *)ev->data);
		return 1;
	}
	return 0;
}

static void deliver(struct rd_ws_conn *c, struct feed_ctx *fc)
{
	for (int i = 0; i < fc->ntexts; i++) {
		pthread_mutex_lock(&c->mu);
		int have = c->have_handlers;
		if (!have && c->nearly < EARLY_TEXTS) {
			c->early[c->nearly++] = fc->texts[i];
			fc->texts[i] = NULL;
		}
		pthread_mutex_unlock(&c->mu);
		if (have && c->h.on_text)
			c->h.on_text(c->h.user, c, fc->texts[i], strlen(fc->texts[i]));
		rd_free(fc->texts[i]);
	}
	fc->ntexts = 0;
}

/* Feeds bytes from the client to the reader and delivers its messages. */
static void feed(struct rd_ws_conn *c, const void *buf, size_t n)
{
	struct feed_ctx fc = {c, {0}, 0};
	pthread_mutex_lock(&c->mu);
	if (c->state == C_OPEN && c->reader.state == RD_WS_OPEN)
		rd_ws_reader_feed(&c->reader, buf, n, on_event, &fc);
	pthread_mutex_unlock(&c->mu);
	deliver(c, &fc);
}

/* Reads what the socket has; returns -1 when the peer is gone. */
static int do_read(struct rd_ws_conn *c)
{
	unsigned char buf[65536];
	ssize_t n = recv(c->fd, buf, sizeof(buf), MSG_DONTWAIT);
	if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR))
		return -1;
	if (n > 0)
		feed(c, buf, (size_t)n);
	return 0;
}

/* Writes queued bytes; returns -1 on a broken socket. */
static int do_write(struct rd_ws_conn *c)
{
	pthread_mutex_lock(&c->mu);
	for (;;) {
		const unsigned char *p;
		size_t left;
		int is_text;
		if (c->cur) { /* finish a started binary first: frames never interleave */
			p = c->cur->data + c->cur->start + c->cur_off;
			left = c->cur->len - c->cur_off;
			is_text = 0;
		} else if (c->ntext) {
			p = c->text[0] + c->text_off;
			left = c->text_len[0] - c->text_off;
			is_text = 1;
		} else if (c->next) {
			c->cur = c->next;
			c->next = NULL;
			c->cur_off = 0;
			continue;
		} else {
			break;
		}
		ssize_t w = send(c->fd, p, left, MSG_DONTWAIT | MSG_NOSIGNAL);
		if (w < 0) {
			int e = errno;
			pthread_mutex_unlock(&c->mu);
			return e == EAGAIN || e == EWOULDBLOCK || e == EINTR ? 0 : -1;
		}
		c->st.bytes_sent += (uint64_t)w;
		if (is_text) {
			c->text_off += (size_t)w;
			if (c->text_off == c->text_len[0]) {
				rd_free(c->text[0]);
				memmove(c->text, c->text + 1, (size_t)(c->ntext - 1) * sizeof(c->text[0]));
				memmove(c->text_len, c->text_len + 1, (size_t)(c->ntext - 1) * sizeof(size_t));
				c->ntext--;
				c->text_off = 0;
			}
		} else {
			c->cur_off += (size_t)w;
			if (c->cur_off == c->cur->len) {
				rd_ws_buf_release(c->cur);
				c->cur = NULL;
				c->st.frames_sent++;
			}
		}
	}
	pthread_mutex_unlock(&c->mu);
	return 0;
}

/* Hands the socket back to libmicrohttpd and forgets the connection. */
static void finish(struct rd_ws_io *io, int idx)
{
	struct rd_ws_conn *c = io->conns[idx];
	pthread_mutex_lock(&c->mu);
	c->state = C_DONE;
	pthread_mutex_unlock(&c->mu);
	MHD_upgrade_action(c->urh, MHD_UPGRADE_ACTION_CLOSE);
	if (c->have_handlers && c->h.on_closed)
		c->h.on_closed(c->h.user, c);
	pthread_mutex_lock(&io->mu);
	io->conns[idx] = io->conns[--io->n];
	pthread_mutex_unlock(&io->mu);
	rd_ws_conn_release(c);
}

static void *io_main(void *arg)
{
	struct rd_ws_io *io = arg;
	struct pollfd pfd[MAX_CONNS + 1];
	struct rd_ws_conn *polled[MAX_CONNS];

	for (;;) {
		int n = 0;
		pthread_mutex_lock(&io->mu);
		int stop = io->stop && io->n == 0;
		for (int i = 0; i < io->n; i++) {
			struct rd_ws_conn *c = io->conns[i];
			pthread_mutex_lock(&c->mu);
			short ev = POLLIN;
			if (c->cur || c->next || c->ntext)
				ev |= POLLOUT;
			pthread_mutex_unlock(&c->mu);
			pfd[n + 1] = (struct pollfd){c->fd, ev, 0};
			polled[n++] = c;
		}
		pthread_mutex_unlock(&io->mu);
		if (stop)
			return NULL;
		pfd[0] = (struct pollfd){io->wake, POLLIN, 0};
		if (poll(pfd, (nfds_t)n + 1, 200) < 0 && errno != EINTR)
			continue;
		if (pfd[0].revents & POLLIN) {
			uint64_t v;
			ssize_t r = read(io->wake, &v, sizeof(v));
			(void)r;
		}
		for (int k = 0; k < n; k++) {
			struct rd_ws_conn *c = polled[k];
			int broken = 0;
			if (pfd[k + 1].revents & (POLLIN | POLLHUP | POLLERR))
				broken |= do_read(c) != 0;
			if (!broken)
				broken |= do_write(c) != 0;
			pthread_mutex_lock(&c->mu);
			int done = broken || (c->state == C_CLOSING && !c->ntext && !c->cur);
			pthread_mutex_unlock(&c->mu);
			if (done) {
				pthread_mutex_lock(&io->mu);
				int idx = -1;
				for (int i = 0; i < io->n; i++)
					if (io->conns[i] == c)
						idx = i;
				pthread_mutex_unlock(&io->mu);
				if (idx >= 0)
					finish(io, idx);
			}
		}
	}
}

enum rd_status rd_ws_io_create(struct rd_ws_io **out, struct rd_error *err)
{
	struct rd_ws_io *io = rd_calloc(1, sizeof(*io));
	*out = NULL;
	if (!io)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for websocket I/O");
	pthread_mutex_init(&io->mu, NULL);
	io->wake = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	if (io->wake < 0 || pthread_create(&io->thread, NULL, io_main, io) != 0) {
		if (io->wake >= 0)
			close(io->wake);
		rd_free(io);
		return rd_error_set(err, RD_ERR_RUNTIME, "cannot start the websocket I/O thread");
	}
	*out = io;
	return RD_OK;
}

void rd_ws_io_close_all(struct rd_ws_io *io)
{
	if (!io)
		return;
	pthread_mutex_lock(&io->mu);
	io->stop = 1;
	for (int i = 0; i < io->n; i++)
		rd_ws_conn_close(io->conns[i], 1001, "server going away");
	pthread_mutex_unlock(&io->mu);
	wake(io);
	/* the thread ends once every connection is handed back (bounded:
	 * a peer that reads nothing is cut after 2 s) */
	struct timespec t0, t;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	for (;;) {
		pthread_mutex_lock(&io->mu);
		int n = io->n;
		pthread_mutex_unlock(&io->mu);
		if (!n)
			break;
		clock_gettime(CLOCK_MONOTONIC, &t);
		if (t.tv_sec - t0.tv_sec >= 2) {
			pthread_mutex_lock(&io->mu);
			for (int i = 0; i < io->n; i++)
				shutdown(io->conns[i]->fd, SHUT_RDWR);
			pthread_mutex_unlock(&io->mu);
		}
		struct timespec ms = {0, 10000000};
		nanosleep(&ms, NULL);
		wake(io);
	}
}

void rd_ws_io_destroy(struct rd_ws_io *io)
{
	if (!io)
		return;
	rd_ws_io_close_all(io);
	pthread_join(io->thread, NULL);
	close(io->wake);
	pthread_mutex_destroy(&io->mu);
	rd_free(io);
}
