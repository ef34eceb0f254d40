/* A minimal unit-test harness: each test binary runs its cases and prints one
 * line per case ("ok NAME" / "FAIL NAME: why"), then "N passed, N failed".
 * tests/run.sh adds up every binary's counts. */
#ifndef RD_TEST_H
#define RD_TEST_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int rd_test__failed_now;
static int rd_test__passed, rd_test__failed;

#define CHECK(cond)                                                           \
	do {                                                                  \
		if (!(cond)) {                                                \
			printf("  %s:%d: check failed: %s\n", __FILE__,       \
			       __LINE__, #cond);                              \
			rd_test__failed_now = 1;                              \
		}                                                             \
	} while (0)

/* |a - b| <= tol, printing both values when it fails. */
#define CHECK_NEAR(a, b, tol)                                                 \
	do {                                                                  \
		double a_ = (double)(a), b_ = (double)(b), t_ = (double)(tol);\
		if (!(fabs(a_ - b_) <= t_)) {                                 \
			printf("  %s:%d: %s = %.9g, %s = %.9g, |diff| %.3g > " \
			       "%.3g\n",                                      \
			       __FILE__, __LINE__, #a, a_, #b, b_,            \
			       fabs(a_ - b_), t_);                            \
			rd_test__failed_now = 1;                              \
		}                                                             \
	} while (0)

#define RUN(fn)                                                               \
	do {                                                                  \
		rd_test__failed_now = 0;                                      \
		fn();                                                         \
		if (rd_test__failed_now) {                                    \
			printf("FAIL %s\n", #fn);                             \
			rd_test__failed++;                                    \
		} else {                                                      \
			printf("ok %s\n", #fn);                               \
			rd_test__passed++;                                    \
		}                                                             \
		fflush(stdout);                                               \
	} while (0)

#define TEST_MAIN_END()                                                       \
	do {                                                                  \
		printf("%d passed, %d failed\n", rd_test__passed,             \
		       rd_test__failed);                                      \
		return rd_test__failed ? 1 : 0;                               \
	} while (0)

/* The rayd binary of the build under test: $BUILD/rayd (tests/run.sh
 * exports BUILD: make asan runs build/asan/rayd), else build/rayd. */
static inline const char *rd_test_rayd(void)
{
	static char path[512];
	const char *b = getenv("BUILD");
	snprintf(path, sizeof(path), "%s/rayd", b && *b ? b : "build");
	return path;
}

#endif
