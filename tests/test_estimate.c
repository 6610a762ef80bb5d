/* test_estimate.c: the renderer's half-buffer error estimate (stats.estimated_relmse, from the
 * even and odd pass films) and the stopping rules of wl_render_limited.
 *  - the estimate tracks the true relMSE against a long reference render (other seed) within
 *    a factor of 2: median ratio over 5 seeds in [0.5, 2], and every ratio in [0.25, 4], at
 *    32 spp (at 8 spp this scene's caustic fireflies make it over-estimate ~2x, compare.h);
 *  - --target-error stops early at an even pass count once the estimate is below the target;
 *  - --time stops after at least one pass and well before film.spp;
 *  - the parts: pt's bias part is 0 and the total its variance part; pm's parts both exist
 *    (precompute on) and a target stops it, without precompute its bias part is not
 *    estimated (-1), so is the total, and no target stops it; sppm's parts exist from 4
 *    passes on (-1 before), sum to the total, and --target-error compares the sum: on a box
 *    with a large bias (initial radius 0.6 m in a 2 m box), a target halfway between the
 *    16-pass variance part and total, which the variance alone reaches in fewer passes,
 *    must not stop the render with a total above the target.
 *  - pm's error sums in kd_splat_sum (kernels/tests/est_test.cl), on synthetic photon maps:
 *    the Richardson term is the kernel's bias for a density of known Laplacian, the photon
 *    halves' d^2 is the estimate's variance and 16 g0 g1 its squared bias over independent
 *    photon sets; wl_estimate_pm_parts assembles them as estimate.h says.
 * Scene: scenes/tiny_pool.json (64x64, caustics through the water: heavy-tailed noise, the
 * hard case for the estimate). The reference takes about 7 s of the ~10 s this file runs. */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "compare.h"
#include "estimate.h"
#include "kdtree.h"
#include "maths.h"
#include "pathtrace.h"
#include "scene.h"

#define SCENE "scenes/tiny_pool.json"
#define REF_SPP "film.spp=1024"
#define TEST_SPP "film.spp=32"
#define NSEEDS 5
#define FACTOR 2.0 /* the tolerance on the median ratio */

