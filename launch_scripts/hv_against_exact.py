#!/usr/bin/env python3
"""Hypervolume of each algorithm's front as a share of the exact front's own, at
the sizes of the evaluation's exact experiment, read from its raw file:

    python3 launch_scripts/hv_against_exact.py results/eval/raw/raw.json

The normalization is that of `coalition::core::metrics::hypervolume` (ideal and
nadir of the exact front, reference point 1.1 per objective, points beyond it
ignored), so the absolute values printed equal the report's "Hypervolume (exact)"
column; the share divides them by the exact front's own hypervolume.
"""
import json
import statistics
import sys

R = 1.1
CONFIGS = ["qmopso-scaled", "nsga2-scaled", "spea2-scaled"]


def normalized(front, ref):
    lo = [min(p[k] for p in ref) for k in range(3)]
    hi = [max(p[k] for p in ref) for k in range(3)]
    out = []
    for p in front:
        q = [(p[k] - lo[k]) / (hi[k] - lo[k]) if hi[k] > lo[k] else 0.0 for k in range(3)]
        if all(v < R for v in q):
            out.append(q)
    return out


def area(points_xy):
    """Area dominated by 2-D points up to (R, R)."""
    total, best_y = 0.0, R
    xs = sorted(points_xy)
    for j, (x, y) in enumerate(xs):
        best_y = min(best_y, y)
        nx = xs[j + 1][0] if j + 1 < len(xs) else R
        total += (nx - x) * (R - best_y)
    return total


def hypervolume(front, ref):
    pts = sorted(normalized(front, ref), key=lambda q: q[2])
    vol = 0.0
    for i, p in enumerate(pts):
        nz = pts[i + 1][2] if i + 1 < len(pts) else R
        vol += area([(q[0], q[1]) for q in pts[: i + 1]]) * (nz - p[2])
    return vol


def main(path):
    raw = json.load(open(path))
    fronts = {f["id"]: f["points"] for f in raw["fronts"]}
    sizes = [s["robots"] for s in raw["plan"]["exact"]["sizes"]]
    print("| robots | exact fronts | algorithm | share of the exact front's hypervolume, median [min, max] | absolute, median |")
    print("| ---: | ---: | --- | --- | ---: |")
    for robots in sizes:
        exact = {int(i.split("/")[2]): pts for i, pts in fronts.items()
                 if i.startswith(f"exact/{robots}/") and i.count("/") == 2 and pts}
        for cfg in CONFIGS:
            shares, absolute = [], []
            for seed, ex in sorted(exact.items()):
                f = fronts.get(f"exact/{robots}/{seed}/{cfg}", fronts.get(f"quality/{robots}/{seed}/{cfg}"))
                if f is None:
                    continue
                h = hypervolume(f, ex)
                absolute.append(h)
                shares.append(h / hypervolume(ex, ex))
            if shares:
                print(f"| {robots} | {len(shares)} | {cfg} | {statistics.median(shares):.3f} "
                      f"[{min(shares):.3f}, {max(shares):.3f}] | {statistics.median(absolute):.3f} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/eval/raw/raw.json")
