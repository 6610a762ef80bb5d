/* path_trace.cl: the wavefront path tracer (integrator "pt").
 *
 * One pass traces one sample for every pixel of a tile. Stages, each a kernel launched over
 * a queue (an index array plus a uint counter; threads with gid >= count return):
 *   pt_generate   From: host (tile)        To: the ray queue (all paths)
 *   pt_intersect  From: ray queue          To: same queue (hit record filled)
 *   pt_shade      From: ray queue          To: next ray queue, shadow queue, or terminated
 *   pt_shadow     From: shadow queue       To: adds the unoccluded contribution to its path
 *   pt_accumulate From: all paths of tile  To: film, and film_odd on odd passes (NaN/Inf
 *                                          samples counted, dropped)
 * Every path moves into exactly one next queue or terminates; its radiance lives in the path
 * state until pt_accumulate, so the order of work inside a queue never changes the image.
 * Random numbers: rng_u4(pixel, pass, seed, depth * 8 + k); the pixel position is sample
 * `pass` of `spp` of a correlated multi-jittered pattern per pixel.
 */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/wl_math.h"
#include "shared/rng.h"
#include "shared/bsdf.h"
#include "shared/lights.h"
#include "shared/bvh.h"
#include "shared/queue.h"
#include "shared/surface.h"
#if WL_FEAT_PHOTONS && WL_FEAT_MEDIA
#include "shared/volume.h"
#endif
#if WL_FEAT_PHOTONS
#include "shared/pm.h"
#include "shared/photon_trace.h"
#endif


/* pm and sppm add their photon maps and visible points to the shading kernels' arguments:
 * gmap/n_gmap the global (pm) or pass (sppm) map, cmap/n_cmap the caustic map, max_r2, cone_k, flat the
 * estimate knobs (pm.h), final_gather = integrator.final_gather, vps the visible points (sppm). */
#if WL_FEAT_PHOTONS && WL_FEAT_MEDIA
/* pm with media adds the volume photon map (vmap, n_vmap), the volume estimate's radius
 * (the beam's, or ray marching's search cap) and march steps, and the BVH for the
 * single-scattering shadow rays traced in place (pm_medium_direct). */
#define PT_PM_PARAMS                                                                         \
  , __global const wl_photon *gmap, uint n_gmap, __global const wl_photon *cmap, uint n_cmap,         \
      float max_r2, float cone_k, float flat, uint final_gather, __global wl_vpoint *vps,    \
      __global const wl_photon *vmap, uint n_vmap, float vol_r, uint vol_steps,             \
      __global const wl_bvh4_node *nodes, __global const wl_tri4 *packets
#define PT_PM_ARGS , gmap, n_gmap, cmap, n_cmap, max_r2, cone_k, flat, final_gather, vps, \
      vmap, n_vmap, vol_r, vol_steps, nodes, packets
#elif WL_FEAT_PHOTONS
#define PT_PM_PARAMS                                                                         \
  , __global const wl_photon *gmap, uint n_gmap, __global const wl_photon *cmap, uint n_cmap,         \
      float max_r2, float cone_k, float flat, uint final_gather, __global wl_vpoint *vps
#define PT_PM_ARGS , gmap, n_gmap, cmap, n_cmap, max_r2, cone_k, flat, final_gather, vps
#else
#define PT_PM_PARAMS
#define PT_PM_ARGS
#endif

/* Path number i of the image -> pixel, in 8x8 blocks along 8-row strips (edge blocks and
 * the last strip narrower), so the paths of one work-group are close on screen and their
 * rays and hits share caches. A permutation of [0, width*height). */
static inline uint2 pt_pixel_of(uint i, uint w, uint h) {
  uint strip = i / (8u * w);
  uint j = i - strip * 8u * w;
  uint sh = min(8u, h - strip * 8u);
  uint block = j / (8u * sh);
  uint bx0 = block * 8u, bw = min(8u, w - bx0);
  uint k = j - block * 8u * sh;
  return (uint2)(bx0 + k % bw, strip * 8u + k / bw);
}

