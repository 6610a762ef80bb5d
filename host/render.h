/* render.h: the render's state and its stages, for the files that implement them (not a
 * public header: pathtrace.h is the API).
 *
 * A render is a list of stages over one wl_renderer (render.c: wl_render):
 *   render_open       scene -> frame parameters, BVH, program, kernels, memory plan, buffers
 *                     (render_setup.c)
 *   lightmesh_frame   pm with integrator.caustics "light_mesh": the suns' caustics on the
 *                     receivers' lightmaps (lightmesh.c)
 *   photon_maps       pm: the global, caustic and volume maps, once (photon_pass.c)
 *   photon_estimates  pm: the precomputed irradiance and the volume radius (precompute.c)
 *   per pass:  sppm_pass_photons (sppm.c), then per tile camera_tile (camera_pass.c):
 *              generate -> (intersect -> shade -> shadow)* -> [sppm_gather] -> accumulate
 *   render_resolve    film -> rgb, the error estimate, sppm's photon radiance (render.c)
 * The integrator is mapped to capabilities once (wl_caps, in render_open); no stage asks
 * which integrator it is.
 *
 * Rules: a stage returns cl_int and says why it failed through wl_log (host/wl_log.h) where
 * it knows the reason; render_close releases whatever render_open made, also after a
 * failure half way, and is safe on a zeroed renderer. */
#ifndef WL_RENDER_H
#define WL_RENDER_H
#include <stdint.h>

#include "bvh.h"
#include "checkpoint.h"
#include "kdtree.h"
#include "pathtrace.h"
#include "render_buffers.h"
#include "texture.h"

#define WL_PM_BATCH ((size_t)1 << 18) /* ray buffer entries when photons are traced, at least */

/* What the integrator needs, decided once from the scene. */
typedef struct {
  int photons;          /* pm or sppm: the photon kernels and buffers exist */
  int maps_once;        /* pm: global and caustic maps traced once, before the passes */
  int maps_every_pass;  /* sppm: a fresh photon map at the start of every pass */
  int gathers;          /* sppm: camera paths end at visible points, gathered after each tile */
  int volume_photons;   /* pm with media: photon paths also fill the volume map */
  int precompute;       /* pm: irradiance precomputed at 1 photon in 4 (integrator.precompute) */
  int pm_err;           /* pm with precompute: shading sums its error estimate's terms (pm_err) */
  int beams;            /* sppm in scattering media: photon beams every pass (beam_pass.c) */
} wl_caps;

/* The sizes the buffers' estimates are expressions of (render_buffers.h). */
typedef struct {
  double bvh_nodes, bvh_packets, tris, verts, materials, lights, textures, media;
  double cdf_floats;      /* the light cdf and what follows it (host/env_light.h) */
  double npix, tile, batch;
  double map_photons[2];  /* photons expected in the global and caustic stores */
  double staging_slots, staging_paths, staging_chunks;
  int photons, gathers, precompute, textured, pm_err;
} wl_buffer_sizes;

typedef struct {
  union {
    struct {
#define WL_BUF_FIELD(name, kind, estimate) cl_mem name;
      WL_BUFFER_LIST(WL_BUF_FIELD)
#undef WL_BUF_FIELD
    };
    cl_mem all[WL_NUM_BUFFERS];
  };
  size_t bytes[WL_NUM_BUFFERS]; /* what each holds on the device, for the stats */
} wl_buffers;

/* The kernels: X(field, kernel name, needed). */
#define WL_KERNEL_LIST(X)                                                                   \
  X(generate, "pt_generate", 1)                                                             \
  X(intersect, "pt_intersect", 1)                                                           \
  X(intersect_camera, "pt_intersect_camera", 1)                                             \
  X(shade, "pt_shade", 1)                                                                   \
  X(shadow, r->feat.thesis_shadows ? "pt_shadow_thesis" : "pt_shadow", 1)                   \
  X(accumulate, "pt_accumulate", 1)                                                         \
  X(ph_emit, "ph_emit", r->caps.photons)                                                    \
  X(ph_interact, "ph_interact", r->caps.photons)                                            \
  X(ph_count_staged, "ph_count_staged", r->caps.photons)                                    \
  X(ph_compact_staged, "ph_compact_staged", r->caps.photons)                                \
  X(sppm_gather, "sppm_gather", r->caps.gathers)                                            \
  X(pm_precompute, "pm_precompute", r->caps.precompute)

