/* closed_form.h: helpers of the closed-form render tests (tests/test_closed_form.c and
 * tests/long/test_closed_form_long.c): K-seed renders and their per-pixel statistics, the
 * per-pixel comparison with its tolerance rule (the comment of test_closed_form.c), the
 * pinhole camera's rays in double precision, Fresnel, quadratures over the sun's disk, and
 * the flat-water scene. Header-only (static inline), so each test binary takes what it uses. */
#ifndef WL_TEST_CLOSED_FORM_H
#define WL_TEST_CLOSED_FORM_H
#include "kernel_run.h"
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "pathtrace.h"
#include "scene.h"

#define PI 3.14159265358979323846
#define CF_ALPHA 1e-3      /* family-wise false-failure rate of one comparison */
#define CF_REL_FLOOR 1e-4  /* float arithmetic, relative */
#define CF_ABS_FLOOR 1e-6
#define CF_SUB 6           /* sub-pixel grid of the references */

/* ---- statistics ---- */

/* Upper-tail standard normal quantile: z with P(Z > z) = p (bisection on erfc). */
static inline double cf_norm_q(double p) {
  double lo = 0, hi = 40;
  for (int i = 0; i < 200; ++i) {
    double mid = 0.5 * (lo + hi);
    if (0.5 * erfc(mid / sqrt(2.0)) > p) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

/* Upper-tail quantile of Student's t with nu degrees of freedom (Cornish-Fisher expansion
 * about the normal quantile, Abramowitz & Stegun 26.7.5, to nu^-3; accurate to < 1% for
 * nu >= 5 at the tails used here). nu <= 0: the normal. */
static inline double cf_t_q(double p, double nu) {
  double z = cf_norm_q(p);
  if (nu <= 0) return z;
  double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * nu) + (5 * z5 + 16 * z3 + 3 * z) / (96 * nu * nu) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * nu * nu * nu);
}

/* K renders of one scene with seeds seed0 .. seed0 + K - 1: per-value mean and between-seed
 * variance (unbiased), and per seed the image mean of each channel (img_mean[3 k + c]). */
typedef struct {
  int w, h, k;
  double *mean, *var, *img_mean;
} cf_stats;

static inline void cf_stats_free(cf_stats *s) {
  free(s->mean);
  free(s->var);
  free(s->img_mean);
}

static inline cf_stats cf_render(wl_cl *cl, const char *json, int k, int seed0, double *seconds) {
  cf_stats s = {0};
  s.k = k;
  double *sum2 = NULL;
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (int i = 0; i < k; ++i) {
    char set[64];
    snprintf(set, sizeof set, "integrator.seed=%d", seed0 + i);
    const char *sets[1] = {set};
    wl_scene sc;
    wl_render_stats st;
    float *rgb = wl_test_render_json(cl, json, sets, 1, &sc, &st);
    size_t n = (size_t)sc.width * sc.height * 3;
    if (!i) {
      s.w = sc.width, s.h = sc.height;
      s.mean = calloc(n, sizeof *s.mean);
      s.var = calloc(n, sizeof *s.var);
      sum2 = calloc(n, sizeof *sum2);
      s.img_mean = calloc(3 * (size_t)k, sizeof *s.img_mean);
      assert_true(s.mean && s.var && sum2 && s.img_mean);
    }
    assert_int_equal(st.nonfinite_samples, 0);
    for (size_t j = 0; j < n; ++j) {
      s.mean[j] += rgb[j];
      sum2[j] += (double)rgb[j] * rgb[j];
      s.img_mean[3 * i + j % 3] += rgb[j] / (double)(n / 3);
    }
    free(rgb);
    wl_scene_free(&sc);
  }
  size_t n = (size_t)s.w * s.h * 3;
  for (size_t j = 0; j < n; ++j) {
    s.mean[j] /= k;
    s.var[j] = k > 1 ? fmax(sum2[j] - k * s.mean[j] * s.mean[j], 0) / (k - 1) : 0;
  }
  free(sum2);
  clock_gettime(CLOCK_MONOTONIC, &t1);
  if (seconds) *seconds = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
  return s;
}

