#!/usr/bin/env python3
"""The light-map render of a bake against `lightbake render --reference`, the path-traced ground
truth of the same view: relative RMSE (light source pixels masked), mean ratio and PSNR, as the
bake's samples and texel density grow, and as the reference's own samples grow.

    python3 bench/reference_vs_bake.py [--lightbake build/lightbake] [--scene examples/cornell_box.gltf]
        [--size 96] [--reference-samples 16384] [--out out/reference_vs_bake] [--quick]

The reference traces its paths through render()'s own sample points (2 x 2 a pixel), so that the
comparison measures the light and not anti-aliasing; --jitter spreads them over each sample's
square instead, and silhouettes then add their own error. The scene defaults to the bundled
Cornell box (examples/); ../shared/scenes/cornell_box works
too. The light source is masked out: pixels where the tone-mapped bake render is white (the lamp
saturates the tone curve), grown by one pixel so that its anti-aliased edge is out as well.

Measures are those of `lightbake compare` (include/lightbake/compare.h): relative RMSE is
sqrt(sum (A-B)^2 / sum B^2) over the counted pixels and RGB, A the light-map render, B the
reference. What remains at convergence is what the light map cannot hold: texel size (shadow
edges, the corners where walls meet), interpolation across chart borders, clean-up.
Python 3 standard library only.
"""
import argparse
import json
import struct
import sys
import time
import zlib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_util import fmt_table, log, run  # noqa: E402


