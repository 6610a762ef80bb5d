/* lightmesh.h: the deterministic caustic estimator of integrator.caustics "light_mesh"
 * (issue 25): the suns' light refracted once by the water's surface onto planar receivers,
 * computed per water triangle instead of by photons, so that it has no noise and does not
 * flicker from frame to frame (Ernst et al. 2005, "Interactive rendering of caustics using
 * interpolated warped volumes"; Wallace's WebGL water).
 *
 * Per frame (lightmesh_frame, before the photon maps; kernels/lightmesh.cl):
 *  - every vertex of a smooth dielectric ("caster") triangle refracts each sun with its
 *    shading normal (Fresnel transmittance T, Snell direction t: the renderer's water.h), and
 *    a shadow ray says whether the sun sees it;
 *  - every caster triangle carries the flux E_sun A |n . s| mean(T vis) mean(Tr) to the
 *    receiver that the ray from its centroid along the mean refracted direction reaches
 *    first, spread uniformly over the triangle its three vertices' rays cut out of the
 *    receiver's plane (the projected area: irradiance = flux / projected area); Tr is the
 *    medium's transmittance along each vertex's ray to that plane;
 *  - the receivers' lightmaps sum it per texel (exact clipping) and divide by the texel
 *    area; the sun's disk blurs it by a disk of radius alpha_w L (the sun's angular radius
 *    in the water times the receiver's mean ray length), so that at a focus, where a
 *    projected area goes to 0, the irradiance stays finite.
 * Receivers: the planes of the scene's lambert triangles (coplanar triangles grouped, the
 * rectangle of their extent, at most LM_MAX_RECEIVERS, the largest; a plane whose triangles
 * fill less than half its rectangle is no receiver), lit on the side towards the casters.
 * Camera paths read f E at their first diffuse vertex where a receiver is (pm_shade.cl); the
 * caustic map leaves out the photons of the same light (L T D onto a receiver:
 * kernels/shared/lightmesh.h lm_covers) and keeps all the rest (reflections, paths with
 * more bounces, light onto other surfaces).
 *
 * Approximations (docs/photon-mapping.md, "Light mesh"): the beam of a triangle is the
 * triangle of its vertices' rays (piecewise linear between them: the error shrinks with the
 * mesh's cells squared); its visibility and transmittance are its vertices' means; a beam
 * that crosses a receiver's edge loses the part beyond it (counted in the stats); the sun's
 * blur is a disk of one radius per receiver. Nothing is clamped: a projected triangle of
 * (almost) no area puts its flux into one texel (counted as "focus splats").
 *
 * Rules: a renderer with feat.light_mesh opens it (render_open) and closes it
 * (render_close); lightmesh_frame runs once a frame after the geometry is final. */
#ifndef WL_LIGHTMESH_H
#define WL_LIGHTMESH_H
#include <stdint.h>

#include "pathtrace.h"
#include "scene.h"

struct wl_renderer;

/* A receiver as tests and tools see it (the device layout: kernels/shared/lightmesh.h). */
typedef struct {
  double origin[3], eu[3], ev[3], n[3]; /* corner, unit axes, unit normal of the lit side */
  double h;                             /* texel size (m) */
  uint32_t nu, nv, first;               /* texels along u, v; index of the first */
  double blur_m;                        /* the disk blur's radius used this frame (m) */
} wl_lm_receiver;

/* One frame's light mesh, read back (wl_light_mesh_compute). */
typedef struct {
  wl_lm_receiver *recv;
  uint32_t nrecv, ntex;
  float *texels;                        /* ntex x 4: irradiance rgb (W/m^2), 0 */
  uint32_t *tri_recv;                   /* per scene triangle: its receiver, or UINT32_MAX */
} wl_lm_result;

/* The scene's light mesh at its current geometry, as a pm render with integrator.caustics
 * "light_mesh" computes it (the stats' lm_* figures in st). For tests and tools. */
cl_int wl_light_mesh_compute(wl_cl *cl, const wl_scene *s, wl_lm_result *out,
                             wl_render_stats *st);
void wl_lm_result_free(wl_lm_result *r);

/* The renderer's side (render.h's stage list). */
cl_int lightmesh_open(struct wl_renderer *r);
cl_int lightmesh_frame(struct wl_renderer *r);
/* Binds pt_shade's light mesh arguments (PT_LM_PARAMS: 3) from index first. */
cl_int lightmesh_bind_shade(struct wl_renderer *r, cl_kernel k, int first, int last);
/* Binds ph_interact's (the receivers of the triangles: 1) at index first. */
cl_int lightmesh_bind_photons(struct wl_renderer *r, cl_kernel k, int first, int last);
void lightmesh_close(struct wl_renderer *r);

#endif
