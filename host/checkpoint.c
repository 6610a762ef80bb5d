/* checkpoint.c: a render's between-pass state to and from the device and an EXR file, and
 * the scene hash that ties a checkpoint to its render (checkpoint.h has the contract). */
#define _POSIX_C_SOURCE 200809L
#include "checkpoint.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image.h"
#include "maths.h"
#include "render.h"
#include "wl_log.h"

/* ---- the scene hash ---- */

#define FNV_OFFSET 0xcbf29ce484222325ull
#define FNV_PRIME 0x100000001b3ull

static uint64_t fnv(uint64_t h, const void *p, size_t n) {
  const unsigned char *b = p;
  for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * FNV_PRIME;
  return h;
}

/* Hashes a tag and then the file's bytes into *h; -1 with the reason when it cannot be read. */
static int fnv_file(uint64_t *h, const char *path, char *err, size_t errn) {
  FILE *f = fopen(path, "rb");
  if (!f) {
    snprintf(err, errn, "%s: cannot read for the scene hash: %s", path, strerror(errno));
    return -1;
  }
  unsigned char buf[65536];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) *h = fnv(*h, buf, n);
  const int bad = ferror(f);
  fclose(f);
  if (bad) {
    snprintf(err, errn, "%s: read error while hashing", path);
    return -1;
  }
  return 0;
}

int wl_checkpoint_scene_hash(const wl_scene *s, const char *scene_path,
                             const char *const *sets, int nsets, int frame, double time_s,
                             uint64_t *hash, char *err, size_t errn) {
  uint64_t h = FNV_OFFSET;
  h = fnv(h, "waterlight-checkpoint-1", 23);
  if (fnv_file(&h, scene_path, err, errn)) return -1;
  for (int i = 0; i < nsets; ++i) h = fnv(h, sets[i], strlen(sets[i]) + 1); /* NUL separates */
  const int64_t fr = frame;
  h = fnv(h, &fr, sizeof fr);
  h = fnv(h, &time_s, sizeof time_s);
  /* the geometry as loaded: mesh files and an ocean's displacement at this frame */
  if (s->pos) h = fnv(h, s->pos, s->num_verts * sizeof *s->pos);
  if (s->nrm) h = fnv(h, s->nrm, s->num_verts * sizeof *s->nrm);
  if (s->uv) h = fnv(h, s->uv, s->num_verts * sizeof *s->uv);
  if (s->tris) h = fnv(h, s->tris, s->num_tris * sizeof *s->tris);
  for (size_t i = 0; i < s->num_images; ++i)
    if (fnv_file(&h, s->images[i].path, err, errn)) return -1;
  *hash = h;
  return 0;
}

int wl_checkpoint_matches(const wl_checkpoint *ck, const wl_scene *s, uint64_t h, char *err,
                          size_t errn) {
  if (ck->scene_hash != h) {
    snprintf(err, errn, "made from another scene or other overrides (scene hash %016" PRIx64
             ", this render's %016" PRIx64 ")", ck->scene_hash, h);
    return -1;
  }
  /* the hash covers these through the scene file and overrides; checked again all the same */
  if (ck->width != s->width || ck->height != s->height || ck->spp != s->spp ||
      ck->seed != s->seed || ck->integrator_type != s->integrator_type) {
    snprintf(err, errn, "made for %dx%d, %d spp, seed %u, integrator %d; this render is %dx%d, "
             "%d spp, seed %u, integrator %d", ck->width, ck->height, ck->spp, ck->seed,
             ck->integrator_type, s->width, s->height, s->spp, s->seed, s->integrator_type);
    return -1;
  }
  if (ck->passes < 0 || ck->passes > s->spp) {
    snprintf(err, errn, "holds %d passes of a %d-pass render", ck->passes, s->spp);
    return -1;
  }
  return 0;
}

/* ---- device <-> checkpoint ---- */

void wl_checkpoint_free(wl_checkpoint *ck) {
  if (!ck) return;
  free(ck->film);
  free(ck->film_odd);
  free(ck->sppm_stats);
  free(ck->sppm_radius);
  free(ck->pm_err);
  memset(ck, 0, sizeof *ck);
}

