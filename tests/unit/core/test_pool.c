/* The worker pool runs every task exactly once, on workers with FTZ/DAZ,
 * and its default size follows the process's CPU affinity. */
#define _GNU_SOURCE /* sched_setaffinity */
#include "../test.h"

#include <sched.h>
#include <stdatomic.h>
#include <xmmintrin.h>

#include "core/pool.h"

struct ctx {
	atomic_int hits[1000];
	atomic_int ftz_off;
	atomic_int max_worker;
};

static void task(void *p, int t, int worker)
{
	struct ctx *c = p;
	atomic_fetch_add(&c->hits[t], 1);
	if (_MM_GET_FLUSH_ZERO_MODE() != _MM_FLUSH_ZERO_ON)
		atomic_fetch_add(&c->ftz_off, 1);
	int m = atomic_load(&c->max_worker);
	while (worker > m && !atomic_compare_exchange_weak(&c->max_worker, &m, worker))
		;
}

static void every_task_once(void)
{
	struct rd_pool *pool;
	struct rd_error err;
	static struct ctx c;
	CHECK(rd_pool_create(&pool, 4, &err) == RD_OK);
	CHECK(rd_pool_threads(pool) == 4);
	for (int round = 0; round < 50; round++) {
		memset(&c, 0, sizeof(c));
		rd_pool_run(pool, 1000, task, &c);
		int once = 1;
		for (int i = 0; i < 1000; i++)
			once &= atomic_load(&c.hits[i]) == 1;
		CHECK(once);
		CHECK(atomic_load(&c.ftz_off) == 0);
		CHECK(atomic_load(&c.max_worker) < 4);
	}
	rd_pool_run(pool, 0, task, &c); /* no tasks: returns at once */
	rd_pool_destroy(pool);
	rd_pool_destroy(NULL);
}

static void one_thread_pool(void)
{
	struct rd_pool *pool;
	struct rd_error err;
	static struct ctx c;
	memset(&c, 0, sizeof(c));
	CHECK(rd_pool_create(&pool, 1, &err) == RD_OK);
	rd_pool_run(pool, 10, task, &c);
	CHECK(atomic_load(&c.hits[9]) == 1);
	CHECK(atomic_load(&c.max_worker) == 0);
	rd_pool_destroy(pool);
}

/* Pinned to one CPU (taskset, a container's cpuset), the default thread
 * count is 1, not the machine's CPU count; unpinned again, it is back. */
static void cpu_count_follows_affinity(void)
{
	cpu_set_t all, one;
	CHECK(sched_getaffinity(0, sizeof(all), &all) == 0);
	int n = rd_pool_cpu_count();
	CHECK(n == CPU_COUNT(&all));
	int first = 0;
	while (first < CPU_SETSIZE && !CPU_ISSET(first, &all))
		first++;
	CPU_ZERO(&one);
	CPU_SET(first, &one);
	CHECK(sched_setaffinity(0, sizeof(one), &one) == 0);
	CHECK(rd_pool_cpu_count() == 1);
	CHECK(sched_setaffinity(0, sizeof(all), &all) == 0);
	CHECK(rd_pool_cpu_count() == n);
}

int main(void)
{
	RUN(every_task_once);
	RUN(one_thread_pool);
	RUN(cpu_count_follows_affinity);
	TEST_MAIN_END();
}
