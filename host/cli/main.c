/* main.c: the waterlight command line (the subcommands' options are their --help texts).
 *   waterlight render SCENE [-o OUT]... [--set path=value]... [--quality NAME] [--frames A:B]
 *                     [--time S] [--target-error X] [--max-memory SIZE] [--stats-json FILE] ...
 *   waterlight compare A.exr B.exr [--json] [--threshold X]
 *   waterlight ocean SCENE --export FILE [--frame F]   (host/cli/ocean_cli.c)
 *   waterlight devices
 *   waterlight help | --help, and --help on every subcommand
 * Exit codes: 0 done, 2 bad input (scene, flags, files), 1 runtime failure (OpenCL, I/O),
 * 130 interrupted by SIGINT, 143 by SIGTERM (the image so far is written, marked partial).
 * Nothing lost (issue 27): every output path is checked before any work (exit 2); an output
 * that cannot be written after the render leaves the image in a fallback EXR (exit 1);
 * --checkpoint / --resume continue a killed render bit for bit (host/checkpoint.h).
 */
#define _POSIX_C_SOURCE 200809L
#include <cJSON.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "animate.h"
#include "checkpoint.h"
#include "cl_util.h"
#include "cli.h"
#include "compare.h"
#include "image.h"
#include "ocean.h"
#include "pathtrace.h"
#include "progress.h"
#include "wl_log.h"
#include "scene.h"

#define WL_MAX_SETS 256
#define WL_MAX_OUTPUTS 8

static volatile sig_atomic_t g_interrupt = 0;
static void on_signal(int sig) { g_interrupt = sig; }

static const char *usage_main =
    "waterlight: physically based light above and below water (OpenCL on PoCL)\n"
    "\n"
    "usage: waterlight <command> [options]\n"
    "  render SCENE   render a scene file (see docs/scenes.md)\n"
    "  compare A B    error metrics of image A against reference B\n"
    "  ocean SCENE    export a scene's FFT ocean (--frame F --export .ply/.obj/.exr, or\n"
    "                 --frames A:B --out DIR: displacement, normal and foam EXRs + meshes)\n"
    "  devices        list OpenCL platforms and devices\n"
    "  help           this text; 'waterlight <command> --help' for a command\n"
    "\n"
    "exit codes: 0 done, 2 bad input, 1 runtime failure, 130 interrupted\n";

static const char *usage_render =
    "usage: waterlight render SCENE [options]\n"
    "  -o, --output FILE     write the image (.exr linear float, .png/.ppm sRGB); repeatable;\n"
    "                        default: the scene's film.output, else out/<scene>.exr\n"
    "  --set PATH=VALUE      override a scene field, e.g. --set film.spp=16\n"
    "                        --set materials[water].ior_inside=1.5 (VALUE is JSON or a string)\n"
    "  --exposure STOPS      scale PNG/PPM output by 2^STOPS (default 0)\n"
    "  --device N            OpenCL device number from 'waterlight devices'\n"
    "                        (default: $WATERLIGHT_DEVICE, else the PoCL CPU device)\n"
    "  --stats-json FILE     write the render statistics as JSON\n"
    "  --max-memory SIZE     device memory budget, e.g. 512M or 2G (default: the device's);\n"
    "                        over it, tiles shrink, then the render is refused\n"
    "  --time SECONDS        stop after the pass in flight once the render loop has run\n"
    "                        SECONDS (kernel compile and BVH build not counted)\n"
    "  --target-error X      stop once the estimated relMSE (variance + bias) is <= X\n"
    "                        (checked every 2 passes; refused for pm with\n"
    "                        integrator.precompute false, whose bias is not estimated; pm's\n"
    "                        bias estimate costs ~15% of its shading); film.spp stays the\n"
    "                        cap on passes for both; such a\n"
    "                        stop is not an interruption: exit 0, waterlight:spp holds the\n"
    "                        passes done\n"
    "  --estimate-bias       pm: estimate the error's bias part without --target-error too\n"
    "                        (stats estimated_relmse_bias; ~15% slower shading)\n"
    "  --strict              scene warnings (no light, dropped triangles, repaired\n"
    "                        normals, unsupported glTF parts) are errors (exit 2)\n"
    "  --quality NAME        preset from the pool sweep (docs/tradeoff.md), applied before\n"
    "                        --set: draft (4 spp, max_depth 3), preview (64 spp, max_depth 3),\n"
    "                        final (1024 spp, max_depth 8)\n"
    "  --frames A:B          render frames A..B of an animation (FFT oceans at the shape's\n"
    "                        time + frame/fps); every output and --stats-json gets _NNNN\n"
    "                        before its extension; one renderer serves every frame (the\n"
    "                        sea moved and the BVH refit on the device); each frame is\n"
    "                        written when done, with a line giving the frames' ETA\n"
    "  --fps F               frames per second for --frames (default 24)\n"
    "  --checkpoint SECONDS  every SECONDS (0: after every pass) write the render's state,\n"
    "                        atomically, to <first output>.checkpoint.exr (with --frames:\n"
    "                        each frame's); removed once the render is complete, kept after\n"
    "                        a --time stop or an interrupt\n"
    "  --resume              continue from that checkpoint when it exists (refused, exit 2,\n"
    "                        when it was made from another scene, override or spp); with\n"
    "                        --frames also skip frames whose outputs exist and are complete\n"
    "  --quiet               no progress bar and no stats block\n"
    "  --work-group N        tuning: work-group size of every stage, 1..4096 (default 64,\n"
    "                        16 for the tracing kernels)\n"
    "  --tile-pixels N       tuning: camera paths in flight a tile, >= 64 (default the\n"
    "                        image, at most 2^20; smaller when --max-memory needs it)\n"
    "  -h, --help            this text\n";

