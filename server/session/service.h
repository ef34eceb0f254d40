/* The render service behind `rayd serve`: sessions (a scene, its BVH, a
 * renderer and its accumulation, the edits applied, the subscribers), one
 * scheduler thread that ticks them round-robin on the shared pool and
 * produces each subscriber's frames, and the request handlers net/ calls.
 * session/ — requests arrive on net workers, never on libmicrohttpd's
 * threads; rendering happens only on the scheduler and its pool. */
#ifndef RD_SESSION_SERVICE_H
#define RD_SESSION_SERVICE_H

#include "core/err.h"
#include "net/http.h"

struct rd_service_config {
	const char *scene_root;   /* files sessions may name (NULL: builtins only) */
	const char *server_token; /* required to create sessions (NULL: none) */
	const char *default_scene;/* a session's scene when the request names none */
	const char *web_root;     /* static files served at / (the viewer; NULL: none) */
	int threads;              /* tick pool threads (0: rd_pool_cpu_count) */
	int max_sessions;         /* default 8 */
	int max_subscribers;      /* per session, default 8 */
	int max_pixels;           /* per session, default 3840 x 2160 */
	int max_triangles;        /* per scene, default 50 million */
};

struct rd_service;

enum rd_status rd_service_create(struct rd_service **out, const struct rd_service_config *cfg,
				 struct rd_error *err);
/* Stops the scheduler and frees every session. Call after rd_http_stop. */
void rd_service_destroy(struct rd_service *s);

/* The handlers to register with rd_http_start (ctx = the service). */
void rd_service_http_handlers(struct rd_service *s, struct rd_http_handlers *out);

#endif
