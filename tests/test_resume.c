/* test_resume.c: nothing lost (issue 27): renders are deterministic, and a render killed
 * after a checkpoint and resumed is the uninterrupted render bit for bit.
 *  - determinism: pt, pm and sppm, on the tiny pool and in a medium (cons_fog), twice each:
 *    identical images (the independent answer a resume is checked against);
 *  - the library's round trip: a checkpoint after pass 2 written to EXR, read back and
 *    resumed equals the uninterrupted image (and taking it does not change the render);
 *  - the command line: kill -9 after the second checkpoint (WL_TEST_KILL_AFTER_CHECKPOINT),
 *    then --resume: `waterlight compare` max_abs 0 against the uninterrupted render, for pt,
 *    pm and sppm; a checkpoint of another scene, override or spp, or a corrupt one, is
 *    refused with exit 2 and left as it was; --frames loses nothing but the frame in flight's
 *    passes after its last checkpoint; kill -9 at random moments never leaves a corrupt or
 *    missing file and the resumed image is still the uninterrupted one.
 * Renders are 32x32 (cons_fog 64x4) with a few passes and few photons. */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "checkpoint.h"
#include "image.h"
#include "pathtrace.h"
#include "scene.h"

#define TMP "build/test-tmp/resume"
#define NPASS 6

typedef struct {
  const char *name, *scene;
  const char *sets[6];
  int nsets;
} rcase;

#define PH "integrator.global_photons=2000", "integrator.caustic_photons=5000"
static const rcase cases[] = {
    {"pool pt", "scenes/tiny_pool.json",
     {"film.width=32", "film.height=32", "film.spp=6", "integrator.type=\"pt\""}, 4},
    {"pool pm", "scenes/tiny_pool.json",
     {"film.width=32", "film.height=32", "film.spp=6", "integrator.type=\"pm\"", PH}, 6},
    {"pool sppm", "scenes/tiny_pool.json",
     {"film.width=32", "film.height=32", "film.spp=6", "integrator.type=\"sppm\"",
      "integrator.photons_per_pass=2000"}, 5},
    {"fog pt", "tests/scenes/cons_fog.json", {"film.spp=6", "integrator.type=\"pt\""}, 2},
    {"fog pm", "tests/scenes/cons_fog.json",
     {"film.spp=6", "integrator.caustic_photons=20000"}, 2},
    /* (sppm does not render media: the loader refuses it) */
    {"fog pm march", "tests/scenes/cons_fog.json",
     {"film.spp=6", "integrator.caustic_photons=20000", "integrator.volume_estimate=\"march\"",
      "integrator.volume_steps=8"}, 4},
};
#define NCASES (sizeof cases / sizeof cases[0])
static float *refs[NCASES]; /* the uninterrupted images (test 1) */
static int ref_w[NCASES], ref_h[NCASES];

static const char *wl_bin(void) {
  const char *b = getenv("WL_BIN");
  return b && *b ? b : "build/waterlight";
}

/* Runs cmd through sh ("@" = the binary), stdout+stderr into out; returns the exit status,
 * 128 + signal when killed. */
