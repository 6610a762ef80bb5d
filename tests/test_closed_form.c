/* test_closed_form.c: lights and direct illumination, pixel by pixel, against closed forms
 * computed here in double precision.
 *
 *  - sun on a bare Lambert plane (radius 0, 5, 20 deg; pt and pm): rho/pi L int_disk cos dw
 *    = rho/pi (E/Omega) pi sin^2 r cos(theta_s) (E cos theta_s for the delta sun); the closed
 *    form is checked against a quadrature over the disk first;
 *  - the sun disk seen by the camera: radiance E/Omega inside, 0 outside, Omega =
 *    2 pi (1 - cos r), per pixel against the disk's coverage of the pixel;
 *  - sun on a floor under flat water (pt at 20 deg, pm at 0, 5, 20 deg):
 *    E_floor = int_disk L T(theta_a) cos(theta_a) dw_a, checked against the water-side
 *    integral int n^2 T L cos(theta_w) dw_w over the refracted (narrowed) cone;
 *  - an area light, a point light and a sun of unequal powers on a plane (pt, pm): the sum of
 *    the three closed forms (exact polygon irradiance, I cos / d^2, the sun's);
 *  - thesis_shadows: a point light above flat water lights the floor with
 *    (1 - F) I cos / d^2, F the Fresnel reflectance of the straight shadow ray at the surface;
 *  - the environment's rotation_deg, seen by the camera, against the documented mapping
 *    u = 0.5 + atan2(z, x) / 2 pi + rotation / 360 with bilinear interpolation.
 *
 * Statistics. A render of seed s is one estimate of every pixel. Most tests render K seeds and
 * take, per pixel, the mean m and the variance between seeds v (K - 1 degrees of freedom),
 * se = sqrt(v / K); where the field is uniform (a plane under a sun) the pixels share one
 * variance and it is pooled over the image (npix (K - 1) degrees of freedom, effectively
 * known). A pixel passes when |m - ref| <= q se + floor, q the two-sided quantile of Student's
 * t (or the normal, pooled) at the family-wise rate CF_ALPHA split over all pixels and
 * channels (Bonferroni), floor = CF_REL_FLOOR |ref| + CF_ABS_FLOOR for float arithmetic. Where
 * the only randomness is the pixel position (a camera ray escaping to the sky or the sun
 * disk), the variance of a pixel is bounded in the test instead: the stratified (CMJ) mean of
 * n samples of f over the pixel has variance <= Var_pixel(f) / n, Var_pixel from the sub-pixel
 * grid. Every reference is the pixel's average over a CF_SUB x CF_SUB midpoint grid of the
 * pixel (the film is a box filter over the pixel). The image mean of each channel is also
 * tested against the reference mean with its seed-to-seed standard error (t, K - 1 dof),
 * which holds also where the pixels are correlated (pm's photon maps). */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include "image.h"
#include "pathtrace.h"
#include "scene.h"
#include "closed_form.h"

/* Lambert plane y = 0 under a sun (camera 1 m above, looking down): pt and pm, radii 0, 5
 * and 20 deg. The disk (elevation 50 deg, at most 20 deg wide) lies above the horizon, so
 * int_disk cos dw = pi sin^2 r cos(theta_s) exactly; the quadrature agrees to 1e-9. */
