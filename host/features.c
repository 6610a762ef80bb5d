/* features.c: see features.h. */
#include "features.h"
#include <stdio.h>
#include "scene.h"
#include "wl_error.h"

int wl_material_is_specular(const wl_material *m) {
  switch (m->type) {
    case WL_MAT_DIELECTRIC:
    case WL_MAT_COOK_TORRANCE: return 1;
    case WL_MAT_SEED: return m->ks > 0.0f || m->kts > 0.0f;
    default: return 0;
  }
}

/* Whether media index m of s scatters in some channel. */
static int medium_scatters(const wl_scene *s, wl_u32 m) {
  if (m == 0 || m >= s->num_media) return 0;
  const wl_medium *d = &s->media[m];
  return d->sigma_s.s[0] > 0 || d->sigma_s.s[1] > 0 || d->sigma_s.s[2] > 0;
}

int wl_medium_active(const wl_scene *s, wl_u32 m) {
  if (m == 0 || m >= s->num_media) return 0;
  const wl_medium *d = &s->media[m];
  for (int a = 0; a < 3; ++a)
    if (d->sigma_a.s[a] > 0 || d->sigma_s.s[a] > 0) return 1;
  return 0;
}

/* pm without a caustic map in a scene whose materials may have a specular part: the global
 * map's L S+ D photons (WL_PHF_CAUSTIC) then carry the caustics at the first diffuse vertex
 * (kernels/pm_shade.cl). Where no material has one, the global map holds no such photon and
 * the estimate adds nothing. */
int wl_features_global_caustics(const wl_features *f) {
  /* with the light mesh and no caustic map the global map's L S+ D photons are not read at
   * the first diffuse vertex: they would count the light mesh's L T D light twice (the
   * global map keeps them for the gathers' second vertex, whose light the light mesh does
   * not give) */
  return f->integrator == WL_INTEGRATOR_PM && !f->caustic_map && !f->light_mesh &&
         (f->dielectric || f->cook_torrance || f->seed);
}

void wl_features_from_scene(const wl_scene *s, wl_features *f) {
  wl_features z = {0};
  *f = z;
  int specular = 0;
  /* only materials that some triangle uses */
  for (size_t i = 0; i < s->num_tris; ++i) {
    wl_u32 m = s->tris[i].mat;
    if (m >= s->num_materials) continue;
    specular |= wl_material_is_specular(&s->materials[m]);
    if (s->materials[m].albedo_tex != WL_NO_TEXTURE ||
        (s->materials[m].type == WL_MAT_EMITTER && s->materials[m].emission_tex != WL_NO_TEXTURE))
      f->textures = 1;
    switch (s->materials[m].type) {
      case WL_MAT_LAMBERT: f->lambert = 1; break;
      case WL_MAT_DIELECTRIC:
        f->dielectric = 1;
        if (s->materials[m].flags & WL_MATF_FOAM) f->foam = f->lambert = 1;
        break;
      case WL_MAT_COOK_TORRANCE:
        f->cook_torrance = 1;
        if (s->materials[m].flags & WL_MATF_FOAM) f->foam = f->lambert = 1;
        break;
      case WL_MAT_SEED: f->seed = 1; break;
      case WL_MAT_EMITTER: f->emitter = 1; break;
      default: break;
    }
  }
  for (size_t i = 0; i < s->num_lights; ++i) {
    switch (s->lights[i].type) {
      case WL_LIGHT_AREA: f->area_lights = 1; break;
      case WL_LIGHT_SUN: f->sun = 1; break;
      case WL_LIGHT_POINT: f->point_lights = 1; break;
      case WL_LIGHT_ENV: f->env_light = 1; break;
      default: break;
    }
  }
  f->background = s->background[0] > 0.0f || s->background[1] > 0.0f || s->background[2] > 0.0f;
  if (s->env_map) f->envmap = f->textures = f->background = 1;
  f->sky = s->sky.on;
  f->integrator = s->integrator_type;
  f->photons = s->integrator_type != WL_INTEGRATOR_PT;
  f->caustic_map = s->integrator_type == WL_INTEGRATOR_PM && s->pm.caustic_photons > 0 && specular;
  f->knn_k = s->integrator_type == WL_INTEGRATOR_PM ? s->pm.k : 0;
  f->pm_precompute = s->integrator_type == WL_INTEGRATOR_PM && s->pm.precompute;
  /* media: only those something refers to, and only if they do something */
  for (size_t i = 0; i < s->num_tris && s->num_media > 1; ++i) {
    const wl_material *m = &s->materials[s->tris[i].mat < s->num_materials ? s->tris[i].mat : 0];
    if (m->medium_in != WL_MEDIUM_KEEP) {
      f->media |= wl_medium_active(s, m->medium_in) || wl_medium_active(s, m->medium_out);
    }
  }
  f->media |= wl_medium_active(s, s->camera_medium);
  for (size_t i = 0; i < s->num_lights; ++i) f->media |= wl_medium_active(s, s->lights[i].medium);
  /* photon beams: sppm where a medium that something refers to scatters */
  int scatters = medium_scatters(s, s->camera_medium);
  for (size_t i = 0; i < s->num_lights; ++i) scatters |= medium_scatters(s, s->lights[i].medium);
  for (size_t i = 0; i < s->num_tris && s->num_media > 1; ++i) {
    const wl_material *m = &s->materials[s->tris[i].mat < s->num_materials ? s->tris[i].mat : 0];
    if (m->medium_in != WL_MEDIUM_KEEP)
      scatters |= medium_scatters(s, m->medium_in) || medium_scatters(s, m->medium_out);
  }
  f->beams = s->integrator_type == WL_INTEGRATOR_SPPM && f->media && scatters;
  f->volume_beam = s->pm.volume_beam;
  f->volume_biweight = s->pm.volume_biweight;
  f->thesis_shadows = s->thesis_shadows && s->integrator_type == WL_INTEGRATOR_PT;
  f->sheets = !f->thesis_shadows && s->num_tris > 0 && s->num_lights > 0; /* shadow rays */
  f->light_mesh = s->integrator_type == WL_INTEGRATOR_PM && s->pm.light_mesh && f->sun &&
                  f->dielectric;
}

