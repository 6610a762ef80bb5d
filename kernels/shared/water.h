/* water.h: interface optics: exact unpolarised Fresnel reflectance for dielectrics, Snell
 * refraction with total internal reflection. Angles are given by cosines; every function is
 * finite for cos in [0,1] including grazing (cos -> 0) and the critical angle. */
#ifndef WL_WATER_H
#define WL_WATER_H

/* Fresnel reflectance for light going from index eta_i to eta_t, with cos_i = |cos| of the
 * angle of incidence on the eta_i side. Returns 1 under total internal reflection and writes
 * the transmitted cosine (0 under TIR) to *cos_t. */
static inline float water_fresnel(float cos_i, float eta_i, float eta_t, float *cos_t) {
  cos_i = clamp(cos_i, 0.0f, 1.0f);
  float eta = eta_i / eta_t;
  /* cos^2 t = 1 - eta^2 sin^2 i written as (1 - eta^2) + eta^2 cos^2 i: exact for eta = 1 and
   * without the cancellation of 1 - sin^2 at grazing incidence */
  float cos2_t = fma(eta * eta, cos_i * cos_i, 1.0f - eta * eta);
  if (cos2_t <= 0.0f) { *cos_t = 0.0f; return 1.0f; }
  float ct = sqrt(cos2_t);
  *cos_t = ct;
  float rs = (eta_i * cos_i - eta_t * ct) / (eta_i * cos_i + eta_t * ct);
  float rp = (eta_t * cos_i - eta_i * ct) / (eta_t * cos_i + eta_i * ct);
  float r = 0.5f * (rs * rs + rp * rp);
  return (eta_i * cos_i + eta_t * ct) > 0.0f ? clamp(r, 0.0f, 1.0f) : 1.0f;
}

/* Mirror of w (pointing away from the surface) about unit m. */
static inline float3 water_reflect(float3 w, float3 m) { return 2.0f * dot(w, m) * m - w; }

/* Refracts w (pointing away from the surface, on the side m points to, so dot(w,m) > 0)
 * through m with relative index eta = eta_i / eta_t; cos_t from water_fresnel. Returns the
 * transmitted direction, pointing away on the other side. */
static inline float3 water_refract(float3 w, float3 m, float eta, float cos_t) {
  float c = dot(w, m);
  return normalize(-eta * w + (eta * c - cos_t) * m);
}
#endif
