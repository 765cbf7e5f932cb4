#!/usr/bin/env bash
# Ctrl-C and --resume through the CLI: `surfsup design` on a tiny random model is sent SIGINT while
# it optimises; it must exit 0 with every output written (summary status "stopped", message
# "interrupted"), and `--resume` must replay the recorded evaluations and continue.
#   interrupt_test.sh <surfsup> <tiny model.h5> <problem template.toml> <work dir>
set -euo pipefail
surfsup=$1 model=$2 template=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
# More water and steps than the C example, so an evaluation takes long enough to be interrupted,
# and no evaluation limit.
sed -e "s|^checkpoint = .*|checkpoint = \"$model\"|" -e 's|^steps = 4|steps = 30|' \
    -e 's|^min = \[0.4, 0.4, 0.3\]|min = [0.3, 0.3, 0.3]|' -e 's|^max = \[0.6, 0.6, 0.45\]|max = [0.7, 0.7, 0.6]|' \
    -e 's|^max_evaluations = 5|max_evaluations = 0|' -e "s|^\[output\]|[output]\ndir = \"$work/out\"|" \
    "$template" > "$work/problem.toml"
"$surfsup" design "$work/problem.toml" > "$work/run1.log" 2>&1 &
pid=$!
for _ in $(seq 1 200); do  # wait for two recorded evaluations (at most 20 s)
  if [[ -f "$work/out/history.csv" ]] && (( $(wc -l < "$work/out/history.csv") >= 3 )); then break; fi
  sleep 0.1
done
kill -INT "$pid"
wait "$pid" || { echo "interrupted run exited with $?"; cat "$work/run1.log"; exit 1; }
grep -q '"status": "stopped"' "$work/out/summary.json" || { echo "summary status is not stopped"; cat "$work/out/summary.json"; exit 1; }
grep -q '"message": "interrupted"' "$work/out/summary.json" || { echo "summary message is not interrupted"; exit 1; }
grep -q "continue with --resume" "$work/run1.log" || { echo "no resume hint"; cat "$work/run1.log"; exit 1; }
for f in final_design.toml final_design.stl history.h5 report.md; do
  [[ -f "$work/out/$f" ]] || { echo "missing $f after the interrupt"; exit 1; }
done
recorded=$(( $(wc -l < "$work/out/history.csv") - 1 ))
"$surfsup" design "$work/problem.toml" --resume --max-evaluations $(( recorded + 2 )) > "$work/run2.log" 2>&1
grep -q "\"replayed_evaluations\": $recorded" "$work/out/summary.json" || { echo "expected $recorded replayed evaluations"; cat "$work/out/summary.json"; exit 1; }
grep -q "\"evaluations\": $(( recorded + 2 ))" "$work/out/summary.json" || { echo "expected $(( recorded + 2 )) evaluations"; exit 1; }
echo "interrupted after $recorded evaluations, resumed to $(( recorded + 2 ))"
