/* env_light.h: what follows the light cdf in the light_cdf buffer: the sky's parameter
 * block, and the environment's sampling table when it is a light of next-event estimation.
 *
 * Layout behind the max(num_lights, 1) cdf entries:
 *   [sky block: WL_SKY_BLOCK floats (host/sky.h, kernels/shared/sky.h), when s->sky.on]
 *   [table: wl_env_table_floats(res) floats (kernels/shared/env.h), when s->env.sample, the
 *    integrator is pt and lights[s->env.light] is the WL_LIGHT_ENV]
 * The table is a piecewise-constant distribution over res[0] x res[1] cells of longitude
 * phi = atan2(z, x) and zenith angle theta: a cell's weight is the environment's mean
 * radiance over it (2 x 2 points; the channels' mean; an image is read again here, nearest
 * texel) plus 1e-3 of the mean where the radiance may be positive (every cell of an image,
 * the sky's above the horizon), times sin theta (so that sampling follows radiance per solid
 * angle). It shapes the pdf only: samples carry the environment's own radiance.
 * The WL_LIGHT_ENV's power for the light selection is the larger irradiance of an up- and
 * a down-facing plane (only the up one for the sky) times pi R^2, R half the diagonal of the
 * bounds, as a sun's.
 * Contract: wl_env_tail allocates *tail (free() it; NULL with *n = 0 when there is nothing),
 * writes the environment light's power (0 without one) and returns CL_SUCCESS, WL_ERR_SCENE
 * (the model refused the scene's sky), WL_ERR_IO (the image could not be read) or
 * WL_ERR_NOMEM; failures are logged. */
#ifndef WL_ENV_LIGHT_H
#define WL_ENV_LIGHT_H
#include <stddef.h>
#include "scene.h"

cl_int wl_env_tail(const wl_scene *s, float **tail, size_t *n, double *env_power);
/* Floats of the table of w x h cells (header, marginal and conditional cdfs). */
size_t wl_env_table_floats(int w, int h);

#endif