/* How a comparison takes its per-pixel standard errors. */
enum { CF_PER_PIXEL, CF_POOLED, CF_GIVEN };

/* Compares s with ref (w*h*3) as the file comment says. mode CF_GIVEN: se_given holds each
 * value's standard error (normal quantile). bound (may be NULL): a deterministic error bound
 * of each reference value, added to its tolerance. indep: the pixels are independent (pt: each
 * pixel's own random numbers; not pm, whose photon maps all pixels share), so the image
 * mean's standard error is sqrt(sum se^2) / npix from the per-pixel ones (normal quantile)
 * rather than the seed-to-seed spread of the image means. Prints the worst pixel; returns
 * the number of failing values plus failing channel means. */
static inline int cf_compare(const char *what, const cf_stats *s, const double *ref, int mode,
                      const double *se_given, const double *bound, int indep) {
  size_t npix = (size_t)s->w * s->h, n = 3 * npix;
  double pooled[3] = {0, 0, 0};
  for (size_t j = 0; j < n; ++j) pooled[j % 3] += s->var[j] / npix;
  double nu = mode == CF_PER_PIXEL ? s->k - 1 : 0;
  double q = cf_t_q(CF_ALPHA / (2.0 * n), nu);
  int bad = 0;
  double worst = 0;
  size_t worst_j = 0;
  for (size_t j = 0; j < n; ++j) {
    double se = mode == CF_GIVEN    ? se_given[j]
                : mode == CF_POOLED ? sqrt(pooled[j % 3] / s->k)
                                    : sqrt(s->var[j] / s->k);
    double floor_ = CF_REL_FLOOR * fabs(ref[j]) + CF_ABS_FLOOR + (bound ? bound[j] : 0);
    double d = fabs(s->mean[j] - ref[j]), r = d / (q * se + floor_);
    if (r > worst) worst = r, worst_j = j;
    if (!(r <= 1)) { /* a NaN tolerance fails too */
      if (bad < 5)
        print_message("  %s: pixel (%zu, %zu) channel %zu: %.6g, reference %.6g, se %.3g\n",
                      what, (j / 3) % s->w, (j / 3) / s->w, j % 3, s->mean[j], ref[j], se);
      ++bad;
    }
  }
  print_message("  %s: %d of %zu values outside q = %.2f se + floor; worst at pixel (%zu, %zu) "
                "ch %zu: %.6g vs %.6g (%.2f of its tolerance)\n",
                what, bad, n, q, (worst_j / 3) % s->w, (worst_j / 3) / s->w, worst_j % 3,
                s->mean[worst_j], ref[worst_j], worst);
  /* channel means: the seed-to-seed spread of the image means (K - 1 dof) */
  double qm = cf_t_q(CF_ALPHA / 6.0, indep ? 0 : s->k - 1);
  for (int c = 0; c < 3; ++c) {
    double m = 0, mr = 0, v = 0, se;
    for (size_t p = 0; p < npix; ++p) m += s->mean[3 * p + c] / npix, mr += ref[3 * p + c] / npix;
    if (indep) {
      for (size_t p = 0; p < npix; ++p)
        v += mode == CF_GIVEN ? se_given[3 * p + c] * se_given[3 * p + c]
                              : (mode == CF_POOLED ? pooled[c] : s->var[3 * p + c]) / s->k;
      se = sqrt(v) / npix;
    } else {
      for (int i = 0; i < s->k; ++i)
        v += (s->img_mean[3 * i + c] - m) * (s->img_mean[3 * i + c] - m);
      se = s->k > 1 ? sqrt(v / (s->k - 1) / s->k) : 0;
    }
    double tol = qm * se + CF_REL_FLOOR * fabs(mr) + CF_ABS_FLOOR;
    print_message("  %s: channel %d mean %.6f, reference %.6f (%+.3f%%), se %.2g, tol %.2g\n",
                  what, c, m, mr, mr != 0 ? 100 * (m - mr) / mr : 0.0, se, tol);
    bad += !(fabs(m - mr) <= tol);
  }
  return bad;
}

/* ---- geometry of the pinhole camera (docs/scenes.md camera; host/render_setup.c) ---- */

