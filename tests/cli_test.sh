#!/usr/bin/env bash
# End-to-end checks of the `tunebench` program: help, simulate's outputs, and that bad input
# gives an error naming the key, the value and the expectation — and writes nothing.
set -u
BIN="$(realpath "$1")"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
pass=0
fail=0
check() {  # check NAME CONDITION...
  local name="$1"; shift
  if "$@"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAILED: $name"; fi
}

"$BIN" --help > "$WORK/help.txt" 2>&1
check "help lists simulate" grep -q simulate "$WORK/help.txt"
check "help lists reproduce" grep -q reproduce "$WORK/help.txt"
"$BIN" simulate --help > "$WORK/shelp.txt" 2>&1
for flag in --kp --kd --lambda --controller --out --json --config; do
  check "simulate --help explains $flag" grep -q -- "$flag" "$WORK/shelp.txt"
done

"$BIN" simulate --json --kp 40 --kd 0.1 --out "$WORK/ok/trace.csv" > "$WORK/out.json"
check "simulate exits 0" test $? -eq 0
for key in '"J"' '"kp"' '"kd"' '"lambda"' '"N":12566' '"diverged":false'; do
  check "json has $key" grep -q "$key" "$WORK/out.json"
done
check "csv header" grep -q '^k,t,theta1,theta2,dtheta1,dtheta2,tau1,tau2,y,dy,r,w' "$WORK/ok/trace.csv"
check "csv has N rows" test "$(wc -l < "$WORK/ok/trace.csv")" -eq 12567
check "manifest written" test -f "$WORK/ok/trace.manifest.json"
check "no temporary files left" test -z "$(ls "$WORK/ok" | grep tmp)"

# Values, not only formats: the numbers the program prints and writes against
# tests/golden/values.json (the file tests/golden_test.cc reads), to its rel_tol of 1e-9.
# tests/golden/check.py prints each comparison; python3 is a dependency (scripts/bootstrap.sh).
GOLDEN_CHECK="$(dirname "$0")/golden/check.py"
golden() {  # golden NAME CHECK-ARGS...: one check, its comparisons shown when it fails
  if /usr/bin/python3 "$GOLDEN_CHECK" "${@:2}" > "$WORK/golden.txt" 2>&1; then
    pass=$((pass + 1))
  else
    fail=$((fail + 1)); echo "FAILED: $1"; cat "$WORK/golden.txt"
  fi
}
golden "simulate [40, 0.1]: J, its parts and λ" simulate-json "$WORK/out.json" 0
golden "trace [40, 0.1]: Sy, Sw re-summed from the CSV, and row k" trace-csv "$WORK/ok/trace.csv" "$WORK/out.json"
for i in 1 2 3; do
  read -r kp kd < <(/usr/bin/python3 -c "import json,sys; g=json.load(open(sys.argv[1]))['canonical']['points'][$i]['gains']; print(repr(g[0]), repr(g[1]))" "$(dirname "$0")/golden/values.json")
  "$BIN" simulate --json --kp "$kp" --kd "$kd" > "$WORK/point$i.json"
  golden "simulate [$kp, $kd]: J, its parts and λ" simulate-json "$WORK/point$i.json" $i
done
SWING="$(dirname "$0")/../experiments/configs/swinging_link_per_constraint.toml"
for i in 0 1; do
  gains=$(/usr/bin/python3 -c "import json,sys; print(','.join(map(repr, json.load(open(sys.argv[1]))['swinging_link']['points'][$i]['gains'])))" "$(dirname "$0")/golden/values.json")
  "$BIN" simulate --config "$SWING" --gains "$gains" --json > "$WORK/swing$i.json"
  golden "simulate h = 2 [$gains]: J and λ" swinging-json "$WORK/swing$i.json" $i
done
"$BIN" tune --tuner ift --max-iterations 1 --out "$WORK/ift1" > /dev/null
golden "tune ift: the first step from ρ0 (corrected)" ift-iterations "$WORK/ift1/iterations.csv" corrected
golden "tune ift: λ in the run's manifest" manifest-lambda "$WORK/ift1/manifest.json"
printf '[tuner.ift]\ngradient = "paper"\n' > "$WORK/paper_ift.toml"
"$BIN" tune --config "$WORK/paper_ift.toml" --tuner ift --max-iterations 1 --out "$WORK/ift1p" > /dev/null
golden "tune ift: the first step from ρ0 (paper's printed gradient)" ift-iterations "$WORK/ift1p/iterations.csv" paper

bad() {  # bad NAME TOML EXPECTED_SUBSTRING
  printf '%b' "$2" > "$WORK/bad.toml"
  "$BIN" simulate --config "$WORK/bad.toml" --out "$WORK/bad/trace.csv" > /dev/null 2> "$WORK/err.txt"
  local rc=$?
  check "$1: exit 2" test $rc -eq 2
  check "$1: message names '$3'" grep -q -- "$3" "$WORK/err.txt"
  check "$1: nothing written" test ! -e "$WORK/bad"
}
bad "unknown key" '[simulation]\nsampel_time = 0.001\n' "simulation.sampel_time"
bad "wrong type" '[simulation]\nsample_time = "fast"\n' "expected a number"
bad "non-positive T" '[simulation]\nsample_time = -1\n' "simulation.sample_time' = -1"
bad "non-positive period" '[scenario]\nperiod = 0\n' "scenario.period"
bad "non-positive gain" '[controller]\nkd = 0\n' "controller.kd' = 0"
bad "NaN gain" '[controller]\nkp = nan\n' "controller.kp' = nan"
bad "bad enum" '[simulation]\nintegrator = "euler"\n' "one of \"rk4\", \"dopri5\""
bad "syntax" 'x = [1,\n' "TOML syntax error"

printf '[simulation]\nsample_time = 0.01\n' > "$WORK/div.toml"
"$BIN" simulate --config "$WORK/div.toml" --kp 1e9 --json > "$WORK/div.json"
check "diverged run exits 1" test $? -eq 1
check "diverged run reports its time" grep -q '"message":"diverged at t = ' "$WORK/div.json"
check "diverged J is null, not NaN" grep -q '"J":null' "$WORK/div.json"

