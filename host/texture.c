/* texture.c: see texture.h. */
#include "texture.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image.h"

_Static_assert(sizeof(wl_texture) == 96, "wl_texture layout changed: update wl_texture_types.h");
_Static_assert(offsetof(wl_texture, color_b) == 16, "wl_texture vectors first");
_Static_assert(offsetof(wl_texture, color_grout) == 32, "wl_texture vectors first");
_Static_assert(offsetof(wl_texture, uv_xform) == 48, "wl_texture vectors first");
_Static_assert(offsetof(wl_texture, type) == 64, "wl_texture scalars after the vectors");
_Static_assert(offsetof(wl_texture, tile) == 80, "wl_texture tile params");
_Static_assert(sizeof(wl_tex_image) == 32, "wl_tex_image layout changed: update wl_texture_types.h");
_Static_assert(offsetof(wl_tex_image, wrap) == 16, "wl_tex_image wrap/filter in the 2nd row");
_Static_assert(WL_TEX_MAX_TOTAL <= UINT32_MAX, "wl_tex_image.offset is a 32-bit texel index");
_Static_assert(sizeof(cl_float4) == 4 * sizeof(float), "rows are copied as packed floats");

static cl_int tex_fail(char *err, size_t errn, cl_int code, const char *path, const char *msg) {
  if (err && errn > 0) snprintf(err, errn, "%s: %s", path && *path ? path : "(pixels)", msg);
  return code;
}

void wl_texture_set_init(wl_texture_set *ts) { memset(ts, 0, sizeof *ts); }

float wl_texture_srgb_to_linear(float c) {
  double x = c;
  return (float)(x <= 0.04045 ? x / 12.92 : pow((x + 0.055) / 1.055, 2.4));
}

wl_u32 wl_texture_mip_levels(int w, int h) {
  wl_u32 n = 1;
  while (w > 1 || h > 1) {
    w = w > 1 ? w / 2 : 1;
    h = h > 1 ? h / 2 : 1;
    ++n;
  }
  return n;
}

/* Weight of source texel k in destination texel i along one axis of ratio r = n / n2:
 * |[k, k+1) n [i r, (i+1) r)| / r. */
static double tex_box_weight(int k, int i, double r) {
  double lo = fmax((double)k, i * r), hi = fmin((double)k + 1.0, (i + 1) * r);
  return hi > lo ? (hi - lo) / r : 0.0;
}

void wl_texture_downsample(const cl_float4 *src, int w, int h, cl_float4 *dst) {
  int w2 = w > 1 ? w / 2 : 1, h2 = h > 1 ? h / 2 : 1;
  if ((w % 2 == 0 || w == 1) && (h % 2 == 0 || h == 1)) {
    /* even sizes (or 1): each destination texel is the plain mean of its 2x2 (2x1, 1x2)
     * source block; the same weights as the general path below, without computing them */
    int sx = w > 1 ? 2 : 1, sy = h > 1 ? 2 : 1;
    double scale = 1.0 / (sx * sy);
    for (int j = 0; j < h2; ++j)
      for (int i = 0; i < w2; ++i) {
        double acc[4] = {0, 0, 0, 0};
        for (int l = 0; l < sy; ++l)
          for (int k = 0; k < sx; ++k) {
            const cl_float4 *s = &src[(size_t)(j * sy + l) * (size_t)w + (size_t)(i * sx + k)];
            for (int c = 0; c < 4; ++c) acc[c] += s->s[c];
          }
        for (int c = 0; c < 4; ++c)
          dst[(size_t)j * (size_t)w2 + (size_t)i].s[c] = (float)(acc[c] * scale);
      }
    return;
  }
  double rx = (double)w / w2, ry = (double)h / h2;
  for (int j = 0; j < h2; ++j) {
    int l0 = (int)floor(j * ry), l1 = (int)ceil((j + 1) * ry);
    if (l1 > h) l1 = h;
    for (int i = 0; i < w2; ++i) {
      int k0 = (int)floor(i * rx), k1 = (int)ceil((i + 1) * rx);
      if (k1 > w) k1 = w;
      double acc[4] = {0, 0, 0, 0};
      for (int l = l0; l < l1; ++l) {
        double wy = tex_box_weight(l, j, ry);
        if (wy <= 0.0) continue;
        for (int k = k0; k < k1; ++k) {
          double wt = wy * tex_box_weight(k, i, rx);
          const cl_float4 *s = &src[(size_t)l * (size_t)w + (size_t)k];
          for (int c = 0; c < 4; ++c) acc[c] += wt * s->s[c];
        }
      }
      for (int c = 0; c < 4; ++c) dst[(size_t)j * (size_t)w2 + (size_t)i].s[c] = (float)acc[c];
    }
  }
}

