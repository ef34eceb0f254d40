/* builtin:cornell against an independent renderer: Blender Cycles 3.4.1's
 * render of the same description at 12288 spp (tests/data/
 * cornell_cycles_256.exr, made by tests/bench/cycles/cornell_cycles.py; its
 * own error is about 0.02 % RMS per 32x32 block, see the .json beside it).
 * At 256x256 and 128 spp each channel's image mean must be within 0.5 % and
 * every 32x32 block mean within 2 %. The render is deterministic (seed 1).
 * Its block standard errors (printed) are 0.1 % to 1.2 %, the largest in the
 * dimly lit top corners, so the 2 % bound is about 1.7 sigma for the worst
 * block and over 4 sigma for most; the channel means have standard errors
 * near 0.05 %, so 0.5 % is about 10 sigma. */
#include "../unit/test.h"
#include "encode/encode.h"
#include "scene/exr_read.h"
#include "lib_render.h"

#define REF "tests/data/cornell_cycles_256.exr"

static void cornell_matches_cycles(void)
{
	struct rd_exr_image ref;
	struct rd_error err;
	struct rd_render_settings s;
	struct rt_image img;

	if (rd_exr_read(REF, &ref, &err) != RD_OK) {
		printf("  %s\n", err.msg);
		CHECK(0);
		return;
	}
	CHECK(ref.width == 256 && ref.height == 256);
	rd_render_settings_default(&s);
	s.width = 256;
	s.height = 256;
	s.max_bounces = 8;
	CHECK(rt_render("builtin:cornell", &s, 0, 128, &img) == 0);
	if (!img.mean || ref.width != 256) {
		rd_exr_image_release(&ref);
		return;
	}
	const char *names[3] = {"R", "G", "B"};
	double worst = 0, worst_se = 0;
	int bad = 0;
	for (int c = 0; c < 3; c++) {
		const float *p = rd_exr_image_plane(&ref, names[c]);
		CHECK(p != NULL);
		if (!p)
			continue;
		double mr = 0, mo = 0;
		for (int i = 0; i < 256 * 256; i++) {
			mr += p[i];
			mo += img.mean[3 * i + c];
		}
		double rel = mo / mr - 1;
		printf("  channel %s: rayd %.6f, Cycles %.6f, %+.3f %%\n", names[c], mo / 65536,
		       mr / 65536, 100 * rel);
		CHECK(fabs(rel) <= 0.005);
		for (int by = 0; by < 256; by += 32)
			for (int bx = 0; bx < 256; bx += 32) {
				double br = 0, bo = 0, bv = 0;
				for (int y = by; y < by + 32; y++)
					for (int x = bx; x < bx + 32; x++) {
						br += p[y * 256 + x];
						bo += img.mean[3 * (y * 256 + x) + c];
						bv += img.var[3 * (y * 256 + x) + c];
					}
				double d = fabs(bo / br - 1);
				if (br > 0 && sqrt(bv) / bo > worst_se)
					worst_se = sqrt(bv) / bo;
				if (d > worst)
					worst = d;
				if (!(d <= 0.02)) {
					if (bad++ < 5)
						printf("  block (%d,%d) %s: rayd %.5f Cycles %.5f (%+.2f %%)\n",
						       bx, by, names[c], bo / 1024, br / 1024, 100 * (bo / br - 1));
				}
			}
	}
	printf("  worst 32x32 block difference %.3f %% (limit 2 %%); largest block standard "
	       "error %.3f %%\n", 100 * worst, 100 * worst_se);
	CHECK(bad == 0);
	rt_image_release(&img);
	rd_exr_image_release(&ref);
}

int main(void)
{
	RUN(cornell_matches_cycles);
	TEST_MAIN_END();
}
