/* stats_t.h: Student's t and normal quantiles for the tests that take a variance between
 * seeds (test_consistency.c, test_volume.c). Header-only (static functions). */
#ifndef WL_STATS_T_H
#define WL_STATS_T_H
#include <math.h>

/* Regularised incomplete beta I_x(a, b): its continued fraction (modified Lentz). */
static inline double st_betacf(double a, double b, double x) {
  const double tiny = 1e-300;
  double c = 1, d = 1 - (a + b) * x / (a + 1), h;
  d = fabs(d) < tiny ? tiny : d;
  d = 1 / d, h = d;
  for (int m = 1; m < 400; ++m) {
    double m2 = 2.0 * m, aa = m * (b - m) * x / ((a - 1 + m2) * (a + m2));
    d = 1 + aa * d, c = 1 + aa / c;
    d = fabs(d) < tiny ? tiny : d, c = fabs(c) < tiny ? tiny : c;
    d = 1 / d, h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + 1 + m2));
    d = 1 + aa * d, c = 1 + aa / c;
    d = fabs(d) < tiny ? tiny : d, c = fabs(c) < tiny ? tiny : c;
    d = 1 / d;
    double del = d * c;
    h *= del;
    if (fabs(del - 1) < 1e-14) break;
  }
  return h;
}

static inline double st_ibeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  double lb = lgamma(a + b) - lgamma(a) - lgamma(b) + a * log(x) + b * log(1 - x);
  if (x < (a + 1) / (a + b + 2)) return exp(lb) * st_betacf(a, b, x) / a;
  return 1 - exp(lb) * st_betacf(b, a, 1 - x) / b;
}

/* The t with P(|T| > t) = p for Student's t with nu (real) degrees of freedom; nu = INFINITY
 * gives the normal quantile. Bisection on P(|T| > t) = I_{nu/(nu+t^2)}(nu/2, 1/2). */
static inline double st_t_quantile(double p, double nu) {
  double lo = 0, hi = 1e4;
  for (int i = 0; i < 200; ++i) {
    double m = 0.5 * (lo + hi);
    double q = isinf(nu) ? erfc(m / sqrt(2.0)) : st_ibeta(nu / 2, 0.5, nu / (nu + m * m));
    if (q > p) lo = m;
    else hi = m;
  }
  return 0.5 * (lo + hi);
}

/* Sample mean and (n - 1) variance. */
static inline void st_mean_var(const double *x, int n, double *m, double *v) {
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) s += x[i];
  *m = s / n;
  for (int i = 0; i < n; ++i) s2 += (x[i] - *m) * (x[i] - *m);
  *v = s2 / (n - 1);
}

/* Welch's degrees of freedom of the difference of two means with squared standard errors
 * ea, eb from na, nb samples. */
static inline double st_welch_nu(double ea, double eb, int na, int nb) {
  return (ea + eb) * (ea + eb) / (ea * ea / (na - 1) + eb * eb / (nb - 1) + 1e-300);
}
#endif
