/* fuzz_scene.c: libFuzzer harness for the scene loader (host/scene.c): any bytes as a scene
 * file, with and without a --set override. The loader must return 0 or an error with a
 * message, never crash, leak or read out of bounds (built with ASan + UBSan by make fuzz).
 * Mesh references resolve against tests/scenes, so the corpus can reach Assimp too. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "scene.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  char *json = malloc(size + 1);
  if (!json) return 0;
  memcpy(json, data, size);
  json[size] = 0;
  wl_scene sc;
  char err[1024];
  /* the first line may hold an override, so the fuzzer explores --set paths as well */
  const char *sets[1];
  int nsets = 0;
  char *nl = memchr(json, '\n', size);
  char set[256] = "";
  if (size > 2 && json[0] == '#' && nl && (size_t)(nl - json) < sizeof set) {
    memcpy(set, json + 1, (size_t)(nl - json) - 1);
    set[nl - json - 1] = 0;
    sets[0] = set;
    nsets = 1;
  }
  if (wl_scene_load_string(json, "fuzz.json", "tests/scenes", sets, nsets, &sc, err,
                           sizeof err) == 0) {
    wl_scene_free(&sc);
  } else if (!err[0]) {
    abort(); /* every refusal must say why */
  }
  free(json);
  return 0;
}
