/* beam_estimate.c: see beam_estimate.h. */
#include "beam_estimate.h"

#include <stdlib.h>
#include <string.h>

int beam_est_open(wl_beam_est *b, size_t npix, double alpha) {
  memset(b, 0, sizeof *b);
  b->alpha = alpha;
  b->snap = calloc(4 * npix, sizeof *b->snap);
  b->snap_prev = calloc(4 * npix, sizeof *b->snap_prev);
  if (b->snap && b->snap_prev) return 0;
  beam_est_close(b);
  return -1;
}

void beam_est_close(wl_beam_est *b) {
  free(b->snap);
  free(b->snap_prev);
  b->snap = b->snap_prev = NULL;
}

cl_int beam_est_pass(wl_renderer *r, wl_beam_est *b) {
  cl_int err = CL_SUCCESS;
  const double s = beams_radius_scale(b->alpha, b->passes);
  b->rho += s * s;
  const int done = ++b->passes;
  if ((done & (done - 1)) == 0) { /* a power of two: shift the snapshots */
    float *v = b->snap_prev;
    b->snap_prev = b->snap;
    b->snap = v;
    b->rho_snap_prev = b->rho_snap, b->snap_prev_passes = b->snap_passes;
    CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.film, CL_TRUE, 0,
                                 r->npix * sizeof(cl_float4), b->snap, 0, NULL, NULL));
    b->rho_snap = b->rho, b->snap_passes = done;
  }
fail:
  return err;
}

void beam_est_pixel(const wl_beam_est *b, int m, const float *film, const float *odd, size_t p,
                    int c, double *x, double *d) {
  const int N = b->passes;
  const float *a = (m == b->snap_passes ? b->snap : b->snap_prev) + 4 * p;
  const double rho_a_sum = m == b->snap_passes ? b->rho_snap : b->rho_snap_prev;
  const float *f = film + 4 * p, *o = odd + 4 * p;
  const double wa = a[3], wb = f[3] - a[3], we = f[3] - o[3], wo = o[3];
  *x = *d = 0;
  if (!(m >= 1 && N - m >= 1 && wa > 0 && wb > 0 && we > 0 && wo > 0)) return;
  const double rho_a = rho_a_sum / m, rho_b = (b->rho - rho_a_sum) / (N - m);
  if (!(rho_a > rho_b * (1 + 1e-6))) return;
  const double g = (b->rho / N) / (rho_a - rho_b);
  *x = g * (a[c] / wa - (f[c] - a[c]) / wb);
  *d = g * ((f[c] - o[c]) / we - o[c] / wo);
}
