/* pathtrace.h: the renderer's API: wl_render and the photon-map dumps (host/render.c and
 * the stage files it names, docs/architecture.md; kernels/path_trace.cl).
 *
 * wl_render uploads a scene (BVH built here on the host, host/bvh.c), builds the program
 * with the scene's feature flags, and runs spp passes; each pass traces one sample of every
 * pixel, tile by tile, bounce by bounce, reading the queue counters once per bounce. The
 * result is linear RGB, w*h*3 floats, top row first. An interrupt flag (set from a signal
 * handler) stops after the pass in flight; stats.spp_done says how many passes the image has.
 *
 * Error estimate: besides the film (every pass) a second film accumulates the odd passes, so
 * the even and odd halves A and B are two independent renders of the same picture. With n
 * passes, nA even and nB odd ones, and v the per-value variance of the full image F:
 * var(A) = v n/nA, var(B) = v n/nB, so E[(A-B)^2] = v n (1/nA + 1/nB) (= 4v when nA = nB)
 * and relMSE(F) ~ mean((A-B)^2 / (max(A*B, 0) + 0.01)) / (n (1/nA + 1/nB)); A*B stands for
 * truth^2 (host/compare.h says why not F^2). This is the variance part,
 * stats.estimated_relmse_variance: noise only, a bias is invisible to it. It needs at least 2 passes
 * (-1 otherwise). sppm adds to each half its own passes' photon part (host/estimate.h).
 * The bias part, stats.estimated_relmse_bias: pt 0 (unbiased); sppm extrapolated from the
 * shrinking radii of successive passes (host/estimate.h; -1 before 4 passes); pm the kernel
 * bias by Richardson extrapolation of its sample-point estimate, with the photon maps' noise
 * added to the variance part (host/estimate.h), summed only when target_relmse > 0 or
 * opts.pm_error_estimate (else -1, as always with integrator.precompute false).
 * stats.estimated_relmse is their sum, -1 when either is unknown; target_relmse compares that
 * sum, so a render whose bias part is -1 never stops by it.
 *
 * Photon mapping (docs/photon-mapping.md): pm traces the global and caustic maps once before
 * the passes and builds their kd-trees on the device (host/kdtree.c); sppm traces
 * photons_per_pass photons at the start of every pass, builds their tree, runs the camera
 * paths to their visible points and updates each pixel's (N, R, tau) in sppm_gather.
 *
 * Stopping rules, both checked after a whole pass, so the image stays a valid n-pass render:
 * film.spp caps the passes; in wl_render_limits, time_budget_s > 0 stops once the render loop
 * (not kernel compile, BVH build or upload) has run that long, and target_relmse > 0 stops
 * once the estimate, computed after every even pass from the 2nd on, is at or below it.
 * stats.stop says which rule ended the render. The pixel pattern is stratified over film.spp
 * samples: stopping early uses a prefix of it, unbiased but less well stratified than a full
 * render of that count.
 */
#ifndef WL_PATHTRACE_H
#define WL_PATHTRACE_H
#include <signal.h>
#include <stdint.h>
#include "cl_util.h"
#include "features.h"
#include "render_buffers.h"
#include "scene.h"

#define WL_STATS_DEPTHS 33

/* Progress of the passes: called with done = 0 as they start, then after every tile, with
 * done of total pixel samples finished and the paths traced so far. The library draws
 * nothing itself: the application shows it (host/cli/progress.c). */
typedef void (*wl_render_progress)(void *user, double done, double total, double paths);

/* A sample of the rays a render traces, for the bench (wl_trace_photon_rays, and
 * wl_render_opts.sample_closest / sample_shadow): of every queue a kernel traces, the blocks
 * 0, share, 2 share, ... of WL_RAY_SAMPLE_BLOCK entries, in queue order, so that each block
 * is as coherent as the queue the kernel sees. rays is malloc'd and grows (n of cap); the
 * caller frees it. */
#define WL_RAY_SAMPLE_BLOCK 1024u
typedef struct {
  uint32_t share;       /* 1 block in share (0 counts as 1) */
  wl_ray *rays;
  size_t n, cap;
} wl_ray_sample;

