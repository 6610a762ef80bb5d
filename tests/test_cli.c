/* test_cli.c: the waterlight command line as a user meets it (runs build/waterlight).
 * Exit codes 0 / 2 (bad input) / 1 (runtime), one-line messages naming file, field and
 * reason, nothing half-written, --help on every subcommand, EXR metadata, stats JSON. */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/stat.h>
#include <time.h>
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
  snprintf(full, sizeof full, "{ %s\n} > " TMP "/out.txt 2>&1", expanded);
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
  assert_int_equal(rc, 2); /* refused before the render (issue 27), no longer after it */
  assert_false(exists(TMP "/missing-dir"));
}

/* Scene warnings reach the user (one "warning:" line), and --strict makes them errors: a
 * lit-by-nothing scene renders with exit 0 and its warning, and with --strict exits 2 before
 * any work, writing nothing. */
static void test_cli_warnings_and_strict(void **state) {
  wl_test_cl(state);
  char out[8192];
  FILE *f = fopen(TMP "/nolight.json", "w");
  assert_non_null(f);
  fputs("{\"camera\": {\"position\": [0, 0, 3], \"look_at\": [0, 0, 0], \"fov_deg\": 40},"
        " \"film\": {\"width\": 8, \"height\": 8, \"spp\": 1},"
        " \"materials\": [{\"name\": \"w\", \"type\": \"lambert\", \"albedo\": 0.5}],"
        " \"shapes\": [{\"type\": \"quad\", \"material\": \"w\","
        " \"corners\": [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]}]}",
        f);
  fclose(f);
  remove(TMP "/nolight.exr");
  int rc = run("@ render " TMP "/nolight.json --quiet -o " TMP "/nolight.exr", out, sizeof out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "warning: nolight.json: no light"));
  assert_true(exists(TMP "/nolight.exr"));
  remove(TMP "/nolight.exr");
  rc = run("@ render " TMP "/nolight.json --quiet --strict -o " TMP "/nolight.exr", out,
           sizeof out);
  assert_int_equal(rc, 2);
  assert_non_null(strstr(out, "no light"));
  assert_non_null(strstr(out, "(an error with --strict)"));
  assert_false(exists(TMP "/nolight.exr"));
}

static void test_cli_devices_lists_pocl(void **state) {
  /* 'waterlight devices' lists the PoCL CPU device as number 0 */
  wl_test_cl(state);
  char out[8192];
  assert_int_equal(run("@ devices", out, sizeof out), 0);
  assert_non_null(strstr(out, "0: "));
  assert_non_null(strstr(out, "Portable Computing Language"));
}

/* Writes a w x h RGB EXR whose every value is v (fails the test on error). */
static void write_flat(const char *path, int w, int h, int ch, float v) {
  float *px = malloc((size_t)w * h * ch * sizeof *px);
  assert_non_null(px);
  for (int i = 0; i < w * h * ch; ++i) px[i] = v;
  char err[256];
  int rc = wl_image_write(path, w, h, ch, px, NULL, 0, 0, err, sizeof err);
  if (rc) print_error("%s\n", err);
  assert_int_equal(rc, 0);
  free(px);
}

