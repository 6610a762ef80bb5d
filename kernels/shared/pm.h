/* pm.h: what photon mapping needs from the materials, and the radiance estimate.
 *
 * Photon mapping splits every BSDF into a diffuse part D (Lambert; the seed material's kd and
 * ktd lobes) and a specular part S (everything else: smooth and rough dielectrics, the seed
 * material's Phong or mirror lobes). Photons are stored where D is nonzero; a camera path
 * stops at the first vertex where it picks D (with probability pm_diffuse_prob) and keeps
 * going through S. Which estimator counts which light path is in docs/photon-mapping.md.
 *
 * Radiance estimate (Jensen 2001, eq. 7.6): L(x, wo) ~ sum_p f(wo, wp) dPhi_p w_p / (pi r^2 c)
 * over the k - 1 nearest photons within max_radius, r = distance of the k-th (max_radius,
 * and all photons found, when fewer than k were found), w_p = 1 - d_p / (k_c r) with c = 1 - 2 / (3 k_c) for the cone filter,
 * w = c = 1 for the box filter. Photons from the other side of the surface are rejected by
 * the kd-tree query (kdtree.h) when the material has no diffuse transmission. With
 * precompute the estimate is the sample-point one instead (pm_splat): every photon a disc of
 * its own k-NN radius. */
#ifndef WL_PM_H
#define WL_PM_H
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/photon.h"
#include "shared/bsdf.h"
#include "shared/kdtree.h"

#ifndef WL_PM_GLOBAL_CAUSTICS
#define WL_PM_GLOBAL_CAUSTICS 0 /* pm without a caustic map: the global map has the caustics */
#endif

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

/* The estimate from the cnt photons idx[] at squared distances d2[] found within r2, idx[0]
 * the farthest. When k were found, the k-th lies on the disc's boundary (r is its distance),
 * not inside it: the sum leaves it out, so that for a uniform density the k - 1 inside make
 * (k - 1) / (pi r^2), whose mean is the density, where k / (pi r^2) is high by k / (k - 1).
 * The cone filter's c is the mean weight of a photon uniform in the disc, so the same holds
 * for it. With fewer than k (r = max_radius, a fixed disc) every photon counts. */
static inline float3 pm_irradiance_of(__global const wl_photon *ph, int cnt, const uint *idx,
                                      const float *d2, float r2, const pm_knobs *kn) {
  if (cnt == 0 || !(r2 > 0.0f)) return (float3)(0.0f);
  float r = sqrt(r2);
  float3 s = kd_weighted_power(ph, cnt, idx, d2, r, kn->cone_k);
  if (cnt >= min(kn->k, KD_MAX_K))
    s -= kd_power_weight(d2[0], r, kn->cone_k) * ph[idx[0]].power.xyz;
  return s / (WL_PI * r2 * pm_cone_norm(kn));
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

/* The sample-point irradiance at x from a map that pm_precompute prepared (host/precompute.c):
 * the n photons of the map in tree order, followed in the same buffer by 2n float4, each
 * node's squared k-NN radius and the box its subtree's discs reach (kd_splat_sum). Every
 * photon is a disc of its own radius that integrates to its power, so the estimate conserves
 * the map's flux, where the k-NN estimate at x (a "balloon" estimate) counts a concentrated
 * caustic again over a halo around it. With WL_PM_BIAS_EST, *err gets the error estimate's
 * irradiance sums added (kd_splat_err). */
static inline float3 pm_splat(__global const wl_photon *ph, uint n, float3 x, float3 nn,
                              uint mask, const pm_knobs *kn KD_SPLAT_ERR_PARAM) {
  if (n == 0u) return (float3)(0.0f);
  __global const float4 *reach = (__global const float4 *)(ph + n);
  return kd_splat_sum(ph, reach, n, x, nn, kn->flat, mask, kn->cone_k KD_SPLAT_ERR_ARG(err));
}

#if WL_PM_BIAS_EST
/* acc += f times e, term by term: an irradiance's error sums seen through the BRDF value f. */
static inline void pm_err_add(kd_splat_err *acc, float3 f, const kd_splat_err *e) {
  acc->d += f * e->d;
  acc->g0 += f * e->g0;
  acc->g1 += f * e->g1;
}
#endif

/* Reflected radiance at x from one map: f times the irradiance of each side the diffuse
 * part sees (the front nn, and the back for diffuse transmission). precomputed: the map
 * holds pm_precompute's radii (pm_splat). With WL_PM_BIAS_EST (precomputed maps only: the
 * k-NN estimate has no error sums), *err gets the radiance's error sums added, the same f
 * applied (kd_splat_err; the caller applies the path weight). */
static inline float3 pm_estimate(__global const wl_photon *ph, uint n, float3 x, float3 nn,
                                 const wl_material *m, uint mask, int precomputed,
                                 const pm_knobs *kn KD_SPLAT_ERR_PARAM) {
#if WL_PM_BIAS_EST
  kd_splat_err e = {(float3)(0.0f), (float3)(0.0f), (float3)(0.0f)};
  float3 f = pm_diffuse_f(m, nn, nn);
  float3 L = f * pm_splat(ph, n, x, nn, mask, kn, &e);
  pm_err_add(err, f, &e);
  if (pm_two_sided(m)) {
    kd_splat_err eb = {(float3)(0.0f), (float3)(0.0f), (float3)(0.0f)};
    float3 fb = pm_diffuse_f(m, nn, -nn);
    L += fb * pm_splat(ph, n, x, -nn, mask, kn, &eb);
    pm_err_add(err, fb, &eb);
  }
  (void)precomputed;
  return L;
#else
  float3 L = pm_diffuse_f(m, nn, nn) *
             (precomputed ? pm_splat(ph, n, x, nn, mask, kn) : pm_irradiance(ph, n, x, nn, mask, kn));
  if (pm_two_sided(m))
    L += pm_diffuse_f(m, nn, -nn) * (precomputed ? pm_splat(ph, n, x, -nn, mask, kn)
                                                 : pm_irradiance(ph, n, x, -nn, mask, kn));
  return L;
#endif
}
#endif
