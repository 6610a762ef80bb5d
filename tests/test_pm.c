/* test_pm.c: photon tracing and the pm / sppm integrators against closed forms and pt.
 *
 *  - flux: in a closed box of albedo rho around a point light, every photon hits a wall, so
 *    the stored flux of the global map is Phi (1 + rho + ... + rho^(D-1)) for max_depth D,
 *    and each bounce generation d holds Phi rho^d; the photon count's binomial noise sets the
 *    tolerance.
 *  - analytic caustic: a flat water surface under a delta sun over a diffuse floor; the floor
 *    photons of the caustic map carry E cos(theta_i) T(theta_i) per unit floor area (Fresnel
 *    transmittance T, closed form here in double precision).
 *  - density: the rendered pm image of that floor, seen from under the water with
 *    max_depth 2 (so no light comes back from the water's underside), matches
 *    rho / pi E cos T within the estimate's noise.
 *  - pm and sppm agree with a long pt render of a small diffuse box within statistical error.
 *  - volume photons: a point light inside a medium that fills a black sphere 30 mean free
 *    paths in radius (so every photon collides before it could reach the wall): the volume
 *    map's flux is Phi_c (w_c^2 + ... + w_c^D) per channel for albedo w and max_depth D
 *    (each collision stores the arriving power times w; survivors keep power in
 *    expectation; the first collision, L V, is left to next-event estimation), the grey
 *    second collisions number Binomial(N, w), and nothing but WL_PHF_VOLUME is set.
 */
#include "cl_fixture.h"
#include "kernel_run.h"
#include "sun_flat.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kdtree.h"
#include "pathtrace.h"
#include "scene.h"

static const double PI = 3.14159265358979323846;

/* Fresnel transmittance of unpolarised light from air into water at incidence cos ci. */
static double fresnel_t(double ci, double n) {
  double st = sqrt(1 - ci * ci) / n, ct = sqrt(1 - st * st);
  double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
  return 1 - 0.5 * (rs * rs + rp * rp);
}

static void load(const char *json, const char *const *sets, int nsets, wl_scene *sc) {
  char err[1024];
  int rc = wl_scene_load_string(json, "test.json", ".", sets, nsets, sc, err, sizeof err);
  if (rc) print_error("scene: %s\n", err);
  assert_int_equal(rc, 0);
}

/* Loads json and traces its photon maps as a pm render would (wl_trace_photon_maps). */
static void trace_maps(wl_cl *cl, const char *json, wl_scene *sc, wl_photon **g, uint32_t *ng,
                       wl_photon **c, uint32_t *nc) {
  load(json, NULL, 0, sc);
  wl_render_opts o = {0};
  wl_render_stats st;
  assert_int_equal(wl_trace_photon_maps(cl, sc, &o, g, ng, c, nc, &st), CL_SUCCESS);
}

static uint32_t photon_flags(const wl_photon *p) {
  uint32_t b;
  memcpy(&b, &p->pos.s[3], sizeof b);
  return b & WL_PHF_MASK;
}

/* A closed box, albedo 0.6, inward normals, point light of intensity 1 W/sr inside. */
static const char *BOX_POINT =
    "{\"camera\": {\"position\": [0, 0, 0.5], \"look_at\": [0, 0, 0], \"fov_deg\": 60},"
    " \"film\": {\"width\": 8, \"height\": 8, \"spp\": 1},"
    " \"integrator\": {\"type\": \"pm\", \"max_depth\": 5, \"global_photons\": 400000,"
    "                  \"caustic_photons\": 0, \"seed\": 3},"
    " \"materials\": [{\"name\": \"w\", \"type\": \"lambert\", \"albedo\": [0.6, 0.6, 0.6]}],"
    " \"shapes\": [{\"type\": \"box\", \"material\": \"w\", \"min\": [-1, -1, -1],"
    "              \"max\": [1, 1, 1], \"inward\": true}],"
    " \"lights\": [{\"type\": \"point\", \"position\": [0.1, 0.2, -0.3], \"intensity\": 1}]}";

static void test_pm_flux_closed_box(void **state) {
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_photon *g = NULL, *c = NULL;
  uint32_t ng = 0, nc = 0;
  trace_maps(cl, BOX_POINT, &sc, &g, &ng, &c, &nc);
  const double phi = 4 * PI, rho = 0.6;
  const int depth = sc.max_depth;
  const double n_emit = (double)sc.pm.global_photons;
  double sum_direct = 0, sum_all = 0;
  size_t n_direct = 0;
  for (uint32_t i = 0; i < ng; ++i) {
    double p = (g[i].power.s[0] + g[i].power.s[1] + g[i].power.s[2]) / 3;
    sum_all += p;
    if (photon_flags(&g[i]) & WL_PHF_DIRECT) {
      sum_direct += p;
      ++n_direct;
    }
    /* grey walls keep each photon's power at phi / N */
    assert_true(fabs(p - phi / n_emit) < 1e-6 * phi / n_emit);
  }
  /* every emitted photon hits a wall once: exactly N direct photons carrying phi */
  assert_int_equal(n_direct, sc.pm.global_photons);
  assert_true(fabs(sum_direct - phi) < 1e-4 * phi);
  /* bounce generations survive with probability rho each: a photon stores K photons,
   * P(K > j) = rho^j for j < depth, so E[K] = sum_{j<D} rho^j and E[K^2] = sum_{j<D}
   * (2j + 1) rho^j (K^2 = sum_{j<K} (2j + 1)). The stored flux over phi is the mean of N
   * independent K: 5 sigma = 5 sqrt(Var[K] / N). */
  double expect = 0, ek2 = 0;
  for (int d = 0; d < depth; ++d) expect += pow(rho, d), ek2 += (2 * d + 1) * pow(rho, d);
  double tol = 5.0 * sqrt((ek2 - expect * expect) / n_emit);
  print_message("closed box: stored flux %.5f / emitted %.5f, expected ratio %.5f +- %.5f\n",
                sum_all, phi, expect, tol);
  assert_true(fabs(sum_all / phi - expect) < tol);
  assert_int_equal(nc, 0);
  free(g);
  free(c);
  wl_scene_free(&sc);
}

/* The flat-water sun scene of sun_flat.h (a water sheet at y = 1 over a floor at y = 0, albedo
 * 0.5, delta sun at 60 degrees elevation); max_depth 2 stops photons and camera paths before
 * any interreflection. The camera 0.9 m above the floor sees a 1.04 x 1.04 m patch of it.
 * Tolerance of a rendered mean there: the caustic map puts about 5.1e5 photons on the 64 m^2
 * floor (8e3 per m^2), so the k = 100 estimates have radii near sqrt(100 / (pi 8e3)) = 6.3 cm
 * and the patch holds about 1.08 / (pi 0.063^2) = 87 independent disks, each with relative
 * noise 1/sqrt(k) = 0.1: the mean's sigma is 0.1 / sqrt(87) = 1.1%. Five sigma: 5.4% (the
 * estimates leave the k-th photon out, so they carry no k/(k-1) bias). */
