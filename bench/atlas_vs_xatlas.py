#!/usr/bin/env python3
"""Atlases side by side: lightbake (--pow2, --no-pow2) against native xatlas (fast and bruteForce
packing, a tight atlas and fixed 2048 pages), on the real scenes in shared/scenes, the bundled
example and generated small scenes (a room, a box, a sphere, a prop).

xatlas is compiled by this script from ../shared/peers/xatlas into BUILD/xatlas_driver
(g++ -O3 -DNDEBUG, with bench/xatlas_driver.cpp); it is never part of lightbake's build. Without
the peer folder the xatlas rows are skipped with a message.

Python 3 standard library only. See bench/README.md ("Atlases against native xatlas").

    python3 bench/atlas_vs_xatlas.py                       # everything
    python3 bench/atlas_vs_xatlas.py --only room box spot  # some scenes
    python3 bench/atlas_vs_xatlas.py --xatlas-brute-force-max-triangles 0   # no bruteForce
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))
from bench_util import apt_install, f, fmt_table, log, run, timed  # noqa: E402
from unwrap_bench import ensure_build  # noqa: E402

# name, path (relative to the scenes folder; @repo/ the repository; @gen/ generated here), texels
# per unit (those of issue 15's table).
SCENES = [
    ("example_cornell", "@repo/examples/cornell_box.gltf", 128.0),
    ("cornell_obj", "cornell_box/CornellBox-Original.obj", 128.0),
    ("spot", "spot/spot.obj", 256.0),
    ("zdm2", "zdm2/zdm2.glb", 8.0),
    ("dutch_ship", "dutch_ship/dutch_ship_medium_1k.gltf", 32.0),
    ("room", "@gen/room.obj", 32.0),
    ("box", "@gen/box.obj", 128.0),
    ("sphere", "@gen/sphere.obj", 128.0),
    ("prop", "@gen/prop.obj", 128.0),
]


# ---- generated scenes (OBJ, metres) ---------------------------------------------------------

class Obj:
    def __init__(self):
        self.v, self.faces = [], []

    def quad(self, a, b, c, d):
        """A quad a b c d (counter-clockwise seen from its front)."""
        base = len(self.v) + 1
        self.v += [a, b, c, d]
        self.faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]

    def box(self, lo, hi, inward=False):
        (x0, y0, z0), (x1, y1, z1) = lo, hi
        p = lambda i, j, k: ((x0, x1)[i], (y0, y1)[j], (z0, z1)[k])
        faces = [  # outward, counter-clockwise
            (p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1)), (p(1, 0, 0), p(0, 0, 0), p(0, 1, 0), p(1, 1, 0)),
            (p(1, 0, 1), p(1, 0, 0), p(1, 1, 0), p(1, 1, 1)), (p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0)),
            (p(0, 1, 1), p(1, 1, 1), p(1, 1, 0), p(0, 1, 0)), (p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1)),
        ]
        for q in faces:
            self.quad(*(reversed(q) if inward else q))

    def sphere(self, centre, r, seg=32, rings=16):
        base = len(self.v) + 1
        for i in range(rings + 1):
            th = math.pi * i / rings
            for j in range(seg):
                ph = 2 * math.pi * j / seg
                self.v.append((centre[0] + r * math.sin(th) * math.cos(ph), centre[1] + r * math.cos(th),
                               centre[2] + r * math.sin(th) * math.sin(ph)))
        at = lambda i, j: base + i * seg + j % seg
        for i in range(rings):
            for j in range(seg):
                a, b, c, d = at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)
                if i > 0:
                    self.faces.append((a, b, c))
                if i < rings - 1:
                    self.faces.append((a, c, d))

    def write(self, path):
        lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in self.v]
        lines += [f"f {a} {b} {c}" for a, b, c in self.faces]
        path.write_text("\n".join(lines) + "\n")


def generate(folder):
    folder.mkdir(parents=True, exist_ok=True)
    room = Obj()  # 6 x 3 x 5 m, seen from inside, with a pillar and a low block
    room.box((0, 0, 0), (6, 3, 5), inward=True)
    room.box((2.6, 0, 2.1), (3.0, 3, 2.5))
    room.box((4.5, 0, 0.5), (5.5, 0.8, 1.5))
    room.write(folder / "room.obj")
    box = Obj()
    box.box((0, 0, 0), (1, 1, 1))
    box.write(folder / "box.obj")
    sphere = Obj()
    sphere.sphere((0, 0, 0), 0.5)
    sphere.write(folder / "sphere.obj")
    prop = Obj()  # a table with a ball on it
    prop.box((0, 0.7, 0), (1.2, 0.75, 0.8))
    for x, z in ((0.05, 0.05), (1.1, 0.05), (0.05, 0.7), (1.1, 0.7)):
        prop.box((x, 0, z), (x + 0.05, 0.7, z + 0.05))
    prop.sphere((0.6, 0.9, 0.4), 0.15, 24, 12)
    prop.write(folder / "prop.obj")


# ---- runs ----------------------------------------------------------------------------------

def ensure_xatlas_driver(build, peer):
    exe = build / "xatlas_driver"
    src = [REPO / "bench" / "xatlas_driver.cpp", peer / "xatlas.cpp", peer / "xatlas.h"]
    if not exe.exists() or any(s.stat().st_mtime > exe.stat().st_mtime for s in src):
        log(f"compiling {exe} from {peer} (g++ -O3 -DNDEBUG) ...")
        run(["g++", "-O3", "-DNDEBUG", "-std=c++17", "-pthread", f"-I{peer}", src[0], src[1], "-o", exe])
    return exe


def measure_json(path):
    return json.loads(Path(path).read_text())


def quality(m):
    return {"utilization": m["utilization"], "densityCV": m["density"]["coefficientOfVariation"],
            "densityMean": m["density"]["meanTexelsPerUnit"],
            "stretchMean": m["stretch"]["mean"], "stretchMax": m["stretch"]["max"],
            "seamRatio": m["seamLengthRatio"], "overlap": m["overlappingTexels"],
            "paddingViolations": m["paddingViolations"], "uvsOutside": m["uvsOutside"]}


def lightbake_row(cli, tool, scene, tpu, out, pow2, padding, max_size, repeat, extra):
    tag = "pow2" if pow2 else "no-pow2"
    odir = out / f"{scene.stem}_lightbake_{tag}"
    cmd = [cli, "unwrap", scene, "-o", odir, "--texels-per-unit", f"{tpu:g}", "--padding",
           str(padding), "--max-size", str(max_size), "--max-pages", "64",
           "--pow2" if pow2 else "--no-pow2", *extra]
    runs = []
    for _ in range(max(1, repeat)):
        _, rss, _, _ = timed(cmd)
        r = json.loads((odir / "report.json").read_text())
        runs.append((r["seconds"]["unwrap"] + r["seconds"]["pack"], rss, r))
    cut_seconds = min(x[2]["seconds"].get("contact cuts", 0.0) for x in runs)
    secs, _, r = min(runs, key=lambda x: x[0])
    glb = next(odir.glob("*.glb"))
    gap = out / f"{scene.stem}_lightbake_{tag}.gap.json"
    run([tool, "measure-lightmap", glb, f"{tpu:g}", str(padding + 1), gap])
    pages = [f"{q['width']}x{q['height']}" for q in r["pages"]]
    cuts = r.get("settings", {}).get("unwrap", {}).get("contactCuts", {})
    row = {"tool": f"lightbake --{tag}", "charts": r["charts"], "pages": pages,
           "hiddenPieces": cuts.get("hiddenPieces", 0), "hiddenArea": cuts.get("hiddenArea", 0.0),
           "contactCutsSeconds": r["seconds"].get("contact cuts", 0.0),
           "pageTexels": sum(q["width"] * q["height"] for q in r["pages"]),
           "seconds": secs, "cutSeconds": cut_seconds, "rssMiB": max(x[1] for x in runs),
           "violationsAtGapPlus1": measure_json(gap)["paddingViolations"],
           **quality({"utilization": r["utilization"], "density": r["density"], "stretch": r["stretch"],
                      "seamLengthRatio": r["seamLengthRatio"], "overlappingTexels": r["overlappingTexels"],
                      "paddingViolations": r["paddingViolations"], "uvsOutside": r["uvsOutside"]})}
    return row


def xatlas_row(driver, tool, scene, dump, tpu, out, padding, resolution, brute, gap_padding, timeout):
    tag = f"{'brute' if brute else 'fast'}_{resolution or 'tight'}"
    uvs = out / f"{scene.stem}_xatlas_{tag}.uvs.bin"
    p, rss, _, _ = timed([driver, dump, uvs, f"{tpu:g}", str(padding), str(resolution), "1" if brute else "0"],
                         timeout=timeout)
    x = json.loads(p.stdout.strip().splitlines()[-1])
    mj, gj = out / f"{scene.stem}_xatlas_{tag}.measure.json", out / f"{scene.stem}_xatlas_{tag}.gap.json"
    run([tool, "measure", scene, uvs, str(gap_padding), mj])
    run([tool, "measure", scene, uvs, str(gap_padding + 1), gj])
    m = measure_json(mj)
    n = max(1, x["atlasCount"])
    return {"tool": f"xatlas {'brute' if brute else 'fast'} {'tight' if not resolution else resolution}",
            "charts": x["chartCount"], "pages": [f"{x['width']}x{x['height']}"] * n,
            "pageTexels": n * x["width"] * x["height"],
            "seconds": x["computeChartsSeconds"] + x["packChartsSeconds"], "rssMiB": rss,
            "violationsAtGapPlus1": measure_json(gj)["paddingViolations"], "xatlas": x, **quality(m)}


def pow2_at_least(n):
    p = 1
    while p < n:
        p *= 2
    return p


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=REPO / "build-bench")
    ap.add_argument("--scenes", type=Path, default=REPO.parent / "shared" / "scenes")
    ap.add_argument("--peer", type=Path, default=REPO.parent / "shared" / "peers" / "xatlas")
    ap.add_argument("--out", type=Path, default=None, help="outputs (default BUILD/atlas-out)")
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--padding", type=int, default=2, help="lightbake --padding (empty texels)")
    ap.add_argument("--xatlas-padding", type=int, default=1,
                    help="xatlas PackOptions::padding; it pads both charts, so 1 leaves 2 texels")
    ap.add_argument("--max-size", type=int, default=2048)
    ap.add_argument("--xatlas-brute-force-max-triangles", type=int, default=20000,
                    help="bruteForce rows only for scenes of at most this many triangles")
    ap.add_argument("--xatlas-timeout", type=float, default=600.0)
    ap.add_argument("--repeat", type=int, default=3, help="lightbake runs; the fastest is kept")
    ap.add_argument("--lightbake-args", default="", help="more flags for lightbake unwrap")
    args = ap.parse_args()
    build = args.build.resolve()
    out = (args.out or build / "atlas-out").resolve()
    out.mkdir(parents=True, exist_ok=True)
    reason = apt_install("time", "/usr/bin/time")
    if reason:
        sys.exit(reason)
    cli, tool = ensure_build(build)
    driver = None
    if (args.peer / "xatlas.cpp").exists():
        driver = ensure_xatlas_driver(build, args.peer.resolve())
    else:
        log(f"no xatlas rows: {args.peer}/xatlas.cpp is missing")
    generate(out / "generated")
    started = time.time()
    results = []
    for name, rel, tpu in SCENES:
        if args.only and name not in args.only:
            continue
        if rel.startswith("@repo/"):
            path = REPO / rel[6:]
        elif rel.startswith("@gen/"):
            path = out / "generated" / rel[5:]
        else:
            path = args.scenes / rel
        if not path.exists():
            log(f"skipping {name}: {path} is missing")
            continue
        entry = {"scene": name, "path": str(path), "texelsPerUnit": tpu, "rows": []}
        for pow2 in (True, False):
            log(f"{name}: lightbake {'--pow2' if pow2 else '--no-pow2'} at {tpu:g} ...")
            entry["rows"].append(lightbake_row(cli, tool, path, tpu, out, pow2, args.padding, args.max_size,
                                               args.repeat, args.lightbake_args.split()))
        if driver:
            dump = out / f"{path.stem}.tris.bin"
            d = run([tool, "dump", path, dump])
            tris = int(d.stderr.split(" of ")[0].split(", ")[-1])
            entry["triangles"] = tris
            for brute in (False, True):
                if brute and tris > args.xatlas_brute_force_max_triangles:
                    continue
                for res in (0, args.max_size):
                    log(f"{name}: xatlas {'brute' if brute else 'fast'} resolution {res} ...")
                    try:
                        entry["rows"].append(xatlas_row(driver, tool, path, dump, tpu, out, args.xatlas_padding,
                                                        res, brute, args.padding, args.xatlas_timeout))
                    except Exception as e:  # report and go on
                        log(f"{name}: xatlas failed: {e}")
                        entry.setdefault("failures", []).append(str(e).splitlines()[0])
        results.append(entry)

    header = ["scene @T", "tool", "charts", "hidden", "pages", "util", "dens mean", "dens CV", "stretch", "seam", "overlap",
              f"viol @{args.padding}", f"viol @{args.padding + 1}", "unwrap+pack s", "cuts s", "peak RSS MiB"]
    rows, goals = [], []
    for e in results:
        for r in e["rows"]:
            ps = sorted(set(r["pages"]))
            rows.append([f"{e['scene']} @{e['texelsPerUnit']:g}", r["tool"], r["charts"], r.get("hiddenPieces", "-"),
                         f"{len(r['pages'])} x {', '.join(ps)}", f(r["utilization"]), f(r["densityMean"], 1),
                         f(r["densityCV"], 4),
                         f(r["stretchMean"], 4), f(r["seamRatio"]), r["overlap"], r["paddingViolations"],
                         r["violationsAtGapPlus1"], f(r["seconds"], 3), f(r.get("cutSeconds"), 3),
                         f(r["rssMiB"], 0)])
        by = {r["tool"]: r for r in e["rows"]}
        lp, ln = by.get("lightbake --pow2"), by.get("lightbake --no-pow2")
        xt = by.get("xatlas brute tight") or by.get("xatlas fast tight")
        xf = by.get("xatlas fast tight")
        if not (lp and ln and xt):
            continue
        w, h = map(int, xt["pages"][0].split("x"))
        # xatlas's charts in the smallest power-of-two rectangle (2:1 allowed) holding its atlas
        pw, ph = pow2_at_least(w), pow2_at_least(h)
        pw, ph = max(pw, ph // 2), max(ph, pw // 2)
        xpow2 = xt["utilization"] * w * h / (pw * ph)
        goals.append([e["scene"], xt["tool"], f(ln["utilization"]), f(xt["utilization"]),
                      "yes" if ln["utilization"] >= xt["utilization"] else "no",
                      # the texture memory each asks for: lightbake's no-pow2 pages against
                      # xatlas's tight atlas (hidden pieces, which lightbake leaves out, lower
                      # its utilization but not its page)
                      f(ln["pageTexels"] / (w * h), 3),
                      f(lp["utilization"]), f"{f(xpow2)} ({pw}x{ph})",
                      # met: lightbake's pow2 pages take no more texels than that rectangle (the
                      # utilizations also differ by the density each tool delivers)
                      f"{'yes' if lp['pageTexels'] <= pw * ph else 'no'} ({lp['pageTexels'] / (pw * ph):.2f}x)",
                      f"{ln['charts']} / {xt['charts']}", "yes" if ln["charts"] <= xt["charts"] else "no",
                      f(ln["seamRatio"] / xt["seamRatio"] if xt["seamRatio"] else None, 2),
                      f(xf["seconds"] / ln["seconds"] if xf and ln["seconds"] else None, 1),
                      f(xf["seconds"] / (ln["seconds"] + ln["cutSeconds"]) if xf and ln["seconds"] else None, 1)])
    text = ["## Atlases (every quality figure measured on the final UVs by lightbake::measureAtlas)", "",
            f"lightbake `--padding {args.padding}`, xatlas `padding {args.xatlas_padding}` (both leave "
            f"{args.padding} empty texels: zero violations at {args.padding}, and some at {args.padding + 1} "
            "where charts come that close).", "",
            fmt_table(header, rows, right_from=2), "",
            "## Targets of issue 15", "",
            fmt_table(["scene", "xatlas ref", "util no-pow2", "xatlas tight", "met", "page texels lb/xa", "util pow2",
                       "xatlas in pow2 rect", "met (page texels / rect)", "charts lb / xa", "met", "seam ratio lb/xa",
                       "speed-up vs xatlas fast", "with contact cuts"], goals, right_from=2), ""]
    fails = [(e["scene"], m) for e in results for m in e.get("failures", [])]
    if fails:
        text += ["## Failures", ""] + [f"- {s}: {m}" for s, m in fails] + [""]
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    text.append(f"lightbake {commit}; {time.time() - started:.0f} s on {os.cpu_count()} CPUs, load average "
                f"{os.getloadavg()[0]:.2f} at end")
    report = "\n".join(text)
    print(report)
    (out / "results.md").write_text(report + "\n")
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    log(f"wrote {out / 'results.md'} and {out / 'results.json'}")


if __name__ == "__main__":
    main()
