/* volume.h: radiance estimates over a volume photon map (OpenCL C 1.2, device only; included
 * by path_trace.cl under #if WL_HAS_PM_MEDIA, tested by tests/test_volume.c through
 * kernels/tests/volume_test.cl).
 *
 * Photons (wl_types.h, WL_PHF_VOLUME): stored at real collisions in a homogeneous medium;
 * power.xyz = flux dPhi (W) already times the albedo, power.w = the packed direction the photon
 * was travelling (photon_dir). The map is the heap kd-tree of kdtree.h, queried with a flag
 * mask (normally WL_PHF_VOLUME; the mask's axis bits 0-1 are ignored, as in kd_knn).
 *
 * The quantity. For photons in a region of volume V around x,
 *   L_s(x, w) = sigma_s int p(w', w) L(x, w') dw'  ~=  sum_p p(theta_p) dPhi_p / V
 * is the in-scattered radiance per metre (W m^-2 sr^-1 m^-1): the light that a path along w
 * gains per metre. p is Henyey-Greenstein with mean cosine g (media_hg_eval_dir) and theta_p
 * the angle between the photon's propagation direction and w. A camera ray o + t d (d unit,
 * away from the camera) receives the light that propagates along -d, so w = -d:
 * p(theta_p) = media_hg_eval_dir(photon_dir, -d, g). Over a segment [t0, t1] of the ray the
 * radiance added at o is
 *   L_in = int_t0^t1 Tr(t) L_s(o + t d, -d) dt,   Tr(t) = e^{-sigma_t t} per channel
 * (sigma_t = 0 in a channel: Tr = 1; Tr is from o, so t0 < 0 gives Tr > 1 behind o).
 *
 * Estimators:
 *  - vol_point (Jensen): L_s at x from the k nearest photons, r^2 = the k-th squared distance
 *    (max_r2 when fewer are within max_r2): sum p dPhi / (4/3 pi r^3). Its expectation on a
 *    Poisson cloud of density lambda is k/(k-1) lambda p dPhi (the k-NN bias). 0 when no
 *    photon is found, when r^2 = 0 (k photons exactly at x: no volume) and when the volume is
 *    so small that 1/V is not finite; max_r2 = INF with fewer than k photons gives 0 (the
 *    sphere is the whole space).
 *  - vol_march (Jensen's ray marching): `steps` stratified points t_i = t0 + (i + jitter)
 *    (t1 - t0)/steps (clamped to t1), L_in ~= sum_i Tr(t_i) vol_point(o + t_i d) (t1 - t0)/steps.
 *    0 when steps = 0, t1 <= t0 or t1 - t0 is not finite.
 *  - vol_beam (Jarosz, Zwicker & Jensen 2008, "The beam radiance estimate for volumetric
 *    photon mapping"), fixed radius r: every photon whose distance to the ray's line is
 *    s <= r and whose projection t_p = dot(p - o, d) lies in [t0, t1] contributes
 *      Tr(t_p) p(theta_p) dPhi_p K(s),   K = 1 / (pi r^2) (box)
 *    or Silverman's 2D biweight K = (3/pi) (1 - s^2/r^2)^2 / r^2 (vol_beam_k, biweight != 0).
 *    Both kernels integrate to 1 over the disk, so the estimate is L_in with the photon
 *    density blurred across the beam: each photon's flux is smeared over the cross-section
 *    pi r^2 instead of a volume. 0 when t1 <= t0, r <= 0, n = 0 or 1/(pi r^2) is not
 *    finite or 0. t1 = +INF is taken as 1e30 (every photon ahead of t0), t0 = -INF as -1e30.
 *
 * Beam traversal and its culling argument. The segment is cut into P pieces of equal length
 * (P = ceil((t1 - t0) / (8 r)), at most VOL_BEAM_MAX_PIECES): piece i owns the photons with
 * t_p in [t_i, t_{i+1}) (the last one also t_p = t1), with the boundaries t_i computed once
 * from the same expression for both neighbours, so every photon is counted at most once
 * whatever the rounding. Each piece is one depth-first walk of the tree (explicit stack, one
 * entry per level: KD_STACK). A photon of the piece within r of the line lies in the box
 * spanned by the piece's end points grown by r on every axis. A node's left subtree holds
 * only coordinates <= its split value s on its axis a and the right subtree only >= s (the
 * heap invariant of kdtree.h), so the left subtree is entered only if box_min[a] <= s and the
 * right one only if box_max[a] >= s: no photon that the estimate accepts is culled. The box
 * is grown by 16 float ulps of its coordinates besides r, so rounding in the photon test
 * (which works relative to the piece's start point) cannot accept a photon that the box
 * culled. Pieces of <= 8 r keep the box within a few times the volume of the cylinder (an
 * axis-aligned piece: 10 r x 2r x 2r against 8 pi r^3). The cap of 64 pieces bounds the work
 * of very long segments (a 1e6 m ray through a 1 m cloud): beyond 512 r the pieces grow, the
 * boxes get looser and the walk visits more nodes, but the result is the same. The renderer
 * should end the segment at the medium's far surface.
 *
 * Accuracy (float): t_p is computed from o as dot(p - o, d); the distance to the line from
 * the piece's start point A = o + t_i d, so its rounding is a few ulps of |A| and of the
 * piece length, not of |p - o|. Photons within that of the radius or of t0/t1 may go either
 * way (tests/test_volume.c derives its bands from this).
 */
