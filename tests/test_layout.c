/* test_layout.c: the device compiler lays out every shared struct exactly as the host does
 * (sizes and offsets from one list, kernels/shared/wl_layout.h). */
#include "kernel_run.h"
#include "layout.h"

static void test_layout_device_matches_host(void **state) {
  /* every sizeof/offsetof of wl_types.h agrees between gcc (host) and the OpenCL compiler */
  wl_cl *cl = wl_test_cl(state);
  wl_u32 host[WL_LAYOUT_COUNT], dev[WL_LAYOUT_COUNT + 1];
  size_t n = wl_layout_host(host, WL_LAYOUT_COUNT);
  assert_true(n > 50);
  cl_kernel k = wl_test_kernel(cl, "layout_probe.cl", "layout_probe");
  cl_mem b = wl_test_buffer(cl, sizeof dev, NULL);
  assert_int_equal(wl_cl_args(k, 1, WL_ARG(b)), CL_SUCCESS);
  wl_test_run(cl, k, 1);
  wl_test_read(cl, b, sizeof dev, dev);
  assert_int_equal(dev[0], n);
  for (size_t i = 0; i < n; ++i) {
    if (dev[1 + i] != host[i]) print_error("layout entry %zu: device %u host %u\n", i, dev[1 + i], host[i]);
    assert_int_equal(dev[1 + i], host[i]);
  }
  wl_cl_release(cl, &b, 0);
  clReleaseKernel(k);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_layout_device_matches_host)};
  return cmocka_run_group_tests_name("layout", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
