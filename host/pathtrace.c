/* pathtrace.c: see pathtrace.h. The loop mirrors pbrt-v4's wavefront Render():
 * generate -> (intersect -> shade -> shadow)* -> accumulate, per pass and tile. */
#include "pathtrace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "compare.h"
#include "kdtree.h"
#include "progress.h"
#include "texture.h"

const char *const wl_stage_names[5] = {"generate", "intersect", "shade", "shadow",
                                       "accumulate"};

const char *const wl_stop_names[4] = {"spp", "time", "target_error", "interrupted"};

const char *const wl_buffer_names[WL_NUM_BUFFERS] = {
    "frame_params", "bvh_nodes", "bvh_packets", "triangles", "positions", "normals",
    "materials", "lights", "light_cdf", "prim_light", "paths", "queue_a", "queue_b",
    "count_a", "count_b", "shadow_rays", "shadow_count", "film", "counters", "film_odd",
    "photon_params", "global_map", "caustic_map", "store_count", "visible_points",
    "sppm_stats", "sppm_radius", "global_irradiance", "caustic_irradiance", "uvs", "textures",
    "tex_images", "texels", "photon_staging", "photon_chunks", "volume_map", "media",
    "photon_path_counts"};

typedef struct {
  cl_mem fp, nodes, packets, tris, pos, nrm, materials, lights, cdf, prim_light;
  cl_mem paths, q[2], count[2], shadows, shadow_count, film, stats, film_odd;
  cl_mem pp, map[3], store_count, vps, sppm_stats, sppm_radius, irr[2];
  cl_mem uvs, texs, staging, chunks, media, nstored;
  cl_mem tex_images, texels; /* borrowed from the texture set, which releases them */
  int textures;              /* the kernels take the 4 texture arguments last */
  size_t bytes[WL_NUM_BUFFERS];
} pt_buffers;

/* The texture arguments, last in the kernels that shade surfaces (surface.h). */
static cl_int pt_tex_args(cl_kernel k, int first, const pt_buffers *b) {
  if (!b->textures) return CL_SUCCESS;
  return wl_cl_args_at(k, first, 1, 4, WL_ARG(b->uvs), WL_ARG(b->texs), WL_ARG(b->tex_images),
                       WL_ARG(b->texels));
}

/* The media argument (surface.h: PT_MED_PARAMS) at index first, then the texture arguments;
 * a scene without media has neither. */
static cl_int pt_med_tex_args(cl_kernel k, int first, const pt_buffers *b, int media) {
  cl_int err = CL_SUCCESS;
  if (media) {
    if ((err = wl_cl_args_at(k, first, !b->textures, 1, WL_ARG(b->media)))) return err;
    ++first;
  }
  return pt_tex_args(k, first, b);
}

/* The photon stage's kernels and state (pm, sppm). */
#define WL_PM_MAX_STORED (1u << 27) /* photons in one store: 4 GiB */
#define WL_PM_BATCH ((size_t)1 << 18) /* photon paths per batch, at least */

typedef struct {
  cl_kernel emit, interact, gather, precompute, count_k, compact, count_st, compact_st;
  wl_kdtree kd;
  wl_photon_params pp;
  uint32_t count[3];  /* photons stored in map[0], map[1], map[2] (volume) */
  uint32_t cap[3];    /* their capacity (photons) */
  int media;          /* volume photons are compacted into map[2] too */
} pm_state;

/* wl_trace_photon_maps's output: the maps read back instead of rendering; with ray_share
 * (wl_trace_photon_rays) also the rays pm_trace_map casts. */
typedef struct {
  wl_photon *map[3];
  uint32_t count[3];
  uint32_t ray_share; /* 0: no rays; else 1 block in ray_share of every cast queue */
  wl_ray *rays;
  size_t nrays, cap_rays;
} pm_dump;

/* Buffer slot (pt_buffers.bytes) of photon store m. */
static int pm_slot(int m) { return m < 2 ? 21 + m : 35; }

static cl_int camera_params(const wl_scene *s, wl_frame_params *fp) {
  const double *p = s->camera.position, *l = s->camera.look_at, *up = s->camera.up;
  double w[3] = {l[0] - p[0], l[1] - p[1], l[2] - p[2]};
  double wl = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (!(wl > 0)) return WL_ERR_SCENE;
  for (int i = 0; i < 3; ++i) w[i] /= wl;
  double r[3] = {w[1] * up[2] - w[2] * up[1], w[2] * up[0] - w[0] * up[2],
                 w[0] * up[1] - w[1] * up[0]};
  double rl = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  if (!(rl > 1e-12)) return WL_ERR_SCENE;
  for (int i = 0; i < 3; ++i) r[i] /= rl;
  double v[3] = {r[1] * w[2] - r[2] * w[1], r[2] * w[0] - r[0] * w[2], r[0] * w[1] - r[1] * w[0]};
  double th = tan(0.5 * s->camera.fov_deg * 3.14159265358979323846 / 180.0);
  double aspect = (double)s->width / (double)s->height;
  for (int i = 0; i < 3; ++i) {
    fp->cam_pos.s[i] = (float)p[i];
    fp->cam_w.s[i] = (float)w[i];
    fp->cam_u.s[i] = (float)(r[i] * th * aspect);
    fp->cam_v.s[i] = (float)(v[i] * th);
  }
  return CL_SUCCESS;
}

/* cdf over light power, last entry exactly 1. */
static float *light_cdf(const wl_scene *s, float *total) {
  float *c = malloc((s->num_lights ? s->num_lights : 1) * sizeof *c);
  if (!c) return NULL;
  double sum = 0, acc = 0;
  for (size_t i = 0; i < s->num_lights; ++i) sum += s->lights[i].power;
  for (size_t i = 0; i < s->num_lights; ++i) {
    acc += s->lights[i].power;
    c[i] = sum > 0 ? (float)(acc / sum) : (float)(i + 1) / (float)s->num_lights;
  }
  if (s->num_lights) c[s->num_lights - 1] = 1.0f;
  else c[0] = 1.0f;
  *total = (float)sum;
  return c;
}

static void release_all(wl_cl *cl, pt_buffers *b) {
  cl_mem none = NULL;
  cl_mem *m[] = {&b->fp, &b->nodes, &b->packets, &b->tris, &b->pos, &b->nrm, &b->materials,
                 &b->lights, &b->cdf, &b->prim_light, &b->paths, &b->q[0], &b->q[1],
                 &b->count[0], &b->count[1], &b->shadows, &b->shadow_count, &b->film,
                 &b->stats, &b->film_odd, &b->pp, &b->map[0], &b->map[1], &b->store_count,
                 &b->vps, &b->sppm_stats, &b->sppm_radius, &b->irr[0], &b->irr[1], &b->uvs,
                 &b->texs, &none, &none, &b->staging, &b->chunks, &b->map[2],
                 &b->media, &b->nstored}; /* 31, 32: the texture set's, released with it */
  for (size_t i = 0; i < sizeof m / sizeof m[0]; ++i) wl_cl_release(cl, m[i], b->bytes[i]);
}

#define PT_BUF(slot, field, flags, size, host)                                               \
  do {                                                                                      \
    b.bytes[slot] = (size);                                                                 \
    CL_CHECK(wl_cl_buffer(cl, (flags), b.bytes[slot], (host), &b.field));                   \
  } while (0)

static cl_int run_stage(wl_cl *cl, cl_kernel k, size_t n, size_t local, double *acc) {
  cl_int err = CL_SUCCESS;
  double t0 = wl_now();
  CL_CHECK(wl_cl_run1d(cl, k, n, local));
  CL_CHECK(clFinish(cl->queue));
  *acc += wl_now() - t0;
fail:
  return err;
}

/* Reads both films into film and odd (npix float4 each) and returns the half-buffer estimate
 * of the full film's relMSE (compare.h), -1 when a half is still empty. */
static cl_int pt_estimate(wl_cl *cl, const pt_buffers *b, size_t npix, cl_float4 *film,
                          cl_float4 *odd, double *est) {
  cl_int err = CL_SUCCESS;
  CL_CHECK(clEnqueueReadBuffer(cl->queue, b->film, CL_TRUE, 0, npix * sizeof *film, film, 0,
                               NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, b->film_odd, CL_TRUE, 0, npix * sizeof *odd, odd, 0,
                               NULL, NULL));
  *est = wl_compare_half_estimate_films((const float *)film, (const float *)odd, npix);
fail:
  return err;
}

/* Grows photon store m (slot 21 + m) to hold at least need photons, keeping the first
 * `keep`. Doubling keeps the number of copies logarithmic. */
