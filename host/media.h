/* media.h: participating media on the host: the water presets by name, validation of user
 * parameters, and the helpers the scene loader calls. The struct is wl_medium
 * (kernels/shared/wl_media_types.h), the device functions are in kernels/shared/media.h,
 * the model, estimators and sources in docs/media.md.
 *
 * Use (scene loader): start from wl_medium_preset(name, &m) or from explicit coefficients
 * with wl_medium_set(&m, sigma_a, sigma_s, g, err, n); wl_medium_set (and every function
 * that writes a wl_medium) fills flags; upload the wl_medium array as-is.
 *
 * Errors: functions return CL_SUCCESS or WL_ERR_SCENE; err (when non-NULL, errn > 0) then
 * holds one line without a trailing newline, e.g.
 *   "sigma_a[1] = -0.5: must be >= 0 (per metre)"
 *   "g = 1.5: |g| must be <= 1"
 *   "unknown medium preset 'water_muddy' (water_clear, water_coastal, water_turbid)"
 */
#ifndef WL_MEDIA_HOST_H
#define WL_MEDIA_HOST_H
#include <stddef.h>
#include "cl_util.h"
#include "../kernels/shared/wl_media_types.h"

/* Largest accepted sigma_a, sigma_s (and their sum) per metre: a 10 um mean free path. The
 * device code is tested from 1e-6 to 1e5 per metre over distances up to 1e6 m. */
#define WL_MEDIUM_SIGMA_MAX 1.0e5f

/* Representative wavelengths (nm) of the R, G, B channels of the presets. */
#define WL_MEDIUM_LAMBDA_R 680.0
#define WL_MEDIUM_LAMBDA_G 550.0
#define WL_MEDIUM_LAMBDA_B 440.0

/* Preset by name: "water_clear", "water_coastal", "water_turbid" (also "water", the same as
 * water_clear, and "vacuum"). Writes *m (flags set). */
cl_int wl_medium_preset(const char *name, wl_medium *m, char *err, size_t errn);
/* Number of named presets and the i-th name (NULL past the end), for --help and errors. */
int wl_medium_preset_count(void);
const char *wl_medium_preset_name(int i);

/* Validates and writes *m from rgb coefficients (per metre) and the HG g; flags set. */
cl_int wl_medium_set(wl_medium *m, const float sigma_a[3], const float sigma_s[3], float g,
                     char *err, size_t errn);
/* The same from attenuation sigma_t and single-scattering albedo (each in [0, 1]):
 * sigma_s = albedo sigma_t, sigma_a = sigma_t - sigma_s. */
cl_int wl_medium_set_albedo(wl_medium *m, const float sigma_t[3], const float albedo[3],
                            float g, char *err, size_t errn);
/* Checks an existing medium (e.g. after --set overrides) without changing it. */
cl_int wl_medium_validate(const wl_medium *m, char *err, size_t errn);
/* Multiplies sigma_a and sigma_s by s >= 0 (a "density" knob), validates, refreshes flags. */
cl_int wl_medium_scale(wl_medium *m, float s, char *err, size_t errn);
/* Recomputes m->flags from the coefficients and g. */
void wl_medium_update_flags(wl_medium *m);

/* Host references in double (tests, tools): e^{-sigma_t d} per channel (1 where
 * sigma_t = 0, whatever d), and the single-scattering albedo. */
void wl_medium_transmittance(const wl_medium *m, double d, double out[3]);
void wl_medium_albedo(const wl_medium *m, double out[3]);

/* Pure-water absorption (Pope & Fry 1997), per metre, linearly interpolated in the table of
 * shared/WATER.md (440..700 nm); clamped to the end values outside. */
double wl_water_absorption(double lambda_nm);
/* Pure-water scattering (Morel 1974, via Mobley 1994): 16.06 * 4.72e-4 * (400/lambda)^4.32. */
double wl_water_scattering(double lambda_nm);
#endif
