/* media.h: homogeneous participating media (OpenCL C 1.2, device only). The model, the
 * estimators and what the integrators must do with them: docs/media.md.
 *
 *  - Transmittance e^{-sigma_t d} per channel (media_transmittance).
 *  - Henyey-Greenstein phase function: value, pdf (= value), sampling (media_hg_*,
 *    media_phase_*).
 *  - Free-flight distance sampling in a chromatic medium by one-sample MIS over the three
 *    channels (media_sample_distance), albedo and its Russian roulette (media_rr_*).
 *  - Points on a segment for in-scattering: stratified, truncated exponential, and Kulla &
 *    Fajardo's equiangular sampling towards a point light (media_segment_*,
 *    media_equiangular_*).
 *
 * Direction conventions (every function here):
 *  - "Propagation" directions (dir_in, dir_out, dir) point the way light or a traced ray
 *    travels. The scattering angle theta is the angle between the arriving and the leaving
 *    propagation directions: cos theta = dot(dir_in, dir_out); theta = 0 is straight on.
 *  - The pbrt-style pair (wo, wi) both point AWAY from the scattering point: wo towards the
 *    previous vertex (the camera side), wi towards the next one (the light side). Light
 *    travels along -wi, then along wo, so cos theta = -dot(wo, wi). A camera ray arriving with
 *    direction d has wo = -d, and a sampled wi is the next ray's direction.
 *  - g > 0 scatters forward: the new direction stays close to the arriving one.
 *  All directions are unit vectors.
 *
 * Numerical rules (tested in tests/test_media.c): sigma_t from 0 (vacuum, in any channel) up
 * to WL_MEDIUM_SIGMA_MAX per metre and distances from 0 to 1e6 m or +INF give finite results:
 * no 0*INF, no INF/INF, no overflow. NaN inputs are not guarded (the host rejects them).
 * HG is finite for every |g| < 1 (down to 1 - |g| = 2^-24, where the peak is ~5e13 / sr) and
 * |g| >= 1 is a delta lobe: sampling returns the arriving direction (g = 1) or its opposite
 * (g = -1) with pdf 0, the value is 0 (no light can be found by next-event estimation).
 *
 * Callers include shared/wl_types.h (through wl_media_types.h) and nothing else is needed.
 */
#ifndef WL_MEDIA_H
#define WL_MEDIA_H
#include "shared/wl_math.h"
#include "shared/sampling.h"
#include "shared/wl_media_types.h"

#define WL_INV_4PI 0.07957747154594766788f

/* ---- coefficients ---- */

static inline float3 media_sigma_a(wl_medium m) { return (float3)(m.sigma_a.x, m.sigma_a.y, m.sigma_a.z); }
static inline float3 media_sigma_s(wl_medium m) { return (float3)(m.sigma_s.x, m.sigma_s.y, m.sigma_s.z); }
static inline float3 media_sigma_t(wl_medium m) { return media_sigma_a(m) + media_sigma_s(m); }

/* e^{-sigma_t d} per channel; a channel with sigma_t <= 0 gives 1 for every d (even +INF),
 * d = 0 gives 1, d = +INF gives 0 where sigma_t > 0. */
static inline float3 media_tr_sigma(float3 sigma_t, float d) {
  float3 tau = select(sigma_t * d, (float3)(0.0f), sigma_t <= (float3)(0.0f));
  return exp(-tau);
}

/* Transmittance of a straight segment of length d (m) through the medium. */
static inline float3 media_transmittance(wl_medium m, float d) {
  return media_tr_sigma(media_sigma_t(m), d);
}

/* Single-scattering albedo sigma_s / sigma_t per channel (0 where sigma_t = 0). */
static inline float3 media_albedo(wl_medium m) {
  float3 st = media_sigma_t(m);
  float3 ss = media_sigma_s(m);
  return select(ss / st, (float3)(0.0f), st <= (float3)(0.0f));
}

/* ---- Russian roulette on the albedo (analog photon tracing) ----
 * At a collision a photon with power beta survives (scatters) with probability
 *   P = sum_c albedo_c beta_c / sum_c beta_c   (the throughput-weighted albedo; in [0, 1])
 * and its power becomes beta * albedo / P, so the total power of a surviving photon stays
 * what it was (Jensen's rule); a grey medium gives beta unchanged. beta all 0: mean albedo. */
static inline float media_rr_prob(float3 albedo, float3 beta) {
  float3 b = fmax(beta, (float3)(0.0f));
  float s = b.x + b.y + b.z;
  float p = s > 0.0f ? dot(albedo, b) / s : wl_mean3(albedo);
  return clamp(p, 0.0f, 1.0f);
}

/* One roulette decision with uniform u: returns 1 and updates *beta when the photon scatters,
 * 0 when it is absorbed (*beta left as it was). */
