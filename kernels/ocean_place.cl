#line 2 "ocean_place.cl"
/* ocean_place.cl: an FFT ocean's evaluated lattice into the scene's vertices, on the device
 * (host/animate.c), so that an animation's frames never take the sea through the host. A
 * program of its own; -DPLACE_DOUBLE=1 where the device has double (host/animate.c asks).
 *
 * ocean_place: one work-item a lattice vertex of one ocean; From: the ocean's device fields
 *   (host/ocean.c: disp = (-lambda Dx, h, -lambda Dz, J), the unit normal) and the lattice's
 *   coordinates at rest; To: its scene vertex and normal, computed as host/scene_ocean.c's
 *   wl_scene_apply_ocean computes them (with PLACE_DOUBLE in double, then rounded to float:
 *   the same floats), and the bounds of the ocean's vertices, reduced per work-group, then
 *   one atomic min and max a group on order-preserving integer keys of the floats. */
#include "shared/wl_types.h"

#ifndef PLACE_DOUBLE
#define PLACE_DOUBLE 0
#endif
#if PLACE_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double place_real; /* the rest coordinates: exact as the host's doubles */
#else
typedef float place_real;  /* without double: within one float rounding of the host */
#endif

#define PLACE_WG 64 /* the work-group (its local reduction) */

/* Order-preserving int key of a float (no NaN): a < b <=> key(a) < key(b). */
static int refit_key(float f) {
  const int i = as_int(f);
  return i < 0 ? i ^ 0x7fffffff : i;
}

/* From: the ocean's disp and nrm (N x N, index j N + i), the rest coordinates rest[0..nx)
 * (x of each column) and rest[nx..nx+nz) (z of each row), and y_m. Lattice vertex (c, r)
 * samples grid column (col0 + c) mod N, row (row0 + r) mod N. To: pos and nrm at
 * first_vert + r nx + c; bounds[at..at+3) the min keys, [at+3..at+6) the max keys of the
 * vertices (atomic: the caller fills them with INT_MAX and INT_MIN first). */
__kernel __attribute__((reqd_work_group_size(PLACE_WG, 1, 1)))
void ocean_place(__global const float4 *disp, __global const float4 *nrm_in,
                 __global const place_real *rest, place_real y_m, uint n, uint nx, uint nz,
                 uint col0, uint row0, uint first_vert, __global float4 *pos,
                 __global float4 *nrm, __global int *bounds, uint at) {
  __local int red[6][PLACE_WG];
  const uint i = get_global_id(0), l = get_local_id(0);
  int key[6] = {INT_MAX, INT_MAX, INT_MAX, INT_MIN, INT_MIN, INT_MIN};
  if (i < nx * nz) {
    const uint r = i / nx, c = i - r * nx;
    const uint g = ((row0 + r) & (n - 1u)) * n + ((col0 + c) & (n - 1u));
    const float4 d = disp[g];
    const float4 p = (float4)((float)(rest[c] + (place_real)d.x), (float)(y_m + (place_real)d.y),
                              (float)(rest[nx + r] + (place_real)d.z), 0.0f);
    pos[first_vert + i] = p;
    nrm[first_vert + i] = (float4)(nrm_in[g].xyz, 0.0f);
    key[0] = key[3] = refit_key(p.x);
    key[1] = key[4] = refit_key(p.y);
    key[2] = key[5] = refit_key(p.z);
  }
  for (int a = 0; a < 6; ++a) red[a][l] = key[a];
  barrier(CLK_LOCAL_MEM_FENCE);
  for (uint s = PLACE_WG / 2; s > 0; s >>= 1) {
    if (l < s)
      for (int a = 0; a < 6; ++a)
        red[a][l] = a < 3 ? min(red[a][l], red[a][l + s]) : max(red[a][l], red[a][l + s]);
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (l == 0) {
    for (int a = 0; a < 3; ++a) atomic_min(&bounds[at + a], red[a][0]);
    for (int a = 3; a < 6; ++a) atomic_max(&bounds[at + a], red[a][0]);
  }
}
