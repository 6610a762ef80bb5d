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

/* The half-buffer estimate of the relMSE of full = (ha + hb) / 2 against the (unknown) truth:
 * mean((ha-hb)^2 / (full^2 + 0.01)) / 4. With ha, hb independent, each of variance 2 var(full)
 * (half the samples), E[(ha-hb)^2] = 4 var(full); the estimate is biased for bias-free
 * estimators only by using full instead of the truth in the denominator. */
double wl_compare_half_estimate(const float *ha, const float *hb, const float *full, size_t n);
#endif
