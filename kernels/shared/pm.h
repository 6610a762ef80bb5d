/* pm.h: what photon mapping needs from the materials, and the radiance estimate.
 *
 * Photon mapping splits every BSDF into a diffuse part D (Lambert; the seed material's kd and
 * ktd lobes) and a specular part S (everything else: smooth and rough dielectrics, the seed
 * material's Phong or mirror lobes). Photons are stored where D is nonzero; a camera path
 * stops at the first vertex where it picks D (with probability pm_diffuse_prob) and keeps
 * going through S. Which estimator counts which light path is in docs/photon-mapping.md.
 *
 * Radiance estimate (Jensen 2001, eq. 7.6): L(x, wo) ~ sum_p f(wo, wp) dPhi_p w_p / (pi r^2 c)
 * over the k nearest photons within max_radius, r = distance of the k-th (max_radius when
 * fewer were found), w_p = 1 - d_p / (k_c r) with c = 1 - 2 / (3 k_c) for the cone filter,
 * w = c = 1 for the box filter. Photons from the other side of the surface are rejected by
 * the kd-tree query (kdtree.h) when the material has no diffuse transmission. */
#ifndef WL_PM_H
#define WL_PM_H
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/photon.h"
#include "shared/bsdf.h"
#include "shared/kdtree.h"

/* Probability that a camera or gather path takes the diffuse part of m at a vertex. */
static inline float pm_diffuse_prob(const wl_material *m) {
  switch (m->type) {
    case WL_MAT_LAMBERT: return 1.0f;
#if WL_FEAT_SEED
    case WL_MAT_SEED: {
      float d = m->kd + m->ktd, t = d + m->ks + m->kts;
      return t > 0.0f ? d / t : 0.0f;
    }
#endif
    default: return 0.0f;
  }
}

/* m with only its diffuse (part = 0) or only its specular (part = 1) lobes. */
static inline wl_material pm_part(const wl_material *m, int part) {
  wl_material r = *m;
#if WL_FEAT_SEED
  if (m->type == WL_MAT_SEED) {
    if (part == 0) { r.ks = 0.0f; r.kts = 0.0f; }
    else { r.kd = 0.0f; r.ktd = 0.0f; }
  }
#endif
  (void)part;
  return r;
}

/* The diffuse BRDF value (no cosine) for light arriving from wi, seen from wo; nn is the
 * shading normal on wo's side. */
static inline float3 pm_diffuse_f(const wl_material *m, float3 nn, float3 wi) {
  float3 a = wl_xyz(m->albedo) * WL_INV_PI;
  int same = dot(wi, nn) > 0.0f;
  switch (m->type) {
    case WL_MAT_LAMBERT: return same ? a : (float3)(0.0f);
#if WL_FEAT_SEED
    case WL_MAT_SEED: return a * (same ? m->kd : m->ktd);
#endif
    default: return (float3)(0.0f);
  }
}

/* Whether the diffuse part lets light through (then both sides' photons count). */
static inline int pm_two_sided(const wl_material *m) {
#if WL_FEAT_SEED
  return m->type == WL_MAT_SEED && m->ktd > 0.0f;
#else
  (void)m;
  return 0;
#endif
}

/* Estimate knobs, from wl_pm_params on the host. */
typedef struct {
  int k;
  float max_r2;
  float cone_k;  /* 0: box filter */
  float flat;    /* ellipsoid: d^2 + flat (d.n)^2 */
} pm_knobs;

/* The cone filter's normalisation c (1 for the box filter). */
static inline float pm_cone_norm(const pm_knobs *kn) {
  return kn->cone_k > 0.0f ? 1.0f - 2.0f / (3.0f * kn->cone_k) : 1.0f;
}

/* The estimate from the cnt photons idx[] at squared distances d2[] found within r2. */
static inline float3 pm_irradiance_of(__global const wl_photon *ph, int cnt, const uint *idx,
                                      const float *d2, float r2, const pm_knobs *kn) {
  if (cnt == 0 || !(r2 > 0.0f)) return (float3)(0.0f);
  return kd_weighted_power(ph, cnt, idx, d2, sqrt(r2), kn->cone_k) /
         (WL_PI * r2 * pm_cone_norm(kn));
}

/* Irradiance at x from the photons of one map (mask: WL_PHF_* types) that arrived on the
 * side of nn (the flattened ellipsoid, if any, is flattened along nn), from the k nearest
 * found by kd_knn_hint with hint_r2 (NaN: none). *r2_used: the estimate's r^2 (max_r2 when
 * fewer than k were found); *retried as kd_knn_hint's. */