/* Grows ts->texels to hold `more` texels beyond num_texels. */
static int tex_reserve(wl_texture_set *ts, size_t more) {
  if (ts->num_texels + more <= ts->cap_texels) return 0;
  size_t cap = ts->cap_texels ? ts->cap_texels : 256;
  while (cap < ts->num_texels + more) cap *= 2;
  cl_float4 *t = realloc(ts->texels, cap * sizeof *t);
  if (!t) return -1;
  ts->texels = t;
  ts->cap_texels = cap;
  return 0;
}

/* Appends a w x h RGBA image (rows top first in rgba). srgb: decode RGB. */
static cl_int tex_add(wl_texture_set *ts, const char *path, int w, int h, const float *rgba,
                      int srgb, wl_u32 wrap, wl_u32 filter, wl_u32 *index, char *err,
                      size_t errn) {
  char msg[256];
  if (wrap >= WL_TEX_WRAP_COUNT && wrap != WL_TEX_WRAP_LONGITUDE) {
    snprintf(msg, sizeof msg, "unknown wrap mode %u", (unsigned)wrap);
    return tex_fail(err, errn, WL_ERR_SCENE, path, msg);
  }
  if (filter >= WL_TEX_FILTER_COUNT) {
    snprintf(msg, sizeof msg, "unknown filter %u", (unsigned)filter);
    return tex_fail(err, errn, WL_ERR_SCENE, path, msg);
  }
  if (w <= 0 || h <= 0 || w > WL_TEX_MAX_SIDE || h > WL_TEX_MAX_SIDE || !rgba) {
    snprintf(msg, sizeof msg, "image is %dx%d, outside 1..%d per side", w, h, WL_TEX_MAX_SIDE);
    return tex_fail(err, errn, WL_ERR_IO, path, msg);
  }
  wl_u32 levels = filter == WL_TEX_FILTER_TRILINEAR ? wl_texture_mip_levels(w, h) : 1u;
  size_t total = 0;
  for (int l = 0, lw = w, lh = h; l < (int)levels; ++l) {
    total += (size_t)lw * (size_t)lh;
    lw = lw > 1 ? lw / 2 : 1;
    lh = lh > 1 ? lh / 2 : 1;
  }
  if (ts->num_texels + total > WL_TEX_MAX_TOTAL) {
    snprintf(msg, sizeof msg, "%zu more texels would exceed the texture buffer limit of %u",
             total, (unsigned)WL_TEX_MAX_TOTAL);
    return tex_fail(err, errn, WL_ERR_IO, path, msg);
  }
  if (ts->num_images == ts->cap_images) {
    wl_u32 cap = ts->cap_images ? 2 * ts->cap_images : 8;
    wl_tex_image *im = realloc(ts->images, cap * sizeof *im);
    if (!im) return tex_fail(err, errn, WL_ERR_NOMEM, path, "out of memory");
    ts->images = im;
    ts->cap_images = cap;
  }
  if (tex_reserve(ts, total) != 0) return tex_fail(err, errn, WL_ERR_NOMEM, path, "out of memory");
  float lut[256];
  if (srgb)
    for (int i = 0; i < 256; ++i) lut[i] = wl_texture_srgb_to_linear((float)(i / 255.0));
  cl_float4 *base = ts->texels + ts->num_texels;
  for (int y = 0; y < h; ++y) {
    const float *row = rgba + (size_t)(h - 1 - y) * (size_t)w * 4;
    if (!srgb) { /* a cl_float4 is 4 packed floats: the row as it is */
      memcpy(&base[(size_t)y * (size_t)w], row, (size_t)w * sizeof(cl_float4));
      continue;
    }
    for (int x = 0; x < w; ++x) {
      cl_float4 *t = &base[(size_t)y * (size_t)w + (size_t)x];
      for (int c = 0; c < 4; ++c) {
        float v = row[4 * x + c];
        if (srgb && c < 3) {
          /* exact 8-bit codes go through the table, anything else through the formula */
          double code = (double)v * 255.0, r = floor(code + 0.5);
          v = (fabs(code - r) < 1e-4 && r >= 0.0 && r <= 255.0) ? lut[(int)r]
                                                                : wl_texture_srgb_to_linear(v);
        }
        t->s[c] = v;
      }
    }
  }
  cl_float4 *lev = base;
  for (int l = 1, lw = w, lh = h; l < (int)levels; ++l) {
    cl_float4 *next = lev + (size_t)lw * (size_t)lh;
    wl_texture_downsample(lev, lw, lh, next);
    lev = next;
    lw = lw > 1 ? lw / 2 : 1;
    lh = lh > 1 ? lh / 2 : 1;
  }
  wl_tex_image *im = &ts->images[ts->num_images];
  memset(im, 0, sizeof *im);
  im->offset = (wl_u32)ts->num_texels;
  im->width = (wl_u32)w;
  im->height = (wl_u32)h;
  im->levels = levels;
  im->wrap = wrap;
  im->filter = filter;
  ts->num_texels += total;
  if (index) *index = ts->num_images;
  ++ts->num_images;
  return CL_SUCCESS;
}