typedef struct {
#define WL_KERNEL_FIELD(field, name, needed) cl_kernel field;
  WL_KERNEL_LIST(WL_KERNEL_FIELD)
#undef WL_KERNEL_FIELD
} wl_kernels;

/* The photon-map estimates' inputs for pt_shade and sppm_gather: the maps shading reads
 * and the scalars (estimate_params' contents, wl_types.h). */
typedef struct {
  cl_mem est_map[2];     /* global and caustic: the irradiance maps with precompute */
  wl_estimate_params ep;
} wl_pm_estimate;

typedef struct wl_renderer {
  wl_cl *cl;
  const wl_scene *s;
  const wl_render_opts *o;
  const wl_render_limits *lim;
  wl_render_stats *st;
  wl_features feat;
  wl_caps caps;
  wl_frame_params fp;
  wl_bvh bvh;
  cl_program prog;
  wl_kernels k;
  wl_buffers b;
  wl_texture_set texset;
  size_t npix, tile, batch;      /* pixels; camera paths a tile; ray buffer entries */
  size_t local, local_trace;     /* work-group sizes: shading, tracing */
  size_t rpi, shadow_rpi;        /* rays a tracing work-item */
  float *cdf;                    /* light selection cdf (host copy), then the sky block and
                                    the environment's table (host/env_light.h) */
  size_t cdf_len;                /* its floats */
  wl_u32 *prim_light;            /* triangle -> area light, ~0 for none */
  cl_float4 *film, *film_odd;    /* host copies for the error estimate */
  /* photons (caps.photons) */
  wl_kdtree kd;
  wl_photon_params pp;
  uint32_t count[3];             /* photons in global_map, caustic_map, volume_map */
  uint32_t cap[3];               /* their capacity */
  wl_pm_estimate est;
  wl_ray_sample *rays;           /* wl_trace_photon_rays: sample the casts; else NULL */
  struct wl_lightmesh *lm;       /* feat.light_mesh: host/lightmesh.h */
  struct wl_beam_pass *beams;    /* caps.beams: the photon beams' state (beam_pass.c) */
} wl_renderer;

/* The ping-pong ray queues: queue c (0 = a, 1 = b) and its counter. */
static inline cl_mem render_queue(const wl_renderer *r, int c) {
  return c ? r->b.queue_b : r->b.queue_a;
}
static inline cl_mem render_count(const wl_renderer *r, int c) {
  return c ? r->b.count_b : r->b.count_a;
}

/* render_setup.c */
cl_int render_open(wl_renderer *r, wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                   const wl_render_limits *lim, wl_render_stats *st);
void render_close(wl_renderer *r);
/* The renderer's stages for its scene as it is now: the photon maps and estimates (pm), the
 * passes (hook: checkpoints, may be NULL), the resolve into *rgb (malloc'd). On an open
 * renderer, once; again only after render_frame_reset. */
cl_int render_run(wl_renderer *r, const wl_checkpoint_hook *hook, float **rgb);
/* Makes an open renderer that has run ready to run again (the next frame of an animation):
 * empty films and counters, this frame's stats in st (the caller fills what render_open
 * put there), the per-frame buffers released (precomputed irradiance, estimate parameters)
 * or made afresh (sppm's statistics). */
cl_int render_frame_reset(wl_renderer *r, wl_render_stats *st);
/* The parts of the frame parameters that follow the scene's bounds (scene_min/max/scale)
 * and the light cdf (light powers: a sun's follows the bounds), from r->s. */
cl_int render_frame_bounds(wl_renderer *r);
/* After the scene's vertices moved on the device and its bounds and lights were updated
 * (host/animate.c): render_frame_bounds, then the frame parameters, lights and light cdf
 * written to the device. */
cl_int render_upload_moved(wl_renderer *r);
/* The bounds lo, hi of the vertices of the scene's specular triangles, those t with skip[t]
 * excluded (skip may be NULL); returns whether there is one (else lo, hi are unset). */
int render_specular_bounds(const wl_scene *s, const unsigned char *skip, float lo[3],
                           float hi[3]);
/* The photon emission's geometry in r->pp from the scene's bounds and the specular
 * triangles' bounds (any: whether there are any): the scene's bounding sphere, the caustic
 * photons' target sphere and box. */
