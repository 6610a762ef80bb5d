#!/usr/bin/python3
"""scaling.py: how the cost of a waterlight render grows with the work (issue 6).

  tools/scaling.py [run] [--axes resolution,spp,triangles,photons] [--reps N] [--out DIR]
                   [--bin PATH] [--quick]
  tools/scaling.py plot [DIR]          (plots and fits again from DIR/scaling.csv)

run: renders a series of points per axis, each --reps times (default 5; the repetitions go
round robin over the axis's points so that drift of a shared machine hits all alike), one at
a time with every core (no Dask: concurrent renders would time each other), and reads the
seconds from `waterlight render --stats-json`:
  resolution  scenes/pool.json at 4 spp, 125^2 .. 1000^2 pixels (steps of sqrt 2 a side)
  spp         scenes/pool.json at 128x128, 1 .. 256 paths a pixel
  triangles   scenes/pool.json with its water surface at N = 64 .. 1024 (2 N^2 triangles, the
              same picture finer) at 250x250 x 4 spp, and scenes/ocean.json's FFT sea as one
              patch (extent = the 128 m patch, no tiling) at N = 64 .. 1024 at 320x180 x 4 spp
  photons     scenes/pool.json with integrator.type=pm at 128x128 x 4 spp, caustic photons
              3e4 .. 3e6 (global photons a tenth of that): photon tracing, kd-tree build,
              the render loop's k-NN gathers; skipped with a note when the renderer does not
              implement pm (a probe render must report a photon figure in its stats)
Before each series one untimed render fills PoCL's kernel cache, so no point pays the JIT.
kernels/ and scenes/ are copied to a temporary directory first (WL_KERNEL_DIR points there),
so that edits to the tree during a run do not change what is measured (--live: no copy).
Writes DIR/scaling.csv (one row per render; rows of axes not run this time are kept from
the previous file, so axes can be measured one at a time), DIR/<axis>.png (log-log, median
of the reps with min..max bars, the fitted power law dashed) and DIR/fits.txt; prints the
fits.

Fits, on the medians: the power law t = c x^k (least squares in log-log; k is "the fitted
exponent") and, where it reads better, t = a + b x (resolution, spp: a is the fixed cost of a
render loop) or t = a + b log2(x) (the render loop against triangles or photons: a traversal
of a BVH or kd-tree costs about its depth).

Seconds: render_seconds (the render loop: no scene load, kernel compile or BVH build),
bvh_build_ms / 1000 and the whole process (seconds). Needs Debian's /usr/bin/python3 with
python3-numpy and python3-matplotlib (make deps). Exit 0, 1 when a render failed, 2 on bad
arguments. Total machine time with the defaults: about 6 minutes on 2 cores (--quick: 1 rep,
fewer points, for a smoke test).
"""
import argparse
import csv
import json
import math
import os
import shutil
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sweep  # noqa: E402  (render(): one waterlight render with --stats-json)

ROOT = sweep.ROOT
POOL = os.path.join(ROOT, "scenes", "pool.json")
OCEAN = os.path.join(ROOT, "scenes", "ocean.json")

COLUMNS = ["axis", "series", "x", "rep", "status", "seconds", "render_seconds",
           "compile_seconds", "bvh_build_s", "photon_trace_s", "kdtree_s", "precompute_s",
           "triangles",
           "photons_traced", "photons_stored", "width", "height", "spp", "integrator",
           "load1", "message"]

# What each axis's x is, for labels.
XLABEL = {"resolution": "pixels (width x height)", "spp": "paths a pixel (spp)",
          "triangles": "triangles", "photons": "photons traced (global map + caustic photons aimed at the water)"}


