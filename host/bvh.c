/* bvh.c: binned SAH build of the BVH4 (see bvh.h) and the CPU mirror of the traversal.
 *
 * Build outline. Every triangle becomes a reference (bounds, 4 floats each for SSE) with its
 * index in a parallel array; both are partitioned in place, so binning always streams through
 * memory. A task is a range of references with its bounds, centroid bounds and best binned
 * split (SAH over `bins` centroid bins per axis, packet-aware: n triangles cost ceil(n/4)).
 * An inner node starts with its own task as the only child and repeatedly splits the child of
 * largest area (largest count near the depth limit) until it has four or none can be split;
 * every child then becomes a leaf (packets appended) or an inner node of its own.
 *
 * Threads: the top two levels are built on the calling thread; the subtrees below them are
 * deferred, sorted by size and taken by up to BVH_THREADS workers (pthreads) from a shared
 * counter. Each worker appends to its own arena of nodes and packets; the arenas are then
 * concatenated and their child references rebased. Small inputs stay single-threaded. The
 * result does not depend on the thread count or timing except for the order of the arrays.
 *
 * The CPU traversal repeats kernels/shared/bvh.h operation for operation (no FMA: ISO C mode
 * keeps -ffp-contract=off), which is what lets tests compare t bitwise.
 */
#define _POSIX_C_SOURCE 200809L
#include "bvh.h"

#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cl_util.h" /* wl_now */

#define BVH_MAX_BINS 32
#define BVH_MAX_LEAF 32         /* 8 packets: the width of the leaf count field */
#define BVH_THREADS 8           /* at most; the online CPU count decides */
#define BVH_PARALLEL_MIN 16384  /* fewer triangles: one thread */
#define BVH_TOP_LEVELS 2        /* levels built before the subtrees are handed out */
#define BVH_MAX_DEFERRED 64
#define BVH_SMALL_RANGE 64      /* ranges below this size are binned with BVH_SMALL_BINS */
#define BVH_SMALL_BINS 8

/* ---- 4-wide float helpers: SSE where available, plain loops elsewhere ---- */
#if defined(__SSE2__)
#include <emmintrin.h>
typedef __m128 v4;
static inline v4 v4_load(const float *p) { return _mm_load_ps(p); }
static inline void v4_store(float *p, v4 a) { _mm_store_ps(p, a); }
static inline v4 v4_set1(float x) { return _mm_set1_ps(x); }
static inline v4 v4_add(v4 a, v4 b) { return _mm_add_ps(a, b); }
static inline v4 v4_sub(v4 a, v4 b) { return _mm_sub_ps(a, b); }
static inline v4 v4_mul(v4 a, v4 b) { return _mm_mul_ps(a, b); }
static inline v4 v4_min(v4 a, v4 b) { return _mm_min_ps(a, b); }
static inline v4 v4_max(v4 a, v4 b) { return _mm_max_ps(a, b); }
/* bins of the first three lanes: (int)clamp(x, 0, nb - 1) */
static inline void v4_bins(v4 x, float top, int out[4]) {
  x = _mm_min_ps(_mm_max_ps(x, _mm_setzero_ps()), _mm_set1_ps(top));
  _mm_storeu_si128((__m128i *)out, _mm_cvttps_epi32(x));
}
#else
typedef struct {
  float f[4];
} v4;
static inline v4 v4_load(const float *p) {
  v4 r;
  memcpy(r.f, p, sizeof r.f);
  return r;
}
static inline void v4_store(float *p, v4 a) { memcpy(p, a.f, sizeof a.f); }
static inline v4 v4_set1(float x) {
  v4 r = {{x, x, x, x}};
  return r;
}
#define V4_OP(name, expr)                        \
  static inline v4 name(v4 a, v4 b) {            \
    v4 r;                                        \
    for (int k = 0; k < 4; ++k) r.f[k] = (expr); \
    return r;                                    \
  }
V4_OP(v4_add, a.f[k] + b.f[k])
V4_OP(v4_sub, a.f[k] - b.f[k])
V4_OP(v4_mul, a.f[k] * b.f[k])
V4_OP(v4_min, b.f[k] < a.f[k] ? b.f[k] : a.f[k])
V4_OP(v4_max, b.f[k] > a.f[k] ? b.f[k] : a.f[k])
#undef V4_OP
static inline void v4_bins(v4 x, float top, int out[4]) {
  for (int k = 0; k < 4; ++k) {
    float v = x.f[k] > 0.0f ? x.f[k] : 0.0f;
    out[k] = (int)(v < top ? v : top);
  }
}
#endif

/* Bounds as two 16-byte vectors; lane 3 is 0. */
typedef struct {
  float lo[4], hi[4];
} __attribute__((aligned(16))) bvh_box;

typedef struct {
  v4 lo, hi;
} bvh_vbox;

static inline bvh_vbox vbox_empty(void) {
  bvh_vbox b = {v4_set1(INFINITY), v4_set1(-INFINITY)};
  return b;
}
static inline void vbox_grow(bvh_vbox *b, v4 lo, v4 hi) {
  b->lo = v4_min(b->lo, lo);
  b->hi = v4_max(b->hi, hi);
}
static inline void vbox_store(bvh_box *out, bvh_vbox b) {
  v4_store(out->lo, b.lo);
  v4_store(out->hi, b.hi);
  out->lo[3] = out->hi[3] = 0.0f;
}

