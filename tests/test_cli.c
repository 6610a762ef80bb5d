/* test_cli.c: the waterlight command line as a user meets it (runs build/waterlight).
 * Exit codes 0 / 2 (bad input) / 1 (runtime), one-line messages naming file, field and
 * reason, nothing half-written, --help on every subcommand, EXR metadata, stats JSON. */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include "image.h"

static const char *wl_bin(void) {
  const char *b = getenv("WL_BIN");
  return b && *b ? b : "build/waterlight";
}
#define TMP "build/test-tmp/cli"

/* Runs cmd through sh with stderr+stdout into TMP/out.txt; returns the exit code. */
static int run(const char *cmd, char *out, size_t n) {
  char full[4096];
  /* "@" in cmd stands for the binary under test ($WL_BIN, default build/waterlight) */
  char expanded[3072];
  size_t k0 = 0;
  for (const char *c = cmd; *c && k0 + 256 < sizeof expanded; ++c) {
    if (*c == '@') k0 += (size_t)snprintf(expanded + k0, sizeof expanded - k0, "%s", wl_bin());
    else expanded[k0++] = *c;
  }
  expanded[k0] = 0;
  snprintf(full, sizeof full, "%s > " TMP "/out.txt 2>&1", expanded);
  int st = system(full);
  FILE *f = fopen(TMP "/out.txt", "r");
  size_t k = f ? fread(out, 1, n - 1, f) : 0;
  if (f) fclose(f);
  out[k] = 0;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int exists(const char *p) {
  struct stat sb;
  return stat(p, &sb) == 0;
}

static int setup(void **state) {
  (void)state;
  mkdir("build", 0755);
  mkdir("build/test-tmp", 0755);
  mkdir(TMP, 0755);
  return 0;
}

static void test_cli_help_everywhere(void **state) {
  /* help, --help, render --help, devices --help: exit 0 with a usage text */
  (void)state;
  char out[8192];
  assert_int_equal(run("@ help", out, sizeof out), 0);
  assert_non_null(strstr(out, "usage: waterlight"));
  assert_int_equal(run("@ --help", out, sizeof out), 0);
  assert_int_equal(run("@ render --help", out, sizeof out), 0);
  assert_non_null(strstr(out, "--set PATH=VALUE"));
  assert_int_equal(run("@ devices --help", out, sizeof out), 0);
  assert_int_equal(run("@", out, sizeof out), 2);
  assert_int_equal(run("@ frobnicate", out, sizeof out), 2);
  assert_non_null(strstr(out, "unknown command 'frobnicate'"));
}

static void test_cli_bad_input_exits_2(void **state) {
  /* bad flags, a missing scene, a bad override, a bad output format: exit 2, one line */
  (void)state;
  char out[8192];
  assert_int_equal(run("@ render", out, sizeof out), 2);
  assert_non_null(strstr(out, "no scene file"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --bogus", out, sizeof out), 2);
  assert_non_null(strstr(out, "--bogus"));
  assert_int_equal(run("@ render no/such/scene.json", out, sizeof out), 2);
  assert_non_null(strstr(out, "scene.json"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --set film.spp=-3", out, sizeof out), 2);
  assert_non_null(strstr(out, "film.spp"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --set film.spp=nan", out, sizeof out), 2);
  assert_int_equal(run("@ render scenes/tiny_pool.json -o " TMP "/x.tga", out, sizeof out), 2);
  assert_non_null(strstr(out, "unsupported output format"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --exposure abc", out, sizeof out), 2);
  assert_int_equal(run("@ render scenes/tiny_pool.json --device 99 -o " TMP "/d.exr", out, sizeof out), 2);
  assert_non_null(strstr(out, "device 99"));
  assert_false(exists(TMP "/d.exr"));
}

static void test_cli_no_device_exits_1(void **state) {
  /* with no OpenCL platform at all: exit 1 and a clear one-line message, no output file */
  (void)state;
  char out[8192];
  mkdir(TMP "/no-icd", 0755);
  int rc = run("OCL_ICD_VENDORS=" TMP "/no-icd " "@ render scenes/tiny_pool.json -o " TMP
               "/none.exr", out, sizeof out);
  assert_int_equal(rc, 1);
  assert_non_null(strstr(out, "no OpenCL device found"));
  assert_false(exists(TMP "/none.exr"));
}

static void test_cli_render_writes_outputs(void **state) {
  /* a render writes EXR (with metadata) + PNG + stats JSON; an unwritable directory gives
   * exit 1 and leaves nothing behind */
  wl_test_cl(state);
  char out[16384];
  remove(TMP "/r.exr");
  int rc = run("@ render scenes/tiny_pool.json --set film.spp=2 -o " TMP "/r.exr -o " TMP
               "/r.png --stats-json " TMP "/r.json", out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "feature flags"));
  assert_non_null(strstr(out, "Mrays/s"));
  char v[64], err[256];
  assert_int_equal(wl_image_read_attr(TMP "/r.exr", "waterlight:spp", v, sizeof v, err, sizeof err), 0);
  assert_string_equal(v, "2");
  assert_int_equal(wl_image_read_attr(TMP "/r.exr", "waterlight:integrator", v, sizeof v, err, sizeof err), 0);
  assert_string_equal(v, "pt");
  assert_true(exists(TMP "/r.png"));
  FILE *f = fopen(TMP "/r.json", "r");
  assert_non_null(f);
  char js[8192];
  size_t n = fread(js, 1, sizeof js - 1, f);
  js[n] = 0;
  fclose(f);
  assert_non_null(strstr(js, "\"feature_flags\""));
  assert_non_null(strstr(js, "\"device_bytes_peak\""));
  assert_non_null(strstr(js, "\"host_peak_rss_bytes\""));
  rc = run("@ render scenes/tiny_pool.json --set film.spp=1 -o " TMP "/missing-dir/r.exr",
           out, sizeof out);
  assert_int_equal(rc, 1);
  assert_false(exists(TMP "/missing-dir"));
}

static void test_cli_devices_lists_pocl(void **state) {
  /* 'waterlight devices' lists the PoCL CPU device as number 0 */
  wl_test_cl(state);
  char out[8192];
  assert_int_equal(run("@ devices", out, sizeof out), 0);
  assert_non_null(strstr(out, "0: "));
  assert_non_null(strstr(out, "Portable Computing Language"));
}

int main(void) {
  setup(NULL);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_cli_help_everywhere),
      cmocka_unit_test(test_cli_bad_input_exits_2),
      cmocka_unit_test(test_cli_no_device_exits_1),
      cmocka_unit_test(test_cli_render_writes_outputs),
      cmocka_unit_test(test_cli_devices_lists_pocl),
  };
  return cmocka_run_group_tests_name("cli", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
