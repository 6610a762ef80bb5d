/* test_ocean.c: the Tessendorf ocean (host/ocean.c, kernels/ocean.cl) and the "ocean" shape.
 *
 *  - clFFT through the baked plan against a naive DFT in double (32x32 all points, 256x256 a
 *    few points), the forward-backward round trip with the explicit scales;
 *  - Hermitian pairing: an unpacked transform of h~ has an imaginary part at rounding level
 *    (and the packed one does not, so the check can tell);
 *  - statistics: over many seeds the height variance equals 2 sum P(K) within 5 sigma of the
 *    sampling error computed from the spectrum; discrete Parseval per seed; mean height 0;
 *    same seed, same sea at N = 32 and N = 64 (counter-based generator); the JONSWAP grid
 *    variance equals the 1-D integral of S(w) (deep and TMA); spectra point the right way;
 *  - a single mode lies on the grid x = (i - N/2) L/N and moves at phase speed sqrt(g/k)
 *    deep and sqrt(g tanh(kd)/k) at depth d; choppy displacement sharpens crests (J < 1);
 *  - FFT slopes against central differences with the truncation bound from the spectrum;
 *  - tiling: the Fourier series is L-periodic and the scene lattice repeats exactly;
 *  - extremes (wind 0.01..60 m/s, N = 16 and 2048, depth 1e-6 m, choppiness 5, patch 0.5 m
 *    and 2 km, both spectra): no NaN or Inf, folding counted;
 *  - the scene loader: the pool lattice, and bad parameters refused with clear messages;
 *  - the lattice origin: scenes/pool.json's corners exact with 130 062 triangles; an origin
 *    translates the sea (series in double at x - origin); tiling with an origin; snapping
 *    of lattice points onto extent edges.
 * One ocean per size is created in the group setup (a cold plan bake costs seconds).
 */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <assimp/cimport.h>
#include <assimp/scene.h>

#include "image.h"
#include "ocean.h"
#include "scene.h"

#define PI 3.14159265358979323846
#define EPS_F ((double)FLT_EPSILON)
#define FFT_TOL 4.0     /* |fft - dft| <= FFT_TOL eps log2(N^2) |input|_2 */
#define STAT_SIGMAS 5.0 /* sampling tolerance of the variance test */
#define N_SEEDS 64
#define SPEED_REL 1e-3  /* phase speed, relative (float phase of w t) */

/* clFFT 2.12.2 deletes some plan actions through a base pointer of another size
 * (FFTRepo::deletePlan, found by `make sanitize`): a bug inside libclFFT, not in our code,
 * which has no new/delete. Only that check is switched off, for this binary only. */
const char *__asan_default_options(void);
const char *__asan_default_options(void) { return "new_delete_type_mismatch=0"; }
/* clFFT also keeps a copy of each generated kernel's key (FFTRepo::setProgramCode) past
 * clfftTeardown; LeakSanitizer is told to ignore only that allocation site. */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:FFTRepo::setProgramCode\n"; }

typedef struct {
  wl_cl *cl;
  wl_ocean *o32, *o64, *o256;
} fixture;

static wl_ocean_desc desc_phillips(int n, double size_m) {
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  d.resolution = n, d.size_m = size_m, d.wind_speed_mps = 10;
  d.wind_dir[0] = 0.8, d.wind_dir[1] = 0.6;
  d.rms_height_m = 0.5, d.seed = 7;
  return d;
}

static int setup(void **state) {
  fixture *f = calloc(1, sizeof *f);
  *state = f;
  if (!f) return -1;
  if (wl_cl_create(-1, NULL, &f->cl) != CL_SUCCESS) {
    f->cl = NULL;
    return 0;
  }
  wl_ocean_desc d32 = desc_phillips(32, 50), d64 = desc_phillips(64, 100),
                d256 = desc_phillips(256, 100);
  if (wl_ocean_create(f->cl, &d32, &f->o32) || wl_ocean_create(f->cl, &d64, &f->o64) ||
      wl_ocean_create(f->cl, &d256, &f->o256))
    return -1;
  return 0;
}

static int teardown(void **state) {
  fixture *f = *state;
  if (f) {
    wl_ocean_destroy(f->o32);
    wl_ocean_destroy(f->o64);
    wl_ocean_destroy(f->o256);
    wl_cl_destroy(f->cl);
    free(f);
  }
  return 0;
}

static fixture *fx(void **state) {
  fixture *f = *state;
  void *cl = f->cl;
  wl_test_cl(&cl); /* fails (or skips) without a device */
  return f;
}

static void update(wl_ocean *o, const wl_ocean_desc *d) {
  assert_int_equal(wl_ocean_update(o, d), CL_SUCCESS);
}

/* Backward DFT in double at grid point (x, z) of slot `slot` of 4 N^2 complex values. */
static void dft_at(const cl_float2 *in, int n, int slot, int x, int z, double out[2]) {
  const cl_float2 *a = in + (size_t)slot * n * n;
  double re = 0, im = 0;
  for (int m = 0; m < n; ++m)
    for (int k = 0; k < n; ++k) {
      double ph = 2 * PI * (double)(((long)k * x + (long)m * z) % n) / n;
      double c = cos(ph), s = sin(ph), ar = a[m * n + k].s[0], ai = a[m * n + k].s[1];
      re += ar * c - ai * s, im += ar * s + ai * c;
    }
  out[0] = re, out[1] = im;
}

static cl_float2 *random_data(int n, uint64_t seed, double *norm2) {
  size_t total = 4 * (size_t)n * n;
  cl_float2 *d = malloc(total * sizeof *d);
  assert_non_null(d);
  double s2 = 0;
  for (size_t i = 0; i < total; ++i) {
    d[i].s[0] = (float)(2 * wl_test_rand(&seed) - 1), d[i].s[1] = (float)(2 * wl_test_rand(&seed) - 1);
    if (i < (size_t)n * n) s2 += d[i].s[0] * d[i].s[0] + d[i].s[1] * d[i].s[1];
  }
  *norm2 = sqrt(s2); /* of slot 0; all slots have the same distribution */
  return d;
}

static void check_fft_points(wl_ocean *o, int all_points) {
  int n = wl_ocean_resolution(o);
  double norm;
  cl_float2 *in = random_data(n, 11 + (uint64_t)n, &norm), *out;
  size_t total = 4 * (size_t)n * n;
  out = malloc(total * sizeof *out);
  assert_non_null(out);
  memcpy(out, in, total * sizeof *out);
  assert_int_equal(wl_ocean_transform(o, 0, out), CL_SUCCESS);
  double tol = FFT_TOL * EPS_F * log2((double)n * n) * norm * 1.5, worst = 0;
  int pts[][2] = {{0, 0}, {1, 0}, {0, 1}, {n - 1, n - 1}, {n / 2, n / 3}, {17 % n, 5}};
  int npts = all_points ? n * n : (int)(sizeof pts / sizeof *pts);
  for (int slot = 0; slot < 4; ++slot)
    for (int p = 0; p < npts; ++p) {
      int x = all_points ? p % n : pts[p][0], z = all_points ? p / n : pts[p][1];
      double ref[2];
      dft_at(in, n, slot, x, z, ref);
      const cl_float2 *v = &out[(size_t)slot * n * n + (size_t)z * n + x];
      double e = fmax(fabs(v->s[0] - ref[0]), fabs(v->s[1] - ref[1]));
      if (e > worst) worst = e;
    }
  if (worst > tol) fail_msg("N=%d: |clFFT - DFT| = %g > %g", n, worst, tol);
  free(in);
  free(out);
}