static int run(const char *cmd, char *out, size_t n) {
  char expanded[3072], full[4096];
  size_t k = 0;
  for (const char *c = cmd; *c && k + 256 < sizeof expanded; ++c) {
    if (*c == '@') k += (size_t)snprintf(expanded + k, sizeof expanded - k, "%s", wl_bin());
    else expanded[k++] = *c;
  }
  expanded[k] = 0;
  snprintf(full, sizeof full, "{ %s\n} > " TMP "/out.txt 2>&1", expanded);
  const int st = system(full);
  FILE *f = fopen(TMP "/out.txt", "r");
  size_t got = f ? fread(out, 1, n - 1, f) : 0;
  if (f) fclose(f);
  out[got] = 0;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int exists(const char *p) {
  struct stat sb;
  return stat(p, &sb) == 0;
}

/* The case's --set options for the command line. */
static void cli_sets(const rcase *c, char *buf, size_t n) {
  size_t k = 0;
  buf[0] = 0;
  for (int i = 0; i < c->nsets; ++i)
    k += (size_t)snprintf(buf + k, n - k, " --set '%s'", c->sets[i]);
}

static float *render_case(wl_cl *cl, const rcase *c, const wl_checkpoint_hook *hook,
                          int *w, int *h) {
  char err[1024];
  wl_scene s;
  assert_int_equal(wl_scene_load(c->scene, c->sets, c->nsets, &s, err, sizeof err), 0);
  wl_render_opts o = {0};
  wl_render_stats st;
  float *rgb = NULL;
  cl_int e = wl_render_checkpointed(cl, &s, &o, NULL, hook, &rgb, &st);
  if (e) fail_msg("%s: render failed: %s", c->name, wl_cl_err_name(e));
  assert_int_equal(st.spp_done, s.spp);
  /* sppm's error estimate needs every pass's sums, which a checkpoint does not keep: a
   * resumed sppm render reports it as not estimated (-1) rather than a wrong figure */
  if (s.integrator_type == WL_INTEGRATOR_SPPM && s.spp >= 4) {
    if (hook && hook->resume) assert_true(st.estimated_relmse == -1);
    else assert_true(st.estimated_relmse >= 0);
  }
  *w = s.width, *h = s.height;
  wl_scene_free(&s);
  return rgb;
}

/* The library hook: a checkpoint after pass `at`, written to `path`. */
typedef struct {
  int at, saved;
  const char *path;
} lib_hook;
static int lib_due(void *user, int passes, int final) {
  (void)final;
  return passes == ((lib_hook *)user)->at;
}
static void lib_save(void *user, const wl_checkpoint *ck) {
  lib_hook *lh = user;
  char err[1024];
  wl_checkpoint c = *ck;
  c.scene_hash = 0x1234abcd5678ef90ull;
  if (wl_checkpoint_write(lh->path, &c, err, sizeof err)) fail_msg("%s", err);
  lh->saved++;
}

/* TMP/lib<i>.checkpoint.exr: case i's checkpoint after pass 2 (test 1 writes it). */
static void lib_path(size_t i, char *buf, size_t n) {
  snprintf(buf, n, TMP "/lib%zu.checkpoint.exr", i);
}

static void test_resume_runs_are_deterministic(void **state) {
  /* every case rendered twice: identical images, so a resumed render has an exact answer.
   * The second run also writes a checkpoint after pass 2 for the next test (it only reads
   * the device's buffers: were it to change the render, this test would fail) */
  wl_cl *cl = wl_test_cl(state);
  for (size_t i = 0; i < NCASES; ++i) {
    int w, h;
    char path[256];
    lib_path(i, path, sizeof path);
    remove(path);
    lib_hook lh = {.at = 2, .path = path};
    wl_checkpoint_hook hook = {.due = lib_due, .save = lib_save, .user = &lh};
    refs[i] = render_case(cl, &cases[i], NULL, &ref_w[i], &ref_h[i]);
    float *again = render_case(cl, &cases[i], &hook, &w, &h);
    assert_int_equal(lh.saved, 1);
    const size_t n = (size_t)w * h * 3;
    size_t differ = 0;
    for (size_t k = 0; k < n; ++k) differ += memcmp(&refs[i][k], &again[k], sizeof(float)) != 0;
    print_message("  %-12s %dx%d: %zu of %zu values differ between two runs\n", cases[i].name,
                  w, h, differ, n);
    assert_int_equal(differ, 0);
    free(again);
  }
}

static void test_resume_library_round_trip(void **state) {
  /* test 1's checkpoints (after pass 2 of 6, in EXR) read back and resumed give the
   * uninterrupted image bit for bit; the file's R, G, B are the image after 2 passes */
  wl_cl *cl = wl_test_cl(state);
  char err[1024], path[256];
  for (size_t i = 0; i < NCASES; ++i) {
    if (!refs[i]) skip();
    int w, h;
    wl_checkpoint ck;
    lib_path(i, path, sizeof path);
    if (wl_checkpoint_read(path, &ck, err, sizeof err)) fail_msg("%s", err);
    assert_int_equal(ck.passes, 2);
    assert_true(ck.scene_hash == 0x1234abcd5678ef90ull);
    assert_int_equal(ck.sppm_stats != NULL, strstr(cases[i].name, "sppm") != NULL);
    float *preview = NULL, *two = wl_checkpoint_image(&ck);
    int pw, ph, pc;
    assert_int_equal(wl_image_read(path, &pw, &ph, &pc, &preview, err, sizeof err), 0);
    for (int k = 0; k < pw * ph; ++k) /* R, G, B first */
      for (int c = 0; c < 3; ++c) assert_true(preview[(size_t)k * pc + c] == two[3 * k + c]);
    free(preview);
    free(two);
    wl_checkpoint_hook hook = {.resume = &ck};
    float *resumed = render_case(cl, &cases[i], &hook, &w, &h);
    const size_t n = (size_t)w * h * 3;
    size_t differ = 0;
    for (size_t k = 0; k < n; ++k) differ += memcmp(&refs[i][k], &resumed[k], sizeof(float)) != 0;
    print_message("  %-12s resumed after 2 of %d passes: %zu of %zu values differ\n",
                  cases[i].name, NPASS, differ, n);
    assert_int_equal(differ, 0);
    free(resumed);
    wl_checkpoint_free(&ck);
  }
}

/* Writes refs[i] as TMP/ref<i>.exr for `waterlight compare`. */
static void write_ref(size_t i, char *path, size_t n) {
  char err[1024];
  snprintf(path, n, TMP "/ref%zu.exr", i);
  if (wl_image_write(path, ref_w[i], ref_h[i], 3, refs[i], NULL, 0, 0, err, sizeof err))
    fail_msg("%s", err);
}

/* `waterlight compare a b --json`'s max_abs (-1 when it fails). */
static double max_abs(const char *a, const char *b) {
  char cmd[1024], out[4096];
  snprintf(cmd, sizeof cmd, "@ compare %s %s --json", a, b);
  if (run(cmd, out, sizeof out)) return -1;
  const char *m = strstr(out, "\"max_abs\":");
  return m ? atof(m + 10) : -1;
}

static const char *attr(const char *path, const char *key) {
  static char v[256];
  char err[256];
  if (wl_image_read_attr(path, key, v, sizeof v, err, sizeof err)) v[0] = 0;
  return v;
}

static void test_resume_kill9_after_second_checkpoint(void **state) {
  /* pt, pm and sppm: the render dies by SIGKILL right after writing its second checkpoint
   * (exit 137, no output, the checkpoint holds 2 passes); --resume finishes it: max_abs 0
   * against the uninterrupted render, and the checkpoint is gone */
  wl_test_cl(state);
  char out[16384], cmd[2048], sets[512], ref[256];
  for (size_t i = 0; i < 3; ++i) {
    if (!refs[i]) skip();
    write_ref(i, ref, sizeof ref);
    cli_sets(&cases[i], sets, sizeof sets);
    remove(TMP "/k.exr");
    remove(TMP "/k.checkpoint.exr");
    snprintf(cmd, sizeof cmd, "WL_TEST_KILL_AFTER_CHECKPOINT=2 @ render %s%s --checkpoint 0 "
             "--quiet -o " TMP "/k.exr", cases[i].scene, sets);
    int rc = run(cmd, out, sizeof out);
    if (rc != 137) print_error("%s\n", out);
    assert_int_equal(rc, 137);
    assert_false(exists(TMP "/k.exr"));
    assert_string_equal(attr(TMP "/k.checkpoint.exr", "waterlight:checkpoint_passes"), "2");
    snprintf(cmd, sizeof cmd, "@ render %s%s --checkpoint 0 --resume -o " TMP "/k.exr",
             cases[i].scene, sets);
    rc = run(cmd, out, sizeof out);
    if (rc) print_error("%s\n", out);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "2 of 6 passes done"));
    const double m = max_abs(TMP "/k.exr", ref);
    print_message("  %-10s killed after checkpoint 2, resumed: max_abs %g\n", cases[i].name, m);
    assert_true(m == 0);
    assert_false(exists(TMP "/k.checkpoint.exr"));
  }
}