static cl_int pm_reserve(wl_cl *cl, pt_buffers *b, pm_state *ps, int m, uint64_t need,
                         uint32_t keep) {
  cl_int err = CL_SUCCESS;
  cl_mem nb = NULL;
  if (need <= ps->cap[m] && b->map[m]) return CL_SUCCESS;
  if (need > WL_PM_MAX_STORED) {
    fprintf(stderr, "waterlight: photon map would exceed %u photons (%.1f GiB); lower "
            "integrator.*_photons\n", (unsigned)WL_PM_MAX_STORED,
            (double)WL_PM_MAX_STORED * sizeof(wl_photon) / 1073741824.0);
    return WL_ERR_NOMEM;
  }
  uint64_t cap = ps->cap[m] ? ps->cap[m] : 1024;
  while (cap < need) cap *= 2;
  if (cap > WL_PM_MAX_STORED) cap = WL_PM_MAX_STORED;
  { /* doubling past the memory budget: take only what is needed */
    size_t budget = wl_cl_budget(cl), used = cl->device_bytes;
    if (used + cap * sizeof(wl_photon) > budget) cap = need;
  }
  size_t bytes = (size_t)cap * sizeof(wl_photon);
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, bytes, NULL, &nb));
  if (keep && b->map[m])
    CL_CHECK(clEnqueueCopyBuffer(cl->queue, b->map[m], nb, 0, 0, (size_t)keep * sizeof(wl_photon),
                                 0, NULL, NULL));
  CL_CHECK(clFinish(cl->queue));
  wl_cl_release(cl, &b->map[m], b->bytes[pm_slot(m)]);
  b->map[m] = nb;
  nb = NULL;
  b->bytes[pm_slot(m)] = bytes;
  ps->cap[m] = (uint32_t)cap;
fail:
  if (nb) clReleaseMemObject(nb);
  return err;
}

/* Photon paths per batch: the staging buffer holds batch * stride photons, at most
 * WL_PM_STAGING_SLOTS (64 MiB), and the ray buffers hold `tile` paths. */
#define WL_PM_STAGING_SLOTS ((size_t)1 << 21)
static size_t pm_batch(size_t tile, uint32_t stride) {
  size_t b = WL_PM_STAGING_SLOTS / (stride ? stride : 1);
  if (b < 256) b = 256;
  return b < tile ? b : tile;
}

/* Appends the staged photons of the batch's npaths paths whose flags meet keep to store m
 * (*stored photons so far) in (path, k) order: chunk counts, a prefix sum here, the scatter.
 * counts: scratch of one entry per WL_PH_CHUNK paths. */
static cl_int pm_compact_staging(wl_cl *cl, pt_buffers *b, pm_state *ps, int m, cl_uint keep,
                                 cl_uint npaths, cl_uint *counts, size_t local,
                                 uint32_t *stored) {
  cl_int err = CL_SUCCESS;
  const cl_uint nchunks = (npaths + WL_PH_CHUNK - 1) / WL_PH_CHUNK, base = *stored;
  const cl_uint stride = ps->pp.stride;
  CL_CHECK(wl_cl_args(ps->count_st, 6, WL_ARG(b->staging), WL_ARG(b->nstored), WL_ARG(npaths),
                      WL_ARG(stride), WL_ARG(keep), WL_ARG(b->chunks)));
  CL_CHECK(wl_cl_run1d(cl, ps->count_st, nchunks, local));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, b->chunks, CL_TRUE, 0, nchunks * sizeof *counts,
                               counts, 0, NULL, NULL));
  uint64_t add = 0;
  for (cl_uint k = 0; k < nchunks; ++k) {
    cl_uint v = counts[k];
    counts[k] = (cl_uint)add;
    add += v;
  }
  if (add == 0) return CL_SUCCESS;
  CL_CHECK(pm_reserve(cl, b, ps, m, (uint64_t)base + add, base));
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, b->chunks, CL_TRUE, 0, nchunks * sizeof *counts,
                                counts, 0, NULL, NULL));
  CL_CHECK(wl_cl_args(ps->compact_st, 8, WL_ARG(b->staging), WL_ARG(b->nstored),
                      WL_ARG(npaths), WL_ARG(stride), WL_ARG(keep), WL_ARG(b->chunks),
                      WL_ARG(b->map[m]), WL_ARG(base)));
  CL_CHECK(wl_cl_run1d(cl, ps->compact_st, nchunks, local));
  CL_CHECK(clFinish(cl->queue));
  *stored = base + (uint32_t)add;
fail:
  return err;
}

/* The caustic map's photon count n counts the photons aimed at the specular objects: only
 * those whose first ray meets their box are traced (photon_trace.h ph_aimed). A pilot batch of
 * WL_PM_PILOT photons, drawn with random numbers of their own (pass WL_PM_PILOT_PASS), measures
 * the share a that meets it, and the map draws *total = n / a of them, so that about n are
 * traced; each carries power / *total, which keeps the map unbiased for any a. At most
 * WL_PM_AIM_MAX n are drawn (a light that barely sees the specular objects then gets fewer
 * than n), and n when none of the pilot meets the box. */
#define WL_PM_PILOT 65536u
#define WL_PM_PILOT_PASS 0xffffffffu
#define WL_PM_AIM_MAX 64.0
static cl_int pm_aim_total(wl_cl *cl, pt_buffers *b, pm_state *ps, uint32_t n, size_t local,
                           uint32_t *total, double *share) {
  cl_int err = CL_SUCCESS;
  const wl_u32 zero = 0;
  wl_u32 live = 0;
  ps->pp.first = 0;
  ps->pp.count = ps->pp.total = WL_PM_PILOT;
  ps->pp.pass = WL_PM_PILOT_PASS;
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, b->pp, CL_TRUE, 0, sizeof ps->pp, &ps->pp, 0, NULL,
                                NULL));
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, b->count[0], CL_TRUE, 0, sizeof zero, &zero, 0, NULL,
                                NULL));
  CL_CHECK(wl_cl_run1d(cl, ps->emit, WL_PM_PILOT, local));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, b->count[0], CL_TRUE, 0, sizeof live, &live, 0, NULL,
                               NULL));
  *share = (double)live / WL_PM_PILOT;
  double t = live ? ceil((double)n / *share) : (double)n;
  if (t > WL_PM_AIM_MAX * n) t = WL_PM_AIM_MAX * n;
  if (t > (double)UINT32_MAX) t = (double)UINT32_MAX;
  *total = (uint32_t)t;
fail:
  return err;
}

/* Appends the rays queued in q (live entries; origin, direction, tmax = INF) that lie in
 * every ray_share-th block of WL_PM_RAY_BLOCK entries (blocks 0, share, 2 share, ...) to
 * d->rays, in queue order: each block is as coherent as the queue that pt_intersect sees,
 * and the blocks spread over all of it (and so over the batch's whole stretch of the
 * emission curve). Queue entries index the batch's npaths paths; another is an internal
 * error. */
#define WL_PM_RAY_BLOCK 1024u
static cl_int pm_sample_rays(wl_cl *cl, pt_buffers *b, cl_mem q, uint32_t live,
                             uint32_t npaths, pm_dump *d) {
  cl_int err = CL_SUCCESS;
  cl_uint *idx = NULL;
  wl_path *p = NULL;
  const size_t stride = (size_t)WL_PM_RAY_BLOCK * d->ray_share;
  size_t take = 0;
  for (size_t j = 0; j < live; j += stride)
    take += live - j < WL_PM_RAY_BLOCK ? live - j : WL_PM_RAY_BLOCK;
  if (take == 0) return CL_SUCCESS;
  if (d->nrays + take > d->cap_rays) {
    size_t cap = 2 * (d->nrays + take);
    wl_ray *r = realloc(d->rays, cap * sizeof *r);
    if (!r) return WL_ERR_NOMEM;
    d->rays = r;
    d->cap_rays = cap;
  }
  idx = malloc(live * sizeof *idx);
  p = malloc(npaths * sizeof *p); /* the batch's paths */
  if (!idx || !p) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(clEnqueueReadBuffer(cl->queue, q, CL_TRUE, 0, live * sizeof *idx, idx, 0, NULL,
                               NULL));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, b->paths, CL_TRUE, 0, npaths * sizeof *p, p, 0, NULL,
                               NULL));
  for (size_t j = 0; j < live; ++j) {
    if ((j / WL_PM_RAY_BLOCK) % d->ray_share) continue;
    if (idx[j] >= npaths) {
      char what[96];
      snprintf(what, sizeof what, "photon queue entry %u of %u paths", idx[j], npaths);
      err = WL_ERR_INTERNAL;
      wl_cl_report(__FILE__, __LINE__, what, err);
      goto fail;
    }
    wl_ray *r = &d->rays[d->nrays++];
    r->org = p[idx[j]].org;
    r->dir = p[idx[j]].dir;
    r->org.s[3] = 0.0f;
    r->dir.s[3] = INFINITY;
  }
