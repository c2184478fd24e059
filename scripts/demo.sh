#!/usr/bin/env bash
# The main job (README quick start): installs what the command needs, builds only the `bomhe`
# command (in the release tree the tests use too) and runs `bomhe demo`, the paper's
# leak-detection study on the built-in default system. Extra arguments go to `bomhe demo`.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh" command
"$root/scripts/build.sh" command >/dev/null
exec "$root/build/release/apps/bomhe" demo --out "$root/out/demo" "$@"