/* Half the surface area; 0 for an empty box. */
static inline float box_area(const bvh_box *b) {
  float dx = b->hi[0] - b->lo[0], dy = b->hi[1] - b->lo[1], dz = b->hi[2] - b->lo[2];
  if (!(dx >= 0.0f) || !(dy >= 0.0f) || !(dz >= 0.0f)) return 0.0f;
  return dx * dy + dy * dz + dz * dx;
}
static inline float vbox_area(bvh_vbox v) {
  bvh_box b;
  vbox_store(&b, v);
  return box_area(&b);
}

typedef struct {
  uint32_t begin, end;
  bvh_box box, cbox; /* triangle bounds, centroid bounds (centroid = lo + hi, unscaled) */
  int axis;          /* split: 0..2 binned, 3 median on median_axis, -1 none */
  int split_bin;     /* binned: triangles in bins < split_bin go left */
  int nbins;         /* binned: bins of the grid split_bin refers to */
  int median_axis;
  int do_split;
} bvh_task;

/* Nodes and packets of one thread; indices are local until the arenas are merged. */
typedef struct {
  wl_bvh4_node *nodes;
  size_t num_nodes, cap_nodes;
  wl_tri4 *packets;
  size_t num_packets, cap_packets;
  size_t num_leaves;
  int depth, nomem;
} bvh_arena;

/* A subtree handed to a worker: built from `task`, then stored in lane `lane` of node
 * `parent` (an index into the top arena) once the arenas are merged. */
typedef struct {
  bvh_task task;
  int level;
  uint32_t parent;
  int lane;
  int arena;     /* worker arena that built it */
  int32_t local; /* its encoding within that arena */
} bvh_deferred;

typedef struct {
  const wl_f4 *pos;
  const wl_tri *tris;
  bvh_box *refs;     /* per reference: triangle bounds */
  uint32_t *idx;     /* per reference: triangle index */
  unsigned char *degenerate;
  int max_leaf, bins;
  float cost_node, cost_packet;
  /* top phase: subtrees at BVH_TOP_LEVELS are deferred instead of built */
  int defer;
  bvh_deferred deferred[BVH_MAX_DEFERRED];
  int num_deferred;
  /* workers */
  pthread_mutex_t lock;
  int next_deferred;
} bvh_ctx;

static inline int blocks(uint32_t n) { return (int)((n + 3u) >> 2); }

/* Inner levels a median tree below a node of n triangles needs (quartering per level). */
static int median_levels(uint32_t n, int max_leaf) {
  int levels = 0;
  while (n > (uint32_t)max_leaf) {
    n = (n + 3u) / 4u;
    ++levels;
  }
  return levels;
}

static inline void ref_swap(bvh_ctx *c, uint32_t i, uint32_t j) {
  bvh_box b = c->refs[i];
  c->refs[i] = c->refs[j];
  c->refs[j] = b;
  uint32_t t = c->idx[i];
  c->idx[i] = c->idx[j];
  c->idx[j] = t;
}

/* Bin scale for one axis of a centroid box; 0 when the extent is empty. */
static inline float bin_scale(const bvh_box *cb, int a, int nb) {
  float ext = cb->hi[a] - cb->lo[a];
  return ext > 0.0f && isfinite(ext) ? (float)nb * (1.0f - 1e-6f) / ext : 0.0f;
}