cl_int wl_texture_set_add_pixels(wl_texture_set *ts, int w, int h, const float *rgba,
                                 wl_u32 wrap, wl_u32 filter, wl_u32 *index, char *err,
                                 size_t errn) {
  return tex_add(ts, NULL, w, h, rgba, 0, wrap, filter, index, err, errn);
}

cl_int wl_texture_set_add_file(wl_texture_set *ts, const wl_texture_image_desc *d,
                               wl_u32 *index, char *err, size_t errn) {
  if (!d || !d->path || !*d->path) return tex_fail(err, errn, WL_ERR_SCENE, "", "no texture path given");
  if (d->colorspace < WL_TEX_CS_AUTO || d->colorspace > WL_TEX_CS_LINEAR) {
    char msg[64];
    snprintf(msg, sizeof msg, "unknown colour space %d", d->colorspace);
    return tex_fail(err, errn, WL_ERR_SCENE, d->path, msg);
  }
  if ((d->wrap >= WL_TEX_WRAP_COUNT && d->wrap != WL_TEX_WRAP_LONGITUDE) || d->filter >= WL_TEX_FILTER_COUNT) /* before reading */
    return tex_add(ts, d->path, 1, 1, NULL, 0, d->wrap, d->filter, index, err, errn);
  size_t max = d->max_texels ? d->max_texels : WL_TEX_MAX_TEXELS;
  int w = 0, h = 0, is_srgb = 0;
  float *px = NULL;
  if (wl_image_read_rgba(d->path, max, &w, &h, &px, &is_srgb, err, errn) != 0) return WL_ERR_IO;
  int srgb = d->colorspace == WL_TEX_CS_SRGB || (d->colorspace == WL_TEX_CS_AUTO && is_srgb);
  cl_int e = tex_add(ts, d->path, w, h, px, srgb, d->wrap, d->filter, index, err, errn);
  free(px);
  return e;
}

static void tex_release_bufs(wl_cl *cl, wl_texture_set *ts) {
  if (ts->images_buf) wl_cl_release(cl, &ts->images_buf, ts->images_bytes);
  if (ts->texels_buf) wl_cl_release(cl, &ts->texels_buf, ts->texels_bytes);
  ts->images_buf = ts->texels_buf = NULL;
  ts->images_bytes = ts->texels_bytes = 0;
}

cl_int wl_texture_set_upload(wl_cl *cl, wl_texture_set *ts) {
  cl_int err = CL_SUCCESS;
  tex_release_bufs(cl, ts);
  size_t ib = (size_t)ts->num_images * sizeof(wl_tex_image);
  size_t tb = ts->num_texels * sizeof(cl_float4);
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, ib, ts->images, &ts->images_buf));
  ts->images_bytes = ib ? ib : 16;
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, tb, ts->texels, &ts->texels_buf));
  ts->texels_bytes = tb ? tb : 16;
  return CL_SUCCESS;
fail:
  tex_release_bufs(cl, ts);
  return err;
}

void wl_texture_set_free(wl_cl *cl, wl_texture_set *ts) {
  if (!ts) return;
  if (cl) tex_release_bufs(cl, ts);
  free(ts->images);
  free(ts->texels);
  memset(ts, 0, sizeof *ts);
}

static wl_texture tex_base(wl_u32 type) {
  wl_texture t;
  memset(&t, 0, sizeof t);
  t.type = type;
  t.uv_xform.s[0] = 1.0f;
  t.uv_xform.s[1] = 1.0f;
  return t;
}

wl_texture wl_texture_constant(float r, float g, float b) {
  wl_texture t = tex_base(WL_TEX_NONE);
  t.color_a.s[0] = r;
  t.color_a.s[1] = g;
  t.color_a.s[2] = b;
  t.color_a.s[3] = 1.0f;
  return t;
}

wl_texture wl_texture_tiles(float tile_uv, float grout_uv, const float a[3], const float b[3],
                            const float grout[3], wl_u32 pattern, float mix, wl_u32 seed) {
  wl_texture t = tex_base(WL_TEX_TILES);
  for (int c = 0; c < 3; ++c) {
    t.color_a.s[c] = a[c];
    t.color_b.s[c] = b[c];
    t.color_grout.s[c] = grout[c];
  }
  t.color_a.s[3] = t.color_b.s[3] = t.color_grout.s[3] = 1.0f;
  t.tile = tile_uv;
  t.grout = grout_uv;
  t.pattern = pattern;
  t.mix = mix;
  t.seed = seed;
  return t;
}

wl_texture wl_texture_image(wl_u32 index) {
  wl_texture t = tex_base(WL_TEX_IMAGE);
  t.image = index;
  return t;
}
