/* Chi-square tests of direction samplers against their pdfs: bin samples on
 * a (cos theta, phi) grid, integrate the pdf over each cell, pool, Pearson.
 * tests/ — linked into every test binary, so no main. */
#include "lib_chisq.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/rng.h"

#define PI_D 3.14159265358979323846

/* Cell integration: nested adaptive Simpson. The tolerances are absolute
 * per subinterval (not halved on each split), so a jump in the pdf (a
 * light's outline, the horizon) is refined to max_depth and no further:
 * 2^-26 of a cell's phi width is ~1e-9 rad, finer than a float direction.
 * Adaptivity cannot see what falls between its first points, so some cells
 * are integrated again from a finer start (the sharp tip of a light seen at
 * a grazing angle pokes ~1/200 of a cell into the next one): cells with a
 * jump and their neighbours, repeated while that finds new jumps, and cells
 * where a sample met a positive pdf but the integration saw none. A jump is
 * a leaf of an inner integral narrower than 2^-12 of the cell whose values
 * still differ by 1e-3 of the cell's largest: a continuous pdf, kinks
 * included, changes less over so short a step. Supports thinner than ~1/256
 * of a cell can still be missed; that shows as samples in empty cells (and
 * p = 0), never as a false pass. */
#define EPS_INNER 1e-10
#define EPS_OUTER 1e-10
#define MIN_DEPTH 2
#define MIN_DEPTH_EDGE_INNER 6
#define MIN_DEPTH_EDGE_OUTER 4
#define JUMP_DEPTH 12
#define MAX_REFINE_PASSES 64
#define MAX_DEPTH_INNER 26
#define MAX_DEPTH_OUTER 20

struct integ {
	rd_chisq_pdf_fn pdf;
	void *ctx;
	double t[3], b[3], n[3]; /* the grid's frame */
	double c;		 /* cos theta of the inner integral */
	double pa, pb;		 /* its phi range */
	int min_depth_inner, min_depth_outer;
	double vmax;	  /* the largest pdf value seen in this cell */
	double tiny_step; /* the largest change over an inner leaf < 2^-12 */
	long evals;
};

typedef double (*integrand)(struct integ *it, double x);

static double inner_f(struct integ *it, double phi);

static double simpson_rec(struct integ *it, integrand f, double a, double b,
			  double fa, double fm, double fb, double whole,
			  double eps, int depth, int min_depth, int max_depth)
{
	double m = 0.5 * (a + b), lm = 0.5 * (a + m), rm = 0.5 * (m + b);
	double flm = f(it, lm), frm = f(it, rm);
	double left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
	double right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
	double delta = left + right - whole;

	if (depth >= max_depth ||
	    (depth >= min_depth && fabs(delta) <= 15.0 * eps)) {
		if (f == inner_f && depth >= JUMP_DEPTH) {
			double hi =
			    fmax(fmax(fmax(fa, flm), fmax(fm, frm)), fb);
			double lo =
			    fmin(fmin(fmin(fa, flm), fmin(fm, frm)), fb);

			it->tiny_step = fmax(it->tiny_step, hi - lo);
		}
		return left + right + delta / 15.0;
	}
	return simpson_rec(it, f, a, m, fa, flm, fm, left, eps, depth + 1,
			   min_depth, max_depth) +
	       simpson_rec(it, f, m, b, fm, frm, fb, right, eps, depth + 1,
			   min_depth, max_depth);
}

static double simpson(struct integ *it, integrand f, double a, double b,
		      double eps, int min_depth, int max_depth)
{
	double fa = f(it, a), fm = f(it, 0.5 * (a + b)), fb = f(it, b);
	double whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);

	return simpson_rec(it, f, a, b, fa, fm, fb, whole, eps, 0, min_depth,
			   max_depth);
}

