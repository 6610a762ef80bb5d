/* env_light.c: see env_light.h. */
#include "env_light.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image.h"
#include "sky.h"
#include "texture.h"
#include "wl_error.h"
#include "wl_log.h"

#define ENV_PI 3.14159265358979323846
#define ENV_SUB 2          /* sub-points per cell and axis */
#define ENV_FLOOR 1e-3     /* of the mean cell value, added where the radiance may be > 0 */

/* The direction of (phi, theta) (kernels/shared/env.h's axes). */
static void env_dir(double phi, double theta, double d[3]) {
  d[0] = sin(theta) * cos(phi), d[1] = cos(theta), d[2] = sin(theta) * sin(phi);
}

/* f[i * w + j]: the sky's mean channel radiance over cell (i, j), ENV_SUB^2 points. */
static void env_fill_sky(const wl_sky_model *m, double scale, int w, int h, double *f) {
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j) {
      double acc = 0;
      for (int a = 0; a < ENV_SUB; ++a)
        for (int b = 0; b < ENV_SUB; ++b) {
          double d[3], rgb[3];
          env_dir(2 * ENV_PI * (j + (b + 0.5) / ENV_SUB) / w, ENV_PI * (i + (a + 0.5) / ENV_SUB) / h, d);
          wl_sky_rgb(m, d, scale, rgb);
          acc += (rgb[0] + rgb[1] + rgb[2]) / 3;
        }
      f[i * w + j] = acc / (ENV_SUB * ENV_SUB);
    }
}

/* The same for the environment image (nearest texel, decoded as the texture set decodes
 * it), times the scale's mean. Logs and returns WL_ERR_IO when the file cannot be read. */
static cl_int env_fill_image(const wl_scene *s, int w, int h, double *f) {
  const wl_texture *t = &s->textures[s->env_tex];
  const wl_scene_image *im = &s->images[t->image];
  int iw, ih, srgb = 0;
  float *px = NULL;
  char err[WL_PATH_MAX + 128];
  if (wl_image_read_rgba(im->path, WL_TEX_MAX_TEXELS, &iw, &ih, &px, &srgb, err, sizeof err)) {
    wl_logf("%s: background: %s", s->path, err);
    return WL_ERR_IO;
  }
  int dec = im->colorspace == WL_TEX_CS_SRGB || (im->colorspace == WL_TEX_CS_AUTO && srgb);
  double scale = (s->background[0] + s->background[1] + s->background[2]) / 3.0;
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j) {
      double acc = 0;
      for (int a = 0; a < ENV_SUB; ++a)
        for (int b = 0; b < ENV_SUB; ++b) {
          double phi = 2 * ENV_PI * (j + (b + 0.5) / ENV_SUB) / w;
          double theta = ENV_PI * (i + (a + 0.5) / ENV_SUB) / h;
          double u = 0.5 + phi / (2 * ENV_PI) + t->uv_xform.s[2], v = theta / ENV_PI;
          int x = (int)floor((u - floor(u)) * iw), y = (int)floor(v * ih); /* y: top first */
          x = x < 0 ? 0 : (x >= iw ? iw - 1 : x), y = y < 0 ? 0 : (y >= ih ? ih - 1 : y);
          const float *p = px + 4 * ((size_t)y * iw + x);
          for (int c = 0; c < 3; ++c)
            acc += fmax(dec ? wl_texture_srgb_to_linear(p[c]) : p[c], 0.0f) / 3;
        }
      f[i * w + j] = acc * scale / (ENV_SUB * ENV_SUB);
    }
  free(px);
  return CL_SUCCESS;
}

/* Irradiance of an upward (up = 1) or downward facing plane from the cells' radiance. */
static double env_irradiance(const double *f, int w, int h, int up) {
  double e = 0;
  for (int i = 0; i < h; ++i) {
    double t0 = ENV_PI * i / h, t1 = ENV_PI * (i + 1) / h, tc = 0.5 * (t0 + t1);
    double dw = 2 * ENV_PI / w * (cos(t0) - cos(t1)), c = up ? cos(tc) : -cos(tc);
    if (c <= 0) continue;
    for (int j = 0; j < w; ++j) e += f[i * w + j] * c * dw;
  }
  return e;
}

/* The header and cdfs (kernels/shared/env.h) from cell values f, into out. Cells whose
 * radiance may be positive (lit != 0: every cell of an image, the sky's above the horizon)
 * get ENV_FLOOR of the mean added. Returns -1 when everything is 0. */
