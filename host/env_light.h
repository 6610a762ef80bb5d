/* env_light.h: what follows the light cdf in the light_cdf buffer: the sky's parameter
 * block (WL_SKY_BLOCK floats, host/sky.h, when the background is the sky).
 *
 * Layout behind the max(num_lights, 1) cdf entries (kernels/shared/sky.h reads it):
 *   [sky block, when s->sky.on]
 * Contract: wl_env_tail allocates *tail (free() it; NULL with *n = 0 when there is nothing)
 * and returns CL_SUCCESS, WL_ERR_SCENE (the model refused the scene's sky; logged) or
 * WL_ERR_NOMEM. */
#ifndef WL_ENV_LIGHT_H
#define WL_ENV_LIGHT_H
#include <stddef.h>
#include "scene.h"

cl_int wl_env_tail(const wl_scene *s, float **tail, size_t *n);

#endif
