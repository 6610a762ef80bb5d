/* scene_ocean.c: the "ocean" shape (the Tessendorf FFT sea of host/ocean.h) in the scene.
 *
 * The loader validates the parameters, records a wl_scene_ocean and emits a flat placeholder
 * lattice over the extent (spacing L/N, the patch repeating periodically; scene.h states the
 * lattice). wl_scene_apply_ocean then moves that lattice to an evaluation of the sea and
 * calls wl_scene_geometry_changed. ocean.[ch] know nothing of scenes: this file is the only
 * place where the two meet.
 */
#include "scene_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "foam.h"

static const char *const sc_spectra[] = {"phillips", "jonswap", NULL};
static const char *const sc_calibrations[] = {"none", "cox_munk", NULL};

double wl_scene_ocean_coord(const wl_scene_ocean *so, int axis, size_t idx) {
  double dx = so->desc.size_m / (double)so->desc.resolution;
  int64_t first = axis ? so->first_j : so->first_i;
  double v = so->origin_m[axis] + (double)(first + (int64_t)idx) * dx;
  double lo = so->extent_m[axis], hi = so->extent_m[axis + 2];
  if (fabs(v - lo) <= 1e-9 * dx) return lo; /* the edges the 1e-9 slack let in */
  if (fabs(v - hi) <= 1e-9 * dx) return hi;
  return v;
}

/* The shape's "foam": {"albedo", "fade_s"} into m (its material, a dielectric): flag
 * WL_MATF_FOAM and the foam's albedo (a dielectric does not use albedo otherwise). Foam
 * needs choppiness (the Jacobian is 1 without it). */
static int sc_ocean_foam(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_material *m,
                         double chop, int *foam, double *fade) {
  static const char *const keys[] = {"albedo", "fade_s", NULL};
  static const sc_range r_fade = {0, 60, 0, 0};
  static const double albedo_def[3] = {0.5, 0.5, 0.5}, fade_def = 3;
  const cJSON *fj = sc_get(sh, "foam");
  if (!fj) return 0;
  sc_path q = sc_key(p, "foam");
  if (!cJSON_IsObject(fj)) return sc_fail(c, fj, &q, "expected an object");
  TRY(sc_keys(c, fj, &q, keys));
  double a[3];
  TRY(sc_field_vec(c, fj, &q, "albedo", 3, R_UNIT, 1, albedo_def, a));
  TRY(sc_field_num(c, fj, &q, "fade_s", r_fade, &fade_def, fade));
  if (!(chop > 0)) return sc_fail(c, fj, &q, "foam needs choppiness > 0 (its Jacobian is 1 without)");
  if (m->type != WL_MAT_DIELECTRIC) return sc_fail(c, fj, &q, "foam needs a dielectric material");
  m->flags |= WL_MATF_FOAM, m->albedo = sc_f4(a, 0);
  *foam = 1;
  return 0;
}

/* "subgrid_roughness": true turns m (a dielectric) into a Beckmann rough dielectric whose
 * mean-square slope alpha^2 is the spectrum's beyond the grid (host/ocean.h), scaled as the
 * sea will be (isotropic: the spectrum's up/cross-wind anisotropy is not kept). */
static int sc_ocean_roughness(sc_ctx *c, const cJSON *sh, const sc_path *p,
                              const wl_ocean_desc *d, wl_material *m) {
  int on;
  TRY(sc_field_bool(c, sh, p, "subgrid_roughness", 0, &on));
  if (!on) return 0;
  sc_path q = sc_key(p, "subgrid_roughness");
  if (m->type != WL_MAT_DIELECTRIC)
    return sc_fail(c, sc_get(sh, "subgrid_roughness"), &q, "needs a dielectric material");
  double mss = wl_ocean_mss_subgrid(d) * wl_ocean_desc_scale(d);
  if (!isfinite(mss))
    return sc_fail(c, sc_get(sh, "subgrid_roughness"), &q,
                   "needs a damping length l > 0 (the sub-grid slopes diverge without one)");
  m->type = WL_MAT_COOK_TORRANCE, m->distribution = WL_MF_BECKMANN;
  m->flags |= WL_MATF_REFLECT | WL_MATF_TRANSMIT;
  m->roughness = (float)fmin(1.0, fmax(1e-4, sqrt(mss)));
  return 0;
}

const char *const sc_ocean_keys[] = {"resolution", "size",  "wind_speed", "wind_dir", "a",
                                     "rms_height", "l",     "depth",      "choppiness",
                                     "time",       "seed",  "spectrum",   "fetch",
                                     "gamma",      "extent", "origin",    "y",
                                     "calibration", "foam", "subgrid_roughness", NULL};

