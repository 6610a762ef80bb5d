/* scene.c: scene files (JSON, cJSON) -> a validated, flattened wl_scene (the contract is in
 * scene.h; scene_internal.h says which file does what and the rules they all keep).
 *
 * Pipeline: read the file (<= WL_SCENE_MAX_FILE_BYTES) -> nesting pre-scan
 * (<= WL_SCENE_MAX_DEPTH) -> cJSON parse -> apply the "--set path=value" overrides to the tree
 * -> validate and build in one walk: camera, film, integrator, background, media, materials,
 * shapes (each flattened into one indexed triangle list), then the geometry is finished
 * (degenerate triangles dropped, bounds), one area light per emissive triangle, and the
 * "lights" array (a sun's power needs the bounds). The format is documented in
 * docs/scenes.md.
 */
#define _POSIX_C_SOURCE 200809L
#include "scene_internal.h"
#include "wl_log.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#define SC_MAX_SETS 1024

/* The integrators the renderer knows (WL_INTEGRATOR_* order in scene.h). */
static const char *const sc_integrators[] = {"pt", "pm", "sppm", NULL};

/* ---------------------------------------------------------------- camera, film, integrator */

static int sc_camera(sc_ctx *c, const cJSON *root, wl_scene *s) {
  sc_path r = sc_root(), p = sc_key(&r, "camera");
  const cJSON *cam = sc_get(root, "camera");
  static const char *const keys[] = {"position", "look_at", "up", "fov_deg", "medium", NULL};
  static const double up_def[3] = {0, 1, 0};
  if (!cam) return sc_missing(c, root, &r, "camera", "an object");
  TRY(sc_keys(c, cam, &p, keys));
  wl_camera_desc *d = &s->camera;
  TRY(sc_field_vec(c, cam, &p, "position", 3, R_COORD, 0, NULL, d->position));
  TRY(sc_field_vec(c, cam, &p, "look_at", 3, R_COORD, 0, NULL, d->look_at));
  TRY(sc_field_vec(c, cam, &p, "up", 3, R_COORD, 0, up_def, d->up));
  TRY(sc_field_num(c, cam, &p, "fov_deg", R_FOV, NULL, &d->fov_deg));
  double dir[3], x[3], up[3] = {d->up[0], d->up[1], d->up[2]};
  wl_v3_sub(d->look_at, d->position, dir);
  sc_path q = sc_key(&p, "look_at");
  if (!wl_v3_normalize(dir)) return sc_fail(c, sc_get(cam, "look_at"), &q, "equals camera.position");
  q = sc_key(&p, "up");
  if (!wl_v3_normalize(up)) return sc_fail(c, sc_get(cam, "up"), &q, "expected a nonzero vector");
  wl_v3_cross(dir, up, x);
  if (wl_v3_len(x) < 1e-6) return sc_fail(c, sc_get(cam, "up"), &q, "parallel to the view direction");
  return 0;
}

static int sc_film(sc_ctx *c, const cJSON *root, wl_scene *s) {
  sc_path r = sc_root(), p = sc_key(&r, "film");
  const cJSON *film = sc_get(root, "film");
  static const char *const keys[] = {"width", "height", "spp", "output", NULL};
  static const int64_t spp_def = 16;
  if (!film) return sc_missing(c, root, &r, "film", "an object");
  TRY(sc_keys(c, film, &p, keys));
  int64_t w, h, spp;
  TRY(sc_field_int(c, film, &p, "width", 1, WL_SCENE_MAX_SIDE, NULL, &w));
  TRY(sc_field_int(c, film, &p, "height", 1, WL_SCENE_MAX_SIDE, NULL, &h));
  if (w * h > WL_SCENE_MAX_PIXELS)
    return sc_fail(c, film, &p, "width*height = %lld exceeds %lld pixels", (long long)(w * h),
                   (long long)WL_SCENE_MAX_PIXELS);
  TRY(sc_field_int(c, film, &p, "spp", 1, WL_SCENE_MAX_SPP, &spp_def, &spp));
  const char *output;
  TRY(sc_field_str(c, film, &p, "output", 0, WL_PATH_MAX - 1, "", &output));
  s->width = (int)w, s->height = (int)h, s->spp = (int)spp;
  memcpy(s->output, output, strlen(output) + 1);
  return 0;
}

