/* Unit tests for color/hdrmeta.c: CTA-861.3 light levels of synthetic
 * frames and sequences, the integer units of PNG and HDMI/DXGI against the
 * published examples (shared/notes/color.md (e), (f)), the PQ EOTF against
 * ST 2084 reference values. */
#include <float.h>
#include <stdint.h>

#include "color/hdrmeta.h"
#include "core/mem.h"
#include "../test.h"

/* A w x h RGB32F frame whose rows are pad floats longer than 3 w, every
 * float (padding too) set to fill. */
struct frame {
	float *px;
	struct rd_image_view v;
};

static struct frame frame_new(int w, int h, size_t pad, float fill)
{
	size_t row = (size_t)w * 3 + pad;
	struct frame f;

	f.px = malloc(row * (size_t)h * sizeof(float));
	for (size_t i = 0; i < row * (size_t)h; i++)
		f.px[i] = fill;
	f.v = (struct rd_image_view){w, h, row * sizeof(float), RD_PIXEL_RGB32F,
				     f.px};
	return f;
}

static float *frame_at(struct frame *f, int x, int y)
{
	return (float *)((char *)f->px + (size_t)y * f->v.stride) + 3 * x;
}

static void frame_set(struct frame *f, int x, int y, float r, float g, float b)
{
	float *p = frame_at(f, x, y);
	p[0] = r;
	p[1] = g;
	p[2] = b;
}

static struct rd_hdrmeta_light measure(const struct frame *f)
{
	struct rd_hdrmeta_light l = {-1, -1};
	struct rd_error err = {0};

	CHECK(rd_hdrmeta_frame_light(&f->v, &l, &err) == RD_OK);
	CHECK(err.msg[0] == '\0');
	return l;
}

static void test_light_one_bright_pixel(void)
{
	/* 1000 nit in one channel of one pixel of 64 x 48, 0 elsewhere;
	 * junk in the row padding must not be read */
	struct frame f = frame_new(64, 48, 5, 0);
	for (int y = 0; y < 48; y++)
		for (int i = 0; i < 5; i++)
			((float *)((char *)f.px + (size_t)y * f.v.stride))[192 + i] = 5e4f;
	frame_set(&f, 17, 29, 0, 1000, 0);
	struct rd_hdrmeta_light l = measure(&f);
	CHECK_NEAR(l.max_cll, 1000, 0);
	CHECK_NEAR(l.fall, 1000.0 / (64 * 48), 1e-12);
	free(f.px);
}

static void test_light_uniform(void)
{
	struct frame f = frame_new(33, 7, 0, 100);
	struct rd_hdrmeta_light l = measure(&f);
	CHECK_NEAR(l.max_cll, 100, 0);
	CHECK_NEAR(l.fall, 100, 1e-12);
	free(f.px);

	/* a grey frame is maxRGB of one channel, not a luminance: R 100,
	 * G 50, B 10 counts as 100 (Y would be about 62) */
	f = frame_new(4, 4, 0, 0);
	for (int y = 0; y < 4; y++)
		for (int x = 0; x < 4; x++)
			frame_set(&f, x, y, 100, 50, 10);
	l = measure(&f);
	CHECK_NEAR(l.max_cll, 100, 0);
	CHECK_NEAR(l.fall, 100, 1e-12);
	free(f.px);
}

static void test_light_negatives_and_nan_clamp(void)
{
	/* 2 x 2: (-50,-1,-3) counts 0, (-200, 40, 10) counts 40, NaN
	 * channels count 0, (300,-1e6,0) counts 300 */
	struct frame f = frame_new(2, 2, 0, 0);
	frame_set(&f, 0, 0, -50, -1, -3);
	frame_set(&f, 1, 0, -200, 40, 10);
	frame_set(&f, 0, 1, NAN, NAN, 20);
	frame_set(&f, 1, 1, 300, -1e6f, 0);
	struct rd_hdrmeta_light l = measure(&f);
	CHECK_NEAR(l.max_cll, 300, 0);
	CHECK_NEAR(l.fall, (0 + 40 + 20 + 300) / 4.0, 1e-12);
	free(f.px);

	/* all negative: 0 and 0 (not the largest negative) */
	f = frame_new(3, 1, 0, -5);
	l = measure(&f);
	CHECK(l.max_cll == 0 && l.fall == 0);
	free(f.px);
}

