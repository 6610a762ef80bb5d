/* test_consistency.c: pm and sppm against pt region by region, and pm's max_radius and
 * ellipsoid in a render, against independent computations in double:
 *
 *  - regions (tests/scenes/cons_box.json): a closed diffuse box lit by a ceiling emitter,
 *    seen as five regions (floor, ceiling, left, right and back wall; pixels whose whole
 *    footprint lies on one face, a margin away from its edges and from the emitter). Each
 *    integrator renders CONS_SEEDS seeds; the region means' variance is taken between the
 *    seeds (it holds the photon maps' noise, which every pixel of a render shares), and
 *    |mean_x - mean_pt| <= t * sigma_diff + bias * mean_pt, with t Student's quantile for
 *    Welch's degrees of freedom at a Bonferroni share of ALPHA over regions and channels,
 *    and bias the estimator's bias bound derived below (not measured);
 *  - max_radius (tests/scenes/cons_cap.json): caustic photons under a half-plane of flat
 *    water (the other half a black roof) with k far above the photons within R: every
 *    estimate is cut at R, so the floor radiance across the water's edge is
 *    rho/pi E T0 A(x)/(pi R^2), A(x) the part of the disk of radius R about x under the
 *    water, and exactly 0 beyond R (the default cap, 0.16 m, would spread light 0.1 m out);
 *  - ellipsoid (tests/scenes/cons_shelf.json): a floor in the dark under a lit shelf h above
 *    it; the shelf's photons arrived downwards, so they pass the side test, and only the
 *    flattening keeps them out: the floor reads rho/pi E_s max(0, R^2 - h^2/(1-e)^2)/R^2,
 *    exactly 0 when (1-e) R < h.
 * The photon estimates' noise in the last two is Poisson's, computed here for the pixels'
 * sample positions (see poisson_var); both use spp 1, so each pixel is one uniform sample
 * of its footprint. The photons are emitted from a stratified sequence, more even than
 * Poisson's, so that variance is an upper bound (measured: worst |z| 0.5 over 40 bands).
 * CONS_LONG (tests/long/test_consistency_long.c) runs the region test
 * with more seeds and pixels. */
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

#ifndef CONS_LONG
#define CONS_SEEDS 8
#define CONS_SETS_PT "film.spp=64"
#define CONS_SETS_PM "film.spp=8"
#define CONS_SETS_SPPM "film.spp=8"
#define CONS_W 32
#endif

/* ---------------------------------------------------------------- camera model */

/* host/render_setup.c camera_params and kernels/camera.cl in double: screen point
 * (sx, sy) in [-1, 1]^2, sx = 2 (px + jx)/w - 1, sy = 1 - 2 (py + jy)/h. */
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

/* Where the ray through (px, py) meets the plane y = y0: (x, z). */
static inline void floor_point(const cam_d *c, int w, int h, double px, double py, double y0,
                        double q[2]) {
  double d[3];
  cam_ray(c, w, h, px, py, d);
  double t = (y0 - c->o[1]) / d[1];
  q[0] = c->o[0] + t * d[0], q[1] = c->o[2] + t * d[2];
}

static float *render_file(wl_cl *cl, const char *file, const char *const *sets, int n,
                          wl_scene *sc, wl_render_stats *st) {
  float *rgb = wl_test_render_file(cl, file, sets, n, NULL, sc, st);
  assert_int_equal(st->nonfinite_samples, 0);
  return rgb;
}

/* ---------------------------------------------------------------- 1. regions */

/* The box [-1,1]^3 of cons_box.json; the emitter's square |x|, |z| <= 0.3 hangs 1 cm under
 * the ceiling. Regions are the faces the camera sees. */
enum { R_FLOOR, R_CEIL, R_LEFT, R_RIGHT, R_BACK, NREG };
static const char *const REG_NAME[NREG] = {"floor", "ceiling", "left", "right", "back"};
#define EMIT_HALF 0.3
/* REG_MARGIN: distance of a region's points from the face's edges and from the emitter's
 * footprint on the ceiling (see the sppm bias bound). */
#define REG_MARGIN 0.2

