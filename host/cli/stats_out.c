/* stats_out.c: a render's statistics for the user: the stats block on stderr
 * (wl_cli_print_stats) and the --stats-json document (wl_cli_stats_json), both from
 * wl_render_stats (host/pathtrace.h). Part of the waterlight command (cli.h). */
#define _POSIX_C_SOURCE 200809L
#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cl_util.h"
#include "cli.h"
#include "pathtrace.h"
#include "progress.h"
#include "scene.h"

/* How the error estimate's bias part is found (pathtrace.h). */
static const char *bias_method(const wl_scene *s, const wl_render_stats *st) {
  switch (s->integrator_type) {
  case WL_INTEGRATOR_SPPM: return "radius_extrapolation";
  case WL_INTEGRATOR_PM: return strstr(st->options, "-DWL_PM_BIAS_EST=1") ? "kernel_richardson"
                                                                         : "not_estimated";
  default: return "unbiased";
  }
}

char *wl_cli_stats_json(const wl_scene *s, const wl_render_stats *st, const wl_cl *cl,
                        double total_s, int partial) {
  cJSON *j = cJSON_CreateObject();
  if (!j) return NULL;
  cJSON_AddStringToObject(j, "scene", s->path);
  cJSON_AddStringToObject(j, "integrator", s->integrator);
  cJSON_AddNumberToObject(j, "width", s->width);
  cJSON_AddNumberToObject(j, "height", s->height);
  cJSON_AddNumberToObject(j, "spp", s->spp);
  cJSON_AddNumberToObject(j, "spp_done", st->spp_done);
  cJSON_AddBoolToObject(j, "partial", partial);
  cJSON_AddStringToObject(j, "stop", wl_stop_names[st->stop]);
  /* the total and its parts; null = not known yet, an absent bias = not estimated (pm without
     --target-error or --estimate-bias, or with integrator.precompute false) */
  if (st->estimated_relmse >= 0)
    cJSON_AddNumberToObject(j, "estimated_relmse", st->estimated_relmse);
  else
    cJSON_AddNullToObject(j, "estimated_relmse");
  if (st->estimated_relmse_variance >= 0)
    cJSON_AddNumberToObject(j, "estimated_relmse_variance", st->estimated_relmse_variance);
  else
    cJSON_AddNullToObject(j, "estimated_relmse_variance");
  if (st->estimated_relmse_bias >= 0)
    cJSON_AddNumberToObject(j, "estimated_relmse_bias", st->estimated_relmse_bias);
  else if (s->integrator_type == WL_INTEGRATOR_SPPM ||
           (s->integrator_type == WL_INTEGRATOR_PM && strstr(st->options, "-DWL_PM_BIAS_EST=1")))
    cJSON_AddNullToObject(j, "estimated_relmse_bias");
  cJSON_AddStringToObject(j, "estimated_relmse_bias_method", bias_method(s, st));
  cJSON_AddNumberToObject(j, "seed", s->seed);
  cJSON_AddNumberToObject(j, "triangles", (double)s->num_tris);
  cJSON_AddNumberToObject(j, "degenerate_triangles_dropped", (double)s->num_degenerate);
  cJSON_AddNumberToObject(j, "lights", (double)s->num_lights);
  cJSON_AddStringToObject(j, "device", cl->device_name);
  cJSON_AddStringToObject(j, "feature_flags", st->options);
  cJSON_AddNumberToObject(j, "seconds", total_s);
  cJSON_AddNumberToObject(j, "render_seconds", st->render_s);
  cJSON_AddNumberToObject(j, "compile_seconds", st->compile_s);
  cJSON_AddNumberToObject(j, "bvh_build_ms", st->bvh_ms);
  cJSON_AddNumberToObject(j, "upload_seconds", st->upload_s);
  cJSON *stages = cJSON_AddObjectToObject(j, "stage_seconds");
  for (int i = 0; i < 5; ++i) cJSON_AddNumberToObject(stages, wl_stage_names[i], st->stage_s[i]);
  cJSON_AddNumberToObject(j, "intersect_camera_seconds", st->camera_intersect_s);
  cJSON_AddNumberToObject(j, "paths", (double)st->paths);
  cJSON_AddNumberToObject(j, "rays_closest", (double)st->rays_closest);
  cJSON_AddNumberToObject(j, "rays_shadow", (double)st->rays_shadow);
  double rays = (double)(st->rays_closest + st->rays_shadow);
  cJSON_AddNumberToObject(j, "rays_per_second", st->render_s > 0 ? rays / st->render_s : 0);
  cJSON_AddNumberToObject(j, "paths_per_second",
                          st->render_s > 0 ? (double)st->paths / st->render_s : 0);
  cJSON *depths = cJSON_AddArrayToObject(j, "rays_at_depth");
  for (int i = 0; i < WL_STATS_DEPTHS && st->rays_at_depth[i]; ++i)
    cJSON_AddItemToArray(depths, cJSON_CreateNumber((double)st->rays_at_depth[i]));
  cJSON_AddNumberToObject(j, "nonfinite_samples", (double)st->nonfinite_samples);
  cJSON_AddNumberToObject(j, "device_bytes_peak", (double)st->device_bytes_peak);
  cJSON_AddNumberToObject(j, "device_bytes_estimate", st->device_bytes_estimate);
  cJSON_AddNumberToObject(j, "device_budget_bytes", (double)st->device_budget);
  cJSON_AddNumberToObject(j, "tile_pixels", (double)st->tile_pixels);
  cJSON *bufs = cJSON_AddObjectToObject(j, "device_buffer_bytes");
  for (int i = 0; i < WL_NUM_BUFFERS; ++i)
    cJSON_AddNumberToObject(bufs, wl_buffer_names[i], (double)st->buffer_bytes[i]);
  cJSON_AddNumberToObject(j, "host_peak_rss_bytes", (double)wl_peak_rss_bytes());
  if (s->integrator_type != WL_INTEGRATOR_PT) {
    cJSON *pm = cJSON_AddObjectToObject(j, "photons");
    const char *names[2] = {s->integrator_type == WL_INTEGRATOR_SPPM ? "sppm" : "global",
                            "caustic"};
    for (int m = 0; m < 2; ++m) {
      cJSON *o = cJSON_AddObjectToObject(pm, names[m]);
      cJSON_AddNumberToObject(o, "emitted", (double)st->photons_emitted[m]);
      cJSON_AddNumberToObject(o, "traced", (double)st->photons_traced[m]);
      cJSON_AddNumberToObject(o, "stored", (double)st->photons_stored[m]);
      if (m == 1) cJSON_AddNumberToObject(o, "aim_share", st->caustic_aim_share);
    }
    cJSON_AddNumberToObject(pm, "bytes_per_photon", (double)sizeof(wl_photon));
    cJSON_AddNumberToObject(pm, "trace_seconds", st->photon_s);
    {
      static const char *const names[4] = {"fill_emit", "intersect", "interact", "compaction"};
      cJSON *ps = cJSON_AddObjectToObject(pm, "trace_stage_seconds");
      for (int i = 0; i < 4; ++i) cJSON_AddNumberToObject(ps, names[i], st->photon_stage_s[i]);
    }
    double traced = (double)(st->photons_traced[0] + st->photons_traced[1]);
    cJSON_AddNumberToObject(pm, "photons_per_second", st->photon_s > 0 ? traced / st->photon_s : 0);
    cJSON_AddNumberToObject(pm, "kdtree_ms", st->kdtree_ms);
    cJSON_AddNumberToObject(pm, "precompute_ms", st->precompute_ms);
    cJSON_AddNumberToObject(pm, "gather_seconds", st->gather_s);
    if (s->integrator_type == WL_INTEGRATOR_PM) {
      cJSON_AddNumberToObject(pm, "k", s->pm.k);
      cJSON_AddNumberToObject(pm, "max_radius", st->max_radius);
      if (s->pm.light_mesh) { /* integrator.caustics "light_mesh" (host/lightmesh.h) */
        cJSON *l = cJSON_AddObjectToObject(pm, "light_mesh");
        cJSON_AddNumberToObject(l, "seconds", st->lm_s);
        cJSON_AddNumberToObject(l, "receivers", st->lm_receivers);
        cJSON_AddNumberToObject(l, "texels", st->lm_texels);
        cJSON_AddNumberToObject(l, "triangles", (double)st->lm_triangles);
        cJSON_AddNumberToObject(l, "focus_splats", (double)st->lm_focus_splats);
        cJSON_AddNumberToObject(l, "oversize_splats", (double)st->lm_oversize_splats);
        cJSON_AddNumberToObject(l, "unreached", (double)st->lm_unreached);
        cJSON_AddNumberToObject(l, "blur_capped", st->lm_blur_capped);
        cJSON_AddNumberToObject(l, "flux_w", st->lm_flux_w);
        cJSON_AddNumberToObject(l, "flux_off_w", st->lm_flux_off_w);
        cJSON_AddNumberToObject(l, "blur_m", st->lm_blur_m);
      }
      if (st->volume_radius > 0) {
        cJSON *v = cJSON_AddObjectToObject(pm, "volume");
        cJSON_AddNumberToObject(v, "stored", (double)st->volume_photons);
        cJSON_AddStringToObject(v, "estimate", s->pm.volume_beam ? "beam" : "march");
        cJSON_AddNumberToObject(v, "radius", st->volume_radius);
        cJSON_AddNumberToObject(v, "kdtree_ms", st->volume_kdtree_ms);
      }
    } else {
      cJSON_AddNumberToObject(pm, "initial_radius", st->sppm_radius0);
      cJSON_AddNumberToObject(pm, "mean_radius", st->sppm_radius_mean);
      if (st->beams > 0 || st->beam_radius0 > 0) { /* photon beams (docs/media.md) */
        cJSON *b = cJSON_AddObjectToObject(pm, "beams");
        cJSON_AddNumberToObject(b, "traced", (double)st->beams);
        cJSON_AddNumberToObject(b, "pieces_last_pass", (double)st->beam_pieces);
        cJSON_AddNumberToObject(b, "radius_first_pass", st->beam_radius0);
        cJSON_AddNumberToObject(b, "radius_last_pass", st->beam_radius_mean);
        cJSON_AddNumberToObject(b, "host_seconds", st->beam_s);
        cJSON_AddNumberToObject(b, "pilot_seconds", st->beam_pilot_s);
      }
    }
  }
  char *txt = cJSON_Print(j);
  cJSON_Delete(j);
  return txt;
}

