/* test_ocean_export.c: `waterlight ocean SCENE --frames A:B --out DIR` (host/ocean_export.[ch]):
 * the maps and meshes read back and compared with the mesh the renderer builds, and the
 * Jacobian against finite differences of the displacement.
 *
 * - Files: every lattice vertex of the scene's ocean, moved by wl_scene_apply_ocean as a render
 *   does, equals (float) (rest position + displacement map sample) and its normal equals the
 *   normal map sample, bit for bit; the OBJ and PLY, read back here with strtof, hold the same
 *   triangles with the same float vertices and normals (Assimp writes 9 significant digits,
 *   which round-trip a float; its own readers parse numbers only approximately, 1e-6 off);
 *   foam = clamp(coverage - J, 0, 1) exactly.
 * - Jacobian, one wave (WL_OCEAN_SINGLE): every field holds only the modes +-K, for which the
 *   central difference with step h is exactly sin(k h)/(k h) times the derivative, so the
 *   corrected differences of the displacement map give J to float rounding (1e-5).
 * - Jacobian, a Phillips sea: with F_K the DFT of a displacement map, the central difference
 *   in x errs by at most E_x = sum_K |F_K| |k_x - sin(k_x h)/h| (each mode's error, triangle
 *   inequality), plus u max|D| / h for the float samples (u = 2^-24); J's error follows from the
 *   product rule with the differences' own values; plus 1e-5 for the device's float FFTs.
 */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"

#include <complex.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "image.h"
#include "ocean.h"
#include "ocean_export.h"
#include "scene.h"

#define PI 3.14159265358979323846
#define TMP "build/tests/ocean_export"
#define U 5.9604644775390625e-08 /* 2^-24: float rounding */

static const char *scene_json =
    "{\"camera\":{\"position\":[0,5,-20],\"look_at\":[0,0,0],\"fov_deg\":50},"
    "\"film\":{\"width\":16,\"height\":16,\"spp\":1},"
    "\"materials\":[{\"name\":\"water\",\"type\":\"dielectric\"}],"
    "\"shapes\":[{\"type\":\"ocean\",\"material\":\"water\",\"resolution\":64,\"size\":64,"
    "\"origin\":[3,-5],\"extent\":[-40,-20,50,30],\"wind_speed\":8,\"wind_dir\":25,"
    "\"rms_height\":1.0,\"l\":2.5,\"choppiness\":2.5,\"time\":0.25,\"y\":-0.5}]}";

/* Runs `waterlight ocean ARGS` with its output in TMP/log.txt; the exit code. */
static int run_ocean(const char *args) {
  const char *bin = getenv("WL_BIN");
  char cmd[2048];
  snprintf(cmd, sizeof cmd, "%s ocean %s > " TMP "/log.txt 2>&1",
           bin && *bin ? bin : "build/waterlight", args);
  int st = system(cmd);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void read_map(const char *path, int n, int ch, float *px) {
  static const char *const names[] = {"R", "G", "B", "J"};
  char err[512];
  if (wl_image_read_channels(path, n, n, ch, names, px, err, sizeof err)) fail_msg("%s", err);
}

static int64_t mod(int64_t a, int64_t n) { return ((a % n) + n) % n; }

/* Central differences along x (axis 0) or z of the N x N periodic field f (stride st,
 * component c), step h. */
static double cdiff(const float *f, int n, int st, int c, int i, int j, int axis, double h) {
  int ip = axis ? i : (i + 1) % n, im = axis ? i : (i + n - 1) % n;
  int jp = axis ? (j + 1) % n : j, jm = axis ? (j + n - 1) % n : j;
  return ((double)f[st * (jp * n + ip) + c] - f[st * (jm * n + im) + c]) / (2 * h);
}

static void test_ocean_export_jacobian_one_wave(void **state) {
  /* one oblique wave (n, m) = (2, 1), lambda = 1.2: J from the foam map equals J from the
     displacement map's central differences divided by sin(k h)/(k h), within 1e-5 */
  wl_cl *cl = wl_test_cl(state);
  enum { N = 32 };
  const double L = 16, h = L / N, lambda = 1.2, cov = 0.3;
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  d.resolution = N, d.size_m = L, d.spectrum = WL_OCEAN_SINGLE, d.amplitude = 0.4;
  d.mode_n = 2, d.mode_m = 1, d.choppiness = lambda;
  wl_ocean *o = NULL;
  assert_int_equal(wl_ocean_create(cl, &d, &o), CL_SUCCESS);
  static float disp[3 * N * N], nrm[3 * N * N], foam[4 * N * N];
  assert_int_equal(wl_ocean_bake(o, 0.7, cov, disp, nrm, foam), CL_SUCCESS);
  wl_ocean_destroy(o);
  double kx = 2 * PI * d.mode_n / L, kz = 2 * PI * d.mode_m / L;
  double sx = sin(kx * h) / (kx * h), sz = sin(kz * h) / (kz * h);
  double jmin = 1e9, jmax = -1e9, worst = 0;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) {
      double a = cdiff(disp, N, 3, 0, i, j, 0, h) / sx, b = cdiff(disp, N, 3, 2, i, j, 1, h) / sz;
      double c = cdiff(disp, N, 3, 0, i, j, 1, h) / sz, e = cdiff(disp, N, 3, 2, i, j, 0, h) / sx;
      double jfd = (1 + a) * (1 + b) - c * e, jm = foam[4 * (j * N + i) + 3];
      worst = fmax(worst, fabs(jfd - jm));
      jmin = fmin(jmin, jm), jmax = fmax(jmax, jm);
      float f = (float)fmin(1, fmax(0, cov - (double)jm));
      if (memcmp(&f, &foam[4 * (j * N + i)], sizeof f)) fail_msg("foam at (%d, %d)", i, j);
    }
  if (worst > 1e-5) fail_msg("J differs from the corrected differences by %g", worst);
  if (!(jmax - jmin > 0.5)) fail_msg("J spans only [%g, %g]: not a test", jmin, jmax);
}

