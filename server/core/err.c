/* Error codes and messages. core/ */
#include "err.h"

#include <stdarg.h>
#include <stdio.h>

enum rd_status rd_error_set(struct rd_error *err, enum rd_status code,
			    const char *fmt, ...)
{
	if (err) {
		va_list ap;
		va_start(ap, fmt);
		vsnprintf(err->msg, sizeof(err->msg), fmt, ap);
		va_end(ap);
		err->code = code;
	}
	return code;
}

void rd_error_clear(struct rd_error *err)
{
	if (err) {
		err->code = RD_OK;
		err->msg[0] = '\0';
	}
}

const char *rd_status_name(enum rd_status code)
{
	switch (code) {
	case RD_OK: return "ok";
	case RD_ERR_USAGE: return "usage";
	case RD_ERR_INPUT: return "input";
	case RD_ERR_IO: return "io";
	case RD_ERR_NOMEM: return "nomem";
	case RD_ERR_RUNTIME: return "runtime";
	}
	return "unknown";
}

int rd_status_exit_code(enum rd_status code)
{
	switch (code) {
	case RD_OK: return 0;
	case RD_ERR_USAGE:
	case RD_ERR_INPUT:
	case RD_ERR_IO: return 2;
	default: return 1;
	}
}
