/* ocean.h: the Tessendorf FFT ocean. A periodic N x N height field (plus slopes, choppy
 * displacement, normals and the Jacobian of the displacement) computed on the device with
 * clFFT, the plan baked once per ocean and reused for every frame.
 *
 * Conventions (tests/test_ocean.c checks each one):
 *  - grid point (i, j), i, j in [0, N): x = (i - N/2) L/N, z = (j - N/2) L/N; arrays are
 *    row-major, index j*N + i (x fastest). The patch repeats with period L in x and z.
 *  - wave vectors K = 2 pi (n, m) / L with integer n, m in [-N/2, N/2); the FFT stores mode
 *    n at index n mod N. The DC mode and the Nyquist row and column (n or m = -N/2, which
 *    have no partner -K on the grid) are zero, so every field is real.
 *  - h(x, t) = sum_K h~(K, t) e^{i K.x}: the backward FFT with scale 1 (set explicitly);
 *    the forward transform has scale 1/N^2, so forward then backward is the identity.
 *  - h0(K) = (xi_r + i xi_i)/sqrt(2) sqrt(P(K)), xi from a counter-based generator keyed
 *    by (seed, n, m): the same seed gives the same sea at every N and in any work order.
 *    h~(K,t) = h0(K) e^{i w t} + conj(h0(-K)) e^{-i w t}, w^2 = g k (deep) or
 *    g k tanh(k d). With this sign a mode h0(K) travels along -K, so the directional
 *    factors of the spectra are evaluated for -K (the sea runs downwind).
 *  - P(K) is the variance of one mode (m^2). The expected height variance of the grid is
 *    sum_K P(K) + P(-K) = 2 sum_K P(K) (wl_ocean_variance). Phillips: P = a exp(-1/(k Lw)^2)
 *    / k^4 |K^.W^|^2 exp(-k^2 l^2), Lw = V^2/g, a in m^2 rad^4/m^4 (Tessendorf's a, per mode).
 *    JONSWAP: P = S(K) dK^2 / 2 with S(K) = S(w) D(w, theta) (dw/dk) / k, the TMA factor at
 *    finite depth and Mitsuyasu cos^2s(theta/2) spreading; the variance is then the integral
 *    of the spectrum. rms_height_m > 0 rescales either spectrum so that the expected RMS
 *    height is exactly that value.
 *  - choppy displacement: D(x) = sum -i K^ h~ e^{i K.x} (Tessendorf's eq. 29 spectrum). The
 *    vertex is x - lambda D: with Tessendorf's printed "+" the troughs, not the crests, are
 *    pinched (for h = cos kx, D = sin kx); the minus makes lambda > 0 sharpen crests.
 *    disp = -lambda D is what the outputs hold; J = (1 + d disp_x/dx)(1 + d disp_z/dz)
 *    - (d disp_x/dz)^2, J < 0 where the surface folds (a foam mask).
 *  - normals: from the slopes (-hx, 1, -hz) when lambda == 0, else the cross product of the
 *    displaced surface's derivatives (its y component is J: folded points face down). A
 *    degenerate normal (zero length) becomes (0, 1, 0).
 *  - FFT work: four complex transforms per frame, each carrying two real fields (f1 + i f2):
 *    (h, hx), (hz, dDx/dx), (Dx, Dz), (dDz/dz, dDx/dz). With lambda == 0 only the first two
 *    are computed and transformed (a second, batch-2 plan baked on first use): the raw
 *    outputs 2 and 3 are then stale and the Jacobian is 1.
 *
 * This module knows nothing of scenes: the "ocean" shape and the moving of its lattice to an
 * evaluated sea are the scene's (host/scene_ocean.c, wl_scene_apply_ocean).
 *
 * Rules: create/evaluate/destroy on one thread. clfftSetup/clfftTeardown are called once
 * per process through a reference count over live oceans. All functions return cl_int
 * (CL codes, clFFT codes >= 4096, WL_ERR_*). wl_ocean_desc is zero-means-default.
 */
#ifndef WL_OCEAN_H
#define WL_OCEAN_H
#include <stddef.h>
#include <stdint.h>
#include "../kernels/shared/wl_types.h"
#include "wl_error.h"

#define WL_OCEAN_PHILLIPS 0
#define WL_OCEAN_JONSWAP 1
#define WL_OCEAN_SINGLE 2 /* tests: one mode (mode_n, mode_m) of height amplitude `amplitude` */

/* wl_ocean_desc.calibration */
#define WL_OCEAN_CAL_NONE 0     /* the amplitude is a, rms_height or the wind's default Hs */
#define WL_OCEAN_CAL_COX_MUNK 1 /* the amplitude makes the mean-square slope, resolved plus
                                   sub-grid, Cox & Munk's clean-surface 0.003 + 5.12e-3 U */
#define WL_OCEAN_CAPILLARY_L 0.01 /* m: the damping length l that calibration uses when l is
                                     0 (the slope spectrum of Phillips and JONSWAP tails
                                     diverges like log k without one) */

#define WL_OCEAN_MIN_N 16
#define WL_OCEAN_MAX_N 2048
#define WL_OCEAN_G 9.81 /* m/s^2 */