__kernel void pt_generate(__constant wl_frame_params *fp, __global wl_path *paths,
                          __global uint *q_idx
#if WL_INTEGRATOR == 2
                          , __global wl_vpoint *vps
#endif
                          ) {
  uint i = get_global_id(0);
  if (i >= fp->num_pixels) return;
  uint2 pxy = pt_pixel_of(fp->first_pixel + i, fp->width, fp->height);
  uint px = pxy.x, py = pxy.y;
  uint pixel = py * fp->width + px;
  float2 j = rng_cmj(fp->pass, fp->spp, rng_hash(pixel ^ rng_hash(fp->seed)));
  float sx = 2.0f * ((float)px + j.x) / (float)fp->width - 1.0f;
  float sy = 1.0f - 2.0f * ((float)py + j.y) / (float)fp->height;
  float3 d = normalize(wl_xyz(fp->cam_w) + sx * wl_xyz(fp->cam_u) + sy * wl_xyz(fp->cam_v));
  wl_path p;
  p.org = (float4)(wl_xyz(fp->cam_pos), 0.0f); /* w: the ray cone's width (surface.h) */
  p.dir = (float4)(d, 2.0f * length(wl_xyz(fp->cam_v)) / (float)fp->height); /* its spread */
  p.beta = (float4)(1.0f, 1.0f, 1.0f, 0.0f);
  p.radiance = (float4)(0.0f);
  p.t = WL_INF; p.u = 0.0f; p.v = 0.0f; p.prim = PT_MISS;
  p.pixel = pixel; p.depth = 0u; p.flags = WL_PATHF_SPECULAR; p.medium = fp->camera_medium;
  paths[i] = p;
  q_idx[i] = i;
#if WL_INTEGRATOR == 2
  vps[i].weight = (float4)(0.0f);
#endif
}

/* Ray tracing in pt_intersect and pt_shadow: PT_RAYS_PER_ITEM (1..8, default 4) single rays
 * per work-item, interleaved by bvh_closest_multi so the core overlaps their memory latency
 * (1.2x the whole pool render over one ray per item). pt_intersect_camera traces the camera
 * rays (depth 0) as 2 packets of 16 per work-item: pt_generate lays paths out in 8x8 pixel
 * blocks, so 16 consecutive paths are a 8x2 tile and bvh_closest_packets's shared-sign interval
 * traversal applies (~3x on camera rays in tools/bench.c). Packets do not pay for bounce or
 * shadow rays here (measured: shadow rays 8x slower, bounces no faster), so only camera rays
 * use them. All variants give bitwise the same hits (tests/test_bvh.c). */
#ifndef PT_RAYS_PER_ITEM
#define PT_RAYS_PER_ITEM 4
#endif
#if PT_RAYS_PER_ITEM < 1 || PT_RAYS_PER_ITEM > BVH_MULTI_MAX
#error "PT_RAYS_PER_ITEM must be in 1..BVH_MULTI_MAX"
#endif
#define PT_CAMERA_PACKETS 2
#define PT_CAMERA_RAYS (PT_CAMERA_PACKETS * BVH_PACKET_WIDTH)

/* Writes the hit (or miss) of the ray of path p. */
static inline void pt_store_hit(__global wl_path *p, const wl_hit *h) {
  int hit = h->prim >= 0;
  p->t = hit ? h->t : WL_INF;
  p->u = h->u;
  p->v = h->v;
  p->prim = hit ? (uint)h->prim : PT_MISS;
}

__kernel void pt_intersect(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                           __global wl_path *paths, __global const uint *q_idx,
                           __global const uint *q_count) {
  uint base = get_global_id(0) * PT_RAYS_PER_ITEM, count = *q_count;
  if (base >= count) return;
  int n = min((uint)PT_RAYS_PER_ITEM, count - base);
  float3 org[PT_RAYS_PER_ITEM], dir[PT_RAYS_PER_ITEM];
  float tmax[PT_RAYS_PER_ITEM];
  wl_hit h[PT_RAYS_PER_ITEM];
  uint pi[PT_RAYS_PER_ITEM];
  for (int k = 0; k < n; ++k) {
    pi[k] = q_idx[base + k];
    org[k] = wl_xyz(paths[pi[k]].org);
    dir[k] = wl_xyz(paths[pi[k]].dir);
    tmax[k] = WL_INF;
  }
  /* the next work-item's path records (its rays, and the hit fields it writes), one traversal
   * ahead (see pt_prefetch_hits) */
  for (uint k = base + PT_RAYS_PER_ITEM; k < min(base + 2u * PT_RAYS_PER_ITEM, count); ++k) {
    __global const uchar *p = (__global const uchar *)&paths[q_idx[k]];
    WL_PREFETCH(p);
    WL_PREFETCH(p + sizeof(wl_path) - 1u);
  }
  bvh_closest_multi(nodes, packets, org, dir, tmax, h, n);
  for (int k = 0; k < n; ++k) pt_store_hit(&paths[pi[k]], &h[k]);
}

