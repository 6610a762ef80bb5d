/* test_sampling.c: BSDF sampling against its own pdf and value (kernels/shared/bsdf.h), the
 * pixel-sample pattern (kernels/shared/rng.h) and the photon emission's sampling helpers.
 *  - chi-square: histograms of sampled directions over (cos theta, phi) cells against the
 *    pdf that bsdf_eval reports, integrated over each cell on a sub-grid; failed samples are
 *    a cell of their own whose expectation is 1 - (integral of the pdf);
 *  - consistency: for every sample, bsdf_eval at wi gives the sample's pdf, and
 *    weight = f|cos| / pdf;
 *  - energy: the mean weight (importance mode) never exceeds 1 beyond 4 sigma, and at
 *    extreme roughness equals the albedo by quadrature (tests/bsdf_ref.h);
 *  - the multi-jittered pattern is stratified in both axes;
 *  - the photon emission order: the Hilbert map visits every cell once along edge-adjacent
 *    cells, and stratified samples mapped along it are uniform and local;
 *  - the cone about an axis that holds a box (math_box_cone, for aimed caustic photons)
 *    against the corners' cosines in double. */
#include "kernel_run.h"
#include "bsdf_ref.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define NC 24  /* cos theta cells over [-1, 1] */
#define NP 24  /* phi cells */
#define SUBZ 48 /* sub-grid per cell in cos theta for the pdf integral (peaks near the poles) */
#define SUBP 8  /* and in phi */
#define NSAMP 400000
#define Z_CRIT 3.719 /* upper tail 1e-4 */

typedef struct {
  const char *name;
  wl_material m;
  double theta_o_deg;
} sampling_case;

static wl_material mat_lambert(void) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = WL_MAT_LAMBERT;
  m.albedo = (cl_float4){{0.8f, 0.5f, 0.2f, 0}};
  return m;
}

static wl_material mat_ct(unsigned dist, float alpha, float ior_in, unsigned flags) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = WL_MAT_COOK_TORRANCE;
  m.spec = (cl_float4){{1, 1, 1, 1}};
  m.distribution = dist;
  m.roughness = alpha;
  m.ior_in = ior_in;
  m.ior_out = 1.0f;
  m.flags = flags;
  return m;
}

static wl_material mat_seed(float n) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = WL_MAT_SEED;
  m.albedo = (cl_float4){{0.7f, 0.7f, 0.7f, 0}};
  m.spec = (cl_float4){{1, 1, 1, 1}};
  m.ks = 0.3f; m.kd = 0.3f; m.kts = 0.2f; m.ktd = 0.1f;
  m.phong_n = n;
  m.ior_in = 1.33f;
  m.ior_out = 1.0f;
  return m;
}

/* Integral of the pdf over every (cos, phi) cell, midpoint rule on SUBZ x SUBP points. */
static void pdf_cells(wl_cl *cl, const wl_material *m, const float wo[3], double *cells) {
  const cl_uint n = NC * NP * SUBZ * SUBP;
  cl_float4 *dirs = malloc(n * sizeof *dirs), *out = malloc(n * sizeof *out);
  assert_non_null(dirs);
  assert_non_null(out);
  for (int c = 0; c < NC * SUBZ; ++c)
    for (int p = 0; p < NP * SUBP; ++p) {
      double z = -1.0 + 2.0 * (c + 0.5) / (NC * SUBZ), phi = 2 * PI * (p + 0.5) / (NP * SUBP);
      double r = sqrt(fmax(0.0, 1 - z * z));
      dirs[c * NP * SUBP + p] = (cl_float4){{(float)(r * cos(phi)), (float)(r * sin(phi)), (float)z, 0}};
    }
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_bsdf_eval");
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m);
  cl_mem bd = wl_test_buffer(cl, n * sizeof *dirs, dirs), bo = wl_test_buffer(cl, n * sizeof *out, NULL);
  cl_float4 nrm = {{0, 0, 1, 0}}, w = {{wo[0], wo[1], wo[2], 0}};
  cl_uint imp = 1, nn = n;
  assert_int_equal(wl_cl_args(k, 7, WL_ARG(bm), WL_ARG(nrm), WL_ARG(w), WL_ARG(nn), WL_ARG(imp),
                              WL_ARG(bd), WL_ARG(bo)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bo, n * sizeof *out, out);
  memset(cells, 0, NC * NP * sizeof *cells);
  const double dA = (2.0 / (NC * SUBZ)) * (2 * PI / (NP * SUBP));
  for (int c = 0; c < NC * SUBZ; ++c)
    for (int p = 0; p < NP * SUBP; ++p)
      cells[(c / SUBZ) * NP + p / SUBP] += out[c * NP * SUBP + p].s[3] * dA;
  wl_cl_release(cl, &bm, 0);
  wl_cl_release(cl, &bd, 0);
  wl_cl_release(cl, &bo, 0);
  clReleaseKernel(k);
  free(dirs);
  free(out);
}

