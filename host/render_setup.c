/* render_setup.c: render_open and render_close (render.h): from a scene to a renderer whose
 * program, kernels and buffers are ready for the stages, and back.
 *
 * Order: frame parameters and light tables (host), the BVH (host/bvh.c), the program built
 * with the scene's feature flags and its kernels, the memory plan (tiles halve until the
 * estimate fits the budget, else the render is refused before anything is allocated), then
 * the buffers. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lightmesh.h"
#include "maths.h"
#include "env_light.h"
#include "render.h"
#include "sheets.h"
#include "wl_log.h"

const char *const wl_buffer_names[WL_NUM_BUFFERS] = {
#define WL_BUF_NAME(name, kind, estimate) #name,
    WL_BUFFER_LIST(WL_BUF_NAME)
#undef WL_BUF_NAME
};

enum { KIND_GEOMETRY, KIND_FILM, KIND_QUEUES, KIND_PHOTONS, KIND_BORROWED };

static const int buffer_kind[WL_NUM_BUFFERS] = {
#define WL_BUF_KIND(name, kind, estimate) KIND_##kind,
    WL_BUFFER_LIST(WL_BUF_KIND)
#undef WL_BUF_KIND
};

double wl_buffer_estimate(const wl_buffer_sizes *z, int id) {
  switch (id) {
#define WL_BUF_CASE(name, kind, estimate) \
  case WL_BUF_##name:                     \
    return (double)(estimate);
    WL_BUFFER_LIST(WL_BUF_CASE)
#undef WL_BUF_CASE
  }
  return 0;
}

/* The staging buffer holds at most WL_PM_STAGING_SLOTS photons (64 MiB). */
#define WL_PM_STAGING_SLOTS ((size_t)1 << 21)
size_t photon_batch(size_t batch, uint32_t stride) {
  size_t b = WL_PM_STAGING_SLOTS / (stride ? stride : 1);
  if (b < 256) b = 256;
  return b < batch ? b : batch;
}

/* The sizes of a render with `tile` camera paths a tile. */
static void buffer_sizes(const wl_renderer *r, size_t tile, wl_buffer_sizes *z) {
  const wl_scene *s = r->s;
  memset(z, 0, sizeof *z);
  z->bvh_nodes = (double)r->bvh.num_nodes;
  z->bvh_packets = (double)r->bvh.num_packets;
  z->tris = (double)s->num_tris;
  z->verts = (double)s->num_verts;
  z->materials = (double)s->num_materials;
  z->lights = (double)s->num_lights;
  z->cdf_floats = (double)r->cdf_len;
  z->textures = (double)s->num_textures;
  z->media = r->feat.media ? (double)s->num_media : 0;
  z->npix = (double)r->npix;
  z->tile = (double)tile;
  z->batch = (double)(r->caps.photons && tile < WL_PM_BATCH ? WL_PM_BATCH : tile);
  z->photons = r->caps.photons;
  z->gathers = r->caps.gathers;
  z->precompute = r->caps.precompute;
  z->pm_err = r->caps.pm_err;
  z->textured = r->feat.textures;
  const double depth = s->max_depth < 4 ? s->max_depth : 4; /* bounces that store */
  if (r->caps.maps_once) {
    z->map_photons[0] = (double)s->pm.global_photons * depth;
    z->map_photons[1] = r->feat.caustic_map ? (double)s->pm.caustic_photons : 0.0;
  } else if (r->caps.maps_every_pass) {
    z->map_photons[0] = (double)s->pm.photons_per_pass * depth;
  }
  if (r->caps.photons) {
    const uint32_t stride = (uint32_t)s->max_depth;
    size_t pb = photon_batch((size_t)z->batch, stride);
    z->staging_paths = (double)pb;
    z->staging_slots = (double)pb * stride;
    z->staging_chunks = (double)((pb + WL_PH_CHUNK - 1) / WL_PH_CHUNK);
  }
}

/* Device memory by kind; the kd-tree build's scratch counts as photon memory. */
typedef struct {
  double kind[4], total;
} mem_plan;