static inline int media_rr_scatter(float3 *beta, float3 albedo, float u) {
  float p = media_rr_prob(albedo, *beta);
  if (!(u < p)) return 0;
  *beta = *beta * albedo / p;
  return 1;
}

/* ---- Henyey-Greenstein ----
 * p(theta) = (1 - g^2) / (4 pi (1 + g^2 - 2 g cos theta)^{3/2}) per steradian. Written with
 * a = |g|, s = sign(g) and q = 2 (1 - s cos theta) = |dir_out - s dir_in|^2 as
 *   1 + g^2 - 2 g cos theta = (1 - a)^2 + a q,
 * which has no cancellation near cos theta = s (the peak) and no division by g. */
static inline float media_hg_q(float g, float q) {
  float a = fabs(g);
  if (!(a < 1.0f)) return 0.0f; /* delta lobe */
  float om = 1.0f - a;
  float den = om * om + a * fmax(q, 0.0f);
  return WL_INV_4PI * om * (1.0f + a) / (den * sqrt(den));
}

/* HG value (= pdf) for the cosine of the scattering angle. Near the peak of a strong lobe
 * the float cosine itself is the limit (relative error up to ~3 |g| 2^-25 / (1 - |g|)^2:
 * 9 % at g = 0.999 within 1e-3 rad of the peak): prefer media_hg_eval_dir / media_phase_eval,
 * which see the small angle through |dir_out - s dir_in|^2. */
static inline float media_hg_eval(float cos_theta, float g) {
  float s = g < 0.0f ? -1.0f : 1.0f;
  return media_hg_q(g, 2.0f * (1.0f - s * cos_theta));
}

/* HG value (= pdf) between propagation directions dir_in -> dir_out (unit). */
static inline float media_hg_eval_dir(float3 dir_in, float3 dir_out, float g) {
  float s = g < 0.0f ? -1.0f : 1.0f;
  float3 v = dir_out - s * dir_in;
  return media_hg_q(g, dot(v, v));
}

/* Cosine and sine of a sampled scattering angle for uniform u in [0, 1), with the solid-angle
 * pdf in *pdf (0: delta lobe, |g| >= 1, weight 1). The textbook inversion
 *   cos = (1 + g^2 - ((1 - g^2) / (1 - g + 2 g u))^2) / (2 g)
 * rewritten for a = |g|, t = 1 - a + 2 a u as
 *   1 - cos' = (1 - a)^2 (1 - u) (1 + a + t) / t^2,   cos = s cos'
 * (exact algebra: no division by g, no cancellation at the peak; u = 0 gives the back
 * direction, u -> 1 the peak). sin = sqrt(v (2 - v)) with v = 1 - cos' keeps small angles
 * accurate to float precision. */
static inline float2 media_hg_sample_cs(float g, float u, float *pdf) {
  float a = fabs(g);
  float s = g < 0.0f ? -1.0f : 1.0f;
  if (!(a < 1.0f)) {
    *pdf = 0.0f;
    return (float2)(s, 0.0f);
  }
  float om = 1.0f - a;
  float t = om + 2.0f * a * u;
  float v = om * om * (1.0f - u) * (1.0f + a + t) / (t * t);
  v = clamp(v, 0.0f, 2.0f);
  float den = om * om + 2.0f * a * v;
  *pdf = WL_INV_4PI * om * (1.0f + a) / (den * sqrt(den));
  return (float2)(s * (1.0f - v), sqrt(fmax(0.0f, v * (2.0f - v))));
}

/* A new propagation direction for a ray arriving along dir (unit), u in [0,1)^2 (u.x the
 * angle, u.y the azimuth). *pdf: solid angle (0 for the delta lobe); the sample weight
 * value / pdf is exactly 1 (HG is sampled perfectly). */
static inline float3 media_hg_sample(float3 dir, float g, float2 u, float *pdf) {
  float2 cs = media_hg_sample_cs(g, u.x, pdf);
  float2 az = sampling_circle(u.y);
  float3 v = (float3)(cs.y * az.x, cs.y * az.y, cs.x);
  return math_to_world(v, dir);
}

/* The same in the (wo, wi) convention, both pointing away from the point: */
static inline float media_phase_eval(float3 wo, float3 wi, float g) {
  float s = g < 0.0f ? -1.0f : 1.0f;
  float3 v = wo + s * wi; /* dir_in = -wi, dir_out = wo */
  return media_hg_q(g, dot(v, v));
}
static inline float media_phase_pdf(float3 wo, float3 wi, float g) {
  return media_phase_eval(wo, wi, g);
}
/* wi for a given wo: the direction the path continues in. */
static inline float3 media_phase_sample(float3 wo, float g, float2 u, float *pdf) {
  return media_hg_sample(-wo, g, u, pdf);
}

