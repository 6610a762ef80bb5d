/* volume_test.cl: the volume radiance estimates (shared/volume.h) for tests/test_volume.c, one
 * query per work-item, plus the kd-tree build kernels (kdtree_build.cl, for host/kdtree.c).
 *
 * A query is 5 float4 at q[5 i ...]:
 *   q0 = (o or x, t0)      q1 = (d, t1)      q2 = (sigma_t, r)
 *   q3 = (g, max_r2, jitter, unused)
 *   q4 = as uint4: (mask, biweight, k, steps)
 * Results: two float4 per query at out[2 i ...]:
 *   api = 0: out0 = (estimate, as_float(photon count)), out1 = (r^2 used by vol_point, 0, 0, 0)
 *            (vol_beam_full / vol_point_full);
 *   api = 1: out0 = (estimate through the public vol_beam / vol_beam_k / vol_point, 0),
 *            out1 = 0. */
#include "shared/volume.h"
#include "kdtree_build.cl"

__kernel void t_vol_beam(__global const wl_photon *ph, uint n, __global const float4 *q, uint nq,
                         uint api, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  float4 q0 = q[5u * i], q1 = q[5u * i + 1u], q2 = q[5u * i + 2u], q3 = q[5u * i + 3u];
  uint4 q4 = as_uint4(q[5u * i + 4u]);
  float3 L;
  uint cnt = 0u;
  if (api == 0u)
    L = vol_beam_full(ph, n, q0.xyz, q1.xyz, q0.w, q1.w, q2.w, q2.xyz, q3.x, q4.x, (int)q4.y,
                      &cnt);
  else if (q4.y == 0u)
    L = vol_beam(ph, n, q0.xyz, q1.xyz, q0.w, q1.w, q2.w, q2.xyz, q3.x, q4.x);
  else
    L = vol_beam_k(ph, n, q0.xyz, q1.xyz, q0.w, q1.w, q2.w, q2.xyz, q3.x, q4.x, (int)q4.y);
  out[2u * i] = (float4)(L, as_float(cnt));
  out[2u * i + 1u] = (float4)(0.0f);
}

__kernel void t_vol_point(__global const wl_photon *ph, uint n, __global const float4 *q,
                          uint nq, uint api, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  float4 q0 = q[5u * i], q1 = q[5u * i + 1u], q3 = q[5u * i + 3u];
  uint4 q4 = as_uint4(q[5u * i + 4u]);
  float3 L;
  uint cnt = 0u;
  float r2 = 0.0f;
  if (api == 0u)
    L = vol_point_full(ph, n, q0.xyz, q1.xyz, (int)q4.z, q3.y, q3.x, q4.x, &cnt, &r2);
  else
    L = vol_point(ph, n, q0.xyz, q1.xyz, (int)q4.z, q3.y, q3.x, q4.x);
  out[2u * i] = (float4)(L, as_float(cnt));
  out[2u * i + 1u] = (float4)(r2, 0.0f, 0.0f, 0.0f);
}

__kernel void t_vol_march(__global const wl_photon *ph, uint n, __global const float4 *q,
                          uint nq, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  float4 q0 = q[5u * i], q1 = q[5u * i + 1u], q2 = q[5u * i + 2u], q3 = q[5u * i + 3u];
  uint4 q4 = as_uint4(q[5u * i + 4u]);
  float3 L = vol_march(ph, n, q0.xyz, q1.xyz, q0.w, q1.w, q4.w, q3.z, (int)q4.z, q3.y, q2.xyz,
                       q3.x, q4.x);
  out[2u * i] = (float4)(L, 0.0f);
  out[2u * i + 1u] = (float4)(0.0f);
}
