/* test_media_render.c: participating media through whole renders (wl_render), each checked
 * against an answer computed here in double, independently of the kernels:
 *  - Beer-Lambert slab: an index-matched box (invisible surfaces) full of an absorbing-only
 *    medium in front of a unit emitter; the pixels through it are e^{-sigma_a d} per channel
 *    to float rounding (a medium that never scatters makes the free-flight weight
 *    deterministic), down to a transmittance of 1e-6; a pixel beside it sees 1;
 *  - albedo-1 furnace: a scattering-only medium inside a smooth water sphere inside a unit
 *    emitter reads 1 per channel (chromatic sigma_s, g = 0, 0.9, -0.5) within 4.5 standard
 *    errors; an absorbing one reads less than 1 by more than that; the medium filling the
 *    emitter sphere around the camera reads 1 (NEE from medium vertices, its shadow-ray
 *    transmittance and MIS);
 *  - Snell's window: looking up from 1 m under a flat water surface through a weakly
 *    absorbing sea: (1 - F(theta)) n^2 Lb e^{-sigma_a / cos theta} inside the window, 0 beyond
 *    the critical angle, pixel by pixel and in rings of theta;
 *  - pm: from the centre of the water ball (the beams cross no wall), the volume photon map
 *    (beam estimate, caustic map or global map only) reads n^2 within a Student t bound on
 *    the spread between 8 seeds plus a derived bound of the beam's loss at the wall; the
 *    filled furnace reads near 1 (a loose bound, one seed);
 *    an emitter shape in a scene with media must name the medium it shines into
 *    (medium_outside), or the scene is refused: photons and camera paths would otherwise
 *    disagree on where its light starts (test_media_render_pm_filled_furnace);
 *  - a point light in a medium: a Lambert floor lit through an absorbing sea (deterministic,
 *    exact), and single scattering in a chromatic fog with g = +-0.7 (numerical integral);
 *  - bad input: media errors name the JSON path, and so do sppm's photon-beam knobs.
 * Spheres are flat-shaded inline triangles (a subdivided octahedron), so the shading and
 * geometric normals agree and the furnace's answer is exactly 1. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "pathtrace.h"
#include "scene.h"
#include "stats_t.h"

#define PI 3.14159265358979323846
#define Z_BOUND 4.5 /* standard errors, as in test_media.c */

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* Unpolarised Fresnel reflectance for cos_i on the eta_i side (1 beyond the critical angle). */
static double fresnel_d(double ci, double ei, double et) {
  double eta = ei / et, c2 = 1.0 - eta * eta * (1.0 - ci * ci);
  if (c2 <= 0.0) return 1.0;
  double ct = sqrt(c2);
  double rs = (ei * ci - et * ct) / (ei * ci + et * ct), rp = (et * ci - ei * ct) / (et * ci + ei * ct);
  return 0.5 * (rs * rs + rp * rp);
}

/* ------------------------------------------------------------------ 1. Beer-Lambert slab */

static void test_media_render_beer_lambert_slab(void **state) {
  /* through d metres of sigma_a = (0.5, 1, 2) /m, sigma_s = 0: e^{-sigma_a d} per channel
   * to float rounding (d = 1, and d = ln(1e6)/2 where blue is 1e-6); beside the slab: 1 */
  wl_cl *cl = wl_test_cl(state);
  static const double sa[3] = {0.5, 1.0, 2.0};
  const double ds[2] = {1.0, log(1e6) / 2.0};
  enum { W = 8, H = 4 };
  for (int k = 0; k < 2; ++k) {
    double d = ds[k], h = d / 2, zc = h + 5, ze = -(h + 1);
    char json[4096];
    /* The camera looks down -z from x = 0 with a 0.02 deg field of view: image right is +x
     * (camera_params: right = w x up), so columns 4..7 see the box (x in [0, 1]) and
     * columns 0..3 pass beside it. Every ray is within 0.0224 deg of the slab normal (the
     * film is 2:1), so its path in the slab is d / cos <= d (1 + 7.6e-8): at most 1.1e-6
     * relative at sigma d = 13.8, inside the 2e-6 of the tolerance below. */
    snprintf(json, sizeof json,
             "{\"camera\":{\"position\":[0,0,%.17g],\"look_at\":[0,0,0],\"fov_deg\":0.02},"
             "\"film\":{\"width\":%d,\"height\":%d,\"spp\":4},"
             "\"integrator\":{\"type\":\"pt\",\"max_depth\":8,\"rr_depth\":1024,\"seed\":1},"
             "\"media\":{\"ink\":{\"sigma_a\":[0.5,1.0,2.0],\"sigma_s\":0}},"
             "\"materials\":[{\"name\":\"clear\",\"type\":\"dielectric\",\"ior_inside\":1.0,\"ior_outside\":1.0},"
             "{\"name\":\"lamp\",\"type\":\"emitter\",\"radiance\":1}],"
             "\"shapes\":[{\"type\":\"box\",\"material\":\"clear\",\"medium_inside\":\"ink\","
             "\"min\":[0,-1,%.17g],\"max\":[1,1,%.17g]},"
             "{\"type\":\"quad\",\"material\":\"lamp\",\"medium_outside\":\"vacuum\",\"corners\":[[-20,-20,%.17g],[20,-20,%.17g],[20,20,%.17g],[-20,20,%.17g]]}]}",
             zc, W, H, -h, h, ze, ze, ze, ze);
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_int_equal(sc.num_media, 2);
    assert_non_null(strstr(st.options, "-DWL_FEAT_MEDIA=1"));
    assert_int_equal(st.nonfinite_samples, 0);
    /* Reference band. The segment inside the box starts at the front face offset inwards by
     * the renderer's ray offset (wl_math.h math_offset_ray: 2^-15 times the largest
     * coordinate of the triangle, here s = max(1, d/2)), so the path in the medium is
     * d - off with 0 <= off <= 2^-15 s: the value lies in [e^{-sigma d}, e^{-sigma (d - off)}],
     * at most sigma 2^-15 s = 2.1e-4 relative wide (blue, d = 6.9). On top, float rounding:
     * the hit distances and the offset origin carry a few ulp of coordinates of size s
     * (8 ulp: 8 s 2^-23 metres, times sigma in the exponent), exp and the 4-sample sum a few
     * 1e-7: tol = 2e-6 + 8 sigma s 2^-23 relative (at most 8.6e-6). */
    double s = fmax(1.0, h), off = s * ldexp(1.0, -15);
    double worst = 0, worst_off = 0; /* relative to e^{-sigma d} and to e^{-sigma (d - off)} */
    for (int py = 0; py < H; ++py)
      for (int px = 0; px < W; ++px)
        for (int c = 0; c < 3; ++c) {
          double v = rgb[3 * (py * W + px) + c];
          assert_true(isfinite(v));
          if (px <= 2) { /* beside the slab: the emitter itself, exactly */
            assert_true(fabs(v - 1.0) <= 1e-6);
          } else if (px >= 5) { /* through the slab */
            double tol = 2e-6 + 8 * sa[c] * s * ldexp(1.0, -23);
            double lo = exp(-sa[c] * d) * (1 - tol), hi = exp(-sa[c] * (d - off)) * (1 + tol);
            double rel = v / exp(-sa[c] * d) - 1, rel_off = v / exp(-sa[c] * (d - off)) - 1;
            if (fabs(rel) > fabs(worst)) worst = rel;
            if (fabs(rel_off) > fabs(worst_off)) worst_off = rel_off;
            if (!(v >= lo && v <= hi))
              print_error("  d %.4f pixel (%d,%d) channel %d: %.9g outside [%.9g, %.9g]\n", d, px, py,
                          c, v, lo, hi);
            assert_true(v >= lo && v <= hi);
          }
        }
    print_message("  slab d = %.4f m: rgb (%.7g, %.7g, %.7g) vs e^{-sigma d} (%.7g, %.7g, %.7g); "
                  "worst relative %+.2e (band width %.2e), %+.2e from e^{-sigma (d - off)}\n", d,
                  rgb[3 * 7], rgb[3 * 7 + 1], rgb[3 * 7 + 2], exp(-sa[0] * d), exp(-sa[1] * d),
                  exp(-sa[2] * d), worst, expm1(sa[2] * off), worst_off);
    free(rgb);
    wl_scene_free(&sc);
  }
}

