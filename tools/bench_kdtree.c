/* bench_kdtree.c: the photon kd-tree (host/kdtree.c, kernels/shared/kdtree.h), section
 * "photons" of wl_bench.
 *
 * Photons: BENCH_KD_N = 2.2 M distributed like the pool's: 80 % uniform over the 4 x 4 m floor
 * (y = 0), 20 % over the four 2 m walls, arriving into the surfaces, flags one of
 * WL_PHF_DIRECT/CAUSTIC/INDIRECT, in random order (the renderer's maps come in its emission
 * curve's order, spatially more coherent; random order is the build's worst case). Queries:
 * points distributed the same way with the surface normal (normal-side filter on), mask
 * WL_PHF_ANY, flat 0, max_r2 = (10 cm)^2; "coherent": BENCH_KD_Q of them sorted along a
 * Morton curve, as a renderer's tiles keep neighbouring gather points in one work-group;
 * "random order": BENCH_KD_QR unsorted, every query a fresh walk through DRAM.
 * Rows (medians of BENCH_KD_RUNS builds / BENCH_KD_QRUNS query launches after one warm-up,
 * clFinish included, the data already on the device):
 *   build            wl_kdtree_build of the 2.2 M photons (the photons re-uploaded untimed
 *                    before each run, so every build starts from the emission order)
 *   k-NN k=50, 100   queries/s of kdtree_test.cl's t_kd_knn_power (kd_knn + the power sum of
 *                    the k photons), the program built with -DKD_MAX_K=k as the renderer does
 *   ..., hinted      the coherent queries through t_kd_knn_hint_power: kd_knn_hint, runs of
 *                    WL_PM_PRE_RUN queries a work-item, each guessing WL_PM_PRE_HINT x the r^2
 *                    of the one before it, as pm_precompute does (the same answers)
 *   radius r=2 cm    queries/s of t_kd_radius (kd_radius_sum), about 110 photons a query
 *
 * A/B mode: WL_BENCH_KD_AB=DIR1,DIR2[,...] (kernel directories, at most BENCH_KD_AB_MAX)
 * runs only an A/B of the build instead: one OpenCL context per directory, the builds
 * alternating between them for WL_BENCH_KD_AB_ROUNDS rounds (default 40) after two warm-up
 * rounds, one row per directory (the median; the quartiles in the note). The machine's drift
 * then falls on every variant alike: on the shared 2-core machine two copies of the same
 * kernels came within 1 %, where separate processes differ by up to 15 %.
 *
 * int bench_kdtree(void) returns 0 or 1; -DBENCH_KDTREE_MAIN gives a standalone main() that
 * prints the rows (cc ... -DBENCH_KDTREE_MAIN tools/bench_kdtree.c host/kdtree.c
 * host/cl_util.c).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sys/resource.h>

#include "bench.h"
#include "cl_util.h"
#include "kdtree.h"

#define BENCH_KD_N 2200000u
#define BENCH_KD_Q 100000u  /* coherent queries */
#define BENCH_KD_QR 25000u  /* random-order queries */
#define BENCH_KD_RUNS 7     /* builds */
#define BENCH_KD_QRUNS 5    /* query launches */
#define BENCH_KD_WG 64
#define BENCH_KD_RADIUS_M 0.02

static uint64_t bk_state = 0x62656e63686b6401ull;

