/* animate.c: an animation's frames through one kept renderer (contract in animate.h).
 *
 * Open: the oceans (clFFT plans baked once). First move: wl_scene_apply_ocean on the host,
 * render_open with writable geometry buffers, then what the later moves need: the refit's
 * lists (moving = the oceans' triangles), ocean_place's kernel and each ocean's rest
 * coordinates on the device, and the bounds of the specular triangles that do not move.
 * Later moves: per ocean evaluate (device only) -> ocean_place -> one refit -> the bounds
 * read back -> scene bounds, suns' powers, photon aim, frame parameters and lights uploaded.
 * Render: the stats of the open (first frame) or a fresh set (later ones, with the refit as
 * the BVH time), render_frame_reset, render_run. */
#include "animate.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bvh_refit.h"
#include "ocean.h"
#include "render.h"
#include "wl_log.h"

#define PLACE_WG 64 /* kernels/ocean_place.cl's work-group */

struct wl_anim {
  wl_cl *cl;
  wl_scene *s;
  wl_render_opts opts;       /* the renderer's (r.o points here) */
  wl_render_limits lim;
  double fps;
  int host_mirror, opened, place_double;
  wl_ocean **oceans;
  wl_renderer r;
  wl_render_stats open_st;   /* what render_open measured (the first frame's stats) */
  int frames_rendered;
  wl_bvh_refit refit;
  cl_kernel k_place;
  cl_mem *rest_buf;          /* per ocean: x of its nx columns, then z of its nz rows */
  size_t *rest_bytes;
  cl_mem bounds_buf;         /* per ocean 6 int keys: min xyz, max xyz */
  unsigned char *moving;     /* per triangle: in an ocean */
  int spec_any;              /* specular triangles that do not move, and their bounds */
  float spec_lo[3], spec_hi[3];
  double move_s, refit_s;
};

static double ocean_time(const wl_anim *a, size_t i, int frame) {
  return a->s->oceans[i].time_s + frame / a->fps;
}

cl_int wl_anim_open(wl_cl *cl, wl_scene *s, const wl_render_opts *o,
                    const wl_render_limits *lim, const wl_anim_desc *d, wl_anim **out) {
  cl_int err = CL_SUCCESS;
  wl_anim *a = calloc(1, sizeof *a);
  *out = NULL;
  if (!a) return WL_ERR_NOMEM;
  a->cl = cl, a->s = s, a->opts = *o;
  a->opts.dynamic_geometry = 1;
  if (lim) a->lim = *lim;
  a->fps = d && d->fps > 0 ? d->fps : 24;
  a->host_mirror = d ? d->host_mirror : 0;
  if (s->num_oceans && !(a->oceans = calloc(s->num_oceans, sizeof *a->oceans))) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  for (size_t i = 0; i < s->num_oceans; ++i)
    if ((err = wl_ocean_create(cl, &s->oceans[i].desc, &a->oceans[i])) != CL_SUCCESS) {
      wl_logf("%s: ocean %zu: setup failed: %s", s->path, i, wl_cl_err_name(err));
      goto fail;
    }
  *out = a;
  return CL_SUCCESS;
fail:
  wl_anim_close(a);
  return err;
}

/* Each ocean's rest coordinates (as wl_scene_ocean_coord gives them) on the device. */
static cl_int upload_rest(wl_anim *a) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = a->s;
  const size_t real = a->place_double ? sizeof(double) : sizeof(float);
  void *host = NULL;
  for (size_t i = 0; i < s->num_oceans; ++i) {
    const wl_scene_ocean *so = &s->oceans[i];
    a->rest_bytes[i] = (so->nx + so->nz) * real;
    if (!(host = malloc(a->rest_bytes[i]))) return WL_ERR_NOMEM;
    for (size_t k = 0; k < so->nx + so->nz; ++k) {
      const double v = k < so->nx ? wl_scene_ocean_coord(so, 0, k)
                                  : wl_scene_ocean_coord(so, 1, k - so->nx);
      if (a->place_double) ((double *)host)[k] = v;
      else ((float *)host)[k] = (float)v;
    }
    CL_CHECK(wl_cl_buffer(a->cl, CL_MEM_READ_ONLY, a->rest_bytes[i], host, &a->rest_buf[i]));
    free(host);
    host = NULL;
  }
