/* sheets.c: see sheets.h. */
#include "sheets.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define SHEET_CANDIDATES 4 /* components tried, the largest first */

static wl_u32 uf_find(wl_u32 *parent, wl_u32 v) {
  while (parent[v] != v) v = parent[v] = parent[parent[v]];
  return v;
}

typedef struct {
  double x0, z0, x1, z1; /* the rectangle */
} sheet_rect;

/* Whether segment a-b (x, z) meets the closed rectangle (Liang-Barsky clipping). */
static int segment_meets(const sheet_rect *r, double ax, double az, double bx, double bz) {
  double t0 = 0, t1 = 1, d[2] = {bx - ax, bz - az};
  double p[4] = {-d[0], d[0], -d[1], d[1]}, q[4] = {ax - r->x0, r->x1 - ax, az - r->z0, r->z1 - az};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return 0;
      continue;
    }
    double t = q[i] / p[i];
    if (p[i] < 0) t0 = fmax(t0, t);
    else t1 = fmin(t1, t);
    if (t0 > t1) return 0;
  }
  return 1;
}

/* Scratch for boundary_edges: a bucket of upper vertex indices per lower one. */
typedef struct {
  wl_u32 *start; /* num_verts + 1 */
  wl_u32 *upper; /* 3 num_tris */
  uint64_t *e;   /* 3 num_tris: the boundary edges found */
} edge_scratch;

/* The boundary edges (used by an odd number of the triangles) of component comp, as vertex
 * pairs (lo << 32 | hi) in x->e; returns how many. Linear: the edges are bucketed by their
 * lower vertex (a counting sort), and each bucket (a vertex's few neighbours) is sorted by
 * insertion. */
static size_t boundary_edges(const wl_tri *tris, size_t num_tris, size_t num_verts,
                             const wl_u32 *tcomp, wl_u32 comp, edge_scratch *x) {
  wl_u32 *start = x->start, *up = x->upper;
  memset(start, 0, (num_verts + 1) * sizeof *start);
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t i = 0; i < num_tris; ++i) {
      if (tcomp[i] != comp) continue;
      const wl_u32 v[3] = {tris[i].v0, tris[i].v1, tris[i].v2};
      for (int k = 0; k < 3; ++k) {
        wl_u32 a = v[k], b = v[(k + 1) % 3], lo = a < b ? a : b, hi = a < b ? b : a;
        if (pass == 0) ++start[lo + 1];
        else up[start[lo]++] = hi; /* start[lo] ends as the bucket's end */
      }
    }
    if (pass == 0)
      for (size_t v = 0; v < num_verts; ++v) start[v + 1] += start[v];
  }
  size_t m = 0;
  for (size_t v = 0; v < num_verts; ++v) {
    wl_u32 b0 = v ? start[v - 1] : 0, b1 = start[v];
    for (wl_u32 i = b0 + 1; i < b1; ++i) { /* insertion sort of the bucket */
      wl_u32 t = up[i], j = i;
      for (; j > b0 && up[j - 1] > t; --j) up[j] = up[j - 1];
      up[j] = t;
    }
    for (wl_u32 i = b0; i < b1;) {
      wl_u32 j = i;
      while (j < b1 && up[j] == up[i]) ++j;
      if ((j - i) & 1) x->e[m++] = (uint64_t)v << 32 | up[i];
      i = j;
    }
  }
  return m;
}

