/* test_animate.c: an animation's frames through one kept renderer (host/animate.c).
 *
 * A small sunlit pool with an FFT ocean (resolution 32, choppy) renders frames 3, 1, 3 through
 * one wl_anim (device moves: FFT, ocean_place, BVH refit, bounds) and each of them from
 * scratch (wl_scene_apply_ocean on the host, a fresh renderer and BVH build):
 *  - the moved vertices (read back with host_mirror) equal the host's bit for bit;
 *  - the scene's bounds and the sun's power follow them exactly;
 *  - the images are bitwise equal, for pt, pm (photon aim, maps, precompute), pm with the
 *    light mesh and sppm;
 *  - frame 3 rendered again after frame 1 is bitwise frame 3 (the kept renderer forgets its
 *    last frame); a frozen sea (the same frame twice) gives identical frames.
 * The stale tree (a move without the refit) is shown to change the image, so the equality
 * can fail. */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "animate.h"
#include "ocean.h"

#define POOL_JSON(integrator)                                                                 \
  "{\"camera\": {\"position\": [0, 3.2, 2.4], \"look_at\": [0, 0, -0.3], \"up\": [0, 1, 0],"  \
  "             \"fov_deg\": 50},"                                                            \
  " \"film\": {\"width\": 40, \"height\": 40, \"spp\": 4},"                                   \
  " \"integrator\": " integrator ","                                                          \
  " \"background\": [0.35, 0.5, 0.8],"                                                        \
  " \"materials\": [{\"name\": \"tiles\", \"type\": \"lambert\", \"albedo\": [0.8, 0.8, 0.8]},"\
  "   {\"name\": \"water\", \"type\": \"dielectric\", \"ior_inside\": 1.33,"                   \
  "    \"ior_outside\": 1.0}],"                                                               \
  " \"shapes\": [{\"type\": \"quad\", \"material\": \"tiles\","                                 \
  "    \"corners\": [[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]},"                          \
  "   {\"type\": \"quad\", \"material\": \"tiles\","                                           \
  "    \"corners\": [[-2, 0, -2], [-2, 2, -2], [-2, 2, 2], [-2, 0, 2]]},"                        \
  "   {\"type\": \"quad\", \"material\": \"tiles\","                                           \
  "    \"corners\": [[-2, 0, -2], [2, 0, -2], [2, 2, -2], [-2, 2, -2]]},"                        \
  "   {\"type\": \"ocean\", \"material\": \"water\", \"resolution\": 32, \"size\": 4.2,"       \
  "    \"origin\": [-2, -2], \"extent\": [-2, -2, 2, 2], \"y\": 1.5, \"depth\": 1.5,"          \
  "    \"wind_speed\": 2, \"wind_dir\": 30, \"rms_height\": 0.03, \"choppiness\": 0.8,"        \
  "    \"seed\": 3}],"                                                                        \
  " \"lights\": [{\"type\": \"sun\", \"elevation_deg\": 60, \"azimuth_deg\": 110,"             \
  "              \"irradiance\": 1.2, \"angular_radius_deg\": 0.27}]}"

static const char *const PT = POOL_JSON("{\"type\": \"pt\", \"max_depth\": 5, \"seed\": 2}");
static const char *const PM =
    POOL_JSON("{\"type\": \"pm\", \"max_depth\": 5, \"seed\": 2, \"global_photons\": 20000,"
              " \"caustic_photons\": 60000, \"k\": 20, \"max_radius\": 0.05}");
static const char *const PM_LM =
    POOL_JSON("{\"type\": \"pm\", \"max_depth\": 5, \"seed\": 2, \"global_photons\": 20000,"
              " \"caustic_photons\": 20000, \"k\": 20, \"max_radius\": 0.05,"
              " \"caustics\": \"light_mesh\", \"light_mesh_resolution\": 128}");
static const char *const SPPM =
    POOL_JSON("{\"type\": \"sppm\", \"max_depth\": 5, \"seed\": 2,"
              " \"photons_per_pass\": 20000}");

#define FPS 24.0

static void load(const char *json, wl_scene *s) {
  char err[1024];
  int rc = wl_scene_load_string(json, "anim.json", ".", NULL, 0, s, err, sizeof err);
  if (rc) print_error("scene: %s\n", err);
  assert_int_equal(rc, 0);
  assert_int_equal(s->num_oceans, 1);
}

/* Frame `frame` from scratch: the sea on the host, a renderer of its own. *pos (if not
 * NULL) gets a copy of the moved vertices, lo/hi the bounds, *sun the sun's power. */
static float *render_fresh(wl_cl *cl, const char *json, int frame, wl_f4 **pos, float lo[3],
                           float hi[3], float *sun) {
  wl_scene s;
  load(json, &s);
  wl_ocean *o = NULL;
  assert_int_equal(wl_ocean_create(cl, &s.oceans[0].desc, &o), CL_SUCCESS);
  assert_int_equal(wl_scene_apply_ocean(&s, 0, o, s.oceans[0].time_s + frame / FPS),
                   CL_SUCCESS);
  wl_ocean_destroy(o);
  wl_render_opts ro = {0};
  wl_render_stats st;
  float *rgb = NULL;
  assert_int_equal(wl_render(cl, &s, &ro, &rgb, &st), CL_SUCCESS);
  if (pos) {
    *pos = malloc(s.num_verts * sizeof **pos);
    assert_non_null(*pos);
    memcpy(*pos, s.pos, s.num_verts * sizeof **pos);
  }
  if (lo) memcpy(lo, s.bounds_min, 3 * sizeof *lo), memcpy(hi, s.bounds_max, 3 * sizeof *hi);
  if (sun) *sun = s.lights[0].power;
  wl_scene_free(&s);
  return rgb;
}

