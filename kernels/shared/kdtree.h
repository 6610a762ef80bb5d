/* kdtree.h: the photon kd-tree's layout and its k-nearest and fixed-radius queries (device
 * functions only; the build kernels are kernels/kdtree_build.cl).
 *
 * Layout. A balanced kd-tree over n photons, one photon per node, in heap order with no
 * pointers: photons[i] is node i, its children are 2i+1 and 2i+2 (when < n). The tree is
 * complete and left-balanced (Jensen's photon map): every level is full except the last,
 * which is filled from the left, so the shape depends on n only. After the build,
 *   pos.w bits 0-1 (WL_PH_AXIS_MASK): the split axis 0/1/2 of a node with a child, WL_PH_LEAF
 *                                     (3) for a node without children (2i+1 >= n);
 *   pos.w bits 8+ (WL_PHF_*):         preserved exactly; power (and the direction in power.w)
 *                                     untouched; the multiset of photons is unchanged.
 * Invariant: every photon in the left subtree of node i has pos[axis_i] <= photons[i].pos[axis_i],
 * every photon in the right subtree has pos[axis_i] >= it. Equal coordinates may sit on
 * either side, so queries descend both sides of a plane at distance 0.
 *
 * Build: kernels/kdtree_build.cl (driven by host/kdtree.c).
 *
 * Queries: kd_knn (bounded max-heap of at most KD_MAX_K, explicit stack), kd_knn_hint (the same
 * answer, searched first within a guessed radius), the batched k-NN of nearby queries
 * (kd_batch_collect once, then kd_batch_knn or kd_batch_power each: the same answers),
 * kd_splat_sum (discs of the photons' own radii) and kd_radius_sum.
 * Both use the metric d2 = |p-x|^2 + flat (dot(p-x, nrm))^2 with flat >= 0; since d2 >=
 * |p-x|^2 >= (split-plane distance)^2, pruning subtrees by the Euclidean plane distance is
 * exact for the flattened metric too. Filters: (flags & mask) != 0 (mask's axis bits are
 * ignored) and, when nrm is nonzero, dot(photon_dir, nrm) < 0 (the photon arrived on nrm's
 * side). Stack: one entry per tree level at most, KD_STACK (32) covers any n < 2^32.
 */
#ifndef WL_KDTREE_H
#define WL_KDTREE_H
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/photon.h"

#ifndef KD_MAX_K
#define KD_MAX_K 64 /* the renderer passes -DKD_MAX_K=<k> */
#endif
#define KD_STACK 32

/* ---- queries ---- */

static inline int kd_has_nrm(float3 nrm) { return nrm.x != 0.0f || nrm.y != 0.0f || nrm.z != 0.0f; }

/* A query's mask: WL_PHF_* flags, of which a photon must have one, and in the depth bits a
 * limit: 0 takes every photon, lim > 0 only those of depth < lim (kd_depth_mask), so that a
 * camera vertex at depth d with max_depth M reads the light paths of at most M vertices in
 * all, as pt's next-event estimate there does (lim = M - d). */
static inline uint kd_depth_mask(uint mask, uint lim) {
  return mask | (lim <= WL_PH_DEPTH_MAX ? lim << WL_PH_DEPTH_SHIFT : 0u);
}
static inline int kd_type_ok(uint bits, uint mask) {
  uint lim = (mask & WL_PH_DEPTH_MASK) >> WL_PH_DEPTH_SHIFT;
  return (bits & mask & ~WL_PH_DEPTH_MASK) != 0u &&
         (lim == 0u || ((bits & WL_PH_DEPTH_MASK) >> WL_PH_DEPTH_SHIFT) < lim);
}

/* Whether photon i passes the flag mask (kd_type_ok) and the normal-side filter. */
static inline int kd_accept(__global const wl_photon *ph, uint i, uint bits, uint mask,
                            int use_nrm, float3 nrm) {
  if (!kd_type_ok(bits, mask)) return 0;
  return !use_nrm || dot(photon_unpack_dir(as_uint(ph[i].power.w)), nrm) < 0.0f;
}

/* A query's prefetch of node's grandchildren (4 nodes in a row of the heap, 128 bytes, whose
 * addresses do not depend on the node's data) while the node itself loads. */