static void test_light_subview_excludes_letterbox(void)
{
	/* 8 x 6 with 1000-nit bars in rows 0 and 5; the active area is rows
	 * 1..4 of 20 nit, passed as a view that starts at row 1 */
	struct frame f = frame_new(8, 6, 2, 20);
	for (int x = 0; x < 8; x++) {
		frame_set(&f, x, 0, 1000, 1000, 1000);
		frame_set(&f, x, 5, 1000, 1000, 1000);
	}
	struct rd_image_view active = f.v;
	active.height = 4;
	active.data = (char *)f.px + f.v.stride;
	struct rd_hdrmeta_light l = {0};
	CHECK(rd_hdrmeta_frame_light(&active, &l, NULL) == RD_OK);
	CHECK_NEAR(l.max_cll, 20, 0);
	CHECK_NEAR(l.fall, 20, 1e-12);
	l = measure(&f);
	CHECK_NEAR(l.max_cll, 1000, 0);
	CHECK_NEAR(l.fall, (2 * 1000 + 4 * 20) / 6.0, 1e-9);
	free(f.px);
}

static void test_accumulator_three_frames(void)
{
	/* frame 1: one 1000-nit pixel of 100 (CLL 1000, FALL 10);
	 * frame 2: uniform 100 (CLL 100, FALL 100);
	 * frame 3: half 400, half 0 (CLL 400, FALL 200).
	 * MaxCLL 1000 from frame 1, MaxFALL 200 from frame 3 — from two
	 * different frames, and not the FALL of the brightest frame */
	struct frame f1 = frame_new(10, 10, 0, 0);
	struct frame f2 = frame_new(10, 10, 0, 100);
	struct frame f3 = frame_new(10, 10, 0, 0);
	struct rd_hdrmeta_acc acc;
	struct rd_hdrmeta m;

	frame_set(&f1, 3, 3, 1000, 0, 0);
	for (int y = 0; y < 5; y++)
		for (int x = 0; x < 10; x++)
			frame_set(&f3, x, y, 0, 0, 400);
	rd_hdrmeta_acc_init(&acc);
	CHECK(acc.max_cll == 0 && acc.max_fall == 0 && acc.frames == 0);
	struct rd_hdrmeta_light l1 = measure(&f1), l2 = measure(&f2),
				l3 = measure(&f3);
	CHECK_NEAR(l1.fall, 10, 1e-12);
	CHECK_NEAR(l3.max_cll, 400, 0);
	CHECK_NEAR(l3.fall, 200, 1e-12);
	rd_hdrmeta_acc_add(&acc, &l1);
	CHECK_NEAR(acc.max_cll, 1000, 0);
	CHECK_NEAR(acc.max_fall, 10, 1e-12);
	rd_hdrmeta_acc_add(&acc, &l2);
	CHECK_NEAR(acc.max_cll, 1000, 0);
	CHECK_NEAR(acc.max_fall, 100, 1e-12);
	rd_hdrmeta_acc_add(&acc, &l3);
	CHECK_NEAR(acc.max_cll, 1000, 0);
	CHECK_NEAR(acc.max_fall, 200, 1e-12);
	CHECK(acc.frames == 3);

	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, 1000, 0.0001, &m, NULL) ==
	      RD_OK);
	rd_hdrmeta_acc_apply(&acc, &m);
	CHECK_NEAR(m.max_cll, 1000, 0);
	CHECK_NEAR(m.max_fall, 200, 1e-12);
	CHECK_NEAR(m.max_lum, 1000, 0);

	/* init starts a new sequence */
	rd_hdrmeta_acc_init(&acc);
	rd_hdrmeta_acc_add(&acc, &l2);
	CHECK_NEAR(acc.max_cll, 100, 0);
	CHECK(acc.frames == 1);
	free(f1.px);
	free(f2.px);
	free(f3.px);
}

static void test_light_bad_input(void)
{
	struct frame f = frame_new(2, 2, 0, 1);
	struct rd_hdrmeta_light l = {7, 7};
	struct rd_error err = {0};
	struct rd_image_view v;

	CHECK(rd_hdrmeta_frame_light(NULL, &l, &err) == RD_ERR_INPUT);
	CHECK(err.code == RD_ERR_INPUT && strstr(err.msg, "RGB32F"));
	v = f.v;
	v.format = RD_PIXEL_RGBA8;
	CHECK(rd_hdrmeta_frame_light(&v, &l, &err) == RD_ERR_INPUT);
	v = f.v;
	v.data = NULL;
	CHECK(rd_hdrmeta_frame_light(&v, &l, &err) == RD_ERR_INPUT);
	v = f.v;
	v.width = 0;
	CHECK(rd_hdrmeta_frame_light(&v, &l, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "empty") != NULL);
	v = f.v;
	v.stride = 20; /* less than 2 * 12 */
	CHECK(rd_hdrmeta_frame_light(&v, &l, &err) == RD_ERR_INPUT);
	v = f.v;
	v.stride = 26; /* not a whole number of floats */
	CHECK(rd_hdrmeta_frame_light(&v, &l, &err) == RD_ERR_INPUT);
	CHECK(rd_hdrmeta_frame_light(&f.v, NULL, &err) == RD_ERR_INPUT);
	CHECK(l.max_cll == 7 && l.fall == 7);
	free(f.px);
}

