/* scene.c: scene files (JSON, cJSON) -> a validated, flattened wl_scene.
 *
 * Pipeline: read the file (<= WL_SCENE_MAX_FILE_BYTES) -> nesting pre-scan (<= WL_SCENE_MAX_DEPTH)
 * -> cJSON parse -> apply "--set path=value" overrides to the tree -> validate and build in one
 * walk: camera, film, integrator, background, materials, shapes (each flattened into one indexed
 * triangle list), then the geometry is finished (degenerate triangles dropped, bounds, one area
 * light per emissive triangle) and the "lights" array is read (a sun's power needs the bounds).
 *
 * Rules inside this file:
 * - Every problem with the scene goes through sc_fail(), which writes one line
 *   "<name>: <json path>: <reason>" into the caller's buffer and returns WL_ERR_SCENE. When the
 *   offending JSON node came from an override the prefix is "--set <text>" instead of the name.
 *   Every reader returns 0 or an error code, and the caller propagates it with TRY(); the single
 *   exit of sc_load frees whatever was built.
 * - Keys are case-sensitive; an unknown or repeated key is an error at every level.
 * - Every number must be finite and inside a stated range (sc_range). The ranges are listed in
 *   docs/scenes.md; keep the two in step.
 * - Geometry is computed in double and stored as float; vertices are appended in shape order
 *   (tests rely on that), normals are unit length, .w is 0.
 * The format is documented in docs/scenes.md.
 */
#define _POSIX_C_SOURCE 200809L
#include "scene.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <cjson/cJSON.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "media.h"
#include "wl_error.h"

#define SC_PI 3.14159265358979323846
#define SC_COORD_MAX 1e6     /* |coordinate| limit in metres */
#define SC_RADIANCE_MAX 1e9  /* radiance, irradiance, intensity limit */
#define SC_MAX_WAVES 64
#define SC_MAX_SETS 1024
#define SC_MAX_NODE_DEPTH 64 /* mesh files: node hierarchy */
#define SC_PATH_LEN 256

#define TRY(expr)                                                                            \
  do {                                                                                      \
    int rc_ = (expr);                                                                       \
    if (rc_) return rc_;                                                                    \
  } while (0)

/* The integrators the renderer knows (WL_INTEGRATOR_* order in scene.h). */
static const char *const sc_integrators[] = {"pt", "pm", "sppm", NULL};

/* ---------------------------------------------------------------- context and messages */

typedef struct {
  char s[SC_PATH_LEN];
} sc_path; /* JSON path for messages: "materials[2].albedo" */

typedef struct {
  const char *name;     /* file basename or the name given: first part of every message */
  const char *base_dir; /* mesh files are relative to this */
  char *err;
  size_t errn;
  /* overrides: the node each one inserted (NULL once a later override replaced it) */
  const cJSON **set_node;
  const char *const *set_text;
  int nsets;
  /* geometry under construction */
  wl_f4 *pos, *nrm;
  cl_float2 *uv;
  size_t nv, cap_v;
  wl_tri *tris;
  size_t nt, cap_t;
  wl_light *lights;
  size_t nl, cap_l;
  wl_material *mats;
  char (*mat_names)[WL_SCENE_NAME_MAX];
  size_t nm;
  wl_scene_ocean *oceans;
  size_t no, cap_o;
  size_t nrm_repaired; /* mesh vertex normals that were zero or not finite */
  wl_texture *texs;    /* textures the materials reference (wl_material.albedo_tex) */
  size_t ntex;
  wl_scene_image *images;
  size_t nimg;
  wl_medium *media; /* media[0] is the vacuum */
  char (*med_names)[WL_SCENE_NAME_MAX];
  size_t nmed;
} sc_ctx;

static sc_path sc_root(void) {
  sc_path p;
  p.s[0] = '\0';
  return p;
}

static sc_path sc_key(const sc_path *p, const char *key) {
  sc_path q;
  int k = snprintf(q.s, sizeof q.s, "%s%s%s", p->s, p->s[0] ? "." : "", key);
  if (k < 0 || (size_t)k >= sizeof q.s) memcpy(q.s + sizeof q.s - 4, "...", 4);
  return q;
}

static sc_path sc_idx(const sc_path *p, size_t i) {
  sc_path q;
  int k = snprintf(q.s, sizeof q.s, "%s[%zu]", p->s, i);
  if (k < 0 || (size_t)k >= sizeof q.s) memcpy(q.s + sizeof q.s - 4, "...", 4);
  return q;
}

/* True when node is root or inside root's subtree. */
static int sc_contains(const cJSON *root, const cJSON *node) {
  if (!root || !node) return 0;
  if (root == node) return 1;
  for (const cJSON *ch = root->child; ch; ch = ch->next)
    if (sc_contains(ch, node)) return 1;
  return 0;
}

/* Writes "<prefix>: <path>: <reason>" and returns WL_ERR_SCENE. node (may be NULL) is the JSON
 * value at fault; it picks the "--set ..." prefix when an override put it there. */
static int sc_fail(sc_ctx *c, const cJSON *node, const sc_path *p, const char *fmt, ...) {
  char reason[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(reason, sizeof reason, fmt, ap);
  va_end(ap);
  const char *prefix = c->name, *set = NULL;
  for (int i = c->nsets - 1; i >= 0 && node; --i)
    if (sc_contains(c->set_node[i], node)) {
      set = c->set_text[i];
      break;
    }
  if (c->err && c->errn) {
    if (set)
      snprintf(c->err, c->errn, "--set %s: %s%s%s", set, p ? p->s : "", p && p->s[0] ? ": " : "",
               reason);
    else
      snprintf(c->err, c->errn, "%s: %s%s%s", prefix, p ? p->s : "",
               p && p->s[0] ? ": " : "", reason);
  }
  return WL_ERR_SCENE;
}

static int sc_nomem(sc_ctx *c) {
  if (c->err && c->errn) snprintf(c->err, c->errn, "%s: out of memory", c->name);
  return WL_ERR_NOMEM;
}

/* ---------------------------------------------------------------- value readers */

typedef struct {
  double lo, hi;
  int lo_open, hi_open; /* 1: the bound itself is excluded */
} sc_range;

static const sc_range R_COORD = {-SC_COORD_MAX, SC_COORD_MAX, 0, 0};
static const sc_range R_UNIT = {0, 1, 0, 0};
static const sc_range R_RADIANCE = {0, SC_RADIANCE_MAX, 0, 0};
static const sc_range R_IOR = {1, 4, 0, 0};
static const sc_range R_FOV = {0, 180, 1, 1};
static const sc_range R_ROUGH = {1e-4, 1, 0, 0};
static const sc_range R_PHONG = {0, 1e6, 0, 0};
static const sc_range R_LENGTH = {0, SC_COORD_MAX, 1, 0}; /* radius, wavelength */
static const sc_range R_AMPLITUDE = {0, 1e3, 0, 0};
static const sc_range R_ANGLE = {-3600, 3600, 0, 0};
static const sc_range R_PHASE = {-1e3, 1e3, 0, 0};
static const sc_range R_ELEVATION = {-90, 90, 0, 0};
static const sc_range R_SUN_RADIUS = {0, 20, 0, 0};
static const sc_range R_SCALE = {-1e6, 1e6, 0, 0}; /* and |s| >= 1e-6, checked separately */

static int sc_in(double v, sc_range r) {
  if (!isfinite(v)) return 0;
  if (r.lo_open ? !(v > r.lo) : !(v >= r.lo)) return 0;
  if (r.hi_open ? !(v < r.hi) : !(v <= r.hi)) return 0;
  return 1;
}

static void sc_fmt_num(char *buf, size_t n, double v) {
  if (isfinite(v) && v == floor(v) && fabs(v) < 1e15)
    snprintf(buf, n, "%.0f", v);
  else
    snprintf(buf, n, "%g", v);
}

static void sc_fmt_range(char *buf, size_t n, sc_range r) {
  char lo[32], hi[32];
  sc_fmt_num(lo, sizeof lo, r.lo);
  sc_fmt_num(hi, sizeof hi, r.hi);
  snprintf(buf, n, "%c%s,%s%c", r.lo_open ? '(' : '[', lo, hi, r.hi_open ? ')' : ']');
}

/* ", got 1e+999"-style suffix for a wrong number; "" for other JSON types. */
static void sc_fmt_got(char *buf, size_t n, const cJSON *item) {
  buf[0] = '\0';
  if (cJSON_IsNumber(item)) {
    char v[32];
    sc_fmt_num(v, sizeof v, item->valuedouble);
    snprintf(buf, n, ", got %s", v);
  }
}

static const cJSON *sc_get(const cJSON *obj, const char *key) {
  return cJSON_GetObjectItemCaseSensitive(obj, key);
}

static int sc_missing(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                      const char *what) {
  sc_path q = sc_key(p, key);
  return sc_fail(c, obj, &q, "missing (expected %s)", what);
}

/* obj must be an object whose keys are all in allowed (NULL-terminated), each at most once. */
static int sc_keys(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *const *allowed) {
  if (!cJSON_IsObject(obj)) return sc_fail(c, obj, p, "expected an object");
  for (const cJSON *ch = obj->child; ch; ch = ch->next) {
    int known = 0;
    for (const char *const *a = allowed; *a && !known; ++a) known = !strcmp(*a, ch->string);
    sc_path q = sc_key(p, ch->string);
    if (!known) {
      char list[400];
      size_t len = 0;
      list[0] = '\0';
      for (const char *const *a = allowed; *a; ++a) {
        int k = snprintf(list + len, sizeof list - len, "%s%s", a == allowed ? "" : ", ", *a);
        if (k < 0 || (size_t)k >= sizeof list - len) break;
        len += (size_t)k;
      }
      return sc_fail(c, ch, &q, "unknown key (expected one of: %s)", list);
    }
    for (const cJSON *prev = obj->child; prev != ch; prev = prev->next)
      if (!strcmp(prev->string, ch->string)) return sc_fail(c, ch, &q, "duplicate key");
  }
  return 0;
}

/* One number in r. */
static int sc_number(sc_ctx *c, const cJSON *item, const sc_path *p, sc_range r, double *out) {
  if (cJSON_IsNumber(item) && sc_in(item->valuedouble, r)) {
    *out = item->valuedouble;
    return 0;
  }
  char rs[80], got[48];
  sc_fmt_range(rs, sizeof rs, r);
  sc_fmt_got(got, sizeof got, item);
  return sc_fail(c, item, p, "expected a number in %s%s", rs, got);
}

/* n numbers in r as an array, or (scalar_ok) one number used for all n. */
static int sc_numbers(sc_ctx *c, const cJSON *item, const sc_path *p, int n, sc_range r,
                      int scalar_ok, double *out) {
  int ok = 0;
  if (scalar_ok && cJSON_IsNumber(item)) {
    ok = sc_in(item->valuedouble, r);
    for (int i = 0; ok && i < n; ++i) out[i] = item->valuedouble;
  } else if (cJSON_IsArray(item)) {
    int i = 0;
    ok = 1;
    for (const cJSON *e = item->child; e && ok; e = e->next, ++i) {
      ok = i < n && cJSON_IsNumber(e) && sc_in(e->valuedouble, r);
      if (ok) out[i] = e->valuedouble;
    }
    ok = ok && i == n;
  }
  if (ok) return 0;
  char rs[80];
  sc_fmt_range(rs, sizeof rs, r);
  if (scalar_ok) return sc_fail(c, item, p, "expected a number or %d numbers in %s", n, rs);
  return sc_fail(c, item, p, "expected %d numbers in %s", n, rs);
}

/* An integer in [lo, hi]. */
static int sc_integer(sc_ctx *c, const cJSON *item, const sc_path *p, double lo, double hi,
                      int64_t *out) {
  if (cJSON_IsNumber(item)) {
    double v = item->valuedouble;
    if (isfinite(v) && v == floor(v) && v >= lo && v <= hi) {
      *out = (int64_t)v;
      return 0;
    }
  }
  char a[32], b[32], got[48];
  sc_fmt_num(a, sizeof a, lo);
  sc_fmt_num(b, sizeof b, hi);
  sc_fmt_got(got, sizeof got, item);
  return sc_fail(c, item, p, "expected an integer in [%s,%s]%s", a, b, got);
}

/* Field readers: def == NULL makes the key required. */
static int sc_field_num(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                        sc_range r, const double *def, double *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    if (def) {
      *out = *def;
      return 0;
    }
    char rs[80], what[100];
    sc_fmt_range(rs, sizeof rs, r);
    snprintf(what, sizeof what, "a number in %s", rs);
    return sc_missing(c, obj, p, key, what);
  }
  sc_path q = sc_key(p, key);
  return sc_number(c, it, &q, r, out);
}