#define PM_RENDER_TOL (5 * 0.1 / sqrt(87.0))
static const char *SUN_FLAT = SUN_FLAT_JSON(
    "{\"type\": \"pm\", \"max_depth\": 2, \"global_photons\": 0,"
    "                  \"caustic_photons\": 1000000, \"k\": 100, \"final_gather\": false,"
    "                  \"seed\": 5}");

static int ray_cmp(const void *a, const void *b) { return memcmp(a, b, sizeof(wl_ray)); }

/* Rays wl_trace_photon_rays takes from a queue of len entries: blocks 0, share, 2 share, ...
 * of 1024. */
static size_t rays_taken(size_t len, size_t share) {
  size_t t = 0;
  for (size_t j = 0; j < len; j += 1024 * share) t += len - j < 1024 ? len - j : 1024;
  return t;
}

/* wl_trace_photon_rays (the bench's photon ray set).
 * BOX_POINT with N = 20000 photons, share 1: every cast. All N first rays start at the point
 * light (its origin is exact), every later one on a wall (max |coordinate| within 1e-3 of
 * 1), with unit directions. A photon is cast once per generation it reaches, K = min(G, 5)
 * casts with P(K > d) = 0.6^d: the count has mean N E[K] and variance N Var[K] (independent
 * photons), checked within 5 sigma (990 casts, less than the 2592 of the last generation).
 * Share 4: exactly rays_taken(N, 4) of the first rays, each of the rays one of share 1's
 * (the same photons take the same paths; only the queues' order differs), and per queue
 * fewer than 1024 rays off a quarter.
 * SUN_FLAT with 1e5 global and 3e5 caustic photons: the first rays of both maps (direction
 * exactly -s, the delta sun's) are every photon traced, over more than one caustic batch. */
static void test_pm_photon_rays(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const char *sets[1] = {"integrator.global_photons=20000"};
  wl_scene sc;
  load(BOX_POINT, sets, 1, &sc);
  wl_render_opts o = {0};
  wl_render_stats st;
  wl_ray *r = NULL, *r4 = NULL;
  size_t n = 0, n4 = 0, at_light = 0, on_wall = 0, at_light4 = 0;
  assert_int_equal(wl_trace_photon_rays(cl, &sc, &o, 1, &r, &n, &st), CL_SUCCESS);
  assert_int_equal(wl_trace_photon_rays(cl, &sc, &o, 4, &r4, &n4, &st), CL_SUCCESS);
  const size_t N = 20000;
  const float light[3] = {0.1f, 0.2f, -0.3f};
  for (size_t i = 0; i < n; ++i) {
    const float *p = r[i].org.s, *d = r[i].dir.s;
    double len = sqrt((double)d[0] * d[0] + (double)d[1] * d[1] + (double)d[2] * d[2]);
    assert_true(fabs(len - 1.0) < 1e-5);
    assert_true(isinf(r[i].dir.s[3]));
    if (p[0] == light[0] && p[1] == light[1] && p[2] == light[2]) {
      ++at_light;
      continue;
    }
    double m = fmax(fabs(p[0]), fmax(fabs(p[1]), fabs(p[2])));
    on_wall += fabs(m - 1.0) < 1e-3;
  }
  double ek = 0, ek2 = 0; /* E[K], E[K^2] */
  for (int k = 1; k <= 5; ++k) {
    double pk = k < 5 ? pow(0.6, k - 1) * 0.4 : pow(0.6, 4);
    ek += k * pk;
    ek2 += k * k * pk;
  }
  double expect = N * ek, tol = 5 * sqrt(N * (ek2 - ek * ek));
  print_message("photon rays: %zu cast (expected %.0f +- %.0f), %zu at the light; share 4: "
                "%zu\n", n, expect, tol, at_light, n4);
  assert_int_equal(at_light, N);
  assert_int_equal(on_wall, n - at_light);
  assert_true(fabs((double)n - expect) < tol);
  qsort(r, n, sizeof *r, ray_cmp);
  for (size_t i = 0; i < n4; ++i) {
    const float *p = r4[i].org.s;
    at_light4 += p[0] == light[0] && p[1] == light[1] && p[2] == light[2];
    assert_non_null(bsearch(&r4[i], r, n, sizeof *r, ray_cmp));
  }
  assert_int_equal(at_light4, rays_taken(N, 4));
  assert_true(fabs((double)n4 - n / 4.0) < 5 * 1024);
  free(r);
  free(r4);
  wl_scene_free(&sc);

  const char *sun_sets[2] = {"integrator.global_photons=100000",
                             "integrator.caustic_photons=300000"};
  load(SUN_FLAT, sun_sets, 2, &sc);
  float s[3] = {0, 0, 0};
  for (size_t i = 0; i < sc.num_lights; ++i)
    if (sc.lights[i].type == WL_LIGHT_SUN)
      for (int k = 0; k < 3; ++k) s[k] = sc.lights[i].p0.s[k];
  assert_int_equal(wl_trace_photon_rays(cl, &sc, &o, 1, &r, &n, &st), CL_SUCCESS);
  size_t first = 0;
  for (size_t i = 0; i < n; ++i)
    first += r[i].dir.s[0] == -s[0] && r[i].dir.s[1] == -s[1] && r[i].dir.s[2] == -s[2];
  print_message("photon rays under the sun: %zu cast, %zu first rays; traced %llu + %llu, "
                "caustic drawn %llu\n", n, first, (unsigned long long)st.photons_traced[0],
                (unsigned long long)st.photons_traced[1],
                (unsigned long long)st.photons_emitted[1]);
  assert_true(st.photons_emitted[1] > (1u << 18)); /* more than one batch (WL_PM_BATCH) */
  assert_int_equal(first, st.photons_traced[0] + st.photons_traced[1]);
  assert_true(n > first);
  free(r);
  wl_scene_free(&sc);
}

static void test_pm_caustic_flux_flat_water(void **state) {
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_photon *g = NULL, *c = NULL;
  uint32_t ng = 0, nc = 0;
  trace_maps(cl, SUN_FLAT, &sc, &g, &ng, &c, &nc);
  assert_int_equal(ng, 0);
  /* floor photons in the central 4 x 4 m (away from the sheet's edges, where the slanted
   * beam leaves the covered area) */
  double sum = 0;
  size_t cnt = 0;
  for (uint32_t i = 0; i < nc; ++i) {
    assert_true((photon_flags(&c[i]) & WL_PHF_ANY) == WL_PHF_CAUSTIC);
    if (fabs(c[i].pos.s[0]) < 2 && fabs(c[i].pos.s[2]) < 2 && fabs(c[i].pos.s[1]) < 1e-3) {
      sum += (c[i].power.s[0] + c[i].power.s[1] + c[i].power.s[2]) / 3;
      ++cnt;
    }
  }
  double ci = cos(30 * PI / 180), e = ci * fresnel_t(ci, 1.33);
  double got = sum / 16.0;
  /* Poisson noise of the photon count in the area */
  double tol = 5.0 * got / sqrt((double)cnt);
  print_message("flat water: floor irradiance %.5f (%zu photons), closed form %.5f +- %.5f\n",
                got, cnt, e, tol);
  assert_true(fabs(got - e) < tol);
  free(g);
  free(c);
  wl_scene_free(&sc);
}