/* The face the ray from o along d leaves the box by, and the hit point. */
static int box_face(const double o[3], const double d[3], double hit[3]) {
  double tb = INFINITY;
  int ab = -1, sb = 0;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) continue;
    double t = ((d[a] > 0 ? 1 : -1) - o[a]) / d[a];
    if (t < tb) tb = t, ab = a, sb = d[a] > 0;
  }
  for (int i = 0; i < 3; ++i) hit[i] = o[i] + tb * d[i];
  static const int face[3][2] = {{R_LEFT, R_RIGHT}, {R_FLOOR, R_CEIL}, {R_BACK, -1}};
  return face[ab][sb];
}

/* Distance of a hit point from its face's edges (in the face's two coordinates). */
static double edge_dist(int f, const double p[3]) {
  int a = (f == R_LEFT || f == R_RIGHT) ? 0 : (f == R_BACK ? 2 : 1);
  double m = INFINITY;
  for (int i = 0; i < 3; ++i)
    if (i != a) m = fmin(m, 1 - fabs(p[i]));
  return m;
}

/* Distance of a ceiling point from the edge of the emitter's footprint. */
static double emit_dist(const double p[3]) {
  return fabs(fmax(fabs(p[0]), fabs(p[2])) - EMIT_HALF);
}

/* The region of pixel (px, py): every point of a 5 x 5 grid over its footprint hits the same
 * face at least REG_MARGIN from its edges (and on the ceiling from the emitter's edge,
 * outside it); -1 otherwise. */
static int pixel_region(const cam_d *c, int w, int h, int px, int py) {
  int f0 = -2;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) {
      double d[3], p[3];
      cam_ray(c, w, h, px + i / 4.0, py + j / 4.0, d);
      int f = box_face(c->o, d, p);
      if (f < 0 || edge_dist(f, p) < REG_MARGIN) return -1;
      if (f == R_CEIL && (emit_dist(p) < REG_MARGIN ||
                          fmax(fabs(p[0]), fabs(p[2])) < EMIT_HALF))
        return -1;
      if (f0 != -2 && f != f0) return -1;
      f0 = f;
    }
  return f0;
}

/* Region means per channel of one render. */
static void region_means(const float *rgb, const int *reg, int npix, double m[NREG][3],
                         int cnt[NREG]) {
  memset(m, 0, sizeof(double) * NREG * 3);
  memset(cnt, 0, sizeof(int) * NREG);
  for (int i = 0; i < npix; ++i) {
    if (reg[i] < 0) continue;
    ++cnt[reg[i]];
    for (int c = 0; c < 3; ++c) m[reg[i]][c] += rgb[3 * i + c];
  }
  for (int r = 0; r < NREG; ++r)
    for (int c = 0; c < 3; ++c) m[r][c] /= cnt[r];
}

/* splitmix64 uniform in [0, 1) */
static double urand(uint64_t *s) { return wl_test_rand(s); }

/* The relative error bound of a density estimate over a disk of radius R at distance s = u R
 * from a straight edge of its plane (both planes' photons at the same density): the ball holds
 * the disk less the segment beyond the edge, seg(u) = acos(u) - u sqrt(1 - u^2) (over R^2),
 * plus at most the half disk of radius R sqrt(1 - u^2) on the other plane (the photons there
 * that pass the side test), so the ratio lies in [1 - seg/pi, 1 - seg/pi + (1 - u^2)/2]:
 * |error| <= max(seg/pi, (1 - u^2)/2 - seg/pi), 1/2 at the edge, 0 at u = 1. Within R of two
 * edges (a corner: a quarter disk, two quarter disks beside) the bound is 3/4. */
static double edge_err(double u) {
  if (u >= 1) return 0;
  double seg = (acos(u) - u * sqrt(1 - u * u)) / PI;
  return fmax(seg, 0.5 * (1 - u * u) - seg);
}

/* The mean of edge_err over the points where cosine-distributed rays from region r's points
 * (4096 from each of its pixel centres' points, Monte Carlo in double) end: on a face within
 * R of its edges, or on the ceiling within R of the emitter's footprint (its 1 cm gap is dark:
 * the same half-disk loss); a ray that meets the emitter's front counts 0 (NEE has it in
 * every integrator). Its Monte Carlo error (<= 3/4 / sqrt(rays) at 1 sd, 5 sd added). */