#ifndef WL_VOLUME_H
#define WL_VOLUME_H
#include "shared/wl_types.h"
#include "shared/photon.h"
#include "shared/kdtree.h"
#include "shared/media.h"

#define VOL_BEAM_PIECE 8.0f       /* piece length in radii */
#define VOL_BEAM_MAX_PIECES 64u   /* pieces of one segment at most (then they grow) */
#define VOL_T_MAX 1e30f           /* t1 = +INF becomes this, t0 = -INF its negative */
#define VOL_BOX_ULPS 9.5367431640625e-7f /* 16 float ulps (2^-20): box growth per coordinate */

/* Start of piece i of np on [t0, t1] (i = np: t1). Monotone in i, never beyond t1; the
 * boundary between pieces i-1 and i is this one value for both. */
static inline float vol_piece_t(float t0, float t1, float len, uint i, uint np) {
  return i >= np ? t1 : fmin(t0 + (float)i * len, t1);
}

/* One piece [ta, tb) (closed: [ta, tb]) of the beam estimate: adds the photons' terms to *sum
 * (summed per piece first: shorter float sums), returns their count. r2 = r^2, kb = the box
 * kernel 1/(pi r^2) or the biweight's 3/(pi r^2). */
static inline uint vol_beam_piece(__global const wl_photon *ph, uint n, float3 o, float3 d,
                                  float ta, float tb, int closed, float r, float r2, float kb,
                                  float3 sigma_t, float g, uint mask, int biweight,
                                  float3 *sum) {
  float3 a = o + ta * d, b = o + tb * d;
  float3 am = fmax(fabs(a), fabs(b));
  float grow = r + VOL_BOX_ULPS * (r + fmax(am.x, fmax(am.y, am.z)) + fabs(ta) + fabs(tb));
  float3 lo = fmin(a, b) - grow, hi = fmax(a, b) + grow;
  float3 wo = -d;
  float3 acc = (float3)(0.0f);
  uint cnt = 0u;
  uint st[KD_STACK];
  int sp = 0;
  uint node = 0u;
  for (;;) {
    while (node < n) {
      float4 p = ph[node].pos;
      uint bits = as_uint(p.w);
      if (kd_type_ok(bits, mask)) {
        float tp = dot(p.xyz - o, d);
        if (tp >= ta && (tp < tb || (closed && tp <= tb))) {
          float3 w = (p.xyz - a) - (tp - ta) * d; /* perpendicular offset from the line */
          float s2 = dot(w, w);
          if (s2 <= r2) {
            float4 pw = ph[node].power;
            float k = kb;
            if (biweight) {
              float x = 1.0f - s2 / r2;
              k *= x * x;
            }
            float f = media_hg_eval_dir(photon_unpack_dir(as_uint(pw.w)), wo, g) * k;
            acc += media_tr_sigma(sigma_t, tp) * (f * pw.xyz);
            ++cnt;
          }
        }
      }
      uint ax = bits & WL_PH_AXIS_MASK;
      if (ax == WL_PH_LEAF) break;
      float s = ax == 0u ? p.x : (ax == 1u ? p.y : p.z);
      float bl = ax == 0u ? lo.x : (ax == 1u ? lo.y : lo.z);
      float bh = ax == 0u ? hi.x : (ax == 1u ? hi.y : hi.z);
      uint left = 2u * node + 1u, right = left + 1u; /* left < n: the node has a child */
      int go_l = bl <= s, go_r = bh >= s && right < n;
      if (go_l) {
        st[sp] = right; /* sp < tree depth <= KD_STACK */
        sp += go_r;
        node = left;
      } else if (go_r) {
        node = right;
      } else {
        break;
      }
    }
    if (sp == 0) break;
    node = st[--sp];
  }
  *sum += acc;
  return cnt;
}