int wl_features_rays_per_item(const wl_features *f) {
  return f->rays_per_item >= 1 && f->rays_per_item <= 8 ? f->rays_per_item : 4;
}

cl_int wl_features_options(const wl_features *f, char *buf, size_t n) {
  int k = snprintf(buf, n,
                   "-DWL_FEAT_LAMBERT=%d -DWL_FEAT_DIELECTRIC=%d -DWL_FEAT_COOK_TORRANCE=%d "
                   "-DWL_FEAT_SEED=%d -DWL_FEAT_EMITTER=%d -DWL_FEAT_AREA_LIGHTS=%d "
                   "-DWL_FEAT_SUN=%d -DWL_FEAT_POINT_LIGHTS=%d -DWL_FEAT_BACKGROUND=%d "
                   "-DWL_DEBUG=%d -DPT_RAYS_PER_ITEM=%d -DWL_FEAT_TEXTURES=%d "
                   "-DWL_FEAT_ENVMAP=%d -DWL_FEAT_MEDIA=%d -DWL_THESIS_SHADOWS=%d "
                   "-DWL_FEAT_SHEETS=%d",
                   f->lambert, f->dielectric, f->cook_torrance, f->seed, f->emitter,
                   f->area_lights, f->sun, f->point_lights, f->background, f->debug,
                   wl_features_rays_per_item(f), f->textures, f->envmap, f->media,
                   f->thesis_shadows, f->sheets);
  /* the sky's flags are spelled only when on: other scenes keep their options (and cache) */
  if (k >= 0 && (size_t)k < n && (f->sky || f->env_light || f->foam)) {
    int k2 = snprintf(buf + k, n - (size_t)k, "%s%s%s", f->sky ? " -DWL_FEAT_SKY=1" : "",
                      f->env_light ? " -DWL_FEAT_ENV_LIGHT=1" : "",
                      f->foam ? " -DWL_FEAT_FOAM=1" : "");
    k = k2 < 0 ? k2 : k + k2;
  }
  if (k >= 0 && (size_t)k < n && f->photons) {
    int k2 = snprintf(buf + k, n - (size_t)k,
                      " -DWL_INTEGRATOR=%d -DWL_FEAT_PHOTONS=1 -DWL_FEAT_CAUSTIC_MAP=%d"
                      " -DKD_MAX_K=%d -DWL_PM_PRECOMPUTE=%d -DWL_VOL_BEAM=%d"
                      " -DWL_VOL_BIWEIGHT=%d -DWL_PM_GLOBAL_CAUSTICS=%d -DWL_PM_BIAS_EST=%d"
                      " -DWL_FEAT_BEAMS=%d",
                      f->integrator, f->caustic_map, f->knn_k > 0 ? f->knn_k : 1,
                      f->pm_precompute, f->volume_beam, f->volume_biweight,
                      wl_features_global_caustics(f), f->pm_precompute && f->pm_bias_est,
                      f->beams);
    k = k2 < 0 ? k2 : k + k2;
  }
  if (k >= 0 && (size_t)k < n && f->light_mesh) { /* spelt only when on: other scenes' options
                                                     (and PoCL's cache) stay as they were */
    int k3 = snprintf(buf + k, n - (size_t)k, " -DWL_FEAT_LIGHT_MESH=1");
    k = k3 < 0 ? k3 : k + k3;
  }
  return (k < 0 || (size_t)k >= n) ? WL_ERR_OPTIONS_TOO_LONG : CL_SUCCESS;
}
