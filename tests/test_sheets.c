/* test_sheets.c: the sheets (host/sheets.c) and the shadow-ray test that uses them
 * (kernels/shared/sheets.h through kernels/tests/sheets_test.cl).
 *
 *  - Every segment the device test calls occluded is checked by brute force: a
 *    segment-triangle test in double over every triangle must find a crossing. Meshes: a
 *    wavy grid with choppy folds (some cells' projections flipped, checked), the same grid
 *    with a square hole and with a slot cut in from one edge, a floor quad. The test must
 *    also decide a fair share of the segments (it is not vacuous): the fractions below are
 *    a quarter of what the geometry gives.
 *  - Meshes that are no sheet: a vertical wall and a closed cube (found: 0).
 *  - Renders: the tiny pool in pt and in pm with and without the test give bit-identical
 *    images, with fewer shadow rays traced with it.
 * Seeds are fixed.
 */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sheets.h"

#define SEGMENTS 20000
#define BARY_SLACK 1e-9 /* a crossing on an edge or vertex counts (the sheet's own edges) */

typedef struct {
  wl_f4 *pos;
  wl_tri *tris;
  size_t nv, nt;
} mesh;

static void mesh_alloc(mesh *m, size_t nv, size_t nt) {
  m->pos = calloc(nv, sizeof *m->pos);
  m->tris = calloc(nt, sizeof *m->tris);
  m->nv = m->nt = 0;
  assert_non_null(m->pos);
  assert_non_null(m->tris);
}

static void mesh_free(mesh *m) {
  free(m->pos);
  free(m->tris);
}

static wl_u32 mesh_v(mesh *m, double x, double y, double z) {
  wl_f4 *p = &m->pos[m->nv];
  p->s[0] = (float)x, p->s[1] = (float)y, p->s[2] = (float)z, p->s[3] = 0;
  return (wl_u32)m->nv++;
}

static void mesh_t(mesh *m, wl_u32 a, wl_u32 b, wl_u32 c) {
  wl_tri *t = &m->tris[m->nt++];
  t->v0 = a, t->v1 = b, t->v2 = c, t->mat = 0;
}

enum { CUT_NONE, CUT_HOLE, CUT_SLOT };

/* Whether lattice cell (i, j) of an n x n cell grid is cut away. */
static int cell_cut(int cut, int n, int i, int j) {
  if (cut == CUT_HOLE) return i >= 3 * n / 8 && i < 5 * n / 8 && j >= 3 * n / 8 && j < 5 * n / 8;
  if (cut == CUT_SLOT) return i < n / 2 && j >= 7 * n / 16 && j < 9 * n / 16;
  return 0;
}

/* An n x n cell grid over [-2, 2]^2 at y = 0 with sine waves of amplitude amp and a choppy
 * horizontal displacement of strength chop (folds where chop * 3.1 > 1); *folds counts the
 * cells whose projected orientation flipped. */
static void wavy_grid(mesh *m, int n, double amp, double chop, int cut, int *folds) {
  mesh_alloc(m, (size_t)(n + 1) * (n + 1), 2 * (size_t)n * n);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = -2 + 4.0 * i / n, z = -2 + 4.0 * j / n;
      double y = amp * (sin(3.1 * x + 1) * cos(2.3 * z) + 0.5 * sin(1.7 * x - 2.9 * z));
      mesh_v(m, x + chop * cos(3.1 * x + 1) * cos(2.3 * z), y, z + 0.5 * chop * sin(2.9 * z - x));
    }
  *folds = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if (cell_cut(cut, n, i, j)) continue;
      wl_u32 v00 = (wl_u32)(j * (n + 1) + i), v01 = v00 + (wl_u32)(n + 1);
      mesh_t(m, v00, v01, v00 + 1);
      mesh_t(m, v00 + 1, v01, v01 + 1);
      const float *a = m->pos[v00].s, *b = m->pos[v00 + 1].s, *c = m->pos[v01].s;
      double cr = (b[0] - a[0]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[0] - a[0]);
      *folds += cr <= 0;
    }
}

/* Whether segment o + t d, 0 <= t <= tmax, meets triangle t (Moeller-Trumbore in double;
 * barycentric slack BARY_SLACK so that a crossing on a shared edge counts). */
