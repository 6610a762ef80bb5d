/* ocean.c: the Tessendorf ocean on the device (conventions and contract in ocean.h).
 *
 * Once per ocean: clfftSetup (first live ocean only, reference-counted), one 2-D complex
 * interleaved out-of-place plan of batch 4 for N x N with a transposed result
 * (CLFFT_TRANSPOSED: clFFT skips its last transpose pass; clFFT 2.12 implements it for
 * N >= 64, smaller N fall back to a normal result and layout) and both scales set explicitly,
 * baked on the queue (this compiles clFFT's kernels: seconds cold, PoCL's cache makes it fast
 * later), and h0 computed on the host in double (wl_ocean_update repeats only this).
 * Transposed layout: h0, omega and the spectra live on the device with the x mode index
 * slowest (index i*N + j for mode column i, row j); the plan's transposed result of that
 * transposed input is then the fields in the normal layout (j*N + i), since the 2-D DFT
 * commutes with transposition. It is chosen because it is faster than the normal layout from
 * N = 512 up and never slower (docs/performance.md has the measurements). The test helpers (wl_ocean_read_spectrum, wl_ocean_transform) transpose on the host
 * so that they keep the normal layout.
 * Per frame: ocean_spectrum -> clfftEnqueueTransform (backward, spec_buf -> fft_buf) ->
 * ocean_assemble, then the requested reads. Every clFFT status is checked (codes >= 4096 are
 * named by wl_cl_err_name).
 */
#define _POSIX_C_SOURCE 200809L
#include "ocean.h"

#include <clFFT.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cl_util.h"
#include "maths.h"
#include "wl_log.h"

#define OC_WG 64 /* work-group size of both kernels */

struct wl_ocean {
  wl_cl *cl;
  wl_ocean_desc d; /* defaults applied */
  int n;
  double scale;    /* rms rescale applied to every P(K) */
  double variance; /* expected grid variance after the rescale */
  int packed;
  int counted;     /* holds a reference on clfftSetup */
  int has_plan, has_plan2;
  int transposed;  /* plans give transposed results, device spectra in i*N + j order */
  clfftPlanHandle plan;  /* batch 4: all eight fields */
  clfftPlanHandle plan2; /* batch 2: (h, hx), (hz, dDx/dx) only, for lambda == 0; lazy */
  cl_kernel k_spec, k_asm;
  cl_mem h0_buf, omega_buf, spec_buf, fft_buf, disp_buf, nrm_buf, slope_buf;
  size_t h0_bytes, omega_bytes, spec_bytes, disp_bytes, nrm_bytes, slope_bytes;
};

static int oc_fft_refs; /* live oceans holding clfftSetup */

/* ---------------------------------------------------------------- parameters */

static void oc_defaults(const wl_ocean_desc *in, wl_ocean_desc *d) {
  *d = *in;
  if (!d->resolution) d->resolution = 256;
  if (d->size_m == 0) d->size_m = 100;
  if (d->wind_speed_mps == 0) d->wind_speed_mps = 10;
  double wl = hypot(d->wind_dir[0], d->wind_dir[1]);
  if (wl > 0 && isfinite(wl))
    d->wind_dir[0] /= wl, d->wind_dir[1] /= wl;
  else if (wl == 0)
    d->wind_dir[0] = 1, d->wind_dir[1] = 0;
  if (d->fetch_m == 0) d->fetch_m = 100e3;
  if (d->gamma == 0) d->gamma = 3.3;
  if (d->calibration == WL_OCEAN_CAL_COX_MUNK && d->cutoff_m == 0)
    d->cutoff_m = WL_OCEAN_CAPILLARY_L;
  if (d->spectrum == WL_OCEAN_PHILLIPS && d->amplitude == 0 && d->rms_height_m == 0 &&
      d->calibration == WL_OCEAN_CAL_NONE) {
    double hs = 0.21 * d->wind_speed_mps * d->wind_speed_mps / WL_OCEAN_G;
    d->rms_height_m = hs / 4;
  }
}

static int oc_bad(char *err, size_t errn, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int oc_bad(char *err, size_t errn, const char *fmt, ...) {
  if (err && errn) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errn, fmt, ap);
    va_end(ap);
  }
  return WL_ERR_ARGS;
}

