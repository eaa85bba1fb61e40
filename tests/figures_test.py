#!/usr/bin/python3
"""plotting.save_all (notebooks-data/plotting.py): figures drawn on several processes are the
bytes of drawing them one by one; a figure is reused only while its inputs, the scripts and its
own files are unchanged; a damaged stamp is named and ignored; the figure cache gives a new
folder the same bytes and redraws a damaged entry.

    /usr/bin/python3 tests/figures_test.py     (ctest `figures`; exit 77 without matplotlib)
"""
import io
import os
import sys
import tempfile
import unittest
import zlib
from contextlib import redirect_stderr, redirect_stdout

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "notebooks-data"))
try:
    import plotting
except ImportError as e:  # no python3-matplotlib
    print(f"SKIPPED: {e}")
    sys.exit(77)

NF = len(plotting.FORMATS)


def names(base):
    return sorted(f"{base}.{fmt}" for fmt in plotting.FORMATS)


def line_figure(path):
    """A figure drawn from the numbers in a text file."""
    with open(path) as f:
        values = [float(v) for v in f.read().split()]
    fig, axes = plotting.subplots(1, 1)
    axes[0, 0].plot(values, label=r"$k_P$")
    plotting.legend_outside(axes[0, 0])
    return fig


class SaveAllTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.folder = self.dir.name
        self.inputs = []
        for i in range(3):
            path = os.path.join(self.folder, f"in{i}.txt")
            with open(path, "w") as f:
                f.write(" ".join(str((k * (i + 2)) % 7) for k in range(20)))
            self.inputs.append(path)

    def tearDown(self):
        self.dir.cleanup()

    def jobs(self, folder=None):
        folder = folder or self.folder
        return [(os.path.join(folder, f"fig{i}"), lambda p=p: line_figure(p), [p])
                for i, p in enumerate(self.inputs)]

    def run_quietly(self, jobs, **kw):
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            written = plotting.save_all(jobs, **kw)
        return written, out.getvalue(), err.getvalue()

    def read(self, name, folder=None):
        with open(os.path.join(folder or self.folder, name), "rb") as f:
            return f.read()

    def test_parallel_files_are_the_serial_ones(self):
        serial = os.path.join(self.folder, "serial")
        os.mkdir(serial)
        self.run_quietly(self.jobs(serial), processes=1)
        written, _, _ = self.run_quietly(self.jobs(), processes=2)
        self.assertEqual(len(written), 3 * NF)
        for i in range(3):
            for fmt in plotting.FORMATS:
                self.assertEqual(self.read(f"fig{i}.{fmt}"), self.read(f"fig{i}.{fmt}", serial))

    def test_unchanged_figures_are_reused_and_changed_ones_redrawn(self):
        self.assertEqual(len(self.run_quietly(self.jobs())[0]), 3 * NF)
        written, out, _ = self.run_quietly(self.jobs())
        self.assertEqual(written, [])
        self.assertIn("3 unchanged", out)
        # An input changes: only its figure is drawn again.
        with open(self.inputs[1], "a") as f:
            f.write(" 9")
        written, _, _ = self.run_quietly(self.jobs())
        self.assertEqual(sorted(os.path.basename(p) for p in written), names("fig1"))
        # A figure file removed or altered: drawn again.
        os.remove(os.path.join(self.folder, "fig0.png"))
        with open(os.path.join(self.folder, "fig2.pdf"), "ab") as f:
            f.write(b"edited")
        written, _, _ = self.run_quietly(self.jobs())
        self.assertEqual(sorted(os.path.basename(p) for p in written),
                         names("fig0") + names("fig2"))
        # TUNEBENCH_REDRAW=1 draws everything.
        os.environ["TUNEBENCH_REDRAW"] = "1"
        try:
            self.assertEqual(len(self.run_quietly(self.jobs())[0]), 3 * NF)
        finally:
            del os.environ["TUNEBENCH_REDRAW"]

    def test_a_damaged_stamp_is_named_and_ignored(self):
        self.run_quietly(self.jobs())
        stamp = os.path.join(self.folder, plotting.STAMP)
        for damage in ["{not json", '{"version": 99, "figures": {}}',
                       '{"version": 1, "figures": {"fig0": {"fingerprint": 3}}}', "\xff"]:
            with open(stamp, "w", encoding="latin-1") as f:
                f.write(damage)
            written, _, err = self.run_quietly(self.jobs())
            self.assertEqual(len(written), 3 * NF, damage)
            self.assertIn(stamp, err)
            self.assertIn("drawing every figure", err)
        # A folder where the stamp should be: named, ignored, figures still drawn.
        os.remove(stamp)
        os.mkdir(stamp)
        written, _, err = self.run_quietly(self.jobs()[:1], processes=1)
        self.assertEqual(len(written), NF)
        self.assertIn("not a regular file", err)
        self.assertIn("cannot record", err)

    def test_a_new_folder_copies_cached_figures_and_a_damaged_entry_is_redrawn(self):
        cache = os.path.join(self.folder, "cache")
        os.environ[plotting.CACHE_ENV] = cache
        try:
            first = os.path.join(self.folder, "first")
            os.mkdir(first)
            self.assertEqual(len(self.run_quietly(self.jobs(first))[0]), 3 * NF)
            entries = sorted(os.listdir(cache))
            self.assertEqual(len(entries), 3)
            # A new folder, the same inputs: every figure copied, byte for byte.
            second = os.path.join(self.folder, "second")
            os.mkdir(second)
            written, out, _ = self.run_quietly(self.jobs(second))
            self.assertEqual(written, [])
            self.assertIn("3 from the cache", out)
            for i in range(3):
                for fmt in plotting.FORMATS:
                    self.assertEqual(self.read(f"fig{i}.{fmt}", first),
                                     self.read(f"fig{i}.{fmt}", second))
            # ... and the copies are stamped: a rerun keeps them without the cache.
            del os.environ[plotting.CACHE_ENV]
            written, out, _ = self.run_quietly(self.jobs(second))
            self.assertEqual(written, [])
            os.environ[plotting.CACHE_ENV] = cache
            # A cached file altered: the entry is named, the figure drawn and the entry rewritten.
            damaged = os.path.join(cache, entries[0])
            png = [f for f in os.listdir(damaged) if f.endswith(".png")][0]
            with open(os.path.join(damaged, png), "ab") as f:
                f.write(b"edited")
            third = os.path.join(self.folder, "third")
            os.mkdir(third)
            written, _, err = self.run_quietly(self.jobs(third))
            self.assertEqual(len(written), NF)
            self.assertIn(damaged, err)
            self.assertIn("does not match its checksum", err)
            fourth = os.path.join(self.folder, "fourth")
            os.mkdir(fourth)
            self.assertEqual(self.run_quietly(self.jobs(fourth))[0], [])
            # A half-built entry a killed process left goes once it is an hour old.
            stale, fresh = os.path.join(cache, ".part-stale"), os.path.join(cache, ".part-fresh")
            for path in (stale, fresh):
                os.mkdir(path)
                with open(os.path.join(path, "fig0.png"), "wb") as f:
                    f.write(b"half")
            os.utime(stale, (0, 0))
            # At most CACHE_ENTRIES entries: the least recently used go.
            limit = plotting.CACHE_ENTRIES
            plotting.CACHE_ENTRIES = 2
            try:
                with open(self.inputs[0], "a") as f:
                    f.write(" 5")
                self.assertEqual(len(self.run_quietly(self.jobs(fourth))[0]), NF)
                self.assertEqual(sorted(e for e in os.listdir(cache) if not e.startswith(".")),
                                 sorted(e for e in os.listdir(cache) if len(e) == 64))
                self.assertEqual(len([e for e in os.listdir(cache) if len(e) == 64]), 2)
                self.assertFalse(os.path.exists(stale))
                self.assertTrue(os.path.exists(fresh))
            finally:
                plotting.CACHE_ENTRIES = limit
        finally:
            os.environ.pop(plotting.CACHE_ENV, None)

    def test_jobs_without_inputs_are_always_drawn(self):
        jobs = [(path, make) for path, make, _ in self.jobs()]
        self.assertEqual(len(self.run_quietly(jobs)[0]), 3 * NF)
        self.assertEqual(len(self.run_quietly(jobs)[0]), 3 * NF)


