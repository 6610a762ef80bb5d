/* sun_flat.h: the flat-water sun scene that test_pm.c and test_sppm.c render, as one JSON
 * string with the integrator object left to the test: SUN_FLAT_JSON("{\"type\": ...}").
 *
 * A delta sun (irradiance 1, 60 degrees elevation, so 30 degrees from the zenith) through a
 * flat water sheet (y = 1; dielectric, ior 1.33 below, 1 above) onto a Lambert floor
 * (y = 0, albedo 0.5), both 8 x 8 m; the camera under the water (y = 0.9) looks straight
 * down with a 60 degree field, 32 x 32 pixels at 8 spp: it sees a 1.04 x 1.04 m patch
 * (+-0.52 m) of the floor. With max_depth 2 in the integrator, no light returns from the
 * sheet's underside, so the patch's radiance is rho/pi cos(30) T(30) (T the Fresnel
 * transmittance) everywhere. */
#ifndef WL_SUN_FLAT_H
#define WL_SUN_FLAT_H

#define SUN_FLAT_JSON(integrator)                                                            \
  "{\"camera\": {\"position\": [0, 0.9, 0], \"look_at\": [0, 0, 0.001], \"up\": [0, 0, 1],"  \
  "             \"fov_deg\": 60},"                                                           \
  " \"film\": {\"width\": 32, \"height\": 32, \"spp\": 8},"                                  \
  " \"integrator\": " integrator ","                                                         \
  " \"materials\": [{\"name\": \"floor\", \"type\": \"lambert\", \"albedo\": [0.5, 0.5, 0.5]}," \
  "               {\"name\": \"water\", \"type\": \"dielectric\", \"ior_inside\": 1.33,"      \
  "                \"ior_outside\": 1.0}],"                                                  \
  " \"shapes\": [{\"type\": \"quad\", \"material\": \"floor\","                              \
  "              \"corners\": [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]},"           \
  "             {\"type\": \"quad\", \"material\": \"water\","                               \
  "              \"corners\": [[-4, 1, -4], [-4, 1, 4], [4, 1, 4], [4, 1, -4]]}],"          \
  " \"lights\": [{\"type\": \"sun\", \"elevation_deg\": 60, \"irradiance\": 1,"              \
  "              \"angular_radius_deg\": 0}]}"

#endif