static double band_error(const cam_d *c, int w, int h, const int *reg, int r, double R) {
  uint64_t seed = 0x636f6e73ull + (uint64_t)r;
  double sum = 0;
  long rays = 0;
  for (int py = 0; py < h; ++py)
    for (int px = 0; px < w; ++px) {
      if (reg[py * w + px] != r) continue;
      double d[3], x[3];
      cam_ray(c, w, h, px + 0.5, py + 0.5, d);
      int f = box_face(c->o, d, x);
      double n[3] = {0, 0, 0}; /* inward normal of face f */
      if (f == R_FLOOR) n[1] = 1;
      if (f == R_CEIL) n[1] = -1;
      if (f == R_LEFT) n[0] = 1;
      if (f == R_RIGHT) n[0] = -1;
      if (f == R_BACK) n[2] = 1;
      double t1[3], t2[3];
      double a[3] = {fabs(n[0]) > 0.5 ? 0 : 1, fabs(n[0]) > 0.5 ? 1 : 0, 0};
      t1[0] = a[1] * n[2] - a[2] * n[1], t1[1] = a[2] * n[0] - a[0] * n[2],
      t1[2] = a[0] * n[1] - a[1] * n[0];
      double l = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
      for (int i = 0; i < 3; ++i) t1[i] /= l;
      t2[0] = n[1] * t1[2] - n[2] * t1[1], t2[1] = n[2] * t1[0] - n[0] * t1[2],
      t2[2] = n[0] * t1[1] - n[1] * t1[0];
      for (int k = 0; k < 4096; ++k, ++rays) {
        double u1 = urand(&seed), u2 = urand(&seed), s = sqrt(u1), ph = 2 * PI * u2;
        double lx = s * cos(ph), ly = s * sin(ph), lz = sqrt(fmax(0, 1 - u1)), dd[3], y[3];
        for (int i = 0; i < 3; ++i) dd[i] = lx * t1[i] + ly * t2[i] + lz * n[i];
        if (dd[1] > 0 && x[1] < 0.99) { /* the emitter's front, at y = 0.99 */
          double te = (0.99 - x[1]) / dd[1];
          if (fabs(x[0] + te * dd[0]) <= EMIT_HALF && fabs(x[2] + te * dd[2]) <= EMIT_HALF)
            continue;
        }
        int g = box_face(x, dd, y);
        if (g < 0) g = R_BACK; /* the front wall (z = 1): same geometry */
        int ax = (g == R_LEFT || g == R_RIGHT) ? 0 : (g == R_FLOOR || g == R_CEIL ? 1 : 2);
        double e1 = INFINITY, e2 = INFINITY;
        for (int i = 0; i < 3; ++i) {
          if (i == ax) continue;
          double di = 1 - fabs(y[i]);
          if (di < e1) e2 = e1, e1 = di;
          else if (di < e2) e2 = di;
        }
        if (g == R_CEIL) {
          double de = emit_dist(y);
          if (de < e1) e2 = e1, e1 = de;
          else if (de < e2) e2 = de;
        }
        sum += e2 < R ? 0.75 : edge_err(e1 / R);
      }
    }
  return sum / rays + 5 * 0.75 / sqrt((double)rays);
}

