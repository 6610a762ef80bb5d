/* test_sppm.c: stochastic progressive photon mapping (host/sppm.c, kernels/sppm.cl) converges,
 * for every alpha and initial_radius, to the right answer.
 *
 *  - error falls with the passes: in a closed diffuse box with a large initial radius (the
 *    bias of the density estimate dominates), the relMSE against a long pt render falls from
 *    2 to 8 to 32 passes by more than 3 standard errors of the difference, the standard
 *    errors from the spread between 3 seeds, and at 32 passes it is below the error of alpha
 *    = 1 (a radius that never shrinks: the bias stays) by as much. The variance alone falls
 *    with the passes too; the comparison with alpha = 1 is what needs the radius to shrink.
 *  - flat-water caustic, closed form: a delta sun 60 degrees high through a flat water sheet
 *    onto a Lambert floor (albedo 0.5) seen from under the water with max_depth 2: the floor's
 *    radiance is rho / pi E cos(theta) T(theta), theta = 30 degrees, T the Fresnel
 *    transmittance (/work/shared/WATER.md; the refraction changes the beam's direction, not
 *    the irradiance of a horizontal floor under a horizontal surface). The irradiance is
 *    uniform, so the density estimate has no bias for any radius, and each of (alpha,
 *    initial_radius) = (2/3, 0.02 m), (0.5, 0.08 m), (0.9, 0.08 m) must give it: per quadrant of the
 *    image and over the image, within t standard errors, the standard error from 16 ratios
 *    (4 seeds x 4 quadrants, 15 degrees of freedom), t = 4.07 (two-sided 1e-3).
 */
#include "cl_fixture.h"
#include "kernel_run.h"
#include "sun_flat.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compare.h"
#include "pathtrace.h"
#include "scene.h"

static const double PI = 3.14159265358979323846;

/* Fresnel transmittance of unpolarised light from air into water at incidence cos ci. */
static double fresnel_t(double ci, double n) {
  double st = sqrt(1 - ci * ci) / n, ct = sqrt(1 - st * st);
  double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
  return 1 - 0.5 * (rs * rs + rp * rp);
}

/* Mean and standard error of x[0..n) (n - 1 degrees of freedom). */
static void mean_se(const double *x, int n, double *mean, double *se) {
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) s += x[i];
  *mean = s / n;
  for (int i = 0; i < n; ++i) s2 += (x[i] - *mean) * (x[i] - *mean);
  *se = sqrt(s2 / (n - 1) / n);
}

/* The closed diffuse box of test_pm.c at 16 x 16, with an initial radius of 0.6 m (30 % of
 * the box: the density estimate's blur across the walls' corners dominates the error). */
static const char *BOX =
    "{\"camera\": {\"position\": [0, 0, 0.95], \"look_at\": [0, 0, 0], \"fov_deg\": 70},"
    " \"film\": {\"width\": 16, \"height\": 16, \"spp\": 512},"
    " \"integrator\": {\"type\": \"pt\", \"max_depth\": 6, \"seed\": 1000003,"
    "                  \"photons_per_pass\": 20000, \"initial_radius\": 0.6},"
    " \"materials\": [{\"name\": \"w\", \"type\": \"lambert\", \"albedo\": [0.7, 0.5, 0.3]},"
    "               {\"name\": \"e\", \"type\": \"emitter\", \"radiance\": 5}],"
    " \"shapes\": [{\"type\": \"box\", \"material\": \"w\", \"min\": [-1, -1, -1],"
    "              \"max\": [1, 1, 1], \"inward\": true},"
    "             {\"type\": \"quad\", \"material\": \"e\","
    "              \"corners\": [[-0.3, 0.99, -0.3], [0.3, 0.99, -0.3], [0.3, 0.99, 0.3],"
    "                            [-0.3, 0.99, 0.3]]}]}";

#define FALL_SEEDS 3
#define FALL_K 3.0 /* standard errors the drop must exceed */

/* Mean and standard error over FALL_SEEDS seeds of the box's relMSE against ref after
 * `passes` sppm passes with radius reduction alpha. */
static void box_error(wl_cl *cl, const float *ref, int passes, const char *alpha, double *m,
                      double *se) {
  double e[FALL_SEEDS];
  wl_scene sc;
  wl_render_stats st;
  for (int s = 0; s < FALL_SEEDS; ++s) {
    char spp[64], seed[64];
    snprintf(spp, sizeof spp, "film.spp=%d", passes);
    snprintf(seed, sizeof seed, "integrator.seed=%d", 1 + s);
    const char *sets[] = {"integrator.type=\"sppm\"", spp, seed, alpha};
    float *img = wl_test_render_json(cl, BOX, sets, 4, &sc, &st);
    wl_compare_metrics cm;
    assert_int_equal(wl_compare_images(img, ref, sc.width, sc.height, 3, WL_COMPARE_THRESHOLD,
                                       &cm), 0);
    e[s] = cm.relmse;
    free(img);
    wl_scene_free(&sc);
  }
  mean_se(e, FALL_SEEDS, m, se);
  print_message("sppm box, %2d passes, %s: relMSE %.4g +- %.2g (mean radius %.3g m)\n", passes,
                alpha, *m, *se, st.sppm_radius_mean);
}

