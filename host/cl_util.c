/* cl_util.c: see cl_util.h. */
#define _DEFAULT_SOURCE /* realpath */
#include "cl_util.h"
#include "wl_log.h"

#include <CL/cl_ext.h>
#include <clFFT.h>
#include <limits.h>
#include <stdint.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifndef WL_KERNEL_DIR
#define WL_KERNEL_DIR "kernels"
#endif

/* One list for every code we can see: OpenCL 1.2, clFFT's own (>= 4096), ours (>= 8192). */
#define WL_ERR_LIST(X)                                                                      \
  X(CL_SUCCESS) X(CL_DEVICE_NOT_FOUND) X(CL_DEVICE_NOT_AVAILABLE) X(CL_COMPILER_NOT_AVAILABLE) \
  X(CL_MEM_OBJECT_ALLOCATION_FAILURE) X(CL_OUT_OF_RESOURCES) X(CL_OUT_OF_HOST_MEMORY)        \
  X(CL_PROFILING_INFO_NOT_AVAILABLE) X(CL_MEM_COPY_OVERLAP) X(CL_IMAGE_FORMAT_MISMATCH)       \
  X(CL_IMAGE_FORMAT_NOT_SUPPORTED) X(CL_BUILD_PROGRAM_FAILURE) X(CL_MAP_FAILURE)             \
  X(CL_MISALIGNED_SUB_BUFFER_OFFSET) X(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)          \
  X(CL_COMPILE_PROGRAM_FAILURE) X(CL_LINKER_NOT_AVAILABLE) X(CL_LINK_PROGRAM_FAILURE)         \
  X(CL_DEVICE_PARTITION_FAILED) X(CL_KERNEL_ARG_INFO_NOT_AVAILABLE) X(CL_INVALID_VALUE)       \
  X(CL_INVALID_DEVICE_TYPE) X(CL_INVALID_PLATFORM) X(CL_INVALID_DEVICE) X(CL_INVALID_CONTEXT) \
  X(CL_INVALID_QUEUE_PROPERTIES) X(CL_INVALID_COMMAND_QUEUE) X(CL_INVALID_HOST_PTR)           \
  X(CL_INVALID_MEM_OBJECT) X(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR) X(CL_INVALID_IMAGE_SIZE)     \
  X(CL_INVALID_SAMPLER) X(CL_INVALID_BINARY) X(CL_INVALID_BUILD_OPTIONS) X(CL_INVALID_PROGRAM) \
  X(CL_INVALID_PROGRAM_EXECUTABLE) X(CL_INVALID_KERNEL_NAME) X(CL_INVALID_KERNEL_DEFINITION)  \
  X(CL_INVALID_KERNEL) X(CL_INVALID_ARG_INDEX) X(CL_INVALID_ARG_VALUE) X(CL_INVALID_ARG_SIZE) \
  X(CL_INVALID_KERNEL_ARGS) X(CL_INVALID_WORK_DIMENSION) X(CL_INVALID_WORK_GROUP_SIZE)        \
  X(CL_INVALID_WORK_ITEM_SIZE) X(CL_INVALID_GLOBAL_OFFSET) X(CL_INVALID_EVENT_WAIT_LIST)      \
  X(CL_INVALID_EVENT) X(CL_INVALID_OPERATION) X(CL_INVALID_GL_OBJECT)                         \
  X(CL_INVALID_BUFFER_SIZE) X(CL_INVALID_MIP_LEVEL) X(CL_INVALID_GLOBAL_WORK_SIZE)            \
  X(CL_INVALID_PROPERTY) X(CL_INVALID_IMAGE_DESCRIPTOR) X(CL_INVALID_COMPILER_OPTIONS)        \
  X(CL_INVALID_LINKER_OPTIONS) X(CL_INVALID_DEVICE_PARTITION_COUNT)                           \
  X(CLFFT_BUGCHECK) X(CLFFT_NOTIMPLEMENTED) X(CLFFT_TRANSPOSED_NOTIMPLEMENTED)               \
  X(CLFFT_FILE_NOT_FOUND) X(CLFFT_FILE_CREATE_FAILURE) X(CLFFT_VERSION_MISMATCH)              \
  X(CLFFT_INVALID_PLAN) X(CLFFT_DEVICE_NO_DOUBLE) X(CLFFT_DEVICE_MISMATCH)                    \
  X(WL_ERR_SCENE) X(WL_ERR_ARGS) X(WL_ERR_IO) X(WL_ERR_NO_DEVICE) X(WL_ERR_NOMEM)             \
  X(WL_ERR_OPTIONS_TOO_LONG) X(WL_ERR_KERNEL_DIR) X(WL_ERR_INTERRUPTED) X(WL_ERR_INTERNAL) \
  X(WL_ERR_DEVICE_MEMORY)

