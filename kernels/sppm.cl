/* sppm.cl: stochastic progressive photon mapping's per-pass update. The camera paths of a
 * pass leave a visible point at their first diffuse vertex (pm_shade_path); after the pass's
 * photon map is built, sppm_gather folds its photons near each visible point into that pixel's
 * statistics and shrinks its radius. Part of path_trace.cl (sppm only). */

/* SPPM update of one pixel from this pass's photons (Hachisuka & Jensen 2009, eqs. 6-9):
 * M photons within R (nmap: the pass's map size), N' = N + alpha M, R' = R sqrt(N' / (N + M)),
 * tau' = (tau + weight f Phi_M) (R' / R)^2. stats[pixel] = (tau rgb, N), radius[pixel] = R.
 * The pixel's photon radiance after P passes is tau / (pi R^2 P) (host/sppm.c).
 * From: the visible points of the tile (pt_shade, pm_shade_path)   To: stats, radius */
__kernel void sppm_gather(__constant wl_frame_params *fp, __global const wl_material *materials,
                          __global const wl_path *paths, __global const wl_vpoint *vps,
                          __global const wl_photon *map, uint nmap,
                          __constant wl_estimate_params *ep, __global float4 *stats,
                          __global float *radius) {
  const float alpha = ep->alpha;
  uint i = get_global_id(0);
  if (i >= fp->num_pixels) return;
  wl_vpoint vp = vps[i];
  if (!(vp.weight.w > 0.0f)) return;
  uint pixel = paths[i].pixel;
  float R = radius[pixel];
  float4 st = stats[pixel];
  wl_material full = materials[as_uint(vp.x.w)];
  wl_material mat = pm_part(&full, 0);
  float3 x = wl_xyz(vp.x), nn = wl_xyz(vp.nn), sum, phi;
  const uint mask = kd_depth_mask(WL_PHF_ANY, as_uint(vp.nn.w)); /* pm_shade_path's limit */
  uint M = kd_radius_sum(map, nmap, x, nn, 0.0f, R * R, mask, &sum);
  phi = pm_diffuse_f(&mat, nn, nn) * sum;
  if (pm_two_sided(&mat)) {
    M += kd_radius_sum(map, nmap, x, -nn, 0.0f, R * R, mask, &sum);
    phi += pm_diffuse_f(&mat, nn, -nn) * sum;
  }
  if (M == 0u) return;
  float N = st.w, Nn = N + alpha * (float)M;
  float ratio = Nn / (N + (float)M);
  float3 tau = (wl_xyz(st) + wl_xyz(vp.weight) * phi) * ratio;
  stats[pixel] = (float4)(wl_finite3(tau) ? tau : wl_xyz(st), Nn);
  radius[pixel] = R * sqrt(ratio);
}
