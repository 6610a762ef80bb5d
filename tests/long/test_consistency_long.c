/* test_consistency_long.c (make check-long): the region comparison of tests/test_consistency.c
 * with more seeds and pixels, and the volume estimates of pm in a render against the single
 * scattering of a refracted sun beam in a homogeneous medium (tests/scenes/cons_fog.json).
 *
 * Single scattering (beam with the box and the biweight kernel, march): the sun (E = 1,
 * elevation 60 deg) refracts through flat water (1.33) into a medium (sigma_s, sigma_a, HG g)
 * filling a black tank; pm with max_depth 2 ends every photon at its first collision, so the
 * volume map holds exactly the single scattering of the refracted beam (L S V, the caustic
 * map's class), and next-event estimation from the camera segments is blocked by the water
 * (dielectrics stop shadow rays): the image is the volume estimate alone. Its expectation,
 * in double here:
 *   L(d) = sigma_s p(dot(w_b, -d)) E_perp e^{-kappa z0} int_0^T e^{-(sigma_t - kappa d_y) t} dt * G,
 * w_b the refracted direction, E_perp = E cos(th_i) T(th_i) / cos(th_t) the beam's irradiance
 * across itself under the surface, kappa = sigma_t / cos(th_t), z0 the camera's depth, T the
 * ray's distance to the tank's wall, G the kernel's average of e^{-kappa dz} over its support
 * (the field's variation across the beam, exact, ~1.002 here):
 *  - beam, box (1/pi r^2 on the disk across d): 2 I1(x)/x, x = kappa r sqrt(1 - d_y^2);
 *  - beam, biweight (3/pi)(1 - s^2/r^2)^2/r^2: int_0^1 6 (1 - u^2)^2 I0(x u) u du;
 *  - march with the search cap R binding (fewer than k photons in every ball, checked from the
 *    map's density): sum / (4/3 pi R^3) over the ball: 3 (y cosh y - sinh y)/y^3, y = kappa R;
 *    its stratified points (one jitter a ray) integrate [0, T] exactly in expectation.
 * No beam or ball comes within its radius of the water or the tank's floor (the rays fan out
 * in the horizontal plane 2 m deep), and the walls they end on face them (the beam's segment is
 * clipped there: nothing lost) at >= 21 m, where e^{-sigma_t t} <= 0.12 (red) and a ball's
 * lost half weighs < 1e-3. So the bound is t sd only: sd between SS_SEEDS seeds, Student's t
 * (SS_SEEDS - 1 dof) at ALPHA / 9 (3 estimators x 3 channels). */
#define CONS_LONG 1
#define CONS_SEEDS 12
#define CONS_SETS_PT "film.spp=128"
#define CONS_SETS_PM "film.spp=16"
#define CONS_SETS_SPPM "film.spp=16"
#define CONS_W 40
#include "test_consistency.c"

#define SS_SEEDS 8

static double ss_i0(double x) {
  double t = 1, s = 1;
  for (int k = 1; k < 60; ++k) t *= (x / 2) * (x / 2) / ((double)k * k), s += t;
  return s;
}

static double ss_i1(double x) {
  double t = x / 2, s = t;
  for (int k = 1; k < 60; ++k) t *= (x / 2) * (x / 2) / ((double)k * (k + 1)), s += t;
  return s;
}

/* the kernel factor G of estimator e (0 box, 1 biweight, 2 the march's ball) */
static double ss_kernel(int e, double x) {
  if (x < 1e-9) return 1;
  if (e == 0) return 2 * ss_i1(x) / x;
  if (e == 2) return 3 * (x * cosh(x) - sinh(x)) / (x * x * x);
  double s = 0;
  const int N = 400;
  for (int i = 0; i < N; ++i) { /* midpoint rule on a smooth integrand */
    double u = (i + 0.5) / N, w = 1 - u * u;
    s += 6 * w * w * ss_i0(x * u) * u / N;
  }
  return s;
}

static double ss_hg(double g, double c) {
  return (1 - g * g) / (4 * PI * pow(1 + g * g - 2 * g * c, 1.5));
}

typedef struct {
  double ss[3], st[3], g, wb[3], eperp, cost, cam[3], lo[3], hi[3];
} ss_setup;

static double ss_exit(const ss_setup *u, const double d[3]) {
  double t = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 0) t = fmin(t, (u->hi[a] - u->cam[a]) / d[a]);
    if (d[a] < 0) t = fmin(t, (u->lo[a] - u->cam[a]) / d[a]);
  }
  return t;
}

static double ss_radiance(const ss_setup *u, int e, double r, const double d[3], int c) {
  double T = ss_exit(u, d), cth = -(u->wb[0] * d[0] + u->wb[1] * d[1] + u->wb[2] * d[2]);
  double kappa = u->st[c] / u->cost;
  double x = e == 2 ? kappa * r : kappa * r * sqrt(fmax(0, 1 - d[1] * d[1]));
  double pre = u->ss[c] * ss_hg(u->g, cth) * u->eperp * ss_kernel(e, x);
  double a = u->st[c] - kappa * d[1], z0 = -u->cam[1]; /* depth z(t) = z0 - t d_y */
  return pre * exp(-kappa * z0) * (fabs(a * T) < 1e-12 ? T : -expm1(-a * T) / a);
}

