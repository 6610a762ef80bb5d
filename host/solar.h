/* solar.h: where the sun is, from the date, the UTC time and the place.
 *
 * NOAA's solar position algorithm as its Solar Calculator spreadsheet spells it (NOAA Global
 * Monitoring Laboratory, "NOAA_Solar_Calculations_day.xls"; the equations are Meeus,
 * Astronomical Algorithms, ch. 25 and 28): the Julian century, the sun's geometric mean
 * longitude and anomaly, the equation of the centre, the apparent longitude, the corrected
 * obliquity, the declination and the equation of time; then the true solar time, the hour
 * angle, the zenith and azimuth; and the spreadsheet's piecewise atmospheric refraction
 * (standard atmosphere) added to the elevation. NOAA states the result is good to about a
 * minute of time (a quarter of a degree at worst, far less at mid latitudes); tests/test_solar.c
 * checks it against NOAA's calculator and the SPA paper's example to 0.05 degrees.
 *
 * Contract: pure functions, no allocation, no logging. Dates are Gregorian, years 1901..2099
 * (the spreadsheet's range); invalid input returns nonzero and leaves *out untouched.
 */
#ifndef WL_SOLAR_H
#define WL_SOLAR_H

#define WL_SOLAR_YEAR_MIN 1901
#define WL_SOLAR_YEAR_MAX 2099

typedef struct {
  int year, month, day;   /* Gregorian calendar date (UTC) */
  double seconds_utc;     /* seconds after 00:00 UTC of that date, [0, 86400] */
  double latitude_deg;    /* [-90, 90], north positive */
  double longitude_deg;   /* [-180, 180], east positive */
} wl_solar_time;

typedef struct {
  double zenith_deg;      /* apparent (refraction corrected): 90 - elevation_deg */
  double elevation_deg;   /* apparent elevation above the horizon */
  double azimuth_deg;     /* clockwise from north, [0, 360) */
  double refraction_deg;  /* what refraction added to the geometric elevation */
  double declination_deg; /* the sun's apparent declination */
  double eq_of_time_min;  /* equation of time (minutes) */
} wl_solar_pos;

/* Days in month of year (Gregorian), 0 for a month outside 1..12. */
int wl_solar_days_in_month(int year, int month);

/* Julian day of year-month-day at seconds_utc (Meeus 7.1, Gregorian). */
double wl_solar_julian_day(int year, int month, int day, double seconds_utc);

/* NOAA's atmospheric refraction (degrees) at geometric elevation e_deg. */
double wl_solar_refraction_deg(double e_deg);

/* The sun's apparent position; 0, or -1 for input outside the ranges above. */
int wl_solar_position(const wl_solar_time *t, wl_solar_pos *out);

/* Parses "YYYY-MM-DD" (a real date in the years above): 0, or -1. */
int wl_solar_parse_date(const char *s, int *year, int *month, int *day);
/* Parses "HH:MM", "HH:MM:SS" or "HH:MM:SS.fff" (00:00 to 24:00:00): 0 and the seconds, or -1. */
int wl_solar_parse_time(const char *s, double *seconds);

/* The unit direction towards a sun at (elevation, geographic azimuth) in scene coordinates
 * (Y up), north along scene azimuth north_deg (counted from +x towards +z, as the sun's
 * azimuth_deg is; -90 puts north on -z and east on +x). */
void wl_solar_direction(double elevation_deg, double azimuth_deg, double north_deg,
                        double d[3]);

#endif
