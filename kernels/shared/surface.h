/* surface.h: the hit point of a path (camera or photon) and its material there.
 * pt_surface rebuilds position, geometric and shading normals, texture coordinates and the
 * ray-offset scale from the hit record (prim, u, v); pt_material_at copies the material and
 * replaces its albedo by its texture's value at the hit (only compiled with
 * WL_FEAT_TEXTURES). Shared by the camera paths (shade.cl, pm_shade.cl) and the photons (photon_trace.cl). */
#ifndef WL_SURFACE_H
#define WL_SURFACE_H
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#if WL_FEAT_TEXTURES
#include "shared/texture.h"
#endif

/* Texture buffers as kernel parameters and arguments (empty without textures). */
#if WL_FEAT_TEXTURES
#define PT_TEX_PARAMS                                                                        \
  , __global const float2 *uvs, __global const wl_texture *texs,                             \
      __global const wl_tex_image *tex_images, __global const float4 *texels
#define PT_TEX_ARGS , uvs, texs, tex_images, texels
#else
#define PT_TEX_PARAMS
#define PT_TEX_ARGS
#endif

/* The media (wl_medium, index 0 the vacuum) as a kernel parameter and argument. */
#if WL_FEAT_MEDIA
#include "shared/media.h"
#define PT_MED_PARAMS , __global const wl_medium *media
#define PT_MED_ARGS , media
#else
#define PT_MED_PARAMS
#define PT_MED_ARGS
#endif

/* Software prefetch for the kernels that shade a queue of hits (pt_shade, ph_interact).
 * PoCL runs the work-items of a work-group one after another on one core, so the work of
 * item i cannot hide its own cache misses on the path record, its triangle and the triangle's
 * vertices (each in random order: they are most of those kernels' stalls). Item i therefore
 * asks for them ahead, in three stages: the path record of item i + 16; the triangle of item
 * i + 8 (its path arrived meanwhile); the vertex positions and normals of item i + 4. A hint
 * only (WL_PREFETCH, wl_config.h): the results do not depend on it. */
#define PT_PF_PATH 16u
#define PT_PF_TRI 8u
#define PT_PF_VERT 4u

static inline void pt_prefetch_hits(__global const wl_path *paths, __global const uint *q_idx,
                                    uint i, uint n, __global const wl_tri *tris,
                                    __global const float4 *pos, __global const float4 *nrm) {
  if (i + PT_PF_PATH < n) {
    __global const uchar *p = (__global const uchar *)&paths[q_idx[i + PT_PF_PATH]];
    WL_PREFETCH(p);
    WL_PREFETCH(p + sizeof(wl_path) - 1u); /* a record spans two cache lines */
  }
  if (i + PT_PF_TRI < n) {
    uint prim = paths[q_idx[i + PT_PF_TRI]].prim;
    if (prim != PT_MISS) WL_PREFETCH(&tris[prim]);
  }
  if (i + PT_PF_VERT < n) {
    uint prim = paths[q_idx[i + PT_PF_VERT]].prim;
    if (prim != PT_MISS) {
      wl_tri t = tris[prim];
      WL_PREFETCH(&pos[t.v0]);
      WL_PREFETCH(&pos[t.v1]);
      WL_PREFETCH(&pos[t.v2]);
      WL_PREFETCH(&nrm[t.v0]);
      WL_PREFETCH(&nrm[t.v1]);
      WL_PREFETCH(&nrm[t.v2]);
    }
  }
}

/* fw: the texture lookup's footprint (side, UV units; 0 = a point lookup): the camera ray's
 * cone at the hit (pt_cone_footprint), set by the camera paths' shading; photons use 0.
 * uv_per_m: UV units per metre on the triangle, sqrt(UV area / world area). */
typedef struct {
  float3 x, ng, n;
  float2 uv;
  float oscale, fw, uv_per_m;
  uint mat;
#if WL_FEAT_FOAM
  float foam; /* the vertices' foam coverage (normals' w) interpolated */
#endif
} pt_surface_t;

