/* test_kdtree.c: the photon kd-tree: device build (host/kdtree.c, kernels/shared/kdtree.h)
 * and its queries (kd_knn, kd_radius_sum through kernels/tests/kdtree_test.cl).
 *
 *  - heap invariants on the tree read back, for every node (not a sample): left subtree <=
 *    the node on its axis, right subtree >=; leaves (2i+1 >= n) marked WL_PH_LEAF, the others
 *    0..2; the multiset of photons unchanged with flags, power and direction bit-exact;
 *  - k-NN and radius queries against an independent CPU reference in double: an exhaustive
 *    scan of the uniform-grid cells covering a ball that grows until it holds the k nearest
 *    (itself checked against a scan of all photons on a subset of the queries), on 10^6
 *    pool-like photons (floor, walls, some in the volume, exact duplicates) and 10^5 queries
 *    with flag masks, the normal-side filter, the flattened metric, finite and infinite radii;
 *  - degenerate sets against a scan of all photons: many photons at one point, all on one
 *    plane, all on one line (axis-aligned and diagonal), all at one point, tiny n, k > n;
 *  - n = 0 and n = 1, and a rebuild after the scratch grew.
 * Comparison rule: sets of neighbours are compared by their sorted distances (so ties at equal
 * distance may pick any photon), each returned index must be distinct, pass the filters and
 * have the distance the device reported; a photon whose distance is within KD_TOL of the
 * search radius may be in or out. Seeds are fixed; the tolerances are the constants below.
 * WL_TEST_FILTER=<cmocka pattern> runs a subset (e.g. test_kdtree_empty*).
 */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kdtree.h"

#define KMAX 64          /* KD_MAX_K of kdtree_test.cl as built here (its default) */
#define WG_QUERY 64      /* queries per work-group */
#define POOL_N 1000000u  /* photons of the pool test */
#define POOL_Q 100000u   /* queries of the pool tests */
#define FULL_Q 100u      /* of those, also checked against a scan of all photons */
#define DIR_MARGIN 0.05  /* |dot(photon dir, test normal)| >= this: the side is unambiguous */
/* d2 tolerance: float rounding of p - x (coordinates up to ~4 m) and of the sums */
#define KD_TOL(d2, flat) ((1.0 + (flat)) * (4e-6 * sqrt(d2) + 4e-6 * (d2)) + 1e-12)
#define POWER_REL_TOL 2e-5

/* Test normals: photon directions keep DIR_MARGIN from every plane through them. */
static const double NRM[8][3] = {{0, 1, 0},
                                 {1, 0, 0},
                                 {-1, 0, 0},
                                 {0, 0, 1},
                                 {0, 0, -1},
                                 {0, -1, 0},
                                 {0.2672612419124244, 0.5345224838248488, 0.8017837257372732},
                                 {-0.8728715609439696, 0.4364357804719848, 0.2182178902359924}};

/* ---- photons on the host ---- */

typedef struct {
  wl_photon *ph;   /* as uploaded */
  double (*dir)[3]; /* the unquantized direction of each photon */
  uint32_t n;
} photon_set;




static uint32_t ph_bits(const wl_photon *p) { return wl_test_f2u(p->pos.s[3]); }

static void set_alloc(photon_set *s, uint32_t n) {
  s->n = n;
  s->ph = calloc(n ? n : 1, sizeof *s->ph);
  s->dir = calloc(n ? n : 1, sizeof *s->dir);
  assert_non_null(s->ph);
  assert_non_null(s->dir);
}

static void set_free(photon_set *s) {
  free(s->ph);
  free(s->dir);
  memset(s, 0, sizeof *s);
}

/* A random direction; into_y < 0 / > 0 biases its y sign (0: any). Keeps DIR_MARGIN. */
static void rand_dir(uint64_t *rng, int into_y, double d[3]) {
  for (;;) {
    double z = 2.0 * wl_test_rand(rng) - 1.0, a = 6.283185307179586 * wl_test_rand(rng);
    double r = sqrt(fmax(0.0, 1.0 - z * z));
    d[0] = r * cos(a);
    d[1] = z;
    d[2] = r * sin(a);
    if (into_y && wl_test_rand(rng) < 0.9 && (d[1] < 0) != (into_y < 0)) d[1] = -d[1];
    int ok = 1;
    for (int j = 0; j < 8; ++j)
      ok &= fabs(d[0] * NRM[j][0] + d[1] * NRM[j][1] + d[2] * NRM[j][2]) >= DIR_MARGIN;
    if (ok) return;
  }
}

/* Photon i at p with random flags (one or two WL_PHF_* bits), power, direction and garbage in
 * the axis bits (the build must overwrite them). */
static void set_photon(photon_set *s, uint32_t i, const double p[3], int into_y, uint64_t *rng) {
  static const uint32_t fl[5] = {WL_PHF_DIRECT, WL_PHF_CAUSTIC, WL_PHF_INDIRECT,
                                 WL_PHF_DIRECT | WL_PHF_INDIRECT, WL_PHF_CAUSTIC | (1u << 13)};
  uint32_t flags = fl[(int)(wl_test_rand(rng) * 5.0)] | (uint32_t)(wl_test_rand(rng) * 4.0);
  rand_dir(rng, into_y, s->dir[i]);
  wl_photon *q = &s->ph[i];
  for (int k = 0; k < 3; ++k) {
    q->pos.s[k] = (float)p[k];
    q->power.s[k] = (float)(0.1 + 2.0 * wl_test_rand(rng));
  }
  q->pos.s[3] = wl_test_u2f(flags);
  q->power.s[3] = wl_test_u2f(wl_photon_pack_dir(s->dir[i]));
}

/* Pool-like photons: 75 % on the 4 x 4 m floor (y = 0), 19 % on the four 2 m walls, 5 % in
 * the volume, 1 % exact copies of earlier positions. */
static void make_pool(photon_set *s, uint32_t n, uint64_t seed) {
  set_alloc(s, n);
  uint64_t rng = seed;
  for (uint32_t i = 0; i < n; ++i) {
    double u = wl_test_rand(&rng), p[3];
    double a = 4.0 * wl_test_rand(&rng) - 2.0, b = 4.0 * wl_test_rand(&rng) - 2.0;
    double h = 2.0 * wl_test_rand(&rng);
    int into = 0;
    if (u < 0.75) {
      p[0] = a, p[1] = 0.0, p[2] = b, into = -1;
    } else if (u < 0.94) {
      int w = (int)(wl_test_rand(&rng) * 4.0);
      double side = (w & 1) ? 2.0 : -2.0;
      if (w < 2) p[0] = side, p[1] = h, p[2] = a;
      else p[0] = a, p[1] = h, p[2] = side;
    } else if (u < 0.99 || i == 0) {
      p[0] = a, p[1] = h, p[2] = b;
    } else {
      uint32_t j = (uint32_t)(wl_test_rand(&rng) * i);
      for (int k = 0; k < 3; ++k) p[k] = s->ph[j].pos.s[k];
    }
    set_photon(s, i, p, into, &rng);
  }
}

/* ---- device ---- */

typedef struct {
  wl_cl *cl;
  cl_program prog;
  wl_kdtree kd;
  cl_kernel k_knn, k_radius;
} kd_dev;

static void dev_open(void **state, kd_dev *d) {
  memset(d, 0, sizeof *d);
  d->cl = wl_test_cl(state);
  assert_int_equal(wl_cl_program(d->cl, "tests/kdtree_test.cl", "", &d->prog), CL_SUCCESS);
  assert_int_equal(wl_kdtree_init(d->cl, d->prog, &d->kd), CL_SUCCESS);
  assert_int_equal(wl_cl_kernel(d->cl, d->prog, "t_kd_knn", &d->k_knn), CL_SUCCESS);
  assert_int_equal(wl_cl_kernel(d->cl, d->prog, "t_kd_radius", &d->k_radius), CL_SUCCESS);
}

static void dev_close(kd_dev *d) {
  wl_kdtree_release(d->cl, &d->kd);
  wl_kdtree_release(d->cl, &d->kd); /* idempotent */
  clReleaseKernel(d->k_knn);
  clReleaseKernel(d->k_radius);
}