typedef struct {
  double pos[3], w[3], u[3], v[3];
  int width, height;
} cf_cam;

static inline void cf_cross(const double a[3], const double b[3], double o[3]) {
  o[0] = a[1] * b[2] - a[2] * b[1], o[1] = a[2] * b[0] - a[0] * b[2], o[2] = a[0] * b[1] - a[1] * b[0];
}
static inline double cf_dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static inline void cf_norm(double a[3]) {
  double l = sqrt(cf_dot(a, a));
  for (int i = 0; i < 3; ++i) a[i] /= l;
}

/* Forward w, right u = w x up, true up v = u x w; u scaled by tan(fov/2) aspect, v by
 * tan(fov/2) (vertical fov). */
static inline cf_cam cf_camera(const double pos[3], const double at[3], const double up[3],
                        double fov_deg, int width, int height) {
  cf_cam c;
  c.width = width, c.height = height;
  double th = tan(0.5 * fov_deg * PI / 180), asp = (double)width / height;
  for (int i = 0; i < 3; ++i) c.pos[i] = pos[i], c.w[i] = at[i] - pos[i];
  cf_norm(c.w);
  cf_cross(c.w, up, c.u);
  cf_norm(c.u);
  cf_cross(c.u, c.w, c.v);
  for (int i = 0; i < 3; ++i) c.u[i] *= th * asp, c.v[i] *= th;
  return c;
}

/* Unit direction through film point (fx, fy), fx in [0, width] left to right, fy in
 * [0, height] top to bottom. */
static inline void cf_ray(const cf_cam *c, double fx, double fy, double d[3]) {
  double sx = 2 * fx / c->width - 1, sy = 1 - 2 * fy / c->height;
  for (int i = 0; i < 3; ++i) d[i] = c->w[i] + sx * c->u[i] + sy * c->v[i];
  cf_norm(d);
}

/* A radiance field seen by the camera: rgb for the ray from the camera along d. */
typedef void (*cf_field)(const void *ctx, const double org[3], const double d[3], double rgb[3]);

/* ref[3 p + c]: the field averaged over each pixel's sub x sub midpoint grid; var (may be
 * NULL): its variance over that grid (the spread of a uniformly placed sample). */
static inline void cf_reference(const cf_cam *c, cf_field f, const void *ctx, int sub, double *ref,
                         double *var) {
  for (int py = 0; py < c->height; ++py)
    for (int px = 0; px < c->width; ++px) {
      double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
      for (int j = 0; j < sub; ++j)
        for (int i = 0; i < sub; ++i) {
          double d[3], rgb[3];
          cf_ray(c, px + (i + 0.5) / sub, py + (j + 0.5) / sub, d);
          f(ctx, c->pos, d, rgb);
          for (int k = 0; k < 3; ++k) s[k] += rgb[k], s2[k] += rgb[k] * rgb[k];
        }
      size_t p = (size_t)py * c->width + px;
      for (int k = 0; k < 3; ++k) {
        double m = s[k] / (sub * sub);
        ref[3 * p + k] = m;
        if (var) var[3 * p + k] = fmax(s2[k] / (sub * sub) - m * m, 0);
      }
    }
}

/* Where the ray org + t d meets the plane y = y0 (t > 0), else 0. */
static inline int cf_hit_y(const double org[3], const double d[3], double y0, double x[3]) {
  if (d[1] == 0) return 0;
  double t = (y0 - org[1]) / d[1];
  if (!(t > 0)) return 0;
  for (int i = 0; i < 3; ++i) x[i] = org[i] + t * d[i];
  return 1;
}

/* ---- optics ---- */

/* Unpolarised Fresnel reflectance from index ei into et at incidence cosine ci (1 under
 * total internal reflection). */
static inline double cf_fresnel(double ci, double ei, double et) {
  double eta = ei / et, c2 = 1 - eta * eta * (1 - ci * ci);
  if (c2 <= 0) return 1;
  double ct = sqrt(c2);
  double rs = (ei * ci - et * ct) / (ei * ci + et * ct), rp = (et * ci - ei * ct) / (et * ci + ei * ct);
  return 0.5 * (rs * rs + rp * rp);
}

