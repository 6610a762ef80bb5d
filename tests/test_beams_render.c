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
 *    blur bound derived below;
 *  - (long, tests/long/test_beams_long.c) the bias falls with the passes: the same tank in a denser medium with a fixed first-pass
 *    radius (integrator.beam_radius), so pass i blurs with r_i = R s_i exactly; for the
 *    exponential field e^{kappa n_y u} across the blur direction n, pass i's expectation is
 *    the integral times G(r_i) = int K(x) cosh(kappa n_y r_i x) dx (K the biweight), so the
 *    image after N passes has the predicted bias mean_i G(r_i) - 1 per ray; the measured
 *    image means after 1, 4, 16 and 64 passes against it, and the log-log slope of the
 *    measured bias against the prediction's; the error estimate's bias part against it;
 *  - light straight into a medium (L V): a point light in a fog, max_depth 1, with
 *    integrator.beam_direct (the beams carry L V) and without (next-event estimation does),
 *    both against the numerical single-scattering integral of a point light;
 *  - (long) energy: the camera at the centre of a lossless scattering ball (water, 1.33) in a unit
 *    emitter: n^2 = 1.7689 in every pixel, every in-scattered term from the beams (the
 *    dielectric blocks next-event estimation), many bounces and scatterings;
 *  - extremes: sigma_s = 1e-6 (reads n^2), 1e4 (transmittance underflow), g = +-0.999, beams
 *    grazing a floor from a light 1 mm above it: every pixel finite and >= 0; the radius
 *    schedule after 1e4 passes positive and finite in float, equal to the Gamma-function
 *    form Gamma(i + alpha) / (Gamma(1 + alpha) Gamma(i + 1)).
 * WL_TEST_FILTER=<cmocka pattern> runs a subset. */
#include "cl_fixture.h"
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pathtrace.h"
#include "render.h"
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

#ifndef BEAMS_LONG /* the tests of make test; the long ones are in tests/long */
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

#endif

/* ---- the bias of the blur, and how it falls with the passes ---- */

#ifdef BEAMS_LONG
/* G(a) = int_-1^1 (15/16) (1 - x^2)^2 cosh(a x) dx, 16-point Gauss-Legendre (exact for the
 * polynomial part, cosh's series converges fast for |a| < 3). */
static double bw_cosh(double a) {
  static const double x8[8] = {0.0950125098376374, 0.2816035507792589, 0.4580167776572274,
                               0.6178762444026438, 0.7554044083550030, 0.8656312023878318,
                               0.9445750230732326, 0.9894009349916499};
  static const double w8[8] = {0.1894506104550685, 0.1826034150449236, 0.1691565193950025,
                               0.1495959888165767, 0.1246289712555339, 0.0951585116824928,
                               0.0622535239386479, 0.0271524594117541};
  double s = 0;
  for (int i = 0; i < 8; ++i) {
    const double y = 1 - x8[i] * x8[i];
    s += 2 * w8[i] * (15.0 / 16.0) * y * y * cosh(a * x8[i]);
  }
  return s;
}

/* The blur factor of a ray d with radius r in channel c: the field varies as e^{kappa n_y u}
 * along the unit n = d x w_b / |d x w_b| (kappa = sigma_t / cos th_t). */
static double ray_blur(const ss_setup *u, const double d[3], double r, int c) {
  const double n[3] = {d[1] * u->wb[2] - d[2] * u->wb[1], d[2] * u->wb[0] - d[0] * u->wb[2],
                       d[0] * u->wb[1] - d[1] * u->wb[0]};
  const double ln = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  return bw_cosh(u->st[c] / u->cost * n[1] / ln * r);
}
#endif

/* Per pixel and channel of the tank scene sc: the integral (ref0) and the expectation after
 * each of npass counts of passes with first radius R (refN[k]). */
#ifdef BEAMS_LONG
static void tank_refs(const wl_scene *sc, double R, const int *npass, int nk, double *ref0,
                      double *refN) {
  ss_setup u;
  ss_init(&u, sc, 60, 1.33);
  u.lo[0] = -12, u.lo[1] = -4, u.lo[2] = -3, u.hi[0] = 12, u.hi[1] = 0, u.hi[2] = 21;
  cam_d cam = cam_of(sc);
  const int w = sc->width, h = sc->height;
  for (int p = 0; p < w * h; ++p)
    for (int c = 0; c < 3; ++c) {
      double s0 = 0, sk[8] = {0};
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
          double d[3];
          cam_ray(&cam, w, h, p % w + (i + 0.5) / 4, p / w + (j + 0.5) / 4, d);
          const double v = ss_ray(&u, cam.o, d, c) / 16;
          s0 += v;
          for (int k = 0; k < nk; ++k) {
            double g = 0;
            for (int q = 0; q < npass[k]; ++q)
              g += ray_blur(&u, d, R * beams_radius_scale(sc->pm.beam_alpha, q), c);
            sk[k] += v * g / npass[k];
          }
        }
      ref0[3 * p + c] = s0;
      for (int k = 0; k < nk; ++k) refN[(k * w * h + p) * 3 + c] = sk[k];
    }
}
#endif

