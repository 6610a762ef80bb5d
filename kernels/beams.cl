/* beams.cl: photon beams in the renderer's program (part of path_trace.cl when
 * WL_FEAT_BEAMS: sppm in a scene with a scattering medium). The estimator and the BVH walk
 * are shared/beams.h; the host side (the store's read-back, radii, the tree) host/beam_pass.c;
 * docs/media.md, "Photon beams".
 *
 *  beam_emit          the photon tracer's side (ph_interact, photon_trace.cl): every photon
 *                     segment in a scattering medium becomes a beam, appended to the pass's
 *                     store with its key (photon index, depth), from which the host restores
 *                     the photons' order, so the beams are the same on every run
 *  pm_segment_beams   the camera's side (pm_shade_path, pm_shade.cl): the beams' in-scattered
 *                     radiance along a camera segment in a medium */

#define BEAM_TR_FLOOR 11.512925f /* -ln 1e-5: a beam ends where its least attenuated channel
                                    keeps 1e-5 of its power */

/* Length of the beam of a segment [0, t_hit) in a medium of extinction st (t_hit = INF on a
 * miss): t_hit, or where e^{-st t} of the least attenuated channel is 1e-5; 0 in a medium
 * with no extinction (it cannot scatter either). */
static inline float beam_length(float3 st, float t_hit) {
  float3 pos = select(st, (float3)(INFINITY), st <= (float3)(0.0f));
  float smin = fmin(pos.x, fmin(pos.y, pos.z));
  return isfinite(smin) ? fmin(t_hit, BEAM_TR_FLOOR / smin) : 0.0f;
}

/* The segment of photon path P in medium med (from P.org along P.dir to its hit P.t) as a
 * beam with P's power at its start, radius 0 (the host sets it), when the medium scatters and
 * the path's class is the beams' (every class but L V, straight from the light, unless
 * WL_BEAMP_DIRECT: next-event estimation has it). Called before the collision is sampled:
 * the beam carries the segment's transmittance itself. */
static inline void beam_emit(__constant wl_beam_params *bp, const wl_path *P, wl_medium med,
                             __global wl_beam *store, __global uint *keys,
                             __global uint *count) {
  if (!(wl_max3(media_sigma_s(med)) > 0.0f)) return;
  if (!(P->flags & (WL_PPF_SPECULAR | WL_PPF_DIFFUSE | WL_PPF_VOLUME)) &&
      !(bp->flags & WL_BEAMP_DIRECT))
    return;
  float3 beta = wl_xyz(P->beta);
  float len = beam_length(media_sigma_t(med), P->t);
  if (!(wl_max3(beta) > 0.0f) || !wl_finite3(beta) || !(len > 0.0f)) return;
  uint slot = atomic_inc(count);
  if (slot >= bp->cap) return; /* the host sees the count and fails the render */
  uint depth = min(P->depth, WL_BEAM_DEPTH_MASK);
  uint bits = (P->medium & WL_BEAM_MEDIUM_MASK) | (depth << WL_BEAM_DEPTH_SHIFT);
  wl_beam b;
  b.org_len = (float4)(wl_xyz(P->org), len);
  b.dir_r = (float4)(wl_xyz(P->dir), 0.0f);
  b.power = (float4)(beta, as_float(bits));
  store[slot] = b;
  keys[2u * slot] = P->pixel;
  keys[2u * slot + 1u] = P->depth;
}

/* The beams' in-scattered radiance along camera path P's segment in medium med, to its hit
 * (on a miss, to where its least attenuated channel keeps 1e-5), from the beams its depth may
 * read (< max_depth - depth). */
static inline float3 pm_segment_beams(__constant wl_frame_params *fp,
                                      __constant wl_beam_params *bp,
                                      __global const wl_beam *beams,
                                      __global const wl_bvh4_node *beam_nodes, const wl_path *P,
                                      wl_medium med) {
  uint used;
  /* no beam reaches past the hit, and none counts where the camera's own transmittance is
   * below 1e-5 in every channel (beam_length's rule) */
  float s1 = beam_length(media_sigma_t(med), P->t);
  return beams_gather(beam_nodes, beams, bp->count, wl_xyz(P->org), wl_xyz(P->dir), s1,
                      P->medium, fp->max_depth - P->depth, med,
                      (bp->flags & WL_BEAMP_BIWEIGHT) != 0u, &used);
}
