/* test_bvh.c: the BVH4 (host/bvh.c) and its traversal (kernels/shared/bvh.h, geom_test.cl).
 *
 *  - the single-triangle watertight test against Moeller-Trumbore in double on random cases,
 *    with tolerances from float precision times the case's condition, and table-driven edge
 *    cases (edge-on rays, vertices, edges, degenerate triangles, 1e-3 and 1e4 scales);
 *  - watertightness: rays aimed exactly at shared vertices and edges of a fan, a grid and a
 *    closed sphere never get through;
 *  - BVH closest hit (one ray per work-item, and 4 interleaved) == brute force over all
 *    packets (same 4-wide test: t bitwise equal),
 *    packet traversal (wl_ray and packet-of-16 layouts) == single-ray traversal, occlusion ==
 *    closest hit, CPU mirror == kernel,
 *    on > 100000 rays over a pool-like 256x256 grid, triangle soups and a flat grid;
 *  - host invariants: every triangle in one lane, boxes contain their subtrees, depth bound,
 *    0- and 1-triangle scenes.
 * Seeds are fixed; tolerances are the named constants below.
 */
#include "cl_fixture.h" /* first: stdarg, stddef, setjmp, stdint, cmocka */
#include "kernel_run.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define WG_SINGLE 64 /* rays per work-group, one ray per work-item */
#define WG_PACKET 8  /* work-items per work-group, 16 rays each */
#define PACKET_RAYS 32 /* geom_closest_packet: 2 packets of 16 rays per work-item */
#define MULTI_RAYS 4   /* geom_closest_multi: rays per work-item */
#define EPS_F ((double)FLT_EPSILON)
#define TRI_T_TOL 16.0    /* |t - t_ref| <= TRI_T_TOL * eps * cond * t */
#define TRI_UV_TOL 64.0   /* |u - u_ref| <= TRI_UV_TOL * eps * cond */
#define CLEAR_MARGIN 1e-4 /* barycentric margin beyond which hit/miss must agree */

/* ---- meshes ---- */

typedef struct {
  wl_f4 *pos;
  wl_tri *tris;
  size_t nv, nt, cap_v, cap_t;
} mesh;

static void mesh_init(mesh *m, size_t nv, size_t nt) {
  memset(m, 0, sizeof *m);
  m->cap_v = nv ? nv : 1;
  m->cap_t = nt ? nt : 1;
  m->pos = calloc(m->cap_v, sizeof *m->pos);
  m->tris = calloc(m->cap_t, sizeof *m->tris);
  assert_non_null(m->pos);
  assert_non_null(m->tris);
}

static void mesh_free(mesh *m) {
  free(m->pos);
  free(m->tris);
  memset(m, 0, sizeof *m);
}

static size_t mesh_v(mesh *m, double x, double y, double z) {
  assert_true(m->nv < m->cap_v);
  wl_f4 *p = &m->pos[m->nv];
  p->s[0] = (float)x;
  p->s[1] = (float)y;
  p->s[2] = (float)z;
  p->s[3] = 0.0f;
  return m->nv++;
}

static void mesh_t(mesh *m, size_t a, size_t b, size_t c) {
  assert_true(m->nt < m->cap_t);
  wl_tri *t = &m->tris[m->nt++];
  t->v0 = (wl_u32)a;
  t->v1 = (wl_u32)b;
  t->v2 = (wl_u32)c;
  t->mat = 0;
}

/* n x n vertex grid over [-h, h]^2 in x, z at height y + amp * waves. */
static void mesh_add_grid(mesh *m, int n, double h, double y, double amp) {
  size_t g = m->nv;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double x = -h + 2.0 * h * i / (n - 1), z = -h + 2.0 * h * j / (n - 1);
      mesh_v(m, x, y + amp * sin(5.0 * x + 1.0) * cos(4.0 * z) + 0.5 * amp * sin(13.0 * (x + z)), z);
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      size_t a = g + (size_t)j * (size_t)n + (size_t)i;
      mesh_t(m, a, a + (size_t)n, a + 1);
      mesh_t(m, a + 1, a + (size_t)n, a + (size_t)n + 1);
    }
}

static void mesh_add_quad(mesh *m, const double q[4][3]) {
  size_t b = m->nv;
  for (int k = 0; k < 4; ++k) mesh_v(m, q[k][0], q[k][1], q[k][2]);
  mesh_t(m, b, b + 1, b + 2);
  mesh_t(m, b, b + 2, b + 3);
}

/* The pool of tools/bench.c: floor, four walls, 256^2 water grid, light quad (130062 tris). */
static void mesh_pool(mesh *m) {
  mesh_init(m, 24 + 256 * 256, 12 + 2 * 255 * 255);
  const double fl[4][3] = {{-2, 0, -2}, {2, 0, -2}, {2, 0, 2}, {-2, 0, 2}};
  const double walls[4][4][3] = {{{-2, 0, -2}, {2, 0, -2}, {2, 2, -2}, {-2, 2, -2}},
                                 {{2, 0, -2}, {2, 0, 2}, {2, 2, 2}, {2, 2, -2}},
                                 {{2, 0, 2}, {-2, 0, 2}, {-2, 2, 2}, {2, 2, 2}},
                                 {{-2, 0, 2}, {-2, 0, -2}, {-2, 2, -2}, {-2, 2, 2}}};
  const double light[4][3] = {{0.3, 4, 0.1}, {0.3, 4, 0.7}, {0.9, 4, 0.7}, {0.9, 4, 0.1}};
  mesh_add_quad(m, fl);
  for (int w = 0; w < 4; ++w) mesh_add_quad(m, walls[w]);
  mesh_add_grid(m, 256, 2.0, 1.5, 0.02);
  mesh_add_quad(m, light);
}

/* Random triangles in [-1,1]^3, edge lengths between smin and smax (log-uniform). */
static void mesh_soup(mesh *m, size_t n, double smin, double smax, uint64_t seed) {
  mesh_init(m, 3 * n, n);
  for (size_t i = 0; i < n; ++i) {
    double c[3], s = smin * pow(smax / smin, wl_test_rand(&seed));
    for (int k = 0; k < 3; ++k) c[k] = 2.0 * wl_test_rand(&seed) - 1.0;
    size_t v[3];
    for (int j = 0; j < 3; ++j)
      v[j] = mesh_v(m, c[0] + s * (wl_test_rand(&seed) - 0.5), c[1] + s * (wl_test_rand(&seed) - 0.5),
                    c[2] + s * (wl_test_rand(&seed) - 0.5));
    mesh_t(m, v[0], v[1], v[2]);
  }
}

/* Closed UV sphere of radius r around c: nlat bands, nlon segments, shared vertices. */
static void mesh_sphere(mesh *m, const double c[3], double r, int nlat, int nlon) {
  mesh_init(m, 2 + (size_t)(nlat - 1) * (size_t)nlon, 2 * (size_t)nlon * (size_t)(nlat - 1));
  size_t top = mesh_v(m, c[0], c[1] + r, c[2]), bot = mesh_v(m, c[0], c[1] - r, c[2]);
  size_t ring0 = m->nv;
  for (int i = 1; i < nlat; ++i)
    for (int j = 0; j < nlon; ++j) {
      double th = M_PI * i / nlat, ph = 2.0 * M_PI * j / nlon;
      mesh_v(m, c[0] + r * sin(th) * cos(ph), c[1] + r * cos(th), c[2] + r * sin(th) * sin(ph));
    }
#define RING(i, j) (ring0 + (size_t)((i) - 1) * (size_t)nlon + (size_t)(((j) + nlon) % nlon))
  for (int j = 0; j < nlon; ++j) {
    mesh_t(m, top, RING(1, j + 1), RING(1, j));
    mesh_t(m, bot, RING(nlat - 1, j), RING(nlat - 1, j + 1));
  }
  for (int i = 1; i + 1 < nlat; ++i)
    for (int j = 0; j < nlon; ++j) {
      mesh_t(m, RING(i, j), RING(i, j + 1), RING(i + 1, j));
      mesh_t(m, RING(i, j + 1), RING(i + 1, j + 1), RING(i + 1, j));
    }
#undef RING
}