void wl_cli_print_stats(FILE *f, const wl_scene *s, const wl_render_stats *st, const wl_cl *cl,
                        double total_s) {
  double rays = (double)(st->rays_closest + st->rays_shadow);
  fprintf(f, "waterlight: %s, %dx%d, %d/%d spp, %zu triangles, %zu lights\n", s->path, s->width,
          s->height, st->spp_done, s->spp, s->num_tris, s->num_lights);
  fprintf(f, "  device         %s (%u compute units)\n", cl->device_name, cl->compute_units);
  char var[32] = "n/a", bias[32] = "n/a", total[32] = "n/a";
  if (st->estimated_relmse_variance >= 0)
    snprintf(var, sizeof var, "%.4g", st->estimated_relmse_variance);
  if (st->estimated_relmse_bias >= 0)
    snprintf(bias, sizeof bias, "%.4g", st->estimated_relmse_bias);
  if (st->estimated_relmse >= 0) snprintf(total, sizeof total, "%.4g", st->estimated_relmse);
  fprintf(f, "  error          estimated relMSE %s = variance %s (even/odd halves) + bias %s (%s), "
             "stopped by %s\n", total, var, bias, bias_method(s, st), wl_stop_names[st->stop]);
  fprintf(f, "  feature flags  %s\n", st->options);
  fprintf(f, "  total          %.3f s (kernel compile %.3f s, BVH %.1f ms, upload %.3f s, "
             "render %.3f s)\n", total_s, st->compile_s, st->bvh_ms, st->upload_s, st->render_s);
  fprintf(f, "  stages        ");
  for (int i = 0; i < 5; ++i) fprintf(f, " %s %.3f s", wl_stage_names[i], st->stage_s[i]);
  fprintf(f, "\n  rays           %.3g closest + %.3g shadow = %.2f Mrays/s, %.2f Mpaths/s\n",
          (double)st->rays_closest, (double)st->rays_shadow,
          st->render_s > 0 ? rays / st->render_s * 1e-6 : 0,
          st->render_s > 0 ? (double)st->paths / st->render_s * 1e-6 : 0);
  if (s->integrator_type != WL_INTEGRATOR_PT) {
    double traced = (double)(st->photons_traced[0] + st->photons_traced[1]);
    fprintf(f, "  photons        %s %.3g emitted, %.3g stored; caustic %.3g emitted, %.3g of "
               "them (%.1f%%) aimed at the specular objects and traced, %.3g stored; %.3f s "
               "(%.2f Mphotons/s traced), kd-trees %.1f ms, %zu B each\n",
            s->integrator_type == WL_INTEGRATOR_SPPM ? "sppm" : "global",
            (double)st->photons_emitted[0], (double)st->photons_stored[0],
            (double)st->photons_emitted[1], (double)st->photons_traced[1],
            st->photons_emitted[1] ? 100.0 * st->photons_traced[1] / st->photons_emitted[1] : 0,
            (double)st->photons_stored[1], st->photon_s,
            st->photon_s > 0 ? traced / st->photon_s * 1e-6 : 0, st->kdtree_ms,
            sizeof(wl_photon));
    fprintf(f, "  photon stages  fill+emit %.3f s, intersect %.3f s, interact %.3f s, compaction "
               "%.3f s\n", st->photon_stage_s[0], st->photon_stage_s[1], st->photon_stage_s[2],
            st->photon_stage_s[3]);
    if (s->integrator_type == WL_INTEGRATOR_PM)
      fprintf(f, "  estimates      k %d, max radius %.4g m%s (%.1f ms)\n", s->pm.k,
              st->max_radius, s->pm.precompute ? ", irradiance precomputed at the photons" : "",
              st->precompute_ms);
    if (s->pm.light_mesh && s->integrator_type == WL_INTEGRATOR_PM)
      fprintf(f, "  light mesh     %u receivers, %u texels; %llu triangles splatted (%llu at a "
                 "focus, %llu oversize: into one texel each), %llu reach no receiver; %.4g W "
                 "splatted, %.4g W beyond; blur %.3g m; %.3f s\n", st->lm_receivers,
              st->lm_texels, (unsigned long long)st->lm_triangles,
              (unsigned long long)st->lm_focus_splats,
              (unsigned long long)st->lm_oversize_splats, (unsigned long long)st->lm_unreached,
              st->lm_flux_w, st->lm_flux_off_w, st->lm_blur_m, st->lm_s);
    if (st->volume_radius > 0)
      fprintf(f, "  volume map     %.3g photons (kd-tree %.1f ms), %s estimate, radius %.4g m%s\n",
              (double)st->volume_photons, st->volume_kdtree_ms,
              s->pm.volume_beam ? "beam" : "march", st->volume_radius,
              s->pm.volume_radius > 0 ? "" : " (auto)");
    else
      fprintf(f, "  sppm radius    %.4g m initially, %.4g m mean now; gather %.3f s\n",
              st->sppm_radius0, st->sppm_radius_mean, st->gather_s);
    if (st->beams > 0 || st->beam_radius0 > 0)
      fprintf(f, "  photon beams   %.3g traced (%.3g pieces in the last pass), radius %.4g m "
              "(first pass, median) -> %.4g m (last pass, mean); host %.3f s, pilot %.3f s\n",
              (double)st->beams, (double)st->beam_pieces, st->beam_radius0,
              st->beam_radius_mean, st->beam_s, st->beam_pilot_s);
  }
  fprintf(f, "  rays by depth ");
  for (int i = 0; i < WL_STATS_DEPTHS && st->rays_at_depth[i]; ++i)
    fprintf(f, " %llu", (unsigned long long)st->rays_at_depth[i]);
  fprintf(f, "\n  memory         device %.1f MiB (peak allocated; estimated %.1f, budget %.0f, "
             "tiles of %zu paths), host peak RSS %.1f MiB\n",
          (double)st->device_bytes_peak / 1048576.0, st->device_bytes_estimate / 1048576.0,
          (double)st->device_budget / 1048576.0, st->tile_pixels,
          (double)wl_peak_rss_bytes() / 1048576.0);
  fprintf(f, "  buffers (KiB) ");
  for (int i = 0; i < WL_NUM_BUFFERS; ++i)
    if (st->buffer_bytes[i] >= 1024)
      fprintf(f, " %s %.0f", wl_buffer_names[i], (double)st->buffer_bytes[i] / 1024.0);
  fprintf(f, "\n");
  if (st->nonfinite_samples)
    fprintf(f, "  warning        %llu non-finite samples dropped\n",
            (unsigned long long)st->nonfinite_samples);
}

