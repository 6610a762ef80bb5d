/* gltf_ocean.c: glTF nodes marked as FFT oceans in their extras.
 *
 * A node whose extras (or whose mesh's extras) hold {"waterlight": {"ocean": {...}}} becomes
 * an "ocean" shape: Blender's glTF exporter writes an object's custom properties as its
 * node's extras and a mesh's as the mesh's ("Include > Custom Properties"). The "ocean"
 * object takes the fields of a JSON "ocean" shape (sc_ocean_keys: size, resolution, wind,
 * ...), plus "material", "medium_inside", "medium_outside" and "name"; what it leaves out
 * comes from the node:
 *   material  the scene material of the node's first mesh's glTF material;
 *   name      the node's name;
 *   y         the middle of the node's world-space bounds in y (a warning when the mesh is
 *             not flat);
 *   extent    its world-space bounds in x and z, [xmin, zmin, xmax, zmax].
 * The node's own meshes are then left out of the mesh import ("skip_nodes"); its children
 * stay. A marked node without a mesh gets the JSON defaults for y and extent.
 * The extras are read here with cJSON from the file's JSON: Assimp 5.2 keeps a node's extras
 * as aiNode metadata, but turns arrays into objects with repeated keys and drops a mesh's
 * extras altogether. Nodes are found in Assimp's tree by name (Assimp names an unnamed node
 * "nodes[i]"), so a marked node's name must be unique.
 */
#include "gltf_internal.h"

#include <assimp/scene.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define GO_FLAT_EPS 1e-6 /* relative y spread of a mesh still taken as flat */

static const cJSON *go_get(const cJSON *o, const char *key) {
  return cJSON_IsObject(o) ? cJSON_GetObjectItemCaseSensitive(o, key) : NULL;
}

