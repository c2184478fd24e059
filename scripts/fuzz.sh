#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan+UBSan) and runs each for a bounded time:
# scripts/fuzz.sh [seconds per target, default 10; six targets]. A crash or sanitizer report fails
# the run. The mutation seed is fixed (BOMHE_FUZZ_SEED, default 1) so that a CI run repeats the
# same search; a longer campaign with other seeds is how new defects are looked for
# (BOMHE_FUZZ_SEED=0 lets libFuzzer pick one). Every crash found is kept in tests/fuzz/corpus.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-10}
seed=${BOMHE_FUZZ_SEED:-1}
build="$root/build/fuzz"
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DBOMHE_FUZZ=ON -DBOMHE_SANITIZE=ON \
  -DBOMHE_WERROR=ON -DBOMHE_BUILD_APPS=ON -DBOMHE_BUILD_TESTS=OFF -DBOMHE_BUILD_BENCH=OFF >/dev/null
cmake --build "$build" -j"$(nproc)" --target fuzz_record_csv fuzz_json fuzz_learn_spec fuzz_checkpoint \
  fuzz_record_mat fuzz_record_mat73
for kind in csv json spec checkpoint mat mat73; do
  max_len=4096
  case $kind in
    csv) target=fuzz_record_csv ;;
    json) target=fuzz_json ;;
    spec) target=fuzz_learn_spec ;;
    checkpoint) target=fuzz_checkpoint ;;
    mat) target=fuzz_record_mat ;;
    mat73) target=fuzz_record_mat73; max_len=8192 ;;  # HDF5 files are a few KB
  esac
  corpus="$build/corpus/$kind"
  mkdir -p "$corpus"
  cp -n "$root/tests/fuzz/corpus/$kind"/* "$corpus"/
  "$build/$target" -max_total_time="$seconds" -seed="$seed" -max_len="$max_len" -print_final_stats=1 -artifact_prefix="$build/" "$corpus" 2>"$build/$target.log" \
    || { tail -50 "$build/$target.log"; echo "fuzz: $target failed" >&2; exit 1; }
  echo "fuzz: $target ran ${seconds} s: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$build/$target.log" | grep -o '[0-9]*$') inputs, no failure"
done
