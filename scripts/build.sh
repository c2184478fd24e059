#!/usr/bin/env bash
# Configures and builds one configuration: scripts/build.sh release|asan
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
config=${1:-release}
case "$config" in
  release) flags=(-DCMAKE_BUILD_TYPE=Release) ;;
  asan) flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DBOMHE_SANITIZE=ON -DBOMHE_BUILD_BENCH=OFF) ;;
  *) echo "usage: $0 release|asan" >&2; exit 2 ;;
esac
# ccache, when installed, makes rebuilds in several work trees cheap; CI does not need it.
command -v ccache >/dev/null && flags+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$root/build/$config" -G Ninja -DBOMHE_WERROR=ON "${flags[@]}" >/dev/null
cmake --build "$root/build/$config" -j"$(nproc)"
