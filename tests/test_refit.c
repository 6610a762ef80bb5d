/* test_refit.c: the device BVH refit (host/bvh_refit.c, kernels/bvh_refit.cl).
 *
 * A wavy 96 x 96 grid (moving) inside a static open box (walls, and a floor of 48 x 48
 * vertices) is built at one time of its waves,
 * then moved (heights and choppy x/z displacement of another time) and refit on the device:
 *  - every packet lane holds its triangle's moved vertices (zero where degenerate);
 *  - every lane's box is exactly the min/max of the vertices below it (recomputed on the host
 *    by walking the tree), so it contains its triangles and is as tight as a fresh build's;
 *  - nodes and packets with no moving triangle below them are untouched (bytewise);
 *  - the closest hits of 20000 random rays through the refit tree equal the brute force over
 *    a fresh build's packets (every triangle, no tree) bit for bit in t, the same prim where
 *    the closest triangle is unique;
 *  - triangles that become degenerate (or stop being so) get zeroed (or real) lanes.
 * Seeds are fixed. The animation's render-level checks are in test_animate.c. */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "bvh_refit.h"

#define GRID 96           /* vertices a side of the moving grid */
#define FLOOR 48          /* vertices a side of the static floor */
#define NRAYS 20000
#define AMP 0.05          /* wave height (m) */
#define CHOP 0.03         /* horizontal displacement (m) */

typedef struct {
  wl_f4 *pos;
  wl_tri *tris;
  size_t nv, nt;
  size_t grid_first_tri, grid_tris; /* the moving triangles */
  unsigned char *moving;
} scene_mesh;

static void put_quad(scene_mesh *m, const double c[4][3]) {
  wl_u32 b = (wl_u32)m->nv;
  for (int k = 0; k < 4; ++k) {
    for (int a = 0; a < 3; ++a) m->pos[m->nv].s[a] = (float)c[k][a];
    m->pos[m->nv++].s[3] = 0;
  }
  m->tris[m->nt++] = (wl_tri){b, b + 1, b + 2, 0};
  m->tris[m->nt++] = (wl_tri){b, b + 2, b + 3, 0};
}

/* The grid's vertices at wave time t (x, z in [-1, 1], y = 0.5 + waves). */
static void grid_place(scene_mesh *m, double t) {
  for (int j = 0; j < GRID; ++j)
    for (int i = 0; i < GRID; ++i) {
      double x = -1 + 2.0 * i / (GRID - 1), z = -1 + 2.0 * j / (GRID - 1);
      double ph = 7 * x + 5 * z + 3 * t, ph2 = -4 * x + 9 * z + 2 * t;
      wl_f4 *p = &m->pos[(size_t)j * GRID + i];
      p->s[0] = (float)(x + CHOP * sin(ph));
      p->s[1] = (float)(0.5 + AMP * (cos(ph) + 0.5 * sin(ph2)));
      p->s[2] = (float)(z + CHOP * cos(ph2));
      p->s[3] = 0;
    }
}

