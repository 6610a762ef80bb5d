/* kernel_run.c: see kernel_run.h. */
#include "kernel_run.h"
#include <math.h>
#include <stdlib.h>
#include "features.h"

cl_kernel wl_test_kernel(wl_cl *cl, const char *file, const char *name) {
  wl_features f = {1, 1, 1, 1, 1, 1, 1, 1, 1, 0};
  char opts[512];
  cl_program p = NULL;
  cl_kernel k = NULL;
  assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
  assert_int_equal(wl_cl_program(cl, file, opts, &p), CL_SUCCESS);
  assert_int_equal(wl_cl_kernel(cl, p, name, &k), CL_SUCCESS);
  return k;
}

cl_mem wl_test_buffer(wl_cl *cl, size_t bytes, const void *host) {
  cl_mem b = NULL;
  assert_int_equal(wl_cl_buffer(cl, CL_MEM_READ_WRITE, bytes, host, &b), CL_SUCCESS);
  return b;
}

void wl_test_read(wl_cl *cl, cl_mem b, size_t bytes, void *host) {
  assert_int_equal(clEnqueueReadBuffer(cl->queue, b, CL_TRUE, 0, bytes, host, 0, NULL, NULL),
                   CL_SUCCESS);
}

void wl_test_run(wl_cl *cl, cl_kernel k, size_t n) {
  assert_int_equal(wl_cl_run1d(cl, k, n, 64), CL_SUCCESS);
  assert_int_equal(clFinish(cl->queue), CL_SUCCESS);
}

double wl_test_chi2_crit(int k, double z) {
  double a = 2.0 / (9.0 * k);
  double c = 1.0 - a + z * sqrt(a);
  return k * c * c * c;
}

double wl_test_chi2(const double *obs, const double *expct, int n, int *dof) {
  double chi = 0, ro = 0, re = 0;
  int bins = 0;
  for (int i = 0; i < n; ++i) {
    if (expct[i] < 5.0) {
      ro += obs[i];
      re += expct[i];
      continue;
    }
    chi += (obs[i] - expct[i]) * (obs[i] - expct[i]) / expct[i];
    ++bins;
  }
  if (re >= 5.0) {
    chi += (ro - re) * (ro - re) / re;
    ++bins;
  } else if (ro > 10.0 + 10.0 * re) {
    chi += 1e9; /* many samples where the pdf says there should be none */
  }
  *dof = bins > 1 ? bins - 1 : 1;
  return chi;
}
