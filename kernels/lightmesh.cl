#line 2 "lightmesh.cl"
/* lightmesh.cl: the deterministic caustics of the suns through the water's surface, the
 * "light mesh" (Ernst et al. 2005; Wallace's WebGL water): host/lightmesh.c runs it once a
 * frame, before the photon maps. A program of its own, built with the scene's feature
 * options (so that the media and the shared headers read as in the renderer).
 *
 * lm_vertices: one work-item a (sun, caster vertex): From: the vertex, its shading normal,
 *   its material (a smooth dielectric: the water); To: its record: the refracted direction
 *   and Fresnel transmittance (water.h, as the renderer's BSDF), whether the sun sees it
 *   (a shadow ray through the scene's BVH), the medium the refracted light enters.
 * lm_splat: one work-item a (sun, caster triangle): From: its three vertex records; To: the
 *   accumulators of the receiver that the ray from its centroid (along the vertices' mean
 *   refracted direction) reaches first: the triangle's transmitted flux
 *   E_sun A |cos| mean(T vis) mean(Tr) (Tr the medium's transmittance along each vertex's
 *   ray to the receiver's plane), spread uniformly over the triangle
 *   the three refracted rays cut out of the receiver's plane, each texel taking the share of
 *   the projected area it holds (exact polygon clipping). Fixed point (flux * scale in ulong,
 *   atomic adds), so the sums are the same in every order: frames are deterministic. A
 *   projected triangle of (almost) no area, at a focus, puts its flux in the texel of its
 *   centroid (counted: stats[1]); one of more than LM_SPLAT_MAX texels likewise (stats[2]).
 * lm_resolve: one work-item a texel: From: the accumulators; To: the irradiance texel, flux /
 *   texel area, convolved with a disk of the sun's blur radius (its angular radius in the
 *   water times the mean length of the receiver's refracted rays; the host makes the
 *   weights: each tap the share of its texel inside the disk), so that the irradiance at a
 *   focus stays finite and is spread as the sun's disk spreads it.
 * Receivers and texels: kernels/shared/lightmesh.h. */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/bvh.h"
#include "shared/water.h"
#if WL_FEAT_MEDIA
#include "shared/media.h"
#endif
#include "shared/lightmesh.h"

#pragma OPENCL EXTENSION cl_khr_int64_base_atomics : enable

#define LM_SPLAT_MAX 65536u  /* texels of a projected triangle's box splatted exactly */
#define LM_VREC 2u           /* float4s of a vertex record */
/* stats: [0] triangles splatted, [1] focus (point) splats, [2] oversize (point) splats,
 *        [3] (host: receivers whose blur was capped), [4] triangles whose light reached no
 *        receiver;
 *        ulong at [8..]: [8] flux splatted, [10] flux off the receivers (fixed point) */

/* From: vertex list cvert (scene vertex, material), suns (light indices) of lights.
 * To: rec[(sun * ncv + i) * LM_VREC ..]: (t, T) and (vis, as_float(the medium t enters),
 * 0, 0); T = 0 where the sun lies in the vertex's tangent plane or beyond total reflection. */
__kernel void lm_vertices(__global const uint2 *cvert, uint ncv, __global const uint *suns,
                          uint nsun, __global const wl_light *lights,
                          __global const wl_material *materials, __global const float4 *pos,
                          __global const float4 *nrm, __global const wl_bvh4_node *nodes,
                          __global const wl_tri4 *packets, float offset,
                          __global float4 *rec) {
  const uint gid = get_global_id(0);
  if (gid >= ncv * nsun) return;
  const uint sun = gid / ncv, i = gid - sun * ncv;
  const uint2 cv = cvert[i];
  const wl_light l = lights[suns[sun]];
  const wl_material m = materials[cv.y];
  const float3 s = wl_xyz(l.p0), p = pos[cv.x].xyz;
  float3 n = nrm[cv.x].xyz;
  __global float4 *out = rec + (size_t)gid * LM_VREC;
  float ci = dot(s, n), ct;
  /* the sun on the side the normal points to (the air, ior_out), else from below */
  const int from_out = ci >= 0.0f;
  float eta_i = from_out ? m.ior_out : m.ior_in, eta_t = from_out ? m.ior_in : m.ior_out;
  if (!from_out) n = -n, ci = -ci;
  const float F = water_fresnel(ci, eta_i, eta_t, &ct);
  const uint med = m.medium_in == WL_MEDIUM_KEEP ? 0u : (from_out ? m.medium_in : m.medium_out);
  if (!(ct > 0.0f) || !(ci > 0.0f)) {
    out[0] = (float4)(-n, 0.0f); /* a direction for the projection; no flux */
    out[1] = (float4)(0.0f, as_float(med), 0.0f, 0.0f);
    return;
  }
  const float3 t = water_refract(s, n, eta_i / eta_t, ct);
  const float vis = bvh_occluded(nodes, packets, p + offset * n, s, WL_INF) ? 0.0f : 1.0f;
  out[0] = (float4)(t, 1.0f - F);
  out[1] = (float4)(vis, as_float(med), 0.0f, 0.0f);
}

