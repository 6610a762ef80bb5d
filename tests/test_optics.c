/* test_optics.c: the device's interface optics (kernels/shared/water.h) against closed forms
 * in double precision: Fresnel reflectance over all angles incl. grazing and TIR, the
 * critical angle of Snell's window, Snell refraction, and the smooth dielectric BSDF's
 * reflect/refract choice and radiance scaling. */
#include "kernel_run.h"
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* Double-precision unpolarised Fresnel for light from eta_i to eta_t. */
static double fresnel_ref(double ci, double ei, double et, double *ct) {
  double eta = ei / et, c2 = (1.0 - eta * eta) + eta * eta * ci * ci;
  if (c2 <= 0.0) { *ct = 0; return 1.0; }
  *ct = sqrt(c2);
  double rs = (ei * ci - et * *ct) / (ei * ci + et * *ct);
  double rp = (et * ci - ei * *ct) / (et * ci + ei * *ct);
  return 0.5 * (rs * rs + rp * rp);
}

static void run_fresnel(wl_cl *cl, const cl_float4 *in, cl_float4 *out, cl_uint n) {
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_fresnel");
  cl_mem bi = wl_test_buffer(cl, n * sizeof *in, in), bo = wl_test_buffer(cl, n * sizeof *out, NULL);
  assert_int_equal(wl_cl_args(k, 3, WL_ARG(bi), WL_ARG(bo), WL_ARG(n)), CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bo, n * sizeof *out, out);
  wl_cl_release(cl, &bi, 0);
  wl_cl_release(cl, &bo, 0);
  clReleaseKernel(k);
}

static void test_optics_fresnel_matches_closed_form(void **state) {
  /* R and cos_t within float rounding of the double formula, 0..90 deg both ways, grazing
   * and critical included; R in [0,1] everywhere, TIR gives exactly R = 1, cos_t = 0 */
  wl_cl *cl = wl_test_cl(state);
  const double etas[][2] = {{1.0, 1.33}, {1.33, 1.0}, {1.0, 1.5}, {1.5, 1.0}, {1.0, 1.0}};
  enum { NA = 1801, NE = 5, NX = 6 };
  static cl_float4 in[NE * (NA + NX)], out[NE * (NA + NX)];
  cl_uint n = 0;
  for (int e = 0; e < NE; ++e) {
    for (int a = 0; a < NA; ++a) {
      double th = 0.05 * a * PI / 180.0;
      in[n++] = (cl_float4){{(float)cos(th), (float)etas[e][0], (float)etas[e][1], 0}};
    }
    const float extra[NX] = {1e-7f, 1e-4f, 0.0f, 1.0f, 0.5f, 0.999999f};
    for (int x = 0; x < NX; ++x) in[n++] = (cl_float4){{extra[x], (float)etas[e][0], (float)etas[e][1], 0}};
  }
  run_fresnel(cl, in, out, n);
  int bad = 0;
  for (cl_uint i = 0; i < n; ++i) {
    double ct;
    double R = fresnel_ref(in[i].s[0], in[i].s[1], in[i].s[2], &ct);
    /* sin^2 t carries ~2 ulp (2.4e-7); sqrt turns that into 2.4e-7/(2 cos_t), at most its
     * square root (5e-4) at the critical angle; dR/dcos_t is bounded by ~4 */
    double dct = fmin(2.4e-7 / (2.0 * fmax(ct, 1e-30)), 5e-4);
    double tol_r = 1e-5 + 4.0 * dct, tol_c = 1e-6 + dct;
    if (!(fabs(out[i].s[0] - R) <= tol_r) || !(fabs(out[i].s[1] - ct) <= tol_c) ||
        out[i].s[0] < 0 || out[i].s[0] > 1) {
      if (bad++ < 5)
        print_error("cos %.9g eta %g->%g: R %.9g (ref %.9g) cos_t %.9g (ref %.9g)\n", in[i].s[0],
                    in[i].s[1], in[i].s[2], out[i].s[0], R, out[i].s[1], ct);
    }
    /* clearly beyond the critical angle (not within rounding of it): exactly TIR */
    double eta = (double)in[i].s[1] / in[i].s[2];
    double c2 = (1.0 - eta * eta) + eta * eta * in[i].s[0] * in[i].s[0];
    if (c2 < -1e-6 && (out[i].s[0] != 1.0f || out[i].s[1] != 0.0f)) {
      if (bad++ < 5) print_error("cos %.9g: expected TIR, got R %.9g\n", in[i].s[0], out[i].s[0]);
    }
  }
  assert_int_equal(bad, 0);
}