static int seg_hits_tri(const mesh *m, const wl_tri *t, const double o[3], const double d[3],
                        double tmax) {
  double p0[3], e1[3], e2[3], pv[3], tv[3], qv[3];
  for (int k = 0; k < 3; ++k) {
    p0[k] = m->pos[t->v0].s[k];
    e1[k] = m->pos[t->v1].s[k] - p0[k];
    e2[k] = m->pos[t->v2].s[k] - p0[k];
  }
  pv[0] = d[1] * e2[2] - d[2] * e2[1], pv[1] = d[2] * e2[0] - d[0] * e2[2];
  pv[2] = d[0] * e2[1] - d[1] * e2[0];
  double det = e1[0] * pv[0] + e1[1] * pv[1] + e1[2] * pv[2];
  if (det == 0) return 0;
  for (int k = 0; k < 3; ++k) tv[k] = o[k] - p0[k];
  double u = (tv[0] * pv[0] + tv[1] * pv[1] + tv[2] * pv[2]) / det;
  qv[0] = tv[1] * e1[2] - tv[2] * e1[1], qv[1] = tv[2] * e1[0] - tv[0] * e1[2];
  qv[2] = tv[0] * e1[1] - tv[1] * e1[0];
  double v = (d[0] * qv[0] + d[1] * qv[1] + d[2] * qv[2]) / det;
  double tt = (e2[0] * qv[0] + e2[1] * qv[1] + e2[2] * qv[2]) / det;
  return u >= -BARY_SLACK && v >= -BARY_SLACK && u + v <= 1 + BARY_SLACK && tt >= 0 &&
         tt <= tmax;
}

static int seg_hits_mesh(const mesh *m, const wl_ray *r) {
  double o[3], d[3];
  for (int k = 0; k < 3; ++k) o[k] = r->org.s[k], d[k] = r->dir.s[k];
  for (size_t i = 0; i < m->nt; ++i)
    if (seg_hits_tri(m, &m->tris[i], o, d, r->dir.s[3])) return 1;
  return 0;
}

static double urand(unsigned *s) {
  *s = *s * 1664525u + 1013904223u;
  return (*s >> 8) * (1.0 / 16777216.0);
}

/* Random segments between a point below y = -ybox and one above y = +ybox (either way
 * round), x and z in [-2.6, 2.6]; one in four a ray of infinite tmax (a sun's). */
static void random_segments(wl_ray *r, size_t n, double ybox, unsigned seed) {
  for (size_t i = 0; i < n; ++i) {
    double a[3] = {-2.6 + 5.2 * urand(&seed), -ybox - 1.0 * urand(&seed), -2.6 + 5.2 * urand(&seed)};
    double b[3] = {-2.6 + 5.2 * urand(&seed), ybox + 1.0 * urand(&seed), -2.6 + 5.2 * urand(&seed)};
    if (urand(&seed) < 0.5)
      for (int k = 0; k < 3; ++k) {
        double t = a[k];
        a[k] = b[k], b[k] = t;
      }
    double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; ++k) r[i].org.s[k] = (float)a[k], r[i].dir.s[k] = (float)(d[k] / len);
    r[i].org.s[3] = 0;
    r[i].dir.s[3] = urand(&seed) < 0.25 ? INFINITY : (float)len;
  }
}

/* Runs the device test on n segments against the sheets found in m; returns how many it
 * called occluded, each checked by brute force. */
