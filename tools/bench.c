/* bench.c: wl_bench, the performance figures of waterlight as one table (make bench).
 *
 * Every figure is a row (section, name, value, unit, note) added through bench.h; main() runs
 * the parts in order and prints all rows at the end as one aligned table headed by the
 * machine (CPU model, cores, OpenCL device, PoCL version, libraries, git tree, date, load
 * average at start and end), and with --json as one JSON document with the same rows.
 * Timed jobs of one section run interleaved (round robin, one warm-up round, then --runs
 * rounds) so that drift of the shared host hits them alike; each row is a median over the
 * rounds, and ratio rows compare against a baseline measured in the same run.
 *
 *   bvh      BVH build of the pool scene (wl_bvh_build), ms; Embree's build for reference
 *   trace    our kernels on primary, incoherent and photon rays: geom_closest (one ray per
 *            work-item), geom_closest_multi (4 interleaved rays per work-item),
 *            geom_closest_packet_soa (2 packets of 16 rays per work-item, rays in packet
 *            layout) and geom_closest_packet (the same from a wl_ray array); Mrays/s from
 *            the wall time of enqueue + clFinish with the rays already on the device.
 *            Embree 3 on the same rays (pre-laid-out RTCRayHit/RTCRayHitN arrays, reset
 *            untimed before each run) with 2 pthreads (one per core), rtcIntersect1/4/8/16;
 *            the fastest is the reference for the ratios ours/Embree
 *   sweep    (--sweep) work-group sizes, packet width 8, leaf sizes
 *   compile, render  (tools/bench_render.c) whole renders through the CLI: kernel compile
 *            cold/warm, the pool scene's seconds per integrator (pt, and pm/sppm once the
 *            renderer implements them)
 *   render rays  (tools/bench_pathrays.c) pt_intersect and pt_shadow inside a pool render
 *            against geom_closest_multi / geom_occluded_multi on a sample of its own rays
 *   ocean    (tools/bench_ocean.c) FFT ocean ms per frame, N = 256..1024, FFTW alongside
 *   photons  (tools/bench_kdtree.c) kd-tree build, k-NN queries/s
 *   texture  (tools/bench_texture.c, when it exists) texture lookups/s
 * The last two are weak symbols: a part whose file is not there is left out (photons: an
 * n/a row says so), and `make bench` still links.
 *
 * Scene: scenes/pool.json through wl_scene_load() (run from the repository root). Primary
 * rays: pinhole at (0, 4.2, 3)
 * looking at (0, 0, -0.6), vertical fov 45 degrees, one ray through each pixel centre, stored
 * in 4x4 pixel tiles (--scanline: row order). Incoherent rays: one cosine-distributed bounce
 * from each primary hit about the geometric normal facing the incoming ray, origin offset as in
 * Waechter & Binder (Ray Tracing Gems, ch. 6); pixels whose primary ray escaped reuse the next
 * hit pixel with fresh random numbers. Photon rays: those the renderer's photon trace casts
 * in a pool pm render (bench_rays_photon: one block of 1024 in 16 of every intersect queue,
 * in its order; about half the lamp's first rays at the water, half their continuations).
 * Both tracers get the same arrays in the same order.
 *
 * Usage: wl_bench --help (parts: --only trace,render,ocean,photons; --json [FILE]; BVH
 * parameters --leaf/--bins/--cost-node/--cost-packet/--build-threads: see wl_bvh_params in
 * host/bvh.h). Exit 0, 1 when a part failed to set up or --json could not be written, 2 on
 * bad arguments; a figure that could not be measured is an n/a row saying why.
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
#include <time.h>
#include <unistd.h>

#include <cJSON.h>

#include "bench.h"
#include "wl_log.h"
#include "bvh.h"
#include "cl_util.h"
#include "pathtrace.h"
#include "scene.h"

/* tools/bench_render.c: whole renders through the CLI (sections "compile" and "render"):
 * runs processes for the compile figures, runs_full for pt's pool render, runs_photons for
 * pm's and sppm's; -1 on failure. */
int bench_render(int runs, int runs_full, int runs_photons);
/* tools/bench_render.c (section "media"): scenes/underwater.json, beam against march; runs:
 * renders of each (pool_runs_photons); -1 on failure. */
int bench_media(int runs);
/* tools/bench_render.c (section "convergence"): the pool's relMSE after 10, 30, 100 s of sppm
 * and pm against an sppm reference of ref_seconds (0: skipped); -1 on failure. */
int bench_convergence(int ref_seconds);
/* tools/bench_ocean.c: FFT ocean ms per frame (N = 256, 512, 1024), FFTW side by side
 * (section "ocean"); 0 or 1. */
int bench_ocean(void);
void bench_ocean_versions(char *buf, size_t n); /* "clFFT a.b.c, fftw-x" */
/* tools/bench_kdtree.c (photon maps, issue 4; section "photons"): kd-tree build ms and k-NN
 * queries/s; 0 on success. Weak: until that file exists (the Makefile compiles every
 * tools/bench*.c) the symbol is NULL and the table says the figures are not there yet. */
int bench_kdtree(void) __attribute__((weak));
/* tools/bench_texture.c (section "texture"): texture lookups/s, mip chain build; weak too. */
int bench_texture(void) __attribute__((weak));
/* tools/bench_pathrays.c (section "render rays"): the render's trace kernels against the same
 * traversals on the render's own rays; 0 on success. */
int bench_pathrays(int runs);

#define BENCH_DEFAULT_WG 64        /* single-ray kernel: rays per work-group */
#define BENCH_DEFAULT_WG_PACKET 8  /* packet kernel: work-items per work-group */
#define BENCH_PACKET_RAYS 32       /* geom_closest_packet: rays per work-item (2 packets of 16) */
#define BENCH_MULTI_RAYS 4         /* geom_closest_multi: rays per work-item */
#define BENCH_DEFAULT_WG_MULTI 16  /* geom_closest_multi: work-items per work-group */

/* ---- the table (bench.h) ---- */

typedef struct {
  char section[24];
  char name[64];
  double value;
  char unit[16];
  char note[200];
} bench_row_t;

static bench_row_t g_rows[BENCH_MAX_ROWS];
static int g_nrows;
static char g_section[24] = "misc";

void bench_section(const char *section) {
  snprintf(g_section, sizeof g_section, "%s", section ? section : "misc");
}

void bench_row(const char *name, double value, const char *unit, const char *fmt, ...) {
  if (g_nrows >= BENCH_MAX_ROWS) {
    fprintf(stderr, "wl_bench: more than %d rows, '%s' dropped\n", BENCH_MAX_ROWS, name);
    return;
  }
  bench_row_t *r = &g_rows[g_nrows++];
  snprintf(r->section, sizeof r->section, "%s", g_section);
  snprintf(r->name, sizeof r->name, "%s", name);
  r->value = value;
  snprintf(r->unit, sizeof r->unit, "%s", unit ? unit : "");
  r->note[0] = 0;
  if (fmt) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->note, sizeof r->note, fmt, ap);
    va_end(ap);
  }
}

