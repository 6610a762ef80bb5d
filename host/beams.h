/* beams.h: photon beams on the host (issue 24): the records' bits, the BVH over the beams
 * and its leaf-ordered copy for the kernels. The estimator itself is device code
 * (kernels/shared/beams.h); docs/media.md, "Photon beams", has the model. */
#ifndef WL_BEAMS_HOST_H
#define WL_BEAMS_HOST_H
#include <stddef.h>
#include "../kernels/shared/wl_beam_types.h"

/* The power.w bits of a beam in medium `medium` (< 256) whose photon made `depth` bounces
 * before it (clamped to 255). */
wl_u32 wl_beam_bits(wl_u32 medium, wl_u32 depth);
/* Writes a beam record: start o, unit direction d, length len, radius r, power, bits. */
void wl_beam_set(wl_beam *b, const float o[3], const float d[3], float len, float r,
                 const float power[3], wl_u32 bits);

#endif
