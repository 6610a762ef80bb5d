/* bench_render.c: whole-render figures for wl_bench, measured through the real command line
 * (build/waterlight, $WL_BIN) so that they are what a user gets. Rows (bench.h):
 *   compile  a 32x32, 1-spp render of the pool with a fresh, empty POCL_CACHE_DIR: the
 *            kernels' front-end build (clBuildProgram, the stats' compile_seconds) and the
 *            whole process time; then the same with PoCL's cache filled. Median of `runs`
 *            processes (cold and warm alternate, so drift hits both alike); the ratio
 *            cold/warm is a row of its own.
 *   render   scenes/pool.json at its own 500x500 x 100 spp, once per integrator of
 *            bench_integrators[] that the renderer implements: whole-process seconds,
 *            render-loop seconds and Mrays/s (pt) or photons/s and kd-tree ms (pm, sppm),
 *            median of `runs_full` renders for pt and `runs_photons` for the photon maps
 *            (their pool renders take minutes), interleaved over the integrators; each
 *            integrator but pt gets its ratio to pt of the same run. An integrator counts
 *            as implemented when a 16x16 probe render with --set integrator.type=X exits 0
 *            and its --stats-json names X and carries a photon figure (a key containing
 *            "photon") or WL_FEAT_PHOTONS=1 in its feature_flags: the scene parser
 *            accepted pm and sppm before their kernels existed and rendered pt then, which
 *            must not be timed as pm. An integrator that is not implemented gets an n/a row
 *            saying so.
 * int bench_render(int runs, int runs_full, int runs_photons) returns 0, or -1 when a render
 * failed. */
#define _POSIX_C_SOURCE 200809L
#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "bench.h"
#include "cl_util.h"

#define BR_MAX_RUNS 16

/* The pool scene's seconds per integrator: pt first (the baseline), then the photon maps
 * (issue 4). Extra --set overrides per integrator go in `sets`. */
static const struct {
  const char *type, *sets;
  int photons; /* runs: the photon-map renders of the pool take minutes (runs_photons) */
} bench_integrators[] = {
    {"pt", "", 0},
    {"pm", "--set integrator.type=pm", 1},
    {"sppm", "--set integrator.type=sppm", 1},
};
enum { BR_NINTEG = sizeof bench_integrators / sizeof bench_integrators[0] };

typedef struct {
  double seconds, compile_s, render_s, rays_per_s, spp_done;
  char integrator[16];
  int has_photons;         /* a stats key containing "photon" */
  double photons_per_s;    /* photons.photons_per_second (pm, sppm), else NAN */
  double photon_trace_s;   /* photons.trace_seconds */
  double kdtree_ms;        /* photons.kdtree_ms */
  double precompute_ms;    /* photons.precompute_ms (pm's irradiance at the photons) */
  double volume_stored;    /* photons.volume.stored (pm with media), else NAN */
  double volume_kdtree_ms; /* photons.volume.kdtree_ms */
  double shade_s;          /* stage_seconds.shade (where the volume estimate runs) */
} render_result;

