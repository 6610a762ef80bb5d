/* ocean_cli.c: `waterlight ocean SCENE --frame F [--fps 24] --export FILE... [--set P=V]...`
 *
 * Loads the scene, evaluates every "ocean" shape at t = shape.time + F / fps on the device
 * and exports:
 *   .ply / .obj  the ocean surfaces (the scene lattice: tiled or clipped patch, displaced
 *                vertices and normals) through Assimp's exporter (aiExportScene), one mesh
 *                per ocean shape;
 *   .exr         the first ocean's periodic N x N patch, 4 float channels R = height (m),
 *                G = dh/dx, B = dh/dz, A = Jacobian (J < 0: folded), row j = z index,
 *                column i = x index, x = (i - N/2) L/N (metadata waterlight:channels says so).
 * Exit codes as for render: 0 done, 2 bad input (arguments, scene), 1 runtime failure.
 */
#define _POSIX_C_SOURCE 200809L
#include <assimp/cexport.h>
#include <assimp/cimport.h>
#include <assimp/scene.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cl_util.h"
#include "cli.h"
#include "image.h"
#include "ocean.h"
#include "scene.h"

#define OC_MAX_EXPORTS 8
#define OC_MAX_SETS 256

static const char *oc_usage =
    "usage: waterlight ocean SCENE --frame F --export FILE [options]\n"
    "  --frame F             frame number (integer >= 0); t = shape time + F / fps\n"
    "  --fps FPS             frames per second (default 24)\n"
    "  --export FILE         .ply or .obj: the ocean surface mesh (Assimp exporter);\n"
    "                        .exr: the first ocean's N x N patch, channels R=height,\n"
    "                        G=slope_x, B=slope_z, A=jacobian; repeatable\n"
    "  --set PATH=VALUE      override a scene field, e.g. --set shapes[0].wind_speed=20\n"
    "  --device N            OpenCL device number from 'waterlight devices'\n"
    "  -h, --help            this text\n"
    "exit codes: 0 done, 2 bad input, 1 runtime failure\n";

static const char *oc_ext(const char *path) {
  const char *dot = strrchr(path, '.');
  return dot ? dot + 1 : "";
}

