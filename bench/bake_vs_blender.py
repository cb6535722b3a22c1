#!/usr/bin/env python3
"""Bake benchmarks of issue 4: Cornell box error against time (lightbake, denoise off and on,
against a Blender Cycles bake of the same scene), zdm2 at about 1M texels (time, peak memory,
rays/s), and the bake's rays/s against a bare Embree loop.

Python 3 standard library only. See bench/README.md ("Bake: error against time, Blender").

    python3 bench/bake_vs_blender.py                      # everything (about 25 min on 2 cores)
    python3 bench/bake_vs_blender.py --only cornell blender
    python3 bench/bake_vs_blender.py --only zdm2 rays
    python3 bench/bake_vs_blender.py --help
"""
import argparse
import itertools
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))
from bench_util import apt_install, f, fmt_table, log, run, timed  # noqa: E402


def ensure_build(build):
    if not (build / "build.ninja").exists():
        log(f"configuring {build} ...")
        run(["cmake", "-S", REPO, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
             "-DLIGHTBAKE_BUILD_BENCH=ON"])
    log("building lightbake, bake_error_bench, bake_rays_bench ...")
    run(["cmake", "--build", build, "--target", "lightbake_cli", "bake_error_bench",
         "bake_rays_bench"])
    return build / "lightbake", build / "bench" / "bake_error_bench", build / "bench" / "bake_rays_bench"


def find_tpu(tool, scene, target, start, tolerance=0.01):
    """Texels per unit (whole from 20 up, else 3 significant digits) giving about `target`
    covered texels."""
    tpu, seen = start, {}
    for _ in range(6):
        tpu = float(round(tpu)) if tpu >= 20 else float(f"{tpu:.3g}")
        if tpu not in seen:
            seen[tpu] = json.loads(run([tool, "texels", scene, f"{tpu:g}"]).stdout)["texels"]
        n = seen[tpu]
        if abs(n - target) <= tolerance * target:
            break
        tpu *= math.sqrt(target / n)
    best = min(seen, key=lambda t: abs(seen[t] - target))
    return best, seen[best]


def read_values(path):
    out = []
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        f = line.split()
        out.append((f[0] == "1", [float(x) for x in f[1:4]]))
    return out


def average(chunks):
    """Mean of several reference chunks (equal sample counts): valid where all are valid."""
    n = len(chunks)
    return [(all(c[i][0] for c in chunks), [sum(c[i][1][k] for c in chunks) / n for k in range(3)])
            for i in range(len(chunks[0]))]


def write_values(path, values, header):
    with open(path, "w") as f:
        f.write(f"# {header}\n# valid r g b (E/pi)\n")
        for ok, v in values:
            f.write(f"{1 if ok else 0} {v[0]:.9g} {v[1]:.9g} {v[2]:.9g}\n")


def errors(values, reference, valid=None):
    """Relative RMSE (over valid points and RGB) against reference: absolute, and with each
    side first divided by its own mean (scale-free)."""
    idx = [i for i, (ok, _) in enumerate(reference) if ok and (valid is None or valid[i])]
    mv = sum(sum(values[i]) / 3 for i in idx) / len(idx)
    mr = sum(sum(reference[i][1]) / 3 for i in idx) / len(idx)
    sq = sum(sum((a - b) ** 2 for a, b in zip(values[i], reference[i][1])) / 3 for i in idx)
    sqn = sum(sum((a / mv - b / mr) ** 2 for a, b in zip(values[i], reference[i][1])) / 3 for i in idx)
    return {"points": len(idx), "mean": mv, "referenceMean": mr, "meanRatio": mv / mr,
            "relativeRmse": math.sqrt(sq / len(idx)) / mr,
            "normalizedRmse": math.sqrt(sqn / len(idx))}


