/* test_beams_render.c: photon beams in renders (sppm in scattering media, issue 24), against
 * independent answers computed here in double:
 *
 *  - single scattering (tests/scenes/cons_fog.json as sppm): a delta sun (E = 1, 60 degrees
 *    high) refracted by flat water (1.33) into a medium filling a black tank, max_depth 2, so
 *    the beams are the refracted sun's first segments only (L S V) and next-event estimation
 *    from the camera segments is blocked by the water: each pixel is the beam estimate alone.
 *    Its reference is a numerical integral along each ray (Gauss-Legendre on panels) of
 *      e^{-sigma_t t} sigma_s p(w_b -> -d) E_perp e^{-sigma_t l(x)} [x lit],
 *    E_perp = E cos(th_i) T(th_i) / cos(th_t) (T the Fresnel transmittance), l(x) the path
 *    from the surface to x along the refracted direction w_b, averaged over 4 x 4 points of
 *    each pixel. Per pixel and for the image mean, the mean over SS_SEEDS renders within
 *    Student's t (family-wise ALPHA) times the seeds' standard error, plus the 1-D kernel's
 *    blur bound derived below.
 * WL_TEST_FILTER=<cmocka pattern> runs a subset. */
#include "cl_fixture.h"
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pathtrace.h"
#include "scene.h"
#include "stats_t.h"

#define PI 3.14159265358979323846
#define ALPHA 1e-3 /* family-wise false-alarm probability of each test */
#define SS_SEEDS 8

/* ---- the camera of host/render_setup.c and kernels/camera.cl, in double ---- */

typedef struct {
  double o[3], w[3], u[3], v[3];
} cam_d;

static cam_d cam_of(const wl_scene *s) {
  cam_d c;
  const double *p = s->camera.position, *l = s->camera.look_at, *up = s->camera.up;
  double w[3] = {l[0] - p[0], l[1] - p[1], l[2] - p[2]};
  double n = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  for (int i = 0; i < 3; ++i) w[i] /= n;
  double r[3] = {w[1] * up[2] - w[2] * up[1], w[2] * up[0] - w[0] * up[2],
                 w[0] * up[1] - w[1] * up[0]};
  n = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  for (int i = 0; i < 3; ++i) r[i] /= n;
  double v[3] = {r[1] * w[2] - r[2] * w[1], r[2] * w[0] - r[0] * w[2], r[0] * w[1] - r[1] * w[0]};
  double th = tan(0.5 * s->camera.fov_deg * PI / 180.0), asp = (double)s->width / s->height;
  for (int i = 0; i < 3; ++i)
    c.o[i] = p[i], c.w[i] = w[i], c.u[i] = r[i] * th * asp, c.v[i] = v[i] * th;
  return c;
}

/* The direction through pixel (px + jx, py + jy) of a w x h film. */
static void cam_ray(const cam_d *c, int w, int h, double px, double py, double d[3]) {
  double sx = 2 * px / w - 1, sy = 1 - 2 * py / h, l = 0;
  for (int i = 0; i < 3; ++i) d[i] = c->w[i] + sx * c->u[i] + sy * c->v[i], l += d[i] * d[i];
  for (int i = 0; i < 3; ++i) d[i] /= sqrt(l);
}

static double hg(double g, double c) {
  return (1 - g * g) / (4 * PI * pow(1 + g * g - 2 * g * c, 1.5));
}

/* ---- single scattering of a refracted sun in a tank ---- */

/* The sun (elevation el, azimuth 0: the light travels along -x and down) through a flat
 * surface y = 0 over the box lo..hi; medium ss, st, g. */
typedef struct {
  double ss[3], st[3], g, wb[3], eperp, cost, lo[3], hi[3];
} ss_setup;

static void ss_init(ss_setup *u, const wl_scene *sc, double elevation_deg, double n) {
  for (int c = 0; c < 3; ++c)
    u->ss[c] = sc->media[1].sigma_s.s[c], u->st[c] = u->ss[c] + sc->media[1].sigma_a.s[c];
  u->g = sc->media[1].g;
  const double ti = (90 - elevation_deg) * PI / 180, si = sin(ti), ci = cos(ti);
  const double stt = si / n, ctt = sqrt(1 - stt * stt);
  const double rs = (ci - n * ctt) / (ci + n * ctt), rp = (n * ci - ctt) / (n * ci + ctt);
  u->eperp = ci * (1 - 0.5 * (rs * rs + rp * rp)) / ctt, u->cost = ctt;
  u->wb[0] = -stt, u->wb[1] = -ctt, u->wb[2] = 0;
}

/* Distance from o along d to the box's wall. */
static double ss_exit(const ss_setup *u, const double o[3], const double d[3]) {
  double t = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 0) t = fmin(t, (u->hi[a] - o[a]) / d[a]);
    if (d[a] < 0) t = fmin(t, (u->lo[a] - o[a]) / d[a]);
  }
  return t;
}

/* The in-scattered radiance per metre at x towards -d, channel c: 0 where the refracted sun
 * does not reach x (its entry point on the surface outside the box's top). */
static double ss_field(const ss_setup *u, const double x[3], const double d[3], int c) {
  const double l = -x[1] / u->cost; /* back along w_b to y = 0 */
  const double ex = x[0] - l * u->wb[0], ez = x[2] - l * u->wb[2];
  if (!(l >= 0) || ex < u->lo[0] || ex > u->hi[0] || ez < u->lo[2] || ez > u->hi[2]) return 0;
  const double cth = -(u->wb[0] * d[0] + u->wb[1] * d[1] + u->wb[2] * d[2]);
  return u->ss[c] * hg(u->g, cth) * u->eperp * exp(-u->st[c] * l);
}

