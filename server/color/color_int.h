/* Internal to color/: inline exp and log for the per-pixel display
 * transforms, and the PQ curve built on them. color/ — not for other
 * modules (they use aces.h). */
#ifndef RD_COLOR_INT_H
#define RD_COLOR_INT_H

#include <math.h>
#include <stdint.h>
#include <string.h>

/* Why not libm: a pixel of the ACES transforms needs 12 to 18 exp/log,
 * and these inline, table-driven versions take about a third of the
 * instructions of libm's calls (counted with callgrind) and let the three
 * channels overlap. They are within 2 ulp of exp and log (relative for
 * exp, absolute for log) for the arguments used here, and give the same
 * bits on every machine: plain double arithmetic, whose accuracy does not
 * depend on FMA contraction.
 *
 * The tables hold correctly rounded values, made with Python's decimal
 * module at 50 digits: 2^(j/64), and 1/c and log c for centres c. */
static const double rd_color__exp2_table[64] = {
	0x1.0000000000000p+0, 0x1.02c9a3e778061p+0, 0x1.059b0d3158574p+0, 0x1.0874518759bc8p+0,
	0x1.0b5586cf9890fp+0, 0x1.0e3ec32d3d1a2p+0, 0x1.11301d0125b51p+0, 0x1.1429aaea92de0p+0,
	0x1.172b83c7d517bp+0, 0x1.1a35beb6fcb75p+0, 0x1.1d4873168b9aap+0, 0x1.2063b88628cd6p+0,
	0x1.2387a6e756238p+0, 0x1.26b4565e27cddp+0, 0x1.29e9df51fdee1p+0, 0x1.2d285a6e4030bp+0,
	0x1.306fe0a31b715p+0, 0x1.33c08b26416ffp+0, 0x1.371a7373aa9cbp+0, 0x1.3a7db34e59ff7p+0,
	0x1.3dea64c123422p+0, 0x1.4160a21f72e2ap+0, 0x1.44e086061892dp+0, 0x1.486a2b5c13cd0p+0,
	0x1.4bfdad5362a27p+0, 0x1.4f9b2769d2ca7p+0, 0x1.5342b569d4f82p+0, 0x1.56f4736b527dap+0,
	0x1.5ab07dd485429p+0, 0x1.5e76f15ad2148p+0, 0x1.6247eb03a5585p+0, 0x1.6623882552225p+0,
	0x1.6a09e667f3bcdp+0, 0x1.6dfb23c651a2fp+0, 0x1.71f75e8ec5f74p+0, 0x1.75feb564267c9p+0,
	0x1.7a11473eb0187p+0, 0x1.7e2f336cf4e62p+0, 0x1.82589994cce13p+0, 0x1.868d99b4492edp+0,
	0x1.8ace5422aa0dbp+0, 0x1.8f1ae99157736p+0, 0x1.93737b0cdc5e5p+0, 0x1.97d829fde4e50p+0,
	0x1.9c49182a3f090p+0, 0x1.a0c667b5de565p+0, 0x1.a5503b23e255dp+0, 0x1.a9e6b5579fdbfp+0,
	0x1.ae89f995ad3adp+0, 0x1.b33a2b84f15fbp+0, 0x1.b7f76f2fb5e47p+0, 0x1.bcc1e904bc1d2p+0,
	0x1.c199bdd85529cp+0, 0x1.c67f12e57d14bp+0, 0x1.cb720dcef9069p+0, 0x1.d072d4a07897cp+0,
	0x1.d5818dcfba487p+0, 0x1.da9e603db3285p+0, 0x1.dfc97337b9b5fp+0, 0x1.e502ee78b3ff6p+0,
	0x1.ea4afa2a490dap+0, 0x1.efa1bee615a27p+0, 0x1.f50765b6e4540p+0, 0x1.fa7c1819e90d8p+0,
};
/* For the 64ths of [1, 2) (i = the top 6 mantissa bits), taken as
 * [0.75, 1.5) (halved for i >= 32): the centre c, 1/c and log c */
