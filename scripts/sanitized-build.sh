# Sourced by run-sanitized-tests.sh and run-fuzz.sh: one clang tree (build-fuzz/, or
# $COREG_FUZZ_BUILD_DIR) with AddressSanitizer and UndefinedBehaviorSanitizer on every target and
# libFuzzer's coverage on every library (COREG_FUZZ), the tests and the fuzz targets in it, so that
# the two scripts share one build. -O1 -g1: a third of GCC's -O2 -g build time, the sanitizers'
# reports keep their line numbers. Usage: sanitized_build [TARGET...] (default: all).
sanitized_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
sanitized_dir=${COREG_FUZZ_BUILD_DIR:-$sanitized_root/build-fuzz}
sanitized_build() {
  CC=clang CXX=clang++ cmake -S "$sanitized_root" -B "$sanitized_dir" -G Ninja \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
    -DCOREG_FUZZ=ON -DCOREG_BUILD_TESTS=ON -DCOREG_BUILD_BENCH=OFF >/dev/null
  local targets=()
  for t in "$@"; do targets+=(--target "$t"); done
  cmake --build "$sanitized_dir" "${targets[@]}" --parallel "$(nproc)"
}