/* ---- free-flight distance sampling, chromatic: one-sample MIS over the channels ----
 * A channel c is picked with probability p_c (media_channel_probs), then
 *   t = -ln(1 - u) / sigma_t[c]   (+INF when sigma_t[c] = 0).
 * Every channel's law is combined by the balance heuristic (one-sample MIS), i.e. the
 * estimator divides by the mixture density, so the weights below are unbiased for every
 * channel whatever p is:
 *   t <  t_max (scatter):  pdf = sum_c p_c sigma_t[c] Tr_c(t)      (density, per metre)
 *                          weight = sigma_s Tr(t) / pdf,  coll = sigma_t Tr(t) / pdf
 *   t >= t_max (pass):     t = t_max, pdf = sum_c p_c Tr_c(t_max)  (probability)
 *                          weight = coll = Tr(t_max) / pdf
 * E[weight * f(t); scatter] = integral_0^t_max sigma_s Tr(t) f(t) dt and
 * E[weight; pass] = Tr(t_max), per channel. With p_c >= 1/12 (the defensive mix) each
 * weight is at most 12 (scatter: 12 albedo_c). A medium with sigma_s = 0 in every channel
 * never scatters: the event is a pass with weight Tr(t_max), pdf 1 (no random number used).
 * Path tracing multiplies the throughput by `weight` (it contains sigma_s, the albedo);
 * analog photon tracing multiplies by `coll` and then plays media_rr_scatter. */
typedef struct {
  float3 weight; /* see above */
  float3 coll;   /* see above */
  float3 tr;     /* Tr per channel at t */
  float t;       /* distance of the event, m (t_max for a pass) */
  float pdf;     /* scatter: density of t (1/m); pass: probability of passing */
  int scattered; /* 1: a scattering (real) collision at t < t_max; 0: passed to t_max */
  int channel;   /* the channel whose law drew t (-1: no sample was drawn) */
} media_event;

/* Channel probabilities: 3/4 in proportion to max(w, 0) (the path throughput, "hero"
 * selection as in pbrt-v3/v4's spectral MIS) plus 1/4 uniform, so every p_c >= 1/12;
 * uniform when w is 0 (or w = (1,1,1)). */
static inline float3 media_channel_probs(float3 w) {
  float3 b = fmax(w, (float3)(0.0f));
  float s = b.x + b.y + b.z;
  if (!(s > 0.0f) || !isfinite(s)) return (float3)(1.0f / 3.0f);
  return b * (0.75f / s) + (float3)(0.25f / 3.0f);
}

/* Density of a scattering event at t (the `pdf` of a scatter) for channel weights chan_w. */
static inline float media_distance_pdf(wl_medium m, float3 chan_w, float t) {
  float3 st = media_sigma_t(m);
  return dot(media_channel_probs(chan_w), st * media_tr_sigma(st, t));
}

/* Probability of passing a segment of length t_max (the `pdf` of a pass). */
static inline float media_pass_prob(wl_medium m, float3 chan_w, float t_max) {
  return dot(media_channel_probs(chan_w), media_tr_sigma(media_sigma_t(m), t_max));
}

/* Samples the next collision along a segment of length t_max (may be +INF) with uniforms
 * u.x (channel) and u.y (distance), both in [0, 1). chan_w: the path throughput (or
 * (1,1,1) for uniform channel choice). */
static inline media_event media_sample_distance(wl_medium m, float3 chan_w, float t_max,
                                                float2 u) {
  media_event e;
  float3 st = media_sigma_t(m), ss = media_sigma_s(m);
  e.channel = -1;
  if (!(ss.x > 0.0f || ss.y > 0.0f || ss.z > 0.0f)) {
    e.t = t_max;
    e.tr = media_tr_sigma(st, t_max);
    e.pdf = 1.0f;
    e.weight = e.tr;
    e.coll = e.tr;
    e.scattered = 0;
    return e;
  }
  float3 p = media_channel_probs(chan_w);
  int c = u.x < p.x ? 0 : (u.x < p.x + p.y ? 1 : 2);
  float sc = c == 0 ? st.x : (c == 1 ? st.y : st.z);
  /* -log1p(-u) in [0, 16.7) for u in [0, 1 - 2^-24] */
  float ts = sc > 0.0f ? -log1p(-fmin(u.y, 0x1.fffffep-1f)) / sc : INFINITY;
  e.channel = c;
  if (ts < t_max) {
    e.t = ts;
    e.tr = media_tr_sigma(st, ts);
    e.pdf = dot(p, st * e.tr); /* >= p_c sigma_c 2^-24 > 0 */
    float inv = e.pdf > 0.0f ? 1.0f / e.pdf : 0.0f;
    e.weight = ss * e.tr * inv;
    e.coll = st * e.tr * inv;
    e.scattered = 1;
  } else {
    e.t = t_max;
    e.tr = media_tr_sigma(st, t_max);
    e.pdf = dot(p, e.tr); /* >= p_c Tr_c(t_max) >= p_c 2^-24 when it happens */
    float inv = e.pdf > 0.0f ? 1.0f / e.pdf : 0.0f;
    e.weight = e.tr * inv;
    e.coll = e.weight;
    e.scattered = 0;
  }
  return e;
}