static void test_consistency_regions_pm_sppm_vs_pt(void **state) {
  /* The bias bounds, relative to pt's region mean (applied to the whole radiance, though
   * only its photon part is biased: conservative):
   *  - pm (final gather; precompute off, integrator.precompute=false in every
   *    render here): the gather ray's hit y reads the
   *    global map's k-nearest estimate k dPhi/(pi r_k^2), or sum/(pi R^2) when fewer than k
   *    lie within max_radius R. Under a locally uniform Poisson process of density rho,
   *    E[1/(pi r_k^2)] = rho/(k-1): bias 1/(k-1) (the capped sum is unbiased). Where the
   *    ball meets an edge the planes' area in it is not pi r^2: edge_err, its mean over the
   *    gather rays' ends, band_error (the rays weighted alike: the band points, corners and
   *    the ceiling by the emitter, are darker than the mean, so weighting by radiance would
   *    lower it). The field's curvature inside a face (R^2/8 |lap E|/E, below) is < 1e-3.
   *  - sppm: its visible points are the region's pixels, >= REG_MARGIN = 0.2 m from any
   *    edge and from the emitter, farther than its radius (<= initial_radius R0 = 0.02 m,
   *    checked); a disk's estimate of a smooth field is biased by R^2/8 |lap E|/E to second
   *    order, and for the light of a surface at distance >= d, |lap E|/E <= 6/d^2 (under a
   *    point source over a plane, the largest value): R0^2/8 * 6/0.2^2 = 7.5e-3 (0.025 m:
   *    1.2e-2). */
  wl_cl *cl = wl_test_cl(state);
  const char *file = "tests/scenes/cons_box.json";
  char wset[32], hset[32], seedset[48];
  snprintf(wset, sizeof wset, "film.width=%d", CONS_W);
  snprintf(hset, sizeof hset, "film.height=%d", CONS_W);
  const char *kind[3][3] = {{"integrator.type=pt", CONS_SETS_PT, "integrator.precompute=false"},
                            {"integrator.type=pm", CONS_SETS_PM, "integrator.precompute=false"},
                            {"integrator.type=sppm", CONS_SETS_SPPM, "integrator.precompute=false"}};
  static double m[3][CONS_SEEDS][NREG][3];
  int *reg = NULL, cnt[NREG], npix = CONS_W * CONS_W;
  cam_d cam;
  double max_r = 0, r0 = 0;
  int k = 0;
  for (int it = 0; it < 3; ++it)
    for (int s = 0; s < CONS_SEEDS; ++s) {
      snprintf(seedset, sizeof seedset, "integrator.seed=%d", 101 + 37 * s);
      const char *sets[6] = {kind[it][0], kind[it][1], kind[it][2], wset, hset, seedset};
      wl_scene sc;
      wl_render_stats st;
      float *rgb = render_file(cl, file, sets, 6, &sc, &st);
      if (!reg) {
        cam = cam_of(&sc);
        reg = malloc(sizeof *reg * npix);
        for (int py = 0; py < CONS_W; ++py)
          for (int px = 0; px < CONS_W; ++px)
            reg[py * CONS_W + px] = pixel_region(&cam, CONS_W, CONS_W, px, py);
      }
      if (it == 1) max_r = st.max_radius, k = sc.pm.k;
      if (it == 2) r0 = st.sppm_radius0;
      region_means(rgb, reg, npix, m[it][s], cnt);
      free(rgb);
      wl_scene_free(&sc);
    }
  for (int r = 0; r < NREG; ++r) {
    print_message("region %s: %d pixels\n", REG_NAME[r], cnt[r]);
    assert_true(cnt[r] >= 8);
  }
  double p_each = ALPHA / (NREG * 3); /* per integrator: regions x channels */
  print_message("%d seeds; pm: k %d, max_radius %.4f m; sppm: initial radius %.4f m\n",
                CONS_SEEDS, k, max_r, r0);
  assert_true(r0 > 0 && r0 <= 0.025); /* the sppm bound assumes R0 <= 0.025 */
  for (int it = 1; it < 3; ++it) {
    double worst = 0;
    for (int r = 0; r < NREG; ++r) {
      double bias = it == 1 ? 1.0 / (k - 1) + band_error(&cam, CONS_W, CONS_W, reg, r, max_r) + 1e-3
                            : 0.025 * 0.025 / 8 * 6 / (REG_MARGIN * REG_MARGIN);
      for (int c = 0; c < 3; ++c) {
        double xa[CONS_SEEDS], xb[CONS_SEEDS], ma, va, mb, vb;
        for (int s = 0; s < CONS_SEEDS; ++s) xa[s] = m[it][s][r][c], xb[s] = m[0][s][r][c];
        st_mean_var(xa, CONS_SEEDS, &ma, &va);
        st_mean_var(xb, CONS_SEEDS, &mb, &vb);
        double ea = va / CONS_SEEDS, eb = vb / CONS_SEEDS, sd = sqrt(ea + eb);
        double nu = st_welch_nu(ea, eb, CONS_SEEDS, CONS_SEEDS);
        double t = st_t_quantile(p_each, nu), tol = t * sd + bias * mb;
        double z = (ma - mb) / sd;
        if (fabs(z) > fabs(worst)) worst = z;
        print_message("%-4s %-7s ch %d: %.5f vs pt %.5f (diff %+.2f %%, sd %.5f, nu %.1f, "
                      "t %.2f, bias bound %.2f %%, tol %.2f %%)%s\n",
                      it == 1 ? "pm" : "sppm", REG_NAME[r], c, ma, mb, 100 * (ma / mb - 1), sd,
                      nu, t, 100 * bias, 100 * tol / mb, fabs(ma - mb) <= tol ? "" : "  FAIL");
        assert_true(fabs(ma - mb) <= tol);
      }
    }
    print_message("%s: worst difference %.2f sd\n", it == 1 ? "pm" : "sppm", worst);
  }
  free(reg);
}