def time_to_reach(curve, target, key="relativeRmse", time_key="seconds"):
    """Seconds at which a curve (sorted by samples) reaches `target` error, interpolated on
    log(seconds) against log(error) between the two points around it; None if never."""
    pts = [(r[time_key], r[key]) for r in curve]
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if e0 >= target >= e1 and e0 > 0 and e1 > 0:
            if e0 == e1:
                return t0
            a = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + a * (math.log(t1) - math.log(t0)))
    if pts and pts[0][1] <= target:
        return pts[0][0]  # already there at the fewest samples
    return None


def cornell(args, tools, out, results):
    cli, tool, _ = tools
    scene = args.scenes / "cornell_box" / "CornellBox-Original.obj"
    if not scene.exists():
        log(f"skipping the Cornell box: {scene} is missing")
        return None
    tpu, texels = (args.cornell_tpu, None) if args.cornell_tpu else find_tpu(
        tool, scene, args.cornell_texels, 64.0)
    if texels is None:
        texels = json.loads(run([tool, "texels", scene, f"{tpu:g}"]).stdout)["texels"]
    log(f"Cornell box: {tpu:g} texels per unit, {texels} covered texels")
    common = [scene, f"{tpu:g}", str(args.points), str(args.point_seed)]
    points = out / "points.txt"
    run([tool, "points", *common, points])
    # Points on faces that coincide with another face (the OBJ's "Bottom Face" quads of both
    # boxes repeat a side face's vertices) are left out: Cycles shadows such a face with its twin.
    duplicate = [line.split()[7] == "1" for line in open(points) if not line.startswith("#")]
    keep = [not d or args.keep_duplicate_faces for d in duplicate]

    # References: chunks of --reference-chunk samples, each its own seed, averaged (so no single
    # run is long). A = seeds 101.., B = seeds 201.. (independent, for the convergence check).
    refs = {}
    for name, seed0, count in (("A", 101, args.reference_chunks_a), ("B", 201, args.reference_chunks_b)):
        chunks, runs = [], []
        for k in range(count):
            path = out / f"ref_s{args.reference_chunk}_seed{seed0 + k}_tpu{tpu:g}_p{args.points}_{args.point_seed}.txt"
            if not (args.reuse and path.exists()):
                log(f"reference {name}: chunk {k + 1}/{count} ({args.reference_chunk} samples, seed {seed0 + k}) ...")
                p = run([tool, "reference", *common, str(args.bounces), str(args.reference_chunk),
                         str(seed0 + k), path])
                runs.append(json.loads(p.stdout))
            chunks.append(read_values(path))
        values = [(ok and k, v) for (ok, v), k in zip(average(chunks), keep)]
        write_values(out / f"reference_{name}.txt", values,
                     f"mean of {count} bakes of {args.reference_chunk} samples, seeds {seed0}..")
        refs[name] = {"values": values, "samples": count * args.reference_chunk, "runs": runs}
    ref = refs["A"]["values"]
    ab = errors([v for _, v in refs["B"]["values"]], ref, [ok for ok, _ in refs["B"]["values"]])
    # Independent noise adds in quadrature: var(A-B) = s2 (1/nA + 1/nB), A's own error = s/sqrt(nA).
    na, nb = refs["A"]["samples"], refs["B"]["samples"]
    ref_error = ab["relativeRmse"] * math.sqrt((1 / na) / (1 / na + 1 / nb))
    log(f"reference A ({na} samples) vs B ({nb}): relative RMSE {ab['relativeRmse']:.4f}; "
        f"A's own error about {ref_error:.4f}")

    log(f"lightbake curve: samples {args.samples}, denoise off and on, {args.repeat} repeats ...")
    load0 = os.getloadavg()
    p = run([tool, "curve", *common, str(args.bounces), out / "reference_A.txt", args.samples,
             "off,on", str(args.repeat)])
    curve = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
    load1 = os.getloadavg()
    # Subtract the reference's own noise (independent) in quadrature: the error against truth.
    for r in curve:
        r["relativeRmseCorrected"] = math.sqrt(max(r["relativeRmse"] ** 2 - ref_error ** 2, 0.0))

    # The CLI, for report.json's bake.seconds and the process's wall time and peak RSS.
    cli_rows = []
    for dn in ("off", "on"):
        odir = out / f"cli_cornell_{dn}"
        pr, rss, wall, cpu = timed([cli, "bake", scene, "-o", odir, "--texels-per-unit", f"{tpu:g}",
                                    "--samples", str(args.cli_samples), "--bounces", str(args.bounces),
                                    "--denoise", dn, "--quiet"])
        rep = json.loads((odir / "report.json").read_text())
        cli_rows.append({"denoise": dn, "samples": args.cli_samples, "bakeSeconds": rep["bake"]["seconds"],
                         "phaseSeconds": rep["seconds"], "wallSeconds": wall, "cpuSeconds": cpu,
                         "rssMiB": rss, "texels": rep["bake"]["texels"]})
    res = {"scene": str(scene), "texelsPerUnit": tpu, "texels": texels, "points": args.points,
           "validPoints": sum(ok for ok, _ in ref), "duplicateFacePoints": sum(duplicate),
           "duplicateFacesKept": args.keep_duplicate_faces,
           "pointSeed": args.point_seed, "bounces": args.bounces,
           "referenceSamples": {"A": na, "B": nb}, "referenceAvsB": ab,
           "referenceOwnError": ref_error, "curve": curve, "cli": cli_rows,
           "loadDuringCurve": [load0, load1]}
    results["cornell"] = res
    return res


