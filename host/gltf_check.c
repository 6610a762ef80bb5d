/* gltf_check.c: a glTF 2.0 file checked with cJSON before Assimp sees it.
 *
 * Assimp 5.2's glTF reader trusts the file: it follows node children without a cycle check
 * (unbounded recursion), reads accessors without comparing them with their buffers, and
 * opens any buffer URI it is given (absolute paths and ".." included). So the loader reads
 * the JSON itself first and refuses, with one line "<glTF field>: <reason>", a file whose
 *   - .glb container is unsound: magic "glTF", version 2, the header's length equal to the
 *     file's, a JSON chunk first, an optional BIN chunk second, every chunk inside the file;
 *   - buffers or images name a URI other than a data: URI (base64, of the types glTF
 *     allows) or a relative path without "..", a scheme or a backslash that resolves, links
 *     followed, to a regular file inside the glTF file's directory; or a buffer holds fewer
 *     bytes than its byteLength;
 *   - cross-references are not indices of the arrays they name (accessors, buffer views,
 *     buffers, meshes, materials, nodes, cameras, skins, textures, images, samplers, lights);
 *   - node graph is not a forest (a node with two parents, a cycle, a scene root that is
 *     someone's child) or is deeper than 64 levels;
 *   - accessors do not fit their buffer views (byteOffset + stride (count - 1) + element
 *     size, in 64 bits), or their views do not fit their buffers, or types do not fit the
 *     attribute (POSITION: float VEC3, indices: unsigned SCALAR, ...), or attribute counts
 *     differ within a primitive, or an index value is >= the primitive's vertex count;
 *   - uses sparse accessors or a required extension the loader does not know.
 * The whole file is read into memory (buffers too: the index values are checked); each
 * buffer is limited to GC_MAX_BUFFER bytes.
 */
#define _XOPEN_SOURCE 700 /* realpath */
#include "gltf_check.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#define GC_GLB_JSON 0x4E4F534Au
#define GC_GLB_BIN 0x004E4942u

int gc_fail(gc_ctx *g, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(g->why, g->n, fmt, ap);
  va_end(ap);
  return 1;
}

const cJSON *gc_get(const cJSON *o, const char *key) {
  return cJSON_IsObject(o) ? cJSON_GetObjectItemCaseSensitive(o, key) : NULL;
}

/* Entries of the top-level array name (0 when absent; gc_arrays checked the type). */
int gc_count(const gc_ctx *g, const char *name) {
  const cJSON *a = gc_get(g->j, name);
  return cJSON_IsArray(a) ? cJSON_GetArraySize(a) : 0;
}

/* o[key] as an integer in [lo, hi]; absent: def, or an error when def < lo (required). */
int gc_int(gc_ctx *g, const cJSON *o, const char *at, const char *key, double lo,
                  double hi, double def, double *out) {
  const cJSON *v = gc_get(o, key);
  if (!v) {
    if (def < lo) return gc_fail(g, "%s.%s: missing", at, key);
    *out = def;
    return 0;
  }
  double d = cJSON_IsNumber(v) ? v->valuedouble : NAN;
  if (!(d >= lo && d <= hi && d == floor(d)))
    return gc_fail(g, "%s.%s: expected an integer in [%.0f,%.0f]", at, key, lo, hi);
  *out = d;
  return 0;
}

/* o[key] as an index of the top-level array name; *out = -1 when absent and optional. */
int gc_ref(gc_ctx *g, const cJSON *o, const char *at, const char *key, const char *name,
                  int required, long *out) {
  const cJSON *v = gc_get(o, key);
  *out = -1;
  if (!v) return required ? gc_fail(g, "%s.%s: missing", at, key) : 0;
  int cnt = gc_count(g, name);
  double d = cJSON_IsNumber(v) ? v->valuedouble : NAN;
  if (!(d >= 0 && d < cnt && d == floor(d))) {
    char val[32] = "not a number";
    if (cJSON_IsNumber(v)) snprintf(val, sizeof val, "%.17g", d);
    return gc_fail(g, "%s.%s: %s is not an index of %s (%d entries)", at, key, val, name, cnt);
  }
  *out = (long)d;
  return 0;
}