static double pdf_at(struct integ *it, double c, double phi)
{
	double s = sqrt(fmax((1.0 - c) * (1.0 + c), 0.0));
	double lx = s * cos(phi), ly = s * sin(phi);
	rd_vec3 d =
	    rd_v3((float)(lx * it->t[0] + ly * it->b[0] + c * it->n[0]),
		  (float)(lx * it->t[1] + ly * it->b[1] + c * it->n[1]),
		  (float)(lx * it->t[2] + ly * it->b[2] + c * it->n[2]));

	double v;

	it->evals++;
	v = it->pdf(it->ctx, d);
	it->vmax = fmax(it->vmax, v);
	return v;
}

static double inner_f(struct integ *it, double phi)
{
	return pdf_at(it, it->c, phi);
}

static double outer_f(struct integ *it, double c)
{
	it->c = c;
	return simpson(it, inner_f, it->pa, it->pb, EPS_INNER,
		       it->min_depth_inner, MAX_DEPTH_INNER);
}

/* Grid geometry */
struct grid {
	int nt, np, cap;
	double cap_cos;
};

static void ring_bounds(const struct grid *g, int r, double *lo, double *hi)
{
	if (!g->cap) {
		*lo = -1.0 + 2.0 * r / g->nt;
		*hi = r + 1 == g->nt ? 1.0 : -1.0 + 2.0 * (r + 1) / g->nt;
		return;
	}
	if (r == 0) {
		*lo = -1.0;
		*hi = g->cap_cos;
		return;
	}
	*lo = g->cap_cos + (1.0 - g->cap_cos) * (r - 1) / (g->nt - 1);
	*hi = r + 1 == g->nt
		  ? 1.0
		  : g->cap_cos + (1.0 - g->cap_cos) * r / (g->nt - 1);
}

static int cell_of(const struct grid *g, double c, double phi)
{
	int r, k;

	if (!g->cap) {
		r = (int)floor((c + 1.0) * 0.5 * g->nt);
	} else if (c < g->cap_cos) {
		r = 0;
	} else {
		r = 1 + (int)floor((c - g->cap_cos) / (1.0 - g->cap_cos) *
				   (g->nt - 1));
		if (r < 1)
			r = 1;
	}
	if (r < 0)
		r = 0;
	if (r > g->nt - 1)
		r = g->nt - 1;
	if (phi < 0.0)
		phi += 2.0 * PI_D;
	k = (int)floor(phi / (2.0 * PI_D) * g->np);
	if (k < 0)
		k = 0;
	if (k > g->np - 1)
		k = g->np - 1;
	return r * g->np + k;
}

static double cell_expected[RD_CHISQ_MAX_CELLS];
static long cell_observed[RD_CHISQ_MAX_CELLS];
static unsigned char cell_flags[RD_CHISQ_MAX_CELLS];

enum {
	CELL_JUMP = 1,	/* the pdf jumps inside */
	CELL_BLIND = 2, /* the integration saw no positive value */
	CELL_SEEN = 4,	/* a sample in it met a positive pdf */
	CELL_FINE = 8,	/* integrated from the finer start */
	CELL_TODO = 16,
};

/* The probability of cell (r, k); updates its JUMP, BLIND and FINE flags */
static double cell_integrate(struct integ *it, const struct grid *g, int r,
			     int k, int fine)
{
	unsigned char *fl = &cell_flags[r * g->np + k];
	double clo, chi, pr;

	ring_bounds(g, r, &clo, &chi);
	it->pa = 2.0 * PI_D * k / g->np;
	it->pb = 2.0 * PI_D * (k + 1) / g->np;
	it->min_depth_inner = fine ? MIN_DEPTH_EDGE_INNER : MIN_DEPTH;
	it->min_depth_outer = fine ? MIN_DEPTH_EDGE_OUTER : MIN_DEPTH;
	it->vmax = 0.0;
	it->tiny_step = 0.0;
	pr = simpson(it, outer_f, clo, chi, EPS_OUTER, it->min_depth_outer,
		     MAX_DEPTH_OUTER);
	*fl &= (unsigned char)~(CELL_JUMP | CELL_BLIND);
	if (it->tiny_step > 1e-3 * it->vmax)
		*fl |= CELL_JUMP;
	if (!(it->vmax > 0.0))
		*fl |= CELL_BLIND;
	if (fine)
		*fl |= CELL_FINE;
	return pr;
}