static int cell_of(const cl_float4 *d) {
  double z = d->s[2], phi = atan2(d->s[1], d->s[0]);
  if (phi < 0) phi += 2 * PI;
  int c = (int)((z + 1.0) * 0.5 * NC), p = (int)(phi / (2 * PI) * NP);
  c = c < 0 ? 0 : c >= NC ? NC - 1 : c;
  p = p < 0 ? 0 : p >= NP ? NP - 1 : p;
  return c * NP + p;
}

static void check_case(wl_cl *cl, const sampling_case *tc) {
  double th = tc->theta_o_deg * PI / 180.0;
  float wo[3] = {(float)sin(th), 0.0f, (float)cos(th)};
  wl_test_samples s = {malloc(NSAMP * sizeof(cl_float4)), malloc(NSAMP * sizeof(cl_float4)),
               malloc(NSAMP * sizeof(cl_float4))};
  assert_non_null(s.wi);
  assert_non_null(s.wt);
  assert_non_null(s.ev);
  wl_test_bsdf_sample(cl, &tc->m, wo, 1, NSAMP, 1234, &s);
  static double obs[NC * NP + 1], expct[NC * NP + 1];
  memset(obs, 0, sizeof obs);
  pdf_cells(cl, &tc->m, wo, expct);
  double total = 0, mean_w = 0, mean_w2 = 0;
  int inconsistent = 0;
  for (int i = 0; i < NC * NP; ++i) total += expct[i];
  for (int i = 0; i < NSAMP; ++i) {
    double w = 0;
    if (s.wi[i].s[3] < 0) {
      obs[NC * NP] += 1;
    } else {
      obs[cell_of(&s.wi[i])] += 1;
      double pdf = s.wi[i].s[3], pe = s.ev[i].s[3];
      w = s.wt[i].s[0];
      /* eval pdf and f|cos|/pdf agree with the sample up to float rounding */
      if (!(fabs(pe - pdf) <= 1e-3 * pdf) ||
          !(fabs(s.ev[i].s[0] / pe - w) <= 1e-3 * fmax(w, 1e-3))) {
        if (inconsistent++ < 3)
          print_error("%s: sample %d pdf %g eval pdf %g weight %g eval f/pdf %g\n", tc->name,
                      i, pdf, pe, w, s.ev[i].s[0] / pe);
      }
    }
    mean_w += w;
    mean_w2 += w * w;
  }
  for (int i = 0; i < NC * NP; ++i) expct[i] *= NSAMP;
  expct[NC * NP] = fmax(0.0, 1.0 - total) * NSAMP;
  int dof;
  double chi = wl_test_chi2(obs, expct, NC * NP + 1, &dof);
  double crit = wl_test_chi2_crit(dof, Z_CRIT);
  if (getenv("WL_TEST_VERBOSE"))
    for (int i = 0; i <= NC * NP; ++i)
      if (expct[i] >= 5 && (obs[i] - expct[i]) * (obs[i] - expct[i]) / expct[i] > 10)
        print_message("    cell c%d p%d obs %.0f exp %.1f\n", i / NP, i % NP, obs[i], expct[i]);
  if (getenv("WL_TEST_VERBOSE")) print_message("    fail cell obs %.0f exp %.1f\n", obs[NC * NP], expct[NC * NP]);
  mean_w /= NSAMP;
  double sd = sqrt(fmax(mean_w2 / NSAMP - mean_w * mean_w, 0) / NSAMP);
  print_message("  %-28s chi2 %8.1f (dof %3d, crit %6.1f)  pdf integral %.4f  mean weight %.4f\n",
                tc->name, chi, dof, crit, total, mean_w);
  free(s.wi);
  free(s.wt);
  free(s.ev);
  assert_int_equal(inconsistent, 0);
  assert_true(chi < crit);
  assert_true(total <= 1.0 + 0.01);
  assert_true(mean_w <= 1.0 + 4 * sd + 1e-6); /* importance mode: no energy gain */
}