static void test_ocean_fft_matches_dft_32(void **state) {
  /* every point of all four batched 32x32 backward transforms equals the double DFT */
  check_fft_points(fx(state)->o32, 1);
}

static void test_ocean_fft_matches_dft_256_spot(void **state) {
  /* six points of each 256x256 transform equal the double DFT */
  check_fft_points(fx(state)->o256, 0);
}

static void test_ocean_fft_round_trip(void **state) {
  /* forward (scale 1/N^2) then backward (scale 1) gives the input back */
  wl_ocean *o = fx(state)->o64;
  int n = wl_ocean_resolution(o);
  double norm;
  cl_float2 *in = random_data(n, 99, &norm);
  size_t total = 4 * (size_t)n * n;
  cl_float2 *d = malloc(total * sizeof *d);
  assert_non_null(d);
  memcpy(d, in, total * sizeof *d);
  assert_int_equal(wl_ocean_transform(o, 1, d), CL_SUCCESS);
  assert_int_equal(wl_ocean_transform(o, 0, d), CL_SUCCESS);
  double worst = 0, tol = 2 * FFT_TOL * EPS_F * log2((double)n * n);
  for (size_t i = 0; i < total; ++i)
    for (int c = 0; c < 2; ++c) worst = fmax(worst, fabs(d[i].s[c] - in[i].s[c]));
  if (worst > tol) fail_msg("round trip error %g > %g (values in [-1,1])", worst, tol);
  free(in);
  free(d);
}

/* Evaluates o at t into height/raw arrays (caller frees). */
static void eval(wl_ocean *o, double t, wl_ocean_fields *f) {
  assert_int_equal(wl_ocean_evaluate(o, t, f), CL_SUCCESS);
}

static void test_ocean_heights_are_real(void **state) {
  /* unpacked h~ transforms to a real field: max |Im| at rounding level; packed it is not */
  wl_ocean *o = fx(state)->o64;
  int n = wl_ocean_resolution(o);
  size_t nn = (size_t)n * n;
  wl_ocean_desc d = desc_phillips(64, 100);
  update(o, &d);
  cl_float2 *raw = malloc(4 * nn * sizeof *raw), *spec = malloc(4 * nn * sizeof *spec);
  assert_non_null(raw);
  assert_non_null(spec);
  wl_ocean_set_packed(o, 0);
  assert_int_equal(wl_ocean_read_spectrum(o, 1.5, spec), CL_SUCCESS);
  wl_ocean_fields f = {0};
  f.raw = raw;
  eval(o, 1.5, &f);
  wl_ocean_set_packed(o, 1);
  double s2 = 0, max_re = 0, max_im = 0;
  for (size_t i = 0; i < nn; ++i) s2 += spec[i].s[0] * spec[i].s[0] + spec[i].s[1] * spec[i].s[1];
  for (size_t i = 0; i < nn; ++i)
    max_re = fmax(max_re, fabs(raw[i].s[0])), max_im = fmax(max_im, fabs(raw[i].s[1]));
  double tol = FFT_TOL * EPS_F * log2((double)nn) * sqrt(s2);
  if (max_im > tol) fail_msg("max |Im h| = %g > %g (max |Re h| = %g)", max_im, tol, max_re);
  assert_true(max_re > 1e3 * tol); /* a real, nonzero sea */
  eval(o, 1.5, &f);                /* packed: Im carries dh/dx, far above rounding */
  double packed_im = 0;
  for (size_t i = 0; i < nn; ++i) packed_im = fmax(packed_im, fabs(raw[i].s[1]));
  assert_true(packed_im > 1e3 * tol);
  free(raw);
  free(spec);
}

static void test_ocean_variance_matches_spectrum(void **state) {
  /* mean over seeds of the grid variance = 2 sum P within STAT_SIGMAS sampling sigmas; each
   * seed's grid variance = sum |h~|^2 (discrete Parseval); grid mean 0 (DC is zero) */
  wl_ocean *o = fx(state)->o64;
  int n = 64;
  size_t nn = (size_t)n * n;
  float *h = malloc(nn * sizeof *h);
  cl_float2 *spec = malloc(4 * nn * sizeof *spec);
  assert_non_null(h);
  assert_non_null(spec);
  wl_ocean_desc d = desc_phillips(n, 100);
  update(o, &d);
  double expected = wl_ocean_variance(o);
  assert_float_equal(expected, 0.25, 1e-9); /* rms_height_m = 0.5 */
  /* sampling sigma: pairs {K,-K} contribute 2|h~(K)|^2, exponential of mean V = P(K)+P(-K) */
  double sum_p = 0, sum_v2 = 0;
  for (int m = -n / 2; m < n / 2; ++m)
    for (int k = -n / 2; k < n / 2; ++k) sum_p += wl_ocean_mode_variance(&d, k, m);
  double scale = expected / (2 * sum_p);
  for (int m = -n / 2; m < n / 2; ++m)
    for (int k = -n / 2; k < n / 2; ++k) {
      double v = scale * (wl_ocean_mode_variance(&d, k, m) + wl_ocean_mode_variance(&d, -k, -m));
      sum_v2 += v * v / 2; /* each pair counted twice over the grid */
    }
  double sigma = 2 * sqrt(sum_v2) / sqrt((double)N_SEEDS);
  double mean_var = 0;
  wl_ocean_set_packed(o, 0);
  for (int s = 0; s < N_SEEDS; ++s) {
    d.seed = 1000u + (uint32_t)s;
    update(o, &d);
    wl_ocean_fields f = {0};
    f.height = h;
    eval(o, 0.0, &f);
    assert_int_equal(wl_ocean_read_spectrum(o, 0.0, spec), CL_SUCCESS);
    double sum = 0, sum2 = 0, spec2 = 0, amax = 0;
    for (size_t i = 0; i < nn; ++i) {
      sum += h[i], sum2 += (double)h[i] * h[i], amax = fmax(amax, fabs(h[i]));
      spec2 += (double)spec[i].s[0] * spec[i].s[0] + (double)spec[i].s[1] * spec[i].s[1];
    }
    double mean = sum / nn, var = sum2 / nn;
    /* mean: float rounding of N^2 terms of size amax */
    if (fabs(mean) > 16 * EPS_F * amax * log2((double)nn))
      fail_msg("seed %d: mean height %g", s, mean);
    if (fabs(var - spec2) > 1e-4 * spec2) fail_msg("seed %d: Parseval %g vs %g", s, var, spec2);
    mean_var += var / N_SEEDS;
  }
  wl_ocean_set_packed(o, 1);
  if (fabs(mean_var - expected) > STAT_SIGMAS * sigma)
    fail_msg("mean variance %g, expected %g +- %g", mean_var, expected, STAT_SIGMAS * sigma);
  free(h);
  free(spec);
}

