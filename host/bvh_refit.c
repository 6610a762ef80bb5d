/* bvh_refit.c: the BVH4 refit on the device (contract in bvh_refit.h; kernels in
 * kernels/bvh_refit.cl). Once: the packets that hold a moving triangle, and the nodes above
 * them grouped by depth (a depth-first walk from the root), uploaded as two index lists.
 * Per run: refit_packets over the packet list, then refit_nodes once a level from the
 * deepest up. */
#include "bvh_refit.h"

#include <stdlib.h>
#include <string.h>

#include "wl_log.h"

#define REFIT_LOCAL 64

/* Whether packet p holds a moving triangle. */
static int packet_moving(const wl_bvh *b, size_t p, const unsigned char *moving, size_t ntris) {
  for (int lane = 0; lane < 4; ++lane) {
    const int32_t id = b->packets[p].prim.s[lane];
    if (id >= 0 && (size_t)id < ntris && (!moving || moving[id])) return 1;
  }
  return 0;
}

/* Marks node i and the nodes below it: depth[] their depth (root 0), dyn[] whether a moving
 * packet is below them; returns dyn[i]. */
static int walk(const wl_bvh *b, const unsigned char *pk_dyn, uint32_t i, int d, int *depth,
                unsigned char *dyn) {
  int any = 0;
  depth[i] = d;
  for (int k = 0; k < 4; ++k) {
    const int32_t c = b->nodes[i].child.s[k];
    if (c == WL_BVH_EMPTY) continue;
    if (c >= 0) {
      any |= walk(b, pk_dyn, (uint32_t)c, d + 1, depth, dyn);
      continue;
    }
    const uint32_t u = ~(uint32_t)c, first = u >> WL_BVH_LEAF_SHIFT;
    const uint32_t np = (u & ((1u << WL_BVH_LEAF_SHIFT) - 1u)) + 1u;
    for (uint32_t p = first; p < first + np; ++p) any |= pk_dyn[p];
  }
  dyn[i] = (unsigned char)any;
  return any;
}

/* The node list (moving nodes, deepest level first) and its level offsets. */
static int node_lists(const wl_bvh *b, const unsigned char *pk_dyn, wl_bvh_refit *f,
                      uint32_t **list) {
  const size_t nn = b->num_nodes;
  int *depth = malloc((nn ? nn : 1) * sizeof *depth);
  unsigned char *dyn = calloc(nn ? nn : 1, 1);
  int ok = depth && dyn, maxd = -1;
  *list = NULL;
  if (ok && nn) walk(b, pk_dyn, 0, 0, depth, dyn);
  for (size_t i = 0; ok && i < nn; ++i)
    if (dyn[i] && depth[i] > maxd) maxd = depth[i];
  f->levels = maxd + 1;
  ok = ok && (f->level_first = calloc((size_t)f->levels + 1, sizeof *f->level_first)) &&
       (*list = malloc((nn ? nn : 1) * sizeof **list));
  uint32_t n = 0;
  for (int lv = 0; ok && lv < f->levels; ++lv) { /* level lv of the list is depth maxd - lv */
    f->level_first[lv] = n;
    for (size_t i = 0; i < nn; ++i)
      if (dyn[i] && depth[i] == maxd - lv) (*list)[n++] = (uint32_t)i;
  }
  if (ok) f->level_first[f->levels] = n;
  f->num_nodes = n;
  free(depth);
  free(dyn);
  return ok ? 0 : -1;
}

cl_int wl_bvh_refit_create(wl_cl *cl, const wl_bvh *b, const unsigned char *moving,
                           size_t ntris, wl_bvh_refit *f) {
  cl_int err = CL_SUCCESS;
  cl_program prog = NULL; /* memoized by cl, which releases it */
  uint32_t *plist = NULL, *nlist = NULL;
  unsigned char *pk_dyn = calloc(b->num_packets ? b->num_packets : 1, 1);
  memset(f, 0, sizeof *f);
  f->cl = cl;
  if (!pk_dyn || !(plist = malloc((b->num_packets ? b->num_packets : 1) * sizeof *plist))) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  for (size_t p = 0; p < b->num_packets; ++p)
    if ((pk_dyn[p] = (unsigned char)packet_moving(b, p, moving, ntris)))
      plist[f->num_packets++] = (uint32_t)p;
  if (node_lists(b, pk_dyn, f, &nlist)) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(wl_cl_program(cl, "bvh_refit.cl", "", &prog));
  CL_CHECK(wl_cl_kernel(cl, prog, "refit_packets", &f->k_packets));
  CL_CHECK(wl_cl_kernel(cl, prog, "refit_nodes", &f->k_nodes));
  f->packet_list_bytes = (f->num_packets ? f->num_packets : 1) * sizeof *plist;
  f->node_list_bytes = (f->num_nodes ? f->num_nodes : 1) * sizeof *nlist;
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, f->packet_list_bytes,
                        plist, &f->packet_list_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, f->node_list_bytes, nlist,
                        &f->node_list_buf));
fail:
  free(pk_dyn);
  free(plist);
  free(nlist);
  if (err != CL_SUCCESS) wl_bvh_refit_release(f);
  return err;
}

cl_int wl_bvh_refit_run(wl_bvh_refit *f, cl_mem nodes, cl_mem packets, cl_mem tris,
                        cl_mem pos, double *ms) {
  cl_int err = CL_SUCCESS;
  const double t0 = wl_now();
  if (f->num_packets) {
    CL_CHECK(wl_cl_args(f->k_packets, 5, WL_ARG(packets), WL_ARG(f->packet_list_buf),
                        WL_ARG(f->num_packets), WL_ARG(tris), WL_ARG(pos)));
    CL_CHECK(wl_cl_run1d(f->cl, f->k_packets, f->num_packets, REFIT_LOCAL));
  }
  for (int lv = 0; lv < f->levels; ++lv) {
    const cl_uint first = f->level_first[lv], n = f->level_first[lv + 1] - first;
    CL_CHECK(wl_cl_args(f->k_nodes, 7, WL_ARG(nodes), WL_ARG(packets), WL_ARG(tris),
                        WL_ARG(pos), WL_ARG(f->node_list_buf), WL_ARG(first), WL_ARG(n)));
    /* in-order queue: each level's launch starts after the deeper one has finished */
    CL_CHECK(wl_cl_run1d(f->cl, f->k_nodes, n, REFIT_LOCAL));
  }
  CL_CHECK(clFinish(f->cl->queue));
  if (ms) *ms = (wl_now() - t0) * 1e3;
fail:
  return err;
}

void wl_bvh_refit_release(wl_bvh_refit *f) {
  if (!f) return;
  if (f->k_packets) clReleaseKernel(f->k_packets);
  if (f->k_nodes) clReleaseKernel(f->k_nodes);
  if (f->cl) {
    wl_cl_release(f->cl, &f->packet_list_buf, f->packet_list_bytes);
    wl_cl_release(f->cl, &f->node_list_buf, f->node_list_bytes);
  }
  free(f->level_first);
  memset(f, 0, sizeof *f);
}
