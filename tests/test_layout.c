/* test_layout.c: the device compiler lays out every shared struct exactly as the host does
 * (sizes and offsets from one list, kernels/shared/wl_layout.h). */
#include "kernel_run.h"
#include "layout.h"

static void test_layout_device_matches_host(void **state) {
  /* every sizeof/offsetof of wl_types.h agrees between gcc (host) and the OpenCL compiler */
  wl_cl *cl = wl_test_cl(state);
  wl_u32 host[WL_LAYOUT_COUNT];
  size_t n = wl_layout_host(host, WL_LAYOUT_COUNT);
  assert_true(n > 50);
  wl_test_layout_probe(cl, "tests/layout_probe.cl", "layout_probe", host, n);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_layout_device_matches_host)};
  return cmocka_run_group_tests_name("layout", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