static void test_cf_sun_on_bare_plane(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const double radii[3] = {0, 5, 20};
  double s[3];
  cf_sun_dir(SUN_EL, SUN_AZ, s);
  int bad = 0;
  for (int ri = 0; ri < 3; ++ri)
    for (int integ = 0; integ < 2; ++integ) {
      double r = radii[ri] * PI / 180, omega = 2 * PI * (1 - cos(r)), f[3];
      double cosint = r > 0 ? PI * sin(r) * sin(r) * s[1] : s[1];
      if (r > 0) {
        double q = cf_disk_integral(s, r, cf_g_cos, NULL, 400, 400);
        assert_true(fabs(q - cosint) <= 1e-9 * cosint);
      }
      for (int k = 0; k < 3; ++k) f[k] = ALBEDO / PI * (r > 0 ? SUN_E[k] / omega : SUN_E[k]) * cosint;
      char *json = cf_json(
          "{\"camera\":{\"position\":[0,1,0],\"look_at\":[0,0,0],\"up\":[0,0,-1],\"fov_deg\":60},"
          "\"film\":{\"width\":24,\"height\":24,\"spp\":%d},"
          "\"integrator\":{\"type\":\"%s\",\"max_depth\":1,\"global_photons\":1000,"
          "\"caustic_photons\":0},"
          "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[%g,%g,%g]}],"
          "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-20,0,-20],[-20,0,20],[20,0,20],[20,0,-20]]}],"
          "\"lights\":[{\"type\":\"sun\",\"elevation_deg\":%g,\"azimuth_deg\":%g,"
          "\"irradiance\":[%g,%g,%g],\"angular_radius_deg\":%g}]}",
          32, integ ? "pm" : "pt", ALBEDO, ALBEDO, ALBEDO, SUN_EL, SUN_AZ, SUN_E[0], SUN_E[1],
          SUN_E[2], radii[ri]);
      double secs;
      cf_stats st = cf_render(cl, json, 16, 100, &secs);
      double *ref = malloc(sizeof(double) * 3 * st.w * st.h);
      assert_non_null(ref);
      double pos[3] = {0, 1, 0}, at[3] = {0, 0, 0}, up[3] = {0, 0, -1};
      cf_cam cam = cf_camera(pos, at, up, 60, st.w, st.h);
      cf_reference(&cam, cf_const_field, f, CF_SUB, ref, NULL);
      char what[64];
      snprintf(what, sizeof what, "sun r=%g deg, %s, bare plane (%.1f s)", radii[ri],
               integ ? "pm" : "pt", secs);
      bad += cf_compare(what, &st, ref, CF_POOLED, NULL, NULL, !integ);
      free(ref);
      cf_stats_free(&st);
      free(json);
    }
  assert_int_equal(bad, 0);
}

/* The sun disk seen by the camera, looking straight at it: radiance E/Omega where the ray's
 * angle to the sun's axis is within r, 0 elsewhere. Reference per pixel: the disk's
 * coverage of the pixel on a 48 x 48 grid; the grid's own error is at most the share of its
 * cells within half a cell's (largest) angular size of the edge, added to the tolerance, and
 * a camera ray's sample is E/Omega times a Bernoulli of that coverage, whose stratified mean
 * over n samples has variance <= L^2 f (1 - f) / n. */
typedef struct {
  double s[3], cr, L[3], edge; /* edge: half a grid cell's angle (rad) */
  int near;                    /* counts grid points within edge of the rim */
} cf_disk_view;

static void cf_disk_field(const void *ctx, const double org[3], const double d[3], double rgb[3]) {
  cf_disk_view *v = (cf_disk_view *)ctx;
  (void)org;
  double a = acos(fmin(1, cf_dot(d, v->s))), r = acos(v->cr);
  for (int k = 0; k < 3; ++k) rgb[k] = a <= r ? v->L[k] : 0;
  v->near += fabs(a - r) <= v->edge;
}

