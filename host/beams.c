/* beams.c: see beams.h. */
#include "beams.h"
#include <stddef.h>
#include <string.h>

_Static_assert(sizeof(wl_beam) == 48, "wl_beam layout changed: update wl_beam_types.h and the probe");
_Static_assert(offsetof(wl_beam, power) == 32, "wl_beam: power at 32");
_Static_assert(sizeof(wl_beam_params) == 16, "wl_beam_params layout changed");

wl_u32 wl_beam_bits(wl_u32 medium, wl_u32 depth) {
  if (depth > WL_BEAM_DEPTH_MASK) depth = WL_BEAM_DEPTH_MASK;
  return (medium & WL_BEAM_MEDIUM_MASK) | (depth << WL_BEAM_DEPTH_SHIFT);
}

void wl_beam_set(wl_beam *b, const float o[3], const float d[3], float len, float r,
                 const float power[3], wl_u32 bits) {
  memset(b, 0, sizeof *b);
  for (int k = 0; k < 3; ++k) {
    b->org_len.s[k] = o[k];
    b->dir_r.s[k] = d[k];
    b->power.s[k] = power[k];
  }
  b->org_len.s[3] = len;
  b->dir_r.s[3] = r;
  memcpy(&b->power.s[3], &bits, sizeof bits);
}