static int env_pack(double *f, int w, int h, int sky, uint32_t light, float *out) {
  double mean = 0;
  for (int k = 0; k < w * h; ++k) mean += f[k] / (w * h);
  if (!(mean > 0)) return -1;
  out[0] = (float)w, out[1] = (float)h, out[2] = 0, out[3] = (float)light;
  float *marg = out + 4, *rows = marg + h + 1;
  double total = 0, *rsum = calloc((size_t)h, sizeof *rsum);
  if (!rsum) return -2;
  for (int i = 0; i < h; ++i) {
    double st = sin(ENV_PI * (i + 0.5) / h);
    int lit = !sky || ENV_PI * i / h < 0.5 * ENV_PI;
    float *row = rows + (size_t)i * (w + 1);
    double acc = 0;
    row[0] = 0;
    for (int j = 0; j < w; ++j) {
      double g = (f[i * w + j] + (lit ? ENV_FLOOR * mean : 0)) * st;
      acc += g;
      row[j + 1] = (float)acc;
    }
    for (int j = 1; j <= w; ++j) row[j] = acc > 0 ? (float)(row[j] / acc) : (float)j / w;
    row[w] = 1.0f;
    rsum[i] = acc, total += acc;
  }
  double acc = 0;
  marg[0] = 0;
  for (int i = 0; i < h; ++i) acc += rsum[i], marg[i + 1] = (float)(acc / total);
  marg[h] = 1.0f;
  free(rsum);
  return 0;
}

/* The environment's table (tab, env_light.h's size) and its power (W) for the selection
 * of lights: the larger irradiance of an up- or down-facing plane times pi R^2, R half the
 * bounds' diagonal, as a sun's. */
static cl_int env_table(const wl_scene *s, const wl_sky_model *m, float *tab, double *power) {
  int w = s->env.res[0], h = s->env.res[1];
  double *f = malloc((size_t)w * h * sizeof *f);
  cl_int err = CL_SUCCESS;
  if (!f) return WL_ERR_NOMEM;
  if (s->sky.on) env_fill_sky(m, s->sky.scale, w, h, f);
  else if ((err = env_fill_image(s, w, h, f))) goto done;
  double e = fmax(env_irradiance(f, w, h, 1), s->sky.on ? 0 : env_irradiance(f, w, h, 0));
  double r2 = 0;
  for (int a = 0; a < 3; ++a) r2 += 0.25 * pow((double)s->bounds_max[a] - s->bounds_min[a], 2);
  *power = e * ENV_PI * r2;
  int rc = env_pack(f, w, h, s->sky.on, s->env.light, tab);
  if (rc == -2) err = WL_ERR_NOMEM;
  if (rc == -1) { /* a black environment: uniform table, never chosen (power 0) */
    for (int k = 0; k < w * h; ++k) f[k] = 1;
    env_pack(f, w, h, 0, s->env.light, tab);
    *power = 0;
  }
done:
  free(f);
  return err;
}

size_t wl_env_table_floats(int w, int h) {
  return 4 + (size_t)(h + 1) + (size_t)h * (w + 1);
}

cl_int wl_env_tail(const wl_scene *s, float **tail, size_t *n, double *env_power) {
  *tail = NULL, *n = 0, *env_power = 0;
  int sampled = s->env.sample && s->integrator_type == WL_INTEGRATOR_PT &&
                s->env.light < s->num_lights && s->lights[s->env.light].type == WL_LIGHT_ENV;
  size_t nsky = s->sky.on ? WL_SKY_BLOCK : 0;
  size_t ntab = sampled ? wl_env_table_floats(s->env.res[0], s->env.res[1]) : 0;
  if (!nsky && !ntab) return CL_SUCCESS;
  wl_sky_model m;
  if (s->sky.on && wl_sky_setup(s->sky.turbidity, s->sky.sun_dir, &m)) {
    wl_logf("%s: background: the sky model refused turbidity %g", s->path, s->sky.turbidity);
    return WL_ERR_SCENE;
  }
  float *t = malloc((nsky + ntab) * sizeof *t);
  if (!t) return WL_ERR_NOMEM;
  if (nsky) wl_sky_pack(&m, s->sky.scale, t);
  cl_int err = ntab ? env_table(s, &m, t + nsky, env_power) : CL_SUCCESS;
  if (err) {
    free(t);
    return err;
  }
  *tail = t, *n = nsky + ntab;
  return CL_SUCCESS;
}
