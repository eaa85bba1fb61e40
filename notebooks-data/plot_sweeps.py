#!/usr/bin/python3
"""Figures of the ablation studies (experiments/study-files/*.toml) from merged sweep CSVs.

    /usr/bin/python3 notebooks-data/plot_sweeps.py STUDY_NAME DIR [LANDSCAPE_DIR]

(/usr/bin/python3: Debian's Python, which has python3-matplotlib and python3-pandas.)

STUDY_NAME is step_size, lambda, noise or injection_scale (any other name gets a generic figure
of the final J against the numeric axis with the most values); DIR holds the merged runs.csv and
iterations.csv (`tunebench sweep STUDY --out DIR && tunebench merge DIR`); LANDSCAPE_DIR holds
`tunebench landscape --out LANDSCAPE_DIR` (landscape.csv, landscape.json) for J* and ρ*.
The figure is written to DIR/STUDY_NAME.pdf, .png (300 dpi) and .svg (atomically; the style of
plotting.py; recorded with its caption in DIR/.figures.json) and a small summary table to DIR/STUDY_NAME_summary.csv. Repetitions of a
setting are drawn as a band: the median line and the min–max band over them.

The noise and injection_scale figures also call the tunebench program (the environment
variable TUNEBENCH, else build/tunebench beside this folder, else `tunebench` on PATH) to
measure the noise-free J of the final gains and IFT's gradient against finite differences;
without it those parts are skipped.
"""
import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import plotting  # first: it selects the backend and the style
from plotting import save

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

N_SAMPLES = 12566  # samples of one experiment: J = 1/(2N) Σ …
HERE = os.path.dirname(os.path.abspath(__file__))


# ---------------------------------------------------------------------------------- loading

def load(folder):
    """runs.csv (`tunebench merge`: one column per axis key, repetition, final and best values)
    with the final iterate's columns (final_*) from iterations.csv."""
    runs = pd.read_csv(os.path.join(folder, "runs.csv"))
    iters = pd.read_csv(os.path.join(folder, "iterations.csv"))
    for key in [k for k in runs.columns if "." in k and runs[k].dtype == object]:
        if runs[key].astype(str).str.startswith("[").all():  # an array-valued axis: tuples
            runs[key] = runs[key].map(lambda text: tuple(json.loads(text)))
    last = iters.sort_values("iteration").groupby("run_id").tail(1).set_index("run_id")
    for col in ("iteration", "kp", "kd", "J", "J_tracking", "J_effort"):
        runs["final_" + col] = runs["run_id"].map(last[col])
    return runs, iters


def J_at_iteration(iters, runs, k):
    at = iters[iters["iteration"] == k].set_index("run_id")["J"]
    return runs["run_id"].map(at)


def load_landscape(folder):
    if not folder:
        return None, None
    land = pd.read_csv(os.path.join(folder, "landscape.csv"))
    meta_path = os.path.join(folder, "landscape.json")
    meta = json.load(open(meta_path)) if os.path.exists(meta_path) else None
    return land, meta


def J_star(land, meta):
    if meta and "J_star" in meta:
        return meta["J_star"]
    return float(land["J"].min()) if land is not None else None


def tunebench_binary():
    for cand in (os.environ.get("TUNEBENCH"), os.path.join(HERE, "..", "build", "tunebench"),
                 shutil.which("tunebench")):
        if cand and os.path.isfile(cand) and os.access(cand, os.X_OK):
            return cand
    return None


def run_json(args):
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def true_J(binary, gains):
    """Noise-free J (calibrated λ, default scenario) at each (kp, kd)."""
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        res = list(pool.map(lambda g: run_json([binary, "simulate", "--kp", repr(g[0]), "--kd",
                                                 repr(g[1]), "--json"]), gains))
    return np.array([r["J"] for r in res])


