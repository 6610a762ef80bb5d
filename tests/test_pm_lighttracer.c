/* test_pm_lighttracer.c: pm against an independent light tracer (tests/pm_lighttracer.h).
 *
 *  - the tracer itself on flat water against the closed form: the first floor hits carry
 *    E_d = e0 cos(theta) T(theta) (Fresnel transmittance), and each floor bounce returns the
 *    share rho R_h of it, R_h = int R(theta) 2 cos sin dtheta the cosine-weighted reflectance
 *    of the water's underside (total internal reflection included; quadrature here), so a
 *    region far from the sheet's edges gets E_d sum_{j < 5} (rho R_h)^j (5 floor hits fit
 *    in the 10 vertices);
 *  - pm at its defaults (16 spp, 2e5 + 2e6 photons, k = 50, precompute, final gather) on the
 *    sine-wave pool tests/scenes/pmc_sine.json: the image mean against the tracer's;
 *  - pm with the global map only (no caustic map): the same.
 * WL_PMC_SETS="key=value;key=value" renders pmc_sine.json with those overrides as well and
 * prints the ratio (a measurement aid; it asserts nothing).
 */
#include "cl_fixture.h"
#include "kernel_run.h"

#include <stdio.h>

#include "pathtrace.h"
#include "pm_lighttracer.h"
#include "pmc_sine.h"
#include "scene.h"

/* Cosine-weighted reflectance of the water's underside into the water (Simpson). */
static double underside_reflectance(double n) {
  const int m = 20000;
  double sum = 0, ct;
  for (int i = 0; i <= m; ++i) {
    double th = 0.5 * LT_PI * i / m, c = cos(th);
    double f = lt_fresnel(c > 0 ? c : 0, n, 1, &ct) * 2 * c * sin(th);
    sum += f * (i == 0 || i == m ? 1 : (i % 2 ? 4 : 2));
  }
  return sum * 0.5 * LT_PI / m / 3;
}

static void test_pm_lighttracer_flat_closed_form(void **state) {
  (void)state;
  /* a 100 x 100 m sheet; the "view" is the central 50 x 50 m (the tracer's camera is only a
   * splatting grid, so fov may exceed what a camera under the water could see) */
  lt_scene s = pmc_sine_scene();
  s.amp = 0, s.h = 50, s.nx = 3, s.w = 8;
  s.fov_deg = 2 * atan(25 / s.cam_h) * 180 / LT_PI;
  lt_result r;
  lt_trace(&s, 2000000, 7, &r);
  double ci = cos(30 * LT_PI / 180), ct, ed = s.e0 * ci * (1 - lt_fresnel(ci, 1, s.ior, &ct));
  double q = s.rho * underside_reflectance(s.ior), tot = 0;
  for (int j = 0; j < 5; ++j) tot += pow(q, j);
  double ld = s.rho / LT_PI * ed, lt = ld * tot;
  /* the direct part is the same rays' first hits: its standard error is below the total's
   * times the direct share (first hits are a sum over the same independent rays) */
  print_message("flat tracer: direct %.6f (closed form %.6f), total %.6f +- %.6f (closed form "
                "%.6f; R_h %.4f)\n", r.direct, ld, r.mean, r.se, lt, q / s.rho);
  assert_true(fabs(r.mean - lt) < 5 * r.se);
  assert_true(fabs(r.direct - ld) < 5 * r.se);
  free(r.img);
}

/* pm's noise in the mean over the view: the caustic photons carry equal power, so the count
 * that lands in the view is Poisson with mean N_c f, f = the view's share of the sheet's
 * transmitted flux, about (view flux) / (e0 cos 30 sheet area); its relative sigma
 * 1/sqrt(N_c f). The global map's share (the light after a floor bounce, about 20 % here)
 * has its 2e5 photons: sigma 0.2/sqrt(N_g f). Tolerance: 4 combined sigmas (with the
 * tracer's); the sample-point estimate conserves the maps' flux, so only the blur across the
 * view's edge is left of its bias, well below that (0.2 % in tests/long/test_pm_consistency.c;
 * issue 22's target is 1 %). */
