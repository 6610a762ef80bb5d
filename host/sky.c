/* sky.c: see sky.h. */
#include "sky.h"

#include <math.h>
#include <string.h>

#define SKY_PI 3.14159265358979323846

/* Perez coefficients A..E = a T + b (Preetham 1999, appendix A.2): Y, x, y. */
static const double perez_ab[3][5][2] = {
    {{0.1787, -1.4630}, {-0.3554, 0.4275}, {-0.0227, 5.3251}, {0.1206, -2.5771},
     {-0.0670, 0.3703}},
    {{-0.0193, -0.2592}, {-0.0665, 0.0008}, {-0.0004, 0.2125}, {-0.0641, -0.8989},
     {-0.0033, 0.0452}},
    {{-0.0167, -0.2608}, {-0.0950, 0.0092}, {-0.0079, 0.2102}, {-0.0441, -1.6537},
     {-0.0109, 0.0529}}};

/* Zenith chromaticity: rows T^2, T, 1; columns theta^3, theta^2, theta, 1 (appendix A.2). */
static const double zenith_x[3][4] = {{0.00166, -0.00375, 0.00209, 0},
                                      {-0.02903, 0.06377, -0.03202, 0.00394},
                                      {0.11693, -0.21196, 0.06052, 0.25886}};
static const double zenith_y[3][4] = {{0.00275, -0.00610, 0.00317, 0},
                                      {-0.04214, 0.08970, -0.04153, 0.00516},
                                      {0.15346, -0.26756, 0.06670, 0.26688}};

/* Ozone absorption k_o (cm^-1), 440..790 nm every 10 nm (Preetham 1999, table 2). */
static const double ozone_k[36] = {0.0,   0.003, 0.006, 0.009, 0.014, 0.021, 0.030, 0.040, 0.048,
                                   0.063, 0.075, 0.085, 0.103, 0.120, 0.120, 0.115, 0.125, 0.120,
                                   0.105, 0.090, 0.079, 0.067, 0.057, 0.048, 0.036, 0.028, 0.023,
                                   0.018, 0.014, 0.011, 0.010, 0.009, 0.007, 0.004, 0.0,   0.0};

double wl_sky_zenith_luminance(double t, double theta_s) {
  double chi = (4.0 / 9.0 - t / 120.0) * (SKY_PI - 2.0 * theta_s);
  return (4.0453 * t - 4.9710) * tan(chi) - 0.2155 * t + 2.4192;
}

static double zenith_poly(const double c[3][4], double t, double th) {
  double v[3];
  for (int r = 0; r < 3; ++r) v[r] = ((c[r][0] * th + c[r][1]) * th + c[r][2]) * th + c[r][3];
  return (v[0] * t + v[1]) * t + v[2];
}

void wl_sky_zenith_chroma(double t, double theta_s, double *x, double *y) {
  *x = zenith_poly(zenith_x, t, theta_s);
  *y = zenith_poly(zenith_y, t, theta_s);
}

double wl_sky_perez(const double c[5], double theta, double gamma) {
  double ct = cos(theta), cg = cos(gamma);
  double a = ct > 0 ? 1.0 + c[0] * exp(c[1] / ct) : 1.0; /* e^{B/cos} -> 0 at the horizon */
  return a * (1.0 + c[2] * exp(c[3] * gamma) + c[4] * cg * cg);
}

/* smoothstep from 0 at e = -WL_SKY_DARK_DEG to 1 at e = 0 (e the sun's elevation, deg). */
static double sky_fade(double elev_deg) {
  double s = 1.0 + elev_deg / WL_SKY_DARK_DEG;
  if (s >= 1.0) return 1.0;
  if (s <= 0.0) return 0.0;
  return s * s * (3.0 - 2.0 * s);
}

int wl_sky_setup(double t, const double sun_dir[3], wl_sky_model *m) {
  double len = sqrt(sun_dir[0] * sun_dir[0] + sun_dir[1] * sun_dir[1] + sun_dir[2] * sun_dir[2]);
  if (!(t >= WL_SKY_T_MIN && t <= WL_SKY_T_MAX) || !(len > 0) || !isfinite(len)) return -1;
  memset(m, 0, sizeof *m);
  m->turbidity = t;
  for (int a = 0; a < 3; ++a) m->sun[a] = sun_dir[a] / len;
  double cy = fmax(-1.0, fmin(1.0, m->sun[1]));
  m->theta_s = fmin(acos(cy), 0.5 * SKY_PI);
  m->fade = sky_fade(asin(cy) * 180.0 / SKY_PI);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 5; ++k) m->perez[c][k] = perez_ab[c][k][0] * t + perez_ab[c][k][1];
  m->zenith[0] = wl_sky_zenith_luminance(t, m->theta_s);
  wl_sky_zenith_chroma(t, m->theta_s, &m->zenith[1], &m->zenith[2]);
  for (int c = 0; c < 3; ++c) m->norm[c] = m->zenith[c] / wl_sky_perez(m->perez[c], 0.0, m->theta_s);
  return 0;
}

void wl_sky_xyY(const wl_sky_model *m, const double d[3], double xyY[3]) {
  xyY[0] = xyY[1] = xyY[2] = 0;
  if (!(d[1] > 0)) return;
  double theta = acos(fmin(1.0, d[1]));
  double cg = d[0] * m->sun[0] + d[1] * m->sun[1] + d[2] * m->sun[2];
  double gamma = acos(fmax(-1.0, fmin(1.0, cg)));
  xyY[0] = m->norm[1] * wl_sky_perez(m->perez[1], theta, gamma);
  xyY[1] = m->norm[2] * wl_sky_perez(m->perez[2], theta, gamma);
  xyY[2] = m->fade * m->norm[0] * wl_sky_perez(m->perez[0], theta, gamma);
}