/* The photon beams' knobs (sppm with a scattering medium; docs/scenes.md). */
static int sc_beam_knobs(sc_ctx *c, const cJSON *in, const sc_path *p, wl_pm_params *pm) {
  static const int64_t k_def = 16;
  static const double zero = 0, alpha_def = 0.8;
  static const sc_range R_RADIUS = {0, SC_COORD_MAX, 0, 0}; /* 0: from beam_k */
  static const sc_range R_ALPHA = {0, 1, 1, 0};
  int64_t k = k_def;
  double r = 0, alpha = alpha_def;
  int direct = 0;
  if (in) {
    TRY(sc_field_int(c, in, p, "beam_k", 1, WL_SCENE_MAX_K, &k_def, &k));
    TRY(sc_field_num(c, in, p, "beam_radius", R_RADIUS, &zero, &r));
    TRY(sc_field_num(c, in, p, "beam_alpha", R_ALPHA, &alpha_def, &alpha));
    TRY(sc_field_bool(c, in, p, "beam_direct", 0, &direct));
  }
  pm->beam_k = (int)k, pm->beam_radius = r, pm->beam_alpha = alpha, pm->beam_direct = direct;
  return 0;
}

static int sc_integrator(sc_ctx *c, const cJSON *root, wl_scene *s) {
  sc_path r = sc_root(), p = sc_key(&r, "integrator");
  const cJSON *in = sc_get(root, "integrator");
  static const char *const keys[] = {"type", "max_depth", "rr_depth", "seed", "global_photons",
                                     "caustic_photons", "k", "max_radius", "final_gather",
                                     "cone_filter", "ellipsoid", "alpha", "photons_per_pass",
                                     "initial_radius", "precompute", "volume_estimate",
                                     "volume_radius", "volume_steps", "thesis_shadows", "volume_kernel",
                                     "caustics", "light_mesh_resolution", "beam_k", "beam_radius",
                                     "beam_alpha", "beam_direct", NULL};
  static const char *const caustic_modes[] = {"photons", "light_mesh", NULL};
  static const int64_t lm_res_def = 512;
  static const char *const vol_kernels[] = {"biweight", "box", NULL};
  static const char *const vol_modes[] = {"beam", "march", NULL};
  static const int64_t steps_def = 16;
  static const int64_t depth_def = 8, rr_def = 3, seed_def = 0;
  static const int64_t global_def = 200000, caustic_def = 2000000, k_def = 50;
  static const int64_t ppp_def = 200000;
  static const double zero = 0, cone_def = 0, alpha_def = 2.0 / 3.0, ell_def = 0;
  static const sc_range R_RADIUS = {0, SC_COORD_MAX, 0, 0};  /* 0: automatic */
  static const sc_range R_CONE = {0, 1e3, 0, 0};             /* 0: off, else >= 1 */
  static const sc_range R_ALPHA = {0, 1, 1, 0};
  static const sc_range R_FLAT = {0, 1, 0, 1};
  int type = 0, gather = 1, precompute = 1, vol_mode = 0, thesis = 0, vol_kernel = 0;
  int caustics = 0;
  int64_t lm_res = lm_res_def;
  int64_t vol_steps = steps_def;
  double vol_r = 0;
  int64_t max_depth = depth_def, rr_depth = rr_def, seed = seed_def;
  int64_t nglobal = global_def, ncaustic = caustic_def, k = k_def, ppp = ppp_def;
  double max_radius = 0, cone = cone_def, alpha = alpha_def, ell = ell_def, r0 = 0;
  if (in) {
    TRY(sc_keys(c, in, &p, keys));
    TRY(sc_field_enum(c, in, &p, "type", sc_integrators, 0, &type));
    TRY(sc_field_int(c, in, &p, "max_depth", 1, 1024, &depth_def, &max_depth));
    TRY(sc_field_int(c, in, &p, "rr_depth", 0, 1024, &rr_def, &rr_depth));
    TRY(sc_field_int(c, in, &p, "seed", 0, 4294967295.0, &seed_def, &seed));
    TRY(sc_field_int(c, in, &p, "global_photons", 0, WL_SCENE_MAX_PHOTONS, &global_def,
                     &nglobal));
    TRY(sc_field_int(c, in, &p, "caustic_photons", 0, WL_SCENE_MAX_PHOTONS, &caustic_def,
                     &ncaustic));
    TRY(sc_field_int(c, in, &p, "k", 2, WL_SCENE_MAX_K, &k_def, &k)); /* k-1 photons count */
    TRY(sc_field_num(c, in, &p, "max_radius", R_RADIUS, &zero, &max_radius));
    TRY(sc_field_bool(c, in, &p, "final_gather", 1, &gather));
    TRY(sc_field_num(c, in, &p, "cone_filter", R_CONE, &cone_def, &cone));
    if (cone > 0 && cone < 1) {
      sc_path q = sc_key(&p, "cone_filter");
      return sc_fail(c, sc_get(in, "cone_filter"), &q,
                     "expected 0 (off) or a cone constant k >= 1, got %g", cone);
    }
    TRY(sc_field_num(c, in, &p, "ellipsoid", R_FLAT, &ell_def, &ell));
    TRY(sc_field_num(c, in, &p, "alpha", R_ALPHA, &alpha_def, &alpha));
    TRY(sc_field_int(c, in, &p, "photons_per_pass", 1, WL_SCENE_MAX_PHOTONS, &ppp_def, &ppp));
    TRY(sc_field_num(c, in, &p, "initial_radius", R_RADIUS, &zero, &r0));
    TRY(sc_field_bool(c, in, &p, "precompute", 1, &precompute));
    TRY(sc_field_enum(c, in, &p, "volume_estimate", vol_modes, 0, &vol_mode));
    TRY(sc_field_num(c, in, &p, "volume_radius", R_RADIUS, &zero, &vol_r));
    TRY(sc_field_int(c, in, &p, "volume_steps", 1, 4096, &steps_def, &vol_steps));
    TRY(sc_field_bool(c, in, &p, "thesis_shadows", 0, &thesis));
    TRY(sc_field_enum(c, in, &p, "volume_kernel", vol_kernels, 0, &vol_kernel));
    TRY(sc_field_enum(c, in, &p, "caustics", caustic_modes, 0, &caustics));
    TRY(sc_field_int(c, in, &p, "light_mesh_resolution", 16, 8192, &lm_res_def, &lm_res));
    if (caustics && type != WL_INTEGRATOR_PM) {
      sc_path q = sc_key(&p, "caustics");
      return sc_fail(c, sc_get(in, "caustics"), &q,
                     "\"light_mesh\" only with type \"pm\" (it stands in for pm's caustic map)");
    }
    if (thesis && type != WL_INTEGRATOR_PT) {
      sc_path q = sc_key(&p, "thesis_shadows");
      return sc_fail(c, sc_get(in, "thesis_shadows"), &q,
                     "only with type \"pt\" (photon maps already carry the light through the "
                     "water; straight shadow rays would count it twice)");
    }
  }
  s->thesis_shadows = thesis;
  snprintf(s->integrator, sizeof s->integrator, "%s", sc_integrators[type]);
  s->integrator_type = type;
  s->max_depth = (int)max_depth, s->rr_depth = (int)rr_depth, s->seed = (uint32_t)seed;
  wl_pm_params *pm = &s->pm;
  pm->global_photons = (uint32_t)nglobal;
  pm->caustic_photons = (uint32_t)ncaustic;
  pm->k = (int)k;
  pm->max_radius = max_radius;
  pm->final_gather = gather;
  pm->cone_k = cone;
  pm->ellipsoid = ell;
  pm->alpha = alpha;
  pm->photons_per_pass = (uint32_t)ppp;
  pm->initial_radius = r0;
  pm->precompute = precompute;
  pm->volume_beam = vol_mode == 0;
  pm->volume_biweight = vol_kernel == 0;
  pm->volume_radius = vol_r;
  pm->volume_steps = (int)vol_steps;
  pm->light_mesh = caustics == 1;
  pm->light_mesh_res = (int)lm_res;
  return sc_beam_knobs(c, in, &p, pm);
}

