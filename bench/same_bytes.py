#!/usr/bin/env python3
"""Same bytes out: runs the CLI over a fixed set of cases and compares every file it writes.

A refactor must not change what lightbake writes. This runs `lightbake` (inspect, convert,
unwrap, bake with each encoding and format, --keep-uv, --ao, --supersample, render in every
view) on the bundled example and, where ../shared/scenes is present, on the real scenes, then
hashes every output file. report.json is compared with its timing fields removed (seconds and
rates change from run to run; nothing else may).

    python3 bench/same_bytes.py --cli build/lightbake --record /tmp/ref     # write a manifest
    python3 bench/same_bytes.py --cli build/lightbake --against /tmp/ref    # compare to it
    python3 bench/same_bytes.py --ref 5a45231                                # build that commit in
        # build-same-bytes/ref (a git worktree), record it, then compare build/lightbake to it

Exit status 0 when every file matches, 1 when any differs (each named), 2 on a usage error.
"""
import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "scenes"  # --shared replaces it
EXAMPLE = ROOT / "examples" / "cornell_box.gltf"

# Keys of report.json whose values are timings (they differ from run to run).
TIMING_KEYS = ("seconds", "persecond", "time")


def cases():
    """(name, [args], needs) in order; args use {out} for the case's folder and {prev:NAME} for an
    earlier case's folder. `needs` is a path that must exist, or None."""
    ex = str(EXAMPLE)
    c = [
        ("inspect", ["inspect", ex, "--json"], None),
        ("convert_glb", ["convert", ex, "-o", "{out}/cornell_box.glb"], None),
        ("convert_gltf", ["convert", ex, "-o", "{out}/cornell_box.gltf"], None),
        ("unwrap_charts", ["unwrap", ex, "-o", "{out}", "--texels-per-unit", "64"], None),
        ("unwrap_axis", ["unwrap", ex, "-o", "{out}", "--unwrap", "axis", "--texels-per-unit",
                         "64", "--no-pow2", "--padding", "3"], None),
        ("bake_default", ["bake", ex, "-o", "{out}", "--texels-per-unit", "32", "--samples", "16",
                          "--quiet"], None),
        ("bake_both_rgbm_ao", ["bake", ex, "-o", "{out}", "--texels-per-unit", "24", "--samples",
                               "8", "--format", "both", "--png-encoding", "rgbm", "--ao", "0.5",
                               "--quiet"], None),
        ("bake_srgb_ss", ["bake", ex, "-o", "{out}", "--texels-per-unit", "16", "--samples", "8",
                          "--supersample", "2", "--png-encoding", "srgb", "--light-radius",
                          "0.05", "--sky", "0.2", "0.3", "0.4", "--bounces", "2", "--quiet"],
         None),
        ("bake_raw", ["bake", ex, "-o", "{out}", "--texels-per-unit", "16", "--samples", "8",
                      "--denoise", "off", "--no-stitch", "--no-unocclude", "--seed", "7",
                      "--threads", "1", "--quiet"], None),
        ("bake_keep_uv", ["bake", "{prev:bake_default}/cornell_box.glb", "-o", "{out}",
                          "--keep-uv", "--samples", "8", "--quiet"], None),
    ]
    for view in ("lit", "lightmap", "albedo", "charts", "validity"):
        c.append((f"render_{view}", ["render", "{prev:bake_default}/cornell_box.glb", "-o",
                                     "{out}/" + view + ".png", "--show", view, "--size",
                                     "160x120"], None))
    c.append(("render_exr", ["render", "{prev:bake_default}/cornell_box.glb", "-o",
                             "{out}/lit.exr", "--size", "96x72", "--exposure", "auto"], None))
    obj = SHARED / "cornell_box" / "CornellBox-Original.obj"
    spot = SHARED / "spot" / "spot.obj"
    zdm2 = SHARED / "zdm2" / "zdm2.glb"
    ship = SHARED / "dutch_ship" / "dutch_ship_medium_1k.gltf"
    c += [
        ("obj_bake", ["bake", str(obj), "-o", "{out}", "--texels-per-unit", "24", "--samples", "8",
                      "--quiet"], obj),
        ("spot_unwrap", ["unwrap", str(spot), "-o", "{out}", "--texels-per-unit", "256"], spot),
        ("zdm2_unwrap", ["unwrap", str(zdm2), "-o", "{out}", "--texels-per-unit", "8"], zdm2),
        ("zdm2_bake", ["bake", str(zdm2), "-o", "{out}", "--texels-per-unit", "3", "--samples",
                       "8", "--ao", "1", "--quiet"], zdm2),
        ("zdm2_pages", ["unwrap", str(zdm2), "-o", "{out}", "--texels-per-unit", "20",
                        "--max-size", "1024", "--no-pow2", "--max-pages", "40"], zdm2),
        ("ship_unwrap", ["unwrap", str(ship), "-o", "{out}", "--texels-per-unit", "32",
                         "--no-pow2"], ship),
        ("ship_bake", ["bake", str(ship), "-o", "{out}", "--texels-per-unit", "8", "--samples",
                       "4", "--sky", "1", "--quiet"], ship),
    ]
    # Refusals: their messages are compared too, but a changed message is reported, not failed
    # (a refactor may word it better); the exit code must stay.
    c += [
        ("msg_max_pages", ["unwrap", ex, "-o", "{out}", "--texels-per-unit", "4000",
                           "--max-pages", "1"], None),
        ("msg_padding", ["unwrap", ex, "-o", "{out}", "--max-size", "8", "--padding", "4"], None),
        ("msg_missing", ["bake", "{out}/missing.gltf", "-o", "{out}/x"], None),
        ("msg_samples", ["bake", ex, "-o", "{out}", "--samples", "0"], None),
        ("msg_keep_uv", ["bake", ex, "-o", "{out}", "--keep-uv"], None),
    ]
    return c


