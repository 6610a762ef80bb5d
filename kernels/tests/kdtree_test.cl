/* kdtree_test.cl: the photon kd-tree (shared/kdtree.h) for tests/test_kdtree.c and
 * tools/bench_kdtree.c: its build kernels (kdtree_build.cl) plus one query per work-item over arrays.
 * Query arrays: q[i] = (x, w: max_r2 or r2), qn[i] = (nrm, w: flat), qmask[i] = flag mask. */
#include "shared/kdtree.h"
#include "kdtree_build.cl"

/* kd_knn for query i: out_idx/out_d2[i * KD_MAX_K ...] (m entries), out_m[i], out_r2[i]. */
__kernel void t_kd_knn(__global const wl_photon *ph, uint n, __global const float4 *q,
                       __global const float4 *qn, __global const uint *qmask, uint nq, int k,
                       __global uint *out_idx, __global float *out_d2, __global int *out_m,
                       __global float *out_r2) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K];
  float r2;
  float4 a = q[i], b = qn[i];
  int m = kd_knn(ph, n, a.xyz, b.xyz, b.w, a.w, qmask[i], k, idx, d2, &r2);
  for (int j = 0; j < m; ++j) {
    out_idx[(size_t)i * KD_MAX_K + (size_t)j] = idx[j];
    out_d2[(size_t)i * KD_MAX_K + (size_t)j] = d2[j];
  }
  out_m[i] = m;
  out_r2[i] = r2;
}

/* Query i through kd_knn_hint with the guess *hint, then *hint = kd_hint_next for the next
 * one, as pm_precompute does. */
static inline int t_hint_step(__global const wl_photon *ph, uint n, __global const float4 *q,
                              __global const float4 *qn, __global const uint *qmask, uint i,
                              int k, float scale, float *hint, uint *idx, float *d2, float *r2,
                              int *retried) {
  float4 a = q[i], b = qn[i];
  int m = kd_knn_hint(ph, n, a.xyz, b.xyz, b.w, a.w, *hint, qmask[i], k, idx, d2, r2, retried);
  *hint = kd_hint_next(*r2, a.w, scale);
  return m;
}

/* kd_knn_hint over runs of `run` queries a work-item, as pm_precompute does (t_hint_step,
 * the first of a run without a guess). Outputs as t_kd_knn's, plus out_retried[i]. */
__kernel void t_kd_knn_hint(__global const wl_photon *ph, uint n, __global const float4 *q,
                            __global const float4 *qn, __global const uint *qmask, uint nq,
                            int k, uint run, float scale, __global uint *out_idx,
                            __global float *out_d2, __global int *out_m, __global float *out_r2,
                            __global int *out_retried) {
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K], hint = NAN;
  uint i0 = (uint)get_global_id(0) * run;
  for (uint i = i0; i < min(nq, i0 + run); ++i) {
    float r2;
    int retried;
    int m = t_hint_step(ph, n, q, qn, qmask, i, k, scale, &hint, idx, d2, &r2, &retried);
    out_r2[i] = r2;
    out_retried[i] = retried;
    for (int j = 0; j < m; ++j) {
      out_idx[(size_t)i * KD_MAX_K + (size_t)j] = idx[j];
      out_d2[(size_t)i * KD_MAX_K + (size_t)j] = d2[j];
    }
    out_m[i] = m;
  }
}

/* What a density estimate does with kd_knn: out[i] = (sum of the k photons' power, r2). */
__kernel void t_kd_knn_power(__global const wl_photon *ph, uint n, __global const float4 *q,
                             __global const float4 *qn, __global const uint *qmask, uint nq,
                             int k, __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K];
  float r2;
  float4 a = q[i], b = qn[i];
  int m = kd_knn(ph, n, a.xyz, b.xyz, b.w, a.w, qmask[i], k, idx, d2, &r2);
  float3 s = (float3)(0.0f);
  for (int j = 0; j < m; ++j) s += ph[idx[j]].power.xyz;
  out[i] = (float4)(s, r2);
}

