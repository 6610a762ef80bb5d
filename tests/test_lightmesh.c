/* test_lightmesh.c: the light mesh (host/lightmesh.c, kernels/lightmesh.cl), the caustic
 * estimator of integrator.caustics "light_mesh", against independent computations.
 *
 *  - flat water: every floor texel under the sheet (beyond its edges' shift) holds the closed
 *    form E = e0 cos(theta) T(theta) exp(-sigma_a d / cos(theta_t)) (Fresnel transmittance
 *    and Snell in double here), without and with an absorbing medium; the flux on the floor
 *    plus the flux beyond its edge is the flux through the sheet;
 *  - a sine-wave surface (tests/scenes/pmc_sine.json, foci near the floor) against a
 *    brute-force light tracer written here (the sun's rays, one refraction with the Fresnel
 *    transmittance as a weight at the exact hit with the interpolated normal, tallied per
 *    floor region; pm_lighttracer.h's water intersection and Fresnel): every region's
 *    irradiance within 4 of the tracer's standard errors plus the discretization's bound
 *    2 h / w (h the water's cell, w the region), at 257 and 1025 columns;
 *  - at a focus (a sine whose foci lie above the floor) the irradiance stays finite: every
 *    texel is finite, the texels hold exactly the splatted flux (delta sun), the sun's disk
 *    blurs the peak down and keeps the flux; the focus splats (flux of a projected triangle
 *    of no area into one texel: the only special case, no value is clamped) are counted
 *    and printed;
 *  - the render: pm with the light mesh on pmc_sine.json against the light tracer of
 *    pm_lighttracer.h (all bounces), with the caustic map still on for what the light mesh
 *    does not cover (its L T D photons left out, so the light is not counted twice);
 *  - scenes without it compile none of it (no -DWL_FEAT_LIGHT_MESH), and bad input is refused
 *    with one line naming the field. */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "features.h"
#include "lightmesh.h"
#include "pm_lighttracer.h"
#include "pmc_sine.h"

#define FLAT_JSON(medium_keys, media)                                                        \
  "{\"camera\": {\"position\": [0, 0.9, 0], \"look_at\": [0, 0, 0.001], \"up\": [0, 0, 1],"  \
  "             \"fov_deg\": 60},"                                                           \
  " \"film\": {\"width\": 16, \"height\": 16, \"spp\": 1},"                                  \
  " \"integrator\": {\"type\": \"pm\", \"caustics\": \"light_mesh\","                         \
  "                  \"light_mesh_resolution\": 256},"                                       \
  media                                                                                      \
  " \"materials\": [{\"name\": \"floor\", \"type\": \"lambert\", \"albedo\": [0.5, 0.5, 0.5]}," \
  "               {\"name\": \"water\", \"type\": \"dielectric\", \"ior_inside\": 1.33,"      \
  "                \"ior_outside\": 1.0}],"                                                  \
  " \"shapes\": [{\"type\": \"quad\", \"material\": \"floor\","                              \
  "              \"corners\": [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]},"           \
  "             {\"type\": \"grid\", \"material\": \"water\", \"resolution\": [65, 65],"     \
  "              \"min\": [-4, -4], \"max\": [4, 4], \"y\": 1" medium_keys "}],"             \
  " \"lights\": [{\"type\": \"sun\", \"elevation_deg\": 60, \"irradiance\": 1,"              \
  "              \"angular_radius_deg\": 0}]}"

#define REL_FLOAT 1e-4 /* float sums of exact coverages: relative error far below */

static void load_json(const char *json, wl_scene *s) {
  char err[1024];
  int rc = wl_scene_load_string(json, "lm.json", ".", NULL, 0, s, err, sizeof err);
  if (rc) print_error("scene: %s\n", err);
  assert_int_equal(rc, 0);
}

/* World position of texel (i, j)'s centre on receiver r. */
static void texel_centre(const wl_lm_receiver *r, uint32_t i, uint32_t j, double x[3]) {
  for (int a = 0; a < 3; ++a)
    x[a] = r->origin[a] + r->eu[a] * (i + 0.5) * r->h + r->ev[a] * (j + 0.5) * r->h;
}

