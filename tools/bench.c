/* bench.c: wl_bench, performance figures of waterlight printed as one table.
 *
 * Each bench_* function measures one thing and adds rows (name, median, unit, note) with
 * bench_row(); main() runs them in order and prints the table at the end. Timings are
 * medians of --runs runs (default 5) after one warm-up run.
 *
 *   bench_build       BVH build of the pool scene (wl_bvh_build), ms
 *   bench_trace       our kernel (geom_closest) on primary and incoherent rays, Mrays/s,
 *                     wall time of enqueue + clFinish, rays already on the device
 *   bench_embree      Embree 3 on the same rays, 2 pthreads (one per core), the fastest of
 *                     rtcIntersect1/4/8/16; ours/Embree ratios
 *
 * Scene: scenes/pool.json through wl_scene_load() when the loader and the file exist, else
 * the same geometry generated here (floor, four walls, a 256x256 wavy water grid at y = 1.5,
 * a 0.6 m light quad at y = 4: 130062 triangles). Primary rays: pinhole at (0, 4.2, 3)
 * looking at (0, 0, -0.6), vertical fov 45 degrees, one ray through each pixel centre.
 * Incoherent rays: one cosine-distributed bounce from each primary hit about the geometric
 * normal facing the incoming ray, origin offset as in Waechter & Binder (Ray Tracing Gems,
 * ch. 6); pixels whose primary ray escaped reuse the next hit pixel with fresh random numbers.
 *
 * Usage: wl_bench [--runs N] [--size WxH] [--wg N] [--sweep] [--no-embree]
 *   --sweep adds rows for work-group sizes and leaf sizes.
 */
#define _POSIX_C_SOURCE 200809L
#include <embree3/rtcore.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "cl_util.h"
#include "scene.h"

/* The scene loader is another module; the bench falls back to generated geometry when it is
 * not linked in or scenes/pool.json is missing. */
extern int wl_scene_load(const char *path, const char *const *sets, int nsets, wl_scene *out,
                         char *err, size_t errn) __attribute__((weak));
extern void wl_scene_free(wl_scene *s) __attribute__((weak));

#define BENCH_MAX_ROWS 128
#define BENCH_DEFAULT_WG 64

typedef struct {
  char name[64];
  double value;
  char unit[16];
  char note[160];
} bench_row_t;

static bench_row_t g_rows[BENCH_MAX_ROWS];
static int g_nrows;

static void bench_row(const char *name, double value, const char *unit, const char *fmt, ...) {
  if (g_nrows >= BENCH_MAX_ROWS) return;
  bench_row_t *r = &g_rows[g_nrows++];
  snprintf(r->name, sizeof r->name, "%s", name);
  r->value = value;
  snprintf(r->unit, sizeof r->unit, "%s", unit);
  r->note[0] = 0;
  if (fmt) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->note, sizeof r->note, fmt, ap);
    va_end(ap);
  }
}