/* Max over the grid of the x (axis 0) or z central-difference error bound of component c of
 * the map (stride st): sum_K |F_K| |k - sin(k h)/h| from a direct DFT, plus rounding. */
static double fd_bound(const float *map, int n, int st, int c, double L, int axis) {
  double complex *row = malloc((size_t)n * n * sizeof *row), *full = malloc((size_t)n * n * sizeof *full);
  double h = L / n, fmaxabs = 0, sum = 0;
  assert_non_null(row);
  assert_non_null(full);
  for (int j = 0; j < n; ++j) /* along x */
    for (int p = 0; p < n; ++p) {
      double complex s = 0;
      for (int i = 0; i < n; ++i) s += map[st * (j * n + i) + c] * cexp(-2 * PI * I * p * i / n);
      row[j * n + p] = s;
    }
  for (int p = 0; p < n; ++p) /* along z */
    for (int q = 0; q < n; ++q) {
      double complex s = 0;
      for (int j = 0; j < n; ++j) s += row[j * n + p] * cexp(-2 * PI * I * q * j / n);
      full[q * n + p] = s / ((double)n * n);
    }
  for (int i = 0; i < n * n; ++i) fmaxabs = fmax(fmaxabs, fabs(map[st * i + c]));
  for (int q = 0; q < n; ++q)
    for (int p = 0; p < n; ++p) {
      int w = axis ? q : p, ws = w > n / 2 ? w - n : w;
      double k = 2 * PI * ws / L;
      sum += cabs(full[q * n + p]) * fabs(k - sin(k * h) / h);
    }
  free(row);
  free(full);
  return sum + U * fmaxabs / h;
}

/* Frame f's maps against the renderer's mesh s (moved to that frame), and J against the
 * displacement's differences. */
