/* test_render.c: whole renders through wl_render() checked against independent answers.
 *  - white furnace: a Lambert albedo-1 sphere inside a uniform unit emitter reads 1 within
 *    3 sigma (NEE, MIS, Russian roulette all unbiased); a dielectric sphere never gains;
 *  - radiance across water: looking up from under a flat water surface at a unit sky gives
 *    R + (1 - R) n^2 (the (n_t/n_i)^2 radiance law), R from the double Fresnel formula;
 *  - direct light: a Lambert floor under a square emitter matches albedo/pi times the
 *    irradiance integrated numerically over the light (double, 400x400 midpoint rule);
 *  - determinism: the same scene and seed give a bit-identical image, another seed does not.
 * Spheres are written as flat-shaded inline triangles (a subdivided octahedron) so that the
 * shading and geometric normals agree and the furnace's answer is exactly 1. */
#define _POSIX_C_SOURCE 200809L /* setenv */
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include "image.h"
#include "pathtrace.h"
#include "scene.h"

#define PI 3.14159265358979323846

static char *furnace_scene(const char *ball_material_json) {
  sbuf b = sb_new();
  sb_printf(&b, "{\"camera\":{\"position\":[0,0,4],\"look_at\":[0,0,0],\"fov_deg\":40},"
                "\"film\":{\"width\":32,\"height\":32,\"spp\":64},"
                "\"integrator\":{\"type\":\"pt\",\"max_depth\":64,\"rr_depth\":4,\"seed\":3},"
                "\"materials\":[%s,{\"name\":\"sky\",\"type\":\"emitter\",\"radiance\":1}],"
                "\"shapes\":[", ball_material_json);
  sb_sphere(&b, "ball", "", 1.0, 4, 0);
  sb_printf(&b, ",");
  sb_sphere(&b, "sky", "", 10.0, 3, 1);
  sb_printf(&b, "]}");
  return b.s;
}

static void test_render_white_furnace_lambert(void **state) {
  /* albedo-1 Lambert sphere in a unit emitter: every channel's mean is 1 within 3 sigma */
  wl_cl *cl = wl_test_cl(state);
  char *json = furnace_scene("{\"name\":\"ball\",\"type\":\"lambert\",\"albedo\":[1,1,1]}");
  wl_scene sc;
  wl_render_stats st;
  float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
  size_t npix = (size_t)sc.width * sc.height;
  for (int c = 0; c < 3; ++c) {
    double m, se;
    wl_test_image_mean(rgb, npix, c, &m, &se);
    print_message("  lambert furnace channel %d: %.5f +- %.5f\n", c, m, se);
    assert_true(fabs(m - 1.0) <= 3 * se + 1e-5);
  }
  for (size_t i = 0; i < 3 * npix; ++i) assert_true(isfinite(rgb[i]) && rgb[i] >= 0);
  assert_int_equal(st.nonfinite_samples, 0);
  free(rgb);
  free(json);
  wl_scene_free(&sc);
}

static void test_render_white_furnace_dielectric(void **state) {
  /* a smooth glass sphere (1.5) and a rough water sphere in a unit emitter never gain energy;
   * they lose only what max_depth truncates (inside TIR), so the mean stays close to 1 */
  wl_cl *cl = wl_test_cl(state);
  const char *mats[2] = {
      "{\"name\":\"ball\",\"type\":\"dielectric\",\"ior_inside\":1.5}",
      "{\"name\":\"ball\",\"type\":\"cook_torrance\",\"roughness\":0.3,\"ior_inside\":1.33}"};
  for (int k = 0; k < 2; ++k) {
    char *json = furnace_scene(mats[k]);
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    double m, se;
    wl_test_image_mean(rgb, (size_t)sc.width * sc.height, 0, &m, &se);
    print_message("  %s furnace: %.5f +- %.5f\n", k ? "rough" : "smooth", m, se);
    assert_true(m <= 1.0 + 3 * se + 1e-5);
    assert_true(m >= (k ? 0.8 : 0.97)); /* single-scattering microfacets lose some energy */
    free(rgb);
    free(json);
    wl_scene_free(&sc);
  }
}

static double fresnel_d(double ci, double ei, double et) {
  double eta = ei / et, c2 = (1.0 - eta * eta) + eta * eta * ci * ci;
  if (c2 <= 0.0) return 1.0;
  double ct = sqrt(c2);
  double rs = (ei * ci - et * ct) / (ei * ci + et * ct), rp = (et * ci - ei * ct) / (et * ci + ei * ct);
  return 0.5 * (rs * rs + rp * rp);
}