/* ---- device helpers ---- */

typedef struct {
  wl_cl *cl;
  wl_bvh bvh;
  cl_mem nodes, packets;
} dev_bvh;

static cl_kernel geom_kernel(wl_cl *cl, const char *name) {
  cl_program p = NULL;
  cl_kernel k = NULL;
  assert_int_equal(wl_cl_program(cl, "tests/geom_test.cl", "", &p), CL_SUCCESS);
  assert_int_equal(wl_cl_kernel(cl, p, name, &k), CL_SUCCESS);
  return k;
}

static void dev_bvh_build(wl_cl *cl, const mesh *m, dev_bvh *d) {
  d->cl = cl;
  assert_int_equal(wl_bvh_build(m->pos, m->tris, m->nt, &d->bvh), 0);
  d->nodes = wl_test_buffer(cl, d->bvh.num_nodes * sizeof(wl_bvh4_node), d->bvh.nodes);
  d->packets = wl_test_buffer(cl, d->bvh.num_packets * sizeof(wl_tri4), d->bvh.packets);
}

static void dev_bvh_free(dev_bvh *d) {
  wl_cl_release(d->cl, &d->nodes, 0);
  wl_cl_release(d->cl, &d->packets, 0);
  wl_bvh_free(&d->bvh);
}

static void run_range(wl_cl *cl, cl_kernel k, size_t items, size_t wg) {
  assert_int_equal(wl_cl_run1d(cl, k, items, wg), CL_SUCCESS);
  assert_int_equal(clFinish(cl->queue), CL_SUCCESS);
}

/* kernel in {geom_closest, geom_closest_multi, geom_closest_packet, geom_brute}: rays -> hits */
static void trace(dev_bvh *d, const char *kernel, const wl_ray *rays, size_t n, wl_hit *hits) {
  wl_cl *cl = d->cl;
  cl_kernel k = geom_kernel(cl, kernel);
  cl_mem rb = wl_test_buffer(cl, n * sizeof *rays, rays);
  cl_mem hb = wl_test_buffer(cl, n * sizeof *hits, NULL);
  cl_uint nn = (cl_uint)n;
  if (!strcmp(kernel, "geom_brute")) {
    cl_uint np = (cl_uint)d->bvh.num_packets;
    assert_int_equal(wl_cl_args(k, 5, WL_ARG(d->packets), WL_ARG(np), WL_ARG(rb), WL_ARG(hb),
                                WL_ARG(nn)),
                     CL_SUCCESS);
    run_range(cl, k, n, 16);
  } else {
    assert_int_equal(wl_cl_args(k, 5, WL_ARG(d->nodes), WL_ARG(d->packets), WL_ARG(rb),
                                WL_ARG(hb), WL_ARG(nn)),
                     CL_SUCCESS);
    if (!strcmp(kernel, "geom_closest_packet"))
      run_range(cl, k, (n + PACKET_RAYS - 1) / PACKET_RAYS, WG_PACKET);
    else if (!strcmp(kernel, "geom_closest_multi"))
      run_range(cl, k, (n + MULTI_RAYS - 1) / MULTI_RAYS, 16);
    else
      run_range(cl, k, n, WG_SINGLE);
  }
  wl_test_read(cl, hb, n * sizeof *hits, hits);
  wl_cl_release(cl, &rb, 0);
  wl_cl_release(cl, &hb, 0);
  clReleaseKernel(k);
}

/* geom_closest_packet_soa: rays and hits in packets of 16 (8 and 4 rows of 16 floats). */
static void trace_soa(dev_bvh *d, const wl_ray *rays, size_t n, wl_hit *hits) {
  wl_cl *cl = d->cl;
  size_t np = (n + 15) / 16;
  float *in = calloc(np * 128, sizeof *in), *out = calloc(np * 64, sizeof *out);
  assert_non_null(in);
  assert_non_null(out);
  for (size_t i = 0; i < n; ++i) {
    float *b = in + (i / 16) * 128 + i % 16;
    for (int k = 0; k < 3; ++k) {
      b[16 * k] = rays[i].org.s[k];
      b[16 * (3 + k)] = rays[i].dir.s[k];
    }
    b[96] = rays[i].dir.s[3];
  }
  cl_kernel k = geom_kernel(cl, "geom_closest_packet_soa");
  cl_mem rb = wl_test_buffer(cl, np * 128 * sizeof *in, in);
  cl_mem hb = wl_test_buffer(cl, np * 64 * sizeof *out, NULL);
  cl_uint nn = (cl_uint)n;
  assert_int_equal(wl_cl_args(k, 5, WL_ARG(d->nodes), WL_ARG(d->packets), WL_ARG(rb), WL_ARG(hb),
                              WL_ARG(nn)),
                   CL_SUCCESS);
  run_range(cl, k, (n + PACKET_RAYS - 1) / PACKET_RAYS, WG_PACKET);
  wl_test_read(cl, hb, np * 64 * sizeof *out, out);
  for (size_t i = 0; i < n; ++i) {
    const float *p = out + (i / 16) * 64 + i % 16;
    hits[i].t = p[0];
    hits[i].u = p[16];
    hits[i].v = p[32];
    memcpy(&hits[i].prim, &p[48], sizeof hits[i].prim);
  }
  wl_cl_release(cl, &rb, 0);
  wl_cl_release(cl, &hb, 0);
  clReleaseKernel(k);
  free(in);
  free(out);
}

/* Occlusion of n rays by kernel name (geom_occluded: one a work-item; geom_occluded_multi:
 * GEOM_MULTI a work-item, as pt_shadow traces them). */
static void occluded(dev_bvh *d, const char *name, const wl_ray *rays, size_t n, cl_uint *occ) {
  wl_cl *cl = d->cl;
  cl_kernel k = geom_kernel(cl, name);
  cl_mem rb = wl_test_buffer(cl, n * sizeof *rays, rays);
  cl_mem ob = wl_test_buffer(cl, n * sizeof *occ, NULL);
  cl_uint nn = (cl_uint)n;
  assert_int_equal(wl_cl_args(k, 5, WL_ARG(d->nodes), WL_ARG(d->packets), WL_ARG(rb), WL_ARG(ob),
                              WL_ARG(nn)),
                   CL_SUCCESS);
  if (strcmp(name, "geom_occluded")) run_range(cl, k, (n + MULTI_RAYS - 1) / MULTI_RAYS, 16);
  else run_range(cl, k, n, WG_SINGLE);
  wl_test_read(cl, ob, n * sizeof *occ, occ);
  wl_cl_release(cl, &rb, 0);
  wl_cl_release(cl, &ob, 0);
  clReleaseKernel(k);
}

