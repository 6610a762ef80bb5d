/* scene_gltf.c: glTF 2.0 scenes (.gltf, .glb) through Assimp, as a desugaring of the JSON.
 *
 * A shape {"type": "gltf", "file": "x.gltf"} (optional "name", "lights": true, "camera":
 * true) is rewritten, before the overrides run, into what the rest of the loader knows:
 *   - each of the file's materials becomes an entry of "materials" named "<shape>#<i>:<name>"
 *     (truncated to 63 bytes): emissive (emissiveFactor x KHR_materials_emissive_strength)
 *     -> "emitter"; KHR_materials_transmission > 0 -> "dielectric" with KHR_materials_ior
 *     (1.5) and the base colour as tint, or "cook_torrance" with alpha = roughness^2 when
 *     roughness > 0.1; metallicFactor >= 0.5 -> a reflecting "cook_torrance" (ior 4, tint =
 *     base colour, alpha = roughness^2), an approximation of a metal; otherwise "lambert"
 *     with the base colour as albedo. Textures, alpha blending and KHR_materials_volume are
 *     not read: a warning names them.
 *   - KHR_lights_punctual: a point light -> a "point" light (intensity = colour x intensity,
 *     taken as W/sr), a directional one -> a "sun" (irradiance = colour x intensity, W/m^2,
 *     towards the node's +Z); a spot light is an error.
 *   - the first perspective camera becomes "camera" when the scene has none (position = its
 *     node's origin, looking down the node's -Z with its +Y up, fov_deg = yfov), and a "film"
 *     640 pixels wide with the camera's aspectRatio (default 4:3), 64 spp, when there is none.
 *   - the shape becomes {"type": "mesh", "file": ..., "file_materials": [names]}.
 * wl_scene_load reads a .gltf/.glb file as the scene {"shapes": [{"type": "gltf", "file": f}]}.
 * Assimp reads the file once here and once more for the meshes; the PLY pre-check of
 * mesh_import.c runs first (Assimp 5.2 falls back to its looping PLY reader on a "ply" start).
 * The glTF JSON itself is read with cJSON for what Assimp 5.2 drops (emissive strength, yfov,
 * the kinds of camera and light), from the .glb's JSON chunk for a binary file.
 */
#define _POSIX_C_SOURCE 200809L
#include "gltf_internal.h"

#include <assimp/cimport.h>
#include <assimp/light.h>
#include <assimp/material.h>
#include <assimp/scene.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GL_FILM_WIDTH 640
#define GL_FILM_SPP 64
#define GL_ROUGH_DIELECTRIC 0.1 /* glTF roughness above which transmission is cook_torrance */

/* j[key] as an object/array member, NULL-safe. */
static const cJSON *gl_get(const cJSON *j, const char *key) {
  return j && cJSON_IsObject(j) ? cJSON_GetObjectItemCaseSensitive(j, key) : NULL;
}
static double gl_num(const cJSON *j, const char *key, double def) {
  const cJSON *v = gl_get(j, key);
  return cJSON_IsNumber(v) && isfinite(v->valuedouble) ? v->valuedouble : def;
}

const struct aiNode *sc_gltf_find(const struct aiNode *n, const char *name, int depth) {
  if (!n || depth > 64) return NULL;
  if (!strcmp(n->mName.data, name)) return n;
  for (unsigned i = 0; i < n->mNumChildren; ++i) {
    const struct aiNode *r = sc_gltf_find(n->mChildren[i], name, depth + 1);
    if (r) return r;
  }
  return NULL;
}

int sc_gltf_world(const struct aiScene *sc, const char *name, double w[3][4]) {
  const struct aiNode *n = sc_gltf_find(sc->mRootNode, name, 0);
  if (!n) return -1;
  double m[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
  for (int depth = 0; n && depth < 65; n = n->mParent, ++depth) { /* m = node * m */
    const struct aiMatrix4x4 *t = &n->mTransformation;
    const double a[3][4] = {{t->a1, t->a2, t->a3, t->a4}, {t->b1, t->b2, t->b3, t->b4},
                            {t->c1, t->c2, t->c3, t->c4}};
    double r[3][4];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j)
        r[i][j] = a[i][0] * m[0][j] + a[i][1] * m[1][j] + a[i][2] * m[2][j] + (j == 3 ? a[i][3] : 0);
    memcpy(m, r, sizeof r);
  }
  memcpy(w, m, sizeof m);
  return 0;
}