/* ------------------------------------------------------------------ 2. furnace */

/* The furnace: a water sphere (r = 1, smooth dielectric 1.33, flat-shaded, 2048 triangles)
 * holding medium "m" (medium_json), inside an inward unit emitter sphere (r = 3, so that
 * (1/3)^2 ~ 11 % of pm's global photons reach the ball rather than 1 % with r = 10).
 * Camera at z = 2.5, 60 deg. integrator_json is the "integrator" object. */
#define FURNACE_CAM_Z 2.5
#define FURNACE_FOV 60.0
static char *furnace_scene_x(const char *medium_json, const char *integrator_json, int w, int spp,
                             int filled) {
  sbuf b = sb_new();
  sb_printf(&b, "{\"camera\":{\"position\":[0,0,%g],\"look_at\":[0,0,0],\"fov_deg\":%g%s},"
                "\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},\"integrator\":%s,"
                "\"media\":{\"m\":%s},"
                "\"materials\":[{\"name\":\"water\",\"type\":\"dielectric\",\"ior_inside\":1.33,\"ior_outside\":1.0},"
                "{\"name\":\"sky\",\"type\":\"emitter\",\"radiance\":1}],\"shapes\":[",
            FURNACE_CAM_Z, FURNACE_FOV, filled ? ",\"medium\":\"m\"" : "", w, w, spp,
            integrator_json, medium_json);
  if (!filled) {
    sb_sphere(&b, "water", "\"medium_inside\":\"m\"", 1.0, 4, 0);
    sb_printf(&b, ",");
  }
  /* filled: the emitter's normal side (inside) is in "m", so pm's photons start in it */
  sb_sphere(&b, "sky", filled ? "\"medium_outside\":\"m\"" : "\"medium_outside\":\"vacuum\"",
            3.0, 4, 1);
  sb_printf(&b, "]}");
  return b.s;
}

static char *furnace_scene(const char *medium_json, const char *integrator_json, int w, int spp) {
  return furnace_scene_x(medium_json, integrator_json, w, spp, 0);
}

/* 1 for the pixels whose whole footprint lies inside the ball's silhouette. The ball
 * (r = 1 at distance 2.5) subtends asin(1/2.5); the inscribed polyhedron (level 4) reaches
 * at least cos(pi/32) = 0.995 of the radius, so keep a margin: the footprint's farthest
 * corner from the centre must be within tan(asin(0.97/2.5)) on the image plane. */
static int furnace_ball_pixel(int px, int py, int w) {
  double th = tan(0.5 * FURNACE_FOV * PI / 180.0), lim = tan(asin(0.97 / FURNACE_CAM_Z));
  for (int cy = 0; cy < 2; ++cy)
    for (int cx = 0; cx < 2; ++cx) {
      double sx = (2.0 * (px + cx) / w - 1) * th, sy = (1 - 2.0 * (py + cy) / w) * th;
      if (sx * sx + sy * sy > lim * lim) return 0;
    }
  return 1;
}

/* Mean and standard error per channel over the ball's pixels (the pixels are independent
 * samples of a picture whose every pixel has expectation 1: the spread estimates the error). */
static int furnace_stats(const float *rgb, int w, double m[3], double se[3]) {
  double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
  int n = 0;
  for (int py = 0; py < w; ++py)
    for (int px = 0; px < w; ++px) {
      if (!furnace_ball_pixel(px, py, w)) continue;
      ++n;
      for (int c = 0; c < 3; ++c) {
        double v = rgb[3 * (py * w + px) + c];
        s[c] += v, s2[c] += v * v;
      }
    }
  for (int c = 0; c < 3; ++c) {
    m[c] = s[c] / n;
    se[c] = sqrt(fmax(s2[c] / n - m[c] * m[c], 0) / (n - 1.0));
  }
  return n;
}

static void test_media_render_furnace_albedo_one(void **state) {
  /* sigma_s = (1, 2, 4), sigma_a = 0, g = 0, 0.9, -0.5: every channel's mean over the ball is
   * 1 within 4.5 se. Expected exactly 1: every path ends on the unit emitter, the free-flight
   * weights (sigma_s Tr / pdf, pass Tr / P) and the phase sampling (value / pdf = 1) keep
   * the throughput's expectation, NEE from inside the ball is always blocked by the
   * dielectric (weight 0, so the phase-sampled paths, reaching the emitter only through the
   * specular surface, count with MIS weight 1), roulette divides by its survival
   * probability. The only loss is max_depth = 256 truncation: a path needs ~(sigma_s r)^2
   * = 16 scatterings (blue) to diffuse out and the inside of the water surface reflects most
   * diffuse light back (TIR beyond 48.8 deg), yet the paths alive fall by ~0.83 per depth
   * (stats.rays_at_depth); measured with the same seed, max_depth 64 / 128 / 256 / 1024 give
   * the same means but for 7e-4 (blue, 64 vs the rest), far below 4.5 se (~2e-2 blue).
   * The blue channel (sigma_s = 4) is the noisiest by far (chromatic free-flight weights). */
  wl_cl *cl = wl_test_cl(state);
  static const char *const media[3] = {
      "{\"sigma_a\":0,\"sigma_s\":[1,2,4],\"g\":0}",
      "{\"sigma_a\":0,\"sigma_s\":[1,2,4],\"g\":0.9}",
      "{\"sigma_a\":0,\"sigma_s\":[1,2,4],\"g\":-0.5}"};
  const char *integ = "{\"type\":\"pt\",\"max_depth\":256,\"rr_depth\":8,\"seed\":7}";
  enum { W = 32, SPP = 64 }; /* few passes: the host loop per pass and bounce is the cost */
  double worst_z = 0;
  for (int k = 0; k < 3; ++k) {
    double t0 = now_s();
    char *json = furnace_scene(media[k], integ, W, SPP);
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_int_equal(st.nonfinite_samples, 0);
    double m[3], se[3];
    int n = furnace_stats(rgb, W, m, se);
    assert_true(n >= 60);
    print_message("  furnace %s: (%.4f, %.4f, %.4f) +- (%.4f, %.4f, %.4f) over %d px, %.1f s\n",
                  media[k], m[0], m[1], m[2], se[0], se[1], se[2], n, now_s() - t0);
    for (int c = 0; c < 3; ++c) {
      double z = (m[c] - 1.0) / se[c];
      if (fabs(z) > fabs(worst_z)) worst_z = z;
      assert_true(se[c] > 0 && se[c] < 0.05); /* the noise estimate itself is sane */
      assert_true(fabs(m[c] - 1.0) <= Z_BOUND * se[c]);
    }
    free(rgb);
    free(json);
    wl_scene_free(&sc);
  }
  print_message("  furnace worst deviation %.2f se\n", worst_z);
}