# compare: same results on 1 and 2 threads.
printf '[compare]\ngrid_points = 5\n' > "$WORK/cmp.toml"
for n in 1 2; do
  "$BIN" compare --config "$WORK/cmp.toml" --tuners random,nlopt-ln_bobyqa,ift --repetitions 2 \
    --budget 12 --threads $n --no-figures --out "$WORK/cmp$n" --truth-dir "$WORK/truth" > /dev/null 2>&1
  check "compare on $n threads exits 0" test $? -eq 0
done
for f in curves.csv fixed_budget.csv fixed_target.csv ecdf.csv; do
  check "compare $f identical on 1 and 2 threads" cmp -s "$WORK/cmp1/$f" "$WORK/cmp2/$f"
done
check "compare summary written" grep -q "## Ranking" "$WORK/cmp1/SUMMARY.md"
check "compare: the default config is paper's instance 1, graded on its shipped reference" \
  grep -q "^config,1,2,.*shipped v" "$WORK/cmp1/reference.csv"
# The benchmark suite: named problems and instances, the IOHprofiler export read back.
"$BIN" problems > "$WORK/problems.txt"
check "problems lists arc-swinging-5-bound with its dimension" grep -q "arc-swinging-5-bound *dim 5" "$WORK/problems.txt"
printf '[compare]\ngrid_points = 4\n' > "$WORK/suite.toml"
"$BIN" compare --config "$WORK/suite.toml" --problems paper,paper-noise-low --instances 1-2 \
  --tuners random,nlopt-ln_bobyqa --repetitions 2 --budget 6 --no-figures --out "$WORK/suite" \
  --truth-dir "$WORK/truth" > /dev/null 2>&1
check "suite compare exits 0" test $? -eq 0
check "suite: runs.csv has 2 problems × 2 instances × 2 tuners × 2 repetitions" \
  test "$(tail -n +2 "$WORK/suite/runs.csv" | wc -l)" -eq 16
check "suite: graded on the shipped reference (nothing computed into the truth folder)" \
  test "$(ls "$WORK/truth" 2>/dev/null | wc -l)" -eq 0
check "suite: reference.csv names the shipped reference" grep -q "shipped v" "$WORK/suite/reference.csv"
if /usr/bin/python3 -c 'import csv' 2>/dev/null; then
  /usr/bin/python3 "$(dirname "$0")/ioh_check.py" "$WORK/suite" > "$WORK/ioh.txt"
  check "IOHprofiler export agrees with curves.csv (independent parser)" test $? -eq 0
fi
# reference show / fold: a point reported by a study is re-evaluated, polished and added as a
# method of its instance in a new version; a row naming the wrong gains is refused by line.
"$BIN" reference show > "$WORK/refshow.txt"
check "reference show lists the shipped version" grep -q "^shipped reference v" "$WORK/refshow.txt"
"$BIN" reference build --problems paper --instances 1 --version t1 --out "$WORK/ref1.json" \
  --direct-budget-per-gain 10 --cmaes-budget-per-gain 10 --polish-budget-per-gain 10 --grid-points 5 > /dev/null 2>&1
check "reference build (tiny campaign) exits 0" test $? -eq 0
mkdir -p "$WORK/beat"
printf 'problem,instance,tuner,repetition,J,J_star,precision,rho\npaper,1,me,0,0.049,0.049,1e-14,kp=5.3;kd=1.03\n' \
  > "$WORK/beat/beaten_reference.csv"
"$BIN" reference fold --reference "$WORK/ref1.json" --compare "$WORK/beat" --version t2 --out "$WORK/ref2.json" > "$WORK/fold.txt" 2>&1
check "reference fold exits 0" test $? -eq 0
check "reference fold adds the point as a method" grep -q '"folded: me repetition 0' "$WORK/ref2.json"
check "reference fold writes the new version" grep -q '"version": "t2"' "$WORK/ref2.json"
printf 'problem,instance,tuner,repetition,J,J_star,precision,rho\npaper,1,me,0,0.049,0.049,1e-14,kappa=5\n' \
  > "$WORK/beat/beaten_reference.csv"
"$BIN" reference fold --reference "$WORK/ref1.json" --compare "$WORK/beat" --version t3 --out "$WORK/ref3.json" > /dev/null 2> "$WORK/err.txt"
check "reference fold with wrong gains: exit 2" test $? -eq 2
check "reference fold names the line" grep -q "beaten_reference.csv' line 2" "$WORK/err.txt"
check "reference fold wrote nothing on error" test ! -e "$WORK/ref3.json"
# The same suite study cut into 3 shards and merged gives the same bits.
for k in 0 1 2; do
  "$BIN" compare --config "$WORK/suite.toml" --problems paper,paper-noise-low --instances 1-2 \
    --tuners random,nlopt-ln_bobyqa --repetitions 2 --budget 6 --no-figures --out "$WORK/shard$k" \
    --truth-dir "$WORK/truth" --shard $k/3 > /dev/null 2>&1
done
"$BIN" compare --config "$WORK/suite.toml" --problems paper,paper-noise-low --instances 1-2 \
  --tuners random,nlopt-ln_bobyqa --repetitions 2 --budget 6 --no-figures --out "$WORK/merged" \
  --truth-dir "$WORK/truth" --merge "$WORK/shard0,$WORK/shard1,$WORK/shard2" > /dev/null 2>&1
check "compare --merge of 3 shards exits 0" test $? -eq 0
for f in curves.csv fixed_budget.csv fixed_target.csv ecdf.csv ranking.csv; do
  check "compare $f: 3 merged shards = one run" cmp -s "$WORK/suite/$f" "$WORK/merged/$f"
done
"$BIN" compare --config "$WORK/suite.toml" --problems paper,paper-noise-low --instances 1-2 \
  --tuners random,nlopt-ln_bobyqa --repetitions 2 --budget 6 --no-figures --out "$WORK/merged2" \
  --truth-dir "$WORK/truth" --merge "$WORK/shard0,$WORK/shard1" > /dev/null 2> "$WORK/err.txt"
