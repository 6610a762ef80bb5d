/* lightmesh.c: the light mesh on the device (contract in lightmesh.h; kernels in
 * kernels/lightmesh.cl; receivers and casters from lightmesh_geom.c).
 * Open: geometry, the program (the scene's feature options), the buffers. Frame: the suns'
 * irradiance and directions, accumulators zeroed, lm_vertices -> lm_splat -> lm_resolve, the
 * stats read back (64 bytes). */
#include "lightmesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lightmesh_geom.h"
#include "maths.h"
#include "render.h"
#include "wl_log.h"

#define LM_LOCAL 64
#define LM_VREC 2 /* float4s a vertex record (lightmesh.cl) */
#define LM_NSTATS 16
#define LM_BLUR_MAX 16   /* blur radius cap (texels) */
#define LM_WTS_MAX ((2 * (LM_BLUR_MAX + 1) + 1) * (2 * (LM_BLUR_MAX + 1) + 1))
#define LM_WTS_SUB 8     /* supersamples a side of a tap's texel */

struct wl_lightmesh {
  lm_geom g;
  cl_kernel k_vert, k_splat, k_resolve;
  cl_mem recv_buf, tex_buf, tri_recv_buf, acc_buf, racc_buf, stats_buf;
  cl_mem cvert_buf, ctri_buf, rec_buf, suns_buf, esun_buf, wts_buf;
  size_t bytes[12];
  cl_float4 recv[5 * LM_MAX_RECEIVERS]; /* the device's copy (blur fields per frame) */
  float wts[LM_MAX_RECEIVERS * LM_WTS_MAX]; /* the blur's tap weights, per receiver */
  uint32_t blur_capped;
  uint32_t nsun, suns[64];
  float alpha_w;  /* the suns' largest angular radius in the water (rad) */
  double scale;   /* fixed point: units per W */
};

/* The device layout of the receivers (kernels/shared/lightmesh.h). */
static void pack_receivers(const lm_geom *g, cl_float4 *out) {
  for (uint32_t r = 0; r < g->nrecv; ++r) {
    const wl_lm_receiver *v = &g->recv[r];
    cl_float4 *R = out + 5 * r;
    memset(R, 0, 5 * sizeof *R);
    for (int a = 0; a < 3; ++a) {
      R[0].s[a] = (float)v->origin[a];
      R[1].s[a] = (float)v->eu[a];
      R[2].s[a] = (float)v->ev[a];
      R[3].s[a] = (float)v->n[a];
    }
    R[0].s[3] = (float)v->h;
    memcpy(&R[1].s[3], &v->nu, 4);
    memcpy(&R[2].s[3], &v->nv, 4);
    memcpy(&R[3].s[3], &v->first, 4);
    R[4].s[0] = (float)wl_v3_dot(v->n, v->origin);
  }
}

/* The suns, their largest angular radius in the water, the fixed point's scale. */
static void suns_and_scale(const wl_scene *s, struct wl_lightmesh *lm) {
  double e_max = 0, r_max = 0;
  lm->nsun = 0;
  for (size_t i = 0; i < s->num_lights && lm->nsun < 64; ++i) {
    const wl_light *l = &s->lights[i];
    if (l->type != WL_LIGHT_SUN) continue;
    lm->suns[lm->nsun++] = (uint32_t)i;
    const double cmax = l->p0.s[3], omega = cmax < 1 ? l->n_area.s[3] : 1;
    for (int a = 0; a < 3; ++a) e_max += l->radiance.s[a] * omega;
    r_max = fmax(r_max, acos(fmin(1.0, cmax)));
  }
  double eta = 1.0 / 1.33; /* the first caster's ior_out / ior_in */
  if (lm->g.nct) {
    const wl_material *m = &s->materials[s->tris[lm->g.ctri[0].s[3]].mat];
    if (m->ior_in > 0) eta = m->ior_out / m->ior_in;
  }
  lm->alpha_w = (float)asin(fmin(1.0, sin(r_max) * eta));
  /* every splat's flux <= E A over the casters: room for 4x their area (at rest), in 2^56
   * units, a power of two (exact inverse) that no frame's geometry changes */
  const double bound = 4.0 * e_max * (lm->g.caster_area > 0 ? lm->g.caster_area : 1.0);
  lm->scale = bound > 0 ? ldexp(1.0, 56 - (int)ceil(log2(bound))) : 1.0;
}

