/* camera.cl: the camera stage. pt_generate starts one path per pixel of a tile: the pixel
 * position is sample `pass` of `spp` of a correlated multi-jittered pattern per pixel
 * (rng_cmj), the ray a pinhole camera's through it, with the ray cone's width and spread
 * (surface.h) in org.w and dir.w. Part of path_trace.cl. */

/* Path number i of the image -> pixel, in 8x8 blocks along 8-row strips (edge blocks and
 * the last strip narrower), so the paths of one work-group are close on screen and their
 * rays and hits share caches. A permutation of [0, width*height). */
static inline uint2 pt_pixel_of(uint i, uint w, uint h) {
  uint strip = i / (8u * w);
  uint j = i - strip * 8u * w;
  uint sh = min(8u, h - strip * 8u);
  uint block = j / (8u * sh);
  uint bx0 = block * 8u, bw = min(8u, w - bx0);
  uint k = j - block * 8u * sh;
  return (uint2)(bx0 + k % bw, strip * 8u + k / bw);
}

/* From: host (a tile: paths [first_pixel, first_pixel + num_pixels) of the image)
 * To:   the ray queue, every path (q_idx[i] = i: pt_intersect_camera relies on it); sppm
 *       also clears each path's visible point (weight 0: none yet) */
__kernel void pt_generate(__constant wl_frame_params *fp, __global wl_path *paths,
                          __global uint *q_idx
#if WL_HAS_VISIBLE_POINTS
                          , __global wl_vpoint *vps
#endif
                          ) {
  uint i = get_global_id(0);
  if (i >= fp->num_pixels) return;
  uint2 pxy = pt_pixel_of(fp->first_pixel + i, fp->width, fp->height);
  uint px = pxy.x, py = pxy.y;
  uint pixel = py * fp->width + px;
  float2 j = rng_cmj(fp->pass, fp->spp, rng_hash(pixel ^ rng_hash(fp->seed)));
  float sx = 2.0f * ((float)px + j.x) / (float)fp->width - 1.0f;
  float sy = 1.0f - 2.0f * ((float)py + j.y) / (float)fp->height;
  float3 d = normalize(wl_xyz(fp->cam_w) + sx * wl_xyz(fp->cam_u) + sy * wl_xyz(fp->cam_v));
  wl_path p;
  p.org = (float4)(wl_xyz(fp->cam_pos), 0.0f); /* w: the ray cone's width (surface.h) */
  p.dir = (float4)(d, 2.0f * length(wl_xyz(fp->cam_v)) / (float)fp->height); /* its spread */
  p.beta = (float4)(1.0f, 1.0f, 1.0f, 0.0f);
  p.radiance = (float4)(0.0f, 0.0f, 0.0f, 1.0f); /* w: the path's eta^2 (path.h) */
  p.t = WL_INF; p.u = 0.0f; p.v = 0.0f; p.prim = PT_MISS;
  p.pixel = pixel; p.depth = 0u; p.flags = WL_PATHF_SPECULAR; p.medium = fp->camera_medium;
  paths[i] = p;
  q_idx[i] = i;
#if WL_HAS_VISIBLE_POINTS
  vps[i].weight = (float4)(0.0f);
#endif
}
