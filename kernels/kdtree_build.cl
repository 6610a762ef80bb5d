/* kdtree_build.cl: the photon kd-tree build, one kernel a phase (host/kdtree.c orchestrates
 * the launches; work-item = node). The tree it makes, and what the queries may rely on, is
 * the layout of shared/kdtree.h. Self-contained: the renderer builds it as a program of its own
 * (wl_kdtree_init_own); the test programs in kernels/tests/ #include it.
 *
 * The working array e[] (the scratch buffer copy) holds the photons themselves, 32 bytes
 *   each as a uint8 (kd_elem: pos.xyz float bits, pos.w, power). The subtree of node i owns
 *   the segment e[s, s+m) where m is its size (fixed by the shape) and s the in-order rank of
 *   its leftmost node; its median sits at s + kd_left_size(m) and its children own the
 *   segments to the left and right of it, so after the build e[] is the in-order sequence of
 *   the tree, the split axis in each median's pos.w bits 0-1. Moving whole records costs the
 *   partitions nothing over 16-byte keys (one 32-byte load or store either way) and saves
 *   the random read of every photon by index that a key-and-index build needs at the end.
 *   kd_build_init:    e[i] = photons[i]; NaN coordinates become +inf (so the select ends).
 *   kd_build_level:   one work-item per node of level l (kd_split): axis = largest extent of
 *                     the bounds of its segment (of 64 evenly spaced keys above 512), then
 *                     nth_element (kd_select) so the left part has exactly the left-balanced
 *                     subtree size; the axis goes into the median's pos.w. Invariant
 *                     afterwards: every node of levels <= l is final.
 *   kd_build_subtree: one work-item per node of level l: the same split applied depth first
 *                     to the whole subtree (explicit stack), for levels whose segments fit
 *                     in cache, each node written to its heap slot as soon as it is final
 *                     (no pass over the subtree afterwards).
 *   kd_build_gather:  photons[i] = e[kd_inorder(i)] with the axis bits (leaf: WL_PH_LEAF)
 *                     for the nodes above the subtrees (all nodes when the tree is too
 *                     shallow for kd_build_subtree), KD_GATHER a work-item.
 * Cost: O(n log n) work, about 5 ns a photon and level on this project's CPU; the first two
 * levels run on one and two cores. Limits: n < 2^30.
 */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/photon.h"
#include "shared/kdtree.h"

typedef uint8 kd_elem; /* a wl_photon as the build moves it: s0-s2 pos.xyz, s3 pos.w bits */
#define KD_SUBTREE_STACK 64      /* kd_build_subtree: one pending segment per level (<= 30) */

/* ---- shape ---- */

/* Size of the left subtree of a complete left-balanced tree of m nodes. */
static inline uint kd_left_size(uint m) {
  if (m <= 1u) return 0u;
  uint h = 31u - clz(m);          /* depth of the last level */
  uint slots = 1u << (h - 1u);      /* last-level slots under the left child */
  uint last = m - (2u * slots - 1u); /* nodes on the last level */
  return slots - 1u + min(last, slots);
}

/* Segment [*s, *s + *m) of node i in a tree of n nodes (walk from the root). */
static inline void kd_segment(uint n, uint i, uint *s, uint *m) {
  uint a = 0u, b = n;
  uint p = i + 1u;                        /* path bits below the leading one */
  for (int bit = 30 - (int)clz(p); bit >= 0; --bit) {
    uint l = kd_left_size(b);
    if ((p >> bit) & 1u) {
      a += l + 1u;
      b -= l + 1u;
    } else {
      b = l;
    }
  }
  *s = a;
  *m = b;
}

/* ---- build ---- */

static inline float kd_key(__global const kd_elem *e, uint i, uint a) {
  return as_float(((__global const uint *)e)[8u * i + a]);
}

/* e with the split axis a in pos.w bits 0-1 */
static inline kd_elem kd_with_axis(kd_elem e, uint a) {
  e.s3 = (e.s3 & ~WL_PH_AXIS_MASK) | a;
  return e;
}

static inline float kd_med3(float x, float y, float z) {
  return fmax(fmin(x, y), fmin(fmax(x, y), z));
}