static void test_media_render_extremes(void **state) {
  /* the furnace ball at the extremes of the media parameters: sigma_s = 1e-6 (a vacuum in
   * all but name) and g = +-0.999 (a near-delta lobe, albedo 1) must still read 1 (4.5 se, and
   * 1e-4 where the pixels are all but noise-free); sigma_s = 1e4 (1e4 scatterings a metre,
   * paths cut at max_depth, so darker than 1) and sigma_a = 1e4 (black inside; only the
   * water's reflection of the emitter, F at most a few % inside the silhouette) must stay finite
   * and in [0, 1]; pm on the dense medium likewise. No sample may be NaN or infinite. */
  wl_cl *cl = wl_test_cl(state);
  static const struct {
    const char *medium, *integ;
    int unity; /* 1: must read 1; 0: finite and in [0, 1] */
  } cases[] = {
      {"{\"sigma_a\":0,\"sigma_s\":1e-6,\"g\":0}", "\"pt\"", 1},
      {"{\"sigma_a\":0,\"sigma_s\":2,\"g\":0.999}", "\"pt\"", 1},
      {"{\"sigma_a\":0,\"sigma_s\":2,\"g\":-0.999}", "\"pt\"", 1},
      {"{\"sigma_a\":0,\"sigma_s\":1e4,\"g\":0.5}", "\"pt\"", 0},
      {"{\"sigma_a\":1e4,\"sigma_s\":0,\"g\":0}", "\"pt\"", 0},
      {"{\"sigma_a\":0,\"sigma_s\":1e4,\"g\":0.5}",
       "\"pm\",\"global_photons\":20000,\"caustic_photons\":20000", 0},
  };
  enum { W = 16, SPP = 32 };
  for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
    char integ[256];
    snprintf(integ, sizeof integ, "{\"type\":%s,\"max_depth\":256,\"rr_depth\":8,\"seed\":5}",
             cases[k].integ);
    char *json = furnace_scene(cases[k].medium, integ, W, SPP);
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    double m[3], se[3];
    int n = furnace_stats(rgb, W, m, se);
    print_message("  extreme %s %s: (%.4f, %.4f, %.4f) +- (%.4f, %.4f, %.4f), %llu non-finite\n",
                  cases[k].medium, cases[k].integ, m[0], m[1], m[2], se[0], se[1], se[2],
                  (unsigned long long)st.nonfinite_samples);
    assert_int_equal(st.nonfinite_samples, 0);
    assert_true(n > 0);
    for (size_t i = 0; i < (size_t)W * W * 3; ++i) assert_true(isfinite(rgb[i]) && rgb[i] >= 0);
    for (int c = 0; c < 3; ++c) {
      if (cases[k].unity)
        assert_true(fabs(m[c] - 1.0) <= fmax(Z_BOUND * se[c], 1e-4));
      else
        assert_true(m[c] >= 0 && m[c] <= 1.0 + Z_BOUND * se[c]);
    }
    free(rgb);
    free(json);
    wl_scene_free(&sc);
  }
}

static void test_media_render_furnace_filled(void **state) {
  /* the medium fills the emitter sphere, camera inside it, no ball: L = 1 solves the transfer
   * equation there (dL/ds = -sigma_t L + sigma_s int p L = 0 for sigma_a = 0), so the whole
   * image is 1 per channel within 4.5 se. Unlike the ball, here NEE from the medium vertices
   * reaches the emitter: the shadow rays' transmittance e^{-sigma_t d}, the phase value in
   * NEE and its power-heuristic MIS against phase-sampled hits of the emitter all count; a
   * missing transmittance brightens, a wrong MIS weight or phase normalisation moves it off 1
   * (the phase function's orientation cannot show in a uniform field: the single-scattering
   * test checks that). */
  wl_cl *cl = wl_test_cl(state);
  static const char *const media[2] = {"{\"sigma_a\":0,\"sigma_s\":[0.5,1,2],\"g\":0.6}",
                                       "{\"sigma_a\":0,\"sigma_s\":[0.5,1,2],\"g\":-0.3}"};
  enum { W = 24, SPP = 64 };
  for (int k = 0; k < 2; ++k) {
    char *json = furnace_scene_x(media[k], "{\"type\":\"pt\",\"max_depth\":256,\"rr_depth\":8,\"seed\":9}",
                                 W, SPP, 1);
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_int_equal(st.nonfinite_samples, 0);
    assert_int_equal(sc.camera_medium, 1);
    for (int c = 0; c < 3; ++c) {
      double m, se;
      wl_test_image_mean(rgb, (size_t)W * W, c, &m, &se);
      print_message("  filled furnace %s channel %d: %.4f +- %.4f (%+.2f se)\n", media[k], c, m, se,
                    (m - 1) / se);
      assert_true(se > 0 && se < 0.05);
      assert_true(fabs(m - 1.0) <= Z_BOUND * se);
    }
    free(rgb);
    free(json);
    wl_scene_free(&sc);
  }
}

static void test_media_render_furnace_absorbing_is_darker(void **state) {
  /* sigma_a = 0.5, sigma_s = (1, 2, 4), g = 0.5: albedo 0.67 .. 0.89 < 1, every channel's mean
   * over the ball is below 1 by more than 4.5 se (it would be 1 if absorption were ignored,
   * since then the furnace above applies). Even the unscattered part alone is attenuated by
   * e^{-0.5 chord} with chords up to 2 m, so the loss is large, not marginal. */
  wl_cl *cl = wl_test_cl(state);
  enum { W = 24, SPP = 16 };
  char *json = furnace_scene("{\"sigma_a\":0.5,\"sigma_s\":[1,2,4],\"g\":0.5}",
                             "{\"type\":\"pt\",\"max_depth\":256,\"rr_depth\":8,\"seed\":8}", W, SPP);
  wl_scene sc;
  wl_render_stats st;
  float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
  double m[3], se[3];
  furnace_stats(rgb, W, m, se);
  print_message("  absorbing furnace: (%.4f, %.4f, %.4f) +- (%.4f, %.4f, %.4f)\n", m[0], m[1], m[2],
                se[0], se[1], se[2]);
  for (int c = 0; c < 3; ++c) assert_true(m[c] < 1.0 - Z_BOUND * se[c]);
  free(rgb);
  free(json);
  wl_scene_free(&sc);
}

/* ------------------------------------------------------------------ 3. Snell's window */

/* Bernstein's inequality for the mean of N independent samples with variance <= var and
 * |X - E X| <= M: P(|mean - E| >= eps) <= 2 exp(-N eps^2 / (2 var + 2 M eps / 3)). Returns the
 * eps at which the bound equals p (the positive root of N e^2 - (2 M L / 3) e - 2 var L = 0,
 * L = ln(2 / p)). Unlike a normal z bound it holds for the skewed few-reflections binomial
 * at normal incidence (F = 0.02: ~20 reflected samples of 1024). */
static double bernstein_eps(double n, double var, double m, double p) {
  double l = log(2.0 / p), b = 2.0 * m * l / 3.0;
  return (b + sqrt(b * b + 8.0 * n * var * l)) / (2.0 * n);
}