static int has_int64_atomics(wl_cl *cl) {
  char ext[8192] = "";
  clGetDeviceInfo(cl->device, CL_DEVICE_EXTENSIONS, sizeof ext - 1, ext, NULL);
  return strstr(ext, "cl_khr_int64_base_atomics") != NULL;
}

/* Makes buffer slot i of lm (bytes, from host or NULL). */
static cl_int lm_buffer(wl_renderer *r, int i, cl_mem *m, size_t bytes, const void *host) {
  r->lm->bytes[i] = bytes ? bytes : 16;
  return wl_cl_buffer(r->cl, CL_MEM_READ_WRITE, r->lm->bytes[i], host, m);
}

static cl_int lm_buffers(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  struct wl_lightmesh *lm = r->lm;
  const lm_geom *g = &lm->g;
  cl_float4 recv[5 * LM_MAX_RECEIVERS];
  memset(recv, 0, sizeof recv);
  pack_receivers(g, recv);
  const size_t ntex = g->ntex ? g->ntex : 1, ns = lm->nsun ? lm->nsun : 1;
  CL_CHECK(lm_buffer(r, 0, &lm->recv_buf, sizeof recv, recv));
  CL_CHECK(lm_buffer(r, 1, &lm->tex_buf, ntex * sizeof(cl_float4), NULL));
  CL_CHECK(lm_buffer(r, 2, &lm->tri_recv_buf, r->s->num_tris * sizeof(cl_uint), g->tri_recv));
  CL_CHECK(lm_buffer(r, 3, &lm->acc_buf, 3 * ntex * sizeof(cl_ulong), NULL));
  CL_CHECK(lm_buffer(r, 4, &lm->racc_buf, 2 * LM_MAX_RECEIVERS * sizeof(cl_ulong), NULL));
  CL_CHECK(lm_buffer(r, 5, &lm->stats_buf, LM_NSTATS * sizeof(cl_uint), NULL));
  CL_CHECK(lm_buffer(r, 6, &lm->cvert_buf, g->ncv * sizeof(cl_uint2), g->cvert));
  CL_CHECK(lm_buffer(r, 7, &lm->ctri_buf, g->nct * sizeof(cl_uint4), g->ctri));
  CL_CHECK(lm_buffer(r, 8, &lm->rec_buf, (size_t)g->ncv * ns * LM_VREC * sizeof(cl_float4),
                     NULL));
  CL_CHECK(lm_buffer(r, 9, &lm->suns_buf, ns * sizeof(cl_uint), lm->suns));
  CL_CHECK(lm_buffer(r, 10, &lm->esun_buf, 2 * ns * sizeof(cl_float4), NULL));
  CL_CHECK(lm_buffer(r, 11, &lm->wts_buf, LM_MAX_RECEIVERS * LM_WTS_MAX * sizeof(cl_float),
                     NULL));
  memcpy(lm->recv, recv, sizeof recv);
  const cl_float4 zero = {{0, 0, 0, 0}};
  CL_CHECK(clEnqueueFillBuffer(r->cl->queue, lm->tex_buf, &zero, sizeof zero, 0,
                               ntex * sizeof(cl_float4), 0, NULL, NULL));
fail:
  return err;
}

cl_int lightmesh_open(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  cl_program prog = NULL;
  if (!has_int64_atomics(r->cl)) {
    wl_logf("%s: integrator.caustics \"light_mesh\": the OpenCL device lacks "
            "cl_khr_int64_base_atomics (its deterministic sums need them)", r->s->path);
    return WL_ERR_SCENE;
  }
  if (!(r->lm = calloc(1, sizeof *r->lm))) return WL_ERR_NOMEM;
  struct wl_lightmesh *lm = r->lm;
  if (lm_find_casters(r->s, &lm->g) ||
      lm_find_receivers(r->s, r->s->pm.light_mesh_res, r->fp.scene_scale, &lm->g))
    return WL_ERR_NOMEM;
  suns_and_scale(r->s, lm);
  CL_CHECK(wl_cl_program(r->cl, "lightmesh.cl", r->st->options, &prog));
  CL_CHECK(wl_cl_kernel(r->cl, prog, "lm_vertices", &lm->k_vert));
  CL_CHECK(wl_cl_kernel(r->cl, prog, "lm_splat", &lm->k_splat));
  CL_CHECK(wl_cl_kernel(r->cl, prog, "lm_resolve", &lm->k_resolve));
  CL_CHECK(lm_buffers(r));
  r->st->lm_receivers = lm->g.nrecv;
  r->st->lm_texels = lm->g.ntex;
fail:
  return err;
}

