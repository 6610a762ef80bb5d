/* test_compare.c: the error metrics of host/compare.c (waterlight compare, the half-buffer
 * estimate) against values computed by hand on images of 2 to 4 pixels. Pure host: no
 * OpenCL. */
#include "cl_fixture.h"
#include <math.h>
#include <stdlib.h>
#include "compare.h"

#define EPS 1e-6 /* the inputs are floats: a-b carries float rounding of ~1e-8 */

static void test_compare_hand_computed_2x2(void **state) {
  /* a = [.5 .2 0 1], b = [.4 .2 .1 0] (2x2, 1 channel): d^2 = [.01 0 .01 1]
   * mse = 1.02/4 = .255; relmse = (.01/.17 + 0 + .01/.02 + 1/.01)/4 = 25.1397059;
   * psnr = 10 log10(1/.255) = 5.934598 dB; max |d| = 1; 3 of 4 pixels over 0.016 */
  (void)state;
  const float a[4] = {0.5f, 0.2f, 0.0f, 1.0f}, b[4] = {0.4f, 0.2f, 0.1f, 0.0f};
  wl_compare_metrics m;
  assert_int_equal(wl_compare_images(a, b, 2, 2, 1, WL_COMPARE_THRESHOLD, &m), 0);
  assert_float_equal(m.mse, 0.255, EPS);
  assert_float_equal(m.rmse, sqrt(0.255), EPS);
  assert_float_equal(m.relmse, (0.01 / 0.17 + 0.5 + 100.0) / 4.0, 1e-5);
  assert_float_equal(m.psnr_db, 5.934598, 1e-5);
  assert_float_equal(m.max_abs, 1.0, EPS);
  assert_int_equal(m.pixels_over, 3);
  assert_float_equal(m.frac_over, 0.75, 0);
  /* a threshold of 0.5 leaves only the pixel off by 1 */
  assert_int_equal(wl_compare_images(a, b, 2, 2, 1, 0.5, &m), 0);
  assert_int_equal(m.pixels_over, 1);
  assert_float_equal(m.frac_over, 0.25, 0);
}

static void test_compare_threshold_uses_max_channel(void **state) {
  /* RGB, 2x1: pixel 0 is off by (.01 .02 0), its max .02 > .016 counts; pixel 1 is off by
   * .015 in every channel (sum .045 but max .015) and does not; mse = (.0001+.0004+3*.000225)/6 */
  (void)state;
  const float b[6] = {0.1f, 0.1f, 0.1f, 0.3f, 0.3f, 0.3f};
  const float a[6] = {0.11f, 0.12f, 0.1f, 0.315f, 0.315f, 0.315f};
  wl_compare_metrics m;
  assert_int_equal(wl_compare_images(a, b, 2, 1, 3, WL_COMPARE_THRESHOLD, &m), 0);
  assert_int_equal(m.pixels_over, 1);
  assert_float_equal(m.frac_over, 0.5, 0);
  assert_float_equal(m.max_abs, 0.02, EPS);
  assert_float_equal(m.mse, (0.0001 + 0.0004 + 3 * 0.000225) / 6.0, EPS);
}

static void test_compare_identical_is_zero_and_inf_psnr(void **state) {
  /* a == b: every error is 0 and the PSNR is +inf */
  (void)state;
  const float a[12] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 0.25f};
  wl_compare_metrics m;
  assert_int_equal(wl_compare_images(a, a, 2, 2, 3, WL_COMPARE_THRESHOLD, &m), 0);
  assert_true(m.mse == 0 && m.rmse == 0 && m.relmse == 0 && m.max_abs == 0);
  assert_true(isinf(m.psnr_db) && m.psnr_db > 0);
  assert_int_equal(m.pixels_over, 0);
}

static void test_compare_nan_is_never_good(void **state) {
  /* a NaN pixel makes the sums NaN and counts as a failed pixel */
  (void)state;
  const float a[2] = {NAN, 0.5f}, b[2] = {0.5f, 0.5f};
  wl_compare_metrics m;
  assert_int_equal(wl_compare_images(a, b, 2, 1, 1, WL_COMPARE_THRESHOLD, &m), 0);
  assert_true(isnan(m.mse) && isnan(m.relmse));
  assert_int_equal(m.pixels_over, 1);
}

