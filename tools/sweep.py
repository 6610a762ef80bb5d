#!/usr/bin/python3
"""sweep.py: the speed/accuracy trade of waterlight, measured (issue 6).

  tools/sweep.py [sweep] SCENE (--reference REF.exr | --make-reference) [KEY=V1,V2,...]...
                 [--set KEY=VALUE]... [--seeds N] [--out DIR] [--workers N]
                 [--scheduler tcp://HOST:PORT]
  tools/sweep.py plot DIR          (the plots again from DIR/sweep.csv)
  tools/sweep.py frames SCENE FIRST:LAST [--time-field PATH] [--fps F] [--set KEY=VALUE]...
                 [--out DIR] [--workers N | --scheduler tcp://HOST:PORT | --serial]

sweep: every point of the grid (the cartesian product of the KEY=V1,V2 axes, each KEY a
`waterlight render --set` path) is rendered once per seed (integrator.seed = 1..N) with
--stats-json, compared with the reference by `waterlight compare --json`, and written as one
row of DIR/sweep.csv. Plots (matplotlib, PNG): DIR/error_vs_time.png (relMSE against seconds,
log-log, one colour per integrator, the Pareto front of the seed-averaged points drawn as a
line) and DIR/knob_<KEY>.png (error and seconds against each knob). --make-reference renders
DIR/reference.exr first: the fixed --set overrides, then film.spp=--ref-spp (1024) and
integrator.seed=1000003 (no sweep point uses it), then --ref-set overrides (e.g.
integrator.max_depth=16 when max_depth is swept).

frames: renders frames FIRST..LAST (inclusive) to DIR/frame_NNNN.exr. With --time-field PATH
each frame gets --set PATH=frame/fps (for scenes/ocean.json: --time-field 'shapes[sea].time',
the FFT ocean's time, which render evaluates the ocean at); without it every frame is the same
picture. On one machine `waterlight render SCENE --frames A:B --fps F --resume` does the same
in one process (kernels and clFFT plans built once); this mode spreads frames over a cluster.

Points and frames are independent tasks on Dask distributed: a LocalCluster of --workers
processes (default: cores / 2, at least 1) or the scheduler at --scheduler, whose workers must
see the same paths (shared file system) and have the renderer built. No scheduling of our own.
On a LocalCluster each worker's PoCL gets cores / workers compute units (POCL_CPU_MAX_CU_NUM)
so the workers do not fight over the cores; seconds are only comparable within one sweep.
--serial runs the tasks in this process (for tools/render-frames.sbatch, where Slurm is the
scheduler).

Exit codes: 0 done (failed points are rows with status 'error'), 2 bad arguments, 1 when no
point succeeded or any frame failed. Needs Debian's /usr/bin/python3 with python3-numpy,
python3-matplotlib and python3-distributed (make deps).
"""
import argparse
import csv
import itertools
import json
import math
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REF_SEED = 1000003

# CSV columns after the knob columns (one per grid KEY, in the order given).
RESULT_COLUMNS = ["seed", "status", "integrator", "seconds", "render_seconds", "spp_done",
                  "estimated_relmse", "relmse", "rmse", "psnr_db", "max_abs", "frac_over",
                  "image", "message"]


def fail(msg):
    print("sweep.py: " + msg, file=sys.stderr)
    sys.exit(2)


def parse_axis(text):
    """'film.spp=4,16,64' -> ('film.spp', ['4', '16', '64'])."""
    key, eq, vals = text.partition("=")
    if not eq or not key or not vals:
        fail("grid axis '%s': expected KEY=V1,V2,..." % text)
    return key, [v for v in vals.split(",") if v != ""]


def parse_range(text):
    a, colon, b = text.partition(":")
    try:
        first, last = int(a), int(b if colon else a)
    except ValueError:
        fail("frame range '%s': expected FIRST:LAST (integers)" % text)
    if last < first or first < 0:
        fail("frame range '%s': expected 0 <= FIRST <= LAST" % text)
    return first, last


def render(bin_path, scene, sets, out_exr, stats_json, timeout_s, env=None):
    """Runs one render; returns (rc, last stderr line)."""
    cmd = [bin_path, "render", scene, "--quiet", "-o", out_exr, "--stats-json", stats_json]
    for s in sets:
        cmd += ["--set", s]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env)
    except subprocess.TimeoutExpired:
        return 124, "timed out after %g s" % timeout_s
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    return p.returncode, (lines[-1] if lines else "")


