#!/usr/bin/env python3
"""Figures of the paper reproduction (Figs. 4-9) from the CSVs of `tunebench reproduce`.

    python3 notebooks-data/plot_reproduce.py notebooks-data/results/reproduce

The command calls this same script; rerun it by hand to restyle the figures.
"""
import os
import sys

from plotting import save  # first: it selects the non-interactive backend

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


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


def traces_figure(folder, runs, column, ylabel, title, path, desired=None):
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, label in runs:
        tr = pd.read_csv(os.path.join(folder, name))
        ax.plot(tr["t"], column(tr), label=label, lw=1.1)
    if desired is not None:
        ax.axhline(desired, color="k", lw=0.8, ls="--", label="desired (0)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    save(fig, path)


def legends(folder):
    """label → legend from controllers.csv (the tuned gains may be IFT's i = 8 or the user's)."""
    path = os.path.join(folder, "controllers.csv")
    names = {"i0": "i = 0", "i8": "i = 8", "i8_nominal_plant": "i = 8, nominal plant",
             "arc": "ARC"}
    if os.path.exists(path):
        table = pd.read_csv(path)
        if "legend" in table.columns:
            names.update(dict(zip(table["label"], table["legend"])))
    return names


def main(folder):
    """Draws every figure whose CSVs are in `folder` (reproduce writes all of them,
    compare-controllers the comparison ones)."""
    have = lambda *names: all(os.path.exists(os.path.join(folder, n)) for n in names)
    out = lambda name: os.path.join(folder, name)
    L = legends(folder)
    if have("iterations_8.csv"):
        iterations_figure(out("iterations_8.csv"), "Fig. 4: IFT, 8 iterations (p = 2)",
                          out("fig4_iterations_8.png"))
    if have("iterations_50.csv"):
        iterations_figure(out("iterations_50.csv"), "Fig. 6: IFT, 50 iterations (p = 2)",
                          out("fig6_iterations_50.png"))
    constraint = lambda tr: tr["theta1"] + tr["theta2"]
    if have("trace_i0.csv", "trace_i8.csv", "trace_i8_nominal_plant.csv"):
        traces_figure(folder, [("trace_i0.csv", L["i0"]), ("trace_i8.csv", L["i8"]),
                               ("trace_i8_nominal_plant.csv", L["i8_nominal_plant"])],
                      constraint, "θ1 + θ2 [rad]",
                      "Fig. 5: constraint error, untuned vs tuned vs nominal plant",
                      out("fig5_constraint_error.png"), desired=0.0)
    if have("trace_i8.csv", "trace_arc.csv"):
        traces_figure(folder, [("trace_i8.csv", "robust, " + L["i8"]), ("trace_arc.csv", "ARC")],
                      constraint, "θ1 + θ2 [rad]", "Fig. 7: tuned robust controller vs ARC",
                      out("fig7_constraint_comparison.png"), desired=0.0)
    if have("trace_i0.csv", "trace_i8.csv", "trace_arc.csv"):
        runs = [("trace_i0.csv", L["i0"]), ("trace_i8.csv", L["i8"]), ("trace_arc.csv", "ARC")]
        traces_figure(folder, runs, lambda tr: tr["tau1"], "τ1 [N·m]",
                      "Fig. 8: input torque τ1", out("fig8_tau1.png"))
        traces_figure(folder, runs, lambda tr: tr["tau2"], "τ2 [N·m]",
                      "Fig. 9: input torque τ2", out("fig9_tau2.png"))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