double bench_value(const char *section, const char *name) {
  for (int i = g_nrows - 1; i >= 0; --i)
    if ((!section || !strcmp(g_rows[i].section, section)) && !strcmp(g_rows[i].name, name))
      return g_rows[i].value;
  return NAN;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

double bench_median(double *v, int n) {
  if (n <= 0) return NAN;
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* ---- the machine the figures were taken on ---- */

typedef struct {
  char cpu[128];       /* /proc/cpuinfo "model name" */
  int cores;           /* online logical CPUs */
  double mem_gib;      /* /proc/meminfo MemTotal */
  char device[256];    /* OpenCL device name */
  char platform[256];  /* CL_PLATFORM_VERSION, e.g. "OpenCL 3.0 PoCL 3.1+debian ..." */
  char driver[64];     /* CL_DRIVER_VERSION (the PoCL version for PoCL) */
  int compute_units;
  char libs[160];      /* Embree, FFTW versions */
  char date[32];       /* UTC, ISO 8601, at the start */
  char commit[48];     /* git describe of the tree, "-dirty" when modified */
  double load_start[3], load_end[3];  /* /proc/loadavg at start and end */
  double seconds;      /* wall time of the whole bench */
} bench_machine;

static bench_machine g_machine;

static void read_loadavg(double l[3]) {
  FILE *f = fopen("/proc/loadavg", "r");
  l[0] = l[1] = l[2] = NAN;
  if (!f) return;
  if (fscanf(f, "%lf %lf %lf", &l[0], &l[1], &l[2]) != 3) l[0] = l[1] = l[2] = NAN;
  fclose(f);
}

/* First line of a command's output (trailing newline dropped), "" when it fails. */
static void first_line(const char *cmd, char *out, size_t n) {
  out[0] = 0;
  FILE *p = popen(cmd, "r");
  if (!p) return;
  if (fgets(out, (int)n, p)) out[strcspn(out, "\r\n")] = 0;
  else out[0] = 0;
  if (pclose(p) != 0) out[0] = 0;
}

static void machine_start(bench_machine *m) {
  memset(m, 0, sizeof *m);
  snprintf(m->cpu, sizeof m->cpu, "unknown CPU");
  FILE *f = fopen("/proc/cpuinfo", "r");
  char line[512];
  if (f) {
    while (fgets(line, sizeof line, f))
      if (!strncmp(line, "model name", 10) && strchr(line, ':')) {
        const char *v = strchr(line, ':') + 1;
        while (*v == ' ' || *v == '\t') ++v;
        snprintf(m->cpu, sizeof m->cpu, "%s", v);
        m->cpu[strcspn(m->cpu, "\n")] = 0;
        break;
      }
    fclose(f);
  }
  m->cores = (int)sysconf(_SC_NPROCESSORS_ONLN);
  if ((f = fopen("/proc/meminfo", "r"))) {
    unsigned long long kb = 0;
    while (fgets(line, sizeof line, f))
      if (sscanf(line, "MemTotal: %llu kB", &kb) == 1) break;
    m->mem_gib = (double)kb / (1024.0 * 1024.0);
    fclose(f);
  }
  time_t now = time(NULL);
  struct tm tm;
  gmtime_r(&now, &tm);
  strftime(m->date, sizeof m->date, "%Y-%m-%dT%H:%M:%SZ", &tm);
  if (getenv("WL_BENCH_COMMIT")) /* a tree exported with git archive has no .git */
    snprintf(m->commit, sizeof m->commit, "%s", getenv("WL_BENCH_COMMIT"));
  else
    first_line("git describe --always --dirty 2>/dev/null", m->commit, sizeof m->commit);
  char v[96];
  bench_ocean_versions(v, sizeof v);
  snprintf(m->libs, sizeof m->libs, "Embree %s, %s", RTC_VERSION_STRING, v);
  read_loadavg(m->load_start);
}

static void machine_device(bench_machine *m, const wl_cl *cl) {
  snprintf(m->device, sizeof m->device, "%s", cl->device_name);
  m->compute_units = (int)cl->compute_units;
  if (clGetPlatformInfo(cl->platform, CL_PLATFORM_VERSION, sizeof m->platform, m->platform,
                        NULL) != CL_SUCCESS)
    m->platform[0] = 0;
  if (clGetDeviceInfo(cl->device, CL_DRIVER_VERSION, sizeof m->driver, m->driver, NULL) !=
      CL_SUCCESS)
    m->driver[0] = 0;
}

static void fprint_value(FILE *f, int width, double v) {
  if (isnan(v)) fprintf(f, "%*s", width, "n/a");
  else if (fabs(v) >= 1e6) fprintf(f, "%*.4g", width, v);
  else fprintf(f, "%*.3f", width, v);
}

/* All rows as one aligned table, headed by the machine. */
static void bench_print_table(FILE *f, const char *args) {
  const bench_machine *m = &g_machine;
  fprintf(f, "\nwl_bench %s  (%s)\n", args, m->date);
  fprintf(f, "machine   %s, %d cores, %.1f GiB\n", m->cpu, m->cores, m->mem_gib);
  fprintf(f, "device    %s, %d compute units\n", m->device, m->compute_units);
  fprintf(f, "platform  %s (driver %s)\n", m->platform, m->driver);
  fprintf(f, "libraries %s\n", m->libs);
  fprintf(f, "tree      %s\n", m->commit[0] ? m->commit : "(not a git tree)");
  fprintf(f, "load      %.2f %.2f %.2f at start, %.2f %.2f %.2f at end (1/5/15 min); "
             "%.0f s in all\n",
          m->load_start[0], m->load_start[1], m->load_start[2], m->load_end[0], m->load_end[1],
          m->load_end[2], m->seconds);
  int ws = 7, wn = 4, wu = 4;
  for (int i = 0; i < g_nrows; ++i) {
    int a = (int)strlen(g_rows[i].section), b = (int)strlen(g_rows[i].name),
        c = (int)strlen(g_rows[i].unit);
    ws = a > ws ? a : ws;
    wn = b > wn ? b : wn;
    wu = c > wu ? c : wu;
  }
  fprintf(f, "\n%-*s  %-*s  %12s  %-*s  %s\n", ws, "section", wn, "name", "value", wu, "unit",
          "note");
  int total = ws + wn + 12 + wu + 8 + 40;
  for (int i = 0; i < total; ++i) fputc('-', f);
  fputc('\n', f);
  for (int i = 0; i < g_nrows; ++i) {
    const bench_row_t *r = &g_rows[i];
    if (i && strcmp(r->section, g_rows[i - 1].section)) fputc('\n', f);
    fprintf(f, "%-*s  %-*s  ", ws, r->section, wn, r->name);
    fprint_value(f, 12, r->value);
    fprintf(f, "  %-*s  %s\n", wu, r->unit, r->note);
  }
}

static void json_num(cJSON *o, const char *k, double v) {
  if (isfinite(v)) cJSON_AddNumberToObject(o, k, v);
  else cJSON_AddNullToObject(o, k);
}

/* The rows and the machine as one JSON document to path ("-": stdout). Returns 0 or -1. */
static int bench_write_json(const char *path, const char *args) {
  const bench_machine *m = &g_machine;
  cJSON *root = cJSON_CreateObject(), *mj = cJSON_CreateObject(), *rows = cJSON_CreateArray();
  if (!root || !mj || !rows) {
    cJSON_Delete(root);
    cJSON_Delete(mj);
    cJSON_Delete(rows);
    return -1;
  }
  cJSON_AddStringToObject(mj, "cpu", m->cpu);
  cJSON_AddNumberToObject(mj, "cores", m->cores);
  json_num(mj, "mem_gib", m->mem_gib);
  cJSON_AddStringToObject(mj, "opencl_device", m->device);
  cJSON_AddNumberToObject(mj, "compute_units", m->compute_units);
  cJSON_AddStringToObject(mj, "opencl_platform", m->platform);
  cJSON_AddStringToObject(mj, "driver_version", m->driver);
  cJSON_AddStringToObject(mj, "libraries", m->libs);
  cJSON_AddStringToObject(mj, "date", m->date);
  cJSON_AddStringToObject(mj, "commit", m->commit);
  cJSON *ls = cJSON_AddArrayToObject(mj, "loadavg_start");
  cJSON *le = cJSON_AddArrayToObject(mj, "loadavg_end");
  for (int k = 0; k < 3; ++k) {
    cJSON_AddItemToArray(ls, isfinite(m->load_start[k]) ? cJSON_CreateNumber(m->load_start[k])
                                                         : cJSON_CreateNull());
    cJSON_AddItemToArray(le, isfinite(m->load_end[k]) ? cJSON_CreateNumber(m->load_end[k])
                                                       : cJSON_CreateNull());
  }
  json_num(mj, "seconds", m->seconds);
  cJSON_AddItemToObject(root, "machine", mj);
  cJSON_AddStringToObject(root, "args", args);
  for (int i = 0; i < g_nrows; ++i) {
    cJSON *r = cJSON_CreateObject();
    cJSON_AddStringToObject(r, "section", g_rows[i].section);
    cJSON_AddStringToObject(r, "name", g_rows[i].name);
    json_num(r, "value", g_rows[i].value);
    cJSON_AddStringToObject(r, "unit", g_rows[i].unit);
    cJSON_AddStringToObject(r, "note", g_rows[i].note);
    cJSON_AddItemToArray(rows, r);
  }
  cJSON_AddItemToObject(root, "rows", rows);
  char *text = cJSON_Print(root);
  cJSON_Delete(root);
  if (!text) return -1;
  int rc = 0;
  if (!strcmp(path, "-")) {
    if (printf("%s\n", text) < 0) rc = -1;
    fflush(stdout);
  } else {
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f || fprintf(f, "%s\n", text) < 0) rc = -1;
    if (f && fclose(f)) rc = -1;
    if (!rc && rename(tmp, path)) rc = -1;
    if (rc) fprintf(stderr, "wl_bench: cannot write %s\n", path);
  }
  free(text);
  return rc;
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
  wl_scene scene; /* owns the arrays */
} bench_mesh;

/* The pool scene through the scene loader (run from the repository root). */
static int bench_load_pool(bench_mesh *m) {
  char err[1024] = "";
  wl_scene sc;
  memset(m, 0, sizeof *m);
  if (wl_scene_load("scenes/pool.json", NULL, 0, &sc, err, sizeof err) != 0) {
    fprintf(stderr, "wl_bench: %s\n", err);
    return -1;
  }
  m->scene = sc;
  m->pos = sc.pos;
  m->num_verts = sc.num_verts;
  m->tris = sc.tris;
  m->num_tris = sc.num_tris;
  snprintf(m->source, sizeof m->source, "scenes/pool.json");
  return 0;
}

static void bench_mesh_free(bench_mesh *m) {
  wl_scene_free(&m->scene);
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

/* Orthonormal basis t, b about the unit n (Duff et al. 2017). */
static void v3_onb(const float n[3], float t[3], float b[3]) {
  float sign = copysignf(1.0f, n[2]);
  float aa = -1.0f / (sign + n[2]), bb = n[0] * n[1] * aa;
  t[0] = 1.0f + sign * n[0] * n[0] * aa, t[1] = sign * bb, t[2] = -sign * n[0];
  b[0] = bb, b[1] = sign + n[1] * n[1] * aa, b[2] = -n[1];
}

/* tiles: 4x4 pixel tiles, tile rows left to right (edge tiles clipped), else scanlines. */
static size_t pixel_slot(int x, int y, int w, int h, int tiles) {
  if (!tiles) return (size_t)y * (size_t)w + (size_t)x;
  int ty = y / 4, tx = x / 4, th = h - ty * 4 < 4 ? h - ty * 4 : 4;
  size_t before = (size_t)ty * 4 * (size_t)w; /* pixels in full tile rows above */
  int tw = w - tx * 4 < 4 ? w - tx * 4 : 4;
  return before + (size_t)tx * 4 * (size_t)th + (size_t)(y % 4) * (size_t)tw + (size_t)(x % 4);
}

static void bench_rays_primary(wl_ray *rays, int w, int h, int tiles) {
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
      wl_ray *r = &rays[pixel_slot(x, y, w, h, tiles)];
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
    float tx[3], ty[3];
    v3_onb(nn, tx, ty);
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

/* The photon set: the rays the renderer's photon trace casts in a pool pm render (every map,
 * batch and bounce: wl_trace_photon_rays), one block of 1024 in 16 of each pt_intersect
 * queue, in queue order, spread over the n entries: every (k/n)-th of the k taken when k > n
 * (most neighbours stay neighbours), repeated from the start when k < n. Which rays fill a
 * block depends on the queues' order, so the set differs slightly from run to run. 0, or -1
 * when the trace fails. */
static int bench_rays_photon(wl_cl *cl, size_t n, wl_ray *out) {
  char err[1024] = "";
  const char *sets[1] = {"integrator.type=pm"};
  wl_scene sc;
  if (wl_scene_load("scenes/pool.json", sets, 1, &sc, err, sizeof err) != 0) {
    fprintf(stderr, "wl_bench: %s\n", err);
    return -1;
  }
  wl_render_opts o = {0};
  wl_render_stats st;
  wl_ray *rays = NULL;
  size_t k = 0;
  cl_int e = wl_trace_photon_rays(cl, &sc, &o, 16, &rays, &k, &st);
  wl_scene_free(&sc);
  if (e != CL_SUCCESS || k == 0) {
    fprintf(stderr, "wl_bench: the pool's photon trace %s\n",
            e != CL_SUCCESS ? wl_cl_err_name(e) : "cast no ray");
    free(rays);
    return -1;
  }
  for (size_t i = 0; i < n; ++i) out[i] = rays[k > n ? (size_t)((double)i * k / n) : i % k];
  free(rays);
  return 0;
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
  double med = bench_median(ms, runs);
  if (keep)
    bench_row(name, med, "ms", "%zu tris, %zu nodes, %zu packets (%.0f%% lanes used), depth %d",
              m->num_tris, keep->num_nodes, keep->num_packets,
              100.0 * (double)m->num_tris /
                  (4.0 * (double)(keep->num_packets ? keep->num_packets : 1)),
              keep->depth);
  else
    bench_row(name, med, "ms", NULL);
  return 0;
}

/* ---- timed jobs: one trace of one ray set by one tracer ----
 * bench_run_jobs() runs all jobs of a list in turn, --runs rounds after a warm-up round, so
 * the machine's drift (a shared host) hits every job alike; each job keeps its median. */

/* Embree's rays, laid out before timing as an array of RTCRayHit (width 1) or RTCRayHitN
 * structs with per-lane valid masks; `pristine` restores tfar/geomID before each run. */
typedef struct {
  int width;
  size_t n, count, stride; /* rays, structs, bytes per struct */
  unsigned char *work, *pristine;
  int *valid;
} embree_rays;

typedef struct {
  char name[64];
  size_t n; /* rays */
  /* ours: kernel(nodes, packets, rays, hits, n) over n / rays_per_item items */
  wl_cl *cl;
  cl_kernel kernel;
  size_t rays_per_item, wg;
  int soa; /* rays and hits in packets of 16 (geom_closest_packet_soa) */
  cl_mem nodes_buf, packets_buf, rays_buf, hits_buf;
  /* Embree: width 1, 4, 8 or 16 rays per call */
  RTCScene scene;
  embree_rays *er;
  int coherent;
  double t[64], mrays;
} bench_job;

typedef struct {
  RTCScene scene;
  embree_rays *er;
  int coherent;
  atomic_size_t next;
} embree_work;

#define EMBREE_CHUNK 256 /* rays per grab of a worker */
#define EMBREE_THREADS 2

static void embree_rays_free(embree_rays *e) {
  free(e->work);
  free(e->pristine);
  free(e->valid);
  memset(e, 0, sizeof *e);
}

/* Lane l of an RTCRayHitN at p (any N: the same member order, arrays of N). */
#define EMBREE_LANE(T, p, l, r)                                                              \
  do {                                                                                       \
    T *h_ = (T *)(p);                                                                        \
    h_->ray.org_x[l] = (r)->org.s[0];                                                        \
    h_->ray.org_y[l] = (r)->org.s[1];                                                        \
    h_->ray.org_z[l] = (r)->org.s[2];                                                        \
    h_->ray.tnear[l] = 0.0f;                                                                 \
    h_->ray.dir_x[l] = (r)->dir.s[0];                                                        \
    h_->ray.dir_y[l] = (r)->dir.s[1];                                                        \
    h_->ray.dir_z[l] = (r)->dir.s[2];                                                        \
    h_->ray.time[l] = 0.0f;                                                                  \
    h_->ray.tfar[l] = (r)->dir.s[3];                                                         \
    h_->ray.mask[l] = 0xffffffffu;                                                           \
    h_->ray.id[l] = 0;                                                                       \
    h_->ray.flags[l] = 0;                                                                    \
    h_->hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;                                             \
    h_->hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;                                          \
  } while (0)
#define EMBREE_HIT(T, p, l, out)                                                             \
  do {                                                                                       \
    const T *h_ = (const T *)(p);                                                            \
    embree_fill_hit((out), h_->ray.tfar[l], h_->hit.geomID[l], h_->hit.primID[l],            \
                    h_->hit.u[l], h_->hit.v[l]);                                             \
  } while (0)

static void embree_fill_hit(wl_hit *h, float tfar, unsigned geom, unsigned prim, float u,
                            float v) {
  int hit = geom != RTC_INVALID_GEOMETRY_ID;
  h->t = hit ? tfar : INFINITY;
  h->u = hit ? u : 0.0f;
  h->v = hit ? v : 0.0f;
  h->prim = hit ? (wl_i32)prim : -1;
}

static int embree_rays_make(const wl_ray *rays, size_t n, int width, embree_rays *e) {
  memset(e, 0, sizeof *e);
  e->width = width;
  e->n = n;
  e->count = (n + (size_t)width - 1) / (size_t)width;
  e->stride = width == 1 ? sizeof(struct RTCRayHit)
              : width == 4 ? sizeof(struct RTCRayHit4)
              : width == 8 ? sizeof(struct RTCRayHit8)
                           : sizeof(struct RTCRayHit16);
  size_t bytes = (e->count * e->stride + 63) / 64 * 64;
  e->work = aligned_alloc(64, bytes);
  e->pristine = aligned_alloc(64, bytes);
  /* rtcIntersectN wants its valid mask aligned like the rays (16/32/64 bytes) */
  e->valid = aligned_alloc(64, (e->count * (size_t)width * sizeof *e->valid + 63) / 64 * 64);
  if (!e->work || !e->pristine || !e->valid) return WL_ERR_NOMEM;
  memset(e->pristine, 0, bytes);
  for (size_t i = 0; i < e->count * (size_t)width; ++i) {
    size_t k = i / (size_t)width;
    int l = (int)(i % (size_t)width);
    const wl_ray *r = &rays[i < n ? i : n - 1];
    unsigned char *p = e->pristine + k * e->stride;
    e->valid[i] = i < n ? -1 : 0;
    if (width == 1) {
      struct RTCRayHit *h = (struct RTCRayHit *)p;
      h->ray.org_x = r->org.s[0];
      h->ray.org_y = r->org.s[1];
      h->ray.org_z = r->org.s[2];
      h->ray.tnear = 0.0f;
      h->ray.dir_x = r->dir.s[0];
      h->ray.dir_y = r->dir.s[1];
      h->ray.dir_z = r->dir.s[2];
      h->ray.time = 0.0f;
      h->ray.tfar = r->dir.s[3];
      h->ray.mask = 0xffffffffu;
      h->ray.id = 0;
      h->ray.flags = 0;
      h->hit.geomID = RTC_INVALID_GEOMETRY_ID;
      h->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    } else if (width == 4) EMBREE_LANE(struct RTCRayHit4, p, l, r);
    else if (width == 8) EMBREE_LANE(struct RTCRayHit8, p, l, r);
    else EMBREE_LANE(struct RTCRayHit16, p, l, r);
  }
  return 0;
}

static void embree_rays_hits(const embree_rays *e, wl_hit *hits) {
  for (size_t i = 0; i < e->n; ++i) {
    size_t k = i / (size_t)e->width;
    int l = (int)(i % (size_t)e->width);
    const unsigned char *p = e->work + k * e->stride;
    if (e->width == 1) {
      const struct RTCRayHit *h = (const struct RTCRayHit *)p;
      embree_fill_hit(&hits[i], h->ray.tfar, h->hit.geomID, h->hit.primID, h->hit.u, h->hit.v);
    } else if (e->width == 4) EMBREE_HIT(struct RTCRayHit4, p, l, &hits[i]);
    else if (e->width == 8) EMBREE_HIT(struct RTCRayHit8, p, l, &hits[i]);
    else EMBREE_HIT(struct RTCRayHit16, p, l, &hits[i]);
  }
}

static void *embree_worker(void *arg) {
  embree_work *j = arg;
  embree_rays *e = j->er;
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = j->coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                          : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  const size_t grab = EMBREE_CHUNK / (size_t)e->width;
  for (;;) {
    size_t b = atomic_fetch_add(&j->next, grab);
    if (b >= e->count) break;
    size_t end = b + grab < e->count ? b + grab : e->count;
    for (size_t k = b; k < end; ++k) {
      void *p = e->work + k * e->stride;
      const int *valid = e->valid + k * (size_t)e->width;
      if (e->width == 1) rtcIntersect1(j->scene, &ctx, (struct RTCRayHit *)p);
      else if (e->width == 4) rtcIntersect4(valid, j->scene, &ctx, (struct RTCRayHit4 *)p);
      else if (e->width == 8) rtcIntersect8(valid, j->scene, &ctx, (struct RTCRayHit8 *)p);
      else rtcIntersect16(valid, j->scene, &ctx, (struct RTCRayHit16 *)p);
    }
  }
  return NULL;
}

/* Converts hits of the packet layout (float16 t, u, v, prim bits per 16 rays) to wl_hit. */
static void soa_hits(const float *soa, size_t n, wl_hit *hits) {
  for (size_t i = 0; i < n; ++i) {
    const float *p = soa + (i / 16) * 64 + i % 16;
    hits[i].t = p[0];
    hits[i].u = p[16];
    hits[i].v = p[32];
    memcpy(&hits[i].prim, &p[48], sizeof hits[i].prim);
  }
}

/* Rays in the packet layout: per 16 rays, float16 ox, oy, oz, dx, dy, dz, tmax, unused. */
static float *soa_rays(const wl_ray *rays, size_t n) {
  size_t np = (n + 15) / 16;
  float *o = calloc(np * 128, sizeof *o);
  if (!o) return NULL;
  for (size_t i = 0; i < n; ++i) {
    float *b = o + (i / 16) * 128 + i % 16;
    for (int k = 0; k < 3; ++k) {
      b[16 * k] = rays[i].org.s[k];
      b[16 * (3 + k)] = rays[i].dir.s[k];
    }
    b[16 * 6] = rays[i].dir.s[3];
  }
  return o;
}

/* One run of a job; hits copied out when not NULL. Returns 0 and the wall seconds. */
static cl_int bench_job_run(bench_job *j, wl_hit *hits, double *sec) {
  cl_int err = CL_SUCCESS;
  if (j->scene) {
    embree_work w;
    embree_rays *e = j->er;
    memcpy(e->work, e->pristine, e->count * e->stride); /* untimed: fresh tfar and geomID */
    w.scene = j->scene;
    w.er = e;
    w.coherent = j->coherent;
    atomic_init(&w.next, 0);
    pthread_t th[EMBREE_THREADS];
    double t0 = wl_now();
    for (int k = 0; k < EMBREE_THREADS; ++k)
      if (pthread_create(&th[k], NULL, embree_worker, &w)) return WL_ERR_INTERNAL;
    for (int k = 0; k < EMBREE_THREADS; ++k) pthread_join(th[k], NULL);
    *sec = wl_now() - t0;
    if (hits) embree_rays_hits(e, hits);
    return 0;
  }
  cl_uint nn = (cl_uint)j->n;
  CL_CHECK(wl_cl_args(j->kernel, 5, WL_ARG(j->nodes_buf), WL_ARG(j->packets_buf),
                      WL_ARG(j->rays_buf), WL_ARG(j->hits_buf), WL_ARG(nn)));
  CL_CHECK(clFinish(j->cl->queue));
  double t0 = wl_now();
  CL_CHECK(wl_cl_run1d(j->cl, j->kernel, (j->n + j->rays_per_item - 1) / j->rays_per_item, j->wg));
  CL_CHECK(clFinish(j->cl->queue));
  *sec = wl_now() - t0;
  if (hits && j->soa) {
    size_t bytes = (j->n + 15) / 16 * 64 * sizeof(float);
    float *tmp = malloc(bytes);
    if (!tmp) return WL_ERR_NOMEM;
    err = clEnqueueReadBuffer(j->cl->queue, j->hits_buf, CL_TRUE, 0, bytes, tmp, 0, NULL, NULL);
    if (!err) soa_hits(tmp, j->n, hits);
    free(tmp);
    CL_CHECK(err);
  } else if (hits) {
    CL_CHECK(clEnqueueReadBuffer(j->cl->queue, j->hits_buf, CL_TRUE, 0, j->n * sizeof(wl_hit),
                                 hits, 0, NULL, NULL));
  }
  return CL_SUCCESS;
fail:
  return err;
}

static cl_int bench_run_jobs(bench_job *jobs, int nj, int runs) {
  cl_int err = CL_SUCCESS;
  double s;
  for (int k = 0; k < nj; ++k)
    if ((err = bench_job_run(&jobs[k], NULL, &s))) return err;
  for (int r = 0; r < runs; ++r)
    for (int k = 0; k < nj; ++k)
      if ((err = bench_job_run(&jobs[k], NULL, &jobs[k].t[r]))) return err;
  for (int k = 0; k < nj; ++k)
    jobs[k].mrays = (double)jobs[k].n / bench_median(jobs[k].t, runs) * 1e-6;
  return CL_SUCCESS;
}

static void job_ours(bench_job *j, const char *name, wl_cl *cl, cl_kernel k, size_t rpi,
                     size_t wg, cl_mem nodes, cl_mem packets, cl_mem rays, cl_mem hits, size_t n) {
  memset(j, 0, sizeof *j);
  snprintf(j->name, sizeof j->name, "%s", name);
  j->cl = cl;
  j->kernel = k;
  j->rays_per_item = rpi;
  j->wg = wg;
  j->nodes_buf = nodes;
  j->packets_buf = packets;
  j->rays_buf = rays;
  j->hits_buf = hits;
  j->n = n;
}

static void job_embree(bench_job *j, const char *name, RTCScene sc, embree_rays *er,
                       int coherent) {
  memset(j, 0, sizeof *j);
  snprintf(j->name, sizeof j->name, "%s", name);
  j->scene = sc;
  j->er = er;
  j->n = er->n;
  j->coherent = coherent;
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

/* Disagreements of two hit arrays: hit/miss, t beyond 1e-4 relative, t not bitwise equal. */
static void compare_hits(const wl_hit *a, const wl_hit *b, size_t n, size_t *hitmiss,
                         size_t *tdiff, size_t *tbits) {
  *hitmiss = *tdiff = *tbits = 0;
  for (size_t i = 0; i < n; ++i) {
    if ((a[i].prim < 0) != (b[i].prim < 0)) ++*hitmiss;
    else if (a[i].prim >= 0) {
      if (fabsf(a[i].t - b[i].t) > 1e-4f * fabsf(b[i].t)) ++*tdiff;
      if (memcmp(&a[i].t, &b[i].t, sizeof a[i].t)) ++*tbits;
    }
  }
}

/* ---- the ray tracing table ---- */


typedef struct {
  int runs, width, height, sweep, embree, scanline, pool_runs, pool_runs_photons;
  int trace, render, rays, ocean, photons, texture, media, convergence; /* parts (--only, --no-*) */
  int conv_ref; /* --conv-ref: seconds of the convergence part's reference */
  size_t wg, wg_packet;
  wl_bvh_params bvh; /* zero fields: wl_bvh_build defaults */
  const char *json;  /* --json: file, or "-" for stdout (the table then goes to stderr) */
} bench_opts;

#define BENCH_SETS 3 /* ray sets: primary, incoherent, photon */

typedef struct {
  wl_cl *cl;
  cl_kernel k_single, k_multi, k_packet, k_packet_soa, k_packet8_soa;
  cl_mem nodes_buf, packets_buf, rays_buf[BENCH_SETS], hits_buf; /* wl_ray / wl_hit arrays */
  cl_mem soa_buf[BENCH_SETS], soa_hits_buf;                      /* the same in packets of 16 */
  size_t nodes_bytes, packets_bytes, n, soa_bytes, soa_hits_bytes;
} bench_dev;

static cl_int bench_dev_upload_bvh(bench_dev *d, const wl_bvh *b) {
  cl_int err = CL_SUCCESS;
  wl_cl_release(d->cl, &d->nodes_buf, d->nodes_bytes);
  wl_cl_release(d->cl, &d->packets_buf, d->packets_bytes);
  d->nodes_bytes = b->num_nodes * sizeof *b->nodes;
  d->packets_bytes = b->num_packets * sizeof *b->packets;
  CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_ONLY, d->nodes_bytes, b->nodes, &d->nodes_buf));
  CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_ONLY, d->packets_bytes, b->packets, &d->packets_buf));
  return CL_SUCCESS;
fail:
  return err;
}

