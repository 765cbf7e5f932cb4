#!/usr/bin/env python3
"""Markdown table of the per-split statistics that `surfsup generate` writes into index.json.

Usage: scripts/analysis/dataset_stats.py LABEL=data/<name>/index.json [...] > table.md
Each argument is one dataset (a label, then its index); one row per split."""
import json
import sys


def main(args):
    rows = ["| dataset | split | scenes | particles per scene (min / mean / max) | initial speed, mean of scenes (m/s) "
            "| speed mean / max (m/s) | particle-frames within 4r of a solid |",
            "|---|---|---:|---:|---:|---:|---:|"]
    for arg in args:
        label, _, path = arg.partition("=")
        with open(path) as f:
            index = json.load(f)
        for split, s in index.get("statistics", {}).items():
            p = s["particles"]
            rows.append(f"| {label} | {split} | {s['scenes']} | {p['min']:.0f} / {p['mean']:.0f} / {p['max']:.0f} "
                        f"| {s['initial_speed']['mean']:.2f} | {s['speed']['mean']:.2f} / {s['speed']['max']:.1f} "
                        f"| {100 * s['near_solid_share']:.1f} % |")
    print("\n".join(rows))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
