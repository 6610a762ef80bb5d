/* test_estimate.c: the renderer's half-buffer error estimate (stats.estimated_relmse, from the
 * even and odd pass films) and the stopping rules of wl_render_limited.
 *  - the estimate tracks the true relMSE against a long reference render (other seed) within
 *    a factor of 2: median ratio over 5 seeds in [0.5, 2], and every ratio in [0.25, 4], at
 *    32 spp (at 8 spp this scene's caustic fireflies make it over-estimate ~2x, compare.h);
 *  - --target-error stops early at an even pass count once the estimate is below the target;
 *  - --time stops after at least one pass and well before film.spp;
 *  - the parts: pt's bias part is 0 and the total its variance part; pm's bias part is not
 *    estimated (-1), so is the total, and no target stops it; sppm's parts exist from 4
 *    passes on (-1 before), sum to the total, and --target-error compares the sum: on a box
 *    with a large bias (initial radius 0.6 m in a 2 m box), a target halfway between the
 *    16-pass variance part and total, which the variance alone reaches in fewer passes,
 *    must not stop the render with a total above the target.
 * Scene: scenes/tiny_pool.json (64x64, caustics through the water: heavy-tailed noise, the
 * hard case for the estimate). The reference takes about 7 s of the ~10 s this file runs. */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "compare.h"
#include "pathtrace.h"
#include "scene.h"

#define SCENE "scenes/tiny_pool.json"
#define REF_SPP "film.spp=1024"
#define TEST_SPP "film.spp=32"
#define NSEEDS 5
#define FACTOR 2.0 /* the tolerance on the median ratio */

/* Renders SCENE with the --set overrides. */
static float *render(wl_cl *cl, const char *const *sets, int nsets, const wl_render_limits *lim,
                     wl_scene *sc, wl_render_stats *st) {
  return wl_test_render_file(cl, SCENE, sets, nsets, lim, sc, st);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static void test_estimate_tracks_true_relmse(void **state) {
  /* over 5 seeds at 32 spp: estimate / relMSE(render, 1024-spp reference) has its median in
   * [1/2, 2] and no seed outside [1/4, 4] */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *ref_sets[] = {REF_SPP, "integrator.seed=1000"};
  float *ref = render(cl, ref_sets, 2, NULL, &sc, &st);
  const int w = sc.width, h = sc.height;
  wl_scene_free(&sc);
  double ratio[NSEEDS];
  for (int k = 0; k < NSEEDS; ++k) {
    char seed[64];
    snprintf(seed, sizeof seed, "integrator.seed=%d", 11 + k);
    const char *sets[] = {TEST_SPP, seed};
    float *img = render(cl, sets, 2, NULL, &sc, &st);
    wl_compare_metrics m;
    assert_int_equal(wl_compare_images(img, ref, w, h, 3, WL_COMPARE_THRESHOLD, &m), 0);
    assert_true(st.estimated_relmse > 0);
    ratio[k] = st.estimated_relmse / m.relmse;
    print_message("seed %d: estimated relMSE %.4g, true %.4g, ratio %.3f\n", 11 + k,
                  st.estimated_relmse, m.relmse, ratio[k]);
    assert_true(ratio[k] > 1.0 / (2 * FACTOR) && ratio[k] < 2 * FACTOR);
    free(img);
    wl_scene_free(&sc);
  }
  qsort(ratio, NSEEDS, sizeof ratio[0], cmp_double);
  assert_true(ratio[NSEEDS / 2] >= 1.0 / FACTOR && ratio[NSEEDS / 2] <= FACTOR);
  free(ref);
}

static void test_estimate_needs_two_passes(void **state) {
  /* one pass: no estimate (-1), stop reason spp */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=1"};
  free(render(cl, sets, 1, NULL, &sc, &st));
  assert_true(st.estimated_relmse == -1);
  assert_int_equal(st.stop, WL_STOP_SPP);
  wl_scene_free(&sc);
}

static void test_estimate_target_error_stops_early(void **state) {
  /* film.spp=256 with 4x the 8-spp estimate as the target (about what 2 passes give): stops
   * at an even count below 64, by target_error, with the final estimate <= the target */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets8[] = {"film.spp=8"};
  free(render(cl, sets8, 1, NULL, &sc, &st));
  wl_scene_free(&sc);
  const double target = st.estimated_relmse * 4; /* about what 2 passes give */
  const char *sets[] = {"film.spp=256"};
  wl_render_limits lim = {0, target};
  free(render(cl, sets, 1, &lim, &sc, &st));
  print_message("target %.4g: stopped after %d passes, estimate %.4g, %d checks\n", target,
                st.spp_done, st.estimated_relmse, st.estimate_checks);
  assert_int_equal(st.stop, WL_STOP_TARGET);
  assert_true(st.spp_done >= 2 && st.spp_done < 64 && st.spp_done % 2 == 0);
  assert_true(st.estimated_relmse <= target);
  assert_int_equal(st.estimate_checks, st.spp_done / 2);
  wl_scene_free(&sc);
}

static void test_estimate_time_budget_stops(void **state) {
  /* 0.05 s budget against 100000 passes: stops by time after >= 1 pass, far below the cap */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=100000"};
  wl_render_limits lim = {0.05, 0};
  free(render(cl, sets, 1, &lim, &sc, &st));
  print_message("time budget 0.05 s: %d passes in %.3f s\n", st.spp_done, st.render_s);
  assert_int_equal(st.stop, WL_STOP_TIME);
  assert_true(st.spp_done >= 1 && st.spp_done < 100000);
  assert_true(st.render_s < 2.0); /* one pass of 64x64 takes ~10 ms; generous for a busy box */
  wl_scene_free(&sc);
}


static void test_estimate_parts_pt(void **state) {
  /* pt, 4 passes: bias part exactly 0 (unbiased), total = variance part > 0 */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=4"};
  free(render(cl, sets, 1, NULL, &sc, &st));
  assert_true(st.estimated_relmse_bias == 0);
  assert_true(st.estimated_relmse_variance > 0);
  assert_true(st.estimated_relmse == st.estimated_relmse_variance);
  wl_scene_free(&sc);
}

static void test_estimate_pm_bias_not_estimated(void **state) {
  /* pm, 4 passes with a target of 1e6: bias part and total -1 (not estimated), the variance
   * part known, and the target never reached */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=4", "integrator.type=\"pm\"", "integrator.global_photons=20000",
                        "integrator.caustic_photons=20000", "film.width=16", "film.height=16"};
  wl_render_limits lim = {0, 1e6};
  free(render(cl, sets, 6, &lim, &sc, &st));
  assert_true(st.estimated_relmse_bias == -1);
  assert_true(st.estimated_relmse == -1);
  assert_true(st.estimated_relmse_variance > 0);
  assert_int_equal(st.stop, WL_STOP_SPP);
  assert_int_equal(st.spp_done, 4);
  wl_scene_free(&sc);
}