static void plan_memory(const wl_renderer *r, size_t tile, mem_plan *m) {
  wl_buffer_sizes z;
  buffer_sizes(r, tile, &z);
  memset(m, 0, sizeof *m);
  for (int id = 0; id < WL_NUM_BUFFERS; ++id)
    if (buffer_kind[id] != KIND_BORROWED) m->kind[buffer_kind[id]] += wl_buffer_estimate(&z, id);
  for (int i = 0; i < 2; ++i)
    if (z.map_photons[i] > 0)
      m->kind[KIND_PHOTONS] += (double)wl_kdtree_scratch_bytes(
          (uint32_t)(z.map_photons[i] < 4e9 ? z.map_photons[i] : 4e9));
  m->total = m->kind[0] + m->kind[1] + m->kind[2] + m->kind[3];
}

/* Halves the tile until the estimate fits the budget; refuses the render when even a tile of
 * 4096 paths does not fit. */
static cl_int fit_memory(wl_renderer *r) {
  const size_t budget = wl_cl_budget(r->cl);
  const double in_use = (double)r->cl->device_bytes;
  mem_plan m;
  for (;;) {
    plan_memory(r, r->tile, &m);
    if (m.total + in_use <= budget || r->tile <= 4096) break;
    r->tile /= 2;
  }
  r->st->device_bytes_estimate = m.total;
  r->st->device_budget = budget;
  r->st->tile_pixels = r->tile;
  if (m.total + in_use <= budget) return CL_SUCCESS;
  const double mib = 1048576.0;
  wl_logf("%s: needs about %.1f MiB of device memory (geometry %.1f, film %.1f, ray queues "
          "%.1f, photon maps %.1f; %.1f already in use), over the budget of %.1f MiB "
          "(--max-memory, or the device's memory)", r->s->path, m.total / mib,
          m.kind[KIND_GEOMETRY] / mib, m.kind[KIND_FILM] / mib, m.kind[KIND_QUEUES] / mib,
          m.kind[KIND_PHOTONS] / mib, in_use / mib, budget / mib);
  return WL_ERR_DEVICE_MEMORY;
}

cl_int render_buffer(wl_renderer *r, int id, cl_mem_flags flags, const void *host) {
  wl_buffer_sizes z;
  buffer_sizes(r, r->tile, &z);
  r->b.bytes[id] = (size_t)wl_buffer_estimate(&z, id);
  return wl_cl_buffer(r->cl, flags, r->b.bytes[id], host, &r->b.all[id]);
}

cl_int render_stage(wl_renderer *r, cl_kernel k, size_t n, size_t local, double *acc) {
  cl_int err = CL_SUCCESS;
  double t0 = wl_now();
  CL_CHECK(wl_cl_run1d(r->cl, k, n, local));
  CL_CHECK(clFinish(r->cl->queue));
  *acc += wl_now() - t0;
fail:
  return err;
}

void render_note_buffers(wl_renderer *r) {
  for (int i = 0; i < WL_NUM_BUFFERS; ++i) r->st->buffer_bytes[i] = r->b.bytes[i];
  r->st->device_bytes_peak = r->cl->device_bytes_peak;
}

/* The pinhole camera's frame: cam_w forward, cam_u and cam_v the image plane's half extents. */
static cl_int camera_params(const wl_scene *s, wl_frame_params *fp) {
  const double *p = s->camera.position, *l = s->camera.look_at, *up = s->camera.up;
  double w[3] = {l[0] - p[0], l[1] - p[1], l[2] - p[2]};
  double wl = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (!(wl > 0)) return WL_ERR_SCENE;
  for (int i = 0; i < 3; ++i) w[i] /= wl;
  double rt[3] = {w[1] * up[2] - w[2] * up[1], w[2] * up[0] - w[0] * up[2],
                  w[0] * up[1] - w[1] * up[0]};
  double rl = sqrt(rt[0] * rt[0] + rt[1] * rt[1] + rt[2] * rt[2]);
  if (!(rl > 1e-12)) return WL_ERR_SCENE;
  for (int i = 0; i < 3; ++i) rt[i] /= rl;
  double v[3] = {rt[1] * w[2] - rt[2] * w[1], rt[2] * w[0] - rt[0] * w[2],
                 rt[0] * w[1] - rt[1] * w[0]};
  double th = tan(0.5 * s->camera.fov_deg * WL_PI / 180.0);
  double aspect = (double)s->width / (double)s->height;
  for (int i = 0; i < 3; ++i) {
    fp->cam_pos.s[i] = (float)p[i];
    fp->cam_w.s[i] = (float)w[i];
    fp->cam_u.s[i] = (float)(rt[i] * th * aspect);
    fp->cam_v.s[i] = (float)(v[i] * th);
  }
  return CL_SUCCESS;
}

