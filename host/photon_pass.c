/* photon_pass.c: the photon stage (pm, sppm): photons emitted in batches, traced through
 * the ray queues bounce by bounce, staged at fixed slots and compacted into the maps in slot
 * order (kernels/photon_trace.cl), so a map is the same on every run; then its kd-tree
 * (host/kdtree.c). The caustic map's photons are aimed at the specular objects' box.
 *
 * Also the photon-map dumps of pathtrace.h (wl_trace_photon_maps*, wl_trace_photon_rays):
 * they open a renderer and run this stage alone. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "compact.h"
#include "lightmesh.h"
#include "render.h"
#include "wl_log.h"

#define WL_PM_MAX_STORED (1u << 27) /* photons in one store: 4 GiB */

int photon_store_id(int m) {
  static const int ids[3] = {WL_BUF_global_map, WL_BUF_caustic_map, WL_BUF_volume_map};
  return ids[m];
}

/* Doubling keeps the number of copies logarithmic; past the memory budget it takes only what
 * is needed. */
cl_int photon_reserve(wl_renderer *r, int m, uint64_t need, uint32_t keep) {
  cl_int err = CL_SUCCESS;
  wl_cl *cl = r->cl;
  const int id = photon_store_id(m);
  cl_mem nb = NULL;
  if (need <= r->cap[m] && r->b.all[id]) return CL_SUCCESS;
  if (need > WL_PM_MAX_STORED) {
    wl_logf("photon map would exceed %u photons (%.1f GiB); lower integrator.*_photons",
            (unsigned)WL_PM_MAX_STORED,
            (double)WL_PM_MAX_STORED * sizeof(wl_photon) / 1073741824.0);
    return WL_ERR_NOMEM;
  }
  uint64_t cap = r->cap[m] ? r->cap[m] : 1024;
  while (cap < need) cap *= 2;
  if (cap > WL_PM_MAX_STORED) cap = WL_PM_MAX_STORED;
  if (cl->device_bytes + cap * sizeof(wl_photon) > wl_cl_budget(cl)) cap = need;
  const size_t bytes = (size_t)cap * sizeof(wl_photon);
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, bytes, NULL, &nb));
  if (keep && r->b.all[id])
    CL_CHECK(clEnqueueCopyBuffer(cl->queue, r->b.all[id], nb, 0, 0,
                                 (size_t)keep * sizeof(wl_photon), 0, NULL, NULL));
  CL_CHECK(clFinish(cl->queue));
  wl_cl_release(cl, &r->b.all[id], r->b.bytes[id]);
  r->b.all[id] = nb;
  nb = NULL;
  r->b.bytes[id] = bytes;
  r->cap[m] = (uint32_t)cap;
fail:
  if (nb) clReleaseMemObject(nb);
  return err;
}

/* Appends the staged photons of the batch's npaths paths whose flags meet keep to store m
 * (*stored photons so far) in (path, k) order. scratch: one entry per WL_PH_CHUNK paths. */
static cl_int compact_staging(wl_renderer *r, int m, cl_uint keep, cl_uint npaths,
                              cl_uint *scratch, uint32_t *stored) {
  cl_int err = CL_SUCCESS;
  const cl_uint nchunks = (npaths + WL_PH_CHUNK - 1) / WL_PH_CHUNK, base = *stored;
  const cl_uint stride = r->pp.stride;
  wl_buffers *b = &r->b;
  uint64_t add = 0;
  CL_CHECK(wl_cl_args(r->k.ph_count_staged, 6, WL_ARG(b->photon_staging),
                      WL_ARG(b->photon_path_counts), WL_ARG(npaths), WL_ARG(stride),
                      WL_ARG(keep), WL_ARG(b->photon_chunks)));
  CL_CHECK(wl_compact_offsets(r->cl, r->k.ph_count_staged, nchunks, r->local, b->photon_chunks,
                              scratch, &add));
  if (add == 0) return CL_SUCCESS;
  CL_CHECK(photon_reserve(r, m, (uint64_t)base + add, base));
  const cl_mem store = b->all[photon_store_id(m)];
  CL_CHECK(wl_cl_args(r->k.ph_compact_staged, 8, WL_ARG(b->photon_staging),
                      WL_ARG(b->photon_path_counts), WL_ARG(npaths), WL_ARG(stride),
                      WL_ARG(keep), WL_ARG(b->photon_chunks), WL_ARG(store), WL_ARG(base)));
  CL_CHECK(wl_cl_run1d(r->cl, r->k.ph_compact_staged, nchunks, r->local));
  CL_CHECK(clFinish(r->cl->queue));
  *stored = base + (uint32_t)add;
fail:
  return err;
}

