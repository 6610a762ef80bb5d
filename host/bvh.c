/* bvh.c: binned SAH build of the BVH4 (see bvh.h) and the CPU mirror of the traversal.
 *
 * Build outline: per-triangle bounds and centroids; a task is a range of the index array with
 * its bounds, centroid bounds and best binned split. An inner node starts with its own task
 * as the only child and repeatedly splits the child of largest area (largest count near the
 * depth limit) until it has four or none can be split; every child is then either a leaf
 * (packets appended) or recursed into. Nodes are numbered in depth-first pre-order, root 0.
 *
 * The CPU traversal repeats kernels/shared/bvh.h operation for operation (no FMA: ISO C mode
 * keeps -ffp-contract=off), which is what lets tests compare t bitwise.
 */
#include "bvh.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "cl_util.h" /* wl_now */

#define BVH_MAX_BINS 32
#define BVH_MAX_LEAF 32 /* 8 packets: the width of the leaf count field */

typedef struct {
  float lo[4], hi[4]; /* lane 3 unused (0) */
} bvh_box;

typedef struct {
  uint32_t begin, end;
  bvh_box box, cbox; /* triangle bounds, centroid bounds (centroid = lo + hi, unscaled) */
  int axis;          /* split: 0..2 binned, 3 median on median_axis, -1 none */
  int split_bin;     /* binned: triangles in bins < split_bin go left */
  int median_axis;
  int do_split;
} bvh_task;

typedef struct {
  const wl_f4 *pos;
  const wl_tri *tris;
  bvh_box *pbox;
  uint32_t *idx;
  unsigned char *degenerate;
  wl_bvh4_node *nodes;
  size_t num_nodes, cap_nodes;
  wl_tri4 *packets;
  size_t num_packets, cap_packets;
  size_t num_leaves;
  int depth;
  int max_leaf, bins;
  float cost_node, cost_packet;
} bvh_ctx;

static inline void box_empty(bvh_box *b) {
  for (int k = 0; k < 4; ++k) {
    b->lo[k] = INFINITY;
    b->hi[k] = -INFINITY;
  }
  b->lo[3] = b->hi[3] = 0.0f;
}

static inline void box_grow(bvh_box *b, const bvh_box *c) {
  for (int k = 0; k < 4; ++k) {
    b->lo[k] = c->lo[k] < b->lo[k] ? c->lo[k] : b->lo[k];
    b->hi[k] = c->hi[k] > b->hi[k] ? c->hi[k] : b->hi[k];
  }
}

static inline void box_grow_point(bvh_box *b, const float p[4]) {
  for (int k = 0; k < 4; ++k) {
    b->lo[k] = p[k] < b->lo[k] ? p[k] : b->lo[k];
    b->hi[k] = p[k] > b->hi[k] ? p[k] : b->hi[k];
  }
}

/* Half the surface area; 0 for an empty box. */
static inline float box_area(const bvh_box *b) {
  float dx = b->hi[0] - b->lo[0], dy = b->hi[1] - b->lo[1], dz = b->hi[2] - b->lo[2];
  if (!(dx >= 0.0f) || !(dy >= 0.0f) || !(dz >= 0.0f)) return 0.0f;
  return dx * dy + dy * dz + dz * dx;
}

static inline void centroid(const bvh_box *b, float c[4]) {
  for (int k = 0; k < 4; ++k) c[k] = b->lo[k] + b->hi[k];
}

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

static inline int bin_of(float c, float lo, float scale, int nb) {
  int k = (int)((c - lo) * scale);
  return k < 0 ? 0 : (k >= nb ? nb - 1 : k);
}