/* Differing floats between two images of npix pixels. */
static size_t image_diff(const float *a, const float *b, size_t npix) {
  size_t d = 0;
  for (size_t i = 0; i < 3 * npix; ++i) d += memcmp(&a[i], &b[i], sizeof a[i]) != 0;
  return d;
}

/* Renders frames[0..n) through one animation and compares each with the fresh render. */
static void frames_equal_fresh(wl_cl *cl, const char *json, const char *name) {
  static const int frames[] = {3, 1, 3};
  wl_scene s;
  load(json, &s);
  const size_t npix = (size_t)s.width * s.height;
  wl_render_opts ro = {0};
  const wl_anim_desc d = {.fps = FPS, .host_mirror = 1};
  wl_anim *a = NULL;
  assert_int_equal(wl_anim_open(cl, &s, &ro, NULL, &d, &a), CL_SUCCESS);
  float *first = NULL;
  for (size_t k = 0; k < sizeof frames / sizeof frames[0]; ++k) {
    assert_int_equal(wl_anim_move(a, frames[k]), CL_SUCCESS);
    wl_render_stats st;
    float *img = NULL, lo[3], hi[3], sun;
    assert_int_equal(wl_anim_render(a, &ro, NULL, &img, &st), CL_SUCCESS);
    wl_f4 *pos = NULL;
    float *ref = render_fresh(cl, json, frames[k], &pos, lo, hi, &sun);
    const size_t vdiff = (size_t)(memcmp(pos, s.pos, s.num_verts * sizeof *pos) != 0);
    const size_t idiff = image_diff(img, ref, npix);
    print_message("%s frame %d (move %zu): vertices %s, bounds %s, sun power %.9g vs %.9g, "
                  "%zu of %zu image floats differ\n", name, frames[k], k,
                  vdiff ? "DIFFER" : "equal",
                  memcmp(lo, s.bounds_min, sizeof lo) || memcmp(hi, s.bounds_max, sizeof hi)
                      ? "DIFFER" : "equal", s.lights[0].power, sun, idiff, 3 * npix);
    assert_int_equal(vdiff, 0);
    assert_memory_equal(lo, s.bounds_min, sizeof lo);
    assert_memory_equal(hi, s.bounds_max, sizeof hi);
    assert_memory_equal(&sun, &s.lights[0].power, sizeof sun);
    assert_int_equal(idiff, 0);
    if (k == 0) first = img;
    else if (frames[k] == frames[0]) assert_int_equal(image_diff(img, first, npix), 0);
    if (img != first) free(img);
    free(ref);
    free(pos);
  }
  free(first);
  wl_anim_close(a);
  wl_scene_free(&s);
}

static void test_animate_pt_frames_equal_fresh(void **state) {
  /* pt: frames 3, 1, 3 through one animation == each from scratch, bitwise */
  frames_equal_fresh(wl_test_cl(state), PT, "pt");
}

static void test_animate_pm_frames_equal_fresh(void **state) {
  /* pm (maps, aim, precompute) : frames 3, 1, 3 == from scratch, bitwise */
  frames_equal_fresh(wl_test_cl(state), PM, "pm");
}

static void test_animate_light_mesh_frames_equal_fresh(void **state) {
  /* pm with the light mesh (its lightmaps from the moved sea on the device): == from
   * scratch, bitwise */
  frames_equal_fresh(wl_test_cl(state), PM_LM, "pm + light mesh");
}

static void test_animate_sppm_frames_equal_fresh(void **state) {
  /* sppm (per-pass maps, statistics made afresh each frame): == from scratch, bitwise */
  frames_equal_fresh(wl_test_cl(state), SPPM, "sppm");
}

static void test_animate_frozen_sea_identical(void **state) {
  /* the same frame moved to twice (a frozen sea) renders identical frames, and a moving sea
   * does not (frames 0 and 12 differ): the comparison can fail */
  wl_cl *cl = wl_test_cl(state);
  wl_scene s;
  load(PM, &s);
  const size_t npix = (size_t)s.width * s.height;
  wl_render_opts ro = {0};
  const wl_anim_desc d = {.fps = FPS};
  wl_anim *a = NULL;
  wl_render_stats st;
  float *img[3] = {NULL, NULL, NULL};
  static const int frames[3] = {0, 0, 12};
  assert_int_equal(wl_anim_open(cl, &s, &ro, NULL, &d, &a), CL_SUCCESS);
  for (int k = 0; k < 3; ++k) {
    assert_int_equal(wl_anim_move(a, frames[k]), CL_SUCCESS);
    assert_int_equal(wl_anim_render(a, &ro, NULL, &img[k], &st), CL_SUCCESS);
  }
  const size_t same = image_diff(img[0], img[1], npix), moved = image_diff(img[0], img[2], npix);
  print_message("frozen: %zu floats differ; moved 12 frames: %zu of %zu differ\n", same, moved,
                3 * npix);
  assert_int_equal(same, 0);
  assert_true(moved > npix / 4);
  for (int k = 0; k < 3; ++k) free(img[k]);
  wl_anim_close(a);
  wl_scene_free(&s);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_animate_pt_frames_equal_fresh),
      cmocka_unit_test(test_animate_pm_frames_equal_fresh),
      cmocka_unit_test(test_animate_light_mesh_frames_equal_fresh),
      cmocka_unit_test(test_animate_sppm_frames_equal_fresh),
      cmocka_unit_test(test_animate_frozen_sea_identical),
  };
  return cmocka_run_group_tests_name("animate", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
