/* One thread pool for all cores: runs N independent tasks of a job in
 * parallel and waits for them. Every worker sets FTZ/DAZ, which Embree
 * needs for speed. core/ */
#ifndef RD_CORE_POOL_H
#define RD_CORE_POOL_H

#include "err.h"

struct rd_pool;

/* task(ctx, task_index, worker_index); worker_index < rd_pool_threads(). */
typedef void (*rd_pool_task_fn)(void *ctx, int task, int worker);

/* Creates a pool of nthreads workers (the calling thread counts as one of
 * them, so nthreads - 1 threads are started). nthreads <= 0: rd_pool_cpu_count(). */
enum rd_status rd_pool_create(struct rd_pool **out, int nthreads, struct rd_error *err);

/* Runs tasks 0 .. ntasks-1 and returns when all have finished. Tasks are
 * handed out in order, one at a time. Not reentrant: one job at a time. */
void rd_pool_run(struct rd_pool *pool, int ntasks, rd_pool_task_fn fn, void *ctx);

int rd_pool_threads(const struct rd_pool *pool);

/* Joins the workers. NULL is a no-op. */
void rd_pool_destroy(struct rd_pool *pool);

/* Sets flush-to-zero and denormals-are-zero on the calling thread. */
void rd_pool_set_ftz(void);

/* The number of CPUs the process may run on (its affinity mask: taskset or a
 * container's cpuset), else of online CPUs; at least 1. */
int rd_pool_cpu_count(void);

#endif
