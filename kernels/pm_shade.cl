/* pm_shade.cl: the shading of a camera path vertex for the photon-map integrators (pm and
 * sppm; pt_shade in shade.cl calls pm_shade_path when WL_FEAT_PHOTONS is on). Defines the
 * photon-map arguments PT_PM_PARAMS / PT_PM_ARGS that pt_shade takes (empty for pt), then,
 * with photons on: the scene-exit distance of the volume estimate and the single scattering
 * of direct light in media (pm_scene_exit, pm_medium_direct), and pm_shade_path. Part of
 * path_trace.cl, after shared/path.h. */

/* pm and sppm add their photon maps, the estimates' scalars and the visible points to the
 * shading kernels' arguments: gmap the global (pm) map, cmap the caustic map, ep the counts
 * and knobs (wl_estimate_params: the estimate's pm.h knobs, final_gather), vps the visible
 * points (sppm). */
/* pm with WL_PM_BIAS_EST (its error estimate wanted, precompute on) adds pm_err: 3 float4
 * a pixel, the kd_splat_err sums of the pixel's camera samples (pm_err_store). */
#if WL_FEAT_LIGHT_MESH /* the light mesh's lightmaps (PT_LM_PARAMS) end pm's arguments */
#include "shared/lightmesh.h"
#else
#define PT_LM_PARAMS
#define PT_LM_ARGS
#endif
#if WL_PM_BIAS_EST
#define PT_PM_ERR_PARAM , __global float4 *pm_err
#define PT_PM_ERR_ARG , pm_err
#else
#define PT_PM_ERR_PARAM
#define PT_PM_ERR_ARG
#endif
#if WL_HAS_PM_MEDIA && WL_HAS_MAP_ESTIMATES
/* pm with media adds the volume photon map (vmap; its count and the estimate's radius and
 * march steps are in ep) and the BVH for the single-scattering shadow rays traced in place
 * (pm_medium_direct). */
#define PT_PM_PARAMS                                                                         \
  , __global const wl_photon *gmap, __global const wl_photon *cmap,                          \
      __constant wl_estimate_params *ep, __global wl_vpoint *vps PT_PM_ERR_PARAM,            \
      __global const wl_photon *vmap, __global const wl_bvh4_node *nodes,                    \
      __global const wl_tri4 *packets PT_LM_PARAMS
#define PT_PM_ARGS , gmap, cmap, ep, vps PT_PM_ERR_ARG, vmap, nodes, packets PT_LM_ARGS
#elif WL_HAS_PM_MEDIA
/* sppm with media adds the BVH for pm_medium_direct's shadow rays and, with photon beams,
 * the pass's beams: their scalars (bp), the beams in their tree's leaf order and its nodes
 * (kernels/beams.cl pm_segment_beams). */
#if WL_FEAT_BEAMS
#define PT_BEAM_PARAMS                                                                       \
  , __constant wl_beam_params *bp, __global const wl_beam *beams,                            \
      __global const wl_bvh4_node *beam_nodes
#define PT_BEAM_ARGS , bp, beams, beam_nodes
#else
#define PT_BEAM_PARAMS
#define PT_BEAM_ARGS
#endif
#define PT_PM_PARAMS                                                                         \
  , __global const wl_photon *gmap, __global const wl_photon *cmap,                          \
      __constant wl_estimate_params *ep, __global wl_vpoint *vps PT_PM_ERR_PARAM,            \
      __global const wl_bvh4_node *nodes, __global const wl_tri4 *packets PT_BEAM_PARAMS
#define PT_PM_ARGS , gmap, cmap, ep, vps PT_PM_ERR_ARG, nodes, packets PT_BEAM_ARGS
#elif WL_FEAT_PHOTONS
#define PT_PM_PARAMS                                                                         \
  , __global const wl_photon *gmap, __global const wl_photon *cmap,                          \
      __constant wl_estimate_params *ep, __global wl_vpoint *vps PT_PM_ERR_PARAM PT_LM_PARAMS
#define PT_PM_ARGS , gmap, cmap, ep, vps PT_PM_ERR_ARG PT_LM_ARGS
#else
#define PT_PM_PARAMS
#define PT_PM_ARGS
#endif

