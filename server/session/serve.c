/* rayd serve: options, the service, the HTTP edge, and a clean stop on
 * SIGINT / SIGTERM. session/ */
#include <errno.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "net/http.h"
#include "serve.h"
#include "service.h"

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

static const char serve_usage[] =
	"usage: rayd serve [options]\n"
	"  --bind ADDR          IPv4 address to listen on (default 127.0.0.1)\n"
	"  --port N             TCP port, 0 = a free one (default 8080)\n"
	"  --scene-root DIR     scene files sessions may name (relative paths under DIR)\n"
	"  --default-scene S    the scene of a session that names none (default builtin:cornell)\n"
	"  --web-root DIR       the browser viewer's files, served at / (default clients/web)\n"
	"  --threads N          render threads (default: one per CPU it may run on)\n"
	"  --max-sessions N     sessions at once (default 8, at most 64)\n"
	"  --max-triangles N    the largest scene a session may load (default 50000000)\n"
	"  --server-token T     required (Authorization: Bearer T) to create sessions\n"
	"  --state-dir DIR      reserved for checkpoints (a later release)\n"
	"prints \"listening on http://ADDR:PORT/\" once ready; SIGINT/SIGTERM stop it\n";

__attribute__((format(printf, 1, 2))) static int bad(const char *fmt, ...)
{
	va_list ap;
	fprintf(stderr, "rayd: ");
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fprintf(stderr, " (see rayd serve --help)\n");
	return 2;
}

int rd_serve_main(int argc, char **argv)
{
	const char *bind = "127.0.0.1";
	long port = 8080;
	struct rd_service_config cfg = {0};
	struct rd_service *svc = NULL;
	struct rd_http *http = NULL;
	struct rd_http_handlers h;
	struct rd_error err = {0};

	cfg.default_scene = "builtin:cornell";
	cfg.web_root = "clients/web";
	for (int i = 1; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
		char *end;
		if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
			fputs(serve_usage, stdout);
			return 0;
		}
		if (!v)
			return bad("%s needs a value", a);
		i++;
		if (!strcmp(a, "--bind")) {
			bind = v;
		} else if (!strcmp(a, "--port")) {
			port = strtol(v, &end, 10);
			if (*end || port < 0 || port > 65535)
				return bad("--port: 0..65535, not %s", v);
		} else if (!strcmp(a, "--scene-root")) {
			cfg.scene_root = v;
		} else if (!strcmp(a, "--web-root")) {
			cfg.web_root = v;
		} else if (!strcmp(a, "--default-scene")) {
			cfg.default_scene = v;
		} else if (!strcmp(a, "--threads")) {
			cfg.threads = (int)strtol(v, &end, 10);
			if (*end || cfg.threads < 0 || cfg.threads > 1024)
				return bad("--threads: 0..1024, not %s", v);
		} else if (!strcmp(a, "--max-sessions")) {
			cfg.max_sessions = (int)strtol(v, &end, 10);
			if (*end || cfg.max_sessions < 1 || cfg.max_sessions > 64)
				return bad("--max-sessions: 1..64, not %s", v);
		} else if (!strcmp(a, "--max-triangles")) {
			cfg.max_triangles = (int)strtol(v, &end, 10);
			if (*end || cfg.max_triangles < 1)
				return bad("--max-triangles: a positive count, not %s", v);
		} else if (!strcmp(a, "--server-token")) {
			if (!v[0])
				return bad("--server-token: an empty token would let anyone in");
			cfg.server_token = v;
		} else if (!strcmp(a, "--state-dir")) {
			/* checkpoints come later; accepted so deployments can set it */
		} else {
			return bad("unknown option %s", a);
		}
	}
	if (rd_service_create(&svc, &cfg, &err)) {
		fprintf(stderr, "rayd: %s\n", err.msg);
		return err.code == RD_ERR_USAGE ? 2 : 1;
	}
	rd_service_http_handlers(svc, &h);
	if (rd_http_start(&http, bind, (int)port, 2, &h, &err)) {
		fprintf(stderr, "rayd: %s\n", err.msg);
		rd_service_destroy(svc);
		return err.code == RD_ERR_USAGE ? 2 : 1;
	}
	struct sigaction sa;
	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	printf("listening on http://%s:%d/\n", bind, rd_http_port(http));
	fflush(stdout);
	while (!stop_flag)
		pause();
	rd_http_stop(http);
	rd_service_destroy(svc);
	return 0;
}