const char *wl_cl_err_name(cl_int e) {
#define X(n) \
  case n:    \
    return #n;
  switch (e) { WL_ERR_LIST(X) }
#undef X
  return "UNKNOWN_ERROR";
}

void wl_cl_report(const char *file, int line, const char *expr, cl_int e) {
  wl_logf("%s:%d: %s: %s (%d)", file, line, expr, wl_cl_err_name(e),
          (int)e);
}

double wl_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Flat device list over all platforms. */
typedef struct {
  cl_platform_id platform;
  cl_device_id device;
} wl_dev_ref;

static cl_int list_all(wl_dev_ref *refs, int max, int *count) {
  cl_int err = CL_SUCCESS;
  cl_uint np = 0;
  cl_platform_id plats[16];
  *count = 0;
  err = clGetPlatformIDs(16, plats, &np);
  if (err == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */ || np == 0) return WL_ERR_NO_DEVICE;
  CL_CHECK(err);
  for (cl_uint p = 0; p < np && p < 16; ++p) {
    cl_uint nd = 0;
    cl_device_id devs[16];
    cl_int e = clGetDeviceIDs(plats[p], CL_DEVICE_TYPE_ALL, 16, devs, &nd);
    if (e == CL_DEVICE_NOT_FOUND) continue; /* a platform without devices is not an error */
    CL_CHECK(e);
    for (cl_uint d = 0; d < nd && d < 16 && *count < max; ++d) {
      refs[*count].platform = plats[p];
      refs[*count].device = devs[d];
      ++*count;
    }
  }
  return *count ? CL_SUCCESS : WL_ERR_NO_DEVICE;
fail:
  return err;
}

cl_int wl_cl_list_devices(FILE *f) {
  cl_int err = CL_SUCCESS;
  wl_dev_ref refs[64];
  int n = 0;
  err = list_all(refs, 64, &n);
  if (err == WL_ERR_NO_DEVICE) {
    wl_logf("no OpenCL device found (install pocl-opencl-icd)");
    return err;
  }
  if (err) return err;
  for (int i = 0; i < n; ++i) {
    char pn[256] = "", dn[256] = "";
    cl_device_type type = 0;
    cl_uint cus = 0;
    cl_ulong mem = 0;
    CL_CHECK(clGetPlatformInfo(refs[i].platform, CL_PLATFORM_NAME, sizeof pn, pn, NULL));
    CL_CHECK(clGetDeviceInfo(refs[i].device, CL_DEVICE_NAME, sizeof dn, dn, NULL));
    CL_CHECK(clGetDeviceInfo(refs[i].device, CL_DEVICE_TYPE, sizeof type, &type, NULL));
    CL_CHECK(clGetDeviceInfo(refs[i].device, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof cus, &cus,
                             NULL));
    CL_CHECK(clGetDeviceInfo(refs[i].device, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof mem, &mem, NULL));
    fprintf(f, "%d: %s / %s (%s, %u compute units, %llu MiB)\n", i, pn, dn,
            (type & CL_DEVICE_TYPE_CPU) ? "CPU" : (type & CL_DEVICE_TYPE_GPU) ? "GPU" : "other",
            cus, (unsigned long long)(mem >> 20));
  }
  return CL_SUCCESS;
fail:
  return err;
}

static cl_int resolve_kernel_dir(const char *want, char *out, size_t n) {
  const char *dir = want ? want : getenv("WL_KERNEL_DIR");
  if (!dir || !*dir) dir = WL_KERNEL_DIR;
  char buf[PATH_MAX];
  if (!realpath(dir, buf)) {
    wl_logf("kernel directory '%s' not found (set WL_KERNEL_DIR)", dir);
    return WL_ERR_KERNEL_DIR;
  }
  if (strchr(buf, ' ')) {
    wl_logf("kernel directory '%s' contains a space; PoCL's -I cannot "
                    "take it (move the checkout or set WL_KERNEL_DIR)", buf);
    return WL_ERR_KERNEL_DIR;
  }
  int k = snprintf(out, n, "%s", buf);
  return (k < 0 || (size_t)k >= n) ? WL_ERR_OPTIONS_TOO_LONG : CL_SUCCESS;
}

