/* test_ocean_slope.c: waves calibrated to the wind (host/ocean_slope.c, ocean.c's
 * WL_OCEAN_CAL_COX_MUNK), against Cox & Munk's clean-surface mean-square slope
 * sigma^2 = 0.003 + 5.12e-3 U (Cox & Munk 1954).
 *  - For U = 2, 5, 10, 15 m/s (Phillips, N = 256 over 200 m, the default damping 1 cm): the
 *    generated surface's mean-square slope, measured on the device's FFT slopes over the
 *    grid (one realization, seed 5) and, independently, by central differences of the heights
 *    corrected by the spectral factor of the difference (below), plus the sub-grid part
 *    computed here, within 10 % of Cox-Munk (the tolerance).
 *    The sub-grid part here: the continuous Phillips spectrum's total mean-square slope (its
 *    direction factor cos^2 integrates to pi; the radial integral of exp(-1/(k Lw)^2 - k^2
 *    l^2) / k by the midpoint rule in ln k) minus its part inside the grid's square of modes
 *    (a 2-D midpoint sum, 4 x 4 points per mode cell), times the scale the ocean applied
 *    (its variance over the test's own sum of the unscaled mode variances). A different
 *    route from the library's polar quadrature outside the square: the two agree to 1e-3.
 *  - The library's expected resolved slope (2 sum k^2 P) against the realization: within 4
 *    times the realization's relative spread sqrt(2 sum w^2) / sum w (w = each mode's share).
 *  - Scene: an ocean shape without a or rms_height is calibrated; with either it is not;
 *    calibration cox_munk with rms_height is refused with one line.
 * The Phillips spectrum itself is checked against Tessendorf's formula in test_phillips.c. */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ocean.h"
#include "scene.h"
#include "wl_error.h"

#define PI 3.14159265358979323846
#define G 9.81
#define CM_TOL 0.10
#define SUB_TOL 1e-3
#define RES_SIGMAS 4.0

const char *__asan_default_options(void);
const char *__asan_default_options(void) { return "new_delete_type_mismatch=0"; }
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:FFTRepo::setProgramCode\n"; }

/* Phillips' continuous density a=1 (per dK^2), damping l, wind (1, 0) */
static double ref_density(double kx, double kz, double u, double l, double dk) {
  double k2 = kx * kx + kz * kz, lw = u * u / G;
  if (!(k2 > 0)) return 0;
  double c = kx * kx / k2;
  return exp(-1 / (k2 * lw * lw)) / (k2 * k2) * c * exp(-k2 * l * l) / (dk * dk);
}

/* 2 int k^2 density over the whole plane: 2 pi int exp(..)/k dk / dk^2 */
static double ref_total(double u, double l, double dk) {
  double lw = u * u / G, sum = 0, lo = log(1e-4 / lw), hi = log(12 / l);
  int n = 200000;
  double ds = (hi - lo) / n;
  for (int i = 0; i < n; ++i) {
    double k = exp(lo + (i + 0.5) * ds); /* int f(k) dk = int f k ds */
    sum += exp(-1 / (k * k * lw * lw) - k * k * l * l) / k * k * ds;
  }
  return 2 * PI * sum / (dk * dk);
}

/* 2 int k^2 density inside |kx|, |kz| < edge: 4 x 4 points per mode cell */
static double ref_inside(int nres, double u, double l, double dk) {
  int half = nres / 2, q = 4;
  double edge = (half - 0.5) * dk, h = dk / q, sum = 0;
  int m = (int)(2 * edge / h + 0.5);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      double kx = -edge + (i + 0.5) * h, kz = -edge + (j + 0.5) * h;
      sum += 2 * (kx * kx + kz * kz) * ref_density(kx, kz, u, l, dk) * h * h;
    }
  return sum;
}

