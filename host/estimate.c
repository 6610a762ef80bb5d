/* estimate.c: the error estimate's variance and bias parts (estimate.h has the maths). */
#include <stdlib.h>
#include <string.h>

#include "beam_estimate.h"
#include "compare.h"
#include "estimate.h"
#include "maths.h"
#include "wl_log.h"

/* Per pixel, cumulative over passes [0, passes): the photon part's sums of c_i over the even
 * passes (3), the odd passes (3), and the sum of R_i^2. */
#define EST_K 7
typedef struct {
  double *v; /* npix * EST_K */
  int passes;
} est_cum;

struct wl_estimate {
  size_t npix;
  int sppm;                    /* the photon part is tracked (caps.gathers) */
  int off;                     /* sppm's tracking did not fit in host memory: not estimated */
  est_cum total, pow2, pow2_prev; /* now; at the last power of two; at the one before */
  double *s_prev;              /* npix * 3: tau / (pi R^2) after the last pass */
  double *r_prev;              /* npix: the radius the next pass gathers with */
  cl_float4 *stats;            /* read-back scratch */
  float *radius;
  int pm;                      /* pm's error sums are on the device (caps.pm_err) */
  cl_float4 *pm_err;           /* npix * 3: their read-back (d, g0, g1) */
  int beams;                   /* sppm with photon beams: their bias too (beam_estimate.h) */
  wl_beam_est beam;
};

/* Frees the sppm tracking arrays (not e). */
static void estimate_free_arrays(wl_estimate *e) {
  free(e->total.v);
  free(e->pow2.v);
  free(e->pow2_prev.v);
  free(e->s_prev);
  free(e->r_prev);
  free(e->stats);
  free(e->radius);
  free(e->pm_err);
  beam_est_close(&e->beam);
}

void estimate_close(wl_estimate *e) {
  if (!e) return;
  estimate_free_arrays(e);
  free(e);
}

void estimate_drop_sppm(wl_estimate *e, const char *why) {
  if (!e || !e->sppm) return;
  estimate_free_arrays(e);
  memset(&e->total, 0, sizeof e->total);
  e->pow2 = e->pow2_prev = e->total;
  e->s_prev = e->r_prev = NULL, e->stats = NULL, e->radius = NULL, e->pm_err = NULL;
  e->sppm = 0, e->pm = 0, e->off = 1, e->beams = 0;
  wl_logf("warning: error estimate: %s; estimated_relmse is not estimated and "
          "--target-error cannot stop", why);
}

cl_int estimate_open(wl_renderer *r, wl_estimate **out) {
  wl_estimate *e = calloc(1, sizeof *e);
  *out = NULL;
  if (!e) return WL_ERR_NOMEM;
  e->npix = r->npix;
  e->sppm = r->caps.gathers;
  if (r->caps.pm_err) {
    e->pm = (e->pm_err = malloc(3 * r->npix * sizeof *e->pm_err)) != NULL;
    if (!e->pm)
      wl_logf("warning: error estimate: not enough host memory to read pm's %zu pixels' "
              "error sums; the bias part is not estimated and --target-error cannot stop",
              r->npix);
  }
  if (e->sppm) {
    const size_t n = r->npix;
    e->total.v = calloc(n * EST_K, sizeof(double));
    e->pow2.v = calloc(n * EST_K, sizeof(double));
    e->pow2_prev.v = calloc(n * EST_K, sizeof(double));
    e->s_prev = calloc(n * 3, sizeof(double));
    e->r_prev = malloc(n * sizeof(double));
    e->stats = malloc(n * sizeof *e->stats);
    e->radius = malloc(n * sizeof *e->radius);
    if (!e->total.v || !e->pow2.v || !e->pow2_prev.v || !e->s_prev || !e->r_prev ||
        !e->stats || !e->radius) {
      /* the render goes on without an error estimate (-1: not estimated), so that a large
         image is not refused for its statistics */
      *out = e;
      estimate_drop_sppm(e, "not enough host memory to track sppm's pixels");
      return CL_SUCCESS;
    }
    for (size_t i = 0; i < n; ++i) e->r_prev[i] = (float)r->st->sppm_radius0; /* as on the device */
    if (r->caps.beams) {
      e->beams = beam_est_open(&e->beam, n, r->s->pm.beam_alpha) == 0;
      if (!e->beams) {
        *out = e;
        estimate_drop_sppm(e, "not enough host memory to track the photon beams' bias");
        return CL_SUCCESS;
      }
    }
  }
  *out = e;
  return CL_SUCCESS;
}

