/* scene_sky.c: the scene's "background": a constant radiance, an environment image, or the
 * Preetham sky with its sun (host/sky.h); and the lights they add: the sky's sun (a
 * WL_LIGHT_SUN of the model's radiance) and, when the environment is sampled by next-event
 * estimation (pt only), one WL_LIGHT_ENV at the end of the lights (host/env_light.h builds
 * its table at render time). docs/scenes.md, "background", documents the keys.
 */
#include "scene_internal.h"

#include <math.h>
#include <string.h>

#include "sky.h"

#define SC_ENV_RES_DEF_U 256
#define SC_ENV_RES_DEF_V 128

/* "sample" and "resolution" of an environment object into s->env. */
static int sc_env_sampling(sc_ctx *c, const cJSON *bg, const sc_path *q, int sample_def,
                           wl_scene *s) {
  static const double res_def[2] = {SC_ENV_RES_DEF_U, SC_ENV_RES_DEF_V};
  static const sc_range r_res = {4, 4096, 0, 0};
  double res[2];
  TRY(sc_field_bool(c, bg, q, "sample", sample_def, &s->env.sample));
  TRY(sc_field_vec(c, bg, q, "resolution", 2, r_res, 0, res_def, res));
  for (int a = 0; a < 2; ++a) {
    if (res[a] != floor(res[a])) {
      sc_path rq = sc_key(q, "resolution");
      return sc_fail(c, sc_get(bg, "resolution"), &rq, "expected 2 integers in [4,4096]");
    }
    s->env.res[a] = (int)res[a];
  }
  return 0;
}

/* {"file": ..., "scale", "rotation_deg", "sample", "resolution"}: a lat-long image. */
static int sc_env_image(sc_ctx *c, const cJSON *bgj, const sc_path *q, wl_scene *s) {
  static const char *const k_env[] = {"file", "scale", "rotation_deg", "sample", "resolution",
                                      NULL};
  static const double one3[3] = {1, 1, 1}, zero = 0;
  double scale[3], rot;
  TRY(sc_keys(c, bgj, q, k_env));
  TRY(sc_field_vec(c, bgj, q, "scale", 3, R_RADIANCE, 1, one3, scale));
  TRY(sc_field_num(c, bgj, q, "rotation_deg", R_ANGLE, &zero, &rot));
  TRY(sc_env_sampling(c, bgj, q, 0, s));
  /* reuse the image-texture parser: {"texture": "image", "file": ..., "wrap": "repeat"} */
  cJSON *t = cJSON_CreateObject();
  if (!t) return sc_nomem(c);
  const cJSON *file = sc_get(bgj, "file");
  /* u (longitude) wraps around, v must not (the poles never blend with each other): the
     image's wrap becomes WL_TEX_WRAP_LONGITUDE once parsed */
  if (!cJSON_AddStringToObject(t, "texture", "image") ||
      !cJSON_AddStringToObject(t, "wrap", "clamp") ||
      (file && !cJSON_AddItemToObject(t, "file", cJSON_Duplicate(file, 1)))) {
    cJSON_Delete(t);
    return sc_nomem(c);
  }
  double mean[3];
  int rc = sc_texture(c, t, q, &s->env_tex, mean);
  cJSON_Delete(t);
  if (rc) return rc;
  c->texs[s->env_tex].uv_xform.s[2] = (float)(rot / 360.0); /* longitude offset */
  c->images[c->texs[s->env_tex].image].wrap = WL_TEX_WRAP_LONGITUDE;
  s->env_map = 1;
  for (int a = 0; a < 3; ++a) s->background[a] = (float)scale[a];
  return 0;
}

/* {"sky": "preetham", "turbidity", "scale", "sun": {direction, angular_radius_deg},
 *  "sample", "resolution"}. */