/* The state arrays of ck for npix pixels (film, odd half, and the optional ones asked for). */
static int alloc_arrays(wl_checkpoint *ck, size_t npix, int sppm, int pm_err) {
  ck->film = malloc(npix * 4 * sizeof(float));
  ck->film_odd = malloc(npix * 4 * sizeof(float));
  if (sppm) {
    ck->sppm_stats = malloc(npix * 4 * sizeof(float));
    ck->sppm_radius = malloc(npix * sizeof(float));
  }
  if (pm_err) ck->pm_err = malloc(npix * 12 * sizeof(float));
  return ck->film && ck->film_odd && (!sppm || (ck->sppm_stats && ck->sppm_radius)) &&
                 (!pm_err || ck->pm_err)
             ? 0
             : -1;
}

cl_int checkpoint_capture(wl_renderer *r, int passes, wl_checkpoint *ck) {
  cl_int err = CL_SUCCESS;
  const wl_scene *s = r->s;
  const size_t npix = r->npix;
  cl_command_queue q = r->cl->queue;
  memset(ck, 0, sizeof *ck);
  ck->width = s->width, ck->height = s->height, ck->spp = s->spp, ck->passes = passes;
  ck->seed = s->seed, ck->integrator_type = s->integrator_type;
  if (alloc_arrays(ck, npix, r->caps.gathers, r->caps.pm_err)) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(clEnqueueReadBuffer(q, r->b.film, CL_TRUE, 0, npix * 4 * sizeof(float), ck->film, 0,
                               NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(q, r->b.film_odd, CL_TRUE, 0, npix * 4 * sizeof(float),
                               ck->film_odd, 0, NULL, NULL));
  CL_CHECK(clEnqueueReadBuffer(q, r->b.counters, CL_TRUE, 0, sizeof ck->counters, ck->counters,
                               0, NULL, NULL));
  if (r->caps.gathers) {
    CL_CHECK(clEnqueueReadBuffer(q, r->b.sppm_stats, CL_TRUE, 0, npix * 4 * sizeof(float),
                                 ck->sppm_stats, 0, NULL, NULL));
    CL_CHECK(clEnqueueReadBuffer(q, r->b.sppm_radius, CL_TRUE, 0, npix * sizeof(float),
                                 ck->sppm_radius, 0, NULL, NULL));
  }
  if (r->caps.pm_err)
    CL_CHECK(clEnqueueReadBuffer(q, r->b.pm_err, CL_TRUE, 0, npix * 12 * sizeof(float),
                                 ck->pm_err, 0, NULL, NULL));
  ck->paths = r->st->paths, ck->rays_closest = r->st->rays_closest;
  ck->rays_shadow = r->st->rays_shadow;
  if (r->caps.maps_every_pass) {
    ck->photons_emitted = r->st->photons_emitted[0];
    ck->photons_traced = r->st->photons_traced[0];
    ck->photons_stored = r->st->photons_stored[0];
  }
  return CL_SUCCESS;
fail:
  wl_checkpoint_free(ck);
  return err;
}

cl_int checkpoint_restore(wl_renderer *r, const wl_checkpoint *ck) {
  cl_int err = CL_SUCCESS;
  const size_t npix = r->npix;
  cl_command_queue q = r->cl->queue;
  if ((size_t)ck->width * (size_t)ck->height != npix || !ck->film || !ck->film_odd ||
      (r->caps.gathers && (!ck->sppm_stats || !ck->sppm_radius))) {
    wl_logf("resume: the checkpoint does not hold this render's state (size or integrator)");
    return WL_ERR_ARGS;
  }
  if (r->caps.pm_err && !ck->pm_err) {
    wl_logf("resume: this render sums pm's error terms (--target-error or --estimate-bias) "
            "but the checkpoint was made without them; resume it without those options");
    return WL_ERR_ARGS;
  }
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.film, CL_TRUE, 0, npix * 4 * sizeof(float), ck->film,
                                0, NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.film_odd, CL_TRUE, 0, npix * 4 * sizeof(float),
                                ck->film_odd, 0, NULL, NULL));
  CL_CHECK(clEnqueueWriteBuffer(q, r->b.counters, CL_TRUE, 0, sizeof ck->counters,
                                ck->counters, 0, NULL, NULL));
  if (r->caps.gathers) {
    CL_CHECK(clEnqueueWriteBuffer(q, r->b.sppm_stats, CL_TRUE, 0, npix * 4 * sizeof(float),
                                  ck->sppm_stats, 0, NULL, NULL));
    CL_CHECK(clEnqueueWriteBuffer(q, r->b.sppm_radius, CL_TRUE, 0, npix * sizeof(float),
                                  ck->sppm_radius, 0, NULL, NULL));
  }
  if (r->caps.pm_err)
    CL_CHECK(clEnqueueWriteBuffer(q, r->b.pm_err, CL_TRUE, 0, npix * 12 * sizeof(float),
                                  ck->pm_err, 0, NULL, NULL));
  r->st->paths = ck->paths, r->st->rays_closest = ck->rays_closest;
  r->st->rays_shadow = ck->rays_shadow;
  if (r->caps.maps_every_pass) {
    r->st->photons_emitted[0] = ck->photons_emitted;
    r->st->photons_traced[0] = ck->photons_traced;
    r->st->photons_stored[0] = ck->photons_stored;
  }
  r->st->spp_done = ck->passes;