/* The box of component comp (sheets.h), or 0 when it has none. */
static int sheet_box(const wl_f4 *pos, size_t num_verts, const wl_tri *tris, size_t num_tris,
                     const wl_u32 *tcomp, wl_u32 comp, edge_scratch *x, wl_f4 *lo, wl_f4 *hi) {
  double ylo = INFINITY, yhi = -INFINITY, bx0 = INFINITY, bx1 = -INFINITY, bz0 = INFINITY,
         bz1 = -INFINITY;
  for (size_t i = 0; i < num_tris; ++i) {
    if (tcomp[i] != comp) continue;
    const wl_u32 v[3] = {tris[i].v0, tris[i].v1, tris[i].v2};
    for (int k = 0; k < 3; ++k) {
      const float *p = pos[v[k]].s;
      if (!(isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]))) return 0;
      ylo = fmin(ylo, p[1]), yhi = fmax(yhi, p[1]);
      bx0 = fmin(bx0, p[0]), bx1 = fmax(bx1, p[0]), bz0 = fmin(bz0, p[2]), bz1 = fmax(bz1, p[2]);
    }
  }
  const size_t nb = boundary_edges(tris, num_tris, num_verts, tcomp, comp, x);
  const uint64_t *e = x->e;
  const double w = bx1 - bx0, h = bz1 - bz0;
  if (nb < 3 || !(w > 0 && h > 0)) return 0;
  /* the rectangle: each boundary edge pushes in the side of the bounding box it is nearest */
  sheet_rect r = {bx0, bz0, bx1, bz1};
  for (size_t i = 0; i < nb; ++i) {
    const float *a = pos[e[i] >> 32].s, *b = pos[e[i] & 0xffffffffu].s;
    double mx = 0.5 * (a[0] + b[0]), mz = 0.5 * (a[2] + b[2]);
    double d[4] = {(mx - bx0) / w, (bx1 - mx) / w, (mz - bz0) / h, (bz1 - mz) / h};
    int s = 0;
    for (int k = 1; k < 4; ++k)
      if (d[k] < d[s]) s = k;
    if (s == 0) r.x0 = fmax(r.x0, fmax(a[0], b[0]));
    if (s == 1) r.x1 = fmin(r.x1, fmin(a[0], b[0]));
    if (s == 2) r.z0 = fmax(r.z0, fmax(a[2], b[2]));
    if (s == 3) r.z1 = fmin(r.z1, fmin(a[2], b[2]));
  }
  const double m = 1e-4 * fmax(w, h);
  r.x0 += m, r.x1 -= m, r.z0 += m, r.z1 -= m, ylo -= m, yhi += m;
  if (!(r.x0 < r.x1 && r.z0 < r.z1)) return 0;
  /* each edge lies beyond the side it pushed, so none enters the rectangle by construction;
   * checked again all the same, and the winding parity (crossings of the ray from its
   * centre towards +x) must be odd: a hole's or a slot's own loop can make it even */
  const double cx = 0.5 * (r.x0 + r.x1), cz = 0.5 * (r.z0 + r.z1);
  int parity = 0;
  for (size_t i = 0; i < nb; ++i) {
    const float *a = pos[e[i] >> 32].s, *b = pos[e[i] & 0xffffffffu].s;
    if (segment_meets(&r, a[0], a[2], b[0], b[2])) return 0;
    if ((a[2] > cz) != (b[2] > cz)) {
      double x = a[0] + (cz - a[2]) / ((double)b[2] - a[2]) * ((double)b[0] - a[0]);
      parity ^= x > cx;
    }
  }
  if (!parity) return 0;
  const double l[3] = {r.x0, ylo, r.z0}, u[3] = {r.x1, yhi, r.z1};
  for (int a = 0; a < 3; ++a) { /* rounded inwards in x, z and outwards in y */
    float fl = (float)l[a], fu = (float)u[a];
    lo->s[a] = a == 1 ? nextafterf(fl, -INFINITY) : nextafterf(fl, INFINITY);
    hi->s[a] = a == 1 ? nextafterf(fu, INFINITY) : nextafterf(fu, -INFINITY);
  }
  lo->s[3] = hi->s[3] = 0;
  return lo->s[0] < hi->s[0] && lo->s[2] < hi->s[2];
}

int wl_find_sheets(const wl_f4 *pos, size_t num_verts, const wl_tri *tris, size_t num_tris,
                   wl_f4 *lo, wl_f4 *hi, int max) {
  int found = 0;
  if (!num_tris || max <= 0 || num_verts > UINT32_MAX) return 0;
  wl_u32 *parent = malloc(num_verts * sizeof *parent), *tcomp = malloc(num_tris * sizeof *tcomp);
  wl_u32 *size = calloc(num_verts, sizeof *size);
  edge_scratch x = {malloc((num_verts + 1) * sizeof(wl_u32)),
                    malloc(3 * num_tris * sizeof(wl_u32)), malloc(3 * num_tris * sizeof(uint64_t))};
  if (!parent || !tcomp || !size || !x.start || !x.upper || !x.e) goto done;
  for (size_t v = 0; v < num_verts; ++v) parent[v] = (wl_u32)v;
  for (size_t i = 0; i < num_tris; ++i) {
    if (tris[i].v0 >= num_verts || tris[i].v1 >= num_verts || tris[i].v2 >= num_verts) goto done;
    wl_u32 a = uf_find(parent, tris[i].v0), b = uf_find(parent, tris[i].v1),
           c = uf_find(parent, tris[i].v2);
    parent[b] = a;
    parent[uf_find(parent, c)] = a;
  }
  for (size_t i = 0; i < num_tris; ++i) ++size[tcomp[i] = uf_find(parent, tris[i].v0)];
  for (int tries = 0; tries < SHEET_CANDIDATES && found < max; ++tries) {
    wl_u32 best = 0; /* the largest component not tried yet */
    for (size_t v = 1; v < num_verts; ++v)
      if (size[v] > size[best]) best = (wl_u32)v;
    if (size[best] < 2) break;
    size[best] = 0;
    if (sheet_box(pos, num_verts, tris, num_tris, tcomp, best, &x, &lo[found], &hi[found]))
      ++found;
  }
done:
  free(parent);
  free(tcomp);
  free(size);
  free(x.start);
  free(x.upper);
  free(x.e);
  return found;
}
