/* test_media.c: participating media (kernels/shared/media.h, host/media.c) against
 * independent computations in double on the host:
 *  - layout of wl_medium, host vs device;
 *  - presets (Pope & Fry values, WATER.md transmittances) and the validation messages;
 *  - transmittance vs Beer-Lambert, sigma_t 0 .. 1e5 per metre, d 0 .. 1e6 m and +INF;
 *  - Henyey-Greenstein: histogram of the scattering angle vs the closed-form CDF
 *    (chi-square), azimuth uniform, mean cosine = g, value / pdf = 1, the pdf integrates to
 *    1 (Gauss-Legendre quadrature of the device's values), g = +-1 a delta;
 *  - free flight: Kolmogorov-Smirnov against the exponential (mixture) law, the
 *    one-sample-MIS weights unbiased per channel (scatter and pass);
 *  - single scattering out of a slab under a collimated beam vs its closed form;
 *  - an albedo-1 sphere under uniform light returns weight 1 (white furnace), both the path
 *    tracing weights and the analog photon roulette; with absorption the two agree;
 *  - segment sampling (equiangular, truncated exponential, stratified) vs quadrature.
 * Statistical checks use Z_TOL standard errors (two-sided p ~ 7e-6 each) and fixed seeds. */
#include "kernel_run.h"
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "media.h"

#define PI 3.14159265358979323846
#define Z_TOL 4.5     /* standard errors for means */
#define Z_CRIT 3.719  /* chi-square upper tail 1e-4 (Wilson-Hilferty z) */
#define KS_C 2.4743   /* Kolmogorov: sqrt(-ln(alpha/2)/2) for alpha = 1e-5 */
#define F32_EPS 5.9604644775390625e-8 /* 2^-24 */

static wl_medium med(float a0, float a1, float a2, float s0, float s1, float s2, float g) {
  wl_medium m;
  float sa[3] = {a0, a1, a2}, ss[3] = {s0, s1, s2};
  char err[256];
  cl_int e = wl_medium_set(&m, sa, ss, g, err, sizeof err);
  if (e) print_error("medium: %s\n", err);
  assert_int_equal(e, CL_SUCCESS);
  return m;
}

static double hg(double c, double g) {
  double den = 1 + g * g - 2 * g * c;
  return (1 - g * g) / (4 * PI * den * sqrt(den));
}

/* P(angle from the peak direction <= theta) for HG with |g| = a: with v = 1 - cos theta,
 * CDF = (1 - a^2)/(2a) [1/(1-a) - 1/sqrt(den)], den = (1-a)^2 + 2 a v, which is, without
 * cancellation and without dividing by a, (1 + a) v / (sqrt(den) (sqrt(den) + 1 - a)). */
static double hg_cdf_peak(double a, double theta) {
  double v = 2 * sin(theta / 2) * sin(theta / 2);
  double den = (1 - a) * (1 - a) + 2 * a * v, sd = sqrt(den);
  return (1 + a) * v / (sd * (sd + 1 - a));
}

static cl_float4 f4(double x, double y, double z, double w) {
  return (cl_float4){{(float)x, (float)y, (float)z, (float)w}};
}

static int finite4(const cl_float4 *v) {
  return isfinite(v->s[0]) && isfinite(v->s[1]) && isfinite(v->s[2]) && isfinite(v->s[3]);
}

/* ---- layout ---- */

#define MEDIA_HOST_STORE(x) host[n++] = (wl_u32)(x);
static void test_media_layout_device_matches_host(void **state) {
  /* wl_medium (48 B): every size and offset agrees between gcc and the OpenCL compiler */
  wl_cl *cl = wl_test_cl(state);
  wl_u32 host[WL_MEDIA_LAYOUT_COUNT];
  size_t n = 0;
  WL_MEDIA_LAYOUT_LIST(MEDIA_HOST_STORE, offsetof)
  assert_int_equal(n, WL_MEDIA_LAYOUT_COUNT);
  assert_int_equal(host[0], 48);
  wl_test_layout_probe(cl, "tests/media_test.cl", "t_media_layout", host, n);
}

/* ---- presets and validation (host only) ---- */

static void test_media_presets_match_sources(void **state) {
  /* sigma_a = Pope & Fry at 680/550/440 nm; 10 m of clear water passes 0.568 of green
   * (WATER.md); blue > green > red for every water preset; scattering grows clear <
   * coastal < turbid and the green channel's sigma_s equals Petzold's b within b_w */
  (void)state;
  char err[256];
  wl_medium m[3];
  const char *names[3] = {"water_clear", "water_coastal", "water_turbid"};
  const double petzold_b[3] = {0.037, 0.219, 1.824};
  for (int i = 0; i < 3; ++i) {
    assert_int_equal(wl_medium_preset(names[i], &m[i], err, sizeof err), CL_SUCCESS);
    assert_true(fabs(m[i].sigma_a.s[0] - 0.465) < 1e-6);
    assert_true(fabs(m[i].sigma_a.s[1] - 0.0565) < 1e-7);
    assert_true(fabs(m[i].sigma_a.s[2] - 0.00635) < 1e-8);
    double tr[3];
    wl_medium_transmittance(&m[i], 10.0, tr);
    assert_true(tr[2] > tr[1] && tr[1] > tr[0]);
    /* green sigma_s = b_w(550) + b - b_w(520): within 1e-3 of Petzold's b */
    assert_true(fabs(m[i].sigma_s.s[1] - petzold_b[i]) < 1e-3);
    assert_true(m[i].g > 0.8f && m[i].g <= 0.924f);
    assert_true(m[i].flags & WL_MEDF_SCATTERS);
    assert_true(m[i].flags & WL_MEDF_CHROMATIC);
    assert_false(m[i].flags & WL_MEDF_DELTA_PHASE);
    assert_int_equal(wl_medium_validate(&m[i], err, sizeof err), CL_SUCCESS);
  }
  assert_true(m[0].sigma_s.s[1] < m[1].sigma_s.s[1] && m[1].sigma_s.s[1] < m[2].sigma_s.s[1]);
  /* absorption alone over 10 m, green: e^{-0.565} = 0.568 (WATER.md) */
  assert_true(fabs(exp(-10.0 * m[0].sigma_a.s[1]) - 0.568) < 5e-4);
  /* the interpolated table and Morel's formula at WATER.md's own points */
  assert_true(fabs(wl_water_absorption(650) - 0.340) < 1e-12);
  assert_true(fabs(wl_water_absorption(525) - 0.5 * (0.0204 + 0.0565)) < 1e-12);
  assert_true(fabs(wl_water_scattering(450) - 0.0046) < 1e-4);
  assert_true(fabs(wl_water_scattering(550) - 0.0019) < 1e-4);
  wl_medium w, v;
  assert_int_equal(wl_medium_preset("water", &w, err, sizeof err), CL_SUCCESS);
  assert_memory_equal(&w, &m[0], sizeof w);
  assert_int_equal(wl_medium_preset("vacuum", &v, err, sizeof err), CL_SUCCESS);
  assert_int_equal(v.flags, 0);
  assert_int_equal(wl_medium_preset("water_muddy", &w, err, sizeof err), WL_ERR_SCENE);
  assert_non_null(strstr(err, "water_muddy"));
  assert_non_null(strstr(err, "water_turbid"));
  assert_null(strchr(err, '\n'));
  assert_int_equal(wl_medium_preset_count(), 5);
  assert_string_equal(wl_medium_preset_name(0), "water_clear");
  assert_null(wl_medium_preset_name(5));
}