/* Fills t->axis/split_bin/do_split. level: the BVH4 level an inner node made of t would get. */
static void find_split(const bvh_ctx *c, bvh_task *t, int level) {
  uint32_t n = t->end - t->begin;
  t->axis = -1;
  t->do_split = 0;
  if (n <= 1) return;
  int must_split = n > (uint32_t)c->max_leaf;
  if (level + median_levels(n, c->max_leaf) >= WL_BVH_MAX_DEPTH) {
    /* near the stack limit: balanced splits only */
    if (!must_split) return;
    float best = -1.0f;
    for (int a = 0; a < 3; ++a) {
      float ext = t->cbox.hi[a] - t->cbox.lo[a];
      if (ext > best) {
        best = ext;
        t->median_axis = a;
      }
    }
    t->axis = 3;
    t->do_split = 1;
    return;
  }
  /* small ranges: fewer bins (bin setup and sweeps cost more than the binning itself) */
  const int nb = n < BVH_SMALL_RANGE ? (c->bins > BVH_SMALL_BINS ? BVH_SMALL_BINS : c->bins)
                                     : c->bins;
  float sc[4] = {bin_scale(&t->cbox, 0, nb), bin_scale(&t->cbox, 1, nb),
                 bin_scale(&t->cbox, 2, nb), 0.0f};
  const v4 vlo = v4_load(t->cbox.lo), vsc = v4_load(sc);
  const float top = (float)(nb - 1);
  /* two sets of bins, even and odd references, so that neighbours falling into the same bin
   * do not serialise on one load-min-store chain; merged afterwards */
  bvh_vbox bins[3][BVH_MAX_BINS], bins2[3][BVH_MAX_BINS];
  uint32_t cnt[3][BVH_MAX_BINS], cnt2[3][BVH_MAX_BINS];
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < nb; ++k) {
      bins[a][k] = bins2[a][k] = vbox_empty();
      cnt[a][k] = cnt2[a][k] = 0;
    }
  uint32_t i = t->begin;
  for (; i + 1 < t->end; i += 2) {
    v4 lo = v4_load(c->refs[i].lo), hi = v4_load(c->refs[i].hi);
    v4 lo2 = v4_load(c->refs[i + 1].lo), hi2 = v4_load(c->refs[i + 1].hi);
    int k[4], k2[4];
    v4_bins(v4_mul(v4_sub(v4_add(lo, hi), vlo), vsc), top, k);
    v4_bins(v4_mul(v4_sub(v4_add(lo2, hi2), vlo), vsc), top, k2);
    vbox_grow(&bins[0][k[0]], lo, hi);
    vbox_grow(&bins[1][k[1]], lo, hi);
    vbox_grow(&bins[2][k[2]], lo, hi);
    vbox_grow(&bins2[0][k2[0]], lo2, hi2);
    vbox_grow(&bins2[1][k2[1]], lo2, hi2);
    vbox_grow(&bins2[2][k2[2]], lo2, hi2);
    cnt[0][k[0]]++;
    cnt[1][k[1]]++;
    cnt[2][k[2]]++;
    cnt2[0][k2[0]]++;
    cnt2[1][k2[1]]++;
    cnt2[2][k2[2]]++;
  }
  if (i < t->end) {
    v4 lo = v4_load(c->refs[i].lo), hi = v4_load(c->refs[i].hi);
    int k[4];
    v4_bins(v4_mul(v4_sub(v4_add(lo, hi), vlo), vsc), top, k);
    for (int a = 0; a < 3; ++a) {
      vbox_grow(&bins[a][k[a]], lo, hi);
      cnt[a][k[a]]++;
    }
  }
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < nb; ++k) {
      vbox_grow(&bins[a][k], bins2[a][k].lo, bins2[a][k].hi);
      cnt[a][k] += cnt2[a][k];
    }
  float best_cost = INFINITY;
  int best_axis = -1, best_bin = 0;
  for (int a = 0; a < 3; ++a) {
    if (sc[a] == 0.0f) continue;
    float rcost[BVH_MAX_BINS];
    bvh_vbox acc = vbox_empty();
    uint32_t nacc = 0;
    for (int k = nb - 1; k > 0; --k) { /* rcost[k]: bins k..nb-1 on the right */
      vbox_grow(&acc, bins[a][k].lo, bins[a][k].hi);
      nacc += cnt[a][k];
      rcost[k] = vbox_area(acc) * (float)blocks(nacc);
    }
    acc = vbox_empty();
    nacc = 0;
    for (int k = 1; k < nb; ++k) {
      vbox_grow(&acc, bins[a][k - 1].lo, bins[a][k - 1].hi);
      nacc += cnt[a][k - 1];
      if (nacc == 0 || nacc == n) continue;
      float cost = vbox_area(acc) * (float)blocks(nacc) + rcost[k];
      if (cost < best_cost) {
        best_cost = cost;
        best_axis = a;
        best_bin = k;
      }
    }
  }
  if (best_axis < 0) { /* all centroids in one bin (coincident): split the range in half */
    if (!must_split) return;
    t->axis = 3;
    t->median_axis = 0;
    t->do_split = 1;
    return;
  }
  float area = box_area(&t->box);
  float leaf_cost = c->cost_packet * (float)blocks(n) * area;
  float split_cost = c->cost_node * area + c->cost_packet * best_cost;
  t->axis = best_axis;
  t->split_bin = best_bin;
  t->nbins = nb;
  t->do_split = must_split || split_cost < leaf_cost;
}

static inline float ref_centroid(const bvh_ctx *c, uint32_t i, int a) {
  return c->refs[i].lo[a] + c->refs[i].hi[a];
}

/* Reorders [b, e) so that position m has the key of rank m - b on axis a and no key after it
 * is smaller (quickselect, Lomuto partition: the pivot lands at its final place each round). */
static void select_median(bvh_ctx *c, uint32_t b, uint32_t e, uint32_t m, int a) {
  while (e - b > 1) {
    uint32_t pi = b + (e - b) / 2;
    ref_swap(c, pi, e - 1);
    float pivot = ref_centroid(c, e - 1, a);
    uint32_t store = b;
    for (uint32_t i = b; i + 1 < e; ++i)
      if (ref_centroid(c, i, a) < pivot) ref_swap(c, i, store++);
    ref_swap(c, e - 1, store);
    if (m == store) return;
    if (m < store) e = store;
    else b = store + 1;
  }
}

static void task_bounds(const bvh_ctx *c, bvh_task *t) {
  bvh_vbox b = vbox_empty(), cb = vbox_empty();
  for (uint32_t i = t->begin; i < t->end; ++i) {
    v4 lo = v4_load(c->refs[i].lo), hi = v4_load(c->refs[i].hi), m = v4_add(lo, hi);
    vbox_grow(&b, lo, hi);
    vbox_grow(&cb, m, m);
  }
  vbox_store(&t->box, b);
  vbox_store(&t->cbox, cb);
}