static int sc_field_vec(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key, int n,
                        sc_range r, int scalar_ok, const double *def, double *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    if (def) {
      memcpy(out, def, (size_t)n * sizeof *out);
      return 0;
    }
    char rs[80], what[120];
    sc_fmt_range(rs, sizeof rs, r);
    snprintf(what, sizeof what, "%s%d numbers in %s", scalar_ok ? "a number or " : "", n, rs);
    return sc_missing(c, obj, p, key, what);
  }
  sc_path q = sc_key(p, key);
  return sc_numbers(c, it, &q, n, r, scalar_ok, out);
}

static int sc_field_int(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                        double lo, double hi, const int64_t *def, int64_t *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    if (def) {
      *out = *def;
      return 0;
    }
    char a[32], b[32], what[100];
    sc_fmt_num(a, sizeof a, lo);
    sc_fmt_num(b, sizeof b, hi);
    snprintf(what, sizeof what, "an integer in [%s,%s]", a, b);
    return sc_missing(c, obj, p, key, what);
  }
  sc_path q = sc_key(p, key);
  return sc_integer(c, it, &q, lo, hi, out);
}

static int sc_field_bool(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                         int def, int *out) {
  const cJSON *it = sc_get(obj, key);
  if (!it) {
    *out = def;
    return 0;
  }
  if (!cJSON_IsBool(it)) {
    sc_path q = sc_key(p, key);
    return sc_fail(c, it, &q, "expected true or false");
  }
  *out = cJSON_IsTrue(it);
  return 0;
}

/* A string of min_len..max_len bytes; absent: *out = def (NULL def: required). */
static int sc_field_str(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                        size_t min_len, size_t max_len, const char *def, const char **out) {
  const cJSON *it = sc_get(obj, key);
  char what[80];
  if (min_len)
    snprintf(what, sizeof what, "a string of %zu to %zu characters", min_len, max_len);
  else
    snprintf(what, sizeof what, "a string of at most %zu characters", max_len);
  if (!it) {
    if (def) {
      *out = def;
      return 0;
    }
    return sc_missing(c, obj, p, key, what);
  }
  size_t len = cJSON_IsString(it) ? strlen(it->valuestring) : 0;
  if (!cJSON_IsString(it) || len < min_len || len > max_len) {
    sc_path q = sc_key(p, key);
    return sc_fail(c, it, &q, "expected %s", what);
  }
  *out = it->valuestring;
  return 0;
}

/* One of names (NULL-terminated); *out = its index. def < 0: required. */
static int sc_field_enum(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                         const char *const *names, int def, int *out) {
  const cJSON *it = sc_get(obj, key);
  char list[200];
  size_t len = 0;
  list[0] = '\0';
  for (const char *const *n = names; *n; ++n) {
    int k = snprintf(list + len, sizeof list - len, "%s\"%s\"", n == names ? "" : ", ", *n);
    if (k < 0 || (size_t)k >= sizeof list - len) break;
    len += (size_t)k;
  }
  if (!it) {
    if (def >= 0) {
      *out = def;
      return 0;
    }
    char what[220];
    snprintf(what, sizeof what, "one of %s", list);
    return sc_missing(c, obj, p, key, what);
  }
  if (cJSON_IsString(it))
    for (int i = 0; names[i]; ++i)
      if (!strcmp(names[i], it->valuestring)) {
        *out = i;
        return 0;
      }
  sc_path q = sc_key(p, key);
  return sc_fail(c, it, &q, "expected one of %s", list);
}

/* ---------------------------------------------------------------- small vector math */

static void v3_sub(const double a[3], const double b[3], double o[3]) {
  o[0] = a[0] - b[0], o[1] = a[1] - b[1], o[2] = a[2] - b[2];
}
static void v3_cross(const double a[3], const double b[3], double o[3]) {
  double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2],
         z = a[0] * b[1] - a[1] * b[0];
  o[0] = x, o[1] = y, o[2] = z;
}
static double v3_dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static double v3_len(const double a[3]) { return sqrt(v3_dot(a, a)); }
/* Normalizes in place; returns 0 (leaving a alone) for a zero or non-finite vector. */
static int v3_normalize(double a[3]) {
  double l = v3_len(a);
  if (!(l > 0) || !isfinite(l)) return 0;
  a[0] /= l, a[1] /= l, a[2] /= l;
  return 1;
}
static double mean3(const double a[3]) { return (a[0] + a[1] + a[2]) / 3.0; }

static wl_f4 f4(const double a[3], double w) {
  wl_f4 r;
  r.s[0] = (float)a[0], r.s[1] = (float)a[1], r.s[2] = (float)a[2], r.s[3] = (float)w;
  return r;
}

/* ---------------------------------------------------------------- geometry builder */

/* Makes room for add_v vertices and add_t triangles; refuses scenes over the limits. */
static int sc_reserve(sc_ctx *c, const cJSON *shape, const sc_path *p, size_t add_v,
                      size_t add_t) {
  if (add_t > WL_SCENE_MAX_TRIS || c->nt + add_t > WL_SCENE_MAX_TRIS)
    return sc_fail(c, shape, p, "the scene would have more than %u triangles",
                   (unsigned)WL_SCENE_MAX_TRIS);
  if (add_v > WL_SCENE_MAX_VERTS || c->nv + add_v > WL_SCENE_MAX_VERTS)
    return sc_fail(c, shape, p, "the scene would have more than %u vertices",
                   (unsigned)WL_SCENE_MAX_VERTS);
  if (c->nv + add_v > c->cap_v) {
    size_t cap = c->cap_v + c->cap_v / 2;
    if (cap < c->nv + add_v) cap = c->nv + add_v;
    if (cap < 1024) cap = 1024;
    if (cap > SIZE_MAX / sizeof(wl_f4)) return sc_nomem(c);
    wl_f4 *pos = realloc(c->pos, cap * sizeof *pos);
    if (!pos) return sc_nomem(c);
    c->pos = pos;
    wl_f4 *nrm = realloc(c->nrm, cap * sizeof *nrm);
    if (!nrm) return sc_nomem(c);
    c->nrm = nrm;
    cl_float2 *uv = realloc(c->uv, cap * sizeof *uv);
    if (!uv) return sc_nomem(c);
    c->uv = uv;
    c->cap_v = cap;
  }
  if (c->nt + add_t > c->cap_t) {
    size_t cap = c->cap_t + c->cap_t / 2;
    if (cap < c->nt + add_t) cap = c->nt + add_t;
    if (cap < 1024) cap = 1024;
    if (cap > SIZE_MAX / sizeof(wl_tri)) return sc_nomem(c);
    wl_tri *t = realloc(c->tris, cap * sizeof *t);
    if (!t) return sc_nomem(c);
    c->tris = t;
    c->cap_t = cap;
  }
  return 0;
}

/* Appends a vertex (room reserved); n is normalized here. */
static wl_u32 sc_vert(sc_ctx *c, const double p[3], const double n[3]) {
  double u[3] = {n[0], n[1], n[2]};
  if (!v3_normalize(u)) u[0] = 0, u[1] = 1, u[2] = 0; /* only reached by degenerate input */
  c->pos[c->nv] = f4(p, 0);
  c->nrm[c->nv] = f4(u, 0);
  c->uv[c->nv].s[0] = 0.0f, c->uv[c->nv].s[1] = 0.0f;
  return (wl_u32)c->nv++;
}

/* Sets the texture coordinates of vertex v (docs/scenes.md lists each shape's). */
static void sc_uv(sc_ctx *c, wl_u32 v, double u, double w) {
  c->uv[v].s[0] = (float)u, c->uv[v].s[1] = (float)w;
}

static void sc_tri(sc_ctx *c, wl_u32 a, wl_u32 b, wl_u32 d, wl_u32 mat) {
  wl_tri *t = &c->tris[c->nt++];
  t->v0 = a, t->v1 = b, t->v2 = d, t->mat = mat;
}

static void sc_load_pos(const sc_ctx *c, wl_u32 i, double o[3]) {
  o[0] = c->pos[i].s[0], o[1] = c->pos[i].s[1], o[2] = c->pos[i].s[2];
}

/* Twice the area vector of triangle t from the stored (float) positions. */
static void sc_tri_cross(const sc_ctx *c, const wl_tri *t, double o[3]) {
  double a[3], b[3], d[3], e1[3], e2[3];
  sc_load_pos(c, t->v0, a);
  sc_load_pos(c, t->v1, b);
  sc_load_pos(c, t->v2, d);
  v3_sub(b, a, e1);
  v3_sub(d, a, e2);
  v3_cross(e1, e2, o);
}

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
  v3_sub(d->look_at, d->position, dir);
  sc_path q = sc_key(&p, "look_at");
  if (!v3_normalize(dir)) return sc_fail(c, sc_get(cam, "look_at"), &q, "equals camera.position");
  q = sc_key(&p, "up");
  if (!v3_normalize(up)) return sc_fail(c, sc_get(cam, "up"), &q, "expected a nonzero vector");
  v3_cross(dir, up, x);
  if (v3_len(x) < 1e-6) return sc_fail(c, sc_get(cam, "up"), &q, "parallel to the view direction");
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

static int sc_integrator(sc_ctx *c, const cJSON *root, wl_scene *s) {
  sc_path r = sc_root(), p = sc_key(&r, "integrator");
  const cJSON *in = sc_get(root, "integrator");
  static const char *const keys[] = {"type", "max_depth", "rr_depth", "seed", "global_photons",
                                     "caustic_photons", "k", "max_radius", "final_gather",
                                     "cone_filter", "ellipsoid", "alpha", "photons_per_pass",
                                     "initial_radius", "precompute", "volume_estimate",
                                     "volume_radius", "volume_steps", "thesis_shadows", "volume_kernel", NULL};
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
    TRY(sc_field_int(c, in, &p, "k", 1, WL_SCENE_MAX_K, &k_def, &k));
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
  return 0;
}

/* ---------------------------------------------------------------- materials */

static const char *const sc_mat_types[] = {"lambert", "dielectric", "cook_torrance", "seed",
                                           "emitter", NULL};

/* An "albedo" given as an object: a texture. Appends it to c->texs (and its image to
 * c->images), writes its index and a representative mean colour. */