static void test_cf_sun_disk_seen_by_camera(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const double radii[2] = {5, 20}, fovs[2] = {14, 50};
  const int spp = 64, W = 24, sub = 48;
  int bad = 0;
  for (int ri = 0; ri < 2; ++ri)
    for (int integ = 0; integ < 2; ++integ) {
      double s[3], r = radii[ri] * PI / 180, omega = 2 * PI * (1 - cos(r));
      cf_sun_dir(SUN_EL, SUN_AZ, s);
      char *json = cf_json(
          "{\"camera\":{\"position\":[0,0,0],\"look_at\":[%.17g,%.17g,%.17g],\"fov_deg\":%g},"
          "\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},"
          "\"integrator\":{\"type\":\"%s\",\"max_depth\":2,\"global_photons\":1000,"
          "\"caustic_photons\":0},"
          "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}],"
          "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-20,-5,-20],[-20,-5,20],[20,-5,20],[20,-5,-20]]}],"
          "\"lights\":[{\"type\":\"sun\",\"elevation_deg\":%g,\"azimuth_deg\":%g,"
          "\"irradiance\":[%g,%g,%g],\"angular_radius_deg\":%g}]}",
          s[0], s[1], s[2], fovs[ri], W, W, spp, integ ? "pm" : "pt", SUN_EL, SUN_AZ, SUN_E[0],
          SUN_E[1], SUN_E[2], radii[ri]);
      cf_stats st = cf_render(cl, json, 1, 7, NULL);
      size_t n = 3 * (size_t)W * W;
      double *ref = malloc(n * sizeof *ref), *bound = malloc(n * sizeof *bound);
      double *se = malloc(n * sizeof *se);
      assert_true(ref && bound && se);
      double pos[3] = {0, 0, 0}, up[3] = {0, 1, 0};
      cf_cam cam = cf_camera(pos, s, up, fovs[ri], W, W);
      cf_disk_view v = {{s[0], s[1], s[2]}, cos(r), {0}, 0, 0};
      for (int k = 0; k < 3; ++k) v.L[k] = SUN_E[k] / omega;
      /* half a grid cell's diagonal, as an angle: largest at the image centre */
      v.edge = sqrt(0.5) * 2 * tan(0.5 * fovs[ri] * PI / 180) / W / sub;
      int interior = 0;
      for (int py = 0; py < W; ++py)
        for (int px = 0; px < W; ++px) {
          size_t p = (size_t)py * W + px;
          double sum[3] = {0, 0, 0};
          v.near = 0;
          for (int j = 0; j < sub; ++j)
            for (int i = 0; i < sub; ++i) {
              double d[3], rgb[3];
              cf_ray(&cam, px + (i + 0.5) / sub, py + (j + 0.5) / sub, d);
              cf_disk_field(&v, pos, d, rgb);
              for (int k = 0; k < 3; ++k) sum[k] += rgb[k];
            }
          /* a cell the rim does not cross is wholly in or out: only cells whose centre lies
           * within half a diagonal of the rim can be wrong, each by at most its area */
          double grid_err = (double)v.near / (sub * sub);
          interior += sum[0] > 0 && v.near == 0;
          for (int k = 0; k < 3; ++k) {
            double m = sum[k] / (sub * sub), f = fmin(fmax(m / v.L[k], 0), 1);
            ref[3 * p + k] = m;
            se[3 * p + k] = sqrt(v.L[k] * v.L[k] * f * (1 - f) / spp);
            bound[3 * p + k] = grid_err * v.L[k];
          }
        }
      assert_true(interior >= W); /* the disk covers whole pixels */
      char what[64];
      snprintf(what, sizeof what, "sun disk r=%g deg seen by %s", radii[ri], integ ? "pm" : "pt");
      bad += cf_compare(what, &st, ref, CF_GIVEN, se, bound, 1);
      free(ref), free(bound), free(se), free(json);
      cf_stats_free(&st);
    }
  assert_int_equal(bad, 0);
}

static void test_cf_sun_under_flat_water(void **state) {
  wl_cl *cl = wl_test_cl(state);
  struct {
    const char *integ;
    double r;
    int spp, photons, k;
  } cases[4] = {{"pt", 20, 256, 0, 4}, {"pm", 0, 4, 400000, 6}, {"pm", 5, 4, 400000, 6},
                {"pm", 20, 4, 400000, 6}};
  int bad = 0;
  for (int c = 0; c < 4; ++c) {
    double f[3], secs;
    cf_water_floor(cases[c].r, 1.33, f);
    char *json = cf_water_json(cases[c].integ, cases[c].r, cases[c].spp, cases[c].photons, 0.025);
    cf_stats st = cf_render(cl, json, cases[c].k, 200, &secs);
    double *ref = malloc(sizeof(double) * 3 * st.w * st.h);
    assert_non_null(ref);
    double pos[3] = {0, -0.1, 0}, at[3] = {0, -0.5, 0}, up[3] = {0, 0, -1};
    cf_cam cam = cf_camera(pos, at, up, 60, st.w, st.h);
    cf_reference(&cam, cf_const_field, f, CF_SUB, ref, NULL);
    char what[80];
    snprintf(what, sizeof what, "sun r=%g deg under water, %s (%.1f s)", cases[c].r,
             cases[c].integ, secs);
    bad += cf_compare(what, &st, ref, CF_POOLED, NULL, NULL, cases[c].photons == 0);
    free(ref);
    cf_stats_free(&st);
    free(json);
  }
  assert_int_equal(bad, 0);
}

