/* test_sweep.c: tools/sweep.py end to end, as CI runs it (issue 6): a 2x2 grid on
 * scenes/tiny_pool.json (32x32) on a 2-worker Dask LocalCluster against a reference it renders
 * itself, giving a CSV with the documented columns and the plots; the frames mode without Dask
 * (as tools/render-frames.sbatch runs it); bad arguments exit 2. Needs Debian's
 * /usr/bin/python3 with python3-distributed and python3-matplotlib (make deps). */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#define TMP "build/test-tmp/sweep"
#define PY "/usr/bin/python3 tools/sweep.py"

static const char *wl_bin(void) {
  const char *b = getenv("WL_BIN");
  return b && *b ? b : "build/waterlight";
}

/* Runs "PY args --bin WL_BIN" with output into TMP/log.txt; returns the exit code and shows
 * the log when it is not the expected one. */
static int sweep_rc(const char *args, int expect) {
  char cmd[4096];
  snprintf(cmd, sizeof cmd, PY " %s --bin %s --quiet > " TMP "/log.txt 2>&1", args, wl_bin());
  int st = system(cmd);
  int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  if (rc != expect && system("cat " TMP "/log.txt >&2")) print_error("no log\n");
  return rc;
}
#define sweep(args) sweep_rc(args, 0)

static int exists(const char *p) {
  struct stat sb;
  return stat(p, &sb) == 0 && sb.st_size > 0;
}

static void test_sweep_grid_2x2_writes_csv_and_plots(void **state) {
  /* film.spp=2,4 x integrator.max_depth=2,4: 4 rows, all ok, with the knob columns first and
   * then the fixed result columns, numeric seconds and relMSE; error_vs_time.png and one
   * knob_*.png per axis */
  wl_test_cl(state);
  assert_int_equal(sweep("sweep scenes/tiny_pool.json --make-reference --ref-spp 16 "
                         "--set film.width=32 --set film.height=32 film.spp=2,4 "
                         "integrator.max_depth=2,4 --workers 2 --out " TMP "/grid"), 0);
  FILE *f = fopen(TMP "/grid/sweep.csv", "r");
  assert_non_null(f);
  char line[4096];
  assert_non_null(fgets(line, sizeof line, f));
  assert_string_equal(line, "film.spp,integrator.max_depth,seed,status,integrator,seconds,"
                            "render_seconds,spp_done,estimated_relmse,relmse,rmse,psnr_db,"
                            "max_abs,frac_over,image,message\n");
  int rows = 0;
  while (fgets(line, sizeof line, f)) {
    char spp[16], depth[16], seed[16], status[16], integ[16];
    double secs, rsecs, relmse;
    int spp_done;
    double est;
    int n = sscanf(line, "%15[^,],%15[^,],%15[^,],%15[^,],%15[^,],%lf,%lf,%d,%lf,%lf", spp,
                   depth, seed, status, integ, &secs, &rsecs, &spp_done, &est, &relmse);
    if (n != 10) print_error("bad row: %s", line);
    assert_int_equal(n, 10);
    assert_string_equal(status, "ok");
    assert_string_equal(integ, "pt");
    assert_int_equal(spp_done, atoi(spp));
    assert_true(secs > 0 && relmse > 0);
    ++rows;
  }
  fclose(f);
  assert_int_equal(rows, 4);
  assert_true(exists(TMP "/grid/error_vs_time.png"));
  assert_true(exists(TMP "/grid/knob_film_spp.png"));
  assert_true(exists(TMP "/grid/knob_integrator_max_depth.png"));
  assert_true(exists(TMP "/grid/reference.exr"));
}

static void test_sweep_frames_serial(void **state) {
  /* frames 0:1 without Dask writes frame_0000.exr and frame_0001.exr */
  wl_test_cl(state);
  assert_int_equal(sweep("frames scenes/tiny_pool.json 0:1 --serial --set film.spp=1 "
                         "--set film.width=16 --set film.height=16 --out " TMP "/frames"), 0);
  assert_true(exists(TMP "/frames/frame_0000.exr"));
  assert_true(exists(TMP "/frames/frame_0001.exr"));
}

static void test_sweep_bad_arguments_exit_2(void **state) {
  /* no reference choice, both choices, a malformed axis, a bad frame range: exit 2 */
  (void)state;
  assert_int_equal(sweep_rc("scenes/tiny_pool.json film.spp=1,2 --out " TMP "/bad", 2), 2);
  assert_int_equal(sweep_rc("scenes/tiny_pool.json --make-reference --reference x.exr --out "
                            TMP "/bad", 2), 2);
  assert_int_equal(sweep_rc("scenes/tiny_pool.json --make-reference film.spp --out " TMP
                            "/bad", 2), 2);
  assert_int_equal(sweep_rc("frames scenes/tiny_pool.json 5:2 --serial --out " TMP "/bad", 2),
                   2);
}

int main(void) {
  mkdir("build", 0755);
  mkdir("build/test-tmp", 0755);
  mkdir(TMP, 0755);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sweep_grid_2x2_writes_csv_and_plots),
      cmocka_unit_test(test_sweep_frames_serial),
      cmocka_unit_test(test_sweep_bad_arguments_exit_2),
  };
  return cmocka_run_group_tests_name("sweep", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
