/* bsdf_test.cl: thin entry points over the device optics and sampling code, for the unit
 * tests (tests/test_optics.c, tests/test_sampling.c, tests/test_bsdf_ref.c). Built with every
 * material flag on.
 * Each kernel runs one case per work-item and writes plain float4 results. */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/rng.h"
#include "shared/bsdf.h"

/* in[i] = (cos_i, eta_i, eta_t, -); out[i] = (R, cos_t, 0, 0) */
__kernel void t_fresnel(__global const float4 *in, __global float4 *out, uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float ct;
  float R = water_fresnel(in[i].x, in[i].y, in[i].z, &ct);
  out[i] = (float4)(R, ct, 0.0f, 0.0f);
}

/* w[i] = (direction away from the surface, eta_i/eta_t in w), m = +z; out = refracted dir,
 * w = 1 under total internal reflection. */
__kernel void t_refract(__global const float4 *w, __global float4 *out, uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float3 d = wl_xyz(w[i]), m = (float3)(0.0f, 0.0f, 1.0f);
  float ct;
  float R = water_fresnel(dot(d, m), 1.0f, 1.0f / w[i].w, &ct);
  if (R >= 1.0f) { out[i] = (float4)(0.0f, 0.0f, 0.0f, 1.0f); return; }
  out[i] = (float4)(water_refract(d, m, w[i].w, ct), 0.0f);
}

/* n samples of mat from (normal nrm, outgoing wo): wi_pdf = (wi, pdf) or w = -1 when the
 * sample failed; weight = (weight, lobe bits); eval = bsdf_eval at the sampled wi (f|cos|,
 * pdf). */
__kernel void t_bsdf_sample(__global const wl_material *mat, float4 nrm, float4 wo, uint n,
                            uint seed, uint importance, __global float4 *wi_pdf,
                            __global float4 *weight, __global float4 *eval) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_material m = *mat;
  float4 u = rng_u4(i, seed, 0x9e3779b9u, 7u);
  bsdf_sample_t s;
  if (!bsdf_sample(&m, wl_xyz(nrm), wl_xyz(wo), u.xyz, (int)importance, &s)) {
    wi_pdf[i] = (float4)(0.0f, 0.0f, 0.0f, -1.0f);
    weight[i] = (float4)(0.0f);
    eval[i] = (float4)(0.0f);
    return;
  }
  wi_pdf[i] = (float4)(s.wi, s.pdf);
  weight[i] = (float4)(s.weight, (float)s.lobe);
  float pdf;
  float3 f = bsdf_eval(&m, wl_xyz(nrm), wl_xyz(wo), s.wi, (int)importance, &pdf);
  eval[i] = (float4)(f, pdf);
}

/* bsdf_eval for given directions: out = (f|cos|, pdf). */
__kernel void t_bsdf_eval(__global const wl_material *mat, float4 nrm, float4 wo, uint n,
                          uint importance, __global const float4 *wi, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_material m = *mat;
  float pdf;
  float3 f = bsdf_eval(&m, wl_xyz(nrm), wl_xyz(wo), wl_xyz(wi[i]), (int)importance, &pdf);
  out[i] = (float4)(f, pdf);
}

/* bsdf_eval per item for pairs: q[i] = (wo, importance in w), wi[i] = (wi, -), normal +z;
 * out = (f|cos|, pdf). */
__kernel void t_bsdf_eval_pairs(__global const wl_material *mat, uint n,
                                __global const float4 *q, __global const float4 *wi,
                                __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_material m = *mat;
  float pdf;
  float3 nrm = (float3)(0.0f, 0.0f, 1.0f);
  float3 f = bsdf_eval(&m, nrm, wl_xyz(q[i]), wl_xyz(wi[i]), (int)q[i].w, &pdf);
  out[i] = (float4)(f, pdf);
}

/* The microfacet terms alone, normal +z: in[i] = (m, alpha), v[i] = (v, distribution);
 * out = (D(m), G1(v, m), 0, 0). */
__kernel void t_mf_terms(uint n, __global const float4 *in, __global const float4 *v,
                         __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float3 nn = (float3)(0.0f, 0.0f, 1.0f), m = wl_xyz(in[i]);
  uint dist = (uint)v[i].w;
  out[i] = (float4)(mf_d(dist, in[i].w, m, nn), mf_g1(dist, in[i].w, wl_xyz(v[i]), m, nn),
                    0.0f, 0.0f);
}

/* Pixel sample positions: out[s] = rng_cmj(s, n, pattern). */
__kernel void t_cmj(uint n, uint pattern, __global float2 *out) {
  uint s = get_global_id(0);
  if (s >= n) return;
  out[s] = rng_cmj(s, n, pattern);
}

/* Uniform random floats: out[i] = rng_u4(i, a, b, c). */
__kernel void t_rng(uint n, uint a, uint b, uint c, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  out[i] = rng_u4(i, a, b, c);
}

/* Hilbert cells: out[d] = rng_hilbert(d, order) for d < 4^order. */
__kernel void t_hilbert(uint order, __global uint2 *out) {
  uint d = get_global_id(0);
  if (d >= (1u << (2u * order))) return;
  out[d] = rng_hilbert(d, (int)order);
}

/* out[i] = math_box_cone(p[i], n[i], lo[i], hi[i]), i < m. */
__kernel void t_box_cone(uint m, __global const float4 *p, __global const float4 *n,
                         __global const float4 *lo, __global const float4 *hi,
                         __global float *out) {
  uint i = get_global_id(0);
  if (i >= m) return;
  out[i] = math_box_cone(p[i].xyz, n[i].xyz, lo[i].xyz, hi[i].xyz);
}

/* Stratified samples: out[i] = rng_stratum(i, n, random bits) and pts[i] its point along the
 * Hilbert curve (rng_curve_point), as ph_emit draws them. */
__kernel void t_stratum(uint n, uint seed, __global float *out, __global float2 *pts) {
  uint i = get_global_id(0);
  if (i >= n) return;
  uint4 h = rng_pcg4d((uint4)(i, seed, 7u, 3u));
  float u = rng_stratum(i, n, h.x);
  out[i] = u;
  pts[i] = rng_curve_point(u, h.y, h.z);
}