/* Splits t (do_split set) into l and r with bounds; their splits are not evaluated yet. */
static void split_task(bvh_ctx *c, const bvh_task *t, bvh_task *l, bvh_task *r) {
  uint32_t mid = t->begin;
  if (t->axis != 3) {
    const int a = t->axis;
    const int nb = t->nbins, split = t->split_bin;
    float sc[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    sc[a] = bin_scale(&t->cbox, a, nb);
    const v4 vlo = v4_load(t->cbox.lo), vsc = v4_load(sc);
    const float top = (float)(nb - 1);
    bvh_vbox lb = vbox_empty(), lc = vbox_empty(), rb = vbox_empty(), rc = vbox_empty();
    uint32_t i = t->begin, j = t->end;
    while (i < j) {
      v4 lo = v4_load(c->refs[i].lo), hi = v4_load(c->refs[i].hi), m = v4_add(lo, hi);
      int k[4];
      v4_bins(v4_mul(v4_sub(m, vlo), vsc), top, k);
      if (k[a] < split) {
        vbox_grow(&lb, lo, hi);
        vbox_grow(&lc, m, m);
        ++i;
      } else {
        vbox_grow(&rb, lo, hi);
        vbox_grow(&rc, m, m);
        ref_swap(c, i, --j);
      }
    }
    mid = i;
    vbox_store(&l->box, lb);
    vbox_store(&l->cbox, lc);
    vbox_store(&r->box, rb);
    vbox_store(&r->cbox, rc);
  }
  if (mid == t->begin || mid == t->end) { /* median (or a binned split that came out empty) */
    mid = t->begin + (t->end - t->begin) / 2;
    if (t->axis == 3) select_median(c, t->begin, t->end, mid, t->median_axis);
    l->begin = t->begin;
    l->end = mid;
    r->begin = mid;
    r->end = t->end;
    task_bounds(c, l);
    task_bounds(c, r);
    return;
  }
  l->begin = t->begin;
  l->end = mid;
  r->begin = mid;
  r->end = t->end;
}

static int arena_reserve(bvh_arena *a, size_t nodes, size_t packets) {
  if (a->num_nodes + nodes > a->cap_nodes) {
    size_t cap = a->cap_nodes ? 2 * a->cap_nodes : 256;
    while (cap < a->num_nodes + nodes) cap *= 2;
    wl_bvh4_node *p = realloc(a->nodes, cap * sizeof *p);
    if (!p) return a->nomem = 1, -1;
    a->nodes = p;
    a->cap_nodes = cap;
  }
  if (a->num_packets + packets > a->cap_packets) {
    size_t cap = a->cap_packets ? 2 * a->cap_packets : 256;
    while (cap < a->num_packets + packets) cap *= 2;
    wl_tri4 *p = realloc(a->packets, cap * sizeof *p);
    if (!p) return a->nomem = 1, -1;
    a->packets = p;
    a->cap_packets = cap;
  }
  return 0;
}

static int32_t leaf_encode(size_t first, uint32_t np) {
  return (int32_t) ~(((uint32_t)first << WL_BVH_LEAF_SHIFT) | (np - 1u));
}

static int32_t make_leaf(const bvh_ctx *c, bvh_arena *ar, const bvh_task *t) {
  uint32_t n = t->end - t->begin;
  uint32_t np = (uint32_t)blocks(n);
  if (arena_reserve(ar, 0, np)) return WL_BVH_EMPTY;
  size_t first = ar->num_packets;
  ar->num_packets += np;
  ar->num_leaves++;
  for (uint32_t p = 0; p < np; ++p) {
    wl_tri4 *pk = &ar->packets[first + p];
    memset(pk, 0, sizeof *pk);
    for (int lane = 0; lane < 4; ++lane) {
      uint32_t i = t->begin + p * 4u + (uint32_t)lane;
      pk->prim.s[lane] = -1;
      if (i >= t->end) continue;
      uint32_t id = c->idx[i];
      pk->prim.s[lane] = (wl_i32)id;
      if (c->degenerate[id]) continue;
      const wl_tri *tr = &c->tris[id];
      const float *a = c->pos[tr->v0].s, *b = c->pos[tr->v1].s, *d = c->pos[tr->v2].s;
      pk->v0x.s[lane] = a[0];
      pk->v0y.s[lane] = a[1];
      pk->v0z.s[lane] = a[2];
      pk->v1x.s[lane] = b[0];
      pk->v1y.s[lane] = b[1];
      pk->v1z.s[lane] = b[2];
      pk->v2x.s[lane] = d[0];
      pk->v2y.s[lane] = d[1];
      pk->v2z.s[lane] = d[2];
    }
  }
  return leaf_encode(first, np);
}

static void node_empty_lanes(wl_bvh4_node *nd) {
  for (int k = 0; k < 4; ++k) {
    nd->min_x.s[k] = nd->min_y.s[k] = nd->min_z.s[k] = INFINITY;
    nd->max_x.s[k] = nd->max_y.s[k] = nd->max_z.s[k] = -INFINITY;
    nd->child.s[k] = WL_BVH_EMPTY;
  }
}

static void node_set_lane(wl_bvh4_node *nd, int k, const bvh_box *b, int32_t child) {
  nd->min_x.s[k] = b->lo[0];
  nd->min_y.s[k] = b->lo[1];
  nd->min_z.s[k] = b->lo[2];
  nd->max_x.s[k] = b->hi[0];
  nd->max_y.s[k] = b->hi[1];
  nd->max_z.s[k] = b->hi[2];
  nd->child.s[k] = child;
}

/* Builds the inner node for t (a split task, or the root) at `level`; returns its index in
 * the arena. In the top phase, subtrees at level BVH_TOP_LEVELS + 1 are deferred. */
static int32_t build_inner(bvh_ctx *c, bvh_arena *ar, const bvh_task *t, int level) {
  if (arena_reserve(ar, 1, 0)) return WL_BVH_EMPTY;
  size_t ni = ar->num_nodes++;
  bvh_task ch[4];
  int nc = 1;
  if (level > ar->depth) ar->depth = level;
  ch[0] = *t;
  if (t->end == t->begin) nc = 0;
  while (nc < 4) {
    int pick = -1;
    float best = -1.0f;
    for (int k = 0; k < nc; ++k) {
      if (!ch[k].do_split) continue;
      float key = ch[k].axis == 3 ? (float)(ch[k].end - ch[k].begin) : box_area(&ch[k].box);
      if (key > best) {
        best = key;
        pick = k;
      }
    }
    if (pick < 0) break;
    bvh_task l, r;
    split_task(c, &ch[pick], &l, &r);
    find_split(c, &l, level + 1);
    find_split(c, &r, level + 1);
    ch[pick] = l;
    ch[nc++] = r;
  }
  int32_t enc[4];
  for (int k = 0; k < nc; ++k) {
    if (!ch[k].do_split) enc[k] = make_leaf(c, ar, &ch[k]);
    else if (c->defer && level >= BVH_TOP_LEVELS && c->num_deferred < BVH_MAX_DEFERRED) {
      bvh_deferred *d = &c->deferred[c->num_deferred++];
      d->task = ch[k];
      d->level = level + 1;
      d->parent = (uint32_t)ni;
      d->lane = k;
      enc[k] = WL_BVH_EMPTY; /* patched after the merge */
    } else
      enc[k] = build_inner(c, ar, &ch[k], level + 1);
  }
  wl_bvh4_node *nd = &ar->nodes[ni];
  node_empty_lanes(nd);
  for (int k = 0; k < nc; ++k) node_set_lane(nd, k, &ch[k].box, enc[k]);
  return (int32_t)ni;
}

typedef struct {
  bvh_ctx *c;
  bvh_arena arena;
  int id;
} bvh_worker;

static void *worker_main(void *arg) {
  bvh_worker *w = arg;
  bvh_ctx *c = w->c;
  for (;;) {
    pthread_mutex_lock(&c->lock);
    int k = c->next_deferred < c->num_deferred ? c->next_deferred++ : -1;
    pthread_mutex_unlock(&c->lock);
    if (k < 0) break;
    bvh_deferred *d = &c->deferred[k];
    d->arena = w->id;
    d->local = build_inner(c, &w->arena, &d->task, d->level);
  }
  return NULL;
}

static int cmp_deferred(const void *a, const void *b) {
  const bvh_deferred *x = a, *y = b;
  uint32_t nx = x->task.end - x->task.begin, ny = y->task.end - y->task.begin;
  return (nx < ny) - (nx > ny); /* largest first */
}

/* Rebases the child references of arena nodes [0, n) by node and packet offsets. */
static void rebase(wl_bvh4_node *nodes, size_t n, int32_t node_base, uint32_t packet_base) {
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 4; ++k) {
      int32_t ch = nodes[i].child.s[k];
      if (ch == WL_BVH_EMPTY) continue;
      if (ch >= 0) nodes[i].child.s[k] = ch + node_base;
      else nodes[i].child.s[k] = (int32_t) ~(~(uint32_t)ch + (packet_base << WL_BVH_LEAF_SHIFT));
    }
}

