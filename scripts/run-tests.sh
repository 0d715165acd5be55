#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds coreg and runs every test (ctest).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" -DCOREG_BUILD_TESTS=ON
cd "${COREG_BUILD_DIR:-$root/build}"
ctest --output-on-failure --parallel "$(nproc)" --timeout 600
