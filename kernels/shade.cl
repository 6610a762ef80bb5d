/* shade.cl: the shading stage. pt_shade takes each path of the ray queue through one vertex:
 * pt_shade_path for pt (this file: surface vertices, and with media the free flight to the
 * hit and the scattering vertex pt_medium_vertex), pm_shade_path for pm and sppm
 * (pm_shade.cl). Random numbers: rng_u4(pixel, pass, seed, depth * 8 + k). Part of
 * path_trace.cl, after pm_shade.cl. */

#if WL_HAS_PT_MEDIA
/* pt: a real scattering event at x inside medium med (beta already holds the free-flight
 * weight, sigma_s Tr / pdf). Next-event estimation with the phase function as the BSDF
 * (MIS against phase sampling; no NEE for a delta lobe), the shadow ray's transmittance in
 * the same medium (a free shadow ray stays in it), then a phase-sampled continuation. */
static int pt_medium_vertex(__constant wl_frame_params *fp, __global const wl_light *lights,
                            __global const float *light_cdf, __global wl_path *paths, uint pi,
                            wl_path P, wl_medium med, float3 x, float3 beta, float3 L,
                            float2 u_phase, wl_shadow *sh, int *want_shadow,
                            __global const wl_tri *tris,
                            __global const wl_material *materials PT_TEX_PARAMS) {
  float3 wo = -wl_xyz(P.dir);
  if (P.depth >= fp->max_depth) return pt_end(paths, pi, L);
  uint key = rng_hash(fp->seed);
  float4 r0 = rng_u4(P.pixel, fp->pass, key, P.depth * 8u + 0u);
  float4 r1 = rng_u4(P.pixel, fp->pass, key, P.depth * 8u + 1u);
#if WL_FEAT_ANY_LIGHT
  light_sample_t ls;
  if (fp->num_lights && fabs(med.g) < 1.0f &&
      pt_sample_light(lights, light_cdf, fp->num_lights, x, r0.xyz, &ls, tris,
                      materials PT_TEX_ARGS)) {
    float ph = media_phase_eval(wo, ls.wi, med.g);
    float3 c = beta * ph * ls.le;
#if !WL_THESIS_SHADOWS
    c *= media_transmittance(med, ls.dist);
#endif
    if (ls.pdf > 0.0f) c *= math_power_heuristic(ls.pdf, ph) / ls.pdf;
    if (wl_max3(c) > 0.0f && wl_finite3(c)) {
      pt_shadow_from(x, &ls, c, pi, sh);
      sh->org.w = as_float(P.medium); /* pt_shadow_thesis attenuates per segment */
      *want_shadow = 1;
    }
  }
#else
  (void)lights; (void)light_cdf; (void)sh; (void)want_shadow; (void)r0; (void)tris;
  (void)materials;
#endif
  float pdf;
  float3 wi = media_phase_sample(wo, med.g, u_phase, &pdf);
  return pt_continue_from(fp, paths, pi, P, x, wi, pdf, beta, L, r1.w,
                          pdf > 0.0f ? 0u : WL_PATHF_SPECULAR, 1.0f);
}
#endif

#if !WL_FEAT_PHOTONS
/* Shades path pi at its hit (or miss). Returns 1 when the path continues (state written
 * back), 0 when it terminated (radiance written back); *want_shadow and *sh give the
 * next-event shadow ray, if any. */