static void test_render_radiance_scales_into_water(void **state) {
  /* camera 1 m under a flat water sheet looking up at a unit sky: R + (1-R) 1.33^2 */
  wl_cl *cl = wl_test_cl(state);
  const char *json =
      "{\"camera\":{\"position\":[0,-1,0],\"look_at\":[0,0,0],\"up\":[0,0,1],\"fov_deg\":2},"
      "\"film\":{\"width\":16,\"height\":16,\"spp\":64},"
      "\"integrator\":{\"type\":\"pt\",\"max_depth\":4,\"seed\":5},\"background\":[1,1,1],"
      "\"materials\":[{\"name\":\"water\",\"type\":\"dielectric\",\"ior_inside\":1.33,\"ior_outside\":1.0}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"water\",\"corners\":[[-50,0,-50],[-50,0,50],[50,0,50],[50,0,-50]]}]}";
  wl_scene sc;
  wl_render_stats st;
  float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
  double m, se;
  wl_test_image_mean(rgb, 256, 1, &m, &se);
  double R = fresnel_d(1.0, 1.33, 1.0), want = R + (1 - R) * 1.33 * 1.33;
  print_message("  under water looking up: %.5f +- %.5f (closed form %.5f)\n", m, se, want);
  assert_true(fabs(m - want) <= 4 * se + 1e-3 * want);
  free(rgb);
  wl_scene_free(&sc);
}

static void test_render_direct_light_matches_integral(void **state) {
  /* Lambert floor (albedo 0.5) under a 0.5 m square emitter (L = 10) 2 m above: the image
   * equals albedo/pi * E(p), E integrated over the light in double precision */
  wl_cl *cl = wl_test_cl(state);
  const char *json =
      "{\"camera\":{\"position\":[0,1,0],\"look_at\":[0,0,0],\"up\":[0,0,-1],\"fov_deg\":60},"
      "\"film\":{\"width\":16,\"height\":16,\"spp\":256},"
      "\"integrator\":{\"type\":\"pt\",\"max_depth\":3,\"seed\":9},"
      "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]},"
      "{\"name\":\"lamp\",\"type\":\"emitter\",\"radiance\":10}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-20,0,-20],[-20,0,20],[20,0,20],[20,0,-20]]},"
      "{\"type\":\"quad\",\"material\":\"lamp\",\"corners\":[[0.05,2,-0.25],[0.55,2,-0.25],[0.55,2,0.25],[0.05,2,0.25]]}]}";
  wl_scene sc;
  wl_render_stats st;
  float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
  assert_int_equal(sc.num_lights, 2);
  /* the light faces down: its area-light normal must be -y */
  assert_true(sc.lights[0].n_area.s[1] < -0.99f);
  /* reference at the pixel centres: camera looks down -y, image up = -z, right = +x */
  double th = tan(30.0 * PI / 180.0), sum_ref = 0, sum_img = 0, s2 = 0;
  for (int py = 0; py < 16; ++py)
    for (int px = 0; px < 16; ++px) {
      double sx = (2.0 * (px + 0.5) / 16 - 1) * th, sy = (1 - 2.0 * (py + 0.5) / 16) * th;
      double x = sx, z = -sy; /* hit point on the floor (camera 1 m above) */
      double E = 0;
      const int NL = 400;
      for (int i = 0; i < NL; ++i)
        for (int j = 0; j < NL; ++j) {
          double lx = 0.05 + 0.5 * (i + 0.5) / NL, lz = -0.25 + 0.5 * (j + 0.5) / NL;
          double dx = lx - x, dy = 2.0, dz = lz - z, r2 = dx * dx + dy * dy + dz * dz;
          E += 10.0 * (dy * dy / r2) / r2 * (0.25 / (NL * NL)); /* cos at floor * cos at light */
        }
      double ref = 0.5 / PI * E, v = rgb[3 * (py * 16 + px)];
      sum_ref += ref;
      sum_img += v;
      s2 += v * v;
    }
  double m = sum_img / 256, mr = sum_ref / 256;
  double se = sqrt(fmax(s2 / 256 - m * m, 0) / 256);
  print_message("  direct light: image %.5f, reference %.5f\n", m, mr);
  /* the variation of E across the image is not noise: bound the error by relative 1% on top
   * of the statistical part (footprint of a pixel vs its centre: second order, < 0.1%) */
  assert_true(fabs(m - mr) <= 0.01 * mr);
  (void)se;
  free(rgb);
  wl_scene_free(&sc);
}