static inline void kd_prefetch_grandchildren(__global const wl_photon *ph, uint n, uint node) {
  if (4u * node + 3u < n) {
    WL_PREFETCH(&ph[4u * node + 3u]);
    WL_PREFETCH(&ph[4u * node + 6u]);
  }
}

/* Puts photon `node` at distance dd into the bounded max-heap idx/d2 of *m <= k entries
 * (d2[0] the farthest): a new entry while *m < k, else in place of the farthest (the caller
 * has checked dd < d2[0]). */
static inline void kd_heap_push(uint *idx, float *d2, int *m, int k, float dd, uint node) {
  if (*m < k) { /* sift up */
    int c = (*m)++;
    while (c > 0) {
      int pa = (c - 1) >> 1;
      if (d2[pa] >= dd) break;
      d2[c] = d2[pa];
      idx[c] = idx[pa];
      c = pa;
    }
    d2[c] = dd;
    idx[c] = node;
  } else { /* replace the farthest, sift down */
    int c = 0;
    for (;;) {
      int l = 2 * c + 1;
      if (l >= k) break;
      int b = (l + 1 < k && d2[l + 1] > d2[l]) ? l + 1 : l;
      if (d2[b] <= dd) break;
      d2[c] = d2[b];
      idx[c] = idx[b];
      c = b;
    }
    d2[c] = dd;
    idx[c] = node;
  }
}

/* k nearest photons to x among those with (flags & mask) != 0 and, when nrm is nonzero,
 * arriving on nrm's side (dot(photon_dir, nrm) < 0), with d2 = |p-x|^2 + flat (dot(p-x,nrm))^2
 * <= max_r2. Writes up to k (clamped to KD_MAX_K) indices into idx[] and their d2 into d2[]
 * as a max-heap (idx[0] is the farthest); returns the count m; *r2 = d2[0] when m == k, else
 * max_r2. Photons at the same distance as the k-th may be any of them. */
static inline int kd_knn(__global const wl_photon *ph, uint n, float3 x, float3 nrm, float flat,
                         float max_r2, uint mask, int k, uint *idx, float *d2, float *r2) {
  int m = 0;
  float rr = max_r2; /* current search radius: max_r2 until the heap is full, then d2[0] */
  *r2 = max_r2;
  if (k > KD_MAX_K) k = KD_MAX_K;
  if (k <= 0 || n == 0u) return 0;
  mask &= ~WL_PH_AXIS_MASK;
  int use_nrm = kd_has_nrm(nrm);
  uint st_node[KD_STACK];
  float st_d2[KD_STACK];
  int sp = 0;
  uint node = 0u;
  for (;;) {
    while (node < n) {
      kd_prefetch_grandchildren(ph, n, node);
      float4 p = ph[node].pos;
      uint bits = as_uint(p.w);
      float3 d = p.xyz - x;
      float t = dot(d, nrm);
      float dd = dot(d, d) + flat * t * t;
      if ((m < k ? dd <= rr : dd < rr) && kd_accept(ph, node, bits, mask, use_nrm, nrm)) {
        kd_heap_push(idx, d2, &m, k, dd, node);
        if (m == k) rr = d2[0];
      }
      uint a = bits & WL_PH_AXIS_MASK;
      if (a == WL_PH_LEAF) break;
      float delta = a == 0u ? d.x : (a == 1u ? d.y : d.z); /* p - x on the axis */
      uint nearc = 2u * node + (delta > 0.0f ? 1u : 2u);
      uint farc = 4u * node + 3u - nearc;
      float pd2 = delta * delta;
      st_node[sp] = farc; /* branch-free push; sp < depth <= KD_STACK: always in range */
      st_d2[sp] = pd2;
      sp += (int)(farc < n && pd2 <= rr);
      node = nearc;
    }
    for (;;) {
      if (sp == 0) {
        if (m == k) *r2 = d2[0];
        return m;
      }
      --sp;
      if (st_d2[sp] <= rr) break;
    }
    node = st_node[sp];
  }
}

