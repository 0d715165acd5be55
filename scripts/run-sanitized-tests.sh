#!/usr/bin/env bash
# Every test (ctest) under AddressSanitizer and UndefinedBehaviorSanitizer, any finding fatal,
# leaks included: builds the sanitized clang tree of scripts/sanitized-build.sh (build-fuzz/, or
# $COREG_FUZZ_BUILD_DIR; the fuzz targets live there too). Reports inside third-party libraries
# would be suppressed only by tests/sanitizers/*.supp (none is needed today). Assumes
# scripts/install-deps.sh has run. Prints how long the build and the tests took on stderr.
set -euo pipefail
source "$(dirname "$0")/sanitized-build.sh"
supp="$sanitized_root/tests/sanitizers"
start=$(date +%s)
sanitized_build
built=$(date +%s)
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=0
export LSAN_OPTIONS=print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# Suppressions (each entry with its reason) only where a file exists: the runtimes refuse a
# missing one.
[[ -f $supp/lsan.supp ]] && LSAN_OPTIONS+=":suppressions=$supp/lsan.supp"
[[ -f $supp/ubsan.supp ]] && UBSAN_OPTIONS+=":suppressions=$supp/ubsan.supp"
cd "$sanitized_dir"
status=0
# The IPA UR10 calibration (5 folds of Levenberg-Marquardt on 11,911 real rows) takes 472 s
# under ASan against 8 s plain, where ../shared/datasets exists: its numbers are checked by the
# plain run, its code (calib/kinematic.cpp) by the other kinematic tests here. Likewise the 60
# low-overlap crop trials of global registration (about 90 s plain): their code runs here in the
# 70 % trials.
ctest --output-on-failure --parallel "$(nproc)" --timeout 900 \
  --exclude-regex 'KinematicCalibration\.IpaUr10HeldOut|Global\.EveryLowOverlapRunIsRightOrRefused' \
  || status=$?
done=$(date +%s)
echo "sanitized build: $((built - start)) s, tests: $((done - built)) s" >&2
exit "$status"
