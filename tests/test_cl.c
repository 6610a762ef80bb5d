/* test_cl.c: the OpenCL runtime layer (host/cl_util.c, host/features.c).
 *  - error names come from one list: CL, clFFT and waterlight codes, unknown codes;
 *  - a kernel that fails to build returns CL_BUILD_PROGRAM_FAILURE and prints its options
 *    and the compiler's build log on stderr;
 *  - path_trace.cl compiles warning-free (-Werror) with every feature off, every one on,
 *    and each one alone, so a scene never pays for code it does not use and no combination
 *    is broken;
 *  - programs are memoized per (file, options);
 *  - wl_cl_args refuses a wrong argument count. */
#define _POSIX_C_SOURCE 200809L
#include "kernel_run.h"
#include <clFFT.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "features.h"

static void test_cl_error_names(void **state) {
  /* each code maps to its own name; unknown codes say so */
  (void)state;
  assert_string_equal(wl_cl_err_name(CL_SUCCESS), "CL_SUCCESS");
  assert_string_equal(wl_cl_err_name(CL_INVALID_VALUE), "CL_INVALID_VALUE");
  assert_string_equal(wl_cl_err_name(CL_BUILD_PROGRAM_FAILURE), "CL_BUILD_PROGRAM_FAILURE");
  assert_string_equal(wl_cl_err_name(CL_INVALID_WORK_GROUP_SIZE), "CL_INVALID_WORK_GROUP_SIZE");
  assert_string_equal(wl_cl_err_name(CLFFT_INVALID_PLAN), "CLFFT_INVALID_PLAN");
  assert_string_equal(wl_cl_err_name(WL_ERR_SCENE), "WL_ERR_SCENE");
  assert_string_equal(wl_cl_err_name(WL_ERR_NO_DEVICE), "WL_ERR_NO_DEVICE");
  assert_string_equal(wl_cl_err_name(-12345), "UNKNOWN_ERROR");
}

/* Runs f with stderr captured into buf. */
static void capture_stderr_begin(const char *path, int *saved) {
  fflush(stderr);
  *saved = dup(2);
  FILE *f = freopen(path, "w", stderr);
  assert_non_null(f);
}

static void capture_stderr_end(int saved) {
  fflush(stderr);
  dup2(saved, 2);
  close(saved);
  clearerr(stderr);
}

static void test_cl_build_failure_prints_log(void **state) {
  /* a syntax error: CL_BUILD_PROGRAM_FAILURE, the options and the log with the bad line */
  wl_cl *cl0 = wl_test_cl(state);
  (void)cl0;
  mkdir("build", 0755);
  mkdir("build/test-tmp", 0755);
  mkdir("build/test-tmp/badkernels", 0755);
  FILE *f = fopen("build/test-tmp/badkernels/bad.cl", "w");
  assert_non_null(f);
  fputs("__kernel void k(__global int *x) { x[0] = undeclared_thing + ; }\n", f);
  fclose(f);
  wl_cl *cl = NULL;
  assert_int_equal(wl_cl_create(-1, "build/test-tmp/badkernels", &cl), CL_SUCCESS);
  cl_program p = NULL;
  int saved;
  capture_stderr_begin("build/test-tmp/build_log.txt", &saved);
  cl_int err = wl_cl_program(cl, "bad.cl", "-DWL_FEAT_TEST=1", &p);
  capture_stderr_end(saved);
  assert_int_equal(err, CL_BUILD_PROGRAM_FAILURE);
  assert_null(p);
  char log[8192] = "";
  f = fopen("build/test-tmp/build_log.txt", "r");
  assert_non_null(f);
  size_t n = fread(log, 1, sizeof log - 1, f);
  fclose(f);
  log[n] = 0;
  assert_non_null(strstr(log, "kernel build failed"));
  assert_non_null(strstr(log, "bad.cl"));
  assert_non_null(strstr(log, "-DWL_FEAT_TEST=1"));
  assert_non_null(strstr(log, "undeclared_thing"));      /* the compiler's own message */
  assert_non_null(strstr(log, "CL_BUILD_PROGRAM_FAILURE"));
  /* a missing file is an I/O error naming the path */
  assert_int_equal(wl_cl_program(cl, "missing.cl", "", &p), WL_ERR_IO);
  wl_cl_destroy(cl);
  /* a missing kernel directory is refused before any device work */
  assert_int_equal(wl_cl_create(-1, "build/test-tmp/no-such-dir", &cl), WL_ERR_KERNEL_DIR);
  assert_null(cl);
}

