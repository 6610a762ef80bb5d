/* estimate.h: the renderer's own error estimate, a variance part and a bias part, for
 * render.c (stats.estimated_relmse*, --target-error). Not a public header.
 *
 * relMSE(F) ~ mean over pixels and channels of (bias^2 + var) / (truth^2 + 0.01), so the
 * estimate is the sum of two means with the same denominators (max(A*B, 0) + 0.01 of the
 * image's even and odd halves A, B, host/compare.h):
 *   variance  the even/odd half images (pathtrace.h, compare.h). pt: the films; pm: the
 *             films plus the photon maps' own noise (below); sppm: the films plus each half's
 *             own photon part (below).
 *   bias      pt: 0, it is unbiased. pm: the density estimates' kernel bias by Richardson
 *             extrapolation (below); -1 where not estimated. sppm: extrapolated from the
 *             radius schedule (below); -1 before 4 passes.
 *
 * pm. Its maps are traced once and shared by every camera sample, so the half images see
 * camera noise only: neither the maps' noise nor the blur of the density estimate. Both
 * come from the sample-point estimate itself (kd_splat_sum, kernels/shared/kdtree.h), in the
 * same traversal, when the program has -DWL_PM_BIAS_EST=1. Each photon p adds a_p (its disc
 * of radius r_p) and would add s_p with its disc shrunk to r_p / sqrt 2 (same kernel shape and
 * normalisation); for a smooth density E(r) = E0 + c r^2 + O(r^4) (sample-point estimates
 * too: r_p = h g(p), the expansion is in h^2), so the leading bias is 2 (E(r) - E(r/sqrt 2)).
 * The photons are split into two halves by a hash of each one's position (independent of
 * the others; heap-order parity pairs spatial neighbours); per query, with S_h and S_h' the
 * sums of a_p and of s_p over half h, d = S1 - S0 and g_h = S_h - S_h'. Given the camera samples,
 * the two halves are independent estimates (each times 2) of the same sum, so
 *   photon variance of the estimate  E[d^2] = var(S0 + S1),
 *   bias^2                           E[D0 D1] = b^2, D_h = 2 (2 S_h - 2 S_h') = 4 g_h
 * (the product of two independent estimates of b: their noise does not inflate it). The
 * shading kernel weights d, g0, g1 as the estimate enters the pixel (path weight and BRDF
 * value: pm_estimate, pm_err_store) over the caustic-map and global-map terms of the first
 * diffuse vertex and the final-gather vertex, into pm_err (3 float4 a pixel, summed over
 * the pixel's samples); wl_estimate_pm_parts divides by the sample count and adds, per
 * pixel and channel over max(A B, 0) + 0.01, d^2 to the variance part and 16 g0 g1 to the
 * bias part (its sum clamped at 0, as sppm's). Checked in tests/test_estimate.c (a quadratic
 * density: the Richardson term equals the kernel's bias F0 A m2 within 1.5 %; 1024
 * independent queries: mean d^2 / variance 0.98, mean 16 g0 g1 / D^2 0.95) and against pt
 * references in tests/long/test_estimate_long.c (docs/photon-mapping.md has the ratios).
 * Limits: the estimate measures the kernel's blur and the maps' noise only. It does not see
 * pm's other differences from pt: with the same max_depth pm counts longer paths than pt
 * (camera depth plus photon depth), +3.7 % red on tests/scenes/est_box.json at max_depth 6,
 * which the long test avoids with max_depth 16, and on tests/scenes/est_pool.json it runs
 * low even then (estimate / true 0.54-0.86, box 1.14-1.32): part of pm's difference from pt
 * there is neither blur nor noise, not tracked down. The bias part is B^2 of the pixel's own
 * camera samples, so their spread of B makes it slightly high at very few spp; the r^2 law
 * fails at edges of the light, as for sppm. Cost: the sums add ~14 % to a pm render's time
 * (scenes/pool.json pm, 96 x 96, 8 spp, 1e5 + 2e5 photons: render loop medians 0.976 ->
 * 1.113 s; compiled out, 0.822 s on main -> 0.780 s, noise), so they are compiled in only
 * when asked for (--target-error, --estimate-bias, wl_render_opts.pm_error_estimate);
 * otherwise, and with integrator.precompute false (the k-NN estimate has no such sums: a
 * balloon estimate would need more queries, k and k/2 nearest, per photon half), the bias
 * part is -1.
 *
 * sppm. With tau and R as sppm_gather keeps them, S = tau / (pi R^2) after pass i minus its
 * value before is c_i = Phi_i / (pi R_i^2), pass i's own density estimate with the radius R_i
 * it was gathered with (tau's rescaling telescopes), and the photon part after N passes is
 * the mean of the c_i. The host reads (tau, R) after every pass and keeps, per pixel, the sums
 * of c_i over the even and the odd passes and of R_i^2, cumulative over [0, N) and as they
 * were at the last two powers of two. Variance: each film half plus the mean c_i of the same
 * passes. Bias: split the passes into a first segment [0, m) and a second [m, N) (m the last
 * power of two with N - m >= 2, else the one before), with means A and B. The leading term of
 * a disc density estimate's bias is c R^2 (c = Laplacian / 8 of the irradiance term, where it
 * is smooth), so b_A = c rho_A, b_B = c rho_B, b_N = c rho_N with rho the mean R_i^2 over the
 * segment or all passes, and
 *   b_N = (b_A - b_B) rho_N / (rho_A - rho_B),
 *   E[(A - B)^2] = (b_A - b_B)^2 + var(A) + var(B),
 *   var(A) + var(B) = kappa E[(Ebar - Obar)^2], kappa = (1/m + 1/(N-m)) / (1/nE + 1/nO),
 * Ebar, Obar the mean c_i over the even and odd passes (nE, nO of them): for m = N/2 both
 * sides are 4/N^2 times the sum of the passes' variances, whatever they are; otherwise kappa
 * assumes equal ones. The even/odd difference holds almost no bias drift (the halves
 * interleave), a within-segment one would (the radius falls fastest in the first passes). So
 *   bias^2 ~ (rho_N / (rho_A - rho_B))^2 ((A - B)^2 - kappa (Ebar - Obar)^2)
 * per pixel and channel, summed over the image and clamped at 0 (the per-pixel term is an
 * unbiased but noisy difference); it needs N >= 4. For the schedule R_i^2 ~ i^(alpha-1) and
 * m = N/2 the factor is (q + 1) / (2 (q - 1)), q = rho_A / rho_B = 2^(-alpha) /
 * (1 - 2^(-alpha)): 1.93 for alpha = 2/3; the host uses each pixel's measured radii instead.
 * A pixel whose radius did not shrink (no photons yet, or alpha = 1) adds no bias term. The
 * R^2 law fails where the disc straddles an edge of the light (shadow or geometry edges,
 * where the bias grows as R): there the part is an approximation.
 *
 * sppm with photon beams: their radiance is in the film, and their bias is extrapolated from
 * the film's pass values with the beams' own schedule (beam_estimate.h). */
