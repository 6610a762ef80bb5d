/* bvh.h (device): ray queries against the BVH4 built by host/bvh.c.
 *
 *   bvh_closest(nodes, packets, org, dir, tmax, &hit)  closest hit with t in (0, tmax)
 *   bvh_closest_multi(nodes, packets, org[], dir[], tmax[], hit[], n)  n independent rays
 *                                                      in one work-item, interleaved
 *   bvh_occluded(nodes, packets, org, dir, tmax)       any hit with t in (0, tmax)
 *   bvh_occluded_multi(nodes, packets, org[], dir[], tmax[], occluded[], n)  n rays'
 *                                                      any hits, interleaved, early exit
 *   bvh_closest_packets(nodes, packets, in, out, n)    n packets of BVH_PACKET_WIDTH (16)
 *                                                      rays, closest hits, traced together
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
 * Packets (coherent rays, e.g. a 4x4 pixel tile): one ray per vector lane, results bitwise
 * equal to bvh_closest() lane by lane. A packet whose lanes share the direction signs
 * (camera rays) walks inner nodes with one conservative interval test for all lanes; others
 * use a 16-wide slab test per child. Several packets per work-item are advanced one node at a
 * time in turn, so the core overlaps their node-to-node latency; bvh_closest_multi() does the
 * same for independent single rays. Measured on the pool scene (tools/bench.c, 2 cores):
 * per work-item, 2 packets of 16 are ~3.7x faster than one ray on camera rays and ~2x on
 * one-bounce diffuse rays; 4 interleaved single rays ~1.5x / ~1.3x. Callers that can, should
 * keep rays in packets of 16 from 4x4 pixel tiles (tests/geom_test.cl's packet layout).
 *
 * Rules: include after shared/wl_types.h (included here); build without
 * -cl-fast-relaxed-math (the watertight property needs IEEE float); host/bvh.c mirrors these
 * operations in wl_bvh_closest_cpu(): change both together.
 */
#ifndef WL_BVH_DEVICE_H
#define WL_BVH_DEVICE_H
#include "shared/wl_types.h"

/* BVH_ANY(mask): PoCL's any() on wide vectors is a chain of shuffles and branches; clang's
 * reduction builtin becomes a single kortest / movmsk. */
#if defined(__has_builtin)
#if __has_builtin(__builtin_reduce_or)
#define BVH_ANY(m) (__builtin_reduce_or((m) < 0) != 0)
#endif
#endif
#ifndef BVH_ANY
#define BVH_ANY(m) any(m)
#endif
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

/* ---- single rays: the traversal as a state machine, one node or one leaf per step, so that
 * bvh_closest_multi() can advance several independent rays in turn (the core then overlaps
 * their node-to-node latency chains; alone, a ray waits on each node's test). ---- */
typedef struct {
  bvh_ray r;
  int stack[WL_BVH_STACK];
  float sdist[WL_BVH_STACK];
  int sp, cur, prim, done;
  float tc, det, v, w; /* closest t so far and its V, W, U+V+W */
} bvh_trav;

static inline void bvh_trav_init(bvh_trav *s, float3 org, float3 dir, float tmax) {
  bvh_ray_setup(&s->r, org, dir);
  s->sp = 0;
  s->cur = 0;
  s->prim = -1;
  s->done = 0;
  s->tc = tmax;
  s->det = 1.0f;
  s->v = s->w = 0.0f;
}

/* One step of ray s: a node (children that the ray enters before its closest t so far go on
 * the stack, nearest on top) or a leaf. any (a constant: each caller compiles its own copy):
 * an occlusion query, which ends at the first triangle hit (prim = 1). */