/* Unit direction towards the sun at elevation el and azimuth az (degrees). */
static inline void cf_sun_dir(double el, double az, double s[3]) {
  el *= PI / 180, az *= PI / 180;
  s[0] = cos(el) * cos(az), s[1] = sin(el), s[2] = cos(el) * sin(az);
}

/* int over the sun's disk (axis s, radius r) of g(w) dw by the midpoint rule in
 * (1 - cos alpha) and the azimuth beta about s (dw = d(cos alpha) d beta exactly). */
static inline double cf_disk_integral(const double s[3], double r, double (*g)(const double w[3], const void *),
                               const void *ctx, int na, int nb) {
  double t[3], b[3], a0[3] = {1, 0, 0};
  if (fabs(s[0]) > 0.9) a0[0] = 0, a0[1] = 1;
  cf_cross(s, a0, t);
  cf_norm(t);
  cf_cross(s, t, b);
  double span = 1 - cos(r), sum = 0;
  for (int i = 0; i < na; ++i) {
    double ca = 1 - span * (i + 0.5) / na, sa = sqrt(fmax(0, 1 - ca * ca));
    for (int j = 0; j < nb; ++j) {
      double be = 2 * PI * (j + 0.5) / nb, w[3];
      for (int k = 0; k < 3; ++k) w[k] = ca * s[k] + sa * (cos(be) * t[k] + sin(be) * b[k]);
      sum += g(w, ctx);
    }
  }
  return sum * span * 2 * PI / ((double)na * nb);
}

static inline double cf_g_cos(const double w[3], const void *ctx) {
  (void)ctx;
  return fmax(w[1], 0);
}

static inline double cf_g_cos_t(const double w[3], const void *ctx) { /* T(theta_a) cos(theta_a) */
  double n = *(const double *)ctx;
  return w[1] > 0 ? (1 - cf_fresnel(w[1], 1.0, n)) * w[1] : 0;
}

/* The same irradiance from below the surface: n^2 T L cos(theta_w) over the water-side
 * directions whose refraction out of the water lies in the disk. Integrated over the Snell
 * window in projected coordinates (x, z) = sin(theta_w) (cos phi, sin phi), where
 * cos(theta_w) dw_w = dx dz, on an m x m grid with the indicator of the refracted cone; the
 * error is bounded by the cells the cone's edge cuts (returned in *bound). */
static inline double cf_water_side(const double s[3], double r, double n, int m, double *bound) {
  double sum = 0, edge = 0, cr = cos(r), h = 2.0 / (n * m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      int inside = 0, corners = 0;
      double val = 0;
      for (int k = 0; k < 5; ++k) { /* the centre, then the 4 corners */
        double ox = k == 0 ? 0.5 : (k & 1), oz = k == 0 ? 0.5 : (k >> 1 & 1);
        if (k == 4) ox = 1, oz = 1;
        double x = -1 / n + (i + ox) * h, z = -1 / n + (j + oz) * h, q = x * x + z * z;
        if (q * n * n >= 1) continue;
        /* refraction out of the water: tangential component times n, Snell */
        double wa[3] = {n * x, sqrt(1 - n * n * q), n * z};
        int in = cf_dot(wa, s) >= cr;
        if (k == 0) {
          inside = in;
          val = n * n * (1 - cf_fresnel(wa[1], 1.0, n)); /* T from the air side: symmetric */
        } else {
          corners += in;
        }
      }
      if (inside) sum += val * h * h;
      if ((inside && corners < 4) || (!inside && corners > 0)) edge += n * n * h * h;
    }
  *bound = edge;
  return sum;
}

/* ---- scenes ---- */

static inline char *cf_json(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  char *s = malloc(1 << 14);
  assert_non_null(s);
  int k = vsnprintf(s, 1 << 14, fmt, ap);
  va_end(ap);
  assert_true(k > 0 && k < (1 << 14));
  return s;
}

static const double SUN_E[3] = {3.0, 2.0, 1.0}; /* W/m^2, channels differ */
#define SUN_EL 50.0
#define SUN_AZ 30.0
#define ALBEDO 0.5

