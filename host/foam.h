/* foam.h: whitecaps on the FFT sea. A point is freshly breaking where the Jacobian J of the
 * choppy displacement (host/ocean.h) is below a threshold J_t; its foam then fades with an
 * e-folding time tau (host/scene_ocean.c: a point is foam, coverage >= 0.5, while it broke
 * within the last tau ln 2 seconds, sampled at the WL_FOAM_AGES ages of wl_foam_ages).
 * J_t is chosen so that the expected foam fraction (the share of the surface that is foam
 * at a given moment, fading foam included) is Monahan & O'Muircheartaigh's (1980) whitecap
 * coverage
 *   W(U) = 3.84e-6 U^3.41   (U the 10 m wind, m/s; a fraction, e.g. 0.0099 at 10 m/s).
 *
 * The threshold comes from the spectrum, not from a realization: the displacement
 * derivatives (A, B, C) = (d disp_x/dx, d disp_z/dz, d disp_x/dz) at the ages' times are
 * sums of many modes, a zero-mean Gaussian vector with covariances
 *   E[X_a(t) X_b(t + s)] = lambda^2 sum_K a_K b_K (P(K) + P(-K)) cos(w_K s)
 * (a, b among kx^2/k, kz^2/k, kx kz/k; P the ocean's scaled spectrum; w the dispersion). J =
 * (1 + A)(1 + B) - C^2 at each age; J_t is the W-quantile of the smallest J over the ages,
 * from WL_FOAM_SAMPLES draws of a fixed stream (the same threshold in every run).
 * tests/test_foam.c measures the generated surface's foam fraction against W.
 * A sea without choppiness (lambda 0: J = 1 everywhere) has no foam (J_t = -inf). */
#ifndef WL_FOAM_H
#define WL_FOAM_H
#include "ocean.h"

#define WL_FOAM_SAMPLES (1 << 18)
#define WL_FOAM_AGES 5 /* at most: the breaking is looked for at these past times */

/* Monahan & O'Muircheartaigh 1980: 3.84e-6 U^3.41, capped at 1. */
double wl_foam_monahan(double wind_mps);
/* The ages (s) at which a point that broke is still foam: 0, then evenly to tau ln 2 (the
 * fade to coverage 0.5); just 0 when tau is 0. Returns their number. */
int wl_foam_ages(double fade_s, double ages[WL_FOAM_AGES]);
/* The cross-covariance E[X_a(t) X_b(t + lag)] (a, b in A, B, C; row-major 3 x 3) of the sea d
 * (resolved) whose spectrum is scaled by scale (wl_ocean_scale). */
void wl_foam_covariance(const wl_ocean_desc *d, double scale, double lag_s, double cov[9]);
/* J_t with P(min over the ages of J < J_t) = fraction under the Gaussian model; 0, or -1 when
 * out of memory. */
int wl_foam_threshold(const wl_ocean_desc *d, double scale, double fraction, const double *ages,
                      int nages, double *jt);

#endif