/* ---------------------------------------------------------------- loading */

static void sc_ctx_free(sc_ctx *c) {
  free(c->pos);
  free(c->nrm);
  free(c->uv);
  free(c->texs);
  free(c->images);
  c->uv = NULL, c->texs = NULL, c->images = NULL;
  free(c->tris);
  free(c->lights);
  free(c->sun_irr);
  free(c->mats);
  free(c->mat_names);
  free(c->set_node);
  free(c->oceans);
  free(c->media);
  free(c->med_names);
  free(c->warn);
  c->oceans = NULL, c->media = NULL, c->med_names = NULL, c->warn = NULL;
  c->pos = c->nrm = NULL, c->tris = NULL, c->lights = NULL, c->sun_irr = NULL, c->mats = NULL;
  c->mat_names = NULL, c->set_node = NULL;
}

/* The warnings of a scene that loaded (sc_warn; errors with --strict). */
static int sc_check(sc_ctx *c, const cJSON *root, const wl_scene *s) {
  sc_path r = sc_root(), sp = sc_key(&r, "shapes");
  const cJSON *shapes = sc_get(root, "shapes");
  if (s->num_degenerate)
    TRY(sc_warn(c, shapes, &sp, "%zu triangle%s dropped (zero area or not finite)%s%s%s",
                s->num_degenerate, s->num_degenerate == 1 ? "" : "s",
                c->deg_emissive ? ", " : "",
                c->deg_emissive ? (c->deg_emissive == s->num_degenerate ? "all" : "some") : "",
                c->deg_emissive ? " of them emitting" : ""));
  if (c->nrm_repaired)
    TRY(sc_warn(c, shapes, &sp, "%zu mesh vertex normal%s zero or not finite, replaced by the "
                "area-weighted normal of the vertex's faces", c->nrm_repaired,
                c->nrm_repaired == 1 ? " was" : "s were"));
  int lit = c->nl > 0 || s->env_map;
  for (int a = 0; a < 3; ++a) lit |= s->background[a] > 0;
  if (!lit) {
    if (c->deg_emissive)
      TRY(sc_warn(c, shapes, &sp, "no light left: every emitting triangle was degenerate and "
                  "dropped, so the image will be black"));
    else
      TRY(sc_warn(c, NULL, &r, "no light: no emitter with radiance > 0, no \"lights\" entry "
                  "and a black background, so the image will be black"));
  }
  return 0;
}