static double bk_rand(void) { /* splitmix64 */
  uint64_t z = (bk_state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static float bk_u2f(uint32_t u) {
  float f;
  memcpy(&f, &u, 4);
  return f;
}

/* A point of the pool's floor (80 %) or walls and the surface's inward normal. */
static void bk_surface_point(double p[3], double n[3]) {
  double a = 4.0 * bk_rand() - 2.0, b = 4.0 * bk_rand() - 2.0, h = 2.0 * bk_rand();
  n[0] = n[1] = n[2] = 0.0;
  if (bk_rand() < 0.8) {
    p[0] = a, p[1] = 0.0, p[2] = b, n[1] = 1.0;
  } else {
    int w = (int)(bk_rand() * 4.0);
    double side = (w & 1) ? 2.0 : -2.0;
    if (w < 2) p[0] = side, p[1] = h, p[2] = a, n[0] = -side / 2.0;
    else p[0] = a, p[1] = h, p[2] = side, n[2] = -side / 2.0;
  }
}

static void bk_photons(wl_photon *ph, uint32_t n) {
  static const uint32_t fl[3] = {WL_PHF_DIRECT, WL_PHF_CAUSTIC, WL_PHF_INDIRECT};
  for (uint32_t i = 0; i < n; ++i) {
    double p[3], nr[3], d[3];
    bk_surface_point(p, nr);
    double z = bk_rand(), a = 6.283185307179586 * bk_rand(), r = sqrt(1.0 - z * z);
    double t1[3] = {nr[1] + nr[2], nr[2] + nr[0], nr[0] + nr[1]}; /* any vector off nr */
    double u[3] = {t1[1] * nr[2] - t1[2] * nr[1], t1[2] * nr[0] - t1[0] * nr[2],
                   t1[0] * nr[1] - t1[1] * nr[0]};
    double v[3] = {nr[1] * u[2] - nr[2] * u[1], nr[2] * u[0] - nr[0] * u[2],
                   nr[0] * u[1] - nr[1] * u[0]};
    double lu = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (int k = 0; k < 3; ++k) d[k] = (r * cos(a) * u[k] + r * sin(a) * v[k]) / lu - z * nr[k];
    for (int k = 0; k < 3; ++k) {
      ph[i].pos.s[k] = (float)p[k];
      ph[i].power.s[k] = (float)(1e-6 * (0.5 + bk_rand()));
    }
    ph[i].pos.s[3] = bk_u2f(fl[(int)(bk_rand() * 3.0)] | WL_PH_LEAF);
    ph[i].power.s[3] = bk_u2f(wl_photon_pack_dir(d));
  }
}

/* CPU ms of this process so far, all threads (PoCL's workers included). */
static double bk_cpu_ms(void) {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return 1e3 * ((double)u.ru_utime.tv_sec + (double)u.ru_stime.tv_sec) +
         1e-3 * ((double)u.ru_utime.tv_usec + (double)u.ru_stime.tv_usec);
}

static double bk_med(double *v, int n) {
  for (int i = 1; i < n; ++i)
    for (int j = i; j > 0 && v[j] < v[j - 1]; --j) {
      double t = v[j];
      v[j] = v[j - 1];
      v[j - 1] = t;
    }
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* The yardstick for the build: "a radix sort of 2.2 M key/value pairs takes about
 * 50 ms on this machine" against an aim of 100 ms, so the aim is a build within twice such a
 * sort. The sort here: LSD, four passes of 8 bits, 32-bit keys (random) with 32-bit values,
 * one thread on the host, the input re-copied (untimed) before each run. */
typedef struct {
  uint32_t key, val;
} bk_pair;

typedef struct {
  bk_pair *in, *a, *b;
  uint32_t n;
} bk_radix;

static int bk_radix_init(bk_radix *r, uint32_t n) {
  r->n = n;
  r->in = malloc((size_t)n * sizeof *r->in);
  r->a = malloc((size_t)n * sizeof *r->a);
  r->b = malloc((size_t)n * sizeof *r->b);
  if (!r->in || !r->a || !r->b) return 1;
  for (uint32_t i = 0; i < n; ++i) {
    r->in[i].key = (uint32_t)(bk_rand() * 4294967296.0);
    r->in[i].val = i;
  }
  return 0;
}

static void bk_radix_free(bk_radix *r) {
  free(r->in);
  free(r->a);
  free(r->b);
}

/* One timed sort (ms); 1 in *unsorted where the result is out of order (the bench then
 * reports no figure). */
static double bk_radix_run(bk_radix *r, int *unsorted) {
  memcpy(r->a, r->in, (size_t)r->n * sizeof *r->a);
  double t0 = wl_now();
  bk_pair *src = r->a, *dst = r->b;
  for (int d = 0; d < 4; ++d) {
    size_t cnt[256] = {0};
    int sh = 8 * d;
    for (uint32_t i = 0; i < r->n; ++i) ++cnt[(src[i].key >> sh) & 255u];
    size_t sum = 0;
    for (int b = 0; b < 256; ++b) {
      size_t c = cnt[b];
      cnt[b] = sum;
      sum += c;
    }
    for (uint32_t i = 0; i < r->n; ++i) dst[cnt[(src[i].key >> sh) & 255u]++] = src[i];
    bk_pair *t = src;
    src = dst;
    dst = t;
  }
  double ms = 1e3 * (wl_now() - t0);
  for (uint32_t i = 1; i < r->n; ++i) /* four passes: the result is back in a */
    if (src[i - 1].key > src[i].key) *unsorted = 1;
  return ms;
}

#define BENCH_KD_AB_MAX 8

/* The A/B mode (see the top): alternating builds of ph[0, n) with the kernels of each
 * directory in the comma list dirs. */
static int bk_ab(const wl_photon *ph, uint32_t n, const char *dirs) {
  cl_int err = CL_SUCCESS;
  wl_cl *cl[BENCH_KD_AB_MAX] = {NULL};
  wl_kdtree kd[BENCH_KD_AB_MAX];
  cl_mem buf[BENCH_KD_AB_MAX] = {NULL};
  char names[BENCH_KD_AB_MAX][256];
  int nd = 0;
  const char *r_env = getenv("WL_BENCH_KD_AB_ROUNDS");
  int rounds = r_env ? atoi(r_env) : 40;
  if (rounds < 1 || rounds > 10000) {
    fprintf(stderr, "bench_kdtree: WL_BENCH_KD_AB_ROUNDS: expected 1..10000, got '%s'\n", r_env);
    return 1;
  }
  double *t = malloc((size_t)BENCH_KD_AB_MAX * (size_t)rounds * sizeof *t);
  if (!t) return 1;
  memset(kd, 0, sizeof kd);
  for (const char *p = dirs; *p;) {
    if (nd == BENCH_KD_AB_MAX) {
      fprintf(stderr, "bench_kdtree: WL_BENCH_KD_AB: more than %d directories in '%s'\n",
              BENCH_KD_AB_MAX, dirs);
      err = CL_INVALID_VALUE;
      goto fail;
    }
    size_t len = strcspn(p, ",");
    if (len == 0 || len >= sizeof names[0]) {
      fprintf(stderr, "bench_kdtree: WL_BENCH_KD_AB: empty or too long directory in '%s'\n",
              dirs);
      err = CL_INVALID_VALUE;
      goto fail;
    }
    memcpy(names[nd], p, len);
    names[nd][len] = '\0';
    p += len + (p[len] == ',');
    cl_program prog = NULL;
    CL_CHECK(wl_cl_create(-1, names[nd], &cl[nd]));
    CL_CHECK(wl_cl_program(cl[nd], "tests/kdtree_test.cl", "-DKD_MAX_K=50", &prog));
    CL_CHECK(wl_kdtree_init(cl[nd], prog, &kd[nd]));
    CL_CHECK(wl_cl_buffer(cl[nd], CL_MEM_READ_WRITE, (size_t)n * sizeof *ph, NULL, &buf[nd]));
    ++nd;
  }
  bench_section("photons");
  for (int r = -2; r < rounds; ++r)
    for (int d = 0; d < nd; ++d) {
      double ms = 0.0;
      CL_CHECK(clEnqueueWriteBuffer(cl[d]->queue, buf[d], CL_TRUE, 0, (size_t)n * sizeof *ph, ph,
                                    0, NULL, NULL));
      CL_CHECK(wl_kdtree_build(cl[d], &kd[d], buf[d], n, &ms));
      if (r >= 0) t[d * rounds + r] = ms;
    }
  for (int d = 0; d < nd; ++d) {
    double *v = t + d * rounds, q1, q3, med;
    med = bk_med(v, rounds); /* sorts v */
    q1 = v[rounds / 4];
    q3 = v[(3 * rounds) / 4];
    char name[64];
    snprintf(name, sizeof name, "kd-tree build A/B %d", d + 1);
    bench_row(name, med, "ms", "median of %d alternating builds, quartiles %.1f-%.1f; kernels %s",
              rounds, q1, q3, names[d]);
  }
fail:
  if (err != CL_SUCCESS) fprintf(stderr, "bench_kdtree: A/B: %s\n", wl_cl_err_name(err));
  for (int d = 0; d < BENCH_KD_AB_MAX; ++d) {
    if (!cl[d]) continue;
    wl_cl_release(cl[d], &buf[d], 0);
    wl_kdtree_release(cl[d], &kd[d]);
    wl_cl_destroy(cl[d]);
  }
  free(t);
  return err == CL_SUCCESS ? 0 : 1;
}

/* Median seconds of one launch of k over nq queries (one warm-up). */
static cl_int bk_time(wl_cl *cl, cl_kernel k, size_t nq, double *s) {
  cl_int err = CL_SUCCESS;
  double t[BENCH_KD_QRUNS];
  for (int r = -1; r < BENCH_KD_QRUNS; ++r) {
    double t0 = wl_now();
    CL_CHECK(wl_cl_run1d(cl, k, nq, BENCH_KD_WG));
    CL_CHECK(clFinish(cl->queue));
    if (r >= 0) t[r] = wl_now() - t0;
  }
  *s = bk_med(t, BENCH_KD_QRUNS);
  return CL_SUCCESS;
fail:
  return err;
}

typedef struct {
  uint64_t key;
  cl_float4 q, qn;
} bk_query;

static int bk_cmp_query(const void *a, const void *b) {
  uint64_t x = ((const bk_query *)a)->key, y = ((const bk_query *)b)->key;
  return (x > y) - (x < y);
}

/* Sorts q/qn[0..nq) along a Morton curve, 10 bits an axis over [-2.5, 2.5]^3. */
static int bk_sort_queries(cl_float4 *q, cl_float4 *qn, uint32_t nq) {
  bk_query *a = malloc((size_t)nq * sizeof *a);
  if (!a) return -1;
  for (uint32_t i = 0; i < nq; ++i) {
    uint64_t key = 0;
    uint32_t c[3];
    for (int k = 0; k < 3; ++k) {
      double v = (q[i].s[k] + 2.5) / 5.0 * 1023.0;
      c[k] = v <= 0.0 ? 0u : (v >= 1023.0 ? 1023u : (uint32_t)v);
    }
    for (int b = 9; b >= 0; --b)
      for (int k = 0; k < 3; ++k) key = (key << 1) | ((c[k] >> b) & 1u);
    a[i].key = key;
    a[i].q = q[i];
    a[i].qn = qn[i];
  }
  qsort(a, nq, sizeof *a, bk_cmp_query);
  for (uint32_t i = 0; i < nq; ++i) q[i] = a[i].q, qn[i] = a[i].qn;
  free(a);
  return 0;
}

int bench_kdtree(void) {
  cl_int err = CL_SUCCESS;
  wl_cl *cl = NULL;
  wl_kdtree kd;
  memset(&kd, 0, sizeof kd);
  cl_mem ph_buf = NULL, q_buf = NULL, qn_buf = NULL, mask_buf = NULL, out_buf = NULL,
         cnt_buf = NULL;
  cl_mem q_rnd = NULL, qn_rnd = NULL; /* sub-buffers: the random-order part */
  cl_kernel k_knn = NULL, k_radius = NULL;
  const uint32_t n = BENCH_KD_N, nq = BENCH_KD_Q + BENCH_KD_QR; /* coherent, then random */
  wl_photon *ph = malloc((size_t)n * sizeof *ph);
  cl_float4 *q = malloc((size_t)nq * sizeof *q), *qn = malloc((size_t)nq * sizeof *qn);
  cl_uint *mask = malloc((size_t)nq * sizeof *mask);
  if (!ph || !q || !qn || !mask) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  bk_photons(ph, n);
  if (getenv("WL_BENCH_KD_AB") && *getenv("WL_BENCH_KD_AB")) {
    int rc = bk_ab(ph, n, getenv("WL_BENCH_KD_AB"));
    free(ph);
    free(q);
    free(qn);
    free(mask);
    return rc;
  }
  for (uint32_t i = 0; i < nq; ++i) {
    double p[3], nr[3];
    bk_surface_point(p, nr);
    for (int k = 0; k < 3; ++k) q[i].s[k] = (float)p[k], qn[i].s[k] = (float)nr[k];
    q[i].s[3] = 0.01f; /* max_r2: 10 cm */
    qn[i].s[3] = 0.0f; /* flat */
    mask[i] = WL_PHF_ANY;
  }
  if (bk_sort_queries(q, qn, BENCH_KD_Q)) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(wl_cl_create(-1, NULL, &cl));
  bench_section("photons");

  /* build */
  cl_program prog = NULL;
  CL_CHECK(wl_cl_program(cl, "tests/kdtree_test.cl", "-DKD_MAX_K=50", &prog));
  CL_CHECK(wl_kdtree_init(cl, prog, &kd));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, (size_t)n * sizeof *ph, NULL, &ph_buf));
  double tb[BENCH_KD_RUNS], tc[BENCH_KD_RUNS], ts[BENCH_KD_RUNS], tq[BENCH_KD_RUNS];
  bk_radix rs;
  int unsorted = 0;
  if (bk_radix_init(&rs, n)) {
    bk_radix_free(&rs);
    err = WL_ERR_NOMEM;
    goto fail;
  }
  for (int r = -1; r < BENCH_KD_RUNS; ++r) { /* each build next to a sort: the same drift */
    double ms = 0.0;
    CL_CHECK(clEnqueueWriteBuffer(cl->queue, ph_buf, CL_TRUE, 0, (size_t)n * sizeof *ph, ph, 0,
                                  NULL, NULL));
    double c0 = bk_cpu_ms();
    CL_CHECK(wl_kdtree_build(cl, &kd, ph_buf, n, &ms));
    double sort_ms = bk_radix_run(&rs, &unsorted);
    if (r >= 0) tb[r] = ms, tc[r] = bk_cpu_ms() - c0, ts[r] = sort_ms, tq[r] = ms / sort_ms;
  }
  bk_radix_free(&rs);
  double build_ms = bk_med(tb, BENCH_KD_RUNS), build_cpu = bk_med(tc, BENCH_KD_RUNS);
  double load = -1.0;
  FILE *la = fopen("/proc/loadavg", "r");
  if (la) {
    if (fscanf(la, "%lf", &load) != 1) load = -1.0;
    fclose(la);
  }
  bench_row("kd-tree build, 2.2 M photons", build_ms, "ms",
            "median of %d; aim <= 100 ms; CPU time %.0f ms (all threads); load avg %.1f; "
            "scratch %.0f MiB",
            BENCH_KD_RUNS, build_cpu, load, (double)wl_kdtree_scratch_bytes(n) / 1048576.0);
  if (unsorted) {
    bench_row("radix sort, 2.2 M key/value pairs", NAN, "ms", "the sort came out unsorted");
  } else {
    bench_row("radix sort, 2.2 M key/value pairs", bk_med(ts, BENCH_KD_RUNS), "ms",
              "median of %d; host, 1 thread, LSD 4 x 8 bits, 32-bit keys and values; each "
              "right after a build", BENCH_KD_RUNS);
    bench_row("ratio kd build / radix sort", bk_med(tq, BENCH_KD_RUNS), "x",
              "median of the %d builds' ratios to the sort next to them; the issue's aim: "
              "100 ms where the sort takes 50 ms, <= 2", BENCH_KD_RUNS);
  }
  { /* the phases, each ended by clFinish (medians over separate profiled builds) */
    double phs[4][BENCH_KD_RUNS];
    kd.profile = 1;
    for (int r = 0; r < BENCH_KD_RUNS; ++r) {
      CL_CHECK(clEnqueueWriteBuffer(cl->queue, ph_buf, CL_TRUE, 0, (size_t)n * sizeof *ph, ph, 0,
                                    NULL, NULL));
      CL_CHECK(wl_kdtree_build(cl, &kd, ph_buf, n, NULL));
      for (int p = 0; p < 4; ++p) phs[p][r] = kd.phase_ms[p];
    }
    kd.profile = 0;
    double m[4];
    for (int p = 0; p < 4; ++p) m[p] = bk_med(phs[p], BENCH_KD_RUNS);
    bench_row("kd-tree build phases, sum", m[0] + m[1] + m[2] + m[3], "ms",
              "median of %d each: init %.1f, levels 0-%d %.1f, subtrees %.1f, top "
              "gather %.1f",
              BENCH_KD_RUNS, m[0], WL_KDTREE_HOST_LEVELS - 1, m[1], m[2], m[3]);
  }

  /* queries */
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, (size_t)nq * sizeof *q, q, &q_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, (size_t)nq * sizeof *qn, qn, &qn_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, (size_t)nq * sizeof *mask, mask, &mask_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, (size_t)nq * sizeof(cl_float4), NULL, &out_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, (size_t)nq * sizeof(cl_uint), NULL, &cnt_buf));
  cl_uint nn = n;
  const int ks[2] = {50, 100};
  cl_buffer_region reg = {BENCH_KD_Q * sizeof(cl_float4), BENCH_KD_QR * sizeof(cl_float4)};
  q_rnd = clCreateSubBuffer(q_buf, CL_MEM_READ_ONLY, CL_BUFFER_CREATE_TYPE_REGION, &reg, &err);
  CL_CHECK(err);
  qn_rnd = clCreateSubBuffer(qn_buf, CL_MEM_READ_ONLY, CL_BUFFER_CREATE_TYPE_REGION, &reg, &err);
  CL_CHECK(err);
  for (int i = 0; i < 2; ++i) {
    char opts[32];
    cl_program pk = NULL;
    cl_int kk = ks[i];
    snprintf(opts, sizeof opts, "-DKD_MAX_K=%d", ks[i]);
    CL_CHECK(wl_cl_program(cl, "tests/kdtree_test.cl", opts, &pk));
    CL_CHECK(wl_cl_kernel(cl, pk, "t_kd_knn_power", &k_knn));
    for (int order = 0; order < 2; ++order) {
      cl_uint nqq = order ? BENCH_KD_QR : BENCH_KD_Q;
      cl_mem bq = order ? q_rnd : q_buf, bn = order ? qn_rnd : qn_buf;
      double s = 0.0;
      char name[64];
      CL_CHECK(wl_cl_args(k_knn, 8, WL_ARG(ph_buf), WL_ARG(nn), WL_ARG(bq), WL_ARG(bn),
                          WL_ARG(mask_buf), WL_ARG(nqq), WL_ARG(kk), WL_ARG(out_buf)));
      CL_CHECK(bk_time(cl, k_knn, nqq, &s));
      snprintf(name, sizeof name, "k-NN queries, k=%d, %s", ks[i],
               order ? "random order" : "coherent");
      bench_row(name, (double)nqq / s / 1e6, "Mq/s",
                "median of %d; %u queries on 2.2 M photons, normal filter, max_r = 10 cm",
                BENCH_KD_QRUNS, nqq);
    }
    clReleaseKernel(k_knn);
    k_knn = NULL;
    { /* the coherent queries again through kd_knn_hint, as pm_precompute runs it */
      cl_uint run = WL_PM_PRE_RUN, nqq = BENCH_KD_Q;
      cl_float scale = WL_PM_PRE_HINT;
      double s = 0.0;
      char name[64];
      CL_CHECK(wl_cl_kernel(cl, pk, "t_kd_knn_hint_power", &k_knn));
      CL_CHECK(wl_cl_args(k_knn, 10, WL_ARG(ph_buf), WL_ARG(nn), WL_ARG(q_buf), WL_ARG(qn_buf),
                          WL_ARG(mask_buf), WL_ARG(nqq), WL_ARG(kk), WL_ARG(run), WL_ARG(scale),
                          WL_ARG(out_buf)));
      CL_CHECK(bk_time(cl, k_knn, (nqq + run - 1) / run, &s));
      snprintf(name, sizeof name, "k-NN queries, k=%d, coherent, hinted", ks[i]);
      bench_row(name, (double)nqq / s / 1e6, "Mq/s",
                "median of %d; the coherent queries, %u a work-item, each guessing %g x the "
                "last one's r^2 (kd_knn_hint, as pm_precompute)",
                BENCH_KD_QRUNS, run, (double)scale);
      clReleaseKernel(k_knn);
      k_knn = NULL;
    }
  }
  cl_uint nqq = BENCH_KD_Q;
  for (uint32_t i = 0; i < nq; ++i) q[i].s[3] = (float)(BENCH_KD_RADIUS_M * BENCH_KD_RADIUS_M);
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, q_buf, CL_TRUE, 0, (size_t)nq * sizeof *q, q, 0, NULL,
                                NULL));
  CL_CHECK(wl_cl_kernel(cl, prog, "t_kd_radius", &k_radius));
  CL_CHECK(wl_cl_args(k_radius, 8, WL_ARG(ph_buf), WL_ARG(nn), WL_ARG(q_buf), WL_ARG(qn_buf),
                      WL_ARG(mask_buf), WL_ARG(nqq), WL_ARG(cnt_buf), WL_ARG(out_buf)));
  {
    double s = 0.0;
    CL_CHECK(bk_time(cl, k_radius, nqq, &s));
    cl_uint *cnt = malloc((size_t)nqq * sizeof *cnt);
    double mean = 0.0;
    if (cnt && clEnqueueReadBuffer(cl->queue, cnt_buf, CL_TRUE, 0, (size_t)nqq * sizeof *cnt, cnt,
                                   0, NULL, NULL) == CL_SUCCESS)
      for (uint32_t i = 0; i < nqq; ++i) mean += cnt[i] / (double)nqq;
    free(cnt);
    bench_row("radius queries, r=2 cm, coherent", (double)nqq / s / 1e6, "Mq/s",
              "median of %d; %u queries, %.0f photons a query on average", BENCH_KD_QRUNS, nqq,
              mean);
  }