check "compare --merge with a shard missing: exit 2" test $? -eq 2
check "compare --merge names the missing run" grep -q "is in 0 of the shard folders" "$WORK/err.txt"
# Forged shards (issue 23): each forgery is refused as a damaged file (exit 3) naming it.
for forgery in 'r["experiments"] = -5' 'r["recommended"] = []' 'r["diverged"] = -7' \
               'r["recommended_clean"][-1] = 1e-9' 'r["best_clean"][-1] = 1e6'; do
  rm -rf "$WORK/forged" && cp -r "$WORK/shard0" "$WORK/forged"
  /usr/bin/python3 - "$WORK/forged/shard_runs.json" "$forgery" <<'PY'
import json, sys
path, forgery = sys.argv[1], sys.argv[2]
j = json.load(open(path))
r = next(r for r in j["runs"] if r["experiments"] >= 2)
exec(forgery)
json.dump(j, open(path, "w"))
PY
  "$BIN" compare --config "$WORK/suite.toml" --problems paper,paper-noise-low --instances 1-2 \
    --tuners random,nlopt-ln_bobyqa --repetitions 2 --budget 6 --no-figures --out "$WORK/merged3" \
    --truth-dir "$WORK/truth" --merge "$WORK/forged,$WORK/shard1,$WORK/shard2" > /dev/null 2> "$WORK/err.txt"
  check "compare --merge of a forged shard ($forgery): exit 3" test $? -eq 3
  check "compare --merge names the forged shard" grep -q "forged/shard_runs.json" "$WORK/err.txt"
done
# Two compares into one folder: the second is refused while the first holds the folder's lock.
mkdir -p "$WORK/locked/.locks"
flock "$WORK/locked/.locks/compare.lock" sleep 20 &
holder=$!
sleep 0.5
"$BIN" compare --problems paper --tuners random --repetitions 1 --budget 3 --no-figures \
  --truth-dir "$WORK/truth" --out "$WORK/locked" > /dev/null 2> "$WORK/err.txt"
check "a second compare into a locked folder: exit 2" test $? -eq 2
check "the locked folder is named" grep -q "compare folder '$WORK/locked' is in use" "$WORK/err.txt"
check "the locked compare wrote nothing" test ! -e "$WORK/locked/SUMMARY.md"
kill $holder 2> /dev/null; wait $holder 2> /dev/null
"$BIN" compare --problems papr --out "$WORK/cmpbad" > /dev/null 2> "$WORK/err.txt"
check "unknown problem: exit 2" test $? -eq 2
check "unknown problem named with the known ones" grep -q "problem 'papr' is unknown: expected one of paper" "$WORK/err.txt"
check "unknown problem: nothing written" test ! -e "$WORK/cmpbad"
"$BIN" compare --problems arc --tuners ift --out "$WORK/cmpbad" > /dev/null 2> "$WORK/err.txt"
check "tuner of the wrong dimension: exit 2, before anything" test $? -eq 2 -a ! -e "$WORK/cmpbad"
"$BIN" compare --tuners nosuch --out "$WORK/cmpbad" > /dev/null 2> "$WORK/err.txt"
check "unknown tuner: exit 2" test $? -eq 2
check "unknown tuner named by the flag typed" grep -q "^--tuners: 'nosuch' is not a tuner" "$WORK/err.txt"
check "unknown tuner: nothing written" test ! -e "$WORK/cmpbad"

# sweep: run ids, shards that partition the list, thread-count independence, resume, Slurm,
# merge and bit-for-bit rerun.
cat > "$WORK/study.toml" <<'TOML'
name = "tiny"
repetitions = 2
[config.tuner]
budget = 4
max_iterations = 1
[[axes]]
key = "tuner.kind"
values = ["random", "nlopt-ln_bobyqa", "ift"]
TOML
"$BIN" sweep "$WORK/study.toml" --dry-run > "$WORK/all.txt"
check "dry run lists 6 runs" grep -q "6 runs" "$WORK/all.txt"
tail -n +2 "$WORK/all.txt" | awk '{print $2}' | sort > "$WORK/all_ids.txt"
: > "$WORK/shard_ids.txt"
for k in 0 1 2; do
  "$BIN" sweep "$WORK/study.toml" --dry-run --shard $k/3 | tail -n +2 | awk '{print $2}' >> "$WORK/shard_ids.txt"
done
check "shards partition the runs (union, no overlap)" cmp -s "$WORK/all_ids.txt" <(sort "$WORK/shard_ids.txt")
SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=3 "$BIN" sweep "$WORK/study.toml" --dry-run > "$WORK/slurm.txt"
"$BIN" sweep "$WORK/study.toml" --dry-run --shard 1/3 > "$WORK/shard1.txt"
check "Slurm array variables select the shard" cmp -s "$WORK/slurm.txt" "$WORK/shard1.txt"
"$BIN" sweep "$WORK/study.toml" --threads 1 --out "$WORK/sw1" > /dev/null 2>&1
check "sweep on 1 thread exits 0" test $? -eq 0
for k in 0 1 2; do
  "$BIN" sweep "$WORK/study.toml" --threads 2 --shard $k/3 --out "$WORK/sw2" > /dev/null 2>&1
done
"$BIN" merge "$WORK/sw1" > /dev/null && "$BIN" merge "$WORK/sw2" > /dev/null
for f in experiments.csv iterations.csv; do
  check "sweep $f identical: 1 thread vs 2 threads in 3 shards" cmp -s "$WORK/sw1/$f" "$WORK/sw2/$f"
done
check "merged runs.csv has 6 runs" test "$(tail -n +2 "$WORK/sw1/runs.csv" | wc -l)" -eq 6
victim=$(ls "$WORK/sw1/runs" | head -1)
rm "$WORK/sw1/runs/$victim/manifest.json"
"$BIN" sweep "$WORK/study.toml" --out "$WORK/sw1" > "$WORK/resume.txt" 2>&1
check "resume runs only the missing run" grep -q "5 already complete, 1 run" "$WORK/resume.txt"
"$BIN" rerun "$WORK/sw1/runs/$victim" > "$WORK/rerun.txt"
check "rerun reproduces the run bit for bit" test $? -eq 0
check "rerun says identical" grep -q "^identical" "$WORK/rerun.txt"
printf 'name = "bad"\n[[axes]]\nkey = "tuner.ift.step_q"\nvalues = [1]\n' > "$WORK/badstudy.toml"
"$BIN" sweep "$WORK/badstudy.toml" --out "$WORK/swbad" > /dev/null 2> "$WORK/err.txt"
check "bad study key: exit 2" test $? -eq 2
check "bad study key named" grep -q "tuner.ift.step_q" "$WORK/err.txt"
check "bad study: nothing written" test ! -e "$WORK/swbad"

