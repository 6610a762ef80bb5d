/* layout_probe.cl: the device compiler's sizes and offsets of the shared structs, in the
 * order of WL_LAYOUT_LIST (shared/wl_layout.h); out[0] = how many entries follow. */
#include "shared/wl_types.h"
#include "shared/wl_layout.h"

#define WL_DEV_OFFSETOF(type, field) ((uint)((size_t)&(((type *)0)->field)))
#define WL_STORE(x) out[1 + n++] = (uint)(x);
__kernel void layout_probe(__global uint *out) {
  if (get_global_id(0) != 0) return;
  uint n = 0;
  WL_LAYOUT_LIST(WL_STORE, WL_DEV_OFFSETOF)
  out[0] = n;
}
