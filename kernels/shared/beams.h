/* beams.h: the beam x beam estimate of in-scattered radiance from photon beams (OpenCL C 1.2,
 * device only; included by path_trace.cl under #if WL_FEAT_BEAMS, tested by tests/test_beams.c
 * through kernels/tests/beams_test.cl). The beams and their records: shared/wl_beam_types.h;
 * the host side (tracing, radii, BVH): host/beams.c; docs/media.md, "Photon beams".
 *
 * The quantity (Jarosz, Nowrouzezahrai, Sadeghi, Jensen 2011, "A comprehensive theory of
 * volumetric radiance estimation using photon points and beams", the "Beam x Beam 1D"
 * estimator; Jarosz, Nowrouzezahrai, Thomas, Sloan, Zwicker 2011, "Progressive photon
 * beams"). A photon beam is a straight piece of a photon path in a medium: it starts at a
 * with flux Phi, runs along the unit direction w for a length l, and the flux at a + t w is
 * Phi e^{-sigma_t t} (the beam is "long": it carries the transmittance, and the photon's
 * collisions are sampled separately). As radiance, a beam is a delta across its line. A camera
 * segment o + s d, s in [0, s1] (d unit, away from the camera) gains
 *   L = int_0^s1 e^{-sigma_t s} sigma_s int p(w', -d) L(o + s d, w') dw' ds,
 * and a beam's share of it, with its delta across the line blurred over a 1-D kernel k_r of
 * the distance u between the two lines, is
 *   k_r(u) / sin(theta) sigma_s p(w -> -d) Phi e^{-sigma_t (t_b + s_c)},
 * theta the angle between d and w, s_c and t_b the parameters of the lines' closest points,
 * counted only when 0 <= s_c <= s1 and 0 <= t_b <= l. (The camera line crosses the plane
 * perpendicular to the beam with speed sin theta, so the 2-D delta integrates along it to
 * delta(u) / sin theta.) k_r integrates to 1 over u: the box 1/(2r) for |u| < r, or the
 * biweight (15/16) (1 - u^2/r^2)^2 / r. p is Henyey-Greenstein between the propagation
 * directions (media_hg_eval_dir: the beam's w in, the light towards the camera -d out).
 *
 * Rules: a beam with org_len.w < 0 is padding and counts nothing; a beam counts only when its
 * medium is the segment's (power.w bits) and its depth is below the segment's limit. Pairs
 * closer than BEAM_MIN_SIN to parallel (sin theta < 1e-5) count nothing: 1/sin theta is
 * unbounded there. That leaves out the beams within 1e-5 rad of the camera ray's line: about
 * 1e-5 * 2 / pi of the light for isotropic beam directions, and for a phase function peaked
 * within 1 - |g| of the forward direction about (1e-5 / (1 - |g|))^2 of it (1e-4 at
 * g = 0.999). s1 may be +INF (an unbounded segment); l must be finite.
 *
 * Accuracy (float): n = d x w is formed as d x (w -+ d), exact differences for nearly
 * (anti)parallel unit vectors, so sin theta carries a few ulps of relative error at any angle;
 * u = (a - o) . n / |n| a few ulps of |a - o|, s_c and t_b a few ulps of |a - o| / sin theta
 * (plus their own size's). Beams within that of the radius or of the segments' ends may go
 * either way (tests/test_beams.c derives its bands from this).
 */
#ifndef WL_BEAMS_H
#define WL_BEAMS_H
#include "shared/wl_types.h"
#include "shared/wl_beam_types.h"
#include "shared/media.h"
#include "shared/bvh.h"

#define BEAM_MIN_SIN 1e-5f

static inline uint beam_medium(float4 power) { return as_uint(power.w) & WL_BEAM_MEDIUM_MASK; }
static inline uint beam_depth(float4 power) {
  return (as_uint(power.w) >> WL_BEAM_DEPTH_SHIFT) & WL_BEAM_DEPTH_MASK;
}

/* The 1-D kernel k_r(u) (integral 1 over u), 0 for |u| >= r. */
static inline float beam_kernel(float u, float r, int biweight) {
  float x = u / r;
  if (!(fabs(x) < 1.0f)) return 0.0f;
  if (!biweight) return 0.5f / r;
  float y = 1.0f - x * x;
  return (0.9375f / r) * y * y;
}

/* One beam's term for the segment o + s d, s in [0, s1], without sigma_s (the caller's
 * medium factor): k_r(u) / sin theta p Phi e^{-sigma_t (t_b + s_c)}; 0 when it does not
 * count (header). *hit += 1 when it counts (inside the kernel's support). */
