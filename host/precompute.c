/* precompute.c: photon_estimates (render.h), what pm's shading needs once the maps exist:
 * the estimate's parameters, with integrator.precompute every photon's own k-NN radius for
 * the sample-point estimate (kernel pm_precompute; pm_splat in kernels/shared/pm.h), and the
 * volume estimate's radius. */
#include <math.h>
#include <stdlib.h>

#include "maths.h"
#include "render.h"

size_t wl_pm_precompute_items(uint32_t n, cl_uint *sub_level) {
  cl_uint h = 0; /* the last level */
  while ((n >> h) > 1u) ++h;
  cl_uint sub = h + 1u >= WL_PM_PRE_SUB ? h + 1u - WL_PM_PRE_SUB : 0u;
  size_t nsub = (size_t)1 << sub, ntop = nsub - 1;
  *sub_level = sub;
  return nsub + (ntop + WL_PM_PRE_RUN - 1) / WL_PM_PRE_RUN;
}

/* reach[2i] = (lo, r_i^2), reach[2i + 1] = (hi, 0) for the n photons ph in tree order with
 * squared radii rad[i].x: [lo, hi] bounds the balls of radius r_p of the photons p of node
 * i's subtree with r_p > 0 (lo = +inf, hi = -inf when there are none); heap order puts the
 * children 2i + 1, 2i + 2 after i. */
static void reach_boxes(const wl_photon *ph, const cl_float2 *rad, uint32_t n, cl_float4 *reach) {
  for (uint32_t i = n; i-- > 0;) {
    cl_float4 *lo = &reach[2 * (size_t)i], *hi = lo + 1;
    const float r2 = rad[i].s[0], r = sqrtf(r2);
    for (int a = 0; a < 3; ++a) {
      lo->s[a] = r2 > 0 ? ph[i].pos.s[a] - r : INFINITY;
      hi->s[a] = r2 > 0 ? ph[i].pos.s[a] + r : -INFINITY;
    }
    lo->s[3] = r2, hi->s[3] = 0;
    for (uint64_t c = 2 * (uint64_t)i + 1; c <= 2 * (uint64_t)i + 2 && c < n; ++c)
      for (int a = 0; a < 3; ++a) {
        lo->s[a] = fminf(lo->s[a], reach[2 * c].s[a]);
        hi->s[a] = fmaxf(hi->s[a], reach[2 * c + 1].s[a]);
      }
  }
}

/* Map m's estimate buffer est (n photons + 2n float4, pm_splat): pm_precompute finds every
 * photon's squared k-NN radius among the photons of `mask` (0 for the others; the picks'
 * k-NN estimates it also writes into est are overwritten), the host makes the subtrees'
 * reach boxes (reach_boxes), and the photons, then the boxes, are copied into est. */
static cl_int precompute_map(wl_renderer *r, int m, cl_uint n, cl_uint mask, cl_mem est) {
  cl_int err = CL_SUCCESS;
  wl_cl *cl = r->cl;
  const wl_estimate_params *e = &r->est.ep;
  const cl_int k = r->s->pm.k;
  const size_t bytes = (size_t)n * sizeof(cl_float2), ph_bytes = (size_t)n * sizeof(wl_photon);
  cl_mem rad = NULL, src = r->b.all[photon_store_id(m)];
  cl_float2 *host = malloc(bytes);
  wl_photon *ph = malloc(ph_bytes);
  cl_float4 *reach = malloc(2 * (size_t)n * sizeof *reach);
  if (!host || !ph || !reach) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, bytes, NULL, &rad));
  cl_uint sub;
  const size_t items = wl_pm_precompute_items(n, &sub);
  CL_CHECK(wl_cl_args(r->k.pm_precompute, 10, WL_ARG(src), WL_ARG(n), WL_ARG(mask), WL_ARG(k),
                      WL_ARG(e->max_r2), WL_ARG(e->cone_k), WL_ARG(e->flat), WL_ARG(sub),
                      WL_ARG(rad), WL_ARG(est)));
  CL_CHECK(wl_cl_run1d(cl, r->k.pm_precompute, items, r->local));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, rad, CL_TRUE, 0, bytes, host, 0, NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, src, CL_TRUE, 0, ph_bytes, ph, 0, NULL, NULL));
  reach_boxes(ph, host, n, reach);
  CL_CHECK(clEnqueueCopyBuffer(cl->queue, src, est, 0, 0, ph_bytes, 0, NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, est, CL_TRUE, ph_bytes, 2 * (size_t)n * sizeof *reach,
                                reach, 0, NULL, NULL));
fail:
  if (rad) wl_cl_release(cl, &rad, bytes);
  free(host);
  free(ph);
  free(reach);
  return err;
}

