/* intersect.cl: the closest-hit stage. pt_intersect traces PT_RAYS_PER_ITEM (1..8, default
 * 4; shadow.cl uses it too) single rays per work-item, interleaved by bvh_closest_multi so the
 * core overlaps their memory latency (1.2x the whole pool render over one ray per item).
 * pt_intersect_camera traces the camera rays (depth 0) as 2 packets of 16 per work-item:
 * pt_generate lays paths out in 8x8 pixel blocks, so 16 consecutive paths are an 8x2 tile and
 * bvh_closest_packets's shared-sign interval traversal applies (~3x on camera rays in
 * tools/bench.c). Packets do not pay for bounce or shadow rays (shadow rays 8x slower,
 * bounces no faster), so only camera rays use them. Every variant gives bitwise the same hits
 * (tests/test_bvh.c). The photon tracer reuses pt_intersect for its ray queue. Part of
 * path_trace.cl. */
#ifndef PT_RAYS_PER_ITEM
#define PT_RAYS_PER_ITEM 4
#endif
#if PT_RAYS_PER_ITEM < 1 || PT_RAYS_PER_ITEM > BVH_MULTI_MAX
#error "PT_RAYS_PER_ITEM must be in 1..BVH_MULTI_MAX"
#endif
#define PT_CAMERA_PACKETS 2
#define PT_CAMERA_RAYS (PT_CAMERA_PACKETS * BVH_PACKET_WIDTH)

/* Writes the hit (or miss) of the ray of path p. */
static inline void pt_store_hit(__global wl_path *p, const wl_hit *h) {
  int hit = h->prim >= 0;
  p->t = hit ? h->t : WL_INF;
  p->u = h->u;
  p->v = h->v;
  p->prim = hit ? (uint)h->prim : PT_MISS;
}

/* From: the ray queue (camera paths after a bounce, or photons)   To: the same queue, each
 * path's hit record (t, u, v, prim; PT_MISS on a miss) filled */
__kernel void pt_intersect(__global const wl_bvh4_node *nodes, __global const wl_tri4 *packets,
                           __global wl_path *paths, __global const uint *q_idx,
                           __global const uint *q_count) {
  uint base = get_global_id(0) * PT_RAYS_PER_ITEM, count = *q_count;
  if (base >= count) return;
  int n = min((uint)PT_RAYS_PER_ITEM, count - base);
  float3 org[PT_RAYS_PER_ITEM], dir[PT_RAYS_PER_ITEM];
  float tmax[PT_RAYS_PER_ITEM];
  wl_hit h[PT_RAYS_PER_ITEM];
  uint pi[PT_RAYS_PER_ITEM];
  for (int k = 0; k < n; ++k) {
    pi[k] = q_idx[base + k];
    org[k] = wl_xyz(paths[pi[k]].org);
    dir[k] = wl_xyz(paths[pi[k]].dir);
    tmax[k] = WL_INF;
  }
  /* the next work-item's path records (its rays, and the hit fields it writes), one traversal
   * ahead (see pt_prefetch_hits) */
  for (uint k = base + PT_RAYS_PER_ITEM; k < min(base + 2u * PT_RAYS_PER_ITEM, count); ++k) {
    __global const uchar *p = (__global const uchar *)&paths[q_idx[k]];
    WL_PREFETCH(p);
    WL_PREFETCH(p + sizeof(wl_path) - 1u);
  }
  bvh_closest_multi(nodes, packets, org, dir, tmax, h, n);
  for (int k = 0; k < n; ++k) pt_store_hit(&paths[pi[k]], &h[k]);
}

/* From: the ray queue right after pt_generate (q_idx[i] = i)   To: the same queue */
__kernel void pt_intersect_camera(__global const wl_bvh4_node *nodes,
                                  __global const wl_tri4 *packets, __global wl_path *paths,
                                  __global const uint *q_count) {
  uint base = get_global_id(0) * PT_CAMERA_RAYS, count = *q_count;
  if (base >= count) return;
  int n = min((uint)PT_CAMERA_RAYS, count - base);
  float o[7][PT_CAMERA_RAYS];
  int valid[PT_CAMERA_RAYS];
  for (int k = 0; k < PT_CAMERA_RAYS; ++k) {
    uint i = base + (k < n ? k : 0);
    float4 org = paths[i].org, dir = paths[i].dir;
    o[0][k] = org.x; o[1][k] = org.y; o[2][k] = org.z;
    o[3][k] = dir.x; o[4][k] = dir.y; o[5][k] = dir.z;
    o[6][k] = WL_INF;
    valid[k] = k < n;
  }
  bvh_packet_in in[PT_CAMERA_PACKETS];
  bvh_packet_hit ph[PT_CAMERA_PACKETS];
  for (int k = 0; k < PT_CAMERA_PACKETS; ++k) {
    int s = k * BVH_PACKET_WIDTH;
    in[k].ox = vload16(0, o[0] + s); in[k].oy = vload16(0, o[1] + s);
    in[k].oz = vload16(0, o[2] + s); in[k].dx = vload16(0, o[3] + s);
    in[k].dy = vload16(0, o[4] + s); in[k].dz = vload16(0, o[5] + s);
    in[k].tmax = vload16(0, o[6] + s); in[k].valid = vload16(0, valid + s);
  }
  bvh_closest_packets(nodes, packets, in, ph, (n + BVH_PACKET_WIDTH - 1) / BVH_PACKET_WIDTH);
  for (int k = 0; k < PT_CAMERA_PACKETS; ++k) {
    float t[BVH_PACKET_WIDTH], u[BVH_PACKET_WIDTH], v[BVH_PACKET_WIDTH];
    int prim[BVH_PACKET_WIDTH];
    vstore16(ph[k].t, 0, t); vstore16(ph[k].u, 0, u); vstore16(ph[k].v, 0, v);
    vstore16(ph[k].prim, 0, prim);
    for (int l = 0; l < BVH_PACKET_WIDTH; ++l) {
      int i = k * BVH_PACKET_WIDTH + l;
      if (i >= n) break;
      wl_hit h;
      h.t = t[l]; h.u = u[l]; h.v = v[l]; h.prim = prim[l];
      pt_store_hit(&paths[base + i], &h);
    }
  }
}
