/* ocean_export.c: an FFT ocean's maps (displacement, normal, foam EXRs) and meshes (OBJ, PLY)
 * per frame; the conventions are in ocean_export.h. */
#define _POSIX_C_SOURCE 200809L
#include "ocean_export.h"

#include <assimp/cexport.h>
#include <assimp/cimport.h>
#include <assimp/scene.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cl_util.h"
#include "image.h"

static int oe_fail(char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int oe_fail(char *err, size_t n, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  if (err && n) vsnprintf(err, n, fmt, ap);
  va_end(ap);
  return -1;
}

cl_int wl_ocean_bake(wl_ocean *o, double time_s, double coverage, float *disp, float *normal,
                     float *foam) {
  size_t nn = (size_t)wl_ocean_resolution(o) * (size_t)wl_ocean_resolution(o);
  wl_ocean_fields f;
  memset(&f, 0, sizeof f);
  f.height = malloc(nn * sizeof *f.height);
  f.disp = malloc(2 * nn * sizeof *f.disp);
  f.jacobian = malloc(nn * sizeof *f.jacobian);
  f.normal = malloc(nn * sizeof *f.normal);
  cl_int err = WL_ERR_NOMEM;
  if (f.height && f.disp && f.jacobian && f.normal) err = wl_ocean_evaluate(o, time_s, &f);
  for (size_t g = 0; err == CL_SUCCESS && g < nn; ++g) {
    disp[3 * g] = f.disp[2 * g], disp[3 * g + 1] = f.height[g], disp[3 * g + 2] = f.disp[2 * g + 1];
    for (int k = 0; k < 3; ++k) normal[3 * g + k] = f.normal[g].s[k];
    double fm = coverage - (double)f.jacobian[g];
    float v = (float)(fm < 0 ? 0 : fm > 1 ? 1 : fm);
    foam[4 * g] = foam[4 * g + 1] = foam[4 * g + 2] = v, foam[4 * g + 3] = f.jacobian[g];
  }
  free(f.height), free(f.disp), free(f.jacobian), free(f.normal);
  return err;
}

/* ------------------------------------------------------------------ meshes */

static void oe_free_meshes(struct aiMesh **meshes, size_t nm) {
  for (size_t o = 0; meshes && o < nm; ++o) {
    struct aiMesh *m = meshes[o];
    if (!m) continue;
    free(m->mVertices);
    free(m->mNormals);
    if (m->mFaces) free(m->mFaces[0].mIndices);
    free(m->mFaces);
    free(m);
  }
  free(meshes);
}

/* The lattice of so as an Assimp mesh (vertices and normals from s), or NULL. */
static struct aiMesh *oe_mesh(const wl_scene *s, const wl_scene_ocean *so) {
  size_t nv = so->nx * so->nz;
  struct aiMesh *m = calloc(1, sizeof *m);
  unsigned *idx = malloc(3 * so->num_tris * sizeof *idx);
  if (!m || !idx) return free(m), free(idx), NULL;
  m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  m->mNumVertices = (unsigned)nv;
  m->mNumFaces = (unsigned)so->num_tris;
  m->mVertices = malloc(nv * sizeof *m->mVertices);
  m->mNormals = malloc(nv * sizeof *m->mNormals);
  m->mFaces = calloc(so->num_tris, sizeof *m->mFaces);
  if (!m->mVertices || !m->mNormals || !m->mFaces) {
    free(idx), free(m->mVertices), free(m->mNormals), free(m->mFaces), free(m);
    return NULL;
  }
  for (size_t v = 0; v < nv; ++v) {
    const wl_f4 *p = &s->pos[so->first_vert + v], *n = &s->nrm[so->first_vert + v];
    m->mVertices[v].x = p->s[0], m->mVertices[v].y = p->s[1], m->mVertices[v].z = p->s[2];
    m->mNormals[v].x = n->s[0], m->mNormals[v].y = n->s[1], m->mNormals[v].z = n->s[2];
  }
  for (size_t t = 0; t < so->num_tris; ++t) {
    const wl_tri *tr = &s->tris[so->first_tri + t];
    idx[3 * t] = (unsigned)(tr->v0 - so->first_vert);
    idx[3 * t + 1] = (unsigned)(tr->v1 - so->first_vert);
    idx[3 * t + 2] = (unsigned)(tr->v2 - so->first_vert);
    m->mFaces[t].mNumIndices = 3, m->mFaces[t].mIndices = idx + 3 * t;
  }
  return m;
}

/* The temporary name "<dir>/.<name>.tmp<pid>" of path. */
static int oe_tmp_path(const char *path, char *tmp, size_t n) {
  const char *slash = strrchr(path, '/');
  int k = slash ? snprintf(tmp, n, "%.*s/.%s.tmp%ld", (int)(slash - path), path, slash + 1,
                           (long)getpid())
                : snprintf(tmp, n, ".%s.tmp%ld", path, (long)getpid());
  return k > 0 && (size_t)k < n ? 0 : -1;
}

int wl_ocean_write_mesh(const wl_scene *s, size_t index, const char *path, const char *format,
                        char *err, size_t errn) {
  size_t first = index == WL_OCEAN_EXPORT_ALL ? 0 : index;
  size_t nm = index == WL_OCEAN_EXPORT_ALL ? s->num_oceans : 1;
  if (first + nm > s->num_oceans || !nm) return oe_fail(err, errn, "%s: no such ocean", path);
  struct aiMesh **meshes = calloc(nm, sizeof *meshes);
  unsigned *mesh_idx = calloc(nm, sizeof *mesh_idx);
  int rc = -1;
  for (size_t o = 0; meshes && mesh_idx && o < nm; ++o) {
    if (!(meshes[o] = oe_mesh(s, &s->oceans[first + o]))) break;
    mesh_idx[o] = (unsigned)o, rc = o + 1 == nm ? 0 : -1;
  }
  if (rc) {
    oe_free_meshes(meshes, nm);
    free(mesh_idx);
    return oe_fail(err, errn, "%s: out of memory", path);
  }
  struct aiScene sc;
  struct aiNode root;
  struct aiMaterial mat;
  struct aiMaterial *mats[1] = {&mat};
  memset(&sc, 0, sizeof sc), memset(&root, 0, sizeof root), memset(&mat, 0, sizeof mat);
  root.mNumMeshes = (unsigned)nm, root.mMeshes = mesh_idx;
  /* the exporters apply the node transform: identity, not the zeros of memset */
  root.mTransformation.a1 = root.mTransformation.b2 = 1;
  root.mTransformation.c3 = root.mTransformation.d4 = 1;
  snprintf(root.mName.data, sizeof root.mName.data, "ocean");
  root.mName.length = 5;
  sc.mRootNode = &root;
  sc.mNumMeshes = (unsigned)nm, sc.mMeshes = meshes;
  sc.mNumMaterials = 1, sc.mMaterials = mats;
  char tmp[4200];
  if (oe_tmp_path(path, tmp, sizeof tmp))
    rc = oe_fail(err, errn, "%s: path too long", path);
  else if (aiExportScene(&sc, format, tmp, 0) != aiReturn_SUCCESS)
    rc = oe_fail(err, errn, "%s: export failed: %s", path, aiGetErrorString());
  else if (rename(tmp, path))
    rc = oe_fail(err, errn, "%s: cannot rename the temporary file", path);
  if (rc) remove(tmp);
  oe_free_meshes(meshes, nm);
  free(mesh_idx);
  return rc;
}

/* ------------------------------------------------------------------ one frame */

/* Writes the three maps of frame f. */
static int oe_write_maps(const wl_scene_ocean *so, int n, double t, long frame,
                         const wl_ocean_export_opts *op, const float *disp, const float *normal,
                         const float *foam, char *err, size_t errn) {
  static const char *const rgb[] = {"R", "G", "B"}, *const foam_ch[] = {"R", "G", "B", "J"};
  char size[32], org[64], tb[32], nb[16], fb[24], cov[32], path[4200];
  snprintf(size, sizeof size, "%.17g", so->desc.size_m);
  snprintf(org, sizeof org, "%.17g %.17g", so->origin_m[0], so->origin_m[1]);
  snprintf(tb, sizeof tb, "%.17g", t);
  snprintf(nb, sizeof nb, "%d", n);
  snprintf(fb, sizeof fb, "%ld", frame);
  snprintf(cov, sizeof cov, "%.17g", op->coverage);
  const char *what[3] = {"R=displacement_x_m,G=height_m,B=displacement_z_m",
                         "R,G,B=unit normal (x,y,z)",
                         "R=G=B=foam=clamp(coverage-J,0,1),J=jacobian"};
  const char *names[3] = {"disp", "normal", "foam"};
  const float *px[3] = {disp, normal, foam};
  for (int m = 0; m < 3; ++m) {
    wl_image_attr attrs[] = {
        {"waterlight:channels", what[m]},
        {"waterlight:grid", "row j = z index, column i = x index, x = origin_x + (i - N/2) L/N, "
                            "z likewise; periodic with L"},
        {"waterlight:size_m", size},          {"waterlight:origin_m", org},
        {"waterlight:resolution", nb},        {"waterlight:time_s", tb},
        {"waterlight:frame", fb},             {"waterlight:foam_coverage", cov},
    };
    int k = snprintf(path, sizeof path, "%s/%s_%04ld.exr", op->dir, names[m], frame);
    if (k < 0 || (size_t)k >= sizeof path) return oe_fail(err, errn, "%s: path too long", op->dir);
    if (wl_image_write_channels(path, n, n, m == 2 ? 4 : 3, m == 2 ? foam_ch : rgb, px[m], attrs,
                                m == 2 ? 8 : 7, 0, err, errn))
      return -1;
  }
  return 0;
}

cl_int wl_ocean_export_frame(wl_scene *s, wl_ocean *o, long frame,
                             const wl_ocean_export_opts *op, char *err, size_t errn) {
  if (op->ocean >= s->num_oceans) return oe_fail(err, errn, "no ocean %zu", op->ocean), WL_ERR_ARGS;
  const wl_scene_ocean *so = &s->oceans[op->ocean];
  double t = so->time_s + (double)frame / op->fps;
  int n = wl_ocean_resolution(o);
  size_t nn = (size_t)n * (size_t)n;
  float *disp = malloc(3 * nn * sizeof *disp), *normal = malloc(3 * nn * sizeof *normal);
  float *foam = malloc(4 * nn * sizeof *foam);
  cl_int e = WL_ERR_NOMEM;
  if (disp && normal && foam) e = wl_scene_apply_ocean(s, op->ocean, o, t);
  if (e == CL_SUCCESS) e = wl_ocean_bake(o, t, op->coverage, disp, normal, foam);
  if (e == CL_SUCCESS && oe_write_maps(so, n, t, frame, op, disp, normal, foam, err, errn))
    e = WL_ERR_IO;
  const char *ext[2] = {"obj", "ply"}, *fmt[2] = {"objnomtl", "ply"};
  const int want[2] = {op->obj, op->ply};
  for (int k = 0; k < 2 && e == CL_SUCCESS; ++k) {
    char path[4200];
    int l = snprintf(path, sizeof path, "%s/ocean_%04ld.%s", op->dir, frame, ext[k]);
    if (!want[k]) continue;
    if (l < 0 || (size_t)l >= sizeof path) e = WL_ERR_IO, oe_fail(err, errn, "%s: path too long", op->dir);
    else if (wl_ocean_write_mesh(s, op->ocean, path, fmt[k], err, errn)) e = WL_ERR_IO;
  }
  if (e == WL_ERR_NOMEM) oe_fail(err, errn, "out of memory");
  else if (e != CL_SUCCESS && e != WL_ERR_IO)
    oe_fail(err, errn, "ocean evaluation failed: %s", wl_cl_err_name(e));
  free(disp), free(normal), free(foam);
  return e;
}
