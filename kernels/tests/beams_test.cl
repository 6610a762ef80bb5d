/* beams_test.cl: thin entry points over shared/beams.h for tests/test_beams.c, one camera
 * segment per work-item.
 *
 * A query is 3 float4 at q[3 i ...]:
 *   q0 = (o, s1)    q1 = (d, as_float(first beam))
 *   q2 = as uint4 (medium, depth limit, biweight, beams: the query reads [first, first + beams))
 * Results: out[i] = (estimate, as_float(beams counted)). */
#include "shared/wl_types.h"
#include "shared/beams.h"

#define BEAM_DEV_OFFSETOF(type, field) ((uint)((size_t)&(((type *)0)->field)))
#define BEAM_STORE(x) out[1 + n++] = (uint)(x);

/* out[0] = number of entries, then WL_BEAM_LAYOUT_LIST as the device compiler sees it. */
__kernel void t_beam_layout(__global uint *out) {
  if (get_global_id(0) != 0) return;
  uint n = 0;
  WL_BEAM_LAYOUT_LIST(BEAM_STORE, BEAM_DEV_OFFSETOF)
  out[0] = n;
}

/* Every beam of the query's range of the plain array, one after the other (beams_sum_all). */
__kernel void t_beam_sum_all(__global const wl_beam *beams, __global const wl_medium *med,
                             __global const float4 *q, uint nq, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  float4 q0 = q[3u * i], q1 = q[3u * i + 1u];
  uint4 q2 = as_uint4(q[3u * i + 2u]);
  uint used = 0u;
  float3 L = beams_sum_all(beams + as_uint(q1.w), q2.w, q0.xyz, q1.xyz, q0.w, q2.x, q2.y, *med,
                           (int)q2.z, &used);
  out[i] = (float4)(L, as_float(used));
}

/* The BVH walk (beams_gather) over the tree's leaf-ordered beams (count entries); the query's
 * first is ignored. */
__kernel void t_beam_gather(__global const wl_bvh4_node *nodes, __global const wl_beam *beams,
                            uint count, __global const wl_medium *med,
                            __global const float4 *q, uint nq, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  float4 q0 = q[3u * i], q1 = q[3u * i + 1u];
  uint4 q2 = as_uint4(q[3u * i + 2u]);
  uint used = 0u;
  float3 L = beams_gather(nodes, beams, count, q0.xyz, q1.xyz, q0.w, q2.x, q2.y, *med,
                          (int)q2.z, &used);
  out[i] = (float4)(L, as_float(used));
}