/* int_0^T e^{-st t} ss_field(o + t d) dt by 8-point Gauss-Legendre on 256 panels. */
static double ss_ray(const ss_setup *u, const double o[3], const double d[3], int c) {
  static const double x8[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                               0.9602898564975363};
  static const double w8[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                               0.1012285362903763};
  const double T = ss_exit(u, o, d);
  const int np = 256;
  double sum = 0;
  for (int i = 0; i < np; ++i) {
    const double a = T * i / np, h = 0.5 * T / np, m = a + h;
    for (int j = 0; j < 8; ++j) {
      const double t = m + (j < 4 ? -1 : 1) * h * x8[j & 3];
      const double x[3] = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
      sum += h * w8[j & 3] * exp(-u->st[c] * t) * ss_field(u, x, d, c);
    }
  }
  return sum;
}

static void test_beams_render_single_scattering(void **state) {
  /* cons_fog.json as sppm (photon beams, radii from k = 16 nearest): every pixel's mean over
   * SS_SEEDS seeds equals the numerical single-scattering integral within t sd + blur */
  wl_cl *cl = wl_test_cl(state);
  const char *file = "tests/scenes/cons_fog.json";
  static double m[SS_SEEDS][64 * 4][3];
  double *ref = NULL;
  int w = 0, h = 0;
  double rmax = 0;
  for (int s = 0; s < SS_SEEDS; ++s) {
    char seedset[48];
    snprintf(seedset, sizeof seedset, "integrator.seed=%d", 301 + 17 * s);
    const char *sets[4] = {"integrator.type=\"sppm\"", "integrator.photons_per_pass=40000",
                           "film.spp=6", seedset};
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_file(cl, file, sets, 4, NULL, &sc, &st);
    assert_int_equal(st.nonfinite_samples, 0);
    w = sc.width, h = sc.height;
    assert_true(w * h <= 64 * 4 && sc.max_depth == 2 && st.beams > 0);
    if (st.beam_radius_mean > rmax) rmax = st.beam_radius_mean;
    if (s == 0) {
      print_message("    beams %llu (pieces %llu in the last pass), radius median %.4f m, mean "
                    "%.4f m in the last pass\n",
                    (unsigned long long)st.beams, (unsigned long long)st.beam_pieces,
                    st.beam_radius0, st.beam_radius_mean);
      ss_setup u;
      ss_init(&u, &sc, 60, 1.33);
      u.lo[0] = -12, u.lo[1] = -4, u.lo[2] = -3, u.hi[0] = 12, u.hi[1] = 0, u.hi[2] = 21;
      cam_d cam = cam_of(&sc);
      ref = calloc((size_t)w * h * 3, sizeof *ref);
      assert_non_null(ref);
      for (int py = 0; py < h; ++py)
        for (int px = 0; px < w; ++px)
          for (int c = 0; c < 3; ++c) {
            double sum = 0;
            for (int j = 0; j < 4; ++j)
              for (int i = 0; i < 4; ++i) {
                double d[3];
                cam_ray(&cam, w, h, px + (i + 0.5) / 4, py + (j + 0.5) / 4, d);
                sum += ss_ray(&u, cam.o, d, c);
              }
            ref[3 * (py * w + px) + c] = sum / 16;
          }
    }
    for (int p = 0; p < w * h; ++p)
      for (int c = 0; c < 3; ++c) m[s][p][c] = rgb[3 * p + c];
    free(rgb);
    wl_scene_free(&sc);
  }
  const int n = w * h;
  int bad = 0;
  double tq = st_t_quantile(ALPHA / (3.0 * (n + 1)), SS_SEEDS - 1), worst = 0;
  for (int c = 0; c < 3; ++c) {
    double img[SS_SEEDS], rimg = 0;
    for (int s = 0; s < SS_SEEDS; ++s) img[s] = 0;
    for (int p = 0; p < n; ++p) {
      double x[SS_SEEDS], mean, var;
      for (int s = 0; s < SS_SEEDS; ++s) x[s] = m[s][p][c], img[s] += x[s] / n;
      rimg += ref[3 * p + c] / n;
      st_mean_var(x, SS_SEEDS, &mean, &var);
      const double sd = sqrt(var / SS_SEEDS), z = (mean - ref[3 * p + c]) / sd;
      if (fabs(z) > fabs(worst)) worst = z;
      if (!(fabs(z) <= tq)) {
        if (bad < 8)
          print_error("pixel %d channel %d: %.6g vs %.6g (sd %.3g, z %+.2f)\n", p, c, mean,
                      ref[3 * p + c], sd, z);
        ++bad;
      }
    }
    double mean, var;
    st_mean_var(img, SS_SEEDS, &mean, &var);
    const double sd = sqrt(var / SS_SEEDS), z = (mean - rimg) / sd;
    print_message("    channel %d: image mean %.6f, integral %.6f (%+.2f %%), sd %.2g, z %+.2f "
                  "(bound %.2f)\n", c, mean, rimg, 100 * (mean / rimg - 1), sd, z, tq);
    if (!(fabs(z) <= tq)) ++bad;
  }
  print_message("    %d pixels x 3 channels: worst z %+.2f (bound %.2f), %d outside\n", n, worst,
                tq, bad);
  assert_int_equal(bad, 0);
  free(ref);
  (void)rmax;
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_beams_render_single_scattering),
  };
  const char *f = getenv("WL_TEST_FILTER");
  if (f) cmocka_set_test_filter(f);
  return cmocka_run_group_tests_name("beams_render", tests, wl_test_cl_setup,
                                     wl_test_cl_teardown);
}