int wl_ocean_validate(const wl_ocean_desc *in, char *err, size_t errn) {
  wl_ocean_desc d;
  oc_defaults(in, &d);
  int n = d.resolution;
  if (n < WL_OCEAN_MIN_N || n > WL_OCEAN_MAX_N || (n & (n - 1)))
    return oc_bad(err, errn, "resolution: expected a power of two in [16,2048], got %d", n);
  if (!(d.size_m > 0 && d.size_m <= 1e6))
    return oc_bad(err, errn, "size: expected a length in (0,1e6] m, got %g", d.size_m);
  if (!(d.wind_speed_mps > 0 && d.wind_speed_mps <= 100))
    return oc_bad(err, errn, "wind_speed: expected (0,100] m/s, got %g", d.wind_speed_mps);
  if (!isfinite(d.wind_dir[0]) || !isfinite(d.wind_dir[1]))
    return oc_bad(err, errn, "wind_dir: expected a finite direction");
  if (!(d.amplitude >= 0 && d.amplitude <= 1e6))
    return oc_bad(err, errn, "a: expected [0,1e6], got %g", d.amplitude);
  if (!(d.rms_height_m >= 0 && d.rms_height_m <= 1e3))
    return oc_bad(err, errn, "rms_height: expected [0,1000] m, got %g", d.rms_height_m);
  if (!(d.cutoff_m >= 0 && d.cutoff_m <= 1e6))
    return oc_bad(err, errn, "l: expected [0,1e6] m, got %g", d.cutoff_m);
  if (!(d.depth_m >= 0 && d.depth_m <= 1e5))
    return oc_bad(err, errn, "depth: expected [0,1e5] m (0 = deep), got %g", d.depth_m);
  if (!(d.choppiness >= 0 && d.choppiness <= 100))
    return oc_bad(err, errn, "choppiness: expected [0,100], got %g", d.choppiness);
  if (!(d.fetch_m > 0 && d.fetch_m <= 1e8))
    return oc_bad(err, errn, "fetch: expected (0,1e8] m, got %g", d.fetch_m);
  if (!(d.gamma >= 1 && d.gamma <= 20))
    return oc_bad(err, errn, "gamma: expected [1,20], got %g", d.gamma);
  if (d.calibration < WL_OCEAN_CAL_NONE || d.calibration > WL_OCEAN_CAL_COX_MUNK)
    return oc_bad(err, errn, "calibration: unknown calibration %d", d.calibration);
  if (d.calibration == WL_OCEAN_CAL_COX_MUNK &&
      (d.amplitude > 0 || d.rms_height_m > 0 || d.spectrum == WL_OCEAN_SINGLE))
    return oc_bad(err, errn, "calibration cox_munk sets the amplitude: give neither a nor "
                             "rms_height");
  if (d.spectrum < WL_OCEAN_PHILLIPS || d.spectrum > WL_OCEAN_SINGLE)
    return oc_bad(err, errn, "spectrum: unknown spectrum %d", d.spectrum);
  if (d.spectrum == WL_OCEAN_SINGLE &&
      (d.mode_n <= -n / 2 || d.mode_n >= n / 2 || d.mode_m <= -n / 2 || d.mode_m >= n / 2 ||
       (d.mode_n == 0 && d.mode_m == 0)))
    return oc_bad(err, errn, "single mode (%d,%d) outside (-N/2,N/2) or DC", d.mode_n,
                  d.mode_m);
  return 0;
}

/* Angular frequency for wave number k (rad/m) at depth d (0: deep). */
static double oc_omega(double k, double depth) {
  if (depth > 0 && k * depth < 20) return sqrt(WL_OCEAN_G * k * tanh(k * depth));
  return sqrt(WL_OCEAN_G * k);
}

static double oc_dwdk(double k, double depth, double w) {
  if (!(w > 0)) return 0;
  if (depth > 0 && k * depth < 20) {
    double kd = k * depth, ch = cosh(kd);
    return WL_OCEAN_G * (tanh(kd) + kd / (ch * ch)) / (2 * w);
  }
  return WL_OCEAN_G / (2 * w);
}

