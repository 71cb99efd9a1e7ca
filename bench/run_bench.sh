#!/bin/bash
# Reproduce bench/README.md: Python reference (scipy) vs circuitc on the 11-cycle protocol.
#   CIRCUITC=/path/to/release/circuitc bench/run_bench.sh        (run from anywhere)
# Env: OUT (scratch dir, default /tmp/circuitc-bench), REPEAT (python runs, default 9),
#      RUNS (circuitc runs, default 30), RADAU=1 to include the slow (~1-2 min) Radau tight run.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd); ROOT=$(dirname "$HERE")
C=${CIRCUITC:-$ROOT/target/release/circuitc}
OUT=${OUT:-/tmp/circuitc-bench}; REPEAT=${REPEAT:-9}; RUNS=${RUNS:-30}
mkdir -p "$OUT"; cd "$ROOT"
PY="python3 $HERE/python_reference.py"
EXACT=1333.22387415   # circuitc's mmHg in dyn/cm^2 (the brief's 1333.22 is the default of the script)

# tolerance / output-grid variants of the model, in $OUT (the repo's models/ is not touched)
sed -e 's/^  rtol: .*/  rtol: 1e-10/' -e 's/^  atol: .*/  atol: 1e-10/' models/heart_lung.yaml > "$OUT/tight.yaml"
sed -e 's/^  output_step: .*/  output_step: 0.0001 s/' "$OUT/tight.yaml" > "$OUT/tight_dt1e-4.yaml"
sed -e 's/^  output_step: .*/  output_step: 0.0001 s/' models/heart_lung.yaml > "$OUT/default_dt1e-4.yaml"

echo "== metrics"
$C run models/heart_lung.yaml --cycles 11 --json > "$OUT/cc_default_11.json"
$C run models/heart_lung.yaml --json > "$OUT/cc_default_ss.json"
$C run "$OUT/tight.yaml" --cycles 11 --json > "$OUT/cc_tight_11.json"
$C run "$OUT/tight_dt1e-4.yaml" --cycles 11 --json > "$OUT/cc_tight_dt1e-4_11.json"
$C run "$OUT/default_dt1e-4.yaml" --cycles 11 --json > "$OUT/cc_default_dt1e-4_11.json"
$PY --tight --method LSODA > "$OUT/py_tight_lsoda.json"
$PY --tight --method LSODA --mmhg $EXACT > "$OUT/py_tight_lsoda_exact.json"
if [ "${RADAU:-0}" = 1 ]; then
  $PY --tight > "$OUT/py_tight_radau.json"
  $PY --tight --mmhg $EXACT > "$OUT/py_tight_radau_exact.json"
fi

echo "== timing (machine shared: medians)"; uptime
$PY --repeat "$REPEAT" > "$OUT/py_lsoda_1e-3.json"
$PY --repeat "$REPEAT" --solver odeint > "$OUT/py_odeint_1e-3.json"
if command -v hyperfine >/dev/null; then
  hyperfine -N --warmup 3 --runs "$RUNS" --export-json "$OUT/hyperfine.json" \
    "$C run models/heart_lung.yaml --cycles 11 --json" "$C run models/heart_lung.yaml --json" "$C --version"
fi
for i in $(seq "$RUNS"); do $C run models/heart_lung.yaml --cycles 11 | tail -1; done > "$OUT/cc_inproc_11.txt"
for i in $(seq "$RUNS"); do $C run models/heart_lung.yaml | tail -1; done > "$OUT/cc_inproc_ss.txt"
uptime

echo "== summary"
python3 - "$OUT" <<'PY'
import json, statistics, sys, os
o = sys.argv[1]
def j(n): return json.load(open(os.path.join(o, n)))
def inproc(n):
    return statistics.median(float(l.split()[-2]) for l in open(os.path.join(o, n)))
for n in ("py_lsoda_1e-3.json", "py_odeint_1e-3.json"):
    i = j(n)["info"]; print(f"{n}: wall median {i['median_s']:.3f} s, CPU median {i['cpu_median_s']:.3f} s, nfev {i['nfev']}")
if os.path.exists(os.path.join(o, "hyperfine.json")):
    for r in j("hyperfine.json")["results"]:
        print(f"hyperfine {r['command'].split('circuitc')[-1]}: median {r['median']*1e3:.1f} ms, user mean {r['user']*1e3:.1f} ms")
print(f"circuitc in-process solver time, median: 11 cycles {inproc('cc_inproc_11.txt'):.1f} ms, steady state {inproc('cc_inproc_ss.txt'):.1f} ms")
PY
cd "$HERE"
ref=py_tight_lsoda.json; [ -f "$OUT/py_tight_radau.json" ] && ref=py_tight_radau.json
python3 compare.py "$OUT/$ref" "$OUT/py_lsoda_1e-3.json" "$OUT/py_odeint_1e-3.json" "$OUT/cc_default_11.json" "$OUT/cc_default_ss.json" "$OUT/cc_tight_11.json"
python3 compare.py "$OUT/py_tight_lsoda_exact.json" "$OUT/cc_tight_dt1e-4_11.json" "$OUT/cc_default_dt1e-4_11.json" | tail -2
