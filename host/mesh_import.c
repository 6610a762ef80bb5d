/* mesh_import.c: the "mesh" shape, a file read through Assimp with the user's transform
 * (translate, Rz Ry Rx, scale) on top of the file's node transforms.
 *
 * Rules: Assimp never sees a file we have not checked: it must be a non-empty regular file,
 * and a PLY (by extension or by its "ply" magic, in any case) must have a sound header
 * (sc_ply_check: Assimp 5.2 loops forever or allocates for billions of vertices otherwise).
 * The import runs without post-processing first and every face and vertex is checked, since
 * Assimp's own steps assert on hostile input; only then are faces triangulated.
 * Missing or broken vertex normals are rebuilt from the area-weighted face normals.
 */
#define _POSIX_C_SOURCE 200809L
#include "gltf_internal.h"
#include "scene_internal.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#define SC_MAX_NODE_DEPTH 64 /* node hierarchy of a mesh file */

/* Affine map p' = m p + t. */
typedef struct {
  double m[3][3], t[3];
} sc_affine;

static sc_affine sc_affine_mul(const sc_affine *a, const sc_affine *b) { /* a after b */
  sc_affine r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      r.m[i][j] = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
    r.t[i] = a->m[i][0] * b->t[0] + a->m[i][1] * b->t[1] + a->m[i][2] * b->t[2] + a->t[i];
  }
  return r;
}

static void sc_affine_apply(const sc_affine *a, const double p[3], double o[3]) {
  for (int i = 0; i < 3; ++i)
    o[i] = a->m[i][0] * p[0] + a->m[i][1] * p[1] + a->m[i][2] * p[2] + a->t[i];
}

/* Cofactor matrix = det * inverse transpose; returns det. */
static double sc_cofactor(const double m[3][3], double o[3][3]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      o[i][j] = m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1];
    }
  return m[0][0] * o[0][0] + m[0][1] * o[0][1] + m[0][2] * o[0][2];
}

typedef struct {
  const char *file;   /* as resolved, for messages */
  const cJSON *shape; /* for messages */
  const sc_path *path;
  wl_u32 mat;
  size_t tris_before;
  const wl_u32 *mat_of; /* "file_materials": scene material of the file's material i, or NULL */
  size_t n_mat_of;
  const cJSON *skip; /* "skip_nodes": names of nodes whose meshes are left out, or NULL */
} sc_mesh_job;

static int sc_mesh_skipped(const sc_mesh_job *job, const char *name) {
  for (const cJSON *e = job->skip ? job->skip->child : NULL; e; e = e->next)
    if (!strcmp(e->valuestring, name)) return 1;
  return 0;
}

