/* scene_materials.c: the "materials" array, the textures a colour may be given as, and the
 * "media" object (participating media, named; materials and lights refer to them by name).
 *
 * Rules: media are read before materials and shapes (they name media); media[0] is always
 * the built-in vacuum. A shape with a medium interface gets its own copy of the material,
 * made once per distinct (material, inside, outside) triple.
 */
#include "scene_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "media.h"

/* ---------------------------------------------------------------- materials */

static const char *const sc_mat_types[] = {"lambert", "dielectric", "cook_torrance", "seed",
                                           "emitter", NULL};

/* An "albedo" given as an object: a texture. Appends it to c->texs (and its image to
 * c->images), writes its index and a representative mean colour. */
int sc_texture(sc_ctx *c, const cJSON *t, const sc_path *p, wl_u32 *index,
               double mean[3]) {
  static const char *const kinds[] = {"tiles", "image", NULL};
  static const char *const k_tiles[] = {"texture", "tile", "grout", "color", "color_b",
                                        "grout_color", "pattern", "mix", "seed", "scale",
                                        "offset", NULL};
  static const char *const k_image[] = {"texture", "file", "wrap", "filter", "colorspace",
                                        "scale", "offset", NULL};
  static const char *const patterns[] = {"solid", "checker", "random", NULL};
  static const char *const wraps[] = {"repeat", "clamp", "mirror", NULL};
  static const char *const filters[] = {"nearest", "bilinear", "trilinear", NULL};
  static const char *const spaces[] = {"auto", "srgb", "linear", NULL};
  static const sc_range R_TILE = {0, 1e6, 1, 0}, R_MIX = {0, 1, 0, 0}, R_GROUT = {0, 1e6, 0, 0};
  static const double one2[2] = {1, 1}, zero2[2] = {0, 0}, half = 0.5, zero = 0;
  static const double white[3] = {0.9, 0.9, 0.9}, grey[3] = {0.5, 0.5, 0.5};
  static const int64_t seed_def = 1;
  int kind;
  TRY(sc_field_enum(c, t, p, "texture", kinds, -1, &kind));
  TRY(sc_keys(c, t, p, kind == 0 ? k_tiles : k_image));
  if (c->ntex >= WL_SCENE_MAX_TEXTURES)
    return sc_fail(c, t, p, "more than %d textures", WL_SCENE_MAX_TEXTURES);
  wl_texture *nt = realloc(c->texs, (c->ntex + 1) * sizeof *nt);
  if (!nt) return sc_nomem(c);
  c->texs = nt;
  wl_texture *x = &c->texs[c->ntex];
  memset(x, 0, sizeof *x);
  double scale[2], offset[2];
  TRY(sc_field_vec(c, t, p, "scale", 2, R_SCALE, 0, one2, scale));
  TRY(sc_field_vec(c, t, p, "offset", 2, R_COORD, 0, zero2, offset));
  x->uv_xform.s[0] = (float)scale[0], x->uv_xform.s[1] = (float)scale[1];
  x->uv_xform.s[2] = (float)offset[0], x->uv_xform.s[3] = (float)offset[1];
  if (kind == 0) {
    double tile, grout, a[3], b[3], g[3], mix;
    int pattern;
    int64_t seed;
    TRY(sc_field_num(c, t, p, "tile", R_TILE, NULL, &tile));
    TRY(sc_field_num(c, t, p, "grout", R_GROUT, &zero, &grout));
    if (!(grout < tile)) {
      sc_path q = sc_key(p, "grout");
      return sc_fail(c, sc_get(t, "grout"), &q, "expected a width below tile (%g)", tile);
    }
    TRY(sc_field_vec(c, t, p, "color", 3, R_UNIT, 1, white, a));
    TRY(sc_field_vec(c, t, p, "color_b", 3, R_UNIT, 1, a, b));
    TRY(sc_field_vec(c, t, p, "grout_color", 3, R_UNIT, 1, grey, g));
    TRY(sc_field_enum(c, t, p, "pattern", patterns, 0, &pattern));
    TRY(sc_field_num(c, t, p, "mix", R_MIX, &half, &mix));
    TRY(sc_field_int(c, t, p, "seed", 0, 4294967295.0, &seed_def, &seed));
    x->type = WL_TEX_TILES;
    x->tile = (float)tile, x->grout = (float)grout, x->mix = (float)mix;
    x->pattern = (wl_u32)pattern, x->seed = (wl_u32)seed;
    x->color_a = sc_f4(a, 1), x->color_b = sc_f4(b, 1), x->color_grout = sc_f4(g, 1);
    /* area fractions: grout covers 1 - (1 - g/t)^2 of the plane */
    double fg = 1 - (1 - grout / tile) * (1 - grout / tile);
    double fb = pattern == 0 ? 0 : pattern == 1 ? 0.5 : mix;
    for (int k = 0; k < 3; ++k) mean[k] = fg * g[k] + (1 - fg) * ((1 - fb) * a[k] + fb * b[k]);
  } else {
    const char *file;
    int wrap, filter, cs;
    TRY(sc_field_str(c, t, p, "file", 1, WL_PATH_MAX - 1, NULL, &file));
    TRY(sc_field_enum(c, t, p, "wrap", wraps, 0, &wrap));
    TRY(sc_field_enum(c, t, p, "filter", filters, 1, &filter));
    TRY(sc_field_enum(c, t, p, "colorspace", spaces, 0, &cs));
    wl_scene_image *ni = realloc(c->images, (c->nimg + 1) * sizeof *ni);
    if (!ni) return sc_nomem(c);
    c->images = ni;
    wl_scene_image *im = &c->images[c->nimg];
    memset(im, 0, sizeof *im);
    int k = file[0] == '/' || !c->base_dir || !c->base_dir[0]
                ? snprintf(im->path, sizeof im->path, "%s", file)
                : snprintf(im->path, sizeof im->path, "%s/%s", c->base_dir, file);
    if (k < 0 || (size_t)k >= sizeof im->path) {
      sc_path q = sc_key(p, "file");
      return sc_fail(c, sc_get(t, "file"), &q, "path too long");
    }
    im->wrap = (uint32_t)wrap, im->filter = (uint32_t)filter, im->colorspace = cs;
    x->type = WL_TEX_IMAGE;
    x->image = (wl_u32)c->nimg++;
    x->color_a.s[0] = x->color_a.s[1] = x->color_a.s[2] = x->color_a.s[3] = 1.0f;
    for (int j = 0; j < 3; ++j) mean[j] = 0.5; /* unknown until loaded */
  }
  *index = (wl_u32)c->ntex++;
  return 0;
}