class CacheVerificationTest(unittest.TestCase):
    """A cache entry is trusted only when its files.json names its fingerprint and figure and
    each file is a genuine, size-limited regular file of its format; otherwise it is named on
    stderr and the figure redrawn."""

    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.root = self.dir.name
        self.cache = os.path.join(self.root, "cache")
        self.input = os.path.join(self.root, "in.txt")
        with open(self.input, "w") as f:
            f.write("1 3 2 5 4")
        os.environ[plotting.CACHE_ENV] = self.cache
        self.draw(os.path.join(self.root, "first"))
        (self.fingerprint,) = [e for e in os.listdir(self.cache) if len(e) == 64]
        self.entry = os.path.join(self.cache, self.fingerprint)

    def tearDown(self):
        os.environ.pop(plotting.CACHE_ENV, None)
        self.dir.cleanup()

    def draw(self, folder):
        os.makedirs(folder, exist_ok=True)
        job = (os.path.join(folder, "fig"), lambda: line_figure(self.input), [self.input])
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            written = plotting.save_all([job], processes=1)
        return written, err.getvalue()

    def index(self):
        import json

        with open(os.path.join(self.entry, "files.json")) as f:
            return json.load(f)

    def write_index(self, value):
        import json

        with open(os.path.join(self.entry, "files.json"), "w") as f:
            json.dump(value, f)

    def forge(self, name, data):
        """Replaces a cached file by `data` and records its checksum: checksum-consistent."""
        path = os.path.join(self.entry, name)
        os.remove(path)
        with open(path, "wb") as f:
            f.write(data)
        index = self.index()
        index["files"][name] = plotting._sha256([path])
        self.write_index(index)

    def assert_redrawn(self, folder, *words, again=True):
        written, err = self.draw(os.path.join(self.root, folder))
        self.assertEqual(sorted(os.path.basename(p) for p in written), names("fig"), err)
        self.assertIn(self.entry, err)
        self.assertIn("drawing it", err)
        for word in words:
            self.assertIn(word, err)
        # ... and the entry was rewritten: the next folder copies it again.
        if not again:
            return
        written, err = self.draw(os.path.join(self.root, folder + "-again"))
        self.assertEqual(written, [], err)

    def test_a_sound_entry_is_copied(self):
        written, err = self.draw(os.path.join(self.root, "second"))
        self.assertEqual(written, [])
        self.assertEqual(err, "")
        index = self.index()
        self.assertEqual(index["fingerprint"], self.fingerprint)
        self.assertEqual(index["figure"], "fig")

    def test_a_forged_checksum_consistent_non_png_is_redrawn(self):
        self.forge("fig.png", b"not a PNG at all, but its checksum is recorded")
        self.assert_redrawn("forged-png", "fig.png", "not a genuine PNG", "no PNG signature")

    def test_a_png_with_absurd_dimensions_is_redrawn(self):
        import struct

        with open(os.path.join(self.entry, "fig.png"), "rb") as f:
            data = bytearray(f.read())
        data[16:24] = struct.pack(">II", 10 ** 9, 10)
        data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])))
        self.forge("fig.png", bytes(data))
        self.assert_redrawn("huge-png", "dimensions")

    def test_a_forged_pdf_and_svg_are_redrawn(self):
        self.forge("fig.pdf", b"%PDF-1.4\n no end marker")
        self.assert_redrawn("forged-pdf", "fig.pdf", "%%EOF")
        self.forge("fig.svg", b"<html><body>not svg</body></html>")
        self.assert_redrawn("forged-svg", "fig.svg", "<svg>")
        self.forge("fig.svg", b'<?xml version="1.0"?><!DOCTYPE s [<!ENTITY a "aaaa">]><svg>&a;</svg>')
        self.assert_redrawn("entity-svg", "entity")

    def test_an_index_of_another_fingerprint_or_figure_is_refused(self):
        index = self.index()
        self.write_index({**index, "fingerprint": "0" * 64})
        self.assert_redrawn("wrong-fingerprint", "another fingerprint")
        index = self.index()
        self.write_index({**index, "figure": "other"})
        self.assert_redrawn("wrong-figure", "another figure")
        index = self.index()
        self.write_index(index["files"])  # the old format: checksums only
        self.assert_redrawn("old-index", "version")

    def test_a_symlink_entry_is_redrawn(self):
        target = os.path.join(self.root, "elsewhere.png")
        os.rename(os.path.join(self.entry, "fig.png"), target)
        os.symlink(target, os.path.join(self.entry, "fig.png"))
        self.assert_redrawn("symlink", "symbolic link")

    def test_a_symlinked_entry_folder_is_redrawn(self):
        moved = os.path.join(self.root, "moved-entry")
        os.rename(self.entry, moved)
        os.symlink(moved, self.entry)
        self.assert_redrawn("symlink-folder", "not a folder")

    def test_an_oversized_file_is_redrawn_unread(self):
        limit = plotting.CACHE_FILE_LIMIT["svg"]
        plotting.CACHE_FILE_LIMIT["svg"] = 1000
        try:
            self.assert_redrawn("oversized", "fig.svg", "over the limit", again=False)
        finally:
            plotting.CACHE_FILE_LIMIT["svg"] = limit
        # An oversized files.json too.
        with open(os.path.join(self.entry, "files.json"), "a") as f:
            f.write(" " * (plotting.CACHE_INDEX_LIMIT + 1))
        self.assert_redrawn("oversized-index", "files.json", "over the limit")