static void test_default_mastering(void)
{
	struct rd_hdrmeta m, keep;
	struct rd_error err = {0};

	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, 1000, 0.0001, &m, &err) ==
	      RD_OK);
	CHECK(m.mastering.rx == 0.708 && m.mastering.ry == 0.292);
	CHECK(m.mastering.gx == 0.170 && m.mastering.gy == 0.797);
	CHECK(m.mastering.bx == 0.131 && m.mastering.by == 0.046);
	CHECK(m.mastering.wx == 0.3127 && m.mastering.wy == 0.3290);
	CHECK(m.max_lum == 1000 && m.min_lum == 0.0001);
	CHECK(m.max_cll == 0 && m.max_fall == 0);

	CHECK(rd_hdrmeta_default(RD_SPACE_P3D65, 1000, 0.001, &m, &err) ==
	      RD_OK);
	CHECK(m.mastering.rx == 0.680 && m.mastering.ry == 0.320);
	CHECK(m.mastering.gx == 0.265 && m.mastering.gy == 0.690);
	CHECK(m.mastering.bx == 0.150 && m.mastering.by == 0.060);
	CHECK(m.mastering.wx == 0.3127 && m.mastering.wy == 0.3290);

	/* an ACES white is no display's, and luminances must make sense */
	keep = m;
	CHECK(rd_hdrmeta_default(RD_SPACE_ACESCG, 1000, 0, &m, &err) ==
	      RD_ERR_INPUT);
	CHECK(strstr(err.msg, "rec2020") != NULL);
	CHECK(rd_hdrmeta_default(RD_SPACE_AP0, 1000, 0, &m, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_hdrmeta_default(RD_SPACE_COUNT, 1000, 0, &m, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, 100, 100, &m, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, 1000, -1, &m, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, NAN, 0, &m, &err) ==
	      RD_ERR_INPUT);
	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, INFINITY, 0, &m, &err) ==
	      RD_ERR_INPUT);
	CHECK(strstr(err.msg, "luminance") != NULL);
	CHECK(memcmp(&m, &keep, sizeof(m)) == 0);
	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, 1000, 0, NULL, &err) ==
	      RD_ERR_INPUT);
}

static void test_png_units_published(void)
{
	struct rd_hdrmeta m;
	struct rd_hdrmeta_png p;

	/* BT.2020 primaries and D65 in 0.00002: the note's example values */
	CHECK(rd_hdrmeta_default(RD_SPACE_REC2020, 1000, 0.0001, &m, NULL) ==
	      RD_OK);
	m.max_cll = 1000;
	m.max_fall = 400;
	rd_hdrmeta_to_png(&m, &p);
	static const uint16_t want[8] = {35400, 14600, 8500, 39850,
					 6550,  2300,  15635, 16450};
	for (int i = 0; i < 8; i++) {
		if (p.xy[i] != want[i])
			printf("  xy[%d] = %u, want %u\n", i, p.xy[i], want[i]);
		CHECK(p.xy[i] == want[i]);
	}
	CHECK(p.max_lum == 10000000u); /* 1000 cd/m^2 */
	CHECK(p.min_lum == 1u);        /* 0.0001 cd/m^2 */
	CHECK(p.max_cll == 10000000u); /* cLLi 00 98 96 80 */
	CHECK(p.max_fall == 4000000u);

	/* mDCv's example: 4000 cd/m^2 -> 40000000; Microsoft's P3 example
	 * (1000 max, 0.001 min, MaxCLL 2000, MaxFALL 500) */
	CHECK(rd_hdrmeta_default(RD_SPACE_P3D65, 4000, 0.005, &m, NULL) ==
	      RD_OK);
	rd_hdrmeta_to_png(&m, &p);
	CHECK(p.max_lum == 40000000u);
	CHECK(p.min_lum == 50u);
	CHECK(p.max_cll == 0 && p.max_fall == 0);
	/* P3: 0.680 0.320 0.265 0.690 0.150 0.060 */
	CHECK(p.xy[0] == 34000 && p.xy[1] == 16000 && p.xy[2] == 13250 &&
	      p.xy[3] == 34500 && p.xy[4] == 7500 && p.xy[5] == 3000);
	CHECK(p.xy[6] == 15635 && p.xy[7] == 16450);
}

