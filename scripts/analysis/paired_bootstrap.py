#!/usr/bin/env python3
"""Is a model's change on a test set larger than what the choice of scenes makes? A paired
bootstrap over the scenes of two `surfsup evaluate` JSON files (the same sets, scenes matched by
file): for mean Chamfer and for Chamfer surface per counted frame (the sum of Chamfer surface over
the sum of the frames it counts, as `evaluate` aggregates it), the relative change B / A - 1 on
the whole set and its 95 % interval over 10,000 resamples of the scenes with replacement.

Usage: scripts/analysis/paired_bootstrap.py A.json B.json [column_A [column_B]]
(columns default to each file's first)."""
import json
import random
import sys


def per_scene(path, column):
    d = json.load(open(path))
    out = {}
    for row in d["rows"]:
        cols = row["columns"]
        c = cols[column] if column else next(iter(cols.values()))
        out[row["set"]] = {s["file"]: s for s in c["per_scene"]}
    return out


def metrics(scenes):
    chamfer = sum(s["mean_chamfer"] for s in scenes) / len(scenes)
    frames = sum(s["frames"] - s["chamfer_surface_empty_frames"] for s in scenes)
    surface = sum(s["chamfer_surface"] for s in scenes) / frames if frames else 0.0
    return chamfer, surface


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    a = per_scene(argv[1], argv[3] if len(argv) > 3 else None)
    b = per_scene(argv[2], argv[4] if len(argv) > 4 else None)
    rng = random.Random(1)
    print("| set | scenes | mean Chamfer: change (95 % interval) | Chamfer surface per counted frame: change (95 % interval) |")
    print("|---|---:|---:|---:|")
    for name in a:
        if name not in b:
            continue
        files = sorted(set(a[name]) & set(b[name]))
        pairs = [(a[name][f], b[name][f]) for f in files]
        full = [metrics([p[k] for p in pairs]) for k in (0, 1)]
        changes = [[], []]
        for _ in range(10000):
            sample = [pairs[rng.randrange(len(pairs))] for _ in pairs]
            ma, mb = metrics([p[0] for p in sample]), metrics([p[1] for p in sample])
            for k in (0, 1):
                changes[k].append(mb[k] / ma[k] - 1 if ma[k] else 0.0)
        cells = []
        for k in (0, 1):
            c = sorted(changes[k])
            cells.append(f"{100 * (full[1][k] / full[0][k] - 1):+.1f} % ({100 * c[250]:+.1f} to {100 * c[9749]:+.1f})")
        print(f"| {name} | {len(pairs)} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main(sys.argv)