# A run that cannot start (its λ calibration diverges at T = 0.05) is recorded; the sweep goes on.
cat > "$WORK/failstudy.toml" <<'TOML'
name = "fail"
[config.tuner]
budget = 3
kind = "random"
[[axes]]
key = "simulation.sample_time"
values = [0.001, 0.05]
TOML
"$BIN" sweep "$WORK/failstudy.toml" --out "$WORK/sw f" > "$WORK/swf.txt" 2> "$WORK/swf.err"
check "failing run: sweep exits 1" test $? -eq 1
check "failing run: reported" grep -q "2 run, 1 failed" "$WORK/swf.txt"
check "failing run: reason on stderr" grep -q "diverged at t =" "$WORK/swf.err"
check "sweep's merge hint quotes the folder for a shell" grep -qF "tunebench merge '$WORK/sw f'" "$WORK/swf.txt"
"$BIN" merge "$WORK/sw f" > /dev/null
check "failing run: the other run merged" test "$(tail -n +2 "$WORK/sw f/runs.csv" | wc -l)" -eq 1

# Figures: the commands call the plotting scripts; check them when matplotlib is installed.
if /usr/bin/python3 -c 'import matplotlib, pandas' 2>/dev/null; then
  (cd "$WORK" && "$BIN" compare-controllers --kp 40.32 --kd 1.2 --out "$WORK/cc" > /dev/null 2>&1)
  check "compare-controllers exits 0" test $? -eq 0
  for f in fig5_constraint_error.png fig7_constraint_comparison.png fig8_torques.png fig8_torques.pdf; do
    check "figure $f drawn" test -s "$WORK/cc/$f"
  done
  /usr/bin/python3 "$(dirname "$0")/../notebooks-data/plot_compare.py" "$WORK/cmp1"
  check "plot_compare draws convergence" test -s "$WORK/cmp1/convergence.png"
  check "plot_compare draws ecdf" test -s "$WORK/cmp1/ecdf.png"
  "$BIN" landscape --points 4 --out "$WORK/land" > /dev/null
  check "landscape draws its heat map" test -s "$WORK/land/landscape.png"
else
  echo "cli: matplotlib not installed: figure checks skipped"
fi

# Ablation figures: plot_sweeps.py on the tiny sweep's merged CSVs (the generic figure) and, on a
# tiny step-size study, the step_size figure.
if /usr/bin/python3 -c 'import matplotlib, pandas' 2>/dev/null; then
  /usr/bin/python3 "$(dirname "$0")/../notebooks-data/plot_sweeps.py" tiny "$WORK/sw1" > /dev/null
  check "plot_sweeps draws a generic sweep figure" test -s "$WORK/sw1/tiny.png"
  cat > "$WORK/step_size.toml" <<'TOML'
name = "step_size"
[config.tuner]
kind = "ift"
max_iterations = 8
[[axes]]
key = "tuner.ift.step_p"
values = [1, 2]
[[axes]]
key = "tuner.ift.step_a"
values = [0.3, 3.0]
[[axes]]
key = "tuner.initial_gains"
values = [[40.0, 0.1]]
TOML
  "$BIN" sweep "$WORK/step_size.toml" --out "$WORK/sws" > /dev/null 2>&1 && "$BIN" merge "$WORK/sws" > /dev/null
  TUNEBENCH="$BIN" /usr/bin/python3 "$(dirname "$0")/../notebooks-data/plot_sweeps.py" step_size "$WORK/sws" > /dev/null
  check "plot_sweeps draws the step_size figure" test -s "$WORK/sws/step_size.png"
fi