static void bench_dev_free(bench_dev *d) {
  if (!d->cl) return;
  wl_cl_release(d->cl, &d->nodes_buf, d->nodes_bytes);
  wl_cl_release(d->cl, &d->packets_buf, d->packets_bytes);
  for (int k = 0; k < BENCH_SETS; ++k) {
    wl_cl_release(d->cl, &d->rays_buf[k], d->n * sizeof(wl_ray));
    wl_cl_release(d->cl, &d->soa_buf[k], d->soa_bytes);
  }
  wl_cl_release(d->cl, &d->hits_buf, d->n * sizeof(wl_hit));
  wl_cl_release(d->cl, &d->soa_hits_buf, d->soa_hits_bytes);
  if (d->k_single) clReleaseKernel(d->k_single);
  if (d->k_multi) clReleaseKernel(d->k_multi);
  if (d->k_packet) clReleaseKernel(d->k_packet);
  if (d->k_packet_soa) clReleaseKernel(d->k_packet_soa);
  if (d->k_packet8_soa) clReleaseKernel(d->k_packet8_soa);
  wl_cl_destroy(d->cl);
  memset(d, 0, sizeof *d);
}

static cl_int bench_dev_open(bench_dev *d, const wl_bvh *b, size_t n) {
  cl_int err = CL_SUCCESS;
  cl_program p, p8;
  memset(d, 0, sizeof *d);
  CL_CHECK(wl_cl_create(-1, NULL, &d->cl));
  CL_CHECK(wl_cl_program(d->cl, "tests/geom_test.cl", "", &p));
  CL_CHECK(wl_cl_kernel(d->cl, p, "geom_closest", &d->k_single));
  CL_CHECK(wl_cl_kernel(d->cl, p, "geom_closest_multi", &d->k_multi));
  CL_CHECK(wl_cl_kernel(d->cl, p, "geom_closest_packet", &d->k_packet));
  CL_CHECK(wl_cl_kernel(d->cl, p, "geom_closest_packet_soa", &d->k_packet_soa));
  CL_CHECK(wl_cl_program(d->cl, "tests/geom_test.cl", "-DBVH_PACKET_WIDTH=8", &p8));
  CL_CHECK(wl_cl_kernel(d->cl, p8, "geom_closest_packet_soa", &d->k_packet8_soa));
  CL_CHECK(bench_dev_upload_bvh(d, b));
  d->n = n;
  d->soa_bytes = (n + 15) / 16 * 128 * sizeof(float);
  d->soa_hits_bytes = (n + 15) / 16 * 64 * sizeof(float);
  for (int k = 0; k < BENCH_SETS; ++k) {
    CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_ONLY, n * sizeof(wl_ray), NULL, &d->rays_buf[k]));
    CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_ONLY, d->soa_bytes, NULL, &d->soa_buf[k]));
  }
  CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_WRITE, n * sizeof(wl_hit), NULL, &d->hits_buf));
  CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_WRITE, d->soa_hits_bytes, NULL, &d->soa_hits_buf));
  return CL_SUCCESS;