/* Flat water: the closed form in every interior texel, and the flux balance. */
static void flat_case(wl_cl *cl, const char *json, const double sigma[3], const char *name) {
  wl_scene s;
  load_json(json, &s);
  wl_lm_result lm;
  wl_render_stats st;
  assert_int_equal(wl_light_mesh_compute(cl, &s, &lm, &st), CL_SUCCESS);
  assert_int_equal(lm.nrecv, 1); /* the floor */
  const double ci = cos(30 * LT_PI / 180), T = 1 - lt_fresnel(ci, 1, 1.33, &(double){0});
  double ct;
  lt_fresnel(ci, 1, 1.33, &ct);
  const wl_lm_receiver *r = &lm.recv[0];
  double worst = 0;
  size_t n = 0;
  for (uint32_t j = 0; j < r->nv; ++j)
    for (uint32_t i = 0; i < r->nu; ++i) {
      double x[3];
      texel_centre(r, i, j, x);
      if (fabs(x[0]) > 3 || fabs(x[2]) > 3) continue;
      const float *e = lm.texels + 4 * (r->first + j * r->nu + i);
      for (int c = 0; c < 3; ++c) {
        const double want = ci * T * exp(-sigma[c] * 1.0 / ct);
        worst = fmax(worst, fabs(e[c] / want - 1));
      }
      ++n;
    }
  const double sheet = ci * T * 64; /* the flux through the sheet (channel mean, no medium) */
  print_message("%s: %zu interior texels, worst relative error %.2e; flux on the floor %.6f + "
                "beyond it %.6f (through the sheet %.6f without the medium); %llu triangles, "
                "%llu focus splats\n", name, n, worst, st.lm_flux_w, st.lm_flux_off_w, sheet,
                (unsigned long long)st.lm_triangles, (unsigned long long)st.lm_focus_splats);
  assert_true(n > 1000);
  assert_true(worst < REL_FLOAT);
  assert_int_equal(st.lm_focus_splats, 0);
  if (sigma[0] == 0) assert_true(fabs((st.lm_flux_w + st.lm_flux_off_w) / sheet - 1) < REL_FLOAT);
  wl_lm_result_free(&lm);
  wl_scene_free(&s);
}

static void test_lightmesh_flat_closed_form(void **state) {
  /* flat water 1 m over the floor, delta sun 30 degrees from the zenith: every interior
   * texel = cos T (exp(-sigma d / cos theta_t) with the medium), to 1e-4 */
  wl_cl *cl = wl_test_cl(state);
  static const double none[3] = {0, 0, 0}, absorb[3] = {0.1, 0.2, 0.4};
  flat_case(cl, FLAT_JSON("", ""), none, "flat");
  flat_case(cl,
            FLAT_JSON(", \"medium_inside\": \"w\"",
                      " \"media\": {\"w\": {\"sigma_a\": [0.1, 0.2, 0.4]}},"),
            absorb, "flat, absorbing");
}

/* ---- the sine-wave surface against a light tracer ---- */

#define REG 6          /* regions a side over the view [-X, X]^2 */
#define LT_RAYS 3000000L

/* The L T D irradiance of the floor regions by tracing: rays of the sun (delta, or uniform
 * in its cone) from the plane above the waves over the rectangle whose rays can reach the
 * view, refracted once (flux times T) at their exact hit, tallied where they land. */