static double oc_jonswap(const wl_ocean_desc *d, double kx, double kz, double dk) {
  double k = hypot(kx, kz), u = d->wind_speed_mps, f = d->fetch_m, g = WL_OCEAN_G;
  double w = oc_omega(k, d->depth_m);
  if (!(w > 0)) return 0;
  double alpha = 0.076 * pow(u * u / (f * g), 0.22);
  double wp = 22.0 * pow(g * g / (u * f), 1.0 / 3.0);
  double sigma = w <= wp ? 0.07 : 0.09;
  double r = exp(-(w - wp) * (w - wp) / (2 * sigma * sigma * wp * wp));
  double q = wp / w, q4 = q * q * q * q;
  double s_w = alpha * g * g / pow(w, 5) * exp(-1.25 * q4) * pow(d->gamma, r);
  if (d->depth_m > 0) { /* TMA (Kitaigorodskii approximation) */
    double wh = w * sqrt(d->depth_m / g);
    double phi = wh <= 1 ? 0.5 * wh * wh : wh < 2 ? 1 - 0.5 * (2 - wh) * (2 - wh) : 1;
    s_w *= phi;
  }
  /* Mitsuyasu spreading cos^2s(theta/2) about the wind, for the travel direction -K */
  double sp = 11.5 * pow(wp * u / g, -2.5);
  double s = w <= wp ? sp * pow(w / wp, 5) : sp * pow(w / wp, -2.5);
  if (s > 1e4) s = 1e4;
  double ct = -(kx * d->wind_dir[0] + kz * d->wind_dir[1]) / k;
  if (ct > 1) ct = 1;
  if (ct < -1) ct = -1;
  double half = sqrt(0.5 * (1 + ct)); /* cos(theta/2) >= 0 */
  double norm = exp(lgamma(s + 1) - lgamma(s + 0.5)) / (2 * sqrt(WL_PI));
  double dir = half > 0 ? norm * pow(half, 2 * s) : 0;
  double s_k = s_w * dir * oc_dwdk(k, d->depth_m, w) / k;
  double p = s_k * dk * dk / 2;
  if (d->cutoff_m > 0) p *= exp(-k * k * d->cutoff_m * d->cutoff_m);
  return isfinite(p) && p > 0 ? p : 0;
}

/* The variance of a mode of spacing dk at wave vector (kx, kz) (not SINGLE), unscaled. */
static double oc_variance_k(const wl_ocean_desc *d, double kx, double kz, double dk) {
  double k = hypot(kx, kz);
  if (!(k > 0)) return 0;
  switch (d->spectrum) {
  case WL_OCEAN_JONSWAP:
    return oc_jonswap(d, kx, kz, dk);
  default: {
    double lw = d->wind_speed_mps * d->wind_speed_mps / WL_OCEAN_G;
    double kw = (kx * d->wind_dir[0] + kz * d->wind_dir[1]) / k;
    double a = d->amplitude > 0 ? d->amplitude : 1;
    double x = 1 / (k * lw);
    double p = a * exp(-x * x) / (k * k * k * k) * kw * kw;
    if (d->cutoff_m > 0) p *= exp(-k * k * d->cutoff_m * d->cutoff_m);
    return isfinite(p) && p > 0 ? p : 0;
  }
  }
}

static double oc_mode_variance(const wl_ocean_desc *d, int n, int m) {
  int half = d->resolution / 2;
  if ((n == 0 && m == 0) || n <= -half || m <= -half || n >= half || m >= half) return 0;
  if (d->spectrum == WL_OCEAN_SINGLE)
    return n == d->mode_n && m == d->mode_m ? d->amplitude * d->amplitude / 4 : 0;
  double dk = 2 * WL_PI / d->size_m;
  return oc_variance_k(d, dk * n, dk * m, dk);
}

void wl_ocean_resolve(const wl_ocean_desc *in, wl_ocean_desc *out) { oc_defaults(in, out); }