/* The suns' normal irradiance (rgb) and direction, as the renderer's lights hold them now. */
static cl_int upload_suns(wl_renderer *r) {
  struct wl_lightmesh *lm = r->lm;
  cl_float4 e[2 * 64];
  memset(e, 0, sizeof e);
  for (uint32_t k = 0; k < lm->nsun; ++k) {
    const wl_light *l = &r->s->lights[lm->suns[k]];
    const float omega = l->p0.s[3] < 1.0f ? l->n_area.s[3] : 1.0f;
    for (int a = 0; a < 3; ++a) {
      e[2 * k].s[a] = l->radiance.s[a] * omega;
      e[2 * k + 1].s[a] = l->p0.s[a];
    }
  }
  return clEnqueueWriteBuffer(r->cl->queue, lm->esun_buf, CL_TRUE, 0,
                              2 * (lm->nsun ? lm->nsun : 1) * sizeof(cl_float4), e, 0, NULL,
                              NULL);
}

/* Tap weights of the sun's disk of radius rad (texels) on the lattice: the flux of a texel,
 * spread uniformly over it and then by the disk, shared among the texels it lands in
 * (LM_WTS_SUB^2 points in the texel times LM_WTS_SUB^2 points in the disk's square);
 * they sum to 1. (2m+1)^2 of them into w, row-major from (-m, -m); returns m. */
static int disk_weights(double rad, float *w) {
  if (!(rad > 1e-3)) {
    w[0] = 1;
    return 0;
  }
  const int m = (int)ceil(rad + 0.5), n = 2 * m + 1, S = LM_WTS_SUB;
  double sum = 0;
  for (int k = 0; k < n * n; ++k) w[k] = 0;
  for (int b = 0; b < S; ++b)
    for (int a = 0; a < S; ++a) {
      const double x = -0.5 + (a + 0.5) / S, y = -0.5 + (b + 0.5) / S;
      for (int q = 0; q < S; ++q)
        for (int p = 0; p < S; ++p) {
          const double ox = rad * (-1 + 2 * (p + 0.5) / S), oy = rad * (-1 + 2 * (q + 0.5) / S);
          if (ox * ox + oy * oy > rad * rad) continue;
          const int di = (int)floor(x + ox + 0.5), dj = (int)floor(y + oy + 0.5);
          w[(dj + m) * n + (di + m)] += 1;
          sum += 1;
        }
    }
  for (int k = 0; k < n * n; ++k) w[k] = (float)(w[k] / sum);
  return m;
}

/* The frame's blur radius per receiver from the splat's flux-weighted ray lengths (alpha_w
 * L / h, capped at LM_BLUR_MAX texels), its weights, into recv[r][4] and wts. */
static cl_int blur_weights(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  struct wl_lightmesh *lm = r->lm;
  cl_ulong racc[2 * LM_MAX_RECEIVERS];
  float *w = lm->wts;
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, lm->racc_buf, CL_TRUE, 0, sizeof racc, racc, 0,
                               NULL, NULL));
  lm->blur_capped = 0;
  for (uint32_t k = 0; k < lm->g.nrecv; ++k) {
    const double h = lm->g.recv[k].h;
    double rad = racc[2 * k] ? lm->alpha_w * ((double)racc[2 * k + 1] / (double)racc[2 * k]) / h
                             : 0;
    if (rad > LM_BLUR_MAX) rad = LM_BLUR_MAX, ++lm->blur_capped;
    const cl_uint m = (cl_uint)disk_weights(rad, w + k * LM_WTS_MAX), at = k * LM_WTS_MAX;
    lm->g.recv[k].blur_m = rad * h;
    cl_float4 *R4 = &lm->recv[5 * k + 4];
    R4->s[1] = (float)(rad * h);
    memcpy(&R4->s[2], &m, 4);
    memcpy(&R4->s[3], &at, 4);
  }
  CL_CHECK(clEnqueueWriteBuffer(r->cl->queue, lm->recv_buf, CL_TRUE, 0, sizeof lm->recv,
                                lm->recv, 0, NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(r->cl->queue, lm->wts_buf, CL_TRUE, 0,
                                lm->g.nrecv * LM_WTS_MAX * sizeof(float), w, 0, NULL, NULL));
fail:
  return err;
}