static cl_mem dev_buffer(kd_dev *d, size_t bytes, const void *host) {
  cl_mem b = NULL;
  assert_int_equal(wl_cl_buffer(d->cl, CL_MEM_READ_WRITE, bytes, host, &b), CL_SUCCESS);
  return b;
}

static void dev_read(kd_dev *d, cl_mem b, size_t bytes, void *host) {
  if (!bytes) return;
  assert_int_equal(clEnqueueReadBuffer(d->cl->queue, b, CL_TRUE, 0, bytes, host, 0, NULL, NULL),
                   CL_SUCCESS);
}

/* Uploads s, builds the tree, returns the buffer; *tree (n photons, caller frees) = read back. */
static cl_mem dev_build(kd_dev *d, const photon_set *s, wl_photon **tree) {
  cl_mem b = dev_buffer(d, (size_t)s->n * sizeof(wl_photon), s->ph);
  double ms = -1.0;
  assert_int_equal(wl_kdtree_build(d->cl, &d->kd, b, s->n, &ms), CL_SUCCESS);
  assert_true(ms >= 0.0);
  *tree = malloc((s->n ? s->n : 1) * sizeof **tree);
  assert_non_null(*tree);
  dev_read(d, b, (size_t)s->n * sizeof(wl_photon), *tree);
  return b;
}

/* Queries: q = (x, max_r2 or r2), qn = (nrm, flat), qmask. */
typedef struct {
  cl_float4 *q, *qn;
  cl_uint *mask;
  uint32_t nq;
} query_set;

static void qs_alloc(query_set *qs, uint32_t nq) {
  qs->nq = nq;
  qs->q = calloc(nq, sizeof *qs->q);
  qs->qn = calloc(nq, sizeof *qs->qn);
  qs->mask = calloc(nq, sizeof *qs->mask);
  assert_true(qs->q && qs->qn && qs->mask);
}

static void qs_free(query_set *qs) {
  free(qs->q);
  free(qs->qn);
  free(qs->mask);
  memset(qs, 0, sizeof *qs);
}

typedef struct {
  cl_uint *idx;
  float *d2, *r2;
  cl_int *m;
} knn_out;

static void knn_free(knn_out *o) {
  free(o->idx);
  free(o->d2);
  free(o->r2);
  free(o->m);
}

/* o (caller frees: knn_free) = the nq answers in the buffers of a t_kd_knn-style kernel. */
static void knn_read(kd_dev *d, size_t nq, cl_mem bi, cl_mem bd, cl_mem bc, cl_mem br,
                     knn_out *o) {
  o->idx = malloc(nq * KMAX * sizeof *o->idx);
  o->d2 = malloc(nq * KMAX * sizeof *o->d2);
  o->m = malloc(nq * sizeof *o->m);
  o->r2 = malloc(nq * sizeof *o->r2);
  assert_true(o->idx && o->d2 && o->m && o->r2);
  dev_read(d, bi, nq * KMAX * sizeof *o->idx, o->idx);
  dev_read(d, bd, nq * KMAX * sizeof *o->d2, o->d2);
  dev_read(d, bc, nq * sizeof *o->m, o->m);
  dev_read(d, br, nq * sizeof *o->r2, o->r2);
}

/* t_kd_knn (run 0) or t_kd_knn_hint (runs of `run`, guess factor `scale`) over qs; with a
 * run, *retried[i] (caller frees) as kd_knn_hint's. */
static void dev_knn_run(kd_dev *d, cl_mem ph, uint32_t n, const query_set *qs, int k,
                        cl_uint run, float scale, knn_out *o, cl_int **retried) {
  size_t nq = qs->nq;
  cl_kernel kh = d->k_knn;
  if (run) assert_int_equal(wl_cl_kernel(d->cl, d->prog, "t_kd_knn_hint", &kh), CL_SUCCESS);
  cl_mem bq = dev_buffer(d, nq * sizeof *qs->q, qs->q);
  cl_mem bn = dev_buffer(d, nq * sizeof *qs->qn, qs->qn);
  cl_mem bm = dev_buffer(d, nq * sizeof *qs->mask, qs->mask);
  cl_mem bi = dev_buffer(d, nq * KMAX * sizeof(cl_uint), NULL);
  cl_mem bd = dev_buffer(d, nq * KMAX * sizeof(float), NULL);
  cl_mem bc = dev_buffer(d, nq * sizeof(cl_int), NULL);
  cl_mem br = dev_buffer(d, nq * sizeof(float), NULL);
  cl_mem bt = dev_buffer(d, nq * sizeof(cl_int), NULL);
  cl_uint nn = n, nqq = qs->nq;
  cl_int kk = k;
  if (run)
    assert_int_equal(wl_cl_args(kh, 14, WL_ARG(ph), WL_ARG(nn), WL_ARG(bq), WL_ARG(bn),
                                WL_ARG(bm), WL_ARG(nqq), WL_ARG(kk), WL_ARG(run), WL_ARG(scale),
                                WL_ARG(bi), WL_ARG(bd), WL_ARG(bc), WL_ARG(br), WL_ARG(bt)),
                     CL_SUCCESS);
  else
    assert_int_equal(wl_cl_args(kh, 11, WL_ARG(ph), WL_ARG(nn), WL_ARG(bq), WL_ARG(bn),
                                WL_ARG(bm), WL_ARG(nqq), WL_ARG(kk), WL_ARG(bi), WL_ARG(bd),
                                WL_ARG(bc), WL_ARG(br)),
                     CL_SUCCESS);
  assert_int_equal(wl_cl_run1d(d->cl, kh, run ? (nq + run - 1) / run : nq, WG_QUERY),
                   CL_SUCCESS);
  knn_read(d, nq, bi, bd, bc, br, o);
  if (run) {
    *retried = malloc(nq * sizeof **retried);
    assert_non_null(*retried);
    dev_read(d, bt, nq * sizeof **retried, *retried);
    clReleaseKernel(kh);
  }
  cl_mem *bs[8] = {&bq, &bn, &bm, &bi, &bd, &bc, &br, &bt};
  for (int i = 0; i < 8; ++i) wl_cl_release(d->cl, bs[i], 0);
}

static void dev_knn(kd_dev *d, cl_mem ph, uint32_t n, const query_set *qs, int k, knn_out *o) {
  dev_knn_run(d, ph, n, qs, k, 0, 0.0f, o, NULL);
}

static void dev_radius(kd_dev *d, cl_mem ph, uint32_t n, const query_set *qs, cl_uint *cnt,
                       cl_float4 *pw) {
  size_t nq = qs->nq;
  cl_mem bq = dev_buffer(d, nq * sizeof *qs->q, qs->q);
  cl_mem bn = dev_buffer(d, nq * sizeof *qs->qn, qs->qn);
  cl_mem bm = dev_buffer(d, nq * sizeof *qs->mask, qs->mask);
  cl_mem bc = dev_buffer(d, nq * sizeof(cl_uint), NULL);
  cl_mem bp = dev_buffer(d, nq * sizeof(cl_float4), NULL);
  cl_uint nn = n, nqq = qs->nq;
  assert_int_equal(wl_cl_args(d->k_radius, 8, WL_ARG(ph), WL_ARG(nn), WL_ARG(bq), WL_ARG(bn),
                              WL_ARG(bm), WL_ARG(nqq), WL_ARG(bc), WL_ARG(bp)),
                   CL_SUCCESS);
  assert_int_equal(wl_cl_run1d(d->cl, d->k_radius, nq, WG_QUERY), CL_SUCCESS);
  dev_read(d, bc, nq * sizeof *cnt, cnt);
  dev_read(d, bp, nq * sizeof *pw, pw);
  cl_mem *bs[5] = {&bq, &bn, &bm, &bc, &bp};
  for (int i = 0; i < 5; ++i) wl_cl_release(d->cl, bs[i], 0);
}

/* ---- tree invariants ---- */

static int cmp_photon(const void *a, const void *b) { return memcmp(a, b, sizeof(wl_photon)); }