static void test_pm_caustic_render_flat_water(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const char *sets[][1] = {{"integrator.precompute=true"}, {"integrator.precompute=false"}};
  for (int v = 0; v < 2; ++v) {
    wl_scene sc;
    wl_render_stats st;
    float *img = wl_test_render_json(cl, SUN_FLAT, sets[v], 1, &sc, &st);
    size_t npix = (size_t)sc.width * sc.height;
    double mean, se;
    wl_test_image_mean(img, npix, 0, &mean, &se);
    double ci = cos(30 * PI / 180), expect = 0.5 / PI * ci * fresnel_t(ci, 1.33);
    double tol = PM_RENDER_TOL * expect;
    print_message("flat water render (%s): floor radiance %.5f, closed form %.5f +- %.5f\n",
                  sets[v][0], mean, expect, tol);
    assert_true(fabs(mean - expect) < tol);
    free(img);
    wl_scene_free(&sc);
  }
}

/* A flat 4 x 4 m water sheet 1 m over a 16 x 16 m floor, lit from 1 m above its middle by a
 * 0.2 x 0.2 m area light (radiance 10, facing down) or a point light (1 W/sr): either lies
 * inside the sheet's bounding sphere, so its caustic photons come from the cone about the
 * light's normal (area) or about the box's centre (point) that holds the sheet's box, and only
 * those whose ray meets the box are traced (wl_math.h math_box_cone, photon_trace.cl ph_aimed). */
#define AIMED_SCENE(LIGHT_MATERIAL, LIGHT_SHAPE, LIGHTS)                                      \
  "{\"camera\": {\"position\": [0, 0.9, 0], \"look_at\": [0, 0, 0.001], \"up\": [0, 0, 1],"    \
  "             \"fov_deg\": 60},"                                                              \
  " \"film\": {\"width\": 8, \"height\": 8, \"spp\": 1},"                                       \
  " \"integrator\": {\"type\": \"pm\", \"max_depth\": 2, \"global_photons\": 0,"                 \
  "                  \"caustic_photons\": 400000, \"seed\": 9},"                                 \
  " \"materials\": [{\"name\": \"floor\", \"type\": \"lambert\", \"albedo\": [0.5, 0.5, 0.5]},"   \
  "               {\"name\": \"water\", \"type\": \"dielectric\", \"ior_inside\": 1.33,"        \
  "                \"ior_outside\": 1.0}" LIGHT_MATERIAL "],"                                   \
  " \"shapes\": [{\"type\": \"quad\", \"material\": \"floor\","                                  \
  "              \"corners\": [[-8, 0, -8], [-8, 0, 8], [8, 0, 8], [8, 0, -8]]},"               \
  "             {\"type\": \"quad\", \"material\": \"water\","                                   \
  "              \"corners\": [[-2, 1, -2], [-2, 1, 2], [2, 1, 2], [2, 1, -2]]}" LIGHT_SHAPE    \
  "]" LIGHTS "}"
static const char *AIMED_AREA = AIMED_SCENE(
    ", {\"name\": \"light\", \"type\": \"emitter\", \"radiance\": 10}",
    ", {\"type\": \"quad\", \"material\": \"light\", \"corners\": [[-0.1, 2, -0.1], [0.1, 2, -0.1],"
    " [0.1, 2, 0.1], [-0.1, 2, 0.1]]}", "");
static const char *AIMED_POINT = AIMED_SCENE(
    "", "", ", \"lights\": [{\"type\": \"point\", \"position\": [0, 2, 0], \"intensity\": 1}]");

/* Aimed caustic photons against a quadrature. The flux that reaches the sheet is
 * Phi_s = int_light int_sheet L cos_l cos_s / r^2 dA dA (cos_l = cos_s = h / r; for the point
 * light int_sheet I cos_s / r^2 dA), and the flux that the floor's caustic photons carry is
 * Phi_t, the same integral with the Fresnel transmittance T(cos_s) in it (midpoint rule, 4 x 4
 * points on the light and 400 x 400 on the sheet: the integrand changes on the scale of
 * h = 1 m, so its error is ~(1 cm)^2 / h^2 = 1e-4 relative). Every traced photon is aimed at
 * the sheet, so the stored share of the traced photons is Phi_t / Phi_s (binomial noise); the
 * traced count is the caustic photon count to within the pilot's share estimate (65536
 * samples: < 1% at 5 sigma) and its binomial noise; the photons carry (nearly: the area
 * light's cone share varies by < 1% over it) the same power, so the stored flux has the
 * binomial noise of the stored count. Without aiming (every photon of the lobe or sphere
 * traced) the stored share would be the sheet's view factor times the mean T (0.77 for the
 * area light); without the cone's share in the photon power the flux would be 12% (area) or
 * 3 times (point) too high. */