/* The whole file as bytes (malloc'd, *n its size); NULL when it cannot be read. */
static char *slurp(const char *path, size_t *n) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long len = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *b = malloc((size_t)len + 1);
  *n = b ? fread(b, 1, (size_t)len, f) : 0;
  fclose(f);
  return b;
}

static void test_resume_refuses_another_render(void **state) {
  /* a checkpoint of the pool (pt, 1 pass) is refused for another override, another spp and
   * another scene file with the same settings: exit 2 naming the checkpoint and the reason,
   * no output, the checkpoint byte for byte as it was; a corrupt checkpoint is refused too */
  wl_test_cl(state);
  char out[16384], cmd[2048], sets[512];
  cli_sets(&cases[0], sets, sizeof sets);
  remove(TMP "/rf.exr");
  remove(TMP "/rf.checkpoint.exr");
  snprintf(cmd, sizeof cmd, "WL_TEST_KILL_AFTER_CHECKPOINT=1 @ render %s%s --checkpoint 0 "
           "--quiet -o " TMP "/rf.exr", cases[0].scene, sets);
  assert_int_equal(run(cmd, out, sizeof out), 137);
  size_t n0, n1;
  char *before = slurp(TMP "/rf.checkpoint.exr", &n0);
  assert_non_null(before);
  /* the pool with its light at 41 instead of 40, as a file of its own */
  assert_int_equal(run("sed 's/\"radiance\": 40/\"radiance\": 41/' scenes/tiny_pool.json > "
                       TMP "/other.json && ! cmp -s scenes/tiny_pool.json " TMP "/other.json",
                       out, sizeof out), 0);
  static const struct { const char *scene, *extra, *why; } bad[] = {
      {"scenes/tiny_pool.json", " --set materials[light].radiance=41", "another scene"},
      {"scenes/tiny_pool.json", " --set film.spp=7", "another scene"},
      {TMP "/other.json", "", "another scene"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
    snprintf(cmd, sizeof cmd, "@ render %s%s%s --resume -o " TMP "/rf.exr", bad[i].scene, sets,
             bad[i].extra);
    const int rc = run(cmd, out, sizeof out);
    print_message("  %s%s: exit %d: %s", bad[i].scene, bad[i].extra, rc, out);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(out, "rf.checkpoint.exr"));
    assert_non_null(strstr(out, bad[i].why));
    assert_false(exists(TMP "/rf.exr"));
    char *after = slurp(TMP "/rf.checkpoint.exr", &n1);
    assert_non_null(after);
    assert_true(n0 == n1 && !memcmp(before, after, n0));
    free(after);
  }
  /* a complete output beside it does not skip the check (the checkpoint is continued, or
     refused, before a complete output counts) */
  snprintf(cmd, sizeof cmd, "@ render %s%s --quiet -o " TMP "/rf.exr", cases[0].scene, sets);
  assert_int_equal(run(cmd, out, sizeof out), 0);
  snprintf(cmd, sizeof cmd, "@ render %s%s%s --resume -o " TMP "/rf.exr", bad[0].scene, sets,
           bad[0].extra);
  assert_int_equal(run(cmd, out, sizeof out), 2);
  assert_non_null(strstr(out, bad[0].why));
  remove(TMP "/rf.exr");
  FILE *f = fopen(TMP "/rf.checkpoint.exr", "wb"); /* half a checkpoint */
  assert_non_null(f);
  assert_int_equal(fwrite(before, 1, n0 / 2, f), n0 / 2);
  fclose(f);
  snprintf(cmd, sizeof cmd, "@ render %s%s --resume -o " TMP "/rf.exr", cases[0].scene, sets);
  const int rc = run(cmd, out, sizeof out);
  print_message("  corrupt checkpoint: exit %d: %s", rc, out);
  assert_int_equal(rc, 2);
  assert_non_null(strstr(out, "delete it"));
  assert_false(exists(TMP "/rf.exr"));
  free(before);
}

