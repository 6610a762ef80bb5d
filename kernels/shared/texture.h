/* texture.h: texture lookups on the device (OpenCL C 1.2): the procedural tiles texture
 * (point and box-filtered) and image textures read from one packed buffer of float4 texels
 * (nearest, bilinear, trilinear over host-built mip levels; wrap repeat / clamp / mirror).
 * Structs and constants: shared/wl_texture_types.h; the buffers are built by host/texture.c.
 *
 * Rules for callers:
 * - UV convention: u right, v up, (0,0) = bottom-left corner of an image, (1,1) = top-right
 *   (wl_texture_types.h). tex_eval applies the texture's uv_xform first; the tex_image_* and
 *   tex_tiles_* functions take already transformed coordinates.
 * - `width` is the side of the lookup's square footprint in (untransformed) UV units, e.g.
 *   from ray differentials; 0 means a point lookup. Only TILES (box filter) and IMAGE with
 *   WL_TEX_FILTER_TRILINEAR use it.
 * - Values are linear RGBA (sRGB files are decoded when loaded), never clamped.
 * - Texel coordinates u w beyond +-2^30 are clamped there before the float-to-int conversion
 *   (no undefined behaviour; floats that large have no texel resolution left anyway).
 * - Nothing is bounds-checked on the device: an IMAGE texture's `image` must be below the
 *   number of images uploaded (host/texture.c hands out the indices), and images/texels must
 *   be host/texture.c's buffers (wl_texture_set.images_buf, .texels_buf).
 * - TILES needs tile > 0 (a zero tile gives NaN); validate when parsing scenes.
 * - Include after shared/wl_types.h; no other dependency. Costs nothing unless called (to
 *   compile texture code only for scenes that use textures, guard the include and the calls
 *   with a feature flag in features.c).
 *
 * Typical use in a material (albedo from a texture, footprint from ray differentials or 0):
 *   float4 a = tex_eval(materials_tex[m], tex_images, tex_texels, (float2)(hit_u, hit_v), 0.0f);
 */
#ifndef WL_TEXTURE_H
#define WL_TEXTURE_H
#include "wl_texture_types.h"

/* floor(s) as an int, s clamped to [-2^30, 2^30] first (NaN gives -2^30). */
static inline int tex_floor_i(float s) { return (int)floor(clamp(s, -0x1p30f, 0x1p30f)); }

/* Texel index x in [0, n) for any integer x under wrap mode `wrap` (WL_TEX_WRAP_*; unknown
 * values act as REPEAT). */
static inline int tex_wrap(int x, int n, uint wrap) {
  if (wrap == WL_TEX_WRAP_CLAMP) return clamp(x, 0, n - 1);
  if (wrap == WL_TEX_WRAP_MIRROR) {
    int p = 2 * n, m = x % p;
    if (m < 0) m += p;
    return m < n ? m : p - 1 - m;
  }
  int m = x % n;
  return m < 0 ? m + n : m;
}

/* The mode of each axis: LONGITUDE repeats in x and clamps in y, the others are the same on
 * both. */
static inline uint tex_wrap_x(uint wrap) {
  return wrap == WL_TEX_WRAP_LONGITUDE ? WL_TEX_WRAP_REPEAT : wrap;
}
static inline uint tex_wrap_y(uint wrap) {
  return wrap == WL_TEX_WRAP_LONGITUDE ? WL_TEX_WRAP_CLAMP : wrap;
}

/* Base texel index of mip level `level` (clamped to [0, levels-1]) of im, and its size. */
static inline uint tex_level(wl_tex_image im, int level, int *w, int *h) {
  uint base = im.offset;
  int lw = (int)im.width, lh = (int)im.height;
  int last = min((int)im.levels, (int)WL_TEX_MAX_LEVELS) - 1;
  level = clamp(level, 0, max(last, 0));
  for (int l = 0; l < level; ++l) {
    base += (uint)(lw * lh);
    lw = max(lw / 2, 1);
    lh = max(lh / 2, 1);
  }
  *w = lw;
  *h = lh;
  return base;
}