int sc_ocean_params(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_scene_ocean *so) {
  static const sc_range r_size = {0, 1e6, 1, 0}, r_wind = {0, 100, 1, 0};
  static const sc_range r_pos = {0, 1e6, 0, 0}, r_chop = {0, 100, 0, 0};
  static const sc_range r_rms = {0, 1e3, 0, 0}, r_depth = {0, 1e5, 0, 0};
  static const sc_range r_time = {-1e7, 1e7, 0, 0}, r_fetch = {0, 1e8, 1, 0};
  static const sc_range r_gamma = {1, 20, 0, 0};
  static const double zero = 0, ten = 10, big_fetch = 100e3, g33 = 3.3;
  static const int64_t def_n = 256, def_seed = 1;
  wl_ocean_desc d;
  memset(&d, 0, sizeof d);
  int64_t n, seed;
  TRY(sc_field_int(c, sh, p, "resolution", 16, 2048, &def_n, &n));
  if (n & (n - 1)) {
    sc_path q = sc_key(p, "resolution");
    return sc_fail(c, sc_get(sh, "resolution"), &q,
                   "expected a power of two in [16,2048], got %lld", (long long)n);
  }
  d.resolution = (int)n;
  TRY(sc_field_num(c, sh, p, "size", r_size, NULL, &d.size_m));
  TRY(sc_field_num(c, sh, p, "wind_speed", r_wind, &ten, &d.wind_speed_mps));
  const cJSON *wd = sc_get(sh, "wind_dir");
  if (wd) {
    sc_path q = sc_key(p, "wind_dir");
    if (cJSON_IsNumber(wd)) {
      double deg;
      TRY(sc_number(c, wd, &q, R_ANGLE, &deg));
      d.wind_dir[0] = cos(deg * WL_PI / 180), d.wind_dir[1] = sin(deg * WL_PI / 180);
    } else {
      TRY(sc_numbers(c, wd, &q, 2, R_COORD, 0, d.wind_dir));
      if (!(hypot(d.wind_dir[0], d.wind_dir[1]) > 0))
        return sc_fail(c, wd, &q, "expected a nonzero [x,z] direction or an angle in degrees");
    }
  } else {
    d.wind_dir[0] = 1, d.wind_dir[1] = 0;
  }
  if (sc_get(sh, "a") && sc_get(sh, "rms_height")) {
    sc_path q = sc_key(p, "rms_height");
    return sc_fail(c, sc_get(sh, "rms_height"), &q, "give either a or rms_height, not both");
  }
  TRY(sc_field_num(c, sh, p, "a", R_AMPLITUDE, &zero, &d.amplitude));
  TRY(sc_field_num(c, sh, p, "rms_height", r_rms, &zero, &d.rms_height_m));
  TRY(sc_field_num(c, sh, p, "l", r_pos, &zero, &d.cutoff_m));
  TRY(sc_field_num(c, sh, p, "depth", r_depth, &zero, &d.depth_m));
  TRY(sc_field_num(c, sh, p, "choppiness", r_chop, &zero, &d.choppiness));
  TRY(sc_field_num(c, sh, p, "fetch", r_fetch, &big_fetch, &d.fetch_m));
  TRY(sc_field_num(c, sh, p, "gamma", r_gamma, &g33, &d.gamma));
  TRY(sc_field_int(c, sh, p, "seed", 0, 4294967295.0, &def_seed, &seed));
  d.seed = (uint32_t)seed;
  int spec, cal;
  TRY(sc_field_enum(c, sh, p, "spectrum", sc_spectra, 0, &spec));
  d.spectrum = spec ? WL_OCEAN_JONSWAP : WL_OCEAN_PHILLIPS;
  /* the default for a sea: Cox & Munk's slopes, unless the amplitude is given */
  int amp_given = sc_get(sh, "a") || sc_get(sh, "rms_height");
  TRY(sc_field_enum(c, sh, p, "calibration", sc_calibrations, amp_given ? 0 : 1, &cal));
  d.calibration = cal ? WL_OCEAN_CAL_COX_MUNK : WL_OCEAN_CAL_NONE;
  if (cal && amp_given) {
    sc_path q = sc_key(p, "calibration");
    return sc_fail(c, sc_get(sh, "calibration"), &q,
                   "cox_munk sets the amplitude: give neither a nor rms_height");
  }
  double y, t;
  TRY(sc_field_num(c, sh, p, "y", R_COORD, &zero, &y));
  TRY(sc_field_num(c, sh, p, "time", r_time, &zero, &t));
  static const double zero2[2] = {0, 0};
  double org[2];
  TRY(sc_field_vec(c, sh, p, "origin", 2, R_COORD, 0, zero2, org));
  double half = d.size_m / 2;
  double def_ext[4] = {org[0] - half, org[1] - half, org[0] + half, org[1] + half}, ext[4];
  TRY(sc_field_vec(c, sh, p, "extent", 4, R_COORD, 0, def_ext, ext));
  if (!(ext[2] > ext[0]) || !(ext[3] > ext[1])) {
    sc_path q = sc_key(p, "extent");
    return sc_fail(c, sc_get(sh, "extent"), &q, "expected [xmin,zmin,xmax,zmax] with max > min");
  }
  char msg[200];
  if (wl_ocean_validate(&d, msg, sizeof msg)) return sc_fail(c, sh, p, "%s", msg);
  /* lattice columns inside the extent (a slack of 1e-9 cells keeps exact edges) */
  double dx = d.size_m / (double)n;
  double i0 = ceil((ext[0] - org[0]) / dx - 1e-9), i1 = floor((ext[2] - org[0]) / dx + 1e-9);
  double j0 = ceil((ext[1] - org[1]) / dx - 1e-9), j1 = floor((ext[3] - org[1]) / dx + 1e-9);
  if (i1 - i0 < 1 || j1 - j0 < 1) {
    sc_path q = sc_key(p, "extent");
    return sc_fail(c, sc_get(sh, "extent"), &q,
                   "narrower than one grid cell (%g m) between lattice points", dx);
  }
  if ((i1 - i0 + 1) * (j1 - j0 + 1) > (double)WL_SCENE_MAX_VERTS ||
      2 * (i1 - i0) * (j1 - j0) > (double)WL_SCENE_MAX_TRIS)
    return sc_fail(c, sh, p, "the extent needs %.0f x %.0f vertices: too many", i1 - i0 + 1,
                   j1 - j0 + 1);
  memset(so, 0, sizeof *so);
  so->desc = d, so->y_m = y, so->time_s = t;
  memcpy(so->origin_m, org, sizeof org);
  memcpy(so->extent_m, ext, sizeof ext);
  so->first_i = (int64_t)i0, so->first_j = (int64_t)j0;
  so->nx = (size_t)(i1 - i0) + 1, so->nz = (size_t)(j1 - j0) + 1;
  return 0;
}

