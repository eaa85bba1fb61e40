#!/usr/bin/python3
"""The README's result numbers, generated from committed result files.

README.md holds generated blocks between markers

    <!-- generated:NAME begin -->
    ...
    <!-- generated:NAME end -->

Each block is written by this script from one committed results folder (DATASETS below) and
the tunebench binary's own listings (`problems`, `gradient`); nothing in a block is typed by
hand. tests/readme_numbers_test.py (ctest `readme_numbers`) regenerates the blocks and fails on
any difference, and checks that the committed folders were made by this build's tuner set,
suite and reference.

    /usr/bin/python3 scripts/readme_numbers.py                 # rewrite the blocks in README.md
    /usr/bin/python3 scripts/readme_numbers.py --check         # exit 1 with a diff when stale
    /usr/bin/python3 scripts/readme_numbers.py --rerun paper-sota   # rerun a dataset's commands,
                                                     # replace its committed files, rewrite
    --tunebench BIN                                  # default: build/tunebench

A statement in a block that compares numbers ("SPSA does better under noise") is asserted when
the block is rendered: when the data no longer support it, rendering stops naming the claim, so
the prose has to be rewritten rather than going stale.
"""
import argparse
import difflib
import gzip
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

# The default suite's two-link problems: the ones archive/default/two-link/ holds runs of.
TWO_LINK = ["paper", "swinging-link", "arc", "arc-swinging-5-bound",
            "paper-noise-low", "swinging-link-noise-low", "arc-noise-low",
            "arc-swinging-5-bound-noise-low",
            "paper-noise-high", "swinging-link-noise-high", "arc-noise-high",
            "arc-swinging-5-bound-noise-high"]
SOTA_TUNERS = ["bo", "pagmo-cmaes", "pagmo-xnes", "nlopt-ln_bobyqa", "nlopt-gn_direct_l", "ift",
               "ift-p1", "ift-lm", "spsa", "ceres-lm", "random"]
SOTA_COMPARE = ["compare", "--tuners", ",".join(SOTA_TUNERS), "--repetitions", "10",
                "--budget", "100"]

# Each dataset: its committed folder, the commands that make it (tunebench arguments without
# --out; one sub-folder per command, "" for the folder itself), the files kept from each command's
# output (a name ending in .gz is the output's file of that name without .gz, gzipped).
SMALL_COMPARE_FILES = ["SUMMARY.md", "manifest.json", "config.toml", "ranking.csv",
                       "fixed_budget.csv", "fixed_target.csv", "reference.csv",
                       "beaten_reference.csv"]
DATASETS = {
    "reproduction": {
        "folder": "notebooks-data/reproduction",
        "runs": {"": ["reproduce", "--no-figures"]},
        "files": ["REPORT.md", "manifest.json", "config.toml", "controllers.csv",
                  "iterations_8.csv", "iterations_50.csv", "iterations_50_p1.csv",
                  "iterations_50_p0.csv"],
    },
    "suite-default": {
        "folder": "notebooks-data/suite-default",
        "runs": {"": ["compare", "--suite", "default", "--problems", ",".join(TWO_LINK),
                      "--instances", "1-5", "--against-archive", "--no-figures"]},
        "files": SMALL_COMPARE_FILES + ["runs.csv.gz", "ecdf.csv.gz"],
    },
    "paper-sota": {
        "folder": "notebooks-data/paper-sota",
        "runs": {"noise-free": SOTA_COMPARE + ["--no-figures"],
                 "noise-5": SOTA_COMPARE + ["--noise", "--no-figures"]},
        "files": SMALL_COMPARE_FILES + ["runs.csv"],
    },
}


class ClaimFailed(Exception):
    pass


def claim(holds, text):
    """A comparative statement of a block: rendering stops when the data no longer support it."""
    if not holds:
        raise ClaimFailed(f"the README claims '{text}', which the committed results no longer "
                          "support: rewrite the sentence in scripts/readme_numbers.py")


