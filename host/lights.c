/* lights.c: the scene's lights. One WL_LIGHT_AREA per emissive triangle (shapes whose
 * material is an emitter), then the "lights" array's suns and point lights, each with its
 * power (W) for the light-selection distribution.
 *
 * Rules: area lights come after sc_finish_geometry (the triangles are final); the array's
 * lights after the bounds, since a sun's power is its irradiance times pi R^2 with R half
 * the bounds' diagonal. That makes a sun's power depend on where the vertices are: each
 * sun's mean irradiance is kept (wl_scene.sun_irradiance) so that sc_sun_powers can
 * recompute it when they move (wl_scene_geometry_changed).
 */
#include "scene_internal.h"

#include <math.h>

#include "solar.h"
#include <stdlib.h>
#include <string.h>

/* A sun's power (W): its mean irradiance times pi R^2, R half the diagonal of the bounds
 * (the disc through the scene's bounding sphere that its photons are aimed at). */
static float sc_sun_power(double mean_irradiance, const float lo[3], const float hi[3]) {
  double diag[3];
  for (int a = 0; a < 3; ++a) diag[a] = (double)hi[a] - lo[a];
  double big_r = 0.5 * wl_v3_len(diag);
  return (float)(mean_irradiance * WL_PI * big_r * big_r);
}

void sc_sun_powers(wl_light *lights, const double *sun_irradiance, size_t n, const float lo[3],
                   const float hi[3]) {
  for (size_t i = 0; sun_irradiance && i < n; ++i)
    if (lights[i].type == WL_LIGHT_SUN) lights[i].power = sc_sun_power(sun_irradiance[i], lo, hi);
}

/* An emitter with some radiance: its triangles become area lights. */
static int sc_emissive(const wl_material *m) {
  return m->type == WL_MAT_EMITTER &&
         (m->emission.s[0] > 0 || m->emission.s[1] > 0 || m->emission.s[2] > 0);
}

int sc_area_lights(sc_ctx *c) {
  size_t n_area = 0;
  for (size_t t = 0; t < c->nt; ++t) {
    n_area += sc_emissive(&c->mats[c->tris[t].mat]);
  }
  if (n_area > WL_SCENE_MAX_TRIS) return sc_nomem(c); /* cannot happen: tris are capped */
  c->cap_l = n_area + WL_SCENE_MAX_LIGHTS + 2; /* + the sky's sun and the environment */
  c->lights = calloc(c->cap_l, sizeof *c->lights);
  c->sun_irr = calloc(c->cap_l, sizeof *c->sun_irr);
  if (!c->lights || !c->sun_irr) return sc_nomem(c);
  for (size_t t = 0; t < c->nt; ++t) {
    const wl_tri *tr = &c->tris[t];
    const wl_material *m = &c->mats[tr->mat];
    if (!sc_emissive(m)) continue;
    double p0[3], e1[3], e2[3], n[3];
    sc_tri_edges(c, tr, p0, e1, e2, n);
    double area = 0.5 * wl_v3_len(n);
    wl_v3_normalize(n);
    double rad[3] = {m->emission.s[0], m->emission.s[1], m->emission.s[2]};
    wl_light *l = &c->lights[c->nl++];
    l->p0 = sc_f4(p0, 0), l->e1 = sc_f4(e1, 0), l->e2 = sc_f4(e2, 0), l->n_area = sc_f4(n, area);
    l->radiance = sc_f4(rad, 0);
    l->type = WL_LIGHT_AREA, l->prim = (wl_u32)t;
    l->medium = m->medium_out == WL_MEDIUM_KEEP ? 0u : m->medium_out;
    l->power = (float)(wl_v3_mean(rad) * WL_PI * area);
  }
  return 0;
}

/* A sun's "solar_position" object: the direction towards the sun that NOAA's algorithm
 * (host/solar.c) gives for its date, UTC time and place, north along scene azimuth
 * north_deg (default -90: north -z, east +x). */
static int sc_sun_solar(sc_ctx *c, const cJSON *sp, const sc_path *p, double d[3]) {
  static const char *const keys[] = {"date",          "time_utc", "latitude_deg",
                                     "longitude_deg", "north_deg", NULL};
  static const sc_range R_LAT = {-90, 90, 0, 0}, R_LON = {-180, 180, 0, 0};
  static const double north_def = -90;
  const char *date, *time;
  wl_solar_time t;
  wl_solar_pos pos;
  double north;
  if (!cJSON_IsObject(sp)) return sc_fail(c, sp, p, "expected an object");
  TRY(sc_keys(c, sp, p, keys));
  TRY(sc_field_str(c, sp, p, "date", 1, 63, NULL, &date));
  if (wl_solar_parse_date(date, &t.year, &t.month, &t.day)) {
    sc_path q = sc_key(p, "date");
    return sc_fail(c, sc_get(sp, "date"), &q, "expected a date \"YYYY-MM-DD\" from %d to %d, got \"%s\"",
                   WL_SOLAR_YEAR_MIN, WL_SOLAR_YEAR_MAX, date);
  }
  TRY(sc_field_str(c, sp, p, "time_utc", 1, 63, NULL, &time));
  if (wl_solar_parse_time(time, &t.seconds_utc)) {
    sc_path q = sc_key(p, "time_utc");
    return sc_fail(c, sc_get(sp, "time_utc"), &q,
                   "expected a time \"HH:MM\" or \"HH:MM:SS[.s]\" from 00:00 to 24:00, got \"%s\"",
                   time);
  }
  TRY(sc_field_num(c, sp, p, "latitude_deg", R_LAT, NULL, &t.latitude_deg));
  TRY(sc_field_num(c, sp, p, "longitude_deg", R_LON, NULL, &t.longitude_deg));
  TRY(sc_field_num(c, sp, p, "north_deg", R_ANGLE, &north_def, &north));
  if (wl_solar_position(&t, &pos)) return sc_fail(c, sp, p, "no solar position for this input");
  wl_solar_direction(pos.elevation_deg, pos.azimuth_deg, north, d);
  return 0;
}