static void test_media_validation_rejects_bad_values(void **state) {
  /* negative, NaN, infinite, huge sigma and |g| > 1 or NaN g fail with one line naming the
   * value; the boundary values (0, the limit, g = +-1) pass */
  (void)state;
  typedef struct {
    float sa[3], ss[3], g;
    int ok;
    const char *needle;
  } vcase;
  const float big = WL_MEDIUM_SIGMA_MAX;
  const vcase cases[] = {
      {{0, 0, 0}, {0, 0, 0}, 0.0f, 1, NULL},
      {{big, 0, 0}, {0, big, 0}, 1.0f, 1, NULL},
      {{0.1f, 0.1f, 0.1f}, {0, 0, 0}, -1.0f, 1, NULL},
      {{0.1f, -0.5f, 0.1f}, {0, 0, 0}, 0.0f, 0, "sigma_a[1] = -0.5"},
      {{0.1f, 0.1f, 0.1f}, {0, 0, NAN}, 0.0f, 0, "sigma_s[2] is not a number"},
      {{INFINITY, 0.1f, 0.1f}, {0, 0, 0}, 0.0f, 0, "sigma_a[0] = inf"},
      {{0.1f, 0.1f, 2e5f}, {0, 0, 0}, 0.0f, 0, "sigma_a[2] = 200000: more than the limit"},
      {{0, 0, 0}, {0, 6e4f, 0}, 0.0f, 1, NULL},
      {{0, 5e4f, 0}, {0, 6e4f, 0}, 0.0f, 0, "sigma_t[1]"},
      {{0, 0, 0}, {1, 1, 1}, 1.5f, 0, "g = 1.5: |g| must be <= 1"},
      {{0, 0, 0}, {1, 1, 1}, -1.0001f, 0, "|g| must be <= 1"},
      {{0, 0, 0}, {1, 1, 1}, NAN, 0, "g is not a number"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    wl_medium m;
    memset(&m, 0xab, sizeof m);
    char err[256] = "";
    cl_int e = wl_medium_set(&m, cases[i].sa, cases[i].ss, cases[i].g, err, sizeof err);
    if (cases[i].ok) {
      if (e) print_error("case %zu: %s\n", i, err);
      assert_int_equal(e, CL_SUCCESS);
      assert_int_equal(m.pad0, 0);
      assert_int_equal(m.sigma_a.s[3], 0);
    } else {
      if (!strstr(err, cases[i].needle)) print_error("case %zu: '%s'\n", i, err);
      assert_int_equal(e, WL_ERR_SCENE);
      assert_non_null(strstr(err, cases[i].needle));
      assert_null(strchr(err, '\n'));
    }
  }
  /* albedo form, scale, flags */
  wl_medium m;
  char err[256];
  const float st[3] = {1, 2, 4}, al[3] = {1, 0.5f, 0};
  assert_int_equal(wl_medium_set_albedo(&m, st, al, 0.3f, err, sizeof err), CL_SUCCESS);
  assert_true(m.sigma_s.s[0] == 1 && m.sigma_a.s[0] == 0);
  assert_true(m.sigma_s.s[1] == 1 && m.sigma_a.s[1] == 1);
  assert_true(m.sigma_s.s[2] == 0 && m.sigma_a.s[2] == 4);
  assert_int_equal(m.flags, WL_MEDF_SCATTERS | WL_MEDF_ABSORBS | WL_MEDF_CHROMATIC);
  const float bad_al[3] = {1.5f, 0, 0};
  assert_int_equal(wl_medium_set_albedo(&m, st, bad_al, 0.3f, err, sizeof err), WL_ERR_SCENE);
  assert_non_null(strstr(err, "albedo[0] = 1.5"));
  assert_int_equal(wl_medium_scale(&m, 2.0f, err, sizeof err), CL_SUCCESS);
  assert_true(m.sigma_a.s[2] == 8);
  assert_int_equal(wl_medium_scale(&m, -1.0f, err, sizeof err), WL_ERR_SCENE);
  assert_int_equal(wl_medium_scale(&m, 1e9f, err, sizeof err), WL_ERR_SCENE);
  m = med(0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f, -1.0f);
  assert_int_equal(m.flags, WL_MEDF_SCATTERS | WL_MEDF_ABSORBS | WL_MEDF_DELTA_PHASE);
}

/* ---- transmittance ---- */

static void test_media_transmittance_beer_lambert(void **state) {
  /* media_transmittance = e^{-sigma_t d} per channel (double reference) for sigma_t in
   * {0, 1e-6, 1e-3, 1, 1e2, 1e4, 1e5} and d in {0 .. 1e6, +INF}: relative error within
   * 8 ulp (1 + tau) (float exp and the product sigma_t d), or below FLT_MIN when the
   * reference underflows; never NaN */
  wl_cl *cl = wl_test_cl(state);
  const float sig[7] = {0, 1e-6f, 1e-3f, 1, 1e2f, 1e4f, 1e5f};
  const float ds[10] = {0, 1e-6f, 1e-3f, 0.5f, 1, 10, 1e3f, 1e5f, 1e6f, INFINITY};
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_tr");
  cl_mem bd = wl_test_buffer(cl, sizeof ds, ds), bo = wl_test_buffer(cl, sizeof(cl_float4) * 10, NULL);
  cl_uint n = 10;
  double worst = 0;
  for (int a = 0; a < 7; ++a)
    for (int b = 0; b < 7; b += 3) {
      /* channel sigma_t: sig[a] (all absorption), sig[b] split half/half, sig[6-a] scatter */
      wl_medium m = med(sig[a], sig[b] * 0.5f, 0, 0, sig[b] * 0.5f, sig[6 - a], 0.0f);
      cl_mem bm = wl_test_buffer(cl, sizeof m, &m);
      assert_int_equal(wl_cl_args(k, 4, WL_ARG(bm), WL_ARG(bd), WL_ARG(n), WL_ARG(bo)), CL_SUCCESS);
      wl_test_run(cl, k, n);
      cl_float4 out[10];
      wl_test_read(cl, bo, sizeof out, out);
      for (int i = 0; i < 10; ++i) {
        double ref[3];
        wl_medium_transmittance(&m, ds[i], ref);
        for (int c = 0; c < 3; ++c) {
          double st = (double)m.sigma_a.s[c] + m.sigma_s.s[c];
          double tau = st > 0 ? st * ds[i] : 0;
          double got = out[i].s[c];
          assert_true(isfinite(got));
          double tol = 8 * F32_EPS * (1 + (isfinite(tau) ? tau : 0)) * ref[c] + FLT_MIN;
          if (!(fabs(got - ref[c]) <= tol))
            print_error("sigma_t %g d %g: got %.9g ref %.9g\n", st, (double)ds[i], got, ref[c]);
          assert_true(fabs(got - ref[c]) <= tol);
          if (ref[c] > 1e-30) worst = fmax(worst, fabs(got / ref[c] - 1) / (1 + tau));
        }
        /* albedo of channel 0: sigma_s = 0 there */
        assert_true(out[i].s[3] == 0.0f);
      }
      wl_cl_release(cl, &bm, 0);
    }
  print_message("  transmittance: worst relative error / (1 + tau) = %.3g\n", worst);
  wl_cl_release(cl, &bd, 0);
  wl_cl_release(cl, &bo, 0);
  clReleaseKernel(k);
}

/* ---- Henyey-Greenstein ---- */

#define HG_N (1u << 19)
#define HG_LOGBINS 24 /* theta' geometric from 1e-5 to 0.1 rad */
#define HG_LINBINS 60 /* then linear in cos theta' down to -1 */
#define HG_BINS (1 + HG_LOGBINS + HG_LINBINS)
#define HG_PHI 24

/* bin edges in theta' (angle from the peak), increasing: edge[0] = 0 .. edge[HG_BINS] = pi */
static void hg_edges(double *edge) {
  edge[0] = 0;
  for (int i = 0; i <= HG_LOGBINS; ++i) edge[1 + i] = 1e-5 * pow(1e4, (double)i / HG_LOGBINS);
  double c0 = cos(0.1);
  for (int i = 1; i <= HG_LINBINS; ++i) edge[1 + HG_LOGBINS + i] = acos(c0 - (c0 + 1) * i / HG_LINBINS);
  edge[HG_BINS] = PI;
}

static void hg_check(wl_cl *cl, float g) {
  const double dn[3] = {0.3, -0.5, 0.81};
  double l = sqrt(dn[0] * dn[0] + dn[1] * dn[1] + dn[2] * dn[2]);
  cl_float4 dir = f4(dn[0] / l, dn[1] / l, dn[2] / l, 0);
  double d[3] = {dir.s[0], dir.s[1], dir.s[2]};
  cl_float4 *wi = malloc(HG_N * sizeof *wi), *aux = malloc(HG_N * sizeof *aux),
            *aux2 = malloc(HG_N * sizeof *aux2);
  assert_non_null(wi);
  assert_non_null(aux);
  assert_non_null(aux2);
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_hg_sample");
  cl_mem b1 = wl_test_buffer(cl, HG_N * sizeof *wi, NULL), b2 = wl_test_buffer(cl, HG_N * sizeof *wi, NULL),
         b3 = wl_test_buffer(cl, HG_N * sizeof *wi, NULL);
  cl_uint n = HG_N, seed = 77u + (cl_uint)(int)(g * 1000);
  assert_int_equal(wl_cl_args(k, 7, WL_ARG(dir), WL_ARG(g), WL_ARG(n), WL_ARG(seed), WL_ARG(b1),
                              WL_ARG(b2), WL_ARG(b3)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, b1, HG_N * sizeof *wi, wi);
  wl_test_read(cl, b2, HG_N * sizeof *wi, aux);
  wl_test_read(cl, b3, HG_N * sizeof *wi, aux2);
  /* a frame around dir for the azimuth */
  double t[3], b[3];
  {
    double h[3] = {fabs(d[0]) < 0.9 ? 1 : 0, fabs(d[0]) < 0.9 ? 0 : 1, 0};
    double dd = h[0] * d[0] + h[1] * d[1];
    for (int i = 0; i < 3; ++i) t[i] = h[i] - dd * d[i];
    double tl = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int i = 0; i < 3; ++i) t[i] /= tl;
    b[0] = d[1] * t[2] - d[2] * t[1];
    b[1] = d[2] * t[0] - d[0] * t[2];
    b[2] = d[0] * t[1] - d[1] * t[0];
  }
  static double obs[HG_BINS], expct[HG_BINS], ophi[HG_PHI], ephi[HG_PHI];
  double edge[HG_BINS + 1];
  hg_edges(edge);
  memset(obs, 0, sizeof obs);
  memset(ophi, 0, sizeof ophi);
  double sum_c = 0, worst_ratio = 0, worst_len = 0;
  int bad = 0;
  const double a = fabs(g), s = g < 0 ? -1 : 1;
  for (size_t i = 0; i < HG_N; ++i) {
    if (!finite4(&wi[i]) || !finite4(&aux[i]) || !finite4(&aux2[i]) || !(wi[i].s[3] > 0)) {
      if (bad++ < 3) print_error("g %g sample %zu not finite or pdf <= 0\n", (double)g, i);
      continue;
    }
    double w[3] = {wi[i].s[0], wi[i].s[1], wi[i].s[2]};
    /* angle from the peak direction s*dir, accurate for small angles: atan2(|x|, dot) */
    double c = w[0] * d[0] + w[1] * d[1] + w[2] * d[2];
    double cx[3] = {w[1] * d[2] - w[2] * d[1], w[2] * d[0] - w[0] * d[2], w[0] * d[1] - w[1] * d[0]};
    double sn = sqrt(cx[0] * cx[0] + cx[1] * cx[1] + cx[2] * cx[2]);
    double th = atan2(sn, s * c);
    int lo = 0, hi = HG_BINS;
    while (hi - lo > 1) {
      int mid = (lo + hi) / 2;
      if (th >= edge[mid]) lo = mid; else hi = mid;
    }
    obs[lo] += 1;
    double ph = atan2(w[0] * b[0] + w[1] * b[1] + w[2] * b[2], w[0] * t[0] + w[1] * t[1] + w[2] * t[2]);
    if (ph < 0) ph += 2 * PI;
    int pb = (int)(ph / (2 * PI) * HG_PHI);
    ophi[pb < HG_PHI ? pb : HG_PHI - 1] += 1;
    sum_c += aux[i].s[0];
    double pdf = wi[i].s[3];
    /* value / pdf = 1 for every evaluation path (directions, (wo, wi), cosine, pdf form) */
    const double vals[5] = {aux[i].s[2], aux[i].s[3], aux2[i].s[0], aux2[i].s[1], aux2[i].s[3]};
    /* the scalar form media_hg_eval(cos) sees cos rounded to float (half an ulp, 2^-25 near
     * 1): its relative error is up to 1.5 * 2 |g| 2^-25 / den, den = (1 - |g|)^2 + 2 |g| v;
     * the direction forms keep the small angle and must agree to float rounding (1e-3) */
    double om = 1 - a, den = pow(om * (1 + a) / (4 * PI * pdf), 2.0 / 3.0);
    double tol_cos = 1e-3 + 2 * 1.5 * 2 * a * F32_EPS / 2 / den;
    for (int v = 0; v < 5; ++v) {
      double tol = v == 2 ? tol_cos : 1e-3;
      if (v != 2) worst_ratio = fmax(worst_ratio, fabs(vals[v] / pdf - 1));
      if (fabs(vals[v] / pdf - 1) > tol && bad++ < 3)
        print_error("g %g sample %zu: value %d = %g, pdf %g (cos %.9g)\n", (double)g, i, v, vals[v], pdf, aux[i].s[0]);
    }
    worst_len = fmax(worst_len, fabs(aux2[i].s[2] - 1));
  }
  assert_int_equal(bad, 0);
  for (int j = 0; j < HG_BINS; ++j)
    expct[j] = (hg_cdf_peak(a, edge[j + 1]) - hg_cdf_peak(a, edge[j])) * HG_N;
  for (int j = 0; j < HG_PHI; ++j) ephi[j] = (double)HG_N / HG_PHI;
  int dof, dofp;
  double chi = wl_test_chi2(obs, expct, HG_BINS, &dof), crit = wl_test_chi2_crit(dof, Z_CRIT);
  double chip = wl_test_chi2(ophi, ephi, HG_PHI, &dofp), critp = wl_test_chi2_crit(dofp, Z_CRIT);
  /* mean cosine: E[cos] = g, Var = E[P2 moment] form: E[cos^2] = (1 + 2 g^2) / 3 */
  double mean_c = sum_c / HG_N, var = (1 + 2.0 * g * g) / 3 - (double)g * g;
  double se = sqrt(fmax(var, 0) / HG_N);
  print_message("  hg g=%+6.3f  chi2 %7.1f (dof %2d, crit %5.1f)  phi chi2 %5.1f (crit %5.1f)  "
                "mean cos %+.6f (se %.1e)  max|f/pdf-1| %.1e\n",
                (double)g, chi, dof, crit, chip, critp, mean_c, se, worst_ratio);
  assert_true(chi < crit);
  assert_true(chip < critp);
  assert_true(fabs(mean_c - g) <= Z_TOL * se + 4 * F32_EPS);
  assert_true(worst_ratio < 1e-3); /* float rounding of two evaluation orders */
  assert_true(worst_len < 1e-5);
  wl_cl_release(cl, &b1, 0);
  wl_cl_release(cl, &b2, 0);
  wl_cl_release(cl, &b3, 0);
  clReleaseKernel(k);
  free(wi);
  free(aux);
  free(aux2);
}

static void test_media_hg_sampling_matches_pdf(void **state) {
  /* g = 0, +-0.3, +-0.9, +-0.999: angle histogram (log bins near the peak) vs the CDF,
   * azimuth uniform, mean cosine = g within Z_TOL se, value/pdf = 1, no NaN/Inf */
  wl_cl *cl = wl_test_cl(state);
  const float gs[7] = {0.0f, 0.3f, -0.3f, 0.9f, -0.9f, 0.999f, -0.999f};
  for (int i = 0; i < 7; ++i) hg_check(cl, gs[i]);
}

static void test_media_hg_pdf_integrates_to_one(void **state) {
  /* 2 pi integral of p(theta) sin theta over [0, pi], 8-point Gauss-Legendre on 240 panels
   * geometric in the angle from the peak (1e-8 .. pi), of the device's values: 1 within
   * 1e-4 for g in {0, +-0.3, +-0.9, +-0.999, +-0.99999} (float values ~1e-6 relative; the
   * mass below 1e-8 rad is < 1e-5 even at g = 0.99999) */
  wl_cl *cl = wl_test_cl(state);
  static const double gx[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                               -0.1834346424956498, 0.1834346424956498, 0.5255324099163290,
                               0.7966664774136267, 0.9602898564975363};
  static const double gw[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066053314273,
                               0.3626837833783620, 0.3626837833783620, 0.3137066053314273,
                               0.2223810344533745, 0.1012285362903763};
  enum { PANELS = 240, NQ = PANELS * 8 };
  const float gs[9] = {0.0f, 0.3f, -0.3f, 0.9f, -0.9f, 0.999f, -0.999f, 0.99999f, -0.99999f};
  cl_float4 *wi = malloc(NQ * sizeof *wi);
  double *th = malloc(NQ * sizeof *th), *wt = malloc(NQ * sizeof *wt);
  float *val = malloc(NQ * sizeof *val);
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_hg_eval");
  cl_mem bw = wl_test_buffer(cl, NQ * sizeof *wi, NULL), bv = wl_test_buffer(cl, NQ * sizeof *val, NULL);
  cl_float4 dir = f4(0, 0, 1, 0);
  for (int gi = 0; gi < 9; ++gi) {
    float g = gs[gi];
    double s = g < 0 ? -1 : 1;
    for (int p = 0; p < PANELS; ++p) {
      double a0 = 1e-8 * pow(PI / 1e-8, (double)p / PANELS), a1 = 1e-8 * pow(PI / 1e-8, (double)(p + 1) / PANELS);
      for (int q = 0; q < 8; ++q) {
        double tp = 0.5 * (a0 + a1) + 0.5 * (a1 - a0) * gx[q]; /* angle from the peak */
        double theta = s > 0 ? tp : PI - tp;
        int j = p * 8 + q;
        th[j] = tp;
        wt[j] = 0.5 * (a1 - a0) * gw[q] * 2 * PI * sin(tp);
        wi[j] = f4(sin(theta), 0, cos(theta), 0);
        /* exact small-angle components: sin and cos of theta in double, rounded once */
      }
    }
    assert_int_equal(clEnqueueWriteBuffer(cl->queue, bw, CL_TRUE, 0, NQ * sizeof *wi, wi, 0, NULL, NULL), CL_SUCCESS);
    cl_uint n = NQ;
    assert_int_equal(wl_cl_args(k, 5, WL_ARG(dir), WL_ARG(g), WL_ARG(bw), WL_ARG(n), WL_ARG(bv)), CL_SUCCESS);
    wl_test_run(cl, k, n);
    wl_test_read(cl, bv, NQ * sizeof *val, val);
    double integral = 0, ref = 0;
    for (int j = 0; j < NQ; ++j) {
      assert_true(isfinite(val[j]) && val[j] >= 0);
      integral += wt[j] * val[j];
      ref += wt[j] * hg(cos(th[j]), fabs(g));
    }
    print_message("  hg g=%+8.5f  integral of the pdf %.7f (double reference quadrature %.7f)\n",
                  (double)g, integral, ref);
    assert_true(fabs(ref - 1) < 1e-5); /* the quadrature itself */
    assert_true(fabs(integral - 1) < 1e-4);
  }
  wl_cl_release(cl, &bw, 0);
  wl_cl_release(cl, &bv, 0);
  clReleaseKernel(k);
  free(wi);
  free(th);
  free(wt);
  free(val);
}

static void test_media_hg_delta_at_unit_g(void **state) {
  /* g = +1 returns the arriving direction, g = -1 its opposite, exactly, with pdf 0 (delta)
   * and value 0; nothing NaN */
  wl_cl *cl = wl_test_cl(state);
  enum { N = 256 };
  cl_float4 wi[N], aux[N], aux2[N];
  cl_float4 dir = f4(0.6, 0.0, -0.8, 0);
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_hg_sample");
  cl_mem b1 = wl_test_buffer(cl, sizeof wi, NULL), b2 = wl_test_buffer(cl, sizeof wi, NULL),
         b3 = wl_test_buffer(cl, sizeof wi, NULL);
  for (int sgn = -1; sgn <= 1; sgn += 2) {
    float g = (float)sgn;
    cl_uint n = N, seed = 5;
    assert_int_equal(wl_cl_args(k, 7, WL_ARG(dir), WL_ARG(g), WL_ARG(n), WL_ARG(seed), WL_ARG(b1),
                                WL_ARG(b2), WL_ARG(b3)),
                     CL_SUCCESS);
    wl_test_run(cl, k, n);
    wl_test_read(cl, b1, sizeof wi, wi);
    wl_test_read(cl, b2, sizeof wi, aux);
    wl_test_read(cl, b3, sizeof wi, aux2);
    for (int i = 0; i < N; ++i) {
      for (int c = 0; c < 3; ++c) assert_true(wi[i].s[c] == sgn * dir.s[c]);
      assert_true(wi[i].s[3] == 0.0f);
      assert_true(aux[i].s[0] == (float)sgn && aux[i].s[1] == 0.0f);
      assert_true(aux[i].s[2] == 0.0f && aux[i].s[3] == 0.0f && aux2[i].s[0] == 0.0f);
    }
  }
  wl_cl_release(cl, &b1, 0);
  wl_cl_release(cl, &b2, 0);
  wl_cl_release(cl, &b3, 0);
  clReleaseKernel(k);
}

/* ---- free flight ---- */

typedef struct {
  cl_float4 *ev, *wt, *tr;
} ff_out;

static void ff_run(wl_cl *cl, const wl_medium *m, cl_float4 chan_w, float t_max, cl_uint n,
                   cl_uint seed, ff_out *o) {
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_distance");
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m);
  cl_mem b1 = wl_test_buffer(cl, n * sizeof(cl_float4), NULL), b2 = wl_test_buffer(cl, n * sizeof(cl_float4), NULL),
         b3 = wl_test_buffer(cl, n * sizeof(cl_float4), NULL);
  assert_int_equal(wl_cl_args(k, 8, WL_ARG(bm), WL_ARG(chan_w), WL_ARG(t_max), WL_ARG(n), WL_ARG(seed),
                              WL_ARG(b1), WL_ARG(b2), WL_ARG(b3)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, b1, n * sizeof(cl_float4), o->ev);
  wl_test_read(cl, b2, n * sizeof(cl_float4), o->wt);
  wl_test_read(cl, b3, n * sizeof(cl_float4), o->tr);
  cl_mem *bs[4] = {&bm, &b1, &b2, &b3};
  for (int i = 0; i < 4; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(k);
}

/* The channel probabilities media.h documents: 3/4 proportional to w, 1/4 uniform. */
static void chan_probs(const cl_float4 *w, double p[3]) {
  double s = 0;
  for (int c = 0; c < 3; ++c) s += fmax(w->s[c], 0);
  for (int c = 0; c < 3; ++c) p[c] = s > 0 ? 0.75 * fmax(w->s[c], 0) / s + 0.25 / 3 : 1.0 / 3;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

#define FF_N (1u << 17)
static void test_media_free_flight_follows_exponential(void **state) {
  /* t_max = +INF: the distances' empirical CDF is within the Kolmogorov-Smirnov critical
   * value (alpha 1e-5) of 1 - e^{-sigma t} for grey sigma_t = 1e-6, 1, 1e4, and of the
   * mixture sum_c p_c (1 - e^{-sigma_c t}) for chromatic media; every event a scatter with
   * finite t, pdf, weights */
  wl_cl *cl = wl_test_cl(state);
  typedef struct {
    float st[3];
    cl_float4 w;
  } kcase;
  const kcase cases[] = {
      {{1e-6f, 1e-6f, 1e-6f}, {{1, 1, 1, 0}}},
      {{1, 1, 1}, {{1, 1, 1, 0}}},
      {{1e4f, 1e4f, 1e4f}, {{1, 1, 1, 0}}},
      {{0.2f, 1, 5}, {{1, 1, 1, 0}}},
      {{0.2f, 1, 5}, {{1, 0.1f, 0.01f, 0}}},
      {{1e-6f, 1, 1e4f}, {{0.3f, 3, 0, 0}}},
  };
  ff_out o = {malloc(FF_N * sizeof(cl_float4)), malloc(FF_N * sizeof(cl_float4)), malloc(FF_N * sizeof(cl_float4))};
  double *t = malloc(FF_N * sizeof *t);
  for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ++ci) {
    const kcase *kc = &cases[ci];
    wl_medium m = med(kc->st[0] * 0.5f, kc->st[1] * 0.5f, kc->st[2] * 0.5f, kc->st[0] * 0.5f,
                      kc->st[1] * 0.5f, kc->st[2] * 0.5f, 0.0f);
    double sig[3], p[3];
    for (int c = 0; c < 3; ++c) sig[c] = (double)m.sigma_a.s[c] + m.sigma_s.s[c];
    chan_probs(&kc->w, p);
    ff_run(cl, &m, kc->w, INFINITY, FF_N, 1000 + (cl_uint)ci, &o);
    int bad = 0;
    for (size_t i = 0; i < FF_N; ++i) {
      if (!finite4(&o.ev[i]) || !finite4(&o.wt[i]) || !finite4(&o.tr[i]) || o.ev[i].s[2] != 1.0f ||
          !(o.ev[i].s[1] > 0))
        ++bad;
      t[i] = o.ev[i].s[0];
    }
    assert_int_equal(bad, 0);
    qsort(t, FF_N, sizeof *t, cmp_double);
    double dmax = 0;
    for (size_t i = 0; i < FF_N; ++i) {
      double F = 0;
      for (int c = 0; c < 3; ++c) F += p[c] * -expm1(-sig[c] * t[i]);
      dmax = fmax(dmax, fmax(fabs(F - (double)i / FF_N), fabs(F - (double)(i + 1) / FF_N)));
    }
    double crit = KS_C / sqrt((double)FF_N);
    print_message("  free flight sigma_t (%g, %g, %g) p (%.3f %.3f %.3f): KS D %.5f (crit %.5f)\n",
                  sig[0], sig[1], sig[2], p[0], p[1], p[2], dmax, crit);
    assert_true(dmax < crit);
  }
  free(o.ev);
  free(o.wt);
  free(o.tr);
  free(t);
}

static double int_t_exp(double s, double T) {
  /* integral_0^T t e^{-s t} dt = (1 - e^{-x}(1 + x)) / s^2, x = s T (series for small x) */
  double x = s * T;
  if (x < 1e-3) return T * T * (0.5 - x / 3 + x * x / 8);
  return (1 - exp(-x) * (1 + x)) / (s * s);
}

static void test_media_free_flight_weights_unbiased(void **state) {
  /* per channel: E[weight; pass] = Tr(t_max), E[weight; scatter] = albedo (1 - Tr(t_max)),
   * E[weight t; scatter] = sigma_s integral_0^t_max t e^{-sigma_t t} dt, E[coll; scatter] =
   * 1 - Tr; the pass frequency = sum_c p_c Tr_c(t_max) (binomial); uniform and skewed
   * channel choice; sigma_t from 1e-6 to 1e4, t_max up to 1e6; every weight within the
   * bound the defensive channel mix gives (12, scatter 12 albedo) */
  wl_cl *cl = wl_test_cl(state);
  typedef struct {
    float sa[3], ss[3], t_max;
    cl_float4 w;
  } ucase;
  const ucase cases[] = {
      {{0.1f, 0.5f, 2}, {0.5f, 1, 3}, 1.0f, {{1, 1, 1, 0}}},
      {{0.1f, 0.5f, 2}, {0.5f, 1, 3}, 1.0f, {{0.2f, 1, 3, 0}}},
      {{1e-6f, 1, 5e3f}, {1e-6f, 0.5f, 5e3f}, 1e6f, {{1, 1, 1, 0}}},
      {{1e-7f, 0.01f, 0.3f}, {4e-7f, 0.02f, 0.1f}, 1e6f, {{1, 0.5f, 0.1f, 0}}},
      {{0.05f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.2f}, 3.0f, {{1, 1, 1, 0}}}, /* vacuum in G */
  };
  ff_out o = {malloc(FF_N * sizeof(cl_float4)), malloc(FF_N * sizeof(cl_float4)), malloc(FF_N * sizeof(cl_float4))};
  for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ++ci) {
    const ucase *uc = &cases[ci];
    wl_medium m = med(uc->sa[0], uc->sa[1], uc->sa[2], uc->ss[0], uc->ss[1], uc->ss[2], 0.0f);
    ff_run(cl, &m, uc->w, uc->t_max, FF_N, 2000 + (cl_uint)ci, &o);
    double p[3], tr[3], al[3];
    chan_probs(&uc->w, p);
    wl_medium_transmittance(&m, uc->t_max, tr);
    wl_medium_albedo(&m, al);
    /* sums per channel: [0] pass weight, [1] scatter weight, [2] scatter weight * t, [3] coll */
    double s1[4][3] = {{0}}, s2[4][3] = {{0}}, npass = 0;
    int bad = 0;
    for (size_t i = 0; i < FF_N; ++i) {
      if (!finite4(&o.ev[i]) || !finite4(&o.wt[i]) || !finite4(&o.tr[i])) ++bad;
      int sc = o.ev[i].s[2] != 0.0f;
      double tt = o.ev[i].s[0];
      if (!sc) {
        npass += 1;
        if (tt != uc->t_max) ++bad;
      } else if (!(tt >= 0 && tt < uc->t_max)) {
        ++bad;
      }
      for (int c = 0; c < 3; ++c) {
        double w = o.wt[i].s[c];
        /* every p_c >= 1/12 bounds each weight: pass <= 12, scatter <= 12 albedo_c */
        if (!(w >= 0 && w <= 12 * (sc ? al[c] : 1) * (1 + 1e-5) + 1e-30)) ++bad;
        double coll = c == 0 ? o.wt[i].s[3] : c == 1 ? o.tr[i].s[3] : -1;
        double x[4] = {sc ? 0 : w, sc ? w : 0, sc ? w * tt / uc->t_max : 0, sc && coll >= 0 ? coll : 0};
        for (int q = 0; q < 4; ++q) {
          s1[q][c] += x[q];
          s2[q][c] += x[q] * x[q];
        }
      }
    }
    assert_int_equal(bad, 0);
    double pp = 0;
    for (int c = 0; c < 3; ++c) pp += p[c] * tr[c];
    double se_pass = sqrt(pp * (1 - pp) / FF_N);
    print_message("  case %zu: pass fraction %.5f expected %.5f (se %.1e)\n", ci, npass / FF_N, pp, se_pass);
    assert_true(fabs(npass / FF_N - pp) <= Z_TOL * se_pass + 1e-9);
    for (int c = 0; c < 3; ++c) {
      double st = (double)m.sigma_a.s[c] + m.sigma_s.s[c];
      double ref[4] = {tr[c], al[c] * (1 - tr[c]), m.sigma_s.s[c] * int_t_exp(st, uc->t_max) / uc->t_max,
                       1 - tr[c]};
      for (int q = 0; q < 4; ++q) {
        if (q == 3 && c == 2) continue; /* coll.z is not read back */
        double mean = s1[q][c] / FF_N;
        double se = sqrt(fmax(s2[q][c] / FF_N - mean * mean, 0) / FF_N);
        double tol = Z_TOL * se + 1e-5 * fabs(ref[q]) + 1e-30;
        if (!(fabs(mean - ref[q]) <= tol) || getenv("WL_TEST_VERBOSE"))
          print_message("    ch %d estimator %d: mean %.6g ref %.6g se %.2g\n", c, q, mean, ref[q], se);
        assert_true(fabs(mean - ref[q]) <= tol);
      }
    }
  }
  free(o.ev);
  free(o.wt);
  free(o.tr);
}

/* ---- single scattering out of a slab ---- */

/* Reflected single-scattered radiance per unit incident irradiance, leaving at mu:
 * albedo p(-mu) (1 - e^{-tau (1 + 1/mu)}) / (1 + mu) (closed form of the depth integral). */
static double slab_l(double al, double st, double H, double g, double mu) {
  return al * hg(-mu, g) * -expm1(-st * H * (1 + 1 / mu)) / (1 + mu);
}

#define SLAB_N (1u << 20)
#define SLAB_BINS 20
static void test_media_single_scattering_slab(void **state) {
  /* A collimated beam enters a slab (thickness H, index-matched) at normal incidence; one
   * scattering (free flight + HG) then escape with Tr: the reflected flux per mu bin equals
   * 2 pi integral albedo p(-mu) mu (1 - e^{-tau (1 + 1/mu)}) / (1 + mu) dmu (Simpson in
   * double), and the next-event radiance estimate at three mu equals the closed form, per
   * channel, within Z_TOL se; finite slabs and a semi-infinite one (H = +INF, where the
   * bracket is 1; its blue channel, sigma_t = 2e-6, is a nearly transparent half-space) */
  wl_cl *cl = wl_test_cl(state);
  typedef struct {
    float sa[3], ss[3], g, H;
  } scase;
  const scase cases[] = {
      {{0.5f, 0.2f, 0.05f}, {0.5f, 1.0f, 2.0f}, 0.3f, 1.0f},
      {{0.1f, 0.1f, 3.0f}, {2.0f, 0.3f, 1.0f}, -0.5f, 2.0f},
      {{0.02f, 0.02f, 0.02f}, {0.3f, 0.3f, 0.3f}, 0.9f, 5.0f},
      {{0.4f, 0.04f, 1e-6f}, {0.6f, 0.5f, 1e-6f}, 0.6f, INFINITY}, /* semi-infinite */
  };
  cl_float4 *hist = malloc(SLAB_N * sizeof *hist), *pt = malloc(3 * SLAB_N * sizeof *pt);
  assert_non_null(hist);
  assert_non_null(pt);
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_slab");
  cl_mem bh = wl_test_buffer(cl, SLAB_N * sizeof *hist, NULL), bp = wl_test_buffer(cl, 3 * SLAB_N * sizeof *pt, NULL);
  const double mus[3] = {0.2, 0.6, 0.95};
  cl_float4 mu4 = f4(mus[0], mus[1], mus[2], 0);
  for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ++ci) {
    const scase *sc = &cases[ci];
    wl_medium m = med(sc->sa[0], sc->sa[1], sc->sa[2], sc->ss[0], sc->ss[1], sc->ss[2], sc->g);
    cl_mem bm = wl_test_buffer(cl, sizeof m, &m);
    cl_uint n = SLAB_N, seed = 3000 + (cl_uint)ci;
    float H = sc->H;
    assert_int_equal(wl_cl_args(k, 7, WL_ARG(bm), WL_ARG(H), WL_ARG(mu4), WL_ARG(n), WL_ARG(seed),
                                WL_ARG(bh), WL_ARG(bp)),
                     CL_SUCCESS);
    wl_test_run(cl, k, n);
    wl_test_read(cl, bh, SLAB_N * sizeof *hist, hist);
    wl_test_read(cl, bp, 3 * SLAB_N * sizeof *pt, pt);
    static double s1[SLAB_BINS][3], s2[SLAB_BINS][3];
    double q1[3][3] = {{0}}, q2[3][3] = {{0}};
    memset(s1, 0, sizeof s1);
    memset(s2, 0, sizeof s2);
    for (size_t i = 0; i < SLAB_N; ++i) {
      assert_true(finite4(&hist[i]));
      double mu = hist[i].s[0];
      if (mu > 0) {
        int b = (int)(mu * SLAB_BINS);
        b = b >= SLAB_BINS ? SLAB_BINS - 1 : b;
        for (int c = 0; c < 3; ++c) {
          s1[b][c] += hist[i].s[1 + c];
          s2[b][c] += (double)hist[i].s[1 + c] * hist[i].s[1 + c];
        }
      }
      for (int j = 0; j < 3; ++j)
        for (int c = 0; c < 3; ++c) {
          double v = pt[3 * i + j].s[c];
          assert_true(isfinite(v));
          q1[j][c] += v;
          q2[j][c] += v * v;
        }
    }
    double al[3];
    wl_medium_albedo(&m, al);
    double worst_z = 0, total_mc[3] = {0}, total_ref[3] = {0};
    for (int c = 0; c < 3; ++c) {
      double st = (double)m.sigma_a.s[c] + m.sigma_s.s[c];
      for (int b = 0; b < SLAB_BINS; ++b) {
        /* composite Simpson, 400 intervals per bin */
        const int K = 400;
        double lo = (double)b / SLAB_BINS, h = 1.0 / SLAB_BINS / K, ref = 0;
        for (int j = 0; j <= K; ++j) {
          double mu = lo + j * h, wgt = (j == 0 || j == K) ? 1 : (j % 2 ? 4 : 2);
          double f = mu > 0 ? 2 * PI * mu * slab_l(al[c], st, sc->H, sc->g, mu) : 0;
          ref += wgt * f;
        }
        ref *= h / 3;
        double mean = s1[b][c] / SLAB_N, se = sqrt(fmax(s2[b][c] / SLAB_N - mean * mean, 0) / SLAB_N);
        double z = fabs(mean - ref) / (se + 1e-300);
        worst_z = fmax(worst_z, z);
        total_mc[c] += mean;
        total_ref[c] += ref;
        if (!(fabs(mean - ref) <= Z_TOL * se + 1e-7 * ref))
          print_error("case %zu ch %d bin %d: mc %.6g ref %.6g se %.2g\n", ci, c, b, mean, ref, se);
        assert_true(fabs(mean - ref) <= Z_TOL * se + 1e-7 * ref);
      }
      for (int j = 0; j < 3; ++j) {
        double ref = slab_l(al[c], st, sc->H, sc->g, mus[j]);
        double mean = q1[j][c] / SLAB_N, se = sqrt(fmax(q2[j][c] / SLAB_N - mean * mean, 0) / SLAB_N);
        worst_z = fmax(worst_z, fabs(mean - ref) / (se + 1e-300));
        if (!(fabs(mean - ref) <= Z_TOL * se + 1e-6 * ref))
          print_error("case %zu ch %d mu %.2f: L mc %.6g ref %.6g se %.2g\n", ci, c, mus[j], mean, ref, se);
        assert_true(fabs(mean - ref) <= Z_TOL * se + 1e-6 * ref);
      }
    }
    print_message("  slab %zu (g %+.1f, H %.0f m): single-scatter reflectance rgb MC (%.5f %.5f %.5f) "
                  "closed form (%.5f %.5f %.5f), worst |z| %.2f\n",
                  ci, (double)sc->g, (double)sc->H, total_mc[0], total_mc[1], total_mc[2], total_ref[0],
                  total_ref[1], total_ref[2], worst_z);
    wl_cl_release(cl, &bm, 0);
  }
  wl_cl_release(cl, &bh, 0);
  wl_cl_release(cl, &bp, 0);
  clReleaseKernel(k);
  free(hist);
  free(pt);
}