static void test_ocean_same_seed_same_sea(void **state) {
  /* a mode's h~ (unpacked, (-1)^(n+m) h~) is the same at N = 32 and N = 64 for one L */
  fixture *f = fx(state);
  wl_ocean_desc a = desc_phillips(32, 100), b = desc_phillips(64, 100);
  a.rms_height_m = b.rms_height_m = 0, a.amplitude = b.amplitude = 1e-3; /* no rescale */
  update(f->o32, &a);
  update(f->o64, &b);
  cl_float2 *sa = malloc(4 * 32 * 32 * sizeof *sa), *sb = malloc(4 * 64 * 64 * sizeof *sb);
  assert_non_null(sa);
  assert_non_null(sb);
  wl_ocean_set_packed(f->o32, 0);
  wl_ocean_set_packed(f->o64, 0);
  assert_int_equal(wl_ocean_read_spectrum(f->o32, 0.7, sa), CL_SUCCESS);
  assert_int_equal(wl_ocean_read_spectrum(f->o64, 0.7, sb), CL_SUCCESS);
  wl_ocean_set_packed(f->o32, 1);
  wl_ocean_set_packed(f->o64, 1);
  int compared = 0;
  for (int m = -15; m < 16; ++m)
    for (int k = -15; k < 16; ++k) {
      size_t ia = (size_t)((m + 32) % 32) * 32 + (size_t)((k + 32) % 32);
      size_t ib = (size_t)((m + 64) % 64) * 64 + (size_t)((k + 64) % 64);
      for (int c = 0; c < 2; ++c)
        if (fabs(sa[ia].s[c] - sb[ib].s[c]) > 1e-6 * (fabs(sa[ia].s[c]) + 1e-30))
          fail_msg("mode (%d,%d): %g vs %g", k, m, sa[ia].s[c], sb[ib].s[c]);
      compared += sa[ia].s[0] != 0;
    }
  assert_true(compared > 500);
  free(sa);
  free(sb);
}

/* Phase of a single mode (n, m) from the projection of h onto cos and sin of K.x. */
static double mode_phase(const float *h, int nres, double size_m, int mn, int mm) {
  double c = 0, s = 0, dx = size_m / nres, dk = 2 * PI / size_m;
  for (int j = 0; j < nres; ++j)
    for (int i = 0; i < nres; ++i) {
      double kx = dk * mn * (i - nres / 2) * dx + dk * mm * (j - nres / 2) * dx;
      c += h[j * nres + i] * cos(kx), s += h[j * nres + i] * sin(kx);
    }
  return atan2(-s, c); /* h = A cos(K.x + phi) */
}

static void check_dispersion(wl_ocean *o, double depth_m) {
  int n = wl_ocean_resolution(o), mn = 3, mm = 2;
  double size_m = 100, amp = 0.5;
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  d.resolution = n, d.size_m = size_m, d.spectrum = WL_OCEAN_SINGLE, d.amplitude = amp;
  d.mode_n = mn, d.mode_m = mm, d.depth_m = depth_m;
  update(o, &d);
  size_t nn = (size_t)n * n;
  float *h0 = malloc(nn * sizeof *h0), *h1 = malloc(nn * sizeof *h1);
  assert_non_null(h0);
  assert_non_null(h1);
  double k = 2 * PI / size_m * hypot(mn, mm);
  double w = depth_m > 0 ? sqrt(9.81 * k * tanh(k * depth_m)) : sqrt(9.81 * k);
  double t0 = 2.0, dt = 1.0 / w; /* phase advance 1 rad: no 2 pi ambiguity */
  wl_ocean_fields f = {0};
  f.height = h0;
  eval(o, t0, &f);
  f.height = h1;
  eval(o, t0 + dt, &f);
  /* the grid convention: h(x_i) = A cos(K.x + w t) at x = (i - N/2) L/N */
  double dx = size_m / n, dk = 2 * PI / size_m, worst = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double ph = dk * (mn * (i - n / 2) + mm * (j - n / 2)) * dx + w * t0;
      worst = fmax(worst, fabs(h0[j * n + i] - amp * cos(ph)));
    }
  if (worst > 1e-4 * amp * (1 + w * t0)) fail_msg("single mode off the grid by %g", worst);
  double dphi = mode_phase(h1, n, size_m, mn, mm) - mode_phase(h0, n, size_m, mn, mm);
  dphi = remainder(dphi, 2 * PI);
  double speed = dphi / dt / k, expect = w / k;
  double deep = sqrt(9.81 / k);
  if (fabs(speed - expect) > SPEED_REL * expect)
    fail_msg("depth %g: phase speed %g, expected %g", depth_m, speed, expect);
  if (depth_m > 0) assert_true(expect < 0.9 * deep); /* the test distinguishes depths */
  free(h0);
  free(h1);
}

static void test_ocean_dispersion_deep(void **state) {
  /* a single mode advances at sqrt(g/k) in deep water, on the documented grid */
  check_dispersion(fx(state)->o64, 0);
}

static void test_ocean_dispersion_finite_depth(void **state) {
  /* at depth 2 m the mode advances at sqrt(g tanh(kd)/k) */
  check_dispersion(fx(state)->o64, 2.0);
}

static void test_ocean_slopes_match_finite_differences(void **state) {
  /* FFT slopes = central differences within the truncation bound sum |h~| k^3 dx^2 / 6
   * plus the float rounding of the differenced heights; normals = normalize(-hx, 1, -hz) */
  wl_ocean *o = fx(state)->o64;
  int n = 64;
  size_t nn = (size_t)n * n;
  wl_ocean_desc d = desc_phillips(n, 100);
  d.cutoff_m = 100.0 / 64 * 3; /* damp the short waves so the bound is meaningful */
  update(o, &d);
  float *h = malloc(nn * sizeof *h), *sl = malloc(2 * nn * sizeof *sl);
  wl_f4 *nr = malloc(nn * sizeof *nr);
  cl_float2 *spec = malloc(4 * nn * sizeof *spec);
  assert_non_null(h);
  assert_non_null(sl);
  assert_non_null(nr);
  assert_non_null(spec);
  wl_ocean_set_packed(o, 0);
  assert_int_equal(wl_ocean_read_spectrum(o, 3.0, spec), CL_SUCCESS);
  wl_ocean_set_packed(o, 1);
  wl_ocean_fields f = {0};
  f.height = h, f.slope = sl, f.normal = nr;
  eval(o, 3.0, &f);
  double dx = 100.0 / n, dk = 2 * PI / 100.0, bx = 0, bz = 0, habs = 0;
  for (int m = 0; m < n; ++m)
    for (int k = 0; k < n; ++k) {
      double a = hypot(spec[m * n + k].s[0], spec[m * n + k].s[1]);
      double kx = dk * (k < n / 2 ? k : k - n), kz = dk * (m < n / 2 ? m : m - n);
      bx += a * fabs(kx * kx * kx), bz += a * fabs(kz * kz * kz), habs += a;
    }
  double round = 8 * EPS_F * log2((double)nn) * habs / dx;
  double tol_x = bx * dx * dx / 6 + round, tol_z = bz * dx * dx / 6 + round, worst = 0;
  double smax = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int ip = (i + 1) % n, im = (i + n - 1) % n, jp = (j + 1) % n, jm = (j + n - 1) % n;
      double fx_ = (h[j * n + ip] - h[j * n + im]) / (2 * dx);
      double fz_ = (h[jp * n + i] - h[jm * n + i]) / (2 * dx);
      double ex = fabs(fx_ - sl[2 * (j * n + i)]), ez = fabs(fz_ - sl[2 * (j * n + i) + 1]);
      if (ex > tol_x || ez > tol_z)
        fail_msg("(%d,%d): slope error %g/%g > %g/%g", i, j, ex, ez, tol_x, tol_z);
      worst = fmax(worst, fmax(ex, ez));
      smax = fmax(smax, fabs(sl[2 * (j * n + i)]));
      double nx = -sl[2 * (j * n + i)], nz = -sl[2 * (j * n + i) + 1];
      double l = sqrt(nx * nx + 1 + nz * nz);
      const wl_f4 *v = &nr[j * n + i];
      assert_float_equal(v->s[0], nx / l, 1e-5);
      assert_float_equal(v->s[1], 1 / l, 1e-5);
      assert_float_equal(v->s[2], nz / l, 1e-5);
    }
  print_message("slopes: max %g, worst error %g, bound %g\n", smax, worst, tol_x);
  assert_true(smax > 5 * tol_x); /* the slopes are far from zero: the check is not vacuous */
  free(h);
  free(sl);
  free(nr);
  free(spec);
}