static void test_sampling_lambert_matches_pdf(void **state) {
  /* cosine sampling: histogram vs cos/pi, weight = albedo, pdf and eval consistent */
  wl_cl *cl = wl_test_cl(state);
  sampling_case tc = {"lambert 30deg", mat_lambert(), 30.0};
  tc.m.albedo = (cl_float4){{1, 1, 1, 0}};
  check_case(cl, &tc);
}

static void test_sampling_microfacet_matches_pdf(void **state) {
  /* GGX and Beckmann (Walter 2007) reflection + transmission: histogram vs pdf, consistency */
  wl_cl *cl = wl_test_cl(state);
  const unsigned both = WL_MATF_REFLECT | WL_MATF_TRANSMIT;
  sampling_case cases[] = {
      {"ggx a0.3 water 20deg", mat_ct(WL_MF_GGX, 0.3f, 1.33f, both), 20.0},
      {"ggx a0.6 water 70deg", mat_ct(WL_MF_GGX, 0.6f, 1.33f, both), 70.0},
      {"beckmann a0.4 water 45deg", mat_ct(WL_MF_BECKMANN, 0.4f, 1.33f, both), 45.0},
      {"ggx a0.5 reflect-only 60deg", mat_ct(WL_MF_GGX, 0.5f, 1.5f, WL_MATF_REFLECT), 60.0},
      {"ggx a0.5 transmit-only 10deg", mat_ct(WL_MF_GGX, 0.5f, 1.5f, WL_MATF_TRANSMIT), 10.0},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) check_case(cl, &cases[i]);
  /* from inside water towards air (TIR region included): swap the indices */
  sampling_case inside = {"ggx a0.4 water->air 40deg", mat_ct(WL_MF_GGX, 0.4f, 1.0f, both), 40.0};
  inside.m.ior_out = 1.33f;
  check_case(cl, &inside);
}

static void test_sampling_seed_material_matches_pdf(void **state) {
  /* the thesis material: Phong lobes (n+1)/2pi cos^n and cosine lobes mixed by ks/kd/kts/ktd */
  wl_cl *cl = wl_test_cl(state);
  sampling_case tc = {"seed n=10 35deg", mat_seed(10.0f), 35.0};
  check_case(cl, &tc);
  sampling_case tc2 = {"seed n=1 75deg", mat_seed(1.0f), 75.0};
  check_case(cl, &tc2);
}

