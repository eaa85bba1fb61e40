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
import matplotlib.lines as mlines  # noqa: E402
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.patheffects as patheffects  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

# The gaps drawn: COCO's 51 targets go from 10^2 to 10^-8; a gap of 0 or below (J* reached or
# beaten within the reference's precision) cannot be drawn on a log axis, nor can +∞.
GAP_FLOOR = 1e-8
GAP_CEILING = 1e2


MARK_STEP = 0.11  # markers along a line every 11 % of the axes' diagonal
MAX_LINES = 8  # more tuners than this: small multiples, one panel per family

# The other tuners behind a family's panel: grey and rasterized (cheap in PDF and SVG).
CONTEXT = {"color": "0.82", "linewidth": 0.6, "linestyle": "-", "zorder": 0.5, "rasterized": True}


def _markevery(tuner):
    """Markers spaced along the line, shifted by the tuner's fixed index (plotting.TUNER_STYLES),
    so curves on top of each other (ceres-lm and ceres-dogleg often are) show both markers."""
    names = list(plotting.TUNER_STYLES)
    i = names.index(tuner) if tuner in names else zlib_index(tuner)
    shift = (i * 0.382) % 1.0  # the golden ratio's fraction: neighbours far apart
    return (MARK_STEP * shift, MARK_STEP)


def zlib_index(name):
    import zlib

    return zlib.crc32(name.encode()) % 97


def _width(ncols):
    """A double column for three or more panels a row, narrower for one or two."""
    return plotting.DOUBLE_COLUMN if ncols > 2 else 2.4 + 2.3 * ncols


def problem_title(problem, dimension=None, config=None):
    """A panel title: the problem's name; the config's own problem ("config") by what the
    configuration sets (config: the parsed config.toml, when there is one)."""
    if str(problem) != "config":
        return str(problem)
    parts = []
    if config:
        sc, ctl = config.get("scenario", {}), config.get("controller", {})
        parts = [str(v) for v in (sc.get("system"), sc.get("constraint")) if v]
        if ctl.get("kind"):
            parts.append(f"{ctl['kind']} controller")
    text = "configured problem" + (": " + ", ".join(parts) if parts else "")
    if dimension is not None:
        text += f" ({int(dimension)} gains)"
    return text


def read_config(folder):
    """The folder's config.toml as a dict, or None."""
    path = os.path.join(folder, "config.toml")
    if not os.path.isfile(path):
        return None
    try:
        import tomllib

        with open(path, "rb") as f:
            return tomllib.load(f)
    except (ImportError, OSError, ValueError):
        return None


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


def step_points(q):
    """The rows of a step curve where a value changes, and the last: drawn with steps-post they
    give the same picture with far fewer vertices (small SVGs and PDFs)."""
    if len(q) <= 2:
        return q
    changed = (q.diff().abs() > 0).any(axis=1)
    changed.iloc[0] = changed.iloc[-1] = True
    return q[changed.to_numpy()]


def _grid(nrows, ncols, width, row_height, legend_h, sharey_rows=False, sharey_all=False):
    """nrows × ncols panels (shared x) over a legend row; sharey_rows: one y axis per row."""
    fig = plotting.plt.figure(figsize=(width, row_height * nrows + legend_h), layout="constrained")
    grid = fig.add_gridspec(nrows + 1, ncols, height_ratios=[row_height] * nrows + [legend_h])
    axes = [[None] * ncols for _ in range(nrows)]
    first = None
    for r in range(nrows):
        for c in range(ncols):
            share = {}
            if first is not None:
                share["sharex"] = first
            if sharey_all and first is not None:
                share["sharey"] = first
            elif sharey_rows and c:
                share["sharey"] = axes[r][0]
            axes[r][c] = fig.add_subplot(grid[r, c], **share)
            first = first or axes[r][c]
    legend_ax = fig.add_subplot(grid[nrows, :])
    legend_ax.set_axis_off()
    return fig, axes, legend_ax


