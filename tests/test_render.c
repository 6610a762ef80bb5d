/* test_render.c: whole renders through wl_render() checked against independent answers.
 *  - white furnace: a Lambert albedo-1 sphere inside a uniform unit emitter reads 1 within
 *    3 sigma (NEE, MIS, Russian roulette all unbiased); a dielectric sphere never gains;
 *  - rough dielectric albedo: one rough interface (GGX and Beckmann, seen from air and from
 *    water) under a unit background reads its directional albedo, reflection plus
 *    radiance-scaled transmission, by double quadrature of bsdf_ref.h's Walter 2007 model,
 *    within a Student t bound on the spread between pixels;
 *  - radiance across water: looking up from under a flat water surface at a unit sky gives
 *    R + (1 - R) n^2 (the (n_t/n_i)^2 radiance law), R from the double Fresnel formula;
 *  - direct light: a Lambert floor under an off-centre rectangular emitter matches, pixel by
 *    pixel, albedo/pi times the irradiance from Lambert's polygon formula (cross-checked by a
 *    400x400 midpoint rule over the light), within Student t quantiles of the spread
 *    between 16 seeds (Bonferroni over the pixels);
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
#include "bsdf_ref.h"
#include "stats_t.h"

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
  /* a smooth glass sphere (1.5) and a rough water sphere in a unit emitter never gain energy
   * (a passive object in a unit furnace: at most 1, within 3 se). The smooth sphere loses only
   * what max_depth truncates (light trapped by total internal reflection between the facets),
   * so it stays close to 1; the rough sphere's level is not known in closed form (many
   * interactions, single-scattering microfacets lose energy at each): its albedo is checked
   * where it is, one interaction at a time (test_render_rough_dielectric_albedo). */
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
    if (!k) assert_true(m >= 0.97);
    free(rgb);
    free(json);
    wl_scene_free(&sc);
  }
}

/* The single-scattering albedo of the rough dielectric as a render: a camera 1 m from an
 * infinite rough interface (a 100 m quad, normal +y: air above, water below) under a uniform
 * unit background on both sides, a 1 deg field of view. Every camera ray meets the surface
 * once; the sampled reflection goes up and the sampled transmission goes down, and each
 * escapes to the background: no second interaction. The pixel therefore reads
 *   rho(wo) = int f(wo, wi) |wi.n| dwi   (reflection + radiance-scaled transmission),
 * the directional albedo of bsdf.h's model (Walter 2007, Fresnel at the microfacet, separable
 * Smith G), which tests/bsdf_ref.h integrates in double (ref_ct_albedo_n: the integral over
 * wi as one over the microfacet normal, Gauss-Legendre panels; radiance mode: transmission
 * times (eta_o / eta_t)^2, eta_o the index on the camera's side). NEE to the background and its
 * MIS weights must add up to the same integral. */
typedef struct {
  const char *name;
  int dist;        /* 0 GGX, 1 Beckmann (bsdf_ref.h numbering) */
  double alpha;
  double theta;    /* camera angle from the normal, degrees */
  int below;       /* 1: the camera is in the water, looking up */
} rough_case;