static void test_pm_caustic_aimed_inside_sphere(void **state) {
  wl_cl *cl = wl_test_cl(state);
  for (int v = 0; v < 2; ++v) {
    wl_scene sc;
    load(v ? AIMED_POINT : AIMED_AREA, NULL, 0, &sc);
    wl_render_opts o = {0};
    wl_render_stats st;
    wl_photon *g = NULL, *c = NULL;
    uint32_t ng = 0, nc = 0;
    assert_int_equal(wl_trace_photon_maps(cl, &sc, &o, &g, &ng, &c, &nc, &st), CL_SUCCESS);
    const double a = 0.2, h = 1, n = (double)sc.pm.caustic_photons;
    double phi_s = 0, phi_t = 0;
    const int nl = v ? 1 : 4, ns = 400;
    for (int i = 0; i < nl * nl; ++i) {
      double lx = v ? 0 : a * ((i % nl + 0.5) / nl - 0.5);
      double lz = v ? 0 : a * ((i / nl + 0.5) / nl - 0.5);
      for (int j = 0; j < ns * ns; ++j) {
        double x = 4.0 * ((j % ns + 0.5) / ns - 0.5) - lx;
        double z = 4.0 * ((j / ns + 0.5) / ns - 0.5) - lz;
        double r2 = x * x + z * z + h * h, cs = h / sqrt(r2);
        double e = (v ? cs / r2 : 10.0 * cs * cs / r2 * (a * a / (nl * nl))) *
                   (16.0 / ((double)ns * ns));
        phi_s += e;
        phi_t += e * fresnel_t(cs, 1.33);
      }
    }
    double sum = 0;
    for (uint32_t i = 0; i < nc; ++i) {
      assert_true((photon_flags(&c[i]) & WL_PHF_ANY) == WL_PHF_CAUSTIC);
      assert_true(fabs(c[i].pos.s[1]) < 1e-3); /* on the floor */
      sum += (c[i].power.s[0] + c[i].power.s[1] + c[i].power.s[2]) / 3;
    }
    const double traced = (double)st.photons_traced[1], emitted = (double)st.photons_emitted[1];
    const double share = phi_t / phi_s, sd = sqrt(traced * share * (1 - share));
    print_message("aimed caustic (%s light): %.0f emitted, %.0f traced (share %.4f), %u stored;"
                  " stored/traced %.4f, expected %.4f +- %.4f; flux %.5f, expected %.5f +- "
                  "%.5f\n", v ? "point" : "area", emitted, traced, st.caustic_aim_share, nc,
                  nc / traced, share, 5 * sd / traced, sum, phi_t,
                  5 * phi_t / sqrt((double)nc));
    assert_true(emitted == ceil(n / st.caustic_aim_share));
    assert_true(fabs(traced - n) < 0.01 * n + 5 * sqrt(n));
    assert_true(fabs(nc - traced * share) < 5 * sd);
    assert_true(fabs(sum - phi_t) < 5 * phi_t / sqrt((double)nc));
    free(g);
    free(c);
    wl_scene_free(&sc);
  }
}

/* P(N < k) for N ~ Poisson(mu). */
static double poisson_cdf_below(int k, double mu) {
  double term = exp(-mu), sum = 0;
  for (int i = 0; i < k; ++i) {
    sum += term;
    term *= mu / (i + 1);
  }
  return sum;
}

/* The k-NN density estimate (k - 1) / (pi r_k^2) of a Poisson process of rate lambda (the k-th
 * photon, on the disc's boundary, left out: pm_irradiance_of) exceeds (1 + d) lambda exactly
 * when the disk of mean count (k - 1) / (1 + d) holds >= k points, and falls below
 * (1 - d) lambda when the disk of mean (k - 1) / (1 - d) holds < k. Returns the d at which
 * either tail has probability p (bisection). */
static double knn_bound(int k, double p, int upper) {
  double lo = 0, hi = upper ? 10 : 1;
  for (int it = 0; it < 60; ++it) {
    double d = 0.5 * (lo + hi);
    double q = upper ? 1 - poisson_cdf_below(k, (k - 1) / (1 + d))
                     : poisson_cdf_below(k, (k - 1) / (1 - d));
    if (q > p) lo = d; else hi = d;
  }
  return hi;
}

/* A 20 x 20 m diffuse plane 1 m under a point light of intensity 1 W/sr. */
static const char *PLANE_POINT =
    "{\"camera\": {\"position\": [0, 2, 0.1], \"look_at\": [0, 0, 0], \"fov_deg\": 60},"
    " \"film\": {\"width\": 8, \"height\": 8, \"spp\": 1},"
    " \"integrator\": {\"type\": \"pm\", \"max_depth\": 1, \"global_photons\": 2000000,"
    "                  \"caustic_photons\": 0, \"seed\": 11},"
    " \"materials\": [{\"name\": \"w\", \"type\": \"lambert\", \"albedo\": [0.5, 0.5, 0.5]}],"
    " \"shapes\": [{\"type\": \"quad\", \"material\": \"w\","
    "              \"corners\": [[-10, 0, -10], [-10, 0, 10], [10, 0, 10], [10, 0, -10]]}],"
    " \"lights\": [{\"type\": \"point\", \"position\": [0, 1, 0], \"intensity\": 1}]}";

/* The k-NN irradiance estimate (pm_irradiance, box filter) at points of the plane against
 * I cos(theta) / d^2. Each point's estimate must lie inside the Poisson bounds that give a
 * 1e-4 chance over all points (knn_bound); the mean relative error over nq points has noise
 * 1/sqrt(k nq) (the disks do not overlap: points are 0.3 m apart, radii < 10 cm), plus the
 * O((r/h)^2) curvature of the irradiance over the disk (< 1e-3 here); (k - 1) / (pi r_k^2)
 * has no k/(k-1) bias. The cone filter (k_c = 1.5) weights photons by
 * 1 - d/(k_c r) and normalises by 1 - 2/(3 k_c): unbiased for a uniform density, with a
 * noise no larger than the box's times 1/sqrt(mean of w^2)/(mean of w) < 1.3. */