/* Every node against every ancestor, leaf marks, and the multiset of photons. */
static void check_tree(const photon_set *s, const wl_photon *t) {
  uint32_t n = s->n;
  for (uint32_t i = 0; i < n; ++i) {
    uint32_t a = ph_bits(&t[i]) & WL_PH_AXIS_MASK;
    if ((uint64_t)2 * i + 1 >= n) {
      if (a != WL_PH_LEAF) fail_msg("node %u of %u: no children but axis %u", i, n, a);
    } else if (a > 2) {
      fail_msg("node %u of %u has a child but axis %u", i, n, a);
    }
    for (uint32_t c = i; c > 0;) {
      uint32_t p = (c - 1) / 2, pa = ph_bits(&t[p]) & WL_PH_AXIS_MASK;
      float v = t[i].pos.s[pa], pv = t[p].pos.s[pa];
      int left = (c & 1u) != 0;
      if (left ? !(v <= pv) : !(v >= pv))
        fail_msg("node %u in the %s subtree of %u: axis %u: %.9g vs %.9g", i,
                 left ? "left" : "right", p, pa, (double)v, (double)pv);
      c = p;
    }
  }
  wl_photon *x = malloc((n ? n : 1) * sizeof *x), *y = malloc((n ? n : 1) * sizeof *y);
  assert_true(x && y);
  for (uint32_t i = 0; i < n; ++i) {
    x[i] = s->ph[i];
    y[i] = t[i];
    x[i].pos.s[3] = wl_test_u2f(ph_bits(&x[i]) & ~WL_PH_AXIS_MASK);
    y[i].pos.s[3] = wl_test_u2f(ph_bits(&y[i]) & ~WL_PH_AXIS_MASK);
  }
  qsort(x, n, sizeof *x, cmp_photon);
  qsort(y, n, sizeof *y, cmp_photon);
  for (uint32_t i = 0; i < n; ++i)
    if (memcmp(&x[i], &y[i], sizeof *x)) fail_msg("multiset of photons changed (sorted %u)", i);
  free(x);
  free(y);
}

/* ---- CPU reference ---- */

/* Uniform grid over the photons (counting sort of indices by cell). */
typedef struct {
  double lo[3], cs;
  int dim[3];
  uint32_t *start, *items;
} grid;

static int grid_coord(const grid *g, int k, double v) {
  int c = (int)floor((v - g->lo[k]) / g->cs);
  return c < 0 ? 0 : (c >= g->dim[k] ? g->dim[k] - 1 : c);
}

static void grid_build(grid *g, const wl_photon *t, uint32_t n, double cs) {
  double hi[3];
  for (int k = 0; k < 3; ++k) g->lo[k] = n ? t[0].pos.s[k] : 0.0, hi[k] = g->lo[k];
  for (uint32_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      g->lo[k] = fmin(g->lo[k], t[i].pos.s[k]);
      hi[k] = fmax(hi[k], t[i].pos.s[k]);
    }
  g->cs = cs;
  size_t cells = 1;
  for (int k = 0; k < 3; ++k) {
    g->dim[k] = (int)fmin(256.0, floor((hi[k] - g->lo[k]) / cs) + 1.0);
    cells *= (size_t)g->dim[k];
  }
  g->start = calloc(cells + 1, sizeof *g->start);
  g->items = malloc((n ? n : 1) * sizeof *g->items);
  uint32_t *cell = malloc((n ? n : 1) * sizeof *cell);
  assert_true(g->start && g->items && cell);
  for (uint32_t i = 0; i < n; ++i) {
    int c[3];
    for (int k = 0; k < 3; ++k) c[k] = grid_coord(g, k, t[i].pos.s[k]);
    cell[i] = (uint32_t)(((size_t)c[2] * g->dim[1] + c[1]) * g->dim[0] + c[0]);
    g->start[cell[i] + 1]++;
  }
  for (size_t c = 0; c < cells; ++c) g->start[c + 1] += g->start[c];
  uint32_t *fill = malloc((cells + 1) * sizeof *fill);
  assert_non_null(fill);
  memcpy(fill, g->start, (cells + 1) * sizeof *fill);
  for (uint32_t i = 0; i < n; ++i) g->items[fill[cell[i]]++] = i;
  free(fill);
  free(cell);
}

static void grid_free(grid *g) {
  free(g->start);
  free(g->items);
}

typedef struct {
  double x[3], nrm[3], flat;
  uint32_t mask;
  int use_nrm;
} ref_query;

static void ref_setup(ref_query *r, const query_set *qs, uint32_t i) {
  for (int k = 0; k < 3; ++k) r->x[k] = qs->q[i].s[k], r->nrm[k] = qs->qn[i].s[k];
  r->flat = qs->qn[i].s[3];
  r->mask = qs->mask[i] & ~WL_PH_AXIS_MASK;
  r->use_nrm = r->nrm[0] != 0.0 || r->nrm[1] != 0.0 || r->nrm[2] != 0.0;
}

/* The metric in double, or -1 when photon i fails the filters (the tree's own copy t). */
static double ref_d2(const ref_query *r, const photon_set *s, const wl_photon *t, uint32_t i) {
  (void)s;
  if (!(ph_bits(&t[i]) & r->mask)) return -1.0;
  double d[3], dd = 0.0, dn = 0.0;
  for (int k = 0; k < 3; ++k) {
    d[k] = (double)t[i].pos.s[k] - r->x[k];
    dd += d[k] * d[k];
    dn += d[k] * r->nrm[k];
  }
  return dd + r->flat * dn * dn;
}

/* The photon's side test, from its unquantized direction (dirs follow the tree order). */
static int ref_side(const ref_query *r, const double (*dirs)[3], uint32_t i) {
  if (!r->use_nrm) return 1;
  const double *d = dirs[i];
  return d[0] * r->nrm[0] + d[1] * r->nrm[1] + d[2] * r->nrm[2] < 0.0;
}

/* Bounded max-heap of the k smallest (d2) on the host, then sorted ascending. */
typedef struct {
  double *v;
  int k, m;
} dheap;