/* Texel (x, y) (y from the bottom row) of the w x h level at `base`, wrapped. */
static inline float4 tex_texel(__global const float4 *texels, uint base, int w, int h,
                               uint wrap, int x, int y) {
  return texels[base + (uint)(tex_wrap(y, h, tex_wrap_y(wrap)) * w + tex_wrap(x, w, tex_wrap_x(wrap)))];
}

/* Nearest: texel (floor(u w), floor(v h)) of `level`, wrapped. A coordinate exactly on a
 * texel border picks the texel to its right (above). */
static inline float4 tex_image_nearest(__global const float4 *texels, wl_tex_image im,
                                       float2 uv, int level) {
  int w, h;
  uint base = tex_level(im, level, &w, &h);
  return tex_texel(texels, base, w, h, im.wrap, tex_floor_i(uv.x * (float)w),
                   tex_floor_i(uv.y * (float)h));
}

/* Bilinear on `level`: s = u w - 0.5, t = v h - 0.5; the four texels (floor(s) + {0,1},
 * floor(t) + {0,1}), each wrapped, weighted by the fractions of s and t (a texel centre gives
 * that texel exactly when u w - 0.5 is exact in float, e.g. power-of-two sizes). Continuous
 * everywhere, also across the wrap. */
static inline float4 tex_image_bilinear(__global const float4 *texels, wl_tex_image im,
                                        float2 uv, int level) {
  int w, h;
  uint base = tex_level(im, level, &w, &h);
  float s = uv.x * (float)w - 0.5f, t = uv.y * (float)h - 0.5f;
  float s0 = floor(s), t0 = floor(t);
  float fs = s - s0, ft = t - t0;
  int x0 = tex_floor_i(s0), y0 = tex_floor_i(t0);
  uint wx = tex_wrap_x(im.wrap), wy = tex_wrap_y(im.wrap);
  uint xa = (uint)tex_wrap(x0, w, wx), xb = (uint)tex_wrap(x0 + 1, w, wx);
  uint ra = base + (uint)(tex_wrap(y0, h, wy) * w);
  uint rb = base + (uint)(tex_wrap(y0 + 1, h, wy) * w);
  float4 a = texels[ra + xa], b = texels[ra + xb], c = texels[rb + xa], d = texels[rb + xb];
  return mix(mix(a, b, fs), mix(c, d, fs), ft);
}

/* Trilinear: lod = log2(width * max(w, h)) of level 0; lod <= 0 (or width <= 0, NaN): bilinear
 * on level 0; lod >= levels - 1: bilinear on the last level; else the bilinear lookups of
 * levels floor(lod) and floor(lod) + 1 blended by the fraction of lod. */
static inline float4 tex_image_trilinear(__global const float4 *texels, wl_tex_image im,
                                         float2 uv, float width) {
  float lod = log2(width * (float)max(im.width, im.height));
  int last = min((int)im.levels, (int)WL_TEX_MAX_LEVELS) - 1;
  if (!(lod > 0.0f) || last <= 0) return tex_image_bilinear(texels, im, uv, 0);
  if (lod >= (float)last) return tex_image_bilinear(texels, im, uv, last);
  float l0 = floor(lod);
  int l = (int)l0;
  return mix(tex_image_bilinear(texels, im, uv, l), tex_image_bilinear(texels, im, uv, l + 1),
             lod - l0);
}

/* Image `index` of images[] at uv with the image's own filter (unknown filters: bilinear). */
static inline float4 tex_image_lookup(__global const float4 *texels,
                                      __global const wl_tex_image *images, uint index,
                                      float2 uv, float width) {
  wl_tex_image im = images[index];
  if (im.filter == WL_TEX_FILTER_NEAREST) return tex_image_nearest(texels, im, uv, 0);
  if (im.filter == WL_TEX_FILTER_TRILINEAR) return tex_image_trilinear(texels, im, uv, width);
  return tex_image_bilinear(texels, im, uv, 0);
}

/* ---- tiles ---- */

/* The per-tile hash of WL_TILES_RANDOM (lowbias32 of a mix of i, j, seed). Tile (i, j) gets
 * color_b when (hash >> 8) < (uint)(mix * 2^24). The host repeats it bit for bit. */