def read_png_rgb(path):
    """(width, height, rows of (r, g, b) bytes) of an 8-bit RGB or RGBA PNG, non-interlaced."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    at, idat, width = 8, b"", 0
    while at < len(data):
        length, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and colour in (2, 6) and interlace == 0, f"{path}: unsupported PNG"
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        at += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, previous = [], bytearray(stride)
    for y in range(height):
        line = raw[y * (stride + 1):(y + 1) * (stride + 1)]
        kind, cur = line[0], bytearray(line[1:])
        for i in range(stride):
            a = cur[i - channels] if i >= channels else 0
            b = previous[i]
            c = previous[i - channels] if i >= channels else 0
            if kind == 1:
                cur[i] = (cur[i] + a) & 255
            elif kind == 2:
                cur[i] = (cur[i] + b) & 255
            elif kind == 3:
                cur[i] = (cur[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                cur[i] = (cur[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(cur[x * channels:x * channels + 3]) for x in range(width)])
        previous = cur
    return width, height, rows


def write_grey_png(path, width, height, values):
    """An 8-bit grey PNG of `values` (rows of ints 0..255)."""
    raw = b"".join(b"\x00" + bytes(row) for row in values)
    chunk = lambda kind, body: (struct.pack(">I", len(body)) + kind + body +
                                struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" +
                           chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)) +
                           chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def light_mask(render_png, mask_png, white=250, grow=1):
    """White where the pixel counts: not the saturated lamp nor `grow` pixels round it."""
    width, height, rows = read_png_rgb(render_png)
    lamp = [[min(p) >= white for p in row] for row in rows]
    keep = [[255] * width for _ in range(height)]
    masked = 0
    for y in range(height):
        for x in range(width):
            near = any(lamp[yy][xx] for yy in range(max(0, y - grow), min(height, y + grow + 1))
                       for xx in range(max(0, x - grow), min(width, x + grow + 1)))
            if near:
                keep[y][x] = 0
                masked += 1
    write_grey_png(mask_png, width, height, keep)
    return masked


def compare(lb, a, b, mask, heat=None):
    cmd = [lb, "compare", a, b, "--mask", mask, "--json"] + (["-o", heat] if heat else [])
    return json.loads(run(cmd).stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lightbake", default="build/lightbake")
    ap.add_argument("--scene", default="examples/cornell_box.gltf")
    ap.add_argument("--size", type=int, default=96, help="image width and height")
    ap.add_argument("--reference-samples", type=int, default=16384)
    ap.add_argument("--out", default="out/reference_vs_bake")
    ap.add_argument("--quick", action="store_true", help="fewer, smaller runs (a smoke test)")
    ap.add_argument("--jitter", action="store_true",
                    help="references jittered over each sample's square (render --reference "
                         "--jitter): silhouettes then differ by anti-aliasing, not light")
    args = ap.parse_args()
    lb, out = args.lightbake, Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    size = f"{args.size}x{args.size}"
    # Texel density at fixed samples, then samples at fixed density.
    density_sweep = [32, 64, 128] if args.quick else [32, 64, 128, 256]
    samples_sweep = [16, 64] if args.quick else [16, 64, 256, 1024]
    fixed_samples, fixed_density = (64, 64) if args.quick else (256, 128)
    bakes = [(d, fixed_samples) for d in density_sweep]
    bakes += [(fixed_density, s) for s in samples_sweep if (fixed_density, s) not in bakes]
    ref_samples = [16, 64, 256] if args.quick else [16, 64, 256, 1024]

    # The ground truth, from the source scene (no light map involved).
    reference = out / "reference.exr"
    log(f"reference: {args.reference_samples} paths per pixel at {size} ...")
    t = time.time()
    jitter = ["--jitter"] if args.jitter else []
    run([lb, "render", args.scene, "--reference", "--samples", args.reference_samples,
         "--size", size, "-o", reference, *jitter])
    ref_seconds = time.time() - t

    rows, mask = [], out / "mask.png"
    for density, samples in bakes:
        folder = out / f"bake_{density}_{samples}"
        log(f"bake: --texels-per-unit {density} --samples {samples} ...")
        t = time.time()
        run([lb, "bake", args.scene, "-o", folder, "--texels-per-unit", density,
             "--samples", samples, "--quiet"])
        seconds = time.time() - t
        glb = next(folder.glob("*.glb"))
        run([lb, "render", glb, "--size", size, "-o", folder / "render.exr"])
        run([lb, "render", glb, "--size", size, "-o", folder / "render.png"])
        if not rows:  # the first bake's render gives the mask
            masked = light_mask(folder / "render.png", mask)
            log(f"mask: {masked} lamp pixels left out")
        r = compare(lb, folder / "render.exr", reference, mask, folder / "heat.png")
        rows.append(["bake", density, samples, f"{seconds:.1f}", f"{r['relative_rmse']:.4f}",
                     f"{r['pixel_relative_rmse']:.4f}", f"{r['mean_ratio']:.4f}",
                     f"{r['psnr_db']:.2f}"])
    # The reference's own noise: fewer paths against the full count.
    for samples in ref_samples:
        image = out / f"reference_{samples}.exr"
        t = time.time()
        run([lb, "render", args.scene, "--reference", "--samples", samples, "--size", size,
             "--seed", 1, "-o", image, *jitter])
        seconds = time.time() - t
        if samples == ref_samples[-1]:
            run([lb, "render", args.scene, "--reference", "--samples", samples, "--size", size,
                 "--seed", 1, "-o", image.with_suffix(".png"), *jitter])
        r = compare(lb, image, reference, mask)
        rows.append(["reference", "-", samples, f"{seconds:.1f}", f"{r['relative_rmse']:.4f}",
                     f"{r['pixel_relative_rmse']:.4f}", f"{r['mean_ratio']:.4f}",
                     f"{r['psnr_db']:.2f}"])
    print(f"{args.scene} at {size}, against the reference of {args.reference_samples} paths per "
          f"pixel ({ref_seconds:.1f} s{', jittered' if args.jitter else ''}); lamp masked. The reference rows hold the noise of both "
          f"references (independent seeds).\n")
    print(fmt_table(["image", "texels/m", "samples", "seconds", "relative RMSE",
                     "per-pixel rel. RMSE", "mean ratio", "PSNR dB"], rows, right_from=1))


if __name__ == "__main__":
    main()