static const char *usage_compare =
    "usage: waterlight compare A B [--json] [--threshold X]\n"
    "  error of image A against the reference B, over all pixels and channels:\n"
    "    rmse       sqrt(mean((a-b)^2))\n"
    "    relmse     mean((a-b)^2 / (b^2 + 0.01))\n"
    "    psnr_db    10 log10(1 / mse): the peak is 1.0 (linear radiance, not the image's\n"
    "               maximum); inf when the images are identical\n"
    "    max_abs    max |a-b|\n"
    "    frac_over  fraction of pixels whose largest channel |a-b| exceeds the threshold\n"
    "  --threshold X   per-pixel threshold for frac_over (default 0.016)\n"
    "  --json          print the metrics as one JSON object on stdout (psnr_db null when inf)\n"
    "  -h, --help      this text\n"
    "  A and B must have the same width, height and channel count (else exit 2).\n";

static const char *usage_devices =
    "usage: waterlight devices\n"
    "  lists every OpenCL platform and device with its number for --device\n";

/* --quality presets: --set overrides from the pool sweep of docs/tradeoff.md (pt). */
typedef struct {
  const char *name;
  const char *sets[2];
} wl_quality_preset;
static const wl_quality_preset wl_quality_presets[] = {
    {"draft", {"film.spp=4", "integrator.max_depth=3"}},
    {"preview", {"film.spp=64", "integrator.max_depth=3"}},
    {"final", {"film.spp=1024", "integrator.max_depth=8"}},
};

static int parse_int(const char *s, int *out) {
  char *end = NULL;
  errno = 0;
  long v = strtol(s, &end, 10);
  if (errno || !end || *end || end == s || v < -1000000000L || v > 1000000000L) return -1;
  *out = (int)v;
  return 0;
}

static int parse_double(const char *s, double *out) {
  char *end = NULL;
  errno = 0;
  double v = strtod(s, &end);
  if (errno || !end || *end || end == s || !isfinite(v)) return -1;
  *out = v;
  return 0;
}

/* "512M", "2G", "1.5G", "65536": bytes, with binary K/M/G/T suffixes; > 0. */
static int parse_size(const char *s, double *out) {
  char *end = NULL;
  errno = 0;
  double v = strtod(s, &end);
  if (errno || !end || end == s || !isfinite(v) || !(v > 0)) return -1;
  static const char suf[] = "KMGT";
  if (*end) {
    const char *p = strchr(suf, *end >= 'a' ? *end - 32 : *end);
    if (!p || !*p || end[1]) return -1;
    for (int k = 0; k <= p - suf; ++k) v *= 1024;
  }
  if (v < 1 || v > 1.8e19) return -1;
  *out = v;
  return 0;
}

static int exit_code_for(cl_int err) {
  if (err == CL_SUCCESS) return 0;
  if (err == WL_ERR_SCENE || err == WL_ERR_ARGS) return 2;
  if (err == WL_ERR_INTERRUPTED) return 130;
  return 1;
}

/* Atomic text write: tmp file in the same directory, then rename. */
static int write_text_atomic(const char *path, const char *text) {
  char tmp[WL_PATH_MAX + 32];
  if (snprintf(tmp, sizeof tmp, "%s.tmp%ld", path, (long)getpid()) >= (int)sizeof tmp) return -1;
  FILE *f = fopen(tmp, "w");
  if (!f) return -1;
  int ok = fputs(text, f) >= 0;
  ok = (fclose(f) == 0) && ok;
  if (!ok || rename(tmp, path) != 0) {
    remove(tmp);
    return -1;
  }
  return 0;
}

/* The directory part of path ("." when it has none, "/" for a file at the root). */
static void dir_of(const char *path, char *dir, size_t n) {
  const char *slash = strrchr(path, '/');
  if (!slash) snprintf(dir, n, ".");
  else if (slash == path) snprintf(dir, n, "/");
  else snprintf(dir, n, "%.*s", (int)(slash - path), path);
}

/* Whether a render could write path, checked before any work (issue 27): an image needs a
 * supported extension; the directory must exist, be a directory and take a new file (a
 * probe file is created and removed: this also catches read-only file systems and works for
 * root, whom access() would not refuse); the path itself must not be a directory. what names
 * the option or field that gave the path ("-o", "--stats-json", "film.output (scene.json)").
 * Prints one line and returns 2 when not, else 0. */
static int check_output_path(const char *what, const char *path, int image) {
  char dir[WL_PATH_MAX];
  struct stat sb;
  if (!*path) {
    fprintf(stderr, "waterlight: %s: empty output path\n", what);
    return 2;
  }
  if (strlen(path) >= WL_PATH_MAX - 64) {
    fprintf(stderr, "waterlight: %s %s: path too long\n", what, path);
    return 2;
  }
  if (image) {
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    if (!dot || (slash && dot < slash) ||
        (strcasecmp(dot, ".exr") && strcasecmp(dot, ".png") && strcasecmp(dot, ".ppm"))) {
      fprintf(stderr, "waterlight: %s %s: unsupported output format (use .exr, .png or "
                      ".ppm)\n", what, path);
      return 2;
    }
  }
  dir_of(path, dir, sizeof dir);
  if (stat(dir, &sb) != 0) {
    fprintf(stderr, "waterlight: %s %s: directory '%s' %s\n", what, path, dir,
            errno == ENOENT ? "does not exist" : strerror(errno));
    return 2;
  }
  if (!S_ISDIR(sb.st_mode)) {
    fprintf(stderr, "waterlight: %s %s: '%s' is not a directory\n", what, path, dir);
    return 2;
  }
  if (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
    fprintf(stderr, "waterlight: %s %s: is a directory\n", what, path);
    return 2;
  }
  char probe[WL_PATH_MAX + 32];
  snprintf(probe, sizeof probe, "%s/.waterlight-probe-XXXXXX", dir);
  const int fd = mkstemp(probe);
  if (fd < 0) {
    fprintf(stderr, "waterlight: %s %s: directory '%s' is not writable: %s\n", what, path, dir,
            strerror(errno));
    return 2;
  }
  close(fd);
  unlink(probe);
  return 0;
}

