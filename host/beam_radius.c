/* beam_radius.c: the photon beams' first-pass radii from their density (beams.h,
 * wl_beam_grid_*): the distance from points on a pilot set of beams to the k-th nearest other
 * beam, averaged over the cells of a coarse grid.
 *
 * Why a grid: the radius of pass i is r_1(x) s_i (s_i the schedule, beam_pass.c), and r_1(x)
 * must not depend on pass i's own beams, or the radius would correlate with the beams it
 * blurs (the k-NN estimate's k/(k-1) bias). So r_1 is measured once on a pilot set traced with
 * random numbers of its own, and kept as a field. A k-NN distance r_k at a point says that k
 * beam lines pass within r_k of it, an areal density of about k / (pi r_k^2) beams; each cell
 * keeps sqrt(mean r_k^2) of its samples (the radius of the cell's mean areal density), a cell
 * without samples the median of all of them. */
#include "beams.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define GRID_SAMPLES 4096 /* pilot beams sampled (at most) */

/* Squared distance from p to beam b's segment. */
static double seg_dist2(const wl_beam *b, const double p[3]) {
  double d[3], t = 0, len = b->org_len.s[3] > 0 ? b->org_len.s[3] : 0, q2 = 0;
  for (int k = 0; k < 3; ++k) {
    d[k] = p[k] - b->org_len.s[k];
    t += d[k] * b->dir_r.s[k];
  }
  t = t < 0 ? 0 : (t > len ? len : t);
  for (int k = 0; k < 3; ++k) {
    const double e = d[k] - t * b->dir_r.s[k];
    q2 += e * e;
  }
  return q2;
}

/* Squared distance from p to node nd's box in lane k (INF for an empty lane). */
static double box_dist2(const wl_bvh4_node *nd, int k, const double p[3]) {
  if (nd->child.s[k] == WL_BVH_EMPTY) return INFINITY;
  const float lo[3] = {nd->min_x.s[k], nd->min_y.s[k], nd->min_z.s[k]};
  const float hi[3] = {nd->max_x.s[k], nd->max_y.s[k], nd->max_z.s[k]};
  double s = 0;
  for (int a = 0; a < 3; ++a) {
    const double e = p[a] < lo[a] ? lo[a] - p[a] : (p[a] > hi[a] ? p[a] - hi[a] : 0);
    s += e * e;
  }
  return s;
}

/* Inserts d2 into the ascending list best[0..*m) of at most kk entries. */
static void knn_insert(double *best, int *m, int kk, double d2) {
  if (*m == kk && d2 >= best[kk - 1]) return;
  int j = *m < kk ? (*m)++ : kk - 1;
  while (j > 0 && best[j - 1] > d2) {
    best[j] = best[j - 1];
    --j;
  }
  best[j] = d2;
}

/* The kk smallest squared distances from p to the tree's beams, ascending in best; returns
 * how many (< kk when the tree has fewer beams). A depth-first walk, nearest box first, that
 * skips a box farther than the kk-th distance found so far. */
static int knn(const wl_beam_tree *t, const double p[3], int kk, double *best) {
  int32_t stack[WL_BVH_STACK];
  double sdist[WL_BVH_STACK];
  int sp = 0, m = 0;
  stack[sp] = 0, sdist[sp++] = 0;
  while (sp > 0) {
    --sp;
    const int32_t cur = stack[sp];
    if (m == kk && sdist[sp] >= best[kk - 1]) continue;
    if (cur >= 0) {
      const wl_bvh4_node *nd = &t->bvh.nodes[cur];
      double d2[4];
      int order[4], nc = 0;
      for (int k = 0; k < 4; ++k) {
        d2[k] = box_dist2(nd, k, p);
        if (d2[k] < (m == kk ? best[kk - 1] : INFINITY)) order[nc++] = k;
      }
      for (int i = 1; i < nc; ++i) /* farthest first onto the stack: nearest on top */
        for (int j = i; j > 0 && d2[order[j - 1]] < d2[order[j]]; --j) {
          const int o = order[j];
          order[j] = order[j - 1], order[j - 1] = o;
        }
      for (int i = 0; i < nc && sp < WL_BVH_STACK; ++i)
        stack[sp] = nd->child.s[order[i]], sdist[sp++] = d2[order[i]];
    } else if (cur != WL_BVH_EMPTY) {
      const uint32_t enc = ~(uint32_t)cur;
      const size_t first = 4 * (size_t)(enc >> WL_BVH_LEAF_SHIFT);
      const size_t end = first + 4 * ((enc & ((1u << WL_BVH_LEAF_SHIFT) - 1u)) + 1u);
      for (size_t i = first; i < end && i < t->count; ++i)
        if (t->beams[i].org_len.s[3] >= 0) knn_insert(best, &m, kk, seg_dist2(&t->beams[i], p));
    }
  }
  return m;
}