static inline void bvh_trav_step_k(bvh_trav *s, __global const wl_bvh4_node *nodes,
                                   __global const wl_tri4 *packets, const int any) {
  int cur = s->cur;
  if (cur >= 0) {
    float4 lo4;
    int4 m = bvh_node_test(&s->r, (__global const float4 *)(nodes + cur), s->tc, &lo4);
    int bits = bvh_mask_bits(m);
    if (bits) {
      int4 ch4 = nodes[cur].child;
      float d[4];
      int c[4] = {ch4.x, ch4.y, ch4.z, ch4.w};
      vstore4(lo4, 0, d);
      int cnt = popcount(bits), bits0 = bits;
      int k0 = 31 - clz(bits & -bits);
      if (cnt == 1) {
        s->cur = c[k0];
        return;
      }
      bits &= bits - 1;
      int k1 = 31 - clz(bits & -bits);
      if (cnt == 2) {
        int near = d[k0] <= d[k1] ? k0 : k1, far = k0 + k1 - near;
        s->stack[s->sp] = c[far];
        s->sdist[s->sp] = d[far];
        ++s->sp;
        s->cur = c[near];
        return;
      }
      /* 3 or 4 children: push all, insertion-sorted so that the nearest is on top */
      int base = s->sp;
      for (int k = 0; k < 4; ++k) {
        if (!((bits0 >> k) & 1)) continue;
        float dk = d[k];
        int ck = c[k];
        int j = s->sp++;
        while (j > base && s->sdist[j - 1] < dk) {
          s->sdist[j] = s->sdist[j - 1];
          s->stack[j] = s->stack[j - 1];
          --j;
        }
        s->sdist[j] = dk;
        s->stack[j] = ck;
      }
      s->cur = s->stack[--s->sp];
      return;
    }
  } else if (cur != WL_BVH_EMPTY) {
    uint enc = ~(uint)cur;
    uint first = enc >> WL_BVH_LEAF_SHIFT;
    uint last = first + (enc & ((1u << WL_BVH_LEAF_SHIFT) - 1u));
    for (uint p = first; p <= last; ++p) {
      float4 t4, det4, v4, w4;
      int4 hm = tri4_packet(&s->r, packets + p, s->tc, &t4, &det4, &v4, &w4);
      if (BVH_ANY(hm)) {
        if (any) { /* an occlusion query ends at its first hit */
          s->prim = 1;
          s->done = 1;
          return;
        }
        float4 tm = select((float4)INFINITY, t4, hm);
        float mn = min(min(tm.x, tm.y), min(tm.z, tm.w));
        int lane = tm.x == mn ? 0 : (tm.y == mn ? 1 : (tm.z == mn ? 2 : 3));
        s->tc = mn;
        s->prim = bvh_lane_i(packets[p].prim, lane);
        s->det = bvh_lane_f(det4, lane);
        s->v = bvh_lane_f(v4, lane);
        s->w = bvh_lane_f(w4, lane);
      }
    }
  }
  while (s->sp > 0) { /* pop, skipping nodes that start beyond the closest hit */
    --s->sp;
    if (s->sdist[s->sp] <= s->tc) {
      s->cur = s->stack[s->sp];
      return;
    }
  }
  s->done = 1;
}

static inline void bvh_trav_step(bvh_trav *s, __global const wl_bvh4_node *nodes,
                                 __global const wl_tri4 *packets) {
  bvh_trav_step_k(s, nodes, packets, 0);
}

static inline int bvh_trav_result(const bvh_trav *s, wl_hit *hit) {
  int h = s->prim >= 0;
  hit->t = h ? s->tc : INFINITY;
  hit->u = h ? s->v / s->det : 0.0f;
  hit->v = h ? s->w / s->det : 0.0f;
  hit->prim = s->prim;
  return h;
}

int bvh_closest(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                float3 org, float3 dir, float tmax, wl_hit *hit) {
  bvh_trav s;
  bvh_trav_init(&s, org, dir, tmax);
  while (!s.done) bvh_trav_step(&s, nodes, packets);
  return bvh_trav_result(&s, hit);
}

#ifndef BVH_MULTI_MAX
#define BVH_MULTI_MAX 8
#endif

/* Runs n (1..BVH_MULTI_MAX) traversals s[] from org, dir, tmax to their ends, one step each
 * in turn, so that the core overlaps their latency chains; any: occlusion queries. */
static inline void bvh_multi_run(bvh_trav *s, __global const wl_bvh4_node *nodes,
                                 __global const wl_tri4 *packets, const float3 *org,
                                 const float3 *dir, const float *tmax, int n, const int any) {
  for (int k = 0; k < n; ++k) bvh_trav_init(&s[k], org[k], dir[k], tmax[k]);
  for (int alive = n; alive;) {
    alive = 0;
    for (int k = 0; k < n; ++k)
      if (!s[k].done) {
        bvh_trav_step_k(&s[k], nodes, packets, any);
        alive += !s[k].done;
      }
  }
}

/* Closest hits of n (1..BVH_MULTI_MAX) independent rays, advanced one step each in turn.
 * Equal to n calls of bvh_closest() bitwise; returns the number of rays that hit. */
int bvh_closest_multi(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                      const float3 *org, const float3 *dir, const float *tmax, wl_hit *hit,
                      int n) {
  bvh_trav s[BVH_MULTI_MAX];
  if (n > BVH_MULTI_MAX) n = BVH_MULTI_MAX;
  bvh_multi_run(s, nodes, packets, org, dir, tmax, n, 0);
  int hits = 0;
  for (int k = 0; k < n; ++k) hits += bvh_trav_result(&s[k], &hit[k]);
  return hits;
}

/* Occlusion of n (1..BVH_MULTI_MAX) independent rays by any triangle in (0, tmax), advanced
 * one step each in turn, each ending at its first hit (the closest-hit traversal's order,
 * nearest child first, which found occluders sooner than an unsorted one): occluded[k] = 1
 * exactly when bvh_closest_multi() would report a hit for ray k. Returns the number occluded. */
int bvh_occluded_multi(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                       const float3 *org, const float3 *dir, const float *tmax, int *occluded,
                       int n) {
  bvh_trav s[BVH_MULTI_MAX];
  if (n > BVH_MULTI_MAX) n = BVH_MULTI_MAX;
  bvh_multi_run(s, nodes, packets, org, dir, tmax, n, 1);
  int hits = 0;
  for (int k = 0; k < n; ++k) hits += occluded[k] = s[k].prim >= 0;
  return hits;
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
        if (BVH_ANY(tri4_packet(&r, packets + p, tmax, &t4, &det4, &v4, &w4))) return 1;
      }
    }
    if (sp == 0) return 0;
    cur = stack[--sp];
  }
}

