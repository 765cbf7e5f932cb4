#!/usr/bin/env bash
# MPI (core/cluster.h) through the CLI, `mpirun -n 2` against one process, on tiny inputs:
#   generate   the same index.json (its statistics read every training trajectory)
#   train      the same parameters bit for bit (the printed fingerprint) for batches of 2 and 3,
#              the ranks checked equal after every step by train itself
#   sweep      the same sweep.csv and summary.json (every start run once, by one rank)
#   landscape  the same landscape.csv (but its wall times), the rank records merged and removed,
#              and --resume from a rank record
#   bad input on one rank: every rank stops, the error printed once, exit code not 0
#   a command that does not divide its work (mesh): refused, printed once
# Usage: mpi_test.sh SURFSUP MPIEXEC TINY_MODEL PROBLEM DATASET_RECIPE TRAINING_RECIPE WORK
set -euo pipefail
exe=$1 mpiexec=$2 model=$3 problem=$4 dataset=$5 training=$6 work=$7
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
mpi=("$mpiexec" -n 2 --oversubscribe)
rm -rf "$work"
mkdir -p "$work/one" "$work/two"
fail() { echo "FAIL: $*" >&2; exit 1; }

# generate
(cd "$work/one" && "$exe" generate --workers 1 "$dataset" > gen.log 2>&1) || fail "generate: $(cat "$work/one/gen.log")"
(cd "$work/two" && "${mpi[@]}" "$exe" generate --workers 1 "$dataset" > gen.log 2>&1) || fail "mpirun generate: $(cat "$work/two/gen.log")"
grep -q "6 scenes generated, 0 already there, 0 failed" "$work/two/gen.log" || fail "mpirun generate: $(cat "$work/two/gen.log")"
cmp "$work/one/data/tiny/index.json" "$work/two/data/tiny/index.json" || fail "generate: index.json differs"
echo "generate: same index.json"

# train: 3 steps, batch 2 (one sample per rank) and batch 3 (two on rank 0, one on rank 1)
for batch in 2 3; do
  sed "s/^batch_size = .*/batch_size = $batch/" "$training" > "$work/train_b$batch.toml"
  for d in one two; do
    run=("$exe")
    [[ $d == two ]] && run=("${mpi[@]}" "$exe")
    (cd "$work/$d" && rm -rf build && "${run[@]}" train "$work/train_b$batch.toml" --steps 3 > "train_b$batch.log" 2>&1) ||
      fail "train ($d, batch $batch): $(cat "$work/$d/train_b$batch.log")"
  done
  f1=$(grep -o "parameter fingerprint [0-9a-f]*" "$work/one/train_b$batch.log") || fail "no fingerprint: $(cat "$work/one/train_b$batch.log")"
  f2=$(grep -o "parameter fingerprint [0-9a-f]*" "$work/two/train_b$batch.log") || fail "no fingerprint: $(cat "$work/two/train_b$batch.log")"
  [[ $f1 == "$f2" ]] || fail "train batch $batch: one process $f1, two ranks $f2"
  [[ $(grep -c "parameter fingerprint" "$work/two/train_b$batch.log") == 1 ]] || fail "train: printed by more than one rank"
  echo "train batch $batch: $f1 on one process and on two ranks"
done

# sweep: 3 starts of the tiny problem
sed "s|unused-the-test-passes-the-model|$model|" "$problem" > "$work/sweep.toml"
printf '\n[sweep]\nmethod = "lhs"\nstarts = 3\nparallel = 1\n' >> "$work/sweep.toml"
"$exe" design "$work/sweep.toml" -o "$work/one/sweep" > "$work/one/sweep.log" 2>&1 || fail "sweep: $(cat "$work/one/sweep.log")"
"${mpi[@]}" "$exe" design "$work/sweep.toml" -o "$work/two/sweep" > "$work/two/sweep.log" 2>&1 || fail "mpirun sweep: $(cat "$work/two/sweep.log")"
for f in sweep.csv summary.json; do cmp "$work/one/sweep/$f" "$work/two/sweep/$f" || fail "sweep: $f differs"; done
for k in 0 1 2; do [[ -f $work/two/sweep/start_$k/history.h5 ]] || fail "sweep: start $k has no history"; done
[[ $(grep -c "3 starts; best start" "$work/two/sweep.log") == 1 ]] || fail "sweep: summary line not printed once"
echo "sweep: same sweep.csv and summary.json"

