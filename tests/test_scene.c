/* test_scene.c: scene loading (host/scene.c), pure host, no OpenCL -- except the group
 * "scene_cl" at the end: the first use of a loaded scene's FFT ocean keeps the kernel
 * compiler's chatter off the terminal.
 *
 * Two halves. A table of hostile or malformed scenes (tests/scenes/bad_*.json and inline
 * strings, each with its own overrides): every entry must fail with its own return code and a
 * message containing its own expected text, leave the output zeroed and leak nothing (run
 * under ASan). Then positive tests: the shipped scenes (pool.json must have exactly
 * 10 + 2 + 130050 triangles), exact grid lattice, analytic grid normals against finite
 * differences, quad/box/sphere orientation, overrides, Assimp meshes with transforms, and the
 * light power formulas. Paths are relative to the repository root (make runs tests there).
 * Inline scenes are written with ' for " and converted by json(), to stay readable.
 */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h" /* cmocka with its include order */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ocean.h"
#include "scene.h"
#include "wl_error.h"

#define PI 3.14159265358979323846
#define POS_EPS 1e-6f  /* float positions of small scenes */
#define NRM_EPS 1e-4   /* unit normals against a double reference */
#define POWER_REL 1e-5 /* relative, light powers (float storage) */
#define TMP_DIR "build/tests"

/* ---- helpers */

/* Returns a static copy of s with ' turned into " (inline scenes). */
static const char *json(const char *s) {
  static char buf[1 << 14];
  size_t n = strlen(s);
  assert_true(n < sizeof buf);
  for (size_t i = 0; i <= n; ++i) buf[i] = s[i] == '\'' ? '"' : s[i];
  return buf;
}

static int is_zero(const void *p, size_t n) {
  const unsigned char *b = p;
  for (size_t i = 0; i < n; ++i)
    if (b[i]) return 0;
  return 1;
}

/* Loads an inline scene, failing the test with the message when it does not load. */
static void load_inline(const char *src, const char *const *sets, int nsets, wl_scene *s) {
  char err[512] = "";
  int rc = wl_scene_load_string(json(src), "inline.json", "tests/scenes", sets, nsets, s, err,
                                sizeof err);
  if (rc) fail_msg("inline scene failed to load: %s", err);
}

static void load_file(const char *path, const char *const *sets, int nsets, wl_scene *s) {
  char err[512] = "";
  int rc = wl_scene_load(path, sets, nsets, s, err, sizeof err);
  if (rc) fail_msg("%s failed to load: %s", path, err);
}

static void pos3(const wl_scene *s, wl_u32 v, double o[3]) {
  for (int k = 0; k < 3; ++k) o[k] = s->pos[v].s[k];
}

/* Unit geometric normal of triangle t (from the winding). */
static void tri_normal(const wl_scene *s, size_t t, double n[3]) {
  double a[3], b[3], c[3];
  pos3(s, s->tris[t].v0, a);
  pos3(s, s->tris[t].v1, b);
  pos3(s, s->tris[t].v2, c);
  double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  n[0] = e1[1] * e2[2] - e1[2] * e2[1];
  n[1] = e1[2] * e2[0] - e1[0] * e2[2];
  n[2] = e1[0] * e2[1] - e1[1] * e2[0];
  double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (int k = 0; k < 3; ++k) n[k] /= l;
}

static void tri_centroid(const wl_scene *s, size_t t, double o[3]) {
  double a[3], b[3], c[3];
  pos3(s, s->tris[t].v0, a);
  pos3(s, s->tris[t].v1, b);
  pos3(s, s->tris[t].v2, c);
  for (int k = 0; k < 3; ++k) o[k] = (a[k] + b[k] + c[k]) / 3.0;
}

static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

#define assert_near(a, b, eps)                                                               \
  do {                                                                                      \
    double a_ = (a), b_ = (b);                                                              \
    if (!(fabs(a_ - b_) <= (eps)))                                                          \
      fail_msg("%s = %.9g, expected %s = %.9g (eps %g)", #a, a_, #b, b_, (double)(eps));    \
  } while (0)

#define assert_vec3_near(v, x, y, z, eps)                                                    \
  do {                                                                                      \
    assert_near((v).s[0], (x), (eps));                                                      \
    assert_near((v).s[1], (y), (eps));                                                      \
    assert_near((v).s[2], (z), (eps));                                                      \
  } while (0)

/* ---- inline building blocks */

#define CAM "'camera':{'position':[0,0,5],'look_at':[0,0,0],'fov_deg':40}"
#define FILM "'film':{'width':8,'height':8,'spp':1}"
#define MAT "'materials':[{'name':'m','type':'lambert','albedo':[0.5,0.5,0.5]}]"
#define TRI "{'type':'triangles','material':'m','vertices':[[0,0,0],[1,0,0],[0,1,0]],'indices':[[0,1,2]]}"
#define SHAPES "'shapes':[" TRI "]"
#define BASE CAM "," FILM "," MAT "," SHAPES
#define SCENE(...) "{" __VA_ARGS__ "}"
#define MESH_SCENE(file) \
  SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'mesh','material':'m','file':'" file "'}]")
#define GRID8193 "{'type':'grid','material':'m','resolution':8193,'min':[0,0],'max':[1,1],'y':0}"

/* ---- the hostile table */

typedef struct {
  const char *file; /* a scene file, or NULL for src */
  const char *src;  /* inline scene (' for ") */
  const char *sets[3];
  int rc;
  const char *expect; /* substring of the message */
} bad_case;