/* Irradiance at x (normal +y) from a uniform polygon of radiance 1 facing x:
 * E = 1/2 sum_i Theta_i (n . Gamma_i) (Lambert's formula; Theta_i the angle the edge i
 * subtends at x, Gamma_i the unit normal of the plane through x and that edge). */
static double cf_polygon_irradiance(const double (*v)[3], int nv, const double x[3]) {
  double sum = 0;
  for (int i = 0; i < nv; ++i) {
    double a[3], b[3], g[3];
    for (int k = 0; k < 3; ++k) a[k] = v[i][k] - x[k], b[k] = v[(i + 1) % nv][k] - x[k];
    cf_norm(a), cf_norm(b);
    cf_cross(a, b, g);
    double sn = sqrt(cf_dot(g, g));
    if (sn == 0) continue;
    sum += atan2(sn, cf_dot(a, b)) * g[1] / sn;
  }
  return 0.5 * fabs(sum);
}

/* The same by the midpoint rule over a parallelogram lamp p0 + a e1 + b e2 (cross-check). */
static double cf_quad_irradiance_quadrature(const double (*v)[3], const double x[3], int m) {
  double e1[3], e2[3], nl[3], sum = 0;
  for (int k = 0; k < 3; ++k) e1[k] = v[1][k] - v[0][k], e2[k] = v[3][k] - v[0][k];
  cf_cross(e1, e2, nl);
  double area = sqrt(cf_dot(nl, nl));
  cf_norm(nl);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      double p[3], d[3];
      for (int k = 0; k < 3; ++k) p[k] = v[0][k] + (i + 0.5) / m * e1[k] + (j + 0.5) / m * e2[k];
      for (int k = 0; k < 3; ++k) d[k] = p[k] - x[k];
      double r2 = cf_dot(d, d), r = sqrt(r2);
      sum += fmax(d[1] / r, 0) * fabs(cf_dot(d, nl)) / r / r2;
    }
  return sum * area / ((double)m * m);
}

/* Three lights of unequal powers over a Lambert plane y = 0 (camera 1.2 m up, looking down):
 * an area light (a quad, two triangles), a point light and a sun. The image is
 * rho/pi (L E_poly + I cos / d^2 + L_sun pi sin^2 r cos theta_s) per pixel; light selection
 * by power is exercised with MIS (pt) and without (pm's next-event estimation). Layout
 * "small": an off-centre 0.3 x 0.2 m lamp 1.5 m up and a 5 deg sun, where next-event
 * estimation dominates every MIS weight; layout "mis" (pt only): a 1 x 1 m lamp 0.6 m up
 * beside the view and a 20 deg sun, where BSDF sampling and light sampling both carry weight,
 * so the selection pdf inside the MIS weights matters too. In both, the lamp's shadows from
 * the sun and the point light fall outside the view (x > 1). */
typedef struct {
  const char *name;
  double lamp[4][3], lamp_l[3], pt_pos[3], pt_i[3], sun_e[3], sun_az, sun_r_deg;
  int pm;                  /* render it with pm as well */
  double sun_term[3];      /* filled in: L_sun pi sin^2 r cos theta_s */
} cf_three;

static const cf_three THREE[2] = {
    {"small", {{0.1, 1.5, -0.35}, {0.4, 1.5, -0.35}, {0.4, 1.5, -0.15}, {0.1, 1.5, -0.15}},
     {20, 10, 5}, {-0.3, 1.0, 0.2}, {0.2, 0.5, 0.8}, {0.5, 0.4, 0.2}, 210, 5, 1, {0}},
    {"mis", {{0.9, 0.6, -0.5}, {1.9, 0.6, -0.5}, {1.9, 0.6, 0.5}, {0.9, 0.6, 0.5}},
     {1.0, 0.6, 0.3}, {-0.3, 1.0, 0.2}, {0.2, 0.5, 0.8}, {0.5, 0.4, 0.2}, 210, 20, 0, {0}},
};

