/* wl_config.h: feature switches and limits for the kernels.
 * host/features.c is the only place that spells the -D flags; every feature defaults to 0
 * here so a kernel compiled without flags contains only what it needs. Kernels test them
 * with #if WL_FEAT_X. */
#ifndef WL_CONFIG_H
#define WL_CONFIG_H
#include "shared/wl_types.h" /* WL_INTEGRATOR_* */

#ifndef WL_FEAT_LAMBERT
#define WL_FEAT_LAMBERT 0
#endif
#ifndef WL_FEAT_DIELECTRIC
#define WL_FEAT_DIELECTRIC 0
#endif
#ifndef WL_FEAT_COOK_TORRANCE
#define WL_FEAT_COOK_TORRANCE 0
#endif
#ifndef WL_FEAT_SEED
#define WL_FEAT_SEED 0
#endif
#ifndef WL_FEAT_EMITTER
#define WL_FEAT_EMITTER 0
#endif
#ifndef WL_FEAT_AREA_LIGHTS
#define WL_FEAT_AREA_LIGHTS 0
#endif
#ifndef WL_FEAT_SUN
#define WL_FEAT_SUN 0
#endif
#ifndef WL_FEAT_POINT_LIGHTS
#define WL_FEAT_POINT_LIGHTS 0
#endif
#ifndef WL_FEAT_BACKGROUND
#define WL_FEAT_BACKGROUND 0
#endif
/* integrator (host/features.c): one of WL_INTEGRATOR_PT/PM/SPPM (shared/wl_types.h);
 * photons on for pm and sppm; the caustic map only for pm scenes with specular objects and
 * caustic photons. Kernels test the capabilities below, not the integrator's number. */
#ifndef WL_INTEGRATOR
#define WL_INTEGRATOR WL_INTEGRATOR_PT
#endif
#ifndef WL_FEAT_PHOTONS
#define WL_FEAT_PHOTONS 0
#endif
#ifndef WL_PM_PRECOMPUTE
#define WL_PM_PRECOMPUTE 0
#endif
#ifndef WL_FEAT_CAUSTIC_MAP
#define WL_FEAT_CAUSTIC_MAP 0
#endif
#ifndef WL_FEAT_LIGHT_MESH
#define WL_FEAT_LIGHT_MESH 0 /* pm: integrator.caustics "light_mesh" (shared/lightmesh.h) */
#endif
#ifndef WL_FEAT_ENVMAP
#define WL_FEAT_ENVMAP 0
#endif
/* a foaming sea (WL_MATF_FOAM): surface.h turns it Lambert where the foam covers it */
#ifndef WL_FEAT_FOAM
#define WL_FEAT_FOAM 0
#endif
/* the background is the Preetham sky (shared/sky.h; its block follows the light cdf) */
#ifndef WL_FEAT_SKY
#define WL_FEAT_SKY 0
#endif
/* participating media (kernels/shared/media.h): some camera, light or interface is in a
 * medium that absorbs or scatters; WL_VOL_BEAM: pm's volume estimate is the beam radiance
 * estimate (1) or ray marching with point queries (0) */
#ifndef WL_FEAT_MEDIA
#define WL_FEAT_MEDIA 0
#endif
#ifndef WL_VOL_BEAM
#define WL_VOL_BEAM 1
#endif
#ifndef WL_VOL_BIWEIGHT /* the beam's kernel across the ray: Silverman's biweight (1) or box */
#define WL_VOL_BIWEIGHT 1
#endif
/* an ocean sheet blocks shadow rays (host/sheets.h): path.h's test before the traversal */
#ifndef WL_FEAT_SHEETS
#define WL_FEAT_SHEETS 0
#endif
/* photon beams (issue 24): sppm in a scene with a scattering medium; its camera segments read
 * the pass's beams (shared/beams.h, kernels/beams.cl) */
#ifndef WL_FEAT_BEAMS
#define WL_FEAT_BEAMS 0
#endif
/* pt with integrator.thesis_shadows: shadow rays pass smooth dielectrics (pt_shadow_thesis) */
#ifndef WL_THESIS_SHADOWS
#define WL_THESIS_SHADOWS 0
#endif
#ifndef WL_FEAT_TEXTURES
#define WL_FEAT_TEXTURES 0
#endif
#ifndef WL_DEBUG
#define WL_DEBUG 0
#endif

/* pt: the environment (sky or image) is a light of next-event estimation (shared/env.h) */
#ifndef WL_FEAT_ENV_LIGHT
#define WL_FEAT_ENV_LIGHT 0
#endif

#define WL_FEAT_ANY_LIGHT \
  (WL_FEAT_AREA_LIGHTS || WL_FEAT_SUN || WL_FEAT_POINT_LIGHTS || WL_FEAT_ENV_LIGHT)

/* ---- what the integrator does, decided once here (SmallVCM style) ----
 * WL_HAS_MAP_ESTIMATES   pm: a camera path's first diffuse vertex reads radiance estimates
 *                        from the photon maps (caustic, global; pm_shade.cl)
 * WL_HAS_VISIBLE_POINTS  sppm: it records a visible point instead, which sppm_gather updates
 *                        from each pass's photon map (sppm.cl)
 * WL_HAS_PT_MEDIA        pt in media: free-flight sampling, scattering vertices (shade.cl)
 * WL_HAS_PM_MEDIA        photon mapping in media: volume photons and their estimate, single
 *                        scattering by next-event estimation (pm_shade.cl, photon_trace.cl)
 * pm and sppm are both WL_FEAT_PHOTONS (photon tracing, kd-tree and estimate code). */
#define WL_HAS_MAP_ESTIMATES (WL_INTEGRATOR == WL_INTEGRATOR_PM)
#define WL_HAS_VISIBLE_POINTS (WL_INTEGRATOR == WL_INTEGRATOR_SPPM)
#define WL_HAS_PT_MEDIA (WL_FEAT_MEDIA && !WL_FEAT_PHOTONS)
#define WL_HAS_PM_MEDIA (WL_FEAT_MEDIA && WL_FEAT_PHOTONS)

/* Phong exponents at or above this are treated as a perfect (delta) lobe. */
#define WL_PHONG_DELTA 1.0e5f
/* A cache prefetch hint: clang's builtin (OpenCL's own prefetch() compiles to nothing in
 * PoCL, as objdump of its cached kernels shows); nothing on other compilers. Used where
 * a work-item can name the data of a later one (surface.h) or of its next tree nodes
 * (kdtree.h). */
#if defined(__clang__)
#define WL_PREFETCH(p) __builtin_prefetch(p)
#else
#define WL_PREFETCH(p) ((void)(p))
#endif

#endif