#ifndef BEAMS_LONG
/* ---- light straight into the medium (L V): a point light in a fog ---- */

/* int_0^60 e^{-st s} ss p(theta) I e^{-st D} / D^2 ds for the ray o + s d and the light at lp
 * (D its distance, theta between the light's direction at x and -d), Gauss-Legendre panels
 * refined near the point closest to the light. */
static double point_single_scatter(const double o[3], const double d[3], const double lp[3],
                                   double I, double ss, double st, double g) {
  static const double x8[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                               0.9602898564975363};
  static const double w8[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                               0.1012285362903763};
  double sum = 0;
  const int np = 2000;
  for (int i = 0; i < np; ++i) {
    const double a = 60.0 * i / np, h = 0.5 * 60.0 / np, m = a + h;
    for (int j = 0; j < 8; ++j) {
      const double t = m + (j < 4 ? -1 : 1) * h * x8[j & 3];
      double v[3], D2 = 0;
      for (int k = 0; k < 3; ++k) v[k] = o[k] + t * d[k] - lp[k], D2 += v[k] * v[k];
      const double D = sqrt(D2);
      const double c = -(v[0] * d[0] + v[1] * d[1] + v[2] * d[2]) / D; /* light dir . -d */
      sum += h * w8[j & 3] * exp(-st * (t + D)) * ss * hg(g, c) * I / D2;
    }
  }
  return sum;
}

/* The in-scattered field of the point light at x towards -d (per metre, without sigma_s I):
 * p(theta) e^{-st D} / D^2. */
static double point_field(const double x[3], const double d[3], const double lp[3], double st,
                          double g) {
  double v[3], D2 = 0;
  for (int k = 0; k < 3; ++k) v[k] = x[k] - lp[k], D2 += v[k] * v[k];
  const double D = sqrt(D2), c = -(v[0] * d[0] + v[1] * d[1] + v[2] * d[2]) / D;
  return hg(g, c) * exp(-st * D) / D2;
}

/* The largest |d^2 F / du^2| / F over points t of the ray o + t d (0.1 m steps to 30 m), u
 * across the beam through the point and the ray (n = d x w / |d x w|, w the light's direction
 * there), by the second difference with step h. */
static double point_curvature(const double o[3], const double d[3], const double lp[3],
                              double st, double g, double h) {
  double worst = 0;
  for (int i = 0; i <= 300; ++i) {
    const double t = 0.1 * i;
    double x[3], w[3], n[3], wl = 0, nl = 0;
    for (int k = 0; k < 3; ++k) x[k] = o[k] + t * d[k], w[k] = x[k] - lp[k], wl += w[k] * w[k];
    for (int k = 0; k < 3; ++k) w[k] /= sqrt(wl);
    n[0] = d[1] * w[2] - d[2] * w[1], n[1] = d[2] * w[0] - d[0] * w[2], n[2] = d[0] * w[1] - d[1] * w[0];
    for (int k = 0; k < 3; ++k) nl += n[k] * n[k];
    if (!(nl > 1e-12)) continue;
    double xp[3], xm[3];
    for (int k = 0; k < 3; ++k) xp[k] = x[k] + h * n[k] / sqrt(nl), xm[k] = x[k] - h * n[k] / sqrt(nl);
    const double f0 = point_field(x, d, lp, st, g);
    const double c = fabs(point_field(xp, d, lp, st, g) + point_field(xm, d, lp, st, g) - 2 * f0) /
                     (h * h * f0);
    if (c > worst) worst = c;
  }
  return worst;
}

