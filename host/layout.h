/* layout.h: host side of the shared-struct layout check (see kernels/shared/wl_layout.h). */
#ifndef WL_LAYOUT_HOST_H
#define WL_LAYOUT_HOST_H
#include <stddef.h>
#include "../kernels/shared/wl_types.h"
#define WL_LAYOUT_COUNT 256
/* Writes the sizes and offsets in list order; returns how many (0 if max is too small). */
size_t wl_layout_host(wl_u32 *out, size_t max);
#endif
