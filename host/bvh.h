/* bvh.h: the triangle BVH4 for the kernels (kernels/shared/bvh.h traverses it).
 *
 * wl_bvh_build() takes positions and triangles only (no scene, no OpenCL), so the ocean can
 * rebuild it every animation frame. It runs a binned SAH build (centroid bins, packet-aware
 * costs: a leaf of n triangles costs ceil(n/4) packet tests) whose binary splits are opened
 * four at a time, always splitting the child of largest surface area next, so every inner node
 * gets up to four children directly (the same tree as collapsing a binary SAH tree by pulling
 * up grandchildren of largest area). Leaves hold up to max_leaf triangles in wl_tri4 packets.
 *
 * Layout rules (see WL_BVH_* in wl_types.h):
 *  - node 0 is the root, always an inner node, also for 0 or 1 triangles (empty lanes);
 *  - empty lanes have min = +INF, max = -INF and child = WL_BVH_EMPTY;
 *  - a leaf lane holds ~((first_packet << WL_BVH_LEAF_SHIFT) | (packet_count - 1));
 *  - every triangle is in exactly one packet lane; padding lanes have prim = -1 and zero
 *    vertices; a degenerate triangle (sin of its smallest angle below about 1e-6, e.g. zero
 *    area) keeps its prim but gets zero vertices too, so it is never hit (no NaN normals);
 *  - the tree is at most WL_BVH_MAX_DEPTH inner levels deep, so the traversal stack of
 *    WL_BVH_STACK entries cannot overflow (deeper SAH subtrees switch to median splits).
 * All arrays are malloc'ed; wl_bvh_free() releases them.
 */
#ifndef WL_BVH_H
#define WL_BVH_H
#include <stddef.h>
#include "../kernels/shared/wl_types.h"
#include "wl_error.h"

/* Inner levels below the root that the traversal stack can hold (3 pushes per level). */
#define WL_BVH_MAX_DEPTH ((WL_BVH_STACK - 1) / 3)

typedef struct {
  wl_bvh4_node *nodes;
  size_t num_nodes;
  wl_tri4 *packets;
  size_t num_packets;
  float bmin[3], bmax[3]; /* bounds of all triangles (empty scene: +INF / -INF) */
  double build_ms;        /* wall time of the last build */
  int depth;              /* inner-node levels, root = 1 */
  size_t num_leaves;
} wl_bvh;

/* Build parameters; zero fields take the defaults (wl_bvh_build uses all defaults). */
typedef struct {
  int max_leaf;         /* triangles per leaf, 1..32 (default 8 = 2 packets) */
  int bins;             /* SAH bins per axis, 4..32 (default 16) */
  float cost_node;      /* SAH cost of one node visit (default 1.0) */
  float cost_packet;    /* SAH cost of one 4-triangle packet test (default 1.5) */
  int threads;          /* worker threads (default: online CPUs, at most 8; small inputs 1) */
} wl_bvh_params;

/* Builds the BVH of ntris triangles over pos (w ignored). Returns 0, WL_ERR_NOMEM, or
 * WL_ERR_ARGS (an index out of range is not checked: callers pass validated meshes). *out is
 * overwritten (free an old tree first); on failure it is left zeroed. */
int wl_bvh_build(const wl_f4 *pos, const wl_tri *tris, size_t ntris, wl_bvh *out);
int wl_bvh_build_ex(const wl_f4 *pos, const wl_tri *tris, size_t ntris,
                    const wl_bvh_params *params, wl_bvh *out);
/* NULL-safe and idempotent; leaves *b zeroed. */
void wl_bvh_free(wl_bvh *b);

/* CPU mirror of bvh_closest() in kernels/shared/bvh.h: same float operations in the same
 * order (the host is built without FP contraction), so t, u, v and prim agree bitwise with
 * the kernel's for hits with a unique closest triangle. Closest hit with t in (0, tmax);
 * returns 1 and fills *hit, or 0 and sets hit->prim = -1, hit->t = INF. */
int wl_bvh_closest_cpu(const wl_bvh *b, const float org[3], const float dir[3], float tmax,
                       wl_hit *hit);

#endif