def worker_env(cu):
    env = dict(os.environ)
    if cu:
        env["POCL_CPU_MAX_CU_NUM"] = str(cu)
    return env


def run_point(task):
    """One sweep point (runs on a Dask worker): render, compare, return the CSV row."""
    row = dict(task["knobs"])
    row.update({c: "" for c in RESULT_COLUMNS})
    row["seed"] = task["seed"]
    base = os.path.join(task["out"], "points", task["name"])
    exr, js = base + ".exr", base + ".json"
    row["image"] = os.path.relpath(exr, task["out"])
    env = worker_env(task.get("cu"))
    rc, msg = render(task["bin"], task["scene"], task["sets"], exr, js, task["timeout"], env)
    if rc != 0:
        row.update(status="error", message="render exit %d: %s" % (rc, msg))
        return row
    with open(js) as f:
        st = json.load(f)
    row.update(integrator=st.get("integrator", ""), seconds=st.get("seconds", ""),
               render_seconds=st.get("render_seconds", ""), spp_done=st.get("spp_done", ""),
               estimated_relmse=st.get("estimated_relmse", ""))
    p = subprocess.run([task["bin"], "compare", exr, task["reference"], "--json"],
                       capture_output=True, text=True, env=env)
    if p.returncode != 0:
        row.update(status="error", message="compare exit %d: %s" % (p.returncode,
                                                                    p.stderr.strip()))
        return row
    m = json.loads(p.stdout)
    for k in ("relmse", "rmse", "psnr_db", "max_abs", "frac_over"):
        row[k] = "inf" if m.get(k) is None else m[k]
    row["status"] = "ok"
    return row


def run_frame(task):
    """One animation frame (runs on a Dask worker); returns (frame, rc, message)."""
    rc, msg = render(task["bin"], task["scene"], task["sets"], task["exr"], task["json"],
                     task["timeout"], worker_env(task.get("cu")))
    return task["frame"], rc, msg


def run_tasks(fn, tasks, args):
    """Maps fn over tasks on Dask (LocalCluster or --scheduler), or serially."""
    if args.serial:
        return [fn(t) for t in tasks]
    from distributed import Client, LocalCluster, as_completed
    if args.scheduler:
        client, cluster = Client(args.scheduler), None
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        futures = client.map(fn, tasks, pure=False)
        results, done = [], 0
        for fut in as_completed(futures):
            results.append(fut.result())
            done += 1
            if not args.quiet:
                print("sweep.py: %d/%d done" % (done, len(tasks)), file=sys.stderr)
        return results
    finally:
        client.close()
        if cluster:
            cluster.close()


def pareto(points):
    """points: [(seconds, error, label)] -> the ones no faster point beats on error."""
    front, best = [], math.inf
    for p in sorted(points):
        if p[1] < best:
            front.append(p)
            best = p[1]
    return front


def aggregate(rows, knobs):
    """Seed-averaged (mean) seconds and relMSE per grid point and integrator."""
    groups = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        key = tuple(r[k] for k in knobs) + (r["integrator"],)
        groups.setdefault(key, []).append(r)
    out = []
    for key, rs in groups.items():
        out.append({"knobs": dict(zip(knobs, key[:-1])), "integrator": key[-1],
                    "seconds": sum(float(r["seconds"]) for r in rs) / len(rs),
                    "relmse": sum(float(r["relmse"]) for r in rs) / len(rs),
                    "n": len(rs)})
    return out


def num_or_str(v):
    """Sort key: numbers by value, before any text."""
    try:
        return (0, float(v), "")
    except ValueError:
        return (1, 0.0, v)


