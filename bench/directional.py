#!/usr/bin/env python3
"""Cost of directional light maps (issue 17, item 1): `bake --directional sh` against the flat
bake of the same scene, samples and seed.

Bakes each scene alternately flat and with --directional sh, R times each, and prints the
bake's seconds (report.json seconds.bake), the whole run's wall time and its peak resident
memory (the child's ru_maxrss) and CPU time (user + system: steadier than wall time on a shared
machine), then the median ratios sh / flat.

  python3 bench/directional.py [--build build] [--repeats R] [--samples S] [--texels-per-unit D]
                               [--bounces N] [--skip-zdm2]

Scenes: examples/cornell_box.gltf (its own lights) and ../shared/scenes/zdm2/zdm2.glb (sky 1)
when present (else skipped with a message). Python 3 standard library only.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ZDM2 = ROOT / ".." / "shared" / "scenes" / "zdm2" / "zdm2.glb"


def run(cli, scene, out, extra, args):
    cmd = [str(cli), "bake", str(scene), "-o", str(out), "--quiet", "--samples", str(args.samples),
           "--texels-per-unit", str(args.density)] + extra
    if args.bounces is not None:
        cmd += ["--bounces", str(args.bounces)]
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    if status != 0:
        sys.exit(f"{' '.join(cmd)} failed: {proc.stderr.read().decode()}")
    report = json.loads((out / "report.json").read_text())
    return (report["seconds"]["bake"], wall, usage.ru_maxrss / 1024.0,
            usage.ru_utime + usage.ru_stime)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--samples", type=int, default=64)
    p.add_argument("--texels-per-unit", dest="density", type=float, default=16)
    p.add_argument("--bounces", type=int, default=None, help="default: the CLI's (unbounded)")
    p.add_argument("--skip-zdm2", action="store_true")
    args = p.parse_args()
    cli = Path(args.build) / "lightbake"
    scenes = [(ROOT / "examples" / "cornell_box.gltf", [])]
    if args.skip_zdm2:
        pass
    elif ZDM2.exists():
        scenes.append((ZDM2, ["--sky", "1"]))
    else:
        print(f"skipping zdm2: {ZDM2} not found")
    for scene, extra in scenes:
        rows = {"flat": [], "sh": []}
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(args.repeats):
                for mode in ("flat", "sh"):
                    flags = extra + (["--directional", "sh"] if mode == "sh" else [])
                    rows[mode].append(run(cli, scene, Path(tmp) / mode, flags, args))
        print(f"{scene.name}: --samples {args.samples} --texels-per-unit {args.density} "
              f"--bounces {args.bounces if args.bounces is not None else 'unbounded'} "
              f"{' '.join(extra)} ({args.repeats} runs each, medians)")
        med = {m: [statistics.median(x[k] for x in rows[m]) for k in range(4)] for m in rows}
        for m in ("flat", "sh"):
            b, w, rss, cpu = med[m]
            print(f"  {m:5s} bake {b:8.3f} s  wall {w:8.3f} s  CPU {cpu:8.3f} s  "
                  f"peak RSS {rss:8.1f} MiB")
        r = [med["sh"][k] / med["flat"][k] for k in range(4)]
        print(f"  sh / flat: bake {r[0]:.3f}x, wall {r[1]:.3f}x, CPU {r[3]:.3f}x, "
              f"peak RSS {r[2]:.3f}x")


if __name__ == "__main__":
    main()
