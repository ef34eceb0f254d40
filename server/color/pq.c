/* SMPTE ST 2084 (PQ) inverse EOTF and EOTF in double. color/ — constants and
 * formulas of aces-dev lib/ACESlib.Utilities_Color.ctl (Y_2_ST2084,
 * ST2084_2_Y), the same as SMPTE ST 2084:2014 section 5. */
#include <math.h>

#include "aces.h"
#include "color_int.h"

double rd_pq_encode(double nits)
{
	if (!(nits > 0))
		nits = 0;
	return rd_color__pq_encode(nits);
}

double rd_pq_decode(double signal)
{
	double np, l;

	if (!(signal > 0))
		signal = 0;
	if (signal > 1)
		signal = 1;
	np = pow(signal, 1.0 / RD_COLOR_PQ_M2);
	l = np - RD_COLOR_PQ_C1;
	if (l < 0)
		l = 0;
	/* np <= 1 here, so the denominator is at least c2 - c3 = 0.164 */
	return RD_COLOR_PQ_PEAK * pow(l / (RD_COLOR_PQ_C2 - RD_COLOR_PQ_C3 * np), 1.0 / RD_COLOR_PQ_M1);
}