static void cf_three_field(const void *ctx, const double org[3], const double d[3], double rgb[3]) {
  const cf_three *t = ctx;
  double x[3];
  if (!cf_hit_y(org, d, 0, x)) {
    rgb[0] = rgb[1] = rgb[2] = 0;
    return;
  }
  double ea = cf_polygon_irradiance(t->lamp, 4, x), dp[3];
  for (int k = 0; k < 3; ++k) dp[k] = t->pt_pos[k] - x[k];
  double d2 = cf_dot(dp, dp), ep = dp[1] / sqrt(d2) / d2;
  for (int k = 0; k < 3; ++k)
    rgb[k] = ALBEDO / PI * (t->lamp_l[k] * ea + t->pt_i[k] * ep + t->sun_term[k]);
}

static char *cf_three_json(const cf_three *t, int pm) {
  const double(*l)[3] = t->lamp;
  return cf_json(
      "{\"camera\":{\"position\":[0,1.2,0],\"look_at\":[0,0,0],\"up\":[0,0,-1],\"fov_deg\":70},"
      "\"film\":{\"width\":24,\"height\":24,\"spp\":32},"
      "\"integrator\":{\"type\":\"%s\",\"max_depth\":1,\"global_photons\":1000,"
      "\"caustic_photons\":0},"
      "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[%g,%g,%g]},"
      "{\"name\":\"lamp\",\"type\":\"emitter\",\"radiance\":[%g,%g,%g]}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-2,0,-2],[-2,0,2],[2,0,2],[2,0,-2]]},"
      "{\"type\":\"quad\",\"material\":\"lamp\",\"corners\":[[%g,%g,%g],[%g,%g,%g],[%g,%g,%g],[%g,%g,%g]]}],"
      "\"lights\":[{\"type\":\"point\",\"position\":[%g,%g,%g],\"intensity\":[%g,%g,%g]},"
      "{\"type\":\"sun\",\"elevation_deg\":%g,\"azimuth_deg\":%g,\"irradiance\":[%g,%g,%g],"
      "\"angular_radius_deg\":%g}]}",
      pm ? "pm" : "pt", ALBEDO, ALBEDO, ALBEDO, t->lamp_l[0], t->lamp_l[1], t->lamp_l[2],
      l[0][0], l[0][1], l[0][2], l[1][0], l[1][1], l[1][2], l[2][0], l[2][1], l[2][2], l[3][0],
      l[3][1], l[3][2], t->pt_pos[0], t->pt_pos[1], t->pt_pos[2], t->pt_i[0], t->pt_i[1],
      t->pt_i[2], SUN_EL, t->sun_az, t->sun_e[0], t->sun_e[1], t->sun_e[2], t->sun_r_deg);
}

static void test_cf_three_lights_by_power(void **state) {
  wl_cl *cl = wl_test_cl(state);
  int bad = 0;
  for (int li = 0; li < 2; ++li) {
    cf_three t = THREE[li];
    /* the polygon formula against the quadrature at a few floor points */
    for (int i = 0; i < 5; ++i) {
      double x[3] = {-0.6 + 0.3 * i, 0, 0.5 - 0.25 * i};
      double a = cf_polygon_irradiance(t.lamp, 4, x);
      double b = cf_quad_irradiance_quadrature(t.lamp, x, 800);
      assert_true(fabs(a - b) <= 1e-6 * a);
    }
    double s[3], r = t.sun_r_deg * PI / 180, omega = 2 * PI * (1 - cos(r));
    cf_sun_dir(SUN_EL, t.sun_az, s);
    for (int k = 0; k < 3; ++k) t.sun_term[k] = t.sun_e[k] / omega * PI * sin(r) * sin(r) * s[1];
    for (int integ = 0; integ <= t.pm; ++integ) {
      char *json = cf_three_json(&t, integ);
      if (!integ) { /* the powers differ: selection by power is not uniform */
        wl_scene sc;
        char err[512];
        assert_int_equal(wl_scene_load_string(json, "t.json", ".", NULL, 0, &sc, err, sizeof err), 0);
        assert_int_equal(sc.num_lights, 4);
        double pa = sc.lights[0].power + sc.lights[1].power, pp = sc.lights[2].power,
               ps = sc.lights[3].power;
        print_message("  %s: powers: area %.3f W, point %.3f W, sun %.3f W\n", t.name, pa, pp, ps);
        assert_true(fabs(pa - pp) > 0.2 * pp && fabs(ps - pp) > 0.2 * pp && fabs(pa - ps) > 0.2 * ps);
        wl_scene_free(&sc);
      }
      double secs;
      cf_stats st = cf_render(cl, json, 16, 300, &secs);
      double *ref = malloc(sizeof(double) * 3 * st.w * st.h);
      assert_non_null(ref);
      double pos[3] = {0, 1.2, 0}, at[3] = {0, 0, 0}, up[3] = {0, 0, -1};
      cf_cam cam = cf_camera(pos, at, up, 70, st.w, st.h);
      cf_reference(&cam, cf_three_field, &t, CF_SUB, ref, NULL);
      char what[64];
      snprintf(what, sizeof what, "area + point + sun (%s), %s (%.1f s)", t.name,
               integ ? "pm" : "pt", secs);
      bad += cf_compare(what, &st, ref, CF_PER_PIXEL, NULL, NULL, !integ);
      free(ref);
      cf_stats_free(&st);
      free(json);
    }
  }
  assert_int_equal(bad, 0);
}