/* The "ocean" shape: validates the parameters (sc_ocean_params), records a wl_scene_ocean
 * and appends its flat lattice (y = y_m, normals +y, uv = world x, z). */
int sc_ocean(sc_ctx *c, const cJSON *sh, const sc_path *p, wl_u32 mat) {
  wl_scene_ocean par;
  TRY(sc_ocean_params(c, sh, p, &par));
  double fade = 0;
  int foam = 0;
  wl_material mv = c->mats[mat];
  TRY(sc_ocean_foam(c, sh, p, &mv, par.desc.choppiness, &foam, &fade));
  TRY(sc_ocean_roughness(c, sh, p, &par.desc, &mv));
  if (memcmp(&mv, &c->mats[mat], sizeof mv)) { /* a copy for this sea */
    size_t res;
    TRY(sc_material_variant(c, mat, &mv, &res));
    mat = (wl_u32)res;
  }
  par.foam = foam, par.foam_fade_s = fade;
  size_t nx = par.nx, nz = par.nz;
  double y = par.y_m;
  if (c->no == c->cap_o) {
    size_t cap = c->cap_o ? 2 * c->cap_o : 4;
    wl_scene_ocean *o = realloc(c->oceans, cap * sizeof *o);
    if (!o) return sc_nomem(c);
    c->oceans = o, c->cap_o = cap;
  }
  TRY(sc_reserve(c, sh, p, nx * nz, 2 * (nx - 1) * (nz - 1)));
  wl_scene_ocean *so = &c->oceans[c->no++];
  *so = par;
  so->first_vert = c->nv, so->first_tri = c->nt, so->num_tris = 2 * (nx - 1) * (nz - 1);
  wl_u32 base = (wl_u32)c->nv;
  static const double up[3] = {0, 1, 0};
  for (size_t j = 0; j < nz; ++j)
    for (size_t i = 0; i < nx; ++i) {
      double pos[3] = {wl_scene_ocean_coord(so, 0, i), y, wl_scene_ocean_coord(so, 1, j)};
      sc_uv(c, sc_vert(c, pos, up), pos[0], pos[2]); /* uv: world x, z at rest */
    }
  for (size_t j = 0; j + 1 < nz; ++j)
    for (size_t i = 0; i + 1 < nx; ++i) {
      wl_u32 v00 = base + (wl_u32)(j * nx + i), v10 = v00 + 1;
      wl_u32 v01 = v00 + (wl_u32)nx, v11 = v01 + 1;
      sc_tri(c, v00, v01, v10, mat);
      sc_tri(c, v10, v01, v11, mat);
    }
  return 0;
}

