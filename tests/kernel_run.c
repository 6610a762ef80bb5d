/* kernel_run.c: see kernel_run.h. */
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "features.h"

cl_kernel wl_test_kernel(wl_cl *cl, const char *file, const char *name) {
  wl_features f = {.lambert = 1, .dielectric = 1, .cook_torrance = 1, .seed = 1, .emitter = 1,
                   .area_lights = 1, .sun = 1, .point_lights = 1, .background = 1,
                   .sheets = 1};
  char opts[1024];
  cl_program p = NULL;
  cl_kernel k = NULL;
  assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
  assert_int_equal(wl_cl_program(cl, file, opts, &p), CL_SUCCESS);
  assert_int_equal(wl_cl_kernel(cl, p, name, &k), CL_SUCCESS);
  return k;
}

cl_mem wl_test_buffer(wl_cl *cl, size_t bytes, const void *host) {
  cl_mem b = NULL;
  assert_int_equal(wl_cl_buffer(cl, CL_MEM_READ_WRITE, bytes, host, &b), CL_SUCCESS);
  return b;
}

void wl_test_read(wl_cl *cl, cl_mem b, size_t bytes, void *host) {
  assert_int_equal(clEnqueueReadBuffer(cl->queue, b, CL_TRUE, 0, bytes, host, 0, NULL, NULL),
                   CL_SUCCESS);
}

void wl_test_run(wl_cl *cl, cl_kernel k, size_t n) {
  assert_int_equal(wl_cl_run1d(cl, k, n, 64), CL_SUCCESS);
  assert_int_equal(clFinish(cl->queue), CL_SUCCESS);
}