/* integrator.thesis_shadows: a point light 0.3 m above flat water (n = 1.33), the floor
 * 0.4 m below it, the camera in the water. The shadow ray runs straight from the floor point
 * x to the light and crosses the surface at the angle theta of that line to the vertical,
 * from the water side: it carries 1 - F(cos theta; 1.33 -> 1), which is 0 beyond the critical
 * angle 48.75 deg (crossed inside the image). The floor's radiance is
 * rho/pi I cos(theta) / d^2 (1 - F). max_depth 1: direct light only. */
static const double TH_LIGHT[3] = {0.5, 0.3, -0.2}, TH_I[3] = {1.0, 0.7, 0.4};

static void cf_thesis_field(const void *ctx, const double org[3], const double d[3], double rgb[3]) {
  (void)ctx;
  double x[3], dl[3];
  if (!cf_hit_y(org, d, -0.4, x)) {
    rgb[0] = rgb[1] = rgb[2] = 0;
    return;
  }
  for (int k = 0; k < 3; ++k) dl[k] = TH_LIGHT[k] - x[k];
  double d2 = cf_dot(dl, dl), ct = dl[1] / sqrt(d2);
  double T = 1 - cf_fresnel(ct, 1.33, 1.0);
  for (int k = 0; k < 3; ++k) rgb[k] = ALBEDO / PI * TH_I[k] * ct / d2 * T;
}

static void test_cf_thesis_shadows_point_through_water(void **state) {
  wl_cl *cl = wl_test_cl(state);
  const char *json = cf_json(
      "{\"camera\":{\"position\":[0,-0.1,0],\"look_at\":[0,-0.4,0],\"up\":[0,0,-1],\"fov_deg\":100},"
      "\"film\":{\"width\":24,\"height\":24,\"spp\":16},"
      "\"integrator\":{\"type\":\"pt\",\"max_depth\":1,\"thesis_shadows\":true},"
      "\"materials\":[{\"name\":\"floor\",\"type\":\"lambert\",\"albedo\":[%g,%g,%g]},"
      "{\"name\":\"water\",\"type\":\"dielectric\",\"ior_inside\":1.33,\"ior_outside\":1.0}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"floor\",\"corners\":[[-3,-0.4,-3],[-3,-0.4,3],[3,-0.4,3],[3,-0.4,-3]]},"
      "{\"type\":\"quad\",\"material\":\"water\",\"corners\":[[-3,0,-3],[-3,0,3],[3,0,3],[3,0,-3]]}],"
      "\"lights\":[{\"type\":\"point\",\"position\":[%g,%g,%g],\"intensity\":[%g,%g,%g]}]}",
      ALBEDO, ALBEDO, ALBEDO, TH_LIGHT[0], TH_LIGHT[1], TH_LIGHT[2], TH_I[0], TH_I[1], TH_I[2]);
  double secs;
  cf_stats st = cf_render(cl, json, 16, 400, &secs);
  size_t n = 3 * (size_t)st.w * st.h;
  double *ref = malloc(n * sizeof *ref);
  assert_non_null(ref);
  double pos[3] = {0, -0.1, 0}, at[3] = {0, -0.4, 0}, up[3] = {0, 0, -1};
  cf_cam cam = cf_camera(pos, at, up, 100, st.w, st.h);
  cf_reference(&cam, cf_thesis_field, NULL, CF_SUB, ref, NULL);
  size_t dark = 0;
  for (size_t j = 0; j < n; ++j) dark += ref[j] == 0;
  assert_true(dark > n / 20 && dark < n / 2); /* the critical angle crosses the image */
  char what[64];
  snprintf(what, sizeof what, "thesis shadows, point light through water (%.1f s)", secs);
  int bad = cf_compare(what, &st, ref, CF_PER_PIXEL, NULL, NULL, 1);
  free(ref);
  cf_stats_free(&st);
  free((void *)json);
  assert_int_equal(bad, 0);
}

