#!/usr/bin/env python3
"""Bake farms on one machine: what sharding a bake costs and gains, and what checkpoints cost.

For each texel density of a scene (zdm2 by default: ../shared/scenes, see its README):
- one process on one CPU (`taskset -c CPU lightbake bake --threads 1`): the reference;
- for each shard count N: the N shards one after another, each alone on that CPU with one
  thread (what N machines of one core each would take: each shard's own time, not a contended
  one), their time per shard and the load imbalance (slowest / mean), the serial part each
  shard repeats (import, unwrap, pack: the phases before the bake), then `lightbake merge` on one
  CPU (time, peak memory), checked byte for byte against the reference;
- 2 shards at once on 2 CPUs (taskset, one each): the wall time this machine gives;
- the projected speed-up on M machines (M = 10, 100): reference time / (serial + the rest of
  the mean shard time x N / M x imbalance + merge), from the largest N measured.
Then checkpoint overhead at one density: the same bake with --checkpoint, its extra time per
pass and the checkpoint's bytes.

    python3 bench/farm.py [--cli build/lightbake] [--scene ../shared/scenes/zdm2/zdm2.glb]
        [--densities 4,8] [--shards 2,4] [--samples 16] [--bounces 3] [--checkpoint-density 6]

Times are each process's CPU seconds (user + system: what it takes on an idle core, whatever
else loads the machine), --wall for wall-clock seconds; "2 shards at once" is always wall time.
Each figure is one run.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ZDM2 = ROOT.parent / "shared" / "scenes" / "zdm2" / "zdm2.glb"
CPU_TIME = True  # --wall turns it off


def run(cmd, cpu=None):
    """Runs cmd (pinned to `cpu` when given); returns (seconds, peak KiB, stderr). The seconds
    are the process's CPU time (user + system) when CPU_TIME is set: on a machine that others
    load too, a one-thread process's CPU time is what it would take on an idle core, where its
    wall time also holds the waits for the core."""
    if cpu is not None:
        cmd = ["taskset", "-c", str(cpu)] + cmd
    start = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = p.stderr.read()
    _, status, usage = os.wait4(p.pid, 0)
    seconds = time.monotonic() - start
    if CPU_TIME:
        seconds = usage.ru_utime + usage.ru_stime
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(cmd)}\n{err}")
    return seconds, usage.ru_maxrss, err


def phase(err, name):
    """Seconds of the phase `name` from a run's non-terminal progress lines ("name: 1.23 s")."""
    m = re.search(r"^" + re.escape(name) + r": ([0-9.]+) s$", err, re.M)
    return float(m.group(1)) if m else 0.0


def serial_seconds(err):
    return sum(phase(err, p) for p in ("import", "unwrap + pack", "measure",
                                       "pages from TEXCOORD_1"))


