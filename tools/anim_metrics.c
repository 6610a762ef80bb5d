/* anim_metrics.c: the animation figures of docs/performance.md ("Animation") from rendered
 * frames (EXR):
 *   per frame   relMSE of the test frame against the reference frame (as `waterlight
 *               compare`: mean over pixels and channels of (a-b)^2 / (b^2 + 0.01));
 *   flicker     per consecutive pair, the relMSE of the test's difference (frame i+1 - frame
 *               i) against the reference's difference;
 *   identical   per consecutive pair, how many of the test's values differ at all (a frozen
 *               sea must give 0).
 * Usage: anim_metrics TEST_PATTERN REF_PATTERN A B   (patterns with one %04d: the frame)
 *        (REF_PATTERN "-": only the identical counts)
 * Prints one JSON object. Build: make build/anim_metrics. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image.h"

typedef struct {
  int w, h, ch;
  float *px;
} img;

static int load(const char *pattern, int frame, img *im) {
  char path[4096], err[512];
  snprintf(path, sizeof path, pattern, frame);
  if (wl_image_read(path, &im->w, &im->h, &im->ch, &im->px, err, sizeof err)) {
    fprintf(stderr, "anim_metrics: %s: %s\n", path, err);
    return -1;
  }
  return 0;
}

/* relMSE of a against b (n values), the difference images when da/db are given. */
static double relmse(const float *a, const float *a0, const float *b, const float *b0,
                     size_t n) {
  double s = 0;
  for (size_t i = 0; i < n; ++i) {
    const double x = a0 ? (double)a[i] - a0[i] : a[i], y = b0 ? (double)b[i] - b0[i] : b[i];
    s += (x - y) * (x - y) / (y * y + 0.01);
  }
  return s / (double)n;
}

int main(int argc, char **argv) {
  if (argc != 5) {
    fprintf(stderr, "usage: anim_metrics TEST_PATTERN REF_PATTERN|- A B\n");
    return 2;
  }
  const int a = atoi(argv[3]), b = atoi(argv[4]), with_ref = strcmp(argv[2], "-") != 0;
  if (b < a) return 2;
  img *t = calloc((size_t)(b - a + 1), sizeof *t), *r = calloc((size_t)(b - a + 1), sizeof *r);
  if (!t || !r) return 1;
  for (int f = a; f <= b; ++f) {
    if (load(argv[1], f, &t[f - a]) || (with_ref && load(argv[2], f, &r[f - a]))) return 2;
    if (with_ref && (t[f - a].w != r[f - a].w || t[f - a].h != r[f - a].h ||
                     t[f - a].ch != r[f - a].ch)) {
      fprintf(stderr, "anim_metrics: frame %d: test and reference differ in size\n", f);
      return 2;
    }
  }
  const size_t n = (size_t)t[0].w * t[0].h * t[0].ch;
  printf("{\"frames\": [%d, %d]", a, b);
  if (with_ref) {
    printf(", \"relmse\": [");
    for (int f = a; f <= b; ++f)
      printf("%s%.6g", f > a ? ", " : "", relmse(t[f - a].px, NULL, r[f - a].px, NULL, n));
    printf("], \"flicker\": [");
    for (int f = a; f < b; ++f)
      printf("%s%.6g", f > a ? ", " : "",
             relmse(t[f + 1 - a].px, t[f - a].px, r[f + 1 - a].px, r[f - a].px, n));
    printf("]");
  }
  printf(", \"differing_values\": [");
  for (int f = a; f < b; ++f) {
    size_t d = 0;
    for (size_t i = 0; i < n; ++i) d += memcmp(&t[f + 1 - a].px[i], &t[f - a].px[i], 4) != 0;
    printf("%s%zu", f > a ? ", " : "", d);
  }
  printf("], \"values\": %zu}\n", n);
  for (int f = a; f <= b; ++f) free(t[f - a].px), free(r[f - a].px);
  free(t);
  free(r);
  return 0;
}