double wl_ocean_desc_scale(const wl_ocean_desc *in) {
  wl_ocean_desc d;
  oc_defaults(in, &d);
  if (d.spectrum == WL_OCEAN_SINGLE) return 1;
  if (d.calibration == WL_OCEAN_CAL_COX_MUNK) {
    double mss = wl_ocean_mss_resolved(&d) + wl_ocean_mss_subgrid(&d);
    return mss > 0 && isfinite(mss) ? wl_ocean_cox_munk_mss(d.wind_speed_mps) / mss : 1;
  }
  if (!(d.rms_height_m > 0)) return 1;
  int half = d.resolution / 2;
  double sum = 0;
  for (int m = -half; m < half; ++m)
    for (int n = -half; n < half; ++n) sum += oc_mode_variance(&d, n, m);
  return sum > 0 ? d.rms_height_m * d.rms_height_m / (2 * sum) : 1;
}

double wl_ocean_density(const wl_ocean_desc *d, double kx, double kz) {
  if (d->spectrum == WL_OCEAN_SINGLE) return 0;
  double dk = 2 * WL_PI / d->size_m;
  return oc_variance_k(d, kx, kz, dk) / (dk * dk);
}

double wl_ocean_mode_variance(const wl_ocean_desc *in, int n, int m) {
  wl_ocean_desc d;
  oc_defaults(in, &d);
  return oc_mode_variance(&d, n, m);
}

double wl_ocean_variance(const wl_ocean *o) { return o ? o->variance : 0; }
double wl_ocean_scale(const wl_ocean *o) { return o ? o->scale : 0; }
void wl_ocean_device_fields(const wl_ocean *o, cl_mem *disp, cl_mem *nrm) {
  *disp = o->disp_buf;
  *nrm = o->nrm_buf;
}

int wl_ocean_resolution(const wl_ocean *o) { return o ? o->n : 0; }
void wl_ocean_set_packed(wl_ocean *o, int packed) {
  if (o) o->packed = packed ? 1 : 0;
}

/* Counter-based Gaussian pair for mode (n, m): splitmix64 over (seed, n, m), Box-Muller. */
static uint64_t oc_mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

static void oc_gauss(uint32_t seed, int n, int m, double *xr, double *xi) {
  uint64_t z = oc_mix((uint64_t)seed + 0x9e3779b97f4a7c15ull);
  z = oc_mix(z + (uint64_t)(uint32_t)n * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull);
  z = oc_mix(z + (uint64_t)(uint32_t)m * 0xd1b54a32d192ed03ull + 0x8cb92ba72f3d8dd7ull);
  double u1 = ((double)(z >> 32) + 0.5) / 4294967296.0; /* (0,1) */
  double u2 = (double)(z & 0xffffffffu) / 4294967296.0;
  double r = sqrt(-2 * log(u1));
  *xr = r * cos(2 * WL_PI * u2);
  *xi = r * sin(2 * WL_PI * u2);
}

/* h0(K) for the resolved desc, rescale included. */
static void oc_h0(const wl_ocean *o, int n, int m, double out[2]) {
  const wl_ocean_desc *d = &o->d;
  if (d->spectrum == WL_OCEAN_SINGLE) { /* deterministic: h0(K0) = A/2 */
    out[0] = n == d->mode_n && m == d->mode_m ? d->amplitude / 2 : 0, out[1] = 0;
    return;
  }
  double p = oc_mode_variance(d, n, m) * o->scale;
  if (!(p > 0)) {
    out[0] = out[1] = 0;
    return;
  }
  double xr, xi;
  oc_gauss(d->seed, n, m, &xr, &xi);
  double s = sqrt(p / 2);
  out[0] = xr * s, out[1] = xi * s;
}

