/* sampling.h: direction sampling with matching pdfs (solid angle). Local frames have z up. */
#ifndef WL_SAMPLING_H
#define WL_SAMPLING_H
#include "shared/wl_math.h"

/* (cos 2 pi u, sin 2 pi u) for u in [0, 1): cospi/sinpi reduce their argument exactly and
 * cheaply, where cos/sin of 2 pi u go through PoCL's general argument reduction (a sixth of
 * the photon emission kernel's time in perf). */
static inline float2 sampling_circle(float u) { return (float2)(cospi(2.0f * u), sinpi(2.0f * u)); }

/* Cosine-weighted hemisphere (Malley): pdf = cos / pi. */
static inline float3 sampling_cosine(float2 u) {
  float r = sqrt(u.x);
  float2 cs = sampling_circle(u.y);
  return (float3)(r * cs.x, r * cs.y, sqrt(fmax(0.0f, 1.0f - u.x)));
}

/* Phong lobe (n+1)/(2 pi) cos^n about z: cos = u^(1/(n+1)). pdf = (n+1)/(2pi) cos^n. */
static inline float3 sampling_phong(float2 u, float n) {
  float c = pow(u.x, 1.0f / (n + 1.0f));
  float s = sqrt(fmax(0.0f, 1.0f - c * c));
  float2 cs = sampling_circle(u.y);
  return (float3)(s * cs.x, s * cs.y, c);
}
static inline float sampling_phong_pdf(float c, float n) {
  return c > 0.0f ? (n + 1.0f) * (0.5f * WL_INV_PI) * pow(c, n) : 0.0f;
}

/* Uniform cone of half-angle acos(cos_max) about z: pdf = 1 / (2 pi (1 - cos_max)). */
static inline float3 sampling_cone(float2 u, float cos_max) {
  float c = 1.0f - u.x * (1.0f - cos_max);
  float s = sqrt(fmax(0.0f, 1.0f - c * c));
  float2 cs = sampling_circle(u.y);
  return (float3)(s * cs.x, s * cs.y, c);
}

/* Uniform point on a triangle: barycentrics (b1, b2) of v1, v2 (Heitz 2019's square-root-free
 * warp would do too; this is the classic sqrt map). */
static inline float2 sampling_triangle(float2 u) {
  float su = sqrt(u.x);
  return (float2)(su * (1.0f - u.y), su * u.y);
}
#endif
