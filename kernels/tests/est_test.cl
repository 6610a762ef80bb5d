/* est_test.cl: pm's error-estimate sums of kd_splat_sum (WL_PM_BIAS_EST, shared/kdtree.h) for
 * tests/test_estimate.c: one sample-point query per work-item over a prepared map (photons in
 * tree order and their reach boxes, as pm_splat reads them). */
#define WL_PM_BIAS_EST 1
#include "shared/kdtree.h"
#include "kdtree_build.cl"

/* Query i at q[i].xyz (no side filter, no flattening, every photon type):
 * out[4i] = the estimate, out[4i + 1..3] = its kd_splat_err sums d, g0, g1. */
__kernel void t_splat_err(__global const wl_photon *ph, __global const float4 *reach, uint n,
                          __global const float4 *q, uint nq, float cone_k,
                          __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  kd_splat_err e = {(float3)(0.0f), (float3)(0.0f), (float3)(0.0f)};
  float3 s = kd_splat_sum(ph, reach, n, q[i].xyz, (float3)(0.0f), 0.0f, WL_PHF_ANY, cone_k, &e);
  out[4u * i] = (float4)(s, 0.0f);
  out[4u * i + 1u] = (float4)(e.d, 0.0f);
  out[4u * i + 2u] = (float4)(e.g0, 0.0f);
  out[4u * i + 3u] = (float4)(e.g1, 0.0f);
}
