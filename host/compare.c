/* compare.c: see compare.h. */
#include "compare.h"

#include <math.h>

int wl_compare_images(const float *a, const float *b, int w, int h, int ch, double threshold,
                      wl_compare_metrics *m) {
  if (w <= 0 || h <= 0 || ch <= 0 || !a || !b || !m) return -1;
  const size_t npix = (size_t)w * (size_t)h;
  double se = 0, rel = 0, mx = 0;
  size_t over = 0;
  for (size_t p = 0; p < npix; ++p) {
    double px_max = 0;
    for (int c = 0; c < ch; ++c) {
      double x = a[p * ch + c], y = b[p * ch + c], d = x - y, ad = fabs(d);
      se += d * d;
      rel += d * d / (y * y + WL_RELMSE_EPS);
      if (ad > px_max || isnan(ad)) px_max = ad;
    }
    if (px_max > mx || isnan(px_max)) mx = px_max;
    if (px_max > threshold || isnan(px_max)) ++over;
  }
  const double n = (double)npix * ch;
  m->mse = se / n;
  m->rmse = sqrt(m->mse);
  m->relmse = rel / n;
  m->psnr_db = m->mse > 0 ? 10.0 * log10(WL_PSNR_PEAK * WL_PSNR_PEAK / m->mse)
                          : (m->mse == 0 ? INFINITY : NAN);
  m->max_abs = mx;
  m->threshold = threshold;
  m->pixels_over = over;
  m->frac_over = (double)over / (double)npix;
  return 0;
}

double wl_compare_half_estimate(const float *ha, const float *hb, size_t n) {
  if (!n) return 0;
  double s = 0;
  for (size_t i = 0; i < n; ++i) {
    double a = ha[i], b = hb[i], d = a - b;
    s += d * d / ((a * b > 0 ? a * b : 0) + WL_RELMSE_EPS);
  }
  return s / (double)n / 4.0;
}

double wl_compare_half_term(double a, double b, double k) {
  const double d = a - b, t2 = a * b > 0 ? a * b : 0; /* unbiased for truth^2: A, B independent */
  return d * d / (t2 + WL_RELMSE_EPS) / k;
}

double wl_compare_half_estimate_films(const float *film, const float *odd, size_t npix) {
  double s = 0;
  size_t used = 0;
  for (size_t p = 0; p < npix; ++p) {
    const float *f = film + 4 * p, *o = odd + 4 * p;
    double n = f[3], nb = o[3], na = n - nb;
    if (!(na > 0 && nb > 0)) continue;
    double k = n * (1.0 / na + 1.0 / nb);
    for (int c = 0; c < 3; ++c) s += wl_compare_half_term((f[c] - o[c]) / na, o[c] / nb, k);
    used += 3;
  }
  return used ? s / (double)used : -1.0;
}