static void test_slope_cox_munk(void **state) {
  /* resolved (FFT slopes and differences) + sub-grid within 10 % of Cox-Munk at 4 winds */
  wl_cl *cl = wl_test_cl(state);
  static const double winds[] = {2, 5, 10, 15};
  const int n = 256;
  const double size = 200, l = WL_OCEAN_CAPILLARY_L, dk = 2 * PI / size, dx = size / n;
  float *h = malloc((size_t)n * n * sizeof *h), *sl = malloc(2 * (size_t)n * n * sizeof *sl);
  assert_true(h && sl);
  for (size_t w = 0; w < sizeof winds / sizeof winds[0]; ++w) {
    wl_ocean_desc d;
    memset(&d, 0, sizeof d);
    d.resolution = n, d.size_m = size, d.wind_speed_mps = winds[w], d.seed = 5;
    d.wind_dir[0] = 1, d.calibration = WL_OCEAN_CAL_COX_MUNK;
    wl_ocean *o = NULL;
    assert_int_equal(wl_ocean_create(cl, &d, &o), CL_SUCCESS);
    wl_ocean_fields f;
    memset(&f, 0, sizeof f);
    f.height = h, f.slope = sl;
    assert_int_equal(wl_ocean_evaluate(o, 0.0, &f), CL_SUCCESS);
    /* the scale the ocean applied: its variance over the unscaled sum */
    double sum = 0;
    for (int m = -n / 2; m < n / 2; ++m)
      for (int k = -n / 2; k < n / 2; ++k) sum += wl_ocean_mode_variance(&d, k, m);
    double scale = wl_ocean_variance(o) / (2 * sum);
    double fft = 0, fd = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        size_t at = (size_t)j * n + i;
        fft += (double)sl[2 * at] * sl[2 * at] + (double)sl[2 * at + 1] * sl[2 * at + 1];
        double hx = (h[(size_t)j * n + (i + 1) % n] - h[(size_t)j * n + (i + n - 1) % n]) / (2 * dx);
        double hz = (h[(size_t)((j + 1) % n) * n + i] - h[(size_t)((j + n - 1) % n) * n + i]) / (2 * dx);
        fd += hx * hx + hz * hz;
      }
    fft /= (double)n * n, fd /= (double)n * n;
    /* a central difference sees mode k_x as sin(k_x dx)/dx: divide the difference's
     * expected slope by the spectrum's own ratio of the two */
    double want_fd = 0, want_k = 0, w2 = 0;
    for (int m = -n / 2 + 1; m < n / 2; ++m)
      for (int k = -n / 2 + 1; k < n / 2; ++k) {
        double p = wl_ocean_mode_variance(&d, k, m), kx = dk * k, kz = dk * m;
        double sx = sin(kx * dx) / dx, sz = sin(kz * dx) / dx;
        want_fd += 2 * p * (sx * sx + sz * sz), want_k += 2 * p * (kx * kx + kz * kz);
        w2 += pow(2 * p * (kx * kx + kz * kz), 2);
      }
    fd *= want_k / want_fd;
    double sub = (ref_total(winds[w], l, dk) - ref_inside(n, winds[w], l, dk)) * scale;
    double lib_sub = wl_ocean_mss_subgrid(&d) * scale, lib_res = wl_ocean_mss_resolved(&d) * scale;
    double cm = 0.003 + 5.12e-3 * winds[w];
    printf("  U %4.1f: resolved %.5f (FFT) %.5f (differences) expected %.5f, sub-grid %.5f "
           "(library %.5f); total %.5f vs Cox-Munk %.5f (%+.2f %%)\n", winds[w], fft, fd,
           lib_res, sub, lib_sub, fft + sub, cm, 100 * (fft + sub - cm) / cm);
    assert_true(fabs(fft + sub - cm) < CM_TOL * cm);
    assert_true(fabs(fd + sub - cm) < CM_TOL * cm);
    assert_true(fabs(lib_sub - sub) < SUB_TOL * sub);
    /* each mode's power is exponential (its own variance): the realization's relative spread
     * is about sqrt(sum w^2) / sum w over the modes' slope weights w (times sqrt 2 for the
     * pairs K, -K sharing one mode's pair of Gaussians at most) */
    double spread = sqrt(2 * w2) / want_k;
    printf("          realized resolved slope %.2f %% from expected, spread %.2f %%\n",
           100 * (fft / lib_res - 1), 100 * spread);
    assert_true(fabs(fft - lib_res) < RES_SIGMAS * spread * lib_res);
    wl_ocean_destroy(o);
  }
  free(h), free(sl);
}