static const double rd_color__log_table[64][3] = {
	{0x1.0200000000000p+0, 0x1.fc07f01fc07f0p-1, 0x1.fe02a6b106789p-8},
	{0x1.0600000000000p+0, 0x1.f44659e4a4271p-1, 0x1.7b91b07d5b11bp-6},
	{0x1.0a00000000000p+0, 0x1.ecc07b301ecc0p-1, 0x1.39e87b9febd60p-5},
	{0x1.0e00000000000p+0, 0x1.e573ac901e574p-1, 0x1.b42dd711971bfp-5},
	{0x1.1200000000000p+0, 0x1.de5d6e3f8868ap-1, 0x1.16536eea37ae1p-4},
	{0x1.1600000000000p+0, 0x1.d77b654b82c34p-1, 0x1.51b073f06183fp-4},
	{0x1.1a00000000000p+0, 0x1.d0cb58f6ec074p-1, 0x1.8c345d6319b21p-4},
	{0x1.1e00000000000p+0, 0x1.ca4b3055ee191p-1, 0x1.c5e548f5bc743p-4},
	{0x1.2200000000000p+0, 0x1.c3f8f01c3f8f0p-1, 0x1.fec9131dbeabbp-4},
	{0x1.2600000000000p+0, 0x1.bdd2b899406f7p-1, 0x1.1b72ad52f67a0p-3},
	{0x1.2a00000000000p+0, 0x1.b7d6c3dda338bp-1, 0x1.371fc201e8f74p-3},
	{0x1.2e00000000000p+0, 0x1.b2036406c80d9p-1, 0x1.526e5e3a1b438p-3},
	{0x1.3200000000000p+0, 0x1.ac5701ac5701bp-1, 0x1.6d60fe719d21dp-3},
	{0x1.3600000000000p+0, 0x1.a6d01a6d01a6dp-1, 0x1.87fa06520c911p-3},
	{0x1.3a00000000000p+0, 0x1.a16d3f97a4b02p-1, 0x1.a23bc1fe2b563p-3},
	{0x1.3e00000000000p+0, 0x1.9c2d14ee4a102p-1, 0x1.bc286742d8cd6p-3},
	{0x1.4200000000000p+0, 0x1.970e4f80cb872p-1, 0x1.d5c216b4fbb91p-3},
	{0x1.4600000000000p+0, 0x1.920fb49d0e229p-1, 0x1.ef0adcbdc5936p-3},
	{0x1.4a00000000000p+0, 0x1.8d3018d3018d3p-1, 0x1.0402594b4d041p-2},
	{0x1.4e00000000000p+0, 0x1.886e5f0abb04ap-1, 0x1.1058bf9ae4ad5p-2},
	{0x1.5200000000000p+0, 0x1.83c977ab2beddp-1, 0x1.1c898c16999fbp-2},
	{0x1.5600000000000p+0, 0x1.7f405fd017f40p-1, 0x1.2895a13de86a3p-2},
	{0x1.5a00000000000p+0, 0x1.7ad2208e0ecc3p-1, 0x1.347dd9a987d55p-2},
	{0x1.5e00000000000p+0, 0x1.767dce434a9b1p-1, 0x1.404308686a7e4p-2},
	{0x1.6200000000000p+0, 0x1.724287f46debcp-1, 0x1.4be5f957778a1p-2},
	{0x1.6600000000000p+0, 0x1.6e1f76b4337c7p-1, 0x1.5767717455a6cp-2},
	{0x1.6a00000000000p+0, 0x1.6a13cd1537290p-1, 0x1.62c82f2b9c795p-2},
	{0x1.6e00000000000p+0, 0x1.661ec6a5122f9p-1, 0x1.6e08eaa2ba1e4p-2},
	{0x1.7200000000000p+0, 0x1.623fa77016240p-1, 0x1.792a55fdd47a2p-2},
	{0x1.7600000000000p+0, 0x1.5e75bb8d015e7p-1, 0x1.842d1da1e8b17p-2},
	{0x1.7a00000000000p+0, 0x1.5ac056b015ac0p-1, 0x1.8f11e873662c7p-2},
	{0x1.7e00000000000p+0, 0x1.571ed3c506b3ap-1, 0x1.99d958117e08bp-2},
	{0x1.8200000000000p-1, 0x1.5390948f40febp+0, -0x1.214456d0eb8d4p-2},
	{0x1.8600000000000p-1, 0x1.5015015015015p+0, -0x1.16b5ccbacfb73p-2},
	{0x1.8a00000000000p-1, 0x1.4cab88725af6ep+0, -0x1.0c42d676162e3p-2},
	{0x1.8e00000000000p-1, 0x1.49539e3b2d067p+0, -0x1.01eae5626c691p-2},
	{0x1.9200000000000p-1, 0x1.460cbc7f5cf9ap+0, -0x1.ef5ade4dcffe6p-3},
	{0x1.9600000000000p-1, 0x1.42d6625d51f87p+0, -0x1.db13db0d48940p-3},
	{0x1.9a00000000000p-1, 0x1.3fb013fb013fbp+0, -0x1.c6ffbc6f00f71p-3},
	{0x1.9e00000000000p-1, 0x1.3c995a47babe7p+0, -0x1.b31d8575bce3dp-3},
	{0x1.a200000000000p-1, 0x1.3991c2c187f63p+0, -0x1.9f6c407089664p-3},
	{0x1.a600000000000p-1, 0x1.3698df3de0748p+0, -0x1.8beafeb38fe8cp-3},
	{0x1.aa00000000000p-1, 0x1.33ae45b57bcb2p+0, -0x1.7898d85444c73p-3},
	{0x1.ae00000000000p-1, 0x1.30d190130d190p+0, -0x1.6574ebe8c133ap-3},
	{0x1.b200000000000p-1, 0x1.2e025c04b8097p+0, -0x1.527e5e4a1b58dp-3},
	{0x1.b600000000000p-1, 0x1.2b404ad012b40p+0, -0x1.3fb45a59928ccp-3},
	{0x1.ba00000000000p-1, 0x1.288b01288b013p+0, -0x1.2d1610c86813ap-3},
	{0x1.be00000000000p-1, 0x1.25e22708092f1p+0, -0x1.1aa2b7e23f72ap-3},
	{0x1.c200000000000p-1, 0x1.23456789abcdfp+0, -0x1.08598b59e3a07p-3},
	{0x1.c600000000000p-1, 0x1.20b470c67c0d9p+0, -0x1.ec739830a1120p-4},
	{0x1.ca00000000000p-1, 0x1.1e2ef3b3fb874p+0, -0x1.c885801bc4b23p-4},
	{0x1.ce00000000000p-1, 0x1.1bb4a4046ed29p+0, -0x1.a4e7640b1bc38p-4},
	{0x1.d200000000000p-1, 0x1.19453808ca29cp+0, -0x1.8197e2f40e3f0p-4},
	{0x1.d600000000000p-1, 0x1.16e0689427379p+0, -0x1.5e95a4d9791cbp-4},
	{0x1.da00000000000p-1, 0x1.1485f0e0acd3bp+0, -0x1.3bdf5a7d1ee64p-4},
	{0x1.de00000000000p-1, 0x1.12358e75d3033p+0, -0x1.1973bd1465567p-4},
	{0x1.e200000000000p-1, 0x1.0fef010fef011p+0, -0x1.eea31c006b87cp-5},
	{0x1.e600000000000p-1, 0x1.0db20a88f4696p+0, -0x1.aaef2d0fb10fcp-5},
	{0x1.ea00000000000p-1, 0x1.0b7e6ec259dc8p+0, -0x1.67c94f2d4bb58p-5},
	{0x1.ee00000000000p-1, 0x1.0953f39010954p+0, -0x1.252f32f8d183fp-5},
	{0x1.f200000000000p-1, 0x1.073260a47f7c6p+0, -0x1.c63d2ec14aaf2p-6},
	{0x1.f600000000000p-1, 0x1.05197f7d73404p+0, -0x1.432a925980cc1p-6},
	{0x1.fa00000000000p-1, 0x1.03091b51f5e1ap+0, -0x1.82448a388a2aap-7},
	{0x1.fe00000000000p-1, 0x1.0101010101010p+0, -0x1.0080559588b35p-8},
};