/* Branch-free Lomuto partition of e[lo, hi] on axis a: returns j with keys of e[lo, j) < pv
 * (le = 0) or <= pv (le = 1), and of e[j, hi] >= / > pv. Two loads and two stores of 32 bytes
 * per element and no data-dependent branch: on CPUs the select is bound by branch
 * mispredictions otherwise. With pf (a constant at each call site) the loop also prefetches
 * the element stream KD_PART_AHEAD ahead: on the top levels' whole-array passes (70 MB for
 * 2.2 M photons) the load of e[i] is a third of the level kernel's time without it. The
 * subtrees' segments sit in L2, where the prefetch only takes an issue slot an element, so
 * they pass pf = 0 (docs/performance.md has the measurements). */
#ifndef KD_PART_AHEAD
#define KD_PART_AHEAD 64u /* elements (2 KiB) */
#endif
static inline uint kd_partition(__global kd_elem *e, uint lo, uint hi, uint a, float pv,
                                int le, int pf) {
  uint j = lo;
  __global const uint *w = (__global const uint *)e;
  for (uint i = lo; i <= hi; ++i) {
    if (pf) WL_PREFETCH(&e[i + KD_PART_AHEAD]); /* the stream ahead (past hi: harmless) */
    float k = as_float(w[8u * i + a]);
    kd_elem x = e[i];
    e[i] = e[j];
    e[j] = x;
    j += (uint)(le ? k <= pv : k < pv);
  }
  return j;
}

/* KD_COUNT16(mask): how many lanes of an int16 comparison mask are set. */
#if defined(__has_builtin)
#if __has_builtin(__builtin_reduce_add)
#define KD_COUNT16(m) ((uint)__builtin_reduce_add(-(m)))
#endif
#endif
#ifndef KD_COUNT16
static inline uint kd_count16(int16 m) {
  int16 c = -m;
  int8 c8 = c.lo + c.hi;
  int4 c4 = c8.lo + c8.hi;
  int2 c2 = c4.lo + c4.hi;
  return (uint)(c2.x + c2.y);
}
#define KD_COUNT16(m) kd_count16(m)
#endif

#define KD_SMALL 16u /* segments this small are sorted by rank counting */

/* Sorts e[lo, lo+m) (1 <= m <= KD_SMALL) on axis a, stably: the rank of element t is the
 * number of keys below it plus the equal ones before it, counted over all 16 lanes at once
 * (padding lanes hold +inf at positions >= m, so they never count, even against a +inf key);
 * every element then goes straight to its place. No data-dependent branch, where an insertion
 * sort mispredicts about once an element. Only the m records are loaded (most segments here
 * have 7 or 15): builds 3 % faster than loading all 16. */