/* Degenerate: |e1 x e2|^2 <= 1e-12 |e1|^2 |e2|^2 (sin of the angle below 1e-6), in double. */
static int tri_degenerate(const float *a, const float *b, const float *d) {
  double e1[3], e2[3];
  for (int k = 0; k < 3; ++k) {
    e1[k] = (double)b[k] - (double)a[k];
    e2[k] = (double)d[k] - (double)a[k];
  }
  double nx = e1[1] * e2[2] - e1[2] * e2[1];
  double ny = e1[2] * e2[0] - e1[0] * e2[2];
  double nz = e1[0] * e2[1] - e1[1] * e2[0];
  double n2 = nx * nx + ny * ny + nz * nz;
  double l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
  double l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
  return !(n2 > 1e-12 * l1 * l2) || !isfinite(n2);
}

static void params_fill(const wl_bvh_params *in, bvh_ctx *c) {
  wl_bvh_params p = {0};
  if (in) p = *in;
  c->max_leaf = p.max_leaf > 0 ? (p.max_leaf > BVH_MAX_LEAF ? BVH_MAX_LEAF : p.max_leaf) : 8;
  c->bins = p.bins > 0 ? (p.bins < 4 ? 4 : (p.bins > BVH_MAX_BINS ? BVH_MAX_BINS : p.bins)) : 16;
  c->cost_node = p.cost_node > 0.0f ? p.cost_node : 1.0f;
  c->cost_packet = p.cost_packet > 0.0f ? p.cost_packet : 1.5f;
}