/* The beam estimate (header) with the number of photons it used in *count. */
static inline float3 vol_beam_full(__global const wl_photon *ph, uint n, float3 o, float3 d,
                                   float t0, float t1, float r, float3 sigma_t, float g,
                                   uint mask, int biweight, uint *count) {
  float3 sum = (float3)(0.0f);
  *count = 0u;
  t0 = fmax(t0, -VOL_T_MAX);
  t1 = fmin(t1, VOL_T_MAX);
  if (n == 0u || !(t1 > t0) || !(r > 0.0f)) return sum;
  float r2 = r * r;
  float kb = (biweight ? 3.0f : 1.0f) / (WL_PI * r2);
  if (!(kb > 0.0f) || !isfinite(kb)) return sum; /* r below ~1e-19 m or above ~1e19 m */
  mask &= ~WL_PH_AXIS_MASK;
  float span = t1 - t0;
  float want = ceil(span / (VOL_BEAM_PIECE * r)); /* may be +INF for a tiny r: capped */
  uint np = (uint)clamp(want, 1.0f, (float)VOL_BEAM_MAX_PIECES);
  float len = span / (float)np;
  uint cnt = 0u;
  float ta = t0;
  for (uint i = 0u; i < np; ++i) {
    float tb = vol_piece_t(t0, t1, len, i + 1u, np);
    cnt += vol_beam_piece(ph, n, o, d, ta, tb, i + 1u == np, r, r2, kb, sigma_t, g, mask,
                          biweight, &sum);
    ta = tb;
  }
  *count = cnt;
  return sum;
}

/* Beam radiance estimate, box (biweight = 0) or biweight kernel: see the header. */
static inline float3 vol_beam_k(__global const wl_photon *ph, uint n, float3 o, float3 d,
                                float t0, float t1, float r, float3 sigma_t, float g, uint mask,
                                int biweight) {
  uint c;
  return vol_beam_full(ph, n, o, d, t0, t1, r, sigma_t, g, mask, biweight, &c);
}

static inline float3 vol_beam(__global const wl_photon *ph, uint n, float3 o, float3 d,
                              float t0, float t1, float r, float3 sigma_t, float g, uint mask) {
  return vol_beam_k(ph, n, o, d, t0, t1, r, sigma_t, g, mask, 0);
}

/* The point estimate (header) with the photon count m in *count and the radius^2 used in *r2
 * (the k-th squared distance, or max_r2 when m < k). */
static inline float3 vol_point_full(__global const wl_photon *ph, uint n, float3 x, float3 d,
                                    int k, float max_r2, float g, uint mask, uint *count,
                                    float *r2) {
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K];
  float rr;
  int m = kd_knn(ph, n, x, (float3)(0.0f), 0.0f, max_r2, mask, k, idx, d2, &rr);
  float3 sum = (float3)(0.0f);
  *count = (uint)max(m, 0);
  *r2 = rr;
  if (m <= 0) return sum;
  float3 wo = -d;
  for (int j = 0; j < m; ++j) {
    float4 pw = ph[idx[j]].power;
    sum += media_hg_eval_dir(photon_unpack_dir(as_uint(pw.w)), wo, g) * pw.xyz;
  }
  float inv = 1.0f / ((4.0f / 3.0f) * WL_PI * rr * sqrt(rr));
  return isfinite(inv) ? sum * inv : (float3)(0.0f);
}

static inline float3 vol_point(__global const wl_photon *ph, uint n, float3 x, float3 d, int k,
                               float max_r2, float g, uint mask) {
  uint c;
  float r2;
  return vol_point_full(ph, n, x, d, k, max_r2, g, mask, &c, &r2);
}

/* Ray-marched in-scattering over [t0, t1] (header). */
static inline float3 vol_march(__global const wl_photon *ph, uint n, float3 o, float3 d,
                               float t0, float t1, uint steps, float jitter, int k,
                               float max_r2, float3 sigma_t, float g, uint mask) {
  float3 sum = (float3)(0.0f);
  float span = t1 - t0;
  if (steps == 0u || !(span > 0.0f) || !isfinite(span)) return sum;
  float dt = span / (float)steps;
  for (uint i = 0u; i < steps; ++i) {
    float t = fmin(t0 + ((float)i + jitter) * dt, t1);
    sum += media_tr_sigma(sigma_t, t) * vol_point(ph, n, o + t * d, d, k, max_r2, g, mask);
  }
  return sum * dt;
}

#endif