void render_photon_aim(wl_renderer *r, int any, const float lo[3], const float hi[3]);
/* Buffer id's estimate (bytes) for the sizes z. */
double wl_buffer_estimate(const wl_buffer_sizes *z, int id);
/* Makes buffer id at its estimated size (at least 16 bytes) from host (may be NULL). */
cl_int render_buffer(wl_renderer *r, int id, cl_mem_flags flags, const void *host);
/* Photon paths per batch for ray buffers of `batch` entries and paths of up to `stride`
 * stored photons: the staging buffer holds batch * stride photons. */
size_t photon_batch(size_t batch, uint32_t stride);
/* Runs k over n items and adds its time (clFinish included) to *acc. */
cl_int render_stage(wl_renderer *r, cl_kernel k, size_t n, size_t local, double *acc);
/* Copies the buffer sizes and the device peak into the stats. */
void render_note_buffers(wl_renderer *r);

/* ray_sample.c: appends the sampled blocks (wl_ray_sample) of a closest-hit queue q of live
 * entries indexing the batch's npaths paths (origin, direction, tmax = INF), or of the first
 * count entries of the shadow queue (tmax in dir.w), to d. */
cl_int render_sample_queue(wl_renderer *r, wl_ray_sample *d, cl_mem q, uint32_t live,
                           uint32_t npaths);
cl_int render_sample_shadows(wl_renderer *r, wl_ray_sample *d, uint32_t count);

/* photon_pass.c */
/* pm: traces the global and caustic maps (and the volume map from both), builds their trees. */
cl_int photon_maps(wl_renderer *r);
/* Traces `total` photons of map type `type` into store m (emptied first), builds its tree. */
cl_int photon_trace_map(wl_renderer *r, int m, uint32_t type, uint32_t total, uint32_t pass);
/* Grows photon store m to hold need photons, keeping the first keep. */
cl_int photon_reserve(wl_renderer *r, int m, uint64_t need, uint32_t keep);
/* The buffer id of photon store m (0 global, 1 caustic, 2 volume). */
int photon_store_id(int m);

/* precompute.c */
/* pm: the estimate's parameters, the precomputed irradiance maps and the volume radius. */
cl_int photon_estimates(wl_renderer *r);

/* sppm.c */
/* sppm: the visible-point statistics' initial values (N = 0, R = R0). */
cl_int sppm_init(wl_renderer *r);
/* sppm: this pass's photon map. */
cl_int sppm_pass_photons(wl_renderer *r, int pass);
/* sppm: the tile's visible points take this pass's photons. */
cl_int sppm_gather_tile(wl_renderer *r, wl_u32 n);
/* sppm: adds tau / (pi R^2 passes) to rgb and records the mean radius. */
cl_int sppm_resolve(wl_renderer *r, float *rgb);

/* beam_pass.c: photon beams (caps.beams; docs/media.md, "Photon beams") */
/* The beams' buffers and state (r->beams), an empty tree bound; beams_close frees them. */
cl_int beams_open(wl_renderer *r);
void beams_close(wl_renderer *r);
/* Before pass `pass`'s photons: the first-pass radius field on the first call (a pilot photon
 * trace), then an empty beam list for the pass. */
cl_int beams_pass_begin(wl_renderer *r, int pass);
/* After each photon batch: the batch's beams (photon indices [first, first + n)) in photon
 * order onto the pass's list. */
cl_int beams_collect_batch(wl_renderer *r, uint32_t first, uint32_t n);
/* After the pass's photons: radii, pieces, the tree, on the device for the camera paths. */
cl_int beams_pass_end(wl_renderer *r, int pass);
/* ph_interact's beam arguments (4, from index first) and pt_shade's (3). */
cl_int beams_bind_trace(wl_renderer *r, cl_kernel k, int first);
cl_int beams_bind_shade(wl_renderer *r, cl_kernel k, int first);
/* The radius schedule's factor s_i of pass `pass` (0-based): r = r_1(x) s_i. */
double beams_radius_scale(double alpha, int pass);

/* camera_pass.c: the kernels' argument binding, one function a kernel */
/* pt_intersect on queue c. */
cl_int bind_intersect(wl_renderer *r, int c);
/* The media argument (when media) and then the texture arguments from index first, the last
 * arguments of the kernels that shade surfaces (surface.h: PT_MED_PARAMS, PT_TEX_PARAMS). */
cl_int bind_media_textures(wl_renderer *r, cl_kernel k, int first, int media);
/* Binds the arguments that stay for the whole render and allocates the host films. */
cl_int camera_open(wl_renderer *r);
/* The camera paths of pixels [first, first + n) for pass `pass`, into the film. */
cl_int camera_tile(wl_renderer *r, int pass, size_t first, wl_u32 n);

#endif
