/* progress.h: a one-line progress bar on stderr, and peak memory for the run summary.
 *
 * The bar is drawn only when stderr is a terminal (isatty) and quiet is 0; otherwise every
 * call is a cheap no-op, so callers never need to check. Redraws are limited to about 10
 * per second (the final 100% is always drawn), each one a single "\r..." line:
 *   "label  42% [############.................]  3.1s  ETA 4.3s  12.50 Msamples/s"
 * wl_progress_end clears the line so later output starts on a clean row. The struct is
 * caller-owned (stack is fine) and needs no destruction beyond wl_progress_end. An
 * animation (--frames) keeps one bar over all its frames: units are frames (fractions
 * within a frame), relabelled "frame F (k/n)" as they go.
 */
#ifndef WL_PROGRESS_H
#define WL_PROGRESS_H
#include <stddef.h>

typedef struct {
  char label[32];
  double total_units;  /* e.g. samples per pixel, or photons */
  double start_s;      /* monotonic seconds at begin */
  double last_draw_s;  /* monotonic seconds of the last redraw */
  int enabled;         /* stderr is a tty and not quiet */
  int drawn_chars;     /* width of the line on screen; 0 when nothing is drawn */
} wl_progress;

/* Starts timing; label is truncated to 31 bytes. total_units <= 0 shows no percentage. */
void wl_progress_begin(wl_progress *p, const char *label, double total_units, int quiet);
/* done_units of total_units are finished and samples_done samples were taken so far. */
void wl_progress_update(wl_progress *p, double done_units, double samples_done);
/* Clears the line (if one was drawn). */
void wl_progress_end(wl_progress *p);
/* A new label (truncated to 31 bytes) from the next redraw on; the timing goes on. */
void wl_progress_relabel(wl_progress *p, const char *label);
/* "12.3s", "4m05s", "2h03m" (">99h" beyond) into buf. */
void wl_progress_fmt_time(double s, char *buf, size_t n);

/* --frames: one bar over the frames (issue 25), begun at the first frame rendered; its units
 * are frames, the frame in flight counting by its passes' share. Zero-initialise it with
 * quiet set. */
typedef struct {
  wl_progress bar;
  int began, quiet;
  int frame;            /* the frame in flight */
  int done, total;      /* frames rendered since the bar began; frames from there to the end */
  double paths_before;  /* paths of the frames done, for the bar's rate */
} wl_frames_bar;
/* The render's progress callback (wl_render_progress) for the frame in flight. */
void wl_frames_bar_progress(void *user, double done, double total, double paths);
/* Before frame `frame` renders (the range ends at `last`): the bar begins (first frame), is
 * relabelled "frame F (k/n)". */
void wl_frames_bar_next(wl_frames_bar *fb, int frame, int last);
/* After the frame in flight was written in secs, with `paths` camera paths: one line on
 * stderr (also without a terminal, for logs) with the time so far and the frames' ETA at
 * the mean rate, unless quiet. */
void wl_frames_bar_done(wl_frames_bar *fb, double secs, double paths);

/* Peak resident set size of this process in bytes (0 if unknown). */
size_t wl_peak_rss_bytes(void);

#endif