/* kd_knn with a guess at the answer's radius: first within hint_r2 (when below max_r2), and
 * only when that finds fewer than k photons again within max_r2. The answer is kd_knn's:
 * k photons within hint_r2 are the k nearest within max_r2, since every photon left out lies
 * beyond hint_r2 >= the k-th distance (ties at it may go either way, as in kd_knn). Where
 * kd_knn fills its heap within max_r2 and prunes little until it is full, a search within
 * about the final radius prunes from the first node: with each query's own r^2 times 1.44 as
 * the guess, 0.12 -> 0.22 M queries/s at k = 50 (tools/bench_kdtree.c's queries, 275 -> 168
 * nodes visited). A guess that is too small costs its search on top of the full one. Callers
 * with coherent queries pass a multiple of the last answer's r^2 (pm_precompute).
 * Returns kd_knn's count; *retried = 1 when the second search ran. */
static inline int kd_knn_hint(__global const wl_photon *ph, uint n, float3 x, float3 nrm,
                              float flat, float max_r2, float hint_r2, uint mask, int k,
                              uint *idx, float *d2, float *r2, int *retried) {
  /* one call site in a loop: a second inlined kd_knn made the kernels slower */
  float rr = hint_r2 >= 0.0f && hint_r2 < max_r2 ? hint_r2 : max_r2; /* NaN: no hint */
  for (*retried = 0;; *retried = 1) {
    int m = kd_knn(ph, n, x, nrm, flat, rr, mask, k, idx, d2, r2);
    if (m >= min(k, KD_MAX_K) || rr == max_r2) return m;
    rr = max_r2;
  }
}

/* The guess for the next of a run of coherent queries: scale times the r2 the last one
 * returned, none (NaN) when that search found fewer than k (r2 = max_r2 then). */
static inline float kd_hint_next(float r2, float max_r2, float scale) {
  return r2 < max_r2 ? scale * r2 : NAN;
}

/* ---- batched k-NN: queries close together answered from one list of candidates ---- */

/* Queries close to one another (pm_precompute's: the photons of one small subtree) share most
 * of their neighbours, yet each kd_knn walks the tree on its own, about 160 cycles a node
 * visited (docs/performance.md). A batch walks it once: kd_batch_collect gathers the photons
 * within a radius R of the queries' bounding box, and each query then takes its k nearest
 * from that list (kd_among_select). The answer is exact when the list holds k photons within
 * min(R^2, max_r2) of the query, or when R^2 >= max_r2: every photon within R of a query in
 * the box is in the list. A query for which neither holds, or a batch whose list would
 * exceed KD_BATCH_CAND, searches the tree (kd_batch_knn, kd_batch_power). */
#ifndef KD_BATCH_CAND
#define KD_BATCH_CAND 512 /* a multiple of 8 */
#endif

typedef struct { /* structure of arrays: 8 candidates a float8 */
  float x[KD_BATCH_CAND], y[KD_BATCH_CAND], z[KD_BATCH_CAND];    /* positions */
  float ux[KD_BATCH_CAND], uy[KD_BATCH_CAND], uz[KD_BATCH_CAND]; /* arrival directions */
  float px[KD_BATCH_CAND], py[KD_BATCH_CAND], pz[KD_BATCH_CAND]; /* power */
  uint bits[KD_BATCH_CAND], node[KD_BATCH_CAND]; /* flag bits (0: padding), tree index */
  int nc;   /* candidates, padded to a multiple of 8 with bits 0; -1: none (search the tree) */
  float rr; /* they hold every photon within sqrt(rr) of every point of the box */
} kd_batch;

/* b's list: the photons passing `mask` within R2 (squared) of the box [lo, hi], in tree order;
 * nc = -1 when R2 is not >= 0 (NaN: no guess), n == 0, or more than KD_BATCH_CAND. */