#define RA_W 16
#define RA_SPP 256
#define RA_NODES 9
static void test_render_rough_dielectric_albedo(void **state) {
  /* Per case the image mean over its 256 pixels against the mean of the quadrature albedo at
   * the 256 pixel-centre directions. The pixels are independent (their own sample streams),
   * so the standard error of the image mean is the spread between pixels / 16 (255 dof; the
   * albedo's own variation over the 1 deg field only widens that spread). Bound: the
   * two-sided Student t quantile at a family-wise 1e-3 over the cases (Bonferroni), plus the
   * quadrature's refinement error |rho_24 - rho_48| and 1e-4 relative for float arithmetic
   * (bsdf.h in float: test_bsdf_ref_values_match_formulas bounds its values to that). */
  wl_cl *cl = wl_test_cl(state);
  static const rough_case cases[] = {
      {"ggx 0.3 air->water", 0, 0.3, 0, 0},      {"ggx 0.3 air->water", 0, 0.3, 60, 0},
      {"ggx 0.3 water->air", 0, 0.3, 30, 1},     {"ggx 0.3 water->air", 0, 0.3, 55, 1},
      {"beckmann 0.5 air->water", 1, 0.5, 75, 0}, {"beckmann 0.5 water->air", 1, 0.5, 45, 1},
  };
  enum { NC = sizeof cases / sizeof cases[0], N = RA_W * RA_W };
  const double q = st_t_quantile(1e-3 / NC, N - 1);
  int bad = 0;
  for (int k = 0; k < NC; ++k) {
    const rough_case *c = &cases[k];
    double th = c->theta * PI / 180.0, pos[3] = {sin(th), c->below ? -cos(th) : cos(th), 0};
    char json[2048];
    snprintf(json, sizeof json,
             "{\"camera\":{\"position\":[%.17g,%.17g,0],\"look_at\":[0,0,0],\"up\":[0,0,1],"
             "\"fov_deg\":1},\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},"
             "\"integrator\":{\"type\":\"pt\",\"max_depth\":4,\"rr_depth\":1024,\"seed\":%d},"
             "\"background\":1,"
             "\"materials\":[{\"name\":\"rough\",\"type\":\"cook_torrance\",\"roughness\":%g,"
             "\"distribution\":\"%s\",\"ior_inside\":1.33,\"ior_outside\":1.0}],"
             "\"shapes\":[{\"type\":\"quad\",\"material\":\"rough\","
             "\"corners\":[[-50,0,-50],[-50,0,50],[50,0,50],[50,0,-50]]}]}",
             pos[0], pos[1], RA_W, RA_W, RA_SPP, 21 + k, c->alpha, c->dist ? "beckmann" : "ggx");
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_int_equal(st.nonfinite_samples, 0);
    /* the camera model (render_setup.c camera_params): pixel centre (px, py) looks along
     * w + sx tan(fov/2) r + sy tan(fov/2) v, r = w x up, v = r x w */
    double w[3] = {-pos[0], -pos[1], 0}, r[3] = {w[1], -w[0], 0}, v[3] = {0, 0, 0};
    v[0] = r[1] * w[2] - r[2] * w[1], v[1] = r[2] * w[0] - r[0] * w[2], v[2] = r[0] * w[1] - r[1] * w[0];
    double tf = tan(0.5 * PI / 180.0), cz[N], czmin = 1, czmax = 0;
    for (int py = 0; py < RA_W; ++py)
      for (int px = 0; px < RA_W; ++px) {
        double sx = 2.0 * (px + 0.5) / RA_W - 1, sy = 1 - 2.0 * (py + 0.5) / RA_W, d[3], l = 0;
        for (int i = 0; i < 3; ++i) d[i] = w[i] + tf * (sx * r[i] + sy * v[i]), l += d[i] * d[i];
        /* cos of wo = -d to the normal on the camera's side */
        double z = (c->below ? d[1] : -d[1]) / sqrt(l);
        cz[py * RA_W + px] = z, czmin = fmin(czmin, z), czmax = fmax(czmax, z);
      }
    /* rho depends on cos theta_o only (isotropic): a table of RA_NODES nodes over the
     * image's range of cos, linear in between. Its error: the refinement |rho_24 - rho_48|
     * at the nodes, and for the interpolation h^2/8 max |rho''|, with rho'' from the second
     * differences of the table (times 2 for safety). The material seen from below is the
     * same integral with the indices swapped. */
    ref_ct_mat m = {c->dist, c->alpha, c->below ? 1.0 : 1.33, c->below ? 1.33 : 1.0, 1, 1};
    double tab[RA_NODES], h = (czmax - czmin) / (RA_NODES - 1), qerr = 0, d2 = 0, ref = 0;
    for (int i = 0; i < RA_NODES; ++i) {
      double z = fmin(czmin + i * h, 1.0);
      rv3 wo = rv(sqrt(fmax(0.0, 1 - z * z)), 0, z);
      double a = ref_ct_albedo_n(&m, wo, 0, 24);
      tab[i] = ref_ct_albedo_n(&m, wo, 0, 48);
      qerr = fmax(qerr, fabs(tab[i] - a));
      if (i >= 2) d2 = fmax(d2, fabs(tab[i] - 2 * tab[i - 1] + tab[i - 2]));
    }
    qerr += 2 * d2 / 8; /* h^2 max|rho''| / 8, h^2 rho'' ~ the second difference */
    for (int p = 0; p < N; ++p) {
      double u = h > 0 ? (cz[p] - czmin) / h : 0;
      int i = (int)fmin(floor(u), RA_NODES - 2);
      ref += (tab[i] + (u - i) * (tab[i + 1] - tab[i])) / N;
    }
    double mean, se;
    wl_test_image_mean(rgb, N, 0, &mean, &se);
    se *= sqrt(N / (N - 1.0)); /* the (n - 1) variance */
    double tol = q * se + qerr + 1e-4 * ref;
    int ok = fabs(mean - ref) <= tol;
    bad += !ok;
    print_message("  %-24s %2.0f deg: render %.5f +- %.5f, albedo by quadrature %.5f "
                  "(+- %.1e), %+.2f se%s\n", c->name, c->theta, mean, se, ref, qerr,
                  (mean - ref) / se, ok ? "" : "  FAIL");
    free(rgb);
    wl_scene_free(&sc);
  }
  assert_int_equal(bad, 0);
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

/* Upper-tail quantile of Student's t with nu degrees of freedom: the normal quantile (by
 * bisection on erfc) and its Cornish-Fisher expansion to nu^-3 (Abramowitz & Stegun 26.7.5). */
static double t_quantile(double p, double nu) {
  double lo = 0, hi = 40;
  for (int i = 0; i < 200; ++i) {
    double mid = 0.5 * (lo + hi);
    if (0.5 * erfc(mid / sqrt(2.0)) > p) lo = mid; else hi = mid;
  }
  double z = 0.5 * (lo + hi), z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * nu) + (5 * z5 + 16 * z3 + 3 * z) / (96 * nu * nu) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * nu * nu * nu);
}

