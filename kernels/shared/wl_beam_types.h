/* wl_beam_types.h: photon beams (issue 24), shared by the host (C11) and the kernels
 * (OpenCL C 1.2). Device functions: kernels/shared/beams.h; host side: host/beams.[ch]; the
 * estimator and which light paths it counts: docs/media.md, "Photon beams".
 *
 * Same rules as wl_types.h (house style 2.1): only 4-byte scalars and wl_f4 members, vectors
 * first, padded to a multiple of 16 bytes, no enums. host/beams.c asserts the sizes at compile
 * time and tests/test_beams.c compares them with the device compiler's
 * (kernels/tests/beams_test.cl). */
#ifndef WL_BEAM_TYPES_H
#define WL_BEAM_TYPES_H
#include "wl_types.h"

/* wl_beam.power.w holds these bits (as_uint): the medium the beam runs in (its index in the
 * scene's media), the bounces its photon path made before this segment (the depth rule of
 * docs/photon-mapping.md: a camera vertex at depth d reads beams of depth < max_depth - d). */
#define WL_BEAM_MEDIUM_MASK 0xffu
#define WL_BEAM_DEPTH_SHIFT 8u
#define WL_BEAM_DEPTH_MASK 0xffu

/* One photon beam (a photon path's straight segment in a medium). 48 bytes.
 * org_len: xyz where the segment starts (m), w its length (m, finite; < 0 marks a padding
 *          entry, which nothing counts)
 * dir_r:   xyz the unit propagation direction, w the kernel radius r (m, > 0)
 * power:   xyz the flux at the start (W; along the beam it falls as e^{-sigma_t t}),
 *          w the WL_BEAM_* bits as a float's bit pattern */
typedef struct {
  wl_f4 org_len;
  wl_f4 dir_r;
  wl_f4 power;
} wl_beam;

/* The beams' scalars for a pass, one __constant block read by the photon tracer (which
 * appends the beams: ph_interact, kernels/beams.cl beam_emit) and the camera-segment gather
 * (pm_shade.cl). 16 bytes.
 * count: beams in the gather's buffer (padding included; 0: no beams this pass)
 * flags: WL_BEAMP_*
 * cap:   entries of the tracer's beam store (beams past it are counted, not written: the host
 *        sizes the store so that it never happens, and fails the render if it does) */
#define WL_BEAMP_BIWEIGHT 1u /* the 1-D kernel across the beams: biweight (else box) */
#define WL_BEAMP_DIRECT 2u   /* beams also carry L V (light straight into the medium); then
                                the camera segments' next-event estimate of it is off */
typedef struct {
  wl_u32 count;
  wl_u32 flags;
  wl_u32 cap;
  wl_u32 pad0;
} wl_beam_params;

#define WL_BEAM_LAYOUT_LIST(X, offsetof) \
  X(sizeof(wl_beam)) \
  X(offsetof(wl_beam, org_len)) \
  X(offsetof(wl_beam, dir_r)) \
  X(offsetof(wl_beam, power)) \
  X(sizeof(wl_beam_params)) \
  X(offsetof(wl_beam_params, count)) \
  X(offsetof(wl_beam_params, flags)) \
  X(offsetof(wl_beam_params, cap))
#define WL_BEAM_LAYOUT_COUNT 8

#endif