#ifndef WL_ESTIMATE_H
#define WL_ESTIMATE_H
#include "render.h"

typedef struct wl_estimate wl_estimate;

/* After render_open: the estimate's state for r (sppm's per-pixel sums; nothing for pt, pm).
 * *e is NULL-safe for estimate_close. */
cl_int estimate_open(wl_renderer *r, wl_estimate **e);
/* sppm: stops tracking (estimate_now then gives -1, "not estimated") and says why in the
 * log: after a host allocation failed, or on a resumed render, whose per-pass sums before the
 * checkpoint are not in it. No-op for pt and pm. */
void estimate_drop_sppm(wl_estimate *e, const char *why);
/* After every whole pass (sppm: reads tau and R back and updates the sums). */
cl_int estimate_pass(wl_renderer *r, wl_estimate *e);
/* The estimate now: reads the films into r->film, r->film_odd; *var -1 before 2 passes,
 * *bias -1 where not estimated (pm; sppm before 4 passes), 0 for pt. */
cl_int estimate_now(wl_renderer *r, wl_estimate *e, double *var, double *bias);
void estimate_close(wl_estimate *e);
/* pm's parts from the films (npix RGBW sums, as wl_compare_half_estimate_films reads them)
 * and the pm_err sums err (npix * 3 RGBW: d, g0, g1, summed over the pixel's samples):
 * *var = the films' half-image term plus d^2, *bias = 16 g0 g1 (clamped at 0), both as means
 * over the pixels with two non-empty halves and their channels, over max(A B, 0) + 0.01;
 * -1 when no pixel has two halves. */
void wl_estimate_pm_parts(const float *film, const float *odd, const float *err, size_t npix,
                          double *var, double *bias);

#endif
