/* media.c: see media.h. Sources of every number: docs/media.md and shared/WATER.md. */
#include "media.h"
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

_Static_assert(sizeof(wl_medium) == 48, "wl_medium layout changed: update wl_media_types.h");
_Static_assert(offsetof(wl_medium, sigma_a) == 0, "wl_medium vectors first");
_Static_assert(offsetof(wl_medium, sigma_s) == 16, "wl_medium vectors first");
_Static_assert(offsetof(wl_medium, g) == 32, "wl_medium scalars after the vectors");
_Static_assert(offsetof(wl_medium, flags) == 36, "wl_medium flags");
_Static_assert(offsetof(wl_medium, pad1) == 44, "wl_medium padded to 48 bytes");
_Static_assert(sizeof(cl_float4) == 16, "cl_float4 is four packed floats");

static cl_int media_fail(char *err, size_t n, const char *fmt, ...) {
  if (err && n > 0) {
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(err, n, fmt, ap);
    va_end(ap);
    if (k < 0) err[0] = '\0';
  }
  return WL_ERR_SCENE;
}

/* Pope & Fry 1997 pure-water absorption, m^-1 (shared/WATER.md). */
static const double pf_nm[] = {440, 450, 500, 550, 600, 650, 680, 700};
static const double pf_a[] = {0.00635, 0.00922, 0.0204, 0.0565, 0.2224, 0.340, 0.465, 0.624};
#define PF_N ((int)(sizeof pf_nm / sizeof pf_nm[0]))

double wl_water_absorption(double l) {
  if (!(l > pf_nm[0])) return pf_a[0];
  if (l >= pf_nm[PF_N - 1]) return pf_a[PF_N - 1];
  int i = 0;
  while (l > pf_nm[i + 1]) ++i;
  double f = (l - pf_nm[i]) / (pf_nm[i + 1] - pf_nm[i]);
  return pf_a[i] + f * (pf_a[i + 1] - pf_a[i]);
}

double wl_water_scattering(double l) { return 16.06 * 4.72e-4 * pow(400.0 / l, 4.32); }

/* Petzold's measured water types (Mobley 1994, about 514-530 nm; shared/WATER.md): total
 * scattering b per metre. The particle part b_p = b - b_w(PETZOLD_NM) is taken as spectrally
 * flat (grey) and added to pure-water scattering b_w(lambda) per channel. The HG g is the
 * mean cosine of that mixture at the green wavelength: water scattering is nearly symmetric
 * (g = 0), particles follow the Petzold average (g = 0.924), and a mixture's mean cosine is
 * the scattering-weighted mean of its parts' mean cosines. */
#define PETZOLD_NM 520.0
#define PETZOLD_G 0.924

typedef struct {
  const char *name;
  double b_petzold; /* < 0: vacuum */
} media_preset;

static const media_preset presets[] = {
    {"water_clear", 0.037},   /* Petzold clear ocean:    a 0.114, b 0.037, c 0.151 */
    {"water_coastal", 0.219}, /* Petzold coastal:        a 0.179, b 0.219, c 0.398 */
    {"water_turbid", 1.824},  /* Petzold turbid harbour: a 0.366, b 1.824, c 2.190 */
    {"water", 0.037},         /* alias of water_clear */
    {"vacuum", -1.0},
};
#define NPRESETS ((int)(sizeof presets / sizeof presets[0]))

int wl_medium_preset_count(void) { return NPRESETS; }
const char *wl_medium_preset_name(int i) { return i >= 0 && i < NPRESETS ? presets[i].name : NULL; }

cl_int wl_medium_preset(const char *name, wl_medium *m, char *err, size_t errn) {
  for (int i = 0; name && i < NPRESETS; ++i) {
    if (strcmp(name, presets[i].name)) continue;
    float sa[3] = {0, 0, 0}, ss[3] = {0, 0, 0}, g = 0.0f;
    if (presets[i].b_petzold >= 0.0) {
      const double lam[3] = {WL_MEDIUM_LAMBDA_R, WL_MEDIUM_LAMBDA_G, WL_MEDIUM_LAMBDA_B};
      double bp = presets[i].b_petzold - wl_water_scattering(PETZOLD_NM);
      for (int c = 0; c < 3; ++c) {
        sa[c] = (float)wl_water_absorption(lam[c]);
        ss[c] = (float)(wl_water_scattering(lam[c]) + bp);
      }
      g = (float)(PETZOLD_G * bp / (bp + wl_water_scattering(WL_MEDIUM_LAMBDA_G)));
    }
    return wl_medium_set(m, sa, ss, g, err, errn);
  }
  char list[256] = "";
  size_t k = 0;
  for (int i = 0; i < NPRESETS && k < sizeof list; ++i) {
    int w = snprintf(list + k, sizeof list - k, "%s%s", i ? ", " : "", presets[i].name);
    if (w < 0) break;
    k += (size_t)w;
  }
  return media_fail(err, errn, "unknown medium preset '%s' (%s)", name ? name : "(null)", list);
}

