/* scene_internal.h: what the scene loader's files share; not part of the library's API (that
 * is scene.h). The loader is split by concern:
 *   scene.c            reads the file, runs the overrides, builds the scene in one walk
 *                      (camera, film, integrator, background, media, materials, shapes,
 *                      geometry, lights) and hands the arrays over to wl_scene
 *   scene_read.c       JSON paths, the one-line error messages, the typed field readers
 *   scene_set.c        the "--set path=value" overrides and the JSON nesting limits
 *   scene_materials.c  materials, textures and participating media
 *   scene_geom.c       the triangle-list builder, the geometry's final clean-up, the bounds
 *   shapes.c           the shape list and the analytic tessellators (quad, box, sphere,
 *                      triangles, grid)
 *   mesh_import.c      mesh files through Assimp, with the PLY header pre-check
 *   scene_gltf.c       glTF 2.0 files: a "gltf" shape rewritten into materials, lights,
 *                      camera, film and a mesh shape before the overrides run
 *   gltf_ocean.c       a glTF node marked as an ocean in its extras -> an "ocean" shape
 *   gltf_check.c,      every glTF file checked with cJSON before Assimp sees it
 *   gltf_check_refs.c  (gltf_internal.h, gltf_check.h)
 *   scene_ocean.c      the "ocean" shape's lattice, and moving it to an evaluated sea
 *   lights.c           one area light per emissive triangle, the "lights" array
 *
 * Rules every one of them follows:
 * - A problem with the scene goes through sc_fail(), which writes one line
 *   "<name>: <json path>: <reason>" into the caller's buffer and returns WL_ERR_SCENE (the
 *   prefix is "--set <text>" when an override put the offending node there). Every reader
 *   returns 0 or an error code, and the caller passes it on with TRY(); sc_load frees
 *   whatever was built. Nothing here prints.
 * - Input that loads but is questionable (triangles dropped, normals repaired, no light
 *   left) goes through sc_warn(): the same one-line format, kept in wl_scene.warnings, or,
 *   in strict mode (wl_scene_load_opts.strict), an error like sc_fail's.
 * - Keys are case-sensitive; an unknown or repeated key is an error at every level.
 * - Every number must be finite and inside a stated range (sc_range). The ranges are listed
 *   in docs/scenes.md; keep the two in step.
 * - Geometry is computed in double and stored as float; vertices are appended in shape order
 *   (tests rely on that), normals are unit length, .w is 0. Room is made with sc_reserve()
 *   before sc_vert()/sc_tri() append.
 */
#ifndef WL_SCENE_INTERNAL_H
#define WL_SCENE_INTERNAL_H
#include <cjson/cJSON.h>
#include <stddef.h>
#include <stdint.h>

#include "maths.h"
#include "scene.h"
#include "wl_error.h"

#define SC_COORD_MAX 1e6    /* |coordinate| limit in metres */
#define SC_RADIANCE_MAX 1e9 /* radiance, irradiance, intensity limit */
#define SC_PATH_LEN 256

#define TRY(expr)                                                                            \
  do {                                                                                      \
    int rc_ = (expr);                                                                       \
    if (rc_) return rc_;                                                                    \
  } while (0)

typedef struct {
  char s[SC_PATH_LEN];
} sc_path; /* JSON path for messages: "materials[2].albedo" */

/* The loader's state: where messages go, the overrides, and everything built so far (moved
 * into the wl_scene at the end, or freed by sc_ctx_free). */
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
  double *sun_irr; /* cap_l entries: a sun's mean irradiance, 0 for other lights */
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
  /* warnings (sc_warn): "line\n" each; strict turns the first into an error */
  int strict;
  char *warn;
  size_t warn_len, nwarn;
  size_t deg_emissive; /* of the dropped triangles, those with an emitting material */
} sc_ctx;

/* A closed or open interval a number must lie in. */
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

/* a[0..2] and w as a float4 */
static inline wl_f4 sc_f4(const double a[3], double w) {
  wl_f4 r;
  r.s[0] = (float)a[0], r.s[1] = (float)a[1], r.s[2] = (float)a[2], r.s[3] = (float)w;
  return r;
}