static void dheap_push(dheap *h, double x) {
  if (h->m < h->k) {
    int c = h->m++;
    while (c > 0 && h->v[(c - 1) / 2] < x) h->v[c] = h->v[(c - 1) / 2], c = (c - 1) / 2;
    h->v[c] = x;
  } else if (h->k > 0 && x < h->v[0]) {
    int c = 0;
    for (;;) {
      int l = 2 * c + 1, b;
      if (l >= h->k) break;
      b = (l + 1 < h->k && h->v[l + 1] > h->v[l]) ? l + 1 : l;
      if (h->v[b] <= x) break;
      h->v[c] = h->v[b];
      c = b;
    }
    h->v[c] = x;
  }
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Reference answer of one k-NN query: the k smallest accepted d2 (sorted, in best[]), and the
 * counts of accepted photons with d2 <= max_r2 -/+ tol (capped at k). */
typedef struct {
  double best[KMAX];
  int m, cnt_lo, cnt_hi;
} ref_knn_ans;

/* Visits the photons within Euclidean distance R of x (all of them when g is NULL). */
typedef struct {
  const ref_query *r;
  const photon_set *s;
  const wl_photon *t;
  const double (*dirs)[3];
  double lim_lo, lim_hi; /* max_r2 -/+ tol */
  dheap h;
  long cnt_lo, cnt_hi;
  double p_lo[3], p_band[3]; /* radius sums: power <= lim_lo, power in (lim_lo, lim_hi] */
} ref_scan;

static void scan_one(ref_scan *sc, uint32_t i) {
  double e = ref_d2(sc->r, sc->s, sc->t, i);
  if (e < 0.0 || e > sc->lim_hi || !ref_side(sc->r, sc->dirs, i)) return;
  dheap_push(&sc->h, e);
  sc->cnt_hi++;
  double *acc = sc->p_band;
  if (e <= sc->lim_lo) sc->cnt_lo++, acc = sc->p_lo;
  for (int k = 0; k < 3; ++k) acc[k] += sc->t[i].power.s[k];
}

/* Scans the cells of g overlapping the ball of radius R (all photons when g is NULL);
 * returns whether that covered every photon. */
static int scan_ball(ref_scan *sc, const grid *g, uint32_t n, double R) {
  if (!g) {
    for (uint32_t i = 0; i < n; ++i) scan_one(sc, i);
    return 1;
  }
  int c0[3], c1[3], all = 1;
  for (int k = 0; k < 3; ++k) {
    c0[k] = grid_coord(g, k, sc->r->x[k] - R);
    c1[k] = grid_coord(g, k, sc->r->x[k] + R);
    all &= c0[k] == 0 && c1[k] == g->dim[k] - 1;
  }
  for (int z = c0[2]; z <= c1[2]; ++z)
    for (int y = c0[1]; y <= c1[1]; ++y)
      for (int x = c0[0]; x <= c1[0]; ++x) {
        size_t c = ((size_t)z * g->dim[1] + y) * g->dim[0] + x;
        for (uint32_t j = g->start[c]; j < g->start[c + 1]; ++j) scan_one(sc, g->items[j]);
      }
  return all;
}

static void scan_reset(ref_scan *sc, double *heap, int k) {
  sc->h.v = heap;
  sc->h.k = k;
  sc->h.m = 0;
  sc->cnt_lo = sc->cnt_hi = 0;
  for (int j = 0; j < 3; ++j) sc->p_lo[j] = sc->p_band[j] = 0.0;
}

static void ref_knn(const grid *g, const photon_set *s, const wl_photon *t,
                    const double (*dirs)[3], const ref_query *r, double max_r2, int k,
                    ref_knn_ans *ans) {
  ref_scan sc = {.r = r, .s = s, .t = t, .dirs = dirs};
  double tol = isinf(max_r2) ? 0.0 : KD_TOL(max_r2, r->flat);
  sc.lim_lo = max_r2 - tol;
  sc.lim_hi = max_r2 + tol;
  double R = g ? g->cs : INFINITY;
  for (;;) {
    scan_reset(&sc, ans->best, k);
    int all = scan_ball(&sc, g, s->n, R);
    /* complete when the ball covered everything, reached max_r2, or holds the k nearest */
    if (all || R * R >= sc.lim_hi || (sc.h.m == k && sc.h.v[0] <= R * R)) break;
    R *= 2.0;
  }
  ans->m = sc.h.m;
  qsort(ans->best, (size_t)ans->m, sizeof *ans->best, cmp_double);
  ans->cnt_lo = (int)(sc.cnt_lo < k ? sc.cnt_lo : k);
  ans->cnt_hi = (int)(sc.cnt_hi < k ? sc.cnt_hi : k);
}

/* Checks the device's answer to query qi against ans; fails the test with the details. */
static void check_knn(const photon_set *s, const wl_photon *t, const double (*dirs)[3],
                      const query_set *qs, uint32_t qi, int k, const knn_out *o,
                      const ref_knn_ans *ans, const char *what) {
  ref_query r;
  ref_setup(&r, qs, qi);
  double max_r2 = qs->q[qi].s[3];
  int m = o->m[qi];
  int kc = k > KMAX ? KMAX : k;
  const cl_uint *idx = o->idx + (size_t)qi * KMAX;
  const float *d2 = o->d2 + (size_t)qi * KMAX;
  double e[KMAX];
  if (m < ans->cnt_lo || m > ans->cnt_hi || m > kc)
    fail_msg("%s: query %u (x %g %g %g, k %d, max_r2 %g, flat %g, mask %#x): m %d, reference "
             "%d..%d",
             what, qi, r.x[0], r.x[1], r.x[2], k, max_r2, r.flat, r.mask, m, ans->cnt_lo,
             ans->cnt_hi);
  for (int j = 0; j < m; ++j) {
    if (idx[j] >= s->n) fail_msg("%s: query %u: index %u >= n %u", what, qi, idx[j], s->n);
    for (int l = 0; l < j; ++l)
      if (idx[l] == idx[j]) fail_msg("%s: query %u: index %u twice", what, qi, idx[j]);
    e[j] = ref_d2(&r, s, t, idx[j]);
    if (e[j] < 0.0 || !ref_side(&r, dirs, idx[j]))
      fail_msg("%s: query %u: photon %u fails the filters", what, qi, idx[j]);
    if (fabs(e[j] - d2[j]) > KD_TOL(e[j], r.flat))
      fail_msg("%s: query %u: photon %u: d2 %.9g reported, %.9g", what, qi, idx[j], (double)d2[j],
               e[j]);
  }
  for (int j = 1; j < m; ++j) /* a max-heap: idx[0] the farthest */
    if (d2[j] > d2[0]) fail_msg("%s: query %u: d2[%d] %g > d2[0] %g", what, qi, j, d2[j], d2[0]);
  qsort(e, (size_t)m, sizeof *e, cmp_double);
  for (int j = 0; j < m; ++j)
    if (fabs(e[j] - ans->best[j]) > KD_TOL(ans->best[j], r.flat))
      fail_msg("%s: query %u (x %g %g %g, k %d, max_r2 %g, flat %g, mask %#x): neighbour %d "
               "at d2 %.9g, reference %.9g",
               what, qi, r.x[0], r.x[1], r.x[2], k, max_r2, r.flat, r.mask, j, e[j],
               ans->best[j]);
  double want_r2 = m == kc && m > 0 ? (double)d2[0] : max_r2;
  if (m == kc && m > 0 ? o->r2[qi] != d2[0] : o->r2[qi] != (float)max_r2)
    fail_msg("%s: query %u: r2 %g, want %g (m %d of k %d)", what, qi, (double)o->r2[qi], want_r2,
             m, kc);
}

/* Radius query qi: count and power against the reference (band photons may go either way). */
static void check_radius(const grid *g, const photon_set *s, const wl_photon *t,
                         const double (*dirs)[3], const query_set *qs, uint32_t qi,
                         const cl_uint *cnt, const cl_float4 *pw, const char *what) {
  ref_query r;
  ref_setup(&r, qs, qi);
  double r2 = qs->q[qi].s[3], heap[1];
  ref_scan sc = {.r = &r, .s = s, .t = t, .dirs = dirs};
  sc.lim_lo = r2 - KD_TOL(r2, r.flat);
  sc.lim_hi = r2 + KD_TOL(r2, r.flat);
  scan_reset(&sc, heap, 0);
  scan_ball(&sc, g, s->n, sqrt(sc.lim_hi));
  if (cnt[qi] < sc.cnt_lo || cnt[qi] > sc.cnt_hi)
    fail_msg("%s: query %u (x %g %g %g, r2 %g, flat %g, mask %#x): count %u, reference %ld..%ld",
             what, qi, r.x[0], r.x[1], r.x[2], r2, r.flat, r.mask, cnt[qi], sc.cnt_lo, sc.cnt_hi);
  for (int k = 0; k < 3; ++k) {
    double lo = sc.p_lo[k], hi = lo + sc.p_band[k], eps = POWER_REL_TOL * hi + 1e-6;
    if (pw[qi].s[k] < lo - eps || pw[qi].s[k] > hi + eps)
      fail_msg("%s: query %u: power[%d] %.9g, reference %.9g..%.9g", what, qi, k,
               (double)pw[qi].s[k], lo, hi);
  }
}

/* Directions in tree order: dirs[i] of tree photon i, matched through the packed direction
 * and position (the build only permutes, check_tree verified the multiset). */
typedef struct {
  wl_photon p;
  uint32_t i;
} keyed;

static int cmp_keyed(const void *a, const void *b) {
  const keyed *x = a, *y = b;
  wl_photon px = x->p, py = y->p;
  px.pos.s[3] = wl_test_u2f(ph_bits(&px) & ~WL_PH_AXIS_MASK);
  py.pos.s[3] = wl_test_u2f(ph_bits(&py) & ~WL_PH_AXIS_MASK);
  return memcmp(&px, &py, sizeof px);
}

static double (*tree_dirs(const photon_set *s, const wl_photon *t))[3] {
  uint32_t n = s->n;
  keyed *a = malloc((n ? n : 1) * sizeof *a), *b = malloc((n ? n : 1) * sizeof *b);
  double(*d)[3] = malloc((n ? n : 1) * sizeof *d);
  assert_true(a && b && d);
  for (uint32_t i = 0; i < n; ++i) a[i].p = s->ph[i], a[i].i = i, b[i].p = t[i], b[i].i = i;
  qsort(a, n, sizeof *a, cmp_keyed);
  qsort(b, n, sizeof *b, cmp_keyed);
  for (uint32_t i = 0; i < n; ++i) memcpy(d[b[i].i], s->dir[a[i].i], sizeof d[0]);
  free(a);
  free(b);
  return d;
}

/* ---- query generation ---- */

typedef struct {
  uint64_t key;
  uint32_t i;
} morton;

static int cmp_morton(const void *a, const void *b) {
  uint64_t x = ((const morton *)a)->key, y = ((const morton *)b)->key;
  return (x > y) - (x < y);
}

/* Reorders the queries along a Morton curve (10 bits an axis over [-2.5, 2.5]^3), as a
 * renderer's tiles keep neighbouring gather points together; both sides get the same order. */
static void qs_sort_spatially(query_set *qs) {
  uint32_t nq = qs->nq;
  morton *mk = malloc(nq * sizeof *mk);
  query_set t;
  qs_alloc(&t, nq);
  assert_non_null(mk);
  for (uint32_t i = 0; i < nq; ++i) {
    uint64_t key = 0;
    uint32_t c[3];
    for (int k = 0; k < 3; ++k) {
      double v = (qs->q[i].s[k] + 2.5) / 5.0 * 1023.0;
      c[k] = v <= 0.0 ? 0u : (v >= 1023.0 ? 1023u : (uint32_t)v);
    }
    for (int b = 9; b >= 0; --b)
      for (int k = 0; k < 3; ++k) key = (key << 1) | ((c[k] >> b) & 1u);
    mk[i].key = key;
    mk[i].i = i;
  }
  qsort(mk, nq, sizeof *mk, cmp_morton);
  for (uint32_t i = 0; i < nq; ++i) {
    t.q[i] = qs->q[mk[i].i];
    t.qn[i] = qs->qn[mk[i].i];
    t.mask[i] = qs->mask[mk[i].i];
  }
  qs_free(qs);
  *qs = t;
  free(mk);
}

/* Pool queries: on the floor, on walls, in the volume; matching, zero or oblique normals;
 * flat 0, 5 or 50; max_r2 / r2 from radii; masks of one, two or all flags. */
static void make_pool_queries(query_set *qs, uint32_t nq, uint64_t seed, const double *radii,
                              int nradii) {
  qs_alloc(qs, nq);
  uint64_t rng = seed;
  static const uint32_t masks[6] = {WL_PHF_ANY, WL_PHF_ANY, WL_PHF_DIRECT, WL_PHF_CAUSTIC,
                                    WL_PHF_CAUSTIC | WL_PHF_INDIRECT, 1u << 13};
  for (uint32_t i = 0; i < nq; ++i) {
    double u = wl_test_rand(&rng), p[3], n[3] = {0, 0, 0};
    double a = 4.2 * wl_test_rand(&rng) - 2.1, b = 4.2 * wl_test_rand(&rng) - 2.1;
    double h = 2.0 * wl_test_rand(&rng);
    if (u < 0.7) {
      p[0] = a, p[1] = wl_test_rand(&rng) < 0.5 ? 0.0 : 0.01 * wl_test_rand(&rng), p[2] = b;
      n[1] = 1;
    } else if (u < 0.9) {
      int w = (int)(wl_test_rand(&rng) * 4.0);
      double side = (w & 1) ? 2.0 : -2.0;
      if (w < 2) p[0] = side, p[1] = h, p[2] = a, n[0] = -side / 2.0;
      else p[0] = a, p[1] = h, p[2] = side, n[2] = -side / 2.0;
    } else {
      p[0] = a, p[1] = h, p[2] = b;
      int j = (int)(wl_test_rand(&rng) * 8.0);
      for (int k = 0; k < 3; ++k) n[k] = NRM[j][k];
    }
    double v = wl_test_rand(&rng);
    if (v < 0.2) n[0] = n[1] = n[2] = 0.0;
    else if (v < 0.3) {
      int j = 6 + (int)(wl_test_rand(&rng) * 2.0);
      for (int k = 0; k < 3; ++k) n[k] = NRM[j][k];
    }
    double f = wl_test_rand(&rng);
    double flat = f < 0.5 ? 0.0 : (f < 0.8 ? 5.0 : 50.0);
    double rad = radii[(int)(wl_test_rand(&rng) * nradii)];
    for (int k = 0; k < 3; ++k) qs->q[i].s[k] = (float)p[k], qs->qn[i].s[k] = (float)n[k];
    qs->q[i].s[3] = isinf(rad) ? INFINITY : (float)(rad * rad);
    qs->qn[i].s[3] = (float)flat;
    qs->mask[i] = masks[(int)(wl_test_rand(&rng) * 6.0)];
  }
  qs_sort_spatially(qs);
}

/* ---- tests ---- */

/* Shared state of the pool tests: photons, tree, reference grid; built by the first pool
 * test that runs, freed by the group teardown. */
typedef struct {
  kd_dev d;
  photon_set s;
  wl_photon *t;
  double (*dirs)[3];
  grid g;
  cl_mem buf;
  int ready;
} pool_fixture;

static pool_fixture pool;

static pool_fixture *pool_get(void **state) {
  if (!pool.ready) {
    dev_open(state, &pool.d);
    make_pool(&pool.s, POOL_N, 0x6b64747265650001ull);
    pool.buf = dev_build(&pool.d, &pool.s, &pool.t);
    pool.dirs = tree_dirs(&pool.s, pool.t);
    grid_build(&pool.g, pool.t, pool.s.n, 0.03);
    pool.ready = 1;
  }
  return &pool;
}

static int group_teardown(void **state) {
  if (pool.ready) {
    wl_cl_release(pool.d.cl, &pool.buf, 0);
    dev_close(&pool.d);
    grid_free(&pool.g);
    free(pool.t);
    free(pool.dirs);
    set_free(&pool.s);
    memset(&pool, 0, sizeof pool);
  }
  return wl_test_cl_teardown(state);
}

static void test_kdtree_heap_invariants_pool(void **state) {
  /* 10^6 pool photons: every node ordered against every ancestor on its axis, leaves = 3,
   * the photons only permuted (flags, power, direction bit-exact) */
  pool_fixture *f = pool_get(state);
  check_tree(&f->s, f->t);
}

static void test_kdtree_knn_matches_brute_force_pool(void **state) {
  /* 10^5 queries (k 50 and 64) on 10^6 pool photons == the CPU reference (sorted distances,
   * counts, r2); the first FULL_Q also == a scan of all photons */
  static const double radii[4] = {INFINITY, 0.1, 0.03, 0.01};
  pool_fixture *pf = pool_get(state);
  kd_dev d = pf->d;
  pool_fixture f = *pf;
  query_set qs;
  make_pool_queries(&qs, POOL_Q, 0x6b6e6e0000000001ull, radii, 4);
  const int ks[2] = {50, KMAX};
  for (int kk = 0; kk < 2; ++kk) {
    knn_out o;
    int k = ks[kk];
    uint32_t nq = kk == 0 ? POOL_Q : POOL_Q / 10; /* k = 64 on a tenth */
    query_set sub = qs;
    sub.nq = nq;
    dev_knn(&d, f.buf, f.s.n, &sub, k, &o);
    for (uint32_t i = 0; i < nq; ++i) {
      ref_query r;
      ref_knn_ans ans;
      ref_setup(&r, &qs, i);
      ref_knn(&f.g, &f.s, f.t, (const double(*)[3])f.dirs, &r, qs.q[i].s[3], k, &ans);
      check_knn(&f.s, f.t, (const double(*)[3])f.dirs, &qs, i, k, &o, &ans, "pool grid");
      if (i < FULL_Q) {
        ref_knn_ans all;
        ref_knn(NULL, &f.s, f.t, (const double(*)[3])f.dirs, &r, qs.q[i].s[3], k, &all);
        assert_int_equal(all.m, ans.m); /* the grid reference itself */
        for (int j = 0; j < all.m; ++j) assert_true(all.best[j] == ans.best[j]);
        check_knn(&f.s, f.t, (const double(*)[3])f.dirs, &qs, i, k, &o, &all, "pool all");
      }
    }
    knn_free(&o);
  }
  qs_free(&qs);
}

static void test_kdtree_knn_hint_matches_brute_force_pool(void **state) {
  /* kd_knn_hint as pm_precompute runs it (the last answer's r2 times a scale as the next
   * query's guess, 16 queries a work-item) == the CPU reference for 2 x 2.10^4 queries on 10^6
   * pool photons. The queries' radii, masks and places change from one to the next, so
   * guesses come out both wide enough and too narrow: scale 2 and 0.25 must each take both
   * paths (a retry, and an answer within the guess), or the test would not test the hint. */
  static const double radii[4] = {INFINITY, 0.1, 0.03, 0.01};
  static const float scales[2] = {2.0f, 0.25f};
  pool_fixture *pf = pool_get(state);
  pool_fixture f = *pf;
  query_set qs;
  make_pool_queries(&qs, POOL_Q / 5, 0x68696e7400000001ull, radii, 4);
  for (int v = 0; v < 2; ++v) {
    knn_out o;
    cl_int *retried = NULL;
    dev_knn_run(&pf->d, f.buf, f.s.n, &qs, 50, 16, scales[v], &o, &retried);
    uint32_t nretry = 0, nwithin = 0;
    for (uint32_t i = 0; i < qs.nq; ++i) {
      ref_query r;
      ref_knn_ans ans;
      ref_setup(&r, &qs, i);
      ref_knn(&f.g, &f.s, f.t, (const double(*)[3])f.dirs, &r, qs.q[i].s[3], 50, &ans);
      check_knn(&f.s, f.t, (const double(*)[3])f.dirs, &qs, i, 50, &o, &ans, "hinted k-NN");
      /* a query with a guess (not the first of its run, the one before it full) */
      int guessed = i % 16 != 0 && o.m[i - 1] == 50 &&
                    scales[v] * o.r2[i - 1] < qs.q[i].s[3];
      nretry += (uint32_t)retried[i];
      nwithin += (uint32_t)(guessed && !retried[i]);
      if (retried[i] && !guessed) fail_msg("query %u: retried without a guess", i);
    }
    print_message("hint scale %g: %u of %u queries answered within the guess, %u retried\n",
                  (double)scales[v], nwithin, qs.nq, nretry);
    assert_true(nretry > 0 && nwithin > 0);
    knn_free(&o);
    free(retried);
  }
  qs_free(&qs);
}

/* The outputs of t_kd_knn_batch (kd_batch_knn as knn_out, and kd_batch_power's). */
typedef struct {
  knn_out o;
  cl_int *how;     /* 0: from the list, 1: searched the tree, 2: the run's list overflowed */
  cl_float4 *pw;   /* kd_batch_power: the weighted power sum, w: its count's bits */
  float *pr2;      /* its r2 */
} batch_out;

static void batch_free(batch_out *b) {
  knn_free(&b->o);
  free(b->how);
  free(b->pw);
  free(b->pr2);
}

/* t_kd_knn_batch over qs: runs of `run` queries, each with one list within sqrt(R2) of its
 * box; cone_k for kd_batch_power. */
static void dev_knn_batch(kd_dev *d, cl_mem ph, uint32_t n, const query_set *qs, int k,
                          cl_uint run, float R2, float cone_k, batch_out *out) {
  size_t nq = qs->nq;
  cl_kernel kh = NULL;
  assert_int_equal(wl_cl_kernel(d->cl, d->prog, "t_kd_knn_batch", &kh), CL_SUCCESS);
  cl_mem bq = dev_buffer(d, nq * sizeof *qs->q, qs->q);
  cl_mem bn = dev_buffer(d, nq * sizeof *qs->qn, qs->qn);
  cl_mem bm = dev_buffer(d, nq * sizeof *qs->mask, qs->mask);
  cl_mem bi = dev_buffer(d, nq * KMAX * sizeof(cl_uint), NULL);
  cl_mem bd = dev_buffer(d, nq * KMAX * sizeof(float), NULL);
  cl_mem bc = dev_buffer(d, nq * sizeof(cl_int), NULL);
  cl_mem br = dev_buffer(d, nq * sizeof(float), NULL);
  cl_mem bh = dev_buffer(d, nq * sizeof(cl_int), NULL);
  cl_mem bp = dev_buffer(d, nq * sizeof(cl_float4), NULL);
  cl_mem bpr = dev_buffer(d, nq * sizeof(float), NULL);
  cl_uint nn = n, nqq = qs->nq;
  cl_int kk = k;
  assert_int_equal(wl_cl_args(kh, 17, WL_ARG(ph), WL_ARG(nn), WL_ARG(bq), WL_ARG(bn), WL_ARG(bm),
                              WL_ARG(nqq), WL_ARG(kk), WL_ARG(run), WL_ARG(R2), WL_ARG(cone_k),
                              WL_ARG(bi), WL_ARG(bd), WL_ARG(bc), WL_ARG(br), WL_ARG(bh),
                              WL_ARG(bp), WL_ARG(bpr)),
                   CL_SUCCESS);
  /* one work-item a work-group: the list is 22 KiB of private memory */
  assert_int_equal(wl_cl_run1d(d->cl, kh, (nq + run - 1) / run, 1), CL_SUCCESS);
  knn_read(d, nq, bi, bd, bc, br, &out->o);
  out->how = malloc(nq * sizeof *out->how);
  out->pw = malloc(nq * sizeof *out->pw);
  out->pr2 = malloc(nq * sizeof *out->pr2);
  assert_true(out->how && out->pw && out->pr2);
  dev_read(d, bh, nq * sizeof *out->how, out->how);
  dev_read(d, bp, nq * sizeof *out->pw, out->pw);
  dev_read(d, bpr, nq * sizeof *out->pr2, out->pr2);
  clReleaseKernel(kh);
  cl_mem *bs[10] = {&bq, &bn, &bm, &bi, &bd, &bc, &br, &bh, &bp, &bpr};
  for (int i = 0; i < 10; ++i) wl_cl_release(d->cl, bs[i], 0);
}

/* Query i of a t_kd_knn_batch run: kd_batch_power's count and r2 == kd_batch_knn's, its sum
 * == the cone-weighted power over kd_batch_knn's photons (t: the tree). */
static void check_batch_power(const wl_photon *t, const batch_out *b, uint32_t i, float cone_k,
                              const char *what) {
  if (b->how[i] < 0 || b->how[i] > 2) fail_msg("%s: query %u: how %d", what, i, b->how[i]);
  int m = b->o.m[i], pm = (int)wl_test_f2u(b->pw[i].s[3]);
  if (pm != m || b->pr2[i] != b->o.r2[i])
    fail_msg("%s: query %u: kd_batch_power count %d r2 %g, kd_batch_knn %d, %g", what, i, pm,
             (double)b->pr2[i], m, (double)b->o.r2[i]);
  double rr = sqrt((double)b->o.r2[i]), want[3] = {0, 0, 0}, mag = 0;
  for (int j = 0; j < m; ++j) {
    const wl_photon *p = &t[b->o.idx[(size_t)i * KMAX + (size_t)j]];
    double d = sqrt((double)b->o.d2[(size_t)i * KMAX + (size_t)j]);
    double w = cone_k <= 0.0f ? 1.0 /* box */
               : rr > 0.0 ? 1.0 - d / (cone_k * rr) : 0.0; /* r = 0: the kernel's NaN -> 0 */
    w = w > 0.0 ? w : 0.0;
    for (int c = 0; c < 3; ++c) want[c] += w * p->power.s[c], mag += fabs(p->power.s[c]);
  }
  for (int c = 0; c < 3; ++c) /* float sums of <= 64 terms, weights from float d2 */
    if (fabs(b->pw[i].s[c] - want[c]) > POWER_REL_TOL * mag + 1e-12)
      fail_msg("%s: query %u: kd_batch_power[%d] %.9g, want %.9g", what, i, c,
               (double)b->pw[i].s[c], want[c]);
}

static void test_kdtree_knn_batch_matches_brute_force_pool(void **state) {
  /* The batched k-NN of pm_precompute (one list of candidates for a few queries close
   * together, each query's k nearest from it or else from the tree) == the CPU reference for
   * 2 x 2.10^4 queries on 10^6 pool photons, in runs of 4 Morton-ordered queries. The lists
   * reach 3 cm and 1.2 cm beyond their runs' boxes: runs whose list overflows, queries whose
   * k nearest are not all in the list, and queries answered from it must each occur, or the
   * test would not test all three paths. kd_batch_power's count and r2 equal kd_batch_knn's,
   * and its sum equals the weighted power over kd_batch_knn's photons, computed here (the
   * cone filter with the first reach, the box with the second). */
  static const double radii[4] = {INFINITY, 0.1, 0.03, 0.01};
  static const float reach[2] = {0.03f, 0.012f}, cones[2] = {1.1f, 0.0f}; /* cone, box */
  pool_fixture *pf = pool_get(state);
  pool_fixture f = *pf;
  query_set qs;
  make_pool_queries(&qs, POOL_Q / 5, 0x6261746368000001ull, radii, 4);
  uint32_t how_n[3] = {0, 0, 0};
  for (int v = 0; v < 2; ++v) {
    batch_out b;
    dev_knn_batch(&pf->d, f.buf, f.s.n, &qs, 50, 4, reach[v] * reach[v], cones[v], &b);
    for (uint32_t i = 0; i < qs.nq; ++i) {
      ref_query r;
      ref_knn_ans ans;
      ref_setup(&r, &qs, i);
      ref_knn(&f.g, &f.s, f.t, (const double(*)[3])f.dirs, &r, qs.q[i].s[3], 50, &ans);
      check_knn(&f.s, f.t, (const double(*)[3])f.dirs, &qs, i, 50, &b.o, &ans, "batched k-NN");
      check_batch_power(f.t, &b, i, cones[v], "pool");
      ++how_n[b.how[i]];
    }
    batch_free(&b);
  }
  print_message("batched k-NN: %u answered from the list, %u searched the tree, %u in "
                "overflowed runs\n",
                how_n[0], how_n[1], how_n[2]);
  assert_true(how_n[0] > 0 && how_n[1] > 0 && how_n[2] > 0);
  qs_free(&qs);
}

static void test_kdtree_radius_matches_brute_force_pool(void **state) {
  /* 10^5 radius queries (r 1, 2, 4 cm) on 10^6 pool photons: count and power sum == the
   * CPU reference; the first FULL_Q also == a scan of all photons */
  static const double radii[3] = {0.01, 0.02, 0.04};
  pool_fixture *pf = pool_get(state);
  kd_dev d = pf->d;
  pool_fixture f = *pf;
  query_set qs;
  make_pool_queries(&qs, POOL_Q, 0x7261640000000001ull, radii, 3);
  cl_uint *cnt = malloc(POOL_Q * sizeof *cnt);
  cl_float4 *pw = malloc(POOL_Q * sizeof *pw);
  assert_true(cnt && pw);
  dev_radius(&d, f.buf, f.s.n, &qs, cnt, pw);
  long total = 0;
  for (uint32_t i = 0; i < POOL_Q; ++i) {
    check_radius(&f.g, &f.s, f.t, (const double(*)[3])f.dirs, &qs, i, cnt, pw, "pool grid");
    if (i < FULL_Q)
      check_radius(NULL, &f.s, f.t, (const double(*)[3])f.dirs, &qs, i, cnt, pw, "pool all");
    total += cnt[i];
  }
  assert_true(total > 10 * (long)POOL_Q); /* the queries do find photons */
  free(cnt);
  free(pw);
  qs_free(&qs);
}

/* Degenerate photon sets (table-driven). */
typedef enum { SET_DUP, SET_PLANE, SET_LINE_X, SET_LINE_DIAG, SET_POINT, SET_RANDOM } set_kind;
typedef struct {
  const char *name;
  set_kind kind;
  uint32_t n;
} set_case;

static void make_case(photon_set *s, const set_case *c, uint64_t seed) {
  set_alloc(s, c->n);
  uint64_t rng = seed;
  for (uint32_t i = 0; i < c->n; ++i) {
    double u = wl_test_rand(&rng), v = wl_test_rand(&rng), w = wl_test_rand(&rng), p[3];
    switch (c->kind) {
    case SET_DUP: /* half at one point, a quarter at another, the rest uniform */
      if (u < 0.5) p[0] = 0.25, p[1] = 0.5, p[2] = -0.125;
      else if (u < 0.75) p[0] = -1, p[1] = 0, p[2] = 1;
      else p[0] = 2 * v - 1, p[1] = w, p[2] = 2 * wl_test_rand(&rng) - 1;
      break;
    case SET_PLANE: p[0] = 4 * u - 2, p[1] = 0.0, p[2] = 4 * v - 2; break;
    case SET_LINE_X: p[0] = 4 * u - 2, p[1] = 0.5, p[2] = -0.25; break;
    case SET_LINE_DIAG: p[0] = u, p[1] = 2 * u, p[2] = -u; break;
    case SET_POINT: p[0] = 1, p[1] = 1, p[2] = 1; break;
    default: p[0] = 2 * u - 1, p[1] = 2 * v - 1, p[2] = 2 * w - 1; break;
    }
    set_photon(s, i, p, -1, &rng);
  }
}

/* Queries near the set: at photons, between them, off the set, with all filter kinds. */
static void make_case_queries(query_set *qs, const photon_set *s, uint32_t nq, uint64_t seed) {
  qs_alloc(qs, nq);
  uint64_t rng = seed;
  static const double r2s[5] = {INFINITY, 1.0, 0.01, 1e-4, 0.0};
  static const uint32_t masks[4] = {WL_PHF_ANY, WL_PHF_DIRECT, WL_PHF_CAUSTIC | WL_PHF_INDIRECT,
                                    WL_PHF_ANY | 3u};
  for (uint32_t i = 0; i < nq; ++i) {
    double p[3];
    double u = wl_test_rand(&rng);
    if (s->n && u < 0.5) {
      uint32_t j = (uint32_t)(wl_test_rand(&rng) * s->n);
      for (int k = 0; k < 3; ++k)
        p[k] = s->ph[j].pos.s[k] + (u < 0.25 ? 0.0 : 0.05 * (wl_test_rand(&rng) - 0.5));
    } else {
      for (int k = 0; k < 3; ++k) p[k] = 4.0 * wl_test_rand(&rng) - 2.0;
    }
    int j = (int)(wl_test_rand(&rng) * 10.0);
    for (int k = 0; k < 3; ++k) {
      qs->q[i].s[k] = (float)p[k];
      qs->qn[i].s[k] = j < 8 ? (float)NRM[j][k] : 0.0f;
    }
    qs->q[i].s[3] = (float)r2s[(int)(wl_test_rand(&rng) * 5.0)];
    qs->qn[i].s[3] = wl_test_rand(&rng) < 0.5 ? 0.0f : 20.0f;
    qs->mask[i] = masks[(int)(wl_test_rand(&rng) * 4.0)];
  }
}

static void run_case(kd_dev *d, const set_case *c, uint64_t seed, uint32_t nq) {
  photon_set s;
  wl_photon *t;
  make_case(&s, c, seed);
  cl_mem b = dev_build(d, &s, &t);
  check_tree(&s, t);
  double(*dirs)[3] = tree_dirs(&s, t);
  query_set qs;
  make_case_queries(&qs, &s, nq, seed ^ 0x5555);
  const int ks[4] = {1, 7, 50, 1000}; /* 1000 > KD_MAX_K: clamped */
  char what[96];
  for (int kk = 0; kk < 4; ++kk) {
    knn_out o;
    dev_knn(d, b, s.n, &qs, ks[kk], &o);
    snprintf(what, sizeof what, "%s n=%u k=%d", c->name, c->n, ks[kk]);
    for (uint32_t i = 0; i < nq; ++i) {
      ref_query r;
      ref_knn_ans ans;
      ref_setup(&r, &qs, i);
      int k = ks[kk] > KMAX ? KMAX : ks[kk];
      ref_knn(NULL, &s, t, (const double(*)[3])dirs, &r, qs.q[i].s[3], k, &ans);
      check_knn(&s, t, (const double(*)[3])dirs, &qs, i, ks[kk], &o, &ans, what);
    }
    knn_free(&o);
  }
  /* the batched k-NN, runs of 4: lists of the whole set (overflowing above 512 photons) and
   * within 5 cm */
  const float reach2[2] = {INFINITY, 0.0025f};
  for (int v = 0; v < 2; ++v)
    for (int kk = 1; kk < 4; kk += 2) { /* k 7 and the clamped 1000 */
      batch_out bo;
      dev_knn_batch(d, b, s.n, &qs, ks[kk], 4, reach2[v], 1.1f, &bo);
      snprintf(what, sizeof what, "%s n=%u k=%d batched, reach^2 %g", c->name, c->n, ks[kk],
               (double)reach2[v]);
      for (uint32_t i = 0; i < nq; ++i) {
        ref_query r;
        ref_knn_ans ans;
        ref_setup(&r, &qs, i);
        int k = ks[kk] > KMAX ? KMAX : ks[kk];
        ref_knn(NULL, &s, t, (const double(*)[3])dirs, &r, qs.q[i].s[3], k, &ans);
        check_knn(&s, t, (const double(*)[3])dirs, &qs, i, ks[kk], &bo.o, &ans, what);
        check_batch_power(t, &bo, i, 1.1f, what);
      }
      batch_free(&bo);
    }
  cl_uint *cnt = malloc(nq * sizeof *cnt);
  cl_float4 *pw = malloc(nq * sizeof *pw);
  assert_true(cnt && pw);
  dev_radius(d, b, s.n, &qs, cnt, pw);
  snprintf(what, sizeof what, "%s n=%u radius", c->name, c->n);
  for (uint32_t i = 0; i < nq; ++i)
    check_radius(NULL, &s, t, (const double(*)[3])dirs, &qs, i, cnt, pw, what);
  free(cnt);
  free(pw);
  qs_free(&qs);
  free(dirs);
  free(t);
  wl_cl_release(d->cl, &b, 0);
  set_free(&s);
}

static void test_kdtree_degenerate_sets_match_brute_force(void **state) {
  /* duplicates, one plane, one line (axis and diagonal), one point, tiny n with k > n:
   * invariants hold and k-NN (k 1, 7, 50, clamped 1000; batched: 7 and 1000) and radius == a
   * scan of all photons */
  static const set_case cases[] = {
      {"duplicates", SET_DUP, 10000},   {"plane y=0", SET_PLANE, 10000},
      {"line x", SET_LINE_X, 10000},    {"line diagonal", SET_LINE_DIAG, 10000},
      {"one point", SET_POINT, 5000},   {"random n=2", SET_RANDOM, 2},
      {"random n=3", SET_RANDOM, 3},    {"random n=10", SET_RANDOM, 10},
      {"random n=63", SET_RANDOM, 63},  {"random n=64", SET_RANDOM, 64},
      {"random n=65", SET_RANDOM, 65},  {"random n=1000", SET_RANDOM, 1000},
      {"random n=4097", SET_RANDOM, 4097},
      /* the degenerate sets again at sizes where the Floyd-Rivest steps and 7 host levels
       * with 128 subtrees all take part */
      {"duplicates", SET_DUP, 100000},  {"plane y=0", SET_PLANE, 100000},
      {"line diagonal", SET_LINE_DIAG, 100000}, {"one point", SET_POINT, 70000},
      /* small enough for one batched list of all of them: ties at the k-th distance */
      {"duplicates", SET_DUP, 400},     {"one point", SET_POINT, 300},
  };
  kd_dev d;
  dev_open(state, &d);
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i)
    run_case(&d, &cases[i], 0x6465670000000000ull + i,
             cases[i].n > 65536 ? 200 : (cases[i].n >= 5000 ? 1000 : 400));
  dev_close(&d);
}

