/* test_image.c: the image.h contract (OpenImageIO shim). Pure host, no OpenCL.
 * Files go to build/test-tmp/image/, which the group setup creates and empties; run from the
 * repository root. 8-bit files are checked by reading them back with wl_image_read (code/255)
 * and comparing the codes exactly with the closed-form sRGB encoding. */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "image.h"

#define TMP_DIR "build/test-tmp/image"
#define ERRN 512
#define CODE_TOL 1e-3 /* code/255 read back, times 255, must be this close to an integer */

/* Reference encoding, written independently of the shim: IEC 61966-2-1 piecewise curve. */
static int ref_srgb_code(double linear, double stops) {
  double v = linear * pow(2.0, stops);
  if (!isfinite(v) || v < 0.0) v = 0.0;
  if (v > 1.0) v = 1.0;
  double e = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055;
  return (int)floor(e * 255.0 + 0.5);
}

static void rm_dir_contents(const char *dir) {
  DIR *d = opendir(dir);
  if (!d) return;
  struct dirent *e;
  char p[1024];
  while ((e = readdir(d)) != NULL) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
    remove(p);
  }
  closedir(d);
}

/* Number of entries in dir whose name contains ".tmp" (leftover temporary files). */
static int count_temp_files(const char *dir) {
  DIR *d = opendir(dir);
  if (!d) return -1;
  int n = 0;
  struct dirent *e;
  while ((e = readdir(d)) != NULL)
    if (strstr(e->d_name, ".tmp")) ++n;
  closedir(d);
  return n;
}

static int file_exists(const char *p) {
  struct stat st;
  return stat(p, &st) == 0;
}

