/* test_foam.c: the whitecap threshold (host/foam.c) against Monahan & O'Muircheartaigh 1980,
 * W = 3.84e-6 U^3.41.
 *  - U = 10 and 15 m/s (Phillips, calibrated to Cox & Munk, choppiness 1, N = 256 over
 *    200 m), foam fading in 0 s and in 3 s: the fraction of the generated surface's grid
 *    points that are foam (the device's Jacobian, from the FFT displacement derivatives,
 *    below the threshold now or, fading, at one of the ages of wl_foam_ages), averaged over
 *    4 times 4-30 s and 2 seeds, within a factor 1.5 of W (the tolerance). The
 *    threshold comes from the spectrum's Gaussian model, not from these surfaces, so the
 *    measured fraction is a prediction checked.
 *  - No choppiness, no foam (the threshold is -inf); W at 10 m/s is 0.99 %.
 */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "foam.h"
#include "ocean.h"
#include "pathtrace.h"
#include "scene.h"

#define FOAM_FACTOR 1.5

const char *__asan_default_options(void);
const char *__asan_default_options(void) { return "new_delete_type_mismatch=0"; }
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:FFTRepo::setProgramCode\n"; }

static void test_foam_fraction_monahan(void **state) {
  /* the surface's foam fraction within a factor 1.5 of W at 10 and 15 m/s, for foam that
   * does not last (fade 0) and for the default 3 s fade (a point is foam when its J was
   * below J_t at one of the ages) */
  wl_cl *cl = wl_test_cl(state);
  static const double winds[] = {10, 15}, fades[] = {0, 3}, times[] = {4, 11.3, 20.1, 29.9};
  static const uint32_t seeds[] = {2, 9};
  const int n = 256;
  float *jac = malloc((size_t)n * n * sizeof *jac);
  unsigned char *foam = malloc((size_t)n * n);
  assert_true(jac && foam);
  for (size_t w = 0; w < 2; ++w)
    for (size_t fi = 0; fi < 2; ++fi) {
      double below = 0, total = 0, jt = 0, ages[WL_FOAM_AGES];
      int nages = wl_foam_ages(fades[fi], ages);
      for (size_t s = 0; s < 2; ++s) {
        wl_ocean_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = n, d.size_m = 200, d.wind_speed_mps = winds[w], d.choppiness = 1;
        d.wind_dir[0] = 0.6, d.wind_dir[1] = 0.8, d.seed = seeds[s];
        d.calibration = WL_OCEAN_CAL_COX_MUNK;
        wl_ocean *o = NULL;
        assert_int_equal(wl_ocean_create(cl, &d, &o), CL_SUCCESS);
        assert_int_equal(wl_foam_threshold(&d, wl_ocean_scale(o), wl_foam_monahan(winds[w]), ages,
                                           nages, &jt), 0);
        for (size_t t = 0; t < 4; ++t) {
          memset(foam, 0, (size_t)n * n);
          for (int k = 0; k < nages; ++k) {
            wl_ocean_fields f;
            memset(&f, 0, sizeof f);
            f.jacobian = jac;
            assert_int_equal(wl_ocean_evaluate(o, times[t] - ages[k], &f), CL_SUCCESS);
            for (int i = 0; i < n * n; ++i) foam[i] |= jac[i] < jt;
          }
          for (int i = 0; i < n * n; ++i) below += foam[i];
          total += (double)n * n;
        }
        wl_ocean_destroy(o);
      }
      double frac = below / total, want = 3.84e-6 * pow(winds[w], 3.41);
      printf("  U %4.1f fade %g s: threshold J < %.4f, foam fraction %.5f, Monahan %.5f "
             "(ratio %.3f)\n", winds[w], fades[fi], jt, frac, want, frac / want);
      assert_true(frac < FOAM_FACTOR * want && frac > want / FOAM_FACTOR);
    }
  free(jac), free(foam);
}

static void test_foam_edges(void **state) {
  /* no choppiness: no threshold; W(10) = 0.99 %; W is capped at 1 */
  (void)state;
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  d.resolution = 32, d.size_m = 50, d.wind_speed_mps = 10, d.calibration = WL_OCEAN_CAL_COX_MUNK;
  double jt = 0, ages[WL_FOAM_AGES];
  assert_int_equal(wl_foam_ages(0, ages), 1);
  assert_int_equal(wl_foam_threshold(&d, 1.0, 0.01, ages, 1, &jt), 0);
  assert_true(isinf(jt) && jt < 0);
  assert_true(fabs(wl_foam_monahan(10) - 0.009866) < 1e-5);
  assert_true(wl_foam_monahan(100) == 1.0);
}