/* Recomputes the rescale, h0 pairs and omega, and uploads them. */
static cl_int oc_bake_h0(wl_ocean *o) {
  cl_int err = CL_SUCCESS;
  int n = o->n, half = n / 2;
  size_t nn = (size_t)n * (size_t)n;
  cl_float4 *h0 = malloc(nn * sizeof *h0);
  cl_float *om = malloc(nn * sizeof *om);
  if (!h0 || !om) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  double sum = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) sum += oc_mode_variance(&o->d, i - half, j - half);
  o->scale = wl_ocean_desc_scale(&o->d);
  o->variance = o->d.spectrum == WL_OCEAN_SINGLE ? o->d.amplitude * o->d.amplitude / 2
                                                  : 2 * sum * o->scale;
  double dk = 2 * WL_PI / o->d.size_m;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int mi = i < half ? i : i - n, mj = j < half ? j : j - n;
      double a[2], b[2];
      oc_h0(o, mi, mj, a);
      oc_h0(o, -mi, -mj, b);
      size_t at = o->transposed ? (size_t)i * n + j : (size_t)j * n + i; /* see the top */
      cl_float4 *v = &h0[at];
      v->s[0] = (float)a[0], v->s[1] = (float)a[1];
      v->s[2] = (float)b[0], v->s[3] = (float)-b[1]; /* conj(h0(-K)) */
      if (mi == -half || mj == -half) v->s[0] = v->s[1] = v->s[2] = v->s[3] = 0;
      om[at] = (float)oc_omega(dk * hypot(mi, mj), o->d.depth_m);
    }
  CL_CHECK(clEnqueueWriteBuffer(o->cl->queue, o->h0_buf, CL_TRUE, 0, nn * sizeof *h0, h0, 0,
                                NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(o->cl->queue, o->omega_buf, CL_TRUE, 0, nn * sizeof *om, om, 0,
                                NULL, NULL));
fail:
  free(h0);
  free(om);
  return err;
}

/* ---------------------------------------------------------------- lifecycle */

#define FFT_CHECK(expr) CL_CHECK((cl_int)(expr))

/* Creates and bakes an N x N out-of-place complex plan of `batch` transforms with both
 * scales set explicitly (backward 1, forward 1/N^2), with a transposed result when asked;
 * on failure nothing is left allocated. */
static clfftStatus oc_try_plan(wl_ocean *o, size_t batch, int transposed, clfftPlanHandle *plan) {
  size_t nn = (size_t)o->n * (size_t)o->n, lens[2] = {(size_t)o->n, (size_t)o->n};
  clfftStatus st = clfftCreateDefaultPlan(plan, o->cl->ctx, CLFFT_2D, lens);
  if (st != CLFFT_SUCCESS) return st;
  if (!(st = clfftSetPlanPrecision(*plan, CLFFT_SINGLE)) &&
      !(st = clfftSetLayout(*plan, CLFFT_COMPLEX_INTERLEAVED, CLFFT_COMPLEX_INTERLEAVED)) &&
      !(st = clfftSetResultLocation(*plan, CLFFT_OUTOFPLACE)) &&
      !(st = clfftSetPlanTransposeResult(*plan, transposed ? CLFFT_TRANSPOSED : CLFFT_NOTRANSPOSE)) &&
      !(st = clfftSetPlanBatchSize(*plan, batch)) && !(st = clfftSetPlanDistance(*plan, nn, nn)) &&
      !(st = clfftSetPlanScale(*plan, CLFFT_BACKWARD, 1.0f)) &&
      !(st = clfftSetPlanScale(*plan, CLFFT_FORWARD, (cl_float)(1.0 / (double)nn)))) {
    wl_cl_capture cap; /* clFFT's generated kernels warn; the warnings go to the build log */
    wl_cl_capture_begin(&cap);
    st = clfftBakePlan(*plan, 1, &o->cl->queue, NULL, NULL);
    wl_cl_capture_end(o->cl, &cap, "clfft_plan", st != CLFFT_SUCCESS);
  }
  if (st != CLFFT_SUCCESS) clfftDestroyPlan(plan);
  return st;
}

/* The plan for `batch` transforms in the ocean's layout: transposed while o->transposed;
 * where clFFT does not implement that for N (CLFFT_TRANSPOSED_NOTIMPLEMENTED, N < 64 in
 * clFFT 2.12), clears o->transposed and bakes the normal one (the first plan is made before
 * h0 is baked, so the layout is settled then). */
static cl_int oc_make_plan(wl_ocean *o, size_t batch, clfftPlanHandle *plan) {
  clfftStatus st = CLFFT_TRANSPOSED_NOTIMPLEMENTED;
  if (o->transposed) st = oc_try_plan(o, batch, 1, plan);
  if (st == CLFFT_TRANSPOSED_NOTIMPLEMENTED) {
    o->transposed = 0;
    st = oc_try_plan(o, batch, 0, plan);
  }
  if (st != CLFFT_SUCCESS) wl_cl_report(__FILE__, __LINE__, "oc_make_plan", (cl_int)st);
  return (cl_int)st;
}