static void test_media_render_snell_window(void **state) {
  /* camera 1 m under a flat water surface (dielectric 1.33 / 1.0, normal up), in sea water
   * sigma_a = (0.1, 0.2, 0.3), sigma_s = 0, looking up at a constant sky Lb = 1. A camera ray
   * at zenith angle theta reaches the surface after 1/cos theta metres (weight
   * e^{-sigma_a / cos theta}, deterministic: no scattering), then the dielectric picks
   * reflection with probability F(theta) (water side) or refraction with weight n^2:
   * bsdf.h scales camera-path (importance = 0) transmission by (eta_o / eta_t)^2 with eta_o
   * the index on the camera's side, 1.33^2 = 1.7689 (the (n_t/n_i)^2 radiance law seen
   * backwards). Refracted rays go up through vacuum to the sky. Reflected rays go down
   * through the sea forever: no floor, because the sea absorbs in every channel, so their
   * transmittance to infinity is exactly 0 (media_tr_sigma: d = INF gives 0 where
   * sigma_t > 0); the closed form is then exact with no reflected term, and the test also
   * checks that the infinite segment gives 0, not NaN (nonfinite_samples = 0). One sample is
   *   X = A(theta) = n^2 Lb e^{-sigma_a / cos theta} with probability T = 1 - F, else 0;
   * beyond the critical angle asin(1/1.33) = 48.75 deg, F = 1 and X = 0 exactly. */
  wl_cl *cl = wl_test_cl(state);
  enum { W = 48, SPP = 1024, Q = 16, NRING = 12 };
  const double fov = 130.0, n = 1.33, Lb = 1.0;
  static const double sa[3] = {0.1, 0.2, 0.3};
  char json[2048];
  snprintf(json, sizeof json,
           "{\"camera\":{\"position\":[0,-1,0],\"look_at\":[0,0,0],\"up\":[0,0,1],\"fov_deg\":%g,"
           "\"medium\":\"sea\"},\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},"
           "\"integrator\":{\"type\":\"pt\",\"max_depth\":4,\"rr_depth\":1024,\"seed\":5},\"background\":%g,"
           "\"media\":{\"sea\":{\"sigma_a\":[0.1,0.2,0.3],\"sigma_s\":0}},"
           "\"materials\":[{\"name\":\"water\",\"type\":\"dielectric\",\"ior_inside\":1.33,\"ior_outside\":1.0}],"
           "\"shapes\":[{\"type\":\"quad\",\"material\":\"water\",\"medium_inside\":\"sea\","
           "\"corners\":[[-100,0,-100],[-100,0,100],[100,0,100],[100,0,-100]]}]}",
           fov, W, W, SPP, Lb);
  double t0 = now_s();
  wl_scene sc;
  wl_render_stats st;
  float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
  assert_int_equal(st.nonfinite_samples, 0);
  /* Pixel (px, py), sub-pixel (jx, jy): screen s = (2 (px + jx)/W - 1, 1 - 2 (py + jy)/W), the
   * direction w + sx u + sy v with |u| = |v| = tan(fov/2) (camera_params, square film), so
   * cos theta = 1 / sqrt(1 + t^2 (sx^2 + sy^2)) whatever the orientation of u and v.
   * Per pixel, over a Q x Q midpoint grid of its footprint: mu = mean T A (the reference),
   * var = mean T (1 - T) A^2 (the Fresnel choice's variance given the sample positions),
   * osc = max - min of T A, Amax = max A. The pixel's SPP = 32^2 samples are a correlated
   * multi-jittered pattern (rng_cmj): one per cell of a 32 x 32 grid, so given the positions
   * the mean of T A over them differs from mu by at most ~osc / 32 (one cell's share of the
   * pixel's variation); take osc / 16. Given the positions, the samples are independent
   * (0 or A) with variance <= var and |X - E X| <= Amax: Bernstein at p = 1e-6 per check
   * (about 1300 checks: a false alarm below 0.2 %).
   * Rings of 4 degrees of theta pool 4 to 100 pixels (4e3 to 1e5 samples, >= 80 reflections
   * even at normal incidence: the normal approximation holds) and are checked at 4.5
   * standard errors, sensitive to ~0.5-1 % (a missing 1/cos theta in the path length is 9 %
   * at 40 deg, a missing n^2 77 %).
   * Pixels whose footprint comes within 0.5 deg of the critical angle are skipped. */
  const double t = tan(0.5 * fov * PI / 180.0), thc = asin(1.0 / n), margin = 0.5 * PI / 180.0;
  int n_in = 0, n_out = 0, n_skip = 0;
  double worst_ratio = 0, worst_z = 0, worst_theta = 0, ring_worst_z = 0;
  double ring_v[NRING][3] = {{0}}, ring_mu[NRING][3] = {{0}}, ring_var[NRING][3] = {{0}},
         ring_q[NRING][3] = {{0}};
  int ring_n[NRING] = {0};
  for (int py = 0; py < W; ++py)
    for (int px = 0; px < W; ++px) {
      double thmin = 10, thmax = -1;
      for (int qy = 0; qy <= Q; ++qy) /* the footprint's range of theta, edges included */
        for (int qx = 0; qx <= Q; ++qx) {
          double sx = 2.0 * (px + (double)qx / Q) / W - 1, sy = 1 - 2.0 * (py + (double)qy / Q) / W;
          double th = atan(t * sqrt(sx * sx + sy * sy));
          thmin = fmin(thmin, th), thmax = fmax(thmax, th);
        }
      const float *v = rgb + 3 * (py * W + px);
      if (thmin >= thc + margin) { /* total internal reflection: exactly 0 */
        ++n_out;
        for (int c = 0; c < 3; ++c) {
          if (v[c] != 0.0f) print_error("  pixel (%d,%d) beyond the window: %g\n", px, py, v[c]);
          assert_true(v[c] == 0.0f);
        }
        continue;
      }
      if (thmax > thc - margin) { ++n_skip; continue; }
      ++n_in;
      double mu[3] = {0, 0, 0}, var[3] = {0, 0, 0}, lo[3] = {1e30, 1e30, 1e30}, hi[3] = {0, 0, 0},
             amax[3] = {0, 0, 0};
      for (int qy = 0; qy < Q; ++qy)
        for (int qx = 0; qx < Q; ++qx) {
          double sx = 2.0 * (px + (qx + 0.5) / Q) / W - 1, sy = 1 - 2.0 * (py + (qy + 0.5) / Q) / W;
          double ct = 1.0 / sqrt(1.0 + t * t * (sx * sx + sy * sy));
          double T = 1.0 - fresnel_d(ct, n, 1.0);
          for (int c = 0; c < 3; ++c) {
            double A = n * n * Lb * exp(-sa[c] / ct);
            mu[c] += T * A / (Q * Q), var[c] += T * (1 - T) * A * A / (Q * Q);
            lo[c] = fmin(lo[c], T * A), hi[c] = fmax(hi[c], T * A), amax[c] = fmax(amax[c], A);
          }
        }
      int ring = (int)(0.5 * (thmin + thmax) / (4.0 * PI / 180.0));
      assert_true(ring >= 0 && ring < NRING);
      ++ring_n[ring];
      for (int c = 0; c < 3; ++c) {
        double q = (hi[c] - lo[c]) / 16.0 + 1e-6 * mu[c]; /* + float rounding */
        double eps = bernstein_eps(SPP, var[c], amax[c], 1e-6) + q;
        double dev = v[c] - mu[c], sd = sqrt(var[c] / SPP);
        if (fabs(dev) / eps > worst_ratio) worst_ratio = fabs(dev) / eps;
        if (fabs(dev / sd) > fabs(worst_z)) worst_z = dev / sd, worst_theta = 0.5 * (thmin + thmax);
        if (fabs(dev) > eps)
          print_error("  pixel (%d,%d) theta %.2f-%.2f deg channel %d: %.5f, expected %.5f +- %.5f\n",
                      px, py, thmin * 180 / PI, thmax * 180 / PI, c, v[c], mu[c], eps);
        assert_true(fabs(dev) <= eps);
        ring_v[ring][c] += v[c], ring_mu[ring][c] += mu[c], ring_var[ring][c] += var[c] / SPP;
        ring_q[ring][c] += q;
      }
    }
  for (int r = 0; r < NRING; ++r) {
    if (ring_n[r] < 4) continue;
    for (int c = 0; c < 3; ++c) {
      double k = ring_n[r], dev = (ring_v[r][c] - ring_mu[r][c]) / k, se = sqrt(ring_var[r][c]) / k;
      double z = dev / se;
      if (fabs(z) > fabs(ring_worst_z)) ring_worst_z = z;
      if (c == 0 || fabs(dev) > Z_BOUND * se + ring_q[r][c] / k)
        print_message("  ring %2d-%2d deg (%3d px) ch %d: %.5f vs %.5f (%+.2f se)\n", 4 * r, 4 * r + 4,
                      ring_n[r], c, ring_v[r][c] / k, ring_mu[r][c] / k, z);
      assert_true(fabs(dev) <= Z_BOUND * se + ring_q[r][c] / k);
    }
  }
  print_message("  Snell's window: %d pixels inside, %d beyond (all exactly 0), %d skipped at the "
                "edge; worst pixel %.2f of its Bernstein bound (%+.2f sd at %.1f deg), worst ring "
                "%+.2f se; %.1f s\n", n_in, n_out, n_skip, worst_ratio, worst_z, worst_theta * 180 / PI,
                ring_worst_z, now_s() - t0);
  assert_true(n_in >= 400 && n_out >= 400);
  free(rgb);
  wl_scene_free(&sc);
}

