/* wl_types.h: the structs shared by the host (C11) and the kernels (OpenCL C 1.2).
 *
 * Rules (house style 2.1): only 4-byte scalars and wl_f4 / wl_i4 members, vectors first,
 * every struct padded to a multiple of 16 bytes with named padN fields, no float3, no bool,
 * no pointers, no enums (WL_* constants instead). The host checks sizes and offsets with
 * _Static_assert (host/layout.c) and tests/test_layout.c compares them with what the device
 * compiler reports through kernels/tests/layout_probe.cl. The host reads vector lanes as .s[0..3].
 */
#ifndef WL_TYPES_H
#define WL_TYPES_H

#ifdef __OPENCL_VERSION__
/* On CPUs without AVX-512, clang warns that float16 arguments of non-inlined helpers (the
 * 16-ray packets of bvh.h) change the ABI. Each program is one module, so the ABI is never
 * crossed; under -Werror the warning would refuse to build the kernels on such CPUs (found
 * under valgrind, which makes PoCL target haswell). PoCL accepts no -Wno-* build option. */
#pragma clang diagnostic ignored "-Wpsabi"
typedef float4 wl_f4;
typedef int4 wl_i4;
typedef uint wl_u32;
typedef int wl_i32;
#else
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>
typedef cl_float4 wl_f4;
typedef cl_int4 wl_i4;
typedef cl_uint wl_u32;
typedef cl_int wl_i32;
#endif

/* ---- integrators (integrator.type; the kernels are built with -DWL_INTEGRATOR=one of
 * these, and shared/wl_config.h maps it to capabilities) ---- */
#define WL_INTEGRATOR_PT 0   /* path tracing */
#define WL_INTEGRATOR_PM 1   /* photon mapping: global, caustic and volume maps, once */
#define WL_INTEGRATOR_SPPM 2 /* stochastic progressive photon mapping: a map every pass */

/* ---- materials (wl_material.type) ---- */
#define WL_MAT_LAMBERT 0u
#define WL_MAT_DIELECTRIC 1u    /* smooth: Fresnel, Snell, TIR */
#define WL_MAT_COOK_TORRANCE 2u /* rough dielectric, Walter et al. 2007 */
#define WL_MAT_SEED 3u          /* the thesis's ks/kd/kts/ktd Russian-roulette material */
#define WL_MAT_EMITTER 4u       /* one-sided emitter, black otherwise */
#define WL_MAT_COUNT 5u

/* wl_material.distribution for Cook-Torrance */
#define WL_MF_GGX 0u
#define WL_MF_BECKMANN 1u