/* Renders SCENE with the --set overrides. */
static float *render(wl_cl *cl, const char *const *sets, int nsets, const wl_render_limits *lim,
                     wl_scene *sc, wl_render_stats *st) {
  return wl_test_render_file(cl, SCENE, sets, nsets, lim, sc, st);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static void test_estimate_tracks_true_relmse(void **state) {
  /* over 5 seeds at 32 spp: estimate / relMSE(render, 1024-spp reference) has its median in
   * [1/2, 2] and no seed outside [1/4, 4] */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *ref_sets[] = {REF_SPP, "integrator.seed=1000"};
  float *ref = render(cl, ref_sets, 2, NULL, &sc, &st);
  const int w = sc.width, h = sc.height;
  wl_scene_free(&sc);
  double ratio[NSEEDS];
  for (int k = 0; k < NSEEDS; ++k) {
    char seed[64];
    snprintf(seed, sizeof seed, "integrator.seed=%d", 11 + k);
    const char *sets[] = {TEST_SPP, seed};
    float *img = render(cl, sets, 2, NULL, &sc, &st);
    wl_compare_metrics m;
    assert_int_equal(wl_compare_images(img, ref, w, h, 3, WL_COMPARE_THRESHOLD, &m), 0);
    assert_true(st.estimated_relmse > 0);
    ratio[k] = st.estimated_relmse / m.relmse;
    print_message("seed %d: estimated relMSE %.4g, true %.4g, ratio %.3f\n", 11 + k,
                  st.estimated_relmse, m.relmse, ratio[k]);
    assert_true(ratio[k] > 1.0 / (2 * FACTOR) && ratio[k] < 2 * FACTOR);
    free(img);
    wl_scene_free(&sc);
  }
  qsort(ratio, NSEEDS, sizeof ratio[0], cmp_double);
  assert_true(ratio[NSEEDS / 2] >= 1.0 / FACTOR && ratio[NSEEDS / 2] <= FACTOR);
  free(ref);
}

static void test_estimate_needs_two_passes(void **state) {
  /* one pass: no estimate (-1), stop reason spp */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=1"};
  free(render(cl, sets, 1, NULL, &sc, &st));
  assert_true(st.estimated_relmse == -1);
  assert_int_equal(st.stop, WL_STOP_SPP);
  wl_scene_free(&sc);
}

static void test_estimate_target_error_stops_early(void **state) {
  /* film.spp=256 with 4x the 8-spp estimate as the target (about what 2 passes give): stops
   * at an even count below 64, by target_error, with the final estimate <= the target */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets8[] = {"film.spp=8"};
  free(render(cl, sets8, 1, NULL, &sc, &st));
  wl_scene_free(&sc);
  const double target = st.estimated_relmse * 4; /* about what 2 passes give */
  const char *sets[] = {"film.spp=256"};
  wl_render_limits lim = {0, target};
  free(render(cl, sets, 1, &lim, &sc, &st));
  print_message("target %.4g: stopped after %d passes, estimate %.4g, %d checks\n", target,
                st.spp_done, st.estimated_relmse, st.estimate_checks);
  assert_int_equal(st.stop, WL_STOP_TARGET);
  assert_true(st.spp_done >= 2 && st.spp_done < 64 && st.spp_done % 2 == 0);
  assert_true(st.estimated_relmse <= target);
  assert_int_equal(st.estimate_checks, st.spp_done / 2);
  wl_scene_free(&sc);
}

static void test_estimate_time_budget_stops(void **state) {
  /* 0.05 s budget against 100000 passes: stops by time after >= 1 pass, far below the cap */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=100000"};
  wl_render_limits lim = {0.05, 0};
  free(render(cl, sets, 1, &lim, &sc, &st));
  print_message("time budget 0.05 s: %d passes in %.3f s\n", st.spp_done, st.render_s);
  assert_int_equal(st.stop, WL_STOP_TIME);
  assert_true(st.spp_done >= 1 && st.spp_done < 100000);
  assert_true(st.render_s < 2.0); /* one pass of 64x64 takes ~10 ms; generous for a busy box */
  wl_scene_free(&sc);
}


static void test_estimate_parts_pt(void **state) {
  /* pt, 4 passes: bias part exactly 0 (unbiased), total = variance part > 0 */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=4"};
  free(render(cl, sets, 1, NULL, &sc, &st));
  assert_true(st.estimated_relmse_bias == 0);
  assert_true(st.estimated_relmse_variance > 0);
  assert_true(st.estimated_relmse == st.estimated_relmse_variance);
  wl_scene_free(&sc);
}

static void test_estimate_pm_parts(void **state) {
  /* pm (precompute on), 4 passes with a target of 1e6: both parts known (bias >= 0), summing
   * to the total, and the target stops it at 2 passes; without a target (nor
   * pm_error_estimate) the sums are compiled out and the bias part is -1; with
   * integrator.precompute false the bias part and the total are -1 (not estimated) and the
   * target never stops it */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets[] = {"film.spp=4", "integrator.type=\"pm\"", "integrator.global_photons=20000",
                        "integrator.caustic_photons=20000", "film.width=16", "film.height=16",
                        "integrator.precompute=false"};
  wl_render_limits lim = {0, 1e6};
  free(render(cl, sets, 6, &lim, &sc, &st));
  print_message("pm: variance %.4g + bias %.4g = %.4g, %d passes\n", st.estimated_relmse_variance,
                st.estimated_relmse_bias, st.estimated_relmse, st.spp_done);
  assert_true(st.estimated_relmse_bias >= 0);
  assert_true(st.estimated_relmse_variance > 0);
  assert_true(st.estimated_relmse == st.estimated_relmse_variance + st.estimated_relmse_bias);
  assert_int_equal(st.stop, WL_STOP_TARGET);
  assert_int_equal(st.spp_done, 2);
  wl_scene_free(&sc);
  free(render(cl, sets, 6, NULL, &sc, &st)); /* not asked for: compiled out, not estimated */
  assert_non_null(strstr(st.options, "-DWL_PM_BIAS_EST=0"));
  assert_true(st.estimated_relmse_bias == -1 && st.estimated_relmse == -1);
  wl_scene_free(&sc);
  free(render(cl, sets, 7, &lim, &sc, &st));
  assert_true(st.estimated_relmse_bias == -1);
  assert_true(st.estimated_relmse == -1);
  assert_true(st.estimated_relmse_variance > 0);
  assert_int_equal(st.stop, WL_STOP_SPP);
  assert_int_equal(st.spp_done, 4);
  wl_scene_free(&sc);
}


/* ---- pm's error sums (kd_splat_sum with WL_PM_BIAS_EST, kernels/tests/est_test.cl) ----
 * A plane z = 0 tiled with cells of side CELL, the photon density in each cell
 * f = F0 (1 + A (dx^2 + dy^2)) around its centre (Laplacian 4 A F0), every photon's disc of
 * the same radius R, one query at each cell's centre (its disc inside the cell). The
 * estimate's mean there is F0 (1 + A m2) exactly, m2 the kernel's mean |u|^2 (box: R^2 / 2;
 * cone: R^2 (1/4 - 1/(5 k)) / (1/2 - 1/(3 k))): a quadratic density has no r^4 term, so the
 * Richardson bias 2 (E(R) - E(R / sqrt 2)) = 2 (g0 + g1) is the kernel's bias F0 A m2. */
#define EST_CELL 0.7
#define EST_R 0.3
#define EST_F0 1.0
#define EST_A (0.5 / (EST_R * EST_R))

static double est_density(double x, double y) {
  const double dx = x - (floor(x / EST_CELL) + 0.5) * EST_CELL;
  const double dy = y - (floor(y / EST_CELL) + 0.5) * EST_CELL;
  return EST_F0 * (1 + EST_A * (dx * dx + dy * dy));
}

static double est_m2(double cone_k) {
  if (!(cone_k > 0)) return EST_R * EST_R / 2;
  return EST_R * EST_R * (0.25 - 1 / (5 * cone_k)) / (0.5 - 1 / (3 * cone_k));
}

/* splitmix64 -> [0, 1) */
static double est_u01(uint64_t *s) {
  uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

/* The queries' outputs (4 float4 each: estimate, d, g0, g1) for the n photons ph (host
 * order; the kd-tree build reorders a copy) over cells x cells, all discs of radius EST_R. */
static cl_float4 *est_splat(wl_cl *cl, wl_photon *ph, cl_uint n, int cells, float cone_k) {
  wl_kdtree kd;
  assert_int_equal(wl_kdtree_init_own(cl, &kd), CL_SUCCESS);
  cl_mem bp = wl_test_buffer(cl, n * sizeof *ph, ph);
  assert_int_equal(wl_kdtree_build(cl, &kd, bp, n, NULL), CL_SUCCESS);
  wl_test_read(cl, bp, n * sizeof *ph, ph);
  /* reach boxes as host/precompute.c makes them, every r^2 = EST_R^2 */
  cl_float4 *reach = malloc(2 * (size_t)n * sizeof *reach);
  assert_non_null(reach);
  const float r = (float)EST_R;
  for (cl_uint i = n; i-- > 0;) {
    cl_float4 *lo = &reach[2 * (size_t)i], *hi = lo + 1;
    for (int a = 0; a < 3; ++a) lo->s[a] = ph[i].pos.s[a] - r, hi->s[a] = ph[i].pos.s[a] + r;
    lo->s[3] = r * r, hi->s[3] = 0;
    for (uint64_t c = 2 * (uint64_t)i + 1; c <= 2 * (uint64_t)i + 2 && c < n; ++c)
      for (int a = 0; a < 3; ++a) {
        lo->s[a] = fminf(lo->s[a], reach[2 * c].s[a]);
        hi->s[a] = fmaxf(hi->s[a], reach[2 * c + 1].s[a]);
      }
  }
  const cl_uint nq = (cl_uint)(cells * cells);
  cl_float4 *q = calloc(nq, sizeof *q), *out = malloc(4 * (size_t)nq * sizeof *out);
  assert_true(q && out);
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      q[j * cells + i].s[0] = (float)((i + 0.5) * EST_CELL);
      q[j * cells + i].s[1] = (float)((j + 0.5) * EST_CELL);
    }
  cl_mem br = wl_test_buffer(cl, 2 * (size_t)n * sizeof *reach, reach);
  cl_mem bq = wl_test_buffer(cl, nq * sizeof *q, q);
  cl_mem bo = wl_test_buffer(cl, 4 * (size_t)nq * sizeof *out, NULL);
  cl_kernel k = wl_test_kernel(cl, "tests/est_test.cl", "t_splat_err");
  assert_int_equal(wl_cl_args(k, 7, WL_ARG(bp), WL_ARG(br), WL_ARG(n), WL_ARG(bq), WL_ARG(nq),
                              WL_ARG(cone_k), WL_ARG(bo)),
                   CL_SUCCESS);
  wl_test_run(cl, k, nq);
  wl_test_read(cl, bo, 4 * (size_t)nq * sizeof *out, out);
  clReleaseKernel(k);
  clReleaseMemObject(bp), clReleaseMemObject(br), clReleaseMemObject(bq), clReleaseMemObject(bo);
  wl_kdtree_release(cl, &kd);
  free(reach);
  free(q);
  return out;
}

/* A photon at (x, y, 0), arrived from +z, of power p (grey). */
static wl_photon est_photon(double x, double y, double p) {
  wl_photon ph;
  const double down[3] = {0, 0, -1};
  ph.pos.s[0] = (float)x, ph.pos.s[1] = (float)y, ph.pos.s[2] = 0;
  ph.pos.s[3] = wl_test_u2f(WL_PHF_INDIRECT);
  for (int c = 0; c < 3; ++c) ph.power.s[c] = (float)p;
  ph.power.s[3] = wl_test_u2f(wl_photon_pack_dir(down));
  return ph;
}

static void test_estimate_pm_richardson_matches_laplacian(void **state) {
  /* jittered-grid photons (each cell of side h one photon of power f h^2: the estimate's
   * mean is the kernel's integral), box and cone (k = 1.1) filters, 64 queries: the mean
   * estimate is F0 (1 + A m2) within 1 %, and the mean Richardson term 2 (g0 + g1) is the
   * kernel's bias F0 A m2 within 5 % */
  wl_cl *cl = wl_test_cl(state);
  const int cells = 8;
  const double side = cells * EST_CELL, h = EST_R / 20;
  const int m = (int)floor(side / h);
  const cl_uint n = (cl_uint)(m * m);
  wl_photon *ph = malloc(n * sizeof *ph);
  assert_non_null(ph);
  const float cones[2] = {0.0f, 1.1f};
  for (int ci = 0; ci < 2; ++ci) {
    uint64_t seed = 7;
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        const double x = (i + est_u01(&seed)) * h, y = (j + est_u01(&seed)) * h;
        ph[j * m + i] = est_photon(x, y, est_density(x, y) * h * h);
      }
    cl_float4 *out = est_splat(cl, ph, n, cells, cones[ci]);
    double se = 0, sd = 0;
    for (int qi = 0; qi < cells * cells; ++qi) {
      se += out[4 * qi].s[0];
      sd += 2 * (out[4 * qi + 2].s[0] + out[4 * qi + 3].s[0]);
    }
    se /= cells * cells, sd /= cells * cells;
    const double bias = EST_F0 * EST_A * est_m2(cones[ci]);
    print_message("cone_k %.1f: mean estimate %.5f (expected %.5f), Richardson bias %.5f "
                  "(expected %.5f)\n", cones[ci], se, EST_F0 + bias, sd, bias);
    assert_true(fabs(se - (EST_F0 + bias)) < 0.01 * (EST_F0 + bias));
    assert_true(fabs(sd - bias) < 0.05 * bias);
    free(out);
  }
  free(ph);
}