static void test_cli_compare_metrics_and_refusals(void **state) {
  /* compare: flat 0.5 against flat 0.25 gives rmse .25 and relmse .0625/.0725 in --json;
   * identical images give psnr null (inf); a size or channel mismatch and an unreadable file
   * exit 2 with one line naming both files / the reason */
  (void)state;
  char out[8192];
  write_flat(TMP "/c_a.exr", 4, 3, 3, 0.5f);
  write_flat(TMP "/c_b.exr", 4, 3, 3, 0.25f);
  write_flat(TMP "/c_small.exr", 3, 3, 3, 0.25f);
  write_flat(TMP "/c_rgba.exr", 4, 3, 4, 0.25f);
  assert_int_equal(run("@ compare " TMP "/c_a.exr " TMP "/c_b.exr --json", out, sizeof out), 0);
  assert_non_null(strstr(out, "\"rmse\":0.25,"));
  assert_non_null(strstr(out, "\"relmse\":0.86206896551"));
  assert_non_null(strstr(out, "\"frac_over\":1"));
  assert_int_equal(run("@ compare " TMP "/c_a.exr " TMP "/c_a.exr --json", out, sizeof out), 0);
  assert_non_null(strstr(out, "\"psnr_db\":null"));
  assert_non_null(strstr(out, "\"rmse\":0,"));
  assert_int_equal(run("@ compare " TMP "/c_a.exr " TMP "/c_b.exr --threshold 0.3", out,
                       sizeof out), 0);
  assert_non_null(strstr(out, "frac_over  0 "));
  assert_int_equal(run("@ compare " TMP "/c_a.exr " TMP "/c_small.exr", out, sizeof out), 2);
  assert_non_null(strstr(out, "c_a.exr is 4x3 with 3 channels but"));
  assert_non_null(strstr(out, "c_small.exr is 3x3"));
  assert_ptr_equal(strchr(out, '\n'), out + strlen(out) - 1); /* exactly one line */
  assert_int_equal(run("@ compare " TMP "/c_a.exr " TMP "/c_rgba.exr --json", out, sizeof out), 2);
  assert_non_null(strstr(out, "with 4 channels"));
  assert_int_equal(run("@ compare " TMP "/c_a.exr " TMP "/nope.exr", out, sizeof out), 2);
  assert_non_null(strstr(out, "nope.exr"));
  assert_int_equal(run("@ compare " TMP "/c_a.exr", out, sizeof out), 2);
  assert_int_equal(run("@ compare " TMP "/c_a.exr " TMP "/c_b.exr --threshold -1", out,
                       sizeof out), 2);
  assert_int_equal(run("@ compare --help", out, sizeof out), 0);
  assert_non_null(strstr(out, "peak is 1.0"));
}

/* Reads a whole small text file into buf (fails the test when missing). */
static void slurp(const char *path, char *buf, size_t n) {
  FILE *f = fopen(path, "r");
  assert_non_null(f);
  size_t k = fread(buf, 1, n - 1, f);
  buf[k] = 0;
  fclose(f);
}

/* The string value of EXR metadata key in path, or "" when missing. */
static const char *attr(const char *path, const char *key) {
  static char v[256];
  char err[256];
  if (wl_image_read_attr(path, key, v, sizeof v, err, sizeof err)) v[0] = 0;
  return v;
}

