/* test_gltf_render.c: a glTF scene and its JSON twin make the same scene and the same image.
 *
 * scenes/blender_pool.gltf (+ .bin; tests/scenes/gen_blender_pool.py, laid out as Blender's
 * exporter writes it) and tests/scenes/blender_pool_twin.json (written by hand from
 * docs/scenes.md): floor, walls and lamp as meshes of the file / quads of the twin, the water
 * plane marked "waterlight": {"ocean": {...}} in its node's extras / an ocean shape, a
 * KHR_lights_punctual point light / a "point" light. Every value the two must share is a
 * binary fraction (0.75, 1.5, 16 x (1, 0.875, 0.75), ...) or passes through the same float
 * (ior 1.33), so the loader must produce the same float arrays bit for bit: the same
 * triangles in the same order, vertices, normals, uvs, materials, lights and ocean lattice.
 * The renderer is deterministic (counter-based random numbers keyed by pixel and sample), so
 * the images must then be bit-identical too; a difference of any size is a failure.
 * The camera is the one exception: the file's rotation quaternion reaches the loader as
 * Assimp's float matrix, so the twin can only repeat it to float precision (checked to 1e-6
 * here, exactly in test_gltf.c); the image comparison sets the same camera on both.
 */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h" /* cmocka with its include order */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "image.h"
#include "scene.h"

#define GLTF "scenes/blender_pool.gltf"
#define TWIN "tests/scenes/blender_pool_twin.json"
#define TMP "build/tests/gltf_render"

static const char *const small[] = {"film.width=40", "film.height=40", "film.spp=4",
                                    "camera.position=[0,4.2,3]", "camera.look_at=[0,0,-0.6]",
                                    "camera.up=[0,1,0]", "camera.fov_deg=45"};
#define NSMALL ((int)(sizeof small / sizeof *small))

static void load(const char *path, int nsets, wl_scene *s) {
  char err[1024];
  if (wl_scene_load(path, small, nsets, s, err, sizeof err)) fail_msg("%s: %s", path, err);
}

/* n elements of size sz at a and b are the same bytes; names the first that is not. */
static void same_bytes(const char *what, const void *a, const void *b, size_t n, size_t sz) {
  for (size_t i = 0; i < n; ++i)
    if (memcmp((const char *)a + i * sz, (const char *)b + i * sz, sz))
      fail_msg("%s[%zu] differs (of %zu)", what, i, n);
}

static void same_ocean(const wl_scene_ocean *a, const wl_scene_ocean *b) {
  const wl_ocean_desc *x = &a->desc, *y = &b->desc;
  double va[] = {x->resolution, x->size_m, x->wind_speed_mps, x->wind_dir[0], x->wind_dir[1],
                 x->amplitude, x->rms_height_m, x->cutoff_m, x->depth_m, x->choppiness,
                 x->fetch_m, x->gamma, x->seed, x->spectrum, a->y_m, a->time_s, a->origin_m[0],
                 a->origin_m[1], a->extent_m[0], a->extent_m[1], a->extent_m[2], a->extent_m[3],
                 (double)a->first_i, (double)a->first_j, (double)a->nx, (double)a->nz,
                 (double)a->first_vert, (double)a->first_tri, (double)a->num_tris};
  double vb[] = {y->resolution, y->size_m, y->wind_speed_mps, y->wind_dir[0], y->wind_dir[1],
                 y->amplitude, y->rms_height_m, y->cutoff_m, y->depth_m, y->choppiness,
                 y->fetch_m, y->gamma, y->seed, y->spectrum, b->y_m, b->time_s, b->origin_m[0],
                 b->origin_m[1], b->extent_m[0], b->extent_m[1], b->extent_m[2], b->extent_m[3],
                 (double)b->first_i, (double)b->first_j, (double)b->nx, (double)b->nz,
                 (double)b->first_vert, (double)b->first_tri, (double)b->num_tris};
  for (size_t k = 0; k < sizeof va / sizeof *va; ++k)
    if (memcmp(&va[k], &vb[k], sizeof va[k]))
      fail_msg("ocean field %zu: %.17g (glTF) vs %.17g (twin)", k, va[k], vb[k]);
}

static void test_gltf_twin_same_scene(void **state) {
  /* the glTF file and its twin load into the same arrays, byte for byte */
  (void)state;
  wl_scene g, t;
  load(GLTF, NSMALL, &g);
  load(TWIN, NSMALL, &t);
  assert_int_equal(g.num_tris, 2 + 8 + 2 + 2 * 32 * 32); /* the water plane is not a mesh */
  assert_int_equal(g.num_tris, t.num_tris);
  assert_int_equal(g.num_verts, t.num_verts);
  assert_int_equal(g.num_materials, t.num_materials);
  assert_int_equal(g.num_lights, t.num_lights);
  assert_int_equal(g.num_oceans, 1);
  assert_int_equal(t.num_oceans, 1);
  same_bytes("tris", g.tris, t.tris, g.num_tris, sizeof *g.tris);
  same_bytes("pos", g.pos, t.pos, g.num_verts, sizeof *g.pos);
  same_bytes("nrm", g.nrm, t.nrm, g.num_verts, sizeof *g.nrm);
  same_bytes("uv", g.uv, t.uv, g.num_verts, sizeof *g.uv);
  same_bytes("materials", g.materials, t.materials, g.num_materials, sizeof *g.materials);
  same_bytes("lights", g.lights, t.lights, g.num_lights, sizeof *g.lights);
  same_ocean(&g.oceans[0], &t.oceans[0]);
  same_bytes("bounds_min", g.bounds_min, t.bounds_min, 3, sizeof *g.bounds_min);
  same_bytes("bounds_max", g.bounds_max, t.bounds_max, 3, sizeof *g.bounds_max);
  assert_string_equal(g.material_names[g.tris[g.oceans[0].first_tri].mat], "gltf#2:Water");
  assert_int_equal(g.num_warnings, 0);
  assert_int_equal(t.num_warnings, 0);
  wl_scene_free(&g);
  wl_scene_free(&t);
}