/* geom_tri_test: ray i against triangle i (verts 3i..3i+2). */
static void tri_test(wl_cl *cl, const wl_f4 *verts, const wl_ray *rays, size_t n, wl_hit *hits) {
  cl_kernel k = geom_kernel(cl, "geom_tri_test");
  cl_mem vb = wl_test_buffer(cl, 3 * n * sizeof *verts, verts);
  cl_mem rb = wl_test_buffer(cl, n * sizeof *rays, rays);
  cl_mem hb = wl_test_buffer(cl, n * sizeof *hits, NULL);
  cl_uint nn = (cl_uint)n;
  assert_int_equal(wl_cl_args(k, 4, WL_ARG(vb), WL_ARG(rb), WL_ARG(hb), WL_ARG(nn)), CL_SUCCESS);
  run_range(cl, k, n, WG_SINGLE);
  wl_test_read(cl, hb, n * sizeof *hits, hits);
  wl_cl_release(cl, &vb, 0);
  wl_cl_release(cl, &rb, 0);
  wl_cl_release(cl, &hb, 0);
  clReleaseKernel(k);
}

static void set_ray(wl_ray *r, const double o[3], const double d[3], float tmax) {
  for (int k = 0; k < 3; ++k) {
    r->org.s[k] = (float)o[k];
    r->dir.s[k] = (float)d[k];
  }
  r->org.s[3] = 0.0f;
  r->dir.s[3] = tmax;
}

static void set_vert(wl_f4 *v, const double p[3]) {
  for (int k = 0; k < 3; ++k) v->s[k] = (float)p[k];
  v->s[3] = 0.0f;
}

/* ---- double-precision reference (Moeller-Trumbore on the float inputs) ---- */

typedef struct {
  int hit;       /* t > 0 and inside (barycentrics >= 0) */
  double t, u, v; /* u: weight of V1, v: weight of V2 */
  double margin; /* min barycentric (negative: outside), relative */
  double cosang; /* |cos| between ray and normal */
  double cond;   /* max |V - O| / (t |d|) / cosang */
} ref_hit;

static void cross3(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static ref_hit ref_intersect(const wl_ray *r, const wl_f4 *v) {
  ref_hit h = {0, 0, 0, 0, -1, 0, 0};
  double o[3], d[3], a[3], b[3], c[3], e1[3], e2[3], p[3], s[3], q[3], n[3];
  for (int k = 0; k < 3; ++k) {
    o[k] = r->org.s[k];
    d[k] = r->dir.s[k];
    a[k] = v[0].s[k];
    b[k] = v[1].s[k];
    c[k] = v[2].s[k];
    e1[k] = b[k] - a[k];
    e2[k] = c[k] - a[k];
    s[k] = o[k] - a[k];
  }
  cross3(e1, e2, n);
  double nl = sqrt(dot3(n, n)), dl = sqrt(dot3(d, d));
  if (nl == 0.0 || dl == 0.0) return h;
  h.cosang = fabs(dot3(n, d)) / (nl * dl);
  cross3(d, e2, p);
  double det = dot3(e1, p);
  if (det == 0.0) return h;
  h.u = dot3(s, p) / det;
  cross3(s, e1, q);
  h.v = dot3(d, q) / det;
  h.t = dot3(e2, q) / det;
  h.margin = fmin(fmin(h.u, h.v), 1.0 - h.u - h.v);
  h.hit = h.margin >= 0.0 && h.t > 0.0 && h.t < (double)r->dir.s[3];
  double far = 0.0;
  const double *vv[3] = {a, b, c};
  for (int j = 0; j < 3; ++j) {
    double w[3] = {vv[j][0] - o[0], vv[j][1] - o[1], vv[j][2] - o[2]};
    far = fmax(far, sqrt(dot3(w, w)));
  }
  h.cond = h.t > 0.0 && h.cosang > 0.0 ? far / (h.t * dl) / h.cosang : INFINITY;
  return h;
}

static int finite_hit(const wl_hit *h) {
  return isfinite(h->t) && isfinite(h->u) && isfinite(h->v);
}

/* ---- single-triangle tests ---- */

static void test_bvh_tri_random_matches_double(void **state) {
  /* 12000 random triangles at scales 1e-3, 1, 1e4 (offset up to 10x the scale), rays aimed at
   * barycentric points in [-0.25, 1.05]^2: hit/miss equals the double reference wherever the
   * point is > 1e-4 inside or outside and the ray is not grazing (|cos| > 1e-3); t, u, v of
   * hits within TRI_*_TOL * eps * condition; no NaN */
  wl_cl *cl = wl_test_cl(state);
  enum { N = 12000 };
  static wl_f4 verts[3 * N];
  static wl_ray rays[N];
  static wl_hit hits[N];
  uint64_t seed = 42;
  const double scales[3] = {1e-3, 1.0, 1e4};
  for (int i = 0; i < N; ++i) {
    double sc = scales[i % 3], off[3], p[3][3], o[3], d[3], w[3];
    for (int k = 0; k < 3; ++k) off[k] = sc * 10.0 * (2.0 * wl_test_rand(&seed) - 1.0);
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) p[j][k] = off[k] + sc * (2.0 * wl_test_rand(&seed) - 1.0);
    for (int j = 0; j < 3; ++j) set_vert(&verts[3 * i + j], p[j]);
    double b1 = -0.25 + 1.3 * wl_test_rand(&seed), b2 = -0.25 + 1.3 * wl_test_rand(&seed);
    double target[3];
    for (int k = 0; k < 3; ++k) target[k] = (1 - b1 - b2) * p[0][k] + b1 * p[1][k] + b2 * p[2][k];
    for (int k = 0; k < 3; ++k) w[k] = 2.0 * wl_test_rand(&seed) - 1.0;
    double wl = sqrt(dot3(w, w)), dist = sc * (0.5 + 5.0 * wl_test_rand(&seed));
    for (int k = 0; k < 3; ++k) {
      o[k] = target[k] + dist * w[k] / wl;
      d[k] = (target[k] - o[k]) * (i % 2 ? 1.0 : 1.0 / dist); /* unit and non-unit */
    }
    set_ray(&rays[i], o, d, INFINITY);
  }
  tri_test(cl, verts, rays, N, hits);
  int checked = 0, hits_checked = 0;
  double worst_t = 0, worst_uv = 0;
  for (int i = 0; i < N; ++i) {
    ref_hit r = ref_intersect(&rays[i], &verts[3 * i]);
    int clear = fabs(r.margin) > CLEAR_MARGIN && r.cosang > 1e-3 && r.t > 0.0;
    if (hits[i].prim >= 0) assert_true(finite_hit(&hits[i]));
    else assert_true(isinf(hits[i].t) && hits[i].t > 0);
    if (!clear) continue;
    ++checked;
    if (r.hit != (hits[i].prim >= 0))
      fail_msg("case %d: device %s, reference %s (margin %g, cos %g)", i,
               hits[i].prim >= 0 ? "hit" : "miss", r.hit ? "hit" : "miss", r.margin, r.cosang);
    if (!r.hit) continue;
    ++hits_checked;
    double et = fabs(hits[i].t - r.t) / (EPS_F * r.cond * r.t);
    double eu = fmax(fabs(hits[i].u - r.u), fabs(hits[i].v - r.v)) / (EPS_F * r.cond);
    worst_t = fmax(worst_t, et);
    worst_uv = fmax(worst_uv, eu);
    if (et > TRI_T_TOL || eu > TRI_UV_TOL)
      fail_msg("case %d: t %.9g vs %.9g, u %.9g vs %.9g, v %.9g vs %.9g (cond %g)", i,
               hits[i].t, r.t, hits[i].u, r.u, hits[i].v, r.v, r.cond);
  }
  print_message("    %d clear cases (%d hits); worst t error %.2f, u/v error %.2f eps*cond\n",
                checked, hits_checked, worst_t, worst_uv);
  assert_true(checked > N / 2);
  assert_true(hits_checked > N / 5);
}

