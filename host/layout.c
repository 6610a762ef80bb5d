/* layout.c: the host's view of the shared struct layouts (sizes asserted at compile time;
 * the full offset list compared with the device's by tests/test_layout.c). */
#include "layout.h"
#include <stddef.h>
#include "../kernels/shared/wl_layout.h"

_Static_assert(sizeof(wl_material) == 112, "wl_material layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_light) == 96, "wl_light layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_photon) == 32, "wl_photon layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_photon_params) == 96, "wl_photon_params layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_estimate_params) == 48, "wl_estimate_params layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_vpoint) == 48, "wl_vpoint layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_tri) == 16, "wl_tri layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_bvh4_node) == 112, "wl_bvh4_node layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_tri4) == 160, "wl_tri4 layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_frame_params) == 256, "wl_frame_params layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_path) == 96, "wl_path layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_shadow) == 48, "wl_shadow layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_ray) == 32, "wl_ray layout changed: update wl_types.h docs and the probe");
_Static_assert(sizeof(wl_hit) == 16, "wl_hit layout changed: update wl_types.h docs and the probe");
_Static_assert(offsetof(wl_frame_params, width) == 176, "vectors first, scalars after");
_Static_assert(offsetof(wl_path, t) == 64, "wl_path vectors first");
_Static_assert(offsetof(wl_material, type) == 48, "wl_material vectors first");

#define WL_COUNT(x) +1
#define WL_STORE(x) out[n++] = (wl_u32)(x);
size_t wl_layout_host(wl_u32 *out, size_t max) {
  size_t n = 0;
  if (max < WL_LAYOUT_COUNT) return 0;
  WL_LAYOUT_LIST(WL_STORE, offsetof)
  return n;
}