#if WL_HAS_PM_MEDIA
/* Distance along o + t dir to where the ray leaves the scene's bounds (0 if it misses them):
 * no photon lies beyond, so the volume estimate stops there. */
static inline float pm_scene_exit(__constant wl_frame_params *fp, float3 o, float3 dir) {
  float3 inv = 1.0f / dir;
  float3 ta = (wl_xyz(fp->scene_min) - o) * inv, tb = (wl_xyz(fp->scene_max) - o) * inv;
  float3 tf = fmax(ta, tb), tn = fmin(ta, tb);
  float t_far = fmin(tf.x, fmin(tf.y, tf.z)), t_near = fmax(tn.x, fmax(tn.y, tn.z));
  return t_far >= fmax(t_near, 0.0f) ? t_far : 0.0f;
}
#endif

#if WL_HAS_PM_MEDIA && WL_FEAT_ANY_LIGHT
/* pm: single scattering of the lights' direct light along the segment [0, t1] of path P in
 * medium med (L V E, which the volume map leaves out: photon_trace.cl ph_store_volume): one
 * point at t from the truncated exponential of the mean sigma_t, one light sample from there
 * and its shadow ray traced here; the estimate Tr(t) sigma_s p(wo, wi) Le Tr(light) / (pdf_t
 * pdf_light) is unbiased. A shadow ray blocked by any surface (a dielectric too) carries
 * nothing: light refracted into the medium is the photons' (the correct default; pt has the
 * thesis's straight shadow rays as an option). An unbounded segment (a miss) ends where the
 * least attenuated channel's transmittance is 1e-4: the light beyond is below 1e-4 of it
 * (the medium may reach past the scene's geometry, as the lights may). */
static float3 pm_medium_direct(__constant wl_frame_params *fp, __global const wl_light *lights,
                               __global const float *light_cdf,
                               __global const wl_bvh4_node *nodes,
                               __global const wl_tri4 *packets, const wl_path *P, wl_medium med,
                               float t1, __global const wl_tri *tris,
                               __global const wl_material *materials PT_TEX_PARAMS) {
  float3 st = media_sigma_t(med);
  float3 pos_st = select(st, (float3)(INFINITY), st <= (float3)(0.0f));
  float st_min = fmin(pos_st.x, fmin(pos_st.y, pos_st.z)); /* smallest positive sigma_t */
  if (!isfinite(t1) && isfinite(st_min)) t1 = 9.2103404f / st_min; /* -ln 1e-4 */
  if (!(t1 > 0.0f) || !isfinite(t1)) return (float3)(0.0f);
  float4 r = rng_u4(P->pixel, fp->pass, rng_hash(fp->seed), P->depth * 8u + 3u);
  float pdf_t;
  float t = media_segment_exp(wl_mean3(st), 0.0f, t1, r.x, &pdf_t);
  if (!(pdf_t > 0.0f)) return (float3)(0.0f);
  float3 dir = wl_xyz(P->dir), x = wl_xyz(P->org) + t * dir;
  light_sample_t ls;
  if (!pt_sample_light(lights, light_cdf, fp->num_lights, x, r.yzw, &ls, tris,
                       materials PT_TEX_ARGS))
    return (float3)(0.0f);
  float3 c = media_tr_sigma(st, t) * media_sigma_s(med) *
             media_phase_eval(-dir, ls.wi, med.g) * ls.le * media_tr_sigma(st, ls.dist) / pdf_t;
  if (ls.pdf > 0.0f) c /= ls.pdf;
  if (!(wl_max3(c) > 0.0f) || !wl_finite3(c)) return (float3)(0.0f);
  wl_shadow sh; /* the same shadow segment the queued rays use, traced here */
  pt_shadow_from(x, &ls, c, 0u, &sh);
  if (pt_sheets_occlude(fp, x, wl_xyz(sh.dir), sh.dir.w)) return (float3)(0.0f);
  return bvh_occluded(nodes, packets, x, wl_xyz(sh.dir), sh.dir.w) ? (float3)(0.0f) : c;
}
#endif

