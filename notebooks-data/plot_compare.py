#!/usr/bin/python3
"""Figures of `tunebench compare` and `tunebench landscape` from their CSVs.

    /usr/bin/python3 notebooks-data/plot_compare.py notebooks-data/results/compare
    /usr/bin/python3 notebooks-data/plot_compare.py LANDSCAPE_DIR [RUN_DIR ...]

(/usr/bin/python3: Debian's Python, which has python3-matplotlib and python3-pandas.)

Draws whatever the folder holds, each figure as .pdf and .png (300 dpi):

- convergence (curves.csv): per problem, the median over runs of the gap of the recommendation's
  noise-free J (what the tuner would hand over; the gap is on the instance's fixed reference
  scale, 1 = J_ref), with the interquartile band; a curve ends where the tuner's last run
  stopped (a marker shows where that is before the budget), gaps are drawn between 1e-8 and
  1e2 (+∞ — no finite J yet — at the top);
- ecdf (ecdf.csv): COCO's runtime ECDF over the 51 targets, pooled per dimension;
- landscape (landscape.csv, and landscape.json for J* and ρ*): J over a two-gain box on a log
  colour scale, ρ*, and each tuner's path where the data has one: the iterates of the run
  folders given after the first folder (or the folder's own iterations.csv: a `tune` run or a
  merged sweep), else each run's start and recommendation (a compare's runs.csv).

Every tuner keeps its colour, line style and marker from plotting.py in every figure. The
functions take pandas tables, so the notebook (tunebench.ipynb) draws the same figures.
"""
import json
import os
import re
import sys

import plotting  # first: it selects the backend and the style

import matplotlib.colors as mcolors  # noqa: E402
import matplotlib.patheffects as patheffects  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

# The gaps drawn: COCO's 51 targets go from 10^2 to 10^-8; a gap of 0 or below (J* reached or
# beaten within the reference's precision) cannot be drawn on a log axis, nor can +∞.
GAP_FLOOR = 1e-8
GAP_CEILING = 1e2


MARK_STEP = 0.11  # markers along a line every 11 % of the axes' diagonal


def _markevery(tuner):
    """Markers spaced along the line, shifted by the tuner's fixed index (plotting.TUNER_STYLES),
    so curves on top of each other (ceres-lm and ceres-dogleg often are) show both markers."""
    names = list(plotting.TUNER_STYLES)
    i = names.index(tuner) if tuner in names else len(tuner)
    shift = ((i % 8) / 8 + (0.5 if i % 16 >= 8 else 0.0)) % 1.0
    return (MARK_STEP * shift, MARK_STEP)


def _width(ncols):
    """A double column for three or more panels a row, narrower for one or two."""
    return plotting.DOUBLE_COLUMN if ncols > 2 else 2.4 + 2.3 * ncols


def median_curve(h):
    """Median and interquartile range over the runs of one tuner on one problem, per experiment
    from 1 to the last experiment of its longest run. A run that stopped earlier keeps its final
    best value from then on (it spent no more experiments); nothing is drawn beyond the longest
    run."""
    h = h.assign(recommended_gap=h["recommended_gap"].clip(upper=GAP_CEILING))  # +∞ at the top
    wide = h.pivot_table(index="experiments", columns=["instance", "repetition"],
                         values="recommended_gap")
    end = int(wide.index.max())
    wide = wide.reindex(range(1, end + 1)).ffill()
    q = wide.quantile([0.25, 0.5, 0.75], axis=1).T.clip(lower=GAP_FLOOR, upper=GAP_CEILING)
    return q


def convergence_figure(curves, budget=None, ncols=4):
    """One panel per problem; see the module docstring."""
    problems = list(dict.fromkeys(curves["problem"]))
    tuners = plotting.order_tuners(curves["tuner"].unique())
    budget = budget or int(curves["experiments"].max())
    ncols = max(1, min(ncols, len(problems)))
    fig, axes, legend_ax = plotting.panel_grid_with_legend(len(problems), ncols=ncols,
                                                           width=_width(ncols))
    for ax, problem in zip(axes, problems):
        g = curves[curves["problem"] == problem]
        for tuner in tuners:
            h = g[g["tuner"] == tuner]
            if h.empty:
                continue
            q = median_curve(h)
            style = plotting.tuner_style(tuner)
            ax.plot(q.index, q[0.5], label=tuner, drawstyle="steps-post",
                    markevery=_markevery(tuner), **style)
            ax.fill_between(q.index, q[0.25], q[0.75], step="post", color=style["color"],
                            alpha=0.07, lw=0, rasterized=True)
            if q.index[-1] < budget:  # where the last run stopped
                ax.plot(q.index[-1], q[0.5].iloc[-1],
                        **{**style, "linestyle": "none", "markersize": 5.5})
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(1, budget)
        ax.set_ylim(GAP_FLOOR / 2, 2 * GAP_CEILING)
        ax.set_title(problem, fontsize=7)
        ax.grid(which="minor", alpha=0.1)
    plotting.bottom_xlabels(axes, ncols, "experiments")
    for ax in axes[::ncols]:
        ax.set_ylabel("median gap of the\nrecommendation")
    handles, labels = plotting.unique_handles(axes)
    plotting.legend_in(legend_ax, handles, labels, ncol=min(4 if ncols > 2 else 2, len(labels)))
    return fig


