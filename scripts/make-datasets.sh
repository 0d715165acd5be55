#!/usr/bin/env bash
# Rewrites datasets/paper-cell with the generator (seed 472); a test checks the shipped files
# are exactly what it writes.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"
"${COREG_BUILD_DIR:-$root/build}/datasets/generator/coreg-make-paper-cell" -o "$root/datasets/paper-cell" --seed 472
