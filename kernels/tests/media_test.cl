/* media_test.cl: thin entry points over shared/media.h for tests/test_media.c. One sample,
 * walk or lookup per work-item; random numbers are rng_u4(item, seed, dimension, 0x6d656469)
 * so every run gives the same numbers. */
#include "shared/wl_types.h"
#include "shared/rng.h"
#include "shared/sampling.h"
#include "shared/media.h"

#define MEDIA_SALT 0x6d656469u
#define MEDIA_DEV_OFFSETOF(type, field) ((uint)((size_t)&(((type *)0)->field)))
#define MEDIA_STORE(x) out[1 + n++] = (uint)(x);

/* out[0] = number of entries, then WL_MEDIA_LAYOUT_LIST as the device compiler sees it. */
__kernel void t_media_layout(__global uint *out) {
  if (get_global_id(0) != 0) return;
  uint n = 0;
  WL_MEDIA_LAYOUT_LIST(MEDIA_STORE, MEDIA_DEV_OFFSETOF)
  out[0] = n;
}

/* out[i] = (media_transmittance(*m, d[i]), albedo.x) */
__kernel void t_media_tr(__global const wl_medium *m, __global const float *d, uint n,
                         __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_medium md = *m;
  float3 tr = media_transmittance(md, d[i]);
  out[i] = (float4)(tr, media_albedo(md).x);
}

/* HG samples about the propagation direction dir: wi[i] = (direction, pdf),
 * aux[i] = (cos, sin from media_hg_sample_cs, media_hg_eval_dir(dir, wi), media_phase_eval(-dir, wi)).
 * aux2[i] = (media_hg_eval(cos), media_phase_pdf(-dir, wi), |wi|, -) */
__kernel void t_media_hg_sample(float4 dir, float g, uint n, uint seed, __global float4 *wi,
                                __global float4 *aux, __global float4 *aux2) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float4 u = rng_u4(i, seed, 0u, MEDIA_SALT);
  float3 d = (float3)(dir.x, dir.y, dir.z);
  float pdf, pdf2;
  float3 w = media_hg_sample(d, g, (float2)(u.x, u.y), &pdf);
  float2 cs = media_hg_sample_cs(g, u.x, &pdf2);
  wi[i] = (float4)(w, pdf);
  aux[i] = (float4)(cs.x, cs.y, media_hg_eval_dir(d, w, g), media_phase_eval(-d, w, g));
  aux2[i] = (float4)(media_hg_eval(cs.x, g), media_phase_pdf(-d, w, g), length(w), pdf2);
}

/* out[i] = media_hg_eval_dir(dir, wi[i], g) (for the quadrature of the pdf) */
__kernel void t_media_hg_eval(float4 dir, float g, __global const float4 *wi, uint n,
                              __global float *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  out[i] = media_hg_eval_dir((float3)(dir.x, dir.y, dir.z), (float3)(wi[i].x, wi[i].y, wi[i].z), g);
}

/* Free-flight samples along a segment of length t_max: ev[i] = (t, pdf, scattered, channel),
 * wt[i] = (weight, coll.x), tr[i] = (tr, coll.y) */
__kernel void t_media_distance(__global const wl_medium *m, float4 chan_w, float t_max, uint n,
                               uint seed, __global float4 *ev, __global float4 *wt,
                               __global float4 *tr) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float4 u = rng_u4(i, seed, 1u, MEDIA_SALT);
  media_event e = media_sample_distance(*m, (float3)(chan_w.x, chan_w.y, chan_w.z), t_max,
                                        (float2)(u.x, u.y));
  ev[i] = (float4)(e.t, e.pdf, (float)e.scattered, (float)e.channel);
  wt[i] = (float4)(e.weight, e.coll.x);
  tr[i] = (float4)(e.tr, e.coll.y);
}

/* Single scattering out of a slab z in [-H, 0] (medium inside, index-matched boundaries)
 * under a collimated beam travelling along -z, one photon per item:
 *  hist[i] = (mu, weight rgb): the photon scatters once at depth z (free flight with uniform
 *            channel choice), picks an HG direction; if it goes up (mu > 0) it escapes with
 *            Tr(z / mu) and is tallied at mu; otherwise mu = -2 (no tally).
 *  pt[3 i + k] = (radiance estimate rgb, -): next-event estimate of the singly scattered
 *            radiance leaving the top towards cos theta = mus[k] per unit incident
 *            irradiance: weight * p(-mu) * Tr(z / mu) / mu at the sampled depth. */
__kernel void t_media_slab(__global const wl_medium *m, float depth_m, float4 mus, uint n,
                           uint seed, __global float4 *hist, __global float4 *pt) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_medium md = *m;
  float4 u = rng_u4(i, seed, 2u, MEDIA_SALT);
  float3 down = (float3)(0.0f, 0.0f, -1.0f);
  media_event e = media_sample_distance(md, (float3)(1.0f), depth_m, (float2)(u.x, u.y));
  float4 h = (float4)(-2.0f, 0.0f, 0.0f, 0.0f);
  float mk[3] = {mus.x, mus.y, mus.z};
  for (int k = 0; k < 3; ++k) pt[3 * i + k] = (float4)(0.0f);
  if (e.scattered) {
    float z = e.t, pdf;
    float3 w = media_hg_sample(down, md.g, (float2)(u.z, u.w), &pdf);
    if (w.z > 0.0f) h = (float4)(w.z, e.weight * media_transmittance(md, z / w.z));
    for (int k = 0; k < 3; ++k) {
      float mu = mk[k];
      float3 out = (float3)(sqrt(fmax(0.0f, 1.0f - mu * mu)), 0.0f, mu);
      float3 r = e.weight * media_hg_eval_dir(down, out, md.g) * media_transmittance(md, z / mu) / mu;
      pt[3 * i + k] = (float4)(r, 0.0f);
    }
  }
  hist[i] = h;
}