#define FOAM_SEA(foam)                                                                     \
  "{\"camera\":{\"position\":[0,30,0],\"look_at\":[0,0,0.01],\"up\":[0,0,1],"         \
  "\"fov_deg\":60},\"film\":{\"width\":32,\"height\":32,\"spp\":8},\"integrator\":"  \
  "{\"type\":\"pt\",\"max_depth\":4},\"background\":1,\"materials\":[{\"name\":"     \
  "\"w\",\"type\":\"dielectric\",\"ior_inside\":1.33},{\"name\":\"black\",\"type\":"   \
  "\"lambert\",\"albedo\":0}],\"shapes\":[{\"type\":\"quad\",\"material\":\"black\","     \
  "\"corners\":[[-99,-20,-99],[-99,-20,99],[99,-20,99],[99,-20,-99]]},{\"type\":"            \
  "\"ocean\",\"material\":\"w\",\"resolution\":64,\"size\":50,\"wind_speed\":15,"    \
  "\"choppiness\":1,\"seed\":4" foam "}]}"

/* Loads src, evaluates its ocean at t into the scene and returns the scene. */
static wl_ocean *foam_scene(wl_cl *cl, const char *src, double t, wl_scene *s) {
  char err[512];
  if (wl_scene_load_string(src, "foam.json", ".", NULL, 0, s, err, sizeof err)) fail_msg("%s", err);
  wl_ocean *o = NULL;
  assert_int_equal(wl_ocean_create(cl, &s->oceans[0].desc, &o), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(s, 0, o, t), CL_SUCCESS);
  return o;
}

static void test_foam_scene(void **state) {
  /* fade 0: every lattice vertex's coverage is [J < J_t] of its grid point (read here from
   * the ocean's Jacobian); with a 3 s fade (its own, lower threshold) the coverage is in {0}
   * or [0.5, 1]; the
   * foaming sea (over a black floor, under a white sky) renders finite and brighter than the
   * same sea without foam */
  wl_cl *cl = wl_test_cl(state);
  wl_scene s, s3, s0;
  wl_ocean *o = foam_scene(cl, FOAM_SEA(",\"foam\":{\"fade_s\":0}"), 12.0, &s);
  const wl_scene_ocean *so = &s.oceans[0];
  int n = so->desc.resolution;
  float *jac = malloc((size_t)n * n * sizeof *jac);
  assert_non_null(jac);
  wl_ocean_fields f;
  memset(&f, 0, sizeof f);
  f.jacobian = jac;
  assert_int_equal(wl_ocean_evaluate(o, 12.0, &f), CL_SUCCESS);
  double jt, age0 = 0;
  assert_int_equal(wl_foam_threshold(&so->desc, wl_ocean_scale(o), wl_foam_monahan(15), &age0, 1, &jt), 0);
  size_t foamy = 0, bad = 0;
  for (size_t r = 0; r < so->nz; ++r)
    for (size_t c = 0; c < so->nx; ++c) {
      size_t g = ((so->first_j + r + n / 2) % n) * n + (so->first_i + c + n / 2) % n;
      float cover = s.nrm[so->first_vert + r * so->nx + c].s[3];
      bad += cover != (jac[g] < jt ? 1.0f : 0.0f);
      foamy += cover > 0;
    }
  printf("  scene: %zu of %zu vertices foam at fade 0 (%zu mismatched)\n", foamy, so->nx * so->nz, bad);
  assert_int_equal(bad, 0);
  assert_true(foamy > 0);
  wl_ocean *o3 = foam_scene(cl, FOAM_SEA(",\"foam\":{\"fade_s\":3}"), 12.0, &s3);
  size_t more = 0;
  for (size_t v = 0; v < s.num_verts; ++v) {
    float a = s.nrm[v].s[3], b = s3.nrm[v].s[3];
    (void)a;
    assert_true(b == 0 || (b >= 0.5f && b <= 1));
    more += b > 0;
  }
  printf("  with a 3 s fade: %zu vertices foam\n", more);
  assert_true(more > 0);
  wl_render_opts ro = {0};
  wl_render_stats st;
  float *img3 = NULL, *img0 = NULL;
  assert_int_equal(wl_render(cl, &s3, &ro, &img3, &st), CL_SUCCESS);
  wl_ocean *o0 = foam_scene(cl, FOAM_SEA(""), 12.0, &s0);
  assert_int_equal(wl_render(cl, &s0, &ro, &img0, &st), CL_SUCCESS);
  double m3 = 0, m0 = 0;
  for (int i = 0; i < 32 * 32 * 3; ++i) {
    assert_true(isfinite(img3[i]) && img3[i] >= 0);
    m3 += img3[i], m0 += img0[i];
  }
  printf("  image mean %.4f with foam, %.4f without\n", m3 / 3072, m0 / 3072);
  assert_true(m3 > m0);
  free(jac), free(img3), free(img0);
  wl_ocean_destroy(o), wl_ocean_destroy(o3), wl_ocean_destroy(o0);
  wl_scene_free(&s), wl_scene_free(&s3), wl_scene_free(&s0);
}

int main(void) {
  const struct CMUnitTest t[] = {cmocka_unit_test(test_foam_fraction_monahan),
                                 cmocka_unit_test(test_foam_edges),
                                 cmocka_unit_test(test_foam_scene)};
  return cmocka_run_group_tests_name("foam", t, wl_test_cl_setup, wl_test_cl_teardown);
}
