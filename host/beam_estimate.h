/* beam_estimate.h: the photon beams' share of sppm's error estimate (estimate.c, estimate.h).
 * Not a public header.
 *
 * The beams' radiance goes into the film, one camera sample a pixel a pass, so the film's
 * even/odd halves already hold its noise (the variance part). Its bias follows the radius
 * schedule: pass i blurs with radii r_1(x) s_i, so for a smooth field its bias is
 * c(x) s_i^2 (a symmetric 1-D kernel: no first-order term). The film's other parts
 * (emission, next-event estimation) are unbiased and do not drift from pass to pass. So the
 * segment extrapolation of estimate.h applies to the film's per-pass values with the global
 * rho_i = s_i^2 in place of a pixel's R_i^2: with A, B the mean pass value over [0, m) and
 * [m, N) and E, O over the even and odd passes,
 *   X = rho_N / (rho_A - rho_B) (A - B),  noise  D = rho_N / (rho_A - rho_B) (E - O),
 * and estimate.c adds X to the surface photons' own term and D to its noise term per pixel
 * and channel before squaring (the two biases add up in the pixel). The unbiased parts' camera
 * noise in A - B is what the kappa D^2 correction takes out, in expectation. The film at the
 * last two powers of two is kept (4 floats a pixel each). */
#ifndef WL_BEAM_ESTIMATE_H
#define WL_BEAM_ESTIMATE_H
#include "render.h"

typedef struct {
  float *snap, *snap_prev;   /* npix RGBW: the film after pow2, pow2_prev passes */
  double rho, rho_snap, rho_snap_prev; /* sums of s_i^2 over those passes */
  int passes, snap_passes, snap_prev_passes;
  double alpha;
} wl_beam_est;

/* 0, or -1 when the snapshots do not fit in host memory. */
int beam_est_open(wl_beam_est *b, size_t npix, double alpha);
void beam_est_close(wl_beam_est *b);
/* After every pass: rho, and the film snapshot when the pass count is a power of two (the
 * film read from the device then). */
cl_int beam_est_pass(wl_renderer *r, wl_beam_est *b);
/* Pixel p's term for channel c with the first segment of m passes (m = snap_passes or
 * snap_prev_passes), the film and odd film now: *x = X, *d = D of the header (0 when the radius
 * did not shrink between the segments or a segment's weight is 0). */
void beam_est_pixel(const wl_beam_est *b, int m, const float *film, const float *odd, size_t p,
                    int c, double *x, double *d);
#endif