/* A light's power for the selection: its own, or env_power for the environment. */
static double light_power(const wl_light *l, double env_power) {
  return l->type == WL_LIGHT_ENV ? env_power : l->power;
}

/* cdf over light power, last entry exactly 1, then the tail of tail_n floats (copied). */
static float *light_cdf(const wl_scene *s, const float *tail, size_t tail_n, double env_power,
                        float *total) {
  size_t n = s->num_lights ? s->num_lights : 1;
  float *c = malloc((n + tail_n) * sizeof *c);
  if (!c) return NULL;
  if (tail_n) memcpy(c + n, tail, tail_n * sizeof *c);
  double sum = 0, acc = 0;
  for (size_t i = 0; i < s->num_lights; ++i) sum += light_power(&s->lights[i], env_power);
  for (size_t i = 0; i < s->num_lights; ++i) {
    acc += light_power(&s->lights[i], env_power);
    c[i] = sum > 0 ? (float)(acc / sum) : (float)(i + 1) / (float)s->num_lights;
  }
  if (s->num_lights) c[s->num_lights - 1] = 1.0f;
  else c[0] = 1.0f;
  *total = (float)sum;
  return c;
}

cl_int render_frame_bounds(wl_renderer *r) {
  const wl_scene *s = r->s;
  wl_frame_params *fp = &r->fp;
  fp->scene_scale = 0;
  for (int i = 0; i < 3; ++i) {
    fp->scene_min.s[i] = s->bounds_min[i];
    fp->scene_max.s[i] = s->bounds_max[i];
    float e = s->bounds_max[i] - s->bounds_min[i];
    if (e > fp->scene_scale) fp->scene_scale = e;
  }
  free(r->cdf);
  float *tail = NULL; /* the sky block and the environment's table (host/env_light.h) */
  size_t tail_n = 0;
  double env_power = 0;
  cl_int err = wl_env_tail(s, &tail, &tail_n, &env_power);
  if (err) return err;
  r->cdf = light_cdf(s, tail, tail_n, env_power, &fp->total_light_power);
  r->cdf_len = (s->num_lights ? s->num_lights : 1) + tail_n;
  free(tail);
  return r->cdf ? CL_SUCCESS : WL_ERR_NOMEM;
}

/* The sheets (host/sheets.h) of the moved geometry, from the device's positions: a moving
 * sea's boxes follow it, so that the shadow-ray test stays exact from frame to frame. */
static cl_int render_sheets_moved(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  r->fp.num_sheets = 0;
  if (!r->feat.sheets || !s->num_verts) return CL_SUCCESS;
  wl_f4 *pos = malloc(s->num_verts * sizeof *pos);
  if (!pos) return WL_ERR_NOMEM;
  CL_CHECK(clEnqueueReadBuffer(r->cl->queue, r->b.positions, CL_TRUE, 0,
                               s->num_verts * sizeof *pos, pos, 0, NULL, NULL));
  r->fp.num_sheets = (wl_u32)wl_find_sheets(pos, s->num_verts, s->tris, s->num_tris,
                                            r->fp.sheet_lo, r->fp.sheet_hi, WL_MAX_SHEETS);
fail:
  free(pos);
  return err;
}

