/* photon_trace.cl: the wavefront photon tracer (part of path_trace.cl when photons are on).
 * Stages, like the camera paths', each a kernel over a queue:
 *   ph_emit      From: host (batch)       To: the ray queue (photons with nonzero power)
 *   pt_intersect From: ray queue          To: same queue (the camera paths' kernel, reused)
 *   ph_interact  From: ray queue          To: next ray queue and/or the staging store
 *   ph_count_staged, ph_compact_staged  after the batch: staging -> the map, in slot order
 *                (photon_compact.cl)
 * Determinism: queue order depends on atomics, so a photon is staged at the fixed slot
 * k * n + (batch-local path index), n the batch's photon count and k the number of photons
 * its path has staged so far (nstored[path], zeroed per batch; k < stride), and
 * ph_count_staged/ph_compact_staged copy the staged photons into the map in (path, k) order
 * (host-side prefix sum over chunk counts): they read only the staged photons, so nothing
 * has to clear the staging slots. The first photons of consecutive paths sit side by side
 * (most paths store one or two), so the stores and the compaction touch dense cache lines,
 * not one line a path as with the slots path * stride + k. The map, its kd-tree
 * (whose median splits depend on input order where coordinates tie, as on walls) and the
 * image are then the same on every run.
 * A photon path is a wl_path: beta = power (W, already divided by the map's photon count),
 * pixel = photon index, flags = WL_PPF_* (which lobe kinds it went through).
 *
 * Emission, per light chosen in proportion to its power (p_sel), every photon's power exact:
 *  - area light (one-sided triangle, radiance Le, area A): a uniform point; global maps
 *    cosine-weighted directions: Phi = Le pi A / (p_sel N). Caustic map: directions uniform
 *    in the cone that holds the target sphere (solid angle W): Phi = Le cos A W / (p_sel N);
 *    a direction below the light's plane carries nothing. A light inside the target sphere
 *    draws its caustic photons from the cosine lobe within the smallest cone about its normal
 *    that holds the specular objects' box (math_box_cone; share s of the lobe, sin^2 of the
 *    cone's half-angle): Phi = Le pi A s / (p_sel N).
 *  - sun (direction s, cone of half-angle t, radiance L; delta: irradiance E): parallel
 *    rays from a disk of radius R' = R (1 + tan t) perpendicular to s, centred on the scene's
 *    (global) or the target's (caustic) bounding sphere of radius R, started outside the scene:
 *    Phi = L cos W pi R'^2 / (p_sel N) with the direction uniform in the cone (W its solid
 *    angle), Phi = E pi R'^2 / (p_sel N) for a delta sun.
 *  - point light (intensity I): uniform sphere, Phi = 4 pi I / (p_sel N); caustic: uniform in
 *    the target cone, Phi = I W / (p_sel N); inside the target sphere, in the cone about the
 *    box's centre that holds the box (the whole sphere when the box surrounds the light).
 *  For the caustic map N counts the photons drawn; only those whose first ray meets the
 *  specular objects' box are traced (ph_aimed), and the host picks N so that about the
 *  caustic photon count of them are.
 * Sample order: photon g of a map of N (all its batches; N = total) draws u stratified in
 * [g/N, (g+1)/N) (rng_stratum); u picks the light and, rescaled to that light's share, a
 * point along a Hilbert curve over the 2-D sample that decides where the photon lands
 * (rng_curve_point): the direction for area and point lights, the point on the disk for the
 * sun; the other sample (the point on an area light, the sun's cone) is independent. Each
 * photon is still exactly distributed as above (one sample per stratum: unbiased for any N,
 * and less variance than independent samples), but consecutive photons, and so consecutive
 * queue entries, travel nearly the same way, and the BVH walks of a work-group share their
 * nodes in cache (docs/performance.md has the measurements). Strata over the whole map rather
 * than each batch make a batch one stretch of the curve, N / batch times denser than a batch
 * spread over all of it.
 * Interaction: the camera paths' bsdf_sample with importance = 1 (no radiance scaling), then
 * Russian roulette with survival q = min(1, max(weight)) so that a grey surface keeps the
 * photon's power unchanged (Jensen's albedo roulette). Photons are stored, before the bounce,
 * at every vertex whose material has a diffuse part, by the map's rule (WL_PMAP_*). */

