/* test_foam.c: the whitecap threshold (host/foam.c) against Monahan & O'Muircheartaigh 1980,
 * W = 3.84e-6 U^3.41.
 *  - U = 10 and 15 m/s (Phillips, calibrated to Cox & Munk, choppiness 1, N = 256 over
 *    200 m): the fraction of the generated surface's grid points whose Jacobian (the
 *    device's, from the FFT displacement derivatives) is below the threshold, averaged over
 *    4 times 0-30 s and 2 seeds, within a factor 1.5 of W (the tolerance). The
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

#define FOAM_FACTOR 1.5

const char *__asan_default_options(void);
const char *__asan_default_options(void) { return "new_delete_type_mismatch=0"; }
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:FFTRepo::setProgramCode\n"; }

static void test_foam_fraction_monahan(void **state) {
  /* the surface's fraction below J_t within a factor 1.5 of W at 10 and 15 m/s */
  wl_cl *cl = wl_test_cl(state);
  static const double winds[] = {10, 15}, times[] = {0, 7.3, 16.1, 29.9};
  static const uint32_t seeds[] = {2, 9};
  const int n = 256;
  float *jac = malloc((size_t)n * n * sizeof *jac);
  assert_non_null(jac);
  for (size_t w = 0; w < 2; ++w) {
    double below = 0, total = 0, jt = 0;
    for (size_t s = 0; s < 2; ++s) {
      wl_ocean_desc d;
      memset(&d, 0, sizeof d);
      d.resolution = n, d.size_m = 200, d.wind_speed_mps = winds[w], d.choppiness = 1;
      d.wind_dir[0] = 0.6, d.wind_dir[1] = 0.8, d.seed = seeds[s];
      d.calibration = WL_OCEAN_CAL_COX_MUNK;
      wl_ocean *o = NULL;
      assert_int_equal(wl_ocean_create(cl, &d, &o), CL_SUCCESS);
      assert_int_equal(wl_foam_threshold(&d, wl_ocean_scale(o), wl_foam_monahan(winds[w]), &jt), 0);
      for (size_t t = 0; t < 4; ++t) {
        wl_ocean_fields f;
        memset(&f, 0, sizeof f);
        f.jacobian = jac;
        assert_int_equal(wl_ocean_evaluate(o, times[t], &f), CL_SUCCESS);
        for (int i = 0; i < n * n; ++i) below += jac[i] < jt;
        total += (double)n * n;
      }
      wl_ocean_destroy(o);
    }
    double frac = below / total, want = 3.84e-6 * pow(winds[w], 3.41);
    printf("  U %4.1f: threshold J < %.4f, foam fraction %.5f, Monahan %.5f (ratio %.3f)\n",
           winds[w], jt, frac, want, frac / want);
    assert_true(frac < FOAM_FACTOR * want && frac > want / FOAM_FACTOR);
  }
  free(jac);
}

static void test_foam_edges(void **state) {
  /* no choppiness: no threshold; W(10) = 0.99 %; W is capped at 1 */
  (void)state;
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  d.resolution = 32, d.size_m = 50, d.wind_speed_mps = 10, d.calibration = WL_OCEAN_CAL_COX_MUNK;
  double jt = 0;
  assert_int_equal(wl_foam_threshold(&d, 1.0, 0.01, &jt), 0);
  assert_true(isinf(jt) && jt < 0);
  assert_true(fabs(wl_foam_monahan(10) - 0.009866) < 1e-5);
  assert_true(wl_foam_monahan(100) == 1.0);
}

int main(void) {
  const struct CMUnitTest t[] = {cmocka_unit_test(test_foam_fraction_monahan),
                                 cmocka_unit_test(test_foam_edges)};
  return cmocka_run_group_tests_name("foam", t, wl_test_cl_setup, wl_test_cl_teardown);
}
