/* bsdf_ref.h: double-precision reference BSDFs written from the papers, independent of
 * kernels/shared/bsdf.h, for tests/test_bsdf_ref.c and tests/test_sampling.c.
 *
 * Conventions (those of bsdf.h, which the tests check against these): the shading normal is
 * +z; directions point away from the surface; wo is the direction the path came from (the
 * viewer for camera paths), wi the one it goes to (the light). Index ior_out is on the +z
 * side, ior_in below. Every "value" is f(wo, wi) |wi.n| (bsdf_eval's f|cos|), for a white
 * tint and albedo 1 unless the caller scales it.
 *
 * Rough dielectric (Walter, Marschner, Li, Torrance 2007, EGSR, "Microfacet models for
 * refraction through rough surfaces"), with i = wi (light side, index eta_i) and
 * o = wo (view side, index eta_o):
 *   D: GGX eq. 33, Beckmann eq. 25 (both with chi+(m.n));
 *   G = G1(i, m) G1(o, m) (eq. 23, separable Smith), G1 with chi+((v.m)/(v.n)):
 *       GGX eq. 34, 2 / (1 + sqrt(1 + alpha^2 tan^2)); Beckmann: the rational approximation
 *       of eq. 27 (the form bsdf.h documents; ref_g1_beckmann_exact is eq. 26 for comparison);
 *   reflection (eq. 20): f_r = F(i, h_r) D G / (4 |i.n| |o.n|), h_r = normalize(i + o);
 *   transmission (eq. 21, radiance): f_t = |i.h||o.h| / (|i.n||o.n|) eta_o^2 (1 - F(i, h_t))
 *       D G / (eta_i (i.h) + eta_o (o.h))^2, h_t = -normalize(eta_i i + eta_o o);
 *   importance (adjoint, Veach 1997 sec. 5.2): f*(wo, wi) = f(wi, wo), i.e. eta_o^2 becomes
 *       eta_i^2 (the index on wi's side).
 *   pdf of the sampler (pick m with density D(m)(m.n), then reflect with probability
 *   P_r = F(wo.m) when both lobes are on, 1 reflect-only, 0 transmit-only):
 *   P_r D (m.n) / (4 |wo.m|) (eq. 14) and (1 - P_r) D (m.n) eta_i^2 |wi.m| / denom^2 (eq. 17).
 * Seed material (the thesis's, docs/scenes.md "seed"): ks and kts Phong lobes normalized as
 *   value = k (n+1)/(2 pi) cos^n(angle to the lobe axis), axis the mirror of wo about n (ks) or
 *   the Snell-refracted wo (kts; the mirror under total internal reflection); kd and ktd cosine
 *   lobes value = k albedo |cos|/pi on wo's side and the other; kts carries the radiance
 *   scale (eta_o/eta_t)^2 in radiance mode. */
#ifndef WL_BSDF_REF_H
#define WL_BSDF_REF_H
#include <math.h>

#define REF_PI 3.14159265358979323846

typedef struct {
  double x, y, z;
} rv3;