/* ---- points on a segment [t0, t1] of a ray, for in-scattering (t1 finite) ----
 * Each returns t and its density *pdf (per metre) on [t0, t1]; a marching estimator of
 * I = integral f(t) dt with n samples is (1/n) sum_i f(t_i) / pdf_i. */

/* Stratified: sample i of n, jittered by u in [0, 1): t in the i-th of n equal strata.
 * *pdf = 1 / (t1 - t0) (the density of the pooled n samples). */
static inline float media_segment_stratified(float t0, float t1, uint i, uint n, float u,
                                             float *pdf) {
  float len = t1 - t0;
  *pdf = len > 0.0f ? 1.0f / len : 0.0f;
  return fmin(t0 + ((float)i + u) * (len / (float)n), t1);
}

/* Truncated exponential of rate sigma (>= 0; e.g. one channel's or the mean sigma_t) on
 * [t0, t1]: pdf(t) = sigma e^{-sigma (t - t0)} / (1 - e^{-sigma (t1 - t0)}), written with
 * expm1/log1p so that sigma -> 0 tends to the uniform density (and sigma = 0 is uniform). */
static inline float media_segment_exp(float sigma, float t0, float t1, float u, float *pdf) {
  float len = t1 - t0;
  if (!(len > 0.0f)) {
    *pdf = 0.0f;
    return t0;
  }
  float x = sigma * len;
  if (!(x > 1e-7f)) { /* uniform to float precision */
    *pdf = 1.0f / len;
    return t0 + u * len;
  }
  float mass = -expm1(-x); /* 1 - e^{-x} in (0, 1] */
  float s = -log1p(-u * mass) / sigma;
  s = fmin(s, len);
  *pdf = sigma * exp(-sigma * s) / mass;
  return t0 + s;
}

static inline float media_segment_exp_pdf(float sigma, float t0, float t1, float t) {
  float len = t1 - t0;
  if (!(len > 0.0f) || t < t0 || t > t1) return 0.0f;
  float x = sigma * len;
  if (!(x > 1e-7f)) return 1.0f / len;
  return sigma * exp(-sigma * (t - t0)) / -expm1(-x);
}

/* Equiangular sampling (Kulla & Fajardo 2012, "Importance Sampling Techniques for Path
 * Tracing in Participating Media") of t in [t0, t1] on the ray o + t d (d unit) towards a
 * point light at p: pdf(t) proportional to 1 / |o + t d - p|^2. Setup once per segment:
 *   eq = (delta, D, theta_a, theta_b): delta = dot(p - o, d) (the ray's closest point to p),
 *   D = its distance from p (floored at 1e-6 (t1 - t0) so a light on the ray line stays
 *   finite: any D > 0 gives a valid density, only the variance depends on it),
 *   theta_{a,b} = atan((t_{0,1} - delta) / D). */
static inline float4 media_equiangular_setup(float3 o, float3 d, float t0, float t1, float3 p) {
  float3 op = p - o;
  float delta = dot(op, d);
  float3 perp = op - delta * d;
  float dist = fmax(length(perp), fmax(1e-6f * (t1 - t0), 1e-30f));
  return (float4)(delta, dist, atan2(t0 - delta, dist), atan2(t1 - delta, dist));
}

/* t = delta + D tan(mix(theta_a, theta_b, u)), clamped to [t0, t1];
 * *pdf = D / ((theta_b - theta_a) (D^2 + (t - delta)^2)). */
static inline float media_equiangular_sample(float4 eq, float t0, float t1, float u,
                                             float *pdf) {
  float th = mix(eq.z, eq.w, u);
  float t = clamp(eq.x + eq.y * tan(th), t0, t1);
  float h = t - eq.x;
  float span = eq.w - eq.z;
  *pdf = span > 0.0f ? eq.y / (span * (eq.y * eq.y + h * h)) : 0.0f;
  return t;
}

static inline float media_equiangular_pdf(float4 eq, float t0, float t1, float t) {
  if (t < t0 || t > t1) return 0.0f;
  float h = t - eq.x, span = eq.w - eq.z;
  return span > 0.0f ? eq.y / (span * (eq.y * eq.y + h * h)) : 0.0f;
}

#endif
