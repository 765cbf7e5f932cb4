#!/usr/bin/env bash
# MPI scaling on this machine (issue "Beyond one machine"): 1 process against `mpirun -n 2`, one
# OpenMP thread per rank, for `generate`, `train` and a design sweep; writes results/bench/mpi.md.
# Run from the repository root after scripts/setup, with nothing else running (pause long jobs
# with kill -STOP):
#   bash bench/mpi_scaling.sh [SCENES_PER_SPLIT] [TRAIN_STEPS]
# Inputs: problems/datasets/primshapes.toml (the first SCENES_PER_SPLIT scenes of each split, into
# a scratch folder), problems/training/surfsup-v2.toml on data/primshapes (needs that dataset;
# TRAIN_STEPS steps, checkpoint in the scratch folder), problems/funnel_sweep.toml with 4 starts of
# 3 evaluations each, no SPH check.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
exe=$root/build/surfsup
scenes=${1:-3}
steps=${2:-300}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
export OMP_NUM_THREADS=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpi=(mpirun -n 2 --oversubscribe --bind-to none)
seconds() { local t0 t1; t0=$(date +%s.%N); "$@" > "$scratch/last.log" 2>&1 || { cat "$scratch/last.log" >&2; exit 1; }; t1=$(date +%s.%N); echo "$t1 - $t0" | bc -l; }
fmt() { printf '%.2f' "$1"; }

# generate: 3 x SCENES_PER_SPLIT scenes
mkdir -p "$scratch/g1" "$scratch/g2"
g1=$(cd "$scratch/g1" && seconds "$exe" generate --workers 1 --first "$scenes" "$root/problems/datasets/primshapes.toml")
g2=$(cd "$scratch/g2" && seconds "${mpi[@]}" "$exe" generate --workers 1 --first "$scenes" "$root/problems/datasets/primshapes.toml")
cmp "$scratch/g1/data/primshapes/index.json" "$scratch/g2/data/primshapes/index.json"
n_gen=$((3 * scenes))

# train: TRAIN_STEPS steps of the v2 SURFSUP recipe (batch 2: one sample per rank)
sed "s|^checkpoint = .*|checkpoint = \"$scratch/t.h5\"|" problems/training/surfsup-v2.toml > "$scratch/train.toml"
rm -f "$scratch/t.h5" "$scratch/t.png"
"$exe" train "$scratch/train.toml" --steps "$steps" > "$scratch/t1.log" 2>&1
rm -f "$scratch/t.h5" "$scratch/t.png"
"${mpi[@]}" "$exe" train "$scratch/train.toml" --steps "$steps" > "$scratch/t2.log" 2>&1
rate() { grep -o "training: $steps/$steps ([0-9.]*%), [0-9.]*/s" "$1" | tail -1 | sed 's|.*, ||; s|/s||'; }
rm -f "$scratch/t.h5" "$scratch/t.png"
OMP_NUM_THREADS=2 "$exe" train "$scratch/train.toml" --steps "$steps" > "$scratch/t1b.log" 2>&1
r1=$(rate "$scratch/t1.log")
r1b=$(rate "$scratch/t1b.log")
r2=$(rate "$scratch/t2.log")
f1=$(grep -o "parameter fingerprint [0-9a-f]*" "$scratch/t1.log")
f2=$(grep -o "parameter fingerprint [0-9a-f]*" "$scratch/t2.log")
[[ $f1 == "$f2" ]]
comm=$(grep "^MPI: " "$scratch/t2.log")

# sweep: 4 starts, 3 evaluations each, one at a time per process
# (the SPH check of the best start is left out: rank 0 alone runs it, whatever the ranks)
sed 's/^starts = .*/starts = 4/; s/^parallel = .*/parallel = 1/' problems/funnel_sweep.toml > "$scratch/sweep.toml"
printf '\n[output]\nverify_sph = false\npng = false\nvtk = false\n' >> "$scratch/sweep.toml"
s1=$(seconds "$exe" design "$scratch/sweep.toml" --max-evaluations 3 -o "$scratch/s1")
s2=$(seconds "${mpi[@]}" "$exe" design "$scratch/sweep.toml" --max-evaluations 3 -o "$scratch/s2")
cmp "$scratch/s1/sweep.csv" "$scratch/s2/sweep.csv"

eff() { echo "$1 / (2 * $2)" | bc -l; }
{
  echo "# MPI scaling: one process against two ranks"
  echo
  echo "Command: \`bash bench/mpi_scaling.sh $scenes $steps\` ($(date -u +%Y-%m-%d), $(nproc --all) cores, $(mpirun --version | head -1)),"
  echo "one OpenMP thread per rank, nothing else running. Speed-up = time on 1 / time on 2 ranks; parallel"
  echo "efficiency = speed-up / 2. Each pair's outputs were checked equal (index.json, the parameter"
  echo "fingerprint, sweep.csv) in the same run."
  echo
  echo "| work | 1 process | 2 ranks | speed-up | efficiency |"
  echo "|---|---:|---:|---:|---:|"
  echo "| generate: $n_gen primshapes scenes | $(fmt "$g1") s | $(fmt "$g2") s | $(fmt "$(echo "$g1 / $g2" | bc -l)") | $(fmt "$(eff "$g1" "$g2")") |"
  echo "| train: surfsup-v2 recipe, batch 2, $steps steps | $r1 steps/s | $r2 steps/s | $(fmt "$(echo "$r2 / $r1" | bc -l)") | $(fmt "$(echo "$r2 / (2 * $r1)" | bc -l)") |"
  echo "| train, for reference: 1 process with 2 OpenMP threads (one sample each) | $r1 steps/s | $r1b steps/s | $(fmt "$(echo "$r1b / $r1" | bc -l)") | $(fmt "$(echo "$r1b / (2 * $r1)" | bc -l)") |"
  echo "| sweep: funnel_sweep, 4 starts x 3 evaluations | $(fmt "$s1") s | $(fmt "$s2") s | $(fmt "$(echo "$s1 / $s2" | bc -l)") | $(fmt "$(eff "$s1" "$s2")") |"
  echo
  echo "Training, two ranks: $comm"
  echo
  echo "Same parameters on both: $f1."
} > results/bench/mpi.md
cat results/bench/mpi.md