/* ------------------------------------------------------------------ 4. pm furnace */

/* A camera at the origin (looking down -z, 90 deg) inside medium "m", held by a smooth water
 * sphere (1.33, radius 1, sb_sphere level 5: 8192 flat triangles) inside an inward unit
 * emitter sphere of radius 3 in vacuum. */
static char *pm_ball_centre_scene(const char *medium_json, const char *integrator_json, int w,
                                  int spp) {
  sbuf b = sb_new();
  sb_printf(&b, "{\"camera\":{\"position\":[0,0,0],\"look_at\":[0,0,-1],\"fov_deg\":90,"
                "\"medium\":\"m\"},\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},"
                "\"integrator\":%s,\"media\":{\"m\":%s},"
                "\"materials\":[{\"name\":\"water\",\"type\":\"dielectric\",\"ior_inside\":1.33,\"ior_outside\":1.0},"
                "{\"name\":\"sky\",\"type\":\"emitter\",\"radiance\":1}],\"shapes\":[",
            w, w, spp, integrator_json, medium_json);
  sb_sphere(&b, "water", "\"medium_inside\":\"m\"", 1.0, 5, 0);
  sb_printf(&b, ",");
  sb_sphere(&b, "sky", "\"medium_outside\":\"vacuum\"", 3.0, 5, 1);
  sb_printf(&b, "]}");
  return b.s;
}

#define PMB_SEEDS 8
#define PMB_R 0.1 /* the beam radius, m */
static void test_media_render_pm_furnace(void **state) {
  /* pm's volume photon map (beam estimate) in a furnace whose answer is a closed form and
   * whose beams cross no wall: the camera sits at the centre of the water ball, in its
   * scattering-only medium (sigma_s = (0.5, 1, 2), g = 0), the ball in a unit emitter.
   * Expected: n^2 = 1.7689 in every pixel and channel. In equilibrium with a uniform unit
   * field outside, a lossless smooth dielectric holding a non-absorbing medium has the
   * uniform radiance n^2 inside (L / n^2 is kept along refracted rays, T + R = 1, and the
   * medium scatters light into the totally reflected directions too), so L_s = sigma_s n^2
   * everywhere inside: the volume photons' density is uniform and the fixed-radius beam
   * estimate is unbiased wherever its tube lies inside the medium. No k/(k-1) factor: the
   * beam has a fixed radius (that bias is vol_point's and the march's, kNN). A camera path
   * adds the beam along its segment to the wall, then Tr times the specular part (out with
   * weight (1 - F) n^2 to the emitter, or back with F into the ball); NEE in the medium is
   * blocked by the dielectric (0), so every in-scattered term is the map's: the caustic
   * map's (light enters only through the water: class L S V...), or, with caustic_photons
   * 0, the global map's.
   * The camera rays are radial: each segment ends on a facet whose normal is within
   * phi <= 3.5 deg of the ray (level 5: the largest angle between a facet's normal and its
   * corners' directions is 2.53 deg over the 8192 facets, computed once in double; a radial
   * ray through a facet's interior is a convex combination of those, so no larger), so the
   * tube's end is cut by a tilted plane: across the
   * disk, offsets u along the tilt lose a length u tan(phi) where u > 0, i.e. a relative
   * bias of at most -sigma_s e^{-sigma_t t1} tan(phi) E[max(0, u)] (t1 >= 0.99, sigma e^{-0.99
   * sigma} <= 1/(0.99 e) = 0.372; E[max(0, u)] = (2/pi)(16/35) r / 2 = 0.146 r for the
   * biweight) = 3.3e-4 at r = 0.1 m; the reflected segments (weight F <= 0.021) start and
   * end on a facet and lose at most 2 x 0.021 sigma_s tan(phi) 0.146 r = 7.5e-5 (sigma_s = 2);
   * later reflections F^2 of that: BIAS = 5e-4 relative in all.
   * Noise: the map's noise is shared by all the pixels (their tubes overlap near the camera),
   * so the per-image spread says nothing about it: 8 seeds, the standard error from the
   * spread of the 8 image means (7 dof), each channel within the two-sided Student t quantile
   * at a family-wise 1e-3 over 2 variants x 3 channels (Bonferroni), plus BIAS n^2. */
  wl_cl *cl = wl_test_cl(state);
  static const char *const variants[2][2] = {
      {"caustic map", "\"global_photons\":100000,\"caustic_photons\":400000"},
      {"global map only", "\"global_photons\":400000,\"caustic_photons\":0"}};
  enum { W = 8, SPP = 4, NV = 2 };
  const double n2 = 1.33 * 1.33, bias = 5e-4;
  const double q = st_t_quantile(1e-3 / (3 * NV), PMB_SEEDS - 1);
  for (int v = 0; v < NV; ++v) {
    double t0 = now_s(), x[3][PMB_SEEDS];
    unsigned long long nvol = 0;
    for (int s = 0; s < PMB_SEEDS; ++s) {
      char integ[512];
      snprintf(integ, sizeof integ,
               "{\"type\":\"pm\",\"max_depth\":256,\"rr_depth\":8,\"seed\":%d,%s,"
               "\"volume_radius\":%g}", 31 + s, variants[v][1], PMB_R);
      char *json = pm_ball_centre_scene("{\"sigma_a\":0,\"sigma_s\":[0.5,1,2],\"g\":0}", integ,
                                        W, SPP);
      wl_scene sc;
      wl_render_stats st;
      float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
      assert_int_equal(st.nonfinite_samples, 0);
      assert_true(fabs(st.volume_radius - PMB_R) < 1e-6);
      nvol += st.volume_photons;
      for (int c = 0; c < 3; ++c) {
        double se;
        wl_test_image_mean(rgb, (size_t)W * W, c, &x[c][s], &se);
      }
      free(rgb);
      free(json);
      wl_scene_free(&sc);
    }
    for (int c = 0; c < 3; ++c) {
      double m, var;
      st_mean_var(x[c], PMB_SEEDS, &m, &var);
      double se = sqrt(var / PMB_SEEDS), tol = q * se + bias * n2;
      print_message("  pm ball furnace (%s), channel %d: %.4f +- %.4f over %d seeds (n^2 = "
                    "%.4f, %+.2f se, tolerance %.4f)\n", variants[v][0], c, m, se, PMB_SEEDS,
                    n2, (m - n2) / se, tol);
      assert_true(fabs(m - n2) <= tol);
    }
    print_message("  (%llu volume photons a render, %.1f s)\n", nvol / PMB_SEEDS, now_s() - t0);
  }
}

