/* gltf_check.h: what the two files of the glTF check share (gltf_check.c: the container,
 * URIs, buffers, views, accessors, meshes; gltf_check_refs.c: nodes, scenes, cameras,
 * materials, textures, images, skins, animations, lights). Not part of any API. */
#ifndef WL_GLTF_CHECK_H
#define WL_GLTF_CHECK_H
#include <limits.h>
#include <stddef.h>

#include "gltf_internal.h"

#define GC_MAX_BUFFER (1u << 30) /* bytes of one buffer */
#define GC_MAX_ITEMS (1 << 20)   /* entries of one top-level array */
#define GC_MAX_DEPTH 64          /* node hierarchy, as mesh_import.c */

typedef struct {
  const cJSON *j;
  char dir[WL_PATH_MAX], real_dir[PATH_MAX];
  const unsigned char *bin; /* the .glb's BIN chunk, or NULL */
  size_t bin_len;
  unsigned char **buf; /* each buffer's bytes (the BIN chunk aliased, not owned) */
  size_t *buf_len;
  int *buf_owned;
  size_t nbuf;
  char *why;
  size_t n;
} gc_ctx;

typedef struct {
  int comp;  /* componentType */
  int ncomp; /* components per element */
  int csize; /* bytes per component */
  double count;
  double elem; /* bytes of one element (matrix columns padded to 4 bytes) */
  long view;   /* -1: no buffer view (zeros) */
  double offset, stride;
  const char *type;
} gc_accessor;

/* Each returns 0, or 1 with "<glTF field>: <reason>" in g->why. */
int gc_fail(gc_ctx *g, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
const cJSON *gc_get(const cJSON *o, const char *key);
/* Entries of the top-level array name (0 when absent). */
int gc_count(const gc_ctx *g, const char *name);
/* o[key] as an integer in [lo, hi]; absent: def, or an error when def < lo (required). */
int gc_int(gc_ctx *g, const cJSON *o, const char *at, const char *key, double lo, double hi,
           double def, double *out);
/* o[key] as an index of the top-level array name; *out = -1 when absent and optional. */
int gc_ref(gc_ctx *g, const cJSON *o, const char *at, const char *key, const char *name,
           int required, long *out);
/* o[key], when present, as n finite numbers. */
int gc_numbers(gc_ctx *g, const cJSON *o, const char *at, const char *key, int n);
/* A relative URI resolving inside the glTF file's directory; full receives the path. */
int gc_uri_path(gc_ctx *g, const char *uri, const char *at, char *full, size_t fn);
/* A base64 data: URI of one of types; out (may be NULL) receives the bytes (malloc'd). */
int gc_data_uri(gc_ctx *g, const char *uri, const char *at, const char *const *types,
                unsigned char **out, size_t *len);
/* Accessor idx, checked against its buffer view. */
int gc_accessor_get(gc_ctx *g, long idx, gc_accessor *out);

/* gltf_check_refs.c, in the order sc_gltf_check runs them */
int gc_nodes(gc_ctx *g);
int gc_cameras(gc_ctx *g);
int gc_materials(gc_ctx *g);
int gc_images(gc_ctx *g);
int gc_skins_animations(gc_ctx *g);
int gc_lights(gc_ctx *g);

#endif