fail:
  free(idx);
  free(p);
  return err;
}

/* Traces `total` photons of map type `type` into store m (emptied first) and builds its
 * kd-tree; for the caustic map, about `total` aimed at the specular objects (pm_aim_total).
 * Uses the camera paths' ray buffers (`tile` entries) in batches; each batch stages its
 * photons at fixed slots and compacts them into the map in slot order (photon_trace.h), so the
 * map is the same on every run. */
static cl_int pm_trace_map(wl_cl *cl, pt_buffers *b, pm_state *ps, cl_kernel k_isect,
                           int m, uint32_t type, uint32_t total, uint32_t pass, size_t tile,
                           size_t local, size_t local_trace, size_t rpi, wl_render_stats *st,
                           pm_dump *dump) {
  cl_int err = CL_SUCCESS;
  double t0 = wl_now();
  uint32_t stored = 0;
  const uint32_t stride = ps->pp.max_depth;
  const size_t batch = pm_batch(tile, stride);
  const size_t nchunks_max = (batch + WL_PH_CHUNK - 1) / WL_PH_CHUNK;
  cl_uint *counts = malloc(nchunks_max * sizeof *counts);
  if (!counts) return WL_ERR_NOMEM;
  ps->count[m] = 0;
  ps->pp.map = type;
  ps->pp.stride = stride;
  CL_CHECK(wl_cl_args_at(ps->emit, 0, !b->textures, 9, WL_ARG(b->fp), WL_ARG(b->pp),
                         WL_ARG(b->lights), WL_ARG(b->cdf), WL_ARG(b->paths), WL_ARG(b->q[0]),
                         WL_ARG(b->count[0]), WL_ARG(b->tris), WL_ARG(b->materials)));
  CL_CHECK(pt_tex_args(ps->emit, 9, b));
  /* room for about the photons asked for (one per traced photon) from the start: growing a
   * map of millions from 1024 by doubling cost a dozen fresh buffers and copies */
  if (total > 0) CL_CHECK(pm_reserve(cl, b, ps, m, total, 0));
  if (type == WL_PMAP_CAUSTIC && total > 0)
    CL_CHECK(pm_aim_total(cl, b, ps, total, local, &total, &st->caustic_aim_share));
  ps->pp.total = total;
  ps->pp.pass = pass;
  for (uint64_t first = 0; first < total; first += batch) {
    uint32_t n = (uint32_t)((uint64_t)total - first < batch ? (uint64_t)total - first : batch);
    const wl_u32 zero = 0;
    ps->pp.first = (uint32_t)first;
    ps->pp.count = n;
    CL_CHECK(clEnqueueWriteBuffer(cl->queue, b->pp, CL_TRUE, 0, sizeof ps->pp, &ps->pp, 0, NULL,
                                  NULL));
    CL_CHECK(clEnqueueWriteBuffer(cl->queue, b->count[0], CL_TRUE, 0, sizeof zero, &zero, 0,
                                  NULL, NULL));
    double ts = wl_now();
    CL_CHECK(clEnqueueFillBuffer(cl->queue, b->nstored, &zero, sizeof zero, 0,
                                 (size_t)n * sizeof zero, 0, NULL, NULL));
    CL_CHECK(wl_cl_run1d(cl, ps->emit, n, local));
    wl_u32 live;
    CL_CHECK(clEnqueueReadBuffer(cl->queue, b->count[0], CL_TRUE, 0, sizeof live, &live, 0, NULL,
                                 NULL));
    st->photon_stage_s[0] += wl_now() - ts;
    st->photons_emitted[m] += n;
    st->photons_traced[m] += live;
    for (int depth = 0; live > 0; ++depth) {
      int c = depth & 1;
      CL_CHECK(clEnqueueWriteBuffer(cl->queue, b->count[c ^ 1], CL_TRUE, 0, sizeof zero, &zero,
                                    0, NULL, NULL));
      CL_CHECK(wl_cl_args(k_isect, 5, WL_ARG(b->nodes), WL_ARG(b->packets), WL_ARG(b->paths),
                          WL_ARG(b->q[c]), WL_ARG(b->count[c])));
      if (dump && dump->ray_share) CL_CHECK(pm_sample_rays(cl, b, b->q[c], live, n, dump));
      ts = wl_now();
      CL_CHECK(wl_cl_run1d(cl, k_isect, (live + rpi - 1) / rpi, local_trace));
      CL_CHECK(clFinish(cl->queue));
      st->photon_stage_s[1] += wl_now() - ts;
      ts = wl_now();
      CL_CHECK(wl_cl_args_at(ps->interact, 0, !b->textures && !ps->media, 13, WL_ARG(b->fp), WL_ARG(b->pp),
                             WL_ARG(b->tris), WL_ARG(b->pos), WL_ARG(b->nrm),
                             WL_ARG(b->materials), WL_ARG(b->paths), WL_ARG(b->q[c]),
                             WL_ARG(b->count[c]), WL_ARG(b->q[c ^ 1]), WL_ARG(b->count[c ^ 1]),
                             WL_ARG(b->staging), WL_ARG(b->nstored)));
      CL_CHECK(pt_med_tex_args(ps->interact, 13, b, ps->media));
      CL_CHECK(wl_cl_run1d(cl, ps->interact, live, local));
      CL_CHECK(clEnqueueReadBuffer(cl->queue, b->count[c ^ 1], CL_TRUE, 0, sizeof live, &live, 0,
                                   NULL, NULL));
      st->photon_stage_s[2] += wl_now() - ts;
    }
    ts = wl_now();
    /* staging -> map in slot order (surface photons), and -> the volume map */
    CL_CHECK(pm_compact_staging(cl, b, ps, m, WL_PHF_ANY, n, counts, local, &stored));
    if (ps->media)
      CL_CHECK(pm_compact_staging(cl, b, ps, 2, WL_PHF_VOLUME, n, counts, local,
                                  &ps->count[2]));
    st->photon_stage_s[3] += wl_now() - ts;
  }
  ps->count[m] = stored;
  st->photons_stored[m] += stored;
  st->photon_s += wl_now() - t0;
  if (stored > 0) {
    double ms = 0;
    CL_CHECK(wl_kdtree_build(cl, &ps->kd, b->map[m], stored, &ms));
    st->kdtree_ms += ms;
  } else {
    CL_CHECK(pm_reserve(cl, b, ps, m, 1, 0)); /* a valid (empty) buffer for the kernels */
  }
fail:
  free(counts);
  return err;
}

size_t wl_pm_precompute_items(uint32_t n, cl_uint *sub_level) {
  cl_uint h = 0; /* the last level */
  while ((n >> h) > 1u) ++h;
  cl_uint sub = h + 1u >= WL_PM_PRE_SUB ? h + 1u - WL_PM_PRE_SUB : 0u;
  size_t nsub = (size_t)1 << sub, ntop = nsub - 1;
  *sub_level = sub;
  return nsub + (ntop + WL_PM_PRE_RUN - 1) / WL_PM_PRE_RUN;
}

/* Keeps only the photons of irr[m] (n of them) that hold a precomputed irradiance, in order,
 * and builds their own kd-tree: lookups then search a map a quarter the size with no photon
 * to skip. *n_irr gets their count. */
