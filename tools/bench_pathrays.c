/* bench_pathrays.c: the trace kernels inside the render against the same traversals on the
 * render's own rays outside it (section "render rays" of wl_bench; issue 23's target: the
 * in-render rate >= 0.8x, and shadow rays at least as fast as closest-hit rays).
 *
 * Scene: scenes/pool.json, pt at the Mitsuba comparison's settings (tools/bench_mitsuba.py:
 * max_depth 15, rr_depth 8) at 500 x 500 and 4 spp, through wl_render_limited in this
 * process. In-render rates: closest-hit rays after the camera's (the camera rays go as
 * packets, pt_intersect_camera) over pt_intersect's time (stage intersect minus its camera
 * part), shadow rays over pt_shadow's time; medians of `runs` renders. The render's own rays:
 * one more render samples 1 block of 1024 in 8 of every pt_intersect and pt_shadow queue
 * (wl_render_opts.sample_closest / sample_shadow), in queue order; the bench then traces
 * them, laid out as wl_ray arrays, with geom_closest_multi and geom_occluded_multi
 * (kernels/tests/geom_test.cl: the traversals pt_intersect and pt_shadow run, 4 rays a
 * work-item, work-groups of 16, as the render's defaults), medians of `runs` launches of
 * enqueue + clFinish. The difference between the two rates is what the render's way of
 * feeding the traversal costs: rays read through the queue's indices from the path records
 * and hits written back into them, against contiguous arrays. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "bvh.h"
#include "cl_util.h"
#include "pathtrace.h"
#include "scene.h"

#define PR_MAX_RUNS 16
#define PR_SHARE 8
#define PR_RPI 4 /* GEOM_MULTI, PT_RAYS_PER_ITEM */
#define PR_WG 16 /* the tracing kernels' default work-group */

static const char *const pr_sets[] = {"film.width=500", "film.height=500", "film.spp=4",
                                      "integrator.type=pt", "integrator.max_depth=15",
                                      "integrator.rr_depth=8"};

/* Median seconds of `runs` launches of k (rpi rays a work-item, work-groups of wg) over n
 * rays in rb, results in ob. */
static cl_int pr_time(wl_cl *cl, cl_kernel k, size_t rpi, size_t wg, cl_mem nodes,
                      cl_mem packets, cl_mem rb, cl_mem ob, size_t n, int runs, double *sec) {
  cl_int err = CL_SUCCESS;
  double t[PR_MAX_RUNS];
  cl_uint nn = (cl_uint)n;
  CL_CHECK(wl_cl_args(k, 5, WL_ARG(nodes), WL_ARG(packets), WL_ARG(rb), WL_ARG(ob), WL_ARG(nn)));
  for (int r = -1; r < runs; ++r) { /* one warm-up */
    CL_CHECK(clFinish(cl->queue));
    double t0 = wl_now();
    CL_CHECK(wl_cl_run1d(cl, k, (n + rpi - 1) / rpi, wg));
    CL_CHECK(clFinish(cl->queue));
    if (r >= 0) t[r] = wl_now() - t0;
  }
  *sec = bench_median(t, runs);
fail:
  return err;
}

/* The sampled rays through the bench kernels: Mrays/s of closest and occluded. */
static cl_int pr_kernels(wl_cl *cl, const wl_scene *s, const wl_ray_sample *rc,
                         const wl_ray_sample *rs, int runs, double *mc, double *mp,
                         double *ms) {
  cl_int err = CL_SUCCESS;
  wl_bvh b;
  cl_program p = NULL; /* cached by wl_cl_program: released by wl_cl_destroy */
  cl_kernel kc = NULL, kp = NULL, ko = NULL;
  cl_mem nodes = NULL, packets = NULL, rb = NULL, ob = NULL;
  const size_t nmax = rc->n > rs->n ? rc->n : rs->n;
  memset(&b, 0, sizeof b);
  if (wl_bvh_build(s->pos, s->tris, s->num_tris, &b)) return WL_ERR_NOMEM;
  CL_CHECK(wl_cl_program(cl, "tests/geom_test.cl", "", &p));
  CL_CHECK(wl_cl_kernel(cl, p, "geom_closest_multi", &kc));
  CL_CHECK(wl_cl_kernel(cl, p, "geom_occluded_multi", &ko));
  CL_CHECK(wl_cl_kernel(cl, p, "geom_closest_packet", &kp));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, b.num_nodes * sizeof *b.nodes, b.nodes, &nodes));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, b.num_packets * sizeof *b.packets, b.packets,
                        &packets));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, nmax * sizeof(wl_ray), NULL, &rb));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_WRITE, nmax * sizeof(wl_hit), NULL, &ob));
  double sec;
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, rb, CL_TRUE, 0, rc->n * sizeof(wl_ray), rc->rays, 0,
                                NULL, NULL));
  CL_CHECK(pr_time(cl, kc, PR_RPI, PR_WG, nodes, packets, rb, ob, rc->n, runs, &sec));
  *mc = (double)rc->n / sec * 1e-6;
  CL_CHECK(pr_time(cl, kp, 32, 8, nodes, packets, rb, ob, rc->n, runs, &sec));
  *mp = (double)rc->n / sec * 1e-6;
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, rb, CL_TRUE, 0, rs->n * sizeof(wl_ray), rs->rays, 0,
                                NULL, NULL));
  CL_CHECK(pr_time(cl, ko, PR_RPI, PR_WG, nodes, packets, rb, ob, rs->n, runs, &sec));
  *ms = (double)rs->n / sec * 1e-6;
