#!/usr/bin/python3
"""Figures of the paper reproduction from the CSVs of `tunebench reproduce` (and of
`tunebench compare-controllers`, which writes the comparison ones).

    /usr/bin/python3 notebooks-data/plot_reproduce.py notebooks-data/results/reproduce

(/usr/bin/python3: Debian's Python, which has python3-matplotlib and python3-pandas.)

Writes, each as .pdf and .png (300 dpi), for the CSVs the folder holds:

    fig4_iterations_8          J, kP, kD over IFT's 8 iterations (paper's Fig. 4)
    fig5_constraint_error      θ1 + θ2: untuned, tuned, tuned on the nominal plant (Fig. 5)
    fig6_iterations_50         as fig4 over 50 iterations (Fig. 6)
    fig7_constraint_comparison θ1 + θ2: tuned robust controller against ARC (Fig. 7)
    fig8_torques               τ1 and τ2 of the untuned, tuned and ARC controllers (Figs. 8-9)
    landscape                  J on the gain box with ρ* and the paths of IFT (p = 2, 1, 0)

The captions are in REPORT.md. The command calls this same script; rerun it by hand to restyle
the figures. The functions take pandas tables, so the notebook (tunebench.ipynb) draws the same
figures.
"""
import os
import sys

import plotting  # first: it selects the backend and the style

import pandas as pd  # noqa: E402

# Figures an earlier version wrote, removed so a folder never shows a stale one beside the new.
OLD_FIGURES = ["fig8_tau1.png", "fig9_tau2.png"]

TRACES = ["i0", "i8", "arc", "nominal_controller", "i8_nominal_plant"]


def legends(folder):
    """label → legend from controllers.csv (the tuned gains may be IFT's i = 8 or the user's)."""
    path = os.path.join(folder, "controllers.csv")
    names = {"i0": "i = 0", "i8": "i = 8", "i8_nominal_plant": "i = 8, nominal plant",
             "arc": "ARC", "nominal_controller": "nominal controller"}
    if os.path.exists(path):
        table = pd.read_csv(path)
        if "legend" in table.columns:
            names.update(dict(zip(table["label"], table["legend"])))
    # Mathtext for the symbols the C++ side writes in Unicode.
    return {k: v.replace("ρ", r"$\rho$").replace("μ1", r"$\mu_1$").replace("τ", r"$\tau$")
            for k, v in names.items()}


def load_traces(folder):
    """label → trace table (trace_<label>.csv) for the traces the folder holds."""
    out = {}
    for label in TRACES:
        path = os.path.join(folder, f"trace_{label}.csv")
        if os.path.exists(path):
            out[label] = pd.read_csv(path)
    return out


def iterations_figure(it):
    """(a) J, (b) kP, (c) kD against the IFT iteration (iterations_*.csv)."""
    fig, axes = plotting.subplots(1, 3, height=2.0)
    for ax, letter, col in zip(axes[0], "abc", ["J", "kp", "kd"]):
        ax.plot(it["iteration"], it[col], marker="o", ms=3.5 if len(it) <= 12 else 1.8,
                color=plotting.OKABE_ITO["blue"])
        ax.set_xlabel(plotting.LABELS["iteration"])
        ax.set_ylabel(plotting.LABELS[col])
        plotting.panel_label(ax, letter)
    return fig


def _trace_lines(ax, traces, names, labels, column):
    for name in labels:
        if name in traces:
            ax.plot(traces[name]["t"], column(traces[name]), label=names[name],
                    **plotting.SERIES_STYLES[name])


def constraint(tr):
    return tr["theta1"] + tr["theta2"]


def constraint_figure(traces, names, labels):
    """θ1 + θ2 over the period for the traces `labels`, against the desired 0."""
    fig, axes = plotting.subplots(1, 1, height=2.3)
    ax = axes[0, 0]
    ax.axhline(0.0, color="0.35", lw=0.7, ls=(0, (2, 2)), label="desired (0)")
    _trace_lines(ax, traces, names, labels, constraint)
    ax.set_xlabel(plotting.LABELS["t"])
    ax.set_ylabel(plotting.LABELS["constraint"])
    ax.set_xlim(traces[labels[0]]["t"].min(), traces[labels[0]]["t"].max())
    plotting.legend_outside(ax)
    return fig