cl_int estimate_pass(wl_renderer *r, wl_estimate *e) {
  cl_int err = CL_SUCCESS;
  if (!e->sppm) return CL_SUCCESS;
  const size_t n = e->npix;
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.sppm_stats, CL_TRUE, 0, n * sizeof *e->stats,
                               e->stats, 0, NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.sppm_radius, CL_TRUE, 0,
                               n * sizeof *e->radius, e->radius, 0, NULL, NULL));
  const int odd = e->total.passes & 1;
  for (size_t i = 0; i < n; ++i) {
    const double R = e->radius[i], used = e->r_prev[i];
    double *t = e->total.v + EST_K * i;
    for (int c = 0; c < 3; ++c) {
      const double s = R > 0 ? e->stats[i].s[c] / (WL_PI * R * R) : 0;
      t[3 * odd + c] += s - e->s_prev[3 * i + c]; /* c_i: this pass's own estimate */
      e->s_prev[3 * i + c] = s;
    }
    t[6] += used * used;
    e->r_prev[i] = R;
  }
  const int done = ++e->total.passes;
  if ((done & (done - 1)) == 0) { /* a power of two: shift the snapshots */
    double *v = e->pow2_prev.v;
    e->pow2_prev = e->pow2;
    e->pow2.v = v;
    memcpy(e->pow2.v, e->total.v, n * EST_K * sizeof(double));
    e->pow2.passes = done;
  }
  if (e->beams) CL_CHECK(beam_est_pass(r, &e->beam));
fail:
  return err;
}

/* Passes [from, to): how many have an even and an odd index. */
static void parity_counts(int from, int to, double *ne, double *no) {
  const int evens_below = (to + 1) / 2 - (from + 1) / 2;
  *ne = evens_below;
  *no = (to - from) - evens_below;
}

/* sppm: variance from the half images (film halves plus the photon part of the same passes),
 * bias from the segments (estimate.h). */
static void estimate_sppm(const wl_estimate *e, const float *film, const float *odd,
                          double *var, double *bias) {
  const int N = e->total.passes;
  double ne, no;
  parity_counts(0, N, &ne, &no);
  /* the first segment: [0, m) with m the last power of two leaving >= 2 passes after it */
  const est_cum *first = N - e->pow2.passes >= 2 ? &e->pow2 : &e->pow2_prev;
  const int m = first->passes, has_bias = N >= 4 && m >= 2 && N - m >= 2;
  /* var(A) + var(B) = kappa (var(even half) + var(odd half)): exact for m = N/2, for any
   * per-pass variances; else for equal ones */
  const double kappa = has_bias ? (1.0 / m + 1.0 / (N - m)) / (1 / ne + 1 / no) : 0;
  double sv = 0, sb = 0;
  size_t used = 0;
  for (size_t p = 0; p < e->npix; ++p) {
    const float *f = film + 4 * p, *o = odd + 4 * p;
    const double nb = o[3], na = f[3] - nb;
    if (!(na > 0 && nb > 0) || !(no > 0)) continue;
    const double *t = e->total.v + EST_K * p, *a = first->v + EST_K * p;
    const double rho_a = has_bias ? a[6] / m : 0, rho_b = has_bias ? (t[6] - a[6]) / (N - m) : 0;
    const double g = rho_a > rho_b * (1 + 1e-6) ? (t[6] / N) / (rho_a - rho_b) : 0;
    for (int c = 0; c < 3; ++c) {
      const double ha = (f[c] - o[c]) / na + t[c] / ne, hb = o[c] / nb + t[3 + c] / no;
      sv += wl_compare_half_term(ha, hb, N * (1 / ne + 1 / no));
      used++;
      double x = 0, dn = 0; /* the photon beams' term (beam_estimate.h), in the film */
      if (has_bias && e->beams) beam_est_pixel(&e->beam, m, film, odd, p, c, &x, &dn);
      if (!(g > 0) && x == 0 && dn == 0) continue;
      const double d = (a[c] + a[3 + c]) / m - (t[c] - a[c] + t[3 + c] - a[3 + c]) / (N - m);
      const double dh = t[c] / ne - t[3 + c] / no, t2 = ha * hb > 0 ? ha * hb : 0;
      if (x == 0 && dn == 0) {
        sb += g * g * (d * d - kappa * dh * dh) / (t2 + WL_RELMSE_EPS);
      } else { /* the two biases add in the pixel, and so do their noise terms */
        const double bx = g * d + x, bd = g * dh + dn;
        sb += (bx * bx - kappa * bd * bd) / (t2 + WL_RELMSE_EPS);
      }
    }
  }
  *var = used ? sv / (double)used : -1;
  *bias = has_bias && used ? (sb > 0 ? sb / (double)used : 0) : -1;
}