def band(ax, x, g, col, label, colour, marker="o", **style):
    """Median line and min–max band of g[col] grouped by g[x] (over the repetitions of each
    setting: no zig-zag through them)."""
    q = g.groupby(x)[col].agg(["median", "min", "max"]).sort_index()
    line, = ax.plot(q.index, q["median"], marker=marker, label=label, color=colour, **style)
    if (q["max"] > q["min"]).any():
        ax.fill_between(q.index, q["min"], q["max"], color=line.get_color(), alpha=0.18, lw=0)
    return q


C = plotting.PALETTE[1:]  # Okabe–Ito without black (black is for references: J*, fronts)
DASHED = (0, (5, 2))


def label_axis(key):
    """Mathtext for the study axes' keys."""
    return {"tuner.ift.step_a": r"step size $a$ ($\gamma_k = a/k^p$)",
            "cost.lambda": r"$\lambda$",
            "noise.sigma_y": r"$\sigma_y = \sigma_{\dot y}$",
            "tuner.ift.injection_scale": r"injection scale $s$ ($r^2 = -s\,y^1$)"}.get(key, key)


# ---------------------------------------------------------------------------------- studies

def step_size(folder, land, meta):
    runs, iters = load(folder)
    runs["J8"] = J_at_iteration(iters, runs, 8)
    runs["J50"] = runs["final_J"]
    last = int(runs["final_iteration"].median())
    js = J_star(land, meta)
    starts = list(dict.fromkeys(runs["tuner.initial_gains"]))
    a = "tuner.ift.step_a"
    fig, axs = plotting.subplots(1, len(starts), height=2.5, sharey=True)
    axs = axs[0]
    for ax, rho0 in zip(axs, starts):
        g = runs[runs["tuner.initial_gains"] == rho0]
        for i, (p, gp) in enumerate(g.groupby("tuner.ift.step_p")):
            band(ax, a, gp, "J8", f"$p = {p}$, 8 iterations", C[i], marker="o", ls=DASHED)
            band(ax, a, gp, "J50", f"$p = {p}$, {last} iterations", C[i], marker="s")
        if js:
            ax.axhline(js, color="k", lw=0.8, ls=":", label=f"$J^* = {js:.4g}$")
        plotting.log_axis(ax, "x")
        plotting.log_axis(ax, "y")
        ax.set_xlabel(label_axis(a))
        ax.set_title(rf"$\rho_0 = [{rho0[0]:g}, {rho0[1]:g}]$")
        ax.grid(which="minor", alpha=0.1)
    axs[0].set_ylabel(r"$J$ at the iterate")
    plotting.legend_outside(axs[-1])
    plotting.save_with_caption(fig, os.path.join(folder, "step_size.png"), CAPTIONS["step_size"])
    cols = ["tuner.initial_gains", "tuner.ift.step_p", "tuner.ift.step_a", "J8", "J50", "best_J"]
    # Experiments to the targets of `tunebench compare`: the first experiment after which the
    # normalised gap (best J − J*)/(J(ρ0) − J*) is at or below each target.
    exp_csv = os.path.join(folder, "experiments.csv")
    if js is not None and os.path.exists(exp_csv):
        exps = pd.read_csv(exp_csv).sort_values(["run_id", "experiment"])
        for target in (1e-1, 1e-2, 1e-3):
            hit = {}
            for run_id, g in exps.groupby("run_id"):
                j0 = g["J"].iloc[0]
                gap = (g["best_J"] - js) / (j0 - js)
                reached = g["experiment"][gap <= target]
                hit[run_id] = float(reached.iloc[0]) if len(reached) else np.nan
            col = f"experiments_to_gap_{target:g}"
            runs[col] = runs["run_id"].map(hit)
            cols.append(col)
    runs[cols].sort_values(cols[:3]).to_csv(os.path.join(folder, "step_size_summary.csv"),
                                            index=False)