static int sc_mesh_emit(sc_ctx *c, const sc_mesh_job *job, const struct aiMesh *me,
                        const sc_affine *xf) {
  double nm[3][3];
  double det = sc_cofactor(xf->m, nm);
  if (!(fabs(det) > 0) || !isfinite(det))
    return sc_fail(c, job->shape, job->path, "'%s': singular transform", job->file);
  double sgn = det < 0 ? -1.0 : 1.0; /* a mirror also flips the winding below */
  TRY(sc_reserve(c, job->shape, job->path, me->mNumVertices, me->mNumFaces));
  wl_u32 base = (wl_u32)c->nv;
  int need_repair = 0;
  for (unsigned i = 0; i < me->mNumVertices; ++i) {
    double p[3] = {me->mVertices[i].x, me->mVertices[i].y, me->mVertices[i].z}, o[3];
    sc_affine_apply(xf, p, o);
    if (!(fabs(o[0]) <= SC_COORD_MAX && fabs(o[1]) <= SC_COORD_MAX && fabs(o[2]) <= SC_COORD_MAX))
      return sc_fail(c, job->shape, job->path,
                     "'%s': vertex %u lies at (%g, %g, %g) after the transforms, outside the "
                     "coordinate limit of 1e6 m", job->file, i, o[0], o[1], o[2]);
    double n[3] = {0, 0, 0}, t[3];
    if (me->mNormals) {
      t[0] = me->mNormals[i].x, t[1] = me->mNormals[i].y, t[2] = me->mNormals[i].z;
      for (int k = 0; k < 3; ++k) n[k] = sgn * (nm[k][0] * t[0] + nm[k][1] * t[1] + nm[k][2] * t[2]);
    }
    wl_u32 v = sc_vert(c, o, n);
    if (me->mTextureCoords[0] && isfinite(me->mTextureCoords[0][i].x) &&
        isfinite(me->mTextureCoords[0][i].y))
      sc_uv(c, v, me->mTextureCoords[0][i].x, me->mTextureCoords[0][i].y);
    if (!wl_v3_normalize(n)) { /* missing or broken normal: rebuilt from the faces below */
      c->nrm[v].s[0] = c->nrm[v].s[1] = c->nrm[v].s[2] = 0, c->nrm[v].s[3] = 1;
      need_repair = 1;
      ++c->nrm_repaired;
    }
  }
  for (unsigned f = 0; f < me->mNumFaces; ++f) {
    const struct aiFace *fc = &me->mFaces[f];
    if (fc->mNumIndices != 3) continue; /* points and lines */
    for (int k = 0; k < 3; ++k)
      if (fc->mIndices[k] >= me->mNumVertices)
        return sc_fail(c, job->shape, job->path, "'%s': face index out of range", job->file);
    wl_u32 a = base + fc->mIndices[0], b = base + fc->mIndices[1], d = base + fc->mIndices[2];
    wl_u32 mat = me->mMaterialIndex < job->n_mat_of ? job->mat_of[me->mMaterialIndex] : job->mat;
    if (det < 0)
      sc_tri(c, a, d, b, mat);
    else
      sc_tri(c, a, b, d, mat);
  }
  if (need_repair) { /* area-weighted face normals into the flagged vertices (w = 1) */
    for (size_t t = c->nt; t-- > job->tris_before;) {
      const wl_tri *tr = &c->tris[t];
      if (tr->v0 < base) break;
      double n[3];
      sc_tri_cross(c, tr, n);
      if (!isfinite(n[0] + n[1] + n[2])) continue;
      const wl_u32 vs[3] = {tr->v0, tr->v1, tr->v2};
      for (int k = 0; k < 3; ++k)
        if (c->nrm[vs[k]].s[3] == 1)
          for (int a = 0; a < 3; ++a) c->nrm[vs[k]].s[a] += (float)n[a];
    }
    for (size_t v = base; v < c->nv; ++v)
      if (c->nrm[v].s[3] == 1) {
        double n[3] = {c->nrm[v].s[0], c->nrm[v].s[1], c->nrm[v].s[2]};
        if (!wl_v3_normalize(n)) n[0] = 0, n[1] = 1, n[2] = 0;
        c->nrm[v] = sc_f4(n, 0);
      }
  }
  return 0;
}

static int sc_mesh_node(sc_ctx *c, const sc_mesh_job *job, const struct aiScene *sc,
                        const struct aiNode *node, const sc_affine *parent, int depth) {
  if (depth > SC_MAX_NODE_DEPTH)
    return sc_fail(c, job->shape, job->path, "'%s': node hierarchy deeper than %d", job->file,
                   SC_MAX_NODE_DEPTH);
  const struct aiMatrix4x4 *m = &node->mTransformation;
  sc_affine local = {{{m->a1, m->a2, m->a3}, {m->b1, m->b2, m->b3}, {m->c1, m->c2, m->c3}},
                     {m->a4, m->b4, m->c4}};
  sc_affine xf = sc_affine_mul(parent, &local);
  for (unsigned i = 0; i < node->mNumMeshes && !sc_mesh_skipped(job, node->mName.data); ++i) {
    if (node->mMeshes[i] >= sc->mNumMeshes)
      return sc_fail(c, job->shape, job->path, "'%s': bad mesh reference", job->file);
    TRY(sc_mesh_emit(c, job, sc->mMeshes[node->mMeshes[i]], &xf));
  }
  for (unsigned i = 0; i < node->mNumChildren; ++i)
    TRY(sc_mesh_node(c, job, sc, node->mChildren[i], &xf, depth + 1));
  return 0;
}

/* ---------------------------------------------------------------- mesh file pre-checks */

#define SC_PLY_HEADER_MAX 65536 /* bytes searched for end_header */