/* The unit view direction d and the unit up u of camera c (up made orthogonal to d: two ups
 * in the same plane with d give the same picture). */
static void camera_frame(const wl_camera_desc *c, double d[3], double u[3]) {
  double l = 0, du = 0, lu = 0;
  for (int k = 0; k < 3; ++k) d[k] = c->look_at[k] - c->position[k], l += d[k] * d[k];
  for (int k = 0; k < 3; ++k) d[k] /= sqrt(l), du += d[k] * c->up[k];
  for (int k = 0; k < 3; ++k) u[k] = c->up[k] - du * d[k], lu += u[k] * u[k];
  for (int k = 0; k < 3; ++k) u[k] /= sqrt(lu);
}

static void test_gltf_twin_camera_close(void **state) {
  /* without the override the file's camera is the twin's to float precision (the quaternion
     and 4.2 are float32 in the file): |d| <= 1e-6 on every component, fov within 1e-5 deg */
  (void)state;
  wl_scene g, t;
  load(GLTF, 3, &g); /* the film only */
  load(TWIN, 3, &t);
  double dg[3], dt[3], ug[3], ut[3];
  camera_frame(&g.camera, dg, ug);
  camera_frame(&t.camera, dt, ut);
  for (int k = 0; k < 3; ++k) {
    if (fabs(g.camera.position[k] - t.camera.position[k]) > 1e-6 || fabs(dg[k] - dt[k]) > 1e-6 ||
        fabs(ug[k] - ut[k]) > 1e-6)
      fail_msg("camera component %d: position %.9g / %.9g, direction %.9g / %.9g, up %.9g / "
               "%.9g", k, g.camera.position[k], t.camera.position[k], dg[k], dt[k], ug[k], ut[k]);
  }
  if (fabs(g.camera.fov_deg - t.camera.fov_deg) > 1e-5)
    fail_msg("fov %.9g / %.9g", g.camera.fov_deg, t.camera.fov_deg);
  assert_int_equal(g.width, t.width);
  wl_scene_free(&g);
  wl_scene_free(&t);
}

/* Renders path with the small settings through the waterlight binary into out (EXR). */
static void render(const char *path, const char *out) {
  const char *bin = getenv("WL_BIN");
  char cmd[2048];
  int k = snprintf(cmd, sizeof cmd, "%s render %s -o %s --quiet", bin && *bin ? bin : "build/waterlight",
                   path, out);
  for (int i = 0; i < NSMALL; ++i)
    k += snprintf(cmd + k, sizeof cmd - (size_t)k, " --set '%s'", small[i]);
  int st = system(cmd);
  if (!WIFEXITED(st) || WEXITSTATUS(st)) fail_msg("'%s' failed (%d)", cmd, st);
}

static void test_gltf_twin_same_image(void **state) {
  /* `waterlight render x.gltf` and `render twin.json`: bit-identical 40 x 40 images, pt,
     4 spp, the FFT ocean evaluated for both */
  (void)state;
  mkdir("build", 0777);
  mkdir("build/tests", 0777);
  mkdir(TMP, 0777);
  render(GLTF, TMP "/gltf.exr");
  render(TWIN, TMP "/twin.exr");
  int w[2], h[2], ch[2];
  float *px[2] = {NULL, NULL};
  char err[512];
  const char *files[2] = {TMP "/gltf.exr", TMP "/twin.exr"};
  for (int i = 0; i < 2; ++i)
    if (wl_image_read(files[i], &w[i], &h[i], &ch[i], &px[i], err, sizeof err))
      fail_msg("%s", err);
  assert_int_equal(w[0], 40);
  assert_int_equal(w[0], w[1]);
  assert_int_equal(h[0], h[1]);
  assert_int_equal(ch[0], ch[1]);
  size_t n = (size_t)w[0] * h[0] * ch[0], differ = 0, lit = 0;
  double dmax = 0;
  for (size_t i = 0; i < n; ++i) {
    if (memcmp(&px[0][i], &px[1][i], sizeof(float))) ++differ;
    dmax = fmax(dmax, fabs((double)px[0][i] - px[1][i]));
    lit += px[0][i] > 0;
  }
  free(px[0]);
  free(px[1]);
  /* pt lights the walls directly; the pool floor only along caustic paths, found by chance */
  if (lit < n / 4) fail_msg("only %zu of %zu values lit: not a test", lit, n);
  if (differ) fail_msg("%zu of %zu values differ, by up to %g", differ, n, dmax);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_gltf_twin_same_scene),
      cmocka_unit_test(test_gltf_twin_camera_close),
      cmocka_unit_test(test_gltf_twin_same_image),
  };
  return cmocka_run_group_tests_name("gltf_render", tests, NULL, NULL);
}
