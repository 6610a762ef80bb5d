/* test_bsdf_ref.c: the renderer's BSDFs (kernels/shared/bsdf.h through
 * kernels/tests/bsdf_test.cl) against the double-precision formulas of tests/bsdf_ref.h,
 * written from Walter et al. 2007 and the seed material's definition (conventions there):
 *  - the microfacet terms D and G1 (GGX, Beckmann) and whole bsdf_eval values and pdfs over a
 *    table of directions: normal, 30, 60 and 85 degrees, above and below the surface,
 *    reflection and transmission sides, mirror and refraction directions, roughness 1e-3 to
 *    1, radiance and importance modes; Lambert and the seed material;
 *  - the kernel's D and G1 against the identities they must satisfy whatever their
 *    transcription: int D (m.n) = 1 and the Smith visible area int G1 (v.m)+ D = v.n;
 *  - reciprocity from the renderer's own values: f(wo, wi) = f(wi, wo) for reflection,
 *    f(wo, wi) / eta_o^2 = f(wi, wo) / eta_i^2 for transmission (Walter eq. 21, Veach 1997
 *    eq. 5.14), and the adjoint f*(wi, wo) = f(wo, wi) (the seed material is left out: its
 *    Phong lobes are normalized as f|cos wi| = k (n+1)/2pi cos^n, so f itself is not
 *    symmetric, by its definition);
 *  - sampling: histograms of bsdf_sample's directions against the pdf of the sampling
 *    procedure written in the test (not the kernel's pdf), chi-square at 1e-4 per case;
 *  - energy: the directional albedo by quadrature in double against the kernel's Monte Carlo
 *    mean weight, within 4 standard errors plus the quadrature's refinement error.
 *
 * Tolerance of value checks. The kernel computes in float (unit roundoff u = 2^-24 = 6e-8)
 * from inputs that are floats: the reference is evaluated in double at the same float inputs,
 * so input rounding is not an error. What remains is the rounding of the kernel's ~40
 * operations (OpenCL 1.2 allows 3 ulp for sqrt and exp, 2.5 for division, 16 for pow: at most
 * ~200 ulp = 1.2e-5 together), allowed as 3e-5 relative; and the conditioning of the
 * formula, which turns the rounding of intermediate vectors (wo + wi, its normalization, the
 * refraction half vector, dot products: a few ulps each) into larger relative errors where the
 * value varies fast (a narrow lobe's flank, D's exponent): estimated by evaluating the
 * reference at inputs perturbed by 8 ulps per component (cond_delta) and allowed twice. */
#include "kernel_run.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "bsdf_ref.h"

#define PI 3.14159265358979323846
#define EPS_F 5.9604644775390625e-8 /* 2^-24 */
#define REL_OPS 3e-5
#define Z_CRIT 3.719   /* chi-square upper tail 1e-4 per case */
#define K_SE 4.0       /* albedo: standard errors allowed */

/* ---- materials ---- */

static wl_material mat_ct(unsigned dist, float alpha, float ior_in, float ior_out, unsigned flags) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = WL_MAT_COOK_TORRANCE;
  m.spec = (cl_float4){{1, 1, 1, 1}};
  m.distribution = dist;
  m.roughness = alpha;
  m.ior_in = ior_in;
  m.ior_out = ior_out;
  m.flags = flags;
  return m;
}

static ref_ct_mat ref_of(const wl_material *m) {
  ref_ct_mat r = {(int)m->distribution, fmax(m->roughness, 1e-4), m->ior_in, m->ior_out,
                  (m->flags & WL_MATF_REFLECT) != 0, (m->flags & WL_MATF_TRANSMIT) != 0};
  return r;
}

static wl_material mat_seed(float n, float ks, float kd, float kts, float ktd) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = WL_MAT_SEED;
  m.albedo = (cl_float4){{1, 1, 1, 0}};
  m.spec = (cl_float4){{1, 1, 1, 1}};
  m.ks = ks, m.kd = kd, m.kts = kts, m.ktd = ktd;
  m.phong_n = n;
  m.ior_in = 1.33f;
  m.ior_out = 1.0f;
  return m;
}

static ref_seed_mat seed_of(const wl_material *m) {
  ref_seed_mat r = {m->ks, m->kd, m->kts, m->ktd, m->phong_n, m->ior_in, m->ior_out};
  return r;
}

static wl_material mat_lambert(void) {
  wl_material m;
  memset(&m, 0, sizeof m);
  m.type = WL_MAT_LAMBERT;
  m.albedo = (cl_float4){{1, 1, 1, 0}};
  return m;
}

/* Reference value and pdf of any of the three materials; pdf may be NULL. */
static double ref_value(const wl_material *m, rv3 wo, rv3 wi, int imp, double *pdf) {
  double p = 0, v = 0;
  if (m->type == WL_MAT_COOK_TORRANCE) {
    ref_ct_mat r = ref_of(m);
    v = ref_ct(&r, wo, wi, imp, &p);
  } else if (m->type == WL_MAT_SEED) {
    ref_seed_mat r = seed_of(m);
    v = ref_seed(&r, wo, wi, imp, &p);
  } else if (wo.z * wi.z > 0) {
    v = p = fabs(wi.z) / PI;
  }
  if (pdf) *pdf = p;
  return v;
}