/* The environment image's rotation, seen by the camera (looking along +x, horizon level).
 * Texel (i, j) of the W x H image (row 0 the top) holds a_c(i) + b_c(j); its radiance in
 * direction d at polar angle theta from +y is scale (A_c(u) + B_c(theta)) with
 * u = 0.5 + atan2(d.z, d.x) / 2 pi + rotation / 360 (docs/scenes.md), A_c the periodic
 * piecewise-linear interpolant of a_c at the texel centres (i + 0.5) / W (bilinear,
 * wrapping around in longitude) and B_c that of b_c at the rows' centres
 * theta_j = (j + 0.5) pi / H, clamped at the poles: bilinear interpolation of a sum
 * a(i) + b(j) is exactly the sum of the two 1-D interpolants. Only the pixel position is
 * random: a pixel's variance is at most Var_pixel / spp (CMJ is stratified). */
enum { ENV_W = 16, ENV_H = 8 };
typedef struct {
  double a[3][ENV_W], b[3][ENV_H], scale[3], rot_deg;
} cf_env;

static double cf_interp_periodic(const double *a, int n, double u) {
  double s = u * n - 0.5;
  double f = s - floor(s);
  int i0 = (int)floor(s);
  int ia = ((i0 % n) + n) % n, ib = (ia + 1) % n;
  return (1 - f) * a[ia] + f * a[ib];
}

static void cf_env_field(const void *ctx, const double org[3], const double d[3], double rgb[3]) {
  const cf_env *e = ctx;
  (void)org;
  double u = 0.5 + atan2(d[2], d[0]) / (2 * PI) + e->rot_deg / 360;
  double th = acos(fmax(-1, fmin(1, d[1]))), t = th / PI * ENV_H - 0.5;
  for (int c = 0; c < 3; ++c) {
    double B;
    if (t <= 0) B = e->b[c][0];
    else if (t >= ENV_H - 1) B = e->b[c][ENV_H - 1];
    else {
      int j = (int)floor(t);
      B = (1 - (t - j)) * e->b[c][j] + (t - j) * e->b[c][j + 1];
    }
    rgb[c] = e->scale[c] * (cf_interp_periodic(e->a[c], ENV_W, u) + B);
  }
}

static int cf_env_check(wl_cl *cl, const cf_env *e, const char *file, double yaw_deg) {
  const int W = 32, H = 16, spp = 16, sub = 12;
  double at[3] = {cos(yaw_deg * PI / 180), 0, sin(yaw_deg * PI / 180)};
  char *json = cf_json(
      "{\"camera\":{\"position\":[0,0,0],\"look_at\":[%.17g,0,%.17g],\"fov_deg\":60},"
      "\"film\":{\"width\":%d,\"height\":%d,\"spp\":%d},\"integrator\":{\"max_depth\":1},"
      "\"background\":{\"file\":\"%s\",\"scale\":[%g,%g,%g],\"rotation_deg\":%g},"
      "\"materials\":[{\"name\":\"w\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}],"
      "\"shapes\":[{\"type\":\"quad\",\"material\":\"w\",\"corners\":[[-1,-50,-1],[-1,-50,1],[1,-50,1],[1,-50,-1]]}]}",
      at[0], at[2], W, H, spp, file, e->scale[0], e->scale[1], e->scale[2], e->rot_deg);
  cf_stats st = cf_render(cl, json, 1, 1, NULL);
  size_t n = 3 * (size_t)W * H;
  double *ref = malloc(n * sizeof *ref), *var = malloc(n * sizeof *var);
  assert_true(ref && var);
  double pos[3] = {0, 0, 0}, up[3] = {0, 1, 0};
  cf_cam cam = cf_camera(pos, at, up, 60, W, H);
  cf_reference(&cam, cf_env_field, e, sub, ref, var);
  for (size_t j = 0; j < n; ++j) var[j] = sqrt(var[j] / spp); /* now the standard error */
  char what[80];
  snprintf(what, sizeof what, "environment rotated %g deg, camera yaw %g deg", e->rot_deg, yaw_deg);
  int bad = cf_compare(what, &st, ref, CF_GIVEN, var, NULL, 1);
  free(ref), free(var), free(json);
  cf_stats_free(&st);
  return bad;
}

