/* bench_ocean.c: ms per frame of the Tessendorf ocean (host/ocean.c) for N = 256, 512, 1024.
 *
 * Rows per N (median of BENCH_OCEAN_RUNS frames after two warm-up frames, each stage ended by
 * clFinish so the split is honest): spectrum (ocean_spectrum), FFT (the four batched packed
 * complex N x N backward transforms through clFFT), assembly (ocean_assemble), read-back of
 * the displaced vertices and normals, and the BVH rebuild of the N x N patch as a mesh
 * (2 (N-1)^2 triangles, wl_bvh_build, median of 5). Then the same with lambda = 0, where only two
 * transforms run (heights and slopes). With -DWL_BENCH_FFTW (link -lfftw3f -lfftw3f_threads)
 * the same four complex transforms run through FFTW (fftwf_plan_many_dft, FFTW_MEASURE, 2
 * threads, planned untimed) and the ratio clFFT/FFTW is printed.
 *
 * Rows go to the "ocean" section of the bench table (bench.h); with FFTW each N also gets the
 * row "ratio ocean N=... FFT clFFT/FFTW" (the aim: <= 2).
 * int bench_ocean(void) returns 0 or 1; `wl_bench --only ocean` runs only this part.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <clFFT.h>

#include "bench.h"
#include "bvh.h"
#include "cl_util.h"
#include "ocean.h"

#ifdef WL_BENCH_FFTW
#include <fftw3.h>
#endif

#define BENCH_OCEAN_RUNS 9
#define BENCH_OCEAN_BVH_RUNS 5

#define bo_med bench_median

static void bo_row(const char *name, double v, const char *note) {
  bench_row(name, v, "ms", "%s", note ? note : "");
}

#ifdef WL_BENCH_FFTW
/* Median ms of the four batched N x N complex backward transforms with FFTW, 2 threads. */
static double bo_fftw(int n) {
  size_t nn = (size_t)n * n;
  fftwf_complex *a = fftwf_malloc(4 * nn * sizeof *a);
  if (!a) return -1;
  fftwf_init_threads();
  fftwf_plan_with_nthreads(2);
  int dims[2] = {n, n};
  fftwf_plan p = fftwf_plan_many_dft(2, dims, 4, a, NULL, 1, (int)nn, a, NULL, 1, (int)nn,
                                     FFTW_BACKWARD, FFTW_MEASURE);
  for (size_t i = 0; i < 4 * nn; ++i) a[i][0] = (float)(i % 7) - 3, a[i][1] = (float)(i % 5) - 2;
  double t[BENCH_OCEAN_RUNS];
  fftwf_execute(p);
  for (int r = 0; r < BENCH_OCEAN_RUNS; ++r) {
    double t0 = wl_now();
    fftwf_execute(p);
    t[r] = 1e3 * (wl_now() - t0);
  }
  fftwf_destroy_plan(p);
  fftwf_free(a);
  fftwf_cleanup_threads();
  return bo_med(t, BENCH_OCEAN_RUNS);
}
#endif

/* BVH of the N x N patch as a triangle mesh (positions from the evaluation). */
static double bo_bvh(int n, const float *h, const float *disp, double size_m) {
  size_t nn = (size_t)n * n, nt = 2 * (size_t)(n - 1) * (n - 1);
  wl_f4 *pos = malloc(nn * sizeof *pos);
  wl_tri *tris = malloc(nt * sizeof *tris);
  double ms = -1;
  if (pos && tris) {
    double dx = size_m / n;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        size_t g = (size_t)j * n + i;
        pos[g].s[0] = (float)((i - n / 2) * dx + disp[2 * g]);
        pos[g].s[1] = h[g];
        pos[g].s[2] = (float)((j - n / 2) * dx + disp[2 * g + 1]);
        pos[g].s[3] = 0;
      }
    size_t t = 0;
    for (int j = 0; j + 1 < n; ++j)
      for (int i = 0; i + 1 < n; ++i) {
        wl_u32 v00 = (wl_u32)(j * n + i), v10 = v00 + 1, v01 = v00 + (wl_u32)n, v11 = v01 + 1;
        tris[t++] = (wl_tri){v00, v01, v10, 0};
        tris[t++] = (wl_tri){v10, v01, v11, 0};
      }
    double v[BENCH_OCEAN_BVH_RUNS];
    int ok = 1;
    for (int r = 0; r < BENCH_OCEAN_BVH_RUNS && ok; ++r) {
      wl_bvh b;
      double t0 = wl_now();
      ok = wl_bvh_build(pos, tris, nt, &b) == 0;
      v[r] = 1e3 * (wl_now() - t0);
      wl_bvh_free(&b);
    }
    if (ok) ms = bo_med(v, BENCH_OCEAN_BVH_RUNS);
  }
  free(pos);
  free(tris);
  return ms;
}