def pareto_front(tr, ef):
    """Indices of the non-dominated points (lower-left staircase) of (tr, ef)."""
    order = np.argsort(tr, kind="stable")
    front, best = [], np.inf
    for i in order:
        if ef[i] < best:
            front.append(i)
            best = ef[i]
    return np.array(front)


def lambda_study(folder, land, meta):
    runs, _ = load(folder)
    lam_key = "cost.lambda"
    lams = np.sort(runs[lam_key].unique())
    last = int(runs["final_iteration"].median())
    fig, axs = plotting.subplots(2, 2, height=6.2)
    ax_rho, ax_J, ax_gap, ax_p = axs.ravel()
    sched = runs.groupby(["tuner.ift.step_p", "tuner.ift.step_a"]).groups
    rows = []
    if land is not None:
        tr, ef = land["J_tracking"].to_numpy(), land["J_effort"].to_numpy()
        ok = np.isfinite(tr) & np.isfinite(ef)
        lam_fine = np.logspace(np.log10(lams.min()), np.log10(lams.max()), 101)
        best = [np.nanargmin(np.where(ok, tr + l * ef, np.inf)) for l in lam_fine]
        ax_rho.plot(lam_fine, land["kp"].to_numpy()[best], "k-", lw=1.3,
                    label=r"$k_P^*(\lambda)$ (grid)")
        ax_rho.plot(lam_fine, land["kd"].to_numpy()[best], color="k", ls=DASHED, lw=1.3,
                    label=r"$k_D^*(\lambda)$ (grid)")
        ax_J.plot(lam_fine, (tr + 0 * ef)[best] + lam_fine * ef[best], "k-", lw=1.3,
                  label=r"$J^*(\lambda)$ (grid)")
        for l in lams:
            i = np.nanargmin(np.where(ok, tr + l * ef, np.inf))
            rows.append({"lambda": l, "grid_J_star": tr[i] + l * ef[i], "grid_kp": land["kp"][i],
                         "grid_kd": land["kd"][i]})
        front = pareto_front(np.where(ok, tr, np.inf), np.where(ok, ef, np.inf))
        ax_p.scatter(2 * N_SAMPLES * tr[ok], 2 * N_SAMPLES * ef[ok], s=2, color="0.8",
                     label="grid points", rasterized=True)
        ax_p.plot(2 * N_SAMPLES * tr[front], 2 * N_SAMPLES * ef[front], "k-", lw=1.3,
                  label="Pareto front (grid)")
    summary = pd.DataFrame(rows)
    cmap = plt.cm.viridis
    norm = plt.matplotlib.colors.LogNorm(lams.min(), lams.max())
    for i, ((p, a), idx) in enumerate(sorted(sched.items())):
        g = runs.loc[idx]
        c = C[i]
        lab = f"IFT $p = {p}$, $a = {a:.3g}$"
        band(ax_rho, lam_key, g, "final_kp", f"{lab}: $k_P$", c, marker="o")
        band(ax_rho, lam_key, g, "final_kd", f"{lab}: $k_D$", c, marker="s", mfc="white",
             ls=DASHED)
        band(ax_J, lam_key, g, "final_J", f"{lab}: final $J$", c, marker="o")
        mk = "o" if i == 0 else "^"
        ax_p.scatter(2 * N_SAMPLES * g["final_J_tracking"], 2 * N_SAMPLES * g["final_J_effort"],
                     c=g[lam_key], cmap=cmap, norm=norm, marker=mk, s=30, edgecolor=c,
                     linewidth=1.2, label=f"{lab}: end points", zorder=3)
        if len(summary):
            # Medians over repetitions (the study has none: λ's runs are noise-free).
            med = g.groupby(lam_key)[["final_kp", "final_kd", "final_J", "final_J_tracking",
                                      "final_J_effort"]].median().reset_index()
            summary = summary.merge(
                med.rename(columns={lam_key: "lambda"}).add_prefix(f"p{p}_").rename(
                    columns={f"p{p}_lambda": "lambda"}), on="lambda")
    if len(summary):
        for i, p in enumerate(sorted(runs["tuner.ift.step_p"].unique())):
            a = runs[runs["tuner.ift.step_p"] == p]["tuner.ift.step_a"].iloc[0]
            rel = (summary[f"p{p}_final_J"] - summary["grid_J_star"]) / summary["grid_J_star"]
            summary[f"p{p}_rel_gap"] = rel
            ax_gap.plot(summary["lambda"], rel.abs().clip(lower=1e-4), "o-",
                        color=C[i], label=f"IFT $p = {p}$, $a = {a:.3g}$")
        ax_gap.set_ylabel(r"$|J_\mathrm{IFT} - J^*_\mathrm{grid}|\,/\,J^*_\mathrm{grid}$")
        ax_gap.set_title("IFT's relative gap to the (unpolished) grid optimum")
        plotting.legend_outside(ax_gap, where="below", ncol=2)
    for ax in (ax_rho, ax_J, ax_gap):
        plotting.log_axis(ax, "x")
        plotting.log_axis(ax, "y")
        ax.set_xlabel(label_axis(lam_key))
        ax.grid(which="minor", alpha=0.1)
    ax_rho.set_ylabel(r"gain ($k_P$ [1/s²], $k_D$ [1/s])")
    ax_rho.set_title(r"Optimal gains $\rho^*(\lambda)$ and IFT's end points")
    plotting.legend_outside(ax_rho, where="below", ncol=2)
    ax_J.set_ylabel(r"$J$")
    ax_J.set_title(rf"$J^*(\lambda)$ and IFT's final $J$ ({last} iterations)")
    plotting.legend_outside(ax_J, where="below")
    plotting.log_axis(ax_p, "x")
    plotting.log_axis(ax_p, "y")
    ax_p.set_xlabel(r"tracking energy $\Sigma_k \|\tilde y_k\|^2$")
    ax_p.set_ylabel(r"effort energy $\Sigma_k \|w_k\|^2$")
    ax_p.set_title("Tracking against effort")
    ax_p.grid(which="minor", alpha=0.1)
    ax_p.legend(loc="upper left")  # the corner no (tracking, effort) pair reaches
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax_p, label=r"$\lambda$")
    plotting.save_with_caption(fig, os.path.join(folder, "lambda.png"), CAPTIONS["lambda"])
    (summary if len(summary) else runs).to_csv(os.path.join(folder, "lambda_summary.csv"),
                                               index=False)