/* Line and column (1-based) of offset pos in text. */
static void sc_line_col(const char *text, const char *pos, int *line, int *col) {
  *line = 1, *col = 1;
  for (const char *s = text; s < pos && *s; ++s) {
    if (*s == '\n')
      ++*line, *col = 1;
    else
      ++*col;
  }
}

static int sc_parse_text(sc_ctx *c, const char *text, cJSON **out) {
  if (!strncmp(text, "\xEF\xBB\xBF", 3)) text += 3; /* UTF-8 byte order mark */
  if (text[strspn(text, " \t\r\n")] == '\0')
    return sc_fail(c, NULL, NULL, "empty file (expected a JSON object)");
  int open, in_str;
  if (sc_scan(text, &open, &in_str) > WL_SCENE_MAX_DEPTH)
    return sc_fail(c, NULL, NULL, "nesting deeper than %d levels", WL_SCENE_MAX_DEPTH);
  const char *end = NULL;
  cJSON *root = cJSON_ParseWithOpts(text, &end, 1);
  if (!root) {
    int line, col;
    if (!end) end = text;
    sc_line_col(text, end, &line, &col);
    if (in_str || open > 0 || !*end)
      return sc_fail(c, NULL, NULL,
                     "invalid JSON at line %d, column %d: unexpected end of input (%s)", line,
                     col, in_str ? "unterminated string" : open > 0 ? "unclosed [ or {" : "truncated");
    char near[24];
    size_t k = 0;
    for (; k < 20 && end[k] && end[k] != '\n' && end[k] != '\r'; ++k)
      near[k] = (end[k] >= 32 && end[k] < 127) ? end[k] : '?';
    near[k] = '\0';
    return sc_fail(c, NULL, NULL, "invalid JSON at line %d, column %d near '%s'", line, col, near);
  }
  if (!cJSON_IsObject(root)) {
    cJSON_Delete(root);
    return sc_fail(c, NULL, NULL, "expected a JSON object at the top level");
  }
  *out = root;
  return 0;
}