/* Twice the signed area of the polygon p[0..n). */
static float lm_area2(const float2 *p, int n) {
  float a = 0.0f;
  for (int k = 0; k < n; ++k) {
    const float2 u = p[k], v = p[k + 1 < n ? k + 1 : 0];
    a += u.x * v.y - u.y * v.x;
  }
  return a;
}

/* Clips polygon p[0..n) (n <= 7) to the side of axis `ax` (0: x, 1: y) where sg * (c - e)
 * >= 0 (sg = 1: coordinate >= e; -1: <= e), into q; returns the new count. */
static int lm_clip(const float2 *p, int n, int ax, float e, float sg, float2 *q) {
  int m = 0;
  for (int k = 0; k < n; ++k) {
    const float2 a = p[k], b = p[k + 1 < n ? k + 1 : 0];
    const float da = sg * ((ax ? a.y : a.x) - e), db = sg * ((ax ? b.y : b.x) - e);
    if (da >= 0.0f) q[m++] = a;
    if ((da >= 0.0f) != (db >= 0.0f)) {
      const float w = da / (da - db);
      q[m++] = a + w * (b - a);
    }
  }
  return m;
}

/* The share of triangle t (texel coordinates, twice its area |a2|) in texel (i, j). The
 * clipping runs in the texel's own frame (its corner at 0): the shoelace sum of coordinates
 * of hundreds of texels would lose a part in 1e3 of a texel's area to cancellation. */
static float lm_coverage(const float2 *t, float a2, int i, int j) {
  float2 p[8], q[8];
  const float2 c = (float2)((float)i, (float)j);
  p[0] = t[0] - c, p[1] = t[1] - c, p[2] = t[2] - c;
  int n = 3;
  n = lm_clip(p, n, 0, 0.0f, 1.0f, q);
  n = lm_clip(q, n, 0, 1.0f, -1.0f, p);
  n = lm_clip(p, n, 1, 0.0f, 1.0f, q);
  n = lm_clip(q, n, 1, 1.0f, -1.0f, p);
  return n < 3 ? 0.0f : fabs(lm_area2(p, n)) / a2;
}

/* Adds flux phi (rgb) times scale to texel k's three accumulators. */
static void lm_add(__global ulong *acc, uint k, float3 phi, float scale) {
  const float3 v = phi * scale;
  if (v.x > 0.0f) atom_add(&acc[3u * k + 0u], convert_ulong_sat_rte(v.x));
  if (v.y > 0.0f) atom_add(&acc[3u * k + 1u], convert_ulong_sat_rte(v.y));
  if (v.z > 0.0f) atom_add(&acc[3u * k + 2u], convert_ulong_sat_rte(v.z));
}

/* Splats flux phi spread over triangle t (texel coordinates) into receiver r's texels;
 * returns 0 for an exact splat, 1 for a focus point splat, 2 for an oversize one. */
