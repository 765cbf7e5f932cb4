#!/bin/bash
# The funnel's start gradient check by horizon T and contact restitution e
# (results/design/funnel_gradient_horizons.md, "The restitution of the contact bound"). Needs the
# checkpoints /tmp/v3e<e>.h5, made from the v3 model with scripts/analysis/set_contact_step.cpp:
#   for e in 1 0.5 0.25 0.1 0; do /tmp/set_contact_step results/models/experiments/surfsup-v3-passive.ema.h5 /tmp/v3e$e.h5 passive $e; done
# Run from the repository root: scripts/analysis/gradient_check_by_restitution.sh   (ES="0 1" TS="200" to pick)
set -e
for T in ${TS:-100 150 200}; do for e in ${ES:-1 0.5 0.25 0.1 0}; do
  d=/tmp/gh/T${T}_e$e; mkdir -p $d
  sed -e "s/^steps = 200/steps = $T/" -e "s#results/models/experiments/surfsup-v3-passive.ema.h5#/tmp/v3e$e.h5#" \
    results/design/funnel_v3_200steps_landed_late/problem.toml > $d/problem.toml
  OMP_NUM_THREADS=1 build/surfsup design $d/problem.toml --max-evaluations 1 -o $d/out > $d/log 2>&1
  echo "T=$T e=$e: $(tr -d '\n ' < $d/out/gradient_check.json)"
done; done