/* o[key], when present, as n finite numbers. */
int gc_numbers(gc_ctx *g, const cJSON *o, const char *at, const char *key, int n) {
  const cJSON *v = gc_get(o, key);
  if (!v) return 0;
  int ok = cJSON_IsArray(v) && cJSON_GetArraySize(v) == n;
  for (const cJSON *e = ok ? v->child : NULL; e; e = e->next)
    ok = ok && cJSON_IsNumber(e) && isfinite(e->valuedouble);
  return ok ? 0 : gc_fail(g, "%s.%s: expected %d finite numbers", at, key, n);
}

/* Every top-level array the format defines is an array of objects, not too long. */
static int gc_arrays(gc_ctx *g) {
  static const char *const names[] = {"accessors", "animations", "buffers", "bufferViews",
                                      "cameras",   "images",     "materials", "meshes",
                                      "nodes",     "samplers",   "scenes",  "skins",
                                      "textures",  NULL};
  for (int i = 0; names[i]; ++i) {
    const cJSON *a = gc_get(g->j, names[i]);
    if (!a) continue;
    if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) > GC_MAX_ITEMS)
      return gc_fail(g, "%s: expected an array of at most %d objects", names[i], GC_MAX_ITEMS);
    int k = 0;
    for (const cJSON *e = a->child; e; e = e->next, ++k)
      if (!cJSON_IsObject(e)) return gc_fail(g, "%s[%d]: expected an object", names[i], k);
  }
  return 0;
}

static int gc_required_extensions(gc_ctx *g) {
  static const char *const known[] = {
      "KHR_lights_punctual",         "KHR_materials_transmission",
      "KHR_materials_ior",           "KHR_materials_emissive_strength",
      "KHR_materials_volume",        "KHR_materials_specular",
      "KHR_materials_clearcoat",     "KHR_materials_sheen",
      "KHR_materials_unlit",         "KHR_texture_transform",
      NULL};
  const cJSON *a = gc_get(g->j, "extensionsRequired");
  if (!a) return 0;
  if (!cJSON_IsArray(a)) return gc_fail(g, "extensionsRequired: expected an array of names");
  int k = 0;
  for (const cJSON *e = a->child; e; e = e->next, ++k) {
    if (!cJSON_IsString(e)) return gc_fail(g, "extensionsRequired[%d]: expected a name", k);
    int i = 0;
    while (known[i] && strcmp(known[i], e->valuestring)) ++i;
    if (!known[i])
      return gc_fail(g, "extensionsRequired[%d]: '%.60s' is not supported", k, e->valuestring);
  }
  return 0;
}

/* ------------------------------------------------------------------ files and URIs */

/* The whole file, at most limit bytes. 0, or 1 with the reason. */
static int gc_read(gc_ctx *g, const char *path, const char *at, size_t limit,
                   unsigned char **out, size_t *len) {
  FILE *f = fopen(path, "rb");
  struct stat st;
  if (!f) return gc_fail(g, "%s: cannot open '%s': %s", at, path, strerror(errno));
  if (fstat(fileno(f), &st) || !S_ISREG(st.st_mode)) {
    fclose(f);
    return gc_fail(g, "%s: '%s' is not a regular file", at, path);
  }
  if ((unsigned long long)st.st_size > limit) {
    fclose(f);
    return gc_fail(g, "%s: '%s' is larger than %zu bytes", at, path, limit);
  }
  size_t n = (size_t)st.st_size;
  unsigned char *b = malloc(n + 1);
  if (!b || fread(b, 1, n, f) != n) {
    free(b);
    fclose(f);
    return gc_fail(g, "%s: cannot read '%s'", at, path);
  }
  fclose(f);
  b[n] = 0;
  *out = b, *len = n;
  return 0;
}