def series_defs(quick):
    """[(axis, series, scene, [(x, [--set ...])])]: every point to render."""
    sides = [125, 177, 250, 354, 500, 707, 1000] if not quick else [125, 250, 500]
    spps = [1, 2, 4, 8, 16, 32, 64, 128, 256] if not quick else [1, 4, 16]
    ns = [64, 128, 256, 512, 1024] if not quick else [64, 256]
    photons = [31623, 100000, 316228, 1000000, 3162278] if not quick else [31623, 316228]
    return [
        ("resolution", "pool 4 spp", POOL,
         [(s * s, ["film.width=%d" % s, "film.height=%d" % s, "film.spp=4"]) for s in sides]),
        ("spp", "pool 128x128", POOL,
         [(n, ["film.width=128", "film.height=128", "film.spp=%d" % n]) for n in spps]),
        ("triangles", "pool water N=64..1024, 250x250 x 4 spp", POOL,
         [(n, ["shapes[water].resolution=%d" % n, "film.width=250", "film.height=250",
               "film.spp=4"]) for n in ns]),
        ("triangles", "ocean patch N=64..1024, 320x180 x 4 spp", OCEAN,
         [(n, ["shapes[sea].resolution=%d" % n, "shapes[sea].extent=[-64,-64,64,64]",
               "film.spp=4"]) for n in ns]),
        ("photons", "pool pm, 128x128 x 4 spp", POOL,
         [(p, ["integrator.type=pm", "integrator.caustic_photons=%d" % p,
               "integrator.global_photons=%d" % (p // 10), "film.width=128",
               "film.height=128", "film.spp=4"]) for p in photons]),
    ]


def load1():
    try:
        with open("/proc/loadavg") as f:
            return float(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return ""


def snapshot(tmp):
    """Copies kernels/ and the scenes into tmp, so that edits to the tree during a run (other
    people work on this machine) cannot change what is measured; returns the render env."""
    shutil.copytree(os.path.join(ROOT, "kernels"), os.path.join(tmp, "kernels"))
    shutil.copytree(os.path.join(ROOT, "scenes"), os.path.join(tmp, "scenes"))
    env = dict(os.environ)
    env["WL_KERNEL_DIR"] = os.path.join(tmp, "kernels")
    return env


def render_once(bin_path, scene, sets, tmp, env=None):
    """One render; returns (rc, message, stats dict)."""
    exr, js = os.path.join(tmp, "img.exr"), os.path.join(tmp, "stats.json")
    for p in (exr, js):
        if os.path.exists(p):
            os.remove(p)
    if env is not None:  # the snapshot's copy of the scene
        scene = os.path.join(tmp, "scenes", os.path.basename(scene))
    rc, msg = sweep.render(bin_path, scene, sets, exr, js, 1800, env)
    st = {}
    if rc == 0:
        with open(js) as f:
            st = json.load(f)
    return rc, msg, st


def has_photons(st):
    """The render traced photons: a photon figure in the stats, or the photon kernels on."""
    return any("photon" in k for k in st) or \
        "WL_FEAT_PHOTONS=1" in str(st.get("feature_flags", ""))


def run(args):
    axes = [a for a in args.axes.split(",") if a]
    for a in axes:
        if a not in XLABEL:
            sweep.fail("--axes: unknown axis '%s' (resolution, spp, triangles, photons)" % a)
    if args.reps < 1:
        sweep.fail("--reps must be >= 1")
    if not os.access(args.bin, os.X_OK):
        sweep.fail("%s: no renderer there (make all, or --bin)" % args.bin)
    os.makedirs(args.out, exist_ok=True)
    rows, notes, failed = [], [], 0
    tmp = tempfile.mkdtemp(prefix="wl_scaling_")
    env = snapshot(tmp) if not args.live else None
    t_all = time.time()
    for axis, series, scene, points in series_defs(args.quick):
        if axis not in axes:
            continue
        # warm-up: fills PoCL's cache for this series' kernels (and checks the series works)
        rc, msg, st = render_once(args.bin, scene, points[0][1], tmp, env)
        if axis == "photons" and (rc != 0 or st.get("integrator") != "pm" or
                                  not has_photons(st)):
            why = ("exit %d: %s" % (rc, msg)) if rc != 0 else \
                "accepted but renders without photons"
            notes.append("photons: skipped, integrator.type=pm is not implemented yet (%s)"
                         % why)
            print("scaling.py: " + notes[-1], file=sys.stderr)
            continue
        if rc != 0:
            notes.append("%s / %s: warm-up render failed: exit %d: %s"
                         % (axis, series, rc, msg))
            print("scaling.py: " + notes[-1], file=sys.stderr)
            failed += 1
            continue
        t0 = time.time()
        for rep in range(args.reps):
            for x, sets in points:
                l1 = load1()
                rc, msg, st = render_once(args.bin, scene, sets, tmp, env)
                row = {c: "" for c in COLUMNS}
                row.update(axis=axis, series=series, x=x, rep=rep, load1=l1)
                if rc != 0:
                    row.update(status="error", message="exit %d: %s" % (rc, msg))
                    failed += 1
                else:
                    row.update(status="ok", seconds=st.get("seconds", ""),
                               render_seconds=st.get("render_seconds", ""),
                               compile_seconds=st.get("compile_seconds", ""),
                               bvh_build_s=(st["bvh_build_ms"] / 1000.0
                                            if "bvh_build_ms" in st else ""),
                               triangles=st.get("triangles", ""), width=st.get("width", ""),
                               height=st.get("height", ""), spp=st.get("spp_done", ""),
                               integrator=st.get("integrator", ""))
                    ph = st.get("photons")
                    if isinstance(ph, dict):
                        maps = [m for m in ph.values() if isinstance(m, dict) and
                                "emitted" in m]
                        row.update(photons_traced=sum(m.get("traced", m["emitted"]) for m in maps),
                                   photons_stored=sum(m.get("stored", 0) for m in maps),
                                   photon_trace_s=ph.get("trace_seconds", ""),
                                   kdtree_s=(ph["kdtree_ms"] / 1000.0 if "kdtree_ms" in ph
                                             else ""),
                                   precompute_s=(ph["precompute_ms"] / 1000.0
                                                 if "precompute_ms" in ph else ""))
                rows.append(row)
                if not args.quiet:
                    print("scaling.py: %s %s x=%s rep %d: %s" % (
                        axis, series, x, rep, row["render_seconds"] or row["message"]),
                        file=sys.stderr)
        notes.append("%s / %s: %d points x %d reps in %.0f s"
                     % (axis, series, len(points), args.reps, time.time() - t0))
        print("scaling.py: " + notes[-1], file=sys.stderr)
    shutil.rmtree(tmp, ignore_errors=True)
    notes.append("run of %s: %.0f s of machine time, ended %s, load %s at the end"
                 % (",".join(axes), time.time() - t_all,
                    time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), load1()))
    path = os.path.join(args.out, "scaling.csv")
    # rows and notes of the axes not run this time stay from the previous DIR/scaling.csv
    old_rows, old_notes = read_out(args.out)
    rows = [r for r in old_rows if r.get("axis") not in axes] + rows
    def kept(n):  # "AXIS / series: ...", "AXIS: ..." or "run of AXIS,AXIS: ..."
        words = n.split(" ")
        if n.startswith("run of "):
            return not set(words[2].rstrip(":").split(",")) & set(axes)
        return words[0].rstrip(":") not in axes
    notes = [n for n in old_notes if kept(n)] + notes
    with open(path + ".tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    os.replace(path + ".tmp", path)
    print("scaling.py: wrote %s (%d renders)" % (path, len(rows)), file=sys.stderr)
    report(rows, args.out, notes)
    return 1 if failed else 0


# ---- fits and plots ----

# The column that is x on the plots: what the renderer reports, not the knob that was set.
XCOL = {"triangles": "triangles", "photons": "photons_traced"}


def medians(rows, axis, series, col):
    """[(x, median, min, max)] over the reps of each x, sorted by x (x from XCOL)."""
    by = {}
    for r in rows:
        if r["axis"] != axis or r["series"] != series or r["status"] != "ok" or r[col] == "":
            continue
        x = float(r[XCOL[axis]] if r.get(XCOL.get(axis, ""), "") != "" else r["x"])
        by.setdefault(x, []).append(float(r[col]))
    out = []
    for x in sorted(by):
        v = sorted(by[x])
        n = len(v)
        med = v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])
        out.append((x, med, v[0], v[-1]))
    return out


