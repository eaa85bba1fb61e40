#!/usr/bin/env bash
# Executes notebooks-data/tunebench.ipynb headless on small outputs of `reproduce`, `compare`,
# `tune` and a sweep, with Debian's /usr/bin/python3 kernel; fails when any cell fails. It runs:
# by `jupyter nbconvert` invoked from the repository's root; with the kernel's working folder the
# repository's root; and from a folder that plants plotting.py and pandas.py (refused without
# TUNEBENCH_ROOT, and with it nothing planted runs). Also checks that the stored notebook has no
# outputs. Skipped (exit 0, "SKIPPED: ...") without jupyter-nbconvert.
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
"$BIN" tune --tuner nlopt-ln_bobyqa --budget 10 --out "$WORK/tune" > "$WORK/tune.log" 2>&1 ||
  fail "tunebench tune" "$WORK/tune.log"
echo "notebook: outputs made in $((SECONDS - start)) s"

# Execute it headless. Jupyter's and IPython's state go to $WORK, so no kernel of the user's
# (e.g. a pyenv one named python3) is picked up: the kernel is python3-ipykernel's, which runs
# /usr/bin/python3.
export JUPYTER_DATA_DIR="$WORK/jupyter-data" JUPYTER_CONFIG_DIR="$WORK/jupyter-config"
export JUPYTER_RUNTIME_DIR="$WORK/jupyter-runtime" IPYTHONDIR="$WORK/ipython"
export MPLCONFIGDIR="$WORK/matplotlib" PYDEVD_DISABLE_FILE_VALIDATION=1
export TUNEBENCH_REPRODUCE_DIR="$WORK/reproduce" TUNEBENCH_COMPARE_DIR="$WORK/compare"
export TUNEBENCH_SWEEP_DIR="$WORK/sweep/tiny" TUNEBENCH_TUNE_DIR="$WORK/tune"
unset TUNEBENCH_ROOT
kernel=$(/usr/bin/python3 -c 'from jupyter_client.kernelspec import KernelSpecManager as K
print(K().get_kernel_spec("python3").argv[0])' 2>&1)
[ "$(realpath "$kernel" 2>/dev/null)" = "$(realpath /usr/bin/python3)" ] ||
  fail "the python3 kernel runs '$kernel', not /usr/bin/python3"

# Every figure cell drew its figure, no cell failed, section 7 read the tune run and the runs.
check_executed() {
  /usr/bin/python3 - "$1" <<'EOF'
import sys, nbformat
nb = nbformat.read(sys.argv[1], as_version=4)
outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
images = sum("image/png" in o.get("data", {}) for o in outputs)
errors = [o.ename for o in outputs if o.output_type == "error"]
text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
print(f"notebook: {images} figures, {len(errors)} errors")
sys.exit(1 if errors or images < 9 or "nlopt-ln_bobyqa complete" not in text
         or "is their oracle_best_J" not in text else 0)
EOF
}

# Executes the notebook with the kernel's working folder $1 (nbconvert would start it in the
# notebook's folder), writing the executed notebook to $2.
run_in() {
  /usr/bin/python3 - "$NOTEBOOK" "$1" "$2" <<'EOF'
import sys, nbformat
from nbclient import NotebookClient
nb = nbformat.read(sys.argv[1], as_version=4)
try:
    NotebookClient(nb, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": sys.argv[2]}}).execute()
finally:
    nbformat.write(nb, sys.argv[3])
EOF
}

# 1. `jupyter nbconvert` invoked from the repository's root, as the notebook's first cell says
#    (the kernel starts in the notebook's folder, notebooks-data/).
(cd "$ROOT" &&
  jupyter nbconvert --to notebook --execute \
    --ExecutePreprocessor.kernel_name=python3 --ExecutePreprocessor.timeout=120 \
    --output-dir "$WORK/out" notebooks-data/tunebench.ipynb) > "$WORK/nbconvert.log" 2>&1 ||
  fail "executing the notebook" "$WORK/nbconvert.log"
check_executed "$WORK/out/tunebench.ipynb" || fail "the executed notebook" "$WORK/nbconvert.log"
echo "notebook: nbconvert from the root passed ($((SECONDS - start)) s)"

# 2. The kernel's working folder the repository's root (an editor or Jupyter opened there).
(cd "$ROOT" && run_in "$ROOT" "$WORK/out/from_root.ipynb") > "$WORK/root.log" 2>&1 ||
  fail "executing the notebook with the kernel in the repository's root" "$WORK/root.log"
check_executed "$WORK/out/from_root.ipynb" || fail "the notebook run in the root" "$WORK/root.log"
echo "notebook: the kernel in the root passed ($((SECONDS - start)) s)"

# 3. A downloaded folder that plants modules, with a notebooks-data/ of its own: refused without
#    TUNEBENCH_ROOT (saying why), and with it the planted modules never run.
PLANT="$WORK/downloaded results"
mkdir -p "$PLANT/notebooks-data"
for m in plotting pandas plot_compare; do
  for f in "$PLANT/$m.py" "$PLANT/notebooks-data/$m.py"; do
    printf 'open(%s, "w").write("ran")\n' "'$WORK/planted-$m-ran'" > "$f"
  done
done
(cd "$PLANT/notebooks-data" && run_in "$PLANT/notebooks-data" "$WORK/out/refused.ipynb") \
  > "$WORK/refused.log" 2>&1 && fail "the notebook ran in a folder that is not the repository's"
/usr/bin/python3 -c 'import sys, nbformat
nb = nbformat.read(sys.argv[1], as_version=4)
sys.exit(0 if "not the tunebench repository" in str(nb.cells[1].outputs) else 1)' \
  "$WORK/out/refused.ipynb" || fail "the refusal does not say why" "$WORK/refused.log"
(cd "$PLANT" && TUNEBENCH_ROOT="$ROOT" run_in "$PLANT" "$WORK/out/planted.ipynb") \
  > "$WORK/planted.log" 2>&1 || fail "executing the notebook with TUNEBENCH_ROOT" "$WORK/planted.log"
check_executed "$WORK/out/planted.ipynb" || fail "the notebook with TUNEBENCH_ROOT" "$WORK/planted.log"
if ls "$WORK"/planted-*-ran > /dev/null 2>&1; then fail "a module planted in the working folder ran"; fi
echo "notebook: refused in a foreign folder, no planted module ran with TUNEBENCH_ROOT"
echo "notebook: passed in $((SECONDS - start)) s"
