/* test_env_light.c: next-event estimation of the environment (host/env_light.c,
 * kernels/shared/env.h, the WL_LIGHT_ENV case of lights.h and the MIS weight of pt_escape).
 *  - The sampling pdf against a histogram of samples: 4e5 directions from the device's
 *    env_sample, binned per table cell; each bin's expected count is N times the integral
 *    of the device's env_pdf over the cell (8 x 8 midpoint points in (phi, theta) with the
 *    sin theta of d omega): Pearson chi-square below its 1e-4 upper quantile. Done for the
 *    sky's table and for an image's (a bright patch on a dim field, rotated). Also: the
 *    returned pdf equals env_pdf at the sample (relative 1e-4: float atan2/acos at cell
 *    interiors), the pdf integrates to 1 (1e-4), no sample of the sky points down.
 *  - A Lambert plane (albedo 0.5, facing up) under a known environment, rendered by pt with
 *    the environment sampled (MIS with the cosine-sampled BSDF) and without: the image mean
 *    against rho/pi times the cosine-weighted integral of the environment computed here by
 *    quadrature (1024 x 512 midpoint points over the upper hemisphere; for the sky plus its
 *    sun's L Omega cos theta_s), within 4 standard errors of the image mean plus 2e-4
 *    relative (float accumulation): a constant environment image (L = 0.7: rho L exactly)
 *    and the Preetham sky (T 3, sun 40 deg high).
 *    Photons from the sky are not implemented (pm/sppm see the environment by escaping rays
 *    only), so only pt is checked. */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "env_light.h"
#include "image.h"
#include "sky.h"

#define PI 3.14159265358979323846
#define CHI_Z 3.72 /* upper-tail normal quantile of 1e-4 */
#define N_SAMPLES 400000
#define TMP_DIR "build/tests"

/* The tail (sky block and table) of the scene src with overrides; the table's offset. */
static float *scene_tail(const char *src, const char *const *sets, int nsets, size_t *n,
                         size_t *tab_at, wl_scene *sc) {
  char err[512];
  int rc = wl_scene_load_string(src, "env.json", ".", sets, nsets, sc, err, sizeof err);
  if (rc) fail_msg("scene: %s", err);
  float *t = NULL;
  double power;
  assert_int_equal(wl_env_tail(sc, &t, n, &power), CL_SUCCESS);
  assert_non_null(t);
  assert_true(power > 0);
  *tab_at = sc->sky.on ? WL_SKY_BLOCK : 0;
  return t;
}