fail:
  return err;
}

/* Uploads a ray set in both layouts (wl_ray array, packets of 16). */
static cl_int bench_dev_rays(bench_dev *d, int set, const wl_ray *rays) {
  cl_int err = CL_SUCCESS;
  float *soa = soa_rays(rays, d->n);
  if (!soa) return WL_ERR_NOMEM;
  CL_CHECK(clEnqueueWriteBuffer(d->cl->queue, d->rays_buf[set], CL_TRUE, 0,
                                d->n * sizeof(wl_ray), rays, 0, NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(d->cl->queue, d->soa_buf[set], CL_TRUE, 0, d->soa_bytes, soa, 0,
                                NULL, NULL));
fail:
  free(soa);
  return err;
}

/* The hits of ray set `set` by the single-ray kernel (to derive the next set from). */
static cl_int bench_dev_hits(bench_dev *d, int set, size_t wg, wl_hit *hits) {
  bench_job j;
  double s;
  job_ours(&j, "", d->cl, d->k_single, 1, wg, d->nodes_buf, d->packets_buf, d->rays_buf[set],
           d->hits_buf, d->n);
  return bench_job_run(&j, hits, &s);
}

static void job_ours_soa(bench_job *j, const char *name, bench_dev *d, cl_kernel k, size_t wg,
                         cl_mem nodes, cl_mem packets, int set) {
  job_ours(j, name, d->cl, k, BENCH_PACKET_RAYS, wg, nodes, packets, d->soa_buf[set],
           d->soa_hits_buf, d->n);
  j->soa = 1;
}

static const char *const set_name[BENCH_SETS] = {"primary", "incoherent", "photon"};

/* Our single-ray and packet kernels and Embree 1/4/8/16 on both ray sets, interleaved. Each
 * tracer reads rays laid out for it before timing: ours a wl_ray array (single-ray) or
 * packets of 16 (geom_closest_packet_soa), Embree RTCRayHit / RTCRayHitN arrays. */
static cl_int bench_trace(const bench_opts *o, bench_dev *d, RTCScene sc,
                          const wl_ray *rays[BENCH_SETS],
                          wl_hit *hits, wl_hit *hits_ref) {
  cl_int err = CL_SUCCESS;
  enum { NJ = BENCH_SETS * 4 + BENCH_SETS * 4 };
  static const int widths[4] = {1, 4, 8, 16};
  bench_job jobs[NJ];
  embree_rays er[BENCH_SETS][4];
  int nj = 0;
  char name[64];
  memset(er, 0, sizeof er);
  for (int s = 0; s < BENCH_SETS; ++s) {
    snprintf(name, sizeof name, "ours single-ray %s", set_name[s]);
    job_ours(&jobs[nj++], name, d->cl, d->k_single, 1, o->wg, d->nodes_buf, d->packets_buf,
             d->rays_buf[s], d->hits_buf, d->n);
    snprintf(name, sizeof name, "ours packet16 %s", set_name[s]);
    job_ours_soa(&jobs[nj++], name, d, d->k_packet_soa, o->wg_packet, d->nodes_buf,
                 d->packets_buf, s);
    snprintf(name, sizeof name, "ours packet16 AoS rays %s", set_name[s]);
    job_ours(&jobs[nj++], name, d->cl, d->k_packet, BENCH_PACKET_RAYS, o->wg_packet,
             d->nodes_buf, d->packets_buf, d->rays_buf[s], d->hits_buf, d->n);
    snprintf(name, sizeof name, "ours multi4 %s", set_name[s]);
    job_ours(&jobs[nj++], name, d->cl, d->k_multi, BENCH_MULTI_RAYS, BENCH_DEFAULT_WG_MULTI,
             d->nodes_buf, d->packets_buf, d->rays_buf[s], d->hits_buf, d->n);
  }
  if (sc)
    for (int s = 0; s < BENCH_SETS; ++s)
      for (int k = 0; k < 4; ++k) {
        if (embree_rays_make(rays[s], d->n, widths[k], &er[s][k])) {
          err = WL_ERR_NOMEM;
          goto fail;
        }
        snprintf(name, sizeof name, "embree rtcIntersect%d %s", widths[k], set_name[s]);
        job_embree(&jobs[nj++], name, sc, &er[s][k], s == 0);
      }
  CL_CHECK(bench_run_jobs(jobs, nj, o->runs));
  for (int s = 0; s < BENCH_SETS; ++s) {
    bench_job *js = &jobs[4 * s], *jp = &jobs[4 * s + 1], *ja = &jobs[4 * s + 2];
    bench_job *jm = &jobs[4 * s + 3];
    size_t hm, td, tb, hm2, tb2, hm3, tb3, nhit = 0;
    CL_CHECK(bench_job_run(js, hits, &(double){0}));
    CL_CHECK(bench_job_run(jp, hits_ref, &(double){0}));
    for (size_t i = 0; i < d->n; ++i) nhit += hits[i].prim >= 0;
    compare_hits(hits_ref, hits, d->n, &hm, &td, &tb);
    CL_CHECK(bench_job_run(ja, hits_ref, &(double){0}));
    compare_hits(hits_ref, hits, d->n, &hm2, &td, &tb2);
    CL_CHECK(bench_job_run(jm, hits_ref, &(double){0}));
    compare_hits(hits_ref, hits, d->n, &hm3, &td, &tb3);
    bench_row(js->name, js->mrays, "Mrays/s", "geom_closest, wg %zu, %zu rays, %.1f%% hit",
              js->wg, d->n, 100.0 * (double)nhit / (double)d->n);
    bench_row(jm->name, jm->mrays, "Mrays/s", "geom_closest_multi, wg %zu; vs single-ray: %zu "
              "hit/miss, %zu t not bitwise", jm->wg, hm3, tb3);
    bench_row(jp->name, jp->mrays, "Mrays/s", "geom_closest_packet_soa, wg %zu; vs single-ray: "
              "%zu hit/miss, %zu t not bitwise", jp->wg, hm, tb);
    bench_row(ja->name, ja->mrays, "Mrays/s", "geom_closest_packet, wg %zu; vs single-ray: %zu "
              "hit/miss, %zu t not bitwise", ja->wg, hm2, tb2);
    if (!sc) continue;
    bench_job *best = NULL;
    for (int k = 0; k < 4; ++k) {
      bench_job *je = &jobs[4 * BENCH_SETS + 4 * s + k];
      if (o->sweep) bench_row(je->name, je->mrays, "Mrays/s", NULL);
      if (!best || je->mrays > best->mrays) best = je;
    }
    CL_CHECK(bench_job_run(best, hits_ref, &(double){0}));
    compare_hits(hits, hits_ref, d->n, &hm, &td, &tb);
    snprintf(name, sizeof name, "embree %s (best)", set_name[s]);
    bench_row(name, best->mrays, "Mrays/s", "rtcIntersect%d, %d pthreads; vs ours: %zu "
              "hit/miss, %zu t differ > 1e-4", best->er->width, EMBREE_THREADS, hm, td);
    const bench_job *ob = js;
    if (jm->mrays > ob->mrays) ob = jm;
    if (jp->mrays > ob->mrays) ob = jp;
    snprintf(name, sizeof name, "ratio ours/embree %s", set_name[s]);
    bench_row(name, ob->mrays / best->mrays, "x", "best of ours (%s) / best of Embree",
              ob->name + 5);
    snprintf(name, sizeof name, "ratio single-ray/embree %s", set_name[s]);
    bench_row(name, (jm->mrays > js->mrays ? jm->mrays : js->mrays) / best->mrays, "x",
              "best of single-ray and multi4");
  }
fail:
  for (int s = 0; s < BENCH_SETS; ++s)
    for (int k = 0; k < 4; ++k) embree_rays_free(&er[s][k]);
  return err;
}

/* Work-group sizes, packet width 8 and leaf sizes (--sweep). */
static cl_int bench_sweep(const bench_opts *o, bench_dev *d, const bench_mesh *m) {
  cl_int err = CL_SUCCESS;
  static const size_t wgs[] = {1, 2, 4, 8, 16, 32, 64, 128};
  enum { NWG = sizeof wgs / sizeof wgs[0] };
  bench_job jobs[2 * 3 * NWG];
  int nj = 0;
  char name[64];
  for (int s = 0; s < 2; ++s)
    for (size_t k = 0; k < NWG; ++k) {
      if (wgs[k] >= 8) {
        snprintf(name, sizeof name, "sweep single wg %zu %s", wgs[k], set_name[s]);
        job_ours(&jobs[nj++], name, d->cl, d->k_single, 1, wgs[k], d->nodes_buf,
                 d->packets_buf, d->rays_buf[s], d->hits_buf, d->n);
      }
      if (wgs[k] <= 32) {
        snprintf(name, sizeof name, "sweep packet16 wg %zu %s", wgs[k], set_name[s]);
        job_ours_soa(&jobs[nj++], name, d, d->k_packet_soa, wgs[k], d->nodes_buf,
                     d->packets_buf, s);
        snprintf(name, sizeof name, "sweep packet8 wg %zu %s", wgs[k], set_name[s]);
        job_ours_soa(&jobs[nj++], name, d, d->k_packet8_soa, wgs[k], d->nodes_buf,
                     d->packets_buf, s);
        jobs[nj - 1].rays_per_item = BENCH_PACKET_RAYS / 2;
      }
    }
  CL_CHECK(bench_run_jobs(jobs, nj, o->runs));
  for (int k = 0; k < nj; ++k) bench_row(jobs[k].name, jobs[k].mrays, "Mrays/s", NULL);

  static const int leaves[] = {4, 8, 16};
  enum { NL = sizeof leaves / sizeof leaves[0] };
  wl_bvh trees[NL];
  cl_mem bufs[NL][2];
  memset(trees, 0, sizeof trees);
  memset(bufs, 0, sizeof bufs);
  nj = 0;
  for (int k = 0; k < NL; ++k) {
    wl_bvh_params bp = {0};
    bp.max_leaf = leaves[k];
    snprintf(name, sizeof name, "sweep leaf %d build", leaves[k]);
    if ((err = bench_build(m, o->runs, &bp, name, &trees[k]))) goto fail;
    CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_ONLY, trees[k].num_nodes * sizeof(wl_bvh4_node),
                          trees[k].nodes, &bufs[k][0]));
    CL_CHECK(wl_cl_buffer(d->cl, CL_MEM_READ_ONLY, trees[k].num_packets * sizeof(wl_tri4),
                          trees[k].packets, &bufs[k][1]));
    for (int s = 0; s < 2; ++s) {
      snprintf(name, sizeof name, "sweep leaf %d single %s", leaves[k], set_name[s]);
      job_ours(&jobs[nj++], name, d->cl, d->k_single, 1, o->wg, bufs[k][0], bufs[k][1],
               d->rays_buf[s], d->hits_buf, d->n);
      snprintf(name, sizeof name, "sweep leaf %d packet16 %s", leaves[k], set_name[s]);
      job_ours_soa(&jobs[nj++], name, d, d->k_packet_soa, o->wg_packet, bufs[k][0], bufs[k][1],
                   s);
    }
  }
  CL_CHECK(bench_run_jobs(jobs, nj, o->runs));
  for (int k = 0; k < nj; ++k) bench_row(jobs[k].name, jobs[k].mrays, "Mrays/s", NULL);