# The program about itself, and typos.
"$BIN" --version > "$WORK/version.txt"
check "--version names the version" grep -q '^tunebench [0-9]' "$WORK/version.txt"
check "--version names the commit and dependencies" grep -q 'git_commit' "$WORK/version.txt"
check "--version names Ceres" grep -q '"ceres"' "$WORK/version.txt"
"$BIN" simulat > /dev/null 2> "$WORK/err.txt"
check "mistyped command: exit 2" test $? -eq 2
check "mistyped command: nearest suggested" grep -q "did you mean 'simulate'" "$WORK/err.txt"
# Typos get the nearest name: flags (named as typed), config keys and tables, tuner names.
"$BIN" compare --budjet 10 --out "$WORK/typo" > /dev/null 2> "$WORK/err.txt"
check "mistyped flag: exit 2" test $? -eq 2
check "mistyped flag: named as typed, nearest suggested" grep -q "unknown flag '--budjet' for 'compare'; did you mean '--budget'?" "$WORK/err.txt"
check "mistyped flag: nothing written" test ! -e "$WORK/typo"
printf 'tuner.budjet = 3\n' > "$WORK/typo_key.toml"
"$BIN" tune --config "$WORK/typo_key.toml" --out "$WORK/typo" > /dev/null 2> "$WORK/err.txt"
check "mistyped config key: nearest suggested" grep -q "unknown config key 'tuner.budjet' = 3 (did you mean 'tuner.budget'?)" "$WORK/err.txt"
printf '[controler]\nkind = "arc"\n' > "$WORK/typo_table.toml"
"$BIN" tune --config "$WORK/typo_table.toml" --out "$WORK/typo" > /dev/null 2> "$WORK/err.txt"
check "mistyped table: nearest suggested" grep -q "(did you mean 'controller'?)" "$WORK/err.txt"
"$BIN" tune --tuner cmaes --out "$WORK/typo" > /dev/null 2> "$WORK/err.txt"
check "tuner named by a part of its name: suggested" grep -q "^--tuner: 'cmaes' is not a tuner (did you mean 'pagmo-cmaes'?)" "$WORK/err.txt"
"$BIN" simulate --controller robst > /dev/null 2> "$WORK/err.txt"
check "mistyped controller: suggested" grep -q "^--controller: 'robst' is not a controller (did you mean 'robust'?)" "$WORK/err.txt"
check "mistyped things: nothing written" test ! -e "$WORK/typo"
"$BIN" tune --controller nominal --tuner nlopt-ln_bobyqa --out "$WORK/typo" > /dev/null 2> "$WORK/err.txt"
check "a controller without gains: says so" grep -q 'controller.kind = "nominal" has no gains to tune' "$WORK/err.txt"
printf '[scenario.uncertainty]\nkind = "constant"\n[scenario.uncertainty.constant]\noffsets = [-5, 0]\n' > "$WORK/negative_mass.toml"
"$BIN" simulate --config "$WORK/negative_mass.toml" > /dev/null 2> "$WORK/err.txt"
check "a negative true mass: exit 2" test $? -eq 2
check "a negative true mass: named" grep -q "m1 = -4 kg (nominal 1 kg): expected a positive mass" "$WORK/err.txt"
printf '[tuner.gains]\nupper = [3, 100]\nstart_lower = [1, 0.05]\nstart_upper = [3, 1]\n[controller.robust]\nkp = 2\n' > "$WORK/edge.toml"
"$BIN" tune --config "$WORK/edge.toml" --tuner nlopt-ln_bobyqa --budget 30 --out "$WORK/edge" > /dev/null 2> "$WORK/err.txt"
check "tuned gains on the box's edge: warned, naming the gain" grep -q "warning: the best gains end on the box's edge.*kp at its upper bound 3" "$WORK/err.txt"
# In a log (stderr not a terminal) every stage says where it is: a start line, tenths, the end.
"$BIN" compare --tuners random --budget 10 --repetitions 2 --no-figures --out "$WORK/progress" > "$WORK/out.txt" 2> "$WORK/err.txt"
check "progress in logs: a stage's start" grep -q "^  runs: 0/2 started" "$WORK/err.txt"
check "progress in logs: its end" grep -q "^  runs: 2/2 (100 %) after" "$WORK/err.txt"
check "progress in logs: not in the results on stdout" bash -c "! grep -q 'started' '$WORK/out.txt'"
TMPDIR="$WORK/no such folder" "$BIN" rerun "$WORK/edge" > /dev/null 2> "$WORK/err.txt"
check "rerun with an unusable TMPDIR: exit 2" test $? -eq 2
check "rerun with an unusable TMPDIR: names it" grep -q "no folder for temporary files: TMPDIR = '$WORK/no such folder'" "$WORK/err.txt"
mkdir -p "$WORK/not_a_run"
"$BIN" rerun "$WORK/not_a_run" > /dev/null 2> "$WORK/err.txt"
check "rerun of a folder that is no run: exit 2" test $? -eq 2
check "rerun of a folder that is no run: says so" grep -q "is not a run folder" "$WORK/err.txt"

# Any controller, any number of gains.
"$BIN" simulate --controller arc --kp 10 > /dev/null 2> "$WORK/err.txt"
check "--kp with arc: exit 2" test $? -eq 2
check "--kp with arc: says --kp does not apply" grep -q -- "--kp/--kd set the robust controller" "$WORK/err.txt"
"$BIN" simulate --controller arc --json > "$WORK/arc.json"
check "simulate arc names its gains" grep -q '"gains":{"epsilon":0.1,"k1":1.0,"k2":0.1,"kappa":5.0}' "$WORK/arc.json"
check "simulate arc: J as before the builder" grep -q '"J":0.06970222596056032' "$WORK/arc.json"
"$BIN" tune --controller arc --tuner nlopt-ln_bobyqa --budget 5 --out "$WORK/arcrun" > /dev/null
check "tune arc exits 0" test $? -eq 0
check "tune arc: columns named kappa, k1, k2, epsilon" \
  grep -q '^run_id,tuner,experiment,kappa,k1,k2,epsilon,' "$WORK/arcrun/experiments.csv"
check "tune arc: budget respected" test "$(tail -n +2 "$WORK/arcrun/experiments.csv" | wc -l)" -eq 5
"$BIN" tune --config "$(dirname "$0")/../experiments/configs/swinging_link_per_constraint.toml" \
  --budget 9 --out "$WORK/swrun" > /dev/null
check "tune 4 per-constraint gains" \
  grep -q '^run_id,tuner,iteration,experiments,kp_1,kd_1,kp_2,kd_2,J' "$WORK/swrun/iterations.csv"
"$BIN" tune --tuner spsa --budget 12 --out "$WORK/spsarun" > "$WORK/spsa.txt"
check "tune: a budget-driven tuner does not stop at IFT's 8 iterations" grep -q "^spsa: budget after 12" "$WORK/spsa.txt"
"$BIN" tune --tuner ift --max-iterations 2 --out "$WORK/iftrun" > "$WORK/ift.txt"
check "tune --max-iterations" grep -q "^ift: iterations after 5 experiments" "$WORK/ift.txt"
"$BIN" tune --controller arc --tuner ift --out "$WORK/iftarc" > /dev/null 2> "$WORK/err.txt"
check "ift on arc: exit 2" test $? -eq 2
check "ift on arc: says why" grep -q "tunes exactly the gains \[kp, kd\]" "$WORK/err.txt"
check "ift on arc: nothing written" test ! -e "$WORK/iftarc"
check "merged runs.csv: one column per axis key, gains by name" \
  grep -q '^run_id,repetition,status,tuner,tuner.kind,reason,experiments,iterations,final_J,best_J,best_kp,best_kd$' "$WORK/sw1/runs.csv"
if /usr/bin/python3 -c 'import matplotlib, pandas' 2>/dev/null; then
  check "compare-controllers labels the user's gains as theirs" grep -q "| your gains, ρ = \[40.32, 1.2\]" "$WORK/cc/COMPARISON.md"
fi

