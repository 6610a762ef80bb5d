/* bvh.h (device): ray queries against the BVH4 built by host/bvh.c.
 *
 *   bvh_closest(nodes, packets, org, dir, tmax, &hit)  closest hit with t in (0, tmax)
 *   bvh_occluded(nodes, packets, org, dir, tmax)       any hit with t in (0, tmax)
 *   tri_intersect_watertight(org, dir, a, b, c, tmax, &t, &u, &v)   one triangle
 *
 * Hits report hit->prim (triangle index), hit->t and barycentrics u, v with
 * point = (1-u-v) V0 + u V1 + v V2. No backface culling. dir need not be unit length; t is in
 * units of dir. Coordinates up to about 1e12 in magnitude.
 *
 * Triangle test: Woop, Benthin, Wald 2013, "Watertight Ray/Triangle Intersection". The ray is
 * sheared so that it runs along +z of its dominant axis; the three edge functions
 * U = E(C,B), V = E(A,C), W = E(B,A) (E(P,Q) = Px Qy - Py Qx) are computed in float with FP
 * contraction off, so a shared edge gets exactly negated values from its two triangles. The
 * paper recomputes an exact zero in double; OpenCL may lack double, so instead an edge value
 * of exactly 0 is compatible with either sign (a ray through an edge or vertex hits every
 * triangle touching it, none can let it through) and det = U+V+W == 0 (edge-on ray,
 * degenerate projection) is a miss. tri_intersect_watertight() also rejects degenerate
 * triangles (sin of the angle below ~1e-6); for packets host/bvh.c zeroes such lanes.
 *
 * Traversal: one ray per work-item, SIMD from float4 lanes (PoCL does not vectorise a
 * divergent loop across work-items). Slab test of four children against the ray with a safe
 * reciprocal direction (|d| < 1e-30 replaced by +-1e-30: no INF*0 NaN), entry distances
 * shrunk and exit distances grown by 2^-16 relative, which covers the slab rounding (Ize
 * 2013 needs 1 + 2 gamma(3)) and the rounding slack of the triangle test; children are
 * visited nearest first and skipped when their entry lies beyond the closest hit. The stack
 * holds WL_BVH_STACK entries in private memory; the builder bounds the depth to fit.
 *
 * Rules: include after shared/wl_types.h (included here); build without
 * -cl-fast-relaxed-math (the watertight property needs IEEE float); host/bvh.c mirrors these
 * operations in wl_bvh_closest_cpu(): change both together.
 */
#ifndef WL_BVH_DEVICE_H
#define WL_BVH_DEVICE_H
#include "shared/wl_types.h"

#define BVH_BOX_SHRINK (1.0f - 1.0f / 65536.0f)
#define BVH_BOX_GROW (1.0f + 1.0f / 65536.0f)
#define BVH_TINY_DIR 1e-30f

/* Per-ray constants, computed once. */
typedef struct {
  float3 org, inv;    /* inv: safe reciprocal of dir */
  int nx, ny, nz;     /* float4 index of the near-plane array in a node, per axis */
  int kx, ky, kz;     /* shear permutation: kz = dominant axis */
  float sx, sy, sz;   /* shear constants */
  float ox, oy, oz;   /* origin permuted to (kx, ky, kz) */
} bvh_ray;

static inline float bvh_comp(float3 v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }

static inline float bvh_safe_inv(float d) {
  return 1.0f / (fabs(d) < BVH_TINY_DIR ? copysign(BVH_TINY_DIR, d) : d);
}

static inline void bvh_ray_setup(bvh_ray *r, float3 org, float3 dir) {
  r->org = org;
  r->inv = (float3)(bvh_safe_inv(dir.x), bvh_safe_inv(dir.y), bvh_safe_inv(dir.z));
  r->nx = r->inv.x < 0.0f ? 1 : 0;
  r->ny = r->inv.y < 0.0f ? 3 : 2;
  r->nz = r->inv.z < 0.0f ? 5 : 4;
  float ax = fabs(dir.x), ay = fabs(dir.y), az = fabs(dir.z);
  int kz = ax > ay ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
  int kx = kz == 2 ? 0 : kz + 1;
  int ky = kx == 2 ? 0 : kx + 1;
  if (bvh_comp(dir, kz) < 0.0f) {
    int s = kx;
    kx = ky;
    ky = s;
  }
  r->kx = kx;
  r->ky = ky;
  r->kz = kz;
  float dz = bvh_comp(dir, kz);
  r->sx = bvh_comp(dir, kx) / dz;
  r->sy = bvh_comp(dir, ky) / dz;
  r->sz = 1.0f / dz;
  r->ox = bvh_comp(org, kx);
  r->oy = bvh_comp(org, ky);
  r->oz = bvh_comp(org, kz);
}

/* The 4-wide watertight test on vertices already permuted to (kx, ky, kz). Returns the lane
 * mask of hits with t in (0, tc); t, det, V, W per lane (u = V/det, v = W/det). */
