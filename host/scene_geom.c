/* scene_geom.c: the one indexed triangle list every shape is flattened into, its final
 * clean-up, and the owner of "the geometry changed".
 *
 * Shapes append through sc_reserve (limits, growth) then sc_vert/sc_uv/sc_tri. After the
 * shapes, sc_finish_geometry drops degenerate triangles and unused vertices and computes
 * the bounds. Whoever moves vertices afterwards (scene_ocean.c) calls
 * wl_scene_geometry_changed, which recomputes what depends on the positions.
 */
#include "scene_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The capacity after growing cap for need entries: 1.5 times, at least need and 1024. */
static size_t sc_grow(size_t cap, size_t need) {
  size_t n = cap + cap / 2;
  if (n < need) n = need;
  return n < 1024 ? 1024 : n;
}

/* Makes room for add_v vertices and add_t triangles; refuses scenes over the limits. */
int sc_reserve(sc_ctx *c, const cJSON *shape, const sc_path *p, size_t add_v,
               size_t add_t) {
  if (add_t > WL_SCENE_MAX_TRIS || c->nt + add_t > WL_SCENE_MAX_TRIS)
    return sc_fail(c, shape, p, "the scene would have more than %u triangles",
                   (unsigned)WL_SCENE_MAX_TRIS);
  if (add_v > WL_SCENE_MAX_VERTS || c->nv + add_v > WL_SCENE_MAX_VERTS)
    return sc_fail(c, shape, p, "the scene would have more than %u vertices",
                   (unsigned)WL_SCENE_MAX_VERTS);
  if (c->nv + add_v > c->cap_v) {
    size_t cap = sc_grow(c->cap_v, c->nv + add_v);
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
    size_t cap = sc_grow(c->cap_t, c->nt + add_t);
    if (cap > SIZE_MAX / sizeof(wl_tri)) return sc_nomem(c);
    wl_tri *t = realloc(c->tris, cap * sizeof *t);
    if (!t) return sc_nomem(c);
    c->tris = t;
    c->cap_t = cap;
  }
  return 0;
}

/* Appends a vertex (room reserved); n is normalized here. */
wl_u32 sc_vert(sc_ctx *c, const double p[3], const double n[3]) {
  double u[3] = {n[0], n[1], n[2]};
  if (!wl_v3_normalize(u)) u[0] = 0, u[1] = 1, u[2] = 0; /* only reached by degenerate input */
  c->pos[c->nv] = sc_f4(p, 0);
  c->nrm[c->nv] = sc_f4(u, 0);
  c->uv[c->nv].s[0] = 0.0f, c->uv[c->nv].s[1] = 0.0f;
  return (wl_u32)c->nv++;
}

/* Sets the texture coordinates of vertex v (docs/scenes.md lists each shape's). */
void sc_uv(sc_ctx *c, wl_u32 v, double u, double w) {
  c->uv[v].s[0] = (float)u, c->uv[v].s[1] = (float)w;
}

void sc_tri(sc_ctx *c, wl_u32 a, wl_u32 b, wl_u32 d, wl_u32 mat) {
  wl_tri *t = &c->tris[c->nt++];
  t->v0 = a, t->v1 = b, t->v2 = d, t->mat = mat;
}

static void sc_load_pos(const sc_ctx *c, wl_u32 i, double o[3]) {
  o[0] = c->pos[i].s[0], o[1] = c->pos[i].s[1], o[2] = c->pos[i].s[2];
}

void sc_tri_edges(const sc_ctx *c, const wl_tri *t, double p0[3], double e1[3], double e2[3],
                  double n[3]) {
  double p1[3], p2[3];
  sc_load_pos(c, t->v0, p0);
  sc_load_pos(c, t->v1, p1);
  sc_load_pos(c, t->v2, p2);
  wl_v3_sub(p1, p0, e1);
  wl_v3_sub(p2, p0, e2);
  wl_v3_cross(e1, e2, n);
}

void sc_tri_cross(const sc_ctx *c, const wl_tri *t, double o[3]) {
  double p0[3], e1[3], e2[3];
  sc_tri_edges(c, t, p0, e1, e2, o);
}

/* Drops zero-area and non-finite triangles, then vertices no triangle uses (order kept),
 * and computes the bounds. An ocean's vertex and triangle ranges stay contiguous (its flat
 * cells are never degenerate); where float rounding makes them so, the scene is refused. */
int sc_finish_geometry(sc_ctx *c, const cJSON *root, wl_scene *s) {
  size_t kept = 0, oi = 0;
  for (size_t t = 0; t < c->nt; ++t) {
    while (oi < c->no && c->oceans[oi].first_tri == t) c->oceans[oi++].first_tri = kept;
    double n[3];
    sc_tri_cross(c, &c->tris[t], n);
    double a2 = wl_v3_len(n);
    if (!(a2 > 0) || !isfinite(a2)) {
      ++s->num_degenerate;
      const wl_material *m = &c->mats[c->tris[t].mat];
      c->deg_emissive += m->type == WL_MAT_EMITTER && (m->emission.s[0] > 0 ||
                                                       m->emission.s[1] > 0 ||
                                                       m->emission.s[2] > 0);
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
  sc_bounds(c->pos, c->nv, s->bounds_min, s->bounds_max);
  return 0;
}

void sc_bounds(const wl_f4 *pos, size_t n, float lo[3], float hi[3]) {
  for (int a = 0; a < 3; ++a) lo[a] = INFINITY, hi[a] = -INFINITY;
  for (size_t v = 0; v < n; ++v)
    for (int a = 0; a < 3; ++a) {
      if (pos[v].s[a] < lo[a]) lo[a] = pos[v].s[a];
      if (pos[v].s[a] > hi[a]) hi[a] = pos[v].s[a];
    }
}

void wl_scene_geometry_changed(wl_scene *s) {
  if (!s) return;
  sc_bounds(s->pos, s->num_verts, s->bounds_min, s->bounds_max);
  sc_sun_powers(s->lights, s->sun_irradiance, s->num_lights, s->bounds_min, s->bounds_max);
}

void wl_scene_bounds_moved(wl_scene *s, const float lo[3], const float hi[3]) {
  if (!s) return;
  for (int a = 0; a < 3; ++a) s->bounds_min[a] = lo[a], s->bounds_max[a] = hi[a];
  sc_sun_powers(s->lights, s->sun_irradiance, s->num_lights, s->bounds_min, s->bounds_max);
}