#define NO_SETS {NULL}
static const bad_case bad_cases[] = {
    /* 0 */ {"tests/scenes/bad_unknown_key.json", NULL, NO_SETS, WL_ERR_SCENE,
             "bad_unknown_key.json: materials[0].colour: unknown key"},
    {NULL, SCENE(BASE ",'foo':1"), NO_SETS, WL_ERR_SCENE, "inline.json: foo: unknown key"},
    {NULL, SCENE(BASE), {"film.width=\"64\""}, WL_ERR_SCENE,
     "film.width: expected an integer in [1,16384]"},
    {NULL, SCENE(BASE), {"camera.fov_deg=NaN"}, WL_ERR_SCENE,
     "--set camera.fov_deg=NaN: camera.fov_deg: expected a number in (0,180)"},
    {NULL, SCENE(BASE), {"camera.position=[0,1e999,0]"}, WL_ERR_SCENE,
     "--set camera.position=[0,1e999,0]: camera.position: expected 3 numbers"},
    /* 5 */ {NULL, SCENE(BASE), {"film.spp=-4"}, WL_ERR_SCENE,
             "film.spp: expected an integer in [1,1048576], got -4"},
    {NULL, SCENE(BASE), {"film.width=100000", "film.height=100000"}, WL_ERR_SCENE,
     "film.width: expected an integer in [1,16384], got 100000"},
    {NULL, SCENE(BASE), {"film.width=16384", "film.height=16384"}, WL_ERR_SCENE,
     "film: width*height = 268435456 exceeds 67108864 pixels"},
    {"tests/scenes/bad_missing_mesh.json", NULL, NO_SETS, WL_ERR_SCENE,
     "bad_missing_mesh.json: shapes[0].file: cannot read 'tests/scenes/no_such_mesh.ply': "},
    {"tests/scenes/bad_mesh_empty_face.json", NULL, NO_SETS, WL_ERR_SCENE,
     "bad_mesh_empty_face.json: shapes[0].file: 'tests/scenes/bad_face_index.ply': mesh 0 face 1 "
     "has no vertices"},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'triangles','material':'m',"
               "'vertices':[[0,0,0],[1,0,0],[0,1,0]],'indices':[[0,1,2],[0,7,1]]}]"),
     NO_SETS, WL_ERR_SCENE, "shapes[0].indices[1]: index 7 out of range (3 vertices)"},
    /* 10 */ {NULL, SCENE(BASE), {"shapes[0].material=marble"}, WL_ERR_SCENE,
              "shapes[0].material: unknown material 'marble'"},
    {NULL,
     SCENE(CAM "," FILM ",'materials':[{'name':'m','type':'lambert','albedo':[1,1,1]},"
               "{'name':'m','type':'emitter','radiance':1}]," SHAPES),
     NO_SETS, WL_ERR_SCENE, "materials[1].name: duplicate material name 'm'"},
    {"tests/scenes/bad_deep_nesting.json", NULL, NO_SETS, WL_ERR_SCENE,
     "bad_deep_nesting.json: nesting deeper than 64 levels"},
    {"tests/scenes/bad_truncated.json", NULL, NO_SETS, WL_ERR_SCENE,
     "bad_truncated.json: invalid JSON at line 2, column 19: unexpected end of input"},
    {"tests/scenes/bad_empty.json", NULL, NO_SETS, WL_ERR_SCENE,
     "bad_empty.json: empty file"},
    /* 15 */ {NULL,
              SCENE(CAM "," FILM ",'materials':[{'name':'m','type':'dielectric','ior_inside':0.9}],"
                        SHAPES),
              NO_SETS, WL_ERR_SCENE, "materials[0].ior_inside: expected a number in [1,4], got 0.9"},
    {NULL,
     SCENE(CAM "," FILM ",'materials':[{'name':'m','type':'seed','ks':0.5,'kd':0.5,'kts':0.3}],"
               SHAPES),
     NO_SETS, WL_ERR_SCENE, "materials[0]: ks + kd + kts + ktd = 1.3 exceeds 1"},
    {NULL, SCENE(BASE ",'lights':[{'type':'sun','direction':[0,0,0],'irradiance':1}]"), NO_SETS,
     WL_ERR_SCENE, "lights[0].direction: expected a nonzero vector"},
    {NULL, SCENE(FILM "," MAT "," SHAPES), NO_SETS, WL_ERR_SCENE,
     "inline.json: camera: missing (expected an object)"},
    {NULL, SCENE(CAM "," FILM "," MAT ",'shapes':[]"), NO_SETS, WL_ERR_SCENE,
     "shapes: expected an array of at least 1 shape object"},
    /* 20 */ {NULL, SCENE(BASE), {"camera.fov_deg=180"}, WL_ERR_SCENE,
              "camera.fov_deg: expected a number in (0,180), got 180"},
    {NULL, SCENE(BASE), {"materials[m].albedo=[0.5,1.5,0.5]"}, WL_ERR_SCENE,
     "materials[0].albedo: expected a number or 3 numbers in [0,1]"},
    {NULL,
     SCENE(CAM ",'film':{'width':8,'width':9,'height':8}," MAT "," SHAPES), NO_SETS,
     WL_ERR_SCENE, "film.width: duplicate key"},
    {"tests/scenes/bad_syntax.json", NULL, NO_SETS, WL_ERR_SCENE,
     "bad_syntax.json: invalid JSON at line 3"},
    {NULL, SCENE(BASE), {"film.spp.x=1"}, WL_ERR_SCENE,
     "--set film.spp.x=1: film.spp is not an object"},
    /* 25 */ {NULL, SCENE(BASE), {"materials[7].albedo=[1,1,1]"}, WL_ERR_SCENE,
              "--set materials[7].albedo=[1,1,1]: materials[7]: index out of range (array length 1)"},
    {NULL, SCENE(BASE), {"materials[glass].ior_inside=1.5"}, WL_ERR_SCENE,
     "materials[glass]: no element named 'glass'"},
    {NULL, SCENE(BASE), {"integrator.type=bdpt"}, WL_ERR_SCENE,
     "--set integrator.type=bdpt: integrator.type: expected one of \"pt\""},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'sphere','material':'m','center':[0,0,0],"
               "'radius':1,'subdivisions':8}]"),
     NO_SETS, WL_ERR_SCENE, "shapes[0].subdivisions: expected an integer in [0,7], got 8"},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'grid','material':'m','resolution':[1,4],"
               "'min':[0,0],'max':[1,1],'y':0}]"),
     NO_SETS, WL_ERR_SCENE, "shapes[0].resolution: expected an integer or 2 integers in [2,8193]"},
    /* 30 */ {NULL, SCENE(BASE), {"camera.look_at=[0,0,5]"}, WL_ERR_SCENE,
              "camera.look_at: equals camera.position"},
    {NULL, SCENE(BASE), {"camera.up=[0,0,-2]"}, WL_ERR_SCENE,
     "camera.up: parallel to the view direction"},
    {NULL, SCENE(CAM "," FILM "," MAT ",'shapes':[" GRID8193 "," GRID8193 "," GRID8193 "]"),
     NO_SETS, WL_ERR_SCENE, "shapes[2]: the scene would have more than 268435456 triangles"},
    {NULL, SCENE(BASE), {"film.spp"}, WL_ERR_SCENE, "--set film.spp: expected path=value"},
    {NULL, "[1,2,3]", NO_SETS, WL_ERR_SCENE, "expected a JSON object at the top level"},
    /* 35 */ {"tests/scenes/no_such_scene.json", NULL, NO_SETS, WL_ERR_SCENE,
              "no_such_scene.json: cannot read: No such file or directory"},
    {NULL,
     SCENE(CAM "," FILM ",'materials':[{'name':'m','type':'cook_torrance','roughness':0.1,"
               "'reflection':false,'transmission':false}]," SHAPES),
     NO_SETS, WL_ERR_SCENE, "materials[0]: reflection and transmission are both false"},
    {NULL, SCENE(CAM "," FILM ",'materials':[{'name':'m','type':'emitter','radiance':-1}]," SHAPES),
     NO_SETS, WL_ERR_SCENE, "materials[0].radiance: expected a number or 3 numbers in [0,"},
    {NULL,
     SCENE(BASE ",'lights':[{'type':'sun','direction':[0,1,0],'elevation_deg':30,"
                "'irradiance':1}]"),
     NO_SETS, WL_ERR_SCENE, "lights[0]: give either direction or elevation_deg/azimuth_deg"},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'box','material':'m','min':[0,0,0],"
               "'max':[1,0,1]}]"),
     NO_SETS, WL_ERR_SCENE, "shapes[0].max: expected max > min on every axis"},
    /* 40 */ {NULL,
              SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'triangles','material':'m',"
                        "'vertices':[[0,0,0],[1,0,0],[0,1,0]],'indices':[[0,1.5,2]]}]"),
              NO_SETS, WL_ERR_SCENE, "shapes[0].indices[0]: expected 3 integers in [0,2]"},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'triangles','material':'m',"
               "'vertices':[[0,0,0],[1,0,0],[0,1,0]],'indices':[[0,1,2]],'normals':[[0,0,1]]}]"),
     NO_SETS, WL_ERR_SCENE, "shapes[0].normals: expected 3 normals (one per vertex)"},
    {NULL, SCENE(BASE), {"shapes[0].type=cone"}, WL_ERR_SCENE,
     "shapes[0].type: expected one of \"quad\", \"box\", \"sphere\", \"triangles\", \"mesh\", \"grid\""},
    {NULL, SCENE(BASE), {"film.extra={\"a\":1}"}, WL_ERR_SCENE,
     "--set film.extra={\"a\":1}: film.extra: unknown key"},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'mesh','material':'m','file':'quad.ply',"
               "'scale':[1,0,1]}]"),
     NO_SETS, WL_ERR_SCENE, "shapes[0].scale: expected |scale| >= 1e-6 on every axis"},
    /* 45 */ {NULL,
              SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'mesh','material':'m',"
                        "'file':'bad_syntax.json'}]"),
              NO_SETS, WL_ERR_SCENE, "shapes[0].file: cannot read 'tests/scenes/bad_syntax.json'"},
    {NULL, SCENE(BASE), {"integrator.seed=4294967296"}, WL_ERR_SCENE,
     "integrator.seed: expected an integer in [0,4294967295], got 4294967296"},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'grid','material':'m','resolution':4,"
               "'min':[0,0],'max':[1,1],'y':0,'waves':[{'amplitude':0.1,'wavelength':0}]}]"),
     NO_SETS, WL_ERR_SCENE, "shapes[0].waves[0].wavelength: expected a number in (0,1000000]"},
    {NULL,
     SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'triangles','material':'m',"
               "'vertices':[[0,0,0],[1,0,0],[2,0,0]],'indices':[[0,1,2]]}]"),
     NO_SETS, WL_ERR_SCENE, "shapes: no triangle with a nonzero area (1 dropped)"},
    {NULL, SCENE(BASE), {"camera={\"position\":[0,0,5]}"}, WL_ERR_SCENE,
     "--set camera={\"position\":[0,0,5]}: camera.look_at: missing (expected 3 numbers"},
    /* 50: hostile meshes (issue 7); each file is in tests/scenes */
    {NULL, MESH_SCENE("bad_mesh_nan_vertex.ply"), NO_SETS, WL_ERR_SCENE,
     "inline.json: shapes[0].file: 'tests/scenes/bad_mesh_nan_vertex.ply': mesh 0 vertex 2 is "
     "not finite (nan, 1, 0)"},
    {NULL, MESH_SCENE("bad_mesh_inf_vertex.obj"), NO_SETS, WL_ERR_SCENE, /* 1e39 > FLT_MAX */
     "'tests/scenes/bad_mesh_inf_vertex.obj': mesh 0 vertex 2 is not finite (inf, 1, 0)"},
    {NULL, MESH_SCENE("bad_mesh_index.obj"), NO_SETS, WL_ERR_SCENE,
     "shapes[0].file: cannot read 'tests/scenes/bad_mesh_index.obj': OBJ: vertex index out of "
     "range"},
    {NULL, MESH_SCENE("bad_mesh_empty.ply"), NO_SETS, WL_ERR_SCENE,
     "shapes[0].file: cannot read 'tests/scenes/bad_mesh_empty.ply': empty file"},
    {NULL, MESH_SCENE("bad_mesh_huge_count.ply"), NO_SETS, WL_ERR_SCENE,
     "cannot read 'tests/scenes/bad_mesh_huge_count.ply': PLY header declares 4000000000 "
     "'vertex' elements: the data needs at least 24000000001 bytes, but only 26 bytes follow "
     "the header"},
    /* 55 */ {NULL, MESH_SCENE("bad_mesh_huge_count_binary.ply"), NO_SETS, WL_ERR_SCENE,
              "PLY header declares 1000000000 'face' elements: the data needs at least "
              "1000000036 bytes, but only 49 bytes follow the header"},
    {NULL, MESH_SCENE("bad_mesh_no_end_header.ply"), NO_SETS, WL_ERR_SCENE,
     "cannot read 'tests/scenes/bad_mesh_no_end_header.ply': PLY header has no end_header line"},
    {NULL, MESH_SCENE("bad_mesh_data_in_header.ply"), NO_SETS, WL_ERR_SCENE,
     "bad_mesh_data_in_header.ply': PLY header line 9: data before end_header"},
    {NULL, MESH_SCENE("bad_mesh_negative_count.ply"), NO_SETS, WL_ERR_SCENE,
     "PLY header line 3: expected 'element <name> <count>' with a count in [0,4294967295]"},
    {NULL, MESH_SCENE("mesh_tet.json"), NO_SETS, WL_ERR_SCENE, /* a JSON file named as a mesh */
     "shapes[0].file: cannot read 'tests/scenes/mesh_tet.json'"},
    /* 60 */ {NULL,
              SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'mesh','material':'m','file':"
                        "'quad.ply','scale':1e6,'translate':[1e6,0,0]}]"),
              NO_SETS, WL_ERR_SCENE,
              "'tests/scenes/quad.ply': vertex 1 lies at (2e+06, 0, 0) after the transforms, "
              "outside the coordinate limit of 1e6 m"},
    {NULL, SCENE(BASE), {"materials[m].albedo={\"texture\":\"tiles\",\"tile\":0.1,\"grout\":0.2}"},
     WL_ERR_SCENE, "materials[0].albedo.grout: expected a width below tile (0.1)"},
    {NULL, SCENE(BASE), {"materials[m].albedo={\"texture\":\"marble\"}"}, WL_ERR_SCENE,
     "materials[0].albedo.texture: expected one of \"tiles\", \"image\""},
    {NULL, SCENE(BASE), {"materials[m].albedo={\"texture\":\"tiles\",\"tile\":0}"}, WL_ERR_SCENE,
     "materials[0].albedo.tile: expected a number in (0,1000000], got 0"},
    {NULL, SCENE(BASE), {"materials[m].albedo={\"texture\":\"image\",\"file\":\"x.png\",\"wrap\":\"loop\"}"},
     WL_ERR_SCENE, "materials[0].albedo.wrap: expected one of \"repeat\", \"clamp\", \"mirror\""},
    {NULL, SCENE(BASE), {"integrator.k=0"}, WL_ERR_SCENE,
     "integrator.k: expected an integer in [2,256], got 0"},
    {NULL, SCENE(BASE), {"integrator.k=1"}, WL_ERR_SCENE,
     "integrator.k: expected an integer in [2,256], got 1"},
    {NULL, SCENE(BASE), {"integrator.cone_filter=0.5"}, WL_ERR_SCENE,
     "integrator.cone_filter: expected 0 (off) or a cone constant k >= 1, got 0.5"},
    {NULL, SCENE(BASE), {"integrator.alpha=0"}, WL_ERR_SCENE,
     "integrator.alpha: expected a number in (0,1], got 0"},
};
#define NUM_BAD (sizeof bad_cases / sizeof bad_cases[0])