/* exp(x): 0 for x < -708 (and NaN), +inf for x > 709. */
static inline double rd_color__exp(double x)
{
	/* ln2/64 split so that k * hi is exact for |k| < 2^21 */
	static const double ln2_64_hi = 0x1.62e42fee00000p-7, ln2_64_lo = 0x1.a39ef35793c76p-39;
	double kd, r, r2, p, scale;
	int64_t k, j;
	uint64_t bits;

	if (!(x > -708.0))
		return 0.0;
	if (x > 709.0)
		return INFINITY;
	/* x = (64 e + j) ln2/64 + r with |r| <= ln2/128 */
	kd = x * (64.0 / M_LN2) + 0x1.8p52;
	memcpy(&bits, &kd, sizeof(bits));
	k = (int64_t)(int32_t)(uint32_t)bits;
	kd -= 0x1.8p52;
	r = (x - kd * ln2_64_hi) - kd * ln2_64_lo;
	j = k & 63;
	/* e^r - 1 to r^5 (error < 4e-17 for |r| <= 0.0055) */
	r2 = r * r;
	p = r + r2 * ((1.0 / 2 + r * (1.0 / 6)) + r2 * (1.0 / 24 + r * (1.0 / 120)));
	/* times 2^e, e = (k - j) / 64 = k >> 6 (an arithmetic shift) in
	 * -1022..1023 here */
	bits = (uint64_t)((k >> 6) + 1023) << 52;
	memcpy(&scale, &bits, sizeof(scale));
	return (rd_color__exp2_table[j] + rd_color__exp2_table[j] * p) * scale;
}