#ifndef CONS_LONG /* the long file runs the region test (and its own) only */
/* ---------------------------------------------------------------- Poisson variance */

/* Variance of the mean over n pixels of an estimate S(q) = sum over the photons p within
 * distance a (in the plane) of q of phi / area, the photons a Poisson process of density
 * rho over the plane, and each q_i uniform over pixel i's footprint, given as NS x NS
 * sub-sample points fp[i][...] (x, z). By the law of total variance:
 *   Var = (phi / area)^2 rho integral E[c(y)^2] dy / n^2  +  sum_i Var(Sbar(q_i)) / n^2,
 * with c(y) = #{i : |q_i - y| < a} (independent Bernoulli p_i(y): E c^2 = sum p(1 - p) +
 * (sum p)^2) and Sbar the mean field (mean_field, may be NULL for a constant field). The
 * integral runs over a grid of step `step` covering every footprint widened by a, where
 * x < xmax (the photons' half-plane; INFINITY: all). Photons traced from a stratified sequence
 * (photon_trace.cl) are spread more evenly than Poisson's: this is then an upper bound. */
#define NS 4
static double poisson_var(const double (*fp)[NS * NS][2], int n, double a, double rho,
                          double phi, double area, double (*mean_field)(double x, void *u),
                          void *u, double step, double xmax) {
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < NS * NS; ++j)
      for (int d = 0; d < 2; ++d)
        lo[d] = fmin(lo[d], fp[i][j][d] - a), hi[d] = fmax(hi[d], fp[i][j][d] + a);
  int nx = (int)ceil((hi[0] - lo[0]) / step), nz = (int)ceil((hi[1] - lo[1]) / step);
  double (*bb)[4] = malloc(sizeof *bb * n); /* each footprint's box widened by a */
  for (int i = 0; i < n; ++i) {
    bb[i][0] = bb[i][2] = INFINITY, bb[i][1] = bb[i][3] = -INFINITY;
    for (int j = 0; j < NS * NS; ++j) {
      bb[i][0] = fmin(bb[i][0], fp[i][j][0] - a), bb[i][1] = fmax(bb[i][1], fp[i][j][0] + a);
      bb[i][2] = fmin(bb[i][2], fp[i][j][1] - a), bb[i][3] = fmax(bb[i][3], fp[i][j][1] + a);
    }
  }
  double integral = 0;
  for (int iz = 0; iz < nz; ++iz)
    for (int ix = 0; ix < nx; ++ix) {
      double y[2] = {lo[0] + (ix + 0.5) * step, lo[1] + (iz + 0.5) * step}, sp = 0, spq = 0;
      if (y[0] >= xmax) continue; /* no photons there */
      for (int i = 0; i < n; ++i) {
        if (y[0] < bb[i][0] || y[0] > bb[i][1] || y[1] < bb[i][2] || y[1] > bb[i][3]) continue;
        int in = 0;
        for (int j = 0; j < NS * NS; ++j) {
          double dx = fp[i][j][0] - y[0], dz = fp[i][j][1] - y[1];
          in += dx * dx + dz * dz < a * a;
        }
        double p = (double)in / (NS * NS);
        sp += p, spq += p * (1 - p);
      }
      integral += (spq + sp * sp) * step * step;
    }
  free(bb);
  double v = (phi / area) * (phi / area) * rho * integral / ((double)n * n);
  if (mean_field)
    for (int i = 0; i < n; ++i) {
      double s = 0, s2 = 0;
      for (int j = 0; j < NS * NS; ++j) {
        double f = mean_field(fp[i][j][0], u);
        s += f, s2 += f * f;
      }
      s /= NS * NS, s2 /= NS * NS;
      v += fmax(0, s2 - s * s) / ((double)n * n);
    }
  return v;
}