/* The light of photon g's stratum u = (g + x) / total (x = bits / 2^32) by the light cdf, and
 * u rescaled to that light's share, *ul in [0, 1). The rescaled value keeps 32 bits of u:
 * u itself as a float has 24, so with many lights (the cdf step p_sel small) u's own steps of
 * 2^-24 would leave only 2^-24 / p_sel distinct values of *ul (2048 for 8192 lights), and the
 * curve points they pick (rng_curve_point) would cover a fixed sparse set of cells: a biased
 * sample of the light's directions, the same in every pass. The low 8 bits are added after
 * the subtraction u - cdf[i-1], which is exact or rounded at the scale of the difference. */
static inline uint ph_pick_light(__global const float *cdf, uint n, uint g, uint total, uint bits,
                                 float *psel, float *ul) {
  ulong fixed = ((((ulong)g) << 32) | (ulong)bits) / (ulong)total; /* u in 32 fraction bits */
  float u = (float)(uint)(fixed >> 8) * (1.0f / 16777216.0f);      /* rng_stratum's value */
  float lo = (float)(uint)(fixed & 0xffu) * (1.0f / 4294967296.0f);
  float coarse;
  uint li = lights_pick_reuse(cdf, n, u, psel, &coarse);
  float prev = li ? cdf[li - 1u] : 0.0f;
  *ul = *psel > 0.0f ? fmin(fmax((u - prev + lo) / *psel, 0.0f), 0x1.fffffep-1f) : coarse;
  return li;
}

/* Origin, direction and power of photon g; returns 0 when it carries nothing. */
static inline int ph_emit_one(__constant wl_frame_params *fp, __constant wl_photon_params *pp,
                              __global const wl_light *lights, __global const float *cdf,
                              uint g, float3 *org, float3 *dir, float3 *power, uint *medium,
                              __global const wl_tri *tris,
                              __global const wl_material *materials PT_TEX_PARAMS) {
  uint key = rng_hash(pp->seed ^ (0x9e3779b9u * (pp->map + 1u)));
  uint4 h0 = rng_pcg4d((uint4)(g, pp->pass, key, 0u));
  uint4 h1 = rng_pcg4d((uint4)(g, pp->pass, key, 1u));
  /* u: the light (by its cdf), then, rescaled to the light's share, where along the curve the
   * photon's "landing" sample sc lies; sf: the other 2-D sample */
  float psel, ul;
  uint li = ph_pick_light(cdf, fp->num_lights, g, pp->total, h0.x, &psel, &ul);
  if (!(psel > 0.0f)) return 0;
  float2 sc = rng_curve_point(ul, h0.y, h0.z);
  float2 sf = (float2)(rng_float(h0.w), rng_float(h1.x));
  wl_light l = lights[li];
  *medium = l.medium;
  int caustic = pp->map == WL_PMAP_CAUSTIC;
  float4 sph = caustic ? pp->target_sphere : pp->scene_sphere;
  float norm = 1.0f / (psel * (float)pp->total);
  switch (l.type) {
#if WL_FEAT_AREA_LIGHTS
    case WL_LIGHT_AREA: {
      float2 b = sampling_triangle(sf);
      float3 nl = wl_xyz(l.n_area);
      float3 p = wl_xyz(l.p0) + b.x * wl_xyz(l.e1) + b.y * wl_xyz(l.e2);
      float3 d;
      float w;
      float3 to = wl_xyz(sph) - p;
      float dist = length(to);
      if (caustic && dist > sph.w) {
        float cmax = sqrt(fmax(0.0f, 1.0f - wl_sqr(sph.w / dist)));
        d = normalize(math_to_world(sampling_cone(sc, cmax), to / dist));
        float c = dot(d, nl);
        if (!(c > 0.0f)) return 0;
        w = c * l.n_area.w * 2.0f * WL_PI * (1.0f - cmax);
      } else {
        /* caustic: the cosine lobe within the cone about nl that holds the specular objects'
         * box, whose share of the lobe is sin^2 of its half-angle (sampling_cosine's u.x) */
        float cb = caustic
                       ? math_box_cone(p, nl, wl_xyz(pp->target_lo), wl_xyz(pp->target_hi))
                       : -1.0f;
        float share = cb > 0.0f ? (1.0f - cb) * (1.0f + cb) : 1.0f; /* no cancellation */
        d = normalize(math_to_world(sampling_cosine((float2)(sc.x * share, sc.y)), nl));
        w = WL_PI * l.n_area.w * share;
      }
      *org = math_offset_ray(p, nl, math_offset_scale(wl_xyz(l.p0), wl_xyz(l.p0) + wl_xyz(l.e1),
                                                      wl_xyz(l.p0) + wl_xyz(l.e2)));
      *dir = d;
      *power = pt_area_le(tris, materials, l.prim, b, wl_xyz(l.radiance) PT_TEX_ARGS) *
               (w * norm);
      return 1;
    }
#endif
#if WL_FEAT_SUN
    case WL_LIGHT_SUN: {
      float3 s = wl_xyz(l.p0);
      float cmax = l.p0.w, w = 1.0f;
      float3 d = -s;
      if (cmax < 1.0f) {
        float3 ds = normalize(math_to_world(sampling_cone(sf, cmax), s));
        d = -ds;
        w = dot(ds, s) * l.n_area.w;
      }
      float tan_t = cmax < 1.0f ? sqrt(fmax(0.0f, 1.0f - cmax * cmax)) / cmax : 0.0f;
      float R = sph.w * (1.0f + tan_t);
      float2 disk = sqrt(sc.x) * sampling_circle(sc.y);
      float3 t, bt;
      math_onb(s, &t, &bt);
      float3 c = wl_xyz(sph) + R * (disk.x * t + disk.y * bt);
      /* start outside everything: 2 scene radii beyond the disk's centre */
      float far = 2.0f * (pp->scene_sphere.w + length(wl_xyz(sph) - wl_xyz(pp->scene_sphere)));
      *org = c + s * far;
      *dir = d;
      *power = wl_xyz(l.radiance) * (w * WL_PI * R * R * norm);
      return sph.w > 0.0f;
    }
#endif
#if WL_FEAT_POINT_LIGHTS
    case WL_LIGHT_POINT: {
      float3 p = wl_xyz(l.p0), to = wl_xyz(sph) - p;
      float dist = length(to), w, cb;
      float3 d;
      if (caustic && dist > sph.w) {
        float cmax = sqrt(fmax(0.0f, 1.0f - wl_sqr(sph.w / dist)));
        d = normalize(math_to_world(sampling_cone(sc, cmax), to / dist));
        w = 2.0f * WL_PI * (1.0f - cmax);
      } else if (caustic && dist > 0.0f &&
                 (cb = math_box_cone(p, to / dist, wl_xyz(pp->target_lo),
                                     wl_xyz(pp->target_hi))) > 0.0f) {
        /* inside the target sphere: uniform in the cone about the box's centre that holds it */
        d = normalize(math_to_world(sampling_cone(sc, cb), to / dist));
        w = 2.0f * WL_PI * (1.0f - cb);
      } else {
        float z = 1.0f - 2.0f * sc.x, rr = sqrt(fmax(0.0f, 1.0f - z * z));
        float2 az = sampling_circle(sc.y);
        d = (float3)(rr * az.x, rr * az.y, z);
        w = 4.0f * WL_PI;
      }
      *org = p;
      *dir = d;
      *power = wl_xyz(l.radiance) * (w * norm);
      return 1;
    }
#endif
    default: (void)org; (void)dir; (void)power; (void)norm; (void)sph; (void)caustic;
      (void)tris; (void)materials; (void)sc; (void)sf;
      return 0;
  }
}