/* Irradiance at x on the floor (normal +y) from the polygon v[0..nv) of unit radiance:
 * E = 1/2 sum_i Theta_i (n . Gamma_i), Lambert's exact formula (Theta_i the angle edge i
 * subtends at x, Gamma_i the unit normal of the plane through x and the edge). */
static double polygon_irradiance(const double (*v)[3], int nv, const double x[3]) {
  double sum = 0;
  for (int i = 0; i < nv; ++i) {
    double a[3], b[3], la = 0, lb = 0;
    for (int k = 0; k < 3; ++k) a[k] = v[i][k] - x[k], b[k] = v[(i + 1) % nv][k] - x[k];
    for (int k = 0; k < 3; ++k) la += a[k] * a[k], lb += b[k] * b[k];
    for (int k = 0; k < 3; ++k) a[k] /= sqrt(la), b[k] /= sqrt(lb);
    double g[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    double sn = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    if (sn > 0) sum += atan2(sn, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) * g[1] / sn;
  }
  return 0.5 * fabs(sum);
}

#define DL_W 16
#define DL_SEEDS 16
#define DL_SUB 6
static void test_render_direct_light_matches_integral(void **state) {
  /* Lambert floor (albedo 0.5) under an off-centre 0.5 x 0.4 m emitter (L = 10) 2 m above,
   * camera 1 m above the floor looking down (image right = +x, image up = -z). Per pixel, the
   * image equals albedo/pi L E(p) averaged over the pixel (a 6 x 6 midpoint grid of it), E by
   * Lambert's polygon formula, which the 400 x 400 midpoint quadrature over the lamp
   * confirms at the pixel centres (to 1e-6). The lamp is off the axis in x and z and not
   * square, so the image mirrored left-right or top-bottom, or transposed, differs from the
   * reference by many tolerances (checked). 16 seeds of 16 spp: per pixel, the mean's
   * standard error from the spread between seeds (15 dof), and every pixel within the
   * two-sided Student t quantile at a family-wise 1e-3 over the 256 pixels (Bonferroni),
   * plus 1e-4 relative for float arithmetic. */
  wl_cl *cl = wl_test_cl(state);
  const char *json =
      "{\"camera\":{\"position\":[0,1,0],\"look_at\":[0,0,0],\"up\":[0,0,-1],\"fov_deg\":60},"
      "\"film\":{\"width\":16,\"height\":16,\"spp\":16},"
      "\"integrator\":{\"type\":\"pt\",\"max_depth\":3,\"seed\":9},"
      "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]},"
      "{\"name\":\"lamp\",\"type\":\"emitter\",\"radiance\":10}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-20,0,-20],[-20,0,20],[20,0,20],[20,0,-20]]},"
      "{\"type\":\"quad\",\"material\":\"lamp\",\"corners\":[[0.05,2,-0.45],[0.55,2,-0.45],[0.55,2,-0.05],[0.05,2,-0.05]]}]}";
  static const double lamp[4][3] = {{0.05, 2, -0.45}, {0.55, 2, -0.45}, {0.55, 2, -0.05}, {0.05, 2, -0.05}};
  enum { N = DL_W * DL_W };
  static double sum[N], sum2[N], ref[N];
  memset(sum, 0, sizeof sum), memset(sum2, 0, sizeof sum2);
  for (int k = 0; k < DL_SEEDS; ++k) {
    char set[48];
    snprintf(set, sizeof set, "integrator.seed=%d", 9 + k);
    const char *sets[1] = {set};
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, sets, 1, &sc, &st);
    if (!k) {
      assert_int_equal(sc.num_lights, 2);
      assert_true(sc.lights[0].n_area.s[1] < -0.99f); /* the light faces down */
    }
    for (int p = 0; p < N; ++p) sum[p] += rgb[3 * p], sum2[p] += (double)rgb[3 * p] * rgb[3 * p];
    free(rgb);
    wl_scene_free(&sc);
  }
  /* camera: right = +x, up = -z, tan(30 deg) half extents, 1 m above the floor */
  double th = tan(30.0 * PI / 180.0);
  for (int py = 0; py < DL_W; ++py)
    for (int px = 0; px < DL_W; ++px) {
      double acc = 0;
      for (int j = 0; j < DL_SUB; ++j)
        for (int i = 0; i < DL_SUB; ++i) {
          double sx = (2.0 * (px + (i + 0.5) / DL_SUB) / DL_W - 1) * th;
          double sy = (1 - 2.0 * (py + (j + 0.5) / DL_SUB) / DL_W) * th;
          double x[3] = {sx, 0, -sy};
          acc += 0.5 / PI * 10.0 * polygon_irradiance(lamp, 4, x);
        }
      ref[py * DL_W + px] = acc / (DL_SUB * DL_SUB);
      /* the quadrature over the lamp at the pixel centre agrees with the formula */
      double sx = (2.0 * (px + 0.5) / DL_W - 1) * th, sy = (1 - 2.0 * (py + 0.5) / DL_W) * th;
      double x[3] = {sx, 0, -sy}, E = 0;
      const int NL = 400;
      for (int i = 0; i < NL; ++i)
        for (int j = 0; j < NL; ++j) {
          double lx = 0.05 + 0.5 * (i + 0.5) / NL, lz = -0.45 + 0.4 * (j + 0.5) / NL;
          double dx = lx - x[0], dy = 2.0, dz = lz - x[2], r2 = dx * dx + dy * dy + dz * dz;
          E += (dy * dy / r2) / r2 * (0.2 / (NL * NL)); /* cos at floor * cos at light */
        }
      assert_true(fabs(E - polygon_irradiance(lamp, 4, x)) <= 1e-6 * E);
    }
  double q = t_quantile(1e-3 / (2.0 * N), DL_SEEDS - 1), worst = 0;
  double tol[N], mirror_lr = 0, mirror_tb = 0, transposed = 0;
  int bad = 0;
  for (int p = 0; p < N; ++p) {
    double m = sum[p] / DL_SEEDS;
    double var = fmax(sum2[p] - DL_SEEDS * m * m, 0) / (DL_SEEDS - 1);
    tol[p] = q * sqrt(var / DL_SEEDS) + 1e-4 * ref[p];
    double r = fabs(m - ref[p]) / tol[p];
    if (!(r <= 1) && bad++ < 5) /* a NaN fails too */
      print_message("  direct light: pixel (%d, %d): %.6f, reference %.6f, tolerance %.2g\n",
                    p % DL_W, p / DL_W, m, ref[p], tol[p]);
    worst = fmax(worst, r);
  }
  for (int py = 0; py < DL_W; ++py)
    for (int px = 0; px < DL_W; ++px) {
      int p = py * DL_W + px;
      mirror_lr = fmax(mirror_lr, fabs(ref[py * DL_W + DL_W - 1 - px] - ref[p]) / tol[p]);
      mirror_tb = fmax(mirror_tb, fabs(ref[(DL_W - 1 - py) * DL_W + px] - ref[p]) / tol[p]);
      transposed = fmax(transposed, fabs(ref[px * DL_W + py] - ref[p]) / tol[p]);
    }
  print_message("  direct light: %d of %d pixels outside q = %.2f se + 1e-4 ref, worst %.2f of "
                "its tolerance; mirrored images differ by %.0f, %.0f, transposed by %.0f "
                "tolerances\n", bad, N, q, worst, mirror_lr, mirror_tb, transposed);
  assert_true(mirror_lr > 10 && mirror_tb > 10 && transposed > 10);
  assert_int_equal(bad, 0);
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
      cmocka_unit_test(test_render_rough_dielectric_albedo),
      cmocka_unit_test(test_render_radiance_scales_into_water),
      cmocka_unit_test(test_render_direct_light_matches_integral),
      cmocka_unit_test(test_render_scale_invariant),
      cmocka_unit_test(test_render_deterministic),
      cmocka_unit_test(test_render_environment_image),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  return cmocka_run_group_tests_name("render", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
