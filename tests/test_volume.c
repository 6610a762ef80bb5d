/* test_volume.c: the volume radiance estimates (kernels/shared/volume.h through
 * kernels/tests/volume_test.cl) on photon kd-trees built on the device (host/kdtree.c), against
 * references computed in double on the host, independently of volume.h:
 *
 *  - beam (box and biweight kernel) vs an exhaustive scan, 10^4 segments on 2*10^5 photons:
 *    a uniform box plus clusters, exact duplicates, a plane and two lines, 12 % of them with
 *    other flags (WL_PHF_DIRECT) that the mask excludes; segments short and long (> 8 r),
 *    axis-aligned, diagonal, in the plane, along the line, through the duplicates, starting
 *    inside and outside the cloud, t0 > 0, piece boundaries exactly on the plane; g 0, 0.9,
 *    -0.5; sigma_t chromatic with 0 channels. The scan visits the cells of a uniform grid
 *    that a conservative box around the segment touches (itself checked against a scan of
 *    all photons on a subset);
 *  - point estimate vs a brute-force k-NN over all photons (the radius used, the count, the
 *    sum); ray marching vs the same brute force at every step;
 *  - the beam and point comparisons on sets degenerate as a whole: every photon on one plane,
 *    on one line (axis, diagonal), at one point, half at one point; n = 1, 2, 3, 63, 64, 65;
 *  - statistics on a uniform cloud (N photons in volume V, power phi, isotropic, g = 0): the
 *    in-scattered radiance per metre is L_s = N phi / (4 pi V); the beam over disjoint
 *    segments (binomial counts), the k-NN point estimate and the march (Beta-distributed
 *    k-th neighbour volume, E = k/(k-1) L_s) within Z_TOL standard errors, the variances
 *    computed exactly; with all photon directions equal, g = 0.9 and -0.5 scale the estimate
 *    by 4 pi p(theta) exactly (the direction convention);
 *  - piece boundaries count a photon once (photons exactly on a boundary), t1 closed;
 *  - degenerate input: n = 0, r <= 0, t1 <= t0, k = 0, steps = 0, sigma_t = 1e4, r^2 = 0,
 *    segments of 1e6 m and t1 = INF.
 *
 * Borderline photons. In float a photon's distance to the line carries an error of a few ulps
 * of |o| + |t| (volume.h, "Accuracy") and its projection a few ulps of |p - o|; photons within
 * BAND_REL r plus that of the radius or of t0 / t1 may go either way, so the reference keeps
 * two sets, strict (certainly in) and inclusive (possibly in): the device's count must lie in
 * [strict, inclusive] and its sum in [strict sum - tol, inclusive sum + tol]. For k-NN, photons
 * within BAND_REL of the k-th squared distance may be any of them: the sum is bounded by the
 * smallest and the largest choice. tol = sum of per-photon bounds (HG: HG_REL; exp: ulps of
 * sigma_t |t|; biweight: the slope of the kernel times the distance error) + m ulps of the sum
 * for m float additions of positive terms.
 * WL_TEST_FILTER=<cmocka pattern> runs a subset.
 */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kdtree.h"

#define PI 3.14159265358979323846
#define U 5.9604644775390625e-8 /* 2^-24: float unit roundoff */
#define Z_TOL 4.5
#define BAND_REL 1e-5           /* relative band at the radius, the ends, the k-th distance */
#define HG_REL (200.0 * U)      /* float HG incl. the direction decode, |g| <= 0.9 (below) */
#define KMAX 64                 /* KD_MAX_K of volume_test.cl as built here (the default) */
#define WG 64

/* HG_REL: media_hg_eval_dir sees the angle through q = |dir_out - s dir_in|^2; the error of
 * den = (1-a)^2 + a q is at most ~7 a u |v| / den relative, largest at |v| = (1-a)/sqrt(a):
 * 7 u a / (2 (1-a) sqrt(a)) = 30 u at a = 0.9, times 3/2 for den^{3/2}; the float decode of
 * the photon direction (a few ulps) times |d ln p / d theta| <= 14 / rad at g = 0.9 adds
 * ~60 u. 200 u covers both with margin. */

/* ---- small host helpers ---- */



static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void norm3(double a[3]) {
  double l = sqrt(dot3(a, a));
  for (int k = 0; k < 3; ++k) a[k] /= l;
}

static double maxabs3(const double a[3]) { return fmax(fabs(a[0]), fmax(fabs(a[1]), fabs(a[2]))); }


/* photon_unpack_dir of photon.h, in double */
static void unpack_dir(uint32_t b, double d[3]) {
  double px = (double)(b & 0xffffu) / 65535.0 * 2.0 - 1.0;
  double py = (double)(b >> 16) / 65535.0 * 2.0 - 1.0;
  d[0] = px, d[1] = py, d[2] = 1.0 - fabs(px) - fabs(py);
  if (d[2] < 0.0) {
    double qx = 1.0 - fabs(py), qy = 1.0 - fabs(px);
    d[0] = px >= 0.0 ? qx : -qx;
    d[1] = py >= 0.0 ? qy : -qy;
  }
  norm3(d);
}

/* Henyey-Greenstein between unit propagation directions din -> dout: with a = |g|, s = sign g,
 * 1 + g^2 - 2 g cos = (1 - a)^2 + a |dout - s din|^2 (no cancellation at the peak). */
static double hg_dirs(const double din[3], const double dout[3], double g) {
  double a = fabs(g), s = g < 0.0 ? -1.0 : 1.0, q = 0.0;
  for (int k = 0; k < 3; ++k) q += (dout[k] - s * din[k]) * (dout[k] - s * din[k]);
  double den = (1.0 - a) * (1.0 - a) + a * q;
  return (1.0 - a) * (1.0 + a) / (4.0 * PI * den * sqrt(den));
}

/* textbook form, for the exact-scaling test */
static double hg_cos(double c, double g) {
  double den = 1.0 + g * g - 2.0 * g * c;
  return (1.0 - g * g) / (4.0 * PI * den * sqrt(den));
}

static void rand_dir(uint64_t *rng, double d[3]) {
  double z = 2.0 * wl_test_rand(rng) - 1.0, a = 2.0 * PI * wl_test_rand(rng);
  double r = sqrt(fmax(0.0, 1.0 - z * z));
  d[0] = r * cos(a), d[1] = r * sin(a), d[2] = z;
}

/* ---- photon sets ---- */

typedef struct {
  wl_photon *ph;
  double (*dir)[3]; /* the decoded (packed) direction of each photon */
  uint32_t n;
  double lo[3], hi[3]; /* bounds of the positions */
} pset;

static void set_alloc(pset *s, uint32_t n) {
  memset(s, 0, sizeof *s);
  s->n = n;
  s->ph = calloc(n ? n : 1, sizeof *s->ph);
  s->dir = calloc(n ? n : 1, sizeof *s->dir);
  assert_true(s->ph && s->dir);
}

static void set_free(pset *s) {
  free(s->ph);
  free(s->dir);
  memset(s, 0, sizeof *s);
}

static uint32_t ph_bits(const wl_photon *p) { return wl_test_f2u(p->pos.s[3]); }

/* Photon i at p (rounded to float), flags and garbage in the axis bits (the build overwrites
 * them); surface-type photons also get normal bits 16-31, volume photons none. */
static void set_photon(pset *s, uint32_t i, const double p[3], const double dir[3],
                       const double pw[3], uint32_t flags, uint64_t *rng) {
  wl_photon *q = &s->ph[i];
  uint32_t bits = flags | (uint32_t)(wl_test_rand(rng) * 4.0);
  if (!(flags & WL_PHF_VOLUME)) bits |= (uint32_t)(wl_test_rand(rng) * 65536.0) << 16;
  for (int k = 0; k < 3; ++k) {
    q->pos.s[k] = (float)p[k];
    q->power.s[k] = (float)pw[k];
  }
  uint32_t pd = wl_photon_pack_dir(dir);
  q->pos.s[3] = wl_test_u2f(bits);
  q->power.s[3] = wl_test_u2f(pd);
  unpack_dir(pd, s->dir[i]);
}

static void set_bounds(pset *s) {
  for (int k = 0; k < 3; ++k) s->lo[k] = s->n ? INFINITY : 0.0, s->hi[k] = s->n ? -INFINITY : 0.0;
  for (uint32_t i = 0; i < s->n; ++i)
    for (int k = 0; k < 3; ++k) {
      s->lo[k] = fmin(s->lo[k], s->ph[i].pos.s[k]);
      s->hi[k] = fmax(s->hi[k], s->ph[i].pos.s[k]);
    }
}

/* Fixed features of the mixed set (also used to aim segments). */
static const double BALL_C[4][3] = {{0.3, -0.2, 0.5}, {-0.5, 0.5, -0.4}, {0.6, 0.6, 0.6},
                                    {0, 0, 0}};
static const double BALL_R[4] = {0.03, 0.08, 0.15, 0.3};
static const double DUP[3][3] = {{0.1, 0.25, 0.2}, {-0.3, 0.4, 0.1}, {0.3, -0.2, 0.5}};
#define PLANE_Y 0.25 /* the plane y = 0.25; the line x = -0.3, y = 0.4 along z */
#define LINE_X -0.3
#define LINE_Y 0.4

/* 2*10^5 photons: 55 % uniform in [-1,1]^3, 15 % in four balls (r 0.03 .. 0.3), 10 % on the
 * plane, 6 % on the z-line, 4 % on the diagonal s (0.9, 0.9, 0.9), 5 % at three points
 * (exact duplicates), 5 % copies of earlier positions; 12 % are WL_PHF_DIRECT photons. */
static void make_mixed(pset *s, uint32_t n, uint64_t seed) {
  set_alloc(s, n);
  uint64_t rng = seed;
  for (uint32_t i = 0; i < n; ++i) {
    double u = wl_test_rand(&rng), p[3], dir[3], pw[3];
    double a = 2.0 * wl_test_rand(&rng) - 1.0, b = 2.0 * wl_test_rand(&rng) - 1.0;
    double c = 2.0 * wl_test_rand(&rng) - 1.0;
    if (u < 0.55 || i == 0) {
      p[0] = a, p[1] = b, p[2] = c;
    } else if (u < 0.70) {
      int j = (int)(wl_test_rand(&rng) * 4.0);
      double v[3];
      do {
        for (int k = 0; k < 3; ++k) v[k] = 2.0 * wl_test_rand(&rng) - 1.0;
      } while (dot3(v, v) > 1.0);
      for (int k = 0; k < 3; ++k) p[k] = BALL_C[j][k] + BALL_R[j] * v[k];
    } else if (u < 0.80) {
      p[0] = a, p[1] = PLANE_Y, p[2] = c;
    } else if (u < 0.86) {
      p[0] = LINE_X, p[1] = LINE_Y, p[2] = c;
    } else if (u < 0.90) {
      p[0] = p[1] = p[2] = 0.9 * a;
    } else if (u < 0.95) {
      int j = (int)(wl_test_rand(&rng) * 3.0);
      for (int k = 0; k < 3; ++k) p[k] = DUP[j][k];
    } else {
      uint32_t j = (uint32_t)(wl_test_rand(&rng) * i);
      for (int k = 0; k < 3; ++k) p[k] = s->ph[j].pos.s[k];
    }
    rand_dir(&rng, dir);
    for (int k = 0; k < 3; ++k) pw[k] = 0.1 + 2.0 * wl_test_rand(&rng);
    uint32_t fl = wl_test_rand(&rng) < 0.12 ? WL_PHF_DIRECT : WL_PHF_VOLUME;
    set_photon(s, i, p, dir, pw, fl, &rng);
  }
  set_bounds(s);
}

