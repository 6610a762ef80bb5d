/* progress.c: see progress.h. Pure C11 + POSIX (isatty, clock_gettime, getrusage). */
#define _POSIX_C_SOURCE 200809L
#include "progress.h"

#include <stdio.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#define WL_PROGRESS_BAR_WIDTH 30
#define WL_PROGRESS_MIN_INTERVAL_S 0.1

static double progress_now(void) {
  struct timespec ts;
  if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) return 0.0;
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void wl_progress_fmt_time(double s, char *buf, size_t n) {
  if (!(s >= 0.0)) s = 0.0;
  if (s < 60.0) snprintf(buf, n, "%.1fs", s);
  else if (s < 3600.0) snprintf(buf, n, "%dm%02ds", (int)(s / 60.0), (int)s % 60);
  else if (s < 360000.0) snprintf(buf, n, "%dh%02dm", (int)(s / 3600.0), ((int)s / 60) % 60);
  else snprintf(buf, n, ">99h");
}

void wl_progress_begin(wl_progress *p, const char *label, double total_units, int quiet) {
  if (!p) return;
  memset(p, 0, sizeof *p);
  snprintf(p->label, sizeof p->label, "%s", label ? label : "");
  p->total_units = total_units;
  p->start_s = progress_now();
  p->last_draw_s = -1.0;
  p->enabled = !quiet && isatty(STDERR_FILENO);
}

void wl_progress_update(wl_progress *p, double done_units, double samples_done) {
  if (!p || !p->enabled) return;
  double now = progress_now();
  int finished = p->total_units > 0.0 && done_units >= p->total_units;
  if (p->last_draw_s >= 0.0 && now - p->last_draw_s < WL_PROGRESS_MIN_INTERVAL_S && !finished)
    return;
  p->last_draw_s = now;

  double elapsed = now - p->start_s;
  double frac = p->total_units > 0.0 ? done_units / p->total_units : 0.0;
  if (!(frac >= 0.0)) frac = 0.0; /* also catches NaN */
  if (frac > 1.0) frac = 1.0;

  char bar[WL_PROGRESS_BAR_WIDTH + 1];
  int filled = (int)(frac * WL_PROGRESS_BAR_WIDTH + 0.5);
  for (int i = 0; i < WL_PROGRESS_BAR_WIDTH; ++i) bar[i] = i < filled ? '#' : '.';
  bar[WL_PROGRESS_BAR_WIDTH] = '\0';

  char el[16], eta[16];
  wl_progress_fmt_time(elapsed, el, sizeof el);
  if (frac > 0.0 && elapsed > 0.0)
    wl_progress_fmt_time(elapsed * (1.0 - frac) / frac, eta, sizeof eta);
  else
    snprintf(eta, sizeof eta, "?");
  double msps = elapsed > 0.0 && samples_done > 0.0 ? samples_done / elapsed * 1e-6 : 0.0;

  char line[160];
  int k;
  if (p->total_units > 0.0)
    k = snprintf(line, sizeof line, "%s %3d%% [%s] %s ETA %s %.2f Msamples/s", p->label,
                 (int)(frac * 100.0), bar, el, eta, msps);
  else
    k = snprintf(line, sizeof line, "%s %s %.2f Msamples/s", p->label, el, msps);
  if (k < 0) return;
  if ((size_t)k >= sizeof line) k = (int)sizeof line - 1;
  /* Pad with spaces so a shorter line fully covers the previous one. */
  int pad = p->drawn_chars > k ? p->drawn_chars - k : 0;
  fprintf(stderr, "\r%s%*s", line, pad, "");
  fflush(stderr);
  p->drawn_chars = k;
}

void wl_progress_end(wl_progress *p) {
  if (!p || !p->enabled || p->drawn_chars == 0) return;
  fprintf(stderr, "\r%*s\r", p->drawn_chars, "");
  fflush(stderr);
  p->drawn_chars = 0;
}

void wl_progress_relabel(wl_progress *p, const char *label) {
  if (p) snprintf(p->label, sizeof p->label, "%s", label ? label : "");
}

void wl_frames_bar_progress(void *user, double done, double total, double paths) {
  wl_frames_bar *fb = user;
  const double part = total > 0 ? done / total : 0;
  wl_progress_update(&fb->bar, fb->done + (part < 1 ? part : 1), fb->paths_before + paths);
}

void wl_frames_bar_next(wl_frames_bar *fb, int frame, int last) {
  char label[32];
  if (!fb->began) {
    fb->total = last - frame + 1;
    wl_progress_begin(&fb->bar, "frames", fb->total, fb->quiet);
    fb->began = 1;
  }
  fb->frame = frame;
  snprintf(label, sizeof label, "frame %d (%d/%d)", frame, fb->done + 1, fb->total);
  wl_progress_relabel(&fb->bar, label);
}

void wl_frames_bar_done(wl_frames_bar *fb, double secs, double paths) {
  ++fb->done;
  fb->paths_before += paths;
  if (fb->quiet) return;
  const double elapsed = progress_now() - fb->bar.start_s;
  char el[16], eta[16];
  wl_progress_fmt_time(elapsed, el, sizeof el);
  wl_progress_fmt_time(elapsed / fb->done * (fb->total - fb->done), eta, sizeof eta);
  fprintf(stderr, "waterlight: frame %d done (%d of %d) in %.2f s; %s so far, ETA %s\n",
          fb->frame, fb->done, fb->total, secs, el, eta);
  wl_progress_update(&fb->bar, fb->done, fb->paths_before);
}

size_t wl_peak_rss_bytes(void) {
  struct rusage ru;
  if (getrusage(RUSAGE_SELF, &ru) != 0 || ru.ru_maxrss < 0) return 0;
#ifdef __APPLE__
  return (size_t)ru.ru_maxrss; /* bytes on macOS */
#else
  return (size_t)ru.ru_maxrss * 1024u; /* KiB on Linux */
#endif
}