#define PL_SEEDS 5
#define PL_R 0.05 /* the beams' fixed radius, m */
static void test_beams_render_direct_point_light(void **state) {
  /* a point light (I = 3, 3.2 m from the camera, >= 1.6 m from every ray) in a chromatic fog,
   * g = 0.7, out of view, max_depth 1 (single scattering): with beam_direct the beams carry
   * L V (beams of depth 0, next-event estimation off), without it next-event estimation does
   * and no beam is traced; both images' means over PL_SEEDS seeds equal the integral's within
   * t sd + 1e-3 (the integral's own accuracy: 3 x 3 points a pixel) + the blur's bias. The
   * blur: the 1-D biweight of radius r averages the field across u, so the bias is at most
   * <u^2>/2 max |F''/F| = r^2/14 max |F''/F| (second-order expansion; the field is smooth
   * at >= 1.6 m), max |F''/F| taken along every reference ray; twice that for the beams' own
   * spread of directions across u (a term of the same order, u / D) */
  wl_cl *cl = wl_test_cl(state);
  enum { W = 16 };
  static const double ss[3] = {0.4, 0.3, 0.2}, sab[3] = {0.05, 0.1, 0.2}, lp[3] = {0, 2.5, 2};
  const double I = 3.0, g = 0.7;
  double ref[3] = {0, 0, 0}, curv = 0;
  const double tq = st_t_quantile(ALPHA / 6, PL_SEEDS - 1);
  int bad = 0;
  for (int direct = 1; direct >= 0; --direct) {
    double m[3][PL_SEEDS];
    uint64_t beams = 0;
    for (int s = 0; s < PL_SEEDS; ++s) {
      char json[2048];
      snprintf(json, sizeof json,
               "{\"camera\":{\"position\":[0,0,0],\"look_at\":[0,0,1],\"fov_deg\":40,\"medium\":\"fog\"},"
               "\"film\":{\"width\":%d,\"height\":%d,\"spp\":4},"
               "\"integrator\":{\"type\":\"sppm\",\"max_depth\":1,\"seed\":%d,"
               "\"photons_per_pass\":100000,\"beam_direct\":%s,\"beam_radius\":%g},"
               "\"media\":{\"fog\":{\"sigma_a\":[0.05,0.1,0.2],\"sigma_s\":[0.4,0.3,0.2],\"g\":%g}},"
               "\"materials\":[{\"name\":\"black\",\"type\":\"lambert\",\"albedo\":[0,0,0]}],"
               "\"shapes\":[{\"type\":\"quad\",\"material\":\"black\",\"corners\":[[-1,-1,-50],[1,-1,-50],[1,1,-50],[-1,1,-50]]}],"
               "\"lights\":[{\"type\":\"point\",\"position\":[0,2.5,2],\"intensity\":3,\"medium\":\"fog\"}]}",
               W, W, 41 + 3 * s, direct ? "true" : "false", PL_R, g);
      wl_scene sc;
      wl_render_stats st;
      float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
      assert_int_equal(st.nonfinite_samples, 0);
      beams += st.beams;
      if (s == 0 && direct) {
        cam_d cam = cam_of(&sc);
        for (int p = 0; p < W * W; ++p)
          for (int q = 0; q < 9; ++q) {
            double d[3];
            cam_ray(&cam, W, W, p % W + (q % 3 + 0.5) / 3, p / W + (q / 3 + 0.5) / 3, d);
            for (int c = 0; c < 3; ++c) {
              ref[c] += point_single_scatter(cam.o, d, lp, I, ss[c], ss[c] + sab[c], g) /
                        (9.0 * W * W);
              const double k = point_curvature(cam.o, d, lp, ss[c] + sab[c], g, PL_R);
              if (k > curv) curv = k;
            }
          }
      }
      for (int c = 0; c < 3; ++c) {
        double se;
        wl_test_image_mean(rgb, (size_t)W * W, c, &m[c][s], &se);
      }
      free(rgb);
      wl_scene_free(&sc);
    }
    if (!direct) assert_true(beams == 0); /* max_depth 1: only L V, which NEE has */
    else assert_true(beams > 0);
    const double blur = direct ? 2.0 * PL_R * PL_R / 14.0 * curv : 0.0;
    for (int c = 0; c < 3; ++c) {
      double mean, var;
      st_mean_var(m[c], PL_SEEDS, &mean, &var);
      const double sd = sqrt(var / PL_SEEDS), z = (mean - ref[c]) / sd;
      print_message("    %s, channel %d: image mean %.6f, integral %.6f (%+.2f %%), sd %.2g, "
                    "z %+.2f, blur bound %.2g\n", direct ? "beams (beam_direct)" : "next-event estimation", c,
                    mean, ref[c], 100 * (mean / ref[c] - 1), sd, z, blur);
      assert_true(!direct || sd < 0.01 * ref[c]); /* precise enough to mean something */
      bad += !(fabs(mean - ref[c]) <= tq * sd + (1e-3 + blur) * ref[c]);
    }
  }
  assert_int_equal(bad, 0);
}