/* A field that is constant over the image. */
static inline void cf_const_field(const void *ctx, const double org[3], const double d[3], double rgb[3]) {
  (void)org, (void)d;
  for (int k = 0; k < 3; ++k) rgb[k] = ((const double *)ctx)[k];
}

/* A floor 0.5 m under flat water (n = 1.33) lit by a sun; the camera is in the water, 0.4 m
 * above the floor, so nothing but the floor is seen. Through a flat surface the beam's
 * cross-section on the floor equals that on the surface, so a delta sun gives
 * E_floor = E T(theta_s) cos(theta_s); a finite one int_disk L T(theta_a) cos(theta_a) dw_a
 * (air side), which the test checks against the water-side integral n^2 T L cos(theta_w)
 * dw_w over the narrowed, refracted cone (cf_water_side). pt reaches the sun only by BSDF
 * sampling through the surface (shadow rays stop at the water), so it runs at 20 deg only
 * (at 5 deg one path in 300 finds the disk; tests/long has it); pm carries it in the caustic
 * map: max_radius caps the search where about 190 photons lie (2.5 cm for 400000 photons;
 * k = 256 is then practically never reached), which makes the estimate sum/(pi r^2)
 * unbiased for this uniform floor (a k-nearest estimate would be k/(k-1) too high).
 * max_depth 2: floor, surface; nothing comes back from the water's underside. */
static inline char *cf_water_json(const char *integ, double radius_deg, int spp, int photons,
                                  double max_radius) {
  return cf_json(
      "{\"camera\":{\"position\":[0,-0.1,0],\"look_at\":[0,-0.5,0],\"up\":[0,0,-1],\"fov_deg\":60},"
      "\"film\":{\"width\":24,\"height\":24,\"spp\":%d},"
      "\"integrator\":{\"type\":\"%s\",\"max_depth\":2,\"global_photons\":0,"
      "\"caustic_photons\":%d,\"k\":256,\"max_radius\":%g,\"final_gather\":false,"
      "\"precompute\":false},"
      "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[%g,%g,%g]},"
      "{\"name\":\"water\",\"type\":\"dielectric\",\"ior_inside\":1.33,\"ior_outside\":1.0}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-1,-0.5,-1],[-1,-0.5,1],[1,-0.5,1],[1,-0.5,-1]]},"
      "{\"type\":\"quad\",\"material\":\"water\",\"corners\":[[-1,0,-1],[-1,0,1],[1,0,1],[1,0,-1]]}],"
      "\"lights\":[{\"type\":\"sun\",\"elevation_deg\":%g,\"azimuth_deg\":%g,"
      "\"irradiance\":[%g,%g,%g],\"angular_radius_deg\":%g}]}",
      spp, integ, photons, max_radius, ALBEDO, ALBEDO, ALBEDO, SUN_EL, SUN_AZ, SUN_E[0], SUN_E[1], SUN_E[2],
      radius_deg);
}

/* rho/pi E_floor per channel for a sun of radius rdeg under water of index n. */
static inline void cf_water_floor(double rdeg, double n, double f[3]) {
  double s[3], r = rdeg * PI / 180;
  cf_sun_dir(SUN_EL, SUN_AZ, s);
  double tc; /* int T cos over the disk, per unit radiance (delta: T cos) */
  if (r == 0) {
    tc = (1 - cf_fresnel(s[1], 1.0, n)) * s[1];
  } else {
    tc = cf_disk_integral(s, r, cf_g_cos_t, &n, 400, 400);
    double bound, ws = cf_water_side(s, r, n, 1500, &bound);
    print_message("  r=%g deg: int T cos dw = %.7f (air side), %.7f (water side, edge bound "
                  "%.1e)\n", rdeg, tc, ws, bound);
    assert_true(fabs(ws - tc) <= bound + 1e-9);
  }
  double omega = 2 * PI * (1 - cos(r));
  for (int k = 0; k < 3; ++k) f[k] = ALBEDO / PI * (r > 0 ? SUN_E[k] / omega : SUN_E[k]) * tc;
}

#endif