/* n photons uniform in [-1,1]^3 with power pw; direction fixed (dir != NULL) or isotropic. */
static void make_uniform(pset *s, uint32_t n, uint64_t seed, const double pw[3],
                         const double *dir) {
  set_alloc(s, n);
  uint64_t rng = seed;
  for (uint32_t i = 0; i < n; ++i) {
    double p[3], d[3];
    for (int k = 0; k < 3; ++k) p[k] = 2.0 * wl_test_rand(&rng) - 1.0;
    if (dir) memcpy(d, dir, sizeof d);
    else rand_dir(&rng, d);
    set_photon(s, i, p, d, pw, WL_PHF_VOLUME, &rng);
  }
  set_bounds(s);
}

/* ---- device ---- */

typedef struct {
  wl_cl *cl;
  cl_program prog;
  wl_kdtree kd;
  cl_kernel k_beam, k_point, k_march;
  int ready;
} vdev;

static vdev g_dev;

static vdev *dev_get(void **state) {
  wl_cl *cl = wl_test_cl(state); /* fails (or skips with WL_ALLOW_NO_CL=1) without a device */
  if (!g_dev.ready) {
    memset(&g_dev, 0, sizeof g_dev);
    g_dev.cl = cl;
    double t = wl_now();
    assert_int_equal(wl_cl_program(cl, "tests/volume_test.cl", "", &g_dev.prog), CL_SUCCESS);
    assert_int_equal(wl_kdtree_init(cl, g_dev.prog, &g_dev.kd), CL_SUCCESS);
    assert_int_equal(wl_cl_kernel(cl, g_dev.prog, "t_vol_beam", &g_dev.k_beam), CL_SUCCESS);
    assert_int_equal(wl_cl_kernel(cl, g_dev.prog, "t_vol_point", &g_dev.k_point), CL_SUCCESS);
    assert_int_equal(wl_cl_kernel(cl, g_dev.prog, "t_vol_march", &g_dev.k_march), CL_SUCCESS);
    g_dev.ready = 1;
    print_message("volume_test.cl built in %.2f s\n", wl_now() - t);
  }
  return &g_dev;
}

static void dev_release(void) {
  if (!g_dev.ready) return;
  wl_kdtree_release(g_dev.cl, &g_dev.kd);
  clReleaseKernel(g_dev.k_beam);
  clReleaseKernel(g_dev.k_point);
  clReleaseKernel(g_dev.k_march);
  memset(&g_dev, 0, sizeof g_dev);
}

static cl_mem dev_buffer(vdev *d, size_t bytes, const void *host) {
  cl_mem b = NULL;
  assert_int_equal(wl_cl_buffer(d->cl, CL_MEM_READ_WRITE, bytes, bytes ? host : NULL, &b),
                   CL_SUCCESS);
  return b;
}

/* Uploads the set and builds its tree (the photons are only permuted: the sums of the
 * reference do not depend on the order, so it keeps working on s). */
static cl_mem dev_tree(vdev *d, const pset *s) {
  cl_mem b = dev_buffer(d, (size_t)s->n * sizeof(wl_photon), s->ph);
  assert_int_equal(wl_kdtree_build(d->cl, &d->kd, b, s->n, NULL), CL_SUCCESS);
  return b;
}

/* One query of volume_test.cl: 5 float4 (see there). */
typedef struct {
  cl_float4 a; /* o or x, t0 */
  cl_float4 b; /* d, t1 */
  cl_float4 c; /* sigma_t, r */
  cl_float4 e; /* g, max_r2, jitter, 0 */
  cl_uint4 f;  /* mask, biweight, k, steps */
} vq;
_Static_assert(sizeof(vq) == 80, "vq is 5 float4");

static vq mkq(const double o[3], const double dir[3], double t0, double t1, const double sig[3],
              double r, double g, uint32_t mask) {
  vq q;
  memset(&q, 0, sizeof q);
  double d[3] = {dir[0], dir[1], dir[2]};
  norm3(d);
  for (int k = 0; k < 3; ++k) {
    q.a.s[k] = (float)o[k];
    q.b.s[k] = (float)d[k];
    q.c.s[k] = (float)sig[k];
  }
  q.a.s[3] = (float)t0, q.b.s[3] = (float)t1, q.c.s[3] = (float)r;
  q.e.s[0] = (float)g, q.e.s[1] = INFINITY, q.e.s[2] = 0.5f;
  q.f.s[0] = mask, q.f.s[2] = KMAX, q.f.s[3] = 8;
  return q;
}

/* Runs kernel `k` (t_vol_beam / t_vol_point: with api; t_vol_march: api < 0) over nq queries;
 * out: 2 float4 per query. Returns the seconds it took. */
static double dev_run(vdev *d, cl_kernel k, cl_mem ph, uint32_t n, const vq *q, uint32_t nq,
                      int api, cl_float4 *out) {
  cl_mem bq = dev_buffer(d, nq * sizeof *q, q);
  cl_mem bo = dev_buffer(d, 2 * (size_t)nq * sizeof(cl_float4), NULL);
  cl_uint nn = n, nqq = nq, ap = api < 0 ? 0u : (cl_uint)api;
  if (api < 0)
    assert_int_equal(wl_cl_args(k, 5, WL_ARG(ph), WL_ARG(nn), WL_ARG(bq), WL_ARG(nqq),
                                WL_ARG(bo)),
                     CL_SUCCESS);
  else
    assert_int_equal(wl_cl_args(k, 6, WL_ARG(ph), WL_ARG(nn), WL_ARG(bq), WL_ARG(nqq),
                                WL_ARG(ap), WL_ARG(bo)),
                     CL_SUCCESS);
  double t = wl_now();
  assert_int_equal(wl_cl_run1d(d->cl, k, nq, WG), CL_SUCCESS);
  assert_int_equal(clFinish(d->cl->queue), CL_SUCCESS);
  t = wl_now() - t;
  assert_int_equal(clEnqueueReadBuffer(d->cl->queue, bo, CL_TRUE, 0,
                                       2 * (size_t)nq * sizeof(cl_float4), out, 0, NULL, NULL),
                   CL_SUCCESS);
  wl_cl_release(d->cl, &bq, 0);
  wl_cl_release(d->cl, &bo, 0);
  return t;
}

static uint32_t out_count(const cl_float4 *o) { return wl_test_f2u(o->s[3]); }

/* ---- uniform grid over a set (reference acceleration for the beam) ---- */

typedef struct {
  double lo[3], cs;
  int dim[3];
  uint32_t *start, *items;
  uint32_t *stamp, epoch, *list; /* cells touched by the current query */
  size_t nlist;
} grid;

static int grid_coord(const grid *g, int k, double v) {
  double c = floor((v - g->lo[k]) / g->cs);
  return c < 0.0 ? 0 : (c >= g->dim[k] ? g->dim[k] - 1 : (int)c);
}

static void grid_build(grid *g, const pset *s, double cs) {
  memset(g, 0, sizeof *g);
  size_t cells = 1;
  g->cs = cs;
  for (int k = 0; k < 3; ++k) {
    g->lo[k] = s->lo[k];
    g->dim[k] = (int)fmin(64.0, floor((s->hi[k] - s->lo[k]) / cs) + 1.0);
    cells *= (size_t)g->dim[k];
  }
  g->start = calloc(cells + 1, sizeof *g->start);
  g->items = malloc((s->n ? s->n : 1) * sizeof *g->items);
  g->stamp = calloc(cells, sizeof *g->stamp);
  g->list = malloc(cells * sizeof *g->list);
  uint32_t *cell = malloc((s->n ? s->n : 1) * sizeof *cell);
  uint32_t *fill = malloc((cells + 1) * sizeof *fill);
  assert_true(g->start && g->items && g->stamp && g->list && cell && fill);
  for (uint32_t i = 0; i < s->n; ++i) {
    int c[3];
    for (int k = 0; k < 3; ++k) c[k] = grid_coord(g, k, s->ph[i].pos.s[k]);
    cell[i] = (uint32_t)(((size_t)c[2] * g->dim[1] + c[1]) * g->dim[0] + c[0]);
    g->start[cell[i] + 1]++;
  }
  for (size_t c = 0; c < cells; ++c) g->start[c + 1] += g->start[c];
  memcpy(fill, g->start, (cells + 1) * sizeof *fill);
  for (uint32_t i = 0; i < s->n; ++i) g->items[fill[cell[i]]++] = i;
  free(fill);
  free(cell);
}

static void grid_free(grid *g) {
  free(g->start);
  free(g->items);
  free(g->stamp);
  free(g->list);
  memset(g, 0, sizeof *g);
}

/* Marks the cells overlapping the box [a, b] (componentwise min/max taken here). */
static void grid_mark_box(grid *g, const double a[3], const double b[3]) {
  int c0[3], c1[3];
  for (int k = 0; k < 3; ++k) {
    c0[k] = grid_coord(g, k, fmin(a[k], b[k]));
    c1[k] = grid_coord(g, k, fmax(a[k], b[k]));
  }
  for (int z = c0[2]; z <= c1[2]; ++z)
    for (int y = c0[1]; y <= c1[1]; ++y)
      for (int x = c0[0]; x <= c1[0]; ++x) {
        size_t c = ((size_t)z * g->dim[1] + y) * g->dim[0] + x;
        if (g->stamp[c] != g->epoch) g->stamp[c] = g->epoch, g->list[g->nlist++] = (uint32_t)c;
      }
}

/* ---- beam reference ---- */

typedef struct {
  double lo[3], hi[3], err[3]; /* strict sum, inclusive sum, error bound of the float sum */
} sum3;

typedef struct {
  sum3 box, bw;         /* box kernel, biweight kernel */
  uint32_t clo, chi;    /* strict and inclusive counts */
} beam_ref;

typedef struct {
  double o[3], d[3], t0, t1, r, sig[3], g, omax;
  uint32_t mask;
} beam_q;

static void beam_q_from(const vq *q, beam_q *b) {
  for (int k = 0; k < 3; ++k) b->o[k] = q->a.s[k], b->d[k] = q->b.s[k], b->sig[k] = q->c.s[k];
  b->t0 = fmax(q->a.s[3], -1e30);
  b->t1 = fmin(q->b.s[3], 1e30);
  b->r = q->c.s[3];
  b->g = q->e.s[0];
  b->mask = q->f.s[0] & ~WL_PH_AXIS_MASK;
  b->omax = maxabs3(b->o);
}

