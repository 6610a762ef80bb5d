/* pmc_sine.h: the sine-wave pool tests/scenes/pmc_sine.json for the pm consistency tests
 * (test_pm_lighttracer.c, tests/long/test_pm_consistency.c): the same scene spelt for the
 * light tracer of pm_lighttracer.h, and the renderer's image mean on the file.
 * Header-only (static functions); needs cmocka (through kernel_run.h). */
#ifndef WL_PMC_SINE_H
#define WL_PMC_SINE_H
#include "kernel_run.h"
#include "pm_lighttracer.h"

#define PMC_SINE_JSON "tests/scenes/pmc_sine.json"

/* The scene of PMC_SINE_JSON for lt_trace. */
static inline lt_scene pmc_sine_scene(void) {
  lt_scene s = {.h = 4, .y0 = 1, .amp = 0.03, .lam = 0.5, .rho = 0.5, .ior = 1.33, .e0 = 1,
                .elev_deg = 60, .sun_r_deg = 0, .cam_h = 0.9, .fov_deg = 90, .nx = 257,
                .w = 64, .max_vertices = 10};
  return s;
}

/* Renders PMC_SINE_JSON with the overrides sets[0..nsets) and returns the image mean of
 * channel 0; *shade_s (if not NULL) gets the pt_shade stage's seconds, where pm's estimates
 * run. Checks that the file still is the scene of pmc_sine_scene where an override cannot
 * change it (the film and the sun). */
static inline double pmc_sine_render_mean(wl_cl *cl, const char *const *sets, int nsets,
                                          double *shade_s) {
  const lt_scene s = pmc_sine_scene();
  wl_scene sc;
  wl_render_stats st;
  float *img = wl_test_render_file(cl, PMC_SINE_JSON, sets, nsets, NULL, &sc, &st);
  assert_int_equal(sc.width, s.w);
  assert_int_equal(sc.height, s.w);
  int suns = 0;
  for (size_t i = 0; i < sc.num_lights; ++i)
    if (sc.lights[i].type == WL_LIGHT_SUN) {
      ++suns;
      assert_true(fabs(sc.lights[i].p0.s[1] - sin(s.elev_deg * LT_PI / 180)) < 1e-6);
    }
  assert_int_equal(suns, 1);
  double mean, se;
  wl_test_image_mean(img, (size_t)sc.width * sc.height, 0, &mean, &se);
  if (shade_s) *shade_s = st.stage_s[2];
  free(img);
  wl_scene_free(&sc);
  return mean;
}
#endif
