#!/usr/bin/env python3
"""Where does a design's SPH value rank among a landscape grid's (issue 22, item 5)?

For each POINT landscape (e.g. a one-point `surfsup landscape` at a design run's final design,
with the same problem and copies as the grid) prints its SPH J, its rank among the grid's SPH
values (1 = best, in the problem's sense from the grid's summary.json), the top 10 % cut, and,
where both carry standard errors (sph_J_stderr: `[scene] ensemble` > 1), the resolved rank:
1 + the grid points better by more than twice the standard error of the difference.
Usage: scripts/analysis/rank_in_landscape.py GRID_DIR POINT_DIR ...
(results/design/landscapes.md, thirty-first session)"""
import csv
import json
import math
import os
import sys


def rows(d):
    return [r for r in csv.DictReader(open(os.path.join(d, "landscape.csv"))) if r["feasible"] == "1" and r["sph_status"] == "ok"]


def stderr(r):
    return float(r["sph_J_stderr"]) if "sph_J_stderr" in r else math.nan


if len(sys.argv) < 3:
    sys.exit(__doc__)
grid_dir = sys.argv[1]
maximize = json.load(open(os.path.join(grid_dir, "summary.json")))["sense"] == "maximize"
grid = rows(grid_dir)
better = (lambda a, b: a > b) if maximize else (lambda a, b: a < b)
print(f"grid {grid_dir}: {len(grid)} SPH values, the best 10 % are ranks 1-{0.1 * len(grid):.1f}")
for d in sys.argv[2:]:
    for p in rows(d):
        v, se = float(p["sph_J"]), stderr(p)
        ahead = [g for g in grid if better(float(g["sph_J"]), v)]
        line = f"{d}: SPH J {v:.7g}" + (f" +- {se:.2g}" if math.isfinite(se) else "") + f", rank {1 + len(ahead)} of {len(grid)}"
        if math.isfinite(se) and all(math.isfinite(stderr(g)) for g in ahead):
            resolved = 1 + sum(abs(float(g["sph_J"]) - v) > 2 * math.hypot(stderr(g), se) for g in ahead)
            line += f"; resolved rank {resolved} (counting only points better by more than 2 standard errors of the difference)"
        print(line)