/* ---- ray packets: BVH_PACKET_WIDTH rays traced together, one ray per vector lane ----
 * For coherent rays (camera tiles) one node fetch and one box test serve the whole packet.
 * Lane results are bitwise those of bvh_closest(): the same per-lane operations. Lanes with
 * valid = 0 are ignored (their hit is a miss). */
#ifndef BVH_PACKET_WIDTH
#define BVH_PACKET_WIDTH 16
#endif
#if BVH_PACKET_WIDTH == 16
typedef float16 bvh_pf;
typedef int16 bvh_pi;
#elif BVH_PACKET_WIDTH == 8
typedef float8 bvh_pf;
typedef int8 bvh_pi;
#else
#error "BVH_PACKET_WIDTH must be 8 or 16"
#endif

typedef struct {
  bvh_pf ox, oy, oz, dx, dy, dz, tmax;
  bvh_pi valid; /* lane mask: nonzero = trace this lane */
} bvh_packet_in;

typedef struct {
  bvh_pf t, u, v; /* t = INF and u = v = 0 on a miss */
  bvh_pi prim;    /* -1 on a miss */
} bvh_packet_hit;

static inline float bvh_pf_hmin(bvh_pf v) {
#if BVH_PACKET_WIDTH == 16
  float8 a = min(v.lo, v.hi);
#else
  float8 a = v;
#endif
  float4 b = min(a.lo, a.hi);
  float2 c = min(b.lo, b.hi);
  return min(c.x, c.y);
}

/* Selects component k (per lane: 0, 1, 2) of a scalar point. */
static inline bvh_pf bvh_pf_perm(float x, float y, float z, bvh_pi is0, bvh_pi is1) {
  return select(select((bvh_pf)z, (bvh_pf)y, is1), (bvh_pf)x, is0);
}

typedef struct {
  bvh_pf ox, oy, oz, ix, iy, iz; /* slab test */
  bvh_pf sx, sy, sz, pox, poy, poz; /* shear constants, permuted origin */
  bvh_pi kx0, kx1, ky0, ky1, kz0, kz1; /* lane masks: kx == 0, kx == 1, ... */
  int uniform, kx, ky, kz;         /* all valid lanes share one permutation (kx, ky, kz) */
  float rox, roy, roz, rix, riy, riz; /* representative ray (first valid lane), for ordering */
  int rnx, rny, rnz;
  int usign;                        /* all valid lanes share the direction signs */
  int same_org;                     /* uniform, and all valid lanes share the origin */
  float qox, qoy, qoz;              /* that origin, permuted */
  bvh_pf inx, iny, inz, ifx, ify, ifz; /* inverses padded for near / far planes (usign) */
} bvh_pstate;

