/* gltf_internal.h: what the glTF files of the scene loader share (not part of the API):
 *   gltf_check.c  the whole file checked with cJSON before Assimp sees it
 *   gltf_ocean.c  a mesh node marked "waterlight": {"ocean": {...}} in its glTF extras
 *                 becomes an "ocean" shape
 *   scene_gltf.c  the "gltf" shape's materials, lights, camera (and the two above)
 */
#ifndef WL_GLTF_INTERNAL_H
#define WL_GLTF_INTERNAL_H
#include <cjson/cJSON.h>
#include <stddef.h>

#include "scene_internal.h"

struct aiScene;
struct aiNode;

#define GL_MAX_JSON (64 << 20) /* bytes of a glTF file's JSON */

/* Checks the glTF 2.0 file at path (text .gltf or binary .glb) before Assimp reads it: the
 * .glb container, the JSON, every index between its arrays, the node graph (a tree at most
 * 64 deep), buffer and image URIs (data: URIs, or relative paths that resolve inside the
 * file's directory), every accessor against its buffer view and buffer, and every index
 * value of every primitive against its vertex count. 0 when sound; else 1 with one line
 * "<glTF field>: <reason>" in why. json_out (may be NULL) receives the parsed JSON, which
 * the caller deletes. */
int sc_gltf_check(const char *path, cJSON **json_out, char *why, size_t n);
/* 0 when path is not glTF-like (extension .gltf/.glb, the "glTF" magic, or JSON text) or is
 * a sound one (sc_gltf_check); 1 with the reason in why otherwise. The mesh pre-check. */
int sc_gltf_precheck(const char *path, char *why, size_t n);

/* The node named name under n (depth-first, at most 64 deep), or NULL; the world transform
 * of the node named name as the rows of a 3x4 affine (0, or -1 when there is none). */
const struct aiNode *sc_gltf_find(const struct aiNode *n, const char *name, int depth);
int sc_gltf_world(const struct aiScene *sc, const char *name, double w[3][4]);

/* The oceans the extras of gj ask for (gltf_ocean.c): each marked mesh node becomes an
 * "ocean" shape inserted into root.shapes after sh, with the node's first material (mat_names
 * [i] is the scene name of the file's material i), "y" and "extent" from the node's world
 * bounds unless the extras give them; the node's name is appended to skip (the mesh import
 * leaves it out). file is the resolved path, for messages; p is sh's path. */
int sc_gltf_oceans(sc_ctx *c, cJSON *root, cJSON *sh, const sc_path *p, const char *file,
                   const cJSON *gj, const struct aiScene *sc, const cJSON *mat_names,
                   cJSON *skip);

#endif
