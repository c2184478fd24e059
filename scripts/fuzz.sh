#!/usr/bin/env bash
# Builds the libFuzzer targets (in the clang ASan+UBSan configuration) and runs each for a bounded
# time, as many at once as there are cores: scripts/fuzz.sh [seconds per target, default 10]. A
# crash or sanitizer report fails the run. The mutation seed is fixed (BOMHE_FUZZ_SEED, default 1)
# so that a CI run repeats the same search; a longer campaign with other seeds is how new defects
# are looked for (BOMHE_FUZZ_SEED=0 lets libFuzzer pick one). Every crash found is kept in
# tests/fuzz/corpus.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-10}
seed=${BOMHE_FUZZ_SEED:-1}
# target:corpus folder (tests/fuzz/corpus/<folder>)
targets=(fuzz_record_csv:csv fuzz_json:json fuzz_learn_spec:spec fuzz_checkpoint:checkpoint
         fuzz_record_mat:mat)
# The v7.3 (HDF5) reader's fuzzer is not in the default set: libhdf5 1.10 itself dereferences a null
# pointer and asks for gigabytes inside H5Lexists on a corrupt local heap (stacks entirely inside
# libhdf5_serial), which no check of ours before the call can rule out yet. BOMHE_FUZZ_MAT73=1 runs it.
[ "${BOMHE_FUZZ_MAT73:-0}" = 1 ] && targets+=(fuzz_record_mat73:mat73)
# The fuzz targets are part of the sanitizer configuration (scripts/build.sh asan: clang, ASan+UBSan).
build="$root/build/asan"
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/lsan.supp}
[ -f "$build/build.ninja" ] || "$root/scripts/build.sh" asan >/dev/null
cmake --build "$build" -j"$(nproc)" --target "${targets[@]%%:*}"

run_one() {  # target corpus-folder
  local target=$1 kind=$2 corpus="$build/corpus/$2" max_len=4096
  [ "$kind" = mat73 ] && max_len=8192  # HDF5 files are a few KB
  mkdir -p "$corpus"
  cp -n "$root/tests/fuzz/corpus/$kind"/* "$corpus"/
  if "$build/$target" -max_total_time="$seconds" -seed="$seed" -max_len="$max_len" -print_final_stats=1 \
       -artifact_prefix="$build/$target-" "$corpus" 2>"$build/$target.log"; then
    echo "fuzz: $target ran ${seconds} s: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$build/$target.log" | grep -o '[0-9]*$') inputs, no failure"
  else
    tail -50 "$build/$target.log"
    echo "fuzz: $target failed" >&2
    return 1
  fi
}

jobs=$(nproc)
status=0
pids=()
for entry in "${targets[@]}"; do
  run_one "${entry%%:*}" "${entry#*:}" &
  pids+=($!)
  if [ ${#pids[@]} -ge "$jobs" ]; then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