static inline int4 tri4_intersect(const bvh_ray *r, float4 akx, float4 aky, float4 akz,
                                  float4 bkx, float4 bky, float4 bkz, float4 ckx, float4 cky,
                                  float4 ckz, float tc, float4 *t, float4 *det, float4 *vv,
                                  float4 *ww) {
#pragma OPENCL FP_CONTRACT OFF
  akx -= r->ox;
  aky -= r->oy;
  akz -= r->oz;
  bkx -= r->ox;
  bky -= r->oy;
  bkz -= r->oz;
  ckx -= r->ox;
  cky -= r->oy;
  ckz -= r->oz;
  float4 ax = akx - r->sx * akz, ay = aky - r->sy * akz;
  float4 bx = bkx - r->sx * bkz, by = bky - r->sy * bkz;
  float4 cx = ckx - r->sx * ckz, cy = cky - r->sy * ckz;
  float4 u = cx * by - cy * bx;
  float4 v = ax * cy - ay * cx;
  float4 w = bx * ay - by * ax;
  int4 neg = (u < 0.0f) | (v < 0.0f) | (w < 0.0f);
  int4 pos = (u > 0.0f) | (v > 0.0f) | (w > 0.0f);
  float4 d = u + v + w;
  float4 tt = (u * (r->sz * akz) + v * (r->sz * bkz) + w * (r->sz * ckz)) / d;
  *t = tt;
  *det = d;
  *vv = v;
  *ww = w;
  return ~(neg & pos) & (d != 0.0f) & (tt > 0.0f) & (tt < tc);
}

/* Packet version: the vertex arrays of pk are float4 0..8 (v0x v0y v0z v1x ... v2z). */
static inline int4 tri4_packet(const bvh_ray *r, __global const wl_tri4 *pk, float tc,
                               float4 *t, float4 *det, float4 *vv, float4 *ww) {
  __global const float4 *f = (__global const float4 *)pk;
  return tri4_intersect(r, f[r->kx], f[r->ky], f[r->kz], f[3 + r->kx], f[3 + r->ky],
                        f[3 + r->kz], f[6 + r->kx], f[6 + r->ky], f[6 + r->kz], tc, t, det,
                        vv, ww);
}

/* Single triangle, same arithmetic as one packet lane, plus a degeneracy rejection. */
static inline int tri_intersect_watertight(float3 org, float3 dir, float3 a, float3 b, float3 c,
                                           float tmax, float *t, float *u, float *v) {
#pragma OPENCL FP_CONTRACT OFF
  float3 e1 = b - a, e2 = c - a;
  float nx = e1.y * e2.z - e1.z * e2.y;
  float ny = e1.z * e2.x - e1.x * e2.z;
  float nz = e1.x * e2.y - e1.y * e2.x;
  float n2 = nx * nx + ny * ny + nz * nz;
  float l1 = e1.x * e1.x + e1.y * e1.y + e1.z * e1.z;
  float l2 = e2.x * e2.x + e2.y * e2.y + e2.z * e2.z;
  if (!(n2 > (1e-12f * l1) * l2) || !isfinite(n2)) return 0;
  bvh_ray r;
  bvh_ray_setup(&r, org, dir);
  float4 tt, det, vv, ww;
  int4 m = tri4_intersect(&r, (float4)(bvh_comp(a, r.kx), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(a, r.ky), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(a, r.kz), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(b, r.kx), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(b, r.ky), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(b, r.kz), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(c, r.kx), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(c, r.ky), 0.0f, 0.0f, 0.0f),
                          (float4)(bvh_comp(c, r.kz), 0.0f, 0.0f, 0.0f), tmax, &tt, &det,
                          &vv, &ww);
  if (!m.x) return 0;
  *t = tt.x;
  *u = vv.x / det.x;
  *v = ww.x / det.x;
  return 1;
}

/* Slab test of the four children of node f against r: lane mask of children whose padded
 * interval meets (0, tc), entry distances in *lo. */
static inline int4 bvh_node_test(const bvh_ray *r, __global const float4 *f, float tc,
                                 float4 *lo) {
  float4 tnx = (f[r->nx] - r->org.x) * r->inv.x;
  float4 tny = (f[r->ny] - r->org.y) * r->inv.y;
  float4 tnz = (f[r->nz] - r->org.z) * r->inv.z;
  float4 tfx = (f[r->nx ^ 1] - r->org.x) * r->inv.x;
  float4 tfy = (f[r->ny ^ 1] - r->org.y) * r->inv.y;
  float4 tfz = (f[r->nz ^ 1] - r->org.z) * r->inv.z;
  float4 tn = max(max(tnx, tny), tnz) * BVH_BOX_SHRINK;
  float4 tf = min(min(tfx, tfy), tfz) * BVH_BOX_GROW;
  float4 l = max(tn, (float4)0.0f);
  float4 h = min(tf, (float4)tc);
  *lo = l;
  return l <= h;
}