static cl_int pm_compact_irr(wl_cl *cl, pt_buffers *b, pm_state *ps, int m, cl_uint n,
                             size_t local, cl_uint *n_irr, wl_render_stats *st) {
  cl_int err = CL_SUCCESS;
  const cl_uint nchunks = (n + WL_PH_CHUNK - 1) / WL_PH_CHUNK, keep = WL_PHF_IRR;
  cl_mem cnt = NULL, out = NULL;
  cl_uint *counts = malloc((nchunks ? nchunks : 1) * sizeof *counts);
  *n_irr = 0;
  if (!counts) return WL_ERR_NOMEM;
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, nchunks * sizeof *counts, NULL, &cnt));
  CL_CHECK(wl_cl_args(ps->count_k, 4, WL_ARG(b->irr[m]), WL_ARG(n), WL_ARG(keep), WL_ARG(cnt)));
  CL_CHECK(wl_cl_run1d(cl, ps->count_k, nchunks, local));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, cnt, CL_TRUE, 0, nchunks * sizeof *counts, counts, 0,
                               NULL, NULL));
  cl_uint total = 0;
  for (cl_uint k = 0; k < nchunks; ++k) {
    cl_uint v = counts[k];
    counts[k] = total;
    total += v;
  }
  const cl_uint zero = 0;
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, cnt, CL_TRUE, 0, nchunks * sizeof *counts, counts, 0,
                                NULL, NULL));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, (total ? total : 1) * sizeof(wl_photon), NULL,
                        &out));
  CL_CHECK(wl_cl_args(ps->compact, 6, WL_ARG(b->irr[m]), WL_ARG(n), WL_ARG(keep), WL_ARG(cnt),
                      WL_ARG(out), WL_ARG(zero)));
  CL_CHECK(wl_cl_run1d(cl, ps->compact, nchunks, local));
  CL_CHECK(clFinish(cl->queue));
  wl_cl_release(cl, &b->irr[m], b->bytes[27 + m]);
  b->irr[m] = out;
  b->bytes[27 + m] = (total ? total : 1) * sizeof(wl_photon);
  out = NULL;
  if (total > 0) {
    double ms = 0;
    CL_CHECK(wl_kdtree_build(cl, &ps->kd, b->irr[m], total, &ms));
    st->kdtree_ms += ms;
  }
  *n_irr = total;
fail:
  if (out) wl_cl_release(cl, &out, 0);
  if (cnt) wl_cl_release(cl, &cnt, nchunks * sizeof *counts);
  free(counts);
  return err;
}

static int pm_cmp_float(const void *a, const void *b) {
  float x = *(const float *)a, y = *(const float *)b;
  return (x > y) - (x < y);
}

/* The box where the volume photons are, for the automatic volume radius: per axis from the
 * 1st to the 99th percentile of (a sample of up to 2^16 of) their coordinates, clipped to the
 * scene's bounds (photons that wander off into an unbounded medium do not count), and how
 * many photons lie in it. */
static void pm_volume_box(const wl_photon *vp, uint32_t n, const float smin[3],
                          const float smax[3], double lo[3], double hi[3], uint32_t *inside) {
  enum { SAMPLE = 1 << 16 };
  static float xs[SAMPLE];
  uint32_t step = n > SAMPLE ? n / SAMPLE : 1, m = 0;
  for (int a = 0; a < 3; ++a) {
    m = 0;
    for (uint32_t i = 0; i < n && m < SAMPLE; i += step) xs[m++] = vp[i].pos.s[a];
    qsort(xs, m, sizeof xs[0], pm_cmp_float);
    lo[a] = xs[(size_t)(0.01 * (m - 1))];
    hi[a] = xs[(size_t)(0.99 * (m - 1))];
    if (lo[a] < smin[a]) lo[a] = smin[a];
    if (hi[a] > smax[a]) hi[a] = smax[a];
  }
  *inside = 0;
  for (uint32_t i = 0; i < n; ++i) {
    int in = 1;
    for (int a = 0; a < 3; ++a) in &= vp[i].pos.s[a] >= lo[a] && vp[i].pos.s[a] <= hi[a];
    *inside += (uint32_t)in;
  }
}

/* Device memory a render will allocate (bytes), by kind. Photon maps are an estimate: a global
 * map stores about one photon per emitted photon and bounce (taken as min(max_depth, 4)), a
 * caustic map about one per emitted photon, with up to 2x slack from the store's doubling, a
 * copy for the precomputed irradiance and the kd-tree build's scratch. */
typedef struct {
  double geometry, film, queues, photons, total;
} pt_memory;

static void pt_estimate_memory(const wl_scene *s, const wl_features *f, const wl_bvh *bvh,
                               size_t npix, size_t tile, pt_memory *m) {
  const double nt = (double)s->num_tris, nv = (double)s->num_verts;
  m->geometry = bvh->num_nodes * (double)sizeof(wl_bvh4_node) +
                bvh->num_packets * (double)sizeof(wl_tri4) + nt * (sizeof(wl_tri) + 4.0) +
                nv * 2.0 * sizeof(wl_f4) + (f->textures ? nv * sizeof(cl_float2) : 0.0) +
                s->num_materials * (double)sizeof(wl_material) +
                s->num_lights * (sizeof(wl_light) + 4.0);
  m->film = (double)npix * 2.0 * sizeof(cl_float4);
  double batch = f->photons && tile < WL_PM_BATCH ? (double)WL_PM_BATCH : (double)tile;
  m->queues = batch * (sizeof(wl_path) + 8.0) + (double)tile * sizeof(wl_shadow);
  m->photons = 0;
  if (f->integrator == WL_INTEGRATOR_PM) {
    double d = s->max_depth < 4 ? s->max_depth : 4;
    double n[2] = {(double)s->pm.global_photons * d,
                   f->caustic_map ? (double)s->pm.caustic_photons : 0.0};
    for (int i = 0; i < 2; ++i)
      m->photons += n[i] * sizeof(wl_photon) * (2.0 + (f->pm_precompute ? 1.0 : 0.0)) +
                    (double)wl_kdtree_scratch_bytes((uint32_t)(n[i] < 4e9 ? n[i] : 4e9));
  } else if (f->integrator == WL_INTEGRATOR_SPPM) {
    double n = (double)s->pm.photons_per_pass * (s->max_depth < 4 ? s->max_depth : 4);
    m->photons = n * sizeof(wl_photon) * 2.0 + (double)wl_kdtree_scratch_bytes((uint32_t)n) +
                 (double)tile * sizeof(wl_vpoint) + (double)npix * (sizeof(cl_float4) + 4.0);
  }
  m->total = m->geometry + m->film + m->queues + m->photons;
}

static cl_int render_impl(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                          const wl_render_limits *lim, float **rgb, wl_render_stats *st,
                          pm_dump *dump);

cl_int wl_render(wl_cl *cl, const wl_scene *s, const wl_render_opts *o, float **rgb,
                 wl_render_stats *st) {
  return render_impl(cl, s, o, NULL, rgb, st, NULL);
}

cl_int wl_render_limited(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                         const wl_render_limits *lim, float **rgb, wl_render_stats *st) {
  return render_impl(cl, s, o, lim, rgb, st, NULL);
}

/* render_impl up to the photon maps, read back into *d (zeroed first, ray_share set). */
static cl_int pm_trace_dump(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                            uint32_t ray_share, wl_render_stats *st, pm_dump *d) {
  memset(d, 0, sizeof *d);
  d->ray_share = ray_share;
  float *rgb = NULL;
  cl_int err = render_impl(cl, s, o, NULL, &rgb, st, d);
  free(rgb);
  return err;
}

cl_int wl_trace_photon_maps3(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                             wl_photon *maps[3], uint32_t counts[3], wl_render_stats *st) {
  pm_dump d;
  cl_int err = pm_trace_dump(cl, s, o, 0, st, &d);
  if (err != CL_SUCCESS) {
    for (int m = 0; m < 3; ++m) free(d.map[m]);
    memset(&d, 0, sizeof d);
  }
  for (int m = 0; m < 3; ++m) maps[m] = d.map[m], counts[m] = d.count[m];
  return err;
}

