/* pm_test.cl: the photon-map estimates of kernels/shared/pm.h, for tests/test_pm.c. */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/pm.h"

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