static int sc_build(sc_ctx *c, cJSON *root, wl_scene *s) {
  static const char *const keys[] = {"description", "camera", "film", "integrator", "background",
                                     "media", "materials", "shapes", "lights", NULL};
  sc_path r = sc_root();
  if (c->nsets > SC_MAX_SETS)
    return sc_fail(c, NULL, NULL, "more than %d --set overrides", SC_MAX_SETS);
  if (c->nsets > 0) {
    c->set_node = calloc((size_t)c->nsets, sizeof *c->set_node);
    if (!c->set_node) return sc_nomem(c);
  }
  TRY(sc_gltf_expand(c, root)); /* before the overrides, so that they apply to its parts */
  for (int i = 0; i < c->nsets; ++i) TRY(sc_apply_set(c, root, i));
  if (sc_tree_depth(root, WL_SCENE_MAX_DEPTH) > WL_SCENE_MAX_DEPTH)
    return sc_fail(c, NULL, NULL, "nesting deeper than %d levels", WL_SCENE_MAX_DEPTH);
  TRY(sc_keys(c, root, &r, keys));
  const cJSON *desc = sc_get(root, "description");
  if (desc && !cJSON_IsString(desc)) {
    sc_path q = sc_key(&r, "description");
    return sc_fail(c, desc, &q, "expected a string");
  }
  TRY(sc_camera(c, root, s));
  TRY(sc_film(c, root, s));
  TRY(sc_integrator(c, root, s));
  TRY(sc_background(c, root, s));
  TRY(sc_media(c, root));
  {
    sc_path cq = sc_key(&r, "camera");
    TRY(sc_field_medium(c, sc_get(root, "camera"), &cq, "medium", 0, &s->camera_medium));
  }
  TRY(sc_materials(c, root));
  TRY(sc_shapes(c, root));
  TRY(sc_finish_geometry(c, root, s));
  TRY(sc_area_lights(c));
  TRY(sc_lights(c, root, s));
  TRY(sc_sky_lights(c, s));
  for (size_t i = 0; s->pm.light_mesh && i < c->nl; ++i)
    if (c->lights[i].type != WL_LIGHT_SUN) {
      sc_path q = sc_key(&r, "integrator");
      q = sc_key(&q, "caustics");
      const cJSON *in = sc_get(root, "integrator");
      return sc_fail(c, in ? sc_get(in, "caustics") : NULL, &q,
                     "\"light_mesh\" covers suns only, and the scene has %s",
                     c->lights[i].type == WL_LIGHT_AREA ? "an emissive surface (area light)"
                                                        : "a point light");
    }
  return sc_check(c, root, s);
}