/* From: the ray queue right after pt_generate (q_idx[i] = i)   To: the same queue */
__kernel void pt_intersect_camera(__global const wl_bvh4_node *nodes,
                                  __global const wl_tri4 *packets, __global wl_path *paths,
                                  __global const uint *q_count) {
  uint base = get_global_id(0) * PT_CAMERA_RAYS, count = *q_count;
  if (base >= count) return;
  int n = min((uint)PT_CAMERA_RAYS, count - base);
  float o[7][PT_CAMERA_RAYS];
  int valid[PT_CAMERA_RAYS];
  for (int k = 0; k < PT_CAMERA_RAYS; ++k) {
    uint i = base + (k < n ? k : 0);
    float4 org = paths[i].org, dir = paths[i].dir;
    o[0][k] = org.x; o[1][k] = org.y; o[2][k] = org.z;
    o[3][k] = dir.x; o[4][k] = dir.y; o[5][k] = dir.z;
    o[6][k] = WL_INF;
    valid[k] = k < n;
  }
  bvh_packet_in in[PT_CAMERA_PACKETS];
  bvh_packet_hit ph[PT_CAMERA_PACKETS];
  for (int k = 0; k < PT_CAMERA_PACKETS; ++k) {
    int s = k * BVH_PACKET_WIDTH;
    in[k].ox = vload16(0, o[0] + s); in[k].oy = vload16(0, o[1] + s);
    in[k].oz = vload16(0, o[2] + s); in[k].dx = vload16(0, o[3] + s);
    in[k].dy = vload16(0, o[4] + s); in[k].dz = vload16(0, o[5] + s);
    in[k].tmax = vload16(0, o[6] + s); in[k].valid = vload16(0, valid + s);
  }
  bvh_closest_packets(nodes, packets, in, ph, (n + BVH_PACKET_WIDTH - 1) / BVH_PACKET_WIDTH);
  for (int k = 0; k < PT_CAMERA_PACKETS; ++k) {
    float t[BVH_PACKET_WIDTH], u[BVH_PACKET_WIDTH], v[BVH_PACKET_WIDTH];
    int prim[BVH_PACKET_WIDTH];
    vstore16(ph[k].t, 0, t); vstore16(ph[k].u, 0, u); vstore16(ph[k].v, 0, v);
    vstore16(ph[k].prim, 0, prim);
    for (int l = 0; l < BVH_PACKET_WIDTH; ++l) {
      int i = k * BVH_PACKET_WIDTH + l;
      if (i >= n) break;
      wl_hit h;
      h.t = t[l]; h.u = u[l]; h.v = v[l]; h.prim = prim[l];
      pt_store_hit(&paths[base + i], &h);
    }
  }
}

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

/* Radiance of an escaped ray: the background and any sun disk it points into. */
static inline float3 pt_escape(__constant wl_frame_params *fp, __global const wl_light *lights,
                               __global const float *cdf, float3 dir, uint flags,
                               float last_pdf PT_TEX_PARAMS) {
  float3 L = pt_background(fp, dir PT_TEX_ARGS);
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

/* Continues path P from x along the BSDF sample bs: throughput, Russian roulette from
 * rr_depth on (survival min(max(beta), 0.95), uniform rr_u), then the new ray. Returns 1 with
 * the state written back, 0 when the path ends (its radiance L written back). */
static inline int pt_continue_from(__constant wl_frame_params *fp, __global wl_path *paths,
                                   uint pi, wl_path P, float3 o, float3 wi, float pdf,
                                   float3 beta, float3 L, float rr_u, uint flags) {
  if (P.depth + 1u >= fp->rr_depth) {
    float q = fmin(wl_max3(beta), 0.95f);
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
  P.radiance = (float4)(L, 0.0f);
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
                          flags);
}

/* Ends path pi with radiance L. */
static inline int pt_end(__global wl_path *paths, uint pi, float3 L) {
  paths[pi].radiance = (float4)(L, 0.0f);
  return 0;
}

#if WL_FEAT_MEDIA && !WL_FEAT_PHOTONS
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
                          pdf > 0.0f ? 0u : WL_PATHF_SPECULAR);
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
        pt_make_shadow(x, ng, oscale, &ls, c, pi, sh);
#if WL_FEAT_MEDIA && WL_THESIS_SHADOWS
        sh->org.w = as_float(light_side);
#endif
        *want_shadow = 1;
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

#if WL_FEAT_PHOTONS && WL_FEAT_MEDIA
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

