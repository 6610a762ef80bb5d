/* test_texture.c: the texture module (host/texture.c, kernels/shared/texture.h through
 * kernels/tests/texture_test.cl) against independent computations: image lookups against the
 * pixels read back from the files with wl_image_read (nearest exact, bilinear and trilinear
 * against double-precision references), UV orientation, wrap modes from a hand-made table,
 * mip levels against a double box filter, the tiles pattern against its closed form and its
 * box filter against exact clipping and brute-force supersampling, the sRGB decode against
 * the IEC 61966-2-1 formula, and the file errors. Test images are written at run time into
 * a fresh directory under /tmp, removed by the group teardown. */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"

#include <dirent.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "image.h"
#include "texture.h"

#define ERRN 512
#define EPS ((double)FLT_EPSILON)

static char g_dir[64];

/* ---- fixture ---- */

static int group_setup(void **state) {
  snprintf(g_dir, sizeof g_dir, "/tmp/wl_texture_XXXXXX");
  if (!mkdtemp(g_dir)) return -1;
  return wl_test_cl_setup(state);
}

static int group_teardown(void **state) {
  DIR *d = opendir(g_dir);
  if (d) {
    struct dirent *e;
    char p[512];
    while ((e = readdir(d)) != NULL) {
      if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
      snprintf(p, sizeof p, "%s/%s", g_dir, e->d_name);
      remove(p);
    }
    closedir(d);
    rmdir(g_dir);
  }
  return wl_test_cl_teardown(state);
}

static void tmp_path(char *p, size_t n, const char *name) { snprintf(p, n, "%s/%s", g_dir, name); }

/* Writes w*h*ch floats (rows top first) to g_dir/name; fails the test on error. */
static void write_image(const char *name, int w, int h, int ch, const float *px, char *path,
                        size_t pn) {
  char err[ERRN] = "";
  tmp_path(path, pn, name);
  if (wl_image_write(path, w, h, ch, px, NULL, 0, 0.0f, err, sizeof err) != 0) fail_msg("%s", err);
}

/* The file's pixels as RGBA doubles, read independently of the texture module (wl_image_read:
 * rows top first); ch 3 files get alpha 1. */
static double *read_reference(const char *path, int *w, int *h) {
  char err[ERRN] = "";
  int ch = 0;
  float *px = NULL;
  if (wl_image_read(path, w, h, &ch, &px, err, sizeof err) != 0) fail_msg("%s", err);
  assert_true(ch == 3 || ch == 4);
  size_t n = (size_t)*w * (size_t)*h;
  double *r = malloc(n * 4 * sizeof *r);
  assert_non_null(r);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 4; ++c) r[4 * i + c] = c < ch ? px[i * ch + c] : 1.0;
  free(px);
  return r;
}

/* Loads path into a fresh set (linear), uploads it. */
static void load_set(wl_cl *cl, wl_texture_set *ts, const char *path, wl_u32 wrap, wl_u32 filter,
                     int cs, wl_u32 *index) {
  char err[ERRN] = "";
  wl_texture_set_init(ts);
  wl_texture_image_desc d = {path, wrap, filter, cs, 0};
  if (wl_texture_set_add_file(ts, &d, index, err, sizeof err) != CL_SUCCESS) fail_msg("%s", err);
  assert_int_equal(wl_texture_set_upload(cl, ts), CL_SUCCESS);
}