static void test_hdmi_units_published(void)
{
	struct rd_hdrmeta m;
	struct rd_hdrmeta_hdmi h;

	CHECK(rd_hdrmeta_default(RD_SPACE_P3D65, 1000, 0.001, &m, NULL) ==
	      RD_OK);
	m.max_cll = 2000;
	m.max_fall = 500;
	rd_hdrmeta_to_hdmi(&m, &h);
	CHECK(h.xy[0] == 34000 && h.xy[1] == 16000 && h.xy[2] == 13250 &&
	      h.xy[3] == 34500 && h.xy[4] == 7500 && h.xy[5] == 3000 &&
	      h.xy[6] == 15635 && h.xy[7] == 16450);
	CHECK(h.max_lum == 1000); /* whole nits */
	CHECK(h.min_lum == 10);   /* 0.001 in 0.0001 */
	CHECK(h.max_cll == 2000 && h.max_fall == 500);
}

static void test_units_round_and_saturate(void)
{
	struct rd_hdrmeta m;
	struct rd_hdrmeta_png p;
	struct rd_hdrmeta_hdmi h;

	memset(&m, 0, sizeof(m));
	/* to nearest: 0.000029 x 50000 = 1.45 -> 1, 0.000031 -> 1.55 -> 2;
	 * negatives and NaN -> 0; past the u16 range -> 65535 */
	m.mastering.rx = 0.000029;
	m.mastering.ry = 0.000031;
	m.mastering.gx = -0.077; /* AP0's blue y, say */
	m.mastering.gy = NAN;
	m.mastering.bx = 1.31;  /* 65500 */
	m.mastering.by = 1.5;   /* 75000: saturates */
	m.mastering.wx = INFINITY;
	m.mastering.wy = 0.5;
	m.max_lum = 429496.7295; /* u32 max in 0.0001 units, exactly */
	m.min_lum = 1e300;
	m.max_cll = 203.00004;   /* 2030000.4 -> 2030000 */
	m.max_fall = 203.00006;  /* 2030000.6 -> 2030001 */
	rd_hdrmeta_to_png(&m, &p);
	CHECK(p.xy[0] == 1 && p.xy[1] == 2);
	CHECK(p.xy[2] == 0 && p.xy[3] == 0);
	CHECK(p.xy[4] == 65500 && p.xy[5] == 65535);
	CHECK(p.xy[6] == 65535 && p.xy[7] == 25000);
	CHECK(p.max_lum == UINT32_MAX && p.min_lum == UINT32_MAX);
	CHECK(p.max_cll == 2030000u && p.max_fall == 2030001u);

	m.max_lum = 70000;    /* over 65535 whole nits */
	m.min_lum = 0.00006;  /* 0.6 of a unit: 1 */
	m.max_cll = 1e9;
	m.max_fall = 999.5;   /* exactly half (binary exact): away from 0 */
	rd_hdrmeta_to_hdmi(&m, &h);
	CHECK(h.max_lum == 65535);
	CHECK(h.min_lum == 1);
	CHECK(h.max_cll == 65535 && h.max_fall == 1000);
	m.max_fall = 999.4;
	rd_hdrmeta_to_hdmi(&m, &h);
	CHECK(h.max_fall == 999);
	m.min_lum = 7; /* 70000 in 0.0001: saturates the u16 */
	m.max_lum = -4;
	rd_hdrmeta_to_hdmi(&m, &h);
	CHECK(h.min_lum == 65535 && h.max_lum == 0);
}

