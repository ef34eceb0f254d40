/* Chi-square goodness-of-fit tests of samplers against their pdfs (after
 * Mitsuba 3's chi2 tests), shared by the unit tests. tests/ — helpers only,
 * no main; single-threaded (the bin tables are static). */
#ifndef RD_TESTS_LIB_CHISQ_H
#define RD_TESTS_LIB_CHISQ_H

#include <stddef.h>

#include "core/vec.h"

/* The whole suite's significance level: the chance that a correct sampler
 * fails some chi-square test is at most 1e-3. A binary that runs n tests
 * rejects each at rd_chisq_alpha(n) = 1e-3 / n (Bonferroni). */
#define RD_CHISQ_SUITE_ALPHA 1e-3

/* Largest grid (n_theta * n_phi) and fewest expected samples per cell. */
#define RD_CHISQ_MAX_CELLS 8192
#define RD_CHISQ_MIN_EXPECTED 5.0

/* A direction sampler under test: maps (u1, u2) in [0,1)^2 to a direction
 * (need not be unit length), sets *pdf_out to its own pdf per steradian (or
 * leaves it negative to skip the check) and *valid to 0 for a rejected
 * sample (preset to 1). */
typedef rd_vec3 (*rd_chisq_sample_fn)(void *ctx, float u1, float u2,
				      float *pdf_out, int *valid);
/* The claimed pdf per steradian of a unit direction. */
typedef double (*rd_chisq_pdf_fn)(void *ctx, rd_vec3 dir);

/* Zero-initialised = defaults: a 32 x 64 grid over the whole sphere about
 * +z, equal-area (uniform) in cos theta. With cap = 1, rings 1..n_theta-1
 * split cos theta in [cap_cos, 1] evenly and ring 0 holds the rest, so a
 * small light's cone still spans many cells. */
struct rd_chisq_opts {
	int n_theta, n_phi;
	rd_vec3 axis; /* the grid's pole; the zero vector means +z */
	int cap;
	double cap_cos;
};

struct rd_chisq_result {
	double
	    p_value; /* 0 also when a sample was NaN or fell in an empty cell */
	double chi2;
	int dof;	     /* cells after pooling, less one */
	double pdf_integral; /* the pdf over the sphere: 1, or P(valid) */
	long n_valid;
	long n_bad;	 /* non-finite or zero directions */
	long n_in_empty; /* samples in cells where the pdf integrates to 0 */
	long n_pdf_mismatch; /* |pdf_out - pdf(dir)| > 1e-3 * the larger */
	double max_pdf_rel_err;
	long n_pdf_evals; /* spent on the expected counts */
};

/* Draws n_samples (u1, u2) from PCG32(seed), bins the valid directions,
 * integrates pdf over each cell (nested adaptive Simpson in cos theta and
 * phi, so dω = dcos dphi; cells at a jump of the pdf and their neighbours
 * again from a finer start), pools cells with expected count below
 * RD_CHISQ_MIN_EXPECTED and returns the p-value of Pearson's statistic.
 * Supports thinner than ~1/256 of a cell (a light seen almost edge-on) may
 * be missed: that fails loudly (samples in empty cells, pdf_integral < 1),
 * never passes falsely; test such samplers in their own domain instead.
 * opts and res may be NULL; report (may be NULL) gets a one-line summary
 * with the worst cell. Not reentrant. */
double rd_chisq_sphere(int n_samples, rd_chisq_sample_fn sample,
		       rd_chisq_pdf_fn pdf, void *ctx, unsigned seed,
		       const struct rd_chisq_opts *opts,
		       struct rd_chisq_result *res, char *report,
		       size_t report_len);

/* Pearson's test on given cells: sorts them by expected count, pools the
 * smallest until each pooled cell expects >= min_expected, and returns the
 * p-value (0 when a cell with expected 0 has observations). chi2_out and
 * dof_out may be NULL. n <= RD_CHISQ_MAX_CELLS. Not reentrant. */
double rd_chisq_pooled(const double *expected, const long *observed, int n,
		       double min_expected, double *chi2_out, int *dof_out);

/* The regularised upper incomplete gamma function Q(a, x) = Γ(a, x) / Γ(a),
 * a > 0, x >= 0 (series below a + 1, Lentz's continued fraction above);
 * the chi-square p-value of statistic c with k dof is Q(k/2, c/2). */
double rd_chisq_gamma_q(double a, double x);

/* The per-test level of a binary that runs n_tests chi-square tests. */
double rd_chisq_alpha(int n_tests);

#endif
