/* kdtree.c: see kdtree.h. The host's part of the build is a sequence of launches:
 *   kd_build_init (the photons -> copy_buf, the working array); kd_build_level for levels 0 ..
 *   WL_KDTREE_HOST_LEVELS-1 (one node per work-group, so the nodes of a level run on
 *   different cores); kd_build_subtree at level WL_KDTREE_HOST_LEVELS (one subtree per
 *   work-item, 128 of them spread over the cores, each also writing its photons into heap
 *   order); kd_build_gather for the nodes above the subtrees (copy_buf -> photons).
 */
#define _DEFAULT_SOURCE /* madvise */
#include "kdtree.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#define KD_WG_GATHER 64
#define KD_GATHER 8 /* photons per work-item of kd_build_gather: KD_GATHER of shared/kdtree.h */
#define KD_HUGE ((size_t)2 << 20) /* scratch alignment: one huge page */

static size_t kd_round_huge(size_t bytes) { return (bytes + KD_HUGE - 1) / KD_HUGE * KD_HUGE; }

size_t wl_kdtree_scratch_bytes(uint32_t n) {
  if (n == 0) return 0;
  return kd_round_huge((size_t)n * sizeof(wl_photon));
}

/* Scratch buffer over host memory in 2 MiB pages where the kernel gives them (madvise): the
 * top levels' partitions sweep the whole array, and under virtualisation TLB misses cost more
 * than on bare metal. PoCL's CPU devices use such memory in place. */
static cl_int kd_scratch_buffer(wl_cl *cl, size_t bytes, void **host, cl_mem *buf) {
  cl_int err = CL_SUCCESS;
  size_t sz = kd_round_huge(bytes);
  *host = aligned_alloc(KD_HUGE, sz);
  if (!*host) return WL_ERR_NOMEM;
#ifdef MADV_HUGEPAGE
  (void)madvise(*host, sz, MADV_HUGEPAGE); /* a hint: without it the build is only slower */
#endif
  *buf = clCreateBuffer(cl->ctx, CL_MEM_READ_WRITE | CL_MEM_USE_HOST_PTR, sz, *host, &err);
  CL_CHECK(err);
  cl->device_bytes += sz;
  if (cl->device_bytes > cl->device_bytes_peak) cl->device_bytes_peak = cl->device_bytes;
  return CL_SUCCESS;
fail:
  *buf = NULL;
  free(*host);
  *host = NULL;
  return err;
}

static void kd_free_scratch(wl_cl *cl, wl_kdtree *kd) {
  size_t cb = kd_round_huge((size_t)kd->capacity * sizeof(wl_photon));
  if (kd->copy_buf && cl) clFinish(cl->queue); /* nothing reads it now */
  wl_cl_release(cl, &kd->copy_buf, cb);
  free(kd->copy_host);
  kd->copy_host = NULL;
  kd->capacity = 0;
  kd->scratch_bytes = 0;
}

void wl_kdtree_release(wl_cl *cl, wl_kdtree *kd) {
  if (!kd) return;
  cl_kernel *ks[4] = {&kd->k_init, &kd->k_level, &kd->k_subtree, &kd->k_gather};
  for (int i = 0; i < 4; ++i)
    if (*ks[i]) {
      clReleaseKernel(*ks[i]);
      *ks[i] = NULL;
    }
  kd_free_scratch(cl, kd);
}

cl_int wl_kdtree_init(wl_cl *cl, cl_program prog, wl_kdtree *kd) {
  cl_int err = CL_SUCCESS;
  memset(kd, 0, sizeof *kd);
  CL_CHECK(wl_cl_kernel(cl, prog, "kd_build_init", &kd->k_init));
  CL_CHECK(wl_cl_kernel(cl, prog, "kd_build_level", &kd->k_level));
  CL_CHECK(wl_cl_kernel(cl, prog, "kd_build_subtree", &kd->k_subtree));
  CL_CHECK(wl_cl_kernel(cl, prog, "kd_build_gather", &kd->k_gather));
  return CL_SUCCESS;
fail:
  wl_kdtree_release(cl, kd);
  return err;
}

cl_int wl_kdtree_init_own(wl_cl *cl, wl_kdtree *kd) {
  cl_program prog = NULL; /* cl keeps it (memoized) and releases it */
  cl_int err = wl_cl_program(cl, "kdtree_build.cl", "", &prog);
  if (err != CL_SUCCESS) {
    memset(kd, 0, sizeof *kd);
    return err;
  }
  return wl_kdtree_init(cl, prog, kd);
}

