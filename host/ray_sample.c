/* ray_sample.c: samples of the rays a render traces, for the bench (wl_ray_sample in
 * pathtrace.h): the closest-hit queues of the photon trace and of the camera paths, and the
 * shadow queue. Each call appends the sampled blocks of one queue in queue order. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "render.h"

/* Room in d for the sampled blocks of a queue of live entries; *take their count. */
static cl_int sample_reserve(wl_ray_sample *d, uint32_t live, size_t *take) {
  const size_t share = d->share ? d->share : 1, stride = (size_t)WL_RAY_SAMPLE_BLOCK * share;
  *take = 0;
  for (size_t j = 0; j < live; j += stride)
    *take += live - j < WL_RAY_SAMPLE_BLOCK ? live - j : WL_RAY_SAMPLE_BLOCK;
  if (d->n + *take <= d->cap) return CL_SUCCESS;
  size_t cap = 2 * (d->n + *take);
  wl_ray *nr = realloc(d->rays, cap * sizeof *nr);
  if (!nr) return WL_ERR_NOMEM;
  d->rays = nr;
  d->cap = cap;
  return CL_SUCCESS;
}

static int sample_skip(const wl_ray_sample *d, size_t j) {
  return (j / WL_RAY_SAMPLE_BLOCK) % (d->share ? d->share : 1) != 0;
}

cl_int render_sample_queue(wl_renderer *r, wl_ray_sample *d, cl_mem q, uint32_t live,
                           uint32_t npaths) {
  cl_int err = CL_SUCCESS;
  cl_uint *idx = NULL;
  wl_path *p = NULL;
  size_t take;
  CL_CHECK(sample_reserve(d, live, &take));
  if (take == 0) return CL_SUCCESS;
  idx = malloc(live * sizeof *idx);
  p = malloc(npaths * sizeof *p); /* the batch's paths */
  if (!idx || !p) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, q, CL_TRUE, 0, live * sizeof *idx, idx, 0, NULL,
                               NULL));
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.paths, CL_TRUE, 0, npaths * sizeof *p, p, 0,
                               NULL, NULL));
  for (size_t j = 0; j < live; ++j) {
    if (sample_skip(d, j)) continue;
    if (idx[j] >= npaths) {
      char what[96];
      snprintf(what, sizeof what, "ray queue entry %u of %u paths", idx[j], npaths);
      err = WL_ERR_INTERNAL;
      wl_cl_report(__FILE__, __LINE__, what, err);
      goto fail;
    }
    wl_ray *ray = &d->rays[d->n++];
    ray->org = p[idx[j]].org;
    ray->dir = p[idx[j]].dir;
    ray->org.s[3] = 0.0f;
    ray->dir.s[3] = INFINITY;
  }
fail:
  free(idx);
  free(p);
  return err;
}

cl_int render_sample_shadows(wl_renderer *r, wl_ray_sample *d, uint32_t count) {
  cl_int err = CL_SUCCESS;
  wl_shadow *sh = NULL;
  size_t take;
  CL_CHECK(sample_reserve(d, count, &take));
  if (take == 0) return CL_SUCCESS;
  if (!(sh = malloc(count * sizeof *sh))) return WL_ERR_NOMEM;
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.shadow_rays, CL_TRUE, 0, count * sizeof *sh,
                               sh, 0, NULL, NULL));
  for (size_t j = 0; j < count; ++j) {
    if (sample_skip(d, j)) continue;
    wl_ray *ray = &d->rays[d->n++];
    ray->org = sh[j].org;
    ray->dir = sh[j].dir; /* dir.w: tmax */
    ray->org.s[3] = 0.0f;
  }
fail:
  free(sh);
  return err;
}