#if WL_PM_BIAS_EST
/* pm_err[3 pixel ..] += beta times the vertex's error sums e (d, g0, g1; kd_splat_err),
 * the weight its estimates enter the pixel with. One camera path a pixel in a tile, and one
 * shading launch at a time, so the pixel's entries are this work-item's alone. Non-finite
 * sums are dropped, as pt_accumulate drops the sample. */
static inline void pm_err_store(__global float4 *pm_err, uint pixel, float3 beta,
                                const kd_splat_err *e) {
  float3 d = beta * e->d, g0 = beta * e->g0, g1 = beta * e->g1;
  if (!wl_finite3(d) || !wl_finite3(g0) || !wl_finite3(g1)) return;
  __global float4 *p = pm_err + 3u * pixel;
  p[0] += (float4)(d, 0.0f);
  p[1] += (float4)(g0, 0.0f);
  p[2] += (float4)(g1, 0.0f);
}
#endif

#if WL_HAS_PM_MEDIA && WL_HAS_MAP_ESTIMATES
/* The volume photon map's in-scattered radiance along path P's segment in medium med (to its
 * hit, or where it leaves the scene), from the photons its depth may read (kd_depth_mask):
 * the beam estimate, or ray marching. */
static float3 pm_segment_volume(__constant wl_frame_params *fp, __constant wl_estimate_params *ep,
                                __global const wl_photon *vmap, const wl_path *P,
                                wl_medium med) {
  const uint vmask = kd_depth_mask(WL_PHF_VOLUME, fp->max_depth - P->depth);
  float3 o = wl_xyz(P->org), dir = wl_xyz(P->dir);
  float t1 = fmin(P->t, pm_scene_exit(fp, o, dir));
#if WL_VOL_BEAM
  return vol_beam_k(vmap, ep->n_vmap, o, dir, 0.0f, t1, ep->vol_r, media_sigma_t(med), med.g,
                    vmask, WL_VOL_BIWEIGHT);
#else
  float jit = rng_u4(P->pixel, fp->pass, rng_hash(fp->seed), P->depth * 8u + 2u).x;
  return vol_march(vmap, ep->n_vmap, o, dir, 0.0f, t1, ep->vol_steps, jit, KD_MAX_K,
                   ep->vol_r * ep->vol_r, media_sigma_t(med), med.g, vmask);
#endif
}
#endif

#if WL_FEAT_PHOTONS
/* pm and sppm camera paths (docs/photon-mapping.md has the bookkeeping of light paths).
 * At each vertex the path takes the material's diffuse part with probability pd
 * (pm_diffuse_prob) or its specular part otherwise. The first diffuse vertex x gets: direct
 * light by NEE (no MIS: nothing else counts direct light), caustics from the caustic map
 * (pm; without one, from the global map's WL_PHF_CAUSTIC photons), indirect light from the
 * global map (pm without final gather) or from one gather ray whose next diffuse vertex y
 * reads the global map with every photon type (pm with final gather), or its visible point
 * (sppm). A vertex at depth d reads only photons of depth < max_depth - d (kd_depth_mask), so
 * that pm and sppm count the light paths pt does at the same max_depth (a visible point keeps
 * its limit in nn.w). The path then leaves x as a gather ray; with
 * BG_ONLY (sppm, pm without final gather) that ray counts only the background it escapes to
 * through specular surfaces (photons do not carry the constant sky). Emitters and the sun
 * disk reached by a gather ray are not counted: NEE and the caustic map have them. */