static int num_threads(const wl_bvh_params *p, size_t ntris) {
  if (ntris < BVH_PARALLEL_MIN) return 1;
  long n = p && p->threads > 0 ? p->threads : sysconf(_SC_NPROCESSORS_ONLN);
  return n < 1 ? 1 : (n > BVH_THREADS ? BVH_THREADS : (int)n);
}

int wl_bvh_build_ex(const wl_f4 *pos, const wl_tri *tris, size_t ntris,
                    const wl_bvh_params *params, wl_bvh *out) {
  double t0 = wl_now();
  bvh_ctx c;
  bvh_arena top;
  bvh_worker workers[BVH_THREADS];
  int nthreads = num_threads(params, ntris), err = WL_ERR_NOMEM;
  memset(&c, 0, sizeof c);
  memset(&top, 0, sizeof top);
  memset(workers, 0, sizeof workers);
  memset(out, 0, sizeof *out);
  if (ntris > ((size_t)1 << 27) || (ntris && (!pos || !tris))) return WL_ERR_ARGS;
  params_fill(params, &c);
  c.pos = pos;
  c.tris = tris;
  c.refs = aligned_alloc(16, (ntris ? ntris : 1) * sizeof *c.refs);
  c.idx = malloc((ntris ? ntris : 1) * sizeof *c.idx);
  c.degenerate = malloc(ntris ? ntris : 1);
  if (!c.refs || !c.idx || !c.degenerate) goto done;

  bvh_task root;
  root.begin = 0;
  root.end = (uint32_t)ntris;
  bvh_vbox rb = vbox_empty(), rcb = vbox_empty();
  for (size_t i = 0; i < ntris; ++i) {
    const float *a = pos[tris[i].v0].s, *b = pos[tris[i].v1].s, *d = pos[tris[i].v2].s;
    bvh_box *pb = &c.refs[i];
    for (int k = 0; k < 3; ++k) {
      float lo = a[k] < b[k] ? a[k] : b[k], hi = a[k] > b[k] ? a[k] : b[k];
      pb->lo[k] = d[k] < lo ? d[k] : lo;
      pb->hi[k] = d[k] > hi ? d[k] : hi;
    }
    pb->lo[3] = pb->hi[3] = 0.0f;
    c.degenerate[i] = (unsigned char)tri_degenerate(a, b, d);
    c.idx[i] = (uint32_t)i;
    v4 lo = v4_load(pb->lo), hi = v4_load(pb->hi), m = v4_add(lo, hi);
    vbox_grow(&rb, lo, hi);
    vbox_grow(&rcb, m, m);
  }
  vbox_store(&root.box, rb);
  vbox_store(&root.cbox, rcb);
  find_split(&c, &root, 1);
  /* typical sizes: ntris / 8 nodes, ntris / 4 packets; growing by doubling costs copies */
  if (nthreads > 1) {
    if (arena_reserve(&top, 64, 64)) goto done;
    for (int k = 0; k < nthreads; ++k)
      if (arena_reserve(&workers[k].arena, ntris / 6 / (size_t)nthreads + 64,
                        ntris / 3 / (size_t)nthreads + 64))
        goto done;
  } else if (arena_reserve(&top, ntris / 6 + 64, ntris / 3 + 64))
    goto done;
  if (ntris == 1 || !root.do_split) {
    /* the root is an inner node even when everything fits one leaf */
    if (arena_reserve(&top, 1, 0)) goto done;
    top.num_nodes = 1;
    top.depth = 1;
    node_empty_lanes(&top.nodes[0]);
    if (ntris) node_set_lane(&top.nodes[0], 0, &root.box, make_leaf(&c, &top, &root));
  } else {
    c.defer = nthreads > 1;
    build_inner(&c, &top, &root, 1);
    c.defer = 0;
  }
  if (top.nomem) goto done;

  /* subtrees: largest first, to whichever worker is free */
  if (c.num_deferred) {
    qsort(c.deferred, (size_t)c.num_deferred, sizeof c.deferred[0], cmp_deferred);
    pthread_mutex_init(&c.lock, NULL);
    int started = 0;
    for (int k = 0; k < nthreads; ++k) {
      workers[k].c = &c;
      workers[k].id = k;
    }
    pthread_t th[BVH_THREADS];
    for (int k = 1; k < nthreads; ++k)
      if (pthread_create(&th[k], NULL, worker_main, &workers[k]) == 0) ++started;
      else break;
    worker_main(&workers[0]);
    for (int k = 1; k <= started; ++k) pthread_join(th[k], NULL);
    pthread_mutex_destroy(&c.lock);
  }

  /* merge: top arena, then the workers' arenas, child references rebased */
  size_t nn = top.num_nodes, np = top.num_packets, leaves = top.num_leaves;
  int depth = top.depth;
  for (int k = 0; k < nthreads; ++k) {
    if (workers[k].arena.nomem) goto done;
    nn += workers[k].arena.num_nodes;
    np += workers[k].arena.num_packets;
    leaves += workers[k].arena.num_leaves;
    if (workers[k].arena.depth > depth) depth = workers[k].arena.depth;
  }
  if (c.num_deferred) {
    size_t nb[BVH_THREADS], pb[BVH_THREADS], bn = top.num_nodes, bp = top.num_packets;
    if (arena_reserve(&top, nn - top.num_nodes, np - top.num_packets)) goto done;
    for (int k = 0; k < nthreads; ++k) {
      bvh_arena *a = &workers[k].arena;
      nb[k] = bn;
      pb[k] = bp;
      rebase(a->nodes, a->num_nodes, (int32_t)bn, (uint32_t)bp);
      if (a->num_nodes) memcpy(top.nodes + bn, a->nodes, a->num_nodes * sizeof *a->nodes);
      if (a->num_packets) memcpy(top.packets + bp, a->packets, a->num_packets * sizeof *a->packets);
      bn += a->num_nodes;
      bp += a->num_packets;
    }
    for (int k = 0; k < c.num_deferred; ++k) {
      const bvh_deferred *d = &c.deferred[k];
      int32_t enc = d->local;
      if (enc >= 0) enc += (int32_t)nb[d->arena];
      else enc = (int32_t) ~(~(uint32_t)enc + ((uint32_t)pb[d->arena] << WL_BVH_LEAF_SHIFT));
      top.nodes[d->parent].child.s[d->lane] = enc;
    }
    top.num_nodes = nn;
    top.num_packets = np;
  }

  out->nodes = top.nodes;
  out->num_nodes = top.num_nodes;
  out->packets = top.packets;
  out->num_packets = top.num_packets;
  out->depth = depth;
  out->num_leaves = leaves;
  for (int k = 0; k < 3; ++k) {
    out->bmin[k] = root.box.lo[k];
    out->bmax[k] = root.box.hi[k];
  }
  if (!out->packets) out->packets = malloc(sizeof *out->packets); /* never NULL */
  if (!out->packets) goto done;
  top.nodes = NULL;
  top.packets = NULL;
  err = 0;
done:
  for (int k = 0; k < nthreads; ++k) {
    free(workers[k].arena.nodes);
    free(workers[k].arena.packets);
  }
  free(top.nodes);
  free(top.packets);
  free(c.refs);
  free(c.idx);
  free(c.degenerate);
  if (err) memset(out, 0, sizeof *out);
  else out->build_ms = (wl_now() - t0) * 1e3;
  return err;
}

