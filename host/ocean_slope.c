/* ocean_slope.c: the sea's slopes (host/ocean.h, "slopes"): Cox & Munk's mean-square slope
 * for a wind, and the spectrum's expected mean-square slope on the grid and beyond it, from
 * which ocean.c scales the spectrum with WL_OCEAN_CAL_COX_MUNK. */
#include "ocean.h"

#include <math.h>

#include "maths.h"

#define SLOPE_NTHETA 512 /* quadrature points in direction */
#define SLOPE_NS 256     /* and in s = ln(k / k_edge) */
#define SLOPE_DECADES 8.0 /* e-folds of exp(-k^2 l^2) the radial integral reaches: k l <= 8 */

double wl_ocean_cox_munk_mss(double wind_mps) { return 0.003 + 5.12e-3 * wind_mps; }

double wl_ocean_mss_resolved(const wl_ocean_desc *in) {
  wl_ocean_desc d;
  wl_ocean_resolve(in, &d);
  int half = d.resolution / 2;
  double dk = 2 * WL_PI / d.size_m, sum = 0;
  for (int m = -half + 1; m < half; ++m)
    for (int n = -half + 1; n < half; ++n) {
      double kx = dk * n, kz = dk * m;
      sum += (kx * kx + kz * kz) * wl_ocean_mode_variance(&d, n, m);
    }
  return 2 * sum;
}

/* 2 k^2 density k (the polar integrand per dk dtheta) at (k, theta) */
static double slope_integrand(const wl_ocean_desc *d, double k, double th) {
  return 2 * k * k * k * wl_ocean_density(d, k * cos(th), k * sin(th));
}

double wl_ocean_mss_subgrid(const wl_ocean_desc *in) {
  wl_ocean_desc d;
  wl_ocean_resolve(in, &d);
  if (d.spectrum == WL_OCEAN_SINGLE) return 0;
  if (!(d.cutoff_m > 0)) return INFINITY;
  double dk = 2 * WL_PI / d.size_m, edge = (d.resolution / 2 - 0.5) * dk, sum = 0;
  double dth = 2 * WL_PI / SLOPE_NTHETA;
  for (int i = 0; i < SLOPE_NTHETA; ++i) {
    double th = (i + 0.5) * dth;
    double r0 = edge / fmax(fabs(cos(th)), fabs(sin(th))); /* the square's boundary */
    double smax = log(fmax(SLOPE_DECADES / (d.cutoff_m * r0), 1.0) * 4.0), ds = smax / SLOPE_NS;
    for (int j = 0; j < SLOPE_NS; ++j) {
      double k = r0 * exp((j + 0.5) * ds); /* dk = k ds */
      sum += slope_integrand(&d, k, th) * k * ds * dth;
    }
  }
  return sum;
}
