/* Speed of rd_aces_image on one core: a 512x512 RGB32F image through each
 * display, best of 7 runs in thread CPU time, for noise-like and smooth
 * content; and the machine's speed as a chain of dependent adds (one per
 * cycle), since shared or throttled machines differ a lot. Not a test (no
 * bound is asserted); build and run by hand:
 *
 *   make all
 *   cc -O2 -Iserver tests/tools/aces_speed.c build/librayd.a -lm -lpthread \
 *      -o build/aces_speed && build/aces_speed
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "color/aces.h"

static double cpu_seconds(void)
{
	struct timespec t;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
	return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static double adds_per_second(void)
{
	long x = 0;
	double t0 = cpu_seconds();

	for (long i = 0; i < 300000000L; i++)
		__asm__ volatile("add $1, %0" : "+r"(x));
	return (double)x / (cpu_seconds() - t0);
}

int main(void)
{
	enum { W = 512, H = 512 };
	float *in = malloc(sizeof(float) * 3 * W * H), *out = malloc(sizeof(float) * 3 * W * H);
	struct rd_image_view vi = {W, H, W * 12, RD_PIXEL_RGB32F, in};
	struct rd_image_view vo = {W, H, W * 12, RD_PIXEL_RGB32F, out};
	uint32_t seed = 1;

	if (!in || !out)
		return 1;
	printf("dependent adds: %.2f G/s (about the clock in GHz)\n", adds_per_second() * 1e-9);
	for (int smooth = 0; smooth <= 1; smooth++) {
		printf("%s content, 512x512 from rec709, best of 7 (ms of thread CPU):\n",
		       smooth ? "smooth" : "noise-like");
		for (int y = 0; y < H; y++) {
			for (int x = 0; x < W; x++) {
				float *p = in + 3 * (y * W + x);
				double l = pow(2, -10 + 16.0 * x / W), h = 6.283 * y / H;

				for (int c = 0; c < 3; c++) {
					seed = seed * 1664525u + 1013904223u;
					double u = (seed >> 8) / 16777216.0;

					p[c] = smooth ? (float)(l * (0.6 + 0.4 * cos(h - 2.094 * c)))
						      : (float)(u * u * 4);
				}
			}
		}
		for (int d = 0; d < RD_DISPLAY_COUNT; d++) {
			struct rd_display_params p;
			struct rd_aces a;
			double best = 1e9;

			rd_display_params_default(d, &p);
			if (rd_aces_init(&a, RD_SPACE_REC709, &p, NULL))
				return 1;
			for (int r = 0; r < 7; r++) {
				double t0 = cpu_seconds();

				rd_aces_image(&a, &vi, &vo, NULL);
				best = fmin(best, cpu_seconds() - t0);
			}
			printf("  %-14s %6.1f ms\n", rd_display_name(d), best * 1e3);
		}
	}
	free(in);
	free(out);
	return 0;
}