static void test_estimate_pm_halves_unbiased(void **state) {
  /* independent random photons (uniform positions, power proportional to f), 32 x 32
   * queries with disjoint discs of about 200 photons: over the queries, mean(d^2) is the
   * estimate's variance within 15 %, mean(16 g0 g1) is the squared mean Richardson bias
   * within 15 % and 4 standard errors, and that bias is the kernel's (F0 A m2, 10 %) */
  wl_cl *cl = wl_test_cl(state);
  const int cells = 32;
  const double side = cells * EST_CELL, per_area = 200 / (WL_PI * EST_R * EST_R);
  const cl_uint n = (cl_uint)(per_area * side * side);
  wl_photon *ph = malloc(n * sizeof *ph);
  assert_non_null(ph);
  uint64_t seed = 11;
  for (cl_uint i = 0; i < n; ++i) {
    const double x = est_u01(&seed) * side, y = est_u01(&seed) * side;
    ph[i] = est_photon(x, y, est_density(x, y) / per_area);
  }
  cl_float4 *out = est_splat(cl, ph, n, cells, 0.0f);
  const int nq = cells * cells;
  double se = 0, se2 = 0, sd2 = 0, sD = 0, sp = 0, sp2 = 0;
  for (int qi = 0; qi < nq; ++qi) {
    const double e = out[4 * qi].s[0], d = out[4 * qi + 1].s[0];
    const double g0 = out[4 * qi + 2].s[0], g1 = out[4 * qi + 3].s[0], p = 16 * g0 * g1;
    se += e, se2 += e * e, sd2 += d * d, sD += 2 * (g0 + g1), sp += p, sp2 += p * p;
  }
  const double mean = se / nq, var = (se2 - nq * mean * mean) / (nq - 1), vd = sd2 / nq;
  const double D = sD / nq, b2 = sp / nq, b2_se = sqrt((sp2 / nq - b2 * b2) / nq);
  const double bias = EST_F0 * EST_A * est_m2(0);
  print_message("variance over queries %.4g, mean d^2 %.4g (ratio %.3f); mean D %.4f "
                "(kernel bias %.4f), D^2 %.4g, mean 16 g0 g1 %.4g +- %.2g (ratio %.3f)\n",
                var, vd, vd / var, D, bias, D * D, b2, b2_se, b2 / (D * D));
  assert_true(fabs(vd / var - 1) < 0.15);
  assert_true(fabs(D - bias) < 0.1 * bias);
  assert_true(fabs(b2 - D * D) < 0.15 * D * D && fabs(b2 - D * D) < 4 * b2_se);
  free(out);
  free(ph);
}

