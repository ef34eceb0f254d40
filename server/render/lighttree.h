/* Many-light selection: a light BVH ("light tree") that picks one light with
 * probability proportional to an importance bound at the shading point
 * (Conty Estevez & Kulla, "Importance Sampling of Many Lights with Adaptive
 * Tree Splitting", HPG 2018; the Cycles 3.5 light tree), without splitting.
 * render/ — built once per scene, read by next-event estimation and MIS.
 *
 * Every finite light (RECT, TRIANGLE, POINT, SPOT, SPHERE) is a leaf of a
 * binary tree whose nodes keep a bounding box, the total power and an
 * orientation cone (axis, theta_o, theta_e). Suns stay outside the tree and
 * keep their power-proportional share of the choice. The importance of a
 * node seen from p with receiver normal n is
 *
 *   I = power * cos(theta_i') * cos(theta') / max(d^2, r^2)
 *
 * d: distance from p to the centre of the node's box; r: half its diagonal
 * (the bounding sphere, seen from p under the half-angle theta_u);
 * theta_i' = max(theta_i - theta_u, 0), theta_i the angle between n and the
 * direction to the centre (the factor is 1 without a normal); theta' =
 * max(theta - theta_o - theta_u, 0), theta the angle between the cone axis
 * and the direction from the centre to p. I = 0 when theta_i' >= pi/2 (the
 * whole sphere is below p's horizon) or theta' >= theta_e (no emitter in
 * the node faces p); where p is inside the sphere (theta_u = pi, no angle
 * test left) the box itself is tested: wholly below the horizon, or, when
 * theta_o + theta_e >= pi/2, wholly behind the emitters (its corners inside
 * the convex cone of directions no emitter faces). The zero test is conservative
 * (never 0 for a node holding a light that can reach p, to a slack that
 * covers float rounding), so a light that can contribute always has a
 * selection probability > 0.
 *
 * Subtrees of at most 4 lights are chosen among as a flat list: their
 * weight is the sum of their lights' own importances, and one of them is
 * picked in proportion to those. */
#ifndef RD_RENDER_LIGHTTREE_H
#define RD_RENDER_LIGHTTREE_H

#include <stddef.h>

#include "core/err.h"
#include "core/vec.h"
#include "scene/scene.h"

struct rd_lighttree;

/* What pick returns when the scene has no lights. */
#define RD_LIGHTTREE_NONE ((size_t)-1)

/* Builds the tree over s's finite lights (s is borrowed for the call: the
 * tree copies what it needs, so it outlives edits to s but must be rebuilt
 * with them). Splits by the binned surface-area-orientation heuristic
 * (SAOH, 12 bins on each axis, the paper's cost with its k_r term), with an
 * object-median split on the longest axis below depth 48 or where the SAOH
 * finds nothing to split: O(n log n) time (1e6 lights: about 3 s on one
 * core), 64 bytes a node, 2n - 1 nodes, plus 4 bytes a light.
 * 0 lights and scenes of suns only are fine. Returns RD_ERR_INPUT for a
 * light with a non-finite position or more than 2^30 lights, RD_ERR_NOMEM;
 * on failure *out is NULL. The caller owns *out (rd_lighttree_destroy). */
enum rd_status rd_lighttree_build(struct rd_lighttree **out, const struct rd_scene *s,
				  struct rd_error *err);

/* destroy(NULL) is a no-op. */
void rd_lighttree_destroy(struct rd_lighttree *t);

/* Picks a light for the shading point p with normal n (any length; the
 * zero vector means no normal: a volume, or a BSDF that also transmits — a
 * surface whose BSDF is zero below n should pass n, anything else zero).
 * u in [0, 1) is used for the sun/tree choice and then rescaled at each
 * level of the tree. Returns the index into s->lights and sets *pdf to its
 * selection probability (> 0), which rd_lighttree_pdf gives again; with no
 * lights returns RD_LIGHTTREE_NONE and *pdf = 0.
 *
 * Distribution: suns get sum(sun power) / total power, shared by power;
 * the tree the rest, each node's children chosen in proportion to their
 * importance. A node whose children both have importance 0 (a "dead end":
 * its own bound was looser) splits by power: no light under it can reach
 * p, the sample is wasted but the estimate stays unbiased, and the
 * probabilities always sum to 1. So a light whose own importance is 0 is
 * picked only through a dead end (test_lighttree measures how often). When
 * the root's importance is 0 (no finite light can reach p) the suns get
 * everything, or without suns the choice is by power (rd_scene_pick_light's
 * distribution). u has 24 bits: a light of probability below about 2^-24
 * may never come up, as with rd_scene_pick_light.
 * Thread-safe (the tree is immutable); no allocation; about 0.35 us for
 * 100 lights, 0.75 us for 1e4 (tests/bench/RESULTS.md, "Many lights"). */
size_t rd_lighttree_pick(const struct rd_lighttree *t, rd_vec3 p, rd_vec3 n, float u,
			 float *pdf);

/* The probability that rd_lighttree_pick(t, p, n, u, ...) returns `light`
 * for u uniform in [0, 1): the product of the child choices from its leaf
 * up to the root. 0 for an index out of range. Cost: two importance
 * evaluations a level, as pick. Thread-safe; no allocation. */
float rd_lighttree_pdf(const struct rd_lighttree *t, rd_vec3 p, rd_vec3 n, size_t light);

/* The importance bound of one light's own leaf at (p, n) as defined above:
 * 0 means the light cannot contribute at p. Suns: their power. 0 for an
 * index out of range. For tests and diagnostics. */
double rd_lighttree_light_importance(const struct rd_lighttree *t, rd_vec3 p, rd_vec3 n,
				     size_t light);

struct rd_lighttree_info {
	size_t nodes;	 /* 2 * finite lights - 1, or 0 */
	size_t nfinite;	 /* lights in the tree */
	size_t nsuns;	 /* lights outside it */
	unsigned depth;	 /* edges from the root to the deepest leaf */
	double sun_share; /* sun power / total power */
};

void rd_lighttree_info(const struct rd_lighttree *t, struct rd_lighttree_info *out);

#endif