/* The render's progress callback (wl_render_progress): the bar starts with the passes. */
static void show_progress(void *user, double done, double total, double paths) {
  wl_progress *bar = user;
  if (done == 0) wl_progress_begin(bar, "render", total, !bar->enabled);
  else wl_progress_update(bar, done, paths);
}

/* The image of a render whose output could not be written after all (disk full, the
 * directory gone or made read-only during the render; issue 27): it goes, as EXR with the
 * same metadata, to "<stem>.fallback-<pid>.exr" (stem: the failed output's file name
 * without its extension) next to the scene file, else in $TMPDIR, else /tmp. Returns 0
 * with the path in used[n], -1 when every place failed (each reason printed). */
static int write_fallback(const wl_scene *scene, const char *failed, const float *rgb,
                          const wl_image_attr *attrs, int nattrs, char *used, size_t n) {
  const char *base = strrchr(failed, '/');
  base = base ? base + 1 : failed;
  const char *dot = strrchr(base, '.');
  const int len = dot && dot > base ? (int)(dot - base) : (int)strlen(base);
  char dirs[3][WL_PATH_MAX];
  const char *tmpdir = getenv("TMPDIR");
  dir_of(scene->path, dirs[0], sizeof dirs[0]);
  snprintf(dirs[1], sizeof dirs[1], "%s", tmpdir && *tmpdir ? tmpdir : "/tmp");
  snprintf(dirs[2], sizeof dirs[2], "/tmp");
  for (int k = 0; k < 3; ++k) {
    if (k > 0 && !strcmp(dirs[k], dirs[k - 1])) continue;
    char err[1024];
    const int w = snprintf(used, n, "%s/%.*s.fallback-%ld.exr", dirs[k], len, base,
                           (long)getpid());
    if (w < 0 || (size_t)w >= n) continue;
    if (!wl_image_write(used, scene->width, scene->height, 3, rgb, attrs, nattrs, 0, err,
                        sizeof err))
      return 0;
    fprintf(stderr, "waterlight: fallback %s\n", err);
  }
  used[0] = 0;
  return -1;
}

/* One frame's checkpoints (--checkpoint, --resume; host/checkpoint.h): where they go, how
 * often, and the state resumed from. */
typedef struct {
  char path[WL_PATH_MAX];
  double interval_s;     /* < 0: no checkpoints written (a --resume without --checkpoint) */
  double last;           /* when the last one was written (or the frame started) */
  uint64_t hash;         /* wl_checkpoint_scene_hash of this frame */
  int quiet, written, failed;
  int kill_after;        /* test hook ($WL_TEST_KILL_AFTER_CHECKPOINT): SIGKILL itself right
                            after the process's n-th checkpoint, all frames counted (0: never) */
  wl_checkpoint resume;  /* resume.film != NULL: continue from it */
} ckpt_state;

static int ckpt_due(void *user, int passes, int final) {
  const ckpt_state *cs = user;
  (void)passes;
  return cs->interval_s >= 0 && (final || wl_now() - cs->last >= cs->interval_s);
}

/* Writes the checkpoint; a failure is reported once and the render goes on (the final
 * image does not depend on it). */
static void ckpt_save(void *user, const wl_checkpoint *state) {
  ckpt_state *cs = user;
  wl_checkpoint ck = *state; /* shallow: the arrays stay the renderer's */
  char err[1024];
  ck.scene_hash = cs->hash;
  cs->last = wl_now();
  if (wl_checkpoint_write(cs->path, &ck, err, sizeof err)) {
    if (!cs->failed++)
      fprintf(stderr, "\nwaterlight: checkpoint failed (the render goes on): %s\n", err);
    return;
  }
  ++cs->written;
  static int written_in_process = 0; /* the test hook counts over all frames */
  ++written_in_process;
  if (!cs->quiet)
    fprintf(stderr, "\nwaterlight: checkpoint: %d of %d passes in %s\n", ck.passes, ck.spp,
            cs->path);
  if (cs->kill_after > 0 && written_in_process == cs->kill_after) raise(SIGKILL);
}

/* "out/pool_0003.png" -> "out/pool_0003.checkpoint.exr": a frame's checkpoint sits beside its
 * first output. */
static int checkpoint_name(const char *out, char *buf, size_t n) {
  const char *slash = strrchr(out, '/'), *dot = strrchr(out, '.');
  if (!dot || (slash && dot < slash)) dot = out + strlen(out);
  const int k = snprintf(buf, n, "%.*s.checkpoint.exr", (int)(dot - out), out);
  return k < 0 || (size_t)k >= n ? -1 : 0;
}

/* Renders the scene as it is now and writes its outputs and stats; returns the exit code.
 * anim (may be NULL): the animation whose kept renderer renders it (host/animate.h), else a
 * renderer of its own. cs (may be NULL): checkpoints to write and/or the state to resume from; the checkpoint is
 * removed once the frame's outputs are written and the render is complete (kept after a
 * --time or interrupt stop, which --resume can continue). */