/* Runs t_tex_image (mode: 0 lookup, 1 nearest, 2 bilinear, 3 trilinear, 4 texel) on n queries. */
static void run_image(wl_cl *cl, const wl_texture_set *ts, wl_u32 index, wl_u32 mode,
                      const cl_float4 *q, cl_uint n, cl_float4 *out) {
  cl_kernel k = wl_test_kernel(cl, "tests/texture_test.cl", "t_tex_image");
  cl_mem qb = wl_test_buffer(cl, n * sizeof *q, q), ob = wl_test_buffer(cl, n * sizeof *out, NULL);
  assert_int_equal(wl_cl_args(k, 7, WL_ARG(ts->texels_buf), WL_ARG(ts->images_buf), WL_ARG(index),
                              WL_ARG(mode), WL_ARG(qb), WL_ARG(n), WL_ARG(ob)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, ob, n * sizeof *out, out);
  wl_cl_release(cl, &qb, 0);
  wl_cl_release(cl, &ob, 0);
  clReleaseKernel(k);
}

/* Runs t_tex_eval of t on n queries (u, v, width, -); ts may be NULL (no images). */
static void run_eval(wl_cl *cl, const wl_texture *t, const wl_texture_set *ts,
                     const cl_float4 *q, cl_uint n, cl_float4 *out) {
  cl_kernel k = wl_test_kernel(cl, "tests/texture_test.cl", "t_tex_eval");
  cl_mem tb = wl_test_buffer(cl, sizeof *t, t);
  cl_mem qb = wl_test_buffer(cl, n * sizeof *q, q), ob = wl_test_buffer(cl, n * sizeof *out, NULL);
  cl_mem dummy = NULL;
  cl_mem ib = ts ? ts->images_buf : NULL, xb = ts ? ts->texels_buf : NULL;
  if (!ts) {
    dummy = wl_test_buffer(cl, 64, NULL);
    ib = xb = dummy;
  }
  assert_int_equal(wl_cl_args(k, 6, WL_ARG(tb), WL_ARG(ib), WL_ARG(xb), WL_ARG(qb), WL_ARG(n),
                              WL_ARG(ob)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, ob, n * sizeof *out, out);
  cl_mem *bs[4] = {&tb, &qb, &ob, &dummy};
  for (int i = 0; i < 4; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(k);
}

static cl_float4 f4(double a, double b, double c, double d) {
  cl_float4 r = {{(float)a, (float)b, (float)c, (float)d}};
  return r;
}

/* ---- independent references (double) ---- */

/* Wrapped texel index, written with floor/fmod in double (not the device's integer %). */
static int ref_wrap(double x, int n, wl_u32 mode) {
  if (mode == WL_TEX_WRAP_CLAMP) return x < 0 ? 0 : x > n - 1 ? n - 1 : (int)x;
  if (mode == WL_TEX_WRAP_MIRROR) {
    double m = x - 2.0 * n * floor(x / (2.0 * n));
    return m < n ? (int)m : (int)(2.0 * n - 1.0 - m);
  }
  return (int)(x - n * floor(x / n));
}

/* Pixel (x, y) (y from the BOTTOM) of a top-first RGBA reference, wrapped. */
static const double *ref_px(const double *img, int w, int h, wl_u32 wrap, double x, double y) {
  int xi = ref_wrap(x, w, wrap), yi = ref_wrap(y, h, wrap);
  return img + 4 * ((size_t)(h - 1 - yi) * (size_t)w + (size_t)xi);
}

static void ref_bilinear(const double *img, int w, int h, wl_u32 wrap, float u, float v,
                         double out[4]) {
  double s = (double)u * w - 0.5, t = (double)v * h - 0.5;
  double x0 = floor(s), y0 = floor(t), fs = s - x0, ft = t - y0;
  const double *a = ref_px(img, w, h, wrap, x0, y0), *b = ref_px(img, w, h, wrap, x0 + 1, y0);
  const double *c = ref_px(img, w, h, wrap, x0, y0 + 1), *d = ref_px(img, w, h, wrap, x0 + 1, y0 + 1);
  for (int k = 0; k < 4; ++k)
    out[k] = (1 - fs) * (1 - ft) * a[k] + fs * (1 - ft) * b[k] + (1 - fs) * ft * c[k] + fs * ft * d[k];
}

/* Bound on |device - ref_bilinear| for texel values in [-m, m]: the float rounding of
 * s = u w - 0.5 (and t) moves the weights by <= eps (|u| w + 1), which moves the value by at
 * most that times the largest texel difference 2m; the three lerps add <= 6 eps m. */
static double bilinear_tol(float u, float v, int w, int h, double m) {
  return EPS * (fabs(u) * w + fabs(v) * h + 2.0) * 2.0 * m + 8.0 * EPS * m;
}

/* Random pixels in [0, 1) (alpha too), top-first, w*h*4 floats. */
static float *random_pixels(int w, int h, uint64_t seed) {
  float *px = malloc((size_t)w * h * 4 * sizeof *px);
  assert_non_null(px);
  for (int i = 0; i < w * h * 4; ++i) px[i] = (float)wl_test_rand(&seed);
  return px;
}

/* ---- layout ---- */

#define TEX_HOST_STORE(x) host[n++] = (wl_u32)(x);
static void test_texture_layout_device_matches_host(void **state) {
  /* wl_texture (96 B) and wl_tex_image (32 B): every size and offset agrees between gcc and
   * the OpenCL compiler. */
  wl_cl *cl = wl_test_cl(state);
  wl_u32 host[WL_TEXTURE_LAYOUT_COUNT];
  size_t n = 0;
  WL_TEXTURE_LAYOUT_LIST(TEX_HOST_STORE, offsetof)
  assert_int_equal(n, WL_TEXTURE_LAYOUT_COUNT);
  assert_int_equal(host[0], 96);
  assert_int_equal(host[12], 32);
  wl_test_layout_probe(cl, "tests/texture_test.cl", "t_tex_layout", host, n);
}

/* ---- sRGB ---- */

static double ref_srgb_decode(double c) {
  return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

static void test_texture_srgb_decode_matches_formula(void **state) {
  /* wl_texture_srgb_to_linear of every code/255 is the IEC formula rounded once to float
   * (<= half an ulp); code 0 -> 0, 255 -> 1, 128 -> 0.2158605; continuous at 0.04045. */
  (void)state;
  for (int k = 0; k < 256; ++k) {
    double want = ref_srgb_decode(k / 255.0);
    double got = wl_texture_srgb_to_linear((float)(k / 255.0));
    /* input rounded to float (0.5 ulp, times the curve's relative condition <= 2.4) plus
     * the output rounding (0.5 ulp) */
    if (fabs(got - want) > (0.5 * 2.4 + 0.5) * EPS * want + 1e-45)
      fail_msg("code %d: %.9g, want %.9g", k, got, want);
  }
  assert_true(wl_texture_srgb_to_linear(0.0f) == 0.0f);
  assert_true(wl_texture_srgb_to_linear(1.0f) == 1.0f);
  assert_float_equal(wl_texture_srgb_to_linear(128.0f / 255.0f), 0.2158605f, 1e-6);
  double lo = 0.04045 / 12.92, hi = pow((0.04045 + 0.055) / 1.055, 2.4);
  assert_true(fabs(lo - hi) < 1e-7); /* the two pieces meet */
}

static void test_texture_png_is_decoded_exr_is_not(void **state) {
  /* A 256x1 RGBA PNG holding every code: AUTO and SRGB decode RGB with the formula and keep
   * alpha = code/255; LINEAR keeps code/255; a 1-channel PGM becomes (Y, Y, Y, 1) decoded;
   * an EXR with AUTO is loaded bit-exact. Host only. */
  (void)state;
  float px[256 * 4];
  int code[256][4];
  for (int k = 0; k < 256; ++k) {
    code[k][0] = k, code[k][1] = 255 - k, code[k][2] = (k * 7) % 256, code[k][3] = (k * 3) % 256;
    /* linear values whose 8-bit encoding is exactly the wanted code */
    for (int c = 0; c < 3; ++c) px[4 * k + c] = (float)ref_srgb_decode(code[k][c] / 255.0);
    px[4 * k + 3] = (float)(code[k][3] / 255.0);
  }
  char path[256], err[ERRN] = "";
  write_image("codes.png", 256, 1, 4, px, path, sizeof path);
  int cs[3] = {WL_TEX_CS_AUTO, WL_TEX_CS_SRGB, WL_TEX_CS_LINEAR};
  for (int m = 0; m < 3; ++m) {
    wl_texture_set ts;
    wl_texture_set_init(&ts);
    wl_texture_image_desc d = {path, 0, 0, cs[m], 0};
    wl_u32 idx = 99;
    if (wl_texture_set_add_file(&ts, &d, &idx, err, sizeof err) != CL_SUCCESS) fail_msg("%s", err);
    assert_int_equal(idx, 0);
    assert_int_equal(ts.num_texels, 256);
    for (int k = 0; k < 256; ++k)
      for (int c = 0; c < 4; ++c) {
        double e = code[k][c] / 255.0;
        double want = (c < 3 && cs[m] != WL_TEX_CS_LINEAR) ? ref_srgb_decode(e) : e;
        double got = ts.texels[k].s[c];
        if (fabs(got - want) > 3.0 * EPS * want + 1e-30)
          fail_msg("mode %d code %d channel %d: %.9g, want %.9g", m, code[k][c], c, got, want);
      }
    wl_texture_set_free(NULL, &ts);
  }
  /* one channel (a binary PGM written by hand: codes 0, 128, 255): (Y, Y, Y, 1), sRGB */
  tmp_path(path, sizeof path, "grey.pgm");
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  const unsigned char pgm[] = {'P', '5', '\n', '3', ' ', '1', '\n', '2', '5', '5', '\n', 0, 128, 255};
  assert_int_equal(fwrite(pgm, 1, sizeof pgm, f), sizeof pgm);
  fclose(f);
  {
    wl_texture_set ts;
    wl_texture_set_init(&ts);
    wl_texture_image_desc d = {path, 0, 0, WL_TEX_CS_AUTO, 0};
    if (wl_texture_set_add_file(&ts, &d, NULL, err, sizeof err) != CL_SUCCESS) fail_msg("%s", err);
    const int codes[3] = {0, 128, 255};
    for (int x = 0; x < 3; ++x) {
      double want = ref_srgb_decode(codes[x] / 255.0);
      for (int c = 0; c < 3; ++c) assert_true(fabs(ts.texels[x].s[c] - want) <= 3.0 * EPS * want);
      assert_true(ts.texels[x].s[3] == 1.0f);
    }
    wl_texture_set_free(NULL, &ts);
  }
  /* EXR: linear, bit-exact (values > 1 and tiny ones too) */
  float ex[3 * 2 * 4];
  for (int i = 0; i < 24; ++i) ex[i] = (float)(0.001 + 0.37 * i);
  write_image("lin.exr", 3, 2, 4, ex, path, sizeof path);
  wl_texture_set ts;
  wl_u32 idx;
  wl_texture_set_init(&ts);
  wl_texture_image_desc d = {path, 0, 0, WL_TEX_CS_AUTO, 0};
  if (wl_texture_set_add_file(&ts, &d, &idx, err, sizeof err) != CL_SUCCESS) fail_msg("%s", err);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x)
      for (int c = 0; c < 4; ++c) /* texel row y counts from the bottom: file row 1 - y */
        assert_true(ts.texels[y * 3 + x].s[c] == ex[((1 - y) * 3 + x) * 4 + c]);
  wl_texture_set_free(NULL, &ts);
}

/* ---- orientation ---- */

static void test_texture_uv_orientation_2x2(void **state) {
  /* File rows top first: (red, green / blue, white). v = 0 is the bottom row: (0.25, 0.25)
   * is blue, (0.75, 0.25) white, (0.25, 0.75) red, (0.75, 0.75) green, nearest and bilinear
   * at the texel centres; the file's first pixel is texel (0, 1). */
  wl_cl *cl = wl_test_cl(state);
  const float px[4 * 3] = {1, 0, 0, 0, 1, 0, /* top: red, green */
                           0, 0, 1, 1, 1, 1}; /* bottom: blue, white */
  char path[256];
  write_image("corners.exr", 2, 2, 3, px, path, sizeof path);
  wl_texture_set ts;
  wl_u32 idx;
  load_set(cl, &ts, path, WL_TEX_WRAP_CLAMP, WL_TEX_FILTER_BILINEAR, WL_TEX_CS_AUTO, &idx);
  const cl_float4 q[4] = {f4(0.25, 0.25, 0, 0), f4(0.75, 0.25, 0, 0), f4(0.25, 0.75, 0, 0),
                          f4(0.75, 0.75, 0, 0)};
  const float want[4][3] = {{0, 0, 1}, {1, 1, 1}, {1, 0, 0}, {0, 1, 0}};
  static const char *names[4] = {"bottom-left", "bottom-right", "top-left", "top-right"};
  cl_float4 out[4];
  for (wl_u32 mode = 1; mode <= 2; ++mode) {
    run_image(cl, &ts, idx, mode, q, 4, out);
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c)
        if (out[i].s[c] != want[i][c])
          fail_msg("mode %u %s: (%g %g %g)", mode, names[i], out[i].s[0], out[i].s[1], out[i].s[2]);
  }
  assert_true(ts.texels[2].s[0] == 1.0f && ts.texels[2].s[1] == 0.0f); /* red at (0, 1) */
  wl_texture_set_free(cl, &ts);
}

/* ---- nearest and bilinear against the file ---- */

#define N_RAND 4096

static void test_texture_nearest_matches_file_pixels(void **state) {
  /* A random 13x7 RGBA EXR: nearest lookups at 4096 random (u, v) in [-2, 3]^2 plus every
   * texel centre are exactly the file pixel (floor(u w), floor(v h)) wrapped, for each wrap
   * mode (the index from the same float product u * w the kernel forms). */
  wl_cl *cl = wl_test_cl(state);
  const int w = 13, h = 7;
  float *px = random_pixels(w, h, 11);
  char path[256];
  write_image("rand.exr", w, h, 4, px, path, sizeof path);
  int rw, rh;
  double *img = read_reference(path, &rw, &rh);
  assert_int_equal(rw, w);
  assert_int_equal(rh, h);
  cl_float4 *q = malloc(sizeof *q * (N_RAND + w * h)), *out = malloc(sizeof *out * (N_RAND + w * h));
  assert_non_null(q);
  assert_non_null(out);
  uint64_t seed = 5;
  for (int i = 0; i < N_RAND; ++i)
    q[i] = f4(wl_test_rand(&seed) * 5 - 2, wl_test_rand(&seed) * 5 - 2, 0, 0);
  for (int i = 0; i < w * h; ++i) q[N_RAND + i] = f4((i % w + 0.5) / w, (i / w + 0.5) / h, 0, 0);
  cl_uint n = N_RAND + w * h;
  for (wl_u32 wrap = 0; wrap < WL_TEX_WRAP_COUNT; ++wrap) {
    wl_texture_set ts;
    wl_u32 idx;
    load_set(cl, &ts, path, wrap, WL_TEX_FILTER_NEAREST, WL_TEX_CS_AUTO, &idx);
    run_image(cl, &ts, idx, 0, q, n, out);
    for (cl_uint i = 0; i < n; ++i) {
      float su = q[i].s[0] * (float)w, sv = q[i].s[1] * (float)h;
      const double *p = ref_px(img, w, h, wrap, floor(su), floor(sv));
      for (int c = 0; c < 4; ++c)
        if (out[i].s[c] != p[c])
          fail_msg("wrap %u at (%.9g, %.9g) channel %d: %.9g, file %.9g", wrap, q[i].s[0],
                   q[i].s[1], c, out[i].s[c], p[c]);
    }
    wl_texture_set_free(cl, &ts);
  }
  free(q);
  free(out);
  free(img);
  free(px);
}

static void test_texture_bilinear_matches_double_reference(void **state) {
  /* The same 13x7 image: bilinear lookups at 4096 random (u, v) in [-2, 3]^2, at texel
   * centres and on texel borders match a double-precision bilinear of the file pixels, for
   * each wrap mode, within the float rounding bound of bilinear_tol (13 and 7 are not powers
 * of two, so even a centre's u w - 0.5 is not exactly an integer in float). */
  wl_cl *cl = wl_test_cl(state);
  const int w = 13, h = 7;
  float *px = random_pixels(w, h, 12);
  char path[256];
  write_image("rand2.exr", w, h, 4, px, path, sizeof path);
  int rw, rh;
  double *img = read_reference(path, &rw, &rh);
  const cl_uint nb = 2 * (w + 1) * (h + 1);
  cl_uint n = N_RAND + w * h + nb;
  cl_float4 *q = malloc(sizeof *q * n), *out = malloc(sizeof *out * n);
  assert_non_null(q);
  assert_non_null(out);
  uint64_t seed = 6;
  cl_uint m = 0;
  for (int i = 0; i < N_RAND; ++i)
    q[m++] = f4(wl_test_rand(&seed) * 5 - 2, wl_test_rand(&seed) * 5 - 2, 0, 0);
  for (int i = 0; i < w * h; ++i) q[m++] = f4((i % w + 0.5) / w, (i / w + 0.5) / h, 0, 0);
  for (int y = 0; y <= h; ++y) /* borders: u = x/w exactly (as a float) and outside */
    for (int x = 0; x <= w; ++x) {
      q[m++] = f4((double)x / w, (double)y / h, 0, 0);
      q[m++] = f4((double)x / w - 1.0, 1.0 + (double)y / h, 0, 0);
    }
  assert_int_equal(m, n);
  for (wl_u32 wrap = 0; wrap < WL_TEX_WRAP_COUNT; ++wrap) {
    wl_texture_set ts;
    wl_u32 idx;
    load_set(cl, &ts, path, wrap, WL_TEX_FILTER_BILINEAR, WL_TEX_CS_AUTO, &idx);
    run_image(cl, &ts, idx, 0, q, n, out);
    double worst = 0.0;
    for (cl_uint i = 0; i < n; ++i) {
      double want[4];
      ref_bilinear(img, w, h, wrap, q[i].s[0], q[i].s[1], want);
      double tol = bilinear_tol(q[i].s[0], q[i].s[1], w, h, 1.0);
      for (int c = 0; c < 4; ++c) {
        double d = fabs(out[i].s[c] - want[c]);
        if (d > worst) worst = d;
        if (d > tol)
          fail_msg("wrap %u at (%.9g, %.9g) channel %d: %.9g, want %.9g (tol %.2g)", wrap,
                   q[i].s[0], q[i].s[1], c, out[i].s[c], want[c], tol);
      }
    }
    print_message("bilinear wrap %u: largest error %.3g\n", wrap, worst);
    wl_texture_set_free(cl, &ts);
  }
  free(q);
  free(out);
  free(img);
  free(px);
}

/* ---- wrap modes by hand ---- */

/* A 4x4 image whose red channel is a[x] and green a[y] (y from the bottom), a = 1 2 4 8. */
static void wrap_image(wl_cl *cl, wl_u32 wrap, wl_u32 filter, wl_texture_set *ts, wl_u32 *idx) {
  const float a[4] = {1, 2, 4, 8};
  float px[4 * 4 * 3];
  for (int r = 0; r < 4; ++r) /* file row r is y = 3 - r */
    for (int x = 0; x < 4; ++x) {
      px[(r * 4 + x) * 3 + 0] = a[x];
      px[(r * 4 + x) * 3 + 1] = a[3 - r];
      px[(r * 4 + x) * 3 + 2] = 0;
    }
  char path[256], name[32];
  snprintf(name, sizeof name, "wrap%u.exr", wrap);
  write_image(name, 4, 4, 3, px, path, sizeof path);
  load_set(cl, ts, path, wrap, filter, WL_TEX_CS_AUTO, idx);
}

/* u, then the expected 1-D value for repeat, clamp, mirror: nearest and bilinear. Worked by
 * hand from the definitions (s = 4u; bilinear s = 4u - 0.5) for texels 1 2 4 8. */
static const struct {
  double u;
  double nearest[3], bilinear[3];
} k_wrap[] = {
    {0.125, {1, 1, 1}, {1, 1, 1}},        /* centre of texel 0 */
    {0.0, {1, 1, 1}, {4.5, 1, 1}},        /* left edge: border of texels -1 and 0 */
    {0.25, {2, 2, 2}, {1.5, 1.5, 1.5}},   /* border of texels 0 and 1: nearest picks 1 */
    {0.5, {4, 4, 4}, {3, 3, 3}},          /* border of 1 and 2 */
    {1.0, {1, 8, 8}, {4.5, 8, 8}},        /* right edge */
    {-0.125, {8, 1, 1}, {8, 1, 1}},       /* centre of texel -1: 3 | 0 | 0 */
    {-0.375, {4, 1, 2}, {4, 1, 2}},       /* texel -2: 2 | 0 | 1 */
    {-0.5, {4, 1, 2}, {3, 1, 3}},         /* nearest -2: 2 | 0 | 1; bilinear -3 and -2 */
    {1.125, {1, 8, 8}, {1, 8, 8}},        /* centre of texel 4: 0 | 3 | 3 */
    {1.375, {2, 8, 4}, {2, 8, 4}},        /* texel 5: 1 | 3 | 2 */
    {1.5, {4, 8, 2}, {3, 8, 3}},          /* border of 5 and 6 */
    {2.125, {1, 8, 1}, {1, 8, 1}},        /* texel 8: 0 | 3 | 0 (mirror period 8) */
    {-1.0, {1, 1, 8}, {4.5, 1, 8}},       /* nearest -4: 0 | 0 | 3; bilinear -5, -4: mirror 3, 3 */
    {0.3125, {2, 2, 2}, {1.75, 1.75, 1.75}}, /* s = 0.75: 1 + 0.75 */
    {-7.875, {1, 1, 1}, {1, 1, 1}},       /* texel -32 + 0.5: repeat 0, mirror 0 */
};

static void test_texture_wrap_modes_hand_table(void **state) {
  /* Nearest and bilinear lookups at u outside [0, 1] and exactly on texel borders give the
   * hand-computed values of repeat, clamp and mirror, in u (red) and in v (green). */
  wl_cl *cl = wl_test_cl(state);
  const int nk = (int)(sizeof k_wrap / sizeof k_wrap[0]);
  cl_float4 q[64], out[64];
  for (int i = 0; i < nk; ++i) {
    q[2 * i] = f4(k_wrap[i].u, 0.375, 0, 0);     /* v at the centre of row 1 -> green 2 */
    q[2 * i + 1] = f4(0.625, k_wrap[i].u, 0, 0); /* u at the centre of column 2 -> red 4 */
  }
  for (wl_u32 wrap = 0; wrap < 3; ++wrap)
    for (wl_u32 f = 0; f < 2; ++f) {
      wl_texture_set ts;
      wl_u32 idx;
      wrap_image(cl, wrap, f == 0 ? WL_TEX_FILTER_NEAREST : WL_TEX_FILTER_BILINEAR, &ts, &idx);
      run_image(cl, &ts, idx, 0, q, (cl_uint)(2 * nk), out);
      for (int i = 0; i < nk; ++i) {
        double want = f == 0 ? k_wrap[i].nearest[wrap] : k_wrap[i].bilinear[wrap];
        if (out[2 * i].s[0] != want || out[2 * i].s[1] != 2.0f)
          fail_msg("%s wrap %u u=%g: red %g green %g, want red %g green 2",
                   f ? "bilinear" : "nearest", wrap, k_wrap[i].u, out[2 * i].s[0],
                   out[2 * i].s[1], want);
        if (out[2 * i + 1].s[1] != want || out[2 * i + 1].s[0] != 4.0f)
          fail_msg("%s wrap %u v=%g: green %g red %g, want green %g red 4",
                   f ? "bilinear" : "nearest", wrap, k_wrap[i].u, out[2 * i + 1].s[1],
                   out[2 * i + 1].s[0], want);
      }
      wl_texture_set_free(cl, &ts);
    }
}

/* ---- mip levels ---- */

/* Reference next level in double: each destination texel integrates the source texels over
 * its interval [i w/w2, (i+1) w/w2) by sub-sampling each source texel's overlap exactly,
 * written independently of wl_texture_downsample (explicit interval clipping per texel). */
static double *ref_downsample(const double *src, int w, int h, int *w2o, int *h2o) {
  int w2 = w > 1 ? w / 2 : 1, h2 = h > 1 ? h / 2 : 1;
  double *dst = calloc((size_t)w2 * h2 * 4, sizeof *dst);
  assert_non_null(dst);
  for (int j = 0; j < h2; ++j)
    for (int i = 0; i < w2; ++i) {
      double x0 = (double)i * w / w2, x1 = (double)(i + 1) * w / w2;
      double y0 = (double)j * h / h2, y1 = (double)(j + 1) * h / h2;
      double area = (x1 - x0) * (y1 - y0);
      for (int l = 0; l < h; ++l)
        for (int k = 0; k < w; ++k) {
          double ox = fmin(x1, k + 1.0) - fmax(x0, (double)k);
          double oy = fmin(y1, l + 1.0) - fmax(y0, (double)l);
          if (ox <= 0 || oy <= 0) continue;
          for (int c = 0; c < 4; ++c)
            dst[4 * ((size_t)j * w2 + i) + c] += ox * oy / area * src[4 * ((size_t)l * w + k) + c];
        }
    }
  *w2o = w2;
  *h2o = h2;
  return dst;
}

typedef struct {
  int n;
  int w[WL_TEX_MAX_LEVELS], h[WL_TEX_MAX_LEVELS];
  double *lev[WL_TEX_MAX_LEVELS]; /* bottom-first RGBA doubles */
} ref_mips;

static void ref_mips_build(ref_mips *m, const double *top_first, int w, int h) {
  m->n = 1;
  m->w[0] = w;
  m->h[0] = h;
  m->lev[0] = malloc((size_t)w * h * 4 * sizeof(double));
  assert_non_null(m->lev[0]);
  for (int y = 0; y < h; ++y)
    memcpy(m->lev[0] + 4 * (size_t)y * w, top_first + 4 * (size_t)(h - 1 - y) * w,
           (size_t)w * 4 * sizeof(double));
  while (m->w[m->n - 1] > 1 || m->h[m->n - 1] > 1) {
    int k = m->n++;
    m->lev[k] = ref_downsample(m->lev[k - 1], m->w[k - 1], m->h[k - 1], &m->w[k], &m->h[k]);
  }
}

static void ref_mips_free(ref_mips *m) {
  for (int i = 0; i < m->n; ++i) free(m->lev[i]);
}

/* Bilinear on a bottom-first reference level (wrap applied). */
static void ref_bilinear_level(const ref_mips *m, int l, wl_u32 wrap, float u, float v,
                               double out[4]) {
  int w = m->w[l], h = m->h[l];
  double s = (double)u * w - 0.5, t = (double)v * h - 0.5;
  double x0 = floor(s), y0 = floor(t), fs = s - x0, ft = t - y0;
  const double *L = m->lev[l];
#define RP(x, y) (L + 4 * ((size_t)ref_wrap((y), h, wrap) * w + (size_t)ref_wrap((x), w, wrap)))
  const double *a = RP(x0, y0), *b = RP(x0 + 1, y0), *c = RP(x0, y0 + 1), *d = RP(x0 + 1, y0 + 1);
#undef RP
  for (int k = 0; k < 4; ++k)
    out[k] = (1 - fs) * (1 - ft) * a[k] + fs * (1 - ft) * b[k] + (1 - fs) * ft * c[k] + fs * ft * d[k];
}

static void test_texture_mip_levels_match_box_reference(void **state) {
  /* 8x8, 7x5 and 1x6 images with TRILINEAR: the level count (4, 3, 3), every level's texels
   * (read on the device through tex_texel) against a double box filter with exact interval
   * clipping, within float rounding; each level keeps the image's mean. */
  wl_cl *cl = wl_test_cl(state);
  const int sizes[3][3] = {{8, 8, 4}, {7, 5, 3}, {1, 6, 3}};
  for (int s = 0; s < 3; ++s) {
    int w = sizes[s][0], h = sizes[s][1];
    float *px = random_pixels(w, h, 20 + s);
    char path[256], name[32];
    snprintf(name, sizeof name, "mip%d.exr", s);
    write_image(name, w, h, 4, px, path, sizeof path);
    int rw, rh;
    double *img = read_reference(path, &rw, &rh);
    ref_mips rm;
    ref_mips_build(&rm, img, w, h);
    wl_texture_set ts;
    wl_u32 idx;
    load_set(cl, &ts, path, WL_TEX_WRAP_REPEAT, WL_TEX_FILTER_TRILINEAR, WL_TEX_CS_AUTO, &idx);
    assert_int_equal(ts.images[idx].levels, sizes[s][2]);
    assert_int_equal(rm.n, sizes[s][2]);
    assert_int_equal(wl_texture_mip_levels(w, h), sizes[s][2]);
    for (int l = 0; l < rm.n; ++l) {
      int lw = rm.w[l], lh = rm.h[l];
      cl_float4 q[64], out[64];
      for (int i = 0; i < lw * lh; ++i) q[i] = f4(i % lw, i / lw, 0, l);
      run_image(cl, &ts, idx, 4, q, (cl_uint)(lw * lh), out);
      double mean[4] = {0, 0, 0, 0};
      for (int i = 0; i < lw * lh; ++i)
        for (int c = 0; c < 4; ++c) {
          double want = rm.lev[l][4 * i + c];
          mean[c] += out[i].s[c] / (lw * lh);
          /* each level rounds once to float from a double mean of floats: <= l + 1 roundings */
          if (fabs(out[i].s[c] - want) > (l + 1) * EPS)
            fail_msg("%dx%d level %d texel %d channel %d: %.9g, want %.9g", w, h, l, i, c,
                     out[i].s[c], want);
        }
      for (int c = 0; c < 4; ++c) {
        double m0 = 0;
        for (int i = 0; i < w * h; ++i) m0 += rm.lev[0][4 * i + c] / (w * h);
        assert_true(fabs(mean[c] - m0) < (l + 2) * EPS);
      }
    }
    wl_texture_set_free(cl, &ts);
    ref_mips_free(&rm);
    free(img);
    free(px);
  }
}

static void test_texture_trilinear_blends_levels(void **state) {
  /* A 16x8 TRILINEAR image (5 levels), 256 random uv in [-1, 2]: footprint 2^1.5/16 (lod 1.5)
   * gives the mean of the bilinear lookups of levels 1 and 2 (double reference levels);
   * footprint 0 and 1/32 (lod -1) give level 0; footprint 4 (lod 6) the last level. */
  wl_cl *cl = wl_test_cl(state);
  const int w = 16, h = 8;
  float *px = random_pixels(w, h, 31);
  char path[256];
  write_image("tri.exr", w, h, 4, px, path, sizeof path);
  int rw, rh;
  double *img = read_reference(path, &rw, &rh);
  ref_mips rm;
  ref_mips_build(&rm, img, w, h);
  wl_texture_set ts;
  wl_u32 idx;
  load_set(cl, &ts, path, WL_TEX_WRAP_MIRROR, WL_TEX_FILTER_TRILINEAR, WL_TEX_CS_AUTO, &idx);
  assert_int_equal(ts.images[idx].levels, 5);
  enum { NQ = 256 };
  const double widths[4] = {pow(2.0, 1.5) / 16.0, 0.0, 1.0 / 32.0, 4.0};
  cl_float4 q[NQ], out[NQ];
  uint64_t seed = 8;
  for (int wi = 0; wi < 4; ++wi) {
    for (int i = 0; i < NQ; ++i)
      q[i] = f4(wl_test_rand(&seed) * 3 - 1, wl_test_rand(&seed) * 3 - 1, widths[wi], 0);
    run_image(cl, &ts, idx, 0, q, NQ, out);
    for (int i = 0; i < NQ; ++i) {
      double want[4], a[4], b[4];
      if (wi == 0) {
        ref_bilinear_level(&rm, 1, WL_TEX_WRAP_MIRROR, q[i].s[0], q[i].s[1], a);
        ref_bilinear_level(&rm, 2, WL_TEX_WRAP_MIRROR, q[i].s[0], q[i].s[1], b);
        for (int c = 0; c < 4; ++c) want[c] = 0.5 * (a[c] + b[c]);
      } else {
        ref_bilinear_level(&rm, wi == 3 ? 4 : 0, WL_TEX_WRAP_MIRROR, q[i].s[0], q[i].s[1], want);
      }
      /* bilinear bound on each level (levels rounded to float: + 3 eps), and for the blend
       * the error of log2 in float (a few ulp of lod 1.5) times the level difference <= 1 */
      double tol = bilinear_tol(q[i].s[0], q[i].s[1], w, h, 1.0) + 3 * EPS + (wi == 0 ? 8 * EPS : 0);
      for (int c = 0; c < 4; ++c)
        if (fabs(out[i].s[c] - want[c]) > tol)
          fail_msg("width %g at (%g, %g) channel %d: %.9g, want %.9g", widths[wi], q[i].s[0],
                   q[i].s[1], c, out[i].s[c], want[c]);
    }
  }
  wl_texture_set_free(cl, &ts);
  ref_mips_free(&rm);
  free(img);
  free(px);
}

/* ---- tiles ---- */

static uint32_t ref_hash(int i, int j, uint32_t seed) { /* tex_tiles_hash, the definition */
  uint32_t h = (uint32_t)i * 0x8da6b343u ^ (uint32_t)j * 0xd8163841u ^ seed * 0xcb1ab31fu;
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}

static const cl_float4 *ref_tile_color(const wl_texture *t, long i, long j) {
  if (t->pattern == WL_TILES_CHECKER) return ((i + j) & 1) ? &t->color_b : &t->color_a;
  if (t->pattern == WL_TILES_RANDOM)
    return (ref_hash((int)i, (int)j, t->seed) >> 8) < (uint32_t)(t->mix * 16777216.0f) ? &t->color_b
                                                                                       : &t->color_a;
  return &t->color_a;
}

/* Closed form at (s, t) in double; *margin gets the distance of s or t to the nearest border
 * (grout edge or tile edge) in units of the coordinate. */
static const cl_float4 *ref_tiles_point(const wl_texture *t, double s, double tt, double *margin) {
  double p = t->tile, h = 0.5 * t->grout;
  double i = floor(s / p), j = floor(tt / p), fu = s - i * p, fv = tt - j * p;
  double m = fmin(fmin(fabs(fu - h), fabs(fu - (p - h))), fmin(fu, p - fu));
  m = fmin(m, fmin(fmin(fabs(fv - h), fabs(fv - (p - h))), fmin(fv, p - fv)));
  if (margin) *margin = m;
  if (fu < h || fu > p - h || fv < h || fv > p - h) return &t->color_grout;
  return ref_tile_color(t, (long)i, (long)j);
}

static wl_texture make_tiles(wl_u32 pattern, float tile, float grout) {
  const float a[3] = {0.9f, 0.9f, 0.85f}, b[3] = {0.1f, 0.3f, 0.8f}, g[3] = {0.4f, 0.38f, 0.35f};
  return wl_texture_tiles(tile, grout, a, b, g, pattern, 0.3f, 77u);
}

static void test_texture_tiles_point_matches_closed_form(void **state) {
  /* 20000 random points in [-20, 20]^2 for each pattern (solid, checker, random) and two
   * (tile, grout) pairs, one with a uv_xform of (3, 2, 0.1, -0.2): tex_eval at width 0 is
   * exactly the closed-form colour; points within float rounding of a border are skipped
   * (and must be under 1 %). */
  wl_cl *cl = wl_test_cl(state);
  enum { NQ = 20000 };
  cl_float4 *q = malloc(NQ * sizeof *q), *out = malloc(NQ * sizeof *out);
  assert_non_null(q);
  assert_non_null(out);
  const float params[2][2] = {{0.25f, 0.02f}, {1.0f, 0.0f}};
  int skipped = 0, total = 0;
  for (wl_u32 pat = 0; pat < 3; ++pat)
    for (int pi = 0; pi < 2; ++pi) {
      wl_texture t = make_tiles(pat, params[pi][0], params[pi][1]);
      if (pi == 1) t.uv_xform = f4(3, 2, 0.1, -0.2);
      uint64_t seed = 100 + pat * 2 + pi;
      for (int i = 0; i < NQ; ++i)
        q[i] = f4(wl_test_rand(&seed) * 40 - 20, wl_test_rand(&seed) * 40 - 20, 0, 0);
      run_eval(cl, &t, NULL, q, NQ, out);
      int nb = 0;
      for (int i = 0; i < NQ; ++i) {
        double s = (double)t.uv_xform.s[0] * q[i].s[0] + t.uv_xform.s[2];
        double tt = (double)t.uv_xform.s[1] * q[i].s[1] + t.uv_xform.s[3];
        double margin;
        const cl_float4 *want = ref_tiles_point(&t, s, tt, &margin);
        /* float st, division by the tile and f = s - i tile: a few ulp of |s| + tile */
        if (margin < 8 * EPS * (fmax(fabs(s), fabs(tt)) + t.tile)) {
          ++skipped;
          continue;
        }
        for (int c = 0; c < 4; ++c)
          if (out[i].s[c] != want->s[c]) {
            fail_msg("pattern %u set %d at (%.9g, %.9g): channel %d %g, want %g", pat, pi,
                     q[i].s[0], q[i].s[1], c, out[i].s[c], want->s[c]);
          }
        nb += want == &t.color_b;
      }
      total += NQ;
      if (pat != WL_TILES_SOLID) assert_true(nb > NQ / 10); /* both colours occur */
    }
  print_message("tiles point: %d of %d points within rounding of a border skipped\n", skipped, total);
  assert_true(skipped < total / 100);
  free(q);
  free(out);
}

/* Exact box mean by clipping every tile face of the window (double). */
static void ref_tiles_box_exact(const wl_texture *t, double s, double tt, double rs, double rt,
                                double out[4]) {
  double p = t->tile, h = 0.5 * t->grout, area = 4 * rs * rt, face = 0;
  for (int c = 0; c < 4; ++c) out[c] = 0;
  long i0 = (long)floor((s - rs) / p), i1 = (long)floor((s + rs) / p);
  long j0 = (long)floor((tt - rt) / p), j1 = (long)floor((tt + rt) / p);
  for (long j = j0; j <= j1; ++j)
    for (long i = i0; i <= i1; ++i) {
      double ox = fmin(s + rs, (i + 1) * p - h) - fmax(s - rs, i * p + h);
      double oy = fmin(tt + rt, (j + 1) * p - h) - fmax(tt - rt, j * p + h);
      if (ox <= 0 || oy <= 0) continue;
      const cl_float4 *col = ref_tile_color(t, i, j);
      for (int c = 0; c < 4; ++c) out[c] += ox * oy / area * col->s[c];
      face += ox * oy / area;
    }
  for (int c = 0; c < 4; ++c) out[c] += (1 - face) * t->color_grout.s[c];
}

/* Brute-force box mean: n x n stratified midpoints of the closed-form point value. */
static void ref_tiles_box_sampled(const wl_texture *t, double s, double tt, double rs, double rt,
                                  int n, double out[4]) {
  for (int c = 0; c < 4; ++c) out[c] = 0;
  for (int b = 0; b < n; ++b)
    for (int a = 0; a < n; ++a) {
      const cl_float4 *col = ref_tiles_point(t, s - rs + (a + 0.5) * 2 * rs / n,
                                             tt - rt + (b + 0.5) * 2 * rt / n, NULL);
      for (int c = 0; c < 4; ++c) out[c] += col->s[c] / ((double)n * n);
    }
}

static void test_texture_tiles_box_matches_integral(void **state) {
  /* Box-filtered tiles (tex_eval, width > 0) for solid, checker and random at 300 random
   * centres in [-10, 10]^2 with footprints from 0.01 to 3 tiles (random: up to 2 tiles so
   * that it stays exact) equal the exact clipped-face integral within float rounding, and
   * 40 of them a 512 x 512 supersampling within its discretisation bound; for solid and
   * checker footprints of 4 to 40 tiles too. */
  wl_cl *cl = wl_test_cl(state);
  enum { NQ = 300, NSS = 40, SS = 512 };
  cl_float4 q[NQ], out[NQ];
  double worst_exact = 0, worst_ss = 0;
  for (wl_u32 pat = 0; pat < 3; ++pat)
    for (int big = 0; big < 2; ++big) {
      if (pat == WL_TILES_RANDOM && big) continue;
      wl_texture t = make_tiles(pat, 0.5f, 0.05f);
      uint64_t seed = 300 + pat * 2 + big;
      for (int i = 0; i < NQ; ++i) {
        double lo = big ? 4.0 : 0.01, hi = big ? 40.0 : (pat == WL_TILES_RANDOM ? 2.0 : 3.0);
        double wt = t.tile * lo * pow(hi / lo, wl_test_rand(&seed)); /* log-uniform */
        q[i] = f4(wl_test_rand(&seed) * 20 - 10, wl_test_rand(&seed) * 20 - 10, wt, 0);
      }
      run_eval(cl, &t, NULL, q, NQ, out);
      for (int i = 0; i < NQ; ++i) {
        double s = q[i].s[0], tt = q[i].s[1], r = 0.5 * (double)q[i].s[2], want[4];
        ref_tiles_box_exact(&t, s, tt, r, r, want);
        /* float cancellation in F(x + r) - F(x - r) over the reduced x < 2 tile (and the
         * face overlaps): a few ulp of (2 tile + r), relative to the window 2r, per axis,
         * times the colour range (<= 1) */
        double tol = 16 * EPS * (2 * t.tile + r) / r + 4 * EPS;
        for (int c = 0; c < 4; ++c) {
          double d = fabs(out[i].s[c] - want[c]);
          if (d > worst_exact) worst_exact = d;
          if (d > tol)
            fail_msg("pattern %u at (%g, %g) width %g channel %d: %.9g, exact %.9g (tol %.2g)",
                     pat, s, tt, 2 * r, c, out[i].s[c], want[c], tol);
        }
        if (big || i >= NSS) continue;
        double ss[4];
        ref_tiles_box_sampled(&t, s, tt, r, r, SS, ss);
        /* midpoint sampling misassigns at most the sample cells straddling a border: per
         * border line one column (row) of n cells, i.e. 1/n of the window each; borders in
         * the window: 2 per tile line, (2r / tile + 2) lines per axis; colour range <= 1 */
        double k = 2 * (2 * r / t.tile + 2) * 2;
        double tol_ss = k / SS + tol;
        for (int c = 0; c < 4; ++c) {
          double d = fabs(out[i].s[c] - ss[c]);
          if (d > worst_ss) worst_ss = d;
          if (d > tol_ss)
            fail_msg("pattern %u at (%g, %g) width %g channel %d: %.9g, supersampled %.9g",
                     pat, s, tt, 2 * r, c, out[i].s[c], ss[c]);
        }
      }
    }
  print_message("tiles box: largest error %.3g against the exact integral, %.3g against "
                "supersampling\n", worst_exact, worst_ss);
}

static void test_texture_tiles_box_limits(void **state) {
  /* A footprint of exactly 8 x 8 tiles averages to the exact fractions: face (1 - g/p)^2,
   * checker half A half B; a one-axis footprint (width 0 after a uv_xform of (0, 1)) filters
   * only along v; the random pattern's large-footprint fallback has the exact grout
   * fraction and the expected face colour. */
  wl_cl *cl = wl_test_cl(state);
  const float p = 0.5f, g = 0.125f; /* dyadic: the sums are exact */
  cl_float4 q[3] = {f4(0.3, 0.7, 8 * p, 0), f4(-3.1, 2.2, 8 * p, 0), f4(5.05, -1.0, 8 * p, 0)};
  cl_float4 out[3];
  double face = (1.0 - g / p) * (1.0 - g / p);
  for (wl_u32 pat = 0; pat < 3; ++pat) {
    wl_texture t = make_tiles(pat, p, g);
    run_eval(cl, &t, NULL, q, 3, out);
    for (int i = 0; i < 3; ++i)
      for (int c = 0; c < 3; ++c) {
        double fa = pat == WL_TILES_SOLID ? face : pat == WL_TILES_CHECKER ? face / 2 : face * (1 - t.mix);
        double fb = pat == WL_TILES_SOLID ? 0 : pat == WL_TILES_CHECKER ? face / 2 : face * t.mix;
        double want = fa * t.color_a.s[c] + fb * t.color_b.s[c] + (1 - face) * t.color_grout.s[c];
        if (fabs(out[i].s[c] - want) > 64 * EPS)
          fail_msg("pattern %u point %d channel %d: %.9g, want %.9g", pat, i, c, out[i].s[c], want);
      }
  }
  /* su = 0: every u maps to s = 0.3 (a tile face of column 0); the footprint acts along v
   * only: value = the v-mean of column 0's colours */
  wl_texture t = make_tiles(WL_TILES_CHECKER, p, g);
  t.uv_xform = f4(0, 1, 0.3, 0);
  cl_float4 q1[1] = {f4(123.0, 0.7, 2 * p, 0)}, o1[1];
  run_eval(cl, &t, NULL, q1, 1, o1);
  double want[4];
  ref_tiles_box_exact(&t, 0.3, 0.7, 1e-6, p, want); /* rs -> 0 inside a face: a point in s */
  double ss[4];
  ref_tiles_box_sampled(&t, 0.3, 0.7, 1e-6, p, 2048, ss);
  for (int c = 0; c < 3; ++c) {
    assert_true(fabs(ss[c] - want[c]) < 4.0 / 2048);
    if (fabs(o1[0].s[c] - want[c]) > 64 * EPS)
      fail_msg("one-axis footprint channel %d: %.9g, want %.9g", c, o1[0].s[c], want[c]);
  }
}

/* ---- dispatch and errors ---- */

static void test_texture_eval_dispatch(void **state) {
  /* tex_eval: NONE returns color_a anywhere; IMAGE with uv_xform (2, 2, 0.25, 0) equals the
   * nearest lookup at (2u + 0.25, 2v) of the same image; an image after another in the set
   * reads its own texels (offset). */
  wl_cl *cl = wl_test_cl(state);
  wl_texture c = wl_texture_constant(0.2f, 0.4f, 0.6f);
  cl_float4 q[64], out[64], ref[64];
  uint64_t seed = 9;
  for (int i = 0; i < 64; ++i) q[i] = f4(wl_test_rand(&seed) * 4 - 2, wl_test_rand(&seed) * 4 - 2, 0.1, 0);
  run_eval(cl, &c, NULL, q, 64, out);
  for (int i = 0; i < 64; ++i)
    assert_true(out[i].s[0] == 0.2f && out[i].s[1] == 0.4f && out[i].s[2] == 0.6f && out[i].s[3] == 1.0f);
  float *a = random_pixels(5, 3, 41), *b = random_pixels(4, 6, 42);
  wl_texture_set ts;
  wl_texture_set_init(&ts);
  wl_u32 ia, ib;
  char err[ERRN] = "";
  assert_int_equal(wl_texture_set_add_pixels(&ts, 5, 3, a, 0, 0, &ia, err, sizeof err), CL_SUCCESS);
  assert_int_equal(wl_texture_set_add_pixels(&ts, 4, 6, b, WL_TEX_WRAP_MIRROR, 0, &ib, err, sizeof err),
                   CL_SUCCESS);
  assert_int_equal(ib, 1);
  assert_int_equal(ts.images[1].offset, 15);
  assert_int_equal(wl_texture_set_upload(cl, &ts), CL_SUCCESS);
  wl_texture t = wl_texture_image(ib);
  t.uv_xform = f4(2, 2, 0.25, 0);
  run_eval(cl, &t, &ts, q, 64, out);
  for (int i = 0; i < 64; ++i) {
    float s = 2.0f * q[i].s[0] + 0.25f, tt = 2.0f * q[i].s[1];
    int x = ref_wrap(floor(s * 4.0f), 4, WL_TEX_WRAP_MIRROR), y = ref_wrap(floor(tt * 6.0f), 6, WL_TEX_WRAP_MIRROR);
    for (int k = 0; k < 4; ++k) ref[i].s[k] = b[((5 - y) * 4 + x) * 4 + k];
    assert_memory_equal(&out[i], &ref[i], sizeof out[i]);
  }
  wl_texture_set_free(cl, &ts);
  free(a);
  free(b);
}

static void test_texture_load_errors(void **state) {
  /* A missing file, a file that is not an image, an image over max_texels, an unknown wrap
   * mode and an unknown colour space are refused with one line naming the file, and the set
   * is left as it was. */
  (void)state;
  char path[256], bad[256], big[256], err[ERRN];
  tmp_path(path, sizeof path, "missing.png");
  tmp_path(bad, sizeof bad, "garbage.png");
  FILE *f = fopen(bad, "wb");
  assert_non_null(f);
  fputs("this is not a PNG file\n", f);
  fclose(f);
  float px[4 * 4 * 3] = {0};
  write_image("big.exr", 4, 4, 3, px, big, sizeof big);
  wl_texture_set ts;
  wl_texture_set_init(&ts);
  const struct {
    wl_texture_image_desc d;
    cl_int code;
    const char *needle;
  } cases[] = {
      {{path, 0, 0, 0, 0}, WL_ERR_IO, "No such file"},
      {{bad, 0, 0, 0, 0}, WL_ERR_IO, "garbage.png"},
      {{big, 0, 0, 0, 15}, WL_ERR_IO, "16 pixels"},
      {{big, 7, 0, 0, 0}, WL_ERR_SCENE, "wrap"},
      {{big, 0, 9, 0, 0}, WL_ERR_SCENE, "filter"},
      {{big, 0, 0, 5, 0}, WL_ERR_SCENE, "colour space"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    wl_u32 idx = 1234;
    err[0] = '\0';
    cl_int e = wl_texture_set_add_file(&ts, &cases[i].d, &idx, err, sizeof err);
    print_message("case %zu: %s\n", i, err);
    assert_int_equal(e, cases[i].code);
    assert_non_null(strstr(err, cases[i].d.path));
    assert_non_null(strstr(err, cases[i].needle));
    assert_null(strchr(err, '\n'));
    assert_int_equal(idx, 1234);
    assert_int_equal(ts.num_images, 0);
    assert_int_equal(ts.num_texels, 0);
  }
  /* the same big file within the limit loads */
  wl_texture_image_desc ok = {big, 0, 0, 0, 16};
  assert_int_equal(wl_texture_set_add_file(&ts, &ok, NULL, err, sizeof err), CL_SUCCESS);
  assert_int_equal(ts.num_texels, 16);
  wl_texture_set_free(NULL, &ts);
}

/* An emitter whose radiance is a texture: a 2 x 1 m quad 0.5 m above a grey floor, facing
 * down, with a checker of 1 m tiles (x < 1: colour A = (1, 1, 1), x > 1: colour B =
 * (0.2, 0.4, 0.8), times radiance_scale 3), against the same light built as two untextured
 * quads of radiance 3A and 3B. Seen directly the halves are exactly 3A and 3B; the floor lit by
 * next-event estimation (pt) and by photons (pm) must match the two-quad scene within the
 * noise of both images, half by half. A renderer that lit the floor by the texture's mean
 * radiance would put 3 (A + B)/2 on both halves: the halves' difference is checked to be far
 * above the tolerance, so that mistake fails. */
static char *emissive_scene(int textured, const char *integrator, int look_up) {
  char *s = malloc(4096);
  assert_non_null(s);
  const char *cam = look_up
      ? "\"camera\": {\"position\": [1, 0.1, 0.5], \"look_at\": [1, 0.5, 0.5], \"up\": [0, 0, 1],"
        " \"fov_deg\": 30}"
      : "\"camera\": {\"position\": [1, 0.3, -1.6], \"look_at\": [1, 0, 0.5], \"fov_deg\": 40}";
  const char *mats = textured
      ? "{\"name\": \"lamp\", \"type\": \"emitter\", \"radiance_scale\": 3, \"radiance\":"
        " {\"texture\": \"tiles\", \"tile\": 1, \"grout\": 0, \"pattern\": \"checker\","
        " \"color\": [1, 1, 1], \"color_b\": [0.2, 0.4, 0.8]}}"
      : "{\"name\": \"lamp\", \"type\": \"emitter\", \"radiance\": 3},"
        " {\"name\": \"lamp_b\", \"type\": \"emitter\", \"radiance\": [0.6, 1.2, 2.4]}";
  const char *lamps = textured
      ? "{\"type\": \"quad\", \"material\": \"lamp\","
        " \"corners\": [[0, 0.5, 0], [2, 0.5, 0], [2, 0.5, 1], [0, 0.5, 1]]}"
      : "{\"type\": \"quad\", \"material\": \"lamp\","
        " \"corners\": [[0, 0.5, 0], [1, 0.5, 0], [1, 0.5, 1], [0, 0.5, 1]]},"
        " {\"type\": \"quad\", \"material\": \"lamp_b\","
        " \"corners\": [[1, 0.5, 0], [2, 0.5, 0], [2, 0.5, 1], [1, 0.5, 1]]}";
  snprintf(s, 4096,
           "{%s, \"film\": {\"width\": 48, \"height\": 48, \"spp\": 32},"
           " \"integrator\": %s,"
           " \"materials\": [{\"name\": \"grey\", \"type\": \"lambert\", \"albedo\": [0.5, 0.5, 0.5]}, %s],"
           " \"shapes\": [{\"type\": \"quad\", \"material\": \"grey\","
           " \"corners\": [[-4, 0, -4], [-4, 0, 6], [6, 0, 6], [6, 0, -4]]}, %s]}",
           cam, integrator, mats, lamps);
  return s;
}

/* Mean of channel c over the columns [x0, x1) of the 48-wide image a (minus image b, if
 * given), and the standard error of that mean with the pixels taken as independent: for a
 * difference of two renders of the same geometry the smooth shading cancels and the spread is
 * the two renders' noise. */
static void half_mean(const float *a, const float *b, int x0, int x1, int c, double *m,
                      double *se) {
  double s = 0, s2 = 0;
  int n = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = x0; x < x1; ++x) {
      size_t i = 3 * (size_t)(y * 48 + x) + (size_t)c;
      double v = a[i] - (b ? b[i] : 0.0);
      s += v, s2 += v * v, ++n;
    }
  *m = s / n;
  *se = sqrt(fmax(s2 / n - *m * *m, 0) / (n - 1));
}

static void test_texture_emission_lights_like_separate_lights(void **state) {
  wl_cl *cl = wl_test_cl(state);
  /* seen directly: exact texel values times the scale */
  {
    char *json = emissive_scene(1, "{\"type\": \"pt\", \"max_depth\": 1}", 1);
    wl_scene sc;
    wl_render_stats st;
    float *img = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    assert_non_null(strstr(st.options, "-DWL_FEAT_TEXTURES=1"));
    /* the camera 0.4 m below the lamp sees 0.21 m across in 30 degrees: columns near the
     * image's edges are inside one tile each (right = -x with up = +z, looking up +y) */
    for (int y = 16; y < 32; ++y) {
      const float *l = &img[3 * (y * 48 + 4)], *r = &img[3 * (y * 48 + 43)];
      const float a[3] = {3, 3, 3}, b[3] = {0.6f, 1.2f, 2.4f};
      for (int c = 0; c < 3; ++c) {
        /* 1e-4: float rounding of the ray cone's box-filtered tile integral */
        int left_is_a = fabsf(l[c] - a[c]) < 1e-4f * a[c];
        if (!(left_is_a ? fabsf(r[c] - b[c]) < 1e-4f * b[c]
                        : fabsf(l[c] - b[c]) < 1e-4f * b[c] && fabsf(r[c] - a[c]) < 1e-4f * a[c]))
          print_error("row %d channel %d: left %.7g right %.7g\n", y, c, l[c], r[c]);
        assert_true(left_is_a ? fabsf(r[c] - b[c]) < 1e-4f * b[c]
                              : fabsf(l[c] - b[c]) < 1e-4f * b[c] && fabsf(r[c] - a[c]) < 1e-4f * a[c]);
      }
    }
    free(img);
    free(json);
    wl_scene_free(&sc);
  }
  const char *integ[2] = {"{\"type\": \"pt\", \"max_depth\": 2, \"seed\": 1}",
                          "{\"type\": \"pm\", \"max_depth\": 2, \"seed\": 1, \"global_photons\": 400000,"
                          " \"caustic_photons\": 0, \"k\": 100, \"final_gather\": false}"};
  for (int k = 0; k < 2; ++k) {
    float *img[2];
    wl_scene sc[2];
    wl_render_stats st;
    for (int t = 0; t < 2; ++t) {
      char *json = emissive_scene(t, integ[k], 0);
      img[t] = wl_test_render_json(cl, json, NULL, 0, &sc[t], &st);
      free(json);
    }
    for (int h = 0; h < 2; ++h)
      for (int c = 0; c < 3; ++c) {
        double m0, m1, mo, d, sed, unused;
        const int x0 = h ? 26 : 0, x1 = h ? 48 : 22;
        half_mean(img[0], NULL, x0, x1, c, &m0, &unused);
        half_mean(img[1], NULL, x0, x1, c, &m1, &unused);
        half_mean(img[1], img[0], x0, x1, c, &d, &sed);
        half_mean(img[0], NULL, h ? 0 : 26, h ? 22 : 48, c, &mo, &unused);
        /* pm: besides the noise, 3 % for the two photon sets' different density-estimate bias
         * (k = 100) */
        double tol = 4.5 * sed + (k ? 0.03 * m0 : 0);
        print_message("%s half %d channel %d: textured %.5f, two lamps %.5f (diff %.5f, tol "
                      "%.5f), other half %.5f\n", k ? "pm" : "pt", h, c, m1, m0, d, tol, mo);
        assert_true(fabs(d) < tol);
        /* the halves differ (red: 3 against 0.6): lighting by the mean radiance would fail */
        if (c == 0) assert_true(fabs(m0 - mo) > 4 * tol);
      }
    for (int t = 0; t < 2; ++t) {
      free(img[t]);
      wl_scene_free(&sc[t]);
    }
  }
}

/* Ray cones: a black/white checker emitter facing a pinhole camera 2 m away, 32 x 32 pixels
 * over 20 degrees: a pixel's cone there is 2 * 2 tan(10 deg) / 32 = 22 mm wide. With 2 mm
 * tiles one pixel covers about 11 x 11 of them, and the box-filtered checker's value is 1/2 to
 * within (1/2)(tile / width)^2 < 0.005 (the unpaired part of a square over a checker); a
 * point lookup would give 0 or 1. With 0.5 m tiles the footprint is far below a tile, so
 * pixels away from tile edges are exactly 0 or 1 (the filter does not blur what it need not).
 * One sample a pixel, one bounce: the radiance seen is deterministic. */
static void test_texture_ray_cone_filters_fine_checker(void **state) {
  wl_cl *cl = wl_test_cl(state);
  for (int fine = 1; fine >= 0; --fine) {
    char json[2048];
    snprintf(json, sizeof json,
             "{\"camera\": {\"position\": [0, 0, 2], \"look_at\": [0, 0, 0], \"fov_deg\": 20},"
             " \"film\": {\"width\": 32, \"height\": 32, \"spp\": 1},"
             " \"integrator\": {\"type\": \"pt\", \"max_depth\": 1},"
             " \"materials\": [{\"name\": \"lamp\", \"type\": \"emitter\", \"radiance\":"
             " {\"texture\": \"tiles\", \"tile\": %g, \"grout\": 0, \"pattern\": \"checker\","
             " \"color\": [1, 1, 1], \"color_b\": [0, 0, 0]}}],"
             " \"shapes\": [{\"type\": \"quad\", \"material\": \"lamp\","
             " \"corners\": [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]}]}",
             fine ? 0.002 : 0.5);
    wl_scene sc;
    wl_render_stats st;
    float *img = wl_test_render_json(cl, json, NULL, 0, &sc, &st);
    double worst = 0;
    int binary = 0, n = 0;
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x) {
        double v = img[3 * (y * 32 + x)];
        if (fine) {
          worst = fmax(worst, fabs(v - 0.5));
        } else if ((x < 14 || x > 17) && (y < 14 || y > 17)) { /* the view is 0.71 m wide:
                                       the only tile edges in it are x = 0 and y = 0, pixel 16 */
          binary += fabs(v) < 1e-4 || fabs(v - 1) < 1e-4; /* float rounding of the integral */
          ++n;
        }
      }
    if (fine) {
      print_message("2 mm checker: worst |pixel - 1/2| = %.5f\n", worst);
      assert_true(worst < 0.005 + 1e-5);
    } else {
      print_message("0.5 m checker: %d of %d pixels away from the edges are 0 or 1\n", binary, n);
      assert_int_equal(binary, n);
    }
    free(img);
    wl_scene_free(&sc);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_texture_layout_device_matches_host),
      cmocka_unit_test(test_texture_srgb_decode_matches_formula),
      cmocka_unit_test(test_texture_png_is_decoded_exr_is_not),
      cmocka_unit_test(test_texture_uv_orientation_2x2),
      cmocka_unit_test(test_texture_nearest_matches_file_pixels),
      cmocka_unit_test(test_texture_bilinear_matches_double_reference),
      cmocka_unit_test(test_texture_wrap_modes_hand_table),
      cmocka_unit_test(test_texture_mip_levels_match_box_reference),
      cmocka_unit_test(test_texture_trilinear_blends_levels),
      cmocka_unit_test(test_texture_tiles_point_matches_closed_form),
      cmocka_unit_test(test_texture_tiles_box_matches_integral),
      cmocka_unit_test(test_texture_tiles_box_limits),
      cmocka_unit_test(test_texture_eval_dispatch),
      cmocka_unit_test(test_texture_load_errors),
      cmocka_unit_test(test_texture_emission_lights_like_separate_lights),
      cmocka_unit_test(test_texture_ray_cone_filters_fine_checker),
  };
  return cmocka_run_group_tests_name("texture", tests, group_setup, group_teardown);
}
