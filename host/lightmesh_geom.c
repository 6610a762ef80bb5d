/* lightmesh_geom.c: the light mesh's geometry from the scene, once a renderer (host side of
 * host/lightmesh.h): the receivers (planes of lambert triangles, their rectangles and
 * lightmap texels) and the casters (smooth dielectric triangles and their vertices). In
 * double; the topology only, except the receivers' planes (static surfaces) and the casters'
 * area at the first frame (the fixed point's scale). */
#include "lightmesh_geom.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "maths.h"

#define LM_MAX_GROUPS 4096     /* coplanar groups looked at; triangles beyond join none */
#define LM_MAX_TEXELS (1u << 25)
#define LM_FILL_MIN 0.5        /* a receiver's triangles fill at least this of its rectangle */

typedef struct {
  double n[3], d, area;
} lm_plane;

static void tri_corners(const wl_scene *s, size_t t, double p[3][3]) {
  const wl_u32 v[3] = {s->tris[t].v0, s->tris[t].v1, s->tris[t].v2};
  for (int k = 0; k < 3; ++k)
    for (int a = 0; a < 3; ++a) p[k][a] = s->pos[v[k]].s[a];
}

/* The canonical plane of triangle t (normal's largest component positive); its area. */
static int tri_plane(const wl_scene *s, size_t t, lm_plane *pl) {
  double p[3][3], e1[3], e2[3];
  tri_corners(s, t, p);
  wl_v3_sub(p[1], p[0], e1);
  wl_v3_sub(p[2], p[0], e2);
  wl_v3_cross(e1, e2, pl->n);
  pl->area = 0.5 * wl_v3_len(pl->n);
  if (!wl_v3_normalize(pl->n)) return -1;
  int big = 0;
  for (int a = 1; a < 3; ++a)
    if (fabs(pl->n[a]) > fabs(pl->n[big])) big = a;
  if (pl->n[big] < 0)
    for (int a = 0; a < 3; ++a) pl->n[a] = -pl->n[a];
  pl->d = wl_v3_dot(pl->n, p[0]);
  return 0;
}

static int is_lambert(const wl_scene *s, size_t t) {
  const wl_u32 m = s->tris[t].mat;
  return m < s->num_materials && s->materials[m].type == WL_MAT_LAMBERT;
}

static int is_caster(const wl_scene *s, size_t t) {
  const wl_u32 m = s->tris[t].mat;
  return m < s->num_materials && s->materials[m].type == WL_MAT_DIELECTRIC;
}

/* The group of each lambert triangle (or -1), groups' planes and areas in g[0..*ng). */
static void group_planes(const wl_scene *s, double scale, int *grp, lm_plane *g, int *ng) {
  *ng = 0;
  for (size_t t = 0; t < s->num_tris; ++t) {
    lm_plane pl;
    grp[t] = -1;
    if (!is_lambert(s, t) || tri_plane(s, t, &pl)) continue;
    int k = 0;
    while (k < *ng && !(wl_v3_dot(g[k].n, pl.n) > 1 - 1e-9 && fabs(g[k].d - pl.d) <= 1e-6 * scale))
      ++k;
    if (k == *ng) {
      if (*ng == LM_MAX_GROUPS) continue;
      g[(*ng)++] = (lm_plane){{pl.n[0], pl.n[1], pl.n[2]}, pl.d, 0};
    }
    g[k].area += pl.area;
    grp[t] = k;
  }
}

/* The unit axes eu, ev of the plane of normal n (eu along the world axis least along n). */
static void plane_axes(const double n[3], double eu[3], double ev[3]) {
  int a = 0;
  for (int k = 1; k < 3; ++k)
    if (fabs(n[k]) < fabs(n[a])) a = k;
  double e[3] = {0, 0, 0};
  e[a] = 1;
  for (int k = 0; k < 3; ++k) eu[k] = e[k] - n[k] * n[a];
  wl_v3_normalize(eu);
  wl_v3_cross(n, eu, ev);
}