typedef struct {
  wl_render_progress progress;              /* NULL: none */
  void *progress_user;
  volatile sig_atomic_t *interrupt;         /* nonzero: stop after the current pass */
  size_t tile_pixels;                       /* 0: default (1 << 20) */
  size_t local_size;                        /* work-group size, 0: default (64) */
  int rays_per_item;                        /* rays a pt_intersect/pt_shadow work-item
                                               traces, 1..8; 0: the default (4) */
  int pm_error_estimate;                    /* pm: sum the error estimate's bias terms even
                                               without target_relmse (host/estimate.h) */
  int single_camera_rays;                   /* 1: camera rays one by one (pt_intersect)
                                               instead of packets of 16 (for tests) */
  wl_ray_sample *sample_closest;            /* non-NULL (the bench): sample pt_intersect's
                                               queues after the camera's (tmax = INF) */
  wl_ray_sample *sample_shadow;             /* non-NULL: sample pt_shadow's queues (tmax
                                               in dir.w); not with thesis_shadows */
  int no_sheets;                            /* 1: trace every shadow ray, none decided by
                                               the sheets' test (host/sheets.h; tests) */
  int dynamic_geometry;                     /* 1: positions, normals and the BVH writable
                                               by kernels (an animation moves and refits
                                               them on the device: host/animate.h) */
} wl_render_opts;

/* Stopping rules besides film.spp (a separate struct so that existing wl_render_opts
 * initializers stay complete); zero = off. */
typedef struct {
  double time_budget_s;                     /* > 0: stop after the pass that reaches it */
  double target_relmse;                     /* > 0: stop once the estimated relMSE <= it
                                               (variance + bias; never where bias is -1) */
} wl_render_limits;

/* Why the pass loop ended; names in wl_stop_names. */
#define WL_STOP_SPP 0         /* all film.spp passes done */
#define WL_STOP_TIME 1        /* time_budget_s reached */
#define WL_STOP_TARGET 2      /* estimated relMSE <= target_relmse */
#define WL_STOP_INTERRUPT 3   /* the interrupt flag */
extern const char *const wl_stop_names[4];


typedef struct {
  double bvh_ms, upload_s, compile_s, render_s;
  double stage_s[5];                        /* generate, intersect, shade, shadow, accumulate */
  double camera_intersect_s;                /* of stage_s[1]: the camera rays' packets */
  uint64_t rays_closest, rays_shadow, paths;
  uint64_t rays_at_depth[WL_STATS_DEPTHS];  /* closest-hit rays traced at each depth */
  uint64_t nonfinite_samples;
  int spp_done;
  int stop;                                 /* WL_STOP_* */
  /* the error estimate at the end (-1: not known): relMSE = variance part + bias part */
  double estimated_relmse;                  /* the sum; -1 when either part is -1 */
  double estimated_relmse_variance;         /* even/odd half images; -1: < 2 passes */
  double estimated_relmse_bias;             /* pt 0; sppm radius extrapolation (-1: < 4
                                               passes); pm Richardson kernel bias (-1: not
                                               asked for, or precompute false) */
  int estimate_checks;                      /* how often the estimate was computed in the loop */
  char options[1024];                       /* the -D flags the program was built with */
  size_t device_bytes_peak;
  double device_bytes_estimate;             /* what the render expected to allocate */
  size_t device_budget;                     /* wl_cl_budget: --max-memory or the device's */
  size_t tile_pixels;                       /* paths per tile, after fitting the budget */
  size_t bvh_nodes, bvh_packets;
  size_t buffer_bytes[WL_NUM_BUFFERS];      /* per device buffer, names in wl_buffer_names */
  /* photon mapping (pm, sppm); map 0 = global (pm) or all passes' photons (sppm), 1 = caustic */
  /* emitted: drawn from the lights (each carries power / emitted); traced: of them, those
   * with power that were traced (the caustic map: those aimed at the specular objects' box) */
  uint64_t photons_emitted[2], photons_traced[2], photons_stored[2];
  double caustic_aim_share;                 /* pm: the pilot's share of drawn caustic photons
                                               that meet the box (0: no caustic map) */
  double photon_s;                          /* photon tracing, all maps and passes */
  double photon_stage_s[4];                 /* of it: staging fill + emit, intersect,
                                               interact, compaction */
  double kdtree_ms;                         /* kd-tree builds, all maps and passes */
  double precompute_ms;                     /* pm: irradiance at the photons (integrator.precompute) */
  double gather_s;                          /* sppm_gather kernels */
  double max_radius;                        /* pm: the k-NN search radius cap used (m) */
  double sppm_radius0, sppm_radius_mean;    /* sppm: initial and final mean radius (m) */
  /* pm with media: the volume photon map (from both maps' photon paths) */
  uint64_t volume_photons;                  /* volume photons stored */
  double volume_radius;                     /* the beam radius / march search cap used (m) */
  double volume_kdtree_ms;                  /* its kd-tree build (also in kdtree_ms) */
  /* pm with integrator.caustics "light_mesh" (host/lightmesh.h), this frame */
  double lm_s;                              /* the light mesh's kernels */
  uint32_t lm_receivers, lm_texels;
  uint64_t lm_triangles;                    /* caster triangles splatted (x suns) */
  uint64_t lm_focus_splats;                 /* of them: projected area ~0, flux in one texel */
  uint64_t lm_oversize_splats;              /* of them: > 65536 texels, flux in one texel */
  uint64_t lm_unreached;                    /* caster triangles whose rays reach no receiver */
  uint32_t lm_blur_capped;                  /* receivers whose disk blur was capped */
  double lm_flux_w, lm_flux_off_w;          /* flux splatted; flux meant for no receiver or
                                               beyond a receiver's edge (W) */
  double lm_blur_m;                         /* the largest disk blur radius used (m) */
  /* sppm in scattering media: photon beams (docs/media.md, "Photon beams") */
  uint64_t beams;                           /* beams traced, all passes (pilot not counted) */
  uint64_t beam_pieces;                     /* the last pass's tree entries (beams split) */
  double beam_radius_mean;                  /* the last pass's mean piece radius (m) */
  double beam_radius0;                      /* the first-pass field's median radius (m) */
  double beam_s;                            /* host: read-back, order, radii, tree, upload */
  double beam_pilot_s;                      /* the pilot trace and the radius field */
} wl_render_stats;