static void test_media_render_pm_filled_furnace(void **state) {
  /* pm with the grey medium (sigma_s = 1, g = 0) filling the emitter sphere, camera inside:
   * 1 within 0.10 + 4.5 se, a loose bound from one seed (measured +1.8 %; no wall crosses
   * the beams except the emitter's). Not yet in the form of test_media_render_pm_furnace (a
   * t bound on the spread between seeds): here pm_medium_direct's NEE from medium points
   * near the emitter, which it samples by area without MIS, has unbounded variance (the
   * 1/d^2 of points close to the wall), so a few seeds' spread would not bound its error
   * honestly. Twice: (a) the emitter sphere names the
   * medium on its inner side ("medium_outside": "m", its normals point inwards), so its
   * photons start in "m"; (b) the same scene without that key. (b) is the same scene for pt
   * (camera paths carry the medium they started in, and the emitter is no interface), and
   * pt renders it as 1.000.
   * (b) used to load, and pm rendered 0.006 (its photons started in the vacuum, as an area
   * light emits into its shape's medium_outside) while pt rendered 1: the loader now refuses
   * an emitter shape without medium_outside in a scene with media, naming the field. */
  wl_cl *cl = wl_test_cl(state);
  enum { W = 12, SPP = 4 };
  for (int k = 0; k < 2; ++k) {
    char *json = furnace_scene_x("{\"sigma_a\":0,\"sigma_s\":1,\"g\":0}",
                                 "{\"type\":\"pm\",\"max_depth\":256,\"rr_depth\":8,\"seed\":3,"
                                 "\"global_photons\":100000,\"caustic_photons\":0}",
                                 W, SPP, 1);
    if (k == 1) { /* drop the emitter's medium interface */
      const char *key = ",\"medium_outside\":\"m\"";
      char *q = strstr(json, key);
      assert_non_null(q);
      memmove(q, q + strlen(key), strlen(q + strlen(key)) + 1);
      assert_null(strstr(json, "medium_outside"));
      wl_scene bad;
      char err[512];
      int rc = wl_scene_load_string(json, "filled.json", ".", NULL, 0, &bad, err, sizeof err);
      print_message("  emitter without medium_outside: %s\n", err);
      assert_int_not_equal(rc, 0);
      assert_non_null(strstr(err, "shapes[0].medium_outside"));
      assert_null(strchr(err, '\n'));
      free(json);
      continue;
    }
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    double m, se;
    wl_test_image_mean(rgb, (size_t)W * W, 0, &m, &se);
    print_message("  pm filled furnace, emitter %s: %.4f +- %.4f, %llu volume photons\n",
                  k ? "without a medium interface" : "with medium_outside", m, se,
                  (unsigned long long)st.volume_photons);
    free(rgb);
    free(json);
    wl_scene_free(&sc);
    assert_int_equal(st.nonfinite_samples, 0);
    assert_true(fabs(m - 1.0) <= 0.10 + Z_BOUND * se);
  }
}

/* ------------------------------------------------------------------ 6. point light in a medium */

/* The camera model of host/render_setup.c camera_params, in double: the direction of screen point
 * (sx, sy) in [-1, 1]^2 (sx right, sy up) is normalize(w + sx u + sy v), u = r tan(fov/2) aspect,
 * v = v tan(fov/2), r = w x up, v = r x w. */
typedef struct {
  double o[3], w[3], u[3], v[3];
} cam_d;

static cam_d cam_make(const double pos[3], const double at[3], const double up[3], double fov_deg,
                      double aspect) {
  cam_d c;
  double w[3] = {at[0] - pos[0], at[1] - pos[1], at[2] - pos[2]};
  double l = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  for (int i = 0; i < 3; ++i) w[i] /= l;
  double r[3] = {w[1] * up[2] - w[2] * up[1], w[2] * up[0] - w[0] * up[2], w[0] * up[1] - w[1] * up[0]};
  l = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  for (int i = 0; i < 3; ++i) r[i] /= l;
  double v[3] = {r[1] * w[2] - r[2] * w[1], r[2] * w[0] - r[0] * w[2], r[0] * w[1] - r[1] * w[0]};
  double th = tan(0.5 * fov_deg * PI / 180.0);
  for (int i = 0; i < 3; ++i)
    c.o[i] = pos[i], c.w[i] = w[i], c.u[i] = r[i] * th * aspect, c.v[i] = v[i] * th;
  return c;
}

static void cam_dir(const cam_d *c, double sx, double sy, double d[3]) {
  double l = 0;
  for (int i = 0; i < 3; ++i) d[i] = c->w[i] + sx * c->u[i] + sy * c->v[i], l += d[i] * d[i];
  l = sqrt(l);
  for (int i = 0; i < 3; ++i) d[i] /= l;
}

static void test_media_render_point_light_lambert_floor(void **state) {
  /* a Lambert floor (albedo 0.5) in an absorbing sea (sigma_a = (0.2, 0.5, 1), sigma_s = 0) lit
   * by a point light in the sea, seen from 1 m above: pixel = albedo/pi I cos_l / r_l^2
   * e^{-sigma_a (r_l + t_cam)}, deterministic (NEE of a point light; the bounce ray escapes to
   * infinity in the sea, transmittance 0). Checks the shadow ray's transmittance at a surface
   * (the medium on the light's side) and the camera segment's. */
  wl_cl *cl = wl_test_cl(state);
  enum { W = 32, SPP = 256, Q = 8 };
  static const double sa[3] = {0.2, 0.5, 1.0}, lp[3] = {0.3, 0.8, 0.2}, I = 2.0, alb = 0.5;
  const double pos[3] = {0, 1, 0}, at[3] = {0, 0, 0}, up[3] = {0, 0, -1};
  char json[2048];
  snprintf(json, sizeof json,
           "{\"camera\":{\"position\":[0,1,0],\"look_at\":[0,0,0],\"up\":[0,0,-1],\"fov_deg\":60,"
           "\"medium\":\"sea\"},\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},"
           "\"integrator\":{\"type\":\"pt\",\"max_depth\":2,\"rr_depth\":1024,\"seed\":2},"
           "\"media\":{\"sea\":{\"sigma_a\":[0.2,0.5,1.0],\"sigma_s\":0}},"
           "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}],"
           "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-2,0,-2],[-2,0,2],[2,0,2],[2,0,-2]]}],"
           "\"lights\":[{\"type\":\"point\",\"position\":[0.3,0.8,0.2],\"intensity\":2,\"medium\":\"sea\"}]}",
           W, W, SPP);
  wl_scene sc;
  wl_render_stats st;
  float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
  assert_int_equal(st.nonfinite_samples, 0);
  assert_int_equal(sc.lights[0].medium, 1);
  cam_d cam = cam_make(pos, at, up, 60.0, 1.0);
  /* Reference: the footprint mean over a Q x Q midpoint grid. Tolerance: the CMJ pattern has
   * one sample in each cell of a 16 x 16 grid, so its mean differs from the footprint mean by
   * at most about one cell's variation, osc / 16 (osc = max - min over the footprint); take
   * osc / 8, plus 1e-5 relative for float rounding (distances ~1 m, exp, the 256-term sum). */
  double worst = 0;
  for (int py = 0; py < W; ++py)
    for (int px = 0; px < W; ++px) {
      double mu[3] = {0, 0, 0}, lo[3] = {1e30, 1e30, 1e30}, hi[3] = {0, 0, 0};
      for (int qy = 0; qy < Q; ++qy)
        for (int qx = 0; qx < Q; ++qx) {
          double d[3];
          cam_dir(&cam, 2.0 * (px + (qx + 0.5) / Q) / W - 1, 1 - 2.0 * (py + (qy + 0.5) / Q) / W, d);
          double tc = -pos[1] / d[1], x[3] = {pos[0] + tc * d[0], 0, pos[2] + tc * d[2]};
          double lv[3] = {lp[0] - x[0], lp[1], lp[2] - x[2]};
          double rl = sqrt(lv[0] * lv[0] + lv[1] * lv[1] + lv[2] * lv[2]), cosl = lv[1] / rl;
          for (int c = 0; c < 3; ++c) {
            double f = alb / PI * I * cosl / (rl * rl) * exp(-sa[c] * (rl + tc));
            mu[c] += f / (Q * Q), lo[c] = fmin(lo[c], f), hi[c] = fmax(hi[c], f);
          }
        }
      for (int c = 0; c < 3; ++c) {
        double v = rgb[3 * (py * W + px) + c], tol = (hi[c] - lo[c]) / 8 + 1e-5 * mu[c];
        if (fabs(v - mu[c]) / tol > worst) worst = fabs(v - mu[c]) / tol;
        if (fabs(v - mu[c]) > tol)
          print_error("  pixel (%d,%d) ch %d: %.6g, expected %.6g +- %.2g\n", px, py, c, v, mu[c], tol);
        assert_true(fabs(v - mu[c]) <= tol);
      }
    }
  const float *cp = rgb + 3 * ((W / 2) * W + W / 2);
  print_message("  point light over a floor in the sea: centre (%.5f, %.5f, %.5f), worst pixel %.2f of "
                "its tolerance\n", cp[0], cp[1], cp[2], worst);
  free(rgb);
  wl_scene_free(&sc);
}

