/* photon.h: the photon record's packed fields (wl_photon in wl_types.h).
 * Directions use the octahedral map (Meyer et al. 2010, "On floating-point normal vectors"):
 * 16 bits per coordinate, worst-case angular error about 1e-4 rad, far below what a density
 * estimate over k photons resolves. */
#ifndef WL_PHOTON_H
#define WL_PHOTON_H
#include "shared/wl_types.h"

/* Octahedral map of a unit vector to [0,1]^2. */
static inline float2 photon_oct(float3 d) {
  float s = fabs(d.x) + fabs(d.y) + fabs(d.z);
  float2 p = s > 0.0f ? d.xy / s : (float2)(0.0f);
  if (d.z < 0.0f) {
    float2 q = (float2)(1.0f) - fabs(p.yx);
    p = (float2)(p.x >= 0.0f ? q.x : -q.x, p.y >= 0.0f ? q.y : -q.y);
  }
  return p * 0.5f + 0.5f;
}

static inline float3 photon_unoct(float2 u) {
  float2 p = u * 2.0f - 1.0f;
  float3 d = (float3)(p, 1.0f - fabs(p.x) - fabs(p.y));
  if (d.z < 0.0f) {
    float2 q = (float2)(1.0f) - fabs(d.yx);
    d.x = d.x >= 0.0f ? q.x : -q.x;
    d.y = d.y >= 0.0f ? q.y : -q.y;
  }
  return normalize(d);
}

static inline uint photon_pack_dir(float3 d) {
  float2 o = photon_oct(d);
  uint ux = (uint)clamp(rint(o.x * 65535.0f), 0.0f, 65535.0f);
  uint uy = (uint)clamp(rint(o.y * 65535.0f), 0.0f, 65535.0f);
  return ux | (uy << 16);
}

static inline float3 photon_unpack_dir(uint b) {
  return photon_unoct((float2)((float)(b & 0xffffu), (float)(b >> 16)) * (1.0f / 65535.0f));
}

static inline float3 photon_dir(const wl_photon *p) { return photon_unpack_dir(as_uint(p->power.w)); }
static inline uint photon_bits(const wl_photon *p) { return as_uint(p->pos.w); }
static inline uint photon_axis(const wl_photon *p) { return photon_bits(p) & WL_PH_AXIS_MASK; }
static inline uint photon_flags(const wl_photon *p) { return photon_bits(p) & WL_PHF_MASK; }
static inline float3 photon_normal(const wl_photon *p) {
  uint b = photon_bits(p);
  return photon_unoct((float2)((float)((b >> 16) & 0xffu), (float)(b >> 24)) * (1.0f / 255.0f));
}

/* nn: the surface's shading normal on the side the photon arrived from. */
static inline wl_photon photon_make(float3 x, float3 power, float3 dir, uint flags, float3 nn,
                                     uint depth) {
  wl_photon p;
  flags |= min(depth, WL_PH_DEPTH_MAX) << WL_PH_DEPTH_SHIFT;
  float2 o = photon_oct(nn);
  uint nb = (uint)clamp(rint(o.x * 255.0f), 0.0f, 255.0f) |
            ((uint)clamp(rint(o.y * 255.0f), 0.0f, 255.0f) << 8);
  p.pos = (float4)(x, as_float(flags | (nb << 16) | WL_PH_LEAF));
  p.power = (float4)(power, as_float(photon_pack_dir(dir)));
  return p;
}
#endif
