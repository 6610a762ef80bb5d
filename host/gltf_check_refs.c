/* gltf_check_refs.c: the glTF check's second half (gltf_check.c has the rules): the node
 * graph and scenes, cameras, materials and textures, images, skins, animations and the
 * KHR_lights_punctual lights, each reference checked against the array it names. */
#define _XOPEN_SOURCE 700
#include "gltf_check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------ nodes and scenes */

int gc_nodes(gc_ctx *g) {
  const cJSON *a = gc_get(g->j, "nodes");
  int n = gc_count(g, "nodes"), nl = cJSON_GetArraySize(gc_get(gc_get(gc_get(g->j, "extensions"),
                                                                "KHR_lights_punctual"), "lights"));
  long *parent = malloc((size_t)(n ? n : 1) * sizeof *parent);
  if (!parent) return gc_fail(g, "nodes: out of memory");
  for (int i = 0; i < n; ++i) parent[i] = -1;
  int rc = 0, i = 0;
  for (const cJSON *nd = a ? a->child : NULL; nd && !rc; nd = nd->next, ++i) {
    char at[48];
    long r;
    snprintf(at, sizeof at, "nodes[%d]", i);
    rc = gc_ref(g, nd, at, "mesh", "meshes", 0, &r) || gc_ref(g, nd, at, "camera", "cameras", 0, &r) ||
         gc_ref(g, nd, at, "skin", "skins", 0, &r) || gc_numbers(g, nd, at, "matrix", 16) ||
         gc_numbers(g, nd, at, "translation", 3) || gc_numbers(g, nd, at, "rotation", 4) ||
         gc_numbers(g, nd, at, "scale", 3);
    const cJSON *lp = gc_get(gc_get(nd, "extensions"), "KHR_lights_punctual");
    if (!rc && lp) {
      double li;
      char q[96];
      snprintf(q, sizeof q, "%s.extensions.KHR_lights_punctual", at);
      rc = nl ? gc_int(g, lp, q, "light", 0, nl - 1, -1, &li)
              : gc_fail(g, "%s.light: the file defines no KHR_lights_punctual lights", q);
    }
    const cJSON *ch = gc_get(nd, "children");
    if (!rc && ch && !cJSON_IsArray(ch)) rc = gc_fail(g, "%s.children: expected an array", at);
    int k = 0;
    for (const cJSON *c = ch ? ch->child : NULL; c && !rc; c = c->next, ++k) {
      double d = cJSON_IsNumber(c) ? c->valuedouble : -1;
      if (!(d >= 0 && d < n && d == floor(d)))
        rc = gc_fail(g, "%s.children[%d]: not an index of nodes (%d entries)", at, k, n);
      else if ((long)d == i)
        rc = gc_fail(g, "%s.children[%d]: a node cannot be its own child", at, k);
      else if (parent[(long)d] >= 0)
        rc = gc_fail(g, "%s.children[%d]: nodes[%.0f] is already a child of nodes[%ld]: the "
                     "nodes must form a tree", at, k, d, parent[(long)d]);
      else
        parent[(long)d] = i;
    }
  }
  for (int s = 0; s < n && !rc; ++s) { /* each node's ancestors: a cycle never ends */
    int depth = 0;
    for (long p = parent[s]; p >= 0 && depth <= GC_MAX_DEPTH; p = parent[p]) ++depth;
    if (depth > GC_MAX_DEPTH)
      rc = gc_fail(g, "nodes[%d]: the node hierarchy is cyclic or deeper than %d levels", s,
                   GC_MAX_DEPTH);
  }
  const cJSON *scenes = gc_get(g->j, "scenes");
  int si = 0;
  for (const cJSON *sc = scenes ? scenes->child : NULL; sc && !rc; sc = sc->next, ++si) {
    const cJSON *roots = gc_get(sc, "nodes");
    if (roots && !cJSON_IsArray(roots)) rc = gc_fail(g, "scenes[%d].nodes: expected an array", si);
    int k = 0;
    for (const cJSON *r = roots ? roots->child : NULL; r && !rc; r = r->next, ++k) {
      double d = cJSON_IsNumber(r) ? r->valuedouble : -1;
      if (!(d >= 0 && d < n && d == floor(d)))
        rc = gc_fail(g, "scenes[%d].nodes[%d]: not an index of nodes (%d entries)", si, k, n);
      else if (parent[(long)d] >= 0)
        rc = gc_fail(g, "scenes[%d].nodes[%d]: nodes[%.0f] is a child of nodes[%ld], not a root",
                     si, k, d, parent[(long)d]);
    }
  }
  free(parent);
  long def;
  return rc || gc_ref(g, g->j, "(top level)", "scene", "scenes", 0, &def);
}