/* Whether the ray o + t d (t >= 0) meets the box [lo, hi] (slab test). A NaN slab (d = 0
 * with o on a face) is ignored by fmin/fmax, so the test only errs towards "meets"; the host
 * pads the box by far more than the rounding of t. */
static inline int ph_ray_meets_box(float3 o, float3 d, float3 lo, float3 hi) {
  float3 inv = 1.0f / d, t0 = (lo - o) * inv, t1 = (hi - o) * inv;
  float3 tn = fmin(t0, t1), tf = fmax(t0, t1);
  float t_near = fmax(fmax(tn.x, tn.y), tn.z), t_far = fmin(fmin(tf.x, tf.y), tf.z);
  return t_near <= t_far && t_far >= 0.0f;
}

/* Caustic map: only photons whose first ray meets the specular objects' box are traced. One
 * that misses it cannot start with a specular bounce, which everything the caustic map stores
 * needs (L S+ D surface photons, and with media the L S (S|D|V)* volume photons), so leaving
 * it out changes nothing but the work: the map of N drawn photons is the same, photon for
 * photon. The host draws as many as the caustic photon count divided by the share that meets
 * the box (measured by a pilot batch), so that about that many are aimed at it. */
static inline int ph_aimed(__constant wl_photon_params *pp, float3 o, float3 d) {
  return pp->map != WL_PMAP_CAUSTIC ||
         ph_ray_meets_box(o, d, wl_xyz(pp->target_lo), wl_xyz(pp->target_hi));
}

