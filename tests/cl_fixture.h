/* cl_fixture.h: shared helpers for the cmocka tests.
 * Include order for cmocka 1.1.5: stdarg, stddef, setjmp, stdint, then cmocka.h (done here). */
#ifndef WL_CL_FIXTURE_H
#define WL_CL_FIXTURE_H
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include "cl_util.h"

/* Group setup: opens the default device into *state (NULL when there is none). */
int wl_test_cl_setup(void **state);
int wl_test_cl_teardown(void **state);
/* Returns the wl_cl of the group; with no device fails the test, or skips it when
 * WL_ALLOW_NO_CL=1 (so CI can never pass without running kernels by accident). */
wl_cl *wl_test_cl(void **state);
/* Deterministic uniform floats in [0,1) for test inputs (splitmix64). */
double wl_test_rand(uint64_t *s);
#endif