static void test_estimate_pm_parts_assemble(void **state) {
  /* wl_estimate_pm_parts on two made-up pixels of 4 samples (2 a half): the variance part is
   * the half-image term plus (d / n)^2, the bias part 16 (g0 / n)(g1 / n), each over
   * A B + 0.01, means over the 6 values; a negative product sum clamps the bias part at 0 */
  (void)state;
  float film[8] = {2, 2, 2, 4, 4, 4, 4, 4}, odd[8] = {1, 1, 1, 2, 2, 2, 2, 2};
  float err[24] = {0};
  for (int c = 0; c < 3; ++c) {
    err[c] = 0.4f;                    /* pixel 0: d = 0.1 a sample */
    err[4 + c] = 0.2f, err[8 + c] = 0.4f; /* g0 = 0.05, g1 = 0.1 */
  }
  double var, bias;
  wl_estimate_pm_parts(film, odd, err, 2, &var, &bias);
  const double t2a = 0.25 + WL_RELMSE_EPS, t2b = 1 + WL_RELMSE_EPS;
  assert_float_equal(var, 3 * (0.01 / t2a) / 6, 1e-9);
  assert_float_equal(bias, 3 * (16 * 0.05 * 0.1 / t2a) / 6, 1e-9);
  for (int c = 0; c < 3; ++c) err[12 + 4 + c] = 0.4f, err[12 + 8 + c] = -4.0f; /* g0 g1 < 0 */
  wl_estimate_pm_parts(film, odd, err, 2, &var, &bias);
  const double sb = 3 * 16 * 0.05 * 0.1 / t2a + 3 * 16 * 0.1 * -1.0 / t2b;
  assert_true(sb < 0);
  assert_true(bias == 0);
  float none[4] = {1, 1, 1, 1}, zero4[4] = {0}; /* one pass: no halves */
  wl_estimate_pm_parts(none, zero4, err, 1, &var, &bias);
  assert_true(var == -1 && bias == -1);
}