int wl_bvh_build(const wl_f4 *pos, const wl_tri *tris, size_t ntris, wl_bvh *out) {
  return wl_bvh_build_ex(pos, tris, ntris, NULL, out);
}

void wl_bvh_free(wl_bvh *b) {
  if (!b) return;
  free(b->nodes);
  free(b->packets);
  memset(b, 0, sizeof *b);
}

/* ---- CPU traversal: a scalar transcription of kernels/shared/bvh.h ---- */

#define BVH_BOX_SHRINK (1.0f - 1.0f / 65536.0f)
#define BVH_BOX_GROW (1.0f + 1.0f / 65536.0f)
#define BVH_TINY_DIR 1e-30f

typedef struct {
  float org[3], inv[3];
  int near_off[3]; /* float4 index of the near plane array (min or max) per axis */
  int kx, ky, kz;
  float sx, sy, sz;
  float ox, oy, oz; /* origin permuted to (kx, ky, kz) */
} cpu_ray;

static void cpu_ray_setup(cpu_ray *r, const float org[3], const float dir[3]) {
  for (int k = 0; k < 3; ++k) {
    float d = dir[k];
    float s = fabsf(d) < BVH_TINY_DIR ? copysignf(BVH_TINY_DIR, d) : d;
    r->org[k] = org[k];
    r->inv[k] = 1.0f / s;
    r->near_off[k] = 2 * k + (r->inv[k] < 0.0f ? 1 : 0);
  }
  float ax = fabsf(dir[0]), ay = fabsf(dir[1]), az = fabsf(dir[2]);
  int kz = ax > ay ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
  int kx = kz == 2 ? 0 : kz + 1;
  int ky = kx == 2 ? 0 : kx + 1;
  if (dir[kz] < 0.0f) {
    int s = kx;
    kx = ky;
    ky = s;
  }
  r->kx = kx;
  r->ky = ky;
  r->kz = kz;
  r->sx = dir[kx] / dir[kz];
  r->sy = dir[ky] / dir[kz];
  r->sz = 1.0f / dir[kz];
  r->ox = org[kx];
  r->oy = org[ky];
  r->oz = org[kz];
}

static inline const float *f4_lanes(const wl_f4 *base, int k) { return base[k].s; }

