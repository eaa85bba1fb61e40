#!/usr/bin/python3
"""The one plotting style of tunebench: every script in this folder and the notebook use it.

    import plotting            # first: it selects the backend and the style
    fig, ax = plotting.subplots()
    ax.plot(x, y, label="ift", **plotting.tuner_style("ift"))
    plotting.legend_outside(ax)
    plotting.save(fig, "out/figure.png")   # writes out/figure.pdf and out/figure.png

What it fixes, once for all figures (`/usr/bin/python3 notebooks-data/plotting.py OUT` draws a
sheet of the tuner styles into OUT.pdf and OUT.png, to check them by eye):

- output: save() writes a vector PDF beside a 300 dpi PNG, each atomically; save_all() draws a
  script's figures on every core (forked workers, the same files);
- layout: constrained layout, so labels of neighbouring panels never collide; figure widths of
  a journal's single (3.5 in) and double (7.2 in) column;
- labels: mathtext for symbols (LABELS, gain_label);
- colours: the Okabe–Ito palette (colour-blind safe); each of the 16 registered tuners has a fixed
  (colour, line style, marker) triple that no other tuner shares, whatever else is in a figure;
- legends: outside the data (legend_outside) or in an empty panel (legend_in).
"""
import os
import sys
import tempfile
import time
import zlib

import matplotlib

# Scripts draw into files; in a notebook the kernel has already chosen the inline backend.
if "ipykernel" not in sys.modules:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.transforms import ScaledTranslation  # noqa: E402

# Okabe & Ito (2008), "Color universal design": distinguishable with every common colour-vision
# deficiency. Yellow is last: it is the weakest on white.
OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky blue": "#56B4E9",
    "bluish green": "#009E73",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish purple": "#CC79A7",
    "yellow": "#F0E442",
}
PALETTE = list(OKABE_ITO.values())

SINGLE_COLUMN = 3.5  # inches
DOUBLE_COLUMN = 7.2

STYLE = {
    "figure.constrained_layout.use": True,
    "figure.dpi": 100,
    "savefig.dpi": 300,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    "pdf.fonttype": 42,  # TrueType in the PDF: editable text, accepted by journals
    "svg.fonttype": "path",  # text as glyph paths: the SVG looks the same in every browser
    "svg.hashsalt": "tunebench",  # fixed element ids: the same data gives the same SVG
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "legend.frameon": False,
    "legend.handlelength": 2.6,
    "lines.linewidth": 1.2,
    "lines.markersize": 3.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "axes.prop_cycle": matplotlib.cycler(color=PALETTE),
    "image.cmap": "viridis",
}
plt.rcParams.update(STYLE)
if "ipykernel" in sys.modules:
    plt.rcParams["figure.dpi"] = 140  # sharper inline figures; files keep savefig.dpi

# Axis labels in mathtext. Units in brackets.
LABELS = {
    "kp": r"$k_P$ [1/s²]",
    "kd": r"$k_D$ [1/s]",
    "J": r"$J(\rho)$",
    "iteration": r"iteration $i$",
    "t": r"$t$ [s]",
    "constraint": r"$\theta_1+\theta_2$ [rad]",
    "tau1": r"$\tau_1$ [N·m]",
    "tau2": r"$\tau_2$ [N·m]",
    "tau_diff": r"$\tau_2-\tau_1$ [N·m]",
    "experiments": "experiments",
    "lambda": r"$\lambda$",
}

_GREEK = {"kappa": r"\kappa", "epsilon": r"\varepsilon", "lambda": r"\lambda", "rho": r"\rho"}

# Units of the controllers' gains (`tunebench simulate [--controller arc] --print-gains`): the
# robust controller's kP [1/s²] and kD [1/s] (also per constraint: kp_1, kd_2, ...), ARC's
# κ [1/s], k1 [-], k2 [1/s], ε [-]. Used when the CSVs do not carry the units themselves
# (gain_units() reads a gains.csv with name and unit columns when a folder has one).
GAIN_UNITS = {"kp": "1/s²", "kd": "1/s", "kappa": "1/s", "k1": "", "k2": "1/s", "epsilon": ""}


def gain_units(folder=None):
    """{gain: unit}: GAIN_UNITS, overridden by folder/gains.csv (columns name, unit) if there."""
    units = dict(GAIN_UNITS)
    path = os.path.join(folder, "gains.csv") if folder else ""
    if path and os.path.isfile(path):
        import csv

        try:
            with open(path, encoding="utf-8", newline="") as f:
                for row in csv.DictReader(f):
                    if row.get("name") and row.get("unit") is not None:
                        units[row["name"]] = row["unit"].strip()
        except (OSError, ValueError, UnicodeDecodeError, csv.Error):
            pass
    return units


def gain_unit(name, units=None):
    """The unit of a gain (kp_2 has kp's), or None when unknown; "" is dimensionless."""
    units = GAIN_UNITS if units is None else units
    if name in units:
        return units[name]
    base = name.partition("_")[0]
    return units.get(base)


def gain_label(name, unit=True, units=None):
    """Mathtext for a gain name with its unit: kp → $k_P$ [1/s²], kd_2 → $k_{D,2}$ [1/s],
    kappa → $\\kappa$ [1/s], k1 → $k_1$ [–], p_3 → $p_3$; any other name is returned as it is.
    unit=False: the symbol only."""
    base, _, index = name.partition("_")
    if base in ("kp", "kd"):
        sub = base[1].upper() + ("," + index if index else "")
        text = rf"$k_{{{sub}}}$"
    elif base in _GREEK and not index:
        text = f"${_GREEK[base]}$"
    elif len(base) == 2 and base[0].isalpha() and base[1].isdigit() and not index:
        text = f"${base[0]}_{base[1]}$"
    elif index.isdigit() and base.isalpha() and len(base) == 1:
        text = f"${base}_{{{index}}}$"
    else:
        text = name
    u = gain_unit(name, units) if unit else None
    if u is None:
        return text
    return f"{text} [{u or '–'}]"