static void test_ocean_choppy_sharpens_crests(void **state) {
  /* h = A cos(kx): disp_x = -lambda A sin(kx), J = 1 - lambda A k cos(kx) (< 1 at crests),
   * and the normal is the cross product of the displaced tangents */
  wl_ocean *o = fx(state)->o64;
  int n = 64, mn = 4;
  double size_m = 64, amp = 0.3, lambda = 1.5;
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  d.resolution = n, d.size_m = size_m, d.spectrum = WL_OCEAN_SINGLE, d.amplitude = amp;
  d.mode_n = mn, d.choppiness = lambda;
  update(o, &d);
  size_t nn = (size_t)n * n;
  float *h = malloc(nn * sizeof *h), *disp = malloc(2 * nn * sizeof *disp);
  float *jac = malloc(nn * sizeof *jac);
  assert_non_null(h);
  assert_non_null(disp);
  assert_non_null(jac);
  wl_ocean_fields f = {0};
  f.height = h, f.disp = disp, f.jacobian = jac;
  eval(o, 0.0, &f);
  double k = 2 * PI / size_m * mn, dx = size_m / n;
  for (int i = 0; i < n; ++i) {
    double x = (i - n / 2) * dx;
    assert_float_equal(h[i], amp * cos(k * x), 1e-5);
    assert_float_equal(disp[2 * i], -lambda * amp * sin(k * x), 1e-5);
    assert_float_equal(disp[2 * i + 1], 0, 1e-5);
    assert_float_equal(jac[i], 1 - lambda * amp * k * cos(k * x), 1e-5);
  }
  assert_int_equal(f.num_folded, 0); /* lambda A k = 0.18 < 1 */
  free(h);
  free(disp);
  free(jac);
}

static void test_ocean_patch_tiles_seamlessly(void **state) {
  /* the Fourier series of the spectrum has period L, and the grid's first column equals the
   * series one period past it */
  wl_ocean *o = fx(state)->o32;
  int n = 32;
  size_t nn = (size_t)n * n;
  wl_ocean_desc d = desc_phillips(n, 50);
  update(o, &d);
  cl_float2 *spec = malloc(4 * nn * sizeof *spec);
  float *h = malloc(nn * sizeof *h);
  assert_non_null(spec);
  assert_non_null(h);
  wl_ocean_set_packed(o, 0);
  assert_int_equal(wl_ocean_read_spectrum(o, 0.3, spec), CL_SUCCESS);
  wl_ocean_set_packed(o, 1);
  wl_ocean_fields f = {0};
  f.height = h;
  eval(o, 0.3, &f);
  double dk = 2 * PI / 50, amax = 0, habs = 0;
  for (size_t i = 0; i < nn; ++i) habs += hypot(spec[i].s[0], spec[i].s[1]);
  for (int j = 0; j < n; j += 5) {
    double z = (j - n / 2) * 50.0 / n, x0 = -25.0, val[2] = {0, 0};
    for (int rep = 0; rep < 2; ++rep) {
      double x = x0 + rep * 50.0;
      for (int m = 0; m < n; ++m)
        for (int k = 0; k < n; ++k) {
          int kn = k < n / 2 ? k : k - n, mm = m < n / 2 ? m : m - n;
          double sg = ((k + m) & 1) ? -1 : 1; /* undo the (-1)^(n+m) of the spectrum */
          double ph = dk * (kn * x + mm * z);
          const cl_float2 *a = &spec[m * n + k];
          val[rep] += sg * (a->s[0] * cos(ph) - a->s[1] * sin(ph));
        }
    }
    assert_float_equal(val[0], val[1], 1e-9 * habs);
    assert_float_equal(h[j * n], val[1], 1e-5 * habs);
    amax = fmax(amax, fabs(val[0]));
  }
  assert_true(amax > 0.01);
  free(spec);
  free(h);
}

/* True when every float of a is finite. */
static int all_finite(const float *a, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!isfinite(a[i])) return 0;
  return 1;
}

static void check_finite(wl_ocean *o, const wl_ocean_desc *d, size_t *folded) {
  update(o, d);
  int n = wl_ocean_resolution(o);
  size_t nn = (size_t)n * n;
  float *h = malloc(nn * sizeof *h), *sl = malloc(2 * nn * sizeof *sl);
  float *dp = malloc(2 * nn * sizeof *dp), *jac = malloc(nn * sizeof *jac);
  wl_f4 *nr = malloc(nn * sizeof *nr);
  assert_true(h && sl && dp && jac && nr);
  wl_ocean_fields f = {0};
  f.height = h, f.slope = sl, f.disp = dp, f.jacobian = jac, f.normal = nr;
  eval(o, 12.5, &f);
  int ok = all_finite(h, nn) && all_finite(sl, 2 * nn) && all_finite(dp, 2 * nn) &&
           all_finite(jac, nn) && all_finite((const float *)nr, 4 * nn);
  if (!ok)
    fail_msg("NaN/Inf: N=%d size %g wind %g depth %g chop %g spectrum %d", n, d->size_m,
             d->wind_speed_mps, d->depth_m, d->choppiness, d->spectrum);
  for (size_t i = 0; i < nn; ++i) {
    double l = sqrt((double)nr[i].s[0] * nr[i].s[0] + (double)nr[i].s[1] * nr[i].s[1] +
                    (double)nr[i].s[2] * nr[i].s[2]);
    if (fabs(l - 1) > 1e-5) fail_msg("normal %zu has length %g", i, l);
  }
  if (folded) *folded = f.num_folded;
  free(h), free(sl), free(dp), free(jac), free(nr);
}

static void test_ocean_extremes_finite(void **state) {
  /* extreme winds, depths, choppiness and patch sizes give finite fields and unit normals;
   * choppiness 5 at 30 m/s folds (J < 0 reported) */
  fixture *f = fx(state);
  static const struct {
    double wind, size, depth, chop;
    int spectrum;
  } cases[] = {
      {0.01, 100, 0, 0, 0},   {0.5, 100, 0, 1, 0},  {30, 100, 0, 1, 0},   {60, 100, 0, 1, 0},
      {10, 100, 1e-6, 1, 0},  {10, 0.5, 0, 1, 0},   {10, 2000, 0, 1, 0},  {0.01, 100, 0, 1, 1},
      {0.5, 100, 0, 1, 1},    {30, 100, 0, 1, 1},   {60, 2000, 0, 1, 1},  {10, 100, 1e-6, 1, 1},
      {10, 0.5, 5, 1, 1},     {30, 2000, 1e-6, 5, 1},
  };
  for (size_t i = 0; i < sizeof cases / sizeof *cases; ++i) {
    wl_ocean_desc d = desc_phillips(64, cases[i].size);
    d.wind_speed_mps = cases[i].wind, d.depth_m = cases[i].depth;
    d.choppiness = cases[i].chop, d.spectrum = cases[i].spectrum, d.rms_height_m = 0;
    if (d.spectrum == WL_OCEAN_PHILLIPS) d.rms_height_m = 0; /* the wind's default Hs */
    check_finite(f->o64, &d, NULL);
  }
  wl_ocean_desc d = desc_phillips(64, 100);
  d.wind_speed_mps = 30, d.choppiness = 5, d.rms_height_m = 0;
  size_t folded = 0;
  check_finite(f->o64, &d, &folded);
  if (folded == 0) fail_msg("choppiness 5 at 30 m/s: no folded point reported");
  d.choppiness = 0;
  check_finite(f->o64, &d, &folded);
  assert_int_equal(folded, 0);
}

