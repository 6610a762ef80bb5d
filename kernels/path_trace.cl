/* path_trace.cl: the renderer's program (host/render_setup.c builds it with the scene's -D
 * options from host/features.c and takes every kernel below from it by name; the kd-tree
 * build, kdtree_build.cl, is a program of its own: host/kdtree.c). This file is
 * its table of contents: types, then device functions, then the stages' kernels, each stage
 * in its own file, in the order a frame runs them (LuxCore's types -> funcs -> kernels).
 *
 * Wavefront: every stage is a kernel over a queue (an index array plus a uint counter;
 * threads with gid >= count return). Every path moves into exactly one next queue or
 * terminates; its radiance lives in the path state until pt_accumulate, so the order of work
 * inside a queue never changes the image. The integrators (WL_INTEGRATOR_PT/PM/SPPM) are
 * mapped to capabilities once, in shared/wl_config.h (WL_HAS_*).
 *
 * Photon pass (pm: once per frame; sppm: every pass)       WL_FEAT_PHOTONS
 *   photon_trace.cl    ph_emit, ph_interact (pt_intersect traces the photons' rays)
 *   photon_compact.cl  ph_count, ph_compact, ph_count_staged, ph_compact_staged
 *   (kdtree_build.cl   kd_build_init, kd_build_level, kd_build_subtree, kd_build_gather:
 *                      its own program, built without the scene's options)
 *   precompute.cl      pm_precompute
 *   beams.cl           beam_emit, pm_segment_beams (photon beams, WL_FEAT_BEAMS)
 * Camera pass (one sample for every pixel of a tile)
 *   camera.cl          pt_generate          From: host (tile)     To: ray queue
 *   intersect.cl       pt_intersect, pt_intersect_camera          ray queue, hits filled
 *   pm_shade.cl        pm_shade_path (pm, sppm), pt_shade's photon-map arguments
 *   shade.cl           pt_shade             From: ray queue       To: next ray queue,
 *                                                                      shadow queue, or ends
 *   shadow.cl          pt_shadow, pt_shadow_thesis                adds to the paths' radiance
 *   film.cl            pt_accumulate        From: all paths       To: film, film_odd
 *   sppm.cl            sppm_gather (sppm)   From: visible points  To: per-pixel statistics
 * Random numbers: rng_u4(pixel or photon, pass, seed, dimension): a pure function, so runs
 * are reproducible whatever the queues' order.
 */

/* ---- types and device functions ---- */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/rng.h"
#include "shared/bsdf.h"
#include "shared/lights.h"
#include "shared/bvh.h"
#include "shared/queue.h"
#include "shared/surface.h"
#include "shared/path.h"
#if WL_HAS_PM_MEDIA
#include "shared/volume.h"
#endif
#if WL_FEAT_PHOTONS
#include "shared/photon.h"
#include "shared/kdtree.h"
#include "shared/pm.h"
#endif

/* ---- the photon pass ---- */
#if WL_FEAT_BEAMS /* photon beams (sppm in scattering media): the estimator, emission, gather */
#include "shared/beams.h"
#include "beams.cl"
#endif
#if WL_FEAT_PHOTONS
#include "photon_trace.cl"
#include "photon_compact.cl"
#include "precompute.cl"
#endif

/* ---- the camera pass ---- */
#include "camera.cl"
#include "intersect.cl"
#include "pm_shade.cl"
#include "shade.cl"
#include "shadow.cl"
#include "film.cl"
#if WL_HAS_VISIBLE_POINTS
#include "sppm.cl"
#endif
