#!/usr/bin/env bash
# The scale-out measurements of docs/scale-out.md and docs/performance.md, in one run:
#   1. fleet throughput, one process against `mpirun -n 2` (rows per second, the same fleet);
#   2. the coordinator's cost per proposal (GP update + acquisition) against one J(θ) pass, from the
#      learn result of the leak study (d = 9);
#   3. the scaling model against runs of 2, 4 and 8 oversubscribed ranks on an objective padded with a
#      known delay (bench/scale_out_bo.cpp); |error| must stay within 20 %.
# Usage: bench/scale_out.sh [build dir]   (default build/release; needs BOMHE_MPI and mpirun)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/build/release}
cli=$bin/apps/bomhe bo=$bin/bench/scale_out_bo
mpi=(mpirun --allow-run-as-root --oversubscribe)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"

echo "== 1. fleet throughput"
"$cli" simulate --system leak --steps 90 --seed 1 -o leak.csv --model-out leak.json >/dev/null
cat > spec.json <<'JSON'
{"base": "leak.json", "free": "nonzeros_of_A", "bounds": [0, 5], "budget": 60, "seed": 1,
 "refine_evaluations": 300}
JSON
rows=${ROWS:-12}
{ echo "name,record,spec"; for i in $(seq 1 "$rows"); do
    "$cli" simulate --system leak --steps 90 --seed "$((i + 10))" -o "r$i.csv" >/dev/null
    echo "r$i,r$i.csv,spec.json"; done; } > fleet.csv
# Wall time and CPU time (user + sys of the process tree): on a machine shared with other jobs the
# wall-clock speed-up is bounded by the cores left free; 2 · cpu(1) / cpu(2) is the speed-up on 2
# idle cores (equal rows: no imbalance), i.e. what the ranks' own overhead leaves.
TIMEFORMAT='%R %U %S'
one=$( { time "$cli" fleet --manifest fleet.csv --out one -q >/dev/null; } 2>&1 )
two=$( { time "${mpi[@]}" -n 2 "$cli" fleet --manifest fleet.csv --out two -q >/dev/null 2>/dev/null; } 2>&1 | tail -1)
python3 - "$rows" $one $two <<'PY'
import sys
rows = float(sys.argv[1]); r1, u1, s1, r2, u2, s2 = map(float, sys.argv[2:8])
c1, c2 = u1 + s1, u2 + s2
print("fleet of %d rows: 1 process %.2f s wall (%.2f rows/s, %.2f s CPU), mpirun -n 2 %.2f s wall "
      "(%.2f rows/s, %.2f s CPU): wall speed-up %.2fx, on 2 idle cores 2 * cpu1 / cpu2 = %.2fx"
      % (rows, r1, rows / r1, c1, r2, rows / r2, c2, r1 / r2, 2 * c1 / c2))
PY
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"

echo "== 2. coordinator cost per proposal vs one J(theta) pass (leak, d = 9, budget 200)"
cat > spec200.json <<'JSON'
{"base": "leak.json", "free": "nonzeros_of_A", "bounds": [0, 5], "budget": 200, "seed": 1, "refine": false}
JSON
for q in 1 8; do
  "$cli" learn --record leak.csv --spec spec200.json --batch "$q" -o "l$q.json" -q >/dev/null
  python3 - "l$q.json" "$q" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); bo = r["bo"]
n = len([h for h in r["history"] if not h["refinement"]])
design = 10
coord = (bo["fit_seconds"] + bo["acquisition_seconds"]) / (n - design)
j = bo["evaluation_seconds"] / n
print("batch %s: coordinator %.3g ms per proposal, J(theta) %.3g ms per pass: ratio c_p/t_J = %.2f"
      % (sys.argv[2], coord * 1e3, j * 1e3, coord / j))
PY
done

echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== 3. the scaling model on a padded objective (Hartmann-6, 20 ms delay, batch 8, budget 58)"
ref=$("$bo" --delay-ms 20 --batch 8 --budget 58)
echo "$ref"
coord=$(sed 's/.*coordinator=\([^ ]*\).*/\1/' <<<"$ref") obj=$(sed 's/.*objective=\([^ ]*\).*/\1/' <<<"$ref")
spin=$(sed 's/.*spin=\([^ ]*\).*/\1/' <<<"$ref")
fail=0
for k in 2 4 8; do
  line=$("${mpi[@]}" -n "$k" "$bo" --delay-ms 20 --batch 8 --budget 58 --reference-coordinator "$coord" \
         --reference-objective "$obj" --reference-spin "$spin")
  echo "$line"
  err=$(sed 's/.*error=\([^ ]*\).*/\1/' <<<"$line")
  python3 -c "import sys; sys.exit(0 if abs(float('$err')) <= 0.2 else 1)" || { echo "model off by more than 20 %"; fail=1; }
done
exit $fail
