/* texture.h: image textures on the host: loading files through OpenImageIO (image.h's
 * wl_image_read_rgba), sRGB decoding, mip levels, and one packed float4 texel buffer plus an
 * array of wl_tex_image descriptors for the kernels (kernels/shared/texture.h). Also small
 * constructors of wl_texture references for materials.
 *
 * Use: wl_texture_set_init(&ts); wl_texture_set_add_file(&ts, &desc, &index, err, n) per
 * image (index goes into wl_texture.image); wl_texture_set_upload(cl, &ts) once; bind
 * ts.images_buf (__global const wl_tex_image *) and ts.texels_buf (__global const float4 *)
 * to the kernels; wl_texture_set_free(cl, &ts) at the end (NULL-safe, also on a partly built
 * set). An empty set uploads 16-byte placeholder buffers so that the arguments still bind.
 *
 * Texels are linear RGBA floats, stored rows bottom to top (texel (x, y) of level 0 at
 * offset + y * width + x, y = 0 the image file's LAST row), so v = 0 is the image's bottom
 * edge: the UV convention of wl_texture_types.h (u right, v up).
 *
 * Errors: functions return CL_SUCCESS, a CL code, or WL_ERR_IO (file missing, unreadable,
 * too large), WL_ERR_SCENE (bad wrap/filter/colour space value), WL_ERR_NOMEM; err (when
 * non-NULL, errn > 0) then holds one line naming the file and the reason, e.g.
 * "tiles.png: cannot open: No such file or directory" or
 * "big.exr: image is 20000x20000 (400000000 pixels), more than the limit of 16777216".
 */
#ifndef WL_TEXTURE_HOST_H
#define WL_TEXTURE_HOST_H
#include <stddef.h>
#include "cl_util.h"
#include "../kernels/shared/wl_texture_types.h"

#define WL_TEX_MAX_SIDE 16384             /* pixels per side of one image */
#define WL_TEX_MAX_TEXELS (1u << 24)      /* default pixel limit of one image (256 MiB) */
#define WL_TEX_MAX_TOTAL (1u << 26)       /* texels of the whole buffer, mips included (1 GiB) */

/* wl_texture_image_desc.colorspace */
#define WL_TEX_CS_AUTO 0   /* sRGB when the file says so (8/16-bit not tagged linear), else linear */
#define WL_TEX_CS_SRGB 1   /* decode RGB with the sRGB curve whatever the file says */
#define WL_TEX_CS_LINEAR 2 /* use the stored values (code / max for integer files) */

/* One image file to load; zero means default (REPEAT, NEAREST, AUTO, WL_TEX_MAX_TEXELS). */
typedef struct {
  const char *path;
  wl_u32 wrap;       /* WL_TEX_WRAP_* */
  wl_u32 filter;     /* WL_TEX_FILTER_*; TRILINEAR builds the mip chain */
  int colorspace;    /* WL_TEX_CS_* */
  size_t max_texels; /* pixels (w*h) of the file at most; 0: WL_TEX_MAX_TEXELS */
} wl_texture_image_desc;

typedef struct {
  wl_tex_image *images; /* num_images descriptors, host copy */
  wl_u32 num_images, cap_images;
  cl_float4 *texels; /* num_texels texels, host copy */
  size_t num_texels, cap_texels;
  cl_mem images_buf, texels_buf; /* device copies after wl_texture_set_upload */
  size_t images_bytes, texels_bytes;
} wl_texture_set;

void wl_texture_set_init(wl_texture_set *ts);
/* Loads d->path (any OpenImageIO format; 1-4+ channels as in wl_image_read_rgba), decodes
 * sRGB colour channels (alpha stays linear), flips the rows to bottom-first, builds the mip
 * chain when d->filter is TRILINEAR and appends it; *index gets the image's index. */
cl_int wl_texture_set_add_file(wl_texture_set *ts, const wl_texture_image_desc *d,
                               wl_u32 *index, char *err, size_t errn);
/* Appends linear RGBA pixels (w*h*4 floats, rows TOP first like image files); same rules. */
cl_int wl_texture_set_add_pixels(wl_texture_set *ts, int w, int h, const float *rgba,
                                 wl_u32 wrap, wl_u32 filter, wl_u32 *index, char *err,
                                 size_t errn);
/* Creates (or re-creates) images_buf and texels_buf from the host copies. */
cl_int wl_texture_set_upload(wl_cl *cl, wl_texture_set *ts);
/* Releases device buffers (cl may be NULL when none was uploaded) and host arrays. */
void wl_texture_set_free(wl_cl *cl, wl_texture_set *ts);

/* IEC 61966-2-1 decode of an encoded value c (e.g. code/255): c <= 0.04045 ? c / 12.92 :
 * ((c + 0.055) / 1.055)^2.4, in double, rounded once to float. */
float wl_texture_srgb_to_linear(float c);
/* Number of mip levels of a w x h image down to 1 x 1 (1 + floor(log2(max(w, h)))). */
wl_u32 wl_texture_mip_levels(int w, int h);
/* Next mip level: dst (max(1, w/2) x max(1, h/2)) from src (w x h), rows in the same order;
 * dst texel (i, j) = the area-weighted mean of src over [i w/w2, (i+1) w/w2) x (same in y)
 * (a 2x2 average for even sizes, fractional weights for odd ones), accumulated in double. */
void wl_texture_downsample(const cl_float4 *src, int w, int h, cl_float4 *dst);

/* wl_texture references for materials (identity uv_xform). */
wl_texture wl_texture_constant(float r, float g, float b);
/* Tiles of pitch tile_uv with grout_uv grout lines; a, b, grout: rgb colours; pattern
 * WL_TILES_*; mix and seed only matter for RANDOM. */
wl_texture wl_texture_tiles(float tile_uv, float grout_uv, const float a[3], const float b[3],
                            const float grout[3], wl_u32 pattern, float mix, wl_u32 seed);
wl_texture wl_texture_image(wl_u32 index);
#endif
