/* pm_test.cl: the photon-map estimates of kernels/shared/pm.h, for tests/test_pm.c, with the
 * kd-tree build (kdtree_build.cl, for host/kdtree.c) and pm_precompute (precompute.cl). */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/pm.h"
#include "kdtree_build.cl"
#include "precompute.cl"

/* out[i] = irradiance at q[i].xyz (normal nrm[i].xyz) from the photons of mask in ph, with
 * k nearest (<= KD_MAX_K), max radius^2 max_r2, cone constant cone_k. */
__kernel void t_pm_irradiance(__global const wl_photon *ph, uint n, __global const float4 *q,
                              __global const float4 *nrm, uint nq, uint mask, int k,
                              float max_r2, float cone_k, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  pm_knobs kn = {k, max_r2, cone_k, 0.0f};
  out[i] = (float4)(pm_irradiance(ph, n, q[i].xyz, nrm[i].xyz, mask, &kn), 0.0f);
}

/* out[i] = pm_irradiance at photon i of the tree ph (its position and side, the photons of
 * mask) for the photons marked WL_PHF_IRR_PICK, 0 for the others: one kd_knn search a pick,
 * what pm_precompute's batches must reproduce. */
__kernel void t_pm_pick_irradiance(__global const wl_photon *ph, uint n, uint mask, int k,
                                   float max_r2, float cone_k, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_photon p = ph[i];
  pm_knobs kn = {k, max_r2, cone_k, 0.0f};
  out[i] = (as_uint(p.pos.w) & WL_PHF_IRR_PICK)
               ? (float4)(pm_irradiance(ph, n, p.pos.xyz, photon_normal(&p), mask, &kn), 0.0f)
               : (float4)(0.0f);
}