# ------------------------------------------------------------------------------ hardening
# 1. No shell: the output folder reaches the plotting script as one argument.
if /usr/bin/python3 -c 'import matplotlib, pandas' 2>/dev/null; then
  for name in "o/x'; touch INJECTED; echo '" "sp ace \$(touch INJECTED);semi\`touch INJECTED\` ünï ☃"; do
    (cd "$WORK" && "$BIN" landscape --points 3 --out "$WORK/$name" > /dev/null 2>&1)
    check "landscape --out '$name': exits 0" test $? -eq 0
    check "landscape --out '$name': figure drawn in that folder" test -s "$WORK/$name/landscape.png"
  done
  check "no command ran from a folder name" test -z "$(find "$WORK" -name INJECTED)"
fi

# 2. Only regular files are replaced; unwritable outputs are exit 2 with the path.
mkfifo "$WORK/fifo.csv"
"$BIN" simulate --out "$WORK/fifo.csv" > /dev/null 2> "$WORK/err.txt"
check "simulate --out FIFO: exit 2" test $? -eq 2
check "simulate --out FIFO: names the path" grep -q "fifo.csv" "$WORK/err.txt"
check "simulate --out FIFO: still a FIFO" test -p "$WORK/fifo.csv"
mkdir "$WORK/afolder"
"$BIN" simulate --out "$WORK/afolder" > /dev/null 2> "$WORK/err.txt"
check "simulate --out folder: exit 2" test $? -eq 2
check "simulate --out folder: still an empty folder" test -z "$(ls -A "$WORK/afolder")"
printf 'x' > "$WORK/plainfile"
"$BIN" sweep "$WORK/study.toml" --out "$WORK/plainfile" > /dev/null 2> "$WORK/err.txt"
check "sweep --out a file: exit 2" test $? -eq 2
check "sweep --out a file: names the path and the reason" grep -q "plainfile' is a regular file, not a folder" "$WORK/err.txt"
"$BIN" tune --tuner random --budget 2 --out "$WORK/plainfile/run" > /dev/null 2> "$WORK/err.txt"
check "tune --out below a file: exit 2" test $? -eq 2
check "tune --out below a file: names it" grep -q "plainfile" "$WORK/err.txt"
"$BIN" merge "$WORK/sw1" --out "$WORK/plainfile" > /dev/null 2> "$WORK/err.txt"
check "merge --out a file: exit 2" test $? -eq 2
# A second sweep of the same shard into the same folder fails at once (or waits with --wait).
mkdir -p "$WORK/swl/.locks"
( exec 9> "$WORK/swl/.locks/shard-0-of-1.lock" && flock 9 && exec sleep 60 ) > /dev/null 2>&1 &
holder=$!
sleep 0.3
start=$(date +%s)
"$BIN" sweep "$WORK/study.toml" --out "$WORK/swl" > /dev/null 2> "$WORK/err.txt"
check "locked sweep folder: exit 2" test $? -eq 2
check "locked sweep folder: fails at once" test $(($(date +%s) - start)) -lt 5
check "locked sweep folder: says who holds it" grep -q "is in use by another tunebench process" "$WORK/err.txt"
kill "$holder"; wait "$holder" 2> /dev/null

# 3. Bounded inputs.
"$BIN" simulate --config /dev/zero > /dev/null 2> "$WORK/err.txt"
check "--config /dev/zero: exit 2" test $? -eq 2
check "--config /dev/zero: not a regular file" grep -q "not a regular file" "$WORK/err.txt"
printf '[scenario]\nperiod = 1e9\n' > "$WORK/long.toml"
"$BIN" simulate --config "$WORK/long.toml" > /dev/null 2> "$WORK/err.txt"
check "period = 1e9: exit 2" test $? -eq 2
check "period = 1e9: the limit is named" grep -q "floor(period / sample_time) <= 10000000" "$WORK/err.txt"
{
  echo 'name = "huge"'
  vals=$(seq -s, 1 1000)
  for k in tuner.ift.step_a tuner.ift.step_p cost.calibration_target; do
    printf '[[axes]]\nkey = "%s"\nvalues = [%s]\n' "$k" "$vals"
  done
} > "$WORK/huge.toml"
start=$(date +%s)
"$BIN" sweep "$WORK/huge.toml" --dry-run > /dev/null 2> "$WORK/err.txt"
check "10^9-run study --dry-run: exit 2" test $? -eq 2
check "10^9-run study --dry-run: reports its size" grep -q "has 1000000000 runs" "$WORK/err.txt"
check "10^9-run study --dry-run: at once" test $(($(date +%s) - start)) -lt 5

# 4. Messages: readable ranges, strict shards and Slurm variables, typed study files.
"$BIN" landscape --threads -1 > /dev/null 2> "$WORK/err.txt"
check "--threads -1: exit 2" test $? -eq 2
check "--threads -1: says must be >= 0" grep -q "must be a finite number >= 0" "$WORK/err.txt"
check "--threads -1: no 309-digit maximum" test -z "$(grep -E '[0-9]{30}' "$WORK/err.txt")"
"$BIN" sweep "$WORK/study.toml" --threads -1 --dry-run > /dev/null 2> "$WORK/err.txt"
check "sweep --threads -1: readable" grep -q "must be an integer in \[0, 4096\]" "$WORK/err.txt"
for s in "1/2x" "1.5/3" "" "3/3" "-1/2"; do
  "$BIN" sweep "$WORK/study.toml" --dry-run --shard "$s" > /dev/null 2> "$WORK/err.txt"
  check "--shard '$s': exit 2" test $? -eq 2
  if [ -z "$s" ]; then want="--shard: an empty value is invalid"; else want="--shard = \"$s\" is invalid"; fi
  check "--shard '$s': named" grep -q -- "$want" "$WORK/err.txt"