def strip_timings(value):
    if isinstance(value, dict):
        return {k: strip_timings(v) for k, v in value.items()
                if not any(t in k.lower() for t in TIMING_KEYS)}
    if isinstance(value, list):
        return [strip_timings(v) for v in value]
    return value


def without_paths(text, work):
    """`text` with the folders that differ between checkouts replaced by names."""
    for folder, name in ((work, "WORK"), (SHARED, "SHARED"), (ROOT, "ROOT")):
        text = text.replace(json.dumps(str(folder))[1:-1], name).replace(str(folder), name)
    return text


def digest(path, work):
    data = path.read_bytes()
    if path.name == "report.json":
        text = json.dumps(strip_timings(json.loads(data)), sort_keys=True)
        data = without_paths(text, work).encode()
    return hashlib.sha256(data).hexdigest()


def record(cli, work):
    """Runs every case into `work`, returns {case/file: sha256} plus each case's exit code."""
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    manifest = {}
    for name, args, needs in cases():
        if needs is not None and not needs.exists():
            print(f"same_bytes: skipping {name}: {needs} is absent", file=sys.stderr)
            continue
        out = work / name
        out.mkdir()
        argv = []
        for a in args:
            a = a.replace("{out}", str(out))
            while "{prev:" in a:
                start = a.index("{prev:")
                end = a.index("}", start)
                a = a[:start] + str(work / a[start + 6:end]) + a[end + 1:]
            argv.append(a)
        run = subprocess.run([str(cli)] + argv, capture_output=True)
        manifest[f"{name}/exit"] = str(run.returncode)
        stdout = without_paths(run.stdout.decode(errors="replace"), work)
        manifest[f"{name}/stdout"] = hashlib.sha256(stdout.encode()).hexdigest()
        if name.startswith("msg_"):
            manifest[f"{name}/message"] = without_paths(run.stderr.decode(errors="replace"), work)
        elif run.returncode != 0:
            print(f"same_bytes: {name} exited {run.returncode}: {run.stderr.decode()[-400:]}",
                  file=sys.stderr)
        for f in sorted(out.rglob("*")):
            if f.is_file():
                manifest[f"{name}/{f.relative_to(out)}"] = digest(f, work)
        print(f"same_bytes: {name} done", file=sys.stderr)
    (work / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True))
    return manifest


def build_ref(commit):
    ref = ROOT / "build-same-bytes" / "ref"
    if ref.exists():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(ref)])
        shutil.rmtree(ref, ignore_errors=True)
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(ref), commit],
                   check=True)
    subprocess.run(["cmake", "-S", str(ref), "-B", str(ref / "build"), "-G", "Ninja",
                    "-DCMAKE_BUILD_TYPE=Release", "-DLIGHTBAKE_BUILD_TESTS=OFF"], check=True)
    subprocess.run(["cmake", "--build", str(ref / "build"), "--target", "lightbake_cli"],
                   check=True)
    return ref / "build" / "lightbake"


def main():
    global SHARED
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cli", default=str(ROOT / "build" / "lightbake"), help="the lightbake to run")
    p.add_argument("--record", help="write outputs and manifest.json to this folder")
    p.add_argument("--against", help="compare with the manifest.json in this folder")
    p.add_argument("--ref", help="a commit to build and record, then compare --cli against")
    p.add_argument("--work", default=str(ROOT / "build-same-bytes"), help="scratch folder")
    p.add_argument("--shared", default=str(SHARED), help="the real scenes (default ../shared/scenes)")
    a = p.parse_args()
    SHARED = Path(a.shared).resolve()
    work = Path(a.work)
    if a.ref:
        ref_cli = build_ref(a.ref)
        a.against = str(work / "ref-out")
        record(ref_cli, Path(a.against))
    if a.record:
        record(Path(a.cli), Path(a.record))
        return 0
    if not a.against:
        p.error("one of --record, --against or --ref is needed")
    expected = json.loads((Path(a.against) / "manifest.json").read_text())
    got = record(Path(a.cli), work / "new-out")
    differ = sorted(k for k in set(expected) | set(got) if expected.get(k) != got.get(k))
    for k in (k for k in differ if k.endswith("/message")):
        print(f"MESSAGE CHANGED: {k}\n  was: {expected.get(k, '').strip()}\n  now: "
              f"{got.get(k, '').strip()}")
    bad = [k for k in differ if not k.endswith("/message")]
    for k in bad:
        print(f"DIFFERS: {k}  (ref {expected.get(k, 'absent')[:12]}, now "
              f"{got.get(k, 'absent')[:12]})")
    print(f"same_bytes: {len(got) - len(bad)} of {len(set(expected) | set(got))} entries match")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