void wl_estimate_pm_parts(const float *film, const float *odd, const float *err, size_t npix,
                          double *var, double *bias) {
  double sv = 0, sb = 0;
  size_t used = 0;
  for (size_t p = 0; p < npix; ++p) {
    const float *f = film + 4 * p, *o = odd + 4 * p, *q = err + 12 * p;
    const double n = f[3], nb = o[3], na = n - nb;
    if (!(na > 0 && nb > 0)) continue;
    const double k = n * (1 / na + 1 / nb);
    for (int c = 0; c < 3; ++c) {
      const double ha = (f[c] - o[c]) / na, hb = o[c] / nb, t2 = ha * hb > 0 ? ha * hb : 0;
      const double d = q[c] / n, g0 = q[4 + c] / n, g1 = q[8 + c] / n;
      /* camera noise (the half images) + photon noise (d^2); bias^2 = D0 D1, D = 4 g */
      sv += wl_compare_half_term(ha, hb, k) + d * d / (t2 + WL_RELMSE_EPS);
      sb += 16 * g0 * g1 / (t2 + WL_RELMSE_EPS);
      used++;
    }
  }
  *var = used ? sv / (double)used : -1;
  *bias = used ? (sb > 0 ? sb / (double)used : 0) : -1;
}

cl_int estimate_now(wl_renderer *r, wl_estimate *e, double *var, double *bias) {
  cl_int err = CL_SUCCESS;
  const size_t bytes = r->npix * sizeof *r->film;
  *var = *bias = -1;
  /* the films always: render_resolve makes the image from these host copies */
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.film, CL_TRUE, 0, bytes, r->film, 0, NULL,
                               NULL));
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.film_odd, CL_TRUE, 0, bytes, r->film_odd, 0,
                               NULL, NULL));
  if (e->off) return CL_SUCCESS;
  if (e->sppm) {
    estimate_sppm(e, (const float *)r->film, (const float *)r->film_odd, var, bias);
  } else if (e->pm) {
    CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.pm_err, CL_TRUE, 0,
                                 3 * r->npix * sizeof *e->pm_err, e->pm_err, 0, NULL, NULL));
    wl_estimate_pm_parts((const float *)r->film, (const float *)r->film_odd,
                         (const float *)e->pm_err, r->npix, var, bias);
  } else {
    *var = wl_compare_half_estimate_films((const float *)r->film, (const float *)r->film_odd,
                                          r->npix);
    /* pt is unbiased; pm without its error sums (precompute off, or no host memory) is not
       estimated: -1, never 0, so that --target-error cannot take its noise for its error */
    *bias = r->caps.photons ? -1 : 0;
  }
fail:
  return err;
}
