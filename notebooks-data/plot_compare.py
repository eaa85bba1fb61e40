#!/usr/bin/env python3
"""Figures of `tunebench compare` and `tunebench landscape` from their CSVs.

    /usr/bin/python3 notebooks-data/plot_compare.py notebooks-data/results/compare

Draws whatever the folder holds: convergence curves (median gap and IQR band per tuner, one panel
per problem) and COCO's runtime ECDF pooled per dimension (compare), and the heat map of J over
a two-gain box with the best point of each run overlaid (landscape).
"""
import os
import sys

from plotting import save  # first: it selects the non-interactive backend

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


# Eleven-plus tuners need more distinct colours than matplotlib's default ten.
COLOURS = list(plt.cm.tab20.colors[::2]) + list(plt.cm.tab20.colors[1::2])


def panels(n):
    cols = min(n, 4)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def convergence(folder):
    """Median gap (and interquartile band) of the best noise-free J, one panel per problem; a run
    that stopped early keeps its last value (it spent no more experiments)."""
    curves = pd.read_csv(os.path.join(folder, "curves.csv"))
    problems = list(dict.fromkeys(curves["problem"]))
    tuners = list(dict.fromkeys(curves["tuner"]))
    colour = {t: COLOURS[i % len(COLOURS)] for i, t in enumerate(tuners)}
    fig, axes = panels(len(problems))
    budget = int(curves["experiments"].max())
    floor = 1e-9
    for ax, problem in zip(axes, problems):
        g = curves[curves["problem"] == problem]
        for tuner, h in g.groupby("tuner", sort=False):
            wide = h.pivot_table(index="experiments", columns=["instance", "repetition"], values="gap")
            wide = wide.reindex(range(1, budget + 1)).ffill()
            q = wide.quantile([0.25, 0.5, 0.75], axis=1).T.clip(lower=floor)
            ax.plot(q.index, q[0.5], label=tuner, lw=1.2, color=colour[tuner])
            ax.fill_between(q.index, q[0.25], q[0.75], color=colour[tuner], alpha=0.12)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(problem, fontsize=9)
        ax.set_xlabel("experiments")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel(f"gap of the best noise-free J (floor {floor:g})")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    save(fig, os.path.join(folder, "convergence.png"))


def ecdf(folder):
    """COCO's runtime ECDF over 51 targets, pooled per dimension (and over all problems)."""
    data = pd.read_csv(os.path.join(folder, "ecdf.csv"))
    scopes = [s for s in dict.fromkeys(data["scope"]) if str(s).startswith("dimension")]
    if not scopes:
        scopes = list(dict.fromkeys(data["scope"]))
    tuners = list(dict.fromkeys(data["tuner"]))
    colour = {t: COLOURS[i % len(COLOURS)] for i, t in enumerate(tuners)}
    fig, axes = panels(len(scopes))
    for ax, scope in zip(axes, scopes):
        for tuner, g in data[data["scope"] == scope].groupby("tuner", sort=False):
            ax.step(g["experiments"], g["fraction"], where="post", label=tuner, color=colour[tuner])
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
        ax.set_title(str(scope), fontsize=9)
        ax.set_xlabel("experiments")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("fraction of (run, target) pairs")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    save(fig, os.path.join(folder, "ecdf.png"))


def heatmap(folder):
    """J over a two-gain box; the first two columns of landscape.csv name the gains."""
    land = pd.read_csv(os.path.join(folder, "landscape.csv"))
    gx, gy = land.columns[0], land.columns[1]
    x = np.sort(land[gx].unique())
    y = np.sort(land[gy].unique())
    J = land.pivot(index=gy, columns=gx, values="J").loc[y, x].to_numpy()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    mesh = ax.pcolormesh(x, y, np.log10(np.where(np.isfinite(J), J, np.nan)), shading="auto",
                         cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="log10 J")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(gx)
    ax.set_ylabel(gy)
    ax.set_title("J over the gain box")
    runs_csv = os.path.join(folder, "runs.csv")
    if os.path.exists(runs_csv):
        runs = pd.read_csv(runs_csv)
        if {"best_" + gx, "best_" + gy} <= set(runs.columns):
            for tuner, g in runs.groupby("tuner", sort=False):
                ax.scatter(g["best_" + gx], g["best_" + gy], s=12, label=f"{tuner} (best)")
            ax.legend(fontsize=7, loc="upper left")
    save(fig, os.path.join(folder, "landscape.png"))


def main(folder):
    if os.path.exists(os.path.join(folder, "curves.csv")):
        convergence(folder)
    if os.path.exists(os.path.join(folder, "ecdf.csv")):
        ecdf(folder)
    if os.path.exists(os.path.join(folder, "landscape.csv")):
        heatmap(folder)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