static void test_pq_eotf_known_values(void)
{
	/* colour-science and BT.2408 reference values (shared/notes/color.md
	 * (d)): PQ(100) = 0.508078421517399, 203 nit at 0.58068888 */
	CHECK_NEAR(rd_hdrmeta_pq_eotf(0.508078421517399), 100, 1e-9);
	CHECK_NEAR(rd_hdrmeta_pq_eotf(0.652578597563067), 400, 1e-8);
	CHECK_NEAR(rd_hdrmeta_pq_eotf(0.58068888), 203, 203 * 2e-7);
	CHECK_NEAR(rd_hdrmeta_pq_eotf(0.75182710), 1000, 1000 * 2e-7);
	CHECK_NEAR(rd_hdrmeta_pq_eotf(0.90257239), 4000, 4000 * 2e-7);
	CHECK_NEAR(rd_hdrmeta_pq_eotf(0.14994573), 1, 1e-6);
	CHECK_NEAR(rd_hdrmeta_pq_eotf(1.0), 10000, 1e-9);
	/* PQ(0) is c1^m2 = 7.30955903e-7, not 0: decodes to 0 */
	CHECK_NEAR(rd_hdrmeta_pq_eotf(7.30955903e-7), 0, 1e-12);
	CHECK(rd_hdrmeta_pq_eotf(0) == 0);
	CHECK(rd_hdrmeta_pq_eotf(-0.5) == 0);
	CHECK(rd_hdrmeta_pq_eotf(NAN) == 0);
	CHECK(rd_hdrmeta_pq_eotf(1.5) == rd_hdrmeta_pq_eotf(1.0));
	/* monotonic over the signal range */
	double prev = -1;
	int mono = 1;
	for (int i = 0; i <= 1023; i++) {
		double l = rd_hdrmeta_pq_eotf(i / 1023.0);
		if (!(l >= prev))
			mono = 0;
		prev = l;
	}
	CHECK(mono);
	/* 10-bit full-range code 512 is about 92.7 cd/m^2 */
	CHECK_NEAR(rd_hdrmeta_pq_eotf(512 / 1023.0), 92.7, 0.3);
}

static void test_pq_decode_and_measure(void)
{
	/* a PQ frame of 100, 203, 1000 nit and 0 signal (with padding) */
	struct frame f = frame_new(2, 2, 1, 0);
	struct frame out = frame_new(2, 2, 4, -1);
	struct rd_error err = {0};

	frame_set(&f, 0, 0, 0.508078421517399f, 0, 0);
	frame_set(&f, 1, 0, 0, 0.58068888f, 0.508078421517399f);
	frame_set(&f, 0, 1, 0.75182710f, 0.75182710f, 0.75182710f);
	frame_set(&f, 1, 1, 0, 0, 0);
	CHECK(rd_hdrmeta_pq_decode(&f.v, &out.v, &err) == RD_OK);
	CHECK_NEAR(frame_at(&out, 0, 0)[0], 100, 1e-3);
	CHECK_NEAR(frame_at(&out, 0, 0)[1], 0, 0);
	CHECK_NEAR(frame_at(&out, 1, 0)[1], 203, 2e-3);
	CHECK_NEAR(frame_at(&out, 1, 0)[2], 100, 1e-3);
	CHECK_NEAR(frame_at(&out, 0, 1)[2], 1000, 1e-2);
	CHECK_NEAR(frame_at(&out, 1, 1)[0], 0, 0);
	/* the padding is not written */
	CHECK(((float *)((char *)out.px + out.v.stride))[-1] == -1);

	struct rd_hdrmeta_light a = measure(&out), b = {0};
	CHECK(rd_hdrmeta_frame_light_pq(&f.v, &b, &err) == RD_OK);
	CHECK_NEAR(a.max_cll, 1000, 1e-2);
	CHECK_NEAR(a.fall, (100 + 203 + 1000 + 0) / 4.0, 1e-2);
	/* one EOTF of the largest channel gives the same as decoding all */
	CHECK_NEAR(b.max_cll, a.max_cll, 1e-3);
	CHECK_NEAR(b.fall, a.fall, 1e-3);

	/* in place */
	CHECK(rd_hdrmeta_pq_decode(&f.v, &f.v, &err) == RD_OK);
	CHECK_NEAR(frame_at(&f, 1, 0)[1], 203, 2e-3);

	/* sizes must agree */
	struct rd_image_view small = out.v;
	small.width = 1;
	CHECK(rd_hdrmeta_pq_decode(&f.v, &small, &err) == RD_ERR_INPUT);
	CHECK(strstr(err.msg, "differ") != NULL);
	CHECK(rd_hdrmeta_pq_decode(NULL, &out.v, &err) == RD_ERR_INPUT);
	CHECK(rd_hdrmeta_pq_decode(&f.v, NULL, &err) == RD_ERR_INPUT);
	CHECK(rd_hdrmeta_frame_light_pq(NULL, &b, &err) == RD_ERR_INPUT);
	free(f.px);
	free(out.px);
}

int main(void)
{
	RUN(test_light_one_bright_pixel);
	RUN(test_light_uniform);
	RUN(test_light_negatives_and_nan_clamp);
	RUN(test_light_subview_excludes_letterbox);
	RUN(test_accumulator_three_frames);
	RUN(test_light_bad_input);
	RUN(test_default_mastering);
	RUN(test_png_units_published);
	RUN(test_hdmi_units_published);
	RUN(test_units_round_and_saturate);
	RUN(test_pq_eotf_known_values);
	RUN(test_pq_decode_and_measure);
	TEST_MAIN_END();
}