done
SLURM_ARRAY_TASK_ID=abc SLURM_ARRAY_TASK_COUNT=3 "$BIN" sweep "$WORK/study.toml" --dry-run > /dev/null 2> "$WORK/err.txt"
check "SLURM_ARRAY_TASK_ID=abc: exit 2, not shard 0" test $? -eq 2
check "SLURM_ARRAY_TASK_ID=abc: named" grep -q 'SLURM_ARRAY_TASK_ID = "abc" is invalid' "$WORK/err.txt"
SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_COUNT=3 SLURM_ARRAY_TASK_MIN=x "$BIN" sweep "$WORK/study.toml" --dry-run > /dev/null 2> "$WORK/err.txt"
check "SLURM_ARRAY_TASK_MIN=x: exit 2" test $? -eq 2
SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_COUNT=3 SLURM_ARRAY_TASK_MIN=1 "$BIN" sweep "$WORK/study.toml" --dry-run > "$WORK/slurm_min.txt"
check "SLURM_ARRAY_TASK_MIN shifts the shard" grep -q "shard 1/3" "$WORK/slurm_min.txt"
badstudy() {  # badstudy NAME TOML EXPECTED
  printf '%b' "$2" > "$WORK/typed.toml"
  "$BIN" sweep "$WORK/typed.toml" --dry-run > /dev/null 2> "$WORK/err.txt"
  local rc=$?
  check "study $1: exit 2" test $rc -eq 2
  check "study $1: message names '$3'" grep -q -- "$3" "$WORK/err.txt"
}
badstudy 'repetitions = "2"' 'repetitions = "2"\n' "study key 'repetitions' = \"2\" is a string"
badstudy 'name = 5' 'name = 5\n' "study key 'name' = 5 is an integer"
badstudy '[axes] as a table' '[axes]\nkey = "tuner.kind"\nvalues = ["random"]\n' "\[\[axes\]\]"
printf '[cost]\nlambda = 1e308\n' > "$WORK/lambda.toml"
"$BIN" simulate --config "$WORK/lambda.toml" > /dev/null 2> "$WORK/err.txt"
check "lambda = 1e308: exit 2" test $? -eq 2
check "lambda = 1e308: named with its limit" grep -q "cost.lambda' = 1e+308 is invalid" "$WORK/err.txt"

# 5. merge on damaged runs: exit 3 naming run and file, nothing written; resume redoes them.
cp -r "$WORK/sw1" "$WORK/swd"
rm -f "$WORK/swd"/*.csv.tmp.* "$WORK/swd/runs.csv" "$WORK/swd/experiments.csv" "$WORK/swd/iterations.csv"
cp "$WORK/sw1/study_runs.csv" "$WORK/swd/"
victim=$(ls "$WORK/swd/runs" | head -1)
truncate -s 10 "$WORK/swd/runs/$victim/experiments.csv"
"$BIN" merge "$WORK/swd" > /dev/null 2> "$WORK/err.txt"
check "merge of a truncated run: exit 3" test $? -eq 3
check "merge of a truncated run: names run and file" grep -q "run $victim .*experiments.csv: 10 bytes" "$WORK/err.txt"
check "merge of a truncated run: nothing written" test ! -e "$WORK/swd/runs.csv"
"$BIN" rerun "$WORK/swd/runs/$victim" > /dev/null 2> "$WORK/err.txt"
check "rerun of a truncated run: exit 3" test $? -eq 3
victim2=$(ls "$WORK/swd/runs" | sed -n 2p)
printf '{"status": "complete", "run_id": "%s", "result": {"best_gains": [1]}}' "$victim2" > "$WORK/swd/runs/$victim2/manifest.json"
victim3=$(ls "$WORK/swd/runs" | sed -n 3p)
rm -r "$WORK/swd/runs/$victim3"
"$BIN" merge "$WORK/swd" > /dev/null 2> "$WORK/err.txt"
check "merge: a manifest with missing fields is named" grep -q "run $victim2 .*manifest.json: field" "$WORK/err.txt"
check "merge: a deleted run folder is named" grep -q "run $victim3: listed in study_runs.csv but has no folder" "$WORK/err.txt"
"$BIN" merge "$WORK/swd" --skip-damaged > /dev/null 2> "$WORK/err.txt"
check "merge --skip-damaged: exit 0" test $? -eq 0
check "merge --skip-damaged: merges the rest" test "$(tail -n +2 "$WORK/swd/runs.csv" | wc -l)" -eq 3
"$BIN" sweep "$WORK/study.toml" --out "$WORK/swd" > "$WORK/resume.txt" 2> "$WORK/resume.err"
check "resume re-runs the damaged runs" grep -q "3 already complete, 3 run, 0 failed" "$WORK/resume.txt"
check "resume says which were damaged" grep -q "is damaged and is run again" "$WORK/resume.err"
"$BIN" merge "$WORK/swd" > /dev/null
for f in experiments.csv iterations.csv runs.csv; do
  check "after resume, merged $f identical to the undamaged sweep" cmp -s "$WORK/swd/$f" "$WORK/sw1/$f"
done

# Every command checks its output before any work: exit 2 naming the path, nothing run.
unwritable() {  # unwritable NAME EXPECTED_SUBSTRING COMMAND...
  local name=$1 want=$2
  shift 2
  local start=$SECONDS
  "$BIN" "$@" > /dev/null 2> "$WORK/err.txt"
  local rc=$?
  check "$name: exit 2" test $rc -eq 2
  check "$name: names the path" grep -q -- "$want" "$WORK/err.txt"
  check "$name: before any work" test $((SECONDS - start)) -le 2
}
mkdir -p "$WORK/folder.csv" "$WORK/folder.manifest.json"
unwritable "compare into a device" "/dev/null" compare --budget 3 --out /dev/null/x
unwritable "landscape into a device" "/dev/null" landscape --out /dev/null
unwritable "reproduce into a device" "/dev/null" reproduce --out /dev/null/x
unwritable "compare-controllers into a device" "/dev/null" compare-controllers --out /dev/null/x
unwritable "simulate over a device" "/dev/null" simulate --out /dev/null
unwritable "simulate over a folder" "folder.csv" simulate --out "$WORK/folder.csv"

# Trust nothing it did not write (issue 23).
# 1. No code from the working folder: scripts and modules planted there never run.
mkdir -p "$WORK/planted/notebooks-data"
for f in plot_compare.py plotting.py; do
  echo "open('$WORK/planted/RAN', 'w').write('$f')" > "$WORK/planted/notebooks-data/$f"
  cp "$WORK/planted/notebooks-data/$f" "$WORK/planted/$f"
done
(cd "$WORK/planted" && "$BIN" landscape --points 3 --out out > /dev/null 2>&1)
check "landscape in a folder with planted scripts: exit 0" test $? -eq 0
check "landscape ran no planted script" test ! -e "$WORK/planted/RAN"
# 2. Planted links are refused, naming them; their targets are untouched.
mkdir -p "$WORK/ln/run"
echo precious > "$WORK/victim"
ln -s "$WORK/victim" "$WORK/ln/trace.csv"
"$BIN" simulate --out "$WORK/ln/trace.csv" > /dev/null 2> "$WORK/err.txt"
check "simulate through a planted link: exit 2" test $? -eq 2
check "simulate names the link" grep -q "ln/trace.csv.*symbolic link" "$WORK/err.txt"
ln -s "$WORK/victim" "$WORK/ln/run/config.toml"
"$BIN" tune --tuner random --budget 2 --out "$WORK/ln/run" > /dev/null 2> "$WORK/err.txt"
check "tune through a planted config.toml link: exit 2" test $? -eq 2
check "tune names the link" grep -q "config.toml.*symbolic link" "$WORK/err.txt"
check "planted links' target untouched" test "$(cat "$WORK/victim")" = precious
# 3. A forged result in a manifest is a damaged run: merge and rerun exit 3.
cp -r "$WORK/sw1" "$WORK/swforge"
forged=$(ls "$WORK/swforge/runs" | head -1)
sed -i 's/"best_J": [-0-9.e+]*/"best_J": 1e-09/' "$WORK/swforge/runs/$forged/manifest.json"
"$BIN" merge "$WORK/swforge" > /dev/null 2> "$WORK/err.txt"
check "merge of a forged result.best_J: exit 3" test $? -eq 3
check "merge names the forged run and its checksum" grep -q "run $forged .*checksum" "$WORK/err.txt"
"$BIN" rerun "$WORK/swforge/runs/$forged" > /dev/null 2>&1
check "rerun of a forged result: exit 3" test $? -eq 3
# 4. Deep TOML within the size limit is an error, not a crash; threads are capped.
python3 -c 'print(".".join(["a"] * 50000) + " = 1")' > "$WORK/deep.toml"
"$BIN" simulate --config "$WORK/deep.toml" > /dev/null 2> "$WORK/err.txt"
check "a 50 000-level dotted key: exit 2" test $? -eq 2
check "a deep key names the limit" grep -q "expected at most 64" "$WORK/err.txt"
{ echo 'name = "deep"'; echo '[config]'; cat "$WORK/deep.toml"; } > "$WORK/deepstudy.toml"
"$BIN" sweep "$WORK/deepstudy.toml" --dry-run > /dev/null 2> "$WORK/err.txt"
check "a deep study file: exit 2" test $? -eq 2
# 5. Failures are failures: reproduce refuses a NaN result (here on 100000 threads, capped).
printf '[tuner]\nbudget = 4\n' > "$WORK/budget4.toml"
"$BIN" reproduce --config "$WORK/budget4.toml" --threads 100000 --grid 3 --no-figures \
  --truth-dir "$WORK/rtruth" --out "$WORK/rnan" > /dev/null 2> "$WORK/err.txt"
