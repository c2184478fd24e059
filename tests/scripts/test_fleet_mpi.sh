#!/usr/bin/env bash
# bomhe fleet and bomhe learn on several processes (docs/scale-out.md), bit for bit (timings aside):
#   * a fleet run with `mpirun -n 3` equals the one-process fleet; its bad row fails alone;
#   * a learn with "batch": 4 gives the same result with one process, --threads 2 and 3 ranks;
#   * kill -9 of the whole job (mpirun and its ranks) in the middle of a fleet, then the same command
#     again: the uninterrupted results;
#   * shards (--shard i/K, one process each) plus --merge equal the fleet.
# The MPI parts are skipped when mpirun is absent or the command was built without MPI.
set -euo pipefail
src=$1 bin=$2
cli="$bin/apps/bomhe"
[ -x "$cli" ] || { echo "SKIP: $cli not built"; exit 0; }
mpi=1
command -v mpirun >/dev/null || { echo "note: no mpirun: the MPI runs are skipped"; mpi=0; }
grep -q '^BOMHE_MPI:BOOL=ON' "$bin/CMakeCache.txt" 2>/dev/null || { echo "note: built without MPI: the MPI runs are skipped"; mpi=0; }
mpirun_3() { mpirun --allow-run-as-root --oversubscribe -n 3 "$@"; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
for s in 1 2 3 4 5 6; do
  "$cli" simulate --system leak --steps $((40 + 8 * s)) --seed "$s" -o "rec$s.csv" --model-out model.json >/dev/null
done
cat > spec.json <<'JSON'
{"base": "model.json", "seed": 5, "budget": 24, "refine_evaluations": 16, "batch": 2,
 "free": [{"matrix": "A", "row": 1, "col": 1, "lo": 0, "hi": 1},
          {"matrix": "A", "row": 2, "col": 2, "lo": 0, "hi": 1}]}
JSON
printf 't,y1,y2,y3,y4,y5\n0,1,2,3,4,5\n1,1,2,x,4,5\n' > bad.csv
{
  echo "name,record,spec,validation"
  for s in 1 2 3; do echo "r$s,rec$s.csv,spec.json,rec$((s + 3)).csv"; done
  echo "broken,bad.csv,spec.json,"
  for s in 4 5 6; do echo "r$s,rec$s.csv,spec.json,"; done
} > fleet.csv
# Two output folders hold the same results: every JSON file equal without its timings, the thread
# count it records among the settings and the validation's model path (which names the folder), and
# the summary.csv equal but for its seconds column. One interpreter per comparison.
compare_py='
import json, os, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items()
                if "seconds" not in k and k != "threads" and not (k == "model" and isinstance(x, str))}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
def load(p):
    with open(p) as f:
        return strip(json.load(f))
a, b = sys.argv[1], sys.argv[2]
if os.path.isdir(a):
    for name in sorted(os.listdir(a)):
        if name.endswith(".json"):
            if not os.path.exists(os.path.join(b, name)): sys.exit("FAIL: %s/%s missing" % (b, name))
            if load(os.path.join(a, name)) != load(os.path.join(b, name)): sys.exit("FAIL: %s/%s and %s/%s differ" % (a, name, b, name))
    rows = lambda d: [l.split(",")[:4] + l.split(",")[5:] for l in open(os.path.join(d, "summary.csv"))]
    if rows(a) != rows(b): sys.exit("FAIL: %s/summary.csv and %s/summary.csv differ" % (a, b))
elif load(a) != load(b):
    sys.exit("FAIL: %s and %s differ" % (a, b))
'
same() { python3 -c "$compare_py" "$1" "$2"; }
same_fleet() { same "$1" "$2"; }
fleet_status=0
"$cli" fleet --manifest fleet.csv --out one -q >/dev/null || fleet_status=$?
[ "$fleet_status" -eq 1 ] || { echo "FAIL: a fleet with a bad row should exit 1, got $fleet_status"; exit 1; }
python3 - <<'PY'
import json
s = json.load(open("one/summary.json"))
status = {r["name"]: r["status"] for r in s["rows"]}
assert status.pop("broken") == "failed", status
assert all(v == "ok" for v in status.values()), status
PY

# Shards, one process each, then --merge.
for i in 1 2 3; do "$cli" fleet --manifest fleet.csv --out shards -q --shard "$i/3" >/dev/null || true; done
"$cli" fleet --merge shards >/dev/null || true
same_fleet one shards

if [ "$mpi" = 1 ]; then
  mpirun_3 "$cli" fleet --manifest fleet.csv --out ranks -q >/dev/null 2>&1 || true
  same_fleet one ranks

  sed 's/"batch": 2/"batch": 4/' spec.json > spec4.json
  "$cli" learn --record rec2.csv --spec spec4.json -o l1.json -q >/dev/null
  "$cli" learn --record rec2.csv --spec spec4.json -o l2.json -q --threads 2 >/dev/null
  mpirun_3 "$cli" learn --record rec2.csv --spec spec4.json -o l3.json -q --checkpoint l3.jsonl >/dev/null
  same l1.json l2.json || { echo "FAIL: --threads 2 changed the learn result"; exit 1; }
  same l1.json l3.json || { echo "FAIL: 3 ranks changed the learn result"; exit 1; }
  [ "$(wc -l < l3.jsonl)" -eq 25 ] || { echo "FAIL: the checkpoint of 3 ranks holds $(wc -l < l3.jsonl) lines, not 25"; exit 1; }
  launch=(mpirun --allow-run-as-root --oversubscribe -n 3)
else
  launch=()
fi

# kill -9 of the whole job (its process group) in the middle, as soon as the first row is written, then
# the same command again.
count_rows() { find "$1" -name '*.status.json' 2>/dev/null | wc -l; }
rows=$(grep -vc '^name,' fleet.csv)
setsid "${launch[@]}" "$cli" fleet --manifest fleet.csv --out killed -q >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 3000); do
  [ "$(count_rows killed)" -ge 1 ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.01
done
kill -KILL -- "-$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
done_before=$(count_rows killed)
if [ -e killed/summary.json ] || [ "$done_before" -ge "$rows" ]; then
  echo "FAIL: the kill did not land inside the fleet ($done_before of $rows rows written)"; exit 1
fi
"${launch[@]}" "$cli" fleet --manifest fleet.csv --out killed -q >/dev/null 2>&1 || true
same_fleet one killed
echo "fleet test: ok (mpi=$mpi; killed with $done_before of $rows rows written, resumed to the same results)"