def command_text(args, out):
    return "build/tunebench " + " ".join(args) + f" --out {out}"


# ---------------------------------------------------------------------------------------------
# Number formatting

SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def g2(x):
    """Two significant figures, as the README's tables always had them."""
    return "∞" if math.isinf(x) else f"{x:.2g}"


def power(x):
    """3.4·10⁷ for large or tiny values, plain otherwise (two significant figures)."""
    if x == 0 or 1e-3 <= abs(x) < 1e3:
        return f"{x:.3g}"
    if 1e3 <= abs(x) < 1e4:
        return f"{x:.0f}"
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}·10{str(int(exponent)).translate(SUPERSCRIPT)}"


def thousands(n):
    return f"{int(n):,}".replace(",", " ")


def span(values):
    """'1–12' for consecutive integers, else a comma list."""
    values = sorted(values)
    if values == list(range(values[0], values[-1] + 1)) and len(values) > 2:
        return f"{values[0]}–{values[-1]}"
    return ", ".join(str(v) for v in values)


def seconds(s):
    return f"{s:.1f} s" if s < 60 else f"{int(s // 60)} min {s % 60:.0f} s"


# ---------------------------------------------------------------------------------------------
# What the binary says

def run_binary(binary, *args):
    return subprocess.run([str(binary), *args], check=True, capture_output=True,
                          text=True).stdout


def suite_listing(binary):
    """`tunebench problems`: {name: (id, dimension, description)} and the suites' lines."""
    problems, suites = {}, {}
    for line in run_binary(binary, "problems").splitlines():
        m = re.match(r"\s*(\d+) (\S+)\s+dim (\d+)\s+(.*)", line)
        if m:
            problems[m.group(2)] = (int(m.group(1)), int(m.group(3)), m.group(4))
        m = re.match(r"suite (\S+)\s+(\d+) problems × instances \[([\d, ]+)\], (\d+) repetitions",
                     line)
        if m:
            suites[m.group(1)] = {"problems": int(m.group(2)),
                                  "instances": [int(v) for v in m.group(3).split(",")],
                                  "repetitions": int(m.group(4))}
    return problems, suites


def noise_label(description):
    m = re.search(r"≈ (\d+ %) of RMS", description)
    return m.group(1) if m else "noise-free"


# ---------------------------------------------------------------------------------------------
# Reading committed folders

def folder(name):
    return ROOT / DATASETS[name]["folder"]


def manifest(path):
    with open(path / "manifest.json", encoding="utf-8") as f:
        return json.load(f)


def read_csv(path):
    return pd.read_csv(path)  # pandas reads .gz by its name


# ---------------------------------------------------------------------------------------------
# Block: what the reproduction finds

