/* animate.h: the frames of an animation through one renderer, each frame's work in
 * proportion to what changes (issue 25).
 *
 * A scene's FFT oceans move; everything else stays. The first wl_anim_move evaluates the
 * oceans and moves the scene's lattice on the host (wl_scene_apply_ocean) and opens the
 * renderer: program, kernels, BVH build, buffers, static scene upload (render_open). Every
 * later move stays on the device: the FFT (host/ocean.c, without read-back), the lattice
 * into the renderer's vertex and normal buffers (kernels/ocean_place.cl), the BVH's refit
 * (host/bvh_refit.h), and a read-back of 112 bytes of root node and 24 bytes an ocean for
 * the new bounds (the suns' power, the frame parameters and the caustic photons' target
 * follow them). wl_anim_render then runs the renderer's stages for the frame (photon maps,
 * passes, resolve) on the kept renderer.
 *
 * A frame rendered this way is the frame rendered from scratch (wl_render_checkpointed after
 * wl_scene_apply_ocean): the same vertex floats (computed in double as the host does, where
 * the device has double), the same bounds, lights and photon parameters, and a BVH whose
 * closest hits are those of a fresh build (test_refit.c; test_animate.c compares images).
 *
 * Rules: the scene is the caller's and must outlive the animation; it is changed (its
 * bounds and suns' powers every move; its positions and normals on the first move, and on
 * every move with host_mirror). A failed call leaves the animation to be closed only.
 * Not thread-safe. */
#ifndef WL_ANIMATE_H
#define WL_ANIMATE_H
#include "checkpoint.h"
#include "pathtrace.h"
#include "scene.h"

typedef struct wl_anim wl_anim;

typedef struct {
  double fps;      /* frames per second: an ocean's time is its shape time + frame / fps
                      (0: 24) */
  int host_mirror; /* 1: every move also reads the moved vertices and normals back into the
                      scene (for what reads s->pos: the checkpoints' scene hash) */
} wl_anim_desc;

/* Prepares an animation of s (the oceans are created here; nothing is rendered or built). */
cl_int wl_anim_open(wl_cl *cl, wl_scene *s, const wl_render_opts *o,
                    const wl_render_limits *lim, const wl_anim_desc *d, wl_anim **out);
/* Moves the scene to frame `frame` (any order; a frame depends on nothing before it). */
cl_int wl_anim_move(wl_anim *a, int frame);
/* Renders the scene as last moved into *rgb (malloc'd) and st; of o only the progress
 * callback is read (the rest was fixed at open); hook: checkpoints (may be NULL). */
cl_int wl_anim_render(wl_anim *a, const wl_render_opts *o, const wl_checkpoint_hook *hook,
                      float **rgb, wl_render_stats *st);
/* Seconds of the last move (device work included) and of its refit (0 on the first move,
 * which builds the BVH). */
void wl_anim_move_times(const wl_anim *a, double *move_s, double *refit_s);
void wl_anim_close(wl_anim *a); /* NULL-safe */

#endif