def ecdf_figure(data, scopes=None):
    """COCO's runtime ECDF, one panel per scope (default: the per-dimension pools)."""
    if scopes is None:
        scopes = [s for s in dict.fromkeys(data["scope"]) if str(s).startswith("dimension")]
        if not scopes:
            scopes = list(dict.fromkeys(data["scope"]))
    tuners = plotting.order_tuners(data["tuner"].unique())
    ncols = min(3, len(scopes))
    fig, axes, legend_ax = plotting.panel_grid_with_legend(len(scopes), ncols=ncols,
                                                           row_height=2.2, width=_width(ncols))
    budget = int(data["experiments"].max())
    for ax, scope in zip(axes, scopes):
        g = data[data["scope"] == scope]
        for tuner in tuners:
            h = g[g["tuner"] == tuner].sort_values("experiments")
            if h.empty:
                continue
            ax.plot(h["experiments"], h["fraction"], drawstyle="steps-post", label=tuner,
                    markevery=_markevery(tuner), **plotting.tuner_style(tuner))
        ax.set_xscale("log")
        ax.set_xlim(1, budget)
        ax.set_ylim(0, 1.0)
        ax.set_title(str(scope))
        ax.grid(which="minor", alpha=0.1)
    plotting.bottom_xlabels(axes, ncols, "experiments")
    axes[0].set_ylabel("fraction of (run, target)\npairs solved")
    handles, labels = plotting.unique_handles(axes)
    plotting.legend_in(legend_ax, handles, labels, ncol=min(4 if ncols > 2 else 2, len(labels)))
    return fig


# ------------------------------------------------------------------------------ landscape

# For paths whose tuners share a colour (the 16 fixed styles use each of the 8 Okabe–Ito colours
# twice): Paul Tol's "muted" colours, also colour-blind safe.
TOL_MUTED = ["#332288", "#88CCEE", "#44AA99", "#117733", "#999933", "#DDCC77", "#CC6677",
             "#882255", "#AA4499"]


def distinct_colours(preferred):
    """(name, colour) pairs → {name: colour}: each name keeps its colour unless an earlier name
    has it, then it takes the next free one, so no two paths share a colour."""
    used, out = set(), {}
    for name, colour in preferred:
        if name in out:
            continue
        if colour in used:
            colour = next((c for c in plotting.PALETTE + TOL_MUTED if c not in used), colour)
        used.add(colour)
        out[name] = colour
    return out


def landscape_figure(land, rho_star=None, J_star=None, paths=(), ends=None, star_label=None):
    """J over a two-gain box (the first two columns of landscape.csv), log colour scale.

    rho_star, J_star: the optimum (default: the grid's minimum; star_label, e.g. "grid", is
    added to its legend entry). paths: (label, style, table)
    with the two gain columns, drawn in order with start and end markers. ends: a table with
    tuner, start_<g>, end_<g> columns (compare's runs), drawn as start → end segments."""
    gx, gy = land.columns[0], land.columns[1]
    x = np.sort(land[gx].unique())
    y = np.sort(land[gy].unique())
    J = land.pivot(index=gy, columns=gx, values="J").loc[y, x].to_numpy()
    finite = np.isfinite(J) & (J > 0)
    if rho_star is None:
        i = land["J"].where(np.isfinite(land["J"])).idxmin()
        rho_star, J_star = (land[gx][i], land[gy][i]), land["J"][i]
    fig, axes = plotting.subplots(1, 1, width=plotting.DOUBLE_COLUMN * 0.72, height=3.6)
    ax = axes[0, 0]
    ax.grid(False)
    norm = mcolors.LogNorm(vmin=np.nanmin(J[finite]), vmax=np.nanmax(J[finite]))
    mesh = ax.pcolormesh(x, y, np.where(finite, J, np.nan), shading="auto", norm=norm,
                         cmap="viridis", rasterized=True)
    fig.colorbar(mesh, ax=ax, label=r"$J(\rho)$", pad=0.02)
    halo = [patheffects.withStroke(linewidth=2.6, foreground="white")]
    preferred = [(label, style.get("color", plotting.tuner_colour(label))) for label, style, _ in paths]
    if ends is not None:
        preferred += [(t, plotting.tuner_colour(t)) for t in dict.fromkeys(ends["tuner"])]
    colour = distinct_colours(preferred)
    for i, (label, style, table) in enumerate(paths):
        style = {"linewidth": 1.1, **style, "color": colour[label], "markersize": 2.5}
        z = 4 - i / max(1, len(paths))  # the first path on top: short paths stay visible
        ax.plot(table[gx], table[gy], label=label, path_effects=halo, zorder=z, **style)
        ax.plot(table[gx].iloc[0], table[gy].iloc[0], "o", mfc="white", mec=colour[label], ms=4,
                zorder=z)
        ax.plot(table[gx].iloc[-1], table[gy].iloc[-1], marker=style.get("marker", "o"),
                color=colour[label], mec="black", mew=0.5, ms=6, ls="none", zorder=z)
    if ends is not None:
        for tuner, g in ends.groupby("tuner", sort=False):
            style = {**plotting.tuner_style(tuner), "color": colour[tuner]}
            for _, row in g.iterrows():
                ax.plot([row["start_" + gx], row["end_" + gx]], [row["start_" + gy], row["end_" + gy]],
                        lw=0.6, color=colour[tuner], alpha=0.7, ls=style["linestyle"])
            ax.plot(g["end_" + gx], g["end_" + gy], ls="none", marker=style["marker"],
                    color=colour[tuner], mec="black", mew=0.4, ms=4, label=f"{tuner} (end)")
    star = (r"$\rho^*$" + (f" ({star_label})" if star_label else "")
            + (f", $J^* = {J_star:.3g}$" if J_star is not None else ""))
    ax.plot(*rho_star, marker="*", ms=13, color="white", mec="black", mew=0.9, ls="none",
            label=star, zorder=5)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(y.min(), y.max())
    ax.set_xlabel(plotting.gain_label(gx))
    ax.set_ylabel(plotting.gain_label(gy))
    plotting.legend_outside(ax, where="below", ncol=2)
    return fig