static void test_scene_rejects(void **state) {
  /* the case fails with its code and message, and leaves the output zeroed */
  const bad_case *bc = *state;
  wl_scene s;
  memset(&s, 0xAB, sizeof s); /* garbage in: the loader must zero it */
  char err[512] = "";
  int nsets = 0;
  while (nsets < 3 && bc->sets[nsets]) ++nsets;
  int rc = bc->file ? wl_scene_load(bc->file, bc->sets, nsets, &s, err, sizeof err)
                    : wl_scene_load_string(json(bc->src), "inline.json", "tests/scenes", bc->sets,
                                           nsets, &s, err, sizeof err);
  if (rc != bc->rc) fail_msg("rc %d, expected %d; message: %s", rc, bc->rc, err);
  if (!strstr(err, bc->expect)) fail_msg("message \"%s\" lacks \"%s\"", err, bc->expect);
  assert_null(strchr(err, '\n'));
  assert_true(is_zero(&s, sizeof s));
  wl_scene_free(&s); /* harmless on the zeroed scene */
}

static void test_scene_rejects_oversized_file(void **state) {
  /* a file over 64 MiB is refused from its size, before reading (sparse file) */
  (void)state;
  const char *path = TMP_DIR "/big_scene.json";
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  assert_int_equal(ftruncate(fileno(f), (off_t)WL_SCENE_MAX_FILE_BYTES + 1), 0);
  fclose(f);
  wl_scene s;
  char err[256];
  assert_int_equal(wl_scene_load(path, NULL, 0, &s, err, sizeof err), WL_ERR_SCENE);
  assert_non_null(strstr(err, "big_scene.json: file is larger than 64 MiB"));
  assert_true(is_zero(&s, sizeof s));
  unlink(path);
}

static void test_scene_rejects_nul_byte(void **state) {
  /* an embedded NUL is not silently treated as the end of the text */
  (void)state;
  const char *path = TMP_DIR "/nul_scene.json";
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  fwrite("{ \"camera\": 1 }\0garbage", 1, 23, f);
  fclose(f);
  wl_scene s;
  char err[256];
  assert_int_equal(wl_scene_load(path, NULL, 0, &s, err, sizeof err), WL_ERR_SCENE);
  assert_non_null(strstr(err, "nul_scene.json: contains a NUL byte at offset 15"));
  unlink(path);
}

/* ---- shipped scenes */

static void test_scene_pool_counts(void **state) {
  /* pool.json: 5 wall quads + light quad + 256x256 ocean lattice = 10 + 2 + 130050 triangles,
   * 2 lights */
  (void)state;
  wl_scene s;
  load_file("scenes/pool.json", NULL, 0, &s);
  assert_int_equal(s.num_tris, 10 + 2 + 2 * 255 * 255);
  assert_int_equal(s.num_tris, 130062);
  assert_int_equal(s.num_verts, 5 * 4 + 256 * 256 + 4);
  assert_int_equal(s.num_degenerate, 0);
  assert_int_equal(s.num_lights, 2);
  assert_int_equal(s.num_warnings, 0); /* nothing questionable in the default scene */
  assert_int_equal(s.num_materials, 3);
  assert_string_equal(s.material_names[1], "water");
  const wl_material *w = &s.materials[1];
  assert_int_equal(w->type, WL_MAT_DIELECTRIC);
  assert_near(w->ior_in, 1.33, 1e-6);
  assert_near(w->ior_out, 1.0, 0);
  assert_vec3_near(w->spec, 1, 1, 1, 0);
  assert_near(w->spec.s[3], 1, 0);
  assert_int_equal(s.width, 500);
  assert_int_equal(s.height, 500);
  assert_int_equal(s.spp, 100);
  assert_string_equal(s.output, "out/pool.exr");
  assert_string_equal(s.integrator, "pt");
  assert_int_equal(s.seed, 1);
  assert_near(s.camera.fov_deg, 45, 0);
  assert_near(s.camera.position[1], 4.2, 0);
  assert_string_equal(s.path, "scenes/pool.json");
  for (int a = 0; a < 3; ++a) {
    assert_near(s.bounds_min[a], a == 1 ? 0 : -2, 0);
    assert_near(s.bounds_max[a], a == 1 ? 4 : 2, 0);
  }
  for (size_t v = 0; v < s.num_verts; ++v) {
    double n[3] = {s.nrm[v].s[0], s.nrm[v].s[1], s.nrm[v].s[2]};
    assert_near(dot3(n, n), 1.0, 1e-6);
    assert_true(s.pos[v].s[3] == 0 && s.nrm[v].s[3] == 0);
  }
  wl_scene_free(&s);
  wl_scene_free(&s); /* idempotent */
  assert_true(is_zero(&s, sizeof s));
  wl_scene_free(NULL);
}

