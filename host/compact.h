/* compact.h: the host's half of a stream compaction (count -> scan -> compact).
 *
 * A count kernel writes, for each of nchunks chunks, how many of its items are kept into
 * counts_buf; wl_compact_offsets runs it, turns the counts into exclusive prefix sums (on the
 * host: nchunks is small) and writes them back, so that offsets[c] = items kept in chunks
 * 0..c-1 and *total = all kept. The caller's compact kernel then writes chunk c's kept items,
 * in order, from offsets[c]: the output keeps the input's order whatever the scheduling. */
#ifndef WL_COMPACT_H
#define WL_COMPACT_H
#include <stdint.h>

#include "cl_util.h"

/* k_count's arguments are set; scratch holds nchunks entries. With *total == 0 the offsets
 * are not written back (there is nothing to compact). */
cl_int wl_compact_offsets(wl_cl *cl, cl_kernel k_count, cl_uint nchunks, size_t local,
                          cl_mem counts_buf, cl_uint *scratch, uint64_t *total);

#endif