# ------------------------------------------------------------------------------------ tuners

# Tuner families: each has its own line style and marker set, so a family reads as a group in
# any figure; within a family every tuner has its own colour and marker. The 18 registered tuners
# (`tunebench tuners`) also have 18 different colours, so no two of them share a colour, and a
# tuner's (colour, line style, marker) is the same in every figure.
FAMILIES = ["ift", "nlopt", "pagmo", "ceres", "other", "outside"]
FAMILY_TITLES = {"ift": "IFT", "nlopt": "NLopt", "pagmo": "pagmo2", "ceres": "Ceres",
                 "other": "BO, SPSA, random", "outside": "outside tuners"}
FAMILY_LINESTYLES = {
    "ift": "-",
    "nlopt": (0, (5, 1.5)),
    "pagmo": (0, (6, 1.5, 1, 1.5)),
    "ceres": (0, (1.2, 1.2)),
    "other": (0, (9, 2.5)),
    "outside": (0, (3, 1, 1, 1, 1, 1)),
}
# Families drawn with open markers (white face): the dashed ones, to tell them from solid lines.
_OPEN_FAMILIES = {"nlopt", "ceres", "outside"}

# Paul Tol's "muted" colours (colour-blind safe as a set), beside Okabe–Ito's.
TOL_MUTED = ["#332288", "#88CCEE", "#44AA99", "#117733", "#999933", "#DDCC77", "#CC6677",
             "#882255", "#AA4499"]

TUNER_STYLES = {
    # IFT: solid
    "ift": ("#000000", "ift", "o"),
    "ift-p1": ("#882255", "ift", "s"),
    "ift-lm": ("#999933", "ift", "D"),
    # NLopt: dashed, open markers
    "nlopt-ln_bobyqa": (OKABE_ITO["orange"], "nlopt", "s"),
    "nlopt-ln_cobyla": (OKABE_ITO["vermillion"], "nlopt", "^"),
    "nlopt-ln_neldermead": (OKABE_ITO["blue"], "nlopt", "v"),
    "nlopt-ln_sbplx": (OKABE_ITO["sky blue"], "nlopt", "<"),
    "nlopt-gn_direct_l": (OKABE_ITO["bluish green"], "nlopt", "o"),
    "nlopt-gn_crs2_lm": (OKABE_ITO["reddish purple"], "nlopt", ">"),
    # pagmo2: dash-dot, filled markers
    "pagmo-cmaes": ("#332288", "pagmo", "X"),
    "pagmo-xnes": ("#117733", "pagmo", "P"),
    "pagmo-sade": ("#AA4499", "pagmo", "d"),
    "pagmo-pso": ("#B35900", "pagmo", "*"),
    # Ceres: dotted, open markers
    "ceres-lm": ("#44AA99", "ceres", "h"),
    "ceres-dogleg": ("#CC6677", "ceres", "p"),
    # the rest: long dashes
    "bo": ("#661100", "other", "o"),
    "spsa": ("#88CCEE", "other", "s"),
    "random": ("#777777", "other", "^"),
}

# Outside tuners (records from `tunebench evaluate`, the Python module...): their own line style;
# (colour, marker) slots from a checksum of the name, the next free slot when another outside
# tuner of the same figure has it (tuner_styles), so each gets a distinct style deterministically.
_OUTSIDE_COLOURS = ["#000000", OKABE_ITO["orange"], OKABE_ITO["sky blue"], OKABE_ITO["bluish green"],
                    OKABE_ITO["blue"], OKABE_ITO["vermillion"], OKABE_ITO["reddish purple"]] + TOL_MUTED
_OUTSIDE_MARKERS = ["o", "s", "^", "v", "D", "<", ">", "p", "h", "8"]
_OUTSIDE_SLOTS = len(_OUTSIDE_COLOURS) * len(_OUTSIDE_MARKERS)


def tuner_family(name):
    """ift, nlopt, pagmo, ceres, other (a registered tuner of none of those) or outside."""
    if name in TUNER_STYLES:
        return TUNER_STYLES[name][1]
    return "outside"


