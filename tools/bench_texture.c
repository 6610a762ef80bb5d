/* bench_texture.c: cost of a texture lookup in a kernel (kernels/shared/texture.h through
 * kernels/tests/texture_test.cl's t_tex_bench), section "texture" of wl_bench.
 *
 * Each launch: BENCH_TX_ITEMS work-items (work-group 64), each summing BENCH_TX_REPS
 * tex_eval calls at points that step by (0.0137, 0.0071) in UV; item i starts at
 * (0.01, 0.3) + (i % 1024, i / 1024) du (coherent) or at a hashed point (scattered). Rows (Mlookups/s and ns per lookup on the whole device, each the
 * median of BENCH_TX_RUNS launches after one warm-up, rows interleaved, clFinish included, the data already on
 * the device; the loop and the store are the same for every row, so the NONE row is their
 * cost):
 *   none                 WL_TEX_NONE (returns color_a): the loop's own cost
 *   tiles point          checker tiles, width 0
 *   tiles box            checker tiles, footprint 0.3 tile (the closed-form box filter)
 *   tiles random box     random tiles, footprint 0.3 tile (the <= 4x4 face loop)
 *   nearest / bilinear / trilinear coherent   1024 x 1024 RGBA float image (16 MiB), du =
 *                        one texel: neighbouring items read neighbouring texels
 *   bilinear / trilinear scattered   2048 x 2048 (64 MiB + mips), every item starts at a
 *                        hashed point of the image: cache misses on most lookups
 *   trilinear footprint is 2 texels of level 0 (lod 1)
 * plus the host side, each measured once: the box levels of a 2048 x 2048 image
 * (wl_texture_downsample down to 1 x 1), the whole wl_texture_set_add_pixels of it (growing
 * the packed buffer, flipping rows, the levels) and the chain's memory (all levels / level 0).
 *
 * int bench_texture(void) returns 0 or 1; -DBENCH_TEXTURE_MAIN gives a standalone main()
 * that prints the rows:
 *   cc -std=c11 -O2 -DBENCH_TEXTURE_MAIN -DCL_TARGET_OPENCL_VERSION=120 \
 *     -DWL_KERNEL_DIR='"'$PWD/kernels'"' -iquote host -iquote kernels tools/bench_texture.c \
 *     host/texture.c host/cl_util.c build/host/image_oiio.o -lOpenCL -lOpenImageIO -lstdc++ -lm
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "cl_util.h"
#include "texture.h"

#define BENCH_TX_ITEMS (1u << 16)
#define BENCH_TX_REPS 32u
#ifndef BENCH_TX_RUNS
#define BENCH_TX_RUNS 7
#endif
#define BENCH_TX_WG 64

static double btx_med(double *v, int n) {
  for (int i = 1; i < n; ++i)
    for (int j = i; j > 0 && v[j] < v[j - 1]; --j) {
      double t = v[j];
      v[j] = v[j - 1];
      v[j - 1] = t;
    }
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* w x h random RGBA pixels in [0, 1) (xorshift), rows top first. */
static float *btx_pixels(int w, int h) {
  float *px = malloc((size_t)w * (size_t)h * 4 * sizeof *px);
  if (!px) return NULL;
  uint32_t s = 0x12345678u;
  for (size_t i = 0; i < (size_t)w * (size_t)h * 4; ++i) {
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    px[i] = (float)(s >> 8) * (1.0f / 16777216.0f);
  }
  return px;
}

/* Seconds of one t_tex_bench launch of texture t (item start spacing du, footprint width). */
static cl_int btx_launch(wl_cl *cl, cl_kernel k, cl_mem tex_buf, const wl_texture *t, float du,
                         float width, double *s) {
  cl_int err = CL_SUCCESS;
  CL_CHECK(clEnqueueWriteBuffer(cl->queue, tex_buf, CL_TRUE, 0, sizeof *t, t, 0, NULL, NULL));
  cl_float4 p = {{0.01f, 0.3f, du, width}};
  CL_CHECK(clSetKernelArg(k, 3, sizeof p, &p));
  double t0 = wl_now();
  CL_CHECK(wl_cl_run1d(cl, k, BENCH_TX_ITEMS, BENCH_TX_WG));
  CL_CHECK(clFinish(cl->queue));
  *s = wl_now() - t0;
  return CL_SUCCESS;
fail:
  return err;
}

