/* film.cl: the film stage. Every path's radiance, final once its last stage has run, goes
 * into the film of its pixel; NaN/Inf samples are counted and dropped. film holds every pass,
 * film_odd the odd passes only: the host's half-buffer error estimate compares the even half
 * (film - film_odd) with the odd half (host/render.c). The film is a sum per pixel, so the
 * order of work in any queue never changes the image. Part of path_trace.cl. */

/* film[pixel] += (radiance, 1); stats[0] counts dropped non-finite samples.
 * From: every path of the tile (terminated, radiance final)   To: film, and film_odd on odd
 * passes */
__kernel void pt_accumulate(__constant wl_frame_params *fp, __global const wl_path *paths,
                            __global float4 *film, __global float4 *film_odd,
                            __global uint *stats) {
  uint i = get_global_id(0);
  if (i >= fp->num_pixels) return;
  float3 L = wl_xyz(paths[i].radiance);
  uint pixel = paths[i].pixel;
  if (!wl_finite3(L)) {
    atomic_inc(&stats[0]); /* the pixel's average is over its finite samples */
    return;
  }
  film[pixel] += (float4)(L, 1.0f);
  if (fp->pass & 1u) film_odd[pixel] += (float4)(L, 1.0f);
}