static void test_ocean_extreme_sizes(void **state) {
  /* N = 16 and N = 2048 create, evaluate to finite fields, and destroy cleanly */
  fixture *f = fx(state);
  int sizes[] = {16, 2048};
  for (int s = 0; s < 2; ++s) {
    wl_ocean_desc d = desc_phillips(sizes[s], 200);
    d.choppiness = 1;
    wl_ocean *o = NULL;
    double t0 = wl_now();
    assert_int_equal(wl_ocean_create(f->cl, &d, &o), CL_SUCCESS);
    check_finite(o, &d, NULL);
    print_message("ocean N=%d: create + evaluate %.2f s\n", sizes[s], wl_now() - t0);
    wl_ocean_destroy(o);
  }
}

static void test_ocean_desc_refused(void **state) {
  /* the library refuses bad descs with a reason naming the field */
  (void)state;
  char err[256];
  wl_ocean_desc d = desc_phillips(100, 10);
  assert_int_equal(wl_ocean_validate(&d, err, sizeof err), WL_ERR_ARGS);
  assert_non_null(strstr(err, "resolution"));
  d = desc_phillips(64, -1);
  assert_int_equal(wl_ocean_validate(&d, err, sizeof err), WL_ERR_ARGS);
  assert_non_null(strstr(err, "size"));
  d = desc_phillips(64, 10);
  d.wind_speed_mps = NAN;
  assert_int_equal(wl_ocean_validate(&d, err, sizeof err), WL_ERR_ARGS);
  assert_non_null(strstr(err, "wind_speed"));
  d = desc_phillips(4096, 10);
  assert_int_equal(wl_ocean_validate(&d, err, sizeof err), WL_ERR_ARGS);
  d = desc_phillips(64, 10);
  assert_int_equal(wl_ocean_validate(&d, err, sizeof err), 0);
}

/* ---- the scene shape */

#define OCEAN_SCENE(shape)                                                                    \
  "{\"camera\":{\"position\":[0,2,-5],\"look_at\":[0,0,0],\"fov_deg\":50},"                   \
  "\"film\":{\"width\":32,\"height\":32,\"spp\":1},"                                          \
  "\"materials\":[{\"name\":\"water\",\"type\":\"dielectric\"}],"                             \
  "\"shapes\":[" shape "]}"

static void test_ocean_scene_pool_lattice(void **state) {
  /* N = 256 over exactly 4 m: a 257 x 257 lattice (both edges), 131072 triangles */
  (void)state;
  wl_scene s;
  char err[512] = "";
  int rc = wl_scene_load_string(
      OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":256,\"size\":4,"
                  "\"extent\":[-2,-2,2,2],\"y\":-0.1}"),
      "pool.json", ".", NULL, 0, &s, err, sizeof err);
  if (rc) fail_msg("%s", err);
  assert_int_equal(s.num_oceans, 1);
  assert_int_equal(s.num_tris, 131072);
  assert_int_equal(s.oceans[0].nx, 257);
  assert_int_equal(s.oceans[0].first_i, -128);
  assert_float_equal(s.pos[0].s[0], -2.0f, 1e-6);
  assert_float_equal(s.pos[256].s[0], 2.0f, 1e-6);
  assert_float_equal(s.pos[0].s[1], -0.1f, 1e-6);
  wl_scene_free(&s);
}

static void test_ocean_scene_bad_parameters(void **state) {
  /* N = 100, size -1, NaN wind through --set, both a and rms_height: clear messages */
  (void)state;
  static const struct {
    const char *shape, *set, *msg;
  } cases[] = {
      {"\"resolution\":100,\"size\":4", NULL,
       "shapes[0].resolution: expected a power of two in [16,2048], got 100"},
      {"\"resolution\":64,\"size\":-1", NULL, "shapes[0].size: expected a number in (0,"},
      {"\"resolution\":64,\"size\":4", "shapes[0].wind_speed=NaN",
       "--set shapes[0].wind_speed=NaN: shapes[0].wind_speed: expected a number in (0,100]"},
      {"\"resolution\":64,\"size\":4,\"a\":1,\"rms_height\":1", NULL, "not both"},
      {"\"resolution\":4096,\"size\":4", NULL, "shapes[0].resolution: expected an integer"},
      {"\"resolution\":64,\"size\":4,\"spectrum\":\"pm\"", NULL, "shapes[0].spectrum"},
      {"\"resolution\":64,\"size\":4,\"extent\":[0,0,0.01,0.01]", NULL, "narrower than one"},
      {"\"resolution\":64,\"size\":4,\"origin\":[1]", NULL,
       "shapes[0].origin: expected 2 numbers in [-1000000,1000000]"},
      {"\"resolution\":64,\"size\":4,\"origin\":[0,0]", "shapes[0].origin=[0,1e999]",
       "--set shapes[0].origin=[0,1e999]: shapes[0].origin: expected 2 numbers"},
      {"\"resolution\":16,\"size\":1.6,\"origin\":[0.05,0],\"extent\":[0.1,0,0.2,1]", NULL,
       "shapes[0].extent: narrower than one grid cell (0.1 m) between lattice points"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof *cases; ++i) {
    char text[1024], err[512] = "";
    snprintf(text, sizeof text,
             OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",%s}"), cases[i].shape);
    wl_scene s;
    const char *sets[1] = {cases[i].set};
    int rc = wl_scene_load_string(text, "x.json", ".", cases[i].set ? sets : NULL,
                                  cases[i].set ? 1 : 0, &s, err, sizeof err);
    if (rc != WL_ERR_SCENE || !strstr(err, cases[i].msg))
      fail_msg("case %zu: rc %d, message '%s', expected '%s'", i, rc, err, cases[i].msg);
  }
}

static void test_ocean_apply_tiles_scene(void **state) {
  /* an extent of two patches along x: columns c and c + N carry identical vertices (shifted
   * by L) and unit normals; heights are nonzero */
  fixture *f = fx(state);
  wl_scene s;
  char err[512] = "";
  int rc = wl_scene_load_string(
      OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":32,\"size\":50,"
                  "\"extent\":[-25,-10,75,10],\"choppiness\":1,\"rms_height\":0.5}"),
      "tile.json", ".", NULL, 0, &s, err, sizeof err);
  if (rc) fail_msg("%s", err);
  const wl_scene_ocean *so = &s.oceans[0];
  assert_int_equal(so->nx, 65);
  assert_int_equal(wl_ocean_update(f->o32, &so->desc), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&s, 0, f->o32, 1.0), CL_SUCCESS);
  double hmax = 0;
  for (size_t r = 0; r < so->nz; ++r)
    for (size_t c = 0; c + 32 < so->nx; ++c) {
      const wl_f4 *a = &s.pos[so->first_vert + r * so->nx + c], *b = a + 32;
      assert_float_equal(b->s[0] - a->s[0], 50.0, 1e-4);
      assert_float_equal(b->s[1], a->s[1], 0);
      assert_float_equal(b->s[2], a->s[2], 0);
      const wl_f4 *na = &s.nrm[so->first_vert + r * so->nx + c];
      assert_float_equal(na->s[0] * na->s[0] + na->s[1] * na->s[1] + na->s[2] * na->s[2], 1,
                         1e-5);
      hmax = fmax(hmax, fabs(a->s[1]));
    }
  assert_true(hmax > 0.1);
  assert_true(s.bounds_max[1] > 0.1);
  wl_scene_free(&s);
}