static void check_maps(const wl_scene *s, long f, double cov) {
  const wl_scene_ocean *so = &s->oceans[0];
  enum { N = 64 };
  static float disp[3 * N * N], nrm[3 * N * N], foam[4 * N * N];
  char path[256];
  const char *kind[3] = {"disp", "normal", "foam"};
  float *px[3] = {disp, nrm, foam};
  for (int m = 0; m < 3; ++m) {
    snprintf(path, sizeof path, TMP "/out/%s_%04ld.exr", kind[m], f);
    read_map(path, N, m == 2 ? 4 : 3, px[m]);
  }
  for (size_t r = 0; r < so->nz; ++r)
    for (size_t c = 0; c < so->nx; ++c) {
      int64_t ii = mod(so->first_i + (int64_t)c + N / 2, N), jj = mod(so->first_j + (int64_t)r + N / 2, N);
      const float *dv = &disp[3 * (jj * N + ii)], *nv = &nrm[3 * (jj * N + ii)];
      const wl_f4 *p = &s->pos[so->first_vert + r * so->nx + c], *q = &s->nrm[so->first_vert + r * so->nx + c];
      float want[3] = {(float)(wl_scene_ocean_coord(so, 0, c) + dv[0]), (float)(so->y_m + dv[1]),
                       (float)(wl_scene_ocean_coord(so, 1, r) + dv[2])};
      for (int k = 0; k < 3; ++k)
        if (memcmp(&want[k], &p->s[k], sizeof(float)) || memcmp(&nv[k], &q->s[k], sizeof(float)))
          fail_msg("frame %ld vertex (%zu, %zu) component %d: mesh %.9g / %.9g, maps %.9g / %.9g",
                   f, c, r, k, p->s[k], q->s[k], want[k], nv[k]);
    }
  const double L = so->desc.size_m, h = L / N;
  double ea = fd_bound(disp, N, 3, 0, L, 0), eb = fd_bound(disp, N, 3, 2, L, 1);
  double ec = fd_bound(disp, N, 3, 0, L, 1), ed = fd_bound(disp, N, 3, 2, L, 0);
  double jmin = 1e9, jmax = -1e9, worst_ratio = 0, bmax = 0;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) {
      double a = cdiff(disp, N, 3, 0, i, j, 0, h), b = cdiff(disp, N, 3, 2, i, j, 1, h);
      double c = cdiff(disp, N, 3, 0, i, j, 1, h), d = cdiff(disp, N, 3, 2, i, j, 0, h);
      double jfd = (1 + a) * (1 + b) - c * d, jm = foam[4 * (j * N + i) + 3];
      double bound = ea * fabs(1 + b) + eb * (fabs(1 + a) + ea) + ec * fabs(d) +
                     ed * (fabs(c) + ec) + 1e-5;
      worst_ratio = fmax(worst_ratio, fabs(jfd - jm) / bound), bmax = fmax(bmax, bound);
      jmin = fmin(jmin, jm), jmax = fmax(jmax, jm);
      float fo = (float)fmin(1, fmax(0, cov - (double)jm));
      for (int k = 0; k < 3; ++k)
        if (memcmp(&fo, &foam[4 * (j * N + i) + k], sizeof fo)) fail_msg("foam at (%d, %d)", i, j);
    }
  print_message("frame %ld: bounds %g %g %g %g, max %g, J [%g, %g], worst %g\n", f, ea, eb, ec, ed, bmax, jmin, jmax, worst_ratio);
  if (worst_ratio > 1) fail_msg("frame %ld: J off its differences by %g x the bound", f, worst_ratio);
  if (!(bmax < 0.1 * (jmax - jmin))) /* the bound must leave room for a wrong J to show */
    fail_msg("frame %ld: bound %g against J in [%g, %g]: not a test", f, bmax, jmin, jmax);
  if (!(jmin < 0.3)) fail_msg("frame %ld: J >= %g everywhere: no folds to test", f, jmin);
}

/* A mesh read back from text with strtof (correctly rounded; Assimp's own readers parse
 * numbers approximately): positions and normals per face corner. */
typedef struct {
  float *corner; /* 6 floats per corner: x y z nx ny nz */
  size_t nfaces;
} text_mesh;

static char *slurp(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) fail_msg("cannot open %s", path);
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *t = malloc((size_t)n + 1);
  assert_non_null(t);
  assert_int_equal(fread(t, 1, (size_t)n, f), (size_t)n);
  fclose(f);
  t[n] = 0;
  return t;
}

/* OBJ as Assimp's "objnomtl" writes it: v, vn, "f a//na b//nb c//nc" (1-based). */
static text_mesh read_obj(const char *path) {
  char *t = slurp(path), *save = NULL;
  size_t nv = 0, nn = 0, nf = 0, cap = 1 << 16;
  float *v = malloc(3 * cap * sizeof *v), *n = malloc(3 * cap * sizeof *n);
  text_mesh m = {malloc(18 * cap * sizeof(float)), 0};
  for (char *l = strtok_r(t, "\n", &save); l; l = strtok_r(NULL, "\n", &save)) {
    char *e = l + 2;
    if (!strncmp(l, "v ", 2) || !strncmp(l, "vn ", 3)) {
      float *dst = l[1] == 'n' ? &n[3 * nn++] : &v[3 * nv++];
      e = l + (l[1] == 'n' ? 3 : 2);
      for (int k = 0; k < 3; ++k) dst[k] = strtof(e, &e);
    } else if (!strncmp(l, "f ", 2)) {
      for (int k = 0; k < 3; ++k) {
        long a = strtol(e, &e, 10);
        assert_true(e[0] == '/' && e[1] == '/');
        long b = strtol(e + 2, &e, 10);
        assert_true(a >= 1 && (size_t)a <= nv && b >= 1 && (size_t)b <= nn);
        memcpy(&m.corner[18 * nf + 6 * k], &v[3 * (a - 1)], 3 * sizeof(float));
        memcpy(&m.corner[18 * nf + 6 * k + 3], &n[3 * (b - 1)], 3 * sizeof(float));
      }
      ++nf;
    }
    assert_true(nv < cap && nn < cap && nf < cap);
  }
  m.nfaces = nf;
  free(v), free(n), free(t);
  return m;
}

