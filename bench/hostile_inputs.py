#!/usr/bin/env python3
"""Hostile inputs: files (and options) that declare far more than they hold, run through the CLI.

For each case this prints the exit code, the first line of the message, the wall time and the peak
memory beyond the process's base (a tiny valid scene run the same way). The target (issue 16):
every one refused in under a second and under 100 MB beyond the base, or handled correctly.

    python3 bench/hostile_inputs.py [--cli build/lightbake] [--shared] [--only NAME]

--shared adds cases on ../shared/scenes (zdm2 at an absurd density). Every file is written by this
script into a temporary folder, which is removed afterwards.
"""
import argparse
import base64
import json
import os
import resource
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def gltf_doc(accessors, buffer_views, buffers, meshes, nodes, extra=None):
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "accessors": accessors,
        "bufferViews": buffer_views,
        "buffers": buffers,
    }
    doc.update(extra or {})
    return doc


def data_uri(data):
    return "data:application/octet-stream;base64," + base64.b64encode(data).decode()


def one_triangle():
    """One triangle's positions (36 bytes) and indices (12 bytes) in one buffer."""
    positions = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    indices = struct.pack("<3I", 0, 1, 2)
    return positions + indices


def triangle_accessors(index_count=3, position_count=3):
    return [
        {"bufferView": 0, "componentType": 5126, "count": position_count, "type": "VEC3",
         "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5125, "count": index_count, "type": "SCALAR"},
    ]


def triangle_views():
    return [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 12}]


def write_gltf(folder, name, doc):
    path = folder / name
    path.write_text(json.dumps(doc))
    return path


def png_bytes(width, height, rows=None):
    """A grey 8-bit PNG; `rows` limits how many rows of pixel data it really holds."""
    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    held = height if rows is None else rows
    raw = zlib.compressobj(9)
    line = b"\0" + b"\x80" * width
    data = b"".join(raw.compress(line) for _ in range(held)) + raw.flush()
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", data) + chunk(b"IEND", b"")


def textured_triangle(folder, name, png_name):
    buf = one_triangle() + struct.pack("<6f", 0, 0, 1, 0, 0, 1)
    accessors = triangle_accessors() + [
        {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"}]
    views = triangle_views() + [{"buffer": 0, "byteOffset": 48, "byteLength": 24}]
    doc = gltf_doc(accessors, views, [{"byteLength": len(buf), "uri": data_uri(buf)}],
                   [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 2},
                                     "indices": 1, "material": 0}]}],
                   [{"mesh": 0}],
                   {"materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
                    "textures": [{"source": 0}], "images": [{"uri": png_name}]})
    return write_gltf(folder, name, doc)