/* Exports the ocean ranges of s as one mesh each; 0 or -1 with a message on stderr. */
static int oc_export_mesh(const wl_scene *s, const char *path, const char *format) {
  int rc = -1;
  size_t nm = s->num_oceans;
  struct aiScene sc;
  struct aiNode root;
  struct aiMaterial mat;
  memset(&sc, 0, sizeof sc);
  memset(&root, 0, sizeof root);
  memset(&mat, 0, sizeof mat);
  struct aiMesh **meshes = calloc(nm, sizeof *meshes);
  unsigned *mesh_idx = calloc(nm, sizeof *mesh_idx);
  struct aiMaterial *mats[1] = {&mat};
  if (!meshes || !mesh_idx) goto done;
  for (size_t o = 0; o < nm; ++o) {
    const wl_scene_ocean *so = &s->oceans[o];
    size_t nv = so->nx * so->nz;
    struct aiMesh *m = calloc(1, sizeof *m);
    if (!m) goto done;
    meshes[o] = m;
    mesh_idx[o] = (unsigned)o;
    m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    m->mNumVertices = (unsigned)nv;
    m->mNumFaces = (unsigned)so->num_tris;
    m->mVertices = malloc(nv * sizeof *m->mVertices);
    m->mNormals = malloc(nv * sizeof *m->mNormals);
    m->mFaces = calloc(so->num_tris, sizeof *m->mFaces);
    unsigned *idx = malloc(3 * so->num_tris * sizeof *idx);
    if (!m->mVertices || !m->mNormals || !m->mFaces || !idx) {
      free(idx);
      goto done;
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
  }
  root.mNumMeshes = (unsigned)nm, root.mMeshes = mesh_idx;
  /* the exporters apply the node transform: identity, not the zeros of memset */
  root.mTransformation.a1 = root.mTransformation.b2 = 1;
  root.mTransformation.c3 = root.mTransformation.d4 = 1;
  snprintf(root.mName.data, sizeof root.mName.data, "ocean");
  root.mName.length = 5;
  sc.mRootNode = &root;
  sc.mNumMeshes = (unsigned)nm, sc.mMeshes = meshes;
  sc.mNumMaterials = 1, sc.mMaterials = mats;
  if (aiExportScene(&sc, format, path, 0) != aiReturn_SUCCESS) {
    fprintf(stderr, "ocean: %s: export failed: %s\n", path, aiGetErrorString());
    goto done;
  }
  rc = 0;
done:
  if (rc && (!meshes || !mesh_idx)) fprintf(stderr, "ocean: out of memory\n");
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
  free(mesh_idx);
  return rc;
}

/* Writes the patch of ocean o at time t as a 4-channel EXR. */
static cl_int oc_export_exr(wl_ocean *o, const wl_scene_ocean *so, double t, const char *path) {
  int n = wl_ocean_resolution(o);
  size_t nn = (size_t)n * n;
  float *h = malloc(nn * sizeof *h), *sl = malloc(2 * nn * sizeof *sl);
  float *jac = malloc(nn * sizeof *jac), *px = malloc(4 * nn * sizeof *px);
  cl_int err = WL_ERR_NOMEM;
  if (!h || !sl || !jac || !px) goto done;
  wl_ocean_fields f;
  memset(&f, 0, sizeof f);
  f.height = h, f.slope = sl, f.jacobian = jac;
  if ((err = wl_ocean_evaluate(o, t, &f)) != CL_SUCCESS) goto done;
  for (size_t i = 0; i < nn; ++i)
    px[4 * i] = h[i], px[4 * i + 1] = sl[2 * i], px[4 * i + 2] = sl[2 * i + 1],
    px[4 * i + 3] = jac[i];
  char size[32], tbuf[32], nbuf[16], obuf[64];
  snprintf(size, sizeof size, "%.17g", so->desc.size_m);
  snprintf(obuf, sizeof obuf, "%.17g %.17g", so->origin_m[0], so->origin_m[1]);
  snprintf(tbuf, sizeof tbuf, "%.17g", t);
  snprintf(nbuf, sizeof nbuf, "%d", n);
  wl_image_attr attrs[] = {
      {"waterlight:channels", "R=height_m,G=slope_x,B=slope_z,A=jacobian"},
      {"waterlight:grid",
       "row j = z index, column i = x index, x = origin_x + (i - N/2) L/N, z likewise"},
      {"waterlight:size_m", size},
      {"waterlight:origin_m", obuf},
      {"waterlight:resolution", nbuf},
      {"waterlight:time_s", tbuf},
  };
  char msg[512];
  if (wl_image_write(path, n, n, 4, px, attrs, (int)(sizeof attrs / sizeof *attrs), 0, msg,
                     sizeof msg)) {
    fprintf(stderr, "ocean: %s\n", msg);
    err = WL_ERR_IO;
    goto done;
  }
  err = CL_SUCCESS;
done:
  if (err == WL_ERR_NOMEM) fprintf(stderr, "ocean: out of memory\n");
  free(h), free(sl), free(jac), free(px);
  return err;
}

int wl_cmd_ocean(int argc, char **argv) {
  const char *scene_path = NULL, *exports[OC_MAX_EXPORTS], *sets[OC_MAX_SETS];
  int nexp = 0, nsets = 0, device = -1, have_frame = 0;
  long frame = 0;
  double fps = 24;
  for (int i = 0; i < argc; ++i) {
    const char *a = argv[i];
    const char *val = i + 1 < argc ? argv[i + 1] : NULL;
    char *end = NULL;
    if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
      fputs(oc_usage, stdout);
      return 0;
    } else if (!strcmp(a, "--frame") && val) {
      frame = strtol(val, &end, 10), ++i, have_frame = 1;
      if (*end || frame < 0 || frame > 100000000) {
        fprintf(stderr, "ocean: --frame %s: expected an integer in [0,1e8]\n", val);
        return 2;
      }
    } else if (!strcmp(a, "--fps") && val) {
      fps = strtod(val, &end), ++i;
      if (*end || !(fps > 0 && fps <= 1e4)) {
        fprintf(stderr, "ocean: --fps %s: expected a number in (0,10000]\n", val);
        return 2;
      }
    } else if (!strcmp(a, "--export") && val) {
      const char *e = oc_ext(val);
      if (strcasecmp(e, "ply") && strcasecmp(e, "obj") && strcasecmp(e, "exr")) {
        fprintf(stderr, "ocean: --export %s: unsupported format (use .ply, .obj or .exr)\n",
                val);
        return 2;
      }
      if (nexp == OC_MAX_EXPORTS) {
        fprintf(stderr, "ocean: more than %d --export files\n", OC_MAX_EXPORTS);
        return 2;
      }
      exports[nexp++] = val, ++i;
    } else if (!strcmp(a, "--set") && val) {
      if (nsets == OC_MAX_SETS) {
        fprintf(stderr, "ocean: more than %d --set overrides\n", OC_MAX_SETS);
        return 2;
      }
      sets[nsets++] = val, ++i;
    } else if (!strcmp(a, "--device") && val) {
      device = (int)strtol(val, &end, 10), ++i;
      if (*end || device < 0) {
        fprintf(stderr, "ocean: --device %s: expected a device number\n", val);
        return 2;
      }
    } else if (a[0] == '-' || scene_path) {
      fprintf(stderr, "ocean: unexpected argument '%s'\n%s", a, oc_usage);
      return 2;
    } else {
      scene_path = a;
    }
  }
  if (!scene_path || !have_frame || !nexp) {
    fprintf(stderr, "ocean: need SCENE, --frame and --export\n%s", oc_usage);
    return 2;
  }
  wl_scene s;
  char err[1024];
  if (wl_scene_load(scene_path, sets, nsets, &s, err, sizeof err)) {
    fprintf(stderr, "%s\n", err);
    return 2;
  }
  if (!s.num_oceans) {
    fprintf(stderr, "ocean: %s has no \"ocean\" shape\n", scene_path);
    wl_scene_free(&s);
    return 2;
  }
  int rc = 1;
  wl_cl *cl = NULL;
  wl_ocean *first = NULL;
  if (wl_cl_create(device, NULL, &cl) != CL_SUCCESS) goto done;
  for (size_t o = 0; o < s.num_oceans; ++o) {
    wl_ocean *oc = NULL;
    double t = s.oceans[o].time_s + (double)frame / fps;
    if (wl_ocean_create(cl, &s.oceans[o].desc, &oc) != CL_SUCCESS) goto done;
    cl_int e = wl_scene_apply_ocean(&s, o, oc, t);
    if (e == CL_SUCCESS && o == 0) {
      first = oc;
    } else {
      wl_ocean_destroy(oc);
      if (e != CL_SUCCESS) goto done;
    }
  }
  for (int k = 0; k < nexp; ++k) {
    const char *e = oc_ext(exports[k]);
    int bad;
    if (!strcasecmp(e, "exr"))
      bad = oc_export_exr(first, &s.oceans[0], s.oceans[0].time_s + (double)frame / fps,
                          exports[k]) != CL_SUCCESS;
    else
      bad = oc_export_mesh(&s, exports[k], strcasecmp(e, "ply") ? "objnomtl" : "ply") != 0;
    if (bad) goto done;
    fprintf(stderr, "ocean: wrote %s\n", exports[k]);
  }
  rc = 0;
done:
  wl_ocean_destroy(first);
  wl_cl_destroy(cl);
  wl_scene_free(&s);
  return rc;
}