/* ---- directions ---- */

static rv3 dir_deg(double th, double ph) {
  th *= PI / 180.0, ph *= PI / 180.0;
  return rv(sin(th) * cos(ph), sin(th) * sin(ph), cos(th));
}

/* The float the kernel gets, as a double. */
static rv3 fl(rv3 a) { return rv((float)a.x, (float)a.y, (float)a.z); }
static cl_float4 f4(rv3 a, float w) { return (cl_float4){{(float)a.x, (float)a.y, (float)a.z, w}}; }

/* Largest relative change of the reference under 8-ulp perturbations of every input
 * component (8 random sign patterns). */
static double cond_delta(const wl_material *m, rv3 wo, rv3 wi, int imp, int want_pdf) {
  double p0, v0 = ref_value(m, wo, wi, imp, &p0), r0 = want_pdf ? p0 : v0, worst = 0;
  if (r0 == 0) return 0;
  uint64_t s = 0x9e3779b97f4a7c15ull ^ (uint64_t)(1e6 * (wo.x + 3 * wi.y + 7 * wi.z));
  for (int t = 0; t < 8; ++t) {
    double e[6];
    for (int k = 0; k < 6; ++k) e[k] = (wl_test_rand(&s) < 0.5 ? -8 : 8) * EPS_F;
    rv3 a = rnorm(rv(wo.x * (1 + e[0]) + e[0] * 1e-3, wo.y * (1 + e[1]) + e[1] * 1e-3, wo.z * (1 + e[2])));
    rv3 b = rnorm(rv(wi.x * (1 + e[3]) + e[3] * 1e-3, wi.y * (1 + e[4]) + e[4] * 1e-3, wi.z * (1 + e[5])));
    double p, v = ref_value(m, a, b, imp, &p), r = want_pdf ? p : v;
    worst = fmax(worst, fabs(r - r0) / r0);
  }
  return worst;
}