/* Adds photon i to the reference sums of query b. */
static void ref_beam_photon(const beam_q *b, const pset *s, uint32_t i, beam_ref *R) {
  const wl_photon *ph = &s->ph[i];
  if (!(ph_bits(ph) & b->mask)) return;
  double v[3], w[3];
  for (int k = 0; k < 3; ++k) v[k] = (double)ph->pos.s[k] - b->o[k];
  double dd = dot3(b->d, b->d), tp = dot3(v, b->d), c = tp / dd;
  for (int k = 0; k < 3; ++k) w[k] = v[k] - c * b->d[k];
  double s2 = dot3(w, w), sp = sqrt(s2), vl = sqrt(dot3(v, v)), r = b->r;
  /* float error of the distance (volume.h: relative to A = o + t_i d) and of t_p */
  double efl = 8.0 * U * (b->omax + 2.0 * fabs(b->t0) + 2.0 * fabs(tp) + 2.0 * r);
  double bs = BAND_REL * r + efl, bt = BAND_REL * r + 8.0 * U * vl;
  if (!(sp <= r + bs && tp >= b->t0 - bt && tp <= b->t1 + bt)) return;
  int strict = sp < r - bs && tp > b->t0 + bt && tp < b->t1 - bt;
  double wo[3] = {-b->d[0], -b->d[1], -b->d[2]};
  norm3(wo);
  double p = hg_dirs(s->dir[i], wo, b->g);
  double kbox = 1.0 / (PI * r * r), kmax = 3.0 / (PI * r * r);
  double x = 1.0 - fmin(s2 / (r * r), 1.0), kbw = kmax * x * x;
  double dx = (2.0 * r * efl + efl * efl) / (r * r) + 4.0 * U; /* error of s^2 / r^2 */
  for (int k = 0; k < 3; ++k) {
    double tr = b->sig[k] > 0.0 ? exp(-b->sig[k] * tp) : 1.0;
    double term = tr * p * ph->power.s[k];
    double eps = HG_REL + 12.0 * U;
    if (b->sig[k] > 0.0) eps += b->sig[k] * (8.0 * U * vl + 2.0 * U * fabs(tp)); /* exp */
    R->box.hi[k] += term * kbox;
    R->bw.hi[k] += term * kbw;
    R->box.err[k] += eps * term * kbox;
    R->bw.err[k] += eps * term * kbw + term * 2.0 * kmax * dx;
    if (strict) R->box.lo[k] += term * kbox, R->bw.lo[k] += term * kbw;
  }
  R->chi++;
  R->clo += (uint32_t)strict;
}

/* Every photon (g NULL) or the grid cells a conservative box around the segment touches. */
static void ref_beam(const vq *q, const pset *s, grid *g, beam_ref *R) {
  memset(R, 0, sizeof *R);
  beam_q b;
  beam_q_from(q, &b);
  if (!(b.t1 > b.t0) || !(b.r > 0.0) || s->n == 0) return;
  if (!g) {
    for (uint32_t i = 0; i < s->n; ++i) ref_beam_photon(&b, s, i, R);
    return;
  }
  /* clip [t0, t1] (widened by the bands, < 1e-3 here) to the photons' bounds grown by G */
  double G = 1.01 * b.r + 1e-3, ca = b.t0 - 1e-3, cb = b.t1 + 1e-3;
  for (int k = 0; k < 3 && ca <= cb; ++k) {
    double lo = s->lo[k] - G, hi = s->hi[k] + G;
    if (b.d[k] == 0.0) {
      if (b.o[k] < lo || b.o[k] > hi) ca = INFINITY;
      continue;
    }
    double ta = (lo - b.o[k]) / b.d[k], tb = (hi - b.o[k]) / b.d[k];
    ca = fmax(ca, fmin(ta, tb));
    cb = fmin(cb, fmax(ta, tb));
  }
  if (!(ca <= cb)) return;
  g->epoch++;
  g->nlist = 0;
  int np = (int)ceil((cb - ca) / g->cs);
  if (np < 1) np = 1;
  for (int i = 0; i < np; ++i) {
    double e0 = ca + (cb - ca) * i / np, e1 = ca + (cb - ca) * (i + 1) / np, a[3], c[3];
    for (int k = 0; k < 3; ++k) {
      double x0 = b.o[k] + e0 * b.d[k], x1 = b.o[k] + e1 * b.d[k];
      a[k] = fmin(x0, x1) - G;
      c[k] = fmax(x0, x1) + G;
    }
    grid_mark_box(g, a, c);
  }
  for (size_t j = 0; j < g->nlist; ++j) {
    uint32_t c = g->list[j];
    for (uint32_t m = g->start[c]; m < g->start[c + 1]; ++m) ref_beam_photon(&b, s, g->items[m], R);
  }
}

/* Checks one device result (estimate rgb, count) against a reference sum; updates the worst
 * figures. Returns 1 when it passes. */
typedef struct {
  double worst_rel;  /* max |dev - ref| / ref where strict == inclusive */
  double worst_tol;  /* max |dev - ref| / tol there */
  long borderline;   /* queries with strict != inclusive */
  long photons;      /* sum of counts */
  uint32_t max_count;
} beam_stats;

static int check_sum(const float *dev, const sum3 *S, uint32_t m, beam_stats *st,
                     const char *what, uint32_t qi) {
  for (int k = 0; k < 3; ++k) {
    double tol = S->err[k] + (m + 2.0) * U * (S->hi[k] + S->err[k]) + 1e-300;
    double lo = S->lo[k] - tol, hi = S->hi[k] + tol, v = dev[k];
    if (!(v >= lo && v <= hi) || !isfinite(v)) {
      print_error("%s query %u channel %d: device %.9g not in [%.9g, %.9g] (strict %.9g, "
                  "inclusive %.9g, tol %.3g)\n",
                  what, qi, k, v, lo, hi, S->lo[k], S->hi[k], tol);
      return 0;
    }
    if (S->lo[k] == S->hi[k] && S->hi[k] > 0.0) {
      st->worst_rel = fmax(st->worst_rel, fabs(v - S->hi[k]) / S->hi[k]);
      st->worst_tol = fmax(st->worst_tol, fabs(v - S->hi[k]) / tol);
    }
  }
  return 1;
}

/* ---- the mixed-set fixture: photons, tree, 10^4 segments, their references ---- */

#define MIX_N 200000u
#define BEAM_Q 10000u
#define FULL_EVERY 50u /* every 50th segment also against a scan of all photons */
#define API_Q 2000u    /* the first 2000 also through the public vol_beam / vol_beam_k */

typedef struct {
  pset s;
  grid g;
  cl_mem buf;
  vq *q;
  beam_ref *ref;
  double ref_s, full_s;
  int ready;
} mix_fixture;

static mix_fixture g_mix;

static const double SIGS[5][3] = {{0, 0, 0}, {0.5, 1.0, 2.0}, {0, 0.7, 3.0}, {1.5, 0, 0},
                                  {0.05, 0.2, 0}};
static const double GS[3] = {0.0, 0.9, -0.5};
static const uint32_t MASKS[6] = {WL_PHF_VOLUME, WL_PHF_VOLUME, WL_PHF_VOLUME | 3u,
                                  WL_PHF_DIRECT, WL_PHF_VOLUME | WL_PHF_DIRECT, 3u};
static const double RADII[5] = {0.01, 0.02, 0.05, 0.1, 0.2};

/* A random point in the cloud, or one of its features. */
static void rand_in(uint64_t *rng, double p[3], double ext) {
  for (int k = 0; k < 3; ++k) p[k] = ext * (2.0 * wl_test_rand(rng) - 1.0);
}

/* Segment i: kinds by i % 10 (see the file comment). */
static vq make_segment(uint32_t i, uint64_t *rng) {
  double o[3], d[3], t0 = 0.0, t1;
  double r = RADII[(int)(wl_test_rand(rng) * 5.0)];
  int kind = (int)(i % 10u);
  int axis = (int)(wl_test_rand(rng) * 3.0);
  double sgn = wl_test_rand(rng) < 0.5 ? -1.0 : 1.0;
  rand_dir(rng, d);
  rand_in(rng, o, 0.9);
  if (wl_test_rand(rng) < 0.6) t0 = 0.3 * wl_test_rand(rng);
  switch (kind) {
  case 0: /* short, inside */
    t1 = t0 + 8.0 * r * wl_test_rand(rng);
    break;
  case 1: /* long, inside */
    t1 = t0 + 8.0 * r + 3.0 * wl_test_rand(rng);
    break;
  case 2: { /* from outside, aimed into the cloud */
    double aim[3];
    rand_in(rng, aim, 0.8);
    for (int k = 0; k < 3; ++k) o[k] = aim[k] - 2.5 * d[k];
    t0 = wl_test_rand(rng);
    t1 = t0 + 1.5 + 3.5 * wl_test_rand(rng);
    break;
  }
  case 3: /* axis-aligned */
    d[0] = d[1] = d[2] = 0.0, d[axis] = sgn;
    t1 = t0 + 2.5 * wl_test_rand(rng);
    break;
  case 4: /* in the plane, or along the z-line */
    d[0] = d[1] = d[2] = 0.0;
    if (wl_test_rand(rng) < 0.5) {
      o[1] = PLANE_Y;
      d[axis == 1 ? 0 : axis] = sgn;
    } else {
      o[0] = LINE_X, o[1] = LINE_Y, o[2] = -1.2;
      d[2] = 1.0;
    }
    t1 = t0 + 2.6 * wl_test_rand(rng);
    break;
  case 5: /* diagonal, sometimes on the diagonal line */
    d[0] = sgn, d[1] = axis == 0 ? -1.0 : 1.0, d[2] = 1.0;
    if (axis == 2) d[0] = d[1] = d[2] = 1.0, o[0] = o[1] = o[2] = -1.0;
    t1 = t0 + 3.5 * wl_test_rand(rng);
    break;
  case 6: { /* through a duplicate point or a cluster centre */
    const double *c = wl_test_rand(rng) < 0.5 ? DUP[axis] : BALL_C[axis];
    double back = 0.3 + 0.5 * wl_test_rand(rng);
    for (int k = 0; k < 3; ++k) o[k] = c[k] - back * d[k];
    t1 = back + 0.5 * wl_test_rand(rng);
    if (wl_test_rand(rng) < 0.3) t0 = back; /* starting right at the point */
    break;
  }
  case 7: /* piece boundaries: 8 r = 0.5, o.y = -0.75: a boundary at t = 1 is the plane */
    r = 0.0625;
    d[0] = d[2] = 0.0, d[1] = 1.0;
    o[1] = -0.75, t0 = 0.0, t1 = 2.0;
    break;
  case 8: /* tiny */
    t1 = t0 + 1e-3 * r * (1.0 + wl_test_rand(rng));
    break;
  default: /* anything, large radius */
    r = 0.2;
    t1 = t0 + 2.0 * wl_test_rand(rng);
    break;
  }
  if (!(t1 > t0)) t1 = t0 + 1e-4;
  const double *sig = SIGS[(int)(wl_test_rand(rng) * 5.0)];
  double g = GS[i % 3u];
  uint32_t mask = MASKS[(int)(wl_test_rand(rng) * 6.0)];
  return mkq(o, d, t0, t1, sig, r, g, mask);
}