static void test_cl_feature_combinations_compile(void **state) {
  /* path_trace.cl builds with -Werror for none, all, and each single feature */
  wl_cl *cl = wl_test_cl(state);
  enum { NF = 9 };
  for (int c = -2; c < NF; ++c) {
    int on[NF];
    for (int i = 0; i < NF; ++i) on[i] = c == -1 ? 1 : (c == i);
    wl_features f = {.lambert = on[0], .dielectric = on[1], .cook_torrance = on[2],
                     .seed = on[3], .emitter = on[4], .area_lights = on[5], .sun = on[6],
                     .point_lights = on[7], .background = on[8]};
    char opts[1024];
    assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
    cl_program p = NULL;
    cl_int err = wl_cl_program(cl, "path_trace.cl", opts, &p);
    if (err) print_error("build failed with %s\n", opts);
    assert_int_equal(err, CL_SUCCESS);
    cl_program again = NULL;
    assert_int_equal(wl_cl_program(cl, "path_trace.cl", opts, &again), CL_SUCCESS);
    assert_ptr_equal(p, again); /* memoized */
  }
  /* the photon integrators, with every feature (textures too) and with Lambert alone */
  for (int integ = 1; integ <= 2; ++integ)
    for (int all = 0; all < 2; ++all)
      for (int caustic = 0; caustic < 2; ++caustic) {
        wl_features f = {.lambert = 1, .dielectric = all, .cook_torrance = all, .seed = all,
                         .emitter = all, .area_lights = 1, .sun = all, .point_lights = all,
                         .background = all, .textures = all, .envmap = all,
                         .integrator = integ,
                         .photons = 1,
                         .caustic_map = integ == 1 && caustic, .knn_k = integ == 1 ? 50 : 0};
        char opts[1024];
        assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
        cl_program p = NULL;
        cl_int err = wl_cl_program(cl, "path_trace.cl", opts, &p);
        if (err) print_error("build failed with %s\n", opts);
        assert_int_equal(err, CL_SUCCESS);
      }
  /* media: pt, and pm with the beam or the marching volume estimate, with every feature and
   * with Lambert alone */
  for (int integ = 0; integ <= 1; ++integ)
    for (int all = 0; all < 2; ++all)
      for (int beam = 0; beam < 2; ++beam) {
        if (integ == 0 && beam) continue;
        wl_features f = {.lambert = 1, .dielectric = all, .cook_torrance = all, .seed = all,
                         .emitter = all, .area_lights = 1, .sun = all, .point_lights = all,
                         .background = all, .textures = all, .envmap = all,
                         .integrator = integ, .photons = integ, .caustic_map = integ && all,
                         .knn_k = integ ? 50 : 0, .media = 1, .volume_beam = beam};
        char opts[1024];
        assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
        assert_non_null(strstr(opts, "-DWL_FEAT_MEDIA=1"));
        cl_program p = NULL;
        cl_int err = wl_cl_program(cl, "path_trace.cl", opts, &p);
        if (err) print_error("build failed with %s\n", opts);
        assert_int_equal(err, CL_SUCCESS);
      }
}

static void test_cl_features_from_scene(void **state) {
  /* only what the triangles use and the lights present turn features on */
  (void)state;
  wl_material mats[3];
  memset(mats, 0, sizeof mats);
  mats[0].type = WL_MAT_LAMBERT;
  mats[1].type = WL_MAT_COOK_TORRANCE; /* defined but unused */
  mats[2].type = WL_MAT_EMITTER;
  wl_tri tris[2] = {{0, 1, 2, 0}, {0, 2, 3, 2}};
  wl_light light;
  memset(&light, 0, sizeof light);
  light.type = WL_LIGHT_SUN;
  wl_scene s;
  memset(&s, 0, sizeof s);
  s.materials = mats;
  s.num_materials = 3;
  s.tris = tris;
  s.num_tris = 2;
  s.lights = &light;
  s.num_lights = 1;
  wl_features f;
  wl_features_from_scene(&s, &f);
  assert_true(f.lambert && f.emitter && f.sun);
  assert_false(f.cook_torrance || f.dielectric || f.seed || f.area_lights || f.point_lights ||
               f.background);
  char opts[1024];
  assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
  assert_non_null(strstr(opts, "-DWL_FEAT_COOK_TORRANCE=0"));
  assert_non_null(strstr(opts, "-DWL_FEAT_SUN=1"));
  assert_non_null(strstr(opts, "-DWL_FEAT_MEDIA=0"));
  /* a medium turns media on only when something refers to it and it does something */
  wl_medium media[3];
  memset(media, 0, sizeof media);
  media[2].sigma_s.s[1] = 0.5f;
  char names[3][WL_SCENE_NAME_MAX] = {"vacuum", "clear", "fog"};
  s.media = media;
  s.medium_names = names;
  s.num_media = 3;
  for (int i = 0; i < 3; ++i) mats[i].medium_in = mats[i].medium_out = WL_MEDIUM_KEEP;
  wl_features_from_scene(&s, &f);
  assert_false(f.media);
  mats[1].medium_in = 2; /* fog, but on the unused material */
  wl_features_from_scene(&s, &f);
  assert_false(f.media);
  mats[0].medium_in = 1, mats[0].medium_out = 0; /* a vacuum-like medium */
  wl_features_from_scene(&s, &f);
  assert_false(f.media);
  mats[0].medium_out = 2;
  wl_features_from_scene(&s, &f);
  assert_true(f.media);
  mats[0].medium_in = mats[0].medium_out = WL_MEDIUM_KEEP;
  s.camera_medium = 2;
  wl_features_from_scene(&s, &f);
  assert_true(f.media);
  s.camera_medium = 0;
  light.medium = 2;
  wl_features_from_scene(&s, &f);
  assert_true(f.media);
  assert_int_equal(wl_features_options(&f, opts, sizeof opts), CL_SUCCESS);
  assert_non_null(strstr(opts, "-DWL_FEAT_MEDIA=1"));
  char tiny[16];
  assert_int_equal(wl_features_options(&f, tiny, sizeof tiny), WL_ERR_OPTIONS_TOO_LONG);
}

static void test_cl_args_count_checked(void **state) {
  /* a kernel given the wrong number of arguments is refused with CL_INVALID_KERNEL_ARGS */
  wl_cl *cl = wl_test_cl(state);
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_cmj");
  cl_uint n = 1;
  int saved;
  capture_stderr_begin("build/test-tmp/args.txt", &saved);
  cl_int err = wl_cl_args(k, 1, WL_ARG(n));
  capture_stderr_end(saved);
  assert_int_equal(err, CL_INVALID_KERNEL_ARGS);
  clReleaseKernel(k);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_cl_error_names),
      cmocka_unit_test(test_cl_build_failure_prints_log),
      cmocka_unit_test(test_cl_feature_combinations_compile),
      cmocka_unit_test(test_cl_features_from_scene),
      cmocka_unit_test(test_cl_args_count_checked),
  };
  return cmocka_run_group_tests_name("cl", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