fail:
  wl_cl_release(cl, &nodes, 0);
  wl_cl_release(cl, &packets, 0);
  wl_cl_release(cl, &rb, 0);
  wl_cl_release(cl, &ob, 0);
  if (kc) clReleaseKernel(kc);
  if (ko) clReleaseKernel(ko);
  if (kp) clReleaseKernel(kp);
  wl_bvh_free(&b);
  return err;
}

/* One render; its in-render rates when rates is not NULL. */
static cl_int pr_render(wl_cl *cl, const wl_scene *s, wl_ray_sample *rc, wl_ray_sample *rs,
                        double rates[2]) {
  wl_render_opts o = {0};
  wl_render_limits lim = {0};
  wl_render_stats st;
  float *rgb = NULL;
  memset(&st, 0, sizeof st);
  o.sample_closest = rc;
  o.sample_shadow = rs;
  cl_int err = wl_render_limited(cl, s, &o, &lim, &rgb, &st);
  free(rgb);
  if (err == CL_SUCCESS && rates) {
    const double closest = (double)(st.rays_closest - st.rays_at_depth[0]);
    rates[0] = closest / (st.stage_s[1] - st.camera_intersect_s) * 1e-6;
    rates[1] = (double)st.rays_shadow / st.stage_s[3] * 1e-6;
  }
  return err;
}

int bench_pathrays(int runs) {
  wl_cl *cl = NULL;
  wl_scene s;
  char msg[1024] = "";
  wl_ray_sample rc = {PR_SHARE, NULL, 0, 0}, rs = {PR_SHARE, NULL, 0, 0};
  double in_c[PR_MAX_RUNS], in_s[PR_MAX_RUNS], mc = NAN, mp = NAN, ms = NAN;
  int rc_ok = -1;
  if (runs > PR_MAX_RUNS) runs = PR_MAX_RUNS;
  if (runs < 1) runs = 1;
  bench_section("render rays");
  if (wl_scene_load("scenes/pool.json", pr_sets, 6, &s, msg, sizeof msg)) {
    fprintf(stderr, "wl_bench: %s\n", msg);
    return -1;
  }
  cl_int err = wl_cl_create(-1, NULL, &cl);
  if (err == CL_SUCCESS) err = pr_render(cl, &s, NULL, NULL, NULL); /* warm-up: compiles */
  for (int r = 0; r < runs && err == CL_SUCCESS; ++r) {
    double rates[2];
    err = pr_render(cl, &s, NULL, NULL, rates);
    in_c[r] = rates[0];
    in_s[r] = rates[1];
  }
  if (err == CL_SUCCESS) err = pr_render(cl, &s, &rc, &rs, NULL);
  if (err == CL_SUCCESS) err = pr_kernels(cl, &s, &rc, &rs, runs, &mc, &mp, &ms);
  if (err == CL_SUCCESS) {
    const double ic = bench_median(in_c, runs), is = bench_median(in_s, runs);
    bench_row("in-render closest", ic, "Mrays/s", "pt_intersect after the camera rays, pool "
              "500x500 4 spp, max_depth 15, rr_depth 8, median of %d renders", runs);
    bench_row("bench kernel closest", mc, "Mrays/s", "geom_closest_multi on %zu of the "
              "render's closest rays (1 block of 1024 in %d), median of %d", rc.n, PR_SHARE,
              runs);
    bench_row("ratio in-render/bench closest", ic / mc, "x", "target >= 0.8");
    bench_row("bench packet16 closest", mp, "Mrays/s", "geom_closest_packet (2 packets of 16 "
              "a work-item, in queue order) on the same rays: what packets would give there");
    bench_row("in-render shadow", is, "Mrays/s", "pt_shadow, the same renders");
    bench_row("bench kernel shadow", ms, "Mrays/s", "geom_occluded_multi on %zu of the "
              "render's shadow rays, median of %d", rs.n, runs);
    bench_row("ratio in-render/bench shadow", is / ms, "x", "target >= 0.8");
    bench_row("ratio shadow/closest in-render", is / ic, "x", "target >= 1");
    rc_ok = 0;
  }
  free(rc.rays);
  free(rs.rays);
  if (cl) wl_cl_destroy(cl);
  wl_scene_free(&s);
  return rc_ok;
}
