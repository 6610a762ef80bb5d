/* wl_log.h: how library code says something. It never prints: each message (one line, no
 * newline) goes to the sink that the application installed with wl_log_set_sink. main.c, the
 * tests' fixture and the bench install wl_log_stderr, which writes "waterlight: MSG\n" to
 * stderr. With no sink a message is only kept: wl_log_last() returns the latest one (empty
 * before the first), so a caller can still show why a call failed.
 *
 * Rules: a function that fails says why once, where it knows the reason (file, field, value),
 * and returns the error code; callers pass the code on. wl_log_last keeps the first WL_LOG_MAX - 1
 * bytes of a message; the sink gets it whole. The sink is process-wide; set it before the first render. */
#ifndef WL_LOG_H
#define WL_LOG_H

#define WL_LOG_MAX 1024

typedef void (*wl_log_sink)(void *user, const char *msg);

/* Installs fn (NULL: keep messages only) with its user pointer. */
void wl_log_set_sink(wl_log_sink fn, void *user);
/* Formats a message and hands it to the sink. */
void wl_logf(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* The latest message ("" before any). */
const char *wl_log_last(void);
/* A sink writing "waterlight: MSG\n" to stderr (user unused). */
void wl_log_stderr(void *user, const char *msg);

#endif