static void test_sampling_extreme_roughness_finite(void **state) {
  /* roughness 1e-4 and 1, grazing wo (cos 1e-7): every weight and pdf finite, and the mean
   * weight equals the directional albedo by quadrature (tests/bsdf_ref.h, refinement error)
   * within 4 standard errors plus 1e-4 relative (the float values' error bound of
   * tests/test_bsdf_ref.c) */
  wl_cl *cl = wl_test_cl(state);
  const float alphas[2] = {1e-4f, 1.0f};
  const double cosines[3] = {1e-7, 0.5, 1.0};
  wl_test_samples s = {malloc(20000 * sizeof(cl_float4)), malloc(20000 * sizeof(cl_float4)),
               malloc(20000 * sizeof(cl_float4))};
  int bad = 0;
  for (int d = 0; d < 2; ++d)
    for (int a = 0; a < 2; ++a)
      for (int c = 0; c < 3; ++c) {
        wl_material m = mat_ct(d ? WL_MF_BECKMANN : WL_MF_GGX, alphas[a], 1.33f,
                               WL_MATF_REFLECT | WL_MATF_TRANSMIT);
        double z = cosines[c];
        float wo[3] = {(float)sqrt(1 - z * z), 0.0f, (float)z};
        wl_test_bsdf_sample(cl, &m, wo, 1, 20000, 1234, &s);
        double mean = 0, mean2 = 0;
        for (int i = 0; i < 20000; ++i) {
          for (int k = 0; k < 4; ++k) {
            assert_true(isfinite(s.wi[i].s[k]));
            assert_true(isfinite(s.wt[i].s[k]));
            assert_true(isfinite(s.ev[i].s[k]));
          }
          assert_true(s.wt[i].s[0] >= 0.0f);
          double w = s.wi[i].s[3] < 0 ? 0.0 : s.wt[i].s[0];
          mean += w, mean2 += w * w;
        }
        mean /= 20000;
        double se = sqrt(fmax(mean2 / 20000 - mean * mean, 0.0) / 20000);
        ref_ct_mat r = {d, alphas[a], 1.33, 1.0, 1, 1};
        rv3 wo_d = rv(wo[0], wo[1], wo[2]);
        double q1 = ref_ct_albedo_n(&r, wo_d, 1, 24), q2 = ref_ct_albedo_n(&r, wo_d, 1, 48);
        double tol = 4 * se + fabs(q2 - q1) + 1e-4 * q2;
        int ok = fabs(mean - q2) <= tol;
        bad += !ok;
        print_message("  %s alpha %g cos %g: mean weight %.6f +- %.6f, albedo by quadrature "
                      "%.6f%s\n", d ? "beckmann" : "ggx", alphas[a], z, mean, se, q2,
                      ok ? "" : "  FAIL");
      }
  free(s.wi);
  free(s.wt);
  free(s.ev);
  assert_int_equal(bad, 0);
}

static void test_sampling_cmj_is_stratified(void **state) {
  /* sample s of n: one point per row of n rows, and the m columns share points evenly */
  wl_cl *cl = wl_test_cl(state);
  const cl_uint ns[] = {1, 2, 7, 16, 100, 1000};
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_cmj");
  for (size_t t = 0; t < sizeof ns / sizeof ns[0]; ++t) {
    cl_uint n = ns[t], pattern = 0xabcdu + (cl_uint)t;
    cl_float2 *pts = malloc(n * sizeof *pts);
    int *rows = calloc(n, sizeof *rows);
    cl_mem b = wl_test_buffer(cl, n * sizeof *pts, NULL);
    assert_int_equal(wl_cl_args(k, 3, WL_ARG(n), WL_ARG(pattern), WL_ARG(b)), CL_SUCCESS);
    wl_test_run(cl, k, n);
    wl_test_read(cl, b, n * sizeof *pts, pts);
    cl_uint m = (cl_uint)floor(sqrt((double)n));
    int *cols = calloc(m, sizeof *cols);
    for (cl_uint i = 0; i < n; ++i) {
      assert_true(pts[i].s[0] >= 0.0f && pts[i].s[0] < 1.0f);
      assert_true(pts[i].s[1] >= 0.0f && pts[i].s[1] < 1.0f);
      rows[(int)(pts[i].s[1] * n)]++;
      cols[(int)(pts[i].s[0] * m)]++;
    }
    for (cl_uint i = 0; i < n; ++i) assert_int_equal(rows[i], 1);
    for (cl_uint i = 0; i < m; ++i) {
      assert_true(cols[i] >= (int)(n / m) && cols[i] <= (int)((n + m - 1) / m));
    }
    wl_cl_release(cl, &b, 0);
    free(pts);
    free(rows);
    free(cols);
  }
  clReleaseKernel(k);
}