static inline pt_surface_t pt_surface(__global const wl_tri *tris, __global const float4 *pos,
                                      __global const float4 *nrm, const wl_path *P
                                      PT_TEX_PARAMS) {
  pt_surface_t sf;
  wl_tri tri = tris[P->prim];
  float3 v0 = wl_xyz(pos[tri.v0]), v1 = wl_xyz(pos[tri.v1]), v2 = wl_xyz(pos[tri.v2]);
  float w = 1.0f - P->u - P->v;
  sf.x = v0 + P->u * (v1 - v0) + P->v * (v2 - v0);
  sf.ng = normalize(cross(v1 - v0, v2 - v0));
  float3 ns = w * wl_xyz(nrm[tri.v0]) + P->u * wl_xyz(nrm[tri.v1]) + P->v * wl_xyz(nrm[tri.v2]);
  float nl = length(ns);
  sf.n = nl > 0.0f ? ns / nl : sf.ng;
  sf.oscale = math_offset_scale(v0, v1, v2);
  sf.mat = tri.mat;
#if WL_FEAT_FOAM
  sf.foam = w * nrm[tri.v0].w + P->u * nrm[tri.v1].w + P->v * nrm[tri.v2].w;
#endif
#if WL_FEAT_TEXTURES
  sf.uv = w * uvs[tri.v0] + P->u * uvs[tri.v1] + P->v * uvs[tri.v2];
  {
    float2 a = uvs[tri.v1] - uvs[tri.v0], b = uvs[tri.v2] - uvs[tri.v0];
    float area_uv = fabs(a.x * b.y - a.y * b.x), area_w = length(cross(v1 - v0, v2 - v0));
    sf.uv_per_m = area_w > 0.0f ? sqrt(area_uv / area_w) : 0.0f;
  }
  (void)texs; (void)tex_images; (void)texels;
#else
  sf.uv = (float2)(0.0f);
  sf.uv_per_m = 0.0f;
#endif
  sf.fw = 0.0f;
  return sf;
}

static inline wl_material pt_material_at(__global const wl_material *materials,
                                         const pt_surface_t *sf PT_TEX_PARAMS) {
  wl_material m = materials[sf->mat];
#if WL_FEAT_FOAM
  if ((m.flags & WL_MATF_FOAM) && sf->foam >= 0.5f) m.type = WL_MAT_LAMBERT; /* whitecap */
#endif
#if WL_FEAT_TEXTURES
  (void)uvs;
  if (m.albedo_tex != WL_NO_TEXTURE) {
    float4 a = tex_eval(texs[m.albedo_tex], tex_images, texels, sf->uv, sf->fw);
    m.albedo = (float4)(clamp(a.xyz, 0.0f, 1.0f), 0.0f);
  }
#if WL_FEAT_EMITTER
  if (m.type == WL_MAT_EMITTER && m.emission_tex != WL_NO_TEXTURE) {
    float4 e = tex_eval(texs[m.emission_tex], tex_images, texels, sf->uv, sf->fw);
    m.emission = (float4)(fmax(e.xyz, 0.0f) * wl_xyz(m.spec), 0.0f);
  }
#endif
#endif
  return m;
}

#include "shared/lights.h"

/* lights_sample, with an area light's radiance read from its emission texture, if any. */
static inline int pt_sample_light(__global const wl_light *lights, __global const float *cdf,
                                  uint nlights, float3 x, float3 u, light_sample_t *ls,
                                  __global const wl_tri *tris,
                                  __global const wl_material *materials PT_TEX_PARAMS);