def blender(args, out, results):
    c = results.get("cornell")
    if not c:
        log("skipping Blender: the Cornell box part did not run (it gives the points and reference)")
        return
    reason = apt_install("blender", "blender")
    if reason:
        log(f"skipping Blender: {reason}")
        results["blender"] = {"skipped": reason}
        return
    ref = read_values(out / "reference_A.txt")
    script = REPO / "bench" / "blender_bake.py"
    rows = []
    for samples in [args.blender_samples] + ([args.blender_reference_samples] if args.blender_reference_samples else []):
        for rep in range(args.blender_repeat if samples == args.blender_samples else 1):
            js = out / f"blender_s{samples}_{rep}_tpu{c['texelsPerUnit']:g}_p{args.points}_{args.point_seed}.json"
            if not (args.reuse_blender and js.exists()):
                log(f"Blender Cycles bake, {samples} samples, {args.blender_threads} threads ...")
                load0 = os.getloadavg()
                p, rss, wall, cpu = timed(["blender", "-b", "--factory-startup", "--python", script, "--",
                                           c["scene"], out / "points.txt", js, str(samples), str(c["texels"]),
                                           str(args.blender_threads), str(args.bounces)], timeout=600)
                b = json.loads(js.read_text())
                b.update(processWallSeconds=wall, processCpuSeconds=cpu, rssMiB=rss,
                         load=[load0, os.getloadavg()], date=time.strftime("%Y-%m-%d %H:%M:%S %Z"))
                js.write_text(json.dumps(b))
            else:
                log(f"Blender: reusing {js.name} (--reuse-blender)")
            b = json.loads(js.read_text())
            b.update(errors(b.pop("values"), ref))
            b["values"] = str(js)
            rows.append(b)
            log(f"  bake {b['bakeSeconds']:.2f} s; relative RMSE {b['relativeRmse']:.4f}, "
                f"mean-normalized {b['normalizedRmse']:.4f}, mean ratio {b['meanRatio']:.4f}")
    main = [r for r in rows if r["samples"] == args.blender_samples]
    best = min(main, key=lambda r: r["bakeSeconds"])
    res = {"runs": rows, "samples": args.blender_samples, "bakeSeconds": best["bakeSeconds"],
           "bakeCpuSeconds": best["bakeCpuSeconds"]}
    # Blender's noise alone: its 64-sample bake against its own high-sample bake (same UVs, same
    # texel positions), less that reference's own noise (noise falls as 1/sqrt(samples)).
    high = [r for r in rows if r["samples"] == args.blender_reference_samples]
    if high:
        js64 = json.loads(Path(best["values"]).read_text())["values"]
        jsh = json.loads(Path(high[0]["values"]).read_text())["values"]
        valid = [ok for ok, _ in ref]
        e = errors(js64, [(ok, v) for ok, v in zip(valid, jsh)])
        own = e["relativeRmse"] / math.sqrt(1 + args.blender_samples / args.blender_reference_samples)
        res["noiseOnly"] = {"againstBlenderSamples": args.blender_reference_samples, **e,
                            "relativeRmseCorrected": own}
    results["blender"] = res

    # What lightbake needs for the same error, interpolated along its curves.
    curve = c["curve"]
    n = args.blender_samples
    targets = {f"Blender {n} spp vs lightbake reference, mean-normalized": best["normalizedRmse"],
               f"Blender {n} spp vs lightbake reference, absolute": best["relativeRmse"]}
    if "noiseOnly" in res:
        targets[f"Blender {n} spp noise alone (vs its {args.blender_reference_samples}-spp bake)"] = \
            res["noiseOnly"]["relativeRmseCorrected"]
    raw64 = [r for r in curve if not r["denoise"] and r["samples"] == 64]
    if raw64:
        targets["proxy: lightbake's own 64 spp raw error"] = raw64[0]["relativeRmse"]
    reach = []
    for name, target in targets.items():
        for dn in (False, True):
            rowsd = sorted([r for r in curve if r["denoise"] == dn], key=lambda r: r["samples"])
            t = time_to_reach(rowsd, target)
            first = bool(rowsd) and rowsd[0]["relativeRmse"] <= target
            reach.append({"target": name, "error": target, "denoise": dn, "seconds": t,
                          "atFewestSamples": first,
                          "fractionOfBlender": t / best["bakeSeconds"] if t else None})
    res["reach"] = reach