static void test_sampling_hilbert_walks_every_cell(void **state) {
  /* rng_hilbert(d, order) for every d < 4^order: each cell of the 2^order grid exactly once
   * (so a uniform d gives a uniform cell), consecutive d edge-adjacent */
  wl_cl *cl = wl_test_cl(state);
  const cl_uint orders[] = {1, 2, 5, 12};
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_hilbert");
  for (size_t t = 0; t < sizeof orders / sizeof orders[0]; ++t) {
    cl_uint order = orders[t], side = 1u << order, n = side * side;
    cl_uint2 *c = malloc((size_t)n * sizeof *c);
    unsigned char *seen = calloc(n, 1);
    assert_non_null(c);
    assert_non_null(seen);
    cl_mem b = wl_test_buffer(cl, (size_t)n * sizeof *c, NULL);
    assert_int_equal(wl_cl_args(k, 2, WL_ARG(order), WL_ARG(b)), CL_SUCCESS);
    wl_test_run(cl, k, n);
    wl_test_read(cl, b, (size_t)n * sizeof *c, c);
    cl_uint bad_range = 0, repeats = 0, jumps = 0;
    for (cl_uint d = 0; d < n; ++d) {
      cl_uint x = c[d].s[0], y = c[d].s[1];
      if (x >= side || y >= side) {
        ++bad_range;
        continue;
      }
      repeats += seen[(size_t)y * side + x]++ != 0;
      if (d > 0) {
        long dx = (long)x - (long)c[d - 1].s[0], dy = (long)y - (long)c[d - 1].s[1];
        jumps += labs(dx) + labs(dy) != 1;
      }
    }
    assert_int_equal(bad_range, 0);
    assert_int_equal(repeats, 0); /* n cells, n values, no repeat: every cell once */
    assert_int_equal(jumps, 0);
    wl_cl_release(cl, &b, 0);
    free(c);
    free(seen);
  }
  clReleaseKernel(k);
}

static void test_sampling_stratum_curve_is_uniform_and_local(void **state) {
  /* rng_stratum: sample i lies in [i/n, (i+1)/n) (less rng_float's 2^-24 truncation).
   * rng_curve_point of the n samples: uniform over a 32 x 32 grid by chi-square (the
   * stratified counts vary less than Poisson ones, so the Poisson critical value is an upper
   * bound), and consecutive points close: parameters within D <= 4^-j (j < 12) fall in at most
   * two consecutive, edge-adjacent Hilbert cells of side 2^-j < 2 sqrt(D), so the points are at
   * most sqrt(5) 2^-j < sqrt(20 D) apart, with D = 2/n + 2^-24 for neighbouring samples. */
  wl_cl *cl = wl_test_cl(state);
  const cl_uint n = 100003, seed = 0x5eedu;
  enum { G = 32 };
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_stratum");
  float *u = malloc(n * sizeof *u);
  cl_float2 *p = malloc(n * sizeof *p);
  assert_non_null(u);
  assert_non_null(p);
  cl_mem bu = wl_test_buffer(cl, n * sizeof *u, NULL), bp = wl_test_buffer(cl, n * sizeof *p, NULL);
  assert_int_equal(wl_cl_args(k, 4, WL_ARG(n), WL_ARG(seed), WL_ARG(bu), WL_ARG(bp)), CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bu, n * sizeof *u, u);
  wl_test_read(cl, bp, n * sizeof *p, p);
  static double cnt[G][G];
  memset(cnt, 0, sizeof cnt);
  cl_uint outside = 0;
  double dmax = 0.0, lim = sqrt(20.0 * (2.0 / n + ldexp(1.0, -24)));
  for (cl_uint i = 0; i < n; ++i) {
    double lo = (double)i / n - ldexp(1.0, -24), hi = (double)(i + 1) / n;
    outside += !(u[i] >= lo && u[i] < hi);
    double x = p[i].s[0], y = p[i].s[1];
    assert_true(x >= 0.0 && x < 1.0 && y >= 0.0 && y < 1.0);
    cnt[(int)(y * G)][(int)(x * G)] += 1.0;
    if (i > 0) dmax = fmax(dmax, hypot(x - p[i - 1].s[0], y - p[i - 1].s[1]));
  }
  assert_int_equal(outside, 0);
  double e = (double)n / (G * G), chi2 = 0.0;
  for (int a = 0; a < G; ++a)
    for (int b = 0; b < G; ++b) chi2 += (cnt[a][b] - e) * (cnt[a][b] - e) / e;
  /* dof = G^2 - 1; Wilson-Hilferty upper tail 1e-4 */
  double dof = G * G - 1.0, z = Z_CRIT, c = 1.0 - 2.0 / (9.0 * dof) + z * sqrt(2.0 / (9.0 * dof));
  assert_true(chi2 < dof * c * c * c);
  assert_true(dmax < lim);
  wl_cl_release(cl, &bu, 0);
  wl_cl_release(cl, &bp, 0);
  free(u);
  free(p);
  clReleaseKernel(k);
}