static int64_t sc_mod(int64_t a, int64_t n) {
  int64_t r = a % n;
  return r < 0 ? r + n : r;
}

/* cover[g] (N^2): the foam coverage of grid point g at time t: e^{-s / fade} for the
 * youngest age s of wl_foam_ages (0 ... fade ln 2) at which J < J_t, else 0, so that a
 * breaking crest stays foam (>= 0.5) for the fade's half-life; J_t from the same ages. */
static cl_int sc_foam_cover(const wl_scene_ocean *so, wl_ocean *o, double t, float *cover) {
  int n = wl_ocean_resolution(o);
  size_t nn = (size_t)n * (size_t)n;
  double jt, ages[WL_FOAM_AGES];
  int nages = wl_foam_ages(so->foam_fade_s, ages);
  if (wl_foam_threshold(&so->desc, wl_ocean_scale(o), wl_foam_monahan(so->desc.wind_speed_mps),
                        ages, nages, &jt))
    return WL_ERR_NOMEM;
  float *jac = malloc(nn * sizeof *jac);
  if (!jac) return WL_ERR_NOMEM;
  cl_int err = CL_SUCCESS;
  for (size_t g = 0; g < nn; ++g) cover[g] = 0;
  for (int k = nages - 1; k >= 0 && err == CL_SUCCESS; --k) { /* oldest first: younger wins */
    double age = ages[k];
    wl_ocean_fields f;
    memset(&f, 0, sizeof f);
    f.jacobian = jac;
    err = wl_ocean_evaluate(o, t - age, &f);
    float c = (float)(age > 0 ? exp(-age / so->foam_fade_s) : 1.0);
    for (size_t g = 0; err == CL_SUCCESS && g < nn; ++g)
      if (jac[g] < jt) cover[g] = c;
  }
  free(jac);
  return err;
}

cl_int wl_scene_apply_ocean(wl_scene *s, size_t index, wl_ocean *o, double time_s) {
  if (!o || !s || index >= s->num_oceans) return WL_ERR_ARGS;
  const wl_scene_ocean *so = &s->oceans[index];
  int64_t n = wl_ocean_resolution(o);
  if (so->desc.resolution != n || so->first_vert + so->nx * so->nz > s->num_verts)
    return WL_ERR_ARGS;
  size_t nn = (size_t)n * (size_t)n;
  wl_ocean_fields f;
  memset(&f, 0, sizeof f);
  f.height = malloc(nn * sizeof *f.height);
  f.disp = malloc(2 * nn * sizeof *f.disp);
  f.normal = malloc(nn * sizeof *f.normal);
  float *cover = so->foam ? malloc(nn * sizeof *cover) : NULL;
  cl_int err = WL_ERR_NOMEM;
  if (f.height && f.disp && f.normal && (cover || !so->foam))
    err = cover ? sc_foam_cover(so, o, time_s, cover) : CL_SUCCESS;
  if (err == CL_SUCCESS) err = wl_ocean_evaluate(o, time_s, &f);
  for (size_t r = 0; err == CL_SUCCESS && r < so->nz; ++r) {
    size_t jj = (size_t)sc_mod(so->first_j + (int64_t)r + n / 2, n);
    for (size_t c = 0; c < so->nx; ++c) { /* lattice index i samples column (i + N/2) mod N */
      size_t ii = (size_t)sc_mod(so->first_i + (int64_t)c + n / 2, n), g = jj * (size_t)n + ii;
      wl_f4 *p = &s->pos[so->first_vert + r * so->nx + c];
      wl_f4 *nv = &s->nrm[so->first_vert + r * so->nx + c];
      p->s[0] = (float)(wl_scene_ocean_coord(so, 0, c) + f.disp[2 * g]);
      p->s[1] = (float)(so->y_m + f.height[g]);
      p->s[2] = (float)(wl_scene_ocean_coord(so, 1, r) + f.disp[2 * g + 1]);
      p->s[3] = 0;
      *nv = f.normal[g];
      nv->s[3] = cover ? cover[g] : 0.0f;
    }
  }
  free(cover);
  free(f.height);
  free(f.disp);
  free(f.normal);
  if (err == CL_SUCCESS) wl_scene_geometry_changed(s);
  return err;
}