/* A relative URI: no scheme, no absolute path, no "..", no backslash, and, links
 * followed, a regular file inside the glTF file's directory. full receives the path. */
int gc_uri_path(gc_ctx *g, const char *uri, const char *at, char *full, size_t fn) {
  size_t colon = strcspn(uri, ":/?#");
  if (!uri[0]) return gc_fail(g, "%s: empty URI", at);
  if (uri[colon] == ':')
    return gc_fail(g, "%s: URI '%.80s' has a scheme; only data: URIs and relative paths are "
                   "allowed", at, uri);
  if (uri[0] == '/') return gc_fail(g, "%s: absolute path '%.80s' refused", at, uri);
  if (strchr(uri, '\\')) return gc_fail(g, "%s: backslash in URI '%.80s' refused", at, uri);
  for (const char *s = uri; *s;) { /* each segment */
    size_t l = strcspn(s, "/");
    if (l == 2 && s[0] == '.' && s[1] == '.')
      return gc_fail(g, "%s: '..' in URI '%.80s' refused (files must lie in the glTF file's "
                     "directory)", at, uri);
    s += l + (s[l] == '/');
  }
  int k = snprintf(full, fn, "%s/%s", g->dir, uri);
  if (k < 0 || (size_t)k >= fn) return gc_fail(g, "%s: URI too long", at);
  char real[PATH_MAX];
  if (!realpath(full, real))
    return gc_fail(g, "%s: cannot open '%.200s': %s", at, full, strerror(errno));
  size_t dl = strlen(g->real_dir);
  int inside = !strncmp(real, g->real_dir, dl) &&
               (real[dl] == '/' || (dl == 1 && g->real_dir[0] == '/'));
  if (!inside)
    return gc_fail(g, "%s: '%.80s' resolves to '%.160s', outside the glTF file's directory",
                   at, uri, real);
  return 0;
}

static int gc_b64(int ch) {
  if (ch >= 'A' && ch <= 'Z') return ch - 'A';
  if (ch >= 'a' && ch <= 'z') return ch - 'a' + 26;
  if (ch >= '0' && ch <= '9') return ch - '0' + 52;
  return ch == '+' ? 62 : ch == '/' ? 63 : -1;
}

/* A data: URI "data:<type>;base64,<payload>" with type one of types (NULL-terminated);
 * out (may be NULL) receives the decoded bytes. */
int gc_data_uri(gc_ctx *g, const char *uri, const char *at, const char *const *types,
                       unsigned char **out, size_t *len) {
  const char *semi = strchr(uri, ';'), *comma = strchr(uri, ',');
  if (!semi || !comma || comma < semi || strncmp(semi, ";base64,", 8))
    return gc_fail(g, "%s: bad data URI: expected data:<type>;base64,<data>", at);
  size_t tl = (size_t)(semi - uri) - 5;
  int i = 0;
  while (types[i] && (strlen(types[i]) != tl || strncmp(uri + 5, types[i], tl))) ++i;
  if (!types[i])
    return gc_fail(g, "%s: bad data URI: type '%.*s' is not %s", at, (int)(tl < 40 ? tl : 40),
                   uri + 5, types[1] ? "one glTF allows here" : types[0]);
  const char *p = comma + 1;
  size_t pl = strlen(p), pad = 0;
  if (pl % 4) return gc_fail(g, "%s: bad data URI: base64 length %zu is not a multiple of 4", at, pl);
  while (pad < 2 && pl > pad && p[pl - 1 - pad] == '=') ++pad;
  for (size_t k = 0; k < pl - pad; ++k)
    if (gc_b64((unsigned char)p[k]) < 0)
      return gc_fail(g, "%s: bad data URI: character %zu is not base64", at, k);
  size_t n = pl / 4 * 3 - pad;
  if (n > GC_MAX_BUFFER) return gc_fail(g, "%s: data URI larger than %u bytes", at, GC_MAX_BUFFER);
  if (!out) return 0;
  unsigned char *b = malloc(n + 1);
  if (!b) return gc_fail(g, "%s: out of memory", at);
  size_t o = 0;
  for (size_t k = 0; k < pl; k += 4) {
    uint32_t v = 0;
    for (int q = 0; q < 4; ++q) v = v << 6 | (uint32_t)(p[k + q] == '=' ? 0 : gc_b64((unsigned char)p[k + q]));
    for (int q = 0; q < 3 && o < n; ++q) b[o++] = (unsigned char)(v >> (16 - 8 * q));
  }
  *out = b, *len = n;
  return 0;
}

