#!/usr/bin/env python3
"""Cost and brightness of the unbounded bounce default against --bounces N (issue 14, item 2).

Bakes each scene alternately with the default (until Russian roulette ends the path) and with
--bounces N, R times each, and prints report.json's bake seconds, path rays, rays per path and
the light map's mean E/pi (lightmap_*.hdr, every texel; the same texels in every run), then the
median ratios default / N. With --convergence it also bakes zdm2 at --bounces 3, 8, 16, 32, 64,
128 once each: how its brightness approaches the default's.

  python3 bench/bounces.py [--build build] [--quick] [--repeats R] [--bounces N] [--convergence]

Scenes: examples/cornell_box.gltf (its own lights) and ../shared/scenes/zdm2/zdm2.glb (sky 1,
no materials: glTF's default white, albedo 1 everywhere), and zdm2 again with every primitive
given one grey material of albedo 0.8 (a copy in a temporary folder); a missing scene is
skipped with a message. Python 3 standard library only.
"""
import argparse
import json
import os
import statistics
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ZDM2 = ROOT / ".." / "shared" / "scenes" / "zdm2" / "zdm2.glb"


def read_hdr(path):
    """Mean of an RGBE (Radiance .hdr) image's R, G, B, run-length encoded or flat."""
    data = open(path, "rb").read()
    pos = 0
    while True:  # header lines up to the blank one, then the resolution line
        end = data.index(b"\n", pos)
        line = data[pos:end]
        pos = end + 1
        if line == b"":
            break
    end = data.index(b"\n", pos)
    parts = data[pos:end].split()
    pos = end + 1
    height, width = int(parts[1]), int(parts[3])
    total = [0.0, 0.0, 0.0]
    for _ in range(height):
        if width >= 8 and data[pos] == 2 and data[pos + 1] == 2 and not data[pos + 2] & 0x80:
            pos += 4
            channels = []
            for _c in range(4):
                row = bytearray()
                while len(row) < width:
                    count = data[pos]
                    pos += 1
                    if count > 128:
                        row += bytes([data[pos]]) * (count - 128)
                        pos += 1
                    else:
                        row += data[pos:pos + count]
                        pos += count
                channels.append(row)
            pixels = zip(*channels)
        else:
            pixels = [tuple(data[pos + 4 * x:pos + 4 * x + 4]) for x in range(width)]
            pos += 4 * width
        for r, g, b, e in pixels:
            if e:
                f = 2.0 ** (e - 136)
                total[0] += r * f
                total[1] += g * f
                total[2] += b * f
    return [t / (width * height) for t in total]


def with_grey_material(glb, albedo, out):
    """A copy of a .glb whose every primitive gets one material of base colour `albedo` (zdm2
    has none: glTF's default is white). Returns its path."""
    data = open(glb, "rb").read()
    length, kind = struct.unpack("<II", data[12:20])
    assert kind == 0x4E4F534A, f"{glb}: the first chunk is not JSON"
    doc = json.loads(data[20:20 + length])
    doc["materials"] = [{"name": f"grey {albedo}", "pbrMetallicRoughness": {
        "baseColorFactor": [albedo, albedo, albedo, 1.0], "metallicFactor": 0.0}}]
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            prim["material"] = 0
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = data[20 + length:]
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + rest
    path = Path(out) / f"{Path(glb).stem}_grey{albedo:g}.glb"
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return path


def bake(build, scene, extra, bounces):
    """One bake: (seconds, path rays, rays per path, mean E/pi, report's bounces object)."""
    with tempfile.TemporaryDirectory() as out:
        cmd = [str(Path(build) / "lightbake"), "bake", str(scene), "-o", out, "--quiet",
               "--format", "hdr", "--denoise", "off"] + extra
        if bounces is not None:
            cmd += ["--bounces", str(bounces)]
        subprocess.run(cmd, check=True)
        report = json.load(open(os.path.join(out, "report.json")))
        means = [read_hdr(os.path.join(out, f)) for f in sorted(os.listdir(out))
                 if f.startswith("lightmap_") and f.endswith(".hdr")]
        mean = sum(sum(m) / 3 for m in means) / len(means)
        b = report["bake"]
        paths = b["texels"] * b["samples"]
        return (b["seconds"], b["rays"]["path"], b["rays"]["path"] / max(paths, 1), mean,
                b.get("bounces"))


def compare(a, name, scene, extra):
    runs = {None: [], a.bounces: []}
    for r in range(a.repeats):
        for bounces in ((None, a.bounces) if r % 2 == 0 else (a.bounces, None)):
            s, rays, per_path, mean, used = bake(a.build, scene, extra, bounces)
            runs[bounces].append((s, rays, mean))
            print(f"{name} {' '.join(extra)} --bounces {bounces if bounces is not None else '(default)'}"
                  f": bake {s:.3f} s, {rays} path rays ({per_path:.2f} a path), mean E/pi "
                  f"{mean:.6g}, report bounces {json.dumps(used)}", flush=True)
    d, n = runs[None], runs[a.bounces]
    med = lambda rows, i: statistics.median(row[i] for row in rows)
    print(f"== {name}: time default/{a.bounces} = {med(d, 0) / med(n, 0):.3f}x "
          f"({med(d, 0):.3f} / {med(n, 0):.3f} s), path rays {med(d, 1) / med(n, 1):.3f}x, "
          f"brightness {med(d, 2) / med(n, 2):.4f}x", flush=True)
    return med(d, 2)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--bounces", type=int, default=3)
    p.add_argument("--quick", action="store_true",
                   help="one repeat, zdm2 at 1 texel/m and 8 samples (seconds, not minutes)")
    p.add_argument("--convergence", action="store_true",
                   help="also zdm2 at --bounces 3, 8, 16, 32, 64, 128")
    a = p.parse_args()
    if a.quick:
        a.repeats = 1
    cornell = ROOT / "examples" / "cornell_box.gltf"
    compare(a, "cornell_box.gltf", cornell, [])
    compare(a, "cornell_box.gltf", cornell, ["--texels-per-unit", "64"])
    if not ZDM2.exists():
        print(f"zdm2 skipped: {ZDM2} is missing", flush=True)
        return 0
    zdm2 = ["--sky", "1", "--texels-per-unit", "1" if a.quick else "2", "--samples",
            "8" if a.quick else "16"]
    default = compare(a, "zdm2.glb", ZDM2, zdm2)
    with tempfile.TemporaryDirectory() as tmp:
        # The same level with a plausible albedo (Blender's default material is 0.8 grey).
        compare(a, "zdm2.glb, grey 0.8", with_grey_material(ZDM2, 0.8, tmp), zdm2)
    if a.convergence:
        for bounces in (3, 8, 16, 32, 64, 128):
            s, rays, per_path, mean, _ = bake(a.build, ZDM2, zdm2, bounces)
            print(f"zdm2.glb --bounces {bounces}: bake {s:.3f} s, {per_path:.2f} rays a path, "
                  f"mean E/pi {mean:.6g} = {mean / default:.4f}x the default's", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