fail:
  return err;
}

float *wl_checkpoint_image(const wl_checkpoint *ck) {
  const size_t npix = (size_t)ck->width * (size_t)ck->height;
  float *rgb = malloc(npix * 3 * sizeof *rgb);
  if (!rgb) return NULL;
  for (size_t i = 0; i < npix; ++i) { /* as render_resolve and sppm_resolve do */
    const float w = ck->film[4 * i + 3];
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = w > 0 ? ck->film[4 * i + c] / w : 0.0f;
    if (ck->sppm_stats && ck->passes > 0 && ck->sppm_radius[i] > 0) {
      const double R = ck->sppm_radius[i];
      for (int c = 0; c < 3; ++c)
        rgb[3 * i + c] += (float)(ck->sppm_stats[4 * i + c] / (WL_PI * R * R * ck->passes));
    }
  }
  return rgb;
}

/* ---- the file ---- */

/* The channel groups after R, G, B: name prefix, channels per pixel, suffixes. */
#define CK_MAX_CH (3 + 4 + 4 + 4 + 1 + 12)
static const char *const ck_film[4] = {"film.R", "film.G", "film.B", "film.W"};
static const char *const ck_odd[4] = {"odd.R", "odd.G", "odd.B", "odd.W"};
static const char *const ck_sppm[5] = {"sppm.tauR", "sppm.tauG", "sppm.tauB", "sppm.N",
                                       "sppm.radius"};
static const char *const ck_pm_err[12] = {"pmerr.0", "pmerr.1", "pmerr.2",  "pmerr.3",
                                          "pmerr.4", "pmerr.5", "pmerr.6",  "pmerr.7",
                                          "pmerr.8", "pmerr.9", "pmerr.10", "pmerr.11"};

/* The state channels' names for ck (after R, G, B when preview); returns their count. */
static int channel_names(const wl_checkpoint *ck, int preview, const char **names) {
  int n = 0;
  if (preview) names[n++] = "R", names[n++] = "G", names[n++] = "B";
  for (int c = 0; c < 4; ++c) names[n++] = ck_film[c];
  for (int c = 0; c < 4; ++c) names[n++] = ck_odd[c];
  if (ck->sppm_stats)
    for (int c = 0; c < 5; ++c) names[n++] = ck_sppm[c];
  if (ck->pm_err)
    for (int c = 0; c < 12; ++c) names[n++] = ck_pm_err[c];
  return n;
}