def zdm2(args, tools, out, results):
    cli, tool, _ = tools
    scene = args.scenes / "zdm2" / "zdm2.glb"
    if not scene.exists():
        log(f"skipping zdm2: {scene} is missing")
        return
    tpu, texels = (args.zdm2_tpu, None) if args.zdm2_tpu else find_tpu(tool, scene, args.zdm2_texels, 12.0)
    log(f"zdm2: {tpu:g} texels per unit ({texels} texels), {args.zdm2_samples} samples, sky 1 ...")
    odir = out / "cli_zdm2"
    load0 = os.getloadavg()
    p, rss, wall, cpu = timed([cli, "bake", scene, "-o", odir, "--texels-per-unit", f"{tpu:g}",
                               "--samples", str(args.zdm2_samples), "--bounces", str(args.bounces),
                               "--sky", "1", "--quiet"], timeout=600)
    rep = json.loads((odir / "report.json").read_text())
    results["zdm2"] = {"texelsPerUnit": tpu, "samples": args.zdm2_samples, "bounces": args.bounces,
                       "texels": rep["bake"]["texels"], "pages": len(rep["pages"]),
                       "phaseSeconds": rep["seconds"], "bakeSeconds": rep["bake"]["seconds"],
                       "rays": rep["bake"]["rays"], "raysPerSecond": rep["bake"]["raysPerSecond"],
                       "wallSeconds": wall, "cpuSeconds": cpu, "rssMiB": rss,
                       "load": [load0, os.getloadavg()]}