static inline void kd_batch_collect(kd_batch *b, __global const wl_photon *ph, uint n, float3 lo,
                                    float3 hi, float R2, uint mask) {
  b->nc = -1;
  b->rr = R2;
  if (!(R2 >= 0.0f) || n == 0u) return;
  R2 *= 1.0f + 1e-5f; /* a margin over the rounding of the box and point distances */
  mask &= ~WL_PH_AXIS_MASK;
  int nc = 0;
  uint st_node[KD_STACK];
  int sp = 0;
  uint node = 0u;
  for (;;) {
    while (node < n) {
      kd_prefetch_grandchildren(ph, n, node);
      float4 p = ph[node].pos;
      uint bits = as_uint(p.w);
      float3 lo_d = lo - p.xyz, hi_d = p.xyz - hi;        /* > 0: outside on that side */
      float3 q = fmax(fmax(lo_d, hi_d), (float3)(0.0f)); /* p's offset from the box */
      if (dot(q, q) <= R2 && kd_type_ok(bits, mask)) {
        if (nc == KD_BATCH_CAND) return; /* too many: nc stays -1 */
        float4 pw = ph[node].power;
        float3 u = photon_unpack_dir(as_uint(pw.w));
        b->x[nc] = p.x;
        b->y[nc] = p.y;
        b->z[nc] = p.z;
        b->ux[nc] = u.x;
        b->uy[nc] = u.y;
        b->uz[nc] = u.z;
        b->px[nc] = pw.x;
        b->py[nc] = pw.y;
        b->pz[nc] = pw.z;
        b->bits[nc] = bits;
        b->node[nc] = node;
        ++nc;
      }
      uint a = bits & WL_PH_AXIS_MASK;
      if (a == WL_PH_LEAF) break;
      /* the left subtree lies at or below the plane, the right at or above it */
      float dl = a == 0u ? lo_d.x : (a == 1u ? lo_d.y : lo_d.z); /* box low - plane */
      float dr = a == 0u ? hi_d.x : (a == 1u ? hi_d.y : hi_d.z); /* plane - box high */
      int go_l = dl <= 0.0f || dl * dl <= R2, go_r = dr <= 0.0f || dr * dr <= R2;
      uint l = 2u * node + 1u;
      st_node[sp] = l + 1u; /* branch-free push of the right child when both are wanted */
      sp += (int)(go_l && go_r && l + 1u < n);
      if (go_l) node = l;
      else if (go_r) node = l + 1u;
      else break;
    }
    if (sp == 0) break;
    node = st_node[--sp];
  }
  for (; (nc & 7) != 0; ++nc) { /* padding that no mask accepts */
    b->x[nc] = b->y[nc] = b->z[nc] = b->ux[nc] = b->uy[nc] = b->uz[nc] = 0.0f;
    b->px[nc] = b->py[nc] = b->pz[nc] = 0.0f;
    b->bits[nc] = 0u;
    b->node[nc] = 0u;
  }
  b->nc = nc;
}

/* How many of the nc (a multiple of 8) squared distances dd[] are <= t. */
static inline int kd_count_le(const float *dd, int nc, float t) {
  int8 c = (int8)(0);
  for (int j = 0; j < nc; j += 8) c -= vload8(0, dd + j) <= t; /* true is -1 */
  int4 c4 = c.lo + c.hi;
  int2 c2 = c4.lo + c4.hi;
  return c2.x + c2.y;
}

/* The largest of the dd[] (nc, a multiple of 8) that are <= t (0 when none). */
static inline float kd_max_le(const float *dd, int nc, float t) {
  float8 m = (float8)(0.0f);
  for (int j = 0; j < nc; j += 8) {
    float8 e = vload8(0, dd + j);
    m = select(m, fmax(m, e), e <= t);
  }
  float4 m4 = fmax(m.lo, m.hi);
  float2 m2 = fmax(m4.lo, m4.hi);
  return fmax(m2.x, m2.y);
}

/* kd_knn over b's candidates instead of the tree, within rr (the same filters and metric, its
 * sums of products written out lane by lane rather than by dot(): a distance or side test
 * may differ from kd_knn's in the last bit, so near-ties at the k-th distance may go the
 * other way):
 * dd[j] = candidate j's d2, NaN when it is filtered out or beyond rr. The k nearest are the
 * candidates with dd <= *lim and the first *ties (in candidate order) with dd == *tie (a
 * value above *lim); returns their count m (<= k); *r2 = the largest of their d2 when m == k,
 * else rr. The distances of 8 candidates are one float8 computation. When more than k are
 * within rr, the k-th is found by counts alone (cnt(t): how many dd <= t): a bracket
 * cnt(lo) < k < cnt(hi) shrinks, by steps that interpolate between its counts (the count
 * grows about linearly with d2 on a surface) alternating with steps that halve it (after
 * KD_AMONG_STEPS of those, steps that halve the floats between lo and hi: at most 32 more),
 * until some t has cnt(t) = k (then *lim = t) or no float lies between lo and hi (then
 * *lim = lo, and the ties are taken from the dd in (lo, hi], which all equal hi). */