def _wrapped(n, ncols, width, row_height, legend_h, **share):
    """n panels in rows of ncols over a legend row (the unused cells of the last row hidden):
    the figure, the n axes in reading order and the legend's axes."""
    nrows = -(-n // ncols)
    fig, grid_axes, legend_ax = _grid(nrows, ncols, width, row_height, legend_h, **share)
    flat = [ax for row in grid_axes for ax in row]
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n], legend_ax


def _finish_log_panels(axes_flat, ncols, n, xlabel):
    for i, ax in enumerate(axes_flat):
        if i + ncols < n:
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel(xlabel)


def convergence_figure(curves, budget=None, ncols=4, config=None, max_lines=MAX_LINES):
    """The median gap of the recommendation against experiments, with its interquartile band:
    one panel per problem, or, with more than max_lines tuners, a row per problem and a column
    per tuner family (the other tuners' medians in grey behind). Each problem's y axis is ranged
    to its data; see the module docstring."""
    problems = list(dict.fromkeys(curves["problem"]))
    dims = curves.groupby("problem")["dimension"].first() if "dimension" in curves else {}
    tuners = plotting.order_tuners(curves["tuner"].unique())
    styles = plotting.tuner_styles(tuners)
    xmax = budget or int(curves["experiments"].max())
    medians = {}
    for problem in problems:
        g = curves[curves["problem"] == problem]
        for tuner in tuners:
            h = g[g["tuner"] == tuner]
            if not h.empty:
                medians[problem, tuner] = step_points(median_curve(h))
    groups = plotting.group_by_family(tuners)
    by_family = len(tuners) > max_lines and len(groups) > 1
    legend_h = plotting.legend_height(tuners)
    one = by_family and len(problems) == 1  # one problem: a panel per family
    if one:
        ncols = min(3, len(groups))
        fig, flat, legend_ax = _wrapped(len(groups), ncols, plotting.DOUBLE_COLUMN, 1.75, legend_h,
                                        sharey_all=True)
        cells = [(ax, problems[0], members) for ax, (_, members) in zip(flat, groups)]
    elif by_family:
        nrows, ncols = len(problems), len(groups)
        fig, grid_axes, legend_ax = _grid(nrows, ncols, plotting.DOUBLE_COLUMN, 1.15, legend_h,
                                          sharey_rows=True)
        cells = [(grid_axes[r][c], problem, members)
                 for r, problem in enumerate(problems) for c, (_, members) in enumerate(groups)]
    else:
        ncols = max(1, min(ncols, len(problems)))
        fig, flat, legend_ax = _wrapped(len(problems), ncols, _width(ncols), 1.9, legend_h)
        cells = [(ax, problem, tuners) for ax, problem in zip(flat, problems)]
    budgets = curves.groupby("problem")["experiments"].max()
    for ax, problem, members in cells:
        problem_budget = max(int(budgets[problem]), 1) if budget is None else budget
        if by_family:  # the other families, for context
            for tuner in tuners:
                if tuner not in members and (problem, tuner) in medians:
                    q = medians[problem, tuner]
                    ax.plot(q.index, q[0.5], drawstyle="steps-post", **CONTEXT)
        for tuner in members:
            if (problem, tuner) not in medians:
                continue
            q = medians[problem, tuner]
            style = styles[tuner]
            ax.plot(q.index, q[0.5], label=tuner, drawstyle="steps-post",
                    markevery=_markevery(tuner), **style)
            ax.fill_between(q.index, q[0.25], q[0.75], step="post", color=style["color"],
                            alpha=0.07, lw=0, rasterized=True)
            if q.index[-1] < problem_budget:  # where the last run stopped
                ax.plot(q.index[-1], q[0.5].iloc[-1],
                        **{**style, "linestyle": "none", "markersize": 5.5})
        plotting.log_axis(ax, "x")
        plotting.log_axis(ax, "y")
        ax.set_xlim(1, xmax)
        values = [medians[problem, t][[0.25, 0.5, 0.75]].to_numpy().ravel()
                  for t in tuners if (problem, t) in medians]
        limits = plotting.data_log_limits(np.concatenate(values) if values else [],
                                          GAP_FLOOR, GAP_CEILING, pad=1.4)
        if limits:
            ax.set_ylim(*limits)
        if not by_family:  # small panels: major grid lines only
            ax.grid(which="minor", alpha=0.1)
    title = lambda p: problem_title(p, dims.get(p) if len(dims) else None, config)
    if one:
        fig.suptitle(title(problems[0]), fontsize=8)
        for (ax, _, _), (family, _) in zip(cells, groups):
            ax.set_title(plotting.FAMILY_TITLES[family], fontsize=7)
        flat = [ax for ax, _, _ in cells]
        for i, ax in enumerate(flat):
            if i % ncols:
                ax.tick_params(labelleft=False)
            else:
                ax.set_ylabel("median gap of the\nrecommendation")
        _finish_log_panels(flat, ncols, len(flat), "experiments")
    elif by_family:
        for c, (family, _) in enumerate(groups):
            grid_axes[0][c].set_title(plotting.FAMILY_TITLES[family], fontsize=7)
        for r, problem in enumerate(problems):
            grid_axes[r][0].set_ylabel(title(problem) + "\nmedian gap", fontsize=6)
            for c in range(1, ncols):
                grid_axes[r][c].tick_params(labelleft=False)
        flat = [ax for row in grid_axes for ax in row]
        _finish_log_panels(flat, ncols, len(flat), "experiments")
    else:
        for ax, problem, _ in cells:
            ax.set_title(title(problem), fontsize=7)
        flat = [ax for ax, _, _ in cells]
        _finish_log_panels(flat, ncols, len(flat), "experiments")
        for ax in flat[::ncols]:
            ax.set_ylabel("median gap of the\nrecommendation")
    handles, labels = plotting.unique_handles([ax for ax, _, _ in cells])
    plotting.family_legend(legend_ax, handles, labels)
    return fig