/* ---- scene_read.c: paths, messages, field readers */
sc_path sc_root(void);
sc_path sc_key(const sc_path *p, const char *key);
sc_path sc_idx(const sc_path *p, size_t i);
/* True when node is root or inside root's subtree. */
int sc_contains(const cJSON *root, const cJSON *node);
/* Writes "<prefix>: <path>: <reason>" and returns WL_ERR_SCENE. node (may be NULL) is the
 * JSON value at fault; it picks the "--set ..." prefix when an override put it there. */
int sc_fail(sc_ctx *c, const cJSON *node, const sc_path *p, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* A questionable input that still loads: the sc_fail line is kept as a warning (returns 0),
 * or, when c->strict, it is the error (" (--strict)" appended; returns WL_ERR_SCENE). */
int sc_warn(sc_ctx *c, const cJSON *node, const sc_path *p, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* "<name>: out of memory"; returns WL_ERR_NOMEM. */
int sc_nomem(sc_ctx *c);
const cJSON *sc_get(const cJSON *obj, const char *key);
/* "<path>.<key>: missing (expected <what>)" */
int sc_missing(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
               const char *what);
/* obj must be an object whose keys are all in allowed (NULL-terminated), each at most once. */
int sc_keys(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *const *allowed);
/* One number in r. */
int sc_number(sc_ctx *c, const cJSON *item, const sc_path *p, sc_range r, double *out);
/* n numbers in r as an array, or (scalar_ok) one number used for all n. */
int sc_numbers(sc_ctx *c, const cJSON *item, const sc_path *p, int n, sc_range r,
               int scalar_ok, double *out);
/* An integer in [lo, hi]. */
int sc_integer(sc_ctx *c, const cJSON *item, const sc_path *p, double lo, double hi,
               int64_t *out);
/* Field readers: obj[key], with def used when the key is absent; def == NULL (for enums
 * def < 0) makes the key required. */
int sc_field_num(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key, sc_range r,
                 const double *def, double *out);
int sc_field_vec(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key, int n,
                 sc_range r, int scalar_ok, const double *def, double *out);
int sc_field_int(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key, double lo,
                 double hi, const int64_t *def, int64_t *out);
int sc_field_bool(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key, int def,
                  int *out);
/* A string of min_len..max_len bytes. */
int sc_field_str(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                 size_t min_len, size_t max_len, const char *def, const char **out);
/* One of names (NULL-terminated); *out = its index. */
int sc_field_enum(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                  const char *const *names, int def, int *out);

/* ---- scene_set.c: overrides and nesting */
/* Applies override idx ("a.b[2].c=value") to root and records the node it inserted. */
int sc_apply_set(sc_ctx *c, cJSON *root, int idx);
/* Deepest [ / { nesting of JSON text (brackets inside strings ignored); optionally how many
 * are still open at the end and whether it ends inside a string (truncated text). */
int sc_scan(const char *s, int *open, int *in_string);
/* Nesting depth of a parsed tree, counted up to limit + 1. */
int sc_tree_depth(const cJSON *j, int limit);

/* ---- scene_materials.c */
/* The "media" object: c->media[0] is the vacuum, then the entries in file order. */
int sc_media(sc_ctx *c, const cJSON *root);
/* The medium named by obj[key] (a string; "vacuum" = 0); *out = def when absent. */
int sc_field_medium(sc_ctx *c, const cJSON *obj, const sc_path *p, const char *key,
                    wl_u32 def, wl_u32 *out);
/* The "materials" array (after sc_media). */
int sc_materials(sc_ctx *c, const cJSON *root);
/* A texture object t: appended to c->texs (its image to c->images); *index is its index and
 * mean a representative mean colour. */
int sc_texture(sc_ctx *c, const cJSON *t, const sc_path *p, wl_u32 *index, double mean[3]);
/* The material index for base material mat with the medium interface (in, out): a copy made
 * once per distinct interface. */
int sc_material_interface(sc_ctx *c, size_t mat, wl_u32 in, wl_u32 out, size_t *res);
/* The index of material m (a changed copy of material mat, with its name): an existing
 * identical entry, or m appended. */
int sc_material_variant(sc_ctx *c, size_t mat, const wl_material *m, size_t *res);

/* ---- scene_geom.c: the triangle-list builder */
/* Makes room for add_v vertices and add_t triangles; refuses scenes over the limits. */
int sc_reserve(sc_ctx *c, const cJSON *shape, const sc_path *p, size_t add_v, size_t add_t);
/* Appends a vertex (room reserved) with uv (0, 0); n is normalized here. */
wl_u32 sc_vert(sc_ctx *c, const double p[3], const double n[3]);
/* Sets the texture coordinates of vertex v (docs/scenes.md lists each shape's). */
void sc_uv(sc_ctx *c, wl_u32 v, double u, double w);
/* Appends a triangle (room reserved). */
void sc_tri(sc_ctx *c, wl_u32 a, wl_u32 b, wl_u32 d, wl_u32 mat);
/* Triangle t from the stored (float) positions: corner p0, edges e1 = p1 - p0, e2 = p2 - p0
 * and n = e1 x e2 (twice the area vector). */
void sc_tri_edges(const sc_ctx *c, const wl_tri *t, double p0[3], double e1[3], double e2[3],
                  double n[3]);
/* Twice the area vector of triangle t (sc_tri_edges' n). */
void sc_tri_cross(const sc_ctx *c, const wl_tri *t, double o[3]);
/* Drops zero-area and non-finite triangles, then vertices no triangle uses (order kept),
 * keeps the oceans' ranges, and computes s's bounds. */
int sc_finish_geometry(sc_ctx *c, const cJSON *root, wl_scene *s);
/* Bounds of n positions (+inf/-inf for none). */
void sc_bounds(const wl_f4 *pos, size_t n, float lo[3], float hi[3]);

/* ---- shapes.c, mesh_import.c, scene_ocean.c: one builder per shape type */
int sc_shapes(sc_ctx *c, const cJSON *root);
int sc_mesh(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat);
/* Checks before Assimp sees a mesh file (mesh_import.c): 0, or the reason in why. */
int sc_mesh_precheck(const char *path, char *why, size_t n);

/* ---- scene_gltf.c */
/* Rewrites every "gltf" shape of root into what the loader knows: the file's materials
 * appended to "materials", its punctual lights to "lights", its first camera as "camera" and
 * a "film" when the scene has none, and the shape itself into a "mesh" shape with
 * "file_materials". Runs before anything else reads root. */
int sc_gltf_expand(sc_ctx *c, cJSON *root);
int sc_ocean(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat);
/* The ocean fields of sh (sc_ocean_keys, NULL-terminated; no key check here) validated into
 * so, its lattice (first_i, first_j, nx, nz) included; nothing is appended. */
extern const char *const sc_ocean_keys[];
int sc_ocean_params(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_scene_ocean *so);

/* ---- lights.c */
/* One WL_LIGHT_AREA per emissive triangle, after sc_finish_geometry; makes room for the
 * "lights" array too. */
int sc_area_lights(sc_ctx *c);
/* The "lights" array (suns and point lights), after sc_area_lights and the bounds. */
int sc_lights(sc_ctx *c, const cJSON *root, const wl_scene *s);
/* A sun's direction from obj: "direction", "elevation_deg"/"azimuth_deg" or
 * "solar_position" (exactly one form), unit, into d. */
int sc_sun_direction(sc_ctx *c, const cJSON *obj, const sc_path *p, double d[3]);
/* Appends a sun towards unit d with irradiance e (W/m^2 facing it) and angular radius rdeg
 * (room made by sc_area_lights); its power follows s's bounds. */
void sc_sun_light(sc_ctx *c, const double d[3], const double e[3], double rdeg,
                  const wl_scene *s);

/* ---- scene_sky.c */
/* The "background": constant, environment image or sky (s->background, env_*, sky, env). */
int sc_background(sc_ctx *c, const cJSON *root, wl_scene *s);
/* After sc_lights: the sky's sun, then the WL_LIGHT_ENV when the environment is sampled. */
int sc_sky_lights(sc_ctx *c, wl_scene *s);
/* Sets the power of every sun among lights[0..n) from sun_irradiance (NULL: no change) and
 * the bounds [lo, hi]. */
void sc_sun_powers(wl_light *lights, const double *sun_irradiance, size_t n, const float lo[3],
                   const float hi[3]);

#endif