static void test_cli_render_stopping_rules(void **state) {
  /* --time and --target-error stop early with exit 0 and a complete (not partial) image
   * whose waterlight:spp is the passes done; the stats carry stop and estimated_relmse;
   * --quality presets set spp and depth, --set overrides them; bad values exit 2 */
  wl_test_cl(state);
  char out[16384], js[16384];
  int rc = run("@ render scenes/tiny_pool.json --quiet --set film.spp=100000 --time 0.3 -o "
               TMP "/t.exr --stats-json " TMP "/t.json", out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  assert_string_equal(attr(TMP "/t.exr", "waterlight:stop"), "time");
  assert_string_equal(attr(TMP "/t.exr", "waterlight:partial"), "0");
  int spp = atoi(attr(TMP "/t.exr", "waterlight:spp"));
  assert_true(spp >= 1 && spp < 100000);
  slurp(TMP "/t.json", js, sizeof js);
  assert_non_null(strstr(js, "\"stop\":\t\"time\""));
  assert_non_null(strstr(js, "\"estimated_relmse\":\t"));
  /* a target any 2-pass render beats: stops at the first check, after 2 passes */
  rc = run("@ render scenes/tiny_pool.json --quiet --set film.spp=64 --target-error 1e6 -o "
           TMP "/e.exr --stats-json " TMP "/e.json", out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  assert_string_equal(attr(TMP "/e.exr", "waterlight:spp"), "2");
  assert_string_equal(attr(TMP "/e.exr", "waterlight:stop"), "target_error");
  slurp(TMP "/e.json", js, sizeof js);
  assert_non_null(strstr(js, "\"spp_done\":\t2,"));
  /* the stats block names the estimate */
  rc = run("@ render scenes/tiny_pool.json --set film.spp=2 -o " TMP "/s.exr", out, sizeof out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "estimated relMSE"));
  /* --quality draft is 4 spp, max_depth 3; a later --set wins over the preset */
  rc = run("@ render scenes/tiny_pool.json --quiet --quality draft -o " TMP "/q.exr "
           "--stats-json " TMP "/q.json", out, sizeof out);
  assert_int_equal(rc, 0);
  slurp(TMP "/q.json", js, sizeof js);
  assert_non_null(strstr(js, "\"spp_done\":\t4,"));
  const char *d = strstr(js, "\"rays_at_depth\":\t[16384, 16384, "); /* 4 x 64x64 paths */
  assert_non_null(d);
  int commas = 0;
  for (; *d && *d != ']'; ++d) commas += *d == ',';
  assert_int_equal(commas, 3); /* depths 0..3: max_depth 3 */
  rc = run("@ render scenes/tiny_pool.json --quiet --quality draft --set film.spp=2 -o " TMP
           "/q.exr --stats-json " TMP "/q.json", out, sizeof out);
  assert_int_equal(rc, 0);
  slurp(TMP "/q.json", js, sizeof js);
  assert_non_null(strstr(js, "\"spp_done\":\t2,"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --quality ultra", out, sizeof out), 2);
  assert_non_null(strstr(out, "--quality 'ultra'"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --time 0", out, sizeof out), 2);
  assert_non_null(strstr(out, "--time"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --time abc", out, sizeof out), 2);
  assert_int_equal(run("@ render scenes/tiny_pool.json --target-error -1", out, sizeof out), 2);
  assert_non_null(strstr(out, "--target-error"));
}

/* Seconds since some fixed point (CLOCK_MONOTONIC). */
static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Files in dir whose name contains part (0 when dir cannot be read). */
static int count_files(const char *dir, const char *part) {
  DIR *d = opendir(dir);
  int n = 0;
  if (!d) return 0;
  for (struct dirent *e; (e = readdir(d));) n += strstr(e->d_name, part) != NULL;
  closedir(d);
  return n;
}

static void test_cli_bad_output_path_refused_at_once(void **state) {
  /* issue 27: every output path (-o, film.output, --stats-json, the frame pattern) is checked
   * before any work: a missing or non-directory parent, a read-only directory, a directory
   * as the target, an unsupported format give exit 2 within a second of the binary's start-up
   * (the pool at 40 spp takes far longer to build and render: 27 s here), one line naming
   * the option and the path, and nothing created */
  (void)state;
  static const struct { const char *args, *names, *reason; } cases[] = {
      {"-o /nonexistent/x.exr", "-o /nonexistent/x.exr", "directory '/nonexistent' does not exist"},
      {"-o " TMP "/ok.exr -o " TMP "/nodir/x.png", TMP "/nodir/x.png", "does not exist"},
      {"-o scenes/pool.json/x.exr", "scenes/pool.json/x.exr", "is not a directory"},
      {"-o /proc/x.exr", "/proc/x.exr", "is not writable"},
      {"-o " TMP, TMP, "unsupported output format"},
      {"-o " TMP "/x.tga", "x.tga", "unsupported output format"},
      {"-o " TMP "/adir.exr", "adir.exr", "is a directory"},
      {"-o " TMP "/ok.exr --stats-json /nonexistent/s.json", "--stats-json /nonexistent/s.json",
       "does not exist"},
      {"--set film.output=/nonexistent/f.exr", "film.output (scenes/pool.json) /nonexistent/f.exr",
       "does not exist"},
      {"--frames 0:2 -o /nonexistent/fr.exr", "/nonexistent/fr_0000.exr", "does not exist"},
  };
  char out[8192], cmd[1024];
  mkdir(TMP "/adir.exr", 0755);
  /* the binary's own start-up (libraries; about 1 s under ASan) is not the render's work:
     measured as `render --help`'s time and allowed on top of the second */
  double startup = 1e9;
  for (int k = 0; k < 2; ++k) {
    const double t0 = now_s();
    assert_int_equal(run("@ render --help", out, sizeof out), 0);
    if (now_s() - t0 < startup) startup = now_s() - t0;
  }
  print_message("  start-up (render --help) %.2f s\n", startup);
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    remove(TMP "/ok.exr");
    snprintf(cmd, sizeof cmd, "@ render scenes/pool.json --set film.spp=40 %s", cases[i].args);
    const double t0 = now_s();
    const int rc = run(cmd, out, sizeof out);
    const double dt = now_s() - t0;
    print_message("  %-60s exit %d in %.2f s: %s", cases[i].args, rc, dt, out);
    assert_int_equal(rc, 2);
    assert_true(dt < 1.0 + startup);
    assert_non_null(strstr(out, cases[i].names));
    assert_non_null(strstr(out, cases[i].reason));
    assert_ptr_equal(strchr(out, '\n'), out + strlen(out) - 1); /* one line */
    assert_false(exists(TMP "/ok.exr"));
  }
  assert_int_equal(count_files(TMP, ".waterlight-probe-"), 0); /* the probe is removed */
}

static void test_cli_failed_write_falls_back(void **state) {
  /* issue 27: the output directory disappears during the render, so the final write fails
   * after the up-front check passed: the image goes to <stem>.fallback-<pid>.exr next to the
   * scene, the message names that path, exit 1; with the scene's directory gone too it goes
   * to $TMPDIR; the fallback holds the whole render (its spp attribute) */
  wl_test_cl(state);
  char out[16384], cmd[2048];
  const char *dirs[] = {TMP "/fb", TMP "/fb/scene", TMP "/fb/out", TMP "/fb/tmp"};
  for (int pass = 0; pass < 2; ++pass) {
    run("rm -rf " TMP "/fb", out, sizeof out);
    for (int i = 0; i < 4; ++i) mkdir(dirs[i], 0755);
    assert_int_equal(run("cp scenes/tiny_pool.json " TMP "/fb/scene/s.json", out, sizeof out), 0);
    /* --time 3: the render loop runs 3 s, the directories go 1.5 s after the start (the
       up-front check is done within milliseconds) */
    snprintf(cmd, sizeof cmd,
             "TMPDIR=" TMP "/fb/tmp @ render " TMP "/fb/scene/s.json --set film.width=32 "
             "--set film.height=32 --set film.spp=1000000 --time 3 --quiet -o " TMP
             "/fb/out/x.exr -o " TMP "/fb/out/x.png & pid=$!; sleep 1.5; rm -rf " TMP "/fb/out%s;"
             " wait $pid", pass ? " " TMP "/fb/scene" : "");
    const int rc = run(cmd, out, sizeof out);
    print_message("  %s", out);
    assert_int_equal(rc, 1);
    assert_non_null(strstr(out, "x.exr: directory"));
    const char *where = pass ? TMP "/fb/tmp" : TMP "/fb/scene";
    assert_int_equal(count_files(where, "x.fallback-"), 1);
    const char *msg = strstr(out, "the image was saved to ");
    assert_non_null(msg);
    char path[512];
    assert_int_equal(sscanf(msg + strlen("the image was saved to "), "%511s", path), 1);
    assert_non_null(strstr(path, where));
    assert_true(atol(attr(path, "waterlight:spp")) >= 1);
    assert_string_equal(attr(path, "waterlight:partial"), "0");
  }
}

static void test_cli_frames_and_resume(void **state) {
  /* --frames 0:1 writes sea_0000/sea_0001 (and per-frame stats); the sea moves between
   * them; --resume skips complete frames and renders only the missing one */
  wl_test_cl(state);
  char out[16384];
  remove(TMP "/sea_0000.exr");
  remove(TMP "/sea_0001.exr");
  remove(TMP "/sea_0002.exr");
  const char *small = " --set film.width=32 --set film.height=18 --set film.spp=1 --fps 2";
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "@ render scenes/ocean.json --frames 0:1%s -o " TMP "/sea.exr "
           "--stats-json " TMP "/sea.json --quiet", small);
  int rc = run(cmd, out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  assert_true(exists(TMP "/sea_0000.exr") && exists(TMP "/sea_0001.exr"));
  assert_true(exists(TMP "/sea_0000.json") && exists(TMP "/sea_0001.json"));
  assert_false(exists(TMP "/sea.exr"));
  int w, h, ch, w2, h2, ch2;
  float *a = NULL, *b = NULL;
  char err[256];
  assert_int_equal(wl_image_read(TMP "/sea_0000.exr", &w, &h, &ch, &a, err, sizeof err), 0);
  assert_int_equal(wl_image_read(TMP "/sea_0001.exr", &w2, &h2, &ch2, &b, err, sizeof err), 0);
  size_t differ = 0;
  for (int i = 0; i < w * h * ch; ++i) differ += a[i] != b[i];
  print_message("  frames 0 and 1: %zu of %d values differ\n", differ, w * h * ch);
  /* same seed and camera, so any difference is the sea having moved half a second on; the
   * smooth water's outcomes are discrete (sky, sun or depth), so only some pixels change */
  assert_true(differ > 10);
  free(a);
  free(b);
  snprintf(cmd, sizeof cmd, "@ render scenes/ocean.json --frames 0:2%s -o " TMP "/sea.exr "
           "--resume", small);
  rc = run(cmd, out, sizeof out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "frame 0 complete, skipped"));
  assert_non_null(strstr(out, "frame 1 complete, skipped"));
  assert_non_null(strstr(out, "wrote " TMP "/sea_0002.exr"));
  assert_int_equal(run("@ render scenes/ocean.json --frames 3:1", out, sizeof out), 2);
  /* --resume no longer needs --frames (issue 27: it continues a checkpoint, test_resume.c);
     a bad --checkpoint interval is exit 2 naming it */
  assert_int_equal(run("@ render scenes/tiny_pool.json --checkpoint -1", out, sizeof out), 2);
  assert_non_null(strstr(out, "--checkpoint"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --checkpoint 5s", out, sizeof out), 2);
}

static void test_cli_max_memory(void **state) {
  /* --max-memory: a budget the render fits only with smaller tiles gives the same image as
   * the default tiling (bit for bit: tiling never changes the samples); one below what the
   * scene's geometry and film need is refused with exit 1 and the breakdown, before
   * anything is written; a malformed size is exit 2 */
  wl_test_cl(state);
  char out[16384];
  const char *base = "@ render scenes/tiny_pool.json --set film.width=256 --set film.height=256"
                     " --set film.spp=2";
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "%s -o " TMP "/mm_a.exr --stats-json " TMP "/mm_a.json", base);
  assert_int_equal(run(cmd, out, sizeof out), 0);
  snprintf(cmd, sizeof cmd, "%s --max-memory 8M -o " TMP "/mm_b.exr --stats-json " TMP
           "/mm_b.json", base);
  int rc = run(cmd, out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  char js[16384];
  FILE *f = fopen(TMP "/mm_b.json", "r");
  assert_non_null(f);
  size_t n = fread(js, 1, sizeof js - 1, f);
  js[n] = 0;
  fclose(f);
  const char *t = strstr(js, "\"tile_pixels\":");
  assert_non_null(t);
  assert_true(atof(t + 14) < 65536); /* 256 x 256 paths did not fit in 8 MiB */
  assert_int_equal(run("@ compare " TMP "/mm_a.exr " TMP "/mm_b.exr --json", out, sizeof out), 0);
  assert_non_null(strstr(out, "\"rmse\":0,"));
  assert_non_null(strstr(out, "\"max_abs\":0,"));
  remove(TMP "/mm_c.exr");
  rc = run("@ render scenes/tiny_pool.json --max-memory 64K -o " TMP "/mm_c.exr", out, sizeof out);
  assert_int_equal(rc, 1);
  assert_non_null(strstr(out, "of device memory (geometry"));
  assert_non_null(strstr(out, "over the budget of 0.1 MiB"));
  assert_false(exists(TMP "/mm_c.exr"));
  assert_int_equal(run("@ render scenes/tiny_pool.json --max-memory 12Q", out, sizeof out), 2);
  assert_int_equal(run("@ render scenes/tiny_pool.json --max-memory -5M", out, sizeof out), 2);
}

static void test_cli_tuning_options(void **state) {
  /* --work-group and --tile-pixels change how the work is cut, never the samples: the image
   * is the default one bit for bit, and the stats report the tile asked for; out-of-range
   * or malformed values are exit 2 naming the option, before anything is written */
  wl_test_cl(state);
  char out[16384];
  const char *base = "@ render scenes/tiny_pool.json --set film.spp=2";
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "%s -o " TMP "/tu_a.exr", base);
  assert_int_equal(run(cmd, out, sizeof out), 0);
  snprintf(cmd, sizeof cmd, "%s --work-group 8 --tile-pixels 100 -o " TMP "/tu_b.exr"
           " --stats-json " TMP "/tu_b.json", base);
  int rc = run(cmd, out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  char js[16384];
  slurp(TMP "/tu_b.json", js, sizeof js);
  const char *t = strstr(js, "\"tile_pixels\":");
  assert_non_null(t);
  assert_int_equal(atoi(t + 14), 100);
  assert_int_equal(run("@ compare " TMP "/tu_a.exr " TMP "/tu_b.exr --json", out, sizeof out), 0);
  assert_non_null(strstr(out, "\"max_abs\":0,"));
  static const char *bad[] = {"--work-group 0", "--work-group 4097", "--work-group 8x",
                              "--tile-pixels 63", "--tile-pixels -1"};
  for (size_t i = 0; i < sizeof bad / sizeof *bad; ++i) {
    remove(TMP "/tu_c.exr");
    snprintf(cmd, sizeof cmd, "%s %s -o " TMP "/tu_c.exr", base, bad[i]);
    assert_int_equal(run(cmd, out, sizeof out), 2);
    char opt[32];
    snprintf(opt, sizeof opt, "%.*s", (int)strcspn(bad[i], " "), bad[i]);
    assert_non_null(strstr(out, opt));
    assert_false(exists(TMP "/tu_c.exr"));
  }
}

/* rmse of A against B through `waterlight compare --json` */
static double cli_rmse(const char *a, const char *b) {
  char cmd[1024], out[4096];
  snprintf(cmd, sizeof cmd, "@ compare %s %s --json", a, b);
  assert_int_equal(run(cmd, out, sizeof out), 0);
  const char *r = strstr(out, "\"rmse\":");
  assert_non_null(r);
  return atof(r + 7);
}

static void test_cli_frames_no_flicker(void **state) {
  /* issue 8's temporal stability: every frame of an animation uses the scene's seed (photon
   * and camera streams, and which photons hold precomputed irradiance), so with the ocean
   * frozen (--fps 1e6: 1 us between frames) two successive pm frames of pool-sun differ by
   * far less than the render's noise, measured as the rmse between two seeds of frame 0;
   * with the sea moving (24 fps) they differ by more than the frozen pair */
  wl_test_cl(state);
  char out[16384];
  const char *base = "@ render scenes/pool-sun.json --set film.width=48 --set film.height=48"
                     " --set film.spp=2 --set integrator.global_photons=20000"
                     " --set integrator.caustic_photons=100000 --quiet";
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "%s --frames 0:1 --fps 1e6 -o " TMP "/fl.exr", base);
  int rc = run(cmd, out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  snprintf(cmd, sizeof cmd, "%s --frames 0:1 --fps 24 -o " TMP "/mv.exr", base);
  assert_int_equal(run(cmd, out, sizeof out), 0);
  snprintf(cmd, sizeof cmd, "%s --set integrator.seed=2 -o " TMP "/s2.exr", base);
  assert_int_equal(run(cmd, out, sizeof out), 0);
  double frozen = cli_rmse(TMP "/fl_0000.exr", TMP "/fl_0001.exr");
  double moving = cli_rmse(TMP "/mv_0000.exr", TMP "/mv_0001.exr");
  double noise = cli_rmse(TMP "/fl_0000.exr", TMP "/s2.exr");
  print_message("frame-to-frame rmse: frozen sea %.3g, moving sea %.3g; seed noise %.3g\n",
                frozen, moving, noise);
  assert_true(frozen < 0.2 * noise);
  assert_true(moving > 2 * frozen);
}

static void test_cli_frames_progress(void **state) {
  /* --frames 0:2 (issue 25): each frame is written as it finishes and followed by one line
   * "frame F done (k of 3) in S s; T so far, ETA E": wrote f_0000 < frame 0 done < wrote
   * f_0001 < frame 1 done < ...; the last ETA is 0.0s */
  wl_test_cl(state);
  char out[65536];
  int rc = run("@ render scenes/ocean.json --frames 0:2 --set film.width=24 --set film.height=16"
               " --set film.spp=1 -o " TMP "/pg.exr", out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  const char *at = out;
  for (int f = 0; f < 3; ++f) {
    char wrote[128], done[64];
    snprintf(wrote, sizeof wrote, "wrote " TMP "/pg_%04d.exr", f);
    snprintf(done, sizeof done, "frame %d done (%d of 3) in ", f, f + 1);
    const char *w = strstr(at, wrote), *d = w ? strstr(w, done) : NULL;
    if (!w || !d) print_error("missing or out of order: '%s' then '%s' in:\n%s\n", wrote, done, out);
    assert_non_null(w);
    assert_non_null(d);
    assert_non_null(strstr(d, "so far, ETA "));
    at = d + strlen(done);
  }
  assert_non_null(strstr(at, "ETA 0.0s"));
}

static void test_cli_signals_keep_the_work(void **state) {
  /* SIGINT / SIGTERM in the middle of a long render: the pass in flight finishes, the image so
   * far is written (waterlight:partial = 1, waterlight:spp = the passes done, fewer than
   * asked), the exit code is 130 / 143 */
  wl_test_cl(state);
  char out[16384], cmd[1024];
  const char *sig[2] = {"INT", "TERM"};
  const int code[2] = {130, 143};
  for (int i = 0; i < 2; ++i) {
    remove(TMP "/sig.exr");
    snprintf(cmd, sizeof cmd,
             "@ render scenes/tiny_pool.json --set film.spp=1000000 --quiet -o " TMP "/sig.exr"
             " & pid=$!; sleep 4; kill -%s $pid; wait $pid", sig[i]);
    int rc = run(cmd, out, sizeof out);
    if (rc != code[i]) print_error("%s\n", out);
    assert_int_equal(rc, code[i]);
    assert_true(exists(TMP "/sig.exr"));
    assert_string_equal(attr(TMP "/sig.exr", "waterlight:partial"), "1");
    long spp = atol(attr(TMP "/sig.exr", "waterlight:spp"));
    print_message("SIG%s: exit %d, %ld passes written\n", sig[i], rc, spp);
    assert_true(spp >= 1 && spp < 1000000);
  }
}

int main(void) {
  setup(NULL);
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_cli_help_everywhere),
      cmocka_unit_test(test_cli_bad_input_exits_2),
      cmocka_unit_test(test_cli_no_device_exits_1),
      cmocka_unit_test(test_cli_render_writes_outputs),
      cmocka_unit_test(test_cli_bad_output_path_refused_at_once),
      cmocka_unit_test(test_cli_failed_write_falls_back),
      cmocka_unit_test(test_cli_devices_lists_pocl),
      cmocka_unit_test(test_cli_warnings_and_strict),
      cmocka_unit_test(test_cli_frames_and_resume),
      cmocka_unit_test(test_cli_compare_metrics_and_refusals),
      cmocka_unit_test(test_cli_render_stopping_rules),
      cmocka_unit_test(test_cli_max_memory),
      cmocka_unit_test(test_cli_tuning_options),
      cmocka_unit_test(test_cli_frames_no_flicker),
      cmocka_unit_test(test_cli_frames_progress),
      cmocka_unit_test(test_cli_signals_keep_the_work),
  };
  return cmocka_run_group_tests_name("cli", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