/* Whether cell (r, k) or one of its eight neighbours has a jump */
static int near_jump(const struct grid *g, int r, int k)
{
	int dr, dk;

	for (dr = -1; dr <= 1; dr++)
		for (dk = -1; dk <= 1; dk++) {
			int rr = r + dr, kk = (k + dk + g->np) % g->np;

			if (rr >= 0 && rr < g->nt &&
			    (cell_flags[rr * g->np + kk] & CELL_JUMP))
				return 1;
		}
	return 0;
}

/* Every cell's probability into cell_expected */
static void integrate_cells(struct integ *it, const struct grid *g)
{
	int r, k, pass;

	for (r = 0; r < g->nt; r++)
		for (k = 0; k < g->np; k++)
			cell_expected[r * g->np + k] =
			    cell_integrate(it, g, r, k, 0);
	for (pass = 0; pass < MAX_REFINE_PASSES; pass++) {
		int todo = 0;

		for (r = 0; r < g->nt; r++)
			for (k = 0; k < g->np; k++) {
				unsigned char *fl = &cell_flags[r * g->np + k];

				if (*fl & CELL_FINE)
					continue;
				if (near_jump(g, r, k) ||
				    ((*fl & CELL_SEEN) && (*fl & CELL_BLIND))) {
					*fl |= CELL_TODO;
					todo++;
				}
			}
		if (!todo)
			break;
		for (r = 0; r < g->nt; r++)
			for (k = 0; k < g->np; k++) {
				unsigned char *fl = &cell_flags[r * g->np + k];

				if (!(*fl & CELL_TODO))
					continue;
				*fl &= (unsigned char)~CELL_TODO;
				cell_expected[r * g->np + k] =
				    cell_integrate(it, g, r, k, 1);
			}
	}
}