/* The casters' centroid (their vertices' mean); 0 when there is none. */
static int caster_centroid(const wl_scene *s, double c[3]) {
  size_t n = 0;
  c[0] = c[1] = c[2] = 0;
  for (size_t t = 0; t < s->num_tris; ++t) {
    if (!is_caster(s, t)) continue;
    double p[3][3];
    tri_corners(s, t, p);
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) c[a] += p[k][a];
    n += 3;
  }
  for (int a = 0; a < 3 && n; ++a) c[a] /= (double)n;
  return n > 0;
}

/* Receiver rectangle of group k: axes, extent over its triangles, lit side towards c. */
static void group_rect(const wl_scene *s, const int *grp, int k, const lm_plane *g,
                       const double c[3], wl_lm_receiver *r, double ext[4]) {
  double n[3] = {g->n[0], g->n[1], g->n[2]}, d = g->d;
  if (wl_v3_dot(n, c) - d < 0) n[0] = -n[0], n[1] = -n[1], n[2] = -n[2], d = -d;
  plane_axes(n, r->eu, r->ev);
  memcpy(r->n, n, sizeof n);
  ext[0] = ext[2] = INFINITY, ext[1] = ext[3] = -INFINITY;
  for (size_t t = 0; t < s->num_tris; ++t) {
    if (grp[t] != k) continue;
    double p[3][3];
    tri_corners(s, t, p);
    for (int j = 0; j < 3; ++j) {
      const double u = wl_v3_dot(p[j], r->eu), v = wl_v3_dot(p[j], r->ev);
      ext[0] = fmin(ext[0], u), ext[1] = fmax(ext[1], u);
      ext[2] = fmin(ext[2], v), ext[3] = fmax(ext[3], v);
    }
  }
  for (int a = 0; a < 3; ++a)
    r->origin[a] = n[a] * d + r->eu[a] * ext[0] + r->ev[a] * ext[2];
}

typedef struct {
  int k;
  double area;
} lm_rank;

static int by_area(const void *a, const void *b) {
  const lm_rank *x = a, *y = b;
  return (x->area < y->area) - (x->area > y->area); /* largest first */
}

/* The kept groups, largest first: those that fill their rectangle, at most
 * LM_MAX_RECEIVERS; keep[], rv[], ext[] of the kept. */
static int pick_groups(const wl_scene *s, const int *grp, const lm_plane *g, int ng,
                       double scale, const double c[3], int *keep, wl_lm_receiver *rv,
                       double (*ext)[4]) {
  lm_rank *rk = malloc((ng ? (size_t)ng : 1) * sizeof *rk);
  int nk = 0;
  if (!rk) return -1;
  for (int k = 0; k < ng; ++k) rk[k] = (lm_rank){k, g[k].area};
  qsort(rk, (size_t)ng, sizeof *rk, by_area);
  for (int q = 0; q < ng && nk < (int)LM_MAX_RECEIVERS; ++q) {
    const int k = rk[q].k;
    if (!(g[k].area > 1e-6 * scale * scale)) break;
    group_rect(s, grp, k, &g[k], c, &rv[nk], ext[nk]);
    const double rect = (ext[nk][1] - ext[nk][0]) * (ext[nk][3] - ext[nk][2]);
    if (g[k].area >= LM_FILL_MIN * rect) keep[nk++] = k;
  }
  free(rk);
  return nk;
}