/* The common path of both loaders: text -> scene. */
static int sc_load(const char *text, const char *name, const char *base_dir, const char *path,
                   const wl_scene_load_opts *o, wl_scene *out, char *err, size_t errn) {
  sc_ctx c;
  memset(&c, 0, sizeof c);
  c.name = name, c.base_dir = base_dir, c.err = err, c.errn = errn;
  c.set_text = o->sets, c.nsets = o->sets ? (o->nsets > 0 ? o->nsets : 0) : 0;
  c.strict = o->strict;
  wl_scene s;
  memset(&s, 0, sizeof s);
  if (err && errn) err[0] = '\0';
  cJSON *root = NULL;
  int rc = sc_parse_text(&c, text, &root);
  if (!rc) rc = sc_build(&c, root, &s);
  cJSON_Delete(root);
  if (rc) {
    sc_ctx_free(&c);
    return rc;
  }
  snprintf(s.path, sizeof s.path, "%s", path);
  s.pos = c.pos, s.nrm = c.nrm, s.uv = c.uv, s.num_verts = c.nv;
  s.textures = c.texs, s.num_textures = c.ntex, s.images = c.images, s.num_images = c.nimg;
  s.tris = c.tris, s.num_tris = c.nt;
  s.materials = c.mats, s.material_names = c.mat_names, s.num_materials = c.nm;
  s.lights = c.lights, s.num_lights = c.nl, s.sun_irradiance = c.sun_irr;
  s.oceans = c.oceans, s.num_oceans = c.no;
  s.media = c.media, s.medium_names = c.med_names, s.num_media = c.nmed;
  s.num_normals_repaired = c.nrm_repaired;
  s.warnings = c.warn, s.num_warnings = c.nwarn;
  free(c.set_node);
  *out = s;
  return 0;
}

int wl_scene_load_string(const char *json, const char *name, const char *base_dir,
                         const char *const *sets, int nsets, wl_scene *out, char *err,
                         size_t errn) {
  wl_scene_load_opts o = {.sets = sets, .nsets = nsets};
  return wl_scene_load_string_ex(json, name, base_dir, &o, out, err, errn);
}

int wl_scene_load_string_ex(const char *json, const char *name, const char *base_dir,
                            const wl_scene_load_opts *opts, wl_scene *out, char *err,
                            size_t errn) {
  static const wl_scene_load_opts none;
  if (!opts) opts = &none;
  if (out) memset(out, 0, sizeof *out);
  if (!name) name = "<string>";
  if (!json || !out) {
    if (err && errn) snprintf(err, errn, "%s: no scene text", name);
    return WL_ERR_SCENE;
  }
  return sc_load(json, name, base_dir ? base_dir : ".", name, opts, out, err, errn);
}

/* Reads a whole file (<= WL_SCENE_MAX_FILE_BYTES) into a NUL-terminated buffer. */
static int sc_read_file(const char *path, const char *name, char **out, char *err, size_t errn) {
  *out = NULL;
  FILE *f = fopen(path, "rb");
  struct stat st;
  if (!f || fstat(fileno(f), &st) != 0 || S_ISDIR(st.st_mode)) {
    int e = !f ? errno : S_ISDIR(st.st_mode) ? EISDIR : errno;
    if (f) fclose(f);
    if (err && errn) snprintf(err, errn, "%s: cannot read: %s", name, strerror(e));
    return WL_ERR_SCENE;
  }
  if (S_ISREG(st.st_mode) && st.st_size > WL_SCENE_MAX_FILE_BYTES) {
    fclose(f);
    if (err && errn)
      snprintf(err, errn, "%s: file is larger than %d MiB (%lld bytes)", name,
               WL_SCENE_MAX_FILE_BYTES >> 20, (long long)st.st_size);
    return WL_ERR_SCENE;
  }
  size_t cap = S_ISREG(st.st_mode) ? (size_t)st.st_size + 1 : 65536, len = 0;
  char *buf = malloc(cap);
  int rc = 0;
  while (buf) {
    if (len + 1 >= cap) { /* the file grew, or is not a regular file */
      if (cap > WL_SCENE_MAX_FILE_BYTES) break;
      char *nb = realloc(buf, cap * 2);
      if (!nb) {
        free(buf);
        buf = NULL;
        break;
      }
      buf = nb, cap *= 2;
    }
    size_t k = fread(buf + len, 1, cap - 1 - len, f);
    len += k;
    if (k == 0) break;
  }
  if (!buf) {
    if (err && errn) snprintf(err, errn, "%s: out of memory", name);
    rc = WL_ERR_NOMEM;
  } else if (ferror(f)) {
    if (err && errn) snprintf(err, errn, "%s: cannot read: %s", name, strerror(errno));
    rc = WL_ERR_SCENE;
  } else if (len > WL_SCENE_MAX_FILE_BYTES) {
    if (err && errn)
      snprintf(err, errn, "%s: file is larger than %d MiB", name, WL_SCENE_MAX_FILE_BYTES >> 20);
    rc = WL_ERR_SCENE;
  } else {
    buf[len] = '\0';
    if (strlen(buf) != len) {
      if (err && errn)
        snprintf(err, errn, "%s: contains a NUL byte at offset %zu (not a JSON text file)", name,
                 strlen(buf));
      rc = WL_ERR_SCENE;
    }
  }
  fclose(f);
  if (rc) {
    free(buf);
    return rc;
  }
  *out = buf;
  return 0;
}

