/* render.c: wl_render (pathtrace.h), the driver. It reads like the algorithm: open the
 * renderer (render_setup.c), the photon maps once (pm), then the passes, each an optional
 * fresh photon map (sppm) and the camera paths tile by tile (camera_pass.c), then the
 * resolve. The stopping rules are checked after whole passes only, so the film always holds
 * a valid n-pass render. */
#include <stdlib.h>

#include "compare.h"
#include "render.h"

const char *const wl_stage_names[5] = {"generate", "intersect", "shade", "shadow",
                                       "accumulate"};

const char *const wl_stop_names[4] = {"spp", "time", "target_error", "interrupted"};

/* Reads both films into the host copies and returns the half-buffer estimate of the full
 * film's relMSE (compare.h), -1 when a half is still empty. */
static cl_int film_estimate(wl_renderer *r, double *est) {
  cl_int err = CL_SUCCESS;
  const size_t bytes = r->npix * sizeof *r->film;
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.film, CL_TRUE, 0, bytes, r->film, 0, NULL,
                               NULL));
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.film_odd, CL_TRUE, 0, bytes, r->film_odd, 0,
                               NULL, NULL));
  *est = wl_compare_half_estimate_films((const float *)r->film, (const float *)r->film_odd,
                                        r->npix);
fail:
  return err;
}

/* Whether a stopping rule ends the render before pass `pass` (sets st->stop). */
static int stop_before(wl_renderer *r, int pass, double t_render) {
  const wl_render_limits *lim = r->lim;
  if (r->o->interrupt && *r->o->interrupt) {
    r->st->stop = WL_STOP_INTERRUPT;
    return 1;
  }
  if (pass > 0 && lim->time_budget_s > 0 && wl_now() - t_render >= lim->time_budget_s) {
    r->st->stop = WL_STOP_TIME;
    return 1;
  }
  return 0;
}

/* --target-error: after every even pass from the 2nd on (both halves then hold as many
 * passes), whether the estimate has reached the target (sets st->stop). */
static cl_int target_reached(wl_renderer *r, int *reached) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  const double target = r->lim->target_relmse;
  double est;
  *reached = 0;
  if (!r->caps.half_estimate || !(target > 0) || st->spp_done < 2 || st->spp_done % 2 ||
      st->spp_done >= r->s->spp)
    return CL_SUCCESS;
  CL_CHECK(film_estimate(r, &est));
  ++st->estimate_checks;
  if (est >= 0 && est <= target) {
    st->stop = WL_STOP_TARGET;
    *reached = 1;
  }
fail:
  return err;
}

/* The passes: each traces one sample of every pixel, tile by tile. */
static cl_int render_passes(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  const size_t npix = r->npix;
  const double total = (double)r->s->spp * (double)npix;
  if (r->o->progress) r->o->progress(r->o->progress_user, 0, total, 0);
  const double t_render = wl_now();
  st->stop = WL_STOP_SPP;
  for (int pass = 0; pass < r->s->spp && !stop_before(r, pass, t_render); ++pass) {
    if (r->caps.maps_every_pass) CL_CHECK(sppm_pass_photons(r, pass));
    for (size_t first = 0; first < npix; first += r->tile) {
      const wl_u32 n = (wl_u32)(npix - first < r->tile ? npix - first : r->tile);
      CL_CHECK(camera_tile(r, pass, first, n));
      if (r->o->progress)
        r->o->progress(r->o->progress_user, (double)pass * (double)npix + (double)(first + n),
                       total, (double)st->paths);
    }
    st->spp_done = pass + 1;
    int reached;
    CL_CHECK(target_reached(r, &reached));
    if (reached) break;
  }
fail:
  st->render_s = wl_now() - t_render;
  return err;
}

/* film -> rgb (weighted mean per pixel), the final error estimate, sppm's photon radiance. */
static cl_int render_resolve(wl_renderer *r, float **rgb) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  wl_u32 counters[4];
  float *out = NULL;
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.counters, CL_TRUE, 0, sizeof counters,
                               counters, 0, NULL, NULL));
  st->nonfinite_samples = counters[0];
  if (!(out = malloc(r->npix * 3 * sizeof *out))) return WL_ERR_NOMEM;
  CL_CHECK(film_estimate(r, &st->estimated_relmse));
  for (size_t i = 0; i < r->npix; ++i) {
    const float w = r->film[i].s[3];
    for (int c = 0; c < 3; ++c) out[3 * i + c] = w > 0 ? r->film[i].s[c] / w : 0.0f;
  }
  if (!r->caps.half_estimate) st->estimated_relmse = -1; /* the photon part is not in it */
  if (r->caps.gathers) CL_CHECK(sppm_resolve(r, out));
  render_note_buffers(r);
  *rgb = out;
  out = NULL;
fail:
  free(out);
  return err;
}

cl_int wl_render_limited(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                         const wl_render_limits *lim, float **rgb, wl_render_stats *st) {
  wl_renderer r;
  *rgb = NULL;
  cl_int err = render_open(&r, cl, s, o, lim, st);
  if (err == CL_SUCCESS && r.caps.maps_once) err = photon_maps(&r);
  if (err == CL_SUCCESS && r.caps.photons) err = photon_estimates(&r);
  if (err == CL_SUCCESS) err = render_passes(&r);
  if (err == CL_SUCCESS) err = render_resolve(&r, rgb);
  render_close(&r);
  return err;
}

cl_int wl_render(wl_cl *cl, const wl_scene *s, const wl_render_opts *o, float **rgb,
                 wl_render_stats *st) {
  return wl_render_limited(cl, s, o, NULL, rgb, st);
}