int lm_find_receivers(const wl_scene *s, int res, double scale, lm_geom *out) {
  int *grp = malloc((s->num_tris ? s->num_tris : 1) * sizeof *grp);
  lm_plane *g = malloc(LM_MAX_GROUPS * sizeof *g);
  int keep[LM_MAX_RECEIVERS], ng = 0, rc = -1;
  double ext[LM_MAX_RECEIVERS][4], c[3];
  wl_lm_receiver rv[LM_MAX_RECEIVERS];
  out->tri_recv = malloc((s->num_tris ? s->num_tris : 1) * sizeof *out->tri_recv);
  if (!grp || !g || !out->tri_recv) goto done;
  memset(out->tri_recv, 0xff, (s->num_tris ? s->num_tris : 1) * sizeof *out->tri_recv);
  out->nrecv = out->ntex = 0;
  if (!caster_centroid(s, c)) {
    rc = 0;
    goto done;
  }
  group_planes(s, scale, grp, g, &ng);
  const int nk = pick_groups(s, grp, g, ng, scale, c, keep, rv, ext);
  if (nk < 0) goto done;
  double side = 0;
  for (int k = 0; k < nk; ++k)
    side = fmax(side, fmax(ext[k][1] - ext[k][0], ext[k][3] - ext[k][2]));
  double h = side / res;
  for (;;) { /* texels: at most LM_MAX_TEXELS in all */
    double total = 0;
    for (int k = 0; k < nk; ++k)
      total += ceil((ext[k][1] - ext[k][0]) / h - 1e-9) * ceil((ext[k][3] - ext[k][2]) / h - 1e-9);
    if (total <= LM_MAX_TEXELS) break;
    h *= 1.25;
  }
  uint32_t first = 0;
  for (int k = 0; k < nk; ++k) {
    wl_lm_receiver *r = &out->recv[k];
    *r = rv[k];
    r->h = h;
    r->nu = (uint32_t)fmax(1, ceil((ext[k][1] - ext[k][0]) / h - 1e-9));
    r->nv = (uint32_t)fmax(1, ceil((ext[k][3] - ext[k][2]) / h - 1e-9));
    r->first = first;
    r->blur_m = 0;
    first += r->nu * r->nv;
    for (size_t t = 0; t < s->num_tris; ++t)
      if (grp[t] == keep[k]) out->tri_recv[t] = (uint32_t)k;
  }
  out->nrecv = (uint32_t)nk;
  out->ntex = first;
  rc = 0;
done:
  free(grp);
  free(g);
  return rc;
}

int lm_find_casters(const wl_scene *s, lm_geom *g) {
  const size_t nv = s->num_verts ? s->num_verts : 1, nt = s->num_tris ? s->num_tris : 1;
  uint32_t *local = malloc(nv * sizeof *local);
  g->cvert = malloc(nv * sizeof *g->cvert);
  g->ctri = malloc(nt * sizeof *g->ctri);
  g->ncv = g->nct = 0;
  g->caster_area = 0;
  if (!local || !g->cvert || !g->ctri) {
    free(local);
    return -1;
  }
  memset(local, 0xff, nv * sizeof *local);
  /* the area bound must not depend on where an ocean's vertices are this frame (an
   * animation's frame k and the same frame from scratch use the same fixed point): oceans
   * count their lattice's area at rest */
  unsigned char *in_ocean = calloc(nt, 1);
  if (!in_ocean) {
    free(local);
    return -1;
  }
  for (size_t i = 0; i < s->num_oceans; ++i) {
    const wl_scene_ocean *so = &s->oceans[i];
    memset(in_ocean + so->first_tri, 1, so->num_tris);
    if (so->num_tris && is_caster(s, so->first_tri))
      g->caster_area += (wl_scene_ocean_coord(so, 0, so->nx - 1) - wl_scene_ocean_coord(so, 0, 0)) *
                        (wl_scene_ocean_coord(so, 1, so->nz - 1) - wl_scene_ocean_coord(so, 1, 0));
  }
  for (size_t t = 0; t < s->num_tris; ++t) {
    if (!is_caster(s, t)) continue;
    const wl_u32 v[3] = {s->tris[t].v0, s->tris[t].v1, s->tris[t].v2};
    cl_uint4 *c = &g->ctri[g->nct++];
    for (int k = 0; k < 3; ++k) {
      if (local[v[k]] == UINT32_MAX) {
        local[v[k]] = g->ncv;
        g->cvert[g->ncv].s[0] = v[k], g->cvert[g->ncv].s[1] = s->tris[t].mat;
        ++g->ncv;
      }
      c->s[k] = local[v[k]];
    }
    c->s[3] = (cl_uint)t;
    lm_plane pl;
    if (!in_ocean[t] && !tri_plane(s, t, &pl)) g->caster_area += pl.area;
  }
  free(local);
  free(in_ocean);
  return 0;
}

void lm_geom_free(lm_geom *g) {
  free(g->tri_recv);
  free(g->cvert);
  free(g->ctri);
  g->tri_recv = NULL, g->cvert = NULL, g->ctri = NULL;
}
