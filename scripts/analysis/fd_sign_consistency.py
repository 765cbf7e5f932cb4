#!/usr/bin/env python3
"""Is "the sign of the central difference at a design-scale step" a property of a landscape?

Compares the model_fd_d<axis> columns of landscapes of one problem and grid made with different
--fd-step values (and their model_dJ_d<axis>, the adjoint, which does not depend on the step):
the share of (point, axis) pairs whose signs agree, over every feasible point and over the points
whose model J is below --below (e.g. 0.99: where a held share is not saturated).
--adjoint LABEL=DIR/landscape.csv (repeatable) adds a landscape of the same problem and grid whose
adjoint columns are compared with every difference run's (e.g. a damped adjoint,
[optimizer] adjoint_horizon; its own difference columns, if any, are not used).
Usage: scripts/analysis/fd_sign_consistency.py [--below X] [--adjoint LABEL=CSV ...] LABEL=DIR/landscape.csv ...
(results/design/landscapes.md, twenty-eighth and thirtieth sessions)"""
import csv
import itertools
import sys

args = sys.argv[1:]
below = None
adjoints = {}


def load(path):
    return {r["point"]: r for r in csv.DictReader(open(path)) if r["feasible"] == "1" and r["model_status"] == "ok"}


runs = {}
while args:
    if args[0] == "--below":
        below, args = float(args[1]), args[2:]
    elif args[0] == "--adjoint":
        label, path = args[1].split("=", 1)
        adjoints[label], args = load(path), args[2:]
    else:
        label, path = args[0].split("=", 1)
        runs[label], args = load(path), args[1:]
axes = [c[len("model_fd_d"):] for c in next(iter(next(iter(runs.values())).values())) if c.startswith("model_fd_d")]


def agreement(x, y, cx, cy, keep):
    n = k = 0
    for p in x:
        if p not in y or not keep(x[p]):
            continue
        for a in axes:
            u, v = float(x[p][cx + a]), float(y[p][cy + a])
            if u != 0 and v != 0:
                n += 1
                k += (u > 0) == (v > 0)
    return k, n


keeps = [("all points", lambda r: True)]
if below is not None:
    keeps.append((f"model J < {below:g}", lambda r: float(r["model_J"]) < below))
print("| pair | " + " | ".join(name for name, _ in keeps) + " |")
print("|---|" + "---:|" * len(keeps))
for (la, x), (lb, y) in itertools.combinations(runs.items(), 2):
    cells = [agreement(x, y, "model_fd_d", "model_fd_d", keep) for _, keep in keeps]
    print(f"| difference at {la} vs at {lb} | " + " | ".join(f"{100 * k / n:.1f} % ({k} of {n})" for k, n in cells) + " |")
for la, x in runs.items():
    cells = [agreement(x, x, "model_dJ_d", "model_fd_d", keep) for _, keep in keeps]
    print(f"| adjoint vs difference at {la} | " + " | ".join(f"{100 * k / n:.1f} % ({k} of {n})" for k, n in cells) + " |")
for lj, z in adjoints.items():
    for la, x in runs.items():
        cells = [agreement(z, x, "model_dJ_d", "model_fd_d", keep) for _, keep in keeps]
        print(f"| adjoint {lj} vs difference at {la} | " + " | ".join(f"{100 * k / n:.1f} % ({k} of {n})" for k, n in cells) + " |")