/* log(x): -inf for 0, NaN for negatives and NaN, +inf for +inf. */
static inline double rd_color__log(double x)
{
	static const double ln2_hi = 0x1.62e42fee00000p-1, ln2_lo = 0x1.a39ef35793c76p-33;
	double m, r, r2, r4, p;
	uint64_t bits;
	int e = 0, i;

	if (!(x >= 0x1p-1022 && x < INFINITY)) {
		if (!(x > 0))
			return x == 0 ? -INFINITY : NAN;
		if (x == INFINITY)
			return INFINITY;
		x *= 0x1p54; /* subnormal: make it normal */
		e = -54;
	}
	memcpy(&bits, &x, sizeof(bits));
	i = (int)(bits >> 46) & 63;
	/* m in [0.75, 1.5), so that x near 1 has e = 0 and no cancellation:
	 * the upper half of [1, 2) (i >= 32) is taken as m / 2 */
	e += (int)(bits >> 52) - 1023 + (i >> 5);
	bits = (bits & 0x000fffffffffffffULL) | ((uint64_t)(0x3ff - (i >> 5)) << 52);
	memcpy(&m, &bits, sizeof(m));
	/* m = c (1 + r): m - c is exact, |r| <= 1/128 */
	r = (m - rd_color__log_table[i][0]) * rd_color__log_table[i][1];
	/* log(1 + r) to r^7 (error < 2e-18) */
	r2 = r * r;
	r4 = r2 * r2;
	p = r + r2 * ((-1.0 / 2 + r * (1.0 / 3)) + r2 * (-1.0 / 4 + r * (1.0 / 5)) +
		      r4 * (-1.0 / 6 + r * (1.0 / 7)));
	return e * ln2_hi + ((rd_color__log_table[i][2] + p) + e * ln2_lo);
}

/* SMPTE ST 2084 constants (ACESlib.Utilities_Color pq_*) */
#define RD_COLOR_PQ_M1 (2610.0 / 4096.0 / 4.0) /* 0.1593017578125 */
#define RD_COLOR_PQ_M2 (2523.0 / 4096.0 * 128.0) /* 78.84375 */
#define RD_COLOR_PQ_C1 (3424.0 / 4096.0)         /* 0.8359375 */
#define RD_COLOR_PQ_C2 (2413.0 / 4096.0 * 32.0)  /* 18.8515625 */
#define RD_COLOR_PQ_C3 (2392.0 / 4096.0 * 32.0)  /* 18.6875 */
#define RD_COLOR_PQ_PEAK 10000.0                  /* cd/m^2 at signal 1 */

/* Y_2_ST2084 for nits >= 0 (the callers clamp): x^m as exp(m log x) */
static inline double rd_color__pq_encode(double nits)
{
	double lm = rd_color__exp(RD_COLOR_PQ_M1 * rd_color__log(nits / RD_COLOR_PQ_PEAK));

	return rd_color__exp(RD_COLOR_PQ_M2 * rd_color__log((RD_COLOR_PQ_C1 + RD_COLOR_PQ_C2 * lm) /
							    (1.0 + RD_COLOR_PQ_C3 * lm)));
}

#endif