double rd_chisq_sphere(int n_samples, rd_chisq_sample_fn sample,
		       rd_chisq_pdf_fn pdf, void *ctx, unsigned seed,
		       const struct rd_chisq_opts *opts,
		       struct rd_chisq_result *res, char *report,
		       size_t report_len)
{
	struct rd_chisq_opts o = {0};
	struct rd_chisq_result rr = {0};
	struct grid g;
	struct integ it = {0};
	struct rd_pcg32 rng;
	rd_vec3 axis, tt, bb;
	double chi2 = 0.0, worst = -1.0;
	int i, dof = 0, ncell, worst_cell = -1;

	if (opts)
		o = *opts;
	g.nt = o.n_theta > 0 ? o.n_theta : 32;
	g.np = o.n_phi > 0 ? o.n_phi : 64;
	g.cap = o.cap;
	g.cap_cos = o.cap_cos;
	ncell = g.nt * g.np;
	if (ncell > RD_CHISQ_MAX_CELLS || n_samples <= 0 || !sample || !pdf ||
	    (g.cap && (!(g.cap_cos > -1.0 && g.cap_cos < 1.0) || g.nt < 2))) {
		if (report && report_len)
			snprintf(report, report_len, "chisq: bad arguments");
		if (res)
			*res = rr;
		return 0.0;
	}
	axis = rd_v3_len(o.axis) > 0.0f ? rd_v3_norm(o.axis) : rd_v3(0, 0, 1);
	rd_v3_basis(axis, &tt, &bb);
	it.pdf = pdf;
	it.ctx = ctx;
	it.t[0] = tt.x, it.t[1] = tt.y, it.t[2] = tt.z;
	it.b[0] = bb.x, it.b[1] = bb.y, it.b[2] = bb.z;
	it.n[0] = axis.x, it.n[1] = axis.y, it.n[2] = axis.z;

	/* Sample and bin */
	for (i = 0; i < ncell; i++) {
		cell_observed[i] = 0;
		cell_flags[i] = 0;
	}
	rd_pcg32_seed(&rng, seed, 0x5eedc415u);
	for (i = 0; i < n_samples; i++) {
		float u1 = rd_pcg32_unit(&rng), u2 = rd_pcg32_unit(&rng);
		float pdf_s = -1.0f;
		int valid = 1;
		rd_vec3 d = sample(ctx, u1, u2, &pdf_s, &valid);
		double dx, dy, dz, len, lx, ly, lz, pd;
		int cell;

		if (!valid)
			continue;
		dx = d.x, dy = d.y, dz = d.z;
		len = sqrt(dx * dx + dy * dy + dz * dz);
		if (!rd_v3_finite(d) || !(len > 0.0) || !isfinite(len)) {
			rr.n_bad++;
			continue;
		}
		dx /= len, dy /= len, dz /= len;
		lx = dx * it.t[0] + dy * it.t[1] + dz * it.t[2];
		ly = dx * it.b[0] + dy * it.b[1] + dz * it.b[2];
		lz = dx * it.n[0] + dy * it.n[1] + dz * it.n[2];
		cell = cell_of(&g, fmin(fmax(lz, -1.0), 1.0), atan2(ly, lx));
		cell_observed[cell]++;
		rr.n_valid++;
		pd = pdf(ctx, rd_v3((float)dx, (float)dy, (float)dz));
		if (pd > 0.0)
			cell_flags[cell] |= CELL_SEEN;
		if (pdf_s >= 0.0f) {
			double err = fabs(pdf_s - pd);
			double rel = err == 0.0 ? 0.0 : err / fmax(pd, pdf_s);

			if (rel > 1e-3)
				rr.n_pdf_mismatch++;
			if (rel > rr.max_pdf_rel_err)
				rr.max_pdf_rel_err = rel;
		}
	}

	/* Expected counts: the pdf over each cell (dω = dcos dphi) */
	integrate_cells(&it, &g);
	for (i = 0; i < ncell; i++) {
		rr.pdf_integral += cell_expected[i];
		cell_expected[i] *= n_samples;
	}
	rr.n_pdf_evals = it.evals;

	/* Statistic */
	rr.p_value = rd_chisq_pooled(cell_expected, cell_observed, ncell,
				     RD_CHISQ_MIN_EXPECTED, &chi2, &dof);
	for (i = 0; i < ncell; i++) {
		double e = cell_expected[i], dev;

		if (!(e > 0.0)) {
			rr.n_in_empty += cell_observed[i];
			continue;
		}
		if (e < RD_CHISQ_MIN_EXPECTED)
			continue;
		dev = fabs((double)cell_observed[i] - e) / sqrt(e);
		if (dev > worst) {
			worst = dev;
			worst_cell = i;
		}
	}
	if (rr.n_bad > 0 || rr.n_in_empty > 0)
		rr.p_value = 0.0;
	rr.chi2 = chi2;
	rr.dof = dof;

	if (report && report_len) {
		int wr = worst_cell < 0 ? -1 : worst_cell / g.np;
		int wk = worst_cell < 0 ? -1 : worst_cell % g.np;

		snprintf(report, report_len,
			 "p %.4g, chi2 %.1f, dof %d; valid %ld/%d, pdf "
			 "integral %.7f, pdf mismatches %ld (max rel %.2g), "
			 "non-finite %ld, in empty cells %ld; worst cell "
			 "(%d,%d) obs %ld exp %.1f; %ld pdf evals",
			 rr.p_value, chi2, dof, rr.n_valid, n_samples,
			 rr.pdf_integral, rr.n_pdf_mismatch, rr.max_pdf_rel_err,
			 rr.n_bad, rr.n_in_empty, wr, wk,
			 worst_cell < 0 ? 0L : cell_observed[worst_cell],
			 worst_cell < 0 ? 0.0 : cell_expected[worst_cell],
			 rr.n_pdf_evals);
	}
	if (res)
		*res = rr;
	return rr.p_value;
}

struct cell {
	double e;
	long o;
};