#define BOX "tests/scenes/est_box.json"

static void test_estimate_sppm_parts_and_target(void **state) {
  /* sppm on the box with a 0.6 m initial radius: 3 passes: no bias part, no total; 16: both
   * parts, summing to the total, a bias part > 0; then a target between the variance part and
   * the total, which the variance alone reaches before 16 passes: any stop by it has a total
   * <= the target */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets3[] = {"integrator.type=\"sppm\"", "integrator.initial_radius=0.6",
                         "integrator.photons_per_pass=20000", "film.width=16", "film.height=16",
                         "film.spp=3"};
  free(wl_test_render_file(cl, BOX, sets3, 6, NULL, &sc, &st));
  wl_scene_free(&sc);
  assert_true(st.estimated_relmse_variance > 0);
  assert_true(st.estimated_relmse_bias == -1 && st.estimated_relmse == -1);
  const char *sets16[] = {"integrator.type=\"sppm\"", "integrator.initial_radius=0.6",
                          "integrator.photons_per_pass=20000", "film.width=16",
                          "film.height=16", "film.spp=16"};
  free(wl_test_render_file(cl, BOX, sets16, 6, NULL, &sc, &st));
  wl_scene_free(&sc);
  print_message("sppm box, 16 passes: variance %.4g + bias %.4g = %.4g\n",
                st.estimated_relmse_variance, st.estimated_relmse_bias, st.estimated_relmse);
  assert_true(st.estimated_relmse_bias > 0);
  assert_true(fabs(st.estimated_relmse - st.estimated_relmse_variance -
                   st.estimated_relmse_bias) <= 1e-12 * st.estimated_relmse);
  wl_render_limits lim = {0, st.estimated_relmse_variance + st.estimated_relmse_bias / 2};
  free(wl_test_render_file(cl, BOX, sets16, 6, &lim, &sc, &st));
  wl_scene_free(&sc);
  print_message("target %.4g: stopped by %s after %d passes, total %.4g (variance %.4g)\n",
                lim.target_relmse, wl_stop_names[st.stop], st.spp_done, st.estimated_relmse,
                st.estimated_relmse_variance);
  if (st.stop == WL_STOP_TARGET) assert_true(st.estimated_relmse <= lim.target_relmse);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_estimate_needs_two_passes),
      cmocka_unit_test(test_estimate_target_error_stops_early),
      cmocka_unit_test(test_estimate_time_budget_stops),
      cmocka_unit_test(test_estimate_parts_pt),
      cmocka_unit_test(test_estimate_pm_bias_not_estimated),
      cmocka_unit_test(test_estimate_sppm_parts_and_target),
      cmocka_unit_test(test_estimate_tracks_true_relmse),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER")); /* one test */
  return cmocka_run_group_tests_name("estimate", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