static void trace_direct(const lt_scene *sc, long n, uint64_t seed, double X, double *E,
                         double *se) {
  const double el = sc->elev_deg * LT_PI / 180, ytop = sc->y0 + 2 * sc->amp + 0.01;
  const double s[3] = {cos(el), sin(el), 0}, t1[3] = {-sin(el), cos(el), 0};
  const double cr = cos(sc->sun_r_deg * LT_PI / 180), shift = ytop / tan(el);
  /* a ray from (x, ytop, z) lands near x - shift + (refraction's bend < 0.5 m): margin */
  const double xlo = -X - 0.2, xhi = X + shift + 0.6, zlo = -X - 0.2, zhi = X + 0.2;
  const double area = (xhi - xlo) * (zhi - zlo), reg = 2 * X / REG;
  double s1[REG * REG] = {0}, s2[REG * REG] = {0};
  uint64_t rng = seed * 0x9E3779B97F4A7C15ull + 3;
  for (long i = 0; i < n; ++i) {
    double d[3] = {-s[0], -s[1], -s[2]};
    if (sc->sun_r_deg > 0) {
      double ct = 1 - lt_rand(&rng) * (1 - cr), st = sqrt(fmax(0, 1 - ct * ct));
      double ph = 2 * LT_PI * lt_rand(&rng);
      for (int j = 0; j < 3; ++j) d[j] = -(ct * s[j] + st * (cos(ph) * t1[j] + sin(ph) * (j == 2)));
    }
    double o[3] = {xlo + (xhi - xlo) * lt_rand(&rng), ytop, zlo + (zhi - zlo) * lt_rand(&rng)};
    const double cz = -d[1]; /* the ray's cosine with the zenith: its flux e0 cz area / n */
    double ng[3], ns[3];
    const double tw = lt_hit_water(sc, o, d, 1e-9, ng, ns);
    if (!isfinite(tw)) continue;
    for (int j = 0; j < 3; ++j) o[j] += tw * d[j];
    const double c = -(d[0] * ns[0] + d[1] * ns[1] + d[2] * ns[2]);
    double ct;
    const double T = 1 - lt_fresnel(c, 1, sc->ior, &ct), e = 1 / sc->ior;
    if (!(c > 0) || !(T > 0)) continue;
    for (int j = 0; j < 3; ++j) d[j] = e * d[j] + (e * c - ct) * ns[j];
    if (!(d[1] < 0) || (d[0] * ng[0] + d[1] * ng[1]) * (d[0] * ns[0] + d[1] * ns[1]) <= 0)
      continue;
    const double x = o[0] - o[1] / d[1] * d[0], z = o[2] - o[1] / d[1] * d[2];
    const int ix = (int)floor((x + X) / reg), iz = (int)floor((z + X) / reg);
    if (ix < 0 || iz < 0 || ix >= REG || iz >= REG) continue;
    const double phi = cz * T;
    s1[iz * REG + ix] += phi;
    s2[iz * REG + ix] += phi * phi;
  }
  /* each ray carries e0 cz area / n, times T below the water */
  const double w = sc->e0 * area / (double)n / (reg * reg);
  for (int k = 0; k < REG * REG; ++k) {
    const double m = s1[k] / n;
    E[k] = s1[k] * w;
    se[k] = sqrt(fmax(0, s2[k] / n - m * m) / n) * n * w;
  }
}

/* The light mesh's mean irradiance over the REG x REG regions of [-X, X]^2 on the floor
 * (texels weighted by their overlap with each region). */
static void lm_regions(const wl_lm_result *lm, double X, double *E) {
  const wl_lm_receiver *r = &lm->recv[0];
  const double reg = 2 * X / REG;
  double wsum[REG * REG] = {0};
  for (int k = 0; k < REG * REG; ++k) E[k] = 0;
  for (uint32_t j = 0; j < r->nv; ++j)
    for (uint32_t i = 0; i < r->nu; ++i) {
      double c[3];
      texel_centre(r, i, j, c);
      const double e = lm->texels[4 * (r->first + j * r->nu + i)], hh = 0.5 * r->h;
      for (int iz = 0; iz < REG; ++iz)
        for (int ix = 0; ix < REG; ++ix) {
          const double x0 = -X + ix * reg, z0 = -X + iz * reg;
          const double ox = fmin(c[0] + hh, x0 + reg) - fmax(c[0] - hh, x0);
          const double oz = fmin(c[2] + hh, z0 + reg) - fmax(c[2] - hh, z0);
          if (ox <= 0 || oz <= 0) continue;
          E[iz * REG + ix] += e * ox * oz;
          wsum[iz * REG + ix] += ox * oz;
        }
    }
  for (int k = 0; k < REG * REG; ++k) E[k] /= wsum[k];
}

