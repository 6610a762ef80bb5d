/* wl_media_types.h: the homogeneous participating medium shared by the host (C11) and the
 * kernels (OpenCL C 1.2). Device functions: kernels/shared/media.h; host presets and
 * validation: host/media.[ch]; the model and the estimators: docs/media.md.
 *
 * Same rules as wl_types.h (house style 2.1): only 4-byte scalars and wl_f4 members,
 * vectors first, padded to a multiple of 16 bytes with named padN fields, no enums
 * (WL_MEDF_* constants). host/media.c asserts the sizes and offsets at compile time and
 * tests/test_media.c compares them with the device compiler's (kernels/tests/media_test.cl).
 */
#ifndef WL_MEDIA_TYPES_H
#define WL_MEDIA_TYPES_H
#include "wl_types.h"

/* ---- wl_medium.flags: summaries written by the host (wl_medium_set), for the integrators
 * and the feature flags. The device functions of media.h never rely on them for
 * correctness: they read sigma_a, sigma_s and g. ---- */
#define WL_MEDF_SCATTERS 1u    /* some channel has sigma_s > 0 */
#define WL_MEDF_CHROMATIC 2u   /* sigma_t differs between channels */
#define WL_MEDF_ABSORBS 4u     /* some channel has sigma_a > 0 */
#define WL_MEDF_DELTA_PHASE 8u /* |g| == 1: the phase function is a delta (forward/backward) */

/* One homogeneous medium. 48 bytes.
 * sigma_a: rgb absorption coefficient, per metre (>= 0); w unused (0)
 * sigma_s: rgb scattering coefficient, per metre (>= 0); w unused (0)
 *          (sigma_t = sigma_a + sigma_s; the host limits each to WL_MEDIUM_SIGMA_MAX)
 * g:       Henyey-Greenstein mean cosine in [-1, 1]; 0 isotropic, > 0 forward,
 *          +-1 a delta lobe (media.h: media_hg_*)
 * flags:   WL_MEDF_* */
typedef struct {
  wl_f4 sigma_a;
  wl_f4 sigma_s;
  float g;
  wl_u32 flags;
  wl_u32 pad0, pad1;
} wl_medium;

/* Every size and offset above, in a fixed order, for the host/device layout test (the
 * X(expr) pattern of wl_layout.h; offsetof is passed in because the device lacks it). */
#define WL_MEDIA_LAYOUT_LIST(X, offsetof) \
  X(sizeof(wl_medium)) \
  X(offsetof(wl_medium, sigma_a)) \
  X(offsetof(wl_medium, sigma_s)) \
  X(offsetof(wl_medium, g)) \
  X(offsetof(wl_medium, flags)) \
  X(offsetof(wl_medium, pad0)) \
  X(offsetof(wl_medium, pad1))
#define WL_MEDIA_LAYOUT_COUNT 7

#endif
