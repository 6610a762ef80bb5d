/* sky.h: the daylight sky of Preetham, Shirley and Smits 1999 ("A Practical Analytic Model
 * for Daylight", SIGGRAPH 99), host side: its parameters for a turbidity and a sun
 * direction, its radiance in any direction, the radiance of its sun's disk, and the block
 * of floats the kernels evaluate it from (kernels/shared/sky.h).
 *
 * The model, as the paper's appendix gives it:
 *  - luminance Y and chromaticity x, y in a view direction at zenith angle theta and angle
 *    gamma from the sun: c = c_z F_c(theta, gamma) / F_c(0, theta_s), with Perez et al.'s
 *    F(theta, gamma) = (1 + A e^{B / cos theta}) (1 + C e^{D gamma} + E cos^2 gamma) and
 *    A..E linear in the turbidity T (appendix A.2);
 *  - the zenith luminance Y_z = (4.0453 T - 4.9710) tan chi - 0.2155 T + 2.4192 (kcd/m^2),
 *    chi = (4/9 - T/120)(pi - 2 theta_s), and the zenith chromaticities x_z, y_z, cubic in
 *    theta_s and quadratic in T (appendix A.2);
 *  - the sun: its spectral radiance outside the atmosphere times the transmittances of
 *    appendix A.1 along the relative optical air mass m = 1 / (cos theta_s + 0.15 (93.885 -
 *    theta_s[deg])^-1.253): Rayleigh exp(-0.008735 lambda^-4.08 m), aerosols (Angstrom)
 *    exp(-beta lambda^-1.3 m) with beta = 0.04608 T - 0.04586, and ozone exp(-k_o l m),
 *    l = 0.35 cm, k_o from the paper's table 2 (lambda in um).
 *    Simplifications (documented in docs/scenes.md): the sun outside the atmosphere is a
 *    5778 K black body (no limb darkening; its luminance is within 1 % of the measured
 *    extraterrestrial spectrum's), and the mixed gases' and water vapour's absorption are
 *    left out: they absorb only above 690 nm, where the colour matching functions are
 *    below 1 % of their peak.
 *
 * Units and colour: the renderer's RGB is linear sRGB (Rec. 709 primaries, D65 white).
 * CIE XYZ is converted with the IEC 61966-2-1 matrix. Radiance is in W m^-2 sr^-1 "at 555 nm":
 * luminance / 683 lm/W, so that Y is the photometric radiance over 683 (the paper's kcd/m^2
 * times 1000/683). The sun's spectrum is taken to XYZ with the CIE 1931 2-degree colour
 * matching functions, in the multi-lobe Gaussian fit of Wyman, Sloan and Shirley 2013 (JCGT
 * 2(2)), integrated over 360-830 nm, so the sky and its sun are in the same unit. Negative
 * RGB (a chromaticity outside the sRGB gamut) is clamped to 0.
 *
 * Range and the dark: T in [WL_SKY_T_MIN, WL_SKY_T_MAX] (where Y_z and every Perez factor
 * stay positive for every sun above the horizon). The model is fitted for suns above the
 * horizon. For a sun below it the sky is the model's at a sun on the horizon (the same
 * azimuth) times a fade that falls smoothly (smoothstep, C1) from 1 at elevation 0 to 0 at
 * WL_SKY_DARK_DEG below; the sun's disk fades the same way. Directions below the horizon
 * see black (the sea's scenes supply the ground). No input in range gives NaN or Inf.
 */
#ifndef WL_SKY_H
#define WL_SKY_H

#define WL_SKY_T_MIN 1.7
#define WL_SKY_T_MAX 10.0
#define WL_SKY_DARK_DEG 6.0            /* civil twilight: the sky is black below this */
#define WL_SKY_SUN_RADIUS_DEG 0.26667  /* the real sun's angular radius (its solid angle) */
#define WL_SKY_KCD_TO_W (1000.0 / 683.0) /* kcd/m^2 -> W m^-2 sr^-1 at 555 nm */

/* The kernels' parameter block (floats; kernels/shared/sky.h reads the same layout):
 * [0..2] unit sun direction, [3] the radiance scale (scale x fade x WL_SKY_KCD_TO_W),
 * then for Y, x, y (6 floats each from 4, 10, 16): A, B, C, D, E and c_z / F_c(0, theta_s). */
#define WL_SKY_BLOCK 24

typedef struct {
  double turbidity;
  double sun[3];          /* unit, towards the sun */
  double theta_s;         /* the sun's zenith angle the model uses (<= pi/2), rad */
  double fade;            /* 1 for a sun above the horizon, to 0 at WL_SKY_DARK_DEG below */
  double perez[3][5];     /* A..E of Y, x, y */
  double zenith[3];       /* Y_z (kcd/m^2), x_z, y_z */
  double norm[3];         /* c_z / F_c(0, theta_s) */
} wl_sky_model;

/* The model for turbidity t and the unit direction sun_dir towards the sun (Y up).
 * Returns 0, or -1 for t out of range or a zero direction. */
int wl_sky_setup(double t, const double sun_dir[3], wl_sky_model *m);

/* Preetham's zenith luminance (kcd/m^2) and chromaticity at sun zenith angle theta_s. */
double wl_sky_zenith_luminance(double t, double theta_s);
void wl_sky_zenith_chroma(double t, double theta_s, double *x, double *y);
/* The Perez function with coefficients c[5] at view zenith angle theta and sun angle gamma. */
double wl_sky_perez(const double c[5], double theta, double gamma);

/* The sky's luminance (kcd/m^2, fade included) and chromaticity towards unit dir; all 0
 * below the horizon. */
void wl_sky_xyY(const wl_sky_model *m, const double dir[3], double xyY[3]);
/* Its radiance (linear sRGB, W m^-2 sr^-1 as above) towards unit dir, times scale. */
void wl_sky_rgb(const wl_sky_model *m, const double dir[3], double scale, double rgb[3]);
/* Linear sRGB from CIE XYZ (IEC 61966-2-1), not clamped. */
void wl_sky_xyz_to_rgb(const double xyz[3], double rgb[3]);

/* The sun's disk: its radiance (linear sRGB, W m^-2 sr^-1) at the ground for the model's sun
 * zenith angle and turbidity, fade included; and the transmittance of the atmosphere along
 * the sun's path at wavelength lambda_nm. */
void wl_sky_sun_rgb(const wl_sky_model *m, double rgb[3]);
/* The same without the fade, for turbidity t and sun zenith angle theta_s; atmosphere 0:
 * outside it (the black body alone). */
void wl_sky_sun_spectrum_rgb(double t, double theta_s, int atmosphere, double rgb[3]);
double wl_sky_sun_transmittance(double t, double theta_s, double lambda_nm);

/* The kernels' block (WL_SKY_BLOCK floats) for the model and a radiance scale. */
void wl_sky_pack(const wl_sky_model *m, double scale, float blk[WL_SKY_BLOCK]);

#endif