def parse_gains(text):
    """'kp=23.4;kd=0.08' → {'kp': 23.4, 'kd': 0.08}."""
    return {k: float(v) for k, v in re.findall(r"([^=;]+)=([^;]+)", str(text))}


def run_paths(folder, gx, gy):
    """(label, style, table) per run of a `tune` run folder or a merged sweep: the iterates of
    iterations.csv (experiments.csv if there is none) in the gains gx, gy."""
    for name in ("iterations.csv", "experiments.csv"):
        path = os.path.join(folder, name)
        if os.path.exists(path):
            table = pd.read_csv(path)
            break
    else:
        return []
    if not {gx, gy} <= set(table.columns):
        return []
    runs = list(dict.fromkeys(table["run_id"])) if "run_id" in table else [None]
    out = []
    for run in runs:
        t = table if run is None else table[table["run_id"] == run]
        tuner = str(t["tuner"].iloc[0]) if "tuner" in t else "run"
        label = tuner if len(runs) == 1 else f"{tuner} ({run})"
        out.append((label, plotting.tuner_style(tuner), t))
    return out


def landscape_from_folder(folder, run_dirs=()):
    land = pd.read_csv(os.path.join(folder, "landscape.csv"))
    gx, gy = land.columns[0], land.columns[1]
    rho_star = J_star = None
    meta_path = os.path.join(folder, "landscape.json")
    if os.path.exists(meta_path):
        meta = json.load(open(meta_path))
        if "rho_star" in meta and len(meta["rho_star"]) == 2:
            rho_star, J_star = meta["rho_star"], meta.get("J_star")
    paths = [p for d in (run_dirs or [folder]) for p in run_paths(d, gx, gy)]
    ends = None
    runs_csv = os.path.join(folder, "runs.csv")
    if not paths and os.path.exists(runs_csv):
        runs = pd.read_csv(runs_csv)
        if {"start", "recommendation"} <= set(runs.columns):
            rows = []
            for _, r in runs.iterrows():
                s, e = parse_gains(r["start"]), parse_gains(r["recommendation"])
                if {gx, gy} <= set(s) and {gx, gy} <= set(e):
                    rows.append({"tuner": r["tuner"], "start_" + gx: s[gx], "start_" + gy: s[gy],
                                 "end_" + gx: e[gx], "end_" + gy: e[gy]})
            ends = pd.DataFrame(rows) if rows else None
        elif {"best_" + gx, "best_" + gy} <= set(runs.columns):  # older compare output
            ends = runs.rename(columns={"best_" + gx: "end_" + gx, "best_" + gy: "end_" + gy})
            ends["start_" + gx], ends["start_" + gy] = ends["end_" + gx], ends["end_" + gy]
    return landscape_figure(land, rho_star, J_star, paths, ends)


def main(folder, run_dirs=()):
    out = lambda name: os.path.join(folder, name)
    jobs = []
    if os.path.exists(out("landscape.csv")):
        jobs.append((out("landscape"), lambda: landscape_from_folder(folder, run_dirs)))
    if os.path.exists(out("curves.csv")):
        jobs.append((out("convergence"), lambda: convergence_figure(pd.read_csv(out("curves.csv")))))
    if os.path.exists(out("ecdf.csv")):
        jobs.append((out("ecdf"), lambda: ecdf_figure(pd.read_csv(out("ecdf.csv")))))
    plotting.save_all(jobs)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:])