static void test_ocean_apply_updates_sun_power(void **state) {
  /* moving the lattice to the sea moves the bounds, and a sun's power follows them:
   * mean(E) pi R^2 with R half the new bounds' diagonal (the point light's stays) */
  fixture *f = fx(state);
  wl_scene s;
  char err[512] = "";
  int rc = wl_scene_load_string(
      "{\"camera\":{\"position\":[0,2,-5],\"look_at\":[0,0,0],\"fov_deg\":50},"
      "\"film\":{\"width\":32,\"height\":32,\"spp\":1},"
      "\"materials\":[{\"name\":\"water\",\"type\":\"dielectric\"}],"
      "\"shapes\":[{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":32,"
      "\"size\":50,\"extent\":[-25,-25,25,25],\"choppiness\":1,\"rms_height\":0.5}],"
      "\"lights\":[{\"type\":\"sun\",\"elevation_deg\":30,\"irradiance\":[600,900,1200]},"
      "{\"type\":\"point\",\"position\":[0,5,0],\"intensity\":10}]}",
      "sun.json", ".", NULL, 0, &s, err, sizeof err);
  if (rc) fail_msg("%s", err);
  assert_int_equal(s.num_lights, 2);
  assert_float_equal(s.bounds_max[1] - s.bounds_min[1], 0, 0); /* flat placeholder */
  float flat_power = s.lights[0].power, point_power = s.lights[1].power;
  assert_int_equal(wl_ocean_update(f->o32, &s.oceans[0].desc), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&s, 0, f->o32, 1.0), CL_SUCCESS);
  assert_true(s.bounds_max[1] - s.bounds_min[1] > 0.1);
  double d2 = 0;
  for (int a = 0; a < 3; ++a)
    d2 += ((double)s.bounds_max[a] - s.bounds_min[a]) * ((double)s.bounds_max[a] - s.bounds_min[a]);
  double want = 900 * PI * 0.25 * d2;
  assert_float_equal(s.lights[0].power, want, 1e-6 * want);
  assert_true(s.lights[0].power != flat_power);
  assert_true(s.lights[1].power == point_power);
  wl_scene_free(&s);
}

/* Runs `waterlight ocean ARGS` ($WL_BIN, default build/waterlight; the command is the
 * binary's, not the library's) with its output discarded; returns the exit code. */
static int run_ocean(const char *args) {
  const char *bin = getenv("WL_BIN");
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "%s ocean %s > /dev/null 2>&1", bin && *bin ? bin : "build/waterlight",
           args);
  int st = system(cmd);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void test_ocean_cli_exports(void **state) {
  /* `ocean --export` writes a PLY and an OBJ that Assimp reads back with the lattice's
   * vertex and face counts and the applied heights, and a 4-channel N x N EXR whose height
   * channel is the device's heights; bad arguments exit with 2 */
  fixture *f = fx(state);
  mkdir("build", 0777); /* present under make's default BUILD, not always otherwise */
  mkdir("build/tests", 0777);
  FILE *sf = fopen("build/tests/ocean_cli.json", "w");
  assert_non_null(sf);
  fputs(OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":32,"
                    "\"size\":20,\"extent\":[-10,-10,30,10],\"choppiness\":1,"
                    "\"rms_height\":0.3,\"time\":0.5}"),
        sf);
  fclose(sf);
  assert_int_equal(run_ocean("build/tests/ocean_cli.json --frame 12 --fps 24 --export "
                             "build/tests/ocean_cli.ply --export build/tests/ocean_cli.obj "
                             "--export build/tests/ocean_cli.exr"),
                   0);
  wl_scene s;
  char err[512] = "";
  assert_int_equal(wl_scene_load("build/tests/ocean_cli.json", NULL, 0, &s, err, sizeof err), 0);
  assert_int_equal(wl_ocean_update(f->o32, &s.oceans[0].desc), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&s, 0, f->o32, 0.5 + 12.0 / 24), CL_SUCCESS);
  const char *meshes[] = {"build/tests/ocean_cli.ply", "build/tests/ocean_cli.obj"};
  for (int k = 0; k < 2; ++k) {
    const struct aiScene *sc = aiImportFile(meshes[k], 0);
    if (!sc) fail_msg("%s: %s", meshes[k], aiGetErrorString());
    assert_int_equal(sc->mNumMeshes, 1);
    const struct aiMesh *m = sc->mMeshes[0];
    assert_int_equal(m->mNumFaces, 2 * 64 * 32);
    if (k == 0) { /* PLY keeps the vertex order */
      assert_int_equal(m->mNumVertices, 65 * 33);
      for (unsigned v = 0; v < m->mNumVertices; v += 97)
        assert_float_equal(m->mVertices[v].y, s.pos[v].s[1], 1e-5);
    }
    aiReleaseImport(sc);
  }
  int w, h, ch;
  float *px = NULL;
  assert_int_equal(wl_image_read("build/tests/ocean_cli.exr", &w, &h, &ch, &px, err, sizeof err), 0);
  assert_int_equal(w, 32);
  assert_int_equal(h, 32);
  assert_int_equal(ch, 4);
  float hh[32 * 32];
  wl_ocean_fields fl = {0};
  fl.height = hh;
  eval(f->o32, 0.5 + 12.0 / 24, &fl);
  for (int i = 0; i < 32 * 32; ++i) assert_float_equal(px[4 * i], hh[i], 0);
  free(px);
  wl_scene_free(&s);
  assert_int_equal(run_ocean("build/tests/ocean_cli.json --frame x --export a.ply"), 2);
  assert_int_equal(run_ocean("build/tests/ocean_cli.json --frame 1 --export a.tga"), 2);
  assert_int_equal(run_ocean("build/tests/ocean_cli.json --frame 1 --export a.ply --set "
                             "shapes[0].resolution=100"),
                   2);
}

static void test_ocean_scene_pool_json_corners(void **state) {
  /* scenes/pool.json's water: N = 256 vertices per side with the lattice anchored at the
   * basin's corner (size 4*256/255, origin [-2,-2]): the corners are exactly (+-2, +-2), the
   * scene has the thesis's 130 062 triangles, and after the device evaluation (lambda = 0)
   * x and z are unchanged bit for bit while y carries the waves (rms near the asked 1.5 cm) */
  fixture *f = fx(state);
  wl_scene s;
  char err[512] = "";
  if (wl_scene_load("scenes/pool.json", NULL, 0, &s, err, sizeof err)) fail_msg("%s", err);
  assert_int_equal(s.num_tris, 130062);
  assert_int_equal(s.num_oceans, 1);
  const wl_scene_ocean *so = &s.oceans[0];
  assert_int_equal(so->nx, 256);
  assert_int_equal(so->nz, 256);
  assert_int_equal(so->num_tris, 2 * 255 * 255);
  const wl_f4 *v = &s.pos[so->first_vert];
  const size_t corner[4] = {0, 255, 255 * 256, 256 * 256 - 1};
  const float cx[4] = {-2, 2, -2, 2}, cz[4] = {-2, -2, 2, 2};
  for (int k = 0; k < 4; ++k) {
    assert_true(v[corner[k]].s[0] == cx[k]);
    assert_true(v[corner[k]].s[2] == cz[k]);
  }
  float *x0 = malloc(2 * 65536 * sizeof *x0);
  assert_non_null(x0);
  for (size_t i = 0; i < 65536; ++i) x0[2 * i] = v[i].s[0], x0[2 * i + 1] = v[i].s[2];
  assert_int_equal(wl_ocean_update(f->o256, &so->desc), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&s, 0, f->o256, 1.25), CL_SUCCESS);
  v = &s.pos[so->first_vert];
  double sum2 = 0;
  for (size_t i = 0; i < 65536; ++i) {
    assert_true(v[i].s[0] == x0[2 * i] && v[i].s[2] == x0[2 * i + 1]);
    sum2 += ((double)v[i].s[1] - 1.5) * ((double)v[i].s[1] - 1.5);
  }
  double rms = sqrt(sum2 / 65536);
  print_message("pool.json water: rms height %.4f m (asked 0.015)\n", rms);
  /* one sample of a random sea: 255/256 of a period seen, so within a third of the target */
  assert_true(rms > 0.01 && rms < 0.02);
  free(x0);
  wl_scene_free(&s);
}