fail:
  free(host);
  return err;
}

/* What the device moves need, made once after the renderer is open. */
static cl_int prepare_moves(wl_anim *a) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = a->s;
  const size_t no = s->num_oceans;
  cl_program prog = NULL;
  cl_device_fp_config fp64 = 0;
  if (!(a->moving = calloc(s->num_tris ? s->num_tris : 1, 1)) ||
      !(a->rest_buf = calloc(no, sizeof *a->rest_buf)) ||
      !(a->rest_bytes = calloc(no, sizeof *a->rest_bytes)))
    return WL_ERR_NOMEM;
  for (size_t i = 0; i < no; ++i)
    memset(a->moving + s->oceans[i].first_tri, 1, s->oceans[i].num_tris);
  a->spec_any = render_specular_bounds(s, a->moving, a->spec_lo, a->spec_hi);
  CL_CHECK(wl_bvh_refit_create(a->cl, &a->r.bvh, a->moving, s->num_tris, &a->refit));
  CL_CHECK(clGetDeviceInfo(a->cl->device, CL_DEVICE_DOUBLE_FP_CONFIG, sizeof fp64, &fp64, NULL));
  a->place_double = fp64 != 0;
  CL_CHECK(wl_cl_program(a->cl, "ocean_place.cl",
                         a->place_double ? "-DPLACE_DOUBLE=1" : "-DPLACE_DOUBLE=0", &prog));
  CL_CHECK(wl_cl_kernel(a->cl, prog, "ocean_place", &a->k_place));
  CL_CHECK(wl_cl_buffer(a->cl, CL_MEM_READ_WRITE, 6 * no * sizeof(cl_int), NULL,
                        &a->bounds_buf));
  CL_CHECK(upload_rest(a));
fail:
  return err;
}

/* The first move: the host places the sea, the renderer opens. */
static cl_int first_move(wl_anim *a, int frame) {
  cl_int err = CL_SUCCESS;
  wl_scene *s = a->s;
  for (size_t i = 0; i < s->num_oceans; ++i)
    if ((err = wl_scene_apply_ocean(s, i, a->oceans[i], ocean_time(a, i, frame))) != CL_SUCCESS) {
      wl_logf("%s: ocean %zu: evaluation failed: %s", s->path, i, wl_cl_err_name(err));
      return err;
    }
  a->opened = 1; /* render_close is due from here, whatever render_open does */
  if ((err = render_open(&a->r, a->cl, s, &a->opts, &a->lim, &a->open_st)) != CL_SUCCESS)
    return err;
  return s->num_oceans ? prepare_moves(a) : CL_SUCCESS;
}

/* Ocean i at frame `frame` into the renderer's vertex and normal buffers (and its bounds'
 * keys into bounds_buf). */
static cl_int place_ocean(wl_anim *a, size_t i, int frame) {
  cl_int err = CL_SUCCESS;
  const wl_scene_ocean *so = &a->s->oceans[i];
  const cl_uint n = (cl_uint)so->desc.resolution, nx = (cl_uint)so->nx, nz = (cl_uint)so->nz;
  const int64_t nn = n;
  const cl_uint col0 = (cl_uint)(((so->first_i + nn / 2) % nn + nn) % nn);
  const cl_uint row0 = (cl_uint)(((so->first_j + nn / 2) % nn + nn) % nn);
  const cl_uint first = (cl_uint)so->first_vert;
  const cl_int init[6] = {INT_MAX, INT_MAX, INT_MAX, INT_MIN, INT_MIN, INT_MIN};
  const cl_uint at = (cl_uint)(6 * i);
  cl_mem disp, nrm;
  CL_CHECK(wl_ocean_evaluate(a->oceans[i], ocean_time(a, i, frame), NULL));
  wl_ocean_device_fields(a->oceans[i], &disp, &nrm);
  CL_CHECK(clEnqueueWriteBuffer(a->cl->queue, a->bounds_buf, CL_TRUE, at * sizeof(cl_int),
                                sizeof init, init, 0, NULL, NULL));
  const double y = so->y_m;
  const float yf = (float)so->y_m;
  CL_CHECK(wl_cl_args_at(a->k_place, 0, 0, 3, WL_ARG(disp), WL_ARG(nrm),
                         WL_ARG(a->rest_buf[i])));
  if (a->place_double) CL_CHECK(clSetKernelArg(a->k_place, 3, sizeof y, &y));
  else CL_CHECK(clSetKernelArg(a->k_place, 3, sizeof yf, &yf));
  CL_CHECK(wl_cl_args_at(a->k_place, 4, 1, 10, WL_ARG(n), WL_ARG(nx), WL_ARG(nz), WL_ARG(col0),
                         WL_ARG(row0), WL_ARG(first), WL_ARG(a->r.b.positions),
                         WL_ARG(a->r.b.normals), WL_ARG(a->bounds_buf), WL_ARG(at)));
  CL_CHECK(wl_cl_run1d(a->cl, a->k_place, so->nx * so->nz, PLACE_WG));
fail:
  return err;
}

