#!/usr/bin/env bash
# Installs everything coreg needs to build and test on Debian 12 (bookworm), from Debian's packages.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libpcl-dev libflann-dev liblzf-dev
  libcli11-dev nlohmann-json3-dev libfast-float-dev
  libceres-dev  # Levenberg-Marquardt of the kinematic calibration
  libgtest-dev libgmock-dev
  libopencv-dev libopencv-contrib-dev fonts-dejavu-core libpng-dev  # figures: OpenCV, freetype text, libpng
  mpi-default-dev  # Debian's VTK CMake files, pulled in by PCL's, need MPI
  clang libclang-rt-14-dev llvm  # libFuzzer and the sanitizers' runtimes (scripts/run-fuzz.sh)
  python3-dev pybind11-dev python3-pybind11 python3-numpy python3-pytest  # the Python module
)
sudo=()
if [[ $(id -u) -ne 0 ]]; then sudo=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -q
"${sudo[@]}" apt-get install -y -q --no-install-recommends "${packages[@]}"
