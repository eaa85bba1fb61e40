#!/usr/bin/python3
"""Figures of the paper reproduction from the CSVs of `tunebench reproduce` (and of
`tunebench compare-controllers`, which writes the comparison ones).

    /usr/bin/python3 notebooks-data/plot_reproduce.py notebooks-data/results/reproduce

(/usr/bin/python3: Debian's Python, which has python3-matplotlib and python3-pandas.)

Writes, each as .pdf, .png (300 dpi) and .svg, for the CSVs the folder holds:

    fig4_iterations_8          J, kP, kD over IFT's 8 iterations (paper's Fig. 4)
    fig5_constraint_error      θ1 + θ2: untuned, tuned, tuned on the nominal plant (Fig. 5)
    fig6_iterations_50         as fig4 over 50 iterations (Fig. 6)
    fig7_constraint_comparison θ1 + θ2: tuned robust controller against ARC (Fig. 7)
    fig8_torques               τ1 and τ2 − τ1 (or τ2) of the untuned, tuned and ARC controllers (Figs. 8-9)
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


# What the paper reports per iteration (docs/reproduction.md, "What the paper reports"): J from
# about 2.52 to about 0.75 in 8 iterations; kP 40 → 40.32 in 8, about 0.04 more by 50; kD 0.1 →
# 1.2 in 8, about 0.1 more by 50. Only these values are drawn ("changes little afterwards" gives
# no number for J at 50).
PAPER = {
    "J": {0: 2.52, 8: 0.75},
    "kp": {0: 40.0, 8: 40.32, 50: 40.36},
    "kd": {0: 0.1, 8: 1.2, 50: 1.3},
}
PAPER_STYLE = {"marker": "D", "ms": 5, "mfc": "white", "mec": plotting.OKABE_ITO["vermillion"],
               "mew": 1.2, "ls": "none", "zorder": 4}


def iterations_figure(it, paper=True):
    """(a) J, (b) kP, (c) kD against the IFT iteration (iterations_*.csv), with the paper's
    reported values (PAPER, open diamonds, "paper") at the iterations the table covers."""
    fig, axes = plotting.subplots(1, 3, height=2.2)
    last = int(it["iteration"].max())
    for ax, letter, col in zip(axes[0], "abc", ["J", "kp", "kd"]):
        ax.plot(it["iteration"], it[col], marker="o", ms=3.5 if len(it) <= 12 else 1.8,
                color=plotting.OKABE_ITO["blue"], label="tunebench")
        points = {i: v for i, v in PAPER[col].items() if i <= last} if paper else {}
        if points:
            ax.plot(list(points), list(points.values()), label="paper", **PAPER_STYLE)
        ax.set_xlabel(plotting.LABELS["iteration"])
        ax.set_ylabel(plotting.LABELS[col])
        ax.yaxis.set_major_locator(plotting.ticker.MaxNLocator(5))
        ax.xaxis.set_major_locator(plotting.ticker.MaxNLocator(6, integer=True))
        plotting.panel_label(ax, letter)
    plotting.legend_outside(axes[0, 2])
    return fig


MAX_POINTS = 2500  # per trace: a min–max envelope per bucket (the peaks kept, small SVGs)


def decimate(t, y, points=MAX_POINTS):
    """(t, y) thinned to about `points` samples: the first, minimum and maximum of each bucket,
    so the drawn line has the same envelope and peaks as the full trace."""
    import numpy as np

    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = len(t)
    if n <= points:
        return t, y
    buckets = max(1, points // 3)
    edges = np.linspace(0, n, buckets + 1).astype(int)
    idx = []
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        seg = y[a:b]
        idx += sorted({a, a + int(np.nanargmin(seg)), a + int(np.nanargmax(seg))})
    idx.append(n - 1)
    idx = np.array(sorted(set(idx)))
    return t[idx], y[idx]


def _trace_lines(ax, traces, names, labels, column):
    for name in labels:
        if name in traces:
            t, y = decimate(traces[name]["t"], column(traces[name]))
            ax.plot(t, y, label=names[name], **plotting.SERIES_STYLES[name])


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


EQUAL_TORQUES = 1e-9  # N·m: |τ2 − τ1| below this over the period counts as τ1 = τ2


def equal_torques(tr):
    """True when the trace's two torques are the same at every sample (to EQUAL_TORQUES, or
    1e-9 relative to the peak torque)."""
    peak = float(max(tr["tau1"].abs().max(), tr["tau2"].abs().max(), 1.0))
    return float((tr["tau2"] - tr["tau1"]).abs().max()) <= EQUAL_TORQUES * peak


def torques_figure(traces, names, labels):
    """(a) τ1 and (b) τ2 over the period, stacked on one time axis. When every robust-controller
    trace has τ1 = τ2 (the paper's task: REPORT.md's caption) panel (b) shows τ2 − τ1 instead, so
    it is not a copy of (a): 0 for those, ARC's difference otherwise; a note says so."""
    present = [l for l in labels if l in traces]
    same = [l for l in present if equal_torques(traces[l])]
    show_difference = bool(same) and len(same) < len(present)
    fig, axes = plotting.subplots(2, 1, height=3.8, sharex=True)
    _trace_lines(axes[0, 0], traces, names, labels, lambda tr: tr["tau1"])
    axes[0, 0].set_ylabel(plotting.LABELS["tau1"])
    plotting.panel_label(axes[0, 0], "a")
    if show_difference:
        _trace_lines(axes[1, 0], traces, names, labels, lambda tr: tr["tau2"] - tr["tau1"])
        axes[1, 0].set_ylabel(plotting.LABELS["tau_diff"])
        who = ", ".join(names[l] for l in same)
        axes[1, 0].set_title(
            rf"(b) $\tau_2-\tau_1$: {who} give $\tau_1=\tau_2$ on this task "
            r"($\tau$ is a multiple of $K = [1, 1]^\mathsf{T}/g$)", loc="left", fontsize=7)
    else:
        _trace_lines(axes[1, 0], traces, names, labels, lambda tr: tr["tau2"])
        axes[1, 0].set_ylabel(plotting.LABELS["tau2"])
        plotting.panel_label(axes[1, 0], "b")
    axes[1, 0].set_xlabel(plotting.LABELS["t"])
    axes[1, 0].set_xlim(traces[present[0]]["t"].min(), traces[present[0]]["t"].max())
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


