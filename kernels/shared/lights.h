/* lights.h: light selection in proportion to power and sampling a point or direction on
 * the chosen light, with solid-angle pdfs for MIS.
 *  lights_sample: from point x, picks a light (cdf over power) and returns the incident
 *    direction, distance (INF for the sun), emitted radiance and pdf (solid angle, includes
 *    the selection probability; 0 for delta lights, which then use weight = Le / p_select).
 *  lights_pdf_area: the pdf NEE would have had for reaching area light l at distance d
 *    with cosine cos_l on the light.
 *  The environment (WL_LIGHT_ENV, shared/env.h) is sampled from its table; its radiance is
 *    the sky's here, an image's is looked up by pt_sample_light (surface.h). */
#ifndef WL_LIGHTS_H
#define WL_LIGHTS_H
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/sampling.h"
#if WL_FEAT_ENV_LIGHT
#include "shared/env.h"
#endif

typedef struct {
  float3 wi;    /* unit, from x towards the light */
  float dist;   /* distance to the sampled point, INF for the sun */
  float3 le;    /* radiance (area, sun disk) or the delta light's irradiance/intensity term */
  float pdf;    /* solid angle pdf incl. selection; 0 = delta light */
  float3 p;     /* sampled point on an area light (for the shadow-ray target offset) */
  float3 nl;    /* light normal at p (area) */
  float scale;  /* coordinate magnitude of the light's triangle, for math_offset_ray */
  uint type;
  uint prim;    /* area light: its triangle, and the sampled barycentrics (b.x on v1, b.y on
                   v2), for an emission texture (surface.h pt_area_le) */
  float2 bary;
} light_sample_t;

/* The light whose cdf interval holds u, its selection probability, and u rescaled to
 * [0, 1] within that interval (*u_rest: uniform again for a uniform u, so one sample can also
 * place the light's own sample). */
static inline uint lights_pick_reuse(__global const float *cdf, uint n, float u, float *p_sel,
                                     float *u_rest) {
  uint lo = 0, hi = n - 1u;
  while (lo < hi) { /* first i with cdf[i] > u */
    uint mid = (lo + hi) >> 1;
    if (cdf[mid] > u) hi = mid; else lo = mid + 1u;
  }
  float prev = lo ? cdf[lo - 1u] : 0.0f;
  *p_sel = cdf[lo] - prev;
  *u_rest = fmin(fmax((u - prev) / *p_sel, 0.0f), 1.0f);
  return lo;
}

static inline uint lights_pick(__global const float *cdf, uint n, float u, float *p_sel) {
  float rest;
  return lights_pick_reuse(cdf, n, u, p_sel, &rest);
}

static inline float lights_select_pdf(__global const float *cdf, uint i) {
  return cdf[i] - (i ? cdf[i - 1u] : 0.0f);
}

static inline int lights_sample(__global const wl_light *lights, __global const float *cdf,
                                uint nlights, float3 x, float3 u, light_sample_t *s) {
  if (nlights == 0u) return 0;
  float psel;
  uint i = lights_pick(cdf, nlights, u.z, &psel);
  if (!(psel > 0.0f)) return 0;
  wl_light l = lights[i];
  s->type = l.type;
  switch (l.type) {
#if WL_FEAT_AREA_LIGHTS
    case WL_LIGHT_AREA: {
      float2 b = sampling_triangle(u.xy);
      float3 p = wl_xyz(l.p0) + b.x * wl_xyz(l.e1) + b.y * wl_xyz(l.e2);
      float3 d = p - x;
      float d2 = dot(d, d);
      if (!(d2 > 0.0f)) return 0;
      float dist = sqrt(d2);
      float3 wi = d / dist;
      float3 nl = wl_xyz(l.n_area);
      float cl = -dot(wi, nl); /* one-sided: the light faces along nl */
      if (cl <= 0.0f) return 0;
      s->wi = wi; s->dist = dist; s->p = p; s->nl = nl;
      s->scale = math_offset_scale(wl_xyz(l.p0), wl_xyz(l.p0) + wl_xyz(l.e1),
                                   wl_xyz(l.p0) + wl_xyz(l.e2));
      s->le = wl_xyz(l.radiance);
      s->pdf = psel * d2 / (cl * l.n_area.w);
      s->prim = l.prim;
      s->bary = b;
      return 1;
    }
#endif
#if WL_FEAT_SUN
    case WL_LIGHT_SUN: {
      float cmax = l.p0.w;
      float3 dir = wl_xyz(l.p0);
      s->dist = WL_INF; s->p = x; s->nl = -dir; s->scale = 0.0f;
      s->le = wl_xyz(l.radiance);
      if (cmax >= 1.0f) { s->wi = dir; s->pdf = 0.0f; s->le /= psel; return 1; }
      s->wi = normalize(math_to_world(sampling_cone(u.xy, cmax), dir));
      s->pdf = psel / l.n_area.w;
      return 1;
    }
#endif
#if WL_FEAT_POINT_LIGHTS
    case WL_LIGHT_POINT: {
      float3 d = wl_xyz(l.p0) - x;
      float d2 = dot(d, d);
      if (!(d2 > 0.0f)) return 0;
      float dist = sqrt(d2);
      s->wi = d / dist; s->dist = dist; s->p = wl_xyz(l.p0); s->nl = -s->wi; s->scale = 0.0f;
      s->le = wl_xyz(l.radiance) / (d2 * psel);
      s->pdf = 0.0f;
      return 1;
    }
#endif
#if WL_FEAT_ENV_LIGHT
    case WL_LIGHT_ENV: { /* the sky's radiance here; an image's in pt_sample_light */
      float pdf;
      float3 wi = env_sample(env_table(cdf, nlights), u.xy, &pdf);
      if (!(pdf > 0.0f)) return 0;
      s->wi = wi; s->dist = WL_INF; s->p = x; s->nl = -wi; s->scale = 0.0f;
      s->pdf = psel * pdf;
      s->prim = l.prim;
#if WL_FEAT_SKY
      s->le = sky_radiance(sky_block(cdf, nlights), wi);
#else
      s->le = (float3)(0.0f);
#endif
      return 1;
    }
#endif
    default: (void)x; (void)u; return 0;
  }
}

#if WL_FEAT_AREA_LIGHTS
static inline float lights_pdf_area(__global const wl_light *lights, __global const float *cdf,
                                    uint i, float dist, float cos_l) {
  if (!(cos_l > 0.0f)) return 0.0f;
  return lights_select_pdf(cdf, i) * dist * dist / (cos_l * lights[i].n_area.w);
}
#endif
#endif
