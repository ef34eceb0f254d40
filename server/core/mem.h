/* All allocation goes through here, so tests can fail the Nth allocation.
 * core/ */
#ifndef RD_CORE_MEM_H
#define RD_CORE_MEM_H

#include <stddef.h>

/* malloc/calloc/realloc/free that honour fault injection. rd_free(NULL) is a
 * no-op. Sizes that overflow (n * size) return NULL. */
void *rd_malloc(size_t size);
void *rd_calloc(size_t n, size_t size);
void *rd_realloc(void *p, size_t size);
void rd_free(void *p);

/* 64-byte aligned allocation for SoA arrays; free with rd_aligned_free. */
void *rd_aligned_alloc(size_t size);
void rd_aligned_free(void *p);

/* Make the allocation after n more succeed fail (n = 0: the very next one);
 * a negative n disables fault injection. Not thread-safe: tests only. */
void rd_mem_fail_after(long n);

#endif