static void test_render_scale_invariant(void **state) {
  /* the same box-and-light scene at 1 mm, 1 m and 10 km scale gives the same picture: ray
   * offsets scale with the coordinates (no acne at km scale, no leaks at mm scale) */
  wl_cl *cl = wl_test_cl(state);
  const double scales[3] = {1e-3, 1.0, 1e4};
  float *img[3];
  for (int k = 0; k < 3; ++k) {
    double a = scales[k];
    char json[4096];
    /* a closed Lambert box (inward faces) with a ceiling light, camera inside: every path
     * bounces many times off the walls, so self-intersection would darken it and leaks at
     * the corners would brighten nothing (no sky) but lose paths */
    snprintf(json, sizeof json,
             "{\"camera\":{\"position\":[0,%g,%g],\"look_at\":[0,%g,0],\"fov_deg\":70},"
             "\"film\":{\"width\":24,\"height\":24,\"spp\":256},"
             "\"integrator\":{\"type\":\"pt\",\"max_depth\":6,\"seed\":11},"
             "\"materials\":[{\"name\":\"wall\",\"type\":\"lambert\",\"albedo\":[0.7,0.7,0.7]},"
             "{\"name\":\"lamp\",\"type\":\"emitter\",\"radiance\":5}],"
             "\"shapes\":[{\"type\":\"box\",\"material\":\"wall\",\"min\":[%g,0,%g],\"max\":[%g,%g,%g],\"inward\":true},"
             "{\"type\":\"quad\",\"material\":\"lamp\",\"corners\":[[%g,%g,%g],[%g,%g,%g],[%g,%g,%g],[%g,%g,%g]]}]}",
             a, 0.9 * a, a, -a, -a, a, 2 * a, a, /* camera, box */
             -0.3 * a, 1.99 * a, -0.3 * a, 0.3 * a, 1.99 * a, -0.3 * a, 0.3 * a, 1.99 * a, 0.3 * a,
             -0.3 * a, 1.99 * a, 0.3 * a);
    wl_scene sc;
    wl_render_stats st;
    img[k] = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    for (int i = 0; i < 24 * 24 * 3; ++i) assert_true(isfinite(img[k][i]));
    wl_scene_free(&sc);
  }
  /* per-pixel differences against the 1 m render: the picture's structure cancels and only
   * noise is left (rounding makes the paths diverge after a few bounces), so the mean
   * difference must be within 4 standard errors of zero */
  for (int k = 0; k < 3; k += 2) {
    double s = 0, s2 = 0, m1 = 0;
    for (int i = 0; i < 24 * 24; ++i) {
      double d = img[k][3 * i] - img[1][3 * i];
      s += d;
      s2 += d * d;
      m1 += img[1][3 * i];
    }
    double md = s / 576, se = sqrt(fmax(s2 / 576 - md * md, 0) / 576);
    print_message("  scale %g m vs 1 m: mean difference %.5f +- %.5f (mean %.5f)\n", scales[k], md,
                  se, m1 / 576);
    assert_true(fabs(md) <= 4 * se + 1e-6);
  }
  for (int k = 0; k < 3; ++k) free(img[k]);
}

static void test_render_deterministic(void **state) {
  /* the tiny pool twice with one seed, the second with other tiles, work-group sizes and
   * camera rays traced singly instead of in packets: bit-identical; with another seed:
   * different pixels but the same mean within 5 standard errors */
  wl_cl *cl = wl_test_cl(state);
  char err[1024];
  wl_scene a, b, c;
  const char *sets[] = {"film.spp=4"};
  const char *sets2[] = {"film.spp=4", "integrator.seed=777"};
  assert_int_equal(wl_scene_load("scenes/tiny_pool.json", sets, 1, &a, err, sizeof err), 0);
  assert_int_equal(wl_scene_load("scenes/tiny_pool.json", sets, 1, &b, err, sizeof err), 0);
  assert_int_equal(wl_scene_load("scenes/tiny_pool.json", sets2, 2, &c, err, sizeof err), 0);
  wl_render_opts o = {0};
  wl_render_opts o_tiles = {.tile_pixels = 1000, .local_size = 32}; /* other tiling and work-group size */
  float *ia = NULL, *ib = NULL, *ic = NULL;
  wl_render_stats st;
  assert_int_equal(wl_render(cl, &a, &o, &ia, &st), CL_SUCCESS);
  o_tiles.single_camera_rays = 1; /* camera rays one by one instead of in packets */
  assert_int_equal(wl_render(cl, &b, &o_tiles, &ib, &st), CL_SUCCESS);
  assert_int_equal(wl_render(cl, &c, &o, &ic, &st), CL_SUCCESS);
  size_t n = (size_t)a.width * a.height * 3;
  assert_memory_equal(ia, ib, n * sizeof(float));
  size_t differ = 0;
  for (size_t i = 0; i < n; ++i) differ += ia[i] != ic[i];
  assert_true(differ > n / 4);
  double ma, sa, mc, sc_;
  wl_test_image_mean(ia, n / 3, 0, &ma, &sa);
  wl_test_image_mean(ic, n / 3, 0, &mc, &sc_);
  assert_true(fabs(ma - mc) <= 5 * sqrt(sa * sa + sc_ * sc_));
  free(ia);
  free(ib);
  free(ic);
  wl_scene_free(&a);
  wl_scene_free(&b);
  wl_scene_free(&c);
}