def rays(args, tools, out, results):
    _, _, rb = tools
    rows = []
    for name, path, tpu, spp in (("example cornell_box.gltf", REPO / "examples" / "cornell_box.gltf", 256, 16),
                                 ("zdm2", args.scenes / "zdm2" / "zdm2.glb", args.rays_zdm2_tpu, 16)):
        if not path.exists():
            log(f"skipping rays on {name}: {path} is missing")
            continue
        for threads, rep in itertools.product(args.rays_threads, range(args.repeat)):
            log(f"bake_rays_bench {name} {tpu} {spp} {args.bounces} threads {threads or 'all'} "
                f"({rep + 1}/{args.repeat}) ...")
            load0 = os.getloadavg()
            text = run([rb, path, f"{tpu:g}", str(spp), str(args.bounces), str(threads),
                        str(args.rays_rounds)], timeout=1200).stdout
            m = lambda rx: re.search(rx, text)
            rows.append({"scene": name, "texelsPerUnit": tpu, "samples": spp, "threads": threads,
                         "texels": int(m(r"(\d+) texels").group(1)),
                         "bakeRaysPerSecond": float(m(r"integration: ([\d.e+]+) rays/s").group(1)),
                         "bareRaysPerSecond": float(m(r"replayed in [\d.]+ s: ([\d.e+]+) rays/s").group(1)),
                         "ratio": float(m(r"bake / bare: ([\d.]+)").group(1)),
                         "medianRatio": float(m(r"median of the rounds' ratios ([\d.]+)").group(1)),
                         "rounds": args.rays_rounds,
                         "load": [load0, os.getloadavg()], "output": text})
    results["rays"] = rows