/* ------------------------------------------------------------------ buffers and views */

static int gc_buffers(gc_ctx *g) {
  static const char *const types[] = {"application/octet-stream", "application/gltf-buffer",
                                      NULL};
  const cJSON *a = gc_get(g->j, "buffers");
  size_t n = (size_t)gc_count(g, "buffers");
  g->buf = calloc(n + 1, sizeof *g->buf);
  g->buf_len = calloc(n + 1, sizeof *g->buf_len);
  g->buf_owned = calloc(n + 1, sizeof *g->buf_owned);
  if (!g->buf || !g->buf_len || !g->buf_owned) return gc_fail(g, "buffers: out of memory");
  size_t i = 0;
  for (const cJSON *b = a ? a->child : NULL; b; b = b->next, ++i) {
    char at[48], full[2 * WL_PATH_MAX + 2];
    g->nbuf = i + 1; /* freed by sc_gltf_check, also after a failure below */
    snprintf(at, sizeof at, "buffers[%zu]", i);
    double bl;
    if (gc_int(g, b, at, "byteLength", 1, GC_MAX_BUFFER, -1, &bl)) return 1;
    const cJSON *uri = gc_get(b, "uri");
    snprintf(at, sizeof at, "buffers[%zu].uri", i);
    if (uri && !cJSON_IsString(uri)) return gc_fail(g, "%s: expected a string", at);
    if (!uri) { /* the .glb's BIN chunk */
      if (i != 0 || !g->bin)
        return gc_fail(g, "buffers[%zu]: no uri, and %s", i,
                       g->bin ? "only buffer 0 is the .glb's BIN chunk" : "the file has no BIN chunk");
      g->buf[i] = (unsigned char *)g->bin, g->buf_len[i] = g->bin_len;
    } else if (!strncmp(uri->valuestring, "data:", 5)) {
      if (gc_data_uri(g, uri->valuestring, at, types, &g->buf[i], &g->buf_len[i])) return 1;
      g->buf_owned[i] = 1;
    } else {
      if (gc_uri_path(g, uri->valuestring, at, full, sizeof full)) return 1;
      if (gc_read(g, full, at, GC_MAX_BUFFER, &g->buf[i], &g->buf_len[i])) return 1;
      g->buf_owned[i] = 1;
    }
    if (g->buf_len[i] < (size_t)bl)
      return gc_fail(g, "buffers[%zu].byteLength: %.0f, but the data holds %zu bytes", i, bl,
                     g->buf_len[i]);
    g->buf_len[i] = (size_t)bl; /* what the file declares is all that may be read */
  }
  return 0;
}

static int gc_views(gc_ctx *g) {
  const cJSON *a = gc_get(g->j, "bufferViews");
  size_t i = 0;
  for (const cJSON *v = a ? a->child : NULL; v; v = v->next, ++i) {
    char at[48];
    snprintf(at, sizeof at, "bufferViews[%zu]", i);
    long b;
    double off, len, stride;
    if (gc_ref(g, v, at, "buffer", "buffers", 1, &b) ||
        gc_int(g, v, at, "byteOffset", 0, GC_MAX_BUFFER, 0, &off) ||
        gc_int(g, v, at, "byteLength", 1, GC_MAX_BUFFER, -1, &len) ||
        gc_int(g, v, at, "byteStride", 4, 252, 4, &stride))
      return 1;
    if (fmod(stride, 4) != 0) return gc_fail(g, "%s.byteStride: %.0f is not a multiple of 4", at, stride);
    if (off + len > (double)g->buf_len[b])
      return gc_fail(g, "%s: bytes [%.0f, %.0f) lie past the end of buffers[%ld] (%zu bytes)",
                     at, off, off + len, b, g->buf_len[b]);
  }
  return 0;
}