/* ------------------------------------------------------------------ the rest */

int gc_cameras(gc_ctx *g) {
  const cJSON *a = gc_get(g->j, "cameras");
  int i = 0;
  for (const cJSON *c = a ? a->child : NULL; c; c = c->next, ++i) {
    const cJSON *t = gc_get(c, "type");
    const char *kind = cJSON_IsString(t) ? t->valuestring : "";
    const cJSON *pp = gc_get(c, kind);
    if ((strcmp(kind, "perspective") && strcmp(kind, "orthographic")) || !cJSON_IsObject(pp))
      return gc_fail(g, "cameras[%d]: expected type perspective or orthographic and its object", i);
    /* > 0, except an orthographic znear (>= 0) and xmag, ymag (nonzero) */
    static const char *const keys[] = {"yfov", "aspectRatio", "zfar", "znear", "xmag", "ymag", NULL};
    int ortho = !strcmp(kind, "orthographic");
    for (int k = 0; keys[k]; ++k) {
      const cJSON *v = gc_get(pp, keys[k]);
      double d = cJSON_IsNumber(v) ? v->valuedouble : NAN;
      int ok = k < 3 ? d > 0 : k == 3 ? (ortho ? d >= 0 : d > 0) : d != 0;
      if (v && !(isfinite(d) && ok))
        return gc_fail(g, "cameras[%d].%s.%s: expected a finite number %s", i, kind, keys[k],
                       k < 3 || (k == 3 && !ortho) ? "> 0" : k == 3 ? ">= 0" : "other than 0");
    }
    if (!strcmp(kind, "perspective") && !gc_get(pp, "yfov"))
      return gc_fail(g, "cameras[%d].perspective.yfov: missing", i);
  }
  return 0;
}

/* Every "...Texture" object under o (materials and their extensions) names a texture. */
static int gc_texture_refs(gc_ctx *g, const cJSON *o, const char *at, int depth) {
  if (depth > 8) return 0;
  for (const cJSON *e = cJSON_IsObject(o) ? o->child : NULL; e; e = e->next) {
    size_t l = e->string ? strlen(e->string) : 0;
    char q[160];
    snprintf(q, sizeof q, "%s.%s", at, e->string ? e->string : "?");
    long t;
    if (l >= 7 && !strcmp(e->string + l - 7, "Texture")) {
      if (!cJSON_IsObject(e)) return gc_fail(g, "%s: expected a texture object", q);
      if (gc_ref(g, e, q, "index", "textures", 1, &t)) return 1;
    } else if (cJSON_IsObject(e) && gc_texture_refs(g, e, q, depth + 1)) {
      return 1;
    }
  }
  return 0;
}

int gc_materials(gc_ctx *g) {
  const cJSON *a = gc_get(g->j, "materials");
  int i = 0;
  for (const cJSON *m = a ? a->child : NULL; m; m = m->next, ++i) {
    char at[48], q[80];
    snprintf(at, sizeof at, "materials[%d]", i);
    snprintf(q, sizeof q, "%s.pbrMetallicRoughness", at);
    if (gc_numbers(g, gc_get(m, "pbrMetallicRoughness"), q, "baseColorFactor", 4) ||
        gc_numbers(g, m, at, "emissiveFactor", 3) || gc_texture_refs(g, m, at, 0))
      return 1;
  }
  const cJSON *t = gc_get(g->j, "textures");
  i = 0;
  for (const cJSON *x = t ? t->child : NULL; x; x = x->next, ++i) {
    char at[48];
    long r;
    snprintf(at, sizeof at, "textures[%d]", i);
    if (gc_ref(g, x, at, "source", "images", 0, &r) || gc_ref(g, x, at, "sampler", "samplers", 0, &r))
      return 1;
  }
  return 0;
}

int gc_images(gc_ctx *g) {
  static const char *const types[] = {"image/png", "image/jpeg", NULL};
  const cJSON *a = gc_get(g->j, "images");
  int i = 0;
  for (const cJSON *im = a ? a->child : NULL; im; im = im->next, ++i) {
    char at[48], full[2 * WL_PATH_MAX + 2];
    long v;
    snprintf(at, sizeof at, "images[%d].uri", i);
    const cJSON *uri = gc_get(im, "uri");
    if (uri && !cJSON_IsString(uri)) return gc_fail(g, "%s: expected a string", at);
    snprintf(at, sizeof at, "images[%d]", i);
    if (gc_ref(g, im, at, "bufferView", "bufferViews", 0, &v)) return 1;
    if (!uri == (v < 0)) return gc_fail(g, "%s: expected either a uri or a bufferView", at);
    snprintf(at, sizeof at, "images[%d].uri", i);
    if (uri && (!strncmp(uri->valuestring, "data:", 5)
                    ? gc_data_uri(g, uri->valuestring, at, types, NULL, NULL)
                    : gc_uri_path(g, uri->valuestring, at, full, sizeof full)))
      return 1;
  }
  return 0;
}

