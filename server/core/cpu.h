/* What the CPU can run, asked once. core/ */
#ifndef RD_CORE_CPU_H
#define RD_CORE_CPU_H

/* Whether the CPU and the OS run AVX2 (the kernels chosen at run time:
 * render/sampler.c, render/integrator.c). Any thread. */
int rd_cpu_has_avx2(void);

#endif