int gc_accessor_get(gc_ctx *g, long idx, gc_accessor *out) {
  static const char *const types[] = {"SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4", NULL};
  static const int ncomp[] = {1, 2, 3, 4, 4, 9, 16}, rows[] = {1, 2, 3, 4, 2, 3, 4};
  const cJSON *a = cJSON_GetArrayItem(gc_get(g->j, "accessors"), (int)idx);
  char at[48];
  snprintf(at, sizeof at, "accessors[%ld]", idx);
  double ct;
  if (gc_int(g, a, at, "componentType", 5120, 5126, -1, &ct)) return 1;
  static const int sizes[] = {1, 1, 2, 2, 0, 4, 4}; /* 5120..5126; 5124 (int) is not glTF */
  int cs = sizes[(int)ct - 5120];
  if (!cs) return gc_fail(g, "%s.componentType: 5124 is not a glTF component type", at);
  const cJSON *t = gc_get(a, "type");
  int ti = 0;
  while (cJSON_IsString(t) && types[ti] && strcmp(types[ti], t->valuestring)) ++ti;
  if (!cJSON_IsString(t) || !types[ti])
    return gc_fail(g, "%s.type: expected SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4", at);
  if (gc_get(a, "sparse")) return gc_fail(g, "%s.sparse: sparse accessors are not supported", at);
  memset(out, 0, sizeof *out);
  out->comp = (int)ct, out->ncomp = ncomp[ti], out->csize = cs, out->type = types[ti];
  int cols = ti >= 4 ? rows[ti] : 1, col_bytes = rows[ti] * cs;
  if (ti >= 4) col_bytes = (col_bytes + 3) / 4 * 4;
  out->elem = (double)cols * col_bytes;
  if (gc_int(g, a, at, "count", 1, 4294967295.0, -1, &out->count) ||
      gc_int(g, a, at, "byteOffset", 0, GC_MAX_BUFFER, 0, &out->offset) ||
      gc_ref(g, a, at, "bufferView", "bufferViews", 0, &out->view))
    return 1;
  if (fmod(out->offset, cs) != 0)
    return gc_fail(g, "%s.byteOffset: %.0f is not a multiple of the component size %d", at,
                   out->offset, cs);
  if (out->view < 0) {
    if (out->offset > 0) return gc_fail(g, "%s.byteOffset: given without a bufferView", at);
    if (out->count * out->elem > GC_MAX_BUFFER)
      return gc_fail(g, "%s: %.0f zero elements are more than %u bytes", at, out->count, GC_MAX_BUFFER);
    return 0;
  }
  const cJSON *v = cJSON_GetArrayItem(gc_get(g->j, "bufferViews"), (int)out->view);
  double vlen = cJSON_GetObjectItemCaseSensitive(v, "byteLength")->valuedouble;
  const cJSON *st = gc_get(v, "byteStride");
  out->stride = st ? st->valuedouble : out->elem;
  if (out->stride < out->elem)
    return gc_fail(g, "%s: bufferViews[%ld].byteStride %.0f is less than the element size %.0f",
                   at, out->view, out->stride, out->elem);
  double need = out->offset + out->stride * (out->count - 1) + out->elem; /* exact: < 2^53 */
  if (need > vlen)
    return gc_fail(g, "%s: %.0f %s elements of %.0f bytes (stride %.0f) from byte %.0f need %.0f "
                   "bytes, past the end of bufferViews[%ld] (%.0f bytes)", at, out->count,
                   out->type, out->elem, out->stride, out->offset, need, out->view, vlen);
  return 0;
}

static int gc_accessors(gc_ctx *g) {
  gc_accessor acc;
  for (long i = 0, n = gc_count(g, "accessors"); i < n; ++i)
    if (gc_accessor_get(g, i, &acc)) return 1;
  return 0;
}

