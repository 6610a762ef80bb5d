/* camera_pass.c: one tile of camera paths, pbrt-v4's wavefront loop:
 *   generate -> (intersect -> shade -> shadow)* -> [sppm gather] -> accumulate
 * Queues ping-pong (queue_a, queue_b); the host reads the two counters once a bounce, only
 * to size the next launches and to stop. The first bounce's camera rays are traced as 2
 * packets of 16 a work-item (pt_intersect_camera) unless opts.single_camera_rays.
 *
 * Also the argument binding of the kernels that the camera paths and the photon trace share:
 * one function a kernel, each argument list written once. */
#include <stdlib.h>

#include "lightmesh.h"
#include "render.h"

cl_int bind_media_textures(wl_renderer *r, cl_kernel k, int first, int media) {
  cl_int err = CL_SUCCESS;
  wl_buffers *b = &r->b;
  const int textures = r->feat.textures;
  if (media) CL_CHECK(wl_cl_args_at(k, first++, !textures, 1, WL_ARG(b->media)));
  if (textures)
    CL_CHECK(wl_cl_args_at(k, first, 1, 4, WL_ARG(b->uvs), WL_ARG(b->textures),
                           WL_ARG(b->tex_images), WL_ARG(b->texels)));
fail:
  return err;
}

cl_int bind_intersect(wl_renderer *r, int c) {
  const cl_mem q = render_queue(r, c), n = render_count(r, c);
  return wl_cl_args(r->k.intersect, 5, WL_ARG(r->b.bvh_nodes), WL_ARG(r->b.bvh_packets),
                    WL_ARG(r->b.paths), WL_ARG(q), WL_ARG(n));
}

/* pt_generate, the shadow kernel and pt_accumulate keep their arguments all render. */
static cl_int bind_fixed(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  wl_buffers *b = &r->b;
  const int thesis = r->feat.thesis_shadows, media = r->feat.media;
  if (r->caps.gathers)
    CL_CHECK(wl_cl_args(r->k.generate, 4, WL_ARG(b->frame_params), WL_ARG(b->paths),
                        WL_ARG(b->queue_a), WL_ARG(b->visible_points)));
  else
    CL_CHECK(wl_cl_args(r->k.generate, 3, WL_ARG(b->frame_params), WL_ARG(b->paths),
                        WL_ARG(b->queue_a)));
  CL_CHECK(wl_cl_args_at(r->k.shadow, 0, !thesis, 5, WL_ARG(b->bvh_nodes),
                         WL_ARG(b->bvh_packets), WL_ARG(b->paths), WL_ARG(b->shadow_rays),
                         WL_ARG(b->shadow_count)));
  if (thesis) { /* shadow rays through smooth dielectrics need the surfaces */
    CL_CHECK(wl_cl_args_at(r->k.shadow, 5, !media, 4, WL_ARG(b->triangles),
                           WL_ARG(b->positions), WL_ARG(b->normals), WL_ARG(b->materials)));
    if (media) CL_CHECK(wl_cl_args_at(r->k.shadow, 9, 1, 1, WL_ARG(b->media)));
  }
  CL_CHECK(wl_cl_args(r->k.accumulate, 5, WL_ARG(b->frame_params), WL_ARG(b->paths),
                      WL_ARG(b->film), WL_ARG(b->film_odd), WL_ARG(b->counters)));
fail:
  return err;
}

cl_int camera_open(wl_renderer *r) {
  if (!(r->film = malloc(r->npix * sizeof *r->film)) ||
      !(r->film_odd = malloc(r->npix * sizeof *r->film_odd)))
    return WL_ERR_NOMEM;
  return bind_fixed(r);
}

/* pt_shade on queue c: the 15 path arguments, then with photons the maps, the estimates'
 * scalars and the visible points, with volume photons the volume map and the BVH, then media
 * and textures (surface.h). */
static cl_int bind_shade(wl_renderer *r, int c) {
  cl_int err = CL_SUCCESS;
  wl_buffers *b = &r->b;
  const wl_pm_estimate *e = &r->est;
  const cl_kernel k = r->k.shade;
  const cl_mem q = render_queue(r, c), n = render_count(r, c);
  const cl_mem q2 = render_queue(r, c ^ 1), n2 = render_count(r, c ^ 1);
  const int photons = r->caps.photons, vol = r->caps.volume_photons;
  const int media = r->feat.media, lm = r->feat.light_mesh;
  const int tail = !r->feat.textures && !media && !lm;
  int next = 15;
  CL_CHECK(wl_cl_args_at(k, 0, tail && !photons, 15, WL_ARG(b->frame_params),
                         WL_ARG(b->triangles), WL_ARG(b->positions), WL_ARG(b->normals),
                         WL_ARG(b->materials), WL_ARG(b->lights), WL_ARG(b->light_cdf),
                         WL_ARG(b->prim_light), WL_ARG(b->paths), WL_ARG(q), WL_ARG(n),
                         WL_ARG(q2), WL_ARG(n2), WL_ARG(b->shadow_rays),
                         WL_ARG(b->shadow_count)));
  if (photons) {
    CL_CHECK(wl_cl_args_at(k, next, tail && !r->caps.pm_err, 4, WL_ARG(e->est_map[0]),
                           WL_ARG(e->est_map[1]), WL_ARG(b->estimate_params),
                           WL_ARG(b->visible_points)));
    next += 4;
    if (r->caps.pm_err) CL_CHECK(wl_cl_args_at(k, next++, tail, 1, WL_ARG(b->pm_err)));
  }
  if (vol) {
    CL_CHECK(wl_cl_args_at(k, next, 0, 3, WL_ARG(b->volume_map), WL_ARG(b->bvh_nodes),
                           WL_ARG(b->bvh_packets)));
    next += 3;
  } else if (photons && media) { /* sppm in media: the BVH, then the beams (beam_pass.c) */
    CL_CHECK(wl_cl_args_at(k, next, 0, 2, WL_ARG(b->bvh_nodes), WL_ARG(b->bvh_packets)));
    next += 2;
    if (r->caps.beams) CL_CHECK(beams_bind_shade(r, k, next));
    next += r->caps.beams ? 3 : 0;
  }
  if (lm) { /* the light mesh's caustics (PT_LM_PARAMS) */
    CL_CHECK(lightmesh_bind_shade(r, k, next, !r->feat.textures && !media));
    next += 3;
  }
  CL_CHECK(bind_media_textures(r, k, next, media));
fail:
  return err;
}

