/* bsdf.h: the materials, one copy for camera paths and (later) photons.
 *
 * Conventions: directions are unit world vectors pointing AWAY from the surface (wo towards
 * where the path came from, wi towards where it goes next). n is the shading normal as
 * stored; its side is "outside" (index ior_out), the other side "inside" (ior_in), so a single
 * open water sheet with normals up has air above and water below. The functions return
 * f * |cos(wi, n)| so callers never multiply the cosine themselves.
 *  - bsdf_sample: draws wi; weight = f |cos| / pdf of the chosen lobe (lobes picked by
 *    probability, as the thesis's Russian roulette over ks/kd/kts/ktd); pdf = the full
 *    mixture pdf (0 for a delta lobe), used for MIS. Returns 0 when the path is absorbed.
 *  - bsdf_eval: f |cos| and the mixture pdf for a given pair (0 for delta lobes).
 *  - importance = 0 for radiance (camera paths: transmission scales by (eta_o/eta_i)^2, the
 *    (n_t/n_i)^2 radiance law seen backwards), 1 for importance/photons (no scaling).
 * Every material compiles only when its WL_FEAT_* flag is on. */
#ifndef WL_BSDF_H
#define WL_BSDF_H
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/sampling.h"
#include "shared/water.h"

#define WL_LOBE_DELTA 1u
#define WL_LOBE_TRANSMIT 2u
#define WL_LOBE_DIFFUSE 4u
#define WL_MIN_ALPHA 1.0e-4f

typedef struct {
  float3 wi;
  float3 weight;
  float pdf;
  uint lobe;
  float eta2; /* (eta_t / eta_o)^2 of a refraction in radiance mode, else 1 (path.h's RR) */
} bsdf_sample_t;

/* Side bookkeeping shared by the dielectric-like materials. */
typedef struct {
  float3 nn;    /* n flipped to the side of wo */
  float eta_o;  /* index on wo's side */
  float eta_t;  /* index on the other side */
  float cos_o;  /* dot(wo, nn) >= 0 */
} bsdf_side;

static inline bsdf_side bsdf_side_of(const wl_material *m, float3 n, float3 wo) {
  bsdf_side s;
  float c = dot(wo, n);
  int outside = c >= 0.0f;
  s.nn = outside ? n : -n;
  s.eta_o = outside ? m->ior_out : m->ior_in;
  s.eta_t = outside ? m->ior_in : m->ior_out;
  s.cos_o = fabs(c);
  return s;
}

static inline float bsdf_transmit_scale(const bsdf_side *s, int importance) {
  return importance ? 1.0f : wl_sqr(s->eta_o / s->eta_t);
}

/* ---- microfacet distributions (Walter et al. 2007), in terms of m relative to nn ---- */
#if WL_FEAT_COOK_TORRANCE
static inline float mf_d(uint dist, float alpha, float3 m, float3 nn) {
  float c = dot(m, nn);
  if (c <= 0.0f) return 0.0f;
  float3 x = cross(m, nn);
  float s2 = dot(x, x), c2 = c * c, a2 = alpha * alpha;
  if (dist == WL_MF_BECKMANN) {
    float e = exp(-s2 / (c2 * a2));
    return e / (WL_PI * a2 * c2 * c2);
  }
  return a2 / (WL_PI * wl_sqr(c2 * a2 + s2)); /* GGX */
}

static inline float mf_g1(uint dist, float alpha, float3 v, float3 m, float3 nn) {
  float cv = dot(v, nn);
  if (dot(v, m) * cv <= 0.0f) return 0.0f;
  float c2 = cv * cv;
  float3 x = cross(v, nn);
  float s2 = dot(x, x);
  if (s2 <= 0.0f) return 1.0f;
  float tan2 = s2 / c2;
  if (dist == WL_MF_BECKMANN) {
    float a = 1.0f / (alpha * sqrt(tan2));
    if (a >= 1.6f) return 1.0f;
    return (3.535f * a + 2.181f * a * a) / (1.0f + 2.276f * a + 2.577f * a * a);
  }
  return 2.0f / (1.0f + sqrt(1.0f + alpha * alpha * tan2));
}

/* Draws m with density D(m) (m . nn) about z (local frame). */
static inline float3 mf_sample(uint dist, float alpha, float2 u) {
  float tan2 = dist == WL_MF_BECKMANN ? -alpha * alpha * log(1.0f - u.x)
                                      : alpha * alpha * u.x / fmax(1.0f - u.x, 1e-12f);
  float c = 1.0f / sqrt(1.0f + tan2);
  float s = sqrt(tan2) * c; /* not sqrt(1 - c^2): c rounds to 1 for tan2 < 6e-8 */
  float2 cs = sampling_circle(u.y);
  return (float3)(s * cs.x, s * cs.y, c);
}