int bench_texture(void) {
  cl_int err = CL_SUCCESS;
  wl_cl *cl = NULL;
  wl_texture_set ts;
  wl_texture_set_init(&ts);
  cl_mem tex_buf = NULL, out_buf = NULL;
  cl_kernel k = NULL;
  cl_program prog = NULL;
  char msg[256] = "";
  float *px1 = btx_pixels(1024, 1024), *px2 = btx_pixels(2048, 2048);
  bench_section("texture");
  if (!px1 || !px2) {
    err = WL_ERR_NOMEM;
    goto fail;
  }
  CL_CHECK(wl_cl_create(-1, NULL, &cl));
  wl_u32 i_near, i_bil, i_tri, i_bil2, i_tri2;
  CL_CHECK(wl_texture_set_add_pixels(&ts, 1024, 1024, px1, WL_TEX_WRAP_REPEAT,
                                     WL_TEX_FILTER_NEAREST, &i_near, msg, sizeof msg));
  CL_CHECK(wl_texture_set_add_pixels(&ts, 1024, 1024, px1, WL_TEX_WRAP_REPEAT,
                                     WL_TEX_FILTER_BILINEAR, &i_bil, msg, sizeof msg));
  CL_CHECK(wl_texture_set_add_pixels(&ts, 1024, 1024, px1, WL_TEX_WRAP_REPEAT,
                                     WL_TEX_FILTER_TRILINEAR, &i_tri, msg, sizeof msg));
  CL_CHECK(wl_texture_set_add_pixels(&ts, 2048, 2048, px2, WL_TEX_WRAP_REPEAT,
                                     WL_TEX_FILTER_BILINEAR, &i_bil2, msg, sizeof msg));
  size_t before = ts.num_texels;
  double t0 = wl_now();
  CL_CHECK(wl_texture_set_add_pixels(&ts, 2048, 2048, px2, WL_TEX_WRAP_REPEAT,
                                     WL_TEX_FILTER_TRILINEAR, &i_tri2, msg, sizeof msg));
  double add_s = wl_now() - t0;
  double chain = (double)(ts.num_texels - before) / (2048.0 * 2048.0);
  CL_CHECK(wl_texture_set_upload(cl, &ts));
  CL_CHECK(wl_cl_program(cl, "tests/texture_test.cl", "", &prog));
  CL_CHECK(wl_cl_kernel(cl, prog, "t_tex_bench", &k));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_READ_ONLY, sizeof(wl_texture), NULL, &tex_buf));
  CL_CHECK(wl_cl_buffer(cl, CL_MEM_WRITE_ONLY, BENCH_TX_ITEMS * sizeof(cl_float4), NULL, &out_buf));
  cl_float4 p0 = {{0, 0, 0, 0}};
  cl_uint reps = BENCH_TX_REPS, n = BENCH_TX_ITEMS;
  CL_CHECK(wl_cl_args(k, 7, WL_ARG(tex_buf), WL_ARG(ts.images_buf), WL_ARG(ts.texels_buf),
                      WL_ARG(p0), WL_ARG(reps), WL_ARG(n), WL_ARG(out_buf)));
  const float a[3] = {0.9f, 0.9f, 0.85f}, b[3] = {0.1f, 0.3f, 0.8f}, g[3] = {0.4f, 0.4f, 0.4f};
  struct {
    const char *name;
    wl_texture t;
    float du, width;
  } rows[] = {
      {"none", wl_texture_constant(0.5f, 0.5f, 0.5f), 1.0f / 1024, 0.0f},
      {"tiles point", wl_texture_tiles(0.05f, 0.004f, a, b, g, WL_TILES_CHECKER, 0, 0), 1.0f / 1024, 0.0f},
      {"tiles box", wl_texture_tiles(0.05f, 0.004f, a, b, g, WL_TILES_CHECKER, 0, 0), 1.0f / 1024, 0.015f},
      {"tiles random box", wl_texture_tiles(0.05f, 0.004f, a, b, g, WL_TILES_RANDOM, 0.3f, 7), 1.0f / 1024, 0.015f},
      {"nearest coherent", wl_texture_image(i_near), 1.0f / 1024, 0.0f},
      {"bilinear coherent", wl_texture_image(i_bil), 1.0f / 1024, 0.0f},
      {"trilinear coherent", wl_texture_image(i_tri), 1.0f / 1024, 2.0f / 1024},
      {"bilinear scattered", wl_texture_image(i_bil2), -1.0f, 0.0f},
      {"trilinear scattered", wl_texture_image(i_tri2), -1.0f, 2.0f / 2048},
  };
  const int nrows = (int)(sizeof rows / sizeof rows[0]);
  /* runs interleaved (every row once per round, one warm-up round) so that a change of the
   * machine's load hits all rows alike; then the median per row */
  double secs[16], runs[16][BENCH_TX_RUNS];
  for (int run = -1; run < BENCH_TX_RUNS; ++run)
    for (int r = 0; r < nrows; ++r) {
      double s = 0.0;
      CL_CHECK(btx_launch(cl, k, tex_buf, &rows[r].t, rows[r].du, rows[r].width, &s));
      if (run >= 0) runs[r][run] = s;
    }
  for (int r = 0; r < nrows; ++r) secs[r] = btx_med(runs[r], BENCH_TX_RUNS);
  const double lookups = (double)BENCH_TX_ITEMS * BENCH_TX_REPS;
  for (int r = 0; r < nrows; ++r) {
    double ns = secs[r] / lookups * 1e9, ns_net = (secs[r] - secs[0]) / lookups * 1e9;
    char name[64];
    snprintf(name, sizeof name, "%s", rows[r].name);
    bench_row(name, lookups / secs[r] / 1e6, "Ml/s",
              "median of %d; %.2f ns a lookup, %.2f ns over 'none'%s", BENCH_TX_RUNS, ns,
              ns_net, r == 0 ? " (loop + store only)" : "");
  }
  double tiles_net = secs[1] - secs[0], bil_net = secs[5] - secs[0];
  bench_row("bilinear / tiles point", tiles_net > 0 ? bil_net / tiles_net : NAN, "x",
            "net of 'none', coherent 1024^2 image");
  {
    /* the box levels alone: wl_texture_downsample down the chain of level 0 of i_tri2 */
    const wl_tex_image *im = &ts.images[i_tri2];
    size_t n0 = (size_t)im->width * im->height;
    cl_float4 *chain_buf = malloc((size_t)(chain * (double)n0 + 16) * sizeof *chain_buf);
    double box_s = NAN;
    if (chain_buf) {
      memcpy(chain_buf, ts.texels + im->offset, n0 * sizeof *chain_buf);
      double t1 = wl_now();
      cl_float4 *lev = chain_buf;
      for (int lw = (int)im->width, lh = (int)im->height; lw > 1 || lh > 1;) {
        cl_float4 *next = lev + (size_t)lw * (size_t)lh;
        wl_texture_downsample(lev, lw, lh, next);
        lev = next;
        lw = lw > 1 ? lw / 2 : 1;
        lh = lh > 1 ? lh / 2 : 1;
      }
      box_s = wl_now() - t1;
      free(chain_buf);
    }
    bench_row("mip levels 2048^2", box_s * 1e3, "ms",
              "wl_texture_downsample down to 1x1 (host, 1 thread, once)");
  }
  bench_row("add_pixels 2048^2 trilinear", add_s * 1e3, "ms",
            "wl_texture_set_add_pixels: buffer growth, row flip, mip levels (once)");
  bench_row("mip chain memory", chain, "x level 0", "all levels / level 0 texels");
fail:
  if (err != CL_SUCCESS) {
    fprintf(stderr, "bench_texture: %s%s%s\n", wl_cl_err_name(err), *msg ? ": " : "", msg);
    bench_row("texture figures", NAN, "", "bench_texture failed (see stderr)");
  }
  if (k) clReleaseKernel(k);
  wl_cl_release(cl, &tex_buf, 0);
  wl_cl_release(cl, &out_buf, 0);
  wl_texture_set_free(cl, &ts);
  if (cl) wl_cl_destroy(cl);
  free(px1);
  free(px2);
  return err == CL_SUCCESS ? 0 : 1;
}

#ifdef BENCH_TEXTURE_MAIN
#include <stdarg.h>
void bench_section(const char *section) { printf("[%s]\n", section); }
void bench_row(const char *name, double value, const char *unit, const char *fmt, ...) {
  char note[256] = "";
  va_list ap;
  va_start(ap, fmt);
  if (fmt) vsnprintf(note, sizeof note, fmt, ap);
  va_end(ap);
  printf("%-28s %12.3f %-10s %s\n", name, value, unit, note);
  fflush(stdout);
}
int main(void) { return bench_texture(); }
#endif