static void sine_case(wl_cl *cl, double sun_r_deg, int nx, uint64_t seed) {
  char radius[64], res[64];
  snprintf(radius, sizeof radius, "lights[0].angular_radius_deg=%g", sun_r_deg);
  snprintf(res, sizeof res, "shapes[1].resolution=[%d,33]", nx);
  const char *sets[] = {"integrator.caustics=light_mesh", res, radius};
  wl_scene s;
  char err[1024];
  int rc = wl_scene_load(PMC_SINE_JSON, sets, 3, &s, err, sizeof err);
  if (rc) print_error("%s\n", err);
  assert_int_equal(rc, 0);
  wl_lm_result lm;
  wl_render_stats st;
  assert_int_equal(wl_light_mesh_compute(cl, &s, &lm, &st), CL_SUCCESS);
  lt_scene sc = pmc_sine_scene();
  sc.sun_r_deg = sun_r_deg;
  sc.nx = nx;
  const double X = sc.cam_h * tan(0.5 * sc.fov_deg * LT_PI / 180);
  double E_lm[REG * REG], E_lt[REG * REG], se[REG * REG];
  lm_regions(&lm, X, E_lm);
  const char *nr = getenv("LM_RAYS");
  trace_direct(&sc, nr ? atol(nr) : LT_RAYS, seed, X, E_lt, se);
  if (getenv("LM_DEBUG"))
    for (int k = 0; k < REG * REG; ++k)
      print_message("  region %2d: %.5f / %.5f = %.4f (%+.1f sigma)\n", k, E_lm[k], E_lt[k],
                    E_lm[k] / E_lt[k], (E_lm[k] - E_lt[k]) / se[k]);
  /* the light mesh's discretization: a water cell's beam is the triangle of its vertices'
   * rays, exact at the vertices, so only the cells whose beams straddle a region's edge can
   * put light on the wrong side of it, at most about a cell's flux at each of the two edges
   * across the waves (x): E0 h of a region's E w, i.e. 2 h / w of it (h the cell, w the
   * region; near a focus a cell's flux is not more than E0 h, its beam only narrower) */
  const double h = 2 * sc.h / (nx - 1), disc = 2 * h / (2 * X / REG);
  double worst = 0, worst_sig = 0;
  int bad = 0;
  for (int k = 0; k < REG * REG; ++k) {
    const double d = fabs(E_lm[k] / E_lt[k] - 1), tol = 4 * se[k] / E_lt[k] + disc;
    worst = fmax(worst, d);
    worst_sig = fmax(worst_sig, fabs(E_lm[k] - E_lt[k]) / se[k]);
    if (d > tol) {
      ++bad;
      print_error("region %d: light mesh %.5f, tracer %.5f +- %.5f\n", k, E_lm[k], E_lt[k],
                  se[k]);
    }
  }
  print_message("sine, %d columns, sun radius %g deg: %d regions of %.2f m, worst |lm/lt - 1| %.4f (%.1f "
                "sigma; tracer sigma ~%.4f; discretization bound %.3f); blur %.2g m; %llu focus "
                "splats of %llu\n", nx, sun_r_deg, REG * REG, 2 * X / REG, worst, worst_sig,
                se[0] / E_lt[0], disc, st.lm_blur_m, (unsigned long long)st.lm_focus_splats,
                (unsigned long long)st.lm_triangles);
  assert_int_equal(bad, 0);
  wl_lm_result_free(&lm);
  wl_scene_free(&s);
}

static void test_lightmesh_sine_matches_lighttracer(void **state) {
  /* pmc_sine's sine waves (foci near the floor), delta sun and the 0.27 degree disk: every
   * region of the view within 4 tracer sigmas + 2 h / w */
  wl_cl *cl = wl_test_cl(state);
  sine_case(cl, 0, 257, 5);
  sine_case(cl, 0, 1025, 5);
  sine_case(cl, 0.27, 1025, 6);
}

/* ---- the render ---- */

