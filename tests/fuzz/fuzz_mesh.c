/* fuzz_mesh.c: libFuzzer harness for the mesh path (Assimp through host/mesh_import.c): the input
 * is written as a mesh file and loaded by a scene that references it. The first byte b is the
 * format hint: b % 3 picks .ply, .obj or glTF; for glTF, bit 2 of b / 3 makes it a .glb and
 * bit 3 loads it through a "gltf" shape (camera, lights, materials and extras, host/
 * scene_gltf.c) instead of a "mesh" shape. So 0 = .ply, 1 = .obj, 2 = .gltf mesh, 14 = .glb
 * mesh, 26 = .gltf shape, 38 = .glb shape (make fuzz writes its seeds with these). Invalid
 * files must be refused with a message (glTF ones by host/gltf_check.c before Assimp sees
 * them); non-finite positions, normals and UVs and bad indices dropped or refused; never a
 * crash. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "scene.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Assimp 5.2's importers leak on their exception paths (e.g. 1.4 KB when the ASCII PLY reader
 * throws on a malformed number, inside BaseImporter::ReadFile): not our code. Suppressing them
 * needs the allocation's full stack (Assimp has no frame pointers for the fast unwinder). The
 * slow unwinder at every allocation costs 5x on a PLY input, so make fuzz's campaign runs with
 * ASAN_OPTIONS=fast_unwind_on_malloc=1:detect_leaks=0 (which override these defaults) and then
 * a leak pass, these defaults, over the whole corpus (docs/fuzzing.md). */
const char *__asan_default_options(void);
const char *__asan_default_options(void) { return "fast_unwind_on_malloc=0"; }
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:Assimp::BaseImporter::ReadFile\n"; }

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static const char *exts[3] = {"ply", "obj", "gltf"};
  if (size < 1) return 0;
  int gltf = data[0] % 3 == 2, glb = gltf && (data[0] / 3) & 4, shape = gltf && (data[0] / 3) & 8;
  const char *ext = glb ? "glb" : exts[data[0] % 3];
  const char *dir = getenv("TMPDIR"); /* one file per process, removed after each input */
  char path[256];
  snprintf(path, sizeof path, "%s/wl_fuzz_mesh_%ld.%s", dir && *dir ? dir : "/tmp",
           (long)getpid(), ext);
  FILE *f = fopen(path, "wb");
  if (!f) return 0;
  fwrite(data + 1, 1, size - 1, f);
  fclose(f);
  char json[1024];
  snprintf(json, sizeof json,
           "{\"camera\":{\"position\":[0,0,5],\"look_at\":[0,0,0],\"fov_deg\":40},"
           "\"film\":{\"width\":8,\"height\":8},"
           "\"materials\":[{\"name\":\"m\",\"type\":\"lambert\",\"albedo\":[0.5,0.5,0.5]}],"
           "\"shapes\":[{\"type\":\"%s\",%s\"file\":\"%s\"}]}", /* gltf: no material */
           shape ? "gltf" : "mesh", shape ? "" : "\"material\":\"m\",", path);
  wl_scene sc;
  char err[1024];
  if (wl_scene_load_string(json, "fuzz.json", "/", NULL, 0, &sc, err, sizeof err) == 0) {
    for (size_t i = 0; i < sc.num_verts; ++i) { /* no NaN or Inf survives into the scene */
      for (int c = 0; c < 3; ++c)
        if (!isfinite(sc.pos[i].s[c]) || !isfinite(sc.nrm[i].s[c])) abort();
      if (sc.uv && (!isfinite(sc.uv[i].s[0]) || !isfinite(sc.uv[i].s[1]))) abort();
    }
    for (size_t i = 0; i < sc.num_tris; ++i)
      if (sc.tris[i].v0 >= sc.num_verts || sc.tris[i].v1 >= sc.num_verts ||
          sc.tris[i].v2 >= sc.num_verts)
        abort();
    wl_scene_free(&sc);
  } else if (!err[0]) {
    abort();
  }
  remove(path);
  return 0;
}