/* ---- white furnace ---- */

#define FURN_N (1u << 17)
static void furnace_run(wl_cl *cl, const wl_medium *m, float radius, cl_uint mode, cl_uint seed,
                        double mean[3], double se[3], double *steps) {
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_furnace");
  cl_float4 *out = malloc(FURN_N * sizeof *out);
  assert_non_null(out);
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m), bo = wl_test_buffer(cl, FURN_N * sizeof *out, NULL);
  cl_uint maxs = 100000, n = FURN_N;
  assert_int_equal(wl_cl_args(k, 7, WL_ARG(bm), WL_ARG(radius), WL_ARG(mode), WL_ARG(maxs), WL_ARG(n),
                              WL_ARG(seed), WL_ARG(bo)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bo, FURN_N * sizeof *out, out);
  double s1[3] = {0}, s2[3] = {0}, st = 0;
  int capped = 0;
  for (size_t i = 0; i < FURN_N; ++i) {
    assert_true(finite4(&out[i]));
    if (out[i].s[3] < 0) ++capped;
    st += out[i].s[3];
    for (int c = 0; c < 3; ++c) {
      s1[c] += out[i].s[c];
      s2[c] += (double)out[i].s[c] * out[i].s[c];
    }
  }
  assert_int_equal(capped, 0);
  for (int c = 0; c < 3; ++c) {
    mean[c] = s1[c] / FURN_N;
    se[c] = sqrt(fmax(s2[c] / FURN_N - mean[c] * mean[c], 0) / FURN_N);
  }
  *steps = st / FURN_N;
  wl_cl_release(cl, &bm, 0);
  wl_cl_release(cl, &bo, 0);
  clReleaseKernel(k);
  free(out);
}