static inline void bvh_packet_setup(bvh_pstate *s, const bvh_packet_in *in) {
  s->ox = in->ox;
  s->oy = in->oy;
  s->oz = in->oz;
  bvh_pf tiny = (bvh_pf)BVH_TINY_DIR;
  s->ix = 1.0f / select(in->dx, copysign(tiny, in->dx), fabs(in->dx) < tiny);
  s->iy = 1.0f / select(in->dy, copysign(tiny, in->dy), fabs(in->dy) < tiny);
  s->iz = 1.0f / select(in->dz, copysign(tiny, in->dz), fabs(in->dz) < tiny);
  bvh_pf ax = fabs(in->dx), ay = fabs(in->dy), az = fabs(in->dz);
  bvh_pi two = (bvh_pi)2, one = (bvh_pi)1, zero = (bvh_pi)0;
  /* kz = ax > ay ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2) */
  bvh_pi kz = select(select(two, one, ay > az), select(two, zero, ax > az), ax > ay);
  bvh_pi kx = select(kz + 1, zero, kz == 2);
  bvh_pi ky = select(kx + 1, zero, kx == 2);
  bvh_pf dkz = select(select(in->dz, in->dy, kz == 1), in->dx, kz == 0);
  bvh_pi flip = dkz < 0.0f;
  bvh_pi tx = select(kx, ky, flip);
  ky = select(ky, kx, flip);
  kx = tx;
  s->kx0 = kx == 0;
  s->kx1 = kx == 1;
  s->ky0 = ky == 0;
  s->ky1 = ky == 1;
  s->kz0 = kz == 0;
  s->kz1 = kz == 1;
  bvh_pf dkx = select(select(in->dz, in->dy, s->kx1), in->dx, s->kx0);
  bvh_pf dky = select(select(in->dz, in->dy, s->ky1), in->dx, s->ky0);
  s->sx = dkx / dkz;
  s->sy = dky / dkz;
  s->sz = 1.0f / dkz;
  s->pox = select(select(in->oz, in->oy, s->kx1), in->ox, s->kx0);
  s->poy = select(select(in->oz, in->oy, s->ky1), in->ox, s->ky0);
  s->poz = select(select(in->oz, in->oy, s->kz1), in->ox, s->kz0);
  /* a permutation shared by every valid lane lets triangles be broadcast without blends */
  bvh_pi v = in->valid != 0;
  int first = 0;
  for (int l = BVH_PACKET_WIDTH - 1; l >= 0; --l)
    if (((int *)&v)[l]) first = l;
  s->rox = ((float *)&s->ox)[first];
  s->roy = ((float *)&s->oy)[first];
  s->roz = ((float *)&s->oz)[first];
  s->rix = ((float *)&s->ix)[first];
  s->riy = ((float *)&s->iy)[first];
  s->riz = ((float *)&s->iz)[first];
  s->rnx = s->rix < 0.0f ? 1 : 0;
  s->rny = s->riy < 0.0f ? 3 : 2;
  s->rnz = s->riz < 0.0f ? 5 : 4;
  s->inx = s->ix * BVH_BOX_SHRINK;
  s->iny = s->iy * BVH_BOX_SHRINK;
  s->inz = s->iz * BVH_BOX_SHRINK;
  s->ifx = s->ix * BVH_BOX_GROW;
  s->ify = s->iy * BVH_BOX_GROW;
  s->ifz = s->iz * BVH_BOX_GROW;
  s->usign = !BVH_ANY(v & (((s->ix < 0.0f) ^ (bvh_pi)(s->rix < 0.0f ? -1 : 0)) |
                           ((s->iy < 0.0f) ^ (bvh_pi)(s->riy < 0.0f ? -1 : 0)) |
                           ((s->iz < 0.0f) ^ (bvh_pi)(s->riz < 0.0f ? -1 : 0))));
  s->kx = ((int *)&kx)[first];
  s->qox = ((float *)&s->pox)[first];
  s->qoy = ((float *)&s->poy)[first];
  s->qoz = ((float *)&s->poz)[first];
  s->ky = ((int *)&ky)[first];
  s->kz = ((int *)&kz)[first];
  s->uniform = !BVH_ANY(v & ((kx != s->kx) | (ky != s->ky)));
  s->same_org = s->uniform && !BVH_ANY(v & ((s->pox != s->qox) | (s->poy != s->qoy) |
                                          (s->poz != s->qoz)));
}

/* Watertight test of one triangle against the packet, vertices permuted per lane and already
 * relative to the (permuted) origin; lanes that hit closer than *tc update the hit state. */
static inline void bvh_packet_tri_rel(const bvh_pstate *s, bvh_pf akx, bvh_pf aky, bvh_pf akz,
                                      bvh_pf bkx, bvh_pf bky, bvh_pf bkz, bvh_pf ckx, bvh_pf cky,
                                      bvh_pf ckz, int prim, bvh_pi active, bvh_pf *tc,
                                      bvh_pi *hprim, bvh_pf *hdet, bvh_pf *hv, bvh_pf *hw) {
#pragma OPENCL FP_CONTRACT OFF
  bvh_pf ax = akx - s->sx * akz, ay = aky - s->sy * akz;
  bvh_pf bx = bkx - s->sx * bkz, by = bky - s->sy * bkz;
  bvh_pf cx = ckx - s->sx * ckz, cy = cky - s->sy * ckz;
  bvh_pf u = cx * by - cy * bx;
  bvh_pf v = ax * cy - ay * cx;
  bvh_pf w = bx * ay - by * ax;
  /* some edge function < 0 and some > 0: outside (min/max give the same answer as the six
   * comparisons); det = 0 with consistent signs means all three are 0, and then t = 0/0 fails
   * the range test, so det != 0 needs no test of its own */
  bvh_pi mixed = (min(min(u, v), w) < 0.0f) & (max(max(u, v), w) > 0.0f);
  bvh_pf d = u + v + w;
  bvh_pf tt = (u * (s->sz * akz) + v * (s->sz * bkz) + w * (s->sz * ckz)) / d;
  bvh_pi h = active & ~mixed & (tt > 0.0f) & (tt < *tc);
  *tc = select(*tc, tt, h);
  *hprim = select(*hprim, (bvh_pi)prim, h);
  *hdet = select(*hdet, d, h);
  *hv = select(*hv, v, h);
  *hw = select(*hw, w, h);
}

static inline void bvh_packet_tri(const bvh_pstate *s, bvh_pf akx, bvh_pf aky, bvh_pf akz,
                                  bvh_pf bkx, bvh_pf bky, bvh_pf bkz, bvh_pf ckx, bvh_pf cky,
                                  bvh_pf ckz, int prim, bvh_pi active, bvh_pf *tc,
                                  bvh_pi *hprim, bvh_pf *hdet, bvh_pf *hv, bvh_pf *hw) {
#pragma OPENCL FP_CONTRACT OFF
  bvh_packet_tri_rel(s, akx - s->pox, aky - s->poy, akz - s->poz, bkx - s->pox, bky - s->poy,
                     bkz - s->poz, ckx - s->pox, cky - s->poy, ckz - s->poz, prim, active, tc,
                     hprim, hdet, hv, hw);
}