/* bsdf_eval of m for q[i] = (wo, importance), wi[i]; out (f|cos|, pdf). */
static void eval_pairs(wl_cl *cl, const wl_material *m, const cl_float4 *q, const cl_float4 *wi,
                       cl_uint n, cl_float4 *out) {
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_bsdf_eval_pairs");
  cl_mem bm = wl_test_buffer(cl, sizeof *m, m), bq = wl_test_buffer(cl, n * sizeof *q, q);
  cl_mem bw = wl_test_buffer(cl, n * sizeof *wi, wi), bo = wl_test_buffer(cl, n * sizeof *out, NULL);
  assert_int_equal(wl_cl_args(k, 5, WL_ARG(bm), WL_ARG(n), WL_ARG(bq), WL_ARG(bw), WL_ARG(bo)),
                   CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bo, n * sizeof *out, out);
  cl_mem *bs[4] = {&bm, &bq, &bw, &bo};
  for (int i = 0; i < 4; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(k);
}

/* The table of pairs for one material: wo at 0/30/60/85 deg above and below; wi on both sides
 * at 0..85 deg and three azimuths, plus wo's mirror and (for ior != 1) its refraction. */
enum { MAXP = 512 };
static int pair_table(const wl_material *m, rv3 *wo, rv3 *wi) {
  static const double tho[4] = {0, 30, 60, 85}, thi[6] = {0, 15, 40, 60, 75, 85};
  static const double phi[3] = {180, 90, 10};
  int n = 0;
  for (int side = 0; side < 2; ++side)
    for (int a = 0; a < 4; ++a) {
      rv3 o = dir_deg(tho[a], 0);
      if (side) o.z = -o.z;
      o = fl(o);
      for (int up = 0; up < 2; ++up)
        for (int b = 0; b < 6; ++b)
          for (int c = 0; c < 3; ++c) {
            rv3 i = dir_deg(thi[b], phi[c]);
            if (up != (side == 0)) i.z = -i.z;
            wo[n] = o, wi[n++] = fl(i);
          }
      double eo = side ? m->ior_in : m->ior_out, et = side ? m->ior_out : m->ior_in;
      rv3 oz = rv(o.x, o.y, fabs(o.z)), t = ref_refract_z(oz, eo, et);
      rv3 mir = rv(-o.x, -o.y, o.z);
      if (side) t.z = -t.z;
      if (m->type == WL_MAT_LAMBERT) t = rv(-mir.x, -mir.y, -mir.z);
      wo[n] = o, wi[n++] = fl(mir);
      wo[n] = o, wi[n++] = fl(t);
      /* just off the mirror and the refraction: the flanks of narrow lobes */
      wo[n] = o, wi[n++] = fl(rnorm(radd(mir, rv(0, 3e-3, 0))));
      wo[n] = o, wi[n++] = fl(rnorm(radd(t, rv(0, 3e-3, 0))));
    }
  assert_true(n <= MAXP);
  return n;
}

typedef struct {
  int checked, bad, loose; /* loose: conditioning allowed more than 1e-3 */
  double worst_rel; /* largest |got - ref| / ref over non-zero references */
} cmp_stats;

/* Compares the renderer's value and pdf with the reference at every pair, both modes. */
static void check_values(wl_cl *cl, const wl_material *m, const char *name, cmp_stats *st) {
  static rv3 wo[MAXP], wi[MAXP];
  static cl_float4 q[2 * MAXP], w[2 * MAXP], out[2 * MAXP];
  int n = pair_table(m, wo, wi);
  for (int imp = 0; imp < 2; ++imp)
    for (int i = 0; i < n; ++i) q[imp * n + i] = f4(wo[i], (float)imp), w[imp * n + i] = f4(wi[i], 0);
  eval_pairs(cl, m, q, w, 2 * n, out);
  for (int imp = 0; imp < 2; ++imp)
    for (int i = 0; i < n; ++i) {
      const cl_float4 *g = &out[imp * n + i];
      double pdf, v = ref_value(m, wo[i], wi[i], imp, &pdf);
      double want[2] = {v, pdf}, got[2] = {g->s[0], g->s[3]};
      for (int k = 0; k < 2; ++k) {
        double tol = REL_OPS + 2 * cond_delta(m, wo[i], wi[i], imp, k);
        double err = fabs(got[k] - want[k]);
        int ok = err <= tol * want[k] + 1e-30;
        if (want[k] > 1e-30 && tol < 1e-3) st->worst_rel = fmax(st->worst_rel, err / want[k]);
        st->loose += want[k] > 1e-30 && tol >= 1e-3;
        st->checked++;
        if (!ok && st->bad++ < 6)
          print_error("%s %s wo (%.4f %.4f %.4f) wi (%.4f %.4f %.4f): %s %.9g, reference %.9g "
                      "(tol %.2g)\n", name, imp ? "importance" : "radiance", wo[i].x, wo[i].y,
                      wo[i].z, wi[i].x, wi[i].y, wi[i].z, k ? "pdf" : "f|cos|", got[k], want[k], tol);
      }
    }
}

static void test_bsdf_ref_microfacet_terms_match_walter(void **state) {
  /* D (GGX eq. 33, Beckmann eq. 25) and G1 (eq. 34, eq. 27) of the kernel at alpha 1e-3..1,
   * theta_m 0..80 deg and theta_v 0..89.9 deg against the formulas in double; relative
   * 64 ulps (the ~10 operations of each) plus, for Beckmann's exp(-x), x times 8 ulps (the
   * relative error of its argument turned absolute by exp) */
  wl_cl *cl = wl_test_cl(state);
  static const double alphas[5] = {1e-3, 0.05, 0.2, 0.5, 1.0};
  static const double tm[8] = {0, 0.02, 1, 5, 15, 30, 55, 80};
  static const double tv[6] = {0, 20, 45, 70, 85, 89.9};
  enum { N = 2 * 5 * 8 * 6 * 2 };
  static cl_float4 in[N], v[N], out[N];
  cl_uint n = 0;
  for (int d = 0; d < 2; ++d)
    for (int a = 0; a < 5; ++a)
      for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 6; ++j)
          for (int s = 0; s < 2; ++s) { /* v on m's side, or behind it (G1 = 0) */
            rv3 m = dir_deg(tm[i], 30), vv = dir_deg(tv[j], s ? 30 + 180 : 30);
            if (s && tv[j] < tm[i] + 1) vv = rv(-m.x, -m.y, 0.05); /* make v.m < 0 */
            in[n] = f4(rnorm(m), (float)alphas[a]);
            v[n++] = f4(rnorm(vv), (float)d);
          }
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_mf_terms");
  cl_mem bi = wl_test_buffer(cl, sizeof in, in), bv = wl_test_buffer(cl, sizeof v, v);
  cl_mem bo = wl_test_buffer(cl, sizeof out, NULL);
  assert_int_equal(wl_cl_args(k, 4, WL_ARG(n), WL_ARG(bi), WL_ARG(bv), WL_ARG(bo)), CL_SUCCESS);
  wl_test_run(cl, k, n);
  wl_test_read(cl, bo, sizeof out, out);
  int bad = 0;
  double worst[2] = {0, 0};
  for (cl_uint i = 0; i < n; ++i) {
    int d = (int)v[i].s[3];
    double a = in[i].s[3], mz = in[i].s[2], vz = v[i].s[2];
    double vm = (double)v[i].s[0] * in[i].s[0] + (double)v[i].s[1] * in[i].s[1] + vz * mz;
    rv3 mv = rv(in[i].s[0], in[i].s[1], mz), vv = rv(v[i].s[0], v[i].s[1], vz);
    double D = ref_d(d, a, mv), G = ref_g1(d, a, vv, vm);
    double x = d == 1 ? (mv.x * mv.x + mv.y * mv.y) / (mz * mz * a * a) : 0;
    double tol[2] = {64 * EPS_F + 8 * EPS_F * x, 64 * EPS_F};
    double want[2] = {D, G}, got[2] = {out[i].s[0], out[i].s[1]};
    /* v.m = 0 within rounding: the chi+ step itself, either side is right */
    for (int t = fabs(vm) < 1e-5 ? 1 : 0; t < (fabs(vm) < 1e-5 ? 1 : 2); ++t) {
      double err = fabs(got[t] - want[t]);
      if (want[t] > 1e-30) worst[t] = fmax(worst[t], err / want[t]);
      if (!(err <= tol[t] * want[t] + 1e-30) && bad++ < 6)
        print_error("%s alpha %g m.z %.7f v.z %.7f v.m %.4f: %s %.9g, reference %.9g\n",
                    d ? "beckmann" : "ggx", a, mz, vz, vm, t ? "G1" : "D", got[t], want[t]);
    }
  }
  print_message("  %u cases: worst relative error D %.2e, G1 %.2e\n", n, worst[0], worst[1]);
  cl_mem *bs[3] = {&bi, &bv, &bo};
  for (int i = 0; i < 3; ++i) wl_cl_release(cl, bs[i], 0);
  clReleaseKernel(k);
  assert_int_equal(bad, 0);
}

