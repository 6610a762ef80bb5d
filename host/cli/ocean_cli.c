/* ocean_cli.c: `waterlight ocean SCENE`, two ways:
 *   --frame F --export FILE...   one frame: every "ocean" shape evaluated at t = shape.time +
 *                                F / fps and exported as
 *     .ply / .obj  the ocean surfaces (the scene lattice: tiled or clipped patch, displaced
 *                  vertices and normals), one mesh per ocean shape (Assimp's exporter);
 *     .exr         the first ocean's periodic N x N patch, 4 float channels R = height (m),
 *                  G = dh/dx, B = dh/dz, A = Jacobian (J < 0: folded), row j = z index,
 *                  column i = x index, x = (i - N/2) L/N (metadata waterlight:channels).
 *   --frames A:B --out DIR       what Blender's Ocean modifier bakes, for frames A..B of one
 *                  ocean shape (--ocean K): DIR/disp_FFFF.exr, normal_FFFF.exr, foam_FFFF.exr
 *                  and ocean_FFFF.obj / .ply (host/ocean_export.h has the conventions).
 * Every argument, the scene and the output directory are checked before anything is written.
 * Exit codes as for render: 0 done, 2 bad input (arguments, scene), 1 runtime failure.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "cl_util.h"
#include "cli.h"
#include "image.h"
#include "ocean.h"
#include "ocean_export.h"
#include "scene.h"

#define OC_MAX_EXPORTS 8
#define OC_MAX_SETS 256
#define OC_MAX_FRAMES 100000

static const char *oc_usage =
    "usage: waterlight ocean SCENE --frame F --export FILE [options]\n"
    "       waterlight ocean SCENE --frames A:B --out DIR [options]\n"
    "  --frame F             frame number (integer >= 0); t = shape time + F / fps\n"
    "  --export FILE         .ply or .obj: the ocean surface mesh (Assimp exporter);\n"
    "                        .exr: the first ocean's N x N patch, channels R=height,\n"
    "                        G=slope_x, B=slope_z, A=jacobian; repeatable\n"
    "  --frames A:B          frames A..B (integers, 0 <= A <= B, at most 100000 frames):\n"
    "                        per frame DIR/disp_FFFF.exr (R,G,B = displacement x, height,\n"
    "                        displacement z), normal_FFFF.exr, foam_FFFF.exr (R=G=B=foam,\n"
    "                        J=jacobian) and ocean_FFFF.obj/.ply, as Blender's Ocean bake\n"
    "  --out DIR             the directory for --frames (created if missing, not its parent)\n"
    "  --ocean K             which ocean shape --frames exports (default 0, the first)\n"
    "  --foam-coverage C     foam = clamp(C - J, 0, 1) (default 0: foam where it folds)\n"
    "  --mesh LIST           meshes for --frames: obj,ply (default), obj, ply or none\n"
    "  --fps FPS             frames per second (default 24)\n"
    "  --set PATH=VALUE      override a scene field, e.g. --set shapes[0].wind_speed=20\n"
    "  --device N            OpenCL device number from 'waterlight devices'\n"
    "  -h, --help            this text\n"
    "exit codes: 0 done, 2 bad input, 1 runtime failure\n";

static const char *oc_ext(const char *path) {
  const char *dot = strrchr(path, '.');
  return dot ? dot + 1 : "";
}

/* Writes the patch of ocean o at time t as a 4-channel EXR. */
static cl_int oc_export_exr(wl_ocean *o, const wl_scene_ocean *so, double t, const char *path) {
  int n = wl_ocean_resolution(o);
  size_t nn = (size_t)n * n;
  float *h = malloc(nn * sizeof *h), *sl = malloc(2 * nn * sizeof *sl);
  float *jac = malloc(nn * sizeof *jac), *px = malloc(4 * nn * sizeof *px);
  cl_int err = WL_ERR_NOMEM;
  if (!h || !sl || !jac || !px) goto done;
  wl_ocean_fields f;
  memset(&f, 0, sizeof f);
  f.height = h, f.slope = sl, f.jacobian = jac;
  if ((err = wl_ocean_evaluate(o, t, &f)) != CL_SUCCESS) goto done;
  for (size_t i = 0; i < nn; ++i)
    px[4 * i] = h[i], px[4 * i + 1] = sl[2 * i], px[4 * i + 2] = sl[2 * i + 1],
    px[4 * i + 3] = jac[i];
  char size[32], tbuf[32], nbuf[16], obuf[64];
  snprintf(size, sizeof size, "%.17g", so->desc.size_m);
  snprintf(obuf, sizeof obuf, "%.17g %.17g", so->origin_m[0], so->origin_m[1]);
  snprintf(tbuf, sizeof tbuf, "%.17g", t);
  snprintf(nbuf, sizeof nbuf, "%d", n);
  wl_image_attr attrs[] = {
      {"waterlight:channels", "R=height_m,G=slope_x,B=slope_z,A=jacobian"},
      {"waterlight:grid",
       "row j = z index, column i = x index, x = origin_x + (i - N/2) L/N, z likewise"},
      {"waterlight:size_m", size},
      {"waterlight:origin_m", obuf},
      {"waterlight:resolution", nbuf},
      {"waterlight:time_s", tbuf},
  };
  char msg[512];
  if (wl_image_write(path, n, n, 4, px, attrs, (int)(sizeof attrs / sizeof *attrs), 0, msg,
                     sizeof msg)) {
    fprintf(stderr, "ocean: %s\n", msg);
    err = WL_ERR_IO;
    goto done;
  }
  err = CL_SUCCESS;
done:
  if (err == WL_ERR_NOMEM) fprintf(stderr, "ocean: out of memory\n");
  free(h), free(sl), free(jac), free(px);
  return err;
}

