#!/usr/bin/env python3
"""frame_timing.py: seconds a frame of `waterlight render --frames`, for two builds in
alternating runs (the machine's speed drifts: compare within a round, report ratios).

  tools/frame_timing.py --a OLD_BIN --b NEW_BIN --rounds 5 --frames 0:5 SCENE [render options]

Each round runs A then B (B then A on odd rounds) over the same frames; a frame's seconds are
the stats JSON's "seconds" (from the frame's start to its outputs written: the ocean, the
BVH or refit, the photon maps, the passes). The first frame of a run (program build, BVH
build) is reported apart. Prints per round the median over the later frames for A and B and
their ratio B/A, and the CPU seconds (user + sys) of each whole run, steadier than wall time
on a shared machine, then the medians of those over the rounds. --json FILE writes the
figures; --b-set PATH=VALUE adds an override to B's runs only.
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile


def run(binary, scene, frames, extra, tmp, tag, kernel_dir):
    out = os.path.join(tmp, tag + ".exr")
    stats = os.path.join(tmp, tag + ".json")
    env = dict(os.environ)
    if kernel_dir:
        env["WL_KERNEL_DIR"] = kernel_dir
    cmd = ["nice", "-n", "19", binary, "render", scene, "--frames", frames, "--quiet",
           "-o", out, "--stats-json", stats] + extra
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    a, b = (int(x) for x in frames.split(":"))
    secs = []
    for f in range(a, b + 1):
        name = os.path.join(tmp, "%s_%04d.json" % (tag, f))
        with open(name) as fh:
            secs.append(json.load(fh)["seconds"])
        os.remove(name)
        os.remove(os.path.join(tmp, "%s_%04d.exr" % (tag, f)))
    return secs, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", required=True, help="baseline waterlight binary")
    ap.add_argument("--b", required=True, help="new waterlight binary")
    ap.add_argument("--a-kernels", help="WL_KERNEL_DIR for A")
    ap.add_argument("--b-kernels", help="WL_KERNEL_DIR for B")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--frames", default="0:5")
    ap.add_argument("--json")
    ap.add_argument("--b-set", action="append", default=[], metavar="PATH=VALUE",
                    help="a --set for B only (repeatable)")
    ap.add_argument("scene")
    args, extra = ap.parse_known_args()
    args.b_set = [x for kv in args.b_set for x in ("--set", kv)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.rounds):
            order = ["a", "b"] if k % 2 == 0 else ["b", "a"]
            got, cpu = {}, {}
            for tag in order:
                binary = args.a if tag == "a" else args.b
                kd = args.a_kernels if tag == "a" else args.b_kernels
                eb = args.b_set if tag == "b" else []
                got[tag], cpu[tag] = run(binary, args.scene, args.frames, extra + eb, tmp, tag,
                                         kd)
            ma = statistics.median(got["a"][1:]) if len(got["a"]) > 1 else got["a"][0]
            mb = statistics.median(got["b"][1:]) if len(got["b"]) > 1 else got["b"][0]
            rows.append({"a": got["a"], "b": got["b"], "median_a": ma, "median_b": mb,
                         "ratio": mb / ma, "first_a": got["a"][0], "first_b": got["b"][0],
                         "cpu_a": cpu["a"], "cpu_b": cpu["b"], "cpu_ratio": cpu["b"] / cpu["a"]})
            print("round %d: A %.3f s, B %.3f s a frame (later frames' median), B/A %.3f; "
                  "first frame A %.2f s, B %.2f s; CPU of the run A %.1f s, B %.1f s, B/A %.3f"
                  % (k, ma, mb, mb / ma, got["a"][0], got["b"][0], cpu["a"], cpu["b"],
                     cpu["b"] / cpu["a"]), flush=True)
    med = lambda key: statistics.median(r[key] for r in rows)
    print("median over %d rounds: A %.3f s, B %.3f s a frame, B/A %.3f (min %.3f, max %.3f); "
          "CPU of the runs B/A %.3f (min %.3f, max %.3f)"
          % (len(rows), med("median_a"), med("median_b"), med("ratio"),
             min(r["ratio"] for r in rows), max(r["ratio"] for r in rows), med("cpu_ratio"),
             min(r["cpu_ratio"] for r in rows), max(r["cpu_ratio"] for r in rows)))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"scene": args.scene, "frames": args.frames, "options": extra,
                       "rounds": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