/* The frame parameters, the light cdf and the triangle -> area light table. */
static cl_int frame_params(wl_renderer *r) {
  const wl_scene *s = r->s;
  wl_frame_params *fp = &r->fp;
  if (camera_params(s, fp) != CL_SUCCESS) {
    wl_logf("%s: camera: position, look_at and up are degenerate", s->path);
    return WL_ERR_SCENE;
  }
  fp->width = (wl_u32)s->width;
  fp->height = (wl_u32)s->height;
  fp->spp = (wl_u32)s->spp;
  fp->seed = s->seed;
  fp->max_depth = (wl_u32)s->max_depth;
  fp->rr_depth = (wl_u32)s->rr_depth;
  fp->num_lights = (wl_u32)s->num_lights;
  fp->num_tris = (wl_u32)s->num_tris;
  for (int i = 0; i < 3; ++i) fp->background.s[i] = s->background[i];
  for (size_t i = 0; i < s->num_lights; ++i)
    if (s->lights[i].type == WL_LIGHT_AREA) fp->num_area_lights = (wl_u32)(i + 1);
  fp->env_tex = s->env_tex;
  fp->camera_medium = s->camera_medium;
  const size_t ntris = s->num_tris ? s->num_tris : 1;
  if (render_frame_bounds(r) != CL_SUCCESS ||
      !(r->prim_light = malloc(ntris * sizeof *r->prim_light)))
    return WL_ERR_NOMEM;
  memset(r->prim_light, 0xff, ntris * sizeof *r->prim_light);
  for (size_t i = 0; i < s->num_lights; ++i)
    if (s->lights[i].type == WL_LIGHT_AREA && s->lights[i].prim < s->num_tris)
      r->prim_light[s->lights[i].prim] = (wl_u32)i;
  return CL_SUCCESS;
}

/* The integrator as capabilities (render.h). */
static void map_capabilities(const wl_features *f, wl_caps *c) {
  memset(c, 0, sizeof *c);
  c->photons = f->photons;
  c->maps_once = f->photons && f->integrator == WL_INTEGRATOR_PM;
  c->maps_every_pass = f->photons && f->integrator == WL_INTEGRATOR_SPPM;
  c->gathers = c->maps_every_pass;
  c->volume_photons = f->media && c->maps_once;
  c->precompute = f->photons && f->pm_precompute;
  c->pm_err = c->precompute && f->pm_bias_est; /* as wl_features_options spells it */
  c->beams = f->beams && c->maps_every_pass;
}

/* The program with the scene's feature flags, and the kernels the capabilities need. */
static cl_int build_kernels(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  wl_render_stats *st = r->st;
  wl_features_from_scene(r->s, &r->feat);
  if (r->o->rays_per_item) r->feat.rays_per_item = r->o->rays_per_item;
  if (r->o->no_sheets) r->feat.sheets = 0;
  /* pm's bias estimate costs ~15 % of its shading: only when a target or the caller wants it */
  r->feat.pm_bias_est = r->lim->target_relmse > 0 || r->o->pm_error_estimate;
  map_capabilities(&r->feat, &r->caps);
  r->rpi = (size_t)wl_features_rays_per_item(&r->feat);
  r->shadow_rpi = r->feat.thesis_shadows ? 1 : r->rpi;
  if ((err = wl_features_options(&r->feat, st->options, sizeof st->options))) return err;
  const double c0 = r->cl->compile_s;
  CL_CHECK(wl_cl_program(r->cl, "path_trace.cl", st->options, &r->prog));
  st->compile_s = r->cl->compile_s - c0;
#define WL_KERNEL_MAKE(field, name, needed) \
  if (needed) CL_CHECK(wl_cl_kernel(r->cl, r->prog, name, &r->k.field));
  WL_KERNEL_LIST(WL_KERNEL_MAKE)
#undef WL_KERNEL_MAKE
  if (r->caps.photons) CL_CHECK(wl_kdtree_init_own(r->cl, &r->kd));
fail:
  return err;
}

/* The scene's geometry, materials, lights and media. */
static cl_int upload_scene(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  const struct {
    int id;
    const void *host;
  } up[] = {{WL_BUF_frame_params, &r->fp},   {WL_BUF_bvh_nodes, r->bvh.nodes},
            {WL_BUF_bvh_packets, r->bvh.packets}, {WL_BUF_triangles, s->tris},
            {WL_BUF_positions, s->pos},      {WL_BUF_normals, s->nrm},
            {WL_BUF_materials, s->materials}, {WL_BUF_lights, s->lights},
            {WL_BUF_light_cdf, r->cdf},      {WL_BUF_prim_light, r->prim_light},
            {WL_BUF_media, r->feat.media ? s->media : NULL}};
  for (size_t i = 0; i < sizeof up / sizeof up[0]; ++i) {
    const int id = up[i].id;
    /* an animation moves the vertices and refits the BVH on the device (animate.c) */
    const int moved = id == WL_BUF_positions || id == WL_BUF_normals ||
                      id == WL_BUF_bvh_nodes || id == WL_BUF_bvh_packets;
    const cl_mem_flags f = r->o->dynamic_geometry && moved ? CL_MEM_READ_WRITE
                                                           : CL_MEM_READ_ONLY;
    if (id != WL_BUF_media || r->feat.media) CL_CHECK(render_buffer(r, id, f, up[i].host));
  }
fail:
  return err;
}

