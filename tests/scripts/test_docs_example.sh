#!/usr/bin/env bash
# The user guide's C++ example (docs/examples/estimate_and_learn.cpp) as a downstream project:
# install into a temporary prefix, build it with find_package(bomhe), run it, check its numbers.
set -euo pipefail
src=$1 bin=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$bin" --prefix "$tmp/prefix" >/dev/null
cmake -S "$src/docs/examples" -B "$tmp/build" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" \
      -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$tmp/build" >/dev/null
"$tmp/build/estimate_and_learn" | tee "$tmp/out.txt"

# MAE(x3,x5) line: MHE-TRUE, BO phase, refined. Sane: finite, MHE-TRUE in the range of the leak
# study's seeds (1.4-1.7; raw measurements 2.0), the learned estimator after refinement beating the
# raw measurements and within 1.3x of MHE-TRUE. nan and inf fail every comparison.
line=$(grep '^MAE(x3,x5):' "$tmp/out.txt") || { echo "FAIL: no MAE line"; exit 1; }
read -r truth bo refined <<<"$(echo "$line" | sed -E 's/.*MHE-TRUE ([^ ]+) +BOMHE BO phase ([^ ]+) +refined ([^ ]+).*/\1 \2 \3/')"
awk -v t="$truth" -v b="$bo" -v r="$refined" 'BEGIN {
  ok = t > 1.0 && t < 2.0 && b > 1.0 && b < 5.0 && r > 1.0 && r < 2.0 && r <= 1.3 * t
  if (!ok) { printf "FAIL: implausible MAE: MHE-TRUE %s, BO %s, refined %s\n", t, b, r; exit 1 }
}'
grep -q '^BOMHE (mhe-cost): BO best .* after 40 evaluations' "$tmp/out.txt" || { echo "FAIL: no learner report"; exit 1; }
grep -q '^MHE: 91 windows (91 Riccati, 0 failed)' "$tmp/out.txt" || { echo "FAIL: no MHE summary"; exit 1; }
echo "docs example: ok"