/* Slab test of a packet against one box; entry distances where hit, +INF elsewhere. */
static inline bvh_pf bvh_packet_box(const bvh_pstate *s, float x0, float x1, float y0,
                                    float y1, float z0, float z1, bvh_pf tc, bvh_pi active,
                                    bvh_pi *hit) {
  bvh_pf t0x = ((bvh_pf)x0 - s->ox) * s->ix, t1x = ((bvh_pf)x1 - s->ox) * s->ix;
  bvh_pf t0y = ((bvh_pf)y0 - s->oy) * s->iy, t1y = ((bvh_pf)y1 - s->oy) * s->iy;
  bvh_pf t0z = ((bvh_pf)z0 - s->oz) * s->iz, t1z = ((bvh_pf)z1 - s->oz) * s->iz;
  bvh_pf tn = max(max(min(t0x, t1x), min(t0y, t1y)), min(t0z, t1z)) * BVH_BOX_SHRINK;
  bvh_pf tf = min(min(max(t0x, t1x), max(t0y, t1y)), max(t0z, t1z)) * BVH_BOX_GROW;
  bvh_pf lo = max(tn, (bvh_pf)0.0f), hi = min(tf, tc);
  *hit = active & (lo <= hi);
  return select((bvh_pf)INFINITY, lo, *hit);
}

/* All triangles of leaf `cur` against the lanes in `active`. */
static inline void bvh_packet_leaf(const bvh_pstate *s, __global const wl_tri4 *packets, int cur,
                                   bvh_pi active, bvh_pf *tc_, bvh_pi *hprim_, bvh_pf *hdet_,
                                   bvh_pf *hv_, bvh_pf *hw_) {
  /* the hit state stays in registers for the whole leaf (through the pointers it would be
   * loaded and stored around every triangle) */
  bvh_pf tcl = *tc_, hdetl = *hdet_, hvl = *hv_, hwl = *hw_;
  bvh_pi hpl = *hprim_;
  bvh_pf *tc = &tcl, *hdet = &hdetl, *hv = &hvl, *hw = &hwl;
  bvh_pi *hprim = &hpl;
  uint enc = ~(uint)cur;
  uint first = enc >> WL_BVH_LEAF_SHIFT;
  uint last = first + (enc & ((1u << WL_BVH_LEAF_SHIFT) - 1u));
  for (uint p = first; p <= last; ++p) {
    __global const wl_tri4 *pk = packets + p;
    __global const float *f = (__global const float *)pk;
    int4 pr = pk->prim;
    for (int l = 0; l < 4; ++l) {
      int prim = l == 0 ? pr.x : (l == 1 ? pr.y : (l == 2 ? pr.z : pr.w));
      if (prim < 0) break; /* padding lanes come last */
      if (s->same_org) { /* one origin, one permutation: origin-relative vertices are scalars */
        bvh_packet_tri_rel(s, (bvh_pf)(f[4 * s->kx + l] - s->qox), (bvh_pf)(f[4 * s->ky + l] - s->qoy),
                           (bvh_pf)(f[4 * s->kz + l] - s->qoz), (bvh_pf)(f[12 + 4 * s->kx + l] - s->qox),
                           (bvh_pf)(f[12 + 4 * s->ky + l] - s->qoy), (bvh_pf)(f[12 + 4 * s->kz + l] - s->qoz),
                           (bvh_pf)(f[24 + 4 * s->kx + l] - s->qox), (bvh_pf)(f[24 + 4 * s->ky + l] - s->qoy),
                           (bvh_pf)(f[24 + 4 * s->kz + l] - s->qoz), prim, active, tc, hprim, hdet,
                           hv, hw);
      } else if (s->uniform) {
        bvh_packet_tri(s, (bvh_pf)f[4 * s->kx + l], (bvh_pf)f[4 * s->ky + l],
                       (bvh_pf)f[4 * s->kz + l], (bvh_pf)f[12 + 4 * s->kx + l],
                       (bvh_pf)f[12 + 4 * s->ky + l], (bvh_pf)f[12 + 4 * s->kz + l],
                       (bvh_pf)f[24 + 4 * s->kx + l], (bvh_pf)f[24 + 4 * s->ky + l],
                       (bvh_pf)f[24 + 4 * s->kz + l], prim, active, tc, hprim, hdet, hv, hw);
      } else {
        float a0 = f[l], a1 = f[4 + l], a2 = f[8 + l];
        float b0 = f[12 + l], b1 = f[16 + l], b2 = f[20 + l];
        float c0 = f[24 + l], c1 = f[28 + l], c2 = f[32 + l];
        bvh_packet_tri(s, bvh_pf_perm(a0, a1, a2, s->kx0, s->kx1),
                       bvh_pf_perm(a0, a1, a2, s->ky0, s->ky1),
                       bvh_pf_perm(a0, a1, a2, s->kz0, s->kz1),
                       bvh_pf_perm(b0, b1, b2, s->kx0, s->kx1),
                       bvh_pf_perm(b0, b1, b2, s->ky0, s->ky1),
                       bvh_pf_perm(b0, b1, b2, s->kz0, s->kz1),
                       bvh_pf_perm(c0, c1, c2, s->kx0, s->kx1),
                       bvh_pf_perm(c0, c1, c2, s->ky0, s->ky1),
                       bvh_pf_perm(c0, c1, c2, s->kz0, s->kz1), prim, active, tc, hprim, hdet,
                       hv, hw);
      }
    }
  }
  *tc_ = tcl;
  *hprim_ = hpl;
  *hdet_ = hdetl;
  *hv_ = hvl;
  *hw_ = hwl;
}