static void test_resume_frames_lose_only_the_frame_in_flight(void **state) {
  /* --frames 0:1 --checkpoint 0 killed after frame 1's second checkpoint (frame 0 has 5, the
   * last pass takes none): frame 0 is complete and skipped on --resume, frame 1 goes on from
   * 2 passes; both equal an uninterrupted --frames render (max_abs 0) */
  wl_test_cl(state);
  char out[16384], cmd[2048];
  const char *base = "@ render scenes/ocean.json --set film.width=32 --set film.height=18 "
                     "--set film.spp=6 --fps 2 --frames 0:1 --quiet";
  for (int f = 0; f < 2; ++f) {
    char p[128];
    snprintf(p, sizeof p, TMP "/fr_%04d.exr", f);
    remove(p);
  }
  snprintf(cmd, sizeof cmd, "%s -o " TMP "/fu.exr", base);
  assert_int_equal(run(cmd, out, sizeof out), 0);
  snprintf(cmd, sizeof cmd, "WL_TEST_KILL_AFTER_CHECKPOINT=7 %s --checkpoint 0 -o " TMP
           "/fr.exr", base);
  assert_int_equal(run(cmd, out, sizeof out), 137);
  assert_true(exists(TMP "/fr_0000.exr"));
  assert_false(exists(TMP "/fr_0000.checkpoint.exr"));
  assert_false(exists(TMP "/fr_0001.exr"));
  assert_string_equal(attr(TMP "/fr_0001.checkpoint.exr", "waterlight:checkpoint_passes"), "2");
  snprintf(cmd, sizeof cmd, "@ render scenes/ocean.json --set film.width=32 --set "
           "film.height=18 --set film.spp=6 --fps 2 --frames 0:1 --checkpoint 0 --resume -o "
           TMP "/fr.exr");
  const int rc = run(cmd, out, sizeof out);
  if (rc) print_error("%s\n", out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "frame 0 complete, skipped"));
  assert_non_null(strstr(out, "2 of 6 passes done"));
  assert_true(max_abs(TMP "/fr_0000.exr", TMP "/fu_0000.exr") == 0);
  assert_true(max_abs(TMP "/fr_0001.exr", TMP "/fu_0001.exr") == 0);
  assert_false(exists(TMP "/fr_0001.checkpoint.exr"));
}