static size_t check_claims(wl_cl *cl, const mesh *m, const wl_ray *rays, size_t n, int *found) {
  wl_frame_params fp;
  memset(&fp, 0, sizeof fp);
  *found = wl_find_sheets(m->pos, m->nv, m->tris, m->nt, fp.sheet_lo, fp.sheet_hi, WL_MAX_SHEETS);
  fp.num_sheets = (wl_u32)*found;
  cl_kernel k = wl_test_kernel(cl, "tests/sheets_test.cl", "sheets_occlude");
  cl_mem bf = wl_test_buffer(cl, sizeof fp, &fp), br = wl_test_buffer(cl, n * sizeof *rays, rays);
  cl_mem bo = wl_test_buffer(cl, n * sizeof(cl_int), NULL);
  cl_uint nn = (cl_uint)n;
  assert_int_equal(wl_cl_args(k, 4, WL_ARG(bf), WL_ARG(br), WL_ARG(bo), WL_ARG(nn)), CL_SUCCESS);
  wl_test_run(cl, k, n);
  cl_int *occ = malloc(n * sizeof *occ);
  assert_non_null(occ);
  wl_test_read(cl, bo, n * sizeof *occ, occ);
  size_t claimed = 0, wrong = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!occ[i]) continue;
    ++claimed;
    if (!seg_hits_mesh(m, &rays[i])) {
      if (wrong++ < 3)
        print_error("claimed occluded, no crossing: org (%g %g %g) dir (%g %g %g) tmax %g\n",
                    rays[i].org.s[0], rays[i].org.s[1], rays[i].org.s[2], rays[i].dir.s[0],
                    rays[i].dir.s[1], rays[i].dir.s[2], rays[i].dir.s[3]);
    }
  }
  free(occ);
  clReleaseMemObject(bf);
  clReleaseMemObject(br);
  clReleaseMemObject(bo);
  clReleaseKernel(k);
  assert_int_equal(wrong, 0);
  return claimed;
}

static void grid_case(void **state, int cut, double min_share, int want_sheets) {
  mesh m;
  int folds, found;
  wavy_grid(&m, 32, 0.3, 0.4, cut, &folds);
  assert_true(folds > 0); /* the choppy folds are there */
  wl_ray *rays = malloc(SEGMENTS * sizeof *rays);
  assert_non_null(rays);
  random_segments(rays, SEGMENTS, 0.5, 7u + (unsigned)cut);
  size_t claimed = check_claims(wl_test_cl(state), &m, rays, SEGMENTS, &found);
  print_message("cut %d: %d sheet(s), %d folded cells, %zu of %d segments decided\n", cut,
                found, folds, claimed, SEGMENTS);
  if (want_sheets >= 0) assert_int_equal(found, want_sheets);
  assert_true((double)claimed >= min_share * SEGMENTS);
  free(rays);
  mesh_free(&m);
}

/* About 60 % of these segments cross the box's bottom and top inside its rectangle (12061
 * of 20000 when written): ask for a quarter of that. */
static void test_sheet_wavy_folded(void **state) { grid_case(state, CUT_NONE, 0.6 / 4, 1); }

/* A hole: the sheet may keep a rectangle that avoids it, or none; no claim may go through. */
static void test_sheet_with_hole(void **state) { grid_case(state, CUT_HOLE, 0.0, -1); }

static void test_sheet_with_slot(void **state) { grid_case(state, CUT_SLOT, 0.0, -1); }

/* Vertical segments through the hole's middle: never decided (no crossing there). */
static void test_sheet_hole_not_claimed(void **state) {
  mesh m;
  int folds, found;
  wavy_grid(&m, 32, 0.3, 0.0, CUT_HOLE, &folds);
  wl_ray rays[64];
  for (int i = 0; i < 64; ++i) {
    rays[i].org = (wl_f4){{(float)(-0.3 + 0.6 * (i % 8) / 7), -1.5f,
                           (float)(-0.3 + 0.6 * (i / 8) / 7), 0}};
    rays[i].dir = (wl_f4){{0, 1, 0, 3.0f}};
  }
  assert_int_equal(check_claims(wl_test_cl(state), &m, rays, 64, &found), 0);
  mesh_free(&m);
}

static void test_floor_quad_is_sheet(void **state) {
  mesh m;
  int found;
  mesh_alloc(&m, 4, 2);
  wl_u32 a = mesh_v(&m, -2, 0, -2), b = mesh_v(&m, -2, 0, 2), c = mesh_v(&m, 2, 0, 2),
         d = mesh_v(&m, 2, 0, -2);
  mesh_t(&m, a, b, c);
  mesh_t(&m, a, c, d);
  wl_ray *rays = malloc(SEGMENTS * sizeof *rays);
  assert_non_null(rays);
  random_segments(rays, SEGMENTS, 0.1, 11u);
  size_t claimed = check_claims(wl_test_cl(state), &m, rays, SEGMENTS, &found);
  assert_int_equal(found, 1);
  assert_true(claimed >= SEGMENTS / 8);
  free(rays);
  mesh_free(&m);
}