static int sc_sky(sc_ctx *c, const cJSON *bgj, const sc_path *q, wl_scene *s) {
  static const char *const k_sky[] = {"sky",    "turbidity", "scale", "sun",
                                      "sample", "resolution", NULL};
  static const char *const k_sun[] = {"direction",   "elevation_deg",      "azimuth_deg",
                                      "solar_position", "angular_radius_deg", NULL};
  static const char *const models[] = {"preetham", NULL};
  static const double t_def = 3, one = 1, radius_def = 0.27;
  const sc_range r_t = {WL_SKY_T_MIN, WL_SKY_T_MAX, 0, 0}, r_scale = {0, 1e6, 0, 0};
  int model;
  TRY(sc_keys(c, bgj, q, k_sky));
  TRY(sc_field_enum(c, bgj, q, "sky", models, -1, &model));
  TRY(sc_field_num(c, bgj, q, "turbidity", r_t, &t_def, &s->sky.turbidity));
  TRY(sc_field_num(c, bgj, q, "scale", r_scale, &one, &s->sky.scale));
  TRY(sc_env_sampling(c, bgj, q, 0, s));
  const cJSON *sun = sc_get(bgj, "sun");
  sc_path sq = sc_key(q, "sun");
  if (!sun) return sc_missing(c, bgj, q, "sun", "an object giving the sun's direction");
  if (!cJSON_IsObject(sun)) return sc_fail(c, sun, &sq, "expected an object");
  TRY(sc_keys(c, sun, &sq, k_sun));
  TRY(sc_sun_direction(c, sun, &sq, s->sky.sun_dir));
  TRY(sc_field_num(c, sun, &sq, "angular_radius_deg", R_SUN_RADIUS, &radius_def,
                   &s->sky.sun_radius_deg));
  s->sky.on = 1;
  return 0;
}

int sc_background(sc_ctx *c, const cJSON *root, wl_scene *s) {
  static const double zero3[3] = {0, 0, 0};
  sc_path r = sc_root(), q = sc_key(&r, "background");
  const cJSON *bgj = sc_get(root, "background");
  s->env_map = 0, s->env_tex = 0;
  memset(&s->sky, 0, sizeof s->sky);
  memset(&s->env, 0, sizeof s->env);
  if (bgj && cJSON_IsObject(bgj))
    return sc_get(bgj, "sky") ? sc_sky(c, bgj, &q, s) : sc_env_image(c, bgj, &q, s);
  double bg[3];
  TRY(sc_field_vec(c, root, &r, "background", 3, R_RADIANCE, 1, zero3, bg));
  for (int a = 0; a < 3; ++a) s->background[a] = (float)bg[a];
  return 0;
}

int sc_sky_lights(sc_ctx *c, wl_scene *s) {
  if (s->sky.on) {
    wl_sky_model m;
    double rgb[3], e[3];
    if (wl_sky_setup(s->sky.turbidity, s->sky.sun_dir, &m)) return sc_fail(c, NULL, NULL, "sky: bad model input");
    wl_sky_sun_rgb(&m, rgb);
    /* the real disk's irradiance, spread over the light's disk */
    double half = sin(0.5 * WL_SKY_SUN_RADIUS_DEG * WL_PI / 180);
    for (int a = 0; a < 3; ++a) e[a] = rgb[a] * 4 * WL_PI * half * half * s->sky.scale;
    s->sky.sun_light = (uint32_t)c->nl;
    sc_sun_light(c, s->sky.sun_dir, e, s->sky.sun_radius_deg, s);
  }
  if (s->env.sample && (s->sky.on || s->env_map) && s->integrator_type == WL_INTEGRATOR_PT) {
    wl_light *l = &c->lights[c->nl++];
    memset(l, 0, sizeof *l);
    double scale[3] = {1, 1, 1};
    if (!s->sky.on)
      for (int a = 0; a < 3; ++a) scale[a] = s->background[a];
    l->type = WL_LIGHT_ENV;
    l->radiance = sc_f4(scale, 0);
    l->prim = s->sky.on ? WL_NO_TEXTURE : s->env_tex;
    l->power = 0; /* the renderer's table gives it (host/env_light.h) */
    s->env.light = (uint32_t)(c->nl - 1);
  }
  return 0;
}
