/* env_test.cl: entry points over shared/env.h for tests/test_env_light.c. */
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/rng.h"
#include "shared/env.h"

/* out[i] = (direction, pdf) of env_sample with the i-th pair of uniforms of stream seed */
__kernel void t_env_sample(__global const float *tab, uint n, uint seed, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float4 u = rng_u4(i, seed, 0x5eedu, 0u);
  float pdf;
  float3 d = env_sample(tab, u.xy, &pdf);
  out[i] = (float4)(d, pdf);
}

/* out[i] = env_pdf(tab, dirs[i]) */
__kernel void t_env_pdf(__global const float *tab, __global const float4 *dirs, uint n,
                        __global float *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  out[i] = env_pdf(tab, dirs[i].xyz);
}
