#!/usr/bin/env python3
"""Light-map unwrap benchmark: lightbake (axis and charts modes) against xatlas, on the real
scenes in shared/scenes and the bundled example, plus a generated ~1M-triangle city.

Python 3 standard library only. See bench/README.md for what is timed and how.

    python3 bench/unwrap_bench.py                 # everything (about 3 minutes on 2 idle cores)
    python3 bench/unwrap_bench.py --no-xatlas --no-city
    python3 bench/unwrap_bench.py --only spot zdm2
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))
from bench_util import apt_install, f, fmt_table, log, run, timed  # noqa: E402


def fmt_table_right(header, rows):
    """Tables here: the first two columns name, the rest are numbers."""
    return fmt_table(header, rows, right_from=2)
XATLASJS_VERSION = "0.2.0"  # xatlas_run.mjs reads this build's output structs; keep it pinned

# name, path (relative to the scenes folder, or to the repo for the example), texels per unit.
# Densities are chosen so that each scene fills about one to two 2048 pages with lightbake. The
# ship is at 96, where both tools need several pages: at densities that fit one page, utilization
# compares only the density each tool delivers (xatlas's charts come out denser than asked), not
# the packing.
SCENES = [
    ("zdm2", "zdm2/zdm2.glb", 12.0),
    ("cornell_obj", "cornell_box/CornellBox-Original.obj", 256.0),
    ("spot", "spot/spot.obj", 700.0),
    ("dutch_ship", "dutch_ship/dutch_ship_medium_1k.gltf", 96.0),
    ("example_cornell", "@repo/examples/cornell_box.gltf", 1024.0),
]
MODES = ("charts", "axis")


def ensure_time():
    reason = apt_install("time", "/usr/bin/time")
    if reason:
        sys.exit(reason)


def ensure_build(build):
    """Builds the CLI and lightbake_bench; returns their paths."""
    if not (build / "build.ninja").exists() and not (build / "Makefile").exists():
        gen = ["-G", "Ninja"] if shutil.which("ninja") else []
        log(f"configuring {build} ...")
        run(["cmake", "-S", REPO, "-B", build, *gen, "-DLIGHTBAKE_BUILD_BENCH=ON"])
    log("building lightbake ...")
    run(["cmake", "--build", build, "--target", "lightbake_cli"])
    cli = build / "lightbake"
    tool = build / "bench" / "lightbake_bench"
    p = subprocess.run(["cmake", "--build", str(build), "--target", "lightbake_bench"],
                       capture_output=True, text=True)
    if p.returncode != 0 or not tool.exists():
        # The build was configured without the benchmarks: switch them on and build again.
        log(f"lightbake_bench is not a target of {build}; configuring it with LIGHTBAKE_BUILD_BENCH=ON ...")
        run(["cmake", "-S", REPO, "-B", build, "-DLIGHTBAKE_BUILD_BENCH=ON"])
        run(["cmake", "--build", build, "--target", "lightbake_bench"])
    return cli, tool


def ensure_xatlas(folder):
    pkg = folder / "node_modules" / "xatlasjs"
    if not (pkg / "dist" / "node" / "xatlas.js").exists():
        if not shutil.which("npm"):
            raise RuntimeError("npm is missing: cannot install xatlasjs")
        log(f"installing xatlasjs@{XATLASJS_VERSION} into {folder} ...")
        folder.mkdir(parents=True, exist_ok=True)
        run(["npm", "install", "--prefix", folder, "--no-audit", "--no-fund",
             f"xatlasjs@{XATLASJS_VERSION}"])
    return pkg


def lightbake_once(cli, scene, mode, tpu, odir, padding, max_size, max_pages, cpus=None):
    cmd = [cli, "unwrap", scene, "-o", odir, "--unwrap", mode, "--texels-per-unit", f"{tpu:g}",
           "--padding", str(padding), "--max-size", str(max_size), "--max-pages", str(max_pages)]
    if cpus:
        cmd = ["taskset", "-c", cpus, *cmd]
    p, rss, wall, _ = timed(cmd)
    r = json.loads((odir / "report.json").read_text())
    return r, rss, wall


def lightbake_row(cli, scene, mode, tpu, out, padding, max_size, max_pages, repeat=1, one_cpu=False):
    """Runs `lightbake unwrap` `repeat` times; keeps the run with the least unwrap+pack time."""
    odir = out / f"{scene.stem}_{mode}_{tpu:g}"
    runs = [lightbake_once(cli, scene, mode, tpu, odir, padding, max_size, max_pages)
            for _ in range(max(1, repeat))]
    samples = [x[0]["seconds"]["unwrap"] + x[0]["seconds"]["pack"] for x in runs]
    r, _, wall = runs[samples.index(min(samples))]
    s = r["seconds"]
    row = {
        "tool": f"lightbake {mode}", "triangles": r["triangles"], "charts": r["charts"],
        "pages": len(r["pages"]), "pageSizes": [f"{q['width']}x{q['height']}" for q in r["pages"]],
        "utilization": r["utilization"], "densityCV": r["density"]["coefficientOfVariation"],
        "densityMean": r["density"]["meanTexelsPerUnit"],
        "stretchMean": r["stretch"]["mean"], "stretchMax": r["stretch"]["max"],
        "seamRatio": r["seamLengthRatio"], "overlap": r["overlappingTexels"],
        "paddingViolations": r["paddingViolations"], "uvsOutside": r["uvsOutside"],
        "seconds": min(samples), "secondsSamples": samples, "phaseSeconds": s,
        "rssMiB": max(x[1] for x in runs if x[1] is not None), "wallSeconds": wall,
        "warnings": r.get("warnings", []), "output": str(odir),
    }
    if one_cpu and shutil.which("taskset"):
        r1, _, _ = lightbake_once(cli, scene, mode, tpu, out / f"{scene.stem}_{mode}_{tpu:g}_1cpu",
                                  padding, max_size, max_pages, cpus="0")
        row["secondsOneCpu"] = r1["seconds"]["unwrap"] + r1["seconds"]["pack"]
    return row


def xatlas_row(tool, pkg, scene, tpu, out, padding, resolution, brute_force, triangles):
    dump = out / f"{scene.stem}.tris.bin"
    uvs = out / f"{scene.stem}_xatlas_{tpu:g}.uvs.bin"
    mjson = out / f"{scene.stem}_xatlas_{tpu:g}.measure.json"
    run([tool, "dump", scene, dump])
    p, rss, wall, _ = timed(["node", REPO / "bench" / "xatlas_run.mjs", pkg, dump, uvs, f"{tpu:g}",
                          str(padding), str(resolution), "1" if brute_force else "0"])
    x = json.loads(p.stdout.strip().splitlines()[-1])
    run([tool, "measure", scene, uvs, str(padding), mjson])
    m = json.loads(mjson.read_text())
    return {
        "tool": "xatlas" + (" brute" if brute_force else " fast"), "triangles": triangles,
        "charts": x["chartCount"], "pages": x["atlasCount"],
        "pageSizes": [f"{x['width']}x{x['height']}"] * x["atlasCount"],
        "utilization": m["utilization"], "densityCV": m["density"]["coefficientOfVariation"],
        "densityMean": m["density"]["meanTexelsPerUnit"],
        "stretchMean": m["stretch"]["mean"], "stretchMax": m["stretch"]["max"],
        "seamRatio": m["seamLengthRatio"], "overlap": m["overlappingTexels"],
        "paddingViolations": m["paddingViolations"], "uvsOutside": m["uvsOutside"],
        "seconds": x["computeChartsSeconds"] + x["packChartsSeconds"], "rssMiB": rss,
        "wallSeconds": wall, "xatlas": x, "measured": m,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=REPO / "build-bench",
                    help="CMake build folder (configured with -DLIGHTBAKE_BUILD_BENCH=ON if new)")
    ap.add_argument("--scenes", type=Path, default=REPO.parent / "shared" / "scenes")
    ap.add_argument("--out", type=Path, default=None, help="outputs (default BUILD/bench-out)")
    ap.add_argument("--xatlas-dir", type=Path, default=None,
                    help="where xatlasjs is npm-installed (default BUILD/xatlas)")
    ap.add_argument("--no-xatlas", action="store_true")
    ap.add_argument("--no-city", action="store_true")
    ap.add_argument("--city-triangles", type=int, default=1_000_000)
    ap.add_argument("--city-texels-per-unit", type=float, default=4.0)
    ap.add_argument("--city-modes", default="charts,axis")
    ap.add_argument("--xatlas-brute-force", choices=("on", "off", "auto"), default="auto",
                    help="xatlas PackOptions.bruteForce; auto: on for scenes of at most "
                         "--xatlas-brute-force-max-triangles triangles (zdm2 with it on ran "
                         "past 600 s)")
    ap.add_argument("--xatlas-brute-force-max-triangles", type=int, default=20000)
    ap.add_argument("--padding", type=int, default=2)
    ap.add_argument("--max-size", type=int, default=2048)
    ap.add_argument("--max-pages", type=int, default=16)
    ap.add_argument("--only", nargs="*", help="scene names to run (default all)")
    ap.add_argument("--texels-per-unit", nargs="*", default=[], metavar="SCENE=T",
                    help="another density for a scene, e.g. dutch_ship=96")
    ap.add_argument("--repeat", type=int, default=3,
                    help="lightbake runs per scene and mode; the fastest unwrap+pack is kept")
    ap.add_argument("--no-one-cpu", action="store_true",
                    help="skip the extra lightbake run pinned to one CPU (taskset -c 0)")
    args = ap.parse_args()
    build = args.build.resolve()
    out = (args.out or build / "bench-out").resolve()
    out.mkdir(parents=True, exist_ok=True)
    started = time.time()

    ensure_time()
    cli, tool = ensure_build(build)
    pkg = None if args.no_xatlas else ensure_xatlas((args.xatlas_dir or build / "xatlas").resolve())

    git = lambda *a: subprocess.run(["git", "-C", str(REPO), *a], capture_output=True,
                                    text=True).stdout.strip()
    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--", "src", "include", "app", "CMakeLists.txt")
    results = {"scenes": [], "city": None,
               "machine": {"cpus": os.cpu_count(), "loadAverageAtStart": os.getloadavg()},
               "commit": commit + (" + uncommitted changes in src/include/app" if dirty else "")}
    densities = dict(item.split("=", 1) for item in args.texels_per_unit)
    for name, rel, tpu in SCENES:
        if args.only and name not in args.only:
            continue
        tpu = float(densities.get(name, tpu))
        path = REPO / rel[len("@repo/"):] if rel.startswith("@repo/") else args.scenes / rel
        if not path.exists():
            log(f"skipping {name}: {path} is missing")
            continue
        entry = {"scene": name, "path": str(path), "texelsPerUnit": tpu, "rows": []}
        for mode in MODES:
            log(f"{name}: lightbake {mode} at {tpu:g} texels/unit ...")
            entry["rows"].append(lightbake_row(cli, path, mode, tpu, out, args.padding,
                                               args.max_size, args.max_pages, args.repeat,
                                               one_cpu=not args.no_one_cpu))
        if pkg:
            log(f"{name}: xatlas at {tpu:g} texels/unit ...")
            try:
                tris = entry["rows"][0]["triangles"]
                brute = (args.xatlas_brute_force == "on" or
                         (args.xatlas_brute_force == "auto" and
                          tris <= args.xatlas_brute_force_max_triangles))
                entry["rows"].append(xatlas_row(tool, pkg, path, tpu, out, args.padding,
                                                args.max_size, brute, tris))
            except Exception as e:  # report and go on
                log(f"{name}: xatlas failed: {e}")
                entry["xatlasError"] = str(e)
        results["scenes"].append(entry)

    if not args.no_city:
        glb = out / f"city_{args.city_triangles}.glb"
        log(f"city: generating {glb.name} ...")
        g = run([tool, "city", args.city_triangles, glb])
        city = {"file": str(glb), "texelsPerUnit": args.city_texels_per_unit, "rows": [],
                "generator": g.stderr.strip()}
        for mode in [m for m in args.city_modes.split(",") if m]:
            log(f"city: lightbake {mode} at {args.city_texels_per_unit:g} texels/unit ...")
            city["rows"].append(lightbake_row(cli, glb, mode, args.city_texels_per_unit, out,
                                              args.padding, args.max_size, args.max_pages))
        results["city"] = city
    results["totalSeconds"] = time.time() - started
    results["machine"]["loadAverageAtEnd"] = os.getloadavg()

    # ---- tables ----
    header = ["scene", "tool", "tris", "charts", "pages", "util", "dens CV", "stretch",
              "seam", "overlap", "pad viol", "UV out", "unwrap+pack s", "peak RSS MiB"]
    rows = []
    for e in results["scenes"] + ([dict(scene="city", **results["city"])] if results["city"] else []):
        for r in e["rows"]:
            rows.append([e["scene"] + f" @{e['texelsPerUnit']:g}", r["tool"], r["triangles"], r["charts"],
                         f"{r['pages']} ({', '.join(sorted(set(r['pageSizes'])))})",
                         f(r["utilization"]), f(r["densityCV"], 4), f(r["stretchMean"], 4),
                         f(r["seamRatio"]), r["overlap"], r["paddingViolations"], r["uvsOutside"],
                         f(r["seconds"], 2), f(r["rssMiB"], 0)])
    text = ["## Atlases (all figures measured on the final UVs by lightbake::measureAtlas)", "",
            fmt_table_right(header, rows), ""]

    xrows, ratio_rows = [], []
    for e in results["scenes"]:
        xs = [r for r in e["rows"] if r["tool"].startswith("xatlas")]
        if not xs:
            continue
        x = xs[0]
        xi = x["xatlas"]
        xrows.append([e["scene"], xi["meshes"], f"{xi['atlasCount']} x {xi['width']}x{xi['height']}",
                      xi["chartCount"], " ".join(f"{u:.3f}" for u in xi["utilization"]),
                      f(x["utilization"]), f(xi["addMeshSeconds"], 2),
                      f(xi["computeChartsSeconds"], 2), f(xi["packChartsSeconds"], 2),
                      xi["droppedTriangles"], f(x["rssMiB"], 0)])
        for r in e["rows"]:
            if r is x:
                continue
            one = r.get("secondsOneCpu")
            ratio_rows.append([e["scene"], f"{r['tool']} / {x['tool']}",
                               f(r["utilization"] / x["utilization"] if x["utilization"] else None, 2),
                               f(r["charts"] / x["charts"] if x["charts"] else None, 2),
                               f(r["seconds"], 2), f(one, 2), f(x["seconds"], 2),
                               f(r["seconds"] / x["seconds"] if x["seconds"] else None, 3),
                               f(one / x["seconds"] if one is not None and x["seconds"] else None, 3)])
    if xrows:
        text += ["## xatlas details", "",
                 fmt_table_right(["scene", "meshes fed", "atlases", "charts", "xatlas' own util per atlas",
                            "UV-area util", "AddMesh s", "ComputeCharts s", "PackCharts s",
                            "dropped tris", "peak RSS MiB (node)"], xrows), "",
                 "## Ratios lightbake / xatlas (utilization: UV area / page area, both measured alike)", "",
                 fmt_table_right(["scene", "pair", "util ratio", "charts ratio", "lightbake s",
                            "lightbake s (1 CPU)", "xatlas s", "time ratio", "time ratio (1 CPU)"],
                           ratio_rows), ""]
    if results["city"]:
        c = results["city"]
        crow = [[r["tool"], r["triangles"], r["charts"], r["pages"], f(r["utilization"]),
                 f(r["phaseSeconds"]["import"], 2), f(r["phaseSeconds"]["unwrap"], 2),
                 f(r["phaseSeconds"]["pack"], 2), f(r["phaseSeconds"]["measure"], 2),
                 f(r["phaseSeconds"]["write"], 2), f(r["wallSeconds"], 1), f(r["rssMiB"], 0)]
                for r in c["rows"]]
        text += [f"## Generated city ({c['generator']}) at {c['texelsPerUnit']:g} texels/unit", "",
                 fmt_table_right(["mode", "tris", "charts", "pages", "util", "import s", "unwrap s", "pack s",
                            "measure s", "write s", "process wall s", "peak RSS MiB"], crow), ""]
    warnings = [(e["scene"], r["tool"], w) for e in results["scenes"] for r in e["rows"]
                for w in r.get("warnings", [])]
    if warnings:
        text += ["## Warnings", ""] + [f"- {s} {t}: {w}" for s, t, w in warnings] + [""]
    errors = [(e["scene"], e["xatlasError"]) for e in results["scenes"] if "xatlasError" in e]
    if errors:
        text += ["## Failures", ""] + [f"- {s} xatlas: {m.splitlines()[0]}" for s, m in errors] + [""]
    text.append(f"lightbake {results['commit']}; total benchmark time "
                f"{results['totalSeconds']:.0f} s on {os.cpu_count()} CPUs; load average "
                f"{results['machine']['loadAverageAtStart'][0]:.2f} at start, "
                f"{results['machine']['loadAverageAtEnd'][0]:.2f} at end")
    report = "\n".join(text)
    print(report)
    (out / "results.md").write_text(report + "\n")
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    log(f"wrote {out / 'results.md'} and {out / 'results.json'}")


if __name__ == "__main__":
    main()