def add_true_gap(runs, folder, js):
    """Noise-free J of each run's final gains (cached in DIR/true_J.csv) and its gap to J*."""
    cache = os.path.join(folder, "true_J.csv")
    if os.path.exists(cache):
        tj = pd.read_csv(cache).set_index("run_id")["true_J"]
        if set(runs["run_id"]) <= set(tj.index):
            runs["true_J"] = runs["run_id"].map(tj)
    if "true_J" not in runs:
        binary = tunebench_binary()
        if binary is None:
            print("plot_sweeps: no tunebench program: using the measured final J", file=sys.stderr)
            runs["true_J"] = runs["final_J"]
        else:
            runs["true_J"] = true_J(binary, list(zip(runs["final_kp"], runs["final_kd"])))
            runs[["run_id", "true_J"]].to_csv(cache, index=False)
    runs["gap"] = runs["true_J"] - js if js else runs["true_J"]
    return runs


def noise(folder, land, meta):
    runs, iters = load(folder)
    js = J_star(land, meta)
    runs = add_true_gap(runs, folder, js)
    runs["sigma"] = runs["noise.sigma_y"]
    # The gradient estimate at ρ0: the one recorded with iteration 1 (computed at iteration 0's
    # gains), against the noise-free estimate of the same setting.
    g1 = iters[iters["iteration"] == 1].set_index("run_id")
    runs["g_kp"] = runs["run_id"].map(g1["grad_kp"])
    runs["g_kd"] = runs["run_id"].map(g1["grad_kd"])
    last = int(runs["final_iteration"].median())
    fig, axs = plotting.subplots(1, 3, height=3.0)
    axs = axs[0]
    colours = {"always": plotting.OKABE_ITO["blue"], "never": plotting.OKABE_ITO["vermillion"]}
    markers = {"always": "o", "never": "s"}
    names = {"always": "3 experiments (unbiased)", "never": "2 experiments (shortcut)"}
    rows = []
    for mode, g in runs.groupby("tuner.ift.third_experiment"):
        ref = g[g["sigma"] == 0][["g_kp", "g_kd"]].mean().to_numpy()
        g = g.copy()
        g["grad_err"] = np.hypot(g["g_kp"] - ref[0], g["g_kd"] - ref[1]) / np.hypot(*ref)
        band(axs[0], "sigma", g, "gap" if js else "true_J", names[mode], colours[mode],
             marker=markers[mode])
        band(axs[1], "sigma", g, "grad_err", names[mode], colours[mode], marker=markers[mode])
        for s, gs in g.groupby("sigma"):
            mean = gs[["g_kp", "g_kd"]].mean().to_numpy()
            rows.append({"third_experiment": mode, "sigma": s, "runs": len(gs),
                         "experiments": gs["experiments"].median(),
                         "gap_median": gs["gap"].median(), "gap_min": gs["gap"].min(),
                         "gap_max": gs["gap"].max(),
                         "measured_final_J_median": gs["final_J"].median(),
                         "grad_err_median": gs["grad_err"].median(),
                         "grad_bias": np.hypot(*(mean - ref)) / np.hypot(*ref)})
        sub = g[g["sigma"] > 0]
        axs[2].scatter(sub["g_kp"], sub["g_kd"], s=4 + 2000 * sub["sigma"], alpha=0.5,
                       color=colours[mode], marker=markers[mode], lw=0,
                       label=rf"{names[mode]} (size $\propto \sigma$)")
        axs[2].plot(*ref, "*", color=colours[mode], ms=10, mec="k", mew=0.6, ls="none",
                    label=rf"{names[mode]}, $\sigma = 0$")
    summary = pd.DataFrame(rows)
    for ax in axs[:2]:
        ax.set_xscale("symlog", linthresh=1e-3)
        plotting.log_axis(ax, "y")
        ax.set_xlabel(label_axis("noise.sigma_y"))
        ax.grid(which="minor", alpha=0.1)
    axs[0].set_ylabel(r"noise-free $J$(final gains) $- J^*$" if js
                      else r"noise-free $J$(final gains)")
    axs[0].set_title(f"IFT after {last} iterations")
    axs[1].set_ylabel(r"$\|\hat g - g_{\sigma=0}\|\,/\,\|g_{\sigma=0}\|$")
    axs[1].set_title(r"Gradient estimate at $\rho_0$: relative error")
    axs[2].set_xlabel(r"estimated $\partial J/\partial k_P$ at $\rho_0$")
    axs[2].set_ylabel(r"estimated $\partial J/\partial k_D$ at $\rho_0$")
    axs[2].set_title(r"Gradient estimates at $\rho_0$ ($\sigma > 0$)")
    for ax in axs:
        plotting.legend_outside(ax, where="below")
    plotting.save_with_caption(fig, os.path.join(folder, "noise.png"), CAPTIONS["noise"])
    summary.to_csv(os.path.join(folder, "noise_summary.csv"), index=False)


