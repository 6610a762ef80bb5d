/* photon_compact.cl: count -> scan -> compact, order-keeping, of the photons whose flags meet
 * `mask` (SmallVCM's counting sort, one phase a kernel):
 *   ph_count_staged    work-item c writes counts[c], the kept photons of its chunk;
 *   (host)             offsets = exclusive prefix sum of counts (host/compact.c);
 *   ph_compact_staged  work-item c copies its chunk's kept photons, in slot order, to
 *                      map[base + offsets[c] ...]: after it, map[base, base + total) holds
 *                      every kept photon once, in the order of the slots.
 * They go over the staged photons of a batch (the surface photons WL_PHF_ANY, the volume
 * photons WL_PHF_VOLUME): a chunk is WL_PH_CHUNK paths, path p's photons the nstored[p]
 * slots k * npaths + p (k < nstored[p] <= stride), so nothing has to clear the staging slots;
 * a path's slots are walked as one run of step npaths (ph_run_count, ph_run_copy). Part of
 * path_trace.cl (photons on). */

static inline int ph_kept(__global const wl_photon *st, uint k, uint mask) {
  return (as_uint(st[k].pos.w) & mask) != 0u;
}

/* How many of the slots k, k + step, ... (< end) hold a photon that meets mask. */
static inline uint ph_run_count(__global const wl_photon *st, uint k, uint end, uint step,
                                uint mask) {
  uint n = 0u;
  for (; k < end; k += step) n += (uint)ph_kept(st, k, mask);
  return n;
}

/* Copies those photons, in slot order, to map[o ...]; returns the next free o. */
static inline uint ph_run_copy(__global const wl_photon *st, uint k, uint end, uint step,
                               uint mask, __global wl_photon *map, uint o) {
  for (; k < end; k += step)
    if (ph_kept(st, k, mask)) map[o++] = st[k];
  return o;
}

/* From: the staging store of a batch (ph_interact)   To: counts[c] */
__kernel void ph_count_staged(__global const wl_photon *staging, __global const uint *nstored,
                              uint npaths, uint stride, uint mask, __global uint *counts) {
  uint c = get_global_id(0), p0 = c * WL_PH_CHUNK;
  if (p0 >= npaths) return;
  uint n = 0u, p1 = min(npaths, p0 + WL_PH_CHUNK);
  for (uint p = p0; p < p1; ++p)
    n += ph_run_count(staging, p, p + min(nstored[p], stride) * npaths, npaths, mask);
  counts[c] = n;
}

/* From: the staging store and the scanned counts   To: map[base + offsets[c] ...] */
__kernel void ph_compact_staged(__global const wl_photon *staging, __global const uint *nstored,
                                uint npaths, uint stride, uint mask,
                                __global const uint *offsets, __global wl_photon *map,
                                uint base) {
  uint c = get_global_id(0), p0 = c * WL_PH_CHUNK;
  if (p0 >= npaths) return;
  uint o = base + offsets[c], p1 = min(npaths, p0 + WL_PH_CHUNK);
  for (uint p = p0; p < p1; ++p)
    o = ph_run_copy(staging, p, p + min(nstored[p], stride) * npaths, npaths, mask, map, o);
}
