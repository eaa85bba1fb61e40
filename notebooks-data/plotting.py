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
    "svg.fonttype": "none",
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
    "kp": r"$k_P$",
    "kd": r"$k_D$",
    "J": r"$J(\rho)$",
    "iteration": r"iteration $i$",
    "t": r"$t$ [s]",
    "constraint": r"$\theta_1+\theta_2$ [rad]",
    "tau1": r"$\tau_1$ [N·m]",
    "tau2": r"$\tau_2$ [N·m]",
    "experiments": "experiments",
    "lambda": r"$\lambda$",
}

_GREEK = {"kappa": r"\kappa", "epsilon": r"\varepsilon", "lambda": r"\lambda", "rho": r"\rho"}


def gain_label(name):
    """Mathtext for a gain name: kp → $k_P$, kd_2 → $k_{D,2}$, kappa → $\\kappa$, k1 → $k_1$,
    p_3 → $p_3$; any other name is returned as it is."""
    base, _, index = name.partition("_")
    if base in ("kp", "kd"):
        sub = base[1].upper() + ("," + index if index else "")
        return rf"$k_{{{sub}}}$"
    if base in _GREEK and not index:
        return f"${_GREEK[base]}$"
    if len(base) == 2 and base[0].isalpha() and base[1].isdigit() and not index:
        return f"${base[0]}_{base[1]}$"
    if index.isdigit() and base.isalpha() and len(base) == 1:
        return f"${base}_{{{index}}}$"
    return name


# ------------------------------------------------------------------------------------ tuners

# Every registered tuner (`tunebench tuners`) with a fixed (colour, line style, marker). The first
# eight are solid with filled markers, the next eight dashed with open markers; colours repeat
# only across the two groups, so no two tuners share a (colour, style) pair. The default suite's
# eleven tuners come first. ceres-lm and ceres-dogleg differ in colour, style and marker.
_SOLID, _DASHED = "-", (0, (5, 2))
TUNER_STYLES = {
    "ift": ("black", _SOLID, "o"),
    "nlopt-ln_bobyqa": ("orange", _SOLID, "s"),
    "nlopt-gn_direct_l": ("sky blue", _SOLID, "^"),
    "random": ("bluish green", _SOLID, "v"),
    "ceres-lm": ("blue", _SOLID, "D"),
    "nlopt-gn_crs2_lm": ("vermillion", _SOLID, "P"),
    "spsa": ("reddish purple", _SOLID, "X"),
    "nlopt-ln_sbplx": ("yellow", _SOLID, "*"),
    "nlopt-ln_neldermead": ("black", _DASHED, "<"),
    "nlopt-ln_cobyla": ("orange", _DASHED, ">"),
    "bo": ("sky blue", _DASHED, "p"),
    "pagmo-cmaes": ("bluish green", _DASHED, "h"),
    "pagmo-xnes": ("blue", _DASHED, "s"),
    "ceres-dogleg": ("vermillion", _DASHED, "d"),
    "pagmo-sade": ("reddish purple", _DASHED, "^"),
    "pagmo-pso": ("yellow", _DASHED, "x"),
}
_OTHER_MARKERS = ["1", "2", "3", "4", "+", "|"]


