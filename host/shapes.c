/* shapes.c: the "shapes" array and the analytic tessellators: quad, box, sphere (an
 * icosphere), triangles, grid (a height field of sine waves). Mesh files are mesh_import.c's,
 * the FFT ocean scene_ocean.c's.
 *
 * Rules: a builder validates its whole object before it appends anything, reserves room with
 * sc_reserve, and gives every vertex its uv (docs/scenes.md lists each shape's). The whole
 * scene's triangle count is estimated from the JSON first, so an oversized scene is refused
 * before anything is allocated.
 */
#include "scene_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SC_MAX_WAVES 64 /* "waves" of a grid */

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
  if (!wl_v3_normalize(n)) return sc_fail(c, arr, &cp, "the quad has zero area");
  TRY(sc_reserve(c, sh, p, 4, 2));
  wl_u32 v[4];
  double eu[3], ew[3], d[3];
  wl_v3_sub(q[1], q[0], eu);
  wl_v3_sub(q[3], q[0], ew);
  wl_v3_normalize(eu);
  wl_v3_normalize(ew);
  for (int k = 0; k < 4; ++k) { /* uv: metres along edges 0-1 and 0-3 from corner 0 */
    v[k] = sc_vert(c, q[k], n);
    wl_v3_sub(q[k], q[0], d);
    sc_uv(c, v[k], wl_v3_dot(d, eu), wl_v3_dot(d, ew));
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
  wl_v3_normalize(o);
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
    wl_v3_normalize(v[i]);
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
    sc_uv(c, vi, 0.5 + atan2(v[i][2], v[i][0]) / (2 * WL_PI),
          acos(fmax(-1.0, fmin(1.0, -v[i][1]))) / WL_PI);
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
    if (!wl_v3_normalize(tmp)) return sc_fail(c, e, &q, "expected a nonzero vector");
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
      wl_v3_sub(pts[idx[1]], pts[idx[0]], e1);
      wl_v3_sub(pts[idx[2]], pts[idx[0]], e2);
      wl_v3_cross(e1, e2, n); /* zero for a degenerate triangle: dropped later */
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
      if (ok) n[k] = (int64_t)d; /* converting an out-of-range double is undefined */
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
      waves[nw].amp = amp, waves[nw].k = 2.0 * WL_PI / len, waves[nw].phase = phase;
      waves[nw].dx = cos(dir * WL_PI / 180.0), waves[nw].dz = sin(dir * WL_PI / 180.0);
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
                                       "scale", "rotate_deg", "file_materials", "skip_nodes", NULL};
  static const char *const k_grid[] = {"type", "material", "name", "medium_inside", "medium_outside", "resolution",
                                       "min",  "max",      "y",    "waves", NULL};
  static const char *const k_ocean[] = {
      "type",       "material", "name",  "medium_inside", "medium_outside", "resolution", "size", "wind_speed", "wind_dir",
      "a",          "rms_height", "l",   "depth",      "choppiness", "time", "seed",
      "spectrum",   "fetch",    "gamma", "extent",     "origin", "y",  "calibration", "foam", "subgrid_roughness", NULL};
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

int sc_shapes(sc_ctx *c, const cJSON *root) {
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
