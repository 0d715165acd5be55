#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds coreg and runs its main job on the paper cell that
# ships in datasets/paper-cell: analysis (Table 1), compensation (T_C, Eq. 5, Table 2), the
# corrected workpiece robot targets (Eq. 6), and the closed loop: the simulated cell measured
# again with the correction applied, and the report with every figure (out/paper-cell/report/).
# Results go to out/paper-cell/ (or the folder given).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/paper-cell}
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" -DCOREG_BUILD_TESTS=OFF
coreg="${COREG_BUILD_DIR:-$root/build}/tools/coreg"
data="$root/datasets/paper-cell"
mkdir -p "$out"
set -x
"$coreg" analyze --tool "$data/tool.csv" --workpiece "$data/workpiece.csv" \
  --tool-base "$data/tool_base.json" --json "$out/analysis.json" --per-point "$out/analysis_per_point.csv"
"$coreg" compensate --tool "$data/tool.csv" --workpiece "$data/workpiece.csv" \
  --tool-base "$data/tool_base.json" --workpiece-base "$data/workpiece_base.json" \
  --method icp --reject median:3 --json "$out/compensation.json" --per-point "$out/compensation_per_point.csv"
"$coreg" apply --compensation "$out/compensation.json" --poses "$data/targets.csv" \
  -o "$out/workpiece_targets.csv"
"$coreg" simulate --cell paper --plan "$data/plan.csv" --seed 472 \
  --compensation "$out/compensation.json" -o "$out/closed-loop"
"$coreg" report --compensation "$out/compensation.json" --plan "$data/plan.csv" -o "$out/report"
