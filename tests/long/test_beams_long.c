/* test_beams_long.c (make check-long): the photon beams' statistical tests too slow for make
 * test, on top of tests/test_beams_render.c (its helpers and references, included):
 *
 *  - the bias falls with the passes at the rate the schedule gives. The tank of
 *    tests/scenes/cons_fog.json in a denser fog (sigma_t 0.4, 0.8, 1.6 m^-1) with a fixed
 *    first-pass radius R = 1.5 m, so pass i blurs with r_i = R s_i exactly (s_i the schedule of
 *    host/beam_pass.c, alpha 0.8: r_{i+1} = r_i (i + alpha) / (i + 1)). The field varies as
 *    e^{kappa n_y u} across the blur direction, so pass i's expectation is the integral times
 *    G(r_i) = int K(x) cosh(kappa n_y r_i x) dx per ray (K the 1-D biweight): after N passes
 *    the bias is mean_i (G(r_i) - 1) of the integral, computed here per pixel. For N = 1, 4,
 *    16, 64 and BL_SEEDS seeds: the measured image mean's bias against the predicted one
 *    within Student's t (family-wise ALPHA) times the seeds' standard error, and the
 *    least-squares log-log slope of the measured bias in the channel where it is largest
 *    within 0.15 of the prediction's slope (the asymptotic rate of the schedule is
 *    2 (alpha - 1) = -0.4: the bias goes as r^2 ~ i^{2 (alpha - 1)}, its mean over N passes
 *    as N^{2 (alpha - 1)}). After 64 passes the renderer's error estimate: its total
 *    (variance + bias) against the image's true relMSE (against the integral) within a
 *    factor of 3 either way; its bias part is printed against the predicted bias as a relMSE
 *    (mean b^2 / (ref^2 + 0.01)) but not asserted: on 256 pixels the extrapolation's noise is
 *    as large as the bias it measures (3 of 5 seeds clamp it to 0);
 *  - energy: the lossless ball in a unit furnace (test_beams_render.c test_beams_render_furnace):
 *    n^2 = 1.7689 in every channel, g 0 and 0.6. */
#define BEAMS_LONG 1
#include "test_beams_render.c"

#define BL_SEEDS 5
#define BL_R 1.5 /* m: the kernel reaches 0.56 m up or down, the tank is 2 m away */
#define BL_NK 4

static double slope_fit(const double *x, const double *y, int n) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (int i = 0; i < n; ++i) sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

