/* test_uv.c: the texture coordinates of every shape type (host/shapes.c, host/mesh_import.c,
 * host/scene_ocean.c; the conventions of docs/scenes.md "Texture coordinates per shape")
 * against their definitions computed here in double from the vertex positions:
 *  - quad: metres along the edges 0->1 (u) and 0->3 (v) from corner 0, on a planar quad that
 *    is neither axis-aligned nor rectangular;
 *  - box: metres along the face's two axes from min, (e_{a+1}, e_{a+2}) (cyclic) for the face
 *    of normal axis a, outward and inward;
 *  - sphere: (longitude / 2 pi + 0.5, latitude from the south pole / pi), longitude
 *    atan2(z, x) of the unit offset, outward and inward;
 *  - grid and ocean: the vertex's world (x, z) (the ocean's at rest: the loader's flat lattice);
 *  - triangles: (0, 0);
 *  - mesh: the file's first UV channel (an OBJ with vt written here), matched by position.
 * The vertices are float; the tolerance is a few float ulps of the coordinates involved.
 * Then two renders: a textured emitter (tiles, checker, scale (1, 0.5)) on a quad and on a
 * box's face seen head-on; every pixel whose footprint (with a one-pixel margin for the ray
 * cone filter) lies inside one tile reads exactly that tile's colour, computed from the hit
 * point's coordinates in double. A flipped or swapped axis changes the checker's parity. */
#define _POSIX_C_SOURCE 200809L
#include "cl_fixture.h"
#include "kernel_run.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "scene.h"

#define PI 3.14159265358979323846
#define ULP_TOL(x) (8.0 * FLT_EPSILON * (1.0 + fabs(x))) /* float storage of position and uv */

static void load(const char *json, wl_scene *sc) {
  char err[1024];
  int rc = wl_scene_load_string(json, "uv.json", "/tmp", NULL, 0, sc, err, sizeof err);
  if (rc) print_error("scene: %s\n", err);
  assert_int_equal(rc, 0);
  assert_non_null(sc->uv);
}

/* A scene around one shape (JSON text of it). */
static char *scene_of(const char *shape) {
  sbuf b = sb_new();
  sb_printf(&b, "{\"camera\":{\"position\":[0,0,5],\"look_at\":[0,0,0],\"fov_deg\":40},"
                "\"film\":{\"width\":8,\"height\":8,\"spp\":1},"
                "\"materials\":[{\"name\":\"m\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}],"
                "\"shapes\":[%s]}", shape);
  return b.s;
}

static void check_uv(const wl_scene *sc, size_t v, double eu, double ev, const char *what) {
  double u = sc->uv[v].s[0], w = sc->uv[v].s[1];
  if (!(fabs(u - eu) <= ULP_TOL(eu) && fabs(w - ev) <= ULP_TOL(ev))) {
    print_error("%s vertex %zu at (%g, %g, %g): uv (%.9g, %.9g), expected (%.9g, %.9g)\n", what,
                v, sc->pos[v].s[0], sc->pos[v].s[1], sc->pos[v].s[2], u, w, eu, ev);
    fail();
  }
}

static void test_uv_quad_edges_from_corner_0(void **state) {
  (void)state;
  /* planar (z = x/2), not a rectangle: edge 0->1 and edge 0->3 are not orthogonal */
  const double q[4][3] = {{0, 0, 0}, {2, 0, 1}, {2.5, 2, 1.25}, {0.3, 2, 0.15}};
  char shape[512];
  snprintf(shape, sizeof shape,
           "{\"type\":\"quad\",\"material\":\"m\",\"corners\":[[%g,%g,%g],[%g,%g,%g],[%g,%g,%g],"
           "[%g,%g,%g]]}", q[0][0], q[0][1], q[0][2], q[1][0], q[1][1], q[1][2], q[2][0], q[2][1],
           q[2][2], q[3][0], q[3][1], q[3][2]);
  char *json = scene_of(shape);
  wl_scene sc;
  load(json, &sc);
  assert_int_equal(sc.num_verts, 4);
  double eu[3], ew[3], lu = 0, lw = 0;
  for (int i = 0; i < 3; ++i) eu[i] = q[1][i] - q[0][i], ew[i] = q[3][i] - q[0][i];
  for (int i = 0; i < 3; ++i) lu += eu[i] * eu[i], lw += ew[i] * ew[i];
  for (int k = 0; k < 4; ++k) {
    double u = 0, v = 0;
    for (int i = 0; i < 3; ++i)
      u += (q[k][i] - q[0][i]) * eu[i] / sqrt(lu), v += (q[k][i] - q[0][i]) * ew[i] / sqrt(lw);
    assert_true(fabs(sc.pos[k].s[0] - q[k][0]) < 1e-6); /* vertex k is corner k */
    check_uv(&sc, k, u, v, "quad");
  }
  print_message("quad: corner uvs (%.4f, %.4f) (%.4f, %.4f) (%.4f, %.4f) (%.4f, %.4f)\n",
                sc.uv[0].s[0], sc.uv[0].s[1], sc.uv[1].s[0], sc.uv[1].s[1], sc.uv[2].s[0],
                sc.uv[2].s[1], sc.uv[3].s[0], sc.uv[3].s[1]);
  wl_scene_free(&sc);
  free(json);
}