static inline float bvh_pf_hmax(bvh_pf v) {
#if BVH_PACKET_WIDTH == 16
  float8 a = max(v.lo, v.hi);
#else
  float8 a = v;
#endif
  float4 b = max(a.lo, a.hi);
  float2 c = max(b.lo, b.hi);
  return max(c.x, c.y);
}

/* ---- packet traversal as a state machine: bvh_ptrav_step() visits one node or one leaf,
 * so that several packets per work-item can be advanced in turn and the core overlaps their
 * dependency chains (one packet alone is bound by node-to-node latency). ----
 *
 * Interval mode (all valid lanes share the direction signs): the entry distance of every lane
 * is bounded below by the interval product of (near plane - origin range) and the padded
 * inverse range, the exit distance above likewise; rounding is monotone, so the bounds hold
 * for the per-lane values, which are conservative themselves. Inner nodes then cost one
 * float4 test for the whole packet, leaves test all valid lanes. Lane mode (mixed signs): a
 * 16-wide slab test per child with a per-lane entry distance on the stack. */
typedef struct {
  bvh_pstate s;
  bvh_pi valid, hprim;
  bvh_pf tc, hdet, hv, hw;
  int ia, cur, sp, done;
  float olx, ohx, oly, ohy, olz, ohz; /* interval mode: origin ranges */
  float nlx, nhx, nly, nhy, nlz, nhz; /* near-plane inverse ranges */
  float flx, fhx, fly, fhy, flz, fhz; /* far-plane inverse ranges */
  float tcmax;                        /* largest closest t over valid lanes */
  int one_org;                        /* all valid lanes share the origin */
  int stack[WL_BVH_STACK];
  float sdist[WL_BVH_STACK];          /* interval mode: entry bound */
  bvh_pf cdist;                       /* lane mode: entry distances of the current node */
  bvh_pf ldist[WL_BVH_STACK];
} bvh_ptrav;

static inline float bvh_pf_lo(bvh_pf v, bvh_pi valid) {
  return bvh_pf_hmin(select((bvh_pf)INFINITY, v, valid));
}
static inline float bvh_pf_hi(bvh_pf v, bvh_pi valid) {
  return -bvh_pf_hmin(select((bvh_pf)INFINITY, -v, valid));
}

static inline void bvh_ptrav_init(bvh_ptrav *t, const bvh_packet_in *in) {
  bvh_packet_setup(&t->s, in);
  t->valid = in->valid != 0;
  t->tc = select((bvh_pf)(-INFINITY), in->tmax, t->valid);
  t->hprim = (bvh_pi)(-1);
  t->hdet = (bvh_pf)1.0f;
  t->hv = t->hw = (bvh_pf)0.0f;
  t->cur = 0;
  t->sp = 0;
  t->done = !BVH_ANY(t->valid);
  t->ia = t->s.usign;
  t->cdist = select((bvh_pf)INFINITY, (bvh_pf)0.0f, t->valid);
  const bvh_pstate *s = &t->s;
  bvh_pi v = t->valid;
  t->olx = bvh_pf_lo(s->ox, v);
  t->ohx = bvh_pf_hi(s->ox, v);
  t->oly = bvh_pf_lo(s->oy, v);
  t->ohy = bvh_pf_hi(s->oy, v);
  t->olz = bvh_pf_lo(s->oz, v);
  t->ohz = bvh_pf_hi(s->oz, v);
  t->nlx = bvh_pf_lo(s->inx, v);
  t->nhx = bvh_pf_hi(s->inx, v);
  t->nly = bvh_pf_lo(s->iny, v);
  t->nhy = bvh_pf_hi(s->iny, v);
  t->nlz = bvh_pf_lo(s->inz, v);
  t->nhz = bvh_pf_hi(s->inz, v);
  t->flx = bvh_pf_lo(s->ifx, v);
  t->fhx = bvh_pf_hi(s->ifx, v);
  t->fly = bvh_pf_lo(s->ify, v);
  t->fhy = bvh_pf_hi(s->ify, v);
  t->flz = bvh_pf_lo(s->ifz, v);
  t->fhz = bvh_pf_hi(s->ifz, v);
  t->tcmax = bvh_pf_hi(t->tc, v);
  t->one_org = t->olx == t->ohx && t->oly == t->ohy && t->olz == t->ohz;
}