/* Single scattering of a point light (intensity I at lp) seen along the ray o + t d in an
 * infinite homogeneous medium, channel c:
 *   L = int_0^inf sigma_s e^{-sigma_t t} p(cos) I e^{-sigma_t r} / r^2 dt,
 * r = |lp - x(t)|, cos = the cosine between the light's propagation (x - lp)/r and the
 * scattered direction towards the camera, -d; p = Henyey-Greenstein. Composite Simpson
 * on [0, 40 m] (the integrand falls as e^{-2 sigma_t t} beyond the light, < 1e-13 there;
 * r >= 0.7 m keeps it smooth on the 1 cm step). */
static double single_scatter(const double o[3], const double d[3], const double lp[3], double I,
                             double ss, double st, double g) {
  enum { NS = 4000 };
  const double T = 40.0, h = T / NS;
  double sum = 0;
  for (int i = 0; i <= NS; ++i) {
    double t = i * h, x[3], lv[3], r2 = 0, dotv = 0;
    for (int k = 0; k < 3; ++k) x[k] = o[k] + t * d[k], lv[k] = x[k] - lp[k], r2 += lv[k] * lv[k];
    double r = sqrt(r2);
    for (int k = 0; k < 3; ++k) dotv += lv[k] / r * -d[k];
    double p = (1 - g * g) / (4 * PI * pow(1 + g * g - 2 * g * dotv, 1.5));
    double f = ss * exp(-st * (t + r)) * p * I / r2;
    sum += f * (i == 0 || i == NS ? 1 : (i % 2 ? 4 : 2));
  }
  return sum * h / 3;
}

static void test_media_render_single_scattering_point_light(void **state) {
  /* camera and point light inside a chromatic fog (sigma_a = (0.05, 0.1, 0.2), sigma_s =
   * (0.4, 0.3, 0.2)), the light above and ahead, out of view; max_depth 1 keeps single
   * scattering only (the NEE at the first medium vertex). g = +0.7 and -0.7: the image is the
   * integral above per pixel. This is what the furnace cannot see: the orientation of the
   * phase function in NEE (p(wo, wi) with wo to the camera, wi to the light), the
   * transmittance of shadow rays that start in a medium, and the free-flight weight
   * sigma_s Tr / pdf with a chromatic sigma_t. Error: the pixels are independent, so the mean
   * of value / reference over the pixels is 1 within 4.5 se (se from the spread of the
   * ratios), plus 1e-3 for the reference (3 x 3 footprint midpoints and Simpson: against
   * 12 x 12 midpoints and a 4x finer Simpson to 60 m it is within 2.3e-4 in every pixel,
   * mean 1.5e-4); the top and bottom halves (which see the light at
   * different scattering angles) are checked on their own too. */
  wl_cl *cl = wl_test_cl(state);
  enum { W = 16, SPP = 256, Q = 3 };
  static const double ss[3] = {0.4, 0.3, 0.2}, sab[3] = {0.05, 0.1, 0.2}, lp[3] = {0, 1.5, 2};
  const double pos[3] = {0, 0, 0}, at[3] = {0, 0, 1}, up[3] = {0, 1, 0}, I = 3.0;
  const double gs[2] = {0.7, -0.7};
  cam_d cam = cam_make(pos, at, up, 40.0, 1.0);
  /* pt (k = 0, 1), then pm (k = 2): its camera segments estimate L V by next-event estimation
   * at a sampled point (pm_medium_direct) and its volume map leaves L V out, so with
   * max_depth 1 the map is empty and the image is the same single scattering */
  for (int k = 0; k < 3; ++k) {
    const char *integ = k < 2 ? "\"pt\"" : "\"pm\",\"global_photons\":1000,\"caustic_photons\":0";
    char json[2048];
    snprintf(json, sizeof json,
             "{\"camera\":{\"position\":[0,0,0],\"look_at\":[0,0,1],\"fov_deg\":40,\"medium\":\"fog\"},"
             "\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},"
             "\"integrator\":{\"type\":%s,\"max_depth\":1,\"rr_depth\":1024,\"seed\":%d},"
             "\"media\":{\"fog\":{\"sigma_a\":[0.05,0.1,0.2],\"sigma_s\":[0.4,0.3,0.2],\"g\":%g}},"
             "\"materials\":[{\"name\":\"black\",\"type\":\"lambert\",\"albedo\":[0,0,0]}],"
             "\"shapes\":[{\"type\":\"quad\",\"material\":\"black\",\"corners\":[[-1,-1,-50],[1,-1,-50],[1,1,-50],[-1,1,-50]]}],"
             "\"lights\":[{\"type\":\"point\",\"position\":[0,1.5,2],\"intensity\":3,\"medium\":\"fog\"}]}",
             W, W, SPP, integ, 11 + k, gs[k % 2]);
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_int_equal(st.nonfinite_samples, 0);
    double sum[2][3] = {{0}}, sum2[2][3] = {{0}}, ref_c = 0;
    for (int py = 0; py < W; ++py)
      for (int px = 0; px < W; ++px) {
        double ref[3] = {0, 0, 0};
        for (int qy = 0; qy < Q; ++qy)
          for (int qx = 0; qx < Q; ++qx) {
            double d[3];
            cam_dir(&cam, 2.0 * (px + (qx + 0.5) / Q) / W - 1, 1 - 2.0 * (py + (qy + 0.5) / Q) / W, d);
            for (int c = 0; c < 3; ++c)
              ref[c] += single_scatter(pos, d, lp, I, ss[c], ss[c] + sab[c], gs[k % 2]) / (Q * Q);
          }
        if (py == W / 2 && px == W / 2) ref_c = ref[0];
        int half = py >= W / 2;
        for (int c = 0; c < 3; ++c) {
          double q = rgb[3 * (py * W + px) + c] / ref[c];
          sum[half][c] += q, sum2[half][c] += q * q;
        }
      }
    const double n = W * W / 2;
    for (int c = 0; c < 3; ++c) {
      double m_all = (sum[0][c] + sum[1][c]) / (2 * n);
      double v_all = fmax((sum2[0][c] + sum2[1][c]) / (2 * n) - m_all * m_all, 0) / (2 * n - 1);
      double se_all = sqrt(v_all);
      print_message("  %s single scattering g = %+.1f channel %d: image / reference = %.6f +- %.4f "
                    "(top %.4f, bottom %.4f)\n", k < 2 ? "pt" : "pm", gs[k % 2], c, m_all, se_all, sum[0][c] / n, sum[1][c] / n);
      assert_true(fabs(m_all - 1) <= Z_BOUND * se_all + 1e-3);
      for (int hf = 0; hf < 2; ++hf) {
        double m = sum[hf][c] / n, se = sqrt(fmax(sum2[hf][c] / n - m * m, 0) / (n - 1));
        assert_true(fabs(m - 1) <= Z_BOUND * se + 1e-3);
      }
    }
    print_message("  (centre pixel: %.5f, reference %.5f)\n", rgb[3 * ((W / 2) * W + W / 2)], ref_c);
    free(rgb);
    wl_scene_free(&sc);
  }
}

