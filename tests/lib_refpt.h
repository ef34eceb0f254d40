/* A plain one-ray-at-a-time reference path tracer, kept in the tests to
 * check the wavefront integrator. It shares only the scene and the Embree
 * BVH with rayd: its own random numbers (PCG32), light choice (uniform),
 * light sampling (uniform by area), no MIS (emitters count only when seen
 * directly), its own Russian roulette — a different estimator of the same
 * integral. */
#ifndef RD_TEST_LIB_REFPT_H
#define RD_TEST_LIB_REFPT_H

#include "lib_render.h"

/* Renders spec at w x h with spp samples a pixel and the given max_bounces
 * (-1: unbounded), on one thread. Returns 0 on success. */
int rt_refpt_render(const char *spec, int w, int h, int spp, int max_bounces, uint64_t seed,
		    struct rt_image *out);

#endif
