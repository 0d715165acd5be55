#!/usr/bin/env bash
# Builds coreg with AddressSanitizer and UndefinedBehaviorSanitizer (COREG_SANITIZE, GCC) into
# build-sanitize/ (or $COREG_SANITIZE_BUILD_DIR) and runs every test (ctest) with any finding
# fatal; leaks and reports inside third-party libraries are suppressed by
# tests/sanitizers/*.supp. Assumes scripts/install-deps.sh has run. Prints how long the build
# and the tests took on stderr.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${COREG_SANITIZE_BUILD_DIR:-$root/build-sanitize}
supp="$root/tests/sanitizers"
start=$(date +%s)
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOREG_SANITIZE=ON \
  -DCOREG_BUILD_TESTS=ON -DCOREG_BUILD_BENCH=OFF
cmake --build "$build" --parallel "$(nproc)"
built=$(date +%s)
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=0
export LSAN_OPTIONS=print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# Suppressions (each entry with its reason) only where a file exists: the runtimes refuse a
# missing one.
[[ -f $supp/lsan.supp ]] && LSAN_OPTIONS+=":suppressions=$supp/lsan.supp"
[[ -f $supp/ubsan.supp ]] && UBSAN_OPTIONS+=":suppressions=$supp/ubsan.supp"
cd "$build"
status=0
ctest --output-on-failure --parallel "$(nproc)" --timeout 900 || status=$?
done=$(date +%s)
echo "sanitized build: $((built - start)) s, tests: $((done - built)) s" >&2
exit "$status"
