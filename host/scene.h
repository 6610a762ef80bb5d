/* scene.h: scene files (JSON, cJSON) -> validated host scene -> flat arrays for the device.
 *
 * Contract: wl_scene_load() either returns 0 with a complete scene, or a WL_ERR_* code with a
 * one-line message in err ("scene.json: materials[2].albedo: expected a number or 3 numbers in [0,1]"),
 * leaving *out zeroed (nothing to free). It never touches OpenCL, so all validation happens
 * before any device work. Overrides ("film.spp=16", "materials[0].albedo=[1,0,0]") are applied
 * to the JSON tree before validation; the value is parsed as JSON, or taken as a string when it
 * is not valid JSON. The format is documented in docs/scenes.md. Units: metres, Y up.
 */
#ifndef WL_SCENE_H
#define WL_SCENE_H
#include <stddef.h>
#include <stdint.h>
#include "../kernels/shared/wl_types.h"
#include "../kernels/shared/wl_texture_types.h"
#include "../kernels/shared/wl_media_types.h"
#include "ocean.h"

#define WL_SCENE_NAME_MAX 64
#define WL_PATH_MAX 1024

/* Limits enforced by the loader (docs/scenes.md lists every per-field range). */
#define WL_SCENE_MAX_FILE_BYTES (64 << 20) /* scene file size */
#define WL_SCENE_MAX_DEPTH 64              /* JSON nesting, overrides included */
/* Geometry limits: a build may set lower ones with -D (the fuzz harnesses do, so that
 * inputs stay small; make fuzz, docs/fuzzing.md); the same checks then refuse sooner. */
#ifndef WL_SCENE_MAX_TRIS
#define WL_SCENE_MAX_TRIS (1u << 28)       /* triangles in the whole scene */
#endif
#ifndef WL_SCENE_MAX_VERTS
#define WL_SCENE_MAX_VERTS (1u << 30)
#endif
#define WL_SCENE_MAX_SIDE 16384            /* film width and height */
#define WL_SCENE_MAX_PIXELS 67108864       /* width * height */
#define WL_SCENE_MAX_SPP 1048576
#define WL_SCENE_MAX_GRID 8193             /* grid vertices per side */
#define WL_SCENE_MAX_MATERIALS 4096
#define WL_SCENE_MAX_LIGHTS 1024           /* entries of the "lights" array */
#define WL_SCENE_MAX_PHOTONS 100000000     /* photons of one map or one sppm pass */
#define WL_SCENE_MAX_K 256                 /* nearest photons per estimate */
#define WL_SCENE_MAX_MEDIA 64              /* entries of the "media" object */

/* integrator.type: WL_INTEGRATOR_PT, _PM, _SPPM (kernels/shared/wl_types.h, shared with the
 * kernels) */

/* Photon-mapping knobs ("integrator" object; docs/scenes.md, docs/photon-mapping.md). */
typedef struct {
  uint32_t global_photons;   /* pm: photons emitted for the global map */
  uint32_t caustic_photons;  /* pm: photons emitted towards specular objects */
  int k;                     /* pm: nearest photons per radiance estimate */
  double max_radius;         /* pm: search radius cap (m); 0 = automatic */
  int final_gather;          /* pm: indirect light by one gather bounce (1) or directly (0) */
  double cone_k;             /* pm: cone filter constant (>= 1), 0 = box filter */
  double ellipsoid;          /* pm: flattening of the search sphere along the normal, 0 = off */
  double alpha;              /* sppm: radius reduction, (0,1] */
  uint32_t photons_per_pass; /* sppm */
  double initial_radius;     /* sppm: first-pass radius (m); 0 = automatic */
  int precompute;            /* pm: irradiance precomputed at the photons (Christensen 1999) */
  int volume_beam;           /* pm with media: beam radiance estimate (1) or ray marching (0) */
  double volume_radius;      /* pm with media: beam radius / march search cap (m); 0 = auto */
  int volume_steps;          /* pm with media, ray marching: points per segment */
  int volume_biweight;       /* pm with media, beam: biweight kernel (1) or box (0) */
  int light_mesh;            /* pm: integrator.caustics "light_mesh": the suns' caustics
                                through smooth dielectrics onto planar lambert receivers
                                from the light mesh (host/lightmesh.h), not the caustic map */
  int light_mesh_res;        /* pm, light mesh: texels along the longest receiver side */
  /* sppm with a scattering medium: photon beams (docs/media.md, "Photon beams") */
  int beam_k;                /* first-pass radii: the distance to the k-th nearest beam */
  double beam_radius;        /* first-pass radius (m) everywhere instead; 0 = from beam_k */
  double beam_alpha;         /* radius schedule r_{i+1} = r_i (i + alpha) / (i + 1), (0, 1] */
  int beam_direct;           /* beams also carry L V (next-event estimation then does not) */
} wl_pm_params;