/* The caustic map's photon count n counts the photons aimed at the specular objects: only
 * those whose first ray meets their box are traced (kernels/photon_trace.cl ph_aimed). A pilot batch of
 * WL_PM_PILOT photons, drawn with random numbers of their own (pass WL_PM_PILOT_PASS), measures
 * the share a that meets it, and the map draws *total = n / a of them, so that about n are
 * traced; each carries power / *total, which keeps the map unbiased for any a. At most
 * WL_PM_AIM_MAX n are drawn (a light that barely sees the specular objects then gets fewer
 * than n), and n when none of the pilot meets the box. */
#define WL_PM_PILOT 65536u
#define WL_PM_PILOT_PASS 0xffffffffu
#define WL_PM_AIM_MAX 64.0
static cl_int aim_total(wl_renderer *r, uint32_t n, uint32_t *total, double *share) {
  cl_int err = CL_SUCCESS;
  cl_command_queue q = r->cl->queue;
  const wl_u32 zero = 0;
  wl_u32 live = 0;
  r->pp.first = 0;
  r->pp.count = r->pp.total = WL_PM_PILOT;
  r->pp.pass = WL_PM_PILOT_PASS;
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.photon_params, CL_TRUE, 0, sizeof r->pp, &r->pp, 0,
                                NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.count_a, CL_TRUE, 0, sizeof zero, &zero, 0, NULL, NULL));
  CL_CHECK(wl_cl_run1d(r->cl, r->k.ph_emit, WL_PM_PILOT, r->local));
  CL_CHECK(clEnqueueReadBuffer(q, r->b.count_a, CL_TRUE, 0, sizeof live, &live, 0, NULL, NULL));
  *share = (double)live / WL_PM_PILOT;
  double t = live ? ceil((double)n / *share) : (double)n;
  if (t > WL_PM_AIM_MAX * n) t = WL_PM_AIM_MAX * n;
  if (t > (double)UINT32_MAX) t = (double)UINT32_MAX;
  *total = (uint32_t)t;
fail:
  return err;
}

/* ph_emit's arguments (the same for every batch of a map). */
static cl_int bind_emit(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  wl_buffers *b = &r->b;
  CL_CHECK(wl_cl_args_at(r->k.ph_emit, 0, !r->feat.textures, 9, WL_ARG(b->frame_params),
                         WL_ARG(b->photon_params), WL_ARG(b->lights), WL_ARG(b->light_cdf),
                         WL_ARG(b->paths), WL_ARG(b->queue_a), WL_ARG(b->count_a),
                         WL_ARG(b->triangles), WL_ARG(b->materials)));
  CL_CHECK(bind_media_textures(r, r->k.ph_emit, 9, 0));
fail:
  return err;
}

/* ph_interact on queue c: its survivors go to queue c ^ 1, its photons to the staging slots. */
static cl_int bind_interact(wl_renderer *r, int c) {
  cl_int err = CL_SUCCESS;
  wl_buffers *b = &r->b;
  const cl_mem q = render_queue(r, c), n = render_count(r, c);
  const cl_mem q2 = render_queue(r, c ^ 1), n2 = render_count(r, c ^ 1);
  const int media = r->feat.media, lm = r->feat.light_mesh; /* photons of pm and sppm cross
                                                                media */
  CL_CHECK(wl_cl_args_at(r->k.ph_interact, 0,
                         !r->feat.textures && !media && !lm && !r->caps.beams, 13,
                         WL_ARG(b->frame_params), WL_ARG(b->photon_params),
                         WL_ARG(b->triangles), WL_ARG(b->positions), WL_ARG(b->normals),
                         WL_ARG(b->materials), WL_ARG(b->paths), WL_ARG(q), WL_ARG(n),
                         WL_ARG(q2), WL_ARG(n2), WL_ARG(b->photon_staging),
                         WL_ARG(b->photon_path_counts)));
  int next = 13;
  if (r->caps.beams) { /* the pass's beam store (beam_pass.c) */
    CL_CHECK(beams_bind_trace(r, r->k.ph_interact, next));
    next += 4;
  }
  if (lm) CL_CHECK(lightmesh_bind_photons(r, r->k.ph_interact, next++,
                                          !r->feat.textures && !media));
  CL_CHECK(bind_media_textures(r, r->k.ph_interact, next, media));
fail:
  return err;
}