def injection_scale(folder, land, meta):
    runs, _ = load(folder)
    js = J_star(land, meta)
    runs = add_true_gap(runs, folder, js)
    key = "tuner.ift.injection_scale"
    runs["sigma"] = runs["noise.sigma_y"] if "noise.sigma_y" in runs else 0.0
    binary = tunebench_binary()
    ncols = 2 if binary else 1
    last = int(runs["final_iteration"].median())
    fig, axs = plotting.subplots(1, ncols, width=3.6 * ncols, height=2.9)
    axs = axs[0]
    rows = []
    for i, (s, g) in enumerate(runs.groupby("sigma")):
        band(axs[0], key, g, "gap" if js else "true_J",
             rf"$\sigma_y = \sigma_{{\dot y}} = {s:g}$", C[i], marker="os^vD"[i % 5])
        for v, gv in g.groupby(key):
            rows.append({"sigma": s, "injection_scale": v, "runs": len(gv),
                         "experiments": gv["experiments"].median(),
                         "gap_median": gv["gap"].median(), "gap_min": gv["gap"].min(),
                         "gap_max": gv["gap"].max(), "final_kp_median": gv["final_kp"].median(),
                         "final_kd_median": gv["final_kd"].median()})
    plotting.log_axis(axs[0], "x")
    plotting.log_axis(axs[0], "y")
    axs[0].set_xlabel(label_axis(key))
    axs[0].set_ylabel(r"noise-free $J$(final gains) $- J^*$" if js
                      else r"noise-free $J$(final gains)")
    axs[0].set_title(f"IFT after {last} iterations")
    axs[0].grid(which="minor", alpha=0.1)
    plotting.legend_outside(axs[0], where="below")
    summary = pd.DataFrame(rows)
    if binary:
        scales = np.logspace(-4, 0, 13)
        # Not ρ*: there ∇J ≈ 0 and the relative error is meaningless.
        points = [(40.0, 0.1, r"$\rho_0 = [40, 0.1]$"), (20.0, 0.5, r"$\rho = [20, 0.5]$")]
        grad_rows = []
        for j, (kp, kd, lab) in enumerate(points):
            with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
                res = list(pool.map(lambda s: run_json(
                    [binary, "gradient", "--kp", repr(kp), "--kd", repr(kd),
                     "--injection-scale", repr(float(s)), "--json"]), scales))
            err = [r["relative_error"] for r in res]
            axs[1].plot(scales, err, marker="os"[j], color=C[j + 2], label=lab)
            grad_rows += [{"point": lab, "injection_scale": s, "relative_error": e,
                           "ift_kp": r["ift"][0], "ift_kd": r["ift"][1], "fd_kp": r["fd"][0],
                           "fd_kd": r["fd"][1]} for s, e, r in zip(scales, err, res)]
        plotting.log_axis(axs[1], "x")
        plotting.log_axis(axs[1], "y")
        axs[1].set_xlabel(r"injection scale $s$")
        axs[1].set_ylabel(r"$\|g_\mathrm{IFT} - g_\mathrm{FD}\|\,/\,\|g_\mathrm{FD}\|$")
        axs[1].set_title("Noise-free IFT gradient against central differences")
        axs[1].grid(which="minor", alpha=0.1)
        plotting.legend_outside(axs[1], where="below")
        pd.DataFrame(grad_rows).to_csv(os.path.join(folder, "injection_scale_gradient.csv"),
                                       index=False)
    plotting.save_with_caption(fig, os.path.join(folder, "injection_scale.png"),
                               CAPTIONS["injection_scale"])
    summary.to_csv(os.path.join(folder, "injection_scale_summary.csv"), index=False)