static void test_optics_fresnel_named_values(void **state) {
  /* normal incidence air->water R0 = ((1.33-1)/2.33)^2 = 0.0201 (WATER.md); grazing -> 1 */
  wl_cl *cl = wl_test_cl(state);
  cl_float4 in[3] = {{{1.0f, 1.0f, 1.33f, 0}}, {{1.0f, 1.33f, 1.0f, 0}}, {{1e-7f, 1.0f, 1.33f, 0}}};
  cl_float4 out[3];
  run_fresnel(cl, in, out, 3);
  double r0 = (0.33 / 2.33) * (0.33 / 2.33);
  assert_float_equal(out[0].s[0], r0, 1e-6);
  assert_float_equal(out[0].s[0], 0.0201, 5e-5);
  assert_float_equal(out[1].s[0], r0, 1e-6); /* reciprocity at normal incidence */
  assert_true(out[2].s[0] > 0.9999f && out[2].s[0] <= 1.0f);
}

static void test_optics_critical_angle(void **state) {
  /* from water (1.33) into air: transmission up to asin(1/1.33) = 48.75 deg, TIR beyond */
  wl_cl *cl = wl_test_cl(state);
  double crit = asin(1.0 / 1.33) * 180.0 / PI;
  assert_float_equal(crit, 48.75, 0.01);
  const double deg[4] = {crit - 0.05, crit - 0.005, crit + 0.005, crit + 0.05};
  cl_float4 in[4], out[4];
  for (int i = 0; i < 4; ++i) in[i] = (cl_float4){{(float)cos(deg[i] * PI / 180.0), 1.33f, 1.0f, 0}};
  run_fresnel(cl, in, out, 4);
  assert_true(out[0].s[0] < 1.0f && out[0].s[1] > 0.0f);
  assert_true(out[1].s[0] < 1.0f && out[1].s[1] > 0.0f);
  assert_true(out[2].s[0] == 1.0f && out[2].s[1] == 0.0f);
  assert_true(out[3].s[0] == 1.0f && out[3].s[1] == 0.0f);
}

static void test_optics_refraction_obeys_snell(void **state) {
  /* refracted directions equal -eta w + (eta cos_i - cos_t) m (double), are unit, lie on
   * the far side and satisfy eta_i sin_i = eta_t sin_t; TIR flagged exactly when predicted */
  wl_cl *cl = wl_test_cl(state);
  enum { N = 20000 };
  static cl_float4 w[N], out[N];
  uint64_t rs = 42;
  const float etas[4] = {1.0f / 1.33f, 1.33f, 1.0f / 1.5f, 1.5f};
  for (int i = 0; i < N; ++i) {
    double z = wl_test_rand(&rs), phi = 2 * PI * wl_test_rand(&rs);
    if (i < 64) z = pow(10.0, -1.0 - 6.0 * i / 64.0); /* grazing */
    double r = sqrt(1 - z * z);
    w[i] = (cl_float4){{(float)(r * cos(phi)), (float)(r * sin(phi)), (float)z, etas[i % 4]}};
  }
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_refract");
  cl_uint n = N;
  cl_mem bi = wl_test_buffer(cl, sizeof w, w), bo = wl_test_buffer(cl, sizeof out, NULL);
  assert_int_equal(wl_cl_args(k, 3, WL_ARG(bi), WL_ARG(bo), WL_ARG(n)), CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bo, sizeof out, out);
  int bad = 0;
  for (int i = 0; i < N; ++i) {
    double x = w[i].s[0], y = w[i].s[1], z = w[i].s[2], eta = w[i].s[3];
    double l = sqrt(x * x + y * y + z * z);
    x /= l; y /= l; z /= l;
    double s2t = eta * eta * (1 - z * z);
    if (s2t >= 1.0 - 1e-6 && s2t <= 1.0 + 1e-6) continue; /* at the boundary either is right */
    if (s2t > 1.0) { bad += out[i].s[3] != 1.0f; continue; }
    double ct = sqrt(1 - s2t);
    double t[3] = {-eta * x, -eta * y, -eta * z + (eta * z - ct)};
    double dot = 0, len = 0;
    for (int c = 0; c < 3; ++c) {
      dot += fabs(out[i].s[c] - t[c]);
      len += out[i].s[c] * out[i].s[c];
    }
    double sin_i = sqrt(1 - z * z), sin_t = sqrt(fmax(0.0, 1 - out[i].s[2] * out[i].s[2]));
    /* tolerance: float rounding of ~10 operations, amplified near the critical angle */
    double tol = 1e-5 + 1e-6 / fmax(ct, 1e-3);
    if (out[i].s[3] != 0.0f || dot > 3 * tol || fabs(len - 1) > 1e-5 || out[i].s[2] >= 0 ||
        fabs(eta * sin_i - sin_t) > tol + 1e-3 * (ct < 1e-2)) {
      if (bad++ < 5)
        print_error("w (%g %g %g) eta %g: got (%g %g %g) want (%g %g %g)\n", x, y, z, eta,
                    out[i].s[0], out[i].s[1], out[i].s[2], t[0], t[1], t[2]);
    }
  }
  wl_cl_release(cl, &bi, 0);
  wl_cl_release(cl, &bo, 0);
  clReleaseKernel(k);
  assert_int_equal(bad, 0);
}