fail:
  for (int k = 0; k < NL; ++k) {
    wl_cl_release(d->cl, &bufs[k][0], trees[k].num_nodes * sizeof(wl_bvh4_node));
    wl_cl_release(d->cl, &bufs[k][1], trees[k].num_packets * sizeof(wl_tri4));
    wl_bvh_free(&trees[k]);
  }
  return err;
}

/* ---- main ---- */

static const char usage[] =
    "usage: wl_bench [--runs N] [--pool-runs N] [--pool-runs-photons N] [--json [FILE|-]]\n"
    "                [--size WxH] [--wg N]\n"
    "                [--wg-packet N] [--sweep] [--no-embree] [--no-render] [--no-ocean]\n"
    "                [--no-photons] [--no-texture] [--scanline] [--leaf N] [--bins N]\n"
    "                [--cost-node X]\n"
    "                [--cost-packet X] [--build-threads N] [--no-convergence]\n"
    "                [--conv-ref SECONDS] [--only PARTS]\n"
    "  --runs N       rounds of every timed job and processes of the compile figures (5)\n"
    "  --pool-runs N  whole pool renders with pt (5)\n"
    "  --pool-runs-photons N  the same with pm and with sppm (1: minutes a render; 0: skip)\n"
    "  --json FILE    also write the table as JSON to FILE (--json=FILE; '-' or no FILE:\n"
    "                 stdout, and the table goes to stderr)\n"
    "  --conv-ref S   seconds of the sppm reference the convergence part measures the\n"
    "                 10, 30, 100 s renders against (200; the part takes S + 280 s)\n"
    "  --only PARTS   comma list of trace (BVH build and Mrays/s), render (compile and\n"
    "                 pool seconds), rays (in-render ray rates against the bench\n"
    "                 kernels), ocean, photons (kd-tree), texture, media (the\n"
    "                 underwater scene, beam and march), convergence (relMSE against\n"
    "                 time: sppm and pm); default all\n";