/* A colour field that may also be a texture object ("albedo"). */
static int sc_field_color_tex(sc_ctx *c, const cJSON *m, const sc_path *p, const char *key,
                              const double *def, double out[3], wl_u32 *tex) {
  const cJSON *it = sc_get(m, key);
  *tex = WL_NO_TEXTURE;
  if (it && cJSON_IsObject(it)) {
    sc_path q = sc_key(p, key);
    return sc_texture(c, it, &q, tex, out);
  }
  return sc_field_vec(c, m, p, key, 3, R_UNIT, 1, def, out);
}

/* ---------------------------------------------------------------- media */

static const sc_range R_SIGMA = {0, WL_MEDIUM_SIGMA_MAX, 0, 0};
static const sc_range R_G = {-1, 1, 0, 0};
static const sc_range R_DENSITY = {0, 1e6, 0, 0};

/* One entry of "media": {"preset": name} or {"sigma_a": rgb, "sigma_s": rgb}, optionally
 * "g" (overrides a preset's) and "scale" (multiplies sigma_a and sigma_s). */
static int sc_medium(sc_ctx *c, const cJSON *it, const sc_path *p, wl_medium *out) {
  static const char *const keys[] = {"preset", "sigma_a", "sigma_s", "g", "scale", NULL};
  static const double zero3[3] = {0, 0, 0}, zero = 0, one = 1;
  char msg[256];
  TRY(sc_keys(c, it, p, keys));
  const cJSON *pre = sc_get(it, "preset");
  double g, scale;
  if (pre) {
    sc_path q = sc_key(p, "preset");
    if (!cJSON_IsString(pre)) return sc_fail(c, pre, &q, "expected a string");
    if (sc_get(it, "sigma_a") || sc_get(it, "sigma_s"))
      return sc_fail(c, it, p, "give either preset or sigma_a/sigma_s, not both");
    if (wl_medium_preset(pre->valuestring, out, msg, sizeof msg))
      return sc_fail(c, pre, &q, "%s", msg);
    double gd = out->g;
    TRY(sc_field_num(c, it, p, "g", R_G, &gd, &g));
    out->g = (float)g;
    wl_medium_update_flags(out);
  } else {
    double sa[3], ss[3];
    TRY(sc_field_vec(c, it, p, "sigma_a", 3, R_SIGMA, 1, zero3, sa));
    TRY(sc_field_vec(c, it, p, "sigma_s", 3, R_SIGMA, 1, zero3, ss));
    TRY(sc_field_num(c, it, p, "g", R_G, &zero, &g));
    float fa[3], fs[3];
    for (int a = 0; a < 3; ++a) fa[a] = (float)sa[a], fs[a] = (float)ss[a];
    if (wl_medium_set(out, fa, fs, (float)g, msg, sizeof msg)) return sc_fail(c, it, p, "%s", msg);
  }
  TRY(sc_field_num(c, it, p, "scale", R_DENSITY, &one, &scale));
  if (scale != 1 && wl_medium_scale(out, (float)scale, msg, sizeof msg)) {
    sc_path q = sc_key(p, "scale");
    return sc_fail(c, sc_get(it, "scale"), &q, "%s", msg);
  }
  return 0;
}

