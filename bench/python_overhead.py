"""Calling overhead of surfsup.Problem.evaluate from Python (issue "Embedding in CAD workflows").

Evaluates problems/funnel.toml (the shipped model, 75 steps, with the adjoint gradient) N times
from Python and compares the wall time Python sees with the time spent inside C++
(Problem.last_evaluation_seconds, measured around the evaluator call): the difference is the cost
of the call itself (argument conversion to Eigen, the GIL release and re-acquire, the result back
to NumPy). Writes results/bench/python.md. Run from the repository root after scripts/setup:
    PYTHONPATH=build/python OMP_NUM_THREADS=1 python3 bench/python_overhead.py [N]
"""
import os
import platform
import statistics
import sys
import time

import surfsup

n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
p = surfsup.Problem("problems/funnel.toml")
theta = p.design
p.evaluate(theta)  # warm: workspaces sized
outside, inside = [], []
for _ in range(n):
    t0 = time.perf_counter()
    p.evaluate(theta)
    outside.append(time.perf_counter() - t0)
    inside.append(p.last_evaluation_seconds)
over = [o - i for o, i in zip(outside, inside)]
# The same call on a bare setter: conversion and validation without a rollout.
t0 = time.perf_counter()
for _ in range(1000):
    p.design = theta
setter = (time.perf_counter() - t0) / 1000

med_out, med_in, med_over = statistics.median(outside), statistics.median(inside), statistics.median(over)
text = f"""# Python calling overhead

Command: `PYTHONPATH=build/python OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')} python3 bench/python_overhead.py {n}`
({time.strftime('%Y-%m-%d', time.gmtime())}, {platform.python_implementation()} {platform.python_version()}, surfsup {surfsup.__version__}).

`Problem.evaluate` on problems/funnel.toml (shipped model, 75 steps, J and the adjoint gradient),
{n} calls after a warm-up; medians:

| | seconds |
|---|---:|
| wall time seen by Python | {med_out:.6f} |
| inside C++ (the evaluator call) | {med_in:.6f} |
| overhead of the call | {med_over:.2e} |
| overhead / rollout | {100 * med_over / med_in:.4f} % |
| `Problem.design = theta` (conversion + validation, no rollout), per call | {setter:.2e} |

Target (issue 27): overhead below 1 % of a rollout's time.
"""
with open("results/bench/python.md", "w") as f:
    f.write(text)
print(text)