def make_cases(folder, shared):
    """(name, argv builder) pairs; each builder writes its files and returns the CLI arguments."""
    cases = []

    def case(name):
        def register(fn):
            cases.append((name, fn))
            return fn
        return register

    buf = one_triangle()
    plain_buffers = [{"byteLength": len(buf), "uri": data_uri(buf)}]
    triangle_mesh = [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}]

    @case("base: one valid triangle")
    def _():
        return ["inspect", str(write_gltf(folder, "base.gltf", gltf_doc(
            triangle_accessors(), triangle_views(), plain_buffers, triangle_mesh, [{"mesh": 0}])))]

    @case("indices count 2^62")
    def _():
        return ["inspect", str(write_gltf(folder, "idx62.gltf", gltf_doc(
            triangle_accessors(index_count=2**62), triangle_views(), plain_buffers, triangle_mesh,
            [{"mesh": 0}])))]

    @case("indices count 4e9")
    def _():
        return ["inspect", str(write_gltf(folder, "idx4e9.gltf", gltf_doc(
            triangle_accessors(index_count=4_000_000_000), triangle_views(), plain_buffers,
            triangle_mesh, [{"mesh": 0}])))]

    @case("POSITION 2^26 elements, no bufferView")
    def _():
        accessors = [{"componentType": 5126, "count": 2**26, "type": "VEC3",
                      "min": [0, 0, 0], "max": [0, 0, 0]}]
        return ["inspect", str(write_gltf(folder, "pos26.gltf", gltf_doc(
            accessors, [], [], [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            [{"mesh": 0}])))]

    @case("one mesh of 2^18 triangles placed by 4096 nodes")
    def _():
        # POSITION: zeros but for three sparse values, so the primitive is placed (not skipped).
        sparse_values = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
        sparse_indices = struct.pack("<3I", 0, 1, 2)
        data = sparse_values + sparse_indices
        accessors = [{"componentType": 5126, "count": 3 * 2**18, "type": "VEC3",
                      "min": [0, 0, 0], "max": [1, 1, 0],
                      "sparse": {"count": 3, "indices": {"bufferView": 1, "componentType": 5125},
                                 "values": {"bufferView": 0}}}]
        views = [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                 {"buffer": 0, "byteOffset": 36, "byteLength": 12}]
        nodes = [{"mesh": 0, "translation": [i, 0, 0]} for i in range(4096)]
        return ["inspect", str(write_gltf(folder, "instances.gltf", gltf_doc(
            accessors, views, [{"byteLength": len(data), "uri": data_uri(data)}],
            [{"primitives": [{"attributes": {"POSITION": 0}}]}], nodes)))]

    @case("buffer of 64 GiB declared, 64 GiB sparse file")
    def _():
        big = folder / "big.bin"
        with open(big, "wb") as f:
            f.truncate(64 << 30)
        return ["inspect", str(write_gltf(folder, "bigbuffer.gltf", gltf_doc(
            triangle_accessors(), triangle_views(), [{"byteLength": 64 << 30, "uri": "big.bin"}],
            triangle_mesh, [{"mesh": 0}])))]

    @case("PNG of 16384 x 16384 in 1 MB (texture)")
    def _():
        (folder / "huge.png").write_bytes(png_bytes(16384, 16384))
        return ["inspect", str(textured_triangle(folder, "hugetex.gltf", "huge.png"))]

    @case("PNG header 60000 x 60000, 10 rows of data (texture)")
    def _():
        (folder / "liar.png").write_bytes(png_bytes(60000, 60000, rows=10))
        return ["inspect", str(textured_triangle(folder, "liartex.gltf", "liar.png"))]

    @case("OBJ: 10M faces on one vertex")
    def _():
        path = folder / "onevertex.obj"
        with open(path, "w") as f:
            f.write("v 0 0 0\n")
            f.write("f 1 1 1\n" * 10_000_000)
        return ["inspect", str(path)]

    @case("--keep-uv with a recorded page of 65536 x 65536")
    def _():
        buf2 = one_triangle() + struct.pack("<6f", 0, 0, 1, 0, 0, 1)
        accessors = triangle_accessors() + [
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"}]
        views = triangle_views() + [{"buffer": 0, "byteOffset": 48, "byteLength": 24}]
        prim = {"attributes": {"POSITION": 0, "TEXCOORD_1": 2}, "indices": 1,
                "extras": {"lightbake": {"lightmapPage": 0, "lightmapPageSize": [65536, 65536]}}}
        path = write_gltf(folder, "keepuv.gltf", gltf_doc(
            accessors, views, [{"byteLength": len(buf2), "uri": data_uri(buf2)}],
            [{"primitives": [prim]}], [{"mesh": 0}]))
        return ["bake", str(path), "-o", str(folder / "out_keepuv"), "--keep-uv", "--samples", "1",
                "--quiet"]

    @case("bake: cornell box at --texels-per-unit 1e6")
    def _():
        return ["bake", str(ROOT / "examples" / "cornell_box.gltf"), "-o",
                str(folder / "out_density"), "--texels-per-unit", "1e6", "--samples", "1",
                "--quiet"]

    @case("bake: cornell box, 1000 pages of 16384^2 allowed, --texels-per-unit 3000")
    def _():
        return ["bake", str(ROOT / "examples" / "cornell_box.gltf"), "-o",
                str(folder / "out_pages"), "--texels-per-unit", "3000", "--max-size", "16384",
                "--max-pages", "1000", "--samples", "1", "--quiet"]

    if shared:
        zdm2 = ROOT.parent / "shared" / "scenes" / "zdm2"
        scene = next(iter(sorted(zdm2.glob("*.glb"))), None) or next(iter(sorted(zdm2.glob("*.gltf"))), None)
        if scene:
            @case("bake: zdm2 at --texels-per-unit 1e6")
            def _():
                return ["bake", str(scene), "-o", str(folder / "out_zdm2"), "--texels-per-unit",
                        "1e6", "--samples", "1", "--quiet"]
    return cases


def run(cli, argv, timeout, limit_bytes):
    start = time.monotonic()
    # Each case in its own child that reports its own peak: RUSAGE_CHILDREN keeps the maximum.
    wrapper = [sys.executable, "-c",
               "import resource,subprocess,sys;"
               f"lim={limit_bytes};"
               "resource.setrlimit(resource.RLIMIT_AS,(lim,lim));"
               "p=subprocess.run(sys.argv[1:],stdout=subprocess.DEVNULL,stderr=subprocess.PIPE);"
               "sys.stderr.write(p.stderr.decode(errors='replace'));"
               "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss);"
               "sys.exit(p.returncode)", cli] + argv
    try:
        p = subprocess.run(wrapper, capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, f"(killed after {timeout} s)", time.monotonic() - start, None
    seconds = time.monotonic() - start
    lines = [l for l in p.stderr.decode(errors="replace").splitlines() if l.strip()]
    message = next((l for l in lines if "error" in l or "warning" in l), lines[0] if lines else "")
    peak_kib = int(p.stdout.decode().split()[-1]) if p.stdout.strip() else None
    return p.returncode, message, seconds, peak_kib


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", default=str(ROOT / "build" / "lightbake"))
    parser.add_argument("--shared", action="store_true")
    parser.add_argument("--only", help="run the cases whose name holds this text (and the base)")
    parser.add_argument("--timeout", type=float, default=120)
    # A guard for the machine, not part of what is measured: a case that would take all memory
    # fails its allocation instead.
    parser.add_argument("--address-space-gib", type=float, default=8)
    parser.add_argument("--extra", nargs="*", default=[], help="arguments added to every run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="lightbake-hostile-") as tmp:
        folder = Path(tmp)
        base_kib = None
        print(f"{'case':58} {'exit':>4} {'s':>6} {'MB+':>7}  message")
        for name, build in make_cases(folder, args.shared):
            if args.only and args.only not in name and not name.startswith("base"):
                continue
            argv = build() + args.extra
            code, message, seconds, peak = run(args.cli, argv, args.timeout, int(args.address_space_gib * 2**30))
            if name.startswith("base"):
                base_kib = peak
            extra = "-" if peak is None or base_kib is None else f"{(peak - base_kib) / 1024:.0f}"
            print(f"{name:58} {str(code):>4} {seconds:6.2f} {extra:>7}  {message[:150]}",
                  flush=True)
            for p in folder.iterdir():
                if p.name.startswith("out_"):
                    subprocess.run(["rm", "-rf", str(p)])


if __name__ == "__main__":
    main()