static mix_fixture *mix_get(void **state) {
  vdev *d = dev_get(state);
  if (g_mix.ready) return &g_mix;
  mix_fixture *f = &g_mix;
  make_mixed(&f->s, MIX_N, 0x766f6c0000000001ull);
  f->buf = dev_tree(d, &f->s);
  grid_build(&f->g, &f->s, 0.05);
  f->q = malloc(BEAM_Q * sizeof *f->q);
  f->ref = malloc(BEAM_Q * sizeof *f->ref);
  assert_true(f->q && f->ref);
  uint64_t rng = 0x766f6c0000000002ull;
  for (uint32_t i = 0; i < BEAM_Q; ++i) f->q[i] = make_segment(i, &rng);
  double t = wl_now();
  for (uint32_t i = 0; i < BEAM_Q; ++i) ref_beam(&f->q[i], &f->s, &f->g, &f->ref[i]);
  f->ref_s = wl_now() - t;
  t = wl_now();
  for (uint32_t i = 0; i < BEAM_Q; i += FULL_EVERY) { /* the grid scan misses nothing */
    beam_ref all;
    ref_beam(&f->q[i], &f->s, NULL, &all);
    const beam_ref *R = &f->ref[i];
    if (all.clo != R->clo || all.chi != R->chi)
      fail_msg("segment %u: grid reference counts %u..%u, all photons %u..%u", i, R->clo, R->chi,
               all.clo, all.chi);
    for (int k = 0; k < 3; ++k)
      assert_true(fabs(all.box.hi[k] - R->box.hi[k]) <= 1e-12 * all.box.hi[k] &&
                  fabs(all.bw.lo[k] - R->bw.lo[k]) <= 1e-12 * all.bw.lo[k]);
  }
  f->full_s = wl_now() - t;
  f->ready = 1;
  return f;
}

static void mix_release(void) {
  if (!g_mix.ready) return;
  wl_cl_release(g_dev.cl, &g_mix.buf, 0);
  grid_free(&g_mix.g);
  set_free(&g_mix.s);
  free(g_mix.q);
  free(g_mix.ref);
  memset(&g_mix, 0, sizeof g_mix);
}

/* Runs all segments with the given kernel and checks them against the reference. */
static void run_beam_check(void **state, int biweight) {
  mix_fixture *f = mix_get(state);
  vdev *d = &g_dev;
  const char *what = biweight ? "beam biweight" : "beam box";
  vq *q = malloc(BEAM_Q * sizeof *q);
  cl_float4 *out = malloc(2 * (size_t)BEAM_Q * sizeof *out);
  cl_float4 *out1 = malloc(2 * (size_t)BEAM_Q * sizeof *out1);
  assert_true(q && out && out1);
  for (uint32_t i = 0; i < BEAM_Q; ++i) q[i] = f->q[i], q[i].f.s[1] = (cl_uint)biweight;
  double t0 = dev_run(d, d->k_beam, f->buf, f->s.n, q, BEAM_Q, 0, out);
  double t1 = dev_run(d, d->k_beam, f->buf, f->s.n, q, API_Q, 1, out1);
  beam_stats st = {0};
  long kinds_hit[10] = {0};
  for (uint32_t i = 0; i < BEAM_Q; ++i) {
    const beam_ref *R = &f->ref[i];
    uint32_t m = out_count(&out[2 * i]);
    if (m < R->clo || m > R->chi)
      fail_msg("%s segment %u (kind %u, r %g, t %g..%g): device counts %u photons, reference "
               "%u..%u",
               what, i, i % 10u, (double)q[i].c.s[3], (double)q[i].a.s[3], (double)q[i].b.s[3],
               m, R->clo, R->chi);
    if (!check_sum(out[2 * i].s, biweight ? &R->bw : &R->box, R->chi, &st, what, i))
      fail_msg("%s segment %u (kind %u): sum outside the reference interval", what, i, i % 10u);
    /* the public vol_beam / vol_beam_k give the same numbers, bit for bit */
    if (i < API_Q && memcmp(out[2 * i].s, out1[2 * i].s, 3 * sizeof(float)))
      fail_msg("%s segment %u: public entry point differs from vol_beam_full", what, i);
    st.borderline += R->clo != R->chi;
    st.photons += m;
    if (m > st.max_count) st.max_count = m;
    kinds_hit[i % 10u] += m > 0;
  }
  for (int k = 0; k < 10; ++k) assert_true(kinds_hit[k] > 0); /* every kind finds photons */
  assert_true(st.photons > 100L * BEAM_Q);
  print_message("%s: %u segments on %u photons, device %.3f s (+ %.3f s for %u through the "
                "public API), "
                "grid reference %.2f s, all-photon check of %u in %.2f s; mean %.0f, max %u "
                "photons; %ld borderline; worst rel. dev %.2e, worst dev/tol %.3f\n",
                what, BEAM_Q, f->s.n, t0, t1, API_Q, f->ref_s, BEAM_Q / FULL_EVERY, f->full_s,
                (double)st.photons / BEAM_Q, st.max_count, st.borderline, st.worst_rel,
                st.worst_tol);
  free(q);
  free(out);
  free(out1);
}

static void test_volume_beam_box_matches_brute_force(void **state) {
  /* 10^4 segments (short, long, axis, plane, line, diagonal, duplicates, outside, tiny, piece
   * boundaries on the plane) x g, sigma_t, masks on 2*10^5 mixed photons: the device's count
   * is within [strict, inclusive] and the box-kernel sum within the reference interval */
  run_beam_check(state, 0);
}

static void test_volume_beam_biweight_matches_brute_force(void **state) {
  /* the same segments with Silverman's biweight kernel */
  run_beam_check(state, 1);
}

/* ---- k-NN reference (brute force over all photons) ---- */

typedef struct {
  double p; /* the photon's phase value */
  uint32_t i;
} nb;