static int cmp_double(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* The cell of p (clamped to the grid). */
static size_t grid_cell(const wl_beam_grid *g, const double p[3]) {
  size_t idx = 0;
  for (int a = 2; a >= 0; --a) {
    double u = (p[a] - g->lo[a]) * g->inv_cell[a];
    int c = u > 0 ? (int)u : 0;
    if (c >= WL_BEAM_GRID) c = WL_BEAM_GRID - 1;
    idx = idx * WL_BEAM_GRID + (size_t)c;
  }
  return idx;
}

/* Sample j of the pilot: a point on beam i at a fraction of its length spread by the golden
 * ratio (deterministic), so that the samples weight the beams by length. */
static void sample_point(const wl_beam *b, size_t j, double p[3]) {
  const double f = fmod(0.5 + 0.6180339887498949 * (double)j, 1.0);
  const double t = f * (b->org_len.s[3] > 0 ? b->org_len.s[3] : 0);
  for (int k = 0; k < 3; ++k) p[k] = b->org_len.s[k] + t * b->dir_r.s[k];
}

int wl_beam_grid_build(const wl_beam *beams, size_t n, int k, double fallback,
                       wl_beam_grid *g) {
  memset(g, 0, sizeof *g);
  g->fallback = fallback;
  const size_t ns = n < GRID_SAMPLES ? n : GRID_SAMPLES;
  const int kk = k + 1; /* a sample's own beam is at distance 0 */
  wl_beam *flat = malloc((n ? n : 1) * sizeof *flat);
  double *pts = malloc((ns ? ns : 1) * 3 * sizeof *pts), *r2 = malloc((ns ? ns : 1) * sizeof *r2);
  double *best = malloc((size_t)kk * sizeof *best), *sorted = NULL;
  wl_beam_tree t;
  memset(&t, 0, sizeof t);
  int err = WL_ERR_NOMEM;
  if (!flat || !pts || !r2 || !best) goto done;
  for (size_t i = 0; i < n; ++i) { /* the pilot's lines: radius 0, tight boxes */
    flat[i] = beams[i];
    flat[i].dir_r.s[3] = 0.0f;
  }
  if ((err = wl_beam_tree_build(flat, n, &t))) goto done;
  err = WL_ERR_NOMEM;
  for (int a = 0; a < 3; ++a) g->lo[a] = INFINITY, g->hi[a] = -INFINITY;
  size_t used = 0;
  for (size_t j = 0; j < ns; ++j) {
    const size_t i = (size_t)((double)j * (double)n / (double)ns);
    double *p = pts + 3 * used;
    sample_point(&beams[i], j, p);
    const int m = knn(&t, p, kk, best);
    if (m < 2 || !(best[m - 1] > 0) || !isfinite(best[m - 1])) continue;
    r2[used++] = best[m - 1]; /* fewer than k others: the farthest found */
    for (int a = 0; a < 3; ++a) {
      if (p[a] < g->lo[a]) g->lo[a] = p[a];
      if (p[a] > g->hi[a]) g->hi[a] = p[a];
    }
  }
  g->samples = used;
  if (used == 0) {
    err = 0; /* no density to measure: the fallback everywhere */
    goto done;
  }
  if (!(sorted = malloc(used * sizeof *sorted))) goto done;
  memcpy(sorted, r2, used * sizeof *sorted);
  qsort(sorted, used, sizeof *sorted, cmp_double);
  const double median = sqrt(sorted[used / 2]);
  for (int a = 0; a < 3; ++a) {
    const double ext = g->hi[a] - g->lo[a];
    g->inv_cell[a] = ext > 0 ? WL_BEAM_GRID / ext : 0;
  }
  double sum[WL_BEAM_GRID3] = {0};
  int cnt[WL_BEAM_GRID3] = {0};
  for (size_t j = 0; j < used; ++j) {
    const size_t c = grid_cell(g, pts + 3 * j);
    sum[c] += r2[j];
    cnt[c]++;
  }
  for (size_t c = 0; c < WL_BEAM_GRID3; ++c)
    g->r[c] = (float)(cnt[c] ? sqrt(sum[c] / cnt[c]) : median);
  g->median = median;
  g->ready = 1;
  err = 0;
done:
  wl_beam_tree_free(&t);
  free(flat);
  free(pts);
  free(r2);
  free(best);
  free(sorted);
  return err;
}

double wl_beam_grid_radius(const wl_beam_grid *g, const double p[3]) {
  return g->ready ? (double)g->r[grid_cell(g, p)] : g->fallback;
}