static inline void kd_sort_small(__global kd_elem *e, uint lo, uint m, uint a) {
  kd_elem v[KD_SMALL];
  float kf[KD_SMALL];
  for (uint t = 0; t < KD_SMALL; ++t) kf[t] = INFINITY;
  for (uint t = 0; t < m; ++t) {
    v[t] = e[lo + t];
    kf[t] = kd_key(e, lo + t, a);
  }
  float16 K = vload16(0, kf);
  const int16 I = (int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  for (uint t = 0; t < m; ++t) {
    float k = kf[t];
    uint r = KD_COUNT16((K < k) | ((K == k) & (I < (int)t)));
    e[lo + r] = v[t];
  }
}

/* Rearranges e[lo..hi] (inclusive) so that e[k] holds the element of rank k on axis a, every
 * element before it <= and every one after it >= (quickselect: pivot the median of three, or
 * of three medians of three above 256 elements; branch-free partitions; when nothing is below
 * the pivot a second partition takes the keys equal to it, so duplicates stay O(m);
 * kd_sort_small at KD_SMALL elements or fewer). Segments of KD_FR_MIN or more first take a
 * Floyd-Rivest step: two pivots from a sorted sample of S = 64 to 512 evenly spaced keys (more
 * for larger segments), two sample standard deviations (sqrt(S)/2 ranks) either side of rank
 * k, and two partitions leave a middle of about 2/sqrt(S) of the segment (9 to 25 %) that
 * holds rank k: about 1.5 m element moves instead of quickselect's 2.5 m. A step that does
 * not halve the range (equal keys) turns it off for the segment. Invariant: keys before lo <=
 * keys in [lo, hi] <= keys after hi. Measured no faster here: out-of-place partitions between
 * two buffers, BlockQuicksort-style partitions that move only the misplaced elements, a
 * partition loop per axis taking the key from the loaded element, and a one-pass three-way
 * partition for the Floyd-Rivest step (slower: three loads, three stores and four blends an
 * element). */
#ifndef KD_FR_MIN
#define KD_FR_MIN 2048u /* segments this large first narrow [lo, hi] by two sampled pivots */
#endif
#define KD_FR_SMAX 512u

static inline void kd_select(__global kd_elem *e, uint lo, uint hi, uint k, uint a, int pf) {
  int fr = 1;
  for (;;) {
    uint m = hi - lo + 1u;
    if (fr && m >= KD_FR_MIN) {
      float smp[KD_FR_SMAX];
      uint S = m >= (1u << 20) ? 512u : (m >= (1u << 16) ? 256u : (m >= 16384u ? 128u : 64u));
      uint step = m / S;
      int d = S == 512u ? 23 : (S == 256u ? 16 : (S == 128u ? 12 : 8)); /* 2 sd: sqrt(S) */
      for (uint t = 0; t < S; ++t) {
        float x = kd_key(e, lo + t * step + (step >> 1), a);
        uint u = t;
        for (; u > 0u && smp[u - 1u] > x; --u) smp[u] = smp[u - 1u];
        smp[u] = x;
      }
      int c = (int)((ulong)(k - lo) * S / m);
      int c1 = c - d, c2 = c + d;
      if (c1 > 0) {
        uint j = kd_partition(e, lo, hi, a, smp[c1], 0, pf);
        if (k < j) hi = j - 1u; /* the pivot came out too high */
        else lo = j;
      }
      if (c2 < (int)S - 1 && k >= lo && k <= hi) {
        uint j = kd_partition(e, lo, hi, a, smp[c2], 1, pf);
        if (k >= j) lo = j; /* too low */
        else hi = j - 1u;
      }
      /* no halving (many equal keys, an unlucky sample): plain steps from here on */
      fr = 2u * (hi - lo + 1u) <= m;
      continue;
    }
    if (m <= KD_SMALL) {
      kd_sort_small(e, lo, m, a);
      return;
    }
    uint mid = lo + (m >> 1);
    float pv;
    if (m > 256u) {
      uint d = m >> 3;
      pv = kd_med3(kd_med3(kd_key(e, lo, a), kd_key(e, lo + d, a), kd_key(e, lo + 2u * d, a)),
                   kd_med3(kd_key(e, mid - d, a), kd_key(e, mid, a), kd_key(e, mid + d, a)),
                   kd_med3(kd_key(e, hi - 2u * d, a), kd_key(e, hi - d, a), kd_key(e, hi, a)));
    } else {
      pv = kd_med3(kd_key(e, lo, a), kd_key(e, mid, a), kd_key(e, hi, a));
    }
    uint j = kd_partition(e, lo, hi, a, pv, 0, pf);
    if (k < j) {
      hi = j - 1u;
    } else if (j > lo) {
      lo = j;
    } else { /* nothing < pv: split off the keys == pv */
      j = kd_partition(e, lo, hi, a, pv, 1, pf);
      if (k < j) return; /* e[lo, j) all == pv */
      lo = j;
    }
  }
}

#ifndef KD_AXIS_SAMPLE_MIN
#define KD_AXIS_SAMPLE_MIN 512u /* larger segments choose the axis from KD_AXIS_SAMPLE keys */
#endif
#define KD_AXIS_SAMPLE 64u

/* The axis of the largest of the extents ext (ties: x before y before z). */
static inline uint kd_widest_axis(float3 ext) {
  return ext.x >= ext.y ? (ext.x >= ext.z ? 0u : 2u) : (ext.y >= ext.z ? 1u : 2u);
}

/* Coordinate a of p. */
static inline float kd_coord(float3 p, uint a) {
  return a == 0u ? p.x : (a == 1u ? p.y : p.z);
}

/* Splits the segment e[s, s+m), m >= 2: axis of the largest extent of the bounds of its keys
 * (of KD_AXIS_SAMPLE evenly spaced keys when m > KD_AXIS_SAMPLE_MIN: that saves a pass over
 * the segment per level, and a sample that misses a few outliers, such as the wall photons in
 * a segment of floor photons, picks the more useful axis), the median at s + L
 * (L = kd_left_size(m)) with the axis in its pos.w; pf: prefetch in the partitions (segments
 * larger than the cache). Returns L. */
static inline uint kd_split(__global kd_elem *e, uint s, uint m, int pf) {
  if (m <= 3u) { /* a quarter of all nodes: the node at s + 1, children at s (and s + 2) */
    kd_elem x = e[s], y = e[s + 1u], z = m == 3u ? e[s + 2u] : y;
    float3 px = as_float3(x.s012), py = as_float3(y.s012), pz = as_float3(z.s012);
    float3 ext = fmax(fmax(px, py), pz) - fmin(fmin(px, py), pz);
    uint a = kd_widest_axis(ext);
    float kx = kd_coord(px, a), ky = kd_coord(py, a), kz = m == 3u ? kd_coord(pz, a) : INFINITY;
    /* sort the three on the axis (when m == 2, z is a stand-in that stays last) */
    if (kx > ky) { kd_elem t = x; x = y; y = t; float f = kx; kx = ky; ky = f; }
    if (ky > kz) { kd_elem t = y; y = z; z = t; float f = ky; ky = kz; kz = f; }
    if (kx > ky) { kd_elem t = x; x = y; y = t; }
    e[s] = x;
    e[s + 1u] = kd_with_axis(y, a);
    if (m == 3u) e[s + 2u] = z;
    return 1u;
  }
  /* no NaN in keys: min/max, without fmin's NaN handling; four independent chains, since
   * each min/max waits on the one before */
  float3 lo = as_float3(e[s].s012), hi = lo, lo1 = lo, hi1 = lo, lo2 = lo, hi2 = lo;
  float3 lo3 = lo, hi3 = lo;
  uint step = m > KD_AXIS_SAMPLE_MIN ? m / KD_AXIS_SAMPLE : 1u, i = s + step;
  for (; i + 3u * step < s + m; i += 4u * step) {
    float3 v0 = as_float3(e[i].s012), v1 = as_float3(e[i + step].s012);
    float3 v2 = as_float3(e[i + 2u * step].s012), v3 = as_float3(e[i + 3u * step].s012);
    lo = min(lo, v0);
    hi = max(hi, v0);
    lo1 = min(lo1, v1);
    hi1 = max(hi1, v1);
    lo2 = min(lo2, v2);
    hi2 = max(hi2, v2);
    lo3 = min(lo3, v3);
    hi3 = max(hi3, v3);
  }
  for (; i < s + m; i += step) {
    float3 v = as_float3(e[i].s012);
    lo = min(lo, v);
    hi = max(hi, v);
  }
  lo = min(min(lo, lo1), min(lo2, lo3));
  hi = max(max(hi, hi1), max(hi2, hi3));
  uint a = kd_widest_axis(hi - lo);
  uint L = kd_left_size(m);
  kd_select(e, s, s + m - 1u, s + L, a, pf);
  e[s + L] = kd_with_axis(e[s + L], a);
  return L;
}

/* e[i] = photon i, NaN coordinates made +inf so that the select terminates. */
__kernel void kd_build_init(__global const wl_photon *ph, uint n, __global kd_elem *e) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_photon q = ph[i];
  q.pos.xyz = select(q.pos.xyz, (float3)(INFINITY), isnan(q.pos.xyz));
  e[i] = as_uint8((float8)(q.pos, q.power));
}