def report(results):
    t = []
    c = results.get("cornell")
    if c:
        t += [f"## Cornell box: {c['texels']} texels ({c['texelsPerUnit']:g} texels/unit), "
              f"{c['bounces']} bounces, {c['points']} fixed points (seed {c['pointSeed']})", "",
              f"Reference: {c['referenceSamples']['A']} samples (denoise off); a second one of "
              f"{c['referenceSamples']['B']} samples with other seeds differs by relative RMSE "
              f"{c['referenceAvsB']['relativeRmse']:.4f} over {c['referenceAvsB']['points']} points, so "
              f"the reference's own error is about {c['referenceOwnError']:.4f}. "
              f"{c['validPoints']} points measured: not inside geometry, and "
              + ("including" if c["duplicateFacesKept"] else "leaving out") +
              f" the {c['duplicateFacePoints']} on faces that coincide with another face.", ""]
        rows = [[("on" if r["denoise"] else "off"), r["samples"], f(r["bakeSeconds"], 2),
                 f(r["bakeCpuSeconds"], 2), f(r["postSeconds"], 3), f(r["seconds"], 2),
                 f"{r['rays'] / r['bakeSeconds'] / 1e6:.2f}", f(r["relativeRmse"], 4),
                 f(r["relativeRmseCorrected"], 4)] for r in c["curve"]]
        t += [fmt_table(["denoise", "samples", "bake.seconds", "bake CPU s", "clean-up s",
                         "bake + clean-up s", "Mrays/s", "rel. RMSE", "rel. RMSE less ref. noise"],
                        rows), ""]
        crow = [[r["denoise"], r["samples"], f(r["bakeSeconds"], 2), f(r["phaseSeconds"].get("post"), 3)
                 if isinstance(r["phaseSeconds"], dict) else "-", f(r["wallSeconds"], 2), f(r["cpuSeconds"], 2),
                 f(r["rssMiB"], 0)] for r in c["cli"]]
        t += ["`lightbake bake` (the CLI, whole process):", "",
              fmt_table(["denoise", "samples", "report bake.seconds", "report post s", "process wall s",
                         "process CPU s", "peak RSS MiB"], crow), ""]
    b = results.get("blender")
    if b and "skipped" in b:
        t += [f"Blender skipped: {b['skipped']}", ""]
    elif b:
        rows = [[r["blender"], r["samples"], f"{r['resolution']}x{r['resolution']}", r["coveredTexels"],
                 f(r["bakeSeconds"], 2), f(r["bakeCpuSeconds"], 2), f(r["relativeRmse"], 4),
                 f(r["normalizedRmse"], 4), f(r["meanRatio"], 4)] for r in b["runs"]]
        t += ["## Blender Cycles bake (DIFFUSE, direct + indirect, no colour = E/pi; CPU)", "",
              fmt_table(["Blender", "samples", "image", "covered texels", "bake s", "bake CPU s",
                         "rel. RMSE vs lightbake ref.", "mean-normalized", "mean ratio"], rows), ""]
        if "noiseOnly" in b:
            n = b["noiseOnly"]
            t += [f"Blender {b['samples']} spp against its own {n['againstBlenderSamples']}-sample bake "
                  f"(noise alone): relative RMSE {n['relativeRmse']:.4f}, less that bake's own noise "
                  f"{n['relativeRmseCorrected']:.4f}.", ""]
        le = lambda r, v: ("<= " if r.get("atFewestSamples") and v != "-" else "") + v
        rows = [[r["target"], f(r["error"], 4), "on" if r["denoise"] else "off",
                 le(r, f(r["seconds"], 2)), le(r, f(r["fractionOfBlender"], 3))] for r in b["reach"]]
        t += [f"lightbake's time to the same error (bake + clean-up, interpolated on its curve), "
              f"against Blender's {b['bakeSeconds']:.2f} s:", "",
              fmt_table(["error target", "error", "denoise", "lightbake s", "lightbake / Blender"], rows), "",
              "(\"<=\": already below the target at the fewest samples measured; \"-\": not reached.)", ""]
    z = results.get("zdm2")
    if z:
        ph = ", ".join(f"{k} {v:.2f}" for k, v in z["phaseSeconds"].items()) if isinstance(z["phaseSeconds"], dict) else str(z["phaseSeconds"])
        t += [f"## zdm2: {z['texels']} texels ({z['texelsPerUnit']:g} texels/unit, {z['pages']} pages), "
              f"{z['samples']} samples, {z['bounces']} bounces, sky 1", "",
              f"- seconds per phase (report.json): {ph}",
              f"- bake.seconds {z['bakeSeconds']:.2f}; rays {z['rays']['shadow']} shadow + {z['rays']['path']} path; "
              f"{z['raysPerSecond'] / 1e6:.2f} Mrays/s",
              f"- process: wall {z['wallSeconds']:.1f} s, CPU {z['cpuSeconds']:.1f} s, peak RSS {z['rssMiB']:.0f} MiB", ""]
    r = results.get("rays")
    if r:
        rows = [[x["scene"], x["texelsPerUnit"], x["texels"], x["samples"], x.get("threads") or "all",
                 f"{x['bakeRaysPerSecond'] / 1e6:.2f}",
                 f"{x['bareRaysPerSecond'] / 1e6:.2f}", f(x["ratio"], 2), f(x["medianRatio"], 2),
                 f(x["load"][0][0], 2)] for x in r]
        t += ["## Rays per second: bake against a bare Embree loop (bake_rays_bench)", "",
              fmt_table(["scene", "texels/unit", "texels", "samples", "threads", "bake Mrays/s", "bare Mrays/s",
                         "bake / bare (fastest rounds)", "median of rounds' ratios", "load avg at start"],
                        rows), ""]
    t.append(f"lightbake {results['commit']}; {os.cpu_count()} CPUs; load average "
             f"{results['loadAtStart'][0]:.2f} at start, {results['loadAtEnd'][0]:.2f} at end; "
             f"{results['totalSeconds']:.0f} s in all")
    return "\n".join(t)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=REPO / "build-bench")
    ap.add_argument("--scenes", type=Path, default=REPO.parent / "shared" / "scenes")
    ap.add_argument("--out", type=Path, default=None, help="default BUILD/bench-out/bake_error")
    ap.add_argument("--only", nargs="*", choices=("cornell", "blender", "zdm2", "rays"))
    ap.add_argument("--bounces", type=int, default=3)
    ap.add_argument("--cornell-texels", type=int, default=180000)
    ap.add_argument("--cornell-tpu", type=float, default=None, help="skip the texel search")
    ap.add_argument("--points", type=int, default=4000)
    ap.add_argument("--point-seed", type=int, default=7)
    ap.add_argument("--reference-chunk", type=int, default=512, help="samples per reference bake")
    ap.add_argument("--reference-chunks-a", type=int, default=8, help="bakes averaged into reference A")
    ap.add_argument("--reference-chunks-b", type=int, default=2, help="... into reference B")
    ap.add_argument("--no-reuse", dest="reuse", action="store_false",
                    help="re-bake reference chunks even when their files exist")
    ap.add_argument("--keep-duplicate-faces", action="store_true",
                    help="measure points on faces that coincide with another face too")
    ap.add_argument("--reuse-blender", action="store_true",
                    help="reuse Blender bakes whose result files exist (their times are those runs')")
    ap.add_argument("--samples", default="4,8,16,32,64,128,256")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--cli-samples", type=int, default=64)
    ap.add_argument("--blender-samples", type=int, default=64)
    ap.add_argument("--blender-repeat", type=int, default=2)
    ap.add_argument("--blender-threads", type=int, default=2)
    ap.add_argument("--blender-reference-samples", type=int, default=512,
                    help="a second Blender bake for Blender's noise alone (0: skip)")
    ap.add_argument("--zdm2-texels", type=int, default=1000000)
    ap.add_argument("--zdm2-tpu", type=float, default=None)
    ap.add_argument("--zdm2-samples", type=int, default=16)
    ap.add_argument("--rays-threads", type=lambda v: [int(x) for x in v.split(",")], default=[0, 1],
                    help="thread counts for bake_rays_bench, 0 = all cores (default 0,1: one thread "
                         "is steadier on a shared machine)")
    ap.add_argument("--rays-rounds", type=int, default=5,
                    help="rounds per bake_rays_bench run, each a timed bake and a timed bare replay "
                         "(default 5)")
    ap.add_argument("--rays-zdm2-tpu", type=float, default=5.43,
                    help="zdm2's density for bake_rays_bench (5.43: about 1M texels; it records every "
                         "ray, 32 bytes each: 12 texels/unit would need about 13 GB)")
    args = ap.parse_args()
    build = args.build.resolve()
    out = (args.out or build / "bench-out" / "bake_error").resolve()
    out.mkdir(parents=True, exist_ok=True)
    only = set(args.only or ("cornell", "blender", "zdm2", "rays"))
    if "blender" in only:
        only.add("cornell")
    started = time.time()
    reason = apt_install("time", "/usr/bin/time")
    if reason:
        sys.exit(reason)
    tools = ensure_build(build)
    git = lambda *a: subprocess.run(["git", "-C", str(REPO), *a], capture_output=True, text=True).stdout.strip()
    dirty = git("status", "--porcelain", "--", "src", "include", "app", "CMakeLists.txt")
    previous = out / "results.json"
    results = {}
    if args.only and previous.exists():  # a partial run keeps the other sections' figures
        results = {k: v for k, v in json.loads(previous.read_text()).items()
                   if k in ("cornell", "blender", "zdm2", "rays")}
    results.update({"commit": (git("rev-parse", "--short", "HEAD") or "unknown") +
               (" + uncommitted changes in src/include/app" if dirty else ""),
               "loadAtStart": os.getloadavg(), "date": time.strftime("%Y-%m-%d %H:%M:%S %Z")})
    for section in only:
        results.pop(section, None)
    if "cornell" in only:
        cornell(args, tools, out, results)
    if "blender" in only:
        blender(args, out, results)
    if "zdm2" in only:
        zdm2(args, tools, out, results)
    if "rays" in only:
        rays(args, tools, out, results)
    results["loadAtEnd"] = os.getloadavg()
    results["totalSeconds"] = time.time() - started
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    text = report(results)
    print(text)
    (out / "results.md").write_text(text + "\n")
    log(f"wrote {out / 'results.md'} and {out / 'results.json'}")


if __name__ == "__main__":
    main()