/* Interval test of the four children of node nf; entry bounds in *lo. */
static inline int bvh_ptrav_ia_node(const bvh_ptrav *t, __global const float4 *nf, float4 *lo) {
  const bvh_pstate *s = &t->s;
  if (t->one_org) { /* one origin: the origin ranges are points, two products per plane */
    float4 p = nf[s->rnx] - t->olx, q = nf[s->rnx ^ 1] - t->olx;
    float4 tnx = min(p * t->nlx, p * t->nhx), tfx = max(q * t->flx, q * t->fhx);
    p = nf[s->rny] - t->oly;
    q = nf[s->rny ^ 1] - t->oly;
    float4 tny = min(p * t->nly, p * t->nhy), tfy = max(q * t->fly, q * t->fhy);
    p = nf[s->rnz] - t->olz;
    q = nf[s->rnz ^ 1] - t->olz;
    float4 tnz = min(p * t->nlz, p * t->nhz), tfz = max(q * t->flz, q * t->fhz);
    float4 l = max(max(tnx, tny), max(tnz, (float4)0.0f));
    float4 h = min(min(tfx, tfy), min(tfz, (float4)t->tcmax));
    *lo = l;
    return bvh_mask_bits(l <= h);
  }
  float4 p0 = nf[s->rnx] - t->ohx, p1 = nf[s->rnx] - t->olx;
  float4 tnx = min(min(p0 * t->nlx, p0 * t->nhx), min(p1 * t->nlx, p1 * t->nhx));
  float4 q0 = nf[s->rnx ^ 1] - t->ohx, q1 = nf[s->rnx ^ 1] - t->olx;
  float4 tfx = max(max(q0 * t->flx, q0 * t->fhx), max(q1 * t->flx, q1 * t->fhx));
  p0 = nf[s->rny] - t->ohy;
  p1 = nf[s->rny] - t->oly;
  float4 tny = min(min(p0 * t->nly, p0 * t->nhy), min(p1 * t->nly, p1 * t->nhy));
  q0 = nf[s->rny ^ 1] - t->ohy;
  q1 = nf[s->rny ^ 1] - t->oly;
  float4 tfy = max(max(q0 * t->fly, q0 * t->fhy), max(q1 * t->fly, q1 * t->fhy));
  p0 = nf[s->rnz] - t->ohz;
  p1 = nf[s->rnz] - t->olz;
  float4 tnz = min(min(p0 * t->nlz, p0 * t->nhz), min(p1 * t->nlz, p1 * t->nhz));
  q0 = nf[s->rnz ^ 1] - t->ohz;
  q1 = nf[s->rnz ^ 1] - t->olz;
  float4 tfz = max(max(q0 * t->flz, q0 * t->fhz), max(q1 * t->flz, q1 * t->fhz));
  float4 l = max(max(tnx, tny), max(tnz, (float4)0.0f));
  float4 h = min(min(tfx, tfy), min(tfz, (float4)t->tcmax));
  *lo = l;
  return bvh_mask_bits(l <= h);
}