/* Probability of choosing reflection given the Fresnel term at m. */
static inline float ct_reflect_prob(const wl_material *m, float F) {
  int r = (m->flags & WL_MATF_REFLECT) != 0, t = (m->flags & WL_MATF_TRANSMIT) != 0;
  return r && t ? F : (r ? 1.0f : 0.0f);
}

/* f |wi.nn| and the sampling pdf of reflection wo -> wi about the microfacet normal m (m is
 * the unit half vector of wo and wi, on nn's side). ct_sample passes the m it drew: rebuilding
 * it as normalize(wo + wi) cancels badly at grazing wo on a near-smooth surface. (A refracted
 * sample is evaluated through ct_eval: its rebuilt m is the one the rounded wi belongs to.) */
static inline float3 ct_eval_reflect(const wl_material *mat, const bsdf_side *s, float alpha,
                                     float3 wo, float3 wi, float3 m, float *pdf) {
  float com = dot(wo, m), ct;
  float F = water_fresnel(com, s->eta_o, s->eta_t, &ct);
  float D = mf_d(mat->distribution, alpha, m, s->nn);
  float G = mf_g1(mat->distribution, alpha, wo, m, s->nn) * mf_g1(mat->distribution, alpha, wi, m, s->nn);
  float pr = ct_reflect_prob(mat, F);
  *pdf = pr * D * dot(m, s->nn) / (4.0f * com);
  return wl_xyz(mat->spec) * (F * D * G / (4.0f * s->cos_o));
}

/* The same for transmission wo -> wi through m (on nn's side, wo.m > 0 > wi.m). */
static inline float3 ct_eval_transmit(const wl_material *mat, const bsdf_side *s, float alpha,
                                      float3 wo, float3 wi, float3 m, int importance,
                                      float *pdf) {
  float com = dot(wo, m), cim = dot(wi, m);
  *pdf = 0.0f;
  if (com <= 0.0f || cim >= 0.0f) return (float3)(0.0f);
  float ct;
  float F = water_fresnel(com, s->eta_o, s->eta_t, &ct);
  if (F >= 1.0f) return (float3)(0.0f);
  float D = mf_d(mat->distribution, alpha, m, s->nn);
  float G = mf_g1(mat->distribution, alpha, wo, m, s->nn) * mf_g1(mat->distribution, alpha, wi, m, s->nn);
  float denom = s->eta_o * com + s->eta_t * cim;
  float d2 = denom * denom;
  float pr = ct_reflect_prob(mat, F);
  *pdf = (1.0f - pr) * D * dot(m, s->nn) * s->eta_t * s->eta_t * fabs(cim) / d2;
  float eta_x = importance ? s->eta_t : s->eta_o;
  /* f |ci| = (1-F) D G |wi.m||wo.m| eta_x^2 / (|wo.n| denom^2) */
  return wl_xyz(mat->spec) *
         ((1.0f - F) * D * G * fabs(cim) * com * eta_x * eta_x / (s->cos_o * d2));
}

static inline float3 ct_eval(const wl_material *mat, float3 n, float3 wo, float3 wi,
                             int importance, float *pdf) {
  bsdf_side s = bsdf_side_of(mat, n, wo);
  float alpha = fmax(mat->roughness, WL_MIN_ALPHA);
  float ci = dot(wi, s.nn);
  *pdf = 0.0f;
  if (s.cos_o <= 0.0f || ci == 0.0f) return (float3)(0.0f);
  if (ci > 0.0f) {
    if (!(mat->flags & WL_MATF_REFLECT)) return (float3)(0.0f);
    return ct_eval_reflect(mat, &s, alpha, wo, wi, normalize(wo + wi), pdf);
  }
  if (!(mat->flags & WL_MATF_TRANSMIT) || fabs(s.eta_o - s.eta_t) < 1e-6f) return (float3)(0.0f);
  float3 m = -(s.eta_o * wo + s.eta_t * wi);
  float ml = length(m);
  if (!(ml > 0.0f)) return (float3)(0.0f);
  m /= ml;
  if (dot(m, s.nn) < 0.0f) m = -m;
  return ct_eval_transmit(mat, &s, alpha, wo, wi, m, importance, pdf);
}