def same_files(a, b):
    for f in sorted(os.listdir(a)):
        if f == "report.json":
            continue
        if (Path(a) / f).read_bytes() != (Path(b) / f).read_bytes():
            return False
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cli", default=str(ROOT / "build" / "lightbake"))
    ap.add_argument("--scene", default=str(ZDM2))
    ap.add_argument("--densities", default="4,8")
    ap.add_argument("--shards", default="2,4")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=3)
    ap.add_argument("--sky", default="1")
    ap.add_argument("--cpus", default="0,1", help="two CPUs for the runs: the first for one-CPU runs")
    ap.add_argument("--checkpoint-density", type=float, default=6.0)
    ap.add_argument("--keep", action="store_true", help="keep the work folder")
    ap.add_argument("--wall", action="store_true",
                    help="wall-clock seconds instead of CPU seconds (on an idle machine)")
    a = ap.parse_args()
    global CPU_TIME
    CPU_TIME = not a.wall
    if not Path(a.scene).exists():
        sys.exit(f"no scene at {a.scene} (../shared/scenes, or --scene)")
    cpus = [int(c) for c in a.cpus.split(",")]
    work = Path(tempfile.mkdtemp(prefix="lightbake-farm-bench-"))
    print(f"scene {a.scene}, {a.samples} samples, {a.bounces} bounces, sky {a.sky}; one thread "
          f"a process, pinned to CPU {cpus[0]} (and {cpus[1]} for two at once); "
          f"{'wall' if a.wall else 'CPU (user + system)'} seconds but where said")
    try:
        for tpu in [float(d) for d in a.densities.split(",")]:
            flags = ["--texels-per-unit", str(tpu), "--samples", str(a.samples), "--bounces",
                     str(a.bounces), "--sky", a.sky, "--threads", "1"]
            bake = [a.cli, "bake", a.scene] + flags
            ref = work / f"single_{tpu}"
            t_single, mem_single, err = run(bake + ["-o", str(ref)], cpus[0])
            texels = re.search(r"baked (\d+) texels", err).group(1)
            print(f"\n--texels-per-unit {tpu:g}: {int(texels):,} covered texels")
            print(f"  one process, one CPU: {t_single:.2f} s (bake {phase(err, 'bake'):.2f} s, "
                  f"import/unwrap/pack {serial_seconds(err):.2f} s), peak {mem_single / 1024:.0f} MiB")
            measured = []  # (N, mean shard seconds, imbalance, serial seconds, merge seconds)
            for n in [int(s) for s in a.shards.split(",")]:
                parts = work / f"parts_{tpu}_{n}"
                times, serial, mems = [], [], []
                for i in range(n):
                    t, m, err = run(bake + ["-o", str(parts), "--shard", f"{i}/{n}"], cpus[0])
                    times.append(t)
                    serial.append(serial_seconds(err))
                    mems.append(m)
                mean = sum(times) / n
                merged = work / f"merged_{tpu}_{n}"
                t_merge, m_merge, err = run([a.cli, "merge", str(parts), "-o", str(merged),
                                             "--threads", "1"], cpus[0])
                merge_phases = ", ".join(f"{p} {phase(err, p):.2f}" for p in
                                         ("import", "unwrap + pack", "merge", "clean-up",
                                          "encode + write"))
                part_bytes = sum(p.stat().st_size for p in parts.iterdir())
                print(f"  {n} shards: " + ", ".join(f"{t:.2f}" for t in times) +
                      f" s (mean {mean:.2f}, imbalance {max(times) / mean:.3f}, serial "
                      f"import/unwrap/pack {sum(serial) / n:.2f} s each, peak "
                      f"{max(mems) / 1024:.0f} MiB); parts {part_bytes / 2**20:.1f} MiB; merge "
                      f"{t_merge:.2f} s ({merge_phases} s wall), peak {m_merge / 1024:.0f} MiB; same bytes as one "
                      f"process: {'yes' if same_files(ref, merged) else 'NO'}")
                measured.append((n, mean, max(times) / mean, sum(serial) / n, t_merge))
            # Two shards at once on two CPUs
            parts = work / f"parts2x_{tpu}"
            start = time.monotonic()
            procs = [subprocess.Popen(["taskset", "-c", str(cpus[i])] + bake +
                                      ["-o", str(parts), "--shard", f"{i}/2", "--quiet"],
                                      stderr=subprocess.DEVNULL) for i in range(2)]
            for p in procs:
                p.wait()
            t_two = time.monotonic() - start
            t_merge2, _, _ = run([a.cli, "merge", str(parts), "-o", str(work / "m2x"),
                                  "--threads", "2"])
            print(f"  2 shards at once on CPUs {cpus[0]},{cpus[1]}: {t_two:.2f} s wall, + merge "
                  f"{t_merge2:.2f} s (2 threads) = {t_two + t_merge2:.2f} s: speed-up "
                  f"{t_single / (t_two + t_merge2):.2f} over one process on one CPU")
            if measured:
                # Mean shard time as fixed + divisible / N: fitted when two or more N were
                # measured (least squares on 1/N), else the import/unwrap/pack as the fixed part.
                xs = [1.0 / m[0] for m in measured]
                ys = [m[1] for m in measured]
                if len(measured) >= 2:
                    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
                    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / \
                        sum((x - mx) ** 2 for x in xs)
                    fixed = max(my - slope * mx, 0.0)
                    divisible = max(0.0, (my - fixed) / mx)
                else:
                    fixed = measured[0][3]
                    divisible = (measured[0][1] - fixed) * measured[0][0]
                imbalance = max(m[2] for m in measured)
                t_merge = measured[-1][4]
                for m in (10, 100):
                    t = fixed + divisible / m * imbalance + t_merge
                    print(f"  projected, {m} one-CPU machines: {t:.2f} s, speed-up "
                          f"{t_single / t:.1f} (per shard {fixed:.2f} s fixed + {divisible:.1f} s "
                          f"/ {m} x imbalance {imbalance:.3f}; merge {t_merge:.2f} s)")
        # Checkpoint overhead
        tpu = a.checkpoint_density
        flags = ["--texels-per-unit", str(tpu), "--samples", str(a.samples), "--bounces",
                 str(a.bounces), "--sky", a.sky, "--threads", "1"]
        bake = [a.cli, "bake", a.scene] + flags
        t_plain, _, err = run(bake + ["-o", str(work / "plain")], cpus[0])
        texels = int(re.search(r"baked (\d+) texels", err).group(1))
        passes = len(re.findall(r"^baking: ", err, re.M))
        ck = work / "ck"
        t_ck, _, _ = run(bake + ["-o", str(work / "ck_out"), "--checkpoint", str(ck)], cpus[0])
        size = (ck / "checkpoint-0-of-1.lbpart").stat().st_size
        print(f"\ncheckpoints at --texels-per-unit {tpu:g} ({texels:,} texels, {passes} passes): "
              f"{t_plain:.2f} s without, {t_ck:.2f} s with: {(t_ck - t_plain) / passes * 1000:.0f} "
              f"ms a pass; {size / 2**20:.1f} MiB a checkpoint ({size / texels:.1f} bytes a texel)")
    finally:
        if a.keep:
            print(f"work folder: {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