/* A foaming ocean's coverage lives in its normals' w (scene.h), which ocean_place does not
 * compute: the host evaluates the sea with its foam (wl_scene_apply_ocean) and its normals
 * replace the device's. The positions are ocean_place's, equal to the host's. */
static cl_int foam_to_device(wl_anim *a, size_t i, int frame) {
  cl_int err = CL_SUCCESS;
  const wl_scene_ocean *so = &a->s->oceans[i];
  CL_CHECK(wl_scene_apply_ocean(a->s, i, a->oceans[i], ocean_time(a, i, frame)));
  CL_CHECK(clEnqueueWriteBuffer(a->cl->queue, a->r.b.normals, CL_TRUE,
                                so->first_vert * sizeof *a->s->nrm,
                                so->nx * so->nz * sizeof *a->s->nrm,
                                a->s->nrm + so->first_vert, 0, NULL, NULL));
fail:
  return err;
}

static float key_float(cl_int k) {
  const cl_int i = k < 0 ? k ^ 0x7fffffff : k;
  float f;
  memcpy(&f, &i, sizeof f);
  return f;
}

/* After the device moved the oceans: the scene's bounds (the refit root's lanes), the suns'
 * powers, the caustic photons' target (the static specular bounds and the specular oceans'),
 * uploaded. */