/* ------------------------------------------------------------------ meshes */

/* Component types allowed for an attribute: float, and normalized unsigned byte/short. */
static int gc_attr_ok(const char *name, const gc_accessor *a, const cJSON *acc) {
  int norm = cJSON_IsTrue(gc_get(acc, "normalized"));
  int fl = a->comp == 5126, un = norm && (a->comp == 5121 || a->comp == 5123);
  if (!strcmp(name, "POSITION") || !strcmp(name, "NORMAL")) return fl && a->ncomp == 3 && !strcmp(a->type, "VEC3");
  if (!strcmp(name, "TANGENT")) return fl && !strcmp(a->type, "VEC4");
  if (!strncmp(name, "TEXCOORD_", 9)) return (fl || un) && !strcmp(a->type, "VEC2");
  if (!strncmp(name, "COLOR_", 6))
    return (fl || un) && (!strcmp(a->type, "VEC3") || !strcmp(a->type, "VEC4"));
  if (!strncmp(name, "JOINTS_", 7)) return (a->comp == 5121 || a->comp == 5123) && !strcmp(a->type, "VEC4");
  if (!strncmp(name, "WEIGHTS_", 8)) return (fl || un) && !strcmp(a->type, "VEC4");
  return 1; /* application-specific "_NAME" attributes: Assimp ignores them */
}

/* The attributes object attrs (of a primitive or a morph target): accessor indices of the
 * right types, all of count *count (set by the first when *count < 0). */
static int gc_attributes(gc_ctx *g, const cJSON *attrs, const char *at, double *count) {
  if (!cJSON_IsObject(attrs)) return gc_fail(g, "%s: expected an object", at);
  for (const cJSON *e = attrs->child; e; e = e->next) {
    long ai;
    gc_accessor a;
    if (gc_ref(g, attrs, at, e->string, "accessors", 1, &ai) || gc_accessor_get(g, ai, &a)) return 1;
    if (!gc_attr_ok(e->string, &a, cJSON_GetArrayItem(gc_get(g->j, "accessors"), (int)ai)))
      return gc_fail(g, "%s.%s: accessors[%ld] (%s of component type %d) is not a valid %s", at,
                     e->string, ai, a.type, a.comp, e->string);
    if (*count < 0) *count = a.count;
    if (a.count != *count)
      return gc_fail(g, "%s.%s: accessors[%ld] has %.0f elements, the other attributes %.0f",
                     at, e->string, ai, a.count, *count);
  }
  return 0;
}

