#!/usr/bin/env bash
# Bring your own tuner, end to end: the SciPy and Optuna examples (examples/) tune one suite
# instance through the Python module, the JSON-lines protocol runs from a shell, and one
# `compare` grades them all beside two native tuners. The module and the protocol measure the
# same bits. Skipped (77) when the module was not built or NumPy/SciPy/Optuna are missing.
set -euo pipefail
BIN="$1"
MODULE_DIR="$2"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
# Under scripts/sanitize.sh the module is built with AddressSanitizer: an uninstrumented Python
# can load it only with the sanitizer runtimes preloaded (and Python's own allocations are not
# leak-checked).
if [ -n "${TUNEBENCH_SANITIZER_PRELOAD:-}" ]; then
  export LD_PRELOAD="$TUNEBENCH_SANITIZER_PRELOAD"
  export ASAN_OPTIONS="${ASAN_OPTIONS:-}:detect_leaks=0"
fi
if ! ls "$MODULE_DIR"/tunebench*.so > /dev/null 2>&1; then echo "SKIPPED: no module in $MODULE_DIR"; exit 77; fi
if ! "$PY" -c "import numpy, scipy, optuna" 2> /dev/null; then echo "SKIPPED: numpy/scipy/optuna missing"; exit 77; fi
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
export PYTHONPATH="$MODULE_DIR"
BUDGET=30

"$PY" "$ROOT/examples/scipy_tuner.py" --problem paper --instance 1 --budget $BUDGET --out records
"$PY" "$ROOT/examples/optuna_tuner.py" --problem paper --instance 1 --budget $BUDGET --out records

# The protocol from a shell: evaluate ρ0 twice and finish; its J equals the module's.
"$BIN" instance --problem paper-noise-low --instance 1 --json > instance.json
printf '%s\n' '{"op": "info"}' > requests
"$PY" - <<'PY' >> requests
import json
info = json.load(open("instance.json"))["repetitions"][0]
for _ in range(2):
    print(json.dumps({"op": "evaluate", "x": info["rho0"]}))
print(json.dumps({"op": "finish", "message": "from the shell"}))
PY
"$BIN" evaluate --problem paper-noise-low --instance 1 --tuner shell-rho0 --out shell-records < requests > answers
"$PY" - <<'PY'
import json, numpy as np, tunebench
answers = [json.loads(line) for line in open("answers")]
assert answers[0]["protocol"] == "tunebench-evaluate", answers[0]
protocol_J = [a["J"] for a in answers if "experiment" in a]
assert len(protocol_J) == 2 and protocol_J[0] != protocol_J[1], protocol_J  # two noise streams
run = tunebench.Instance("paper-noise-low", instance=1)
module_J = [run.evaluate(run.rho0) for _ in range(2)]
assert module_J == protocol_J, (module_J, protocol_J)  # the same bits (json round-trips doubles)
assert np.array_equal(run.info["rho0"], run.rho0)
assert answers[-1]["record"].endswith("shell-rho0/paper-noise-low-i1-r0.run.json"), answers[-1]
# Refusals raise and count nothing.
for bad, kind in (([1.0], ValueError), ([float("nan"), 0.1], ValueError), (run.upper * 2, ValueError)):
    try:
        run.evaluate(bad)
        raise SystemExit(f"accepted {bad}")
    except kind:
        pass
assert run.used == 2, run.used
try:
    tunebench.Instance("no-such-problem")
    raise SystemExit("accepted an unknown problem")
except ValueError as e:
    assert "no-such-problem" in str(e)
assert "Instance" in tunebench.__doc__ and "evaluate" in tunebench.Instance.evaluate.__doc__
print("module and protocol agree:", module_J)
PY

# One compare: the outside runs graded beside two native tuners.
"$BIN" compare --problems paper --instances 1 --repetitions 1 --budget $BUDGET \
  --tuners nlopt-ln_bobyqa,random --external records --out graded --no-figures > compare.log
for t in scipy-neldermead scipy-direct optuna-tpe nlopt-ln_bobyqa random; do
  grep -q "| $t |" graded/SUMMARY.md || { echo "FAIL: $t not ranked"; cat graded/SUMMARY.md; exit 1; }
  grep -q "^paper,1,2,$t,0,.*" graded/runs.csv || { echo "FAIL: $t not in runs.csv"; exit 1; }
done
[ "$(zcat graded/experiments.csv.gz | grep -c '^paper,1,optuna-tpe,0,')" = "$BUDGET" ] || { echo "FAIL: experiments.csv.gz"; exit 1; }

# A record of another budget is refused, naming the file; nothing is written.
if "$BIN" compare --problems paper --instances 1 --repetitions 1 --budget 20 --tuners random \
     --external records --out refused --no-figures > refused.log 2>&1; then
  echo "FAIL: a record of another budget was graded"; exit 1
fi
grep -q "budget of 30" refused.log || { echo "FAIL: message"; cat refused.log; exit 1; }
[ ! -e refused/SUMMARY.md ] || { echo "FAIL: a refused compare wrote its summary"; exit 1; }
echo "external tuners: PASS"