static void test_scene_pool_grid_lattice_exact(void **state) {
  /* water (the ocean lattice, origin at the corner, cells 4/255 m) vertex (i,j) sits at
   * x = -2 + 4i/255, z = -2 + 4j/255 exactly (as float), flat at y = 1.5 before the device */
  (void)state;
  wl_scene s;
  load_file("scenes/pool.json", NULL, 0, &s);
  const size_t base = 20; /* after the five wall quads */
  for (size_t j = 0; j < 256; ++j)
    for (size_t i = 0; i < 256; ++i) {
      const wl_f4 *p = &s.pos[base + j * 256 + i];
      assert_true(p->s[0] == (float)(-2.0 + 4.0 * (double)i / 255.0));
      assert_true(p->s[2] == (float)(-2.0 + 4.0 * (double)j / 255.0));
      assert_true(p->s[1] == 1.5f);
    }
  assert_true(s.pos[base + 255].s[0] == 2.0f);
  assert_true(s.pos[base + 255 * 256].s[2] == 2.0f);
  /* the grid triangles face up, air above */
  for (size_t t = 10; t < 10 + 130050; ++t) {
    double n[3];
    tri_normal(&s, t, n);
    assert_true(n[1] > 0.8);
    assert_int_equal(s.tris[t].mat, 1);
  }
  wl_scene_free(&s);
}

static void test_scene_pool_walls_face_inward(void **state) {
  /* floor and walls face into the pool, the light faces down, shading = geometric normal */
  (void)state;
  wl_scene s;
  load_file("scenes/pool.json", NULL, 0, &s);
  const double inside[3] = {0, 1, 0};
  for (size_t t = 0; t < 10; ++t) {
    double n[3], c[3];
    tri_normal(&s, t, n);
    tri_centroid(&s, t, c);
    double to_in[3] = {inside[0] - c[0], inside[1] - c[1], inside[2] - c[2]};
    assert_true(dot3(n, to_in) > 0);
    assert_near(fabs(n[0]) + fabs(n[1]) + fabs(n[2]), 1.0, 1e-9); /* axis-aligned */
    const wl_f4 *sn = &s.nrm[s.tris[t].v0];
    assert_vec3_near(*sn, n[0], n[1], n[2], 1e-6);
  }
  double n[3];
  tri_normal(&s, 0, n);
  assert_near(n[1], 1, 1e-9); /* floor faces +y */
  for (size_t t = s.num_tris - 2; t < s.num_tris; ++t) {
    tri_normal(&s, t, n);
    assert_near(n[1], -1, 1e-9);
    assert_int_equal(s.tris[t].mat, 2);
  }
  wl_scene_free(&s);
}

static void test_scene_tiny_and_furnaces_load(void **state) {
  /* tiny_pool is the pool at 64x64/16 spp/32x32 grid; the furnaces have inward-facing skies */
  (void)state;
  wl_scene s;
  load_file("scenes/tiny_pool.json", NULL, 0, &s);
  assert_int_equal(s.num_tris, 10 + 2 + 2 * 31 * 31);
  assert_int_equal(s.width, 64);
  assert_int_equal(s.spp, 16);
  assert_int_equal(s.num_lights, 2);
  wl_scene_free(&s);

  const char *files[2] = {"scenes/furnace_lambert.json", "scenes/furnace_dielectric.json"};
  for (int f = 0; f < 2; ++f) {
    load_file(files[f], NULL, 0, &s);
    assert_int_equal(s.num_tris, 20 * 256 + 20 * 64);
    assert_int_equal(s.num_lights, 20 * 64); /* every sky triangle */
    assert_int_equal(s.materials[0].type, f ? WL_MAT_DIELECTRIC : WL_MAT_LAMBERT);
    if (f) assert_near(s.materials[0].ior_in, 1.5, 0);
    else assert_vec3_near(s.materials[0].albedo, 1, 1, 1, 0);
    assert_int_equal(s.width, 32);
    assert_int_equal(s.spp, 64);
    assert_near(s.camera.fov_deg, 30, 0);
    for (size_t l = 0; l < s.num_lights; ++l) { /* sky normals point at the centre */
      const wl_light *L = &s.lights[l];
      double c[3] = {L->p0.s[0] + (L->e1.s[0] + L->e2.s[0]) / 3,
                     L->p0.s[1] + (L->e1.s[1] + L->e2.s[1]) / 3,
                     L->p0.s[2] + (L->e1.s[2] + L->e2.s[2]) / 3};
      double nn[3] = {L->n_area.s[0], L->n_area.s[1], L->n_area.s[2]};
      assert_true(dot3(nn, c) < 0);
      assert_vec3_near(L->radiance, 1, 1, 1, 0);
    }
    wl_scene_free(&s);
  }
}

/* ---- overrides */

static void test_scene_set_overrides(void **state) {
  /* --set replaces values by index, by element name, and parses JSON arrays */
  (void)state;
  const char *sets[] = {"film.spp=16", "materials[water].ior_inside=1.5",
                        "camera.position=[1,2,3]", "film.output=out/x.png",
                        "shapes[water].y=1.25", "integrator.seed=4294967295"};
  wl_scene s;
  load_file("scenes/tiny_pool.json", sets, 6, &s);
  assert_int_equal(s.spp, 16);
  assert_near(s.materials[1].ior_in, 1.5, 0);
  assert_near(s.camera.position[0], 1, 0);
  assert_near(s.camera.position[1], 2, 0);
  assert_near(s.camera.position[2], 3, 0);
  assert_string_equal(s.output, "out/x.png"); /* not JSON: taken as a string */
  assert_int_equal(s.seed, 4294967295u);
  assert_true(fabsf(s.pos[20].s[1] - 1.25f) < 0.05f);
  wl_scene_free(&s);

  /* later overrides win, a missing intermediate object is created, [N]=size appends */
  const char *sets2[] = {"film.spp=3", "film.spp=5", "integrator.max_depth=2",
                         "materials[1]={\"name\":\"red\",\"type\":\"lambert\",\"albedo\":[1,0,0]}"};
  load_inline(SCENE(BASE), sets2, 4, &s);
  assert_int_equal(s.spp, 5);
  assert_int_equal(s.max_depth, 2);
  assert_int_equal(s.num_materials, 2);
  assert_string_equal(s.material_names[1], "red");
  wl_scene_free(&s);

  /* lights[0] on a scene without lights creates the array; elevation/azimuth give the direction */
  const char *sets3[] = {
      "lights[0]={\"type\":\"sun\",\"elevation_deg\":30,\"azimuth_deg\":90,\"irradiance\":1}"};
  load_inline(SCENE(BASE), sets3, 1, &s);
  assert_int_equal(s.num_lights, 1);
  assert_int_equal(s.lights[0].type, WL_LIGHT_SUN);
  assert_vec3_near(s.lights[0].p0, 0, 0.5, sqrt(3) / 2, 1e-7);
  wl_scene_free(&s);
}

/* ---- defaults and materials */

static void test_scene_defaults(void **state) {
  /* the documented defaults of every optional key */
  (void)state;
  wl_scene s;
  load_inline(SCENE(CAM ",'film':{'width':8,'height':4}," MAT "," SHAPES), NULL, 0, &s);
  assert_int_equal(s.spp, 16);
  assert_string_equal(s.output, "");
  assert_string_equal(s.integrator, "pt");
  assert_int_equal(s.max_depth, 8);
  assert_int_equal(s.rr_depth, 3);
  assert_int_equal(s.seed, 0);
  assert_near(s.camera.up[1], 1, 0);
  for (int a = 0; a < 3; ++a) assert_near(s.background[a], 0, 0);
  assert_int_equal(s.num_lights, 0);
  assert_string_equal(s.path, "inline.json");
  wl_scene_free(&s);
}