/* The images from the scene's files, the texel buffer (the texture set's), UVs and texture
 * records. */
static cl_int upload_textures(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  char terr[WL_PATH_MAX + 256];
  for (size_t i = 0; i < s->num_images; ++i) {
    const wl_scene_image *im = &s->images[i];
    wl_texture_image_desc d = {im->path, im->wrap, im->filter, im->colorspace, 0};
    wl_u32 idx;
    if ((err = wl_texture_set_add_file(&r->texset, &d, &idx, terr, sizeof terr))) {
      wl_logf("%s: texture %s", s->path, terr);
      return err;
    }
  }
  CL_CHECK(wl_texture_set_upload(r->cl, &r->texset));
  r->b.tex_images = r->texset.images_buf;
  r->b.texels = r->texset.texels_buf;
  r->b.bytes[WL_BUF_tex_images] = r->texset.images_bytes;
  r->b.bytes[WL_BUF_texels] = r->texset.texels_bytes;
  CL_CHECK(render_buffer(r, WL_BUF_uvs, CL_MEM_READ_ONLY, s->uv));
  CL_CHECK(render_buffer(r, WL_BUF_textures, CL_MEM_READ_ONLY,
                         s->num_textures ? (const void *)s->textures : NULL));
fail:
  return err;
}

/* The ray queues (shared by the camera paths and the photon batches) and the films, zeroed. */
static cl_int make_queues_and_film(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const cl_mem_flags RW = CL_MEM_READ_WRITE;
  static const int ids[] = {WL_BUF_paths,  WL_BUF_queue_a,      WL_BUF_queue_b,
                            WL_BUF_count_a, WL_BUF_count_b,      WL_BUF_shadow_rays,
                            WL_BUF_shadow_count, WL_BUF_film,    WL_BUF_counters,
                            WL_BUF_film_odd};
  for (size_t i = 0; i < sizeof ids / sizeof ids[0]; ++i)
    CL_CHECK(render_buffer(r, ids[i], RW, NULL));
  const cl_float zero4[4] = {0, 0, 0, 0};
  const wl_u32 zero = 0;
  cl_command_queue q = r->cl->queue;
  CL_CHECK(clEnqueueFillBuffer(q, r->b.film, zero4, sizeof zero4, 0,
                               r->npix * sizeof(cl_float4), 0, NULL, NULL));
  CL_CHECK(clEnqueueFillBuffer(q, r->b.film_odd, zero4, sizeof zero4, 0,
                               r->npix * sizeof(cl_float4), 0, NULL, NULL));
  CL_CHECK(clEnqueueFillBuffer(q, r->b.counters, &zero, sizeof zero, 0, 4 * sizeof(wl_u32), 0,
                               NULL, NULL));
  if (r->caps.pm_err) {
    CL_CHECK(render_buffer(r, WL_BUF_pm_err, RW, NULL));
    CL_CHECK(clEnqueueFillBuffer(q, r->b.pm_err, zero4, sizeof zero4, 0,
                                 3 * r->npix * sizeof(cl_float4), 0, NULL, NULL));
  }
fail:
  return err;
}

