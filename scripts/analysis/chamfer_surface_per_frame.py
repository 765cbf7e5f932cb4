#!/usr/bin/env python3
"""Chamfer surface per frame counted, from `surfsup evaluate` JSON files.

Chamfer surface (model/metrics.h) is a sum over the frames where both the predicted and the true
water have particles within R of the surface; a frame where only one of them has any adds 0. A
model whose water leaves the surface early therefore sums fewer frames and can score lower while
being less accurate near the surface (results/models/README.md, "Experiments", tenth session).
This prints, per set and column, the sum per rollout, the frames it counts per rollout and the
sum divided by those frames (the mean per counted frame):

    python3 scripts/analysis/chamfer_surface_per_frame.py results/eval/table1.json results/eval/surfsup_taper.json

Uses only the standard library; reads rows[].columns[name].per_scene[] with the keys
chamfer_surface, chamfer_surface_empty_frames and frames (files written before `evaluate` stored
frames have steps instead, the same count: metrics compare every frame a rollout ran). Since the
tenth session `evaluate` prints this as a table of its own, for files from then on.
"""
import json
import sys


def rows(path):
    with open(path) as f:
        doc = json.load(f)
    for row in doc["rows"]:
        for name, col in row["columns"].items():
            scenes = col["per_scene"]
            if not scenes:
                continue
            total = sum(s["chamfer_surface"] for s in scenes)
            frames = sum(s.get("frames", s["steps"]) - s["chamfer_surface_empty_frames"] for s in scenes)
            yield row["set"], name, total / len(scenes), frames / len(scenes), total / frames if frames else float("nan")


def main(paths):
    if not paths:
        sys.exit(__doc__)
    print("| set | column | Chamfer surface per rollout (m) | frames counted per rollout | per frame (cm) |")
    print("|---|---|---:|---:|---:|")
    for path in paths:
        for set_name, name, per_rollout, frames, per_frame in rows(path):
            print(f"| {set_name} | {name} | {per_rollout:.2f} | {frames:.1f} | {100 * per_frame:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