/* Samples the smooth dielectric n times from wo; returns the reflected fraction. */
static double dielectric_run(wl_cl *cl, float ior_in, float ior_out, const float wo[3],
                             int importance, cl_uint n, cl_float4 *wi, cl_float4 *wt) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = WL_MAT_DIELECTRIC;
  m.spec = (cl_float4){{1, 1, 1, 1}};
  m.ior_in = ior_in;
  m.ior_out = ior_out;
  cl_float4 *ev = malloc(n * sizeof *ev);
  assert_non_null(ev);
  wl_test_samples s = {wi, wt, ev};
  wl_test_bsdf_sample(cl, &m, wo, importance, n, 7, &s);
  free(ev);
  double refl = 0;
  for (cl_uint i = 0; i < n; ++i) refl += wi[i].s[2] * wo[2] > 0;
  return refl / n;
}

static void test_optics_dielectric_sampling(void **state) {
  /* reflection is chosen with probability F (binomial, 5 sigma); transmitted radiance weight
   * is (eta_o/eta_t)^2, importance weight 1; index-matched interface passes straight through */
  wl_cl *cl = wl_test_cl(state);
  enum { N = 100000 };
  static cl_float4 wi[N], wt[N];
  const double angles[3] = {0.0, 45.0, 80.0};
  for (int a = 0; a < 3; ++a) {
    for (int side = 0; side < 2; ++side) {
      double th = angles[a] * PI / 180.0;
      float wo[3] = {(float)sin(th), 0.0f, (float)(side ? -cos(th) : cos(th))};
      double eo = side ? 1.33 : 1.0, et = side ? 1.0 : 1.33, ct;
      double F = fresnel_ref(fabs(wo[2]), eo, et, &ct);
      for (int imp = 0; imp < 2; ++imp) {
        double fr = dielectric_run(cl, 1.33f, 1.0f, wo, imp, N, wi, wt);
        double sigma = sqrt(fmax(F * (1 - F), 1e-12) / N);
        assert_true(fabs(fr - F) <= 5 * sigma + 1e-6);
        double want = imp ? 1.0 : (eo / et) * (eo / et);
        for (int i = 0; i < N; ++i) {
          if (wi[i].s[2] * wo[2] < 0) assert_float_equal(wt[i].s[0], want, 1e-5 * want);
          else assert_float_equal(wt[i].s[0], 1.0, 1e-6);
        }
      }
    }
  }
  float wo[3] = {0.6f, 0.0f, 0.8f};
  double fr = dielectric_run(cl, 1.0f, 1.0f, wo, 0, 1000, wi, wt);
  assert_true(fr == 0.0);
  for (int i = 0; i < 1000; ++i) {
    assert_float_equal(wi[i].s[0], -0.6, 1e-6);
    assert_float_equal(wi[i].s[2], -0.8, 1e-6);
    assert_float_equal(wt[i].s[0], 1.0, 1e-6);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_optics_fresnel_matches_closed_form),
      cmocka_unit_test(test_optics_fresnel_named_values),
      cmocka_unit_test(test_optics_critical_angle),
      cmocka_unit_test(test_optics_refraction_obeys_snell),
      cmocka_unit_test(test_optics_dielectric_sampling),
  };
  return cmocka_run_group_tests_name("optics", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