static void mesh_make(scene_mesh *m) {
  memset(m, 0, sizeof *m);
  const size_t nv = GRID * GRID + FLOOR * FLOOR + 32;
  const size_t nt = 2 * (GRID - 1) * (GRID - 1) + 2 * (FLOOR - 1) * (FLOOR - 1) + 32;
  m->pos = calloc(nv, sizeof *m->pos);
  m->tris = calloc(nt, sizeof *m->tris);
  m->moving = calloc(nt, 1);
  assert_non_null(m->pos);
  assert_non_null(m->tris);
  assert_non_null(m->moving);
  m->nv = GRID * GRID;
  grid_place(m, 0);
  for (int j = 0; j + 1 < GRID; ++j)
    for (int i = 0; i + 1 < GRID; ++i) {
      wl_u32 a = (wl_u32)(j * GRID + i), b = a + 1, c = a + GRID, d = c + 1;
      m->moving[m->nt] = 1;
      m->tris[m->nt++] = (wl_tri){a, c, b, 0};
      m->moving[m->nt] = 1;
      m->tris[m->nt++] = (wl_tri){b, c, d, 0};
    }
  m->grid_tris = m->nt;
  static const double box[5][4][3] = {
      {{-1.2, 0, -1.2}, {-1.2, 0, 1.2}, {1.2, 0, 1.2}, {1.2, 0, -1.2}},
      {{-1.2, 0, -1.2}, {-1.2, 1, -1.2}, {-1.2, 1, 1.2}, {-1.2, 0, 1.2}},
      {{1.2, 0, 1.2}, {1.2, 1, 1.2}, {1.2, 1, -1.2}, {1.2, 0, -1.2}},
      {{-1.2, 0, -1.2}, {1.2, 0, -1.2}, {1.2, 1, -1.2}, {-1.2, 1, -1.2}},
      {{-1.2, 1, 1.2}, {1.2, 1, 1.2}, {1.2, 0, 1.2}, {-1.2, 0, 1.2}}};
  for (int q = 1; q < 5; ++q) put_quad(m, box[q]);
  /* the floor, finely cut so that whole subtrees are static */
  const wl_u32 f0 = (wl_u32)m->nv;
  for (int j = 0; j < FLOOR; ++j)
    for (int i = 0; i < FLOOR; ++i) {
      wl_f4 *p = &m->pos[m->nv++];
      p->s[0] = (float)(-1.2 + 2.4 * i / (FLOOR - 1)), p->s[1] = 0;
      p->s[2] = (float)(-1.2 + 2.4 * j / (FLOOR - 1)), p->s[3] = 0;
    }
  for (int j = 0; j + 1 < FLOOR; ++j)
    for (int i = 0; i + 1 < FLOOR; ++i) {
      wl_u32 a = f0 + (wl_u32)(j * FLOOR + i), b = a + 1, c = a + FLOOR, d = c + 1;
      m->tris[m->nt++] = (wl_tri){a, c, b, 0};
      m->tris[m->nt++] = (wl_tri){b, c, d, 0};
    }
}

static void mesh_free(scene_mesh *m) {
  free(m->pos);
  free(m->tris);
  free(m->moving);
}

/* The device copy of a tree and its scene, and the refit's inputs. */
typedef struct {
  wl_cl *cl;
  cl_mem nodes, packets, tris, pos;
  size_t nn, np, nt, nv;
} dev_tree;

static void dev_upload(wl_cl *cl, const wl_bvh *b, const scene_mesh *m, dev_tree *d) {
  d->cl = cl, d->nn = b->num_nodes, d->np = b->num_packets, d->nt = m->nt, d->nv = m->nv;
  d->nodes = wl_test_buffer(cl, d->nn * sizeof(wl_bvh4_node), b->nodes);
  d->packets = wl_test_buffer(cl, d->np * sizeof(wl_tri4), b->packets);
  d->tris = wl_test_buffer(cl, d->nt * sizeof(wl_tri), m->tris);
  d->pos = wl_test_buffer(cl, d->nv * sizeof(wl_f4), m->pos);
}

static void dev_free(dev_tree *d) {
  wl_cl_release(d->cl, &d->nodes, 0);
  wl_cl_release(d->cl, &d->packets, 0);
  wl_cl_release(d->cl, &d->tris, 0);
  wl_cl_release(d->cl, &d->pos, 0);
}

/* Builds the tree at the mesh's current positions, moves the grid to time t1 (optional
 * edit: a hook that changes positions after the move), refits on the device and reads the
 * refit tree back into *out (its arrays malloc'ed; free with wl_bvh_free). *before gets the
 * built tree. */
static void build_move_refit(wl_cl *cl, scene_mesh *m, double t1,
                             void (*edit)(scene_mesh *), wl_bvh *before, wl_bvh *out,
                             wl_bvh_refit *f) {
  assert_int_equal(wl_bvh_build(m->pos, m->tris, m->nt, before), 0);
  dev_tree d;
  dev_upload(cl, before, m, &d);
  grid_place(m, t1);
  if (edit) edit(m);
  assert_int_equal(clEnqueueWriteBuffer(cl->queue, d.pos, CL_TRUE, 0, m->nv * sizeof(wl_f4),
                                        m->pos, 0, NULL, NULL),
                   CL_SUCCESS);
  assert_int_equal(wl_bvh_refit_create(cl, before, m->moving, m->nt, f), CL_SUCCESS);
  double ms = 0;
  assert_int_equal(wl_bvh_refit_run(f, d.nodes, d.packets, d.tris, d.pos, &ms), CL_SUCCESS);
  *out = *before;
  out->nodes = malloc(d.nn * sizeof *out->nodes);
  out->packets = malloc(d.np * sizeof *out->packets);
  assert_non_null(out->nodes);
  assert_non_null(out->packets);
  wl_test_read(cl, d.nodes, d.nn * sizeof *out->nodes, out->nodes);
  wl_test_read(cl, d.packets, d.np * sizeof *out->packets, out->packets);
  dev_free(&d);
}