/* ASCII PLY as Assimp writes it: "element vertex N" with x y z nx ny nz, faces "3 a b c". */
static text_mesh read_ply(const char *path) {
  char *t = slurp(path), *e;
  char *hv = strstr(t, "element vertex "), *hf = strstr(t, "element face "), *body = strstr(t, "end_header\n");
  assert_non_null(hv), assert_non_null(hf), assert_non_null(body);
  size_t nv = strtoul(hv + 15, NULL, 10), nf = strtoul(hf + 13, NULL, 10);
  float *v = malloc(6 * nv * sizeof *v);
  text_mesh m = {malloc(18 * nf * sizeof(float)), nf};
  e = body + 11;
  for (size_t i = 0; i < 6 * nv; ++i) v[i] = strtof(e, &e);
  for (size_t f = 0; f < nf; ++f) {
    assert_int_equal(strtol(e, &e, 10), 3);
    for (int k = 0; k < 3; ++k) {
      long a = strtol(e, &e, 10);
      assert_true(a >= 0 && (size_t)a < nv);
      memcpy(&m.corner[18 * f + 6 * k], &v[6 * a], 6 * sizeof(float));
    }
  }
  free(v), free(t);
  return m;
}

/* The OBJ or PLY of frame f holds s's ocean triangles, face by face, bit for bit. */
static void check_mesh(const wl_scene *s, long f, const char *ext) {
  const wl_scene_ocean *so = &s->oceans[0];
  char path[256];
  snprintf(path, sizeof path, TMP "/out/ocean_%04ld.%s", f, ext);
  text_mesh m = strcmp(ext, "obj") ? read_ply(path) : read_obj(path);
  assert_int_equal(m.nfaces, so->num_tris);
  for (size_t t = 0; t < m.nfaces; ++t) {
    const wl_tri *tr = &s->tris[so->first_tri + t];
    const wl_u32 v[3] = {tr->v0, tr->v1, tr->v2};
    for (int k = 0; k < 3; ++k) {
      const float *got = &m.corner[18 * t + 6 * k];
      const float want[6] = {s->pos[v[k]].s[0], s->pos[v[k]].s[1], s->pos[v[k]].s[2],
                             s->nrm[v[k]].s[0], s->nrm[v[k]].s[1], s->nrm[v[k]].s[2]};
      if (memcmp(got, want, sizeof want))
        fail_msg("%s face %zu corner %d: (%.9g %.9g %.9g) n (%.9g %.9g %.9g), the renderer's "
                 "(%.9g %.9g %.9g) n (%.9g %.9g %.9g)", path, t, k, got[0], got[1], got[2],
                 got[3], got[4], got[5], want[0], want[1], want[2], want[3], want[4], want[5]);
    }
  }
  free(m.corner);
}

static void test_ocean_export_files_match_mesh(void **state) {
  /* frames 2 and 3 of a tiled, offset ocean (extent 90 x 50 m over a 64 m patch, origin
     (3, -5)): the maps + the lattice are the renderer's mesh, the OBJ and PLY are too, foam is
     clamp(0.25 - J, 0, 1), J is within its bound of the differences */
  wl_cl *cl = wl_test_cl(state);
  mkdir("build", 0777), mkdir("build/tests", 0777), mkdir(TMP, 0777);
  FILE *sf = fopen(TMP "/scene.json", "w");
  assert_non_null(sf);
  fputs(scene_json, sf);
  fclose(sf);
  assert_int_equal(run_ocean(TMP "/scene.json --frames 2:3 --fps 24 --foam-coverage 0.25 --out "
                             TMP "/out"), 0);
  wl_scene s;
  char err[512];
  assert_int_equal(wl_scene_load(TMP "/scene.json", NULL, 0, &s, err, sizeof err), 0);
  wl_ocean *o = NULL;
  assert_int_equal(wl_ocean_create(cl, &s.oceans[0].desc, &o), CL_SUCCESS);
  for (long f = 2; f <= 3; ++f) {
    assert_int_equal(wl_scene_apply_ocean(&s, 0, o, 0.25 + f / 24.0), CL_SUCCESS);
    check_maps(&s, f, 0.25);
    check_mesh(&s, f, "obj");
    check_mesh(&s, f, "ply");
  }
  char v[64];
  assert_int_equal(wl_image_read_attr(TMP "/out/disp_0003.exr", "waterlight:time_s", v, sizeof v,
                                      err, sizeof err), 0);
  assert_float_equal(atof(v), 0.25 + 3 / 24.0, 1e-15);
  wl_ocean_destroy(o);
  wl_scene_free(&s);
}