static inline int bvh_mask_bits(int4 m) { return (m.x & 1) | (m.y & 2) | (m.z & 4) | (m.w & 8); }
static inline float bvh_lane_f(float4 v, int k) {
  return k == 0 ? v.x : (k == 1 ? v.y : (k == 2 ? v.z : v.w));
}
static inline int bvh_lane_i(int4 v, int k) {
  return k == 0 ? v.x : (k == 1 ? v.y : (k == 2 ? v.z : v.w));
}

int bvh_closest(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                float3 org, float3 dir, float tmax, wl_hit *hit) {
  bvh_ray r;
  bvh_ray_setup(&r, org, dir);
  int stack[WL_BVH_STACK];
  float sdist[WL_BVH_STACK];
  int sp = 0;
  float tc = tmax;
  int prim = -1;
  float best_det = 1.0f, best_v = 0.0f, best_w = 0.0f;
  int cur = 0;
  for (;;) {
    while (cur >= 0) {
      float4 lo4;
      int4 m = bvh_node_test(&r, (__global const float4 *)(nodes + cur), tc, &lo4);
      int bits = bvh_mask_bits(m);
      if (bits == 0) {
        cur = WL_BVH_EMPTY;
        break;
      }
      int4 ch4 = nodes[cur].child;
      float d[4];
      int c[4];
      vstore4(lo4, 0, d);
      c[0] = ch4.x;
      c[1] = ch4.y;
      c[2] = ch4.z;
      c[3] = ch4.w;
      int cnt = popcount(bits), bits0 = bits;
      int k0 = 31 - clz(bits & -bits);
      if (cnt == 1) {
        cur = c[k0];
        continue;
      }
      bits &= bits - 1;
      int k1 = 31 - clz(bits & -bits);
      if (cnt == 2) {
        int near = d[k0] <= d[k1] ? k0 : k1, far = k0 + k1 - near;
        stack[sp] = c[far];
        sdist[sp] = d[far];
        ++sp;
        cur = c[near];
        continue;
      }
      /* 3 or 4 children: push all, then insertion-sort the pushed block (nearest on top) */
      int base = sp;
      for (int k = 0; k < 4; ++k) {
        if (!((bits0 >> k) & 1)) continue;
        float dk = d[k];
        int ck = c[k];
        int j = sp++;
        while (j > base && sdist[j - 1] < dk) {
          sdist[j] = sdist[j - 1];
          stack[j] = stack[j - 1];
          --j;
        }
        sdist[j] = dk;
        stack[j] = ck;
      }
      cur = stack[--sp];
    }
    if (cur != WL_BVH_EMPTY) {
      uint enc = ~(uint)cur;
      uint first = enc >> WL_BVH_LEAF_SHIFT;
      uint last = first + (enc & ((1u << WL_BVH_LEAF_SHIFT) - 1u));
      for (uint p = first; p <= last; ++p) {
        float4 t4, det4, v4, w4;
        int4 hm = tri4_packet(&r, packets + p, tc, &t4, &det4, &v4, &w4);
        if (any(hm)) {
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
    }
    for (;;) {
      if (sp == 0) {
        if (prim < 0) {
          hit->t = INFINITY;
          hit->u = 0.0f;
          hit->v = 0.0f;
          hit->prim = -1;
          return 0;
        }
        hit->t = tc;
        hit->u = best_v / best_det;
        hit->v = best_w / best_det;
        hit->prim = prim;
        return 1;
      }
      --sp;
      if (sdist[sp] <= tc) break;
    }
    cur = stack[sp];
  }
}

int bvh_occluded(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                 float3 org, float3 dir, float tmax) {
  bvh_ray r;
  bvh_ray_setup(&r, org, dir);
  int stack[WL_BVH_STACK];
  int sp = 0;
  int cur = 0;
  for (;;) {
    while (cur >= 0) {
      float4 lo4;
      int4 m = bvh_node_test(&r, (__global const float4 *)(nodes + cur), tmax, &lo4);
      int4 ch4 = nodes[cur].child;
      int bits = bvh_mask_bits(m);
      int next = WL_BVH_EMPTY;
      for (int k = 0; k < 4; ++k) {
        if (!((bits >> k) & 1)) continue;
        if (next != WL_BVH_EMPTY) stack[sp++] = next;
        next = bvh_lane_i(ch4, k);
      }
      cur = next;
      if (cur == WL_BVH_EMPTY) break;
    }
    if (cur != WL_BVH_EMPTY) {
      uint enc = ~(uint)cur;
      uint first = enc >> WL_BVH_LEAF_SHIFT;
      uint last = first + (enc & ((1u << WL_BVH_LEAF_SHIFT) - 1u));
      for (uint p = first; p <= last; ++p) {
        float4 t4, det4, v4, w4;
        if (any(tri4_packet(&r, packets + p, tmax, &t4, &det4, &v4, &w4))) return 1;
      }
    }
    if (sp == 0) return 0;
    cur = stack[--sp];
  }
}

#endif
