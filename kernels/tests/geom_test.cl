/* geom_test.cl: standalone intersection kernels for tests/test_bvh.c and tools/bench.c.
 *
 *   geom_tri_test  ray i against triangle i (verts[3i..3i+2]), tri_intersect_watertight()
 *   geom_closest   rays -> closest hits through the BVH (bvh_closest)
 *   geom_occluded  rays -> 1 if anything is hit with t in (0, tmax), else 0 (bvh_occluded)
 *   geom_brute     rays -> closest hits by testing every packet in order with the same
 *                  4-wide function: the BVH-independent reference
 *   geom_closest_packet  rays -> closest hits, BVH_PACKETS_PER_ITEM (2) packets of
 *                  BVH_PACKET_WIDTH (16) consecutive rays per work-item: launch
 *                  ceil(n / 32) items; order rays so that a packet is coherent (4x4 tiles)
 *   geom_closest_packet_soa  the same on rays and hits kept in packets of 16 (see below)
 *   geom_closest_multi  rays -> closest hits, GEOM_MULTI (4) independent single rays per
 *                  work-item interleaved (bvh_closest_multi): launch ceil(n / 4) items
 *
 * Rays are wl_ray {org, dir} with dir.w = tmax; hits are wl_hit {t, u, v, prim}, prim = -1 and
 * t = INF for a miss. Launch with any work-group size; items beyond n return.
 */
#include "shared/bvh.h"

__kernel void geom_tri_test(__global const wl_f4 *verts, __global const wl_ray *rays,
                            __global wl_hit *hits, uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_ray ray = rays[i];
  float t = INFINITY, u = 0.0f, v = 0.0f;
  int h = tri_intersect_watertight(ray.org.xyz, ray.dir.xyz, verts[3 * i].xyz,
                                   verts[3 * i + 1].xyz, verts[3 * i + 2].xyz, ray.dir.w, &t,
                                   &u, &v);
  wl_hit out;
  out.t = h ? t : INFINITY;
  out.u = h ? u : 0.0f;
  out.v = h ? v : 0.0f;
  out.prim = h ? (int)i : -1;
  hits[i] = out;
}

__kernel void geom_closest(__global const wl_bvh4_node *restrict nodes,
                           __global const wl_tri4 *restrict packets,
                           __global const wl_ray *restrict rays, __global wl_hit *restrict hits,
                           uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_ray ray = rays[i];
  wl_hit h;
  bvh_closest(nodes, packets, ray.org.xyz, ray.dir.xyz, ray.dir.w, &h);
  hits[i] = h;
}

__kernel void geom_occluded(__global const wl_bvh4_node *restrict nodes,
                            __global const wl_tri4 *restrict packets,
                            __global const wl_ray *restrict rays, __global uint *restrict occ,
                            uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_ray ray = rays[i];
  occ[i] = (uint)bvh_occluded(nodes, packets, ray.org.xyz, ray.dir.xyz, ray.dir.w);
}

__kernel void geom_brute(__global const wl_tri4 *restrict packets, uint num_packets,
                         __global const wl_ray *restrict rays, __global wl_hit *restrict hits,
                         uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_ray ray = rays[i];
  bvh_ray r;
  bvh_ray_setup(&r, ray.org.xyz, ray.dir.xyz);
  float tc = ray.dir.w;
  int prim = -1;
  float best_det = 1.0f, best_v = 0.0f, best_w = 0.0f;
  for (uint p = 0; p < num_packets; ++p) {
    float4 t4, det4, v4, w4;
    int4 hm = tri4_packet(&r, packets + p, tc, &t4, &det4, &v4, &w4);
    if (BVH_ANY(hm)) {
      float4 tm = select((float4)INFINITY, t4, hm);
      float mn = min(min(tm.x, tm.y), min(tm.z, tm.w));
      int lane = tm.x == mn ? 0 : (tm.y == mn ? 1 : (tm.z == mn ? 2 : 3));
      tc = mn;
      prim = bvh_lane_i(packets[p].prim, lane);
      best_det = bvh_lane_f(det4, lane);
      best_v = bvh_lane_f(v4, lane);
      best_w = bvh_lane_f(w4, lane);
    }
  }
  wl_hit h;
  h.t = prim >= 0 ? tc : INFINITY;
  h.u = prim >= 0 ? best_v / best_det : 0.0f;
  h.v = prim >= 0 ? best_w / best_det : 0.0f;
  h.prim = prim;
  hits[i] = h;
}

