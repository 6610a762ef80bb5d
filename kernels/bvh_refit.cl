#line 2 "bvh_refit.cl"
/* bvh_refit.cl: the BVH4's bounds refit after its triangles moved (host/bvh_refit.c). A
 * program of its own, built without the scene's options.
 *
 * refit_packets: one work-item a packet of the list; From: the moved positions; To: the
 *   packet's vertex lanes (a degenerate triangle's lanes zero, as host/bvh.c makes them).
 * refit_nodes: one work-item a node of one level of the list; From: the positions (leaf
 *   lanes: the bounds of the leaf's triangles, read through the packets' prims) and the
 *   nodes one level deeper, already refit (inner lanes: the union of the child's lanes);
 *   To: the node's lane bounds. The host runs the levels deepest first, so every child is
 *   refit before its parent (invariant: after level l, every listed node at depth >= l
 *   bounds exactly the triangles below it). The tree's shape and its child and prim
 *   references never change.
 * Min and max are written as host/bvh.c's comparisons (a < b ? a : b), so bounds are the
 * exact extremes of the vertex floats. */
#include "shared/wl_types.h"

#ifdef cl_khr_fp64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif

static float refit_min(float a, float b) { return a < b ? a : b; }
static float refit_max(float a, float b) { return a > b ? a : b; }

/* Degenerate as host/bvh.c's tri_degenerate: |e1 x e2|^2 <= 1e-12 |e1|^2 |e2|^2, in double
 * where the device has it. */
static int refit_degenerate(float4 a, float4 b, float4 d) {
#ifdef cl_khr_fp64
  double3 e1 = convert_double3(b.xyz) - convert_double3(a.xyz);
  double3 e2 = convert_double3(d.xyz) - convert_double3(a.xyz);
  double nx = e1.y * e2.z - e1.z * e2.y, ny = e1.z * e2.x - e1.x * e2.z;
  double nz = e1.x * e2.y - e1.y * e2.x;
  double n2 = nx * nx + ny * ny + nz * nz;
  double l1 = e1.x * e1.x + e1.y * e1.y + e1.z * e1.z;
  double l2 = e2.x * e2.x + e2.y * e2.y + e2.z * e2.z;
  return !(n2 > 1e-12 * l1 * l2) || isinf(n2) || isnan(n2);
#else
  float3 e1 = b.xyz - a.xyz, e2 = d.xyz - a.xyz, n = cross(e1, e2);
  float n2 = dot(n, n);
  return !(n2 > 1e-12f * dot(e1, e1) * dot(e2, e2)) || isinf(n2) || isnan(n2);
#endif
}

/* From: list[0..n) packet indices. To: their lanes' vertices. */
__kernel void refit_packets(__global wl_tri4 *packets, __global const uint *list, uint n,
                            __global const wl_tri *tris, __global const float4 *pos) {
  uint i = get_global_id(0);
  if (i >= n) return;
  __global wl_tri4 *pk = &packets[list[i]];
  __global float *f = (__global float *)pk; /* v0x v0y v0z v1x v1y v1z v2x v2y v2z: 4 lanes */
  const int4 prim = pk->prim;
  for (int lane = 0; lane < 4; ++lane) {
    const int id = lane == 0 ? prim.x : lane == 1 ? prim.y : lane == 2 ? prim.z : prim.w;
    if (id < 0) continue;
    const wl_tri t = tris[id];
    float4 v[3] = {pos[t.v0], pos[t.v1], pos[t.v2]};
    const int zero = refit_degenerate(v[0], v[1], v[2]);
    for (int k = 0; k < 3; ++k) {
      f[(3 * k + 0) * 4 + lane] = zero ? 0.0f : v[k].x;
      f[(3 * k + 1) * 4 + lane] = zero ? 0.0f : v[k].y;
      f[(3 * k + 2) * 4 + lane] = zero ? 0.0f : v[k].z;
    }
  }
}

/* The bounds lo, hi (xyz) of the triangles of leaf reference c. */
static void refit_leaf(int c, __global const wl_tri4 *packets, __global const wl_tri *tris,
                       __global const float4 *pos, float4 *lo, float4 *hi) {
  const uint u = ~(uint)c, first = u >> WL_BVH_LEAF_SHIFT;
  const uint np = (u & ((1u << WL_BVH_LEAF_SHIFT) - 1u)) + 1u;
  *lo = (float4)(INFINITY), *hi = (float4)(-INFINITY);
  for (uint p = first; p < first + np; ++p) {
    const int4 prim = packets[p].prim;
    for (int lane = 0; lane < 4; ++lane) {
      const int id = lane == 0 ? prim.x : lane == 1 ? prim.y : lane == 2 ? prim.z : prim.w;
      if (id < 0) continue;
      const wl_tri t = tris[id];
      const float4 v[3] = {pos[t.v0], pos[t.v1], pos[t.v2]};
      for (int k = 0; k < 3; ++k) {
        lo->x = refit_min(v[k].x, lo->x), hi->x = refit_max(v[k].x, hi->x);
        lo->y = refit_min(v[k].y, lo->y), hi->y = refit_max(v[k].y, hi->y);
        lo->z = refit_min(v[k].z, lo->z), hi->z = refit_max(v[k].z, hi->z);
      }
    }
  }
}

/* The union lo, hi of inner node c's four lanes (empty lanes are +INF / -INF: neutral). */
static void refit_inner(int c, __global const wl_bvh4_node *nodes, float4 *lo, float4 *hi) {
  __global const float *f = (__global const float *)&nodes[c];
  *lo = (float4)(INFINITY), *hi = (float4)(-INFINITY);
  for (int k = 0; k < 4; ++k) {
    lo->x = refit_min(lo->x, f[0 + k]), hi->x = refit_max(hi->x, f[4 + k]);
    lo->y = refit_min(lo->y, f[8 + k]), hi->y = refit_max(hi->y, f[12 + k]);
    lo->z = refit_min(lo->z, f[16 + k]), hi->z = refit_max(hi->z, f[20 + k]);
  }
}

/* From: list[first .. first + n), nodes of one level whose children are refit. To: their
 * lanes' bounds. */
__kernel void refit_nodes(__global wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                          __global const wl_tri *tris, __global const float4 *pos,
                          __global const uint *list, uint first, uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  const uint id = list[first + i];
  const int4 ch = nodes[id].child;
  float4 lo[4], hi[4];
  for (int k = 0; k < 4; ++k) {
    const int c = k == 0 ? ch.x : k == 1 ? ch.y : k == 2 ? ch.z : ch.w;
    lo[k] = (float4)(INFINITY), hi[k] = (float4)(-INFINITY);
    if (c == WL_BVH_EMPTY) continue;
    if (c >= 0) refit_inner(c, nodes, &lo[k], &hi[k]);
    else refit_leaf(c, packets, tris, pos, &lo[k], &hi[k]);
  }
  /* written after every lane is read: a node never reads itself, but keep reads first */
  nodes[id].min_x = (float4)(lo[0].x, lo[1].x, lo[2].x, lo[3].x);
  nodes[id].max_x = (float4)(hi[0].x, hi[1].x, hi[2].x, hi[3].x);
  nodes[id].min_y = (float4)(lo[0].y, lo[1].y, lo[2].y, lo[3].y);
  nodes[id].max_y = (float4)(hi[0].y, hi[1].y, hi[2].y, hi[3].y);
  nodes[id].min_z = (float4)(lo[0].z, lo[1].z, lo[2].z, lo[3].z);
  nodes[id].max_z = (float4)(hi[0].z, hi[1].z, hi[2].z, hi[3].z);
}