typedef struct {
  double position[3], look_at[3], up[3];
  double fov_deg; /* vertical */
} wl_camera_desc;

/* An "ocean" shape: its parameters and the vertex/triangle ranges it occupies. The loader
 * writes a flat placeholder (y = y_m, normals +y) over the lattice
 * x = origin_x + (first_i + c) L/N, z = origin_z + (first_j + r) L/N, c < nx, r < nz
 * (wl_scene_ocean_coord: a lattice point within 1e-9 L/N of an extent edge is put exactly
 * on it), vertices row-major (rows along z) from first_vert, 2 (nx-1)(nz-1) triangles from
 * first_tri; wl_scene_apply_ocean() (scene_ocean.c) fills in the sea. Lattice index i samples patch
 * grid column (i + N/2) mod N, so the origin translates the whole sea. */
typedef struct {
  wl_ocean_desc desc;
  double y_m;              /* mean water level */
  double time_s;           /* the shape's "time" (s) */
  double origin_m[2];      /* [x, z] of lattice point (0, 0) */
  int foam;                /* whitecaps (host/foam.h): the vertices' normals carry the foam
                              coverage in w (0 otherwise) */
  double foam_fade_s;      /* foam lasts this e-folding time after the breaking */
  double extent_m[4];      /* [xmin, zmin, xmax, zmax] */
  int64_t first_i, first_j;
  size_t nx, nz;
  size_t first_vert, first_tri, num_tris;
} wl_scene_ocean;

/* Undisplaced coordinate of lattice column idx (axis 0: x) or row idx (axis 1: z). */
double wl_scene_ocean_coord(const wl_scene_ocean *so, int axis, size_t idx);

/* An image file a texture reads (loaded at render time by host/texture.c). */
typedef struct {
  char path[WL_PATH_MAX]; /* resolved against the scene file's directory */
  uint32_t wrap, filter;  /* WL_TEX_WRAP_*, WL_TEX_FILTER_* */
  int colorspace;         /* WL_TEX_CS_* (host/texture.h) */
} wl_scene_image;

#define WL_SCENE_MAX_TEXTURES 1024

/* The "sky" background: Preetham et al. 1999's daylight (host/sky.h) with its sun, which the
 * loader appends to the lights as a WL_LIGHT_SUN of the model's radiance. */
typedef struct {
  int on;                /* the background is this sky */
  double turbidity;      /* [WL_SKY_T_MIN, WL_SKY_T_MAX] */
  double sun_dir[3];     /* unit, towards the sun (below the horizon too) */
  double scale;          /* radiance multiplier of sky and sun */
  double sun_radius_deg; /* the sun light's angular radius (its irradiance is the model's) */
  uint32_t sun_light;    /* its index in lights */
} wl_scene_sky;

/* Next-event estimation of the environment (the sky, or an environment image): with
 * sample on and the pt integrator, lights ends with one WL_LIGHT_ENV, sampled from a
 * piecewise-constant table of res[0] x res[1] cells (longitude x latitude) that the
 * renderer builds (host/env_light.h). */
typedef struct {
  int sample;
  int res[2];
  uint32_t light; /* the WL_LIGHT_ENV's index in lights (when sample and pt) */
} wl_scene_env;