static inline int ct_sample(const wl_material *mat, float3 n, float3 wo, float3 u,
                            int importance, bsdf_sample_t *out) {
  bsdf_side s = bsdf_side_of(mat, n, wo);
  if (s.cos_o <= 0.0f) return 0;
  if (fabs(s.eta_o - s.eta_t) < 1e-6f && (mat->flags & WL_MATF_TRANSMIT)) {
    /* index-matched: the interface is invisible; transmission is a straight delta */
    out->wi = -wo;
    out->weight = wl_xyz(mat->spec);
    out->pdf = 0.0f;
    out->lobe = WL_LOBE_DELTA | WL_LOBE_TRANSMIT;
    return 1;
  }
  float alpha = fmax(mat->roughness, WL_MIN_ALPHA);
  float3 m = math_to_world(mf_sample(mat->distribution, alpha, u.xy), s.nn);
  float com = dot(wo, m);
  if (com <= 0.0f) return 0;
  float ct;
  float F = water_fresnel(com, s.eta_o, s.eta_t, &ct);
  float pr = ct_reflect_prob(mat, F);
  float3 wi;
  uint lobe;
  if (u.z < pr) {
    wi = water_reflect(wo, m);
    if (dot(wi, s.nn) <= 0.0f) return 0;
    lobe = 0u;
  } else {
    if (F >= 1.0f) return 0;
    wi = water_refract(wo, m, s.eta_o / s.eta_t, ct);
    if (dot(wi, s.nn) >= 0.0f) return 0;
    lobe = WL_LOBE_TRANSMIT;
  }
  float pdf;
  float3 f = lobe ? ct_eval(mat, n, wo, wi, importance, &pdf)
                  : ct_eval_reflect(mat, &s, alpha, wo, wi, m, &pdf);
  if (!(pdf > 0.0f) || !wl_finite3(f)) return 0;
  out->wi = wi;
  out->weight = f / pdf;
  out->pdf = pdf;
  out->lobe = lobe;
  if (lobe) out->eta2 = 1.0f / bsdf_transmit_scale(&s, importance);
  return 1;
}
#endif

/* ---- the thesis's seed material: ks/kd/kts/ktd with Phong lobes ---- */
#if WL_FEAT_SEED
static inline float3 seed_ideal_t(const bsdf_side *s, float3 wo) {
  float ct;
  float F = water_fresnel(s->cos_o, s->eta_o, s->eta_t, &ct);
  if (F >= 1.0f) return water_reflect(wo, s->nn); /* TIR: the lobe follows the mirror */
  return water_refract(wo, s->nn, s->eta_o / s->eta_t, ct);
}

static inline float3 seed_eval(const wl_material *mat, float3 n, float3 wo, float3 wi,
                               int importance, float *pdf) {
  bsdf_side s = bsdf_side_of(mat, n, wo);
  float ci = dot(wi, s.nn);
  float3 tint = wl_xyz(mat->spec), alb = wl_xyz(mat->albedo), f = (float3)(0.0f);
  float p = 0.0f;
  int phong = mat->phong_n < WL_PHONG_DELTA;
  if (ci > 0.0f) {
    if (phong && mat->ks > 0.0f) {
      float q = mat->ks * sampling_phong_pdf(dot(wi, water_reflect(wo, s.nn)), mat->phong_n);
      p += q; f += q * tint;
    }
    float q = mat->kd * ci * WL_INV_PI;
    p += q; f += q * alb;
  } else if (ci < 0.0f) {
    if (phong && mat->kts > 0.0f) {
      float q = mat->kts * sampling_phong_pdf(dot(wi, seed_ideal_t(&s, wo)), mat->phong_n);
      p += q; f += q * tint * bsdf_transmit_scale(&s, importance);
    }
    float q = mat->ktd * (-ci) * WL_INV_PI;
    p += q; f += q * alb;
  }
  *pdf = p;
  return f;
}

static inline int seed_sample(const wl_material *mat, float3 n, float3 wo, float3 u,
                              int importance, bsdf_sample_t *out) {
  bsdf_side s = bsdf_side_of(mat, n, wo);
  float x = u.z;
  int phong = mat->phong_n < WL_PHONG_DELTA;
  float3 wi;
  uint lobe;
  if (x < mat->ks) {
    float3 r = water_reflect(wo, s.nn);
    wi = phong ? math_to_world(sampling_phong(u.xy, mat->phong_n), r) : r;
    if (dot(wi, s.nn) <= 0.0f) return 0;
    out->weight = wl_xyz(mat->spec);
    lobe = phong ? 0u : WL_LOBE_DELTA;
  } else if ((x -= mat->ks) < mat->kd) {
    wi = math_to_world(sampling_cosine(u.xy), s.nn);
    out->weight = wl_xyz(mat->albedo);
    lobe = WL_LOBE_DIFFUSE;
  } else if ((x -= mat->kd) < mat->kts) {
    float3 t = seed_ideal_t(&s, wo);
    wi = phong ? math_to_world(sampling_phong(u.xy, mat->phong_n), t) : t;
    if (dot(wi, s.nn) >= 0.0f) return 0;
    out->weight = wl_xyz(mat->spec) * bsdf_transmit_scale(&s, importance);
    out->eta2 = 1.0f / bsdf_transmit_scale(&s, importance);
    lobe = (phong ? 0u : WL_LOBE_DELTA) | WL_LOBE_TRANSMIT;
  } else if ((x -= mat->kts) < mat->ktd) {
    wi = math_to_world(sampling_cosine(u.xy), -s.nn);
    out->weight = wl_xyz(mat->albedo);
    lobe = WL_LOBE_DIFFUSE | WL_LOBE_TRANSMIT;
  } else {
    return 0; /* absorbed: 1 - ks - kd - kts - ktd */
  }
  out->wi = wi;
  out->lobe = lobe;
  out->pdf = 0.0f;
  if (!(lobe & WL_LOBE_DELTA)) {
    /* one-sample mixture: weight over all smooth lobes, f|cos| / (sum_k k p_k) */
    float pdf;
    float3 f = seed_eval(mat, n, wo, wi, importance, &pdf);
    if (!(pdf > 0.0f)) return 0;
    out->pdf = pdf;
    out->weight = f / pdf;
  }
  return 1;
}
#endif

