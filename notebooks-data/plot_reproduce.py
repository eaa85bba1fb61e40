#!/usr/bin/env python3
"""Figures of the paper reproduction (Figs. 4-6) from the CSVs of `tunebench reproduce`.

    python3 notebooks-data/plot_reproduce.py notebooks-data/results/reproduce

The command calls this same script; rerun it by hand to restyle the figures.
"""
import os
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def save(fig, path):
    """Write atomically: a temporary file beside the target, then rename."""
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=os.path.dirname(path) or ".")
    os.close(fd)
    fig.savefig(tmp, dpi=130, bbox_inches="tight")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    plt.close(fig)


def iterations_figure(csv, title, path):
    it = pd.read_csv(csv)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for ax, col, label in zip(axes, ["J", "kp", "kd"], ["J(ρ)", "k_P", "k_D"]):
        ax.plot(it["iteration"], it[col], "o-", ms=3)
        ax.set_xlabel("iteration i")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    save(fig, path)


def main(folder):
    iterations_figure(os.path.join(folder, "iterations_8.csv"),
                      "Fig. 4: IFT, 8 iterations (p = 2)",
                      os.path.join(folder, "fig4_iterations_8.png"))
    iterations_figure(os.path.join(folder, "iterations_50.csv"),
                      "Fig. 6: IFT, 50 iterations (p = 2)",
                      os.path.join(folder, "fig6_iterations_50.png"))
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, label in [("trace_i0.csv", "i = 0"), ("trace_i8.csv", "i = 8"),
                        ("trace_nominal.csv", "i = 8, nominal plant")]:
        tr = pd.read_csv(os.path.join(folder, name))
        ax.plot(tr["t"], tr["theta1"] + tr["theta2"], label=label, lw=1.2)
    ax.axhline(0.0, color="k", lw=0.8, ls="--", label="desired (0)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("θ1 + θ2 [rad]")
    ax.set_title("Fig. 5: constraint error, i = 0 vs i = 8 vs nominal")
    ax.grid(alpha=0.3)
    ax.legend()
    save(fig, os.path.join(folder, "fig5_constraint_error.png"))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
