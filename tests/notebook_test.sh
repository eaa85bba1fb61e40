#!/usr/bin/env bash
# Executes notebooks-data/tunebench.ipynb headless on small outputs of `reproduce`, `compare` and
# a sweep, with Debian's /usr/bin/python3 kernel; fails when any cell fails. Also checks that the
# stored notebook has no outputs. Skipped (exit 0, "SKIPPED: ...") without jupyter-nbconvert.
#
#   bash tests/notebook_test.sh build/tunebench
set -u
BIN="$(realpath "$1")"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
NOTEBOOK="$ROOT/notebooks-data/tunebench.ipynb"
# Debian's Python and its jupyter first: a pyenv or venv python3 on PATH has no matplotlib.
export PATH="/usr/bin:$PATH"

if [ ! -x /usr/bin/jupyter-nbconvert ]; then
  echo "SKIPPED: jupyter-nbconvert is not installed (apt-get install jupyter-nbconvert python3-ipykernel python3-nbformat)"
  exit 0
fi
if ! /usr/bin/python3 -c 'import matplotlib, pandas, ipykernel, nbformat' 2>/dev/null; then
  echo "SKIPPED: /usr/bin/python3 lacks matplotlib, pandas, ipykernel or nbformat (apt-get install python3-matplotlib python3-pandas python3-ipykernel python3-nbformat)"
  exit 0
fi

WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAILED: $1"; [ -f "${2:-}" ] && tail -n 30 "$2"; exit 1; }
start=$SECONDS

# The stored notebook carries no outputs (they are this run's, not the repository's).
/usr/bin/python3 - "$NOTEBOOK" <<'EOF' || fail "the stored notebook has outputs or execution counts"
import sys, nbformat
nb = nbformat.read(sys.argv[1], as_version=4)
nbformat.validate(nb)
dirty = [i for i, c in enumerate(nb.cells)
         if c.cell_type == "code" and (c.outputs or c.execution_count is not None)]
sys.exit(f"cells with outputs: {dirty}" if dirty else 0)
EOF

# Small outputs: the reproduction on a 3 × 3 landscape grid, without figures (the notebook draws
# them); a compare of four tuners on the paper's problem with a 5 × 5 ground-truth grid; a sweep
# of 4 short noisy IFT runs (2 settings × 2 repetitions).
"$BIN" reproduce --grid 3 --no-figures --out "$WORK/reproduce" > "$WORK/reproduce.log" 2>&1 ||
  fail "tunebench reproduce" "$WORK/reproduce.log"
printf '[compare]\ngrid_points = 5\n' > "$WORK/compare.toml"
"$BIN" compare --config "$WORK/compare.toml" --problems paper --instances 1 \
  --tuners random,nlopt-ln_bobyqa,ceres-lm,ceres-dogleg --repetitions 1 --budget 8 \
  --truth-dir "$WORK/truth" --no-figures --out "$WORK/compare" > "$WORK/compare.log" 2>&1 ||
  fail "tunebench compare" "$WORK/compare.log"
cat > "$WORK/tiny.toml" <<'TOML'
name = "tiny"
repetitions = 2
seed = 1

[config.tuner]
kind = "ift"
initial_gains = [40.0, 0.1]
max_iterations = 1

[config.noise]
sigma_y = 0.01
sigma_ydot = 0.01

[[axes]]
key = "tuner.ift.step_a"
values = [1.0, 10.0]
TOML
{ "$BIN" sweep "$WORK/tiny.toml" --out "$WORK/sweep/tiny" && "$BIN" merge "$WORK/sweep/tiny"; } \
  > "$WORK/sweep.log" 2>&1 || fail "tunebench sweep + merge" "$WORK/sweep.log"
echo "notebook: outputs made in $((SECONDS - start)) s"

# Execute it headless. Jupyter's and IPython's state go to $WORK, so no kernel of the user's
# (e.g. a pyenv one named python3) is picked up: the kernel is python3-ipykernel's, which runs
# /usr/bin/python3.
export JUPYTER_DATA_DIR="$WORK/jupyter-data" JUPYTER_CONFIG_DIR="$WORK/jupyter-config"
export JUPYTER_RUNTIME_DIR="$WORK/jupyter-runtime" IPYTHONDIR="$WORK/ipython"
export MPLCONFIGDIR="$WORK/matplotlib" PYDEVD_DISABLE_FILE_VALIDATION=1
export TUNEBENCH_REPRODUCE_DIR="$WORK/reproduce" TUNEBENCH_COMPARE_DIR="$WORK/compare"
export TUNEBENCH_SWEEP_DIR="$WORK/sweep/tiny"
kernel=$(/usr/bin/python3 -c 'from jupyter_client.kernelspec import KernelSpecManager as K
print(K().get_kernel_spec("python3").argv[0])' 2>&1)
[ "$(realpath "$kernel" 2>/dev/null)" = "$(realpath /usr/bin/python3)" ] ||
  fail "the python3 kernel runs '$kernel', not /usr/bin/python3"
(cd "$ROOT/notebooks-data" &&
  jupyter nbconvert --to notebook --execute \
    --ExecutePreprocessor.kernel_name=python3 --ExecutePreprocessor.timeout=120 \
    --output-dir "$WORK/out" tunebench.ipynb) > "$WORK/nbconvert.log" 2>&1 ||
  fail "executing the notebook" "$WORK/nbconvert.log"

# Every figure cell drew its figure.
/usr/bin/python3 - "$WORK/out/tunebench.ipynb" <<'EOF' || fail "the executed notebook" "$WORK/nbconvert.log"
import sys, nbformat
nb = nbformat.read(sys.argv[1], as_version=4)
images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
             for o in c.outputs)
errors = [o.ename for c in nb.cells if c.cell_type == "code" for o in c.outputs
          if o.output_type == "error"]
print(f"notebook: {images} figures, {len(errors)} errors")
sys.exit(1 if errors or images < 7 else 0)
EOF
echo "notebook: passed in $((SECONDS - start)) s"
