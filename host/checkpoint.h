/* checkpoint.h: a render's state between passes, so that a killed render can go on where its
 * last checkpoint left it (issue 27; docs/scenes.md "Checkpoints and resuming").
 *
 * What a render carries from one pass to the next is all on the device: the film and its odd
 * half (host/estimate.h), the counters (non-finite samples dropped), and for sppm every
 * pixel's (tau, N) and R (host/sppm.c); with pm's error sums (caps.pm_err) those too. The
 * random numbers are a pure function of (pixel or photon, pass, dimension) and pm's maps are
 * traced again from the same seeds, so a render resumed after pass n from that state is the
 * uninterrupted render bit for bit (tests/test_resume.c).
 *
 * The file is an EXR (host/image.h wl_image_write_channels): R, G, B the image so far (as the
 * final image would be after that many passes), then the state as float channels
 * ("film.R" .. "film.W", "odd.R" .. "odd.W", "sppm.tauR" .. "sppm.N", "sppm.radius",
 * "pmerr.0" .. "pmerr.11") and attributes: waterlight:checkpoint_passes, :seed,
 * :scene_hash (16 hex digits), :counters, the running totals of the stats. Written
 * atomically (temporary file, fsync, rename), so a kill at any moment leaves the previous
 * checkpoint or the new one, never a torn file.
 *
 * Rules: wl_checkpoint_read checks the file's own consistency (size, channels, attributes);
 * whether it belongs to this render (hash, seed, size, integrator) is the caller's check
 * (wl_checkpoint_matches), made before any work. A wl_checkpoint owns its arrays:
 * wl_checkpoint_free releases them and is safe on a zeroed struct. */
#ifndef WL_CHECKPOINT_H
#define WL_CHECKPOINT_H
#include <stddef.h>
#include <stdint.h>

#include "pathtrace.h"
#include "scene.h"

#define WL_CHECKPOINT_COUNTERS 4

typedef struct {
  int width, height;
  int passes;                    /* passes in the films: the render goes on with pass `passes` */
  int spp;                       /* film.spp of the render it belongs to */
  uint32_t seed;
  uint64_t scene_hash;           /* wl_checkpoint_scene_hash */
  int integrator_type;           /* WL_INTEGRATOR_* */
  float *film, *film_odd;        /* npix * 4 each: sum of rgb, weight */
  float *sppm_stats;             /* sppm: npix * 4 (tau.rgb, N); else NULL */
  float *sppm_radius;            /* sppm: npix; else NULL */
  float *pm_err;                 /* pm with its error sums: npix * 12; else NULL */
  uint32_t counters[WL_CHECKPOINT_COUNTERS];
  /* running totals of the stats over the passes done, so a resumed render reports them all */
  uint64_t paths, rays_closest, rays_shadow;
  uint64_t photons_emitted, photons_traced, photons_stored; /* sppm's per-pass maps */
  double render_s;               /* render loop seconds before this checkpoint */
} wl_checkpoint;

/* What the driver calls between passes (wl_render_checkpointed). Zero = none. */
typedef struct {
  /* After pass `passes` - 1 (passes done so far; final: the loop ended early, by the time
   * budget or an interrupt, and this is the last call): nonzero to take a checkpoint now. */
  int (*due)(void *user, int passes, int final);
  /* Receives the state (valid during the call only). A failure is the callback's to report;
   * the render goes on either way. */
  void (*save)(void *user, const wl_checkpoint *ck);
  void *user;
  const wl_checkpoint *resume;   /* non-NULL: start from this state (wl_checkpoint_matches'd) */
} wl_checkpoint_hook;

/* wl_render_limited with checkpoints and/or a resume (render.c); hook may be NULL. */
cl_int wl_render_checkpointed(wl_cl *cl, const wl_scene *s, const wl_render_opts *o,
                              const wl_render_limits *lim, const wl_checkpoint_hook *hook,
                              float **rgb, wl_render_stats *st);

/* FNV-1a 64 over what decides the image: the scene file's bytes, every override (in order),
 * the frame number and time, the loaded geometry (mesh files and the ocean's state at that
 * time included: positions, normals, uvs, triangles) and the texture image files' bytes.
 * Returns 0 and the hash, or -1 with a one-line reason (a file could not be read). */
int wl_checkpoint_scene_hash(const wl_scene *s, const char *scene_path,
                             const char *const *sets, int nsets, int frame, double time_s,
                             uint64_t *hash, char *err, size_t errn);

/* Whether ck may continue a render of s with hash h: 0, or -1 with the reason in err (one
 * line without the file name, e.g. "made from another scene or overrides (scene hash ...)"). */
int wl_checkpoint_matches(const wl_checkpoint *ck, const wl_scene *s, uint64_t h, char *err,
                          size_t errn);

/* Writes ck to path (EXR, atomic, fsync'd); 0 or -1 with "<path>: <reason>" in err. */
int wl_checkpoint_write(const char *path, const wl_checkpoint *ck, char *err, size_t errn);
/* Reads path into *ck (zeroed first); 0 or -1 with "<path>: <reason>" in err. */
int wl_checkpoint_read(const char *path, wl_checkpoint *ck, char *err, size_t errn);
void wl_checkpoint_free(wl_checkpoint *ck);

/* The image a checkpoint's state resolves to (what the render would give after ck->passes
 * passes): w*h*3 floats, malloc'd; NULL when out of memory. */
float *wl_checkpoint_image(const wl_checkpoint *ck);

/* Internal, for render.c: the renderer's state after `passes` passes into *ck (arrays
 * malloc'd), and back onto the device before the passes resume. */
struct wl_renderer;
cl_int checkpoint_capture(struct wl_renderer *r, int passes, wl_checkpoint *ck);
cl_int checkpoint_restore(struct wl_renderer *r, const wl_checkpoint *ck);
#endif