static void gl_dir(double w[3][4], const double d[3], double o[3]) {
  for (int i = 0; i < 3; ++i) o[i] = w[i][0] * d[0] + w[i][1] * d[1] + w[i][2] * d[2];
}

static cJSON *gl_vec(const double *v, int n) {
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; a && i < n; ++i) cJSON_AddItemToArray(a, cJSON_CreateNumber(v[i]));
  return a;
}

static double gl_clamp(double v, double lo, double hi) {
  return !(v >= lo) ? lo : v > hi ? hi : v;
}

/* One material of the file as a scene material object named name; warnings for what is not
 * read. */
static int gl_material(sc_ctx *c, const cJSON *sh, const sc_path *p, const char *file,
                       const struct aiMaterial *m, const cJSON *jm, const char *name,
                       cJSON **out) {
  struct aiColor4D base = {1, 1, 1, 1}, em = {0, 0, 0, 1};
  if (aiGetMaterialColor(m, AI_MATKEY_BASE_COLOR, &base) != AI_SUCCESS)
    aiGetMaterialColor(m, AI_MATKEY_COLOR_DIFFUSE, &base);
  aiGetMaterialColor(m, AI_MATKEY_COLOR_EMISSIVE, &em);
  ai_real metal = 0, rough = 1, trans = 0, ior = 1.5f;
  aiGetMaterialFloat(m, AI_MATKEY_METALLIC_FACTOR, &metal);
  aiGetMaterialFloat(m, AI_MATKEY_ROUGHNESS_FACTOR, &rough);
  aiGetMaterialFloat(m, AI_MATKEY_TRANSMISSION_FACTOR, &trans);
  aiGetMaterialFloat(m, AI_MATKEY_REFRACTI, &ior);
  const cJSON *ext = gl_get(jm, "extensions");
  double strength = gl_num(gl_get(ext, "KHR_materials_emissive_strength"), "emissiveStrength", 1);
  double col[3] = {gl_clamp(base.r, 0, 1), gl_clamp(base.g, 0, 1), gl_clamp(base.b, 0, 1)};
  double e[3] = {gl_clamp(em.r * strength, 0, SC_RADIANCE_MAX),
                 gl_clamp(em.g * strength, 0, SC_RADIANCE_MAX),
                 gl_clamp(em.b * strength, 0, SC_RADIANCE_MAX)};
  double alpha = gl_clamp((double)rough * rough, 1e-4, 1);
  cJSON *o = cJSON_CreateObject();
  if (!o) return sc_nomem(c);
  cJSON_AddStringToObject(o, "name", name);
  if (e[0] > 0 || e[1] > 0 || e[2] > 0) {
    cJSON_AddStringToObject(o, "type", "emitter");
    cJSON_AddItemToObject(o, "radiance", gl_vec(e, 3));
  } else if (trans > 0) {
    int rough_t = rough > GL_ROUGH_DIELECTRIC;
    cJSON_AddStringToObject(o, "type", rough_t ? "cook_torrance" : "dielectric");
    cJSON_AddNumberToObject(o, "ior_inside", gl_clamp(ior, 1, 4));
    cJSON_AddItemToObject(o, "tint", gl_vec(col, 3));
    if (rough_t) cJSON_AddNumberToObject(o, "roughness", alpha);
  } else if (metal >= 0.5) {
    cJSON_AddStringToObject(o, "type", "cook_torrance");
    cJSON_AddNumberToObject(o, "roughness", alpha);
    cJSON_AddNumberToObject(o, "ior_inside", 4);
    cJSON_AddBoolToObject(o, "transmission", 0);
    cJSON_AddItemToObject(o, "tint", gl_vec(col, 3));
  } else {
    cJSON_AddStringToObject(o, "type", "lambert");
    cJSON_AddItemToObject(o, "albedo", gl_vec(col, 3));
  }
  *out = o;
  const char *ignored[4];
  int ni = 0;
  if (aiGetMaterialTextureCount(m, aiTextureType_BASE_COLOR) ||
      aiGetMaterialTextureCount(m, aiTextureType_DIFFUSE))
    ignored[ni++] = "its base colour texture (the base colour factor is used)";
  if (base.a < 1 || (cJSON_IsString(gl_get(jm, "alphaMode")) &&
                     strcmp(gl_get(jm, "alphaMode")->valuestring, "OPAQUE")))
    ignored[ni++] = "alpha (rendered opaque)";
  if (gl_get(ext, "KHR_materials_volume"))
    ignored[ni++] = "KHR_materials_volume (no absorption inside)";
  for (int i = 0; i < ni; ++i)
    TRY(sc_warn(c, sh, p, "'%s': material '%s': %s is not supported", file, name, ignored[i]));
  return 0;
}