check "reproduce with tuner.budget = 4: exit 1 (no crash on 100000 threads)" test $? -eq 1
check "reproduce: --threads capped at the cores" grep -q "more than the" "$WORK/err.txt"
check "reproduce: the reason on stderr" grep -q "stopped after" "$WORK/err.txt"
check "reproduce: REPORT.md says it failed" grep -q "FAILED" "$WORK/rnan/REPORT.md"
"$BIN" landscape --threads 100000 --points 4 --out "$WORK/land100k" > /dev/null 2> "$WORK/err.txt"
check "landscape --threads 100000: exit 0 (capped, no crash)" test $? -eq 0
check "landscape: --threads capped at the cores" grep -q "more than the" "$WORK/err.txt"
for h in 1e-300 1; do
  "$BIN" gradient --h "$h" > /dev/null 2> "$WORK/err.txt"
  check "gradient --h $h: exit 2" test $? -eq 2
  check "gradient --h $h: names --h" grep -q -- "--h = $h is invalid" "$WORK/err.txt"
done
"$BIN" simulate --kp "" > /dev/null 2> "$WORK/err.txt"
check "simulate --kp '': exit 2" test $? -eq 2
check "an empty value is named" grep -q "empty value" "$WORK/err.txt"
"$BIN" tune --controller "" --out "$WORK/empty" > /dev/null 2>&1
check "tune --controller '': exit 2" test $? -eq 2
# SIGTERM mid-sweep: no temporary is left, and the sweep resumes to a complete, mergeable folder.
cat > "$WORK/killstudy.toml" <<'TOML'
name = "kill"
repetitions = 6
[config.tuner]
kind = "random"
budget = 30
TOML
"$BIN" sweep "$WORK/killstudy.toml" --threads 1 --out "$WORK/swkill" > /dev/null 2>&1 &
killpid=$!
sleep 0.5
kill -TERM "$killpid" 2> /dev/null
wait "$killpid"
killrc=$?
check "SIGTERM: the sweep ends by the signal (or had finished)" test "$killrc" -eq 143 -o "$killrc" -eq 0
check "SIGTERM: no temporary file left" test -z "$(find "$WORK/swkill" -name '*.tmp.*' 2> /dev/null)"
"$BIN" sweep "$WORK/killstudy.toml" --out "$WORK/swkill" > "$WORK/kill.txt" 2>&1
check "SIGTERM: the sweep resumes" grep -q "0 failed" "$WORK/kill.txt"
"$BIN" merge "$WORK/swkill" > /dev/null 2>&1
check "SIGTERM: the resumed folder merges" test $? -eq 0
python3 -c 'print("[tuner]\nkind = \"" + "x" * 900000 + "\"")' > "$WORK/huge.toml"
"$BIN" simulate --config "$WORK/huge.toml" > /dev/null 2> "$WORK/err.txt"
check "a 900 KB value: exit 2" test $? -eq 2
check "a 900 KB value is quoted short" test "$(wc -c < "$WORK/err.txt")" -lt 2000

echo "cli: $pass passed, $fail failed"
test "$fail" -eq 0