/* Degenerate in double, as bvh.h states it: |e1 x e2|^2 <= 1e-12 |e1|^2 |e2|^2. */
static int degenerate(const scene_mesh *m, const wl_tri *t) {
  const float *a = m->pos[t->v0].s, *b = m->pos[t->v1].s, *c = m->pos[t->v2].s;
  double e1[3], e2[3];
  for (int k = 0; k < 3; ++k) e1[k] = (double)b[k] - a[k], e2[k] = (double)c[k] - a[k];
  double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                 e1[0] * e2[1] - e1[1] * e2[0]};
  double n2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
  double l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
  double l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
  return !(n2 > 1e-12 * l1 * l2);
}

/* Every lane of every packet: its prim's vertices now, or zeros when degenerate. Returns
 * the count of degenerate lanes. */
static size_t check_packets(const wl_bvh *b, const scene_mesh *m) {
  size_t deg = 0, bad = 0;
  for (size_t p = 0; p < b->num_packets; ++p) {
    const wl_tri4 *pk = &b->packets[p];
    const wl_f4 *lanes[9] = {&pk->v0x, &pk->v0y, &pk->v0z, &pk->v1x, &pk->v1y,
                             &pk->v1z, &pk->v2x, &pk->v2y, &pk->v2z};
    for (int l = 0; l < 4; ++l) {
      const int id = pk->prim.s[l];
      if (id < 0) continue;
      const wl_tri *t = &m->tris[id];
      const int z = degenerate(m, t);
      deg += (size_t)z;
      const wl_u32 v[3] = {t->v0, t->v1, t->v2};
      for (int k = 0; k < 9; ++k) {
        const float want = z ? 0.0f : m->pos[v[k / 3]].s[k % 3];
        if (memcmp(&lanes[k]->s[l], &want, sizeof want)) ++bad;
      }
    }
  }
  if (bad) print_error("%zu packet lane values differ from the moved vertices\n", bad);
  assert_int_equal(bad, 0);
  return deg;
}

/* The exact bounds of the subtree under child reference c (from the positions), and checks
 * node lanes against them on the way; counts lanes that differ in *bad. */
static void exact_box(const wl_bvh *b, const scene_mesh *m, int32_t c, float lo[3],
                      float hi[3], size_t *bad) {
  for (int a = 0; a < 3; ++a) lo[a] = INFINITY, hi[a] = -INFINITY;
  if (c >= 0) {
    const wl_bvh4_node *nd = &b->nodes[c];
    const wl_f4 *mn[3] = {&nd->min_x, &nd->min_y, &nd->min_z};
    const wl_f4 *mx[3] = {&nd->max_x, &nd->max_y, &nd->max_z};
    for (int k = 0; k < 4; ++k) {
      if (nd->child.s[k] == WL_BVH_EMPTY) continue;
      float l[3], h[3];
      exact_box(b, m, nd->child.s[k], l, h, bad);
      for (int a = 0; a < 3; ++a) {
        if (mn[a]->s[k] != l[a] || mx[a]->s[k] != h[a]) ++*bad;
        lo[a] = fminf(lo[a], l[a]), hi[a] = fmaxf(hi[a], h[a]);
      }
    }
    return;
  }
  const uint32_t u = ~(uint32_t)c, first = u >> WL_BVH_LEAF_SHIFT;
  const uint32_t np = (u & ((1u << WL_BVH_LEAF_SHIFT) - 1u)) + 1u;
  for (uint32_t p = first; p < first + np; ++p)
    for (int l = 0; l < 4; ++l) {
      const int id = b->packets[p].prim.s[l];
      if (id < 0) continue;
      const wl_u32 v[3] = {m->tris[id].v0, m->tris[id].v1, m->tris[id].v2};
      for (int k = 0; k < 3; ++k)
        for (int a = 0; a < 3; ++a)
          lo[a] = fminf(lo[a], m->pos[v[k]].s[a]), hi[a] = fmaxf(hi[a], m->pos[v[k]].s[a]);
    }
}

