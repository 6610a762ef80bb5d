/* maths.h: the host's one home for mathematical constants and small vector helpers.
 *
 * Rules: everything here is a constant or a static inline function of plain doubles (no
 * allocation, no state), so any host file may include it. Vectors are double[3]; an output
 * may alias an input. Keep pi spelled only here (kernels/shared/wl_math.h is the device's).
 */
#ifndef WL_MATHS_H
#define WL_MATHS_H
#include <math.h>

#define WL_PI 3.14159265358979323846

/* o = a - b */
static inline void wl_v3_sub(const double a[3], const double b[3], double o[3]) {
  o[0] = a[0] - b[0], o[1] = a[1] - b[1], o[2] = a[2] - b[2];
}
/* o = a x b */
static inline void wl_v3_cross(const double a[3], const double b[3], double o[3]) {
  double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2],
         z = a[0] * b[1] - a[1] * b[0];
  o[0] = x, o[1] = y, o[2] = z;
}
static inline double wl_v3_dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline double wl_v3_len(const double a[3]) { return sqrt(wl_v3_dot(a, a)); }
/* Normalizes in place; returns 0 (leaving a alone) for a zero or non-finite vector. */
static inline int wl_v3_normalize(double a[3]) {
  double l = wl_v3_len(a);
  if (!(l > 0) || !isfinite(l)) return 0;
  a[0] /= l, a[1] /= l, a[2] /= l;
  return 1;
}
/* The mean of the three components (an RGB triple's grey level). */
static inline double wl_v3_mean(const double a[3]) { return (a[0] + a[1] + a[2]) / 3.0; }

#endif
