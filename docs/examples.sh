#!/usr/bin/env bash
# Runs every example of docs/cli.md (its ```sh blocks) with the coreg binary $1 (default
# build/tools/coreg) in the folder $2 (default: the repository root), where datasets/ is the
# repository's and out/ receives the results.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath "${1:-$root/build/tools/coreg}")
work=${2:-$root}
# A folder of the caller's (the test's) starts empty: simulate never replaces an earlier
# measurement that differs, so a stale out/ from another build would stop the examples.
[[ -n ${2:-} ]] && rm -rf "$work/out"
mkdir -p "$work/out"
[[ -e $work/datasets ]] || ln -s "$root/datasets" "$work/datasets"
# Blocks fenced as ```sh shared read ../shared/datasets (beside the repository, as the tests do):
# they run where it is, and are skipped, saying so, where it is not.
shared=$(cd "$root/.." && pwd)/shared/datasets
with_shared=0
if [[ -d $shared ]]; then with_shared=1; else echo "skipped the examples on $shared (missing)"; fi
script=$(awk -v shared="$with_shared" '/^```sh$/{on=1; next} /^```sh shared$/{on=shared; next}
  /^```$/{on=0} on' "$root/docs/cli.md" | sed -e "s#^coreg #\"$bin\" #" -e "s#\.\./shared/datasets#$shared#g")
cd "$work"
bash -euo pipefail -c "$script"