/* From: host (a batch: photons [first, first + count) of the map)
 * To:   the ray queue (the photons with nonzero power, aimed at the target for the caustic
 *       map); the others are dropped */
__kernel void ph_emit(__constant wl_frame_params *fp, __constant wl_photon_params *pp,
                      __global const wl_light *lights, __global const float *cdf,
                      __global wl_path *paths, __global uint *q_idx, __global uint *q_count,
                      __global const wl_tri *tris,
                      __global const wl_material *materials PT_TEX_PARAMS) {
  __local uint scratch[4];
  uint i = get_global_id(0), slot, unused;
  int live = 0;
  if (i < pp->count) {
    float3 o, d, pw;
    uint g = pp->first + i, medium = 0u;
    live = fp->num_lights > 0u &&
           ph_emit_one(fp, pp, lights, cdf, g, &o, &d, &pw, &medium, tris,
                       materials PT_TEX_ARGS) &&
           wl_finite3(pw) && wl_max3(pw) > 0.0f && ph_aimed(pp, o, d);
    if (live) { /* only queued paths are read again */
      wl_path p;
      p.org = (float4)(o, 0.0f);
      p.dir = (float4)(d, 0.0f);
      p.beta = (float4)(pw, 0.0f);
      p.radiance = (float4)(0.0f);
      p.t = WL_INF; p.u = 0.0f; p.v = 0.0f; p.prim = PT_MISS;
      p.pixel = g; p.depth = 0u; p.flags = 0u; p.medium = medium;
      paths[i] = p;
    }
  }
  queue_push2(q_count, q_count, live, 0, scratch, &slot, &unused);
  if (live) q_idx[slot] = i;
}

#if WL_HAS_PM_MEDIA
/* Whether a path with flags is in the class L S (S|D|V)*: its first event was a specular
 * bounce. With media and a caustic map, the caustic map's photons (aimed at the specular
 * objects, 10x as many) carry every volume photon of this class: they go on through volume
 * scatterings and diffuse bounces, storing only volume photons after their L S+ D surface
 * photons, so that light entering the water through the waves reaches the volume map from
 * one dense, evenly weighted set of photons. */
static inline int ph_svol_class(uint flags) { return (flags & WL_PPF_SFIRST) != 0u; }

/* Whether map stores a volume photon for a path with flags (WL_PHF_VOLUME, or 0). Every
 * light path but L V (single scattering of direct light: pm_medium_direct in pm_shade.cl)
 * goes into the one volume map exactly once: the class L S (S|D|V)* from the caustic map
 * when there is one, then not from the global map; every other path from the global map.
 * sppm has no volume map. */
static inline uint ph_store_volume(uint map, uint flags) {
  /* L V: straight from the light, the camera paths' next-event estimation has it */
  if (!(flags & (WL_PPF_SPECULAR | WL_PPF_DIFFUSE | WL_PPF_VOLUME))) return 0u;
  int svol = ph_svol_class(flags);
  if (map == WL_PMAP_CAUSTIC) return svol ? WL_PHF_VOLUME : 0u;
  if (map == WL_PMAP_GLOBAL) return (WL_FEAT_CAUSTIC_MAP && svol) ? 0u : WL_PHF_VOLUME;
  return 0u;
}

/* The medium part of a photon's step: free flight in medium m over [0, t_hit) (t_hit = INF
 * on a miss), power *= coll (1 for a grey medium). A real collision stores a volume photon
 * with the power times the albedo (flags WL_PHF_VOLUME, normal bits 0) when the map keeps
 * it, plays the albedo roulette (power * albedo / P on survival) and scatters by HG;
 * returns 1 then (state in *P, *keep / *rec set), 0 when the photon passes to the surface. */