static uint lm_splat_tri(__global ulong *acc, uint first, uint nu, uint nv, const float2 *t,
                         float3 phi, float scale, float3 *lost) {
  const float a2 = fabs((t[1].x - t[0].x) * (t[2].y - t[0].y) -
                        (t[2].x - t[0].x) * (t[1].y - t[0].y));
  const float2 lo = fmin(t[0], fmin(t[1], t[2])), hi = fmax(t[0], fmax(t[1], t[2]));
  const int i0 = max((int)floor(lo.x), 0), i1 = min((int)floor(hi.x), (int)nu - 1);
  const int j0 = max((int)floor(lo.y), 0), j1 = min((int)floor(hi.y), (int)nv - 1);
  const float box = (hi.x - lo.x + 1.0f) * (hi.y - lo.y + 1.0f);
  const int point = !(a2 > 1e-6f) || !(box <= (float)LM_SPLAT_MAX);
  if (point || i0 > i1 || j0 > j1) {
    const float2 c = (t[0] + t[1] + t[2]) * (1.0f / 3.0f);
    const int ci = (int)floor(c.x), cj = (int)floor(c.y);
    if (ci >= 0 && ci < (int)nu && cj >= 0 && cj < (int)nv)
      lm_add(acc, first + (uint)cj * nu + (uint)ci, phi, scale);
    else
      *lost += phi;
    return point ? (a2 > 1e-6f ? 2u : 1u) : 0u;
  }
  float in = 0.0f;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const float w = lm_coverage(t, a2, i, j);
      if (w > 0.0f) lm_add(acc, first + (uint)j * nu + (uint)i, phi * w, scale), in += w;
    }
  *lost += phi * fmax(0.0f, 1.0f - in); /* the part beyond the rectangle */
  return 0u;
}

/* Counts a triangle whose light reaches no receiver (stats[4], its flux into [10]). */
static void lm_unreached(__global uint *stats, float fscale) {
  atomic_inc(&stats[4]);
  atom_add((__global ulong *)(stats + 10), convert_ulong_sat_rte(fscale));
}

/* From: caster triangles ctri (three caster-vertex indices, w unused), the caster vertices
 * cvert, the vertex records, e_sun[sun] the suns' normal irradiance (rgb) and direction.
 * The receiver is the one the ray from the triangle's centroid along its vertices' mean
 * refracted direction reaches first (closest hit); the vertices' rays are cut by its plane.
 * To: the receivers' accumulators acc, per receiver the flux and the flux-weighted ray length
 * (racc: 2 ulong a receiver, fixed point), the stats. */
__kernel void lm_splat(__global const uint4 *ctri, uint nct, __global const uint2 *cvert,
                       uint ncv, uint nsun, __global const float4 *e_sun,
                       __global const float4 *pos, __global const float4 *rec,
                       __global const float4 *recv, __global const wl_bvh4_node *nodes,
                       __global const wl_tri4 *packets, __global const uint *tri_recv,
                       float offset, __global ulong *acc, __global ulong *racc,
                       __global uint *stats, float scale
#if WL_FEAT_MEDIA
                       , __global const wl_medium *media
#endif
                       ) {
  const uint gid = get_global_id(0);
  if (gid >= nct * nsun) return;
  const uint sun = gid / nct, c = gid - sun * nct;
  const uint4 ct = ctri[c];
  const uint v[3] = {ct.x, ct.y, ct.z};
  float4 A[3], B[3];
  float3 p[3];
  for (int k = 0; k < 3; ++k) {
    __global const float4 *r = rec + (size_t)(sun * ncv + v[k]) * LM_VREC;
    A[k] = r[0], B[k] = r[1];
    p[k] = pos[cvert[v[k]].x].xyz;
  }
  const float3 ng = cross(p[1] - p[0], p[2] - p[0]);
  /* the flux through the triangle: E A |cos| = E |ng . s| / 2, times mean(T vis) */
  __global const float4 *sd = e_sun + 2u * sun;
  const float3 s = sd[1].xyz;
  const float tv = (A[0].w * B[0].x + A[1].w * B[1].x + A[2].w * B[2].x) * (1.0f / 3.0f);
  float3 phi = sd[0].xyz * (0.5f * fabs(dot(ng, s)) * tv);
  if (!(wl_max3(phi) > 0.0f)) return;
  const float fscale = scale * wl_mean3(phi);
  const float3 cen = (p[0] + p[1] + p[2]) * (1.0f / 3.0f);
  const float3 dir = normalize(A[0].xyz + A[1].xyz + A[2].xyz);
  const float3 nb = dot(ng, dir) < 0.0f ? ng : -ng; /* the side the light leaves from */
  wl_hit hit;
  const uint R = bvh_closest(nodes, packets, cen - offset * normalize(nb), dir, WL_INF, &hit)
                     ? tri_recv[hit.prim] : LM_NONE;
  if (R == LM_NONE) { /* it goes where the light mesh does not reach (the photons') */
    lm_unreached(stats, fscale);
    return;
  }
  __global const float4 *Rr = recv + LM_RECV_F4 * R;
  const float4 o = Rr[0], eu = Rr[1], ev = Rr[2], nr = Rr[3], dr = Rr[4];
  const float h = o.w;
  float2 t[3];
  float3 tr = (float3)(0.0f);
  float L = 0.0f;
  for (int k = 0; k < 3; ++k) { /* the refracted ray from p[k] cut by the receiver's plane */
    const float den = dot(nr.xyz, A[k].xyz);
    if (!(den < -1e-6f)) { /* parallel to it, or leaving its lit side */
      lm_unreached(stats, fscale);
      return;
    }
    const float d = (dr.x - dot(nr.xyz, p[k])) / den;
    const float3 q = p[k] + A[k].xyz * d - o.xyz;
    t[k] = (float2)(dot(q, eu.xyz), dot(q, ev.xyz)) / h;
    L += d * (1.0f / 3.0f);
#if WL_FEAT_MEDIA
    const uint med = as_uint(B[k].y);
    tr += (med ? media_transmittance(media[med], d) : (float3)(1.0f)) * (1.0f / 3.0f);
#else
    tr += (float3)(1.0f / 3.0f);
#endif
  }
  phi *= tr;
  float3 lost = (float3)(0.0f);
  const uint kind = lm_splat_tri(acc, as_uint(nr.w), as_uint(eu.w), as_uint(ev.w), t, phi,
                                 scale, &lost);
  atomic_inc(&stats[0]);
  if (kind) atomic_inc(&stats[kind]);
  const float mphi = wl_mean3(phi - lost);
  atom_add(&racc[2u * R], convert_ulong_sat_rte(scale * mphi));
  atom_add(&racc[2u * R + 1u], convert_ulong_sat_rte(scale * mphi * L));
  atom_add((__global ulong *)(stats + 8), convert_ulong_sat_rte(scale * mphi));
  if (wl_max3(lost) > 0.0f)
    atom_add((__global ulong *)(stats + 10), convert_ulong_sat_rte(scale * wl_mean3(lost)));
}

