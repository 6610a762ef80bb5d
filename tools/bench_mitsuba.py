#!/usr/bin/env python3
"""bench_mitsuba.py: waterlight pt against Mitsuba 3's `path` integrator on the same pool.

Run by `make bench` after wl_bench (`make deps-bench` installs Mitsuba from PyPI into
build/mitsuba-venv, and the Makefile points Dr.Jit at Debian's libllvm19 through
DRJIT_LIBLLVM_PATH: Dr.Jit 1.5 refuses LLVM 14, and LLVM 15 aborts compiling its kernels).
By hand (without DRJIT_LIBLLVM_PATH the tool uses Debian's libLLVM.so.19.1 where it exists):

  build/mitsuba-venv/bin/python tools/bench_mitsuba.py [--quick] [--pairs N] [--json FILE]

What it does, in order (files under build/bench-mitsuba/, or --out):
  1. exports the scene's FFT water once with `waterlight ocean SCENE --frame 0 --export
     water.ply` (130 050 triangles for scenes/pool.json, with the lattice's normals), and writes
     every quad (walls, floor, light) as a PLY of its two triangles (0,1,2), (0,2,3);
  2. writes the two scenes: pool_wl.json (the scene with the ocean shape replaced by a `mesh`
     of water.ply, so both renderers load the one PLY) and pool_mitsuba.xml (perspective
     camera with the same look-at and vertical fov, box pixel filter, independent sampler;
     two-sided diffuse walls, the dielectric water with the same indices, a one-sided area
     light with a black BSDF, `path` with the same max_depth and rr_depth);
  3. renders a reference with Mitsuba once (--ref-spp, 16 spp a call) and caches it under
     the output folder, keyed by everything that changes the image;
  4. warms both up (one waterlight render, which fills PoCL's kernel cache; one mi.render,
     which compiles Dr.Jit's kernel), then runs --pairs interleaved pairs, the order
     alternating from pair to pair. Times: waterlight's --stats-json render_seconds (its
     render loop: no scene loading, kernel build, BVH build or image writing) and the
     wall time of mi.render up to dr.eval + dr.sync_thread (scene loading and the image
     copy excluded);
  5. prints paths/s for both and their ratio, relMSE against the reference (waterlight
     compare's definition, mean((x-ref)^2/(ref^2+0.01)) over every channel), efficiency
     1/(seconds x relMSE), and checks that the two agree on the mean of every region of a
     4x4 grid within their noise: the seed-to-seed variance per pixel of each renderer's runs
     gives the variance of a region's mean; |z| > 4 in any region fails (exit 3).

Depth conventions (checked against both sources): Mitsuba's max_depth counts path segments
(1 = light seen directly, 2 = direct lighting); waterlight's counts vertices after the camera
(the first hit is depth 0 and still gets next-event estimation), so Mitsuba's max_depth M is
waterlight's M - 1. Russian roulette starts at the same vertex for the same rr_depth in both
(the continuation out of vertex k, k = 0 at the first hit, is rouletted when k + 1 >=
rr_depth). The rule is the same: survival min(max(throughput) * eta^2, 0.95), eta the
product of the relative indices crossed (waterlight keeps eta^2 in the path record,
kernels/shared/path.h), so a path under the water is not cut more often for the 1/1.33^2
its radiance loses entering it.
"""
import argparse
import hashlib
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def fail(msg, code=2):
    print("bench_mitsuba: " + msg, file=sys.stderr)
    sys.exit(code)


def write_quad_ply(path, corners):
    with open(path, "w") as f:
        f.write("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
                "end_header\n")
        for c in corners:
            f.write("%.9g %.9g %.9g\n" % tuple(c))
        f.write("3 0 1 2\n3 0 2 3\n")


def ply_faces(path):
    """The face count of a PLY's header (0 when there is no such file)."""
    if not os.path.exists(path):
        return 0
    with open(path, "rb") as f:
        for line in f:
            w = line.split()
            if w[:2] == [b"element", b"face"]:
                return int(w[2])
            if w[:1] == [b"end_header"]:
                break
    return 0


