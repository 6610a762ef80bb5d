/* test_phillips.c: the ocean's Phillips spectrum and dispersion relation (host/ocean.c,
 * kernels/ocean.cl) against Tessendorf 2001 ("Simulating ocean water", eqs. 40-42 and
 * 14-15) written here in double:
 *  - P(K) = a exp(-1/(k Lw)^2) / k^4 |K^.W^|^2 exp(-k^2 l^2), Lw = V^2/g, K = 2 pi (n, m)/L,
 *    the directional exponent 2 as host/ocean.h documents; 0 at DC and on the Nyquist row
 *    and column; a = 1 when the amplitude is 0 (wl_ocean_mode_variance is the unscaled
 *    spectrum); the wind direction normalized, (0, 0) meaning +x. Checked at a table of wave
 *    vectors (along, across and against the wind, diagonal, short and long waves), wind
 *    speeds, directions, patch sizes and damping lengths. Both sides are double (about 20
 *    operations each, exp of arguments up to ~50): relative 1e-12; across the wind, where
 *    K^.W^ = 0, the rounding of the normalized wind (8 ulps) squared times the undirected
 *    spectrum.
 *  - w^2 = g k (deep) and g k tanh(k d) at depth d: read from the device's time-evolved
 *    spectrum of a single mode, whose h~(K0, t) = (A/2) e^{i w t} (times the grid's sign
 *    (-1)^(n+m), which cancels in the ratio to t = 0), at t = 1/w so the phase is 1 rad;
 *    shallow (k d = 0.01) to deep (k d = 100) and the deep branch. The phase comes from float
 *    w (baked), t and sincos (4 ulp): a few 1e-7 rad; allowed 2e-6 relative (32 ulp). */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ocean.h"

#define PI 3.14159265358979323846
#define G_MPS2 9.81
#define P_REL 1e-12
#define W_REL 2e-6

/* As test_ocean.c: clFFT 2.12.2's own sanitizer findings, off for this binary only. */
const char *__asan_default_options(void);
const char *__asan_default_options(void) { return "new_delete_type_mismatch=0"; }
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:FFTRepo::setProgramCode\n"; }

/* Tessendorf's Phillips spectrum for integer wave numbers (n, m) of an N-grid. */
static double phillips_ref(int nres, double size_m, double v_mps, double wx, double wz,
                           double a, double l_m, int n, int m) {
  if ((n == 0 && m == 0) || n <= -nres / 2 || m <= -nres / 2 || n >= nres / 2 || m >= nres / 2)
    return 0.0;
  double kx = 2 * PI * n / size_m, kz = 2 * PI * m / size_m, k = sqrt(kx * kx + kz * kz);
  double wl = sqrt(wx * wx + wz * wz);
  if (wl == 0) wx = 1, wz = 0, wl = 1;
  double c = (kx * wx + kz * wz) / (k * wl), lw = v_mps * v_mps / G_MPS2;
  return (a > 0 ? a : 1.0) * exp(-1.0 / (k * lw * k * lw)) / pow(k, 4) * c * c *
         exp(-k * k * l_m * l_m);
}

static void test_phillips_spectrum_matches_tessendorf(void **state) {
  /* wl_ocean_mode_variance at 4 winds x 4 directions x 3 dampings x 2 sizes x 2 amplitudes
   * x 16 wave vectors against phillips_ref, relative 1e-12 */
  (void)state;
  static const double speeds[4] = {2, 7.5, 15, 40};
  static const double dirs[4][2] = {{1, 0}, {3, 4}, {-1, 2}, {0, 0}};
  static const double damp[3] = {0, 0.05, 0.8};
  static const double sizes[2] = {20, 500};
  static const double amps[2] = {0, 3.5e-3};
  static const int modes[16][2] = {{1, 0}, {0, 1}, {-1, 0}, {3, 4}, {-4, 3}, {4, -3},
                                   {7, 1},  {-2, -9}, {15, 15}, {31, 0}, {31, -31}, {0, 0},
                                   {-32, 5}, {5, -32}, {12, -5}, {-20, 21}};
  int checked = 0, nonzero = 0, bad = 0;
  double worst = 0;
  for (int s = 0; s < 4; ++s)
    for (int d = 0; d < 4; ++d)
      for (int l = 0; l < 3; ++l)
        for (int z = 0; z < 2; ++z)
          for (int a = 0; a < 2; ++a)
            for (int k = 0; k < 16; ++k) {
              wl_ocean_desc o;
              memset(&o, 0, sizeof o);
              o.resolution = 64, o.size_m = sizes[z], o.wind_speed_mps = speeds[s];
              o.wind_dir[0] = dirs[d][0], o.wind_dir[1] = dirs[d][1];
              o.amplitude = amps[a], o.cutoff_m = damp[l], o.spectrum = WL_OCEAN_PHILLIPS;
              int n = modes[k][0], m = modes[k][1];
              double got = wl_ocean_mode_variance(&o, n, m);
              double want = phillips_ref(64, sizes[z], speeds[s], dirs[d][0], dirs[d][1],
                                         amps[a], damp[l], n, m);
              /* across the wind |K^.W^| is 0 only up to the rounding of the normalized
               * wind direction (8 ulps of 1): allowed (8 ulp)^2 of the undirected value */
              double c8 = 8 * 0x1p-53, nodir = phillips_ref(64, sizes[z], speeds[s], n, m,
                                                             amps[a], damp[l], n, m);
              double err = fabs(got - want);
              ++checked;
              nonzero += want > 1e-300;
              if (want > 1e-300) worst = fmax(worst, err / want);
              if (!(err <= P_REL * want + c8 * c8 * nodir) && bad++ < 6)
                print_error("V %g dir (%g %g) l %g L %g a %g mode (%d %d): P %.15g, "
                            "Tessendorf %.15g\n", speeds[s], dirs[d][0], dirs[d][1], damp[l],
                            sizes[z], amps[a], n, m, got, want);
            }
  print_message("  %d values (%d non-zero): worst relative error %.2e\n", checked, nonzero, worst);
  assert_true(nonzero > checked / 2);
  assert_int_equal(bad, 0);
}