/* NRAYS random rays: from above and from the sides into the box, tmax INF. */
static wl_ray *random_rays(uint64_t seed) {
  wl_ray *r = malloc(NRAYS * sizeof *r);
  assert_non_null(r);
  for (int i = 0; i < NRAYS; ++i) {
    double o[3] = {-1.1 + 2.2 * wl_test_rand(&seed), 0.3 + 1.2 * wl_test_rand(&seed),
                   -1.1 + 2.2 * wl_test_rand(&seed)};
    double d[3] = {2 * wl_test_rand(&seed) - 1, -wl_test_rand(&seed) * (i % 4 ? 1.0 : 0.05),
                   2 * wl_test_rand(&seed) - 1};
    for (int a = 0; a < 3; ++a) r[i].org.s[a] = (float)o[a], r[i].dir.s[a] = (float)d[a];
    r[i].org.s[3] = 0, r[i].dir.s[3] = INFINITY;
  }
  return r;
}

/* hits of rays through tree (nodes, packets) with kernel geom_closest, or, brute, through
 * every packet with geom_brute. */
static void trace(wl_cl *cl, const wl_bvh *b, const wl_ray *rays, wl_hit *hits, int brute) {
  cl_program p = NULL;
  cl_kernel k = NULL;
  assert_int_equal(wl_cl_program(cl, "tests/geom_test.cl", "", &p), CL_SUCCESS);
  assert_int_equal(wl_cl_kernel(cl, p, brute ? "geom_brute" : "geom_closest", &k), CL_SUCCESS);
  cl_mem nb = wl_test_buffer(cl, b->num_nodes * sizeof(wl_bvh4_node), b->nodes);
  cl_mem pb = wl_test_buffer(cl, b->num_packets * sizeof(wl_tri4), b->packets);
  cl_mem rb = wl_test_buffer(cl, NRAYS * sizeof *rays, rays);
  cl_mem hb = wl_test_buffer(cl, NRAYS * sizeof *hits, NULL);
  cl_uint n = NRAYS, np = (cl_uint)b->num_packets;
  if (brute)
    assert_int_equal(wl_cl_args(k, 5, WL_ARG(pb), WL_ARG(np), WL_ARG(rb), WL_ARG(hb), WL_ARG(n)),
                     CL_SUCCESS);
  else
    assert_int_equal(wl_cl_args(k, 5, WL_ARG(nb), WL_ARG(pb), WL_ARG(rb), WL_ARG(hb), WL_ARG(n)),
                     CL_SUCCESS);
  assert_int_equal(wl_cl_run1d(cl, k, NRAYS, 16), CL_SUCCESS);
  wl_test_read(cl, hb, NRAYS * sizeof *hits, hits);
  clReleaseKernel(k);
  wl_cl_release(cl, &nb, 0);
  wl_cl_release(cl, &pb, 0);
  wl_cl_release(cl, &rb, 0);
  wl_cl_release(cl, &hb, 0);
}

/* Whether node i (or packet i) has a moving triangle below it. */
static int node_moving(const wl_bvh *b, const scene_mesh *m, int32_t c) {
  if (c == WL_BVH_EMPTY) return 0;
  if (c >= 0) {
    int any = 0;
    for (int k = 0; k < 4; ++k) any |= node_moving(b, m, b->nodes[c].child.s[k]);
    return any;
  }
  const uint32_t u = ~(uint32_t)c, first = u >> WL_BVH_LEAF_SHIFT;
  const uint32_t np = (u & ((1u << WL_BVH_LEAF_SHIFT) - 1u)) + 1u;
  int any = 0;
  for (uint32_t p = first; p < first + np; ++p)
    for (int l = 0; l < 4; ++l) any |= b->packets[p].prim.s[l] >= 0 && m->moving[b->packets[p].prim.s[l]];
  return any;
}