static void test_kdtree_empty_and_single(void **state) {
  /* n = 0: build succeeds, queries find nothing (m 0, r2 = max_r2, count 0);
   * n = 1: the photon becomes a leaf (axis bits 3) with its flags kept, and is found */
  kd_dev d;
  dev_open(state, &d);
  photon_set s;
  set_alloc(&s, 1);
  uint64_t rng = 7;
  const double p[3] = {0.5, 0.0, -0.5};
  set_photon(&s, 0, p, -1, &rng);
  query_set qs;
  qs_alloc(&qs, 3);
  for (int i = 0; i < 3; ++i) {
    qs.q[i] = (cl_float4){{0.5f, 0.1f, -0.5f, i == 0 ? INFINITY : (i == 1 ? 1.0f : 1e-3f)}};
    qs.mask[i] = WL_PHF_ANY | (1u << 13);
  }
  for (uint32_t n = 0; n <= 1; ++n) {
    s.n = n;
    wl_photon *t;
    cl_mem b = dev_build(&d, &s, &t);
    if (n == 1) {
      assert_int_equal(ph_bits(&t[0]) & WL_PH_AXIS_MASK, WL_PH_LEAF);
      assert_int_equal(ph_bits(&t[0]) & ~WL_PH_AXIS_MASK, ph_bits(&s.ph[0]) & ~WL_PH_AXIS_MASK);
      check_tree(&s, t);
    }
    knn_out o;
    dev_knn(&d, b, n, &qs, 10, &o);
    cl_uint cnt[3];
    cl_float4 pw[3];
    dev_radius(&d, b, n, &qs, cnt, pw);
    for (int i = 0; i < 3; ++i) {
      int found = n == 1 && i < 2; /* d2 = 0.01 */
      assert_int_equal(o.m[i], found);
      assert_true(o.r2[i] == qs.q[i].s[3]); /* m < k: r2 = max_r2 */
      if (found) {
        assert_int_equal(o.idx[(size_t)i * KMAX], 0);
        assert_float_equal(o.d2[(size_t)i * KMAX], 0.01f, 1e-6f);
        assert_float_equal(pw[i].s[0], s.ph[0].power.s[0], 0.0f);
      }
      assert_int_equal(cnt[i], (cl_uint)found);
    }
    knn_free(&o);
    free(t);
    wl_cl_release(d.cl, &b, 0);
  }
  s.n = 1;
  set_free(&s);
  qs_free(&qs);
  dev_close(&d);
}

