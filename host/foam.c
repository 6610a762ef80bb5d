/* foam.c: see foam.h. */
#include "foam.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "maths.h"

double wl_foam_monahan(double u) { return fmin(1.0, 3.84e-6 * pow(u, 3.41)); }

void wl_foam_covariance(const wl_ocean_desc *in, double scale, double cov[6]) {
  wl_ocean_desc d;
  wl_ocean_resolve(in, &d);
  int half = d.resolution / 2;
  double dk = 2 * WL_PI / d.size_m, l2 = d.choppiness * d.choppiness * scale;
  for (int i = 0; i < 6; ++i) cov[i] = 0;
  for (int m = -half + 1; m < half; ++m)
    for (int n = -half + 1; n < half; ++n) {
      double kx = dk * n, kz = dk * m, k = hypot(kx, kz);
      if (!(k > 0)) continue;
      double p = (wl_ocean_mode_variance(&d, n, m) + wl_ocean_mode_variance(&d, -n, -m)) * l2;
      double a = kx * kx / k, b = kz * kz / k, c = kx * kz / k;
      cov[0] += a * a * p, cov[1] += b * b * p, cov[2] += c * c * p;
      cov[3] += a * b * p, cov[4] += a * c * p, cov[5] += b * c * p;
    }
}

static uint64_t foam_mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/* The i-th pair of standard normals of the fixed stream (splitmix64, Box-Muller). */
static void foam_normals(uint64_t i, double *g0, double *g1) {
  uint64_t z = foam_mix(i * 0x9e3779b97f4a7c15ull + 0x2545f4914f6cdd1dull);
  double u1 = ((double)(z >> 32) + 0.5) / 4294967296.0, u2 = (double)(z & 0xffffffffu) / 4294967296.0;
  double r = sqrt(-2 * log(u1));
  *g0 = r * cos(2 * WL_PI * u2), *g1 = r * sin(2 * WL_PI * u2);
}

static int foam_cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int wl_foam_threshold(const wl_ocean_desc *d, double scale, double fraction, double *jt) {
  double c[6];
  wl_foam_covariance(d, scale, c);
  if (!(fraction > 0) || !(c[0] + c[1] > 0)) {
    *jt = -INFINITY;
    return 0;
  }
  /* Cholesky of [[AA AB AC] [AB BB BC] [AC BC CC]] (a tiny ridge keeps it definite) */
  double r = 1e-12 * (c[0] + c[1] + c[2]);
  double l00 = sqrt(c[0] + r), l10 = c[3] / l00, l20 = c[4] / l00;
  double l11 = sqrt(fmax(c[1] + r - l10 * l10, r)), l21 = (c[5] - l20 * l10) / l11;
  double l22 = sqrt(fmax(c[2] + r - l20 * l20 - l21 * l21, r));
  double *j = malloc(WL_FOAM_SAMPLES * sizeof *j);
  if (!j) return -1;
  for (uint64_t i = 0; i < WL_FOAM_SAMPLES; ++i) {
    double g0, g1, g2, g3;
    foam_normals(2 * i, &g0, &g1);
    foam_normals(2 * i + 1, &g2, &g3);
    double a = l00 * g0, b = l10 * g0 + l11 * g1, cc = l20 * g0 + l21 * g1 + l22 * g2;
    j[i] = (1 + a) * (1 + b) - cc * cc;
  }
  qsort(j, WL_FOAM_SAMPLES, sizeof *j, foam_cmp);
  size_t k = (size_t)floor(fmin(fraction, 1.0) * (WL_FOAM_SAMPLES - 1));
  *jt = j[k];
  free(j);
  return 0;
}
