/* test_gltf.c: glTF 2.0 scenes through Assimp (host/scene_gltf.c), pure host, no OpenCL.
 *
 * tests/scenes/fc_basic.gltf (written by tests/scenes/fc_gen_gltf.py, kept as text) holds
 * values chosen by hand, so every expectation below follows from the glTF spec, not from the
 * loader: a 4 x 4 m floor (2 triangles, material "Red": base colour (0.8, 0.1, 0.1), roughness
 * 0.9), a tetrahedron (4 triangles) under translation (0.5, 0, -0.5) and scale 2 of material
 * "Glass" (transmission 1, KHR_materials_ior 1.45, base colour (0.9, 0.95, 1)), a 0.5 m lamp
 * quad at y = 3 facing down (2 triangles, emissive (1, 0.9, 0.8) x KHR_materials_emissive_
 * strength 5), a triangle of "Chrome" (metallic 1, roughness 0.5, base (0.7, 0.7, 0.75)); a
 * perspective camera at (0, 1, 5) looking down -z with yfov 0.6 rad, aspect 1.5; a point light
 * at (1, 2.5, 0.5) of colour (1, 0.5, 0.25) x 20 cd, and a directional light of 3 lux turned
 * -90 degrees about x (so it shines straight down). Variants for the error cases are written
 * by the tests into build/tests by editing that text.
 */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h" /* cmocka with its include order */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "scene.h"
#include "wl_error.h"

#define PI 3.14159265358979323846
#define EPS 1e-5 /* float storage of exact decimal inputs */
#define TMP_DIR "build/tests"
#define BASIC "tests/scenes/fc_basic.gltf"

static void load_ok(const char *path, const char *const *sets, int nsets, int strict,
                    wl_scene *s) {
  char err[1024] = "";
  wl_scene_load_opts o = {.sets = sets, .nsets = nsets, .strict = strict};
  int rc = wl_scene_load_ex(path, &o, s, err, sizeof err);
  if (rc) fail_msg("%s failed to load: %s", path, err);
}

