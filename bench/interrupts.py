#!/usr/bin/env python3
"""Interrupts on a real scene: what a bake leaves in its output folder when it is stopped.

Bakes a scene into a folder holding a complete earlier output set, and stops the bake with
SIGINT, SIGTERM or SIGKILL at two moments: during the bake (after its first pass) and during the
write (as soon as a temporary file of the run appears). After each, it lists what is left beside
the earlier set and checks the earlier set byte for byte.

    python3 bench/interrupts.py [--cli build/lightbake] [--scene ../shared/scenes/zdm2/zdm2.glb]

A SIGKILL can leave a NAME.tmp<PID> (nothing can run on SIGKILL); the next run into the folder
removes it, which the script checks too.
"""
import argparse
import hashlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def snapshot(folder):
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def bake_args(cli, scene, out, extra):
    return [cli, "bake", str(scene), "-o", str(out)] + extra


def stop(cli, scene, out, extra, sig, moment):
    """Runs a bake and sends `sig` at `moment` ('bake' or 'write'); returns (exit code, seconds
    until the signal, stderr)."""
    err = open(out.parent / "stderr.txt", "w+")
    start = time.monotonic()
    p = subprocess.Popen(bake_args(cli, scene, out, extra), stderr=err, stdout=subprocess.DEVNULL)
    sent = None
    while p.poll() is None:
        if moment == "bake":
            err.flush()
            if "baking:" in (out.parent / "stderr.txt").read_text():
                p.send_signal(sig)
                sent = time.monotonic() - start
                break
        else:
            # The run's own outputs, not the probe that checks the folder at the start.
            if any(f".tmp{p.pid}" in q.name and not q.name.startswith(".lightbake_probe")
                   for q in out.iterdir()):
                p.send_signal(sig)
                sent = time.monotonic() - start
                break
        time.sleep(0.002 if moment == "write" else 0.02)
    code = p.wait()
    return code, sent, (out.parent / "stderr.txt").read_text()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", default=str(ROOT / "build" / "lightbake"))
    parser.add_argument("--scene", default=str(ROOT.parent / "shared" / "scenes" / "zdm2" / "zdm2.glb"))
    args = parser.parse_args()
    scene = Path(args.scene)
    if not scene.exists():
        print(f"skipped: {scene} is absent")
        return 0
    # Passes of 2 samples: the first one ends within seconds, the bake in well under a minute.
    extra = ["--samples", "16", "--texels-per-unit", "16"]
    failures = 0
    print(f"{'signal':8} {'moment':6} {'exit':>4} {'at s':>6}  left beside the earlier set / earlier set intact")
    with tempfile.TemporaryDirectory(prefix="lightbake-interrupts-") as tmp:
        tmp = Path(tmp)
        out = tmp / "out"
        first = subprocess.run(bake_args(args.cli, scene, out, ["--samples", "4", "--quiet"]),
                               capture_output=True, text=True)
        if first.returncode != 0:
            print("the first bake failed:", first.stderr)
            return 1
        earlier = snapshot(out)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            for moment in ("bake", "write"):
                code, sent, err = stop(args.cli, scene, out, extra, sig, moment)
                now = snapshot(out)
                added = sorted(set(now) - set(earlier))
                intact = all(now.get(k) == v for k, v in earlier.items())
                finished = code == 0  # the signal came after the run's last safe point
                note = "(the run finished first)" if finished else ""
                print(f"{sig.name:8} {moment:6} {code:>4} {sent if sent else float('nan'):6.2f}  "
                      f"{added or 'nothing'} / {'intact' if intact or finished else 'CHANGED'} {note}")
                if not finished and not intact:
                    failures += 1
                if sig != signal.SIGKILL and added:
                    failures += 1
                if added:
                    # The next run removes a dead run's temporaries.
                    again = subprocess.run(bake_args(args.cli, scene, out, ["--samples", "4", "--quiet"]),
                                           capture_output=True, text=True)
                    left = [f for f in snapshot(out) if ".tmp" in f]
                    print(f"{'':8} {'':6} next run: exit {again.returncode}, temporaries left: "
                          f"{left or 'none'}; {'removed' if 'removed' in again.stderr else ''}")
                    failures += bool(left) or again.returncode != 0
                    earlier = snapshot(out)
    print("failures:", failures)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
