/* ocean_export.h: an FFT ocean's per-frame maps and meshes for other tools (`waterlight ocean
 * SCENE --frames A:B --out DIR`, host/cli/ocean_cli.c), what Blender's Ocean modifier bakes.
 *
 * Maps: one N x N EXR each of the ocean shape's periodic patch; row j is the z index, column
 * i the x index, and patch point (i, j) lies at rest at x = origin_x + (i - N/2) L/N,
 * z = origin_z + (j - N/2) L/N (host/ocean.h's grid moved to the shape's origin; the patch
 * repeats with period L). Lattice vertex (c, r) of the scene's ocean samples patch point
 * ((first_i + c + N/2) mod N, (first_j + r + N/2) mod N) (host/scene.h).
 *   disp_FFFF.exr    R, G, B = displacement x, height, displacement z (m): the point moves to
 *                    (x + R, y + G, z + B), y the shape's mean level (Y up, as the renderer)
 *   normal_FFFF.exr  R, G, B = the unit surface normal (x, y, z)
 *   foam_FFFF.exr    R = G = B = foam = clamp(coverage - J, 0, 1), and a channel "J" with the
 *                    Jacobian of the choppy displacement D = (R, B) above,
 *                    J = (1 + dDx/dx)(1 + dDz/dz) - (dDx/dz)(dDz/dx): 1 on a calm sea, < 1
 *                    where the surface is squeezed, < 0 where it folds over. coverage 0 (the
 *                    default) puts foam only where it folds, 1 wherever it is squeezed.
 *   ocean_FFFF.obj / .ply   the ocean shape's lattice with displaced vertices and normals,
 *                    exactly the mesh the renderer builds (wl_scene_apply_ocean).
 * FFFF is the frame number, zero-padded to 4 digits; the time is shape.time + F / fps. Every
 * file is written atomically (a temporary file renamed over the target), so a failure leaves
 * no half-written file.
 */
#ifndef WL_OCEAN_EXPORT_H
#define WL_OCEAN_EXPORT_H
#include <stddef.h>

#include "ocean.h"
#include "scene.h"

#define WL_OCEAN_EXPORT_ALL ((size_t)-1) /* wl_ocean_write_mesh: every ocean of the scene */

typedef struct {
  const char *dir;   /* the output directory (must exist) */
  double fps;        /* frames per second */
  double coverage;   /* foam = clamp(coverage - J, 0, 1) */
  int obj, ply;      /* write the mesh as .obj / .ply */
  size_t ocean;      /* index into s->oceans */
} wl_ocean_export_opts;

/* The maps of o at time t: disp and normal 3 N^2 floats each (R, G, B per point), foam 4 N^2
 * (foam, foam, foam, J per point); index j*N + i. */
cl_int wl_ocean_bake(wl_ocean *o, double time_s, double coverage, float *disp, float *normal,
                     float *foam);
/* Writes the lattice of s->oceans[index] (or every ocean, one mesh each, for
 * WL_OCEAN_EXPORT_ALL) as it stands in s->pos / s->nrm through Assimp's exporter (format
 * "ply" or "objnomtl"), atomically. 0, or -1 with a one-line message in err. */
int wl_ocean_write_mesh(const wl_scene *s, size_t index, const char *path, const char *format,
                        char *err, size_t errn);
/* One frame: moves s's lattice of ocean opts->ocean to frame / fps past its time (o made from
 * its desc), then writes the three maps and the meshes asked for into opts->dir. CL_SUCCESS,
 * or a code with a one-line message in err. */
cl_int wl_ocean_export_frame(wl_scene *s, wl_ocean *o, long frame,
                             const wl_ocean_export_opts *opts, char *err, size_t errn);

#endif