static cl_int check_sigma(const char *what, int c, double v, char *err, size_t errn) {
  if (isnan(v)) return media_fail(err, errn, "%s[%d] is not a number", what, c);
  if (v < 0.0) return media_fail(err, errn, "%s[%d] = %g: must be >= 0 (per metre)", what, c, v);
  if (!(v <= WL_MEDIUM_SIGMA_MAX))
    return media_fail(err, errn, "%s[%d] = %g: more than the limit of %g per metre", what, c, v,
                      (double)WL_MEDIUM_SIGMA_MAX);
  return CL_SUCCESS;
}

static cl_int check_g(double g, char *err, size_t errn) {
  if (isnan(g)) return media_fail(err, errn, "g is not a number");
  if (!(fabs(g) <= 1.0)) return media_fail(err, errn, "g = %g: |g| must be <= 1", g);
  return CL_SUCCESS;
}

cl_int wl_medium_validate(const wl_medium *m, char *err, size_t errn) {
  cl_int e;
  for (int c = 0; c < 3; ++c) {
    if ((e = check_sigma("sigma_a", c, m->sigma_a.s[c], err, errn))) return e;
    if ((e = check_sigma("sigma_s", c, m->sigma_s.s[c], err, errn))) return e;
    double t = (double)m->sigma_a.s[c] + m->sigma_s.s[c];
    if (t > WL_MEDIUM_SIGMA_MAX)
      return media_fail(err, errn, "sigma_t[%d] = sigma_a + sigma_s = %g: more than the limit of %g per metre",
                        c, t, (double)WL_MEDIUM_SIGMA_MAX);
  }
  return check_g(m->g, err, errn);
}

void wl_medium_update_flags(wl_medium *m) {
  wl_u32 f = 0;
  float t0 = m->sigma_a.s[0] + m->sigma_s.s[0];
  for (int c = 0; c < 3; ++c) {
    if (m->sigma_s.s[c] > 0.0f) f |= WL_MEDF_SCATTERS;
    if (m->sigma_a.s[c] > 0.0f) f |= WL_MEDF_ABSORBS;
    if (m->sigma_a.s[c] + m->sigma_s.s[c] != t0) f |= WL_MEDF_CHROMATIC;
  }
  if (fabsf(m->g) >= 1.0f) f |= WL_MEDF_DELTA_PHASE;
  m->flags = f;
}

cl_int wl_medium_set(wl_medium *m, const float sigma_a[3], const float sigma_s[3], float g,
                     char *err, size_t errn) {
  wl_medium t;
  memset(&t, 0, sizeof t);
  for (int c = 0; c < 3; ++c) {
    t.sigma_a.s[c] = sigma_a[c];
    t.sigma_s.s[c] = sigma_s[c];
  }
  t.g = g;
  cl_int e = wl_medium_validate(&t, err, errn);
  if (e) return e;
  wl_medium_update_flags(&t);
  *m = t;
  return CL_SUCCESS;
}

cl_int wl_medium_set_albedo(wl_medium *m, const float sigma_t[3], const float albedo[3],
                            float g, char *err, size_t errn) {
  float sa[3], ss[3];
  cl_int e;
  for (int c = 0; c < 3; ++c) {
    if ((e = check_sigma("sigma_t", c, sigma_t[c], err, errn))) return e;
    if (isnan(albedo[c])) return media_fail(err, errn, "albedo[%d] is not a number", c);
    if (!(albedo[c] >= 0.0f && albedo[c] <= 1.0f))
      return media_fail(err, errn, "albedo[%d] = %g: must be in [0, 1]", c, (double)albedo[c]);
    ss[c] = albedo[c] * sigma_t[c];
    sa[c] = fmaxf(sigma_t[c] - ss[c], 0.0f);
  }
  return wl_medium_set(m, sa, ss, g, err, errn);
}

cl_int wl_medium_scale(wl_medium *m, float s, char *err, size_t errn) {
  if (isnan(s) || !(s >= 0.0f) || isinf(s))
    return media_fail(err, errn, "density scale %g: must be finite and >= 0", (double)s);
  float sa[3], ss[3];
  for (int c = 0; c < 3; ++c) {
    sa[c] = m->sigma_a.s[c] * s;
    ss[c] = m->sigma_s.s[c] * s;
  }
  return wl_medium_set(m, sa, ss, m->g, err, errn);
}

void wl_medium_transmittance(const wl_medium *m, double d, double out[3]) {
  for (int c = 0; c < 3; ++c) {
    double st = (double)m->sigma_a.s[c] + m->sigma_s.s[c];
    out[c] = st > 0.0 ? exp(-st * d) : 1.0;
  }
}

void wl_medium_albedo(const wl_medium *m, double out[3]) {
  for (int c = 0; c < 3; ++c) {
    double st = (double)m->sigma_a.s[c] + m->sigma_s.s[c];
    out[c] = st > 0.0 ? m->sigma_s.s[c] / st : 0.0;
  }
}