static void test_bsdf_ref_values_match_formulas(void **state) {
  /* bsdf_eval's f|cos| and pdf at the pair table (above/below, both sides, mirror and
   * refraction, 85 deg) for GGX and Beckmann at alpha 1e-3..1 (water 1.33 and glass 1.5,
   * each lobe alone), Lambert and the seed material (n = 1, 10, 100), radiance and
   * importance, against bsdf_ref.h within float rounding (file comment) */
  wl_cl *cl = wl_test_cl(state);
  static const float alphas[5] = {1e-3f, 0.05f, 0.2f, 0.5f, 1.0f};
  const unsigned both = WL_MATF_REFLECT | WL_MATF_TRANSMIT;
  cmp_stats st = {0, 0, 0, 0};
  for (unsigned d = 0; d < 2; ++d)
    for (int a = 0; a < 5; ++a) {
      wl_material m = mat_ct(d, alphas[a], 1.33f, 1.0f, both);
      check_values(cl, &m, d ? "beckmann" : "ggx", &st);
    }
  wl_material ex[3] = {mat_ct(WL_MF_GGX, 0.3f, 1.5f, 1.0f, WL_MATF_REFLECT),
                       mat_ct(WL_MF_BECKMANN, 0.3f, 1.5f, 1.0f, WL_MATF_TRANSMIT),
                       mat_ct(WL_MF_GGX, 0.1f, 1.0f, 1.33f, both)};
  for (int i = 0; i < 3; ++i) check_values(cl, &ex[i], "ct flags/ior", &st);
  wl_material l = mat_lambert();
  check_values(cl, &l, "lambert", &st);
  static const float ns[3] = {1, 10, 100};
  for (int i = 0; i < 3; ++i) {
    wl_material s = mat_seed(ns[i], 0.3f, 0.2f, 0.35f, 0.1f);
    check_values(cl, &s, "seed", &st);
  }
  print_message("  %d values and pdfs: worst relative error %.2e where the allowance is below "
                "1e-3 (%d ill-conditioned ones allowed more)\n", st.checked, st.worst_rel, st.loose);
  assert_int_equal(st.bad, 0);
}

/* ---- the microfacet identities, from the kernel's own D and G1 ---- */

/* Largest relative deviation of Walter's eq. 27 from the exact Beckmann-Smith G1 (eq. 26)
 * over tan theta_v in (0, 1e3], on a fine grid in log tan. */
static double beckmann_approx_bound(double alpha) {
  double worst = 0;
  for (int i = 0; i <= 4000; ++i) {
    double t = pow(10.0, -3.0 + 6.0 * i / 4000.0), cv = 1.0 / sqrt(1.0 + t * t);
    double ex = ref_g1_beckmann_exact(alpha, cv);
    double ap = ref_g1(1, alpha, rv(sqrt(1.0 - cv * cv), 0, cv), 1.0);
    worst = fmax(worst, fabs(ap - ex) / ex);
  }
  return worst;
}