/* Fresnel transmittance of unpolarised light from air into water at normal incidence. */
static double fresnel_t0(double n) { return 1 - ((n - 1) / (n + 1)) * ((n - 1) / (n + 1)); }

/* Area of the disk of radius R about (x, .) on the side x' < 0. */
static double disk_left(double x, double R) {
  if (x >= R) return 0;
  if (x <= -R) return PI * R * R;
  double s = fabs(x), seg = R * R * acos(s / R) - s * sqrt(R * R - s * s);
  return x >= 0 ? seg : PI * R * R - seg;
}

/* ---------------------------------------------------------------- 2. max_radius */

typedef struct {
  double R, L0; /* cap; radiance of the fully lit floor, rho/pi E T0 */
} cap_field;

static double cap_mean(double x, void *u) {
  const cap_field *f = u;
  return f->L0 * disk_left(x, f->R) / (PI * f->R * f->R);
}

static void test_consistency_max_radius_cuts_estimates(void **state) {
  /* cons_cap.json: sun overhead (E = 1), flat water (1.33) over x < 0 at y = 1, a black roof
   * over x > 0, floor of albedo 0.5 at y = 0 seen from y = 0.9 straight down, 40 x 200 px over
   * x in +-0.1 m and z in +-0.5 m. Caustic photons only (max_depth 2, no final gather, no precompute):
   * the floor's photons carry E T0 per m^2 over x < 0 (T0 the Fresnel transmittance at normal
   * incidence, the refracted light stays vertical) at about 16000 per m^2, so a disk of R =
   * 0.05 m holds about 125 photons, never k = 256: every estimate is sum / (pi R^2) within R
   * (a Poisson sum: no k-NN bias), L(x) = rho/pi E T0 A(x)/(pi R^2). Checked: (a) every pixel
   * whose footprint lies beyond x = R (plus 1e-4 m) is exactly 0; (b) the mean of each column
   * of 200 px against the closed form averaged over the footprints,
   * within z * sd, sd from poisson_var, z the normal quantile at ALPHA / bands (two-sided). */
  wl_cl *cl = wl_test_cl(state);
  const double R = 0.05;
  char rset[64];
  snprintf(rset, sizeof rset, "integrator.max_radius=%g", R);
  const char *sets[] = {rset};
  wl_scene sc;
  wl_render_stats st;
  float *rgb = render_file(cl, "tests/scenes/cons_cap.json", sets, 1, &sc, &st);
  int w = sc.width, h = sc.height;
  cam_d cam = cam_of(&sc);
  assert_true(fabs(st.max_radius - R) < 1e-12);
  assert_true(sc.pm.k == 256 && sc.spp == 1);
  cap_field f = {R, 0.5 / PI * 1.0 * fresnel_t0(1.33)};
  /* photons: all on the floor under the water, x in [-4, 0], z in [-4, 4] */
  double rho = (double)st.photons_stored[1] / 32.0, phi = 1.0 * fresnel_t0(1.33) / rho;
  /* P(more than k = 256 within R) for Poisson(rho pi R^2 ~ 125): below 1e-20 */
  print_message("max_radius %.3f m: %llu floor photons, %.0f per m^2, %.1f within R\n",
                st.max_radius, (unsigned long long)st.photons_stored[1], rho, rho * PI * R * R);
  assert_true(rho * PI * R * R < 140); /* far below k: the cap always binds */
  /* footprints (x, z) of every pixel */
  double (*fp)[NS * NS][2] = malloc(sizeof *fp * w * h);
  for (int py = 0; py < h; ++py)
    for (int px = 0; px < w; ++px)
      for (int j = 0; j < NS; ++j)
        for (int i = 0; i < NS; ++i)
          floor_point(&cam, w, h, px + (i + 0.5) / NS, py + (j + 0.5) / NS, 0.0,
                      fp[py * w + px][j * NS + i]);
  /* (a) exact zeros beyond R */
  int zeros = 0;
  for (int p = 0; p < w * h; ++p) {
    double xmin = INFINITY;
    for (int j = 0; j < NS * NS; ++j) xmin = fmin(xmin, fp[p][j][0]);
    /* the footprint's true extent: the sub-samples sit 1/8 px inside its edges */
    if (xmin - 0.3 / w > R + 1e-4) {
      ++zeros;
      for (int c = 0; c < 3; ++c)
        if (rgb[3 * p + c] != 0) {
          print_error("pixel %d (x >= %.4f): %g, expected 0 beyond R\n", p, xmin, rgb[3 * p + c]);
          fail();
        }
    }
  }
  print_message("%d pixels beyond R, all exactly 0\n", zeros);
  assert_true(zeros >= 4 * h);
  /* (b) bands of 1 column (the camera looks straight down: the floor maps affinely) */
  int nb = w;
  double z = st_t_quantile(ALPHA / nb, INFINITY), worst = 0;
  double (*bfp)[NS * NS][2] = malloc(sizeof *bfp * h);
  for (int b = 0; b < nb; ++b) {
    int n = 0;
    double mean[3] = {0, 0, 0}, expect = 0;
    for (int py = 0; py < h; ++py)
      for (int px = b; px < b + 1; ++px) {
        int p = py * w + px;
        memcpy(bfp[n++], fp[p], sizeof fp[p]);
        for (int c = 0; c < 3; ++c) mean[c] += rgb[3 * p + c];
        for (int j = 0; j < NS * NS; ++j) expect += cap_mean(fp[p][j][0], &f) / (NS * NS);
      }
    expect /= n;
    double sd = sqrt(poisson_var((const double(*)[NS * NS][2])bfp, n, R, rho, phi, PI * R * R,
                                 cap_mean, &f, R / 25, 0.0) *
                     (0.5 / PI) * (0.5 / PI));
    double x0 = 0.5 * (bfp[0][0][0] + bfp[n - 1][NS * NS - 1][0]);
    for (int c = 0; c < 3; ++c) {
      mean[c] /= n;
      if (sd > 0 && fabs(mean[c] - expect) / sd > fabs(worst)) worst = (mean[c] - expect) / sd;
      if (c == 0 && (b % 3 == 0 || fabs(mean[c] - expect) > z * sd + 1e-7))
        print_message("band at x = %+.4f: %.5f, closed form %.5f +- %.5f (z %.2f)\n", x0,
                      mean[c], expect, sd, z);
      assert_true(fabs(mean[c] - expect) <= z * sd + 1e-7 * f.L0);
    }
  }
  print_message("max_radius profile: worst %.2f sd over %d bands (bound %.2f)\n", worst, nb, z);
  free(bfp);
  free(fp);
  free(rgb);
  wl_scene_free(&sc);
}