def plot(rows, knobs, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    agg = aggregate(rows, knobs)
    if not agg:
        return []
    files = []
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=80)
    for integ in sorted({a["integrator"] for a in agg}):
        pts = [(a["seconds"], a["relmse"], ",".join("%s=%s" % (k.split(".")[-1], a["knobs"][k])
                                                  for k in knobs))
               for a in agg if a["integrator"] == integ and a["relmse"] > 0]
        if not pts:
            continue
        line = ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o", label=integ,
                         alpha=0.6)[0]
        front = pareto(pts)
        ax.loglog([p[0] for p in front], [p[1] for p in front], "-", color=line.get_color(),
                  label=integ + " Pareto front")
        for p in front:
            ax.annotate(p[2], (p[0], p[1]), fontsize=6, xytext=(3, 3),
                        textcoords="offset points")
    ax.set_xlabel("seconds (whole render, mean over seeds)")
    ax.set_ylabel("relMSE against the reference")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(out_dir, "error_vs_time.png")
    fig.savefig(path)
    plt.close(fig)
    files.append(path)
    for k in knobs:
        others = [o for o in knobs if o != k]
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(8, 3.4), dpi=80)
        series = {}
        for a in agg:
            lab = ",".join("%s=%s" % (o.split(".")[-1], a["knobs"][o]) for o in others)
            order = tuple(num_or_str(a["knobs"][o]) for o in others)
            series.setdefault((a["integrator"], order, lab), []).append(a)
        for (integ, _, lab), pts in sorted(series.items()):
            try:
                pts.sort(key=lambda a: float(a["knobs"][k]))
                xs = [float(a["knobs"][k]) for a in pts]
            except ValueError:
                xs = [a["knobs"][k] for a in pts]
            name = integ + (" " + lab if lab else "")
            ax1.plot(xs, [a["relmse"] for a in pts], "o-", label=name)
            ax2.plot(xs, [a["seconds"] for a in pts], "o-", label=name)
        numeric = all(isinstance(x, float) and x > 0 for x in xs)
        for ax, yl in ((ax1, "relMSE"), (ax2, "seconds")):
            ax.set_xlabel(k)
            ax.set_ylabel(yl)
            ax.set_yscale("log")
            if numeric:
                ax.set_xscale("log")
            ax.grid(True, which="both", alpha=0.3)
        ax1.legend(fontsize=6)
        fig.tight_layout()
        path = os.path.join(out_dir, "knob_%s.png" % k.replace(".", "_").replace("[", "_")
                            .replace("]", ""))
        fig.savefig(path)
        plt.close(fig)
        files.append(path)
    return files


def common_args(p):
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override applied to every render (e.g. film.width=200)")
    p.add_argument("--out", default="out/sweep", help="output directory (default out/sweep)")
    p.add_argument("--bin", default=os.environ.get("WL_BIN", os.path.join(ROOT, "build",
                                                                          "waterlight")),
                   help="the renderer (default $WL_BIN, else build/waterlight)")
    p.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2) // 2),
                   help="LocalCluster worker processes (default cores/2, at least 1)")
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
    p.add_argument("--serial", action="store_true", help="no Dask: run tasks in this process")
    p.add_argument("--timeout", type=float, default=3600, help="seconds per render (3600)")
    p.add_argument("--quiet", action="store_true")