extern const char *const wl_stage_names[5];
extern const char *const wl_buffer_names[WL_NUM_BUFFERS];

cl_int wl_render(wl_cl *cl, const wl_scene *s, const wl_render_opts *o, float **rgb,
                 wl_render_stats *st);
/* wl_render with stopping rules; lim may be NULL (= wl_render). */
cl_int wl_render_limited(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                         const wl_render_limits *lim, float **rgb, wl_render_stats *st);
/* pm only: traces the scene's photon maps as a render would (same seeds) and returns them
 * (malloc'd, kd-tree heap order, caller frees; an absent map has count 0) without rendering.
 * For tests and tools. */
cl_int wl_trace_photon_maps(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                            wl_photon **global, uint32_t *n_global, wl_photon **caustic,
                            uint32_t *n_caustic, wl_render_stats *st);
/* pm_precompute's launch for a map of n >= 1 photons: the work-items, and in *sub_level its
 * argument of that name, the level whose subtrees have WL_PM_PRE_SUB levels (0 for a tree of
 * fewer): one work-item a subtree, then one a WL_PM_PRE_RUN nodes above them. */
size_t wl_pm_precompute_items(uint32_t n, cl_uint *sub_level);
/* The rays the photon trace of a pm render of s casts (pt_intersect's queues, every map,
 * batch and bounce), for the bench: of each queue, the blocks 0, share, 2 share, ... of 1024
 * entries (share 0 counts as 1: every ray), in queue order, as wl_ray (origin, direction,
 * tmax = INF); *rays (malloc'd, the caller frees) and *n. The maps are traced as a render
 * would and then dropped. Which rays fill a block depends on the queues' order, which
 * depends on atomics: the set differs from run to run, the multiset of share 1 does not. */
cl_int wl_trace_photon_rays(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                            uint32_t share, wl_ray **rays, size_t *n, wl_render_stats *st);
/* The same with the volume photon map too: maps[0..2] = global, caustic, volume. */
cl_int wl_trace_photon_maps3(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                             wl_photon *maps[3], uint32_t counts[3], wl_render_stats *st);
#endif