/* Ray cones (Akenine-Moller et al. 2019, "Texture level of detail strategies for real-time
 * ray tracing"): a camera path carries the width of its pixel's cone at its origin in org.w
 * and the cone's spread angle in dir.w (pt_generate: 2 tan(fov/2) / height, a pixel's angle).
 * At a hit at distance t the cone is org.w + t dir.w wide, and the square footprint is that
 * width (uv_per_m turns metres into UV units). On a surface seen at an angle theta the true
 * footprint is an ellipse stretched by 1 / cos theta along the view: a square of the long
 * side would blur across the view too, so the short side is taken, which antialiases less
 * than it could at grazing angles but never blurs beyond the pixel. The cone follows the camera ray through delta
 * bounces only (shared/path.h pt_continue_from). */
static inline float pt_cone_width(const wl_path *P) {
  float w = P->org.w + P->t * P->dir.w;
  return isfinite(w) && w > 0.0f ? w : 0.0f;
}
static inline float pt_cone_footprint(const wl_path *P, const pt_surface_t *sf) {
  return pt_cone_width(P) * sf->uv_per_m;
}

/* The radiance of area light triangle prim at barycentrics b (weights 1 - b.x - b.y, b.x, b.y
 * on v0, v1, v2, as lights.h samples it): its material's emission, or the emission texture
 * there times the radiance scale. le: the light's constant radiance (untextured). */
static inline float3 pt_area_le(__global const wl_tri *tris, __global const wl_material *materials,
                                uint prim, float2 b, float3 le PT_TEX_PARAMS) {
#if WL_FEAT_TEXTURES && WL_FEAT_EMITTER
  wl_tri t = tris[prim];
  wl_material m = materials[t.mat];
  if (m.emission_tex != WL_NO_TEXTURE) {
    float2 uv = (1.0f - b.x - b.y) * uvs[t.v0] + b.x * uvs[t.v1] + b.y * uvs[t.v2];
    float4 e = tex_eval(texs[m.emission_tex], tex_images, texels, uv, 0.0f);
    return fmax(e.xyz, 0.0f) * wl_xyz(m.spec);
  }
#else
  (void)tris; (void)materials; (void)prim; (void)b;
#endif
  return le;
}

static inline int pt_sample_light(__global const wl_light *lights, __global const float *cdf,
                                  uint nlights, float3 x, float3 u, light_sample_t *ls,
                                  __global const wl_tri *tris,
                                  __global const wl_material *materials PT_TEX_PARAMS) {
  if (!lights_sample(lights, cdf, nlights, x, u, ls)) return 0;
#if WL_FEAT_ENV_LIGHT && WL_FEAT_ENVMAP
  if (ls->type == WL_LIGHT_ENV) /* the image as pt_background reads it, times its scale */
    ls->le = wl_xyz(lights[env_light_index(env_table(cdf, nlights))].radiance) *
             env_image_le(texs[ls->prim], tex_images, texels, ls->wi);
#endif
#if WL_FEAT_TEXTURES && WL_FEAT_EMITTER && WL_FEAT_AREA_LIGHTS
  if (ls->type == WL_LIGHT_AREA)
    ls->le = pt_area_le(tris, materials, ls->prim, ls->bary, ls->le PT_TEX_ARGS);
#else
  (void)tris; (void)materials;
#endif
  return 1;
}

#if WL_FEAT_MEDIA
/* The medium a path is in after leaving a surface of material mat (shading normal n) along
 * wi, having arrived from wo in medium cur: reflection keeps cur, so does a surface that is
 * not an interface (WL_MEDIUM_KEEP); a crossing enters the medium of the side wi leaves to
 * (medium_in opposite n, medium_out on its side). */
static inline uint pt_medium_after(const wl_material *mat, float3 n, float3 wo, float3 wi,
                                   uint cur) {
  if (dot(wo, n) * dot(wi, n) > 0.0f || mat->medium_in == WL_MEDIUM_KEEP) return cur;
  return dot(wi, n) < 0.0f ? mat->medium_in : mat->medium_out;
}

/* Transmittance of a straight segment of length d in medium m (1 in the vacuum). */
static inline float3 pt_medium_tr(__global const wl_medium *media, uint m, float d) {
  return m == 0u ? (float3)(1.0f) : media_transmittance(media[m], d);
}
#endif
#endif