static void test_bsdf_ref_microfacet_identities(void **state) {
  /* the kernel's D and G1 (t_mf_terms) satisfy, by quadrature over m in double,
   *   int D(m) (m.n) d omega_m = 1                      (projected area, Walter eq. 4)
   *   int G1(v,m) max(0, v.m) D(m) d omega_m = v.n      (Smith: the visible projected area,
   *                                                      Heitz 2014 eq. 20)
   * independently of how either was transcribed. Quadrature: over (v, u2) through the map of
   * tests/bsdf_ref.h (ref_ct_m) with its solid-angle Jacobian from the map's derivative (not
   * from any D), n = 16 and 32 panels: the refinement difference is the error bound. Allowed: that, plus
   * 1e-4 (float D and G1, test_bsdf_ref_microfacet_terms_match_walter), plus for Beckmann the
   * deviation of Walter's rational G1 from the exact Smith G1 times v.n (computed here) */
  wl_cl *cl = wl_test_cl(state);
  static const double alphas[4] = {0.02, 0.2, 0.6, 1.0}, thv[4] = {0, 45, 75, 88};
  enum { NQ = 32, PTS = NQ * 2 * NQ * 16 + (NQ / 2) * NQ * 16 };
  cl_float4 *in = malloc(4 * PTS * sizeof *in), *v = malloc(4 * PTS * sizeof *v);
  cl_float4 *out = malloc(4 * PTS * sizeof *out);
  double *wgt = malloc(4 * PTS * sizeof *wgt);
  assert_true(in && v && out && wgt);
  cl_kernel k = wl_test_kernel(cl, "tests/bsdf_test.cl", "t_mf_terms");
  int bad = 0;
  for (int d = 0; d < 2; ++d)
    for (int a = 0; a < 4; ++a) {
      double al = (float)alphas[a];
      cl_uint n = 0;
      for (int t = 0; t < 4; ++t)
        for (int lev = 0; lev < 2; ++lev) {
          int nq = lev ? NQ : NQ / 2;
          rv3 vv = fl(dir_deg(thv[t], 0));
          for (int i = 0; i < nq; ++i)
            for (int j = 0; j < 2 * nq; ++j)
              for (int p = 0; p < 4; ++p)
                for (int q = 0; q < 4; ++q) {
                  double jac;
                  rv3 m = ref_ct_m(d, al, (i + ref_gl_x[p]) / nq, (j + ref_gl_x[q]) / (2.0 * nq), &jac);
                  in[n] = f4(m, (float)al), v[n] = f4(vv, (float)d);
                  /* d omega_m per dv du2 of the map, from its own derivative: with
                   * T = tan^2 theta_m, sin theta d theta = dT / (2 (1 + T)^1.5), d phi =
                   * 2 pi du2, du1 = jac dv; GGX dT/du1 = alpha^2/(1-u1)^2, Beckmann
                   * alpha^2/(1-u1) */
                  double vv1 = (i + ref_gl_x[p]) / nq, w1 = (1 - vv1) * (1 - vv1);
                  double tt = (m.x * m.x + m.y * m.y) / (m.z * m.z);
                  double dT = d == 1 ? al * al / w1 : al * al / (w1 * w1);
                  wgt[n++] = ref_gl_w[p] * ref_gl_w[q] / (2.0 * nq * nq) * jac * 2 * PI * dT /
                             (2 * pow(1 + tt, 1.5));
                }
        }
      cl_mem bi = wl_test_buffer(cl, n * sizeof *in, in), bv = wl_test_buffer(cl, n * sizeof *v, v);
      cl_mem bo = wl_test_buffer(cl, n * sizeof *out, NULL);
      assert_int_equal(wl_cl_args(k, 4, WL_ARG(n), WL_ARG(bi), WL_ARG(bv), WL_ARG(bo)), CL_SUCCESS);
      wl_test_run(cl, k, n);
      wl_test_read(cl, bo, n * sizeof *out, out);
      wl_cl_release(cl, &bi, 0);
      wl_cl_release(cl, &bv, 0);
      wl_cl_release(cl, &bo, 0);
      double approx = d == 1 ? beckmann_approx_bound(al) : 0.0;
      cl_uint at = 0;
      for (int t = 0; t < 4; ++t) {
        double area[2] = {0, 0}, vis[2] = {0, 0};
        for (int lev = 0; lev < 2; ++lev) {
          int nq = lev ? NQ : NQ / 2;
          for (int i = 0; i < nq * 2 * nq * 16; ++i, ++at) {
            double mz = in[at].s[2], vm = (double)v[at].s[0] * in[at].s[0] + (double)v[at].s[2] * mz;
            double len = sqrt((double)in[at].s[0] * in[at].s[0] + (double)in[at].s[1] * in[at].s[1] + mz * mz);
            double dm = out[at].s[0] * wgt[at];
            area[lev] += dm * mz / len;
            vis[lev] += dm * out[at].s[1] * fmax(0.0, vm / len);
          }
        }
        double vz = v[at - 1].s[2];
        double ta = fabs(area[1] - area[0]) + 1e-4, tv = fabs(vis[1] - vis[0]) + 1e-4 * vz + approx * vz;
        int ok = fabs(area[1] - 1.0) <= ta && fabs(vis[1] - vz) <= tv;
        if (!ok || getenv("WL_TEST_VERBOSE"))
          print_message("  %s alpha %.2f theta_v %2.0f: int D cos %.6f (+-%.1e), int G1 D (v.m)+ "
                        "%.6f, v.n %.6f (+-%.1e)%s\n", d ? "beckmann" : "ggx", al, thv[t],
                        area[1], ta, vis[1], vz, tv, ok ? "" : "  FAIL");
        bad += !ok;
      }
    }
  clReleaseKernel(k);
  free(in);
  free(v);
  free(out);
  free(wgt);
  assert_int_equal(bad, 0);
}

/* ---- reciprocity ---- */