static void test_beams_long_bias_falls_with_passes(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const int npass[BL_NK] = {1, 4, 16, 64};
  static const char *fog = "media.fog={\"sigma_s\":[0.3,0.6,1.2],\"sigma_a\":[0.1,0.2,0.4],"
                           "\"g\":0.5}";
  static double img[BL_NK][BL_SEEDS][3];
  double rimg0[3] = {0}, rimgN[BL_NK][3] = {{0}}, est_bias[BL_SEEDS], true_bias = 0;
  double est_total[BL_SEEDS], true_total[BL_SEEDS];
  double *r0 = NULL, *rN = NULL;
  int n = 0;
  for (int k = 0; k < BL_NK; ++k)
    for (int s = 0; s < BL_SEEDS; ++s) {
      char seedset[48], spp[32];
      snprintf(seedset, sizeof seedset, "integrator.seed=%d", 501 + 7 * s);
      snprintf(spp, sizeof spp, "film.spp=%d", npass[k]);
      const char *sets[6] = {"integrator.type=\"sppm\"", "integrator.photons_per_pass=60000",
                             "integrator.beam_radius=1.5", fog, spp, seedset};
      wl_scene sc;
      wl_render_stats st;
      wl_render_limits lim = {0, 0};
      lim.target_relmse = k == BL_NK - 1 ? 1e-30 : 0; /* asks for the estimate, never met */
      float *rgb = wl_test_render_file(cl, "tests/scenes/cons_fog.json", sets, 6, &lim, &sc, &st);
      assert_int_equal(st.nonfinite_samples, 0);
      n = sc.width * sc.height;
      if (!r0) {
        r0 = calloc((size_t)n * 3, sizeof *r0), rN = calloc((size_t)n * 3 * BL_NK, sizeof *rN);
        assert_true(r0 && rN);
        tank_refs(&sc, BL_R, npass, BL_NK, r0, rN);
        for (int p = 0; p < n; ++p)
          for (int c = 0; c < 3; ++c) {
            rimg0[c] += r0[3 * p + c] / n;
            for (int j = 0; j < BL_NK; ++j) rimgN[j][c] += rN[(j * n + p) * 3 + c] / n;
          }
        const double *b64 = rN + (size_t)(BL_NK - 1) * n * 3;
        for (int i = 0; i < 3 * n; ++i) {
          const double b = b64[i] - r0[i];
          true_bias += b * b / (r0[i] * r0[i] + 0.01) / (3.0 * n);
        }
      }
      if (k == BL_NK - 1) {
        est_bias[s] = st.estimated_relmse_bias, est_total[s] = st.estimated_relmse;
        true_total[s] = 0;
        for (int i = 0; i < 3 * n; ++i) {
          const double e = rgb[i] - r0[i];
          true_total[s] += e * e / (r0[i] * r0[i] + 0.01) / (3.0 * n);
        }
      }
      for (int c = 0; c < 3; ++c) {
        img[k][s][c] = 0;
        for (int p = 0; p < n; ++p) img[k][s][c] += rgb[3 * p + c] / n;
      }
      free(rgb);
      wl_scene_free(&sc);
    }
  const double tq = st_t_quantile(ALPHA / (3.0 * BL_NK), BL_SEEDS - 1);
  int bad = 0;
  double lx[BL_NK], ly[BL_NK], py[BL_NK];
  const int cb = 2; /* blue: the densest channel, the largest blur */
  for (int k = 0; k < BL_NK; ++k)
    for (int c = 0; c < 3; ++c) {
      double x[BL_SEEDS], mean, var;
      for (int s = 0; s < BL_SEEDS; ++s) x[s] = img[k][s][c];
      st_mean_var(x, BL_SEEDS, &mean, &var);
      const double sd = sqrt(var / BL_SEEDS), z = (mean - rimgN[k][c]) / sd;
      print_message("    %2d passes, channel %d: bias measured %+.3f %% +- %.3f, predicted %+.3f %%,"
                    " z %+.2f (bound %.2f)\n", npass[k], c, 100 * (mean / rimg0[c] - 1),
                    100 * sd / rimg0[c], 100 * (rimgN[k][c] / rimg0[c] - 1), z, tq);
      bad += !(fabs(z) <= tq);
      if (c == cb) {
        lx[k] = log((double)npass[k]);
        ly[k] = log(fabs(mean / rimg0[c] - 1));
        py[k] = log(rimgN[k][c] / rimg0[c] - 1);
      }
    }
  const double sm = slope_fit(lx, ly, BL_NK), sp = slope_fit(lx, py, BL_NK);
  const double alpha = 0.8;
  print_message("    log-log slope of the bias over 1..64 passes (channel %d): measured %.3f, "
                "predicted %.3f (asymptotically 2 (alpha - 1) = %.2f)\n", cb, sm, sp,
                2 * (alpha - 1));
  double em = 0, et = 0, tt = 0;
  for (int s = 0; s < BL_SEEDS; ++s) {
    em += est_bias[s] / BL_SEEDS, et += est_total[s] / BL_SEEDS, tt += true_total[s] / BL_SEEDS;
    print_message("    after 64 passes, seed %d: estimated relMSE %.3g (bias part %.3g), true %.3g\n",
                  s, est_total[s], est_bias[s], true_total[s]);
  }
  print_message("    mean: estimated %.3g / true %.3g = %.2f; bias part %.3g / predicted bias %.3g = "
                "%.2f\n", et, tt, et / tt, em, true_bias, em / true_bias);
  assert_true(fabs(sm - sp) <= 0.15);
  assert_true(et > tt / 3 && et < 3 * tt);
  assert_int_equal(bad, 0);
  free(r0);
  free(rN);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_beams_long_bias_falls_with_passes),
      cmocka_unit_test(test_beams_render_furnace),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  return cmocka_run_group_tests_name("beams_long", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