def fit_power(pts):
    """t = c x^k by least squares on logs; (k, c, r2) or None."""
    import numpy as np
    pts = [p for p in pts if p[0] > 0 and p[1] > 0]
    if len(pts) < 2:
        return None
    lx = np.log([p[0] for p in pts])
    ly = np.log([p[1] for p in pts])
    k, lc = np.polyfit(lx, ly, 1)
    res = ly - (k * lx + lc)
    ss = float(np.sum((ly - ly.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res ** 2)) / ss if ss > 0 else 1.0
    return float(k), float(math.exp(lc)), r2


def fit_affine(pts, log2x=False):
    """t = a + b x (or a + b log2 x); (a, b, r2) or None."""
    import numpy as np
    if len(pts) < 2:
        return None
    x = np.array([math.log2(p[0]) if log2x else p[0] for p in pts])
    y = np.array([p[1] for p in pts])
    b, a = np.polyfit(x, y, 1)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum((y - (a + b * x)) ** 2)) / ss if ss > 0 else 1.0
    return float(a), float(b), r2


# (column, label) of the seconds drawn per axis; the first is the headline.
CURVES = {
    "resolution": [("render_seconds", "render loop"), ("seconds", "whole process")],
    "spp": [("render_seconds", "render loop"), ("seconds", "whole process")],
    "triangles": [("render_seconds", "render loop"), ("bvh_build_s", "BVH build"),
                  ("seconds", "whole process")],
    "photons": [("render_seconds", "render loop (k-NN gathers)"),
                ("photon_trace_s", "photon tracing"), ("kdtree_s", "kd-tree build"),
                ("precompute_s", "irradiance precompute"), ("seconds", "whole process")],
}