typedef struct {
  int resolution;        /* N, power of two in [16, 2048] (0: 256) */
  double size_m;         /* patch length L (0: 100 m) */
  double wind_speed_mps; /* V at 10 m (0: 10 m/s) */
  double wind_dir[2];    /* xz direction, normalized here ((0,0): +x) */
  double amplitude;      /* Phillips a, or the SINGLE mode's height amplitude (m) */
  double rms_height_m;   /* > 0: rescale the spectrum to this RMS height; amplitude and
                            rms both 0: rms = Hs/4 with Hs = 0.21 V^2/g (fully developed) */
  double cutoff_m;       /* l: small-wave damping exp(-k^2 l^2) (0: none) */
  double depth_m;        /* 0: deep water */
  double choppiness;     /* lambda (0: heights only) */
  double fetch_m;        /* JONSWAP fetch F (0: 100 km) */
  double gamma;          /* JONSWAP peak enhancement (0: 3.3) */
  uint32_t seed;
  int spectrum;          /* WL_OCEAN_* */
  int mode_n, mode_m;    /* WL_OCEAN_SINGLE: integer wave numbers of the mode */
  int calibration;       /* WL_OCEAN_CAL_*; COX_MUNK excludes a and rms_height */
} wl_ocean_desc;

struct wl_cl;
typedef struct wl_ocean wl_ocean;

/* Host outputs of one evaluation; NULL members are not read back. Each array has N*N
 * entries (times the count given), index j*N + i. */
typedef struct {
  float *height;    /* h (m) */
  float *slope;     /* 2 per point: dh/dx, dh/dz */
  float *disp;      /* 2 per point: horizontal displacement x, z (m), = -lambda D */
  float *jacobian;  /* J */
  wl_f4 *normal;    /* unit normal, w = 0 */
  cl_float2 *raw;   /* 4 N^2: the four complex FFT outputs (see above), for tests */
  /* filled in by wl_ocean_evaluate: milliseconds of each stage (clFinish after each) */
  double spectrum_ms, fft_ms, assembly_ms, read_ms;
  size_t num_folded; /* points with J < 0 (computed when jacobian != NULL) */
} wl_ocean_fields;

/* Checks a desc (after defaults); 0 or WL_ERR_ARGS with a one-line reason in err. */
int wl_ocean_validate(const wl_ocean_desc *d, char *err, size_t errn);
/* Mode variance P(K) (m^2) for the integer wave numbers (n, m); 0 for DC and Nyquist.
 * Without the rms rescale (scale = 1). */
double wl_ocean_mode_variance(const wl_ocean_desc *d, int n, int m);
/* Expected height variance of the grid, after the rms rescale: 2 sum_K P(K). */
double wl_ocean_variance(const wl_ocean *o);
/* The factor the spectrum is scaled by (rms_height or calibration; 1 otherwise). */
double wl_ocean_scale(const wl_ocean *o);
/* The same from a desc alone (host only; what wl_ocean_create will apply). */
double wl_ocean_desc_scale(const wl_ocean_desc *d);

/* ---- slopes (host/ocean_slope.c). Mean-square slope = E[hx^2 + hz^2] of the height field
 * (before the choppy displacement), Cox & Munk's sigma_u^2 + sigma_c^2. */
/* Cox & Munk 1954, clean surface: 0.003 + 5.12e-3 U, U the wind (m/s) at 12.5 m (the
 * ocean's 10 m wind is taken for it: 1-2 % apart in a neutral log profile). */
double wl_ocean_cox_munk_mss(double wind_mps);
/* d with the defaults applied (what the ocean is built from). */
void wl_ocean_resolve(const wl_ocean_desc *in, wl_ocean_desc *out);
/* The spectrum as a density over the wave-vector plane: P(K) / dK^2 (m^4) at any K
 * (kx, kz) (rad/m), unscaled; 0 at K = 0. */
double wl_ocean_density(const wl_ocean_desc *d, double kx, double kz);
/* Unscaled expected mean-square slopes: of the grid's modes, 2 sum_K k^2 P(K), and of the
 * spectrum outside the grid's square of modes |kx|, |kz| < (N/2 - 1/2) dK (the sub-grid
 * roughness the mesh cannot carry), 2 int k^2 density d^2K by quadrature (polar, log-spaced
 * in k); the latter is +inf without a damping length (l = 0). */
double wl_ocean_mss_resolved(const wl_ocean_desc *d);
double wl_ocean_mss_subgrid(const wl_ocean_desc *d);

/* Creates the ocean: clfftSetup (first ocean), plan bake for N, device buffers, h0. */
cl_int wl_ocean_create(struct wl_cl *cl, const wl_ocean_desc *desc, wl_ocean **out);
/* New parameters with the same resolution (the baked plan stays): recomputes h0. */
cl_int wl_ocean_update(wl_ocean *o, const wl_ocean_desc *desc);
/* Spectrum -> FFT -> assembly for time t; reads back what `out` asks for (out may be NULL:
 * the results stay on the device, and only the stages run). */
cl_int wl_ocean_evaluate(wl_ocean *o, double time_s, wl_ocean_fields *out);
/* Tests: packed == 0 puts h~ alone into transform 0 (its output's imaginary part is then
 * the realness check). Default is 1. */
void wl_ocean_set_packed(wl_ocean *o, int packed);
/* Tests: the four packed spectra of time t (4 N^2 complex, FFT order), before the FFT. */
cl_int wl_ocean_read_spectrum(wl_ocean *o, double time_s, cl_float2 *out);
/* Tests: in-place transform of 4 N^2 complex values through the baked plan. */
cl_int wl_ocean_transform(wl_ocean *o, int forward, cl_float2 *data);
int wl_ocean_resolution(const wl_ocean *o);
/* The device buffers the last wl_ocean_evaluate left (owned by the ocean, valid until the next
 * evaluate or destroy), N*N float4 each, index j*N + i: disp = (x displacement, h,
 * z displacement, J), nrm = (unit normal, 0). For kernels that read the sea where it is
 * (host/animate.c); the queue orders them after the evaluation. */
void wl_ocean_device_fields(const wl_ocean *o, cl_mem *disp, cl_mem *nrm);
void wl_ocean_destroy(wl_ocean *o); /* NULL-safe; the last one calls clfftTeardown */

#endif