static int pm_shade_path(__constant wl_frame_params *fp, __global const wl_tri *tris,
                         __global const float4 *pos, __global const float4 *nrm,
                         __global const wl_material *materials, __global const wl_light *lights,
                         __global const float *light_cdf, __global wl_path *paths, uint pi,
                         wl_shadow *sh, int *want_shadow PT_PM_PARAMS PT_MED_PARAMS
                         PT_TEX_PARAMS) {
  const uint n_gmap = ep->n_gmap, n_cmap = ep->n_cmap, final_gather = ep->final_gather;
  const float max_r2 = ep->max_r2, cone_k = ep->cone_k, flat = ep->flat;
  wl_path P = paths[pi];
  float3 beta = wl_xyz(P.beta), L = wl_xyz(P.radiance), dir = wl_xyz(P.dir);
  uint depth = P.depth, flags = P.flags;
  int gather = (flags & WL_PATHF_GATHER) != 0;
#if WL_FEAT_MEDIA
  if (P.medium != 0u) { /* the segment to the hit: in-scattering, then its transmittance */
    wl_medium med = media[P.medium];
#if WL_FEAT_ANY_LIGHT
#if WL_FEAT_BEAMS /* L V is the beams' with WL_BEAMP_DIRECT, else next-event estimation's */
    if (!(flags & WL_PATHF_BG_ONLY) && fp->num_lights && !(bp->flags & WL_BEAMP_DIRECT))
#else
    if (!(flags & WL_PATHF_BG_ONLY) && fp->num_lights)
#endif
      L += beta * pm_medium_direct(fp, lights, light_cdf, nodes, packets, &P, med, P.t, tris,
                                   materials PT_TEX_ARGS);
#endif
#if WL_FEAT_BEAMS
    if (!(flags & WL_PATHF_BG_ONLY) && depth < fp->max_depth)
      L += beta * pm_segment_beams(fp, bp, beams, beam_nodes, &P, med);
#elif WL_HAS_MAP_ESTIMATES
    if (!(flags & WL_PATHF_BG_ONLY) && ep->n_vmap > 0u && depth < fp->max_depth)
      L += beta * pm_segment_volume(fp, ep, vmap, &P, med);
#endif
    beta *= media_transmittance(med, P.t);
    if (!(wl_max3(beta) > 0.0f)) return pt_end(paths, pi, L);
  }
#endif

  if (P.prim == PT_MISS) { /* a gather ray sees the background only (path.h) */
    L += beta * (gather ? pt_background(fp, dir PT_TEX_ARGS)
                        : pt_escape(fp, lights, light_cdf, dir, WL_PATHF_SPECULAR,
                                    0.0f PT_TEX_ARGS));
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
  pt_surface_t sf = pt_surface(tris, pos, nrm, &P PT_TEX_ARGS);
#if WL_FEAT_TEXTURES
  sf.fw = pt_cone_footprint(&P, &sf);
#endif
  float3 x = sf.x, ng = sf.ng, n = sf.n, wo = -dir;
  wl_material mat = pt_material_at(materials, &sf PT_TEX_ARGS);
#if WL_FEAT_EMITTER
  if (mat.type == WL_MAT_EMITTER) {
    if (!gather && dot(wo, ng) > 0.0f) L += beta * wl_xyz(mat.emission);
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
#endif
  if (depth >= fp->max_depth) {
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
  /* the photons a vertex here reads: light paths of at most max_depth vertices in all, as
   * pt's next-event estimate at this depth counts (kd_depth_mask) */
  const uint dlim = fp->max_depth - depth;
  uint key = rng_hash(fp->seed);
  float4 r0 = rng_u4(P.pixel, fp->pass, key, depth * 8u + 0u);
  float4 r1 = rng_u4(P.pixel, fp->pass, key, depth * 8u + 1u);
  float pd = pm_diffuse_prob(&mat);
  int diffuse = r0.w < pd;
  wl_material part = pm_part(&mat, diffuse ? 0 : 1);
  beta /= diffuse ? pd : 1.0f - pd;
  float3 nn = dot(wo, n) >= 0.0f ? n : -n;

  if (diffuse) {
    if (gather) {
#if WL_HAS_MAP_ESTIMATES
      if (!(flags & WL_PATHF_BG_ONLY)) {
        pm_knobs kn = {KD_MAX_K, max_r2, cone_k, flat};
#if WL_PM_BIAS_EST
        kd_splat_err pe = {(float3)(0.0f), (float3)(0.0f), (float3)(0.0f)};
#endif
        L += beta * pm_estimate(gmap, n_gmap, x, nn, &part, kd_depth_mask(WL_PHF_ANY, dlim),
                                WL_PM_PRECOMPUTE,
                                &kn KD_SPLAT_ERR_ARG(&pe));
#if WL_PM_BIAS_EST
        pm_err_store(pm_err, P.pixel, beta, &pe);
#endif
      }
#endif
      paths[pi].radiance = (float4)(L, 0.0f);
      return 0;
    }
#if WL_FEAT_ANY_LIGHT
    if (fp->num_lights) {
      light_sample_t ls;
      if (pt_sample_light(lights, light_cdf, fp->num_lights, x, r0.xyz, &ls, tris,
                        materials PT_TEX_ARGS) &&
          dot(ls.wi, ng) * dot(ls.wi, n) > 0.0f) {
        float pdf_b;
        float3 c = beta * bsdf_eval(&part, n, wo, ls.wi, 0, &pdf_b) * ls.le;
#if WL_FEAT_MEDIA
        c *= pt_medium_tr(media, pt_medium_after(&part, n, wo, ls.wi, P.medium), ls.dist);
#endif
        if (ls.pdf > 0.0f) c /= ls.pdf;
        if (wl_max3(c) > 0.0f && wl_finite3(c)) {
          pt_make_shadow(x, ng, sf.oscale, &ls, c, pi, sh);
          *want_shadow = 1;
        }
      }
    }
#endif
#if WL_HAS_MAP_ESTIMATES
    {
      pm_knobs kn = {KD_MAX_K, max_r2, cone_k, flat};
#if WL_PM_BIAS_EST
      kd_splat_err pe = {(float3)(0.0f), (float3)(0.0f), (float3)(0.0f)};
#endif
#if WL_FEAT_CAUSTIC_MAP
      L += beta * pm_estimate(cmap, n_cmap, x, nn, &part, kd_depth_mask(WL_PHF_CAUSTIC, dlim),
                                WL_PM_PRECOMPUTE,
                              &kn KD_SPLAT_ERR_ARG(&pe));
#elif WL_PM_GLOBAL_CAUSTICS /* no caustic map: the global map's L S+ D photons */
      L += beta * pm_estimate(gmap, n_gmap, x, nn, &part, kd_depth_mask(WL_PHF_CAUSTIC, dlim),
                                WL_PM_PRECOMPUTE,
                              &kn KD_SPLAT_ERR_ARG(&pe));
#endif
#if WL_FEAT_LIGHT_MESH /* L T D onto a receiver: the light mesh's, not the map's */
      if (1u < dlim) L += beta * lm_shade(lm_recv, lm_texels, lm_tri_recv, P.prim, x, ng, wo, &part);
#endif
      if (!final_gather)
        L += beta * pm_estimate(gmap, n_gmap, x, nn, &part, kd_depth_mask(WL_PHF_INDIRECT, dlim),
                                WL_PM_PRECOMPUTE,
                                &kn KD_SPLAT_ERR_ARG(&pe));
#if WL_PM_BIAS_EST
      pm_err_store(pm_err, P.pixel, beta, &pe);
#endif
    }
    flags = WL_PATHF_GATHER | (final_gather ? 0u : WL_PATHF_BG_ONLY);
#else /* WL_HAS_VISIBLE_POINTS */
    vps[pi].x = (float4)(x, as_float(sf.mat));
    vps[pi].nn = (float4)(nn, as_float(dlim)); /* w: the depth limit, kd_depth_mask */
    vps[pi].weight = (float4)(beta, 1.0f);
    flags = WL_PATHF_GATHER | WL_PATHF_BG_ONLY;
#endif
#if !WL_FEAT_BACKGROUND
    if (flags & WL_PATHF_BG_ONLY) { /* nothing to escape to */
      paths[pi].radiance = (float4)(L, 0.0f);
      return 0;
    }
#endif
  }
  bsdf_sample_t bs;
  if (!bsdf_sample(&part, n, wo, r1.xyz, 0, &bs) || dot(bs.wi, ng) * dot(bs.wi, n) <= 0.0f) {
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
#if WL_FEAT_MEDIA
  P.medium = pt_medium_after(&part, n, wo, bs.wi, P.medium);
#endif
  return pt_continue(fp, paths, pi, P, x, ng, sf.oscale, &bs, beta, L, r1.w, flags);
}
#endif