static int cmp_dbl(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Reference of one point estimate at x: the photon count m and the sum of p dPhi over the
 * chosen photons as an interval, plus the squared radius D (k-th distance, or max_r2). */
typedef struct {
  int ok;            /* 0: m itself is ambiguous (k-th neighbour at max_r2): not checked */
  int full;          /* m == k */
  uint32_t mlo, mhi; /* m in [mlo, mhi] */
  double D, Dlo, Dhi; /* the device's r^2 must be in [Dlo, Dhi] */
  double lo[3], hi[3], err[3]; /* sum p dPhi in [lo - err, hi + err] */
} knn_ref;

/* Absolute widening of the band at squared distance D when the device's point may be dx away
 * from x: |d^2 change| <= 2 sqrt(D) dx + dx^2, times 4 for margin. */
static double knn_shift_band(double D, double dx) {
  return dx > 0.0 && isfinite(D) ? 4.0 * (2.0 * sqrt(D) * dx + dx * dx) : 0.0;
}

/* Brute force: d2 of every photon passing the mask, the k smallest, then the band: the
 * ambiguous zone at the k-th distance and at max_r2 is BAND_REL relative, widened by
 * knn_shift_band for a device point up to dx away from x (the march; 0 for the point). */
static void ref_knn(const pset *s, const double x[3], const double wo[3], int k, double max_r2,
                    double g, uint32_t mask, double dx, double *d2s, nb *buf, knn_ref *R) {
  memset(R, 0, sizeof *R);
  R->ok = 1;
  if (k > KMAX) k = KMAX;
  mask &= ~WL_PH_AXIS_MASK;
  uint32_t na = 0;
  for (uint32_t i = 0; i < s->n; ++i) {
    if (!(ph_bits(&s->ph[i]) & mask)) {
      d2s[i] = INFINITY;
      continue;
    }
    double e = 0.0;
    for (int c = 0; c < 3; ++c) {
      double t = (double)s->ph[i].pos.s[c] - x[c];
      e += t * t;
    }
    d2s[i] = e;
    ++na;
  }
  if (k <= 0 || na == 0) {
    R->D = R->Dlo = R->Dhi = max_r2;
    return;
  }
  /* the k smallest (bounded max-heap of doubles, in buf) */
  double heap[KMAX];
  int m = 0;
  for (uint32_t i = 0; i < s->n; ++i) {
    double e = d2s[i];
    if (!(e < INFINITY)) continue;
    if (m < k) {
      int c = m++;
      while (c > 0 && heap[(c - 1) / 2] < e) heap[c] = heap[(c - 1) / 2], c = (c - 1) / 2;
      heap[c] = e;
    } else if (e < heap[0]) {
      int c = 0;
      for (;;) {
        int l = 2 * c + 1, b;
        if (l >= k) break;
        b = (l + 1 < k && heap[l + 1] > heap[l]) ? l + 1 : l;
        if (heap[b] <= e) break;
        heap[c] = heap[b];
        c = b;
      }
      heap[c] = e;
    }
  }
  double bm = knn_shift_band(max_r2, dx);
  double mlo_r = max_r2 * (1.0 - BAND_REL) - bm, mhi_r = max_r2 * (1.0 + BAND_REL) + bm;
  uint32_t n_strict = 0, n_incl = 0;
  for (uint32_t i = 0; i < s->n; ++i) /* d2s = INF: masked out */
    if (d2s[i] < INFINITY) n_strict += d2s[i] < mlo_r, n_incl += d2s[i] <= mhi_r;
  double lim;
  uint32_t need;
  if ((int)n_strict >= k) { /* k found for sure: the band is at the k-th distance */
    R->full = 1;
    R->D = heap[0];
    lim = heap[0];
    need = (uint32_t)k;
    R->mlo = R->mhi = (uint32_t)k;
  } else if ((int)n_incl < k) { /* fewer than k for sure: everything within max_r2 */
    R->D = max_r2;
    R->Dlo = R->Dhi = max_r2;
    R->mlo = n_strict, R->mhi = n_incl;
    lim = max_r2;
    need = 0;
  } else {
    R->ok = 0;
    return;
  }
  double bl = knn_shift_band(lim, dx);
  double blo = lim * (1.0 - BAND_REL) - bl, bhi = lim * (1.0 + BAND_REL) + bl;
  if (R->full) R->Dlo = blo, R->Dhi = bhi;
  /* strict (below blo) and border photons */
  uint32_t nin = 0, nbd = 0;
  for (uint32_t i = 0; i < s->n; ++i) {
    double e = d2s[i];
    if (!(e <= bhi) || !(e < INFINITY)) continue;
    double p = hg_dirs(s->dir[i], wo, g);
    const float *pw = s->ph[i].power.s;
    for (int c = 0; c < 3; ++c) R->err[c] += (HG_REL + 4.0 * U) * p * pw[c];
    if (e < blo) {
      for (int c = 0; c < 3; ++c) R->lo[c] += p * pw[c], R->hi[c] += p * pw[c];
      ++nin;
    } else {
      buf[nbd].p = p;
      buf[nbd].i = i;
      ++nbd;
    }
  }
  if (!R->full) { /* m < k: every border photon may or may not be there */
    for (uint32_t j = 0; j < nbd; ++j)
      for (int c = 0; c < 3; ++c) R->hi[c] += buf[j].p * s->ph[buf[j].i].power.s[c];
    return;
  }
  assert_true(nin <= need && nin + nbd >= need);
  uint32_t take = need - nin;
  double *t = malloc((nbd ? nbd : 1) * sizeof *t);
  assert_non_null(t);
  for (int c = 0; c < 3; ++c) {
    for (uint32_t j = 0; j < nbd; ++j) t[j] = buf[j].p * s->ph[buf[j].i].power.s[c];
    qsort(t, nbd, sizeof *t, cmp_dbl);
    for (uint32_t j = 0; j < take; ++j) R->lo[c] += t[j], R->hi[c] += t[nbd - 1 - j];
  }
  free(t);
}

/* Bounds of the estimate sum / (4/3 pi r2^1.5) for r2 in [r2lo, r2hi]; lo/hi per channel. */
static void knn_estimate(const knn_ref *R, double r2lo, double r2hi, double lo[3],
                         double hi[3]) {
  double vlo = 4.0 / 3.0 * PI * r2lo * sqrt(r2lo), vhi = 4.0 / 3.0 * PI * r2hi * sqrt(r2hi);
  for (int c = 0; c < 3; ++c) {
    double tol = R->err[c] + (R->mhi + 2.0) * U * (R->hi[c] + R->err[c]);
    lo[c] = vhi > 0.0 && isfinite(vhi) ? fmax(R->lo[c] - tol, 0.0) / vhi * (1.0 - 8.0 * U) : 0.0;
    hi[c] = vlo > 0.0 && isfinite(vlo) ? (R->hi[c] + tol) / vlo * (1.0 + 8.0 * U) : 0.0;
  }
}

#define POINT_Q 1000u

typedef struct {
  double worst_rel, worst_r2, dev_s, ref_s;
  uint32_t skipped, full, ambiguous, n;
} point_stats;

/* nq point queries around set s: in the cloud, at duplicates, on the plane and the line,
 * outside; k (1, 8, 64, 200 -> clamped), max_r2 (INF, 0.01, 1e-4), g and masks mixed. */
static void point_queries(vq *q, uint32_t nq, uint64_t seed) {
  static const int ks[4] = {1, 8, 64, 200};
  static const double mr2[3] = {INFINITY, 0.01, 1e-4};
  uint64_t rng = seed;
  for (uint32_t i = 0; i < nq; ++i) {
    double x[3], dir[3], z3[3] = {0, 0, 0};
    int kind = (int)(i % 5u);
    rand_in(&rng, x, 0.95);
    if (kind == 1) memcpy(x, DUP[i % 3u], sizeof x); /* at a duplicate point */
    if (kind == 2) x[1] = PLANE_Y;                    /* on the plane */
    if (kind == 3) x[0] = LINE_X, x[1] = LINE_Y;      /* on the line */
    if (kind == 4 && i % 2u)
      for (int k = 0; k < 3; ++k) x[k] *= 2.0; /* outside, often */
    rand_dir(&rng, dir);
    q[i] = mkq(x, dir, 0.0, 0.0, z3, 0.0, GS[i % 3u], MASKS[(i / 3u) % 6u]);
    q[i].f.s[2] = (cl_uint)ks[(i / 7u) % 4u];
    q[i].e.s[1] = (float)mr2[(i / 11u) % 3u];
  }
}

/* Runs the point queries on the device (vol_point_full and, for the first api_q, vol_point)
 * and checks each against the brute-force k-NN of s: count, r^2 (the k-th squared distance,
 * max_r2 when fewer) and the sum at the device's own r^2. */
static void check_points(vdev *d, cl_mem buf, const pset *s, const vq *q, uint32_t nq,
                         uint32_t api_q, const char *what, point_stats *st) {
  cl_float4 *out = malloc(2 * (size_t)nq * sizeof *out);
  cl_float4 *out1 = malloc(2 * (size_t)nq * sizeof *out1);
  double *d2s = malloc((s->n ? s->n : 1) * sizeof *d2s);
  nb *buf2 = malloc((s->n ? s->n : 1) * sizeof *buf2);
  assert_true(out && out1 && d2s && buf2);
  st->dev_s += dev_run(d, d->k_point, buf, s->n, q, nq, 0, out);
  if (api_q) dev_run(d, d->k_point, buf, s->n, q, api_q, 1, out1);
  double t = wl_now();
  for (uint32_t i = 0; i < nq; ++i) {
    double x[3], wo[3];
    for (int k = 0; k < 3; ++k) x[k] = q[i].a.s[k], wo[k] = -q[i].b.s[k];
    norm3(wo);
    knn_ref R;
    ref_knn(s, x, wo, (int)q[i].f.s[2], q[i].e.s[1], q[i].e.s[0], q[i].f.s[0], 0.0, d2s, buf2, &R);
    if (i < api_q && memcmp(out[2 * i].s, out1[2 * i].s, 3 * sizeof(float)))
      fail_msg("%s point %u: vol_point differs from vol_point_full", what, i);
    st->n++;
    if (!R.ok) {
      st->skipped++;
      continue;
    }
    uint32_t m = out_count(&out[2 * i]);
    double r2 = out[2 * i + 1].s[0];
    if (m < R.mlo || m > R.mhi)
      fail_msg("%s point %u: device found %u photons, reference %u..%u", what, i, m, R.mlo, R.mhi);
    if (!(r2 >= R.Dlo * (1.0 - 4.0 * U) && r2 <= R.Dhi * (1.0 + 4.0 * U)))
      fail_msg("%s point %u (k %u): device r^2 %.9g, reference k-th d^2 %.9g (band %.9g..%.9g)",
               what, i, q[i].f.s[2], r2, R.D, R.Dlo, R.Dhi);
    if (R.full && R.D > 0.0) st->worst_r2 = fmax(st->worst_r2, fabs(r2 - R.D) / R.D);
    st->full += (uint32_t)R.full;
    double lo[3], hi[3];
    knn_estimate(&R, r2, r2, lo, hi); /* at the device's own radius (checked above) */
    for (int c = 0; c < 3; ++c) {
      double v = out[2 * i].s[c];
      if (m == 0 || r2 == 0.0) {
        if (v != 0.0f)
          fail_msg("%s point %u: %u photons, r2 %g: estimate %g, not 0", what, i, m, r2, v);
        continue;
      }
      if (!(v >= lo[c] && v <= hi[c]))
        fail_msg("%s point %u channel %d (k %u, m %u, r2 %.6g): device %.9g not in [%.9g, %.9g]",
                 what, i, c, q[i].f.s[2], m, r2, v, lo[c], hi[c]);
      if (R.lo[c] == R.hi[c] && R.hi[c] > 0.0) {
        double ref = R.hi[c] / (4.0 / 3.0 * PI * r2 * sqrt((double)r2));
        st->worst_rel = fmax(st->worst_rel, fabs(v - ref) / ref);
      } else {
        st->ambiguous++;
      }
    }
  }
  st->ref_s += wl_now() - t;
  free(out);
  free(out1);
  free(d2s);
  free(buf2);
}

static void test_volume_point_matches_brute_force_knn(void **state) {
  /* 1000 points (in the cloud, at duplicates, on the plane and the line, outside) x k
   * (1, 8, 64, 200 -> clamped), max_r2 (INF, 0.01, 1e-4), g, masks: the device's r^2 is the
   * brute-force k-th squared distance (max_r2 when fewer), its count k (or the number within
   * max_r2) and its sum p dPhi / (4/3 pi r^3) within the bounds of every admissible choice */
  mix_fixture *f = mix_get(state);
  vq *q = malloc(POINT_Q * sizeof *q);
  assert_non_null(q);
  point_queries(q, POINT_Q, 0x766f6c0000000003ull);
  point_stats st = {0};
  check_points(&g_dev, f->buf, &f->s, q, POINT_Q, POINT_Q, "mixed", &st);
  assert_true(st.skipped <= POINT_Q / 100u);
  assert_true(st.full > POINT_Q / 2u);
  print_message("point: %u queries, device %.3f s, brute force %.2f s; %u with m = k, %u "
                "skipped (k-th neighbour at max_r2), %u channel sums with ties; worst r^2 rel. "
                "dev %.2e, worst sum rel. dev %.2e\n",
                POINT_Q, st.dev_s, st.ref_s, st.full, st.skipped, st.ambiguous, st.worst_r2,
                st.worst_rel);
  free(q);
}

/* Sets that are degenerate as a whole (table-driven). */
typedef enum { DS_PLANE, DS_LINE_Z, DS_LINE_DIAG, DS_POINT, DS_DUP, DS_UNIFORM } dset_kind;
typedef struct {
  const char *name;
  dset_kind kind;
  uint32_t n;
} dset_case;

static void make_dset(pset *s, const dset_case *c, uint64_t seed) {
  set_alloc(s, c->n);
  uint64_t rng = seed;
  for (uint32_t i = 0; i < c->n; ++i) {
    double a = 2.0 * wl_test_rand(&rng) - 1.0, b = 2.0 * wl_test_rand(&rng) - 1.0;
    double e = 2.0 * wl_test_rand(&rng) - 1.0, u = wl_test_rand(&rng), p[3], dir[3], pw[3];
    switch (c->kind) {
    case DS_PLANE: p[0] = a, p[1] = PLANE_Y, p[2] = e; break;
    case DS_LINE_Z: p[0] = LINE_X, p[1] = LINE_Y, p[2] = e; break;
    case DS_LINE_DIAG: p[0] = p[1] = p[2] = 0.9 * a; break;
    case DS_POINT: memcpy(p, DUP[0], sizeof p); break;
    case DS_DUP: /* half at one point, a quarter at another, the rest uniform */
      if (u < 0.5) memcpy(p, DUP[0], sizeof p);
      else if (u < 0.75) memcpy(p, DUP[1], sizeof p);
      else p[0] = a, p[1] = b, p[2] = e;
      break;
    default: p[0] = a, p[1] = b, p[2] = e; break;
    }
    rand_dir(&rng, dir);
    for (int k = 0; k < 3; ++k) pw[k] = 0.1 + 2.0 * wl_test_rand(&rng);
    set_photon(s, i, p, dir, pw, wl_test_rand(&rng) < 0.12 ? WL_PHF_DIRECT : WL_PHF_VOLUME, &rng);
  }
  set_bounds(s);
}

static void test_volume_degenerate_sets_match_brute_force(void **state) {
  /* every photon on one plane, on one line (axis, diagonal), at one point; half at one point;
   * tiny n (1, 2, 3, 63, 64, 65): the beam (box, biweight) over the same kinds of segments and
   * the point estimate match a scan of all photons as in the tests above */
  static const dset_case cases[] = {
      {"plane y=0.25", DS_PLANE, 20000}, {"line z", DS_LINE_Z, 20000},
      {"line diagonal", DS_LINE_DIAG, 20000}, {"one point", DS_POINT, 5000},
      {"duplicates", DS_DUP, 20000},     {"uniform n=1", DS_UNIFORM, 1},
      {"uniform n=2", DS_UNIFORM, 2},     {"uniform n=3", DS_UNIFORM, 3},
      {"uniform n=63", DS_UNIFORM, 63},   {"uniform n=64", DS_UNIFORM, 64},
      {"uniform n=65", DS_UNIFORM, 65},
  };
  vdev *d = dev_get(state);
  enum { NB = 1000, NPQ = 300 };
  vq *q = malloc(NB * sizeof *q);
  cl_float4 *out = malloc(2 * NB * sizeof *out);
  assert_true(q && out);
  beam_stats st[2];
  memset(st, 0, sizeof st);
  point_stats ps = {0};
  long found = 0;
  for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ++ci) {
    const dset_case *c = &cases[ci];
    pset s;
    make_dset(&s, c, 0x766f6c0000000100ull + ci);
    cl_mem buf = dev_tree(d, &s);
    uint64_t rng = 0x766f6c0000000200ull + ci;
    uint32_t nb = c->n >= 1000 ? NB : 200;
    for (uint32_t i = 0; i < nb; ++i) q[i] = make_segment(i, &rng);
    for (int bw = 0; bw < 2; ++bw) {
      for (uint32_t i = 0; i < nb; ++i) q[i].f.s[1] = (cl_uint)bw;
      dev_run(d, d->k_beam, buf, s.n, q, nb, 0, out);
      for (uint32_t i = 0; i < nb; ++i) {
        beam_ref R;
        ref_beam(&q[i], &s, NULL, &R);
        uint32_t m = out_count(&out[2 * i]);
        if (m < R.clo || m > R.chi)
          fail_msg("%s segment %u (kind %u): device counts %u photons, reference %u..%u", c->name,
                   i, i % 10u, m, R.clo, R.chi);
        if (!check_sum(out[2 * i].s, bw ? &R.bw : &R.box, R.chi, &st[bw], c->name, i))
          fail_msg("%s segment %u (kind %u, biweight %d): sum outside the reference interval",
                   c->name, i, i % 10u, bw);
        st[bw].borderline += R.clo != R.chi;
        found += m;
      }
    }
    uint32_t npq = c->n >= 1000 ? NPQ : 100;
    point_queries(q, npq, 0x766f6c0000000300ull + ci);
    check_points(d, buf, &s, q, npq, 0, c->name, &ps);
    wl_cl_release(d->cl, &buf, 0);
    set_free(&s);
  }
  assert_true(found > 100000);
  assert_true(ps.skipped <= ps.n / 100u);
  assert_true(ps.full > ps.n / 4u);
  print_message("degenerate sets: %zu sets, %ld photons found by the beams, %ld borderline "
                "segments; worst rel. dev box %.2e (dev/tol %.3f), biweight %.2e (dev/tol "
                "%.3f); %u point queries (%u skipped), worst r^2 rel. dev %.2e, worst sum rel. "
                "dev %.2e\n",
                sizeof cases / sizeof cases[0], found, st[0].borderline, st[0].worst_rel,
                st[0].worst_tol, st[1].worst_rel, st[1].worst_tol, ps.n, ps.skipped,
                ps.worst_r2, ps.worst_rel);
  free(q);
  free(out);
}