static void test_consistency_long_volume_single_scattering(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const char *file = "tests/scenes/cons_fog.json";
  const char *est[3][2] = {{"integrator.volume_estimate=beam", "integrator.volume_kernel=box"},
                           {"integrator.volume_estimate=beam", "integrator.volume_kernel=biweight"},
                           {"integrator.volume_estimate=march", "integrator.volume_kernel=box"}};
  const char *names[3] = {"beam box", "beam biweight", "march"};
  static double m[3][SS_SEEDS][3];
  double expect[3][3];
  for (int e = 0; e < 3; ++e)
    for (int s = 0; s < SS_SEEDS; ++s) {
      char seedset[48];
      snprintf(seedset, sizeof seedset, "integrator.seed=%d", 201 + 13 * s);
      const char *sets[3] = {est[e][0], est[e][1], seedset};
      wl_scene sc;
      wl_render_stats st;
      float *rgb = render_file(cl, file, sets, 3, &sc, &st);
      int w = sc.width, h = sc.height, n = w * h;
      assert_true(sc.spp == 1 && sc.max_depth == 2 && sc.num_media == 2);
      assert_true(fabs(st.volume_radius - sc.pm.volume_radius) < 1e-6);
      if (s == 0) { /* the closed form, averaged over each pixel's footprint (4 x 4) */
        ss_setup u;
        for (int c = 0; c < 3; ++c)
          u.ss[c] = sc.media[1].sigma_s.s[c], u.st[c] = u.ss[c] + sc.media[1].sigma_a.s[c];
        u.g = sc.media[1].g;
        double si = sin(30 * PI / 180), ci = cos(30 * PI / 180), nn = 1.33, stt = si / nn,
               ctt = sqrt(1 - stt * stt);
        double rs = (ci - nn * ctt) / (ci + nn * ctt), rp = (nn * ci - ctt) / (nn * ci + ctt);
        u.eperp = ci * (1 - 0.5 * (rs * rs + rp * rp)) / ctt, u.cost = ctt;
        u.wb[0] = -stt, u.wb[1] = -ctt, u.wb[2] = 0; /* sun at azimuth 0: light goes to -x */
        for (int i = 0; i < 3; ++i) u.cam[i] = sc.camera.position[i];
        u.lo[0] = -12, u.lo[1] = -4, u.lo[2] = -3, u.hi[0] = 12, u.hi[1] = 0, u.hi[2] = 21;
        cam_d cam = cam_of(&sc);
        for (int c = 0; c < 3; ++c) {
          double sum = 0;
          for (int py = 0; py < h; ++py)
            for (int px = 0; px < w; ++px)
              for (int j = 0; j < 4; ++j)
                for (int i = 0; i < 4; ++i) {
                  double d[3];
                  cam_ray(&cam, w, h, px + (i + 0.5) / 4, py + (j + 0.5) / 4, d);
                  sum += ss_radiance(&u, e, sc.pm.volume_radius, d, c);
                }
          expect[e][c] = sum / (16.0 * n);
        }
        if (e == 2) { /* the march's cap binds: photons per ball far below k */
          double V = 4.0 / 3.0 * PI * pow(sc.pm.volume_radius, 3);
          double per_m3 = (double)st.volume_photons / (24.0 * 24.0 * 4.0);
          print_message("march: about %.0f volume photons per m^3 (mean), %.1f a ball, k %d\n",
                        per_m3, per_m3 * V, sc.pm.k);
          assert_true(4 * per_m3 * V < sc.pm.k); /* 4: the densest layer, under the surface */
        }
      }
      for (int c = 0; c < 3; ++c) {
        m[e][s][c] = 0;
        for (int p = 0; p < n; ++p) m[e][s][c] += rgb[3 * p + c] / (double)n;
      }
      free(rgb);
      wl_scene_free(&sc);
    }
  double t = st_t_quantile(ALPHA / 9, SS_SEEDS - 1);
  int bad = 0;
  for (int e = 0; e < 3; ++e)
    for (int c = 0; c < 3; ++c) {
      double x[SS_SEEDS], mean, var;
      for (int s = 0; s < SS_SEEDS; ++s) x[s] = m[e][s][c];
      st_mean_var(x, SS_SEEDS, &mean, &var);
      double sd = sqrt(var / SS_SEEDS), z = (mean - expect[e][c]) / sd;
      print_message("single scattering, %-13s channel %d: %.6f, closed form %.6f (%+.2f %%), "
                    "sd %.6f, %+.2f sd (bound %.2f)\n", names[e], c, mean, expect[e][c],
                    100 * (mean / expect[e][c] - 1), sd, z, t);
      bad += !(fabs(z) <= t);
    }
  assert_int_equal(bad, 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_consistency_regions_pm_sppm_vs_pt),
      cmocka_unit_test(test_consistency_long_volume_single_scattering),
  };
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  return cmocka_run_group_tests(tests, wl_test_cl_setup, wl_test_cl_teardown);
}