def render_reproduction(binary):
    d = folder("reproduction")
    rel = DATASETS["reproduction"]["folder"]
    report = (d / "REPORT.md").read_text(encoding="utf-8")
    m = manifest(d)
    it8 = read_csv(d / "iterations_8.csv")
    it50 = read_csv(d / "iterations_50.csv")
    ctl = read_csv(d / "controllers.csv").set_index("label")
    J0, J8, J50 = it8.J.iloc[0], it8.J.iloc[-1], it50.J.iloc[-1]
    kp0, kd0, kp8, kd8 = it8.kp.iloc[0], it8.kd.iloc[0], it8.kp.iloc[-1], it8.kd.iloc[-1]
    ratio = re.search(r"J\(ρ8\)/J\(ρ0\) = ([\d.]+) with this λ; whatever λ is, the ratio lies "
                      r"between the tracking ratio ([\d.]+) and the effort ratio ([\d.]+)\. "
                      r"The paper's 0\.75/2\.52 = ([\d.]+)", report)
    star = re.search(r"J\* = ([\d.]+) at ρ\* = \[([\d.]+), ([\d.]+)\]", report)
    gap = re.search(r"\| p = 2 \|[^\n]*\| ([\d.]+) \|\n", report)
    if not (ratio and star and gap):
        raise ClaimFailed(f"{rel}/REPORT.md no longer states the λ-free check, J* or the p = 2 "
                          "gap in the form this script reads")
    r, lo, hi, paper_ratio = (float(v) for v in ratio.groups())
    # The paper's values (constants): J(ρ0) ≈ 2.52, J(ρ8) ≈ 0.75 at ρ8 = [40.32, 1.2].
    claim(J8 < J0 and kp8 > kp0 and kd8 > kd0, "IFT lowers J and raises both gains")
    claim(abs(J8 - 0.75) > 0.1 * 0.75, "the default step size does not reproduce J8 ≈ 0.75")
    claim(not (min(lo, hi) <= paper_ratio <= max(lo, hi)), "0.30 lies outside the λ interval")
    arc, i8 = ctl.loc["arc"], ctl.loc["i8"]
    arc_peak, i8_peak = max(arc.peak_tau1, arc.peak_tau2), max(i8.peak_tau1, i8.peak_tau2)
    claim(i8_peak < arc_peak < 1.25 * i8_peak, "ARC's torques are slightly larger")
    claim(arc.rms_error < i8.rms_error, "ARC has the smaller RMS error over the period")
    claim(arc.rms_error_late > 0.9 * 0.05, "ARC holds θ1 + θ2 near its initial −0.05")
    return f"""What the reproduction finds (`build/tunebench reproduce --no-figures`, committed in
[`{rel}/`]({rel}/REPORT.md): its REPORT.md, iterations and controller CSVs; the numbers of
your run are in your `REPORT.md`): with λ = {m['lambda']:.6g} calibrated so that J(ρ0) = {J0:.4f}
(the paper's 2.52), IFT with the default step size (p = 2, a = {m['step_a']:.6g}) lowers J and
raises both gains, but it does not reproduce the paper's iteration-8 point, J ≈ 0.75 with kP =
40.32, kD = 1.2: it reaches J = {J8:.4f} at ρ8 = [{kp8:.4f}, {kd8:.4f}], and no single step size
does (`reproduce --calibrate`'s scan) — and the paper's own reported gains give J(ρ8)/J(ρ0) =
{r:.4f} with this λ and between {lo:.4f} and {hi:.4f} for *every* λ, not the paper's 0.75/2.52 =
{paper_ratio:.2f}. The p = 2 schedule freezes far from the optimum of J on the box ([misprint
4](docs/misprints.md)): J = {J50:.4f} after 50 iterations against J* = {float(star.group(1)):.4f}
at ρ* = [{float(star.group(2)):.3f}, {float(star.group(3)):.3f}] (gap {float(gap.group(1)):.3g}).
Against ARC (a reconstruction, [docs/arc.md](docs/arc.md)), ARC's peak torque is slightly larger
({arc_peak:.2f} against {i8_peak:.2f} N·m), as the paper says, but ARC holds θ1 + θ2 near its
initial −0.05 (RMS {arc.rms_error_late:.3f} rad over the last quarter of the period) and has the
smaller RMS error over the period ({arc.rms_error:.4f} against {i8.rms_error:.4f} rad), while the
tuned PD controller oscillates."""


# ---------------------------------------------------------------------------------------------
# Block: the default suite (its two-link problems, graded from the archive)

def ecdf_areas(ecdf):
    """Exact area under each per-problem runtime ECDF (experiments/studies/coco.cc, EcdfArea)."""
    out = {}
    for (scope, tuner), g in ecdf.groupby(["scope", "tuner"], sort=False):
        F = g.sort_values("experiments").fraction.to_list()
        B = len(F)
        area = sum(F[e - 1] * (math.log(e + 1) - math.log(e)) for e in range(1, B))
        out[(scope, tuner)] = area / math.log(B) if B > 1 else F[0]
    return out