fail:
  if (err != CL_SUCCESS) fprintf(stderr, "bench_kdtree: %s\n", wl_cl_err_name(err));
  if (k_knn) clReleaseKernel(k_knn);
  if (k_radius) clReleaseKernel(k_radius);
  if (q_rnd) clReleaseMemObject(q_rnd);
  if (qn_rnd) clReleaseMemObject(qn_rnd);
  cl_mem *bs[6] = {&ph_buf, &q_buf, &qn_buf, &mask_buf, &out_buf, &cnt_buf};
  for (int i = 0; i < 6; ++i) wl_cl_release(cl, bs[i], 0);
  wl_kdtree_release(cl, &kd);
  if (cl) wl_cl_destroy(cl);
  free(ph);
  free(q);
  free(qn);
  free(mask);
  return err == CL_SUCCESS ? 0 : 1;
}

#ifdef BENCH_KDTREE_MAIN
#include <stdarg.h>
void bench_section(const char *section) { printf("[%s]\n", section); }
void bench_row(const char *name, double value, const char *unit, const char *fmt, ...) {
  char note[256] = "";
  va_list ap;
  va_start(ap, fmt);
  if (fmt) vsnprintf(note, sizeof note, fmt, ap);
  va_end(ap);
  printf("%-32s %12.3f %-6s %s\n", name, value, unit, note);
  fflush(stdout);
}
int main(void) { return bench_kdtree(); }
#endif