#define MARCH_Q 120u
#define MARCH_STEPS 8u

static void test_volume_march_matches_brute_force(void **state) {
  /* 120 segments x 8 steps (jitter, sigma_t, g, k, max_r2 INF or 0.05): the device's march is
   * within the sum over steps of Tr(t_i) (bounds of the brute-force point estimate at x_i)
   * dt, with the k-th distance band widened by the float rounding of x_i */
  mix_fixture *f = mix_get(state);
  vdev *d = &g_dev;
  vq *q = malloc(MARCH_Q * sizeof *q);
  cl_float4 *out = malloc(2 * MARCH_Q * sizeof *out);
  double *d2s = malloc(f->s.n * sizeof *d2s);
  nb *buf = malloc(f->s.n * sizeof *buf);
  assert_true(q && out && d2s && buf);
  uint64_t rng = 0x766f6c0000000004ull;
  static const int ks[3] = {4, 16, 64};
  for (uint32_t i = 0; i < MARCH_Q; ++i) {
    q[i] = make_segment(i, &rng);
    if (i % 10u == 8u) q[i].b.s[3] = q[i].a.s[3] + 0.5f; /* not tiny */
    q[i].e.s[1] = i % 4u == 3u ? 0.05f : INFINITY;
    q[i].e.s[2] = (float)wl_test_rand(&rng);
    q[i].f.s[2] = (cl_uint)ks[i % 3u];
    q[i].f.s[3] = MARCH_STEPS;
  }
  double tdev = dev_run(d, d->k_march, f->buf, f->s.n, q, MARCH_Q, -1, out);
  double t = wl_now(), worst_rel = 0.0, worst_w = 0.0;
  uint32_t skipped = 0, nonzero = 0, tight = 0;
  for (uint32_t i = 0; i < MARCH_Q; ++i) {
    double o[3], dir[3], wo[3], sig[3];
    for (int k = 0; k < 3; ++k) o[k] = q[i].a.s[k], dir[k] = q[i].b.s[k], sig[k] = q[i].c.s[k];
    for (int k = 0; k < 3; ++k) wo[k] = -dir[k];
    norm3(wo);
    double t0 = q[i].a.s[3], t1 = q[i].b.s[3], dt = (t1 - t0) / MARCH_STEPS;
    double jit = q[i].e.s[2], lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    int ok = 1;
    for (uint32_t j = 0; j < MARCH_STEPS && ok; ++j) {
      double ti = fmin(t0 + (j + jit) * dt, t1), x[3];
      for (int k = 0; k < 3; ++k) x[k] = o[k] + ti * dir[k];
      /* float x_i: t_i to ~3 ulps of |t0| + |t_i|, then o + t d to 2 ulps per coordinate */
      double dx = 8.0 * U * (maxabs3(o) + fabs(t0) + 2.0 * fabs(ti)) + 1e-30;
      knn_ref R;
      ref_knn(&f->s, x, wo, (int)q[i].f.s[2], q[i].e.s[1], q[i].e.s[0], q[i].f.s[0], dx, d2s,
              buf, &R);
      if (!R.ok) {
        ok = 0;
        break;
      }
      double elo[3], ehi[3];
      knn_estimate(&R, R.Dlo, R.Dhi, elo, ehi);
      for (int c = 0; c < 3; ++c) {
        double tr = sig[c] > 0.0 ? exp(-sig[c] * ti) : 1.0;
        double etr = sig[c] * 8.0 * U * (fabs(t0) + fabs(ti)) + 4.0 * U;
        lo[c] += elo[c] * tr * (1.0 - etr) * dt;
        hi[c] += ehi[c] * tr * (1.0 + etr) * dt;
      }
    }
    if (!ok) {
      ++skipped;
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      double v = out[2 * i].s[c];
      double e = (MARCH_STEPS + 4.0) * U; /* the float sum over the steps */
      double slo = lo[c] * (1.0 - e), shi = hi[c] * (1.0 + e);
      if (!(v >= slo && v <= shi) || !isfinite(v))
        fail_msg("march %u channel %d: device %.9g not in [%.9g, %.9g]", i, c, v, slo, shi);
      if (hi[c] > 0.0) {
        ++nonzero;
        if (hi[c] - lo[c] <= 1e-3 * hi[c]) { /* no ties at the k-th neighbour */
          ++tight;
          worst_rel = fmax(worst_rel, fabs(v - 0.5 * (lo[c] + hi[c])) / (0.5 * (lo[c] + hi[c])));
          worst_w = fmax(worst_w, (hi[c] - lo[c]) / hi[c]);
        }
      }
    }
  }
  assert_true(skipped <= MARCH_Q / 20u);
  assert_true(nonzero > MARCH_Q);
  assert_true(tight > MARCH_Q);
  print_message("march: %u segments x %u steps, device %.3f s, brute force %.2f s, %u skipped; "
                "%u of %u channel sums without ties: interval width <= %.2e, worst rel. dev "
                "from its centre %.2e\n",
                MARCH_Q, MARCH_STEPS, tdev, wl_now() - t, skipped, tight, nonzero, worst_w,
                worst_rel);
  free(q);
  free(out);
  free(d2s);
  free(buf);
}

/* ---- statistics on a uniform cloud ---- */

/* int_a^b e^{-s t} dt */
static double int_exp(double s, double a, double b) {
  return s > 0.0 ? (exp(-s * a) - exp(-s * b)) / s : b - a;
}