/* wl_material.flags */
#define WL_MATF_REFLECT 1u  /* Cook-Torrance: reflection lobe on */
#define WL_MATF_TRANSMIT 2u /* Cook-Torrance: transmission lobe on */
#define WL_MATF_FOAM 4u     /* a foaming sea's surface (WL_FEAT_FOAM): where the vertices'
                               foam coverage (normals' w, host/scene_ocean.c) interpolates to
                               >= 0.5 it is a Lambert surface of albedo `albedo` */

/* 112 bytes.
 * albedo:   rgb Lambert albedo / seed-material diffuse colour; w unused (0)
 * spec:     rgb tint of specular reflection and transmission; w unused (1)
 * emission: rgb radiance of an emitter (front side = side of the shading normal); w unused
 * ior_in:   index on the side opposite the normal (water below a sheet), ior_out: normal side
 * roughness: microfacet alpha (GGX/Beckmann), phong_n: seed-material Phong exponent
 * ks, kd, kts, ktd: seed-material probabilities (sum <= 1, remainder absorbed)
 * albedo_tex: index into the scene's textures (wl_texture, kernels/shared/texture.h) that
 *   replaces albedo at each hit, or WL_NO_TEXTURE; albedo then holds the texture's mean
 *   colour (for the host's power and roulette heuristics)
 * emission_tex: for an emitter, the texture whose value times spec.xyz (the radiance scale)
 *   is the emitted radiance at each point, or WL_NO_TEXTURE; emission then holds the
 *   texture's mean times the scale (the light's power, its selection by power)
 * medium_in, medium_out: the medium interface (pbrt's MediumInterface) of the shape using
 *   this material: indices into the scene's media (wl_medium, 0 = vacuum/air) on the side
 *   opposite the shading normal (in) and on its side (out). A path that crosses the surface
 *   (transmission) moves into the medium of the side it leaves to; WL_MEDIUM_KEEP in both:
 *   not an interface, a crossing path stays in its medium. The host makes one copy of a
 *   material per distinct interface its shapes give it. */
#define WL_NO_TEXTURE 0xffffffffu
#define WL_MEDIUM_KEEP 0xffffffffu
typedef struct {
  wl_f4 albedo;
  wl_f4 spec;
  wl_f4 emission;
  wl_u32 type, distribution, flags, albedo_tex;
  float ior_in, ior_out, roughness, phong_n;
  float ks, kd, kts, ktd;
  wl_u32 medium_in, medium_out, emission_tex, pad1;
} wl_material;

/* ---- lights (wl_light.type) ---- */
#define WL_LIGHT_AREA 0u  /* one emissive triangle */
#define WL_LIGHT_SUN 1u   /* distant disk */
#define WL_LIGHT_POINT 2u /* isotropic point */
#define WL_LIGHT_ENV 3u   /* the environment at infinity (sky or image), importance-sampled */

/* 96 bytes.
 * AREA:  p0 = vertex 0, e1 = v1 - v0, e2 = v2 - v0, n_area = (unit front normal, area),
 *        radiance = rgb emitted radiance, prim = triangle index.
 * SUN:   p0 = unit direction towards the sun (w = cos of the angular radius),
 *        radiance = rgb radiance of the disk, n_area.w = solid angle of the disk (sr).
 *        A sun of angular radius 0 is a delta light: radiance then holds the irradiance.
 * POINT: p0 = position, radiance = rgb intensity (W/sr).
 * ENV:   the escaping rays' environment as a light (WL_FEAT_ENV_LIGHT, pt only): radiance =
 *        rgb scale of the environment image (1 for the sky, whose scale is in its block),
 *        prim = the image's textures index (WL_NO_TEXTURE: the sky); its sampling table
 *        follows the cdf (and the sky block) in the light_cdf buffer (shared/env.h).
 * power (rgb-average, W) selects lights in proportion; cdf array is separate.
 * medium: the medium the light emits into (index into the scene's media, 0 = vacuum): an
 *   area light's is its material's medium_out (its front side), a point light's its
 *   "medium", the sun's always 0 (it shines from outside everything). */
typedef struct {
  wl_f4 p0;
  wl_f4 e1;
  wl_f4 e2;
  wl_f4 n_area;
  wl_f4 radiance;
  wl_u32 type, prim;
  float power;
  wl_u32 medium;
} wl_light;

/* Triangle for shading: vertex indices and material. 16 bytes. */
typedef struct {
  wl_u32 v0, v1, v2, mat;
} wl_tri;

/* ---- BVH4 (built on the host, host/bvh.c; traversed by kernels/shared/bvh.h) ----
 * A node holds the bounds of its four children as SoA lanes so one float4 slab test checks
 * all four. child[i] >= 0: inner node index. child[i] < 0 and != WL_BVH_EMPTY: leaf,
 * ~child[i] = (first_packet << WL_BVH_LEAF_SHIFT) | (packet_count - 1).
 * Empty lanes have min = +INF, max = -INF so they never pass the slab test. 112 bytes. */
#define WL_BVH_EMPTY ((wl_i32)0x80000000)
#define WL_BVH_LEAF_SHIFT 3
#define WL_BVH_STACK 64
typedef struct {
  wl_f4 min_x, max_x, min_y, max_y, min_z, max_z;
  wl_i4 child;
} wl_bvh4_node;

/* Four triangles in SoA for a 4-wide watertight test. prim.s[i] = triangle index, -1 for a
 * padding lane (its vertices are all zero: degenerate, never hit). 160 bytes. */
typedef struct {
  wl_f4 v0x, v0y, v0z;
  wl_f4 v1x, v1y, v1z;
  wl_f4 v2x, v2y, v2z;
  wl_i4 prim;
} wl_tri4;

/* ---- frame parameters, one __constant block (Cycles KernelData) ---- 256 bytes
 * cam_*: pinhole; a pixel (px,py) in [0,w)x[0,h) maps to
 *   dir = normalize(cam_w + (2(px)/w - 1) cam_u + (1 - 2(py)/h) cam_v)
 *   where |cam_u| = tan(fov/2)*aspect and |cam_v| = tan(fov/2).
 * scene_min/max: bounds of all geometry (w: 0). scene_scale = largest extent (m).
 * sheet_lo/hi[i], i < num_sheets (WL_FEAT_SHEETS): the boxes [lo.x, hi.x] x [lo.y, hi.y] x
 *   [lo.z, hi.z] of the ocean sheets (host/sheets.c): a straight segment that enters the box
 *   through its bottom face and leaves through its top face (or the reverse) crosses the
 *   sheet, so a shadow ray that does is occluded without a traversal (path.h). */
#define WL_MAX_SHEETS 2
typedef struct {
  wl_f4 cam_pos, cam_u, cam_v, cam_w;
  wl_f4 scene_min, scene_max;
  wl_f4 background; /* rgb radiance of rays that escape (constant sky); w unused */
  wl_f4 sheet_lo[WL_MAX_SHEETS], sheet_hi[WL_MAX_SHEETS];
  wl_u32 width, height, spp, seed;
  wl_u32 max_depth, rr_depth, num_lights, num_tris;
  wl_u32 pass, num_pixels, first_pixel, num_area_lights; /* pass = sample index; area
                                  lights are lights[0..num_area_lights), suns/points follow */
  float total_light_power, scene_scale;
  wl_u32 env_tex;       /* textures index of the environment image (WL_FEAT_ENVMAP):
                           background = its lat-long value at the direction times background */
  wl_u32 camera_medium; /* the medium the camera is in (media index, 0 = vacuum) */
  wl_u32 num_sheets;    /* sheet_lo/hi in use (0 without WL_FEAT_SHEETS) */
  wl_u32 pad_[3];
} wl_frame_params;

/* ---- path state (AoS, accessed only by the renderer program, kernels/path_trace.cl) ---- 96 bytes
 * org.w: camera paths: the ray cone's width at org (m); dir.w: its spread angle (rad), for
 *        texture footprints (surface.h pt_cone_footprint); photon paths: 0
 * beta: path throughput (rgb), w = pdf of the last BSDF sample (solid angle), 0 = delta
 * radiance: accumulated rgb, w unused
 * hit: t (INF = miss), u, v, prim (as float bits)
 * medium: the medium the ray travels in (index into the scene's media, 0 = vacuum); set from
 *   the camera's (or the light's) and changed where a path crosses an interface */
#define WL_PATHF_SPECULAR 1u /* last bounce was a delta lobe (no MIS on emitters hit) */
#define WL_PATHF_INSIDE 2u   /* unused, reserved */
#define WL_PATHF_GATHER 4u   /* pm/sppm: a gather ray leaving the first diffuse vertex */
#define WL_PATHF_BG_ONLY 8u  /* with GATHER: counts only the background it escapes to */
/* photon paths (wl_path reused: beta = photon power, pixel = photon index) */
#define WL_PPF_DIFFUSE 16u   /* a diffuse bounce happened */
#define WL_PPF_SPECULAR 32u  /* a non-diffuse (delta or glossy) bounce happened */
#define WL_PPF_VOLUME 64u    /* a scattering in a medium happened */
#define WL_PPF_SFIRST 128u   /* the path's first event was a specular bounce (L S ...) */
#define WL_PPF_LM 256u       /* the first event refracted through a smooth dielectric (the
                                light mesh's L T D class: kernels/shared/lightmesh.h) */
typedef struct {
  wl_f4 org, dir, beta, radiance;
  float t, u, v;
  wl_u32 prim;
  wl_u32 pixel, depth, flags, medium;
} wl_path;
#define PT_MISS 0xffffffffu /* wl_path.prim of a ray that hit nothing */

/* Shadow ray for next-event estimation: contribution added to path[path].radiance when the
 * segment org + s dir, s in (0, dir.w) is free. 48 bytes. */
typedef struct {
  wl_f4 org, dir, contrib; /* dir.w = tmax; contrib.w: path index as uint bits */
} wl_shadow;

/* ---- photons (kernels/shared/photon.h, kd-tree: kernels/shared/kdtree.h) ---- 32 bytes
 * pos:   xyz position (m); w = as_float(bits): bits 0-1 the kd-tree split axis (0 x, 1 y,
 *        2 z, 3 leaf; written by the tree build), bits 2-7 the photon's depth: the bounces
 *        its path made before this vertex (0: straight from the light; 63 also stands for
 *        more), bits 8-15 WL_PHF_* path-type flags,
 *        bits 16-31 the surface's shading normal on the side the photon arrived from
 *        (octahedral 8+8 bits, about 1 degree: photon_normal in photon.h).
 * power: rgb flux (W); w = as_float(the direction the photon travelled, unit, octahedral
 *        16+16 bits: photon_pack_dir / photon_dir in photon.h). It points INTO the surface,
 *        so a photon arrived on the side of n when dot(photon_dir, n) < 0. */
#define WL_PH_AXIS_MASK 3u
#define WL_PH_LEAF 3u
#define WL_PH_DEPTH_SHIFT 2u
#define WL_PH_DEPTH_MASK 0xfcu /* bits 2-7; in a query's mask: a depth limit (kd_type_ok) */
#define WL_PH_DEPTH_MAX 63u
#define WL_PHF_SHIFT 8u
#define WL_PHF_MASK 0xff00u
#define WL_PHF_DIRECT (1u << 8)   /* first hit from the light: L D */
#define WL_PHF_CAUSTIC (1u << 9)  /* only specular bounces before: L S+ D */
#define WL_PHF_INDIRECT (1u << 10) /* a diffuse bounce before: L (S|D)* D (S|D)* D */
#define WL_PHF_ANY (WL_PHF_DIRECT | WL_PHF_CAUSTIC | WL_PHF_INDIRECT)
#define WL_PHF_IRR (1u << 11)      /* precomputed irradiance map: this photon holds a value */
#define WL_PHF_IRR_PICK (1u << 12) /* chosen to hold one: 1 in 4 photons, by a hash of the
                                      photon path and bounce, so the choice is the same in
                                      every frame of an animation (Christensen) */
#define WL_PHF_VOLUME (1u << 13)   /* a volume photon (media): stored at a real collision in
                                      a medium, power = the arriving flux times the albedo
                                      sigma_s / sigma_t, so that sum p(theta) dPhi / V
                                      estimates the in-scattered radiance per metre,
                                      sigma_s int p L dw. No DIRECT/CAUSTIC/INDIRECT bits and
                                      no normal (bits 16-31 zero): surface queries with
                                      WL_PHF_ANY never see it (kernels/shared/volume.h) */
typedef struct {
  wl_f4 pos;
  wl_f4 power;
} wl_photon;

/* Photon tracing parameters, one __constant block per batch. 96 bytes.
 * scene_sphere: bounding sphere of all geometry (xyz centre, w radius); target_sphere: of the
 * specular objects, at which the caustic map's photons are aimed (w = 0: none); target_lo,
 * target_hi: the specular objects' box (padded), which a caustic photon's first ray must meet
 * to be traced (photon_trace.cl ph_aimed).
 * Photons [first, first + count) of a map of `total` emitted (for the caustic map: drawn)
 * photons; each carries power / total. map: WL_PMAP_*. stride: staging slots per photon path
 * (= max_depth): the k-th photon (k < stride) that batch path i stores goes to staging slot
 * k * count + i. */
#define WL_PH_CHUNK 256u  /* slots (plain arrays) or paths (staging) counted per work-item */
#define WL_PM_PRE_RUN 16u /* photons per work-item of pm_precompute (shared/pm.h) */
#define WL_PM_PRE_HINT 1.5f /* its k-NN guess: this times the last search's r^2 */
#define WL_PM_PRE_SUB 6u /* levels of the subtrees whose picks it answers as one batch */
#define WL_PM_PRE_GEO 1.5f /* a batch's radius: this times the r^2 the subtree's density gives */
#define WL_PM_PRE_SHRINK 0.4f /* when that list overflows, a second within this times its r^2 */
#define WL_PMAP_GLOBAL 0u  /* stores every diffuse hit, typed DIRECT/CAUSTIC/INDIRECT */
#define WL_PMAP_CAUSTIC 1u /* aimed at the specular objects, stores only L S+ D */
#define WL_PMAP_SPPM 2u    /* stores every diffuse hit but the direct ones (NEE has those) */
typedef struct {
  wl_f4 scene_sphere;
  wl_f4 target_sphere;
  wl_f4 target_lo, target_hi;
  wl_u32 first, count, total, map;
  wl_u32 seed, max_depth, stride, pass;
} wl_photon_params;

/* The photon estimates' scalars for a whole render, one __constant block read by pt_shade
 * (pm_shade.cl) and sppm_gather. 48 bytes. n_gmap, n_cmap: photons in the maps the estimates
 * read (the precomputed irradiance maps with integrator.precompute); max_r2: the squared k-NN
 * search radius cap; cone_k: the cone filter's constant; flat: the ellipsoid's 1/(1-e)^2 - 1
 * along the normal; final_gather: integrator.final_gather; n_vmap, vol_r, vol_steps: the
 * volume map's photons, the volume estimate's radius (m) and march steps (pm with media);
 * alpha: sppm's radius reduction. */
typedef struct {
  wl_u32 n_gmap, n_cmap, n_vmap, final_gather;
  float max_r2, cone_k, flat, vol_r;
  wl_u32 vol_steps;
  float alpha;
  wl_u32 pad0, pad1;
} wl_estimate_params;

/* SPPM visible point of a camera path in this pass (Hachisuka & Jensen 2009). 48 bytes.
 * x: position, w = as_float(material index); nn: shading normal on the camera's side, w =
 * as_uint the photon depth limit of its vertex (kd_depth_mask);
 * weight: path throughput times 1/p(diffuse part), w = 1 when the point exists this pass. */
typedef struct {
  wl_f4 x, nn, weight;
} wl_vpoint;

/* Ray and hit for the standalone intersection kernels used by tests and the bench. */
typedef struct {
  wl_f4 org, dir; /* dir.w = tmax */
} wl_ray;
typedef struct {
  float t, u, v;
  wl_i32 prim; /* -1: miss */
} wl_hit;

#endif
