/* render.c: wl_render (pathtrace.h), the driver. It reads like the algorithm: open the
 * renderer (render_setup.c), the photon maps once (pm), then the passes, each an optional
 * fresh photon map (sppm) and the camera paths tile by tile (camera_pass.c), then the
 * resolve. The stopping rules are checked after whole passes only, so the film always holds
 * a valid n-pass render; that is also when a checkpoint is taken (checkpoint.h), and a
 * resumed render restores one before its first pass. */
#include <stdlib.h>

#include "checkpoint.h"
#include "estimate.h"
#include "lightmesh.h"
#include "render.h"
#include "wl_log.h"

const char *const wl_stage_names[5] = {"generate", "intersect", "shade", "shadow",
                                       "accumulate"};

const char *const wl_stop_names[4] = {"spp", "time", "target_error", "interrupted"};

/* The estimate now into the stats: variance, bias and their sum (-1 where a part is not
 * known: then so is the sum). */
static cl_int note_estimate(wl_renderer *r, wl_estimate *e) {
  wl_render_stats *st = r->st;
  cl_int err = estimate_now(r, e, &st->estimated_relmse_variance, &st->estimated_relmse_bias);
  st->estimated_relmse = st->estimated_relmse_variance >= 0 && st->estimated_relmse_bias >= 0
                             ? st->estimated_relmse_variance + st->estimated_relmse_bias
                             : -1;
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
 * passes), whether the estimate, variance plus bias, has reached the target (sets st->stop).
 * Where the bias part is not known (pm without precompute; sppm before 4 passes) it never
 * has. */
static cl_int target_reached(wl_renderer *r, wl_estimate *e, int *reached) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  const double target = r->lim->target_relmse;
  *reached = 0;
  if (!(target > 0) || st->spp_done < 2 || st->spp_done % 2 || st->spp_done >= r->s->spp)
    return CL_SUCCESS;
  CL_CHECK(note_estimate(r, e));
  ++st->estimate_checks;
  if (st->estimated_relmse >= 0 && st->estimated_relmse <= target) {
    st->stop = WL_STOP_TARGET;
    *reached = 1;
  }
fail:
  return err;
}

/* The checkpoint hook (checkpoint.h) after `passes` passes, when it says one is due. */
static cl_int checkpoint_pass(wl_renderer *r, const wl_checkpoint_hook *hook, int passes,
                              int final, double t_render, double render_before) {
  cl_int err = CL_SUCCESS;
  wl_checkpoint ck;
  if (!hook || !hook->save || !hook->due || !hook->due(hook->user, passes, final))
    return CL_SUCCESS;
  CL_CHECK(checkpoint_capture(r, passes, &ck));
  ck.render_s = render_before + (wl_now() - t_render);
  hook->save(hook->user, &ck);
  wl_checkpoint_free(&ck);
fail:
  return err;
}

/* The passes: each traces one sample of every pixel, tile by tile. With hook->resume they
 * start after the checkpoint's passes, from its state. */