static inline uint tex_tiles_hash(int i, int j, uint seed) {
  uint h = (uint)i * 0x8da6b343u ^ (uint)j * 0xd8163841u ^ seed * 0xcb1ab31fu;
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}

/* Colour of the face of tile (i, j). */
static inline float4 tex_tiles_color(wl_texture t, int i, int j) {
  if (t.pattern == WL_TILES_CHECKER) return ((i + j) & 1) ? t.color_b : t.color_a;
  if (t.pattern == WL_TILES_RANDOM)
    return (tex_tiles_hash(i, j, t.seed) >> 8) < (uint)(t.mix * 16777216.0f) ? t.color_b
                                                                               : t.color_a;
  return t.color_a;
}

/* Point value at st (transformed UV): tile i = floor(s / tile), f = s - i tile; the point is
 * grout when f < grout/2 or f > tile - grout/2 (in s or in t), else the face of tile (i, j)
 * (face borders belong to the face). */
static inline float4 tex_tiles_point(wl_texture t, float2 st) {
  float p = t.tile, h = 0.5f * t.grout;
  float fi = floor(st.x / p), fj = floor(st.y / p);
  float fu = st.x - fi * p, fv = st.y - fj * p;
  if (fu < h || fu > p - h || fv < h || fv > p - h) return t.color_grout;
  return tex_tiles_color(t, tex_floor_i(fi), tex_floor_i(fj));
}

/* Integral over [0, x] of the face indicator of the even (.x) and odd (.y) tiles along one
 * axis (faces [h, p-h] and [p+h, 2p-h] of every period 2p), divided by nothing. */
static inline float2 tex_tiles_cum(float x, float p, float h) {
  float len = fmax(p - 2.0f * h, 0.0f), n = floor(x / (2.0f * p)), r = x - n * 2.0f * p;
  return (float2)(n * len + clamp(r - h, 0.0f, len), n * len + clamp(r - p - h, 0.0f, len));
}

/* Means over [x - r, x + r] (r > 0) of the even-tile and odd-tile face indicators. x is
 * reduced by a multiple of 2 tile first (parity is 2 tile-periodic), so large x keep their
 * precision relative to the tile. */
static inline float2 tex_tiles_mean1d(float x, float r, float p, float h) {
  x -= 2.0f * p * floor(x / (2.0f * p));
  return (tex_tiles_cum(x + r, p, h) - tex_tiles_cum(x - r, p, h)) / (2.0f * r);
}

/* Fraction of [x - r, x + r] covered by the face [k p + h, (k+1) p - h] (local cell k, x
 * local to cell 0); r <= 0: the indicator of x in that face. */
static inline float tex_tiles_overlap(float x, float r, float p, float h, int k) {
  float lo = (float)k * p + h, hi = (float)(k + 1) * p - h;
  if (!(r > 0.0f)) return (x >= lo && x <= hi) ? 1.0f : 0.0f;
  return fmax(0.0f, fmin(x + r, hi) - fmax(x - r, lo)) / (2.0f * r);
}

/* Box-filtered tiles: the mean of tex_tiles_point over the rectangle [s - rs, s + rs] x
 * [t - rt, t + rt] (half-widths in transformed UV units), in closed form: the grout and face
 * indicators are products of one-axis indicators, so their box integrals are products of
 * one-axis integrals (exact for SOLID and CHECKER at any footprint). RANDOM sums the faces
 * of the <= 4 x 4 tiles the footprint touches exactly; a larger footprint gets the exact
 * grout fraction with the expected face colour (1 - mix) color_a + mix color_b.
 * rs <= 0 and rt <= 0: the point value. */