/* One work-item per node of level `level` (nodes 2^level - 1 ...): splits its segment.
 * Requires: levels < level done. Afterwards: level `level` done. */
__kernel void kd_build_level(__global kd_elem *e, uint n, uint level) {
  uint i = ((1u << level) - 1u) + get_global_id(0);
  if (i >= n || get_global_id(0) >= (1u << level)) return;
  uint s, m;
  kd_segment(n, i, &s, &m);
  if (m >= 2u) kd_split(e, s, m, 1);
}

/* In-order rank of node i in a tree of n nodes, branch-free: the rank in the perfect tree
 * of the same height, less the missing last-level slots before it (they have the even ranks
 * 2r, 2r+2, ... where r is the number of last-level nodes). Equals s + kd_left_size(m) of
 * kd_segment. */
static inline uint kd_inorder(uint n, uint i) {
  uint h = 31u - clz(n);               /* levels 0..h-1 full */
  uint r = n - ((1u << h) - 1u);       /* nodes on level h, 1..2^h */
  uint l = 31u - clz(i + 1u);          /* level of i */
  uint j = i + 1u - (1u << l);         /* position in the level */
  uint R = ((2u * j + 1u) << (h - l)) - 1u;
  return R - (R >= 2u * r ? (R - 2u * r + 1u) >> 1 : 0u);
}