#define KD_AMONG_STEPS 24
static inline int kd_among_select(const kd_batch *b, float3 x, float3 nrm, float flat, float rr,
                                  uint mask, int k, float *dd, float *lim, float *tie, int *ties,
                                  float *r2) {
  *r2 = rr;
  *lim = -1.0f;
  *tie = -1.0f;
  *ties = 0;
  if (k > KD_MAX_K) k = KD_MAX_K;
  if (k <= 0) return 0;
  mask &= ~WL_PH_AXIS_MASK;
  int8 any_side = (int8)(-(int)!kd_has_nrm(nrm)); /* all set: no side filter */
  int nc = b->nc;
  for (int j = 0; j < nc; j += 8) {
    float8 dx = vload8(0, b->x + j) - x.x, dy = vload8(0, b->y + j) - x.y;
    float8 dz = vload8(0, b->z + j) - x.z;
    float8 t = dx * nrm.x + dy * nrm.y + dz * nrm.z;
    float8 e = dx * dx + dy * dy + dz * dz + flat * t * t;
    float8 cs = vload8(0, b->ux + j) * nrm.x + vload8(0, b->uy + j) * nrm.y +
                vload8(0, b->uz + j) * nrm.z;
    uint8 bits = vload8(0, b->bits + j);
    uint lim = (mask & WL_PH_DEPTH_MASK) >> WL_PH_DEPTH_SHIFT;
    int8 type_ok = ((bits & (mask & ~WL_PH_DEPTH_MASK)) != 0u) &
                   ((int8)(-(int)(lim == 0u)) |
                    (((bits & WL_PH_DEPTH_MASK) >> WL_PH_DEPTH_SHIFT) < (uint8)(lim)));
    int8 ok = type_ok & (e <= rr) & ((cs < 0.0f) | any_side);
    vstore8(select((float8)(NAN), e, ok), 0, dd + j); /* NaN: never <= or == anything */
  }
  int cnt = kd_count_le(dd, nc, rr);
  if (cnt <= k) { /* all of them */
    *lim = rr;
    if (cnt == k) *r2 = kd_max_le(dd, nc, rr);
    return cnt;
  }
  float lo = -1.0f, hi = rr; /* cnt(lo) = clo < k < chi = cnt(hi) */
  int clo = 0, chi = cnt;
  for (int step = 0;; ++step) {
    float base = fmax(lo, 0.0f), t = -1.0f;
    if (step < 2 * KD_AMONG_STEPS)
      t = step & 1 ? 0.5f * (base + hi)
                   : base + (hi - base) * (((float)(k - clo) + 0.5f) / (float)(chi - clo));
    if (!(t > lo && t < hi)) /* halve the floats between them (>= 0: bits order as values) */
      t = as_float(as_uint(base) + ((as_uint(hi) - as_uint(base)) >> 1));
    if (!(t > lo && t < hi)) { /* no float between: the chi - clo in (lo, hi] equal hi */
      *lim = lo;
      *tie = hi;
      *ties = k - clo;
      *r2 = hi;
      return k;
    }
    int c = kd_count_le(dd, nc, t);
    if (c == k) {
      *lim = t;
      *r2 = kd_max_le(dd, nc, t);
      return k;
    }
    if (c < k) {
      lo = t;
      clo = c;
    } else {
      hi = t;
      chi = c;
    }
  }
}

/* kd_knn's answer from b's candidates: kd_among_select's set in idx[]/d2[], the farthest
 * first (the rest in candidate order, not a heap); returns its count, with *r2 as
 * kd_among_select's. */
static inline int kd_knn_among(const kd_batch *b, float3 x, float3 nrm, float flat, float rr,
                               uint mask, int k, uint *idx, float *d2, float *r2) {
  float dd[KD_BATCH_CAND], lim, tie;
  int ties;
  int m = kd_among_select(b, x, nrm, flat, rr, mask, k, dd, &lim, &tie, &ties, r2);
  int c = 0;
  for (int j = 0; j < b->nc && c < m; ++j) {
    float e = dd[j];
    if (e <= lim || (e == tie && ties > 0)) {
      ties -= e > lim;
      idx[c] = b->node[j];
      d2[c] = e;
      ++c;
    }
  }
  int far = 0;
  for (int j = 1; j < c; ++j) far = d2[j] > d2[far] ? j : far;
  if (far) {
    uint ti = idx[0];
    float td = d2[0];
    idx[0] = idx[far];
    d2[0] = d2[far];
    idx[far] = ti;
    d2[far] = td;
  }
  return c;
}