int sc_media(sc_ctx *c, const cJSON *root) {
  sc_path r = sc_root(), p = sc_key(&r, "media");
  const cJSON *obj = sc_get(root, "media");
  int n = obj && cJSON_IsObject(obj) ? cJSON_GetArraySize(obj) : 0;
  if (obj && (!cJSON_IsObject(obj) || n > WL_SCENE_MAX_MEDIA))
    return sc_fail(c, obj, &p, "expected an object of at most %d named media", WL_SCENE_MAX_MEDIA);
  c->media = calloc((size_t)n + 1, sizeof *c->media);
  c->med_names = calloc((size_t)n + 1, sizeof *c->med_names);
  if (!c->media || !c->med_names) return sc_nomem(c);
  char msg[256];
  if (wl_medium_preset("vacuum", &c->media[0], msg, sizeof msg)) return sc_nomem(c);
  memcpy(c->med_names[0], "vacuum", 7);
  c->nmed = 1;
  for (const cJSON *it = obj ? obj->child : NULL; it; it = it->next) {
    sc_path q = sc_key(&p, it->string ? it->string : "");
    size_t len = it->string ? strlen(it->string) : 0;
    if (len < 1 || len >= WL_SCENE_NAME_MAX)
      return sc_fail(c, it, &q, "a medium name must have 1 to %d characters", WL_SCENE_NAME_MAX - 1);
    if (!strcmp(it->string, "vacuum"))
      return sc_fail(c, it, &q, "'vacuum' is built in (no absorption, no scattering)");
    for (size_t j = 1; j < c->nmed; ++j)
      if (!strcmp(c->med_names[j], it->string)) return sc_fail(c, it, &q, "duplicate medium name");
    TRY(sc_medium(c, it, &q, &c->media[c->nmed]));
    memcpy(c->med_names[c->nmed], it->string, len + 1);
    ++c->nmed;
  }
  return 0;
}

/* The medium named by obj[key] (a string; "vacuum" = 0); *out = def when absent. */
int sc_field_medium(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                    wl_u32 def, wl_u32 *out) {
  const cJSON *it = sc_get(obj, key);
  *out = def;
  if (!it) return 0;
  sc_path q = sc_key(p, key);
  if (!cJSON_IsString(it)) return sc_fail(c, it, &q, "expected the name of a medium");
  for (size_t j = 0; j < c->nmed; ++j)
    if (!strcmp(c->med_names[j], it->valuestring)) {
      *out = (wl_u32)j;
      return 0;
    }
  char list[256] = "vacuum";
  for (size_t j = 1; j < c->nmed && strlen(list) + WL_SCENE_NAME_MAX + 3 < sizeof list; ++j) {
    strcat(list, ", ");
    strcat(list, c->med_names[j]);
  }
  return sc_fail(c, it, &q, "unknown medium '%s' (media: %s)", it->valuestring, list);
}

/* The material index for base material mat with the medium interface (in, out): mat itself
 * when the shape gives none, else a copy made once per distinct interface. */
int sc_material_interface(sc_ctx *c, size_t mat, wl_u32 in, wl_u32 out, size_t *res) {
  wl_material m = c->mats[mat];
  m.medium_in = in, m.medium_out = out;
  return sc_material_variant(c, mat, &m, res);
}