static void test_scene_material_fields(void **state) {
  /* each material type fills its wl_material fields and leaves the rest 0 */
  (void)state;
  wl_scene s;
  load_inline(SCENE(CAM "," FILM ",'background':0.25,'materials':["
                    "{'name':'m','type':'lambert','albedo':[0.1,0.2,0.3]},"
                    "{'name':'b','type':'dielectric'},"
                    "{'name':'c','type':'cook_torrance','roughness':0.2,'distribution':'beckmann',"
                    "'transmission':false,'tint':[0.9,0.8,0.7],'ior_inside':1.5},"
                    "{'name':'d','type':'seed','ks':0.1,'kd':0.2,'kts':0.3,'ktd':0.4,"
                    "'phong_exponent':50,'albedo':[0.5,0.6,0.7]},"
                    "{'name':'e','type':'emitter','radiance':[1,2,3]}]," SHAPES),
              NULL, 0, &s);
  assert_near(s.background[1], 0.25, 0);
  const wl_material *m = s.materials;
  assert_int_equal(m[0].type, WL_MAT_LAMBERT);
  assert_vec3_near(m[0].albedo, 0.1, 0.2, 0.3, 1e-7);
  assert_true(is_zero(&m[0].spec, sizeof m[0].spec));
  assert_true(m[0].ior_in == 0 && m[0].flags == 0);
  assert_int_equal(m[1].type, WL_MAT_DIELECTRIC);
  assert_near(m[1].ior_in, 1.33, 1e-6);
  assert_near(m[1].ior_out, 1.0, 0);
  assert_int_equal(m[2].type, WL_MAT_COOK_TORRANCE);
  assert_int_equal(m[2].distribution, WL_MF_BECKMANN);
  assert_int_equal(m[2].flags, WL_MATF_REFLECT);
  assert_near(m[2].roughness, 0.2, 1e-7);
  assert_vec3_near(m[2].spec, 0.9, 0.8, 0.7, 1e-7);
  assert_near(m[2].ior_in, 1.5, 0);
  assert_int_equal(m[3].type, WL_MAT_SEED);
  assert_near(m[3].ks + m[3].kd + m[3].kts + m[3].ktd, 1.0, 1e-6);
  assert_near(m[3].phong_n, 50, 0);
  assert_vec3_near(m[3].albedo, 0.5, 0.6, 0.7, 1e-7);
  assert_int_equal(m[4].type, WL_MAT_EMITTER);
  assert_vec3_near(m[4].emission, 1, 2, 3, 0);
  wl_scene_free(&s);
}

/* ---- shapes */

static void test_scene_quad_normal_faces_front(void **state) {
  /* corners counter-clockwise seen from +z: normal +z; reversed: -z */
  (void)state;
  wl_scene s;
  load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':["
                    "{'type':'quad','material':'m','corners':[[0,0,0],[1,0,0],[1,1,0],[0,1,0]]},"
                    "{'type':'quad','material':'m','corners':[[0,1,1],[1,1,1],[1,0,1],[0,0,1]]}]"),
              NULL, 0, &s);
  assert_int_equal(s.num_tris, 4);
  assert_int_equal(s.num_verts, 8);
  for (size_t t = 0; t < 4; ++t) {
    double n[3], want = t < 2 ? 1.0 : -1.0;
    tri_normal(&s, t, n);
    assert_near(n[2], want, 1e-9);
    assert_vec3_near(s.nrm[s.tris[t].v1], 0, 0, want, 0);
  }
  wl_scene_free(&s);
}

static void test_scene_box_orientation(void **state) {
  /* 12 flat triangles on 24 vertices; outward by default, inward on request */
  (void)state;
  for (int inward = 0; inward < 2; ++inward) {
    const char *sets[] = {inward ? "shapes[0].inward=true" : "shapes[0].inward=false"};
    wl_scene s;
    load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'box','material':'m',"
                      "'min':[-1,-2,-3],'max':[1,2,3]}]"),
                sets, 1, &s);
    assert_int_equal(s.num_tris, 12);
    assert_int_equal(s.num_verts, 24);
    for (size_t t = 0; t < 12; ++t) {
      double n[3], c[3];
      tri_normal(&s, t, n);
      tri_centroid(&s, t, c);
      assert_true(inward ? dot3(n, c) < 0 : dot3(n, c) > 0);
      for (int k = 0; k < 3; ++k) {
        wl_u32 v = k == 0 ? s.tris[t].v0 : k == 1 ? s.tris[t].v1 : s.tris[t].v2;
        assert_vec3_near(s.nrm[v], n[0], n[1], n[2], 1e-9);
      }
    }
    assert_near(s.bounds_min[2], -3, 0);
    assert_near(s.bounds_max[1], 2, 0);
    wl_scene_free(&s);
  }
}

static void test_scene_sphere_icosphere(void **state) {
  /* 10*4^s+2 vertices, 20*4^s faces, on the sphere, radial normals, winding matches normals */
  (void)state;
  for (int sub = 0; sub <= 4; ++sub)
    for (int inward = 0; inward < 2; ++inward) {
      char s1[64], s2[64];
      snprintf(s1, sizeof s1, "shapes[0].subdivisions=%d", sub);
      snprintf(s2, sizeof s2, "shapes[0].inward=%s", inward ? "true" : "false");
      const char *sets[] = {s1, s2};
      wl_scene s;
      load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'sphere','material':'m',"
                        "'center':[1,2,3],'radius':2}]"),
                  sets, 2, &s);
      assert_int_equal(s.num_verts, 10 * (1u << (2 * sub)) + 2);
      assert_int_equal(s.num_tris, 20 * (1u << (2 * sub)));
      for (size_t v = 0; v < s.num_verts; ++v) {
        double d[3] = {s.pos[v].s[0] - 1.0, s.pos[v].s[1] - 2.0, s.pos[v].s[2] - 3.0};
        assert_near(sqrt(dot3(d, d)), 2.0, 1e-5);
        double n[3] = {s.nrm[v].s[0], s.nrm[v].s[1], s.nrm[v].s[2]};
        assert_near(dot3(n, d) / 2.0, inward ? -1.0 : 1.0, 1e-5);
      }
      for (size_t t = 0; t < s.num_tris; ++t) {
        double n[3], c[3];
        tri_normal(&s, t, n);
        tri_centroid(&s, t, c);
        c[0] -= 1, c[1] -= 2, c[2] -= 3;
        assert_true(inward ? dot3(n, c) < 0 : dot3(n, c) > 0);
      }
      wl_scene_free(&s);
    }
}

static void test_scene_triangles_flat_shared_degenerate(void **state) {
  /* without normals: 3 vertices per triangle, face normals; zero-area ones dropped, counted */
  (void)state;
  wl_scene s;
  load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'triangles','material':'m',"
                    "'vertices':[[0,0,0],[2,0,0],[0,2,0],[4,0,0]],"
                    "'indices':[[0,1,2],[0,1,3],[1,0,2]]}]"),
              NULL, 0, &s);
  assert_int_equal(s.num_tris, 2);
  assert_int_equal(s.num_degenerate, 1);
  assert_int_equal(s.num_verts, 6); /* the degenerate triangle's vertices are gone too */
  assert_vec3_near(s.nrm[s.tris[0].v0], 0, 0, 1, 0);
  assert_vec3_near(s.nrm[s.tris[1].v0], 0, 0, -1, 0);
  wl_scene_free(&s);

  load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'triangles','material':'m',"
                    "'vertices':[[0,0,0],[1,0,0],[0,1,0],[1,1,0]],"
                    "'normals':[[0,0,2],[0,0.6,0.8],[0,0,1],[0,0,1]],"
                    "'indices':[[0,1,2],[1,3,2]]}]"),
              NULL, 0, &s);
  assert_int_equal(s.num_verts, 4);
  assert_int_equal(s.tris[1].v0, 1);
  assert_vec3_near(s.nrm[0], 0, 0, 1, 0);
  assert_vec3_near(s.nrm[1], 0, 0.6, 0.8, 1e-7);
  wl_scene_free(&s);
}

/* Reference height field of a grid, as docs/scenes.md states it. */
typedef struct {
  double a, lambda, dir_deg, phase;
} ref_wave;
static double ref_height(const ref_wave *w, int n, double y0, double x, double z) {
  double h = y0;
  for (int i = 0; i < n; ++i) {
    double d = w[i].dir_deg * PI / 180, k = 2 * PI / w[i].lambda;
    h += w[i].a * sin(k * (cos(d) * x + sin(d) * z) + w[i].phase);
  }
  return h;
}

