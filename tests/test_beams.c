/* test_beams.c: photon beams (issue 24). The beam x beam estimate of kernels/shared/beams.h
 * (through kernels/tests/beams_test.cl) against references computed in double on the host,
 * independently of beams.h:
 *
 *  - layout of wl_beam and wl_beam_params, host vs device;
 *  - the estimate over plain beam arrays against a brute-force sum in double of
 *    k_r(u) / sin(theta) sigma_s p Phi e^{-sigma_t (t_b + s_c)} over every beam: random sets
 *    (positions, directions, lengths 0 to 10 m, radii 0.01 to 0.3 m, two media, depths 0-4),
 *    parallel beams seen across, along and 1e-5, 2e-5 and 1e-3 rad off their direction, a
 *    star of beams
 *    through one point; random segments, some of length 0 and +INF; box and biweight kernels;
 *    g 0, 0.9, -0.5; a chromatic sigma_t;
 *  - statistics: beams with uniform random starts and isotropic directions around a camera
 *    segment (the expected estimate is the closed form
 *    sigma_s (N Phi / V) (1 - e^{-sigma_t l}) / sigma_t (1 - e^{-sigma_t s1}) / sigma_t
 *    times the phase function's share outside the near-parallel cones, / 4 pi), within
 *    Z_TOL standard errors over independent trials.
 *
 * Borderline beams. In float, u carries errors of a few ulps of |a - o|, s_c and t_b of
 * |a - o| / sin (beams.h, "Accuracy"): beams within twice that of a boundary (the radius, the
 * segments' ends, the near-parallel floor) may go either way, so the reference keeps a strict
 * sum (certainly counted) and a borderline one, and the device's count must lie in
 * [strict, strict + borderline] and its sum in [strict - tol, strict + borderline + tol],
 * tol the sum of per-term bounds (HG: HG_REL; 1/sin: 32 ulps; the exponent's error
 * sigma_t (ds + dt); the biweight's slope times du) plus m ulps of the sum of m terms.
 * WL_TEST_FILTER=<cmocka pattern> runs a subset.
 */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "beams.h"
#include "media.h"

#define PI 3.14159265358979323846
#define U 5.9604644775390625e-8 /* 2^-24: float unit roundoff */
#define Z_TOL 4.5
#define HG_REL (200.0 * U) /* float HG, |g| <= 0.9 (test_volume.c derives it) */
#define MIN_SIN 1e-5       /* BEAM_MIN_SIN of beams.h */
#define KB_SLOPE 1.4433757 /* max |dk/du| r^2 of the biweight: (15/16) 8 / (3 sqrt 3) */

/* ---- small host helpers ---- */

