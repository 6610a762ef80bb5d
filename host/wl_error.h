/* wl_error.h: application error codes. Host functions return cl_int: CL_SUCCESS (0), OpenCL
 * codes (negative) passed through, clFFT codes (>= 4096) passed through, and these (>= 8192).
 * wl_cl_err_name() (cl_util.c) names all of them from one list. */
#ifndef WL_ERROR_H
#define WL_ERROR_H
#define WL_ERR_SCENE 8192         /* bad scene file or override (exit 2) */
#define WL_ERR_ARGS 8193          /* bad command line (exit 2) */
#define WL_ERR_IO 8194            /* file read/write failed (exit 1) */
#define WL_ERR_NO_DEVICE 8195     /* no OpenCL platform/device (exit 1) */
#define WL_ERR_NOMEM 8196         /* host allocation failed (exit 1) */
#define WL_ERR_OPTIONS_TOO_LONG 8197
#define WL_ERR_KERNEL_DIR 8198    /* kernels directory missing or has spaces */
#define WL_ERR_INTERRUPTED 8199   /* SIGINT (exit 130) */
#define WL_ERR_INTERNAL 8200
#define WL_ERR_DEVICE_MEMORY 8201 /* over the device memory budget (--max-memory) (exit 1) */
#endif