static void test_bsdf_ref_reciprocity(void **state) {
  /* from the renderer's values alone, f = value / |wi.n|: reflection f(wo,wi) = f(wi,wo);
   * transmission (radiance) f(wo,wi)/eta(wo)^2 = f(wi,wo)/eta(wi)^2; the adjoint
   * f*(wi,wo) = f(wo,wi). Tolerance: the float rounding of both values (file comment) */
  wl_cl *cl = wl_test_cl(state);
  const unsigned both = WL_MATF_REFLECT | WL_MATF_TRANSMIT;
  wl_material mats[5] = {mat_ct(WL_MF_GGX, 0.3f, 1.33f, 1.0f, both),
                         mat_ct(WL_MF_BECKMANN, 0.5f, 1.33f, 1.0f, both),
                         mat_ct(WL_MF_GGX, 0.05f, 1.5f, 1.0f, both),
                         mat_ct(WL_MF_GGX, 1.0f, 1.0f, 1.33f, both), mat_lambert()};
  static rv3 wo[MAXP], wi[MAXP];
  static cl_float4 q[4 * MAXP], w[4 * MAXP], out[4 * MAXP];
  int bad = 0, checked = 0;
  double worst = 0;
  for (int t = 0; t < 5; ++t) {
    const wl_material *m = &mats[t];
    int n = pair_table(m, wo, wi);
    /* rows: (wo,wi) radiance, (wi,wo) radiance, (wi,wo) importance */
    for (int i = 0; i < n; ++i) {
      q[i] = f4(wo[i], 0), w[i] = f4(wi[i], 0);
      q[n + i] = f4(wi[i], 0), w[n + i] = f4(wo[i], 0);
      q[2 * n + i] = f4(wi[i], 1), w[2 * n + i] = f4(wo[i], 0);
    }
    eval_pairs(cl, m, q, w, 3 * n, out);
    for (int i = 0; i < n; ++i) {
      if (wo[i].z == 0 || wi[i].z == 0) continue;
      double eo = wo[i].z > 0 ? m->ior_out : m->ior_in, ei = wi[i].z > 0 ? m->ior_out : m->ior_in;
      double f = out[i].s[0] / fabs(wi[i].z);
      double fr = out[n + i].s[0] / fabs(wo[i].z), fa = out[2 * n + i].s[0] / fabs(wo[i].z);
      double lhs = f / (eo * eo), rhs = fr / (ei * ei);
      double tol = 2 * (REL_OPS + 2 * fmax(cond_delta(m, wo[i], wi[i], 0, 0),
                                           cond_delta(m, wi[i], wo[i], 0, 0)));
      if (tol > 1e-2) continue; /* too ill-conditioned in float to say */
      double scale = fmax(lhs, rhs);
      if (scale < 1e-30) continue;
      checked++;
      double e1 = fabs(lhs - rhs) / scale, e2 = fabs(f - fa) / fmax(f, fa);
      worst = fmax(worst, fmax(e1, e2));
      if ((e1 > tol || e2 > tol) && bad++ < 6)
        print_error("material %d wo (%.4f %.4f %.4f) wi (%.4f %.4f %.4f): f/eta_o^2 %.9g, "
                    "f(wi,wo)/eta_i^2 %.9g, f*(wi,wo) %.9g, f %.9g\n", t, wo[i].x, wo[i].y,
                    wo[i].z, wi[i].x, wi[i].y, wi[i].z, lhs, rhs, fa, f);
    }
  }
  print_message("  %d pairs: worst relative asymmetry %.2e\n", checked, worst);
  assert_true(checked > 500);
  assert_int_equal(bad, 0);
}

/* ---- sampling against the independent pdf ---- */

#define NC 24 /* cos theta cells over [-1, 1] */
#define NP 24 /* phi cells */
#define NSAMP 200000

/* Integral of the reference pdf over cell (c, p): sub x sub panels of 4 x 4 Gauss points. */
static double cell_pdf(const wl_material *m, rv3 wo, int c, int p, int sub) {
  double z0 = -1.0 + 2.0 * c / NC, p0 = 2 * PI * p / NP, hz = 2.0 / NC / sub, hp = 2 * PI / NP / sub;
  double s = 0;
  for (int a = 0; a < sub; ++a)
    for (int b = 0; b < sub; ++b)
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
          double z = z0 + hz * (a + ref_gl_x[i]), ph = p0 + hp * (b + ref_gl_x[j]);
          double r = sqrt(fmax(0.0, 1 - z * z)), pdf;
          ref_value(m, wo, rv(r * cos(ph), r * sin(ph), z), 1, &pdf);
          s += ref_gl_w[i] * ref_gl_w[j] * hz * hp * pdf;
        }
  return s;
}

static int cell_of(const cl_float4 *d) {
  double z = d->s[2], phi = atan2(d->s[1], d->s[0]);
  if (phi < 0) phi += 2 * PI;
  int c = (int)((z + 1.0) * 0.5 * NC), p = (int)(phi / (2 * PI) * NP);
  c = c < 0 ? 0 : c >= NC ? NC - 1 : c;
  p = p < 0 ? 0 : p >= NP ? NP - 1 : p;
  return c * NP + p;
}