void wl_test_bsdf_sample(wl_cl *cl, const wl_material *m, const float wo[3], int importance,
                         cl_uint n, cl_uint seed, wl_test_samples *s) {
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_bsdf_sample");
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m);
  cl_mem b1 = wl_test_buffer(cl, n * sizeof(cl_float4), NULL);
  cl_mem b2 = wl_test_buffer(cl, n * sizeof(cl_float4), NULL);
  cl_mem b3 = wl_test_buffer(cl, n * sizeof(cl_float4), NULL);
  cl_float4 nrm = {{0, 0, 1, 0}}, w = {{wo[0], wo[1], wo[2], 0}};
  cl_uint imp = (cl_uint)importance;
  assert_int_equal(wl_cl_args(k, 9, WL_ARG(bm), WL_ARG(nrm), WL_ARG(w), WL_ARG(n), WL_ARG(seed),
                              WL_ARG(imp), WL_ARG(b1), WL_ARG(b2), WL_ARG(b3)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, b1, n * sizeof(cl_float4), s->wi);
  wl_test_read(cl, b2, n * sizeof(cl_float4), s->wt);
  wl_test_read(cl, b3, n * sizeof(cl_float4), s->ev);
  cl_mem *bs[4] = {&bm, &b1, &b2, &b3};
  for (int i = 0; i < 4; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(k);
}

float *wl_test_render_file(wl_cl *cl, const char *path, const char *const *sets, int nsets,
                           const wl_render_limits *lim, wl_scene *sc, wl_render_stats *st) {
  char err[1024];
  int rc = wl_scene_load(path, sets, nsets, sc, err, sizeof err);
  if (rc) print_error("scene %s: %s\n", path, err);
  assert_int_equal(rc, 0);
  wl_render_opts o = {0};
  float *rgb = NULL;
  assert_int_equal(wl_render_limited(cl, sc, &o, lim, &rgb, st), CL_SUCCESS);
  assert_non_null(rgb);
  return rgb;
}

float *wl_test_render_json(wl_cl *cl, const char *json, const char *const *sets, int nsets,
                           wl_scene *sc, wl_render_stats *st) {
  char err[1024];
  int rc = wl_scene_load_string(json, "test.json", ".", sets, nsets, sc, err, sizeof err);
  if (rc) print_error("scene: %s\n", err);
  assert_int_equal(rc, 0);
  wl_render_opts o = {0};
  float *rgb = NULL;
  assert_int_equal(wl_render(cl, sc, &o, &rgb, st), CL_SUCCESS);
  assert_non_null(rgb);
  return rgb;
}

void wl_test_image_mean(const float *rgb, size_t npix, int c, double *mean, double *se) {
  double s = 0, s2 = 0;
  for (size_t i = 0; i < npix; ++i) {
    s += rgb[3 * i + c];
    s2 += (double)rgb[3 * i + c] * rgb[3 * i + c];
  }
  *mean = s / npix;
  *se = sqrt(fmax(s2 / npix - *mean * *mean, 0) / npix);
}

double wl_test_chi2_crit(int k, double z) {
  double a = 2.0 / (9.0 * k);
  double c = 1.0 - a + z * sqrt(a);
  return k * c * c * c;
}

double wl_test_chi2(const double *obs, const double *expct, int n, int *dof) {
  double chi = 0, ro = 0, re = 0;
  int bins = 0;
  for (int i = 0; i < n; ++i) {
    if (expct[i] < 5.0) {
      ro += obs[i];
      re += expct[i];
      continue;
    }
    chi += (obs[i] - expct[i]) * (obs[i] - expct[i]) / expct[i];
    ++bins;
  }
  if (re >= 5.0) {
    chi += (ro - re) * (ro - re) / re;
    ++bins;
  } else if (ro > 10.0 + 10.0 * re) {
    chi += 1e9; /* many samples where the pdf says there should be none */
  }
  *dof = bins > 1 ? bins - 1 : 1;
  return chi;
}

void wl_test_layout_probe(wl_cl *cl, const char *file, const char *kernel, const wl_u32 *host,
                          size_t n) {
  wl_u32 *dev = calloc(n + 1, sizeof *dev);
  assert_non_null(dev);
  cl_kernel k = wl_test_kernel(cl, file, kernel);
  cl_mem b = wl_test_buffer(cl, (n + 1) * sizeof *dev, NULL);
  assert_int_equal(wl_cl_args(k, 1, WL_ARG(b)), CL_SUCCESS);
  wl_test_run(cl, k, 1);
  wl_test_read(cl, b, (n + 1) * sizeof *dev, dev);
  assert_int_equal(dev[0], n);
  for (size_t i = 0; i < n; ++i) {
    if (dev[1 + i] != host[i])
      print_error("%s entry %zu: device %u host %u\n", kernel, i, dev[1 + i], host[i]);
    assert_int_equal(dev[1 + i], host[i]);
  }
  wl_cl_release(cl, &b, 0);
  clReleaseKernel(k);
  free(dev);
}

/* ---- scene text builders (test_render.c, test_media_render.c) ---- */


void sb_printf(sbuf *b, const char *fmt, ...) {
  va_list ap;
  for (;;) {
    va_start(ap, fmt);
    int k = vsnprintf(b->s + b->n, b->cap - b->n, fmt, ap);
    va_end(ap);
    assert_true(k >= 0);
    if (b->n + (size_t)k < b->cap) { b->n += (size_t)k; return; }
    b->cap = 2 * b->cap + (size_t)k + 1024;
    b->s = realloc(b->s, b->cap);
    assert_non_null(b->s);
  }
}

sbuf sb_new(void) {
  sbuf b = {malloc(1 << 16), 0, 1 << 16};
  assert_non_null(b.s);
  b.s[0] = 0;
  return b;
}

/* Appends a "triangles" shape (extra: more keys, e.g. the medium interface, or ""): an
 * octahedron subdivided into 4^level triangles per face, vertices on the sphere of radius r,
 * each triangle with its own 3 vertices (flat normals). inward flips the winding so the
 * normals point into the sphere (an emitter seen from inside). */
void sb_sphere(sbuf *b, const char *mat, const char *extra, double r, int level,
                      int inward) {
  static const double oct[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  static const int faces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                  {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  int nseg = 1 << level, nv = 0;
  sb_printf(b, "{\"type\":\"triangles\",\"material\":\"%s\"%s%s,\"vertices\":[", mat,
            extra[0] ? "," : "", extra);
  for (int f = 0; f < 8; ++f) {
    const double *a = oct[faces[f][0]], *c1 = oct[faces[f][1]], *c2 = oct[faces[f][2]];
    for (int i = 0; i < nseg; ++i)
      for (int j = 0; j < nseg - i; ++j)
        for (int up = 0; up < 2; ++up) {
          if (up && j == nseg - i - 1) continue;
          int ij[3][2] = {{i, j}, {i + 1, j}, {i, j + 1}};
          if (up) {
            ij[0][0] = i + 1, ij[0][1] = j + 1;
            ij[1][0] = i, ij[1][1] = j + 1;
            ij[2][0] = i + 1, ij[2][1] = j;
          }
          for (int k = 0; k < 3; ++k) {
            int kk = inward ? 2 - k : k;
            double u = (double)ij[kk][0] / nseg, v = (double)ij[kk][1] / nseg, w = 1 - u - v, p[3];
            for (int c = 0; c < 3; ++c) p[c] = w * a[c] + u * c1[c] + v * c2[c];
            double l = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
            sb_printf(b, "%s[%.9g,%.9g,%.9g]", nv ? "," : "", r * p[0] / l, r * p[1] / l, r * p[2] / l);
            ++nv;
          }
        }
  }
  sb_printf(b, "],\"indices\":[");
  for (int t = 0; t < nv / 3; ++t) sb_printf(b, "%s[%d,%d,%d]", t ? "," : "", 3 * t, 3 * t + 1, 3 * t + 2);
  sb_printf(b, "]}");
}

/* ---- photon records on the host (test_kdtree.c, test_volume.c) ---- */

float wl_test_u2f(uint32_t u) {
  float f;
  memcpy(&f, &u, 4);
  return f;
}

uint32_t wl_test_f2u(float f) {
  uint32_t u;
  memcpy(&u, &f, 4);
  return u;
}