/* A message path "shapes[0].file: 'x.gltf': ...", cut with "..." when too long. */
static void go_path(sc_path *q, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void go_path(sc_path *q, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  int k = vsnprintf(q->s, sizeof q->s, fmt, ap);
  va_end(ap);
  if (k < 0 || (size_t)k >= sizeof q->s) memcpy(q->s + sizeof q->s - 4, "...", 4);
}

/* Assimp's name of glTF node nd (index i). */
static void go_name(const cJSON *nd, int i, char *out, size_t n) {
  const cJSON *nm = go_get(nd, "name");
  if (cJSON_IsString(nm) && nm->valuestring[0])
    snprintf(out, n, "%s", nm->valuestring);
  else
    snprintf(out, n, "nodes[%d]", i);
}

/* The "ocean" object marking node nd (index i), from its extras or its mesh's; NULL when
 * unmarked. where receives the field ("nodes[2].extras" or "meshes[0].extras"). */
static int go_marker(sc_ctx *c, const sc_path *fp, const cJSON *gj, const cJSON *nd, int i,
                     const cJSON **ocean, char *where, size_t wn) {
  const cJSON *wl = go_get(go_get(nd, "extras"), "waterlight");
  snprintf(where, wn, "nodes[%d].extras", i);
  const cJSON *mi = go_get(nd, "mesh");
  if (!wl && cJSON_IsNumber(mi)) {
    wl = go_get(go_get(cJSON_GetArrayItem(go_get(gj, "meshes"), mi->valueint), "extras"),
                "waterlight");
    snprintf(where, wn, "meshes[%d].extras", mi->valueint);
  }
  *ocean = NULL;
  if (!wl) return 0;
  const cJSON *oc = go_get(wl, "ocean");
  if (!cJSON_IsObject(wl) || !cJSON_IsObject(oc) || cJSON_GetArraySize(wl) != 1)
    return sc_fail(c, NULL, fp, "%s.waterlight: expected {\"ocean\": {...}}", where);
  *ocean = oc;
  return 0;
}

/* World-space bounds of the meshes of the Assimp node named name. */
static int go_bounds(const struct aiScene *sc, const char *name, double lo[3], double hi[3]) {
  double w[3][4];
  const struct aiNode *n = sc_gltf_find(sc->mRootNode, name, 0);
  if (!n || sc_gltf_world(sc, name, w)) return -1;
  for (int k = 0; k < 3; ++k) lo[k] = INFINITY, hi[k] = -INFINITY;
  for (unsigned m = 0; m < n->mNumMeshes; ++m) {
    const struct aiMesh *me = n->mMeshes[m] < sc->mNumMeshes ? sc->mMeshes[n->mMeshes[m]] : NULL;
    for (unsigned v = 0; me && v < me->mNumVertices; ++v) {
      const struct aiVector3D *p = &me->mVertices[v];
      for (int k = 0; k < 3; ++k) {
        double x = w[k][0] * p->x + w[k][1] * p->y + w[k][2] * p->z + w[k][3];
        lo[k] = fmin(lo[k], x), hi[k] = fmax(hi[k], x);
      }
    }
  }
  return lo[0] <= hi[0] ? 0 : -1;
}

/* The material name of the Assimp node's first mesh, or NULL. */
static const char *go_material(const struct aiScene *sc, const char *name, const cJSON *names) {
  const struct aiNode *n = sc_gltf_find(sc->mRootNode, name, 0);
  if (!n || !n->mNumMeshes || n->mMeshes[0] >= sc->mNumMeshes) return NULL;
  const cJSON *e = cJSON_GetArrayItem(names, (int)sc->mMeshes[n->mMeshes[0]]->mMaterialIndex);
  return cJSON_IsString(e) ? e->valuestring : NULL;
}

static int go_unique(sc_ctx *c, const sc_path *fp, const cJSON *nodes, int i, const char *name) {
  int k = 0;
  char other[128];
  for (const cJSON *nd = nodes->child; nd; nd = nd->next, ++k) {
    go_name(nd, k, other, sizeof other);
    if (k != i && !strcmp(other, name))
      return sc_fail(c, NULL, fp, "nodes[%d] and nodes[%d] are both named '%s'; an ocean node "
                     "needs a unique name", i, k, name);
  }
  return 0;
}

/* The shape for the ocean object oc of node nd (Assimp name name), its defaults filled. */
static int go_shape(sc_ctx *c, const sc_path *q, const cJSON *oc, const cJSON *nd,
                    const char *name, const struct aiScene *sc, const cJSON *names, cJSON **out) {
  static const char *extra[] = {"material", "medium_inside", "medium_outside", "name"};
  const char *allowed[sizeof extra / sizeof *extra + 32];
  size_t na = 0;
  for (size_t k = 0; k < sizeof extra / sizeof *extra; ++k) allowed[na++] = extra[k];
  for (size_t k = 0; sc_ocean_keys[k] && na < sizeof allowed / sizeof *allowed - 1; ++k)
    allowed[na++] = sc_ocean_keys[k];
  allowed[na] = NULL;
  TRY(sc_keys(c, oc, q, allowed));
  cJSON *o = cJSON_Duplicate(oc, 1);
  if (!o) return sc_nomem(c);
  *out = o;
  cJSON_AddStringToObject(o, "type", "ocean");
  if (!go_get(o, "name")) cJSON_AddStringToObject(o, "name", name);
  const char *mat = go_material(sc, name, names);
  if (!go_get(o, "material") && mat) cJSON_AddStringToObject(o, "material", mat);
  if (!go_get(o, "material"))
    return sc_fail(c, NULL, q, "no material: the node has no mesh material, so give "
                   "\"material\"");
  double lo[3], hi[3];
  if (!cJSON_IsNumber(go_get(nd, "mesh")) || go_bounds(sc, name, lo, hi)) return 0;
  if (!go_get(o, "y")) {
    double span = fmax(hi[0] - lo[0], hi[2] - lo[2]);
    cJSON_AddNumberToObject(o, "y", 0.5 * (lo[1] + hi[1]));
    if (hi[1] - lo[1] > GO_FLAT_EPS * fmax(span, 1))
      TRY(sc_warn(c, NULL, q, "the marked mesh is not flat (y from %g to %g): the ocean lies at "
                  "y = %g", lo[1], hi[1], 0.5 * (lo[1] + hi[1])));
  }
  if (!go_get(o, "extent")) {
    const double ext[4] = {lo[0], lo[2], hi[0], hi[2]};
    cJSON *a = cJSON_CreateArray();
    for (int k = 0; a && k < 4; ++k) cJSON_AddItemToArray(a, cJSON_CreateNumber(ext[k]));
    if (!a) return sc_nomem(c);
    cJSON_AddItemToObject(o, "extent", a);
  }
  return 0;
}

int sc_gltf_oceans(sc_ctx *c, cJSON *root, cJSON *sh, const sc_path *p, const char *file,
                   const cJSON *gj, const struct aiScene *sc, const cJSON *mat_names,
                   cJSON *skip) {
  const cJSON *nodes = go_get(gj, "nodes");
  cJSON *shapes = cJSON_GetObjectItemCaseSensitive(root, "shapes");
  int at = 0; /* where the oceans go: after sh */
  for (const cJSON *e = shapes ? shapes->child : NULL; e && e != sh; e = e->next) ++at;
  sc_path fp;
  go_path(&fp, "%s.file: '%s'", p->s, file);
  int i = 0;
  for (const cJSON *nd = cJSON_IsArray(nodes) ? nodes->child : NULL; nd; nd = nd->next, ++i) {
    const cJSON *oc;
    char where[64], name[128];
    TRY(go_marker(c, &fp, gj, nd, i, &oc, where, sizeof where));
    if (!oc) continue;
    go_name(nd, i, name, sizeof name);
    TRY(go_unique(c, &fp, nodes, i, name));
    sc_path q;
    go_path(&q, "%s.file: '%s': %s.waterlight.ocean", p->s, file, where);
    if (cJSON_IsNumber(go_get(nd, "mesh")) && !sc_gltf_find(sc->mRootNode, name, 0))
      return sc_fail(c, NULL, &q, "nodes[%d] ('%s') is in no scene of the file", i, name);
    cJSON *o = NULL;
    wl_scene_ocean tmp;
    int rc = go_shape(c, &q, oc, nd, name, sc, mat_names, &o);
    if (!rc) rc = sc_ocean_params(c, o, &q, &tmp); /* refused here, naming the glTF field */
    if (rc) {
      cJSON_Delete(o);
      return rc;
    }
    cJSON_InsertItemInArray(shapes, ++at, o);
    if (cJSON_IsNumber(go_get(nd, "mesh"))) cJSON_AddItemToArray(skip, cJSON_CreateString(name));
  }
  return 0;
}