/* Grows the scratch buffers to hold n photons. */
static cl_int kd_reserve(wl_cl *cl, wl_kdtree *kd, uint32_t n) {
  cl_int err = CL_SUCCESS;
  if (n <= kd->capacity && kd->copy_buf) return CL_SUCCESS;
  kd_free_scratch(cl, kd);
  kd->capacity = n; /* also the size kd_free_scratch accounts for on failure */
  CL_CHECK(kd_scratch_buffer(cl, (size_t)n * sizeof(wl_photon), &kd->copy_host, &kd->copy_buf));
  kd->scratch_bytes = wl_kdtree_scratch_bytes(n);
  return CL_SUCCESS;
fail:
  kd_free_scratch(cl, kd);
  return err;
}

/* With kd->profile: waits for the queue and books the time since *t into phase_ms[phase]. */
static cl_int kd_phase(wl_cl *cl, wl_kdtree *kd, int phase, double *t) {
  cl_int err = CL_SUCCESS;
  if (!kd->profile) return CL_SUCCESS;
  CL_CHECK(clFinish(cl->queue));
  double now = wl_now();
  kd->phase_ms[phase] += 1e3 * (now - *t);
  *t = now;
  return CL_SUCCESS;
fail:
  return err;
}

cl_int wl_kdtree_build(wl_cl *cl, wl_kdtree *kd, cl_mem photons, uint32_t n, double *ms) {
  cl_int err = CL_SUCCESS;
  double t0 = wl_now(), tp = t0;
  if (ms) *ms = 0.0;
  for (int i = 0; i < 4; ++i) kd->phase_ms[i] = 0.0;
  if (n >= (1u << 30)) return CL_INVALID_VALUE;
  if (n == 0) return CL_SUCCESS;
  CL_CHECK(kd_reserve(cl, kd, n));
  cl_uint nn = n;
  CL_CHECK(wl_cl_args(kd->k_init, 3, WL_ARG(photons), WL_ARG(nn), WL_ARG(kd->copy_buf)));
  CL_CHECK(wl_cl_run1d(cl, kd->k_init, n, KD_WG_GATHER));
  CL_CHECK(kd_phase(cl, kd, 0, &tp));
  cl_uint level = 0;
  for (; level < WL_KDTREE_HOST_LEVELS && ((1u << level) - 1u) < n; ++level) {
    CL_CHECK(wl_cl_args(kd->k_level, 3, WL_ARG(kd->copy_buf), WL_ARG(nn), WL_ARG(level)));
    CL_CHECK(wl_cl_run1d(cl, kd->k_level, (size_t)1 << level, 1));
  }
  CL_CHECK(kd_phase(cl, kd, 1, &tp));
  cl_uint above = n; /* nodes kd_build_gather writes: those above the subtrees */
  if (((1u << level) - 1u) < n) {
    above = (1u << level) - 1u;
    CL_CHECK(wl_cl_args(kd->k_subtree, 4, WL_ARG(kd->copy_buf), WL_ARG(nn), WL_ARG(level),
                        WL_ARG(photons)));
    CL_CHECK(wl_cl_run1d(cl, kd->k_subtree, (size_t)1 << level, 1));
  }
  CL_CHECK(kd_phase(cl, kd, 2, &tp));
  CL_CHECK(wl_cl_args(kd->k_gather, 4, WL_ARG(kd->copy_buf), WL_ARG(nn), WL_ARG(above),
                      WL_ARG(photons)));
  CL_CHECK(wl_cl_run1d(cl, kd->k_gather, (above + KD_GATHER - 1) / KD_GATHER, KD_WG_GATHER));
  CL_CHECK(clFinish(cl->queue));
  CL_CHECK(kd_phase(cl, kd, 3, &tp));
  kd->last_ms = 1e3 * (wl_now() - t0);
  if (ms) *ms = kd->last_ms;
  return CL_SUCCESS;
fail:
  return err;
}

uint32_t wl_photon_pack_dir(const double d[3]) {
  double s = fabs(d[0]) + fabs(d[1]) + fabs(d[2]);
  double px = d[0] / s, py = d[1] / s;
  if (d[2] < 0.0) {
    double qx = 1.0 - fabs(py), qy = 1.0 - fabs(px);
    px = px >= 0.0 ? qx : -qx;
    py = py >= 0.0 ? qy : -qy;
  }
  double ux = fmin(fmax(rint((px * 0.5 + 0.5) * 65535.0), 0.0), 65535.0);
  double uy = fmin(fmax(rint((py * 0.5 + 0.5) * 65535.0), 0.0), 65535.0);
  return (uint32_t)ux | ((uint32_t)uy << 16);
}