static void test_phillips_dispersion_matches_formula(void **state) {
  /* the phase advance of a single mode's h~ over t = 1/w_ref is w t = 1 rad, with
   * w = sqrt(g k) deep and sqrt(g k tanh(k d)) at depth d (k d from 0.01 to 100) */
  wl_cl *cl = wl_test_cl(state);
  enum { N = 64 };
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  d.resolution = N, d.size_m = 100, d.spectrum = WL_OCEAN_SINGLE, d.amplitude = 0.5;
  d.mode_n = 1, d.mode_m = 0;
  wl_ocean *o = NULL;
  assert_int_equal(wl_ocean_create(cl, &d, &o), CL_SUCCESS);
  wl_ocean_set_packed(o, 0); /* slot 0 holds h~ alone */
  static const int modes[5][2] = {{1, 0}, {0, 3}, {-5, 2}, {12, -9}, {31, 31}};
  static const double sizes[2] = {10, 2000};
  static const double depths[6] = {0, 0.05, 1, 8, 200, 1e4};
  cl_float2 *s0 = malloc(4 * N * N * sizeof *s0), *s1 = malloc(4 * N * N * sizeof *s1);
  assert_true(s0 && s1);
  int bad = 0, shallow = 0, cases = 0;
  double worst = 0;
  for (int z = 0; z < 2; ++z)
    for (int dd = 0; dd < 6; ++dd)
      for (int k = 0; k < 5; ++k) {
        d.size_m = sizes[z], d.depth_m = depths[dd];
        d.mode_n = modes[k][0], d.mode_m = modes[k][1];
        assert_int_equal(wl_ocean_update(o, &d), CL_SUCCESS);
        double kk = 2 * PI / sizes[z] * hypot(modes[k][0], modes[k][1]), h = depths[dd];
        double w = h > 0 ? sqrt(G_MPS2 * kk * tanh(kk * h)) : sqrt(G_MPS2 * kk), t = 1.0 / w;
        assert_int_equal(wl_ocean_read_spectrum(o, 0.0, s0), CL_SUCCESS);
        assert_int_equal(wl_ocean_read_spectrum(o, t, s1), CL_SUCCESS);
        int i = (modes[k][0] + N) % N, j = (modes[k][1] + N) % N;
        cl_float2 a = s0[j * N + i], b = s1[j * N + i];
        /* phase of b / a */
        double re = (double)b.s[0] * a.s[0] + (double)b.s[1] * a.s[1];
        double im = (double)b.s[1] * a.s[0] - (double)b.s[0] * a.s[1];
        double ph = atan2(im, re), err = fabs(ph - (double)(float)t * w);
        double amp = hypot(a.s[0], a.s[1]);
        ++cases;
        shallow += h > 0 && kk * h < 0.3;
        worst = fmax(worst, err);
        if (!(err <= W_REL) || fabs(amp - 0.25) > 1e-6) {
          if (bad++ < 6)
            print_error("L %g depth %g mode (%d %d) k %g: phase %.9f rad, w t = %.9f "
                        "(w = %.9g), |h~| %.7f (A/2 = 0.25)\n", sizes[z], h, modes[k][0],
                        modes[k][1], kk, ph, (float)t * w, w, amp);
        }
      }
  print_message("  %d modes (%d with k d < 0.3): worst phase error %.2e rad\n", cases, shallow,
                worst);
  free(s0);
  free(s1);
  wl_ocean_destroy(o);
  assert_true(shallow >= 5);
  assert_int_equal(bad, 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_phillips_spectrum_matches_tessendorf),
      cmocka_unit_test(test_phillips_dispersion_matches_formula),
  };
  return cmocka_run_group_tests_name("phillips", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