static void test_media_furnace_conserves_energy(void **state) {
  /* a sphere (R = 1 m) of albedo-1 medium under uniform radiance 1: every walk's mean
   * exiting weight is 1 per channel within Z_TOL se, grey or chromatic, any g, path-tracing
   * weights (mode 0) and analog photons with roulette (mode 1); with absorption, modes 0
   * and 1 estimate the same value */
  wl_cl *cl = wl_test_cl(state);
  typedef struct {
    float sa[3], ss[3], g;
    cl_uint mode;
  } fcase;
  const fcase cases[] = {
      {{0, 0, 0}, {3, 3, 3}, 0.0f, 0},  {{0, 0, 0}, {1, 2, 4}, 0.7f, 0},
      {{0, 0, 0}, {5, 5, 5}, -0.5f, 1}, {{0, 0, 0}, {1, 2, 4}, 0.3f, 1},
      {{0, 0, 0}, {2, 2, 2}, 0.999f, 0},  {{0, 0, 0}, {3, 6, 12}, 0.5f, 0},
      {{0, 0, 0}, {3, 6, 12}, -0.3f, 1},
  };
  for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ++ci) {
    const fcase *fc = &cases[ci];
    wl_medium m = med(fc->sa[0], fc->sa[1], fc->sa[2], fc->ss[0], fc->ss[1], fc->ss[2], fc->g);
    double mean[3], se[3], steps;
    furnace_run(cl, &m, 1.0f, fc->mode, 4000 + (cl_uint)ci, mean, se, &steps);
    print_message("  furnace sigma_s (%g %g %g) g %+.3f mode %u: mean weight (%.5f %.5f %.5f) "
                  "se (%.1e %.1e %.1e), %.1f scatterings a walk\n",
                  (double)fc->ss[0], (double)fc->ss[1], (double)fc->ss[2], (double)fc->g, fc->mode,
                  mean[0], mean[1], mean[2], se[0], se[1], se[2], steps);
    for (int c = 0; c < 3; ++c) assert_true(fabs(mean[c] - 1) <= Z_TOL * se[c] + 1e-5);
  }
  /* absorbing: both estimators agree */
  wl_medium m = med(0.2f, 0.5f, 1.0f, 1.0f, 2.0f, 3.0f, 0.5f);
  double m0[3], e0[3], m1[3], e1[3], st0, st1;
  furnace_run(cl, &m, 1.0f, 0, 4100, m0, e0, &st0);
  furnace_run(cl, &m, 1.0f, 1, 4101, m1, e1, &st1);
  print_message("  absorbing sphere: path weights (%.5f %.5f %.5f) analog (%.5f %.5f %.5f)\n", m0[0],
                m0[1], m0[2], m1[0], m1[1], m1[2]);
  for (int c = 0; c < 3; ++c) {
    assert_true(m0[c] < 1 && m1[c] < 1);
    assert_true(fabs(m0[c] - m1[c]) <= Z_TOL * sqrt(e0[c] * e0[c] + e1[c] * e1[c]));
  }
}