static void test_lightmesh_render_matches_lighttracer(void **state) {
  /* pm with the light mesh on pmc_sine.json (defaults otherwise: 16 spp, 2e5 global photons
   * and the caustic map): the image mean against pm_lighttracer.h's (all bounces) within 4
   * sigmas of the global map's and the tracer's noise + the light mesh's discretization
   * bound (it has no noise); the
   * caustic map keeps (almost) nothing, its L T D photons being the light mesh's */
  wl_cl *cl = wl_test_cl(state);
  lt_scene sc = pmc_sine_scene();
  lt_result r;
  lt_trace(&sc, 2000000, 21, &r);
  const char *sets[] = {"integrator.caustics=light_mesh"};
  wl_scene s;
  wl_render_stats st;
  float *img = wl_test_render_file(cl, PMC_SINE_JSON, sets, 1, NULL, &s, &st);
  double m, se_img;
  wl_test_image_mean(img, (size_t)s.width * s.height, 0, &m, &se_img);
  const double X = sc.cam_h * tan(0.5 * sc.fov_deg * LT_PI / 180), view = 4 * X * X;
  const double f = r.mean * LT_PI / sc.rho * view / (sc.e0 * cos(30 * LT_PI / 180) * 4 * sc.h * sc.h);
  const double sig = sqrt(0.04 / (2e5 * f) + (r.se / r.mean) * (r.se / r.mean));
  /* the light mesh's discretization at the view's two edges across the waves (see
   * sine_case): 2 h / (2 X) */
  const double disc = 2 * (2 * sc.h / (sc.nx - 1)) / (2 * X);
  print_message("pmc_sine pm + light mesh: %.6f / tracer %.6f +- %.6f = %.4f (tolerance %.4f); "
                "caustic map kept %llu of %llu traced photons; light mesh %.3f s, %llu "
                "triangles\n", m, r.mean, r.se, m / r.mean, 4 * sig + disc,
                (unsigned long long)st.photons_stored[1], (unsigned long long)st.photons_traced[1],
                st.lm_s, (unsigned long long)st.lm_triangles);
  assert_true(st.lm_triangles > 0);
  assert_true(st.photons_stored[1] < st.photons_traced[1] / 100 + 1);
  assert_true(fabs(m / r.mean - 1) < 4 * sig + disc);
  free(img);
  free(r.img);
  wl_scene_free(&s);
}

/* ---- feature flags and bad input ---- */

static void test_lightmesh_flags_and_bad_input(void **state) {
  /* the light mesh's flag is spelt only when it is on; pt with it, or a point light, is
   * refused naming integrator.caustics */
  (void)state;
  wl_scene s;
  wl_features f;
  char opts[1024], err[1024];
  const char *on[] = {"integrator.caustics=light_mesh"};
  assert_int_equal(wl_scene_load(PMC_SINE_JSON, NULL, 0, &s, err, sizeof err), 0);
  wl_features_from_scene(&s, &f);
  assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
  assert_null(strstr(opts, "LIGHT_MESH"));
  wl_scene_free(&s);
  assert_int_equal(wl_scene_load(PMC_SINE_JSON, on, 1, &s, err, sizeof err), 0);
  wl_features_from_scene(&s, &f);
  assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
  assert_non_null(strstr(opts, "-DWL_FEAT_LIGHT_MESH=1"));
  wl_scene_free(&s);
  /* without a caustic map the global map's caustics are not read at the first diffuse
   * vertex: they would count the light mesh's light twice */
  const char *nomap[] = {"integrator.caustics=light_mesh", "integrator.caustic_photons=0"};
  assert_int_equal(wl_scene_load(PMC_SINE_JSON, nomap, 2, &s, err, sizeof err), 0);
  wl_features_from_scene(&s, &f);
  assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
  assert_non_null(strstr(opts, "-DWL_PM_GLOBAL_CAUSTICS=0"));
  wl_scene_free(&s);
  const char *pt[] = {"integrator.caustics=light_mesh", "integrator.type=pt"};
  assert_int_not_equal(wl_scene_load(PMC_SINE_JSON, pt, 2, &s, err, sizeof err), 0);
  print_message("pt: %s\n", err);
  assert_non_null(strstr(err, "integrator.caustics"));
  const char *pl[] = {"integrator.caustics=light_mesh",
                      "lights[0]={\"type\": \"point\", \"position\": [0, 3, 0], "
                      "\"intensity\": 1}"};
  assert_int_not_equal(wl_scene_load(PMC_SINE_JSON, pl, 2, &s, err, sizeof err), 0);
  print_message("point light: %s\n", err);
  assert_non_null(strstr(err, "integrator.caustics"));
  const char *res[] = {"integrator.caustics=light_mesh", "integrator.light_mesh_resolution=4"};
  assert_int_not_equal(wl_scene_load(PMC_SINE_JSON, res, 2, &s, err, sizeof err), 0);
  assert_non_null(strstr(err, "light_mesh_resolution"));
}