static int dir_entries(const char *dir) { /* -1: no such directory */
  DIR *d = opendir(dir);
  if (!d) return -1;
  int n = 0;
  for (struct dirent *e; (e = readdir(d));) n += e->d_name[0] != '.';
  closedir(d);
  return n;
}

static void test_ocean_export_bad_arguments(void **state) {
  /* each bad argument: exit 2, one line naming it, and nothing written: no output directory
     made, an existing one left empty */
  (void)state;
  static const char *const bad[][2] = {
      {"--frames 3:1 --out @", "--frames 3:1: expected A:B"},
      {"--frames 1 --out @", "--frames 1: expected A:B"},
      {"--frames -1:2 --out @", "--frames -1:2"},
      {"--frames 0:100000 --out @", "at most 100000 frames"},
      {"--frames 1:2x --out @", "--frames 1:2x"},
      {"--frames 1:2", "need SCENE and either"},
      {"--out @", "need SCENE and either"},
      {"--frames 1:2 --out @ --export x.ply", "need SCENE and either"},
      {"--frames 1:2 --out @ --ocean 1", "--ocean 1: " TMP "/scene.json has 1 ocean shape"},
      {"--frames 1:2 --out @ --mesh stl", "--mesh stl: expected"},
      {"--frames 1:2 --out @ --fps 0", "--fps 0: expected a number"},
      {"--frames 1:2 --out @ --foam-coverage inf", "--foam-coverage inf"},
      {"--frames 1:2 --out @ --set shapes[0].resolution=100", "expected a power of two"},
      {"--frames 1:2 --out", "--out: missing its value"},
  };
  char args[512], msg[2048];
  /* with an existing (empty) directory: the errors found after the arguments are parsed */
  static const int later[] = {7, 8, 12};
  for (int exist = 0; exist < 2; ++exist)
    for (size_t k = 0; k < (exist ? 3 : sizeof bad / sizeof bad[0]); ++k) {
      size_t i = exist ? (size_t)later[k] : k;
      const char *dir = TMP "/bad_out";
      if (system("rm -rf " TMP "/bad_out")) fail_msg("rm");
      if (exist) mkdir(dir, 0777);
      const char *at = strchr(bad[i][0], '@');
      snprintf(args, sizeof args, TMP "/scene.json %.*s%s%s", at ? (int)(at - bad[i][0]) : (int)strlen(bad[i][0]),
               bad[i][0], at ? dir : "", at ? at + 1 : "");
      int rc = run_ocean(args);
      FILE *lf = fopen(TMP "/log.txt", "r");
      size_t n = lf ? fread(msg, 1, sizeof msg - 1, lf) : 0;
      if (lf) fclose(lf);
      msg[n] = 0;
      if (rc != 2 || !strstr(msg, bad[i][1]))
        fail_msg("'%s': exit %d, message \"%s\", expected \"%s\"", args, rc, msg, bad[i][1]);
      if (dir_entries(dir) != (exist ? 0 : -1)) fail_msg("'%s' wrote into %s", args, dir);
    }
  assert_int_equal(run_ocean(TMP "/scene.json --frames 1:1 --out /etc/hostname"), 2);
  assert_int_equal(run_ocean(TMP "/scene.json --frames 1:1 --out " TMP "/no/such/dir"), 2);
  assert_int_equal(dir_entries(TMP "/no"), -1);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_ocean_export_jacobian_one_wave),
      cmocka_unit_test(test_ocean_export_files_match_mesh),
      cmocka_unit_test(test_ocean_export_bad_arguments),
  };
  return cmocka_run_group_tests_name("ocean_export", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
