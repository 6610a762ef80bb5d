/* bench_render.c: whole-render figures for wl_bench, measured through the real command line
 * (build/waterlight, $WL_BIN) so that they are what a user gets:
 *   compile cold  a 32x32, 1-spp render of the pool with a fresh, empty POCL_CACHE_DIR: the
 *                 kernels' front-end build (clBuildProgram) and the whole process time
 *   compile warm  the same with PoCL's cache filled
 *   pool          scenes/pool.json at its own 500x500 x 100 spp: seconds and Mrays/s
 * Each figure is the median of `runs` runs (runs_full for the long pool render).
 * Results print as rows "name  value unit  note" like the rest of the bench table. */
#define _POSIX_C_SOURCE 200809L
#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cl_util.h"

typedef struct {
  double seconds, compile_s, render_s, rays_per_s;
} render_result;

static int cmp_d(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}
static double med(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, cmp_d);
  return n ? (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2])) : 0;
}

/* Runs one render; env is prepended to the command (e.g. "POCL_CACHE_DIR=..."). */
static int run_render(const char *bin, const char *env, const char *args, render_result *r) {
  char cmd[4096], json[64];
  snprintf(json, sizeof json, "/tmp/wl_bench_%ld.json", (long)getpid());
  snprintf(cmd, sizeof cmd, "%s %s render %s --quiet --stats-json %s -o /tmp/wl_bench_%ld.exr",
           env, bin, args, json, (long)getpid());
  double t0 = wl_now();
  int rc = system(cmd);
  double wall = wl_now() - t0;
  if (rc != 0) {
    fprintf(stderr, "wl_bench: '%s' failed (%d)\n", cmd, rc);
    return -1;
  }
  FILE *f = fopen(json, "r");
  if (!f) return -1;
  char buf[16384];
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  fclose(f);
  buf[n] = 0;
  cJSON *j = cJSON_Parse(buf);
  if (!j) return -1;
  r->seconds = wall;
  r->compile_s = cJSON_GetNumberValue(cJSON_GetObjectItem(j, "compile_seconds"));
  r->render_s = cJSON_GetNumberValue(cJSON_GetObjectItem(j, "render_seconds"));
  r->rays_per_s = cJSON_GetNumberValue(cJSON_GetObjectItem(j, "rays_per_second"));
  cJSON_Delete(j);
  return 0;
}

static void row(const char *name, double v, const char *unit, const char *note) {
  printf("%-34s %12.3f %-8s %s\n", name, v, unit, note);
}

int bench_render(int runs, int runs_full) {
  const char *bin = getenv("WL_BIN") && *getenv("WL_BIN") ? getenv("WL_BIN") : "build/waterlight";
  const char *small = "scenes/pool.json --set film.width=32 --set film.height=32 --set film.spp=1";
  double cold_b[16], cold_t[16], warm_b[16], warm_t[16], full_t[16], full_r[16];
  if (runs > 16) runs = 16;
  if (runs_full > 16) runs_full = 16;
  char dir[128], env[256];
  snprintf(dir, sizeof dir, "/tmp/wl_bench_pocl_%ld", (long)getpid());
  for (int i = 0; i < runs; ++i) {
    render_result r;
    char sub[200];
    snprintf(sub, sizeof sub, "%s_%d", dir, i);
    mkdir(sub, 0755);
    snprintf(env, sizeof env, "POCL_CACHE_DIR=%s", sub);
    if (run_render(bin, env, small, &r)) return -1;
    cold_b[i] = r.compile_s;
    cold_t[i] = r.seconds;
    if (run_render(bin, env, small, &r)) return -1; /* same cache, now filled */
    warm_b[i] = r.compile_s;
    warm_t[i] = r.seconds;
    char rm[256];
    snprintf(rm, sizeof rm, "rm -rf %s", sub);
    if (system(rm) != 0) fprintf(stderr, "wl_bench: could not remove %s\n", sub);
  }
  printf("\n== whole renders through %s (median of %d)\n", bin, runs);
  row("kernel build cold (clBuildProgram)", med(cold_b, runs), "s", "path_trace.cl, pool flags");
  row("kernel build warm (PoCL cache)", med(warm_b, runs), "s", "");
  row("pool 32x32x1 process, cold cache", med(cold_t, runs), "s", "incl. PoCL JIT at first launch");
  row("pool 32x32x1 process, warm cache", med(warm_t, runs), "s", "scene load + BVH + 1 pass");
  for (int i = 0; i < runs_full; ++i) {
    render_result r;
    if (run_render(bin, "", "scenes/pool.json", &r)) return -1;
    full_t[i] = r.seconds;
    full_r[i] = r.rays_per_s * 1e-6;
  }
  char note[128];
  snprintf(note, sizeof note, "500x500 x 100 spp, pt (median of %d)", runs_full);
  row("pool render, whole process", med(full_t, runs_full), "s", note);
  row("pool render rays", med(full_r, runs_full), "Mrays/s", "closest + shadow rays / render s");
  return 0;
}
