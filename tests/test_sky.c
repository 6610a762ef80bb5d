/* test_sky.c: the Preetham sky (host/sky.c, kernels/shared/sky.h) against the paper's
 * closed forms, written again here in double from Preetham, Shirley & Smits 1999, appendix
 * A.2 (the Perez coefficients' table, the zenith luminance and chromaticity formulas):
 *  - zenith luminance and chromaticity over T in [1.7, 10] x theta_s in [0, 90] deg, and the
 *    luminance and chromaticity distribution c_z F(theta, gamma) / F(0, theta_s) over a grid
 *    of view directions, suns and turbidities: relative 1e-12 (both sides double, some 30
 *    operations with exp/tan/acos: a few ulps);
 *  - the device's sky_radiance (float) against the same closed forms taken to linear sRGB
 *    here: each channel within 2e-4 of the pixel's largest channel plus 1e-6 absolute (float
 *    exp of arguments up to ~20 and acos near 1: ~1e-5 relative each; 2e-4 leaves a
 *    factor 10, and a wrong coefficient moves it by percents);
 *  - sun below the horizon, grazing sun, grazing views, extreme turbidities: no NaN or Inf,
 *    nothing negative; the sky and sun fade continuously to black at -6 deg (the zenith
 *    luminance does not increase as the sun sinks, and jumps by < 1e-6 relative at 0 deg);
 *  - the sun's disk: its illuminance outside the atmosphere (5778 K black body) against the
 *    solar illuminance constant, 128 klx (Darula, Kittler & Gueymard 2005 give 128 klx from
 *    the measured spectrum) within 3 %; at the ground for a high sun and clear air (T = 2,
 *    sun at 10 deg from the zenith) between 90 and 115 klx (measured clear-sky direct normal
 *    illuminance, e.g. the 98-110 klx of Darula et al.'s Bratislava data); redder towards
 *    the horizon; Kasten's air mass at 0 and 60 deg.
 *    No published table of the model's own values was found: the closed forms are the
 *    reference. */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sky.h"
#include "wl_error.h"

#define PI 3.14159265358979323846
#define REL_DOUBLE 1e-12
#define REL_DEVICE 2e-4
#define ABS_DEVICE 1e-6

/* ---- the paper's closed forms, here again ---- */

/* Appendix A.2, the distribution coefficients: rows Y, x, y; A..E as (T coefficient, constant). */
static const double ref_abcde[3][5][2] = {
    {{0.1787, -1.4630}, {-0.3554, 0.4275}, {-0.0227, 5.3251}, {0.1206, -2.5771}, {-0.0670, 0.3703}},
    {{-0.0193, -0.2592}, {-0.0665, 0.0008}, {-0.0004, 0.2125}, {-0.0641, -0.8989}, {-0.0033, 0.0452}},
    {{-0.0167, -0.2608}, {-0.0950, 0.0092}, {-0.0079, 0.2102}, {-0.0441, -1.6537}, {-0.0109, 0.0529}}};

static double ref_F(int ch, double t, double theta, double gamma) {
  double k[5];
  for (int i = 0; i < 5; ++i) k[i] = ref_abcde[ch][i][0] * t + ref_abcde[ch][i][1];
  double first = cos(theta) > 0 ? 1 + k[0] * exp(k[1] / cos(theta)) : 1.0;
  return first * (1 + k[2] * exp(k[3] * gamma) + k[4] * cos(gamma) * cos(gamma));
}

static double ref_Yz(double t, double ts) {
  double chi = (4.0 / 9 - t / 120) * (PI - 2 * ts);
  return (4.0453 * t - 4.9710) * tan(chi) - 0.2155 * t + 2.4192;
}

/* x_z and y_z: [T^2 T 1] M [ts^3 ts^2 ts 1]^T */
static double ref_chroma(int which, double t, double ts) {
  static const double mx[3][4] = {{0.00166, -0.00375, 0.00209, 0},
                                  {-0.02903, 0.06377, -0.03202, 0.00394},
                                  {0.11693, -0.21196, 0.06052, 0.25886}};
  static const double my[3][4] = {{0.00275, -0.00610, 0.00317, 0},
                                  {-0.04214, 0.08970, -0.04153, 0.00516},
                                  {0.15346, -0.26756, 0.06670, 0.26688}};
  const double(*m)[4] = which ? my : mx;
  double tv[3] = {t * t, t, 1}, sv[4] = {ts * ts * ts, ts * ts, ts, 1}, r = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) r += tv[i] * m[i][j] * sv[j];
  return r;
}