typedef struct {
  const char *scene, *exports[OC_MAX_EXPORTS], *sets[OC_MAX_SETS], *out;
  int nexp, nsets, device, have_frame, have_frames, obj, ply;
  long frame, first, last, ocean;
  double fps, coverage;
} oc_args;

/* "A:B" with 0 <= A <= B <= 1e8 and at most OC_MAX_FRAMES frames. */
static int oc_frames_arg(const char *v, long *first, long *last) {
  char *end = NULL, *end2 = NULL;
  errno = 0;
  long a = strtol(v, &end, 10);
  long b = *end == ':' ? strtol(end + 1, &end2, 10) : -1;
  if (errno || end == v || *end != ':' || end2 == end + 1 || *end2 || a < 0 || b < a ||
      b > 100000000 || b - a >= OC_MAX_FRAMES) {
    fprintf(stderr, "ocean: --frames %s: expected A:B, integers with 0 <= A <= B <= 1e8 and at "
            "most %d frames\n", v, OC_MAX_FRAMES);
    return 2;
  }
  *first = a, *last = b;
  return 0;
}

static int oc_mesh_arg(const char *v, int *obj, int *ply) {
  static const char *const names[] = {"obj,ply", "ply,obj", "obj", "ply", "none", NULL};
  static const int o[] = {1, 1, 1, 0, 0}, p[] = {1, 1, 0, 1, 0};
  for (int i = 0; names[i]; ++i)
    if (!strcmp(v, names[i])) return *obj = o[i], *ply = p[i], 0;
  fprintf(stderr, "ocean: --mesh %s: expected obj,ply, obj, ply or none\n", v);
  return 2;
}

/* A number in [lo, hi] for option opt. */
static int oc_number(const char *opt, const char *v, double lo, double hi, double *out) {
  char *end = NULL;
  double d = strtod(v, &end);
  if (end == v || *end || !(d >= lo && d <= hi)) {
    fprintf(stderr, "ocean: %s %s: expected a number in [%g,%g]\n", opt, v, lo, hi);
    return 2;
  }
  *out = d;
  return 0;
}

/* An integer in [lo, hi] for option opt. */
static int oc_integer(const char *opt, const char *v, long lo, long hi, long *out) {
  char *end = NULL;
  errno = 0;
  long d = strtol(v, &end, 10);
  if (errno || end == v || *end || d < lo || d > hi) {
    fprintf(stderr, "ocean: %s %s: expected an integer in [%ld,%ld]\n", opt, v, lo, hi);
    return 2;
  }
  *out = d;
  return 0;
}