void wl_sky_xyz_to_rgb(const double xyz[3], double rgb[3]) {
  static const double mtx[3][3] = {{3.2404542, -1.5371385, -0.4985314},
                                   {-0.9692660, 1.8760108, 0.0415560},
                                   {0.0556434, -0.2040259, 1.0572252}};
  for (int r = 0; r < 3; ++r)
    rgb[r] = mtx[r][0] * xyz[0] + mtx[r][1] * xyz[1] + mtx[r][2] * xyz[2];
}

void wl_sky_rgb(const wl_sky_model *m, const double dir[3], double scale, double rgb[3]) {
  double c[3], xyz[3];
  wl_sky_xyY(m, dir, c);
  if (!(c[2] > 0) || !(c[1] > 0)) {
    rgb[0] = rgb[1] = rgb[2] = 0;
    return;
  }
  double yw = c[2] * WL_SKY_KCD_TO_W;
  xyz[0] = c[0] / c[1] * yw, xyz[1] = yw, xyz[2] = (1.0 - c[0] - c[1]) / c[1] * yw;
  wl_sky_xyz_to_rgb(xyz, rgb);
  for (int a = 0; a < 3; ++a) rgb[a] = fmax(rgb[a], 0.0) * scale;
}

/* ---- the sun */

/* One lobe of the Wyman-Sloan-Shirley fit: a Gaussian with widths s1 below mu, s2 above. */
static double cmf_lobe(double l, double mu, double s1, double s2) {
  double t = (l - mu) / (l < mu ? s1 : s2);
  return exp(-0.5 * t * t);
}

/* CIE 1931 2-degree colour matching functions at lambda_nm (Wyman et al. 2013, multi-lobe). */
static void cmf_xyz(double l, double c[3]) {
  c[0] = 1.056 * cmf_lobe(l, 599.8, 37.9, 31.0) + 0.362 * cmf_lobe(l, 442.0, 16.0, 26.7) -
         0.065 * cmf_lobe(l, 501.1, 20.4, 26.2);
  c[1] = 0.821 * cmf_lobe(l, 568.8, 46.9, 40.5) + 0.286 * cmf_lobe(l, 530.9, 16.3, 31.1);
  c[2] = 1.217 * cmf_lobe(l, 437.0, 11.8, 36.0) + 0.681 * cmf_lobe(l, 459.0, 26.0, 13.8);
}

/* Black-body spectral radiance at 5778 K, W m^-2 sr^-1 nm^-1. */
static double sun_planck(double lambda_nm) {
  const double h = 6.62607015e-34, c = 299792458.0, k = 1.380649e-23, t = 5778.0;
  double l = lambda_nm * 1e-9;
  return 2.0 * h * c * c / (l * l * l * l * l) / expm1(h * c / (l * k * t)) * 1e-9;
}

static double ozone_at(double lambda_nm) {
  double i = (lambda_nm - 440.0) / 10.0;
  if (i <= 0 || i >= 35) return 0.0;
  int k = (int)i;
  double f = i - k;
  return ozone_k[k] * (1 - f) + ozone_k[k + 1] * f;
}

double wl_sky_sun_transmittance(double t, double theta_s, double lambda_nm) {
  double zdeg = theta_s * 180.0 / SKY_PI;
  double m = 1.0 / (cos(theta_s) + 0.15 * pow(93.885 - zdeg, -1.253));
  double l = lambda_nm * 1e-3, beta = 0.04608 * t - 0.04586;
  double tau = 0.008735 * pow(l, -4.08) + beta * pow(l, -1.3) + 0.35 * ozone_at(lambda_nm);
  return exp(-tau * m);
}

void wl_sky_sun_spectrum_rgb(double t, double theta_s, int atmosphere, double rgb[3]) {
  double xyz[3] = {0, 0, 0}, c[3];
  for (double l = 360.5; l < 830.0; l += 1.0) { /* midpoint rule, 1 nm */
    double v = sun_planck(l) * (atmosphere ? wl_sky_sun_transmittance(t, theta_s, l) : 1.0);
    cmf_xyz(l, c);
    for (int a = 0; a < 3; ++a) xyz[a] += v * c[a];
  }
  wl_sky_xyz_to_rgb(xyz, rgb);
  for (int a = 0; a < 3; ++a) rgb[a] = fmax(rgb[a], 0.0);
}

void wl_sky_sun_rgb(const wl_sky_model *m, double rgb[3]) {
  wl_sky_sun_spectrum_rgb(m->turbidity, m->theta_s, 1, rgb);
  for (int a = 0; a < 3; ++a) rgb[a] *= m->fade;
}

void wl_sky_pack(const wl_sky_model *m, double scale, float blk[WL_SKY_BLOCK]) {
  memset(blk, 0, WL_SKY_BLOCK * sizeof *blk);
  for (int a = 0; a < 3; ++a) blk[a] = (float)m->sun[a];
  blk[3] = (float)(scale * m->fade * WL_SKY_KCD_TO_W);
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 5; ++k) blk[4 + 6 * c + k] = (float)m->perez[c][k];
    blk[4 + 6 * c + 5] = (float)m->norm[c];
  }
}
