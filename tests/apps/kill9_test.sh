#!/usr/bin/env bash
# kill -9 anywhere (issue "Reliability pass"): each command is killed with SIGKILL at random
# moments within its own run time and resumed, again and again; every time a run gets to its end
# its result must equal an uninterrupted run's, and every file it left must be readable (files are
# written to a temporary name and renamed). A chain that completes starts again afresh, until
# KILLS kills have landed inside running commands.
#   generate   index.json equal (its statistics read every trajectory; a half-written trajectory
#              would fail to read)
#   train      the final parameter fingerprint equal (resumed from the last checkpoint on)
#   design     summary.json's final design, J and evaluation count, and history.csv without its
#              time columns, equal (no evaluation lost or done twice)
#   landscape  landscape.csv without its time columns equal
#   sweep      sweep.csv equal
# Usage: kill9_test.sh SURFSUP TINY_MODEL PROBLEM DATASET_RECIPE TRAINING_RECIPE WORK [KILLS]
set -euo pipefail
exe=$1 model=$2 problem=$3 dataset=$4 training=$5 work=$6 kills=${7:-20}
export OMP_NUM_THREADS=1
rm -rf "$work"
mkdir -p "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
RANDOM=12345  # reproducible kill times
now_ms() { date +%s%3N; }

# chain NAME DIR T_MS RESUME_FLAG RESUME_IF CHECK RESET -- COMMAND...
# Runs COMMAND in DIR, adding RESUME_FLAG when the file RESUME_IF exists (relative to DIR), kills
# it after a random delay in [0, T_MS) ms, and repeats; CHECK runs whenever a run completes, then
# RESET clears DIR's outputs. Stops after $kills kills and a final run to the end.
chain() {
  local name=$1 dir=$2 t_ms=$3 flag=$4 resume_if=$5 check=$6 reset=$7
  shift 8
  local landed=0 completed=0
  while true; do
    local extra=()
    [[ -n $flag && -e $dir/$resume_if ]] && extra=("$flag")
    if ((landed >= kills)); then
      (cd "$dir" && "$@" "${extra[@]}" > "$work/$name.last.log" 2>&1) || fail "$name after $landed kills: $(cat "$work/$name.last.log")"
      $check
      completed=$((completed + 1))
      break
    fi
    (cd "$dir" && exec "$@" "${extra[@]}" > "$work/$name.run.log" 2>&1) &
    local pid=$!
    local r=$((RANDOM % t_ms))
    sleep "$(printf '%d.%03d' $((r / 1000)) $((r % 1000)))"
    if kill -9 "$pid" 2> /dev/null; then
      wait "$pid" 2> /dev/null || true
      landed=$((landed + 1))
    else
      wait "$pid" || fail "$name exited with an error: $(cat "$work/$name.run.log")"
      cp "$work/$name.run.log" "$work/$name.last.log"
      $check
      completed=$((completed + 1))
      $reset
    fi
  done
  echo "$name: $landed kills inside running commands; $completed completed runs, each equal to the uninterrupted one"
}
elapsed_ms() { local t0; t0=$(now_ms); "$@" > /dev/null 2>&1 || fail "$*"; echo $(($(now_ms) - t0 + 1)); }
strip_times() { sed -E 's/,[^,]*,[^,]*$//' "$1"; }

# generate (resumes by itself: scenes already written are skipped)
mkdir -p "$work/g0" "$work/g1"
T=$(cd "$work/g0" && elapsed_ms "$exe" generate --workers 1 "$dataset")
check_generate() { cmp -s "$work/g0/data/tiny/index.json" "$work/g1/data/tiny/index.json" || fail "generate: index.json differs"; }
reset_generate() { rm -rf "$work/g1/data"; }
chain generate "$work/g1" "$T" "" "" check_generate reset_generate -- "$exe" generate --workers 1 "$dataset"

# train (the tiny recipe: 300 steps, a checkpoint every 100)
mkdir -p "$work/t0" "$work/t1"
cp -r "$work/g0/data" "$work/t0/"
cp -r "$work/g0/data" "$work/t1/"
T=$(cd "$work/t0" && elapsed_ms "$exe" train "$training")
f0=$(cd "$work/t0" && "$exe" train "$training" --resume 2>&1 | grep -o "parameter fingerprint [0-9a-f]*")
check_train() {
  local f1
  f1=$(grep -o "parameter fingerprint [0-9a-f]*" "$work/train.last.log") || fail "train: no fingerprint: $(cat "$work/train.last.log")"
  [[ $f0 == "$f1" ]] || fail "train: $f0 uninterrupted, $f1 after kills"
}
reset_train() { rm -rf "$work/t1/build"; }
chain train "$work/t1" "$T" --resume build/tmp/tiny-model.h5 check_train reset_train -- "$exe" train "$training"
echo "train: $f0 in every completed run"

# design on the tiny problem (20 evaluations)
sed "s|unused-the-test-passes-the-model|$model|; s/^max_evaluations = .*/max_evaluations = 20/" "$problem" > "$work/problem.toml"
T=$(elapsed_ms "$exe" design "$work/problem.toml" -o "$work/d0")
cut_times() { /usr/bin/python3 -c "
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, h in enumerate(rows[0]) if h not in ('seconds', 'elapsed', 'replayed')]
for r in rows: print(','.join(r[i] for i in keep))" "$1"; }
check_design() {
  /usr/bin/python3 - "$work/d0/summary.json" "$work/d1/summary.json" << 'PY' || fail "design: the final design differs"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert a["final"] == b["final"], (a["final"], b["final"])
assert a["evaluations"] == b["evaluations"], (a["evaluations"], b["evaluations"])
PY
  cmp -s <(cut_times "$work/d0/history.csv") <(cut_times "$work/d1/history.csv") || fail "design: history.csv differs"
}
reset_design() { rm -rf "$work/d1"; }
mkdir -p "$work/d1"
chain design "$work" "$T" --resume d1/history.h5 check_design reset_design -- "$exe" design "$work/problem.toml" -o "$work/d1"

# landscape: 6 points
T=$(elapsed_ms "$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:6 -o "$work/l0")
check_landscape() {
  cmp -s <(strip_times "$work/l0/landscape.csv") <(strip_times "$work/l1/landscape.csv") || fail "landscape: landscape.csv differs"
}
reset_landscape() { rm -rf "$work/l1"; }
chain landscape "$work" "$T" --resume l1/landscape.h5 check_landscape reset_landscape -- \
  "$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:6 -o "$work/l1"

# sweep: 3 starts (each start resumes from its own history)
sed "s|unused-the-test-passes-the-model|$model|; s/^max_evaluations = .*/max_evaluations = 10/" "$problem" > "$work/sweep.toml"
printf '\n[sweep]\nmethod = "lhs"\nstarts = 3\nparallel = 1\n' >> "$work/sweep.toml"
T=$(elapsed_ms "$exe" design "$work/sweep.toml" -o "$work/s0")
check_sweep() { cmp -s "$work/s0/sweep.csv" "$work/s1/sweep.csv" || fail "sweep: sweep.csv differs"; }
reset_sweep() { rm -rf "$work/s1"; }
chain sweep "$work" "$T" --resume s1 check_sweep reset_sweep -- "$exe" design "$work/sweep.toml" -o "$work/s1"
