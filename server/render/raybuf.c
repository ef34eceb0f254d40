/* Ray buffer allocation: one 64-byte aligned block carved into arrays.
 * render/ */
#include "raybuf.h"

#include <string.h>

#include "core/mem.h"

enum rd_status rd_raybuf_init(struct rd_raybuf *rb, size_t n, struct rd_error *err)
{
	/* every array is 4 bytes a slot except flags (1); round each to 64 B */
	float **f32[] = {&rb->org_x, &rb->org_y, &rb->org_z, &rb->dir_x, &rb->dir_y,
			 &rb->dir_z, &rb->tnear, &rb->tfar, &rb->hit_u, &rb->hit_v,
			 &rb->beta_r, &rb->beta_g, &rb->beta_b, &rb->rad_r, &rb->rad_g,
			 &rb->rad_b, &rb->pdf_bsdf, &rb->cone_w, &rb->cone_s, &rb->vtx_x, &rb->vtx_y, &rb->vtx_z, &rb->sh_org_x, &rb->sh_org_y,
			 &rb->sh_org_z, &rb->sh_dir_x, &rb->sh_dir_y, &rb->sh_dir_z,
			 &rb->sh_tfar, &rb->sh_r, &rb->sh_g, &rb->sh_b};
	uint32_t **u32[] = {&rb->hit_prim, &rb->pixel, &rb->sample, &rb->depth,
			     &rb->phash, &rb->rindex};
	size_t nf = sizeof(f32) / sizeof(f32[0]), nu = sizeof(u32) / sizeof(u32[0]);
	/* Arrays a whole number of pages apart put slot i of every array in
	 * the same cache set: shading one slot reads some 30 arrays, more than
	 * a set's 8 ways, and each read evicted the last. So the stride is
	 * pages plus 65 lines, which puts array j's slot i j lines further
	 * round the L1's 64 sets (and 65 j lines round the L2's). */
	size_t stride4 = ((n * 4 + 4095) & ~(size_t)4095) + 65 * 64;
	/* flags: 16 bytes of padding at least, for rd_raybuf_select's blocks */
	size_t stride1 = (n + 16 + 63) & ~(size_t)63;
	unsigned char *p;

	memset(rb, 0, sizeof(*rb));
	if (n == 0 || n > ((size_t)1 << 30))
		return rd_error_set(err, RD_ERR_INPUT, "ray buffer of %zu slots", n);
	p = rd_aligned_alloc((nf + nu) * stride4 + stride1);
	if (!p)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory for a ray buffer of %zu slots", n);
	rb->block = p;
	rb->n = n;
	for (size_t i = 0; i < nf; i++, p += stride4)
		*f32[i] = (float *)(void *)p;
	for (size_t i = 0; i < nu; i++, p += stride4)
		*u32[i] = (uint32_t *)(void *)p;
	rb->flags = p;
	memset(rb->block, 0, (nf + nu) * stride4 + stride1);
	return RD_OK;
}

void rd_raybuf_release(struct rd_raybuf *rb)
{
	rd_aligned_free(rb->block);
	memset(rb, 0, sizeof(*rb));
}