cl_int wl_ocean_create(wl_cl *cl, const wl_ocean_desc *desc, wl_ocean **out) {
  cl_int err = CL_SUCCESS;
  char msg[256];
  *out = NULL;
  if (!cl || !desc) return WL_ERR_ARGS;
  if ((err = wl_ocean_validate(desc, msg, sizeof msg))) {
    wl_logf("ocean: %s", msg);
    return err;
  }
  wl_ocean *o = calloc(1, sizeof *o);
  if (!o) return WL_ERR_NOMEM;
  o->cl = cl;
  oc_defaults(desc, &o->d);
  o->n = o->d.resolution;
  o->packed = 1;
  o->transposed = 1; /* cleared by oc_make_plan where clFFT lacks it */
  size_t nn = (size_t)o->n * (size_t)o->n;
  if (oc_fft_refs == 0) {
    /* what clFFT.h's clfftInitSetupData does; that one is a C99 `__inline` without an
     * external definition, so an unoptimised build (e.g. the fuzzers) cannot link it */
    clfftSetupData setup;
    memset(&setup, 0, sizeof setup);
    setup.major = clfftVersionMajor;
    setup.minor = clfftVersionMinor;
    setup.patch = clfftVersionPatch;
    FFT_CHECK(clfftSetup(&setup));
  }
  ++oc_fft_refs, o->counted = 1;
  CL_CHECK(oc_make_plan(o, 4, &o->plan));
  o->has_plan = 1;
  cl_program prog;
  CL_CHECK(wl_cl_program(cl, "ocean.cl", "", &prog));
  CL_CHECK(wl_cl_kernel(cl, prog, "ocean_spectrum", &o->k_spec));
  CL_CHECK(wl_cl_kernel(cl, prog, "ocean_assemble", &o->k_asm));
  o->h0_bytes = nn * sizeof(cl_float4), o->omega_bytes = nn * sizeof(cl_float);
  o->spec_bytes = 4 * nn * sizeof(cl_float2), o->disp_bytes = nn * sizeof(cl_float4);
  o->nrm_bytes = nn * sizeof(cl_float4), o->slope_bytes = nn * sizeof(cl_float2);
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, o->h0_bytes, NULL, &o->h0_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, o->omega_bytes, NULL, &o->omega_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, o->spec_bytes, NULL, &o->spec_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, o->spec_bytes, NULL, &o->fft_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, o->disp_bytes, NULL, &o->disp_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, o->nrm_bytes, NULL, &o->nrm_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, o->slope_bytes, NULL, &o->slope_buf));
  CL_CHECK(oc_bake_h0(o));
  *out = o;
  return CL_SUCCESS;
fail:
  wl_ocean_destroy(o);
  return err;
}

cl_int wl_ocean_update(wl_ocean *o, const wl_ocean_desc *desc) {
  char msg[256];
  cl_int err = wl_ocean_validate(desc, msg, sizeof msg);
  if (err) {
    wl_logf("ocean: %s", msg);
    return err;
  }
  wl_ocean_desc d;
  oc_defaults(desc, &d);
  if (d.resolution != o->n) {
    wl_logf("ocean: update: resolution %d differs from the baked plan's %d", d.resolution,
            o->n);
    return WL_ERR_ARGS;
  }
  o->d = d;
  return oc_bake_h0(o);
}