/* Index value k of accessor a (view present). */
static uint32_t gc_index_value(const gc_ctx *g, const gc_accessor *a, double k) {
  const cJSON *v = cJSON_GetArrayItem(gc_get(g->j, "bufferViews"), (int)a->view);
  long b = (long)gc_get(v, "buffer")->valuedouble;
  const cJSON *vo = gc_get(v, "byteOffset");
  size_t at = (size_t)((vo ? vo->valuedouble : 0) + a->offset + k * a->csize);
  const unsigned char *p = g->buf[b] + at;
  if (a->csize == 1) return p[0];
  if (a->csize == 2) return (uint32_t)p[0] | (uint32_t)p[1] << 8;
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static int gc_primitive(gc_ctx *g, const cJSON *pr, const char *at) {
  char q[96];
  double verts = -1, mode;
  long mat, ii;
  if (!cJSON_IsObject(pr)) return gc_fail(g, "%s: expected an object", at);
  snprintf(q, sizeof q, "%s.attributes", at);
  if (gc_attributes(g, gc_get(pr, "attributes"), q, &verts)) return 1;
  if (!gc_get(gc_get(pr, "attributes"), "POSITION"))
    return gc_fail(g, "%s.attributes: no POSITION", at);
  if (gc_int(g, pr, at, "mode", 0, 6, 4, &mode) || gc_ref(g, pr, at, "material", "materials", 0, &mat) ||
      gc_ref(g, pr, at, "indices", "accessors", 0, &ii))
    return 1;
  const cJSON *targets = gc_get(pr, "targets");
  if (targets && !cJSON_IsArray(targets)) return gc_fail(g, "%s.targets: expected an array", at);
  int t = 0;
  for (const cJSON *e = targets ? targets->child : NULL; e; e = e->next, ++t) {
    snprintf(q, sizeof q, "%s.targets[%d]", at, t);
    double tc = verts;
    if (gc_attributes(g, e, q, &tc)) return 1;
  }
  double n = verts;
  if (ii >= 0) {
    gc_accessor a;
    if (gc_accessor_get(g, ii, &a)) return 1;
    if (strcmp(a.type, "SCALAR") || (a.comp != 5121 && a.comp != 5123 && a.comp != 5125))
      return gc_fail(g, "%s.indices: accessors[%ld] is not SCALAR unsigned byte, short or int", at, ii);
    if (a.view < 0) return gc_fail(g, "%s.indices: accessors[%ld] has no bufferView", at, ii);
    if (a.stride != a.csize)
      return gc_fail(g, "%s.indices: accessors[%ld]'s bufferView has a byteStride", at, ii);
    for (double k = 0; k < a.count; ++k) {
      uint32_t v = gc_index_value(g, &a, k);
      if (v >= verts)
        return gc_fail(g, "%s.indices: accessors[%ld] element %.0f is %u, out of range (%.0f "
                       "vertices)", at, ii, k, v, verts);
    }
    n = a.count;
  }
  if (mode == 4 && fmod(n, 3) != 0)
    return gc_fail(g, "%s: %.0f %s for triangles, not a multiple of 3", at, n,
                   ii >= 0 ? "indices" : "vertices");
  return 0;
}

static int gc_meshes(gc_ctx *g) {
  const cJSON *a = gc_get(g->j, "meshes");
  size_t i = 0;
  for (const cJSON *m = a ? a->child : NULL; m; m = m->next, ++i) {
    const cJSON *prims = gc_get(m, "primitives");
    if (!cJSON_IsArray(prims) || !prims->child)
      return gc_fail(g, "meshes[%zu].primitives: expected an array of at least 1 object", i);
    int k = 0;
    for (const cJSON *pr = prims->child; pr; pr = pr->next, ++k) {
      char at[64];
      snprintf(at, sizeof at, "meshes[%zu].primitives[%d]", i, k);
      if (gc_primitive(g, pr, at)) return 1;
    }
  }
  return 0;
}

/* ------------------------------------------------------------------ the file */

static uint32_t gc_u32(const unsigned char *p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* The JSON text of a .glb in bytes[0..len), and its BIN chunk. */
static int gc_glb(gc_ctx *g, const unsigned char *b, size_t len, const char **json, size_t *jl) {
  if (len < 12) return gc_fail(g, ".glb header: truncated (%zu bytes, the header is 12)", len);
  if (gc_u32(b + 4) != 2) return gc_fail(g, ".glb header: version %u, not 2", gc_u32(b + 4));
  if (gc_u32(b + 8) != len)
    return gc_fail(g, ".glb header: length %u, but the file has %zu bytes%s", gc_u32(b + 8), len,
                   gc_u32(b + 8) > len ? " (truncated)" : "");
  size_t at = 12;
  for (int k = 0; at < len; ++k) {
    if (len - at < 8) return gc_fail(g, ".glb chunk %d: truncated header at byte %zu", k, at);
    uint32_t cl = gc_u32(b + at), ct = gc_u32(b + at + 4);
    if (cl > len - at - 8)
      return gc_fail(g, ".glb chunk %d: length %u at byte %zu runs past the end of the file", k, cl, at);
    if (k == 0 && ct != GC_GLB_JSON) return gc_fail(g, ".glb chunk 0: not the JSON chunk");
    if (k == 0) *json = (const char *)b + at + 8, *jl = cl;
    if (k == 1 && ct == GC_GLB_BIN) g->bin = b + at + 8, g->bin_len = cl;
    if (k > 0 && ct == GC_GLB_JSON) return gc_fail(g, ".glb chunk %d: a second JSON chunk", k);
    at += 8 + (size_t)cl;
  }
  if (!*json) return gc_fail(g, ".glb: no JSON chunk");
  return 0;
}

static int gc_parse(gc_ctx *g, const char *text, size_t len, cJSON **out) {
  if (len > GL_MAX_JSON) return gc_fail(g, "JSON larger than %d MiB", GL_MAX_JSON >> 20);
  cJSON *j = cJSON_ParseWithLength(text, len);
  if (!j || !cJSON_IsObject(j)) {
    cJSON_Delete(j);
    return gc_fail(g, "not glTF 2.0 JSON");
  }
  *out = j;
  const cJSON *ver = gc_get(gc_get(j, "asset"), "version");
  if (!cJSON_IsString(ver) || strncmp(ver->valuestring, "2.", 2))
    return gc_fail(g, "asset.version: not a glTF 2.x file");
  return 0;
}

int sc_gltf_check(const char *path, cJSON **json_out, char *why, size_t n) {
  gc_ctx g;
  memset(&g, 0, sizeof g);
  g.why = why, g.n = n;
  if (json_out) *json_out = NULL;
  const char *slash = strrchr(path, '/');
  snprintf(g.dir, sizeof g.dir, "%.*s", slash ? (int)(slash - path) : 1, slash ? path : ".");
  if (slash == path) snprintf(g.dir, sizeof g.dir, "/");
  unsigned char *bytes = NULL;
  size_t len = 0;
  cJSON *j = NULL;
  int rc = gc_read(&g, path, "file", GC_MAX_BUFFER, &bytes, &len);
  if (!rc && !realpath(g.dir, g.real_dir)) rc = gc_fail(&g, "cannot resolve the directory '%s'", g.dir);
  if (!rc) {
    const char *text = (const char *)bytes;
    size_t tl = len;
    if (len >= 4 && !memcmp(bytes, "glTF", 4)) {
      text = NULL;
      rc = gc_glb(&g, bytes, len, &text, &tl);
    } else if (len >= 4 && !strcasecmp(path + (strlen(path) > 4 ? strlen(path) - 4 : 0), ".glb")) {
      rc = gc_fail(&g, ".glb header: the magic is not 'glTF'");
    }
    if (!rc) rc = gc_parse(&g, text, tl, &j);
  }
  g.j = j;
  if (!rc)
    rc = gc_arrays(&g) || gc_required_extensions(&g) || gc_buffers(&g) || gc_views(&g) ||
         gc_accessors(&g) || gc_meshes(&g) || gc_nodes(&g) || gc_cameras(&g) ||
         gc_materials(&g) || gc_images(&g) || gc_skins_animations(&g) || gc_lights(&g);
  for (size_t i = 0; i < g.nbuf; ++i)
    if (g.buf_owned[i]) free(g.buf[i]);
  free(g.buf), free(g.buf_len), free(g.buf_owned);
  free(bytes);
  if (rc || !json_out)
    cJSON_Delete(j);
  else
    *json_out = j;
  return rc ? 1 : 0;
}

int sc_gltf_precheck(const char *path, char *why, size_t n) {
  size_t pl = strlen(path);
  int by_ext = (pl >= 5 && !strcasecmp(path + pl - 5, ".gltf")) ||
               (pl >= 4 && !strcasecmp(path + pl - 4, ".glb"));
  unsigned char head[64];
  size_t got = 0;
  FILE *f = fopen(path, "rb");
  if (f) got = fread(head, 1, sizeof head, f), fclose(f);
  size_t k = 0;
  while (k < got && strchr(" \t\r\n", head[k])) ++k;
  int by_magic = (got >= 4 && !memcmp(head, "glTF", 4)) || (k < got && head[k] == '{');
  if (!by_ext && !by_magic) return 0;
  return sc_gltf_check(path, NULL, why, n);
}