/* ---------------------------------------------------------------- 3. ellipsoid */

static void test_consistency_ellipsoid_keeps_shelf_out(void **state) {
  /* cons_shelf.json: sun overhead (E = 1) through flat water (1.33) at y = 2 onto a shelf
   * (albedo 0.5, facing up) at y = h = 0.6 over the whole floor; the floor (albedo 0.5) at
   * y = 0 is dark (the shelf blocks NEE and photons), seen from y = 0.3 straight down. Only
   * caustic photons (max_depth 2): they lie on the shelf, E T0 per m^2, and arrived going
   * down, so the floor's side test passes them; max_radius R = 1, k = 256. A floor query at
   * q takes the shelf photons with s^2 + h^2/(1-e)^2 <= R^2 (s their distance from q in the
   * plane): a disk of radius a = sqrt(R^2 - h^2/(1-e)^2), so the floor reads
   * rho/pi E T0 a^2/R^2 (a Poisson sum over pi R^2, about 100 per m^2 * pi a^2 photons, far
   * below k). e = 0.25: a = 0.6, 0.36 of the shelf's estimate; e = 0.5: (1-e) R = 0.5 < h,
   * exactly 0. The image mean over 4 seeds within z sd (poisson_var, an upper bound). */
  wl_cl *cl = wl_test_cl(state);
  const double R = 1.0, hs = 0.6, T0 = fresnel_t0(1.33);
  const double es[2] = {0.25, 0.5};
  enum { SEEDS = 4 };
  double z = st_t_quantile(ALPHA / 2, INFINITY);
  for (int ie = 0; ie < 2; ++ie) {
    double e = es[ie], a2 = fmax(0, R * R - hs * hs / ((1 - e) * (1 - e)));
    double expect = 0.5 / PI * T0 * a2 / (R * R), sum = 0, var = 0;
    long npix_all = 0;
    for (int s = 0; s < SEEDS; ++s) {
      char eset[64], sset[64];
      snprintf(eset, sizeof eset, "integrator.ellipsoid=%g", e);
      snprintf(sset, sizeof sset, "integrator.seed=%d", 11 + s);
      const char *sets[] = {eset, sset};
      wl_scene sc;
      wl_render_stats st;
      float *rgb = render_file(cl, "tests/scenes/cons_shelf.json", sets, 2, &sc, &st);
      int w = sc.width, h = sc.height, n = w * h;
      assert_true(fabs(st.max_radius - R) < 1e-12 && sc.pm.k == 256 && sc.spp == 1);
      cam_d cam = cam_of(&sc);
      double (*fp)[NS * NS][2] = malloc(sizeof *fp * n);
      for (int py = 0; py < h; ++py)
        for (int px = 0; px < w; ++px)
          for (int j = 0; j < NS; ++j)
            for (int i = 0; i < NS; ++i)
              floor_point(&cam, w, h, px + (i + 0.5) / NS, py + (j + 0.5) / NS, 0.0,
                          fp[py * w + px][j * NS + i]);
      double rho = (double)st.photons_stored[1] / 64.0, phi = T0 / rho, m = 0;
      for (int p = 0; p < n; ++p) m += rgb[3 * p];
      for (int p = 0; p < n; ++p)
        for (int c = 1; c < 3; ++c) assert_true(rgb[3 * p + c] == rgb[3 * p]); /* grey */
      if (a2 == 0)
        for (int p = 0; p < n; ++p)
          if (rgb[3 * p] != 0) {
            print_error("e = %g: pixel %d reads %g, expected exactly 0 ((1-e) R < h)\n", e, p,
                        rgb[3 * p]);
            fail();
          }
      sum += m / n;
      if (a2 > 0)
        var += poisson_var((const double(*)[NS * NS][2])fp, n, sqrt(a2), rho, phi, PI * R * R,
                           NULL, NULL, 0.02, INFINITY) *
               (0.5 / PI) * (0.5 / PI);
      if (s == 0)
        print_message("e = %.2f: %llu shelf photons (%.0f per m^2, %.0f in the disk a)\n", e,
                      (unsigned long long)st.photons_stored[1], rho, rho * PI * a2);
      assert_true(rho * PI * a2 < 160); /* far below k = 256 */
      npix_all += n;
      free(fp);
      free(rgb);
      wl_scene_free(&sc);
    }
    double mean = sum / SEEDS, sd = sqrt(var) / SEEDS;
    print_message("ellipsoid %.2f: floor %.5f, closed form %.5f +- %.5f (%+.2f sd, bound %.2f)\n",
                  e, mean, expect, sd, sd > 0 ? (mean - expect) / sd : 0.0, z);
    if (a2 == 0) assert_true(mean == 0);
    else assert_true(fabs(mean - expect) <= z * sd);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_consistency_regions_pm_sppm_vs_pt),
      cmocka_unit_test(test_consistency_max_radius_cuts_estimates),
      cmocka_unit_test(test_consistency_ellipsoid_keeps_shelf_out),
  };
  return cmocka_run_group_tests(tests, wl_test_cl_setup, wl_test_cl_teardown);
}
#endif
