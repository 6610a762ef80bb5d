/* kdtree.h: builds the photon kd-tree on the device (kernels/shared/kdtree.h).
 *
 * The tree is a balanced, left-balanced kd-tree in heap layout: after wl_kdtree_build,
 * photons[i] is node i, its children are 2i+1 and 2i+2, pos.w bits 0-1 hold the split axis
 * (0/1/2) or WL_PH_LEAF (3) for a node without children, the WL_PHF_* flag bits and power are
 * preserved exactly, and the photons are only permuted (NaN coordinates aside, see Rules).
 * The queries (kd_knn, kd_radius_sum) are device functions in kernels/shared/kdtree.h; their
 * contract is written there. The build kernels are kernels/kdtree_build.cl.
 *
 * Rules:
 *  - prog is a built program that #includes kernels/kdtree_build.cl (a test program in
 *    kernels/tests/); the kd_build_* kernels come from it. wl_kdtree_init_own builds
 *    kdtree_build.cl by itself (the renderer's way).
 *  - The build runs on cl->queue and ends with clFinish; photons must not be in use by other
 *    queues meanwhile. Positions must be finite: a NaN coordinate becomes +inf (the photon
 *    is kept) and can hide its subtree from the queries.
 *  - n < 2^30. The scratch buffer grows to the largest n seen and lives until release; the build
 *    needs wl_kdtree_scratch_bytes(n) besides the photons.
 *  - The host only orchestrates level launches: levels with few nodes run one node per
 *    work-group (kd_build_level), the rest one subtree per work-item (kd_build_subtree).
 */
#ifndef WL_KDTREE_HOST_H
#define WL_KDTREE_HOST_H
#include <stdint.h>
#include "cl_util.h"

/* Levels 0 .. WL_KDTREE_HOST_LEVELS-1 are built one node per work-group (kd_build_level),
 * the rest one subtree per work-item (kd_build_subtree). */
#define WL_KDTREE_HOST_LEVELS 7

typedef struct {
  cl_kernel k_init, k_level, k_subtree, k_gather;
  cl_mem copy_buf; /* wl_photon per photon: the working array */
  void *copy_host; /* its memory (CL_MEM_USE_HOST_PTR, huge pages) */
  uint32_t capacity;  /* photons the scratch buffer holds */
  size_t scratch_bytes;
  double last_ms;
  int profile;          /* set: clFinish after each phase and fill phase_ms (slower) */
  double phase_ms[4];   /* init, levels (kd_build_level), subtrees, gather of the top */
} wl_kdtree;

/* photon_pack_dir of kernels/shared/photon.h on the host: a unit direction d (d != 0) as the
 * octahedral 16+16-bit word that wl_photon.power.w holds (as float bits), for photon records
 * written by the host (tests, bench). */
uint32_t wl_photon_pack_dir(const double d[3]);

/* Creates the build kernels from prog (kd is zeroed first). On failure kd is left released. */
cl_int wl_kdtree_init(wl_cl *cl, cl_program prog, wl_kdtree *kd);
/* The same from kernels/kdtree_build.cl built as a program of its own (no options; memoized
 * by cl like every program), so a kd-tree needs no renderer program. */
cl_int wl_kdtree_init_own(wl_cl *cl, wl_kdtree *kd);
/* Rearranges photons[0..n) (a device buffer of wl_photon) into heap order in place, writing
 * the axis bits. n = 0 and 1 work. ms: build time (ms, clFinish included), may be NULL. */
cl_int wl_kdtree_build(wl_cl *cl, wl_kdtree *kd, cl_mem photons, uint32_t n, double *ms);
/* NULL-safe, idempotent. */
void wl_kdtree_release(wl_cl *cl, wl_kdtree *kd);
/* Device memory the build needs besides the photons (bytes): 32 bytes a photon, rounded up
 * to 2 MiB; 0 for n = 0. */
size_t wl_kdtree_scratch_bytes(uint32_t n);
#endif