/* The reach within which b's list is complete for a query of max_r2 (NaN max_r2: NaN, and
 * nothing is accepted). */
static inline float kd_batch_rr(const kd_batch *b, float max_r2) {
  return b->rr < max_r2 ? b->rr : max_r2;
}

/* Whether c photons found in the list within rr are kd_knn's answer: k of them, or all there
 * are within max_r2. */
static inline int kd_batch_holds(int c, int k, float rr, float max_r2) {
  return c >= min(k, KD_MAX_K) || rr == max_r2;
}

/* kd_knn's answer by searching the tree, for a query the list does not hold: kd_knn_hint,
 * guessing twice the list's reach. */
static inline int kd_batch_search(const kd_batch *b, __global const wl_photon *ph, uint n,
                                  float3 x, float3 nrm, float flat, float max_r2, uint mask,
                                  int k, uint *idx, float *d2, float *r2) {
  int retried;
  return kd_knn_hint(ph, n, x, nrm, flat, max_r2, b->nc >= 0 ? 2.0f * b->rr : NAN, mask, k,
                     idx, d2, r2, &retried);
}

/* kd_knn's answer for a query x in b's box: from the candidates when they are sure to hold it
 * (see above), else by searching the tree (kd_knn_hint, guessing twice the list's rr).
 * *searched = 1 when it searched the tree. */
static inline int kd_batch_knn(const kd_batch *b, __global const wl_photon *ph, uint n,
                               float3 x, float3 nrm, float flat, float max_r2, uint mask,
                               int k, uint *idx, float *d2, float *r2, int *searched) {
  *searched = 0;
  *r2 = max_r2;
  if (min(k, KD_MAX_K) <= 0) return 0;
  if (b->nc >= 0) {
    float rr = kd_batch_rr(b, max_r2);
    int m = kd_knn_among(b, x, nrm, flat, rr, mask, k, idx, d2, r2);
    if (kd_batch_holds(m, k, rr, max_r2)) {
      if (m < min(k, KD_MAX_K)) *r2 = max_r2; /* fewer than k within max_r2 */
      return m;
    }
  }
  *searched = 1;
  return kd_batch_search(b, ph, n, x, nrm, flat, max_r2, mask, k, idx, d2, r2);
}

/* A density estimate's weight of a photon at squared distance d2 when the k-th is at r: the
 * cone filter's 1 - d / (cone_k r) (at least 0), or 1 for cone_k <= 0 (box). */
static inline float kd_power_weight(float d2, float r, float cone_k) {
  return cone_k > 0.0f ? fmax(0.0f, 1.0f - sqrt(d2) / (cone_k * r)) : 1.0f;
}

/* Sum of kd_power_weight times power over the cnt photons idx[] at squared distances d2[],
 * the k-th at r. */
static inline float3 kd_weighted_power(__global const wl_photon *ph, int cnt, const uint *idx,
                                       const float *d2, float r, float cone_k) {
  float3 s = (float3)(0.0f);
  for (int i = 0; i < cnt; ++i) s += kd_power_weight(d2[i], r, cone_k) * ph[idx[i]].power.xyz;
  return s;
}

/* Sum of kd_power_weight times power over kd_knn's answer for x (kd_batch_knn's, from the
 * candidates when they hold it: the weights and sums of 8 candidates at once there);
 * *m = its count, *r2 as kd_knn's. */
