/* The ray buffer's slot lists: rd_raybuf_select_eq / _any and
 * rd_raybuf_count_any against a plain scan, on every range end and start
 * the renderer and the spectral path use and on odd ones. */
#include "../test.h"

#include "core/rng.h"
#include "render/raybuf.h"

static void select_matches_a_scan(void)
{
	struct rd_raybuf rb;
	struct rd_error err;
	/* 1037 slots: not a multiple of 16, so the flags' last block is
	 * partial and reads into the padding */
	const size_t n = 1037;
	uint32_t got[1037], want[1037];
	CHECK(rd_raybuf_init(&rb, n, &err) == RD_OK);
	/* the padding past n holds set bits: they must never be listed */
	memset(rb.flags + n, 0xff, 16);
	uint32_t h = 7;
	const size_t begins[] = {0, 16, 512, 1024}, ends[] = {1037, 1036, 1024, 1025, 513, 17, 16, 1};
	for (int round = 0; round < 40; round++) {
		for (size_t i = 0; i < n; i++) {
			h = rd_hash32(h + (uint32_t)i);
			/* sparse, dense and mixed rounds, and rounds of full
			 * blocks (every flag set, a few cleared: the
			 * sixteen-at-once path and its neighbours) */
			if (round % 4 == 3)
				rb.flags[i] = (h & 0x3f0) == 0 ? 0 : 0xff;
			else
				rb.flags[i] = (uint8_t)(round % 3 == 0 ? (h & 0x7f) : round % 3 == 1 ? (h & 0x11) == 0x11 : h);
		}
		for (size_t bi = 0; bi < sizeof(begins) / sizeof(begins[0]); bi++)
			for (size_t ei = 0; ei < sizeof(ends) / sizeof(ends[0]); ei++) {
				size_t b = begins[bi], e = ends[ei];
				if (e < b)
					continue;
				uint8_t mask = (uint8_t)(1u << (round % 7)) | (uint8_t)(round & 2 ? RD_PATH_CAMERA : 0);
				uint8_t eq = (uint8_t)(mask & (round & 4 ? 0xff : 0x01));
				size_t nw = 0, ng, cnt = 0;
				for (size_t i = b; i < e; i++)
					if ((rb.flags[i] & mask) == eq)
						want[nw++] = (uint32_t)i;
				ng = rd_raybuf_select_eq(&rb, b, e, mask, eq, got);
				CHECK(ng == nw);
				CHECK(memcmp(got, want, nw * sizeof(uint32_t)) == 0);
				nw = 0;
				for (size_t i = b; i < e; i++)
					if (rb.flags[i] & mask)
						want[nw++] = (uint32_t)i;
				ng = rd_raybuf_select_any(&rb, b, e, mask, got);
				CHECK(ng == nw);
				CHECK(memcmp(got, want, nw * sizeof(uint32_t)) == 0);
				for (size_t i = b; i < e; i++)
					cnt += (rb.flags[i] & mask) != 0;
				CHECK(rd_raybuf_count_any(&rb, b, e, mask) == cnt);
			}
	}
	/* a range of full blocks and a partial last one */
	memset(rb.flags, RD_PATH_ALIVE, n);
	CHECK(rd_raybuf_select_any(&rb, 16, n, RD_PATH_ALIVE, got) == n - 16);
	for (size_t i = 16; i < n; i++)
		CHECK(got[i - 16] == i);
	/* an empty range lists nothing */
	CHECK(rd_raybuf_select_any(&rb, 16, 16, 0xff, got) == 0);
	rd_raybuf_release(&rb);
}

int main(void)
{
	RUN(select_matches_a_scan);
	TEST_MAIN_END();
}
