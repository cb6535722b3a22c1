#!/usr/bin/env python3
"""lightbake with its default options against the path-traced truth (issue 14's end-to-end
check): the Cornell box as bundled, with its back, red and green walls modelled facing out and
double-sided (as many published copies are), and that with the lamp hung 20 mm below the
ceiling (a gap the camera sees into). Each is baked with `lightbake bake` and no options but the
output folder, drawn with `lightbake render` from the file's camera, and compared with
`lightbake render --reference` of the source (lamp masked) through `lightbake compare`; per
material class too (red, green, white surfaces: from `render --show albedo`).

    python3 bench/end_to_end.py [--lightbake build/lightbake] [--size 128]
        [--reference-samples 8192] [--samples 0 256 1024] [--texels-per-unit 0 64 128]
        [--out out/end_to_end] [--quick]        (0: the default)

The reference takes the bake's default bounces (both have the same --bounces default), so the
comparison measures what the light map holds, not truncation. Python 3 standard library only.
"""
import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_util import fmt_table, log, run  # noqa: E402
from reference_vs_bake import compare, light_mask, read_png_rgb, write_grey_png  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def class_masks(albedo_png, render_png, out):
    """Masks of the red, green and white surfaces, from the albedo view, less the lamp and the
    pixels round it (as light_mask leaves them out)."""
    width, height, rows = read_png_rgb(albedo_png)
    _, _, lit = read_png_rgb(render_png)
    lamp_near = [[any(min(lit[yy][xx]) >= 250 for yy in range(max(0, y - 1), min(height, y + 2))
                      for xx in range(max(0, x - 1), min(width, x + 2)))
                  for x in range(width)] for y in range(height)]
    classes = {"red": lambda r, g, b: r > 2 * g and r > 2 * b,
               "green": lambda r, g, b: g > 1.5 * r and g > 1.5 * b,
               "white": lambda r, g, b: min(r, g, b) > 0.8 * max(r, g, b) and max(r, g, b) > 40}
    paths = {}
    for name, test in classes.items():
        keep = [[255 if not lamp_near[y][x] and test(*rows[y][x][:3]) else 0 for x in range(width)]
                for y in range(height)]
        path = out / f"mask_{name}.png"
        write_grey_png(path, width, height, keep)
        paths[name] = path
    return paths


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lightbake", default="build/lightbake")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--reference-samples", type=int, default=8192)
    ap.add_argument("--samples", type=int, nargs="+", default=[0, 256, 1024],
                    help="bake samples per texel; 0: the default")
    ap.add_argument("--texels-per-unit", type=float, nargs="+", default=[0],
                    help="bake densities; 0: the default")
    ap.add_argument("--out", default="out/end_to_end")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    if args.quick:
        args.size, args.reference_samples, args.samples = 64, 1024, [0]
    lb, out = args.lightbake, Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    size = f"{args.size}x{args.size}"
    variants = {"bundled": [], "outward walls": ["--outward-walls"],
                "outward walls, 20 mm gap": ["--outward-walls", "--light-gap-mm", "20"]}
    rows = []
    for name, flags in variants.items():
        folder = out / name.replace(" ", "_").replace(",", "")
        folder.mkdir(parents=True, exist_ok=True)
        scene = folder / "cornell_box.gltf"
        run([sys.executable, REPO / "examples" / "make_cornell_box.py", scene, *flags])
        reference = folder / "reference.exr"
        log(f"{name}: reference, {args.reference_samples} paths per pixel at {size} ...")
        t = time.time()
        run([lb, "render", scene, "--reference", "--samples", args.reference_samples, "--size",
             size, "-o", reference])
        ref_seconds = time.time() - t
        masks = None
        for density, samples in [(d, s) for d in args.texels_per_unit for s in args.samples]:
            bake_dir = folder / f"bake_{density or 'default'}_{samples or 'default'}"
            extra = (["--samples", samples] if samples else []) + \
                (["--texels-per-unit", density] if density else [])
            t = time.time()
            run([lb, "bake", scene, "-o", bake_dir, "--quiet", *extra])
            seconds = time.time() - t
            glb = bake_dir / "cornell_box.glb"
            run([lb, "render", glb, "--size", size, "-o", bake_dir / "render.exr"])
            run([lb, "render", glb, "--size", size, "-o", bake_dir / "render.png"])
            if masks is None:
                lamp = folder / "mask.png"
                light_mask(bake_dir / "render.png", lamp)
                run([lb, "render", glb, "--size", size, "--show", "albedo", "-o",
                     folder / "albedo.png"])
                masks = {"all": lamp,
                         **class_masks(folder / "albedo.png", bake_dir / "render.png", folder)}
            row = [name, f"{density:g}" if density else "default", samples or "default",
                   f"{seconds:.1f}", f"{ref_seconds:.0f}"]
            for key in ["all", "red", "green", "white"]:
                r = compare(lb, bake_dir / "render.exr", reference, masks[key],
                            bake_dir / "heat.png" if key == "all" else None)
                row += [f"{r['relative_rmse']:.4f}", f"{r['mean_ratio']:.4f}"] if key == "all" else \
                    [f"{r['relative_rmse']:.3f}/{r['mean_ratio']:.3f}"]
            rows.append(row)
            log(" | ".join(str(c) for c in row))
    print(f"\nDefault options (bake: only the output folder; --samples where given) against "
          f"render --reference at {size}; lamp masked. Per class: relative RMSE / mean ratio.\n")
    print(fmt_table(["scene", "texels/m", "samples", "bake s", "reference s", "relative RMSE", "mean ratio",
                     "red", "green", "white"], rows, right_from=1))


if __name__ == "__main__":
    main()