int gc_skins_animations(gc_ctx *g) {
  const cJSON *a = gc_get(g->j, "skins");
  int i = 0;
  for (const cJSON *s = a ? a->child : NULL; s; s = s->next, ++i) {
    char at[48];
    long r;
    snprintf(at, sizeof at, "skins[%d]", i);
    const cJSON *joints = gc_get(s, "joints");
    if (!cJSON_IsArray(joints) || !joints->child)
      return gc_fail(g, "%s.joints: expected an array of node indices", at);
    int k = 0;
    for (const cJSON *j = joints->child; j; j = j->next, ++k) {
      double d = cJSON_IsNumber(j) ? j->valuedouble : -1;
      if (!(d >= 0 && d < gc_count(g, "nodes") && d == floor(d)))
        return gc_fail(g, "%s.joints[%d]: not an index of nodes", at, k);
    }
    if (gc_ref(g, s, at, "skeleton", "nodes", 0, &r) ||
        gc_ref(g, s, at, "inverseBindMatrices", "accessors", 0, &r))
      return 1;
    gc_accessor acc;
    if (r >= 0 && gc_accessor_get(g, r, &acc)) return 1;
    if (r >= 0 && (strcmp(acc.type, "MAT4") || acc.comp != 5126 || acc.count < k))
      return gc_fail(g, "%s.inverseBindMatrices: expected at least %d float MAT4", at, k);
  }
  a = gc_get(g->j, "animations");
  i = 0;
  for (const cJSON *an = a ? a->child : NULL; an; an = an->next, ++i) {
    const cJSON *smp = gc_get(an, "samplers"), *chs = gc_get(an, "channels");
    if (!cJSON_IsArray(smp) || !cJSON_IsArray(chs))
      return gc_fail(g, "animations[%d]: expected arrays samplers and channels", i);
    int ns = cJSON_GetArraySize(smp), k = 0;
    for (const cJSON *s = smp->child; s; s = s->next, ++k) {
      char at[64];
      long in, out;
      gc_accessor ai, ao;
      snprintf(at, sizeof at, "animations[%d].samplers[%d]", i, k);
      if (gc_ref(g, s, at, "input", "accessors", 1, &in) || gc_ref(g, s, at, "output", "accessors", 1, &out) ||
          gc_accessor_get(g, in, &ai) || gc_accessor_get(g, out, &ao))
        return 1;
      const cJSON *ip = gc_get(s, "interpolation");
      double per = cJSON_IsString(ip) && !strcmp(ip->valuestring, "CUBICSPLINE") ? 3 : 1;
      if (ai.comp != 5126 || strcmp(ai.type, "SCALAR") || ao.count < per * ai.count)
        return gc_fail(g, "%s: input must be float SCALAR and output at least %.0f x its %.0f "
                       "elements", at, per, ai.count);
    }
    k = 0;
    for (const cJSON *c = chs->child; c; c = c->next, ++k) {
      char at[64];
      double si;
      long nd;
      snprintf(at, sizeof at, "animations[%d].channels[%d]", i, k);
      if (gc_int(g, c, at, "sampler", 0, ns - 1, -1, &si)) return 1;
      snprintf(at, sizeof at, "animations[%d].channels[%d].target", i, k);
      if (gc_ref(g, gc_get(c, "target"), at, "node", "nodes", 0, &nd)) return 1;
    }
  }
  return 0;
}

int gc_lights(gc_ctx *g) {
  const cJSON *lp = gc_get(gc_get(g->j, "extensions"), "KHR_lights_punctual");
  const cJSON *a = gc_get(lp, "lights");
  if (lp && !cJSON_IsArray(a)) return gc_fail(g, "extensions.KHR_lights_punctual.lights: expected an array");
  int i = 0;
  for (const cJSON *l = a ? a->child : NULL; l; l = l->next, ++i) {
    char at[64];
    snprintf(at, sizeof at, "extensions.KHR_lights_punctual.lights[%d]", i);
    const cJSON *t = gc_get(l, "type"), *in = gc_get(l, "intensity");
    if (!cJSON_IsString(t)) return gc_fail(g, "%s.type: missing", at);
    if (gc_numbers(g, l, at, "color", 3)) return 1;
    if (in && !(cJSON_IsNumber(in) && isfinite(in->valuedouble) && in->valuedouble >= 0))
      return gc_fail(g, "%s.intensity: expected a finite number >= 0", at);
  }
  return 0;
}