/* BVH_PACKETS_PER_ITEM packets of BVH_PACKET_WIDTH consecutive rays per work-item, traced
 * interleaved (bvh_closest_packets). */
#ifndef BVH_PACKETS_PER_ITEM
#define BVH_PACKETS_PER_ITEM 2
#endif
__kernel void geom_closest_packet(__global const wl_bvh4_node *restrict nodes,
                                  __global const wl_tri4 *restrict packets,
                                  __global const wl_ray *restrict rays,
                                  __global wl_hit *restrict hits, uint n) {
  const uint W = BVH_PACKET_WIDTH, P = BVH_PACKETS_PER_ITEM;
  uint base = get_global_id(0) * W * P;
  if (base >= n) return;
  bvh_packet_in in[BVH_PACKETS_PER_ITEM];
  bvh_packet_hit h[BVH_PACKETS_PER_ITEM];
  for (uint k = 0; k < P; ++k) {
    float o[3][BVH_PACKET_WIDTH], d[4][BVH_PACKET_WIDTH];
    int valid[BVH_PACKET_WIDTH];
    for (uint l = 0; l < W; ++l) {
      uint i = base + k * W + l;
      valid[l] = i < n;
      wl_ray r = rays[i < n ? i : base];
      o[0][l] = r.org.x;
      o[1][l] = r.org.y;
      o[2][l] = r.org.z;
      d[0][l] = r.dir.x;
      d[1][l] = r.dir.y;
      d[2][l] = r.dir.z;
      d[3][l] = r.dir.w;
    }
#if BVH_PACKET_WIDTH == 16
    in[k].ox = vload16(0, o[0]);
    in[k].oy = vload16(0, o[1]);
    in[k].oz = vload16(0, o[2]);
    in[k].dx = vload16(0, d[0]);
    in[k].dy = vload16(0, d[1]);
    in[k].dz = vload16(0, d[2]);
    in[k].tmax = vload16(0, d[3]);
    in[k].valid = vload16(0, valid);
#else
    in[k].ox = vload8(0, o[0]);
    in[k].oy = vload8(0, o[1]);
    in[k].oz = vload8(0, o[2]);
    in[k].dx = vload8(0, d[0]);
    in[k].dy = vload8(0, d[1]);
    in[k].dz = vload8(0, d[2]);
    in[k].tmax = vload8(0, d[3]);
    in[k].valid = vload8(0, valid);
#endif
  }
  bvh_closest_packets(nodes, packets, in, h, (int)P);
  for (uint k = 0; k < P; ++k) {
    float t[BVH_PACKET_WIDTH], u[BVH_PACKET_WIDTH], v[BVH_PACKET_WIDTH];
    int p[BVH_PACKET_WIDTH];
#if BVH_PACKET_WIDTH == 16
    vstore16(h[k].t, 0, t);
    vstore16(h[k].u, 0, u);
    vstore16(h[k].v, 0, v);
    vstore16(h[k].prim, 0, p);
#else
    vstore8(h[k].t, 0, t);
    vstore8(h[k].u, 0, u);
    vstore8(h[k].v, 0, v);
    vstore8(h[k].prim, 0, p);
#endif
    for (uint l = 0; l < W; ++l) {
      uint i = base + k * W + l;
      if (i >= n) break;
      wl_hit o1;
      o1.t = t[l];
      o1.u = u[l];
      o1.v = v[l];
      o1.prim = p[l];
      hits[i] = o1;
    }
  }
}

/* The same with rays and hits in packets of 16 rays (AoSoA, what a wavefront renderer can
 * keep its queues in: one packet loads with 7 vector loads instead of a 16x8 transpose):
 * per 16 rays, the ray block is 8 rows of 16 floats (ox, oy, oz, dx, dy, dz, tmax, unused)
 * and the hit block 4 rows (t, u, v, prim as int bits). BVH_PACKET_WIDTH 8 reads half rows.
 * Launch ceil(n / (BVH_PACKET_WIDTH * BVH_PACKETS_PER_ITEM)) items. */
