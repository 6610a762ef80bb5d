/* beams.c: see beams.h. */
#include "beams.h"
#include <stddef.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

_Static_assert(sizeof(wl_beam) == 48, "wl_beam layout changed: update wl_beam_types.h and the probe");
_Static_assert(offsetof(wl_beam, power) == 32, "wl_beam: power at 32");
_Static_assert(sizeof(wl_beam_params) == 16, "wl_beam_params layout changed");

wl_u32 wl_beam_bits(wl_u32 medium, wl_u32 depth) {
  if (depth > WL_BEAM_DEPTH_MASK) depth = WL_BEAM_DEPTH_MASK;
  return (medium & WL_BEAM_MEDIUM_MASK) | (depth << WL_BEAM_DEPTH_SHIFT);
}

void wl_beam_set(wl_beam *b, const float o[3], const float d[3], float len, float r,
                 const float power[3], wl_u32 bits) {
  memset(b, 0, sizeof *b);
  for (int k = 0; k < 3; ++k) {
    b->org_len.s[k] = o[k];
    b->dir_r.s[k] = d[k];
    b->power.s[k] = power[k];
  }
  b->org_len.s[3] = len;
  b->dir_r.s[3] = r;
  memcpy(&b->power.s[3], &bits, sizeof bits);
}

void wl_beam_bounds(const wl_beam *b, float lo[3], float hi[3]) {
  const double len = b->org_len.s[3] > 0.0f ? (double)b->org_len.s[3] : 0.0;
  const double r = b->dir_r.s[3] > 0.0f ? (double)b->dir_r.s[3] : 0.0;
  for (int k = 0; k < 3; ++k) {
    const double w = b->dir_r.s[k], a = b->org_len.s[k], e = a + len * w;
    const double reach = r * sqrt(fmax(0.0, 1.0 - w * w));
    const double pad = 9.5367431640625e-7 * (fabs(a) + fabs(e) + r + len); /* 2^-20 */
    lo[k] = (float)(fmin(a, e) - reach - pad);
    hi[k] = (float)(fmax(a, e) + reach + pad);
  }
}

/* The build sees each beam as the degenerate triangle (lo, hi, lo) of its box: host/bvh.c
 * bounds a triangle by its vertices, so the node boxes are the beams' boxes, and a degenerate
 * triangle keeps its index in its packet lane (its vertices zeroed), which is all the leaves
 * need here. */
int wl_beam_tree_build(const wl_beam *beams, size_t n, wl_beam_tree *t) {
  memset(t, 0, sizeof *t);
  if (n > ((size_t)1 << 26)) return WL_ERR_ARGS;
  wl_f4 *pos = malloc((n ? 2 * n : 1) * sizeof *pos);
  wl_tri *tris = malloc((n ? n : 1) * sizeof *tris);
  int err = WL_ERR_NOMEM;
  if (!pos || !tris) goto done;
  for (size_t i = 0; i < n; ++i) {
    float lo[3], hi[3];
    wl_beam_bounds(&beams[i], lo, hi);
    for (int k = 0; k < 3; ++k) pos[2 * i].s[k] = lo[k], pos[2 * i + 1].s[k] = hi[k];
    pos[2 * i].s[3] = pos[2 * i + 1].s[3] = 0.0f;
    tris[i].v0 = tris[i].v2 = (wl_u32)(2 * i);
    tris[i].v1 = (wl_u32)(2 * i + 1);
    tris[i].mat = 0;
  }
  if ((err = wl_bvh_build(pos, tris, n, &t->bvh))) goto done;
  const size_t np = t->bvh.num_packets ? t->bvh.num_packets : 1;
  err = WL_ERR_NOMEM;
  if (!(t->beams = malloc(4 * np * sizeof *t->beams))) goto done;
  t->count = 4 * np;
  t->real = n;
  for (size_t p = 0; p < np; ++p)
    for (int lane = 0; lane < 4; ++lane) {
      wl_beam *dst = &t->beams[4 * p + (size_t)lane];
      const int prim = p < t->bvh.num_packets ? t->bvh.packets[p].prim.s[lane] : -1;
      if (prim >= 0) {
        *dst = beams[prim];
      } else {
        memset(dst, 0, sizeof *dst);
        dst->org_len.s[3] = -1.0f;
      }
    }
  free(t->bvh.packets);
  t->bvh.packets = NULL;
  t->bvh.num_packets = 0;
  err = 0;
done:
  free(pos);
  free(tris);
  if (err) wl_beam_tree_free(t);
  return err;
}

void wl_beam_tree_free(wl_beam_tree *t) {
  if (!t) return;
  wl_bvh_free(&t->bvh);
  free(t->beams);
  memset(t, 0, sizeof *t);
}