static int parse_args(int argc, char **argv, bench_opts *o) {
  memset(o, 0, sizeof *o);
  o->runs = 5;
  o->pool_runs = 5;
  o->pool_runs_photons = 1;
  o->width = o->height = 500;
  o->embree = 1;
  o->trace = 1;
  o->render = 1;
  o->rays = 1;
  o->media = 1;
  o->ocean = 1;
  o->photons = 1;
  o->texture = 1;
  o->convergence = 1;
  o->conv_ref = 200;
  o->wg = BENCH_DEFAULT_WG;
  o->wg_packet = BENCH_DEFAULT_WG_PACKET;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
      fputs(usage, stdout);
      exit(0);
    } else if (!strcmp(argv[i], "--runs") && i + 1 < argc) o->runs = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--pool-runs") && i + 1 < argc) o->pool_runs = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--pool-runs-photons") && i + 1 < argc)
      o->pool_runs_photons = atoi(argv[++i]);
    else if (!strncmp(argv[i], "--json=", 7)) o->json = *(argv[i] + 7) ? argv[i] + 7 : "-";
    else if (!strcmp(argv[i], "--json"))
      o->json = i + 1 < argc && (argv[i + 1][0] != '-' || !strcmp(argv[i + 1], "-"))
                    ? argv[++i] : "-";
    else if (!strcmp(argv[i], "--size") && i + 1 < argc) {
      if (sscanf(argv[++i], "%dx%d", &o->width, &o->height) != 2) return WL_ERR_ARGS;
    } else if (!strcmp(argv[i], "--wg") && i + 1 < argc) o->wg = (size_t)atoi(argv[++i]);
    else if (!strcmp(argv[i], "--wg-packet") && i + 1 < argc)
      o->wg_packet = (size_t)atoi(argv[++i]);
    else if (!strcmp(argv[i], "--sweep")) o->sweep = 1;
    else if (!strcmp(argv[i], "--leaf") && i + 1 < argc) o->bvh.max_leaf = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--bins") && i + 1 < argc) o->bvh.bins = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--cost-node") && i + 1 < argc)
      o->bvh.cost_node = (float)atof(argv[++i]);
    else if (!strcmp(argv[i], "--cost-packet") && i + 1 < argc)
      o->bvh.cost_packet = (float)atof(argv[++i]);
    else if (!strcmp(argv[i], "--build-threads") && i + 1 < argc)
      o->bvh.threads = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--no-embree")) o->embree = 0;
    else if (!strcmp(argv[i], "--no-render")) o->render = 0;
    else if (!strcmp(argv[i], "--no-ocean")) o->ocean = 0;
    else if (!strcmp(argv[i], "--no-photons")) o->photons = 0;
    else if (!strcmp(argv[i], "--no-texture")) o->texture = 0;
    else if (!strcmp(argv[i], "--no-convergence")) o->convergence = 0;
    else if (!strcmp(argv[i], "--conv-ref") && i + 1 < argc) o->conv_ref = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--scanline")) o->scanline = 1;
    else if (!strcmp(argv[i], "--only") && i + 1 < argc) {
      const char *l = argv[++i];
      char part[32];
      o->trace = o->render = o->rays = o->ocean = o->photons = o->texture = o->media = 0;
      o->convergence = 0;
      while (*l) {
        size_t k = strcspn(l, ",");
        snprintf(part, sizeof part, "%.*s", (int)(k < 31 ? k : 31), l);
        if (!strcmp(part, "trace")) o->trace = 1;
        else if (!strcmp(part, "render")) o->render = 1;
        else if (!strcmp(part, "rays")) o->rays = 1;
        else if (!strcmp(part, "ocean")) o->ocean = 1;
        else if (!strcmp(part, "photons")) o->photons = 1;
        else if (!strcmp(part, "texture")) o->texture = 1;
        else if (!strcmp(part, "media")) o->media = 1;
        else if (!strcmp(part, "convergence")) o->convergence = 1;
        else {
          fprintf(stderr, "wl_bench: --only: unknown part '%s'\n", part);
          return WL_ERR_ARGS;
        }
        l += k + (l[k] == ',');
      }
    } else {
      fputs(usage, stderr);
      return WL_ERR_ARGS;
    }
  }
  if (o->runs < 1 || o->runs > 63 || o->pool_runs < 1 || o->pool_runs > 16 ||
      o->pool_runs_photons < 0 || o->pool_runs_photons > 16 || o->width < 1 ||
      o->height < 1 || o->wg < 1 || o->wg_packet < 1 || o->conv_ref < 0 || o->conv_ref > 86400) {
    fputs(usage, stderr);
    return WL_ERR_ARGS;
  }
  return 0;
}