int sc_material_variant(sc_ctx *c, size_t mat, const wl_material *mv, size_t *res) {
  wl_material m = *mv;
  for (size_t j = 0; j < c->nm; ++j)
    if (!memcmp(&c->mats[j], &m, sizeof m) && !strcmp(c->mat_names[j], c->mat_names[mat])) {
      *res = j;
      return 0;
    }
  if (c->nm >= WL_SCENE_MAX_MATERIALS * 2) return sc_fail(c, NULL, NULL, "too many material/medium pairs");
  wl_material *nm = realloc(c->mats, (c->nm + 1) * sizeof *nm);
  if (!nm) return sc_nomem(c);
  c->mats = nm;
  char (*nn)[WL_SCENE_NAME_MAX] = realloc(c->mat_names, (c->nm + 1) * sizeof *nn);
  if (!nn) return sc_nomem(c);
  c->mat_names = nn;
  c->mats[c->nm] = m;
  memcpy(c->mat_names[c->nm], c->mat_names[mat], WL_SCENE_NAME_MAX);
  *res = c->nm++;
  return 0;
}

static int sc_material(sc_ctx *c, const cJSON *m, const sc_path *p, wl_material *out,
                       const char **name) {
  static const char *const k_lambert[] = {"name", "type", "albedo", NULL};
  static const char *const k_dielectric[] = {"name", "type", "ior_inside", "ior_outside",
                                             "tint", NULL};
  static const char *const k_ct[] = {"name",         "type",       "roughness",
                                     "ior_inside",   "ior_outside", "distribution",
                                     "reflection",   "transmission", "tint",
                                     NULL};
  static const char *const k_seed[] = {"name", "type", "ks", "kd", "kts", "ktd",
                                       "phong_exponent", "albedo", "tint", "ior_inside",
                                       "ior_outside", NULL};
  static const char *const k_emitter[] = {"name", "type", "radiance", "radiance_scale", NULL};
  static const char *const *const keys[] = {k_lambert, k_dielectric, k_ct, k_seed, k_emitter};
  static const char *const dists[] = {"ggx", "beckmann", NULL};
  static const double one3[3] = {1, 1, 1}, zero = 0, ior_in_def = 1.33, ior_out_def = 1.0;
  if (!cJSON_IsObject(m)) return sc_fail(c, m, p, "expected an object");
  int type;
  TRY(sc_field_enum(c, m, p, "type", sc_mat_types, -1, &type));
  TRY(sc_keys(c, m, p, keys[type]));
  TRY(sc_field_str(c, m, p, "name", 1, WL_SCENE_NAME_MAX - 1, NULL, name));
  memset(out, 0, sizeof *out);
  out->type = (wl_u32)type;
  out->albedo_tex = out->emission_tex = WL_NO_TEXTURE;
  out->medium_in = out->medium_out = WL_MEDIUM_KEEP;
  double albedo[3] = {0, 0, 0}, tint[3] = {1, 1, 1}, em[3] = {0, 0, 0};
  double ior_in = 0, ior_out = 0, rough = 0, phong = 0, k[4] = {0, 0, 0, 0};
  int has_tint = 1;
  switch (type) {
  case WL_MAT_LAMBERT:
    TRY(sc_field_color_tex(c, m, p, "albedo", NULL, albedo, &out->albedo_tex));
    has_tint = 0;
    break;
  case WL_MAT_DIELECTRIC:
  case WL_MAT_COOK_TORRANCE:
    TRY(sc_field_num(c, m, p, "ior_inside", R_IOR, &ior_in_def, &ior_in));
    TRY(sc_field_num(c, m, p, "ior_outside", R_IOR, &ior_out_def, &ior_out));
    TRY(sc_field_vec(c, m, p, "tint", 3, R_UNIT, 1, one3, tint));
    if (type == WL_MAT_COOK_TORRANCE) {
      int dist, refl, trans;
      TRY(sc_field_num(c, m, p, "roughness", R_ROUGH, NULL, &rough));
      TRY(sc_field_enum(c, m, p, "distribution", dists, 0, &dist));
      TRY(sc_field_bool(c, m, p, "reflection", 1, &refl));
      TRY(sc_field_bool(c, m, p, "transmission", 1, &trans));
      if (!refl && !trans)
        return sc_fail(c, m, p, "reflection and transmission are both false (black material)");
      out->distribution = dist ? WL_MF_BECKMANN : WL_MF_GGX;
      out->flags = (refl ? WL_MATF_REFLECT : 0u) | (trans ? WL_MATF_TRANSMIT : 0u);
    }
    break;
  case WL_MAT_SEED: {
    static const char *const names[4] = {"ks", "kd", "kts", "ktd"};
    for (int i = 0; i < 4; ++i) TRY(sc_field_num(c, m, p, names[i], R_UNIT, &zero, &k[i]));
    double sum = k[0] + k[1] + k[2] + k[3];
    if (sum > 1 + 1e-9) {
      char v[32];
      snprintf(v, sizeof v, "%g", sum);
      return sc_fail(c, m, p, "ks + kd + kts + ktd = %s exceeds 1", v);
    }
    TRY(sc_field_num(c, m, p, "phong_exponent", R_PHONG, &zero, &phong));
    TRY(sc_field_color_tex(c, m, p, "albedo", one3, albedo, &out->albedo_tex));
    TRY(sc_field_vec(c, m, p, "tint", 3, R_UNIT, 1, one3, tint));
    TRY(sc_field_num(c, m, p, "ior_inside", R_IOR, &ior_in_def, &ior_in));
    TRY(sc_field_num(c, m, p, "ior_outside", R_IOR, &ior_out_def, &ior_out));
    break;
  }
  default: { /* WL_MAT_EMITTER */
    const cJSON *rad = sc_get(m, "radiance");
    double scale[3];
    if (rad && cJSON_IsObject(rad)) { /* a texture times radiance_scale */
      sc_path q = sc_key(p, "radiance");
      static const double one[3] = {1, 1, 1};
      TRY(sc_texture(c, rad, &q, &out->emission_tex, em));
      TRY(sc_field_vec(c, m, p, "radiance_scale", 3, R_RADIANCE, 1, one, scale));
      for (int a = 0; a < 3; ++a) em[a] *= scale[a];
      out->spec = sc_f4(scale, 1);
    } else {
      if (sc_get(m, "radiance_scale")) {
        sc_path q = sc_key(p, "radiance_scale");
        return sc_fail(c, sc_get(m, "radiance_scale"), &q,
                       "only with a texture as radiance ({\"texture\": ...})");
      }
      TRY(sc_field_vec(c, m, p, "radiance", 3, R_RADIANCE, 1, NULL, em));
    }
    has_tint = 0;
    break;
  }
  }
  out->albedo = sc_f4(albedo, 0);
  if (has_tint) out->spec = sc_f4(tint, 1);
  out->emission = sc_f4(em, 0);
  out->ior_in = (float)ior_in, out->ior_out = (float)ior_out;
  out->roughness = (float)rough, out->phong_n = (float)phong;
  out->ks = (float)k[0], out->kd = (float)k[1], out->kts = (float)k[2], out->ktd = (float)k[3];
  return 0;
}

