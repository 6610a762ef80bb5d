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
 * to). The distance is 2^-15 (256 float ulps) of `scale`, the largest coordinate magnitude of
 * the triangle the point lies on: the rounding error of the hit point and of the next ray's
 * intersection test grows with the vertex coordinates (not with the point's own coordinates,
 * which can be near 0 on a huge floor), so the offset is relative to them. The same scene at
 * 1 mm and at 10 km therefore gives the same picture (tests/test_render.c). Compare
 * Wächter & Binder, Ray Tracing Gems ch. 6, which scale per component of the point itself. */
static inline float math_offset_scale(float3 a, float3 b, float3 c) {
  float3 m = fmax(fmax(fabs(a), fabs(b)), fabs(c));
  return fmax(fmax(m.x, m.y), fmax(m.z, 1e-30f));
}

static inline float3 math_offset_ray(float3 p, float3 n, float scale) {
  return p + n * (scale * 0x1p-15f);
}

/* The cosine of the widest angle between the unit axis n and the directions from p to the
 * corners of the box [lo, hi], or -1 when a corner is not in front of p along n: the smallest
 * cone about n that holds the box, since a convex cone holds a box when it holds its corners.
 * -1 also where a corner's squared distance leaves the float range. The eight corners go
 * through float8 lanes (lane c takes hi on axis j where bit j of c is set), with rsqrt for
 * length() and the division: photon_trace.cl's ph_emit runs as scalar code a work-item at a
 * time, and a loop over the corners there took about a quarter of its samples on the pool's
 * caustic map (docs/performance.md). */
static inline float math_box_cone(float3 p, float3 n, float3 lo, float3 hi) {
  float3 a = lo - p, b = hi - p;
  float8 vx = (float8)(a.x, b.x, a.x, b.x, a.x, b.x, a.x, b.x);
  float8 vy = (float8)(a.y, a.y, b.y, b.y, a.y, a.y, b.y, b.y);
  float8 vz = (float8)(a.z, a.z, a.z, a.z, b.z, b.z, b.z, b.z);
  float8 l2 = vx * vx + vy * vy + vz * vz;
  float8 c = (vx * n.x + vy * n.y + vz * n.z) * rsqrt(l2);
  /* p on a corner, or a corner too far or too near to square (l2 infinite, or below
   * FLT_MIN where subnormals lose the digits; length() would still scale): -1, the caller's
   * whole lobe, which always holds the box */
  c = select((float8)(-1.0f), c, (l2 >= FLT_MIN) & isfinite(l2));
  float4 m4 = fmin(c.lo, c.hi);
  float cmin = fmin(fmin(m4.x, m4.y), fmin(m4.z, m4.w));
  return cmin > 0.0f ? cmin : -1.0f;
}

static inline float math_power_heuristic(float a, float b) {
  float a2 = a * a, b2 = b * b;
  return (a2 + b2) > 0.0f ? a2 / (a2 + b2) : 0.0f;
}
#endif