def _value_text(column, text):
    """An axis value as its legend shows it: gain vectors as [40, 0.1]."""
    for value in column.unique():
        if str(value) == text and isinstance(value, tuple):
            return "[" + ", ".join(f"{x:g}" for x in value) + "]"
    return text


def generic_figure(runs, name, js=None):
    """Any study: the final J against its numeric axis with the most values (the first of
    those), one band (median, min–max over repetitions) per setting of the other axes. runs: the
    merged runs.csv, with final_J."""
    axis_keys = [k for k in runs.columns if "." in k]
    numeric = [k for k in axis_keys if pd.api.types.is_numeric_dtype(runs[k])]
    fig, axes = plotting.subplots(1, 1, height=2.6)
    ax = axes[0, 0]
    if numeric:
        x = max(numeric, key=lambda k: (runs[k].nunique(), -numeric.index(k)))
        # Keys zipped with x (one value per value of x and back) are not other settings.
        others = [k for k in axis_keys if k != x and not (
            runs.groupby(x)[k].nunique().max() == 1 and runs.groupby(k)[x].nunique().max() == 1)]
        keys = [runs[k].astype(str) for k in others]
        groups = runs.groupby(keys if len(keys) > 1 else keys[0]) if keys else [("", runs)]
        for i, (values, g) in enumerate(groups):
            values = values if isinstance(values, tuple) else (values,)
            lab = ", ".join(f"{k.rsplit('.', 1)[-1]} = {_value_text(runs[k], v)}"
                            for k, v in zip(others, values))
            band(ax, x, g, "final_J", lab or "final J", plotting.PALETTE[i % 8],
                 marker="os^vDPX*"[i % 8], ls=["-", DASHED][(i // 8) % 2])
        ax.set_xlabel(label_axis(x))
        if (runs[x] > 0).all():
            plotting.log_axis(ax, "x")
    else:
        labels = runs[axis_keys].astype(str).agg("; ".join, axis=1) if axis_keys else runs.run_id
        ax.bar(range(len(runs)), runs["final_J"], color=plotting.PALETTE[4])
        ax.set_xticks(range(len(runs)), labels, rotation=60, ha="right", fontsize=7)
    if js:
        ax.axhline(js, color="k", ls=":", lw=0.8, label=f"$J^* = {js:.4g}$")
    plotting.log_axis(ax, "y")
    ax.set_ylabel(r"$J$ at the final iterate")
    ax.set_title(f"Study '{name}': median and min–max over repetitions")
    ax.grid(which="minor", alpha=0.1)
    if ax.get_legend_handles_labels()[0]:
        plotting.legend_outside(ax)
    return fig


def generic(name, folder, land, meta):
    """Any other study: generic_figure of its merged runs."""
    runs, _ = load(folder)
    plotting.save_with_caption(generic_figure(runs, name, J_star(land, meta)),
                               os.path.join(folder, f"{name}.png"),
                               f"Study '{name}': the final J against the study's numeric axis with "
                               "the most values, the median line and min–max band over the "
                               "repetitions of each setting of the other axes.")


CAPTIONS = {
    "step_size": "J at iteration 8 (dashed) and at the last iteration (solid) against the step "
                 "size a of γ_k = a/k^p, one panel per start ρ0, median and min–max over "
                 "repetitions; the dotted line is J*.",
    "lambda": "The effort weight λ: the grid's optimal gains ρ*(λ) (kP [1/s²], kD [1/s]) and "
              "IFT's end points, J*(λ) against IFT's final J, IFT's relative gap, and tracking "
              "against effort energy with the grid's Pareto front.",
    "noise": "Measurement noise σ: the noise-free J of IFT's final gains minus J*, the relative "
             "error of the gradient estimate at ρ0, and the estimates themselves, for the "
             "unbiased three-experiment and the two-experiment shortcut.",
    "injection_scale": "IFT's injection scale s: the noise-free J of its final gains minus J* "
                       "per noise level, and the noise-free IFT gradient against central "
                       "differences.",
}

STUDIES = {"step_size": step_size, "lambda": lambda_study, "noise": noise,
           "injection_scale": injection_scale}


def main(argv):
    if len(argv) not in (3, 4):
        sys.exit(__doc__)
    name, folder = argv[1], argv[2]
    land, meta = load_landscape(argv[3] if len(argv) == 4 else None)
    if name in STUDIES:
        STUDIES[name](folder, land, meta)
    else:
        generic(name, folder, land, meta)
    print(f"wrote {os.path.join(folder, name)}.pdf, .png and .svg")


if __name__ == "__main__":
    main(sys.argv)