def _outside_slot_style(slot):
    c = slot % len(_OUTSIDE_COLOURS)
    # Markers advance with the colour so neighbouring slots differ in both.
    m = (slot // len(_OUTSIDE_COLOURS) + slot) % len(_OUTSIDE_MARKERS)
    return _OUTSIDE_COLOURS[c], "outside", _OUTSIDE_MARKERS[m]


def _outside_slots(names):
    """{name: slot} for the outside names: each takes the slot of its checksum, or the next free
    one (names in sorted order, so the result depends only on the set)."""
    used, out = set(), {}
    for name in sorted(set(names)):
        slot = zlib.crc32(name.encode()) % _OUTSIDE_SLOTS
        for _ in range(_OUTSIDE_SLOTS):
            if slot not in used:
                break
            slot = (slot + 1) % _OUTSIDE_SLOTS
        used.add(slot)
        out[name] = slot
    return out


def _style_kwargs(colour, family, marker, markers=True):
    ls = FAMILY_LINESTYLES[family]
    style = {"color": colour, "linestyle": ls}
    if markers:
        style.update(marker=marker, markersize=3.5, markeredgewidth=0.8)
        if family in _OPEN_FAMILIES and marker not in "x+|1234":
            style.update(markerfacecolor="white")
        if colour in ("#DDCC77", OKABE_ITO["yellow"], "#88CCEE"):  # pale: a darker edge
            style["markeredgecolor"] = "#555555"
    return style


def tuner_styles(names, markers=True):
    """{name: Axes.plot keyword arguments} for the tuners of one figure: the registered ones keep
    their fixed style, the outside ones get distinct styles (see _outside_slots)."""
    slots = _outside_slots([n for n in names if n not in TUNER_STYLES])
    out = {}
    for name in names:
        triple = TUNER_STYLES[name] if name in TUNER_STYLES else _outside_slot_style(slots[name])
        out[name] = _style_kwargs(*triple, markers=markers)
    return out


def tuner_style(name, markers=True, among=None):
    """Keyword arguments of Axes.plot for a tuner: color, linestyle, marker (and marker edge).
    `among`: the other tuners of the figure, so that outside tuners get distinct styles."""
    names = list(dict.fromkeys(list(among or []) + [name]))
    return tuner_styles(names, markers)[name]


def tuner_colour(name, among=None):
    return tuner_style(name, markers=False, among=among)["color"]


def order_tuners(names):
    """Registered tuners family by family in the fixed order above, then the others
    alphabetically."""
    known = [t for t in TUNER_STYLES if t in set(names)]
    return known + sorted(set(names) - set(known))


def group_by_family(names):
    """[(family, [tuners])] in FAMILIES order, each family's tuners in order_tuners' order."""
    ordered = order_tuners(names)
    return [(f, [t for t in ordered if tuner_family(t) == f]) for f in FAMILIES
            if any(tuner_family(t) == f for t in ordered)]


# Series of the reproduction figures: fixed, like the tuners.
SERIES_STYLES = {
    "i0": {"color": OKABE_ITO["orange"], "linestyle": (0, (5, 2)), "linewidth": 1.0},
    "i8": {"color": OKABE_ITO["blue"], "linestyle": "-", "linewidth": 1.0},
    "i8_nominal_plant": {"color": OKABE_ITO["reddish purple"], "linestyle": (0, (1, 1)),
                         "linewidth": 1.3},
    "arc": {"color": OKABE_ITO["bluish green"], "linestyle": (0, (6, 1.5, 1, 1.5)),
            "linewidth": 1.0},
    "nominal_controller": {"color": OKABE_ITO["vermillion"],
                           "linestyle": (0, (3, 1, 1, 1, 1, 1)), "linewidth": 1.0},
}


# ------------------------------------------------------------------------------------ layout

def subplots(nrows=1, ncols=1, width=DOUBLE_COLUMN, height=None, **kwargs):
    """plt.subplots with constrained layout and a journal width (inches); height defaults to
    2.3 in per row."""
    height = height if height is not None else 2.3 * nrows
    kwargs.setdefault("squeeze", False)
    return plt.subplots(nrows, ncols, figsize=(width, height), layout="constrained", **kwargs)


def panel_grid_with_legend(n, ncols=4, width=DOUBLE_COLUMN, row_height=1.75, legend_height=0.55,
                           sharex=True, sharey=True):
    """n panels in rows of ncols, and a full-width row under them for the legend. Shared axes
    label only the outer panels. Returns the figure, the panel axes and the legend axes."""
    ncols = max(1, min(ncols, n))
    nrows = (n + ncols - 1) // ncols
    fig = plt.figure(figsize=(width, row_height * nrows + legend_height), layout="constrained")
    grid = fig.add_gridspec(nrows + 1, ncols,
                            height_ratios=[row_height] * nrows + [legend_height])
    axes = []
    for i in range(n):
        share = {}
        if axes and sharex:
            share["sharex"] = axes[0]
        if axes and sharey:
            share["sharey"] = axes[0]
        axes.append(fig.add_subplot(grid[i // ncols, i % ncols], **share))
    for i, ax in enumerate(axes):
        # Tick labels only on the outer panels (the last panel of a column counts as bottom).
        bottom = i + ncols >= n
        if sharex and not bottom:
            ax.tick_params(labelbottom=False)
        if sharey and i % ncols:
            ax.tick_params(labelleft=False)
    legend_ax = fig.add_subplot(grid[nrows, :])
    legend_ax.set_axis_off()
    return fig, axes, legend_ax


def bottom_xlabels(axes, ncols, label):
    """The x label on the lowest panel of each column (panel_grid_with_legend's order)."""
    n = len(axes)
    for i, ax in enumerate(axes):
        if i + ncols >= n:
            ax.set_xlabel(label)


def panel_label(ax, letter):
    """(a), (b), … in the top-left corner, outside the data; captions refer to them."""
    ax.set_title(f"({letter})", loc="left", fontweight="bold")


def legend_outside(ax, where="right", ncol=1, below_offset=0.42, **kwargs):
    """The axes' legend beside ("right") or under ("below", below_offset inches under the axes)
    the data; constrained layout makes room for it."""
    handles, labels = kwargs.pop("handles", None), kwargs.pop("labels", None)
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if where == "right":
        return ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                         borderaxespad=0.0, ncol=ncol, **kwargs)
    # A fixed distance under the axes (room for tick labels and the x label), whatever its size.
    below = ax.transAxes + ScaledTranslation(0, -below_offset, ax.figure.dpi_scale_trans)
    return ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                     bbox_transform=below, borderaxespad=0.0, ncol=ncol, **kwargs)


def legend_in(spare_ax, handles, labels, ncol=1, **kwargs):
    """A legend filling an empty axes (e.g. panel_grid_with_legend's legend row)."""
    spare_ax.set_axis_off()
    return spare_ax.legend(handles, labels, loc="center", ncol=ncol, borderaxespad=0.0, **kwargs)


LEGEND_ROW = 0.135  # inches per legend row at legend.fontsize 7


def legend_layout(names, max_columns=6):
    """(columns, rows) of a tuner legend: one column per family when the families fit in
    max_columns, else the names in max_columns columns; a few names in one row."""
    groups = group_by_family(names)
    if len(names) <= 4:
        return max(1, len(names)), 1
    if len(groups) <= max_columns:
        return len(groups), max(len(g) for _, g in groups)
    return max_columns, -(-len(names) // max_columns)


def legend_height(names, max_columns=6):
    """Inches a tuner legend of these names needs under the panels."""
    return 0.12 + LEGEND_ROW * legend_layout(names, max_columns)[1]


def family_legend(spare_ax, handles, labels, max_columns=6, **kwargs):
    """A tuner legend in an empty axes: one column per family (padded with blanks), so the
    legend is as tall as the largest family, never taller than the figure."""
    spare_ax.set_axis_off()
    by_label = dict(zip(labels, handles))
    names = [l for l in labels if l]
    ncol, nrows = legend_layout(names, max_columns)
    groups = group_by_family(names)
    if ncol == len(groups) and len(names) > 4:
        from matplotlib.lines import Line2D

        blank = Line2D([], [], linestyle="none", marker="none")
        h, l = [], []
        for _, members in groups:
            h += [by_label[m] for m in members] + [blank] * (nrows - len(members))
            l += members + [""] * (nrows - len(members))
    else:
        ordered = [n for _, g in groups for n in g]
        h, l = [by_label[n] for n in ordered], ordered
    kwargs.setdefault("handlelength", 2.4)
    kwargs.setdefault("columnspacing", 1.0)
    return spare_ax.legend(h, l, loc="center", ncol=ncol, borderaxespad=0.0, **kwargs)


def unique_handles(axes):
    """Legend handles and labels of several axes, each label once, in the order first seen."""
    seen = {}
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(l, h)
    return list(seen.values()), list(seen.keys())


# ------------------------------------------------------------------------------------ axes

import math  # noqa: E402

import numpy as np  # noqa: E402
from matplotlib import ticker  # noqa: E402


def _number_text(v):
    """A tick value as text: plain for 1e-3 <= |v| < 1e5, else mathtext a×10^k."""
    if v == 0:
        return "0"
    if 1e-3 <= abs(v) < 1e5:
        return f"{v:g}"
    k = math.floor(math.log10(abs(v)) + 1e-9)
    a = v / 10 ** k
    if abs(a - round(a)) < 1e-6 and round(a) == 1:
        return rf"$10^{{{k}}}$"
    return rf"${a:g}\times10^{{{k}}}$"


class FitLogLocator(ticker.Locator):
    """Major ticks of a log axis that fit its length: the densest of 1-2-5, 1-3 or 1 per decade,
    then every 2nd, 3rd, ... decade, whose labels (estimated from the font size) keep a gap. So
    the labels never overprint, whatever the range (a budget of 10 or 10^4) or the panel's size.
    Ranges under two ticks of any candidate get the range's ends' 1-2-5 values."""

    CANDIDATES = [(1, 2, 5), (1, 3), (1,)]

    def __init__(self, gap_em=1.0):
        self.gap_em = gap_em

    def _length_px(self):
        axes = self.axis.axes
        box = axes.get_window_extent()
        return box.height if self.axis.axis_name == "y" else box.width

    def _fits(self, ticks, vmin, vmax):
        if len(ticks) < 2:
            return False
        length = self._length_px()
        if length <= 0:
            return True
        font_px = matplotlib.font_manager.FontProperties(
            size=plt.rcParams[f"{self.axis.axis_name}tick.labelsize"]).get_size_in_points() \
            * self.axis.axes.figure.dpi / 72
        lo, hi = math.log10(vmin), math.log10(vmax)
        pos = [(math.log10(t) - lo) / (hi - lo) * length for t in ticks]
        for a, b, ta, tb in zip(pos, pos[1:], ticks, ticks[1:]):
            if self.axis.axis_name == "y":
                need = font_px * (1.0 + self.gap_em)
            else:
                # half of each label's width, plus the gap
                wa = _label_width_em(ta) * font_px / 2
                wb = _label_width_em(tb) * font_px / 2
                need = wa + wb + self.gap_em * font_px
            if b - a < need:
                return False
        return True

    def tick_values(self, vmin, vmax):
        if vmin > vmax:
            vmin, vmax = vmax, vmin
        if not (vmin > 0 and np.isfinite(vmin) and np.isfinite(vmax)) or vmax <= vmin:
            return ticker.LogLocator().tick_values(max(vmin, 1e-300), max(vmax, 1e-300))
        lo, hi = math.floor(math.log10(vmin)) - 1, math.ceil(math.log10(vmax)) + 1
        eps = 1e-9
        for subs in self.CANDIDATES:
            ticks = [s * 10.0 ** k for k in range(lo, hi + 1) for s in subs]
            ticks = [t for t in ticks if vmin * (1 - eps) <= t <= vmax * (1 + eps)]
            if self._fits(ticks, vmin, vmax):
                return np.array(ticks)
        for step in (2, 3, 4, 5, 10, 20):
            ticks = [10.0 ** k for k in range(lo, hi + 1) if k % step == 0]
            ticks = [t for t in ticks if vmin * (1 - eps) <= t <= vmax * (1 + eps)]
            if self._fits(ticks, vmin, vmax):
                return np.array(ticks)
        # Too short for two labels: one label in the middle of the range.
        mid = 10 ** ((math.log10(vmin) + math.log10(vmax)) / 2)
        k = math.floor(math.log10(mid))
        return np.array([min((1, 2, 5, 10), key=lambda s: abs(math.log10(s * 10.0 ** k / mid)))
                         * 10.0 ** k])

    def __call__(self):
        vmin, vmax = self.axis.get_view_interval()
        return self.tick_values(vmin, vmax)


def _label_width_em(v):
    """Estimated width of a tick label in em (digits are about 0.6 em)."""
    text = _number_text(v)
    if text.startswith("$10^"):
        return 1.2 + 0.45 * len(text[5:-2])
    if text.startswith("$"):
        return 2.6 + 0.45 * len(text)
    return 0.62 * len(text)


class NumberFormatter(ticker.Formatter):
    def __call__(self, x, pos=None):
        return _number_text(x)


def log_axis(ax, axis="x"):
    """A log axis whose major tick labels fit (FitLogLocator, plain numbers where short), with
    unlabelled minor ticks."""
    a = ax.xaxis if axis == "x" else ax.yaxis
    (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
    a.set_major_locator(FitLogLocator())
    a.set_major_formatter(NumberFormatter())
    a.set_minor_locator(ticker.LogLocator(base=10, subs=np.arange(2, 10), numticks=100))
    a.set_minor_formatter(ticker.NullFormatter())


def data_log_limits(values, floor=None, ceiling=None, pad=1.6):
    """(low, high) of a log axis holding the positive finite values, padded by a factor `pad`
    and clipped to [floor, ceiling]; None when there is none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if not len(v):
        return None
    lo, hi = float(v.min()), float(v.max())
    if floor is not None:
        lo = max(lo, floor)
    if ceiling is not None:
        hi = min(hi, ceiling)
    if hi <= lo:
        lo, hi = lo / 3, hi * 3
    lo, hi = lo / pad, hi * pad
    if floor is not None:
        lo = max(lo, floor / pad)
    if ceiling is not None:
        hi = min(hi, ceiling * pad)
    return lo, hi


def tick_labels_overlap(ax, axis="x"):
    """True when two visible tick labels of the drawn axis overlap (for tests and checks)."""
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    a = ax.xaxis if axis == "x" else ax.yaxis
    boxes = [t.get_window_extent(renderer) for t in a.get_ticklabels()
             if t.get_visible() and t.get_text()]
    return any(b1.overlaps(b2) for i, b1 in enumerate(boxes) for b2 in boxes[i + 1:])


# ------------------------------------------------------------------------------------ output

FORMATS = ("pdf", "png", "svg")


def write_atomically(target, write, suffix=""):
    """Calls write(temporary_path) for a temporary file beside target, then renames it over
    target (mode 644): an interrupted run never leaves half a file."""
    fd, tmp = tempfile.mkstemp(suffix=suffix, dir=os.path.dirname(target) or ".")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def save(fig, path, formats=FORMATS):
    """Writes the figure as a vector PDF, a 300 dpi PNG and an SVG (for HTML reports) beside it
    (path's extension, if any, is replaced): each into a temporary file beside the target, then renamed, so an interrupted
    run never leaves half a figure. Closes the figure. Returns the paths written."""
    base, ext = os.path.splitext(path)
    if ext.lower() not in (".png", ".pdf", ".svg"):
        base = path
    written = []
    for fmt in formats:
        # No creation date: the same data gives the same file.
        metadata = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt)
        write_atomically(f"{base}.{fmt}",
                         lambda tmp: fig.savefig(tmp, format=fmt, metadata=metadata), "." + fmt)
        written.append(f"{base}.{fmt}")
    plt.close(fig)
    return written


def workers(jobs):
    """Processes for `jobs` figures: the cores this process may use (TUNEBENCH_FIGURE_WORKERS
    overrides, 1 = draw in this process), at most one per figure."""
    requested = os.environ.get("TUNEBENCH_FIGURE_WORKERS", "")
    if requested:
        try:
            n = int(requested)
        except ValueError:
            sys.exit(f"TUNEBENCH_FIGURE_WORKERS = {requested!r}: expected a whole number >= 1")
        if n < 1:
            sys.exit(f"TUNEBENCH_FIGURE_WORKERS = {requested!r}: expected a whole number >= 1")
    else:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, min(n, jobs))


_JOBS = []  # save_all's jobs, inherited by its forked workers

STAMP = ".figures.json"  # what save_all drew from: lets it reuse figures whose inputs are unchanged
_STAMP_VERSION = 1


def _save_job(i):
    job = _JOBS[i]
    return save(job[1](), job[0])


def _warm_up():
    """Loads the fonts and mathtext parser once, so the forked workers inherit them rather than
    each loading its own."""
    import io

    fig = plt.figure(figsize=(1, 1))
    fig.text(0.1, 0.5, r"$k_P\ \theta_1+\theta_2\ \tau_1$ [N·m] 0.1", fontsize=7)
    for fmt in FORMATS:
        fig.savefig(io.BytesIO(), format=fmt)
    plt.close(fig)


def _sha256(paths, extra=b""):
    import hashlib

    h = hashlib.sha256(extra)
    for path in paths:
        h.update(os.path.basename(path).encode() + b"\0")
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        h.update(b"\0")
    return h.hexdigest()


def _fingerprint(job):
    """What a figure is drawn from: its input files, the drawing scripts of this folder (a
    restyle redraws) and matplotlib's version."""
    here = os.path.dirname(os.path.abspath(__file__))
    # The drawing scripts only (plotting.py, plot_*.py): not report.py or other tools beside them.
    scripts = sorted(os.path.join(here, f) for f in os.listdir(here)
                     if f.endswith(".py") and (f == "plotting.py" or f.startswith("plot_")))
    base = os.path.basename(job[0]).encode()
    return _sha256(list(scripts) + list(job[2]), base + b"\0" + matplotlib.__version__.encode())


def _read_stamp(path):
    """The stamp's figures entries, or {} (with a note naming the file) when it cannot be used."""
    import json

    if not os.path.lexists(path):
        return {}
    try:
        if not os.path.isfile(path) or os.path.islink(path):
            raise ValueError("not a regular file")
        with open(path, encoding="utf-8") as f:
            stamp = json.load(f)
        if not isinstance(stamp, dict) or stamp.get("version") != _STAMP_VERSION:
            raise ValueError(f"expected an object with version {_STAMP_VERSION}")
        figures = stamp.get("figures")
        if not isinstance(figures, dict) or not all(
                isinstance(e, dict) and isinstance(e.get("fingerprint"), str)
                and isinstance(e.get("files"), dict)
                and all(isinstance(k, str) and isinstance(v, str) for k, v in e["files"].items())
                and isinstance(e.get("caption", ""), str)
                for e in figures.values()):
            raise ValueError("expected figures: {name: {fingerprint, files[, caption]}}")
        return figures
    except (OSError, ValueError, UnicodeDecodeError) as e:
        print(f"plotting: ignoring {path} ({e}); drawing every figure", file=sys.stderr)
        return {}


def _unchanged(job, entry, fingerprint):
    """The figure's files are those drawn last time from the same inputs and scripts."""
    if entry is None or entry["fingerprint"] != fingerprint:
        return False
    base = os.path.basename(job[0])
    folder = os.path.dirname(job[0]) or "."
    for fmt in FORMATS:
        name = f"{base}.{fmt}"
        path = os.path.join(folder, name)
        if name not in entry["files"] or not os.path.isfile(path) or os.path.islink(path):
            return False
        if _sha256([path]) != entry["files"][name]:
            return False
    return True


def _write_json(path, value):
    import json

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(value, f, indent=1, sort_keys=True)

    write_atomically(path, write, ".json")


def _write_stamp(path, figures):
    _write_json(path, {"version": _STAMP_VERSION, "figures": figures})


# The figure cache (TUNEBENCH_FIGURE_CACHE, set by `tunebench reproduce` to <truth-dir>/figures):
# <cache>/<fingerprint>/ holds a figure's files and files.json ({version: 2, fingerprint, figure,
# files: {name: sha256}}), so a new output folder drawn from the same inputs copies them; every
# value is verified before a file is copied (_from_cache). At most CACHE_ENTRIES entries; the oldest go.
CACHE_ENV = "TUNEBENCH_FIGURE_CACHE"
CACHE_ENTRIES = 64


def _copy_file(source, target):
    """Copies source to target through a temporary file beside it (never half a file)."""
    import shutil

    write_atomically(target, lambda tmp: shutil.copyfile(source, tmp), ".part")


# Size limits of what the cache is trusted to hold (checked before a byte is read).
CACHE_INDEX_LIMIT = 64 << 10
CACHE_FILE_LIMIT = {"png": 64 << 20, "pdf": 64 << 20, "svg": 32 << 20}
_CACHE_INDEX_VERSION = 2
PNG_MAX_SIDE = 30000  # pixels: 100 in at 300 dpi


def _read_limited(path, limit):
    """The bytes of a regular file (not a link: O_NOFOLLOW) of at most `limit` bytes, checked
    on the open file before it is read; ValueError otherwise."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    try:
        import stat

        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{os.path.basename(path)} is not a regular file")
        if st.st_size > limit:
            raise ValueError(f"{os.path.basename(path)} is {st.st_size} bytes, over the limit of "
                             f"{limit}")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise ValueError(f"{os.path.basename(path)} grew over the limit of {limit} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)


def check_format(fmt, data):
    """Raises ValueError unless `data` is a genuine file of the format: a PNG signature with an
    IHDR chunk of sane dimensions and an IEND chunk; a PDF header and %%EOF at its end; an SVG
    that parses as XML (no entity declarations) with an <svg> root."""
    import struct

    if fmt == "png":
        if data[:8] != b"\x89PNG\r\n\x1a\n":
            raise ValueError("no PNG signature")
        if len(data) < 33 or data[12:16] != b"IHDR" or struct.unpack(">I", data[8:12])[0] != 13:
            raise ValueError("no IHDR chunk first")
        width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
        if not (1 <= width <= PNG_MAX_SIDE and 1 <= height <= PNG_MAX_SIDE):
            raise ValueError(f"PNG dimensions {width} × {height} out of range")
        if depth not in (1, 2, 4, 8, 16) or colour not in (0, 2, 3, 4, 6):
            raise ValueError("PNG IHDR with an invalid bit depth or colour type")
        if zlib.crc32(data[12:29]) != struct.unpack(">I", data[29:33])[0]:
            raise ValueError("PNG IHDR checksum wrong")
        if data[-12:-8] != b"\0\0\0\0" or data[-8:-4] != b"IEND":
            raise ValueError("PNG without IEND at its end")
    elif fmt == "pdf":
        if not data.startswith(b"%PDF-1.") and not data.startswith(b"%PDF-2."):
            raise ValueError("no PDF header")
        if b"%%EOF" not in data[-1024:]:
            raise ValueError("no %%EOF at the end of the PDF")
    elif fmt == "svg":
        import xml.etree.ElementTree as ET

        if b"<!ENTITY" in data or b"<!entity" in data:
            raise ValueError("SVG with entity declarations")
        if b"<svg" not in data:
            raise ValueError("no <svg> element")
        try:
            root = ET.fromstring(data)
        except ET.ParseError as e:
            raise ValueError(f"SVG does not parse as XML ({e})") from None
        if root.tag not in ("svg", "{http://www.w3.org/2000/svg}svg"):
            raise ValueError(f"SVG root is <{root.tag}>, not <svg>")
    else:
        raise ValueError(f"unknown format {fmt}")


def _from_cache(cache, job, fingerprint):
    """Copies the figure's files from cache/<fingerprint>/ when its files.json names this
    fingerprint and figure and lists every format, and each file is a regular file (no link),
    within its size limit, matches its recorded checksum and is a genuine file of its format
    (check_format); True if it did. A damaged or forged entry is named on stderr and ignored
    (the figure is then drawn and the entry rewritten)."""
    import hashlib
    import json

    entry = os.path.join(cache, fingerprint)
    if not os.path.lexists(entry):
        return False
    base = os.path.basename(job[0])
    folder = os.path.dirname(job[0]) or "."
    try:
        if os.path.islink(entry) or not os.path.isdir(entry):
            raise ValueError("not a folder")
        index = json.loads(_read_limited(os.path.join(entry, "files.json"),
                                         CACHE_INDEX_LIMIT).decode("utf-8"))
        names = [f"{base}.{fmt}" for fmt in FORMATS]
        if not isinstance(index, dict) or index.get("version") != _CACHE_INDEX_VERSION:
            raise ValueError(f"files.json is not version {_CACHE_INDEX_VERSION}")
        if index.get("fingerprint") != fingerprint:
            raise ValueError("files.json names another fingerprint")
        if index.get("figure") != base:
            raise ValueError(f"files.json names another figure than {base}")
        files = index.get("files")
        if not isinstance(files, dict) or sorted(files) != sorted(names) or not all(
                isinstance(v, str) for v in files.values()):
            raise ValueError(f"expected files.json to list {', '.join(names)}")
        contents = {}
        for fmt, name in zip(FORMATS, names):
            path = os.path.join(entry, name)
            if os.path.islink(path):
                raise ValueError(f"{name} is a symbolic link")
            data = _read_limited(path, CACHE_FILE_LIMIT[fmt])
            if hashlib.sha256(os.path.basename(path).encode() + b"\0" + data + b"\0").hexdigest() \
                    != files[name]:
                raise ValueError(f"{name} does not match its checksum")
            try:
                check_format(fmt, data)
            except ValueError as e:
                raise ValueError(f"{name} is not a genuine {fmt.upper()} file: {e}") from None
            contents[name] = data
        for name, data in contents.items():  # the bytes verified, not the file again
            def write(tmp, data=data):
                with open(tmp, "wb") as f:
                    f.write(data)

            write_atomically(os.path.join(folder, name), write, ".part")
        os.utime(entry)  # recently used: kept longest
        return True
    except (OSError, ValueError, UnicodeDecodeError) as e:
        print(f"plotting: ignoring the cached figure {entry} ({e}); drawing it", file=sys.stderr)
        return False


def _to_cache(cache, job, fingerprint, checksums):
    """Stores the figure's files as cache/<fingerprint>/ (built in a temporary folder, then
    renamed into place), then drops the oldest entries beyond CACHE_ENTRIES. A failure only
    costs a redraw later."""
    import shutil

    try:
        os.makedirs(cache, exist_ok=True)
        entry = os.path.join(cache, fingerprint)
        if os.path.lexists(entry):
            shutil.rmtree(entry) if os.path.isdir(entry) and not os.path.islink(entry) else os.remove(entry)
        tmp = tempfile.mkdtemp(dir=cache, prefix=".part-")
        try:
            folder = os.path.dirname(job[0]) or "."
            for name in checksums:
                _copy_file(os.path.join(folder, name), os.path.join(tmp, name))
            _write_json(os.path.join(tmp, "files.json"),
                        {"version": _CACHE_INDEX_VERSION, "fingerprint": fingerprint,
                         "figure": os.path.basename(job[0]), "files": checksums})
            os.rename(tmp, entry)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        entries = [os.path.join(cache, e) for e in os.listdir(cache)
                   if len(e) == 64 and all(c in "0123456789abcdef" for c in e)]
        entries = [e for e in entries if os.path.isdir(e) and not os.path.islink(e)]
        entries.sort(key=os.path.getmtime, reverse=True)
        for old in entries[CACHE_ENTRIES:]:
            shutil.rmtree(old, ignore_errors=True)
        # Entries a killed process left half-built (older than an hour: not another's in progress).
        for e in os.listdir(cache):
            path = os.path.join(cache, e)
            if (e.startswith(".part-") and os.path.isdir(path) and not os.path.islink(path)
                    and time.time() - os.path.getmtime(path) > 3600):
                shutil.rmtree(path, ignore_errors=True)
    except OSError as e:
        print(f"plotting: cannot store {job[0]} in the figure cache {cache} ({e})", file=sys.stderr)


def save_all(jobs, processes=None, prepare=None):
    """Draws and saves each job of `jobs` — (path, make_figure), (path, make_figure, inputs) or
    (path, make_figure, inputs, caption): make_figure() returns a figure, which save() writes.

    STAMP (.figures.json) in each folder records every figure: {"version": 1, "figures": {name:
    {"fingerprint": sha256 of its inputs and scripts ("" for a job without inputs), "files":
    {file name: sha256}, "caption": text}}} ("caption" only when the job gave one), so a report
    can inline <name>.svg with its caption.

    A job that names its input files is skipped when its figure files are the ones drawn last
    time from the same inputs, the same scripts and the same matplotlib (recorded in STAMP beside
    them; TUNEBENCH_REDRAW=1 redraws anyway), or copied from the figure cache (CACHE_ENV) when
    that holds them. `prepare()`, when given, runs once before the first
    figure that is drawn (loading the tables, say). The figures are drawn on `processes` worker
    processes (default: workers(number to draw)), forked so they share what prepare loaded; each
    draws whole figures, so the files are those of drawing them one by one. Returns the paths
    written."""
    global _JOBS
    jobs = [(job[0], job[1], tuple(job[2]) if len(job) > 2 else (), job[3] if len(job) > 3 else None)
            for job in jobs]
    redraw = os.environ.get("TUNEBENCH_REDRAW", "") not in ("", "0")
    by_folder = {}
    for job in jobs:
        by_folder.setdefault(os.path.dirname(job[0]) or ".", []).append(job)
    stamps = {folder: ({} if redraw else _read_stamp(os.path.join(folder, STAMP)))
              for folder in by_folder}
    fingerprints = {job[0]: _fingerprint(job) for job in jobs if job[2]}
    todo = [job for job in jobs
            if not job[2] or not _unchanged(job, stamps[os.path.dirname(job[0]) or "."].get(
                os.path.basename(job[0])), fingerprints[job[0]])]
    kept = len(jobs) - len(todo)
    cache = "" if redraw else os.environ.get(CACHE_ENV, "")
    copied = [job for job in todo if job[2] and cache and _from_cache(cache, job, fingerprints[job[0]])]
    todo = [job for job in todo if job not in copied]
    n = processes or workers(len(todo))
    if not todo and (kept or copied):
        print(f"  figures: all {kept + len(copied)} unchanged since drawn"
              + (f" ({len(copied)} from the cache {cache})" if copied else "")
              + " (same inputs and scripts; TUNEBENCH_REDRAW=1 redraws)", flush=True)
    elif len(todo) > 1 or kept or copied:
        print(f"  figures: drawing {len(todo)} on {min(n, len(todo))} "
              f"process{'es' if min(n, len(todo)) > 1 else ''}"
              + (f", {kept} unchanged" if kept else "")
              + (f", {len(copied)} from the cache" if copied else ""), flush=True)
    written = []
    if todo:
        if prepare is not None:
            prepare()
        if n <= 1 or len(todo) <= 1:
            written = [p for job in todo for p in save(job[1](), job[0])]
        else:
            import multiprocessing  # only here: a notebook never forks

            _warm_up()
            _JOBS = todo
            try:
                with multiprocessing.get_context("fork").Pool(n) as pool:
                    written = [p for paths in pool.map(_save_job, range(len(todo)), chunksize=1)
                               for p in paths]
            finally:
                _JOBS = []
    for folder, folder_jobs in by_folder.items():
        figures = dict(stamps[folder])
        changed = False
        for job in folder_jobs:
            base = os.path.basename(job[0])
            if job in todo or job in copied or base not in figures:
                entry = {"fingerprint": fingerprints.get(job[0], ""),
                         "files": {f"{base}.{fmt}": _sha256([f"{job[0]}.{fmt}"])
                                   for fmt in FORMATS}}
                if cache and job[2] and job in todo:
                    _to_cache(cache, job, fingerprints[job[0]], entry["files"])
                changed = True
            else:
                entry = dict(figures[base])
            if job[3] is not None and entry.get("caption") != job[3]:
                changed = True
            if job[3] is not None:
                entry["caption"] = job[3]
            figures[base] = entry
        if not changed:
            continue
        try:
            _write_stamp(os.path.join(folder, STAMP), figures)
        except OSError as e:  # the figures stand; they are only drawn again next time
            print(f"plotting: cannot record {os.path.join(folder, STAMP)} ({e}); the figures "
                  f"will be drawn again next time", file=sys.stderr)
    return written


def save_with_caption(fig, path, caption):
    """save() for a figure drawn outside save_all (the sweep studies): also records it with its
    caption in its folder's STAMP (fingerprint "": never reused, always drawn)."""
    written = save(fig, path)
    base = os.path.splitext(written[0])[0]
    folder = os.path.dirname(base) or "."
    stamp = os.path.join(folder, STAMP)
    figures = _read_stamp(stamp) if os.path.lexists(stamp) else {}
    name = os.path.basename(base)
    figures[name] = {"fingerprint": "", "caption": caption,
                     "files": {f"{name}.{fmt}": _sha256([f"{base}.{fmt}"]) for fmt in FORMATS}}
    try:
        _write_stamp(stamp, figures)
    except OSError as e:
        print(f"plotting: cannot record {stamp} ({e})", file=sys.stderr)
    return written


def _style_sheet(path):
    """A swatch of every tuner's style, family by family, and of four outside tuners (to check
    them by eye)."""
    names = order_tuners(TUNER_STYLES) + ["scipy-nelder-mead", "scipy-direct", "optuna-tpe", "mine"]
    styles = tuner_styles(names)
    fig, axes = subplots(1, 1, width=SINGLE_COLUMN, height=0.16 * len(names) + 0.3)
    ax = axes[0, 0]
    for i, name in enumerate(names):
        ax.plot([0, 1, 2, 3], [-i] * 4, label=name, **styles[name])
        ax.text(3.2, -i, f"{name} ({tuner_family(name)})", va="center", fontsize=7)
    ax.set_xlim(-0.2, 6.5)
    ax.set_axis_off()
    save(fig, path)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    _style_sheet(sys.argv[1])
