/* test_closed_form_long.c: the closed-form sun-under-water checks of tests/test_closed_form.c
 * at sample counts too large for make test (make check-long).
 *  - pt, sun of radius 5 deg: the floor under flat water is reached only by BSDF-sampled paths
 *    that refract out into the disk (about one in 300), so the image needs 8192 spp;
 *  - pt and pm at 20 deg with 8 to 16 times make test's samples, to resolve biases of a few
 *    tenths of a percent in the image mean.
 * Reference, statistics and tolerances as in test_closed_form.c (tests/closed_form.h): the
 * floor is uniform, so the per-pixel variance is pooled over the image; pt's pixels are
 * independent (image-mean standard error from the pooled variance), pm's share the photon
 * map (image-mean standard error from the spread between seeds, Student t). */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "closed_form.h"

static int cf_water_case(wl_cl *cl, const char *integ, double r_deg, int spp, int photons,
                         int seeds) {
  double f[3], secs;
  cf_water_floor(r_deg, 1.33, f);
  /* the search radius holding about 190 photons (2.5 cm at 400000): k = 256 is not reached */
  char *json = cf_water_json(integ, r_deg, spp, photons, 0.025 * sqrt(400000.0 / fmax(photons, 1)));
  cf_stats st = cf_render(cl, json, seeds, 1000, &secs);
  double *ref = malloc(sizeof(double) * 3 * st.w * st.h);
  assert_non_null(ref);
  double pos[3] = {0, -0.1, 0}, at[3] = {0, -0.5, 0}, up[3] = {0, 0, -1};
  cf_cam cam = cf_camera(pos, at, up, 60, st.w, st.h);
  cf_reference(&cam, cf_const_field, f, CF_SUB, ref, NULL);
  char what[96];
  snprintf(what, sizeof what, "long: sun r=%g deg under water, %s, %d seeds (%.1f s)", r_deg,
           integ, seeds, secs);
  int bad = cf_compare(what, &st, ref, CF_POOLED, NULL, NULL, photons == 0);
  free(ref);
  cf_stats_free(&st);
  free(json);
  return bad;
}

static void test_cfl_pt_sun_5deg_under_water(void **state) {
  wl_cl *cl = wl_test_cl(state);
  assert_int_equal(cf_water_case(cl, "pt", 5, 1024, 0, 8), 0);
}

static void test_cfl_pt_sun_20deg_under_water(void **state) {
  wl_cl *cl = wl_test_cl(state);
  assert_int_equal(cf_water_case(cl, "pt", 20, 1024, 0, 8), 0);
}

static void test_cfl_pm_sun_20deg_under_water(void **state) {
  wl_cl *cl = wl_test_cl(state);
  assert_int_equal(cf_water_case(cl, "pm", 20, 4, 1600000, 16), 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_cfl_pt_sun_5deg_under_water),
      cmocka_unit_test(test_cfl_pt_sun_20deg_under_water),
      cmocka_unit_test(test_cfl_pm_sun_20deg_under_water),
  };
  return cmocka_run_group_tests_name("closed_form_long", tests, wl_test_cl_setup,
                                     wl_test_cl_teardown);
}