def ecdf_figure(data, scopes=None, config=None, max_lines=MAX_LINES):
    """COCO's runtime ECDF, one panel per scope (default: the per-dimension pools); with more
    than max_lines tuners, a row per tuner family (the other tuners in grey behind)."""
    if scopes is None:
        scopes = [s for s in dict.fromkeys(data["scope"]) if str(s).startswith("dimension")]
        if not scopes:
            scopes = list(dict.fromkeys(data["scope"]))
    tuners = plotting.order_tuners(data["tuner"].unique())
    styles = plotting.tuner_styles(tuners)
    groups = plotting.group_by_family(tuners)
    by_family = len(tuners) > max_lines and len(groups) > 1
    budget = int(data["experiments"].max())
    legend_h = plotting.legend_height(tuners)
    one = by_family and len(scopes) == 1  # one scope: a panel per family
    if one:
        ncols = min(3, len(groups))
        fig, flat, legend_ax = _wrapped(len(groups), ncols, plotting.DOUBLE_COLUMN, 1.75, legend_h,
                                        sharey_all=True)
        cells = [(ax, scopes[0], members) for ax, (_, members) in zip(flat, groups)]
    elif by_family:
        nrows, ncols = len(groups), len(scopes)
        fig, grid_axes, legend_ax = _grid(nrows, ncols, _width(max(ncols, 3)), 1.3, legend_h,
                                          sharey_all=True)
        cells = [(grid_axes[r][c], scope, members)
                 for r, (_, members) in enumerate(groups) for c, scope in enumerate(scopes)]
    else:
        ncols = min(3, len(scopes))
        fig, flat, legend_ax = _wrapped(len(scopes), ncols, _width(ncols), 2.2, legend_h,
                                        sharey_all=True)
        cells = [(ax, scope, tuners) for ax, scope in zip(flat, scopes)]
    for ax, scope, members in cells:
        g = data[data["scope"] == scope]
        if by_family:
            for tuner in tuners:
                h = g[g["tuner"] == tuner].sort_values("experiments")
                if tuner not in members and not h.empty:
                    h = step_points(h.set_index("experiments")[["fraction"]])
                    ax.plot(h.index, h["fraction"], drawstyle="steps-post", **CONTEXT)
        for tuner in members:
            h = g[g["tuner"] == tuner].sort_values("experiments")
            if h.empty:
                continue
            h = step_points(h.set_index("experiments")[["fraction"]])
            ax.plot(h.index, h["fraction"], drawstyle="steps-post", label=tuner,
                    markevery=_markevery(tuner), **styles[tuner])
        plotting.log_axis(ax, "x")
        ax.set_xlim(1, budget)
        ax.set_ylim(0, 1.0)
        ax.grid(which="minor", alpha=0.1)
    title = lambda s: problem_title(s, None, config)
    flat = [ax for ax, _, _ in cells]
    if one:
        fig.suptitle(title(scopes[0]), fontsize=8)
        for (ax, _, _), (family, _) in zip(cells, groups):
            ax.set_title(plotting.FAMILY_TITLES[family], fontsize=7)
        for i, ax in enumerate(flat):
            if i % ncols:
                ax.tick_params(labelleft=False)
            else:
                ax.set_ylabel("fraction of (run, target)\npairs solved")
    elif by_family:
        for c, scope in enumerate(scopes):
            grid_axes[0][c].set_title(title(scope), fontsize=7)
        for r, (family, _) in enumerate(groups):
            grid_axes[r][0].set_ylabel(plotting.FAMILY_TITLES[family] + "\nfraction solved",
                                       fontsize=6.5)
            for c in range(1, ncols):
                grid_axes[r][c].tick_params(labelleft=False)
    else:
        for ax, scope, _ in cells:
            ax.set_title(title(scope))
        for i, ax in enumerate(flat):
            if i % ncols:
                ax.tick_params(labelleft=False)
        flat[0].set_ylabel("fraction of (run, target)\npairs solved")
    _finish_log_panels(flat, ncols, len(flat), "experiments")
    handles, labels = plotting.unique_handles(flat)
    plotting.family_legend(legend_ax, handles, labels)
    return fig