/* One batch: n photons from `first` emitted, traced bounce by bounce, staged. */
static cl_int trace_batch(wl_renderer *r, int m, uint64_t first, uint32_t n) {
  cl_int err = CL_SUCCESS;
  cl_command_queue q = r->cl->queue;
  wl_render_stats *st = r->st;
  const wl_u32 zero = 0;
  r->pp.first = (uint32_t)first;
  r->pp.count = n;
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.photon_params, CL_TRUE, 0, sizeof r->pp, &r->pp, 0,
                                NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.count_a, CL_TRUE, 0, sizeof zero, &zero, 0, NULL, NULL));
  double ts = wl_now();
  CL_CHECK(clEnqueueFillBuffer(q, r->b.photon_path_counts, &zero, sizeof zero, 0,
                               (size_t)n * sizeof zero, 0, NULL, NULL));
  CL_CHECK(wl_cl_run1d(r->cl, r->k.ph_emit, n, r->local));
  wl_u32 live;
  CL_CHECK(clEnqueueReadBuffer(q, r->b.count_a, CL_TRUE, 0, sizeof live, &live, 0, NULL, NULL));
  st->photon_stage_s[0] += wl_now() - ts;
  st->photons_emitted[m] += n;
  st->photons_traced[m] += live;
  for (int depth = 0; live > 0; ++depth) {
    const int c = depth & 1;
    CL_CHECK(clEnqueueWriteBuffer(q, render_count(r, c ^ 1), CL_TRUE, 0, sizeof zero, &zero,
                                  0, NULL, NULL));
    CL_CHECK(bind_intersect(r, c));
    if (r->rays) CL_CHECK(render_sample_queue(r, r->rays, render_queue(r, c), live, n));
    ts = wl_now();
    CL_CHECK(wl_cl_run1d(r->cl, r->k.intersect, (live + r->rpi - 1) / r->rpi, r->local_trace));
    CL_CHECK(clFinish(q));
    st->photon_stage_s[1] += wl_now() - ts;
    ts = wl_now();
    CL_CHECK(bind_interact(r, c));
    CL_CHECK(wl_cl_run1d(r->cl, r->k.ph_interact, live, r->local));
    CL_CHECK(clEnqueueReadBuffer(q, render_count(r, c ^ 1), CL_TRUE, 0, sizeof live, &live, 0,
                                 NULL, NULL));
    st->photon_stage_s[2] += wl_now() - ts;
  }
fail:
  return err;
}

/* For the caustic map, about `total` are aimed at the specular objects (aim_total). */
cl_int photon_trace_map(wl_renderer *r, int m, uint32_t type, uint32_t total, uint32_t pass) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  const double t0 = wl_now();
  uint32_t stored = 0;
  const uint32_t stride = r->pp.max_depth;
  const size_t batch = photon_batch(r->batch, stride);
  cl_uint *scratch = malloc(((batch + WL_PH_CHUNK - 1) / WL_PH_CHUNK) * sizeof *scratch);
  if (!scratch) return WL_ERR_NOMEM;
  r->count[m] = 0;
  r->pp.map = type;
  r->pp.stride = stride;
  CL_CHECK(bind_emit(r));
  /* room for about the photons asked for (one per traced photon) from the start: growing a
   * map of millions from 1024 by doubling cost a dozen fresh buffers and copies */
  if (total > 0) CL_CHECK(photon_reserve(r, m, total, 0));
  if (type == WL_PMAP_CAUSTIC && total > 0)
    CL_CHECK(aim_total(r, total, &total, &st->caustic_aim_share));
  r->pp.total = total;
  r->pp.pass = pass;
  for (uint64_t first = 0; first < total; first += batch) {
    uint32_t n = (uint32_t)((uint64_t)total - first < batch ? (uint64_t)total - first : batch);
    CL_CHECK(trace_batch(r, m, first, n));
    if (r->caps.beams) CL_CHECK(beams_collect_batch(r, (uint32_t)first, n));
    const double ts = wl_now();
    /* staging -> map in slot order (surface photons), and -> the volume map */
    CL_CHECK(compact_staging(r, m, WL_PHF_ANY, n, scratch, &stored));
    if (r->caps.volume_photons)
      CL_CHECK(compact_staging(r, 2, WL_PHF_VOLUME, n, scratch, &r->count[2]));
    st->photon_stage_s[3] += wl_now() - ts;
  }
  r->count[m] = stored;
  st->photons_stored[m] += stored;
  st->photon_s += wl_now() - t0;
  if (stored > 0) {
    double ms = 0;
    CL_CHECK(wl_kdtree_build(r->cl, &r->kd, r->b.all[photon_store_id(m)], stored, &ms));
    st->kdtree_ms += ms;
  } else {
    CL_CHECK(photon_reserve(r, m, 1, 0)); /* a valid (empty) buffer for the kernels */
  }