static void test_scene_grid_normals_match_finite_differences(void **state) {
  /* positions follow the sum of sines; normals = normalize(-dh/dx, 1, -dh/dz) by differences */
  (void)state;
  const ref_wave w[3] = {{0.05, 0.7, 20, 0.3}, {0.03, 0.37, 100, 1.0}, {0.02, 1.3, -75, 2.0}};
  wl_scene s;
  load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'grid','material':'m',"
                    "'resolution':[41,23],'min':[-1,-0.5],'max':[1.5,0.75],'y':0.2,'waves':["
                    "{'amplitude':0.05,'wavelength':0.7,'direction_deg':20,'phase':0.3},"
                    "{'amplitude':0.03,'wavelength':0.37,'direction_deg':100,'phase':1.0},"
                    "{'amplitude':0.02,'wavelength':1.3,'direction_deg':-75,'phase':2.0}]}]"),
              NULL, 0, &s);
  assert_int_equal(s.num_verts, 41 * 23);
  assert_int_equal(s.num_tris, 2 * 40 * 22);
  const double hstep = 1e-5;
  for (size_t j = 0; j < 23; ++j)
    for (size_t i = 0; i < 41; ++i) {
      size_t v = j * 41 + i;
      double x = -1 + 2.5 * (double)i / 40.0, z = -0.5 + 1.25 * (double)j / 22.0;
      assert_true(s.pos[v].s[0] == (float)x && s.pos[v].s[2] == (float)z);
      assert_near(s.pos[v].s[1], ref_height(w, 3, 0.2, x, z), 1e-6);
      double hx = (ref_height(w, 3, 0.2, x + hstep, z) - ref_height(w, 3, 0.2, x - hstep, z)) /
                  (2 * hstep);
      double hz = (ref_height(w, 3, 0.2, x, z + hstep) - ref_height(w, 3, 0.2, x, z - hstep)) /
                  (2 * hstep);
      double l = sqrt(hx * hx + 1 + hz * hz);
      assert_vec3_near(s.nrm[v], -hx / l, 1 / l, -hz / l, NRM_EPS);
    }
  for (size_t t = 0; t < s.num_tris; ++t) {
    double n[3];
    tri_normal(&s, t, n);
    assert_true(n[1] > 0); /* front side up */
  }
  wl_scene_free(&s);
}

/* ---- meshes */

static void test_scene_mesh_obj_relative_and_transformed(void **state) {
  /* tet.obj next to mesh_tet.json: 4 shared vertices, scaled by 2 then moved by (1,2,3) */
  (void)state;
  wl_scene s;
  load_file("tests/scenes/mesh_tet.json", NULL, 0, &s);
  assert_int_equal(s.num_verts, 4);
  assert_int_equal(s.num_tris, 4);
  const double want[4][3] = {{1, 2, 3}, {3, 2, 3}, {1, 4, 3}, {1, 2, 5}};
  for (int k = 0; k < 4; ++k) {
    int found = 0;
    for (size_t v = 0; v < 4; ++v)
      found |= fabs(s.pos[v].s[0] - want[k][0]) < POS_EPS &&
               fabs(s.pos[v].s[1] - want[k][1]) < POS_EPS &&
               fabs(s.pos[v].s[2] - want[k][2]) < POS_EPS;
    if (!found) fail_msg("vertex %d (%g,%g,%g) missing", k, want[k][0], want[k][1], want[k][2]);
  }
  for (size_t t = 0; t < 4; ++t) { /* outward winding kept */
    double n[3], c[3];
    tri_normal(&s, t, n);
    tri_centroid(&s, t, c);
    double d[3] = {c[0] - 1.5, c[1] - 2.5, c[2] - 3.5}; /* from the tet's centroid */
    assert_true(dot3(n, d) > 0);
  }
  wl_scene_free(&s);
}

static void test_scene_mesh_normals_inverse_transpose(void **state) {
  /* a non-uniform scale maps normals by the inverse transpose: n' ~ (nx/2, ny, nz) */
  (void)state;
  wl_scene a, b;
  const char *src = SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'mesh','material':'m',"
                                              "'file':'tet.obj'}]");
  load_inline(src, NULL, 0, &a);
  const char *sets[] = {"shapes[0].scale=[2,1,1]"};
  load_inline(src, sets, 1, &b);
  assert_int_equal(a.num_verts, b.num_verts);
  for (size_t v = 0; v < a.num_verts; ++v) {
    assert_near(b.pos[v].s[0], 2 * a.pos[v].s[0], POS_EPS);
    double n[3] = {a.nrm[v].s[0] / 2, a.nrm[v].s[1], a.nrm[v].s[2]};
    double l = sqrt(dot3(n, n));
    assert_vec3_near(b.nrm[v], n[0] / l, n[1] / l, n[2] / l, 1e-6);
  }
  wl_scene_free(&a);
  wl_scene_free(&b);
}

static void test_scene_mesh_ply_rotation(void **state) {
  /* quad.ply keeps its file normals; rotate_deg [90,0,0] maps +z to -y and (0,1,0) to (0,0,1);
   * a mirror (negative scale) flips the winding so front stays with the normal */
  (void)state;
  wl_scene s;
  load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'mesh','material':'m',"
                    "'file':'quad.ply','rotate_deg':[90,0,0],'translate':[0,0,-1]}]"),
              NULL, 0, &s);
  assert_int_equal(s.num_verts, 4);
  assert_int_equal(s.num_tris, 2);
  for (size_t v = 0; v < 4; ++v) {
    assert_vec3_near(s.nrm[v], 0, -1, 0, 1e-6);
    assert_near(s.pos[v].s[1], 0, POS_EPS);
  }
  assert_vec3_near(s.pos[3], 0, 0, 0, POS_EPS); /* file (0,1,0) -> rotated (0,0,1) -> moved */
  assert_vec3_near(s.pos[2], 1, 0, 0, POS_EPS);
  for (size_t t = 0; t < 2; ++t) {
    double n[3];
    tri_normal(&s, t, n);
    assert_near(n[1], -1, 1e-6);
  }
  wl_scene_free(&s);

  load_inline(SCENE(CAM "," FILM "," MAT ",'shapes':[{'type':'mesh','material':'m',"
                    "'file':'quad.ply','scale':[1,1,-1]}]"),
              NULL, 0, &s);
  for (size_t t = 0; t < 2; ++t) {
    double n[3];
    tri_normal(&s, t, n);
    assert_near(n[2], -1, 1e-6);
    assert_vec3_near(s.nrm[s.tris[t].v0], 0, 0, -1, 1e-6);
  }
  wl_scene_free(&s);
}

/* ---- lights */

static void test_scene_mesh_bad_normals_repaired(void **state) {
  /* mesh_bad_normals.ply: a unit quad facing +z whose vertex 0 has a zero normal and vertex 1
   * a NaN one: both are replaced by the faces' geometric normal (0,0,1) and counted; the two
   * good file normals are kept */
  (void)state;
  wl_scene s;
  load_inline(MESH_SCENE("mesh_bad_normals.ply"), NULL, 0, &s);
  assert_int_equal(s.num_tris, 2);
  assert_int_equal(s.num_verts, 4);
  assert_int_equal(s.num_normals_repaired, 2);
  assert_int_equal(s.num_degenerate, 0);
  for (size_t v = 0; v < 4; ++v) assert_vec3_near(s.nrm[v], 0, 0, 1, NRM_EPS);
  wl_scene_free(&s);
  load_inline(MESH_SCENE("quad.ply"), NULL, 0, &s); /* good normals: nothing repaired */
  assert_int_equal(s.num_normals_repaired, 0);
  wl_scene_free(&s);
}

static void test_scene_mesh_degenerate_faces_dropped(void **state) {
  /* mesh_degenerate_faces.ply: one good triangle, one on 3 collinear points and one with a
   * repeated index: the two zero-area faces are dropped and counted, their unused vertices
   * removed, and the good triangle keeps its unit +z normals */
  (void)state;
  wl_scene s;
  load_inline(MESH_SCENE("mesh_degenerate_faces.ply"), NULL, 0, &s);
  assert_int_equal(s.num_tris, 1);
  assert_int_equal(s.num_degenerate, 2);
  assert_int_equal(s.num_verts, 3);
  double n[3];
  tri_normal(&s, 0, n);
  assert_near(n[2], 1, 1e-9);
  for (size_t v = 0; v < 3; ++v) assert_vec3_near(s.nrm[v], 0, 0, 1, NRM_EPS);
  wl_scene_free(&s);
}