/* "clFFT a.b.c, FFTW x" (FFTW only with -DWL_BENCH_FFTW) for the table's header. */
void bench_ocean_versions(char *buf, size_t n) {
  cl_uint ma = 0, mi = 0, pa = 0;
  clfftGetVersion(&ma, &mi, &pa);
#ifdef WL_BENCH_FFTW
  snprintf(buf, n, "clFFT %u.%u.%u, %s", ma, mi, pa, fftwf_version);
#else
  snprintf(buf, n, "clFFT %u.%u.%u", ma, mi, pa);
#endif
}

int bench_ocean(void) {
  wl_cl *cl = NULL;
  if (wl_cl_create(-1, NULL, &cl) != CL_SUCCESS) return 1;
  static const int sizes[] = {256, 512, 1024};
  int rc = 0;
  bench_section("ocean");
  for (size_t s = 0; s < sizeof sizes / sizeof *sizes && !rc; ++s) {
    int n = sizes[s];
    size_t nn = (size_t)n * n;
    wl_ocean_desc d;
    memset(&d, 0, sizeof d);
    d.resolution = n, d.size_m = 200, d.wind_speed_mps = 10, d.choppiness = 1, d.seed = 3;
    wl_ocean *o = NULL;
    double t0 = wl_now();
    if (wl_ocean_create(cl, &d, &o) != CL_SUCCESS) {
      rc = 1;
      break;
    }
    double create_ms = 1e3 * (wl_now() - t0);
    float *h = malloc(nn * sizeof *h), *disp = malloc(2 * nn * sizeof *disp);
    wl_f4 *nrm = malloc(nn * sizeof *nrm);
    if (!h || !disp || !nrm) rc = 1;
    for (int chop = 1; chop >= 0 && !rc; --chop) {
      d.choppiness = chop;
      if (wl_ocean_update(o, &d) != CL_SUCCESS) rc = 1;
      double sp[BENCH_OCEAN_RUNS], ff[BENCH_OCEAN_RUNS], as[BENCH_OCEAN_RUNS],
          rd[BENCH_OCEAN_RUNS], tot[BENCH_OCEAN_RUNS];
      for (int r = -2; r < BENCH_OCEAN_RUNS && !rc; ++r) {
        wl_ocean_fields f;
        memset(&f, 0, sizeof f);
        f.height = h, f.disp = disp, f.normal = nrm;
        if (wl_ocean_evaluate(o, 0.1 * (r + 3), &f) != CL_SUCCESS) rc = 1;
        if (r < 0) continue;
        sp[r] = f.spectrum_ms, ff[r] = f.fft_ms, as[r] = f.assembly_ms, rd[r] = f.read_ms;
        tot[r] = sp[r] + ff[r] + as[r];
      }
      if (rc) break;
      char name[64], note[128];
      const char *tag = chop ? "" : " lambda=0";
      double fft = bo_med(ff, BENCH_OCEAN_RUNS);
      snprintf(name, sizeof name, "ocean N=%d%s frame", n, tag);
      snprintf(note, sizeof note, "spectrum+FFT+assembly on the device, median of %d frames; "
               "create %.0f ms", BENCH_OCEAN_RUNS, create_ms);
      bo_row(name, bo_med(tot, BENCH_OCEAN_RUNS), chop ? note : "heights and slopes only");
      snprintf(name, sizeof name, "ocean N=%d%s spectrum", n, tag);
      bo_row(name, bo_med(sp, BENCH_OCEAN_RUNS), NULL);
      snprintf(name, sizeof name, "ocean N=%d%s FFT", n, tag);
      bo_row(name, fft, chop ? "8 real fields in 4 complex 2-D transforms"
                             : "3 real fields in 2 complex 2-D transforms");
      snprintf(name, sizeof name, "ocean N=%d%s assembly", n, tag);
      bo_row(name, bo_med(as, BENCH_OCEAN_RUNS), NULL);
      if (!chop) break;
      snprintf(name, sizeof name, "ocean N=%d read-back", n);
      bo_row(name, bo_med(rd, BENCH_OCEAN_RUNS), "heights, displacements, normals to host");
      snprintf(name, sizeof name, "ocean N=%d BVH rebuild", n);
      snprintf(note, sizeof note, "wl_bvh_build, %zu triangles, median of %d",
               2 * (size_t)(n - 1) * (n - 1), BENCH_OCEAN_BVH_RUNS);
      bo_row(name, bo_bvh(n, h, disp, d.size_m), note);
#ifdef WL_BENCH_FFTW
      double fw = bo_fftw(n);
      snprintf(name, sizeof name, "ocean N=%d FFT FFTW (2 thr)", n);
      bo_row(name, fw, "same 4 transforms on the host, FFTW_MEASURE, median of 9");
      snprintf(name, sizeof name, "ratio ocean N=%d FFT clFFT/FFTW", n);
      bench_row(name, fft / fw, "x", "same run (FFTW: the baseline; the aim is <= 2)");
#endif
    }
    free(h);
    free(disp);
    free(nrm);
    wl_ocean_destroy(o);
  }
  wl_cl_destroy(cl);
  return rc;
}