/* An environment image (EXR, lat-long): the upper half (1, 0.5, 0.25), the lower half
 * (0.1, 0.2, 0.3), times background.scale (2, 2, 2). A camera looking straight up sees twice
 * the upper colour; a Lambert plane (albedo 0.5) facing up sees only the upper hemisphere,
 * uniform, so its radiance is albedo * 2 * upper exactly (pt: BSDF-sampled rays escape). */
static void test_render_environment_image(void **state) {
  wl_cl *cl = wl_test_cl(state);
  mkdir("build", 0755);
  mkdir("build/test-tmp", 0755);
  const char *path = "build/test-tmp/env.exr";
  enum { W = 64, H = 32 };
  static float px[W * H * 3];
  for (int y = 0; y < H; ++y) /* row 0 is the image's top: the zenith */
    for (int x = 0; x < W; ++x) {
      const float up[3] = {1, 0.5f, 0.25f}, down[3] = {0.1f, 0.2f, 0.3f};
      for (int c = 0; c < 3; ++c) px[3 * (y * W + x) + c] = y < H / 2 ? up[c] : down[c];
    }
  char err[512];
  assert_int_equal(wl_image_write(path, W, H, 3, px, NULL, 0, 0, err, sizeof err), 0);
  const char *json =
      "{\"camera\": {\"position\": [0, 1, 0], \"look_at\": [0, 2, 0.0001], \"up\": [0, 0, 1],"
      " \"fov_deg\": 20}, \"film\": {\"width\": 16, \"height\": 16, \"spp\": 64},"
      " \"integrator\": {\"max_depth\": 2, \"rr_depth\": 8},"
      " \"background\": {\"file\": \"build/test-tmp/env.exr\", \"scale\": 2},"
      " \"materials\": [{\"name\": \"w\", \"type\": \"lambert\", \"albedo\": [0.5, 0.5, 0.5]}],"
      " \"shapes\": [{\"type\": \"quad\", \"material\": \"w\","
      " \"corners\": [[-1e3, 0, -1e3], [-1e3, 0, 1e3], [1e3, 0, 1e3], [1e3, 0, -1e3]]}]}";
  const double upc[3] = {1, 0.5, 0.25};
  for (int look = 0; look < 2; ++look) {
    const char *sets[1] = {"camera.look_at=[0, -1, 0.0001]"};
    wl_scene sc;
    wl_render_stats st;
    float *img = wl_test_render_json(cl, json, look ? sets : NULL, look, &sc, &st);
    assert_non_null(strstr(st.options, "-DWL_FEAT_ENVMAP=1"));
    size_t npix = (size_t)sc.width * sc.height;
    for (int c = 0; c < 3; ++c) {
      double mean, se;
      wl_test_image_mean(img, npix, c, &mean, &se);
      double expect = (look ? 0.5 : 1.0) * 2 * upc[c];
      /* looking up: exact texel values (no noise); looking down: Monte Carlo, 5 sigma */
      double tol = look ? 5 * se + 1e-6 : 1e-5 * expect;
      print_message("environment, looking %s, channel %d: %.5f (expected %.5f +- %.5f)\n",
                    look ? "down at the plane" : "up", c, mean, expect, tol);
      assert_true(fabs(mean - expect) <= tol);
    }
    free(img);
    wl_scene_free(&sc);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_render_white_furnace_lambert),
      cmocka_unit_test(test_render_white_furnace_dielectric),
      cmocka_unit_test(test_render_radiance_scales_into_water),
      cmocka_unit_test(test_render_direct_light_matches_integral),
      cmocka_unit_test(test_render_scale_invariant),
      cmocka_unit_test(test_render_deterministic),
      cmocka_unit_test(test_render_environment_image),
  };
  return cmocka_run_group_tests_name("render", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