static cl_int run_kernels(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  struct wl_lightmesh *lm = r->lm;
  const lm_geom *g = &lm->g;
  wl_buffers *b = &r->b;
  const cl_uint ncv = g->ncv, nct = g->nct, ns = lm->nsun, nrecv = g->nrecv, ntex = g->ntex;
  const cl_float offset = 1e-5f * r->fp.scene_scale, scale = (cl_float)lm->scale;
  const cl_float inv = (cl_float)(1.0 / lm->scale);
  const int media = r->feat.media;
  CL_CHECK(wl_cl_args(lm->k_vert, 12, WL_ARG(lm->cvert_buf), WL_ARG(ncv), WL_ARG(lm->suns_buf),
                      WL_ARG(ns), WL_ARG(b->lights), WL_ARG(b->materials), WL_ARG(b->positions),
                      WL_ARG(b->normals), WL_ARG(b->bvh_nodes), WL_ARG(b->bvh_packets),
                      WL_ARG(offset), WL_ARG(lm->rec_buf)));
  CL_CHECK(wl_cl_run1d(r->cl, lm->k_vert, (size_t)ncv * ns, LM_LOCAL));
  CL_CHECK(wl_cl_args_at(lm->k_splat, 0, !media, 17, WL_ARG(lm->ctri_buf), WL_ARG(nct),
                         WL_ARG(lm->cvert_buf), WL_ARG(ncv), WL_ARG(ns), WL_ARG(lm->esun_buf),
                         WL_ARG(b->positions), WL_ARG(lm->rec_buf), WL_ARG(lm->recv_buf),
                         WL_ARG(b->bvh_nodes), WL_ARG(b->bvh_packets), WL_ARG(lm->tri_recv_buf),
                         WL_ARG(offset), WL_ARG(lm->acc_buf), WL_ARG(lm->racc_buf),
                         WL_ARG(lm->stats_buf), WL_ARG(scale)));
  if (media) CL_CHECK(wl_cl_args_at(lm->k_splat, 17, 1, 1, WL_ARG(b->media)));
  CL_CHECK(wl_cl_run1d(r->cl, lm->k_splat, (size_t)nct * ns, LM_LOCAL));
  if (ntex && nrecv) {
    CL_CHECK(blur_weights(r));
    CL_CHECK(wl_cl_args(lm->k_resolve, 7, WL_ARG(lm->acc_buf), WL_ARG(lm->recv_buf),
                        WL_ARG(nrecv), WL_ARG(ntex), WL_ARG(inv), WL_ARG(lm->wts_buf),
                        WL_ARG(lm->tex_buf)));
    CL_CHECK(wl_cl_run1d(r->cl, lm->k_resolve, ntex, LM_LOCAL));
  }
  CL_CHECK(clFinish(r->cl->queue));
fail:
  return err;
}

/* The frame's figures into the stats. */
static cl_int read_stats(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  struct wl_lightmesh *lm = r->lm;
  cl_uint st[LM_NSTATS];
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, lm->stats_buf, CL_TRUE, 0, sizeof st, st, 0, NULL,
                               NULL));
  cl_ulong in, off;
  memcpy(&in, st + 8, sizeof in);
  memcpy(&off, st + 10, sizeof off);
  wl_render_stats *s = r->st;
  s->lm_triangles = st[0], s->lm_focus_splats = st[1], s->lm_oversize_splats = st[2];
  s->lm_blur_capped = lm->blur_capped, s->lm_unreached = st[4];
  s->lm_flux_w = (double)in / lm->scale;
  s->lm_flux_off_w = (double)off / lm->scale;
  s->lm_blur_m = 0;
  for (uint32_t k = 0; k < lm->g.nrecv; ++k) s->lm_blur_m = fmax(s->lm_blur_m, lm->g.recv[k].blur_m);
fail:
  return err;
}