int wl_scene_load(const char *path, const char *const *sets, int nsets, wl_scene *out,
                  char *err, size_t errn) {
  wl_scene_load_opts o = {.sets = sets, .nsets = nsets};
  return wl_scene_load_ex(path, &o, out, err, errn);
}

int wl_scene_load_ex(const char *path, const wl_scene_load_opts *opts, wl_scene *out,
                     char *err, size_t errn) {
  static const wl_scene_load_opts none;
  if (!opts) opts = &none;
  if (out) memset(out, 0, sizeof *out);
  if (!path || !out) {
    if (err && errn) snprintf(err, errn, "scene: no file given");
    return WL_ERR_SCENE;
  }
  const char *slash = strrchr(path, '/');
  const char *name = slash && slash[1] ? slash + 1 : path;
  if (strlen(path) >= WL_PATH_MAX) {
    if (err && errn) snprintf(err, errn, "%s: path longer than %d characters", name, WL_PATH_MAX - 1);
    return WL_ERR_SCENE;
  }
  char dir[WL_PATH_MAX];
  if (!slash)
    snprintf(dir, sizeof dir, ".");
  else if (slash == path)
    snprintf(dir, sizeof dir, "/");
  else
    snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
  char *text;
  size_t pl = strlen(path);
  if ((pl > 5 && !strcasecmp(path + pl - 5, ".gltf")) || (pl > 4 && !strcasecmp(path + pl - 4, ".glb"))) {
    /* a glTF file is the scene {"shapes": [{"type": "gltf", "file": name}]} (scene_gltf.c) */
    cJSON *j = cJSON_CreateObject(), *arr = j ? cJSON_AddArrayToObject(j, "shapes") : NULL;
    cJSON *sh = cJSON_CreateObject();
    if (sh && arr) cJSON_AddItemToArray(arr, sh);
    else cJSON_Delete(sh);
    if (!sh || !arr || !cJSON_AddStringToObject(sh, "type", "gltf") ||
        !cJSON_AddStringToObject(sh, "file", name) || !(text = cJSON_PrintUnformatted(j))) {
      cJSON_Delete(j);
      if (err && errn) snprintf(err, errn, "%s: out of memory", name);
      return WL_ERR_NOMEM;
    }
    cJSON_Delete(j);
  } else {
    int rc = sc_read_file(path, name, &text, err, errn);
    if (rc) return rc;
  }
  int rc = sc_load(text, name, dir, path, opts, out, err, errn);
  free(text);
  return rc;
}

void wl_scene_free(wl_scene *s) {
  if (!s) return;
  free(s->pos);
  free(s->nrm);
  free(s->uv);
  free(s->textures);
  free(s->images);
  free(s->tris);
  free(s->materials);
  free(s->material_names);
  free(s->lights);
  free(s->sun_irradiance);
  free(s->oceans);
  free(s->media);
  free(s->medium_names);
  free(s->warnings);
  memset(s, 0, sizeof *s);
}

void wl_scene_log_warnings(const wl_scene *s) {
  for (const char *w = s ? s->warnings : NULL; w && *w;) {
    const char *e = strchr(w, '\n');
    int n = e ? (int)(e - w) : (int)strlen(w);
    wl_logf("warning: %.*s", n, w);
    w += n + (e ? 1 : 0);
  }
}