cl_int wl_trace_photon_rays(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                            uint32_t share, wl_ray **rays, size_t *n, wl_render_stats *st) {
  pm_dump d;
  cl_int err = pm_trace_dump(cl, s, o, share ? share : 1, st, &d);
  for (int m = 0; m < 3; ++m) free(d.map[m]);
  if (err != CL_SUCCESS) {
    free(d.rays);
    d.rays = NULL;
    d.nrays = 0;
  }
  *rays = d.rays;
  *n = d.nrays;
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

static cl_int render_impl(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                          const wl_render_limits *lim, float **rgb, wl_render_stats *st,
                          pm_dump *dump) {
  const wl_render_limits no_limits = {0, 0};
  if (!lim) lim = &no_limits;
  cl_int err = CL_SUCCESS;
  pt_buffers b;
  wl_bvh bvh;
  wl_features feat;
  wl_frame_params fp;
  cl_program prog = NULL;
  cl_kernel k_gen = NULL, k_isect = NULL, k_isect_cam = NULL, k_shade = NULL, k_shadow = NULL, k_acc = NULL;
  float *cdf = NULL, *out = NULL;
  cl_float4 *film = NULL, *film_odd = NULL;
  wl_u32 *prim_light = NULL;
  wl_progress prog_bar;
  pm_state ps;
  wl_texture_set texset;
  wl_texture_set_init(&texset);
  cl_float4 *sppm_stats = NULL;
  float *sppm_radius = NULL;
  memset(&ps, 0, sizeof ps);
  memset(&b, 0, sizeof b);
  memset(&bvh, 0, sizeof bvh);
  memset(&fp, 0, sizeof fp);
  memset(st, 0, sizeof *st);
  st->estimated_relmse = -1;
  *rgb = NULL;
  const size_t npix = (size_t)s->width * (size_t)s->height;
  const size_t local = o->local_size ? o->local_size : 64;
  size_t tile = o->tile_pixels ? (o->tile_pixels < npix ? o->tile_pixels : npix)
                               : (npix < ((size_t)1 << 20) ? npix : ((size_t)1 << 20));

  /* frame parameters */
  if ((err = camera_params(s, &fp)) != CL_SUCCESS) {
    fprintf(stderr, "waterlight: %s: camera: position, look_at and up are degenerate\n",
            s->path);
    goto fail;
  }
  fp.width = (wl_u32)s->width;
  fp.height = (wl_u32)s->height;
  fp.spp = (wl_u32)s->spp;
  fp.seed = s->seed;
  fp.max_depth = (wl_u32)s->max_depth;
  fp.rr_depth = (wl_u32)s->rr_depth;
  fp.num_lights = (wl_u32)s->num_lights;
  fp.num_tris = (wl_u32)s->num_tris;
  for (int i = 0; i < 3; ++i) {
    fp.scene_min.s[i] = s->bounds_min[i];
    fp.scene_max.s[i] = s->bounds_max[i];
    fp.background.s[i] = s->background[i];
    float e = s->bounds_max[i] - s->bounds_min[i];
    if (e > fp.scene_scale) fp.scene_scale = e;
  }
  for (size_t i = 0; i < s->num_lights; ++i)
    if (s->lights[i].type == WL_LIGHT_AREA) fp.num_area_lights = (wl_u32)(i + 1);
  fp.env_tex = s->env_tex;
  fp.camera_medium = s->camera_medium;
  if (!(cdf = light_cdf(s, &fp.total_light_power))) { err = WL_ERR_NOMEM; goto fail; }
  if (!(prim_light = malloc((s->num_tris ? s->num_tris : 1) * sizeof *prim_light))) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  memset(prim_light, 0xff, (s->num_tris ? s->num_tris : 1) * sizeof *prim_light);
  for (size_t i = 0; i < s->num_lights; ++i)
    if (s->lights[i].type == WL_LIGHT_AREA && s->lights[i].prim < s->num_tris)
      prim_light[s->lights[i].prim] = (wl_u32)i;

  /* geometry */
  if ((err = wl_bvh_build(s->pos, s->tris, s->num_tris, &bvh)) != CL_SUCCESS) goto fail;
  st->bvh_ms = bvh.build_ms;
  st->bvh_nodes = bvh.num_nodes;
  st->bvh_packets = bvh.num_packets;

  /* program */
  wl_features_from_scene(s, &feat);
  if (getenv("WL_RAYS_PER_ITEM")) feat.rays_per_item = atoi(getenv("WL_RAYS_PER_ITEM"));
  const size_t rpi = (size_t)wl_features_rays_per_item(&feat);
  /* tracing kernels: several rays per item, 16 items per group (bench: flat 8..128) */
  const size_t local_trace = o->local_size ? o->local_size : 16;
  const int camera_packets = !(getenv("WL_NO_CAMERA_PACKETS") && *getenv("WL_NO_CAMERA_PACKETS"));
  if ((err = wl_features_options(&feat, st->options, sizeof st->options))) goto fail;
  {
    double c0 = cl->compile_s;
    CL_CHECK(wl_cl_program(cl, "path_trace.cl", st->options, &prog));
    st->compile_s = cl->compile_s - c0;
  }
  CL_CHECK(wl_cl_kernel(cl, prog, "pt_generate", &k_gen));
  CL_CHECK(wl_cl_kernel(cl, prog, "pt_intersect", &k_isect));
  CL_CHECK(wl_cl_kernel(cl, prog, "pt_intersect_camera", &k_isect_cam));
  CL_CHECK(wl_cl_kernel(cl, prog, "pt_shade", &k_shade));
  CL_CHECK(wl_cl_kernel(cl, prog, feat.thesis_shadows ? "pt_shadow_thesis" : "pt_shadow",
                        &k_shadow));
  CL_CHECK(wl_cl_kernel(cl, prog, "pt_accumulate", &k_acc));
  const int sppm = feat.integrator == WL_INTEGRATOR_SPPM, photons = feat.photons;
  if (photons) {
    CL_CHECK(wl_cl_kernel(cl, prog, "ph_emit", &ps.emit));
    CL_CHECK(wl_cl_kernel(cl, prog, "ph_interact", &ps.interact));
    CL_CHECK(wl_cl_kernel(cl, prog, "ph_count", &ps.count_k));
    CL_CHECK(wl_cl_kernel(cl, prog, "ph_compact", &ps.compact));
    CL_CHECK(wl_cl_kernel(cl, prog, "ph_count_staged", &ps.count_st));
    CL_CHECK(wl_cl_kernel(cl, prog, "ph_compact_staged", &ps.compact_st));
    if (sppm) CL_CHECK(wl_cl_kernel(cl, prog, "sppm_gather", &ps.gather));
    if (feat.pm_precompute) CL_CHECK(wl_cl_kernel(cl, prog, "pm_precompute", &ps.precompute));
    CL_CHECK(wl_kdtree_init(cl, prog, &ps.kd));
  }

  /* device memory: estimated before allocating; over the budget, smaller tiles, then refuse */
  {
    const size_t budget = wl_cl_budget(cl);
    pt_memory m;
    for (;;) {
      pt_estimate_memory(s, &feat, &bvh, npix, tile, &m);
      if (m.total + (double)cl->device_bytes <= budget || tile <= 4096) break;
      tile /= 2;
    }
    st->device_bytes_estimate = m.total;
    st->device_budget = budget;
    st->tile_pixels = tile;
    if (m.total + (double)cl->device_bytes > budget) {
      fprintf(stderr, "waterlight: %s: needs about %.1f MiB of device memory (geometry %.1f, "
              "film %.1f, ray queues %.1f, photon maps %.1f; %.1f already in use), over the "
              "budget of %.1f MiB (--max-memory, or the device's memory)\n", s->path,
              m.total / 1048576.0, m.geometry / 1048576.0, m.film / 1048576.0,
              m.queues / 1048576.0, m.photons / 1048576.0, cl->device_bytes / 1048576.0,
              budget / 1048576.0);
      err = WL_ERR_DEVICE_MEMORY;
      goto fail;
    }
  }

  /* buffers */
  double t_up = wl_now();
  const cl_mem_flags RO = CL_MEM_READ_ONLY, RW = CL_MEM_READ_WRITE;
  PT_BUF(0, fp, RO, sizeof fp, &fp);
  PT_BUF(1, nodes, RO, bvh.num_nodes * sizeof(wl_bvh4_node), bvh.nodes);
  PT_BUF(2, packets, RO, bvh.num_packets * sizeof(wl_tri4), bvh.packets);
  PT_BUF(3, tris, RO, s->num_tris * sizeof(wl_tri), s->tris);
  PT_BUF(4, pos, RO, s->num_verts * sizeof(wl_f4), s->pos);
  PT_BUF(5, nrm, RO, s->num_verts * sizeof(wl_f4), s->nrm);
  PT_BUF(6, materials, RO, s->num_materials * sizeof(wl_material), s->materials);
  PT_BUF(7, lights, RO, s->num_lights * sizeof(wl_light), s->lights);
  PT_BUF(8, cdf, RO, (s->num_lights ? s->num_lights : 1) * sizeof(float), cdf);
  PT_BUF(9, prim_light, RO, (s->num_tris ? s->num_tris : 1) * sizeof(wl_u32), prim_light);
  if (feat.media) PT_BUF(36, media, RO, s->num_media * sizeof(wl_medium), s->media);
  ps.media = feat.media && photons && !sppm;
  /* photon batches share the ray buffers: at least WL_PM_BATCH entries when photons are on */
  const size_t batch = feat.photons && tile < WL_PM_BATCH ? WL_PM_BATCH : tile;
  PT_BUF(10, paths, RW, batch * sizeof(wl_path), NULL);
  PT_BUF(11, q[0], RW, batch * sizeof(wl_u32), NULL);
  PT_BUF(12, q[1], RW, batch * sizeof(wl_u32), NULL);
  PT_BUF(13, count[0], RW, sizeof(wl_u32), NULL);
  PT_BUF(14, count[1], RW, sizeof(wl_u32), NULL);
  PT_BUF(15, shadows, RW, tile * sizeof(wl_shadow), NULL);
  PT_BUF(16, shadow_count, RW, sizeof(wl_u32), NULL);
  PT_BUF(17, film, RW, npix * sizeof(cl_float4), NULL);
  PT_BUF(18, stats, RW, 4 * sizeof(wl_u32), NULL);
  PT_BUF(19, film_odd, RW, npix * sizeof(cl_float4), NULL);
  b.textures = feat.textures;
  if (feat.textures) { /* images from the scene's files, then the texel buffer */
    char terr[WL_PATH_MAX + 256];
    for (size_t i = 0; i < s->num_images; ++i) {
      const wl_scene_image *im = &s->images[i];
      wl_texture_image_desc d = {im->path, im->wrap, im->filter, im->colorspace, 0};
      wl_u32 idx;
      if ((err = wl_texture_set_add_file(&texset, &d, &idx, terr, sizeof terr)) != CL_SUCCESS) {
        fprintf(stderr, "waterlight: %s: texture %s\n", s->path, terr);
        goto fail;
      }
    }
    CL_CHECK(wl_texture_set_upload(cl, &texset));
    b.tex_images = texset.images_buf;
    b.texels = texset.texels_buf;
    b.bytes[31] = texset.images_bytes;
    b.bytes[32] = texset.texels_bytes;
    PT_BUF(29, uvs, RO, s->num_verts * sizeof(cl_float2), s->uv);
    PT_BUF(30, texs, RO, (s->num_textures ? s->num_textures : 1) * sizeof(wl_texture),
           s->num_textures ? (const void *)s->textures : NULL);
  }
  double r0 = 0;
  if (photons) {
    PT_BUF(20, pp, RO, sizeof(wl_photon_params), NULL);
    PT_BUF(23, store_count, RW, sizeof(wl_u32), NULL);
    {
      uint32_t stride = (uint32_t)s->max_depth;
      size_t pb = pm_batch(batch, stride);
      PT_BUF(33, staging, RW, pb * stride * sizeof(wl_photon), NULL);
      PT_BUF(34, chunks, RW, ((pb + WL_PH_CHUNK - 1) / WL_PH_CHUNK) * sizeof(cl_uint), NULL);
      PT_BUF(37, nstored, RW, pb * sizeof(cl_uint), NULL);
    }
    PT_BUF(24, vps, RW, (sppm ? tile : 1) * sizeof(wl_vpoint), NULL);
    float lo[3], hi[3];
    int any = 0;
    for (size_t t = 0; t < s->num_tris; ++t) {
      if (s->tris[t].mat >= s->num_materials ||
          !wl_material_is_specular(&s->materials[s->tris[t].mat]))
        continue;
      const wl_u32 v[3] = {s->tris[t].v0, s->tris[t].v1, s->tris[t].v2};
      for (int j = 0; j < 3; ++j) {
        for (int a = 0; a < 3; ++a) {
          float x = s->pos[v[j]].s[a];
          if (!any || x < lo[a]) lo[a] = x;
          if (!any || x > hi[a]) hi[a] = x;
        }
        any = 1;
      }
    }
    double sr = 0, tr = 0;
    for (int a = 0; a < 3; ++a) {
      ps.pp.scene_sphere.s[a] = 0.5f * (s->bounds_min[a] + s->bounds_max[a]);
      sr += 0.25 * (double)(s->bounds_max[a] - s->bounds_min[a]) *
            (double)(s->bounds_max[a] - s->bounds_min[a]);
      if (any) {
        ps.pp.target_sphere.s[a] = 0.5f * (lo[a] + hi[a]);
        tr += 0.25 * (double)(hi[a] - lo[a]) * (double)(hi[a] - lo[a]);
      }
    }
    ps.pp.scene_sphere.s[3] = (float)(sqrt(sr) * 1.001 + 1e-6);
    ps.pp.target_sphere.s[3] = any ? (float)(sqrt(tr) * 1.001 + 1e-6) : 0.0f;
    /* the box, padded by 1e-4 of its diagonal (and 1e-6 of the scene's size: a flat water
     * sheet has no thickness) for the rounding of the kernel's slab test */
    for (int a = 0; a < 3; ++a) {
      double pad = 1e-4 * sqrt(4 * tr) + 1e-6 * ps.pp.scene_sphere.s[3];
      ps.pp.target_lo.s[a] = any ? (float)(lo[a] - pad) : 0.0f;
      ps.pp.target_hi.s[a] = any ? (float)(hi[a] + pad) : -1.0f;
    }
    ps.pp.seed = s->seed;
    ps.pp.max_depth = (wl_u32)s->max_depth;
    st->max_radius = s->pm.max_radius > 0 ? s->pm.max_radius : 0.02 * fp.scene_scale;
    if (sppm) {
      r0 = s->pm.initial_radius > 0 ? s->pm.initial_radius : 0.01 * fp.scene_scale;
      st->sppm_radius0 = r0;
      PT_BUF(25, sppm_stats, RW, npix * sizeof(cl_float4), NULL);
      PT_BUF(26, sppm_radius, RW, npix * sizeof(float), NULL);
      const cl_float zero4[4] = {0, 0, 0, 0};
      const cl_float rf = (cl_float)r0;
      CL_CHECK(clEnqueueFillBuffer(cl->queue, b.sppm_stats, zero4, sizeof zero4, 0,
                                   npix * sizeof(cl_float4), 0, NULL, NULL));
      CL_CHECK(clEnqueueFillBuffer(cl->queue, b.sppm_radius, &rf, sizeof rf, 0,
                                   npix * sizeof(float), 0, NULL, NULL));
    }
  }
  {
    const cl_float zero4[4] = {0, 0, 0, 0};
    const wl_u32 zero = 0;
    CL_CHECK(clEnqueueFillBuffer(cl->queue, b.film, zero4, sizeof zero4, 0,
                                 npix * sizeof(cl_float4), 0, NULL, NULL));
    CL_CHECK(clEnqueueFillBuffer(cl->queue, b.film_odd, zero4, sizeof zero4, 0,
                                 npix * sizeof(cl_float4), 0, NULL, NULL));
    CL_CHECK(clEnqueueFillBuffer(cl->queue, b.stats, &zero, sizeof zero, 0, 4 * sizeof(wl_u32),
                                 0, NULL, NULL));
    CL_CHECK(clFinish(cl->queue));
  }
  st->upload_s = wl_now() - t_up;
  for (int i = 0; i < WL_NUM_BUFFERS; ++i) st->buffer_bytes[i] = b.bytes[i];
  st->device_bytes_peak = cl->device_bytes_peak;

  if (sppm)
    CL_CHECK(wl_cl_args(k_gen, 4, WL_ARG(b.fp), WL_ARG(b.paths), WL_ARG(b.q[0]), WL_ARG(b.vps)));
  else
    CL_CHECK(wl_cl_args(k_gen, 3, WL_ARG(b.fp), WL_ARG(b.paths), WL_ARG(b.q[0])));
  CL_CHECK(wl_cl_args_at(k_shadow, 0, !feat.thesis_shadows, 5, WL_ARG(b.nodes),
                         WL_ARG(b.packets), WL_ARG(b.paths), WL_ARG(b.shadows),
                         WL_ARG(b.shadow_count)));
  if (feat.thesis_shadows) {
    CL_CHECK(wl_cl_args_at(k_shadow, 5, !feat.media, 4, WL_ARG(b.tris), WL_ARG(b.pos),
                           WL_ARG(b.nrm), WL_ARG(b.materials)));
    if (feat.media) CL_CHECK(wl_cl_args_at(k_shadow, 9, 1, 1, WL_ARG(b.media)));
  }
  const size_t shadow_rpi = feat.thesis_shadows ? 1 : rpi;
  CL_CHECK(wl_cl_args(k_acc, 5, WL_ARG(b.fp), WL_ARG(b.paths), WL_ARG(b.film),
                      WL_ARG(b.film_odd), WL_ARG(b.stats)));
  if (!(film = malloc(npix * sizeof *film)) || !(film_odd = malloc(npix * sizeof *film_odd))) {
    err = WL_ERR_NOMEM;
    goto fail;
  }

  /* pm: the photon maps, once (and the volume map from both) */
  if (photons && !sppm) {
    ps.count[2] = 0;
    if (s->pm.global_photons > 0 && s->num_lights > 0)
      CL_CHECK(pm_trace_map(cl, &b, &ps, k_isect, 0, WL_PMAP_GLOBAL, s->pm.global_photons, 0,
                            batch, local, local_trace, rpi, st, dump));
    else
      CL_CHECK(pm_reserve(cl, &b, &ps, 0, 1, 0));
    if (feat.caustic_map && s->num_lights > 0)
      CL_CHECK(pm_trace_map(cl, &b, &ps, k_isect, 1, WL_PMAP_CAUSTIC, s->pm.caustic_photons, 0,
                            batch, local, local_trace, rpi, st, dump));
    else
      CL_CHECK(pm_reserve(cl, &b, &ps, 1, 1, 0));
    if (ps.count[2] > 0) {
      double ms = 0;
      CL_CHECK(wl_kdtree_build(cl, &ps.kd, b.map[2], ps.count[2], &ms));
      st->kdtree_ms += ms;
      st->volume_kdtree_ms = ms;
    } else {
      CL_CHECK(pm_reserve(cl, &b, &ps, 2, 1, 0));
    }
    st->volume_photons = ps.count[2];
  }
  if (dump) {
    if (!photons || sppm) {
      fprintf(stderr, "waterlight: %s: photon maps need integrator.type \"pm\"\n", s->path);
      err = WL_ERR_SCENE;
      goto fail;
    }
    for (int m = 0; m < 3; ++m) {
      dump->count[m] = m < 2 || ps.media ? ps.count[m] : 0;
      if (!(dump->map[m] = malloc((ps.count[m] ? ps.count[m] : 1) * sizeof(wl_photon)))) {
        err = WL_ERR_NOMEM;
        goto fail;
      }
      if (dump->count[m])
        CL_CHECK(clEnqueueReadBuffer(cl->queue, b.map[m], CL_TRUE, 0,
                                     ps.count[m] * sizeof(wl_photon), dump->map[m], 0, NULL,
                                     NULL));
    }
    for (int i = 0; i < WL_NUM_BUFFERS; ++i) st->buffer_bytes[i] = b.bytes[i];
    st->device_bytes_peak = cl->device_bytes_peak;
    goto fail; /* err == CL_SUCCESS: done, nothing rendered */
  }
  const cl_float max_r2 = (cl_float)(st->max_radius * st->max_radius);
  const cl_float cone_k = (cl_float)s->pm.cone_k;
  /* ellipsoid e in [0,1): the normal axis shrinks to (1 - e) of the radius */
  const cl_float flat = (cl_float)(s->pm.ellipsoid > 0
                                       ? 1.0 / ((1 - s->pm.ellipsoid) * (1 - s->pm.ellipsoid)) - 1
                                       : 0.0);
  const cl_uint final_gather = (cl_uint)s->pm.final_gather;
  cl_uint n_est[2] = {ps.count[0], ps.count[1]}; /* photons in the maps shading reads */
  if (feat.pm_precompute) { /* irradiance at 1 photon in 4, in a map of their own */
    double t0 = wl_now();
    for (int m = 0; m < 2; ++m) {
      cl_uint n = ps.count[m];
      cl_uint mask = m == 1 ? WL_PHF_CAUSTIC : final_gather ? WL_PHF_ANY : WL_PHF_INDIRECT;
      cl_int k = s->pm.k;
      PT_BUF(27 + m, irr[m], RW, (n ? n : 1) * sizeof(wl_photon), NULL);
      if (!n) continue;
      cl_uint sub;
      size_t items = wl_pm_precompute_items(n, &sub);
      CL_CHECK(wl_cl_args(ps.precompute, 9, WL_ARG(b.map[m]), WL_ARG(n), WL_ARG(mask), WL_ARG(k),
                          WL_ARG(max_r2), WL_ARG(cone_k), WL_ARG(flat), WL_ARG(sub),
                          WL_ARG(b.irr[m])));
      CL_CHECK(wl_cl_run1d(cl, ps.precompute, items, local));
      CL_CHECK(pm_compact_irr(cl, &b, &ps, m, n, local, &n_est[m], st));
    }
    CL_CHECK(clFinish(cl->queue));
    st->precompute_ms = (wl_now() - t0) * 1e3;
  }
  const cl_mem est_map[2] = {feat.pm_precompute ? b.irr[0] : b.map[0],
                             feat.pm_precompute ? b.irr[1] : b.map[1]};
  const cl_float alpha = (cl_float)s->pm.alpha;
  /* the volume estimate's radius: given, or the radius of a sphere that would hold k
   * photons if the volume photons filled their bounding box evenly */
  cl_float vol_r = (cl_float)s->pm.volume_radius;
  const cl_uint vol_steps = (cl_uint)s->pm.volume_steps;
  if (ps.media && !(vol_r > 0)) {
    vol_r = (cl_float)st->max_radius;
    if (ps.count[2] > 0) {
      wl_photon *vp = malloc(ps.count[2] * sizeof *vp);
      if (!vp) { err = WL_ERR_NOMEM; goto fail; }
      err = clEnqueueReadBuffer(cl->queue, b.map[2], CL_TRUE, 0, ps.count[2] * sizeof *vp, vp,
                                0, NULL, NULL);
      if (err != CL_SUCCESS) {
        free(vp);
        CL_CHECK(err);
      }
      double lo[3], hi[3];
      uint32_t inside;
      pm_volume_box(vp, ps.count[2], s->bounds_min, s->bounds_max, lo, hi, &inside);
      free(vp);
      double floor_m = 1e-3 * fp.scene_scale, vol = 1;
      for (int a = 0; a < 3; ++a) vol *= (hi[a] - lo[a]) > floor_m ? hi[a] - lo[a] : floor_m;
      double r = cbrt(3.0 * s->pm.k * vol /
                      (4.0 * 3.14159265358979323846 * (inside ? inside : 1)));
      if (r > 0.1 * fp.scene_scale) r = 0.1 * fp.scene_scale;
      if (r > 0) vol_r = (cl_float)r;
    }
  }
  st->volume_radius = ps.media ? vol_r : 0;

  /* the passes */
  wl_progress_begin(&prog_bar, "render", (double)s->spp * (double)npix, o->quiet);
  double t_render = wl_now();
  st->stop = WL_STOP_SPP;
  for (int pass = 0; pass < s->spp; ++pass) {
    if (o->interrupt && *o->interrupt) {
      st->stop = WL_STOP_INTERRUPT;
      break;
    }
    if (pass > 0 && lim->time_budget_s > 0 && wl_now() - t_render >= lim->time_budget_s) {
      st->stop = WL_STOP_TIME;
      break;
    }
    if (sppm) {
      if (s->num_lights > 0)
        CL_CHECK(pm_trace_map(cl, &b, &ps, k_isect, 0, WL_PMAP_SPPM, s->pm.photons_per_pass,
                              (uint32_t)pass, batch, local, local_trace, rpi, st, NULL));
      else
        CL_CHECK(pm_reserve(cl, &b, &ps, 0, 1, 0));
      CL_CHECK(pm_reserve(cl, &b, &ps, 1, 1, 0));
    }
    for (size_t first = 0; first < npix; first += tile) {
      wl_u32 n = (wl_u32)(npix - first < tile ? npix - first : tile);
      fp.pass = (wl_u32)pass;
      fp.first_pixel = (wl_u32)first;
      fp.num_pixels = n;
      CL_CHECK(clEnqueueWriteBuffer(cl->queue, b.fp, CL_TRUE, 0, sizeof fp, &fp, 0, NULL, NULL));
      CL_CHECK(clEnqueueWriteBuffer(cl->queue, b.count[0], CL_TRUE, 0, sizeof n, &n, 0, NULL,
                                    NULL));
      CL_CHECK(run_stage(cl, k_gen, n, local, &st->stage_s[0]));
      st->paths += n;
      wl_u32 live = n;
      for (int depth = 0; live > 0; ++depth) {
        int c = depth & 1;
        const wl_u32 zero = 0;
        if (depth < WL_STATS_DEPTHS) st->rays_at_depth[depth] += live;
        st->rays_closest += live;
        CL_CHECK(clEnqueueWriteBuffer(cl->queue, b.count[c ^ 1], CL_TRUE, 0, sizeof zero, &zero,
                                      0, NULL, NULL));
        CL_CHECK(clEnqueueWriteBuffer(cl->queue, b.shadow_count, CL_TRUE, 0, sizeof zero, &zero,
                                      0, NULL, NULL));
        if (depth == 0 && camera_packets) { /* 2 packets of 16 camera rays per item */
          CL_CHECK(wl_cl_args(k_isect_cam, 4, WL_ARG(b.nodes), WL_ARG(b.packets),
                              WL_ARG(b.paths), WL_ARG(b.count[c])));
          CL_CHECK(run_stage(cl, k_isect_cam, (live + 31) / 32, 8, &st->stage_s[1]));
        } else {
          CL_CHECK(wl_cl_args(k_isect, 5, WL_ARG(b.nodes), WL_ARG(b.packets), WL_ARG(b.paths),
                              WL_ARG(b.q[c]), WL_ARG(b.count[c])));
          CL_CHECK(run_stage(cl, k_isect, (live + rpi - 1) / rpi, local_trace,
                             &st->stage_s[1]));
        }
        if (photons)
          CL_CHECK(wl_cl_args_at(k_shade, 0, !b.textures && !feat.media, 24, WL_ARG(b.fp), WL_ARG(b.tris), WL_ARG(b.pos),
                              WL_ARG(b.nrm), WL_ARG(b.materials), WL_ARG(b.lights),
                              WL_ARG(b.cdf), WL_ARG(b.prim_light), WL_ARG(b.paths),
                              WL_ARG(b.q[c]), WL_ARG(b.count[c]), WL_ARG(b.q[c ^ 1]),
                              WL_ARG(b.count[c ^ 1]), WL_ARG(b.shadows), WL_ARG(b.shadow_count),
                              WL_ARG(est_map[0]), WL_ARG(n_est[0]), WL_ARG(est_map[1]),
                              WL_ARG(n_est[1]), WL_ARG(max_r2), WL_ARG(cone_k), WL_ARG(flat),
                              WL_ARG(final_gather), WL_ARG(b.vps)));
        else
          CL_CHECK(wl_cl_args_at(k_shade, 0, !b.textures && !feat.media, 15, WL_ARG(b.fp), WL_ARG(b.tris),
                              WL_ARG(b.pos), WL_ARG(b.nrm), WL_ARG(b.materials), WL_ARG(b.lights),
                              WL_ARG(b.cdf), WL_ARG(b.prim_light), WL_ARG(b.paths),
                              WL_ARG(b.q[c]), WL_ARG(b.count[c]), WL_ARG(b.q[c ^ 1]),
                              WL_ARG(b.count[c ^ 1]), WL_ARG(b.shadows),
                              WL_ARG(b.shadow_count)));
        int nargs = photons ? 24 : 15;
        if (ps.media) {
          CL_CHECK(wl_cl_args_at(k_shade, nargs, 0, 6, WL_ARG(b.map[2]), WL_ARG(ps.count[2]),
                                 WL_ARG(vol_r), WL_ARG(vol_steps), WL_ARG(b.nodes),
                                 WL_ARG(b.packets)));
          nargs += 6;
        }
        CL_CHECK(pt_med_tex_args(k_shade, nargs, &b, feat.media));
        CL_CHECK(run_stage(cl, k_shade, live, local, &st->stage_s[2]));
        wl_u32 counts[2];
        CL_CHECK(clEnqueueReadBuffer(cl->queue, b.shadow_count, CL_TRUE, 0, sizeof counts[0],
                                     &counts[0], 0, NULL, NULL));
        CL_CHECK(clEnqueueReadBuffer(cl->queue, b.count[c ^ 1], CL_TRUE, 0, sizeof counts[1],
                                     &counts[1], 0, NULL, NULL));
        st->rays_shadow += counts[0];
        CL_CHECK(run_stage(cl, k_shadow, (counts[0] + shadow_rpi - 1) / shadow_rpi,
                           local_trace, &st->stage_s[3]));
        live = counts[1];
      }
      if (sppm) {
        CL_CHECK(wl_cl_args(ps.gather, 9, WL_ARG(b.fp), WL_ARG(b.materials), WL_ARG(b.paths),
                            WL_ARG(b.vps), WL_ARG(b.map[0]), WL_ARG(ps.count[0]), WL_ARG(alpha),
                            WL_ARG(b.sppm_stats), WL_ARG(b.sppm_radius)));
        CL_CHECK(run_stage(cl, ps.gather, n, local, &st->gather_s));
      }
      CL_CHECK(run_stage(cl, k_acc, n, local, &st->stage_s[4]));
      wl_progress_update(&prog_bar, (double)pass * (double)npix + (double)(first + n),
                         (double)st->paths);
    }
    st->spp_done = pass + 1;
    if (!sppm && lim->target_relmse > 0 && st->spp_done >= 2 && st->spp_done % 2 == 0 &&
        st->spp_done < s->spp) { /* even counts: both halves equal */
      double est;
      CL_CHECK(pt_estimate(cl, &b, npix, film, film_odd, &est));
      ++st->estimate_checks;
      if (est >= 0 && est <= lim->target_relmse) {
        st->stop = WL_STOP_TARGET;
        break;
      }
    }
  }
  wl_progress_end(&prog_bar);
  st->render_s = wl_now() - t_render;

  /* resolve */
  {
    wl_u32 stats[4];
    CL_CHECK(clEnqueueReadBuffer(cl->queue, b.stats, CL_TRUE, 0, sizeof stats, stats, 0, NULL,
                                 NULL));
    st->nonfinite_samples = stats[0];
  }
  if (!(out = malloc(npix * 3 * sizeof *out))) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(pt_estimate(cl, &b, npix, film, film_odd, &st->estimated_relmse));
  for (size_t i = 0; i < npix; ++i) {
    float w = film[i].s[3];
    for (int c = 0; c < 3; ++c) out[3 * i + c] = w > 0 ? film[i].s[c] / w : 0.0f;
  }
  if (sppm) { /* photon radiance tau / (pi R^2 passes) on top of the direct light */
    st->estimated_relmse = -1;
    if (!(sppm_stats = malloc(npix * sizeof *sppm_stats)) ||
        !(sppm_radius = malloc(npix * sizeof *sppm_radius))) {
      err = WL_ERR_NOMEM;
      goto fail;
    }
    CL_CHECK(clEnqueueReadBuffer(cl->queue, b.sppm_stats, CL_TRUE, 0,
                                 npix * sizeof *sppm_stats, sppm_stats, 0, NULL, NULL));
    CL_CHECK(clEnqueueReadBuffer(cl->queue, b.sppm_radius, CL_TRUE, 0,
                                 npix * sizeof *sppm_radius, sppm_radius, 0, NULL, NULL));
    double rsum = 0;
    for (size_t i = 0; i < npix; ++i) {
      double R = sppm_radius[i];
      rsum += R;
      if (st->spp_done > 0 && R > 0)
        for (int c = 0; c < 3; ++c)
          out[3 * i + c] += (float)(sppm_stats[i].s[c] / (3.14159265358979323846 * R * R *
                                                          st->spp_done));
    }
    st->sppm_radius_mean = npix ? rsum / (double)npix : 0;
  }
  for (int i = 0; i < WL_NUM_BUFFERS; ++i) st->buffer_bytes[i] = b.bytes[i];
  st->device_bytes_peak = cl->device_bytes_peak;
  *rgb = out;
  out = NULL;
fail:
  if (k_gen) clReleaseKernel(k_gen);
  if (k_isect) clReleaseKernel(k_isect);
  if (k_isect_cam) clReleaseKernel(k_isect_cam);
  if (k_shade) clReleaseKernel(k_shade);
  if (k_shadow) clReleaseKernel(k_shadow);
  if (k_acc) clReleaseKernel(k_acc);
  if (ps.emit) clReleaseKernel(ps.emit);
  if (ps.interact) clReleaseKernel(ps.interact);
  if (ps.gather) clReleaseKernel(ps.gather);
  if (ps.precompute) clReleaseKernel(ps.precompute);
  if (ps.count_k) clReleaseKernel(ps.count_k);
  if (ps.compact) clReleaseKernel(ps.compact);
  if (ps.count_st) clReleaseKernel(ps.count_st);
  if (ps.compact_st) clReleaseKernel(ps.compact_st);
  wl_kdtree_release(cl, &ps.kd);
  wl_texture_set_free(cl, &texset);
  free(sppm_stats);
  free(sppm_radius);
  release_all(cl, &b);
  wl_bvh_free(&bvh);
  free(cdf);
  free(prim_light);
  free(film);
  free(film_odd);
  free(out);
  return err;
}
