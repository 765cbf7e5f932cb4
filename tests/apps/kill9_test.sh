#!/usr/bin/env bash
# kill -9 anywhere (issue "Reliability pass"): each command is killed with SIGKILL at random
# moments and resumed until it completes; its result must equal an uninterrupted run's, and every
# file it left must be readable (files are written to a temporary name and renamed).
#   generate   index.json equal (its statistics read every trajectory; a half-written trajectory
#              would fail to read)
#   train      the final parameter fingerprint equal (resumed from the last checkpoint on)
#   design     summary.json's final design and J, and history.csv without its time columns, equal
#              (no evaluation lost or done twice)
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

# Runs "$@" (in the current folder) with SIGKILL after a random delay (0-T ms), $kills times,
# then once to the end. An attempt gets the flag in RESUME when the file RESUME_IF exists (the
# record a resume reads; without RESUME_IF, every attempt after the first).
resume_flag() {
  local n=$1
  extra=()
  [[ -z ${RESUME:-} ]] && return 0
  if [[ -n ${RESUME_IF:-} ]]; then
    [[ -e $RESUME_IF ]] && extra=("$RESUME")
  elif ((n > 0)); then
    extra=("$RESUME")
  fi
  return 0
}
killed_runs() {
  local t_ms=$1
  shift
  local n=0
  while ((n < kills)); do
    resume_flag "$n"
    "$@" "${extra[@]}" > /dev/null 2>&1 &
    local pid=$!
    sleep "$(printf '0.%03d' $((RANDOM % t_ms)))"
    if kill -9 "$pid" 2> /dev/null; then
      wait "$pid" 2> /dev/null || true
    else
      wait "$pid" || fail "$* exited with an error before it was killed"
      n=$kills  # finished before the kill
      return 0
    fi
    n=$((n + 1))
  done
  resume_flag "$n"
  "$@" "${extra[@]}" > "$work/last.log" 2>&1 || fail "$* after $kills kills: $(cat "$work/last.log")"
}
strip_times() { sed -E 's/,[^,]*,[^,]*$//' "$1"; }

# generate (resumes by itself: existing scenes are skipped)
mkdir -p "$work/g0" "$work/g1"
(cd "$work/g0" && "$exe" generate --workers 1 "$dataset" > /dev/null 2>&1) || fail "generate"
(cd "$work/g1" && RESUME= killed_runs 999 "$exe" generate --workers 1 "$dataset")
cmp "$work/g0/data/tiny/index.json" "$work/g1/data/tiny/index.json" || fail "generate: index.json differs after kills"
echo "generate: $kills kills, the same index.json"

# train (the tiny recipe: 300 steps, a checkpoint every 100)
mkdir -p "$work/t0" "$work/t1"
cp -r "$work/g0/data" "$work/t0/"
cp -r "$work/g0/data" "$work/t1/"
(cd "$work/t0" && "$exe" train "$training" > train.log 2>&1) || fail "train: $(cat "$work/t0/train.log")"
(cd "$work/t1" && RESUME=--resume RESUME_IF=build/tmp/tiny-model.h5 killed_runs 999 "$exe" train "$training")
f0=$(grep -o "parameter fingerprint [0-9a-f]*" "$work/t0/train.log")
f1=$(grep -o "parameter fingerprint [0-9a-f]*" "$work/last.log" || true)
[[ -z $f1 ]] && f1=$(cd "$work/t1" && "$exe" train "$training" --resume 2>&1 | grep -o "parameter fingerprint [0-9a-f]*")
[[ $f0 == "$f1" ]] || fail "train: $f0 uninterrupted, $f1 after kills"
echo "train: $kills kills, $f0 as uninterrupted"

# design, landscape and sweep on the tiny problem (20 evaluations)
sed "s|unused-the-test-passes-the-model|$model|; s/^max_evaluations = .*/max_evaluations = 20/" "$problem" > "$work/problem.toml"
"$exe" design "$work/problem.toml" -o "$work/d0" > /dev/null 2>&1 || fail "design"
RESUME=--resume RESUME_IF=$work/d1/history.h5 killed_runs 600 "$exe" design "$work/problem.toml" -o "$work/d1"
/usr/bin/python3 - "$work/d0/summary.json" "$work/d1/summary.json" << 'PY' || fail "design: the final design differs after kills"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert a["final"] == b["final"], (a["final"], b["final"])
assert a["evaluations"] == b["evaluations"], (a["evaluations"], b["evaluations"])
PY
# history.csv: every column but the per-evaluation time columns
cut_times() { /usr/bin/python3 -c "
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, h in enumerate(rows[0]) if h not in ('seconds', 'elapsed', 'replayed')]
for r in rows: print(','.join(r[i] for i in keep))" "$1"; }
cmp <(cut_times "$work/d0/history.csv") <(cut_times "$work/d1/history.csv") || fail "design: history.csv differs after kills"
echo "design: $kills kills, the same final design and history"

"$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:6 -o "$work/l0" > /dev/null 2>&1 || fail "landscape"
mkdir -p "$work/l1"
# The first attempt has no record to resume; later ones resume if a record exists.
n=0
while ((n < kills)); do
  extra=()
  [[ -f $work/l1/landscape.h5 ]] && extra=(--resume)
  "$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:6 -o "$work/l1" "${extra[@]}" > /dev/null 2>&1 &
  pid=$!
  sleep "$(printf '0.%03d' $((RANDOM % 300)))"
  kill -9 "$pid" 2> /dev/null || true
  wait "$pid" 2> /dev/null || true
  n=$((n + 1))
done
extra=()
[[ -f $work/l1/landscape.h5 ]] && extra=(--resume)
"$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:6 -o "$work/l1" "${extra[@]}" > "$work/l1.log" 2>&1 || fail "landscape: $(cat "$work/l1.log")"
cmp <(strip_times "$work/l0/landscape.csv") <(strip_times "$work/l1/landscape.csv") || fail "landscape: landscape.csv differs after kills"
echo "landscape: $kills kills, the same landscape.csv"

printf '\n[sweep]\nmethod = "lhs"\nstarts = 3\nparallel = 1\n' >> "$work/problem.toml"
"$exe" design "$work/problem.toml" -o "$work/s0" > /dev/null 2>&1 || fail "sweep"
RESUME=--resume killed_runs 900 "$exe" design "$work/problem.toml" -o "$work/s1"
cmp "$work/s0/sweep.csv" "$work/s1/sweep.csv" || fail "sweep: sweep.csv differs after kills"
echo "sweep: $kills kills, the same sweep.csv"