void wl_ocean_destroy(wl_ocean *o) {
  if (!o) return;
  clfftPlanHandle *plans[2] = {o->has_plan ? &o->plan : NULL, o->has_plan2 ? &o->plan2 : NULL};
  for (int i = 0; i < 2; ++i) {
    if (!plans[i]) continue;
    clfftStatus st = clfftDestroyPlan(plans[i]);
    if (st != CLFFT_SUCCESS) wl_cl_report(__FILE__, __LINE__, "clfftDestroyPlan", (cl_int)st);
  }
  cl_mem *bufs[] = {&o->h0_buf,   &o->omega_buf, &o->spec_buf, &o->fft_buf,
                    &o->disp_buf, &o->nrm_buf,   &o->slope_buf};
  size_t bytes[] = {o->h0_bytes,   o->omega_bytes, o->spec_bytes, o->spec_bytes,
                    o->disp_bytes, o->nrm_bytes,   o->slope_bytes};
  for (size_t i = 0; i < sizeof bufs / sizeof *bufs; ++i)
    if (*bufs[i]) wl_cl_release(o->cl, bufs[i], bytes[i]);
  if (o->k_spec) clReleaseKernel(o->k_spec);
  if (o->k_asm) clReleaseKernel(o->k_asm);
  if (o->counted && --oc_fft_refs == 0) {
    clfftStatus st = clfftTeardown();
    if (st != CLFFT_SUCCESS) wl_cl_report(__FILE__, __LINE__, "clfftTeardown", (cl_int)st);
  }
  free(o);
}

/* ---------------------------------------------------------------- per frame */

/* Fields needed: 2 transforms (heights and slopes) when lambda == 0 and packed, else 4. */
static int oc_slots(const wl_ocean *o) { return o->packed && o->d.choppiness == 0 ? 2 : 4; }

static cl_int oc_spectrum(wl_ocean *o, double time_s, int slots) {
  cl_int err = CL_SUCCESS;
  cl_uint n = (cl_uint)o->n, packed = (cl_uint)o->packed, ns = (cl_uint)slots;
  cl_uint tr = (cl_uint)o->transposed;
  cl_float dk = (cl_float)(2 * WL_PI / o->d.size_m), t = (cl_float)time_s;
  CL_CHECK(wl_cl_args(o->k_spec, 9, WL_ARG(o->h0_buf), WL_ARG(o->omega_buf),
                      WL_ARG(o->spec_buf), WL_ARG(n), WL_ARG(dk), WL_ARG(t), WL_ARG(packed),
                      WL_ARG(ns), WL_ARG(tr)));
  CL_CHECK(wl_cl_run1d(o->cl, o->k_spec, (size_t)n * n, OC_WG));
fail:
  return err;
}

static cl_int oc_fft(wl_ocean *o, clfftDirection dir, int slots) {
  cl_int err = CL_SUCCESS;
  if (slots == 2 && !o->has_plan2) {
    CL_CHECK(oc_make_plan(o, 2, &o->plan2));
    o->has_plan2 = 1;
  }
  FFT_CHECK(clfftEnqueueTransform(slots == 2 ? o->plan2 : o->plan, dir, 1, &o->cl->queue, 0,
                                  NULL, NULL, &o->spec_buf, &o->fft_buf, NULL));
fail:
  return err;
}

/* Transposes each of the 4 N x N slots of a (out-of-place, into b); copies when !tr. */
static void oc_transpose4(const cl_float2 *a, cl_float2 *b, int n, int tr) {
  size_t nn = (size_t)n * (size_t)n;
  if (!tr) {
    memcpy(b, a, 4 * nn * sizeof *a);
    return;
  }
  for (size_t s = 0; s < 4; ++s)
    for (size_t j = 0; j < (size_t)n; ++j)
      for (size_t i = 0; i < (size_t)n; ++i) b[s * nn + i * n + j] = a[s * nn + j * n + i];
}

cl_int wl_ocean_read_spectrum(wl_ocean *o, double time_s, cl_float2 *out) {
  cl_int err = CL_SUCCESS;
  cl_float2 *tmp = malloc(o->spec_bytes);
  if (!tmp) return WL_ERR_NOMEM;
  CL_CHECK(oc_spectrum(o, time_s, 4));
  CL_CHECK(clEnqueueReadBuffer(o->cl->queue, o->spec_buf, CL_TRUE, 0, o->spec_bytes, tmp, 0,
                               NULL, NULL));
  oc_transpose4(tmp, out, o->n, o->transposed); /* the device's layout */
fail:
  free(tmp);
  return err;
}