def torques_figure(traces, names, labels):
    """(a) τ1 and (b) τ2 over the period, stacked on one time axis."""
    fig, axes = plotting.subplots(2, 1, height=3.6, sharex=True)
    for ax, letter, col in zip(axes[:, 0], "ab", ["tau1", "tau2"]):
        _trace_lines(ax, traces, names, labels, lambda tr: tr[col])
        ax.set_ylabel(plotting.LABELS[col])
        plotting.panel_label(ax, letter)
    axes[1, 0].set_xlabel(plotting.LABELS["t"])
    axes[1, 0].set_xlim(traces[labels[0]]["t"].min(), traces[labels[0]]["t"].max())
    plotting.legend_outside(axes[0, 0])
    return fig


def ift_paths(folder):
    """(label, style, iterations table) of the reproduction's three IFT runs (p = 2, 1, 0)."""
    runs = [("iterations_50.csv", "p = 2", "blue", "o"), ("iterations_50_p1.csv", "p = 1", "orange", "s"),
            ("iterations_50_p0.csv", "p = 0", "reddish purple", "^")]
    out = []
    for name, p, colour, marker in runs:
        path = os.path.join(folder, name)
        if os.path.exists(path):
            style = {"color": plotting.OKABE_ITO[colour], "marker": marker, "markevery": 5}
            out.append((f"IFT, {p}, 50 iterations", style, pd.read_csv(path)))
    return out


def landscape_figure(folder):
    """J on the gain box (landscape.csv) with ρ* of the grid and IFT's paths."""
    import plot_compare  # the landscape figure of `tunebench landscape`
    land = pd.read_csv(os.path.join(folder, "landscape.csv"))
    return plot_compare.landscape_figure(land, paths=ift_paths(folder), star_label="grid")


def main(folder):
    """Draws every figure whose CSVs are in `folder` (reproduce writes all of them,
    compare-controllers the comparison ones); a figure whose CSVs and scripts are unchanged since
    it was drawn is kept (plotting.save_all)."""
    out = lambda name: os.path.join(folder, name)
    have_file = lambda name: os.path.isfile(out(name))
    have = lambda *labels: all(have_file(f"trace_{label}.csv") for label in labels)
    # Loaded only when a figure is to be drawn (prepare), then shared with the workers.
    names, traces = {}, {}

    def prepare():
        names.update(legends(folder))
        traces.update(load_traces(folder))

    inputs = lambda *labels: [out(f"trace_{label}.csv") for label in labels] + (
        [out("controllers.csv")] if have_file("controllers.csv") else [])
    # The slowest first: the workers then finish together.
    jobs = []
    if have_file("landscape.csv"):
        paths = [out(f) for f in ("iterations_50.csv", "iterations_50_p1.csv", "iterations_50_p0.csv")
                 if have_file(f)]
        jobs.append((out("landscape"), lambda: landscape_figure(folder), [out("landscape.csv")] + paths))
    if have("i0", "i8", "arc"):
        jobs.append((out("fig8_torques"), lambda: torques_figure(traces, names, ["i0", "i8", "arc"]),
                     inputs("i0", "i8", "arc")))
    if have("i0", "i8", "i8_nominal_plant"):
        jobs.append((out("fig5_constraint_error"),
                     lambda: constraint_figure(traces, names, ["i0", "i8", "i8_nominal_plant"]),
                     inputs("i0", "i8", "i8_nominal_plant")))
    if have("i8", "arc"):
        jobs.append((out("fig7_constraint_comparison"),
                     lambda: constraint_figure(traces, {**names, "i8": "robust, " + names["i8"]},
                                               ["i8", "arc"]),
                     inputs("i8", "arc")))
    for n in (8, 50):
        name = f"iterations_{n}.csv"
        if have_file(name):
            jobs.append((out(f"fig{4 if n == 8 else 6}_iterations_{n}"),
                         lambda name=name: iterations_figure(pd.read_csv(out(name))), [out(name)]))
    plotting.save_all(jobs, prepare=prepare)
    if have("i0", "i8", "arc"):
        for old in OLD_FIGURES:
            if os.path.exists(out(old)):
                os.remove(out(old))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