/* From: acc (3 ulong a texel); the receivers, recv[r][4].z = as_float(m), w = as_float(the
 * first of its (2m+1)^2 blur weights in wts, row-major from (-m, -m); they sum to 1 over the
 * full disk, host/lightmesh.c). To: texels, the irradiance: the weighted sum of the
 * accumulators of the taps inside the rectangle (the share beyond its edge is lost as the
 * light there would be on the neighbouring surface) over the texel area. One work-item a
 * texel of all receivers (ntex in all). */
__kernel void lm_resolve(__global const ulong *acc, __global const float4 *recv, uint nrecv,
                         uint ntex, float inv_scale, __global const float *wts,
                         __global float4 *texels) {
  const uint k = get_global_id(0);
  if (k >= ntex) return;
  uint r = 0u;
  while (r + 1u < nrecv && as_uint(recv[LM_RECV_F4 * (r + 1u) + 3u].w) <= k) ++r;
  __global const float4 *R = recv + LM_RECV_F4 * r;
  const float h = R[0].w;
  const uint nu = as_uint(R[1].w), nv = as_uint(R[2].w), first = as_uint(R[3].w);
  const int m = (int)as_uint(R[4].z);
  __global const float *w = wts + as_uint(R[4].w);
  const uint idx = k - first, j = idx / nu, i = idx - j * nu;
  float3 sum = (float3)(0.0f);
  for (int dj = -m; dj <= m; ++dj)
    for (int di = -m; di <= m; ++di) {
      const int ii = (int)i + di, jj = (int)j + dj;
      const float wt = w[(dj + m) * (2 * m + 1) + (di + m)];
      if (ii < 0 || jj < 0 || ii >= (int)nu || jj >= (int)nv || !(wt > 0.0f)) continue;
      const uint q = first + (uint)jj * nu + (uint)ii;
      sum += wt * (float3)((float)acc[3u * q], (float)acc[3u * q + 1u], (float)acc[3u * q + 2u]);
    }
  texels[k] = (float4)(sum * (inv_scale / (h * h)), 0.0f);
}