/* ---- segment sampling towards a point light ---- */

#define SEG_N (1u << 18)
typedef struct {
  double o[3], d[3], l[3], t0, t1;
} seg_geom;

static double seg_f(const wl_medium *m, const seg_geom *s, int c, double t) {
  double x[3], v[3], r2 = 0, cs = 0;
  for (int i = 0; i < 3; ++i) {
    x[i] = s->o[i] + t * s->d[i];
    v[i] = s->l[i] - x[i];
    r2 += v[i] * v[i];
  }
  double r = sqrt(r2);
  for (int i = 0; i < 3; ++i) cs += s->d[i] * v[i] / r;
  double st = (double)m->sigma_a.s[c] + m->sigma_s.s[c];
  return exp(-st * t) * m->sigma_s.s[c] * hg(cs, m->g) * exp(-st * r) / r2;
}

static void seg_run(wl_cl *cl, const wl_medium *m, const seg_geom *s, cl_uint mode, cl_uint strata,
                    cl_float4 *out, cl_float4 *est) {
  cl_kernel k = wl_test_kernel(cl, "tests/media_test.cl", "t_media_segment");
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m);
  cl_mem b1 = wl_test_buffer(cl, SEG_N * sizeof *out, NULL), b2 = wl_test_buffer(cl, SEG_N * sizeof *out, NULL);
  cl_float4 o = f4(s->o[0], s->o[1], s->o[2], 0), d = f4(s->d[0], s->d[1], s->d[2], 0),
            l = f4(s->l[0], s->l[1], s->l[2], 0);
  float t0 = (float)s->t0, t1 = (float)s->t1;
  cl_uint n = SEG_N, seed = 5000 + mode;
  assert_int_equal(wl_cl_args(k, 12, WL_ARG(bm), WL_ARG(o), WL_ARG(d), WL_ARG(t0), WL_ARG(t1), WL_ARG(l),
                              WL_ARG(mode), WL_ARG(strata), WL_ARG(n), WL_ARG(seed), WL_ARG(b1), WL_ARG(b2)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, b1, SEG_N * sizeof *out, out);
  wl_test_read(cl, b2, SEG_N * sizeof *out, est);
  wl_cl_release(cl, &bm, 0);
  wl_cl_release(cl, &b1, 0);
  wl_cl_release(cl, &b2, 0);
  clReleaseKernel(k);
}