typedef struct {
  const char *what;
  double a[3], b[3], c[3], o[3], d[3];
  float tmax;
  int expect; /* 1 hit, 0 miss */
  double t, u, v; /* expected for hits (within TRI tolerances of exact values) */
} tri_case;

static void test_bvh_tri_edge_cases(void **state) {
  /* table-driven: edge-on rays miss, vertices/edges/centres hit with exact-ish t, u, v from
   * either side, t <= 0 and t >= tmax miss, degenerate triangles never hit, 1e-3 and 1e4
   * scales behave like scale 1; nothing is NaN */
  wl_cl *cl = wl_test_cl(state);
  static const tri_case cases[] = {
      {"centre from above", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.25, 0.25, 1}, {0, 0, -1}, INFINITY, 1, 1, 0.25, 0.25},
      {"centre from below (no culling)", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.25, 0.25, -2}, {0, 0, 1}, INFINITY, 1, 2, 0.25, 0.25},
      {"vertex V0", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, -1}, INFINITY, 1, 1, 0, 0},
      {"vertex V1", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 1}, {0, 0, -1}, INFINITY, 1, 1, 1, 0},
      {"vertex V2, oblique", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 2, 1}, {-1, -1, -1}, INFINITY, 1, 1, 0, 1},
      {"edge V0V1 midpoint", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5, 0, 3}, {0, 0, -1}, INFINITY, 1, 3, 0.5, 0},
      {"edge V1V2 midpoint", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5, 0.5, 1}, {0, 0, -0.5}, INFINITY, 1, 2, 0.5, 0.5},
      {"just outside edge", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5, -1e-3, 1}, {0, 0, -1}, INFINITY, 0, 0, 0, 0},
      {"edge-on, in plane, through", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0.25, 0}, {1, 0, 0}, INFINITY, 0, 0, 0, 0},
      {"edge-on, along an edge", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {1, 0, 0}, INFINITY, 0, 0, 0, 0},
      {"edge-on, tilted plane", {0, 0, 0}, {1, 1, 0}, {0, 1, 1}, {-1, -0.5, 0.5}, {1, 1, 0}, INFINITY, 0, 0, 0, 0},
      {"behind the origin", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.25, 0.25, 1}, {0, 0, 1}, INFINITY, 0, 0, 0, 0},
      {"origin on the triangle", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.25, 0.25, 0}, {0, 0, 1}, INFINITY, 0, 0, 0, 0},
      {"beyond tmax", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.25, 0.25, 1}, {0, 0, -1}, 0.999f, 0, 0, 0, 0},
      {"within tmax", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.25, 0.25, 1}, {0, 0, -1}, 1.001f, 1, 1, 0.25, 0.25},
      {"axis-aligned ray, zero components", {0, 0, 5}, {0, 4, 5}, {3, 0, 5}, {1, 1, 0}, {0, 0, 1}, INFINITY, 1, 5, 0.25, 1.0 / 3.0},
      {"degenerate: V0 = V1", {0, 0, 0}, {0, 0, 0}, {0, 1, 0}, {0, 0.5, 1}, {0, 0, -1}, INFINITY, 0, 0, 0, 0},
      {"degenerate: all equal", {1, 1, 1}, {1, 1, 1}, {1, 1, 1}, {1, 1, 2}, {0, 0, -1}, INFINITY, 0, 0, 0, 0},
      {"degenerate: collinear", {0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {1, 1, 0}, {0, 0, 1}, INFINITY, 0, 0, 0, 0},
      {"degenerate: collinear, aimed at middle", {0, 0, 0}, {1, 2, 3}, {3, 6, 9}, {1, 2, 3 + 5}, {0, 1e-3, -1}, INFINITY, 0, 0, 0, 0},
      {"degenerate: collinear 1e-3", {1e-3, 2e-3, 0}, {2e-3, 4e-3, 0}, {3e-3, 6e-3, 0}, {2e-3, 4e-3, 1e-3}, {0, 0, -1}, INFINITY, 0, 0, 0, 0},
      {"degenerate: collinear 1e4", {1e4, 2e4, 0}, {2e4, 4e4, 0}, {3e4, 6e4, 0}, {2e4, 4e4, 1e4}, {0, 0, -1}, INFINITY, 0, 0, 0, 0},
      {"scale 1e-3, centre", {1e-3, 0, 0}, {2e-3, 0, 0}, {1e-3, 1e-3, 0}, {1.25e-3, 0.25e-3, 1e-3}, {0, 0, -1}, INFINITY, 1, 1e-3, 0.25, 0.25},
      {"scale 1e-3, vertex", {1e-3, 0, 0}, {2e-3, 0, 0}, {1e-3, 1e-3, 0}, {2e-3, 0, 1e-3}, {0, 0, -1e-3}, INFINITY, 1, 1, 1, 0},
      {"scale 1e4, centre", {1e4, 0, 1e4}, {2e4, 0, 1e4}, {1e4, 1e4, 1e4}, {1.25e4, 0.25e4, 3e4}, {0, 0, -1}, INFINITY, 1, 2e4, 0.25, 0.25},
      {"scale 1e4, edge", {1e4, 0, 1e4}, {2e4, 0, 1e4}, {1e4, 1e4, 1e4}, {1.5e4, 0.5e4, 0}, {0, 0, 1}, INFINITY, 1, 1e4, 0.5, 0.5},
      {"scale 1e4, just outside", {1e4, 0, 1e4}, {2e4, 0, 1e4}, {1e4, 1e4, 1e4}, {1.5e4, 0.5e4 + 2, 0}, {0, 0, 1}, INFINITY, 0, 0, 0, 0},
  };
  enum { NC = sizeof cases / sizeof cases[0] };
  wl_f4 verts[3 * NC];
  wl_ray rays[NC];
  wl_hit hits[NC];
  for (int i = 0; i < NC; ++i) {
    set_vert(&verts[3 * i], cases[i].a);
    set_vert(&verts[3 * i + 1], cases[i].b);
    set_vert(&verts[3 * i + 2], cases[i].c);
    set_ray(&rays[i], cases[i].o, cases[i].d, cases[i].tmax);
  }
  tri_test(cl, verts, rays, NC, hits);
  for (int i = 0; i < NC; ++i) {
    const tri_case *c = &cases[i];
    int hit = hits[i].prim >= 0;
    if (hit != c->expect) fail_msg("'%s': expected %s", c->what, c->expect ? "hit" : "miss");
    if (!hit) {
      assert_true(isinf(hits[i].t));
      continue;
    }
    assert_true(finite_hit(&hits[i]));
    ref_hit r = ref_intersect(&rays[i], &verts[3 * i]);
    double tol_t = TRI_T_TOL * EPS_F * fmax(r.cond, 1.0) * c->t;
    double tol_uv = TRI_UV_TOL * EPS_F * fmax(r.cond, 1.0);
    if (fabs(hits[i].t - c->t) > tol_t || fabs(hits[i].u - c->u) > tol_uv ||
        fabs(hits[i].v - c->v) > tol_uv)
      fail_msg("'%s': t %.9g u %.9g v %.9g, expected %.9g %.9g %.9g", c->what, hits[i].t,
               hits[i].u, hits[i].v, c->t, c->u, c->v);
  }
}