/* Pixel i's state values in channel_names order (without the preview), into v. */
static void pixel_state(wl_checkpoint *ck, size_t i, float *v, int to_ck) {
  float *src[4] = {ck->film + 4 * i, ck->film_odd + 4 * i,
                   ck->sppm_stats ? ck->sppm_stats + 4 * i : NULL,
                   ck->pm_err ? ck->pm_err + 12 * i : NULL};
  int n = 0;
  for (int g = 0; g < 4; ++g) {
    const int k = g == 3 ? 12 : 4;
    if (!src[g]) continue;
    for (int c = 0; c < k; ++c, ++n)
      if (to_ck) src[g][c] = v[n];
      else v[n] = src[g][c];
    if (g == 2) {
      if (to_ck) ck->sppm_radius[i] = v[n];
      else v[n] = ck->sppm_radius[i];
      ++n;
    }
  }
}

int wl_checkpoint_write(const char *path, const wl_checkpoint *ck, char *err, size_t errn) {
  const char *names[CK_MAX_CH];
  const int nch = channel_names(ck, 1, names);
  const size_t npix = (size_t)ck->width * (size_t)ck->height;
  float *px = malloc(npix * (size_t)nch * sizeof *px), *rgb = wl_checkpoint_image(ck);
  if (!px || !rgb) {
    free(px);
    free(rgb);
    snprintf(err, errn, "%s: out of memory for the checkpoint", path);
    return -1;
  }
  for (size_t i = 0; i < npix; ++i) {
    float *v = px + i * (size_t)nch;
    v[0] = rgb[3 * i], v[1] = rgb[3 * i + 1], v[2] = rgb[3 * i + 2];
    pixel_state((wl_checkpoint *)ck, i, v + 3, 0); /* reads only */
  }
  free(rgb);
  char passes[16], spp[16], seed[16], hash[20], integ[8], wh[32], counters[64], totals[160];
  char render_s[32];
  snprintf(passes, sizeof passes, "%d", ck->passes);
  snprintf(spp, sizeof spp, "%d", ck->spp);
  snprintf(seed, sizeof seed, "%u", ck->seed);
  snprintf(hash, sizeof hash, "%016" PRIx64, ck->scene_hash);
  snprintf(integ, sizeof integ, "%d", ck->integrator_type);
  snprintf(wh, sizeof wh, "%d %d", ck->width, ck->height);
  snprintf(counters, sizeof counters, "%u %u %u %u", ck->counters[0], ck->counters[1],
           ck->counters[2], ck->counters[3]);
  snprintf(totals, sizeof totals, "%" PRIu64 " %" PRIu64 " %" PRIu64 " %" PRIu64 " %" PRIu64
           " %" PRIu64, ck->paths, ck->rays_closest, ck->rays_shadow, ck->photons_emitted,
           ck->photons_traced, ck->photons_stored);
  snprintf(render_s, sizeof render_s, "%.17g", ck->render_s);
  const wl_image_attr attrs[] = {
      {"waterlight:checkpoint_passes", passes}, {"waterlight:spp", passes},
      {"waterlight:checkpoint_spp", spp},       {"waterlight:seed", seed},
      {"waterlight:scene_hash", hash},          {"waterlight:checkpoint_integrator", integ},
      {"waterlight:checkpoint_size", wh},       {"waterlight:checkpoint_counters", counters},
      {"waterlight:checkpoint_totals", totals}, {"waterlight:checkpoint_render_seconds", render_s},
      {"waterlight:checkpoint_pm_err", ck->pm_err ? "1" : "0"},
      {"waterlight:partial", "1"}};
  const int rc = wl_image_write_channels(path, ck->width, ck->height, nch, names, px, attrs,
                                         (int)(sizeof attrs / sizeof attrs[0]), 1, err, errn);
  free(px);
  return rc;
}

/* Reads attribute key of path into v[n]; -1 with the reason in err. */
static int get_attr(const char *path, const char *key, char *v, size_t n, char *err,
                    size_t errn) {
  return wl_image_read_attr(path, key, v, n, err, errn);
}