int render_specular_bounds(const wl_scene *s, const unsigned char *skip, float lo[3],
                           float hi[3]) {
  int any = 0;
  for (size_t t = 0; t < s->num_tris; ++t) {
    if ((skip && skip[t]) || s->tris[t].mat >= s->num_materials ||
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
  return any;
}

void render_photon_aim(wl_renderer *r, int any, const float lo[3], const float hi[3]) {
  const wl_scene *s = r->s;
  wl_photon_params *pp = &r->pp;
  double sr = 0, tr = 0;
  for (int a = 0; a < 3; ++a) {
    const double e = (double)(s->bounds_max[a] - s->bounds_min[a]);
    pp->scene_sphere.s[a] = 0.5f * (s->bounds_min[a] + s->bounds_max[a]);
    sr += 0.25 * e * e;
    pp->target_sphere.s[a] = any ? 0.5f * (lo[a] + hi[a]) : 0.0f;
    if (any) tr += 0.25 * (double)(hi[a] - lo[a]) * (double)(hi[a] - lo[a]);
  }
  pp->scene_sphere.s[3] = (float)(sqrt(sr) * 1.001 + 1e-6);
  pp->target_sphere.s[3] = any ? (float)(sqrt(tr) * 1.001 + 1e-6) : 0.0f;
  /* the box, padded by 1e-4 of its diagonal (and 1e-6 of the scene's size: a flat water
   * sheet has no thickness) for the rounding of the kernel's slab test */
  for (int a = 0; a < 3; ++a) {
    double pad = 1e-4 * sqrt(4 * tr) + 1e-6 * pp->scene_sphere.s[3];
    pp->target_lo.s[a] = any ? (float)(lo[a] - pad) : 0.0f;
    pp->target_hi.s[a] = any ? (float)(hi[a] + pad) : -1.0f;
  }
}

/* The photon stage's buffers and the emission geometry: the scene's bounding sphere, and the
 * box and sphere of the specular objects the caustic photons are aimed at. */
static cl_int make_photon_buffers(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  const cl_mem_flags RW = CL_MEM_READ_WRITE;
  CL_CHECK(render_buffer(r, WL_BUF_photon_params, CL_MEM_READ_ONLY, NULL));
  static const int ids[] = {WL_BUF_store_count, WL_BUF_photon_staging, WL_BUF_photon_chunks,
                            WL_BUF_photon_path_counts, WL_BUF_visible_points};
  for (size_t i = 0; i < sizeof ids / sizeof ids[0]; ++i)
    CL_CHECK(render_buffer(r, ids[i], RW, NULL));
  float lo[3], hi[3];
  const int any = render_specular_bounds(s, NULL, lo, hi);
  render_photon_aim(r, any, lo, hi);
  r->pp.seed = s->seed;
  r->pp.max_depth = (wl_u32)s->max_depth;
  r->st->max_radius = s->pm.max_radius > 0 ? s->pm.max_radius : 0.02 * r->fp.scene_scale;
fail:
  return err;
}

cl_int render_upload_moved(wl_renderer *r) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  cl_command_queue q = r->cl->queue;
  CL_CHECK(render_frame_bounds(r));
  CL_CHECK(render_sheets_moved(r));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.frame_params, CL_FALSE, 0, sizeof r->fp, &r->fp, 0,
                                NULL, NULL));
  if (s->num_lights)
    CL_CHECK(clEnqueueWriteBuffer(q, r->b.lights, CL_FALSE, 0,
                                  s->num_lights * sizeof *s->lights, s->lights, 0, NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.light_cdf, CL_FALSE, 0, r->cdf_len * sizeof *r->cdf,
                                r->cdf, 0, NULL, NULL));
  CL_CHECK(clFinish(q)); /* the host copies may change before the next frame */
fail:
  return err;
}

cl_int render_frame_reset(wl_renderer *r, wl_render_stats *st) {
  cl_int err = CL_SUCCESS;
  static const int per_frame[] = {WL_BUF_global_irradiance, WL_BUF_caustic_irradiance,
                                  WL_BUF_estimate_params, WL_BUF_sppm_stats,
                                  WL_BUF_sppm_radius};
  for (size_t i = 0; i < sizeof per_frame / sizeof per_frame[0]; ++i)
    wl_cl_release(r->cl, &r->b.all[per_frame[i]], r->b.bytes[per_frame[i]]);
  r->st = st;
  memset(&r->est, 0, sizeof r->est);
  memset(r->count, 0, sizeof r->count);
  const cl_float zero4[4] = {0, 0, 0, 0};
  const wl_u32 zero = 0;
  cl_command_queue q = r->cl->queue;
  CL_CHECK(clEnqueueFillBuffer(q, r->b.film, zero4, sizeof zero4, 0,
                               r->npix * sizeof(cl_float4), 0, NULL, NULL));
  CL_CHECK(clEnqueueFillBuffer(q, r->b.film_odd, zero4, sizeof zero4, 0,
                               r->npix * sizeof(cl_float4), 0, NULL, NULL));
  CL_CHECK(clEnqueueFillBuffer(q, r->b.counters, &zero, sizeof zero, 0, 4 * sizeof(wl_u32), 0,
                               NULL, NULL));
  if (r->caps.pm_err)
    CL_CHECK(clEnqueueFillBuffer(q, r->b.pm_err, zero4, sizeof zero4, 0,
                                 3 * r->npix * sizeof(cl_float4), 0, NULL, NULL));
  if (r->caps.photons)
    st->max_radius = r->s->pm.max_radius > 0 ? r->s->pm.max_radius : 0.02 * r->fp.scene_scale;
  if (r->caps.gathers) CL_CHECK(sppm_init(r));
  CL_CHECK(clFinish(q));
fail:
  return err;
}