cl_int wl_ocean_transform(wl_ocean *o, int forward, cl_float2 *data) {
  cl_int err = CL_SUCCESS;
  cl_command_queue q = o->cl->queue;
  cl_float2 *tmp = malloc(o->spec_bytes);
  if (!tmp) return WL_ERR_NOMEM;
  oc_transpose4(data, tmp, o->n, o->transposed); /* transposed result of X^T is FFT(X) */
  CL_CHECK(clEnqueueWriteBuffer(q, o->spec_buf, CL_TRUE, 0, o->spec_bytes, tmp, 0, NULL, NULL));
  CL_CHECK(oc_fft(o, forward ? CLFFT_FORWARD : CLFFT_BACKWARD, 4));
  CL_CHECK(clEnqueueReadBuffer(q, o->fft_buf, CL_TRUE, 0, o->spec_bytes, data, 0, NULL, NULL));
fail:
  free(tmp);
  return err;
}

cl_int wl_ocean_evaluate(wl_ocean *o, double time_s, wl_ocean_fields *out) {
  cl_int err = CL_SUCCESS;
  cl_command_queue q = o->cl->queue;
  size_t nn = (size_t)o->n * (size_t)o->n;
  cl_float4 *disp = NULL;
  cl_float2 *slope = NULL;
  int slots = oc_slots(o);
  if (slots == 2 && !o->has_plan2) { /* bake outside the timed stages */
    CL_CHECK(oc_make_plan(o, 2, &o->plan2));
    o->has_plan2 = 1;
  }
  double t0 = wl_now();
  CL_CHECK(oc_spectrum(o, time_s, slots));
  CL_CHECK(clFinish(q));
  double t1 = wl_now();
  CL_CHECK(oc_fft(o, CLFFT_BACKWARD, slots));
  CL_CHECK(clFinish(q));
  double t2 = wl_now();
  cl_uint n = (cl_uint)o->n;
  cl_float lambda = (cl_float)o->d.choppiness;
  CL_CHECK(wl_cl_args(o->k_asm, 6, WL_ARG(o->fft_buf), WL_ARG(o->disp_buf),
                      WL_ARG(o->nrm_buf), WL_ARG(o->slope_buf), WL_ARG(n), WL_ARG(lambda)));
  CL_CHECK(wl_cl_run1d(o->cl, o->k_asm, nn, OC_WG));
  CL_CHECK(clFinish(q));
  double t3 = wl_now();
  if (!out) return CL_SUCCESS;
  out->spectrum_ms = 1e3 * (t1 - t0), out->fft_ms = 1e3 * (t2 - t1);
  out->assembly_ms = 1e3 * (t3 - t2);
  if (out->raw)
    CL_CHECK(clEnqueueReadBuffer(q, o->fft_buf, CL_TRUE, 0, o->spec_bytes, out->raw, 0, NULL,
                                 NULL));
  if (out->normal)
    CL_CHECK(clEnqueueReadBuffer(q, o->nrm_buf, CL_TRUE, 0, o->nrm_bytes, out->normal, 0, NULL,
                                 NULL));
  if (out->height || out->disp || out->jacobian) {
    disp = malloc(o->disp_bytes);
    if (!disp) {
      err = WL_ERR_NOMEM;
      goto fail;
    }
    CL_CHECK(clEnqueueReadBuffer(q, o->disp_buf, CL_TRUE, 0, o->disp_bytes, disp, 0, NULL, NULL));
    out->num_folded = 0;
    for (size_t i = 0; i < nn; ++i) {
      if (out->height) out->height[i] = disp[i].s[1];
      if (out->disp) out->disp[2 * i] = disp[i].s[0], out->disp[2 * i + 1] = disp[i].s[2];
      if (out->jacobian) {
        out->jacobian[i] = disp[i].s[3];
        out->num_folded += disp[i].s[3] < 0;
      }
    }
  }
  if (out->slope) {
    slope = malloc(o->slope_bytes);
    if (!slope) {
      err = WL_ERR_NOMEM;
      goto fail;
    }
    CL_CHECK(clEnqueueReadBuffer(q, o->slope_buf, CL_TRUE, 0, o->slope_bytes, slope, 0, NULL,
                                 NULL));
    for (size_t i = 0; i < nn; ++i)
      out->slope[2 * i] = slope[i].s[0], out->slope[2 * i + 1] = slope[i].s[1];
  }
  out->read_ms = 1e3 * (wl_now() - t3);
fail:
  free(disp);
  free(slope);
  return err;
}