fail:
  free(scratch);
  return err;
}

cl_int photon_maps(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  const int lit = s->num_lights > 0;
  r->count[2] = 0;
  if (s->pm.global_photons > 0 && lit)
    CL_CHECK(photon_trace_map(r, 0, WL_PMAP_GLOBAL, s->pm.global_photons, 0));
  else
    CL_CHECK(photon_reserve(r, 0, 1, 0));
  if (r->feat.caustic_map && lit)
    CL_CHECK(photon_trace_map(r, 1, WL_PMAP_CAUSTIC, s->pm.caustic_photons, 0));
  else
    CL_CHECK(photon_reserve(r, 1, 1, 0));
  if (r->count[2] > 0) {
    double ms = 0;
    CL_CHECK(wl_kdtree_build(r->cl, &r->kd, r->b.volume_map, r->count[2], &ms));
    r->st->kdtree_ms += ms;
    r->st->volume_kdtree_ms = ms;
  } else {
    CL_CHECK(photon_reserve(r, 2, 1, 0));
  }
  r->st->volume_photons = r->count[2];
fail:
  return err;
}

/* Opens a renderer for s, traces its photon maps (pm only) and, with maps, reads them back
 * (malloc'd; an absent map has count 0). */
static cl_int trace_only(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                         wl_ray_sample *rays, wl_photon *maps[3], uint32_t counts[3],
                         wl_render_stats *st) {
  wl_renderer r;
  cl_int err = render_open(&r, cl, s, o, NULL, st);
  if (err == CL_SUCCESS && !r.caps.maps_once) {
    wl_logf("%s: photon maps need integrator.type \"pm\"", s->path);
    err = WL_ERR_SCENE;
  }
  r.rays = rays;
  if (err == CL_SUCCESS) err = photon_maps(&r);
  for (int m = 0; maps && m < 3 && err == CL_SUCCESS; ++m) {
    counts[m] = m < 2 || r.caps.volume_photons ? r.count[m] : 0;
    if (!(maps[m] = malloc((r.count[m] ? r.count[m] : 1) * sizeof(wl_photon))))
      err = WL_ERR_NOMEM;
    else if (counts[m])
      err = clEnqueueReadBuffer(cl->queue, r.b.all[photon_store_id(m)], CL_TRUE, 0,
                                r.count[m] * sizeof(wl_photon), maps[m], 0, NULL, NULL);
    if (err != CL_SUCCESS) wl_cl_report(__FILE__, __LINE__, "reading the photon maps", err);
  }
  if (r.cl) render_note_buffers(&r);
  render_close(&r);
  return err;
}

cl_int wl_trace_photon_maps3(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                             wl_photon *maps[3], uint32_t counts[3], wl_render_stats *st) {
  for (int m = 0; m < 3; ++m) maps[m] = NULL, counts[m] = 0;
  cl_int err = trace_only(cl, s, o, NULL, maps, counts, st);
  if (err != CL_SUCCESS)
    for (int m = 0; m < 3; ++m) free(maps[m]), maps[m] = NULL, counts[m] = 0;
  return err;
}

cl_int wl_trace_photon_rays(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                            uint32_t share, wl_ray **rays, size_t *n, wl_render_stats *st) {
  wl_ray_sample d = {share ? share : 1, NULL, 0, 0};
  cl_int err = trace_only(cl, s, o, &d, NULL, NULL, st);
  if (err != CL_SUCCESS) {
    free(d.rays);
    d.rays = NULL;
    d.n = 0;
  }
  *rays = d.rays;
  *n = d.n;
  return err;
}

cl_int wl_trace_photon_maps(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                            wl_photon **global, uint32_t *n_global, wl_photon **caustic,
                            uint32_t *n_caustic, wl_render_stats *st) {
  wl_photon *maps[3];
  uint32_t counts[3];
  cl_int err = wl_trace_photon_maps3(cl, s, o, maps, counts, st);
  free(maps[2]);
  *global = maps[0], *n_global = counts[0];
  *caustic = maps[1], *n_caustic = counts[1];
  return err;
}