/* Fills t->axis/split_bin/do_split. level: the BVH4 level an inner node made of t would get. */
static void find_split(bvh_ctx *c, bvh_task *t, int level) {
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
  const int nb = c->bins;
  float scale[3];
  int use[3];
  for (int a = 0; a < 3; ++a) {
    float ext = t->cbox.hi[a] - t->cbox.lo[a];
    use[a] = ext > 0.0f && isfinite(ext);
    scale[a] = use[a] ? (float)nb * (1.0f - 1e-6f) / ext : 0.0f;
  }
  bvh_box bins[3][BVH_MAX_BINS];
  uint32_t cnt[3][BVH_MAX_BINS];
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < nb; ++k) {
      box_empty(&bins[a][k]);
      cnt[a][k] = 0;
    }
  for (uint32_t i = t->begin; i < t->end; ++i) {
    const bvh_box *pb = &c->pbox[c->idx[i]];
    float cc[4];
    centroid(pb, cc);
    for (int a = 0; a < 3; ++a) {
      int k = bin_of(cc[a], t->cbox.lo[a], scale[a], nb);
      box_grow(&bins[a][k], pb);
      cnt[a][k]++;
    }
  }
  float best_cost = INFINITY;
  int best_axis = -1, best_bin = 0;
  for (int a = 0; a < 3; ++a) {
    if (!use[a]) continue;
    float rcost[BVH_MAX_BINS];
    bvh_box acc;
    uint32_t nacc = 0;
    box_empty(&acc);
    for (int k = nb - 1; k > 0; --k) { /* rcost[k]: bins k..nb-1 on the right */
      box_grow(&acc, &bins[a][k]);
      nacc += cnt[a][k];
      rcost[k] = box_area(&acc) * (float)blocks(nacc);
    }
    box_empty(&acc);
    nacc = 0;
    for (int k = 1; k < nb; ++k) {
      box_grow(&acc, &bins[a][k - 1]);
      nacc += cnt[a][k - 1];
      if (nacc == 0 || nacc == n) continue;
      float cost = box_area(&acc) * (float)blocks(nacc) + rcost[k];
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
  t->do_split = must_split || split_cost < leaf_cost;
}

static inline float centroid_axis(const bvh_ctx *c, uint32_t id, int a) {
  return c->pbox[id].lo[a] + c->pbox[id].hi[a];
}

/* Reorders idx[b, e) so that idx[m] has the key of rank m - b on axis a and no key after it
 * is smaller (quickselect, Lomuto partition: the pivot lands at its final place each round). */
static void select_median(bvh_ctx *c, uint32_t b, uint32_t e, uint32_t m, int a) {
  uint32_t *idx = c->idx;
  while (e - b > 1) {
    uint32_t pi = b + (e - b) / 2, s = idx[pi];
    idx[pi] = idx[e - 1];
    idx[e - 1] = s;
    float pivot = centroid_axis(c, s, a);
    uint32_t store = b;
    for (uint32_t i = b; i + 1 < e; ++i)
      if (centroid_axis(c, idx[i], a) < pivot) {
        uint32_t t = idx[i];
        idx[i] = idx[store];
        idx[store++] = t;
      }
    idx[e - 1] = idx[store];
    idx[store] = s;
    if (m == store) return;
    if (m < store) e = store;
    else b = store + 1;
  }
}

static void task_bounds(bvh_ctx *c, bvh_task *t) {
  box_empty(&t->box);
  box_empty(&t->cbox);
  for (uint32_t i = t->begin; i < t->end; ++i) {
    const bvh_box *pb = &c->pbox[c->idx[i]];
    float cc[4];
    centroid(pb, cc);
    box_grow(&t->box, pb);
    box_grow_point(&t->cbox, cc);
  }
}

/* Splits t (do_split set) into l and r with bounds; their splits are not evaluated yet. */
static void split_task(bvh_ctx *c, const bvh_task *t, bvh_task *l, bvh_task *r) {
  uint32_t mid;
  if (t->axis == 3) {
    mid = t->begin + (t->end - t->begin) / 2;
    select_median(c, t->begin, t->end, mid, t->median_axis);
    l->begin = t->begin;
    l->end = mid;
    r->begin = mid;
    r->end = t->end;
    task_bounds(c, l);
    task_bounds(c, r);
    return;
  }
  const int a = t->axis, nb = c->bins;
  const float lo = t->cbox.lo[a];
  const float scale = (float)nb * (1.0f - 1e-6f) / (t->cbox.hi[a] - t->cbox.lo[a]);
  uint32_t *idx = c->idx;
  uint32_t i = t->begin, j = t->end;
  box_empty(&l->box);
  box_empty(&l->cbox);
  box_empty(&r->box);
  box_empty(&r->cbox);
  while (i < j) {
    uint32_t id = idx[i];
    const bvh_box *pb = &c->pbox[id];
    float cc[4];
    centroid(pb, cc);
    if (bin_of(cc[a], lo, scale, nb) < t->split_bin) {
      box_grow(&l->box, pb);
      box_grow_point(&l->cbox, cc);
      ++i;
    } else {
      box_grow(&r->box, pb);
      box_grow_point(&r->cbox, cc);
      idx[i] = idx[--j];
      idx[j] = id;
    }
  }
  mid = i;
  l->begin = t->begin;
  l->end = mid;
  r->begin = mid;
  r->end = t->end;
}

static int32_t make_leaf(bvh_ctx *c, const bvh_task *t) {
  uint32_t n = t->end - t->begin;
  uint32_t np = (uint32_t)blocks(n);
  size_t first = c->num_packets;
  c->num_packets += np;
  c->num_leaves++;
  for (uint32_t p = 0; p < np; ++p) {
    wl_tri4 *pk = &c->packets[first + p];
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
  return (int32_t) ~(((uint32_t)first << WL_BVH_LEAF_SHIFT) | (np - 1u));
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

/* Builds the inner node for t (a split task, or the root) at `level`; returns its index. */
static int32_t build_inner(bvh_ctx *c, const bvh_task *t, int level) {
  size_t ni = c->num_nodes++;
  bvh_task ch[4];
  int nc = 1;
  if (level > c->depth) c->depth = level;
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
  for (int k = 0; k < nc; ++k)
    enc[k] = ch[k].do_split ? build_inner(c, &ch[k], level + 1) : make_leaf(c, &ch[k]);
  wl_bvh4_node *nd = &c->nodes[ni];
  node_empty_lanes(nd);
  for (int k = 0; k < nc; ++k) node_set_lane(nd, k, &ch[k].box, enc[k]);
  return (int32_t)ni;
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

int wl_bvh_build_ex(const wl_f4 *pos, const wl_tri *tris, size_t ntris,
                    const wl_bvh_params *params, wl_bvh *out) {
  double t0 = wl_now();
  bvh_ctx c;
  memset(&c, 0, sizeof c);
  memset(out, 0, sizeof *out);
  if (ntris > ((size_t)1 << 27) || (ntris && (!pos || !tris))) return WL_ERR_ARGS;
  params_fill(params, &c);
  c.pos = pos;
  c.tris = tris;
  c.cap_nodes = ntris ? ntris : 1;
  c.cap_packets = ntris ? ntris : 1;
  c.pbox = malloc((ntris ? ntris : 1) * sizeof *c.pbox);
  c.idx = malloc((ntris ? ntris : 1) * sizeof *c.idx);
  c.degenerate = malloc(ntris ? ntris : 1);
  c.nodes = malloc(c.cap_nodes * sizeof *c.nodes);
  c.packets = malloc(c.cap_packets * sizeof *c.packets);
  if (!c.pbox || !c.idx || !c.degenerate || !c.nodes || !c.packets) goto nomem;

  bvh_task root;
  root.begin = 0;
  root.end = (uint32_t)ntris;
  box_empty(&root.box);
  box_empty(&root.cbox);
  for (size_t i = 0; i < ntris; ++i) {
    const float *a = pos[tris[i].v0].s, *b = pos[tris[i].v1].s, *d = pos[tris[i].v2].s;
    bvh_box *pb = &c.pbox[i];
    for (int k = 0; k < 3; ++k) {
      float lo = a[k] < b[k] ? a[k] : b[k], hi = a[k] > b[k] ? a[k] : b[k];
      pb->lo[k] = d[k] < lo ? d[k] : lo;
      pb->hi[k] = d[k] > hi ? d[k] : hi;
    }
    pb->lo[3] = pb->hi[3] = 0.0f;
    c.degenerate[i] = (unsigned char)tri_degenerate(a, b, d);
    c.idx[i] = (uint32_t)i;
    float cc[4];
    centroid(pb, cc);
    box_grow(&root.box, pb);
    box_grow_point(&root.cbox, cc);
  }
  find_split(&c, &root, 1);
  if (ntris == 1 || !root.do_split) {
    /* the root is an inner node even when everything fits one leaf */
    c.num_nodes = 1;
    c.depth = 1;
    node_empty_lanes(&c.nodes[0]);
    if (ntris) node_set_lane(&c.nodes[0], 0, &root.box, make_leaf(&c, &root));
  } else {
    build_inner(&c, &root, 1);
  }

  out->nodes = c.nodes;
  out->num_nodes = c.num_nodes;
  out->packets = c.packets;
  out->num_packets = c.num_packets;
  out->depth = c.depth;
  out->num_leaves = c.num_leaves;
  for (int k = 0; k < 3; ++k) {
    out->bmin[k] = root.box.lo[k];
    out->bmax[k] = root.box.hi[k];
  }
  /* shrink to size; keep the larger block if realloc declines */
  wl_bvh4_node *nn = realloc(out->nodes, out->num_nodes * sizeof *nn);
  if (nn) out->nodes = nn;
  if (out->num_packets) {
    wl_tri4 *np = realloc(out->packets, out->num_packets * sizeof *np);
    if (np) out->packets = np;
  }
  free(c.pbox);
  free(c.idx);
  free(c.degenerate);
  out->build_ms = (wl_now() - t0) * 1e3;
  return 0;
nomem:
  free(c.pbox);
  free(c.idx);
  free(c.degenerate);
  free(c.nodes);
  free(c.packets);
  return WL_ERR_NOMEM;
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
