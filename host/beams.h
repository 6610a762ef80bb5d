/* beams.h: photon beams on the host (issue 24): the records' bits, the BVH over the beams
 * and its leaf-ordered copy for the kernels. The estimator itself is device code
 * (kernels/shared/beams.h); docs/media.md, "Photon beams", has the model. */
#ifndef WL_BEAMS_HOST_H
#define WL_BEAMS_HOST_H
#include <stddef.h>
#include "bvh.h"
#include "../kernels/shared/wl_beam_types.h"

/* The power.w bits of a beam in medium `medium` (< 256) whose photon made `depth` bounces
 * before it (clamped to 255). */
wl_u32 wl_beam_bits(wl_u32 medium, wl_u32 depth);
/* Writes a beam record: start o, unit direction d, length len, radius r, power, bits. */
void wl_beam_set(wl_beam *b, const float o[3], const float d[3], float len, float r,
                 const float power[3], wl_u32 bits);

/* The box that holds the cylinder of radius r about beam b's segment, padded for the float
 * rounding of the kernels' slab test: per axis k, the segment's extent grown by
 * r sqrt(1 - w_k^2) (the end discs' reach), then by 2^-20 of the coordinates' size. */
void wl_beam_bounds(const wl_beam *b, float lo[3], float hi[3]);

/* The beams' BVH for the kernels (kernels/shared/beams.h beams_gather): the BVH4 of host/bvh.c
 * over the beams' boxes (wl_beam_bounds), and the beams in its leaves' order: leaf packet p
 * (of bvh.nodes' encoding) holds beams[4 p .. 4 p + 3], padding entries (length -1, power 0)
 * where a packet is not full. bvh.packets is freed once the beams are sorted. */
typedef struct {
  wl_bvh bvh;
  wl_beam *beams;   /* 4 * count_packets entries, leaf order */
  size_t count;     /* entries in beams (padding included) */
  size_t real;      /* beams given to the build */
} wl_beam_tree;

/* Builds the tree of n beams (n may be 0: an empty root, count 4 padding entries). Returns 0,
 * WL_ERR_NOMEM or WL_ERR_ARGS (too many beams for the BVH); *t is overwritten (free an old one
 * first) and left zeroed on failure. */
int wl_beam_tree_build(const wl_beam *beams, size_t n, wl_beam_tree *t);
/* NULL-safe and idempotent. */
void wl_beam_tree_free(wl_beam_tree *t);

/* The first-pass radius field (beam_radius.c): from up to 16384 points on a pilot set of beams
 * (spread along them by length), the distance to the k-th nearest other beam, kept per cell
 * of a WL_BEAM_GRID^3 grid over the points' box as sqrt(mean r_k^2); a cell without points
 * holds the median. Points outside the box take the nearest cell. */
#define WL_BEAM_GRID 16
#define WL_BEAM_GRID3 (WL_BEAM_GRID * WL_BEAM_GRID * WL_BEAM_GRID)
typedef struct {
  double lo[3], hi[3], inv_cell[3];
  float r[WL_BEAM_GRID3];
  double median, fallback;
  size_t samples; /* points that found a neighbour */
  int ready;      /* 0: no density measured (fewer than 2 beams): the fallback everywhere */
} wl_beam_grid;

/* Measures the field from n pilot beams (their radii are ignored). fallback: the radius where
 * nothing could be measured. Returns 0 or WL_ERR_NOMEM. */
int wl_beam_grid_build(const wl_beam *beams, size_t n, int k, double fallback,
                       wl_beam_grid *g);
/* The field's radius at p (m). */
double wl_beam_grid_radius(const wl_beam_grid *g, const double p[3]);

#endif