/* math_box_cone against the corners' cosines in double: random boxes seen from points at
 * least 0.1 from them (2 units across at most, so the float differences lo - p and hi - p are
 * exact to 2^-24 relative and the cosine to about 16 ulps of 1: tolerance 2^-19), points on a
 * corner or inside the box (-1), boxes partly behind the point (-1), and two out of the float
 * range of squared distances. Near a zero minimum, and out of range, -1 is right as well. */
static void test_sampling_box_cone_matches_corners(void **state) {
  wl_cl *cl = wl_test_cl(state);
  enum { M = 20000 };
  const double tol = ldexp(1.0, -19);
  cl_float4 *p = calloc(M, sizeof *p), *nv = calloc(M, sizeof *nv), *lo = calloc(M, sizeof *lo),
            *hi = calloc(M, sizeof *hi);
  float *out = malloc(M * sizeof *out);
  assert_true(p && nv && lo && hi && out);
  uint64_t s = 0x243f6a8885a308d3ull;
  for (int i = 0; i < M; ++i) {
    double dist;
    do {
      for (int j = 0; j < 3; ++j) {
        double a = 2.0 * wl_test_rand(&s) - 1.0, b = 2.0 * wl_test_rand(&s) - 1.0;
        lo[i].s[j] = (float)fmin(a, b);
        hi[i].s[j] = (float)fmax(a, b);
        p[i].s[j] = (float)(6.0 * wl_test_rand(&s) - 3.0);
      }
      double d2 = 0.0;
      for (int j = 0; j < 3; ++j) {
        double e = fmax(fmax(lo[i].s[j] - p[i].s[j], p[i].s[j] - hi[i].s[j]), 0.0);
        d2 += e * e;
      }
      dist = sqrt(d2);
    } while (dist < 0.1 && i % 10 != 0);
    if (i % 10 == 0) /* on a corner, or inside */
      for (int j = 0; j < 3; ++j)
        p[i].s[j] = i % 20 == 0 ? lo[i].s[j] : 0.5f * (lo[i].s[j] + hi[i].s[j]);
    /* the axis: towards the box's centre, tilted at random so that some corners fall behind */
    double ax[3], len = 0.0;
    for (int j = 0; j < 3; ++j) {
      ax[j] = 0.5 * (lo[i].s[j] + hi[i].s[j]) - p[i].s[j] + 3.0 * (wl_test_rand(&s) - 0.5);
      len += ax[j] * ax[j];
    }
    len = sqrt(len);
    for (int j = 0; j < 3; ++j) nv[i].s[j] = (float)(ax[j] / len);
  }
  /* the last two: a box 10^20 and one 10^-21 from p, whose squared distances leave the float
   * range: -1 (the whole lobe) is right as well as the cone */
  for (int t = 0; t < 2; ++t) {
    float sc = t ? 1e20f : 1e-21f;
    int i = M - 1 - t;
    p[i] = (cl_float4){{0, 0, 0, 0}};
    nv[i] = (cl_float4){{0, 0, 1, 0}};
    lo[i] = (cl_float4){{-sc, -sc, 3 * sc, 0}};
    hi[i] = (cl_float4){{sc, sc, 4 * sc, 0}};
  }
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_box_cone");
  cl_mem bp = wl_test_buffer(cl, M * sizeof *p, p), bn = wl_test_buffer(cl, M * sizeof *nv, nv);
  cl_mem bl = wl_test_buffer(cl, M * sizeof *lo, lo), bh = wl_test_buffer(cl, M * sizeof *hi, hi);
  cl_mem bo = wl_test_buffer(cl, M * sizeof *out, NULL);
  const cl_uint m = M;
  assert_int_equal(wl_cl_args(k, 6, WL_ARG(m), WL_ARG(bp), WL_ARG(bn), WL_ARG(bl), WL_ARG(bh),
                              WL_ARG(bo)),
                   CL_SUCCESS);
  wl_test_run(cl, k, M);
  wl_test_read(cl, bo, M * sizeof *out, out);
  int wrong = 0, cones = 0, behind = 0;
  for (int i = 0; i < M; ++i) {
    double cmin = 1.0;
    for (int c = 0; c < 8; ++c) {
      double v[3], d = 0.0, l2 = 0.0;
      for (int j = 0; j < 3; ++j) {
        v[j] = (double)((c >> j) & 1 ? hi[i].s[j] : lo[i].s[j]) - p[i].s[j];
        d += v[j] * nv[i].s[j];
        l2 += v[j] * v[j];
      }
      cmin = fmin(cmin, l2 > 0.0 ? d / sqrt(l2) : -1.0);
    }
    double want = cmin > 0.0 ? cmin : -1.0, got = out[i];
    int ok = fabs(cmin) < tol || i >= M - 2 ? (got == -1.0 || fabs(got - want) < tol)
                                             : fabs(got - want) < tol;
    cones += want > 0.0;
    behind += want < 0.0 && i % 10 != 0;
    if (!ok && wrong++ < 4) print_message("case %d: %.9g, corners give %.9g\n", i, got, want);
  }
  print_message("box cone: %d cases, %d cones, %d with a corner behind, %d wrong\n", M, cones,
                behind, wrong);
  assert_int_equal(wrong, 0);
  assert_true(cones > M / 4 && behind > M / 50); /* both kinds of answer were checked */
  cl_mem *bufs[] = {&bp, &bn, &bl, &bh, &bo};
  void *host[] = {p, nv, lo, hi, out};
  for (int i = 0; i < 5; ++i) {
    wl_cl_release(cl, bufs[i], 0);
    free(host[i]);
  }
  clReleaseKernel(k);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sampling_lambert_matches_pdf),
      cmocka_unit_test(test_sampling_microfacet_matches_pdf),
      cmocka_unit_test(test_sampling_seed_material_matches_pdf),
      cmocka_unit_test(test_sampling_extreme_roughness_finite),
      cmocka_unit_test(test_sampling_cmj_is_stratified),
      cmocka_unit_test(test_sampling_hilbert_walks_every_cell),
      cmocka_unit_test(test_sampling_stratum_curve_is_uniform_and_local),
      cmocka_unit_test(test_sampling_box_cone_matches_corners),
  };
  return cmocka_run_group_tests_name("sampling", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