/* Height of the series of spectrum slot 0 (h~ alone, unpacked, FFT order) at (x, z) of the
 * patch: sum h~ (-1)^(n+m) e^{i K.(x,z)}, in double (independent of the FFT). */
static double series_at(const cl_float2 *spec, int n, double size_m, double x, double z) {
  double dk = 2 * PI / size_m, val = 0;
  for (int m = 0; m < n; ++m)
    for (int k = 0; k < n; ++k) {
      int kn = k < n / 2 ? k : k - n, mm = m < n / 2 ? m : m - n;
      double sg = ((k + m) & 1) ? -1 : 1, ph = dk * (kn * x + mm * z);
      const cl_float2 *a = &spec[m * n + k];
      val += sg * (a->s[0] * cos(ph) - a->s[1] * sin(ph));
    }
  return val;
}

static void test_ocean_origin_translates_sea(void **state) {
  /* an origin moves the whole sea: with origin (0.37, -1.13) and the extent moved by the
   * same amount, the lattice has the same indices, every vertex is the un-offset one plus
   * the origin (x, z to float rounding; y and normals bit for bit), and the heights equal
   * the Fourier series at (x, z) - origin, summed in double from the spectrum */
  fixture *f = fx(state);
  const double ox = 0.37, oz = -1.13;
  char sa[1024], sb[1024];
  snprintf(sa, sizeof sa, OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":"
                                      "32,\"size\":10,\"extent\":[-5,-5,5,5],\"choppiness\":1,"
                                      "\"rms_height\":0.4,\"y\":0.25}"));
  snprintf(sb, sizeof sb,
           OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":32,\"size\":10,"
                       "\"origin\":[%.17g,%.17g],\"extent\":[%.17g,%.17g,%.17g,%.17g],"
                       "\"choppiness\":1,\"rms_height\":0.4,\"y\":0.25}"),
           ox, oz, -5 + ox, -5 + oz, 5 + ox, 5 + oz);
  wl_scene a, b;
  char err[512] = "";
  if (wl_scene_load_string(sa, "a.json", ".", NULL, 0, &a, err, sizeof err)) fail_msg("%s", err);
  if (wl_scene_load_string(sb, "b.json", ".", NULL, 0, &b, err, sizeof err)) fail_msg("%s", err);
  const wl_scene_ocean *oa = &a.oceans[0], *ob = &b.oceans[0];
  assert_int_equal(oa->first_i, ob->first_i);
  assert_int_equal(oa->first_j, ob->first_j);
  assert_int_equal(oa->nx, 33);
  assert_int_equal(ob->nx, 33);
  assert_int_equal(ob->nz, 33);
  /* the extent's corners are lattice points: put there exactly */
  assert_true(b.pos[ob->first_vert].s[0] == (float)(-5 + ox));
  assert_true(b.pos[ob->first_vert + 33 * 33 - 1].s[2] == (float)(5 + oz));
  const double t = 0.8;
  assert_int_equal(wl_ocean_update(f->o32, &oa->desc), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&a, 0, f->o32, t), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&b, 0, f->o32, t), CL_SUCCESS);
  double hmax = 0;
  for (size_t i = 0; i < 33 * 33; ++i) {
    const wl_f4 *pa = &a.pos[oa->first_vert + i], *pb = &b.pos[ob->first_vert + i];
    assert_float_equal(pb->s[0] - ox, pa->s[0], 4e-6); /* |x| <= 7: float rounding */
    assert_float_equal(pb->s[2] - oz, pa->s[2], 4e-6);
    assert_true(pb->s[1] == pa->s[1]);
    const wl_f4 *na = &a.nrm[oa->first_vert + i], *nb = &b.nrm[ob->first_vert + i];
    assert_true(na->s[0] == nb->s[0] && na->s[1] == nb->s[1] && na->s[2] == nb->s[2]);
    hmax = fmax(hmax, fabs(pa->s[1] - 0.25));
  }
  assert_true(hmax > 0.1);
  /* heights against the series at the un-displaced lattice point minus the origin */
  size_t nn = 32 * 32;
  cl_float2 *spec = malloc(4 * nn * sizeof *spec);
  assert_non_null(spec);
  wl_ocean_set_packed(f->o32, 0);
  assert_int_equal(wl_ocean_read_spectrum(f->o32, t, spec), CL_SUCCESS);
  wl_ocean_set_packed(f->o32, 1);
  double habs = 0;
  for (size_t i = 0; i < nn; ++i) habs += hypot(spec[i].s[0], spec[i].s[1]);
  for (size_t r = 0; r < 33; r += 4)
    for (size_t c = 0; c < 33; c += 5) {
      double x = wl_scene_ocean_coord(ob, 0, c) - ox, z = wl_scene_ocean_coord(ob, 1, r) - oz;
      double want = series_at(spec, 32, 10, x, z);
      double got = b.pos[ob->first_vert + r * 33 + c].s[1] - 0.25;
      assert_float_equal(got, want, 1e-5 * habs + 1e-6);
    }
  free(spec);
  wl_scene_free(&a);
  wl_scene_free(&b);
}