static inline int ph_medium_step(__constant wl_photon_params *pp, wl_medium med, wl_path *P,
                                 float4 r, float r_az, int *go_on, int *keep, wl_photon *rec) {
  float3 dir = wl_xyz(P->dir), beta = wl_xyz(P->beta);
  media_event e = media_sample_distance(med, beta, P->t, r.xy);
  beta *= e.coll;
  P->beta = (float4)(beta, 0.0f);
  if (!e.scattered) return 0;
  float3 x = wl_xyz(P->org) + e.t * dir, alb = media_albedo(med);
  uint vol = ph_store_volume(pp->map, P->flags);
  if (vol) {
    wl_photon v;
    v.pos = (float4)(x, as_float(vol | (min(P->depth, WL_PH_DEPTH_MAX) << WL_PH_DEPTH_SHIFT) |
                                 WL_PH_LEAF));
    v.power = (float4)(beta * alb, as_float(photon_pack_dir(dir)));
    *rec = v;
    *keep = 1;
  }
  *go_on = 0;
  int svol = ph_svol_class(P->flags);
  /* the caustic map follows only its own class */
  int useful = pp->map != WL_PMAP_CAUSTIC || svol;
  if (useful && P->depth + 1u < pp->max_depth && media_rr_scatter(&beta, alb, r.z) &&
      wl_finite3(beta) && wl_max3(beta) > 0.0f) {
    float pdf;
    P->org = (float4)(x, 0.0f);
    P->dir = (float4)(media_hg_sample(dir, med.g, (float2)(r.w, r_az), &pdf), 0.0f);
    P->beta = (float4)(beta, 0.0f);
    P->depth += 1u;
    P->flags |= WL_PPF_VOLUME;
    *go_on = 1;
  }
  return 1;
}
#endif

#if WL_FEAT_LIGHT_MESH /* the caustic map leaves the light mesh's light out (lm_covers) */
#include "shared/lightmesh.h"
#define PH_LM_PARAM , __global const uint *lm_tri_recv
#else
#define PH_LM_PARAM
#endif
/* With photon beams, ph_interact also appends every photon segment in a scattering medium to
 * the pass's beam store (kernels/beams.cl beam_emit). */
#if WL_FEAT_BEAMS
#define PH_BEAM_PARAMS                                                                       \
  , __constant wl_beam_params *bp, __global wl_beam *beam_store, __global uint *beam_keys,  \
      __global uint *beam_count
#else
#define PH_BEAM_PARAMS
#endif

/* Whether map stores a photon of path flags at a diffuse vertex, and its WL_PHF_* type. */
static inline uint ph_store_type(uint map, uint flags) {
  uint type = (flags & (WL_PPF_DIFFUSE | WL_PPF_VOLUME)) ? WL_PHF_INDIRECT
            : (flags & WL_PPF_SPECULAR) ? WL_PHF_CAUSTIC : WL_PHF_DIRECT;
  if (map == WL_PMAP_CAUSTIC && type != WL_PHF_CAUSTIC) return 0u;
  if (map == WL_PMAP_SPPM && type == WL_PHF_DIRECT) return 0u;
  return type;
}

/* From: the ray queue (hit records filled by pt_intersect)
 * To:   the next ray queue (the photon goes on), and/or the staging store (at most one photon
 *       a bounce, at slot k * count + path); or terminated */
