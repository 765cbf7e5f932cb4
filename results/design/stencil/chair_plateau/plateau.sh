#!/bin/bash
# The chair's SPH value along each model's plateau: the same run stopped after N evaluations
# (the path is deterministic, so each is a prefix of the 30-evaluation run), v3.1 and the fine-tune.
cd /work/main
sed "s|^checkpoint = .*|checkpoint = \"results/models/experiments/surfsup-v3.1-stencil5-ft.ema.h5\"|" problems/chair.toml > problems/_plateau_ft.toml
cp problems/chair.toml problems/_plateau_v31.toml
run() { OMP_NUM_THREADS=1 build/surfsup design problems/_plateau_$1.toml --max-evaluations $2 -o /tmp/ft/plateau/$1_$2 2>&1 | grep "^chair:" | sed "s|^|$1 $2: |"; }
mkdir -p /tmp/ft/plateau
for n in 10 15 20 25; do run v31 $n & run ft $n; wait; done
rm -f problems/_plateau_ft.toml problems/_plateau_v31.toml
