#!/usr/bin/env python3
"""Figures of the ablation studies (experiments/study-files/*.toml) from merged sweep CSVs.

    /usr/bin/python3 notebooks-data/plot_sweeps.py STUDY_NAME DIR [LANDSCAPE_DIR]

(/usr/bin/python3: Debian's Python, which has python3-matplotlib and python3-pandas.)

STUDY_NAME is step_size, lambda, noise or injection_scale (any other name gets a generic figure
of the final J against the first numeric axis); DIR holds the merged runs.csv and
iterations.csv (`tunebench sweep STUDY --out DIR && tunebench merge DIR`); LANDSCAPE_DIR holds
`tunebench landscape --out LANDSCAPE_DIR` (landscape.csv, landscape.json) for J* and ρ*.
The figure is written to DIR/STUDY_NAME.png (atomically) and a small summary table to
DIR/STUDY_NAME_summary.csv.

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

from plotting import save  # first: it selects the non-interactive backend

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


def band(ax, x, g, col, label, colour, marker="o"):
    """Median line and min–max band of g[col] grouped by g[x]."""
    q = g.groupby(x)[col].agg(["median", "min", "max"]).sort_index()
    line, = ax.plot(q.index, q["median"], marker=marker, ms=4, label=label, color=colour)
    ax.fill_between(q.index, q["min"], q["max"], color=line.get_color(), alpha=0.18)
    return q


# ---------------------------------------------------------------------------------- studies

def step_size(folder, land, meta):
    runs, iters = load(folder)
    runs["J8"] = J_at_iteration(iters, runs, 8)
    runs["J50"] = runs["final_J"]
    js = J_star(land, meta)
    starts = list(dict.fromkeys(runs["tuner.initial_gains"]))
    fig, axs = plt.subplots(1, len(starts), figsize=(5 * len(starts), 4.3), sharey=True)
    axs = np.atleast_1d(axs)
    colours = plt.cm.tab10.colors
    for ax, rho0 in zip(axs, starts):
        g = runs[runs["tuner.initial_gains"] == rho0]
        for i, (p, gp) in enumerate(g.groupby("tuner.ift.step_p")):
            gp = gp.sort_values("tuner.ift.step_a")
            ax.plot(gp["tuner.ift.step_a"], gp["J8"], ls="--", marker="o", ms=3,
                    color=colours[i], label=f"p = {p}, 8 iterations")
            ax.plot(gp["tuner.ift.step_a"], gp["J50"], ls="-", marker="s", ms=3,
                    color=colours[i], label=f"p = {p}, 50 iterations")
        if js:
            ax.axhline(js, color="k", lw=0.8, ls=":", label=f"J* = {js:.4g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("step size a  (γ_k = a / k^p)")
        ax.set_title(f"ρ0 = [{rho0[0]:g}, {rho0[1]:g}]")
        ax.grid(alpha=0.3, which="both")
    axs[0].set_ylabel("J at the iterate")
    axs[0].legend(fontsize=7)
    fig.suptitle("IFT step-size schedule: J after 8 (dashed) and 50 (solid) iterations")
    save(fig, os.path.join(folder, "step_size.png"))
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
    fig, axs = plt.subplots(2, 2, figsize=(13, 9.5))
    ax_rho, ax_J, ax_gap, ax_p = axs.ravel()
    sched = runs.groupby(["tuner.ift.step_p", "tuner.ift.step_a"]).groups
    colours = plt.cm.tab10.colors
    rows = []
    if land is not None:
        tr, ef = land["J_tracking"].to_numpy(), land["J_effort"].to_numpy()
        ok = np.isfinite(tr) & np.isfinite(ef)
        lam_fine = np.logspace(np.log10(lams.min()), np.log10(lams.max()), 101)
        best = [np.nanargmin(np.where(ok, tr + l * ef, np.inf)) for l in lam_fine]
        ax_rho.plot(lam_fine, land["kp"].to_numpy()[best], "k-", lw=1.5, label="k_P*(λ) (grid)")
        ax_rho.plot(lam_fine, land["kd"].to_numpy()[best], "k--", lw=1.5, label="k_D*(λ) (grid)")
        ax_J.plot(lam_fine, (tr + 0 * ef)[best] + lam_fine * ef[best], "k-", lw=1.5,
                  label="J*(λ) (40×40 grid)")
        for l in lams:
            i = np.nanargmin(np.where(ok, tr + l * ef, np.inf))
            rows.append({"lambda": l, "grid_J_star": tr[i] + l * ef[i], "grid_kp": land["kp"][i],
                         "grid_kd": land["kd"][i]})
        front = pareto_front(np.where(ok, tr, np.inf), np.where(ok, ef, np.inf))
        ax_p.scatter(2 * N_SAMPLES * tr[ok], 2 * N_SAMPLES * ef[ok], s=3, color="0.8",
                     label="grid points")
        ax_p.plot(2 * N_SAMPLES * tr[front], 2 * N_SAMPLES * ef[front], "k-", lw=1.5,
                  label="Pareto front (grid)")
    summary = pd.DataFrame(rows)
    cmap = plt.cm.viridis
    norm = plt.matplotlib.colors.LogNorm(lams.min(), lams.max())
    for i, ((p, a), idx) in enumerate(sorted(sched.items())):
        g = runs.loc[idx].sort_values(lam_key)
        c = colours[i]
        lab = f"IFT p = {p}, a = {a:.3g}"
        ax_rho.plot(g[lam_key], g["final_kp"], "o", color=c, ms=5, label=f"{lab}: k_P")
        ax_rho.plot(g[lam_key], g["final_kd"], "s", color=c, ms=5, mfc="none",
                    label=f"{lab}: k_D")
        ax_J.plot(g[lam_key], g["final_J"], "o-", color=c, ms=4, label=f"{lab}: final J")
        mk = "o" if i == 0 else "^"
        ax_p.scatter(2 * N_SAMPLES * g["final_J_tracking"], 2 * N_SAMPLES * g["final_J_effort"],
                     c=g[lam_key], cmap=cmap, norm=norm, marker=mk, s=40, edgecolor=c,
                     linewidth=1.2, label=f"{lab}: end points", zorder=3)
        if len(summary):
            summary = summary.merge(
                g[[lam_key, "final_kp", "final_kd", "final_J", "final_J_tracking",
                   "final_J_effort"]].rename(columns={lam_key: "lambda"}).add_prefix(
                       f"p{p}_").rename(columns={f"p{p}_lambda": "lambda"}), on="lambda")
    if len(summary):
        for i, p in enumerate(sorted(runs["tuner.ift.step_p"].unique())):
            a = runs[runs["tuner.ift.step_p"] == p]["tuner.ift.step_a"].iloc[0]
            rel = (summary[f"p{p}_final_J"] - summary["grid_J_star"]) / summary["grid_J_star"]
            summary[f"p{p}_rel_gap"] = rel
            ax_gap.plot(summary["lambda"], rel.abs().clip(lower=1e-4), "o-", ms=4,
                        color=colours[i], label=f"IFT p = {p}, a = {a:.3g}")
        ax_gap.set_ylabel("|J_IFT − J*_grid| / J*_grid  (grid: 40×40, not polished)")
        ax_gap.set_title("IFT's relative gap to the grid optimum")
        ax_gap.legend(fontsize=8)
    for ax in (ax_rho, ax_J, ax_gap):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("λ")
        ax.grid(alpha=0.3, which="both")
    ax_rho.set_ylabel("gain")
    ax_rho.set_title("Optimal gains ρ*(λ) vs IFT's end point")
    ax_rho.legend(fontsize=7)
    ax_J.set_ylabel("J")
    ax_J.set_title("J*(λ) vs IFT's final J (50 iterations)")
    ax_J.legend(fontsize=7)
    ax_p.set_xscale("log")
    ax_p.set_yscale("log")
    ax_p.set_xlabel("tracking energy Σ‖ỹ_k‖²")
    ax_p.set_ylabel("effort energy Σ‖w_k‖²")
    ax_p.set_title("Tracking vs effort: Pareto front and IFT's end points")
    ax_p.grid(alpha=0.3, which="both")
    ax_p.legend(fontsize=7, loc="upper right")
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax_p, label="λ")
    save(fig, os.path.join(folder, "lambda.png"))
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
    fig, axs = plt.subplots(1, 3, figsize=(16, 4.5))
    colours = {"always": plt.cm.tab10.colors[0], "never": plt.cm.tab10.colors[3]}
    names = {"always": "3 experiments (unbiased)", "never": "2 experiments (shortcut)"}
    rows = []
    for mode, g in runs.groupby("tuner.ift.third_experiment"):
        ref = g[g["sigma"] == 0][["g_kp", "g_kd"]].mean().to_numpy()
        g = g.copy()
        g["grad_err"] = np.hypot(g["g_kp"] - ref[0], g["g_kd"] - ref[1]) / np.hypot(*ref)
        band(axs[0], "sigma", g, "gap" if js else "true_J", names[mode], colours[mode])
        band(axs[1], "sigma", g, "grad_err", names[mode], colours[mode])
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
        axs[2].scatter(sub["g_kp"], sub["g_kd"], s=10 + 6000 * sub["sigma"], alpha=0.5,
                       color=colours[mode], label=f"{names[mode]} (size ∝ σ)")
        axs[2].plot(*ref, "*", color=colours[mode], ms=14, mec="k",
                    label=f"{names[mode]}, σ = 0")
    summary = pd.DataFrame(rows)
    for ax in axs[:2]:
        ax.set_xscale("symlog", linthresh=1e-3)
        ax.set_yscale("log")
        ax.set_xlabel("σ_y = σ_ẏ")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axs[0].set_ylabel("noise-free J(final gains) − J*" if js else "noise-free J(final gains)")
    axs[0].set_title("IFT after 20 iterations: median and min–max over repetitions")
    axs[1].set_ylabel("‖ĝ − g(σ=0)‖ / ‖g(σ=0)‖")
    axs[1].set_title("Gradient estimate at ρ0: relative error")
    axs[2].set_xlabel("estimated ∂J/∂k_P at ρ0")
    axs[2].set_ylabel("estimated ∂J/∂k_D at ρ0")
    axs[2].set_title("Gradient estimates at ρ0 (all σ > 0, all repetitions)")
    axs[2].grid(alpha=0.3)
    axs[2].legend(fontsize=7)
    save(fig, os.path.join(folder, "noise.png"))
    summary.to_csv(os.path.join(folder, "noise_summary.csv"), index=False)


def injection_scale(folder, land, meta):
    runs, _ = load(folder)
    js = J_star(land, meta)
    runs = add_true_gap(runs, folder, js)
    key = "tuner.ift.injection_scale"
    runs["sigma"] = runs["noise.sigma_y"] if "noise.sigma_y" in runs else 0.0
    binary = tunebench_binary()
    ncols = 2 if binary else 1
    fig, axs = plt.subplots(1, ncols, figsize=(6.5 * ncols, 4.5))
    axs = np.atleast_1d(axs)
    colours = plt.cm.tab10.colors
    rows = []
    for i, (s, g) in enumerate(runs.groupby("sigma")):
        band(axs[0], key, g, "gap" if js else "true_J", f"σ_y = σ_ẏ = {s:g}", colours[i])
        for v, gv in g.groupby(key):
            rows.append({"sigma": s, "injection_scale": v, "runs": len(gv),
                         "experiments": gv["experiments"].median(),
                         "gap_median": gv["gap"].median(), "gap_min": gv["gap"].min(),
                         "gap_max": gv["gap"].max(), "final_kp_median": gv["final_kp"].median(),
                         "final_kd_median": gv["final_kd"].median()})
    axs[0].set_xscale("log")
    axs[0].set_yscale("log")
    axs[0].set_xlabel("injection scale s  (r² = −s·y¹)")
    axs[0].set_ylabel("noise-free J(final gains) − J*" if js else "noise-free J(final gains)")
    axs[0].set_title("IFT after 50 iterations: median and min–max over repetitions")
    axs[0].grid(alpha=0.3, which="both")
    axs[0].legend(fontsize=8)
    summary = pd.DataFrame(rows)
    if binary:
        scales = np.logspace(-4, 0, 13)
        # Not ρ*: there ∇J ≈ 0 and the relative error is meaningless.
        points = [(40.0, 0.1, "ρ0 = [40, 0.1]"), (20.0, 0.5, "ρ = [20, 0.5]")]
        grad_rows = []
        for j, (kp, kd, lab) in enumerate(points):
            with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
                res = list(pool.map(lambda s: run_json(
                    [binary, "gradient", "--kp", repr(kp), "--kd", repr(kd),
                     "--injection-scale", repr(float(s)), "--json"]), scales))
            err = [r["relative_error"] for r in res]
            axs[1].plot(scales, err, "o-", ms=4, color=colours[j + 2], label=lab)
            grad_rows += [{"point": lab, "injection_scale": s, "relative_error": e,
                           "ift_kp": r["ift"][0], "ift_kd": r["ift"][1], "fd_kp": r["fd"][0],
                           "fd_kd": r["fd"][1]} for s, e, r in zip(scales, err, res)]
        axs[1].set_xscale("log")
        axs[1].set_yscale("log")
        axs[1].set_xlabel("injection scale s")
        axs[1].set_ylabel("‖g_IFT − g_FD‖ / ‖g_FD‖")
        axs[1].set_title("Noise-free IFT gradient vs central differences")
        axs[1].grid(alpha=0.3, which="both")
        axs[1].legend(fontsize=8)
        pd.DataFrame(grad_rows).to_csv(os.path.join(folder, "injection_scale_gradient.csv"),
                                       index=False)
    save(fig, os.path.join(folder, "injection_scale.png"))
    summary.to_csv(os.path.join(folder, "injection_scale_summary.csv"), index=False)


def generic(name, folder, land, meta):
    """Any other study: final J against the first numeric axis, one line per other setting."""
    runs, _ = load(folder)
    axis_keys = [k for k in runs.columns if "." in k]
    numeric = [k for k in axis_keys if pd.api.types.is_numeric_dtype(runs[k])]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if numeric:
        x = numeric[0]
        # Keys zipped with x (one value per value of x and back) are not other settings.
        others = [k for k in axis_keys if k != x and not (
            runs.groupby(x)[k].nunique().max() == 1 and runs.groupby(k)[x].nunique().max() == 1)]
        keys = [runs[k].astype(str) for k in others]
        groups = runs.groupby(keys if len(keys) > 1 else keys[0]) if keys else [("", runs)]
        for lab, g in groups:
            g = g.sort_values(x)
            ax.plot(g[x], g["final_J"], "o-", ms=4, label=str(lab))
        ax.set_xlabel(x)
        if (runs[x] > 0).all():
            ax.set_xscale("log")
    else:
        labels = runs[axis_keys].astype(str).agg("; ".join, axis=1) if axis_keys else runs.run_id
        ax.bar(range(len(runs)), runs["final_J"])
        ax.set_xticks(range(len(runs)), labels, rotation=60, ha="right", fontsize=7)
    js = J_star(land, meta)
    if js:
        ax.axhline(js, color="k", ls=":", lw=0.8, label=f"J* = {js:.4g}")
    ax.set_yscale("log")
    ax.set_ylabel("J at the final iterate")
    ax.set_title(f"Study '{name}'")
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    save(fig, os.path.join(folder, f"{name}.png"))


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
    print(f"wrote {os.path.join(folder, name + '.png')}")


if __name__ == "__main__":
    main(sys.argv)