/* Random walk in a sphere of radius R of medium (no interface) lit from outside by radiance
 * 1 in every direction. Each item starts at a uniform point of the sphere going inwards
 * (cosine-weighted) and walks until it leaves the sphere (out = (weight, steps)), is absorbed
 * by the roulette (mode 1) or runs max_steps (weight 0, steps = -1).
 * mode 0: path tracing: beta *= e.weight (channel choice by beta).
 * mode 1: analog photons: beta *= e.coll, then media_rr_scatter on the albedo. */
__kernel void t_media_furnace(__global const wl_medium *m, float radius, uint mode,
                              uint max_steps, uint n, uint seed, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_medium md = *m;
  float4 u = rng_u4(i, seed, 3u, MEDIA_SALT);
  float zc = 1.0f - 2.0f * u.x, phi = 2.0f * WL_PI * u.y;
  float3 nrm = (float3)(sqrt(fmax(0.0f, 1.0f - zc * zc)) * cos(phi),
                        sqrt(fmax(0.0f, 1.0f - zc * zc)) * sin(phi), zc);
  float3 x = radius * nrm;
  float3 d = math_to_world(sampling_cosine((float2)(u.z, u.w)), -nrm);
  float3 beta = (float3)(1.0f);
  float3 albedo = media_albedo(md);
  for (uint s = 0; s < max_steps; ++s) {
    float b = dot(x, d), c = dot(x, x) - radius * radius;
    float t_exit = -b + sqrt(fmax(0.0f, b * b - c));
    float4 v = rng_u4(i, s, seed, 4u + MEDIA_SALT);
    media_event e = media_sample_distance(md, beta, t_exit, (float2)(v.x, v.y));
    if (!e.scattered) {
      out[i] = (float4)(beta * e.weight, (float)s);
      return;
    }
    if (mode == 0u) {
      beta *= e.weight;
    } else {
      beta *= e.coll;
      if (!media_rr_scatter(&beta, albedo, rng_u4(i, s, seed, 5u + MEDIA_SALT).x)) {
        out[i] = (float4)(0.0f, 0.0f, 0.0f, (float)s);
        return;
      }
    }
    x += e.t * d;
    float pdf;
    d = media_hg_sample(d, md.g, (float2)(v.z, v.w), &pdf);
  }
  out[i] = (float4)(0.0f, 0.0f, 0.0f, -1.0f);
}

/* In-scattering from a point light of intensity 1 (W/sr per channel) at lp along the segment
 * [t0, t1] of the ray o + t d: f(t) = Tr(t) sigma_s p(d -> l) Tr(|l - x|) / |l - x|^2.
 * mode 0: equiangular, 1: truncated exponential of the mean sigma_t, 2: stratified with
 * `strata` strata (item i in stratum i % strata). out[i] = (t, pdf, -, -), est[i] = (f/pdf, -). */
__kernel void t_media_segment(__global const wl_medium *m, float4 o, float4 d, float t0,
                              float t1, float4 lp, uint mode, uint strata, uint n, uint seed,
                              __global float4 *out, __global float4 *est) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_medium md = *m;
  float3 ro = (float3)(o.x, o.y, o.z), rd = (float3)(d.x, d.y, d.z);
  float3 l = (float3)(lp.x, lp.y, lp.z);
  float u = rng_u4(i, seed, 6u, MEDIA_SALT).x;
  float t, pdf;
  if (mode == 0u) {
    float4 eq = media_equiangular_setup(ro, rd, t0, t1, l);
    t = media_equiangular_sample(eq, t0, t1, u, &pdf);
    float p2 = media_equiangular_pdf(eq, t0, t1, t);
    if (fabs(p2 - pdf) > 1e-4f * pdf) pdf = -1.0f; /* flag: pdf functions disagree */
  } else if (mode == 1u) {
    float s = wl_mean3(media_sigma_t(md));
    t = media_segment_exp(s, t0, t1, u, &pdf);
    float p2 = media_segment_exp_pdf(s, t0, t1, t);
    if (fabs(p2 - pdf) > 1e-4f * pdf) pdf = -1.0f;
  } else {
    t = media_segment_stratified(t0, t1, i % strata, strata, u, &pdf);
  }
  float3 x = ro + t * rd, tl = l - x;
  float r2 = dot(tl, tl), r = sqrt(r2);
  float3 f = media_transmittance(md, t) * media_sigma_s(md) *
             media_hg_eval_dir(rd, tl / r, md.g) * media_transmittance(md, r) / r2;
  out[i] = (float4)(t, pdf, 0.0f, 0.0f);
  est[i] = (float4)(pdf > 0.0f ? f / pdf : (float3)(0.0f), 0.0f);
}