/* Whole file into a malloc'd buffer; *n gets its size. */
static unsigned char *slurp(const char *p, size_t *n) {
  FILE *f = fopen(p, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long len = ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char *b = malloc(len > 0 ? (size_t)len : 1);
  *n = b ? fread(b, 1, (size_t)len, f) : 0;
  fclose(f);
  return b;
}

static int setup_dir(void **state) {
  (void)state;
  if (mkdir("build", 0777) != 0 && errno != EEXIST) return -1;
  if (mkdir("build/test-tmp", 0777) != 0 && errno != EEXIST) return -1;
  if (mkdir(TMP_DIR, 0777) != 0 && errno != EEXIST) return -1;
  rm_dir_contents(TMP_DIR);
  return 0;
}

/* Reads an 8-bit file back and returns its codes (malloc'd ints), checking the shape. */
static int *read_codes(const char *path, int want_w, int want_h, int want_ch) {
  char err[ERRN] = "";
  int w = 0, h = 0, ch = 0;
  float *px = NULL;
  int rc = wl_image_read(path, &w, &h, &ch, &px, err, sizeof err);
  if (rc != 0) fail_msg("%s", err);
  assert_int_equal(w, want_w);
  assert_int_equal(h, want_h);
  assert_int_equal(ch, want_ch);
  size_t n = (size_t)w * (size_t)h * (size_t)ch;
  int *codes = malloc(n * sizeof *codes);
  assert_non_null(codes);
  for (size_t i = 0; i < n; ++i) {
    double c = (double)px[i] * 255.0;
    codes[i] = (int)floor(c + 0.5);
    if (fabs(c - codes[i]) > CODE_TOL) fail_msg("value %d is not an 8-bit code: %g", (int)i, c);
  }
  free(px);
  return codes;
}

/* Writes a w x h x ch image, reads it back and requires the identical float bits. */
static void exr_round_trip(const char *path, int w, int h, int ch) {
  size_t n = (size_t)w * h * ch;
  float *px = malloc(n * sizeof *px);
  assert_non_null(px);
  uint64_t seed = 42;
  for (size_t i = 0; i < n; ++i) px[i] = (float)(wl_test_rand(&seed) * 20.0 - 5.0);
  /* Values that a lossy path would change: subnormal, -0, huge, tiny, non-dyadic. */
  px[0] = 1e-40f;
  px[1] = -0.0f;
  px[2] = 3.0e38f;
  px[3] = 1.17549435e-38f;
  px[n - 1] = 0.1f;
  char err[ERRN] = "";
  if (wl_image_write(path, w, h, ch, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  int rw = 0, rh = 0, rch = 0;
  float *back = NULL;
  if (wl_image_read(path, &rw, &rh, &rch, &back, err, sizeof err) != 0) fail_msg("%s", err);
  assert_int_equal(rw, w);
  assert_int_equal(rh, h);
  assert_int_equal(rch, ch);
  assert_memory_equal(back, px, n * sizeof *px);
  free(back);
  free(px);
}

static void test_image_exr_round_trip_rgb_bit_exact(void **state) {
  /* A 7x5 RGB EXR reads back with every float bit-identical (incl. subnormal, -0, 3e38). */
  (void)state;
  exr_round_trip(TMP_DIR "/rt3.exr", 7, 5, 3);
}

static void test_image_exr_round_trip_rgba_bit_exact(void **state) {
  /* 7x5 and 1x9 RGBA EXRs read back bit-identical, alpha included. */
  (void)state;
  exr_round_trip(TMP_DIR "/rt4.exr", 7, 5, 4);
  exr_round_trip(TMP_DIR "/rt4_column.exr", 1, 9, 4);
}

static void test_image_exr_keeps_nan_and_inf(void **state) {
  /* EXR stores what it is given: NaN stays NaN, +/-Inf stay infinite with their sign. */
  (void)state;
  float px[2 * 1 * 3] = {NAN, INFINITY, -INFINITY, 1.0f, 2.0f, 3.0f};
  char err[ERRN] = "";
  if (wl_image_write(TMP_DIR "/nan.exr", 2, 1, 3, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  int w, h, ch;
  float *back = NULL;
  if (wl_image_read(TMP_DIR "/nan.exr", &w, &h, &ch, &back, err, sizeof err) != 0)
    fail_msg("%s", err);
  assert_true(isnan(back[0]));
  assert_true(isinf(back[1]) && back[1] > 0);
  assert_true(isinf(back[2]) && back[2] < 0);
  assert_memory_equal(back + 3, px + 3, 3 * sizeof(float));
  free(back);
}

static void test_image_exr_metadata_round_trip(void **state) {
  /* String attributes written to an EXR read back unchanged; an absent key is an error. */
  (void)state;
  const wl_image_attr attrs[] = {
      {"waterlight:spp", "100"},
      {"waterlight:seconds", "12.345"},
      {"waterlight:seed", "18446744073709551615"},
      {"waterlight:integrator", "photon-path (caustics, media)"},
  };
  float px[3 * 3 * 3] = {0};
  char err[ERRN] = "", val[128];
  if (wl_image_write(TMP_DIR "/meta.exr", 3, 3, 3, px, attrs, 4, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  for (int i = 0; i < 4; ++i) {
    if (wl_image_read_attr(TMP_DIR "/meta.exr", attrs[i].key, val, sizeof val, err,
                           sizeof err) != 0)
      fail_msg("%s", err);
    assert_string_equal(val, attrs[i].value);
  }
  assert_int_equal(wl_image_read_attr(TMP_DIR "/meta.exr", "waterlight:nope", val, sizeof val,
                                      err, sizeof err), -1);
  assert_non_null(strstr(err, "meta.exr"));
  assert_non_null(strstr(err, "waterlight:nope"));
  /* A buffer too small for the value is refused rather than truncated. */
  assert_int_equal(wl_image_read_attr(TMP_DIR "/meta.exr", "waterlight:spp", val, 3, err,
                                      sizeof err), -1);
}

static void test_image_png_metadata_round_trip(void **state) {
  /* PNG keeps the attributes as text chunks and they read back unchanged. */
  (void)state;
  const wl_image_attr attrs[] = {{"waterlight:spp", "64"}, {"waterlight:seed", "7"}};
  float px[2 * 2 * 3] = {0};
  char err[ERRN] = "", val[64];
  if (wl_image_write(TMP_DIR "/meta.png", 2, 2, 3, px, attrs, 2, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  for (int i = 0; i < 2; ++i) {
    if (wl_image_read_attr(TMP_DIR "/meta.png", attrs[i].key, val, sizeof val, err,
                           sizeof err) != 0)
      fail_msg("%s", err);
    assert_string_equal(val, attrs[i].value);
  }
}

/* Known linear inputs and their 8-bit sRGB codes at 0 stops (the piecewise curve; gamma 2.2
 * would give 0, 19, 117, 186, 255, 255). */
static const float k_lin[] = {0.0f, 0.0031308f, 0.18f, 0.5f, 1.0f, 2.0f};
static const int k_code[] = {0, 10, 118, 188, 255, 255};
#define K_N ((int)(sizeof k_lin / sizeof k_lin[0]))

/* Writes the K_N known values as a K_N x 1 image (each value in all three channels, plus
 * alpha 1 when ch == 4) at `stops`, and checks every code against the reference. */
static void check_srgb_codes(const char *path, int ch, int read_ch, float stops) {
  float px[K_N * 4];
  for (int i = 0; i < K_N; ++i)
    for (int c = 0; c < ch; ++c) px[i * ch + c] = c == 3 ? 1.0f : k_lin[i];
  char err[ERRN] = "";
  if (wl_image_write(path, K_N, 1, ch, px, NULL, 0, stops, err, sizeof err) != 0)
    fail_msg("%s", err);
  int *codes = read_codes(path, K_N, 1, read_ch);
  for (int i = 0; i < K_N; ++i) {
    int want = ref_srgb_code(k_lin[i], stops);
    if (stops == 0.0f) assert_int_equal(want, k_code[i]); /* reference matches the table */
    for (int c = 0; c < 3; ++c) {
      if (codes[i * read_ch + c] != want)
        fail_msg("%s: input %g at %+g stops: code %d, want %d", path, k_lin[i], stops,
                 codes[i * read_ch + c], want);
    }
    if (read_ch == 4) assert_int_equal(codes[i * read_ch + 3], 255);
  }
  free(codes);
}

static void test_image_png_codes_match_closed_form_srgb(void **state) {
  /* PNG codes of 0, 0.0031308, 0.18, 0.5, 1, 2 are 0, 10, 118, 188, 255, 255 (RGB and RGBA). */
  (void)state;
  check_srgb_codes(TMP_DIR "/srgb3.png", 3, 3, 0.0f);
  check_srgb_codes(TMP_DIR "/srgb4.png", 4, 4, 0.0f);
}

static void test_image_png_exposure_plus_one_stop_doubles(void **state) {
  /* +1 stop encodes v like 0 stops encodes 2v (0.18 -> 0.36 -> code 162); -1 stop halves. */
  (void)state;
  check_srgb_codes(TMP_DIR "/exp_plus1.png", 3, 3, 1.0f);
  check_srgb_codes(TMP_DIR "/exp_minus1.png", 3, 3, -1.0f);
  float a[3] = {0.18f, 0.18f, 0.18f}, b[3] = {0.36f, 0.36f, 0.36f};
  char err[ERRN] = "";
  if (wl_image_write(TMP_DIR "/exp_a.png", 1, 1, 3, a, NULL, 0, 1.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  if (wl_image_write(TMP_DIR "/exp_b.png", 1, 1, 3, b, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  int *ca = read_codes(TMP_DIR "/exp_a.png", 1, 1, 3), *cb = read_codes(TMP_DIR "/exp_b.png", 1, 1, 3);
  assert_int_equal(ca[0], 162);
  assert_memory_equal(ca, cb, 3 * sizeof(int));
  free(ca);
  free(cb);
}

static void test_image_png_rgba_alpha_is_linear(void **state) {
  /* Alpha is stored linearly and without exposure: 0.5 -> 128, 0.25 -> 64; colour untouched. */
  (void)state;
  float px[2 * 4] = {0.18f, 0.18f, 0.18f, 0.5f, 0.5f, 0.5f, 0.5f, 0.25f};
  char err[ERRN] = "";
  if (wl_image_write(TMP_DIR "/alpha.png", 2, 1, 4, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  int *c = read_codes(TMP_DIR "/alpha.png", 2, 1, 4);
  assert_int_equal(c[0], 118);
  assert_int_equal(c[3], 128);
  assert_int_equal(c[4], 188);
  assert_int_equal(c[7], 64);
  free(c);
}

static void test_image_ppm_codes_match_closed_form_srgb(void **state) {
  /* PPM gets the same sRGB codes as PNG, at 0 and +1 stops; RGBA input drops alpha. */
  (void)state;
  check_srgb_codes(TMP_DIR "/srgb3.ppm", 3, 3, 0.0f);
  check_srgb_codes(TMP_DIR "/srgb_exp.ppm", 3, 3, 1.0f);
  check_srgb_codes(TMP_DIR "/srgb4.ppm", 4, 3, 0.0f);
}

static void test_image_ppm_is_binary_p6(void **state) {
  /* A 2x1 PPM is "P6" with maxval 255 followed by exactly 6 bytes of codes. */
  (void)state;
  float px[6] = {0.0f, 0.18f, 1.0f, 0.5f, 2.0f, 0.0031308f};
  char err[ERRN] = "";
  if (wl_image_write(TMP_DIR "/p6.ppm", 2, 1, 3, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  size_t n = 0;
  unsigned char *b = slurp(TMP_DIR "/p6.ppm", &n);
  assert_non_null(b);
  assert_true(n > 6);
  assert_memory_equal(b, "P6", 2);
  const unsigned char want[6] = {0, 118, 255, 188, 255, 10};
  assert_memory_equal(b + n - 6, want, 6);
  free(b);
}

static void test_image_png_nan_and_inf_become_zero(void **state) {
  /* NaN, +Inf and -Inf are written as code 0 in PNG and PPM; finite neighbours are unharmed. */
  (void)state;
  float px[2 * 4] = {NAN, INFINITY, -INFINITY, NAN, 0.18f, 0.18f, 0.18f, 1.0f};
  char err[ERRN] = "";
  if (wl_image_write(TMP_DIR "/nan.png", 2, 1, 4, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  int *c = read_codes(TMP_DIR "/nan.png", 2, 1, 4);
  for (int i = 0; i < 4; ++i) assert_int_equal(c[i], 0);
  assert_int_equal(c[4], 118);
  assert_int_equal(c[7], 255);
  free(c);
  if (wl_image_write(TMP_DIR "/nan.ppm", 2, 1, 4, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  c = read_codes(TMP_DIR "/nan.ppm", 2, 1, 3);
  for (int i = 0; i < 3; ++i) assert_int_equal(c[i], 0);
  assert_int_equal(c[3], 118);
  free(c);
}

static void test_image_extension_is_case_insensitive(void **state) {
  /* ".EXR" and ".Png" pick the EXR and PNG writers (EXR keeps 0.1f exactly, PNG quantizes). */
  (void)state;
  float px[3] = {0.1f, 0.18f, 2.0f};
  char err[ERRN] = "";
  if (wl_image_write(TMP_DIR "/upper.EXR", 1, 1, 3, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  if (wl_image_write(TMP_DIR "/mixed.Png", 1, 1, 3, px, NULL, 0, 0.0f, err, sizeof err) != 0)
    fail_msg("%s", err);
  int w, h, ch;
  float *back = NULL;
  if (wl_image_read(TMP_DIR "/upper.EXR", &w, &h, &ch, &back, err, sizeof err) != 0)
    fail_msg("%s", err);
  assert_memory_equal(back, px, sizeof px);
  free(back);
  int *c = read_codes(TMP_DIR "/mixed.Png", 1, 1, 3);
  assert_int_equal(c[1], 118);
  free(c);
  assert_int_equal(count_temp_files(TMP_DIR), 0);
}

static void test_image_unsupported_extension_refused(void **state) {
  /* .tga, .jpg and a name without extension are refused with the documented one-line message
   * and no file is created. */
  (void)state;
  static const char *paths[] = {TMP_DIR "/x.tga", TMP_DIR "/x.jpg", TMP_DIR "/noext"};
  float px[3] = {0};
  for (int i = 0; i < 3; ++i) {
    char err[ERRN] = "", want[ERRN];
    assert_int_equal(wl_image_write(paths[i], 1, 1, 3, px, NULL, 0, 0.0f, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s: unsupported output format (use .exr, .png or .ppm)",
             paths[i]);
    assert_string_equal(err, want);
    assert_false(file_exists(paths[i]));
  }
  assert_int_equal(count_temp_files(TMP_DIR), 0);
}

static void test_image_missing_directory_refused(void **state) {
  /* Writing into a directory that does not exist fails, names file and directory, creates
   * nothing (no directory, no file). */
  (void)state;
  float px[3] = {0};
  char err[ERRN] = "";
  const char *path = TMP_DIR "/no-such-dir/out.exr";
  assert_int_equal(wl_image_write(path, 1, 1, 3, px, NULL, 0, 0.0f, err, sizeof err), -1);
  assert_non_null(strstr(err, path));
  assert_non_null(strstr(err, "does not exist"));
  assert_null(strchr(err, '\n'));
  assert_false(file_exists(TMP_DIR "/no-such-dir"));
  assert_int_equal(count_temp_files(TMP_DIR), 0);
}

static void test_image_failed_write_leaves_old_file_intact(void **state) {
  /* Over an existing file, refused writes (w=0, h=-1, ch=2, ch=5, NULL pixels) return -1,
   * leave the old bytes untouched and leave no temporary file; a good write then replaces it. */
  (void)state;
  const char *path = TMP_DIR "/keep.png";
  float px[4 * 2 * 4];
  for (int i = 0; i < 4 * 2 * 4; ++i) px[i] = 0.25f;
  char err[ERRN] = "";
  if (wl_image_write(path, 4, 2, 3, px, NULL, 0, 0.0f, err, sizeof err) != 0) fail_msg("%s", err);
  size_t n0 = 0;
  unsigned char *before = slurp(path, &n0);
  assert_non_null(before);
  struct { int w, h, ch; const float *px; } bad[] = {
      {0, 2, 3, px}, {4, -1, 3, px}, {4, 2, 2, px}, {4, 2, 5, px}, {4, 2, 3, NULL}};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
    err[0] = '\0';
    assert_int_equal(wl_image_write(path, bad[i].w, bad[i].h, bad[i].ch, bad[i].px, NULL, 0,
                                    0.0f, err, sizeof err), -1);
    assert_non_null(strstr(err, path));
    size_t n1 = 0;
    unsigned char *after = slurp(path, &n1);
    assert_non_null(after);
    assert_int_equal(n1, n0);
    assert_memory_equal(after, before, n0);
    free(after);
    assert_int_equal(count_temp_files(TMP_DIR), 0);
  }
  free(before);
  for (int i = 0; i < 4 * 2 * 3; ++i) px[i] = 1.0f;
  if (wl_image_write(path, 4, 2, 3, px, NULL, 0, 0.0f, err, sizeof err) != 0) fail_msg("%s", err);
  int *c = read_codes(path, 4, 2, 3);
  assert_int_equal(c[0], 255);
  free(c);
  assert_int_equal(count_temp_files(TMP_DIR), 0);
}

static void test_image_target_directory_refused_without_leftovers(void **state) {
  /* When the target is a directory the image is encoded to the temporary file, the rename
   * fails, -1 is returned, the temporary file is removed and the directory is untouched. */
  (void)state;
  const char *path = TMP_DIR "/is_a_dir.png";
  if (mkdir(path, 0777) != 0 && errno != EEXIST) fail_msg("mkdir %s failed", path);
  float px[2 * 2 * 3] = {0};
  char err[ERRN] = "";
  assert_int_equal(wl_image_write(path, 2, 2, 3, px, NULL, 0, 0.0f, err, sizeof err), -1);
  assert_non_null(strstr(err, path));
  assert_null(strchr(err, '\n'));
  struct stat st;
  assert_int_equal(stat(path, &st), 0);
  assert_true(S_ISDIR(st.st_mode));
  assert_int_equal(count_temp_files(TMP_DIR), 0);
  rmdir(path);
}

static void test_image_error_fits_small_buffer(void **state) {
  /* A short err buffer gets a truncated, NUL-terminated message; err NULL is allowed. */
  (void)state;
  float px[3] = {0};
  char err[8];
  memset(err, 'z', sizeof err);
  assert_int_equal(wl_image_write(TMP_DIR "/x.tga", 1, 1, 3, px, NULL, 0, 0.0f, err, sizeof err),
                   -1);
  assert_int_equal(strlen(err), sizeof err - 1);
  assert_int_equal(wl_image_write(TMP_DIR "/x.tga", 1, 1, 3, px, NULL, 0, 0.0f, NULL, 0), -1);
}

static void test_image_read_missing_file_fails(void **state) {
  /* Reading a file that does not exist returns -1, *px NULL, and a message naming the file. */
  (void)state;
  int w, h, ch;
  float *px = (float *)&w; /* must be reset to NULL */
  char err[ERRN] = "";
  assert_int_equal(wl_image_read(TMP_DIR "/missing.exr", &w, &h, &ch, &px, err, sizeof err), -1);
  assert_null(px);
  assert_non_null(strstr(err, "missing.exr"));
  assert_null(strchr(err, '\n'));
  char val[16];
  assert_int_equal(wl_image_read_attr(TMP_DIR "/missing.exr", "waterlight:spp", val, sizeof val,
                                      err, sizeof err), -1);
  assert_non_null(strstr(err, "missing.exr"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_image_exr_round_trip_rgb_bit_exact),
      cmocka_unit_test(test_image_exr_round_trip_rgba_bit_exact),
      cmocka_unit_test(test_image_exr_keeps_nan_and_inf),
      cmocka_unit_test(test_image_exr_metadata_round_trip),
      cmocka_unit_test(test_image_png_metadata_round_trip),
      cmocka_unit_test(test_image_png_codes_match_closed_form_srgb),
      cmocka_unit_test(test_image_png_exposure_plus_one_stop_doubles),
      cmocka_unit_test(test_image_png_rgba_alpha_is_linear),
      cmocka_unit_test(test_image_ppm_codes_match_closed_form_srgb),
      cmocka_unit_test(test_image_ppm_is_binary_p6),
      cmocka_unit_test(test_image_png_nan_and_inf_become_zero),
      cmocka_unit_test(test_image_extension_is_case_insensitive),
      cmocka_unit_test(test_image_unsupported_extension_refused),
      cmocka_unit_test(test_image_missing_directory_refused),
      cmocka_unit_test(test_image_failed_write_leaves_old_file_intact),
      cmocka_unit_test(test_image_target_directory_refused_without_leftovers),
      cmocka_unit_test(test_image_error_fits_small_buffer),
      cmocka_unit_test(test_image_read_missing_file_fails),
  };
  return cmocka_run_group_tests_name("image", tests, setup_dir, NULL);
}