cl_int wl_cl_create(int index, const char *kernel_dir, wl_cl **out) {
  cl_int err = CL_SUCCESS;
  wl_dev_ref refs[64];
  int n = 0, pick = -1;
  wl_cl *cl = calloc(1, sizeof *cl);
  *out = NULL;
  if (!cl) return WL_ERR_NOMEM;
  if ((err = resolve_kernel_dir(kernel_dir, cl->kernel_dir, sizeof cl->kernel_dir))) goto fail;
  err = list_all(refs, 64, &n);
  if (err == WL_ERR_NO_DEVICE) {
    wl_logf("no OpenCL device found (install pocl-opencl-icd, then check "
                    "'waterlight devices')");
    goto fail;
  }
  if (err) goto fail;
  if (index < 0 && getenv("WATERLIGHT_DEVICE") && *getenv("WATERLIGHT_DEVICE")) {
    char *end = NULL;
    long v = strtol(getenv("WATERLIGHT_DEVICE"), &end, 10);
    if (*end || v < 0) {
      wl_logf("WATERLIGHT_DEVICE='%s': expected a device number",
              getenv("WATERLIGHT_DEVICE"));
      err = WL_ERR_ARGS;
      goto fail;
    }
    index = (int)v;
  }
  if (index >= 0) {
    if (index >= n) {
      wl_logf("device %d does not exist (%d found; see 'waterlight "
                      "devices')", index, n);
      err = WL_ERR_ARGS;
      goto fail;
    }
    pick = index;
  } else {
    for (int i = 0; i < n && pick < 0; ++i) {
      char pn[256] = "";
      cl_device_type type = 0;
      CL_CHECK(clGetPlatformInfo(refs[i].platform, CL_PLATFORM_NAME, sizeof pn, pn, NULL));
      CL_CHECK(clGetDeviceInfo(refs[i].device, CL_DEVICE_TYPE, sizeof type, &type, NULL));
      if (strstr(pn, "Portable Computing Language") && (type & CL_DEVICE_TYPE_CPU)) pick = i;
    }
    if (pick < 0) pick = 0;
  }
  cl->platform = refs[pick].platform;
  cl->device = refs[pick].device;
  CL_CHECK(clGetPlatformInfo(cl->platform, CL_PLATFORM_NAME, sizeof cl->platform_name,
                             cl->platform_name, NULL));
  CL_CHECK(clGetDeviceInfo(cl->device, CL_DEVICE_NAME, sizeof cl->device_name, cl->device_name,
                           NULL));
  CL_CHECK(clGetDeviceInfo(cl->device, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof cl->compute_units,
                           &cl->compute_units, NULL));
  CL_CHECK(clGetDeviceInfo(cl->device, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof cl->global_mem,
                           &cl->global_mem, NULL));
  {
    cl_context_properties props[] = {CL_CONTEXT_PLATFORM, (cl_context_properties)cl->platform,
                                      0};
    cl->ctx = clCreateContext(props, 1, &cl->device, NULL, NULL, &err);
    CL_CHECK(err);
    cl->queue = clCreateCommandQueue(cl->ctx, cl->device, 0, &err);
    CL_CHECK(err);
  }
  *out = cl;
  return CL_SUCCESS;
fail:
  wl_cl_destroy(cl);
  return err;
}

void wl_cl_destroy(wl_cl *cl) {
  if (!cl) return;
  for (int i = 0; i < cl->num_programs; ++i) {
    if (cl->programs[i].program) clReleaseProgram(cl->programs[i].program);
    free(cl->programs[i].options);
  }
  if (cl->queue) clReleaseCommandQueue(cl->queue);
  if (cl->ctx) clReleaseContext(cl->ctx);
  free(cl->build_log);
  free(cl);
}

static char *read_text(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  if (fseek(f, 0, SEEK_END) != 0) { fclose(f); return NULL; }
  long n = ftell(f);
  if (n < 0 || fseek(f, 0, SEEK_SET) != 0) { fclose(f); return NULL; }
  char *s = malloc((size_t)n + 1);
  if (s && fread(s, 1, (size_t)n, f) != (size_t)n) { free(s); s = NULL; }
  fclose(f);
  if (s) { s[n] = 0; if (len) *len = (size_t)n; }
  return s;
}