static void bench_print_table(FILE *f) {
  fprintf(f, "\n%-34s %12s %-8s %s\n", "measurement", "median", "unit", "notes");
  for (int i = 0; i < 34 + 1 + 12 + 1 + 8 + 1 + 30; ++i) fputc('-', f);
  fputc('\n', f);
  for (int i = 0; i < g_nrows; ++i)
    fprintf(f, "%-34s %12.3f %-8s %s\n", g_rows[i].name, g_rows[i].value, g_rows[i].unit,
            g_rows[i].note);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double median(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static uint64_t splitmix(uint64_t *s) {
  uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
static float rand01(uint64_t *s) { return (float)(splitmix(s) >> 40) * (1.0f / 16777216.0f); }

/* ---- scene ---- */

typedef struct {
  wl_f4 *pos;
  size_t num_verts;
  wl_tri *tris;
  size_t num_tris;
  char source[96];
  wl_scene scene; /* owns the arrays when loaded from a file */
  int from_file;
} bench_mesh;

static void mesh_vertex(bench_mesh *m, float x, float y, float z) {
  wl_f4 *p = &m->pos[m->num_verts++];
  p->s[0] = x;
  p->s[1] = y;
  p->s[2] = z;
  p->s[3] = 0.0f;
}

static void mesh_tri(bench_mesh *m, size_t a, size_t b, size_t c) {
  wl_tri *t = &m->tris[m->num_tris++];
  t->v0 = (wl_u32)a;
  t->v1 = (wl_u32)b;
  t->v2 = (wl_u32)c;
  t->mat = 0;
}

static void mesh_quad(bench_mesh *m, const float p[4][3]) {
  size_t b = m->num_verts;
  for (int k = 0; k < 4; ++k) mesh_vertex(m, p[k][0], p[k][1], p[k][2]);
  mesh_tri(m, b, b + 1, b + 2);
  mesh_tri(m, b, b + 2, b + 3);
}

/* The pool: floor, four walls, water grid (n x n vertices), light quad. */
static int bench_pool_generate(bench_mesh *m, int n) {
  size_t nv = 6 * 4 + (size_t)n * (size_t)n, nt = 12 + 2 * (size_t)(n - 1) * (size_t)(n - 1);
  memset(m, 0, sizeof *m);
  m->pos = malloc(nv * sizeof *m->pos);
  m->tris = malloc(nt * sizeof *m->tris);
  if (!m->pos || !m->tris) return WL_ERR_NOMEM;
  const float floor_q[4][3] = {{-2, 0, -2}, {2, 0, -2}, {2, 0, 2}, {-2, 0, 2}};
  const float wall_q[4][4][3] = {
      {{-2, 0, -2}, {2, 0, -2}, {2, 2, -2}, {-2, 2, -2}},
      {{2, 0, -2}, {2, 0, 2}, {2, 2, 2}, {2, 2, -2}},
      {{2, 0, 2}, {-2, 0, 2}, {-2, 2, 2}, {2, 2, 2}},
      {{-2, 0, 2}, {-2, 0, -2}, {-2, 2, -2}, {-2, 2, 2}}};
  const float light_q[4][3] = {{0.3f, 4, 0.1f}, {0.3f, 4, 0.7f}, {0.9f, 4, 0.7f}, {0.9f, 4, 0.1f}};
  mesh_quad(m, floor_q);
  for (int w = 0; w < 4; ++w) mesh_quad(m, wall_q[w]);
  size_t g = m->num_verts;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      float x = -2.0f + 4.0f * (float)i / (float)(n - 1);
      float z = -2.0f + 4.0f * (float)j / (float)(n - 1);
      float y = 1.5f + 0.02f * sinf(5.0f * x + 1.0f) * cosf(4.0f * z) + 0.01f * sinf(13.0f * (x + z));
      mesh_vertex(m, x, y, z);
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      size_t a = g + (size_t)j * (size_t)n + (size_t)i;
      mesh_tri(m, a, a + (size_t)n, a + 1);
      mesh_tri(m, a + 1, a + (size_t)n, a + (size_t)n + 1);
    }
  mesh_quad(m, light_q);
  snprintf(m->source, sizeof m->source, "generated pool (%d^2 grid)", n);
  return 0;
}

static int bench_load_pool(bench_mesh *m) {
  if (wl_scene_load && wl_scene_free) {
    char err[256] = "";
    wl_scene sc;
    memset(&sc, 0, sizeof sc);
    if (wl_scene_load("scenes/pool.json", NULL, 0, &sc, err, sizeof err) == 0 && sc.num_tris) {
      memset(m, 0, sizeof *m);
      m->scene = sc;
      m->from_file = 1;
      m->pos = sc.pos;
      m->num_verts = sc.num_verts;
      m->tris = sc.tris;
      m->num_tris = sc.num_tris;
      snprintf(m->source, sizeof m->source, "scenes/pool.json");
      return 0;
    }
    wl_scene_free(&sc);
  }
  return bench_pool_generate(m, 256);
}

static void bench_mesh_free(bench_mesh *m) {
  if (m->from_file) wl_scene_free(&m->scene);
  else {
    free(m->pos);
    free(m->tris);
  }
  memset(m, 0, sizeof *m);
}

/* ---- rays ---- */

static void v3_norm(float v[3]) {
  float l = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  for (int k = 0; k < 3; ++k) v[k] /= l;
}

static void v3_cross(const float a[3], const float b[3], float c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

static void bench_rays_primary(wl_ray *rays, int w, int h) {
  const float pos[3] = {0.0f, 4.2f, 3.0f}, look[3] = {0.0f, 0.0f, -0.6f}, up[3] = {0, 1, 0};
  float fw[3], fu[3], fv[3];
  for (int k = 0; k < 3; ++k) fw[k] = look[k] - pos[k];
  v3_norm(fw);
  v3_cross(fw, up, fu);
  v3_norm(fu);
  v3_cross(fu, fw, fv);
  float th = tanf(0.5f * 45.0f * 3.14159265f / 180.0f), aspect = (float)w / (float)h;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float sx = (2.0f * ((float)x + 0.5f) / (float)w - 1.0f) * th * aspect;
      float sy = (1.0f - 2.0f * ((float)y + 0.5f) / (float)h) * th;
      float d[3];
      for (int k = 0; k < 3; ++k) d[k] = fw[k] + sx * fu[k] + sy * fv[k];
      v3_norm(d);
      wl_ray *r = &rays[(size_t)y * (size_t)w + (size_t)x];
      for (int k = 0; k < 3; ++k) {
        r->org.s[k] = pos[k];
        r->dir.s[k] = d[k];
      }
      r->org.s[3] = 0.0f;
      r->dir.s[3] = INFINITY;
    }
}

static float int_as_float(int32_t i) {
  float f;
  memcpy(&f, &i, 4);
  return f;
}
static int32_t float_as_int(float f) {
  int32_t i;
  memcpy(&i, &f, 4);
  return i;
}

/* Waechter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection". */
static void offset_ray(const float p[3], const float n[3], float out[3]) {
  const float origin = 1.0f / 32.0f, float_scale = 1.0f / 65536.0f, int_scale = 256.0f;
  for (int k = 0; k < 3; ++k) {
    int32_t of = (int32_t)(int_scale * n[k]);
    float pi = int_as_float(float_as_int(p[k]) + (p[k] < 0.0f ? -of : of));
    out[k] = fabsf(p[k]) < origin ? p[k] + float_scale * n[k] : pi;
  }
}

/* One cosine-distributed bounce per pixel from the primary hits. */
static void bench_rays_incoherent(const bench_mesh *m, const wl_ray *prim, const wl_hit *hits,
                                  size_t n, wl_ray *out) {
  size_t nhit = 0;
  for (size_t i = 0; i < n; ++i) nhit += hits[i].prim >= 0;
  size_t src = 0;
  for (size_t i = 0; i < n; ++i) {
    uint64_t seed = 0x1234567ull + i * 0x9e3779b97f4a7c15ull;
    size_t j = i;
    if (hits[j].prim < 0) { /* escaped: reuse the next hit pixel */
      if (!nhit) {
        out[i] = prim[i];
        continue;
      }
      while (hits[src % n].prim < 0) ++src;
      j = src % n;
      ++src;
    }
    const wl_tri *t = &m->tris[hits[j].prim];
    const float *a = m->pos[t->v0].s, *b = m->pos[t->v1].s, *c = m->pos[t->v2].s;
    float u = hits[j].u, v = hits[j].v, p[3], e1[3], e2[3], nn[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = (1.0f - u - v) * a[k] + u * b[k] + v * c[k];
      e1[k] = b[k] - a[k];
      e2[k] = c[k] - a[k];
    }
    v3_cross(e1, e2, nn);
    v3_norm(nn);
    const float *d = prim[j].dir.s;
    if (nn[0] * d[0] + nn[1] * d[1] + nn[2] * d[2] > 0.0f)
      for (int k = 0; k < 3; ++k) nn[k] = -nn[k];
    /* orthonormal basis (Duff et al. 2017) */
    float sign = copysignf(1.0f, nn[2]);
    float aa = -1.0f / (sign + nn[2]), bb = nn[0] * nn[1] * aa;
    float tx[3] = {1.0f + sign * nn[0] * nn[0] * aa, sign * bb, -sign * nn[0]};
    float ty[3] = {bb, sign + nn[1] * nn[1] * aa, -nn[1]};
    float r1 = rand01(&seed), r2 = rand01(&seed);
    float phi = 6.28318531f * r1, r = sqrtf(r2), lz = sqrtf(fmaxf(0.0f, 1.0f - r2));
    float lx = r * cosf(phi), ly = r * sinf(phi), dir[3], org[3];
    for (int k = 0; k < 3; ++k) dir[k] = lx * tx[k] + ly * ty[k] + lz * nn[k];
    v3_norm(dir);
    offset_ray(p, nn, org);
    for (int k = 0; k < 3; ++k) {
      out[i].org.s[k] = org[k];
      out[i].dir.s[k] = dir[k];
    }
    out[i].org.s[3] = 0.0f;
    out[i].dir.s[3] = INFINITY;
  }
}

/* ---- BVH build ---- */

static int bench_build(const bench_mesh *m, int runs, const wl_bvh_params *params,
                       const char *name, wl_bvh *keep) {
  double ms[64];
  if (runs > 64) runs = 64;
  for (int i = 0; i <= runs; ++i) { /* run 0 warms caches and page tables */
    wl_bvh b;
    int e = wl_bvh_build_ex(m->pos, m->tris, m->num_tris, params, &b);
    if (e) return e;
    if (i) ms[i - 1] = b.build_ms;
    if (i == runs && keep) *keep = b;
    else wl_bvh_free(&b);
  }
  double med = median(ms, runs);
  if (keep)
    bench_row(name, med, "ms", "%zu tris, %zu nodes, %zu packets (%.0f%% lanes used), depth %d",
              m->num_tris, keep->num_nodes, keep->num_packets,
              100.0 * (double)m->num_tris / (4.0 * (double)(keep->num_packets ? keep->num_packets : 1)),
              keep->depth);
  else
    bench_row(name, med, "ms", NULL);
  return 0;
}

/* ---- our kernel ---- */

typedef struct {
  wl_cl *cl;
  cl_kernel k_closest;
  cl_mem nodes_buf, packets_buf;
  size_t nodes_bytes, packets_bytes;
} bench_ours_ctx;

static cl_int bench_ours_upload(bench_ours_ctx *o, const wl_bvh *b) {
  cl_int err = CL_SUCCESS;
  wl_cl_release(o->cl, &o->nodes_buf, o->nodes_bytes);
  wl_cl_release(o->cl, &o->packets_buf, o->packets_bytes);
  o->nodes_bytes = b->num_nodes * sizeof *b->nodes;
  o->packets_bytes = b->num_packets * sizeof *b->packets;
  CL_CHECK(wl_cl_buffer(o->cl, CL_MEM_READ_ONLY, o->nodes_bytes, b->nodes, &o->nodes_buf));
  CL_CHECK(wl_cl_buffer(o->cl, CL_MEM_READ_ONLY, o->packets_bytes, b->packets, &o->packets_buf));
  return CL_SUCCESS;
fail:
  return err;
}

/* Median Mrays/s of geom_closest over n rays; hits copied to `hits` when not NULL. */
static cl_int bench_ours_trace(bench_ours_ctx *o, const wl_ray *rays, size_t n, size_t wg,
                               int runs, wl_hit *hits, double *mrays) {
  cl_int err = CL_SUCCESS;
  cl_mem rays_buf = NULL, hits_buf = NULL;
  double t[64];
  if (runs > 64) runs = 64;
  cl_uint nn = (cl_uint)n;
  CL_CHECK(wl_cl_buffer(o->cl, CL_MEM_READ_ONLY, n * sizeof *rays, rays, &rays_buf));
  CL_CHECK(wl_cl_buffer(o->cl, CL_MEM_WRITE_ONLY, n * sizeof(wl_hit), NULL, &hits_buf));
  CL_CHECK(wl_cl_args(o->k_closest, 5, WL_ARG(o->nodes_buf), WL_ARG(o->packets_buf),
                      WL_ARG(rays_buf), WL_ARG(hits_buf), WL_ARG(nn)));
  for (int i = 0; i <= runs; ++i) {
    CL_CHECK(clFinish(o->cl->queue));
    double t0 = wl_now();
    CL_CHECK(wl_cl_run1d(o->cl, o->k_closest, n, wg));
    CL_CHECK(clFinish(o->cl->queue));
    if (i) t[i - 1] = wl_now() - t0;
  }
  *mrays = (double)n / median(t, runs) * 1e-6;
  if (hits)
    CL_CHECK(clEnqueueReadBuffer(o->cl->queue, hits_buf, CL_TRUE, 0, n * sizeof(wl_hit), hits, 0,
                                 NULL, NULL));
fail:
  wl_cl_release(o->cl, &rays_buf, n * sizeof *rays);
  wl_cl_release(o->cl, &hits_buf, n * sizeof(wl_hit));
  return err;
}

/* ---- Embree ---- */

typedef struct {
  RTCScene scene;
  const wl_ray *rays;
  wl_hit *hits;
  size_t n;
  int width; /* 1, 4, 8, 16 */
  int coherent;
  atomic_size_t next;
} embree_job;

#define EMBREE_CHUNK 256

static void embree_fill_hit(wl_hit *h, float tfar, unsigned geom, unsigned prim, float u,
                            float v) {
  int hit = geom != RTC_INVALID_GEOMETRY_ID;
  h->t = hit ? tfar : INFINITY;
  h->u = hit ? u : 0.0f;
  h->v = hit ? v : 0.0f;
  h->prim = hit ? (wl_i32)prim : -1;
}

static void *embree_worker(void *arg) {
  embree_job *j = arg;
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = j->coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                          : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  for (;;) {
    size_t b = atomic_fetch_add(&j->next, EMBREE_CHUNK);
    if (b >= j->n) break;
    size_t e = b + EMBREE_CHUNK < j->n ? b + EMBREE_CHUNK : j->n;
    if (j->width == 1) {
      for (size_t i = b; i < e; ++i) {
        struct RTCRayHit rh;
        const wl_ray *r = &j->rays[i];
        rh.ray.org_x = r->org.s[0];
        rh.ray.org_y = r->org.s[1];
        rh.ray.org_z = r->org.s[2];
        rh.ray.tnear = 0.0f;
        rh.ray.dir_x = r->dir.s[0];
        rh.ray.dir_y = r->dir.s[1];
        rh.ray.dir_z = r->dir.s[2];
        rh.ray.time = 0.0f;
        rh.ray.tfar = r->dir.s[3];
        rh.ray.mask = 0xffffffffu;
        rh.ray.id = 0;
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(j->scene, &ctx, &rh);
        if (j->hits)
          embree_fill_hit(&j->hits[i], rh.ray.tfar, rh.hit.geomID, rh.hit.primID, rh.hit.u,
                          rh.hit.v);
      }
      continue;
    }
    const int w = j->width;
    for (size_t i0 = b; i0 < e; i0 += (size_t)w) {
      struct RTCRayHit16 rh; /* also used for 4 and 8: the SoA arrays are long enough */
      int valid[16];
      int cnt = (int)(e - i0 < (size_t)w ? e - i0 : (size_t)w);
      for (int l = 0; l < w; ++l) {
        const wl_ray *r = &j->rays[i0 + (size_t)(l < cnt ? l : 0)];
        valid[l] = l < cnt ? -1 : 0;
        rh.ray.org_x[l] = r->org.s[0];
        rh.ray.org_y[l] = r->org.s[1];
        rh.ray.org_z[l] = r->org.s[2];
        rh.ray.tnear[l] = 0.0f;
        rh.ray.dir_x[l] = r->dir.s[0];
        rh.ray.dir_y[l] = r->dir.s[1];
        rh.ray.dir_z[l] = r->dir.s[2];
        rh.ray.time[l] = 0.0f;
        rh.ray.tfar[l] = r->dir.s[3];
        rh.ray.mask[l] = 0xffffffffu;
        rh.ray.id[l] = 0;
        rh.ray.flags[l] = 0;
        rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
      }
      /* RTCRayHit4/8 have the same member order with shorter arrays: repack by width */
      if (w == 16) {
        rtcIntersect16(valid, j->scene, &ctx, &rh);
        if (j->hits)
          for (int l = 0; l < cnt; ++l)
            embree_fill_hit(&j->hits[i0 + (size_t)l], rh.ray.tfar[l], rh.hit.geomID[l],
                            rh.hit.primID[l], rh.hit.u[l], rh.hit.v[l]);
      } else if (w == 8) {
        struct RTCRayHit8 r8;
        for (int l = 0; l < 8; ++l) {
          r8.ray.org_x[l] = rh.ray.org_x[l];
          r8.ray.org_y[l] = rh.ray.org_y[l];
          r8.ray.org_z[l] = rh.ray.org_z[l];
          r8.ray.tnear[l] = 0.0f;
          r8.ray.dir_x[l] = rh.ray.dir_x[l];
          r8.ray.dir_y[l] = rh.ray.dir_y[l];
          r8.ray.dir_z[l] = rh.ray.dir_z[l];
          r8.ray.time[l] = 0.0f;
          r8.ray.tfar[l] = rh.ray.tfar[l];
          r8.ray.mask[l] = 0xffffffffu;
          r8.ray.id[l] = 0;
          r8.ray.flags[l] = 0;
          r8.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
          r8.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect8(valid, j->scene, &ctx, &r8);
        if (j->hits)
          for (int l = 0; l < cnt; ++l)
            embree_fill_hit(&j->hits[i0 + (size_t)l], r8.ray.tfar[l], r8.hit.geomID[l],
                            r8.hit.primID[l], r8.hit.u[l], r8.hit.v[l]);
      } else {
        struct RTCRayHit4 r4;
        for (int l = 0; l < 4; ++l) {
          r4.ray.org_x[l] = rh.ray.org_x[l];
          r4.ray.org_y[l] = rh.ray.org_y[l];
          r4.ray.org_z[l] = rh.ray.org_z[l];
          r4.ray.tnear[l] = 0.0f;
          r4.ray.dir_x[l] = rh.ray.dir_x[l];
          r4.ray.dir_y[l] = rh.ray.dir_y[l];
          r4.ray.dir_z[l] = rh.ray.dir_z[l];
          r4.ray.time[l] = 0.0f;
          r4.ray.tfar[l] = rh.ray.tfar[l];
          r4.ray.mask[l] = 0xffffffffu;
          r4.ray.id[l] = 0;
          r4.ray.flags[l] = 0;
          r4.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
          r4.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect4(valid, j->scene, &ctx, &r4);
        if (j->hits)
          for (int l = 0; l < cnt; ++l)
            embree_fill_hit(&j->hits[i0 + (size_t)l], r4.ray.tfar[l], r4.hit.geomID[l],
                            r4.hit.primID[l], r4.hit.u[l], r4.hit.v[l]);
      }
    }
  }
  return NULL;
}

/* Median Mrays/s of Embree over n rays with `threads` pthreads and packet width w. */
static int bench_embree_trace(RTCScene scene, const wl_ray *rays, size_t n, int w, int coherent,
                              int threads, int runs, wl_hit *hits, double *mrays) {
  double t[64];
  if (runs > 64) runs = 64;
  if (threads > 16) threads = 16;
  for (int i = 0; i <= runs; ++i) {
    embree_job job;
    job.scene = scene;
    job.rays = rays;
    job.hits = i == runs ? hits : NULL;
    job.n = n;
    job.width = w;
    job.coherent = coherent;
    atomic_init(&job.next, 0);
    pthread_t th[16];
    double t0 = wl_now();
    for (int k = 0; k < threads; ++k)
      if (pthread_create(&th[k], NULL, embree_worker, &job)) return WL_ERR_INTERNAL;
    for (int k = 0; k < threads; ++k) pthread_join(th[k], NULL);
    if (i) t[i - 1] = wl_now() - t0;
  }
  *mrays = (double)n / median(t, runs) * 1e-6;
  return 0;
}

static RTCScene embree_scene(RTCDevice dev, const bench_mesh *m, enum RTCBuildQuality q,
                             double *build_ms) {
  double t0 = wl_now();
  RTCScene sc = rtcNewScene(dev);
  rtcSetSceneBuildQuality(sc, q);
  RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetGeometryBuildQuality(g, q);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, m->pos, 0,
                             sizeof(wl_f4), m->num_verts);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, m->tris, 0,
                             sizeof(wl_tri), m->num_tris);
  rtcCommitGeometry(g);
  rtcAttachGeometry(sc, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(sc);
  *build_ms = (wl_now() - t0) * 1e3;
  return sc;
}

/* Hit/miss disagreements and relative t differences of two hit arrays. */
static void compare_hits(const wl_hit *a, const wl_hit *b, size_t n, size_t *hitmiss,
                         size_t *tdiff) {
  *hitmiss = *tdiff = 0;
  for (size_t i = 0; i < n; ++i) {
    if ((a[i].prim < 0) != (b[i].prim < 0)) ++*hitmiss;
    else if (a[i].prim >= 0 && fabsf(a[i].t - b[i].t) > 1e-4f * fabsf(b[i].t)) ++*tdiff;
  }
}

/* ---- main ---- */

typedef struct {
  int runs, width, height, sweep, embree;
  size_t wg;
} bench_opts;

static int parse_args(int argc, char **argv, bench_opts *o) {
  o->runs = 5;
  o->width = o->height = 500;
  o->sweep = 0;
  o->embree = 1;
  o->wg = BENCH_DEFAULT_WG;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--runs") && i + 1 < argc) o->runs = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--size") && i + 1 < argc) {
      if (sscanf(argv[++i], "%dx%d", &o->width, &o->height) != 2) return WL_ERR_ARGS;
    } else if (!strcmp(argv[i], "--wg") && i + 1 < argc) o->wg = (size_t)atoi(argv[++i]);
    else if (!strcmp(argv[i], "--sweep")) o->sweep = 1;
    else if (!strcmp(argv[i], "--no-embree")) o->embree = 0;
    else {
      fprintf(stderr, "usage: wl_bench [--runs N] [--size WxH] [--wg N] [--sweep] [--no-embree]\n");
      return WL_ERR_ARGS;
    }
  }
  if (o->runs < 1 || o->runs > 63 || o->width < 1 || o->height < 1 || o->wg < 1)
    return WL_ERR_ARGS;
  return 0;
}

