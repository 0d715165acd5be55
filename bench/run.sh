#!/usr/bin/env bash
# coreg against its peers, in one run on this machine, each line with both times, their ratio
# and how far the results differ:
#  1. registration: coreg's ICP against stock PCL (same process) and Open3D (python3-open3d,
#     when installed) on the bunny pair with PCL's own test parameters and on the Kinect frame
#     pair (about 271,500 points each, 30 iterations, 0.05 m, point to point), and the
#     `coreg register` command end to end on the Kinect pair;
#  2. paired estimation on 1e6 pairs: coreg's kabsch against PCL's SVD estimator, Eigen::umeyama
#     and the memory-bound limit; reading 1e6 points of text against PCL's ASCII PCD reader;
#  3. `coreg compensate` end to end on 1e6 pairs from CSV against a numpy script, peak memory.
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
cmake --build "$build" --target register_vs_pcl paired_and_text coreg >/dev/null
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
# The command a user runs, end to end (start-up, reading, registration, output).
t0=$(date +%s.%N)
"$build/tools/coreg" register "$k1" "$k2" --method icp --max-iterations 30 \
  --max-correspondence-distance 0.05 --translation-epsilon 1e-4 --json "$scratch/kinect.json" \
  >/dev/null 2>&1
t1=$(date +%s.%N)
"$py" - "$scratch/kinect.json" "$t0" "$t1" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print(f"  coreg register --method icp, the command end to end: {float(sys.argv[3]) - float(sys.argv[2]):.2f} s "
      f"({j['termination']} after {j['iterations']} iterations, registration {j['runtime_s']:.2f} s)")
PY
"$build/bench/paired_and_text" "$pairs" 11 "$scratch"
"$py" "$root/bench/compensate_vs_numpy.py" "$build/tools/coreg" "$pairs" 5 "$scratch"