# landscape: 5 points
sed "s|unused-the-test-passes-the-model|$model|" "$problem" > "$work/problem.toml"
"$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:5 -o "$work/one/ls" > "$work/one/ls.log" 2>&1 || fail "landscape: $(cat "$work/one/ls.log")"
"${mpi[@]}" "$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:5 -o "$work/two/ls" > "$work/two/ls.log" 2>&1 ||
  fail "mpirun landscape: $(cat "$work/two/ls.log")"
# Every column but the two wall times (the last two).
strip_times() { sed -E 's/,[^,]*,[^,]*$//' "$1"; }
cmp <(strip_times "$work/one/ls/landscape.csv") <(strip_times "$work/two/ls/landscape.csv") || fail "landscape: landscape.csv differs"
grep -q "5 points (5 computed, 0 resumed)" "$work/two/ls.log" || fail "mpirun landscape: $(cat "$work/two/ls.log")"
ls "$work/two/ls"/landscape.rank*.h5 > /dev/null 2>&1 && fail "landscape: rank records left behind"
# A stopped MPI job leaves rank records: --resume (here on one process) takes their points.
mkdir -p "$work/resume"
cp "$work/one/ls/landscape.h5" "$work/resume/landscape.rank1.h5"
"$exe" landscape "$work/problem.toml" --grid r1=0.1:0.2:5 -o "$work/resume" --resume > "$work/resume.log" 2>&1 ||
  fail "landscape --resume from a rank record: $(cat "$work/resume.log")"
grep -q "5 points (0 computed, 5 resumed)" "$work/resume.log" || fail "landscape --resume from a rank record: $(cat "$work/resume.log")"
[[ -f $work/resume/landscape.h5 && ! -f $work/resume/landscape.rank1.h5 ]] || fail "landscape --resume: the rank record was not merged"
echo "landscape: same landscape.csv; a rank record resumed"

# bad input on rank 1 only (a problem file with an unknown key); rank 0 runs the good sweep
sed 's/^\[objective\]/[objective]\nno_such_key = 1/' "$work/sweep.toml" > "$work/bad.toml"
set +e
"${mpi[@]}" bash -c 'if [[ $OMPI_COMM_WORLD_RANK == 1 ]]; then exec "$0" design "$1" -o "$3"; else exec "$0" design "$2" -o "$3"; fi' \
  "$exe" "$work/bad.toml" "$work/sweep.toml" "$work/bad_run" > "$work/bad.log" 2>&1
rc=$?
set -e
[[ $rc != 0 ]] || fail "bad input on one rank: exit code 0"
n=$(grep -c "^error: .*no_such_key" "$work/bad.log" || true)
[[ $n == 1 ]] || fail "bad input on one rank: the error printed $n times: $(cat "$work/bad.log")"
echo "bad input on rank 1: every rank stopped (exit code $rc), the error printed once"

# a command that does not divide its work is refused under two ranks, once
set +e
"${mpi[@]}" "$exe" mesh problems/surfaces/funnel.toml -o "$work/m.ply" > "$work/mesh.log" 2>&1
rc=$?
set -e
[[ $rc != 0 && $(grep -c "^error: 'mesh' does not divide its work over MPI ranks" "$work/mesh.log") == 1 ]] ||
  fail "mesh under mpirun: exit code $rc: $(cat "$work/mesh.log")"
echo "mesh under two ranks: refused once"
