/* lightmesh_geom.h: the light mesh's receivers and casters from a scene (lightmesh_geom.c),
 * for host/lightmesh.c. Internal to the light mesh. */
#ifndef WL_LIGHTMESH_GEOM_H
#define WL_LIGHTMESH_GEOM_H
#include <stdint.h>

#include "lightmesh.h"

#define LM_MAX_RECEIVERS 16u /* = kernels/shared/lightmesh.h's */

typedef struct {
  wl_lm_receiver recv[LM_MAX_RECEIVERS];
  uint32_t nrecv, ntex;
  uint32_t *tri_recv;   /* per scene triangle: its receiver or UINT32_MAX */
  cl_uint2 *cvert;      /* caster vertices: (scene vertex, material of a caster using it) */
  cl_uint4 *ctri;       /* caster triangles: three caster-vertex indices, the scene triangle */
  uint32_t ncv, nct;
  double caster_area;   /* the casters' area (m^2), oceans' lattices at rest: the same in
                           every frame (the fixed point's scale) */
} lm_geom;

/* The receivers (texels: res along the longest side) of s; scale: the scene's size. Returns
 * 0, or -1 when out of memory. */
int lm_find_receivers(const wl_scene *s, int res, double scale, lm_geom *g);
/* The casters (smooth dielectric triangles) of s and their vertices. 0, or -1 (memory). */
int lm_find_casters(const wl_scene *s, lm_geom *g);
void lm_geom_free(lm_geom *g);

#endif
