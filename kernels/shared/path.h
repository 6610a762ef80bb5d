/* path.h: what every camera-path vertex does besides its material: the radiance of an
 * escaped ray (pt_background, pt_escape), the next-event shadow ray (pt_shadow_from,
 * pt_make_shadow) and the continuation or end of the path (pt_continue_from, pt_continue,
 * pt_end). Shared by the pt shading (shade.cl) and the photon-map shading (pm_shade.cl).
 * Contract of the continuations: each writes path pi back and returns 1 when it goes on, or
 * writes only its radiance and returns 0 when it ends; nothing else touches the path. */
#ifndef WL_PATH_H
#define WL_PATH_H
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/lights.h"
#include "shared/surface.h"
#include "shared/sheets.h"
#if WL_FEAT_SKY
#include "shared/sky.h"
#endif

/* The background's radiance in direction dir: the constant, or the environment image's
 * lat-long value times it (u = 0.5 + atan2(z, x) / 2pi + rotation, v = 1 - acos(y) / pi: the
 * image's top row is the zenith). Not a light for next-event estimation: only rays that
 * escape see it. */
static inline float3 pt_background(__constant wl_frame_params *fp, float3 dir PT_TEX_PARAMS) {
#if WL_FEAT_ENVMAP
  float2 uv = (float2)(0.5f + atan2(dir.z, dir.x) * (0.5f * WL_INV_PI),
                       1.0f - acos(clamp(dir.y, -1.0f, 1.0f)) * WL_INV_PI);
  float4 e = tex_eval(texs[fp->env_tex], tex_images, texels, uv, 0.0f);
  return wl_xyz(fp->background) * fmax(e.xyz, 0.0f);
#elif WL_FEAT_BACKGROUND
  (void)dir;
  return wl_xyz(fp->background);
#else
  (void)fp; (void)dir;
  return (float3)(0.0f);
#endif
}

/* Radiance of an escaped ray: the background (or the sky) and any sun disk it points into. */
static inline float3 pt_escape(__constant wl_frame_params *fp, __global const wl_light *lights,
                               __global const float *cdf, float3 dir, uint flags,
                               float last_pdf PT_TEX_PARAMS) {
#if WL_FEAT_SKY
  float3 L = sky_radiance(sky_block(cdf, fp->num_lights), dir);
#else
  float3 L = pt_background(fp, dir PT_TEX_ARGS);
#endif
#if WL_FEAT_ENV_LIGHT
  if (!(flags & WL_PATHF_SPECULAR)) { /* next-event estimation samples it too: MIS */
    __global const float *tab = env_table(cdf, fp->num_lights);
    float p_env = lights_select_pdf(cdf, env_light_index(tab)) * env_pdf(tab, dir);
    L *= math_power_heuristic(last_pdf, p_env);
  }
#endif
#if WL_FEAT_SUN
  for (uint i = fp->num_area_lights; i < fp->num_lights; ++i) {
    if (lights[i].type != WL_LIGHT_SUN || lights[i].p0.w >= 1.0f) continue;
    if (dot(dir, wl_xyz(lights[i].p0)) < lights[i].p0.w) continue;
    float w = 1.0f;
    if (!(flags & WL_PATHF_SPECULAR))
      w = math_power_heuristic(last_pdf, lights_select_pdf(cdf, i) / lights[i].n_area.w);
    L += w * wl_xyz(lights[i].radiance);
  }
#else
  (void)lights; (void)cdf; (void)dir; (void)flags; (void)last_pdf;
#endif
  return L;
}

/* The next-event shadow ray from x (offset off the surface towards the light) to the light
 * sample ls, carrying contribution c for path pi. */
static inline void pt_shadow_from(float3 o, const light_sample_t *ls, float3 c, uint pi,
                                  wl_shadow *sh) {
  float3 d = ls->wi;
  float tmax = WL_INF;
  if (isfinite(ls->dist)) {
    float3 dd = math_offset_ray(ls->p, ls->nl, ls->scale) - o;
    tmax = length(dd);
    d = dd / tmax;
  }
  sh->org = (float4)(o, 0.0f);
  sh->dir = (float4)(d, tmax);
  sh->contrib = (float4)(c, as_float(pi));
}

static inline void pt_make_shadow(float3 x, float3 ng, float oscale, const light_sample_t *ls,
                                  float3 c, uint pi, wl_shadow *sh) {
  pt_shadow_from(math_offset_ray(x, dot(ls->wi, ng) > 0.0f ? ng : -ng, oscale), ls, c, pi, sh);
}

/* Continues path P from x along direction wi: throughput beta, Russian roulette from
 * rr_depth on, then the new ray. eta2 is this bounce's factor (eta_t / eta_o)^2 of a
 * refraction (1 otherwise, bsdf_sample_t.eta2); P.radiance.w carries the path's product of
 * them, so that the survival min(max(beta) eta^2, 0.95) (uniform rr_u; Mitsuba 3's rule) sees
 * the throughput without the 1/eta^2 that radiance loses entering the water, and a path under
 * water is not cut more often than the same path in air. Returns 1 with the state written
 * back, 0 when the path ends (its radiance L written back). */
static inline int pt_continue_from(__constant wl_frame_params *fp, __global wl_path *paths,
                                   uint pi, wl_path P, float3 o, float3 wi, float pdf,
                                   float3 beta, float3 L, float rr_u, uint flags, float eta2) {
  eta2 *= P.radiance.w;
  if (P.depth + 1u >= fp->rr_depth) {
    float q = fmin(wl_max3(beta) * eta2, 0.95f);
    if (!(rr_u < q)) {
      paths[pi].radiance = (float4)(L, 0.0f);
      return 0;
    }
    beta /= q;
  }
  if (!wl_finite3(beta) || !(wl_max3(beta) > 0.0f)) {
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
  /* the ray cone goes on through delta bounces from its width here with the same spread (a
   * flat surface's reflection or refraction; curvature is ignored). After any other bounce
   * the path is a Monte Carlo sample of a wide lobe, which averages the texture by itself,
   * and the lookups are points again, as next-event estimation's are. */
  int cone = (flags & WL_PATHF_SPECULAR) != 0u;
  P.org = (float4)(o, cone ? pt_cone_width(&P) : 0.0f);
  P.dir = (float4)(wi, cone ? P.dir.w : 0.0f);
  P.beta = (float4)(beta, pdf);
  P.radiance = (float4)(L, eta2);
  P.depth += 1u;
  P.flags = flags;
  paths[pi] = P;
  return 1;
}

static inline int pt_continue(__constant wl_frame_params *fp, __global wl_path *paths, uint pi,
                              wl_path P, float3 x, float3 ng, float oscale,
                              const bsdf_sample_t *bs, float3 beta, float3 L, float rr_u,
                              uint flags) {
  float3 o = math_offset_ray(x, dot(bs->wi, ng) > 0.0f ? ng : -ng, oscale);
  return pt_continue_from(fp, paths, pi, P, o, bs->wi, bs->pdf, beta * bs->weight, L, rr_u,
                          flags, bs->eta2);
}

/* Ends path pi with radiance L. */
static inline int pt_end(__global wl_path *paths, uint pi, float3 L) {
  paths[pi].radiance = (float4)(L, 0.0f);
  return 0;
}

#endif
