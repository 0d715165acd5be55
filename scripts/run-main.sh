#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds coreg and runs its main job on the paper cell that
# ships in datasets/paper-cell: analysis (Table 1), compensation (T_C, Eq. 5, Table 2), the
# corrected workpiece robot targets (Eq. 6), and the closed loop: the simulated cell measured
# again with the correction applied, and the report with every figure (out/paper-cell/report/);
# the estimators compared on the same pairs with outliers (out/paper-cell/compare.*);
# then the whole paper from the calibration sweeps on (out/paper-cell/calibrated/), and both
# robots kinematically calibrated from the paired grid (out/paper-cell/kinematic/).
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
"$coreg" simulate --overwrite --cell paper --plan "$data/plan.csv" --seed 472 \
  --compensation "$out/compensation.json" -o "$out/closed-loop"
"$coreg" report --compensation "$out/compensation.json" --plan "$data/plan.csv" -o "$out/report"
# Which estimator to trust: every method side by side on the same pairs with 5 % gross outliers
# over 5 seeds, errors against the simulator's ideal C and 5-fold held-out residuals.
"$coreg" compare "$data/tool.csv" "$data/workpiece.csv" --into "$data/tool_base.json" \
  --truth "$data/truth.json" --truth-key C_ideal_B_T --outliers 0.05 --seeds 5 \
  --csv "$out/compare.csv" --json "$out/compare.json" --chart "$out/compare.png"
# The whole paper end to end (sections 4.2 and 4.3): calibrate both robots' bases and reflectors
# from the shipped sweeps, Eq. 7, plan and measure again with the calibrated cell (the simulated
# robots stay the paper cell's), compensate and report.
cal="$out/calibrated"
mkdir -p "$cal"
for r in tool workpiece; do
  "$coreg" calibrate base --a1 "$data/sweeps/${r}_a1.csv" --a2 "$data/sweeps/${r}_a2.csv" \
    -o "$cal/${r}_base.json"
  "$coreg" calibrate reflector --sweep "$data/sweeps/${r}_a5.csv" -o "$cal/${r}_reflector.json"
done
"$coreg" calibrate pair --tool "$cal/tool_base.json" --workpiece "$cal/workpiece_base.json" \
  -o "$cal/B_T_T_B_W.json"
"$coreg" calibrate cell --cell paper --tool-base "$cal/tool_base.json" \
  --workpiece-base "$cal/workpiece_base.json" --tool-reflector "$cal/tool_reflector.json" \
  --workpiece-reflector "$cal/workpiece_reflector.json" -o "$cal/cell.json"
"$coreg" grid --cell "$cal/cell.json" -o "$cal/plan.csv"
"$coreg" simulate --overwrite --cell paper --plan-cell "$cal/cell.json" --plan "$cal/plan.csv" --seed 472 \
  -o "$cal/measured"
"$coreg" compensate --tool "$cal/measured/tool.csv" --workpiece "$cal/measured/workpiece.csv" \
  --tool-base "$cal/tool_base.json" --workpiece-base "$cal/workpiece_base.json" \
  --method icp --reject median:3 --json "$cal/compensation.json"
"$coreg" report --compensation "$cal/compensation.json" --plan "$cal/plan.csv" -o "$cal/report"
# Beyond the paper's rigid T_C (section 2.4): both robots' kinematics calibrated from the same
# paired grid, the relative error they leave beside the rigid T_C's (held-out), and the closed
# loop: the simulated robots driven by the calibrated models along the corrected plan.
kin="$out/kinematic"
mkdir -p "$kin"
"$coreg" calibrate cooperative --cell paper --plan "$data/plan.csv" --tool "$data/tool.csv" \
  --workpiece "$data/workpiece.csv" --json "$kin/cooperative.json" \
  --corrected-plan "$kin/plan.csv" -o "$kin/cell.json"
"$coreg" simulate --overwrite --cell paper --plan-cell "$kin/cell.json" --plan "$kin/plan.csv" --seed 472 \
  -o "$kin/closed-loop"