/* The camera of the file (its first) into root.camera, and a film when root has none. */
static int gl_camera(sc_ctx *c, cJSON *root, const cJSON *sh, const sc_path *p, const char *file,
                     const struct aiScene *sc, const cJSON *gj) {
  const cJSON *jcam = cJSON_GetArrayItem(gl_get(gj, "cameras"), 0); /* perspective: checked */
  if (!sc->mNumCameras)
    return sc_fail(c, sh, p, "'%s' has no camera and the scene gives none (add a camera in "
                   "Blender, or a \"camera\" object)", file);
  const struct aiCamera *cam = sc->mCameras[0];
  double w[3][4];
  if (sc_gltf_world(sc, cam->mName.data, w))
    return sc_fail(c, sh, p, "'%s': camera '%s' is on no node", file, cam->mName.data);
  const double fwd0[3] = {0, 0, -1}, up0[3] = {0, 1, 0};
  double pos[3] = {w[0][3], w[1][3], w[2][3]}, fwd[3], up[3], at[3];
  gl_dir(w, fwd0, fwd);
  gl_dir(w, up0, up);
  if (!wl_v3_normalize(fwd) || !wl_v3_normalize(up))
    return sc_fail(c, sh, p, "'%s': camera '%s' has a singular transform", file, cam->mName.data);
  for (int k = 0; k < 3; ++k) at[k] = pos[k] + fwd[k];
  const cJSON *persp = gl_get(jcam, "perspective");
  double aspect = gl_num(persp, "aspectRatio", cam->mAspect > 0 ? cam->mAspect : 4.0 / 3.0);
  double yfov = gl_num(persp, "yfov", cam->mAspect > 0 ? cam->mHorizontalFOV / cam->mAspect
                                                        : cam->mHorizontalFOV);
  cJSON *o = cJSON_CreateObject();
  if (!o) return sc_nomem(c);
  cJSON_AddItemToObject(o, "position", gl_vec(pos, 3));
  cJSON_AddItemToObject(o, "look_at", gl_vec(at, 3));
  cJSON_AddItemToObject(o, "up", gl_vec(up, 3));
  cJSON_AddNumberToObject(o, "fov_deg", yfov * 180 / WL_PI);
  cJSON_AddItemToObject(root, "camera", o);
  if (!sc_get(root, "film")) {
    cJSON *f = cJSON_CreateObject();
    if (!f) return sc_nomem(c);
    double h = floor(GL_FILM_WIDTH / gl_clamp(aspect, 1.0 / 16, 16) + 0.5);
    cJSON_AddNumberToObject(f, "width", GL_FILM_WIDTH);
    cJSON_AddNumberToObject(f, "height", h < 1 ? 1 : h);
    cJSON_AddNumberToObject(f, "spp", GL_FILM_SPP);
    cJSON_AddItemToObject(root, "film", f);
  }
  return 0;
}