int main(int argc, char **argv) {
  bench_opts opt;
  if (parse_args(argc, argv, &opt)) return 2;
  int rc = 1;
  cl_int err = CL_SUCCESS;
  bench_mesh mesh;
  memset(&mesh, 0, sizeof mesh);
  wl_bvh bvh;
  memset(&bvh, 0, sizeof bvh);
  bench_ours_ctx ours;
  memset(&ours, 0, sizeof ours);
  size_t n = (size_t)opt.width * (size_t)opt.height;
  wl_ray *prim = malloc(n * sizeof *prim), *inco = malloc(n * sizeof *inco);
  wl_hit *hits = malloc(n * sizeof *hits), *hits_ref = malloc(n * sizeof *hits_ref);
  RTCDevice dev = NULL;
  if (!prim || !inco || !hits || !hits_ref) goto fail;
  if (bench_load_pool(&mesh)) goto fail;
  fprintf(stderr, "wl_bench: scene %s: %zu triangles; %dx%d rays, median of %d runs\n",
          mesh.source, mesh.num_tris, opt.width, opt.height, opt.runs);

  if (bench_build(&mesh, opt.runs, NULL, "bvh build (pool)", &bvh)) goto fail;

  CL_CHECK(wl_cl_create(-1, NULL, &ours.cl));
  {
    cl_program p;
    CL_CHECK(wl_cl_program(ours.cl, "geom_test.cl", "", &p));
    CL_CHECK(wl_cl_kernel(ours.cl, p, "geom_closest", &ours.k_closest));
  }
  CL_CHECK(bench_ours_upload(&ours, &bvh));
  fprintf(stderr, "wl_bench: device %s\n", ours.cl->device_name);

  bench_rays_primary(prim, opt.width, opt.height);
  double ours_p = 0, ours_i = 0;
  CL_CHECK(bench_ours_trace(&ours, prim, n, opt.wg, opt.runs, hits, &ours_p));
  size_t nhit = 0;
  for (size_t i = 0; i < n; ++i) nhit += hits[i].prim >= 0;
  bench_rays_incoherent(&mesh, prim, hits, n, inco);
  bench_row("ours primary", ours_p, "Mrays/s", "geom_closest, wg %zu, %zu rays, %.1f%% hit",
            opt.wg, n, 100.0 * (double)nhit / (double)n);
  CL_CHECK(bench_ours_trace(&ours, inco, n, opt.wg, opt.runs, hits, &ours_i));
  nhit = 0;
  for (size_t i = 0; i < n; ++i) nhit += hits[i].prim >= 0;
  bench_row("ours incoherent", ours_i, "Mrays/s", "geom_closest, wg %zu, %zu rays, %.1f%% hit",
            opt.wg, n, 100.0 * (double)nhit / (double)n);

  if (opt.sweep) {
    static const size_t wgs[] = {8, 16, 32, 64, 128, 256};
    for (size_t k = 0; k < sizeof wgs / sizeof wgs[0]; ++k) {
      double mp, mi;
      char name[64];
      CL_CHECK(bench_ours_trace(&ours, prim, n, wgs[k], opt.runs, NULL, &mp));
      CL_CHECK(bench_ours_trace(&ours, inco, n, wgs[k], opt.runs, NULL, &mi));
      snprintf(name, sizeof name, "sweep wg %zu primary", wgs[k]);
      bench_row(name, mp, "Mrays/s", NULL);
      snprintf(name, sizeof name, "sweep wg %zu incoherent", wgs[k]);
      bench_row(name, mi, "Mrays/s", NULL);
    }
    static const int leaves[] = {4, 8, 12, 16};
    for (size_t k = 0; k < sizeof leaves / sizeof leaves[0]; ++k) {
      wl_bvh_params bp = {0};
      wl_bvh b2;
      bp.max_leaf = leaves[k];
      char name[64];
      snprintf(name, sizeof name, "sweep leaf %d build", leaves[k]);
      if (bench_build(&mesh, opt.runs, &bp, name, &b2)) goto fail;
      CL_CHECK(bench_ours_upload(&ours, &b2));
      double mp, mi;
      CL_CHECK(bench_ours_trace(&ours, prim, n, opt.wg, opt.runs, NULL, &mp));
      CL_CHECK(bench_ours_trace(&ours, inco, n, opt.wg, opt.runs, NULL, &mi));
      snprintf(name, sizeof name, "sweep leaf %d primary", leaves[k]);
      bench_row(name, mp, "Mrays/s", NULL);
      snprintf(name, sizeof name, "sweep leaf %d incoherent", leaves[k]);
      bench_row(name, mi, "Mrays/s", NULL);
      wl_bvh_free(&b2);
    }
    CL_CHECK(bench_ours_upload(&ours, &bvh));
  }

  if (opt.embree) {
    dev = rtcNewDevice("threads=2");
    if (!dev) goto fail;
    double ems;
    RTCScene sc = embree_scene(dev, &mesh, RTC_BUILD_QUALITY_MEDIUM, &ems);
    bench_row("embree build (medium, 2 thr)", ems, "ms", "single run, for reference");
    static const int widths[] = {1, 4, 8, 16};
    double best_p = 0, best_i = 0;
    int wp = 0, wi = 0;
    for (size_t k = 0; k < 4; ++k) {
      double mp, mi;
      if (bench_embree_trace(sc, prim, n, widths[k], 1, 2, opt.runs, NULL, &mp)) goto fail;
      if (bench_embree_trace(sc, inco, n, widths[k], 0, 2, opt.runs, NULL, &mi)) goto fail;
      if (mp > best_p) { best_p = mp; wp = widths[k]; }
      if (mi > best_i) { best_i = mi; wi = widths[k]; }
      if (opt.sweep) {
        char name[64];
        snprintf(name, sizeof name, "embree rtcIntersect%d primary", widths[k]);
        bench_row(name, mp, "Mrays/s", NULL);
        snprintf(name, sizeof name, "embree rtcIntersect%d incoherent", widths[k]);
        bench_row(name, mi, "Mrays/s", NULL);
      }
    }
    size_t hm, td;
    double dummy;
    if (bench_embree_trace(sc, prim, n, wp, 1, 2, 1, hits_ref, &dummy)) goto fail;
    CL_CHECK(bench_ours_trace(&ours, prim, n, opt.wg, 1, hits, &dummy));
    compare_hits(hits, hits_ref, n, &hm, &td);
    bench_row("embree primary", best_p, "Mrays/s",
              "rtcIntersect%d, 2 pthreads; vs ours: %zu hit/miss, %zu t differ", wp, hm, td);
    if (bench_embree_trace(sc, inco, n, wi, 0, 2, 1, hits_ref, &dummy)) goto fail;
    CL_CHECK(bench_ours_trace(&ours, inco, n, opt.wg, 1, hits, &dummy));
    compare_hits(hits, hits_ref, n, &hm, &td);
    bench_row("embree incoherent", best_i, "Mrays/s",
              "rtcIntersect%d, 2 pthreads; vs ours: %zu hit/miss, %zu t differ", wi, hm, td);
    bench_row("ratio ours/embree primary", ours_p / best_p, "x", NULL);
    bench_row("ratio ours/embree incoherent", ours_i / best_i, "x", NULL);
    rtcReleaseScene(sc);
  }
  bench_print_table(stdout);
  rc = 0;
fail:
  if (err) fprintf(stderr, "wl_bench: OpenCL error %s\n", wl_cl_err_name(err));
  if (dev) rtcReleaseDevice(dev);
  if (ours.cl) {
    wl_cl_release(ours.cl, &ours.nodes_buf, ours.nodes_bytes);
    wl_cl_release(ours.cl, &ours.packets_buf, ours.packets_bytes);
    if (ours.k_closest) clReleaseKernel(ours.k_closest);
    wl_cl_destroy(ours.cl);
  }
  wl_bvh_free(&bvh);
  if (mesh.pos || mesh.tris) bench_mesh_free(&mesh);
  free(prim);
  free(inco);
  free(hits);
  free(hits_ref);
  return rc;
}
