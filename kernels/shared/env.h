/* env.h: the environment (the sky, or an environment image) as a light of next-event
 * estimation (WL_FEAT_ENV_LIGHT, pt): sampling a direction from a piecewise-constant
 * distribution over a latitude-longitude table, and its pdf for the MIS weight of rays that
 * escape.
 *
 * The table (host/env_light.c builds it) follows the light cdf, and the sky block when
 * WL_FEAT_SKY, in the light_cdf buffer:
 *   [0] W (columns, longitude phi = atan2(z, x) in [0, 2 pi)), [1] H (rows, theta =
 *   acos(y) in [0, pi], row 0 at the zenith), [2] unused, [3] the WL_LIGHT_ENV's index in
 *   the lights (floats hold these integers exactly);
 *   then the marginal cdf over rows (H + 1 entries, 0 ... 1), then each row's cdf over its
 *   columns (W + 1 entries each, 0 ... 1).
 * A cell's probability is its rows' cdf step times its column step; within the cell the
 * sample is uniform in (phi, theta), so the solid-angle pdf is
 *   p(w) = H W P(cell) / (2 pi^2 sin theta)
 * (d omega = sin theta d theta d phi = 2 pi^2 sin theta du dt on the unit square). The
 * radiance of a sample is the environment's own (env_radiance: the sky's closed form or the
 * image's bilinear lookup, as escaping rays see them); the table only shapes the pdf. */
#ifndef WL_ENV_H
#define WL_ENV_H
#include "shared/wl_config.h"
#include "shared/wl_math.h"
#if WL_FEAT_SKY
#include "shared/sky.h"
#endif
#if WL_FEAT_ENVMAP
#include "shared/texture.h"
#endif

#define WL_ENV_HEADER 4u

/* The table in the light_cdf buffer. */
static inline __global const float *env_table(__global const float *cdf, uint num_lights) {
  return cdf + max(num_lights, 1u) + (WL_FEAT_SKY ? 24u : 0u);
}

/* The first k in [0, n) with c[k + 1] > u (c: n + 1 entries, c[0] = 0 <= u < c[n] = 1): the
 * interval holding u, never one of zero width. */
static inline uint env_search(__global const float *c, uint n, float u) {
  uint lo = 0u, hi = n - 1u;
  while (lo < hi) {
    uint mid = (lo + hi) >> 1;
    if (c[mid + 1u] > u) hi = mid; else lo = mid + 1u;
  }
  return lo;
}

/* The unit direction of (phi, theta). */
static inline float3 env_dir(float phi, float theta) {
  float st = sin(theta);
  return (float3)(st * cos(phi), cos(theta), st * sin(phi));
}

/* A direction from u (uniform in [0,1)^2) and its solid-angle pdf (0: none). */
static inline float3 env_sample(__global const float *tab, float2 u, float *pdf) {
  uint w = (uint)tab[0], h = (uint)tab[1];
  __global const float *marg = tab + WL_ENV_HEADER;
  float ur = fmin(u.y, 0x1.fffffep-1f), uc = fmin(u.x, 0x1.fffffep-1f);
  uint i = env_search(marg, h, ur);
  __global const float *row = marg + (h + 1u) + i * (w + 1u);
  uint j = env_search(row, w, uc);
  float pr = marg[i + 1u] - marg[i], pc = row[j + 1u] - row[j];
  float fr = clamp((ur - marg[i]) / pr, 0.0f, 1.0f), fc = clamp((uc - row[j]) / pc, 0.0f, 1.0f);
  float theta = WL_PI * ((float)i + fr) / (float)h, phi = 2.0f * WL_PI * ((float)j + fc) / (float)w;
  float st = sin(theta);
  *pdf = st > 0.0f ? (float)(w * h) * pr * pc / (2.0f * WL_PI * WL_PI * st) : 0.0f;
  return env_dir(phi, theta);
}

/* The pdf with which env_sample gives unit direction d. */
static inline float env_pdf(__global const float *tab, float3 d) {
  uint w = (uint)tab[0], h = (uint)tab[1];
  float st = sqrt(d.x * d.x + d.z * d.z); /* sin theta, accurate near the poles */
  float theta = atan2(st, d.y), phi = atan2(d.z, d.x);
  if (phi < 0.0f) phi += 2.0f * WL_PI;
  if (!(st > 0.0f)) return 0.0f;
  uint i = min((uint)(theta * (float)h * WL_INV_PI), h - 1u);
  uint j = min((uint)(phi * (float)w * (0.5f * WL_INV_PI)), w - 1u);
  __global const float *marg = tab + WL_ENV_HEADER;
  __global const float *row = marg + (h + 1u) + i * (w + 1u);
  return (float)(w * h) * (marg[i + 1u] - marg[i]) * (row[j + 1u] - row[j]) /
         (2.0f * WL_PI * WL_PI * st);
}

#if WL_FEAT_ENVMAP
/* An environment image's value towards d (shared/path.h's lat-long mapping; >= 0). */
static inline float3 env_image_le(wl_texture t, __global const wl_tex_image *images,
                                  __global const float4 *texels, float3 d) {
  float2 uv = (float2)(0.5f + atan2(d.z, d.x) * (0.5f * WL_INV_PI),
                       1.0f - acos(clamp(d.y, -1.0f, 1.0f)) * WL_INV_PI);
  return fmax(tex_eval(t, images, texels, uv, 0.0f).xyz, 0.0f);
}
#endif

/* The environment light's index in the lights. */
static inline uint env_light_index(__global const float *tab) { return (uint)tab[3]; }

#endif