/* The file's punctual lights, appended to arr. */
static int gl_lights(sc_ctx *c, cJSON *arr, const cJSON *sh, const sc_path *p, const char *file,
                     const struct aiScene *sc) {
  for (unsigned i = 0; i < sc->mNumLights; ++i) {
    const struct aiLight *l = sc->mLights[i];
    const char *nm = l->mName.data;
    if (l->mType == aiLightSource_SPOT)
      return sc_fail(c, sh, p, "'%s': light '%s' is a spot light, not supported (use a point "
                     "light or an emissive mesh)", file, nm);
    if (l->mType != aiLightSource_POINT && l->mType != aiLightSource_DIRECTIONAL)
      return sc_fail(c, sh, p, "'%s': light '%s': only point and directional lights are "
                     "supported", file, nm);
    double w[3][4];
    if (sc_gltf_world(sc, nm, w))
      return sc_fail(c, sh, p, "'%s': light '%s' is on no node", file, nm);
    double rgb[3] = {gl_clamp(l->mColorDiffuse.r, 0, SC_RADIANCE_MAX),
                     gl_clamp(l->mColorDiffuse.g, 0, SC_RADIANCE_MAX),
                     gl_clamp(l->mColorDiffuse.b, 0, SC_RADIANCE_MAX)};
    cJSON *o = cJSON_CreateObject();
    if (!o) return sc_nomem(c);
    cJSON_AddItemToArray(arr, o);
    if (l->mType == aiLightSource_POINT) {
      double pos[3] = {w[0][3], w[1][3], w[2][3]};
      cJSON_AddStringToObject(o, "type", "point");
      cJSON_AddItemToObject(o, "position", gl_vec(pos, 3));
      cJSON_AddItemToObject(o, "intensity", gl_vec(rgb, 3));
    } else {
      const double z[3] = {0, 0, 1}; /* the light shines down -Z: the sun is towards +Z */
      double d[3];
      gl_dir(w, z, d);
      if (!wl_v3_normalize(d))
        return sc_fail(c, sh, p, "'%s': light '%s' has a singular transform", file, nm);
      cJSON_AddStringToObject(o, "type", "sun");
      cJSON_AddItemToObject(o, "direction", gl_vec(d, 3));
      cJSON_AddItemToObject(o, "irradiance", gl_vec(rgb, 3));
    }
  }
  return 0;
}