static void test_uv_box_faces_from_min(void **state) {
  (void)state;
  for (int inward = 0; inward < 2; ++inward) {
    const double lo[3] = {-0.5, 1, 2}, hi[3] = {1.5, 1.75, 5};
    char shape[256];
    snprintf(shape, sizeof shape,
             "{\"type\":\"box\",\"material\":\"m\",\"min\":[%g,%g,%g],\"max\":[%g,%g,%g],"
             "\"inward\":%s}", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], inward ? "true" : "false");
    char *json = scene_of(shape);
    wl_scene sc;
    load(json, &sc);
    assert_int_equal(sc.num_verts, 24);
    int faces[3][2] = {{0, 0}, {0, 0}, {0, 0}};
    for (size_t v = 0; v < sc.num_verts; ++v) {
      int a = -1;
      for (int i = 0; i < 3; ++i)
        if (fabs(sc.nrm[v].s[i]) > 0.5) a = i;
      assert_true(a >= 0);
      /* the face: on the max side when the outward normal is +e_a */
      int side = (sc.nrm[v].s[a] > 0) != inward;
      assert_true(fabs(sc.pos[v].s[a] - (side ? hi[a] : lo[a])) < 1e-6);
      ++faces[a][side];
      int u = (a + 1) % 3, w = (a + 2) % 3;
      check_uv(&sc, v, sc.pos[v].s[u] - lo[u], sc.pos[v].s[w] - lo[w], "box");
    }
    for (int a = 0; a < 3; ++a) assert_true(faces[a][0] == 4 && faces[a][1] == 4);
    wl_scene_free(&sc);
    free(json);
  }
}

static void test_uv_sphere_longitude_latitude(void **state) {
  (void)state;
  for (int inward = 0; inward < 2; ++inward) {
    const double c[3] = {0.25, -1, 3}, r = 1.5;
    char shape[256];
    snprintf(shape, sizeof shape,
             "{\"type\":\"sphere\",\"material\":\"m\",\"center\":[%g,%g,%g],\"radius\":%g,"
             "\"subdivisions\":3,\"inward\":%s}", c[0], c[1], c[2], r, inward ? "true" : "false");
    char *json = scene_of(shape);
    wl_scene sc;
    load(json, &sc);
    assert_int_equal(sc.num_verts, 10 * 64 + 2);
    double umin = 1, umax = 0, vmin = 1, vmax = 0;
    for (size_t v = 0; v < sc.num_verts; ++v) {
      double d[3], l = 0;
      for (int i = 0; i < 3; ++i) d[i] = sc.pos[v].s[i] - c[i], l += d[i] * d[i];
      l = sqrt(l);
      for (int i = 0; i < 3; ++i) d[i] /= l;
      double eu = 0.5 + atan2(d[2], d[0]) / (2 * PI), ev = acos(fmax(-1, fmin(1, -d[1]))) / PI;
      /* float positions move the angles by ~ulp(|c| + r) / r; at the poles the longitude is
       * undefined (either value is right) */
      double tol = 8 * FLT_EPSILON * (fabs(c[0]) + fabs(c[1]) + fabs(c[2]) + r) / r;
      double uu = sc.uv[v].s[0], vv = sc.uv[v].s[1], rho = hypot(d[0], d[2]);
      int pole = rho < 1e-6;
      double du = fabs(uu - eu);
      du = fmin(du, fabs(du - 1)); /* the seam: u = 0 and u = 1 are the same meridian */
      if (!((pole || du <= tol / fmax(rho, 1e-3)) && fabs(vv - ev) <= tol * 2)) {
        print_error("sphere vertex %zu: uv (%.9g, %.9g), expected (%.9g, %.9g)\n", v, uu, vv, eu,
                    ev);
        fail();
      }
      umin = fmin(umin, uu), umax = fmax(umax, uu), vmin = fmin(vmin, vv), vmax = fmax(vmax, vv);
    }
    /* the poles at v = 0 (south, -y) and 1, u spanning the longitudes */
    assert_true(vmin < 1e-6 && vmax > 1 - 1e-6 && umin < 0.02 && umax > 0.98);
    wl_scene_free(&sc);
    free(json);
  }
}

