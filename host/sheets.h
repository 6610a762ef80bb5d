/* sheets.h: surfaces that a shadow ray can be found to cross without a traversal
 * (wl_frame_params.sheet_lo/hi, kernels/shared/path.h pt_sheets_occlude).
 *
 * A sheet is a connected set of triangles S (connected through shared vertex indices) with a
 * box [lo, hi]: lo.y and hi.y bound every vertex of S, and the rectangle [lo.x, hi.x] x
 * [lo.z, hi.z] is one that the boundary of S (its edges used by an odd number of its
 * triangles) never enters in projection, and that this boundary winds around an odd number of
 * times. Then a straight segment that enters the box through its bottom face and leaves
 * through its top face (or the reverse) crosses S: closed above and below the box around the
 * outside of S, it is a loop whose linking number with the boundary of S is that winding
 * number, and a closed curve crosses a surface (mod 2) as often as it links its boundary.
 * Nothing about the triangulation's quality is assumed: a wavy sea, a folded choppy one or
 * a floor quad qualify; a vertical wall (no rectangle) or a closed box (no boundary) do not. */
#ifndef WL_SHEETS_H
#define WL_SHEETS_H
#include <stddef.h>
#include "../kernels/shared/wl_types.h"

/* Writes the boxes of at most max sheets among the connected components of the triangles,
 * the largest components first, each box shrunk in x and z and widened in y by a margin of
 * 1e-4 of its extent and rounded outwards. Returns how many it wrote; 0 when out of memory. */
int wl_find_sheets(const wl_f4 *pos, size_t num_verts, const wl_tri *tris, size_t num_tris,
                   wl_f4 *lo, wl_f4 *hi, int max);
#endif