/* Rewrites the gltf shape sh (shapes[i], path p) in place. */
static int gl_expand_shape(sc_ctx *c, cJSON *root, cJSON *sh, const sc_path *p) {
  static const char *const keys[] = {"type", "name", "file", "lights", "camera", NULL};
  TRY(sc_keys(c, sh, p, keys));
  const char *file, *sname;
  int use_lights, use_camera;
  TRY(sc_field_str(c, sh, p, "file", 1, WL_PATH_MAX - 1, NULL, &file));
  TRY(sc_field_str(c, sh, p, "name", 1, WL_SCENE_NAME_MAX - 1, "gltf", &sname));
  TRY(sc_field_bool(c, sh, p, "lights", 1, &use_lights));
  TRY(sc_field_bool(c, sh, p, "camera", 1, &use_camera));
  char full[2 * WL_PATH_MAX + 2], why[300];
  int k = file[0] == '/' || !c->base_dir || !c->base_dir[0] || !strcmp(c->base_dir, ".")
              ? snprintf(full, sizeof full, "%s", file)
              : snprintf(full, sizeof full, "%s/%s", c->base_dir, file);
  sc_path fp = sc_key(p, "file");
  const cJSON *fnode = sc_get(sh, "file");
  if (k < 0 || (size_t)k >= sizeof full) return sc_fail(c, fnode, &fp, "path too long");
  cJSON *gj = NULL; /* the whole file checked before Assimp sees it (gltf_check.c) */
  if (sc_gltf_check(full, &gj, why, sizeof why))
    return sc_fail(c, fnode, &fp, "'%s': %s", full, why);
  const cJSON *jt = gl_get(cJSON_GetArrayItem(gl_get(gj, "cameras"), 0), "type");
  if (use_camera && !sc_get(root, "camera") && cJSON_IsString(jt) &&
      strcmp(jt->valuestring, "perspective")) { /* before Assimp, which may refuse it first */
    int rc = sc_fail(c, fnode, &fp, "'%s': camera 0 is %s; only perspective cameras are "
                     "supported", full, jt->valuestring);
    cJSON_Delete(gj);
    return rc;
  }
  const struct aiScene *sc = aiImportFile(full, 0);
  if (!sc || !sc->mRootNode || (sc->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    const char *msg = aiGetErrorString();
    int rc = sc_fail(c, fnode, &fp, "cannot read '%s': %s", full,
                     msg && msg[0] ? msg : "incomplete scene");
    if (sc) aiReleaseImport(sc);
    cJSON_Delete(gj);
    return rc;
  }
  int rc = 0;
  cJSON *mats = cJSON_GetObjectItemCaseSensitive(root, "materials"), *names = NULL;
  if (!mats) cJSON_AddItemToObject(root, "materials", mats = cJSON_CreateArray());
  if (!mats || !cJSON_IsArray(mats)) {
    rc = mats ? 0 : sc_nomem(c); /* not an array: sc_materials says so */
    goto done;
  }
  if (!(names = cJSON_CreateArray())) {
    rc = sc_nomem(c);
    goto done;
  }
  const cJSON *jmats = gl_get(gj, "materials");
  unsigned nmat = 0; /* up to the last one a mesh uses: Assimp appends an unused default */
  for (unsigned m = 0; m < sc->mNumMeshes; ++m)
    if (sc->mMeshes[m]->mMaterialIndex >= nmat) nmat = sc->mMeshes[m]->mMaterialIndex + 1;
  if (nmat > sc->mNumMaterials) nmat = sc->mNumMaterials;
  for (unsigned i = 0; i < nmat && !rc; ++i) {
    struct aiString an;
    char name[WL_SCENE_NAME_MAX];
    if (aiGetMaterialString(sc->mMaterials[i], AI_MATKEY_NAME, &an) != AI_SUCCESS)
      an.data[0] = 0, an.length = 0;
    char full_name[WL_SCENE_NAME_MAX + 16 + sizeof an.data];
    snprintf(full_name, sizeof full_name, "%s#%u:%s", sname, i, an.data);
    size_t nl = strlen(full_name) < sizeof name - 1 ? strlen(full_name) : sizeof name - 1;
    memcpy(name, full_name, nl); /* truncated to a material name's 63 bytes */
    name[nl] = 0;
    cJSON *mo = NULL;
    rc = gl_material(c, sh, p, full, sc->mMaterials[i], cJSON_GetArrayItem(jmats, (int)i), name,
                     &mo);
    if (mo) cJSON_AddItemToArray(mats, mo);
    cJSON_AddItemToArray(names, cJSON_CreateString(name));
  }
  cJSON *skip = rc ? NULL : cJSON_CreateArray();
  if (!rc && !skip) rc = sc_nomem(c);
  if (!rc) rc = sc_gltf_oceans(c, root, sh, p, full, gj, sc, names, skip); /* gltf_ocean.c */
  if (!rc && use_lights && sc->mNumLights) {
    cJSON *arr = cJSON_GetObjectItemCaseSensitive(root, "lights");
    if (!arr) cJSON_AddItemToObject(root, "lights", arr = cJSON_CreateArray());
    if (!arr) rc = sc_nomem(c);
    else if (cJSON_IsArray(arr)) rc = gl_lights(c, arr, sh, p, full, sc);
  }
  if (!rc && use_camera && !sc_get(root, "camera")) rc = gl_camera(c, root, sh, p, full, sc, gj);
  if (!rc) { /* the shape becomes a mesh with the file's materials */
    cJSON_ReplaceItemInObjectCaseSensitive(sh, "type", cJSON_CreateString("mesh"));
    cJSON_DeleteItemFromObjectCaseSensitive(sh, "lights");
    cJSON_DeleteItemFromObjectCaseSensitive(sh, "camera");
    const cJSON *first = cJSON_GetArrayItem(names, 0);
    cJSON_AddStringToObject(sh, "material", first ? first->valuestring : "");
    cJSON_AddItemToObject(sh, "file_materials", names);
    names = NULL;
    if (skip->child) cJSON_AddItemToObject(sh, "skip_nodes", skip), skip = NULL;
  }
  cJSON_Delete(skip);
done:
  cJSON_Delete(names);
  aiReleaseImport(sc);
  cJSON_Delete(gj);
  return rc;
}

int sc_gltf_expand(sc_ctx *c, cJSON *root) {
  cJSON *arr = cJSON_GetObjectItemCaseSensitive(root, "shapes");
  if (!cJSON_IsArray(arr)) return 0; /* sc_shapes reports it */
  sc_path r = sc_root(), ps = sc_key(&r, "shapes");
  size_t i = 0;
  for (cJSON *sh = arr->child; sh; sh = sh->next, ++i) {
    const cJSON *t = sc_get(sh, "type");
    if (!cJSON_IsString(t) || strcmp(t->valuestring, "gltf")) continue;
    sc_path p = sc_idx(&ps, i);
    TRY(gl_expand_shape(c, root, sh, &p));
  }
  return 0;
}