def main(argv):
    if argv and argv[0] not in ("sweep", "frames", "plot", "-h", "--help"):  # default: sweep
        argv = ["sweep"] + argv
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    cmd, argv = argv[0], argv[1:]
    if cmd == "plot":
        if len(argv) != 1:
            fail("plot: expected one DIR holding sweep.csv")
        return replot(argv[0])
    if cmd == "sweep":
        ap = argparse.ArgumentParser(prog="sweep.py sweep",
                                     description="error against time over a grid of --set "
                                     "overrides (see sweep.py --help)")
        ap.add_argument("scene")
        ap.add_argument("axes", nargs="*", metavar="KEY=V1,V2", help="grid axes")
        ap.add_argument("--reference", help="reference EXR")
        ap.add_argument("--make-reference", action="store_true",
                        help="render DIR/reference.exr first")
        ap.add_argument("--ref-spp", type=int, default=1024)
        ap.add_argument("--ref-set", action="append", default=[], metavar="KEY=VALUE")
        ap.add_argument("--seeds", type=int, default=1, help="seeds per point (1..N)")
        ap.add_argument("--no-plots", action="store_true")
    else:
        ap = argparse.ArgumentParser(prog="sweep.py frames",
                                     description="render an animation's frames across the "
                                     "cluster (see sweep.py --help)")
        ap.add_argument("scene")
        ap.add_argument("range", metavar="FIRST:LAST")
        ap.add_argument("--time-field", help="scene path set to frame/fps for each frame")
        ap.add_argument("--fps", type=float, default=24.0)
    common_args(ap)
    args = ap.parse_intermixed_args(argv)
    args.cmd = cmd
    if args.workers < 1:
        fail("--workers must be >= 1")
    if not os.access(args.bin, os.X_OK):
        fail("%s: no renderer there (make all, or --bin)" % args.bin)
    if not os.path.exists(args.scene):
        fail("%s: no such scene" % args.scene)
    os.makedirs(args.out, exist_ok=True)
    scene = os.path.abspath(args.scene)
    out = os.path.abspath(args.out)
    cu = None
    if not args.scheduler and not args.serial:
        cu = max(1, (os.cpu_count() or 2) // args.workers)
    return sweep(args, scene, out, cu) if args.cmd == "sweep" else frames(args, scene, out, cu)


def sweep(args, scene, out, cu):
    axes = [parse_axis(a) for a in args.axes]
    knobs = [k for k, _ in axes]
    if len(set(knobs)) != len(knobs):
        fail("a grid KEY appears twice")
    if bool(args.reference) == bool(args.make_reference):
        fail("give exactly one of --reference REF.exr and --make-reference")
    if args.seeds < 1:
        fail("--seeds must be >= 1")
    os.makedirs(os.path.join(out, "points"), exist_ok=True)
    if args.make_reference:
        ref = os.path.join(out, "reference.exr")
        sets = args.set + ["film.spp=%d" % args.ref_spp, "integrator.seed=%d" % REF_SEED]
        sets += args.ref_set
        t0 = time.time()
        rc, msg = render(args.bin, scene, sets, ref, os.path.join(out, "reference.json"),
                         args.timeout)
        if rc != 0:
            print("sweep.py: reference render failed (exit %d): %s" % (rc, msg),
                  file=sys.stderr)
            return 1
        if not args.quiet:
            print("sweep.py: reference %s in %.1f s" % (ref, time.time() - t0),
                  file=sys.stderr)
    else:
        ref = os.path.abspath(args.reference)
        if not os.path.exists(ref):
            fail("%s: no such reference" % args.reference)
    tasks = []
    for i, combo in enumerate(itertools.product(*[v for _, v in axes]) if axes else [()]):
        for seed in range(1, args.seeds + 1):
            sets = args.set + ["%s=%s" % kv for kv in zip(knobs, combo)]
            sets.append("integrator.seed=%d" % seed)
            tasks.append({"knobs": dict(zip(knobs, combo)), "seed": seed, "sets": sets,
                          "name": "p%03d_s%d" % (i, seed), "out": out, "bin": args.bin,
                          "scene": scene, "reference": ref, "timeout": args.timeout,
                          "cu": cu})
    rows = run_tasks(run_point, tasks, args)
    rows.sort(key=lambda r: r["image"])
    csv_path = os.path.join(out, "sweep.csv")
    with open(csv_path + ".tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=knobs + RESULT_COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    os.replace(csv_path + ".tmp", csv_path)
    ok = sum(r["status"] == "ok" for r in rows)
    print("sweep.py: %d of %d points ok, wrote %s" % (ok, len(rows), csv_path), file=sys.stderr)
    for r in rows:
        if r["status"] != "ok":
            print("sweep.py: %s: %s" % (r["image"], r["message"]), file=sys.stderr)
    if not args.no_plots and ok:
        for p in plot(rows, knobs, out):
            print("sweep.py: wrote %s" % p, file=sys.stderr)
    return 0 if ok else 1


def replot(out_dir):
    path = os.path.join(out_dir, "sweep.csv")
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            fields = reader.fieldnames or []
    except OSError as e:
        fail("%s: %s" % (path, e.strerror))
    knobs = fields[:fields.index("seed")] if "seed" in fields else []
    for p in plot(rows, knobs, out_dir):
        print("sweep.py: wrote %s" % p, file=sys.stderr)
    return 0


def frames(args, scene, out, cu):
    first, last = parse_range(args.range)
    if args.fps <= 0:
        fail("--fps must be > 0")
    if not args.time_field and not args.quiet:
        print("sweep.py: no --time-field: every frame is the same picture", file=sys.stderr)
    tasks = []
    for fr in range(first, last + 1):
        sets = list(args.set)
        if args.time_field:
            sets.append("%s=%.9g" % (args.time_field, fr / args.fps))
        base = os.path.join(out, "frame_%04d" % fr)
        tasks.append({"frame": fr, "sets": sets, "exr": base + ".exr", "json": base + ".json",
                      "bin": args.bin, "scene": scene, "timeout": args.timeout, "cu": cu})
    res = sorted(run_tasks(run_frame, tasks, args))
    bad = [(fr, rc, msg) for fr, rc, msg in res if rc != 0]
    for fr, rc, msg in bad:
        print("sweep.py: frame %d: exit %d: %s" % (fr, rc, msg), file=sys.stderr)
    print("sweep.py: %d of %d frames written to %s" % (len(res) - len(bad), len(res), out),
          file=sys.stderr)
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
