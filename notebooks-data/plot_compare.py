#!/usr/bin/env python3
"""Figures of `tunebench compare` and `tunebench landscape` from their CSVs.

    python3 notebooks-data/plot_compare.py notebooks-data/results/compare

Draws whatever the folder holds: convergence curves (median gap and IQR band per tuner) and the
ECDF of experiments-to-target (compare), and the heat map of J over the gain box with the best
point of each run overlaid (landscape; runs.csv when present).
"""
import os
import sys

from plotting import save  # first: it selects the non-interactive backend

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


# Eleven-plus tuners need more distinct colours than matplotlib's default ten.
COLOURS = list(plt.cm.tab20.colors[::2]) + list(plt.cm.tab20.colors[1::2])


def convergence(folder):
    curves = pd.read_csv(os.path.join(folder, "curves.csv"))
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.set_prop_cycle(color=COLOURS)
    for tuner, g in curves.groupby("tuner", sort=False):
        q = g.groupby("experiments")["gap"].quantile([0.25, 0.5, 0.75]).unstack()
        q = q.clip(lower=1e-8)
        line, = ax.plot(q.index, q[0.5], label=tuner, lw=1.3)
        ax.fill_between(q.index, q[0.25], q[0.75], color=line.get_color(), alpha=0.15)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("experiments")
    ax.set_ylabel("normalised gap (J − J*)/(J0 − J*) of the best J")
    ax.set_title("Convergence: median and interquartile band")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save(fig, os.path.join(folder, "convergence.png"))


def ecdf(folder):
    data = pd.read_csv(os.path.join(folder, "ecdf.csv"))
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.set_prop_cycle(color=COLOURS)
    for tuner, g in data.groupby("tuner", sort=False):
        ax.step(g["experiments"], g["fraction"], where="post", label=tuner)
    ax.set_xscale("log")
    ax.set_xlabel("experiments")
    ax.set_ylabel("fraction of (run, target) pairs reached")
    ax.set_ylim(0, 1.02)
    ax.set_title("ECDF of experiments to target (all targets, all repetitions)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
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