static void test_uv_grid_ocean_triangles_are_world_xz_or_zero(void **state) {
  (void)state;
  const char *shapes[3] = {
      "{\"type\":\"grid\",\"material\":\"m\",\"resolution\":[5,4],\"min\":[-1.5,2],"
      "\"max\":[2.5,3.2],\"y\":0.5,\"waves\":[{\"amplitude\":0.1,\"wavelength\":1.3,"
      "\"direction_deg\":30}]}",
      "{\"type\":\"ocean\",\"material\":\"m\",\"resolution\":16,\"size\":4,\"rms_height\":0.1,"
      "\"origin\":[-2,-1],\"extent\":[-2,-1,1,2],\"y\":0.25}",
      "{\"type\":\"triangles\",\"material\":\"m\",\"vertices\":[[0,0,0],[1,0,0],[0,1,0],[1,1,1]],"
      "\"indices\":[[0,1,2],[1,3,2]]}"};
  const char *names[3] = {"grid", "ocean", "triangles"};
  for (int s = 0; s < 3; ++s) {
    char *json = scene_of(shapes[s]);
    wl_scene sc;
    load(json, &sc);
    assert_true(sc.num_verts >= 4);
    for (size_t v = 0; v < sc.num_verts; ++v) {
      if (s < 2) check_uv(&sc, v, sc.pos[v].s[0], sc.pos[v].s[2], names[s]);
      else check_uv(&sc, v, 0, 0, names[s]);
    }
    print_message("%s: %zu vertices checked\n", names[s], sc.num_verts);
    wl_scene_free(&sc);
    free(json);
  }
}

static void test_uv_mesh_first_channel(void **state) {
  (void)state;
  char dir[] = "/tmp/wl_uv_XXXXXX", path[64];
  assert_non_null(mkdtemp(dir));
  snprintf(path, sizeof path, "%s/uv.obj", dir);
  /* 4 vertices with their own uv (vt), two faces; uv not derivable from position */
  const double p[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.5}};
  const double t[4][2] = {{0.125, 0.75}, {0.875, 0.25}, {0.5, 0.0625}, {0.3125, 1.5}};
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  for (int i = 0; i < 4; ++i) fprintf(f, "v %g %g %g\n", p[i][0], p[i][1], p[i][2]);
  for (int i = 0; i < 4; ++i) fprintf(f, "vt %g %g\n", t[i][0], t[i][1]);
  fprintf(f, "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n");
  fclose(f);
  char shape[256];
  snprintf(shape, sizeof shape, "{\"type\":\"mesh\",\"material\":\"m\",\"file\":\"%s\"}", path);
  char *json = scene_of(shape);
  wl_scene sc;
  load(json, &sc);
  unlink(path);
  rmdir(dir);
  assert_true(sc.num_verts >= 4);
  for (size_t v = 0; v < sc.num_verts; ++v) {
    int k = -1;
    for (int i = 0; i < 4; ++i)
      if (fabs(sc.pos[v].s[0] - p[i][0]) + fabs(sc.pos[v].s[1] - p[i][1]) +
              fabs(sc.pos[v].s[2] - p[i][2]) < 1e-6)
        k = i;
    assert_true(k >= 0);
    check_uv(&sc, v, t[k][0], t[k][1], "mesh");
  }
  wl_scene_free(&sc);
  free(json);
}

/* ---- renders: a checker on a quad and on a box face, seen head-on ---- */