/* Chi-square of bsdf_sample's directions from wo (theta_o deg) against the reference pdf;
 * failed samples are a cell of their own whose expectation is 1 - (integral of the pdf).
 * The cell integrals are refined (4 x 4 against 8 x 8 panels); the change d_i of the expected
 * counts E_i bounds the quadrature error, and since sqrt(chi2) is the norm of
 * (O - E)/sqrt(E), it moves sqrt(chi2) by at most sqrt(Q), Q = sum d_i^2 / E_i (to first
 * order): Q < 1 is required, so the error cannot carry a result across the critical value
 * by more than one unit of sqrt(chi2). */
static int chi2_case(wl_cl *cl, const char *name, const wl_material *m, double th) {
  rv3 wo = fl(dir_deg(th, 0));
  float wof[3] = {(float)wo.x, (float)wo.y, (float)wo.z};
  wl_test_samples s = {malloc(NSAMP * sizeof(cl_float4)), malloc(NSAMP * sizeof(cl_float4)),
                       malloc(NSAMP * sizeof(cl_float4))};
  assert_true(s.wi && s.wt && s.ev);
  wl_test_bsdf_sample(cl, m, wof, 1, NSAMP, 4321, &s);
  static double obs[NC * NP + 1], expct[NC * NP + 1];
  memset(obs, 0, sizeof obs);
  for (int i = 0; i < NSAMP; ++i) obs[s.wi[i].s[3] < 0 ? NC * NP : cell_of(&s.wi[i])] += 1;
  double total = 0, q = 0;
  for (int c = 0; c < NC; ++c)
    for (int p = 0; p < NP; ++p) {
      double e2 = cell_pdf(m, wo, c, p, 4), e4 = cell_pdf(m, wo, c, p, 8);
      double d = (e4 - e2) * NSAMP;
      q += d * d / fmax(e4 * NSAMP, 1.0);
      expct[c * NP + p] = e4 * NSAMP;
      total += e4;
    }
  expct[NC * NP] = fmax(0.0, 1.0 - total) * NSAMP;
  int dof;
  double chi = wl_test_chi2(obs, expct, NC * NP + 1, &dof), crit = wl_test_chi2_crit(dof, Z_CRIT);
  print_message("  %-33s chi2 %6.1f (dof %3d, crit %6.1f)  pdf integral %.4f  Q %.3f\n", name,
                chi, dof, crit, total, q);
  free(s.wi);
  free(s.wt);
  free(s.ev);
  return chi < crit && q < 1.0 && total <= 1.0 + 1e-6;
}

static void test_bsdf_ref_sampling_matches_formula(void **state) {
  /* bsdf_sample's directions are distributed as the sampler's pdf written from Walter 2007
   * (D(m)(m.n) times the reflect/refract choice and its Jacobian), the seed's mixture and
   * cos/pi, not as the pdf the kernel reports: chi-square at 1e-4 per case */
  wl_cl *cl = wl_test_cl(state);
  const unsigned both = WL_MATF_REFLECT | WL_MATF_TRANSMIT;
  struct {
    const char *name;
    wl_material m;
    double th;
  } cases[] = {
      {"ggx 0.3 air->water 20deg", mat_ct(WL_MF_GGX, 0.3f, 1.33f, 1.0f, both), 20},
      {"ggx 0.7 air->water 75deg", mat_ct(WL_MF_GGX, 0.7f, 1.33f, 1.0f, both), 75},
      {"beckmann 0.4 air->water 45deg", mat_ct(WL_MF_BECKMANN, 0.4f, 1.33f, 1.0f, both), 45},
      {"ggx 0.15 glass reflect 60deg", mat_ct(WL_MF_GGX, 0.15f, 1.5f, 1.0f, WL_MATF_REFLECT), 60},
      {"beckmann 0.5 glass transmit 10deg", mat_ct(WL_MF_BECKMANN, 0.5f, 1.5f, 1.0f, WL_MATF_TRANSMIT), 10},
      {"ggx 0.4 water->air 40deg", mat_ct(WL_MF_GGX, 0.4f, 1.0f, 1.33f, both), 40},
      {"beckmann 1.0 water->air 0deg", mat_ct(WL_MF_BECKMANN, 1.0f, 1.0f, 1.33f, both), 0},
      {"seed n=10 35deg", mat_seed(10, 0.3f, 0.2f, 0.35f, 0.1f), 35},
      {"seed n=1 80deg", mat_seed(1, 0.3f, 0.2f, 0.35f, 0.1f), 80},
      {"lambert 50deg", mat_lambert(), 50},
  };
  int bad = 0;
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i)
    bad += !chi2_case(cl, cases[i].name, &cases[i].m, cases[i].th);
  assert_int_equal(bad, 0);
}

/* ---- energy: directional albedo, quadrature against Monte Carlo ---- */

#define NALB 100000

/* Reference albedo at wo (wo.z > 0) with its refinement error (quadrature at n and 2n). */
static double ref_albedo(const wl_material *m, rv3 wo, int imp, double *qerr) {
  double a, b;
  if (m->type == WL_MAT_COOK_TORRANCE) {
    ref_ct_mat r = ref_of(m);
    a = ref_ct_albedo_n(&r, wo, imp, 24), b = ref_ct_albedo_n(&r, wo, imp, 48);
  } else if (m->type == WL_MAT_SEED) {
    ref_seed_mat r = seed_of(m);
    a = ref_seed_albedo_n(&r, wo, imp, 64), b = ref_seed_albedo_n(&r, wo, imp, 128);
  } else {
    a = b = 1.0;
  }
  *qerr = fabs(b - a);
  return b;
}

