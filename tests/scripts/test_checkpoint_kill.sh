#!/usr/bin/env bash
# Issue 10: kill -9 at random (seeded) moments of a short `bomhe learn --checkpoint`, resume each
# time, and the final result equals the uninterrupted run's bit for bit (timings aside). Also: the
# checkpoint is never left unresumable, whatever moment the kill hits.
set -euo pipefail
src=$1 bin=$2
cli="$bin/apps/bomhe"
[ -x "$cli" ] || { echo "SKIP: $cli not built"; exit 0; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
"$cli" simulate --system leak --steps 60 --seed 2 -o rec.csv --model-out model.json >/dev/null
cat > spec.json <<'JSON'
{"base": "model.json", "seed": 5, "budget": 70, "refine_evaluations": 30,
 "free": [{"matrix": "A", "row": 1, "col": 1, "lo": 0, "hi": 1},
          {"matrix": "A", "row": 2, "col": 2, "lo": 0, "hi": 1},
          {"matrix": "A", "row": 3, "col": 3, "lo": 0, "hi": 1}]}
JSON
strip() { grep -v seconds "$1"; }
start=$(date +%s%N)
"$cli" learn --record rec.csv --spec spec.json -o ref.json -q >/dev/null
# The kill moments are drawn within the first 60 % of an uninterrupted run's time on this machine,
# so that they land inside a run on a fast machine as on a slow one.
run_ms=$(( ($(date +%s%N) - start) / 1000000 ))
span_ms=$(( run_ms * 6 / 10 > 20 ? run_ms * 6 / 10 : 20 ))

RANDOM=20261215  # seeded: the same sequence of kill moments on every run of the test
kills=0 attempts=0
while [ "$kills" -lt 12 ] && [ "$attempts" -lt 120 ]; do
  attempts=$((attempts + 1))
  resume=()
  [ -s run.jsonl ] && resume=(--resume)
  "$cli" learn --record rec.csv --spec spec.json -o out.json --checkpoint run.jsonl "${resume[@]}" -q \
    >/dev/null 2>err.txt &
  pid=$!
  delay_ms=$((5 + RANDOM % span_ms))
  sleep "$((delay_ms / 1000)).$(printf '%03d' $((delay_ms % 1000)))"
  if kill -KILL "$pid" 2>/dev/null; then
    wait "$pid" 2>/dev/null || true
    kills=$((kills + 1))
  else
    wait "$pid" || { echo "FAIL: a resumed run failed:"; cat err.txt; exit 1; }
    # The run finished before the kill: start again from a checkpoint cut back to a random length
    # of complete lines (a kill earlier on), so that every kill lands inside a run.
    keep=$((2 + RANDOM % 60))
    head -n "$keep" run.jsonl > cut.jsonl && mv cut.jsonl run.jsonl
  fi
done
[ "$kills" -ge 10 ] || { echo "FAIL: only $kills kills hit a running learn (an uninterrupted run takes $run_ms ms)"; exit 1; }
"$cli" learn --record rec.csv --spec spec.json -o out.json --checkpoint run.jsonl --resume -q >/dev/null
if ! diff <(strip ref.json) <(strip out.json) >/dev/null; then
  echo "FAIL: the resumed result differs from the uninterrupted one"
  diff <(strip ref.json) <(strip out.json) | head
  exit 1
fi
[ "$(ls -A | grep -c '\.pid$')" = 0 ] || { echo "FAIL: a file was written beside the checkpoint"; exit 1; }
echo "checkpoint kill test: ok ($kills kills in $attempts attempts within ${span_ms} ms of a ${run_ms} ms run, result identical)"