#define TILE 0.5
/* The checker's colour at (u, v) with the texture's scale (1, 0.5): tile (i, j) =
 * (floor(u / TILE), floor(0.5 v / TILE)), colour_b when i + j is odd (tex_tiles_color). */
static int checker_b(double u, double v) {
  long i = (long)floor(u / TILE), j = (long)floor(0.5 * v / TILE);
  return (int)((i + j) & 1);
}

static void render_checker(wl_cl *cl, const char *shape, const char *what) {
  enum { W = 48 };
  sbuf b = sb_new();
  sb_printf(&b, "{\"camera\":{\"position\":[0,0,3],\"look_at\":[0,0,0],\"fov_deg\":36},"
                "\"film\":{\"width\":%d,\"height\":%d,\"spp\":4},"
                "\"materials\":[{\"name\":\"e\",\"type\":\"emitter\",\"radiance\":{\"texture\":"
                "\"tiles\",\"tile\":%g,\"pattern\":\"checker\",\"color\":[1,0.25,0],"
                "\"color_b\":[0,0.5,1],\"scale\":[1,0.5]}}],\"shapes\":[%s]}",
            W, W, TILE, shape);
  wl_scene sc;
  wl_render_stats st;
  float *rgb = wl_test_render_json(cl, b.s, NULL, 0, &sc, &st);
  /* camera_params in double: screen (sx, sy) -> the plane z = 0 at (sx, sy) 3 tan(18 deg) */
  double th = tan(18 * PI / 180) * 3;
  int checked = 0;
  for (int py = 0; py < W; ++py)
    for (int px = 0; px < W; ++px) {
      int t0 = -1, ok = 1;
      for (int j = -1; j <= 2 && ok; ++j) /* the footprint and one pixel around it */
        for (int i = -1; i <= 2 && ok; ++i) {
          double x = (2.0 * (px + i) / W - 1) * th, y = (1 - 2.0 * (py + j) / W) * th;
          if (fabs(x) >= 1 || fabs(y) >= 1) ok = 0;
          int t = checker_b(x + 1, y + 1); /* uv = (x - (-1), y - (-1)) on both shapes */
          if (t0 >= 0 && t != t0) ok = 0;
          t0 = t;
        }
      if (!ok) continue;
      ++checked;
      const float *p = rgb + 3 * (py * W + px);
      const float e[2][3] = {{1, 0.25f, 0}, {0, 0.5f, 1}};
      for (int c = 0; c < 3; ++c)
        if (fabsf(p[c] - e[t0][c]) > 1e-5f) { /* the box filter sums area fractions in float */
          print_error("%s pixel (%d, %d): (%g, %g, %g), expected colour %s\n", what, px, py, p[0],
                      p[1], p[2], t0 ? "b" : "a");
          fail();
        }
    }
  print_message("%s: %d pixels inside a tile, each exactly its tile's colour\n", what, checked);
  assert_true(checked > W * W / 4);
  free(rgb);
  free(b.s);
  wl_scene_free(&sc);
}

static void test_uv_checker_renders_on_quad_and_box(void **state) {
  wl_cl *cl = wl_test_cl(state);
  /* quad z = 0, corner 0 at (-1, -1), edge 0->1 along +x, 0->3 along +y: uv = (x + 1, y + 1) */
  render_checker(cl, "{\"type\":\"quad\",\"material\":\"e\",\"corners\":[[-1,-1,0],[1,-1,0],"
                     "[1,1,0],[-1,1,0]]}", "quad");
  /* box face z = max = 0 (a = 2): uv = (x - min.x, y - min.y) = (x + 1, y + 1) */
  render_checker(cl, "{\"type\":\"box\",\"material\":\"e\",\"min\":[-1,-1,-1],\"max\":[1,1,0]}",
                 "box face");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_uv_quad_edges_from_corner_0),
      cmocka_unit_test(test_uv_box_faces_from_min),
      cmocka_unit_test(test_uv_sphere_longitude_latitude),
      cmocka_unit_test(test_uv_grid_ocean_triangles_are_world_xz_or_zero),
      cmocka_unit_test(test_uv_mesh_first_channel),
      cmocka_unit_test(test_uv_checker_renders_on_quad_and_box),
  };
  return cmocka_run_group_tests(tests, wl_test_cl_setup, wl_test_cl_teardown);
}