#if BVH_PACKET_WIDTH == 16
#define GEOM_VLOAD(p) vload16(0, p)
#define GEOM_VSTORE(v, p) vstore16(v, 0, p)
#define GEOM_LANES ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#define GEOM_AS_F(v) as_float16(v)
#else
#define GEOM_VLOAD(p) vload8(0, p)
#define GEOM_VSTORE(v, p) vstore8(v, 0, p)
#define GEOM_LANES ((int8)(0, 1, 2, 3, 4, 5, 6, 7))
#define GEOM_AS_F(v) as_float8(v)
#endif
__kernel void geom_closest_packet_soa(__global const wl_bvh4_node *restrict nodes,
                                      __global const wl_tri4 *restrict packets,
                                      __global const float *restrict rays,
                                      __global float *restrict hits, uint n) {
  const uint W = BVH_PACKET_WIDTH, P = BVH_PACKETS_PER_ITEM;
  uint first = get_global_id(0) * P, npk = (n + W - 1) / W;
  if (first >= npk) return;
  uint cnt = npk - first < P ? npk - first : P;
  bvh_packet_in in[BVH_PACKETS_PER_ITEM];
  bvh_packet_hit h[BVH_PACKETS_PER_ITEM];
  for (uint k = 0; k < cnt; ++k) {
    uint q = (first + k) * W;
    __global const float *r = rays + 128 * (q / 16) + q % 16;
    in[k].ox = GEOM_VLOAD(r);
    in[k].oy = GEOM_VLOAD(r + 16);
    in[k].oz = GEOM_VLOAD(r + 32);
    in[k].dx = GEOM_VLOAD(r + 48);
    in[k].dy = GEOM_VLOAD(r + 64);
    in[k].dz = GEOM_VLOAD(r + 80);
    in[k].tmax = GEOM_VLOAD(r + 96);
    in[k].valid = (bvh_pi)((int)q) + GEOM_LANES < (bvh_pi)((int)n);
  }
  bvh_closest_packets(nodes, packets, in, h, (int)cnt);
  for (uint k = 0; k < cnt; ++k) {
    uint q = (first + k) * W;
    __global float *o = hits + 64 * (q / 16) + q % 16;
    GEOM_VSTORE(h[k].t, o);
    GEOM_VSTORE(h[k].u, o + 16);
    GEOM_VSTORE(h[k].v, o + 32);
    GEOM_VSTORE(GEOM_AS_F(h[k].prim), o + 48);
  }
}

/* GEOM_MULTI (4) consecutive rays per work-item through bvh_closest_multi(): launch
 * ceil(n / GEOM_MULTI) items. */
#ifndef GEOM_MULTI
#define GEOM_MULTI 4
#endif
__kernel void geom_closest_multi(__global const wl_bvh4_node *restrict nodes,
                                 __global const wl_tri4 *restrict packets,
                                 __global const wl_ray *restrict rays,
                                 __global wl_hit *restrict hits, uint n) {
  uint base = get_global_id(0) * GEOM_MULTI;
  if (base >= n) return;
  int cnt = n - base < GEOM_MULTI ? (int)(n - base) : GEOM_MULTI;
  float3 org[GEOM_MULTI], dir[GEOM_MULTI];
  float tmax[GEOM_MULTI];
  wl_hit h[GEOM_MULTI];
  for (int k = 0; k < cnt; ++k) {
    wl_ray r = rays[base + k];
    org[k] = r.org.xyz;
    dir[k] = r.dir.xyz;
    tmax[k] = r.dir.w;
  }
  bvh_closest_multi(nodes, packets, org, dir, tmax, h, cnt);
  for (int k = 0; k < cnt; ++k) hits[base + k] = h[k];
}

/* GEOM_MULTI consecutive rays per work-item through bvh_occluded_multi() (pt_shadow's
 * traversal): occ[i] = 1 when ray i is blocked in (0, tmax). */
__kernel void geom_occluded_multi(__global const wl_bvh4_node *restrict nodes,
                                  __global const wl_tri4 *restrict packets,
                                  __global const wl_ray *restrict rays,
                                  __global uint *restrict occ, uint n) {
  uint base = get_global_id(0) * GEOM_MULTI;
  if (base >= n) return;
  int cnt = n - base < GEOM_MULTI ? (int)(n - base) : GEOM_MULTI;
  float3 org[GEOM_MULTI], dir[GEOM_MULTI];
  float tmax[GEOM_MULTI];
  int o[GEOM_MULTI];
  for (int k = 0; k < cnt; ++k) {
    wl_ray r = rays[base + k];
    org[k] = r.org.xyz;
    dir[k] = r.dir.xyz;
    tmax[k] = r.dir.w;
  }
  bvh_occluded_multi(nodes, packets, org, dir, tmax, o, cnt);
  for (int k = 0; k < cnt; ++k) occ[base + k] = (uint)o[k];
}