#if WL_FEAT_PHOTONS && WL_FEAT_MEDIA && WL_FEAT_ANY_LIGHT
/* pm: single scattering of the lights' direct light along the segment [0, t1] of path P in
 * medium med (L V E, which the volume map leaves out: photon_trace.h ph_store_volume): one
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
  return bvh_occluded(nodes, packets, x, wl_xyz(sh.dir), sh.dir.w) ? (float3)(0.0f) : c;
}
#endif

#if WL_FEAT_PHOTONS
/* pm and sppm camera paths (docs/photon-mapping.md has the bookkeeping of light paths).
 * At each vertex the path takes the material's diffuse part with probability pd
 * (pm_diffuse_prob) or its specular part otherwise. The first diffuse vertex x gets: direct
 * light by NEE (no MIS: nothing else counts direct light), caustics from the caustic map
 * (pm), indirect light from the global map (pm without final gather) or from one gather ray
 * whose next diffuse vertex y reads the global map with every photon type (pm with final
 * gather), or its visible point (sppm). The path then leaves x as a gather ray; with
 * BG_ONLY (sppm, pm without final gather) that ray counts only the background it escapes to
 * through specular surfaces (photons do not carry the constant sky). Emitters and the sun
 * disk reached by a gather ray are not counted: NEE and the caustic map have them. */