/* ---- watertightness ---- */

/* rays from random points in a box aimed exactly (in float) at targets; counts misses */
static size_t count_misses(dev_bvh *d, const float (*targets)[3], size_t nt, const double lo[3],
                           const double hi[3], size_t nrays, uint64_t seed) {
  wl_ray *rays = malloc(nrays * sizeof *rays);
  wl_hit *hits = malloc(nrays * sizeof *hits), *hb = malloc(nrays * sizeof *hb);
  assert_non_null(rays);
  assert_non_null(hits);
  assert_non_null(hb);
  for (size_t i = 0; i < nrays; ++i) {
    const float *tg = targets[i % nt];
    for (int k = 0; k < 3; ++k) {
      rays[i].org.s[k] = (float)(lo[k] + (hi[k] - lo[k]) * wl_test_rand(&seed));
      rays[i].dir.s[k] = tg[k] - rays[i].org.s[k];
    }
    rays[i].org.s[3] = 0.0f;
    rays[i].dir.s[3] = INFINITY;
  }
  trace(d, "geom_closest", rays, nrays, hits);
  size_t miss = 0;
  for (size_t i = 0; i < nrays; ++i) miss += hits[i].prim < 0;
  trace(d, "geom_closest_packet", rays, nrays, hb);
  for (size_t i = 0; i < nrays; ++i) miss += hb[i].prim < 0;
  trace(d, "geom_closest_multi", rays, nrays, hb);
  for (size_t i = 0; i < nrays; ++i) miss += hb[i].prim < 0;
  free(rays);
  free(hits);
  free(hb);
  return miss;
}

static void test_bvh_watertight_fan_and_grid(void **state) {
  /* a non-planar fan of 12 triangles around a vertex and a 64x64 wavy grid: 20000 rays each
   * aimed exactly at shared vertices and at points on shared edges, from both sides: 0 misses
   * (single-ray and packet traversal) */
  wl_cl *cl = wl_test_cl(state);
  uint64_t seed = 7;
  mesh fan;
  enum { K = 12 };
  mesh_init(&fan, K + 1, K);
  size_t c = mesh_v(&fan, 0.1, 0.2, 0.3);
  for (int k = 0; k < K; ++k) {
    double a = 2.0 * M_PI * k / K;
    mesh_v(&fan, 0.1 + cos(a), 0.2 + 0.3 * sin(3.0 * a), 0.3 + sin(a));
  }
  for (int k = 0; k < K; ++k) mesh_t(&fan, c, 1 + (size_t)k, 1 + (size_t)((k + 1) % K));
  float (*tg)[3] = malloc(sizeof(float[3]) * 4096);
  assert_non_null(tg);
  size_t nt = 0;
  for (int k = 0; k < 3; ++k) tg[nt][k] = fan.pos[c].s[k];
  ++nt;
  for (int e = 0; e < K; ++e) /* points on the spokes (shared edges), computed in float */
    for (int j = 1; j <= 20; ++j) {
      float s = (float)j / 21.0f;
      for (int k = 0; k < 3; ++k)
        tg[nt][k] = fan.pos[c].s[k] + s * (fan.pos[1 + e].s[k] - fan.pos[c].s[k]);
      ++nt;
    }
  dev_bvh d;
  dev_bvh_build(cl, &fan, &d);
  const double lo[3] = {-1, 1.5, -1}, hi[3] = {1, 3, 1}, lo2[3] = {-1, -3, -1}, hi2[3] = {1, -1.5, 1};
  assert_int_equal(count_misses(&d, (const float(*)[3])tg, 1, lo, hi, 2000, seed), 0);
  assert_int_equal(count_misses(&d, (const float(*)[3])tg, nt, lo, hi, 9000, seed + 1), 0);
  assert_int_equal(count_misses(&d, (const float(*)[3])tg, nt, lo2, hi2, 9000, seed + 2), 0);
  dev_bvh_free(&d);
  mesh_free(&fan);

  mesh grid;
  mesh_init(&grid, 64 * 64, 2 * 63 * 63);
  mesh_add_grid(&grid, 64, 1.0, 0.0, 0.05);
  nt = 0;
  for (int j = 1; j < 63 && nt < 4096; j += 2)
    for (int i = 1; i < 63 && nt + 3 <= 4096; i += 3) {
      const float *p = grid.pos[j * 64 + i].s, *q = grid.pos[j * 64 + i + 1].s;
      const float *r = grid.pos[(j + 1) * 64 + i].s;
      for (int k = 0; k < 3; ++k) {
        tg[nt][k] = p[k];                         /* a vertex */
        tg[nt + 1][k] = p[k] + 0.5f * (q[k] - p[k]); /* an edge along x */
        tg[nt + 2][k] = q[k] + 0.37f * (r[k] - q[k]); /* a diagonal */
      }
      nt += 3;
    }
  dev_bvh_build(cl, &grid, &d);
  const double glo[3] = {-2, 1, -2}, ghi[3] = {2, 3, 2}, glo2[3] = {-2, -3, -2}, ghi2[3] = {2, -1, 2};
  assert_int_equal(count_misses(&d, (const float(*)[3])tg, nt, glo, ghi, 10000, seed + 3), 0);
  assert_int_equal(count_misses(&d, (const float(*)[3])tg, nt, glo2, ghi2, 10000, seed + 4), 0);
  dev_bvh_free(&d);
  mesh_free(&grid);
  free(tg);
}

static void test_bvh_watertight_closed_sphere(void **state) {
  /* rays from inside a closed 48x96 UV sphere (random origins within half the radius, random
   * directions, and directions aimed exactly at its vertices and edge points) always hit */
  wl_cl *cl = wl_test_cl(state);
  const double c[3] = {0.3, -0.2, 0.1};
  mesh sp;
  mesh_sphere(&sp, c, 2.0, 48, 96);
  dev_bvh d;
  dev_bvh_build(cl, &sp, &d);
  enum { N = 30000 };
  wl_ray *rays = malloc(N * sizeof *rays);
  wl_hit *hits = malloc(N * sizeof *hits), *hb = malloc(N * sizeof *hb);
  assert_non_null(rays);
  assert_non_null(hits);
  assert_non_null(hb);
  uint64_t seed = 99;
  for (int i = 0; i < N; ++i) {
    double o[3], dd[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) o[k] = c[k] + 1.0 * (2.0 * wl_test_rand(&seed) - 1.0) / sqrt(3.0);
    if (i % 3 == 0) {
      for (int k = 0; k < 3; ++k) dd[k] = 2.0 * wl_test_rand(&seed) - 1.0;
      set_ray(&rays[i], o, dd, INFINITY);
    } else {
      const wl_tri *t = &sp.tris[(size_t)(wl_test_rand(&seed) * (double)sp.nt)];
      const float *p = sp.pos[t->v0].s, *q = sp.pos[i % 3 == 1 ? t->v0 : t->v1].s;
      float s = (float)wl_test_rand(&seed);
      set_ray(&rays[i], o, dd, INFINITY);
      for (int k = 0; k < 3; ++k) rays[i].dir.s[k] = p[k] + s * (q[k] - p[k]) - rays[i].org.s[k];
    }
  }
  trace(&d, "geom_closest", rays, N, hits);
  trace(&d, "geom_closest_packet", rays, N, hb);
  int miss = 0;
  for (int i = 0; i < N; ++i) miss += (hits[i].prim < 0) + (hb[i].prim < 0);
  assert_int_equal(miss, 0);
  free(rays);
  free(hits);
  free(hb);
  dev_bvh_free(&d);
  mesh_free(&sp);
}