static void test_pm_density_point_light(void **state) {
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_photon *g = NULL, *c = NULL;
  uint32_t ng = 0, nc = 0;
  trace_maps(cl, PLANE_POINT, &sc, &g, &ng, &c, &nc);
  const int k = 64;
  const cl_uint nq = 400;
  cl_float4 *q = calloc(nq, sizeof *q), *nrm = calloc(nq, sizeof *nrm), *out = calloc(nq, sizeof *out);
  assert_non_null(q); assert_non_null(nrm); assert_non_null(out);
  for (cl_uint i = 0; i < nq; ++i) { /* a 20 x 20 grid over [-3, 3]^2, away from the edges */
    q[i].s[0] = (float)(-3.0 + 6.0 * (i % 20) / 19.0);
    q[i].s[2] = (float)(-3.0 + 6.0 * (i / 20) / 19.0);
    nrm[i].s[1] = 1;
  }
  cl_kernel kern = wl_test_kernel(cl, "tests/pm_test.cl", "t_pm_irradiance");
  cl_mem bp = wl_test_buffer(cl, ng * sizeof(wl_photon), g);
  cl_mem bq = wl_test_buffer(cl, nq * sizeof *q, q), bn = wl_test_buffer(cl, nq * sizeof *nrm, nrm);
  cl_mem bo = wl_test_buffer(cl, nq * sizeof *out, NULL);
  const cl_uint mask = WL_PHF_DIRECT;
  const cl_int kk = k;
  const cl_float max_r2 = 1.0f;
  for (int filt = 0; filt < 2; ++filt) {
    const cl_float cone = filt ? 1.5f : 0.0f;
    assert_int_equal(wl_cl_args(kern, 10, WL_ARG(bp), WL_ARG(ng), WL_ARG(bq), WL_ARG(bn),
                                WL_ARG(nq), WL_ARG(mask), WL_ARG(kk), WL_ARG(max_r2), WL_ARG(cone),
                                WL_ARG(bo)),
                     CL_SUCCESS);
    wl_test_run(cl, kern, nq);
    wl_test_read(cl, bo, nq * sizeof *out, out);
    double sum = 0, worst = 0, worst_up = 0, worst_down = 0;
    for (cl_uint i = 0; i < nq; ++i) {
      double x = q[i].s[0], z = q[i].s[2], d2 = x * x + z * z + 1;
      double e = 1.0 / d2 * (1.0 / sqrt(d2)); /* I cos / d^2, cos = 1 / d */
      double rel = out[i].s[0] / e - 1;
      sum += rel;
      if (fabs(rel) > worst) worst = fabs(rel);
      if (rel > worst_up) worst_up = rel;
      if (-rel > worst_down) worst_down = -rel;
    }
    double mean = sum / nq;
    double sig = (filt ? 1.3 : 1.0) / sqrt((double)k);
    double up = knn_bound(k, 1e-4 / nq, 1), down = knn_bound(k, 1e-4 / nq, 0);
    if (filt) up *= 1.3, down *= 1.3;
    print_message("point light density (%s): mean relative error %+.4f (bound %.4f), worst "
                  "%.3f (bounds +%.3f / -%.3f)\n", filt ? "cone 1.5" : "box", mean,
                  5 * sig / sqrt((double)nq) + 1e-3, worst, up, down);
    assert_true(fabs(mean) < 5 * sig / sqrt((double)nq) + 1e-3);
    assert_true(worst_up < up && worst_down < down);
  }
  cl_mem *bs[4] = {&bp, &bq, &bn, &bo};
  for (int i = 0; i < 4; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(kern);
  free(q); free(nrm); free(out); free(g); free(c);
  wl_scene_free(&sc);
}

/* pm_precompute (the picks of each small subtree answered as one batch, the nodes above the
 * subtrees by hinted searches) against one pm_irradiance search a pick (t_pm_pick_irradiance)
 * on the closed box's global map: trees of the first n photons for n = 1, 2, 31, 32, 63, 64,
 * 65 (around the 6-level subtrees: one subtree, then two), 1000 and 2.10^5. Every photon that
 * is not picked must come out bit for bit; every pick must keep its position, direction and
 * flags, gain WL_PHF_IRR, and carry the per-pick irradiance within 1e-4 (float sums of 50
 * weighted terms in another order). The batches' distances are summed lane by lane, so a
 * near-tie at the k-th distance may swap one photon, a change of at most the cone weight of
 * the k-th, 1 - 1/1.1, over the sum of about k weights: 1 in 1000 picks may differ by up to
 * 2 %. */
static void test_pm_precompute_matches_per_photon(void **state) {
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  wl_photon *g = NULL, *c = NULL;
  uint32_t ng = 0, nc = 0;
  trace_maps(cl, BOX_POINT, &sc, &g, &ng, &c, &nc);
  static const uint32_t sizes[] = {1, 2, 31, 32, 63, 64, 65, 1000, 200000};
  assert_true(ng >= 200000);
  cl_program prog = NULL;
  assert_int_equal(wl_cl_program(cl, "tests/pm_test.cl", "", &prog), CL_SUCCESS);
  wl_kdtree kd;
  assert_int_equal(wl_kdtree_init(cl, prog, &kd), CL_SUCCESS);
  cl_kernel kpre = NULL, kref = NULL;
  assert_int_equal(wl_cl_kernel(cl, prog, "pm_precompute", &kpre), CL_SUCCESS);
  assert_int_equal(wl_cl_kernel(cl, prog, "t_pm_pick_irradiance", &kref), CL_SUCCESS);
  const cl_uint mask = WL_PHF_ANY;
  const cl_int k = 50;
  const cl_float max_r2 = 0.01f, cone_k = 1.1f, flat = 0.0f;
  size_t picks_all = 0, off_all = 0;
  for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; ++si) {
    cl_uint n = sizes[si];
    cl_mem bp = wl_test_buffer(cl, n * sizeof(wl_photon), g);
    cl_mem birr = wl_test_buffer(cl, n * sizeof(wl_photon), NULL);
    cl_mem brad = wl_test_buffer(cl, n * sizeof(cl_float2), NULL);
    cl_mem bref = wl_test_buffer(cl, n * sizeof(cl_float4), NULL);
    double ms;
    assert_int_equal(wl_kdtree_build(cl, &kd, bp, n, &ms), CL_SUCCESS);
    cl_uint sub;
    size_t items = wl_pm_precompute_items(n, &sub);
    assert_int_equal(wl_cl_args(kpre, 10, WL_ARG(bp), WL_ARG(n), WL_ARG(mask), WL_ARG(k),
                                WL_ARG(max_r2), WL_ARG(cone_k), WL_ARG(flat), WL_ARG(sub),
                                WL_ARG(brad), WL_ARG(birr)),
                     CL_SUCCESS);
    assert_int_equal(wl_cl_run1d(cl, kpre, items, 1), CL_SUCCESS);
    assert_int_equal(wl_cl_args(kref, 7, WL_ARG(bp), WL_ARG(n), WL_ARG(mask), WL_ARG(k),
                                WL_ARG(max_r2), WL_ARG(cone_k), WL_ARG(bref)),
                     CL_SUCCESS);
    wl_test_run(cl, kref, n);
    wl_photon *t = malloc(n * sizeof *t), *irr = malloc(n * sizeof *irr);
    cl_float4 *ref = malloc(n * sizeof *ref);
    assert_true(t && irr && ref);
    wl_test_read(cl, bp, n * sizeof *t, t);
    wl_test_read(cl, birr, n * sizeof *irr, irr);
    wl_test_read(cl, bref, n * sizeof *ref, ref);
    cl_float2 *rad = malloc(n * sizeof *rad);
    assert_non_null(rad);
    wl_test_read(cl, brad, n * sizeof *rad, rad);
    size_t picks = 0, off = 0;
    for (cl_uint i = 0; i < n; ++i) {
      /* every photon (all pass WL_PHF_ANY) gets its squared k-NN radius, capped at max_r2 */
      if (!(rad[i].s[0] > 0 && rad[i].s[0] <= max_r2))
        fail_msg("n %u: photon %u: squared radius %g", n, i, (double)rad[i].s[0]);
      uint32_t bt, bi;
      memcpy(&bt, &t[i].pos.s[3], sizeof bt);
      memcpy(&bi, &irr[i].pos.s[3], sizeof bi);
      if (!(bt & WL_PHF_IRR_PICK)) {
        if (memcmp(&t[i], &irr[i], sizeof t[i]))
          fail_msg("n %u: photon %u (not picked) changed", n, i);
        continue;
      }
      ++picks;
      if (bi != (bt | WL_PHF_IRR) || memcmp(&t[i].pos, &irr[i].pos, 3 * sizeof(float)) ||
          memcmp(&t[i].power.s[3], &irr[i].power.s[3], sizeof(float)))
        fail_msg("n %u: pick %u: position, direction or flags %#x -> %#x", n, i, bt, bi);
      double mag = 0, diff = 0;
      for (int ch = 0; ch < 3; ++ch) {
        mag = fmax(mag, fabs(ref[i].s[ch]));
        diff = fmax(diff, fabs((double)irr[i].power.s[ch] - ref[i].s[ch]));
      }
      if (diff > 1e-4 * mag + 1e-30) {
        ++off;
        if (diff > 2e-2 * mag)
          fail_msg("n %u: pick %u: irradiance %g %g %g, per pick %g %g %g", n, i,
                   (double)irr[i].power.s[0], (double)irr[i].power.s[1],
                   (double)irr[i].power.s[2], (double)ref[i].s[0], (double)ref[i].s[1],
                   (double)ref[i].s[2]);
      }
    }
    picks_all += picks;
    off_all += off;
    if (n >= 1000) assert_true(picks > n / 8); /* about 1 in 4 */
    free(t);
    free(irr);
    free(ref);
    free(rad);
    cl_mem *bs[4] = {&bp, &birr, &bref, &brad};
    for (int b = 0; b < 4; ++b) wl_cl_release(cl, bs[b], 0);
  }
  print_message("precompute: %zu picks over the trees, %zu beyond 1e-4 of the per-pick "
                "estimate\n", picks_all, off_all);
  assert_true(off_all * 1000 <= picks_all);
  clReleaseKernel(kpre);
  clReleaseKernel(kref);
  wl_kdtree_release(cl, &kd); /* prog stays: wl_cl memoizes it */
  free(g);
  free(c);
  wl_scene_free(&sc);
}