static struct cell pool_cells[RD_CHISQ_MAX_CELLS];

static int cell_cmp(const void *a, const void *b)
{
	double ea = ((const struct cell *)a)->e,
	       eb = ((const struct cell *)b)->e;

	return (ea > eb) - (ea < eb);
}

double rd_chisq_pooled(const double *expected, const long *observed, int n,
		       double min_expected, double *chi2_out, int *dof_out)
{
	double chi2 = 0.0, pe = 0.0, last_e = 0.0, p;
	long po = 0, last_o = 0;
	int i, cells = 0, empty_hit = 0, dof;

	if (n > RD_CHISQ_MAX_CELLS)
		n = RD_CHISQ_MAX_CELLS;
	for (i = 0; i < n; i++) {
		pool_cells[i].e = expected[i];
		pool_cells[i].o = observed[i];
	}
	qsort(pool_cells, (size_t)(n > 0 ? n : 0), sizeof(pool_cells[0]),
	      cell_cmp);

	/* Pool from the smallest expectation up */
	for (i = 0; i < n; i++) {
		double e = pool_cells[i].e;

		if (!(e > 0.0)) {
			empty_hit |= pool_cells[i].o > 0;
			continue;
		}
		pe += e;
		po += pool_cells[i].o;
		if (pe >= min_expected) {
			chi2 += ((double)po - pe) * ((double)po - pe) / pe;
			last_e = pe;
			last_o = po;
			cells++;
			pe = 0.0;
			po = 0;
		}
	}
	if (pe > 0.0) {
		/* A remainder below min_expected joins the last pooled cell */
		if (cells > 0) {
			chi2 -= ((double)last_o - last_e) *
				((double)last_o - last_e) / last_e;
			last_e += pe;
			last_o += po;
			chi2 += ((double)last_o - last_e) *
				((double)last_o - last_e) / last_e;
		} else {
			chi2 = ((double)po - pe) * ((double)po - pe) / pe;
			cells = 1;
		}
	}
	dof = cells - 1;
	if (chi2_out)
		*chi2_out = chi2;
	if (dof_out)
		*dof_out = dof;
	if (empty_hit)
		return 0.0;
	if (dof < 1)
		return 1.0;
	p = rd_chisq_gamma_q(0.5 * dof, 0.5 * chi2);
	return p;
}

/* P(a, x) by its power series (x < a + 1) */
static double gamma_p_series(double a, double x)
{
	double ap = a, del = 1.0 / a, sum = del;
	int i;

	for (i = 0; i < 100000; i++) {
		ap += 1.0;
		del *= x / ap;
		sum += del;
		if (fabs(del) < fabs(sum) * 1e-16)
			break;
	}
	return sum * exp(-x + a * log(x) - lgamma(a));
}

/* Q(a, x) by its continued fraction, modified Lentz (x >= a + 1) */
static double gamma_q_cf(double a, double x)
{
	const double tiny = 1e-300;
	double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
	int i;

	for (i = 1; i < 100000; i++) {
		double an = -i * (i - a), del;

		b += 2.0;
		d = an * d + b;
		if (fabs(d) < tiny)
			d = tiny;
		c = b + an / c;
		if (fabs(c) < tiny)
			c = tiny;
		d = 1.0 / d;
		del = d * c;
		h *= del;
		if (fabs(del - 1.0) < 1e-16)
			break;
	}
	return exp(-x + a * log(x) - lgamma(a)) * h;
}

double rd_chisq_gamma_q(double a, double x)
{
	if (!(a > 0.0) || isnan(x))
		return NAN;
	if (x <= 0.0)
		return 1.0;
	if (isinf(x))
		return 0.0;
	if (x < a + 1.0)
		return fmax(0.0, 1.0 - gamma_p_series(a, x));
	return gamma_q_cf(a, x);
}

double rd_chisq_alpha(int n_tests)
{
	return RD_CHISQ_SUITE_ALPHA / (n_tests > 0 ? n_tests : 1);
}