/* kd_radius_sum for query i: out_cnt[i], out_power[i] = (sum, 0). */
__kernel void t_kd_radius(__global const wl_photon *ph, uint n, __global const float4 *q,
                          __global const float4 *qn, __global const uint *qmask, uint nq,
                          __global uint *out_cnt, __global float4 *out_power) {
  uint i = get_global_id(0);
  if (i >= nq) return;
  float3 s;
  float4 a = q[i], b = qn[i];
  out_cnt[i] = kd_radius_sum(ph, n, a.xyz, b.xyz, b.w, a.w, qmask[i], &s);
  out_power[i] = (float4)(s, 0.0f);
}

/* t_kd_knn_power through kd_knn_hint, the queries in runs as t_kd_knn_hint's. */
__kernel void t_kd_knn_hint_power(__global const wl_photon *ph, uint n, __global const float4 *q,
                                  __global const float4 *qn, __global const uint *qmask,
                                  uint nq, int k, uint run, float scale, __global float4 *out) {
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K], hint = NAN, r2;
  int retried;
  uint i0 = (uint)get_global_id(0) * run;
  for (uint i = i0; i < min(nq, i0 + run); ++i) {
    int m = t_hint_step(ph, n, q, qn, qmask, i, k, scale, &hint, idx, d2, &r2, &retried);
    float3 s = (float3)(0.0f);
    for (int j = 0; j < m; ++j) s += ph[idx[j]].power.xyz;
    out[i] = (float4)(s, r2);
  }
}

/* The batched k-NN (kd_batch_collect, kd_batch_knn, kd_batch_power) over runs of `run` queries
 * a work-item: one list for the run, within sqrt(R2) of the box of its queries (for the union
 * of their masks). Outputs as t_kd_knn's from kd_batch_knn, plus out_how[i] (0: answered from
 * the list, 1: searched the tree, 2: the run's list overflowed) and out_pw[i] = (kd_batch_power's
 * sum with cone_k, as_float(its count)), out_pr2[i] its r2. */
__kernel void t_kd_knn_batch(__global const wl_photon *ph, uint n, __global const float4 *q,
                             __global const float4 *qn, __global const uint *qmask, uint nq,
                             int k, uint run, float R2, float cone_k, __global uint *out_idx,
                             __global float *out_d2, __global int *out_m, __global float *out_r2,
                             __global int *out_how, __global float4 *out_pw,
                             __global float *out_pr2) {
  uint i0 = (uint)get_global_id(0) * run, i1 = min(nq, i0 + run);
  if (i0 >= nq) return;
  float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
  uint mask = 0u;
  for (uint i = i0; i < i1; ++i) {
    lo = fmin(lo, q[i].xyz);
    hi = fmax(hi, q[i].xyz);
    mask |= qmask[i];
  }
  kd_batch b;
  kd_batch_collect(&b, ph, n, lo, hi, R2, mask);
  uint idx[KD_MAX_K];
  float d2[KD_MAX_K], r2;
  for (uint i = i0; i < i1; ++i) {
    float4 a = q[i], c = qn[i];
    int searched, pm;
    int m = kd_batch_knn(&b, ph, n, a.xyz, c.xyz, c.w, a.w, qmask[i], k, idx, d2, &r2,
                         &searched);
    for (int j = 0; j < m; ++j) {
      out_idx[(size_t)i * KD_MAX_K + (size_t)j] = idx[j];
      out_d2[(size_t)i * KD_MAX_K + (size_t)j] = d2[j];
    }
    out_m[i] = m;
    out_r2[i] = r2;
    out_how[i] = b.nc < 0 ? 2 : searched;
    float3 s = kd_batch_power(&b, ph, n, a.xyz, c.xyz, c.w, a.w, qmask[i], k, cone_k, &pm, &r2,
                              &searched);
    out_pw[i] = (float4)(s, as_float(pm));
    out_pr2[i] = r2;
  }
}
