/* The shared worker pool: a generation counter wakes the workers for each
 * job; tasks are claimed with an atomic counter. core/ */
#define _GNU_SOURCE /* sched_getaffinity, CPU_COUNT */
#include "pool.h"

#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <unistd.h>
#include <xmmintrin.h>
#include <pmmintrin.h>

#include "mem.h"

struct rd_pool {
	int nthreads;
	pthread_t *threads;
	pthread_mutex_t lock;
	pthread_cond_t wake, done;
	unsigned long generation;
	int quit;
	/* the current job */
	rd_pool_task_fn fn;
	void *ctx;
	int ntasks;
	atomic_int next;
	int busy; /* workers still inside the current job */
};

struct worker_arg {
	struct rd_pool *pool;
	int index;
};

void rd_pool_set_ftz(void)
{
	_MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
	_MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

int rd_pool_cpu_count(void)
{
	/* the CPUs this process may run on (taskset, a container's cpuset),
	 * else the online ones */
	cpu_set_t set;
	if (sched_getaffinity(0, sizeof(set), &set) == 0 && CPU_COUNT(&set) > 0)
		return CPU_COUNT(&set);
	long n = sysconf(_SC_NPROCESSORS_ONLN);
	return n > 0 ? (int)n : 1;
}

static void drain(struct rd_pool *pool, int worker)
{
	for (;;) {
		int t = atomic_fetch_add(&pool->next, 1);
		if (t >= pool->ntasks)
			break;
		pool->fn(pool->ctx, t, worker);
	}
}

static void *worker_main(void *p)
{
	struct worker_arg *wa = p;
	struct rd_pool *pool = wa->pool;
	int index = wa->index;
	unsigned long seen = 0;

	rd_free(wa);
	rd_pool_set_ftz();
	pthread_mutex_lock(&pool->lock);
	for (;;) {
		while (pool->generation == seen && !pool->quit)
			pthread_cond_wait(&pool->wake, &pool->lock);
		if (pool->quit)
			break;
		seen = pool->generation;
		pthread_mutex_unlock(&pool->lock);
		drain(pool, index);
		pthread_mutex_lock(&pool->lock);
		if (--pool->busy == 0)
			pthread_cond_signal(&pool->done);
	}
	pthread_mutex_unlock(&pool->lock);
	return NULL;
}

enum rd_status rd_pool_create(struct rd_pool **out, int nthreads, struct rd_error *err)
{
	struct rd_pool *pool;

	*out = NULL;
	if (nthreads <= 0)
		nthreads = rd_pool_cpu_count();
	pool = rd_calloc(1, sizeof(*pool));
	if (!pool)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory creating the thread pool");
	pool->threads = rd_calloc((size_t)nthreads, sizeof(pthread_t));
	if (!pool->threads) {
		rd_free(pool);
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory creating the thread pool");
	}
	pthread_mutex_init(&pool->lock, NULL);
	pthread_cond_init(&pool->wake, NULL);
	pthread_cond_init(&pool->done, NULL);
	pool->nthreads = 1;
	for (int i = 1; i < nthreads; i++) {
		struct worker_arg *wa = rd_malloc(sizeof(*wa));
		if (!wa || (wa->pool = pool, wa->index = i,
			    pthread_create(&pool->threads[i], NULL, worker_main, wa) != 0)) {
			rd_free(wa);
			rd_pool_destroy(pool);
			return rd_error_set(err, RD_ERR_RUNTIME, "cannot start worker thread %d", i);
		}
		pool->nthreads++;
	}
	rd_pool_set_ftz();
	*out = pool;
	return RD_OK;
}

void rd_pool_run(struct rd_pool *pool, int ntasks, rd_pool_task_fn fn, void *ctx)
{
	if (ntasks <= 0)
		return;
	pthread_mutex_lock(&pool->lock);
	pool->fn = fn;
	pool->ctx = ctx;
	pool->ntasks = ntasks;
	atomic_store(&pool->next, 0);
	pool->busy = pool->nthreads - 1;
	pool->generation++;
	pthread_cond_broadcast(&pool->wake);
	pthread_mutex_unlock(&pool->lock);

	drain(pool, 0);

	pthread_mutex_lock(&pool->lock);
	while (pool->busy > 0)
		pthread_cond_wait(&pool->done, &pool->lock);
	pthread_mutex_unlock(&pool->lock);
}

int rd_pool_threads(const struct rd_pool *pool) { return pool->nthreads; }

void rd_pool_destroy(struct rd_pool *pool)
{
	if (!pool)
		return;
	pthread_mutex_lock(&pool->lock);
	pool->quit = 1;
	pthread_cond_broadcast(&pool->wake);
	pthread_mutex_unlock(&pool->lock);
	for (int i = 1; i < pool->nthreads; i++)
		pthread_join(pool->threads[i], NULL);
	pthread_mutex_destroy(&pool->lock);
	pthread_cond_destroy(&pool->wake);
	pthread_cond_destroy(&pool->done);
	rd_free(pool->threads);
	rd_free(pool);
}
