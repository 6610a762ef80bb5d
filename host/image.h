/* image.h: writing and reading images; a C API over OpenImageIO (implemented in image_oiio.cpp,
 * the only C++ file in the project).
 *
 * Pixels: w*h*ch linear floats, row-major, top row first, channels interleaved (RGB or RGBA).
 * Every function returns 0 on success and -1 on failure; on failure err (when err != NULL and
 * errn > 0) holds a NUL-terminated one-line message that names the file and the reason, e.g.
 * "out/x.tga: unsupported output format (use .exr, .png or .ppm)". No C++ exception escapes.
 *
 * Output format follows the extension (case-insensitive):
 *   .exr  32-bit float, linear, exactly the values given (NaN/Inf too); attrs become string
 *         metadata ("waterlight:spp" = "100", "waterlight:seconds", "waterlight:seed", ...).
 *   .png  8-bit sRGB: code = round(255 * srgb(clamp(v * 2^exposure_stops, 0, 1))) with the
 *         piecewise IEC 61966-2-1 curve (not gamma 2.2); NaN/Inf become 0 (counting them is
 *         the caller's business). Alpha (ch 4) is written as round(255 * clamp(a, 0, 1)),
 *         linear, without exposure; colour is stored as given (not un-premultiplied).
 *         attrs become tEXt chunks.
 *   .ppm  binary P6, 8-bit sRGB exactly as .png; alpha and attrs are dropped.
 * exposure_stops applies to .png/.ppm only; .exr stays linear and unscaled.
 *
 * Writes are atomic: the image goes to "<dir>/.<name>.tmp<pid>.<ext>" in the target's
 * directory and is rename()d over the target. On any failure the temporary file is removed
 * and an existing target is left untouched. No directories are created: a missing directory
 * is an error.
 */
#ifndef WL_IMAGE_H
#define WL_IMAGE_H
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  const char *key;   /* e.g. "waterlight:spp" */
  const char *value; /* e.g. "100" */
} wl_image_attr;

/* Writes px (w*h*ch floats, ch 3 or 4) to path; attrs may be NULL when nattrs is 0. */
int wl_image_write(const char *path, int w, int h, int ch, const float *px,
                   const wl_image_attr *attrs, int nattrs, float exposure_stops, char *err,
                   size_t errn);

/* Writes an EXR of ch (1..1024) float channels named names[0..ch-1] (px interleaved as
 * above), lossless (zip), atomically as wl_image_write; sync != 0 also fsyncs the file before
 * the rename and the directory after it, so that it survives a crash of the machine (the
 * checkpoints, host/checkpoint.h). A path that is not .exr is an error. */
int wl_image_write_channels(const char *path, int w, int h, int ch, const char *const *names,
                            const float *px, const wl_image_attr *attrs, int nattrs, int sync,
                            char *err, size_t errn);

/* Reads the channels named names[0..nch-1] of the first subimage, which must be w x h, into
 * px (caller's, w*h*nch floats, interleaved in the order of names); a missing channel or
 * another size is an error. */
int wl_image_read_channels(const char *path, int w, int h, int nch, const char *const *names,
                           float *px, char *err, size_t errn);

/* Reads the first subimage of any OIIO-readable file as floats (8-bit formats give code/255,
 * alpha untouched). *px is malloc'd (w*h*ch floats, same layout as above); free() it. ch is
 * whatever the file holds (1 to 4 for the usual formats). On failure *px is NULL. */
int wl_image_read(const char *path, int *w, int *h, int *ch, float **px, char *err,
                  size_t errn);

/* Reads the first subimage as RGBA floats for textures: *px is malloc'd, w*h*4 floats, rows
 * top first (as above); free() it. Channels: 1 -> (Y, Y, Y, 1), 2 -> (Y, Y, Y, A),
 * 3 -> (R, G, B, 1), 4 or more -> the first four. Integer files give code/max (not decoded);
 * *is_srgb (may be NULL) is 1 for an integer-format file whose oiio:ColorSpace is not a
 * linear one (8-bit PNG/JPEG/PPM are sRGB), 0 for float/half files and linear-tagged ones.
 * max_pixels > 0 refuses a file with more than that many pixels (w*h) before reading any
 * pixel: "<path>: image is WxH (N pixels), more than the limit of M". On failure *px is
 * NULL. */
int wl_image_read_rgba(const char *path, size_t max_pixels, int *w, int *h, float **px,
                       int *is_srgb, char *err, size_t errn);

/* Copies the metadata value of key (non-string values formatted as text) into value[n].
 * Missing key, or a value that does not fit in n bytes with its NUL, is an error. */
int wl_image_read_attr(const char *path, const char *key, char *value, size_t n, char *err,
                       size_t errn);

#ifdef __cplusplus
}
#endif
#endif