int wl_checkpoint_read(const char *path, wl_checkpoint *ck, char *err, size_t errn) {
  char v[256], integ[16], pm_err[8];
  float *px = NULL;
  memset(ck, 0, sizeof *ck);
  if (get_attr(path, "waterlight:checkpoint_passes", v, sizeof v, err, errn)) goto fail;
  char tail;
  if (sscanf(v, "%d%c", &ck->passes, &tail) != 1) goto bad;
  if (get_attr(path, "waterlight:checkpoint_spp", v, sizeof v, err, errn)) goto fail;
  if (sscanf(v, "%d%c", &ck->spp, &tail) != 1) goto bad;
  if (get_attr(path, "waterlight:seed", v, sizeof v, err, errn)) goto fail;
  if (sscanf(v, "%" SCNu32 "%c", &ck->seed, &tail) != 1) goto bad;
  if (get_attr(path, "waterlight:scene_hash", v, sizeof v, err, errn)) goto fail;
  if (strlen(v) != 16 || sscanf(v, "%" SCNx64 "%c", &ck->scene_hash, &tail) != 1) goto bad;
  if (get_attr(path, "waterlight:checkpoint_integrator", integ, sizeof integ, err, errn))
    goto fail;
  if (sscanf(integ, "%d%c", &ck->integrator_type, &tail) != 1) goto bad;
  if (get_attr(path, "waterlight:checkpoint_size", v, sizeof v, err, errn)) goto fail;
  if (sscanf(v, "%d %d%c", &ck->width, &ck->height, &tail) != 2 || ck->width <= 0 ||
      ck->height <= 0 || ck->width > WL_SCENE_MAX_SIDE || ck->height > WL_SCENE_MAX_SIDE)
    goto bad;
  if (get_attr(path, "waterlight:checkpoint_counters", v, sizeof v, err, errn)) goto fail;
  if (sscanf(v, "%" SCNu32 " %" SCNu32 " %" SCNu32 " %" SCNu32 "%c", &ck->counters[0],
             &ck->counters[1], &ck->counters[2], &ck->counters[3], &tail) != 4)
    goto bad;
  if (get_attr(path, "waterlight:checkpoint_totals", v, sizeof v, err, errn)) goto fail;
  if (sscanf(v, "%" SCNu64 " %" SCNu64 " %" SCNu64 " %" SCNu64 " %" SCNu64 " %" SCNu64 "%c",
             &ck->paths, &ck->rays_closest, &ck->rays_shadow, &ck->photons_emitted,
             &ck->photons_traced, &ck->photons_stored, &tail) != 6)
    goto bad;
  if (get_attr(path, "waterlight:checkpoint_render_seconds", v, sizeof v, err, errn)) goto fail;
  if (sscanf(v, "%lf%c", &ck->render_s, &tail) != 1) goto bad;
  if (get_attr(path, "waterlight:checkpoint_pm_err", pm_err, sizeof pm_err, err, errn))
    goto fail;
  const size_t npix = (size_t)ck->width * (size_t)ck->height;
  if (alloc_arrays(ck, npix, ck->integrator_type == WL_INTEGRATOR_SPPM, !strcmp(pm_err, "1"))) {
    snprintf(err, errn, "%s: out of memory for the checkpoint", path);
    goto fail;
  }
  const char *names[CK_MAX_CH];
  const int nch = channel_names(ck, 0, names);
  if (!(px = malloc(npix * (size_t)nch * sizeof *px))) {
    snprintf(err, errn, "%s: out of memory for the checkpoint", path);
    goto fail;
  }
  if (wl_image_read_channels(path, ck->width, ck->height, nch, names, px, err, errn)) goto fail;
  for (size_t i = 0; i < npix; ++i) pixel_state(ck, i, px + i * (size_t)nch, 1);
  free(px);
  return 0;
bad:
  snprintf(err, errn, "%s: not a waterlight checkpoint (attribute '%s' malformed)", path, v);
fail:
  free(px);
  wl_checkpoint_free(ck);
  return -1;
}