static void test_refit_matches_fresh_build(void **state) {
  /* moved grid + static box: packets hold the moved vertices, every lane box is the exact
   * min/max below it, static nodes untouched, closest hits of 20000 rays == brute force over
   * a fresh build (t bitwise; prim where unique) */
  wl_cl *cl = wl_test_cl(state);
  scene_mesh m;
  mesh_make(&m);
  wl_bvh built, refit, fresh;
  wl_bvh_refit f;
  build_move_refit(cl, &m, 0.8, NULL, &built, &refit, &f);
  assert_true(f.num_packets > 0 && f.num_packets < built.num_packets + 1);
  assert_true(f.levels >= 2);
  check_packets(&refit, &m);
  size_t bad = 0;
  float lo[3], hi[3];
  exact_box(&refit, &m, 0, lo, hi, &bad);
  if (bad) print_error("%zu lane boxes differ from the exact bounds of their subtrees\n", bad);
  assert_int_equal(bad, 0);
  /* static nodes: bytewise as built */
  size_t static_nodes = 0, changed = 0;
  for (size_t i = 0; i < built.num_nodes; ++i)
    if (!node_moving(&built, &m, (int32_t)i)) {
      ++static_nodes;
      changed += memcmp(&built.nodes[i], &refit.nodes[i], sizeof built.nodes[i]) != 0;
    }
  assert_true(static_nodes > 0);
  assert_int_equal(changed, 0);
  assert_int_equal(f.num_nodes, built.num_nodes - static_nodes);
  /* rays */
  assert_int_equal(wl_bvh_build(m.pos, m.tris, m.nt, &fresh), 0);
  wl_ray *rays = random_rays(11);
  wl_hit *h_refit = malloc(NRAYS * sizeof *h_refit), *h_brute = malloc(NRAYS * sizeof *h_brute);
  assert_non_null(h_refit);
  assert_non_null(h_brute);
  trace(cl, &refit, rays, h_refit, 0);
  trace(cl, &fresh, rays, h_brute, 1);
  size_t t_diff = 0, prim_diff = 0, hits = 0;
  for (int i = 0; i < NRAYS; ++i) {
    hits += h_brute[i].prim >= 0;
    if (memcmp(&h_refit[i].t, &h_brute[i].t, sizeof(float))) ++t_diff;
    else if (h_refit[i].prim != h_brute[i].prim) ++prim_diff; /* a tie: same t */
  }
  print_message("refit: %u of %zu packets, %u of %zu nodes in %d levels; %zu of %d rays hit, "
                "%zu t differ, %zu ties\n", f.num_packets, built.num_packets, f.num_nodes,
                built.num_nodes, f.levels, hits, NRAYS, t_diff, prim_diff);
  assert_true(hits > NRAYS / 2);
  assert_int_equal(t_diff, 0);
  assert_true(prim_diff <= NRAYS / 1000);
  /* the tree before the refit (stale bounds) would not pass: the check can fail */
  trace(cl, &built, rays, h_refit, 0);
  size_t stale = 0;
  for (int i = 0; i < NRAYS; ++i) stale += memcmp(&h_refit[i].t, &h_brute[i].t, sizeof(float)) != 0;
  assert_true(stale > NRAYS / 10);
  free(rays);
  free(h_refit);
  free(h_brute);
  wl_bvh_refit_release(&f);
  wl_bvh_free(&built);
  wl_bvh_free(&refit);
  wl_bvh_free(&fresh);
  mesh_free(&m);
}

/* After the move: grid vertex 1 onto vertex 0 (its triangles become degenerate), and the
 * build was made with vertex GRID+1 on vertex GRID+2 (degenerate then, not after). */
static void collapse_after(scene_mesh *m) { m->pos[1] = m->pos[0]; }

static void test_refit_degenerate_lanes(void **state) {
  /* a triangle degenerate at the build but not after the move gets its vertices; one that
   * becomes degenerate gets zero lanes (as a fresh build makes them) */
  wl_cl *cl = wl_test_cl(state);
  scene_mesh m;
  mesh_make(&m);
  m.pos[GRID + 1] = m.pos[GRID + 2]; /* degenerate in the built frame */
  wl_bvh built, refit;
  wl_bvh_refit f;
  size_t deg0 = 0;
  for (size_t t = 0; t < m.nt; ++t) deg0 += (size_t)degenerate(&m, &m.tris[t]);
  assert_true(deg0 >= 2);
  build_move_refit(cl, &m, 0.3, collapse_after, &built, &refit, &f);
  const size_t deg = check_packets(&refit, &m);
  print_message("degenerate triangles: %zu at the build, %zu after the move\n", deg0, deg);
  assert_true(deg >= 1);
  size_t bad = 0;
  float lo[3], hi[3];
  exact_box(&refit, &m, 0, lo, hi, &bad);
  assert_int_equal(bad, 0);
  wl_bvh_refit_release(&f);
  wl_bvh_free(&built);
  wl_bvh_free(&refit);
  mesh_free(&m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_refit_matches_fresh_build),
      cmocka_unit_test(test_refit_degenerate_lanes),
  };
  return cmocka_run_group_tests_name("refit", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