static int sc_why(char *why, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int sc_why(char *why, size_t n, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(why, n, fmt, ap);
  va_end(ap);
  return 1;
}

/* Bytes of a PLY scalar type name, 0 when unknown. */
static int sc_ply_type_size(const char *t) {
  static const char *const names[] = {"char",  "uchar",  "int8",  "uint8",  "short",  "ushort",
                                      "int16", "uint16", "int",   "uint",   "int32",  "uint32",
                                      "float", "float32", "double", "float64", NULL};
  static const int sizes[] = {1, 1, 1, 1, 2, 2, 2, 2, 4, 4, 4, 4, 4, 4, 8, 8};
  for (int i = 0; names[i]; ++i)
    if (!strcmp(t, names[i])) return sizes[i];
  return 0;
}

/* Checks a PLY header before Assimp parses the file (Assimp 5.2 loops forever on a header
 * without end_header, and on element counts far beyond the data; it tries to allocate for
 * 4e9 declared vertices): the magic line, one format line, element and property lines of the
 * right shape, end_header within SC_PLY_HEADER_MAX bytes, and the declared elements' least
 * possible size (binary: the fixed properties plus each list's count; ASCII: one character and
 * one separator per value) no larger than the bytes after the header. 0 = fine. */
static int sc_ply_check(FILE *f, long long size, char *why, size_t n) {
  char *buf = malloc(SC_PLY_HEADER_MAX + 1);
  if (!buf) return sc_why(why, n, "out of memory");
  size_t len = fread(buf, 1, SC_PLY_HEADER_MAX, f);
  buf[len] = '\0';
  int rc = 0, ascii = -1, line_no = 0, have_elem = 0;
  double need = 0, elem_count = 0, elem_min = 0; /* bytes, in double: no overflow */
  double big_need = -1, big_count = 0;             /* the element needing the most */
  char elem[64] = "", big[64] = "";
  size_t pos = 0, data_start = 0;
#define SC_PLY_CLOSE_ELEMENT()                                                                \
  do {                                                                                      \
    need += elem_count * elem_min;                                                          \
    if (have_elem && elem_count * elem_min > big_need)                                      \
      big_need = elem_count * elem_min, big_count = elem_count,                             \
      snprintf(big, sizeof big, "%s", elem);                                                \
  } while (0)
  for (;;) {
    char *nl = memchr(buf + pos, '\n', len - pos);
    if (!nl) {
      rc = len < SC_PLY_HEADER_MAX
               ? sc_why(why, n, "PLY header has no end_header line")
               : sc_why(why, n, "PLY header has no end_header in its first %d bytes",
                        SC_PLY_HEADER_MAX);
      break;
    }
    *nl = '\0';
    char *line = buf + pos;
    pos = (size_t)(nl - buf) + 1, ++line_no;
    size_t ll = strlen(line);
    if ((size_t)(nl - line) != ll) {
      rc = sc_why(why, n, "PLY header line %d contains a NUL byte", line_no);
      break;
    }
    if (ll && line[ll - 1] == '\r') line[--ll] = '\0';
    char *tok[8], *save = NULL;
    int nt = 0;
    for (char *t = strtok_r(line, " \t", &save); t && nt < 8; t = strtok_r(NULL, " \t", &save))
      tok[nt++] = t;
    if (line_no == 1) {
      if (nt != 1 || strcasecmp(tok[0], "ply")) {
        rc = sc_why(why, n, "not a PLY file (the first line is not 'ply')");
        break;
      }
      continue;
    }
    if (nt == 0) continue;
    if (!strcmp(tok[0], "comment") || !strcmp(tok[0], "obj_info")) continue;
    if (!strcmp(tok[0], "format")) {
      if (ascii != -1 || nt != 3) {
        rc = sc_why(why, n, "PLY header line %d: expected one 'format <type> 1.0' line", line_no);
        break;
      }
      if (!strcmp(tok[1], "ascii"))
        ascii = 1;
      else if (!strcmp(tok[1], "binary_little_endian") || !strcmp(tok[1], "binary_big_endian"))
        ascii = 0;
      else {
        rc = sc_why(why, n, "PLY header line %d: unknown format '%.40s'", line_no, tok[1]);
        break;
      }
      continue;
    }
    if (ascii == -1) {
      rc = sc_why(why, n, "PLY header line %d: '%.40s' before the format line", line_no, tok[0]);
      break;
    }
    if (!strcmp(tok[0], "element")) {
      char *end = NULL;
      errno = 0;
      unsigned long long cnt = nt == 3 && tok[2][0] >= '0' && tok[2][0] <= '9'
                                   ? strtoull(tok[2], &end, 10) : 0;
      if (nt != 3 || !end || *end || errno || cnt > 0xffffffffull) {
        rc = sc_why(why, n, "PLY header line %d: expected 'element <name> <count>' with a count "
                    "in [0,4294967295]", line_no);
        break;
      }
      SC_PLY_CLOSE_ELEMENT();
      snprintf(elem, sizeof elem, "%s", tok[1]);
      elem_count = (double)cnt, elem_min = 0, have_elem = 1;
      continue;
    }
    if (!strcmp(tok[0], "property")) {
      int ok = have_elem, bytes = 0;
      if (ok && nt == 5 && !strcmp(tok[1], "list")) {
        int cs = sc_ply_type_size(tok[2]);
        ok = cs > 0 && sc_ply_type_size(tok[3]) > 0 && strcmp(tok[2], "float") &&
             strcmp(tok[2], "double") && strcmp(tok[2], "float32") && strcmp(tok[2], "float64");
        bytes = ascii ? 2 : cs; /* an empty list is just its count */
      } else if (ok && nt == 3) {
        ok = sc_ply_type_size(tok[1]) > 0;
        bytes = ascii ? 2 : sc_ply_type_size(tok[1]);
      } else {
        ok = 0;
      }
      if (!ok) {
        rc = sc_why(why, n, "PLY header line %d: expected 'property <type> <name>' or 'property "
                    "list <count type> <type> <name>' after an element", line_no);
        break;
      }
      elem_min += bytes;
      continue;
    }
    if (!strcmp(tok[0], "end_header")) {
      if (nt != 1) {
        rc = sc_why(why, n, "PLY header line %d: junk after end_header", line_no);
        break;
      }
      data_start = pos;
      break;
    }
    if (strchr("0123456789+-.", tok[0][0]))
      rc = sc_why(why, n, "PLY header line %d: data before end_header", line_no);
    else
      rc = sc_why(why, n, "PLY header line %d: unexpected '%.40s'", line_no, tok[0]);
    break;
  }
  if (!rc && have_elem) {
    SC_PLY_CLOSE_ELEMENT();
    if (ascii == 1 && need > 0) need -= 1; /* the last value needs no separator */
    double have = (double)(size - (long long)data_start);
    if (need > have)
      rc = sc_why(why, n, "PLY header declares %.0f '%.40s' elements: the data needs at least "
                  "%.0f bytes, but only %.0f bytes follow the header", big_count, big, need,
                  have);
  }
#undef SC_PLY_CLOSE_ELEMENT
  free(buf);
  return rc;
}

/* Checks before Assimp sees a mesh file: it exists, is a regular non-empty file, a PLY (by
 * extension or magic) has a sound header (sc_ply_check), and a glTF file (by extension, magic
 * or JSON text) is sound throughout (sc_gltf_check). 0 = fine, else the reason in why. */
int sc_mesh_precheck(const char *path, char *why, size_t n) {
  FILE *f = fopen(path, "rb");
  if (!f) return sc_why(why, n, "%s", strerror(errno));
  struct stat st;
  int rc = 0;
  if (fstat(fileno(f), &st) != 0)
    rc = sc_why(why, n, "%s", strerror(errno));
  else if (S_ISDIR(st.st_mode))
    rc = sc_why(why, n, "is a directory");
  else if (S_ISREG(st.st_mode) && st.st_size == 0)
    rc = sc_why(why, n, "empty file");
  if (!rc && S_ISREG(st.st_mode)) {
    /* Assimp falls back to its PLY reader for any file starting with "ply" in any case
     * (a fuzzed .gltf starting "plyply" looped it too), so those are checked as well */
    char magic[3] = {0};
    size_t got = fread(magic, 1, 3, f);
    size_t pl = strlen(path);
    int is_ply = (got == 3 && !strncasecmp(magic, "ply", 3)) ||
                 (pl >= 4 && !strcasecmp(path + pl - 4, ".ply"));
    if (is_ply) {
      rewind(f);
      rc = sc_ply_check(f, (long long)st.st_size, why, n);
    }
  }
  fclose(f);
  if (!rc && S_ISREG(st.st_mode)) rc = sc_gltf_precheck(path, why, n); /* gltf_check.c */
  return rc;
}

int sc_mesh(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  static const double zero3[3] = {0, 0, 0}, one3[3] = {1, 1, 1};
  const char *file;
  double t[3], s[3], r[3];
  TRY(sc_field_str(c, sh, p, "file", 1, WL_PATH_MAX - 1, NULL, &file));
  TRY(sc_field_vec(c, sh, p, "translate", 3, R_COORD, 0, zero3, t));
  TRY(sc_field_vec(c, sh, p, "scale", 3, R_SCALE, 1, one3, s));
  for (int k = 0; k < 3; ++k)
    if (fabs(s[k]) < 1e-6) {
      sc_path q = sc_key(p, "scale");
      return sc_fail(c, sc_get(sh, "scale"), &q, "expected |scale| >= 1e-6 on every axis");
    }
  TRY(sc_field_vec(c, sh, p, "rotate_deg", 3, R_ANGLE, 0, zero3, r));
  /* "file_materials": [name, ...]: the file's material i becomes the scene material named by
     entry i (a "gltf" shape writes it); meshes beyond the list get "material" */
  wl_u32 mat_of[WL_SCENE_MAX_MATERIALS];
  size_t n_mat_of = 0;
  const cJSON *fm = sc_get(sh, "file_materials");
  if (fm) {
    sc_path q = sc_key(p, "file_materials");
    if (!cJSON_IsArray(fm) || cJSON_GetArraySize(fm) > WL_SCENE_MAX_MATERIALS)
      return sc_fail(c, fm, &q, "expected an array of at most %d material names",
                     WL_SCENE_MAX_MATERIALS);
    for (const cJSON *e = fm->child; e; e = e->next, ++n_mat_of) {
      sc_path qi = sc_idx(&q, n_mat_of);
      if (!cJSON_IsString(e)) return sc_fail(c, e, &qi, "expected a material name");
      size_t m = 0;
      while (m < c->nm && strcmp(c->mat_names[m], e->valuestring)) ++m;
      if (m == c->nm) return sc_fail(c, e, &qi, "unknown material '%s'", e->valuestring);
      mat_of[n_mat_of] = (wl_u32)m;
    }
  }
  /* "skip_nodes": [name, ...]: nodes whose own meshes are left out (a gltf shape's oceans) */
  const cJSON *skip = sc_get(sh, "skip_nodes");
  if (skip) {
    sc_path q = sc_key(p, "skip_nodes");
    size_t k = 0;
    if (!cJSON_IsArray(skip)) return sc_fail(c, skip, &q, "expected an array of node names");
    for (const cJSON *e = skip->child; e; e = e->next, ++k) {
      sc_path qi = sc_idx(&q, k);
      if (!cJSON_IsString(e)) return sc_fail(c, e, &qi, "expected a node name");
    }
  }

  /* p' = translate + Rz Ry Rx (scale * p) */
  double cx = cos(r[0] * WL_PI / 180), sx = sin(r[0] * WL_PI / 180);
  double cy = cos(r[1] * WL_PI / 180), sy = sin(r[1] * WL_PI / 180);
  double cz = cos(r[2] * WL_PI / 180), sz = sin(r[2] * WL_PI / 180);
  const double rx[3][3] = {{1, 0, 0}, {0, cx, -sx}, {0, sx, cx}};
  const double ry[3][3] = {{cy, 0, sy}, {0, 1, 0}, {-sy, 0, cy}};
  const double rz[3][3] = {{cz, -sz, 0}, {sz, cz, 0}, {0, 0, 1}};
  sc_affine A = {{{0}}, {0, 0, 0}}, B = A, user;
  memcpy(A.m, rz, sizeof rz);
  memcpy(B.m, ry, sizeof ry);
  user = sc_affine_mul(&A, &B);
  memcpy(B.m, rx, sizeof rx);
  user = sc_affine_mul(&user, &B);
  memset(&B, 0, sizeof B);
  B.m[0][0] = s[0], B.m[1][1] = s[1], B.m[2][2] = s[2];
  user = sc_affine_mul(&user, &B);
  memcpy(user.t, t, sizeof t);

  char full[2 * WL_PATH_MAX + 2];
  int k;
  if (file[0] == '/' || !c->base_dir || !c->base_dir[0] || !strcmp(c->base_dir, "."))
    k = snprintf(full, sizeof full, "%s", file);
  else
    k = snprintf(full, sizeof full, "%s/%s", c->base_dir, file);
  sc_path fp = sc_key(p, "file");
  const cJSON *fnode = sc_get(sh, "file");
  if (k < 0 || (size_t)k >= sizeof full) return sc_fail(c, fnode, &fp, "path too long");
  char why[300];
  if (sc_mesh_precheck(full, why, sizeof why))
    return sc_fail(c, fnode, &fp, "cannot read '%s': %s", full, why);
  /* Import without post-processing first and check every face ourselves: Assimp's
   * post-processing aborts (ai_assert in TriangulateProcess) on a face with no indices from a
   * hostile PLY (found by tests/fuzz/fuzz_mesh.c), and out-of-range indices are not safe
   * either; its ValidateDataStructure step does not run first in a release build. */
  const struct aiScene *sc = aiImportFile(full, 0);
  if (!sc || !sc->mRootNode || (sc->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    const char *msg = aiGetErrorString();
    int rc = sc_fail(c, fnode, &fp, "cannot read '%s': %s", full,
                     msg && msg[0] ? msg : "incomplete scene");
    if (sc) aiReleaseImport(sc);
    return rc;
  }
  for (unsigned mi = 0; mi < sc->mNumMeshes; ++mi) {
    const struct aiMesh *me = sc->mMeshes[mi];
    for (unsigned vi = 0; me && me->mVertices && vi < me->mNumVertices; ++vi) {
      const struct aiVector3D *v = &me->mVertices[vi];
      if (!isfinite(v->x) || !isfinite(v->y) || !isfinite(v->z)) { /* before Assimp's steps */
        int rc = sc_fail(c, fnode, &fp, "'%s': mesh %u vertex %u is not finite (%g, %g, %g)",
                         full, mi, vi, v->x, v->y, v->z);
        aiReleaseImport(sc);
        return rc;
      }
    }
    for (unsigned fi = 0; me && fi < me->mNumFaces; ++fi) {
      if (me->mFaces[fi].mNumIndices == 0) { /* Triangulate asserts on these */
        int rc = sc_fail(c, fnode, &fp, "'%s': mesh %u face %u has no vertices", full, mi, fi);
        aiReleaseImport(sc);
        return rc;
      }
      for (unsigned k = 0; k < me->mFaces[fi].mNumIndices; ++k)
        if (!me->mFaces[fi].mIndices || me->mFaces[fi].mIndices[k] >= me->mNumVertices) {
          int rc = sc_fail(c, fnode, &fp, "'%s': mesh %u face %u: vertex index %u out of range "
                           "(%u vertices)", full, mi, fi,
                           me->mFaces[fi].mIndices ? me->mFaces[fi].mIndices[k] : 0u,
                           me->mNumVertices);
          aiReleaseImport(sc);
          return rc;
        }
    }
  }
  sc = aiApplyPostProcessing(sc, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                     aiProcess_GenSmoothNormals);
  if (!sc) {
    const char *msg = aiGetErrorString();
    return sc_fail(c, fnode, &fp, "cannot read '%s': %s", full,
                   msg && msg[0] ? msg : "post-processing failed");
  }
  /* the user transform goes on top of the file's own node transforms */
  sc_mesh_job job = {full, fnode, &fp, mat, c->nt, mat_of, n_mat_of, skip};
  int rc = sc_mesh_node(c, &job, sc, sc->mRootNode, &user, 0);
  aiReleaseImport(sc);
  if (rc) return rc;
  if (c->nt == job.tris_before && !(skip && skip->child)) /* all skipped: fine */
    return sc_fail(c, fnode, &fp, "'%s' contains no triangles", full);
  return 0;
}