static void test_pm_lighttracer_defaults(void **state) {
  wl_cl *cl = wl_test_cl(state);
  lt_scene s = pmc_sine_scene();
  lt_result r;
  lt_trace(&s, 2000000, 11, &r);
  double X = s.cam_h * tan(0.5 * s.fov_deg * LT_PI / 180), view = 4 * X * X;
  double f = r.mean * LT_PI / s.rho * view / (s.e0 * cos(30 * LT_PI / 180) * 4 * s.h * s.h);
  double sig_pm = sqrt(1 / (2e6 * f) + 0.04 / (2e5 * f));
  double t_render;
  double m = pmc_sine_render_mean(cl, NULL, 0, &t_render);
  double rel = m / r.mean - 1, sig = sqrt(sig_pm * sig_pm + (r.se / r.mean) * (r.se / r.mean));
  print_message("pmc_sine pm defaults: %.6f / tracer %.6f +- %.6f = %.4f (tolerance %.4f, "
                "shade %.2f s)\n", m, r.mean, r.se, 1 + rel, 4 * sig, t_render);
  const char *env = getenv("WL_PMC_SETS");
  if (env && *env) {
    char buf[1024], *sets[16];
    int ns = 0;
    snprintf(buf, sizeof buf, "%s", env);
    for (char *t = strtok(buf, ";"); t && ns < 16; t = strtok(NULL, ";")) sets[ns++] = t;
    double t2, m2 = pmc_sine_render_mean(cl, (const char *const *)sets, ns, &t2);
    print_message("pmc_sine with %s: %.6f / tracer = %.4f (shade %.2f s)\n", env, m2,
                  m2 / r.mean, t2);
  }
  assert_true(fabs(rel) < 4 * sig);
  free(r.img);
}

/* pm without a caustic map (caustic_photons 0, 2e6 global photons): the global map's
 * L S+ D photons must carry the caustics (WL_PM_GLOBAL_CAUSTICS). Noise: the sun's photons
 * leave a disc of radius R (half the scene bounds' diagonal) with equal power, so the count
 * landing in the view is Poisson with mean N_g f, f = (view flux) / (e0 pi R^2). Tolerance
 * 4 sigma, as for the defaults. */
static void test_pm_lighttracer_global_only(void **state) {
  wl_cl *cl = wl_test_cl(state);
  lt_scene s = pmc_sine_scene();
  lt_result r;
  lt_trace(&s, 2000000, 13, &r);
  double X = s.cam_h * tan(0.5 * s.fov_deg * LT_PI / 180), view = 4 * X * X;
  double R2 = 2 * s.h * s.h + 0.25 * (s.y0 + s.amp) * (s.y0 + s.amp);
  double f = r.mean * LT_PI / s.rho * view / (s.e0 * LT_PI * R2), ng = 2e6;
  double sig = sqrt(1 / (ng * f) + (r.se / r.mean) * (r.se / r.mean));
  const char *sets[2] = {"integrator.caustic_photons=0", "integrator.global_photons=2000000"};
  double t, m = pmc_sine_render_mean(cl, sets, 2, &t);
  print_message("pmc_sine global map only: %.6f / tracer %.6f = %.4f (tolerance %.4f)\n", m,
                r.mean, m / r.mean, 4 * sig);
  assert_true(fabs(m / r.mean - 1) < 4 * sig);
  free(r.img);
}

int main(void) {
  const struct CMUnitTest t[] = {
      cmocka_unit_test(test_pm_lighttracer_flat_closed_form),
      cmocka_unit_test(test_pm_lighttracer_defaults),
      cmocka_unit_test(test_pm_lighttracer_global_only),
  };
  return cmocka_run_group_tests_name("pm_lighttracer", t, wl_test_cl_setup, wl_test_cl_teardown);
}