CAPTIONS = {
    "fig4_iterations_8": "IFT's first 8 iterations from ρ0 = [40, 0.1] with the p = 2 schedule: "
                         "(a) J(ρi), (b) kP [1/s²] and (c) kD [1/s] against the iteration i "
                         "(the paper's Fig. 4); open diamonds: the values the paper reports "
                         "(J 2.52 → 0.75, kP 40 → 40.32, kD 0.1 → 1.2; docs/reproduction.md).",
    "fig6_iterations_50": "As Fig. 4 over 50 iterations (the paper's Fig. 6); open diamonds: the "
                          "paper's values at iterations 0, 8 and 50 (kP about 0.04 and kD about "
                          "0.1 above iteration 8's; the paper gives no number for J at 50).",
    "fig5_constraint_error": "The constraint error θ1 + θ2 over one period with the untuned "
                             "gains (i = 0), the tuned gains (i = 8), and the tuned gains on the "
                             "plant without mass uncertainty; the desired value is 0 (Fig. 5).",
    "fig7_constraint_comparison": "θ1 + θ2 of the tuned robust controller against Chen's ARC "
                                  "(a reconstruction, docs/arc.md) (Fig. 7).",
    "fig8_torques": "The input torques of the untuned and tuned robust controller and of ARC "
                    "(Figs. 8 and 9): (a) τ1; (b) τ2 − τ1 when the robust controller's τ1 = τ2 "
                    "(its torque is a multiple of K = [1, 1]ᵀ/g on this task, REPORT.md), else "
                    "τ2.",
    "landscape": "J on the log grid of the gain box (kP [1/s²], kD [1/s]) on a log colour scale "
                 "clipped at its 90th percentile, with white contours at 1.1, 2 and 5 × J*, the "
                 "grid's minimum ρ*, and the paths of the three 50-iteration IFT runs (p = 2, 1, "
                 "0) from ρ0 (open circle) to their last iterate.",
}


def main(folder):
    """Draws every figure whose CSVs are in `folder` (reproduce writes all of them,
    compare-controllers the comparison ones); a figure whose CSVs and scripts are unchanged since
    it was drawn is kept (plotting.save_all). Each is recorded in .figures.json with its
    caption."""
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
        jobs.append((out("landscape"), lambda: landscape_figure(folder), [out("landscape.csv")] + paths,
                     CAPTIONS["landscape"]))
    if have("i0", "i8", "arc"):
        jobs.append((out("fig8_torques"), lambda: torques_figure(traces, names, ["i0", "i8", "arc"]),
                     inputs("i0", "i8", "arc"), CAPTIONS["fig8_torques"]))
    if have("i0", "i8", "i8_nominal_plant"):
        jobs.append((out("fig5_constraint_error"),
                     lambda: constraint_figure(traces, names, ["i0", "i8", "i8_nominal_plant"]),
                     inputs("i0", "i8", "i8_nominal_plant"), CAPTIONS["fig5_constraint_error"]))
    if have("i8", "arc"):
        jobs.append((out("fig7_constraint_comparison"),
                     lambda: constraint_figure(traces, {**names, "i8": "robust, " + names["i8"]},
                                               ["i8", "arc"]),
                     inputs("i8", "arc"), CAPTIONS["fig7_constraint_comparison"]))
    for n in (8, 50):
        name = f"iterations_{n}.csv"
        if have_file(name):
            fig = f"fig{4 if n == 8 else 6}_iterations_{n}"
            jobs.append((out(fig), lambda name=name: iterations_figure(pd.read_csv(out(name))),
                         [out(name)], CAPTIONS[fig]))
    plotting.save_all(jobs, prepare=prepare)
    if have("i0", "i8", "arc"):
        for old in OLD_FIGURES:
            if os.path.exists(out(old)):
                os.remove(out(old))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
