/* shadow.cl: the next-event shadow rays of the shadow queue (wl_shadow: origin, direction,
 * tmax in dir.w, contribution and its path's index in contrib.w). pt_shadow adds the
 * contribution of every unoccluded ray; pt_shadow_thesis (integrator.thesis_shadows) lets
 * rays through smooth dielectrics. The shadow queue's order never matters: each ray only adds
 * to its own path. Part of path_trace.cl, after intersect.cl (PT_RAYS_PER_ITEM). */

/* From: the shadow queue   To: nothing (adds each unoccluded ray's contribution to the
 * radiance of its path; the path's queue is pt_shade's business) */
__kernel void pt_shadow(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                        __global wl_path *paths, __global const wl_shadow *shadows,
                        __global const uint *shadow_count) {
  uint base = get_global_id(0) * PT_RAYS_PER_ITEM, count = *shadow_count;
  if (base >= count) return;
  int n = min((uint)PT_RAYS_PER_ITEM, count - base);
  float3 org[PT_RAYS_PER_ITEM], dir[PT_RAYS_PER_ITEM];
  float tmax[PT_RAYS_PER_ITEM];
  int occ[PT_RAYS_PER_ITEM];
  for (int k = 0; k < n; ++k) {
    org[k] = wl_xyz(shadows[base + k].org);
    dir[k] = wl_xyz(shadows[base + k].dir);
    tmax[k] = shadows[base + k].dir.w;
  }
  /* interleaved any-hit traversals: each ray stops at its first occluder */
  bvh_occluded_multi(nodes, packets, org, dir, tmax, occ, n);
  for (int k = 0; k < n; ++k) {
    if (occ[k]) continue;
    uint pi = as_uint(shadows[base + k].contrib.w);
    paths[pi].radiance += (float4)(wl_xyz(shadows[base + k].contrib), 0.0f);
  }
}

#if WL_THESIS_SHADOWS
/* The thesis's shadow rays (integrator.thesis_shadows, pt only): a shadow ray goes straight
 * through smooth dielectric surfaces instead of stopping there, weighted by their Fresnel
 * transmittance 1 - F at its incidence (0 under total internal reflection) and tint, and by
 * the transmittance of each medium it crosses (org.w: the medium it starts in). This ignores
 * the refraction of the light's direction, as the thesis does: a light seen straight through
 * the waves. Any other surface blocks it; at most 16 crossings. One ray per work-item.
 * From: the shadow queue   To: nothing (as pt_shadow) */
__kernel void pt_shadow_thesis(__global const wl_bvh4_node *nodes,
                               __global const wl_tri4 *packets, __global wl_path *paths,
                               __global const wl_shadow *shadows,
                               __global const uint *shadow_count, __global const wl_tri *tris,
                               __global const float4 *pos, __global const float4 *nrm,
                               __global const wl_material *materials PT_MED_PARAMS) {
  uint i = get_global_id(0);
  if (i >= *shadow_count) return;
  wl_shadow s = shadows[i];
  float3 o = wl_xyz(s.org), d = wl_xyz(s.dir), c = wl_xyz(s.contrib);
  float tmax = s.dir.w;
  float3 target = o + tmax * d; /* finite lights: where the ray must arrive */
  uint med = as_uint(s.org.w), pi = as_uint(s.contrib.w);
  for (int k = 0; k < 16; ++k) {
    wl_hit h;
    int hit = bvh_closest(nodes, packets, o, d, tmax, &h);
#if WL_FEAT_MEDIA
    c *= pt_medium_tr(media, med, hit ? h.t : tmax);
#endif
    if (!hit) {
      paths[pi].radiance += (float4)(c, 0.0f);
      return;
    }
    wl_tri tri = tris[h.prim];
    wl_material mat = materials[tri.mat];
    if (mat.type != WL_MAT_DIELECTRIC) return;
    float3 v0 = wl_xyz(pos[tri.v0]), v1 = wl_xyz(pos[tri.v1]), v2 = wl_xyz(pos[tri.v2]);
    float3 ng = normalize(cross(v1 - v0, v2 - v0));
    float3 ns = (1.0f - h.u - h.v) * wl_xyz(nrm[tri.v0]) + h.u * wl_xyz(nrm[tri.v1]) +
                h.v * wl_xyz(nrm[tri.v2]);
    float3 n = length(ns) > 0.0f ? normalize(ns) : ng;
    bsdf_side sd = bsdf_side_of(&mat, n, -d);
    float ct;
    float F = water_fresnel(sd.cos_o, sd.eta_o, sd.eta_t, &ct);
    c *= (1.0f - F) * wl_xyz(mat.spec);
    if (!(wl_max3(c) > 0.0f)) return;
#if WL_FEAT_MEDIA
    med = pt_medium_after(&mat, n, -d, d, med);
#endif
    float3 x = o + h.t * d;
    o = math_offset_ray(x, dot(d, ng) > 0.0f ? ng : -ng, math_offset_scale(v0, v1, v2));
    if (isfinite(tmax)) tmax = fmax(dot(target - o, d), 0.0f);
  }
}
#endif