/* The program's build log for dev, malloc'd and NUL-terminated; NULL when empty or unreadable. */
static char *get_build_log(cl_program p, cl_device_id dev) {
  size_t n = 0;
  if (clGetProgramBuildInfo(p, dev, CL_PROGRAM_BUILD_LOG, 0, NULL, &n) != CL_SUCCESS || n < 2)
    return NULL;
  char *log = malloc(n + 1);
  if (!log) return NULL;
  if (clGetProgramBuildInfo(p, dev, CL_PROGRAM_BUILD_LOG, n, log, NULL) != CL_SUCCESS) {
    free(log);
    return NULL;
  }
  log[n] = 0;
  return log;
}

static int has_text(const char *s) {
  for (; s && *s; ++s)
    if (*s != ' ' && *s != '\n' && *s != '\r' && *s != '\t') return 1;
  return 0;
}

static void print_build_log(cl_program p, cl_device_id dev, const char *file, const char *opts,
                            const char *captured) {
  wl_logf("kernel build failed: %s\n  options: %s", file, opts);
  char *log = get_build_log(p, dev);
  if (!has_text(log) && has_text(captured)) {
    free(log);
    log = malloc(strlen(captured) + 1);
    if (log) strcpy(log, captured);
  }
  if (has_text(log)) wl_logf("--- build log ---\n%s\n--- end of build log ---", log);
  free(log);
}

/* Appends "== title (opts)\n" + text (+ a newline) to cl->build_log; text without anything
 * but white space is not recorded. */
static void build_log_append(wl_cl *cl, const char *title, const char *opts, const char *text) {
  if (!has_text(text)) return;
  size_t tl = strlen(text), add = strlen(title) + (opts ? strlen(opts) : 0) + tl + 16;
  char *b = realloc(cl->build_log, cl->build_log_len + add);
  if (!b) return; /* the log is a diagnostic; losing it on OOM is acceptable */
  cl->build_log = b;
  int k = snprintf(b + cl->build_log_len, add, "== %s%s%s%s\n%s%s", title, opts ? " (" : "",
                   opts ? opts : "", opts ? ")" : "", text,
                   tl && text[tl - 1] == '\n' ? "" : "\n");
  if (k > 0 && (size_t)k < add) cl->build_log_len += (size_t)k;
  else b[cl->build_log_len] = 0;
}

const char *wl_cl_build_log(const wl_cl *cl) {
  return cl && cl->build_log ? cl->build_log : "";
}

/* WL_DUMP_KERNELS=dir: dir/<name>.log gets text (when it has any); mode "w" or "a". */
static void dump_log(const char *name, const char *text, const char *mode) {
  const char *dir = getenv("WL_DUMP_KERNELS");
  char path[4096];
  if (!dir || !*dir || !has_text(text)) return;
  if (snprintf(path, sizeof path, "%s/%s.log", dir, name) >= (int)sizeof path) return;
  FILE *f = fopen(path, mode);
  if (f) { fputs(text, f); fclose(f); }
}

void wl_cl_capture_begin(wl_cl_capture *cap) {
  cap->saved_fd = -1;
  cap->tmp = tmpfile();
  if (!cap->tmp) return;
  fflush(stderr);
  cap->saved_fd = dup(STDERR_FILENO);
  if (cap->saved_fd < 0 || dup2(fileno(cap->tmp), STDERR_FILENO) < 0) {
    if (cap->saved_fd >= 0) close(cap->saved_fd);
    cap->saved_fd = -1;
  }
}

/* Restores stderr and returns what was written meanwhile (malloc'd, NUL-terminated; NULL when
 * nothing or on failure). */
static char *capture_stop(wl_cl_capture *cap) {
  char *text = NULL;
  if (cap->saved_fd >= 0) {
    fflush(stderr);
    dup2(cap->saved_fd, STDERR_FILENO);
    close(cap->saved_fd);
    cap->saved_fd = -1;
  }
  if (!cap->tmp) return NULL;
  long n = ftell(cap->tmp);
  if (n > 0 && fseek(cap->tmp, 0, SEEK_SET) == 0 && (text = malloc((size_t)n + 1))) {
    size_t got = fread(text, 1, (size_t)n, cap->tmp);
    text[got] = 0;
  }
  fclose(cap->tmp);
  cap->tmp = NULL;
  return text;
}