def render_suite(binary):
    d = folder("suite-default")
    rel = DATASETS["suite-default"]["folder"]
    args = DATASETS["suite-default"]["runs"][""]
    m = manifest(d)
    listing, suites = suite_listing(binary)
    ranking = read_csv(d / "ranking.csv")
    runs = read_csv(d / "runs.csv.gz")
    reference = read_csv(d / "reference.csv")
    fixed = read_csv(d / "fixed_budget.csv")
    beaten = read_csv(d / "beaten_reference.csv")
    areas = ecdf_areas(read_csv(d / "ecdf.csv.gz"))

    problems = m["problems"]
    instances = sorted({i["instance"] for i in m["instances"]})
    ids = [listing[p][0] for p in problems]
    default = suites["default"]
    missing = [p for p, (pid, _, _) in sorted(listing.items(), key=lambda kv: kv[1][0])
               if p not in problems]
    missing_ids = [listing[p][0] for p in missing]
    dims = reference.groupby("problem").dimension.first().to_dict()
    bases = [p for p in problems if noise_label(listing[p][2]) == "noise-free"]
    levels = {}  # suffix -> label
    for p in problems:
        if p in bases:
            continue
        base = max((b for b in bases if p.startswith(b + "-")), key=len)
        levels.setdefault(p[len(base):], noise_label(listing[p][2]))
    tuners = m["tuners"]

    # ranking per scope
    scopes = list(dict.fromkeys(ranking.scope))
    cell = {}
    for row in ranking.itertuples():
        if row.applicable == 1:
            cell[(row.scope, row.tuner)] = (row.ecdf_area, row.rank, row.rank_lo95, row.rank_hi95)
    order_key = {}
    for t in tuners:
        key = []
        for s in scopes:
            key.append(cell[(s, t)][1] if (s, t) in cell else 1e9)
        order_key[t] = key
    order = sorted(tuners, key=lambda t: order_key[t])

    def scope_head(s):
        if s == "all problems":
            return "all problems"
        dim = int(s.split()[-1])
        names = [f"`{b}`" for b in bases if dims[b] == dim]
        return f"dim {dim} ({', '.join(names)})"

    def rank_cell(s, t):
        if (s, t) not in cell:
            return "—"
        area, rank, lo, hi = cell[(s, t)]
        text = f"{area:.3f} [{lo:.0f}, {hi:.0f}]"
        return f"**{text}**" if lo == 1 else text

    # noise: mean per-problem area over the base problems a tuner ran, per noise level
    def mean_area(t, suffix):
        vals = [areas[(b + suffix, t)] for b in bases if (b + suffix, t) in areas]
        return sum(vals) / len(vals) if vals else float("nan")

    suffixes = [""] + list(levels)
    noise = {t: [mean_area(t, s) for s in suffixes] for t in tuners}
    per_tuner = runs.groupby("tuner")
    diverged = (per_tuner.diverged.sum() / per_tuner.experiments.sum() * 100).to_dict()
    torque = per_tuner.peak_torque.median().to_dict()

    head = ("| tuner | " + " | ".join(scope_head(s) for s in scopes)
            + " | mean area per problem: " + " → ".join(["noise-free"] + list(levels.values()))
            + " | diverged experiments per 100 | median peak torque of a run [N·m] |")
    lines = [head, "|" + "---|" * (len(scopes) + 4)]
    for t in order:
        lines.append(f"| `{t}` | " + " | ".join(rank_cell(s, t) for s in scopes)
                     + " | " + " → ".join(f"{v:.3f}" for v in noise[t])
                     + f" | {diverged[t]:.3g} | {power(torque[t])} |")
    table = "\n".join(lines)

    # fixed-budget medians at each noise-free problem's full budget
    full = {b: int(fixed[fixed.problem == b].budget.max()) for b in bases}
    fb = fixed.set_index(["problem", "tuner", "budget"]).median_gap
    fl = ["| tuner | " + " | ".join(f"`{b}` at {full[b]}" for b in bases) + " |",
          "|" + "---|" * (len(bases) + 1)]
    for t in order:
        vals = [g2(fb[(b, t, full[b])]) if (b, t, full[b]) in fb.index else "—" for b in bases]
        fl.append(f"| `{t}` | " + " | ".join(vals) + " |")
    fixed_table = "\n".join(fl)

    # computed sentences
    leaders = {s: [t for t in order if (s, t) in cell and cell[(s, t)][2] == 1] for s in scopes}
    n_all = sum(1 for t in tuners if ("all problems", t) in cell)
    not_all = [t for t in tuners if ("all problems", t) not in cell]
    not_all_problems = sorted({p for t in not_all for p in runs[runs.tuner == t].problem})
    loss = sorted(tuners, key=lambda t: noise[t][-1] - noise[t][0])
    arc = reference[reference.problem == "arc"]
    margin = (arc.J_ref - arc.J_star) / arc.J_star * 100
    safest = [t for t in order if diverged[t] == 0]
    worst = sorted(tuners, key=lambda t: -diverged[t])[:3]
    claim(diverged[worst[0]] > 10, "a tuner that wins on speed would crash a real arm often")
    dim_rank = {s: {t: int(cell[(s, t)][1]) for t in tuners if (s, t) in cell} for s in scopes}
    claim(dim_rank["dimension 4"].get("nlopt-gn_direct_l") == 1, "DIRECT-L leads on swinging-link")
    local = {"nlopt-ln_neldermead", "nlopt-ln_cobyla", "nlopt-ln_sbplx", "nlopt-ln_bobyqa"}
    claim(set(leaders["dimension 5"]) <= local, "the local methods do best on the 5-gain ARC problem")
    ranked = sorted(dim_rank["all problems"].values())
    claim(all(dim_rank["all problems"][t] > ranked[len(ranked) // 2]
              for t in ("pagmo-cmaes", "pagmo-xnes")), "CMA-ES and xNES rank in the lower half")
    claim(all(noise[t][-1] < noise[t][0] for t in loss[:4]), "the IFTs and Ceres lose under noise")
    n_runs, n_exp = len(runs), runs.experiments.sum()
    expected = len(tuners) * len(problems) * len(instances) * m["repetitions"]
    ift_like = [t for t in not_all]
    claim(n_runs == expected - sum(
        (len(problems) - len(runs[runs.tuner == t].problem.unique())) * len(instances)
        * m["repetitions"] for t in ift_like), "the run count is tuners × problems × instances × reps")

    problem_list = ", ".join(f"`{p}`" for p in problems)
    beaten_text = ("no run beat J* by more than its precision (`beaten_reference.csv` is empty)"
                   if beaten.empty else
                   f"{len(beaten)} runs beat J* by more than its precision (`beaten_reference.csv`)")
    return f"""What the default suite says on its two-link problems. The committed
[`{rel}/`]({rel}/SUMMARY.md) (SUMMARY.md, `ranking.csv`, `reference.csv`, the fixed-budget and
fixed-target tables, `runs.csv.gz`, per-problem runtime ECDFs `ecdf.csv.gz`, `manifest.json`)
grades the runs of the shipped archive ([`archive/`](archive/README.md), made by this build;
nothing is rerun): {len(tuners)} tuners × {len(problems)} of the default suite's {default['problems']}
problems (ids {span(ids)}: {problem_list}) × instances {span(instances)} × {m['repetitions']}
repetitions, {m['budget_per_gain']} experiments per gain, reference {m['reference_version']};
{thousands(n_runs)} runs, {thousands(n_exp)} charged experiments ({runs.wall_s.sum() / 60:.1f}
tuner-minutes when they were made; grading them took {seconds(m['wall_seconds'])} on
{m['threads']} threads). Problems
{span(missing_ids)} (the serial arms: {', '.join(f'`{p}`' for p in missing)}) are not in it: the
archive holds no runs of them, and the full suite takes hours on 2 cores (the PUMA 560's 12 gains).
Made by

```bash
{command_text(args, 'notebooks-data/results/suite-default')}
```

(`scripts/readme_numbers.py --rerun suite-default` reruns it into a temporary folder and
replaces the committed files; the script writes every block of README.md marked `generated`, and
ctest `readme_numbers` fails when a block, a committed file or this build disagree). Ranking cells: the area under the recommendation's runtime ECDF
pooled over the scope, and the 95 % rank interval from resampling base instances (bold: the
interval reaches rank 1); — the tuner did not run every problem of the scope ({', '.join(f'`{t}`' for t in not_all)}
tune only {', '.join(f'`{p}`' for p in not_all_problems)}, so {n_all} tuners are ranked over all
problems). The noise column is the mean over the noise-free problems a tuner ran of each
problem's ECDF area, then of its noisy variants; diverged experiments and peak torques are over
every experiment of every run.

{table}

Median gap of the recommendation at each noise-free problem's full budget (50 × gains
experiments; `fixed_budget.csv` has 10, 30 and 100 too):

{fixed_table}

- Rank intervals reaching 1: {'; '.join(f"{s}: {', '.join(f'`{t}`' for t in leaders[s])}" for s in scopes)}.
- Under noise (noise-free → {' → '.join(levels.values())}) the largest losses of mean area are
  {', '.join(f"`{t}` ({noise[t][0]:.3f} → {noise[t][-1]:.3f})" for t in loss[:4])}: their
  difference quotients and gradient estimates see the noise; the smallest are
  {', '.join(f"`{t}` ({noise[t][0]:.3f} → {noise[t][-1]:.3f})" for t in loss[-3:][::-1])}.
- What it costs the plant: {', '.join(f"`{t}` ran {diverged[t]:.3g} diverged experiments per 100 (median peak torque of a run {power(torque[t])} N·m)" for t in worst)};
  no experiment diverged for {', '.join(f'`{t}`' for t in safest)}. A tuner that wins on speed
  here would crash a real arm often.
- Part of DIRECT-L's lead on `swinging-link` is its first point, the box's (geometric) centre,
  which lies near the optimum's basin on that problem; CMA-ES and xNES (ranks
  {dim_rank['all problems']['pagmo-cmaes']} and {dim_rank['all problems']['pagmo-xnes']} of
  {len(ranked)} over all problems) pay for their population's generations at these budgets; the
  local methods lead on the 5-gain ARC problem.
- `arc`'s instances have J_ref only {margin.min():.0f}–{margin.max():.0f} % above J*, so every
  gap there is relative to a small margin.
- The reference held: {beaten_text}."""


# ---------------------------------------------------------------------------------------------
# Block: the state of the art on the paper's problem

def render_sota(binary):
    d = folder("paper-sota")
    rel = DATASETS["paper-sota"]["folder"]
    clean, noisy = d / "noise-free", d / "noise-5"
    mc, mn = manifest(clean), manifest(noisy)
    with open(noisy / "config.toml", "rb") as f:
        cfg = tomllib.load(f)
    fraction = cfg["compare"]["noise_fraction"]
    ceres_step = cfg["tuner"]["ceres"]["relative_step"]
    fc = read_csv(clean / "fixed_budget.csv").set_index(["tuner", "budget"]).median_gap
    fn = read_csv(noisy / "fixed_budget.csv").set_index(["tuner", "budget"]).median_gap
    budgets = sorted(read_csv(clean / "fixed_budget.csv").budget.unique())
    last = budgets[-1]
    tuners = sorted(mc["tuners"], key=lambda t: fc[(t, last)])
    lines = ["| tuner | " + " | ".join([f"noise-free, {budgets[0]}"] + [str(b) for b in budgets[1:]]
                                       + [f"{fraction * 100:.0f} % noise, {budgets[0]}"]
                                       + [str(b) for b in budgets[1:]]) + " |",
             "|---" * (2 * len(budgets) + 1) + "|"]
    for t in tuners:
        lines.append(f"| `{t}` | " + " | ".join([g2(fc[(t, b)]) for b in budgets]
                                                + [g2(fn[(t, b)]) for b in budgets]) + " |")
    table = "\n".join(lines)
    date = mc["finished"][:10]
    inst = mc["instances"][0]
    runs_noisy = read_csv(noisy / "runs.csv")
    steps = [float(s) for s in runs_noisy[runs_noisy.tuner == "ceres-lm"].message.str.extract(
        r"difference step ([\d.eE+-]+) for output noise")[0].dropna()]
    grad = run_binary(binary, "gradient", "--kp", "92.8", "--kd", "8.5")
    grad_error = float(re.search(r"relative error ([\d.]+) %", grad).group(1))

    def c(t, b=None):
        return fc[(t, b or last)]

    def n(t, b=None):
        return fn[(t, b or last)]

    claim(c("bo", 30) < 1e-5 and n("bo", 30) < 1e-4, "BO is data-efficient noise-free and noisy")
    claim(c("nlopt-gn_direct_l", 30) < 1e-4, "DIRECT-L is as good noise-free")
    claim(c("pagmo-cmaes", 30) > 10 * c("pagmo-cmaes"), "CMA-ES catches up by 100 experiments")
    claim(c("nlopt-ln_bobyqa") < 1e-12 and n("nlopt-ln_bobyqa") > 1e-3,
          "BOBYQA reaches the optimum noise-free but stalls under noise")
    claim(n("spsa") < c("spsa"), "SPSA does better under noise than without")
    claim(c("ift-lm", 30) == c("ift-lm"), "ift-lm stops")
    claim(c("ift-p1") < c("ift-lm") < c("ift"), "ift-p1 passes the region where ift-lm stops")
    claim(c("ift") > 0.3, "the paper's schedule freezes")
    claim(grad_error > 50, "IFT's gradient estimate is far off at [92.8, 8.5]")
    claim(steps and min(steps) > 1e3 * ceres_step, "Ceres raises its difference step under noise")
    return f"""**The state of the art on the paper's problem** (measured on {date}; committed in
[`{rel}/`]({rel}/noise-free/SUMMARY.md), `noise-free/` and `noise-{fraction * 100:.0f}/`;
{mc['repetitions']} repetitions from log-uniform starts, median noise-free gap
$(J - J^\\ast)/(J_{{\\rm ref}} - J^\\ast)$ on `paper` instance 1's shipped reference
({mc['reference_version']}, J* = {inst['J_star']:.6g}) of each tuner's *recommendation* — the
point it would hand over, [docs/tuners.md](docs/tuners.md#recommendations) — after
{', '.join(str(b) for b in budgets[:-1])} and {last} experiments;
`{' '.join(SOTA_COMPARE)} [--noise]`, {mc['wall_seconds']:.0f} s and {mn['wall_seconds']:.0f} s
wall on {mc['threads']} threads; here {fraction * 100:.0f} % noise is σ = {fraction} × RMS(y) at ρ0
= {mn['instances'][0]['noise_sigma']:.3g}, `compare --noise`'s rule for the configuration's own
problem; ordered by the noise-free median at {last}):

{table}

- Bayesian optimisation is the data-efficient tuner the control literature reports: a gap of
  {g2(c('bo', 30))} in 30 experiments noise-free and {g2(n('bo', 30))} under {fraction * 100:.0f} % noise.
  DIRECT-L is as good noise-free ({g2(c('nlopt-gn_direct_l', 30))} in 30; helped by starting
  at the box's centre, which ignores ρ0).
- CMA-ES needs its population's generations: {g2(c('pagmo-cmaes', 30))} at 30 experiments,
  {g2(c('pagmo-cmaes'))} at {last}. BOBYQA reaches the optimum to rounding by {last} experiments
  noise-free ({g2(c('nlopt-ln_bobyqa'))}) but stalls at {g2(n('nlopt-ln_bobyqa'))} under noise.
  SPSA does better under noise ({g2(n('spsa'))}) than without ({g2(c('spsa'))}): its difference
  step grows with the noise (docs/tuners.md#noise), which helps on this problem.
- IFT's gradient is exact only for the nominal loop. Here the plant has a time-varying mass
  uncertainty, and the estimate is far off over part of the box: {grad_error:.0f} % from central
  differences at ρ = [92.8, 8.5] (`tunebench gradient --kp 92.8 --kd 8.5`). `ift-lm`'s
  backtracking therefore finds no decrease there and stops honestly at a gap of
  {g2(c('ift-lm'))}. `ift-p1`'s large early steps pass through that region to a gap of
  {g2(c('ift-p1'))}. The paper's schedule (`ift`) freezes ({g2(c('ift'))}).
- Under noise, Ceres raises its difference step from {ceres_step:g} to {min(steps):.2g}–{max(steps):.2g}
  in log gains, by the rule in [docs/tuners.md](docs/tuners.md#noise). It reaches a gap of
  {g2(n('ceres-lm'))}, and its message says when a tolerance stop compared noisy values."""


BLOCKS = {
    "reproduction": render_reproduction,
    "suite-default": render_suite,
    "paper-sota": render_sota,
}


# ---------------------------------------------------------------------------------------------
# README editing

def marker(name, which):
    return f"<!-- generated:{name} {which} -->"


def render(text, binary):
    """README text with every block regenerated; raises when a marker is missing."""
    for name, fn in BLOCKS.items():
        begin, end = marker(name, "begin"), marker(name, "end")
        if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
            raise ClaimFailed(f"README.md must hold '{begin}' … '{end}' exactly once")
        body = fn(binary)
        pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
        text = pattern.sub(lambda _: f"{begin}\n{body}\n{end}", text)
    return text


def check(binary):
    """The unified diff between README.md and its regenerated form ('' when they agree)."""
    old = README.read_text(encoding="utf-8")
    new = render(old, binary)
    return "".join(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                        "README.md (committed)", "README.md (regenerated)"))


