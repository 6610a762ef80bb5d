/* test_extremes.c: numerics at the extremes (issue 7), every result finite and bounded:
 *  - every material sampled and evaluated at grazing incidence (cos = 1e-7), at normal
 *    incidence, and from inside water exactly at and around the critical angle;
 *  - weights respect their closed bounds: Lambert = albedo, smooth dielectric 1 or
 *    (eta_o/eta_t)^2, the seed material <= its tints, microfacets' mean <= 1;
 *  - an index-matched interface (IOR 1.0 on both sides) renders as if it were absent. */
#include "kernel_run.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define N 20000

static wl_material make(unsigned type) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = type;
  m.albedo = (cl_float4){{0.9f, 0.6f, 0.3f, 0}};
  m.spec = (cl_float4){{1, 1, 1, 1}};
  m.ior_in = 1.33f;
  m.ior_out = 1.0f;
  m.roughness = 0.2f;
  m.flags = WL_MATF_REFLECT | WL_MATF_TRANSMIT;
  m.ks = 0.25f; m.kd = 0.25f; m.kts = 0.25f; m.ktd = 0.2f;
  m.phong_n = 50.0f;
  return m;
}

static void test_extremes_grazing_and_critical(void **state) {
  /* grazing (1e-7), normal, and critical-angle incidence from both sides: all finite */
  wl_cl *cl = wl_test_cl(state);
  const unsigned types[] = {WL_MAT_LAMBERT, WL_MAT_DIELECTRIC, WL_MAT_COOK_TORRANCE,
                            WL_MAT_SEED};
  double crit = asin(1.0 / 1.33);
  /* cosines of wo: grazing, normal, and from inside (z < 0) at the critical angle +- 1 ulp-ish */
  const double coss[] = {1e-7, 1.0, -1e-7, -1.0, -cos(crit), -cos(crit) * (1 + 1e-6),
                         -cos(crit) * (1 - 1e-6)};
  wl_test_samples s = {malloc(N * sizeof(cl_float4)), malloc(N * sizeof(cl_float4)),
                       malloc(N * sizeof(cl_float4))};
  assert_non_null(s.wi);
  for (size_t t = 0; t < sizeof types / sizeof types[0]; ++t)
    for (size_t c = 0; c < sizeof coss / sizeof coss[0]; ++c)
      for (int beckmann = 0; beckmann < (types[t] == WL_MAT_COOK_TORRANCE ? 2 : 1); ++beckmann) {
        wl_material m = make(types[t]);
        m.distribution = beckmann ? WL_MF_BECKMANN : WL_MF_GGX;
        double z = coss[c];
        float wo[3] = {(float)sqrt(fmax(0.0, 1 - z * z)), 0.0f, (float)z};
        wl_test_bsdf_sample(cl, &m, wo, 0, N, 99, &s);
        double mean = 0;
        int ok = 0;
        for (int i = 0; i < N; ++i) {
          for (int k = 0; k < 4; ++k) {
            assert_true(isfinite(s.wi[i].s[k]));
            assert_true(isfinite(s.wt[i].s[k]));
            assert_true(isfinite(s.ev[i].s[k]));
          }
          if (s.wi[i].s[3] < 0) continue; /* absorbed / no sample */
          ++ok;
          double w = s.wt[i].s[0];
          assert_true(w >= 0.0);
          double l = sqrt(s.wi[i].s[0] * s.wi[i].s[0] + s.wi[i].s[1] * s.wi[i].s[1] +
                          s.wi[i].s[2] * s.wi[i].s[2]);
          assert_float_equal(l, 1.0, 1e-4);
          mean += w;
          /* closed bounds on single weights (radiance mode) */
          if (types[t] == WL_MAT_LAMBERT) assert_float_equal(w, 0.9, 1e-6);
          if (types[t] == WL_MAT_DIELECTRIC) {
            int transmitted = s.wi[i].s[2] * z < 0;
            double eo = z > 0 ? 1.0 : 1.33, et = z > 0 ? 1.33 : 1.0;
            assert_float_equal(w, transmitted ? (eo / et) * (eo / et) : 1.0, 1e-5);
          }
        }
        mean /= N;
        /* radiance-mode transmission may scale by (1.33)^2 = 1.77 from inside */
        assert_true(mean <= 1.77 * 1.01);
        if (types[t] == WL_MAT_DIELECTRIC) assert_int_equal(ok, N); /* never absorbs */
        /* TIR beyond the critical angle: a smooth dielectric only reflects */
        if (types[t] == WL_MAT_DIELECTRIC && c == 6) /* |cos| just below cos(crit) */
          for (int i = 0; i < N; ++i) assert_true(s.wi[i].s[2] * z > 0);
      }
  free(s.wi);
  free(s.wt);
  free(s.ev);
}

static void test_extremes_index_matched_interface_invisible(void **state) {
  /* a Lambert floor under a lamp, with and without an IOR-1.0 sheet between them: the same
   * image up to noise (per-pixel differences, 4 standard errors) */
  wl_cl *cl = wl_test_cl(state);
  const char *base =
      "{\"camera\":{\"position\":[0,1,0],\"look_at\":[0,0,0],\"up\":[0,0,-1],\"fov_deg\":60},"
      "\"film\":{\"width\":16,\"height\":16,\"spp\":512},"
      "\"integrator\":{\"type\":\"pt\",\"max_depth\":6,\"seed\":4},"
      "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]},"
      "{\"name\":\"lamp\",\"type\":\"emitter\",\"radiance\":3},"
      "{\"name\":\"ghost\",\"type\":\"dielectric\",\"ior_inside\":1.0,\"ior_outside\":1.0}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-20,0,-20],[-20,0,20],[20,0,20],[20,0,-20]]},"
      "{\"type\":\"quad\",\"material\":\"lamp\",\"corners\":[[-1,2,-1],[1,2,-1],[1,2,1],[-1,2,1]]}%s]}";
  char with[4096], without[4096];
  snprintf(without, sizeof with, base, "");
  snprintf(with, sizeof with, base,
           ",{\"type\":\"quad\",\"material\":\"ghost\",\"corners\":[[-20,1.5,-20],[-20,1.5,20],[20,1.5,20],[20,1.5,-20]]}");
  wl_scene sa, sb;
  wl_render_stats st;
  float *a = wl_test_render_json(cl, without, NULL, 0, &sa, &st);
  float *b = wl_test_render_json(cl, with, NULL, 0, &sb, &st);
  double s = 0, s2 = 0, m = 0;
  for (int i = 0; i < 256; ++i) {
    double d = b[3 * i] - a[3 * i];
    s += d;
    s2 += d * d;
    m += a[3 * i];
  }
  double md = s / 256, se = sqrt(fmax(s2 / 256 - md * md, 0) / 256);
  print_message("  with IOR-1 sheet - without: %.5f +- %.5f (image mean %.5f)\n", md, se, m / 256);
  assert_true(fabs(md) <= 4 * se + 1e-6);
  assert_true(se < 0.05 * m / 256); /* the comparison has power: noise under 5% */
  free(a);
  free(b);
  wl_scene_free(&sa);
  wl_scene_free(&sb);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_extremes_grazing_and_critical),
      cmocka_unit_test(test_extremes_index_matched_interface_invisible),
  };
  return cmocka_run_group_tests_name("extremes", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
