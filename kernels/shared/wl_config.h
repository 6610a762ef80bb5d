/* wl_config.h: feature switches and limits for the kernels.
 * host/features.c is the only place that spells the -D flags; every feature defaults to 0
 * here so a kernel compiled without flags contains only what it needs. Kernels test them
 * with #if WL_FEAT_X. */
#ifndef WL_CONFIG_H
#define WL_CONFIG_H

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
/* integrator (host/features.c): 0 pt, 1 pm, 2 sppm; photons on for pm and sppm; the
 * caustic map only for pm scenes with specular objects and caustic photons. */
#ifndef WL_INTEGRATOR
#define WL_INTEGRATOR 0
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
#ifndef WL_FEAT_ENVMAP
#define WL_FEAT_ENVMAP 0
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

#define WL_FEAT_ANY_LIGHT (WL_FEAT_AREA_LIGHTS || WL_FEAT_SUN || WL_FEAT_POINT_LIGHTS)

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