static int render_frame(wl_cl *cl, wl_anim *anim, wl_frames_bar *fb, const wl_scene *scene,
                        const wl_render_opts *ro, const wl_render_limits *lim,
                        const char *const *outs, int nout, const char *stats_out,
                        float exposure, int quiet, double t0, ckpt_state *cs) {
  float *rgb = NULL;
  wl_render_stats st;
  char err_msg[1024];
  int rc = 0;
  wl_progress own = {.enabled = !quiet}; /* enabled: whether begin may draw */
  wl_progress *bar = fb ? &fb->bar : &own;
  wl_render_opts o = *ro;
  o.progress = fb ? wl_frames_bar_progress : show_progress;
  o.progress_user = fb ? (void *)fb : (void *)&own;
  wl_checkpoint_hook hook = {0};
  if (cs) {
    hook = (wl_checkpoint_hook){.due = ckpt_due, .save = ckpt_save, .user = cs,
                                .resume = cs->resume.film ? &cs->resume : NULL};
    cs->last = wl_now();
  }
  cl_int err = anim ? wl_anim_render(anim, &o, cs ? &hook : NULL, &rgb, &st)
                   : wl_render_checkpointed(cl, scene, &o, lim, cs ? &hook : NULL, &rgb, &st);
  wl_progress_end(bar);
  if (err) {
    fprintf(stderr, "waterlight: render failed: %s\n", wl_cl_err_name(err));
    rc = exit_code_for(err);
    goto fail;
  }
  int partial = st.stop == WL_STOP_INTERRUPT; /* --time / --target-error stops are complete */
  double total_s = wl_now() - t0;
  {
    char spp[32], secs[32], seed[32], part[8], est[32];
    snprintf(spp, sizeof spp, "%d", st.spp_done);
    snprintf(secs, sizeof secs, "%.3f", total_s);
    snprintf(seed, sizeof seed, "%u", scene->seed);
    snprintf(part, sizeof part, "%d", partial);
    snprintf(est, sizeof est, "%.6g", st.estimated_relmse);
    wl_image_attr attrs[] = {{"waterlight:spp", spp},
                             {"waterlight:seconds", secs},
                             {"waterlight:seed", seed},
                             {"waterlight:integrator", scene->integrator},
                             {"waterlight:partial", part},
                             {"waterlight:stop", wl_stop_names[st.stop]},
                             {"waterlight:estimated_relmse", est},
                             {"waterlight:scene", scene->path}};
    const int nattrs = (int)(sizeof attrs / sizeof attrs[0]);
    const char *failed = NULL;
    for (int i = 0; i < nout; ++i) { /* every output is tried, whatever an earlier one did */
      if (wl_image_write(outs[i], scene->width, scene->height, 3, rgb, attrs, nattrs, exposure,
                         err_msg, sizeof err_msg)) {
        fprintf(stderr, "waterlight: %s\n", err_msg);
        if (!failed) failed = outs[i];
        continue;
      }
      if (!quiet) fprintf(stderr, "waterlight: wrote %s\n", outs[i]);
    }
    if (failed) { /* the render is never dropped: one fallback copy (EXR) of the image */
      char fb[WL_PATH_MAX + 64];
      if (write_fallback(scene, failed, rgb, attrs, nattrs, fb, sizeof fb) == 0)
        fprintf(stderr, "waterlight: %s could not be written; the image was saved to %s\n",
                failed, fb);
      else
        fprintf(stderr, "waterlight: %s could not be written, nor a fallback copy: the image "
                        "is lost\n", failed);
      rc = 1;
      goto fail;
    }
  }
  if (!quiet) wl_cli_print_stats(stderr, scene, &st, cl, total_s);
  if (stats_out) {
    char *txt = wl_cli_stats_json(scene, &st, cl, total_s, partial);
    if (!txt || write_text_atomic(stats_out, txt)) {
      fprintf(stderr, "waterlight: %s: cannot write stats: %s\n", stats_out, strerror(errno));
      rc = 1;
    }
    free(txt);
  }
  if (cs && rc == 0 && st.stop != WL_STOP_TIME && st.stop != WL_STOP_INTERRUPT &&
      access(cs->path, F_OK) == 0 && remove(cs->path) != 0)
    fprintf(stderr, "waterlight: %s: cannot remove the finished render's checkpoint: %s\n",
            cs->path, strerror(errno));
  if (fb && rc == 0 && !partial) wl_frames_bar_done(fb, total_s, st.paths);
  if (partial && rc == 0) {
    fprintf(stderr, "waterlight: interrupted after %d of %d passes; the image so far was "
                    "written%s\n", st.spp_done, scene->spp,
            cs && cs->written ? " (and a checkpoint for --resume)" : "");
    rc = 128 + (g_interrupt ? (int)g_interrupt : SIGINT); /* 130 SIGINT, 143 SIGTERM */
  }
fail:
  free(rgb);
  return rc;
}

/* "out/pool.exr", 7 -> "out/pool_0007.exr" (the frame number before the extension). */
static int frame_name(const char *path, int frame, char *buf, size_t n) {
  const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
  if (!dot || (slash && dot < slash)) dot = path + strlen(path);
  int k = snprintf(buf, n, "%.*s_%04d%s", (int)(dot - path), path, frame, dot);
  return (k < 0 || (size_t)k >= n) ? -1 : 0;
}

/* Whether every output of a frame exists and, for EXR, is marked complete (not partial). */
static int frame_complete(const char *const *outs, int nout) {
  for (int i = 0; i < nout; ++i) {
    if (access(outs[i], R_OK) != 0) return 0;
    const char *dot = strrchr(outs[i], '.');
    if (dot && !strcasecmp(dot, ".exr")) {
      char v[16], err[256];
      if (wl_image_read_attr(outs[i], "waterlight:partial", v, sizeof v, err, sizeof err) ||
          strcmp(v, "0"))
        return 0;
    }
  }
  return 1;
}

/* What `waterlight render` was asked to do (zero = default, but fps 24 and device -1). */
typedef struct {
  const char *scene_path, *stats_path;
  const char *outputs[WL_MAX_OUTPUTS];
  const char *sets[WL_MAX_SETS]; /* the --quality preset's first, then every --set */
  int nout, nsets, quiet, device;
  double exposure;
  wl_render_limits lim;
  const wl_quality_preset *quality;
  int frame_first, frame_last, frames, resume;
  double fps, max_memory;
  int work_group, tile_pixels; /* 0: the renderer's defaults */
  int estimate_bias;           /* --estimate-bias */
  int strict;                  /* --strict: scene warnings are errors */
  double checkpoint_s;         /* --checkpoint SECONDS; < 0: none */
} render_args;

/* Reads the render command line into *ra; -1 to go on, else the exit code to return now
 * (0 after --help, 2 for bad arguments, with the message printed). */