static inline float3 kd_batch_power(const kd_batch *b, __global const wl_photon *ph, uint n,
                                    float3 x, float3 nrm, float flat, float max_r2, uint mask,
                                    int k, float cone_k, int *m, float *r2, int *searched) {
  *searched = 0;
  *m = 0;
  *r2 = max_r2;
  if (min(k, KD_MAX_K) <= 0) return (float3)(0.0f);
  if (b->nc >= 0) {
    float rr = kd_batch_rr(b, max_r2), lim, tie, dd[KD_BATCH_CAND];
    int ties;
    int c = kd_among_select(b, x, nrm, flat, rr, mask, k, dd, &lim, &tie, &ties, r2);
    if (kd_batch_holds(c, k, rr, max_r2)) {
      if (c < min(k, KD_MAX_K)) *r2 = max_r2;
      float r = sqrt(*r2);
      float8 sx = (float8)(0.0f), sy = sx, sz = sx;
      for (int j = 0; j < b->nc; j += 8) {
        float8 e = vload8(0, dd + j);
        float8 w = cone_k > 0.0f ? fmax((float8)(0.0f), 1.0f - sqrt(e) / (cone_k * r))
                                 : (float8)(1.0f);
        int8 in = e <= lim; /* the others add nothing, even an infinite power */
        sx += select((float8)(0.0f), w * vload8(0, b->px + j), in);
        sy += select((float8)(0.0f), w * vload8(0, b->py + j), in);
        sz += select((float8)(0.0f), w * vload8(0, b->pz + j), in);
      }
      float3 s = (float3)(dot(sx.lo, (float4)(1.0f)) + dot(sx.hi, (float4)(1.0f)),
                          dot(sy.lo, (float4)(1.0f)) + dot(sy.hi, (float4)(1.0f)),
                          dot(sz.lo, (float4)(1.0f)) + dot(sz.hi, (float4)(1.0f)));
      for (int j = 0; ties > 0 && j < b->nc; ++j) /* the ties, in candidate order */
        if (dd[j] == tie) {
          s += kd_power_weight(tie, r, cone_k) * (float3)(b->px[j], b->py[j], b->pz[j]);
          --ties;
        }
      *m = c;
      return s;
    }
  }
  *searched = 1;
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K];
  *m = kd_batch_search(b, ph, n, x, nrm, flat, max_r2, mask, k, idx, d2, r2);
  return kd_weighted_power(ph, *m, idx, d2, sqrt(*r2), cone_k);
}

/* The pm error estimate's per-query sums (WL_PM_BIAS_EST, host/estimate.h), from the same
 * traversal as the estimate: with a_p = power_p w_p / (pi r_p^2 c) a photon's term of the
 * estimate and s_p the same photon's term with its disc shrunk to r_p / sqrt(2) (same kernel
 * shape and normalisation, so 2 w_p(r_p / sqrt(2)) / (pi r_p^2 c) inside it),
 *   d  = sum of a_p over the photons of half 1 minus over those of half 0,
 *   g0 = sum of (a_p - s_p) over half 0, g1 the same over half 1,
 * with a photon's half kd_photon_half, a hash of its own position: each photon falls in a
 * half independently of the others (the tree index would not do: heap order puts the two
 * children of a node, spatial neighbours, in opposite halves). */
typedef struct {
  float3 d, g0, g1;
} kd_splat_err;

/* Photon half 0 or 1 of a photon at pos: a hash of its coordinates' bits (the split's
 * invariant: a function of the photon alone, so that the halves are independent samples). */
static inline uint kd_photon_half(float3 pos) {
  uint h = as_uint(pos.x) * 0x9e3779b1u;
  h = (h ^ (h >> 16) ^ as_uint(pos.y)) * 0x85ebca6bu;
  h = (h ^ (h >> 13) ^ as_uint(pos.z)) * 0xc2b2ae35u;
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  return h & 1u;
}

#ifndef WL_PM_BIAS_EST
#define WL_PM_BIAS_EST 0 /* host/features.c: pm's error estimate wanted (-DWL_PM_BIAS_EST=1) */
#endif
#if WL_PM_BIAS_EST
#define KD_SPLAT_ERR_PARAM , kd_splat_err *err
#define KD_SPLAT_ERR_ARG(e) , e
#else
#define KD_SPLAT_ERR_PARAM
#define KD_SPLAT_ERR_ARG(e)
#endif

/* The sample-point estimate at x (Terrell & Scott 1992): the sum over the photons p (the
 * filters of kd_knn) with d2(x, p) < r_p^2 of power_p w_p / (pi r_p^2 c), each photon a disc
 * of its own radius r_p (its k-NN distance; r_p = 0 for a photon that does not count) with
 * the cone weight w_p = 1 - d/(cone_k r_p) and its normalisation c (box: 1, 1), so that each
 * photon's disc integrates to its power and the estimate's integral over the surface is the
 * photons' flux. reach[2i] = (lo, r_i^2), reach[2i + 1] = (hi, 0): [lo, hi] bounds the balls
 * of radius r_p of every photon p in node i's subtree (empty, lo > hi, when none counts), so
 * a subtree is entered only when x lies in its box. With WL_PM_BIAS_EST, *err gets the error
 * estimate's sums of this query added (kd_splat_err). */