/* One lane of the watertight test on packet pk; returns 1 with t, u, v for t in (0, tc). */
static int cpu_tri_lane(const cpu_ray *r, const wl_tri4 *pk, int lane, float tc, float *t,
                        float *u, float *v) {
  const wl_f4 *f = &pk->v0x;
  float akx = f4_lanes(f, r->kx)[lane] - r->ox, aky = f4_lanes(f, r->ky)[lane] - r->oy;
  float akz = f4_lanes(f, r->kz)[lane] - r->oz;
  float bkx = f4_lanes(f, 3 + r->kx)[lane] - r->ox, bky = f4_lanes(f, 3 + r->ky)[lane] - r->oy;
  float bkz = f4_lanes(f, 3 + r->kz)[lane] - r->oz;
  float ckx = f4_lanes(f, 6 + r->kx)[lane] - r->ox, cky = f4_lanes(f, 6 + r->ky)[lane] - r->oy;
  float ckz = f4_lanes(f, 6 + r->kz)[lane] - r->oz;
  float ax = akx - r->sx * akz, ay = aky - r->sy * akz;
  float bx = bkx - r->sx * bkz, by = bky - r->sy * bkz;
  float cx = ckx - r->sx * ckz, cy = cky - r->sy * ckz;
  float uu = cx * by - cy * bx;
  float vv = ax * cy - ay * cx;
  float ww = bx * ay - by * ax;
  int neg = uu < 0.0f || vv < 0.0f || ww < 0.0f;
  int pos = uu > 0.0f || vv > 0.0f || ww > 0.0f;
  float det = uu + vv + ww;
  float tt = (uu * (r->sz * akz) + vv * (r->sz * bkz) + ww * (r->sz * ckz)) / det;
  if ((neg && pos) || det == 0.0f || !(tt > 0.0f) || !(tt < tc)) return 0;
  *t = tt;
  *u = vv / det;
  *v = ww / det;
  return 1;
}

int wl_bvh_closest_cpu(const wl_bvh *b, const float org[3], const float dir[3], float tmax,
                       wl_hit *hit) {
  cpu_ray r;
  cpu_ray_setup(&r, org, dir);
  int32_t stack[WL_BVH_STACK];
  float sdist[WL_BVH_STACK];
  int sp = 0;
  float tc = tmax;
  hit->t = INFINITY;
  hit->u = hit->v = 0.0f;
  hit->prim = -1;
  if (!b->nodes || !b->num_nodes) return 0;
  int32_t cur = 0;
  for (;;) {
    while (cur >= 0) {
      const wl_bvh4_node *nd = &b->nodes[cur];
      const wl_f4 *f = &nd->min_x;
      float dist[4];
      int order[4], cnt = 0;
      for (int k = 0; k < 4; ++k) {
        float tnx = (f[r.near_off[0]].s[k] - r.org[0]) * r.inv[0];
        float tny = (f[r.near_off[1]].s[k] - r.org[1]) * r.inv[1];
        float tnz = (f[r.near_off[2]].s[k] - r.org[2]) * r.inv[2];
        float tfx = (f[r.near_off[0] ^ 1].s[k] - r.org[0]) * r.inv[0];
        float tfy = (f[r.near_off[1] ^ 1].s[k] - r.org[1]) * r.inv[1];
        float tfz = (f[r.near_off[2] ^ 1].s[k] - r.org[2]) * r.inv[2];
        float tn = tnx > tny ? tnx : tny;
        tn = tnz > tn ? tnz : tn;
        float tf = tfx < tfy ? tfx : tfy;
        tf = tfz < tf ? tfz : tf;
        float lo = tn * BVH_BOX_SHRINK, hi = tf * BVH_BOX_GROW;
        lo = lo > 0.0f ? lo : 0.0f;
        hi = hi < tc ? hi : tc;
        if (lo <= hi) {
          /* insertion by distance, nearest first */
          int j = cnt++;
          while (j > 0 && dist[j - 1] > lo) {
            dist[j] = dist[j - 1];
            order[j] = order[j - 1];
            --j;
          }
          dist[j] = lo;
          order[j] = k;
        }
      }
      if (cnt == 0) {
        cur = WL_BVH_EMPTY;
        break;
      }
      for (int j = cnt - 1; j > 0; --j) {
        stack[sp] = nd->child.s[order[j]];
        sdist[sp] = dist[j];
        ++sp;
      }
      cur = nd->child.s[order[0]];
    }
    if (cur != WL_BVH_EMPTY) {
      uint32_t enc = ~(uint32_t)cur;
      uint32_t first = enc >> WL_BVH_LEAF_SHIFT, np = (enc & ((1u << WL_BVH_LEAF_SHIFT) - 1)) + 1;
      for (uint32_t p = first; p < first + np; ++p)
        for (int lane = 0; lane < 4; ++lane) {
          float t, u, v;
          if (cpu_tri_lane(&r, &b->packets[p], lane, tc, &t, &u, &v)) {
            tc = t;
            hit->t = t;
            hit->u = u;
            hit->v = v;
            hit->prim = b->packets[p].prim.s[lane];
          }
        }
    }
    for (;;) {
      if (sp == 0) return hit->prim >= 0;
      --sp;
      if (sdist[sp] <= tc) break;
    }
    cur = stack[sp];
  }
}
