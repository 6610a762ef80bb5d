/* sky_test.cl: entry points over shared/sky.h for tests/test_sky.c. */
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/sky.h"

/* out[i] = (sky_radiance(blk, dirs[i]), 0) */
__kernel void t_sky_radiance(__global const float *blk, __global const float4 *dirs, uint n,
                             __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  out[i] = (float4)(sky_radiance(blk, dirs[i].xyz), 0.0f);
}