typedef struct wl_scene {
  /* camera, film, integrator */
  wl_camera_desc camera;
  int width, height, spp;
  char output[WL_PATH_MAX]; /* film.output, relative to the current directory; "" = none */
  char integrator[16];      /* "pt", "pm" or "sppm" */
  int integrator_type;      /* WL_INTEGRATOR_* */
  wl_pm_params pm;
  int max_depth;            /* maximum path vertices after the camera (default 8) */
  int rr_depth;             /* Russian roulette starts at this depth (default 3) */
  int thesis_shadows;       /* pt: shadow rays pass smooth dielectrics unrefracted (thesis) */
  uint32_t seed;
  float background[3];      /* radiance of escaping rays (default 0); with env_tex its scale */
  int env_map;              /* the background is a lat-long environment image ... */
  uint32_t env_tex;         /* ... textures[env_tex] */
  wl_scene_sky sky;         /* ... or the Preetham sky (sky.on) */
  wl_scene_env env;         /* next-event estimation of either */

  /* geometry: every shape flattened into one indexed triangle list */
  wl_f4 *pos;       /* num_verts positions, w = 0 */
  wl_f4 *nrm;       /* num_verts unit shading normals, w = 0 */
  cl_float2 *uv;    /* num_verts texture coordinates (docs/scenes.md: per shape) */
  size_t num_verts;
  wl_tri *tris;     /* num_tris triangles, .mat indexes materials */
  size_t num_tris;
  size_t num_degenerate; /* zero-area triangles dropped while loading (counted, not fatal) */
  size_t num_normals_repaired; /* mesh vertex normals that were zero-length or not finite,
                                  replaced by the area-weighted normal of the vertex's faces */

  wl_texture *textures;    /* referenced by wl_material.albedo_tex (WL_NO_TEXTURE: none) */
  size_t num_textures;
  wl_scene_image *images;  /* wl_texture.image indexes these */
  size_t num_images;

  wl_material *materials;
  char (*material_names)[WL_SCENE_NAME_MAX];
  size_t num_materials;

  /* lights: one WL_LIGHT_AREA per emissive triangle (from shapes whose material is an
   * emitter), then the "lights" array's sun and point lights. power filled in (W). */
  wl_light *lights;
  size_t num_lights;
  double *sun_irradiance; /* num_lights entries: a sun's mean irradiance (W/m^2), else 0; its
                             power is that times pi R^2, R half the bounds' diagonal */

  /* participating media: media[0] is the vacuum, then the "media" object's entries in file
   * order; wl_material.medium_in/out, wl_light.medium and camera_medium index them */
  wl_medium *media;
  char (*medium_names)[WL_SCENE_NAME_MAX];
  size_t num_media;
  uint32_t camera_medium;

  wl_scene_ocean *oceans; /* "ocean" shapes, in shape order (placeholder vertices) */
  size_t num_oceans;

  float bounds_min[3], bounds_max[3]; /* of all triangles */
  char path[WL_PATH_MAX];             /* the scene file as given */

  /* Questionable input that loaded anyway (a scene left without light, dropped triangles,
   * repaired normals, ...): num_warnings lines "<file>: <json path>: <reason>\n", in the
   * format of the error messages; NULL when none. wl_scene_log_warnings hands them to the
   * log; wl_scene_load_opts.strict makes the first of them the load's error instead. */
  char *warnings;
  size_t num_warnings;
} wl_scene;

/* How to load: zero means the default (no overrides, warnings kept, not fatal). */
typedef struct {
  const char *const *sets; /* nsets "path=value" overrides */
  int nsets;
  int strict;              /* 1: a warning is an error (WL_ERR_SCENE, the warning's line) */
} wl_scene_load_opts;

/* Loads and validates a scene file: JSON (docs/scenes.md), or a glTF 2.0 file (.gltf, .glb)
 * read as the scene {"shapes": [{"type": "gltf", "file": path}]} with its camera and lights
 * (docs/scenes.md, "glTF"). opts NULL: the defaults. */
int wl_scene_load_ex(const char *path, const wl_scene_load_opts *opts, wl_scene *out,
                     char *err, size_t errn);
int wl_scene_load_string_ex(const char *json, const char *name, const char *base_dir,
                            const wl_scene_load_opts *opts, wl_scene *out, char *err,
                            size_t errn);
/* Each of s->warnings to the log (wl_logf), as "warning: <line>". */
void wl_scene_log_warnings(const wl_scene *s);

/* Loads and validates a scene file. sets: nsets "path=value" overrides (wl_scene_load_ex with
 * only those set). */
int wl_scene_load(const char *path, const char *const *sets, int nsets, wl_scene *out,
                  char *err, size_t errn);
/* Same from a JSON string; name is used in messages, base_dir resolves mesh files. */
int wl_scene_load_string(const char *json, const char *name, const char *base_dir,
                         const char *const *sets, int nsets, wl_scene *out, char *err,
                         size_t errn);
/* NULL-safe, idempotent; leaves *s zeroed. */
void wl_scene_free(wl_scene *s);

/* The one place that follows moved vertices: whoever changes s->pos after loading calls this
 * before the BVH build; it recomputes the bounds and what depends on them (the suns' power). */
void wl_scene_geometry_changed(wl_scene *s);
/* The same for vertices that moved where the host does not see them (on the device: an
 * animation, host/animate.c): the caller gives the new bounds of all vertices; s->pos is
 * left as it is. */
void wl_scene_bounds_moved(wl_scene *s, const float lo[3], const float hi[3]);

/* Moves the vertices and normals of s->oceans[index] (see wl_scene_ocean) to an evaluation
 * of o at time_s, then calls wl_scene_geometry_changed. o must have been created (or
 * updated) from s->oceans[index].desc; WL_ERR_ARGS when its resolution differs or the index
 * is out of range. */
cl_int wl_scene_apply_ocean(wl_scene *s, size_t index, wl_ocean *o, double time_s);

#endif