#define assert_near(a, b, eps)                                                               \
  do {                                                                                      \
    double a_ = (a), b_ = (b);                                                              \
    if (!(fabs(a_ - b_) <= (eps))) fail_msg("%s = %.9g, expected %.9g", #a, a_, b_);         \
  } while (0)
#define assert_v3(v, x, y, z, eps)                                                           \
  do {                                                                                      \
    assert_near((v).s[0], x, eps);                                                          \
    assert_near((v).s[1], y, eps);                                                          \
    assert_near((v).s[2], z, eps);                                                          \
  } while (0)

/* The material index of the shape's triangles t0..t1 (all the same). */
static const wl_material *tri_mat(const wl_scene *s, size_t t0, size_t t1) {
  for (size_t t = t0 + 1; t <= t1; ++t) assert_int_equal(s->tris[t].mat, s->tris[t0].mat);
  return &s->materials[s->tris[t0].mat];
}

static void test_gltf_file_is_a_scene(void **state) {
  /* render x.gltf: 2 + 4 + 2 + 1 triangles in node order, each mesh with its own material's
     values, the camera from its node, a 640 x 427 film (aspect 1.5), the lights */
  (void)state;
  wl_scene s;
  load_ok(BASIC, NULL, 0, 0, &s);
  assert_int_equal(s.num_tris, 9);
  assert_int_equal(s.num_degenerate, 0);
  const wl_material *red = tri_mat(&s, 0, 1), *glass = tri_mat(&s, 2, 5);
  const wl_material *lamp = tri_mat(&s, 6, 7), *chrome = tri_mat(&s, 8, 8);
  assert_int_equal(red->type, WL_MAT_LAMBERT);
  assert_v3(red->albedo, 0.8, 0.1, 0.1, EPS);
  assert_int_equal(glass->type, WL_MAT_DIELECTRIC);
  assert_near(glass->ior_in, 1.45, EPS);
  assert_near(glass->ior_out, 1.0, 0);
  assert_v3(glass->spec, 0.9, 0.95, 1.0, EPS);
  assert_int_equal(lamp->type, WL_MAT_EMITTER);
  assert_v3(lamp->emission, 5.0, 4.5, 4.0, EPS);
  assert_int_equal(chrome->type, WL_MAT_COOK_TORRANCE);
  assert_near(chrome->roughness, 0.25, EPS); /* alpha = roughness^2 */
  assert_int_equal(chrome->flags, WL_MATF_REFLECT);
  assert_v3(chrome->spec, 0.7, 0.7, 0.75, EPS);
  assert_string_equal(s.material_names[s.tris[0].mat], "gltf#0:Red");
  /* the glass node's transform: vertex (1,0,0) -> (2.5, 0, -0.5), (0,1,0) -> (0.5, 2, -0.5) */
  assert_near(s.bounds_max[0], 2.5, EPS);
  assert_near(s.bounds_max[1], 3.0, EPS); /* the lamp at y = 3 */
  assert_near(s.bounds_min[0], -2.0, EPS);
  assert_near(s.bounds_max[2], 2.0, EPS);
  /* camera */
  assert_near(s.camera.position[0], 0, EPS);
  assert_near(s.camera.position[1], 1, EPS);
  assert_near(s.camera.position[2], 5, EPS);
  assert_near(s.camera.look_at[2] - s.camera.position[2], -1, EPS);
  assert_near(s.camera.look_at[1], 1, EPS);
  assert_near(s.camera.up[1], 1, EPS);
  assert_near(s.camera.fov_deg, 0.6 * 180 / PI, 1e-9);
  assert_int_equal(s.width, 640);
  assert_int_equal(s.height, 427);
  assert_int_equal(s.spp, 64);
  /* lights: the lamp's 2 triangles facing down, then the point light and the sun */
  assert_int_equal(s.num_lights, 4);
  assert_int_equal(s.lights[0].type, WL_LIGHT_AREA);
  assert_v3(s.lights[0].n_area, 0, -1, 0, EPS);
  assert_near(s.lights[0].n_area.s[3] + s.lights[1].n_area.s[3], 0.25, EPS); /* 0.5 x 0.5 m */
  assert_int_equal(s.lights[2].type, WL_LIGHT_POINT);
  assert_v3(s.lights[2].p0, 1, 2.5, 0.5, EPS);
  assert_v3(s.lights[2].radiance, 20, 10, 5, EPS);
  assert_int_equal(s.lights[3].type, WL_LIGHT_SUN);
  assert_v3(s.lights[3].p0, 0, 1, 0, EPS); /* towards the sun: straight up */
  assert_near(s.sun_irradiance[3], 3, EPS);
  assert_int_equal(s.num_warnings, 0);
  wl_scene_free(&s);
}

static void test_gltf_overrides_apply(void **state) {
  /* --set reaches the parts the glTF made: the film, the camera and its materials */
  (void)state;
  const char *sets[] = {"film.width=64", "film.height=32", "camera.fov_deg=20",
                        "materials[gltf#0:Red].albedo=0.5"};
  wl_scene s;
  load_ok(BASIC, sets, 4, 1, &s);
  assert_int_equal(s.width, 64);
  assert_int_equal(s.height, 32);
  assert_near(s.camera.fov_deg, 20, 0);
  assert_v3(s.materials[s.tris[0].mat].albedo, 0.5, 0.5, 0.5, EPS);
  wl_scene_free(&s);
}

static void test_gltf_included_by_json(void **state) {
  /* fc_include.json: its own camera and material stay, the glTF adds 9 triangles and its
     materials after "wall", and "lights": false leaves only the lamp's area lights */
  (void)state;
  wl_scene s;
  load_ok("tests/scenes/fc_include.json", NULL, 0, 1, &s);
  assert_int_equal(s.num_tris, 2 + 9);
  assert_near(s.camera.position[2], 8, 0);
  assert_near(s.camera.fov_deg, 50, 0);
  assert_int_equal(s.width, 32);
  assert_string_equal(s.material_names[s.tris[0].mat], "wall");
  assert_string_equal(s.material_names[s.tris[2].mat], "blend#0:Red");
  assert_int_equal(s.materials[s.tris[4].mat].type, WL_MAT_DIELECTRIC);
  assert_int_equal(s.num_lights, 2);
  assert_int_equal(s.lights[0].type, WL_LIGHT_AREA);
  wl_scene_free(&s);
}

/* Writes BASIC with `from` replaced by `to` (which must occur) to TMP_DIR/name. */
static const char *variant(const char *name, const char *from, const char *to) {
  static char path[256], text[1 << 16], out[1 << 16];
  FILE *f = fopen(BASIC, "rb");
  assert_non_null(f);
  size_t n = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  text[n] = 0;
  char *at = strstr(text, from);
  if (!at) fail_msg("'%s' not in %s", from, BASIC);
  snprintf(out, sizeof out, "%.*s%s%s", (int)(at - text), text, to, at + strlen(from));
  snprintf(path, sizeof path, TMP_DIR "/%s", name);
  f = fopen(path, "wb");
  assert_non_null(f);
  fputs(out, f);
  fclose(f);
  return path;
}

/* Writes scenes/blender_pool.gltf with `from` replaced by `to` (which must occur) to
 * TMP_DIR/name, its .bin beside it. */
static const char *pool_variant(const char *name, const char *from, const char *to) {
  static char path[256], text[1 << 15], out[1 << 15];
  FILE *f = fopen("scenes/blender_pool.gltf", "rb");
  assert_non_null(f);
  size_t n = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  text[n] = 0;
  char *at = strstr(text, from);
  if (!at) fail_msg("'%s' not in scenes/blender_pool.gltf", from);
  snprintf(out, sizeof out, "%.*s%s%s", (int)(at - text), text, to, at + strlen(from));
  snprintf(path, sizeof path, TMP_DIR "/%s", name);
  f = fopen(path, "wb");
  assert_non_null(f);
  fputs(out, f);
  fclose(f);
  assert_int_equal(system("cp scenes/blender_pool.bin " TMP_DIR "/"), 0);
  return path;
}

#define POOL_OCEAN "\"ocean\": {\n                        \"size\": 4,"

static void test_gltf_ocean_from_extras(void **state) {
  /* the water node's extras make an ocean of their fields after the file's meshes, over the
     plane's world bounds ([-2, 2] in x and z, y = 1.5 from the node's translation), with the
     plane's material; the plane itself is not imported. Fields the extras give win. */
  (void)state;
  wl_scene s;
  load_ok("scenes/blender_pool.gltf", NULL, 0, 1, &s);
  assert_int_equal(s.num_oceans, 1);
  const wl_scene_ocean *o = &s.oceans[0];
  assert_int_equal(o->desc.resolution, 32);
  assert_near(o->desc.size_m, 4, 0);
  assert_near(o->desc.wind_speed_mps, 6, 0);
  assert_near(o->desc.wind_dir[0], cos(30 * PI / 180), 1e-15);
  assert_near(o->desc.choppiness, 0.5, 0);
  assert_near(o->desc.rms_height_m, 0.015625, 0);
  assert_int_equal(o->desc.seed, 7);
  assert_near(o->y_m, 1.5, 0);
  for (int k = 0; k < 4; ++k) assert_near(o->extent_m[k], k < 2 ? -2 : 2, 0);
  assert_int_equal(o->nx, 33);
  assert_int_equal(o->first_tri, 2 + 8 + 2); /* after floor, walls and lamp */
  assert_int_equal(s.num_tris, 12 + 2 * 32 * 32);
  assert_string_equal(s.material_names[s.tris[o->first_tri].mat], "gltf#2:Water");
  wl_scene_free(&s);
  const char *path = pool_variant("oc_given.gltf", POOL_OCEAN,
                                  "\"ocean\": {\"y\": 1.25, \"extent\": [-1, -1, 1, 1], \"size\": 4,");
  load_ok(path, NULL, 0, 1, &s);
  assert_near(s.oceans[0].y_m, 1.25, 0);
  assert_near(s.oceans[0].extent_m[2], 1, 0);
  assert_int_equal(s.oceans[0].nx, 17);
  wl_scene_free(&s);
  /* the marker on the mesh (Blender's mesh-data custom properties) instead of the node */
  path = pool_variant("oc_mesh_extras.gltf", "\"name\": \"Plane.001\",",
                      "\"name\": \"Plane.001\", \"extras\": {\"waterlight\": {\"ocean\": "
                      "{\"size\": 8, \"resolution\": 16}}},");
  char *text = NULL;
  { /* and without the node's: cut "extras" out of the Water node */
    FILE *f = fopen(path, "rb");
    static char buf[1 << 15];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    char *a = strstr(buf, "\"extras\": {\n"), *b = a ? strstr(a, "\"mesh\": 2") : NULL;
    assert_non_null(b);
    memmove(a, b, strlen(b) + 1);
    f = fopen(path, "wb");
    fputs(buf, f);
    fclose(f);
    text = buf;
  }
  assert_non_null(text);
  load_ok(path, NULL, 0, 1, &s);
  assert_int_equal(s.num_oceans, 1);
  assert_near(s.oceans[0].desc.size_m, 8, 0);
  assert_int_equal(s.oceans[0].desc.resolution, 16);
  wl_scene_free(&s);
}

static void test_gltf_ocean_extras_refused(void **state) {
  /* bad extras are refused with the glTF field in the message: the JSON ocean's own checks
     (its parser), keys it does not know, a marker without "ocean", a name Assimp cannot tell
     apart; a plane that is not flat is a warning (an error with --strict) */
  (void)state;
  static const char *const cases[][4] = {
      {"oc_res.gltf", "\"resolution\": 32", "\"resolution\": 100",
       "nodes[4].extras.waterlight.ocean.resolution: expected a power of two in [16,2048], got 100"},
      {"oc_nosize.gltf", "\"size\": 4,", "",
       "nodes[4].extras.waterlight.ocean.size: missing"},
      {"oc_key.gltf", "\"seed\": 7", "\"seed\": 7, \"swell\": 1",
       "nodes[4].extras.waterlight.ocean.swell: unknown key (expected one of: material,"},
      {"oc_wind.gltf", "\"wind_speed\": 6", "\"wind_speed\": -6",
       "nodes[4].extras.waterlight.ocean.wind_speed"},
      {"oc_noocean.gltf", "\"ocean\": {", "\"sea\": {",
       "nodes[4].extras.waterlight: expected {\"ocean\": {...}}"},
      {"oc_dup.gltf", "\"name\": \"Lamp\"", "\"name\": \"Water\"",
       "nodes[4] and nodes[5] are both named 'Water'"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    const char *path = pool_variant(cases[i][0], cases[i][1], cases[i][2]);
    wl_scene s;
    char err[1024] = "";
    int rc = wl_scene_load(path, NULL, 0, &s, err, sizeof err);
    if (rc != WL_ERR_SCENE || !strstr(err, cases[i][3]) || !strstr(err, cases[i][0]) ||
        strchr(err, '\n'))
      fail_msg("%s: rc %d, message \"%s\" lacks \"%s\"", cases[i][0], rc, err, cases[i][3]);
    assert_null(s.tris);
  }
  const char *path = pool_variant("oc_tilted.gltf", "\"mesh\": 2,",
                                  "\"mesh\": 2, \"rotation\": [0.1, 0, 0, 0.99498743710662],");
  wl_scene s;
  load_ok(path, NULL, 0, 0, &s);
  assert_int_equal(s.num_warnings, 1);
  assert_non_null(strstr(s.warnings, "nodes[4].extras.waterlight.ocean: the marked mesh is not flat"));
  wl_scene_free(&s);
  char err[1024];
  wl_scene_load_opts o = {.strict = 1};
  assert_int_equal(wl_scene_load_ex(path, &o, &s, err, sizeof err), WL_ERR_SCENE);
}

static void test_gltf_unsupported_refused(void **state) {
  /* what is not supported is a one-line error naming the file and the reason, leaving the
     scene zeroed */
  (void)state;
  static const char *const cases[][4] = {
      {"fc_spot.gltf", "\"type\": \"point\"",
       "\"type\": \"spot\", \"spot\": {\"innerConeAngle\": 0.1, \"outerConeAngle\": 0.5}",
       "light 'Bulb' is a spot light, not supported"},
      {"fc_nocam.gltf", "\"camera\": 0,", "", "has no camera and the scene gives none"},
      {"fc_ortho.gltf", "\"type\": \"perspective\"",
       "\"type\": \"orthographic\", \"orthographic\": {\"xmag\": 1, \"ymag\": 1, \"znear\": 0, "
       "\"zfar\": 9}",
       "camera 0 is orthographic; only perspective cameras are supported"},
      {"fc_v1.gltf", "\"version\": \"2.0\"", "\"version\": \"1.0\"", "not a glTF 2.x file"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    const char *path = variant(cases[i][0], cases[i][1], cases[i][2]);
    wl_scene s;
    char err[1024] = "";
    int rc = wl_scene_load(path, NULL, 0, &s, err, sizeof err);
    if (rc != WL_ERR_SCENE || !strstr(err, cases[i][3]))
      fail_msg("%s: rc %d, message \"%s\" lacks \"%s\"", cases[i][0], rc, err, cases[i][3]);
    assert_non_null(strstr(err, cases[i][0]));
    assert_null(strchr(err, '\n'));
    assert_null(s.tris);
  }
  /* not JSON at all, and a PLY in disguise (Assimp 5.2 would loop on it) */
  wl_scene s;
  char err[1024] = "";
  const char *junk = TMP_DIR "/fc_junk.gltf";
  FILE *f = fopen(junk, "wb");
  assert_non_null(f);
  fputs("hello", f);
  fclose(f);
  assert_int_equal(wl_scene_load(junk, NULL, 0, &s, err, sizeof err), WL_ERR_SCENE);
  assert_non_null(strstr(err, "fc_junk.gltf"));
  assert_non_null(strstr(err, "not glTF 2.0 JSON"));
  assert_int_equal(wl_scene_load("tests/scenes/bad_mesh_ply_as_gltf.gltf", NULL, 0, &s, err,
                                 sizeof err), WL_ERR_SCENE);
  assert_non_null(strstr(err, "not glTF 2.0 JSON")); /* the glTF check, before Assimp */
}

static void test_gltf_warns_what_it_ignores(void **state) {
  /* a translucent base colour is rendered opaque: a warning naming the material; strict
     makes it the error */
  (void)state;
  const char *path = variant("fc_alpha.gltf", "0.1,\n     1\n", "0.1,\n     0.5\n");
  wl_scene s;
  load_ok(path, NULL, 0, 0, &s);
  assert_int_equal(s.num_warnings, 1);
  assert_non_null(strstr(s.warnings, "material 'gltf#0:Red': alpha (rendered opaque) is not "
                                     "supported"));
  wl_scene_free(&s);
  char err[1024];
  wl_scene_load_opts o = {.strict = 1};
  assert_int_equal(wl_scene_load_ex(path, &o, &s, err, sizeof err), WL_ERR_SCENE);
  assert_non_null(strstr(err, "alpha"));
}

/* The hostile files of tests/scenes/gltf_hostile (gen.py: sound.gltf / sound.glb with one
 * thing broken each) and the field and reason each message must name. */
static const char *const hostile[][2] = {
    {"abs_uri.gltf", "buffers[0].uri: absolute path '/etc/passwd' refused"},
    {"dotdot_uri.gltf", "buffers[0].uri: '..' in URI '../tri.bin' refused"},
    {"dotdot_inner_uri.gltf", "buffers[0].uri: '..' in URI 'sub/../../tri.bin' refused"},
    {"scheme_uri.gltf", "buffers[0].uri: URI 'file:///etc/passwd' has a scheme"},
    {"http_uri.gltf", "buffers[0].uri: URI 'http://example.com/tri.bin' has a scheme"},
    {"missing_uri_file.gltf", "buffers[0].uri: cannot open"},
    {"image_abs_uri.gltf", "images[0].uri: absolute path '/etc/hostname' refused"},
    {"image_dotdot_uri.gltf", "images[0].uri: '..' in URI '../x.png' refused"},
    {"accessor_past_view.gltf", "accessors[0]: 4 VEC3 elements of 12 bytes (stride 12) from "
                                "byte 0 need 48 bytes, past the end of bufferViews[0] (36 bytes)"},
    {"count_overflow.gltf", "accessors[0]: 357913942 VEC3 elements of 12 bytes (stride 12) from "
                            "byte 0 need 4294967304 bytes"},
    {"count_negative.gltf", "accessors[0].count: expected an integer in [1,4294967295]"},
    {"count_huge.gltf", "accessors[0].count: expected an integer in [1,4294967295]"},
    {"view_past_buffer.gltf", "bufferViews[1]: bytes [36, 636) lie past the end of buffers[0] "
                              "(44 bytes)"},
    {"offset_misaligned.gltf", "accessors[0].byteOffset: 2 is not a multiple of the component size 4"},
    {"stride_odd.gltf", "bufferViews[0].byteStride: 13 is not a multiple of 4"},
    {"index_out_of_range.gltf", "meshes[0].primitives[0].indices: accessors[1] element 2 is 7, "
                                "out of range (3 vertices)"},
    {"index_at_count.gltf", "meshes[0].primitives[0].indices: accessors[1] element 0 is 3, "
                            "out of range (3 vertices)"},
    {"tris_not_multiple_of_3.gltf", "meshes[0].primitives[0]: 2 indices for triangles"},
    {"bad_b64.gltf", "buffers[0].uri: bad data URI: character 0 is not base64"},
    {"bad_data_type.gltf", "buffers[0].uri: bad data URI: type 'text/html'"},
    {"data_not_base64.gltf", "buffers[0].uri: bad data URI: expected data:<type>;base64,<data>"},
    {"data_short.gltf", "buffers[0].byteLength: 400, but the data holds 44 bytes"},
    {"mesh_ref.gltf", "nodes[0].mesh: 5 is not an index of meshes (1 entries)"},
    {"view_ref.gltf", "accessors[0].bufferView: 9 is not an index of bufferViews (2 entries)"},
    {"material_ref.gltf", "meshes[0].primitives[0].material: -1 is not an index of materials"},
    {"texture_ref.gltf", "materials[0].pbrMetallicRoughness.baseColorTexture.index: 3 is not an "
                         "index of textures (0 entries)"},
    {"light_ref.gltf", "nodes[1].extensions.KHR_lights_punctual.light: the file defines no"},
    {"indices_signed.gltf", "meshes[0].primitives[0].indices: accessors[1] is not SCALAR unsigned"},
    {"position_vec2.gltf", "attributes.POSITION: accessors[0] (VEC2 of component type 5126) is "
                           "not a valid POSITION"},
    {"attr_count.gltf", "attributes.NORMAL: accessors[2] has 2 elements, the other attributes 3"},
    {"sparse.gltf", "accessors[0].sparse: sparse accessors are not supported"},
    {"required_ext.gltf", "extensionsRequired[0]: 'KHR_draco_mesh_compression' is not supported"},
    {"self_child.gltf", "nodes[0].children[0]: a node cannot be its own child"},
    {"two_parents.gltf", "nodes[2].children[0]: nodes[0] is already a child of nodes[1]"},
    {"cycle.gltf", "nodes[2]: the node hierarchy is cyclic or deeper than 64 levels"},
    {"root_is_child.gltf", "scenes[0].nodes[0]: nodes[0] is a child of nodes[1], not a root"},
    {"deep_nodes.gltf", "the node hierarchy is cyclic or deeper than 64 levels"},
    {"version_1.gltf", "asset.version: not a glTF 2.x file"},
    {"not_json.gltf", "not glTF 2.0 JSON"},
    {"truncated.glb", ".glb header: length 912, but the file has 902 bytes (truncated)"},
    {"bad_magic.glb", ".glb header: the magic is not 'glTF'"},
    {"version1.glb", ".glb header: version 1, not 2"},
    {"bad_length.glb", ".glb header: length 908, but the file has 912 bytes"},
    {"chunk_past_end.glb", ".glb chunk 0: length 912 at byte 12 runs past the end of the file"},
    {"bin_first.glb", ".glb chunk 0: not the JSON chunk"},
    {"bin_short.glb", "buffers[0].byteLength: 400, but the data holds 44 bytes"},
};

/* Loads dir/file as a scene (as_mesh: through a JSON "mesh" shape); the return code, the
 * message in err. */
static int load_hostile(const char *dir, const char *file, int as_mesh, char *err, size_t n) {
  char path[512], json[1024];
  wl_scene s;
  snprintf(path, sizeof path, "%s/%s", dir, file);
  snprintf(json, sizeof json,
           "{\"camera\": {\"position\": [0, 0, 3], \"look_at\": [0, 0, 0], \"fov_deg\": 40},"
           " \"film\": {\"width\": 8, \"height\": 8},"
           " \"materials\": [{\"name\": \"m\", \"type\": \"lambert\", \"albedo\": 0.5}],"
           " \"shapes\": [{\"type\": \"mesh\", \"material\": \"m\", \"file\": \"%s\"}]}", file);
  err[0] = 0;
  int rc = as_mesh ? wl_scene_load_string(json, "host.json", dir, NULL, 0, &s, err, n)
                   : wl_scene_load(path, NULL, 0, &s, err, n);
  if (!rc) wl_scene_free(&s);
  else if (s.tris || s.num_tris) fail_msg("%s: a refused scene is not zeroed", file);
  return rc;
}

static void test_gltf_hostile_refused(void **state) {
  /* each hostile file, read as the scene and through a mesh shape, is refused before Assimp
     sees it with one line naming the file, the glTF field and the reason; the two sound
     files they were made from load */
  (void)state;
  const char *dir = "tests/scenes/gltf_hostile";
  char err[1024];
  for (int m = 0; m < 4; ++m)
    if (load_hostile(dir, m & 2 ? "sound.glb" : "sound.gltf", m & 1, err, sizeof err))
      fail_msg("the sound file does not load: %s", err);
  for (size_t i = 0; i < sizeof hostile / sizeof hostile[0]; ++i)
    for (int m = 0; m < 2; ++m) {
      int rc = load_hostile(dir, hostile[i][0], m, err, sizeof err);
      if (rc != WL_ERR_SCENE || !strstr(err, hostile[i][0]) || !strstr(err, hostile[i][1]) ||
          strchr(err, '\n'))
        fail_msg("%s (%s): rc %d, message \"%s\", expected \"%s\"", hostile[i][0],
                 m ? "mesh shape" : "scene", rc, err, hostile[i][1]);
    }
}

static void test_gltf_uri_links_stay_inside(void **state) {
  /* a buffer file that is a link out of the glTF file's directory is refused; the same
     buffer as a regular file inside, and a link to it inside, load */
  (void)state;
  const char *dir = TMP_DIR "/gltf_links";
  mkdir(dir, 0777);
  char bin[600], cmd[1200];
  wl_scene s;
  char err[1024];
  snprintf(cmd, sizeof cmd,
           "python3 -c \"import base64,json,sys; g=json.load(open('tests/scenes/gltf_hostile/"
           "sound.gltf')); d=base64.b64decode(g['buffers'][0]['uri'].split(',')[1]); "
           "open('%s/tri.bin','wb').write(d); open('" TMP_DIR "/outside.bin','wb').write(d); "
           "[json.dump(dict(g, buffers=[dict(g['buffers'][0], uri=u)]), open('%s/'+n,'w')) "
           "for n,u in (('in.gltf','tri.bin'),('link_in.gltf','in_link.bin'),"
           "('link_out.gltf','out_link.bin'))]\"", dir, dir);
  assert_int_equal(system(cmd), 0);
  snprintf(bin, sizeof bin, "%s/out_link.bin", dir);
  remove(bin);
  assert_int_equal(symlink("../outside.bin", bin), 0);
  snprintf(bin, sizeof bin, "%s/in_link.bin", dir);
  remove(bin);
  assert_int_equal(symlink("tri.bin", bin), 0);
  snprintf(cmd, sizeof cmd, "%s/in.gltf", dir);
  load_ok(cmd, NULL, 0, 0, &s);
  assert_int_equal(s.num_tris, 1);
  wl_scene_free(&s);
  snprintf(cmd, sizeof cmd, "%s/link_in.gltf", dir);
  load_ok(cmd, NULL, 0, 0, &s);
  wl_scene_free(&s);
  snprintf(cmd, sizeof cmd, "%s/link_out.gltf", dir);
  assert_int_equal(wl_scene_load(cmd, NULL, 0, &s, err, sizeof err), WL_ERR_SCENE);
  if (!strstr(err, "link_out.gltf") || !strstr(err, "buffers[0].uri: 'out_link.bin' resolves to") ||
      !strstr(err, "outside the glTF file's directory"))
    fail_msg("message \"%s\"", err);
}

int main(void) {
  mkdir("build", 0777);
  mkdir(TMP_DIR, 0777);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_gltf_file_is_a_scene),
      cmocka_unit_test(test_gltf_overrides_apply),
      cmocka_unit_test(test_gltf_included_by_json),
      cmocka_unit_test(test_gltf_unsupported_refused),
      cmocka_unit_test(test_gltf_warns_what_it_ignores),
      cmocka_unit_test(test_gltf_ocean_from_extras),
      cmocka_unit_test(test_gltf_ocean_extras_refused),
      cmocka_unit_test(test_gltf_hostile_refused),
      cmocka_unit_test(test_gltf_uri_links_stay_inside),
  };
  return cmocka_run_group_tests_name("gltf", tests, NULL, NULL);
}