class StyleTest(unittest.TestCase):
    def test_24_tuners_get_24_distinct_styles(self):
        registered = list(plotting.TUNER_STYLES)
        self.assertEqual(len(registered), 18)
        outside = ["scipy-nelder-mead", "scipy-direct", "optuna-tpe", "mine", "mine-2", "shell"]
        names = registered + outside
        styles = plotting.tuner_styles(names)
        key = lambda st: (st["color"], str(st["linestyle"]), st["marker"])
        self.assertEqual(len({key(styles[n]) for n in names}), 24)
        # The registered tuners also have 18 different colours, whatever else is drawn.
        self.assertEqual(len({styles[n]["color"] for n in registered}), 18)
        self.assertEqual(styles["ift"], plotting.tuner_style("ift"))
        # Outside tuners: deterministic, and distinct even when their checksums collide.
        self.assertEqual(plotting.tuner_styles(names), styles)
        many = [f"outside-{i}" for i in range(60)]
        many_styles = plotting.tuner_styles(many)
        self.assertEqual(len({key(many_styles[n]) for n in many}), 60)
        # Families: one line style each.
        for name in registered:
            self.assertEqual(styles[name]["linestyle"],
                             plotting.FAMILY_LINESTYLES[plotting.tuner_family(name)])

    def test_family_legend_is_no_taller_than_the_largest_family(self):
        names = list(plotting.TUNER_STYLES)
        self.assertEqual(plotting.legend_layout(names), (5, 6))

    def test_gain_labels_carry_units(self):
        self.assertIn("1/s²", plotting.gain_label("kp"))
        self.assertIn("1/s", plotting.gain_label("kd_2"))
        self.assertIn("1/s", plotting.gain_label("kappa"))
        self.assertIn("[–]", plotting.gain_label("k1"))
        self.assertEqual(plotting.gain_label("kp", unit=False), r"$k_{P}$")