static void test_compare_rejects_bad_sizes(void **state) {
  /* zero or negative sizes and NULL images: -1 */
  (void)state;
  const float a[1] = {0};
  wl_compare_metrics m;
  assert_int_equal(wl_compare_images(a, a, 0, 1, 1, 0.016, &m), -1);
  assert_int_equal(wl_compare_images(a, a, 1, -1, 1, 0.016, &m), -1);
  assert_int_equal(wl_compare_images(a, a, 1, 1, 0, 0.016, &m), -1);
  assert_int_equal(wl_compare_images(NULL, a, 1, 1, 1, 0.016, &m), -1);
}

static void test_compare_half_estimate_hand_computed(void **state) {
  /* ha = [1 .2 0], hb = [.5 .2 .3]: (.25/(.5+.01) + 0 + .09/(0+.01))/3/4 = .790850 */
  (void)state;
  const float ha[3] = {1.0f, 0.2f, 0.0f}, hb[3] = {0.5f, 0.2f, 0.3f};
  assert_float_equal(wl_compare_half_estimate(ha, hb, 3), (0.25 / 0.51 + 9.0) / 12.0, EPS);
  /* the films form: one pixel, film = ha + hb (2 samples), odd = hb (1 sample): the same;
   * a pixel with an empty odd half is skipped; none usable gives -1 */
  const float film[8] = {1.5f, 0.4f, 0.3f, 2, 9, 9, 9, 1};
  const float odd[8] = {0.5f, 0.2f, 0.3f, 1, 0, 0, 0, 0};
  assert_float_equal(wl_compare_half_estimate_films(film, odd, 2), (0.25 / 0.51 + 9.0) / 12.0,
                     EPS);
  assert_float_equal(wl_compare_half_estimate_films(film + 4, odd + 4, 1), -1, 0);
  /* unequal halves: 2 even + 1 odd sample, factor n (1/nA + 1/nB) = 3 * 1.5 = 4.5 */
  const float film3[4] = {1.0f, 1.0f, 1.0f, 3}, odd3[4] = {0.0f, 0.0f, 0.0f, 1};
  assert_float_equal(wl_compare_half_estimate_films(film3, odd3, 1), 0.25 / 0.01 / 4.5, EPS);
}

static void test_compare_half_estimate_unbiased_on_gaussian_noise(void **state) {
  /* synthetic: truth t, each half = t + N(0, 2 s^2) so full = (ha+hb)/2 has variance s^2;
   * truth in [.5, 2.5], 5% noise: the estimate matches the true relMSE of full within 5% over
   * 200k values (this checks the factor 1/4; noise large next to sqrt(0.01) over-estimates,
   * by the convexity of 1/(A*B + 0.01), see compare.h) */
  (void)state;
  const size_t n = 200000;
  float *ha = malloc(n * sizeof *ha), *hb = malloc(n * sizeof *hb), *f = malloc(n * sizeof *f);
  float *t = malloc(n * sizeof *t);
  assert_true(ha && hb && f && t);
  uint64_t rs = 7;
  for (size_t i = 0; i < n; ++i) {
    double truth = 0.5 + 2.0 * wl_test_rand(&rs), s = 0.05 * truth, g[2];
    for (int k = 0; k < 2; ++k) { /* Box-Muller */
      double u1 = wl_test_rand(&rs), u2 = wl_test_rand(&rs);
      g[k] = sqrt(-2.0 * log(1.0 - u1)) * cos(6.283185307179586 * u2);
    }
    t[i] = (float)truth;
    ha[i] = (float)(truth + sqrt(2.0) * s * g[0]);
    hb[i] = (float)(truth + sqrt(2.0) * s * g[1]);
    f[i] = 0.5f * (ha[i] + hb[i]);
  }
  wl_compare_metrics m;
  assert_int_equal(wl_compare_images(f, t, (int)n, 1, 1, WL_COMPARE_THRESHOLD, &m), 0);
  double est = wl_compare_half_estimate(ha, hb, n);
  print_message("half estimate %.5g, true relMSE %.5g\n", est, m.relmse);
  assert_true(fabs(est / m.relmse - 1.0) < 0.05);
  free(ha); free(hb); free(f); free(t);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_compare_hand_computed_2x2),
      cmocka_unit_test(test_compare_threshold_uses_max_channel),
      cmocka_unit_test(test_compare_identical_is_zero_and_inf_psnr),
      cmocka_unit_test(test_compare_nan_is_never_good),
      cmocka_unit_test(test_compare_rejects_bad_sizes),
      cmocka_unit_test(test_compare_half_estimate_hand_computed),
      cmocka_unit_test(test_compare_half_estimate_unbiased_on_gaussian_noise),
  };
  return cmocka_run_group_tests_name("compare", tests, NULL, NULL);
}