/* ---- BVH against brute force ---- */

/* Random rays: origins in [lo, hi] (which may reach outside the mesh), directions uniform on
 * the sphere, every 8th axis-aligned (exact zero components), every 5th with a finite tmax. */
static void random_rays(wl_ray *rays, size_t n, const double lo[3], const double hi[3],
                        uint64_t seed) {
  for (size_t i = 0; i < n; ++i) {
    double o[3], d[3];
    for (int k = 0; k < 3; ++k) o[k] = lo[k] + (hi[k] - lo[k]) * wl_test_rand(&seed);
    double z = 2.0 * wl_test_rand(&seed) - 1.0, ph = 2.0 * M_PI * wl_test_rand(&seed);
    double r = sqrt(fmax(0.0, 1.0 - z * z));
    d[0] = r * cos(ph);
    d[1] = r * sin(ph);
    d[2] = z;
    if (i % 8 == 3) {
      int ax = (int)(i / 8 % 3);
      d[0] = d[1] = d[2] = 0.0;
      d[ax] = i % 16 < 8 ? 1.0 : -1.0;
    }
    float tmax = i % 5 == 1 ? (float)(0.5 + 2.0 * wl_test_rand(&seed)) : INFINITY;
    set_ray(&rays[i], o, d, tmax);
  }
}

/* Coherent rays for the packet kernel's interval mode, in 4x4 tiles of a w x h image:
 * pinhole (ortho = 0: one origin, directions spread by fov) or orthographic (ortho = half
 * width of the view: parallel rays from a grid of origins). */
static void camera_rays(wl_ray *rays, int w, int h, const double eye[3], const double look[3],
                        double fov_deg, double ortho) {
  double f[3], u[3], v[3], up[3] = {0, 1, 0};
  for (int k = 0; k < 3; ++k) f[k] = look[k] - eye[k];
  double fl = sqrt(dot3(f, f));
  for (int k = 0; k < 3; ++k) f[k] /= fl;
  cross3(f, up, u);
  double ul = sqrt(dot3(u, u));
  for (int k = 0; k < 3; ++k) u[k] /= ul;
  cross3(u, f, v);
  double th = tan(0.5 * fov_deg * M_PI / 180.0);
  size_t i = 0;
  for (int ty = 0; ty < h; ty += 4)
    for (int tx = 0; tx < w; tx += 4)
      for (int y = ty; y < ty + 4; ++y)
        for (int x = tx; x < tx + 4; ++x) {
          double sx = 2.0 * (x + 0.5) / w - 1.0, sy = 1.0 - 2.0 * (y + 0.5) / h, o[3], d[3];
          for (int k = 0; k < 3; ++k) {
            if (ortho > 0.0) {
              o[k] = eye[k] + ortho * (sx * u[k] + sy * v[k]);
              d[k] = f[k];
            } else {
              o[k] = eye[k];
              d[k] = f[k] + th * (sx * u[k] + sy * v[k]);
            }
          }
          set_ray(&rays[i++], o, d, INFINITY);
        }
}

static int same_hit(const wl_hit *a, const wl_hit *b) {
  if ((a->prim < 0) != (b->prim < 0)) return 0;
  if (a->prim < 0) return 1;
  if (memcmp(&a->t, &b->t, sizeof a->t)) return 0; /* t bitwise equal */
  if (a->prim == b->prim)                           /* same triangle: same u, v */
    return !memcmp(&a->u, &b->u, sizeof a->u) && !memcmp(&a->v, &b->v, sizeof a->v);
  return 1; /* a tie at a shared edge or vertex: equal t, either triangle */
}

/* Traces n rays through every path and compares; returns the number of rays checked. */
static size_t check_scene(wl_cl *cl, const mesh *m, const wl_ray *rays, size_t n,
                          const char *what) {
  dev_bvh d;
  dev_bvh_build(cl, m, &d);
  wl_hit *hb = malloc(n * sizeof *hb), *hs = malloc(n * sizeof *hs), *hp = malloc(n * sizeof *hp);
  cl_uint *occ = malloc(n * sizeof *occ), *occ_multi = malloc(n * sizeof *occ_multi);
  assert_non_null(occ_multi);
  assert_non_null(hb);
  assert_non_null(hs);
  assert_non_null(hp);
  assert_non_null(occ);
  trace(&d, "geom_brute", rays, n, hb);
  trace(&d, "geom_closest", rays, n, hs);
  trace(&d, "geom_closest_packet", rays, n, hp);
  occluded(&d, "geom_occluded", rays, n, occ);
  occluded(&d, "geom_occluded_multi", rays, n, occ_multi);
  wl_hit *hq = malloc(n * sizeof *hq), *hm = malloc(n * sizeof *hm);
  assert_non_null(hq);
  assert_non_null(hm);
  trace_soa(&d, rays, n, hq);
  trace(&d, "geom_closest_multi", rays, n, hm);
  size_t bad_bvh = 0, bad_packet = 0, bad_occ = 0, bad_cpu = 0, nhit = 0, first = n;
  for (size_t i = 0; i < n; ++i) {
    wl_hit hc;
    wl_bvh_closest_cpu(&d.bvh, rays[i].org.s, rays[i].dir.s, rays[i].dir.s[3], &hc);
    int ok = 1;
    if (!same_hit(&hs[i], &hb[i]) || !same_hit(&hm[i], &hs[i])) ++bad_bvh, ok = 0;
    if (!same_hit(&hp[i], &hs[i]) || !same_hit(&hq[i], &hs[i])) ++bad_packet, ok = 0;
    if ((occ[i] != 0) != (hb[i].prim >= 0) || (occ_multi[i] != 0) != (hb[i].prim >= 0))
      ++bad_occ, ok = 0;
    if (!same_hit(&hc, &hs[i])) ++bad_cpu, ok = 0;
    if (!ok && first == n) first = i;
    nhit += hs[i].prim >= 0;
  }
  if (first < n)
    print_message("    %s: ray %zu: brute prim %d t %a, bvh prim %d t %a, packet prim %d t %a, "
                  "occluded %u\n", what, first, hb[first].prim, hb[first].t, hs[first].prim,
                  hs[first].t, hp[first].prim, hp[first].t, occ[first]);
  print_message("    %s: %zu tris, %zu rays, %.0f%% hit: mismatches bvh %zu, packet %zu, "
                "occluded %zu, cpu %zu\n", what, m->nt, n, 100.0 * (double)nhit / (double)n,
                bad_bvh, bad_packet, bad_occ, bad_cpu);
  assert_int_equal(bad_bvh, 0);
  assert_int_equal(bad_packet, 0);
  assert_int_equal(bad_occ, 0);
  assert_int_equal(bad_cpu, 0);
  assert_true(nhit > n / 20);
  free(hb);
  free(hs);
  free(hp);
  free(hq);
  free(hm);
  free(occ);
  free(occ_multi);
  dev_bvh_free(&d);
  return n;
}

