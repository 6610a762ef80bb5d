/* sky.h: the Preetham daylight sky on the device (WL_FEAT_SKY), evaluated for rays that
 * escape the scene and for next-event samples of the environment.
 *
 * The host (host/sky.c, wl_sky_pack) writes a block of WL_SKY_BLOCK floats behind the light
 * cdf in the light_cdf buffer: the sun direction, the radiance scale, and for each of the
 * luminance Y and the chromaticities x, y the Perez coefficients A..E and c_z / F(0,
 * theta_s). sky_radiance gives c = that times F(theta, gamma) = (1 + A e^{B/cos theta})
 * (1 + C e^{D gamma} + E cos^2 gamma), then xyY -> XYZ -> linear sRGB (IEC 61966-2-1),
 * clamped at 0; below the horizon (dir.y <= 0) it is 0. host/sky.h states the model, the
 * units and the dark below the horizon; tests/test_sky.c checks this against the paper's
 * closed forms. Include after shared/wl_math.h; nothing else.
 */
#ifndef WL_SKY_DEVICE_H
#define WL_SKY_DEVICE_H

#define WL_SKY_BLOCK 24

/* The sky block of the light_cdf buffer (behind the num_lights cdf entries). */
static inline __global const float *sky_block(__global const float *cdf, uint num_lights) {
  return cdf + max(num_lights, 1u); /* the cdf has one entry at least */
}

/* Perez et al.'s F for coefficients p[0..4] at cos theta ct and sun angle gamma (cos cg). */
static inline float sky_perez(__global const float *p, float ct, float gamma, float cg) {
  return (1.0f + p[0] * exp(p[1] / ct)) * (1.0f + p[2] * exp(p[3] * gamma) + p[4] * cg * cg);
}

/* The sky's radiance towards unit dir (0 below the horizon). */
static inline float3 sky_radiance(__global const float *blk, float3 dir) {
  float ct = dir.y;
  if (!(ct > 0.0f)) return (float3)(0.0f);
  float cg = clamp(dot(dir, (float3)(blk[0], blk[1], blk[2])), -1.0f, 1.0f);
  float gamma = acos(cg);
  float lum = blk[9] * sky_perez(blk + 4, ct, gamma, cg);
  float x = blk[15] * sky_perez(blk + 10, ct, gamma, cg);
  float y = blk[21] * sky_perez(blk + 16, ct, gamma, cg);
  if (!(lum > 0.0f) || !(y > 0.0f)) return (float3)(0.0f);
  float yw = lum * blk[3];
  float3 xyz = (float3)(x / y * yw, yw, (1.0f - x - y) / y * yw);
  float3 rgb = (float3)(dot((float3)(3.2404542f, -1.5371385f, -0.4985314f), xyz),
                        dot((float3)(-0.9692660f, 1.8760108f, 0.0415560f), xyz),
                        dot((float3)(0.0556434f, -0.2040259f, 1.0572252f), xyz));
  return fmax(rgb, (float3)(0.0f));
}

#endif