cl_int render_open(wl_renderer *r, wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                   const wl_render_limits *lim, wl_render_stats *st) {
  static const wl_render_limits no_limits = {0, 0};
  cl_int err = CL_SUCCESS;
  memset(r, 0, sizeof *r);
  memset(st, 0, sizeof *st);
  wl_texture_set_init(&r->texset);
  r->cl = cl, r->s = s, r->o = o, r->lim = lim ? lim : &no_limits, r->st = st;
  st->estimated_relmse = -1;
  r->npix = (size_t)s->width * (size_t)s->height;
  r->local = o->local_size ? o->local_size : 64;
  r->local_trace = o->local_size ? o->local_size : 16; /* several rays an item (bench) */
  r->tile = o->tile_pixels ? (o->tile_pixels < r->npix ? o->tile_pixels : r->npix)
                           : (r->npix < ((size_t)1 << 20) ? r->npix : ((size_t)1 << 20));
  if ((err = frame_params(r))) return err;
  if ((err = wl_bvh_build(s->pos, s->tris, s->num_tris, &r->bvh))) return err;
  st->bvh_ms = r->bvh.build_ms;
  st->bvh_nodes = r->bvh.num_nodes;
  st->bvh_packets = r->bvh.num_packets;
  if ((err = build_kernels(r))) return err;
  if (r->feat.sheets) /* after build_kernels: the features say whether sheets block */
    r->fp.num_sheets = (wl_u32)wl_find_sheets(s->pos, s->num_verts, s->tris, s->num_tris,
                                              r->fp.sheet_lo, r->fp.sheet_hi, WL_MAX_SHEETS);
  if ((err = fit_memory(r))) return err;
  r->batch = r->caps.photons && r->tile < WL_PM_BATCH ? WL_PM_BATCH : r->tile;
  const double t_up = wl_now();
  if ((err = upload_scene(r))) return err;
  if ((err = make_queues_and_film(r))) return err;
  if (r->feat.textures && (err = upload_textures(r))) return err;
  if (r->caps.photons && (err = make_photon_buffers(r))) return err;
  if (r->caps.gathers && (err = sppm_init(r))) return err;
  if (r->feat.light_mesh && (err = lightmesh_open(r))) return err;
  if (r->caps.beams && (err = beams_open(r))) return err;
  CL_CHECK(clFinish(cl->queue));
  st->upload_s = wl_now() - t_up;
  render_note_buffers(r);
  CL_CHECK(camera_open(r));
fail:
  return err;
}

void render_close(wl_renderer *r) {
  if (!r->cl) return;
#define WL_KERNEL_RELEASE(field, name, needed) \
  if (r->k.field) clReleaseKernel(r->k.field);
  WL_KERNEL_LIST(WL_KERNEL_RELEASE)
#undef WL_KERNEL_RELEASE
  beams_close(r);
  wl_kdtree_release(r->cl, &r->kd);
  lightmesh_close(r);
  wl_texture_set_free(r->cl, &r->texset);
  for (int id = 0; id < WL_NUM_BUFFERS; ++id)
    if (buffer_kind[id] != KIND_BORROWED) wl_cl_release(r->cl, &r->b.all[id], r->b.bytes[id]);
  wl_bvh_free(&r->bvh);
  free(r->cdf);
  free(r->prim_light);
  free(r->film);
  free(r->film_odd);
  memset(r, 0, sizeof *r);
}
