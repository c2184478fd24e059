#!/usr/bin/env bash
# The test command (README quick start; .ci/run calls exactly this). Installs dependencies, builds
# with warnings as errors, runs every test (unit, accuracy, integration), then runs the unit tests
# again under AddressSanitizer + UndefinedBehaviorSanitizer, and fuzzes the file readers briefly.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh" all
"$root/scripts/build.sh" release
(cd "$root/build/release" && ctest --output-on-failure -j"$(nproc)" --timeout 900)
if [ "${BOMHE_SKIP_SANITIZERS:-0}" != 1 ]; then
  "$root/scripts/build.sh" asan
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  export LSAN_OPTIONS=suppressions=$root/tests/lsan.supp
  (cd "$root/build/asan" && ctest --output-on-failure -j"$(nproc)" -L unit --timeout 900)
fi
if [ "${BOMHE_SKIP_FUZZ:-0}" != 1 ]; then
  "$root/scripts/fuzz.sh" 20
fi
