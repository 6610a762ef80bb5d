/* sheets.h: the shadow-ray test against the sheets of wl_frame_params (host/sheets.h says
 * what a sheet is and why the test is exact). Used by the shading stages before they queue or
 * trace a shadow ray. */
#ifndef WL_SHEETS_H_CL
#define WL_SHEETS_H_CL
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"

/* Whether the segment o + t d, 0 < t < tmax, crosses one of the sheets' boxes from its
 * bottom face to its top face or back (wl_frame_params.sheet_lo/hi): such a segment crosses
 * the sheet (host/sheets.h), so a shadow ray along it is occluded, as the traversal would
 * find. The two crossings are tested inside a rectangle shrunk by a margin; any segment the
 * test is not sure of is left to the traversal. */
static inline int pt_sheets_occlude(__constant wl_frame_params *fp, float3 o, float3 d,
                                    float tmax) {
#if WL_FEAT_SHEETS
  for (uint i = 0; i < fp->num_sheets; ++i) {
    float3 lo = wl_xyz(fp->sheet_lo[i]), hi = wl_xyz(fp->sheet_hi[i]);
    if (!((o.y < lo.y && d.y > 0.0f) || (o.y > hi.y && d.y < 0.0f))) continue;
    float t0 = (lo.y - o.y) / d.y, t1 = (hi.y - o.y) / d.y;
    float ta = fmin(t0, t1), tb = fmax(t0, t1);
    if (!(tb < tmax)) continue;
    float2 a = o.xz + ta * d.xz, b = o.xz + tb * d.xz;
    if (a.x > lo.x && a.x < hi.x && a.y > lo.z && a.y < hi.z && b.x > lo.x && b.x < hi.x &&
        b.y > lo.z && b.y < hi.z)
      return 1;
  }
#else
  (void)fp; (void)o; (void)d; (void)tmax;
#endif
  return 0;
}

#endif