/* xyY of the sky towards (theta, gamma) for a sun at zenith angle ts above the horizon */
static void ref_xyY(double t, double ts, double theta, double gamma, double out[3]) {
  out[0] = ref_chroma(0, t, ts) * ref_F(1, t, theta, gamma) / ref_F(1, t, 0, ts);
  out[1] = ref_chroma(1, t, ts) * ref_F(2, t, theta, gamma) / ref_F(2, t, 0, ts);
  out[2] = ref_Yz(t, ts) * ref_F(0, t, theta, gamma) / ref_F(0, t, 0, ts);
}

static double rel_err(double a, double b) { return fabs(a - b) / fmax(fabs(b), 1e-300); }

static void sun_dir(double elev_deg, double az_deg, double d[3]) {
  double e = elev_deg * PI / 180, a = az_deg * PI / 180;
  d[0] = cos(e) * cos(a), d[1] = sin(e), d[2] = cos(e) * sin(a);
}

static const double turbidities[] = {1.7, 2, 3, 4.5, 6, 8, 10};
#define NT (sizeof turbidities / sizeof turbidities[0])

static void test_sky_zenith_matches_paper(void **state) {
  /* Y_z, x_z, y_z over 7 turbidities x 19 sun angles within 1e-12 relative; the model's
   * value straight up is Y_z itself */
  (void)state;
  double worst = 0;
  for (size_t i = 0; i < NT; ++i)
    for (int k = 0; k <= 18; ++k) {
      double t = turbidities[i], ts = k * 5.0 * PI / 180, x, y;
      worst = fmax(worst, rel_err(wl_sky_zenith_luminance(t, ts), ref_Yz(t, ts)));
      wl_sky_zenith_chroma(t, ts, &x, &y);
      worst = fmax(worst, fmax(rel_err(x, ref_chroma(0, t, ts)), rel_err(y, ref_chroma(1, t, ts))));
      double d[3], up[3] = {0, 1, 0}, c[3];
      sun_dir(90 - k * 5.0, 30, d);
      wl_sky_model m;
      assert_int_equal(wl_sky_setup(t, d, &m), 0);
      wl_sky_xyY(&m, up, c);
      worst = fmax(worst, rel_err(c[2], ref_Yz(t, ts)));
      worst = fmax(worst, fmax(rel_err(c[0], ref_chroma(0, t, ts)), rel_err(c[1], ref_chroma(1, t, ts))));
    }
  printf("  zenith: worst relative difference %.3g\n", worst);
  assert_true(worst < REL_DOUBLE);
}

/* Angle between unit vectors */
static double angle(const double a[3], const double b[3]) {
  double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return acos(fmax(-1.0, fmin(1.0, c)));
}

static void test_sky_distribution_matches_paper(void **state) {
  /* xyY over 7 turbidities x 6 suns x 12 x 24 view directions within 1e-12 relative */
  (void)state;
  static const double elevs[] = {90, 60, 30, 10, 2, 0.01};
  double worst = 0;
  int n = 0;
  for (size_t i = 0; i < NT; ++i)
    for (size_t e = 0; e < sizeof elevs / sizeof elevs[0]; ++e) {
      double s[3];
      sun_dir(elevs[e], 40, s);
      wl_sky_model m;
      assert_int_equal(wl_sky_setup(turbidities[i], s, &m), 0);
      double ts = angle(s, (double[3]){0, 1, 0});
      for (int a = 0; a < 12; ++a)
        for (int b = 0; b < 24; ++b) {
          double th = (a + 0.5) / 12 * 0.5 * PI, ph = b * 2 * PI / 24;
          double d[3] = {sin(th) * cos(ph), cos(th), sin(th) * sin(ph)}, got[3], want[3];
          wl_sky_xyY(&m, d, got);
          ref_xyY(turbidities[i], ts, th, angle(d, s), want);
          for (int c = 0; c < 3; ++c) worst = fmax(worst, rel_err(got[c], want[c]));
          ++n;
        }
    }
  printf("  distribution: %d directions, worst relative difference %.3g\n", n, worst);
  assert_true(worst < REL_DOUBLE);
}

