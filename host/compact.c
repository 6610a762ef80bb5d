/* compact.c: see compact.h. */
#include "compact.h"

cl_int wl_compact_offsets(wl_cl *cl, cl_kernel k_count, cl_uint nchunks, size_t local,
                          cl_mem counts_buf, cl_uint *scratch, uint64_t *total) {
  cl_int err = CL_SUCCESS;
  const size_t bytes = nchunks * sizeof *scratch;
  *total = 0;
  CL_CHECK(wl_cl_run1d(cl, k_count, nchunks, local));
  CL_CHECK(clEnqueueReadBuffer(cl->queue, counts_buf, CL_TRUE, 0, bytes, scratch, 0, NULL,
                               NULL));
  uint64_t sum = 0;
  for (cl_uint c = 0; c < nchunks; ++c) {
    cl_uint v = scratch[c];
    scratch[c] = (cl_uint)sum;
    sum += v;
  }
  *total = sum;
  if (sum > 0)
    CL_CHECK(clEnqueueWriteBuffer(cl->queue, counts_buf, CL_TRUE, 0, bytes, scratch, 0, NULL,
                                  NULL));
fail:
  return err;
}