static void test_bvh_closest_matches_brute_force(void **state) {
  /* > 100000 random rays over the pool (256^2 grid + box), two triangle soups and a flat
   * grid, plus pinhole and orthographic camera rays (coherent packets, the packet kernel's
   * interval mode): BVH closest hit == brute force (hit/miss and t bitwise; another prim only at an
   * equal t), packet == single-ray, occluded == (closest hit exists), CPU == kernel */
  wl_cl *cl = wl_test_cl(state);
  size_t total = 0;
  mesh m;
  const size_t nmax = 50000;
  wl_ray *rays = malloc(nmax * sizeof *rays);
  assert_non_null(rays);

  mesh_pool(&m);
  const double plo[3] = {-2.5, -0.5, -2.5}, phi[3] = {2.5, 4.5, 2.5};
  random_rays(rays, 12000, plo, phi, 1);
  total += check_scene(cl, &m, rays, 12000, "pool");

  const double eye[3] = {0.3, 4.2, 3.0}, look[3] = {0.0, 0.0, -0.6};
  camera_rays(rays, 128, 128, eye, look, 45.0, 0.0); /* one origin: packets in interval mode */
  total += check_scene(cl, &m, rays, 128 * 128, "pool, pinhole camera");
  mesh_free(&m);

  mesh_soup(&m, 3000, 0.02, 0.5, 2);
  const double oeye[3] = {0.2, 0.5, 3.0}, olook[3] = {0.0, 0.1, 0.0};
  camera_rays(rays, 128, 128, oeye, olook, 0.0, 1.2); /* parallel rays, origins spread */
  total += check_scene(cl, &m, rays, 128 * 128, "soup 3000, orthographic camera");
  mesh_free(&m);

  mesh_soup(&m, 3000, 0.02, 0.5, 2);
  const double slo[3] = {-1.5, -1.5, -1.5}, shi[3] = {1.5, 1.5, 1.5};
  random_rays(rays, nmax, slo, shi, 3);
  total += check_scene(cl, &m, rays, nmax, "soup 3000");
  mesh_free(&m);

  mesh_soup(&m, 6000, 1e-3, 1.0, 4);
  random_rays(rays, 30000, slo, shi, 5);
  total += check_scene(cl, &m, rays, 30000, "soup 6000 mixed sizes");
  mesh_free(&m);

  mesh_init(&m, 48 * 48, 2 * 47 * 47);
  mesh_add_grid(&m, 48, 1.0, 0.5, 0.0); /* exactly planar: flat boxes, exact ties */
  const double glo[3] = {-1.2, -0.5, -1.2}, ghi[3] = {1.2, 1.5, 1.2};
  random_rays(rays, 12000, glo, ghi, 6);
  total += check_scene(cl, &m, rays, 12000, "flat grid");
  mesh_free(&m);

  free(rays);
  assert_true(total >= 100000);
}

/* ---- host invariants ---- */

typedef struct {
  float lo[3], hi[3];
} box3;

/* Walks the subtree of child encoding c: counts triangle lanes, checks ranges and returns the
 * bounds of its triangles; every such box must lie inside `lane_box`. */
static void walk(const wl_bvh *b, const mesh *m, int32_t c, int level, int *visits,
                 int *count, box3 *out, int *max_level) {
  for (int k = 0; k < 3; ++k) {
    out->lo[k] = INFINITY;
    out->hi[k] = -INFINITY;
  }
  if (c == WL_BVH_EMPTY) return;
  if (c < 0) {
    uint32_t enc = ~(uint32_t)c, first = enc >> WL_BVH_LEAF_SHIFT;
    uint32_t np = (enc & ((1u << WL_BVH_LEAF_SHIFT) - 1)) + 1;
    assert_true(first + np <= b->num_packets);
    for (uint32_t p = first; p < first + np; ++p)
      for (int l = 0; l < 4; ++l) {
        const wl_tri4 *pk = &b->packets[p];
        int prim = pk->prim.s[l];
        float v[9] = {pk->v0x.s[l], pk->v0y.s[l], pk->v0z.s[l], pk->v1x.s[l], pk->v1y.s[l],
                      pk->v1z.s[l], pk->v2x.s[l], pk->v2y.s[l], pk->v2z.s[l]};
        int zero = 1;
        for (int k = 0; k < 9; ++k) zero &= v[k] == 0.0f;
        if (prim < 0) {
          assert_true(zero); /* padding: zero vertices, only after the real lanes */
          assert_true(p == first + np - 1);
          continue;
        }
        assert_true((size_t)prim < m->nt);
        count[prim]++;
        const wl_tri *t = &m->tris[prim];
        const float *src[3] = {m->pos[t->v0].s, m->pos[t->v1].s, m->pos[t->v2].s};
        for (int j = 0; j < 3; ++j)
          for (int k = 0; k < 3; ++k) {
            if (!zero) assert_true(v[3 * j + k] == src[j][k]);
            out->lo[k] = fminf(out->lo[k], src[j][k]);
            out->hi[k] = fmaxf(out->hi[k], src[j][k]);
          }
      }
    return;
  }
  assert_true((size_t)c < b->num_nodes);
  assert_true(level <= WL_BVH_MAX_DEPTH + 1);
  if (level > *max_level) *max_level = level;
  visits[c]++;
  const wl_bvh4_node *nd = &b->nodes[c];
  int seen_empty = 0;
  for (int l = 0; l < 4; ++l) {
    box3 sub;
    int32_t ch = nd->child.s[l];
    if (ch == WL_BVH_EMPTY) {
      seen_empty = 1;
      assert_true(nd->min_x.s[l] == INFINITY && nd->max_x.s[l] == -INFINITY);
      continue;
    }
    assert_false(seen_empty); /* lanes are filled from 0 */
    walk(b, m, ch, level + 1, visits, count, &sub, max_level);
    const float lo[3] = {nd->min_x.s[l], nd->min_y.s[l], nd->min_z.s[l]};
    const float hi[3] = {nd->max_x.s[l], nd->max_y.s[l], nd->max_z.s[l]};
    for (int k = 0; k < 3; ++k) {
      assert_true(lo[k] <= sub.lo[k] && sub.hi[k] <= hi[k]);
      out->lo[k] = fminf(out->lo[k], sub.lo[k]);
      out->hi[k] = fmaxf(out->hi[k], sub.hi[k]);
    }
  }
}

static void check_invariants(const mesh *m, const wl_bvh *b) {
  assert_true(b->num_nodes >= 1);
  assert_true(b->num_nodes <= (m->nt ? m->nt : 1));
  int *visits = calloc(b->num_nodes, sizeof *visits), *count = calloc(m->nt + 1, sizeof *count);
  assert_non_null(visits);
  assert_non_null(count);
  box3 all;
  int max_level = 0;
  walk(b, m, 0, 1, visits, count, &all, &max_level);
  for (size_t i = 0; i < b->num_nodes; ++i) assert_int_equal(visits[i], 1); /* a tree */
  for (size_t i = 0; i < m->nt; ++i) assert_int_equal(count[i], 1);       /* one lane each */
  assert_int_equal(max_level, b->depth);
  assert_true(b->depth <= WL_BVH_MAX_DEPTH);
  if (m->nt)
    for (int k = 0; k < 3; ++k) {
      assert_true(b->bmin[k] == all.lo[k]);
      assert_true(b->bmax[k] == all.hi[k]);
    }
  free(visits);
  free(count);
}