/* The closed forms taken to linear sRGB in W m^-2 sr^-1 (host/sky.h's unit), here again. */
static void ref_rgb(double t, const double sun[3], const double d[3], double rgb[3]) {
  rgb[0] = rgb[1] = rgb[2] = 0;
  if (!(d[1] > 0)) return;
  double c[3], ts = angle(sun, (double[3]){0, 1, 0});
  ref_xyY(t, ts, acos(d[1]), angle(d, sun), c);
  double yy = c[2] * 1000.0 / 683.0;
  double X = c[0] / c[1] * yy, Z = (1 - c[0] - c[1]) / c[1] * yy;
  rgb[0] = 3.2404542 * X - 1.5371385 * yy - 0.4985314 * Z;
  rgb[1] = -0.9692660 * X + 1.8760108 * yy + 0.0415560 * Z;
  rgb[2] = 0.0556434 * X - 0.2040259 * yy + 1.0572252 * Z;
  for (int a = 0; a < 3; ++a) rgb[a] = fmax(rgb[a], 0.0);
}

/* Runs sky_radiance on the device for n directions with the model m (scale 1). */
static void device_sky(wl_cl *cl, const wl_sky_model *m, const cl_float4 *dirs, cl_uint n,
                       cl_float4 *out) {
  float blk[WL_SKY_BLOCK];
  wl_sky_pack(m, 1.0, blk);
  cl_kernel k = wl_test_kernel(cl, "tests/sky_test.cl", "t_sky_radiance");
  cl_mem bb = wl_test_buffer(cl, sizeof blk, blk);
  cl_mem bd = wl_test_buffer(cl, n * sizeof *dirs, dirs);
  cl_mem bo = wl_test_buffer(cl, n * sizeof *out, NULL);
  assert_int_equal(wl_cl_args(k, 4, WL_ARG(bb), WL_ARG(bd), WL_ARG(n), WL_ARG(bo)), CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bo, n * sizeof *out, out);
  wl_cl_release(cl, &bb, 0), wl_cl_release(cl, &bd, 0), wl_cl_release(cl, &bo, 0);
  clReleaseKernel(k);
}

static void test_sky_device_matches_paper(void **state) {
  /* the kernel's float sky against the closed forms in sRGB: 4 turbidities x 4 suns x 400
   * directions within 2e-4 of the largest channel */
  wl_cl *cl = wl_test_cl(state);
  static const double ts4[] = {2, 3, 6, 10}, el4[] = {75, 35, 8, 0.5};
  enum { ND = 400 };
  cl_float4 dirs[ND], out[ND];
  double dd[ND][3], worst = 0;
  uint64_t seed = 7;
  for (int i = 0; i < ND; ++i) { /* uniform on the upper hemisphere, a few near the horizon */
    double u = wl_test_rand(&seed), v = wl_test_rand(&seed), ct = i < 20 ? 1e-4 * u : u;
    double st = sqrt(1 - ct * ct), ph = 2 * PI * v;
    dd[i][0] = st * cos(ph), dd[i][1] = ct, dd[i][2] = st * sin(ph);
    for (int a = 0; a < 3; ++a) dirs[i].s[a] = (float)dd[i][a];
    dirs[i].s[3] = 0;
    for (int a = 0; a < 3; ++a) dd[i][a] = dirs[i].s[a]; /* the float direction is the input */
  }
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) {
      double s[3];
      sun_dir(el4[b], -70, s);
      wl_sky_model m;
      assert_int_equal(wl_sky_setup(ts4[a], s, &m), 0);
      for (int c = 0; c < 3; ++c) s[c] = (float)m.sun[c]; /* as packed */
      device_sky(cl, &m, dirs, ND, out);
      for (int i = 0; i < ND; ++i) {
        double want[3], len = sqrt(dd[i][0] * dd[i][0] + dd[i][1] * dd[i][1] + dd[i][2] * dd[i][2]);
        double d[3] = {dd[i][0] / len, dd[i][1] / len, dd[i][2] / len};
        ref_rgb(ts4[a], s, d, want);
        double big = fmax(want[0], fmax(want[1], want[2]));
        for (int c = 0; c < 3; ++c) {
          double e = fabs(out[i].s[c] - want[c]) / (big + ABS_DEVICE / REL_DEVICE);
          worst = fmax(worst, e);
        }
      }
    }
  printf("  device: worst difference %.3g of the largest channel\n", worst);
  assert_true(worst < REL_DEVICE);
}