/* Closest hits of the live paths of queue c: camera packets on the first bounce. */
static cl_int intersect(wl_renderer *r, int depth, int c, wl_u32 live) {
  cl_int err = CL_SUCCESS;
  double *acc = &r->st->stage_s[1];
  if (depth == 0 && !r->o->single_camera_rays) { /* 2 packets of 16 camera rays an item */
    CL_CHECK(wl_cl_args(r->k.intersect_camera, 4, WL_ARG(r->b.bvh_nodes),
                        WL_ARG(r->b.bvh_packets), WL_ARG(r->b.paths), WL_ARG(r->b.count_a)));
    const double before = *acc;
    CL_CHECK(render_stage(r, r->k.intersect_camera, (live + 31) / 32, 8, acc));
    r->st->camera_intersect_s += *acc - before;
  } else {
    if (r->o->sample_closest)
      CL_CHECK(render_sample_queue(r, r->o->sample_closest, render_queue(r, c), live,
                                   (wl_u32)r->tile));
    CL_CHECK(bind_intersect(r, c));
    CL_CHECK(render_stage(r, r->k.intersect, (live + r->rpi - 1) / r->rpi, r->local_trace, acc));
  }
fail:
  return err;
}

/* One bounce of the live paths in queue c: intersect, shade (survivors to queue c ^ 1,
 * shadow rays queued), shadow rays; *live becomes the survivors' count. */
static cl_int bounce(wl_renderer *r, int depth, wl_u32 *live) {
  cl_int err = CL_SUCCESS;
  cl_command_queue q = r->cl->queue;
  wl_render_stats *st = r->st;
  const int c = depth & 1;
  const wl_u32 zero = 0;
  wl_u32 shadows, next;
  if (depth < WL_STATS_DEPTHS) st->rays_at_depth[depth] += *live;
  st->rays_closest += *live;
  CL_CHECK(clEnqueueWriteBuffer(q, render_count(r, c ^ 1), CL_TRUE, 0, sizeof zero, &zero, 0,
                                NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.shadow_count, CL_TRUE, 0, sizeof zero, &zero, 0, NULL,
                                NULL));
  CL_CHECK(intersect(r, depth, c, *live));
  CL_CHECK(bind_shade(r, c));
  CL_CHECK(render_stage(r, r->k.shade, *live, r->local, &st->stage_s[2]));
  CL_CHECK(clEnqueueReadBuffer(q, r->b.shadow_count, CL_TRUE, 0, sizeof shadows, &shadows, 0,
                               NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(q, render_count(r, c ^ 1), CL_TRUE, 0, sizeof next, &next, 0,
                               NULL, NULL));
  st->rays_shadow += shadows;
  if (r->o->sample_shadow) CL_CHECK(render_sample_shadows(r, r->o->sample_shadow, shadows));
  CL_CHECK(render_stage(r, r->k.shadow, (shadows + r->shadow_rpi - 1) / r->shadow_rpi,
                        r->local_trace, &st->stage_s[3]));
  *live = next;
fail:
  return err;
}

cl_int camera_tile(wl_renderer *r, int pass, size_t first, wl_u32 n) {
  cl_int err = CL_SUCCESS;
  cl_command_queue q = r->cl->queue;
  r->fp.pass = (wl_u32)pass;
  r->fp.first_pixel = (wl_u32)first;
  r->fp.num_pixels = n;
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.frame_params, CL_TRUE, 0, sizeof r->fp, &r->fp, 0, NULL,
                                NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.count_a, CL_TRUE, 0, sizeof n, &n, 0, NULL, NULL));
  CL_CHECK(render_stage(r, r->k.generate, n, r->local, &r->st->stage_s[0]));
  r->st->paths += n;
  wl_u32 live = n;
  for (int depth = 0; live > 0; ++depth) CL_CHECK(bounce(r, depth, &live));
  if (r->caps.gathers) CL_CHECK(sppm_gather_tile(r, n));
  CL_CHECK(render_stage(r, r->k.accumulate, n, r->local, &r->st->stage_s[4]));
fail:
  return err;
}