static void test_ocean_origin_tiles_and_clips(void **state) {
  /* with an origin off the lattice of the old anchoring, an extent over 2+ patches still
   * tiles: columns c and c + N carry the same heights and normals, x shifted by exactly L;
   * the first and last columns lie inside the extent within one cell; an extent whose edge
   * is a lattice point up to double rounding (0.1 + 11 * 0.1) gets a vertex exactly on it */
  fixture *f = fx(state);
  wl_scene s;
  char err[512] = "";
  if (wl_scene_load_string(
          OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":32,\"size\":10,"
                      "\"origin\":[0.37,-1.13],\"extent\":[-7.05,-3,14.2,3],\"choppiness\":0.5,"
                      "\"rms_height\":0.4}"),
          "tile.json", ".", NULL, 0, &s, err, sizeof err))
    fail_msg("%s", err);
  const wl_scene_ocean *so = &s.oceans[0];
  double dx = 10.0 / 32;
  double x_first = wl_scene_ocean_coord(so, 0, 0), x_last = wl_scene_ocean_coord(so, 0, so->nx - 1);
  assert_true(x_first >= -7.05 && x_first < -7.05 + dx);
  assert_true(x_last <= 14.2 && x_last > 14.2 - dx);
  assert_true(so->nx > 64);
  assert_int_equal(wl_ocean_update(f->o32, &so->desc), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&s, 0, f->o32, 2.0), CL_SUCCESS);
  for (size_t r = 0; r < so->nz; ++r)
    for (size_t c = 0; c + 32 < so->nx; ++c) {
      const wl_f4 *pa = &s.pos[so->first_vert + r * so->nx + c], *pb = pa + 32;
      assert_float_equal(pb->s[0] - pa->s[0], 10.0, 1e-5);
      assert_true(pb->s[1] == pa->s[1] && pb->s[2] == pa->s[2]);
      const wl_f4 *na = &s.nrm[so->first_vert + r * so->nx + c], *nb = na + 32;
      assert_true(na->s[0] == nb->s[0] && na->s[1] == nb->s[1] && na->s[2] == nb->s[2]);
    }
  wl_scene_free(&s);
  if (wl_scene_load_string(
          OCEAN_SCENE("{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":16,\"size\":1.6,"
                      "\"origin\":[0.1,0.2],\"extent\":[0.1,0.2,1.2,0.9]}"),
          "snap.json", ".", NULL, 0, &s, err, sizeof err))
    fail_msg("%s", err);
  so = &s.oceans[0];
  assert_int_equal(so->nx, 12);
  assert_int_equal(so->nz, 8);
  volatile double tenth = 0.1; /* the cases the snapping is for: */
  assert_true(0.1 + 11 * tenth != 1.2 && 0.2 + 7 * tenth != 0.9);
  assert_true(wl_scene_ocean_coord(so, 0, 0) == 0.1);
  assert_true(wl_scene_ocean_coord(so, 0, 11) == 1.2);
  assert_true(wl_scene_ocean_coord(so, 1, 7) == 0.9);
  assert_true(s.pos[so->first_vert + 11].s[0] == 1.2f);
  wl_scene_free(&s);
}

/* JONSWAP S(w) (m^2 s) as in Horvath 2015, with the TMA factor at depth d (0: deep);
 * written here from the formulas, independently of ocean.c. */
static double jonswap_1d(double w, double u, double fetch, double gamma, double depth) {
  double g = 9.81, alpha = 0.076 * pow(u * u / (fetch * g), 0.22);
  double wp = 22 * pow(g * g / (u * fetch), 1.0 / 3), sig = w <= wp ? 0.07 : 0.09;
  double r = exp(-(w - wp) * (w - wp) / (2 * sig * sig * wp * wp));
  double s = alpha * g * g / pow(w, 5) * exp(-1.25 * pow(wp / w, 4)) * pow(gamma, r);
  if (depth > 0) {
    double wh = w * sqrt(depth / g);
    s *= wh <= 1 ? 0.5 * wh * wh : wh < 2 ? 1 - 0.5 * (2 - wh) * (2 - wh) : 1;
  }
  return s;
}

static void test_ocean_jonswap_variance_is_integral(void **state) {
  /* 2 sum_K P(K) over a 2048^2 grid of L = 2000 m equals the 1-D integral of S(w) (the
   * directional spreading integrates to 1 and S(K) dK = S(w) dw), deep and at 10 m depth */
  (void)state;
  double depths[] = {0, 10};
  for (int t = 0; t < 2; ++t) {
    wl_ocean_desc d;
    memset(&d, 0, sizeof d);
    d.resolution = 2048, d.size_m = 2000, d.wind_speed_mps = 10, d.spectrum = WL_OCEAN_JONSWAP;
    d.wind_dir[0] = 1, d.fetch_m = 100e3, d.gamma = 3.3, d.depth_m = depths[t];
    double sum = 0;
    for (int m = -1024; m < 1024; ++m)
      for (int k = -1024; k < 1024; ++k) sum += wl_ocean_mode_variance(&d, k, m);
    double integral = 0, w0 = 0.05, w1 = 20, dw = 1e-4;
    for (double w = w0 + dw / 2; w < w1; w += dw)
      integral += jonswap_1d(w, 10, 100e3, 3.3, depths[t]) * dw;
    print_message("jonswap depth %g m: 2 sum P = %.6g m^2, integral S(w) dw = %.6g m^2\n", depths[t],
                  2 * sum, integral);
    if (fabs(2 * sum - integral) > 0.01 * integral)
      fail_msg("depth %g: grid variance %g, integral of S(w) %g", depths[t], 2 * sum, integral);
  }
}

static void test_ocean_spectrum_directions(void **state) {
  /* Phillips: no energy across the wind, |K^.W^|^2 along it; JONSWAP: a mode h0(K) travels
   * along -K, so the energy sits at K against the wind (the sea runs downwind) */
  (void)state;
  wl_ocean_desc d = desc_phillips(64, 100);
  d.wind_dir[0] = 1, d.wind_dir[1] = 0, d.amplitude = 1, d.rms_height_m = 0;
  assert_true(wl_ocean_mode_variance(&d, 0, 5) == 0);
  double along = wl_ocean_mode_variance(&d, 5, 0), diag = wl_ocean_mode_variance(&d, 3, 4);
  assert_true(along > 0);
  assert_float_equal(wl_ocean_mode_variance(&d, -5, 0), along, 1e-12 * along);
  /* same k = 5, cos^2 = 0.36: P(3,4) = 0.36 P(5,0) */
  assert_float_equal(diag, 0.36 * along, 1e-9 * along);
  d.spectrum = WL_OCEAN_JONSWAP, d.size_m = 500;
  double up = wl_ocean_mode_variance(&d, 5, 0), down = wl_ocean_mode_variance(&d, -5, 0);
  assert_true(down > 0);
  if (!(up < 1e-3 * down)) fail_msg("JONSWAP: P(+W) = %g, P(-W) = %g", up, down);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_ocean_fft_matches_dft_32),
      cmocka_unit_test(test_ocean_fft_matches_dft_256_spot),
      cmocka_unit_test(test_ocean_fft_round_trip),
      cmocka_unit_test(test_ocean_heights_are_real),
      cmocka_unit_test(test_ocean_variance_matches_spectrum),
      cmocka_unit_test(test_ocean_same_seed_same_sea),
      cmocka_unit_test(test_ocean_dispersion_deep),
      cmocka_unit_test(test_ocean_dispersion_finite_depth),
      cmocka_unit_test(test_ocean_slopes_match_finite_differences),
      cmocka_unit_test(test_ocean_choppy_sharpens_crests),
      cmocka_unit_test(test_ocean_patch_tiles_seamlessly),
      cmocka_unit_test(test_ocean_jonswap_variance_is_integral),
      cmocka_unit_test(test_ocean_spectrum_directions),
      cmocka_unit_test(test_ocean_extremes_finite),
      cmocka_unit_test(test_ocean_extreme_sizes),
      cmocka_unit_test(test_ocean_desc_refused),
      cmocka_unit_test(test_ocean_scene_pool_lattice),
      cmocka_unit_test(test_ocean_scene_bad_parameters),
      cmocka_unit_test(test_ocean_apply_tiles_scene),
      cmocka_unit_test(test_ocean_apply_updates_sun_power),
      cmocka_unit_test(test_ocean_cli_exports),
      cmocka_unit_test(test_ocean_scene_pool_json_corners),
      cmocka_unit_test(test_ocean_origin_translates_sea),
      cmocka_unit_test(test_ocean_origin_tiles_and_clips),
  };
  return cmocka_run_group_tests_name("ocean", tests, setup, teardown);
}
