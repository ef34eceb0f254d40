/* Camera rays from the shared scene description's camera: the pinhole
 * direction through a film position, the thin lens, the near clip. The RGB
 * integrator and the spectral tracer both generate their camera rays here.
 * render/ — pure, no allocation. */
#ifndef RD_RENDER_CAMERA_H
#define RD_RENDER_CAMERA_H

#include <math.h>

#include "core/vec.h"
#include "render/sample.h"
#include "scene/scene.h"

struct rd_camera_frame {
	rd_vec3 o, f, r, u; /* origin; forward, right, up (orthonormal) */
	float tan_half, aspect, lens_radius, focus_distance, near_clip;
	int width, height;
};

/* right = normalize(forward x up), up2 = right x forward (scene-format.md). */
static inline void rd_camera_frame_init(struct rd_camera_frame *cf, const struct rd_camera *c,
					int width, int height)
{
	cf->o = c->origin;
	cf->f = rd_v3_norm(rd_v3_sub(c->target, c->origin));
	cf->r = rd_v3_norm(rd_v3_cross(cf->f, c->up));
	cf->u = rd_v3_cross(cf->r, cf->f);
	cf->tan_half = tanf(0.5f * c->vfov_deg * 3.14159265358979f / 180.0f);
	cf->aspect = (float)width / (float)height;
	cf->lens_radius = c->lens_radius;
	cf->focus_distance = c->focus_distance > 0 ? c->focus_distance
						   : rd_v3_len(rd_v3_sub(c->target, c->origin));
	cf->near_clip = c->near_clip;
	cf->width = width;
	cf->height = height;
}

/* The pinhole direction through film position (col + fu, row + fv), row 0
 * at the top. */
static inline rd_vec3 rd_camera_dir(const struct rd_camera_frame *cf, float col, float row,
				    float fu, float fv)
{
	float sx = (2.0f * (col + fu) / (float)cf->width - 1.0f) * cf->tan_half * cf->aspect;
	float sy = (1.0f - 2.0f * (row + fv) / (float)cf->height) * cf->tan_half;
	return rd_v3_norm(rd_v3_add(cf->f, rd_v3_add(rd_v3_scale(cf->r, sx), rd_v3_scale(cf->u, sy))));
}

/* Thin lens (lens_radius > 0): the ray from lens point (ul0, ul1) on the
 * disc towards the point the pinhole ray d meets on the plane of focus. */
static inline void rd_camera_lens(const struct rd_camera_frame *cf, float ul0, float ul1,
				  rd_vec3 *o, rd_vec3 *d)
{
	rd_vec3 disk = rd_sample_concentric_disk(ul0, ul1);
	rd_vec3 focus = rd_v3_add(cf->o, rd_v3_scale(*d, cf->focus_distance / rd_v3_dot(*d, cf->f)));
	*o = rd_v3_add(cf->o, rd_v3_add(rd_v3_scale(cf->r, cf->lens_radius * disk.x),
					rd_v3_scale(cf->u, cf->lens_radius * disk.y)));
	*d = rd_v3_norm(rd_v3_sub(focus, *o));
}

/* Where ray direction d starts: the near clip is a plane across the view,
 * and the lens disc lies in the camera's plane, so every ray reaches it at
 * near / cos to the axis (0 without a clip). */
static inline float rd_camera_tnear(const struct rd_camera_frame *cf, rd_vec3 d)
{
	return cf->near_clip > 0 ? cf->near_clip / rd_v3_dot(d, cf->f) : 0.0f;
}

#endif