/* One option at argv[*i] (its value at argv[*i + 1]); 0, 1 = help printed, 2 = bad. */
static int oc_option(int argc, char **argv, int *i, oc_args *a) {
  const char *o = argv[*i], *v = *i + 1 < argc ? argv[*i + 1] : NULL;
  long dev;
  if (!strcmp(o, "-h") || !strcmp(o, "--help")) return fputs(oc_usage, stdout), 1;
  if (o[0] != '-') {
    if (a->scene) return fprintf(stderr, "ocean: unexpected argument '%s'\n%s", o, oc_usage), 2;
    a->scene = o;
    return 0;
  }
  if (!v) return fprintf(stderr, "ocean: %s: missing its value\n%s", o, oc_usage), 2;
  ++*i;
  if (!strcmp(o, "--frame")) return a->have_frame = 1, oc_integer(o, v, 0, 100000000, &a->frame);
  if (!strcmp(o, "--frames")) return a->have_frames = 1, oc_frames_arg(v, &a->first, &a->last);
  if (!strcmp(o, "--fps")) return oc_number(o, v, 1e-9, 1e4, &a->fps);
  if (!strcmp(o, "--foam-coverage")) return oc_number(o, v, -1e3, 1e3, &a->coverage);
  if (!strcmp(o, "--mesh")) return oc_mesh_arg(v, &a->obj, &a->ply);
  if (!strcmp(o, "--ocean")) return oc_integer(o, v, 0, 1000000, &a->ocean);
  if (!strcmp(o, "--out")) return a->out = v, 0;
  if (!strcmp(o, "--device")) {
    int rc = oc_integer(o, v, 0, 4096, &dev);
    a->device = (int)dev;
    return rc;
  }
  if (!strcmp(o, "--export")) {
    const char *e = oc_ext(v);
    if (strcasecmp(e, "ply") && strcasecmp(e, "obj") && strcasecmp(e, "exr"))
      return fprintf(stderr, "ocean: --export %s: unsupported format (use .ply, .obj or .exr)\n", v), 2;
    if (a->nexp == OC_MAX_EXPORTS)
      return fprintf(stderr, "ocean: more than %d --export files\n", OC_MAX_EXPORTS), 2;
    return a->exports[a->nexp++] = v, 0;
  }
  if (!strcmp(o, "--set")) {
    if (a->nsets == OC_MAX_SETS)
      return fprintf(stderr, "ocean: more than %d --set overrides\n", OC_MAX_SETS), 2;
    return a->sets[a->nsets++] = v, 0;
  }
  return fprintf(stderr, "ocean: unexpected argument '%s'\n%s", o, oc_usage), 2;
}

/* The argument list as a whole: one of the two ways, complete. */
static int oc_parse(int argc, char **argv, oc_args *a) {
  memset(a, 0, sizeof *a);
  a->device = -1, a->fps = 24, a->obj = a->ply = 1;
  for (int i = 0; i < argc; ++i) {
    int rc = oc_option(argc, argv, &i, a);
    if (rc) return rc;
  }
  int one = a->have_frame || a->nexp, seq = a->have_frames || a->out;
  if (!a->scene || one == seq || (one && (!a->have_frame || !a->nexp)) ||
      (seq && (!a->have_frames || !a->out))) {
    fprintf(stderr, "ocean: need SCENE and either --frame F --export FILE or --frames A:B --out "
            "DIR\n%s", oc_usage);
    return 2;
  }
  return 0;
}

/* dir exists as a directory, or is made (its parent must exist). */
static int oc_out_dir(const char *dir) {
  struct stat st;
  if (!stat(dir, &st)) {
    if (S_ISDIR(st.st_mode)) return 0;
    return fprintf(stderr, "ocean: --out %s: not a directory\n", dir), 2;
  }
  if (mkdir(dir, 0777))
    return fprintf(stderr, "ocean: --out %s: cannot create: %s\n", dir, strerror(errno)), 2;
  return 0;
}