# ------------------------------------------------------------------------------ landscape

# For paths whose colours coincide (a tuner's path beside IFT's own series): the next free one.
TOL_MUTED = plotting.TOL_MUTED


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


CLIP_QUANTILE = 0.9
CONTOUR_FACTORS = (1.1, 2.0, 5.0)


def landscape_figure(land, rho_star=None, J_star=None, paths=(), ends=None, star_label=None,
                     units=None):
    """J over a two-gain box (the first two columns of landscape.csv), log colour scale.

    rho_star, J_star: the optimum (default: the grid's minimum; star_label, e.g. "grid", is
    added to its legend entry). paths: (label, style, table)
    with the two gain columns, drawn in order with start and end markers. ends: a table with
    tuner, start_<g>, end_<g> columns (compare's runs), drawn as start → end segments. units:
    {gain: unit} (default plotting.GAIN_UNITS)."""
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
    # The colour scale shows the basin: from the grid's minimum to its CLIP_QUANTILE quantile
    # (higher values all in the top colour: the box's far corners reach 10^4 × J*), with contours
    # at 1.1, 2 and 5 × J*.
    values = J[finite]
    jmin = float(np.nanmin(values))
    top = float(np.nanquantile(values, CLIP_QUANTILE))
    if not top > jmin * 1.05:
        top = float(np.nanmax(values))
    norm = mcolors.LogNorm(vmin=jmin, vmax=max(top, jmin * 1.05))
    mesh = ax.pcolormesh(x, y, np.where(finite, J, np.nan), shading="auto", norm=norm,
                         cmap="viridis", rasterized=True)
    cbar = fig.colorbar(mesh, ax=ax, label=r"$J(\rho)$" + (
        f" (clipped at its {CLIP_QUANTILE:.0%} quantile)" if top < np.nanmax(values) else ""),
        pad=0.02, extend="max" if top < np.nanmax(values) else "neither")
    cbar.ax.yaxis.set_major_locator(plotting.FitLogLocator())
    cbar.ax.yaxis.set_major_formatter(plotting.NumberFormatter())
    cbar.ax.yaxis.set_minor_formatter(plotting.ticker.NullFormatter())
    j_ref = J_star if J_star is not None and np.isfinite(J_star) and J_star > 0 else jmin
    levels = [f * j_ref for f in CONTOUR_FACTORS if jmin < f * j_ref < np.nanmax(values)]
    contour_handles = []
    if levels and len(x) > 1 and len(y) > 1:
        # Told apart by line style and named in the legend: inline labels overprint where the
        # contours crowd (a steep wall, a coarse grid).
        factors = [f for f in CONTOUR_FACTORS if jmin < f * j_ref < np.nanmax(values)]
        dashes = ["solid", "dashed", "dotted", "dashdot"]
        ax.contour(x, y, np.where(finite, J, np.nan), levels=levels, colors="white",
                   linewidths=0.7, alpha=0.9, linestyles=dashes[:len(levels)])
        contour_handles = [mlines.Line2D([], [], color="0.35", lw=0.7, ls=d,
                                                  label=f"J = {f:g} × J*")
                           for f, d in zip(factors, dashes)]
    if not finite.all():
        # Grid points whose experiment diverged (J = ∞) or has no value: grey, not blank.
        ax.pcolormesh(x, y, np.where(finite, np.nan, 1.0), shading="auto", cmap=mcolors.ListedColormap(["0.82"]),
                      rasterized=True)
        contour_handles.append(mpatches.Patch(color="0.82", label="diverged (J = ∞)"))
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
    plotting.log_axis(ax, "x")
    plotting.log_axis(ax, "y")
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(y.min(), y.max())
    ax.set_xlabel(plotting.gain_label(gx, units=units))
    ax.set_ylabel(plotting.gain_label(gy, units=units))
    handles, labels = ax.get_legend_handles_labels()
    handles += contour_handles
    labels += [h.get_label() for h in contour_handles]
    plotting.legend_outside(ax, where="below", ncol=2 if len(handles) < 5 else 3,
                            handles=handles, labels=labels)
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
    return landscape_figure(land, rho_star, J_star, paths, ends,
                            units=plotting.gain_units(folder))


