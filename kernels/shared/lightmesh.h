/* lightmesh.h (device): where the light mesh's caustics are read (host/lightmesh.h makes
 * them, kernels/lightmesh.cl computes them): the receivers' lightmaps of caustic irradiance,
 * read by the camera paths at their first diffuse vertex (pm_shade.cl, in place of the
 * caustic map for the light it covers), and the test by which the caustic photon map leaves
 * that light out (photon_trace.cl). Included with WL_FEAT_LIGHT_MESH only.
 *
 * The light it covers: L T D, a sun's light refracted once by a smooth dielectric (the
 * water's surface) straight onto a receiver, a planar lambert rectangle of the scene.
 *
 * Receiver r is LM_RECV_F4 float4s of recv:
 *   [0] origin (the rectangle's corner, u = v = 0), w: the texel size h (m)
 *   [1] unit u axis, w: as_float(nu), the texels along u
 *   [2] unit v axis, w: as_float(nv)
 *   [3] unit normal of the lit side (towards the water), w: as_float(first texel)
 *   [4] x: dot(normal, origin), y: the blur radius used (m), zw: 0
 * texels: float4 irradiance (W/m^2, rgb; w 0) of texel (i, j) at first + j nu + i, for the
 * square [i h, (i+1) h] x [j h, (j+1) h] of the rectangle, the sun's disk blur applied.
 * tri_recv[prim]: the receiver triangle prim lies on, or LM_NONE. */
#ifndef WL_LIGHTMESH_DEVICE_H
#define WL_LIGHTMESH_DEVICE_H

#define LM_NONE 0xffffffffu
#define LM_RECV_F4 5u
#define LM_MAX_RECEIVERS 16u

/* pt_shade's and ph_interact's arguments for the light mesh (appended to PT_PM_PARAMS). */
#define PT_LM_PARAMS                                                                         \
  , __global const float4 *lm_recv, __global const float4 *lm_texels,                        \
      __global const uint *lm_tri_recv
#define PT_LM_ARGS , lm_recv, lm_texels, lm_tri_recv

/* Texel (clamped to the rectangle) of receiver r at integer coordinates (i, j). */
static inline float3 lm_texel(__global const float4 *tex, uint first, uint nu, uint nv, int i,
                              int j) {
  i = clamp(i, 0, (int)nu - 1);
  j = clamp(j, 0, (int)nv - 1);
  return tex[first + (uint)j * nu + (uint)i].xyz;
}

/* The caustic irradiance at x on receiver r, bilinear between texel centres, seen from the
 * side whose geometric normal is ng_out (facing the viewer): 0 from the unlit side. */
static inline float3 lm_irradiance(__global const float4 *recv, __global const float4 *tex,
                                   uint r, float3 x, float3 ng_out) {
  __global const float4 *R = recv + LM_RECV_F4 * r;
  const float4 o = R[0], eu = R[1], ev = R[2], nr = R[3];
  if (!(dot(ng_out, nr.xyz) > 0.0f)) return (float3)(0.0f);
  const float h = o.w;
  const uint nu = as_uint(eu.w), nv = as_uint(ev.w), first = as_uint(nr.w);
  const float3 q = x - o.xyz;
  const float u = dot(q, eu.xyz) / h - 0.5f, v = dot(q, ev.xyz) / h - 0.5f;
  const float fi = floor(u), fj = floor(v), a = u - fi, b = v - fj;
  const int i = (int)fi, j = (int)fj;
  return (1.0f - b) * ((1.0f - a) * lm_texel(tex, first, nu, nv, i, j) +
                       a * lm_texel(tex, first, nu, nv, i + 1, j)) +
         b * ((1.0f - a) * lm_texel(tex, first, nu, nv, i, j + 1) +
              a * lm_texel(tex, first, nu, nv, i + 1, j + 1));
}

/* The light mesh's caustic radiance towards the viewer at a diffuse vertex on triangle prim
 * (material part `part`, the sampled diffuse part): f E with f = albedo / pi for lambert,
 * 0 elsewhere (receivers are lambert). */
static inline float3 lm_shade(__global const float4 *recv, __global const float4 *tex,
                              __global const uint *tri_recv, uint prim, float3 x, float3 ng,
                              float3 wo, const wl_material *part) {
  const uint r = tri_recv[prim];
  if (r == LM_NONE || part->type != WL_MAT_LAMBERT) return (float3)(0.0f);
  const float3 ng_out = dot(wo, ng) >= 0.0f ? ng : -ng;
  return wl_xyz(part->albedo) * (1.0f / WL_PI) * lm_irradiance(recv, tex, r, x, ng_out);
}

/* Whether a photon that arrives at triangle prim after exactly one bounce, a refraction
 * through a smooth dielectric (flags: WL_PPF_LM, no medium scattering), carries light the
 * light mesh holds: then the caustic map leaves it out. */
static inline int lm_covers(__global const uint *tri_recv, uint prim, uint depth, uint flags) {
  return depth == 1u && (flags & WL_PPF_LM) && !(flags & (WL_PPF_VOLUME | WL_PPF_DIFFUSE)) &&
         tri_recv[prim] != LM_NONE;
}
#endif
