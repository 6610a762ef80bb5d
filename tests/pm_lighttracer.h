/* pm_lighttracer.h: an independent light tracer in double precision for the pm consistency
 * tests (tests/test_pm_lighttracer.c, tests/long/test_pm_consistency.c). It shares no code
 * with the renderer.
 *
 * The scene (tests/scenes/pmc_*.json spells the same one for the renderer): a Lambert floor
 * of albedo rho on y = 0 over [-h, h]^2; a water sheet (ior 1.33 below, 1 above) over the
 * same square, the renderer's `grid` of nx x 2 vertices with heights y0 + a sin(2 pi x / lam)
 * (waves along x only, so every cell is a plane and the grid's interpolated normals are the
 * normalised lerp in x of the unit vertex normals, as host/shapes.c and surface.h make them);
 * a sun of irradiance e0 at elevation `elev` and azimuth 0 (it shines towards -x), of
 * angular radius `sun_r` (0: delta; else directions uniform in the cone); a pinhole camera
 * at (0, cam_h, 0) looking straight down, whose square image of w x w pixels covers the floor
 * square [-X, X]^2, X = cam_h tan(fov / 2): a plane parallel to the image plane maps to it
 * affinely, so pixel (px, py) sees the floor cell x = -X + 2X (w - px - 1 .. w - px) / w
 * (image x runs along world -x), z = X - 2X (py + 1 .. py) / w.
 *
 * Light transport: rays start on the plane y = y0 + 2a + 0.01 above every wave, uniform over the
 * rectangle whose rays reach [-h, h] in z and the floor or the sheet in x; each carries the
 * flux e0 cos(zenith) area / n. At the water the ray reflects with the Fresnel probability of
 * the shading normal (unpolarised; total internal reflection below) and refracts otherwise;
 * a ray whose new direction lies on opposite sides of the geometric and the shading normals
 * ends (as the renderer's bsdf paths do). At the floor its flux is splatted into the pixel it
 * lands in (E = flux / pixel area, L = rho E / pi), then it leaves with a cosine-distributed
 * direction and its flux times rho. A path ends after `max_vertices` vertices. Per ray the
 * flux landing in the view is recorded, so the view mean's standard error is exact. */
#ifndef WL_PM_LIGHTTRACER_H
#define WL_PM_LIGHTTRACER_H
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  double h, y0, amp, lam, rho, ior, e0, elev_deg, sun_r_deg, cam_h, fov_deg;
  int nx, w, max_vertices;
} lt_scene;

typedef struct {
  double *img;      /* w * w pixels of floor radiance L */
  double mean, se;  /* the image mean and its standard error (over the rays) */
  double direct;    /* the image mean of the first floor hits only */
} lt_result;

static const double LT_PI = 3.14159265358979323846;

