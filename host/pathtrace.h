/* pathtrace.h: the wavefront path tracer host loop (kernels/path_trace.cl).
 *
 * wl_render uploads a scene (BVH built here on the host, host/bvh.c), builds the program
 * with the scene's feature flags, and runs spp passes; each pass traces one sample of every
 * pixel, tile by tile, bounce by bounce, reading the queue counters once per bounce. The
 * result is linear RGB, w*h*3 floats, top row first. An interrupt flag (set from a signal
 * handler) stops after the pass in flight; stats.spp_done says how many passes the image has.
 */
#ifndef WL_PATHTRACE_H
#define WL_PATHTRACE_H
#include <signal.h>
#include <stdint.h>
#include "cl_util.h"
#include "features.h"
#include "scene.h"

#define WL_STATS_DEPTHS 33

typedef struct {
  int quiet;                                /* no progress bar */
  volatile sig_atomic_t *interrupt;         /* nonzero: stop after the current pass */
  size_t tile_pixels;                       /* 0: default (1 << 20) */
  size_t local_size;                        /* work-group size, 0: default (64) */
} wl_render_opts;

typedef struct {
  double bvh_ms, upload_s, compile_s, render_s;
  double stage_s[5];                        /* generate, intersect, shade, shadow, accumulate */
  uint64_t rays_closest, rays_shadow, paths;
  uint64_t rays_at_depth[WL_STATS_DEPTHS];  /* closest-hit rays traced at each depth */
  uint64_t nonfinite_samples;
  int spp_done;
  char options[512];                        /* the -D flags the program was built with */
  size_t device_bytes_peak;
  size_t bvh_nodes, bvh_packets;
  size_t buffer_bytes[19];                  /* per device buffer, names in wl_buffer_names */
} wl_render_stats;

#define WL_NUM_BUFFERS 19
extern const char *const wl_stage_names[5];
extern const char *const wl_buffer_names[WL_NUM_BUFFERS];

cl_int wl_render(wl_cl *cl, const wl_scene *s, const wl_render_opts *o, float **rgb,
                 wl_render_stats *st);
#endif