/* ---- at a focus ---- */

/* The floor's lightmap of pmc_sine with amplitude amp and the sun's radius r: its largest
 * texel, its flux (sum of E h^2) and the light mesh's stats. */
static void focus_case(wl_cl *cl, double amp, double r_deg, double *peak, double *flux,
                       wl_render_stats *st) {
  char a[64], rd[64];
  snprintf(a, sizeof a, "shapes[1].waves[0].amplitude=%g", amp);
  snprintf(rd, sizeof rd, "lights[0].angular_radius_deg=%g", r_deg);
  const char *sets[] = {"integrator.caustics=light_mesh", "shapes[1].resolution=[1025,9]", a,
                        rd, "integrator.light_mesh_resolution=1024"};
  wl_scene s;
  char err[1024];
  int rc = wl_scene_load(PMC_SINE_JSON, sets, 5, &s, err, sizeof err);
  if (rc) print_error("%s\n", err);
  assert_int_equal(rc, 0);
  wl_lm_result lm;
  assert_int_equal(wl_light_mesh_compute(cl, &s, &lm, st), CL_SUCCESS);
  const wl_lm_receiver *r = &lm.recv[0];
  *peak = 0, *flux = 0;
  for (uint32_t k = 0; k < r->nu * r->nv; ++k) {
    const float e = lm.texels[4 * (r->first + k)];
    assert_true(isfinite(e));
    *peak = fmax(*peak, e);
    *flux += (double)e * r->h * r->h;
  }
  wl_lm_result_free(&lm);
  wl_scene_free(&s);
}

static void test_lightmesh_focus_finite(void **state) {
  /* waves twice pmc_sine's (foci 0.4 m above the floor, folded beams below): with a delta
   * sun every texel is finite and the texels hold the splatted flux (to 1e-4: fixed point and
   * float sums); the 0.27 degree sun blurs the peak down and keeps the flux (to 1e-3: what
   * the disk spreads beyond the floor's edge); focus splats are counted, not clamped */
  wl_cl *cl = wl_test_cl(state);
  double p0, f0, p1, f1;
  wl_render_stats s0, s1;
  focus_case(cl, 0.06, 0, &p0, &f0, &s0);
  focus_case(cl, 0.06, 0.27, &p1, &f1, &s1);
  print_message("focus: delta sun peak %.4g W/m^2 (flux %.6f of %.6f splatted; %llu focus and "
                "%llu oversize splats of %llu), 0.27 deg sun peak %.4g (blur %.2g m, flux "
                "%.6f of %.6f)\n", p0, f0, s0.lm_flux_w,
                (unsigned long long)s0.lm_focus_splats, (unsigned long long)s0.lm_oversize_splats,
                (unsigned long long)s0.lm_triangles, p1, s1.lm_blur_m, f1, s1.lm_flux_w);
  assert_true(fabs(f0 / s0.lm_flux_w - 1) < 1e-4);
  assert_true(fabs(f1 / s1.lm_flux_w - 1) < 1e-3);
  assert_true(s1.lm_blur_m > 0);
  assert_true(p1 < p0);
  assert_true(p0 > 3); /* it does focus: > 3 x the flat irradiance */
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_lightmesh_flat_closed_form),
      cmocka_unit_test(test_lightmesh_sine_matches_lighttracer),
      cmocka_unit_test(test_lightmesh_focus_finite),
      cmocka_unit_test(test_lightmesh_render_matches_lighttracer),
      cmocka_unit_test(test_lightmesh_flags_and_bad_input),
  };
  return cmocka_run_group_tests_name("lightmesh", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