def rerun(name, binary):
    spec = DATASETS[name]
    dest = ROOT / spec["folder"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for sub, args in spec["runs"].items():
            out = tmp / (sub or "out")
            cmd = [str(binary), *args, "--out", str(out), "--truth-dir", str(tmp / "truth")]
            print("running:", " ".join(cmd), flush=True)
            subprocess.run(cmd, check=True, cwd=ROOT)
            target = dest / sub if sub else dest
            if target.exists():
                shutil.rmtree(target)
            target.mkdir(parents=True)
            for f in spec["files"]:
                if f.endswith(".gz"):
                    with open(out / f[:-3], "rb") as src, open(target / f, "wb") as raw:
                        with gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as z:
                            shutil.copyfileobj(src, z)
                else:
                    shutil.copy(out / f, target / f)
    print(f"{name}: {dest.relative_to(ROOT)} replaced")


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tunebench", default=str(ROOT / "build" / "tunebench"))
    ap.add_argument("--check", action="store_true", help="exit 1 with a diff when README is stale")
    ap.add_argument("--rerun", choices=list(DATASETS) + ["all"], action="append", default=[])
    a = ap.parse_args(argv)
    binary = Path(a.tunebench).resolve()
    try:
        if a.check:
            diff = check(binary)
            sys.stdout.write(diff or "README.md: every generated block is up to date\n")
            return 1 if diff else 0
        for name in (list(DATASETS) if "all" in a.rerun else a.rerun):
            rerun(name, binary)
        text = README.read_text(encoding="utf-8")
        new = render(text, binary)
        if new != text:
            tmp = README.with_name(".README.md.tmp")
            tmp.write_text(new, encoding="utf-8")
            os.replace(tmp, README)
            print("README.md: generated blocks rewritten")
        else:
            print("README.md: every generated block is up to date")
        return 0
    except ClaimFailed as e:
        print(f"readme_numbers: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