cl_int lightmesh_frame(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  struct wl_lightmesh *lm = r->lm;
  const double t0 = wl_now();
  const cl_ulong zero = 0;
  const cl_uint zu = 0;
  cl_command_queue q = r->cl->queue;
  CL_CHECK(upload_suns(r));
  CL_CHECK(clEnqueueFillBuffer(q, lm->acc_buf, &zero, sizeof zero, 0, lm->bytes[3], 0, NULL,
                               NULL));
  CL_CHECK(clEnqueueFillBuffer(q, lm->racc_buf, &zero, sizeof zero, 0, lm->bytes[4], 0, NULL,
                               NULL));
  CL_CHECK(clEnqueueFillBuffer(q, lm->stats_buf, &zu, sizeof zu, 0, lm->bytes[5], 0, NULL,
                               NULL));
  if (lm->g.nct && lm->nsun) CL_CHECK(run_kernels(r));
  CL_CHECK(read_stats(r));
  r->st->lm_s = wl_now() - t0;
  r->st->lm_receivers = lm->g.nrecv;
  r->st->lm_texels = lm->g.ntex;
fail:
  return err;
}

cl_int lightmesh_bind_shade(wl_renderer *r, cl_kernel k, int first, int last) {
  return wl_cl_args_at(k, first, last, 3, WL_ARG(r->lm->recv_buf), WL_ARG(r->lm->tex_buf),
                       WL_ARG(r->lm->tri_recv_buf));
}

cl_int lightmesh_bind_photons(wl_renderer *r, cl_kernel k, int first, int last) {
  return wl_cl_args_at(k, first, last, 1, WL_ARG(r->lm->tri_recv_buf));
}

void lightmesh_close(wl_renderer *r) {
  struct wl_lightmesh *lm = r->lm;
  if (!lm) return;
  cl_kernel *ks[3] = {&lm->k_vert, &lm->k_splat, &lm->k_resolve};
  for (int i = 0; i < 3; ++i)
    if (*ks[i]) clReleaseKernel(*ks[i]);
  cl_mem *ms[12] = {&lm->recv_buf, &lm->tex_buf, &lm->tri_recv_buf, &lm->acc_buf,
                    &lm->racc_buf, &lm->stats_buf, &lm->cvert_buf, &lm->ctri_buf,
                    &lm->rec_buf, &lm->suns_buf, &lm->esun_buf, &lm->wts_buf};
  for (int i = 0; i < 12; ++i) wl_cl_release(r->cl, ms[i], lm->bytes[i]);
  lm_geom_free(&lm->g);
  free(lm);
  r->lm = NULL;
}

/* Reads the frame's lightmap back into out. */
static cl_int read_result(wl_renderer *r, wl_lm_result *out) {
  cl_int err = CL_SUCCESS;
  const lm_geom *g = &r->lm->g;
  out->nrecv = g->nrecv, out->ntex = g->ntex;
  out->recv = malloc((g->nrecv ? g->nrecv : 1) * sizeof *out->recv);
  out->texels = malloc((g->ntex ? g->ntex : 1) * 4 * sizeof *out->texels);
  out->tri_recv = malloc((r->s->num_tris ? r->s->num_tris : 1) * sizeof *out->tri_recv);
  if (!out->recv || !out->texels || !out->tri_recv) return WL_ERR_NOMEM;
  memcpy(out->recv, g->recv, g->nrecv * sizeof *out->recv);
  memcpy(out->tri_recv, g->tri_recv, r->s->num_tris * sizeof *out->tri_recv);
  if (g->ntex)
    CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->lm->tex_buf, CL_TRUE, 0,
                                 g->ntex * sizeof(cl_float4), out->texels, 0, NULL, NULL));
fail:
  return err;
}

cl_int wl_light_mesh_compute(wl_cl *cl, const wl_scene *s, wl_lm_result *out,
                             wl_render_stats *st) {
  wl_renderer r;
  const wl_render_opts o = {0};
  memset(out, 0, sizeof *out);
  cl_int err = render_open(&r, cl, s, &o, NULL, st);
  if (err == CL_SUCCESS && !r.lm) {
    wl_logf("%s: no light mesh: it needs integrator.type \"pm\", integrator.caustics "
            "\"light_mesh\" and a smooth dielectric", s->path);
    err = WL_ERR_SCENE;
  }
  if (err == CL_SUCCESS) err = lightmesh_frame(&r);
  if (err == CL_SUCCESS) err = read_result(&r, out);
  render_close(&r);
  if (err != CL_SUCCESS) wl_lm_result_free(out);
  return err;
}

void wl_lm_result_free(wl_lm_result *r) {
  free(r->recv);
  free(r->texels);
  free(r->tri_recv);
  memset(r, 0, sizeof *r);
}
