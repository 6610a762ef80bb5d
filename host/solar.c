/* solar.c: see solar.h. Variable names follow the NOAA spreadsheet's columns (degrees unless
 * a name ends in _rad). */
#include "solar.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define SOLAR_PI 3.14159265358979323846
#define RAD(d) ((d) * (SOLAR_PI / 180.0))
#define DEG(r) ((r) * (180.0 / SOLAR_PI))

static int leap_year(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

int wl_solar_days_in_month(int year, int month) {
  static const int days[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12) return 0;
  return days[month - 1] + (month == 2 && leap_year(year));
}

double wl_solar_julian_day(int year, int month, int day, double seconds_utc) {
  if (month <= 2) year -= 1, month += 12;
  int a = year / 100, b = 2 - a + a / 4;
  return floor(365.25 * (year + 4716)) + floor(30.6001 * (month + 1)) + day + b - 1524.5 +
         seconds_utc / 86400.0;
}

double wl_solar_refraction_deg(double e) {
  if (e > 85.0) return 0.0;
  double t = tan(RAD(e)), arcsec;
  if (e > 5.0)
    arcsec = 58.1 / t - 0.07 / (t * t * t) + 0.000086 / (t * t * t * t * t);
  else if (e > -0.575)
    arcsec = 1735.0 + e * (-518.2 + e * (103.4 + e * (-12.79 + e * 0.711)));
  else
    arcsec = -20.772 / t;
  return arcsec / 3600.0;
}

/* The sun's declination (deg) and the equation of time (min) at Julian century jc. */
static void solar_declination_eot(double jc, double *decl, double *eot) {
  double l0 = fmod(280.46646 + jc * (36000.76983 + jc * 0.0003032), 360.0); /* mean long. */
  double m = 357.52911 + jc * (35999.05029 - 0.0001537 * jc);               /* mean anomaly */
  double e = 0.016708634 - jc * (0.000042037 + 0.0000001267 * jc);          /* eccentricity */
  double c = sin(RAD(m)) * (1.914602 - jc * (0.004817 + 0.000014 * jc)) +
             sin(RAD(2 * m)) * (0.019993 - 0.000101 * jc) + sin(RAD(3 * m)) * 0.000289;
  double omega = 125.04 - 1934.136 * jc;
  double app_long = l0 + c - 0.00569 - 0.00478 * sin(RAD(omega));
  double obliq0 = 23.0 + (26.0 + (21.448 - jc * (46.815 + jc * (0.00059 - jc * 0.001813))) /
                                     60.0) / 60.0;
  double obliq = obliq0 + 0.00256 * cos(RAD(omega));
  *decl = DEG(asin(sin(RAD(obliq)) * sin(RAD(app_long))));
  double y = tan(RAD(obliq / 2)) * tan(RAD(obliq / 2));
  *eot = 4.0 * DEG(y * sin(2 * RAD(l0)) - 2 * e * sin(RAD(m)) +
                   4 * e * y * sin(RAD(m)) * cos(2 * RAD(l0)) -
                   0.5 * y * y * sin(4 * RAD(l0)) - 1.25 * e * e * sin(2 * RAD(m)));
}

/* Azimuth clockwise from north (deg, [0, 360)) of a sun at zenith z and hour angle ha. */
static double solar_azimuth(double lat, double decl, double z, double ha) {
  double den = cos(RAD(lat)) * sin(RAD(z));
  if (fabs(den) < 1e-12) return lat > 0 ? 180.0 : 0.0; /* sun at the zenith, or a pole */
  double ca = (sin(RAD(lat)) * cos(RAD(z)) - sin(RAD(decl))) / den;
  double a = DEG(acos(fmax(-1.0, fmin(1.0, ca))));
  double az = ha > 0 ? fmod(a + 180.0, 360.0) : fmod(540.0 - a, 360.0);
  return az >= 360.0 ? az - 360.0 : az;
}

int wl_solar_position(const wl_solar_time *t, wl_solar_pos *out) {
  if (t->year < WL_SOLAR_YEAR_MIN || t->year > WL_SOLAR_YEAR_MAX || t->day < 1 ||
      t->day > wl_solar_days_in_month(t->year, t->month) || !(t->seconds_utc >= 0) ||
      !(t->seconds_utc <= 86400) || !(fabs(t->latitude_deg) <= 90) ||
      !(fabs(t->longitude_deg) <= 180))
    return -1;
  double jd = wl_solar_julian_day(t->year, t->month, t->day, t->seconds_utc);
  double jc = (jd - 2451545.0) / 36525.0, decl, eot;
  solar_declination_eot(jc, &decl, &eot);
  double tst = fmod(t->seconds_utc / 60.0 + eot + 4.0 * t->longitude_deg, 1440.0);
  if (tst < 0) tst += 1440.0;
  double ha = tst / 4.0 < 0 ? tst / 4.0 + 180.0 : tst / 4.0 - 180.0;
  double lat = t->latitude_deg;
  double cz = sin(RAD(lat)) * sin(RAD(decl)) + cos(RAD(lat)) * cos(RAD(decl)) * cos(RAD(ha));
  double z = DEG(acos(fmax(-1.0, fmin(1.0, cz))));
  double refr = wl_solar_refraction_deg(90.0 - z);
  out->azimuth_deg = solar_azimuth(lat, decl, z, ha);
  out->refraction_deg = refr;
  out->elevation_deg = 90.0 - z + refr;
  out->zenith_deg = z - refr;
  out->declination_deg = decl;
  out->eq_of_time_min = eot;
  return 0;
}

/* Exactly n decimal digits at s into *v. */
static int digits(const char *s, int n, int *v) {
  *v = 0;
  for (int i = 0; i < n; ++i) {
    if (s[i] < '0' || s[i] > '9') return -1;
    *v = *v * 10 + (s[i] - '0');
  }
  return 0;
}

int wl_solar_parse_date(const char *s, int *year, int *month, int *day) {
  int y, m, d;
  if (strlen(s) != 10 || s[4] != '-' || s[7] != '-' || digits(s, 4, &y) ||
      digits(s + 5, 2, &m) || digits(s + 8, 2, &d))
    return -1;
  if (y < WL_SOLAR_YEAR_MIN || y > WL_SOLAR_YEAR_MAX || d < 1 ||
      d > wl_solar_days_in_month(y, m))
    return -1;
  *year = y, *month = m, *day = d;
  return 0;
}

int wl_solar_parse_time(const char *s, double *seconds) {
  int h, m, sec = 0;
  size_t n = strlen(s);
  double frac = 0;
  if (n < 5 || s[2] != ':' || digits(s, 2, &h) || digits(s + 3, 2, &m)) return -1;
  if (n > 5) {
    if (n < 8 || s[5] != ':' || digits(s + 6, 2, &sec)) return -1;
    if (n > 8) {
      if (s[8] != '.' || n == 9) return -1;
      double scale = 0.1;
      for (size_t i = 9; i < n; ++i, scale *= 0.1) {
        if (s[i] < '0' || s[i] > '9') return -1;
        frac += (s[i] - '0') * scale;
      }
    }
  }
  if (m > 59 || sec > 59 || h > 24) return -1;
  double t = h * 3600.0 + m * 60.0 + sec + frac;
  if (t > 86400.0) return -1;
  *seconds = t;
  return 0;
}

void wl_solar_direction(double elevation_deg, double azimuth_deg, double north_deg,
                        double d[3]) {
  double el = RAD(elevation_deg), az = RAD(north_deg + azimuth_deg);
  d[0] = cos(el) * cos(az), d[1] = sin(el), d[2] = cos(el) * sin(az);
}
