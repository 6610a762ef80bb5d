/* wl_log.c: see wl_log.h. */
#include "wl_log.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

static wl_log_sink log_sink;
static void *log_user;
static char log_last[WL_LOG_MAX];

void wl_log_set_sink(wl_log_sink fn, void *user) {
  log_sink = fn;
  log_user = user;
}

void wl_logf(const char *fmt, ...) {
  va_list ap, again;
  va_start(ap, fmt);
  va_copy(again, ap);
  int n = vsnprintf(log_last, sizeof log_last, fmt, ap);
  va_end(ap);
  char *whole = NULL; /* a long message (a build log) reaches the sink whole */
  if (log_sink && n >= (int)sizeof log_last && (whole = malloc((size_t)n + 1)))
    vsnprintf(whole, (size_t)n + 1, fmt, again);
  va_end(again);
  if (log_sink) log_sink(log_user, whole ? whole : log_last);
  free(whole);
}

const char *wl_log_last(void) { return log_last; }

void wl_log_stderr(void *user, const char *msg) {
  (void)user;
  fprintf(stderr, "waterlight: %s\n", msg);
  fflush(stderr);
}