/* Issue 8's check: the tiled floor (2 m checker tiles, no grout) under flat water and the
 * sun; a camera looking straight down at the middle of a tile of each colour sees
 * albedo/pi * E cos(theta) T(theta) of that tile's albedo, per channel. */
static void test_pm_tiles_under_sun(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const double ca[3] = {0.8, 0.6, 0.4}, cb[3] = {0.1, 0.3, 0.7};
  const char *tiles = "materials[0].albedo={\"texture\": \"tiles\", \"tile\": 2, \"grout\": 0,"
                      " \"pattern\": \"checker\", \"color\": [0.8, 0.6, 0.4],"
                      " \"color_b\": [0.1, 0.3, 0.7]}";
  /* the floor quad's uv: u = z + 4 (edge 0-1), v = x + 4 (edge 0-3), metres from corner
   * (-4, 0, -4). 2 m tiles: tile (i, j) = (2, 2) (even: colour a) is z, x in [0, 2), tile
   * (2, 1) (odd: colour b) is z in [0, 2), x in [-2, 0). The cameras see 1.04 m squares
   * centred on (1, 1) and (-1, 1), away from x > 3.4 where the sun also reaches the floor
   * past the sheet's edge. */
  const char *cams[2][2] = {{"camera.position=[1, 0.9, 1]", "camera.look_at=[1, 0, 1.001]"},
                            {"camera.position=[-1, 0.9, 1]", "camera.look_at=[-1, 0, 1.001]"}};
  double ci = cos(30 * PI / 180), e = ci * fresnel_t(ci, 1.33);
  for (int t = 0; t < 2; ++t) {
    const char *sets[3] = {tiles, cams[t][0], cams[t][1]};
    wl_scene sc;
    wl_render_stats st;
    float *img = wl_test_render_json(cl, SUN_FLAT, sets, 3, &sc, &st);
    assert_true(strstr(st.options, "-DWL_FEAT_TEXTURES=1") != NULL);
    size_t npix = (size_t)sc.width * sc.height;
    for (int c = 0; c < 3; ++c) {
      double mean, se;
      wl_test_image_mean(img, npix, c, &mean, &se);
      double expect = (t ? cb[c] : ca[c]) / PI * e;
      double tol = PM_RENDER_TOL * expect; /* as in the flat-water render test */
      print_message("tile %c channel %d: %.5f, closed form %.5f +- %.5f\n", t ? 'b' : 'a', c,
                    mean, expect, tol);
      assert_true(fabs(mean - expect) < tol);
    }
    free(img);
    wl_scene_free(&sc);
  }
}

/* Issue 7's extremes: one photon per map, k far above the photons stored, and 10^7 photons;
 * every image finite and non-negative, the stats' photon counts exact; and pm, whose photon
 * queues run on atomics, gives the same image bit for bit on a second run. */
static void check_finite(const float *img, size_t n) {
  for (size_t i = 0; i < 3 * n; ++i) assert_true(isfinite(img[i]) && img[i] >= 0);
}

static void test_pm_extremes_and_determinism(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const char *one[] = {"integrator.global_photons=1", "integrator.caustic_photons=1"};
  const char *bigk[] = {"integrator.global_photons=40", "integrator.caustic_photons=60",
                        "integrator.k=256", "integrator.final_gather=false"};
  const char *many[] = {"integrator.caustic_photons=10000000", "integrator.precompute=false",
                        "film.width=8", "film.height=8", "film.spp=1"};
  struct { const char *const *sets; int n; uint64_t caustic; } v[] = {
      {one, 2, 1}, {bigk, 4, 60}, {many, 5, 10000000}};
  for (int i = 0; i < 3; ++i) {
    wl_scene sc;
    wl_render_stats st;
    float *img = wl_test_render_json(cl, SUN_FLAT, v[i].sets, v[i].n, &sc, &st);
    check_finite(img, (size_t)sc.width * sc.height);
    /* photons drawn: the count over the pilot's aimed share; traced: about the count (the
     * pilot's 65536 samples fix the share to < 1% at 5 sigma, plus binomial noise) */
    double n = (double)v[i].caustic, traced = (double)st.photons_traced[1];
    assert_true((double)st.photons_emitted[1] == ceil(n / st.caustic_aim_share));
    assert_true(fabs(traced - n) < 0.01 * n + 5 * sqrt(n) + 1);
    assert_true(st.photons_stored[1] <= st.photons_traced[1]); /* max_depth 2: one a path */
    assert_int_equal(st.nonfinite_samples, 0);
    print_message("extremes: %llu caustic photons emitted, %llu traced, %llu stored\n",
                  (unsigned long long)st.photons_emitted[1],
                  (unsigned long long)st.photons_traced[1],
                  (unsigned long long)st.photons_stored[1]);
    free(img);
    wl_scene_free(&sc);
  }
  const char *det[] = {"integrator.global_photons=20000", "integrator.caustic_photons=50000",
                       "integrator.max_depth=5"};
  wl_scene sa, sb;
  wl_render_stats st;
  float *a = wl_test_render_json(cl, SUN_FLAT, det, 3, &sa, &st);
  float *b = wl_test_render_json(cl, SUN_FLAT, det, 3, &sb, &st);
  assert_memory_equal(a, b, (size_t)sa.width * sa.height * 3 * sizeof *a);
  free(a);
  free(b);
  wl_scene_free(&sa);
  wl_scene_free(&sb);
}

