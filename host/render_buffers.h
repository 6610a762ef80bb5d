/* render_buffers.h: every device buffer of a render, declared once.
 *
 * WL_BUFFER_LIST(X) has one entry X(name, kind, estimate) a buffer. From it come the handles
 * (wl_buffers: b->name, and b->all[WL_BUF_name]), the names in the stats (wl_buffer_names:
 * "name"), the memory estimate (render_setup.c: the estimates summed by kind) and the release
 * loop. No buffer is known by a number anywhere else: code names it, WL_BUF_name when it
 * needs its slot.
 *
 * kind: GEOMETRY, FILM, QUEUES or PHOTONS (the four figures of the over-budget message), or
 * BORROWED for a buffer another module owns and releases (the texture set's two).
 * estimate: the bytes the render will allocate, an expression in the sizes z
 * (wl_buffer_sizes); 0 for a buffer the scene does not need. The photon stores grow on
 * demand (photon_pass.c), so theirs is an estimate: about one photon per emitted photon and
 * bounce (global) or per emitted photon (caustic), times 2 for the store's doubling.
 *
 * The order is the stats' order; appending keeps older stats files readable. */
#ifndef WL_RENDER_BUFFERS_H
#define WL_RENDER_BUFFERS_H

#define WL_MAX1(n) ((n) ? (double)(n) : 1.0)

#define WL_BUFFER_LIST(X)                                                                  \
  X(frame_params, GEOMETRY, sizeof(wl_frame_params))                                        \
  X(bvh_nodes, GEOMETRY, z->bvh_nodes * (double)sizeof(wl_bvh4_node))                       \
  X(bvh_packets, GEOMETRY, z->bvh_packets * (double)sizeof(wl_tri4))                        \
  X(triangles, GEOMETRY, z->tris * (double)sizeof(wl_tri))                                  \
  X(positions, GEOMETRY, z->verts * (double)sizeof(wl_f4))                                  \
  X(normals, GEOMETRY, z->verts * (double)sizeof(wl_f4))                                    \
  X(materials, GEOMETRY, z->materials * (double)sizeof(wl_material))                        \
  X(lights, GEOMETRY, z->lights * (double)sizeof(wl_light))                                 \
  X(light_cdf, GEOMETRY, z->cdf_floats * sizeof(float))                                     \
  X(prim_light, GEOMETRY, WL_MAX1(z->tris) * sizeof(wl_u32))                                \
  X(paths, QUEUES, z->batch * (double)sizeof(wl_path))                                      \
  X(queue_a, QUEUES, z->batch * (double)sizeof(wl_u32))                                     \
  X(queue_b, QUEUES, z->batch * (double)sizeof(wl_u32))                                     \
  X(count_a, QUEUES, sizeof(wl_u32))                                                        \
  X(count_b, QUEUES, sizeof(wl_u32))                                                        \
  X(shadow_rays, QUEUES, z->tile * (double)sizeof(wl_shadow))                               \
  X(shadow_count, QUEUES, sizeof(wl_u32))                                                   \
  X(film, FILM, z->npix * (double)sizeof(cl_float4))                                        \
  X(counters, FILM, 4 * sizeof(wl_u32))                                                     \
  X(film_odd, FILM, z->npix * (double)sizeof(cl_float4))                                    \
  X(photon_params, PHOTONS, z->photons ? sizeof(wl_photon_params) : 0)                      \
  X(global_map, PHOTONS, 2.0 * z->map_photons[0] * sizeof(wl_photon))                       \
  X(caustic_map, PHOTONS, 2.0 * z->map_photons[1] * sizeof(wl_photon))                      \
  X(store_count, PHOTONS, z->photons ? sizeof(wl_u32) : 0)                                  \
  X(visible_points, PHOTONS, z->photons ? (z->gathers ? z->tile : 1.0) * sizeof(wl_vpoint) : 0) \
  X(sppm_stats, PHOTONS, z->gathers ? z->npix * (double)sizeof(cl_float4) : 0)              \
  X(sppm_radius, PHOTONS, z->gathers ? z->npix * (double)sizeof(float) : 0)                 \
  /* the photons, their discs' reach boxes (32 B), and the 8-byte radii the precompute holds    \
     on the device while it runs (host/precompute.c) */                                        \
  X(global_irradiance, PHOTONS, z->precompute ? z->map_photons[0] * (sizeof(wl_photon) + 40) : 0)  \
  X(caustic_irradiance, PHOTONS, z->precompute ? z->map_photons[1] * (sizeof(wl_photon) + 40) : 0) \
  X(uvs, GEOMETRY, z->textured ? z->verts * (double)sizeof(cl_float2) : 0)                  \
  X(textures, GEOMETRY, z->textured ? WL_MAX1(z->textures) * sizeof(wl_texture) : 0)        \
  X(tex_images, BORROWED, 0)                                                                \
  X(texels, BORROWED, 0)                                                                    \
  X(photon_staging, PHOTONS, z->staging_slots * (double)sizeof(wl_photon))                  \
  X(photon_chunks, PHOTONS, z->staging_chunks * sizeof(cl_uint))               \
  X(volume_map, PHOTONS, 0 /* grown from both maps' paths: no estimate */)                 \
  X(media, GEOMETRY, z->media * (double)sizeof(wl_medium))                                  \
  X(photon_path_counts, PHOTONS, z->staging_paths * sizeof(cl_uint))                        \
  X(estimate_params, PHOTONS, z->photons ? sizeof(wl_estimate_params) : 0)                  \
  /* pm's error estimate: 3 float4 a pixel (host/estimate.h) */                             \
  X(pm_err, FILM, z->pm_err ? z->npix * 3.0 * sizeof(cl_float4) : 0)

enum {
#define WL_BUF_ENUM(name, kind, estimate) WL_BUF_##name,
  WL_BUFFER_LIST(WL_BUF_ENUM)
#undef WL_BUF_ENUM
  WL_NUM_BUFFERS
};

#endif
