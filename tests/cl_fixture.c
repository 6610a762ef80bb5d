/* cl_fixture.c: see cl_fixture.h. */
#include "cl_fixture.h"
#include <stdlib.h>
#include <string.h>

#include "wl_log.h"

int wl_test_cl_setup(void **state) {
  wl_cl *cl = NULL;
  wl_log_set_sink(wl_log_stderr, NULL); /* the library's messages, in the test's output */
  if (wl_cl_create(-1, NULL, &cl) != CL_SUCCESS) cl = NULL;
  *state = cl;
  return 0;
}

int wl_test_cl_teardown(void **state) {
  wl_cl_destroy(*state);
  *state = NULL;
  return 0;
}

wl_cl *wl_test_cl(void **state) {
  wl_cl *cl = *state;
  if (!cl) {
    const char *allow = getenv("WL_ALLOW_NO_CL");
    if (allow && !strcmp(allow, "1")) skip();
    fail_msg("no OpenCL device (install pocl-opencl-icd, or set WL_ALLOW_NO_CL=1 to skip)");
  }
  return cl;
}

double wl_test_rand(uint64_t *s) {
  uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}
