/* precompute.cl: pm's precompute for the sample-point estimate: after a map's kd-tree is
 * built, every photon gets its own squared k-NN radius, from which the host makes the reach
 * boxes that pm_splat (shared/pm.h) reads; the photons ph_interact marked WL_PHF_IRR_PICK
 * (1 in 4) also get the k-NN irradiance estimate at their position (checked by
 * tests/test_pm.c; the renderer no longer reads it). Part of path_trace.cl (photons on) and
 * of kernels/tests/pm_test.cl. */
#include "shared/wl_config.h"
#include "shared/wl_types.h"
#include "shared/photon.h"
#include "shared/kdtree.h"
#include "shared/pm.h"

/* Photon p (node i of the map) with the irradiance E (NaN or inf: 0) in its power and the
 * WL_PHF_IRR flag, as pm_precompute writes it. */
static inline void pm_put_irr(__global wl_photon *irr, uint i, wl_photon p, float3 E) {
  p.power = (float4)(wl_finite3(E) ? E : (float3)(0.0f), p.power.w);
  p.pos.w = as_float(as_uint(p.pos.w) | WL_PHF_IRR);
  irr[i] = p;
}

/* The guess at the k-th neighbour's r^2 for queries among c photons of `mask` within the
 * bounds [lo, hi]: WL_PM_PRE_GEO times the r^2 of a disc that would hold k of them if they
 * spread evenly over the box's two largest extents (photons lie on surfaces); NaN when there
 * is nothing to go by. */
static inline float pm_pre_guess(float3 lo, float3 hi, uint c, int k) {
  float3 e = hi - lo;
  float e1 = fmax(e.x, fmax(e.y, e.z)), e3 = fmin(e.x, fmin(e.y, e.z));
  float area = e1 * (e.x + e.y + e.z - e1 - e3); /* the largest times the middle one */
  return c > 0u && area > 0.0f ? WL_PM_PRE_GEO * (float)k * area / (WL_PI * (float)c) : NAN;
}

/* rad[i].x = the squared distance of the k-th nearest photon of `mask` (the photon itself
 * included, on its side, max_r2 when fewer are found) for every photon of `mask`, 0 for the
 * others (rad[i].y = 0). irr[i] = ph[i]; the photons marked WL_PHF_IRR_PICK at tracing
 * (1 in 4) get the irradiance estimate of the photons of `mask` at their position, on their
 * side, in power, and the WL_PHF_IRR flag. The tree order is kept. The radii and estimates
 * are kd_knn's and pm_irradiance's, up to which of the photons tied at the k-th distance
 * count and the order of the sum.
 *
 * Work-items [0, 2^sub_level) each take the subtree of one node of level sub_level (the host
 * picks it so that the subtrees have WL_PM_PRE_SUB levels, at most 63 photons, each a query)
 * and answer its queries as one batch (kd_batch_collect, kd_batch_knn): the
 * candidates within R of the queries' box, R^2 = pm_pre_guess from the subtree's own photons
 * (clamped to max_r2), or WL_PM_PRE_SHRINK times that when the list would overflow; a pick
 * the list does not hold searches the tree (docs/performance.md: how often, and what the
 * batches save over one kd_knn_hint search a pick). The work-items after those take the
 * 2^sub_level - 1 nodes above the subtrees, WL_PM_PRE_RUN in heap order each, where
 * neighbours in a level are neighbours in space: each search guesses WL_PM_PRE_HINT times
 * the last one's r^2 (kd_knn_hint; none after an estimate of fewer than k photons).
 * From: a built kd-tree ph (the global or caustic map)   To: rad (the radii), irr (the
 * same tree with the picks' irradiance) */
__kernel void pm_precompute(__global const wl_photon *ph, uint n, uint mask, int k,
                            float max_r2, float cone_k, float flat, uint sub_level,
                            __global float2 *rad, __global wl_photon *irr) {
  uint w = (uint)get_global_id(0), nsub = 1u << sub_level, ntop = nsub - 1u;
  pm_knobs kn = {k, max_r2, cone_k, flat};
  float r2;
  if (w >= nsub) { /* the nodes above the subtrees */
    uint i0 = (w - nsub) * WL_PM_PRE_RUN;
    if (i0 >= ntop) return;
    float hint = NAN;
    for (uint i = i0; i < min(ntop, i0 + WL_PM_PRE_RUN); ++i) {
      wl_photon p = ph[i];
      uint bits = as_uint(p.pos.w);
      int in_mask = (bits & mask & ~WL_PH_AXIS_MASK) != 0u;
      rad[i] = (float2)(0.0f);
      if ((bits & WL_PHF_IRR_PICK) || in_mask) {
        int retried;
        float3 E = pm_irradiance_hint(ph, n, p.pos.xyz, photon_normal(&p), mask, &kn, hint,
                                      &r2, &retried);
        hint = kd_hint_next(r2, max_r2, WL_PM_PRE_HINT);
        if (in_mask) rad[i].x = r2;
        if (bits & WL_PHF_IRR_PICK) pm_put_irr(irr, i, p, E);
        else irr[i] = p;
      } else {
        irr[i] = p;
      }
    }
    return;
  }
  uint v = ntop + w;
  if (v >= n) return;
  /* the subtree level by level: its picks, the bounds of the picks and of its mask photons */
  uint qi[1u << WL_PM_PRE_SUB];
  uint nq = 0u, c = 0u;
  float3 qlo = (float3)(INFINITY), qhi = (float3)(-INFINITY), slo = qlo, shi = qhi;
  for (uint j = 0u; j < WL_PM_PRE_SUB; ++j) {
    uint first = ((v + 1u) << j) - 1u;
    if (first >= n) break;
    for (uint i = first; i < min(n, first + (1u << j)); ++i) {
      wl_photon p = ph[i];
      uint bits = as_uint(p.pos.w);
      int in_mask = (bits & mask & ~WL_PH_AXIS_MASK) != 0u;
      rad[i] = (float2)(0.0f);
      if (in_mask) {
        slo = fmin(slo, p.pos.xyz);
        shi = fmax(shi, p.pos.xyz);
        ++c;
      }
      if (!(bits & WL_PHF_IRR_PICK)) irr[i] = p;
      if ((bits & WL_PHF_IRR_PICK) || in_mask) {
        qi[nq++] = i;
        qlo = fmin(qlo, p.pos.xyz);
        qhi = fmax(qhi, p.pos.xyz);
      }
    }
  }
  if (nq == 0u) return;
  float g = pm_pre_guess(slo, shi, c, k);
  kd_batch b;
  g = g > max_r2 ? max_r2 : g; /* NaN stays NaN */
  kd_batch_collect(&b, ph, n, qlo, qhi, g, mask);
  /* too many within that reach (3 % of the pool's caustic batches): a list within 0.4 g */
  if (b.nc < 0 && g >= 0.0f) kd_batch_collect(&b, ph, n, qlo, qhi, WL_PM_PRE_SHRINK * g, mask);
  for (uint t = 0u; t < nq; ++t) {
    wl_photon p = ph[qi[t]];
    uint bits = as_uint(p.pos.w), idx[KD_MAX_K];
    float d2[KD_MAX_K];
    int searched;
    int cnt = kd_batch_knn(&b, ph, n, p.pos.xyz, photon_normal(&p), flat, max_r2, mask, k, idx,
                           d2, &r2, &searched);
    if (bits & mask & ~WL_PH_AXIS_MASK) rad[qi[t]].x = r2;
    if (bits & WL_PHF_IRR_PICK) pm_put_irr(irr, qi[t], p, pm_irradiance_of(ph, cnt, idx, d2, r2, &kn));
  }
}