static int finite_nonneg3(const double v[3]) {
  for (int a = 0; a < 3; ++a)
    if (!isfinite(v[a]) || v[a] < 0) return 0;
  return 1;
}

static void test_sky_dark_below_horizon(void **state) {
  /* no NaN/Inf/negative anywhere (host and device), black at -6 deg and below, zenith
   * luminance non-increasing as the sun sinks from +1 to -7 deg, continuous at 0 */
  wl_cl *cl = wl_test_cl(state);
  static const double el[] = {90, 45, 10, 1, 0.1, 1e-9, 0, -1e-9, -0.1, -1, -3, -5.9, -6, -10, -45, -90};
  static const double tx[] = {WL_SKY_T_MIN, 3, WL_SKY_T_MAX};
  enum { NDIR = 10 };
  for (size_t a = 0; a < 3; ++a)
    for (size_t b = 0; b < sizeof el / sizeof el[0]; ++b) {
      double s[3];
      sun_dir(el[b], 15, s);
      wl_sky_model m;
      assert_int_equal(wl_sky_setup(tx[a], s, &m), 0);
      double dirs[NDIR][3] = {{0, 1, 0},  {1, 0, 0},     {0, 1e-7, 1}, {0, -1e-7, 1}, {0, -1, 0},
                              {s[0], s[1], s[2]}, {-s[0], -s[1], -s[2]}, {0.6, 0.8, 0},
                              {s[0], fabs(s[1]) + 1e-6, s[2]}, {0, 1e-30, -1}};
      cl_float4 df[NDIR], out[NDIR];
      for (int i = 0; i < NDIR; ++i) {
        double l = sqrt(dirs[i][0] * dirs[i][0] + dirs[i][1] * dirs[i][1] + dirs[i][2] * dirs[i][2]);
        for (int c = 0; c < 3; ++c) dirs[i][c] /= l, df[i].s[c] = (float)dirs[i][c];
        df[i].s[3] = 0;
      }
      device_sky(cl, &m, df, NDIR, out);
      double sun[3];
      wl_sky_sun_rgb(&m, sun);
      assert_true(finite_nonneg3(sun));
      for (int i = 0; i < NDIR; ++i) {
        double rgb[3], dv[3] = {out[i].s[0], out[i].s[1], out[i].s[2]};
        wl_sky_rgb(&m, dirs[i], 1.0, rgb);
        if (!finite_nonneg3(rgb) || !finite_nonneg3(dv))
          fail_msg("T %g sun %g deg dir %d: host %g %g %g device %g %g %g", tx[a], el[b], i,
                   rgb[0], rgb[1], rgb[2], dv[0], dv[1], dv[2]);
        if (el[b] <= -WL_SKY_DARK_DEG) assert_true(rgb[0] + rgb[1] + rgb[2] + dv[0] + dv[1] + dv[2] == 0);
      }
      if (el[b] <= -WL_SKY_DARK_DEG) assert_true(sun[0] + sun[1] + sun[2] == 0);
    }
  for (size_t a = 0; a < 3; ++a) {
    double prev = INFINITY, up[3] = {0, 1, 0};
    for (double e = 1.0; e >= -7.0; e -= 0.01) {
      double s[3], c[3];
      sun_dir(e, 0, s);
      wl_sky_model m;
      assert_int_equal(wl_sky_setup(tx[a], s, &m), 0);
      wl_sky_xyY(&m, up, c);
      assert_true(c[2] <= prev * (1 + 1e-12));
      prev = c[2];
    }
    double lo[3], hi[3], c_lo[3], c_hi[3];
    sun_dir(-1e-7, 0, lo), sun_dir(1e-7, 0, hi);
    wl_sky_model ml, mh;
    assert_int_equal(wl_sky_setup(tx[a], lo, &ml), 0);
    assert_int_equal(wl_sky_setup(tx[a], hi, &mh), 0);
    wl_sky_xyY(&ml, up, c_lo), wl_sky_xyY(&mh, up, c_hi);
    assert_true(rel_err(c_lo[2], c_hi[2]) < 1e-6);
  }
  wl_sky_model m;
  double s[3] = {0, 1, 0}, zero[3] = {0, 0, 0};
  assert_int_equal(wl_sky_setup(1.69, s, &m), -1);
  assert_int_equal(wl_sky_setup(10.01, s, &m), -1);
  assert_int_equal(wl_sky_setup(3, zero, &m), -1);
}

