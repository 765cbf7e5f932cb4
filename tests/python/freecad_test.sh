#!/usr/bin/env bash
# examples/freecad/optimize_funnel.py under headless FreeCAD, against the CLI on the problem the
# example built from the document: the optimised document's radii equal the CLI's final design,
# and the STEP file reads back as one valid solid. 3 evaluations each (the same for both).
# Usage: freecad_test.sh FREECADCMD SURFSUP MODULE_DIR WORK   (from the repository root)
set -euo pipefail
freecadcmd=$1 exe=$2 module_dir=$3 work=$4
rm -rf "$work"
mkdir -p "$work"
export OMP_NUM_THREADS=1
SURFSUP_PYTHONPATH=$module_dir SURFSUP_OUT=$work/freecad SURFSUP_MAX_EVALUATIONS=3 \
  "$freecadcmd" examples/freecad/optimize_funnel.py > "$work/freecad.log" 2>&1 || { cat "$work/freecad.log"; exit 1; }
grep -q "STEP one valid solid" "$work/freecad.log" || { cat "$work/freecad.log"; exit 1; }
"$exe" design "$work/freecad/problem.toml" -o "$work/cli" --max-evaluations 3 > "$work/cli.log" 2>&1 || { cat "$work/cli.log"; exit 1; }
/usr/bin/python3 - "$work/freecad/result.json" "$work/cli/summary.json" <<'PY'
import json, sys
fc, cli = (json.load(open(p)) for p in sys.argv[1:3])
final_cli = cli["theta_final"] if "theta_final" in cli else cli["final"]["theta"]
names = ["r1", "r2"]
got = [fc["final_m"][n] for n in names]
print("FreeCAD document:", got, "CLI:", final_cli)
assert got == list(final_cli), (got, final_cli)
# The document's radii (mm, read back from its solids) are the design's to rounding.
for n, v in zip(names, got):
    assert abs(fc["final_mm"][n] - 1000 * v) < 1e-6, (n, fc["final_mm"][n], v)
assert fc["step_valid_single_solid"], "the STEP file is not one valid solid"
print("same design; STEP one valid solid")
PY