static void test_volume_estimates_uniform_cloud(void **state) {
  /* N = 2*10^5 photons uniform in [-1,1]^3 (V = 8), power phi, isotropic, g = 0:
   * L_s = N phi / (4 pi V). Beam (box, biweight) over 144 disjoint segments of length 1.2 with
   * sigma_t (0, 0.8, 2): sum within Z_TOL se of N M (phi/4pi) int Tr / V, se from the binomial
   * counts; point (k = 64) at 512 grid points and the march (6 steps 0.2 apart on 36 lines)
   * within Z_TOL se of k/(k-1) L_s (the k-th neighbour's volume fraction is Beta(k, N-k+1)) */
  vdev *d = dev_get(state);
  const uint32_t N = 200000;
  const double V = 8.0, phi[3] = {1.0, 0.5, 0.25}, sig[3] = {0.0, 0.8, 2.0};
  pset s;
  make_uniform(&s, N, 0x766f6c0000000005ull, phi, NULL);
  cl_mem buf = dev_tree(d, &s);
  /* beam */
  const double r = 0.04, t0 = 0.3, t1 = 1.5;
  enum { NL = 12 };
  const uint32_t M = NL * NL;
  vq q[NL * NL];
  cl_float4 out[2 * NL * NL];
  for (int a = 0; a < NL; ++a)
    for (int b = 0; b < NL; ++b) {
      double o[3] = {-0.9, -0.55 + 0.1 * a, -0.55 + 0.1 * b}, dir[3] = {1, 0, 0};
      q[a * NL + b] = mkq(o, dir, t0, t1, sig, r, 0.0, WL_PHF_VOLUME);
    }
  double worst_z = 0.0;
  for (int bw = 0; bw < 2; ++bw) {
    for (uint32_t i = 0; i < M; ++i) q[i].f.s[1] = (cl_uint)bw;
    dev_run(d, d->k_beam, buf, N, q, M, 0, out);
    double kappa = bw ? 9.0 / (5.0 * PI * r * r) : 1.0 / (PI * r * r); /* int K^2 dA */
    for (int c = 0; c < 3; ++c) {
      double cc = phi[c] / (4.0 * PI), S = 0.0;
      for (uint32_t i = 0; i < M; ++i) S += out[2 * i].s[c];
      double Ew = M * cc * int_exp(sig[c], t0, t1) / V;
      double Ew2 = M * cc * cc * kappa * int_exp(2.0 * sig[c], t0, t1) / V;
      double E = N * Ew, se = sqrt(N * (Ew2 - Ew * Ew)), z = (S - E) / se;
      worst_z = fmax(worst_z, fabs(z));
      print_message("uniform beam %s ch %d: %.6g expected %.6g +- %.2g (z %.2f)\n",
                    bw ? "biweight" : "box", c, S, E, se, z);
      if (!(fabs(z) <= Z_TOL))
        fail_msg("beam %s channel %d: z = %.2f", bw ? "biweight" : "box", c, z);
    }
  }
  /* point: 8^3 grid points 0.2 apart in [-0.7, 0.7]^3, k = 64 */
  const int k = 64;
  enum { NP = 8 };
  vq qp[NP * NP * NP];
  cl_float4 op[2 * NP * NP * NP];
  const uint32_t MP = NP * NP * NP;
  uint64_t rng = 0x766f6c0000000006ull;
  for (int a = 0; a < NP; ++a)
    for (int b = 0; b < NP; ++b)
      for (int e = 0; e < NP; ++e) {
        double x[3] = {-0.7 + 0.2 * a, -0.7 + 0.2 * b, -0.7 + 0.2 * e}, dir[3];
        rand_dir(&rng, dir);
        vq *p = &qp[(a * NP + b) * NP + e];
        *p = mkq(x, dir, 0, 0, sig, 0, 0.0, WL_PHF_VOLUME);
        p->f.s[2] = (cl_uint)k;
      }
  dev_run(d, d->k_point, buf, N, qp, MP, 0, op);
  /* estimate = k c / (V B), B ~ Beta(k, N-k+1): E[1/B] = N/(k-1),
   * E[1/B^2] = N(N-1)/((k-1)(k-2)) */
  double EiB = (double)N / (k - 1), EiB2 = (double)N * (N - 1) / ((double)(k - 1) * (k - 2));
  for (int c = 0; c < 3; ++c) {
    double cc = phi[c] / (4.0 * PI), S = 0.0, a = k * cc / V;
    for (uint32_t i = 0; i < MP; ++i) {
      assert_int_equal(out_count(&op[2 * i]), k);
      S += op[2 * i].s[c];
    }
    double E = MP * a * EiB, se = sqrt(MP * a * a * (EiB2 - EiB * EiB)), z = (S - E) / se;
    worst_z = fmax(worst_z, fabs(z));
    print_message("uniform point ch %d: mean %.6g, k/(k-1) L_s = %.6g +- %.2g (z %.2f)\n", c,
                  S / MP, E / MP, se / MP, z);
    if (!(fabs(z) <= Z_TOL)) fail_msg("point channel %d: z = %.2f", c, z);
  }
  /* march: 36 lines y, z in {-0.5 .. 0.5} step 0.2, t in [0.3, 1.5] from x = -0.9, 6 steps,
   * jitter 0.5: points x = -0.5 .. 0.5 step 0.2 (disjoint k-NN balls) */
  enum { NM = 6 };
  vq qm[NM * NM];
  cl_float4 om[2 * NM * NM];
  for (int a = 0; a < NM; ++a)
    for (int b = 0; b < NM; ++b) {
      double o[3] = {-0.9, -0.5 + 0.2 * a, -0.5 + 0.2 * b}, dir[3] = {1, 0, 0};
      vq *p = &qm[a * NM + b];
      *p = mkq(o, dir, t0, t1, sig, 0, 0.0, WL_PHF_VOLUME);
      p->e.s[2] = 0.5f;
      p->f.s[2] = (cl_uint)k;
      p->f.s[3] = 6;
    }
  dev_run(d, d->k_march, buf, N, qm, NM * NM, -1, om);
  for (int c = 0; c < 3; ++c) {
    double cc = phi[c] / (4.0 * PI), S = 0.0, a = k * cc / V, dt = (t1 - t0) / 6.0;
    double w1 = 0.0, w2 = 0.0;
    for (int j = 0; j < 6; ++j) {
      double tr = exp(-sig[c] * (t0 + (j + 0.5) * dt));
      w1 += tr * dt, w2 += tr * tr * dt * dt;
    }
    for (int i = 0; i < NM * NM; ++i) S += om[2 * i].s[c];
    double E = NM * NM * w1 * a * EiB, se = sqrt(NM * NM * w2 * a * a * (EiB2 - EiB * EiB));
    double z = (S - E) / se;
    worst_z = fmax(worst_z, fabs(z));
    print_message("uniform march ch %d: %.6g expected %.6g +- %.2g (z %.2f)\n", c, S, E, se, z);
    if (!(fabs(z) <= Z_TOL)) fail_msg("march channel %d: z = %.2f", c, z);
  }
  print_message("uniform cloud: worst |z| %.2f of 15 checks\n", worst_z);
  wl_cl_release(d->cl, &buf, 0);
  set_free(&s);
}

static void test_volume_phase_scales_exactly(void **state) {
  /* 2*10^4 photons all travelling along u: for camera rays at angle theta (0 .. pi) between
   * u and -d, the estimate with g (0.9, -0.5) over the one with g = 0 is 4 pi p_g(theta)
   * (textbook HG at the decoded u) for the box and biweight beam, the point estimate and the
   * march, to float precision */
  vdev *d = dev_get(state);
  double u[3] = {0.3, -0.5, 0.8}, e[3] = {0.8, 0.0, -0.3}, pw[3] = {1.0, 2.0, 3.0};
  norm3(u);
  norm3(e); /* e is perpendicular to u */
  pset s;
  make_uniform(&s, 20000, 0x766f6c0000000007ull, pw, u);
  const double *ud = s.dir[0]; /* every photon carries the same packed direction */
  cl_mem buf = dev_tree(d, &s);
  static const double th[6] = {0.0, 0.05, 0.5, PI / 2, 2.5, PI};
  static const double gs[3] = {0.0, 0.9, -0.5};
  enum { NQ = 6 * 3 };
  vq q[NQ];
  cl_float4 ob[2][2 * NQ], op[2 * NQ], om[2 * NQ];
  const double z3[3] = {0, 0, 0}, sg[3] = {0.3, 0.0, 1.0};
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 3; ++b) {
      double w[3], dir[3], o[3];
      for (int k = 0; k < 3; ++k) w[k] = cos(th[a]) * u[k] + sin(th[a]) * e[k];
      for (int k = 0; k < 3; ++k) dir[k] = -w[k], o[k] = 0.6 * w[k];
      vq *p = &q[a * 3 + b];
      *p = mkq(o, dir, 0.0, 1.2, b == 2 ? sg : z3, 0.1, gs[b], WL_PHF_VOLUME);
      p->f.s[2] = 64;
      p->f.s[3] = 4;
    }
  for (int bw = 0; bw < 2; ++bw) {
    for (int i = 0; i < NQ; ++i) q[i].f.s[1] = (cl_uint)bw;
    dev_run(d, d->k_beam, buf, s.n, q, NQ, 0, ob[bw]);
  }
  vq qx[NQ]; /* the point estimate at the segments' midpoint (the origin) */
  for (int i = 0; i < NQ; ++i) {
    qx[i] = q[i];
    for (int k = 0; k < 3; ++k) qx[i].a.s[k] = 0.0f;
  }
  dev_run(d, d->k_point, buf, s.n, qx, NQ, 0, op);
  dev_run(d, d->k_march, buf, s.n, q, NQ, -1, om);
  double worst = 0.0;
  for (int a = 0; a < 6; ++a)
    for (int b = 1; b < 3; ++b) {
      const vq *p = &q[a * 3 + b];
      double wo[3] = {-p->b.s[0], -p->b.s[1], -p->b.s[2]};
      norm3(wo);
      double want = 4.0 * PI * hg_cos(dot3(ud, wo), gs[b]);
      const cl_float4 *num[4] = {&ob[0][2 * (a * 3 + b)], &ob[1][2 * (a * 3 + b)],
                                 &op[2 * (a * 3 + b)], &om[2 * (a * 3 + b)]};
      const cl_float4 *den[4] = {&ob[0][2 * a * 3], &ob[1][2 * a * 3], &op[2 * a * 3],
                                 &om[2 * a * 3]};
      static const char *names[4] = {"beam box", "beam biweight", "point", "march"};
      for (int e4 = 0; e4 < 4; ++e4) {
        uint32_t m = e4 < 3 ? out_count(den[e4]) : 4 * 64; /* float terms summed */
        if (e4 < 3) assert_true(m >= 20 && out_count(num[e4]) == m); /* the same photons */
        for (int c = 0; c < 3; ++c) {
          /* g = -0.5 had sigma_t (0.3, 0, 1) against 0: the beams and the march compare in
           * the sigma_t = 0 channel only (the point estimate has no sigma_t) */
          if (b == 2 && e4 != 2 && c != 1) continue;
          double got = num[e4]->s[c] / den[e4]->s[c];
          double tol = 2.0 * HG_REL + 2.0 * (m + 4.0) * U;
          worst = fmax(worst, fabs(got / want - 1.0));
          if (!(fabs(got / want - 1.0) <= tol))
            fail_msg("%s theta %.3f g %.1f channel %d: ratio %.9g, 4 pi p = %.9g", names[e4],
                     th[a], gs[b], c, got, want);
        }
      }
    }
  print_message("phase scaling: worst |ratio / (4 pi p) - 1| = %.2e (g 0.9 at theta 0: 4 pi p "
                "= %.1f)\n",
                worst, 4.0 * PI * hg_cos(1.0, 0.9));
  wl_cl_release(d->cl, &buf, 0);
  set_free(&s);
}

/* ---- piece boundaries and edge cases ---- */

static void test_volume_pieces_count_once(void **state) {
  /* 4000 photons exactly on the plane y = 0.25, a segment along +y from y = -0.75 with
   * r = 1/16 (pieces of 8 r = 0.5): t_p = 1 exactly for all of them. [0, 2] (a piece boundary
   * at t = 1), [0, 1] (t1 closed) and [1, 2] count each photon within r once; [0, 1 - ulp]
   * and [1 + ulp, 2] none; the sum is the same each time */
  vdev *d = dev_get(state);
  pset s;
  const uint32_t n = 4000;
  set_alloc(&s, n);
  uint64_t rng = 0x766f6c0000000008ull;
  for (uint32_t i = 0; i < n; ++i) {
    double p[3] = {0.1 + 0.3 * (wl_test_rand(&rng) - 0.5), PLANE_Y,
                   0.2 + 0.3 * (wl_test_rand(&rng) - 0.5)};
    double dir[3], pw[3] = {1, 1, 1};
    rand_dir(&rng, dir);
    set_photon(&s, i, p, dir, pw, WL_PHF_VOLUME, &rng);
  }
  set_bounds(&s);
  cl_mem buf = dev_tree(d, &s);
  const double o[3] = {0.1, -0.75, 0.2}, dir[3] = {0, 1, 0}, z3[3] = {0, 0, 0};
  const double r = 0.0625;
  float one_m = nextafterf(1.0f, 0.0f), one_p = nextafterf(1.0f, 2.0f);
  const float t0s[6] = {0.0f, 0.0f, 1.0f, 0.0f, one_p, 0.5f};
  const float t1s[6] = {2.0f, 1.0f, 2.0f, one_m, 2.0f, 1.0f};
  vq q[12];
  cl_float4 out[24];
  for (int i = 0; i < 12; ++i) {
    q[i] = mkq(o, dir, 0, 0, z3, r, 0.0, WL_PHF_VOLUME);
    q[i].a.s[3] = t0s[i % 6], q[i].b.s[3] = t1s[i % 6];
    q[i].f.s[1] = (cl_uint)(i / 6);
  }
  dev_run(d, d->k_beam, buf, n, q, 12, 0, out);
  /* the reference count (distance only; t_p = 1 exactly, so no t band) */
  uint32_t lo = 0, hi = 0;
  for (uint32_t i = 0; i < n; ++i) {
    double dx = s.ph[i].pos.s[0] - o[0], dz = s.ph[i].pos.s[2] - o[2];
    double sp = sqrt(dx * dx + dz * dz), b = BAND_REL * r + 16.0 * U;
    lo += sp < r - b, hi += sp <= r + b;
  }
  assert_true(lo > 100);
  for (int i = 0; i < 12; ++i) {
    uint32_t m = out_count(&out[2 * i]);
    int want = i % 6 < 3 || i % 6 == 5; /* [0,2], [0,1], [1,2], [0.5,1] */
    if (want ? (m < lo || m > hi) : m != 0)
      fail_msg("segment [%g, %g] (biweight %d): %u photons, want %s %u..%u", (double)t0s[i % 6],
               (double)t1s[i % 6], i / 6, m, want ? "" : "0, not", lo, hi);
    if (want && i % 6) /* the same photons: the same sum, to float rounding */
      for (int c = 0; c < 3; ++c)
        assert_float_equal(out[2 * i].s[c], out[2 * (i - i % 6)].s[c],
                           (m + 2) * U * out[2 * (i - i % 6)].s[c] * 2.0);
  }
  wl_cl_release(d->cl, &buf, 0);
  set_free(&s);
}