/* Mean sample weight of n samples from wo and its standard error (failed samples weigh 0). */
static double mc_albedo(wl_cl *cl, const wl_material *m, rv3 wo, int imp, cl_uint seed, double *se) {
  float wof[3] = {(float)wo.x, (float)wo.y, (float)wo.z};
  wl_test_samples s = {malloc(NALB * sizeof(cl_float4)), malloc(NALB * sizeof(cl_float4)),
                       malloc(NALB * sizeof(cl_float4))};
  assert_true(s.wi && s.wt && s.ev);
  wl_test_bsdf_sample(cl, m, wof, imp, NALB, seed, &s);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < NALB; ++i) {
    double w = s.wi[i].s[3] < 0 ? 0.0 : s.wt[i].s[0];
    sum += w, sum2 += w * w;
  }
  free(s.wi);
  free(s.wt);
  free(s.ev);
  double mean = sum / NALB;
  *se = sqrt(fmax(sum2 / NALB - mean * mean, 0.0) / NALB);
  return mean;
}

/* |MC - quadrature| <= K_SE se + refinement error + 1e-4 rho (the float values' error bound
 * of test_bsdf_ref_values_match_formulas); returns 1 when it holds. */
static int albedo_case(wl_cl *cl, const char *name, const wl_material *m, double th, int imp) {
  rv3 wo = fl(dir_deg(th, 0));
  double qerr, se, rho = ref_albedo(m, wo, imp, &qerr);
  double mc = mc_albedo(cl, m, wo, imp, 99 + (cl_uint)th, &se);
  double tol = K_SE * se + qerr + 1e-4 * rho;
  int ok = fabs(mc - rho) <= tol;
  print_message("  %-34s %2.0fdeg %s quadrature %.5f (+-%.1e)  MC %.5f +- %.5f%s\n", name, th,
                imp ? "imp" : "rad", rho, qerr, mc, se, ok ? "" : "  FAIL");
  return ok;
}

static void test_bsdf_ref_albedo_matches_quadrature(void **state) {
  /* directional albedo integral of f|cos| over wi: deterministic quadrature of the reference
   * (tests/bsdf_ref.h, refinement error) against the kernel's sampling weights (4 se) for
   * Lambert, the rough dielectric (GGX, Beckmann, alpha 0.05..1, reflection only and
   * reflection + transmission, air->water and water->air incl. total internal reflection,
   * 0..85 deg, importance and radiance) and the seed material */
  wl_cl *cl = wl_test_cl(state);
  const unsigned both = WL_MATF_REFLECT | WL_MATF_TRANSMIT;
  static const float alphas[4] = {0.05f, 0.3f, 0.7f, 1.0f};
  static const double ths[3] = {0, 45, 85};
  int bad = 0;
  wl_material l = mat_lambert();
  bad += !albedo_case(cl, "lambert", &l, 30, 1);
  for (unsigned d = 0; d < 2; ++d)
    for (int a = 0; a < 4; ++a) {
      char name[64];
      wl_material m[3] = {mat_ct(d, alphas[a], 1.33f, 1.0f, both),
                          mat_ct(d, alphas[a], 1.0f, 1.33f, both),
                          mat_ct(d, alphas[a], 1.5f, 1.0f, WL_MATF_REFLECT)};
      static const char *kind[3] = {"air->water", "water->air", "glass reflect"};
      for (int k = 0; k < 3; ++k) {
        snprintf(name, sizeof name, "%s %.2f %s", d ? "beckmann" : "ggx", alphas[a], kind[k]);
        bad += !albedo_case(cl, name, &m[k], ths[(a + k) % 3], 1);
        if (k == 0) bad += !albedo_case(cl, name, &m[k], ths[(a + 1) % 3], 0);
      }
    }
  static const float ns[3] = {1, 10, 100};
  for (int i = 0; i < 3; ++i) {
    wl_material s = mat_seed(ns[i], 0.3f, 0.2f, 0.35f, 0.1f);
    bad += !albedo_case(cl, "seed", &s, 30.0 * i, 0);
    s.ior_in = 1.0f, s.ior_out = 1.33f; /* from the water side, TIR beyond 48.75 deg */
    bad += !albedo_case(cl, "seed water->air", &s, 60.0, 1);
  }
  assert_int_equal(bad, 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_bsdf_ref_microfacet_terms_match_walter),
      cmocka_unit_test(test_bsdf_ref_values_match_formulas),
      cmocka_unit_test(test_bsdf_ref_microfacet_identities),
      cmocka_unit_test(test_bsdf_ref_reciprocity),
      cmocka_unit_test(test_bsdf_ref_sampling_matches_formula),
      cmocka_unit_test(test_bsdf_ref_albedo_matches_quadrature),
  };
  return cmocka_run_group_tests_name("bsdf_ref", tests, wl_test_cl_setup, wl_test_cl_teardown);
}