static void test_not_sheets(void **state) {
  (void)state;
  mesh m;
  wl_f4 lo[WL_MAX_SHEETS], hi[WL_MAX_SHEETS];
  mesh_alloc(&m, 8, 12);
  wl_u32 a = mesh_v(&m, -2, 0, 0), b = mesh_v(&m, -2, 2, 0), c = mesh_v(&m, 2, 2, 0),
         d = mesh_v(&m, 2, 0, 0);
  mesh_t(&m, a, b, c);
  mesh_t(&m, a, c, d);
  assert_int_equal(wl_find_sheets(m.pos, m.nv, m.tris, m.nt, lo, hi, WL_MAX_SHEETS), 0);
  mesh_free(&m);
  /* a closed cube: no boundary, nothing for a segment to link */
  mesh_alloc(&m, 8, 12);
  for (int i = 0; i < 8; ++i) mesh_v(&m, i & 1, (i >> 1) & 1, (i >> 2) & 1);
  static const int f[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                              {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (int k = 0; k < 6; ++k) {
    mesh_t(&m, (wl_u32)f[k][0], (wl_u32)f[k][1], (wl_u32)f[k][2]);
    mesh_t(&m, (wl_u32)f[k][0], (wl_u32)f[k][2], (wl_u32)f[k][3]);
  }
  assert_int_equal(wl_find_sheets(m.pos, m.nv, m.tris, m.nt, lo, hi, WL_MAX_SHEETS), 0);
  mesh_free(&m);
}

/* A scene rendered with and without the test: the same image to the bit. */
static void same_image(void **state, const char *path, const char *const *sets, int nsets) {
  wl_cl *cl = wl_test_cl(state);
  wl_scene sc;
  char err[1024];
  float *img[2] = {NULL, NULL};
  wl_render_stats st[2];
  size_t n = 0, differ = 0;
  for (int k = 0; k < 2; ++k) {
    int rc = wl_scene_load(path, sets, nsets, &sc, err, sizeof err);
    if (rc) print_error("scene %s: %s\n", path, err);
    assert_int_equal(rc, 0);
    wl_render_opts o = {0};
    o.no_sheets = k;
    assert_int_equal(wl_render(cl, &sc, &o, &img[k], &st[k]), CL_SUCCESS);
    n = (size_t)sc.width * sc.height * 3;
    wl_scene_free(&sc);
  }
  for (size_t i = 0; i < n; ++i) differ += memcmp(&img[0][i], &img[1][i], sizeof(float)) != 0;
  print_message("%s: %zu of %zu values differ; shadow rays traced %llu with the test, %llu "
                "without\n", path, differ, n, (unsigned long long)st[0].rays_shadow,
                (unsigned long long)st[1].rays_shadow);
  assert_int_equal(differ, 0);
  assert_true(st[0].rays_shadow < st[1].rays_shadow);
  free(img[0]);
  free(img[1]);
}

static void test_render_pool_identical(void **state) {
  same_image(state, "scenes/tiny_pool.json", NULL, 0);
}

static void test_render_pool_pm_identical(void **state) {
  static const char *const sets[] = {"integrator.type=pm", "film.spp=4",
                                     "integrator.global_photons=20000",
                                     "integrator.caustic_photons=100000"};
  same_image(state, "scenes/tiny_pool.json", sets, 4);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sheet_wavy_folded),      cmocka_unit_test(test_sheet_with_hole),
      cmocka_unit_test(test_sheet_with_slot),        cmocka_unit_test(test_sheet_hole_not_claimed),
      cmocka_unit_test(test_floor_quad_is_sheet),    cmocka_unit_test(test_not_sheets),
      cmocka_unit_test(test_render_pool_identical),  cmocka_unit_test(test_render_pool_pm_identical),
  };
  return cmocka_run_group_tests(tests, wl_test_cl_setup, wl_test_cl_teardown);
}
