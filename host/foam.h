/* foam.h: whitecaps on the FFT sea. Foam is where the Jacobian J of the choppy displacement
 * (host/ocean.h) falls below a threshold J_t, and J_t is chosen so that the expected foam
 * fraction is Monahan & O'Muircheartaigh's (1980) whitecap coverage
 *   W(U) = 3.84e-6 U^3.41   (U the 10 m wind, m/s; a fraction, e.g. 0.0099 at 10 m/s).
 *
 * The threshold comes from the spectrum, not from one realization: the three displacement
 * derivatives (A, B, C) = (d disp_x/dx, d disp_z/dz, d disp_x/dz) are sums of many modes,
 * a zero-mean Gaussian vector whose covariance is lambda^2 sum_K a_K b_K (P(K) + P(-K))
 * with a, b among kx^2/k, kz^2/k, kx kz/k (the ocean's scaled spectrum P). J = (1 + A)(1 + B)
 * - C^2; its W-quantile over WL_FOAM_SAMPLES draws of that vector (a fixed stream, so the
 * threshold is the same in every run) is J_t. tests/test_foam.c measures the fraction of
 * the generated surface below J_t against W.
 * Contract: pure host functions, no allocation kept; a sea without choppiness (lambda 0:
 * J = 1 everywhere) has no foam (threshold -inf). */
#ifndef WL_FOAM_H
#define WL_FOAM_H
#include "ocean.h"

#define WL_FOAM_SAMPLES (1 << 18)

/* Monahan & O'Muircheartaigh 1980: 3.84e-6 U^3.41, capped at 1. */
double wl_foam_monahan(double wind_mps);
/* The covariance (A A, B B, C C, A B, A C, B C) of the displacement derivatives of the sea
 * d (resolved) whose spectrum is scaled by scale (wl_ocean_scale). */
void wl_foam_covariance(const wl_ocean_desc *d, double scale, double cov[6]);
/* J_t with P(J < J_t) = fraction under the Gaussian model (-INFINITY when lambda is 0 or the
 * fraction is 0; returns 0 and sets *jt, or -1 when out of memory). */
int wl_foam_threshold(const wl_ocean_desc *d, double scale, double fraction, double *jt);

#endif