static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static void cross3(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
static double len3(const double a[3]) { return sqrt(dot3(a, a)); }

static void rand_dir(uint64_t *rng, double d[3]) {
  double z = 2.0 * wl_test_rand(rng) - 1.0, a = 2.0 * PI * wl_test_rand(rng);
  double r = sqrt(fmax(0.0, 1.0 - z * z));
  d[0] = r * cos(a), d[1] = r * sin(a), d[2] = z;
}

/* Henyey-Greenstein between unit propagation directions din -> dout, in the cancellation-free
 * form 1 + g^2 - 2 g cos = (1 - a)^2 + a |dout - s din|^2 (a = |g|, s = sign g). */
static double hg_dirs(const double din[3], const double dout[3], double g) {
  double a = fabs(g), s = g < 0.0 ? -1.0 : 1.0, q = 0.0;
  for (int k = 0; k < 3; ++k) q += (dout[k] - s * din[k]) * (dout[k] - s * din[k]);
  double den = (1.0 - a) * (1.0 - a) + a * q;
  return (1.0 - a) * (1.0 + a) / (4.0 * PI * den * sqrt(den));
}

static double f2d(float x) { return (double)x; }

static uint32_t beam_bits_of(const wl_beam *b) { return wl_test_f2u(b->power.s[3]); }

/* ---- the reference term of one beam ---- */

typedef struct {
  double v[3], err[3]; /* the term without sigma_s, and a bound on the device's error */
  int in, border;      /* certainly counted / may go either way (neither: certainly not) */
} ref_term;

/* A condition with margin m (> 0: holds) and rounding band b: 1 holds, 0 fails, -1 borderline. */
static int cond(double m, double b) { return m > b ? 1 : (m < -b ? 0 : -1); }

/* The term of beam b for the segment o + s d, s in [0, s1] (o, d as the device sees them),
 * medium index `medium` and depth limit dl, sigma_t st, g, the kernel. */
static void beam_ref(const wl_beam *b, const double o[3], const double d[3], double s1,
                     uint32_t medium, uint32_t dl, const double st[3], double g, int biweight,
                     ref_term *t) {
  memset(t, 0, sizeof *t);
  uint32_t bits = beam_bits_of(b);
  if ((bits & WL_BEAM_MEDIUM_MASK) != medium ||
      ((bits >> WL_BEAM_DEPTH_SHIFT) & WL_BEAM_DEPTH_MASK) >= dl)
    return;
  double a[3], w[3], delta[3], n[3], dw[3], dd[3];
  for (int k = 0; k < 3; ++k) {
    a[k] = f2d(b->org_len.s[k]);
    w[k] = f2d(b->dir_r.s[k]);
    delta[k] = a[k] - o[k];
  }
  const double len = f2d(b->org_len.s[3]), r = f2d(b->dir_r.s[3]);
  if (!(len >= 0.0)) return;
  cross3(d, w, n);
  const double n2 = dot3(n, n), sn = sqrt(n2);
  if (!(sn > 0.5 * MIN_SIN)) return; /* certainly below the floor (its band is 16 ulps) */
  cross3(delta, w, dw);
  cross3(delta, d, dd);
  const double sc = dot3(dw, n) / n2, tb = dot3(dd, n) / n2, u = dot3(delta, n) / sn;
  const double ad = len3(delta), ao = len3(o), aa = len3(a);
  /* the device's n carries a few ulps of relative error at any angle (beams.h), and so do
   * w x n and d x n; |w| = |d| = 1 up to an ulp */
  const double du = 8.0 * U * (ao + aa + ad);
  const double ds = 16.0 * U * (ad + ao + aa) / sn + 16.0 * U * fabs(sc);
  const double dt = 16.0 * U * (ad + ao + aa) / sn + 16.0 * U * fabs(tb);
  int c[6] = {cond(sn - MIN_SIN, 16.0 * U * sn + 4.0 * U), cond(r - fabs(u), 2.0 * du + 4.0 * U * r),
              cond(sc, 2.0 * ds), isinf(s1) ? 1 : cond(s1 - sc, 2.0 * ds + U * s1),
              cond(tb, 2.0 * dt), cond(len - tb, 2.0 * dt + U * len)};
  int any_border = 0;
  for (int k = 0; k < 6; ++k) {
    if (c[k] == 0) return;
    any_border |= c[k] < 0;
  }
  const double x = fabs(u) / r;
  const double kern = x >= 1.0 ? 0.0
                      : biweight ? (15.0 / 16.0) * (1.0 - x * x) * (1.0 - x * x) / r
                                 : 0.5 / r;
  const double mdir[3] = {-d[0], -d[1], -d[2]};
  const double p = hg_dirs(w, mdir, g);
  for (int k = 0; k < 3; ++k) {
    const double tr = exp(-st[k] * (tb + sc)), phi = f2d(b->power.s[k]);
    const double base = p * phi * tr / sn;
    t->v[k] = kern * base;
    const double rel = HG_REL + 32.0 * U + st[k] * (ds + dt) +
                       4.0 * U * (1.0 + st[k] * (tb + sc));
    t->err[k] = t->v[k] * rel + (biweight ? KB_SLOPE / (r * r) * du : 2.0 * U / r) * base;
  }
  t->in = !any_border;
  t->border = any_border;
}

/* ---- queries ---- */

typedef struct {
  double o[3], d[3], s1; /* as the device sees them (rounded to float) */
  uint32_t medium, dl, biweight, first, count;
} query;

static void query_pack(const query *q, cl_float4 *out) {
  for (int k = 0; k < 3; ++k) {
    out[0].s[k] = (float)q->o[k];
    out[1].s[k] = (float)q->d[k];
  }
  out[0].s[3] = (float)q->s1;
  out[1].s[3] = wl_test_u2f(q->first);
  const uint32_t u4[4] = {q->medium, q->dl, q->biweight, q->count};
  for (int k = 0; k < 4; ++k) out[2].s[k] = wl_test_u2f(u4[k]);
}

/* x rounded to float. Through a volatile: gcc 12.2 at -O2 vectorises the plain
 * (double)(float) round trip of query_round's loop into one that does not round (found by the
 * check in make_queries: 3000 of 4500 components kept their double bits). */
static double round_f(double x) {
  volatile float f = (float)x;
  return (double)f;
}

/* q with o, d, s1 rounded to float (as the device reads them) */
static void query_round(query *q) {
  for (int k = 0; k < 3; ++k) {
    q->o[k] = round_f(q->o[k]);
    q->d[k] = round_f(q->d[k]);
  }
  q->s1 = round_f(q->s1);
}

/* Runs t_beam_sum_all for nq queries on the beams; out[i] = (estimate, count bits). */
static void run_sum_all(wl_cl *cl, const wl_beam *beams, size_t nb, const wl_medium *m,
                        const query *qs, uint32_t nq, cl_float4 *out) {
  cl_kernel k = wl_test_kernel(cl, "tests/beams_test.cl", "t_beam_sum_all");
  cl_float4 *qb = calloc(3 * (size_t)nq, sizeof *qb);
  assert_non_null(qb);
  for (uint32_t i = 0; i < nq; ++i) query_pack(&qs[i], qb + 3 * (size_t)i);
  cl_mem bb = wl_test_buffer(cl, (nb ? nb : 1) * sizeof *beams, nb ? beams : NULL);
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m);
  cl_mem bq = wl_test_buffer(cl, 3 * (size_t)nq * sizeof *qb, qb);
  cl_mem bo = wl_test_buffer(cl, (size_t)nq * sizeof *out, NULL);
  assert_int_equal(wl_cl_args(k, 5, WL_ARG(bb), WL_ARG(bm), WL_ARG(bq), WL_ARG(nq), WL_ARG(bo)),
                   CL_SUCCESS);
  wl_test_run(cl, k, nq);
  wl_test_read(cl, bo, (size_t)nq * sizeof *out, out);
  cl_mem *bs[4] = {&bb, &bm, &bq, &bo};
  for (int i = 0; i < 4; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(k);
  free(qb);
}

/* Builds the beams' tree and runs t_beam_gather for nq queries; out as run_sum_all's. */
static void run_gather(wl_cl *cl, const wl_beam *beams, size_t nb, const wl_medium *m,
                       const query *qs, uint32_t nq, cl_float4 *out) {
  wl_beam_tree t;
  assert_int_equal(wl_beam_tree_build(beams, nb, &t), 0);
  assert_true(t.count >= nb && t.count % 4 == 0 && t.real == nb);
  cl_kernel k = wl_test_kernel(cl, "tests/beams_test.cl", "t_beam_gather");
  cl_float4 *qb = calloc(3 * (size_t)nq, sizeof *qb);
  assert_non_null(qb);
  for (uint32_t i = 0; i < nq; ++i) query_pack(&qs[i], qb + 3 * (size_t)i);
  const cl_uint count = (cl_uint)t.count;
  cl_mem bn = wl_test_buffer(cl, t.bvh.num_nodes * sizeof *t.bvh.nodes, t.bvh.nodes);
  cl_mem bb = wl_test_buffer(cl, t.count * sizeof *t.beams, t.beams);
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m);
  cl_mem bq = wl_test_buffer(cl, 3 * (size_t)nq * sizeof *qb, qb);
  cl_mem bo = wl_test_buffer(cl, (size_t)nq * sizeof *out, NULL);
  assert_int_equal(wl_cl_args(k, 7, WL_ARG(bn), WL_ARG(bb), WL_ARG(count), WL_ARG(bm),
                              WL_ARG(bq), WL_ARG(nq), WL_ARG(bo)),
                   CL_SUCCESS);
  wl_test_run(cl, k, nq);
  wl_test_read(cl, bo, (size_t)nq * sizeof *out, out);
  cl_mem *bs[5] = {&bn, &bb, &bm, &bq, &bo};
  for (int i = 0; i < 5; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(k);
  free(qb);
  wl_beam_tree_free(&t);
}

/* Checks one device result against the brute-force reference over the query's beams;
 * returns 1 when it agrees (prints the first disagreements). */
static int check_query(const wl_beam *beams, const query *q, const wl_medium *m,
                       const cl_float4 *dev, int *printed) {
  double st[3], ss[3], strict[3] = {0, 0, 0}, border[3] = {0, 0, 0}, err[3] = {0, 0, 0};
  double all[3] = {0, 0, 0};
  uint32_t n_in = 0, n_border = 0, m_terms = 0;
  for (int k = 0; k < 3; ++k) {
    ss[k] = f2d(m->sigma_s.s[k]);
    st[k] = f2d(m->sigma_a.s[k]) + ss[k];
  }
  for (uint32_t i = 0; i < q->count; ++i) {
    ref_term t;
    beam_ref(&beams[q->first + i], q->o, q->d, q->s1, q->medium, q->dl, st, (double)m->g,
             (int)q->biweight, &t);
    if (!t.in && !t.border) continue;
    ++m_terms;
    n_in += (uint32_t)t.in;
    n_border += (uint32_t)t.border;
    for (int k = 0; k < 3; ++k) {
      all[k] += t.v[k] + t.err[k];
      if (t.in) strict[k] += t.v[k], err[k] += t.err[k];
      else border[k] += t.v[k] + t.err[k];
    }
  }
  const uint32_t cnt = wl_test_f2u(dev->s[3]);
  int ok = cnt >= n_in && cnt <= n_in + n_border;
  for (int k = 0; k < 3; ++k) {
    const double tol = ss[k] * (err[k] + 2.0 * (m_terms + 2) * U * all[k]) + 1e-37;
    const double lo = ss[k] * strict[k] - tol, hi = ss[k] * (strict[k] + border[k]) + tol;
    const double v = f2d(dev->s[k]);
    if (!(v >= lo && v <= hi)) ok = 0;
  }
  if (!ok && (*printed)++ < 6)
    print_error("query o (%g %g %g) d (%g %g %g) s1 %g medium %u dl %u bw %u: device "
                "(%.9g %.9g %.9g) count %u; strict (%.9g %.9g %.9g) count %u, borderline "
                "(%.3g %.3g %.3g) count %u\n",
                q->o[0], q->o[1], q->o[2], q->d[0], q->d[1], q->d[2], q->s1, q->medium, q->dl,
                q->biweight, f2d(dev->s[0]), f2d(dev->s[1]), f2d(dev->s[2]), cnt,
                ss[0] * strict[0], ss[1] * strict[1], ss[2] * strict[2], n_in,
                ss[0] * border[0], ss[1] * border[1], ss[2] * border[2], n_border);
  return ok;
}

/* ---- beam sets ---- */

/* A fixed rotation (0.7 rad about (1, 2, 3)) that the parallel beams and the queries about
 * them are turned by: axis-aligned directions would make d x w exact in float. */
static void tilt(double v[3]) {
  const double k[3] = {1 / sqrt(14.0), 2 / sqrt(14.0), 3 / sqrt(14.0)}, a = 0.7;
  double kxv[3], kv = dot3(k, v), out[3];
  cross3(k, v, kxv);
  for (int i = 0; i < 3; ++i) out[i] = v[i] * cos(a) + kxv[i] * sin(a) + k[i] * kv * (1 - cos(a));
  for (int i = 0; i < 3; ++i) v[i] = out[i];
}

static void put_beam(wl_beam *b, const double o[3], const double d[3], double len, double r,
                     const double pw[3], uint32_t medium, uint32_t depth) {
  float of[3], df[3], pf[3];
  for (int k = 0; k < 3; ++k) of[k] = (float)o[k], df[k] = (float)d[k], pf[k] = (float)pw[k];
  wl_beam_set(b, of, df, (float)len, (float)r, pf, wl_beam_bits(medium, depth));
}

/* A random beam: start in [-1, 1]^3, isotropic, length 0..2 (some 0, some 10 m), radius
 * log-uniform in [0.01, 0.3], medium 1 (4 in 5) or 2, depth 0..4. */
static void random_beam(uint64_t *rng, wl_beam *b) {
  double o[3], d[3], pw[3];
  for (int k = 0; k < 3; ++k) o[k] = 2.0 * wl_test_rand(rng) - 1.0, pw[k] = wl_test_rand(rng);
  rand_dir(rng, d);
  double u = wl_test_rand(rng);
  double len = u < 0.05 ? 0.0 : (u < 0.1 ? 10.0 : 2.0 * wl_test_rand(rng));
  double r = 0.01 * pow(30.0, wl_test_rand(rng));
  put_beam(b, o, d, len, r, pw, wl_test_rand(rng) < 0.8 ? 1u : 2u,
           (uint32_t)(5.0 * wl_test_rand(rng)));
}

/* nr random beams, then np parallel beams along +z from the plane z = -1 (both tilted), then ns beams
 * through the origin (start -d, length 2), then a padding entry. */
static wl_beam *make_set(uint64_t *rng, int nr, int np, int ns, int *total) {
  *total = nr + np + ns + 1;
  wl_beam *b = calloc((size_t)*total, sizeof *b);
  assert_non_null(b);
  int i = 0;
  for (; i < nr; ++i) random_beam(rng, &b[i]);
  double z[3] = {0, 0, 1};
  const double pw[3] = {0.5, 0.7, 0.9};
  tilt(z);
  for (int j = 0; j < np; ++j, ++i) {
    double o[3] = {2.0 * wl_test_rand(rng) - 1.0, 2.0 * wl_test_rand(rng) - 1.0, -1.0};
    tilt(o);
    put_beam(&b[i], o, z, 2.0, 0.05 + 0.1 * wl_test_rand(rng), pw, 1u, 0u);
  }
  for (int j = 0; j < ns; ++j, ++i) {
    double d[3], o[3];
    rand_dir(rng, d);
    for (int k = 0; k < 3; ++k) o[k] = -d[k];
    put_beam(&b[i], o, d, 2.0, 0.1, pw, 1u, 1u);
  }
  const double o0[3] = {0, 0, 0};
  put_beam(&b[i], o0, z, -1.0, 0.2, pw, 1u, 0u); /* padding: counts nothing */
  b[i].org_len.s[3] = -1.0f;
  return b;
}

/* Random and structured segments over beams [0, count). */
/* par: the parallel beams of a make_set set (par_n of them; NULL: none). */
static query *make_queries(uint64_t *rng, uint32_t count, const wl_beam *par, int par_n,
                           uint32_t *nq) {
  const uint32_t nrand = 1200, nstruct = 300;
  *nq = nrand + nstruct;
  query *qs = calloc(*nq, sizeof *qs);
  assert_non_null(qs);
  for (uint32_t i = 0; i < *nq; ++i) {
    query *q = &qs[i];
    q->first = 0;
    q->count = count;
    q->biweight = i & 1u;
    q->medium = (i % 5u) == 4u ? 2u : 1u;
    q->dl = (i % 7u) == 6u ? 255u : 1u + (uint32_t)(5.0 * wl_test_rand(rng));
    if (i < nrand) {
      for (int k = 0; k < 3; ++k) q->o[k] = 3.0 * wl_test_rand(rng) - 1.5;
      rand_dir(rng, q->d);
      double u = wl_test_rand(rng);
      q->s1 = u < 0.05 ? 0.0 : (u < 0.15 ? INFINITY : 3.0 * wl_test_rand(rng));
    } else {
      /* across the parallel beams, along them, 1e-5 rad (the floor), 2e-5 and 1e-3 rad off
       * them, and through the star's centre */
      uint32_t kind = i % 5u;
      double eps = kind == 2u ? MIN_SIN : ((i / 5u) % 2u ? 1e-3 : 2.0 * MIN_SIN);
      q->medium = 1u;
      q->dl = 255u;
      q->o[0] = 2.0 * wl_test_rand(rng) - 1.0;
      q->o[1] = 2.0 * wl_test_rand(rng) - 1.0;
      q->o[2] = 2.0 * wl_test_rand(rng) - 1.0;
      q->s1 = 2.5;
      if (kind == 0u) {
        q->o[0] = -1.2;
        q->d[0] = 1.0, q->d[1] = 0.0, q->d[2] = 0.0;
      } else if (kind == 1u) {
        q->o[2] = -1.5;
        q->d[0] = 0.0, q->d[1] = 0.0, q->d[2] = 1.0;
      } else if (kind <= 3u && par) {
        /* through a point of a parallel beam (its middle, offset across by up to 0.8 r), eps
         * off its direction: the closest points lie inside both segments */
        const wl_beam *b = &par[(int)(wl_test_rand(rng) * par_n)];
        double p1[3] = {1, 0, 0}, p2[3] = {0, 1, 0}, x[3];
        tilt(p1), tilt(p2);
        const double u0 = (2.0 * wl_test_rand(rng) - 1.0) * 0.8 * b->dir_r.s[3];
        for (int k = 0; k < 3; ++k) {
          x[k] = b->org_len.s[k] + 1.0 * b->dir_r.s[k] + u0 * p1[k];
          q->d[k] = cos(eps) * b->dir_r.s[k] + sin(eps) * p2[k];
          q->o[k] = x[k] - 1.25 * q->d[k];
        }
        query_round(q);
        continue;
      } else if (kind <= 3u) {
        q->o[2] = -1.5;
        q->d[0] = sin(eps), q->d[1] = 0.0, q->d[2] = cos(eps);
      } else {
        rand_dir(rng, q->d);
        for (int k = 0; k < 3; ++k) q->o[k] = -1.2 * q->d[k];
      }
      if (kind < 4u) tilt(q->o), tilt(q->d); /* into the parallel beams' frame */
    }
    query_round(q);
  }
  for (uint32_t i = 0; i < *nq; ++i) /* the references need the device's inputs exactly */
    for (int k = 0; k < 3; ++k) assert_true(qs[i].d[k] == round_f(qs[i].d[k]));
  return qs;
}

/* ---- tests ---- */

#define BEAM_HOST_STORE(x) host[n++] = (wl_u32)(x);
static void test_beams_layout_device_matches_host(void **state) {
  /* wl_beam (48 B) and wl_beam_params (16 B): every size and offset agrees between gcc and
   * the OpenCL compiler */
  wl_cl *cl = wl_test_cl(state);
  wl_u32 host[WL_BEAM_LAYOUT_COUNT];
  size_t n = 0;
  WL_BEAM_LAYOUT_LIST(BEAM_HOST_STORE, offsetof)
  assert_int_equal(n, WL_BEAM_LAYOUT_COUNT);
  assert_int_equal(host[0], 48);
  wl_test_layout_probe(cl, "tests/beams_test.cl", "t_beam_layout", host, n);
}

static void test_beams_sum_matches_brute_force(void **state) {
  /* 3000 random + 800 parallel + 400 star beams, 1500 segments, g 0 / 0.9 / -0.5: the
   * device's sum over every beam equals the double brute force within its rounding bounds,
   * and the count lies in [strict, strict + borderline] */
  wl_cl *cl = wl_test_cl(state);
  uint64_t rng = 0x6265616d31ull;
  int nb;
  wl_beam *beams = make_set(&rng, 3000, 800, 400, &nb);
  uint32_t nq;
  query *qs = make_queries(&rng, (uint32_t)nb, beams + 3000, 800, &nq);
  cl_float4 *out = calloc(nq, sizeof *out);
  assert_non_null(out);
  const double gs[3] = {0.0, 0.9, -0.5};
  const float sa[3] = {0.0f, 0.2f, 1.0f}, ss[3] = {0.3f, 0.5f, 2.0f};
  int bad = 0, printed = 0;
  uint64_t counted = 0;
  for (int gi = 0; gi < 3; ++gi) {
    wl_medium m;
    char err[256];
    assert_int_equal(wl_medium_set(&m, sa, ss, (float)gs[gi], err, sizeof err), CL_SUCCESS);
    run_sum_all(cl, beams, (size_t)nb, &m, qs, nq, out);
    for (uint32_t i = 0; i < nq; ++i) {
      bad += !check_query(beams, &qs[i], &m, &out[i], &printed);
      counted += wl_test_f2u(out[i].s[3]);
    }
  }
  print_message("    %u segments x 3 phase functions: %llu beam terms counted, %d disagree\n",
                nq, (unsigned long long)counted, bad);
  assert_true(counted > 100000); /* the sets are dense enough to test something */
  assert_int_equal(bad, 0);
  free(out);
  free(qs);
  free(beams);
}

/* The share of the phase function p(w -> -d) over the directions w whose sin to d is at least
 * MIN_SIN (the estimate leaves the two cones about +-d out): F(cmax) - F(-cmax) with the HG
 * law F(c) = int_-1^c 2 pi p = (1 - g^2) / (2 g) ((1 + g^2 - 2 g c)^-1/2 - 1 / (1 + g)). */
static double phase_share_outside_cones(double g) {
  const double cmax = sqrt(1.0 - MIN_SIN * MIN_SIN);
  const double f1 = 1.0 / sqrt(1.0 + g * g - 2.0 * g * cmax);
  const double f0 = 1.0 / sqrt(1.0 + g * g + 2.0 * g * cmax);
  return (1.0 - g * g) / (2.0 * g) * (f1 - f0);
}

static void test_beams_uniform_cloud_statistics(void **state) {
  /* 3000 beams a trial, starts uniform in a cube of side 3.7 m (volume V), isotropic, length
   * l = 1, radius 0.3; 6 segments of length 1 through the centre; sigma_t (0.5, 0.8, 1.5),
   * g = 0.7: the mean over 300 independent trials equals
   * sigma_s (N Phi / V) (1 - e^{-st l}) / st (1 - e^{-st s1}) / st share(g) / (4 pi)
   * within Z_TOL standard errors, box and biweight */
  wl_cl *cl = wl_test_cl(state);
  const int trials = 300, nper = 3000, nseg = 6;
  const double H = 1.85, V = 8.0 * H * H * H, l = 1.0, r = 0.3, s1 = 1.0, g = 0.7;
  const float sa[3] = {0.0f, 0.3f, 1.0f}, ssf[3] = {0.5f, 0.5f, 0.5f};
  const double phi[3] = {1.0, 0.8, 0.6};
  wl_medium m;
  char err[256];
  assert_int_equal(wl_medium_set(&m, sa, ssf, (float)g, err, sizeof err), CL_SUCCESS);
  wl_beam *beams = calloc((size_t)trials * nper, sizeof *beams);
  query *qs = calloc((size_t)trials * nseg, sizeof *qs);
  cl_float4 *out = calloc((size_t)trials * nseg, sizeof *out);
  assert_true(beams && qs && out);
  uint64_t rng = 0x636c6f7564ull;
  for (int t = 0; t < trials; ++t) {
    for (int i = 0; i < nper; ++i) {
      double o[3], d[3];
      for (int k = 0; k < 3; ++k) o[k] = H * (2.0 * wl_test_rand(&rng) - 1.0);
      rand_dir(&rng, d);
      put_beam(&beams[(size_t)t * nper + i], o, d, l, r, phi, 1u, 0u);
    }
    for (int s = 0; s < nseg; ++s) {
      query *q = &qs[(size_t)t * nseg + s];
      double d[3] = {0, 0, 0};
      d[s >> 1] = (s & 1) ? -1.0 : 1.0;
      for (int k = 0; k < 3; ++k) q->o[k] = -0.5 * d[k] * s1, q->d[k] = d[k];
      q->s1 = s1;
      q->medium = 1u;
      q->dl = 255u;
      q->first = (uint32_t)(t * nper);
      q->count = (uint32_t)nper;
      query_round(q);
    }
  }
  const double share = phase_share_outside_cones(g);
  assert_true(share > 0.99 && share < 1.0);
  for (int bw = 0; bw < 2; ++bw) {
    for (int i = 0; i < trials * nseg; ++i) qs[i].biweight = (uint32_t)bw;
    run_sum_all(cl, beams, (size_t)trials * nper, &m, qs, (uint32_t)(trials * nseg), out);
    for (int k = 0; k < 3; ++k) {
      const double st = f2d(m.sigma_a.s[k]) + f2d(m.sigma_s.s[k]);
      const double expect = f2d(m.sigma_s.s[k]) * (nper * phi[k] / V) * (1.0 - exp(-st * l)) /
                            st * (1.0 - exp(-st * s1)) / st * share / (4.0 * PI);
      double sum = 0.0, sum2 = 0.0;
      for (int t = 0; t < trials; ++t) {
        double v = 0.0;
        for (int s = 0; s < nseg; ++s) v += f2d(out[(size_t)t * nseg + s].s[k]) / nseg;
        sum += v;
        sum2 += v * v;
      }
      const double mean = sum / trials;
      const double se = sqrt(fmax(0.0, sum2 / trials - mean * mean) / (trials - 1));
      const double z = (mean - expect) / se;
      print_message("    %s, channel %d: mean %.5g expected %.5g (se %.2g, z %+.2f)\n",
                    bw ? "biweight" : "box", k, mean, expect, se, z);
      assert_true(se < 0.05 * expect); /* enough trials to mean something */
      assert_true(fabs(z) < Z_TOL);
    }
  }
  free(out);
  free(qs);
  free(beams);
}

/* Gathers the queries over the tree of beams[0, nb) and over the plain array: the same beams
 * count in both (the same per-beam test), the sums agree to the rounding of their order, and
 * both agree with the double brute force. Returns the beams counted. */
static uint64_t gather_vs_all(wl_cl *cl, const wl_beam *beams, int nb, query *qs, uint32_t nq,
                              const wl_medium *m, const char *what) {
  cl_float4 *g = calloc(nq, sizeof *g), *a = calloc(nq, sizeof *a);
  assert_true(g && a);
  for (uint32_t i = 0; i < nq; ++i) qs[i].first = 0, qs[i].count = (uint32_t)nb;
  run_gather(cl, beams, (size_t)nb, m, qs, nq, g);
  run_sum_all(cl, beams, (size_t)nb, m, qs, nq, a);
  int bad = 0, printed = 0, diff = 0;
  uint64_t counted = 0;
  for (uint32_t i = 0; i < nq; ++i) {
    const uint32_t cg = wl_test_f2u(g[i].s[3]), ca = wl_test_f2u(a[i].s[3]);
    counted += cg;
    if (cg != ca) {
      if (diff++ < 4)
        print_error("%s query %u: tree counts %u beams, the plain array %u\n", what, i, cg, ca);
    }
    for (int k = 0; k < 3; ++k) {
      const double x = f2d(g[i].s[k]), y = f2d(a[i].s[k]);
      if (fabs(x - y) > 4.0 * (cg + 2) * U * fmax(fabs(x), fabs(y)) + 1e-37) ++diff;
    }
    bad += !check_query(beams, &qs[i], m, &g[i], &printed);
  }
  print_message("    %s: %u segments, %llu beam terms, %d differ from the plain sum, %d from "
                "the brute force\n", what, nq, (unsigned long long)counted, diff, bad);
  assert_int_equal(diff, 0);
  assert_int_equal(bad, 0);
  free(g);
  free(a);
  return counted;
}

static wl_medium test_medium(float g) {
  const float sa[3] = {0.0f, 0.2f, 1.0f}, ss[3] = {0.3f, 0.5f, 2.0f};
  wl_medium m;
  char err[256];
  assert_int_equal(wl_medium_set(&m, sa, ss, g, err, sizeof err), CL_SUCCESS);
  return m;
}

static void test_beams_gather_matches_brute_force(void **state) {
  /* the BVH walk over the random, parallel and star beams of the brute-force test, and over
   * long beams (10-100 m, radii 1e-3-0.05 m) seen by unbounded segments: every beam that
   * the plain scan counts, the walk counts too (no beam culled), and the sums agree */
  wl_cl *cl = wl_test_cl(state);
  uint64_t rng = 0x6265616d32ull;
  int nb;
  wl_beam *beams = make_set(&rng, 3000, 800, 400, &nb);
  uint32_t nq;
  query *qs = make_queries(&rng, (uint32_t)nb, beams + 3000, 800, &nq);
  wl_medium m = test_medium(0.9f);
  assert_true(gather_vs_all(cl, beams, nb, qs, nq, &m, "random+parallel+star") > 50000);
  free(beams);
  /* long beams through a 20 m region, unbounded segments */
  const int nl = 2000;
  beams = calloc(nl, sizeof *beams);
  assert_non_null(beams);
  for (int i = 0; i < nl; ++i) {
    double o[3], d[3], pw[3] = {1.0, 0.5, 0.25};
    for (int k = 0; k < 3; ++k) o[k] = 20.0 * wl_test_rand(&rng) - 10.0;
    rand_dir(&rng, d);
    put_beam(&beams[i], o, d, 10.0 + 90.0 * wl_test_rand(&rng),
             1e-3 * pow(50.0, wl_test_rand(&rng)), pw, 1u, 0u);
  }
  for (uint32_t i = 0; i < nq; ++i) {
    for (int k = 0; k < 3; ++k) qs[i].o[k] *= 6.0;
    qs[i].s1 = (i % 3u) ? INFINITY : 40.0;
    qs[i].medium = 1u;
    qs[i].dl = 255u;
    query_round(&qs[i]);
  }
  m = test_medium(0.0f);
  m.sigma_a.s[2] = 0.0f; /* slow attenuation: the far beams count */
  m.sigma_s.s[2] = 0.01f;
  assert_true(gather_vs_all(cl, beams, nl, qs, nq, &m, "long beams") > 500);
  free(beams);
  free(qs);
}

static void test_beams_gather_degenerate_sets(void **state) {
  /* n = 0, 1, 5, 64, 65 random beams; 300 beams all from one point along one direction (the
   * build cannot split them); 500 beams around (1000, -800, 3) (an ocean tile's size):
   * the walk agrees with the plain scan and the brute force */
  wl_cl *cl = wl_test_cl(state);
  uint64_t rng = 0x6265616d33ull;
  const int sizes[5] = {0, 1, 5, 64, 65};
  wl_medium m = test_medium(-0.5f);
  uint32_t nq;
  query *qs = make_queries(&rng, 0, NULL, 0, &nq);
  for (int si = 0; si < 5; ++si) {
    wl_beam *beams = calloc((size_t)sizes[si] + 1, sizeof *beams);
    assert_non_null(beams);
    for (int i = 0; i < sizes[si]; ++i) random_beam(&rng, &beams[i]);
    char what[32];
    snprintf(what, sizeof what, "n = %d", sizes[si]);
    gather_vs_all(cl, beams, sizes[si], qs, nq, &m, what);
    free(beams);
  }
  const int ns = 300;
  wl_beam *beams = calloc(ns, sizeof *beams);
  assert_non_null(beams);
  const double o0[3] = {0.1, -0.2, 0.05}, z[3] = {0.6, 0.0, 0.8}, pw[3] = {1, 1, 1};
  for (int i = 0; i < ns; ++i) put_beam(&beams[i], o0, z, 1.0, 0.2, pw, 1u, 0u);
  assert_true(gather_vs_all(cl, beams, ns, qs, nq, &m, "one point") > 0);
  for (int i = 0; i < ns; ++i) {
    random_beam(&rng, &beams[i]);
    beams[i].org_len.s[0] += 1000.0f;
    beams[i].org_len.s[1] -= 800.0f;
    beams[i].org_len.s[2] += 3.0f;
  }
  for (uint32_t i = 0; i < nq; ++i) {
    qs[i].o[0] += 1000.0, qs[i].o[1] -= 800.0, qs[i].o[2] += 3.0;
    query_round(&qs[i]);
  }
  assert_true(gather_vs_all(cl, beams, ns, qs, nq, &m, "far from the origin") > 0);
  free(beams);
  free(qs);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_beams_layout_device_matches_host),
      cmocka_unit_test(test_beams_sum_matches_brute_force),
      cmocka_unit_test(test_beams_uniform_cloud_statistics),
      cmocka_unit_test(test_beams_gather_matches_brute_force),
      cmocka_unit_test(test_beams_gather_degenerate_sets),
  };
  const char *f = getenv("WL_TEST_FILTER");
  if (f) cmocka_set_test_filter(f);
  return cmocka_run_group_tests_name("beams", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
