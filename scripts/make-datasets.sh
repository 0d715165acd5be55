#!/usr/bin/env bash
# Writes datasets/paper-cell with coreg's own commands: the plan of the paper cell (Figure 4),
# both robots' KRL programs, and the simulated tracker measurements and calibration sweeps
# (seed 472). A test runs the same commands (tests/test_cell_cli.cpp,
# TheShippedCellIsWhatTheCommandsWrite) and compares bytes.
# Usage: scripts/make-datasets.sh [OUT_DIR]   (default: datasets/paper-cell; needs a build)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/datasets/paper-cell}
coreg=${COREG:-${COREG_BUILD_DIR:-$root/build}/tools/coreg}
[[ -x $coreg ]] || { echo "make-datasets.sh: no coreg at $coreg (run scripts/build.sh)" >&2; exit 2; }
mkdir -p "$out"
cd "$out"  # relative paths, so that the files name only plan.csv
"$coreg" grid --cell paper -o plan.csv
"$coreg" program --plan plan.csv --robot tool --format krl -o programs
"$coreg" program --plan plan.csv --robot workpiece --format krl -o programs
"$coreg" simulate --cell paper --plan plan.csv --seed 472 --sweeps --overwrite -o .
