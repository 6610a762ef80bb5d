/* sppm.c: stochastic progressive photon mapping's own stages (Hachisuka & Jensen 2009).
 * Every pixel keeps (N, R, tau) on the device (sppm_stats: tau in .xyz, N in .w;
 * sppm_radius: R). Each pass traces a fresh photon map (photon_pass.c), the camera paths end
 * at their visible points (camera_pass.c), and sppm_gather updates the statistics with
 * radius reduction alpha; the image adds tau / (pi R^2 passes) to the direct light. */
#include <stdlib.h>

#include "maths.h"
#include "render.h"

cl_int sppm_init(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const double r0 = r->s->pm.initial_radius > 0 ? r->s->pm.initial_radius
                                                 : 0.01 * r->fp.scene_scale;
  const cl_float zero4[4] = {0, 0, 0, 0};
  const cl_float rf = (cl_float)r0;
  r->st->sppm_radius0 = r0;
  CL_CHECK(render_buffer(r, WL_BUF_sppm_stats, CL_MEM_READ_WRITE, NULL));
  CL_CHECK(render_buffer(r, WL_BUF_sppm_radius, CL_MEM_READ_WRITE, NULL));
  CL_CHECK(clEnqueueFillBuffer(r->cl->queue, r->b.sppm_stats, zero4, sizeof zero4, 0,
                               r->npix * sizeof(cl_float4), 0, NULL, NULL));
  CL_CHECK(clEnqueueFillBuffer(r->cl->queue, r->b.sppm_radius, &rf, sizeof rf, 0,
                               r->npix * sizeof(float), 0, NULL, NULL));
fail:
  return err;
}

cl_int sppm_pass_photons(wl_renderer *r, int pass) {
  cl_int err = CL_SUCCESS;
  if (r->caps.beams) CL_CHECK(beams_pass_begin(r, pass)); /* photon beams: beam_pass.c */
  if (r->s->num_lights > 0)
    CL_CHECK(photon_trace_map(r, 0, WL_PMAP_SPPM, r->s->pm.photons_per_pass, (uint32_t)pass));
  else
    CL_CHECK(photon_reserve(r, 0, 1, 0));
  CL_CHECK(photon_reserve(r, 1, 1, 0));
  if (r->caps.beams) CL_CHECK(beams_pass_end(r, pass));
fail:
  return err;
}

cl_int sppm_gather_tile(wl_renderer *r, wl_u32 n) {
  cl_int err = CL_SUCCESS;
  wl_buffers *b = &r->b;
  CL_CHECK(wl_cl_args(r->k.sppm_gather, 9, WL_ARG(b->frame_params), WL_ARG(b->materials),
                      WL_ARG(b->paths), WL_ARG(b->visible_points), WL_ARG(b->global_map),
                      WL_ARG(r->count[0]), WL_ARG(b->estimate_params), WL_ARG(b->sppm_stats),
                      WL_ARG(b->sppm_radius)));
  CL_CHECK(render_stage(r, r->k.sppm_gather, n, r->local, &r->st->gather_s));
fail:
  return err;
}

cl_int sppm_resolve(wl_renderer *r, float *rgb) {
  cl_int err = CL_SUCCESS;
  const size_t npix = r->npix;
  const int passes = r->st->spp_done;
  cl_float4 *stats = malloc(npix * sizeof *stats);
  float *radius = malloc(npix * sizeof *radius);
  if (!stats || !radius) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.sppm_stats, CL_TRUE, 0, npix * sizeof *stats,
                               stats, 0, NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.sppm_radius, CL_TRUE, 0,
                               npix * sizeof *radius, radius, 0, NULL, NULL));
  double rsum = 0;
  for (size_t i = 0; i < npix; ++i) {
    const double R = radius[i];
    rsum += R;
    if (passes > 0 && R > 0)
      for (int c = 0; c < 3; ++c)
        rgb[3 * i + c] += (float)(stats[i].s[c] / (WL_PI * R * R * passes));
  }
  r->st->sppm_radius_mean = npix ? rsum / (double)npix : 0;
fail:
  free(stats);
  free(radius);
  return err;
}
