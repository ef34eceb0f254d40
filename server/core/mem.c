/* Allocation with fault injection for tests. core/ */
#include "mem.h"

#include <stdint.h>
#include <stdlib.h>

static long fail_countdown = -1;

static int should_fail(void)
{
	if (fail_countdown < 0)
		return 0;
	if (fail_countdown == 0) {
		fail_countdown = -1;
		return 1;
	}
	fail_countdown--;
	return 0;
}

void rd_mem_fail_after(long n) { fail_countdown = n; }

void *rd_malloc(size_t size)
{
	if (should_fail())
		return NULL;
	return malloc(size ? size : 1);
}

void *rd_calloc(size_t n, size_t size)
{
	if (size && n > SIZE_MAX / size)
		return NULL;
	if (should_fail())
		return NULL;
	return calloc(n ? n : 1, size ? size : 1);
}

void *rd_realloc(void *p, size_t size)
{
	if (should_fail())
		return NULL;
	return realloc(p, size ? size : 1);
}

void rd_free(void *p) { free(p); }

void *rd_aligned_alloc(size_t size)
{
	void *p = NULL;
	if (should_fail())
		return NULL;
	if (posix_memalign(&p, 64, size ? size : 64) != 0)
		return NULL;
	return p;
}

void rd_aligned_free(void *p) { free(p); }