static int parse_render_args(int argc, char **argv, render_args *ra) {
  memset(ra, 0, sizeof *ra);
  ra->device = -1, ra->fps = 24.0, ra->checkpoint_s = -1;
  for (int i = 0; i < argc; ++i) {
    const char *a = argv[i];
    int has_next = i + 1 < argc;
    if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
      fputs(usage_render, stdout);
      return 0;
    } else if ((!strcmp(a, "-o") || !strcmp(a, "--output")) && has_next) {
      if (ra->nout == WL_MAX_OUTPUTS) {
        fprintf(stderr, "waterlight: render: at most %d outputs\n", WL_MAX_OUTPUTS);
        return 2;
      }
      ra->outputs[ra->nout++] = argv[++i];
    } else if (!strcmp(a, "--set") && has_next) {
      if (ra->nsets == WL_MAX_SETS) {
        fprintf(stderr, "waterlight: render: at most %d --set options\n", WL_MAX_SETS);
        return 2;
      }
      ra->sets[ra->nsets++] = argv[++i];
    } else if (!strcmp(a, "--stats-json") && has_next) {
      ra->stats_path = argv[++i];
    } else if (!strcmp(a, "--exposure") && has_next) {
      if (parse_double(argv[++i], &ra->exposure) || fabs(ra->exposure) > 64) {
        fprintf(stderr, "waterlight: render: --exposure '%s': expected a number of stops in "
                        "[-64,64]\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--quality") && has_next) {
      const char *q = argv[++i];
      ra->quality = NULL;
      for (size_t k = 0; k < sizeof wl_quality_presets / sizeof wl_quality_presets[0]; ++k)
        if (!strcmp(q, wl_quality_presets[k].name)) ra->quality = &wl_quality_presets[k];
      if (!ra->quality) {
        fprintf(stderr, "waterlight: render: --quality '%s': expected draft, preview or "
                        "final\n", q);
        return 2;
      }
    } else if (!strcmp(a, "--work-group") && has_next) {
      if (parse_int(argv[++i], &ra->work_group) || ra->work_group < 1 || ra->work_group > 4096) {
        fprintf(stderr, "waterlight: render: --work-group '%s': expected 1..4096\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--tile-pixels") && has_next) {
      if (parse_int(argv[++i], &ra->tile_pixels) || ra->tile_pixels < 64) {
        fprintf(stderr, "waterlight: render: --tile-pixels '%s': expected >= 64\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--max-memory") && has_next) {
      if (parse_size(argv[++i], &ra->max_memory)) {
        fprintf(stderr, "waterlight: render: --max-memory '%s': expected a size such as 512M "
                        "or 2G\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--time") && has_next) {
      if (parse_double(argv[++i], &ra->lim.time_budget_s) || !(ra->lim.time_budget_s > 0)) {
        fprintf(stderr, "waterlight: render: --time '%s': expected seconds > 0\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--target-error") && has_next) {
      if (parse_double(argv[++i], &ra->lim.target_relmse) || !(ra->lim.target_relmse > 0)) {
        fprintf(stderr, "waterlight: render: --target-error '%s': expected a relMSE > 0\n",
                argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--device") && has_next) {
      if (parse_int(argv[++i], &ra->device) || ra->device < 0) {
        fprintf(stderr, "waterlight: render: --device '%s': expected a device number\n",
                argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--frames") && has_next) {
      char tail = 0;
      if (sscanf(argv[++i], "%d:%d%c", &ra->frame_first, &ra->frame_last, &tail) != 2 ||
          ra->frame_first < 0 || ra->frame_last < ra->frame_first ||
          ra->frame_last > 9999999) {
        fprintf(stderr, "waterlight: render: --frames '%s': expected A:B with 0 <= A <= B\n",
                argv[i]);
        return 2;
      }
      ra->frames = 1;
    } else if (!strcmp(a, "--fps") && has_next) {
      if (parse_double(argv[++i], &ra->fps) || !(ra->fps > 0) || ra->fps > 1e6) {
        fprintf(stderr, "waterlight: render: --fps '%s': expected a number > 0\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--checkpoint") && has_next) {
      if (parse_double(argv[++i], &ra->checkpoint_s) || ra->checkpoint_s < 0 ||
          ra->checkpoint_s > 1e9) {
        fprintf(stderr, "waterlight: render: --checkpoint '%s': expected seconds >= 0\n",
                argv[i]);
        return 2;
      }
    } else if (!strcmp(a, "--resume")) {
      ra->resume = 1;
    } else if (!strcmp(a, "--quiet") || !strcmp(a, "-q")) {
      ra->quiet = 1;
    } else if (!strcmp(a, "--estimate-bias")) {
      ra->estimate_bias = 1;
    } else if (!strcmp(a, "--strict")) {
      ra->strict = 1;
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "waterlight: render: unknown option or missing value: '%s' (see "
                      "'waterlight render --help')\n", a);
      return 2;
    } else if (!ra->scene_path) {
      ra->scene_path = a;
    } else {
      fprintf(stderr, "waterlight: render: unexpected argument '%s'\n", a);
      return 2;
    }
  }
  if (!ra->scene_path) {
    fprintf(stderr, "waterlight: render: no scene file given (see 'waterlight render --help')\n");
    return 2;
  }
  if (ra->quality) { /* the preset's overrides go first, so every --set wins over them */
    const int np = (int)(sizeof ra->quality->sets / sizeof ra->quality->sets[0]);
    if (ra->nsets + np > WL_MAX_SETS) {
      fprintf(stderr, "waterlight: render: at most %d --set options\n", WL_MAX_SETS - np);
      return 2;
    }
    memmove(ra->sets + np, ra->sets, (size_t)ra->nsets * sizeof ra->sets[0]);
    for (int k = 0; k < np; ++k) ra->sets[k] = ra->quality->sets[k];
    ra->nsets += np;
  }
  return -1;
}

/* Sets up frame `frame`'s checkpoints in *cs (the scene already at the frame's time): the
 * file beside the first output, the scene hash, and with --resume the state of an existing
 * checkpoint, refused (exit 2, saying why) when unreadable or made for another render.
 * Returns 0 or the exit code. */
static int frame_checkpoint(const wl_scene *scene, const render_args *ra, int frame,
                            const char *first_out, ckpt_state *cs) {
  char err[1024];
  const char *kill = getenv("WL_TEST_KILL_AFTER_CHECKPOINT");
  wl_checkpoint_free(&cs->resume);
  cs->interval_s = ra->checkpoint_s, cs->quiet = ra->quiet;
  cs->written = cs->failed = 0;
  cs->kill_after = kill ? atoi(kill) : 0;
  if (checkpoint_name(first_out, cs->path, sizeof cs->path)) {
    fprintf(stderr, "waterlight: %s: path too long for its checkpoint's name\n", first_out);
    return 2;
  }
  double t = 0;
  for (size_t i = 0; i < scene->num_oceans; ++i)
    t += scene->oceans[i].time_s + (ra->frames ? frame / ra->fps : 0.0);
  if (wl_checkpoint_scene_hash(scene, ra->scene_path, ra->sets, ra->nsets, frame, t, &cs->hash,
                               err, sizeof err)) {
    fprintf(stderr, "waterlight: %s\n", err);
    return 2;
  }
  if (!ra->resume) return 0;
  if (access(cs->path, F_OK) != 0) {
    if (!ra->quiet)
      fprintf(stderr, "waterlight: --resume: no checkpoint %s, rendering from the start\n",
              cs->path);
    return 0;
  }
  if (wl_checkpoint_read(cs->path, &cs->resume, err, sizeof err)) {
    fprintf(stderr, "waterlight: --resume: %s (delete it to render from the start)\n", err);
    return 2;
  }
  if (wl_checkpoint_matches(&cs->resume, scene, cs->hash, err, sizeof err)) {
    fprintf(stderr, "waterlight: --resume: %s: %s; delete it or render without --resume\n",
            cs->path, err);
    wl_checkpoint_free(&cs->resume);
    return 2;
  }
  if (!ra->quiet)
    fprintf(stderr, "waterlight: resuming from %s: %d of %d passes done\n", cs->path,
            cs->resume.passes, scene->spp);
  return 0;
}

/* Moves the scene to frame `frame`: the FFT oceans at the shape's time + frame / fps; with
 * anim (--frames) on the device after its first frame (host/animate.h), else on the host
 * through oceans. Returns 0 or the exit code. */
static int move_to_frame(wl_scene *scene, const render_args *ra, wl_anim *anim,
                         wl_ocean **oceans, int frame) {
  cl_int err = CL_SUCCESS;
  if (anim) {
    if ((err = wl_anim_move(anim, frame)) != CL_SUCCESS) {
      fprintf(stderr, "waterlight: frame %d: moving the scene failed: %s\n", frame,
              wl_cl_err_name(err));
      return exit_code_for(err);
    }
    return 0;
  }
  for (size_t i = 0; i < scene->num_oceans; ++i) {
    double t = scene->oceans[i].time_s + (ra->frames ? frame / ra->fps : 0.0);
    if ((err = wl_scene_apply_ocean(scene, i, oceans[i], t)) != CL_SUCCESS) {
      fprintf(stderr, "waterlight: ocean evaluation failed: %s\n", wl_cl_err_name(err));
      return exit_code_for(err);
    }
  }
  return 0;
}

/* The oceans of a single render (not --frames), or the animation of --frames, which keeps
 * one renderer for all frames. Returns 0 or the exit code. */
static int open_motion(wl_cl *cl, wl_scene *scene, const render_args *ra,
                       const wl_render_opts *ro, wl_ocean ***oceans, wl_anim **anim) {
  cl_int err;
  if (ra->frames) {
    const wl_anim_desc d = {.fps = ra->fps, .host_mirror = ra->checkpoint_s >= 0 || ra->resume};
    if ((err = wl_anim_open(cl, scene, ro, &ra->lim, &d, anim)) != CL_SUCCESS) {
      fprintf(stderr, "waterlight: animation setup failed: %s\n", wl_cl_err_name(err));
      return exit_code_for(err);
    }
    return 0;
  }
  if (!scene->num_oceans) return 0;
  if (!(*oceans = calloc(scene->num_oceans, sizeof **oceans))) return 1;
  for (size_t i = 0; i < scene->num_oceans; ++i)
    if ((err = wl_ocean_create(cl, &scene->oceans[i].desc, &(*oceans)[i])) != CL_SUCCESS) {
      fprintf(stderr, "waterlight: ocean setup failed: %s\n", wl_cl_err_name(err));
      return exit_code_for(err);
    }
  return 0;
}

/* Renders frames ra->frame_first..frame_last (one when not --frames): the FFT oceans are
 * created once (so clFFT's plans are baked once) and moved to each frame's time before it
 * is rendered; with --frames one renderer serves every frame (host/animate.h). Returns the
 * exit code. */
static int render_frames(wl_cl *cl, wl_scene *scene, const render_args *ra,
                         const wl_render_opts *ro, double t0) {
  wl_ocean **oceans = NULL;
  wl_anim *anim = NULL;
  int rc = 0;
  wl_frames_bar fb = {.quiet = ra->quiet};
  wl_frames_bar *fbp = ra->frames ? &fb : NULL;
  ckpt_state *cs = calloc(1, sizeof *cs); /* (a WL_PATH_MAX path and a state: not the stack) */
  if (!cs) return 1;
  if ((rc = open_motion(cl, scene, ra, ro, &oceans, &anim))) goto done;
  for (int frame = ra->frame_first; frame <= ra->frame_last && rc == 0; ++frame) {
    char frame_out[WL_MAX_OUTPUTS][WL_PATH_MAX], frame_stats[WL_PATH_MAX];
    const char *outs[WL_MAX_OUTPUTS];
    for (int i = 0; i < ra->nout; ++i) {
      outs[i] = ra->outputs[i];
      if (ra->frames && frame_name(ra->outputs[i], frame, frame_out[i], sizeof frame_out[i])) {
        fprintf(stderr, "waterlight: %s: path too long for frame names\n", ra->outputs[i]);
        rc = 2;
        goto done;
      }
      if (ra->frames) outs[i] = frame_out[i];
    }
    const char *stats_out = ra->stats_path;
    if (ra->frames && ra->stats_path) {
      if (frame_name(ra->stats_path, frame, frame_stats, sizeof frame_stats)) {
        rc = 2;
        goto done;
      }
      stats_out = frame_stats;
    }
    /* a checkpoint wins over a complete output (a --time stop that --resume continues, or a
       kill between the final write and the checkpoint's removal): it is checked, then
       continued, in frame_checkpoint */
    char ck_name[WL_PATH_MAX];
    const int has_ck = checkpoint_name(outs[0], ck_name, sizeof ck_name) == 0 &&
                       access(ck_name, F_OK) == 0;
    if (ra->resume && !has_ck && frame_complete(outs, ra->nout)) {
      if (!ra->quiet) fprintf(stderr, "waterlight: frame %d complete, skipped\n", frame);
      continue;
    }
    double t_frame = wl_now();
    if (fbp) wl_frames_bar_next(fbp, frame, ra->frame_last); /* the move counts too */
    if ((rc = move_to_frame(scene, ra, anim, oceans, frame))) goto done;
    if (ra->checkpoint_s >= 0 || ra->resume) {
      if ((rc = frame_checkpoint(scene, ra, frame, outs[0], cs))) goto done;
      rc = render_frame(cl, anim, fbp, scene, ro, &ra->lim, outs, ra->nout, stats_out,
                        (float)ra->exposure, ra->quiet, ra->frames ? t_frame : t0, cs);
      wl_checkpoint_free(&cs->resume);
    } else {
      rc = render_frame(cl, anim, fbp, scene, ro, &ra->lim, outs, ra->nout, stats_out,
                        (float)ra->exposure, ra->quiet, ra->frames ? t_frame : t0, NULL);
    }
  }
done:
  wl_progress_end(&fb.bar);
  wl_anim_close(anim);
  for (size_t i = 0; oceans && i < scene->num_oceans; ++i) wl_ocean_destroy(oceans[i]);
  free(oceans);
  wl_checkpoint_free(&cs->resume);
  free(cs);
  return rc;
}

/* check_output_path for each output (frame-named with --frames, i.e. what will really be
 * written) and the stats file; what names where the outputs came from. Returns 0 or 2. */
static int check_outputs(const render_args *ra, const char *what) {
  char name[WL_PATH_MAX];
  for (int i = 0; i < ra->nout; ++i) {
    const char *p = ra->outputs[i];
    if (ra->frames) {
      if (frame_name(p, ra->frame_first, name, sizeof name)) {
        fprintf(stderr, "waterlight: %s %s: path too long for frame names\n", what, p);
        return 2;
      }
      p = name;
    }
    if (check_output_path(what, p, 1)) return 2;
  }
  if (ra->stats_path) {
    const char *p = ra->stats_path;
    if (ra->frames) {
      if (frame_name(p, ra->frame_first, name, sizeof name)) {
        fprintf(stderr, "waterlight: --stats-json %s: path too long for frame names\n", p);
        return 2;
      }
      p = name;
    }
    if (check_output_path("--stats-json", p, 0)) return 2;
  }
  return 0;
}

/* waterlight render: arguments -> scene -> device -> frames; returns the exit code. */
static int cmd_render(int argc, char **argv) {
  render_args ra;
  int rc = parse_render_args(argc, argv, &ra);
  if (rc >= 0) return rc;
  /* every output the command line names is checked before the scene is even read, the
     scene's film.output once it is (issue 27: a bad path must not cost a render) */
  if (check_outputs(&ra, "-o")) return 2;
  rc = 0;
  double t0 = wl_now();
  wl_scene scene;
  char err_msg[1024];
  const wl_scene_load_opts lo = {.sets = ra.sets, .nsets = ra.nsets, .strict = ra.strict};
  cl_int err = wl_scene_load_ex(ra.scene_path, &lo, &scene, err_msg, sizeof err_msg);
  if (err) {
    fprintf(stderr, "waterlight: %s\n", err_msg);
    return exit_code_for(err);
  }
  wl_scene_log_warnings(&scene);
  if (ra.lim.target_relmse > 0 && scene.integrator_type == WL_INTEGRATOR_PM &&
      !scene.pm.precompute) {
    fprintf(stderr, "waterlight: render: --target-error: the bias of integrator \"pm\" with "
                    "integrator.precompute false (the k-NN estimate) is not estimated (its noise "
                    "alone would stop it too early); use --time or film.spp\n");
    wl_scene_free(&scene);
    return 2;
  }
  char default_out[WL_PATH_MAX], what[WL_PATH_MAX + 32];
  if (ra.nout == 0) {
    if (scene.output[0]) {
      ra.outputs[ra.nout++] = scene.output;
    } else {
      const char *base = strrchr(ra.scene_path, '/');
      base = base ? base + 1 : ra.scene_path;
      const char *dot = strrchr(base, '.');
      int len = dot ? (int)(dot - base) : (int)strlen(base);
      snprintf(default_out, sizeof default_out, "out/%.*s.exr", len, base);
      ra.outputs[ra.nout++] = default_out;
    }
    snprintf(what, sizeof what, "%s (%s)", scene.output[0] ? "film.output" : "default output",
             ra.scene_path);
    if (check_outputs(&ra, what)) {
      wl_scene_free(&scene);
      return 2;
    }
  }
  wl_cl *cl = NULL;
  if ((err = wl_cl_create(ra.device, NULL, &cl)) != CL_SUCCESS) {
    rc = err == WL_ERR_ARGS ? 2 : 1;
    goto done;
  }
  if (ra.max_memory > 0)
    cl->max_bytes = ra.max_memory >= (double)SIZE_MAX ? SIZE_MAX : (size_t)ra.max_memory;
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  wl_render_opts ro = {.interrupt = &g_interrupt};
  ro.local_size = (size_t)ra.work_group;
  ro.tile_pixels = (size_t)ra.tile_pixels;
  ro.pm_error_estimate = ra.estimate_bias;
  rc = render_frames(cl, &scene, &ra, &ro, t0);
done:
  wl_cl_destroy(cl);
  wl_scene_free(&scene);
  return rc;
}

/* waterlight compare A B: metrics from host/compare.c; exit 0 done, 2 bad input. */
static int cmd_compare(int argc, char **argv) {
  const char *files[2] = {NULL, NULL};
  int nfiles = 0, json = 0;
  double threshold = WL_COMPARE_THRESHOLD;
  for (int i = 0; i < argc; ++i) {
    const char *a = argv[i];
    if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
      fputs(usage_compare, stdout);
      return 0;
    } else if (!strcmp(a, "--json")) {
      json = 1;
    } else if (!strcmp(a, "--threshold") && i + 1 < argc) {
      if (parse_double(argv[++i], &threshold) || threshold < 0) {
        fprintf(stderr, "waterlight: compare: --threshold '%s': expected a number >= 0\n",
                argv[i]);
        return 2;
      }
    } else if (a[0] == '-' && a[1]) {
      fprintf(stderr, "waterlight: compare: unknown option or missing value: '%s' (see "
                      "'waterlight compare --help')\n", a);
      return 2;
    } else if (nfiles < 2) {
      files[nfiles++] = a;
    } else {
      fprintf(stderr, "waterlight: compare: unexpected argument '%s'\n", a);
      return 2;
    }
  }
  if (nfiles != 2) {
    fprintf(stderr, "waterlight: compare: expected two images A B (see 'waterlight compare "
                    "--help')\n");
    return 2;
  }
  int w[2], h[2], ch[2], rc = 2;
  float *px[2] = {NULL, NULL};
  char err[1024];
  for (int k = 0; k < 2; ++k)
    if (wl_image_read(files[k], &w[k], &h[k], &ch[k], &px[k], err, sizeof err)) {
      fprintf(stderr, "waterlight: compare: %s\n", err);
      goto done;
    }
  if (w[0] != w[1] || h[0] != h[1] || ch[0] != ch[1]) {
    fprintf(stderr, "waterlight: compare: %s is %dx%d with %d channels but %s is %dx%d with %d "
                    "channels: sizes and channel counts must match\n", files[0], w[0], h[0],
            ch[0], files[1], w[1], h[1], ch[1]);
    goto done;
  }
  wl_compare_metrics m;
  if (wl_compare_images(px[0], px[1], w[0], h[0], ch[0], threshold, &m)) {
    fprintf(stderr, "waterlight: compare: %s: empty image\n", files[0]);
    goto done;
  }
  if (json) {
    cJSON *j = cJSON_CreateObject();
    if (!j) { rc = 1; goto done; }
    cJSON_AddStringToObject(j, "a", files[0]);
    cJSON_AddStringToObject(j, "b", files[1]);
    cJSON_AddNumberToObject(j, "width", w[0]);
    cJSON_AddNumberToObject(j, "height", h[0]);
    cJSON_AddNumberToObject(j, "channels", ch[0]);
    cJSON_AddNumberToObject(j, "mse", m.mse);
    cJSON_AddNumberToObject(j, "rmse", m.rmse);
    cJSON_AddNumberToObject(j, "relmse", m.relmse);
    if (isfinite(m.psnr_db)) cJSON_AddNumberToObject(j, "psnr_db", m.psnr_db);
    else cJSON_AddNullToObject(j, "psnr_db");
    cJSON_AddNumberToObject(j, "psnr_peak", WL_PSNR_PEAK);
    cJSON_AddNumberToObject(j, "max_abs", m.max_abs);
    cJSON_AddNumberToObject(j, "threshold", m.threshold);
    cJSON_AddNumberToObject(j, "pixels_over", (double)m.pixels_over);
    cJSON_AddNumberToObject(j, "frac_over", m.frac_over);
    char *txt = cJSON_PrintUnformatted(j);
    cJSON_Delete(j);
    if (!txt) { rc = 1; goto done; }
    printf("%s\n", txt);
    free(txt);
  } else {
    printf("%s against %s (%dx%d, %d channels)\n", files[0], files[1], w[0], h[0], ch[0]);
    printf("  rmse       %.6g\n  relmse     %.6g\n", m.rmse, m.relmse);
    printf("  psnr       %.3f dB (peak 1.0)\n", m.psnr_db);
    printf("  max_abs    %.6g\n", m.max_abs);
    printf("  frac_over  %.6g (%zu pixels with |a-b| > %g)\n", m.frac_over, m.pixels_over,
           m.threshold);
  }
  rc = 0;
done:
  free(px[0]);
  free(px[1]);
  return rc;
}

int main(int argc, char **argv) {
  wl_log_set_sink(wl_log_stderr, NULL);
  if (argc < 2 || !strcmp(argv[1], "help") || !strcmp(argv[1], "--help") ||
      !strcmp(argv[1], "-h")) {
    fputs(usage_main, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (!strcmp(argv[1], "render")) return cmd_render(argc - 2, argv + 2);
  if (!strcmp(argv[1], "compare")) return cmd_compare(argc - 2, argv + 2);
  if (!strcmp(argv[1], "ocean")) return wl_cmd_ocean(argc - 2, argv + 2);
  if (!strcmp(argv[1], "devices")) {
    if (argc > 2 && (!strcmp(argv[2], "--help") || !strcmp(argv[2], "-h"))) {
      fputs(usage_devices, stdout);
      return 0;
    }
    if (argc > 2) {
      fprintf(stderr, "waterlight: devices: unexpected argument '%s'\n", argv[2]);
      return 2;
    }
    return wl_cl_list_devices(stdout) == CL_SUCCESS ? 0 : 1;
  }
  fprintf(stderr, "waterlight: unknown command '%s' (see 'waterlight help')\n", argv[1]);
  return 2;
}