int sc_sun_direction(sc_ctx *c, const cJSON *it, const sc_path *q, double d[3]) {
  static const double zero = 0;
  double el, az;
  const cJSON *dir = sc_get(it, "direction"), *solar = sc_get(it, "solar_position");
  int has_angles = sc_get(it, "elevation_deg") || sc_get(it, "azimuth_deg");
  if (dir && has_angles)
    return sc_fail(c, it, q, "give either direction or elevation_deg/azimuth_deg, not both");
  if (solar && (dir || has_angles))
    return sc_fail(c, it, q, "give solar_position alone, without %s",
                   dir ? "direction" : "elevation_deg/azimuth_deg");
  if (solar) {
    sc_path sq = sc_key(q, "solar_position");
    return sc_sun_solar(c, solar, &sq, d);
  }
  if (dir) {
    sc_path dq = sc_key(q, "direction");
    TRY(sc_numbers(c, dir, &dq, 3, R_COORD, 0, d));
    if (!wl_v3_normalize(d)) return sc_fail(c, dir, &dq, "expected a nonzero vector");
    return 0;
  }
  if (!has_angles)
    return sc_missing(c, it, q, "direction",
                      "3 numbers towards the sun, elevation_deg/azimuth_deg or "
                      "solar_position");
  TRY(sc_field_num(c, it, q, "elevation_deg", R_ELEVATION, NULL, &el));
  TRY(sc_field_num(c, it, q, "azimuth_deg", R_ANGLE, &zero, &az));
  el *= WL_PI / 180, az *= WL_PI / 180;
  d[0] = cos(el) * cos(az), d[1] = sin(el), d[2] = cos(el) * sin(az);
  return 0;
}

void sc_sun_light(sc_ctx *c, const double d[3], const double e[3], double rdeg,
                  const wl_scene *s) {
  wl_light *l = &c->lights[c->nl++];
  memset(l, 0, sizeof *l);
  double rr = rdeg * WL_PI / 180, half = sin(0.5 * rr);
  double omega = 4 * WL_PI * half * half; /* = 2 pi (1 - cos r), without cancellation */
  double rad[3] = {e[0], e[1], e[2]};
  if (rr > 0)
    for (int a = 0; a < 3; ++a) rad[a] = e[a] / omega;
  l->type = WL_LIGHT_SUN;
  l->p0 = sc_f4(d, cos(rr));
  l->n_area.s[3] = (float)omega;
  l->radiance = sc_f4(rad, 0);
  c->sun_irr[c->nl - 1] = wl_v3_mean(e);
  l->power = sc_sun_power(c->sun_irr[c->nl - 1], s->bounds_min, s->bounds_max);
}

int sc_lights(sc_ctx *c, const cJSON *root, const wl_scene *s) {
  static const char *const types[] = {"sun", "point", NULL};
  static const char *const k_sun[] = {"type",         "name",        "direction",
                                      "elevation_deg", "azimuth_deg", "irradiance",
                                      "angular_radius_deg", "solar_position", NULL};
  static const char *const k_point[] = {"type", "name", "position", "intensity", "medium", NULL};
  static const double sun_radius_def = 0.27;
  sc_path r = sc_root(), p = sc_key(&r, "lights");
  const cJSON *arr = sc_get(root, "lights");
  if (!arr) return 0;
  if (!cJSON_IsArray(arr) || cJSON_GetArraySize(arr) > WL_SCENE_MAX_LIGHTS)
    return sc_fail(c, arr, &p, "expected an array of at most %d light objects",
                   WL_SCENE_MAX_LIGHTS);
  size_t i = 0;
  for (const cJSON *it = arr->child; it; it = it->next, ++i) {
    sc_path q = sc_idx(&p, i);
    const char *name;
    int type;
    if (!cJSON_IsObject(it)) return sc_fail(c, it, &q, "expected an object");
    TRY(sc_field_enum(c, it, &q, "type", types, -1, &type));
    TRY(sc_keys(c, it, &q, type ? k_point : k_sun));
    TRY(sc_field_str(c, it, &q, "name", 1, WL_SCENE_NAME_MAX - 1, "", &name));
    if (type == 0) {
      double d[3], e[3], rdeg;
      TRY(sc_sun_direction(c, it, &q, d));
      TRY(sc_field_vec(c, it, &q, "irradiance", 3, R_RADIANCE, 1, NULL, e));
      TRY(sc_field_num(c, it, &q, "angular_radius_deg", R_SUN_RADIUS, &sun_radius_def, &rdeg));
      sc_sun_light(c, d, e, rdeg, s);
    } else {
      double pos[3], in[3];
      wl_light *l = &c->lights[c->nl++];
      memset(l, 0, sizeof *l);
      TRY(sc_field_vec(c, it, &q, "position", 3, R_COORD, 0, NULL, pos));
      TRY(sc_field_vec(c, it, &q, "intensity", 3, R_RADIANCE, 1, NULL, in));
      TRY(sc_field_medium(c, it, &q, "medium", 0, &l->medium));
      l->type = WL_LIGHT_POINT;
      l->p0 = sc_f4(pos, 0);
      l->radiance = sc_f4(in, 0);
      l->power = (float)(4 * WL_PI * wl_v3_mean(in));
    }
  }
  return 0;
}