int sc_materials(sc_ctx *c, const cJSON *root) {
  sc_path r = sc_root(), p = sc_key(&r, "materials");
  const cJSON *arr = sc_get(root, "materials");
  if (!arr) return sc_missing(c, root, &r, "materials", "an array of material objects");
  int n = cJSON_IsArray(arr) ? cJSON_GetArraySize(arr) : 0;
  if (n < 1 || n > WL_SCENE_MAX_MATERIALS)
    return sc_fail(c, arr, &p, "expected an array of 1 to %d material objects",
                   WL_SCENE_MAX_MATERIALS);
  c->mats = calloc((size_t)n, sizeof *c->mats);
  c->mat_names = calloc((size_t)n, sizeof *c->mat_names);
  if (!c->mats || !c->mat_names) return sc_nomem(c);
  size_t i = 0;
  for (const cJSON *m = arr->child; m; m = m->next, ++i) {
    sc_path q = sc_idx(&p, i);
    const char *name;
    TRY(sc_material(c, m, &q, &c->mats[i], &name));
    for (size_t j = 0; j < i; ++j)
      if (!strcmp(c->mat_names[j], name)) {
        sc_path nq = sc_key(&q, "name");
        return sc_fail(c, sc_get(m, "name"), &nq, "duplicate material name '%s' (also materials[%zu])",
                       name, j);
      }
    memcpy(c->mat_names[i], name, strlen(name) + 1);
    c->nm = i + 1;
  }
  return 0;
}