__kernel void ph_interact(__constant wl_frame_params *fp, __constant wl_photon_params *pp,
                          __global const wl_tri *tris, __global const float4 *pos,
                          __global const float4 *nrm, __global const wl_material *materials,
                          __global wl_path *paths, __global const uint *q_idx,
                          __global const uint *q_count, __global uint *next_idx,
                          __global uint *next_count, __global wl_photon *staging,
                          __global uint *nstored PH_BEAM_PARAMS PH_LM_PARAM PT_MED_PARAMS PT_TEX_PARAMS) {
  __local uint scratch[4];
  uint i = get_global_id(0), pi = 0u, slot_next, unused;
  int go_on = 0, keep = 0;
  wl_photon rec;
  if (i < *q_count) {
    pi = q_idx[i];
    pt_prefetch_hits(paths, q_idx, i, *q_count, tris, pos, nrm);
    wl_path P = paths[pi];
    int in_medium = 0;
#if WL_HAS_PM_MEDIA
    if (P.medium != 0u) {
#if WL_FEAT_BEAMS
      beam_emit(bp, &P, media[P.medium], beam_store, beam_keys, beam_count);
#endif
      uint mkey = rng_hash(pp->seed ^ (0x85ebca6bu * (pp->map + 1u)));
      float4 rm = rng_u4(P.pixel, pp->pass, mkey, 2u * P.depth);
      float r_az = rng_u4(P.pixel, pp->pass, mkey, 2u * P.depth + 1u).x;
      in_medium = ph_medium_step(pp, media[P.medium], &P, rm, r_az, &go_on, &keep, &rec);
      if (in_medium && go_on) paths[pi] = P;
    }
#endif
    /* A caustic-map photon that meets a lambert or emitter surface before any specular
     * bounce (L D) stores nothing and ends there: ph_store_type gives no caustic type and
     * its next bounce would be diffuse (or none), outside the map's class also with media.
     * Most of the photons that miss the specular objects' bounds end so: skip the surface. */
    int dead = 0;
    if (!in_medium && P.prim != PT_MISS && pp->map == WL_PMAP_CAUSTIC &&
        !(P.flags & WL_PPF_SPECULAR)) {
      uint mt = materials[tris[P.prim].mat].type;
      dead = mt == WL_MAT_LAMBERT || mt == WL_MAT_EMITTER;
    }
    if (!in_medium && !dead && P.prim != PT_MISS) {
      pt_surface_t sf = pt_surface(tris, pos, nrm, &P PT_TEX_ARGS);
      float3 x = sf.x, ng = sf.ng, n = sf.n;
      float3 dir = wl_xyz(P.dir), beta = wl_xyz(P.beta);
      wl_material mat = pt_material_at(materials, &sf PT_TEX_ARGS);
      if (pm_diffuse_prob(&mat) > 0.0f) {
        uint type = ph_store_type(pp->map, P.flags);
#if WL_FEAT_LIGHT_MESH
        if (pp->map == WL_PMAP_CAUSTIC && lm_covers(lm_tri_recv, P.prim, P.depth, P.flags))
          type = 0u;
#endif
        if (type) {
          uint pick = (rng_hash(P.pixel * 0x9e3779b1u + P.depth) & 3u) == 0u ? WL_PHF_IRR_PICK : 0u;
          rec = photon_make(x, beta, dir, type | pick, dot(dir, n) < 0.0f ? n : -n, P.depth);
          keep = 1;
        }
      }
      /* a caustic-map photon at a lambert surface has stored all it can: its next bounce is
       * diffuse, outside the map's class (with media it may still join the volume class) */
#if WL_HAS_PM_MEDIA
      int ends = mat.type == WL_MAT_EMITTER;
#else
      int ends = mat.type == WL_MAT_EMITTER ||
                 (pp->map == WL_PMAP_CAUSTIC && mat.type == WL_MAT_LAMBERT);
#endif
      uint key = rng_hash(pp->seed ^ (0x9e3779b9u * (pp->map + 1u)));
      float4 r = ends ? (float4)(0.0f) : rng_u4(P.pixel, pp->pass, key, 2u + P.depth);
      bsdf_sample_t bs;
      if (!ends && P.depth + 1u < pp->max_depth &&
          bsdf_sample(&mat, n, -dir, r.xyz, 1, &bs) && dot(bs.wi, ng) * dot(bs.wi, n) > 0.0f) {
        uint flags = P.flags | ((bs.lobe & WL_LOBE_DIFFUSE) ? WL_PPF_DIFFUSE : WL_PPF_SPECULAR);
        if (P.depth == 0u && !(bs.lobe & WL_LOBE_DIFFUSE)) flags |= WL_PPF_SFIRST;
#if WL_FEAT_LIGHT_MESH
        if (P.depth == 0u && mat.type == WL_MAT_DIELECTRIC && (bs.lobe & WL_LOBE_TRANSMIT))
          flags |= WL_PPF_LM;
#endif
        float q = fmin(wl_max3(bs.weight), 1.0f);
        int useful = !(pp->map == WL_PMAP_CAUSTIC && (flags & WL_PPF_DIFFUSE));
#if WL_HAS_PM_MEDIA
        useful |= ph_svol_class(flags); /* it may still scatter in a medium */
#endif
        if (useful && r.w < q) {
          beta *= bs.weight / q;
          if (wl_finite3(beta) && wl_max3(beta) > 0.0f) {
            P.org = (float4)(math_offset_ray(x, dot(bs.wi, ng) > 0.0f ? ng : -ng, sf.oscale),
                             0.0f);
            P.dir = (float4)(bs.wi, 0.0f);
            P.beta = (float4)(beta, 0.0f);
            P.depth += 1u;
            P.flags = flags;
#if WL_HAS_PM_MEDIA
            P.medium = pt_medium_after(&mat, n, -dir, bs.wi, P.medium);
#endif
            paths[pi] = P;
            go_on = 1;
          }
        }
      }
    }
  }
  queue_push2(next_count, next_count, go_on, 0, scratch, &slot_next, &unused);
  if (go_on) next_idx[slot_next] = pi;
  if (keep) { /* a path stages at most one photon a bounce, < max_depth = stride in all */
    uint k = nstored[pi];
    if (k < pp->stride) {
      staging[k * pp->count + pi] = rec;
      nstored[pi] = k + 1u;
    }
  }
  (void)fp;
}