static void test_scene_mesh_assimp_hang_refused(void **state) {
  /* the fuzzer's two inputs on which Assimp 5.2's PLY parser loops forever (the files of
   * tests/fuzz/regressions/mesh_*_assimp_hang.bin without their format byte; the second is
   * named .gltf, and Assimp falls back to its PLY reader for its "ply" start) are refused by
   * the header pre-check, each in well under the 20 s alarm */
  (void)state;
  static const char *const cases[][2] = {
      {MESH_SCENE("bad_mesh_assimp_hang.ply"),
       "'tests/scenes/bad_mesh_assimp_hang.ply': PLY header line 8: expected 'property <type> "
       "<name>'"},
      {MESH_SCENE("bad_mesh_ply_as_gltf.gltf"),
       "'tests/scenes/bad_mesh_ply_as_gltf.gltf': not a PLY file (the first line is not 'ply')"},
  };
  for (int k = 0; k < 2; ++k) {
    alarm(20); /* a hang kills the binary: a failure, not a stuck CI */
    wl_scene s;
    char err[512] = "";
    int rc = wl_scene_load_string(json(cases[k][0]), "inline.json", "tests/scenes", NULL, 0, &s,
                                  err, sizeof err);
    alarm(0);
    assert_int_equal(rc, WL_ERR_SCENE);
    if (!strstr(err, cases[k][1])) fail_msg("case %d: message: %s", k, err);
    assert_true(is_zero(&s, sizeof s));
  }
}

static void test_scene_light_power(void **state) {
  /* area: mean(L) pi A; sun: radiance = E / (2 pi (1 - cos r)), power = mean(E) pi R^2 with
   * R = half the bounds diagonal; point: 4 pi mean(I); area lights first, then the array */
  (void)state;
  wl_scene s;
  load_file("scenes/pool.json", NULL, 0, &s);
  double total = 0;
  for (size_t l = 0; l < s.num_lights; ++l) {
    const wl_light *L = &s.lights[l];
    assert_int_equal(L->type, WL_LIGHT_AREA);
    assert_int_equal(L->prim, s.num_tris - 2 + l);
    assert_near(L->n_area.s[3], 0.18, 1e-6);
    assert_vec3_near(L->n_area, 0, -1, 0, 0);
    assert_vec3_near(L->radiance, 40, 40, 40, 0);
    assert_near(L->power, 40 * PI * 0.18, 40 * PI * 0.18 * POWER_REL);
    total += L->power;
  }
  assert_near(total, 40 * PI * 0.36, 40 * PI * 0.36 * POWER_REL);
  wl_scene_free(&s);

  load_inline(SCENE(CAM "," FILM ",'materials':[{'name':'m','type':'lambert','albedo':[1,1,1]},"
                    "{'name':'e','type':'emitter','radiance':[3,6,9]},"
                    "{'name':'off','type':'emitter','radiance':0}],'shapes':["
                    "{'type':'box','material':'m','min':[-1,-2,-2],'max':[1,2,2]},"
                    "{'type':'quad','material':'off','corners':[[0,0,0],[1,0,0],[1,1,0],[0,1,0]]},"
                    "{'type':'quad','material':'e','corners':[[0,0,0],[2,0,0],[2,2,0],[0,2,0]]}],"
                    "'lights':[{'type':'sun','direction':[0,2,0],'irradiance':[1,2,3],"
                    "'angular_radius_deg':0.5},"
                    "{'type':'sun','elevation_deg':90,'irradiance':4,'angular_radius_deg':0},"
                    "{'type':'point','position':[0,1,0],'intensity':[2,4,6]}]"),
              NULL, 0, &s);
  assert_int_equal(s.num_lights, 2 + 3); /* the zero-radiance quad adds none */
  assert_int_equal(s.lights[0].type, WL_LIGHT_AREA);
  assert_int_equal(s.lights[0].prim, 14);
  assert_near(s.lights[0].power, 6 * PI * 2, 6 * PI * 2 * POWER_REL);
  const double R = 0.5 * sqrt(3 * 3 + 4 * 4 + 4 * 4), r = 0.5 * PI / 180; /* x in [-1,2] */
  const double omega = 2 * PI * (1 - cos(r));
  const wl_light *sun = &s.lights[2];
  assert_int_equal(sun->type, WL_LIGHT_SUN);
  assert_vec3_near(sun->p0, 0, 1, 0, 0);
  assert_near(sun->p0.s[3], cos(r), 1e-7);
  assert_near(sun->n_area.s[3], omega, omega * POWER_REL);
  assert_near(sun->radiance.s[2], 3 / omega, 3 / omega * POWER_REL);
  assert_near(sun->power, 2 * PI * R * R, 2 * PI * R * R * POWER_REL);
  const wl_light *delta = &s.lights[3];
  assert_vec3_near(delta->p0, 0, 1, 0, 1e-7);
  assert_near(delta->p0.s[3], 1, 0);
  assert_near(delta->n_area.s[3], 0, 0);
  assert_vec3_near(delta->radiance, 4, 4, 4, 0); /* delta sun: radiance holds irradiance */
  const wl_light *pt = &s.lights[4];
  assert_int_equal(pt->type, WL_LIGHT_POINT);
  assert_vec3_near(pt->p0, 0, 1, 0, 0);
  assert_near(pt->power, 4 * PI * 4, 4 * PI * 4 * POWER_REL);
  wl_scene_free(&s);
}

/* ---- colours and warnings */

static void test_scene_colors_scalar_or_rgb(void **state) {
  /* every colour field takes one number for grey: the scalar loads as the array [v,v,v] */
  (void)state;
  static const char *const mats[][2] = {
      {"{'name':'x','type':'lambert','albedo':0.5}",
       "{'name':'x','type':'lambert','albedo':[0.5,0.5,0.5]}"},
      {"{'name':'x','type':'dielectric','tint':0.9}",
       "{'name':'x','type':'dielectric','tint':[0.9,0.9,0.9]}"},
      {"{'name':'x','type':'cook_torrance','roughness':0.3,'tint':0.8}",
       "{'name':'x','type':'cook_torrance','roughness':0.3,'tint':[0.8,0.8,0.8]}"},
      {"{'name':'x','type':'seed','kd':0.5,'albedo':0.25,'tint':0.75}",
       "{'name':'x','type':'seed','kd':0.5,'albedo':[0.25,0.25,0.25],'tint':[0.75,0.75,0.75]}"},
      {"{'name':'x','type':'emitter','radiance':40}",
       "{'name':'x','type':'emitter','radiance':[40,40,40]}"},
      {"{'name':'x','type':'lambert','albedo':{'texture':'tiles','tile':0.1,'color':0.2,"
       "'color_b':0.7,'grout_color':0.1}}",
       "{'name':'x','type':'lambert','albedo':{'texture':'tiles','tile':0.1,"
       "'color':[0.2,0.2,0.2],'color_b':[0.7,0.7,0.7],'grout_color':[0.1,0.1,0.1]}}"},
  };
  for (size_t i = 0; i < sizeof mats / sizeof mats[0]; ++i) {
    char a[1024], b[1024];
    wl_scene sa, sb;
    snprintf(a, sizeof a, "{" CAM "," FILM ",'materials':[%s],'shapes':[{'type':'triangles',"
             "'material':'x','vertices':[[0,0,0],[1,0,0],[0,1,0]],'indices':[[0,1,2]]}]}",
             mats[i][0]);
    snprintf(b, sizeof b, "{" CAM "," FILM ",'materials':[%s],'shapes':[{'type':'triangles',"
             "'material':'x','vertices':[[0,0,0],[1,0,0],[0,1,0]],'indices':[[0,1,2]]}]}",
             mats[i][1]);
    load_inline(a, NULL, 0, &sa);
    load_inline(b, NULL, 0, &sb);
    assert_int_equal(sa.num_materials, sb.num_materials);
    if (memcmp(sa.materials, sb.materials, sa.num_materials * sizeof *sa.materials))
      fail_msg("case %zu: the scalar colour loads differently from its array", i);
    assert_int_equal(sa.num_textures, sb.num_textures);
    if (sa.num_textures && memcmp(sa.textures, sb.textures, sa.num_textures * sizeof *sa.textures))
      fail_msg("case %zu: the scalar texture colour loads differently from its array", i);
    wl_scene_free(&sa);
    wl_scene_free(&sb);
  }
}

#define LIGHT_QUAD                                                                           \
  "{'type':'quad','material':'l','corners':[[0,2,0],[1,2,0],[1,2,1],[0,2,1]]}"
#define MATS_L                                                                               \
  "'materials':[{'name':'m','type':'lambert','albedo':0.5},"                                 \
  "{'name':'l','type':'emitter','radiance':10}]"

/* Loads src (inline) with strict; returns the code, the message in err. */
static int load_strict(const char *src, char *err, size_t n, wl_scene *s) {
  wl_scene_load_opts o = {.strict = 1};
  return wl_scene_load_string_ex(json(src), "inline.json", "tests/scenes", &o, s, err, n);
}