def fit_lines(axis, series, col, pts):
    """The fits worth reading, as text lines:
    - the power law t ~ x^k, except for the whole process on the resolution and spp axes
      (a fixed start-up cost bends those; the affine fit says more);
    - t = a + b x for the resolution and spp axes and the photons' whole process;
    - t = a + b log2 x for the render loop against triangles or photons (tree depth)."""
    lines = []
    p = fit_power(pts)
    if p and not (col == "seconds" and axis in ("resolution", "spp")):
        lines.append("%s | %s | %s: t ~ x^%.3f (R^2 %.4f) over x = %g..%g"
                     % (axis, series, col, p[0], p[2], pts[0][0], pts[-1][0]))
    if axis in ("resolution", "spp") or (axis == "photons" and col == "seconds"):
        a = fit_affine(pts)
        if a:
            lines.append("%s | %s | %s: t = %.4g s + %.4g s * x (R^2 %.4f)"
                         % (axis, series, col, a[0], a[1], a[2]))
    if axis in ("triangles", "photons") and col == "render_seconds":
        a = fit_affine(pts, log2x=True)
        if a:
            lines.append("%s | %s | %s: t = %.4g s + %.4g s * log2(x) (R^2 %.4f)"
                         % (axis, series, col, a[0], a[1], a[2]))
    return lines