#define SEA(extra)                                                                          \
  "{\"camera\":{\"position\":[0,5,0],\"look_at\":[10,0,0],\"up\":[0,1,0],\"fov_deg\":40},"  \
  "\"film\":{\"width\":8,\"height\":8,\"spp\":1},\"materials\":[{\"name\":\"w\",\"type\":"   \
  "\"dielectric\"}],\"shapes\":[{\"type\":\"ocean\",\"material\":\"w\",\"resolution\":16,"  \
  "\"size\":20,\"wind_speed\":7" extra "}],\"background\":1}"

static void test_slope_scene_default(void **state) {
  /* calibrated unless a or rms_height is given; cox_munk with either is refused */
  (void)state;
  wl_scene s;
  char err[512];
  assert_int_equal(wl_scene_load_string(SEA(""), "sea.json", ".", NULL, 0, &s, err, sizeof err), 0);
  assert_int_equal(s.oceans[0].desc.calibration, WL_OCEAN_CAL_COX_MUNK);
  wl_scene_free(&s);
  assert_int_equal(wl_scene_load_string(SEA(",\"rms_height\":0.2"), "sea.json", ".", NULL, 0, &s,
                                        err, sizeof err), 0);
  assert_int_equal(s.oceans[0].desc.calibration, WL_OCEAN_CAL_NONE);
  wl_scene_free(&s);
  int rc = wl_scene_load_string(SEA(",\"rms_height\":0.2,\"calibration\":\"cox_munk\""), "sea.json",
                                ".", NULL, 0, &s, err, sizeof err);
  assert_int_equal(rc, WL_ERR_SCENE);
  assert_non_null(strstr(err, "shapes[0].calibration: cox_munk sets the amplitude"));
  rc = wl_scene_load_string(SEA(",\"calibration\":\"fft\""), "sea.json", ".", NULL, 0, &s, err, sizeof err);
  assert_int_equal(rc, WL_ERR_SCENE);
  assert_non_null(strstr(err, "shapes[0].calibration: expected one of \"none\", \"cox_munk\""));
}

static void test_slope_subgrid_roughness(void **state) {
  /* subgrid_roughness: the sea's own copy of its dielectric becomes Beckmann Cook-Torrance
   * with alpha^2 = the sub-grid mean-square slope times the sea's scale (float); the quad
   * sharing the material keeps the smooth one; refused without a damping length */
  (void)state;
  wl_scene s;
  char err[512];
  const char *json = SEA(",\"subgrid_roughness\":true},{\"type\":\"quad\",\"material\":"
                         "\"w\",\"corners\":[[0,-1,0],[1,-1,0],[1,-1,1],[0,-1,1]]");
  assert_int_equal(wl_scene_load_string(json, "sea.json", ".", NULL, 0, &s, err, sizeof err), 0);
  const wl_scene_ocean *so = &s.oceans[0];
  const wl_material *sea = &s.materials[s.tris[so->first_tri].mat];
  const wl_material *quad = &s.materials[s.tris[s.num_tris - 1].mat];
  double want = wl_ocean_mss_subgrid(&so->desc) * wl_ocean_desc_scale(&so->desc);
  printf("  sea alpha %.5f (sub-grid mean-square slope %.5f)\n", sea->roughness, want);
  assert_int_equal(sea->type, WL_MAT_COOK_TORRANCE);
  assert_int_equal(sea->distribution, WL_MF_BECKMANN);
  assert_true(fabs((double)sea->roughness * sea->roughness - want) < 1e-6 * want);
  assert_int_equal(quad->type, WL_MAT_DIELECTRIC);
  wl_scene_free(&s);
  int rc = wl_scene_load_string(SEA(",\"rms_height\":0.1,\"subgrid_roughness\":true"), "sea.json",
                                ".", NULL, 0, &s, err, sizeof err);
  assert_int_equal(rc, WL_ERR_SCENE);
  assert_non_null(strstr(err, "shapes[0].subgrid_roughness: needs a damping length"));
}

int main(void) {
  const struct CMUnitTest t[] = {cmocka_unit_test(test_slope_cox_munk),
                                 cmocka_unit_test(test_slope_scene_default),
                                 cmocka_unit_test(test_slope_subgrid_roughness)};
  return cmocka_run_group_tests_name("ocean_slope", t, wl_test_cl_setup, wl_test_cl_teardown);
}