#endif

/* ---- energy: the lossless ball in a furnace ---- */

/* The camera at the origin inside medium "m", held by a smooth water sphere (1.33, radius 1,
 * 8192 flat triangles) inside an inward unit emitter sphere of radius 3 (test_media_render.c
 * has the same scene for pm). */
static char *ball_scene(const char *medium_json, const char *integrator_json, int w, int spp) {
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

#ifdef BEAMS_LONG
#define FB_SEEDS 6
static void test_beams_render_furnace(void **state) {
  /* sigma_s = (0.5, 1, 2), g = 0 and 0.6, beam_radius 0.1: the mean of FB_SEEDS images per
   * channel equals n^2 within t sd + 5e-4 n^2. Uniform radiance n^2 inside (test_media_render
   * pm_furnace has the argument), so the blur has no bias but where a radial camera ray's
   * segment ends on a facet up to 3.5 deg off normal: beams whose closest point lies past the
   * tilted end are lost, at most sigma_s e^{-sigma_t t1} tan(3.5 deg) E[max(0, u)] relative
   * (E[max(0, u)] = r/6 for the 1-D biweight; sigma e^{-0.99 sigma} <= 0.372): 3.8e-4 at
   * r = 0.1, plus 7.5e-5 on the reflected segments: 5e-4 */
  wl_cl *cl = wl_test_cl(state);
  enum { W = 8, SPP = 4 };
  const double n2 = 1.33 * 1.33, bias = 5e-4;
  const char *media[2] = {"{\"sigma_a\":0,\"sigma_s\":[0.5,1,2],\"g\":0}",
                          "{\"sigma_a\":0,\"sigma_s\":[0.5,1,2],\"g\":0.6}"};
  const double q = st_t_quantile(ALPHA / 6, FB_SEEDS - 1);
  int bad = 0;
  for (int v = 0; v < 2; ++v) {
    double x[3][FB_SEEDS];
    uint64_t beams = 0;
    for (int s = 0; s < FB_SEEDS; ++s) {
      char integ[256];
      snprintf(integ, sizeof integ,
               "{\"type\":\"sppm\",\"max_depth\":256,\"rr_depth\":8,\"seed\":%d,"
               "\"photons_per_pass\":60000,\"beam_radius\":0.1}", 61 + s);
      char *json = ball_scene(media[v], integ, W, SPP);
      wl_scene sc;
      wl_render_stats st;
      float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
      assert_int_equal(st.nonfinite_samples, 0);
      beams += st.beams;
      for (int c = 0; c < 3; ++c) {
        double se;
        wl_test_image_mean(rgb, (size_t)W * W, c, &x[c][s], &se);
      }
      free(rgb);
      free(json);
      wl_scene_free(&sc);
    }
    for (int c = 0; c < 3; ++c) {
      double mean, var;
      st_mean_var(x[c], FB_SEEDS, &mean, &var);
      const double se = sqrt(var / FB_SEEDS), tol = q * se + bias * n2;
      print_message("    ball furnace %s, channel %d: %.4f +- %.4f (n^2 = %.4f, %+.2f se, "
                    "tolerance %.4f)\n", media[v], c, mean, se, n2, (mean - n2) / se, tol);
      bad += !(fabs(mean - n2) <= tol);
    }
    print_message("    (%llu beams a render)\n", (unsigned long long)(beams / FB_SEEDS));
  }
  assert_int_equal(bad, 0);
}

#endif

/* ---- extremes ---- */

#ifndef BEAMS_LONG
static void check_finite_image(const float *rgb, size_t n, const char *what, double *mean) {
  size_t badn = 0;
  double s = 0;
  for (size_t i = 0; i < 3 * n; ++i) {
    badn += !(isfinite(rgb[i]) && rgb[i] >= 0.0f);
    s += rgb[i];
  }
  *mean = s / (3.0 * n);
  print_message("    %s: mean %.5f, %zu values not finite or < 0\n", what, *mean, badn);
  assert_int_equal(badn, 0);
}

static void test_beams_render_extremes(void **state) {
  /* the ball furnace with sigma_s 1e-6 (reads n^2 within 1 %: next to nothing scatters),
   * 1e4 (beams of a millimetre, transmittance underflow), g = +0.999 and -0.999; a point light
   * 1 mm over a black floor in a fog, its L V beams grazing it: finite and >= 0 everywhere;
   * the radius schedule after 1e4 passes */
  wl_cl *cl = wl_test_cl(state);
  static const struct {
    const char *medium, *what;
    int check_n2;
  } cases[] = {
      {"{\"sigma_a\":0,\"sigma_s\":1e-6,\"g\":0}", "sigma_s 1e-6", 1},
      {"{\"sigma_a\":0,\"sigma_s\":1e4,\"g\":0}", "sigma_s 1e4", 0},
      {"{\"sigma_a\":0,\"sigma_s\":1,\"g\":0.999}", "g +0.999", 0},
      {"{\"sigma_a\":0,\"sigma_s\":1,\"g\":-0.999}", "g -0.999", 0},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    char *json = ball_scene(cases[i].medium,
                            "{\"type\":\"sppm\",\"max_depth\":64,\"rr_depth\":8,\"seed\":5,"
                            "\"photons_per_pass\":20000}", 8, 2);
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_int_equal(st.nonfinite_samples, 0);
    double mean;
    check_finite_image(rgb, 64, cases[i].what, &mean);
    assert_true(isfinite(st.beam_radius_mean) && st.beam_radius_mean >= 0);
    if (cases[i].check_n2) assert_true(fabs(mean / (1.33 * 1.33) - 1) < 0.01);
    else assert_true(mean <= 1.33 * 1.33 * 1.2);
    free(rgb);
    free(json);
    wl_scene_free(&sc);
  }
  { /* beams grazing a floor: a point light 1 mm above it, the camera looking along it */
    const char *json =
        "{\"camera\":{\"position\":[0,0.05,-2],\"look_at\":[0,0.05,0],\"fov_deg\":40,\"medium\":\"fog\"},"
        "\"film\":{\"width\":16,\"height\":16,\"spp\":2},"
        "\"integrator\":{\"type\":\"sppm\",\"max_depth\":2,\"seed\":9,\"photons_per_pass\":20000,"
        "\"beam_direct\":true},"
        "\"media\":{\"fog\":{\"sigma_a\":0.1,\"sigma_s\":0.5,\"g\":0.3}},"
        "\"materials\":[{\"name\":\"black\",\"type\":\"lambert\",\"albedo\":[0,0,0]}],"
        "\"shapes\":[{\"type\":\"quad\",\"material\":\"black\",\"medium_outside\":\"fog\","
        "\"corners\":[[-5,0,-5],[-5,0,5],[5,0,5],[5,0,-5]]}],"
        "\"lights\":[{\"type\":\"point\",\"position\":[0,0.001,0],\"intensity\":1,\"medium\":\"fog\"}]}";
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_int_equal(st.nonfinite_samples, 0);
    double mean;
    check_finite_image(rgb, 256, "beams grazing a floor", &mean);
    assert_true(st.beams > 0 && mean > 0);
    free(rgb);
    wl_scene_free(&sc);
  }
  /* the schedule: s_i = prod_{j<i} (j + alpha) / (j + 1) against the Gamma-function form, and
   * a radius of 1 mm after 1e4 passes stays positive and finite in float, and so does the
   * kernel's normalisation 15 / (16 r) */
  const double alphas[3] = {0.5, 0.8, 1.0};
  for (int a = 0; a < 3; ++a) {
    const int passes = 10000;
    const double s = beams_radius_scale(alphas[a], passes - 1);
    const double g = exp(lgamma(passes + alphas[a] - 1 + 1) - lgamma(1 + alphas[a]) -
                         lgamma(passes - 1 + 2));
    const float r = (float)(1e-3 * s), k = 0.9375f / r;
    print_message("    alpha %.1f: s after %d passes %.6g (Gamma form %.6g), r %.3g m, "
                  "kernel %.3g / m\n", alphas[a], passes, s, g, (double)r, (double)k);
    assert_true(fabs(s / g - 1) < 1e-9);
    assert_true(r > 0.0f && isfinite(r) && isfinite(k));
  }
}

#endif

#ifndef BEAMS_LONG /* tests/long/test_beams_long.c has its own main */
int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_beams_render_single_scattering),
      cmocka_unit_test(test_beams_render_direct_point_light),
      cmocka_unit_test(test_beams_render_extremes),
  };
  const char *f = getenv("WL_TEST_FILTER");
  if (f) cmocka_set_test_filter(f);
  return cmocka_run_group_tests_name("beams_render", tests, wl_test_cl_setup,
                                     wl_test_cl_teardown);
}
#endif
