/* wl_texture_types.h: the texture structs shared by the host (C11) and the kernels (OpenCL C
 * 1.2): a texture reference a material can hold (wl_texture) and the descriptor of one image
 * in the packed texel buffer (wl_tex_image). Device code: kernels/shared/texture.h; host
 * code (file loading, packing, mip levels): host/texture.[ch].
 *
 * Same rules as wl_types.h (house style 2.1): only 4-byte scalars and wl_f4 members,
 * vectors first, padded to a multiple of 16 bytes with named padN fields, no enums
 * (WL_TEX_* constants). host/texture.c asserts the sizes and offsets at compile time and
 * tests/test_texture.c compares them with the device compiler's (kernels/tests/texture_test.cl).
 *
 * UV convention (every lookup): u runs to the right, v runs up; (0,0) is the bottom-left
 * corner of the image, (1,1) its top-right corner (OpenGL / OBJ / Assimp without FlipUVs).
 * Texel (x, y), x from the left and y from the BOTTOM row, covers [x/w, (x+1)/w) x
 * [y/h, (y+1)/h) and its centre is ((x+0.5)/w, (y+0.5)/h).
 */
#ifndef WL_TEXTURE_TYPES_H
#define WL_TEXTURE_TYPES_H
#include "wl_types.h"

/* ---- wl_texture.type ---- */
#define WL_TEX_NONE 0u  /* constant: the value is color_a (a zeroed wl_texture is black) */
#define WL_TEX_TILES 1u /* procedural square tiles with grout lines (below) */
#define WL_TEX_IMAGE 2u /* image `image` of the texel buffer, with its wrap mode and filter */
#define WL_TEX_COUNT 3u

/* ---- wl_texture.pattern (TILES): which colour each tile gets ---- */
#define WL_TILES_SOLID 0u   /* every tile color_a */
#define WL_TILES_CHECKER 1u /* tile (i, j): color_a when i + j is even, color_b when odd */
#define WL_TILES_RANDOM 2u  /* color_b where tex_tiles_hash(i, j, seed) < mix, else color_a */

/* ---- wl_tex_image.wrap: texel coordinates outside [0, w) (and [0, h)) ---- */
#define WL_TEX_WRAP_REPEAT 0u /* x mod w */
#define WL_TEX_WRAP_CLAMP 1u  /* clamp to [0, w-1] (edge texel repeated) */
#define WL_TEX_WRAP_MIRROR 2u /* period 2w, reflected: ... 1 0 | 0 1 .. w-1 | w-1 .. 0 | 0 .. */
#define WL_TEX_WRAP_COUNT 3u     /* the modes a scene's "wrap" names */
#define WL_TEX_WRAP_LONGITUDE 3u /* the environment's lat-long image: REPEAT in x (u), CLAMP in y (v) */

/* ---- wl_tex_image.filter ---- */
#define WL_TEX_FILTER_NEAREST 0u   /* the texel containing (u w, v h) */
#define WL_TEX_FILTER_BILINEAR 1u  /* the four texels around (u w - 0.5, v h - 0.5), level 0 */
#define WL_TEX_FILTER_TRILINEAR 2u /* bilinear on the two mip levels around the footprint */
#define WL_TEX_FILTER_COUNT 3u

#define WL_TEX_MAX_LEVELS 16u /* mip levels of one image at most (16384 per side: 15) */

/* One texture reference, e.g. a material's albedo. 96 bytes.
 * color_a:  NONE: the constant value (rgb, w = alpha); TILES: colour A of the tiles
 * color_b:  TILES: colour B of the tiles (CHECKER, RANDOM)
 * color_grout: TILES: the grout colour
 * uv_xform: (su, sv, ou, ov): every lookup uses (su u + ou, sv v + ov), i.e. su tiles or
 *           image repeats per unit of u; (1, 1, 0, 0) is the identity. A zeroed xform maps
 *           everything to (0, 0): set it.
 * type:     WL_TEX_*
 * image:    IMAGE: index into the wl_tex_image array (host: wl_texture_set_add_*)
 * pattern:  TILES: WL_TILES_*
 * seed:     TILES_RANDOM: seed of the per-tile hash
 * tile:     TILES: the pitch (tile plus one grout line), in transformed UV units; > 0
 * grout:    TILES: grout line width, centred on the lines u = k tile and v = k tile, same
 *           units; 0 <= grout <= tile (0: no grout; grout >= tile: all grout). The face of
 *           tile (i, j) is [i tile + grout/2, (i+1) tile - grout/2] x (same in v).
 * mix:      TILES_RANDOM: expected fraction of color_b tiles, in [0, 1] */
typedef struct {
  wl_f4 color_a;
  wl_f4 color_b;
  wl_f4 color_grout;
  wl_f4 uv_xform;
  wl_u32 type, image, pattern, seed;
  float tile, grout, mix, pad0;
} wl_texture;

/* One image (and its mip chain) in the packed texel buffer of float4 texels (linear RGBA,
 * sRGB files decoded on the host). 32 bytes.
 * offset:  index (in float4 texels) of level 0's texel (0, 0), the BOTTOM-left one; texel
 *          (x, y) of level 0 is at offset + y * width + x (rows bottom to top)
 * width, height: level 0 size, each >= 1
 * levels:  number of mip levels, >= 1; level l+1 directly follows level l in the buffer and
 *          is max(1, w_l / 2) x max(1, h_l / 2) (integer division), each texel the
 *          area-weighted box average of the level-l texels it covers (host/texture.c)
 * wrap:    WL_TEX_WRAP_*, both axes (LONGITUDE: one mode each) and every level
 * filter:  WL_TEX_FILTER_* (TRILINEAR with levels == 1 is bilinear) */
typedef struct {
  wl_u32 offset, width, height, levels;
  wl_u32 wrap, filter, pad0, pad1;
} wl_tex_image;

/* Every size and offset above, in a fixed order, for the host/device layout test (the
 * X(expr) pattern of wl_layout.h; offsetof is passed in because the device lacks it). */
#define WL_TEXTURE_LAYOUT_LIST(X, offsetof) \
  X(sizeof(wl_texture)) \
  X(offsetof(wl_texture, color_a)) \
  X(offsetof(wl_texture, color_b)) \
  X(offsetof(wl_texture, color_grout)) \
  X(offsetof(wl_texture, uv_xform)) \
  X(offsetof(wl_texture, type)) \
  X(offsetof(wl_texture, image)) \
  X(offsetof(wl_texture, pattern)) \
  X(offsetof(wl_texture, seed)) \
  X(offsetof(wl_texture, tile)) \
  X(offsetof(wl_texture, grout)) \
  X(offsetof(wl_texture, mix)) \
  X(sizeof(wl_tex_image)) \
  X(offsetof(wl_tex_image, offset)) \
  X(offsetof(wl_tex_image, width)) \
  X(offsetof(wl_tex_image, height)) \
  X(offsetof(wl_tex_image, levels)) \
  X(offsetof(wl_tex_image, wrap)) \
  X(offsetof(wl_tex_image, filter))
#define WL_TEXTURE_LAYOUT_COUNT 19

#endif