static cl_int render_passes(wl_renderer *r, wl_estimate *e, const wl_checkpoint_hook *hook) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  const size_t npix = r->npix;
  const double total = (double)r->s->spp * (double)npix;
  const wl_checkpoint *resume = hook ? hook->resume : NULL;
  const int start = resume ? resume->passes : 0;
  const double render_before = resume ? resume->render_s : 0;
  double t_render = wl_now();
  if (resume) CL_CHECK(checkpoint_restore(r, resume));
  if (resume) estimate_drop_sppm(e, "a resumed sppm render lacks its sums of the passes before the "
                                    "checkpoint");
  if (r->o->progress) r->o->progress(r->o->progress_user, 0, total, 0);
  if (r->o->progress && start)
    r->o->progress(r->o->progress_user, (double)start * (double)npix, total, (double)st->paths);
  t_render = wl_now();
  st->stop = WL_STOP_SPP;
  if (r->lim->target_relmse > 0 && r->caps.photons && !r->caps.gathers && !r->caps.pm_err)
    wl_logf("target error: the bias of pm is not estimated with integrator.precompute false "
            "(or without the host memory for it), so the target cannot be reached; film.spp "
            "and the time budget still stop the render");
  for (int pass = start; pass < r->s->spp && !stop_before(r, pass - start, t_render); ++pass) {
    if (r->caps.maps_every_pass) CL_CHECK(sppm_pass_photons(r, pass));
    for (size_t first = 0; first < npix; first += r->tile) {
      const wl_u32 n = (wl_u32)(npix - first < r->tile ? npix - first : r->tile);
      CL_CHECK(camera_tile(r, pass, first, n));
      if (r->o->progress)
        r->o->progress(r->o->progress_user, (double)pass * (double)npix + (double)(first + n),
                       total, (double)st->paths);
    }
    st->spp_done = pass + 1;
    CL_CHECK(estimate_pass(r, e));
    int reached;
    CL_CHECK(target_reached(r, e, &reached));
    if (reached) break;
    if (st->spp_done < r->s->spp)
      CL_CHECK(checkpoint_pass(r, hook, st->spp_done, 0, t_render, render_before));
  }
  /* stopped early by the time budget or an interrupt: the state goes on in a last one */
  if ((st->stop == WL_STOP_TIME || st->stop == WL_STOP_INTERRUPT) && st->spp_done < r->s->spp)
    CL_CHECK(checkpoint_pass(r, hook, st->spp_done, 1, t_render, render_before));
fail:
  st->render_s = wl_now() - t_render;
  return err;
}

/* film -> rgb (weighted mean per pixel), the final error estimate (estimate.h), sppm's
 * photon radiance. */
static cl_int render_resolve(wl_renderer *r, wl_estimate *e, float **rgb) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  wl_u32 counters[4];
  float *out = NULL;
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.counters, CL_TRUE, 0, sizeof counters,
                               counters, 0, NULL, NULL));
  st->nonfinite_samples = counters[0];
  if (!(out = malloc(r->npix * 3 * sizeof *out))) return WL_ERR_NOMEM;
  CL_CHECK(note_estimate(r, e));
  for (size_t i = 0; i < r->npix; ++i) {
    const float w = r->film[i].s[3];
    for (int c = 0; c < 3; ++c) out[3 * i + c] = w > 0 ? r->film[i].s[c] / w : 0.0f;
  }
  if (r->caps.gathers) CL_CHECK(sppm_resolve(r, out));
  render_note_buffers(r);
  *rgb = out;
  out = NULL;
fail:
  free(out);
  return err;
}

cl_int render_run(wl_renderer *r, const wl_checkpoint_hook *hook, float **rgb) {
  wl_estimate *e = NULL;
  *rgb = NULL;
  r->st->estimated_relmse_variance = r->st->estimated_relmse_bias = -1;
  cl_int err = estimate_open(r, &e);
  if (err == CL_SUCCESS && r->feat.light_mesh) err = lightmesh_frame(r);
  if (err == CL_SUCCESS && r->caps.maps_once) err = photon_maps(r);
  if (err == CL_SUCCESS && r->caps.photons) err = photon_estimates(r);
  if (err == CL_SUCCESS) err = render_passes(r, e, hook);
  if (err == CL_SUCCESS) err = render_resolve(r, e, rgb);
  estimate_close(e);
  return err;
}

cl_int wl_render_checkpointed(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                              const wl_render_limits *lim, const wl_checkpoint_hook *hook,
                              float **rgb, wl_render_stats *st) {
  wl_renderer r;
  *rgb = NULL;
  cl_int err = render_open(&r, cl, s, o, lim, st);
  st->estimated_relmse_variance = st->estimated_relmse_bias = -1;
  if (err == CL_SUCCESS) err = render_run(&r, hook, rgb);
  render_close(&r);
  return err;
}

cl_int wl_render_limited(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                         const wl_render_limits *lim, float **rgb, wl_render_stats *st) {
  return wl_render_checkpointed(cl, s, o, lim, NULL, rgb, st);
}

cl_int wl_render(wl_cl *cl, const wl_scene *s, const wl_render_opts *o, float **rgb,
                 wl_render_stats *st) {
  return wl_render_limited(cl, s, o, NULL, rgb, st);
}