#define BOX "tests/scenes/est_box.json"

static void test_estimate_sppm_parts_and_target(void **state) {
  /* sppm on the box with a 0.6 m initial radius: 3 passes: no bias part, no total; 16: both
   * parts, summing to the total, a bias part > 0; then a target between the variance part and
   * the total, which the variance alone reaches before 16 passes: any stop by it has a total
   * <= the target */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_render_stats st;
  const char *sets3[] = {"integrator.type=\"sppm\"", "integrator.initial_radius=0.6",
                         "integrator.photons_per_pass=20000", "film.width=16", "film.height=16",
                         "film.spp=3"};
  free(wl_test_render_file(cl, BOX, sets3, 6, NULL, &sc, &st));
  wl_scene_free(&sc);
  assert_true(st.estimated_relmse_variance > 0);
  assert_true(st.estimated_relmse_bias == -1 && st.estimated_relmse == -1);
  const char *sets16[] = {"integrator.type=\"sppm\"", "integrator.initial_radius=0.6",
                          "integrator.photons_per_pass=20000", "film.width=16",
                          "film.height=16", "film.spp=16"};
  free(wl_test_render_file(cl, BOX, sets16, 6, NULL, &sc, &st));
  wl_scene_free(&sc);
  print_message("sppm box, 16 passes: variance %.4g + bias %.4g = %.4g\n",
                st.estimated_relmse_variance, st.estimated_relmse_bias, st.estimated_relmse);
  assert_true(st.estimated_relmse_bias > 0);
  assert_true(fabs(st.estimated_relmse - st.estimated_relmse_variance -
                   st.estimated_relmse_bias) <= 1e-12 * st.estimated_relmse);
  wl_render_limits lim = {0, st.estimated_relmse_variance + st.estimated_relmse_bias / 2};
  free(wl_test_render_file(cl, BOX, sets16, 6, &lim, &sc, &st));
  wl_scene_free(&sc);
  print_message("target %.4g: stopped by %s after %d passes, total %.4g (variance %.4g)\n",
                lim.target_relmse, wl_stop_names[st.stop], st.spp_done, st.estimated_relmse,
                st.estimated_relmse_variance);
  if (st.stop == WL_STOP_TARGET) assert_true(st.estimated_relmse <= lim.target_relmse);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_estimate_needs_two_passes),
      cmocka_unit_test(test_estimate_target_error_stops_early),
      cmocka_unit_test(test_estimate_time_budget_stops),
      cmocka_unit_test(test_estimate_parts_pt),
      cmocka_unit_test(test_estimate_pm_parts),
      cmocka_unit_test(test_estimate_pm_richardson_matches_laplacian),
      cmocka_unit_test(test_estimate_pm_halves_unbiased),
      cmocka_unit_test(test_estimate_pm_parts_assemble),
      cmocka_unit_test(test_estimate_sppm_parts_and_target),
      cmocka_unit_test(test_estimate_tracks_true_relmse),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER")); /* one test */
  return cmocka_run_group_tests_name("estimate", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
