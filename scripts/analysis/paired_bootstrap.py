#!/usr/bin/env python3
"""Is a model's change on a test set larger than what the choice of scenes makes? A paired
bootstrap over the scenes of two `surfsup evaluate` JSON files (the same sets, scenes matched by
file): for mean Chamfer and for Chamfer surface per counted frame (the sum of Chamfer surface over
the sum of the frames it counts, as `evaluate` aggregates it), the relative change B / A - 1 on
the whole set and its 95 % interval over 10,000 resamples of the scenes with replacement; then the
frames per rollout where only the truth / only the prediction has water near the surface (which
Chamfer surface does not count): the paired mean change and its 95 % interval (5,000 resamples).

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
    # The sets both files hold, and the scenes of each they share.
    matched = {name: sorted(set(a[name]) & set(b[name])) for name in a if name in b}
    for name, files in matched.items():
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
    print()
    print("| set | only the truth near: per rollout, change (95 % interval) | only the prediction near: per rollout, change (95 % interval) |")
    print("|---|---:|---:|")
    for name, files in matched.items():
        cells = []
        for key in ("surface_missed_frames", "surface_extra_frames"):
            d = [b[name][f][key] - a[name][f][key] for f in files]
            means = sorted(sum(rng.choice(d) for _ in d) / len(d) for _ in range(5000))
            before = sum(a[name][f][key] for f in files) / len(files)
            after = sum(b[name][f][key] for f in files) / len(files)
            cells.append(f"{before:.1f} -> {after:.1f}, {sum(d) / len(d):+.2f} ({means[125]:+.2f} to {means[4874]:+.2f})")
        print(f"| {name} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main(sys.argv)
