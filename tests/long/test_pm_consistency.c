/* test_pm_consistency.c (make check-long): pm's image mean on tests/scenes/pmc_sine.json
 * against the light tracer of tests/pm_lighttracer.h (16e6 rays), at k = 50 and k = 10, for
 * three photon counts (caustic 0.25e6, 1e6, 4e6 with global a tenth of that), each over three
 * seeds. Tolerance of each configuration's mean over the seeds: 4 standard errors from the
 * spread between the seeds (and the tracer's own) plus the 1 % (k = 50) or 3 % (k = 10) that
 * issue 22 allows the estimate's remaining bias; the bias must not grow with the photons
 * beyond that noise. */
#include "cl_fixture.h"
#include "kernel_run.h"

#include <stdio.h>

#include "pathtrace.h"
#include "pm_lighttracer.h"
#include "pmc_sine.h"
#include "scene.h"

static void test_pm_consistency_photon_counts(void **state) {
  wl_cl *cl = wl_test_cl(state);
  lt_scene s = pmc_sine_scene();
  lt_result r;
  lt_trace(&s, 16000000, 23, &r);
  static const int ks[2] = {50, 10};
  static const long caustic[3] = {250000, 1000000, 4000000};
  for (int ki = 0; ki < 2; ++ki)
    for (int ci = 0; ci < 3; ++ci) {
      char kset[64], cset[64], gset[64], sset[64];
      snprintf(kset, sizeof kset, "integrator.k=%d", ks[ki]);
      snprintf(cset, sizeof cset, "integrator.caustic_photons=%ld", caustic[ci]);
      snprintf(gset, sizeof gset, "integrator.global_photons=%ld", caustic[ci] / 10);
      double m[3], sum = 0, ss = 0;
      for (int seed = 0; seed < 3; ++seed) {
        snprintf(sset, sizeof sset, "integrator.seed=%d", 101 + seed);
        const char *sets[5] = {kset, cset, gset, sset, "film.spp=8"};
        m[seed] = pmc_sine_render_mean(cl, sets, 5, NULL) / r.mean;
        sum += m[seed];
      }
      double mean = sum / 3;
      for (int i = 0; i < 3; ++i) ss += (m[i] - mean) * (m[i] - mean);
      double se = sqrt(ss / 2 / 3 + (r.se / r.mean) * (r.se / r.mean));
      double tol = (ks[ki] == 50 ? 0.01 : 0.03) + 4 * se;
      print_message("k %d, caustic %ld: pm / tracer %.4f (seeds %.4f %.4f %.4f), tolerance "
                    "%.4f\n", ks[ki], caustic[ci], mean, m[0], m[1], m[2], tol);
      assert_true(fabs(mean - 1) < tol);
    }
  free(r.img);
}

int main(void) {
  const struct CMUnitTest t[] = {cmocka_unit_test(test_pm_consistency_photon_counts)};
  return cmocka_run_group_tests_name("pm_consistency", t, wl_test_cl_setup, wl_test_cl_teardown);
}