static void test_kdtree_rebuild_and_scratch(void **state) {
  /* the same wl_kdtree builds 1000, then 50000 (scratch grows), then 777 photons correctly;
   * wl_kdtree_scratch_bytes grows with n and is at least 32 bytes a photon (the working
   * array of photon records) */
  kd_dev d;
  dev_open(state, &d);
  const uint32_t ns[3] = {1000, 50000, 777};
  for (int i = 0; i < 3; ++i) {
    photon_set s;
    wl_photon *t;
    make_pool(&s, ns[i], 99 + (uint64_t)i);
    cl_mem b = dev_build(&d, &s, &t);
    check_tree(&s, t);
    assert_true(d.kd.capacity >= ns[i]);
    free(t);
    wl_cl_release(d.cl, &b, 0);
    set_free(&s);
  }
  assert_int_equal(wl_kdtree_scratch_bytes(0), 0);
  assert_true(wl_kdtree_scratch_bytes(1000) >= 1000 * 32);
  assert_true(wl_kdtree_scratch_bytes(1000000) >= 1000000 * 32);
  assert_true(wl_kdtree_scratch_bytes(1000000) > wl_kdtree_scratch_bytes(1000));
  dev_close(&d);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_kdtree_empty_and_single),
      cmocka_unit_test(test_kdtree_rebuild_and_scratch),
      cmocka_unit_test(test_kdtree_degenerate_sets_match_brute_force),
      cmocka_unit_test(test_kdtree_heap_invariants_pool),
      cmocka_unit_test(test_kdtree_knn_matches_brute_force_pool),
      cmocka_unit_test(test_kdtree_knn_hint_matches_brute_force_pool),
      cmocka_unit_test(test_kdtree_knn_batch_matches_brute_force_pool),
      cmocka_unit_test(test_kdtree_radius_matches_brute_force_pool),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  return cmocka_run_group_tests_name("kdtree", tests, wl_test_cl_setup, group_teardown);
}