static inline float3 pm_irradiance_hint(__global const wl_photon *ph, uint n, float3 x,
                                        float3 nn, uint mask, const pm_knobs *kn,
                                        float hint_r2, float *r2_used, int *retried) {
  *r2_used = kn->max_r2;
  *retried = 0;
  if (n == 0u) return (float3)(0.0f);
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K], r2;
  int cnt = kd_knn_hint(ph, n, x, nn, kn->flat, kn->max_r2, hint_r2, mask, kn->k, idx, d2, &r2,
                        retried);
  *r2_used = r2;
  return pm_irradiance_of(ph, cnt, idx, d2, r2, kn);
}

/* The same without a hint. */
static inline float3 pm_irradiance(__global const wl_photon *ph, uint n, float3 x, float3 nn,
                                   uint mask, const pm_knobs *kn) {
  float r2;
  int retried;
  return pm_irradiance_hint(ph, n, x, nn, mask, kn, NAN, &r2, &retried);
}

/* The irradiance stored at the nearest photon (within max_radius, same side) of the
 * precomputed map: the 1 photon in 4 to which pm_precompute gave an irradiance estimate
 * (Christensen 1999), compacted into a kd-tree of their own (host/pathtrace.c). One
 * nearest-neighbour search instead of a k-NN estimate. */
static inline float3 pm_lookup(__global const wl_photon *irr, uint n, float3 x, float3 nn,
                               const pm_knobs *kn) {
  if (n == 0u) return (float3)(0.0f);
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K], r2;
  int cnt = kd_knn(irr, n, x, nn, kn->flat, kn->max_r2, WL_PHF_IRR, 1, idx, d2, &r2);
  return cnt ? wl_xyz(irr[idx[0]].power) : (float3)(0.0f);
}

/* Reflected radiance at x from one map: f times the irradiance of each side the diffuse
 * part sees (the front nn, and the back for diffuse transmission). precomputed: the map
 * holds pm_precompute's irradiance. */
static inline float3 pm_estimate(__global const wl_photon *ph, uint n, float3 x, float3 nn,
                                 const wl_material *m, uint mask, int precomputed,
                                 const pm_knobs *kn) {
  float3 L = pm_diffuse_f(m, nn, nn) *
             (precomputed ? pm_lookup(ph, n, x, nn, kn) : pm_irradiance(ph, n, x, nn, mask, kn));
  if (pm_two_sided(m))
    L += pm_diffuse_f(m, nn, -nn) * (precomputed ? pm_lookup(ph, n, x, -nn, kn)
                                                 : pm_irradiance(ph, n, x, -nn, mask, kn));
  return L;
}

/* Photon p (node i of the map) with the irradiance E (NaN or inf: 0) in its power and the
 * WL_PHF_IRR flag, as pm_precompute writes it. */
static inline void pm_put_irr(__global wl_photon *irr, uint i, wl_photon p, float3 E) {
  p.power = (float4)(wl_finite3(E) ? E : (float3)(0.0f), p.power.w);
  p.pos.w = as_float(as_uint(p.pos.w) | WL_PHF_IRR);
  irr[i] = p;
}

/* The guess at the k-th neighbour's r^2 for queries among c photons of `mask` within the
 * bounds [lo, hi]: WL_PM_PRE_GEO times the r^2 of a disc that would hold k of them if they
 * spread evenly over the box's two largest extents (photons lie on surfaces); NaN when there
 * is nothing to go by. */
static inline float pm_pre_guess(float3 lo, float3 hi, uint c, int k) {
  float3 e = hi - lo;
  float e1 = fmax(e.x, fmax(e.y, e.z)), e3 = fmin(e.x, fmin(e.y, e.z));
  float area = e1 * (e.x + e.y + e.z - e1 - e3); /* the largest times the middle one */
  return c > 0u && area > 0.0f ? WL_PM_PRE_GEO * (float)k * area / (WL_PI * (float)c) : NAN;
}

