#!/usr/bin/env bash
# Configures and builds one configuration: scripts/build.sh release|command|asan
#   release: everything (library, command, Python module, benchmarks, tests) with GCC, -O3.
#   command: the `bomhe` command alone, in the release tree (scripts/demo.sh: no test or benchmark
#            is compiled and nothing beyond `install-deps.sh command` is needed).
#   asan:    clang with AddressSanitizer + UndefinedBehaviorSanitizer: the library, the file formats,
#            the unit tests and the libFuzzer targets (no command, Python module or benchmarks: the
#            sanitizer pass runs the unit label only, and scripts/fuzz.sh runs the fuzzers from here).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
config=${1:-release}
env_prefix=()
dir=$config
target=()
case "$config" in
  release) flags=(-DCMAKE_BUILD_TYPE=Release -DBOMHE_BUILD_TESTS=ON -DBOMHE_BUILD_BENCH=ON) ;;
  command)
    dir=release
    target=(--target bomhe_cli)
    # Tests and benchmarks off in the configure (GoogleTest and Google Benchmark may not be
    # installed yet); the next `release` configure turns them on again and reuses every object.
    flags=(-DCMAKE_BUILD_TYPE=Release -DBOMHE_BUILD_TESTS=OFF -DBOMHE_BUILD_BENCH=OFF) ;;
  asan)
    flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG"
           "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG"
           -DBOMHE_SANITIZE=ON -DBOMHE_FUZZ=ON -DBOMHE_BUILD_APPS=OFF -DBOMHE_BUILD_BENCH=OFF
           -DBOMHE_BUILD_PYTHON=OFF)
    env_prefix=(env CC=clang CXX=clang++) ;;
  *) echo "usage: $0 release|command|asan" >&2; exit 2 ;;
esac
# ccache, when installed, makes rebuilds in several work trees cheap; CI does not need it.
command -v ccache >/dev/null && flags+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
"${env_prefix[@]}" cmake -S "$root" -B "$root/build/$dir" -G Ninja -DBOMHE_WERROR=ON "${flags[@]}" >/dev/null
cmake --build "$root/build/$dir" -j"$(nproc)" "${target[@]}"
