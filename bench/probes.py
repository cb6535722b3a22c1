#!/usr/bin/env python3
"""Light probes (issue 17, item 2): `bake --probes auto` on the bundled example and on zdm2.

Bakes each scene once with `--probes auto` (and the given samples, density and bounces), then
reads report.json's "probes" (count, invalid, spacing, seconds) and probes.json, and prints per
scene: probes, valid, invalid, spacing, the probe phase's seconds, the whole run's wall time and
peak resident memory.

  python3 bench/probes.py [--build build] [--samples S] [--probe-samples P]
                          [--texels-per-unit D] [--bounces N] [--skip-zdm2]

Scenes: examples/cornell_box.gltf (its own lights) and ../shared/scenes/zdm2/zdm2.glb (sky 1)
when present (else skipped with a message). Python 3 standard library only.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ZDM2 = ROOT / ".." / "shared" / "scenes" / "zdm2" / "zdm2.glb"


def bake(cli, scene, out, extra, args):
    cmd = [str(cli), "bake", str(scene), "-o", str(out), "--quiet", "--samples", str(args.samples),
           "--texels-per-unit", str(args.density), "--probes", "auto",
           "--probe-samples", str(args.probe_samples)] + extra
    if args.bounces is not None:
        cmd += ["--bounces", str(args.bounces)]
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    if status != 0:
        sys.exit(f"{' '.join(cmd)} failed: {proc.stderr.read().decode()}")
    report = json.loads((out / "report.json").read_text())
    probes = json.loads((out / "probes.json").read_text())
    return report["probes"], probes, wall, usage.ru_maxrss / 1024.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default=str(ROOT / "build"))
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--probe-samples", type=int, default=1024)
    parser.add_argument("--texels-per-unit", dest="density", type=float, default=None)
    parser.add_argument("--bounces", type=int, default=None)
    parser.add_argument("--skip-zdm2", action="store_true")
    args = parser.parse_args()
    cli = Path(args.build) / "lightbake"
    scenes = [("cornell_box", ROOT / "examples" / "cornell_box.gltf", [], 40.0)]
    if args.skip_zdm2:
        print("zdm2: skipped (--skip-zdm2)")
    elif ZDM2.exists():
        scenes.append(("zdm2", ZDM2, ["--sky", "1"], 3.0))
    else:
        print(f"zdm2: skipped ({ZDM2} is absent)")
    print("scene        probes  valid  invalid  spacing_m  probe_s  wall_s  peak_MiB")
    for name, path, extra, density in scenes:
        if args.density is None:
            args.density = density
        with tempfile.TemporaryDirectory() as tmp:
            summary, probes, wall, rss = bake(cli, path, Path(tmp), extra, args)
        args.density = None if args.density == density else args.density
        valid = sum(1 for p in probes["probes"] if p["valid"])
        print(f"{name:<12} {summary['count']:>6} {valid:>6} {summary['invalid']:>8} "
              f"{summary['spacing']:>10.4f} {summary['seconds']:>8.2f} {wall:>7.2f} {rss:>9.1f}")


if __name__ == "__main__":
    main()
