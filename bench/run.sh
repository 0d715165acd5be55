#!/usr/bin/env bash
# coreg against its peers, in one run on this machine, each line with both times, their ratio
# and how far the results differ:
#  1. registration: coreg's ICP against stock PCL (same process) and Open3D (python3-open3d,
#     when installed) on the bunny pair with PCL's own test parameters and on the Kinect frame
#     pair (about 271,500 points each, 30 iterations, 0.05 m, point to point), and the
#     `coreg register` command end to end on the Kinect pair against small_gicp's registration
#     (headers in ../shared/third_party/small_gicp; skipped where missing); point-to-plane and
#     GICP against ICP on clouds with 100,000 copies of one point;
#  2. paired estimation on 1e6 pairs: coreg's kabsch against PCL's SVD estimator, Eigen::umeyama
#     and the memory-bound limit; reading 1e6 points of text against PCL's ASCII PCD reader;
#  3. `coreg compensate` end to end on 1e6 pairs from CSV against a numpy script, peak memory;
#  4. global registration (no initial guess) on issue 28's 20 crop trials of the Kinect frame:
#     coreg's global against Open3D's FPFH + RANSAC + ICP (bench/open3d_global.py), success
#     rates (within 0.5 deg and 10 mm) and times, reading included.
# Builds the bench into build/ (or $COREG_BUILD_DIR) first. Needs ../shared/datasets/pcl.
# COREG_BENCH_PAIRS (1000000) sets the size of parts 2 and 3.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${COREG_BUILD_DIR:-$root/build}
data=${COREG_PCL_DATA:-$root/../shared/datasets/pcl}
if [ ! -d "$data" ]; then
  echo "bench/run.sh: $data is missing (../shared/datasets/pcl); nothing to measure" >&2
  exit 2
fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOREG_BUILD_TESTS=ON >/dev/null
cmake --build "$build" --target register_vs_pcl paired_and_text global_vs_open3d coreg >/dev/null
cmake --build "$build" --target small_gicp_icp >/dev/null 2>&1 || true  # where small_gicp is
scratch=$(mktemp -d "${TMPDIR:-/tmp}/coreg-bench.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
pairs=${COREG_BENCH_PAIRS:-1000000}
py=${COREG_PYTHON:-/usr/bin/python3}  # Debian's, where apt-get puts python3-open3d
have_open3d=0
"$py" -c "import open3d, numpy" 2>/dev/null && have_open3d=1
echo "# $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
pair() {  # SOURCE TARGET ITERATIONS MCD EPS REPEATS
  local out
  out=$("$build/bench/register_vs_pcl" "$@")
  grep -v '^T coreg' <<<"$out"
  if [ "$have_open3d" = 1 ]; then
    local o3d
    o3d=$("$py" "$root/bench/open3d_icp.py" "$1" "$2" "$3" "$4" "$(( $6 < 3 ? $6 : 3 ))")
    echo "  $(head -1 <<<"$o3d")"
    "$py" - "$(grep '^T coreg' <<<"$out" | cut -d' ' -f3-)" "$(grep '^T ' <<<"$o3d" | cut -d' ' -f2-)" <<'PY'
import sys, numpy as np
a = np.array(sys.argv[1].split(), float).reshape(4, 4)
b = np.array(sys.argv[2].split(), float).reshape(4, 4)
d = a[:3, :3] @ b[:3, :3].T
ang = np.arctan2(0.5 * np.linalg.norm([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]),
                 0.5 * (np.trace(d) - 1))
print(f"  coreg vs open3d : rotation {ang:.3g} rad, translation {np.linalg.norm(a[:3, 3] - b[:3, 3]):.3g} m")
PY
  fi
}
pair "$data/bun0.pcd" "$data/bun4.pcd" 50 0.05 1e-8 101
k1=$data/kinect_frame_20121214T142255.814212.pcd
k2=$data/kinect_frame_20121214T142256.068683.pcd
pair "$k1" "$k2" 30 0.05 1e-8 3
[ "$have_open3d" = 1 ] || echo "(Open3D left out: apt-get install -y python3-open3d python3-numpy)"
# The command a user runs, end to end (start-up, reading, registration, output), against
# small_gicp's registration alone (its tree and 30 Gauss-Newton steps) on the same pair.
t0=$(date +%s.%N)
"$build/tools/coreg" register "$k1" "$k2" --method icp --max-iterations 30 \
  --max-correspondence-distance 0.05 --translation-epsilon 1e-4 --json "$scratch/kinect.json" \
  --matrix "$scratch/kinect.txt" >/dev/null 2>&1
t1=$(date +%s.%N)
sg=""
if [ -x "$build/bench/small_gicp_icp" ]; then
  sg=$("$build/bench/small_gicp_icp" "$k1" "$k2" 30 0.05 "$(nproc)" 3)
else
  echo "(small_gicp left out: ../shared/third_party/small_gicp or OpenMP is missing)"
fi
"$py" - "$scratch/kinect.json" "$t0" "$t1" "$scratch/kinect.txt" "$sg" <<'PY'
import json, sys
import numpy as np
j = json.load(open(sys.argv[1]))
wall = float(sys.argv[3]) - float(sys.argv[2])
print(f"  coreg register --method icp, the command end to end: {wall:.2f} s "
      f"({j['termination']} after {j['iterations']} iterations, registration {j['runtime_s']:.2f} s)")
if sys.argv[5]:
    line, T = sys.argv[5].splitlines()[0], sys.argv[5].splitlines()[1]
    sg = float(line.split()[1])
    a = np.loadtxt(sys.argv[4])
    b = np.array(T.split()[1:], float).reshape(4, 4)
    d = a[:3, :3] @ b[:3, :3].T
    ang = np.arctan2(0.5 * np.linalg.norm([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]),
                     0.5 * (np.trace(d) - 1))
    print(f"  {line}")
    print(f"  coreg's command / small_gicp's registration: {wall / sg:.2f} "
          f"(coreg's registration alone {j['runtime_s'] / sg:.2f}); "
          f"rotation {ang:.2g} rad, translation {np.linalg.norm(a[:3, 3] - b[:3, 3]):.2g} m")
PY
# Clouds with many copies of one point (an organised scan's invalid depth): 5,000 source points
# of a surface against 20,000 of it plus 100,000 copies of one point, each method's whole command.
"$py" - "$scratch" <<'PY'
import numpy as np, sys
rng = np.random.default_rng(5)
def surf(n):
    x, y = rng.uniform(0, 200, n), rng.uniform(0, 200, n)
    return np.column_stack([x, y, 500 + 10 * np.sin(x / 30) * np.cos(y / 40)])
t = np.vstack([surf(20000), np.zeros((100000, 3))])
s = surf(5000)
a = np.deg2rad(2.0)
R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
s = (s - s.mean(0)) @ R.T + s.mean(0) + [1.5, -1.0, 0.5]
np.savetxt(sys.argv[1] + "/dup_source.xyz", s, fmt="%.5f")
np.savetxt(sys.argv[1] + "/dup_target.xyz", t, fmt="%.5f")
PY
declare -A dup
for m in icp point-to-plane gicp; do
  t0=$(date +%s.%N)
  "$build/tools/coreg" register "$scratch/dup_source.xyz" "$scratch/dup_target.xyz" --method "$m" \
    --json "$scratch/dup_$m.json" >/dev/null 2>&1
  t1=$(date +%s.%N)
  dup[$m]=$(awk "BEGIN { printf \"%.2f\", $t1 - $t0 }")
done
echo "# 5,000 points against 20,000 plus 100,000 copies of one point, the command end to end"
awk -v i="${dup[icp]}" -v p="${dup[point-to-plane]}" -v g="${dup[gicp]}" 'BEGIN {
  printf "  icp %s s; point-to-plane %s s (%.2f x icp); gicp %s s (%.2f x icp)\n", i, p, p / i, g, g / i }'
"$build/bench/paired_and_text" "$pairs" 11 "$scratch"
"$py" "$root/bench/compensate_vs_numpy.py" "$build/tools/coreg" "$pairs" 5 "$scratch"
# Global registration: the same crop trials (written once by global_vs_open3d) for both.
trials=${COREG_BENCH_GLOBAL_TRIALS:-20}
echo "# global registration, $trials crop trials (70 % overlap, uniform random rotation, 1 m, 1 mm noise)"
"$build/bench/global_vs_open3d" "$k1" "$scratch" "$trials" >"$scratch/global_coreg.txt"
if [ "$have_open3d" = 1 ]; then
  "$py" "$root/bench/open3d_global.py" "$scratch" "$trials" >"$scratch/global_open3d.txt"
else
  : >"$scratch/global_open3d.txt"
  echo "  (Open3D left out: apt-get install -y python3-open3d python3-numpy)"
fi
"$py" - "$scratch/global_coreg.txt" "$scratch/global_open3d.txt" <<'PY'
import sys
def rates(path):
    rows = [line.split() for line in open(path) if line.strip()]
    ok = sum(int(r[2]) for r in rows)
    return ok, len(rows), sum(float(r[5]) for r in rows) / max(1, len(rows))
c = rates(sys.argv[1])
print(f"  coreg global : {c[0]}/{c[1]} within 0.5 deg and 10 mm, {c[2]:.2f} s a trial")
o = rates(sys.argv[2])
if o[1]:
    print(f"  open3d 0.16  : {o[0]}/{o[1]} within 0.5 deg and 10 mm, {o[2]:.2f} s a trial")
    print(f"  coreg / open3d: success {c[0] / max(o[0], 1):.2f} x, time {c[2] / o[2]:.2f} x")
PY
