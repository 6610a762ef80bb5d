/* sheets_test.cl: pt_sheets_occlude (kernels/shared/sheets.h) on an array of segments, for
 * tests/test_sheets.c. rays[i] = {org, dir with tmax in w}; out[i] = 1 when the test says
 * the segment is occluded, else 0. */
#include "shared/sheets.h"

__kernel void sheets_occlude(__constant wl_frame_params *fp, __global const wl_ray *rays,
                             __global int *out, uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  out[i] = pt_sheets_occlude(fp, rays[i].org.xyz, rays[i].dir.xyz, rays[i].dir.w);
}