/* --frame F --export FILE...: every ocean moved to frame F, then each file. */
static int oc_run_single(const oc_args *a, wl_scene *s, wl_cl *cl) {
  wl_ocean *first = NULL;
  int rc = 1;
  double t0 = s->oceans[0].time_s + (double)a->frame / a->fps;
  for (size_t o = 0; o < s->num_oceans; ++o) {
    wl_ocean *oc = NULL;
    if (wl_ocean_create(cl, &s->oceans[o].desc, &oc) != CL_SUCCESS) goto done;
    cl_int e = wl_scene_apply_ocean(s, o, oc, s->oceans[o].time_s + (double)a->frame / a->fps);
    if (e == CL_SUCCESS && o == 0)
      first = oc;
    else
      wl_ocean_destroy(oc);
    if (e != CL_SUCCESS) goto done;
  }
  for (int k = 0; k < a->nexp; ++k) {
    const char *e = oc_ext(a->exports[k]);
    char msg[600];
    if (!strcasecmp(e, "exr")) {
      if (oc_export_exr(first, &s->oceans[0], t0, a->exports[k]) != CL_SUCCESS) goto done;
    } else if (wl_ocean_write_mesh(s, WL_OCEAN_EXPORT_ALL, a->exports[k],
                                   strcasecmp(e, "ply") ? "objnomtl" : "ply", msg, sizeof msg)) {
      fprintf(stderr, "ocean: %s\n", msg);
      goto done;
    }
    fprintf(stderr, "ocean: wrote %s\n", a->exports[k]);
  }
  rc = 0;
done:
  wl_ocean_destroy(first);
  return rc;
}

/* --frames A:B --out DIR: the maps and meshes of one ocean, frame by frame. */
static int oc_run_frames(const oc_args *a, wl_scene *s, wl_cl *cl) {
  wl_ocean *oc = NULL;
  wl_ocean_export_opts op = {a->out, a->fps, a->coverage, a->obj, a->ply, (size_t)a->ocean};
  if (wl_ocean_create(cl, &s->oceans[op.ocean].desc, &oc) != CL_SUCCESS) return 1;
  int rc = 0;
  for (long f = a->first; f <= a->last && !rc; ++f) {
    char msg[600];
    if (wl_ocean_export_frame(s, oc, f, &op, msg, sizeof msg) != CL_SUCCESS)
      fprintf(stderr, "ocean: frame %ld: %s\n", f, msg), rc = 1;
  }
  if (!rc)
    fprintf(stderr, "ocean: wrote frames %ld..%ld of ocean %ld to %s\n", a->first, a->last,
            a->ocean, a->out);
  wl_ocean_destroy(oc);
  return rc;
}

int wl_cmd_ocean(int argc, char **argv) {
  oc_args a;
  int rc = oc_parse(argc, argv, &a);
  if (rc) return rc == 1 ? 0 : rc;
  wl_scene s;
  char err[1024];
  if (wl_scene_load(a.scene, a.sets, a.nsets, &s, err, sizeof err)) {
    fprintf(stderr, "%s\n", err);
    return 2;
  }
  if (!s.num_oceans || (a.have_frames && (size_t)a.ocean >= s.num_oceans)) {
    if (!s.num_oceans) fprintf(stderr, "ocean: %s has no \"ocean\" shape\n", a.scene);
    else fprintf(stderr, "ocean: --ocean %ld: %s has %zu ocean shape%s\n", a.ocean, a.scene,
                 s.num_oceans, s.num_oceans == 1 ? "" : "s");
    wl_scene_free(&s);
    return 2;
  }
  if (a.have_frames && (rc = oc_out_dir(a.out))) {
    wl_scene_free(&s);
    return rc;
  }
  wl_cl *cl = NULL;
  rc = 1;
  if (wl_cl_create(a.device, NULL, &cl) == CL_SUCCESS)
    rc = a.have_frames ? oc_run_frames(&a, &s, cl) : oc_run_single(&a, &s, cl);
  wl_cl_destroy(cl);
  wl_scene_free(&s);
  return rc;
}