static void test_sppm_error_falls_with_passes(void **state) {
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  float *ref = wl_test_render_json(cl, BOX, NULL, 0, &sc, &st);
  wl_scene_free(&sc);
  static const int passes[3] = {2, 8, 32};
  double m[3], se[3], m_fixed, se_fixed;
  for (int k = 0; k < 3; ++k) box_error(cl, ref, passes[k], "integrator.alpha=0.6666667", &m[k],
                                        &se[k]);
  box_error(cl, ref, 32, "integrator.alpha=1", &m_fixed, &se_fixed);
  for (int k = 0; k < 2; ++k)
    assert_true(m[k] - m[k + 1] > FALL_K * sqrt(se[k] * se[k] + se[k + 1] * se[k + 1]));
  /* the shrinking radius takes the error below the fixed radius's bias floor */
  assert_true(m_fixed - m[2] > FALL_K * sqrt(se_fixed * se_fixed + se[2] * se[2]));
  free(ref);
}

/* The flat-water sun scene of sun_flat.h: a delta sun through a flat water sheet (y = 1) onto
 * a Lambert floor (y = 0), seen from under the water (y = 0.9) looking down; max_depth 2, so
 * no light returns from the sheet's underside. The view covers +-0.52 m of the 8 x 8 m floor. */
static const char *SUN_FLAT = SUN_FLAT_JSON(
    "{\"type\": \"sppm\", \"max_depth\": 2, \"photons_per_pass\": 100000,"
    "                  \"seed\": 5}");

#define FLAT_SEEDS 4
#define FLAT_T 4.07 /* Student t, 15 degrees of freedom, two-sided 1e-3 */

/* Mean of channel 0 over the quadrant q (0..3) of a w x h image. */
static double quadrant_mean(const float *img, int w, int h, int q) {
  const int x0 = (q & 1) * w / 2, y0 = (q >> 1) * h / 2;
  double s = 0;
  for (int y = y0; y < y0 + h / 2; ++y)
    for (int x = x0; x < x0 + w / 2; ++x) s += img[3 * ((size_t)y * w + x)];
  return s / ((w / 2) * (h / 2));
}

static void test_sppm_flat_water_closed_form(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const double ci = cos(30 * PI / 180), expect = 0.5 / PI * ci * fresnel_t(ci, 1.33);
  static const char *variants[][2] = {
      {"integrator.alpha=0.6666667", "integrator.initial_radius=0.02"},
      {"integrator.alpha=0.5", "integrator.initial_radius=0.08"},
      {"integrator.alpha=0.9", "integrator.initial_radius=0.08"}};
  for (size_t v = 0; v < sizeof variants / sizeof variants[0]; ++v) {
    double ratio[FLAT_SEEDS * 4], quad[4] = {0, 0, 0, 0};
    for (int s = 0; s < FLAT_SEEDS; ++s) {
      char seed[64];
      snprintf(seed, sizeof seed, "integrator.seed=%d", 1 + s);
      const char *sets[] = {variants[v][0], variants[v][1], seed};
      wl_scene sc;
      wl_render_stats st;
      float *img = wl_test_render_json(cl, SUN_FLAT, sets, 3, &sc, &st);
      for (int q = 0; q < 4; ++q) {
        ratio[4 * s + q] = quadrant_mean(img, sc.width, sc.height, q) / expect;
        quad[q] += ratio[4 * s + q] / FLAT_SEEDS;
      }
      free(img);
      wl_scene_free(&sc);
    }
    double m, se;
    mean_se(ratio, FLAT_SEEDS * 4, &m, &se);
    const double sd = se * sqrt(FLAT_SEEDS * 4.0); /* one ratio's spread */
    print_message("sppm flat water (%s, %s): radiance / closed form %.4f +- %.4f; quadrants "
                  "%.4f %.4f %.4f %.4f\n", variants[v][0], variants[v][1], m, se, quad[0],
                  quad[1], quad[2], quad[3]);
    assert_true(fabs(m - 1) < FLAT_T * se);
    for (int q = 0; q < 4; ++q) assert_true(fabs(quad[q] - 1) < FLAT_T * sd / sqrt(FLAT_SEEDS));
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sppm_flat_water_closed_form),
      cmocka_unit_test(test_sppm_error_falls_with_passes),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER")); /* one test */
  return cmocka_run_group_tests_name("sppm", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