static void cf_env_make(cf_env *e, const char *path) {
  static float px[ENV_W * ENV_H * 3];
  uint64_t seed = 12345;
  for (int c = 0; c < 3; ++c) {
    for (int i = 0; i < ENV_W; ++i) e->a[c][i] = 0.2 + wl_test_rand(&seed);
    for (int j = 0; j < ENV_H; ++j) e->b[c][j] = 0.3 * wl_test_rand(&seed);
  }
  for (int j = 0; j < ENV_H; ++j)
    for (int i = 0; i < ENV_W; ++i)
      for (int c = 0; c < 3; ++c) px[3 * (j * ENV_W + i) + c] = (float)(e->a[c][i] + e->b[c][j]);
  for (int c = 0; c < 3; ++c) /* the texels are floats: keep the reference on them */
    for (int i = 0; i < ENV_W; ++i)
      for (int j = 0; j < ENV_H; ++j) assert_true(fabs(px[3 * (j * ENV_W + i) + c] - (e->a[c][i] + e->b[c][j])) < 1e-6);
  mkdir("build", 0755);
  mkdir("build/test-tmp", 0755);
  char err[512];
  assert_int_equal(wl_image_write(path, ENV_W, ENV_H, 3, px, NULL, 0, 0, err, sizeof err), 0);
  e->scale[0] = 1, e->scale[1] = 2, e->scale[2] = 0.5;
}

/* rotations and camera yaws whose views keep u = 0.5 + yaw/360 + rotation/360 +- 0.14
 * inside (0, 1), away from the seam: (0, 0), (0, 90), (90, 0), (-90, 90), (45, -90) */
static void test_cf_environment_rotation(void **state) {
  wl_cl *cl = wl_test_cl(state);
  cf_env e;
  const char *path = "build/test-tmp/cf_env.exr";
  cf_env_make(&e, path);
  int bad = 0;
  const double cases[5][2] = {{0, 0}, {0, 90}, {90, 0}, {-90, 90}, {45, -90}};
  for (int c = 0; c < 5; ++c) {
    e.rot_deg = cases[c][0];
    bad += cf_env_check(cl, &e, path, cases[c][1]);
  }
  assert_int_equal(bad, 0);
}

/* rotation 150 deg looking along +x, and 0 deg looking along -x: the view spans u = 1 = 0,
 * where a rotated sky must wrap around (the longitude is periodic) */
static void test_cf_environment_rotation_wraps_around(void **state) {
  wl_cl *cl = wl_test_cl(state);
  cf_env e;
  const char *path = "build/test-tmp/cf_env_wrap.exr";
  cf_env_make(&e, path);
  int bad = 0;
  e.rot_deg = 150;
  bad += cf_env_check(cl, &e, path, 0);
  e.rot_deg = 0;
  bad += cf_env_check(cl, &e, path, 180);
  assert_int_equal(bad, 0);
}

int main(void) {
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_cf_sun_on_bare_plane),
      cmocka_unit_test(test_cf_sun_disk_seen_by_camera),
      cmocka_unit_test(test_cf_sun_under_flat_water),
      cmocka_unit_test(test_cf_three_lights_by_power),
      cmocka_unit_test(test_cf_thesis_shadows_point_through_water),
      cmocka_unit_test(test_cf_environment_rotation),
      cmocka_unit_test(test_cf_environment_rotation_wraps_around),
  };
  return cmocka_run_group_tests_name("closed_form", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