/* Samples and pdfs of the table on the device; then the chi-square per cell. */
static void check_table(wl_cl *cl, const float *tab, size_t nf, int sky, const char *what) {
  int w = (int)tab[0], h = (int)tab[1];
  cl_uint n = N_SAMPLES, seed = 11;
  cl_kernel ks = wl_test_kernel(cl, "tests/env_test.cl", "t_env_sample");
  cl_kernel kp = wl_test_kernel(cl, "tests/env_test.cl", "t_env_pdf");
  cl_mem bt = wl_test_buffer(cl, nf * sizeof *tab, tab);
  cl_mem bo = wl_test_buffer(cl, n * sizeof(cl_float4), NULL);
  assert_int_equal(wl_cl_args(ks, 4, WL_ARG(bt), WL_ARG(n), WL_ARG(seed), WL_ARG(bo)), CL_SUCCESS);
  wl_test_run(cl, ks, n);
  cl_float4 *smp = malloc(n * sizeof *smp);
  float *pdf_at = malloc(n * sizeof *pdf_at);
  assert_true(smp && pdf_at);
  wl_test_read(cl, bo, n * sizeof *smp, smp);
  /* env_pdf at the samples */
  cl_mem bp = wl_test_buffer(cl, n * sizeof(float), NULL);
  assert_int_equal(wl_cl_args(kp, 4, WL_ARG(bt), WL_ARG(bo), WL_ARG(n), WL_ARG(bp)), CL_SUCCESS);
  wl_test_run(cl, kp, n);
  wl_test_read(cl, bp, n * sizeof(float), pdf_at);
  double *obs = calloc((size_t)w * h, sizeof *obs), *ex = calloc((size_t)w * h, sizeof *ex);
  assert_true(obs && ex);
  int mismatched = 0, down = 0;
  for (cl_uint i = 0; i < n; ++i) {
    double x = smp[i].s[0], y = smp[i].s[1], z = smp[i].s[2];
    double th = acos(fmax(-1.0, fmin(1.0, y))), ph = atan2(z, x);
    if (ph < 0) ph += 2 * PI;
    int r = (int)(th / PI * h), c = (int)(ph / (2 * PI) * w);
    r = r < 0 ? 0 : (r >= h ? h - 1 : r), c = c < 0 ? 0 : (c >= w ? w - 1 : c);
    obs[r * w + c] += 1;
    mismatched += fabs(pdf_at[i] - smp[i].s[3]) > 1e-4 * smp[i].s[3];
    down += y < 0;
  }
  /* the device pdf over each cell: 8 x 8 midpoints, d omega = sin theta dtheta dphi */
  enum { Q = 8 };
  cl_uint nq = (cl_uint)(w * h * Q * Q);
  cl_float4 *qd = malloc(nq * sizeof *qd);
  float *qp = malloc(nq * sizeof *qp);
  double *qw = malloc(nq * sizeof *qw);
  assert_true(qd && qp && qw);
  for (int r = 0, k = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      for (int a = 0; a < Q; ++a)
        for (int b = 0; b < Q; ++b, ++k) {
          double th = PI * (r + (a + 0.5) / Q) / h, ph = 2 * PI * (c + (b + 0.5) / Q) / w;
          qd[k].s[0] = (float)(sin(th) * cos(ph)), qd[k].s[1] = (float)cos(th);
          qd[k].s[2] = (float)(sin(th) * sin(ph)), qd[k].s[3] = 0;
          qw[k] = sin(th) * (PI / h / Q) * (2 * PI / w / Q);
        }
  cl_mem bq = wl_test_buffer(cl, nq * sizeof *qd, qd), bqp = wl_test_buffer(cl, nq * sizeof(float), NULL);
  assert_int_equal(wl_cl_args(kp, 4, WL_ARG(bt), WL_ARG(bq), WL_ARG(nq), WL_ARG(bqp)), CL_SUCCESS);
  wl_test_run(cl, kp, nq);
  wl_test_read(cl, bqp, nq * sizeof(float), qp);
  double total = 0;
  for (cl_uint k = 0; k < nq; ++k) {
    ex[k / (Q * Q)] += n * qp[k] * qw[k];
    total += qp[k] * qw[k];
  }
  int dof;
  double chi = wl_test_chi2(obs, ex, w * h, &dof), crit = wl_test_chi2_crit(dof, CHI_Z);
  printf("  %s: chi2 %.1f (%d dof, critical %.1f), integral of the pdf %.6f, %d pdf mismatches, "
         "%d samples down\n", what, chi, dof, crit, total, mismatched, down);
  assert_true(chi < crit);
  assert_true(fabs(total - 1) < 1e-4);
  assert_true(mismatched <= (int)(1e-5 * n)); /* samples within rounding of a cell edge */
  if (sky) assert_int_equal(down, 0);
  cl_mem *bs[5] = {&bt, &bo, &bp, &bq, &bqp};
  for (int i = 0; i < 5; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(ks), clReleaseKernel(kp);
  free(smp), free(pdf_at), free(obs), free(ex), free(qd), free(qp), free(qw);
}

#define PLANE_SCENE(bg, spp)                                                                \
  "{\"camera\":{\"position\":[0,1,0],\"look_at\":[0,0,0.001],\"up\":[0,0,1],\"fov_deg\":40}," \
  "\"film\":{\"width\":24,\"height\":24,\"spp\":" spp "},\"integrator\":{\"type\":\"pt\","   \
  "\"max_depth\":2,\"seed\":3},\"background\":" bg ",\"materials\":[{\"name\":\"g\","          \
  "\"type\":\"lambert\",\"albedo\":0.5}],\"shapes\":[{\"type\":\"quad\",\"material\":\"g\","  \
  "\"corners\":[[-50,0,-50],[-50,0,50],[50,0,50],[50,0,-50]]}]}"
#define SKY_BG \
  "{\"sky\":\"preetham\",\"turbidity\":3,\"sun\":{\"elevation_deg\":40,\"azimuth_deg\":60},\"resolution\":[32,16],\"sample\":true}"

static void test_env_sampling_pdf(void **state) {
  /* the sky's and an image's table: samples against the pdf (chi-square), pdf consistent */
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  size_t n, at;
  float *t = scene_tail(PLANE_SCENE(SKY_BG, "1"), NULL, 0, &n, &at, &sc);
  assert_int_equal(n - at, wl_env_table_floats(32, 16));
  check_table(cl, t + at, n - at, 1, "sky table 32x16");
  free(t);
  wl_scene_free(&sc);
  /* an image: a dim field with a bright patch, rotated by 100 degrees */
  enum { IW = 64, IH = 32 };
  static float px[IW * IH * 3];
  for (int y = 0; y < IH; ++y)
    for (int x = 0; x < IW; ++x)
      for (int c = 0; c < 3; ++c)
        px[(y * IW + x) * 3 + c] = (x > 40 && x < 46 && y > 5 && y < 12) ? 50.0f : 0.2f + 0.01f * c;
  char err[256];
  assert_int_equal(wl_image_write(TMP_DIR "/env_patch.exr", IW, IH, 3, px, NULL, 0, 0, err, sizeof err), 0);
  t = scene_tail(PLANE_SCENE("{\"file\":\"" TMP_DIR "/env_patch.exr\",\"rotation_deg\":100,"
                             "\"sample\":true,\"resolution\":[48,24]}", "1"),
                 NULL, 0, &n, &at, &sc);
  check_table(cl, t + at, n - at, 0, "image table 48x24");
  free(t);
  wl_scene_free(&sc);
}

/* rho/pi times the cosine-weighted integral of the scene's sky over the upper hemisphere,
 * plus its sun (L Omega cos theta_s); channel c */
static double sky_plane_radiance(const wl_scene *sc, int c) {
  wl_sky_model m;
  assert_int_equal(wl_sky_setup(sc->sky.turbidity, sc->sky.sun_dir, &m), 0);
  enum { NP = 1024, NT = 512 };
  double e = 0;
  for (int i = 0; i < NT; ++i) {
    double th = 0.5 * PI * (i + 0.5) / NT;
    for (int j = 0; j < NP; ++j) {
      double ph = 2 * PI * (j + 0.5) / NP, d[3] = {sin(th) * cos(ph), cos(th), sin(th) * sin(ph)}, rgb[3];
      wl_sky_rgb(&m, d, sc->sky.scale, rgb);
      e += rgb[c] * cos(th) * sin(th) * (0.5 * PI / NT) * (2 * PI / NP);
    }
  }
  const wl_light *sun = &sc->lights[sc->sky.sun_light];
  e += sun->radiance.s[c] * sun->n_area.s[3] * sc->sky.sun_dir[1];
  return 0.5 / PI * e;
}

static void render_plane(wl_cl *cl, const char *json, const char *sample, double want[3],
                         double *se_out) {
  wl_scene sc;
  wl_render_stats st;
  const char *sets[1] = {sample};
  float *img = wl_test_render_json(cl, json, sets, 1, &sc, &st);
  double worst = 0, se_sum = 0;
  for (int c = 0; c < 3; ++c) {
    double mean, se;
    wl_test_image_mean(img, 24 * 24, c, &mean, &se);
    double w = want[c] > 0 ? want[c] : (sc.sky.on ? sky_plane_radiance(&sc, c) : 0);
    want[c] = w;
    double dev = fabs(mean - w) / (4 * se + 2e-4 * w);
    printf("  %-22s ch %d: %.6g (expected %.6g, se %.2g)\n", sample, c, mean, w, se);
    worst = fmax(worst, dev), se_sum += se / w;
  }
  *se_out = se_sum / 3;
  free(img);
  wl_scene_free(&sc);
  assert_true(worst < 1.0);
}

static void test_env_lambert_plane(void **state) {
  /* pt's Lambert plane under a constant image and under the sky, with and without the
   * environment sampled, against rho/pi x the cosine-weighted quadrature */
  wl_cl *cl = wl_test_cl(state);
  static float px[8 * 4 * 3];
  for (int i = 0; i < 8 * 4 * 3; ++i) px[i] = 0.7f;
  char err[256];
  assert_int_equal(wl_image_write(TMP_DIR "/env_const.exr", 8, 4, 3, px, NULL, 0, 0, err, sizeof err), 0);
  const char *cjson = PLANE_SCENE("{\"file\":\"" TMP_DIR "/env_const.exr\",\"resolution\":[16,8]}", "16");
  double want[3] = {0.35, 0.35, 0.35}, se_on, se_off;
  render_plane(cl, cjson, "background.sample=true", want, &se_on);
  render_plane(cl, cjson, "background.sample=false", want, &se_off);
  double sky[3] = {0, 0, 0};
  render_plane(cl, PLANE_SCENE(SKY_BG, "16"), "background.sample=true", sky, &se_on);
  render_plane(cl, PLANE_SCENE(SKY_BG, "16"), "background.sample=false", sky, &se_off);
  printf("  sky: relative standard error %.3g sampled, %.3g not\n", se_on, se_off);
}

/* Mean and standard error of channel c of the plane under json with the override set. */
static void plane_stats(wl_cl *cl, const char *json, const char *set, double m[3], double se[3]) {
  wl_scene sc;
  wl_render_stats st;
  const char *sets[1] = {set};
  float *img = wl_test_render_json(cl, json, sets, 1, &sc, &st);
  for (int c = 0; c < 3; ++c) wl_test_image_mean(img, 24 * 24, c, &m[c], &se[c]);
  free(img);
  wl_scene_free(&sc);
}

static void test_env_bright_patch(void **state) {
  /* under the dim field with a bright patch (env_patch.exr of the first test), sampling the
   * image agrees with not sampling it (within 4 combined standard errors) and lowers the
   * standard error by more than 2x (the patch, 0.2 % of the sphere, gives ~80 % of the
   * light: cosine sampling rarely finds it) */
  wl_cl *cl = wl_test_cl(state);
  const char *json = PLANE_SCENE("{\"file\":\"" TMP_DIR "/env_patch.exr\",\"rotation_deg\":100,"
                                 "\"resolution\":[128,64]}", "16");
  double m1[3], s1[3], m0[3], s0[3];
  plane_stats(cl, json, "background.sample=true", m1, s1);
  plane_stats(cl, json, "background.sample=false", m0, s0);
  for (int c = 0; c < 3; ++c) {
    printf("  patch ch %d: sampled %.5g (se %.2g), not %.5g (se %.2g)\n", c, m1[c], s1[c], m0[c], s0[c]);
    assert_true(fabs(m1[c] - m0[c]) < 4 * sqrt(s1[c] * s1[c] + s0[c] * s0[c]));
    assert_true(s1[c] * 2 < s0[c]);
  }
}

int main(void) {
  const struct CMUnitTest t[] = {cmocka_unit_test(test_env_sampling_pdf),
                                 cmocka_unit_test(test_env_lambert_plane),
                                 cmocka_unit_test(test_env_bright_patch)};
  return cmocka_run_group_tests_name("env_light", t, wl_test_cl_setup, wl_test_cl_teardown);
}