static inline rv3 rv(double x, double y, double z) { return (rv3){x, y, z}; }
static inline double rdot(rv3 a, rv3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline rv3 radd(rv3 a, rv3 b) { return rv(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline rv3 rscale(rv3 a, double s) { return rv(a.x * s, a.y * s, a.z * s); }
static inline rv3 rnorm(rv3 a) { return rscale(a, 1.0 / sqrt(rdot(a, a))); }

/* Unpolarised Fresnel reflectance from eta_i to eta_t at |cos_i| (Born & Wolf); 1 under TIR. */
static inline double ref_fresnel(double ci, double ei, double et) {
  double eta = ei / et, c2 = 1.0 - eta * eta * (1.0 - ci * ci);
  if (c2 <= 0.0) return 1.0;
  double ct = sqrt(c2);
  double rs = (ei * ci - et * ct) / (ei * ci + et * ct);
  double rp = (et * ci - ei * ct) / (et * ci + ei * ct);
  return 0.5 * (rs * rs + rp * rp);
}

/* D at the direction of m (any length; 0 for m.z <= 0); dist 0 GGX, 1 Beckmann. */
static inline double ref_d(int dist, double alpha, rv3 m) {
  if (m.z <= 0.0) return 0.0;
  double l2 = rdot(m, m), c2 = m.z * m.z / l2, t2 = (m.x * m.x + m.y * m.y) / (m.z * m.z);
  double a2 = alpha * alpha;
  if (dist == 1) return exp(-t2 / a2) / (REF_PI * a2 * c2 * c2);
  double q = a2 + t2;
  return a2 / (REF_PI * c2 * c2 * q * q);
}

static inline double ref_g1_beckmann_exact(double alpha, double cv) {
  double t = sqrt(1.0 - cv * cv) / cv;
  if (t <= 0.0) return 1.0;
  double a = 1.0 / (alpha * t);
  return 2.0 / (1.0 + erf(a) + exp(-a * a) / (a * sqrt(REF_PI)));
}

/* G1(v, m) with v (any length) and vm = v.m. */
static inline double ref_g1(int dist, double alpha, rv3 v, double vm) {
  if (vm * v.z <= 0.0) return 0.0;
  double t2 = (v.x * v.x + v.y * v.y) / (v.z * v.z);
  if (t2 <= 0.0) return 1.0;
  if (dist == 1) {
    double a = 1.0 / (alpha * sqrt(t2));
    if (a >= 1.6) return 1.0;
    return (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a);
  }
  return 2.0 / (1.0 + sqrt(1.0 + alpha * alpha * t2));
}

typedef struct {
  int dist;      /* 0 GGX, 1 Beckmann */
  double alpha;  /* roughness */
  double ior_in, ior_out;
  int reflect, transmit;
} ref_ct_mat;

/* Value f|wi.n| and sampler pdf of the rough dielectric; importance selects f*. */
static inline double ref_ct(const ref_ct_mat *mt, rv3 wo, rv3 wi, int importance, double *pdf) {
  *pdf = 0.0;
  /* mirror to wo's side: all quantities depend on dot products only */
  double eo = wo.z >= 0.0 ? mt->ior_out : mt->ior_in, et = wo.z >= 0.0 ? mt->ior_in : mt->ior_out;
  if (wo.z < 0.0) wo.z = -wo.z, wi.z = -wi.z;
  double co = wo.z, ci = wi.z, a = mt->alpha;
  if (co <= 0.0 || ci == 0.0) return 0.0;
  if (ci > 0.0) {
    if (!mt->reflect) return 0.0;
    rv3 h = rnorm(radd(wo, wi));
    double oh = rdot(wo, h), F = ref_fresnel(rdot(wi, h), eo, et);
    double D = ref_d(mt->dist, a, h);
    double G = ref_g1(mt->dist, a, wo, oh) * ref_g1(mt->dist, a, wi, rdot(wi, h));
    double pr = mt->transmit ? F : 1.0;
    *pdf = pr * D * h.z / (4.0 * oh);
    return F * D * G / (4.0 * co * ci) * ci;
  }
  if (!mt->transmit || eo == et) return 0.0;
  double ei = et; /* Walter's eta_i: the index on wi's side */
  rv3 h = rscale(rnorm(radd(rscale(wi, ei), rscale(wo, eo))), -1.0);
  if (h.z < 0.0) h = rscale(h, -1.0);
  double ih = rdot(wi, h), oh = rdot(wo, h);
  if (oh <= 0.0 || ih >= 0.0) return 0.0;
  double F = ref_fresnel(fabs(ih), ei, eo), Fo = ref_fresnel(oh, eo, et);
  double D = ref_d(mt->dist, a, h);
  double G = ref_g1(mt->dist, a, wo, oh) * ref_g1(mt->dist, a, wi, ih);
  double den = ei * ih + eo * oh, ex = importance ? ei : eo;
  double pr = mt->reflect ? Fo : 0.0;
  *pdf = (1.0 - pr) * D * h.z * ei * ei * fabs(ih) / (den * den);
  double f = fabs(ih) * oh / (fabs(ci) * co) * ex * ex * (1.0 - F) * D * G / (den * den);
  return f * fabs(ci);
}

typedef struct {
  double ks, kd, kts, ktd, n, ior_in, ior_out;
} ref_seed_mat;

static inline double ref_phong(double c, double n) { return c > 0.0 ? (n + 1.0) / (2.0 * REF_PI) * pow(c, n) : 0.0; }

/* Ideal transmitted direction of wo (on the +z side after mirroring) from eo to et. */
static inline rv3 ref_refract_z(rv3 wo, double eo, double et) {
  double eta = eo / et, c = wo.z, c2 = 1.0 - eta * eta * (1.0 - c * c);
  if (c2 <= 0.0) return rv(-wo.x, -wo.y, wo.z); /* TIR: the mirror */
  return rv(-eta * wo.x, -eta * wo.y, -sqrt(c2));
}

/* Seed value (albedo and tint 1) and pdf of its one-sample mixture. */
static inline double ref_seed(const ref_seed_mat *s, rv3 wo, rv3 wi, int importance, double *pdf) {
  double eo = wo.z >= 0.0 ? s->ior_out : s->ior_in, et = wo.z >= 0.0 ? s->ior_in : s->ior_out;
  if (wo.z < 0.0) wo.z = -wo.z, wi.z = -wi.z;
  double v = 0.0, p = 0.0;
  if (wi.z > 0.0) {
    rv3 r = rv(-wo.x, -wo.y, wo.z);
    double q = s->ks * ref_phong(rdot(wi, r), s->n);
    v += q, p += q;
    q = s->kd * wi.z / REF_PI;
    v += q, p += q;
  } else if (wi.z < 0.0) {
    double q = s->kts * ref_phong(rdot(wi, ref_refract_z(wo, eo, et)), s->n);
    v += q * (importance ? 1.0 : (eo / et) * (eo / et)), p += q;
    q = s->ktd * -wi.z / REF_PI;
    v += q, p += q;
  }
  *pdf = p;
  return v;
}

/* ---- directional albedo rho(wo) = integral of the value over wi, by quadrature ---- */

/* 4-point Gauss-Legendre on [0, 1]. */
static const double ref_gl_x[4] = {0.0694318442029737, 0.3300094782075719, 0.6699905217924281,
                                   0.9305681557970263};
static const double ref_gl_w[4] = {0.1739274225687269, 0.3260725774312731, 0.3260725774312731,
                                   0.1739274225687269};

/* Microfacet normal for (v, u2): u1 = v (2 - v) is the fraction of the projected area
 * integral of D(m)(m.n) inside theta_m (Walter eqs. 28 and 35 inverted: GGX
 * tan^2 = alpha^2 u1/(1-u1), Beckmann tan^2 = -alpha^2 ln(1-u1)); the v substitution (du1 =
 * 2 (1-v) dv) removes GGX's 1/sqrt(1-u1) end singularity of the integrand below. */
static inline rv3 ref_ct_m(int dist, double alpha, double v, double u2, double *jac) {
  double w = 1.0 - v, u1 = 1.0 - w * w;
  double t2 = dist == 1 ? -alpha * alpha * log(w * w) : alpha * alpha * u1 / (w * w);
  double c = 1.0 / sqrt(1.0 + t2), s = sqrt(t2) * c, ph = 2.0 * REF_PI * u2;
  *jac = 2.0 * w;
  return rv(s * cos(ph), s * sin(ph), c);
}

/* rho of the rough dielectric at wo (wo.z > 0): the integral over wi as one over m, with
 * d omega_i = 4 |wo.m| d omega_m (reflection, Walter eq. 14) and
 * denom^2 / (eta_i^2 |wi.m|) d omega_m (transmission, eq. 17); with D(m)(m.n) d omega_m =
 * du1 du2 the D cancels. n x 2n panels of 4 x 4 Gauss points over (v, u2). */
static inline double ref_ct_albedo_n(const ref_ct_mat *mt, rv3 wo, int importance, int n) {
  double eo = mt->ior_out, et = mt->ior_in, co = wo.z, sum = 0.0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < 2 * n; ++b)
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
          double jac, wgt = ref_gl_w[i] * ref_gl_w[j] / (2.0 * n * n);
          rv3 m = ref_ct_m(mt->dist, mt->alpha, (a + ref_gl_x[i]) / n, (b + ref_gl_x[j]) / (2.0 * n), &jac);
          double om = rdot(wo, m);
          if (om <= 0.0) continue;
          double F = ref_fresnel(om, eo, et), g1o = ref_g1(mt->dist, mt->alpha, wo, om), g = 0.0;
          rv3 wr = radd(rscale(m, 2.0 * om), rscale(wo, -1.0));
          if (mt->reflect && wr.z > 0.0)
            g += F * g1o * ref_g1(mt->dist, mt->alpha, wr, rdot(wr, m)) * om / (co * m.z);
          if (mt->transmit && F < 1.0 && eo != et) {
            double eta = eo / et, ct = sqrt(1.0 - eta * eta * (1.0 - om * om));
            rv3 wt = radd(rscale(wo, -eta), rscale(m, eta * om - ct));
            double ex = importance ? et : eo;
            if (wt.z < 0.0)
              g += (1.0 - F) * g1o * ref_g1(mt->dist, mt->alpha, wt, rdot(wt, m)) * om *
                   (ex / et) * (ex / et) / (co * m.z);
          }
          sum += wgt * jac * g;
        }
  return sum;
}

/* Fraction of the Phong lobe about axis r (r.z = cr) with cos alpha = ca above (up) or below
 * the horizon: directions at angle alpha from r at azimuth phi about r have
 * z = ca cr - sin(alpha) sin(theta_r) cos(phi), so z > 0 for cos(phi) < x. */
static inline double ref_lobe_frac(double ca, double cr, int up) {
  double sa = sqrt(fmax(0.0, 1.0 - ca * ca)), sr = sqrt(fmax(0.0, 1.0 - cr * cr));
  double num = ca * cr, den = sa * sr, f;
  if (den <= 1e-300) f = num > 0.0 ? 1.0 : 0.0;
  else {
    double x = num / den;
    f = x >= 1.0 ? 1.0 : x <= -1.0 ? 0.0 : 1.0 - acos(x) / REF_PI;
  }
  return up ? f : 1.0 - f;
}

/* Integral of the normalized Phong lobe about axis with z = cr over one hemisphere:
 * with u = cos^(n+1) alpha the lobe is uniform in u; n panels of 4 Gauss points. */
static inline double ref_phong_clip(double nexp, double cr, int up, int n) {
  double s = 0.0;
  for (int a = 0; a < n; ++a)
    for (int i = 0; i < 4; ++i) {
      double u = (a + ref_gl_x[i]) / n;
      s += ref_gl_w[i] / n * ref_lobe_frac(pow(u, 1.0 / (nexp + 1.0)), cr, up);
    }
  return s;
}

/* Seed albedo (albedo and tint 1) at wo with wo.z > 0. Under total internal reflection the
 * kts lobe's axis is the mirror (above the horizon): what of it lies below still counts, with
 * the radiance scale, as in ref_seed. */
static inline double ref_seed_albedo_n(const ref_seed_mat *s, rv3 wo, int importance, int n) {
  rv3 t = ref_refract_z(wo, s->ior_out, s->ior_in);
  double sc = importance ? 1.0 : (s->ior_out / s->ior_in) * (s->ior_out / s->ior_in);
  return s->ks * ref_phong_clip(s->n, wo.z, 1, n) + s->kd +
         s->kts * sc * ref_phong_clip(s->n, t.z, 0, n) + s->ktd;
}
#endif