void wl_cl_capture_end(wl_cl *cl, wl_cl_capture *cap, const char *what, int failed) {
  char *text = capture_stop(cap);
  if (has_text(text)) {
    if (cl) build_log_append(cl, what, NULL, text);
    dump_log(what, text, "a"); /* one library, several bakes */
    if (failed) wl_logf("%s: compiler output:\n%s", what, text);
  }
  free(text);
}

static void dump_kernel(const char *dir, const char *file, const char *opts, const char *src) {
  char path[4096];
  if (snprintf(path, sizeof path, "%s/%s.options", dir, file) >= (int)sizeof path) return;
  FILE *f = fopen(path, "w");
  if (f) { fprintf(f, "%s\n", opts); fclose(f); }
  if (snprintf(path, sizeof path, "%s/%s", dir, file) >= (int)sizeof path) return;
  f = fopen(path, "w");
  if (f) { fputs(src, f); fclose(f); }
}

cl_int wl_cl_program(wl_cl *cl, const char *file, const char *options, cl_program *out) {
  cl_int err = CL_SUCCESS;
  cl_program p = NULL;
  char *src = NULL, *opts = NULL;
  char path[4200];
  if (!options) options = "";
  for (int i = 0; i < cl->num_programs; ++i)
    if (!strcmp(cl->programs[i].file, file) && !strcmp(cl->programs[i].options, options)) {
      *out = cl->programs[i].program;
      return CL_SUCCESS;
    }
  if (cl->num_programs >= WL_MAX_PROGRAMS || strlen(file) >= sizeof cl->programs[0].file)
    return WL_ERR_INTERNAL;
  if (snprintf(path, sizeof path, "%s/%s", cl->kernel_dir, file) >= (int)sizeof path)
    return WL_ERR_OPTIONS_TOO_LONG;
  src = read_text(path, NULL);
  if (!src) {
    wl_logf("%s: cannot read kernel source", path);
    return WL_ERR_IO;
  }
  size_t on = strlen(options) + strlen(cl->kernel_dir) + 64;
  opts = malloc(on);
  if (!opts) { free(src); return WL_ERR_NOMEM; }
  snprintf(opts, on, "-cl-std=CL1.2 -Werror -I%s %s", cl->kernel_dir, options);
  if (getenv("WL_DUMP_KERNELS") && *getenv("WL_DUMP_KERNELS"))
    dump_kernel(getenv("WL_DUMP_KERNELS"), file, opts, src);
  {
    const char *s = src;
    p = clCreateProgramWithSource(cl->ctx, 1, &s, NULL, &err);
    CL_CHECK(err);
  }
  double t0 = wl_now();
  {
    /* PoCL's clang writes "N warnings generated." to stderr itself: held back here, while the
       warnings themselves are in the build log (printed on failure, recorded otherwise) */
    wl_cl_capture cap;
    wl_cl_capture_begin(&cap);
    err = clBuildProgram(p, 1, &cl->device, opts, NULL, NULL);
    char *captured = capture_stop(&cap);
    if (err != CL_SUCCESS) {
      print_build_log(p, cl->device, path, opts, captured);
    } else {
      char *log = get_build_log(p, cl->device);
      build_log_append(cl, file, opts, log);
      dump_log(file, log, "w");
      free(log);
    }
    free(captured);
  }
  double dt = wl_now() - t0;
  CL_CHECK(err);
  cl->compile_s += dt;
  wl_program_entry *e = &cl->programs[cl->num_programs++];
  snprintf(e->file, sizeof e->file, "%s", file);
  e->options = malloc(strlen(options) + 1);
  if (e->options) strcpy(e->options, options);
  else { cl->num_programs--; err = WL_ERR_NOMEM; goto fail; }
  e->program = p;
  e->build_s = dt;
  free(src);
  free(opts);
  *out = p;
  return CL_SUCCESS;
fail:
  if (p) clReleaseProgram(p);
  free(src);
  free(opts);
  return err;
}

cl_int wl_cl_kernel(wl_cl *cl, cl_program p, const char *name, cl_kernel *out) {
  cl_int err = CL_SUCCESS;
  (void)cl;
  *out = clCreateKernel(p, name, &err);
  if (err != CL_SUCCESS) wl_logf("kernel '%s' not found", name);
  CL_CHECK(err);
  return CL_SUCCESS;
fail:
  return err;
}