CAPTIONS = {
    "convergence": "Median over runs (line) and interquartile range (band) of the gap "
                   "(J − J*)/(J_ref − J*) of each tuner's recommendation — the noise-free J of the "
                   "gains it would hand over — against the experiments spent, per problem; a "
                   "marker before the budget shows where a tuner's last run stopped; each "
                   "problem's axis is ranged to its data, +∞ (no finite J yet) at the top. With "
                   "more than 8 tuners, one column per tuner family, the other tuners in grey.",
    "ecdf": "COCO's runtime ECDF: the fraction of (run, target) pairs solved against the "
            "experiments spent, over the 51 targets 10^2 … 10^-8 of the gap, pooled per "
            "dimension. With more than 8 tuners, one row per tuner family, the other tuners in "
            "grey.",
    "landscape": "J over the two-gain box on a log colour scale clipped at its 90th percentile "
                 "(white contours at 1.1, 2 and 5 × J*, named in the legend; grey: diverged), the optimum ρ* and each tuner's path or "
                 "start → recommendation segments.",
}


def main(folder, run_dirs=()):
    out = lambda name: os.path.join(folder, name)
    config = read_config(folder)
    jobs = []
    if os.path.exists(out("landscape.csv")):
        jobs.append((out("landscape"), lambda: landscape_from_folder(folder, run_dirs), (),
                     CAPTIONS["landscape"]))
    if os.path.exists(out("curves.csv")):
        jobs.append((out("convergence"),
                     lambda: convergence_figure(pd.read_csv(out("curves.csv")), config=config), (),
                     CAPTIONS["convergence"]))
    if os.path.exists(out("ecdf.csv")):
        jobs.append((out("ecdf"), lambda: ecdf_figure(pd.read_csv(out("ecdf.csv")), config=config),
                     (), CAPTIONS["ecdf"]))
    plotting.save_all(jobs)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:])