def tuner_style(name, markers=True):
    """Keyword arguments of Axes.plot for a tuner: color, linestyle, marker (and marker edge).
    A name not registered above gets a dotted line, its colour and marker from a checksum of the
    name, so it keeps them from figure to figure."""
    if name in TUNER_STYLES:
        colour, ls, marker = TUNER_STYLES[name]
        colour = OKABE_ITO[colour]
    else:
        h = zlib.crc32(name.encode())
        colour, ls, marker = PALETTE[h % 8], ":", _OTHER_MARKERS[(h // 8) % len(_OTHER_MARKERS)]
    style = {"color": colour, "linestyle": ls}
    if markers:
        style.update(marker=marker, markersize=3.5, markeredgewidth=0.8)
        if ls == _DASHED and marker not in "x+|1234":
            style.update(markerfacecolor="white")  # open markers for the dashed group
        if colour == OKABE_ITO["yellow"]:  # a dark edge keeps yellow markers visible on white
            style["markeredgecolor"] = "#7F7400"
    return style


def tuner_colour(name):
    return tuner_style(name, markers=False)["color"]


def order_tuners(names):
    """Registered tuners in the fixed order above, then the others alphabetically."""
    known = [t for t in TUNER_STYLES if t in set(names)]
    return known + sorted(set(names) - set(known))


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


def unique_handles(axes):
    """Legend handles and labels of several axes, each label once, in the order first seen."""
    seen = {}
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(l, h)
    return list(seen.values()), list(seen.keys())


# ------------------------------------------------------------------------------------ output

FORMATS = ("pdf", "png")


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
    """Writes the figure as a vector PDF and a 300 dpi PNG beside it (path's extension, if any,
    is replaced): each into a temporary file beside the target, then renamed, so an interrupted
    run never leaves half a figure. Closes the figure. Returns the paths written."""
    base, ext = os.path.splitext(path)
    if ext.lower() not in (".png", ".pdf", ".svg"):
        base = path
    written = []
    for fmt in formats:
        # No creation date: the same data gives the same file.
        metadata = {"CreationDate": None} if fmt == "pdf" else None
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
    """What a figure is drawn from: its input files, every script of this folder (a restyle
    redraws) and matplotlib's version."""
    here = os.path.dirname(os.path.abspath(__file__))
    scripts = sorted(os.path.join(here, f) for f in os.listdir(here) if f.endswith(".py"))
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
                for e in figures.values()):
            raise ValueError("expected figures: {name: {fingerprint, files}}")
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
# <cache>/<fingerprint>/ holds a figure's files and files.json ({name: sha256}), so a new output
# folder drawn from the same inputs copies them. At most CACHE_ENTRIES entries; the oldest go.
CACHE_ENV = "TUNEBENCH_FIGURE_CACHE"
CACHE_ENTRIES = 64


def _copy_file(source, target):
    """Copies source to target through a temporary file beside it (never half a file)."""
    import shutil

    write_atomically(target, lambda tmp: shutil.copyfile(source, tmp), ".part")


def _from_cache(cache, job, fingerprint):
    """Copies the figure's files from cache/<fingerprint>/ when every one is there, a regular
    file and matches its recorded checksum; True if it did. A damaged entry is named and
    ignored (the figure is then drawn and the entry rewritten)."""
    import json

    entry = os.path.join(cache, fingerprint)
    if not os.path.isdir(entry) or os.path.islink(entry):
        return False
    base = os.path.basename(job[0])
    folder = os.path.dirname(job[0]) or "."
    try:
        with open(os.path.join(entry, "files.json"), encoding="utf-8") as f:
            files = json.load(f)
        names = [f"{base}.{fmt}" for fmt in FORMATS]
        if not isinstance(files, dict) or sorted(files) != sorted(names):
            raise ValueError(f"expected files.json to list {', '.join(names)}")
        for name in names:
            path = os.path.join(entry, name)
            if not os.path.isfile(path) or os.path.islink(path) or _sha256([path]) != files[name]:
                raise ValueError(f"{name} is missing or does not match its checksum")
        for name in names:
            _copy_file(os.path.join(entry, name), os.path.join(folder, name))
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
            _write_json(os.path.join(tmp, "files.json"), checksums)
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
    """Draws and saves each job of `jobs` — (path, make_figure) or (path, make_figure, inputs):
    make_figure() returns a figure, which save() writes.

    A job that names its input files is skipped when its figure files are the ones drawn last
    time from the same inputs, the same scripts and the same matplotlib (recorded in STAMP beside
    them; TUNEBENCH_REDRAW=1 redraws anyway), or copied from the figure cache (CACHE_ENV) when
    that holds them. `prepare()`, when given, runs once before the first
    figure that is drawn (loading the tables, say). The figures are drawn on `processes` worker
    processes (default: workers(number to draw)), forked so they share what prepare loaded; each
    draws whole figures, so the files are those of drawing them one by one. Returns the paths
    written."""
    global _JOBS
    jobs = [tuple(job) + ((),) * (3 - len(job)) for job in jobs]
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
        stamped = [job for job in folder_jobs if job[2]]
        if not stamped or not any(job in todo or job in copied for job in stamped):
            continue
        figures = dict(stamps[folder])
        for job in stamped:
            base = os.path.basename(job[0])
            figures[base] = {"fingerprint": fingerprints[job[0]],
                             "files": {f"{base}.{fmt}": _sha256([f"{job[0]}.{fmt}"])
                                       for fmt in FORMATS}}
            if cache and job in todo:
                _to_cache(cache, job, fingerprints[job[0]], figures[base]["files"])
        try:
            _write_stamp(os.path.join(folder, STAMP), figures)
        except OSError as e:  # the figures stand; they are only drawn again next time
            print(f"plotting: cannot record {os.path.join(folder, STAMP)} ({e}); the figures "
                  f"will be drawn again next time", file=sys.stderr)
    return written


def _style_sheet(path):
    """A swatch of every tuner's style (to check them by eye)."""
    fig, axes = subplots(1, 1, width=SINGLE_COLUMN, height=3.2)
    ax = axes[0, 0]
    for i, name in enumerate(TUNER_STYLES):
        ax.plot([0, 1, 2, 3], [-i] * 4, label=name, **tuner_style(name))
        ax.text(3.2, -i, name, va="center", fontsize=7)
    ax.set_xlim(-0.2, 5.5)
    ax.set_axis_off()
    save(fig, path)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    _style_sheet(sys.argv[1])
