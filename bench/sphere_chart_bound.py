#!/usr/bin/env python3
"""How few charts can a sphere have within lightbake's distortion bounds?

Issue 15 asks for no more charts than xatlas on every bench scene, while keeping the `charts`
mode's bounds: density coefficient of variation (CV) <= 0.02 and mean stretch (sigma_max /
sigma_min, area-weighted, as src/geometry/distortion.h and measureAtlas define them) <= 1.05.
A sphere has Gaussian curvature everywhere, so every chart of it distorts; the larger the chart,
the more. This script bounds the chart count from below.

The idealization: the sphere split into n equal caps (caps do not tile a sphere, so real charts
reach farther from their centres and distort more: the bound is optimistic). A cap of half-angle
theta is flattened by a radially symmetric map, which is the best kind for a shape that
symmetric: radial scale s_r(phi) = cos(phi/2)^beta, beta from -2 (stereographic, conformal)
through 0 (equidistant) to 1 (Lambert, equal-area); tangential scale s_t = r(phi) / sin(phi)
with r the integral of s_r. Every cap alike, the scene-wide CV is the cap's. For each theta the
script searches beta for a map within both bounds and prints the smallest n = 2 / (1 - cos
theta) of the largest feasible cap.

    python3 bench/sphere_chart_bound.py [--cv 0.02] [--stretch 1.05]

Python 3 standard library only.
"""
import argparse
import math


def cap_distortion(theta, beta, steps=800):
    """Area-weighted density CV and mean stretch of the map of a cap of half-angle theta."""
    h = theta / steps
    r = weight = d_sum = d_sq = stretch_sum = 0.0
    for i in range(steps):
        phi = (i + 0.5) * h
        s_r = math.cos(phi / 2) ** beta
        s_t = (r + s_r * h / 2) / math.sin(phi)  # r at the midpoint
        r += s_r * h
        w = math.sin(phi)  # area element of the sphere
        d = math.sqrt(s_r * s_t)
        weight += w
        d_sum += w * d
        d_sq += w * d * d
        stretch_sum += w * max(s_r, s_t) / min(s_r, s_t)
    mean = d_sum / weight
    return math.sqrt(max(0.0, d_sq / weight - mean * mean)) / mean, stretch_sum / weight


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cv", type=float, default=0.02)
    ap.add_argument("--stretch", type=float, default=1.05)
    args = ap.parse_args()
    print("| cap half-angle | caps (n >=) | feasible | best beta | CV | mean stretch |")
    print("|---|---|---|---|---|---|")
    largest = None
    for degrees in range(20, 62, 2):
        theta = math.radians(degrees)
        best = None
        for b in range(-200, 101):
            cv, stretch = cap_distortion(theta, b / 100)
            if cv <= args.cv and stretch <= args.stretch and (best is None or stretch < best[2]):
                best = (b / 100, cv, stretch)
        n = 2 / (1 - math.cos(theta))
        if best:
            largest = (degrees, n)
            print(f"| {degrees} deg | {n:.1f} | yes | {best[0]:.2f} | {best[1]:.4f} | {best[2]:.4f} |")
        else:
            print(f"| {degrees} deg | {n:.1f} | no | | | |")
    if largest:
        print(f"\nwithin CV <= {args.cv} and stretch <= {args.stretch}: caps of at most "
              f"{largest[0]} deg, so a sphere needs at least {math.ceil(largest[1] - 1e-9)} charts "
              f"(more in practice: caps do not tile)")


if __name__ == "__main__":
    main()
