/* foam.c: see foam.h. */
#include "foam.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "maths.h"

#define FOAM_DIM (3 * WL_FOAM_AGES)

double wl_foam_monahan(double u) { return fmin(1.0, 3.84e-6 * pow(u, 3.41)); }

int wl_foam_ages(double fade_s, double ages[WL_FOAM_AGES]) {
  ages[0] = 0;
  if (!(fade_s > 0)) return 1;
  for (int k = 1; k < WL_FOAM_AGES; ++k) ages[k] = fade_s * log(2.0) * k / (WL_FOAM_AGES - 1);
  return WL_FOAM_AGES;
}

/* Deep or finite-depth dispersion, as host/ocean.c's. */
static double foam_omega(double k, double depth) {
  if (depth > 0 && k * depth < 20) return sqrt(WL_OCEAN_G * k * tanh(k * depth));
  return sqrt(WL_OCEAN_G * k);
}

void wl_foam_covariance(const wl_ocean_desc *in, double scale, double lag, double cov[9]) {
  wl_ocean_desc d;
  wl_ocean_resolve(in, &d);
  int half = d.resolution / 2;
  double dk = 2 * WL_PI / d.size_m, l2 = d.choppiness * d.choppiness * scale;
  memset(cov, 0, 9 * sizeof *cov);
  for (int m = -half + 1; m < half; ++m)
    for (int n = -half + 1; n < half; ++n) {
      double kx = dk * n, kz = dk * m, k = hypot(kx, kz);
      if (!(k > 0)) continue;
      double p = (wl_ocean_mode_variance(&d, n, m) + wl_ocean_mode_variance(&d, -n, -m)) * l2 *
                 cos(foam_omega(k, d.depth_m) * lag);
      double c[3] = {kx * kx / k, kz * kz / k, kx * kz / k};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) cov[3 * a + b] += c[a] * c[b] * p;
    }
}

static uint64_t foam_mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/* The i-th standard normal of the fixed stream (splitmix64, Box-Muller, one of the pair). */
static double foam_normal(uint64_t i) {
  uint64_t z = foam_mix(i * 0x9e3779b97f4a7c15ull + 0x2545f4914f6cdd1dull);
  double u1 = ((double)(z >> 32) + 0.5) / 4294967296.0, u2 = (double)(z & 0xffffffffu) / 4294967296.0;
  return sqrt(-2 * log(u1)) * cos(2 * WL_PI * u2);
}

static int foam_cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* In-place lower Cholesky factor of the n x n matrix m (a ridge of 1e-12 of the trace keeps
 * it definite: ages close together make it nearly singular). */
static void foam_cholesky(double *m, int n) {
  double tr = 0;
  for (int i = 0; i < n; ++i) tr += m[i * n + i];
  for (int i = 0; i < n; ++i) m[i * n + i] += 1e-12 * tr;
  for (int j = 0; j < n; ++j) {
    double s = m[j * n + j];
    for (int k = 0; k < j; ++k) s -= m[j * n + k] * m[j * n + k];
    m[j * n + j] = sqrt(fmax(s, 1e-300));
    for (int i = j + 1; i < n; ++i) {
      double t = m[i * n + j];
      for (int k = 0; k < j; ++k) t -= m[i * n + k] * m[j * n + k];
      m[i * n + j] = t / m[j * n + j];
    }
    for (int i = 0; i < j; ++i) m[i * n + j] = 0;
  }
}

int wl_foam_threshold(const wl_ocean_desc *d, double scale, double fraction, const double *ages,
                      int nages, double *jt) {
  int n = 3 * nages;
  double m[FOAM_DIM * FOAM_DIM], c[9];
  if (nages < 1 || nages > WL_FOAM_AGES) return -1;
  wl_foam_covariance(d, scale, 0, c);
  if (!(fraction > 0) || !(c[0] + c[4] > 0)) {
    *jt = -INFINITY;
    return 0;
  }
  for (int p = 0; p < nages; ++p)
    for (int q = 0; q < nages; ++q) {
      wl_foam_covariance(d, scale, ages[q] - ages[p], c);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) m[(3 * p + a) * n + 3 * q + b] = c[3 * a + b];
    }
  foam_cholesky(m, n);
  double *j = malloc(WL_FOAM_SAMPLES * sizeof *j);
  if (!j) return -1;
  for (uint64_t i = 0; i < WL_FOAM_SAMPLES; ++i) {
    double g[FOAM_DIM], x[FOAM_DIM], lo = INFINITY;
    for (int r = 0; r < n; ++r) g[r] = foam_normal(i * FOAM_DIM + (uint64_t)r);
    for (int r = 0; r < n; ++r) {
      x[r] = 0;
      for (int k = 0; k <= r; ++k) x[r] += m[r * n + k] * g[k];
    }
    for (int p = 0; p < nages; ++p)
      lo = fmin(lo, (1 + x[3 * p]) * (1 + x[3 * p + 1]) - x[3 * p + 2] * x[3 * p + 2]);
    j[i] = lo;
  }
  qsort(j, WL_FOAM_SAMPLES, sizeof *j, foam_cmp);
  *jt = j[(size_t)floor(fmin(fraction, 1.0) * (WL_FOAM_SAMPLES - 1))];
  free(j);
  return 0;
}