def rgb3(v):
    return [float(v)] * 3 if isinstance(v, (int, float)) else [float(x) for x in v]


def xml_rgb(v):
    return ",".join("%.9g" % x for x in rgb3(v))


def build_scenes(args, out):
    """Exports the geometry and writes pool_wl.json and pool_mitsuba.xml; returns their paths."""
    with open(args.scene) as f:
        sc = json.load(f)
    if sc.get("media") or sc.get("lights") or rgb3(sc.get("background", 0)) != [0.0] * 3:
        fail("%s: media, listed lights and backgrounds have no Mitsuba export here" % args.scene)
    mats = {m["name"]: m for m in sc["materials"]}
    oceans = [s for s in sc["shapes"] if s["type"] == "ocean"]
    if len(oceans) > 1:
        fail("%s: more than one ocean shape" % args.scene)
    ply = os.path.join(out, "water.ply")
    if oceans:
        r = subprocess.run([args.waterlight, "ocean", args.scene, "--frame", "0", "--export", ply],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode:
            fail("waterlight ocean --export failed:\n" + r.stderr)

    # waterlight: the same scene, the ocean read back from the PLY, our film and depths
    wl = json.loads(json.dumps(sc))
    wl["description"] = "generated by tools/bench_mitsuba.py from %s" % args.scene
    wl["film"] = {"width": args.width, "height": args.height, "spp": args.spp}
    wl["integrator"] = {"type": "pt", "max_depth": args.max_depth - 1, "rr_depth": args.rr_depth,
                        "seed": 0}
    wl["shapes"] = [{"name": s.get("name", "water"), "type": "mesh", "material": s["material"],
                     "file": "water.ply"} if s["type"] == "ocean" else s for s in sc["shapes"]]
    wl_path = os.path.join(out, "pool_wl.json")
    with open(wl_path, "w") as f:
        json.dump(wl, f, indent=1)

    cam = sc["camera"]
    x = ['<scene version="3.0.0">',
         '<integrator type="path">',
         '  <integer name="max_depth" value="%d"/>' % args.max_depth,
         '  <integer name="rr_depth" value="%d"/>' % args.rr_depth,
         '</integrator>',
         '<sensor type="perspective">',
         '  <string name="fov_axis" value="y"/>',
         '  <float name="fov" value="%.9g"/>' % cam["fov_deg"],
         '  <transform name="to_world"><lookat origin="%s" target="%s" up="%s"/></transform>'
         % (xml_rgb(cam["position"]), xml_rgb(cam["look_at"]), xml_rgb(cam.get("up", [0, 1, 0]))),
         '  <sampler type="independent"><integer name="sample_count" value="%d"/></sampler>'
         % args.spp,
         '  <film type="hdrfilm">',
         '    <integer name="width" value="%d"/><integer name="height" value="%d"/>'
         % (args.width, args.height),
         '    <string name="pixel_format" value="rgb"/><rfilter type="box"/>',
         '  </film>',
         '</sensor>']
    for name, m in mats.items():
        if m["type"] == "lambert":
            if not isinstance(m["albedo"], (list, int, float)):
                fail("material %s: textured albedo has no Mitsuba export here" % name)
            # waterlight's lambert reflects on both sides (bsdf.h flips n to wo's side)
            x += ['<bsdf type="twosided" id="%s"><bsdf type="diffuse">'
                  '<rgb name="reflectance" value="%s"/></bsdf></bsdf>'
                  % (name, xml_rgb(m["albedo"]))]
        elif m["type"] == "dielectric":
            if rgb3(m.get("tint", 1)) != [1.0] * 3:
                fail("material %s: tinted dielectric has no Mitsuba export here" % name)
            x += ['<bsdf type="dielectric" id="%s"><float name="int_ior" value="%.9g"/>'
                  '<float name="ext_ior" value="%.9g"/></bsdf>'
                  % (name, m.get("ior_inside", 1.33), m.get("ior_outside", 1.0))]
        elif m["type"] == "emitter":
            # waterlight's emitter ends the path: it reflects nothing
            x += ['<bsdf type="diffuse" id="%s"><rgb name="reflectance" value="0,0,0"/></bsdf>'
                  % name]
        else:
            fail("material %s: type %s has no Mitsuba export here" % (name, m["type"]))
    for i, s in enumerate(sc["shapes"]):
        if s["type"] == "quad":
            fn = "shape%d_%s.ply" % (i, s.get("name", "quad"))
            write_quad_ply(os.path.join(out, fn), s["corners"])
        elif s["type"] == "ocean":
            fn = "water.ply"
        else:
            fail("shapes[%d]: type %s has no Mitsuba export here" % (i, s["type"]))
        m = mats[s["material"]]
        x += ['<shape type="ply"><string name="filename" value="%s"/><ref id="%s"/>'
              % (fn, s["material"])]
        if m["type"] == "emitter":
            if not isinstance(m["radiance"], (list, int, float)):
                fail("material %s: textured emitter has no Mitsuba export here" % s["material"])
            x += ['  <emitter type="area"><rgb name="radiance" value="%s"/></emitter>'
                  % xml_rgb(m["radiance"])]
        x += ['</shape>']
    x += ['</scene>']
    mi_path = os.path.join(out, "pool_mitsuba.xml")
    with open(mi_path, "w") as f:
        f.write("\n".join(x) + "\n")
    return wl_path, mi_path


class Waterlight:
    def __init__(self, args, scene, out):
        self.args, self.scene, self.out = args, scene, out

    def render(self, seed, tag):
        exr = os.path.join(self.out, "wl_%s.exr" % tag)
        st = os.path.join(self.out, "wl_%s.json" % tag)
        cmd = [self.args.waterlight, "render", self.scene, "--quiet", "-o", exr, "--stats-json", st,
               "--set", "integrator.seed=%d" % seed]
        for kv in self.args.wl_set:
            cmd += ["--set", kv]
        r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode:
            fail("%s failed (%d):\n%s" % (" ".join(cmd), r.returncode, r.stderr), 1)
        with open(st) as f:
            stats = json.load(f)
        return float(stats["render_seconds"]), read_exr(exr), stats


class Mitsuba:
    def __init__(self, args, xml):
        import mitsuba as mi
        import drjit as dr
        mi.set_variant(args.variant)
        self.mi, self.dr = mi, dr
        self.scene = mi.load_file(xml)
        self.version = "Mitsuba %s, Dr.Jit %s, %s" % (mi.__version__, dr.__version__, args.variant)

    def render(self, seed, spp):
        mi, dr = self.mi, self.dr
        t0 = time.perf_counter()
        img = mi.render(self.scene, spp=spp, seed=seed)
        dr.eval(img)
        dr.sync_thread()
        t = time.perf_counter() - t0
        return t, np.array(img, dtype=np.float64)[:, :, :3]


def read_exr(path):
    import mitsuba as mi
    a = np.array(mi.Bitmap(path), dtype=np.float64)
    return a[:, :, :3]


def write_exr(path, a):
    import mitsuba as mi
    tmp = path + ".tmp.exr"
    mi.Bitmap(a.astype(np.float32)).write(tmp)
    os.replace(tmp, path)


def relmse(a, ref):
    return float(np.mean((a - ref) ** 2 / (ref * ref + 0.01)))


def reference(args, out, mit, wl_scene, mi_xml):
    """Mitsuba at --ref-spp (16 spp a call, seeds 100000+), cached by a key over the scene
    files, the PLYs, the settings and Mitsuba's version."""
    h = hashlib.sha256()
    for p in [wl_scene, mi_xml] + sorted(os.path.join(out, f) for f in os.listdir(out)
                                         if f.endswith(".ply")):
        with open(p, "rb") as f:
            h.update(f.read())
    h.update(("%s %d" % (mit.version, args.ref_spp)).encode())
    path = os.path.join(out, "ref_%dx%d_%dspp_%s.exr" % (args.width, args.height, args.ref_spp,
                                                          h.hexdigest()[:12]))
    if os.path.exists(path):
        return read_exr(path), path, 0.0, True
    chunk = 16
    n = max(1, args.ref_spp // chunk)
    acc, t = None, 0.0
    for k in range(n):
        dt, img = mit.render(100000 + k, chunk)
        t += dt
        acc = img if acc is None else acc + img
        print("bench_mitsuba: reference %d/%d spp (%.0f s)" % ((k + 1) * chunk, n * chunk, t),
              file=sys.stderr, flush=True)
    acc /= n
    write_exr(path, acc)
    return acc, path, t, False


def region_check(wl_imgs, mi_imgs, ref, grid):
    """z per region of the difference of the two renderers' mean images, the variance of a
    region's mean from the seed-to-seed variance per pixel (pixels are independent); the
    whole image is the last row. The
    reference's region mean is listed too, with each renderer's z against it (its own noise
    left out: at --ref-spp it is small next to the runs')."""
    def stats(imgs):
        y = np.stack([im.mean(axis=2) for im in imgs])  # runs x H x W, mean of RGB
        n = y.shape[0]
        var_px = y.var(axis=0, ddof=1) if n > 1 else None
        return y.mean(axis=0), var_px, n
    mw, vw, nw = stats(wl_imgs)
    mm, vm, nm = stats(mi_imgs)
    if vw is None or vm is None:
        return None
    H, W = mw.shape
    mr = ref.mean(axis=2)
    rows = []
    cells = [(gx, gy) for gy in range(grid) for gx in range(grid)] + [None]
    for cell in cells:
        if cell is None:  # the whole image last: a difference spread thin over every region
            sl = (slice(0, H), slice(0, W))
        else:
            gx, gy = cell
            sl = (slice(gy * H // grid, (gy + 1) * H // grid),
                  slice(gx * W // grid, (gx + 1) * W // grid))
        npx = mw[sl].size
        a, b = mw[sl].mean(), mm[sl].mean()
        var = vw[sl].sum() / npx ** 2 / nw + vm[sl].sum() / npx ** 2 / nm
        z = (a - b) / math.sqrt(var) if var > 0 else (0.0 if a == b else math.inf)
        c = mr[sl].mean()
        zw = (a - c) / math.sqrt(vw[sl].sum() / npx ** 2 / nw)
        zm = (b - c) / math.sqrt(vm[sl].sum() / npx ** 2 / nm)
        rows.append({"region": list(cell) if cell else "image", "waterlight": a, "mitsuba": b,
                     "reference": c,
                     "z_waterlight_ref": zw, "z_mitsuba_ref": zm,
                     "rel_diff": (a - b) / b if b else math.nan,
                     "sigma_rel": math.sqrt(var) / b if b else math.nan, "z": z})
    return rows


def fmt_val(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "%12s" % "n/a"
    return "%12.4g" % v if abs(v) >= 1e6 or 0 < abs(v) < 0.1 else "%12.3f" % v


def spread(v):
    return "median of %d, %.4g-%.4g" % (len(v), min(v), max(v))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="development: 125x125, 4 spp, 2 pairs, 256-spp reference")
    ap.add_argument("--scene", default=os.path.join(ROOT, "scenes/pool.json"))
    ap.add_argument("--waterlight", default=os.environ.get("WL_BIN",
                                                           os.path.join(ROOT, "build/waterlight")))
    ap.add_argument("--out", default=os.path.join(ROOT, "build/bench-mitsuba"))
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("--spp", type=int)
    ap.add_argument("--pairs", type=int)
    ap.add_argument("--ref-spp", type=int)
    ap.add_argument("--max-depth", type=int, default=16, help="Mitsuba's convention (segments)")
    ap.add_argument("--rr-depth", type=int, default=8)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--grid", type=int, default=4, help="regions a side for the mean check")
    ap.add_argument("--z-max", type=float, default=4.0)
    ap.add_argument("--json", help="write the rows and the region check as JSON")
    ap.add_argument("--wl-set", action="append", default=[], metavar="PATH=VALUE",
                    help="an extra --set for waterlight's renders, e.g. a planted mismatch "
                    "(materials[light].radiance=44) to see the region check fail")
    args = ap.parse_args()
    d = dict(width=125, height=125, spp=4, pairs=2, ref_spp=256) if args.quick else \
        dict(width=500, height=500, spp=16, pairs=5, ref_spp=1024)
    for k, v in d.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if args.pairs < 2:
        fail("--pairs must be >= 2 (the region check needs the seed-to-seed variance)")
    llvm19 = "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1"
    if "DRJIT_LIBLLVM_PATH" not in os.environ and os.path.exists(llvm19):
        os.environ["DRJIT_LIBLLVM_PATH"] = llvm19  # read when drjit is imported, below
    os.environ.setdefault("POCL_CACHE_DIR", os.path.join(ROOT, "build/pocl-cache"))
    os.environ.setdefault("WL_KERNEL_DIR", os.path.join(ROOT, "kernels"))
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    args.scene = os.path.abspath(args.scene)
    load0 = os.getloadavg()
    date = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())

    wl_scene, mi_xml = build_scenes(args, out)
    wl = Waterlight(args, wl_scene, out)
    mit = Mitsuba(args, mi_xml)
    ref, ref_path, ref_s, cached = reference(args, out, mit, wl_scene, mi_xml)

    _, _, wstats = wl.render(0, "warmup")
    mit.render(0, args.spp)
    t_wl, t_mi, r_wl, r_mi, im_wl, im_mi, c_wl = [], [], [], [], [], [], []
    for i in range(args.pairs):
        order = ("wl", "mi") if i % 2 == 0 else ("mi", "wl")
        for who in order:
            if who == "wl":
                t, img, st = wl.render(1000 + i, "run%d" % i)
                c_wl.append(float(st.get("compile_seconds", math.nan)))
                t_wl.append(t); im_wl.append(img); r_wl.append(relmse(img, ref))
            else:
                t, img = mit.render(1000 + i, args.spp)
                write_exr(os.path.join(out, "mi_run%d.exr" % i), img)
                t_mi.append(t); im_mi.append(img); r_mi.append(relmse(img, ref))
            print("bench_mitsuba: pair %d %s %.2f s relMSE %.3f" %
                  (i, who, (t_wl if who == "wl" else t_mi)[-1],
                   (r_wl if who == "wl" else r_mi)[-1]), file=sys.stderr, flush=True)
    if any(im.shape != ref.shape for im in im_wl + im_mi):
        fail("image sizes differ: %s" % sorted({im.shape for im in im_wl + im_mi + [ref]}), 1)
    regions = region_check(im_wl, im_mi, ref, args.grid)
    load1 = os.getloadavg()

    paths = args.width * args.height * args.spp
    med = lambda v: float(np.median(v))
    pw, pm = [paths / t for t in t_wl], [paths / t for t in t_mi]
    ew = [1 / (t * r) for t, r in zip(t_wl, r_wl)]
    em = [1 / (t * r) for t, r in zip(t_mi, r_mi)]
    zmax = max(abs(r["z"]) for r in regions)
    dmax = max(abs(r["rel_diff"]) for r in regions)
    ok = zmax <= args.z_max
    setting = "%dx%d, %d spp, Mitsuba max_depth %d = waterlight %d, rr_depth %d" % (
        args.width, args.height, args.spp, args.max_depth, args.max_depth - 1, args.rr_depth)
    if args.wl_set:
        setting += "; waterlight --set " + " --set ".join(args.wl_set)
    rows = [
        ("setup", math.nan, "", setting),
        ("waterlight pt render", med(t_wl), "s",
         spread(t_wl) + "; --stats-json render_seconds (program build, "
         "from PoCL's warm cache, at most %.2f s, left out)" % max(c_wl)),
        ("mitsuba path render", med(t_mi), "s", spread(t_mi) + "; mi.render after a warm-up"),
        ("waterlight paths/s", med(pw) * 1e-6, "M/s", spread([p * 1e-6 for p in pw])),
        ("mitsuba paths/s", med(pm) * 1e-6, "M/s", spread([p * 1e-6 for p in pm])),
        ("paths/s waterlight/mitsuba", med(pw) / med(pm), "x",
         "ratio of the medians, pairs interleaved"),
        ("paths/s waterlight/mitsuba per pair", med([a / b for a, b in zip(pw, pm)]), "x",
         "median of each pair's ratio (steadier while the machine's speed drifts), " +
         spread([a / b for a, b in zip(pw, pm)])),
        ("waterlight relMSE", med(r_wl), "", spread(r_wl) + "; vs the reference"),
        ("mitsuba relMSE", med(r_mi), "", spread(r_mi)),
        ("waterlight relMSE at mitsuba's time", med(r_wl) * med(t_wl) / med(t_mi), "",
         "relMSE x t_wl / t_mi (relMSE ~ 1/time)"),
        ("efficiency waterlight", med(ew), "1/s", "1/(seconds x relMSE), " + spread(ew)),
        ("efficiency mitsuba", med(em), "1/s", spread(em)),
        ("efficiency waterlight/mitsuba", med(ew) / med(em), "x", "ratio of the medians"),
        ("efficiency waterlight/mitsuba per pair", med([a / b for a, b in zip(ew, em)]), "x",
         "median of each pair's ratio, " + spread([a / b for a, b in zip(ew, em)])),
        ("region means", zmax, "max |z|",
         "%s: %dx%d regions and the whole image (z %+.2f, rel diff "
         "%+.2f %%), max |rel diff| %.2f %%, tolerance |z| <= %g from both renderers' seed-to-seed "
         "variance" % ("agree" if ok else "DIFFER", args.grid, args.grid, regions[-1]["z"],
                       100 * regions[-1]["rel_diff"], 100 * dmax, args.z_max)),
        ("reference", float(args.ref_spp), "spp", "Mitsuba, %s%s; its own noise adds about "
         "%.3f to every relMSE (mitsuba's x spp/ref_spp)" % (
            "cached " if cached else "rendered in %.0f s, " % ref_s,
            os.path.relpath(ref_path, ROOT),
            med(r_mi) * args.spp / args.ref_spp)),
    ]
    print("\nbench_mitsuba %s  (%s)" % (" ".join(sys.argv[1:]), date))
    print("peer      %s; waterlight %s" % (mit.version, wstats.get("device", "?")))
    print("scene     %s: water %d triangles from water.ply in both, %d triangles in all" %
          (os.path.relpath(args.scene, ROOT), ply_faces(os.path.join(out, "water.ply")),
           int(wstats.get("triangles", -1))))
    print("load      %.2f %.2f %.2f at start, %.2f %.2f %.2f at end (1/5/15 min)" % (load0 + load1))
    wn = max(len(r[0]) for r in rows)
    print("\n%-8s  %-*s  %12s  %-7s  %s" % ("section", wn, "name", "value", "unit", "note"))
    for name, v, unit, note in rows:
        print("%-8s  %-*s  %s  %-7s  %s" % ("mitsuba", wn, name, fmt_val(v), unit, note))
    print("\nregion means (mean of RGB; region (x,y), y down): waterlight, mitsuba, their rel diff,"
          " its 1-sigma, z; the reference, z of each against it")
    for r in regions:
        print("  %-5s %9.4f %9.4f  %+6.2f %%  %5.2f %%  %+5.2f   %9.4f  %+5.2f %+5.2f" %
              ("(%d,%d)" % tuple(r["region"]) if r["region"] != "image" else "all",
               r["waterlight"], r["mitsuba"],
               100 * r["rel_diff"], 100 * r["sigma_rel"], r["z"], r["reference"],
               r["z_waterlight_ref"], r["z_mitsuba_ref"]))
    if args.json:
        doc = {"date": date, "args": sys.argv[1:], "peer": mit.version,
               "load": list(load0) + list(load1),
               "rows": [{"section": "mitsuba", "name": n, "value": None if math.isnan(v) else v,
                         "unit": u, "note": t} for n, v, u, t in rows],
               "runs": {"waterlight_s": t_wl, "mitsuba_s": t_mi, "waterlight_relmse": r_wl,
                        "mitsuba_relmse": r_mi}, "regions": regions}
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=1)
    if not ok:
        fail("the two images differ in a region by more than their noise (|z| %.1f > %g): "
             "the scenes are not the same work" % (zmax, args.z_max), 3)


if __name__ == "__main__":
    main()
