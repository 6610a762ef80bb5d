/* kernel_run.h: small helpers for tests that run one test kernel over arrays. */
#ifndef WL_KERNEL_RUN_H
#define WL_KERNEL_RUN_H
#include "cl_fixture.h"
#include "pathtrace.h"
#include "scene.h"

/* Builds kernels/<file> with every material and light feature on and returns kernel name. */
cl_kernel wl_test_kernel(wl_cl *cl, const char *file, const char *name);
/* Device buffer of bytes, copied from host when host != NULL; fails the test on error. */
cl_mem wl_test_buffer(wl_cl *cl, size_t bytes, const void *host);
void wl_test_read(wl_cl *cl, cl_mem b, size_t bytes, void *host);
void wl_test_run(wl_cl *cl, cl_kernel k, size_t n);

/* n samples of material m (normal +z, outgoing wo) through bsdf_test.cl's t_bsdf_sample:
 * wi = (direction, pdf; pdf -1 when the sample failed), wt = (weight, lobe bits),
 * ev = bsdf_eval at the sampled direction (f|cos|, pdf). Arrays of n, caller-owned. */
typedef struct {
  cl_float4 *wi, *wt, *ev;
} wl_test_samples;
void wl_test_bsdf_sample(wl_cl *cl, const wl_material *m, const float wo[3], int importance,
                         cl_uint n, cl_uint seed, wl_test_samples *s);

/* Loads a scene from JSON (sets: overrides) and renders it quietly; fails the test on any
 * error. Returns the w*h*3 linear RGB image (free it) and fills *sc (wl_scene_free it). */
float *wl_test_render_json(wl_cl *cl, const char *json, const char *const *sets, int nsets,
                           wl_scene *sc, wl_render_stats *st);
/* The same for the scene file path (relative paths against the current directory), with the
 * stopping limits lim (NULL: none). */
float *wl_test_render_file(wl_cl *cl, const char *path, const char *const *sets, int nsets,
                           const wl_render_limits *lim, wl_scene *sc, wl_render_stats *st);
/* Mean and standard error of channel c over npix pixels (taken as independent). */
void wl_test_image_mean(const float *rgb, size_t npix, int c, double *mean, double *se);

/* Runs the one-item layout probe `kernel` of kernels/<file>, which writes (count, entries...)
 * of a layout list, and asserts every entry equals host[0..n) (the host's sizeof/offsetof). */
void wl_test_layout_probe(wl_cl *cl, const char *file, const char *kernel, const wl_u32 *host,
                          size_t n);

/* Chi-square critical value for k degrees of freedom at upper-tail probability given by the
 * standard normal quantile z (Wilson-Hilferty). */
double wl_test_chi2_crit(int k, double z);
/* Pearson chi-square of observed vs expected counts, merging bins with expected < 5 into one;
 * writes the degrees of freedom. */
double wl_test_chi2(const double *obs, const double *expct, int n, int *dof);
/* A growing string for scene JSON built in code: sb_new() (free .s), sb_printf appends;
 * sb_sphere appends a "triangles" shape: an octahedron subdivided into 4^level triangles per
 * face, vertices on the sphere of radius r, each triangle with its own 3 vertices (flat
 * normals); extra: more keys (e.g. a medium interface) or ""; inward flips the winding. */
typedef struct {
  char *s;
  size_t n, cap;
} sbuf;
sbuf sb_new(void);
void sb_printf(sbuf *b, const char *fmt, ...);
void sb_sphere(sbuf *b, const char *mat, const char *extra, double r, int level, int inward);

/* The bit casts between float and uint32_t that photon records use (the direction's packing
 * is wl_photon_pack_dir of host/kdtree.h). */
float wl_test_u2f(uint32_t u);
uint32_t wl_test_f2u(float f);

#endif