static cl_int follow_bounds(wl_anim *a) {
  cl_int err = CL_SUCCESS;
  wl_scene *s = a->s;
  wl_renderer *r = &a->r;
  wl_bvh4_node root;
  cl_int *keys = malloc(6 * s->num_oceans * sizeof *keys);
  if (!keys) return WL_ERR_NOMEM;
  CL_CHECK(clEnqueueReadBuffer(a->cl->queue, r->b.bvh_nodes, CL_TRUE, 0, sizeof root, &root, 0,
                               NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(a->cl->queue, a->bounds_buf, CL_TRUE, 0,
                               6 * s->num_oceans * sizeof *keys, keys, 0, NULL, NULL));
  float lo[3], hi[3];
  const wl_f4 *mn[3] = {&root.min_x, &root.min_y, &root.min_z};
  const wl_f4 *mx[3] = {&root.max_x, &root.max_y, &root.max_z};
  for (int ax = 0; ax < 3; ++ax) {
    lo[ax] = INFINITY, hi[ax] = -INFINITY;
    for (int k = 0; k < 4; ++k) {
      if (mn[ax]->s[k] < lo[ax]) lo[ax] = mn[ax]->s[k];
      if (mx[ax]->s[k] > hi[ax]) hi[ax] = mx[ax]->s[k];
    }
  }
  wl_scene_bounds_moved(s, lo, hi);
  if (r->caps.photons) {
    int any = a->spec_any;
    float slo[3], shi[3];
    memcpy(slo, a->spec_lo, sizeof slo);
    memcpy(shi, a->spec_hi, sizeof shi);
    for (size_t i = 0; i < s->num_oceans; ++i) {
      const wl_u32 mat = s->tris[s->oceans[i].first_tri].mat;
      if (mat >= s->num_materials || !wl_material_is_specular(&s->materials[mat])) continue;
      for (int ax = 0; ax < 3; ++ax) {
        const float ol = key_float(keys[6 * i + ax]), oh = key_float(keys[6 * i + 3 + ax]);
        if (!any || ol < slo[ax]) slo[ax] = ol;
        if (!any || oh > shi[ax]) shi[ax] = oh;
      }
      any = 1;
    }
    render_photon_aim(r, any, slo, shi);
  }
  CL_CHECK(render_upload_moved(r));
fail:
  free(keys);
  return err;
}

/* Reads the renderer's positions and normals back into the scene. */
static cl_int mirror_to_host(wl_anim *a) {
  cl_int err = CL_SUCCESS;
  const size_t bytes = a->s->num_verts * sizeof(wl_f4);
  CL_CHECK(clEnqueueReadBuffer(a->cl->queue, a->r.b.positions, CL_TRUE, 0, bytes, a->s->pos, 0,
                               NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(a->cl->queue, a->r.b.normals, CL_TRUE, 0, bytes, a->s->nrm, 0,
                               NULL, NULL));
fail:
  return err;
}

cl_int wl_anim_move(wl_anim *a, int frame) {
  cl_int err = CL_SUCCESS;
  const double t0 = wl_now();
  a->refit_s = 0;
  if (!a->opened) {
    err = first_move(a, frame);
    a->move_s = wl_now() - t0;
    return err;
  }
  if (!a->s->num_oceans) return CL_SUCCESS;
  for (size_t i = 0; i < a->s->num_oceans; ++i) {
    CL_CHECK(place_ocean(a, i, frame));
    if (a->s->oceans[i].foam) CL_CHECK(foam_to_device(a, i, frame));
  }
  double ms = 0;
  CL_CHECK(wl_bvh_refit_run(&a->refit, a->r.b.bvh_nodes, a->r.b.bvh_packets, a->r.b.triangles,
                            a->r.b.positions, &ms));
  a->refit_s = ms * 1e-3;
  CL_CHECK(follow_bounds(a));
  if (a->host_mirror) CL_CHECK(mirror_to_host(a));
  a->move_s = wl_now() - t0;
fail:
  return err;
}

cl_int wl_anim_render(wl_anim *a, const wl_render_opts *o, const wl_checkpoint_hook *hook,
                      float **rgb, wl_render_stats *st) {
  cl_int err = CL_SUCCESS;
  *rgb = NULL;
  if (!a->opened) return WL_ERR_ARGS;
  *st = a->open_st;
  a->opts.progress = o ? o->progress : NULL;
  a->opts.progress_user = o ? o->progress_user : NULL;
  a->r.o = &a->opts;
  if (a->frames_rendered++ == 0) {
    a->r.st = st;
  } else {
    st->compile_s = 0, st->upload_s = 0;
    st->bvh_ms = a->refit_s * 1e3; /* the refit: what this frame spent on its BVH */
    CL_CHECK(render_frame_reset(&a->r, st));
  }
  CL_CHECK(render_run(&a->r, hook, rgb));
fail:
  return err;
}

void wl_anim_move_times(const wl_anim *a, double *move_s, double *refit_s) {
  if (move_s) *move_s = a->move_s;
  if (refit_s) *refit_s = a->refit_s;
}

void wl_anim_close(wl_anim *a) {
  if (!a) return;
  if (a->k_place) clReleaseKernel(a->k_place);
  wl_bvh_refit_release(&a->refit);
  for (size_t i = 0; a->rest_buf && i < a->s->num_oceans; ++i)
    wl_cl_release(a->cl, &a->rest_buf[i], a->rest_bytes[i]);
  wl_cl_release(a->cl, &a->bounds_buf, 6 * a->s->num_oceans * sizeof(cl_int));
  if (a->opened) render_close(&a->r);
  for (size_t i = 0; a->oceans && i < a->s->num_oceans; ++i) wl_ocean_destroy(a->oceans[i]);
  free(a->oceans);
  free(a->rest_buf);
  free(a->rest_bytes);
  free(a->moving);
  free(a);
}
