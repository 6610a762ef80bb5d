/* cl_util.h: the OpenCL runtime: device choice, error names, checked calls, program builds.
 *
 * Rules: every OpenCL call goes through CL_CHECK (or is checked by hand and reported with
 * wl_cl_report), which logs "file:line: call: ERROR_NAME" and jumps to the caller's fail:
 * label with `err` set. Programs are built from files in the kernels directory with
 * "-cl-std=CL1.2 -I<absolute kernels dir>" plus the caller's options (features.c), memoized
 * per (file, options) inside the process; PoCL's binary cache does the rest across runs.
 * A failed build prints the options and the build log. A successful build's log (compiler
 * warnings) never reaches the terminal: it is appended to wl_cl.build_log (the render stats
 * can show it) and, with WL_DUMP_KERNELS=dir, written to dir/<file>.log next to the source.
 * Builds that another library runs (clFFT's clfftBakePlan) go between wl_cl_capture_begin and
 * wl_cl_capture_end, which hold back what the compiler writes to stderr (PoCL's clang prints
 * "N warnings generated." there) and treat it the same way.
 */
#ifndef WL_CL_UTIL_H
#define WL_CL_UTIL_H
#include <stddef.h>
#include <stdio.h>
#include "../kernels/shared/wl_types.h"
#include "wl_error.h"

const char *wl_cl_err_name(cl_int e);
void wl_cl_report(const char *file, int line, const char *expr, cl_int e);

#define CL_CHECK(expr)                                                                       \
  do {                                                                                      \
    cl_int e_ = (expr);                                                                     \
    if (e_ != CL_SUCCESS) {                                                                 \
      wl_cl_report(__FILE__, __LINE__, #expr, e_);                                          \
      err = e_;                                                                             \
      goto fail;                                                                            \
    }                                                                                       \
  } while (0)

#define WL_MAX_PROGRAMS 32

typedef struct {
  char file[64];
  char *options;
  cl_program program;
  double build_s;
} wl_program_entry;

typedef struct wl_cl {
  cl_platform_id platform;
  cl_device_id device;
  cl_context ctx;
  cl_command_queue queue;
  char device_name[256];
  char platform_name[256];
  cl_uint compute_units;
  cl_ulong global_mem;
  char kernel_dir[4096]; /* absolute, no spaces */
  wl_program_entry programs[WL_MAX_PROGRAMS];
  int num_programs;
  double compile_s;      /* total seconds spent in clBuildProgram */
  size_t device_bytes;   /* bytes allocated through wl_cl_buffer */
  size_t device_bytes_peak;
  size_t max_bytes;      /* device memory budget of wl_cl_buffer (--max-memory); 0: global_mem */
  char *build_log;       /* NUL-terminated logs of the builds that said something (warnings),
                            each after a line "== <file> (<options>)"; NULL: none */
  size_t build_log_len;
} wl_cl;

/* Lists platforms and devices to f, one line each: "N: platform / device (type, CUs, MiB)". */
cl_int wl_cl_list_devices(FILE *f);
/* Opens device number `index` in the flat list of wl_cl_list_devices, or, when index < 0,
 * WATERLIGHT_DEVICE if set, else the first CPU device of a PoCL platform, else the first
 * device. kernel_dir NULL: $WL_KERNEL_DIR, else the compiled-in WL_KERNEL_DIR. */
cl_int wl_cl_create(int index, const char *kernel_dir, wl_cl **out);
void wl_cl_destroy(wl_cl *cl);

/* Builds (or returns the memoized) program for kernels/<file> with extra options. */
cl_int wl_cl_program(wl_cl *cl, const char *file, const char *options, cl_program *out);
/* The accumulated warnings of every build so far ("" when none): see the header comment. */
const char *wl_cl_build_log(const wl_cl *cl);

/* Holds back stderr around a build that another library runs (clFFT's plan baking), so the
 * compiler's chatter goes to the build log instead of the terminal. Between begin and end
 * nothing else may print. saved_fd < 0 after begin: capturing failed and stderr is untouched
 * (end is still to be called). */
typedef struct {
  int saved_fd;
  FILE *tmp;
} wl_cl_capture;
void wl_cl_capture_begin(wl_cl_capture *cap);
/* Restores stderr; what was written goes to cl->build_log under "== <what>", to
 * WL_DUMP_KERNELS/<what>.log, and, when failed != 0, to the log (wl_logf) so that a failed
 * build still shows its messages. */
void wl_cl_capture_end(wl_cl *cl, wl_cl_capture *cap, const char *what, int failed);

/* Creates a kernel; reports a missing name. */
cl_int wl_cl_kernel(wl_cl *cl, cl_program p, const char *name, cl_kernel *out);
/* Allocates a buffer, optionally copying host data, and counts the bytes. bytes 0 allocates
 * 16 bytes so that empty arrays still bind. */
cl_int wl_cl_buffer(wl_cl *cl, cl_mem_flags flags, size_t bytes, const void *host,
                    cl_mem *out);
void wl_cl_release(wl_cl *cl, cl_mem *buf, size_t bytes);

/* Sets kernel arguments from a list of (size, pointer) pairs, checking the count against
 * CL_KERNEL_NUM_ARGS. Use the WL_ARG(x) macro: wl_cl_args(k, 3, WL_ARG(a), WL_ARG(b), ...). */
#define WL_ARG(x) sizeof(x), (const void *)&(x)
cl_int wl_cl_args(cl_kernel k, int n, ...);
/* The device memory budget: max_bytes when set and smaller than the device's memory. */
size_t wl_cl_budget(const wl_cl *cl);
/* Sets n arguments from index first (kernels whose argument list grows with features);
 * last != 0: these are the final ones, so first + n must equal the kernel's count. */
cl_int wl_cl_args_at(cl_kernel k, int first, int last, int n, ...);
/* Enqueues a 1-D range of at least n items rounded up to the work-group size `local`. */
cl_int wl_cl_run1d(wl_cl *cl, cl_kernel k, size_t n, size_t local);

double wl_now(void); /* monotonic seconds */

#endif
