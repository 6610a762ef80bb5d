/* texture_test.cl: thin entry points over shared/texture.h for tests/test_texture.c and
 * tools/bench_texture.c. One lookup per work-item, plain float4 results. */
#include "shared/wl_types.h"
#include "shared/texture.h"

#define TEX_DEV_OFFSETOF(type, field) ((uint)((size_t)&(((type *)0)->field)))
#define TEX_STORE(x) out[1 + n++] = (uint)(x);
/* out[0] = number of entries, then WL_TEXTURE_LAYOUT_LIST as the device compiler sees it. */
__kernel void t_tex_layout(__global uint *out) {
  if (get_global_id(0) != 0) return;
  uint n = 0;
  WL_TEXTURE_LAYOUT_LIST(TEX_STORE, TEX_DEV_OFFSETOF)
  out[0] = n;
}

/* Image `index` at q[i] = (u, v, width, level) through one function, by `mode`:
 * 0 tex_image_lookup (the image's filter, footprint width), 1 tex_image_nearest at level,
 * 2 tex_image_bilinear at level, 3 tex_image_trilinear (width), 4 tex_texel at integer
 * coordinates (x, y) = (u, v) of level (wrap applied). */
__kernel void t_tex_image(__global const float4 *texels, __global const wl_tex_image *images,
                          uint index, uint mode, __global const float4 *q, uint n,
                          __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float4 a = q[i];
  wl_tex_image im = images[index];
  float2 uv = (float2)(a.x, a.y);
  float4 r;
  if (mode == 0u) {
    r = tex_image_lookup(texels, images, index, uv, a.z);
  } else if (mode == 1u) {
    r = tex_image_nearest(texels, im, uv, (int)a.w);
  } else if (mode == 2u) {
    r = tex_image_bilinear(texels, im, uv, (int)a.w);
  } else if (mode == 3u) {
    r = tex_image_trilinear(texels, im, uv, a.z);
  } else {
    int w, h;
    uint base = tex_level(im, (int)a.w, &w, &h);
    r = tex_texel(texels, base, w, h, im.wrap, (int)a.x, (int)a.y);
  }
  out[i] = r;
}

/* tex_eval of *tex at q[i] = (u, v, width, -). */
__kernel void t_tex_eval(__global const wl_texture *tex, __global const wl_tex_image *images,
                         __global const float4 *texels, __global const float4 *q, uint n,
                         __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float4 a = q[i];
  out[i] = tex_eval(*tex, images, texels, (float2)(a.x, a.y), a.z);
}

/* Bench: `reps` lookups per work-item, summed (so nothing is optimized away); one float4 per
 * item. Item i starts at p.xy + (i % 1024, i / 1024) * p.z (p.z >= 0: coherent, neighbouring
 * items at neighbouring points) or, p.z < 0, at a hashed point of [0, 1)^2 (scattered); each
 * rep steps by (0.0137, 0.0071); p.w is the footprint width. */
__kernel void t_tex_bench(__global const wl_texture *tex, __global const wl_tex_image *images,
                          __global const float4 *texels, float4 p, uint reps, uint n,
                          __global float4 *out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  wl_texture t = *tex;
  float4 acc = (float4)(0.0f);
  float u, v;
  if (p.z >= 0.0f) {
    u = p.x + (float)(i & 1023u) * p.z;
    v = p.y + (float)(i >> 10) * p.z;
  } else {
    u = (float)(tex_tiles_hash((int)i, 1, 2u) >> 8) * 0x1p-24f;
    v = (float)(tex_tiles_hash((int)i, 2, 3u) >> 8) * 0x1p-24f;
  }
  for (uint r = 0; r < reps; ++r) {
    acc += tex_eval(t, images, texels, (float2)(u, v), p.w);
    u += 0.0137f;
    v += 0.0071f;
  }
  out[i] = acc;
}