static int finite_zero(const cl_float4 *v) {
  return v->s[0] == 0.0f && v->s[1] == 0.0f && v->s[2] == 0.0f;
}

static void test_volume_degenerate_inputs(void **state) {
  /* n = 0; r = 0, r < 0, r = 1e-30; t1 == t0, t1 < t0; k = 0; steps = 0; max_r2 = 0 at a
   * duplicate point (r^2 = 0): all give exactly 0 (no NaN, no INF). sigma_t = 1e4 with every
   * photon at t_p > 0.4: 0 in those channels, the sigma_t = 0 channel unchanged */
  vdev *d = dev_get(state);
  mix_fixture *f = mix_get(state);
  pset empty;
  set_alloc(&empty, 0);
  set_bounds(&empty);
  cl_mem b0 = dev_tree(d, &empty);
  const double o[3] = {0.1, 0.2, -0.3}, dir[3] = {0.3, 0.4, 0.5}, sg[3] = {0.5, 0.0, 2.0};
  enum { NE = 10 };
  vq q[NE];
  cl_float4 out[2 * NE];
  for (int i = 0; i < NE; ++i) q[i] = mkq(o, dir, 0.0, 1.0, sg, 0.05, 0.9, WL_PHF_VOLUME);
  q[1].c.s[3] = 0.0f;          /* r = 0 */
  q[2].c.s[3] = -0.1f;         /* r < 0 */
  q[3].c.s[3] = 1e-30f;        /* 1/(pi r^2) overflows */
  q[4].b.s[3] = q[4].a.s[3];   /* t1 == t0 */
  q[5].a.s[3] = 0.7f, q[5].b.s[3] = 0.2f; /* t1 < t0 */
  q[6].f.s[2] = 0;             /* k = 0 (point, march) */
  q[7].f.s[3] = 0;             /* steps = 0 (march) */
  for (int k = 0; k < 3; ++k) q[8].a.s[k] = (float)DUP[0][k];
  q[8].e.s[1] = 0.0f;          /* point at a duplicate with max_r2 = 0: r^2 = 0 */
  q[9].b.s[3] = INFINITY;      /* march with t1 = INF: 0 */
  /* n = 0: everything 0 */
  for (int api = 0; api < 2; ++api) {
    for (int bw = 0; bw < 2; ++bw) {
      for (int i = 0; i < NE; ++i) q[i].f.s[1] = (cl_uint)bw;
      dev_run(d, d->k_beam, b0, 0, q, NE, api, out);
      for (int i = 0; i < NE; ++i) assert_true(finite_zero(&out[2 * i]));
    }
    dev_run(d, d->k_point, b0, 0, q, NE, api, out);
    for (int i = 0; i < NE; ++i) assert_true(finite_zero(&out[2 * i]));
  }
  dev_run(d, d->k_march, b0, 0, q, NE, -1, out);
  for (int i = 0; i < NE; ++i) assert_true(finite_zero(&out[2 * i]));
  /* the mixed set: the degenerate ones are 0, the normal one (0) is not */
  for (int bw = 0; bw < 2; ++bw) {
    for (int i = 0; i < NE; ++i) q[i].f.s[1] = (cl_uint)bw;
    dev_run(d, d->k_beam, f->buf, f->s.n, q, NE, 0, out);
    assert_true(out_count(&out[0]) > 0 && out[0].s[0] > 0.0f);
    for (int i = 1; i <= 5; ++i) {
      if (!finite_zero(&out[2 * i]) || out_count(&out[2 * i]) != 0)
        fail_msg("beam degenerate case %d: (%g %g %g) count %u", i, out[2 * i].s[0],
                 out[2 * i].s[1], out[2 * i].s[2], out_count(&out[2 * i]));
    }
  }
  dev_run(d, d->k_point, f->buf, f->s.n, q, NE, 0, out);
  assert_true(out[0].s[0] > 0.0f && isfinite(out[0].s[0]));
  assert_true(finite_zero(&out[2 * 6]) && out_count(&out[2 * 6]) == 0); /* k = 0 */
  assert_true(out_count(&out[2 * 8]) > 0);   /* photons at distance 0 were found ... */
  assert_true(out[2 * 8 + 1].s[0] == 0.0f);  /* ... r^2 = 0 ... */
  assert_true(finite_zero(&out[2 * 8]));     /* ... and no volume: 0, not INF */
  dev_run(d, d->k_march, f->buf, f->s.n, q, NE, -1, out);
  assert_true(out[0].s[0] > 0.0f && isfinite(out[0].s[2]));
  for (int i = 4; i <= 9; ++i)
    if (i != 8 && !finite_zero(&out[2 * i]))
      fail_msg("march degenerate case %d: (%g %g %g)", i, out[2 * i].s[0], out[2 * i].s[1],
               out[2 * i].s[2]);
  /* sigma_t = 1e4 in two channels, from 0.5 m outside the cloud's bounds */
  const double oo[3] = {-1.5, 0.1, 0.2}, dx[3] = {1, 0, 0}, big[3] = {1e4, 0.0, 1e4};
  vq h[2] = {mkq(oo, dx, 0.0, 3.0, big, 0.1, 0.0, WL_PHF_VOLUME),
             mkq(oo, dx, 0.0, 3.0, big, 0.1, 0.0, WL_PHF_VOLUME)};
  h[1].f.s[1] = 1;
  cl_float4 oh[4];
  dev_run(d, d->k_beam, f->buf, f->s.n, h, 2, 0, oh);
  for (int i = 0; i < 2; ++i) {
    beam_ref R;
    ref_beam(&h[i], &f->s, &f->g, &R);
    beam_stats st = {0};
    assert_true(oh[2 * i].s[0] == 0.0f && oh[2 * i].s[2] == 0.0f && oh[2 * i].s[1] > 0.0f);
    assert_true(out_count(&oh[2 * i]) >= R.clo && out_count(&oh[2 * i]) <= R.chi);
    assert_true(check_sum(oh[2 * i].s, i ? &R.bw : &R.box, R.chi, &st, "sigma_t 1e4", 0));
  }
  wl_cl_release(d->cl, &b0, 0);
  set_free(&empty);
}

static void test_volume_long_segments(void **state) {
  /* segments of 1e6 m from inside the cloud (64 pieces of 15.6 km): the same as the
   * reference clipped to the cloud, in bounded time; t1 = INF gives the same count and sum
   * as 1e6; the march over 1e6 m is finite */
  mix_fixture *f = mix_get(state);
  vdev *d = &g_dev;
  enum { NL = 8 };
  vq q[2 * NL];
  cl_float4 out[4 * NL];
  uint64_t rng = 0x766f6c0000000009ull;
  for (int i = 0; i < NL; ++i) {
    double o[3], dir[3], sg[3] = {0.0, 0.3, 1.0};
    rand_in(&rng, o, 0.8);
    rand_dir(&rng, dir);
    if (i == 0) dir[0] = 1, dir[1] = dir[2] = 0; /* axis-aligned */
    q[i] = mkq(o, dir, 0.1 * i, 1e6, sg, i % 2 ? 0.02 : 0.1, GS[i % 3], WL_PHF_VOLUME);
    q[i].f.s[1] = (cl_uint)(i / 4);
    q[NL + i] = q[i];
    q[NL + i].b.s[3] = INFINITY;
  }
  double t = dev_run(d, d->k_beam, f->buf, f->s.n, q, 2 * NL, 0, out);
  beam_stats st = {0};
  uint32_t total = 0;
  for (int i = 0; i < NL; ++i) {
    beam_ref R;
    ref_beam(&q[i], &f->s, &f->g, &R);
    uint32_t m = out_count(&out[2 * i]);
    if (m < R.clo || m > R.chi)
      fail_msg("1e6 m segment %d: %u photons, reference %u..%u", i, m, R.clo, R.chi);
    assert_true(check_sum(out[2 * i].s, q[i].f.s[1] ? &R.bw : &R.box, R.chi, &st, "1e6 m", i));
    total += m;
    assert_int_equal(out_count(&out[2 * (NL + i)]), m);
    for (int c = 0; c < 3; ++c)
      assert_float_equal(out[2 * (NL + i)].s[c], out[2 * i].s[c],
                         (m + 2) * U * out[2 * i].s[c] * 2.0);
  }
  assert_true(total > 10u * NL);
  assert_true(t < 30.0);
  for (int i = 0; i < NL; ++i) q[i].f.s[3] = 16, q[i].e.s[1] = 0.01f;
  cl_float4 om[2 * NL];
  dev_run(d, d->k_march, f->buf, f->s.n, q, NL, -1, om);
  for (int i = 0; i < NL; ++i)
    for (int c = 0; c < 3; ++c) assert_true(isfinite(om[2 * i].s[c]) && om[2 * i].s[c] >= 0.0f);
  print_message("long segments: %d beams of 1e6 m and %d of t1 = INF in %.3f s (device)\n", NL, NL,
                t);
}

static int group_teardown(void **state) {
  mix_release();
  dev_release();
  return wl_test_cl_teardown(state);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_volume_degenerate_inputs),
      cmocka_unit_test(test_volume_pieces_count_once),
      cmocka_unit_test(test_volume_phase_scales_exactly),
      cmocka_unit_test(test_volume_estimates_uniform_cloud),
      cmocka_unit_test(test_volume_beam_box_matches_brute_force),
      cmocka_unit_test(test_volume_beam_biweight_matches_brute_force),
      cmocka_unit_test(test_volume_point_matches_brute_force_knn),
      cmocka_unit_test(test_volume_degenerate_sets_match_brute_force),
      cmocka_unit_test(test_volume_march_matches_brute_force),
      cmocka_unit_test(test_volume_long_segments),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  return cmocka_run_group_tests_name("volume", tests, wl_test_cl_setup, group_teardown);
}