#define KD_GATHER 8 /* photons per work-item of kd_build_gather (host/kdtree.c: the same) */

/* Photon record x written as node nd of the heap (its axis bits as they are). */
static inline void kd_put(__global wl_photon *ph, uint nd, kd_elem x) {
  float8 f = as_float8(x);
  ph[nd].pos = f.lo;
  ph[nd].power = f.hi;
}

/* photons[i] = e[kd_inorder(i)] with the axis bits (WL_PH_LEAF where node i has no child),
 * for the count nodes from first. */
static inline void kd_gather(__global const kd_elem *e, uint n, __global wl_photon *ph,
                             uint first, uint count) {
  for (uint i = first; i < first + count; ++i) {
    kd_elem x = e[kd_inorder(n, i)];
    if (2u * i + 1u >= n) x = kd_with_axis(x, WL_PH_LEAF);
    kd_put(ph, i, x);
  }
}

/* One work-item per node of level `level`: builds its whole subtree depth first and writes
 * each node into photons[] in heap order as soon as it is final (a median once its segment
 * is split, a leaf as a segment of one): the record is in cache then, and depth first
 * writes every level's run of the heap from left to right. Requires: levels < level done.
 * Afterwards: the tree and photons[] are done below those nodes; kd_build_gather does the
 * nodes above. */
__kernel void kd_build_subtree(__global kd_elem *e, uint n, uint level,
                               __global wl_photon *ph) {
  uint i = ((1u << level) - 1u) + get_global_id(0);
  if (i >= n || get_global_id(0) >= (1u << level)) return;
  uint st_s[KD_SUBTREE_STACK], st_m[KD_SUBTREE_STACK], st_nd[KD_SUBTREE_STACK];
  int sp = 0;
  uint s, m, nd = i;
  kd_segment(n, i, &s, &m);
  for (;;) {
    while (m >= 2u) {
      uint L = kd_split(e, s, m, 0); /* the segment is in cache: no prefetch */
      kd_put(ph, nd, e[s + L]);      /* with its axis; m >= 2: it has a child */
      uint rs = s + L + 1u, rm = m - L - 1u, rn = 2u * nd + 2u;
      if (rm == 1u) {
        kd_put(ph, rn, kd_with_axis(e[rs], WL_PH_LEAF));
      } else if (rm >= 2u) {
        st_s[sp] = rs;
        st_m[sp] = rm;
        st_nd[sp] = rn;
        ++sp;
      }
      m = L; /* continue with the left one (L >= 1) */
      nd = 2u * nd + 1u;
    }
    if (m == 1u) kd_put(ph, nd, kd_with_axis(e[s], WL_PH_LEAF));
    if (sp == 0) break;
    --sp;
    s = st_s[sp];
    m = st_m[sp];
    nd = st_nd[sp];
  }
}

/* kd_gather of nodes [0, count), KD_GATHER per work-item: the nodes above the subtrees. */
__kernel void kd_build_gather(__global const kd_elem *e, uint n, uint count,
                              __global wl_photon *ph) {
  uint i0 = get_global_id(0) * KD_GATHER;
  if (i0 >= count) return;
  kd_gather(e, n, ph, i0, min((uint)KD_GATHER, count - i0));
}