static int sc_texture(sc_ctx *c, const cJSON *t, const sc_path *p, wl_u32 *index,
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
    x->color_a = f4(a, 1), x->color_b = f4(b, 1), x->color_grout = f4(g, 1);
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
  return sc_field_vec(c, m, p, key, 3, R_UNIT, 0, def, out);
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

static int sc_media(sc_ctx *c, const cJSON *root) {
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
static int sc_field_medium(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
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
static int sc_material_interface(sc_ctx *c, size_t mat, wl_u32 in, wl_u32 out, size_t *res) {
  wl_material m = c->mats[mat];
  m.medium_in = in, m.medium_out = out;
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
    TRY(sc_field_vec(c, m, p, "tint", 3, R_UNIT, 0, one3, tint));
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
    TRY(sc_field_vec(c, m, p, "tint", 3, R_UNIT, 0, one3, tint));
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
      out->spec = f4(scale, 1);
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
  out->albedo = f4(albedo, 0);
  if (has_tint) out->spec = f4(tint, 1);
  out->emission = f4(em, 0);
  out->ior_in = (float)ior_in, out->ior_out = (float)ior_out;
  out->roughness = (float)rough, out->phong_n = (float)phong;
  out->ks = (float)k[0], out->kd = (float)k[1], out->kts = (float)k[2], out->ktd = (float)k[3];
  return 0;
}

static int sc_materials(sc_ctx *c, const cJSON *root) {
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

/* ---------------------------------------------------------------- shapes */

static int sc_quad(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  const cJSON *arr = sc_get(sh, "corners");
  double q[4][3], n[3] = {0, 0, 0};
  sc_path cp = sc_key(p, "corners");
  if (!arr) return sc_missing(c, sh, p, "corners", "4 points [x,y,z]");
  if (!cJSON_IsArray(arr) || cJSON_GetArraySize(arr) != 4)
    return sc_fail(c, arr, &cp, "expected 4 points [x,y,z]");
  size_t i = 0;
  for (const cJSON *e = arr->child; e; e = e->next, ++i) {
    sc_path ep = sc_idx(&cp, i);
    TRY(sc_numbers(c, e, &ep, 3, R_COORD, 0, q[i]));
  }
  for (int k = 0; k < 4; ++k) { /* Newell normal: exact for planar quads, robust otherwise */
    const double *a = q[k], *b = q[(k + 1) % 4];
    n[0] += (a[1] - b[1]) * (a[2] + b[2]);
    n[1] += (a[2] - b[2]) * (a[0] + b[0]);
    n[2] += (a[0] - b[0]) * (a[1] + b[1]);
  }
  if (!v3_normalize(n)) return sc_fail(c, arr, &cp, "the quad has zero area");
  TRY(sc_reserve(c, sh, p, 4, 2));
  wl_u32 v[4];
  double eu[3], ew[3], d[3];
  v3_sub(q[1], q[0], eu);
  v3_sub(q[3], q[0], ew);
  v3_normalize(eu);
  v3_normalize(ew);
  for (int k = 0; k < 4; ++k) { /* uv: metres along edges 0-1 and 0-3 from corner 0 */
    v[k] = sc_vert(c, q[k], n);
    v3_sub(q[k], q[0], d);
    sc_uv(c, v[k], v3_dot(d, eu), v3_dot(d, ew));
  }
  sc_tri(c, v[0], v[1], v[2], mat);
  sc_tri(c, v[0], v[2], v[3], mat);
  return 0;
}

static int sc_box(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  double lo[3], hi[3];
  int inward;
  TRY(sc_field_vec(c, sh, p, "min", 3, R_COORD, 0, NULL, lo));
  TRY(sc_field_vec(c, sh, p, "max", 3, R_COORD, 0, NULL, hi));
  TRY(sc_field_bool(c, sh, p, "inward", 0, &inward));
  for (int a = 0; a < 3; ++a)
    if (!(hi[a] > lo[a])) {
      sc_path q = sc_key(p, "max");
      return sc_fail(c, sc_get(sh, "max"), &q, "expected max > min on every axis");
    }
  TRY(sc_reserve(c, sh, p, 24, 12));
  for (int a = 0; a < 3; ++a) /* face normal axis */
    for (int side = 0; side < 2; ++side) {
      int u = (a + 1) % 3, w = (a + 2) % 3; /* e_u x e_w = e_a */
      static const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      double n[3] = {0, 0, 0}, corner[4][3];
      n[a] = side ? 1.0 : -1.0;
      if (inward) n[a] = -n[a];
      for (int k = 0; k < 4; ++k) {
        corner[k][a] = side ? hi[a] : lo[a];
        corner[k][u] = uv[k][0] ? hi[u] : lo[u];
        corner[k][w] = uv[k][1] ? hi[w] : lo[w];
      }
      /* (u,w) order faces +e_a: keep it when the normal is +e_a, reverse it otherwise */
      int reverse = n[a] < 0;
      wl_u32 v[4];
      for (int k = 0; k < 4; ++k) { /* uv: metres along the face's two axes from min */
        const double *cp = corner[reverse ? 3 - k : k];
        v[k] = sc_vert(c, cp, n);
        sc_uv(c, v[k], cp[u] - lo[u], cp[w] - lo[w]);
      }
      sc_tri(c, v[0], v[1], v[2], mat);
      sc_tri(c, v[0], v[2], v[3], mat);
    }
  return 0;
}

/* Edge-midpoint cache for the icosphere: open addressing on the (min, max) vertex pair. */
typedef struct {
  uint64_t *keys; /* 0 = empty; key = ((a << 32) | b) + 1 */
  wl_u32 *vals;
  size_t mask;
} sc_edge_map;

static wl_u32 sc_midpoint(sc_edge_map *m, double (*v)[3], size_t *nv, wl_u32 a, wl_u32 b) {
  if (a > b) {
    wl_u32 t = a;
    a = b, b = t;
  }
  uint64_t key = (((uint64_t)a << 32) | b) + 1;
  size_t h = (size_t)((key * 0x9e3779b97f4a7c15ull) >> 17) & m->mask;
  while (m->keys[h] && m->keys[h] != key) h = (h + 1) & m->mask;
  if (m->keys[h]) return m->vals[h];
  double *o = v[*nv];
  o[0] = v[a][0] + v[b][0], o[1] = v[a][1] + v[b][1], o[2] = v[a][2] + v[b][2];
  v3_normalize(o);
  m->keys[h] = key;
  m->vals[h] = (wl_u32)*nv;
  return (wl_u32)(*nv)++;
}

static int sc_sphere(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  static const int64_t subdiv_def = 3;
  double center[3], radius;
  int64_t subdiv;
  int inward;
  TRY(sc_field_vec(c, sh, p, "center", 3, R_COORD, 0, NULL, center));
  TRY(sc_field_num(c, sh, p, "radius", R_LENGTH, NULL, &radius));
  TRY(sc_field_int(c, sh, p, "subdivisions", 0, 7, &subdiv_def, &subdiv));
  TRY(sc_field_bool(c, sh, p, "inward", 0, &inward));
  size_t nt_final = (size_t)20 << (2 * subdiv), nv_final = (size_t)10 * ((size_t)1 << (2 * subdiv)) + 2;
  TRY(sc_reserve(c, sh, p, nv_final, nt_final));

  /* icosahedron, counter-clockwise seen from outside */
  const double t = (1.0 + sqrt(5.0)) / 2.0;
  const double ico_v[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                               {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                               {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  static const wl_u32 ico_f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                      {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                      {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                      {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  double (*v)[3] = malloc(nv_final * sizeof *v);
  wl_u32 (*f)[3] = malloc(nt_final * sizeof *f), (*g)[3] = malloc(nt_final * sizeof *g);
  sc_edge_map em = {NULL, NULL, 0};
  size_t cap = 64;
  while (cap < 2 * (nt_final * 3 / 2 / 4 + 1)) cap <<= 1; /* edges of the last level's input */
  em.keys = malloc(cap * sizeof *em.keys);
  em.vals = malloc(cap * sizeof *em.vals);
  int rc = 0;
  if (!v || !f || !g || !em.keys || !em.vals) {
    rc = sc_nomem(c);
    goto done;
  }
  size_t nv = 12, nf = 20;
  for (int i = 0; i < 12; ++i) {
    memcpy(v[i], ico_v[i], sizeof v[i]);
    v3_normalize(v[i]);
  }
  memcpy(f, ico_f, sizeof ico_f);
  for (int level = 0; level < subdiv; ++level) {
    em.mask = cap - 1;
    memset(em.keys, 0, cap * sizeof *em.keys);
    size_t ng = 0;
    for (size_t i = 0; i < nf; ++i) {
      wl_u32 a = f[i][0], b = f[i][1], d = f[i][2];
      wl_u32 ab = sc_midpoint(&em, v, &nv, a, b), bd = sc_midpoint(&em, v, &nv, b, d),
             da = sc_midpoint(&em, v, &nv, d, a);
      wl_u32 out[4][3] = {{a, ab, da}, {ab, b, bd}, {da, bd, d}, {ab, bd, da}};
      memcpy(g[ng], out, sizeof out);
      ng += 4;
    }
    wl_u32 (*tmp)[3] = f;
    f = g, g = tmp, nf = ng;
  }
  wl_u32 base = (wl_u32)c->nv;
  for (size_t i = 0; i < nv; ++i) {
    double pos[3] = {center[0] + radius * v[i][0], center[1] + radius * v[i][1],
                     center[2] + radius * v[i][2]};
    double n[3] = {inward ? -v[i][0] : v[i][0], inward ? -v[i][1] : v[i][1],
                   inward ? -v[i][2] : v[i][2]};
    wl_u32 vi = sc_vert(c, pos, n); /* uv: longitude / 2pi, latitude from the south pole / pi */
    sc_uv(c, vi, 0.5 + atan2(v[i][2], v[i][0]) / (2 * SC_PI),
          acos(fmax(-1.0, fmin(1.0, -v[i][1]))) / SC_PI);
  }
  for (size_t i = 0; i < nf; ++i) {
    if (inward)
      sc_tri(c, base + f[i][0], base + f[i][2], base + f[i][1], mat);
    else
      sc_tri(c, base + f[i][0], base + f[i][1], base + f[i][2], mat);
  }
done:
  free(v);
  free(f);
  free(g);
  free(em.keys);
  free(em.vals);
  return rc;
}

static int sc_triangles(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  const cJSON *va = sc_get(sh, "vertices"), *ia = sc_get(sh, "indices"),
              *na = sc_get(sh, "normals");
  sc_path vp = sc_key(p, "vertices"), ip = sc_key(p, "indices"), np = sc_key(p, "normals");
  if (!va) return sc_missing(c, sh, p, "vertices", "an array of points [x,y,z]");
  if (!ia) return sc_missing(c, sh, p, "indices", "an array of [i,j,k] triples");
  int nv = cJSON_IsArray(va) ? cJSON_GetArraySize(va) : 0;
  int nt = cJSON_IsArray(ia) ? cJSON_GetArraySize(ia) : 0;
  if (nv < 3) return sc_fail(c, va, &vp, "expected an array of at least 3 points [x,y,z]");
  if (nt < 1) return sc_fail(c, ia, &ip, "expected an array of at least 1 [i,j,k] triple");
  if (na && (!cJSON_IsArray(na) || cJSON_GetArraySize(na) != nv))
    return sc_fail(c, na, &np, "expected %d normals (one per vertex)", nv);
  /* validate everything before appending anything */
  size_t i = 0;
  double tmp[3];
  for (const cJSON *e = va->child; e; e = e->next, ++i) {
    sc_path q = sc_idx(&vp, i);
    TRY(sc_numbers(c, e, &q, 3, R_COORD, 0, tmp));
  }
  i = 0;
  for (const cJSON *e = na ? na->child : NULL; e; e = e->next, ++i) {
    sc_path q = sc_idx(&np, i);
    TRY(sc_numbers(c, e, &q, 3, R_COORD, 0, tmp));
    if (!v3_normalize(tmp)) return sc_fail(c, e, &q, "expected a nonzero vector");
  }
  i = 0;
  for (const cJSON *e = ia->child; e; e = e->next, ++i) {
    sc_path q = sc_idx(&ip, i);
    int k = 0, ok = cJSON_IsArray(e);
    for (const cJSON *x = ok ? e->child : NULL; x && ok; x = x->next, ++k) {
      double d = cJSON_IsNumber(x) ? x->valuedouble : -1;
      ok = k < 3 && d == floor(d) && d >= 0;
      if (ok && d >= nv)
        return sc_fail(c, e, &q, "index %.0f out of range (%d vertices)", d, nv);
    }
    if (!ok || k != 3) return sc_fail(c, e, &q, "expected 3 integers in [0,%d]", nv - 1);
  }
  /* build: shared vertices with the given normals, else flat (3 vertices per triangle) */
  double (*pts)[3] = malloc((size_t)nv * sizeof *pts);
  if (!pts) return sc_nomem(c);
  i = 0;
  for (const cJSON *e = va->child; e; e = e->next, ++i)
    for (int k = 0; k < 3; ++k) pts[i][k] = cJSON_GetArrayItem(e, k)->valuedouble;
  int rc = sc_reserve(c, sh, p, na ? (size_t)nv : 3 * (size_t)nt, (size_t)nt);
  if (rc) goto done;
  wl_u32 base = (wl_u32)c->nv;
  if (na) {
    i = 0;
    for (const cJSON *e = na->child; e; e = e->next, ++i) {
      double n[3];
      for (int k = 0; k < 3; ++k) n[k] = cJSON_GetArrayItem(e, k)->valuedouble;
      sc_vert(c, pts[i], n);
    }
  }
  for (const cJSON *e = ia->child; e; e = e->next) {
    wl_u32 idx[3];
    for (int k = 0; k < 3; ++k) idx[k] = (wl_u32)cJSON_GetArrayItem(e, k)->valuedouble;
    if (na) {
      sc_tri(c, base + idx[0], base + idx[1], base + idx[2], mat);
    } else {
      double e1[3], e2[3], n[3];
      v3_sub(pts[idx[1]], pts[idx[0]], e1);
      v3_sub(pts[idx[2]], pts[idx[0]], e2);
      v3_cross(e1, e2, n); /* zero for a degenerate triangle: dropped later */
      wl_u32 a = sc_vert(c, pts[idx[0]], n), b = sc_vert(c, pts[idx[1]], n),
             d = sc_vert(c, pts[idx[2]], n);
      sc_tri(c, a, b, d, mat);
    }
  }
done:
  free(pts);
  return rc;
}

/* Height field of a grid: h = y0 + sum a sin(k d.(x,z) + phase), and its derivatives. */
typedef struct {
  double amp, k, dx, dz, phase;
} sc_wave;

static void sc_height(const sc_wave *w, int nw, double y0, double x, double z, double *h,
                      double *hx, double *hz) {
  *h = y0, *hx = 0, *hz = 0;
  for (int i = 0; i < nw; ++i) {
    double arg = w[i].k * (w[i].dx * x + w[i].dz * z) + w[i].phase;
    *h += w[i].amp * sin(arg);
    double dc = w[i].amp * w[i].k * cos(arg);
    *hx += dc * w[i].dx, *hz += dc * w[i].dz;
  }
}

static int sc_grid(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  static const char *const wave_keys[] = {"amplitude", "wavelength", "direction_deg", "phase",
                                          NULL};
  static const double zero = 0;
  const cJSON *res = sc_get(sh, "resolution");
  sc_path rp = sc_key(p, "resolution");
  int64_t n[2];
  if (!res) return sc_missing(c, sh, p, "resolution", "an integer or 2 integers in [2,8193]");
  if (cJSON_IsNumber(res)) {
    TRY(sc_integer(c, res, &rp, 2, WL_SCENE_MAX_GRID, &n[0]));
    n[1] = n[0];
  } else {
    int k = 0, ok = cJSON_IsArray(res) && cJSON_GetArraySize(res) == 2;
    for (const cJSON *e = ok ? res->child : NULL; e && ok; e = e->next, ++k) {
      double d = cJSON_IsNumber(e) ? e->valuedouble : 0;
      ok = d == floor(d) && d >= 2 && d <= WL_SCENE_MAX_GRID;
      n[k] = (int64_t)d;
    }
    if (!ok)
      return sc_fail(c, res, &rp, "expected an integer or 2 integers in [2,%d]", WL_SCENE_MAX_GRID);
  }
  double lo[2], hi[2], y0;
  TRY(sc_field_vec(c, sh, p, "min", 2, R_COORD, 0, NULL, lo));
  TRY(sc_field_vec(c, sh, p, "max", 2, R_COORD, 0, NULL, hi));
  TRY(sc_field_num(c, sh, p, "y", R_COORD, NULL, &y0));
  if (!(hi[0] > lo[0]) || !(hi[1] > lo[1])) {
    sc_path q = sc_key(p, "max");
    return sc_fail(c, sc_get(sh, "max"), &q, "expected max > min in x and z");
  }
  sc_wave waves[SC_MAX_WAVES];
  int nw = 0;
  const cJSON *wa = sc_get(sh, "waves");
  if (wa) {
    sc_path wp = sc_key(p, "waves");
    if (!cJSON_IsArray(wa) || cJSON_GetArraySize(wa) > SC_MAX_WAVES)
      return sc_fail(c, wa, &wp, "expected an array of at most %d wave objects", SC_MAX_WAVES);
    for (const cJSON *w = wa->child; w; w = w->next, ++nw) {
      sc_path q = sc_idx(&wp, (size_t)nw);
      double amp, len, dir, phase;
      TRY(sc_keys(c, w, &q, wave_keys));
      TRY(sc_field_num(c, w, &q, "amplitude", R_AMPLITUDE, NULL, &amp));
      TRY(sc_field_num(c, w, &q, "wavelength", R_LENGTH, NULL, &len));
      TRY(sc_field_num(c, w, &q, "direction_deg", R_ANGLE, &zero, &dir));
      TRY(sc_field_num(c, w, &q, "phase", R_PHASE, &zero, &phase));
      waves[nw].amp = amp, waves[nw].k = 2.0 * SC_PI / len, waves[nw].phase = phase;
      waves[nw].dx = cos(dir * SC_PI / 180.0), waves[nw].dz = sin(dir * SC_PI / 180.0);
    }
  }
  size_t nx = (size_t)n[0], nz = (size_t)n[1];
  TRY(sc_reserve(c, sh, p, nx * nz, 2 * (nx - 1) * (nz - 1)));
  wl_u32 base = (wl_u32)c->nv;
  for (size_t j = 0; j < nz; ++j)
    for (size_t i = 0; i < nx; ++i) {
      /* exact lattice: x = min + (max - min) * i / (nx - 1), the last column is max */
      double x = lo[0] + (hi[0] - lo[0]) * (double)i / (double)(nx - 1);
      double z = lo[1] + (hi[1] - lo[1]) * (double)j / (double)(nz - 1);
      double h, hx, hz;
      sc_height(waves, nw, y0, x, z, &h, &hx, &hz);
      double pos[3] = {x, h, z}, nrm[3] = {-hx, 1.0, -hz};
      sc_uv(c, sc_vert(c, pos, nrm), x, z); /* uv: world x, z */
    }
  for (size_t j = 0; j + 1 < nz; ++j)
    for (size_t i = 0; i + 1 < nx; ++i) {
      wl_u32 v00 = base + (wl_u32)(j * nx + i), v10 = v00 + 1;
      wl_u32 v01 = v00 + (wl_u32)nx, v11 = v01 + 1;
      sc_tri(c, v00, v01, v10, mat); /* (0,0,dz) x (dx,0,0) points +y */
      sc_tri(c, v10, v01, v11, mat);
    }
  return 0;
}

/* Affine map p' = m p + t. */
typedef struct {
  double m[3][3], t[3];
} sc_affine;

static sc_affine sc_affine_mul(const sc_affine *a, const sc_affine *b) { /* a after b */
  sc_affine r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      r.m[i][j] = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
    r.t[i] = a->m[i][0] * b->t[0] + a->m[i][1] * b->t[1] + a->m[i][2] * b->t[2] + a->t[i];
  }
  return r;
}

static void sc_affine_apply(const sc_affine *a, const double p[3], double o[3]) {
  for (int i = 0; i < 3; ++i)
    o[i] = a->m[i][0] * p[0] + a->m[i][1] * p[1] + a->m[i][2] * p[2] + a->t[i];
}

/* Cofactor matrix = det * inverse transpose; returns det. */
static double sc_cofactor(const double m[3][3], double o[3][3]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      o[i][j] = m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1];
    }
  return m[0][0] * o[0][0] + m[0][1] * o[0][1] + m[0][2] * o[0][2];
}

typedef struct {
  const char *file;   /* as resolved, for messages */
  const cJSON *shape; /* for messages */
  const sc_path *path;
  wl_u32 mat;
  size_t tris_before;
} sc_mesh_job;

static int sc_mesh_emit(sc_ctx *c, const sc_mesh_job *job, const struct aiMesh *me,
                        const sc_affine *xf) {
  double nm[3][3];
  double det = sc_cofactor(xf->m, nm);
  if (!(fabs(det) > 0) || !isfinite(det))
    return sc_fail(c, job->shape, job->path, "'%s': singular transform", job->file);
  double sgn = det < 0 ? -1.0 : 1.0; /* a mirror also flips the winding below */
  TRY(sc_reserve(c, job->shape, job->path, me->mNumVertices, me->mNumFaces));
  wl_u32 base = (wl_u32)c->nv;
  int need_repair = 0;
  for (unsigned i = 0; i < me->mNumVertices; ++i) {
    double p[3] = {me->mVertices[i].x, me->mVertices[i].y, me->mVertices[i].z}, o[3];
    sc_affine_apply(xf, p, o);
    if (!(fabs(o[0]) <= SC_COORD_MAX && fabs(o[1]) <= SC_COORD_MAX && fabs(o[2]) <= SC_COORD_MAX))
      return sc_fail(c, job->shape, job->path,
                     "'%s': vertex %u lies at (%g, %g, %g) after the transforms, outside the "
                     "coordinate limit of 1e6 m", job->file, i, o[0], o[1], o[2]);
    double n[3] = {0, 0, 0}, t[3];
    if (me->mNormals) {
      t[0] = me->mNormals[i].x, t[1] = me->mNormals[i].y, t[2] = me->mNormals[i].z;
      for (int k = 0; k < 3; ++k) n[k] = sgn * (nm[k][0] * t[0] + nm[k][1] * t[1] + nm[k][2] * t[2]);
    }
    wl_u32 v = sc_vert(c, o, n);
    if (me->mTextureCoords[0] && isfinite(me->mTextureCoords[0][i].x) &&
        isfinite(me->mTextureCoords[0][i].y))
      sc_uv(c, v, me->mTextureCoords[0][i].x, me->mTextureCoords[0][i].y);
    if (!v3_normalize(n)) { /* missing or broken normal: rebuilt from the faces below */
      c->nrm[v].s[0] = c->nrm[v].s[1] = c->nrm[v].s[2] = 0, c->nrm[v].s[3] = 1;
      need_repair = 1;
      ++c->nrm_repaired;
    }
  }
  for (unsigned f = 0; f < me->mNumFaces; ++f) {
    const struct aiFace *fc = &me->mFaces[f];
    if (fc->mNumIndices != 3) continue; /* points and lines */
    for (int k = 0; k < 3; ++k)
      if (fc->mIndices[k] >= me->mNumVertices)
        return sc_fail(c, job->shape, job->path, "'%s': face index out of range", job->file);
    wl_u32 a = base + fc->mIndices[0], b = base + fc->mIndices[1], d = base + fc->mIndices[2];
    if (det < 0)
      sc_tri(c, a, d, b, job->mat);
    else
      sc_tri(c, a, b, d, job->mat);
  }
  if (need_repair) { /* area-weighted face normals into the flagged vertices (w = 1) */
    for (size_t t = c->nt; t-- > job->tris_before;) {
      const wl_tri *tr = &c->tris[t];
      if (tr->v0 < base) break;
      double n[3];
      sc_tri_cross(c, tr, n);
      if (!isfinite(n[0] + n[1] + n[2])) continue;
      const wl_u32 vs[3] = {tr->v0, tr->v1, tr->v2};
      for (int k = 0; k < 3; ++k)
        if (c->nrm[vs[k]].s[3] == 1)
          for (int a = 0; a < 3; ++a) c->nrm[vs[k]].s[a] += (float)n[a];
    }
    for (size_t v = base; v < c->nv; ++v)
      if (c->nrm[v].s[3] == 1) {
        double n[3] = {c->nrm[v].s[0], c->nrm[v].s[1], c->nrm[v].s[2]};
        if (!v3_normalize(n)) n[0] = 0, n[1] = 1, n[2] = 0;
        c->nrm[v] = f4(n, 0);
      }
  }
  return 0;
}

static int sc_mesh_node(sc_ctx *c, const sc_mesh_job *job, const struct aiScene *sc,
                        const struct aiNode *node, const sc_affine *parent, int depth) {
  if (depth > SC_MAX_NODE_DEPTH)
    return sc_fail(c, job->shape, job->path, "'%s': node hierarchy deeper than %d", job->file,
                   SC_MAX_NODE_DEPTH);
  const struct aiMatrix4x4 *m = &node->mTransformation;
  sc_affine local = {{{m->a1, m->a2, m->a3}, {m->b1, m->b2, m->b3}, {m->c1, m->c2, m->c3}},
                     {m->a4, m->b4, m->c4}};
  sc_affine xf = sc_affine_mul(parent, &local);
  for (unsigned i = 0; i < node->mNumMeshes; ++i) {
    if (node->mMeshes[i] >= sc->mNumMeshes)
      return sc_fail(c, job->shape, job->path, "'%s': bad mesh reference", job->file);
    TRY(sc_mesh_emit(c, job, sc->mMeshes[node->mMeshes[i]], &xf));
  }
  for (unsigned i = 0; i < node->mNumChildren; ++i)
    TRY(sc_mesh_node(c, job, sc, node->mChildren[i], &xf, depth + 1));
  return 0;
}

/* ---------------------------------------------------------------- mesh file pre-checks */

#define SC_PLY_HEADER_MAX 65536 /* bytes searched for end_header */

static int sc_why(char *why, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int sc_why(char *why, size_t n, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(why, n, fmt, ap);
  va_end(ap);
  return 1;
}

/* Bytes of a PLY scalar type name, 0 when unknown. */
static int sc_ply_type_size(const char *t) {
  static const char *const names[] = {"char",  "uchar",  "int8",  "uint8",  "short",  "ushort",
                                      "int16", "uint16", "int",   "uint",   "int32",  "uint32",
                                      "float", "float32", "double", "float64", NULL};
  static const int sizes[] = {1, 1, 1, 1, 2, 2, 2, 2, 4, 4, 4, 4, 4, 4, 8, 8};
  for (int i = 0; names[i]; ++i)
    if (!strcmp(t, names[i])) return sizes[i];
  return 0;
}

/* Checks a PLY header before Assimp parses the file (Assimp 5.2 loops forever on a header
 * without end_header, and on element counts far beyond the data; it tries to allocate for
 * 4e9 declared vertices): the magic line, one format line, element and property lines of the
 * right shape, end_header within SC_PLY_HEADER_MAX bytes, and the declared elements' least
 * possible size (binary: the fixed properties plus each list's count; ASCII: one character and
 * one separator per value) no larger than the bytes after the header. 0 = fine. */
static int sc_ply_check(FILE *f, long long size, char *why, size_t n) {
  char *buf = malloc(SC_PLY_HEADER_MAX + 1);
  if (!buf) return sc_why(why, n, "out of memory");
  size_t len = fread(buf, 1, SC_PLY_HEADER_MAX, f);
  buf[len] = '\0';
  int rc = 0, ascii = -1, line_no = 0, have_elem = 0;
  double need = 0, elem_count = 0, elem_min = 0; /* bytes, in double: no overflow */
  double big_need = -1, big_count = 0;             /* the element needing the most */
  char elem[64] = "", big[64] = "";
  size_t pos = 0, data_start = 0;
#define SC_PLY_CLOSE_ELEMENT()                                                                \
  do {                                                                                      \
    need += elem_count * elem_min;                                                          \
    if (have_elem && elem_count * elem_min > big_need)                                      \
      big_need = elem_count * elem_min, big_count = elem_count,                             \
      snprintf(big, sizeof big, "%s", elem);                                                \
  } while (0)
  for (;;) {
    char *nl = memchr(buf + pos, '\n', len - pos);
    if (!nl) {
      rc = len < SC_PLY_HEADER_MAX
               ? sc_why(why, n, "PLY header has no end_header line")
               : sc_why(why, n, "PLY header has no end_header in its first %d bytes",
                        SC_PLY_HEADER_MAX);
      break;
    }
    *nl = '\0';
    char *line = buf + pos;
    pos = (size_t)(nl - buf) + 1, ++line_no;
    size_t ll = strlen(line);
    if ((size_t)(nl - line) != ll) {
      rc = sc_why(why, n, "PLY header line %d contains a NUL byte", line_no);
      break;
    }
    if (ll && line[ll - 1] == '\r') line[--ll] = '\0';
    char *tok[8], *save = NULL;
    int nt = 0;
    for (char *t = strtok_r(line, " \t", &save); t && nt < 8; t = strtok_r(NULL, " \t", &save))
      tok[nt++] = t;
    if (line_no == 1) {
      if (nt != 1 || strcasecmp(tok[0], "ply")) {
        rc = sc_why(why, n, "not a PLY file (the first line is not 'ply')");
        break;
      }
      continue;
    }
    if (nt == 0) continue;
    if (!strcmp(tok[0], "comment") || !strcmp(tok[0], "obj_info")) continue;
    if (!strcmp(tok[0], "format")) {
      if (ascii != -1 || nt != 3) {
        rc = sc_why(why, n, "PLY header line %d: expected one 'format <type> 1.0' line", line_no);
        break;
      }
      if (!strcmp(tok[1], "ascii"))
        ascii = 1;
      else if (!strcmp(tok[1], "binary_little_endian") || !strcmp(tok[1], "binary_big_endian"))
        ascii = 0;
      else {
        rc = sc_why(why, n, "PLY header line %d: unknown format '%.40s'", line_no, tok[1]);
        break;
      }
      continue;
    }
    if (ascii == -1) {
      rc = sc_why(why, n, "PLY header line %d: '%.40s' before the format line", line_no, tok[0]);
      break;
    }
    if (!strcmp(tok[0], "element")) {
      char *end = NULL;
      errno = 0;
      unsigned long long cnt = nt == 3 && tok[2][0] >= '0' && tok[2][0] <= '9'
                                   ? strtoull(tok[2], &end, 10) : 0;
      if (nt != 3 || !end || *end || errno || cnt > 0xffffffffull) {
        rc = sc_why(why, n, "PLY header line %d: expected 'element <name> <count>' with a count "
                    "in [0,4294967295]", line_no);
        break;
      }
      SC_PLY_CLOSE_ELEMENT();
      snprintf(elem, sizeof elem, "%s", tok[1]);
      elem_count = (double)cnt, elem_min = 0, have_elem = 1;
      continue;
    }
    if (!strcmp(tok[0], "property")) {
      int ok = have_elem, bytes = 0;
      if (ok && nt == 5 && !strcmp(tok[1], "list")) {
        int cs = sc_ply_type_size(tok[2]);
        ok = cs > 0 && sc_ply_type_size(tok[3]) > 0 && strcmp(tok[2], "float") &&
             strcmp(tok[2], "double") && strcmp(tok[2], "float32") && strcmp(tok[2], "float64");
        bytes = ascii ? 2 : cs; /* an empty list is just its count */
      } else if (ok && nt == 3) {
        ok = sc_ply_type_size(tok[1]) > 0;
        bytes = ascii ? 2 : sc_ply_type_size(tok[1]);
      } else {
        ok = 0;
      }
      if (!ok) {
        rc = sc_why(why, n, "PLY header line %d: expected 'property <type> <name>' or 'property "
                    "list <count type> <type> <name>' after an element", line_no);
        break;
      }
      elem_min += bytes;
      continue;
    }
    if (!strcmp(tok[0], "end_header")) {
      if (nt != 1) {
        rc = sc_why(why, n, "PLY header line %d: junk after end_header", line_no);
        break;
      }
      data_start = pos;
      break;
    }
    if (strchr("0123456789+-.", tok[0][0]))
      rc = sc_why(why, n, "PLY header line %d: data before end_header", line_no);
    else
      rc = sc_why(why, n, "PLY header line %d: unexpected '%.40s'", line_no, tok[0]);
    break;
  }
  if (!rc && have_elem) {
    SC_PLY_CLOSE_ELEMENT();
    if (ascii == 1 && need > 0) need -= 1; /* the last value needs no separator */
    double have = (double)(size - (long long)data_start);
    if (need > have)
      rc = sc_why(why, n, "PLY header declares %.0f '%.40s' elements: the data needs at least "
                  "%.0f bytes, but only %.0f bytes follow the header", big_count, big, need,
                  have);
  }
#undef SC_PLY_CLOSE_ELEMENT
  free(buf);
  return rc;
}

/* Checks before Assimp sees a mesh file: it exists, is a regular non-empty file, and a PLY (by
 * extension or magic) has a sound header (sc_ply_check). 0 = fine, else the reason in why. */
static int sc_mesh_precheck(const char *path, char *why, size_t n) {
  FILE *f = fopen(path, "rb");
  if (!f) return sc_why(why, n, "%s", strerror(errno));
  struct stat st;
  int rc = 0;
  if (fstat(fileno(f), &st) != 0)
    rc = sc_why(why, n, "%s", strerror(errno));
  else if (S_ISDIR(st.st_mode))
    rc = sc_why(why, n, "is a directory");
  else if (S_ISREG(st.st_mode) && st.st_size == 0)
    rc = sc_why(why, n, "empty file");
  if (!rc && S_ISREG(st.st_mode)) {
    /* Assimp falls back to its PLY reader for any file starting with "ply" in any case
     * (a fuzzed .gltf starting "plyply" looped it too), so those are checked as well */
    char magic[3] = {0};
    size_t got = fread(magic, 1, 3, f);
    size_t pl = strlen(path);
    int is_ply = (got == 3 && !strncasecmp(magic, "ply", 3)) ||
                 (pl >= 4 && !strcasecmp(path + pl - 4, ".ply"));
    if (is_ply) {
      rewind(f);
      rc = sc_ply_check(f, (long long)st.st_size, why, n);
    }
  }
  fclose(f);
  return rc;
}

static int sc_mesh(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  static const double zero3[3] = {0, 0, 0}, one3[3] = {1, 1, 1};
  const char *file;
  double t[3], s[3], r[3];
  TRY(sc_field_str(c, sh, p, "file", 1, WL_PATH_MAX - 1, NULL, &file));
  TRY(sc_field_vec(c, sh, p, "translate", 3, R_COORD, 0, zero3, t));
  TRY(sc_field_vec(c, sh, p, "scale", 3, R_SCALE, 1, one3, s));
  for (int k = 0; k < 3; ++k)
    if (fabs(s[k]) < 1e-6) {
      sc_path q = sc_key(p, "scale");
      return sc_fail(c, sc_get(sh, "scale"), &q, "expected |scale| >= 1e-6 on every axis");
    }
  TRY(sc_field_vec(c, sh, p, "rotate_deg", 3, R_ANGLE, 0, zero3, r));

  /* p' = translate + Rz Ry Rx (scale * p) */
  double cx = cos(r[0] * SC_PI / 180), sx = sin(r[0] * SC_PI / 180);
  double cy = cos(r[1] * SC_PI / 180), sy = sin(r[1] * SC_PI / 180);
  double cz = cos(r[2] * SC_PI / 180), sz = sin(r[2] * SC_PI / 180);
  const double rx[3][3] = {{1, 0, 0}, {0, cx, -sx}, {0, sx, cx}};
  const double ry[3][3] = {{cy, 0, sy}, {0, 1, 0}, {-sy, 0, cy}};
  const double rz[3][3] = {{cz, -sz, 0}, {sz, cz, 0}, {0, 0, 1}};
  sc_affine A = {{{0}}, {0, 0, 0}}, B = A, user;
  memcpy(A.m, rz, sizeof rz);
  memcpy(B.m, ry, sizeof ry);
  user = sc_affine_mul(&A, &B);
  memcpy(B.m, rx, sizeof rx);
  user = sc_affine_mul(&user, &B);
  memset(&B, 0, sizeof B);
  B.m[0][0] = s[0], B.m[1][1] = s[1], B.m[2][2] = s[2];
  user = sc_affine_mul(&user, &B);
  memcpy(user.t, t, sizeof t);

  char full[2 * WL_PATH_MAX + 2];
  int k;
  if (file[0] == '/' || !c->base_dir || !c->base_dir[0] || !strcmp(c->base_dir, "."))
    k = snprintf(full, sizeof full, "%s", file);
  else
    k = snprintf(full, sizeof full, "%s/%s", c->base_dir, file);
  sc_path fp = sc_key(p, "file");
  const cJSON *fnode = sc_get(sh, "file");
  if (k < 0 || (size_t)k >= sizeof full) return sc_fail(c, fnode, &fp, "path too long");
  char why[300];
  if (sc_mesh_precheck(full, why, sizeof why))
    return sc_fail(c, fnode, &fp, "cannot read '%s': %s", full, why);
  /* Import without post-processing first and check every face ourselves: Assimp's
   * post-processing aborts (ai_assert in TriangulateProcess) on a face with no indices from a
   * hostile PLY (found by tests/fuzz/fuzz_mesh.c), and out-of-range indices are not safe
   * either; its ValidateDataStructure step does not run first in a release build. */
  const struct aiScene *sc = aiImportFile(full, 0);
  if (!sc || !sc->mRootNode || (sc->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    const char *msg = aiGetErrorString();
    int rc = sc_fail(c, fnode, &fp, "cannot read '%s': %s", full,
                     msg && msg[0] ? msg : "incomplete scene");
    if (sc) aiReleaseImport(sc);
    return rc;
  }
  for (unsigned mi = 0; mi < sc->mNumMeshes; ++mi) {
    const struct aiMesh *me = sc->mMeshes[mi];
    for (unsigned vi = 0; me && me->mVertices && vi < me->mNumVertices; ++vi) {
      const struct aiVector3D *v = &me->mVertices[vi];
      if (!isfinite(v->x) || !isfinite(v->y) || !isfinite(v->z)) { /* before Assimp's steps */
        int rc = sc_fail(c, fnode, &fp, "'%s': mesh %u vertex %u is not finite (%g, %g, %g)",
                         full, mi, vi, v->x, v->y, v->z);
        aiReleaseImport(sc);
        return rc;
      }
    }
    for (unsigned fi = 0; me && fi < me->mNumFaces; ++fi) {
      if (me->mFaces[fi].mNumIndices == 0) { /* Triangulate asserts on these */
        int rc = sc_fail(c, fnode, &fp, "'%s': mesh %u face %u has no vertices", full, mi, fi);
        aiReleaseImport(sc);
        return rc;
      }
      for (unsigned k = 0; k < me->mFaces[fi].mNumIndices; ++k)
        if (!me->mFaces[fi].mIndices || me->mFaces[fi].mIndices[k] >= me->mNumVertices) {
          int rc = sc_fail(c, fnode, &fp, "'%s': mesh %u face %u: vertex index %u out of range "
                           "(%u vertices)", full, mi, fi,
                           me->mFaces[fi].mIndices ? me->mFaces[fi].mIndices[k] : 0u,
                           me->mNumVertices);
          aiReleaseImport(sc);
          return rc;
        }
    }
  }
  sc = aiApplyPostProcessing(sc, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                     aiProcess_GenSmoothNormals);
  if (!sc) {
    const char *msg = aiGetErrorString();
    return sc_fail(c, fnode, &fp, "cannot read '%s': %s", full,
                   msg && msg[0] ? msg : "post-processing failed");
  }
  /* the user transform goes on top of the file's own node transforms */
  sc_mesh_job job = {full, fnode, &fp, mat, c->nt};
  int rc = sc_mesh_node(c, &job, sc, sc->mRootNode, &user, 0);
  aiReleaseImport(sc);
  if (rc) return rc;
  if (c->nt == job.tris_before)
    return sc_fail(c, fnode, &fp, "'%s' contains no triangles", full);
  return 0;
}

/* The "ocean" shape (Tessendorf FFT sea, host/ocean.h): validates the parameters, records a
 * wl_scene_ocean and emits a flat placeholder lattice over the extent (spacing L/N, the
 * patch repeating periodically). The device fills in the heights (wl_ocean_apply). */
static const char *const sc_spectra[] = {"phillips", "jonswap", NULL};

double wl_scene_ocean_coord(const wl_scene_ocean *so, int axis, size_t idx) {
  double dx = so->desc.size_m / (double)so->desc.resolution;
  int64_t first = axis ? so->first_j : so->first_i;
  double v = so->origin_m[axis] + (double)(first + (int64_t)idx) * dx;
  double lo = so->extent_m[axis], hi = so->extent_m[axis + 2];
  if (fabs(v - lo) <= 1e-9 * dx) return lo; /* the edges the 1e-9 slack let in */
  if (fabs(v - hi) <= 1e-9 * dx) return hi;
  return v;
}

static int sc_ocean(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  static const sc_range r_size = {0, 1e6, 1, 0}, r_wind = {0, 100, 1, 0};
  static const sc_range r_pos = {0, 1e6, 0, 0}, r_chop = {0, 100, 0, 0};
  static const sc_range r_rms = {0, 1e3, 0, 0}, r_depth = {0, 1e5, 0, 0};
  static const sc_range r_time = {-1e7, 1e7, 0, 0}, r_fetch = {0, 1e8, 1, 0};
  static const sc_range r_gamma = {1, 20, 0, 0};
  static const double zero = 0, ten = 10, big_fetch = 100e3, g33 = 3.3;
  static const int64_t def_n = 256, def_seed = 1;
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  int64_t n, seed;
  TRY(sc_field_int(c, sh, p, "resolution", 16, 2048, &def_n, &n));
  if (n & (n - 1)) {
    sc_path q = sc_key(p, "resolution");
    return sc_fail(c, sc_get(sh, "resolution"), &q,
                   "expected a power of two in [16,2048], got %lld", (long long)n);
  }
  d.resolution = (int)n;
  TRY(sc_field_num(c, sh, p, "size", r_size, NULL, &d.size_m));
  TRY(sc_field_num(c, sh, p, "wind_speed", r_wind, &ten, &d.wind_speed_mps));
  const cJSON *wd = sc_get(sh, "wind_dir");
  if (wd) {
    sc_path q = sc_key(p, "wind_dir");
    if (cJSON_IsNumber(wd)) {
      double deg;
      TRY(sc_number(c, wd, &q, R_ANGLE, &deg));
      d.wind_dir[0] = cos(deg * SC_PI / 180), d.wind_dir[1] = sin(deg * SC_PI / 180);
    } else {
      TRY(sc_numbers(c, wd, &q, 2, R_COORD, 0, d.wind_dir));
      if (!(hypot(d.wind_dir[0], d.wind_dir[1]) > 0))
        return sc_fail(c, wd, &q, "expected a nonzero [x,z] direction or an angle in degrees");
    }
  } else {
    d.wind_dir[0] = 1, d.wind_dir[1] = 0;
  }
  if (sc_get(sh, "a") && sc_get(sh, "rms_height")) {
    sc_path q = sc_key(p, "rms_height");
    return sc_fail(c, sc_get(sh, "rms_height"), &q, "give either a or rms_height, not both");
  }
  TRY(sc_field_num(c, sh, p, "a", R_AMPLITUDE, &zero, &d.amplitude));
  TRY(sc_field_num(c, sh, p, "rms_height", r_rms, &zero, &d.rms_height_m));
  TRY(sc_field_num(c, sh, p, "l", r_pos, &zero, &d.cutoff_m));
  TRY(sc_field_num(c, sh, p, "depth", r_depth, &zero, &d.depth_m));
  TRY(sc_field_num(c, sh, p, "choppiness", r_chop, &zero, &d.choppiness));
  TRY(sc_field_num(c, sh, p, "fetch", r_fetch, &big_fetch, &d.fetch_m));
  TRY(sc_field_num(c, sh, p, "gamma", r_gamma, &g33, &d.gamma));
  TRY(sc_field_int(c, sh, p, "seed", 0, 4294967295.0, &def_seed, &seed));
  d.seed = (uint32_t)seed;
  int spec;
  TRY(sc_field_enum(c, sh, p, "spectrum", sc_spectra, 0, &spec));
  d.spectrum = spec ? WL_OCEAN_JONSWAP : WL_OCEAN_PHILLIPS;
  double y, t;
  TRY(sc_field_num(c, sh, p, "y", R_COORD, &zero, &y));
  TRY(sc_field_num(c, sh, p, "time", r_time, &zero, &t));
  static const double zero2[2] = {0, 0};
  double org[2];
  TRY(sc_field_vec(c, sh, p, "origin", 2, R_COORD, 0, zero2, org));
  double half = d.size_m / 2;
  double def_ext[4] = {org[0] - half, org[1] - half, org[0] + half, org[1] + half}, ext[4];
  TRY(sc_field_vec(c, sh, p, "extent", 4, R_COORD, 0, def_ext, ext));
  if (!(ext[2] > ext[0]) || !(ext[3] > ext[1])) {
    sc_path q = sc_key(p, "extent");
    return sc_fail(c, sc_get(sh, "extent"), &q, "expected [xmin,zmin,xmax,zmax] with max > min");
  }
  char msg[200];
  if (wl_ocean_validate(&d, msg, sizeof msg)) return sc_fail(c, sh, p, "%s", msg);
  /* lattice columns inside the extent (a slack of 1e-9 cells keeps exact edges) */
  double dx = d.size_m / (double)n;
  double i0 = ceil((ext[0] - org[0]) / dx - 1e-9), i1 = floor((ext[2] - org[0]) / dx + 1e-9);
  double j0 = ceil((ext[1] - org[1]) / dx - 1e-9), j1 = floor((ext[3] - org[1]) / dx + 1e-9);
  if (i1 - i0 < 1 || j1 - j0 < 1) {
    sc_path q = sc_key(p, "extent");
    return sc_fail(c, sc_get(sh, "extent"), &q,
                   "narrower than one grid cell (%g m) between lattice points", dx);
  }
  if ((i1 - i0 + 1) * (j1 - j0 + 1) > (double)WL_SCENE_MAX_VERTS ||
      2 * (i1 - i0) * (j1 - j0) > (double)WL_SCENE_MAX_TRIS)
    return sc_fail(c, sh, p, "the extent needs %.0f x %.0f vertices: too many", i1 - i0 + 1,
                   j1 - j0 + 1);
  size_t nx = (size_t)(i1 - i0) + 1, nz = (size_t)(j1 - j0) + 1;
  if (c->no == c->cap_o) {
    size_t cap = c->cap_o ? 2 * c->cap_o : 4;
    wl_scene_ocean *o = realloc(c->oceans, cap * sizeof *o);
    if (!o) return sc_nomem(c);
    c->oceans = o, c->cap_o = cap;
  }
  TRY(sc_reserve(c, sh, p, nx * nz, 2 * (nx - 1) * (nz - 1)));
  wl_scene_ocean *so = &c->oceans[c->no++];
  memset(so, 0, sizeof *so);
  so->desc = d, so->y_m = y, so->time_s = t;
  memcpy(so->origin_m, org, sizeof org);
  memcpy(so->extent_m, ext, sizeof ext);
  so->first_i = (int64_t)i0, so->first_j = (int64_t)j0, so->nx = nx, so->nz = nz;
  so->first_vert = c->nv, so->first_tri = c->nt, so->num_tris = 2 * (nx - 1) * (nz - 1);
  wl_u32 base = (wl_u32)c->nv;
  static const double up[3] = {0, 1, 0};
  for (size_t j = 0; j < nz; ++j)
    for (size_t i = 0; i < nx; ++i) {
      double pos[3] = {wl_scene_ocean_coord(so, 0, i), y, wl_scene_ocean_coord(so, 1, j)};
      sc_uv(c, sc_vert(c, pos, up), pos[0], pos[2]); /* uv: world x, z at rest */
    }
  for (size_t j = 0; j + 1 < nz; ++j)
    for (size_t i = 0; i + 1 < nx; ++i) {
      wl_u32 v00 = base + (wl_u32)(j * nx + i), v10 = v00 + 1;
      wl_u32 v01 = v00 + (wl_u32)nx, v11 = v01 + 1;
      sc_tri(c, v00, v01, v10, mat);
      sc_tri(c, v10, v01, v11, mat);
    }
  return 0;
}

static const char *const sc_shape_types[] = {"quad", "box", "sphere", "triangles", "mesh",
                                             "grid", "ocean", NULL};

static int sc_shape(sc_ctx *c, const cJSON *sh, const sc_path *p) {
  static const char *const k_quad[] = {"type", "material", "name", "medium_inside", "medium_outside", "corners", NULL};
  static const char *const k_box[] = {"type", "material", "name", "medium_inside", "medium_outside", "min", "max", "inward", NULL};
  static const char *const k_sphere[] = {"type",   "material",     "name", "medium_inside", "medium_outside", "center",
                                         "radius", "subdivisions", "inward", NULL};
  static const char *const k_tris[] = {"type",    "material", "name", "medium_inside", "medium_outside", "vertices",
                                       "indices", "normals",  NULL};
  static const char *const k_mesh[] = {"type",  "material",   "name", "medium_inside", "medium_outside", "file", "translate",
                                       "scale", "rotate_deg", NULL};
  static const char *const k_grid[] = {"type", "material", "name", "medium_inside", "medium_outside", "resolution",
                                       "min",  "max",      "y",    "waves", NULL};
  static const char *const k_ocean[] = {
      "type",       "material", "name",  "medium_inside", "medium_outside", "resolution", "size", "wind_speed", "wind_dir",
      "a",          "rms_height", "l",   "depth",      "choppiness", "time", "seed",
      "spectrum",   "fetch",    "gamma", "extent",     "origin", "y",  NULL};
  static const char *const *const keys[] = {k_quad, k_box,  k_sphere, k_tris,
                                            k_mesh, k_grid, k_ocean};
  typedef int (*builder)(sc_ctx *, const cJSON *, const sc_path *, wl_u32);
  static const builder build[] = {sc_quad, sc_box,  sc_sphere, sc_triangles,
                                  sc_mesh, sc_grid, sc_ocean};
  if (!cJSON_IsObject(sh)) return sc_fail(c, sh, p, "expected an object");
  int type;
  const char *mat_name, *name;
  TRY(sc_field_enum(c, sh, p, "type", sc_shape_types, -1, &type));
  TRY(sc_keys(c, sh, p, keys[type]));
  TRY(sc_field_str(c, sh, p, "name", 1, WL_SCENE_NAME_MAX - 1, "", &name));
  TRY(sc_field_str(c, sh, p, "material", 1, WL_SCENE_NAME_MAX - 1, NULL, &mat_name));
  size_t mat = 0;
  while (mat < c->nm && strcmp(c->mat_names[mat], mat_name)) ++mat;
  if (mat == c->nm) {
    sc_path q = sc_key(p, "material");
    return sc_fail(c, sc_get(sh, "material"), &q, "unknown material '%s'", mat_name);
  }
  if (c->nmed > 1 && c->mats[mat].type == WL_MAT_EMITTER && !sc_get(sh, "medium_outside"))
    return sc_missing(c, sh, p, "medium_outside",
                      "the medium this emitter shines into, since the scene has media; "
                      "\"vacuum\" if none");
  if (sc_get(sh, "medium_inside") || sc_get(sh, "medium_outside")) {
    wl_u32 in, out;
    TRY(sc_field_medium(c, sh, p, "medium_inside", 0, &in));
    TRY(sc_field_medium(c, sh, p, "medium_outside", 0, &out));
    TRY(sc_material_interface(c, mat, in, out, &mat));
  }
  return build[type](c, sh, p, (wl_u32)mat);
}

/* Triangles a shape will add, from its JSON alone; 0 when unknown (meshes, invalid input). */
static size_t sc_shape_tris_hint(const cJSON *sh) {
  const cJSON *type = sc_get(sh, "type");
  if (!cJSON_IsString(type)) return 0;
  const char *t = type->valuestring;
  if (!strcmp(t, "quad")) return 2;
  if (!strcmp(t, "box")) return 12;
  if (!strcmp(t, "sphere")) {
    const cJSON *sub = sc_get(sh, "subdivisions");
    double d = sub ? (cJSON_IsNumber(sub) ? sub->valuedouble : -1) : 3;
    return d >= 0 && d <= 7 && d == floor(d) ? (size_t)20 << (2 * (int)d) : 0;
  }
  if (!strcmp(t, "triangles")) {
    const cJSON *ind = sc_get(sh, "indices");
    return cJSON_IsArray(ind) ? (size_t)cJSON_GetArraySize(ind) : 0;
  }
  if (!strcmp(t, "grid")) {
    const cJSON *res = sc_get(sh, "resolution");
    double n[2] = {0, 0};
    if (cJSON_IsNumber(res)) n[0] = n[1] = res->valuedouble;
    if (cJSON_IsArray(res) && cJSON_GetArraySize(res) == 2)
      for (int k = 0; k < 2; ++k) {
        const cJSON *e = cJSON_GetArrayItem(res, k);
        n[k] = cJSON_IsNumber(e) ? e->valuedouble : 0;
      }
    for (int k = 0; k < 2; ++k)
      if (!(n[k] >= 2 && n[k] <= WL_SCENE_MAX_GRID && n[k] == floor(n[k]))) return 0;
    return 2 * ((size_t)n[0] - 1) * ((size_t)n[1] - 1);
  }
  return 0; /* ocean: checked against the limits in sc_ocean before allocating */
}

static int sc_shapes(sc_ctx *c, const cJSON *root) {
  sc_path r = sc_root(), p = sc_key(&r, "shapes");
  const cJSON *arr = sc_get(root, "shapes");
  if (!arr) return sc_missing(c, root, &r, "shapes", "an array of shape objects");
  if (!cJSON_IsArray(arr) || !arr->child)
    return sc_fail(c, arr, &p, "expected an array of at least 1 shape object");
  size_t i = 0, total = 0;
  /* refuse an oversized scene before allocating any of it */
  for (const cJSON *sh = arr->child; sh; sh = sh->next, ++i) {
    total += sc_shape_tris_hint(sh);
    if (total > WL_SCENE_MAX_TRIS) {
      sc_path q = sc_idx(&p, i);
      return sc_fail(c, sh, &q, "the scene would have more than %u triangles",
                     (unsigned)WL_SCENE_MAX_TRIS);
    }
  }
  i = 0;
  for (const cJSON *sh = arr->child; sh; sh = sh->next, ++i) {
    sc_path q = sc_idx(&p, i);
    TRY(sc_shape(c, sh, &q));
  }
  return 0;
}

/* Drops zero-area and non-finite triangles, then vertices no triangle uses (order kept),
 * computes the bounds and appends one area light per emissive triangle. */
static int sc_finish_geometry(sc_ctx *c, const cJSON *root, wl_scene *s) {
  size_t kept = 0, oi = 0;
  for (size_t t = 0; t < c->nt; ++t) {
    while (oi < c->no && c->oceans[oi].first_tri == t) c->oceans[oi++].first_tri = kept;
    double n[3];
    sc_tri_cross(c, &c->tris[t], n);
    double a2 = v3_len(n);
    if (!(a2 > 0) || !isfinite(a2)) {
      ++s->num_degenerate;
      continue;
    }
    c->tris[kept++] = c->tris[t];
  }
  c->nt = kept;
  if (!kept) {
    sc_path r = sc_root(), p = sc_key(&r, "shapes");
    return sc_fail(c, sc_get(root, "shapes"), &p, "no triangle with a nonzero area (%zu dropped)",
                   s->num_degenerate);
  }
  wl_u32 *remap = malloc((c->nv ? c->nv : 1) * sizeof *remap);
  if (!remap) return sc_nomem(c);
  memset(remap, 0, c->nv * sizeof *remap);
  for (size_t t = 0; t < c->nt; ++t)
    remap[c->tris[t].v0] = remap[c->tris[t].v1] = remap[c->tris[t].v2] = 1;
  size_t nv = 0;
  for (size_t v = 0; v < c->nv; ++v) {
    if (!remap[v]) continue;
    remap[v] = (wl_u32)nv;
    c->pos[nv] = c->pos[v], c->nrm[nv] = c->nrm[v], c->uv[nv] = c->uv[v];
    ++nv;
  }
  for (size_t t = 0; t < c->nt; ++t) {
    wl_tri *tr = &c->tris[t];
    tr->v0 = remap[tr->v0], tr->v1 = remap[tr->v1], tr->v2 = remap[tr->v2];
  }
  /* oceans keep contiguous, complete ranges (their flat cells are never degenerate) */
  for (size_t o = 0; o < c->no; ++o) {
    wl_scene_ocean *so = &c->oceans[o];
    size_t nvo = so->nx * so->nz, first = remap[so->first_vert];
    int ok = so->first_tri + so->num_tris <= kept;
    for (size_t k = 0; ok && k < nvo; ++k) ok = remap[so->first_vert + k] == first + k;
    for (size_t k = 0; ok && k < so->num_tris; ++k) {
      const wl_tri *tr = &c->tris[so->first_tri + k];
      ok = tr->v0 >= first && tr->v0 < first + nvo;
    }
    if (!ok) {
      free(remap);
      sc_path r = sc_root(), p = sc_key(&r, "shapes");
      return sc_fail(c, sc_get(root, "shapes"), &p,
                     "ocean %zu: degenerate cells (grid spacing too small for float)", o);
    }
    so->first_vert = first;
  }
  free(remap);
  c->nv = nv;
  for (int a = 0; a < 3; ++a) s->bounds_min[a] = INFINITY, s->bounds_max[a] = -INFINITY;
  for (size_t v = 0; v < c->nv; ++v)
    for (int a = 0; a < 3; ++a) {
      if (c->pos[v].s[a] < s->bounds_min[a]) s->bounds_min[a] = c->pos[v].s[a];
      if (c->pos[v].s[a] > s->bounds_max[a]) s->bounds_max[a] = c->pos[v].s[a];
    }

  size_t n_area = 0;
  for (size_t t = 0; t < c->nt; ++t) {
    const wl_material *m = &c->mats[c->tris[t].mat];
    if (m->type == WL_MAT_EMITTER &&
        (m->emission.s[0] > 0 || m->emission.s[1] > 0 || m->emission.s[2] > 0))
      ++n_area;
  }
  if (n_area > WL_SCENE_MAX_TRIS) return sc_nomem(c); /* cannot happen: tris are capped */
  c->cap_l = n_area + WL_SCENE_MAX_LIGHTS;
  c->lights = calloc(c->cap_l, sizeof *c->lights);
  if (!c->lights) return sc_nomem(c);
  for (size_t t = 0; t < c->nt; ++t) {
    const wl_tri *tr = &c->tris[t];
    const wl_material *m = &c->mats[tr->mat];
    if (!(m->type == WL_MAT_EMITTER &&
          (m->emission.s[0] > 0 || m->emission.s[1] > 0 || m->emission.s[2] > 0)))
      continue;
    double p0[3], p1[3], p2[3], e1[3], e2[3], n[3];
    sc_load_pos(c, tr->v0, p0);
    sc_load_pos(c, tr->v1, p1);
    sc_load_pos(c, tr->v2, p2);
    v3_sub(p1, p0, e1);
    v3_sub(p2, p0, e2);
    v3_cross(e1, e2, n);
    double area = 0.5 * v3_len(n);
    v3_normalize(n);
    double rad[3] = {m->emission.s[0], m->emission.s[1], m->emission.s[2]};
    wl_light *l = &c->lights[c->nl++];
    l->p0 = f4(p0, 0), l->e1 = f4(e1, 0), l->e2 = f4(e2, 0), l->n_area = f4(n, area);
    l->radiance = f4(rad, 0);
    l->type = WL_LIGHT_AREA, l->prim = (wl_u32)t;
    l->medium = m->medium_out == WL_MEDIUM_KEEP ? 0u : m->medium_out;
    l->power = (float)(mean3(rad) * SC_PI * area);
  }
  return 0;
}

static int sc_lights(sc_ctx *c, const cJSON *root, const wl_scene *s) {
  static const char *const types[] = {"sun", "point", NULL};
  static const char *const k_sun[] = {"type",         "name",        "direction",
                                      "elevation_deg", "azimuth_deg", "irradiance",
                                      "angular_radius_deg", NULL};
  static const char *const k_point[] = {"type", "name", "position", "intensity", "medium", NULL};
  static const double zero = 0, sun_radius_def = 0.27;
  sc_path r = sc_root(), p = sc_key(&r, "lights");
  const cJSON *arr = sc_get(root, "lights");
  if (!arr) return 0;
  if (!cJSON_IsArray(arr) || cJSON_GetArraySize(arr) > WL_SCENE_MAX_LIGHTS)
    return sc_fail(c, arr, &p, "expected an array of at most %d light objects",
                   WL_SCENE_MAX_LIGHTS);
  double diag[3];
  for (int a = 0; a < 3; ++a) diag[a] = (double)s->bounds_max[a] - s->bounds_min[a];
  double big_r = 0.5 * v3_len(diag);
  size_t i = 0;
  for (const cJSON *it = arr->child; it; it = it->next, ++i) {
    sc_path q = sc_idx(&p, i);
    const char *name;
    int type;
    if (!cJSON_IsObject(it)) return sc_fail(c, it, &q, "expected an object");
    TRY(sc_field_enum(c, it, &q, "type", types, -1, &type));
    TRY(sc_keys(c, it, &q, type ? k_point : k_sun));
    TRY(sc_field_str(c, it, &q, "name", 1, WL_SCENE_NAME_MAX - 1, "", &name));
    wl_light *l = &c->lights[c->nl++];
    memset(l, 0, sizeof *l);
    if (type == 0) {
      double d[3], e[3], el, az, rdeg;
      const cJSON *dir = sc_get(it, "direction");
      int has_angles = sc_get(it, "elevation_deg") || sc_get(it, "azimuth_deg");
      if (dir && has_angles)
        return sc_fail(c, it, &q, "give either direction or elevation_deg/azimuth_deg, not both");
      if (dir) {
        sc_path dq = sc_key(&q, "direction");
        TRY(sc_numbers(c, dir, &dq, 3, R_COORD, 0, d));
        if (!v3_normalize(d)) return sc_fail(c, dir, &dq, "expected a nonzero vector");
      } else if (has_angles) {
        TRY(sc_field_num(c, it, &q, "elevation_deg", R_ELEVATION, NULL, &el));
        TRY(sc_field_num(c, it, &q, "azimuth_deg", R_ANGLE, &zero, &az));
        el *= SC_PI / 180, az *= SC_PI / 180;
        d[0] = cos(el) * cos(az), d[1] = sin(el), d[2] = cos(el) * sin(az);
      } else {
        return sc_missing(c, it, &q, "direction",
                          "3 numbers towards the sun, or elevation_deg/azimuth_deg");
      }
      TRY(sc_field_vec(c, it, &q, "irradiance", 3, R_RADIANCE, 1, NULL, e));
      TRY(sc_field_num(c, it, &q, "angular_radius_deg", R_SUN_RADIUS, &sun_radius_def, &rdeg));
      double rr = rdeg * SC_PI / 180, half = sin(0.5 * rr);
      double omega = 4 * SC_PI * half * half; /* = 2 pi (1 - cos r), without cancellation */
      double rad[3] = {e[0], e[1], e[2]};
      if (rr > 0)
        for (int a = 0; a < 3; ++a) rad[a] = e[a] / omega;
      l->type = WL_LIGHT_SUN;
      l->p0 = f4(d, cos(rr));
      l->n_area.s[3] = (float)omega;
      l->radiance = f4(rad, 0);
      l->power = (float)(mean3(e) * SC_PI * big_r * big_r);
    } else {
      double pos[3], in[3];
      TRY(sc_field_vec(c, it, &q, "position", 3, R_COORD, 0, NULL, pos));
      TRY(sc_field_vec(c, it, &q, "intensity", 3, R_RADIANCE, 1, NULL, in));
      TRY(sc_field_medium(c, it, &q, "medium", 0, &l->medium));
      l->type = WL_LIGHT_POINT;
      l->p0 = f4(pos, 0);
      l->radiance = f4(in, 0);
      l->power = (float)(4 * SC_PI * mean3(in));
    }
  }
  return 0;
}

/* ---------------------------------------------------------------- overrides */

static int sc_set_fail(sc_ctx *c, int idx, const char *fmt, ...) {
  char reason[400];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(reason, sizeof reason, fmt, ap);
  va_end(ap);
  if (c->err && c->errn) snprintf(c->err, c->errn, "--set %s: %s", c->set_text[idx], reason);
  return WL_ERR_SCENE;
}

/* Scans JSON text: deepest [ / { nesting (brackets inside strings ignored); optionally how many
 * brackets are still open at the end and whether it ends inside a string (truncated text). */
static int sc_scan(const char *s, int *open, int *in_string) {
  int d = 0, maxd = 0, in_str = 0;
  for (; *s; ++s) {
    if (in_str) {
      if (*s == '\\' && s[1])
        ++s;
      else if (*s == '"')
        in_str = 0;
    } else if (*s == '"') {
      in_str = 1;
    } else if (*s == '[' || *s == '{') {
      if (++d > maxd) maxd = d;
    } else if ((*s == ']' || *s == '}') && d > 0) {
      --d;
    }
  }
  if (open) *open = d;
  if (in_string) *in_string = in_str;
  return maxd;
}

static int sc_tree_depth(const cJSON *j, int limit) {
  if (!(cJSON_IsArray(j) || cJSON_IsObject(j))) return 0;
  int best = 0;
  if (limit <= 0) return 1;
  for (const cJSON *ch = j->child; ch && best < limit; ch = ch->next) {
    int d = sc_tree_depth(ch, limit - 1);
    if (d > best) best = d;
  }
  return best + 1;
}

typedef struct {
  int kind; /* 0 key, 1 index, 2 element by "name" */
  char text[WL_SCENE_NAME_MAX * 2];
  long index;
  size_t end; /* offset in the path just after this segment */
} sc_seg;

#define SC_MAX_SEGS WL_SCENE_MAX_DEPTH

static int sc_parse_set_path(sc_ctx *c, int idx, const char *path, size_t len, sc_seg *segs,
                             int *nseg) {
  size_t i = 0;
  int n = 0;
  while (i < len) {
    if (n == SC_MAX_SEGS) return sc_set_fail(c, idx, "path has more than %d parts", SC_MAX_SEGS);
    sc_seg *s = &segs[n];
    if (path[i] == '[') {
      if (n == 0) return sc_set_fail(c, idx, "bad path: it must start with a key");
      size_t j = i + 1;
      while (j < len && path[j] != ']') ++j;
      size_t k = j - i - 1;
      if (j == len || k == 0 || k >= sizeof s->text)
        return sc_set_fail(c, idx, "bad path: expected [N] or [name] after '%.*s'", (int)i, path);
      memcpy(s->text, path + i + 1, k);
      s->text[k] = '\0';
      s->kind = 2;
      if (strspn(s->text, "0123456789") == k) {
        s->kind = 1;
        s->index = k > 9 ? -1 : strtol(s->text, NULL, 10);
      }
      i = j + 1;
    } else {
      if (n > 0) {
        if (path[i] != '.')
          return sc_set_fail(c, idx, "bad path: expected '.' or '[' after '%.*s'", (int)i, path);
        ++i;
      }
      size_t j = i;
      while (j < len && path[j] != '.' && path[j] != '[' && path[j] != ']') ++j;
      size_t k = j - i;
      if (k == 0 || k >= sizeof s->text)
        return sc_set_fail(c, idx, "bad path: empty or overlong key after '%.*s'", (int)i, path);
      memcpy(s->text, path + i, k);
      s->text[k] = '\0';
      s->kind = 0;
      i = j;
    }
    s->end = i;
    ++n;
  }
  if (n == 0) return sc_set_fail(c, idx, "empty path (expected path=value)");
  *nseg = n;
  return 0;
}

/* Forgets earlier overrides whose node is about to be deleted with old. */
static void sc_forget_sets(sc_ctx *c, int idx, const cJSON *old) {
  for (int j = 0; j < idx; ++j)
    if (sc_contains(old, c->set_node[j])) c->set_node[j] = NULL;
}

/* Applies override idx ("a.b[2].c=value") to root and records the node it inserted. */
static int sc_apply_set(sc_ctx *c, cJSON *root, int idx) {
  const char *text = c->set_text[idx];
  const char *eq = text ? strchr(text, '=') : NULL;
  if (!eq) return sc_set_fail(c, idx, "expected path=value");
  size_t plen = (size_t)(eq - text);
  const char *value = eq + 1;
  sc_seg segs[SC_MAX_SEGS];
  int nseg = 0;
  TRY(sc_parse_set_path(c, idx, text, plen, segs, &nseg));
  if (sc_scan(value, NULL, NULL) > WL_SCENE_MAX_DEPTH)
    return sc_set_fail(c, idx, "value nested deeper than %d levels", WL_SCENE_MAX_DEPTH);
  cJSON *val = cJSON_ParseWithOpts(value, NULL, 1);
  if (!val) val = cJSON_CreateString(value);
  if (!val) return sc_nomem(c);

  cJSON *cur = root, *created = NULL;
  cJSON_bool attached = 0;
  for (int si = 0; si < nseg; ++si) {
    const sc_seg *s = &segs[si];
    int last = si == nseg - 1;
    int here = (int)s->end; /* "x", "materials[water]": the path so far */
    cJSON *ch = NULL;
    if (s->kind == 0) {
      ch = cJSON_GetObjectItemCaseSensitive(cur, s->text);
      if (last) {
        if (ch) sc_forget_sets(c, idx, ch);
        attached = ch ? cJSON_ReplaceItemInObjectCaseSensitive(cur, s->text, val)
                      : cJSON_AddItemToObject(cur, s->text, val);
        break;
      }
      if (!ch) { /* create the missing container: an array before [N], else an object */
        if (segs[si + 1].kind == 2) {
          cJSON_Delete(val);
          return sc_set_fail(c, idx, "%.*s is not an array", here, text);
        }
        ch = segs[si + 1].kind == 1 ? cJSON_CreateArray() : cJSON_CreateObject();
        if (!ch || !cJSON_AddItemToObject(cur, s->text, ch)) {
          cJSON_Delete(ch);
          cJSON_Delete(val);
          return sc_nomem(c);
        }
        if (!created) created = ch;
      }
    } else {
      int size = cJSON_GetArraySize(cur);
      if (s->kind == 1) {
        ch = s->index >= 0 && s->index < size ? cJSON_GetArrayItem(cur, (int)s->index) : NULL;
      } else {
        for (cJSON *e = cur->child; e && !ch; e = e->next) {
          const cJSON *nm = cJSON_GetObjectItemCaseSensitive(e, "name");
          if (cJSON_IsString(nm) && !strcmp(nm->valuestring, s->text)) ch = e;
        }
      }
      if (last && !ch && s->kind == 1 && s->index == size) { /* [size] appends */
        attached = cJSON_AddItemToArray(cur, val);
        break;
      }
      if (!ch) {
        cJSON_Delete(val);
        if (s->kind == 1)
          return sc_set_fail(c, idx, "%.*s: index out of range (array length %d)", here, text, size);
        return sc_set_fail(c, idx, "%.*s: no element named '%s'", here, text, s->text);
      }
      if (last) {
        sc_forget_sets(c, idx, ch);
        attached = cJSON_ReplaceItemViaPointer(cur, ch, val);
        break;
      }
    }
    if (segs[si + 1].kind == 0 && !cJSON_IsObject(ch)) {
      cJSON_Delete(val);
      return sc_set_fail(c, idx, "%.*s is not an object", here, text);
    }
    if (segs[si + 1].kind != 0 && !cJSON_IsArray(ch)) {
      cJSON_Delete(val);
      return sc_set_fail(c, idx, "%.*s is not an array", here, text);
    }
    cur = ch;
  }
  if (!attached) { /* only an allocation failure inside cJSON gets here */
    cJSON_Delete(val);
    return sc_nomem(c);
  }
  c->set_node[idx] = created ? created : val;
  return 0;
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
  free(c->mats);
  free(c->mat_names);
  free(c->set_node);
  free(c->oceans);
  free(c->media);
  free(c->med_names);
  c->oceans = NULL, c->media = NULL, c->med_names = NULL;
  c->pos = c->nrm = NULL, c->tris = NULL, c->lights = NULL, c->mats = NULL;
  c->mat_names = NULL, c->set_node = NULL;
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
  static const double zero3[3] = {0, 0, 0};
  sc_path r = sc_root();
  if (c->nsets > SC_MAX_SETS)
    return sc_fail(c, NULL, NULL, "more than %d --set overrides", SC_MAX_SETS);
  if (c->nsets > 0) {
    c->set_node = calloc((size_t)c->nsets, sizeof *c->set_node);
    if (!c->set_node) return sc_nomem(c);
  }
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
  double bg[3];
  const cJSON *bgj = sc_get(root, "background");
  s->env_map = 0, s->env_tex = 0;
  if (bgj && cJSON_IsObject(bgj)) { /* an environment image: lat-long radiance */
    static const char *const k_env[] = {"file", "scale", "rotation_deg", NULL};
    sc_path q = sc_key(&r, "background");
    TRY(sc_keys(c, bgj, &q, k_env));
    double scale[3], rot;
    static const double one3[3] = {1, 1, 1}, zero = 0;
    TRY(sc_field_vec(c, bgj, &q, "scale", 3, R_RADIANCE, 1, one3, scale));
    TRY(sc_field_num(c, bgj, &q, "rotation_deg", R_ANGLE, &zero, &rot));
    /* reuse the image-texture parser: {"texture": "image", "file": ..., "wrap": "repeat"} */
    cJSON *t = cJSON_CreateObject();
    if (!t) return sc_nomem(c);
    const cJSON *file = sc_get(bgj, "file");
    /* u (longitude) wraps around, v must not: clamp, so the poles never blend with each
       other (the seam at u = 0 then holds the edge texels) */
    if (!cJSON_AddStringToObject(t, "texture", "image") ||
        !cJSON_AddStringToObject(t, "wrap", "clamp") ||
        (file && !cJSON_AddItemToObject(t, "file", cJSON_Duplicate(file, 1)))) {
      cJSON_Delete(t);
      return sc_nomem(c);
    }
    double mean[3];
    int rc = sc_texture(c, t, &q, &s->env_tex, mean);
    cJSON_Delete(t);
    if (rc) return rc;
    c->texs[s->env_tex].uv_xform.s[2] = (float)(rot / 360.0); /* longitude offset */
    s->env_map = 1;
    for (int a = 0; a < 3; ++a) s->background[a] = (float)scale[a];
  } else {
    TRY(sc_field_vec(c, root, &r, "background", 3, R_RADIANCE, 1, zero3, bg));
    for (int a = 0; a < 3; ++a) s->background[a] = (float)bg[a];
  }
  TRY(sc_media(c, root));
  {
    sc_path cq = sc_key(&r, "camera");
    TRY(sc_field_medium(c, sc_get(root, "camera"), &cq, "medium", 0, &s->camera_medium));
  }
  TRY(sc_materials(c, root));
  TRY(sc_shapes(c, root));
  if (s->integrator_type == WL_INTEGRATOR_SPPM) {
    int med = s->camera_medium != 0;
    for (size_t i = 0; i < c->nm; ++i) med |= c->mats[i].medium_in != WL_MEDIUM_KEEP;
    if (med) {
      sc_path q = sc_key(&r, "integrator");
      q = sc_key(&q, "type");
      const cJSON *in = sc_get(root, "integrator");
      return sc_fail(c, in ? sc_get(in, "type") : NULL, &q,
                     "sppm does not render participating media (use pm or pt)");
    }
  }
  TRY(sc_finish_geometry(c, root, s));
  TRY(sc_lights(c, root, s));
  return 0;
}

/* The common path of both loaders: text -> scene. */
static int sc_load(const char *text, const char *name, const char *base_dir, const char *path,
                   const char *const *sets, int nsets, wl_scene *out, char *err, size_t errn) {
  sc_ctx c;
  memset(&c, 0, sizeof c);
  c.name = name, c.base_dir = base_dir, c.err = err, c.errn = errn;
  c.set_text = sets, c.nsets = sets ? (nsets > 0 ? nsets : 0) : 0;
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
  s.lights = c.lights, s.num_lights = c.nl;
  s.oceans = c.oceans, s.num_oceans = c.no;
  s.media = c.media, s.medium_names = c.med_names, s.num_media = c.nmed;
  s.num_normals_repaired = c.nrm_repaired;
  free(c.set_node);
  *out = s;
  return 0;
}

int wl_scene_load_string(const char *json, const char *name, const char *base_dir,
                         const char *const *sets, int nsets, wl_scene *out, char *err,
                         size_t errn) {
  if (out) memset(out, 0, sizeof *out);
  if (!name) name = "<string>";
  if (!json || !out) {
    if (err && errn) snprintf(err, errn, "%s: no scene text", name);
    return WL_ERR_SCENE;
  }
  return sc_load(json, name, base_dir ? base_dir : ".", name, sets, nsets, out, err, errn);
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
  int rc = sc_read_file(path, name, &text, err, errn);
  if (rc) return rc;
  rc = sc_load(text, name, dir, path, sets, nsets, out, err, errn);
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
  free(s->oceans);
  free(s->media);
  free(s->medium_names);
  memset(s, 0, sizeof *s);
}
