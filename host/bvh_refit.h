/* bvh_refit.h: refits a BVH4 (host/bvh.h) on the device after its triangles moved and kept
 * their topology (an FFT ocean's lattice, frame after frame), instead of building a new one.
 *
 * The tree's shape, its child references and its packets' prims stay; what a build would
 * compute from the positions is recomputed from the device's position buffer
 * (kernels/bvh_refit.cl): the packets' vertex lanes (a degenerate triangle's zeroed, as
 * host/bvh.c does) and every lane's bounds, bottom up, one launch a level, deepest first.
 * Only the packets that hold a moving triangle and the nodes above them are touched: the
 * static rest of the scene is never recomputed. Each bound is the exact min / max of its
 * vertex floats, so it equals what a fresh build computes for the same set of triangles
 * (tests/test_refit.c checks it, and the closest hits against brute force).
 *
 * The quality of the tree (its SAH cost) is that of the positions it was built for; the
 * ocean's waves move vertices by centimetres in metre-sized cells, so the build's frame
 * serves every later one.
 *
 * Rules: wl_bvh_refit_create once per tree (it keeps lists, not the tree); the buffers passed
 * to run hold the tree built by wl_bvh_build and are writable by kernels (CL_MEM_READ_WRITE).
 * wl_bvh_refit_release is NULL-safe and works on a partly made object. */
#ifndef WL_BVH_REFIT_H
#define WL_BVH_REFIT_H
#include <stdint.h>

#include "bvh.h"
#include "cl_util.h"

typedef struct {
  wl_cl *cl;
  cl_kernel k_packets, k_nodes;
  cl_mem packet_list_buf, node_list_buf;
  size_t packet_list_bytes, node_list_bytes;
  uint32_t num_packets;   /* packets refit (those holding a moving triangle) */
  uint32_t num_nodes;     /* nodes refit (those above such a packet) */
  int levels;             /* launches of refit_nodes */
  uint32_t *level_first;  /* levels + 1 offsets into the node list, deepest level first */
} wl_bvh_refit;

/* Prepares the refit of tree b (ntris triangles): moving[t] != 0 marks triangle t as moving
 * (moving NULL: all of them). */
cl_int wl_bvh_refit_create(wl_cl *cl, const wl_bvh *b, const unsigned char *moving,
                           size_t ntris, wl_bvh_refit *out);
/* Refits the tree in nodes/packets from the triangles tris and positions pos (device
 * buffers); *ms (may be NULL) gets the milliseconds, clFinish included. */
cl_int wl_bvh_refit_run(wl_bvh_refit *f, cl_mem nodes, cl_mem packets, cl_mem tris,
                        cl_mem pos, double *ms);
void wl_bvh_refit_release(wl_bvh_refit *f);

#endif