/* One node or one leaf (then pops); sets t->done when the stack runs empty. */
static inline void bvh_ptrav_step(bvh_ptrav *t, __global const wl_bvh4_node *nodes,
                                  __global const wl_tri4 *packets) {
  int cur = t->cur;
  if (cur >= 0 && t->ia) {
    float4 lo;
    int bits = bvh_ptrav_ia_node(t, (__global const float4 *)(nodes + cur), &lo);
    if (bits) {
      int4 ch4 = nodes[cur].child;
      float d[4];
      int c[4] = {ch4.x, ch4.y, ch4.z, ch4.w};
      vstore4(lo, 0, d);
      int cnt = popcount(bits), bits0 = bits;
      int k0 = 31 - clz(bits & -bits);
      if (cnt == 1) {
        t->cur = c[k0];
        return;
      }
      bits &= bits - 1;
      int k1 = 31 - clz(bits & -bits);
      if (cnt == 2) {
        int near = d[k0] <= d[k1] ? k0 : k1, far = k0 + k1 - near;
        t->stack[t->sp] = c[far];
        t->sdist[t->sp] = d[far];
        ++t->sp;
        t->cur = c[near];
        return;
      }
      int base = t->sp;
      for (int k = 0; k < 4; ++k) {
        if (!((bits0 >> k) & 1)) continue;
        float dk = d[k];
        int ck = c[k];
        int j = t->sp++;
        while (j > base && t->sdist[j - 1] < dk) {
          t->sdist[j] = t->sdist[j - 1];
          t->stack[j] = t->stack[j - 1];
          --j;
        }
        t->sdist[j] = dk;
        t->stack[j] = ck;
      }
      t->cur = t->stack[--t->sp];
      return;
    }
  } else if (cur >= 0) {
    const bvh_pstate *s = &t->s;
    __global const wl_bvh4_node *nd = nodes + cur;
    __global const float4 *nf = (__global const float4 *)nd;
    float4 x0 = nd->min_x, x1 = nd->max_x, y0 = nd->min_y, y1 = nd->max_y;
    float4 z0 = nd->min_z, z1 = nd->max_z;
    int4 ch = nd->child;
    bvh_pi active = t->cdist <= t->tc;
    /* order key: entry distance of the representative ray (first valid lane) */
    float4 key = max(max((nf[s->rnx] - s->rox) * s->rix, (nf[s->rny] - s->roy) * s->riy),
                     (nf[s->rnz] - s->roz) * s->riz);
    bvh_pf cd[4];
    bvh_pi h0, h1, h2, h3;
    cd[0] = bvh_packet_box(s, x0.x, x1.x, y0.x, y1.x, z0.x, z1.x, t->tc, active, &h0);
    cd[1] = bvh_packet_box(s, x0.y, x1.y, y0.y, y1.y, z0.y, z1.y, t->tc, active, &h1);
    cd[2] = bvh_packet_box(s, x0.z, x1.z, y0.z, y1.z, z0.z, z1.z, t->tc, active, &h2);
    cd[3] = bvh_packet_box(s, x0.w, x1.w, y0.w, y1.w, z0.w, z1.w, t->tc, active, &h3);
    /* empty lanes (min > max) pass the min/max form of the test: mask them by child */
    int bits = (int)BVH_ANY(h0) | ((int)BVH_ANY(h1) & (ch.y != WL_BVH_EMPTY)) << 1 |
               ((int)BVH_ANY(h2) & (ch.z != WL_BVH_EMPTY)) << 2 |
               ((int)BVH_ANY(h3) & (ch.w != WL_BVH_EMPTY)) << 3;
    if (bits) {
      int c[4] = {ch.x, ch.y, ch.z, ch.w};
      if ((bits & (bits - 1)) == 0) { /* one child */
        int k = 31 - clz(bits);
        t->cur = c[k];
        t->cdist = cd[k];
        return;
      }
      float kk[4] = {key.x, key.y, key.z, key.w};
      int ord[4], n = 0;
      for (int k = 0; k < 4; ++k) /* insertion by key, farthest first */
        if ((bits >> k) & 1) {
          int j = n++;
          while (j > 0 && kk[ord[j - 1]] < kk[k]) {
            ord[j] = ord[j - 1];
            --j;
          }
          ord[j] = k;
        }
      for (int j = 0; j + 1 < n; ++j) {
        t->stack[t->sp] = c[ord[j]];
        t->ldist[t->sp] = cd[ord[j]];
        ++t->sp;
      }
      t->cur = c[ord[n - 1]];
      t->cdist = cd[ord[n - 1]];
      return;
    }
  } else if (cur != WL_BVH_EMPTY) {
    bvh_pi active = t->ia ? t->valid : t->cdist <= t->tc;
    bvh_packet_leaf(&t->s, packets, cur, active, &t->tc, &t->hprim, &t->hdet, &t->hv, &t->hw);
    if (t->ia) t->tcmax = bvh_pf_hi(t->tc, t->valid);
  }
  if (t->ia) {
    while (t->sp > 0) {
      --t->sp;
      if (t->sdist[t->sp] <= t->tcmax) {
        t->cur = t->stack[t->sp];
        return;
      }
    }
  } else {
    while (t->sp > 0) {
      --t->sp;
      if (BVH_ANY(t->ldist[t->sp] <= t->tc)) {
        t->cur = t->stack[t->sp];
        t->cdist = t->ldist[t->sp];
        return;
      }
    }
  }
  t->done = 1;
}

static inline void bvh_ptrav_result(const bvh_ptrav *t, bvh_packet_hit *out) {
  bvh_pi h = t->hprim >= 0;
  out->t = select((bvh_pf)INFINITY, t->tc, h);
  out->u = select((bvh_pf)0.0f, t->hv / t->hdet, h);
  out->v = select((bvh_pf)0.0f, t->hw / t->hdet, h);
  out->prim = t->hprim;
}

#ifndef BVH_PACKETS_MAX
#define BVH_PACKETS_MAX 4
#endif

/* Closest hits of `count` (1..BVH_PACKETS_MAX) packets, traced interleaved. */
void bvh_closest_packets(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                         const bvh_packet_in *in, bvh_packet_hit *out, int count) {
  bvh_ptrav t[BVH_PACKETS_MAX];
  if (count > BVH_PACKETS_MAX) count = BVH_PACKETS_MAX;
  int alive = 0;
  for (int k = 0; k < count; ++k) {
    bvh_ptrav_init(&t[k], &in[k]);
    alive += !t[k].done;
  }
  while (alive) {
    alive = 0;
    for (int k = 0; k < count; ++k)
      if (!t[k].done) {
        bvh_ptrav_step(&t[k], nodes, packets);
        alive += !t[k].done;
      }
  }
  for (int k = 0; k < count; ++k) bvh_ptrav_result(&t[k], &out[k]);
}

void bvh_closest_packet(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                        const bvh_packet_in *in, bvh_packet_hit *out) {
  bvh_closest_packets(nodes, packets, in, out, 1);
}

#endif