/* Both maps' estimate buffers (precompute_map), the maps the shading reads. */
static cl_int precompute_irradiance(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const double t0 = wl_now();
  for (int m = 0; m < 2; ++m) {
    const int id = m ? WL_BUF_caustic_irradiance : WL_BUF_global_irradiance;
    const cl_uint n = r->count[m];
    /* the photons whose radii the estimates read: those of every mask pm_shade uses */
    const cl_uint gmask = r->est.ep.final_gather ? WL_PHF_ANY
                          : WL_PHF_INDIRECT |
                                (wl_features_global_caustics(&r->feat) ? WL_PHF_CAUSTIC : 0u);
    const cl_uint mask = m == 1 ? WL_PHF_CAUSTIC : gmask;
    r->b.bytes[id] = (n ? n : 1) * (sizeof(wl_photon) + 2 * sizeof(cl_float4));
    CL_CHECK(wl_cl_buffer(r->cl, CL_MEM_READ_WRITE, r->b.bytes[id], NULL, &r->b.all[id]));
    if (!n) continue;
    CL_CHECK(precompute_map(r, m, n, mask, r->b.all[id]));
  }
  CL_CHECK(clFinish(r->cl->queue));
  r->st->precompute_ms = (wl_now() - t0) * 1e3;
  r->est.est_map[0] = r->b.global_irradiance;
  r->est.est_map[1] = r->b.caustic_irradiance;
fail:
  return err;
}

static int cmp_float(const void *a, const void *b) {
  float x = *(const float *)a, y = *(const float *)b;
  return (x > y) - (x < y);
}

/* The box where the volume photons are, for the automatic volume radius: per axis from the
 * 1st to the 99th percentile of (a sample of up to 2^16 of) their coordinates, clipped to the
 * scene's bounds (photons that wander off into an unbounded medium do not count), and how
 * many photons lie in it. */
static void volume_box(const wl_photon *vp, uint32_t n, const float smin[3],
                       const float smax[3], double lo[3], double hi[3], uint32_t *inside) {
  enum { SAMPLE = 1 << 16 };
  static float xs[SAMPLE];
  uint32_t step = n > SAMPLE ? n / SAMPLE : 1, m = 0;
  for (int a = 0; a < 3; ++a) {
    m = 0;
    for (uint32_t i = 0; i < n && m < SAMPLE; i += step) xs[m++] = vp[i].pos.s[a];
    qsort(xs, m, sizeof xs[0], cmp_float);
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

/* The volume estimate's radius: given, or the radius of a sphere that would hold k photons
 * if the volume photons filled their box evenly, at most a tenth of the scene. */
static cl_int volume_radius(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  const uint32_t n = r->count[2];
  r->est.ep.vol_r = (cl_float)s->pm.volume_radius;
  r->est.ep.vol_steps = (cl_uint)s->pm.volume_steps;
  if (!r->caps.volume_photons) return CL_SUCCESS;
  if (!(r->est.ep.vol_r > 0)) {
    r->est.ep.vol_r = (cl_float)r->st->max_radius;
    if (n > 0) {
      wl_photon *vp = malloc(n * sizeof *vp);
      if (!vp) return WL_ERR_NOMEM;
      err = clEnqueueReadBuffer(r->cl->queue, r->b.volume_map, CL_TRUE, 0, n * sizeof *vp, vp,
                                0, NULL, NULL);
      if (err != CL_SUCCESS) {
        free(vp);
        CL_CHECK(err);
      }
      double lo[3], hi[3];
      uint32_t inside;
      volume_box(vp, n, s->bounds_min, s->bounds_max, lo, hi, &inside);
      free(vp);
      const double scale = r->fp.scene_scale, floor_m = 1e-3 * scale;
      double vol = 1;
      for (int a = 0; a < 3; ++a) vol *= (hi[a] - lo[a]) > floor_m ? hi[a] - lo[a] : floor_m;
      double rad = cbrt(3.0 * s->pm.k * vol / (4.0 * WL_PI * (inside ? inside : 1)));
      if (rad > 0.1 * scale) rad = 0.1 * scale;
      if (rad > 0) r->est.ep.vol_r = (cl_float)rad;
    }
  }
  r->st->volume_radius = r->est.ep.vol_r;
fail:
  return err;
}

cl_int photon_estimates(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  wl_estimate_params *e = &r->est.ep;
  e->max_r2 = (cl_float)(r->st->max_radius * r->st->max_radius);
  e->cone_k = (cl_float)s->pm.cone_k;
  /* ellipsoid e in [0,1): the normal axis shrinks to (1 - e) of the radius */
  e->flat = (cl_float)(s->pm.ellipsoid > 0
                           ? 1.0 / ((1 - s->pm.ellipsoid) * (1 - s->pm.ellipsoid)) - 1
                           : 0.0);
  e->final_gather = (cl_uint)s->pm.final_gather;
  e->alpha = (cl_float)s->pm.alpha;
  e->n_gmap = r->count[0], e->n_cmap = r->count[1], e->n_vmap = r->count[2];
  r->est.est_map[0] = r->b.global_map, r->est.est_map[1] = r->b.caustic_map;
  if (r->caps.precompute) CL_CHECK(precompute_irradiance(r));
  CL_CHECK(volume_radius(r));
  CL_CHECK(render_buffer(r, WL_BUF_estimate_params, CL_MEM_READ_ONLY, e));
fail:
  return err;
}
