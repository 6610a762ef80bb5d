/* env_light.c: see env_light.h. */
#include "env_light.h"

#include <stdlib.h>

#include "sky.h"
#include "wl_error.h"
#include "wl_log.h"

cl_int wl_env_tail(const wl_scene *s, float **tail, size_t *n) {
  *tail = NULL, *n = 0;
  if (!s->sky.on) return CL_SUCCESS;
  wl_sky_model m;
  if (wl_sky_setup(s->sky.turbidity, s->sky.sun_dir, &m)) {
    wl_logf("%s: background: the sky model refused turbidity %g", s->path, s->sky.turbidity);
    return WL_ERR_SCENE;
  }
  float *t = malloc(WL_SKY_BLOCK * sizeof *t);
  if (!t) return WL_ERR_NOMEM;
  wl_sky_pack(&m, s->sky.scale, t);
  *tail = t, *n = WL_SKY_BLOCK;
  return CL_SUCCESS;
}