static inline float3 kd_splat_sum(__global const wl_photon *ph, __global const float4 *reach,
                                  uint n, float3 x, float3 nrm, float flat, uint mask,
                                  float cone_k KD_SPLAT_ERR_PARAM) {
  float3 sum = (float3)(0.0f);
  mask &= ~WL_PH_AXIS_MASK;
  int use_nrm = kd_has_nrm(nrm);
  float c = cone_k > 0.0f ? 1.0f - 2.0f / (3.0f * cone_k) : 1.0f;
  uint st_node[KD_STACK];
  int sp = 0;
  if (n == 0u) return sum;
#define KD_IN_REACH(i) (all(x >= reach[2u * (i)].xyz) && all(x <= reach[2u * (i) + 1u].xyz))
  if (!KD_IN_REACH(0u)) return sum;
  uint node = 0u;
  for (;;) {
    for (;;) { /* node's box holds x */
      float4 p = ph[node].pos;
      uint bits = as_uint(p.w);
      float r2 = reach[2u * node].w;
      float3 d = p.xyz - x;
      float t = dot(d, nrm);
      float dd = dot(d, d) + flat * t * t;
      if (dd < r2 && kd_accept(ph, node, bits, mask, use_nrm, nrm)) {
        float3 a = kd_power_weight(dd, sqrt(r2), cone_k) * ph[node].power.xyz /
                   (3.14159265f * r2 * c);
        sum += a;
#if WL_PM_BIAS_EST
        /* the shrunk disc: r^2 / 2, weight 2 w(r / sqrt 2) / (pi r^2 c) */
        float3 s = dd < 0.5f * r2 ? 2.0f * kd_power_weight(dd, sqrt(0.5f * r2), cone_k) *
                                        ph[node].power.xyz / (3.14159265f * r2 * c)
                                  : (float3)(0.0f);
        if (kd_photon_half(p.xyz)) {
          err->d += a;
          err->g1 += a - s;
        } else {
          err->d -= a;
          err->g0 += a - s;
        }
#endif
      }
      uint l = 2u * node + 1u;
      int go_l = l < n && KD_IN_REACH(l), go_r = l + 1u < n && KD_IN_REACH(l + 1u);
      st_node[sp] = l + 1u;
      sp += go_l && go_r;
      if (go_l) node = l;
      else if (go_r) node = l + 1u;
      else break;
    }
    if (sp == 0) break;
    node = st_node[--sp];
  }
#undef KD_IN_REACH
  return sum;
}

/* Sum of power over all photons with d2 (the metric of kd_knn) <= r2 and the same filters;
 * returns their count. */
static inline uint kd_radius_sum(__global const wl_photon *ph, uint n, float3 x, float3 nrm,
                                 float flat, float r2, uint mask, float3 *power_sum) {
  uint cnt = 0u;
  float3 sum = (float3)(0.0f);
  mask &= ~WL_PH_AXIS_MASK;
  int use_nrm = kd_has_nrm(nrm);
  uint st_node[KD_STACK];
  int sp = 0;
  uint node = 0u;
  if (n > 0u) {
    for (;;) {
      while (node < n) {
        kd_prefetch_grandchildren(ph, n, node);
        float4 p = ph[node].pos;
        uint bits = as_uint(p.w);
        float3 d = p.xyz - x;
        float t = dot(d, nrm);
        float dd = dot(d, d) + flat * t * t;
        if (dd <= r2 && kd_accept(ph, node, bits, mask, use_nrm, nrm)) {
          sum += ph[node].power.xyz;
          ++cnt;
        }
        uint a = bits & WL_PH_AXIS_MASK;
        if (a == WL_PH_LEAF) break;
        float delta = a == 0u ? d.x : (a == 1u ? d.y : d.z);
        uint nearc = 2u * node + (delta > 0.0f ? 1u : 2u);
        uint farc = 4u * node + 3u - nearc;
        st_node[sp] = farc;
        sp += (int)(farc < n && delta * delta <= r2);
        node = nearc;
      }
      if (sp == 0) break;
      node = st_node[--sp];
    }
  }
  *power_sum = sum;
  return cnt;
}

#endif
