/* The frame LUT against the analytic ACES transforms it was baked from:
 * error on random colours over the LUT's domain, grey ramps, the ends of
 * the domain. */
#include "../test.h"

#include "color/lut3d.h"
#include "core/rng.h"

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

/* Max, 99th percentile and mean absolute error over `count` colours:
 * intensities log-uniform over 2^-14 .. 2^14 (exposed scene values around
 * mid grey 0.18), channels independently within `spread` stops of each
 * other (4: saturated colours at the gamut's edge included). */
static void error_of(const struct rd_lut3d *l, int count, double spread, double *max_err,
		     double *p99, double *mean_err)
{
	static double errs[3 * 20000];
	struct rd_pcg32 g;
	double mx = 0, sum = 0;
	int n = 0;
	rd_pcg32_seed(&g, 42, 7);
	for (int i = 0; i < count && i < 20000; i++) {
		double base = ldexp(1.0, -14) * pow(2.0, 28.0 * rd_pcg32_unit(&g));
		double in[3], ref[3];
		float fin[3], out[3];
		for (int c = 0; c < 3; c++) {
			in[c] = base * pow(2.0, -spread * rd_pcg32_unit(&g));
			fin[c] = (float)in[c];
			in[c] = fin[c];
		}
		rd_aces_apply(&l->aces, in, ref);
		rd_lut3d_apply(l, fin, out);
		for (int c = 0; c < 3; c++) {
			double e = fabs(out[c] - ref[c]);
			if (e > mx)
				mx = e;
			sum += e;
			errs[n++] = e;
		}
	}
	qsort(errs, (size_t)n, sizeof(double), cmp_double);
	*max_err = mx;
	*p99 = errs[(size_t)(0.99 * n)];
	*mean_err = sum / n;
}

static void lut_matches_analytic(void)
{
	static const enum rd_display ds[] = {RD_DISPLAY_SDR_SRGB, RD_DISPLAY_SDR_REC709,
					     RD_DISPLAY_HDR10_1000, RD_DISPLAY_HDR10_4000,
					     RD_DISPLAY_P3D65_PQ_1000};
	for (size_t k = 0; k < sizeof(ds) / sizeof(ds[0]); k++) {
		struct rd_display_params p;
		struct rd_aces a;
		struct rd_lut3d l;
		struct rd_error err;
		double mx, mean;
		rd_display_params_default(ds[k], &p);
		CHECK(rd_aces_init(&a, RD_SPACE_REC709, &p, &err) == RD_OK);
		CHECK(rd_lut3d_build(&l, &a, RD_LUT3D_SIZE, &err) == RD_OK);
		if (!l.node)
			continue;
		double p99, mx1, p991, mean1;
		error_of(&l, 20000, 4.0, &mx, &p99, &mean);
		error_of(&l, 20000, 1.0, &mx1, &p991, &mean1);
		printf("  %-14s 65^3 LUT vs analytic (signal): saturated max %.1e p99 %.1e mean %.1e;"
		       " within a stop max %.1e p99 %.1e mean %.1e\n",
		       rd_display_name(ds[k]), mx, p99, mean, mx1, p991, mean1);
		/* Measured (this build): means 3.5e-4 .. 5.4e-4 (a seventh of an
		 * 8-bit step), p99 under 1/255, and the worst errors, 0.004 (PQ)
		 * to 0.046 (BT.1886), at saturated colours whose darkest channel
		 * the display clips: the grid straddles the kink. Bounds at about
		 * twice the measurements; a wrong node order or shaper gives
		 * errors of 0.1 and more. */
		CHECK(mean < 1.2e-3);
		CHECK(p99 < 2.0 / 255);
		CHECK(mx < 0.1);
		CHECK(mean1 < 1.2e-3);
		/* black reads the first node, 2^-17 (a 1e-6 of mid grey): within
		 * 5e-4 of black's signal (half a 10-bit PQ step, 2e-4 cd/m^2);
		 * beyond the top stays at the top */
		float z[3] = {0, 0, 0}, big[3] = {1e9f, 1e9f, 1e9f}, out[3], top[3];
		double dz[3] = {0, 0, 0}, ref[3];
		rd_lut3d_apply(&l, z, out);
		rd_aces_apply(&a, dz, ref);
		CHECK_NEAR(out[1], ref[1], 5e-4);
		rd_lut3d_apply(&l, big, out);
		float hi = ldexpf(1.0f, RD_LUT3D_LOG2_HI);
		float hv[3] = {hi, hi, hi};
		rd_lut3d_apply(&l, hv, top);
		CHECK(out[1] == top[1]);
		rd_lut3d_release(&l);
	}
}

/* Grid nodes are exact: the shaper maps a node's value to its index. */
static void nodes_are_exact(void)
{
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_lut3d l;
	rd_display_params_default(RD_DISPLAY_SDR_SRGB, &p);
	CHECK(rd_aces_init(&a, RD_SPACE_ACESCG, &p, NULL) == RD_OK);
	CHECK(rd_lut3d_build(&l, &a, 17, NULL) == RD_OK);
	for (int i = 0; i < 17; i++) {
		float v = rd_lut3d_node_value(&l, i);
		CHECK_NEAR(rd_lut3d__coord(&l, v), i, 1e-3);
		float in[3] = {v, v, v}, out[3];
		double din[3] = {v, v, v}, ref[3];
		rd_lut3d_apply(&l, in, out);
		rd_aces_apply(&a, din, ref);
		CHECK_NEAR(out[0], ref[0], 1e-6);
	}
	CHECK(rd_lut3d_node_value(&l, 0) == ldexpf(1.0f, RD_LUT3D_LOG2_LO));
	CHECK(rd_lut3d_node_value(&l, 16) == ldexpf(1.0f, RD_LUT3D_LOG2_HI));
	rd_lut3d_release(&l);
	CHECK(rd_lut3d_init(&l, &a, 1, NULL) == RD_ERR_INPUT);
}

int main(void)
{
	RUN(nodes_are_exact);
	RUN(lut_matches_analytic);
	TEST_MAIN_END();
}
