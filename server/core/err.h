/* Errors that cross stages: a stable code plus a message safe to show a user.
 * core/ — shared by every stage. */
#ifndef RD_CORE_ERR_H
#define RD_CORE_ERR_H

/* The release, for --version, receipts and the service's /healthz. */
#define RD_VERSION "0.1.0"

enum rd_status {
	RD_OK = 0,
	RD_ERR_USAGE,   /* bad command line or option value (exit 2) */
	RD_ERR_INPUT,   /* bad scene or request content (exit 2) */
	RD_ERR_IO,      /* a file could not be read or written (exit 2 on input, 1 on output) */
	RD_ERR_NOMEM,   /* an allocation failed (exit 1) */
	RD_ERR_RUNTIME  /* a library or internal failure (exit 1) */
};

struct rd_error {
	enum rd_status code;
	char msg[256];
};

/* Fills err (which may be NULL) with code and a printf-style message and
 * returns code, so callers can write `return rd_error_set(err, ...)`. */
enum rd_status rd_error_set(struct rd_error *err, enum rd_status code,
			    const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

/* Clears err to RD_OK with an empty message. */
void rd_error_clear(struct rd_error *err);

/* The stable lowercase name of a status ("input", "io", ...). */
const char *rd_status_name(enum rd_status code);

/* The process exit status for an error: 2 for bad input or usage, 1 otherwise. */
int rd_status_exit_code(enum rd_status code);

#endif
