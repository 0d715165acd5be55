#!/usr/bin/env bash
# coreg's registration against stock PCL, in one run on this machine: the bunny pair with PCL's
# own test parameters and the Kinect frame pair (about 271,500 points each). Builds the bench
# into build/ (or $COREG_BUILD_DIR) first. Needs ../shared/datasets/pcl.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${COREG_BUILD_DIR:-$root/build}
data=${COREG_PCL_DATA:-$root/../shared/datasets/pcl}
if [ ! -d "$data" ]; then
  echo "bench/run.sh: $data is missing (../shared/datasets/pcl); nothing to measure" >&2
  exit 2
fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOREG_BUILD_TESTS=ON >/dev/null
cmake --build "$build" --target register_vs_pcl coreg >/dev/null
echo "# $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
"$build/bench/register_vs_pcl" "$data/bun0.pcd" "$data/bun4.pcd" 50 0.05 1e-8 101
"$build/bench/register_vs_pcl" "$data/kinect_frame_20121214T142255.814212.pcd" \
  "$data/kinect_frame_20121214T142256.068683.pcd" 30 0.05 1e-8 3