static void test_resume_random_kills(void **state) {
  /* a few kill -9 at random moments of a pm render with a checkpoint after every pass: after
   * each, the checkpoint, when there is one, reads back whole, and the output is absent or
   * complete; resumed to the end, the image is the uninterrupted one (max_abs 0).
   * tools/kill-trials.sh runs 100 of these (docs/scenes.md has the results). */
  wl_test_cl(state);
  if (!refs[1]) skip();
  char out[16384], cmd[2048], sets[512], ref[256], err[1024];
  write_ref(1, ref, sizeof ref);
  cli_sets(&cases[1], sets, sizeof sets);
  unsigned seed = (unsigned)time(NULL);
  print_message("  seed %u\n", seed);
  srand(seed);
  for (int t = 0; t < 3; ++t) {
    remove(TMP "/rk.exr");
    remove(TMP "/rk.checkpoint.exr");
    int killed_in = 0, seen = 0;
    for (int round = 0; round < 8; ++round) { /* kill until a run gets through (8 at most) */
      const int ms = 100 + rand() % 1000;
      snprintf(cmd, sizeof cmd, "@ render %s%s --checkpoint 0 --resume --quiet -o " TMP
               "/rk.exr & pid=$!; sleep %d.%03d; kill -9 $pid 2>/dev/null; wait $pid",
               cases[1].scene, sets, ms / 1000, ms % 1000);
      const int rc = run(cmd, out, sizeof out);
      if (exists(TMP "/rk.checkpoint.exr")) {
        wl_checkpoint ck;
        if (wl_checkpoint_read(TMP "/rk.checkpoint.exr", &ck, err, sizeof err))
          fail_msg("after a kill at %d ms: corrupt checkpoint: %s", ms, err);
        wl_checkpoint_free(&ck);
      }
      if (exists(TMP "/rk.exr"))
        assert_string_equal(attr(TMP "/rk.exr", "waterlight:partial"), "0");
      /* once there was a checkpoint, there is always one or the finished image */
      if (seen && !exists(TMP "/rk.checkpoint.exr") && !exists(TMP "/rk.exr"))
        fail_msg("after a kill at %d ms: neither the checkpoint nor the image exists", ms);
      seen |= exists(TMP "/rk.checkpoint.exr");
      if (rc == 0) break;
      if (rc != 137) print_error("%s\n", out);
      assert_int_equal(rc, 137);
      killed_in++;
    }
    if (!exists(TMP "/rk.exr")) { /* a loaded machine: every run was killed; finish it */
      snprintf(cmd, sizeof cmd, "@ render %s%s --checkpoint 0 --resume --quiet -o " TMP
               "/rk.exr", cases[1].scene, sets);
      assert_int_equal(run(cmd, out, sizeof out), 0);
    }
    const double m = max_abs(TMP "/rk.exr", ref);
    print_message("  trial %d: %d kills, then done: max_abs %g\n", t, killed_in, m);
    assert_true(m == 0);
  }
}

int main(void) {
  mkdir("build", 0755);
  mkdir("build/test-tmp", 0755);
  mkdir(TMP, 0755);
  if (getenv("WL_TEST_FILTER")) cmocka_set_test_filter(getenv("WL_TEST_FILTER"));
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_resume_runs_are_deterministic),
      cmocka_unit_test(test_resume_library_round_trip),
      cmocka_unit_test(test_resume_kill9_after_second_checkpoint),
      cmocka_unit_test(test_resume_refuses_another_render),
      cmocka_unit_test(test_resume_frames_lose_only_the_frame_in_flight),
      cmocka_unit_test(test_resume_random_kills),
  };
  const int rc = cmocka_run_group_tests_name("resume", tests, wl_test_cl_setup,
                                             wl_test_cl_teardown);
  for (size_t i = 0; i < NCASES; ++i) free(refs[i]);
  return rc;
}