/* The sun's illuminance (lux) from its RGB radiance: Y is radiance / 683 over the real disk. */
static double sun_lux(const wl_sky_model *m) {
  double rgb[3];
  wl_sky_sun_rgb(m, rgb);
  /* Y of linear sRGB (the XYZ matrix's middle row) */
  double y = 0.2126729 * rgb[0] + 0.7151522 * rgb[1] + 0.0721750 * rgb[2];
  double half = sin(0.5 * WL_SKY_SUN_RADIUS_DEG * PI / 180);
  return y * 683.0 * 4 * PI * half * half;
}

static void test_sky_sun_illuminance(void **state) {
  /* extraterrestrial 128 klx within 3 %; 90-115 klx at the ground for T = 2, 10 deg from the
   * zenith; redder and dimmer towards the horizon; Kasten's air mass */
  (void)state;
  wl_sky_model m;
  double s[3];
  sun_dir(80, 0, s);
  assert_int_equal(wl_sky_setup(2, s, &m), 0);
  double ground = sun_lux(&m), rgb0[3];
  wl_sky_sun_spectrum_rgb(2, m.theta_s, 0, rgb0);
  double half = sin(0.5 * WL_SKY_SUN_RADIUS_DEG * PI / 180);
  double space = (0.2126729 * rgb0[0] + 0.7151522 * rgb0[1] + 0.0721750 * rgb0[2]) * 683.0 *
                 4 * PI * half * half;
  printf("  sun: %.1f klx at the ground (T 2, zenith 10 deg), ~%.1f klx outside\n",
         ground / 1000, space / 1000);
  assert_true(fabs(space / 128000 - 1) < 0.03);
  assert_true(ground > 90000 && ground < 115000);
  double prev_ratio = 0, prev_lux = INFINITY;
  for (double e = 80; e >= 1; e -= 7) {
    double rgb[3];
    sun_dir(e, 0, s);
    assert_int_equal(wl_sky_setup(3, s, &m), 0);
    wl_sky_sun_rgb(&m, rgb);
    double r = rgb[0] / fmax(rgb[2], 1e-300), lux = sun_lux(&m);
    assert_true(r > prev_ratio && lux < prev_lux);
    prev_ratio = r, prev_lux = lux;
  }
  /* air mass 1/(cos z + 0.15 (93.885 - z)^-1.253): ln T / ln T(zenith) */
  double t0 = log(wl_sky_sun_transmittance(3, 0, 550)), t60 = log(wl_sky_sun_transmittance(3, PI / 3, 550));
  assert_true(fabs(t60 / t0 - (1 / (0.5 + 0.15 * pow(33.885, -1.253))) / (1 / (1 + 0.15 * pow(93.885, -1.253)))) < 1e-9);
}

#define SKY_SCENE(bg)                                                                       \
  "{\"camera\":{\"position\":[0,1,0],\"look_at\":[1,1.8,0.3],\"up\":[0,1,0],\"fov_deg\":60}," \
  "\"film\":{\"width\":16,\"height\":12,\"spp\":64},\"integrator\":{\"type\":\"pt\"},"     \
  "\"background\":" bg ",\"materials\":[{\"name\":\"g\",\"type\":\"lambert\","             \
  "\"albedo\":0.5}],\"shapes\":[{\"type\":\"quad\",\"material\":\"g\",\"corners\":"       \
  "[[-1,0,-1],[-1,0,1],[1,0,1],[1,0,-1]]}]}"
#define SKY_BG "{\"sky\":\"preetham\",\"turbidity\":2.5,\"sun\":{\"elevation_deg\":35,\"azimuth_deg\":200}}"

