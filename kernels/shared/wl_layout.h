/* wl_layout.h: one list of every size and offset of the shared structs (wl_types.h), in a
 * fixed order. The host fills it with C's sizeof/offsetof (host/layout.c), the device with the
 * OpenCL compiler's (kernels/tests/layout_probe.cl); tests/test_layout.c compares the two lists.
 * The list is written once here, so the two sides cannot drift apart. */
#ifndef WL_LAYOUT_H
#define WL_LAYOUT_H
#define WL_LAYOUT_LIST(X, offsetof) \
  X(sizeof(wl_material)) \
  X(offsetof(wl_material, albedo)) \
  X(offsetof(wl_material, spec)) \
  X(offsetof(wl_material, emission)) \
  X(offsetof(wl_material, type)) \
  X(offsetof(wl_material, distribution)) \
  X(offsetof(wl_material, flags)) \
  X(offsetof(wl_material, ior_in)) \
  X(offsetof(wl_material, ior_out)) \
  X(offsetof(wl_material, roughness)) \
  X(offsetof(wl_material, phong_n)) \
  X(offsetof(wl_material, ks)) \
  X(offsetof(wl_material, kd)) \
  X(offsetof(wl_material, kts)) \
  X(offsetof(wl_material, ktd)) \
  X(offsetof(wl_material, albedo_tex)) \
  X(offsetof(wl_material, medium_in)) \
  X(offsetof(wl_material, medium_out)) \
  X(offsetof(wl_material, emission_tex)) \
  X(sizeof(wl_light)) \
  X(offsetof(wl_light, p0)) \
  X(offsetof(wl_light, e1)) \
  X(offsetof(wl_light, e2)) \
  X(offsetof(wl_light, n_area)) \
  X(offsetof(wl_light, radiance)) \
  X(offsetof(wl_light, type)) \
  X(offsetof(wl_light, prim)) \
  X(offsetof(wl_light, power)) \
  X(offsetof(wl_light, medium)) \
  X(sizeof(wl_photon)) \
  X(offsetof(wl_photon, pos)) \
  X(offsetof(wl_photon, power)) \
  X(sizeof(wl_estimate_params)) \
  X(offsetof(wl_estimate_params, n_gmap)) \
  X(offsetof(wl_estimate_params, final_gather)) \
  X(offsetof(wl_estimate_params, max_r2)) \
  X(offsetof(wl_estimate_params, vol_r)) \
  X(offsetof(wl_estimate_params, vol_steps)) \
  X(offsetof(wl_estimate_params, alpha)) \
  X(sizeof(wl_photon_params)) \
  X(offsetof(wl_photon_params, scene_sphere)) \
  X(offsetof(wl_photon_params, target_sphere)) \
  X(offsetof(wl_photon_params, target_lo)) \
  X(offsetof(wl_photon_params, target_hi)) \
  X(offsetof(wl_photon_params, first)) \
  X(offsetof(wl_photon_params, map)) \
  X(offsetof(wl_photon_params, seed)) \
  X(offsetof(wl_photon_params, pass)) \
  X(sizeof(wl_vpoint)) \
  X(offsetof(wl_vpoint, nn)) \
  X(offsetof(wl_vpoint, weight)) \
  X(sizeof(wl_tri)) \
  X(offsetof(wl_tri, v0)) \
  X(offsetof(wl_tri, v1)) \
  X(offsetof(wl_tri, v2)) \
  X(offsetof(wl_tri, mat)) \
  X(sizeof(wl_bvh4_node)) \
  X(offsetof(wl_bvh4_node, min_x)) \
  X(offsetof(wl_bvh4_node, max_x)) \
  X(offsetof(wl_bvh4_node, min_y)) \
  X(offsetof(wl_bvh4_node, max_y)) \
  X(offsetof(wl_bvh4_node, min_z)) \
  X(offsetof(wl_bvh4_node, max_z)) \
  X(offsetof(wl_bvh4_node, child)) \
  X(sizeof(wl_tri4)) \
  X(offsetof(wl_tri4, v0x)) \
  X(offsetof(wl_tri4, v1x)) \
  X(offsetof(wl_tri4, v2x)) \
  X(offsetof(wl_tri4, v2z)) \
  X(offsetof(wl_tri4, prim)) \
  X(sizeof(wl_frame_params)) \
  X(offsetof(wl_frame_params, cam_pos)) \
  X(offsetof(wl_frame_params, cam_u)) \
  X(offsetof(wl_frame_params, cam_v)) \
  X(offsetof(wl_frame_params, cam_w)) \
  X(offsetof(wl_frame_params, scene_min)) \
  X(offsetof(wl_frame_params, scene_max)) \
  X(offsetof(wl_frame_params, background)) \
  X(offsetof(wl_frame_params, sheet_lo)) \
  X(offsetof(wl_frame_params, sheet_hi)) \
  X(offsetof(wl_frame_params, width)) \
  X(offsetof(wl_frame_params, height)) \
  X(offsetof(wl_frame_params, spp)) \
  X(offsetof(wl_frame_params, seed)) \
  X(offsetof(wl_frame_params, max_depth)) \
  X(offsetof(wl_frame_params, rr_depth)) \
  X(offsetof(wl_frame_params, num_lights)) \
  X(offsetof(wl_frame_params, num_tris)) \
  X(offsetof(wl_frame_params, pass)) \
  X(offsetof(wl_frame_params, num_pixels)) \
  X(offsetof(wl_frame_params, first_pixel)) \
  X(offsetof(wl_frame_params, num_area_lights)) \
  X(offsetof(wl_frame_params, total_light_power)) \
  X(offsetof(wl_frame_params, scene_scale)) \
  X(offsetof(wl_frame_params, env_tex)) \
  X(offsetof(wl_frame_params, camera_medium)) \
  X(offsetof(wl_frame_params, num_sheets)) \
  X(sizeof(wl_path)) \
  X(offsetof(wl_path, org)) \
  X(offsetof(wl_path, dir)) \
  X(offsetof(wl_path, beta)) \
  X(offsetof(wl_path, radiance)) \
  X(offsetof(wl_path, t)) \
  X(offsetof(wl_path, u)) \
  X(offsetof(wl_path, v)) \
  X(offsetof(wl_path, prim)) \
  X(offsetof(wl_path, pixel)) \
  X(offsetof(wl_path, depth)) \
  X(offsetof(wl_path, flags)) \
  X(offsetof(wl_path, medium)) \
  X(sizeof(wl_shadow)) \
  X(offsetof(wl_shadow, org)) \
  X(offsetof(wl_shadow, dir)) \
  X(offsetof(wl_shadow, contrib)) \
  X(sizeof(wl_ray)) \
  X(offsetof(wl_ray, org)) \
  X(offsetof(wl_ray, dir)) \
  X(sizeof(wl_hit)) \
  X(offsetof(wl_hit, t)) \
  X(offsetof(wl_hit, u)) \
  X(offsetof(wl_hit, v)) \
  X(offsetof(wl_hit, prim))
#endif