size_t wl_cl_budget(const wl_cl *cl) {
  size_t dev = cl->global_mem > (cl_ulong)SIZE_MAX ? SIZE_MAX : (size_t)cl->global_mem;
  return cl->max_bytes && cl->max_bytes < dev ? cl->max_bytes : dev;
}

cl_int wl_cl_buffer(wl_cl *cl, cl_mem_flags flags, size_t bytes, const void *host,
                    cl_mem *out) {
  cl_int err = CL_SUCCESS;
  size_t n = bytes ? bytes : 16;
  if (host && bytes) flags |= CL_MEM_COPY_HOST_PTR;
  else host = NULL;
  size_t budget = wl_cl_budget(cl);
  if (n > budget || cl->device_bytes > budget - n) {
    wl_logf("device memory: %.1f MiB more would exceed the budget of %.1f "
                    "MiB (%.1f MiB in use; --max-memory)", (double)n / 1048576.0,
            (double)budget / 1048576.0, (double)cl->device_bytes / 1048576.0);
    *out = NULL;
    return WL_ERR_DEVICE_MEMORY;
  }
  *out = clCreateBuffer(cl->ctx, flags, n, (void *)host, &err);
  CL_CHECK(err);
  cl->device_bytes += n;
  if (cl->device_bytes > cl->device_bytes_peak) cl->device_bytes_peak = cl->device_bytes;
  return CL_SUCCESS;
fail:
  wl_logf("could not allocate %zu bytes of device memory", n);
  *out = NULL;
  return err;
}

void wl_cl_release(wl_cl *cl, cl_mem *buf, size_t bytes) {
  if (!buf || !*buf) return;
  clReleaseMemObject(*buf);
  *buf = NULL;
  size_t n = bytes ? bytes : 16;
  if (cl) cl->device_bytes = cl->device_bytes >= n ? cl->device_bytes - n : 0;
}

/* Sets n arguments from index first; with exact, first + n must be the kernel's count. */
static cl_int cl_args_va(cl_kernel k, int first, int n, int exact, va_list ap) {
  cl_int err = CL_SUCCESS;
  cl_uint want = 0;
  char name[128] = "?";
  CL_CHECK(clGetKernelInfo(k, CL_KERNEL_NUM_ARGS, sizeof want, &want, NULL));
  if (exact ? (cl_uint)(first + n) != want : (cl_uint)(first + n) > want) {
    clGetKernelInfo(k, CL_KERNEL_FUNCTION_NAME, sizeof name, name, NULL);
    wl_logf("kernel %s takes %u arguments, %d given", name, want,
            first + n);
    return CL_INVALID_KERNEL_ARGS;
  }
  for (int i = 0; i < n; ++i) {
    size_t sz = va_arg(ap, size_t);
    const void *ptr = va_arg(ap, const void *);
    cl_int e = clSetKernelArg(k, (cl_uint)(first + i), sz, ptr);
    if (e != CL_SUCCESS) {
      clGetKernelInfo(k, CL_KERNEL_FUNCTION_NAME, sizeof name, name, NULL);
      wl_logf("clSetKernelArg(%s, %d): %s", name, first + i,
              wl_cl_err_name(e));
      return e;
    }
  }
fail:
  return err;
}

cl_int wl_cl_args(cl_kernel k, int n, ...) {
  va_list ap;
  va_start(ap, n);
  cl_int err = cl_args_va(k, 0, n, 1, ap);
  va_end(ap);
  return err;
}

cl_int wl_cl_args_at(cl_kernel k, int first, int last, int n, ...) {
  va_list ap;
  va_start(ap, n);
  cl_int err = cl_args_va(k, first, n, last, ap);
  va_end(ap);
  return err;
}

cl_int wl_cl_run1d(wl_cl *cl, cl_kernel k, size_t n, size_t local) {
  cl_int err = CL_SUCCESS;
  if (n == 0) return CL_SUCCESS;
  size_t global = (n + local - 1) / local * local;
  CL_CHECK(clEnqueueNDRangeKernel(cl->queue, k, 1, NULL, &global, &local, 0, NULL, NULL));
  return CL_SUCCESS;
fail:
  return err;
}