/* The parts after the ray tracing figures; each adds its own sections. */
static void bench_parts(const bench_opts *o) {
  if (o->render && bench_render(o->runs, o->pool_runs, o->pool_runs_photons) != 0) {
    bench_section("render");
    bench_row("whole-render figures", NAN, "", "failed (is build/waterlight built? see stderr)");
  }
  if (o->rays && bench_pathrays(o->runs) != 0) {
    bench_section("render rays");
    bench_row("in-render ray rates", NAN, "", "failed (see stderr)");
  }
  if (o->ocean && bench_ocean() != 0) {
    bench_section("ocean");
    bench_row("ocean figures", NAN, "", "failed (see stderr)");
  }
  if (o->photons) {
    if (!bench_kdtree) {
      bench_section("photons");
      bench_row("kd-tree build", NAN, "ms", "not there yet: tools/bench_kdtree.c (issue 4)");
      bench_row("k-NN queries", NAN, "Mq/s", "not there yet: tools/bench_kdtree.c (issue 4)");
    } else if (bench_kdtree() != 0) {
      bench_section("photons");
      bench_row("photon figures", NAN, "", "bench_kdtree failed (see stderr)");
    }
  }
  if (o->media && bench_media(o->pool_runs_photons) != 0) {
    bench_section("media");
    bench_row("underwater figures", NAN, "", "failed (see stderr)");
  }
  if (o->convergence && bench_convergence(o->conv_ref) != 0) {
    bench_section("convergence");
    bench_row("error against time", NAN, "", "failed (see stderr)");
  }
  if (o->texture && bench_texture && bench_texture() != 0) {
    bench_section("texture");
    bench_row("texture figures", NAN, "", "bench_texture failed (see stderr)");
  }
}