/* ------------------------------------------------------------------ 5. bad input */

/* A small valid scene with a medium; each case replaces a piece of it. */
static const char *bad_base =
    "{\"camera\":{\"position\":[0,0,4],\"look_at\":[0,0,0],\"fov_deg\":40%s},"
    "\"film\":{\"width\":4,\"height\":4},\"integrator\":{\"type\":\"%s\"},"
    "\"media\":{\"fog\":%s},"
    "\"materials\":[{\"name\":\"w\",\"type\":\"dielectric\"}],"
    "\"shapes\":[{\"type\":\"quad\",\"material\":\"w\",\"medium_inside\":\"%s\","
    "\"corners\":[[-1,0,-1],[-1,0,1],[1,0,1],[1,0,-1]]}]}";

static void test_media_render_bad_input_names_the_field(void **state) {
  /* every bad medium input fails to load with one line naming the JSON path */
  (void)state;
  static const struct {
    const char *cam, *integ, *fog, *inside, *want_path, *want_word;
  } cases[] = {
      {"", "pt", "{\"preset\":\"water\"}", "mud", "shapes[0].medium_inside", "mud"},
      {",\"medium\":\"lake\"", "pt", "{\"preset\":\"water\"}", "fog", "camera.medium", "lake"},
      {"", "pt", "{\"preset\":\"water\",\"sigma_a\":[1,1,1]}", "fog", "media.fog", "preset"},
      {"", "pt", "{\"sigma_a\":1,\"sigma_s\":[1,-0.5,1]}", "fog", "media.fog.sigma_s", ""},
      {"", "pt", "{\"sigma_a\":1,\"sigma_s\":1,\"g\":1.5}", "fog", "media.fog.g", ""},
      {"", "pt", "{\"sigma_a\":[1,1e999,1],\"sigma_s\":1}", "fog", "media.fog.sigma_a", ""},
      {"", "pt", "{\"sigma_a\":1,\"sigma_s\":1e999}", "fog", "media.fog.sigma_s", ""},
      {"", "pt", "{\"sigma_a\":2e5,\"sigma_s\":0}", "fog", "media.fog.sigma_a", ""},
      {"", "pt", "{\"preset\":\"water_muddy\"}", "fog", "media.fog.preset", "water_muddy"},
      {"", "pt", "{\"sigma_a\":1,\"sigma_s\":1,\"scale\":-1}", "fog", "media.fog.scale", ""},
      {"", "pt", "{\"sigma_a\":1,\"sigma_s\":1,\"density\":2}", "fog", "media.fog.density", "unknown key"},
      /* sppm renders media with photon beams; their knobs are checked */
      {"", "sppm\",\"beam_alpha\":0,\"volume_kernel\":\"box", "{\"preset\":\"water\"}", "fog",
       "integrator.beam_alpha", ""},
      {",\"medium\":\"fog\"", "sppm\",\"beam_k\":0,\"volume_kernel\":\"box",
       "{\"preset\":\"water\"}", "vacuum", "integrator.beam_k", ""},
      {"", "sppm\",\"beam_direct\":3,\"volume_kernel\":\"box", "{\"preset\":\"water\"}",
       "fog", "integrator.beam_direct", ""},
      {"", "sppm\",\"beam_radius\":-1,\"volume_kernel\":\"box", "{\"preset\":\"water\"}",
       "fog", "integrator.beam_radius", ""},
  };
  char json[2048], err[512];
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    snprintf(json, sizeof json, bad_base, cases[i].cam, cases[i].integ, cases[i].fog, cases[i].inside);
    wl_scene sc;
    memset(err, 0, sizeof err);
    int rc = wl_scene_load_string(json, "bad.json", ".", NULL, 0, &sc, err, sizeof err);
    print_message("  case %zu: %s\n", i, err);
    assert_int_equal(rc, WL_ERR_SCENE);
    assert_null(strchr(err, '\n'));
    assert_non_null(strstr(err, "bad.json: "));
    char want[128];
    snprintf(want, sizeof want, "%s: ", cases[i].want_path); /* the path, then the reason */
    if (!strstr(err, want)) print_error("  case %zu: no '%s' in: %s\n", i, want, err);
    assert_non_null(strstr(err, want));
    if (cases[i].want_word[0]) assert_non_null(strstr(err, cases[i].want_word));
    /* nothing left allocated, the scene zeroed */
    assert_null(sc.media);
    assert_int_equal(sc.num_media, 0);
  }
  /* a point light in an unknown medium */
  {
    const char *j =
        "{\"camera\":{\"position\":[0,0,4],\"look_at\":[0,0,0],\"fov_deg\":40},"
        "\"film\":{\"width\":4,\"height\":4},\"media\":{\"fog\":{\"preset\":\"water\"}},"
        "\"materials\":[{\"name\":\"w\",\"type\":\"lambert\",\"albedo\":[1,1,1]}],"
        "\"shapes\":[{\"type\":\"quad\",\"material\":\"w\",\"corners\":[[-1,0,-1],[-1,0,1],[1,0,1],[1,0,-1]]}],"
        "\"lights\":[{\"type\":\"point\",\"position\":[0,1,0],\"intensity\":1,\"medium\":\"smoke\"}]}";
    wl_scene sc;
    int rc = wl_scene_load_string(j, "bad.json", ".", NULL, 0, &sc, err, sizeof err);
    print_message("  point light: %s\n", err);
    assert_int_equal(rc, WL_ERR_SCENE);
    assert_non_null(strstr(err, "bad.json: lights[0].medium: "));
    assert_non_null(strstr(err, "smoke"));
  }
  /* and the base scene itself loads (the cases fail for their one change), with pm too */
  const char *good[3] = {"pt", "pm", "sppm"};
  for (int k = 0; k < 3; ++k) {
    snprintf(json, sizeof json, bad_base, ",\"medium\":\"fog\"", good[k], "{\"preset\":\"water\"}", "fog");
    wl_scene sc;
    int rc = wl_scene_load_string(json, "good.json", ".", NULL, 0, &sc, err, sizeof err);
    if (rc) print_error("  %s\n", err);
    assert_int_equal(rc, 0);
    assert_int_equal(sc.num_media, 2);
    assert_int_equal(sc.camera_medium, 1);
    wl_scene_free(&sc);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_media_render_beer_lambert_slab),
      cmocka_unit_test(test_media_render_furnace_albedo_one),
      cmocka_unit_test(test_media_render_furnace_filled),
      cmocka_unit_test(test_media_render_furnace_absorbing_is_darker),
      cmocka_unit_test(test_media_render_snell_window),
      cmocka_unit_test(test_media_render_pm_furnace),
      cmocka_unit_test(test_media_render_pm_filled_furnace),
      cmocka_unit_test(test_media_render_extremes),
      cmocka_unit_test(test_media_render_point_light_lambert_floor),
      cmocka_unit_test(test_media_render_single_scattering_point_light),
      cmocka_unit_test(test_media_render_bad_input_names_the_field),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  return cmocka_run_group_tests_name("media_render", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
