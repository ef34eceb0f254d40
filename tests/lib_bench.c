/* Section replacement in the benchmark results file. */
#include "lib_bench.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rt_bench_write_section(const char *path, const char *heading, const char *text, size_t len)
{
	FILE *f = fopen(path, "rb");
	char *old = NULL, needle[128];
	size_t n = 0;

	if (f) {
		fseek(f, 0, SEEK_END);
		long sz = ftell(f);
		fseek(f, 0, SEEK_SET);
		old = malloc(sz > 0 ? (size_t)sz + 1 : 1);
		if (!old) {
			fclose(f);
			return -1;
		}
		n = sz > 0 ? fread(old, 1, (size_t)sz, f) : 0;
		old[n] = 0;
		fclose(f);
	}
	snprintf(needle, sizeof(needle), "\n%s", heading);
	char *start = old ? strstr(old, needle) : NULL, *end = NULL;
	if (start) {
		start++;
		end = strstr(start + 1, "\n## ");
		if (end)
			end++;
	}
	f = fopen(path, "wb");
	if (!f) {
		free(old);
		return -1;
	}
	if (start) {
		fwrite(old, 1, (size_t)(start - old), f);
		fwrite(text, 1, len, f);
		if (end)
			fprintf(f, "\n%s", end);
	} else {
		if (n) {
			fwrite(old, 1, n, f);
			if (old[n - 1] != '\n')
				fputc('\n', f);
			fputc('\n', f);
		}
		fwrite(text, 1, len, f);
	}
	free(old);
	return fclose(f) ? -1 : 0;
}

void rt_bench_emit(char *sec, size_t cap, size_t *len, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	vprintf(fmt, ap);
	va_end(ap);
	if (*len + 1 < cap) {
		va_start(ap, fmt);
		int n = vsnprintf(sec + *len, cap - *len, fmt, ap);
		va_end(ap);
		if (n > 0)
			*len += (size_t)n;
		if (*len > cap - 1)
			*len = cap - 1;
	}
}