static void test_sky_scene_and_render(void **state) {
  /* a sky scene: its sun light carries the model's irradiance over the real disk; the pixels,
   * which see only sky, equal the closed forms averaged over each pixel (6x6 sub-pixel
   * grid) within 3 % (64 jittered paths of a smooth sky: < 0.5 % noise), the image mean
   * within 0.5 %; bad sky input fails with one line naming the field */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  float *img = wl_test_render_json(cl, SKY_SCENE(SKY_BG), NULL, 0, &sc, &st);
  assert_true(sc.sky.on && sc.num_lights == 1 && sc.lights[0].type == WL_LIGHT_SUN);
  wl_sky_model m;
  assert_int_equal(wl_sky_setup(2.5, sc.sky.sun_dir, &m), 0);
  double sun[3], half = sin(0.5 * WL_SKY_SUN_RADIUS_DEG * PI / 180);
  wl_sky_sun_rgb(&m, sun);
  double om = sc.lights[0].n_area.s[3];
  for (int a = 0; a < 3; ++a)
    assert_true(rel_err(sc.lights[0].radiance.s[a] * om, sun[a] * 4 * PI * half * half) < 1e-5);
  /* the pinhole's rays in double (wl_frame_params' mapping) */
  double p[3] = {0, 1, 0}, w[3] = {1, 0.8, 0.3}, up[3] = {0, 1, 0}, u[3], v[3];
  double wl = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  for (int a = 0; a < 3; ++a) w[a] /= wl;
  u[0] = w[1] * up[2] - w[2] * up[1], u[1] = w[2] * up[0] - w[0] * up[2], u[2] = w[0] * up[1] - w[1] * up[0];
  double ul = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), th = tan(30 * PI / 180);
  for (int a = 0; a < 3; ++a) u[a] /= ul;
  v[0] = u[1] * w[2] - u[2] * w[1], v[1] = u[2] * w[0] - u[0] * w[2], v[2] = u[0] * w[1] - u[1] * w[0];
  (void)p;
  double worst = 0, mean_img = 0, mean_ref = 0;
  for (int py = 0; py < 12; ++py)
    for (int px = 0; px < 16; ++px) {
      double ref[3] = {0, 0, 0};
      for (int sy = 0; sy < 6; ++sy)
        for (int sx = 0; sx < 6; ++sx) {
          double fx = 2 * (px + (sx + 0.5) / 6) / 16 - 1, fy = 1 - 2 * (py + (sy + 0.5) / 6) / 12;
          double d[3], rgb[3];
          for (int a = 0; a < 3; ++a) d[a] = w[a] + fx * th * 16.0 / 12 * u[a] + fy * th * v[a];
          double dl = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
          for (int a = 0; a < 3; ++a) d[a] /= dl;
          ref_rgb(2.5, m.sun, d, rgb);
          for (int a = 0; a < 3; ++a) ref[a] += rgb[a] / 36;
        }
      for (int a = 0; a < 3; ++a) {
        double got = img[(py * 16 + px) * 3 + a];
        worst = fmax(worst, rel_err(got, ref[a]));
        mean_img += got, mean_ref += ref[a];
      }
    }
  printf("  render: worst pixel %.3g relative, image mean %.5g vs %.5g\n", worst, mean_img,
         mean_ref);
  assert_true(worst < 0.03 && rel_err(mean_img, mean_ref) < 0.005);
  free(img);
  wl_scene_free(&sc);
  static const struct {
    const char *set, *want;
  } bad[] = {{"background.turbidity=12", "background.turbidity: expected a number in [1.7,10]"},
             {"background.sky=hosek", "background.sky: expected one of \"preetham\""},
             {"background.sun={}", "background.sun.direction: missing"},
             {"background.sun.direction=[0,1,0]", "background.sun: give either direction or"},
             {"background.haze=1", "background.haze: unknown key"},
             {"background.sun=1", "background.sun: expected an object"}};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
    char err[512] = "";
    const char *sets[1] = {bad[i].set};
    int rc = wl_scene_load_string(SKY_SCENE(SKY_BG), "sky.json", ".", sets, 1, &sc, err, sizeof err);
    if (rc != WL_ERR_SCENE || !strstr(err, bad[i].want))
      fail_msg("%s: rc %d '%s', expected '%s'", bad[i].set, rc, err, bad[i].want);
  }
}

int main(void) {
  const struct CMUnitTest host[] = {cmocka_unit_test(test_sky_zenith_matches_paper),
                                    cmocka_unit_test(test_sky_distribution_matches_paper),
                                    cmocka_unit_test(test_sky_sun_illuminance)};
  const struct CMUnitTest dev[] = {cmocka_unit_test(test_sky_device_matches_paper),
                                   cmocka_unit_test(test_sky_dark_below_horizon),
                                   cmocka_unit_test(test_sky_scene_and_render)};
  int f = cmocka_run_group_tests_name("sky", host, NULL, NULL);
  return f + cmocka_run_group_tests_name("sky_cl", dev, wl_test_cl_setup, wl_test_cl_teardown);
}
