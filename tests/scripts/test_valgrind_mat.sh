#!/usr/bin/env bash
# MATLAB files cut short (v5 plain and compressed, v7.3) read under valgrind's memcheck: exit 2 with
# one line naming the file, and no uninitialised read or invalid access (io/record_mat.cpp checks
# every size a file declares against the bytes it holds). Skipped when valgrind is not installed.
set -euo pipefail
src=$1 bin=$2
command -v valgrind >/dev/null || { echo "valgrind not installed: skipped"; exit 0; }
cli="$bin/apps/bomhe"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo '{"A": [[0.9]], "B": [[0.5]], "C": [[1]], "Q": 1, "R": 1, "P0": 1}' > "$tmp/m.json"
for seed in mat/plain.mat mat/compressed.mat mat73/h5py_plain.mat; do
  file="$src/tests/fuzz/corpus/$seed"
  size=$(stat -c %s "$file")
  head -c $((size * 9 / 10)) "$file" > "$tmp/cut.mat"
  status=0
  valgrind -q --error-exitcode=99 --errors-for-leak-kinds=none \
    "$cli" estimate --record "$tmp/cut.mat" --columns u=u,y=y --model "$tmp/m.json" -o "$tmp/e.csv" \
    2> "$tmp/err.txt" || status=$?
  [ "$status" = 2 ] || { echo "FAIL: $seed cut to 90 %: exit $status (99: valgrind found errors)"; cat "$tmp/err.txt"; exit 1; }
  [ "$(wc -l < "$tmp/err.txt")" = 1 ] || { echo "FAIL: $seed: more than one line"; cat "$tmp/err.txt"; exit 1; }
  grep -q "cut.mat" "$tmp/err.txt" || { echo "FAIL: $seed: the file is not named"; cat "$tmp/err.txt"; exit 1; }
  [ ! -e "$tmp/e.csv" ] || { echo "FAIL: $seed: an output was written"; exit 1; }
  echo "$seed cut: $(cat "$tmp/err.txt")"
done
echo "valgrind on cut .mat files: ok"