static int pt_shade_path(__constant wl_frame_params *fp, __global const wl_tri *tris,
                         __global const float4 *pos, __global const float4 *nrm,
                         __global const wl_material *materials, __global const wl_light *lights,
                         __global const float *light_cdf, __global const uint *prim_light,
                         __global wl_path *paths, uint pi, wl_shadow *sh, int *want_shadow
                         PT_MED_PARAMS PT_TEX_PARAMS) {
  wl_path P = paths[pi];
  float3 beta = wl_xyz(P.beta), L = wl_xyz(P.radiance), dir = wl_xyz(P.dir);
  float last_pdf = P.beta.w;
  uint depth = P.depth;
  uint key = rng_hash(fp->seed);
#if WL_FEAT_MEDIA
  if (P.medium != 0u) { /* free flight to the hit (or to infinity on a miss) */
    wl_medium med = media[P.medium];
    float4 rm = rng_u4(P.pixel, fp->pass, key, depth * 8u + 2u);
    media_event e = media_sample_distance(med, beta, P.t, rm.xy);
    beta *= e.weight;
    if (e.scattered)
      return pt_medium_vertex(fp, lights, light_cdf, paths, pi, P, med,
                              wl_xyz(P.org) + e.t * dir, beta, L, rm.zw, sh, want_shadow, tris,
                              materials PT_TEX_ARGS);
    if (!(wl_max3(beta) > 0.0f) || !wl_finite3(beta)) return pt_end(paths, pi, L);
  }
#endif

  if (P.prim == PT_MISS) {
    L += beta * pt_escape(fp, lights, light_cdf, dir, P.flags, last_pdf PT_TEX_ARGS);
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
  pt_surface_t sf = pt_surface(tris, pos, nrm, &P PT_TEX_ARGS);
#if WL_FEAT_TEXTURES
  sf.fw = pt_cone_footprint(&P, &sf);
#endif
  float3 x = sf.x, ng = sf.ng, n = sf.n, wo = -dir;
  float oscale = sf.oscale;
  wl_material mat = pt_material_at(materials, &sf PT_TEX_ARGS);

#if WL_FEAT_EMITTER
  if (mat.type == WL_MAT_EMITTER) {
    float cl = dot(wo, ng);
    if (cl > 0.0f) {
      float w = 1.0f;
#if WL_FEAT_AREA_LIGHTS
      uint li = prim_light[P.prim];
      if (!(P.flags & WL_PATHF_SPECULAR) && li != PT_MISS)
        w = math_power_heuristic(last_pdf, lights_pdf_area(lights, light_cdf, li, P.t, cl));
#endif
      L += w * beta * wl_xyz(mat.emission);
    }
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
#endif
  (void)prim_light;
  if (depth >= fp->max_depth) {
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
  float4 r0 = rng_u4(P.pixel, fp->pass, key, depth * 8u + 0u);
  float4 r1 = rng_u4(P.pixel, fp->pass, key, depth * 8u + 1u);

#if WL_FEAT_ANY_LIGHT
  if (fp->num_lights && bsdf_has_smooth_lobe(&mat)) {
    light_sample_t ls;
    if (pt_sample_light(lights, light_cdf, fp->num_lights, x, r0.xyz, &ls, tris,
                        materials PT_TEX_ARGS) &&
        dot(ls.wi, ng) * dot(ls.wi, n) > 0.0f) {
      pt_make_shadow(x, ng, oscale, &ls, (float3)(0.0f), pi, sh);
      /* a shadow ray a sheet blocks costs neither the BSDF nor the traversal */
      if (!pt_sheets_occlude(fp, wl_xyz(sh->org), wl_xyz(sh->dir), sh->dir.w)) {
        float pdf_b;
        float3 f = bsdf_eval(&mat, n, wo, ls.wi, 0, &pdf_b);
        float3 c = beta * f * ls.le;
#if WL_FEAT_MEDIA
        uint light_side = pt_medium_after(&mat, n, wo, ls.wi, P.medium);
#if !WL_THESIS_SHADOWS
        c *= pt_medium_tr(media, light_side, ls.dist);
#endif
#endif
        if (ls.pdf > 0.0f) c *= math_power_heuristic(ls.pdf, pdf_b) / ls.pdf;
        if (wl_max3(c) > 0.0f && wl_finite3(c)) {
          sh->contrib = (float4)(c, as_float(pi));
#if WL_FEAT_MEDIA && WL_THESIS_SHADOWS
          sh->org.w = as_float(light_side);
#endif
          *want_shadow = 1;
        }
      }
    }
  }
#else
  (void)lights; (void)light_cdf; (void)sh; (void)r0;
#endif

  bsdf_sample_t bs;
  if (!bsdf_sample(&mat, n, wo, r1.xyz, 0, &bs)) {
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
  /* a direction on the other side of the geometric surface than the shading normal says
   * would leak light through the mesh: drop it */
  if (dot(bs.wi, ng) * dot(bs.wi, n) <= 0.0f) {
    paths[pi].radiance = (float4)(L, 0.0f);
    return 0;
  }
#if WL_FEAT_MEDIA
  P.medium = pt_medium_after(&mat, n, wo, bs.wi, P.medium);
#endif
  return pt_continue(fp, paths, pi, P, x, ng, oscale, &bs, beta, L, r1.w,
                     (bs.lobe & WL_LOBE_DELTA) ? WL_PATHF_SPECULAR : 0u);
}
#endif

/* From: the ray queue (hit records filled)
 * To:   the next ray queue (the path goes on), the shadow queue (its next-event shadow ray,
 *       at most one a path), both, or neither (terminated: its radiance written back) */
__kernel void pt_shade(__constant wl_frame_params *fp, __global const wl_tri *tris,
                       __global const float4 *pos, __global const float4 *nrm,
                       __global const wl_material *materials, __global const wl_light *lights,
                       __global const float *light_cdf, __global const uint *prim_light,
                       __global wl_path *paths, __global const uint *q_idx,
                       __global const uint *q_count, __global uint *next_idx,
                       __global uint *next_count, __global wl_shadow *shadows,
                       __global uint *shadow_count PT_PM_PARAMS PT_MED_PARAMS PT_TEX_PARAMS) {
  __local uint scratch[4];
  uint i = get_global_id(0), pi = 0u, slot_next, slot_shadow;
  int want_next = 0, want_shadow = 0;
  wl_shadow sh;
  if (i < *q_count) {
    pi = q_idx[i];
    pt_prefetch_hits(paths, q_idx, i, *q_count, tris, pos, nrm);
#if WL_FEAT_PHOTONS
    (void)prim_light;
    want_next = pm_shade_path(fp, tris, pos, nrm, materials, lights, light_cdf, paths, pi, &sh,
                              &want_shadow PT_PM_ARGS PT_MED_ARGS PT_TEX_ARGS);
#else
    want_next = pt_shade_path(fp, tris, pos, nrm, materials, lights, light_cdf, prim_light,
                              paths, pi, &sh, &want_shadow PT_MED_ARGS PT_TEX_ARGS);
#endif
  }
#if WL_FEAT_PHOTONS || WL_FEAT_MEDIA /* pt's surface vertices test before they evaluate */
  if (want_shadow && pt_sheets_occlude(fp, wl_xyz(sh.org), wl_xyz(sh.dir), sh.dir.w))
    want_shadow = 0; /* it would only find a sheet in its way */
#endif
  queue_push2(next_count, shadow_count, want_next, want_shadow, scratch, &slot_next,
              &slot_shadow);
  if (want_next) next_idx[slot_next] = pi;
  if (want_shadow) shadows[slot_shadow] = sh;
}