static void test_media_segment_sampling_towards_light(void **state) {
  /* equiangular t follows its CDF (atan((t - delta)/D) - theta_a)/(theta_b - theta_a)
   * (chi-square, 40 bins); in a nearly transparent isotropic medium every equiangular
   * estimate equals sigma_s (theta_b - theta_a) / (4 pi D) (zero variance); in a chromatic
   * HG medium the equiangular, truncated-exponential and stratified estimates of the
   * in-scattered radiance all equal the quadrature of the integrand (Simpson, double) */
  wl_cl *cl = wl_test_cl(state);
  const seg_geom s = {{0.1, -0.2, 0.3}, {0.6, 0.0, 0.8}, {1.5, 0.9, 1.2}, 0.25, 4.0};
  cl_float4 *out = malloc(SEG_N * sizeof *out), *est = malloc(SEG_N * sizeof *est);
  assert_non_null(out);
  assert_non_null(est);
  /* geometry in double */
  double op[3], delta = 0, D2 = 0;
  for (int i = 0; i < 3; ++i) op[i] = s.l[i] - s.o[i], delta += op[i] * s.d[i];
  for (int i = 0; i < 3; ++i) D2 += (op[i] - delta * s.d[i]) * (op[i] - delta * s.d[i]);
  double D = sqrt(D2), ta = atan((s.t0 - delta) / D), tb = atan((s.t1 - delta) / D);
  /* 1. nearly transparent isotropic: zero-variance check (sigma_t 1e-6: Tr >= 1 - 1e-5) */
  wl_medium thin = med(0, 0, 0, 1e-6f, 1e-6f, 1e-6f, 0.0f);
  seg_run(cl, &thin, &s, 0, 1, out, est);
  double exact = 1e-6 * (tb - ta) / (4 * PI * D) * 1.0, worst = 0;
  static double obs[40], expct[40];
  memset(obs, 0, sizeof obs);
  for (size_t i = 0; i < SEG_N; ++i) {
    assert_true(finite4(&out[i]) && finite4(&est[i]));
    assert_true(out[i].s[1] > 0); /* > 0: the two pdf functions agree */
    double t = out[i].s[0];
    assert_true(t >= s.t0 && t <= s.t1);
    int b = (int)((t - s.t0) / (s.t1 - s.t0) * 40);
    obs[b < 40 ? b : 39] += 1;
    for (int c = 0; c < 3; ++c) worst = fmax(worst, fabs(est[i].s[c] / exact - 1));
  }
  for (int b = 0; b < 40; ++b) {
    double a0 = s.t0 + (s.t1 - s.t0) * b / 40, a1 = s.t0 + (s.t1 - s.t0) * (b + 1) / 40;
    expct[b] = (atan((a1 - delta) / D) - atan((a0 - delta) / D)) / (tb - ta) * SEG_N;
  }
  int dof;
  double chi = wl_test_chi2(obs, expct, 40, &dof), crit = wl_test_chi2_crit(dof, Z_CRIT);
  print_message("  equiangular: chi2 %.1f (dof %d, crit %.1f); transparent medium: worst |est/exact - 1| %.2e\n",
                chi, dof, crit, worst);
  assert_true(chi < crit);
  assert_true(worst < 2e-4); /* Tr^2 >= 1 - 1e-5, float tan/atan and pdf rounding ~1e-5 */
  /* 2. chromatic HG medium: three estimators vs the quadrature */
  wl_medium m = med(0.1f, 0.3f, 1.0f, 0.5f, 0.5f, 0.5f, 0.5f);
  double ref[3];
  for (int c = 0; c < 3; ++c) {
    const int K = 20000;
    double h = (s.t1 - s.t0) / K, acc = 0;
    for (int j = 0; j <= K; ++j) acc += ((j == 0 || j == K) ? 1 : (j % 2 ? 4 : 2)) * seg_f(&m, &s, c, s.t0 + j * h);
    ref[c] = acc * h / 3;
  }
  const char *names[3] = {"equiangular", "exponential", "stratified"};
  for (cl_uint mode = 0; mode < 3; ++mode) {
    seg_run(cl, &m, &s, mode, 64, out, est);
    double s1[3] = {0}, s2[3] = {0};
    for (size_t i = 0; i < SEG_N; ++i) {
      assert_true(finite4(&est[i]));
      assert_true(out[i].s[1] > 0);
      for (int c = 0; c < 3; ++c) {
        s1[c] += est[i].s[c];
        s2[c] += (double)est[i].s[c] * est[i].s[c];
      }
    }
    double mean[3], se[3];
    for (int c = 0; c < 3; ++c) {
      mean[c] = s1[c] / SEG_N;
      se[c] = sqrt(fmax(s2[c] / SEG_N - mean[c] * mean[c], 0) / SEG_N);
    }
    print_message("  in-scattering %-11s (%.6f %.6f %.6f) quadrature (%.6f %.6f %.6f) rel se %.1e\n",
                  names[mode], mean[0], mean[1], mean[2], ref[0], ref[1], ref[2], se[0] / mean[0]);
    for (int c = 0; c < 3; ++c) assert_true(fabs(mean[c] - ref[c]) <= Z_TOL * se[c] + 1e-5 * ref[c]);
  }
  free(out);
  free(est);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_media_layout_device_matches_host),
      cmocka_unit_test(test_media_presets_match_sources),
      cmocka_unit_test(test_media_validation_rejects_bad_values),
      cmocka_unit_test(test_media_transmittance_beer_lambert),
      cmocka_unit_test(test_media_hg_sampling_matches_pdf),
      cmocka_unit_test(test_media_hg_pdf_integrates_to_one),
      cmocka_unit_test(test_media_hg_delta_at_unit_g),
      cmocka_unit_test(test_media_free_flight_follows_exponential),
      cmocka_unit_test(test_media_free_flight_weights_unbiased),
      cmocka_unit_test(test_media_single_scattering_slab),
      cmocka_unit_test(test_media_furnace_conserves_energy),
      cmocka_unit_test(test_media_segment_sampling_towards_light),
  };
  return cmocka_run_group_tests_name("media", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