static uint64_t lt_next(uint64_t *s) { /* splitmix64 */
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
static double lt_rand(uint64_t *s) { return (double)(lt_next(s) >> 11) * 0x1.0p-53; }

/* Height and unit vertex normal (nx, ny; nz = 0) of lattice column i. */
static void lt_vertex(const lt_scene *sc, int i, double *x, double *y, double n[2]) {
  double k = 2 * LT_PI / sc->lam;
  *x = -sc->h + 2 * sc->h * (double)i / (double)(sc->nx - 1);
  *y = sc->y0 + sc->amp * sin(k * *x);
  double hx = sc->amp * k * cos(k * *x), l = sqrt(hx * hx + 1);
  n[0] = -hx / l, n[1] = 1 / l;
}

/* Unpolarised Fresnel reflectance for cos_i > 0 from index n1 into n2; 1 under total
 * internal reflection; *cos_t the refracted cosine. */
static double lt_fresnel(double ci, double n1, double n2, double *ct) {
  double st2 = (n1 / n2) * (n1 / n2) * (1 - ci * ci);
  if (st2 >= 1) return *ct = 0, 1;
  *ct = sqrt(1 - st2);
  double rs = (n1 * ci - n2 * *ct) / (n1 * ci + n2 * *ct);
  double rp = (n2 * ci - n1 * *ct) / (n2 * ci + n1 * *ct);
  return 0.5 * (rs * rs + rp * rp);
}

/* First hit of o + t d (t > tmin) with the sheet: returns t (INFINITY: none), the cell's
 * geometric normal ng and the interpolated shading normal ns. */
static double lt_hit_water(const lt_scene *sc, const double o[3], const double d[3],
                           double tmin, double ng[3], double ns[3]) {
  double ylo = sc->y0 - sc->amp - 1e-9, yhi = sc->y0 + sc->amp + 1e-9, ta, tb;
  if (fabs(d[1]) < 1e-300) return INFINITY;
  ta = (ylo - o[1]) / d[1], tb = (yhi - o[1]) / d[1];
  if (ta > tb) { double t = ta; ta = tb; tb = t; }
  if (ta < tmin) ta = tmin;
  if (tb <= ta) return INFINITY;
  double dx = 2 * sc->h / (sc->nx - 1);
  double xa = o[0] + ta * d[0], xb = o[0] + tb * d[0];
  int ia = (int)floor((xa + sc->h) / dx), ib = (int)floor((xb + sc->h) / dx);
  ia = ia < -1 ? -1 : (ia > sc->nx - 1 ? sc->nx - 1 : ia);
  ib = ib < -1 ? -1 : (ib > sc->nx - 1 ? sc->nx - 1 : ib);
  int step = ib >= ia ? 1 : -1;
  for (int i = ia;; i += step) {
    if (i >= 0 && i < sc->nx - 1) {
      double x0, y0, x1, y1, n0[2], n1[2];
      lt_vertex(sc, i, &x0, &y0, n0);
      lt_vertex(sc, i + 1, &x1, &y1, n1);
      /* plane through the cell: -(y1-y0) (x-x0) + (x1-x0) (y-y0) = 0 */
      double a = -(y1 - y0), b = x1 - x0, den = a * d[0] + b * d[1];
      if (den != 0) {
        double t = -(a * (o[0] - x0) + b * (o[1] - y0)) / den;
        double x = o[0] + t * d[0], z = o[2] + t * d[2];
        if (t > tmin && x >= x0 - 1e-12 && x <= x1 + 1e-12 && fabs(z) <= sc->h) {
          double l = sqrt(a * a + b * b), u = (x - x0) / (x1 - x0);
          ng[0] = a / l, ng[1] = b / l, ng[2] = 0;
          double m0 = (1 - u) * n0[0] + u * n1[0], m1 = (1 - u) * n0[1] + u * n1[1];
          double ml = sqrt(m0 * m0 + m1 * m1);
          ns[0] = m0 / ml, ns[1] = m1 / ml, ns[2] = 0;
          return t;
        }
      }
    }
    if (i == ib) break;
  }
  return INFINITY;
}

/* Scatters d at the water (normals ng, ns facing up): reflection with the Fresnel
 * probability, refraction otherwise; returns 0 when the path ends. */
static int lt_water(const lt_scene *sc, double d[3], const double ng[3], const double ns[3],
                    uint64_t *rng) {
  double c = -(d[0] * ns[0] + d[1] * ns[1] + d[2] * ns[2]);
  int above = c > 0; /* arriving from the air side */
  double n1 = above ? 1.0 : sc->ior, n2 = above ? sc->ior : 1.0, m = above ? 1 : -1, ct;
  double ci = fabs(c), F = lt_fresnel(ci, n1, n2, &ct), e = n1 / n2;
  double nn[3] = {m * ns[0], m * ns[1], m * ns[2]}; /* the incident side */
  if (lt_rand(rng) < F) {
    for (int j = 0; j < 3; ++j) d[j] += 2 * ci * nn[j];
  } else {
    for (int j = 0; j < 3; ++j) d[j] = e * d[j] + (e * ci - ct) * nn[j];
  }
  double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (int j = 0; j < 3; ++j) d[j] /= l;
  double a = d[0] * ng[0] + d[1] * ng[1] + d[2] * ng[2];
  double b = d[0] * ns[0] + d[1] * ns[1] + d[2] * ns[2];
  return a * b > 0;
}

/* Traces n rays (seed) into r (r->img malloc'ed, w * w). */
static void lt_trace(const lt_scene *sc, long n, uint64_t seed, lt_result *r) {
  const int w = sc->w;
  const double X = sc->cam_h * tan(0.5 * sc->fov_deg * LT_PI / 180), pix = 2 * X / w;
  const double el = sc->elev_deg * LT_PI / 180, ytop = sc->y0 + 2 * sc->amp + 0.01;
  const double xlo = -sc->h, xhi = sc->h + ytop / tan(el), zlo = -sc->h, zhi = sc->h;
  const double area = (xhi - xlo) * (zhi - zlo);
  const double cr = cos(sc->sun_r_deg * LT_PI / 180);
  double *flux = calloc((size_t)w * w, sizeof *flux);
  double s1 = 0, s2 = 0, sd = 0;
  uint64_t rng = seed * 0x9E3779B97F4A7C15ull + 1;
  /* the cone's frame about the sun direction s = (cos el, sin el, 0) */
  const double s[3] = {cos(el), sin(el), 0}, t1[3] = {-sin(el), cos(el), 0}, t2[3] = {0, 0, 1};
  for (long i = 0; i < n; ++i) {
    double dir[3] = {-s[0], -s[1], -s[2]};
    if (sc->sun_r_deg > 0) { /* uniform in the cone */
      double ct = 1 - lt_rand(&rng) * (1 - cr), st = sqrt(fmax(0, 1 - ct * ct));
      double ph = 2 * LT_PI * lt_rand(&rng);
      for (int j = 0; j < 3; ++j)
        dir[j] = -(ct * s[j] + st * cos(ph) * t1[j] + st * sin(ph) * t2[j]);
    }
    /* flux per ray: the horizontal irradiance e0 cos(zenith of the ray) times the launch
     * area over n (a disk sun: radiance e0 / Omega, so each direction of the cone carries
     * e0 cos(zenith) too) */
    double phi = sc->e0 * (-dir[1]) * area / (double)n, in_view = 0, phi_first = phi;
    int bounced = 0; /* floor hits so far */
    double o[3] = {xlo + (xhi - xlo) * lt_rand(&rng), ytop, zlo + (zhi - zlo) * lt_rand(&rng)};
    for (int v = 1; v <= sc->max_vertices; ++v) {
      double ng[3] = {0, 1, 0}, ns[3] = {0, 1, 0};
      double tw = lt_hit_water(sc, o, dir, 1e-9, ng, ns);
      double tf = dir[1] < 0 ? -o[1] / dir[1] : INFINITY;
      if (tf < tw) {
        double x = o[0] + tf * dir[0], z = o[2] + tf * dir[2];
        if (fabs(x) > sc->h || fabs(z) > sc->h) break;
        if (fabs(x) < X && fabs(z) < X) {
          int px = w - 1 - (int)floor((x + X) / pix), py = (int)floor((X - z) / pix);
          if (px >= 0 && px < w && py >= 0 && py < w) {
            flux[(size_t)py * w + px] += phi;
            in_view += phi;
            if (phi_first == phi && bounced == 0) sd += phi;
          }
        }
        o[0] = x, o[1] = 0, o[2] = z;
        double u1 = lt_rand(&rng), u2 = 2 * LT_PI * lt_rand(&rng), sr = sqrt(u1);
        dir[0] = sr * cos(u2), dir[2] = sr * sin(u2), dir[1] = sqrt(fmax(0, 1 - u1));
        phi *= sc->rho;
        ++bounced;
      } else if (isfinite(tw)) {
        for (int j = 0; j < 3; ++j) o[j] += tw * dir[j];
        if (!lt_water(sc, dir, ng, ns, &rng)) break;
      } else {
        break;
      }
    }
    s1 += in_view;
    s2 += in_view * in_view;
  }
  const double to_l = sc->rho / LT_PI / (pix * pix), npix = (double)w * w;
  r->img = malloc((size_t)w * w * sizeof *r->img);
  for (size_t p = 0; p < (size_t)w * w; ++p) r->img[p] = flux[p] * to_l;
  /* mean over pixels = total flux in view / view area; per ray sums are independent */
  const double scale = to_l / npix, m = s1 / (double)n;
  r->mean = s1 * scale;
  r->se = sqrt(fmax(0, s2 / (double)n - m * m) / (double)n) * (double)n * scale;
  r->direct = sd * scale;
  free(flux);
}
#endif