static inline float3 beam_term(float4 org_len, float4 dir_r, float4 power, float3 o, float3 d,
                               float s1, float3 sigma_t, float g, int biweight, uint *hit) {
  float3 w = wl_xyz(dir_r), delta = wl_xyz(org_len) - o;
  /* n = d x w as d x (w -+ d): for nearly (anti)parallel unit vectors w -+ d is exact
   * (Sterbenz), so n keeps a few ulps of relative accuracy however small it is */
  float3 n = cross(d, dot(d, w) >= 0.0f ? w - d : w + d);
  float n2 = dot(n, n);
  if (!(n2 >= BEAM_MIN_SIN * BEAM_MIN_SIN) || !(org_len.w >= 0.0f)) return (float3)(0.0f);
  float inv_n2 = 1.0f / n2;
  /* the closest points: s_c = (delta x w) . n / |n|^2 = delta . (w x n) / |n|^2 (w x n is
   * accurate with n), and t_b likewise */
  float sc = dot(delta, cross(w, n)) * inv_n2; /* along the camera segment */
  float tb = dot(delta, cross(d, n)) * inv_n2; /* along the beam */
  if (!(sc >= 0.0f && sc <= s1 && tb >= 0.0f && tb <= org_len.w)) return (float3)(0.0f);
  float sin_t = sqrt(n2);
  float k = beam_kernel(dot(delta, n) / sin_t, dir_r.w, biweight);
  if (k == 0.0f) return (float3)(0.0f);
  *hit += 1u;
  float f = k / sin_t * media_hg_eval_dir(w, -d, g);
  return media_tr_sigma(sigma_t, tb + sc) * (f * wl_xyz(power));
}

/* Whether the beam with these bits is read by a segment in medium `medium` whose vertex may
 * read beams of depth < depth_lim. */
static inline int beam_selected(float4 power, uint medium, uint depth_lim) {
  return beam_medium(power) == medium && beam_depth(power) < depth_lim;
}

/* The estimate over all n beams in a plain array, one after the other (tests and references):
 * sigma_s times the sum of the selected beams' terms; *used counts the beams that count. */
static inline float3 beams_sum_all(__global const wl_beam *beams, uint n, float3 o, float3 d,
                                   float s1, uint medium, uint depth_lim, wl_medium med,
                                   int biweight, uint *used) {
  float3 sum = (float3)(0.0f), st = media_sigma_t(med);
  uint cnt = 0u;
  for (uint i = 0u; i < n; ++i) {
    float4 pw = beams[i].power;
    if (!beam_selected(pw, medium, depth_lim)) continue;
    sum += beam_term(beams[i].org_len, beams[i].dir_r, pw, o, d, s1, st, med.g, biweight, &cnt);
  }
  *used = cnt;
  return media_sigma_s(med) * sum;
}

/* The estimate over the beams' BVH (host/beams.c wl_beam_tree: the BVH4 of host/bvh.c over
 * the beams' padded cylinder boxes, the beams in its leaves' order, 4 a packet). A beam that
 * counts has its closest point within r of a point of the segment [0, s1], so the segment
 * passes through the beam's box, hence through every box above it: the walk enters every child
 * whose box the segment meets (bvh_node_test, padded), in any order (the sum does not need
 * the nearest first), and the result is beams_sum_all's up to the order of the float sum.
 * The stack holds 3 entries a level, which the builder's depth bound allows for. */
static inline float3 beams_gather(__global const wl_bvh4_node *nodes,
                                  __global const wl_beam *beams, uint count, float3 o, float3 d,
                                  float s1, uint medium, uint depth_lim, wl_medium med,
                                  int biweight, uint *used) {
  float3 sum = (float3)(0.0f), st = media_sigma_t(med);
  uint cnt = 0u;
  *used = 0u;
  if (count == 0u || !(s1 >= 0.0f)) return sum;
  bvh_ray r;
  bvh_ray_setup(&r, o, d);
  int stack[WL_BVH_STACK];
  int sp = 0, cur = 0;
  for (;;) {
    int next = WL_BVH_EMPTY;
    if (cur >= 0) {
      float4 lo4;
      int bits = bvh_mask_bits(
          bvh_node_test(&r, (__global const float4 *)(nodes + cur), s1, &lo4));
      int4 ch = nodes[cur].child;
      int c[4] = {ch.x, ch.y, ch.z, ch.w};
      for (int k = 0; k < 4; ++k) {
        if (!((bits >> k) & 1)) continue;
        if (next == WL_BVH_EMPTY) next = c[k];
        else stack[sp++] = c[k];
      }
    } else if (cur != WL_BVH_EMPTY) {
      uint enc = ~(uint)cur;
      uint first = 4u * (enc >> WL_BVH_LEAF_SHIFT);
      uint end = first + 4u * ((enc & ((1u << WL_BVH_LEAF_SHIFT) - 1u)) + 1u);
      for (uint i = first; i < end && i < count; ++i) {
        float4 pw = beams[i].power;
        if (!beam_selected(pw, medium, depth_lim)) continue;
        sum += beam_term(beams[i].org_len, beams[i].dir_r, pw, o, d, s1, st, med.g, biweight,
                         &cnt);
      }
    }
    if (next != WL_BVH_EMPTY) {
      cur = next;
      continue;
    }
    if (sp == 0) break;
    cur = stack[--sp];
  }
  *used = cnt;
  return media_sigma_s(med) * sum;
}

#endif