static double num_or_nan(const cJSON *o, const char *key) {
  const cJSON *v = o ? cJSON_GetObjectItem(o, key) : NULL;
  return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

/* Runs one render into out (NULL: a scratch file); env is prepended to the command (e.g.
 * "POCL_CACHE_DIR=..."). */
static int run_render_to(const char *bin, const char *env, const char *args, const char *out,
                         render_result *r) {
  char cmd[4096], json[64], scratch[64];
  snprintf(json, sizeof json, "/tmp/wl_bench_%ld.json", (long)getpid());
  snprintf(scratch, sizeof scratch, "/tmp/wl_bench_%ld.exr", (long)getpid());
  snprintf(cmd, sizeof cmd, "%s %s render %s --quiet --stats-json %s -o %s", env, bin, args,
           json, out ? out : scratch);
  remove(json);
  double t0 = wl_now();
  int rc = system(cmd);
  double wall = wl_now() - t0;
  if (rc != 0) {
    fprintf(stderr, "wl_bench: '%s' failed (%d)\n", cmd, rc);
    return -1;
  }
  FILE *f = fopen(json, "r");
  if (!f) return -1;
  char buf[65536];
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  fclose(f);
  buf[n] = 0;
  cJSON *j = cJSON_Parse(buf);
  if (!j) return -1;
  memset(r, 0, sizeof *r);
  r->seconds = wall;
  r->compile_s = cJSON_GetNumberValue(cJSON_GetObjectItem(j, "compile_seconds"));
  r->render_s = cJSON_GetNumberValue(cJSON_GetObjectItem(j, "render_seconds"));
  r->rays_per_s = cJSON_GetNumberValue(cJSON_GetObjectItem(j, "rays_per_second"));
  r->spp_done = num_or_nan(j, "spp_done");
  const char *integ = cJSON_GetStringValue(cJSON_GetObjectItem(j, "integrator"));
  snprintf(r->integrator, sizeof r->integrator, "%s", integ ? integ : "");
  for (const cJSON *c = j->child; c; c = c->next)
    if (c->string && strstr(c->string, "photon")) r->has_photons = 1;
  const char *flags = cJSON_GetStringValue(cJSON_GetObjectItem(j, "feature_flags"));
  if (flags && strstr(flags, "WL_FEAT_PHOTONS=1")) r->has_photons = 1;
  const cJSON *ph = cJSON_GetObjectItem(j, "photons");
  r->photons_per_s = num_or_nan(ph, "photons_per_second");
  r->photon_trace_s = num_or_nan(ph, "trace_seconds");
  r->kdtree_ms = num_or_nan(ph, "kdtree_ms");
  r->precompute_ms = num_or_nan(ph, "precompute_ms");
  const cJSON *vol = ph ? cJSON_GetObjectItem(ph, "volume") : NULL;
  r->volume_stored = num_or_nan(vol, "stored");
  r->volume_kdtree_ms = num_or_nan(vol, "kdtree_ms");
  r->shade_s = num_or_nan(cJSON_GetObjectItem(j, "stage_seconds"), "shade");
  cJSON_Delete(j);
  remove(json);
  return 0;
}

static int run_render(const char *bin, const char *env, const char *args, render_result *r) {
  return run_render_to(bin, env, args, NULL, r);
}

static int bench_compile(const char *bin, int runs) {
  const char *small = "scenes/pool.json --set film.width=32 --set film.height=32 --set film.spp=1";
  double cold_b[BR_MAX_RUNS], cold_t[BR_MAX_RUNS], warm_b[BR_MAX_RUNS], warm_t[BR_MAX_RUNS];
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
  bench_section("compile");
  double cb = bench_median(cold_b, runs), wb = bench_median(warm_b, runs);
  bench_row("kernel build cold (clBuildProgram)", cb, "s",
            "path_trace.cl, pool flags, empty PoCL cache; median of %d", runs);
  bench_row("kernel build warm (PoCL cache)", wb, "s", "median of %d", runs);
  bench_row("ratio kernel build cold/warm", cb / wb, "x", "what the PoCL cache saves");
  bench_row("pool 32x32x1 process, cold cache", bench_median(cold_t, runs), "s",
            "incl. PoCL JIT at first launch; median of %d", runs);
  bench_row("pool 32x32x1 process, warm cache", bench_median(warm_t, runs), "s",
            "scene load + BVH + 1 pass; median of %d", runs);
  return 0;
}

/* 1 when `type` really renders (see the file comment), 0 when not, with why in `why`. */
static int integrator_available(const char *bin, int k, char *why, size_t n) {
  render_result r;
  char args[512];
  if (!strcmp(bench_integrators[k].type, "pt")) return 1;
  snprintf(args, sizeof args, "scenes/pool.json --set film.width=16 --set film.height=16 "
           "--set film.spp=1 %s", bench_integrators[k].sets);
  if (run_render(bin, "", args, &r)) {
    snprintf(why, n, "not implemented yet: integrator.type=%s fails (see stderr)",
             bench_integrators[k].type);
    return 0;
  }
  if (strcmp(r.integrator, bench_integrators[k].type) || !r.has_photons) {
    snprintf(why, n, "not implemented yet: integrator.type=%s is accepted but renders "
             "without photons (no photon figure in --stats-json)", bench_integrators[k].type);
    return 0;
  }
  return 1;
}

static int bench_pool(const char *bin, int runs_pt, int runs_photons) {
  static double t[BR_NINTEG][BR_MAX_RUNS], rs[BR_NINTEG][BR_MAX_RUNS], mr[BR_NINTEG][BR_MAX_RUNS];
  static double pps[BR_NINTEG][BR_MAX_RUNS], kd[BR_NINTEG][BR_MAX_RUNS];
  static double pre[BR_NINTEG][BR_MAX_RUNS];
  int avail[BR_NINTEG], nruns[BR_NINTEG];
  char why[BR_NINTEG][160], args[512];
  for (int k = 0; k < BR_NINTEG; ++k) {
    nruns[k] = bench_integrators[k].photons ? runs_photons : runs_pt;
    avail[k] = nruns[k] > 0 && integrator_available(bin, k, why[k], sizeof why[k]);
    if (nruns[k] <= 0) snprintf(why[k], sizeof why[k], "skipped (--pool-runs-photons 0)");
  }
  for (int i = 0; i < BR_MAX_RUNS; ++i)
    for (int k = 0; k < BR_NINTEG; ++k) {
      if (!avail[k] || i >= nruns[k]) continue;
      render_result r;
      snprintf(args, sizeof args, "scenes/pool.json %s", bench_integrators[k].sets);
      if (run_render(bin, "", args, &r)) return -1;
      t[k][i] = r.seconds;
      rs[k][i] = r.render_s;
      mr[k][i] = r.rays_per_s * 1e-6;
      pps[k][i] = r.photons_per_s * 1e-6;
      kd[k][i] = r.kdtree_ms;
      pre[k][i] = r.precompute_ms;
    }
  bench_section("render");
  double pt_s = NAN;
  char name[96];
  for (int k = 0; k < BR_NINTEG; ++k) {
    const char *ty = bench_integrators[k].type;
    snprintf(name, sizeof name, "pool %s, whole process", ty);
    if (!avail[k]) {
      bench_row(name, NAN, "s", "%s", why[k]);
      continue;
    }
    int runs = nruns[k];
    double s = bench_median(t[k], runs);
    if (k == 0) pt_s = s;
    bench_row(name, s, "s", "500x500 x 100 spp (scene defaults); median of %d", runs);
    snprintf(name, sizeof name, "pool %s, render loop", ty);
    bench_row(name, bench_median(rs[k], runs), "s", "render_seconds: no compile, BVH, photons");
    if (!bench_integrators[k].photons) {
      snprintf(name, sizeof name, "pool %s rays", ty);
      bench_row(name, bench_median(mr[k], runs), "Mrays/s", "closest + shadow rays / render s");
    } else {
      snprintf(name, sizeof name, "pool %s photons traced", ty);
      bench_row(name, bench_median(pps[k], runs), "Mphotons/s",
                "photons.photons_per_second of the stats (emission + tracing)");
      snprintf(name, sizeof name, "pool %s kd-tree build", ty);
      bench_row(name, bench_median(kd[k], runs), "ms", "photons.kdtree_ms (all maps)");
      double pc = bench_median(pre[k], runs);
      snprintf(name, sizeof name, "pool %s irradiance precompute", ty);
      if (pc > 0) bench_row(name, pc, "ms", "photons.precompute_ms");
    }
    if (k) {
      snprintf(name, sizeof name, "ratio pool %s/pt", ty);
      bench_row(name, s / pt_s, "x", "whole process, same run (pt: the baseline)");
    }
  }
  return 0;
}

/* scenes/underwater.json (issue 5) at 200x200 x 4 spp with the beam and the marching volume
 * estimate, interleaved: whole seconds, the volume map's size and kd-tree build, and the share
 * of the render loop spent shading (the volume estimate is almost all of it). */
int bench_media(int runs) {
  const char *bin = getenv("WL_BIN") && *getenv("WL_BIN") ? getenv("WL_BIN") : "build/waterlight";
  if (runs > BR_MAX_RUNS) runs = BR_MAX_RUNS;
  bench_section("media");
  static const char *const est[2] = {"beam", "march"};
  static double t[2][BR_MAX_RUNS], shade[2][BR_MAX_RUNS];
  render_result r;
  if (runs <= 0) {
    bench_row("underwater pm beam, whole process", NAN, "s", "skipped (--pool-runs-photons 0)");
    return 0;
  }
  for (int i = 0; i < runs; ++i)
    for (int e = 0; e < 2; ++e) {
      char args[512];
      snprintf(args, sizeof args, "scenes/underwater.json --set film.width=200 --set "
               "film.height=200 --set film.spp=4 --set integrator.volume_estimate=%s", est[e]);
      if (run_render(bin, "", args, &r)) return -1;
      t[e][i] = r.seconds;
      shade[e][i] = r.render_s > 0 ? r.shade_s / r.render_s : NAN;
    }
  for (int e = 0; e < 2; ++e) {
    char name[96];
    snprintf(name, sizeof name, "underwater pm %s, whole process", est[e]);
    bench_row(name, bench_median(t[e], runs), "s",
              "200x200 x 4 spp, 4e6 caustic photons; median of %d", runs);
    snprintf(name, sizeof name, "underwater %s: shading share of render", est[e]);
    bench_row(name, 100 * bench_median(shade[e], runs), "%", "volume estimate + surfaces");
  }
  bench_row("underwater volume photons stored", r.volume_stored, "photons", "32 B each");
  bench_row("underwater volume kd-tree build", r.volume_kdtree_ms, "ms", "photons.volume.kdtree_ms");
  return 0;
}

/* `waterlight compare a b --json`: the relMSE and RMSE of a against the reference b. */
static int compare_images(const char *bin, const char *a, const char *b, double *relmse,
                          double *rmse) {
  char cmd[1024], buf[4096];
  snprintf(cmd, sizeof cmd, "%s compare %s %s --json", bin, a, b);
  FILE *p = popen(cmd, "r");
  if (!p) return -1;
  size_t n = fread(buf, 1, sizeof buf - 1, p);
  buf[n] = 0;
  if (pclose(p) != 0) {
    fprintf(stderr, "wl_bench: '%s' failed\n", cmd);
    return -1;
  }
  cJSON *j = cJSON_Parse(buf);
  if (!j) return -1;
  *relmse = num_or_nan(j, "relmse");
  *rmse = num_or_nan(j, "rmse");
  cJSON_Delete(j);
  return 0;
}

/* Error against render time on the pool (issue 4: "sppm error after 10, 30, 100 s"), as
 * docs/photon-mapping.md measured it by hand: 128x128, film.spp out of reach so that --time
 * (render-loop seconds: kernel build, BVH and pm's photon maps not counted) stops each
 * render; every image against one sppm reference of ref_seconds with another seed. sppm, and
 * pm for comparison (its bias is a floor that more time does not lower). The reference's own
 * error adds to every figure (independent noise: the expected relMSE against it is the
 * image's plus the reference's), so a figure well above the 100 s one of sppm is the image's.
 * ref_seconds <= 0: skipped. Returns 0, or -1 when a render or a comparison failed. */
int bench_convergence(int ref_seconds) {
  const char *bin = getenv("WL_BIN") && *getenv("WL_BIN") ? getenv("WL_BIN") : "build/waterlight";
  static const char *const integ[2] = {"sppm", "pm"};
  static const int budget[3] = {10, 30, 100};
  const char *base = "scenes/pool.json --set film.width=128 --set film.height=128 "
                     "--set film.spp=1000000";
  bench_section("convergence");
  if (ref_seconds <= 0) {
    bench_row("pool sppm relMSE after 10 s", NAN, "", "skipped (--conv-ref 0)");
    return 0;
  }
  char ref[64], img[64], args[512], name[96];
  snprintf(ref, sizeof ref, "/tmp/wl_bench_ref_%ld.exr", (long)getpid());
  snprintf(img, sizeof img, "/tmp/wl_bench_img_%ld.exr", (long)getpid());
  render_result r;
  int rc = -1;
  snprintf(args, sizeof args, "%s --set integrator.type=sppm --set integrator.seed=7 --time %d",
           base, ref_seconds);
  if (run_render_to(bin, "", args, ref, &r)) goto done;
  bench_row("reference: pool sppm, seed 7", r.spp_done, "passes",
            "128x128, --time %d s (render loop); the rows below are against it", ref_seconds);
  for (int k = 0; k < 2; ++k)
    for (int b = 0; b < 3; ++b) {
      double relmse, rmse;
      snprintf(args, sizeof args, "%s --set integrator.type=%s --set integrator.seed=1 --time %d",
               base, integ[k], budget[b]);
      if (run_render_to(bin, "", args, img, &r) || compare_images(bin, img, ref, &relmse, &rmse))
        goto done;
      snprintf(name, sizeof name, "pool %s relMSE after %d s", integ[k], budget[b]);
      bench_row(name, relmse, "", "%.4g; %.0f %s, RMSE %.4g; seed 1, 128x128, --time %d",
                relmse, r.spp_done, !strcmp(integ[k], "sppm") ? "passes" : "spp", rmse,
                budget[b]);
    }
  rc = 0;
done:
  remove(ref);
  remove(img);
  return rc;
}

int bench_render(int runs, int runs_full, int runs_photons) {
  const char *bin = getenv("WL_BIN") && *getenv("WL_BIN") ? getenv("WL_BIN") : "build/waterlight";
  if (runs > BR_MAX_RUNS) runs = BR_MAX_RUNS;
  if (runs_full > BR_MAX_RUNS) runs_full = BR_MAX_RUNS;
  if (runs_photons > BR_MAX_RUNS) runs_photons = BR_MAX_RUNS;
  fprintf(stderr, "wl_bench: whole renders through %s\n", bin);
  if (bench_compile(bin, runs)) return -1;
  return bench_pool(bin, runs_full, runs_photons);
}
