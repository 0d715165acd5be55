#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, in the sanitized clang tree of scripts/sanitized-build.sh:
# build-fuzz/, or $COREG_FUZZ_BUILD_DIR) and runs each for $COREG_FUZZ_SECONDS (60) seconds, two
# at a time, on a scratch copy of its seed corpus (tests/fuzz-corpus/<target>/). Prints one line
# per target and exits non-zero when any target found a crash, a leak, a timeout or an
# out-of-memory. Arguments: the targets to run (default: all).
set -euo pipefail
source "$(dirname "$0")/sanitized-build.sh"
root=$sanitized_root
build=$sanitized_dir
seconds=${COREG_FUZZ_SECONDS:-60}
parallel=${COREG_FUZZ_JOBS:-2}

sanitized_build coreg_fuzz

# fuzz/CMakeLists.txt writes one line per target: name, binary, dictionary (or "-"), tab-separated.
declare -A binary dict
all=()
while IFS=$'\t' read -r name bin d; do
  binary[$name]=$bin
  dict[$name]=$d
  all+=("$name")
done <"$build/fuzz/targets.txt"
targets=("${@:-${all[@]}}")
for t in "${targets[@]}"; do
  [[ -n ${binary[$t]:-} ]] || { echo "run-fuzz.sh: no fuzz target '$t' (${all[*]})" >&2; exit 2; }
done

export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
run=$build/fuzz-run
run_one() {
  local t=$1 dir=$run/$1 rc=0
  rm -rf "$dir"
  mkdir -p "$dir/corpus" "$dir/artifacts" "$dir/tmp"
  cp -R "$root/tests/fuzz-corpus/$t/." "$dir/corpus/"
  local args=(-max_total_time="$seconds" -print_final_stats=1 -rss_limit_mb=2048 -timeout=10
              -artifact_prefix="$dir/artifacts/")
  [[ ${dict[$t]} == - ]] || args+=(-dict="${dict[$t]}")
  # The targets' scratch files go under $TMPDIR: inside the run folder. No stdin: a fuzzed cell
  # may name /proc/self/fd/0 as a robot file.
  TMPDIR=$dir/tmp "${binary[$t]}" "${args[@]}" "$dir/corpus" </dev/null >"$dir/log" 2>&1 || rc=$?
  echo "$rc" >"$dir/rc"
}

echo "Fuzzing ${#targets[@]} targets for ${seconds} s each, $parallel at a time (logs: $run/TARGET/log)"
for t in "${targets[@]}"; do
  while (($(jobs -rp | wc -l) >= parallel)); do wait -n || true; done
  run_one "$t" &
done
wait

failed=0
for t in "${targets[@]}"; do
  dir=$run/$t
  rc=$(cat "$dir/rc")
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/log" | tail -n 1)
  if [[ $rc == 0 ]]; then
    echo "$t: ${execs:-?} executions, no finding"
    continue
  fi
  failed=1
  what=$(grep -m 1 -E '^FINDING: |==ERROR: |ERROR: libFuzzer: |runtime error: |^terminate called' \
           "$dir/log" || echo "exit code $rc")
  what=${what#FINDING: }
  detail=$(grep -m 1 -E '^  what\(\): ' "$dir/log" | sed 's/^ *//' || true)
  unit=$(sed -n 's/.*Test unit written to //p' "$dir/log" | tail -n 1)
  echo "$t: FINDING after ${execs:-?} executions: $what${detail:+ ($detail)}"
  echo "    reproducer: ${unit:-none written}; log: $dir/log"
done
exit "$failed"