/* A small diffuse box lit from a ceiling emitter: pm, pm without final gather and sppm
 * against a long pt render. */
static const char *DIFFUSE_BOX =
    "{\"camera\": {\"position\": [0, 0, 0.95], \"look_at\": [0, 0, 0], \"fov_deg\": 70},"
    " \"film\": {\"width\": 24, \"height\": 24, \"spp\": 16},"
    " \"integrator\": {\"type\": \"pt\", \"max_depth\": 6, \"seed\": 7,"
    "                  \"global_photons\": 200000, \"k\": 100, \"photons_per_pass\": 100000},"
    " \"materials\": [{\"name\": \"w\", \"type\": \"lambert\", \"albedo\": [0.7, 0.5, 0.3]},"
    "               {\"name\": \"e\", \"type\": \"emitter\", \"radiance\": 5}],"
    " \"shapes\": [{\"type\": \"box\", \"material\": \"w\", \"min\": [-1, -1, -1],"
    "              \"max\": [1, 1, 1], \"inward\": true},"
    "             {\"type\": \"quad\", \"material\": \"e\","
    "              \"corners\": [[-0.3, 0.99, -0.3], [0.3, 0.99, -0.3], [0.3, 0.99, 0.3],"
    "                            [-0.3, 0.99, 0.3]]}]}";

static void test_pm_sppm_match_pt(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const char *pt_sets[] = {"film.spp=1024"};
  const char *v[][2] = {{"integrator.type=\"pm\"", "integrator.final_gather=true"},
                        {"integrator.type=\"pm\"", "integrator.final_gather=false"},
                        {"integrator.type=\"pm\"", "integrator.precompute=false"},
                        {"integrator.type=\"sppm\"", "film.spp=64"}};
  wl_scene sc;
  wl_render_stats st;
  float *ref = wl_test_render_json(cl, DIFFUSE_BOX, pt_sets, 1, &sc, &st);
  size_t npix = (size_t)sc.width * sc.height;
  wl_scene_free(&sc);
  for (int i = 0; i < 4; ++i) {
    float *img = wl_test_render_json(cl, DIFFUSE_BOX, v[i], 2, &sc, &st);
    for (int c = 0; c < 3; ++c) {
      double m_ref, se_ref, m, se;
      wl_test_image_mean(ref, npix, c, &m_ref, &se_ref);
      wl_test_image_mean(img, npix, c, &m, &se);
      /* image means: noise of both (pixels as independent), plus 3% for the density
       * estimate's bias (blur at the box's edges, k = 100) */
      double tol = 5 * sqrt(se * se + se_ref * se_ref) + 0.03 * m_ref;
      print_message("%s %s channel %d: %.5f vs pt %.5f (tol %.5f)\n", v[i][0], v[i][1], c, m,
                    m_ref, tol);
      assert_true(fabs(m - m_ref) < tol);
    }
    free(img);
    wl_scene_free(&sc);
  }
  free(ref);
}

/* The depth rule (kd_depth_mask): a camera vertex at depth d reads only the photons whose
 * paths made fewer than max_depth - d bounces, so pm counts the light paths pt counts at the
 * same max_depth. Without it pm read photons of any depth at every vertex and the box at
 * max_depth 2 came out 29 / 17 / 7 % bright (r, g, b), at 6 still 3.9 / 0.8 / 0.2 %. The same
 * for sppm (its visible points keep the limit), 32 passes. Per
 * channel the mean of 3 pm (or sppm) seeds against the mean of 2 pt seeds at 512 spp: 5 standard
 * errors of the difference plus 1 % for the disc estimate's blur at the box's edges
 * (measured 0.2 %). The errors are noise only: pm's from its seeds' spread (the photon
 * map's noise is shared by every pixel of one image), pt's from the pixel-wise difference of
 * its two seeds (its pixels' noise is independent; the image's own shading cancels). */
static void depth_matches_pt(wl_cl *cl, const char *scene, const char *const depths[2]) {
  for (int d = 0; d < 2; ++d) {
    const char *pt1[] = {"film.spp=512", depths[d], "integrator.seed=21"};
    const char *pt2[] = {"film.spp=512", depths[d], "integrator.seed=22"};
    wl_scene sc;
    wl_render_stats st;
    float *ref = wl_test_render_json(cl, scene, pt1, 3, &sc, &st);
    size_t npix = (size_t)sc.width * sc.height;
    wl_scene_free(&sc);
    float *ref2 = wl_test_render_json(cl, scene, pt2, 3, &sc, &st);
    wl_scene_free(&sc);
    for (int integ = 0; integ < 2; ++integ) {
      double m[3][3];
      for (int s = 0; s < 3; ++s) {
        char seed[40];
        snprintf(seed, sizeof seed, "integrator.seed=%d", 11 + s);
        const char *sets[] = {integ ? "integrator.type=\"sppm\"" : "integrator.type=\"pm\"",
                              depths[d], seed, "film.spp=32"};
        float *img = wl_test_render_json(cl, scene, sets, integ ? 4 : 3, &sc, &st);
        for (int c = 0; c < 3; ++c) {
          double se;
          wl_test_image_mean(img, npix, c, &m[s][c], &se);
        }
        free(img);
        wl_scene_free(&sc);
      }
      for (int c = 0; c < 3; ++c) {
        double mean = (m[0][c] + m[1][c] + m[2][c]) / 3, var = 0, m_ref = 0, dd = 0, d1 = 0;
        for (size_t i = 0; i < npix; ++i) {
          double a = ref[3 * i + c], b = ref2[3 * i + c];
          m_ref += (a + b) / (2.0 * npix);
          d1 += (a - b) / npix;
          dd += (a - b) * (a - b) / npix;
        }
        double se_ref = sqrt((dd - d1 * d1) / (4.0 * npix)); /* of the two seeds' mean */
        for (int s = 0; s < 3; ++s) var += (m[s][c] - mean) * (m[s][c] - mean) / 2;
        double tol = 5 * sqrt(var / 3 + se_ref * se_ref) + 0.01 * m_ref;
        print_message("%s channel %d: %s %.5f vs pt %.5f (%+.2f%%, tol %.5f)\n", depths[d], c,
                      integ ? "sppm" : "pm", mean, m_ref, 100 * (mean / m_ref - 1), tol);
        assert_true(fabs(mean - m_ref) < tol);
      }
    }
    free(ref);
    free(ref2);
  }
}

static void test_pm_depth_matches_pt(void **state) {
  static const char *const depths[] = {"integrator.max_depth=2", "integrator.max_depth=4"};
  depth_matches_pt(wl_test_cl(state), DIFFUSE_BOX, depths);
}

/* The same box seen through a glass slab (ior 1.5) in front of the camera: the first diffuse
 * vertex is at depth 2, so a vertex there may read only photons of depth < max_depth - 2.
 * Without the rule, at max_depth 4: pm +36.3 % (red), sppm +34.0 % (its visible points read
 * every photon); with it both within 0.4 %. */