int main(int argc, char **argv) {
  bench_opts opt;
  wl_log_set_sink(wl_log_stderr, NULL);
  if (parse_args(argc, argv, &opt)) return 2;
  char args[1024] = "";
  for (int i = 1; i < argc; ++i) {
    size_t l = strlen(args);
    snprintf(args + l, sizeof args - l, "%s%s", i > 1 ? " " : "", argv[i]);
  }
  double t_start = wl_now();
  machine_start(&g_machine);
  int rc = 1;
  cl_int err = CL_SUCCESS;
  bench_mesh mesh;
  bench_dev dev;
  wl_bvh bvh;
  RTCDevice rtc = NULL;
  RTCScene sc = NULL;
  memset(&mesh, 0, sizeof mesh);
  memset(&dev, 0, sizeof dev);
  memset(&bvh, 0, sizeof bvh);
  size_t n = (size_t)opt.width * (size_t)opt.height;
  wl_ray *prim = malloc(n * sizeof *prim), *inco = malloc(n * sizeof *inco);
  wl_ray *phot = malloc(n * sizeof *phot);
  wl_hit *hits = malloc(n * sizeof *hits), *hits_ref = malloc(n * sizeof *hits_ref);
  if (!prim || !inco || !phot || !hits || !hits_ref) goto fail;
  if (!opt.trace) { /* the machine's device without the ray-tracing figures */
    CL_CHECK(wl_cl_create(-1, NULL, &dev.cl));
    machine_device(&g_machine, dev.cl);
    wl_cl_destroy(dev.cl);
    dev.cl = NULL;
    goto parts;
  }
  if (bench_load_pool(&mesh)) goto fail;
  fprintf(stderr, "wl_bench: scene %s: %zu triangles; %dx%d rays (%s order), median of %d "
                  "interleaved runs\n", mesh.source, mesh.num_tris, opt.width, opt.height,
          opt.scanline ? "scanline" : "4x4 tile", opt.runs);

  bench_section("bvh");
  if (bench_build(&mesh, opt.runs, &opt.bvh, "bvh build (pool)", &bvh)) goto fail;
  CL_CHECK(bench_dev_open(&dev, &bvh, n));
  machine_device(&g_machine, dev.cl);
  fprintf(stderr, "wl_bench: device %s\n", dev.cl->device_name);

  bench_rays_primary(prim, opt.width, opt.height, !opt.scanline);
  CL_CHECK(bench_dev_rays(&dev, 0, prim));
  CL_CHECK(bench_dev_hits(&dev, 0, opt.wg, hits));
  bench_rays_incoherent(&mesh, prim, hits, n, inco);
  CL_CHECK(bench_dev_rays(&dev, 1, inco));
  if (bench_rays_photon(dev.cl, n, phot)) goto fail;
  CL_CHECK(bench_dev_rays(&dev, 2, phot));

  if (opt.embree) {
    double ems;
    rtc = rtcNewDevice("threads=2");
    if (!rtc) goto fail;
    sc = embree_scene(rtc, &mesh, RTC_BUILD_QUALITY_MEDIUM, &ems);
    bench_row("embree build (medium, 2 thr)", ems, "ms", "single run, for reference");
    bench_row("ratio ours/embree build", bench_value("bvh", "bvh build (pool)") / ems, "x",
              "median of ours / Embree's single run (lower is faster)");
  }
  const wl_ray *sets[BENCH_SETS] = {prim, inco, phot};
  if (getenv("WL_BENCH_DUMP")) { /* raw wl_ray arrays: rays_p.bin, rays_i.bin, rays_f.bin */
    for (int s = 0; s < BENCH_SETS; ++s) {
      char path[1024];
      snprintf(path, sizeof path, "%s/rays_%c.bin", getenv("WL_BENCH_DUMP"), "pif"[s]);
      FILE *f = fopen(path, "wb");
      if (f) {
        fwrite(sets[s], sizeof(wl_ray), n, f);
        fclose(f);
      }
    }
  }
  bench_section("trace");
  CL_CHECK(bench_trace(&opt, &dev, sc, sets, hits, hits_ref));
  if (opt.sweep) {
    bench_section("sweep");
    CL_CHECK(bench_sweep(&opt, &dev, &mesh));
  }
  /* the ray-tracing device and Embree's threads are released before the renders run */
  if (sc) rtcReleaseScene(sc);
  if (rtc) rtcReleaseDevice(rtc);
  sc = NULL;
  rtc = NULL;
  bench_dev_free(&dev);
parts:
  bench_parts(&opt);
  rc = 0;
fail:
  if (err) fprintf(stderr, "wl_bench: OpenCL error %s\n", wl_cl_err_name(err));
  if (sc) rtcReleaseScene(sc);
  if (rtc) rtcReleaseDevice(rtc);
  bench_dev_free(&dev);
  wl_bvh_free(&bvh);
  if (mesh.pos || mesh.tris) bench_mesh_free(&mesh);
  free(prim);
  free(inco);
  free(phot);
  free(hits);
  free(hits_ref);
  g_machine.seconds = wl_now() - t_start;
  read_loadavg(g_machine.load_end);
  if (g_nrows) {
    bench_print_table(opt.json && !strcmp(opt.json, "-") ? stderr : stdout, args);
    if (opt.json && bench_write_json(opt.json, args)) rc = 1;
  }
  return rc;
}