static void test_bvh_invariants(void **state) {
  /* pool, soup (leaf sizes 1..32), a 40000-triangle soup built by 1, 2 and 5 threads (same
   * tree, same hits), 100 identical triangles (coincident centroids) and sizes spanning
   * 2^-40..1 (deep SAH trees): every triangle in exactly one lane, boxes contain their
   * subtrees, lanes filled from 0, a tree within WL_BVH_MAX_DEPTH, nodes <= triangles */
  (void)state;
  mesh m;
  wl_bvh b;
  mesh_pool(&m);
  assert_int_equal(wl_bvh_build(m.pos, m.tris, m.nt, &b), 0);
  check_invariants(&m, &b);
  print_message("    pool: %zu tris -> %zu nodes, %zu packets, %zu leaves, depth %d, %.1f ms\n",
                m.nt, b.num_nodes, b.num_packets, b.num_leaves, b.depth, b.build_ms);
  wl_bvh_free(&b);
  wl_bvh_free(&b); /* idempotent */
  wl_bvh_free(NULL);
  mesh_free(&m);

  mesh_soup(&m, 5000, 1e-3, 1.0, 11);
  for (int leaf = 1; leaf <= 32; leaf *= 2) {
    wl_bvh_params p = {0};
    p.max_leaf = leaf;
    assert_int_equal(wl_bvh_build_ex(m.pos, m.tris, m.nt, &p, &b), 0);
    check_invariants(&m, &b);
    wl_bvh_free(&b);
  }
  mesh_free(&m);

  /* threads: the same tree (up to array order) with 1, 2 and 5 workers */
  mesh_soup(&m, 40000, 1e-3, 0.2, 12);
  wl_bvh bt[3];
  const int threads[3] = {1, 2, 5};
  for (int k = 0; k < 3; ++k) {
    wl_bvh_params p = {0};
    p.threads = threads[k];
    assert_int_equal(wl_bvh_build_ex(m.pos, m.tris, m.nt, &p, &bt[k]), 0);
    check_invariants(&m, &bt[k]);
    assert_int_equal(bt[k].num_nodes, bt[0].num_nodes);
    assert_int_equal(bt[k].num_packets, bt[0].num_packets);
    assert_int_equal(bt[k].depth, bt[0].depth);
  }
  uint64_t seed = 77;
  for (int i = 0; i < 3000; ++i) {
    float o[3], d[3];
    for (int k = 0; k < 3; ++k) {
      o[k] = (float)(3.0 * wl_test_rand(&seed) - 1.5);
      d[k] = (float)(2.0 * wl_test_rand(&seed) - 1.0);
    }
    wl_hit h0, h;
    wl_bvh_closest_cpu(&bt[0], o, d, INFINITY, &h0);
    for (int k = 1; k < 3; ++k) {
      wl_bvh_closest_cpu(&bt[k], o, d, INFINITY, &h);
      assert_true(same_hit(&h, &h0));
    }
  }
  for (int k = 0; k < 3; ++k) wl_bvh_free(&bt[k]);
  mesh_free(&m);

  mesh_init(&m, 3, 100);
  mesh_v(&m, 0, 0, 0);
  mesh_v(&m, 1, 0, 0);
  mesh_v(&m, 0, 1, 0);
  for (int i = 0; i < 100; ++i) mesh_t(&m, 0, 1, 2);
  assert_int_equal(wl_bvh_build(m.pos, m.tris, m.nt, &b), 0);
  check_invariants(&m, &b);
  wl_bvh_free(&b);
  mesh_free(&m);

  mesh_init(&m, 3 * 4000, 4000);
  for (int i = 0; i < 4000; ++i) { /* nested scales: SAH keeps peeling one triangle off */
    double s = ldexp(1.0, -(i % 40)), x = s * (1 + (i / 40) % 10);
    size_t v0 = mesh_v(&m, x, 0, 0);
    mesh_v(&m, x + s * 0.5, 0, s * 0.1);
    mesh_v(&m, x, s * 0.5, s * 0.2);
    mesh_t(&m, v0, v0 + 1, v0 + 2);
  }
  assert_int_equal(wl_bvh_build(m.pos, m.tris, m.nt, &b), 0);
  check_invariants(&m, &b);
  wl_bvh_free(&b);
  mesh_free(&m);
}

static void test_bvh_empty_and_single(void **state) {
  /* 0 triangles: one root with empty lanes, every ray misses (kernel and CPU); 1 triangle:
   * root lane 0 is a one-packet leaf, hit on the device and on the CPU with equal t */
  wl_cl *cl = wl_test_cl(state);
  mesh m;
  mesh_init(&m, 3, 1);
  dev_bvh d;
  dev_bvh_build(cl, &m, &d);
  assert_int_equal(d.bvh.num_nodes, 1);
  assert_int_equal(d.bvh.num_packets, 0);
  for (int l = 0; l < 4; ++l) assert_int_equal(d.bvh.nodes[0].child.s[l], WL_BVH_EMPTY);
  wl_ray rays[64];
  wl_hit hits[64], hp[64];
  const double lo[3] = {-1, -1, -1}, hi[3] = {1, 1, 1};
  random_rays(rays, 64, lo, hi, 8);
  trace(&d, "geom_closest", rays, 64, hits);
  trace(&d, "geom_closest_packet", rays, 64, hp);
  for (int i = 0; i < 64; ++i) {
    wl_hit hc;
    assert_int_equal(hits[i].prim, -1);
    assert_int_equal(hp[i].prim, -1);
    assert_int_equal(wl_bvh_closest_cpu(&d.bvh, rays[i].org.s, rays[i].dir.s, INFINITY, &hc), 0);
  }
  dev_bvh_free(&d);

  mesh_v(&m, -1, -1, 0);
  mesh_v(&m, 1, -1, 0);
  mesh_v(&m, 0, 1, 0);
  mesh_t(&m, 0, 1, 2);
  dev_bvh_build(cl, &m, &d);
  assert_int_equal(d.bvh.num_nodes, 1);
  assert_int_equal(d.bvh.num_packets, 1);
  assert_true(d.bvh.nodes[0].child.s[0] < 0 && d.bvh.nodes[0].child.s[0] != WL_BVH_EMPTY);
  check_invariants(&m, &d.bvh);
  for (int i = 0; i < 64; ++i) {
    const double o[3] = {0.1 * (i % 7) - 0.3, 0.05 * (i % 5) - 0.1, i % 2 ? 2.0 : -3.0};
    const double dir[3] = {0.01 * (i % 3), 0.0, i % 2 ? -1.0 : 1.0};
    set_ray(&rays[i], o, dir, INFINITY);
  }
  trace(&d, "geom_closest", rays, 64, hits);
  trace(&d, "geom_closest_packet", rays, 64, hp);
  for (int i = 0; i < 64; ++i) {
    wl_hit hc;
    assert_int_equal(hits[i].prim, 0);
    assert_true(same_hit(&hp[i], &hits[i]));
    assert_int_equal(wl_bvh_closest_cpu(&d.bvh, rays[i].org.s, rays[i].dir.s, INFINITY, &hc), 1);
    assert_true(same_hit(&hc, &hits[i]));
    float want = i % 2 ? 2.0f : 3.0f;
    assert_float_equal(hits[i].t, want, 1e-5f);
  }
  dev_bvh_free(&d);
  mesh_free(&m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_bvh_invariants),
      cmocka_unit_test(test_bvh_empty_and_single),
      cmocka_unit_test(test_bvh_tri_edge_cases),
      cmocka_unit_test(test_bvh_tri_random_matches_double),
      cmocka_unit_test(test_bvh_watertight_fan_and_grid),
      cmocka_unit_test(test_bvh_watertight_closed_sphere),
      cmocka_unit_test(test_bvh_closest_matches_brute_force),
  };
  return cmocka_run_group_tests_name("bvh", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