class TickTest(unittest.TestCase):
    def ecdf_axis(self, budget, width):
        import numpy as np

        fig, axes = plotting.subplots(1, 1, width=width, height=1.6)
        ax = axes[0, 0]
        x = np.arange(1, budget + 1)
        ax.plot(x, x / budget)
        plotting.log_axis(ax, "x")
        ax.set_xlim(1, budget)
        return fig, ax

    def test_tick_labels_do_not_overlap_at_any_budget(self):
        for budget in (2, 3, 10, 30, 100, 300, 1000, 10 ** 5):
            for width in (1.2, 2.4, 7.2):
                fig, ax = self.ecdf_axis(budget, width)
                self.assertFalse(plotting.tick_labels_overlap(ax, "x"), (budget, width))
                labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
                self.assertGreaterEqual(len(labels), 1, (budget, width))
                plotting.plt.close(fig)

    def test_an_ecdf_figure_at_budget_10_has_readable_ticks(self):
        import pandas as pd
        import plot_compare

        rows = [{"scope": "dimension 2", "tuner": t, "experiments": e, "fraction": e / 20}
                for t in list(plotting.TUNER_STYLES) for e in range(1, 11)]
        fig = plot_compare.ecdf_figure(pd.DataFrame(rows))
        for ax in fig.axes:
            if ax.get_visible() and ax.axison:
                self.assertFalse(plotting.tick_labels_overlap(ax, "x"))
                self.assertFalse(plotting.tick_labels_overlap(ax, "y"))
        # The legend row is within the figure.
        fig.canvas.draw()
        box = fig.bbox
        for legend in fig.legends + [a.get_legend() for a in fig.axes if a.get_legend()]:
            extent = legend.get_window_extent()
            self.assertLessEqual(extent.height, box.height)
            self.assertGreaterEqual(extent.y0, box.y0 - 1)
        plotting.plt.close(fig)


if __name__ == "__main__":
    unittest.main()
