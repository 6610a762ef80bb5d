/* compare.h: image error metrics (waterlight compare, the half-buffer estimate, tools/sweep.py).
 *
 * Images are w*h*ch linear floats as in image.h; b is the reference. Every metric runs over
 * all pixels and channels alike:
 *   mse      mean((a-b)^2);            rmse = sqrt(mse)
 *   relmse   mean((a-b)^2 / (b^2 + 0.01))   (0.01 = WL_RELMSE_EPS keeps dark pixels finite)
 *   psnr_db  10 log10(peak^2 / mse) with peak = 1.0 (linear radiance, not the image's maximum);
 *            +inf when mse == 0
 *   max_abs  max |a-b|
 *   frac_over  fraction of PIXELS whose largest channel |a-b| exceeds threshold
 *            (the Blender render tests' 0.016 by default)
 * Non-finite values are not filtered: a NaN in either image makes the sums NaN, on purpose,
 * so that a broken render cannot compare as good. Sums are in double.
 */
#ifndef WL_COMPARE_H
#define WL_COMPARE_H
#include <stddef.h>

#define WL_RELMSE_EPS 0.01
#define WL_COMPARE_THRESHOLD 0.016
#define WL_PSNR_PEAK 1.0

typedef struct {
  double mse, rmse, relmse, psnr_db, max_abs, frac_over;
  double threshold;
  size_t pixels_over;
} wl_compare_metrics;

/* Fills m from a (test) against b (reference); w, h, ch > 0. Returns 0, or -1 on bad sizes. */
int wl_compare_images(const float *a, const float *b, int w, int h, int ch, double threshold,
                      wl_compare_metrics *m);

/* The half-buffer estimate of the relMSE of the full image F = (A + B) / 2 from two
 * independent half images A, B (each of n values, same sample count): the mean over values of
 *   (A-B)^2 / (max(A*B, 0) + 0.01) / 4.
 * Numerator: var(A) = var(B) = 2 var(F) (half the samples), so E[(A-B)^2] = 4 var(F).
 * Denominator: E[A*B] = truth^2 exactly (independence), where the textbook F^2 is not: a
 * firefly in one half puts x^2 in F^2 and caps that pixel's term near 1, so F^2 misses the
 * very noise relMSE weighs most. Measured on scenes/tiny_pool.json (caustic fireflies) against
 * a 1024-spp reference: F^2 gives 0.001x the true relMSE at 8 spp; A*B gives 2.1x at 8 spp
 * and 0.9-1.15x at 32 spp (1/(A*B + eps) is convex: with very few samples it over-estimates,
 * the safe side for a stopping rule). Noise only: the bias of a biased integrator is
 * invisible to it. Returns 0 for n == 0. */
double wl_compare_half_estimate(const float *ha, const float *hb, size_t n);

/* The same estimate from the renderer's films: film and odd are npix RGBW sums (4 floats a
 * pixel, w = samples), film over all passes, odd over the odd passes. Per pixel, with
 * n = film.w, nB = odd.w, nA = n - nB, A = (film-odd)/nA, B = odd/nB, each channel adds
 * (A-B)^2 / (max(A*B, 0) + 0.01) / (n (1/nA + 1/nB)): var(A) = v n/nA, var(B) = v n/nB for
 * v = var(F), and the factor is 4 when nA = nB. Pixels with an empty half are skipped.
 * Returns the mean over the pixels and channels used, or -1 when no pixel has two non-empty
 * halves. */
double wl_compare_half_estimate_films(const float *film, const float *odd, size_t npix);

/* One value's term of the films estimate: (a-b)^2 / (max(a*b, 0) + 0.01) / k, for half means
 * a, b and k = n (1/nA + 1/nB). */
double wl_compare_half_term(double a, double b, double k);
#endif