/* ---- dispatch ---- */
static inline int bsdf_sample(const wl_material *mat, float3 n, float3 wo, float3 u,
                              int importance, bsdf_sample_t *out) {
  out->eta2 = 1.0f;
  switch (mat->type) {
#if WL_FEAT_LAMBERT
    case WL_MAT_LAMBERT: {
      float3 nn = dot(wo, n) >= 0.0f ? n : -n;
      float3 l = sampling_cosine(u.xy);
      if (!(l.z > 0.0f)) return 0;
      out->wi = math_to_world(l, nn);
      out->weight = wl_xyz(mat->albedo);
      out->pdf = l.z * WL_INV_PI;
      out->lobe = WL_LOBE_DIFFUSE;
      return 1;
    }
#endif
#if WL_FEAT_DIELECTRIC
    case WL_MAT_DIELECTRIC: {
      bsdf_side s = bsdf_side_of(mat, n, wo);
      float ct;
      float F = water_fresnel(s.cos_o, s.eta_o, s.eta_t, &ct);
      out->pdf = 0.0f;
      if (u.z < F) {
        out->wi = water_reflect(wo, s.nn);
        out->weight = wl_xyz(mat->spec);
        out->lobe = WL_LOBE_DELTA;
      } else {
        out->wi = water_refract(wo, s.nn, s.eta_o / s.eta_t, ct);
        out->weight = wl_xyz(mat->spec) * bsdf_transmit_scale(&s, importance);
        out->eta2 = 1.0f / bsdf_transmit_scale(&s, importance);
        out->lobe = WL_LOBE_DELTA | WL_LOBE_TRANSMIT;
      }
      return 1;
    }
#endif
#if WL_FEAT_COOK_TORRANCE
    case WL_MAT_COOK_TORRANCE: return ct_sample(mat, n, wo, u, importance, out);
#endif
#if WL_FEAT_SEED
    case WL_MAT_SEED: return seed_sample(mat, n, wo, u, importance, out);
#endif
    default: return 0; /* emitters and unknown types absorb */
  }
}

static inline float3 bsdf_eval(const wl_material *mat, float3 n, float3 wo, float3 wi,
                               int importance, float *pdf) {
  *pdf = 0.0f;
  switch (mat->type) {
#if WL_FEAT_LAMBERT
    case WL_MAT_LAMBERT: {
      float co = dot(wo, n), ci = dot(wi, n);
      if (co * ci <= 0.0f) return (float3)(0.0f);
      *pdf = fabs(ci) * WL_INV_PI;
      return wl_xyz(mat->albedo) * (fabs(ci) * WL_INV_PI);
    }
#endif
#if WL_FEAT_COOK_TORRANCE
    case WL_MAT_COOK_TORRANCE: return ct_eval(mat, n, wo, wi, importance, pdf);
#endif
#if WL_FEAT_SEED
    case WL_MAT_SEED: return seed_eval(mat, n, wo, wi, importance, pdf);
#endif
    default: (void)n; (void)wo; (void)wi; (void)importance; return (float3)(0.0f);
  }
}

/* Whether next-event estimation can see anything through this material. */
static inline int bsdf_has_smooth_lobe(const wl_material *mat) {
  switch (mat->type) {
    case WL_MAT_LAMBERT:
    case WL_MAT_COOK_TORRANCE: return 1;
    case WL_MAT_SEED:
      return mat->kd > 0.0f || mat->ktd > 0.0f ||
             (mat->phong_n < WL_PHONG_DELTA && (mat->ks > 0.0f || mat->kts > 0.0f));
    default: return 0;
  }
}
#endif
