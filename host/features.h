/* features.h: which kernel code a scene needs, and the -D options that say so.
 * The only place where WL_FEAT_* flags are spelled (kernels/shared/wl_config.h defaults
 * each to 0). A scene without a material, light type or stage compiles none of its code. */
#ifndef WL_FEATURES_H
#define WL_FEATURES_H
#include <stddef.h>
#include "scene.h"

typedef struct {
  int lambert, dielectric, cook_torrance, seed, emitter;
  int area_lights, sun, point_lights, background;
  int debug;
  int rays_per_item;   /* rays each pt_intersect/pt_shadow work-item traces, 1..8 (0: 4) */
  int integrator;      /* WL_INTEGRATOR_* */
  int photons;         /* pm or sppm: photon tracing, kd-tree and estimate code */
  int caustic_map;     /* pm with caustic photons and specular objects to aim them at */
  int knn_k;           /* KD_MAX_K: the k of the estimates (pm), 0 when no photons */
  int pm_precompute;   /* pm: estimates read irradiance precomputed at the photons */
  int pm_bias_est;     /* pm with precompute, its estimate wanted (set by render_setup.c, not
                          from the scene): the error estimate's photon sums (estimate.h) */
  int textures;        /* some used material, or the background, has a texture */
  int envmap;          /* the background is an environment image */
  int media;           /* some camera, light or interface is in a medium with sigma_t > 0 */
  int volume_beam;     /* pm with media: beam estimate (else ray marching) */
  int volume_biweight; /* pm with media, beam: Silverman's biweight kernel (else box) */
  int thesis_shadows;  /* pt: shadow rays through smooth dielectrics (pt_shadow_thesis) */
  int sheets;          /* sheets (host/sheets.h) block shadow rays: the test before the
                          traversal (not with thesis_shadows, where dielectrics let them by) */
  int sky;             /* the background is the Preetham sky (kernels/shared/sky.h) */
  int env_light;       /* pt: the environment is sampled by next-event estimation (env.h) */
  int foam;            /* a foaming sea: its dielectric becomes Lambert where foam covers it */
  int light_mesh;      /* pm, integrator.caustics "light_mesh", a sun and a smooth
                          dielectric: the light mesh's caustics (host/lightmesh.h) */
  int beams;           /* sppm with a scattering medium in use: photon beams (issue 24) */
} wl_features;

/* The value the kernels are built with for f->rays_per_item. */
int wl_features_rays_per_item(const wl_features *f);

/* Whether material m has a non-diffuse part (a caustic map target; pm.h's specular part). */
int wl_material_is_specular(const wl_material *m);

/* Whether media index m of s absorbs or scatters (0, the vacuum, never). */
int wl_medium_active(const wl_scene *s, wl_u32 m);

/* Fills f from the scene's materials, lights, background and integrator. */
void wl_features_from_scene(const wl_scene *s, wl_features *f);
/* pm without a caustic map where a material may be specular: the global map carries the
 * caustic paths (-DWL_PM_GLOBAL_CAUSTICS). */
int wl_features_global_caustics(const wl_features *f);
/* Writes "-DWL_FEAT_LAMBERT=1 ..." into buf. Returns CL_SUCCESS or WL_ERR_OPTIONS_TOO_LONG. */
cl_int wl_features_options(const wl_features *f, char *buf, size_t n);
#endif
