/* wl_math.h: small device-side vector helpers: orthonormal bases, robust ray offsets,
 * luminance. OpenCL C only. */
#ifndef WL_MATH_H
#define WL_MATH_H

#define WL_PI 3.14159265358979323846f
#define WL_INV_PI 0.31830988618379067154f
#define WL_INF INFINITY

static inline float3 wl_xyz(float4 v) { return (float3)(v.x, v.y, v.z); }
static inline float wl_max3(float3 v) { return fmax(v.x, fmax(v.y, v.z)); }
static inline float wl_mean3(float3 v) { return (v.x + v.y + v.z) * (1.0f / 3.0f); }
static inline float wl_sqr(float x) { return x * x; }
static inline int wl_finite3(float3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

/* Orthonormal basis around unit n (Duff et al. 2017, "Building an Orthonormal Basis,
 * Revisited"): no branch on a threshold, no cancellation. */
static inline void math_onb(float3 n, float3 *t, float3 *b) {
  float s = n.z >= 0.0f ? 1.0f : -1.0f;
  float a = -1.0f / (s + n.z);
  float c = n.x * n.y * a;
  *t = (float3)(1.0f + s * n.x * n.x * a, s * c, -s * n.x);
  *b = (float3)(c, s + n.y * n.y * a, -n.y);
}

static inline float3 math_to_world(float3 v, float3 n) {
  float3 t, b;
  math_onb(n, &t, &b);
  return v.x * t + v.y * b + v.z * n;
}

/* Moves a surface point off its surface towards the side of n (the side the new ray leaves
 * to), by a few ulps of its own coordinates: Wächter & Binder, "A Fast and Robust Method for
 * Avoiding Self-Intersection", Ray Tracing Gems ch. 6. The offset scales with |p|, so it is
 * right for millimetre detail near the origin and for kilometre-sized scenes alike. */
static inline float3 math_offset_ray(float3 p, float3 n) {
  const float origin = 1.0f / 32.0f, float_scale = 1.0f / 65536.0f, int_scale = 256.0f;
  int3 of = convert_int3(int_scale * n);
  float3 pi = (float3)(as_float(as_int(p.x) + (p.x < 0.0f ? -of.x : of.x)),
                       as_float(as_int(p.y) + (p.y < 0.0f ? -of.y : of.y)),
                       as_float(as_int(p.z) + (p.z < 0.0f ? -of.z : of.z)));
  return (float3)(fabs(p.x) < origin ? p.x + float_scale * n.x : pi.x,
                  fabs(p.y) < origin ? p.y + float_scale * n.y : pi.y,
                  fabs(p.z) < origin ? p.z + float_scale * n.z : pi.z);
}

static inline float math_power_heuristic(float a, float b) {
  float a2 = a * a, b2 = b * b;
  return (a2 + b2) > 0.0f ? a2 / (a2 + b2) : 0.0f;
}
#endif