def report(rows, out_dir, notes=()):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fits = []
    axes = []
    for r in rows:
        if r["axis"] not in axes:
            axes.append(r["axis"])
    for axis in axes:
        series = []
        for r in rows:
            if r["axis"] == axis and r["series"] not in series:
                series.append(r["series"])
        fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=80)
        markers = "osd^v"
        for si, s in enumerate(series):
            for ci, (col, lab) in enumerate(CURVES[axis]):
                pts = medians(rows, axis, s, col)
                if not pts:
                    continue
                xs = [p[0] for p in pts]
                ys = [p[1] for p in pts]
                err = [[p[1] - p[2] for p in pts], [p[3] - p[1] for p in pts]]
                fl = fit_lines(axis, s, col, pts)
                fits += fl
                pw = fit_power(pts)
                if col == "seconds" and axis in ("resolution", "spp"):
                    pw = None  # bent by the fixed start-up cost: the affine fit in fits.txt
                name = "%s: %s" % (s, lab) if len(series) > 1 else lab
                if pw:
                    name += " (k = %.2f)" % pw[0]
                color = "C%d" % ci  # colour: the curve; marker and line: the series
                ax.errorbar(xs, ys, yerr=err, fmt=markers[si % len(markers)],
                            ls="-" if si == 0 else ":", color=color, capsize=2, ms=4, lw=1,
                            label=name)
                if pw:
                    ax.plot(xs, [pw[1] * x ** pw[0] for x in xs], "--", lw=0.7,
                            color=color, alpha=0.6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(XLABEL.get(axis, axis))
        ax.set_ylabel("seconds (median of reps, bars min..max)")
        ax.set_title("waterlight: time against %s (dashed: fitted x^k)" % axis, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = os.path.join(out_dir, "%s.png" % axis)
        fig.savefig(path)
        plt.close(fig)
        print("scaling.py: wrote %s" % path, file=sys.stderr)
    text = "\n".join(fits)
    print(text)
    with open(os.path.join(out_dir, "fits.txt"), "w") as f:
        f.write("# tools/scaling.py fits on the medians (k: fitted exponent)\n")
        f.write(text + "\n")
        for n in notes:
            f.write("# " + n + "\n")


def read_out(out_dir):
    """(rows of DIR/scaling.csv, notes of DIR/fits.txt); empty when they are not there."""
    rows, notes = [], []
    path = os.path.join(out_dir, "scaling.csv")
    if os.path.exists(path):
        with open(path, newline="") as f:
            rows = [{c: r.get(c, "") or "" for c in COLUMNS} for r in csv.DictReader(f)]
    old = os.path.join(out_dir, "fits.txt")
    if os.path.exists(old):
        with open(old) as f:
            notes = [l[2:].rstrip("\n") for l in f if l.startswith("# ") and
                     not l.startswith("# tools/")]
    return rows, notes


def replot(out_dir):
    if not os.path.exists(os.path.join(out_dir, "scaling.csv")):
        sweep.fail("%s: no scaling.csv there" % out_dir)
    rows, notes = read_out(out_dir)
    report(rows, out_dir, notes)
    return 0


def main(argv):
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    if argv and argv[0] == "plot":
        if len(argv) > 2:
            sweep.fail("plot: expected at most one DIR holding scaling.csv")
        return replot(argv[1] if len(argv) == 2 else os.path.join(ROOT, "docs", "scaling"))
    if argv and argv[0] == "run":
        argv = argv[1:]
    ap = argparse.ArgumentParser(prog="scaling.py", description="time against work "
                                 "(see scaling.py --help)")
    ap.add_argument("--axes", default="resolution,spp,triangles,photons")
    ap.add_argument("--reps", type=int, default=5, help="renders per point (5)")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "scaling"))
    ap.add_argument("--bin", default=os.environ.get("WL_BIN", os.path.join(ROOT, "build",
                                                                          "waterlight")))
    ap.add_argument("--quick", action="store_true", help="fewer points (smoke test)")
    ap.add_argument("--live", action="store_true",
                    help="render the tree's kernels/ and scenes/ as they are, no snapshot")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    return run(args)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
