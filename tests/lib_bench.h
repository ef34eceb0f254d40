/* Helpers for benchmarks that own one section of tests/bench/RESULTS.md. */
#ifndef RT_LIB_BENCH_H
#define RT_LIB_BENCH_H

#include <stddef.h>

/* Replaces the section of the file at path that starts with the line
 * `heading` (up to the next "## " heading) with text, or appends text when
 * the file has no such section. Returns 0, or -1 on an I/O error. */
int rt_bench_write_section(const char *path, const char *heading, const char *text, size_t len);

/* printf to stdout, and appended to the section text sec (cap bytes, *len
 * used; what does not fit is dropped, the text stays NUL-terminated). */
void rt_bench_emit(char *sec, size_t cap, size_t *len, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

#endif