static const char *GLASS_BOX =
    "{\"camera\": {\"position\": [0, 0, 0.95], \"look_at\": [0, 0, 0], \"fov_deg\": 50},"
    " \"film\": {\"width\": 24, \"height\": 24, \"spp\": 16},"
    " \"integrator\": {\"type\": \"pt\", \"max_depth\": 6, \"seed\": 7,"
    "                  \"global_photons\": 200000, \"k\": 100, \"photons_per_pass\": 100000},"
    " \"materials\": [{\"name\": \"w\", \"type\": \"lambert\", \"albedo\": [0.7, 0.5, 0.3]},"
    "               {\"name\": \"g\", \"type\": \"dielectric\", \"ior_inside\": 1.5},"
    "               {\"name\": \"e\", \"type\": \"emitter\", \"radiance\": 5}],"
    " \"shapes\": [{\"type\": \"box\", \"material\": \"w\", \"min\": [-1, -1, -1],"
    "              \"max\": [1, 1, 1], \"inward\": true},"
    "             {\"type\": \"box\", \"material\": \"g\", \"min\": [-0.9, -0.9, 0.7],"
    "              \"max\": [0.9, 0.9, 0.8]},"
    "             {\"type\": \"quad\", \"material\": \"e\","
    "              \"corners\": [[-0.3, 0.99, -0.3], [0.3, 0.99, -0.3], [0.3, 0.99, 0.3],"
    "                            [-0.3, 0.99, 0.3]]}]}";

static void test_pm_depth_through_glass(void **state) {
  static const char *const depths[] = {"integrator.max_depth=4", "integrator.max_depth=6"};
  depth_matches_pt(wl_test_cl(state), GLASS_BOX, depths);
}

/* A point light (1 W/sr) at the centre of a black sphere of radius 15 m filled with fog. */
static const char *FOG_POINT =
    "{\"camera\": {\"position\": [0, 0, 0.5], \"look_at\": [0, 0, 0], \"fov_deg\": 60,"
    "             \"medium\": \"fog\"},"
    " \"film\": {\"width\": 8, \"height\": 8, \"spp\": 1},"
    " \"integrator\": {\"type\": \"pm\", \"max_depth\": 1, \"global_photons\": 200000,"
    "                  \"caustic_photons\": 0, \"seed\": 5},"
    " \"media\": {\"fog\": {\"sigma_a\": [1, 0.5, 0.1], \"sigma_s\": [1, 2, 3], \"g\": 0.7}},"
    " \"materials\": [{\"name\": \"black\", \"type\": \"lambert\", \"albedo\": [0, 0, 0]}],"
    " \"shapes\": [{\"type\": \"sphere\", \"material\": \"black\", \"center\": [0, 0, 0],"
    "              \"radius\": 15, \"subdivisions\": 3, \"medium_inside\": \"fog\"}],"
    " \"lights\": [{\"type\": \"point\", \"position\": [0, 0, 0], \"intensity\": 1,"
    "              \"medium\": \"fog\"}]}";

static void test_pm_volume_photons_flux(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const double sa[3] = {1, 0.5, 0.1}, ss[3] = {1, 2, 3}, phi = 4 * PI;
  for (int grey = 1; grey >= 0; --grey)
    for (int depth = 2; depth <= 6; depth += 4) {
      char d_set[64];
      snprintf(d_set, sizeof d_set, "integrator.max_depth=%d", depth);
      const char *sets[3] = {d_set, "media.fog.sigma_a=0.5", "media.fog.sigma_s=2"};
      wl_scene sc;
      load(FOG_POINT, sets, grey ? 3 : 1, &sc);
      wl_render_opts o = {0};
      wl_render_stats st;
      wl_photon *maps[3];
      uint32_t counts[3];
      assert_int_equal(wl_trace_photon_maps3(cl, &sc, &o, maps, counts, &st), CL_SUCCESS);
      assert_true(counts[2] > 0);
      double sum[3] = {0, 0, 0}, sq = 0;
      for (uint32_t i = 0; i < counts[2]; ++i) {
        const wl_photon *p = &maps[2][i];
        assert_int_equal(photon_flags(p), WL_PHF_VOLUME);
        uint32_t b;
        memcpy(&b, &p->pos.s[3], sizeof b);
        assert_int_equal(b >> 16, 0); /* no normal */
        for (int c = 0; c < 3; ++c) {
          assert_true(isfinite(p->power.s[c]) && p->power.s[c] >= 0);
          sum[c] += p->power.s[c];
          sq += (double)p->power.s[c] * p->power.s[c];
        }
      }
      /* sum over emitted photons of Y_j (what photon j stores, <= depth collisions):
       * N Var(Y) <= N E[Y^2] <= depth E[sum of squares of all stored powers] */
      double se = sqrt(depth * sq);
      for (int c = 0; c < 3; ++c) {
        double a = grey ? 0.5 : sa[c], s = grey ? 2 : ss[c], w = s / (a + s), expect = 0;
        for (int n = 2; n <= depth; ++n) expect += pow(w, n);
        expect *= phi;
        print_message("volume flux %s D=%d channel %d: %.5f expected %.5f (5 se %.5f), %u photons\n",
                      grey ? "grey" : "chromatic", depth, c, sum[c], expect, 5 * se, counts[2]);
        assert_true(fabs(sum[c] - expect) < 5 * se);
      }
      if (grey && depth == 2) { /* each photon survives its first collision with p = w */
        double n = sc.pm.global_photons, w = 0.8, sd = sqrt(n * w * (1 - w));
        print_message("second collisions: %u stored, expected %.0f +- %.0f\n", counts[2], n * w,
                      sd);
        assert_true(fabs(counts[2] - n * w) < 5 * sd);
      }
      for (int m = 0; m < 3; ++m) free(maps[m]);
      wl_scene_free(&sc);
    }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_pm_flux_closed_box),
      cmocka_unit_test(test_pm_photon_rays),
      cmocka_unit_test(test_pm_caustic_flux_flat_water),
      cmocka_unit_test(test_pm_caustic_render_flat_water),
      cmocka_unit_test(test_pm_caustic_aimed_inside_sphere),
      cmocka_unit_test(test_pm_density_point_light),
      cmocka_unit_test(test_pm_precompute_matches_per_photon),
      cmocka_unit_test(test_pm_tiles_under_sun),
      cmocka_unit_test(test_pm_extremes_and_determinism),
      cmocka_unit_test(test_pm_sppm_match_pt),
      cmocka_unit_test(test_pm_depth_matches_pt),
      cmocka_unit_test(test_pm_depth_through_glass),
      cmocka_unit_test(test_pm_volume_photons_flux),
  };
  return cmocka_run_group_tests(tests, wl_test_cl_setup, wl_test_cl_teardown);
}