static void test_scene_warns_no_light(void **state) {
  /* no emitter, no lights entry, black background: one warning, an error with strict; a
     light quad, a lit background or a sun each silence it */
  (void)state;
  wl_scene s;
  char err[512];
  load_inline(SCENE(BASE), NULL, 0, &s);
  assert_int_equal(s.num_warnings, 1);
  assert_non_null(s.warnings);
  assert_non_null(strstr(s.warnings, "inline.json: no light: "));
  assert_non_null(strstr(s.warnings, "the image will be black\n"));
  wl_scene_free(&s);
  assert_int_equal(load_strict(SCENE(BASE), err, sizeof err, &s), WL_ERR_SCENE);
  assert_non_null(strstr(err, "inline.json: no light: "));
  assert_non_null(strstr(err, "--strict"));
  assert_true(is_zero(&s, sizeof s));
  static const char *const lit[] = {
      SCENE(CAM "," FILM "," MATS_L ",'shapes':[" TRI "," LIGHT_QUAD "]"),
      SCENE(BASE ",'background':0.1"),
      SCENE(BASE ",'lights':[{'type':'sun','direction':[0,-1,0],'irradiance':1}]"),
  };
  for (size_t i = 0; i < sizeof lit / sizeof lit[0]; ++i) {
    assert_int_equal(load_strict(lit[i], err, sizeof err, &s), 0);
    assert_int_equal(s.num_warnings, 0);
    assert_null(s.warnings);
    wl_scene_free(&s);
  }
}

static void test_scene_warns_degenerate_emitter(void **state) {
  /* the only emitter is a zero-area triangle: it is dropped (counted), and the scene left
     without light says so: two warnings naming why; strict refuses it with the first */
  (void)state;
  const char *src = SCENE(CAM "," FILM "," MATS_L ",'shapes':[" TRI ",{'type':'triangles',"
                                "'material':'l','vertices':[[0,2,0],[1,2,0],[2,2,0]],"
                                "'indices':[[0,1,2]]}]");
  wl_scene s;
  char err[512];
  load_inline(src, NULL, 0, &s);
  assert_int_equal(s.num_degenerate, 1);
  assert_int_equal(s.num_lights, 0);
  assert_int_equal(s.num_warnings, 2);
  assert_non_null(strstr(s.warnings, "inline.json: shapes: 1 triangle dropped (zero area or not "
                                     "finite), all of them emitting\n"));
  assert_non_null(strstr(s.warnings, "no light left: every emitting triangle was degenerate"));
  wl_scene_free(&s);
  assert_int_equal(load_strict(src, err, sizeof err, &s), WL_ERR_SCENE);
  assert_non_null(strstr(err, "1 triangle dropped"));
}

static void test_scene_warns_mesh_repairs(void **state) {
  /* repaired normals and dropped faces of a mesh are warnings too (strict: errors) */
  (void)state;
  wl_scene s;
  char err[512];
  load_inline(MESH_SCENE("mesh_bad_normals.ply"), NULL, 0, &s);
  assert_non_null(strstr(s.warnings, "shapes: 2 mesh vertex normals were zero or not finite"));
  wl_scene_free(&s);
  load_inline(MESH_SCENE("mesh_degenerate_faces.ply"), NULL, 0, &s);
  assert_non_null(strstr(s.warnings, "shapes: 2 triangles dropped (zero area or not finite)\n"));
  wl_scene_free(&s);
  assert_int_equal(load_strict(MESH_SCENE("mesh_bad_normals.ply"), err, sizeof err, &s),
                   WL_ERR_SCENE);
  assert_non_null(strstr(err, "normals were zero"));
}

/* ---- group scene_cl: kernel builds of a scene's ocean */

/* Reads a whole file into a static buffer ("" when missing). */
static const char *slurp(const char *path) {
  static char buf[1 << 16];
  buf[0] = 0;
  FILE *f = fopen(path, "rb");
  if (!f) return buf;
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  buf[n] = 0;
  fclose(f);
  return buf;
}

static void test_scene_ocean_build_quiet(void **state) {
  /* Baking the pool's clFFT plans (cold kernel cache, so PoCL's clang runs and warns about
     clFFT's generated code) writes nothing to stderr; the compiler's "N warnings generated."
     is in the build log instead, so the test cannot pass because nothing was compiled. */
  wl_cl *cl = wl_test_cl(state);
  const char *sets[] = {"shapes[water].resolution=64", "shapes[water].size=4.0625"};
  wl_scene s;
  load_file("scenes/pool.json", sets, 2, &s);
  assert_int_equal(s.num_oceans, 1);
  const char *path = TMP_DIR "/ocean_build_stderr.txt";
  fflush(stderr);
  int saved = dup(2);
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  assert_true(saved >= 0 && dup2(fileno(f), 2) >= 0);
  wl_ocean *o = NULL;
  cl_int err = wl_ocean_create(cl, &s.oceans[0].desc, &o);
  fflush(stderr);
  dup2(saved, 2);
  close(saved);
  fclose(f);
  assert_int_equal(err, CL_SUCCESS);
  wl_ocean_destroy(o);
  wl_scene_free(&s);
  const char *said = slurp(path);
  if (*said) fail_msg("the ocean's kernel builds printed to stderr:\n%s", said);
  assert_non_null(strstr(wl_cl_build_log(cl), "warning"));
  assert_non_null(strstr(wl_cl_build_log(cl), "== clfft_plan"));
}

static int setup_cold_cl(void **state) {
  setenv("POCL_KERNEL_CACHE", "0", 1); /* every build compiles, so the compiler speaks */
  return wl_test_cl_setup(state);
}

int main(void) {
  mkdir("build", 0777); /* TMP_DIR exists under make's default BUILD, not always otherwise */
  mkdir(TMP_DIR, 0777);
  static const struct CMUnitTest fixed[] = {
      cmocka_unit_test(test_scene_rejects_oversized_file),
      cmocka_unit_test(test_scene_rejects_nul_byte),
      cmocka_unit_test(test_scene_pool_counts),
      cmocka_unit_test(test_scene_pool_grid_lattice_exact),
      cmocka_unit_test(test_scene_pool_walls_face_inward),
      cmocka_unit_test(test_scene_tiny_and_furnaces_load),
      cmocka_unit_test(test_scene_set_overrides),
      cmocka_unit_test(test_scene_defaults),
      cmocka_unit_test(test_scene_material_fields),
      cmocka_unit_test(test_scene_quad_normal_faces_front),
      cmocka_unit_test(test_scene_box_orientation),
      cmocka_unit_test(test_scene_sphere_icosphere),
      cmocka_unit_test(test_scene_triangles_flat_shared_degenerate),
      cmocka_unit_test(test_scene_grid_normals_match_finite_differences),
      cmocka_unit_test(test_scene_mesh_obj_relative_and_transformed),
      cmocka_unit_test(test_scene_mesh_normals_inverse_transpose),
      cmocka_unit_test(test_scene_mesh_ply_rotation),
      cmocka_unit_test(test_scene_mesh_bad_normals_repaired),
      cmocka_unit_test(test_scene_mesh_degenerate_faces_dropped),
      cmocka_unit_test(test_scene_mesh_assimp_hang_refused),
      cmocka_unit_test(test_scene_light_power),
      cmocka_unit_test(test_scene_colors_scalar_or_rgb),
      cmocka_unit_test(test_scene_warns_no_light),
      cmocka_unit_test(test_scene_warns_degenerate_emitter),
      cmocka_unit_test(test_scene_warns_mesh_repairs),
  };
  enum { NUM_FIXED = sizeof fixed / sizeof fixed[0] };
  static char names[NUM_BAD][48];
  struct CMUnitTest tests[NUM_BAD + NUM_FIXED];
  for (size_t i = 0; i < NUM_BAD; ++i) { /* one named test per hostile case */
    snprintf(names[i], sizeof names[i], "test_scene_rejects_case_%02zu", i);
    tests[i] = (struct CMUnitTest){names[i], test_scene_rejects, NULL, NULL, (void *)&bad_cases[i]};
  }
  for (size_t i = 0; i < NUM_FIXED; ++i) tests[NUM_BAD + i] = fixed[i];
  int failed = cmocka_run_group_tests_name("scene", tests, NULL, NULL);
  static const struct CMUnitTest cl_tests[] = {
      cmocka_unit_test(test_scene_ocean_build_quiet),
  };
  return failed + cmocka_run_group_tests_name("scene_cl", cl_tests, setup_cold_cl,
                                              wl_test_cl_teardown);
}