static inline float4 tex_tiles_box(wl_texture t, float2 st, float rs, float rt) {
  if (!(rs > 0.0f) && !(rt > 0.0f)) return tex_tiles_point(t, st);
  float p = t.tile, h = 0.5f * t.grout;
  if (t.pattern != WL_TILES_RANDOM) {
    float2 eu, ev;
    if (rs > 0.0f) {
      eu = tex_tiles_mean1d(st.x, rs, p, h);
    } else {
      float fi = floor(st.x / p);
      float f = tex_tiles_overlap(st.x - fi * p, 0.0f, p, h, 0);
      eu = (tex_floor_i(fi) & 1) ? (float2)(0.0f, f) : (float2)(f, 0.0f);
    }
    if (rt > 0.0f) {
      ev = tex_tiles_mean1d(st.y, rt, p, h);
    } else {
      float fj = floor(st.y / p);
      float f = tex_tiles_overlap(st.y - fj * p, 0.0f, p, h, 0);
      ev = (tex_floor_i(fj) & 1) ? (float2)(0.0f, f) : (float2)(f, 0.0f);
    }
    float wa, wb;
    if (t.pattern == WL_TILES_CHECKER) {
      wa = eu.x * ev.x + eu.y * ev.y;
      wb = eu.x * ev.y + eu.y * ev.x;
    } else {
      wa = (eu.x + eu.y) * (ev.x + ev.y);
      wb = 0.0f;
    }
    return wa * t.color_a + wb * t.color_b + fmax(1.0f - wa - wb, 0.0f) * t.color_grout;
  }
  float ci = floor(st.x / p), cj = floor(st.y / p);
  float xu = st.x - ci * p, xv = st.y - cj * p;
  float rs0 = fmax(rs, 0.0f), rt0 = fmax(rt, 0.0f);
  int ku0 = tex_floor_i((xu - rs0) / p), ku1 = tex_floor_i((xu + rs0) / p);
  int kv0 = tex_floor_i((xv - rt0) / p), kv1 = tex_floor_i((xv + rt0) / p);
  int i0 = tex_floor_i(ci), j0 = tex_floor_i(cj);
  if (ku1 - ku0 < 4 && kv1 - kv0 < 4) {
    float4 acc = (float4)(0.0f);
    float wf = 0.0f;
    for (int kv = kv0; kv <= kv1; ++kv) {
      float wv = tex_tiles_overlap(xv, rt, p, h, kv);
      if (wv <= 0.0f) continue;
      for (int ku = ku0; ku <= ku1; ++ku) {
        float w = wv * tex_tiles_overlap(xu, rs, p, h, ku);
        if (w <= 0.0f) continue;
        acc += w * tex_tiles_color(t, i0 + ku, j0 + kv);
        wf += w;
      }
    }
    return acc + fmax(1.0f - wf, 0.0f) * t.color_grout;
  }
  float fu = rs > 0.0f ? dot(tex_tiles_mean1d(st.x, rs, p, h), (float2)(1.0f))
                       : tex_tiles_overlap(xu, 0.0f, p, h, 0);
  float fv = rt > 0.0f ? dot(tex_tiles_mean1d(st.y, rt, p, h), (float2)(1.0f))
                       : tex_tiles_overlap(xv, 0.0f, p, h, 0);
  float wf = fu * fv;
  return wf * mix(t.color_a, t.color_b, t.mix) + (1.0f - wf) * t.color_grout;
}

/* ---- the one entry point for materials ---- */

/* Value of texture t at uv with a square footprint of side `width` (UV units, 0 = point):
 * st = (su u + ou, sv v + ov) from t.uv_xform; TILES: tex_tiles_box with half-widths
 * width |su| / 2, width |sv| / 2; IMAGE: tex_image_lookup of image t.image with footprint
 * width * max(|su|, |sv|); NONE (and unknown types): t.color_a. images/texels may be any
 * valid buffers when no IMAGE texture is evaluated. */
static inline float4 tex_eval(wl_texture t, __global const wl_tex_image *images,
                              __global const float4 *texels, float2 uv, float width) {
  float su = t.uv_xform.x, sv = t.uv_xform.y;
  float2 st = (float2)(su * uv.x + t.uv_xform.z, sv * uv.y + t.uv_xform.w);
  if (t.type == WL_TEX_TILES)
    return tex_tiles_box(t, st, 0.5f * width * fabs(su), 0.5f * width * fabs(sv));
  if (t.type == WL_TEX_IMAGE)
    return tex_image_lookup(texels, images, t.image, st, width * fmax(fabs(su), fabs(sv)));
  return t.color_a;
}

#endif
