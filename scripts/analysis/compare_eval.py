#!/usr/bin/env python3
"""Side-by-side key metrics of `surfsup evaluate` JSON files (one column per model, one row per set).

Usage: scripts/analysis/compare_eval.py A.json [B.json ...] > table.md
Metrics: mean Chamfer (cm), Chamfer surface per counted frame (cm), particles inside (particle-frames
per rollout), free-fall window mean Chamfer (cm), diverged rollouts."""
import json
import sys


def main(paths):
    cols = []  # (label, {set: column})
    for p in paths:
        d = json.load(open(p))
        for m in d["rows"][0]["columns"]:
            cols.append((m, {r["set"]: r["columns"][m] for r in d["rows"] if m in r["columns"]}))
    sets = list(cols[0][1].keys())
    metrics = [("mean Chamfer (cm)", lambda c: f"{100 * c['mean_chamfer']:.2f}"),
               ("Chamfer surface per counted frame (cm)", lambda c: f"{100 * c['chamfer_surface_per_frame']:.2f}"),
               ("inside (particle-frames per rollout)", lambda c: f"{c['inside']:.1f}"),
               ("free-fall window mean Chamfer (cm)", lambda c: f"{100 * c['free_fall_window']['mean_chamfer']:.2f}"),
               ("diverged", lambda c: f"{c['diverged']}")]
    out = []
    for title, f in metrics:
        out.append(f"\n{title}\n\n| set | " + " | ".join(m for m, _ in cols) + " |")
        out.append("|---|" + "---:|" * len(cols))
        for s in sets:
            out.append(f"| {s} | " + " | ".join(f(c[s]) if s in c else "-" for _, c in cols) + " |")
    print("\n".join(out))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