static int pm_shade_path(__constant wl_frame_params *fp, __global const wl_tri *tris,
                         __global const float4 *pos, __global const float4 *nrm,
                         __global const wl_material *materials, __global const wl_light *lights,
                         __global const float *light_cdf, __global wl_path *paths, uint pi,
                         wl_shadow *sh, int *want_shadow PT_PM_PARAMS PT_MED_PARAMS
                         PT_TEX_PARAMS) {
  wl_path P = paths[pi];
  float3 beta = wl_xyz(P.beta), L = wl_xyz(P.radiance), dir = wl_xyz(P.dir);
  uint depth = P.depth, flags = P.flags;
  int gather = (flags & WL_PATHF_GATHER) != 0;
#if WL_FEAT_MEDIA
  if (P.medium != 0u) { /* the segment to the hit: in-scattering, then its transmittance */
    wl_medium med = media[P.medium];
#if WL_FEAT_ANY_LIGHT
    if (!(flags & WL_PATHF_BG_ONLY) && fp->num_lights)
      L += beta * pm_medium_direct(fp, lights, light_cdf, nodes, packets, &P, med, P.t, tris,
                                   materials PT_TEX_ARGS);
#endif
    if (!(flags & WL_PATHF_BG_ONLY) && n_vmap > 0u) {
      float3 o = wl_xyz(P.org);
      float t1 = fmin(P.t, pm_scene_exit(fp, o, dir));
#if WL_VOL_BEAM
      L += beta * vol_beam_k(vmap, n_vmap, o, dir, 0.0f, t1, vol_r, media_sigma_t(med), med.g,
                             WL_PHF_VOLUME, WL_VOL_BIWEIGHT);
#else
      float jit = rng_u4(P.pixel, fp->pass, rng_hash(fp->seed), depth * 8u + 2u).x;
      L += beta * vol_march(vmap, n_vmap, o, dir, 0.0f, t1, vol_steps, jit, KD_MAX_K,
                            vol_r * vol_r, media_sigma_t(med), med.g, WL_PHF_VOLUME);
#endif
    }
    beta *= media_transmittance(med, P.t);
    if (!(wl_max3(beta) > 0.0f)) return pt_end(paths, pi, L);
  }
#endif

  if (P.prim == PT_MISS) {
    if (gather) {
      L += beta * pt_background(fp, dir PT_TEX_ARGS);
    } else {
      L += beta * pt_escape(fp, lights, light_cdf, dir, WL_PATHF_SPECULAR, 0.0f PT_TEX_ARGS);
    }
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
#if WL_INTEGRATOR == 1
      if (!(flags & WL_PATHF_BG_ONLY)) {
        pm_knobs kn = {KD_MAX_K, max_r2, cone_k, flat};
        L += beta * pm_estimate(gmap, n_gmap, x, nn, &part, WL_PHF_ANY, WL_PM_PRECOMPUTE, &kn);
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
#if WL_INTEGRATOR == 1
    {
      pm_knobs kn = {KD_MAX_K, max_r2, cone_k, flat};
#if WL_FEAT_CAUSTIC_MAP
      L += beta * pm_estimate(cmap, n_cmap, x, nn, &part, WL_PHF_CAUSTIC, WL_PM_PRECOMPUTE, &kn);
#endif
      if (!final_gather)
        L += beta * pm_estimate(gmap, n_gmap, x, nn, &part, WL_PHF_INDIRECT, WL_PM_PRECOMPUTE, &kn);
    }
    flags = WL_PATHF_GATHER | (final_gather ? 0u : WL_PATHF_BG_ONLY);
#else
    vps[pi].x = (float4)(x, as_float(sf.mat));
    vps[pi].nn = (float4)(nn, 0.0f);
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
  queue_push2(next_count, shadow_count, want_next, want_shadow, scratch, &slot_next,
              &slot_shadow);
  if (want_next) next_idx[slot_next] = pi;
  if (want_shadow) shadows[slot_shadow] = sh;
}

__kernel void pt_shadow(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                        __global wl_path *paths, __global const wl_shadow *shadows,
                        __global const uint *shadow_count) {
  uint base = get_global_id(0) * PT_RAYS_PER_ITEM, count = *shadow_count;
  if (base >= count) return;
  int n = min((uint)PT_RAYS_PER_ITEM, count - base);
  float3 org[PT_RAYS_PER_ITEM], dir[PT_RAYS_PER_ITEM];
  float tmax[PT_RAYS_PER_ITEM];
  wl_hit h[PT_RAYS_PER_ITEM];
  for (int k = 0; k < n; ++k) {
    org[k] = wl_xyz(shadows[base + k].org);
    dir[k] = wl_xyz(shadows[base + k].dir);
    tmax[k] = shadows[base + k].dir.w;
  }
  /* a closest hit below tmax means occluded: interleaving beats bvh_occluded's early exit */
  bvh_closest_multi(nodes, packets, org, dir, tmax, h, n);
  for (int k = 0; k < n; ++k) {
    if (h[k].prim >= 0) continue;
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
 * the waves. Any other surface blocks it; at most 16 crossings. One ray per work-item. */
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

/* film[pixel] += (radiance, 1); stats[0] counts dropped non-finite samples. */
/* film holds every pass, film_odd the odd passes only: the host's half-buffer error estimate
 * compares the even half (film - film_odd) with the odd half (host/pathtrace.c). */
__kernel void pt_accumulate(__constant wl_frame_params *fp, __global const wl_path *paths,
                            __global float4 *film, __global float4 *film_odd,
                            __global uint *stats) {
  uint i = get_global_id(0);
  if (i >= fp->num_pixels) return;
  float3 L = wl_xyz(paths[i].radiance);
  uint pixel = paths[i].pixel;
  if (!wl_finite3(L)) {
    atomic_inc(&stats[0]); /* the pixel's average is over its finite samples */
    return;
  }
  film[pixel] += (float4)(L, 1.0f);
  if (fp->pass & 1u) film_odd[pixel] += (float4)(L, 1.0f);
}

#if WL_INTEGRATOR == 2
/* SPPM update of one pixel from this pass's photons (Hachisuka & Jensen 2009, eqs. 6-9):
 * M photons within R, N' = N + alpha M, R' = R sqrt(N' / (N + M)),
 * tau' = (tau + weight f Phi_M) (R' / R)^2. stats[pixel] = (tau rgb, N), radius[pixel] = R.
 * The pixel's photon radiance after P passes is tau / (pi R^2 P) (host/pathtrace.c). */
__kernel void sppm_gather(__constant wl_frame_params *fp, __global const wl_material *materials,
                          __global const wl_path *paths, __global const wl_vpoint *vps,
                          __global const wl_photon *map, uint nmap, float alpha,
                          __global float4 *stats, __global float *radius) {
  uint i = get_global_id(0);
  if (i >= fp->num_pixels) return;
  wl_vpoint vp = vps[i];
  if (!(vp.weight.w > 0.0f)) return;
  uint pixel = paths[i].pixel;
  float R = radius[pixel];
  float4 st = stats[pixel];
  wl_material full = materials[as_uint(vp.x.w)];
  wl_material mat = pm_part(&full, 0);
  float3 x = wl_xyz(vp.x), nn = wl_xyz(vp.nn), sum, phi;
  uint M = kd_radius_sum(map, nmap, x, nn, 0.0f, R * R, WL_PHF_ANY, &sum);
  phi = pm_diffuse_f(&mat, nn, nn) * sum;
  if (pm_two_sided(&mat)) {
    M += kd_radius_sum(map, nmap, x, -nn, 0.0f, R * R, WL_PHF_ANY, &sum);
    phi += pm_diffuse_f(&mat, nn, -nn) * sum;
  }
  if (M == 0u) return;
  float N = st.w, Nn = N + alpha * (float)M;
  float ratio = Nn / (N + (float)M);
  float3 tau = (wl_xyz(st) + wl_xyz(vp.weight) * phi) * ratio;
  stats[pixel] = (float4)(wl_finite3(tau) ? tau : wl_xyz(st), Nn);
  radius[pixel] = R * sqrt(ratio);
}
#endif