/* irr[i] = ph[i]; the photons marked WL_PHF_IRR_PICK at tracing (1 in 4) get the irradiance
 * estimate of the photons of `mask` at their position, on their side, in power, and the
 * WL_PHF_IRR flag. The tree order is kept, so irr is a valid kd-tree. The estimates are
 * pm_irradiance's, up to which of the photons tied at the k-th distance count and the order
 * of the sum.
 *
 * Work-items [0, 2^sub_level) each take the subtree of one node of level sub_level (the host
 * picks it so that the subtrees have WL_PM_PRE_SUB levels, at most 63 photons, of which about
 * 16 are picked) and answer its queries as one batch (kd_batch_collect, kd_batch_power): the
 * candidates within R of the queries' box, R^2 = pm_pre_guess from the subtree's own photons
 * (clamped to max_r2), or WL_PM_PRE_SHRINK times that when the list would overflow. On the
 * pool's caustic map 3.6 % of the picks then search the tree (2.2 % in batches whose second
 * list overflows too), and the precompute took 0.67-0.88 s against 2.73-2.80 s for one
 * kd_knn_hint search a pick (docs/performance.md). The work-items after those take the
 * 2^sub_level - 1 nodes above the subtrees, WL_PM_PRE_RUN in heap order each, where
 * neighbours in a level are neighbours in space: each search guesses WL_PM_PRE_HINT times
 * the last one's r^2 (kd_knn_hint; none after an estimate of fewer than k photons). */
__kernel void pm_precompute(__global const wl_photon *ph, uint n, uint mask, int k,
                            float max_r2, float cone_k, float flat, uint sub_level,
                            __global wl_photon *irr) {
  uint w = (uint)get_global_id(0), nsub = 1u << sub_level, ntop = nsub - 1u;
  pm_knobs kn = {k, max_r2, cone_k, flat};
  float r2;
  if (w >= nsub) { /* the nodes above the subtrees */
    uint i0 = (w - nsub) * WL_PM_PRE_RUN;
    if (i0 >= ntop) return;
    float hint = NAN;
    for (uint i = i0; i < min(ntop, i0 + WL_PM_PRE_RUN); ++i) {
      wl_photon p = ph[i];
      if (as_uint(p.pos.w) & WL_PHF_IRR_PICK) {
        int retried;
        float3 E = pm_irradiance_hint(ph, n, p.pos.xyz, photon_normal(&p), mask, &kn, hint,
                                      &r2, &retried);
        hint = kd_hint_next(r2, max_r2, WL_PM_PRE_HINT);
        pm_put_irr(irr, i, p, E);
      } else {
        irr[i] = p;
      }
    }
    return;
  }
  uint v = ntop + w;
  if (v >= n) return;
  /* the subtree level by level: its picks, the bounds of the picks and of its mask photons */
  uint qi[1u << WL_PM_PRE_SUB];
  uint nq = 0u, c = 0u;
  float3 qlo = (float3)(INFINITY), qhi = (float3)(-INFINITY), slo = qlo, shi = qhi;
  for (uint j = 0u; j < WL_PM_PRE_SUB; ++j) {
    uint first = ((v + 1u) << j) - 1u;
    if (first >= n) break;
    for (uint i = first; i < min(n, first + (1u << j)); ++i) {
      wl_photon p = ph[i];
      uint bits = as_uint(p.pos.w);
      if (bits & mask & ~WL_PH_AXIS_MASK) {
        slo = fmin(slo, p.pos.xyz);
        shi = fmax(shi, p.pos.xyz);
        ++c;
      }
      if (bits & WL_PHF_IRR_PICK) {
        qi[nq++] = i;
        qlo = fmin(qlo, p.pos.xyz);
        qhi = fmax(qhi, p.pos.xyz);
      } else {
        irr[i] = p;
      }
    }
  }
  if (nq == 0u) return;
  float g = pm_pre_guess(slo, shi, c, k);
  kd_batch b;
  g = g > max_r2 ? max_r2 : g; /* NaN stays NaN */
  kd_batch_collect(&b, ph, n, qlo, qhi, g, mask);
  /* too many within that reach (3 % of the pool's caustic batches): a list within 0.4 g */
  if (b.nc < 0 && g >= 0.0f) kd_batch_collect(&b, ph, n, qlo, qhi, WL_PM_PRE_SHRINK * g, mask);
  for (uint t = 0u; t < nq; ++t) {
    wl_photon p = ph[qi[t]];
    int cnt, searched;
    float3 s = kd_batch_power(&b, ph, n, p.pos.xyz, photon_normal(&p), flat, max_r2, mask, k,
                              cone_k, &cnt, &r2, &searched);
    float3 E = cnt > 0 && r2 > 0.0f ? s / (WL_PI * r2 * pm_cone_norm(&kn)) : (float3)(0.0f);
    pm_put_irr(irr, qi[t], p, E);
  }
}
#endif
